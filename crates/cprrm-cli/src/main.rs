//! `cprrm`: simulate and design CPRRM cable-suspended parallel robots.
//!
//! With no arguments it runs the paper's case study (Filipovic and Kevac,
//! Section 4) from the embedded scenario and writes `out/`.

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use cprrm::sim::{self, RunOutput, Trace};
use cprrm_cli::figures::{self, RobotSketch, Run};
use cprrm_cli::output::{atomic_write, emit, trace_csv, OutDirLock};
use cprrm_cli::{commands, report};
use cprrm_scenario::{format_number, ControllerKind, Scenario};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

const ABOUT: &str = "\
Simulate and design cable-suspended parallel robots with realistic winches.

cprrm implements the CPRRM robot of Filipovic and Kevac: a camera carrier hung
from three cables, each driven by a DC motor and a two-cylinder winch that
winds the cable in smooth radial layers. It simulates any cable robot the
same way, a point mass (3T) or a 6-DOF platform (3R3T): n cables, each with
its own route, drum and drive (`cprrm scenario --list` lists the presets).
All quantities are SI (m, s, rad, V, A, N, N m).

Run with no arguments to reproduce the paper's case study (Section 4): the
embedded scenario is simulated and trace.csv, summary.json, the figures
(SVG + PNG) and report.html are written to out/.

Start your own design from a preset (docs/guide.md walks through it):
    cprrm scenario > mine.toml      # every key, commented; edit it
    cprrm check --scenario mine.toml  # can the robot follow the reference?
    cprrm simulate --scenario mine.toml --out mine/";

#[derive(Parser, Debug)]
#[command(
    name = "cprrm",
    version,
    about = "Simulate and design CPRRM cable robots",
    long_about = ABOUT,
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Without a command, `cprrm` simulates: `cprrm --scenario mine.toml`
    /// is `cprrm simulate --scenario mine.toml`.
    #[command(flatten)]
    simulate: SimulateArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate a scenario (default: the paper's case study) and write the
    /// trace, summary, figures and report.
    Simulate(SimulateArgs),
    /// Tabulate a winch's geometry over an angle range as CSV on stdout.
    Winch(WinchArgs),
    /// Print a preset as commented TOML with every key of its robot
    /// (`--preset NAME`, default the paper's case study), or the key
    /// reference (`--reference`).
    Scenario(commands::scenario::ScenarioCmdArgs),
    /// Run one scenario under several variants and overlay them in one
    /// figure set: the three winch kinds, the three formulations, or the
    /// controllers (`--controllers`).
    Compare(CompareArgs),
    /// Check a reference before running it: from the inverse dynamics, the
    /// tensions against the cable limits and the voltages, currents and
    /// speeds against the motor ratings, with the violating stretches.
    Check(CheckArgs),
    /// Sweep scenario parameters over a grid, in parallel, into sweep.csv.
    Sweep(commands::sweep::SweepArgs),
    /// Choose scenario values (geometry, drive train, gains) by CMA-ES
    /// against a metric, under constraints, into history.csv and best.toml.
    Optimize(commands::optimize::OptimizeArgs),
    /// Map the wrench-feasible workspace (tensions within limits, by the
    /// chosen distribution method) with its volume, and check the path.
    Workspace(commands::workspace::WorkspaceArgs),
    /// The statics of one pose (3T or 3R3T): free lengths, structure
    /// matrix, tensions and winch angles, as a table or JSON.
    Pose(commands::pose::PoseArgs),
    /// Check the cables for interference (with each other, the platform and
    /// the scenario's obstacles) along the reference path.
    Interference(commands::interference::InterferenceArgs),
    /// The robot in motion: animation.html (the report's player) and an
    /// animated GIF, from a scenario or an earlier run's trace.csv.
    Animate(commands::animate::AnimateArgs),
    /// Write a scenario TOML from a WireX `.wcrfx` robot file or a CASPR
    /// model (bodies and cables XML), listing every value not mapped.
    Import(commands::import::ImportArgs),
}

/// Options of `cprrm scenario`.
#[derive(Args, Debug, Clone, Default)]
struct PresetArgs {
    /// The preset to print: `paper` (default), `camera4` or `ipanema1`.
    #[arg(long, value_name = "NAME")]
    preset: Option<String>,
}

/// Options shared by commands that load a scenario.
#[derive(Args, Debug, Clone, Default)]
pub struct ScenarioArgs {
    /// Scenario TOML file [default: the embedded paper case study; see
    /// `cprrm scenario`].
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    scenario: Option<PathBuf>,
    /// A built-in scenario (help: the preset table).
    #[arg(long, value_name = "NAME", help = commands::scenario::preset_help())]
    preset: Option<String>,
    /// Model formulation: `exact` (exact wound length, M = R T), `paper-vw`
    /// (the paper's w = theta R with the virtual-work map) or `paper` (the
    /// literal eq. 30, 41, 42) [default: the scenario's, `exact`].
    #[arg(long, value_name = "NAME", value_parser = ["exact", "paper-vw", "paper"])]
    formulation: Option<String>,
    /// Cable model: `rigid` (bilateral; tensions may come out negative) or
    /// `elastic` (unilateral, EA from the scenario) [default: the scenario's,
    /// `rigid`].
    #[arg(long, value_name = "MODEL", value_parser = ["rigid", "elastic"])]
    cable: Option<String>,
    /// Override any scenario key, e.g. `--set controller.kp=60` or
    /// `--set winch[2].r0_m=0.015` (winches and cables numbered from 1).
    /// Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Judge every finding of a run as `fail`, whatever the scenario's
    /// `[verdict]` table says (the key `verdict.strict`).
    #[arg(long)]
    strict: bool,
}

impl ScenarioArgs {
    /// Load the scenario and apply the overrides.
    pub fn load(&self) -> Result<(Scenario, String)> {
        let (mut sc, text) = match &self.scenario {
            Some(path) => {
                let sc = Scenario::from_file(path)?;
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read {}", path.display()))?;
                (sc, text)
            }
            None => {
                let name = self.preset.as_deref().unwrap_or("paper");
                let (sc, text) = Scenario::preset(name)?;
                (sc, text.to_string())
            }
        };
        let mut overridden = false;
        if let Some(f) = &self.formulation {
            sc.set("model.formulation", f).context("--formulation")?;
            overridden = true;
        }
        if let Some(c) = &self.cable {
            sc.set("model.cable", c).context("--cable")?;
            overridden = true;
        }
        if self.strict {
            sc.set("verdict.strict", "true").context("--strict")?;
            overridden = true;
        }
        for kv in &self.set {
            let (k, v) = kv
                .split_once('=')
                .with_context(|| format!("--set expects KEY=VALUE, got `{kv}`"))?;
            sc.set(k.trim(), v.trim())
                .with_context(|| format!("--set {kv}"))?;
            overridden = true;
        }
        // The report shows what was run: with overrides, the effective
        // scenario (without the file's comments).
        let text = if overridden {
            sc.to_toml_string()
        } else {
            text
        };
        Ok((sc, text))
    }
}

#[derive(Args, Debug)]
struct SimulateArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Output directory for trace.csv, summary.json, the figures and
    /// report.html.
    #[arg(long, value_name = "DIR", default_value = "out")]
    out: PathBuf,
    /// Skip the figures and the report (trace and summary only).
    #[arg(long)]
    no_figures: bool,
    /// Do not print the summary.
    #[arg(long, short)]
    quiet: bool,
    /// Exit with the verdict, for scripts and CI of a design: 0 `ok`, 3
    /// `warnings`, 4 `failed` (also when an error stopped the run); errors
    /// before the run are 1 (2 for a bad option), as always.
    #[arg(long)]
    exit_status_from_verdict: bool,
}

/// The exit status of `simulate --exit-status-from-verdict` when the
/// verdict is not `ok` (the summary says why; no further message).
#[derive(Debug)]
struct VerdictStatus(u8);

impl std::fmt::Display for VerdictStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "exit status {} from the verdict", self.0)
    }
}

impl std::error::Error for VerdictStatus {}

/// `simulate --exit-status-from-verdict`: 0 (`ok`), 3 or 4.
fn verdict_status(v: sim::Verdict) -> u8 {
    match v {
        sim::Verdict::Ok => 0,
        sim::Verdict::Warnings => 3,
        sim::Verdict::Failed => 4,
    }
}

#[derive(Args, Debug)]
struct WinchArgs {
    /// Scenario TOML file with `[[winch]]` tables [default: the case-study
    /// winches]. The file may hold only the winch tables.
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    scenario: Option<PathBuf>,
    /// A built-in scenario (help: the preset table).
    #[arg(long, value_name = "NAME", help = commands::scenario::preset_help())]
    preset: Option<String>,
    /// Winch (cable) number, 1 to the robot's number of cables.
    #[arg(long, default_value_t = 1)]
    winch: usize,
    /// First winch angle [rad], measured from the cable's attachment point
    /// (0 = fully unwound).
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.0)]
    from: f64,
    /// Last winch angle [rad] [default: the drum's capacity].
    #[arg(long, allow_hyphen_values = true)]
    to: Option<f64>,
    /// Number of rows (>= 2), evenly spaced from --from to --to.
    #[arg(long, default_value_t = 400)]
    points: usize,
}

#[derive(Args, Debug)]
struct CheckArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Sample interval [s] [default: the scenario's output interval].
    #[arg(long, value_name = "S")]
    dt: Option<f64>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct CompareArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// What to compare: `winches` (two-cylinder, standard multi-layer and
    /// single-layer drums), `formulations` (exact, paper-vw, paper) or `all`.
    #[arg(long, default_value = "all")]
    what: String,
    /// Compare controllers instead: a comma-separated list of
    /// `pid`, `pid-feedforward` and `computed-torque`, each run on the
    /// scenario (into the subdirectory `controllers`).
    #[arg(long, value_name = "LIST")]
    controllers: Option<String>,
    /// Output directory; each comparison gets a subdirectory.
    #[arg(long, value_name = "DIR", default_value = "out/compare")]
    out: PathBuf,
    /// Do not print the comparison table.
    #[arg(long, short)]
    quiet: bool,
}

fn main() -> ExitCode {
    std::panic::set_hook(Box::new(|info| {
        eprintln!("error: internal error: {info}");
    }));
    let cli = Cli::parse();
    let result = match cli.command {
        None => simulate(&cli.simulate),
        Some(Command::Simulate(a)) => simulate(&a),
        Some(Command::Winch(a)) => winch_table(&a),
        Some(Command::Scenario(a)) => commands::scenario::run(&a),
        Some(Command::Compare(a)) => compare(&a),
        Some(Command::Check(a)) => check(&a),
        Some(Command::Sweep(a)) => commands::sweep::run(&a),
        Some(Command::Optimize(a)) => commands::optimize::run(&a),
        Some(Command::Workspace(a)) => commands::workspace::run(&a),
        Some(Command::Pose(a)) => commands::pose::run(&a),
        Some(Command::Interference(a)) => commands::interference::run(&a),
        Some(Command::Animate(a)) => commands::animate::run(&a),
        Some(Command::Import(a)) => commands::import::run(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<VerdictStatus>().is_some() => {
            ExitCode::from(e.downcast_ref::<VerdictStatus>().map_or(1, |v| v.0))
        }
        Err(e) => {
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("error: {msg}");
            // 2 for a usage error (a bad option), 1 for a runtime failure.
            ExitCode::from(commands::sweep::exit_status(&e))
        }
    }
}

/// Run a model with a progress bar that appears only for runs longer than a
/// second, and only on a terminal.
fn run_with_bar(model: &sim::Model, label: &str) -> RunOutput {
    let total_ms = (model.t_end_s * 1e3).round().max(1.0) as u64;
    let bar = indicatif::ProgressBar::hidden();
    bar.set_length(total_ms);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} ms simulated, {elapsed} (eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_message(label.to_string());
    let start = Instant::now();
    let mut shown = false;
    let progress = sim::Progress(|t: f64| {
        if !shown && start.elapsed() > Duration::from_secs(1) {
            shown = true;
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
        if shown {
            bar.set_position((t * 1e3) as u64);
        }
    });
    // The recorder last, so that it keeps the samples without a copy.
    let mut observer = (progress, sim::TraceRecorder::for_model(model));
    let mut out = sim::run_observed(model, None, &mut observer);
    out.trace = std::mem::take(&mut observer.1.trace);
    bar.finish_and_clear();
    out
}

fn simulate(args: &SimulateArgs) -> Result<()> {
    let (sc, text) = args.scenario.load()?;
    let model = sc.build()?;
    // Held until the outputs are written: a second run into the same
    // directory refuses, so that no file set mixes two runs. Taking it also
    // removes the temporary files of killed runs.
    let lock = OutDirLock::acquire(&args.out)?;
    let out = run_with_bar(&model, &sc.name);
    // At the output interval, as `cprrm check` samples by default: the two
    // print the same text. A run stopped by an error is checked up to the
    // time it reached (the sample count says so): a run refused at t = 0
    // (a trace too large for memory) is not made to wait for a check of
    // its whole duration.
    let checked = if out.error.is_some() && out.summary.t_reached_s < model.t_end_s {
        let mut reached = model.clone();
        reached.t_end_s = out.summary.t_reached_s.max(model.dt_out_s);
        reference_check(&sc, &reached, model.dt_out_s)?
    } else {
        reference_check(&sc, &model, model.dt_out_s)?
    };
    let words = format!("{}\n{checked}\n", out.summary);
    write_run_outputs(
        &args.out,
        &sc,
        &text,
        &model,
        &out,
        &checked,
        !args.no_figures,
        &words,
    )?;
    drop(lock);
    if !args.quiet {
        emit(&format!("{words}wrote {}\n", args.out.display()))?;
    }
    if let Some(e) = &out.error {
        if args.exit_status_from_verdict {
            eprintln!(
                "error: {e} (the trace up to t = {:.4} s is in {})",
                out.summary.t_reached_s,
                args.out.join("trace.csv").display()
            );
            return Err(VerdictStatus(verdict_status(sim::Verdict::Failed)).into());
        }
        bail!(
            "{e} (the trace up to t = {:.4} s is in {})",
            out.summary.t_reached_s,
            args.out.join("trace.csv").display()
        );
    }
    if args.exit_status_from_verdict && out.summary.verdict != sim::Verdict::Ok {
        return Err(VerdictStatus(verdict_status(out.summary.verdict)).into());
    }
    Ok(())
}

/// The reference check of a scenario's model every `dt` [s], with the
/// scenario's tension limits and the controller's distribution method.
fn reference_check(
    sc: &Scenario,
    model: &sim::Model,
    dt: f64,
) -> Result<cprrm::check::CheckReport> {
    let lim = sc.tension_limits()?;
    let limits = cprrm::tension::TensionLimits::new(
        lim.iter().map(|l| l.0).collect::<Vec<_>>().into(),
        lim.iter().map(|l| l.1).collect::<Vec<_>>().into(),
    )
    .map_err(|e| anyhow::anyhow!("tension limits: {e}"))?;
    Ok(cprrm::check::check_reference(
        model,
        dt,
        &sc.controller.tension_method.method(),
        &limits,
    )?)
}

/// `cprrm check`: the reference against the limits, before running it.
fn check(args: &CheckArgs) -> Result<()> {
    let (sc, _) = args.scenario.load()?;
    let model = sc.build()?;
    let dt = match args.dt {
        Some(dt) if !(dt.is_finite() && dt > 0.0) => bail!("--dt must be > 0 s, got {dt}"),
        Some(dt) => dt,
        None => model.dt_out_s,
    };
    let report = reference_check(&sc, &model, dt)?;
    if args.json {
        emit(&format!("{}\n", serde_json::to_string_pretty(&report)?))?;
    } else {
        emit(&format!("{report}\n"))?;
    }
    Ok(())
}

/// Whether `sc` is the paper's case study: its robot, drums and reference
/// (the formulation, cable model, controller and output may differ), so
/// that its region timeline can be set against the paper's Section 4.
fn is_paper_case(sc: &Scenario) -> bool {
    let p = Scenario::paper();
    sc.robot == p.robot
        && sc.workspace == p.workspace
        && sc.cable == p.cable
        && sc.winch == p.winch
        && sc.carrier == p.carrier
        && sc.trajectory == p.trajectory
}

/// Write trace.csv, summary.json, the figures and report.html of one run
/// (`words`: the summary as printed, for the report).
// One call site; the arguments are the run's parts, named.
#[allow(clippy::too_many_arguments)]
fn write_run_outputs(
    dir: &Path,
    sc: &Scenario,
    scenario_text: &str,
    model: &sim::Model,
    out: &RunOutput,
    checked: &cprrm::check::CheckReport,
    with_figures: bool,
    words: &str,
) -> Result<()> {
    atomic_write(&dir.join("trace.csv"), trace_csv(&out.trace).as_bytes())?;
    let mut json = serde_json::to_value(&out.summary)?;
    json["reference_check"] = serde_json::to_value(checked)?;
    atomic_write(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    if with_figures && !out.trace.samples.is_empty() {
        let figs = figures::write_run_figures(
            dir,
            &[Run {
                label: &sc.name,
                trace: &out.trace,
            }],
            &RobotSketch::of(model),
        )?;
        let animation = cprrm_cli::animate::Animation::new(
            cprrm_cli::animate::Robot::from_geometry(
                &model.dynamics.kin.geometry,
                model.platform.is_some(),
            ),
            cprrm_cli::animate::Motion::from_trace(&out.trace)?,
        )?;
        report::write_report(
            &dir.join("report.html"),
            &report::RunReport {
                title: &format!("cprrm: {}", sc.name),
                summary: &out.summary,
                summary_text: words,
                figures: &figs,
                scenario_toml: scenario_text,
                paper_case: is_paper_case(sc),
                animation: Some(&animation),
            },
        )?;
    }
    Ok(())
}

fn winch_table(args: &WinchArgs) -> Result<()> {
    if !args.from.is_finite() {
        bail!(
            "--from must be a finite angle [rad], got {}",
            format_number(args.from)
        );
    }
    if args.from < 0.0 {
        bail!(
            "--from must be >= 0 rad (the cable's attachment point; 0 = fully unwound), got {}",
            format_number(args.from)
        );
    }
    if args.points < 2 {
        bail!("--points must be >= 2, got {}", args.points);
    }
    let sc = match (&args.scenario, &args.preset) {
        (Some(path), _) => Scenario::from_file(path)?,
        (None, Some(name)) => Scenario::preset(name)?.0,
        (None, None) => Scenario::paper(),
    };
    let winches = sc.winch_models()?;
    let n = winches.len();
    if !(1..=n).contains(&args.winch) {
        bail!(
            "--winch must be 1 to {n} (the robot's {n} cables, one winch each), got {}",
            args.winch
        );
    }
    let w = &winches[args.winch - 1];
    let to = args.to.unwrap_or_else(|| w.theta_max());
    if !to.is_finite() {
        bail!(
            "--to must be a finite angle [rad], got {}",
            format_number(to)
        );
    }
    if to <= args.from {
        bail!(
            "--to must be > --from ({}), got {}",
            format_number(args.from),
            format_number(to)
        );
    }
    if to > w.theta_max() {
        bail!(
            "--to = {to} rad exceeds the capacity of winch {} ({:.6} rad, {} layers)",
            args.winch,
            w.theta_max(),
            w.layers()
        );
    }
    let mut s = String::from("theta,u,R,dR_dtheta,lw,dlw_dtheta,gamma,wound,region\n");
    for k in 0..args.points {
        let th = args.from + (to - args.from) * k as f64 / (args.points - 1) as f64;
        let st = w
            .eval(th)
            .with_context(|| format!("winch {}", args.winch))?;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{}",
            st.theta, st.u, st.r, st.dr, st.lw, st.dlw, st.gamma, st.s, st.region
        );
    }
    emit(&s)
}

/// One variant of a comparison: a label and the scenario overrides.
struct Variant {
    label: String,
    sets: Vec<(String, String)>,
}

fn compare(args: &CompareArgs) -> Result<()> {
    let (base, _) = args.scenario.load()?;
    let base_model = base.build()?;
    let mut groups: Vec<(&str, Vec<Variant>)> = Vec::new();
    let what = args.what.as_str();
    if !matches!(what, "winches" | "formulations" | "all") {
        bail!("--what must be `winches`, `formulations` or `all`, got `{what}`");
    }
    if let Some(list) = &args.controllers {
        let mut variants = Vec::new();
        for name in list.split(',').map(str::trim) {
            if !ControllerKind::ALL.iter().any(|k| k.as_str() == name) {
                bail!(
                    "--controllers: `{name}` is not a controller; the controllers are {}",
                    ControllerKind::ALL.map(|k| k.as_str()).join(", ")
                );
            }
            variants.push(Variant {
                label: name.to_string(),
                sets: vec![("controller.kind".into(), name.to_string())],
            });
        }
        groups.push(("controllers", variants));
    }
    if args.controllers.is_none() && (what == "winches" || what == "all") {
        // The single-layer drum gets each winch table's starting moment arm
        // (that of its first cable), so all three drums start from the same
        // radius.
        let mut single = vec![("winch.kind".to_string(), "single-layer".to_string())];
        let n = base_model.n_cables();
        for j in 0..base.winch.len().max(1) {
            let i = j.min(n - 1);
            let st = base_model.dynamics.kin.eval(i, base_model.theta0[i])?;
            single.push((format!("winch[{}].r0_m", j + 1), format!("{}", st.r)));
        }
        groups.push((
            "winches",
            vec![
                Variant {
                    label: "two-cylinder".into(),
                    sets: vec![("winch.kind".into(), "two-cylinder".into())],
                },
                Variant {
                    label: "standard multi-layer".into(),
                    sets: vec![("winch.kind".into(), "multilayer".into())],
                },
                Variant {
                    label: "single-layer".into(),
                    sets: single,
                },
            ],
        ));
    }
    if args.controllers.is_none() && (what == "formulations" || what == "all") {
        // The literal eq. (41) map exists for the paper's 3-cable CPRRM only.
        let literal = base_model.dynamics.kin.geometry.is_cprrm();
        if !literal {
            eprintln!(
                "note: formulation `paper` (the literal eq. (41) map) is defined only for the paper's 3-cable CPRRM; compared: exact, paper-vw"
            );
        }
        let formulations: &[&str] = if literal {
            &["exact", "paper-vw", "paper"]
        } else {
            &["exact", "paper-vw"]
        };
        groups.push((
            "formulations",
            formulations
                .iter()
                .map(|f| Variant {
                    label: (*f).to_string(),
                    sets: vec![("model.formulation".into(), (*f).to_string())],
                })
                .collect(),
        ));
    }
    let sketch = RobotSketch::of(&base_model);
    for (group, variants) in groups {
        let dir = args.out.join(group);
        let _lock = OutDirLock::acquire(&dir)?;
        let mut outs = Vec::new();
        for v in &variants {
            let mut sc = base.clone();
            for (k, val) in &v.sets {
                sc.set(k, val)
                    .with_context(|| format!("variant {}", v.label))?;
            }
            let model = sc.build().with_context(|| format!("variant {}", v.label))?;
            let out = run_with_bar(&model, &v.label);
            outs.push((v.label.clone(), sc, out));
        }
        let runs: Vec<Run> = outs
            .iter()
            .filter(|(_, _, o)| !o.trace.samples.is_empty())
            .map(|(l, _, o)| Run {
                label: l,
                trace: &o.trace,
            })
            .collect();
        let figs = figures::write_run_figures(&dir, &runs, &sketch)?;
        // A platform's runs also report the orientation error.
        let platform = outs
            .iter()
            .any(|(_, _, o)| o.summary.max_orientation_error_rad.is_some());
        let mut columns: Vec<String> = [
            "variant",
            "completed",
            "verdict",
            "max |p err| [mm]",
            "max |u| [V]",
            "min T [N]",
            "negative/slack [s]",
            "region switches",
            "layer changes",
            "max R jump [m]",
            "error",
            "verdict reasons",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        if platform {
            columns.insert(4, "max orientation err [mrad]".into());
        }
        let mut rows = Vec::new();
        let mut text = String::new();
        for (label, _, o) in &outs {
            let s = &o.summary;
            let umax = s.max_abs_voltage_v.iter().copied().fold(0.0, f64::max);
            let tmin = s
                .min_tension_n
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            let jump = max_radius_jump(&o.trace);
            let orient = s
                .max_orientation_error_rad
                .map(|e| format!(", max orientation err {:.4} mrad", e * 1e3))
                .unwrap_or_default();
            let mut row = vec![
                label.clone(),
                s.completed.to_string(),
                s.verdict.as_str().to_string(),
                format!("{:.4}", s.max_position_error_m * 1e3),
                format!("{umax:.3}"),
                format!("{tmin:.4}"),
                format!("{:.3}", s.time_negative_or_slack_s),
                s.region_switches.to_string(),
                s.layer_changes.to_string(),
                format!("{jump:e}"),
                s.error.clone().unwrap_or_default(),
                s.verdict_reasons.join("; "),
            ];
            if platform {
                row.insert(
                    4,
                    s.max_orientation_error_rad
                        .map(|e| format!("{:.4}", e * 1e3))
                        .unwrap_or_default(),
                );
            }
            rows.push(row);
            let _ = writeln!(
                text,
                "{group}/{label}: {}, max |p err| {:.4} mm{orient}, max |u| {umax:.3} V, min T {tmin:.4} N, largest step in R between samples {jump:.5} m{}",
                s.verdict.as_str(),
                s.max_position_error_m * 1e3,
                s.error.as_ref().map(|e| format!(", stopped: {e}")).unwrap_or_default()
            );
            for r in &s.verdict_reasons {
                let _ = writeln!(text, "  - {r}");
            }
        }
        let page = report::Page {
            title: &format!("cprrm compare: {group}"),
            sections: vec![
                report::Section::Text {
                    heading: "Summary",
                    text: &text,
                },
                report::Section::Table {
                    heading: "Variants",
                    columns: &columns,
                    rows: &rows,
                },
                report::Section::Figures {
                    heading: "Overlays",
                    figures: &figs,
                },
            ],
        };
        report::write_page(&dir.join("compare.html"), &page)?;
        let csv = std::iter::once(columns.join(","))
            .chain(
                rows.iter()
                    .map(|r| r.iter().map(|c| csv_field(c)).collect::<Vec<_>>().join(",")),
            )
            .collect::<Vec<_>>()
            .join("\n")
            + "\n";
        atomic_write(&dir.join("compare.csv"), csv.as_bytes())?;
        if !args.quiet {
            emit(&format!("{text}wrote {}\n", dir.display()))?;
        }
    }
    Ok(())
}

/// Quote a CSV field if needed.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Largest change of any moment arm between consecutive samples [m]: one
/// cable diameter for a jumping drum, tiny for a smooth one.
fn max_radius_jump(trace: &Trace) -> f64 {
    trace
        .samples
        .windows(2)
        .flat_map(|w| (0..3).map(move |i| (w[1].r[i] - w[0].r[i]).abs()))
        .fold(0.0, f64::max)
}
