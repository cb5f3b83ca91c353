//! What a shared reference table would save a sweep, and the sweep's
//! throughput without one: the 45-run `controller.kp` x
//! `controller.kd` sweep of the case study, run on one thread with one
//! `sim::ReferenceSamples` table for all runs (as sweeps did before issue 13)
//! and with each run solving its own reference (as sweeps and `cprrm
//! simulate` do now), alternated round by round; then `run_sweep` on one and
//! two threads. Sweeps no longer share the table: its Newton solutions,
//! reached from other warm starts, made rows differ from `cprrm simulate` at
//! 1e-13 and with the thread count.
//!
//! `cargo run --release -p cprrm-scenario --example sweep_reference_table -- [ROUNDS]`
//! (default 5).
use cprrm::sim::{self, ReferenceSamples};
use cprrm_scenario::sweep::{run_sweep, Axis, Plan};
use cprrm_scenario::Scenario;
use std::time::Instant;

fn main() {
    let base = Scenario::paper();
    let axes = vec![
        Axis::parse("controller.kp=40:120:9").unwrap(),
        Axis::parse("controller.kd=0.3:1.5:5").unwrap(),
    ];
    let plan = Plan::new(&base, axes).unwrap();
    let models: Vec<sim::Model> = (0..plan.total)
        .map(|i| plan.scenario(&base, i).unwrap().build().unwrap())
        .collect();
    let all: Vec<usize> = (0..plan.total).collect();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let rounds: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let mut with = Vec::new();
    let mut without = Vec::new();
    let mut sweep1 = Vec::new();
    let mut sweep2 = Vec::new();
    for _ in 0..rounds {
        let t = Instant::now();
        let table = ReferenceSamples::new(&models[0]).unwrap();
        for m in &models {
            std::hint::black_box(sim::run_observed(m, Some(&table), &mut ()));
        }
        with.push(t.elapsed().as_secs_f64() / models.len() as f64);
        let t = Instant::now();
        for m in &models {
            std::hint::black_box(sim::run_observed(m, None, &mut ()));
        }
        without.push(t.elapsed().as_secs_f64() / models.len() as f64);
        let t = Instant::now();
        one.install(|| std::hint::black_box(run_sweep(&base, &plan, &all, false, &|_| {})));
        sweep1.push(plan.total as f64 / t.elapsed().as_secs_f64());
        let t = Instant::now();
        two.install(|| std::hint::black_box(run_sweep(&base, &plan, &all, false, &|_| {})));
        sweep2.push(plan.total as f64 / t.elapsed().as_secs_f64());
    }
    let med = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let ratios: Vec<f64> = with.iter().zip(&without).map(|(a, b)| b / a).collect();
    println!("per run, shared table: {:.2} ms; own reference: {:.2} ms; ratio (median) {:.3}; ratios {:?}", med(with.clone()) * 1e3, med(without.clone()) * 1e3, med(ratios.clone()), ratios);
    println!("run_sweep 45 runs: 1 thread {:.1} runs/s, 2 threads {:.1} runs/s (medians of {rounds}); {:?} {:?}", med(sweep1.clone()), med(sweep2.clone()), sweep1, sweep2);
}
