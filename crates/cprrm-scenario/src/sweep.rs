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
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::fmt::Write as _;
use std::io::{BufRead, Write};
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};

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
const CHECK_ALL_VALUES_UP_TO: usize = 10_000;

/// How many missing run numbers a merge error lists.
const MISSING_LISTED: usize = 10;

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

/// The first line of a partial sweep file (and the stream form that
/// [`SweepReader`] reads): the sweep's identity. A finished `sweep.csv` is
/// a plain CSV whose identity is in its sidecar, [`sidecar_path`].
const IDENTITY_PREFIX: &str = "# cprrm sweep";

/// The sidecar of a sweep CSV, holding its identity as JSON
/// (`sweep.csv` -> `sweep.json`, `sweep.shard-1-of-2.csv` ->
/// `sweep.shard-1-of-2.json`).
pub fn sidecar_path(csv: &std::path::Path) -> std::path::PathBuf {
    csv.with_extension("json")
}

/// A sweep file as [`SweepReader`] reads it: `reader` itself when it starts
/// with an identity line (a partial file), else the identity of the
/// sidecar at `sidecar` followed by `reader` (a finished, plain CSV).
///
/// # Errors
/// [`SweepError::Merge`] naming the file when it has neither an identity
/// line nor a readable, valid sidecar.
pub fn identified_reader<'a>(
    name: &str,
    mut reader: Box<dyn BufRead + 'a>,
    sidecar: &std::path::Path,
) -> Result<Box<dyn BufRead + 'a>, SweepError> {
    let head = reader
        .fill_buf()
        .map_err(|e| SweepError::Merge(format!("{name}: cannot read: {e}")))?;
    if head.starts_with(IDENTITY_PREFIX.as_bytes()) {
        return Ok(reader);
    }
    let side = sidecar.display();
    let text = std::fs::read_to_string(sidecar).map_err(|e| {
        SweepError::Merge(format!(
            "{name}: no sweep identity: its sidecar {side} cannot be read ({e}); cprrm sweep writes it beside the CSV"
        ))
    })?;
    let identity =
        SweepIdentity::from_json(&text).map_err(|e| SweepError::Merge(format!("{side}: {e}")))?;
    Ok(Box::new(std::io::Read::chain(
        std::io::Cursor::new(identity.line().into_bytes()),
        reader,
    )))
}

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
fn range_value(a: f64, b: f64, i: usize, n: usize) -> f64 {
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
fn keys_overlap(a: &str, b: &str) -> bool {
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
    fn floats(&self) -> [f64; 7] {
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
const FLOAT_COLUMNS: [&str; 7] = [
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
struct Forward<'a>(&'a mut dyn sim::Observer);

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
fn run_each<T: Send>(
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

/// A float cell: shortest round-trip form; empty when not finite (no output
/// holds `nan` or `inf`; the verdict says why, see [`Metrics::from_summary`]).
fn float_cell(s: &mut String, x: f64) {
    s.push(',');
    if x.is_finite() {
        let _ = write!(s, "{x}");
    }
}

/// One line of the sweep CSV (with its newline). Floats are written in
/// shortest round-trip form; a run that never started has `completed`
/// false, verdict `failed` and empty metric cells; `verdict_reasons` are
/// joined by `; `; `error` is empty for a good run; text cells are quoted
/// when they hold a comma or quote.
pub fn csv_row(row: &Row) -> String {
    let mut s = row.index.to_string();
    for v in &row.values {
        s.push(',');
        s.push_str(&csv_field(v));
    }
    let _ = write!(s, ",{},{}", row.completed(), row.verdict());
    match &row.metrics {
        Some(m) => {
            for x in m.floats() {
                float_cell(&mut s, x);
            }
            let _ = write!(s, ",{},{}", m.region_switches, m.rhs_evals);
        }
        None => s.push_str(",,,,,,,,,"),
    }
    // One line per run, whatever the messages.
    let one_line = |t: &str| csv_field(&t.replace(['\r', '\n'], " "));
    s.push(',');
    s.push_str(&one_line(&row.verdict_reasons().join("; ")));
    s.push(',');
    if let Some(e) = &row.error {
        s.push_str(&one_line(e));
    }
    s.push('\n');
    s
}

/// The header and one line per row, in the order given (no identity line;
/// a file of a sweep starts with [`SweepIdentity::line`]).
pub fn csv(plan: &Plan, rows: &[Row]) -> String {
    let mut s = csv_header(plan);
    for r in rows {
        s.push_str(&csv_row(r));
    }
    s
}

// ---------------------------------------------------------------------------
// Identity
// ---------------------------------------------------------------------------

/// 64-bit FNV-1a: a hash that is the same on every machine and build (the
/// shards of a sweep run anywhere), unlike `std`'s `DefaultHasher`.
fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// What makes two sweep files parts of one sweep: the cprrm version, the
/// base scenario (its TOML after `--set`), the axes (keys and values) and
/// the number of runs. Written as the first line of every sweep CSV file
/// (whole sweeps, shards, partial files); [`merge_streams`] and a resumed
/// sweep refuse files of another sweep.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepIdentity {
    /// Version of the cprrm library that ran the sweep.
    pub version: String,
    /// FNV-1a hash of the base scenario's TOML ([`Scenario::to_toml_string`]).
    pub scenario: u64,
    /// FNV-1a hash of the axes' keys and values, in order.
    pub axes: u64,
    /// Number of runs of the whole sweep ([`Plan::total`]).
    pub runs: usize,
}

impl SweepIdentity {
    /// The identity of the sweep of `plan` over `base`.
    pub fn new(base: &Scenario, plan: &Plan) -> SweepIdentity {
        let mut h = FNV_OFFSET;
        for a in &plan.axes {
            h = fnv1a(a.key.as_bytes(), h);
            for v in &a.values {
                h = fnv1a(&[0x1f], h);
                h = fnv1a(v.as_bytes(), h);
            }
            h = fnv1a(&[0x1e], h);
        }
        SweepIdentity {
            version: env!("CARGO_PKG_VERSION").to_string(),
            scenario: Self::scenario_hash(base),
            axes: h,
            runs: plan.total,
        }
    }

    /// The hash of a base scenario, as in [`SweepIdentity::scenario`].
    pub fn scenario_hash(base: &Scenario) -> u64 {
        fnv1a(base.to_toml_string().as_bytes(), FNV_OFFSET)
    }

    /// The identity line (with its newline):
    /// `# cprrm sweep version=0.1.0 scenario=<16 hex> axes=<16 hex> runs=45`.
    pub fn line(&self) -> String {
        format!(
            "{IDENTITY_PREFIX} version={} scenario={:016x} axes={:016x} runs={}\n",
            self.version, self.scenario, self.axes, self.runs
        )
    }

    /// The sidecar's JSON (with a final newline): `{"format": "cprrm
    /// sweep", "version": "0.1.0", "scenario": "<16 hex>", "axes": "<16
    /// hex>", "runs": 45}`.
    pub fn to_json(&self) -> String {
        let v = serde_json::json!({
            "format": "cprrm sweep",
            "version": self.version,
            "scenario": format!("{:016x}", self.scenario),
            "axes": format!("{:016x}", self.axes),
            "runs": self.runs,
        });
        serde_json::to_string_pretty(&v).expect("a JSON object") + "\n"
    }

    /// Read a sidecar's JSON, as [`SweepIdentity::to_json`] writes it.
    ///
    /// # Errors
    /// What is wrong with it, for a file message.
    pub fn from_json(text: &str) -> Result<SweepIdentity, String> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| format!("not a sweep sidecar (JSON: {e})"))?;
        if v.get("format").and_then(|f| f.as_str()) != Some("cprrm sweep") {
            return Err("not a sweep sidecar: it needs \"format\": \"cprrm sweep\"".into());
        }
        let text = |k: &str| {
            v.get(k)
                .map(|x| match x {
                    serde_json::Value::String(s) => s.clone(),
                    other => other.to_string(),
                })
                .ok_or_else(|| format!("incomplete sweep sidecar: no \"{k}\""))
        };
        let line = format!(
            "{IDENTITY_PREFIX} version={} scenario={} axes={} runs={}",
            text("version")?,
            text("scenario")?,
            text("axes")?,
            text("runs")?
        );
        Self::parse(&line)
    }

    /// Read an identity line (without its newline).
    ///
    /// # Errors
    /// What is wrong with the line, for a file message.
    pub fn parse(line: &str) -> Result<SweepIdentity, String> {
        let rest = line.strip_prefix(IDENTITY_PREFIX).ok_or_else(|| {
            format!("no sweep identity: the first line must start with `{IDENTITY_PREFIX} version=` (a file written by cprrm sweep, unedited)")
        })?;
        let (mut version, mut scenario, mut axes, mut runs) = (None, None, None, None);
        for item in rest.split_whitespace() {
            let bad = || format!("malformed sweep identity item `{}`", shown(item));
            let (k, v) = item.split_once('=').ok_or_else(bad)?;
            let hex = |v: &str| {
                (v.len() == 16)
                    .then(|| u64::from_str_radix(v, 16).ok())
                    .flatten()
                    .ok_or_else(bad)
            };
            match k {
                "version" if !v.is_empty() => version = Some(v.to_string()),
                "scenario" => scenario = Some(hex(v)?),
                "axes" => axes = Some(hex(v)?),
                "runs" => {
                    runs = Some(
                        v.parse::<usize>()
                            .ok()
                            .filter(|&r| (1..=MAX_RUNS).contains(&r))
                            .ok_or_else(bad)?,
                    )
                }
                _ => return Err(bad()),
            }
        }
        match (version, scenario, axes, runs) {
            (Some(version), Some(scenario), Some(axes), Some(runs)) => Ok(SweepIdentity {
                version,
                scenario,
                axes,
                runs,
            }),
            _ => Err("incomplete sweep identity: it needs version, scenario, axes and runs".into()),
        }
    }

    /// What differs from `other`, in words (empty if nothing does).
    pub fn differences(&self, other: &SweepIdentity) -> Vec<String> {
        let mut d = Vec::new();
        if self.version != other.version {
            d.push(format!(
                "cprrm version {} vs {}",
                self.version, other.version
            ));
        }
        if self.scenario != other.scenario {
            d.push(format!(
                "the base scenario (after --set; hash {:016x} vs {:016x})",
                self.scenario, other.scenario
            ));
        }
        if self.axes != other.axes {
            d.push(format!(
                "the axes (--vary keys or values; hash {:016x} vs {:016x})",
                self.axes, other.axes
            ));
        }
        if self.runs != other.runs {
            d.push(format!(
                "the number of runs, {} vs {}",
                self.runs, other.runs
            ));
        }
        d
    }
}

// ---------------------------------------------------------------------------
// Reading sweep files
// ---------------------------------------------------------------------------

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

/// A cell as shown in an error: control characters escaped (a message is
/// one line), and at most 40 characters (a corrupted cell may be long).
fn shown(cell: &str) -> String {
    let mut out = String::new();
    for c in cell.chars().take(40) {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    if cell.chars().count() > 40 {
        out.push_str("...");
    }
    out
}

/// How one bounded line read ended.
enum LineEnd {
    /// A line with its `\n` (not in the buffer).
    Newline,
    /// The last line of the file, without a line end.
    Eof,
}

/// Read one line into `buf` (without `\n`), at most [`MAX_LINE_BYTES`];
/// `None` at the end of the input.
fn read_line_bounded(r: &mut dyn BufRead, buf: &mut Vec<u8>) -> Result<Option<LineEnd>, String> {
    buf.clear();
    loop {
        let avail = match r.fill_buf() {
            Ok(a) => a,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(format!("cannot read: {e}")),
        };
        if avail.is_empty() {
            return Ok((!buf.is_empty()).then_some(LineEnd::Eof));
        }
        let (take, found) = match avail.iter().position(|&b| b == b'\n') {
            Some(i) => (i, true),
            None => (avail.len(), false),
        };
        if buf.len() + take > MAX_LINE_BYTES {
            return Err(format!(
                "a line longer than {MAX_LINE_BYTES} bytes (not a sweep CSV, or corrupted)"
            ));
        }
        buf.extend_from_slice(&avail[..take]);
        r.consume(take + usize::from(found));
        if found {
            return Ok(Some(LineEnd::Newline));
        }
    }
}

/// A sweep CSV file read line by line, in bounded memory: its identity, its
/// header, then one checked [`Row`] at a time.
pub struct SweepReader<'a> {
    name: String,
    reader: Box<dyn BufRead + 'a>,
    buf: Vec<u8>,
    line_no: usize,
    /// Bytes up to the end of the last whole line read.
    bytes_whole: u64,
    identity: SweepIdentity,
    header: String,
    keys: Vec<String>,
    /// A last line without a line end was met (and not returned).
    torn_tail: bool,
    /// Whether a torn last line is dropped (a partial file of a killed
    /// sweep) rather than an error.
    allow_torn_tail: bool,
}

impl<'a> SweepReader<'a> {
    /// Open a sweep CSV: read and check its identity line and header. `name`
    /// names the file in errors. With `allow_torn_tail`, a last line without
    /// a line end (a sweep killed while writing it) is dropped, see
    /// [`SweepReader::torn_tail`].
    ///
    /// # Errors
    /// [`SweepError::Merge`] naming the file and line.
    pub fn new(
        name: &str,
        reader: Box<dyn BufRead + 'a>,
        allow_torn_tail: bool,
    ) -> Result<SweepReader<'a>, SweepError> {
        let mut r = SweepReader {
            name: name.to_string(),
            reader,
            buf: Vec::new(),
            line_no: 0,
            bytes_whole: 0,
            identity: SweepIdentity {
                version: String::new(),
                scenario: 0,
                axes: 0,
                runs: 0,
            },
            header: String::new(),
            keys: Vec::new(),
            torn_tail: false,
            allow_torn_tail,
        };
        let first = r
            .next_line()?
            .ok_or_else(|| r.err_file("empty file, not a sweep CSV"))?;
        r.identity = SweepIdentity::parse(&first).map_err(|e| r.err(&e))?;
        let header = r
            .next_line()?
            .ok_or_else(|| r.err_file("no header line after the identity"))?;
        let cols = split_csv_line(&header).map_err(|e| r.err(e))?;
        let n_axes = cols.len().saturating_sub(1 + METRIC_COLUMNS.len());
        if cols.first().map(String::as_str) != Some("index")
            || cols.len() < 2 + METRIC_COLUMNS.len()
            || cols[1 + n_axes..] != METRIC_COLUMNS
        {
            return Err(r.err(&format!(
                "not a sweep CSV header: expected `index`, the axis keys, then {}",
                METRIC_COLUMNS.join(",")
            )));
        }
        r.keys = cols[1..1 + n_axes].to_vec();
        r.header = header;
        Ok(r)
    }

    /// The file's sweep identity.
    pub fn identity(&self) -> &SweepIdentity {
        &self.identity
    }

    /// The header line (without its newline).
    pub fn header(&self) -> &str {
        &self.header
    }

    /// The axis keys of the header.
    pub fn keys(&self) -> &[String] {
        &self.keys
    }

    /// The number of the last line read (1-based).
    pub fn line_no(&self) -> usize {
        self.line_no
    }

    /// Bytes of the file up to the end of the last whole line read: the
    /// length to cut a partial file to before appending to it.
    pub fn bytes_whole(&self) -> u64 {
        self.bytes_whole
    }

    /// Whether a last line without a line end was dropped.
    pub fn torn_tail(&self) -> bool {
        self.torn_tail
    }

    fn err(&self, m: &str) -> SweepError {
        SweepError::Merge(format!("{}:{}: {m}", self.name, self.line_no))
    }

    fn err_file(&self, m: &str) -> SweepError {
        SweepError::Merge(format!("{}: {m}", self.name))
    }

    /// The next line (CR stripped), `None` at the end.
    fn next_line(&mut self) -> Result<Option<String>, SweepError> {
        let end = read_line_bounded(&mut *self.reader, &mut self.buf)
            .map_err(|e| SweepError::Merge(format!("{}:{}: {e}", self.name, self.line_no + 1)))?;
        let Some(end) = end else { return Ok(None) };
        self.line_no += 1;
        if let LineEnd::Eof = end {
            if self.allow_torn_tail {
                self.torn_tail = true;
                return Ok(None);
            }
            return Err(self.err("the last line has no line end (the file was cut short?)"));
        }
        self.bytes_whole += self.buf.len() as u64 + 1;
        let text = std::str::from_utf8(&self.buf)
            .map_err(|_| self.err("not UTF-8 text"))?
            .trim_end_matches('\r')
            .to_string();
        Ok(Some(text))
    }

    /// The next row and its line (without line end), skipping empty lines;
    /// `None` at the end. Every cell is checked: the field count, the run
    /// number (below the identity's number of runs), `completed`, the
    /// verdict and every number.
    ///
    /// # Errors
    /// [`SweepError::Merge`] naming the file and line.
    pub fn next_row(&mut self) -> Result<Option<(Row, String)>, SweepError> {
        loop {
            let Some(line) = self.next_line()? else {
                return Ok(None);
            };
            if line.is_empty() {
                continue;
            }
            let row = self.parse_row(&line)?;
            return Ok(Some((row, line)));
        }
    }

    fn parse_row(&self, line: &str) -> Result<Row, SweepError> {
        let n_axes = self.keys.len();
        let ncols = 1 + n_axes + METRIC_COLUMNS.len();
        let f = split_csv_line(line).map_err(|e| self.err(e))?;
        if f.len() != ncols {
            return Err(self.err(&format!(
                "{} fields where the header has {ncols} (a ragged row)",
                f.len()
            )));
        }
        let index = f[0]
            .parse::<usize>()
            .ok()
            .filter(|i| f[0].bytes().all(|b| b.is_ascii_digit()) && *i < self.identity.runs)
            .ok_or_else(|| {
                self.err(&format!(
                    "`{}` is not a run number of this sweep (0 to {})",
                    shown(&f[0]),
                    self.identity.runs - 1
                ))
            })?;
        let m = &f[1 + n_axes..];
        let col = |name: &str| {
            METRIC_COLUMNS
                .iter()
                .position(|c| *c == name)
                .expect("a metric column")
        };
        let completed = match m[0].as_str() {
            "true" => true,
            "false" => false,
            other => {
                return Err(self.err(&format!(
                    "completed = `{}` is not true or false",
                    shown(other)
                )))
            }
        };
        let verdict = match m[1].as_str() {
            "ok" => Verdict::Ok,
            "warnings" => Verdict::Warnings,
            "failed" => Verdict::Failed,
            other => {
                return Err(self.err(&format!(
                    "verdict = `{}` is not ok, warnings or failed",
                    shown(other)
                )))
            }
        };
        let floats_at = col("t_reached_s");
        let counts_at = col("region_switches");
        let metric_cells = &m[floats_at..counts_at + 2];
        let reasons = &m[col("verdict_reasons")];
        let error = &m[col("error")];
        let metrics = if metric_cells.iter().all(String::is_empty) {
            if completed || verdict != Verdict::Failed {
                return Err(self.err(
                    "a run without metrics must have completed = false and verdict = failed",
                ));
            }
            None
        } else {
            let mut x = [0.0; 7];
            for (k, slot) in x.iter_mut().enumerate() {
                let c = &m[floats_at + k];
                *slot = if c.is_empty() {
                    f64::NAN
                } else {
                    c.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| {
                            self.err(&format!(
                                "{} = `{}` is not a finite number",
                                FLOAT_COLUMNS[k],
                                shown(c)
                            ))
                        })?
                };
            }
            if !x[0].is_finite() {
                return Err(self.err("t_reached_s is empty in a row with metrics"));
            }
            let count = |k: usize| -> Result<u64, SweepError> {
                let c = &m[counts_at + k];
                c.parse::<u64>().map_err(|_| {
                    self.err(&format!(
                        "{} = `{}` is not a count",
                        METRIC_COLUMNS[counts_at + k],
                        shown(c)
                    ))
                })
            };
            let region_switches =
                usize::try_from(count(0)?).map_err(|_| self.err("region_switches is too large"))?;
            Some(Metrics {
                verdict,
                verdict_reasons: if reasons.is_empty() {
                    Vec::new()
                } else {
                    reasons.split("; ").map(str::to_string).collect()
                },
                t_reached_s: x[0],
                max_position_error_m: x[1],
                max_theta_error_rad: x[2],
                max_abs_voltage_v: x[3],
                time_saturated_s: x[4],
                min_tension_n: x[5],
                time_negative_or_slack_s: x[6],
                region_switches,
                rhs_evals: count(1)?,
                completed,
            })
        };
        if verdict == Verdict::Ok && !reasons.is_empty() {
            return Err(self.err("verdict = ok with verdict_reasons"));
        }
        if verdict != Verdict::Ok && reasons.is_empty() {
            return Err(self.err(&format!("verdict = {verdict} without verdict_reasons")));
        }
        Ok(Row {
            index,
            values: f[1..1 + n_axes].to_vec(),
            metrics,
            error: (!error.is_empty()).then(|| error.clone()),
        })
    }
}

/// A sweep CSV file read whole, as [`parse_csv`] gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepCsv {
    /// The sweep's identity (the first line).
    pub identity: SweepIdentity,
    /// The axis keys of the header.
    pub keys: Vec<String>,
    /// The rows, in file order.
    pub rows: Vec<Row>,
}

/// Read a sweep CSV as a sweep writes it: the identity line, the header and
/// one [`Row`] per line, in file order. `name` names the file in errors.
///
/// # Errors
/// [`SweepError::Merge`] naming the file and line, for a missing or
/// malformed identity, a header that is not a sweep CSV's, a line with the
/// wrong number of fields, a run number outside the sweep, or a cell that is
/// not a value of its column.
pub fn parse_csv(name: &str, text: &str) -> Result<SweepCsv, SweepError> {
    let mut r = SweepReader::new(name, Box::new(text.as_bytes()), false)?;
    let mut rows = Vec::new();
    while let Some((row, _)) = r.next_row()? {
        rows.push(row);
    }
    Ok(SweepCsv {
        identity: r.identity.clone(),
        keys: r.keys.clone(),
        rows,
    })
}

/// What [`merge_streams`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Merged {
    /// The sweep's identity.
    pub identity: SweepIdentity,
    /// Number of rows written.
    pub runs: usize,
}

/// Merge sweep CSV files (the shards of one sweep, in any order) into one
/// sorted by run number, written to `out` as a plain CSV (the header, then
/// the rows; the sweep's identity, [`Merged::identity`], goes to the
/// sidecar). `inputs` are `(name, reader)` pairs, each with its identity
/// line first (see [`identified_reader`]); names appear in errors.
///
/// Memory stays bounded whatever the files hold: each file is read a line
/// at a time (lines of at most [`MAX_LINE_BYTES`]) and the files are merged
/// as sorted streams, so each must be sorted by run number, as every sweep
/// writes its CSV. Checks that all files are of one sweep (the same
/// [`SweepIdentity`] and header), that every line is a whole row of valid
/// cells, and that every run of the sweep appears exactly once. On an error
/// `out` holds part of the merge: write it to a temporary file.
///
/// # Errors
/// [`SweepError::Merge`] for no input, a file of another sweep (naming what
/// differs), a malformed line (naming file and line), an unsorted file, or
/// duplicate or missing runs; with `expected_total`, also when the sweep
/// has another number of runs.
pub fn merge_streams<'a>(
    inputs: Vec<(String, Box<dyn BufRead + 'a>)>,
    out: &mut dyn Write,
    expected_total: Option<usize>,
) -> Result<Merged, SweepError> {
    let merr = |m: String| SweepError::Merge(m);
    if inputs.is_empty() {
        return Err(merr("nothing to merge: no input files".into()));
    }
    let mut readers = Vec::with_capacity(inputs.len());
    for (name, reader) in inputs {
        let r = SweepReader::new(&name, reader, false)?;
        if let Some(first) = readers.first() {
            let first: &SweepReader = first;
            let d = first.identity.differences(&r.identity);
            if !d.is_empty() {
                return Err(merr(format!(
                    "{name}: not the same sweep as {}: {} differ{}",
                    first.name,
                    d.join("; "),
                    if d.len() == 1 { "s" } else { "" }
                )));
            }
            if r.header != first.header {
                return Err(merr(format!(
                    "{name}:2: header differs from {}'s (not the same sweep?): `{}` vs `{}`",
                    first.name,
                    shown(&r.header),
                    shown(&first.header)
                )));
            }
        }
        readers.push(r);
    }
    let identity = readers[0].identity.clone();
    let total = identity.runs;
    if let Some(t) = expected_total.filter(|&t| t != total) {
        return Err(merr(format!(
            "--total {t}, but the files are of a sweep of {total} runs"
        )));
    }
    let io = |e: std::io::Error| merr(format!("cannot write the merged CSV: {e}"));
    out.write_all(readers[0].header.as_bytes()).map_err(io)?;
    out.write_all(b"\n").map_err(io)?;
    // The head row of each file: (run number, its line, the line number).
    let mut heads: Vec<Option<(usize, String, usize)>> = Vec::with_capacity(readers.len());
    let mut heap = BinaryHeap::new();
    for (k, r) in readers.iter_mut().enumerate() {
        let head = r
            .next_row()?
            .map(|(row, line)| (row.index, line, r.line_no));
        if let Some((i, _, _)) = &head {
            heap.push(Reverse((*i, k)));
        }
        heads.push(head);
    }
    let mut next = 0usize;
    let mut last_from: Option<(usize, usize)> = None; // (file, line) of run next - 1
    let mut missing = 0usize;
    let mut listed: Vec<String> = Vec::new();
    let mut note_missing = |from: usize, to: usize, missing: &mut usize| {
        *missing += to - from;
        for i in from..to.min(from + MISSING_LISTED) {
            if listed.len() < MISSING_LISTED {
                listed.push(i.to_string());
            }
        }
    };
    let mut written = 0usize;
    while let Some(Reverse((i, k))) = heap.pop() {
        let (_, line, ln) = heads[k].take().expect("a head for each heap entry");
        if i < next {
            let (pk, pln) = last_from.expect("a run was written before");
            let (a, b) = (&readers[pk].name, &readers[k].name);
            return Err(merr(if pk == k {
                format!("{b}:{ln}: run {i} appears twice in {b} (lines {pln} and {ln})")
            } else {
                format!(
                    "run {i} appears twice (in {a} and {b}); were shards of different splits mixed?"
                )
            }));
        }
        if i > next {
            note_missing(next, i, &mut missing);
        }
        out.write_all(line.as_bytes()).map_err(io)?;
        out.write_all(b"\n").map_err(io)?;
        written += 1;
        next = i + 1;
        last_from = Some((k, ln));
        let r = &mut readers[k];
        if let Some((row, line)) = r.next_row()? {
            if row.index < i {
                return Err(merr(format!(
                    "{}:{}: run {} after run {i}: the file is not sorted by run number (merge the finished CSV files; a .partial file is continued with --resume)",
                    r.name, r.line_no, row.index
                )));
            }
            heap.push(Reverse((row.index, k)));
            heads[k] = Some((row.index, line, r.line_no));
        }
    }
    if next < total {
        note_missing(next, total, &mut missing);
    }
    if missing > 0 {
        return Err(merr(format!(
            "{missing} of {total} runs missing (first: {}{}); was a shard not run or its file not given?",
            listed.join(", "),
            if missing > MISSING_LISTED { ", ..." } else { "" }
        )));
    }
    Ok(Merged {
        identity,
        runs: written,
    })
}

/// [`merge_streams`] of texts held in memory: `(name, text)` pairs; the
/// merged CSV as text.
///
/// # Errors
/// As [`merge_streams`].
pub fn merge_csv(
    inputs: &[(String, String)],
    expected_total: Option<usize>,
) -> Result<String, SweepError> {
    let streams: Vec<(String, Box<dyn BufRead + '_>)> = inputs
        .iter()
        .map(|(n, t)| (n.clone(), Box::new(t.as_bytes()) as Box<dyn BufRead + '_>))
        .collect();
    let mut out = Vec::new();
    merge_streams(streams, &mut out, expected_total)?;
    String::from_utf8(out).map_err(|_| SweepError::Merge("the merged CSV is not UTF-8".into()))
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
    use std::io::Read as _;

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
        // Non-finite list values never reach a run (nor the CSV).
        for v in ["nan", "inf", "-inf", "1e999", "NaN"] {
            assert!(
                err(&format!("controller.kp=40,{v}")).ends_with(&format!(
                    "value 2 of controller.kp must be a finite number, got {v}"
                )),
                "{v}"
            );
        }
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
            (crate::Gain::One(50.0), crate::Gain::One(0.9))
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
                    verdict: match i % 5 {
                        0 => Verdict::Failed,
                        1 => Verdict::Ok,
                        _ => Verdict::Warnings,
                    },
                    verdict_reasons: match i % 5 {
                        0 => vec![format!("stopped at t = 0.1 s: failed, \"run\" {i}")],
                        1 => vec![],
                        _ => vec![
                            "motor 1 on the voltage clamp for 0.500 s".into(),
                            "x".into(),
                        ],
                    },
                    max_position_error_m: 1e-4 * i as f64,
                    max_theta_error_rad: 0.1,
                    max_abs_voltage_v: 3.0,
                    time_saturated_s: if i % 5 >= 2 { 0.5 } else { 0.0 },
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

    /// A sweep file: the identity line, the header and the rows.
    fn file(p: &Plan, rows: &[Row]) -> String {
        SweepIdentity::new(&Scenario::paper(), p).line() + &csv(p, rows)
    }

    #[test]
    fn the_sidecar_carries_the_identity_and_a_plain_csv_reads_through_it() {
        let p = plan(&["controller.kp=40:120:3"]);
        let rows = fake_rows(&p);
        let id = SweepIdentity::new(&Scenario::paper(), &p);
        assert_eq!(SweepIdentity::from_json(&id.to_json()).unwrap(), id);
        let dir = std::env::temp_dir().join(format!("cprrm-sidecar-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv_path = dir.join("sweep.csv");
        let side = sidecar_path(&csv_path);
        assert_eq!(side, dir.join("sweep.json"));
        let plain = csv(&p, &rows);
        assert!(plain.starts_with("index,"), "the header is the first line");
        // Without a sidecar, a plain CSV has no identity: refused by name.
        let e = identified_reader("sweep.csv", Box::new(plain.as_bytes()), &side)
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("sweep.csv: no sweep identity: its sidecar"),
            "{e}"
        );
        std::fs::write(&side, id.to_json()).unwrap();
        let mut text = String::new();
        identified_reader("sweep.csv", Box::new(plain.as_bytes()), &side)
            .unwrap()
            .read_to_string(&mut text)
            .unwrap();
        assert_eq!(text, file(&p, &rows));
        assert_eq!(parse_csv("sweep.csv", &text).unwrap().rows, rows);
        // A partial file's identity line is read as it is.
        let own = file(&p, &rows);
        let mut back = String::new();
        identified_reader("p", Box::new(own.as_bytes()), &dir.join("none.json"))
            .unwrap()
            .read_to_string(&mut back)
            .unwrap();
        assert_eq!(back, own);
        // A foreign or edited sidecar is refused.
        std::fs::write(&side, "{\"format\": \"other\"}").unwrap();
        assert!(identified_reader("sweep.csv", Box::new(plain.as_bytes()), &side).is_err());
        let edited = id.to_json().replace("\"runs\": 3", "\"runs\": 0");
        std::fs::write(&side, edited).unwrap();
        assert!(identified_reader("sweep.csv", Box::new(plain.as_bytes()), &side).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn csv_columns_and_quoting() {
        let p = plan(&["controller.kp=40,60", "model.formulation=exact,paper"]);
        assert_eq!(
            csv_header(&p),
            "index,controller.kp,model.formulation,completed,verdict,t_reached_s,\
             max_position_error_m,max_theta_error_rad,max_abs_voltage_v,time_saturated_s,\
             min_tension_n,time_negative_or_slack_s,region_switches,rhs_evals,\
             verdict_reasons,error\n"
        );
        let rows = fake_rows(&p);
        assert_eq!(
            csv_row(&rows[0]),
            "0,40,exact,false,failed,6.3,0,0.1,3,0,-0.5,0,0,1000,\
             \"stopped at t = 0.1 s: failed, \"\"run\"\" 0\",\"failed, \"\"run\"\" 0\"\n"
        );
        assert_eq!(
            csv_row(&rows[1]),
            "1,40,paper,true,ok,6.3,0.0001,0.1,3,0,-0.5,0,1,1000,,\n"
        );
        assert_eq!(
            csv_row(&rows[2]),
            "2,60,exact,true,warnings,6.3,0.0002,0.1,3,0.5,-0.5,0,2,1000,\
             motor 1 on the voltage clamp for 0.500 s; x,\n"
        );
        assert_eq!(
            csv_row(&rows[3]),
            "3,60,paper,false,failed,,,,,,,,,,the run did not start,\n"
        );
        let n = csv_header(&p).split(',').count();
        for r in &rows {
            // Quoted commas aside, every line has the header's columns.
            let line = csv_row(r);
            let unquoted = line.split('"').step_by(2).collect::<String>();
            assert_eq!(unquoted.split(',').count(), n, "{line}");
        }
    }

    #[test]
    fn non_finite_metrics_are_empty_cells_and_a_failed_verdict() {
        //! `carrier.mass_kg=1e300` put `inf` into sweep.csv: no output may
        //! hold `nan` or `inf`.
        let base = short_base();
        let out = sim::run(&base.build().unwrap());
        let mut s = out.summary.clone();
        // Stopped mid-path: a failure by default (issue 18's `[verdict]`).
        assert_eq!(s.verdict, Verdict::Failed, "stops mid-path: {s:?}");
        s.max_abs_voltage_v[1] = f64::INFINITY;
        s.min_tension_n[0] = f64::NAN;
        let m = Metrics::from_summary(&s);
        assert_eq!(m.verdict, Verdict::Failed);
        let last = m.verdict_reasons.last().unwrap();
        assert_eq!(
            last,
            "non-finite max_abs_voltage_v, min_tension_n (a numerical blow-up; the cell is left empty)"
        );
        let p = plan(&["controller.kp=40"]);
        let row = Row {
            index: 0,
            values: vec!["40".into()],
            metrics: Some(m),
            error: None,
        };
        let line = csv_row(&row);
        assert!(!line.contains("inf") && !line.contains("NaN"), "{line}");
        let back = parse_csv("s.csv", &file(&p, std::slice::from_ref(&row))).unwrap();
        let m = back.rows[0].metrics.as_ref().unwrap();
        assert!(m.max_abs_voltage_v.is_nan() && m.min_tension_n.is_nan());
        assert_eq!(back.rows[0].verdict(), Verdict::Failed);
    }

    #[test]
    fn csv_reads_back_into_the_same_rows_and_plan() {
        let p = plan(&[
            "controller.kp=40:60:3",
            "trajectory.end_m=[0.4,0.31,-0.1],[0.3,0.3,-0.2]",
            "model.formulation=exact,paper",
        ]);
        let rows = fake_rows(&p);
        let text = file(&p, &rows);
        let back = parse_csv("s.csv", &text).unwrap();
        let want: Vec<String> = p.axes.iter().map(|a| a.key.clone()).collect();
        assert_eq!(back.keys, want);
        assert_eq!(back.rows, rows);
        assert_eq!(back.identity, SweepIdentity::new(&Scenario::paper(), &p));
        let q = Plan::from_rows(&Scenario::paper(), &back.keys, &back.rows).unwrap();
        assert_eq!(q, p);
        // CRLF line ends (a CSV saved on Windows) read the same.
        let crlf = text.replace('\n', "\r\n");
        assert_eq!(parse_csv("s.csv", &crlf).unwrap().rows, rows);
    }

    #[test]
    fn unreadable_csv_names_the_file_line_and_cell() {
        let p = plan(&["controller.kp=40,60"]);
        let text = file(&p, &fake_rows(&p));
        let e = |t: &str| parse_csv("s.csv", t).unwrap_err().to_string();
        assert_eq!(e(""), "s.csv: empty file, not a sweep CSV");
        let no_identity = csv(&p, &fake_rows(&p));
        assert!(
            e(&no_identity).starts_with("s.csv:1: no sweep identity"),
            "{}",
            e(&no_identity)
        );
        let ident = SweepIdentity::new(&Scenario::paper(), &p).line();
        assert!(
            e(&format!("{ident}a,b\n")).starts_with("s.csv:2: not a sweep CSV header"),
            "{}",
            e("a,b\n")
        );
        let row1 = "1,60,true,ok,6.3,0.0001,";
        assert!(text.contains(row1), "{text}");
        let short = text.replace(row1, "1,60,true,ok,6.3,");
        assert_eq!(
            e(&short),
            "s.csv:4: 14 fields where the header has 15 (a ragged row)"
        );
        let bad = text.replace(row1, "1,60,true,ok,6.3,x,");
        assert_eq!(
            e(&bad),
            "s.csv:4: max_position_error_m = `x` is not a finite number"
        );
        let inf = text.replace(row1, "1,60,true,ok,6.3,inf,");
        assert_eq!(
            e(&inf),
            "s.csv:4: max_position_error_m = `inf` is not a finite number"
        );
        let maybe = text.replace(row1, "1,60,maybe,ok,6.3,0.0001,");
        assert_eq!(
            e(&maybe),
            "s.csv:4: completed = `maybe` is not true or false"
        );
        let verdict = text.replace(row1, "1,60,true,fine,6.3,0.0001,");
        assert_eq!(
            e(&verdict),
            "s.csv:4: verdict = `fine` is not ok, warnings or failed"
        );
        let out = text.replace(row1, "2,60,true,ok,6.3,0.0001,");
        assert_eq!(
            e(&out),
            "s.csv:4: `2` is not a run number of this sweep (0 to 1)"
        );
        let huge = text.replace(row1, "99999999999999999999999,60,true,ok,6.3,0.0001,");
        assert!(e(&huge).starts_with("s.csv:4: `99999999999999999999999` is not a run number"));
        let open = text
            .replacen("\"stopped", "\"open, stopped", 1)
            .replace("0\",\"failed", "0,failed");
        assert!(e(&open).starts_with("s.csv:3: "), "{}", e(&open));
        let cut = &text[..text.len() - 1];
        assert_eq!(
            e(cut),
            "s.csv:4: the last line has no line end (the file was cut short?)"
        );
        let ctrl = text.replace(row1, "1,60,true,ok,6.3,0.0\u{b}1,");
        assert_eq!(
            e(&ctrl),
            "s.csv:4: max_position_error_m = `0.0\\u{b}1` is not a finite number"
        );
        let long_cell = text.replace(row1, &format!("1,60,true,ok,6.3,{},", "7x".repeat(500)));
        assert!(
            e(&long_cell).ends_with("7x7x...` is not a finite number"),
            "{}",
            e(&long_cell)
        );
        let long = format!("{text}{}\n", "9".repeat(MAX_LINE_BYTES + 1));
        assert!(
            e(&long).starts_with("s.csv:5: a line longer than"),
            "{}",
            e(&long)
        );
    }

    #[test]
    fn merged_shards_equal_the_unsharded_csv() {
        let p = plan(&["controller.kp=40:120:9", "controller.kd=0.3:1.5:5"]);
        let rows = fake_rows(&p);
        // The merge is a plain CSV: its identity goes to the sidecar.
        let whole = csv(&p, &rows);
        for n in 1..=7 {
            // Shards given in reverse order: the merge sorts.
            let shards: Vec<(String, String)> = (1..=n)
                .rev()
                .map(|k| {
                    let r = p.shard(Shard { k, n });
                    (format!("shard {k}"), file(&p, &rows[r]))
                })
                .collect();
            assert_eq!(merge_csv(&shards, Some(45)).unwrap(), whole, "n = {n}");
            assert_eq!(merge_csv(&shards, None).unwrap(), whole, "n = {n}");
        }
        // Interleaved sorted files merge too.
        let even: Vec<Row> = rows.iter().filter(|r| r.index % 2 == 0).cloned().collect();
        let odd: Vec<Row> = rows.iter().filter(|r| r.index % 2 == 1).cloned().collect();
        let two = [
            ("a".to_string(), file(&p, &odd)),
            ("b".to_string(), file(&p, &even)),
        ];
        assert_eq!(merge_csv(&two, None).unwrap(), whole);
    }

    #[test]
    fn merge_rejects_mixed_duplicate_missing_and_foreign_shards() {
        let p = plan(&["controller.kp=40:120:9", "controller.kd=0.3:1.5:5"]);
        let rows = fake_rows(&p);
        let part = |r: Range<usize>| file(&p, &rows[r]);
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
        // A missing last shard shows against the identity's number of runs.
        let first = named(vec![part(0..22)]);
        assert!(merge_csv(&first, None)
            .unwrap_err()
            .to_string()
            .starts_with("23 of 45 runs missing (first: 22, 23"));
        assert_eq!(
            merge_csv(&named(vec![part(0..45)]), Some(40))
                .unwrap_err()
                .to_string(),
            "--total 40, but the files are of a sweep of 45 runs"
        );
        // Another sweep: other axes, another scenario.
        let other = plan(&["controller.kp=40:120:9", "controller.ki=0.3:1.5:5"]);
        let e = merge_csv(
            &named(vec![part(0..20), file(&other, &fake_rows(&other)[20..])]),
            None,
        )
        .unwrap_err();
        assert!(
            e.to_string().starts_with(
                "f2: not the same sweep as f1: the axes (--vary keys or values; hash "
            ),
            "{e}"
        );
        let mut base2 = Scenario::paper();
        base2.set("controller.ki", "11").unwrap();
        let foreign = SweepIdentity::new(&base2, &p).line() + &csv(&p, &rows[20..]);
        let e = merge_csv(&named(vec![part(0..20), foreign]), None).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("f2: not the same sweep as f1: the base scenario (after --set; hash "),
            "{e}"
        );
        let e = merge_csv(&named(vec![String::new()]), None).unwrap_err();
        assert_eq!(e.to_string(), "f1: empty file, not a sweep CSV");
        assert!(merge_csv(&[], None).is_err());
        // Duplicates within a file and unsorted files.
        let mut dup = rows[0..5].to_vec();
        dup.push(rows[4].clone());
        let e = merge_csv(&named(vec![file(&p, &dup)]), None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "f1:8: run 4 appears twice in f1 (lines 7 and 8)"
        );
        let mut unsorted = rows.clone();
        unsorted.swap(3, 4);
        let e = merge_csv(&named(vec![file(&p, &unsorted)]), None).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("f1:7: run 3 after run 4: the file is not sorted"),
            "{e}"
        );
    }

    #[test]
    fn a_corrupted_run_index_does_not_allocate() {
        //! `sweep merge` with a corrupted run index allocated 11 GB in 12 s
        //! (it listed every missing run up to the index). Now the index is
        //! checked against the identity's runs, and missing runs are
        //! counted, not listed.
        let p = plan(&["controller.kp=40:120:9", "controller.kd=0.3:1.5:5"]);
        let rows = fake_rows(&p);
        let text = file(&p, &rows[..3]).replace("\n2,", "\n18446744073709551615,");
        let e = merge_csv(&[("f".into(), text)], None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "f:5: `18446744073709551615` is not a run number of this sweep (0 to 44)"
        );
        // The largest plan: counting its missing runs is immediate.
        let big = plan(&["controller.kp=1:100:10000", "controller.kd=1:100:10000"]);
        assert_eq!(big.total, MAX_RUNS);
        let ident = SweepIdentity::new(&Scenario::paper(), &big).line();
        let row = Row {
            index: MAX_RUNS - 1,
            ..rows[1].clone()
        };
        let text = ident + &csv(&big, &[row]);
        let t = std::time::Instant::now();
        let e = merge_csv(&[("f".into(), text)], None).unwrap_err();
        assert!(t.elapsed().as_secs_f64() < 1.0);
        assert!(
            e.to_string()
                .starts_with("99999999 of 100000000 runs missing (first: 0, 1,"),
            "{e}"
        );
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
            true
        });
        assert!(rows.iter().all(Row::completed));
        let mut seen = seen.into_inner().unwrap();
        seen.sort();
        assert_eq!(seen, [(0, Some(201)), (1, Some(201))]);
        let rows2 = run_sweep_streaming(&base, &p, &[0, 1], false, &|_, t| {
            assert!(t.is_none());
            true
        });
        assert_eq!(rows, rows2, "deterministic, recording or not");
        // A `false` stops the sweep: runs not yet started are skipped.
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let stopped = one.install(|| run_sweep_streaming(&base, &p, &[0, 1], false, &|_, _| false));
        assert_eq!(stopped.len(), 1, "{stopped:?}");
        assert_eq!(rows, rows2, "deterministic, recording or not");
    }

    #[test]
    fn rows_are_bit_identical_to_standalone_runs_at_any_thread_count() {
        //! Rows differed at 1e-13 between `--threads 1` and `--threads 2`:
        //! runs that shared a reference table took its Newton solutions,
        //! reached from other warm starts than their own. Every row must
        //! equal the run of `cprrm simulate`, whatever shares its sweep.
        let base = short_base();
        let p = plan(&["controller.kp=40:120:3", "controller.kd=0.3,0.9"]);
        let all: Vec<usize> = (0..p.total).collect();
        let at = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| run_sweep(&base, &p, &all, false, &|_| {}))
                .into_iter()
                .map(|(r, _)| r)
                .collect::<Vec<_>>()
        };
        let one = at(1);
        for threads in [2, 3] {
            assert_eq!(at(threads), one, "{threads} threads");
        }
        for (i, row) in one.iter().enumerate() {
            let alone = sim::run(&p.scenario(&base, i).unwrap().build().unwrap());
            let m = row.metrics.as_ref().unwrap();
            assert_eq!(*m, Metrics::from_summary(&alone.summary), "run {i}");
            assert_eq!(
                m.max_position_error_m.to_bits(),
                alone.summary.max_position_error_m.to_bits()
            );
        }
        // Different values give different runs.
        let (a, b) = (&one[0], &one[p.total - 1]);
        assert_ne!(
            a.metrics.as_ref().unwrap().max_position_error_m,
            b.metrics.as_ref().unwrap().max_position_error_m
        );
    }

    #[test]
    fn aliases_of_one_key_are_one_axis() {
        //! `winch[1]`, `winch[01]` and `winch[+1]` got past the
        //! duplicate-axis check, and rows reported values never simulated.
        let base = Scenario::paper();
        let e = |a: &str, b: &str| {
            Plan::new(&base, vec![axis(a), axis(b)])
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            e("winch[1].r0_m=0.015,0.016", "winch[01].r0_m=0.017"),
            "winch[1].r0_m and winch[01].r0_m are the same key (winch[1].r0_m), swept by two axes; give all its values in one"
        );
        assert!(e("winch[+1].r0_m=0.015", "winch[1].r0_m=0.017")
            .contains("are the same key (winch[1].r0_m)"));
        assert!(e("winch.r0_m=0.015", "winch[2].r0_m=0.017")
            .starts_with("winch.r0_m and winch[2].r0_m set the same value"));
        assert!(e("model.elastic.ea_n=1000", "model.elastic={ea_n=2000}")
            .starts_with("model.elastic.ea_n and model.elastic set the same value"));
        // Different winches, or different keys, are different axes.
        let p = Plan::new(
            &base,
            vec![
                axis("winch[01].r0_m=0.015,0.016"),
                axis("winch[2].r0_m=0.017"),
            ],
        )
        .unwrap();
        assert_eq!(p.axes[0].key, "winch[1].r0_m", "the key in one spelling");
        assert!(Plan::new(
            &base,
            vec![axis("controller.kp=40"), axis("controller.kd=1")]
        )
        .is_ok());
        assert_eq!(canonical_key("winch[ 007 ].r0_m"), "winch[7].r0_m");
        assert_eq!(canonical_key("winch[x].r0_m"), "winch[x].r0_m");
    }

    #[test]
    fn ranges_near_the_limits_are_finite_and_counts_above_2_63_are_too_many() {
        //! `--vary` ranges failed above 2^63 values and overflowed to `inf`
        //! near the f64 limits.
        let err = |t: &str| Axis::parse(t).unwrap_err().to_string();
        for count in [
            "9223372036854775809",
            "18446744073709551616",
            "1000001",
            "+99999999999999999999999",
        ] {
            let e = err(&format!("controller.kp=1:2:{count}"));
            assert!(
                e.ends_with(&format!(
                    "COUNT must be <= 1000000, got {}",
                    count.trim_start_matches('+')
                )),
                "{e}"
            );
        }
        let a = axis("carrier.mass_kg=-1.7976931348623157e308:1.7976931348623157e308:5");
        let xs = a.numeric.as_ref().unwrap();
        assert!(xs.iter().all(|x| x.is_finite()), "{xs:?}");
        assert_eq!(xs[2], 0.0);
        assert_eq!(a.values[0], "-1.7976931348623157e308");
        assert!(a.values.iter().all(|v| v.len() < 30), "{:?}", a.values);
        let a = axis("carrier.mass_kg=1.7976931348623e308:1.7976931348623157e308:7");
        assert!(a.numeric.unwrap().iter().all(|x| x.is_finite()));
        let a = axis("carrier.mass_kg=1e299:1e300:3");
        assert_eq!(a.values, ["1e299", "5.5e299", "1e300"]);
        // The values are TOML floats the scenario takes.
        let mut s = Scenario::paper();
        s.set("carrier.mass_kg", &a.values[1]).unwrap();
        assert!(err("controller.kp=1:1e400:3").contains("STOP must be finite, got inf"));
        assert!(err("controller.kp=nan:1:3").contains("START must be finite, got NaN"));
    }
}
