//! Parameter sweeps: run one scenario over the Cartesian product of value
//! lists of scenario keys, in parallel, and tabulate what each run found.
//!
//! An [`Axis`] is one key and its values (`controller.kp=40:120:9`, a range;
//! `model.formulation=exact,paper`, a list). A [`Plan`] is the product of the
//! axes, numbered row-major with the last axis varying fastest. Every run is a
//! [`Row`] of [`Metrics`] taken from its [`Summary`]; a run that fails to
//! build or stops on an error is recorded with its message and does not stop
//! the sweep.
//!
//! ```
//! use cprrm::scenario::Scenario;
//! use cprrm::sweep::{run_sweep, Axis, Plan};
//!
//! let mut base = Scenario::paper();
//! base.set("simulation.duration_s", "0.05").unwrap();
//! let axes = vec![Axis::parse("controller.kp=40,-1").unwrap()];
//! let plan = Plan::new(&base, axes).unwrap();
//! let all: Vec<usize> = (0..plan.total).collect();
//! let rows = run_sweep(&base, &plan, &all, false, &|_| {});
//! assert!(rows[0].0.metrics.as_ref().unwrap().completed);
//! assert_eq!(
//!     rows[1].0.error.as_deref(),
//!     Some("controller.kp must be > 0, got -1")
//! );
//! ```
//!
//! Large sweeps can be split with [`Shard`]: the `k`-th of `n` deterministic,
//! contiguous slices of the run numbers, run anywhere (a Slurm job array, any
//! batch system), and joined again with [`merge_csv`].

use crate::scenario::{Scenario, ScenarioError};
use crate::sim::{self, ReferenceSamples, Summary, Trace};
use rayon::prelude::*;
use std::collections::hash_map::DefaultHasher;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::hash::{Hash, Hasher};
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Largest number of values of one range axis (`START:STOP:COUNT`).
pub const MAX_AXIS_VALUES: usize = 1_000_000;

/// Largest number of runs of a [`Plan`].
pub const MAX_RUNS: usize = 100_000_000;

/// List axes with at most this many values have every value checked by
/// [`Plan::new`]; longer ones only their first (ranges are all numbers of one
/// type, so the first stands for all).
const CHECK_ALL_VALUES_UP_TO: usize = 10_000;

/// How many missing run numbers a merge error lists.
const MISSING_LISTED: usize = 10;

/// The metric columns of the sweep CSV, after `index` and the axis keys.
pub const METRIC_COLUMNS: [&str; 10] = [
    "completed",
    "t_reached_s",
    "max_position_error_m",
    "max_theta_error_rad",
    "max_abs_voltage_v",
    "min_tension_n",
    "time_negative_or_slack_s",
    "region_switches",
    "rhs_evals",
    "error",
];

/// Errors of sweep planning, sharding and merging. One line each; axis
/// errors quote the axis text and name the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// An axis is malformed, e.g.
    /// ``axis `controller.kp=40:120:0`: COUNT must be >= 1, got 0``.
    #[error("axis `{text}`: {reason}")]
    Axis {
        /// The axis as written (`KEY=SPEC`).
        text: String,
        /// What is wrong, with the offending part.
        reason: String,
    },
    /// An axis names an unknown key or a value of the wrong type; the
    /// scenario's message names the key.
    #[error("axis `{text}`: {source}")]
    Key {
        /// The axis as written (`KEY=SPEC`).
        text: String,
        /// Why the scenario refused the value.
        source: ScenarioError,
    },
    /// The plan as a whole is invalid (no axis, a key swept twice, too many
    /// runs).
    #[error("{0}")]
    Plan(String),
    /// A shard is malformed, e.g. ``shard `3/2`: K must be in 1..=2, got 3``.
    #[error("shard `{text}`: {reason}")]
    Shard {
        /// The shard as written (`K/N`).
        text: String,
        /// What is wrong.
        reason: String,
    },
    /// Sweep CSV files cannot be read or merged (different headers,
    /// duplicate or missing runs, a malformed line, rows that are not a
    /// whole sweep).
    #[error("{0}")]
    Merge(String),
}

fn axis_err(text: &str, reason: impl Into<String>) -> SweepError {
    SweepError::Axis {
        text: text.to_string(),
        reason: reason.into(),
    }
}

// ---------------------------------------------------------------------------
// Axes and plans
// ---------------------------------------------------------------------------

/// One swept scenario key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The scenario key, as for [`Scenario::set`]: `controller.kp`,
    /// `winch.r0_m` (all winches), `winch[2].r0_m` (winch 2 only).
    pub key: String,
    /// The values as TOML value text, in sweep order: as given for a list,
    /// formatted numbers for a range (`40`, `50`, ..., `120`).
    pub values: Vec<String>,
    /// The values as numbers, when all of them are (ranges always are).
    pub numeric: Option<Vec<f64>>,
}

impl Axis {
    /// Parse `KEY=START:STOP:COUNT` (`COUNT` evenly spaced values from
    /// `START` to `STOP` inclusive; `COUNT = 1` gives `[START]`) or
    /// `KEY=V1,V2,...` (a list of TOML values; strings may be bare,
    /// `model.formulation=exact,paper`; commas inside `[...]` or quotes do not
    /// split, so `trajectory.end_m=[0.4,0.31,-0.1],[0.3,0.3,-0.2]` has two
    /// values).
    ///
    /// Range values are rounded to 13 significant digits, so that
    /// `0.3:1.5:5` gives exactly `0.3, 0.6, 0.9, 1.2, 1.5`.
    ///
    /// The key is not checked here; [`Plan::new`] checks it against a
    /// scenario.
    ///
    /// # Errors
    /// [`SweepError::Axis`] for a missing `=` or key, an empty list or list
    /// item, non-numeric or non-finite range bounds, or a bad count.
    pub fn parse(text: &str) -> Result<Axis, SweepError> {
        let Some((key, spec)) = text.split_once('=') else {
            return Err(axis_err(
                text,
                "expected KEY=START:STOP:COUNT or KEY=V1,V2,... (missing `=`)",
            ));
        };
        let key = key.trim();
        let spec = spec.trim();
        if key.is_empty() {
            return Err(axis_err(text, "the key before `=` is empty"));
        }
        if key.contains(char::is_whitespace) {
            return Err(axis_err(text, format!("the key `{key}` contains a space")));
        }
        if spec.is_empty() {
            return Err(axis_err(text, format!("{key} has an empty list of values")));
        }
        let parts = split_top_level(spec, ':');
        if parts.len() > 1 {
            return parse_range(text, key, &parts);
        }
        let values: Vec<String> = split_top_level(spec, ',')
            .into_iter()
            .map(|v| v.trim().to_string())
            .collect();
        if let Some(i) = values.iter().position(|v| v.is_empty()) {
            return Err(axis_err(
                text,
                format!("value {} of {key} is empty (two commas in a row?)", i + 1),
            ));
        }
        let numeric: Option<Vec<f64>> = values.iter().map(|v| v.parse::<f64>().ok()).collect();
        Ok(Axis {
            key: key.to_string(),
            values,
            numeric,
        })
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether the axis has no values (never, for a parsed axis).
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
}

/// Split at `sep` outside brackets, braces and quotes.
fn split_top_level(s: &str, sep: char) -> Vec<&str> {
    let mut parts = Vec::new();
    let mut depth = 0i32;
    let mut quote: Option<char> = None;
    let mut start = 0;
    for (i, c) in s.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None => match c {
                '"' | '\'' => quote = Some(c),
                '[' | '{' => depth += 1,
                ']' | '}' => depth -= 1,
                c if c == sep && depth == 0 => {
                    parts.push(&s[start..i]);
                    start = i + c.len_utf8();
                }
                _ => {}
            },
        }
    }
    parts.push(&s[start..]);
    parts
}

fn parse_range(text: &str, key: &str, parts: &[&str]) -> Result<Axis, SweepError> {
    let [start, stop, count] = parts else {
        return Err(axis_err(
            text,
            format!(
                "a range is START:STOP:COUNT, got {} part(s) separated by `:`",
                parts.len()
            ),
        ));
    };
    let bound = |name: &str, s: &str| -> Result<f64, SweepError> {
        let s = s.trim();
        match s.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(x) => Err(axis_err(text, format!("{name} must be finite, got {x}"))),
            Err(_) => Err(axis_err(
                text,
                format!("{name} must be a number, got `{s}` (ranges are numeric; list strings as {key}=a,b)"),
            )),
        }
    };
    let a = bound("START", start)?;
    let b = bound("STOP", stop)?;
    let count_s = count.trim();
    let n: usize = count_s.parse().map_err(|_| {
        axis_err(
            text,
            format!("COUNT must be a whole number >= 1, got `{count_s}`"),
        )
    })?;
    if n == 0 {
        return Err(axis_err(text, "COUNT must be >= 1, got 0"));
    }
    if n > MAX_AXIS_VALUES {
        return Err(axis_err(
            text,
            format!("COUNT must be <= {MAX_AXIS_VALUES}, got {n}"),
        ));
    }
    let numeric: Vec<f64> = (0..n).map(|i| range_value(a, b, i, n)).collect();
    Ok(Axis {
        key: key.to_string(),
        values: numeric.iter().map(|x| format!("{x}")).collect(),
        numeric: Some(numeric),
    })
}

/// The `i`-th of `n` evenly spaced values from `a` to `b` inclusive, rounded
/// to 13 significant digits (and to zero below 1e-12 of the range's scale),
/// so that decimal ranges come out as written.
fn range_value(a: f64, b: f64, i: usize, n: usize) -> f64 {
    if i == 0 || n == 1 {
        return a;
    }
    if i == n - 1 {
        return b;
    }
    let x = a + (b - a) * (i as f64 / (n - 1) as f64);
    if x.abs() <= 1e-12 * a.abs().max(b.abs()) {
        return 0.0;
    }
    format!("{x:.12e}").parse().unwrap_or(x)
}

/// A sweep plan: the Cartesian product of its axes. Run `index` (0-based)
/// takes the values of [`Plan::point`]; numbering is row-major with the last
/// axis varying fastest.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The axes, in the order given.
    pub axes: Vec<Axis>,
    /// Number of runs, the product of the axis lengths.
    pub total: usize,
}

impl Plan {
    /// The plan of `axes`, after checking every key against `base`: the
    /// first value of each axis (every value, for lists of up to 10 000) is
    /// applied to a copy of `base`, so that a misspelt key or a value of the
    /// wrong type fails here, before any run. Ranges of values (e.g. a
    /// negative gain) are checked per run by [`Scenario::build`] and fail
    /// only that run.
    ///
    /// # Errors
    /// [`SweepError::Key`] naming the key; [`SweepError::Plan`] for no axis,
    /// an empty axis, a key swept twice, or more than [`MAX_RUNS`] runs.
    pub fn new(base: &Scenario, axes: Vec<Axis>) -> Result<Plan, SweepError> {
        if axes.is_empty() {
            return Err(SweepError::Plan(
                "a sweep needs at least one axis (KEY=SPEC)".into(),
            ));
        }
        let mut total: usize = 1;
        for (i, axis) in axes.iter().enumerate() {
            if axis.values.is_empty() {
                return Err(SweepError::Plan(format!("axis {} has no values", axis.key)));
            }
            if let Some(other) = axes[..i].iter().find(|a| a.key == axis.key) {
                return Err(SweepError::Plan(format!(
                    "{} is swept by two axes; give all its values in one",
                    other.key
                )));
            }
            let text = format!("{}={}", axis.key, axis.values.join(","));
            let check = if axis.values.len() <= CHECK_ALL_VALUES_UP_TO {
                axis.values.len()
            } else {
                1
            };
            let mut probe = base.clone();
            for v in &axis.values[..check] {
                probe.set(&axis.key, v).map_err(|source| SweepError::Key {
                    text: text.clone(),
                    source,
                })?;
            }
            total = total
                .checked_mul(axis.values.len())
                .filter(|&t| t <= MAX_RUNS)
                .ok_or_else(|| {
                    SweepError::Plan(format!(
                        "the sweep has more than {MAX_RUNS} runs; split it or use fewer values"
                    ))
                })?;
        }
        Ok(Plan { axes, total })
    }

    /// The value index along each axis of run `index`.
    ///
    /// # Panics
    /// If `index >= self.total`.
    pub fn coords(&self, index: usize) -> Vec<usize> {
        assert!(
            index < self.total,
            "run {index} is outside the plan of {} runs",
            self.total
        );
        let mut rest = index;
        let mut c = vec![0; self.axes.len()];
        for (k, axis) in self.axes.iter().enumerate().rev() {
            c[k] = rest % axis.len();
            rest /= axis.len();
        }
        c
    }

    /// The values (TOML text, one per axis) of run `index`.
    ///
    /// # Panics
    /// If `index >= self.total`.
    pub fn point(&self, index: usize) -> Vec<&str> {
        self.coords(index)
            .iter()
            .zip(&self.axes)
            .map(|(&c, a)| a.values[c].as_str())
            .collect()
    }

    /// `base` with the values of run `index` set.
    ///
    /// # Errors
    /// The scenario's error, naming the key (not for a plan made by
    /// [`Plan::new`] from the same `base`, which checked the keys).
    ///
    /// # Panics
    /// If `index >= self.total`.
    pub fn scenario(&self, base: &Scenario, index: usize) -> Result<Scenario, ScenarioError> {
        let mut s = base.clone();
        for (axis, v) in self.axes.iter().zip(self.point(index)) {
            s.set(&axis.key, v)?;
        }
        Ok(s)
    }

    /// The run numbers of `shard`: `[floor((k-1) total / n), floor(k total /
    /// n))`. The `n` shards are contiguous and cover every run exactly once;
    /// some are empty when `n > total`.
    pub fn shard(&self, shard: Shard) -> Range<usize> {
        shard.range(self.total)
    }
}

/// The `k`-th of `n` slices of a sweep (`--shard K/N`; `k` is 1-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Shard {
    /// Which slice, 1 to `n`.
    pub k: usize,
    /// Number of slices, >= 1.
    pub n: usize,
}

impl Shard {
    /// Parse `K/N` with `1 <= K <= N`.
    ///
    /// # Errors
    /// [`SweepError::Shard`] saying what is wrong.
    pub fn parse(text: &str) -> Result<Shard, SweepError> {
        let err = |reason: String| SweepError::Shard {
            text: text.to_string(),
            reason,
        };
        let Some((k, n)) = text.split_once('/') else {
            return Err(err(
                "expected K/N, e.g. 3/8 for the third of eight slices".into()
            ));
        };
        let num = |name: &str, s: &str| -> Result<usize, SweepError> {
            s.trim()
                .parse()
                .map_err(|_| err(format!("{name} must be a whole number, got `{}`", s.trim())))
        };
        let (k, n) = (num("K", k)?, num("N", n)?);
        if n == 0 {
            return Err(err("N must be >= 1, got 0".into()));
        }
        if !(1..=n).contains(&k) {
            return Err(err(format!(
                "K must be in 1..={n} (shards are numbered from 1), got {k}"
            )));
        }
        Ok(Shard { k, n })
    }

    /// The run numbers of this shard of `total` runs (see [`Plan::shard`]).
    ///
    /// # Panics
    /// If `k` is not in `1..=n`.
    pub fn range(self, total: usize) -> Range<usize> {
        assert!(
            self.n >= 1 && (1..=self.n).contains(&self.k),
            "invalid shard {self}"
        );
        let at = |j: usize| ((j as u128 * total as u128) / self.n as u128) as usize;
        at(self.k - 1)..at(self.k)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

impl std::str::FromStr for Shard {
    type Err = SweepError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Shard::parse(s)
    }
}

// ---------------------------------------------------------------------------
// Running
// ---------------------------------------------------------------------------

/// What one run found: the headline numbers of its [`Summary`], reduced
/// over winches, motors and cables.
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// Largest `|p_ref - p|` \[m\].
    pub max_position_error_m: f64,
    /// Largest `|theta_ref - theta|` over the three winches \[rad\].
    pub max_theta_error_rad: f64,
    /// Largest `|u|` over the three motors \[V\].
    pub max_abs_voltage_v: f64,
    /// Smallest tension over the three cables \[N\] (negative: a rigid cable
    /// pushed).
    pub min_tension_n: f64,
    /// Time in which any cable had a negative tension or was slack \[s\].
    pub time_negative_or_slack_s: f64,
    /// Region switches over all winches.
    pub region_switches: usize,
    /// Whether the run reached the end of the simulation.
    pub completed: bool,
    /// Simulated time reached \[s\].
    pub t_reached_s: f64,
    /// Right-hand-side evaluations of the integrator (0 for a run that
    /// stopped on an error: [`sim::run`] does not report the counters of a
    /// failed integration).
    pub rhs_evals: u64,
}

impl Metrics {
    /// The metrics of a run's summary.
    pub fn from_summary(s: &Summary) -> Metrics {
        Metrics {
            max_position_error_m: s.max_position_error_m,
            max_theta_error_rad: s.max_theta_error_rad.iter().copied().fold(0.0, f64::max),
            max_abs_voltage_v: s.max_abs_voltage_v.iter().copied().fold(0.0, f64::max),
            min_tension_n: s
                .min_tension_n
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
            time_negative_or_slack_s: s.time_negative_or_slack_s,
            region_switches: s.region_switches,
            completed: s.completed,
            t_reached_s: s.t_reached_s,
            rhs_evals: s.stats.rhs_evals,
        }
    }
}

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Run number in the [`Plan`].
    pub index: usize,
    /// The axis values of the run (TOML text, one per axis).
    pub values: Vec<String>,
    /// What the run found, up to where it stopped; `None` if it never
    /// started (the scenario did not build, or the initial state failed).
    pub metrics: Option<Metrics>,
    /// Why the run failed to build or stopped, if it did.
    pub error: Option<String>,
}

impl Row {
    /// Whether the run reached the end of the simulation.
    pub fn completed(&self) -> bool {
        self.error.is_none() && self.metrics.as_ref().is_some_and(|m| m.completed)
    }
}

/// Run one point of `plan`; the trace is recorded only with `record`.
///
/// # Panics
/// If `index >= plan.total`.
pub fn run_point(base: &Scenario, plan: &Plan, index: usize, record: bool) -> (Row, Option<Trace>) {
    run_built(plan, index, plan.scenario(base, index), record, None)
}

/// Run point `index` from its scenario, with the shared reference table of
/// its group if it has one.
fn run_built(
    plan: &Plan,
    index: usize,
    scenario: Result<Scenario, ScenarioError>,
    record: bool,
    shared: Option<&SharedReference>,
) -> (Row, Option<Trace>) {
    let values: Vec<String> = plan.point(index).iter().map(|v| v.to_string()).collect();
    let model = match scenario.and_then(|s| s.build()) {
        Ok(m) => m,
        Err(e) => {
            let row = Row {
                index,
                values,
                metrics: None,
                error: Some(e.to_string()),
            };
            return (row, None);
        }
    };
    let table = shared.and_then(|s| s.acquire(&model));
    let reference = table.as_deref().filter(|t| t.fits(&model));
    let mut out = if record {
        let mut rec = sim::TraceRecorder::default();
        let mut out = sim::run_observed(&model, reference, &mut rec);
        out.trace = rec.trace;
        out
    } else {
        sim::run_observed(&model, reference, &mut ())
    };
    let trace = std::mem::take(&mut out.trace);
    // `regions` is filled once the initial state is set up, i.e. the run
    // started; a failure before that leaves no metrics worth reporting.
    let started = !out.summary.regions.is_empty();
    let row = Row {
        index,
        values,
        metrics: started.then(|| Metrics::from_summary(&out.summary)),
        error: out.error.as_ref().map(|e| e.to_string()),
    };
    (row, record.then_some(trace))
}

/// Everything the reference motion in winch coordinates depends on: the box,
/// the winches (with their initial wound lengths), the path, the accounting
/// (from the formulation), the duration and the output interval. Runs with
/// equal keys share one [`ReferenceSamples`] table.
fn reference_key(s: &Scenario) -> String {
    // `Debug` prints every f64 exactly (shortest round-trip form).
    format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
        s.workspace,
        s.winch,
        s.trajectory,
        s.model.formulation.accounting(),
        s.simulation.duration_s.to_bits(),
        s.simulation.output_interval_s.to_bits(),
    )
}

/// The reference table of a group of runs: built by the group's first run,
/// dropped when its last run ends, so a sweep holds at most about one table
/// per worker thread. Runs that start while the table is being built do not
/// wait for it; they solve their own reference.
struct SharedReference {
    state: Mutex<SharedState>,
    left: AtomicUsize,
}

enum SharedState {
    Unbuilt,
    Building,
    /// `None`: the table could not be made, or the group is done.
    Built(Option<Arc<ReferenceSamples>>),
}

impl SharedReference {
    fn new(runs: usize) -> Self {
        Self {
            state: Mutex::new(SharedState::Unbuilt),
            left: AtomicUsize::new(runs),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, SharedState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The group's table: made from `model` by the first caller; `None`
    /// while it is being made or if it could not be.
    fn acquire(&self, model: &sim::Model) -> Option<Arc<ReferenceSamples>> {
        {
            let mut state = self.lock();
            match &*state {
                SharedState::Built(table) => return table.clone(),
                SharedState::Building => return None,
                SharedState::Unbuilt => *state = SharedState::Building,
            }
        }
        let table = ReferenceSamples::new(model).ok().map(Arc::new);
        *self.lock() = SharedState::Built(table.clone());
        table
    }

    /// One run of the group is done; the last one drops the table.
    fn release(&self) {
        if self.left.fetch_sub(1, Ordering::AcqRel) == 1 {
            *self.lock() = SharedState::Built(None);
        }
    }
}

/// Run `indices` in parallel; `finish` turns each run into the caller's item.
/// Runs whose reference motion is the same (see [`reference_key`]) share one
/// table of it; they are started group by group, so few tables are alive at
/// once. Results come back in the order of `indices`.
fn run_grouped<T: Send>(
    base: &Scenario,
    plan: &Plan,
    indices: &[usize],
    record: bool,
    finish: &(dyn Fn(Row, Option<Trace>) -> T + Sync),
) -> Vec<T> {
    // Group the positions by reference key, in order of first appearance.
    // Keys are hashed, so the grouping costs a few words per run whatever
    // the scenario's size; in the unlikely case of a collision,
    // `ReferenceSamples::fits` and the check of `p_ref` at every sample still
    // keep a mismatched table from being used.
    let keys: Vec<Option<u64>> = indices
        .par_iter()
        .map(|&i| {
            plan.scenario(base, i).ok().map(|s| {
                let mut h = DefaultHasher::new();
                reference_key(&s).hash(&mut h);
                h.finish()
            })
        })
        .collect();
    let mut group_of_key: HashMap<u64, usize> = HashMap::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    let mut solo: Vec<usize> = Vec::new();
    for (pos, key) in keys.iter().enumerate() {
        match key {
            Some(k) => {
                let next = members.len();
                let g = *group_of_key.entry(*k).or_insert(next);
                if g == next {
                    members.push(Vec::new());
                }
                members[g].push(pos);
            }
            None => solo.push(pos),
        }
    }
    drop((keys, group_of_key));
    let mut order: Vec<(usize, Option<usize>)> = Vec::with_capacity(indices.len());
    let mut shared: Vec<SharedReference> = Vec::new();
    for m in &members {
        if m.len() >= 2 {
            order.extend(m.iter().map(|&pos| (pos, Some(shared.len()))));
            shared.push(SharedReference::new(m.len()));
        } else {
            solo.extend(m);
        }
    }
    drop(members);
    order.extend(solo.iter().map(|&pos| (pos, None)));
    // One task per run (runs take milliseconds, so the overhead is nil): a
    // worker that runs out of work can then take any single run left, which
    // keeps the tail of a small sweep short.
    let mut done: Vec<(usize, T)> = order
        .into_par_iter()
        .with_max_len(1)
        .map(|(pos, group)| {
            let g = group.map(|g| &shared[g]);
            let i = indices[pos];
            let (row, trace) = run_built(plan, i, plan.scenario(base, i), record, g);
            if let Some(g) = g {
                g.release();
            }
            (pos, finish(row, trace))
        })
        .collect();
    done.sort_unstable_by_key(|(pos, _)| *pos);
    done.into_iter().map(|(_, t)| t).collect()
}

/// Run the points `indices` of `plan` on the current rayon pool (the global
/// one, or the pool of an enclosing `ThreadPool::install`), in parallel.
/// `on_done` is called from the worker threads as each run finishes (for a
/// progress bar). Results come back in the order of `indices`. Traces are
/// recorded and returned only with `keep_traces`; otherwise memory does not
/// grow with the length of the runs.
///
/// Runs that share the robot, the path and the output grid (a sweep over
/// controller, motor, gear or carrier keys) share one table of the reference
/// at the output samples ([`sim::ReferenceSamples`]); their results agree
/// with [`sim::run`] to round-off.
///
/// With `keep_traces`, every trace is held until the sweep ends; to write
/// traces as they come, use [`run_sweep_streaming`].
///
/// # Panics
/// If an index is `>= plan.total`.
pub fn run_sweep(
    base: &Scenario,
    plan: &Plan,
    indices: &[usize],
    keep_traces: bool,
    on_done: &(dyn Fn(&Row) + Sync),
) -> Vec<(Row, Option<Trace>)> {
    run_grouped(base, plan, indices, keep_traces, &|row, trace| {
        on_done(&row);
        (row, trace)
    })
}

/// [`run_sweep`] that hands each run's trace (recorded only with `record`)
/// to `on_done` and then drops it, so memory stays bounded by the number of
/// worker threads even when traces are kept (written out by `on_done`).
///
/// # Panics
/// If an index is `>= plan.total`.
pub fn run_sweep_streaming(
    base: &Scenario,
    plan: &Plan,
    indices: &[usize],
    record: bool,
    on_done: &(dyn Fn(&Row, Option<&Trace>) + Sync),
) -> Vec<Row> {
    run_grouped(base, plan, indices, record, &|row, trace| {
        on_done(&row, trace.as_ref());
        row
    })
}

// ---------------------------------------------------------------------------
// CSV
// ---------------------------------------------------------------------------

/// Quote a CSV field if it holds a comma, quote or line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The header line of the sweep CSV (with its newline): `index`, one column
/// per axis named by its key, then [`METRIC_COLUMNS`].
pub fn csv_header(plan: &Plan) -> String {
    let mut cols: Vec<String> = vec!["index".into()];
    cols.extend(plan.axes.iter().map(|a| csv_field(&a.key)));
    cols.extend(METRIC_COLUMNS.iter().map(|c| c.to_string()));
    cols.join(",") + "\n"
}

/// One line of the sweep CSV (with its newline). Floats are written in
/// shortest round-trip form; a run that never started has `completed` false
/// and empty metric cells; `error` is empty for a good run and quoted when it
/// holds a comma or quote.
pub fn csv_row(row: &Row) -> String {
    let mut s = row.index.to_string();
    for v in &row.values {
        s.push(',');
        s.push_str(&csv_field(v));
    }
    match &row.metrics {
        Some(m) => {
            let _ = write!(
                s,
                ",{},{},{},{},{},{},{},{},{}",
                m.completed && row.error.is_none(),
                m.t_reached_s,
                m.max_position_error_m,
                m.max_theta_error_rad,
                m.max_abs_voltage_v,
                m.min_tension_n,
                m.time_negative_or_slack_s,
                m.region_switches,
                m.rhs_evals
            );
        }
        None => s.push_str(",false,,,,,,,,"),
    }
    s.push(',');
    if let Some(e) = &row.error {
        // One line per run, whatever the message.
        s.push_str(&csv_field(&e.replace(['\r', '\n'], " ")));
    }
    s.push('\n');
    s
}

/// The whole sweep CSV of `rows` (header and one line per row, in the order
/// given).
pub fn csv(plan: &Plan, rows: &[Row]) -> String {
    let mut s = csv_header(plan);
    for r in rows {
        s.push_str(&csv_row(r));
    }
    s
}

/// Merge sweep CSV files (e.g. the shards of one sweep) into one, sorted by
/// run number. `inputs` are `(name, text)` pairs; names appear in errors.
///
/// Checks that all headers are identical and that no run appears twice.
/// Missing runs are an error listing how many and the first few: gaps below
/// the largest run number found, and with `expected_total` (the plan's
/// number of runs) also missing runs at the end.
///
/// # Errors
/// [`SweepError::Merge`] for no input, an empty file, different headers, a
/// line without a run number, duplicate or missing runs.
pub fn merge_csv(
    inputs: &[(String, String)],
    expected_total: Option<usize>,
) -> Result<String, SweepError> {
    let merr = |m: String| SweepError::Merge(m);
    let Some(((first_name, first_text), _)) = inputs.split_first() else {
        return Err(merr("nothing to merge: no input files".into()));
    };
    let header_of = |name: &str, text: &str| -> Result<String, SweepError> {
        match text.lines().next() {
            Some(h) if h.starts_with("index,") => Ok(h.trim_end_matches('\r').to_string()),
            Some(_) => Err(merr(format!(
                "{name}: not a sweep CSV (the header does not start with `index,`)"
            ))),
            None => Err(merr(format!("{name}: empty file, not a sweep CSV"))),
        }
    };
    let header = header_of(first_name, first_text)?;
    let mut rows: Vec<(usize, &str, &str)> = Vec::new();
    for (name, text) in inputs {
        let h = header_of(name, text)?;
        if h != header {
            return Err(merr(format!(
                "{name}: header differs from {first_name}'s (not the same sweep?): `{h}` vs `{header}`"
            )));
        }
        for (ln, line) in text.lines().enumerate().skip(1) {
            let line = line.trim_end_matches('\r');
            if line.is_empty() {
                continue;
            }
            let cell = line.split(',').next().unwrap_or("");
            let index: usize = cell
                .parse()
                .map_err(|_| merr(format!("{name}:{}: `{cell}` is not a run number", ln + 1)))?;
            rows.push((index, line, name));
        }
    }
    rows.sort_by_key(|r| r.0);
    if let Some(w) = rows.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(merr(format!(
            "run {} appears twice (in {} and {}); were shards of different splits mixed?",
            w[0].0, w[0].2, w[1].2
        )));
    }
    let end = match (expected_total, rows.last()) {
        (Some(t), Some(last)) if last.0 >= t => {
            return Err(merr(format!(
                "run {} is beyond the expected {t} runs (0 to {})",
                last.0,
                t.saturating_sub(1)
            )))
        }
        (Some(t), _) => t,
        (None, Some(last)) => last.0 + 1,
        (None, None) => 0,
    };
    if rows.len() != end {
        let mut missing = Vec::new();
        let mut have = rows.iter().map(|r| r.0).peekable();
        for i in 0..end {
            if have.peek() == Some(&i) {
                have.next();
            } else {
                missing.push(i);
            }
        }
        let listed: Vec<String> = missing
            .iter()
            .take(MISSING_LISTED)
            .map(|i| i.to_string())
            .collect();
        return Err(merr(format!(
            "{} of {end} runs missing (first: {}{}); was a shard not run or its file not given?",
            missing.len(),
            listed.join(", "),
            if missing.len() > MISSING_LISTED {
                ", ..."
            } else {
                ""
            }
        )));
    }
    let mut out = String::with_capacity(inputs.iter().map(|(_, t)| t.len()).sum());
    out.push_str(&header);
    out.push('\n');
    for (_, line, _) in rows {
        out.push_str(line);
        out.push('\n');
    }
    Ok(out)
}

/// Split one line of a sweep CSV into its fields, undoing the quoting of
/// [`csv_row`] (RFC 4180: a quoted field may hold commas and doubled quotes).
fn split_csv_line(line: &str) -> Result<Vec<String>, &'static str> {
    let mut fields = Vec::new();
    let mut chars = line.chars().peekable();
    loop {
        let mut field = String::new();
        if chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next() {
                    Some('"') if chars.peek() == Some(&'"') => {
                        chars.next();
                        field.push('"');
                    }
                    Some('"') => break,
                    Some(c) => field.push(c),
                    None => return Err("a quoted field is not closed"),
                }
            }
            match chars.next() {
                None => {
                    fields.push(field);
                    return Ok(fields);
                }
                Some(',') => {}
                Some(_) => return Err("text after a closing quote"),
            }
        } else {
            loop {
                match chars.next() {
                    None => {
                        fields.push(field);
                        return Ok(fields);
                    }
                    Some(',') => break,
                    Some(c) => field.push(c),
                }
            }
        }
        fields.push(field);
    }
}

/// Read a sweep CSV, as [`csv`] or [`merge_csv`] write it: the axis keys of
/// its header and one [`Row`] per line, in file order. `name` names the
/// file in errors.
///
/// # Errors
/// [`SweepError::Merge`] naming the file and line, for a header that is not
/// a sweep CSV's, a line with the wrong number of fields, or a cell that is
/// not a number of its column.
pub fn parse_csv(name: &str, text: &str) -> Result<(Vec<String>, Vec<Row>), SweepError> {
    let err = |ln: usize, m: String| SweepError::Merge(format!("{name}:{ln}: {m}"));
    let mut lines = text.lines().map(|l| l.trim_end_matches('\r'));
    let header = lines
        .next()
        .ok_or_else(|| SweepError::Merge(format!("{name}: empty file, not a sweep CSV")))?;
    let cols = split_csv_line(header).map_err(|e| err(1, e.into()))?;
    let n_axes = cols.len().saturating_sub(1 + METRIC_COLUMNS.len());
    if cols.first().map(String::as_str) != Some("index")
        || cols.len() < 2 + METRIC_COLUMNS.len()
        || cols[1 + n_axes..] != METRIC_COLUMNS
    {
        return Err(err(
            1,
            format!(
                "not a sweep CSV header: expected `index`, the axis keys, then {}",
                METRIC_COLUMNS.join(",")
            ),
        ));
    }
    let keys = cols[1..1 + n_axes].to_vec();
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate() {
        let ln = k + 2;
        if line.is_empty() {
            continue;
        }
        let f = split_csv_line(line).map_err(|e| err(ln, e.into()))?;
        if f.len() != cols.len() {
            return Err(err(
                ln,
                format!("{} fields where the header has {}", f.len(), cols.len()),
            ));
        }
        let m = &f[1 + n_axes..];
        let cell = |i: usize| -> Result<f64, SweepError> {
            m[i].parse::<f64>().map_err(|_| {
                err(
                    ln,
                    format!("{} = `{}` is not a number", METRIC_COLUMNS[i], m[i]),
                )
            })
        };
        let count = |i: usize| -> Result<u64, SweepError> {
            m[i].parse::<u64>().map_err(|_| {
                err(
                    ln,
                    format!("{} = `{}` is not a count", METRIC_COLUMNS[i], m[i]),
                )
            })
        };
        let index = f[0]
            .parse::<usize>()
            .map_err(|_| err(ln, format!("`{}` is not a run number", f[0])))?;
        let completed = match m[0].as_str() {
            "true" => true,
            "false" => false,
            other => {
                return Err(err(
                    ln,
                    format!("completed = `{other}` is not true or false"),
                ))
            }
        };
        // A run that never started has empty metric cells.
        let metrics = if m[1].is_empty() {
            None
        } else {
            Some(Metrics {
                completed,
                t_reached_s: cell(1)?,
                max_position_error_m: cell(2)?,
                max_theta_error_rad: cell(3)?,
                max_abs_voltage_v: cell(4)?,
                min_tension_n: cell(5)?,
                time_negative_or_slack_s: cell(6)?,
                region_switches: count(7)? as usize,
                rhs_evals: count(8)?,
            })
        };
        let error = m[9].clone();
        rows.push(Row {
            index,
            values: f[1..1 + n_axes].to_vec(),
            metrics,
            error: (!error.is_empty()).then_some(error),
        });
    }
    Ok((keys, rows))
}

impl Plan {
    /// The plan that numbered `rows`, a whole sweep sorted by run number (as
    /// [`merge_csv`] gives it): each axis takes its values in order of first
    /// appearance, and every row must then hold exactly the values the plan
    /// gives its run number. Keys and values are checked against `base` as
    /// in [`Plan::new`].
    ///
    /// # Errors
    /// [`SweepError::Merge`] when the rows are not the whole product of their
    /// values in row-major order; errors of [`Plan::new`].
    pub fn from_rows(base: &Scenario, keys: &[String], rows: &[Row]) -> Result<Plan, SweepError> {
        let axes: Vec<Axis> = keys
            .iter()
            .enumerate()
            .map(|(k, key)| {
                let mut values: Vec<String> = Vec::new();
                for r in rows {
                    if let Some(v) = r.values.get(k) {
                        if !values.contains(v) {
                            values.push(v.clone());
                        }
                    }
                }
                let numeric = values.iter().map(|v| v.parse::<f64>().ok()).collect();
                Axis {
                    key: key.clone(),
                    values,
                    numeric,
                }
            })
            .collect();
        let plan = Plan::new(base, axes)?;
        if plan.total != rows.len() {
            return Err(SweepError::Merge(format!(
                "{} rows, but their values span a product of {} runs: not a whole sweep",
                rows.len(),
                plan.total
            )));
        }
        for (i, r) in rows.iter().enumerate() {
            if r.index != i || r.values != plan.point(i) {
                return Err(SweepError::Merge(format!(
                    "row {} (run {}, values {}) is not run {i} of the product of the values ({})",
                    i + 1,
                    r.index,
                    r.values.join(", "),
                    plan.point(i).join(", ")
                )));
            }
        }
        Ok(plan)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(t: &str) -> Axis {
        Axis::parse(t).unwrap_or_else(|e| panic!("{t}: {e}"))
    }

    fn short_base() -> Scenario {
        let mut s = Scenario::paper();
        s.set("simulation.duration_s", "0.2").unwrap();
        s
    }

    fn plan(axes: &[&str]) -> Plan {
        Plan::new(&Scenario::paper(), axes.iter().map(|t| axis(t)).collect()).unwrap()
    }

    #[test]
    fn range_gives_count_values_from_start_to_stop() {
        let a = axis("controller.kd=0.3:1.5:5");
        assert_eq!(a.key, "controller.kd");
        let want = [0.3, 0.6, 0.9, 1.2, 1.5];
        let got = a.numeric.as_ref().unwrap();
        assert_eq!(got.len(), 5);
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() <= 1e-12, "{got:?}");
        }
        assert_eq!(a.values, ["0.3", "0.6", "0.9", "1.2", "1.5"]);
        assert_eq!(axis("controller.kp=40:120:9").values[1], "50");
        assert_eq!(axis("controller.kp=40:120:1").values, ["40"]);
        // Descending and through zero.
        assert_eq!(axis("x.y=0.2:-0.1:4").values, ["0.2", "0.1", "0", "-0.1"]);
    }

    #[test]
    fn lists_keep_values_and_respect_brackets_and_quotes() {
        let a = axis("winch.r0_m=0.012, 0.016,0.020");
        assert_eq!(a.values, ["0.012", "0.016", "0.020"]);
        assert_eq!(a.numeric, Some(vec![0.012, 0.016, 0.020]));
        let a = axis("model.formulation=exact,paper");
        assert_eq!(a.values, ["exact", "paper"]);
        assert_eq!(a.numeric, None);
        let a = axis("trajectory.end_m=[0.4,0.31,-0.1],[0.3,0.3,-0.2]");
        assert_eq!(a.values, ["[0.4,0.31,-0.1]", "[0.3,0.3,-0.2]"]);
        let a = axis("name=\"a,b\",'c:d'");
        assert_eq!(a.values, ["\"a,b\"", "'c:d'"]);
    }

    #[test]
    fn malformed_axes_name_the_text_and_the_reason() {
        let err = |t: &str| Axis::parse(t).unwrap_err().to_string();
        assert_eq!(
            err("controller.kp"),
            "axis `controller.kp`: expected KEY=START:STOP:COUNT or KEY=V1,V2,... (missing `=`)"
        );
        assert_eq!(
            err("controller.kp=40:120:0"),
            "axis `controller.kp=40:120:0`: COUNT must be >= 1, got 0"
        );
        assert_eq!(
            err("controller.kp=40:120:2.5"),
            "axis `controller.kp=40:120:2.5`: COUNT must be a whole number >= 1, got `2.5`"
        );
        assert_eq!(
            err("controller.kp=40:120"),
            "axis `controller.kp=40:120`: a range is START:STOP:COUNT, got 2 part(s) separated by `:`"
        );
        assert!(err("controller.kp=a:120:3").contains("START must be a number, got `a`"));
        assert!(err("controller.kp=1:inf:3").contains("STOP must be finite, got inf"));
        assert_eq!(
            err("controller.kp="),
            "axis `controller.kp=`: controller.kp has an empty list of values"
        );
        assert!(err("controller.kp=1,,2").contains("value 2 of controller.kp is empty"));
        assert!(err("=1,2").contains("the key before `=` is empty"));
    }

    #[test]
    fn plan_checks_keys_before_any_run() {
        let e = Plan::new(&Scenario::paper(), vec![axis("controler.kp=1,2")])
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("axis `controler.kp=1,2`: controler.kp is not a scenario key"),
            "{e}"
        );
        let e = Plan::new(
            &Scenario::paper(),
            vec![axis("model.formulation=exact,papr")],
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("model.formulation cannot be set to `papr`"),
            "{e}"
        );
        let e = Plan::new(
            &Scenario::paper(),
            vec![axis("controller.kp=1,2"), axis("controller.kp=3")],
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "controller.kp is swept by two axes; give all its values in one"
        );
        assert!(Plan::new(&Scenario::paper(), vec![]).is_err());
        // Out-of-range values are per-run errors, not plan errors.
        assert!(Plan::new(&Scenario::paper(), vec![axis("controller.kp=-1")]).is_ok());
    }

    #[test]
    fn product_is_row_major_with_the_last_axis_fastest() {
        let p = plan(&["controller.kp=40:120:9", "controller.kd=0.3:1.5:5"]);
        assert_eq!(p.total, 45);
        assert_eq!(p.point(0), ["40", "0.3"]);
        assert_eq!(p.point(1), ["40", "0.6"]);
        assert_eq!(p.point(4), ["40", "1.5"]);
        assert_eq!(p.point(5), ["50", "0.3"]);
        assert_eq!(p.point(44), ["120", "1.5"]);
        let mut seen = std::collections::HashSet::new();
        for i in 0..p.total {
            assert!(seen.insert(p.point(i)), "point {i} repeats");
        }
        let s = p.scenario(&Scenario::paper(), 7).unwrap();
        assert_eq!(
            (s.controller.kp.clone(), s.controller.kd.clone()),
            (
                crate::scenario::Gain::One(50.0),
                crate::scenario::Gain::One(0.9)
            )
        );
    }

    #[test]
    fn shards_cover_every_run_exactly_once() {
        let total = 45;
        for n in 1..=7 {
            let mut next = 0;
            for k in 1..=n {
                let r = Shard { k, n }.range(total);
                assert_eq!(r.start, next, "shard {k}/{n} is contiguous");
                assert!(
                    r.len() == total / n || r.len() == total / n + 1,
                    "{k}/{n}: {r:?}"
                );
                next = r.end;
            }
            assert_eq!(next, total, "the {n} shards reach the end");
        }
        // More shards than runs: some are empty, none overlap.
        let lens: Vec<usize> = (1..=5).map(|k| Shard { k, n: 5 }.range(3).len()).collect();
        assert_eq!(lens.iter().sum::<usize>(), 3);
    }

    #[test]
    fn shard_parse_errors_are_clear() {
        assert_eq!(Shard::parse("2/7").unwrap(), Shard { k: 2, n: 7 });
        let err = |t: &str| Shard::parse(t).unwrap_err().to_string();
        assert_eq!(
            err("3/2"),
            "shard `3/2`: K must be in 1..=2 (shards are numbered from 1), got 3"
        );
        assert_eq!(
            err("0/2"),
            "shard `0/2`: K must be in 1..=2 (shards are numbered from 1), got 0"
        );
        assert_eq!(err("1/0"), "shard `1/0`: N must be >= 1, got 0");
        assert!(err("2").contains("expected K/N"));
        assert!(err("a/2").contains("K must be a whole number, got `a`"));
    }

    fn fake_rows(p: &Plan) -> Vec<Row> {
        (0..p.total)
            .map(|i| Row {
                index: i,
                values: p.point(i).iter().map(|s| s.to_string()).collect(),
                metrics: (i % 7 != 3).then(|| Metrics {
                    max_position_error_m: 1e-4 * i as f64,
                    max_theta_error_rad: 0.1,
                    max_abs_voltage_v: 3.0,
                    min_tension_n: -0.5,
                    time_negative_or_slack_s: 0.0,
                    region_switches: i,
                    completed: i % 5 != 0,
                    t_reached_s: 6.3,
                    rhs_evals: 1000,
                }),
                error: (i % 5 == 0).then(|| format!("failed, \"run\" {i}")),
            })
            .collect()
    }

    #[test]
    fn csv_columns_and_quoting() {
        let p = plan(&["controller.kp=40,60", "model.formulation=exact,paper"]);
        assert_eq!(
            csv_header(&p),
            "index,controller.kp,model.formulation,completed,t_reached_s,max_position_error_m,\
             max_theta_error_rad,max_abs_voltage_v,min_tension_n,time_negative_or_slack_s,\
             region_switches,rhs_evals,error\n"
        );
        let rows = fake_rows(&p);
        assert_eq!(
            csv_row(&rows[0]),
            "0,40,exact,false,6.3,0,0.1,3,-0.5,0,0,1000,\"failed, \"\"run\"\" 0\"\n"
        );
        assert_eq!(
            csv_row(&rows[1]),
            "1,40,paper,true,6.3,0.0001,0.1,3,-0.5,0,1,1000,\n"
        );
        assert_eq!(csv_row(&rows[3]), "3,60,paper,false,,,,,,,,,\n");
        let n = csv_header(&p).split(',').count();
        for r in &rows {
            // Quoted commas aside, every line has the header's columns.
            let line = csv_row(r);
            let unquoted = line.split('"').step_by(2).collect::<String>();
            assert_eq!(unquoted.split(',').count(), n, "{line}");
        }
    }

    #[test]
    fn csv_reads_back_into_the_same_rows_and_plan() {
        let p = plan(&[
            "controller.kp=40:60:3",
            "trajectory.end_m=[0.4,0.31,-0.1],[0.3,0.3,-0.2]",
            "model.formulation=exact,paper",
        ]);
        let rows = fake_rows(&p);
        let text = csv(&p, &rows);
        let (keys, back) = parse_csv("s.csv", &text).unwrap();
        let want: Vec<String> = p.axes.iter().map(|a| a.key.clone()).collect();
        assert_eq!(keys, want);
        assert_eq!(back, rows);
        let q = Plan::from_rows(&Scenario::paper(), &keys, &back).unwrap();
        assert_eq!(q, p);
        // CRLF line ends (a CSV saved on Windows) read the same.
        let crlf = text.replace('\n', "\r\n");
        assert_eq!(parse_csv("s.csv", &crlf).unwrap().1, rows);
    }

    #[test]
    fn unreadable_csv_names_the_file_line_and_cell() {
        let p = plan(&["controller.kp=40,60"]);
        let text = csv(&p, &fake_rows(&p));
        let e = |t: &str| parse_csv("s.csv", t).unwrap_err().to_string();
        assert_eq!(e(""), "s.csv: empty file, not a sweep CSV");
        assert!(
            e("a,b\n").starts_with("s.csv:1: not a sweep CSV header"),
            "{}",
            e("a,b\n")
        );
        let short = text.replace("1,60,true,6.3,0.0001", "1,60,true,6.3");
        assert_eq!(e(&short), "s.csv:3: 11 fields where the header has 12");
        let bad = text.replace("1,60,true,6.3,0.0001", "1,60,true,6.3,x");
        assert_eq!(
            e(&bad),
            "s.csv:3: max_position_error_m = `x` is not a number"
        );
        let open = text.replace("\"failed, \"\"run\"\" 0\"", "\"failed");
        assert_eq!(e(&open), "s.csv:2: a quoted field is not closed");
    }

    #[test]
    fn rows_that_are_not_a_whole_product_have_no_plan() {
        let base = Scenario::paper();
        let p = plan(&["controller.kp=40,60", "controller.kd=0.3,0.9"]);
        let keys: Vec<String> = p.axes.iter().map(|a| a.key.clone()).collect();
        let rows = fake_rows(&p);
        let e = Plan::from_rows(&base, &keys, &rows[..3]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "3 rows, but their values span a product of 4 runs: not a whole sweep"
        );
        let mut swapped = rows.clone();
        swapped[1].values = rows[2].values.clone();
        swapped[2].values = rows[1].values.clone();
        let e = Plan::from_rows(&base, &keys, &swapped).unwrap_err();
        assert_eq!(
            e.to_string(),
            "row 2 (run 1, values 60, 0.3) is not run 1 of the product of the values (40, 0.9)"
        );
    }

    #[test]
    fn merged_shards_equal_the_unsharded_csv() {
        let p = plan(&["controller.kp=40:120:9", "controller.kd=0.3:1.5:5"]);
        let rows = fake_rows(&p);
        let whole = csv(&p, &rows);
        for n in 1..=7 {
            // Shards given in reverse order: the merge sorts.
            let shards: Vec<(String, String)> = (1..=n)
                .rev()
                .map(|k| {
                    let r = p.shard(Shard { k, n });
                    (format!("shard {k}"), csv(&p, &rows[r]))
                })
                .collect();
            assert_eq!(merge_csv(&shards, Some(45)).unwrap(), whole, "n = {n}");
            assert_eq!(merge_csv(&shards, None).unwrap(), whole, "n = {n}");
        }
    }

    #[test]
    fn merge_rejects_mixed_duplicate_and_missing_shards() {
        let p = plan(&["controller.kp=40:120:9", "controller.kd=0.3:1.5:5"]);
        let rows = fake_rows(&p);
        let part = |r: Range<usize>| csv(&p, &rows[r]);
        let named = |v: Vec<String>| -> Vec<(String, String)> {
            v.into_iter()
                .enumerate()
                .map(|(i, t)| (format!("f{}", i + 1), t))
                .collect()
        };
        let e = merge_csv(&named(vec![part(0..20), part(15..45)]), None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "run 15 appears twice (in f1 and f2); were shards of different splits mixed?"
        );
        let e = merge_csv(&named(vec![part(0..10), part(22..45)]), None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "12 of 45 runs missing (first: 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, ...); \
             was a shard not run or its file not given?"
        );
        // A missing last shard shows only against the expected total.
        let first = named(vec![part(0..22)]);
        assert!(merge_csv(&first, None).is_ok());
        assert!(merge_csv(&first, Some(45))
            .unwrap_err()
            .to_string()
            .starts_with("23 of 45 runs missing (first: 22, 23"));
        let other = plan(&["controller.kp=40:120:9", "controller.ki=0.3:1.5:5"]);
        let e = merge_csv(
            &named(vec![part(0..20), csv(&other, &fake_rows(&other)[20..])]),
            None,
        )
        .unwrap_err();
        assert!(
            e.to_string().starts_with("f2: header differs from f1's"),
            "{e}"
        );
        let e = merge_csv(&named(vec![String::new()]), None).unwrap_err();
        assert_eq!(e.to_string(), "f1: empty file, not a sweep CSV");
        assert!(merge_csv(&[], None).is_err());
    }

    #[test]
    fn a_bad_value_fails_its_run_only() {
        let base = short_base();
        let p = Plan::new(&base, vec![axis("controller.kp=40,-1")]).unwrap();
        let done = std::sync::atomic::AtomicUsize::new(0);
        let rows = run_sweep(&base, &p, &[0, 1], false, &|_| {
            done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        });
        assert_eq!(done.into_inner(), 2);
        let (good, bad) = (&rows[0].0, &rows[1].0);
        assert!(rows.iter().all(|(_, t)| t.is_none()), "no traces kept");
        assert_eq!((good.index, bad.index), (0, 1));
        assert!(good.completed() && good.error.is_none(), "{good:?}");
        let m = good.metrics.as_ref().unwrap();
        assert!((m.t_reached_s - 0.2).abs() < 1e-9, "{m:?}");
        assert!(m.rhs_evals > 0 && m.min_tension_n.is_finite() && m.max_abs_voltage_v > 0.0);
        assert_eq!(bad.values, ["-1"]);
        assert!(!bad.completed() && bad.metrics.is_none());
        assert_eq!(
            bad.error.as_deref(),
            Some("controller.kp must be > 0, got -1")
        );
    }

    #[test]
    fn shared_reference_rows_equal_single_runs() {
        // kp and kd share the reference (one group); r0 changes it (groups
        // of one per value of r0 along the first axis).
        let base = short_base();
        for axes in [
            &["controller.kp=40:120:3", "controller.kd=0.3,0.9"][..],
            &["winch.r0_m=0.0160,0.0164", "controller.kp=60,80"][..],
            // Elastic cables and the literal map use the same reference.
            &["model.cable=rigid,elastic", "model.elastic.ea_n=1000,4000"][..],
            &[
                "model.formulation=paper-vw,paper",
                "simulation.method=dopri5,rk4",
            ][..],
        ] {
            let p = plan(axes);
            let all: Vec<usize> = (0..p.total).collect();
            let rows = run_sweep(&base, &p, &all, false, &|_| {});
            assert_eq!(rows.len(), p.total);
            for (i, (row, _)) in rows.iter().enumerate() {
                let (alone, _) = run_point(&base, &p, i, false);
                assert_eq!(row.index, i);
                assert_eq!(row.values, alone.values);
                let (a, b) = (
                    row.metrics.as_ref().unwrap(),
                    alone.metrics.as_ref().unwrap(),
                );
                assert!(a.completed && b.completed, "{row:?}");
                let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * y.abs().max(1e-6);
                assert!(
                    close(a.max_position_error_m, b.max_position_error_m),
                    "{a:?} {b:?}"
                );
                assert!(
                    close(a.max_abs_voltage_v, b.max_abs_voltage_v),
                    "{a:?} {b:?}"
                );
                assert!(close(a.min_tension_n, b.min_tension_n), "{a:?} {b:?}");
                assert_eq!(a.region_switches, b.region_switches);
            }
            // Within a group, the first run's table fits every member.
            let models: Vec<sim::Model> = all
                .iter()
                .map(|&i| p.scenario(&base, i).unwrap().build().unwrap())
                .collect();
            let keys: Vec<String> = all
                .iter()
                .map(|&i| reference_key(&p.scenario(&base, i).unwrap()))
                .collect();
            let table = ReferenceSamples::new(&models[0]).unwrap();
            for (m, k) in models.iter().zip(&keys) {
                assert_eq!(table.fits(m), *k == keys[0]);
            }
            // Different values give different runs (the table is not mixed up).
            let m0 = rows[0].0.metrics.as_ref().unwrap();
            let m1 = rows[p.total - 1].0.metrics.as_ref().unwrap();
            assert!(m0.max_position_error_m != m1.max_position_error_m);
        }
    }

    #[test]
    fn reference_keys_separate_what_changes_the_reference() {
        let base = Scenario::paper();
        let key = |k: &str, v: &str| {
            let mut s = base.clone();
            s.set(k, v).unwrap();
            reference_key(&s)
        };
        let k0 = reference_key(&base);
        for (k, v) in [
            ("controller.kp", "50"),
            ("carrier.mass_kg", "0.5"),
            ("model.cable", "\"elastic\""),
            ("model.formulation", "\"paper\""),
        ] {
            // paper and paper-vw share the paper accounting; exact differs.
            let same = k != "model.formulation";
            assert_eq!(key(k, v) == k0, same, "{k}");
        }
        assert_eq!(
            key("model.formulation", "\"paper\""),
            key("model.formulation", "\"paper-vw\"")
        );
        for (k, v) in [
            ("winch[2].r0_m", "0.016"),
            ("trajectory.ramp_s", "0.5"),
            ("workspace.d_m", "0.6"),
            ("simulation.output_interval_s", "0.002"),
            ("simulation.duration_s", "5"),
        ] {
            assert_ne!(key(k, v), k0, "{k}");
        }
    }

    #[test]
    fn a_run_stopping_on_an_error_keeps_its_metrics_and_trace() {
        // The literal map's condition number exceeds 1 from the start, so
        // cond_max = 1 stops the run at once; 100 lets it complete.
        let mut base = short_base();
        base.set("model.formulation", "paper").unwrap();
        let p = Plan::new(&base, vec![axis("model.literal_map.cond_max=1,100")]).unwrap();
        let rows = run_sweep(&base, &p, &[1, 0], true, &|_| {});
        let (good, good_trace) = &rows[0];
        let (bad, bad_trace) = &rows[1];
        assert_eq!(
            (good.index, bad.index),
            (1, 0),
            "results in the order of indices"
        );
        assert!(good.completed(), "{good:?}");
        assert!(!good_trace.as_ref().unwrap().samples.is_empty());
        let e = bad.error.as_deref().expect("cond_max = 1 stops the run");
        assert!(e.contains("singular"), "{e}");
        let m = bad.metrics.as_ref().expect("the run started");
        assert!(!m.completed && m.t_reached_s < 0.2, "{m:?}");
        assert!(bad_trace.is_some());
        assert!(csv_row(bad).starts_with("0,1,false,"));
    }

    #[test]
    fn streaming_hands_over_traces_only_when_recording() {
        let base = short_base();
        let p = Plan::new(&base, vec![axis("controller.kp=60:80:2")]).unwrap();
        let seen = std::sync::Mutex::new(Vec::new());
        let rows = run_sweep_streaming(&base, &p, &[0, 1], true, &|r, t| {
            seen.lock()
                .unwrap()
                .push((r.index, t.map(|t| t.samples.len())));
        });
        assert!(rows.iter().all(Row::completed));
        let mut seen = seen.into_inner().unwrap();
        seen.sort();
        assert_eq!(seen, [(0, Some(201)), (1, Some(201))]);
        let rows2 = run_sweep_streaming(&base, &p, &[0, 1], false, &|_, t| assert!(t.is_none()));
        assert_eq!(rows, rows2, "deterministic, recording or not");
    }
}
