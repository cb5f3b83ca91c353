//! Write every figure of a synthetic run, a two-run comparison, a line plot,
//! two heatmaps and the HTML report to a directory, to look at them.
//!
//! ```text
//! cargo run -p cprrm-cli --example figures_demo --release [-- OUT_DIR]
//! ```
//! (default `OUT_DIR`: `/tmp/figdemo`).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use cprrm_cli::figures::{self, synthetic, HeatmapScale, Run};
use cprrm_cli::output::ensure_dir;
use cprrm_cli::report::{self, Page, Section};

fn main() -> Result<()> {
    let out = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("/tmp/figdemo"), PathBuf::from);
    ensure_dir(&out)?;
    let sketch = synthetic::sketch();

    // One run, at the paper's 1 ms output interval over 6.3 s.
    let trace = synthetic::trace(6300);
    let started = Instant::now();
    let figs = figures::write_run_figures(
        &out,
        &[Run {
            label: "synthetic",
            trace: &trace,
        }],
        &sketch,
    )?;
    println!(
        "{} run figures (SVG + PNG) from {} samples in {:.2} s",
        figs.len(),
        trace.samples.len(),
        started.elapsed().as_secs_f64()
    );

    // A comparison of two runs.
    let mut other = synthetic::trace(3000);
    for s in &mut other.samples {
        for a in 0..3 {
            s.theta[a] += 0.3 * (s.t / 6.3);
            s.p[a] += 0.01 * (s.t / 6.3);
            s.tension[a] -= 2.0;
        }
    }
    let cmp_dir = out.join("compare");
    let cmp = figures::write_run_figures(
        &cmp_dir,
        &[
            Run {
                label: "exact accounting",
                trace: &trace,
            },
            Run {
                label: "paper accounting",
                trace: &other,
            },
        ],
        &sketch,
    )?;
    println!("{} comparison figures in {}", cmp.len(), cmp_dir.display());

    // Sweep-style plots.
    let gains = [20.0, 40.0, 75.5, 100.0, 150.0, 200.0];
    let series = vec![
        (
            "max |p_ref - p|".to_string(),
            gains.iter().map(|&k| (k, 0.05 / k)).collect(),
        ),
        (
            "rms |p_ref - p|".to_string(),
            gains.iter().map(|&k| (k, 0.02 / k)).collect(),
        ),
    ];
    let line = figures::line_plot(
        &out,
        "sweep_kp",
        "Tracking error against the proportional gain",
        "kp [V/rad]",
        "error [m]",
        &series,
    )?;

    let xs: Vec<f64> = (0..41).map(|k| 0.025 * k as f64).collect();
    let ys: Vec<f64> = (0..37).map(|k| 0.025 * k as f64).collect();
    let values: Vec<Vec<f64>> = ys
        .iter()
        .map(|&y| {
            xs.iter()
                .map(|&x| {
                    if (x - 0.95).powi(2) + (y - 0.05).powi(2) < 0.01 {
                        f64::NAN
                    } else {
                        14.0 - 30.0 * ((x - 0.5).powi(2) + (y - 0.45).powi(2))
                    }
                })
                .collect()
        })
        .collect();
    let path: Vec<(f64, f64)> = trace
        .samples
        .iter()
        .step_by(50)
        .map(|s| (s.p[0], s.p[1]))
        .collect();
    let overlay = vec![("carrier path".to_string(), path)];
    let map_seq = figures::heatmap(
        &out,
        "map_tension_seq",
        "Minimum cable tension over the workspace (z = -0.5 m)",
        "x [m]",
        "y [m]",
        &xs,
        &ys,
        &values,
        "min T [N]",
        &overlay,
        HeatmapScale::Sequential,
    )?;
    let map_div = figures::heatmap(
        &out,
        "map_tension_div",
        "Minimum cable tension over the workspace (z = -0.5 m)",
        "x [m]",
        "y [m]",
        &xs,
        &ys,
        &values,
        "min T [N]",
        &overlay,
        HeatmapScale::Diverging,
    )?;

    // The report of a real run (the paper's case): verdict, key numbers,
    // timelines; with the synthetic figures.
    let model = cprrm_scenario::Scenario::paper().build()?;
    let run = cprrm::sim::run(&model);
    let toml = "# synthetic figures, the paper's summary\nname = \"demo <synthetic>\"\n";
    let words = run.summary.to_string();
    let started = Instant::now();
    report::write_report(
        &out.join("report.html"),
        &report::RunReport {
            title: "Synthetic run",
            summary: &run.summary,
            summary_text: &words,
            figures: &figs,
            scenario_toml: toml,
            paper_case: true,
            animation: None,
        },
    )?;
    let sweep_figs = vec![line, map_seq, map_div];
    report::write_page(
        &out.join("sweep.html"),
        &Page {
            title: "Synthetic sweep",
            sections: vec![
                Section::Paragraphs {
                    heading: "",
                    text: "Line plot and workspace maps of made-up data.",
                },
                Section::Figures {
                    heading: "Plots",
                    figures: &sweep_figs,
                },
            ],
        },
    )?;
    let size = std::fs::metadata(out.join("report.html"))?.len();
    println!(
        "report.html ({:.1} MB) in {:.2} s; everything in {}",
        size as f64 / 1e6,
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}
