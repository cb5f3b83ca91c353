//! Benchmarks of the model and the whole case study.
//!
//! - `winch/two_cylinder_eval`: one winch evaluation on a `smvar` arc;
//! - `fk/newton`: forward kinematics from a cold guess;
//! - `sim/paper_case`: the whole 6.3 s case study (`exact`, `rigid`, the 1 ms
//!   trace), from the embedded scenario, as `cprrm simulate` runs it;
//! - `sim/paper_sampled_1khz`: the same with the PID sampled at 1 kHz
//!   (zero-order hold, ideal encoder), against `sim/paper_case`;
//! - `sim/camera4_rigid`, `sim/camera4_elastic`: the `camera4` preset's 6.3 s
//!   run (4 cables, carrier-coordinate rigid plant or elastic cables), with
//!   the 1 ms trace; simulated seconds per wall second = 6.3 s / the time;
//! - `sim/ipanema1_rigid_5s`, `sim/ipanema1_elastic_5s`: the `ipanema1`
//!   preset's 5 s closed loop (8 cables, 3R3T, PID with the feedforward of
//!   the nearest-QP tension distribution; rigid or elastic cables), with
//!   the same 1 ms trace as `sim/paper_case` (issue 17: <= 50 ms each);
//! - `check/paper`: `cprrm check` of the case study's reference (6301
//!   samples of inverse dynamics and tension distribution);
//! - `tension/closed_form_4`, `tension/optimal_4`: the closed form (Pott 2009)
//!   and the QP nearest to `f_m` for a point mass under four cables.

use std::hint::black_box;

use cprrm::tension::{self, CableJacobian, Objective, TensionLimits};
use cprrm::winch::{TwoCylinderWinch, Winch};
use cprrm_scenario::Scenario;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{SVector, Vector3};

fn winch_eval(c: &mut Criterion) {
    let w = TwoCylinderWinch::paper_default();
    let arc = 5;
    let th = 0.5 * (w.arc_start(arc) + w.arc_start(arc + 1));
    c.bench_function("winch/two_cylinder_eval", |b| {
        b.iter(|| w.eval_on_arc(black_box(th), arc))
    });
}

fn fk_newton(c: &mut Criterion) {
    let model = Scenario::paper().build().expect("paper scenario builds");
    let kin = &model.dynamics.kin;
    let theta = kin.ik(&Vector3::new(0.3, 0.25, -0.2)).expect("inside");
    let guess = Vector3::new(0.25, 0.22, -0.25);
    c.bench_function("fk/newton", |b| {
        b.iter(|| {
            kin.fk(black_box(theta.as_slice()), &guess)
                .expect("converges")
        })
    });
}

fn paper_case(c: &mut Criterion) {
    let model = Scenario::paper().build().expect("paper scenario builds");
    let mut sampled = Scenario::paper();
    sampled.set("controller.period_s", "0.001").expect("a key");
    let sampled = sampled.build().expect("builds");
    let camera4 = |cable: &str| {
        let (mut sc, _) = Scenario::preset("camera4").expect("a preset");
        sc.set("model.cable", cable).expect("a key");
        sc.build().expect("builds")
    };
    let ipanema1 = |cable: &str| {
        let (mut sc, _) = Scenario::preset("ipanema1").expect("a preset");
        sc.set("model.cable", cable).expect("a key");
        sc.build().expect("builds")
    };
    let runs = [
        ("paper_case", model),
        ("paper_sampled_1khz", sampled),
        ("camera4_rigid", camera4("rigid")),
        ("camera4_elastic", camera4("elastic")),
        ("ipanema1_rigid_5s", ipanema1("rigid")),
        ("ipanema1_elastic_5s", ipanema1("elastic")),
    ];
    let mut g = c.benchmark_group("sim");
    g.sample_size(20);
    for (name, model) in &runs {
        g.bench_function(*name, |b| {
            b.iter(|| {
                let out = cprrm::sim::run(black_box(model));
                assert!(out.error.is_none());
                out.trace.samples.len()
            })
        });
    }
    g.finish();
    let sc = Scenario::paper();
    let model = sc.build().expect("builds");
    let limits = TensionLimits::uniform(3, 0.0, 100.0).expect("valid");
    c.bench_function("check/paper", |b| {
        b.iter(|| {
            cprrm::check::check_reference(
                black_box(&model),
                1e-3,
                &tension::Method::Unique,
                &limits,
            )
            .expect("checks")
            .samples
        })
    });
}

fn tension_4(c: &mut Criterion) {
    // A 2 kg point mass off-centre under the corners of a 1 m x 0.8 m square.
    let p = Vector3::new(0.2, -0.1, -0.6);
    let rows: Vec<_> = [(0.0, 0.0), (1.0, 0.0), (1.0, 0.8), (0.0, 0.8)]
        .iter()
        .map(|&(x, y)| {
            let e = (p - Vector3::new(x - 0.5, y - 0.4, 0.0)).normalize();
            e.transpose()
        })
        .collect();
    let a = CableJacobian::<3>::from_rows(&rows);
    let w = SVector::<f64, 3>::new(0.0, 0.0, 2.0 * 9.81);
    let limits = TensionLimits::uniform(4, 1.0, 40.0).expect("valid limits");
    let objective = Objective::default();
    assert!(
        tension::optimal(&a, &w, &limits, &objective)
            .expect("solves")
            .feasible
    );
    let mut g = c.benchmark_group("tension");
    g.bench_function("closed_form_4", |b| {
        b.iter(|| tension::closed_form(black_box(&a), black_box(&w), &limits).expect("full rank"))
    });
    g.bench_function("optimal_4", |b| {
        b.iter(|| {
            tension::optimal(black_box(&a), black_box(&w), &limits, &objective).expect("solves")
        })
    });
    g.finish();
}

criterion_group!(benches, winch_eval, fk_newton, paper_case, tension_4);
criterion_main!(benches);
