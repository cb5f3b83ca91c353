//! Run the paper's case study once through the library and print the summary.
//!
//! `cargo run --release -p cprrm --example paper_case` (add `-- --no-trace` to
//! skip recording the trace). Used for the README's instruction count:
//! `valgrind --tool=callgrind target/release/examples/paper_case --no-trace`.

use cprrm::scenario::Scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let record = !std::env::args().any(|a| a == "--no-trace");
    let model = Scenario::paper().build()?;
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
