//! Benchmarks of the model and the whole case study.
//!
//! - `winch/two_cylinder_eval`: one winch evaluation on a `smvar` arc;
//! - `fk/newton`: forward kinematics from a cold guess;
//! - `sim/paper_case`: the whole 6.3 s case study (`exact`, `rigid`, the 1 ms
//!   trace), from the embedded scenario, as `cprrm simulate` runs it.

use std::hint::black_box;

use cprrm::scenario::Scenario;
use cprrm::winch::{TwoCylinderWinch, Winch};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;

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
        b.iter(|| kin.fk(black_box(&theta), &guess).expect("converges"))
    });
}

fn paper_case(c: &mut Criterion) {
    let model = Scenario::paper().build().expect("paper scenario builds");
    let mut g = c.benchmark_group("sim");
    g.sample_size(20);
    g.bench_function("paper_case", |b| {
        b.iter(|| {
            let out = cprrm::sim::run(black_box(&model), true);
            assert!(out.error.is_none());
            out.trace.samples.len()
        })
    });
    g.finish();
}

criterion_group!(benches, winch_eval, fk_newton, paper_case);
criterion_main!(benches);
