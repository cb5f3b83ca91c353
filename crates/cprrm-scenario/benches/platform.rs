//! Benchmarks of the 6-DOF platform (`ipanema1`, 8 cables):
//!
//! - `sim/ipanema1_rigid`, `sim/ipanema1_elastic`: the preset's whole 5 s
//!   closed-loop run through [`cprrm::sim::run_observed`] (the one loop of
//!   every robot), rigid cables in carrier coordinates or elastic cables,
//!   without a trace (as a sweep runs it); real-time factor = 5 s / the time;
//! - `pose/ipanema1_closed_form`, `pose/ipanema1_optimal`: one `cprrm pose`
//!   computation ([`statics::platform_statics`]: lengths, structure matrix,
//!   tension distribution, winch angles) at a general pose, without the
//!   process start and the printing; calls per second = 1 / the time;
//! - `fk/ipanema1_lm`: the forward kinematics from the free lengths
//!   (Levenberg-Marquardt) from a guess 5 cm and 3 degrees off.

use std::hint::black_box;

use cprrm::platform::{self, Pose, Twist};
use cprrm::statics;
use cprrm::tension::{Method, Objective, TensionLimits};
use cprrm_scenario::Scenario;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;

fn robot() -> cprrm::platform::PlatformRobot {
    Scenario::preset("ipanema1")
        .expect("preset")
        .0
        .platform_robot()
        .expect("ipanema1 builds")
}

fn closed_loop(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim");
    group.sample_size(10);
    for cable in ["rigid", "elastic"] {
        let (mut sc, _) = Scenario::preset("ipanema1").expect("preset");
        sc.set("model.cable", cable).expect("a key");
        let model = sc.build().expect("ipanema1 builds");
        group.bench_function(format!("ipanema1_{cable}"), |b| {
            b.iter(|| {
                let out = cprrm::sim::run_observed(black_box(&model), None, &mut ());
                assert!(out.error.is_none(), "{:?}", out.error);
                out.summary.max_position_error_m
            })
        });
    }
    group.finish();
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

criterion_group!(benches, closed_loop, pose);
criterion_main!(benches);
