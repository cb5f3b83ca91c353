//! Run the paper's case study once through the library and print the summary.
//!
//! `cargo run --release -p cprrm-scenario --example paper_case` (add `-- --no-trace` to
//! skip recording the trace, and `KEY=VALUE` arguments to override scenario
//! keys, e.g. `controller.period_s=0.001`). Used for the README's
//! instruction counts:
//! `valgrind --tool=callgrind target/release/examples/paper_case --no-trace`.

use cprrm_scenario::Scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let record = !std::env::args().any(|a| a == "--no-trace");
    let args: Vec<String> = std::env::args().collect();
    let mut sc = match args.iter().position(|a| a == "--preset") {
        Some(i) => {
            let name = args.get(i + 1).ok_or("--preset needs a name")?;
            Scenario::preset(name)?.0
        }
        None => Scenario::paper(),
    };
    for kv in args.iter().skip(1).filter(|a| a.contains('=')) {
        let (k, v) = kv.split_once('=').expect("contains =");
        sc.set(k, v)?;
    }
    let model = sc.build()?;
    let out = if record {
        cprrm::sim::run(&model)
    } else {
        cprrm::sim::run_observed(&model, None, &mut ())
    };
    println!("{}", out.summary);
    println!("samples recorded: {}", out.trace.samples.len());
    match out.error {
        None => Ok(()),
        Some(e) => Err(e.into()),
    }
}
