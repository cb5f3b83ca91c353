//! Benchmarks of the 6-DOF platform (`ipanema1`, 8 cables):
//!
//! - `platform/ipanema1_rigid_0.1s`: 0.1 s of the rigid-cable Newton-Euler
//!   plant in carrier coordinates ([`PlatformDynamics::rigid`]), open loop
//!   under constant voltages (those that hold the platform at the start, plus
//!   5 %), RK4 with h = 0.1 ms (1000 steps, 4000 evaluations); simulated
//!   seconds per wall second = 0.1 s / the time. No controller and no trace:
//!   the 3R3T closed loop is not implemented yet;
//! - `platform/ipanema1_elastic_0.1s`: the same with elastic cables
//!   (EA = 1e6 N, beta = 1e-3 s, the unstretched lengths stretched by the
//!   hold tensions), the winch states integrated with the platform's;
//! - `pose/ipanema1_closed_form`, `pose/ipanema1_optimal`: one `cprrm pose`
//!   computation ([`statics::platform_statics`]: lengths, structure matrix,
//!   tension distribution, winch angles) at a general pose, without the
//!   process start and the printing; calls per second = 1 / the time;
//! - `fk/ipanema1_lm`: the forward kinematics from the free lengths
//!   (Levenberg-Marquardt) from a guess 5 cm and 3 degrees off.

use std::hint::black_box;

use cprrm::dynamics::ElasticCable;
use cprrm::platform::{self, Pose, Twist};
use cprrm::platform_dynamics::{rk4_step, rk4_step_with, PlatformDynamics};
use cprrm::scenario::Scenario;
use cprrm::statics;
use cprrm::tension::{Method, Objective, TensionLimits};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DVector;
use nalgebra::Vector3;

fn robot() -> cprrm::platform::PlatformRobot {
    Scenario::preset("ipanema1")
        .expect("preset")
        .0
        .platform_robot()
        .expect("ipanema1 builds")
}

fn rigid(c: &mut Criterion) {
    let robot = robot();
    let pose0 = robot.pose0;
    // Hold voltages u_i = S_v,i B_i T_i for a gravity distribution in
    // 50..500 N, then 5 % more.
    let limits = TensionLimits::uniform(8, 50.0, 500.0).expect("limits");
    let s = statics::platform_statics(&robot, &pose0, None, &limits, &Method::ClosedForm)
        .expect("statics");
    let d = PlatformDynamics::new(robot);
    let st = d
        .robot
        .kin
        .eval_all(d.robot.theta0.as_slice())
        .expect("drums");
    let acc = d.robot.kin.accounting;
    let u: Vec<f64> = (0..8)
        .map(|i| 1.05 * d.robot.drives[i].coefficients().s_v * st[i].b(acc) * s.tensions_n[i])
        .collect();
    let h = 1e-4;
    c.bench_function("platform/ipanema1_rigid_0.1s", |b| {
        b.iter(|| {
            let (mut pose, mut x) = (pose0, Twist::zeros());
            for _ in 0..1000 {
                (pose, x) = rk4_step(&pose, &x, h, |p, xd| Ok(d.rigid(p, xd, &u)?.xddot))
                    .expect("inside the drums' range");
            }
            black_box(pose)
        })
    });
    let cable = ElasticCable {
        ea_n: 1e6,
        damping_time_s: 1e-3,
    };
    let rho0 = platform::rho(&d.robot.kin.geometry, &pose0);
    let l0: Vec<f64> = (0..8)
        .map(|i| (rho0[i] + st[i].taken_up(acc)) / (1.0 + s.tensions_n[i] / cable.ea_n))
        .collect();
    let mut z0 = DVector::zeros(16);
    z0.rows_mut(0, 8).copy_from(&d.robot.theta0);
    c.bench_function("platform/ipanema1_elastic_0.1s", |b| {
        b.iter(|| {
            let (mut pose, mut x, mut z) = (pose0, Twist::zeros(), z0.clone());
            for _ in 0..1000 {
                (pose, x, z) = rk4_step_with(&pose, &x, &z, h, |p, xd, z| {
                    let (th, thd) = (z.rows(0, 8), z.rows(8, 8));
                    let e = d.elastic(&cable, &l0, p, xd, th.as_slice(), thd.as_slice(), &u)?;
                    let mut zd = DVector::zeros(16);
                    zd.rows_mut(0, 8).copy_from(&thd);
                    zd.rows_mut(8, 8).copy_from(&e.thetaddot);
                    Ok((e.xddot, zd))
                })
                .expect("inside the drums' range");
            }
            black_box(pose)
        })
    });
}

fn pose(c: &mut Criterion) {
    let robot = robot();
    let pose = Pose::from_angles(Vector3::new(0.3, -0.2, 1.1), [0.05, -0.03, 0.1]).expect("pose");
    let w = [1.0, -2.0, 3.0, 0.02, -0.01, 0.03];
    let limits = TensionLimits::uniform(8, 1.0, 100.0).expect("limits");
    c.bench_function("pose/ipanema1_closed_form", |b| {
        b.iter(|| {
            statics::platform_statics(
                &robot,
                black_box(&pose),
                Some(&w),
                &limits,
                &Method::ClosedForm,
            )
            .expect("statics")
        })
    });
    let optimal = Method::Optimal(Objective::default());
    c.bench_function("pose/ipanema1_optimal", |b| {
        b.iter(|| {
            statics::platform_statics(&robot, black_box(&pose), Some(&w), &limits, &optimal)
                .expect("statics")
        })
    });
    let g = &robot.kin.geometry;
    let target = platform::rho(g, &pose);
    let guess = pose.step(&(Twist::new(0.03, -0.03, 0.02, 0.03, 0.02, -0.03)));
    c.bench_function("fk/ipanema1_lm", |b| {
        b.iter(|| platform::fk_lengths(g, black_box(&target), &guess).expect("converges"))
    });
}

criterion_group!(benches, rigid, pose);
criterion_main!(benches);
