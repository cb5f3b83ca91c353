//! `cprrm sweep`: run a scenario over a grid of parameter values in
//! parallel, and `cprrm sweep merge`: join the CSV files of a sharded sweep.
//!
//! The numbers come from [`cprrm_scenario::sweep`]; this module adds the command
//! line, the progress bar, the files (CSV, traces, figures, HTML page) and
//! the printed summary.

use std::fmt::Write as _;
use std::fs::{File, OpenOptions};
use std::io::{BufReader, BufWriter, Seek, SeekFrom, Write as _};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Subcommand};
use cprrm::sim::Verdict;
use cprrm_scenario::sweep::{self, Axis, Metrics, Plan, Row, Shard, SweepIdentity, SweepReader};
use cprrm_scenario::Scenario;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::figures::{self, Figure, HeatmapScale};
use crate::output::{atomic_write_with, ensure_dir, remove_stale_temps, trace_csv};
use crate::report::{self, Page, Section};

/// Most worker threads of `--threads` (10 000 threads hung the machine).
pub const MAX_THREADS: usize = 256;

/// A usage error: a malformed or inconsistent option. `cprrm` exits with 2
/// for it (1 for runtime failures), after printing its one line.
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// `Err(UsageError)` as an `anyhow` error.
pub(crate) fn usage(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(UsageError(msg.into()))
}

/// The exit status of an error of `cprrm sweep`: 2 for a usage error, 1
/// otherwise.
pub fn exit_status(e: &anyhow::Error) -> u8 {
    if e.chain().any(|c| c.is::<UsageError>()) {
        2
    } else {
        1
    }
}

/// Most series drawn in one line plot; with more combinations of the other
/// axes, the line plots are skipped.
const MAX_SERIES: usize = 8;

/// Most runs listed in the HTML table (all are in the CSV).
const MAX_TABLE_ROWS: usize = 2000;

/// The long help after the options: axes, outputs, examples and sharding.
/// (Not `long_about`: the doc comment of the `Sweep` variant in `main.rs`
/// replaces it.)
const AFTER_LONG_HELP: &str = "\
Axes: each --vary KEY=SPEC adds an axis; the runs are the Cartesian product
of the axes, numbered from 0 with the last axis varying fastest. SPEC is a range
START:STOP:COUNT (COUNT evenly spaced values, both ends included) or a list
V1,V2,... of TOML values (bare strings allowed). KEY is any scenario key, as
for `cprrm simulate --set`; `winch.r0_m` sets all three winches,
`winch[2].r0_m` only winch 2. Keys and value types are checked before any run;
a value out of range (e.g. a negative gain) or a run that stops on an error
(a singular torque map, leaving the box, a cable paid out past its wound
length) is recorded in its row and does not stop the sweep.

Output in --out: sweep.csv, a plain CSV (pandas.read_csv reads it as it is)
with the sweep's identity (cprrm version, scenario hash, axes hash, number of
runs) beside it in sweep.json; one row per run: index, the axis values, then completed,
verdict (ok, warnings or failed, as `cprrm simulate` judges the run),
t_reached_s, max_position_error_m, max_theta_error_rad, max_abs_voltage_v,
time_saturated_s (the longest a motor sat on the voltage clamp), min_tension_n,
time_negative_or_slack_s, region_switches, rhs_evals, verdict_reasons (joined
by '; '), error), the figures in figures/ (metrics against the axes; heatmaps
for two axes) and sweep.html; with --keep-traces also traces/run-<index>.csv.
The best run printed is the best of the runs whose verdict is ok; if no run
is ok, the summary says so and names the best of the runs with warnings.

Rows are streamed to sweep.csv.partial as runs finish; sweep.csv is written
(sorted by run number, atomically) at the end. A killed sweep continues with
the same command and --resume: the finished runs are read back and skipped;
a partial file of another sweep (other scenario, --set, axes or version) is
refused. Every row equals the same run of `cprrm simulate`, bit for bit,
whatever --threads.

Examples:
    cprrm sweep --vary controller.kp=40:120:9 --vary controller.kd=0.3:1.5:5
    cprrm sweep --scenario mine.toml --vary winch.r0_m=0.012,0.016,0.020
    cprrm sweep --vary model.formulation=exact,paper-vw,paper

Sharding: --shard K/N runs only the K-th of N deterministic, contiguous slices
of the run numbers, [floor((K-1) T / N), floor(K T / N)) of T runs, and writes
sweep.shard-K-of-N.csv (no figures). Every shard can run on a different
machine with the same command line, with no coordinator and no code of ours
running there; for example as a Slurm job array (task ids 1 to 16, as K
starts at 1):

    #SBATCH --array=1-16
    cprrm sweep --vary controller.kp=40:120:81 --vary controller.kd=0.3:1.5:41 \\
        --out shards --shard ${SLURM_ARRAY_TASK_ID}/16 --threads ${SLURM_CPUS_PER_TASK}

Then join the shards (in any order) into one CSV, and draw the figures and
sweep.html of the whole sweep from it (give the sweep's --scenario and --set,
if it had any, for the keys' checks and the page):

    cprrm sweep merge shards/sweep.shard-*-of-16.csv --out all.csv --figures all

merge checks that every file is of the same sweep (the identity in each
file's sidecar .json: cprrm version, scenario hash, axes hash, number of
runs), writes the merged file's sidecar, checks every cell of every
row, sorts by run number, and refuses duplicate, missing or out-of-range runs,
with one line naming the file and line. It reads a line at a time, so memory
does not grow with the files.";

/// `cprrm sweep`: the run options, or the `merge` subcommand.
#[derive(Args, Debug)]
#[command(
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    after_long_help = AFTER_LONG_HELP
)]
pub struct SweepArgs {
    /// `merge`, or none to run a sweep.
    #[command(subcommand)]
    pub command: Option<SweepCommand>,
    /// Options of a sweep run.
    #[command(flatten)]
    pub run: RunArgs,
}

/// Subcommands of `cprrm sweep`.
#[derive(Subcommand, Debug)]
pub enum SweepCommand {
    /// Merge the CSV files of a sharded sweep into one, sorted by run number.
    Merge(MergeArgs),
}

/// Options of a sweep run (`cprrm sweep --vary ...`).
#[derive(Args, Debug, Clone, Default)]
pub struct RunArgs {
    /// Base scenario TOML file [default: the embedded paper case study; see
    /// `cprrm scenario`].
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    pub scenario: Option<PathBuf>,
    /// A built-in base scenario instead of a file (help: the preset table).
    #[arg(long, value_name = "NAME", help = super::scenario::preset_help())]
    pub preset: Option<String>,
    /// Override a key of the base scenario for every run, e.g. `--set
    /// simulation.duration_s=2` or `--set model.formulation=paper-vw`.
    /// Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Sweep a scenario key: `KEY=START:STOP:COUNT` (COUNT evenly spaced
    /// values, inclusive) or `KEY=V1,V2,...` (a list), e.g. `--vary
    /// controller.kp=40:120:9`, `--vary winch[2].r0_m=0.012,0.016`, `--vary
    /// model.formulation=exact,paper`. Values are in the key's unit (the
    /// unit is in the key's name). Repeatable; runs are the product of all
    /// axes, the last varying fastest.
    #[arg(long = "vary", value_name = "KEY=SPEC", required = true)]
    pub vary: Vec<String>,
    /// Output directory for sweep.csv (or sweep.shard-K-of-N.csv), the
    /// figures, sweep.html and traces/.
    #[arg(long, value_name = "DIR", default_value = "out/sweep")]
    pub out: PathBuf,
    /// Run only the K-th of N deterministic, contiguous slices of the runs
    /// (K = 1..N), e.g. `--shard 3/8`; join the shards' CSV files with
    /// `cprrm sweep merge` (see `--help` for a Slurm example) [default: all
    /// runs].
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    pub shard: Option<Shard>,
    /// Also write each run's full trace as `traces/run-<index>.csv` (the
    /// columns of `cprrm simulate`'s trace.csv; about 3 MB per 6.3 s run).
    /// Traces are written as runs finish, not held in memory.
    #[arg(long)]
    pub keep_traces: bool,
    /// Number of runs in parallel (worker threads), 1 to 256; the rows do
    /// not depend on it [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Continue a killed sweep: read the rows of --out's sweep.csv.partial
    /// (or sweep.shard-K-of-N.csv.partial), skip the runs it holds and run
    /// the rest. Refused if the file is of another sweep (scenario, --set,
    /// axes or cprrm version). Without a partial file, the sweep starts from
    /// the beginning (or reads a finished sweep.csv back).
    #[arg(long)]
    pub resume: bool,
    /// Print neither the progress bar nor the summary (errors still go to
    /// stderr).
    #[arg(long, short)]
    pub quiet: bool,
    /// A robustness study: the controller's model stays at the base
    /// scenario while the plant varies. Each --vary key of the plant
    /// (`carrier.*`, `platform.*`, `motor.*`, `gear.*`, `winch.*`,
    /// `cable[i].*`, `model.elastic.*`) is held at its base value in
    /// `[controller.model]`. Prints, per controller (the `controller.kind`
    /// axis, if any), the worst and the median tracking error and the share
    /// of runs that pass the verdict (not `failed`); writes robustness.csv
    /// and figures/robustness.
    #[arg(long)]
    pub plant_only: bool,
}

/// Options of `cprrm sweep merge`.
#[derive(Args, Debug, Clone)]
pub struct MergeArgs {
    /// Sweep CSV files to merge, in any order (e.g. every
    /// `sweep.shard-K-of-N.csv` of one sweep).
    #[arg(value_name = "FILE", required = true)]
    pub files: Vec<PathBuf>,
    /// The merged CSV file (written atomically; its directory is created).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Number of runs of the whole sweep, checked against the files'
    /// identity (which records it) [default: the identity's].
    #[arg(long, value_name = "N")]
    pub total: Option<usize>,
    /// Also draw the sweep's figures and sweep.html into DIR, as an unsharded
    /// sweep does (the merged runs must be the whole product of the axes).
    #[arg(long, value_name = "DIR")]
    pub figures: Option<PathBuf>,
    /// The sweep's base scenario TOML file, for `--figures` (checks the keys
    /// and is shown in sweep.html) [default: the embedded paper case study].
    #[arg(long, value_name = "FILE", requires = "figures")]
    pub scenario: Option<PathBuf>,
    /// The sweep's `--set KEY=VALUE` overrides of the base scenario, for
    /// `--figures`. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE", requires = "figures")]
    pub set: Vec<String>,
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    Shard::parse(s).map_err(|e| e.to_string())
}

/// Run `cprrm sweep` (a sweep, or `merge`).
///
/// # Errors
/// A malformed option (naming it and the key), an unreadable scenario,
/// files that cannot be written, shards that do not merge, or a sweep in
/// which every run failed (after writing its CSV). Single failed runs are
/// not errors: they are rows of the CSV.
pub fn run(args: &SweepArgs) -> Result<()> {
    match &args.command {
        Some(SweepCommand::Merge(m)) => merge(m),
        None => sweep_run(&args.run),
    }
}

/// The base scenario: the file (or the paper's) with the `--set` overrides.
fn load_base(scenario: Option<&Path>, set: &[String]) -> Result<Scenario> {
    load_base_or_preset(scenario, None, set)
}

/// The base scenario: the file, the preset (an unknown name is a usage
/// error listing the presets) or the paper's, with the `--set` overrides.
pub(crate) fn load_base_or_preset(
    scenario: Option<&Path>,
    preset: Option<&str>,
    set: &[String],
) -> Result<Scenario> {
    let mut sc = match (scenario, preset) {
        (Some(path), _) => Scenario::from_file(path)?,
        (None, Some(name)) => Scenario::preset(name).map_err(|e| usage(e.to_string()))?.0,
        (None, None) => Scenario::paper(),
    };
    // A bad --set is a usage error (exit 2); an unreadable file is not.
    for kv in set {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| usage(format!("--set expects KEY=VALUE, got `{kv}`")))?;
        sc.set(k.trim(), v.trim())
            .map_err(|e| usage(format!("--set {kv}: {e}")))?;
    }
    Ok(sc)
}

/// The file name of the sweep's CSV.
fn csv_name(shard: Option<Shard>) -> String {
    match shard {
        Some(s) => format!("sweep.shard-{}-of-{}.csv", s.k, s.n),
        None => "sweep.csv".to_string(),
    }
}

/// The partial file of a sweep CSV: `sweep.csv.partial`.
fn partial_path(csv_path: &Path) -> PathBuf {
    let mut name = csv_path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    csv_path.with_file_name(name)
}

/// The rows a resumed sweep already has: read from `name` (a partial file,
/// or a finished CSV), checked against the sweep's identity and plan, and
/// within `range`.
fn read_finished(
    name: &str,
    file: &File,
    sidecar: &Path,
    identity: &SweepIdentity,
    plan: &Plan,
    range: &std::ops::Range<usize>,
    torn_ok: bool,
) -> Result<(Vec<Row>, u64, bool)> {
    let mut reader = file
        .try_clone()
        .with_context(|| format!("cannot read {name}"))?;
    reader
        .seek(SeekFrom::Start(0))
        .with_context(|| format!("cannot read {name}"))?;
    let reader = sweep::identified_reader(name, Box::new(BufReader::new(reader)), sidecar)
        .map_err(|e| anyhow!("--resume: {e}"))?;
    let mut r = SweepReader::new(name, reader, torn_ok).map_err(|e| anyhow!("--resume: {e}"))?;
    let d = identity.differences(r.identity());
    if !d.is_empty() {
        bail!(
            "--resume: {name} is of another sweep: {} differ{} (run it with its own --out, or delete the file)",
            d.join("; "),
            if d.len() == 1 { "s" } else { "" }
        );
    }
    let header = sweep::csv_header(plan);
    if r.header() != header.trim_end() {
        bail!("--resume: {name}:2: the header is not this sweep's");
    }
    let mut seen = vec![false; range.len()];
    let mut rows = Vec::new();
    while let Some((row, _)) = r.next_row().map_err(|e| anyhow!("--resume: {e}"))? {
        let ln = r.line_no();
        if !range.contains(&row.index) {
            bail!(
                "--resume: {name}:{ln}: run {} is not one of this sweep's runs {} to {}",
                row.index,
                range.start,
                range.end.saturating_sub(1)
            );
        }
        if row.values != plan.point(row.index) {
            bail!(
                "--resume: {name}:{ln}: the values of run {} are not the plan's ({})",
                row.index,
                plan.point(row.index).join(", ")
            );
        }
        let seen_at = &mut seen[row.index - range.start];
        if *seen_at {
            bail!("--resume: {name}:{ln}: run {} appears twice", row.index);
        }
        *seen_at = true;
        rows.push(row);
    }
    Ok((rows, r.bytes_whole(), r.torn_tail()))
}

fn sweep_run(a: &RunArgs) -> Result<()> {
    let threads = match a.threads {
        Some(n) if n == 0 || n > MAX_THREADS => {
            return Err(usage(format!(
                "--threads must be in 1..={MAX_THREADS}, got {n}"
            )))
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get().min(MAX_THREADS)),
    };
    let axes = a
        .vary
        .iter()
        .map(|t| Axis::parse(t))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| usage(format!("--vary: {e}")))?;
    let mut base = load_base_or_preset(a.scenario.as_deref(), a.preset.as_deref(), &a.set)?;
    if a.plant_only {
        let mut held = 0;
        for axis in &axes {
            if base
                .hold_controller_model(&axis.key)
                .map_err(|e| usage(format!("--plant-only: {e}")))?
            {
                held += 1;
            }
        }
        if held == 0 {
            return Err(usage(
                "--plant-only: no --vary key is of the plant (carrier.*, platform.*, motor.*, gear.*, winch.*, cable[i].*, model.elastic.*)",
            ));
        }
    }
    let plan = Plan::new(&base, axes).map_err(|e| usage(format!("--vary: {e}")))?;
    let range = match a.shard {
        Some(s) => plan.shard(s),
        None => 0..plan.total,
    };
    if range.len() > sweep::MAX_RUNS_PER_PROCESS {
        let n = plan.total.div_ceil(sweep::MAX_RUNS_PER_PROCESS);
        return Err(usage(format!(
            "--vary: {} runs{}, more than the {} one process runs: split the sweep with --shard K/N, N >= {n}",
            range.len(),
            a.shard.map(|s| format!(" in shard {s}")).unwrap_or_default(),
            sweep::MAX_RUNS_PER_PROCESS
        )));
    }
    let identity = SweepIdentity::new(&base, &plan);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;

    ensure_dir(&a.out)?;
    let traces_dir = a.out.join("traces");
    if a.keep_traces {
        ensure_dir(&traces_dir)?;
    }
    let csv_path = a.out.join(csv_name(a.shard));
    let part_path = partial_path(&csv_path);
    let part_name = part_path.display().to_string();
    // A fresh sweep creates its partial file exclusively (`create_new` is
    // atomic), so a second sweep into the same --out is refused rather
    // than mixed in; an existing one is continued only with --resume.
    // (`File::try_lock` would also guard two resumes, but needs Rust 1.89,
    // above the MSRV.)
    let open = |create_new: bool| {
        let mut o = OpenOptions::new();
        o.read(true).write(true);
        if create_new {
            o.create_new(true);
        } else {
            o.create(true).truncate(false);
        }
        o.open(&part_path)
    };
    let mut part = match open(!a.resume) {
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => open(false),
        other => other,
    }
    .with_context(|| format!("cannot open {part_name}"))?;
    let part_len = part
        .metadata()
        .with_context(|| format!("cannot read {part_name}"))?
        .len();
    let mut finished: Vec<Row> = Vec::new();
    let mut resumed_from: Option<String> = None;
    if part_len > 0 && !a.resume {
        bail!(
            "{part_name} holds the rows of an unfinished (or running) sweep: continue it with --resume, or delete the file"
        );
    }
    if a.resume && part_len > 0 {
        let (rows, whole, torn) = read_finished(
            &part_name, &part, &part_path, &identity, &plan, &range, true,
        )?;
        if torn {
            // The last line was cut by the kill: drop it, its run runs again.
            part.set_len(whole)
                .with_context(|| format!("cannot cut {part_name}'s torn last line"))?;
        }
        finished = rows;
        resumed_from = Some(part_name.clone());
    } else {
        if a.resume && csv_path.is_file() {
            let name = csv_path.display().to_string();
            let f = File::open(&csv_path).with_context(|| format!("cannot read {name}"))?;
            finished = read_finished(
                &name,
                &f,
                &sweep::sidecar_path(&csv_path),
                &identity,
                &plan,
                &range,
                false,
            )?
            .0;
            resumed_from = Some(name);
        }
        let mut head = identity.line() + &sweep::csv_header(&plan);
        for r in &finished {
            head.push_str(&sweep::csv_row(r));
        }
        part.set_len(0)
            .and_then(|()| part.write_all(head.as_bytes()))
            .with_context(|| format!("cannot write {part_name}"))?;
    }
    part.seek(SeekFrom::End(0))
        .with_context(|| format!("cannot write {part_name}"))?;
    // This sweep holds the partial file now: the temporary files that a
    // killed run left mid-write (a `.sweep.html.tmp-PID-N`, a figure, a
    // trace) go, those of dead processes only.
    for dir in [a.out.clone(), a.out.join("figures"), traces_dir.clone()] {
        if dir.is_dir() {
            remove_stale_temps(&dir)?;
        }
    }
    let mut done = vec![false; range.len()];
    for r in &finished {
        done[r.index - range.start] = true;
    }
    let indices: Vec<usize> = range.clone().filter(|i| !done[i - range.start]).collect();
    drop(done);

    let bar = ProgressBar::with_draw_target(
        Some(indices.len() as u64),
        if a.quiet {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        },
    );
    bar.set_style(
        ProgressStyle::with_template(
            "sweep [{bar:40}] {pos}/{len} runs, {rate} runs/s, {elapsed} (eta {eta})",
        )
        .expect("valid template")
        .with_key(
            "rate",
            |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.1}", s.per_sec());
            },
        )
        .progress_chars("=> "),
    );
    let write_error: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let part = Mutex::new(part);
    let fail = |e: anyhow::Error| {
        let mut slot = write_error.lock().unwrap_or_else(|p| p.into_inner());
        slot.get_or_insert(e);
        false
    };
    let start = Instant::now();
    let new_rows = pool.install(|| {
        sweep::run_sweep_streaming(&base, &plan, &indices, a.keep_traces, &|row, trace| {
            if let Some(t) = trace {
                let path = traces_dir.join(format!("run-{}.csv", row.index));
                if let Err(e) = crate::output::atomic_write(&path, trace_csv(t).as_bytes()) {
                    return fail(e.context("--keep-traces"));
                }
            }
            // One write per row: a kill leaves whole rows (and at most one
            // torn last line, which --resume drops).
            let line = sweep::csv_row(row);
            let mut f = part.lock().unwrap_or_else(|p| p.into_inner());
            if let Err(e) = f.write_all(line.as_bytes()) {
                return fail(anyhow::Error::new(e).context(format!("cannot write {part_name}")));
            }
            drop(f);
            bar.inc(1);
            true
        })
    });
    bar.finish_and_clear();
    let wall_s = start.elapsed().as_secs_f64();
    if let Some(e) = write_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e.context(format!(
            "the sweep stopped; its finished rows are in {part_name} (continue with --resume)"
        )));
    }
    let ran = new_rows.len();
    let mut rows = finished;
    rows.extend(new_rows);
    rows.sort_unstable_by_key(|r| r.index);

    // The identity goes to the sidecar, first: a plain sweep.csv (its
    // header on the first line) is never without one.
    atomic_write_with(&sweep::sidecar_path(&csv_path), "", |tmp| {
        std::fs::write(tmp, identity.to_json())
            .with_context(|| format!("cannot write temporary file {}", tmp.display()))
    })?;
    atomic_write_with(&csv_path, "", |tmp| {
        let f = OpenOptions::new()
            .write(true)
            .truncate(true)
            .open(tmp)
            .with_context(|| format!("cannot open temporary file {}", tmp.display()))?;
        let mut w = BufWriter::new(f);
        w.write_all(sweep::csv_header(&plan).as_bytes())?;
        for r in &rows {
            w.write_all(sweep::csv_row(r).as_bytes())?;
        }
        w.flush()?;
        Ok(())
    })?;
    // The whole CSV is in place: the partial file has served.
    let part = part.into_inner().unwrap_or_else(|p| p.into_inner());
    let _ = std::fs::remove_file(&part_path);
    drop(part);

    let mut text = summary_text(&plan, a.shard, &range, &rows, Some((wall_s, threads, ran)));
    if let Some(from) = &resumed_from {
        let _ = writeln!(
            text,
            "resumed: {} run{} read back from {from}, {ran} run now",
            rows.len() - ran,
            if rows.len() - ran == 1 { "" } else { "s" }
        );
    }
    let mut wrote = vec![csv_path.display().to_string()];
    let groups = if a.plant_only {
        let groups = robustness(&plan, &rows);
        let (table, csv) = robustness_table(&groups);
        text.push_str(&table);
        let path = a.out.join("robustness.csv");
        crate::output::atomic_write(&path, csv.as_bytes())?;
        wrote.push(path.display().to_string());
        groups
    } else {
        Vec::new()
    };
    if a.shard.is_none() {
        let fig_dir = a.out.join("figures");
        let (mut figs, notes) = pool.install(|| sweep_figures(&fig_dir, &base, &plan, &rows))?;
        if !groups.is_empty() && groups.iter().any(|g| !g.errors_m.is_empty()) {
            ensure_dir(&fig_dir)?;
            figs.push(robustness_figure(&fig_dir, &groups)?);
        }
        let html = a.out.join("sweep.html");
        write_html(&html, &base, &plan, &rows, &text, &figs, &notes)?;
        wrote.push(html.display().to_string());
        if !figs.is_empty() {
            wrote.push(format!("{} figures in {}", figs.len(), fig_dir.display()));
        }
    }
    if a.keep_traces {
        wrote.push(format!("traces in {}", traces_dir.display()));
    }
    let _ = write!(text, "wrote {}", wrote.join(", "));
    if !a.quiet {
        print_stdout(&format!("{text}\n"))?;
    }
    if !rows.is_empty() && rows.iter().all(|r| !r.completed()) {
        let r = &rows[0];
        bail!(
            "all {} runs failed; the first, run {} ({}): {}",
            rows.len(),
            r.index,
            point_label(&plan, r),
            r.error.as_deref().unwrap_or("did not complete")
        );
    }
    Ok(())
}

/// `key = value, key = value` of a row.
fn point_label(plan: &Plan, row: &Row) -> String {
    plan.axes
        .iter()
        .zip(&row.values)
        .map(|(a, v)| format!("{} = {v}", a.key))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The best run by max |p_ref - p| among `rows` with `verdict`.
fn best_of(rows: &[Row], verdict: Verdict) -> Option<(&Row, &Metrics)> {
    rows.iter()
        .filter(|r| r.verdict() == verdict)
        .filter_map(|r| r.metrics.as_ref().map(|m| (r, m)))
        .filter(|(_, m)| m.max_position_error_m.is_finite())
        .min_by(|a, b| {
            a.1.max_position_error_m
                .total_cmp(&b.1.max_position_error_m)
                .then(a.0.index.cmp(&b.0.index))
        })
}

/// The printed summary: runs, verdicts, wall time, throughput, best run.
/// The best run is the best of the runs whose verdict is ok: a run that
/// sat on the voltage clamp, lost tracking or failed is never "best"; if
/// no run is ok, the summary says so, and names the best of the runs with
/// warnings as such.
fn summary_text(
    plan: &Plan,
    shard: Option<Shard>,
    range: &std::ops::Range<usize>,
    rows: &[Row],
    timing: Option<(f64, usize, usize)>,
) -> String {
    let mut s = String::new();
    let count = |v: Verdict| rows.iter().filter(|r| r.verdict() == v).count();
    let (ok, warned, failed) = (
        count(Verdict::Ok),
        count(Verdict::Warnings),
        count(Verdict::Failed),
    );
    let scope = match shard {
        Some(sh) if range.is_empty() => {
            format!(" (shard {sh}: no runs; the plan has {})", plan.total)
        }
        Some(sh) => format!(
            " (shard {sh}: runs {} to {} of {})",
            range.start,
            range.end - 1,
            plan.total
        ),
        None => String::new(),
    };
    let timing = match timing {
        Some((wall_s, threads, ran)) => {
            let rate = if wall_s > 0.0 {
                ran as f64 / wall_s
            } else {
                0.0
            };
            format!(
                ", {wall_s:.2} s wall, {rate:.2} runs/s on {threads} thread{}",
                if threads == 1 { "" } else { "s" }
            )
        }
        None => String::new(),
    };
    let _ = writeln!(
        s,
        "sweep: {} runs{scope}: {ok} ok, {warned} with warnings, {failed} failed{timing}",
        rows.len()
    );
    for a in &plan.axes {
        let _ = writeln!(s, "  {}: {}", a.key, values_list(a));
    }
    let line = |r: &Row, m: &Metrics| {
        format!(
            "run {} ({}): {:.4} mm, max |u| {:.3} V, clamped {:.3} s, min T {:.4} N",
            r.index,
            point_label(plan, r),
            m.max_position_error_m * 1e3,
            m.max_abs_voltage_v,
            m.time_saturated_s,
            m.min_tension_n
        )
    };
    if let Some((r, m)) = best_of(rows, Verdict::Ok) {
        let _ = writeln!(
            s,
            "best by max |p_ref - p| (of the {ok} ok runs): {}",
            line(r, m)
        );
    } else if !rows.is_empty() {
        let _ = writeln!(
            s,
            "no run is ok: every run saturated a motor, lost tracking, failed or has another warning (see verdict_reasons)"
        );
        if let Some((r, m)) = best_of(rows, Verdict::Warnings) {
            let _ = writeln!(
                s,
                "best of the runs with warnings (NOT ok) by max |p_ref - p|: {}; warnings: {}",
                line(r, m),
                m.verdict_reasons.join("; ")
            );
        }
    }
    if let Some(r) = rows.iter().find(|r| r.verdict() == Verdict::Failed) {
        let _ = writeln!(
            s,
            "first failure: run {} ({}): {}",
            r.index,
            point_label(plan, r),
            r.error
                .clone()
                .unwrap_or_else(|| r.verdict_reasons().join("; "))
        );
    }
    s
}

/// The values of an axis, shortened when long.
fn values_list(a: &Axis) -> String {
    if a.len() <= 12 {
        a.values.join(", ")
    } else {
        format!(
            "{}, {}, {}, ..., {} ({} values)",
            a.values[0],
            a.values[1],
            a.values[2],
            a.values[a.len() - 1],
            a.len()
        )
    }
}

// ---------------------------------------------------------------------------
// Figures
// ---------------------------------------------------------------------------

/// Where an axis's values go on a plot axis: sorted numbers, or the value
/// positions 1, 2, ... for non-numeric (or repeated) values.
struct PlotAxis {
    /// Plot coordinates, strictly increasing.
    xs: Vec<f64>,
    /// `order[j]`: the value index drawn at `xs[j]`.
    order: Vec<usize>,
    /// Axis label.
    label: String,
}

impl PlotAxis {
    fn of(axis: &Axis) -> PlotAxis {
        if let Some(num) = &axis.numeric {
            let mut order: Vec<usize> = (0..num.len()).collect();
            order.sort_by(|&a, &b| num[a].total_cmp(&num[b]));
            let xs: Vec<f64> = order.iter().map(|&j| num[j]).collect();
            if xs.iter().all(|x| x.is_finite()) && xs.windows(2).all(|w| w[0] < w[1]) {
                return PlotAxis {
                    xs,
                    order,
                    label: figures::key_axis_label(&axis.key),
                };
            }
        }
        let shown: Vec<String> = axis
            .values
            .iter()
            .take(6)
            .enumerate()
            .map(|(j, v)| format!("{} = {v}", j + 1))
            .collect();
        let more = if axis.len() > 6 { ", ..." } else { "" };
        PlotAxis {
            xs: (1..=axis.len()).map(|j| j as f64).collect(),
            order: (0..axis.len()).collect(),
            label: format!("{} ({}{more})", axis.key, shown.join(", ")),
        }
    }
}

/// A metric drawn against the axes.
struct MetricPlot {
    /// File stem suffix.
    stem: &'static str,
    /// Figure title.
    title: &'static str,
    /// Value axis label, with unit.
    label: &'static str,
    /// The plotted value.
    get: fn(&Metrics) -> f64,
}

const LINE_METRICS: [MetricPlot; 8] = [
    MetricPlot {
        stem: "max_position_error",
        title: "Largest position error",
        label: "max |p_ref - p| [mm]",
        get: |m| m.max_position_error_m * 1e3,
    },
    MetricPlot {
        stem: "max_theta_error",
        title: "Largest winch angle error",
        label: "max |theta_ref - theta| [rad]",
        get: |m| m.max_theta_error_rad,
    },
    MetricPlot {
        stem: "max_abs_voltage",
        title: "Largest motor voltage",
        label: "max |u| [V]",
        get: |m| m.max_abs_voltage_v,
    },
    MetricPlot {
        stem: "time_saturated",
        title: "Longest time on the voltage clamp",
        label: "time saturated [s]",
        get: |m| m.time_saturated_s,
    },
    MetricPlot {
        stem: "min_tension",
        title: "Smallest cable tension",
        label: "min T [N]",
        get: |m| m.min_tension_n,
    },
    MetricPlot {
        stem: "time_negative_or_slack",
        title: "Time with a negative or slack cable",
        label: "time [s]",
        get: |m| m.time_negative_or_slack_s,
    },
    MetricPlot {
        stem: "region_switches",
        title: "Winch region switches",
        label: "switches [-]",
        get: |m| m.region_switches as f64,
    },
    MetricPlot {
        stem: "rhs_evals",
        title: "Integrator work",
        label: "rhs evaluations [-]",
        get: |m| m.rhs_evals as f64,
    },
];

/// The heatmaps of a two-axis sweep: metric index in [`LINE_METRICS`] and
/// colour scale.
const HEATMAPS: [(usize, HeatmapScale); 3] = [
    (0, HeatmapScale::Sequential),
    (2, HeatmapScale::Sequential),
    (4, HeatmapScale::Diverging),
];

/// One figure to draw.
enum PlotJob {
    Line {
        stem: String,
        title: String,
        x_label: String,
        y_label: &'static str,
        series: Vec<(String, Vec<(f64, f64)>)>,
    },
    Heat {
        stem: String,
        title: String,
        x_label: String,
        y_label: String,
        xs: Vec<f64>,
        ys: Vec<f64>,
        values: Vec<Vec<f64>>,
        colorbar: &'static str,
        scale: HeatmapScale,
    },
}

/// The value of a metric in a completed run, NaN otherwise (failed runs are
/// gaps in lines and grey heatmap cells).
fn metric_of(row: &Row, get: fn(&Metrics) -> f64) -> f64 {
    match &row.metrics {
        Some(m) if row.completed() => get(m),
        _ => f64::NAN,
    }
}

/// Write the figures of an unsharded sweep (`rows[i]` is run `i`): line
/// plots of each metric against the first axis (one series per combination
/// of the other axes, if at most [`MAX_SERIES`]), and heatmaps for two axes.
/// Returns the figures and notes on what was skipped.
/// The design point of `base` on each axis: the base scenario's value of the
/// swept key, if it is a number (numeric axes only).
fn design_values(base: &Scenario, plan: &Plan) -> Vec<Option<f64>> {
    let json = serde_json::to_value(base).unwrap_or_default();
    plan.axes
        .iter()
        .map(|a| a.numeric.as_ref().and(figures::key_value(&json, &a.key)))
        .collect()
}

fn sweep_figures(
    dir: &Path,
    base: &Scenario,
    plan: &Plan,
    rows: &[Row],
) -> Result<(Vec<Figure>, Vec<String>)> {
    let mut notes = Vec::new();
    let mut jobs = Vec::new();
    let first = &plan.axes[0];
    let x = PlotAxis::of(first);
    let design = design_values(base, plan);
    let line_mark = design[0].map(|v| figures::DesignMark {
        label: format!("base scenario's design point ({} = {v})", first.key),
        x: v,
        y: None,
    });
    let heat_mark = match (design.first(), design.get(1)) {
        (Some(&Some(a)), Some(&Some(b))) if plan.axes.len() == 2 => Some(figures::DesignMark {
            label: format!("design point ({a}, {b})"),
            x: a,
            y: Some(b),
        }),
        _ => None,
    };
    let combos = plan.total / first.len();
    if combos > MAX_SERIES {
        notes.push(format!(
            "Line plots skipped: the axes after {} have {combos} combinations, more than {MAX_SERIES} series per plot.",
            first.key
        ));
    } else {
        for m in &LINE_METRICS {
            let series: Vec<(String, Vec<(f64, f64)>)> = (0..combos)
                .map(|r| {
                    let label = if combos == 1 {
                        "completed runs".to_string()
                    } else {
                        let row = &rows[r];
                        plan.axes[1..]
                            .iter()
                            .zip(&row.values[1..])
                            .map(|(a, v)| format!("{} = {v}", a.key))
                            .collect::<Vec<_>>()
                            .join(", ")
                    };
                    let points = x
                        .order
                        .iter()
                        .zip(&x.xs)
                        .map(|(&v, &xv)| (xv, metric_of(&rows[v * combos + r], m.get)))
                        .collect();
                    (label, points)
                })
                .collect();
            if series
                .iter()
                .all(|(_, p)| p.iter().all(|q| !q.1.is_finite()))
            {
                notes.push(format!("{}: no completed run to plot.", m.title));
                continue;
            }
            jobs.push(PlotJob::Line {
                stem: format!("sweep_{}", m.stem),
                title: format!("{} against {}", m.title, first.key),
                x_label: x.label.clone(),
                y_label: m.label,
                series,
            });
        }
    }
    if plan.axes.len() == 2 {
        let second = &plan.axes[1];
        let y = PlotAxis::of(second);
        for &(k, scale) in &HEATMAPS {
            let m = &LINE_METRICS[k];
            let values: Vec<Vec<f64>> = y
                .order
                .iter()
                .map(|&vy| {
                    x.order
                        .iter()
                        .map(|&vx| metric_of(&rows[vx * second.len() + vy], m.get))
                        .collect()
                })
                .collect();
            if values.iter().flatten().all(|v| !v.is_finite()) {
                notes.push(format!("{} map: no completed run to plot.", m.title));
                continue;
            }
            jobs.push(PlotJob::Heat {
                stem: format!("heatmap_{}", m.stem),
                title: format!("{} over {} and {}", m.title, first.key, second.key),
                x_label: x.label.clone(),
                y_label: y.label.clone(),
                xs: x.xs.clone(),
                ys: y.xs.clone(),
                values,
                colorbar: m.label,
                scale,
            });
        }
    } else if plan.axes.len() > 2 {
        notes.push(format!(
            "No heatmaps: they need exactly two axes, the sweep has {}.",
            plan.axes.len()
        ));
    }
    let figs = jobs
        .par_iter()
        .map(|job| match job {
            PlotJob::Line {
                stem,
                title,
                x_label,
                y_label,
                series,
            } => figures::line_plot_with_mark(
                dir,
                stem,
                title,
                x_label,
                y_label,
                series,
                line_mark.as_ref(),
            ),
            PlotJob::Heat {
                stem,
                title,
                x_label,
                y_label,
                xs,
                ys,
                values,
                colorbar,
                scale,
            } => figures::heatmap_with_mark(
                dir,
                stem,
                title,
                x_label,
                y_label,
                xs,
                ys,
                values,
                colorbar,
                &[],
                *scale,
                heat_mark.as_ref(),
            ),
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((figs, notes))
}

/// Write the sweep's HTML page: summary, plan, notes, figures, the table of
/// runs and the base scenario.
fn write_html(
    path: &Path,
    base: &Scenario,
    plan: &Plan,
    rows: &[Row],
    summary: &str,
    figs: &[Figure],
    notes: &[String],
) -> Result<()> {
    let mut plan_text = format!(
        "{} runs: the product of {} axis value list{} (run numbers from 0, the last axis varying fastest)\n",
        plan.total,
        plan.axes.len(),
        if plan.axes.len() == 1 { "" } else { "s" }
    );
    for a in &plan.axes {
        let _ = writeln!(
            plan_text,
            "{} ({} values): {}",
            a.key,
            a.len(),
            a.values.join(", ")
        );
    }
    let mut columns: Vec<String> = vec!["run".into()];
    columns.extend(plan.axes.iter().map(|a| a.key.clone()));
    columns.extend(
        [
            "completed",
            "verdict",
            "t reached [s]",
            "max |p err| [mm]",
            "max |theta err| [rad]",
            "max |u| [V]",
            "clamped [s]",
            "min T [N]",
            "negative/slack [s]",
            "region switches",
            "rhs evals",
            "verdict reasons",
            "error",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    let table: Vec<Vec<String>> = rows
        .iter()
        .take(MAX_TABLE_ROWS)
        .map(|r| {
            let mut cells = vec![r.index.to_string()];
            cells.extend(r.values.iter().cloned());
            cells.push(r.completed().to_string());
            cells.push(r.verdict().to_string());
            // Non-finite values (a blow-up; the verdict says so) as blanks.
            let f = |x: f64, s: String| if x.is_finite() { s } else { String::new() };
            match &r.metrics {
                Some(m) => cells.extend([
                    f(m.t_reached_s, format!("{:.4}", m.t_reached_s)),
                    f(
                        m.max_position_error_m,
                        format!("{:.4}", m.max_position_error_m * 1e3),
                    ),
                    f(
                        m.max_theta_error_rad,
                        format!("{:.3e}", m.max_theta_error_rad),
                    ),
                    f(m.max_abs_voltage_v, format!("{:.3}", m.max_abs_voltage_v)),
                    f(m.time_saturated_s, format!("{:.3}", m.time_saturated_s)),
                    f(m.min_tension_n, format!("{:.4}", m.min_tension_n)),
                    f(
                        m.time_negative_or_slack_s,
                        format!("{:.3}", m.time_negative_or_slack_s),
                    ),
                    m.region_switches.to_string(),
                    m.rhs_evals.to_string(),
                ]),
                None => cells.extend(std::iter::repeat_n(String::new(), 9)),
            }
            cells.push(r.verdict_reasons().join("; "));
            cells.push(r.error.clone().unwrap_or_default());
            cells
        })
        .collect();
    let mut notes_text = notes.join("\n\n");
    if rows.len() > MAX_TABLE_ROWS {
        let _ = write!(
            notes_text,
            "\n\nThe table lists the first {MAX_TABLE_ROWS} of {} runs; sweep.csv has all.",
            rows.len()
        );
    }
    let title = format!("cprrm sweep: {}", base.name);
    let base_toml = base.to_toml_string();
    let mut sections = vec![
        Section::Text {
            heading: "Summary",
            text: summary,
        },
        Section::Text {
            heading: "Plan",
            text: &plan_text,
        },
    ];
    if !notes_text.trim().is_empty() {
        sections.push(Section::Paragraphs {
            heading: "Notes",
            text: &notes_text,
        });
    }
    sections.extend([
        Section::Figures {
            heading: "Figures",
            figures: figs,
        },
        Section::Table {
            heading: "Runs",
            columns: &columns,
            rows: &table,
        },
        Section::Code {
            heading: "Base scenario",
            text: &base_toml,
        },
    ]);
    report::write_page(
        path,
        &Page {
            title: &title,
            sections,
        },
    )
}

// ---------------------------------------------------------------------------
// Merge
// ---------------------------------------------------------------------------

/// `(k, n)` of a file named `...shard-K-of-N.csv`.
fn shard_of_name(path: &Path) -> Option<(usize, usize)> {
    let name = path.file_name()?.to_str()?;
    let rest = &name[name.rfind("shard-")? + "shard-".len()..];
    let rest = rest.strip_suffix(".csv")?;
    let (k, n) = rest.split_once("-of-")?;
    Some((k.parse().ok()?, n.parse().ok()?))
}

/// When every file is named `*shard-K-of-N.csv` with one N, check that all
/// K in 1..=N are there (this catches a missing last shard, which the run
/// numbers alone cannot show).
fn check_shard_names(files: &[PathBuf]) -> Result<()> {
    let Some(shards) = files
        .iter()
        .map(|f| shard_of_name(f))
        .collect::<Option<Vec<_>>>()
    else {
        return Ok(());
    };
    let n = shards[0].1;
    if shards.iter().any(|s| s.1 != n) {
        return Ok(()); // different splits; the run numbers decide
    }
    let missing: Vec<String> = (1..=n)
        .filter(|k| !shards.iter().any(|s| s.0 == *k))
        .map(|k| k.to_string())
        .collect();
    if !missing.is_empty() {
        bail!(
            "shard{} {} of {n} missing: the files are named *shard-K-of-{n}.csv, but no file has K = {}",
            if missing.len() == 1 { "" } else { "s" },
            missing.join(", "),
            missing.join(", ")
        );
    }
    Ok(())
}

fn merge(m: &MergeArgs) -> Result<()> {
    check_shard_names(&m.files)?;
    let mut inputs: Vec<(String, Box<dyn std::io::BufRead>)> = Vec::new();
    for f in &m.files {
        let name = f.display().to_string();
        if f.is_dir() {
            bail!("sweep merge: {name} is a directory, not a sweep CSV");
        }
        let file = File::open(f).with_context(|| format!("cannot read {name}"))?;
        let reader = sweep::identified_reader(
            &name,
            Box::new(BufReader::new(file)),
            &sweep::sidecar_path(f),
        )
        .map_err(|e| anyhow!("sweep merge: {e}"))?;
        inputs.push((name, reader));
    }
    // The merge writes --out before it has read every input to its end:
    // an input named as --out (by another spelling, or a link) would be
    // replaced by the merge of its own rows with the others'.
    if let Ok(out) = m.out.canonicalize() {
        for f in &m.files {
            if f.canonicalize().is_ok_and(|c| c == out) {
                bail!(
                    "sweep merge: --out {} is one of the input files ({}); name a new file",
                    m.out.display(),
                    f.display()
                );
            }
        }
    }
    if let Some(dir) = m.out.parent() {
        ensure_dir(dir)?;
    }
    let mut merged = None;
    atomic_write_with(&m.out, "", |tmp| {
        let f = OpenOptions::new()
            .write(true)
            .truncate(true)
            .open(tmp)
            .with_context(|| format!("cannot open temporary file {}", tmp.display()))?;
        let mut w = BufWriter::new(f);
        let info = sweep::merge_streams(inputs, &mut w, m.total)
            .map_err(|e| anyhow!("sweep merge: {e}"))?;
        w.flush()?;
        merged = Some(info);
        Ok(())
    })
    .map_err(|e| {
        // The merge's own error is the one line worth showing.
        match e
            .chain()
            .find(|c| c.to_string().starts_with("sweep merge: "))
        {
            Some(c) => anyhow!("{c}"),
            None => e,
        }
    })?;
    let merged = merged.expect("the merge ran");
    atomic_write_with(&sweep::sidecar_path(&m.out), "", |tmp| {
        std::fs::write(tmp, merged.identity.to_json())
            .with_context(|| format!("cannot write temporary file {}", tmp.display()))
    })?;
    let mut text = format!(
        "merged {} file{}: {} runs -> {}\n",
        m.files.len(),
        if m.files.len() == 1 { "" } else { "s" },
        merged.runs,
        m.out.display()
    );
    if let Some(dir) = &m.figures {
        let base = load_base(m.scenario.as_deref(), &m.set)?;
        let hash = SweepIdentity::scenario_hash(&base);
        if hash != merged.identity.scenario {
            bail!(
                "sweep merge --figures: the --scenario and --set given (hash {hash:016x}) are not the sweep's base scenario (hash {:016x}); give the sweep's own",
                merged.identity.scenario
            );
        }
        if merged.runs > sweep::MAX_RUNS_PER_PROCESS {
            bail!(
                "sweep merge --figures: {} runs, more than the {} drawn at once; merge without --figures",
                merged.runs,
                sweep::MAX_RUNS_PER_PROCESS
            );
        }
        let name = m.out.display().to_string();
        let merged_text =
            std::fs::read_to_string(&m.out).with_context(|| format!("cannot read {name}"))?;
        let parsed = sweep::parse_csv(&name, &(merged.identity.line() + &merged_text))
            .map_err(|e| anyhow!("sweep merge: {e}"))?;
        drop(merged_text);
        let plan = Plan::from_rows(&base, &parsed.keys, &parsed.rows)
            .map_err(|e| anyhow!("sweep merge --figures: {e}"))?;
        let rows = parsed.rows;
        let summary = summary_text(&plan, None, &(0..plan.total), &rows, None);
        let fig_dir = dir.join("figures");
        let (figs, notes) = sweep_figures(&fig_dir, &base, &plan, &rows)?;
        let html = dir.join("sweep.html");
        write_html(&html, &base, &plan, &rows, &summary, &figs, &notes)?;
        let _ = writeln!(
            text,
            "{summary}wrote {}, {} figures in {}",
            html.display(),
            figs.len(),
            fig_dir.display()
        );
    }
    print_stdout(&text)
}

/// Print to stdout; a closed pipe (`cprrm sweep ... | head -1`) is not an
/// error.
pub(crate) fn print_stdout(text: &str) -> Result<()> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.context("cannot write to stdout"),
    }
}

/// One controller's share of a robustness study (`--plant-only`).
struct Robustness {
    /// The controller (`controller.kind`), or `all` without that axis.
    controller: String,
    /// The runs' largest tracking errors \[m\], sorted (runs that never
    /// started are left out; they count against `passed`).
    errors_m: Vec<f64>,
    /// Runs whose verdict is not `failed`.
    passed: usize,
    /// All runs.
    runs: usize,
}

/// The robustness of each controller over the plant variants of `rows`:
/// grouped by the `controller.kind` axis when the sweep has one.
fn robustness(plan: &Plan, rows: &[Row]) -> Vec<Robustness> {
    let axis = plan
        .axes
        .iter()
        .position(|a| sweep::canonical_key(&a.key) == "controller.kind");
    let mut groups: Vec<Robustness> = Vec::new();
    for r in rows {
        let name = axis.map_or_else(
            || "all".to_string(),
            |k| r.values[k].trim_matches('"').to_string(),
        );
        let g = match groups.iter().position(|g| g.controller == name) {
            Some(i) => &mut groups[i],
            None => {
                groups.push(Robustness {
                    controller: name,
                    errors_m: Vec::new(),
                    passed: 0,
                    runs: 0,
                });
                groups.last_mut().expect("pushed")
            }
        };
        g.runs += 1;
        if r.verdict() != Verdict::Failed {
            g.passed += 1;
        }
        if let Some(m) = &r.metrics {
            if m.max_position_error_m.is_finite() {
                g.errors_m.push(m.max_position_error_m);
            }
        }
    }
    for g in &mut groups {
        g.errors_m.sort_by(f64::total_cmp);
    }
    groups
}

/// The median of sorted values (NaN for none).
fn median(sorted: &[f64]) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => sorted[n / 2],
        n => 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]),
    }
}

/// The robustness table as text and as CSV (errors in mm).
fn robustness_table(groups: &[Robustness]) -> (String, String) {
    let mut text = String::from(
        "robustness (the controller's model held at the base scenario, the plant varied):\n",
    );
    let mut csv =
        String::from("controller,runs,passed,pass_share,worst_error_mm,median_error_mm\n");
    for g in groups {
        let worst = g.errors_m.last().copied().unwrap_or(f64::NAN) * 1e3;
        let med = median(&g.errors_m) * 1e3;
        let share = g.passed as f64 / g.runs.max(1) as f64;
        let _ = writeln!(
            text,
            "  {}: {} runs, worst max |p_ref - p| {worst:.4} mm, median {med:.4} mm, {} pass the verdict ({:.0} %)",
            g.controller,
            g.runs,
            g.passed,
            100.0 * share
        );
        let _ = writeln!(
            csv,
            "{},{},{},{share},{worst},{med}",
            g.controller, g.runs, g.passed
        );
    }
    (text, csv)
}

/// The robustness figure: each controller's tracking errors sorted, against
/// the share of plant variants at or below them.
fn robustness_figure(dir: &Path, groups: &[Robustness]) -> Result<Figure> {
    let series: Vec<(String, Vec<(f64, f64)>)> = groups
        .iter()
        .map(|g| {
            let n = g.errors_m.len();
            (
                g.controller.clone(),
                g.errors_m
                    .iter()
                    .enumerate()
                    .map(|(i, e)| ((i + 1) as f64 / n as f64 * 100.0, e * 1e3))
                    .collect(),
            )
        })
        .collect();
    figures::line_plot(
        dir,
        "robustness",
        "Tracking error over the plant variants (controller's model fixed)",
        "plant variants at or below [%]",
        "max |p_ref - p| [mm]",
        &series,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_file_names_round_trip() {
        let s = Shard { k: 3, n: 12 };
        let name = csv_name(Some(s));
        assert_eq!(name, "sweep.shard-3-of-12.csv");
        assert_eq!(
            shard_of_name(Path::new(&format!("a/b/{name}"))),
            Some((3, 12))
        );
        assert_eq!(shard_of_name(Path::new("sweep.csv")), None);
    }

    #[test]
    fn a_missing_last_shard_is_named() {
        let files: Vec<PathBuf> = ["sweep.shard-2-of-3.csv", "x/sweep.shard-1-of-3.csv"]
            .iter()
            .map(PathBuf::from)
            .collect();
        let e = check_shard_names(&files).unwrap_err().to_string();
        assert_eq!(
            e,
            "shard 3 of 3 missing: the files are named *shard-K-of-3.csv, but no file has K = 3"
        );
        assert!(check_shard_names(&[PathBuf::from("a.csv"), PathBuf::from("b.csv")]).is_ok());
    }

    #[test]
    fn non_numeric_axes_plot_at_value_positions() {
        let a = Axis::parse("model.formulation=exact,paper").unwrap();
        let p = PlotAxis::of(&a);
        assert_eq!(p.xs, [1.0, 2.0]);
        assert_eq!(p.label, "model.formulation (1 = exact, 2 = paper)");
        // Unsorted numbers are drawn sorted.
        let p = PlotAxis::of(&Axis::parse("controller.kp=80,40,60").unwrap());
        assert_eq!((p.xs, p.order), (vec![40.0, 60.0, 80.0], vec![1, 2, 0]));
    }
}
