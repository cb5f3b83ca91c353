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
//! use cprrm_scenario::Scenario;
//! use cprrm_scenario::sweep::{run_sweep, Axis, Plan};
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

use crate::{Scenario, ScenarioError};
use cprrm::sim::{self, Summary, Trace, Verdict};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};

mod csv;
pub use csv::*;

/// Largest number of values of one range axis (`START:STOP:COUNT`).
pub const MAX_AXIS_VALUES: usize = 1_000_000;

/// Largest number of runs of a [`Plan`]. The plan itself is lazy (its axes
/// only), so a large plan costs nothing until it is run; one process runs at
/// most [`MAX_RUNS_PER_PROCESS`] of it (split larger sweeps with [`Shard`]).
pub const MAX_RUNS: usize = 100_000_000;

/// Largest number of runs one process runs (a whole sweep or one
/// [`Shard`]): each run's row (a few hundred bytes) is held until the end,
/// for the sorted CSV and the figures.
pub const MAX_RUNS_PER_PROCESS: usize = 1_000_000;

/// Longest line of a sweep CSV that is read (1 MiB): a corrupted file
/// without line ends is refused instead of read into memory whole.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// List axes with at most this many values have every value checked by
/// [`Plan::new`]; longer ones only their first (ranges are all numbers of one
/// type, so the first stands for all).
pub(crate) const CHECK_ALL_VALUES_UP_TO: usize = 10_000;

/// How many missing run numbers a merge error lists.
pub(crate) const MISSING_LISTED: usize = 10;

/// The metric columns of the sweep CSV, after `index` and the axis keys.
pub const METRIC_COLUMNS: [&str; 13] = [
    "completed",
    "verdict",
    "t_reached_s",
    "max_position_error_m",
    "max_theta_error_rad",
    "max_abs_voltage_v",
    "time_saturated_s",
    "min_tension_n",
    "time_negative_or_slack_s",
    "region_switches",
    "rhs_evals",
    "verdict_reasons",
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

pub(crate) fn axis_err(text: &str, reason: impl Into<String>) -> SweepError {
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
        // A non-finite number would be run, and shown in the CSV: refused
        // up front, as for range bounds.
        if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| {
            v.parse::<f64>().is_ok_and(|x| !x.is_finite())
                || matches!(
                    v.to_ascii_lowercase().as_str(),
                    "nan" | "+nan" | "-nan" | "inf" | "+inf" | "-inf"
                )
        }) {
            return Err(axis_err(
                text,
                format!("value {} of {key} must be a finite number, got {v}", i + 1),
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
pub(crate) fn split_top_level(s: &str, sep: char) -> Vec<&str> {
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

pub(crate) fn parse_range(text: &str, key: &str, parts: &[&str]) -> Result<Axis, SweepError> {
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
    let digits = count_s.strip_prefix('+').unwrap_or(count_s);
    let n: usize = match digits.parse::<usize>() {
        Ok(n) => n,
        // A whole number too large for the machine is too many values, not
        // "not a whole number".
        Err(_) if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) => usize::MAX,
        Err(_) => {
            return Err(axis_err(
                text,
                format!("COUNT must be a whole number >= 1, got `{count_s}`"),
            ))
        }
    };
    if n == 0 {
        return Err(axis_err(text, "COUNT must be >= 1, got 0"));
    }
    if n > MAX_AXIS_VALUES {
        return Err(axis_err(
            text,
            format!("COUNT must be <= {MAX_AXIS_VALUES}, got {digits}"),
        ));
    }
    let numeric: Vec<f64> = (0..n).map(|i| range_value(a, b, i, n)).collect();
    if let Some(x) = numeric.iter().find(|x| !x.is_finite()) {
        // Not reached for finite bounds (see `range_value`); kept so that
        // no non-finite value can ever reach a run.
        return Err(axis_err(text, format!("a value of the range is {x}")));
    }
    Ok(Axis {
        key: key.to_string(),
        values: numeric.iter().map(|&x| value_text(x)).collect(),
        numeric: Some(numeric),
    })
}

/// A range value as TOML text: plain decimals from 1e-4 to 1e15, the
/// exponent form outside (`1e300`, not 301 digits; `2.5e-7`).
pub(crate) fn value_text(x: f64) -> String {
    if x == 0.0 || (1e-4..1e15).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// The `i`-th of `n` evenly spaced values from `a` to `b` inclusive, rounded
/// to 13 significant digits (and to zero below 1e-12 of the range's scale),
/// so that decimal ranges come out as written. Finite for finite bounds,
/// even when `b - a` overflows (`-1e308:1e308:3`).
pub(crate) fn range_value(a: f64, b: f64, i: usize, n: usize) -> f64 {
    if i == 0 || n == 1 {
        return a;
    }
    if i == n - 1 {
        return b;
    }
    let f = i as f64 / (n - 1) as f64;
    let x = if (b - a).is_finite() {
        a + (b - a) * f
    } else {
        // Both terms are finite, and of opposite signs (b - a overflows
        // only when a and b have opposite signs), so the sum is too.
        a * (1.0 - f) + b * f
    };
    if x.abs() <= 1e-12 * a.abs().max(b.abs()) {
        return 0.0;
    }
    // Rounding up could pass f64::MAX; keep the unrounded value then.
    format!("{x:.12e}")
        .parse()
        .ok()
        .filter(|r: &f64| r.is_finite())
        .unwrap_or(x)
}

/// The key in one spelling: the winch or cable number in decimal without
/// sign or leading zeros (`winch[01].r0_m`, `winch[+1].r0_m` and
/// `winch[1].r0_m` are one key). Keys that do not parse are kept as given
/// ([`Scenario::set`] then names what is wrong).
pub fn canonical_key(key: &str) -> String {
    let (first, rest) = match key.split_once('.') {
        Some((f, r)) => (f, Some(r)),
        None => (key, None),
    };
    let first = match first.split_once('[') {
        Some((name, idx)) => match idx.strip_suffix(']').map(str::trim) {
            Some(n) => match n.parse::<usize>() {
                Ok(n) => format!("{name}[{n}]"),
                Err(_) => first.to_string(),
            },
            None => first.to_string(),
        },
        None => first.to_string(),
    };
    match rest {
        Some(r) => format!("{first}.{r}"),
        None => first,
    }
}

/// Whether two canonical keys set a common value: the same key, a key and
/// one of its sub-keys (`model.elastic` and `model.elastic.ea_n`), or a key
/// of all winches (cables) and the same key of one (`winch.r0_m` and
/// `winch[2].r0_m`).
pub(crate) fn keys_overlap(a: &str, b: &str) -> bool {
    let split = |k: &str| -> (String, Option<String>, Vec<String>) {
        let mut parts = k.split('.');
        let first = parts.next().unwrap_or_default();
        let rest = parts.map(str::to_string).collect();
        match first.split_once('[') {
            Some((name, idx)) => (name.to_string(), Some(idx.to_string()), rest),
            None => (first.to_string(), None, rest),
        }
    };
    let (ha, ia, ra) = split(a);
    let (hb, ib, rb) = split(b);
    let index_overlaps = ia == ib || ia.is_none() || ib.is_none();
    let n = ra.len().min(rb.len());
    ha == hb && index_overlaps && ra[..n] == rb[..n]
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
        let mut axes = axes;
        let given: Vec<String> = axes.iter().map(|a| a.key.clone()).collect();
        for a in &mut axes {
            a.key = canonical_key(&a.key);
        }
        let mut total: usize = 1;
        for (i, axis) in axes.iter().enumerate() {
            if axis.values.is_empty() {
                return Err(SweepError::Plan(format!("axis {} has no values", axis.key)));
            }
            if let Some(j) = axes[..i]
                .iter()
                .position(|a| keys_overlap(&a.key, &axis.key))
            {
                let other = &axes[j];
                return Err(SweepError::Plan(
                    if other.key == axis.key && given[j] == given[i] {
                        format!(
                            "{} is swept by two axes; give all its values in one",
                            other.key
                        )
                    } else if other.key == axis.key {
                        format!(
                        "{} and {} are the same key ({}), swept by two axes; give all its values in one",
                        given[j], given[i], axis.key
                    )
                    } else {
                        format!(
                        "{} and {} set the same value (the later axis would overwrite the earlier, and the rows would show values never simulated); sweep it in one axis",
                        given[j], given[i]
                    )
                    },
                ));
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
                        "the sweep has more than {MAX_RUNS} runs (the product of the axes' lengths); use fewer values"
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
/// over winches, motors and cables, with its verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// The run's overall verdict ([`Summary::verdict`]); `failed` also when
    /// a metric came out non-finite.
    pub verdict: Verdict,
    /// Why the verdict is not `ok` ([`Summary::verdict_reasons`]).
    pub verdict_reasons: Vec<String>,
    /// Largest `|p_ref - p|` \[m\].
    pub max_position_error_m: f64,
    /// Largest `|theta_ref - theta|` over the winches \[rad\].
    pub max_theta_error_rad: f64,
    /// Largest `|u|` over the motors \[V\].
    pub max_abs_voltage_v: f64,
    /// Longest time a motor spent on the voltage clamp, the maximum over the
    /// motors \[s\].
    pub time_saturated_s: f64,
    /// Smallest tension over the cables \[N\] (negative: a rigid cable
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
    /// Right-hand-side evaluations of the integrator.
    pub rhs_evals: u64,
}

impl Metrics {
    /// The metrics of a run's summary. A metric that is not finite (a
    /// numerical blow-up that did not stop the run) makes the verdict
    /// `failed`, with the metric named in the reasons; the CSV leaves its
    /// cell empty, so that no output holds `nan` or `inf`.
    pub fn from_summary(s: &Summary) -> Metrics {
        let mut m = Metrics {
            verdict: s.verdict,
            verdict_reasons: s.verdict_reasons.clone(),
            max_position_error_m: s.max_position_error_m,
            max_theta_error_rad: s.max_theta_error_rad.iter().copied().fold(0.0, f64::max),
            max_abs_voltage_v: s.max_abs_voltage_v.iter().copied().fold(0.0, f64::max),
            time_saturated_s: s.time_saturated_s.iter().copied().fold(0.0, f64::max),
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
        };
        // `f64::max` skips NaN: a NaN anywhere must still show.
        let any_nan = |v: &[f64]| v.iter().any(|x| x.is_nan());
        if any_nan(&s.max_theta_error_rad) {
            m.max_theta_error_rad = f64::NAN;
        }
        if any_nan(&s.max_abs_voltage_v) {
            m.max_abs_voltage_v = f64::NAN;
        }
        if any_nan(&s.min_tension_n) {
            m.min_tension_n = f64::NAN;
        }
        let bad: Vec<&str> = m
            .floats()
            .iter()
            .zip(FLOAT_COLUMNS)
            .filter(|(x, _)| !x.is_finite())
            .map(|(_, name)| name)
            .collect();
        if !bad.is_empty() {
            m.verdict = Verdict::Failed;
            m.verdict_reasons.push(format!(
                "non-finite {} (a numerical blow-up; the cell is left empty)",
                bad.join(", ")
            ));
        }
        m
    }

    /// The float metrics in the order of [`FLOAT_COLUMNS`].
    pub(crate) fn floats(&self) -> [f64; 7] {
        [
            self.t_reached_s,
            self.max_position_error_m,
            self.max_theta_error_rad,
            self.max_abs_voltage_v,
            self.time_saturated_s,
            self.min_tension_n,
            self.time_negative_or_slack_s,
        ]
    }
}

/// The float metric columns, in CSV order.
pub(crate) const FLOAT_COLUMNS: [&str; 7] = [
    "t_reached_s",
    "max_position_error_m",
    "max_theta_error_rad",
    "max_abs_voltage_v",
    "time_saturated_s",
    "min_tension_n",
    "time_negative_or_slack_s",
];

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

    /// The run's verdict: `failed` for a run that never started or stopped
    /// on an error, otherwise its summary's.
    pub fn verdict(&self) -> Verdict {
        match &self.metrics {
            _ if self.error.is_some() => Verdict::Failed,
            Some(m) => m.verdict,
            None => Verdict::Failed,
        }
    }

    /// Why the verdict is not `ok`, one finding per entry.
    pub fn verdict_reasons(&self) -> Vec<String> {
        match (&self.metrics, &self.error) {
            (Some(m), _) => m.verdict_reasons.clone(),
            (None, Some(e)) => vec![e.clone()],
            (None, None) => vec!["the run did not start".into()],
        }
    }
}

/// Run one point of `plan`; the trace is recorded only with `record`. The
/// run is exactly the one `cprrm simulate` makes of [`Plan::scenario`]: the
/// same model, built and run alone, so its row is bit for bit the same
/// whatever else the sweep runs and on how many threads.
///
/// # Panics
/// If `index >= plan.total`.
pub fn run_point(base: &Scenario, plan: &Plan, index: usize, record: bool) -> (Row, Option<Trace>) {
    let values: Vec<String> = plan.point(index).iter().map(|v| v.to_string()).collect();
    match plan.scenario(base, index).and_then(|s| s.build()) {
        Ok(model) => run_model(index, values, &model, record, &mut ()),
        Err(e) => {
            let row = Row {
                index,
                values,
                metrics: None,
                error: Some(e.to_string()),
            };
            (row, None)
        }
    }
}

/// Forwards to an observer held by reference, so that it can be paired with
/// a trace recorder.
pub(crate) struct Forward<'a>(&'a mut dyn sim::Observer);

impl sim::Observer for Forward<'_> {
    fn wants_samples(&self) -> bool {
        self.0.wants_samples()
    }
    fn sample(&mut self, sample: &sim::Sample, power: Option<&sim::PowerBalance>) {
        self.0.sample(sample, power);
    }
    fn progress(&mut self, t: f64) {
        self.0.progress(t);
    }
    fn keep_going(&self) -> bool {
        self.0.keep_going()
    }
    fn failure(&self) -> Option<String> {
        self.0.failure()
    }
}

/// Run one sweep point whose scenario is built: `model` with the axis
/// `values` (TOML text) of run `index`, observed by `observer` (say, for
/// integrals over the run, as [`crate::optimize`] takes them; `&mut ()` for
/// none) and with the trace recorded only with `record`. This is the one
/// evaluator of sweeps and optimisations: the run is the one `cprrm
/// simulate` makes of the same scenario, bit for bit.
pub fn run_model(
    index: usize,
    values: Vec<String>,
    model: &sim::Model,
    record: bool,
    observer: &mut dyn sim::Observer,
) -> (Row, Option<Trace>) {
    let (row, trace, _) = run_model_with_summary(index, values, model, record, observer);
    (row, trace)
}

/// [`run_model`] that also gives the run's whole [`Summary`] (per-motor
/// currents, per-cable tensions), for metrics the [`Row`] reduces away.
pub fn run_model_with_summary(
    index: usize,
    values: Vec<String>,
    model: &sim::Model,
    record: bool,
    observer: &mut dyn sim::Observer,
) -> (Row, Option<Trace>, Summary) {
    // No shared reference table: a table solved apart from the run reaches
    // the same Newton solutions from other warm starts, which differs from
    // the standalone run at 1e-13 (the cause of rows that changed with the
    // thread count).
    let mut out = if record {
        let mut pair = (Forward(observer), sim::TraceRecorder::default());
        let mut out = sim::run_observed(model, None, &mut pair);
        out.trace = pair.1.trace;
        out
    } else {
        sim::run_observed(model, None, observer)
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
    (row, record.then_some(trace), out.summary)
}

/// Run `indices` in parallel, one rayon task per run (runs take
/// milliseconds, so the overhead is nil, and a worker that runs out of work
/// can take any single run left, which keeps the tail short). `finish` turns
/// each run into the caller's item and says whether to go on; once it says
/// no, runs not yet started are skipped. Results come back in the order of
/// `indices` (the skipped ones left out).
pub(crate) fn run_each<T: Send>(
    base: &Scenario,
    plan: &Plan,
    indices: &[usize],
    record: bool,
    finish: &(dyn Fn(Row, Option<Trace>) -> (T, bool) + Sync),
) -> Vec<T> {
    let stop = AtomicBool::new(false);
    let mut done: Vec<(usize, T)> = indices
        .par_iter()
        .enumerate()
        .with_max_len(1)
        .filter_map(|(pos, &i)| {
            if stop.load(Ordering::Relaxed) {
                return None;
            }
            let (row, trace) = run_point(base, plan, i, record);
            let (item, go_on) = finish(row, trace);
            if !go_on {
                stop.store(true, Ordering::Relaxed);
            }
            Some((pos, item))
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
/// Every run is independent and equals [`run_point`], bit for bit, whatever
/// the thread count and whatever else the sweep runs.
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
    run_each(base, plan, indices, keep_traces, &|row, trace| {
        on_done(&row);
        ((row, trace), true)
    })
}

/// [`run_sweep`] that hands each run's row and trace (recorded only with
/// `record`) to `on_done` as it finishes, and then drops the trace, so
/// memory stays bounded by the number of worker threads even when traces
/// are kept (written out by `on_done`). `on_done` returns whether to go on:
/// after a `false` (say, the disk is full), runs not yet started are
/// skipped, and the rows returned are those of the runs made.
///
/// # Panics
/// If an index is `>= plan.total`.
pub fn run_sweep_streaming(
    base: &Scenario,
    plan: &Plan,
    indices: &[usize],
    record: bool,
    on_done: &(dyn Fn(&Row, Option<&Trace>) -> bool + Sync),
) -> Vec<Row> {
    run_each(base, plan, indices, record, &|row, trace| {
        let go_on = on_done(&row, trace.as_ref());
        (row, go_on)
    })
}

// ---------------------------------------------------------------------------
// CSV
// ---------------------------------------------------------------------------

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
mod tests;
