//! Parallel scaling of the 45-run sweep (`controller.kp=40:120:9` x
//! `controller.kd=0.3:1.5:5` on the paper's scenario: exact formulation,
//! rigid cables, no traces).
//!
//! Criterion measures one thread and all threads one after the other, so on
//! a virtual machine whose speed drifts their ratio drifts too. This program
//! alternates the two, round by round, and reports each round's ratio and
//! the median:
//!
//! `cargo run --release -p cprrm-scenario --example sweep_scaling -- [ROUNDS]`
//! (default 10 rounds).

use cprrm_scenario::sweep::{run_sweep, Axis, Plan};
use cprrm_scenario::Scenario;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let rounds: usize = match std::env::args().nth(1) {
        Some(s) => s
            .parse()
            .ok()
            .filter(|&n| n >= 1)
            .ok_or(format!("ROUNDS must be an integer >= 1, got {s:?}"))?,
        None => 10,
    };
    let base = Scenario::paper();
    let axes = vec![
        Axis::parse("controller.kp=40:120:9")?,
        Axis::parse("controller.kd=0.3:1.5:5")?,
    ];
    let plan = Plan::new(&base, axes)?;
    let indices: Vec<usize> = (0..plan.total).collect();
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let pools = [
        rayon::ThreadPoolBuilder::new().num_threads(1).build()?,
        rayon::ThreadPoolBuilder::new().num_threads(all).build()?,
    ];
    let rate = |pool: &rayon::ThreadPool| -> Result<f64, String> {
        let t0 = Instant::now();
        let rows = pool.install(|| run_sweep(&base, &plan, &indices, false, &|_| {}));
        let dt = t0.elapsed().as_secs_f64();
        match rows.iter().find(|(r, _)| !r.completed()) {
            Some((r, _)) => Err(format!("run {} failed: {:?}", r.index, r.error)),
            None => Ok(rows.len() as f64 / dt),
        }
    };
    // Warm up both pools (page faults, lazy statics).
    rate(&pools[0])?;
    rate(&pools[1])?;
    println!(
        "{} runs per sweep, 1 thread vs {all} threads, {rounds} rounds",
        plan.total
    );
    println!("round  1-thread runs/s  {all}-thread runs/s  ratio");
    let (mut ones, mut alls, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..rounds {
        let one = rate(&pools[0])?;
        let many = rate(&pools[1])?;
        println!(
            "{:>5}  {one:>15.1}  {many:>16.1}  {:>5.2}",
            k + 1,
            many / one
        );
        ones.push(one);
        alls.push(many);
        ratios.push(many / one);
    }
    println!(
        "median {:>8.1}  {:>16.1}  {:>5.2}",
        median(ones),
        median(alls),
        median(ratios)
    );
    Ok(())
}
