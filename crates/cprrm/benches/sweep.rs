//! Sweep throughput: a batch of full case-study runs (the paper's scenario,
//! exact formulation, rigid cables, no trace) on one worker thread and on
//! all cores. Criterion reports runs/s (`Throughput::Elements`).
//!
//! `cargo bench -p cprrm --bench sweep`

use cprrm::scenario::Scenario;
use cprrm::sweep::{run_sweep, Axis, Plan};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use std::time::Duration;

/// Runs per batch.
const BATCH: usize = 16;

/// The case study sixteen times over (a sweep of `name`, which changes
/// nothing in the physics), so every run costs the same.
fn batch() -> (Scenario, Plan) {
    let base = Scenario::paper();
    let names: Vec<String> = (0..BATCH).map(|i| format!("run-{i}")).collect();
    let axis = Axis::parse(&format!("name={}", names.join(","))).expect("a list of names");
    let plan = Plan::new(&base, vec![axis]).expect("`name` is a scenario key");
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
