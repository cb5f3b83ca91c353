//! `cprrm optimize`: choose scenario values by CMA-ES with IPOP restarts
//! against a metric, under constraints, resumably.
//!
//! The search and its numbers come from [`cprrm_scenario::optimize`]; this module
//! adds the command line, the progress bar and the files: `history.csv`
//! (plain CSV, one row per evaluation) with its identity in
//! `optimize.json`, `best.toml`, `convergence.svg/png`, the start and best
//! designs' run figures and `optimize.html`.

use std::fmt::Write as _;
use std::fs::OpenOptions;
use std::io::{Read, Seek, SeekFrom, Write as _};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use cprrm::sim::{self, Verdict};
use cprrm_scenario::optimize::{
    self, Constraint, Ending, Evaluation, Metric, Objective, Problem, Sense, Settings, Variable,
};
use cprrm_scenario::Scenario;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::sweep::{load_base_or_preset, print_stdout, usage, MAX_THREADS};
use crate::figures::{self, RobotSketch, Run};
use crate::output::{atomic_write, OutDirLock};
use crate::report::{self, Page, Section};

/// The long help after the options.
const AFTER_LONG_HELP: &str = "\
Variables: each --vary KEYS=LO:HI is one design variable with its bounds, in
the keys' unit. KEYS is any numeric scenario key, as for `cprrm simulate
--set` (`controller.kp`, `winch.r0_m` for all winches, `gear.ratio`), or an
element of an array key, 0-based (`cable[1].anchor_m[2]` is the z of cable
1's anchor). Ties: one variable sets several keys to the same value, listed
with commas (`controller.kp,controller.ki=1:50`) or with a 1-based index range
(`cable[1..4].anchor_m[2]=-0.2:0.0` moves the four anchors' heights together).
Integer keys (`winch.layers`) take integer values.

Objective: --minimize or --maximize a metric or a weighted sum of metrics,
`--minimize '1000*max_position_error_m + 0.1*peak_current_a'`. The metrics:
  max_position_error_m, rms_position_error_m, max_theta_error_rad,
  max_abs_voltage_v, time_saturated_s, peak_current_a, rms_current_a,
  energy_j (int sum_i max(u_i i_i, 0) dt: what the supplies give; braking
  is not fed back), min_tension_n, min_tension_margin_n (min of T_i - T_min,i),
  time_negative_or_slack_s, region_switches (all from a simulation), and,
  without a simulation: workspace_volume_m3 (as `cprrm workspace` computes it,
  on --workspace-resolution cells per axis) and reference_cost_n2 (CASPR's
  inverse-dynamics cost: sum over the reference samples of `cprrm check` of
  sum_i T_i^2).

Feasibility: a design is feasible when its verdict is no worse than --verdict
(default ok; `none` drops it, and then no simulation runs unless a metric
needs one), every --constraint METRIC<=VALUE / METRIC>=VALUE holds, and with
--check the reference check passes. Ranking is feasibility first: every
feasible design ranks above every infeasible one (those by their total
violation), so an infeasible design is never the best; no penalty weight.

Search: CMA-ES (own implementation, ask/tell) in the box scaled to [0,1]^d,
from the start design (evaluation 0: the base scenario's values) with a step
of 0.3 of each range; IPOP restarts (twice the population, a random mean)
when it converges or stagnates. The generation's designs are evaluated in
parallel on --threads; history.csv does not depend on the thread count.

Output in --out: history.csv (one row per evaluation: index, restart,
generation, the variables, objective, feasible, violation, verdict, check,
every metric, verdict_reasons, error; a plain CSV, pandas.read_csv reads it),
optimize.json (the problem's identity, for --resume), best.toml (the complete
best scenario: `cprrm simulate --scenario best.toml` reproduces its metrics),
convergence.svg/png, figures/ (the start and best designs' runs overlaid),
optimize.html, and with --pareto (an objective of two terms) pareto.csv and
pareto.svg/png: the non-dominated feasible evaluations over the two metrics. A killed run continues with the same command and --resume:
history.csv is replayed, so the optimiser reaches exactly the state it had,
and the run ends as an uninterrupted one would (a larger --budget or
--max-time continues a finished one).

Examples:
    cprrm optimize --vary controller.kp=10:300 --vary controller.ki=0:100 \\
        --vary controller.kd=0.1:5 --minimize max_position_error_m \\
        --verdict warnings --constraint time_saturated_s<=0 --budget 120
    cprrm optimize --preset camera4 --vary 'cable[1..4].anchor_m[2]=-0.2:0.0' \\
        --vary winch.r0_m=0.012:0.03 --vary gear.ratio=1:5 \\
        --maximize workspace_volume_m3 --constraint peak_current_a<=5";

/// Options of `cprrm optimize`.
#[derive(Args, Debug, Clone)]
#[command(after_long_help = AFTER_LONG_HELP)]
pub struct OptimizeArgs {
    /// Base scenario TOML file [default: the embedded paper case study].
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    pub scenario: Option<PathBuf>,
    /// A built-in scenario instead of a file (help: the preset table).
    #[arg(long, value_name = "NAME", help = super::scenario::preset_help())]
    pub preset: Option<String>,
    /// Override a key of the base scenario, `--set simulation.duration_s=2`.
    /// Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// A design variable `KEYS=LO:HI` (see `--help`: ties, elements,
    /// integers). Repeatable.
    #[arg(long = "vary", value_name = "KEYS=LO:HI", required = true)]
    pub vary: Vec<String>,
    /// Minimise a metric or a weighted sum `W1*M1 + W2*M2`.
    #[arg(
        long,
        value_name = "METRIC",
        conflicts_with = "maximize",
        required_unless_present = "maximize"
    )]
    pub minimize: Option<String>,
    /// Maximise a metric or a weighted sum.
    #[arg(long, value_name = "METRIC")]
    pub maximize: Option<String>,
    /// A bound `METRIC<=VALUE` or `METRIC>=VALUE`, in the metric's unit.
    /// Repeatable.
    #[arg(long = "constraint", value_name = "METRIC<=VALUE")]
    pub constraint: Vec<String>,
    /// The worst verdict accepted: `ok` (default), `warnings`, `failed`
    /// (any run), or `none` (no verdict constraint).
    #[arg(long, value_name = "LEVEL", default_value = "ok", value_parser = ["ok", "warnings", "failed", "none"])]
    pub verdict: String,
    /// Also require the reference check (`cprrm check`) to pass.
    #[arg(long)]
    pub check: bool,
    /// Evaluations at most, the start design included.
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub budget: usize,
    /// Wall-time budget [s]: no new generation starts after it (resume
    /// with --resume) [default: none].
    #[arg(long, value_name = "SECONDS")]
    pub max_time: Option<f64>,
    /// Seed of the optimiser's random numbers.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Population of the first CMA-ES run [default: 4 + floor(3 ln d)].
    #[arg(long, value_name = "N")]
    pub lambda: Option<usize>,
    /// Cells per axis of the workspace volume's grid (workspace_volume_m3).
    #[arg(long, value_name = "N", default_value_t = optimize::DEFAULT_WORKSPACE_RESOLUTION)]
    pub workspace_resolution: usize,
    /// Evaluations in parallel (worker threads), 1 to 256; history.csv
    /// does not depend on it [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Continue a killed (or finished) run in --out: replay history.csv
    /// (refused if optimize.json is of another problem or seed).
    #[arg(long)]
    pub resume: bool,
    /// With an objective of two terms (`--minimize 'a + b'`): also write
    /// the non-dominated front of the feasible evaluations over the two
    /// metrics (each in the objective's sense) as pareto.csv and
    /// pareto.svg/png. The search itself minimises the weighted sum; vary
    /// the weights to move along the front.
    #[arg(long)]
    pub pareto: bool,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out/optimize")]
    pub out: PathBuf,
    /// Print neither the progress bar nor the summary.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The problem of the options, checked before any evaluation.
///
/// # Errors
/// A usage error naming the option and the key or metric.
pub fn problem_of(a: &OptimizeArgs) -> Result<Problem> {
    let vars = a
        .vary
        .iter()
        .map(|t| Variable::parse(t))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| usage(e.to_string()))?;
    let objective = match (&a.minimize, &a.maximize) {
        (Some(t), None) => Objective::parse(Sense::Minimize, t),
        (None, Some(t)) => Objective::parse(Sense::Maximize, t),
        _ => return Err(usage("give one of --minimize METRIC or --maximize METRIC")),
    }
    .map_err(|e| usage(e.to_string()))?;
    let constraints = a
        .constraint
        .iter()
        .map(|t| Constraint::parse(t))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| usage(e.to_string()))?;
    let verdict = match a.verdict.as_str() {
        "ok" => Some(Verdict::Ok),
        "warnings" => Some(Verdict::Warnings),
        "failed" => Some(Verdict::Failed),
        _ => None,
    };
    if a.budget == 0 {
        return Err(usage("--budget must be >= 1 evaluation, got 0"));
    }
    if let Some(t) = a.max_time {
        if !(t.is_finite() && t > 0.0) {
            return Err(usage(format!("--max-time must be > 0 s, got {t}")));
        }
    }
    if let Some(l) = a.lambda {
        if !(2..=100_000).contains(&l) {
            return Err(usage(format!("--lambda must be in 2..=100000, got {l}")));
        }
    }
    if a.pareto && objective.terms.len() != 2 {
        return Err(usage(format!(
            "--pareto needs an objective of two metrics (`--minimize 'a + b'`), got {} term{}",
            objective.terms.len(),
            if objective.terms.len() == 1 { "" } else { "s" }
        )));
    }
    let base = load_base_or_preset(a.scenario.as_deref(), a.preset.as_deref(), &a.set)?;
    Problem::new(
        base,
        vars,
        objective,
        constraints,
        verdict,
        a.check,
        a.workspace_resolution,
    )
    .map_err(|e| usage(e.to_string()))
}

/// The columns of history.csv.
pub fn history_header(problem: &Problem) -> Vec<String> {
    let mut cols: Vec<String> = ["index", "restart", "generation"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    cols.extend(problem.variables.iter().map(|v| v.name.clone()));
    cols.extend(
        ["objective", "feasible", "violation", "verdict", "check"]
            .iter()
            .map(|s| s.to_string()),
    );
    cols.extend(Metric::ALL.iter().map(|m| m.name().to_string()));
    cols.push("verdict_reasons".into());
    cols.push("error".into());
    cols
}

fn float_cell(x: Option<f64>) -> String {
    x.filter(|v| v.is_finite())
        .map(|v| format!("{v}"))
        .unwrap_or_default()
}

/// One row of history.csv (the cells; see [`history_header`]).
pub fn history_cells(e: &Evaluation) -> Vec<String> {
    let one_line = |t: &str| t.replace(['\r', '\n'], " ");
    let mut c = vec![
        e.index.to_string(),
        e.restart.to_string(),
        e.generation.to_string(),
    ];
    c.extend(e.values.iter().cloned());
    c.push(float_cell(e.objective));
    c.push(e.feasible.to_string());
    c.push(format!("{}", e.violation));
    c.push(e.verdict.map(|v| v.to_string()).unwrap_or_default());
    c.push(
        e.check_passes
            .map(|p| if p { "pass" } else { "fail" }.to_string())
            .unwrap_or_default(),
    );
    c.extend(e.metrics.iter().map(|m| float_cell(*m)));
    c.push(one_line(&e.verdict_reasons.join("; ")));
    c.push(one_line(e.error.as_deref().unwrap_or("")));
    c
}

fn csv_line(cells: &[String]) -> String {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    w.write_record(cells).expect("writing to memory");
    String::from_utf8(w.into_inner().expect("in memory")).expect("UTF-8 cells")
}

/// Read history.csv back into evaluations (which [`optimize::run`] judges
/// again). `text` must hold whole lines (a torn last line cut off).
fn read_history(name: &str, text: &str, problem: &Problem) -> Result<Vec<Evaluation>> {
    let header = history_header(problem);
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let got: Vec<String> = r
        .headers()
        .with_context(|| format!("--resume: {name}: cannot read the header"))?
        .iter()
        .map(str::to_string)
        .collect();
    if got != header {
        bail!("--resume: {name}:1: the header is not this problem's (other variables?)");
    }
    let nv = problem.variables.len();
    let mut out = Vec::new();
    for (k, rec) in r.records().enumerate() {
        let line = k + 2;
        let rec = rec.map_err(|e| anyhow!("--resume: {name}:{line}: {e}"))?;
        let bad = |what: &str| anyhow!("--resume: {name}:{line}: {what}");
        let cell = |i: usize| rec.get(i).unwrap_or("");
        let num = |i: usize| -> Result<Option<f64>> {
            let c = cell(i);
            if c.is_empty() {
                return Ok(None);
            }
            c.parse::<f64>()
                .map(Some)
                .map_err(|_| bad(&format!("{} = `{c}` is not a number", header[i])))
        };
        let int = |i: usize| -> Result<usize> {
            cell(i)
                .parse::<usize>()
                .map_err(|_| bad(&format!("{} = `{}` is not a count", header[i], cell(i))))
        };
        let index = int(0)?;
        if index != k {
            bail!("--resume: {name}:{line}: evaluation {index} where {k} was expected (the file is not a history in order)");
        }
        let values: Vec<String> = (0..nv).map(|j| cell(3 + j).to_string()).collect();
        let x = values
            .iter()
            .enumerate()
            .map(|(j, v)| {
                v.parse::<f64>()
                    .map_err(|_| bad(&format!("{} = `{v}` is not a number", header[3 + j])))
            })
            .collect::<Result<Vec<_>>>()?;
        let at = 3 + nv;
        let verdict = match cell(at + 3) {
            "" => None,
            "ok" => Some(Verdict::Ok),
            "warnings" => Some(Verdict::Warnings),
            "failed" => Some(Verdict::Failed),
            other => {
                return Err(bad(&format!(
                    "verdict = `{other}` is not ok, warnings or failed"
                )))
            }
        };
        let check_passes = match cell(at + 4) {
            "" => None,
            "pass" => Some(true),
            "fail" => Some(false),
            other => return Err(bad(&format!("check = `{other}` is not pass or fail"))),
        };
        let m0 = at + 5;
        let metrics = (0..Metric::ALL.len())
            .map(|j| num(m0 + j))
            .collect::<Result<Vec<_>>>()?;
        let reasons = cell(m0 + Metric::ALL.len());
        let error = cell(m0 + Metric::ALL.len() + 1);
        out.push(Evaluation {
            index,
            restart: int(1)?,
            generation: int(2)?,
            x,
            values,
            metrics,
            verdict,
            verdict_reasons: if reasons.is_empty() {
                Vec::new()
            } else {
                reasons.split("; ").map(str::to_string).collect()
            },
            check_passes,
            error: (!error.is_empty()).then(|| error.to_string()),
            objective: None,
            violation: 0.0,
            feasible: false,
        });
    }
    Ok(out)
}

/// The identity sidecar's JSON.
fn identity_json(problem: &Problem, seed: u64, lambda: Option<usize>) -> serde_json::Value {
    serde_json::json!({
        "kind": "cprrm optimize",
        "version": env!("CARGO_PKG_VERSION"),
        "seed": seed,
        "lambda": lambda,
        "problem": problem.identity_text(),
    })
}

/// Run `cprrm optimize`.
///
/// # Errors
/// Bad options (usage errors naming the key or metric, before any
/// evaluation), an unreadable or foreign history with --resume, files that
/// cannot be written, or no feasible design in the budget.
pub fn run(a: &OptimizeArgs) -> Result<()> {
    let threads = match a.threads {
        Some(n) if n == 0 || n > MAX_THREADS => {
            return Err(usage(format!(
                "--threads must be in 1..={MAX_THREADS}, got {n}"
            )))
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get().min(MAX_THREADS)),
    };
    let problem = problem_of(a)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;
    // One run per --out at a time (a second, or a second --resume, is
    // refused naming the lock); held until the outputs are written.
    let _lock = OutDirLock::acquire(&a.out)?;
    let hist_path = a.out.join("history.csv");
    let id_path = a.out.join("optimize.json");
    let hist_name = hist_path.display().to_string();
    let identity = identity_json(&problem, a.seed, a.lambda);
    let header_line = csv_line(&history_header(&problem));

    let mut replay: Vec<Evaluation> = Vec::new();
    let mut file = if a.resume && hist_path.is_file() {
        let id_text = std::fs::read_to_string(&id_path).with_context(|| {
            format!(
                "--resume: cannot read {} (the run's identity)",
                id_path.display()
            )
        })?;
        let got: serde_json::Value = serde_json::from_str(&id_text)
            .map_err(|e| anyhow!("--resume: {}: {e}", id_path.display()))?;
        if got != identity {
            let what: Vec<&str> = ["version", "seed", "lambda", "problem"]
                .into_iter()
                .filter(|k| got.get(k) != identity.get(k))
                .collect();
            bail!(
                "--resume: {} is of another optimisation: {} differ{} (run it with its own --out)",
                a.out.display(),
                what.join(", "),
                if what.len() == 1 { "s" } else { "" }
            );
        }
        let mut f = OpenOptions::new()
            .read(true)
            .write(true)
            .open(&hist_path)
            .with_context(|| format!("cannot open {hist_name}"))?;
        let mut text = String::new();
        f.read_to_string(&mut text)
            .with_context(|| format!("--resume: cannot read {hist_name} (not UTF-8?)"))?;
        // A kill can leave a torn last line: drop it, it runs again.
        let whole = text.rfind('\n').map_or(0, |i| i + 1);
        if whole < text.len() {
            text.truncate(whole);
            f.set_len(whole as u64)
                .with_context(|| format!("cannot cut {hist_name}'s torn last line"))?;
        }
        if text.is_empty() {
            f.write_all(header_line.as_bytes())?;
        } else {
            replay = read_history(&hist_name, &text, &problem)?;
        }
        f.seek(SeekFrom::End(0))?;
        f
    } else {
        if hist_path.exists() && !a.resume {
            bail!("{hist_name} exists: continue that run with --resume, or choose another --out");
        }
        atomic_write(&id_path, format!("{identity:#}\n").as_bytes())?;
        let mut f = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&hist_path)
            .with_context(|| format!("cannot create {hist_name}"))?;
        f.write_all(header_line.as_bytes())
            .with_context(|| format!("cannot write {hist_name}"))?;
        f
    };

    let settings = Settings {
        seed: a.seed,
        budget: a.budget,
        lambda: a.lambda,
    };
    let bar = ProgressBar::with_draw_target(
        Some(a.budget as u64),
        if a.quiet {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        },
    );
    bar.set_style(
        ProgressStyle::with_template(
            "optimize [{bar:30}] {pos}/{len} evaluations, {elapsed} (eta {eta}) best {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_message("-");
    let start = Instant::now();
    let deadline = a.max_time.map(Duration::from_secs_f64);
    let mut write_error: Option<anyhow::Error> = None;
    let mut best_so_far: Option<(u8, f64, f64)> = None;
    let mut note_best = |batch: &[Evaluation], bar: &ProgressBar| {
        for e in batch {
            if let (true, Some(f)) = (e.feasible, e.objective) {
                let k = problem.rank_key(e);
                if best_so_far.is_none_or(|b| (k.0, k.1) < (b.0, b.1)) {
                    best_so_far = Some((k.0, k.1, f));
                    bar.set_message(format!("{f:.6e}"));
                }
            }
        }
        bar.inc(batch.len() as u64);
    };
    note_best(&replay, &bar);
    let outcome = pool.install(|| {
        optimize::run(
            &problem,
            &settings,
            &replay,
            &|| deadline.is_some_and(|d| start.elapsed() > d),
            &mut |batch| optimize::evaluate_batch(&problem, batch),
            &mut |fresh| {
                let mut text = String::new();
                for e in fresh {
                    text.push_str(&csv_line(&history_cells(e)));
                }
                // One write per generation: a kill leaves whole rows and at
                // most one torn line.
                if let Err(e) = file.write_all(text.as_bytes()) {
                    write_error =
                        Some(anyhow::Error::new(e).context(format!("cannot write {hist_name}")));
                    return false;
                }
                note_best(fresh, &bar);
                true
            },
        )
    });
    bar.finish_and_clear();
    if let Some(e) = write_error {
        return Err(e.context("the optimisation stopped (continue it with --resume)"));
    }
    let outcome = outcome.map_err(|e| anyhow!("--resume: {hist_name}: {e}"))?;
    drop(file);
    let wall_s = start.elapsed().as_secs_f64();
    let history = &outcome.history;
    let start_eval = &history[0];
    let best = outcome.best(&problem);
    let mut text = summary_text(&problem, &outcome, best, wall_s, threads);
    let mut wrote = vec![hist_name.clone()];
    if let Some(b) = best {
        let best_sc = problem
            .scenario_at(&b.x)
            .map_err(|e| anyhow!("the best design does not set: {e}"))?;
        let toml_path = a.out.join("best.toml");
        let head = format!(
            "# cprrm optimize: the best feasible design, evaluation {} of {} ({} = {})\n",
            b.index,
            history.len(),
            problem.objective.text(),
            float_cell(b.objective)
        );
        atomic_write(&toml_path, (head + &best_sc.to_toml_string()).as_bytes())?;
        wrote.push(toml_path.display().to_string());
        let figs = pool.install(|| write_figures(&a.out, &problem, history, start_eval, b))?;
        let mut figs = figs;
        if a.pareto {
            let (csv_path, fig) = write_pareto(&a.out, &problem, history)?;
            wrote.push(csv_path.display().to_string());
            figs.extend(fig);
        }
        let html = a.out.join("optimize.html");
        write_html(&html, &problem, &text, start_eval, b, &figs, &best_sc)?;
        wrote.push(html.display().to_string());
    }
    let _ = write!(text, "wrote {}", wrote.join(", "));
    if !a.quiet {
        print_stdout(&format!("{text}\n"))?;
    }
    if best.is_none() && outcome.ending == Ending::Budget {
        bail!(
            "no feasible design in {} evaluations (see the violation and verdict_reasons columns of {hist_name}); relax a constraint or --verdict, or widen the bounds",
            history.len()
        );
    }
    Ok(())
}

/// The non-dominated feasible evaluations over the objective's two
/// metrics (each minimised, or maximised with the objective's sense): no
/// other feasible evaluation is at least as good in both and better in
/// one. Sorted by the first metric; ties of both values keep the first.
pub fn pareto_front<'a>(problem: &Problem, history: &'a [Evaluation]) -> Vec<&'a Evaluation> {
    let sign = match problem.objective.sense {
        Sense::Minimize => 1.0,
        Sense::Maximize => -1.0,
    };
    let [(_, ma), (_, mb)] = problem.objective.terms[..] else {
        return Vec::new();
    };
    let (ia, ib) = (
        Metric::ALL.iter().position(|m| *m == ma).expect("a metric"),
        Metric::ALL.iter().position(|m| *m == mb).expect("a metric"),
    );
    let pts: Vec<(&Evaluation, f64, f64)> = history
        .iter()
        .filter(|e| e.feasible)
        .filter_map(|e| Some((e, sign * e.metrics[ia]?, sign * e.metrics[ib]?)))
        .collect();
    let mut front: Vec<(&Evaluation, f64, f64)> = pts
        .iter()
        .filter(|(e, a, b)| {
            !pts.iter().any(|(o, c, d)| {
                (c <= a && d <= b && (c < a || d < b)) || (c == a && d == b && o.index < e.index)
            })
        })
        .copied()
        .collect();
    front.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.index.cmp(&y.0.index)));
    front.into_iter().map(|(e, _, _)| e).collect()
}

/// pareto.csv and the front's figure.
fn write_pareto(
    out: &Path,
    problem: &Problem,
    history: &[Evaluation],
) -> Result<(PathBuf, Option<figures::Figure>)> {
    let front = pareto_front(problem, history);
    let (ma, mb) = (problem.objective.terms[0].1, problem.objective.terms[1].1);
    let at = |m: Metric| Metric::ALL.iter().position(|x| *x == m).expect("a metric");
    let mut cols = vec!["index".to_string()];
    cols.extend(problem.variables.iter().map(|v| v.name.clone()));
    cols.push(ma.name().into());
    cols.push(mb.name().into());
    let mut text = csv_line(&cols);
    let mut points = Vec::new();
    for e in &front {
        let (a, b) = (e.metrics[at(ma)], e.metrics[at(mb)]);
        let mut cells = vec![e.index.to_string()];
        cells.extend(e.values.iter().cloned());
        cells.push(float_cell(a));
        cells.push(float_cell(b));
        text.push_str(&csv_line(&cells));
        points.push((a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN)));
    }
    let path = out.join("pareto.csv");
    atomic_write(&path, text.as_bytes())?;
    let fig = if points.is_empty() {
        None
    } else {
        Some(figures::line_plot(
            out,
            "pareto",
            &format!(
                "Non-dominated feasible designs: {} against {}",
                mb.name(),
                ma.name()
            ),
            ma.name(),
            mb.name(),
            &[(format!("front ({} designs)", points.len()), points)],
        )?)
    };
    Ok((path, fig))
}

/// `name = value` of the variables of an evaluation.
fn design_label(problem: &Problem, e: &Evaluation) -> String {
    problem
        .variables
        .iter()
        .zip(&e.values)
        .map(|(v, x)| format!("{} = {x}", v.name))
        .collect::<Vec<_>>()
        .join(", ")
}

fn summary_text(
    problem: &Problem,
    o: &optimize::Outcome,
    best: Option<&Evaluation>,
    wall_s: f64,
    threads: usize,
) -> String {
    let mut s = String::new();
    let h = &o.history;
    let feasible = h.iter().filter(|e| e.feasible).count();
    let ending = match o.ending {
        Ending::Budget => "budget spent",
        Ending::Stopped => "stopped by --max-time (continue with --resume)",
        Ending::Aborted => "aborted",
    };
    let sense = match problem.objective.sense {
        Sense::Minimize => "minimize",
        Sense::Maximize => "maximize",
    };
    let _ = writeln!(
        s,
        "optimize: {sense} {}: {} evaluations ({} replayed), {feasible} feasible, {} restart{}, {ending}; {wall_s:.2} s wall on {threads} thread{}",
        problem.objective.text(),
        h.len(),
        o.replayed,
        o.restarts,
        if o.restarts == 1 { "" } else { "s" },
        if threads == 1 { "" } else { "s" }
    );
    let start = &h[0];
    let _ = writeln!(
        s,
        "start (evaluation 0: {}): {} = {}, {}",
        design_label(problem, start),
        problem.objective.text(),
        float_cell(start.objective),
        if start.feasible {
            "feasible".to_string()
        } else {
            format!("infeasible (violation {})", start.violation)
        }
    );
    match best {
        Some(b) => {
            let _ = write!(
                s,
                "best (evaluation {}: {}): {} = {}",
                b.index,
                design_label(problem, b),
                problem.objective.text(),
                float_cell(b.objective)
            );
            if let (Some(f0), Some(f1), true) = (start.objective, b.objective, start.feasible) {
                if f0 != 0.0 {
                    let _ = write!(
                        s,
                        " ({:+.1} % against the start)",
                        100.0 * (f1 - f0) / f0.abs()
                    );
                }
            }
            s.push('\n');
        }
        None => {
            let _ = writeln!(s, "no feasible design yet");
        }
    }
    s
}

/// The convergence figure and the start and best designs' run figures.
fn write_figures(
    out: &Path,
    problem: &Problem,
    history: &[Evaluation],
    start: &Evaluation,
    best: &Evaluation,
) -> Result<Vec<figures::Figure>> {
    let mut figs = Vec::new();
    let mut best_so_far: Option<(f64, f64)> = None;
    let mut points = Vec::new();
    for e in history {
        if let (true, Some(f)) = (e.feasible, e.objective) {
            let k = problem.rank_key(e).1;
            if best_so_far.is_none_or(|b| k < b.0) {
                best_so_far = Some((k, f));
            }
        }
        points.push(((e.index + 1) as f64, best_so_far.map_or(f64::NAN, |b| b.1)));
    }
    figs.push(figures::line_plot(
        out,
        "convergence",
        &format!(
            "Best feasible {} against evaluations",
            problem.objective.text()
        ),
        "evaluations [-]",
        &problem.objective.text(),
        &[("best feasible so far".to_string(), points)],
    )?);
    if problem.needs_simulation() {
        let record = |e: &Evaluation| -> Result<(sim::Trace, RobotSketch)> {
            let model = problem.scenario_at(&e.x)?.build()?;
            let (_, trace) =
                cprrm_scenario::sweep::run_model(e.index, e.values.clone(), &model, true, &mut ());
            Ok((trace.unwrap_or_default(), RobotSketch::of(&model)))
        };
        let (t0, _) = record(start)?;
        let (t1, sketch) = record(best)?;
        if !t0.samples.is_empty() && !t1.samples.is_empty() {
            let l0 = format!("start (evaluation {})", start.index);
            let l1 = format!("best (evaluation {})", best.index);
            let runs = [
                Run {
                    label: &l0,
                    trace: &t0,
                },
                Run {
                    label: &l1,
                    trace: &t1,
                },
            ];
            figs.extend(figures::write_run_figures(
                &out.join("figures"),
                &runs,
                &sketch,
            )?);
        }
    }
    Ok(figs)
}

fn write_html(
    path: &Path,
    problem: &Problem,
    summary: &str,
    start: &Evaluation,
    best: &Evaluation,
    figs: &[figures::Figure],
    best_sc: &Scenario,
) -> Result<()> {
    let mut problem_text = problem.identity_text();
    let _ = writeln!(
        problem_text,
        "\nfeasible: objective computed, verdict no worse than {}, every constraint held{}; feasible designs rank above infeasible ones",
        problem.verdict.map_or("(any)", Verdict::as_str),
        if problem.require_check { ", reference check passed" } else { "" }
    );
    let columns: Vec<String> = ["quantity", "start design", "best design"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut rows: Vec<Vec<String>> = vec![vec![
        "evaluation".into(),
        start.index.to_string(),
        best.index.to_string(),
    ]];
    for (j, v) in problem.variables.iter().enumerate() {
        rows.push(vec![
            v.name.clone(),
            start.values[j].clone(),
            best.values[j].clone(),
        ]);
    }
    rows.push(vec![
        format!("objective: {}", problem.objective.text()),
        float_cell(start.objective),
        float_cell(best.objective),
    ]);
    rows.push(vec![
        "feasible".into(),
        start.feasible.to_string(),
        best.feasible.to_string(),
    ]);
    let verdict = |e: &Evaluation| e.verdict.map(|v| v.to_string()).unwrap_or_default();
    rows.push(vec!["verdict".into(), verdict(start), verdict(best)]);
    for (k, m) in Metric::ALL.iter().enumerate() {
        if start.metrics[k].is_some() || best.metrics[k].is_some() {
            rows.push(vec![
                m.name().to_string(),
                float_cell(start.metrics[k]),
                float_cell(best.metrics[k]),
            ]);
        }
    }
    rows.push(vec![
        "verdict reasons".into(),
        start.verdict_reasons.join("; "),
        best.verdict_reasons.join("; "),
    ]);
    let toml = best_sc.to_toml_string();
    let title = format!("cprrm optimize: {}", problem.base.name);
    report::write_page(
        path,
        &Page {
            title: &title,
            sections: vec![
                Section::Text {
                    heading: "Summary",
                    text: summary,
                },
                Section::Text {
                    heading: "Problem",
                    text: &problem_text,
                },
                Section::Table {
                    heading: "Start and best designs",
                    columns: &columns,
                    rows: &rows,
                },
                Section::Figures {
                    heading: "Figures (convergence; the start and best designs' runs overlaid)",
                    figures: figs,
                },
                Section::Code {
                    heading: "Best scenario (best.toml)",
                    text: &toml,
                },
            ],
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_front_holds_exactly_the_non_dominated_feasible_designs() {
        let vars = vec![Variable::parse("controller.kp=10:300").unwrap()];
        let p = Problem::new(
            Scenario::paper(),
            vars,
            Objective::parse(Sense::Minimize, "max_position_error_m + peak_current_a").unwrap(),
            vec![],
            None,
            false,
            4,
        )
        .unwrap();
        let (ie, ic) = (0, 5);
        assert_eq!(Metric::ALL[ie], Metric::MaxPositionError);
        assert_eq!(Metric::ALL[ic], Metric::PeakCurrent);
        // (error, current, feasible): 1 and 3 are dominated by 0; 4 is
        // infeasible though it would dominate all.
        let pts = [
            (1.0, 3.0, true),
            (2.0, 3.5, true),
            (2.0, 1.0, true),
            (3.0, 3.0, true),
            (0.1, 0.1, false),
            (0.5, 5.0, true),
        ];
        let h: Vec<Evaluation> = pts
            .iter()
            .enumerate()
            .map(|(i, &(e, c, f))| {
                let mut ev = optimize::Evaluation::from_record(
                    &optimize::evaluate(&p, i, &[50.0]).to_record(),
                )
                .unwrap();
                ev.metrics[ie] = Some(e);
                ev.metrics[ic] = Some(c);
                ev.feasible = f;
                ev
            })
            .collect();
        let front: Vec<usize> = pareto_front(&p, &h).iter().map(|e| e.index).collect();
        assert_eq!(front, [5, 0, 2]);
    }

    #[test]
    fn history_rows_read_back_into_the_same_evaluations() {
        let vars = vec![Variable::parse("controller.kp=10:300").unwrap()];
        let mut base = Scenario::paper();
        base.set("simulation.duration_s", "0.1").unwrap();
        let p = Problem::new(
            base,
            vars,
            Objective::parse(Sense::Minimize, "max_position_error_m").unwrap(),
            vec![],
            Some(Verdict::Ok),
            false,
            4,
        )
        .unwrap();
        let e = optimize::evaluate(&p, 0, &[80.5]);
        let text = csv_line(&history_header(&p)) + &csv_line(&history_cells(&e));
        let mut back = read_history("h", &text, &p).unwrap();
        p.judge(&mut back[0]);
        assert_eq!(back[0], e);
    }
}
