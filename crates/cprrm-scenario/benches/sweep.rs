//! Sweep throughput: the 45-run sweep over `controller.kp` and
//! `controller.kd` (the paper's scenario, exact formulation, rigid cables, no
//! trace) on one worker thread and on
//! all cores. Criterion reports runs/s (`Throughput::Elements`).
//!
//! `cargo bench -p cprrm-scenario --bench sweep`

use cprrm_scenario::sweep::{run_sweep, Axis, Plan};
use cprrm_scenario::Scenario;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use std::time::Duration;

/// The acceptance sweep: 9 x 5 = 45 full case-study runs.
const BATCH: usize = 45;

fn batch() -> (Scenario, Plan) {
    let base = Scenario::paper();
    let axes = vec![
        Axis::parse("controller.kp=40:120:9").expect("a range"),
        Axis::parse("controller.kd=0.3:1.5:5").expect("a range"),
    ];
    let plan = Plan::new(&base, axes).expect("controller keys exist");
    assert_eq!(plan.total, BATCH);
    (base, plan)
}

fn sweep_throughput(c: &mut Criterion) {
    let (base, plan) = batch();
    let indices: Vec<usize> = (0..plan.total).collect();
    // Precondition, or the bench measures error paths.
    let check = run_sweep(&base, &plan, &indices[..1], false, &|_| {});
    assert!(
        check[0].0.completed(),
        "the case study completes: {:?}",
        check[0].0
    );

    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool");
    let mut g = c.benchmark_group("sweep");
    g.throughput(Throughput::Elements(BATCH as u64))
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(5));
    g.bench_function("paper_case_1thread", |b| {
        b.iter(|| one.install(|| black_box(run_sweep(&base, &plan, &indices, false, &|_| {}))))
    });
    g.bench_function("paper_case_all_threads", |b| {
        b.iter(|| black_box(run_sweep(&base, &plan, &indices, false, &|_| {})))
    });
    g.finish();
}

criterion_group!(benches, sweep_throughput);
criterion_main!(benches);
