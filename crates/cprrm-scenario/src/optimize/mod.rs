//! Design optimisation: choose scenario values (geometry, drive train,
//! gains) that minimise or maximise a metric of the run or of the robot,
//! under constraints, with CMA-ES and IPOP restarts ([`cmaes`]).
//!
//! The vocabulary is the sweep's ([`crate::sweep`]): a [`Variable`] is one
//! or several scenario keys (as for [`Scenario::set`]) with bounds,
//! `controller.kp=10:300`, `winch.r0_m=0.012:0.03`; several keys tied to one
//! value, `cable[1..4].anchor_m[2]=-0.2:0.0` (cables 1 to 4, element 2 of
//! each anchor: its z) or `controller.kp,controller.ki=1:50`. An evaluation
//! is a sweep point with continuous values: it is run by
//! [`crate::sweep::run_model`], the evaluator of sweeps and of `cprrm
//! simulate`, so its numbers are those `cprrm simulate` gives the same
//! scenario, bit for bit.
//!
//! **Metrics** ([`Metric`]) are the sweep's columns (`max_position_error_m`,
//! `max_abs_voltage_v`, ...), integrals over the run (RMS tracking error,
//! RMS current, energy drawn from the supplies), the peak current and the
//! tension margin of the summary, and two metrics of the robot that need no
//! simulation: the wrench-feasible workspace volume
//! ([`cprrm::workspace::volume`]) and the CASPR-style inverse-dynamics cost
//! of the reference, `sum_k sum_i T_i(t_k)^2` ([`cprrm::check`]). A
//! simulation runs only when a metric or the verdict needs it.
//!
//! **Feasibility first.** A candidate is feasible when its objective could
//! be computed, its verdict is no worse than [`Problem::verdict`], the
//! reference check passes (with [`Problem::require_check`]) and every
//! [`Constraint`] holds. Candidates are ranked feasible before infeasible;
//! feasible ones by the objective, infeasible ones by their total violation
//! ([`Evaluation::violation`]: each constraint's excess over
//! `max(|bound|, 1)`, plus 1 for an unaccepted verdict and 1 for a failed
//! check), and candidates without the objective last. So no infeasible
//! candidate is ever ranked, or reported, above a feasible one; no penalty
//! weight has to be tuned.
//!
//! The first evaluation (number 0) is the start design: every variable at
//! its base scenario value (the first key's, for ties), clamped into the
//! bounds. The search starts there with a step of 0.3 of each range, in
//! coordinates scaled to the unit box.

pub mod cmaes;

use crate::sweep::{self, Metrics};
use crate::{Scenario, ScenarioError};
use cmaes::{Cmaes, Rng};
use cprrm::check;
use cprrm::sim::{Observer, PowerBalance, Sample, Verdict};
use cprrm::tension::{Method, TensionLimits};
use cprrm::workspace::{self, FeasibilitySpec};
use rayon::prelude::*;

/// Default grid of the workspace volume: cells per axis.
pub const DEFAULT_WORKSPACE_RESOLUTION: usize = 12;

/// Step size of the first CMA-ES run, in units of each variable's range.
pub const SIGMA0: f64 = 0.3;

/// Largest number of variables.
pub const MAX_VARIABLES: usize = 64;

/// Largest number of keys one variable ties.
pub const MAX_TIED_KEYS: usize = 1024;

/// Errors of an optimisation problem, found before any evaluation, and of
/// a history that does not replay.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OptimizeError {
    /// A variable is malformed, e.g.
    /// ``--vary `controller.kp=300:10`: LO must be < HI, got 300 >= 10``.
    #[error("--vary `{text}`: {reason}")]
    Variable {
        /// The variable as written.
        text: String,
        /// What is wrong.
        reason: String,
    },
    /// A variable's key is unknown or not a number in the scenario.
    #[error("--vary `{text}`: {source}")]
    Key {
        /// The variable as written.
        text: String,
        /// The scenario's error, naming the key.
        source: ScenarioError,
    },
    /// An objective or constraint is malformed or names an unknown metric.
    #[error("{option} `{text}`: {reason}")]
    Metric {
        /// `--minimize`, `--maximize` or `--constraint`.
        option: &'static str,
        /// As written.
        text: String,
        /// What is wrong.
        reason: String,
    },
    /// The problem as a whole is invalid.
    #[error("{0}")]
    Problem(String),
    /// A history read back does not belong to this problem.
    #[error("{0}")]
    Replay(String),
}

fn var_err(text: &str, reason: impl Into<String>) -> OptimizeError {
    OptimizeError::Variable {
        text: text.to_string(),
        reason: reason.into(),
    }
}

// ---------------------------------------------------------------------------
// Metrics
// ---------------------------------------------------------------------------

/// What an evaluation measures. The names are the columns of
/// `history.csv` and of the sweep CSV, with their units.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Metric {
    /// Largest `|p_ref - p|` \[m\] (sweep column).
    MaxPositionError,
    /// RMS of `|p_ref - p|` over the run, at the output samples
    /// (trapezoidal rule) \[m\].
    RmsPositionError,
    /// Largest `|theta_ref - theta|` over the winches \[rad\] (sweep column).
    MaxThetaError,
    /// Largest `|u|` over the motors \[V\] (sweep column).
    MaxAbsVoltage,
    /// Longest time a motor sat on the voltage clamp \[s\] (sweep column).
    TimeSaturated,
    /// Largest `|i|` over the motors, at every step \[A\].
    PeakCurrent,
    /// RMS motor current, `sqrt(int sum_i i_i^2 dt / (n T))`, at the output
    /// samples \[A\].
    RmsCurrent,
    /// Energy drawn from the supplies, `int sum_i max(u_i i_i, 0) dt` at the
    /// output samples (a motor that brakes feeds nothing back: the supplies
    /// do not take it) \[J\].
    Energy,
    /// Smallest tension over cables and steps \[N\] (sweep column).
    MinTension,
    /// Smallest `T_i - T_min,i` over cables and steps: how far the cables
    /// stay above their lower tension limits (negative: below) \[N\].
    MinTensionMargin,
    /// Time with a negative or slack cable \[s\] (sweep column).
    TimeNegativeOrSlack,
    /// Region switches over all winches (sweep column).
    RegionSwitches,
    /// Wrench-feasible volume of the workspace box, as `cprrm workspace`
    /// gives it (the scenario's tension limits; `unique` for 3 cables,
    /// `optimal` otherwise) on the grid [`Problem::workspace_resolution`]
    /// \[m^3\]. No simulation.
    WorkspaceVolume,
    /// CASPR's inverse-dynamics cost along the reference: `sum_k sum_i
    /// T_i(t_k)^2` over the samples of `cprrm check` (every `max(output
    /// interval, 0.01 s)`), tensions from the controller's distribution
    /// method \[N^2\]. No simulation.
    ReferenceCost,
}

impl Metric {
    /// Every metric, in the column order of `history.csv`.
    pub const ALL: [Metric; 14] = [
        Metric::MaxPositionError,
        Metric::RmsPositionError,
        Metric::MaxThetaError,
        Metric::MaxAbsVoltage,
        Metric::TimeSaturated,
        Metric::PeakCurrent,
        Metric::RmsCurrent,
        Metric::Energy,
        Metric::MinTension,
        Metric::MinTensionMargin,
        Metric::TimeNegativeOrSlack,
        Metric::RegionSwitches,
        Metric::WorkspaceVolume,
        Metric::ReferenceCost,
    ];

    /// The column name, with the unit (`max_position_error_m`).
    pub fn name(self) -> &'static str {
        match self {
            Metric::MaxPositionError => "max_position_error_m",
            Metric::RmsPositionError => "rms_position_error_m",
            Metric::MaxThetaError => "max_theta_error_rad",
            Metric::MaxAbsVoltage => "max_abs_voltage_v",
            Metric::TimeSaturated => "time_saturated_s",
            Metric::PeakCurrent => "peak_current_a",
            Metric::RmsCurrent => "rms_current_a",
            Metric::Energy => "energy_j",
            Metric::MinTension => "min_tension_n",
            Metric::MinTensionMargin => "min_tension_margin_n",
            Metric::TimeNegativeOrSlack => "time_negative_or_slack_s",
            Metric::RegionSwitches => "region_switches",
            Metric::WorkspaceVolume => "workspace_volume_m3",
            Metric::ReferenceCost => "reference_cost_n2",
        }
    }

    /// The metric of a column name.
    ///
    /// # Errors
    /// The list of metric names, for an unknown one.
    pub fn parse(name: &str) -> Result<Metric, String> {
        let name = name.trim();
        Metric::ALL
            .iter()
            .copied()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                format!(
                    "unknown metric `{name}`; the metrics are {}",
                    Metric::ALL.map(Metric::name).join(", ")
                )
            })
    }

    /// Whether the metric needs a simulation of the run.
    pub fn needs_simulation(self) -> bool {
        !matches!(self, Metric::WorkspaceVolume | Metric::ReferenceCost)
    }

    fn index(self) -> usize {
        Metric::ALL
            .iter()
            .position(|&m| m == self)
            .expect("every metric is in ALL")
    }
}

/// Minimise or maximise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sense {
    /// Smaller is better.
    Minimize,
    /// Larger is better.
    Maximize,
}

/// The objective: a weighted sum of metrics, `w_1 m_1 + w_2 m_2 + ...`,
/// minimised or maximised.
#[derive(Debug, Clone, PartialEq)]
pub struct Objective {
    /// Minimise or maximise.
    pub sense: Sense,
    /// `(weight, metric)` terms (weight 1 for a single metric).
    pub terms: Vec<(f64, Metric)>,
}

impl Objective {
    /// Parse `METRIC` or a weighted sum `W1*METRIC1 + W2*METRIC2` (weights
    /// are numbers; a term without `*` has weight 1), e.g.
    /// `1000*max_position_error_m + 0.1*peak_current_a`.
    ///
    /// # Errors
    /// [`OptimizeError::Metric`] for an empty term, a weight that is not a
    /// finite number, or an unknown metric.
    pub fn parse(sense: Sense, text: &str) -> Result<Objective, OptimizeError> {
        let option = match sense {
            Sense::Minimize => "--minimize",
            Sense::Maximize => "--maximize",
        };
        let err = |reason: String| OptimizeError::Metric {
            option,
            text: text.to_string(),
            reason,
        };
        let mut terms = Vec::new();
        for term in text.split('+') {
            let term = term.trim();
            if term.is_empty() {
                return Err(err("an empty term (write W*METRIC + W*METRIC)".into()));
            }
            let (w, name) = match term.split_once('*') {
                Some((w, name)) => {
                    let w = w.trim();
                    let weight = w
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| err(format!("the weight `{w}` is not a finite number")))?;
                    (weight, name)
                }
                None => (1.0, term),
            };
            let metric = Metric::parse(name).map_err(err)?;
            if terms.iter().any(|(_, m)| *m == metric) {
                return Err(err(format!("{} appears twice", metric.name())));
            }
            terms.push((w, metric));
        }
        Ok(Objective { sense, terms })
    }

    /// The objective's value from the metric values (`None` if a term's
    /// metric is missing or not finite).
    pub fn value(&self, metrics: &[Option<f64>]) -> Option<f64> {
        let mut sum = 0.0;
        for (w, m) in &self.terms {
            let v = metrics[m.index()].filter(|v| v.is_finite())?;
            sum += w * v;
        }
        Some(sum).filter(|v| v.is_finite())
    }

    /// As written: `max_position_error_m` or `2*a + 0.5*b`.
    pub fn text(&self) -> String {
        self.terms
            .iter()
            .map(|(w, m)| {
                if *w == 1.0 {
                    m.name().to_string()
                } else {
                    format!("{w}*{}", m.name())
                }
            })
            .collect::<Vec<_>>()
            .join(" + ")
    }
}

/// `<=` or `>=`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    /// `METRIC <= VALUE`.
    AtMost,
    /// `METRIC >= VALUE`.
    AtLeast,
}

/// A bound on a metric, `peak_current_a<=4.5`.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    /// The metric bounded.
    pub metric: Metric,
    /// `<=` or `>=`.
    pub bound: Bound,
    /// The bound, in the metric's unit.
    pub value: f64,
}

impl Constraint {
    /// Parse `METRIC<=VALUE` or `METRIC>=VALUE`.
    ///
    /// # Errors
    /// [`OptimizeError::Metric`] naming what is wrong.
    pub fn parse(text: &str) -> Result<Constraint, OptimizeError> {
        let err = |reason: String| OptimizeError::Metric {
            option: "--constraint",
            text: text.to_string(),
            reason,
        };
        let (name, bound, value) = if let Some((a, b)) = text.split_once("<=") {
            (a, Bound::AtMost, b)
        } else if let Some((a, b)) = text.split_once(">=") {
            (a, Bound::AtLeast, b)
        } else {
            return Err(err("expected METRIC<=VALUE or METRIC>=VALUE".into()));
        };
        let metric = Metric::parse(name).map_err(err)?;
        let v = value.trim();
        let value = v
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| err(format!("the bound `{v}` is not a finite number")))?;
        Ok(Constraint {
            metric,
            bound,
            value,
        })
    }

    /// How far `x` breaks the bound, over `max(|bound|, 1)` (0 if it holds).
    pub fn violation(&self, x: f64) -> f64 {
        let excess = match self.bound {
            Bound::AtMost => x - self.value,
            Bound::AtLeast => self.value - x,
        };
        excess.max(0.0) / self.value.abs().max(1.0)
    }

    /// As written: `peak_current_a<=4.5`.
    pub fn text(&self) -> String {
        let op = match self.bound {
            Bound::AtMost => "<=",
            Bound::AtLeast => ">=",
        };
        format!("{}{op}{}", self.metric.name(), self.value)
    }
}

// ---------------------------------------------------------------------------
// Variables
// ---------------------------------------------------------------------------

/// One scenario key a variable sets: a scalar key, or element `element`
/// (0-based) of an array key (`cable[1].anchor_m[2]`: the z of cable 1's
/// anchor).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VarKey {
    /// The key for [`Scenario::set`] (`cable[1].anchor_m`).
    pub key: String,
    /// The array element, 0-based, if any.
    pub element: Option<usize>,
}

impl VarKey {
    /// `key` or `key[element]`.
    pub fn text(&self) -> String {
        match self.element {
            Some(e) => format!("{}[{e}]", self.key),
            None => self.key.clone(),
        }
    }
}

/// A design variable: one value in `[lo, hi]` set on one or several
/// (tied) scenario keys.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// As written before `=` (`cable[1..4].anchor_m[2]`): the column name
    /// in `history.csv`.
    pub name: String,
    /// The keys it sets, all to the same value.
    pub keys: Vec<VarKey>,
    /// Lower bound, in the keys' unit.
    pub lo: f64,
    /// Upper bound, in the keys' unit.
    pub hi: f64,
    /// Whether the keys are integers (the value is rounded to the nearest
    /// integer before it is set); found from the scenario.
    pub integer: bool,
    /// The start design's value: the base scenario's value of the first
    /// key, clamped into the bounds (set by [`Problem::new`]).
    pub start: f64,
}

impl Variable {
    /// Parse `KEYS=LO:HI`. `KEYS` is one key or several, comma-separated,
    /// tied to one value; a winch or cable index may be a range `[i..j]`
    /// (both ends included) that expands into one key per index; a trailing
    /// `[e]` takes element `e` (0-based) of an array key. Examples:
    /// `controller.kp=10:300`, `winch.r0_m=0.012:0.03`,
    /// `cable[1..4].anchor_m[2]=-0.2:0.0`,
    /// `trajectory.start_m[2],trajectory.end_m[2]=-0.4:-0.1`.
    ///
    /// # Errors
    /// [`OptimizeError::Variable`] for a missing `=`, bounds that are not
    /// two finite numbers with `LO < HI`, or a malformed key.
    pub fn parse(text: &str) -> Result<Variable, OptimizeError> {
        let Some((keys, range)) = text.rsplit_once('=') else {
            return Err(var_err(
                text,
                "expected KEY=LO:HI (missing `=`), e.g. controller.kp=10:300",
            ));
        };
        let name = keys.trim();
        if name.is_empty() {
            return Err(var_err(text, "the key before `=` is empty"));
        }
        let Some((lo, hi)) = range.split_once(':') else {
            return Err(var_err(
                text,
                format!("the bounds must be LO:HI, got `{}`", range.trim()),
            ));
        };
        let num = |which: &str, s: &str| -> Result<f64, OptimizeError> {
            let s = s.trim();
            s.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| var_err(text, format!("{which} must be a finite number, got `{s}`")))
        };
        let (lo, hi) = (num("LO", lo)?, num("HI", hi)?);
        if lo >= hi {
            return Err(var_err(text, format!("LO must be < HI, got {lo} >= {hi}")));
        }
        let mut expanded = Vec::new();
        for k in name.split(',') {
            let k = k.trim();
            if k.is_empty() {
                return Err(var_err(text, "an empty key in the list (two commas?)"));
            }
            for one in expand_index_range(k).map_err(|r| var_err(text, r))? {
                let vk = split_element(&one).map_err(|r| var_err(text, r))?;
                let vk = VarKey {
                    key: sweep::canonical_key(&vk.key),
                    element: vk.element,
                };
                if expanded.contains(&vk) {
                    return Err(var_err(text, format!("{} is listed twice", vk.text())));
                }
                expanded.push(vk);
            }
        }
        if expanded.len() > MAX_TIED_KEYS {
            return Err(var_err(
                text,
                format!("ties {} keys, more than {MAX_TIED_KEYS}", expanded.len()),
            ));
        }
        Ok(Variable {
            name: name.to_string(),
            keys: expanded,
            lo,
            hi,
            integer: false,
            start: lo,
        })
    }

    /// The value at `u` in `[0, 1]` of the range (rounded for integers).
    pub fn at_unit(&self, u: f64) -> f64 {
        let x = (self.lo + (self.hi - self.lo) * u).clamp(self.lo, self.hi);
        if self.integer {
            x.round()
        } else {
            x
        }
    }

    /// A value as TOML text.
    pub fn value_text(&self, x: f64) -> String {
        if self.integer {
            format!("{}", x as i64)
        } else {
            sweep::value_text(x)
        }
    }
}

/// `cable[1..4].x` -> `cable[1].x`, ..., `cable[4].x`.
fn expand_index_range(key: &str) -> Result<Vec<String>, String> {
    let Some(open) = key.find('[') else {
        return Ok(vec![key.to_string()]);
    };
    let Some(close) = key[open..].find(']').map(|c| open + c) else {
        return Ok(vec![key.to_string()]);
    };
    let inner = &key[open + 1..close];
    let Some((a, b)) = inner.split_once("..") else {
        return Ok(vec![key.to_string()]);
    };
    let n = |s: &str| {
        s.trim()
            .parse::<usize>()
            .map_err(|_| format!("the index range `[{inner}]` must be [I..J] with whole numbers"))
    };
    let (a, b) = (n(a)?, n(b)?);
    if a == 0 || a > b {
        return Err(format!(
            "the index range `[{inner}]` must have 1 <= I <= J (numbers are 1-based)"
        ));
    }
    if b - a >= MAX_TIED_KEYS {
        return Err(format!("the index range `[{inner}]` is too long"));
    }
    Ok((a..=b)
        .map(|i| format!("{}[{i}]{}", &key[..open], &key[close + 1..]))
        .collect())
}

/// `cable[1].anchor_m[2]` -> key `cable[1].anchor_m`, element 2.
fn split_element(key: &str) -> Result<VarKey, String> {
    let last = key.rsplit('.').next().unwrap_or(key);
    if let Some(stripped) = last.strip_suffix(']') {
        if let Some((field, idx)) = stripped.split_once('[') {
            if !key.contains('.') {
                // `winch[2]` alone is a table, not an element.
                return Ok(VarKey {
                    key: key.to_string(),
                    element: None,
                });
            }
            let e = idx.trim().parse::<usize>().map_err(|_| {
                format!("`{last}`: the element index must be a whole number (0-based)")
            })?;
            let prefix = &key[..key.len() - last.len()];
            return Ok(VarKey {
                key: format!("{prefix}{field}"),
                element: Some(e),
            });
        }
    }
    Ok(VarKey {
        key: key.to_string(),
        element: None,
    })
}

/// The value of `key` in `sc` (through its TOML form): the scalar, or the
/// array for element keys. For an unindexed winch or cable key, the first
/// winch's (cable's); for `winch[n]` of a scenario with one shared winch
/// table, that table's.
fn current_value(sc: &Scenario, key: &str) -> Option<toml::Value> {
    let root = toml::Table::try_from(sc).ok()?;
    let mut parts = key.split('.');
    let first = parts.next()?;
    let (head, index) = match first.split_once('[') {
        Some((h, i)) => (h, i.strip_suffix(']')?.parse::<usize>().ok()),
        None => (first, None),
    };
    let mut v = root.get(head)?.clone();
    if let toml::Value::Array(items) = &v {
        let i = index.map_or(0, |i| i.saturating_sub(1));
        let i = if items.len() == 1 { 0 } else { i };
        v = items.get(i)?.clone();
    }
    for p in parts {
        v = v.as_table()?.get(p)?.clone();
    }
    Some(v)
}

/// Set `vk` of `sc` to `text` (element keys: the array with that element
/// replaced).
fn set_key(sc: &mut Scenario, vk: &VarKey, text: &str) -> Result<(), ScenarioError> {
    let Some(e) = vk.element else {
        return sc.set(&vk.key, text);
    };
    let invalid = |reason: String| ScenarioError::Invalid {
        key: vk.text(),
        reason,
    };
    let arr = match current_value(sc, &vk.key) {
        Some(toml::Value::Array(a)) => a,
        Some(other) => {
            return Err(invalid(format!(
                "is not an element of an array: {} is `{other}`",
                vk.key
            )))
        }
        None => {
            // Let the scenario name what is wrong with the key.
            sc.clone().set(&vk.key, "[]")?;
            return Err(invalid(format!("{} has no value to index", vk.key)));
        }
    };
    if e >= arr.len() {
        return Err(invalid(format!(
            "element {e} is out of range: {} has {} elements (0-based)",
            vk.key,
            arr.len()
        )));
    }
    let items: Vec<String> = arr
        .iter()
        .enumerate()
        .map(|(i, v)| {
            if i == e {
                text.to_string()
            } else {
                v.to_string()
            }
        })
        .collect();
    sc.set(&vk.key, &format!("[{}]", items.join(", ")))
}

// ---------------------------------------------------------------------------
// Problem
// ---------------------------------------------------------------------------

/// An optimisation problem: the base scenario, the variables, the objective
/// and the constraints, checked before any evaluation.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The base scenario (after any `--set`).
    pub base: Scenario,
    /// The design variables.
    pub variables: Vec<Variable>,
    /// The objective.
    pub objective: Objective,
    /// Bounds on metrics.
    pub constraints: Vec<Constraint>,
    /// The worst verdict accepted as feasible (`Some(Ok)` by default;
    /// `None`: the verdict is not a constraint, and no simulation runs for
    /// it).
    pub verdict: Option<Verdict>,
    /// Whether the reference check ([`cprrm::check::check_reference`]) must
    /// pass.
    pub require_check: bool,
    /// Cells per axis of the workspace volume's grid.
    pub workspace_resolution: usize,
}

fn severity(v: Verdict) -> u8 {
    match v {
        Verdict::Ok => 0,
        Verdict::Warnings => 1,
        Verdict::Failed => 2,
    }
}

impl Problem {
    /// Check and assemble a problem. Every key of every variable is set to
    /// both bounds on a copy of `base`, so that an unknown key, a key that
    /// is not a number (`model.formulation`) or an element out of range
    /// fails here, naming the key; integer keys are found here (their
    /// bounds must then hold an integer).
    ///
    /// # Errors
    /// [`OptimizeError::Key`] naming the key, [`OptimizeError::Problem`] for
    /// no variable, too many, a key in two variables, or a workspace grid of
    /// fewer than 2 cells per axis.
    pub fn new(
        base: Scenario,
        variables: Vec<Variable>,
        objective: Objective,
        constraints: Vec<Constraint>,
        verdict: Option<Verdict>,
        require_check: bool,
        workspace_resolution: usize,
    ) -> Result<Problem, OptimizeError> {
        if variables.is_empty() {
            return Err(OptimizeError::Problem(
                "an optimisation needs at least one --vary KEY=LO:HI".into(),
            ));
        }
        if variables.len() > MAX_VARIABLES {
            return Err(OptimizeError::Problem(format!(
                "{} variables, more than {MAX_VARIABLES}",
                variables.len()
            )));
        }
        if !(2..=200).contains(&workspace_resolution) {
            return Err(OptimizeError::Problem(format!(
                "--workspace-resolution must be in 2..=200 cells per axis, got {workspace_resolution}"
            )));
        }
        let mut variables = variables;
        let mut seen: Vec<(VarKey, String)> = Vec::new();
        for v in &mut variables {
            let text = format!("{}={}:{}", v.name, v.lo, v.hi);
            let key_err = |source| OptimizeError::Key {
                text: text.clone(),
                source,
            };
            for (k, vk) in v.keys.iter().enumerate() {
                if let Some((_, other)) = seen.iter().find(|(s, _)| s == vk) {
                    return Err(OptimizeError::Problem(format!(
                        "{} is set by two variables ({other} and {}); tie it in one",
                        vk.text(),
                        v.name
                    )));
                }
                seen.push((vk.clone(), v.name.clone()));
                // The kind of the key: its value in the base scenario.
                let shown = vk.text();
                let current = current_value(&base, &vk.key);
                let value = match (&current, vk.element) {
                    (Some(toml::Value::Array(a)), Some(e)) => a.get(e).cloned(),
                    (Some(toml::Value::Array(_)), None) => {
                        return Err(key_err(ScenarioError::Invalid {
                            key: shown,
                            reason: "is an array; optimise one element, e.g. KEY[0]".into(),
                        }))
                    }
                    (c, _) => c.clone(),
                };
                let integer = match &value {
                    Some(toml::Value::Float(_)) => false,
                    Some(toml::Value::Integer(_)) => true,
                    Some(other) => {
                        return Err(key_err(ScenarioError::Invalid {
                            key: shown,
                            reason: format!(
                                "is not a numeric key (its value is `{other}`); only numbers can be optimised (sweep it with cprrm sweep --vary)"
                            ),
                        }))
                    }
                    None => false,
                };
                if k == 0 {
                    v.integer = integer;
                    let start = value.as_ref().and_then(|x| match x {
                        toml::Value::Float(f) => Some(*f),
                        toml::Value::Integer(i) => Some(*i as f64),
                        _ => None,
                    });
                    v.start = start.unwrap_or(v.lo).clamp(v.lo, v.hi);
                } else if integer != v.integer {
                    return Err(OptimizeError::Problem(format!(
                        "--vary {}: ties an integer key and a real one ({})",
                        v.name, shown
                    )));
                }
                // Both bounds are set on a copy: unknown keys (no value
                // above) and wrong types fail here, named by the scenario.
                for x in [v.lo, v.hi] {
                    let x = if integer { x.round() } else { x };
                    let mut probe = base.clone();
                    set_key(&mut probe, vk, &v.value_text(x)).map_err(key_err)?;
                }
            }
            if v.integer && v.lo.ceil() > v.hi.floor() {
                return Err(var_err(
                    &text,
                    format!("the key is an integer, and [{}, {}] holds none", v.lo, v.hi),
                ));
            }
            if v.integer {
                v.start = v.start.round();
            }
        }
        Ok(Problem {
            base,
            variables,
            objective,
            constraints,
            verdict,
            require_check,
            workspace_resolution,
        })
    }

    /// The metrics the problem uses (objective and constraints).
    pub fn used_metrics(&self) -> Vec<Metric> {
        let mut m: Vec<Metric> = self.objective.terms.iter().map(|t| t.1).collect();
        for c in &self.constraints {
            if !m.contains(&c.metric) {
                m.push(c.metric);
            }
        }
        m
    }

    /// Whether an evaluation runs a simulation: a metric or the verdict
    /// needs one.
    pub fn needs_simulation(&self) -> bool {
        self.verdict.is_some() || self.used_metrics().iter().any(|m| m.needs_simulation())
    }

    /// The start design (the base scenario's values, see
    /// [`Variable::start`]).
    pub fn start(&self) -> Vec<f64> {
        self.variables.iter().map(|v| v.start).collect()
    }

    /// The variable values (TOML text) of the point `x`.
    pub fn values_text(&self, x: &[f64]) -> Vec<String> {
        self.variables
            .iter()
            .zip(x)
            .map(|(v, &x)| v.value_text(x))
            .collect()
    }

    /// The base scenario with the values of `x` set (every tied key).
    ///
    /// # Errors
    /// The scenario's error naming the key (not for keys checked by
    /// [`Problem::new`] and values in the bounds).
    pub fn scenario_at(&self, x: &[f64]) -> Result<Scenario, ScenarioError> {
        let mut sc = self.base.clone();
        for (v, &x) in self.variables.iter().zip(x) {
            let text = v.value_text(x);
            for vk in &v.keys {
                set_key(&mut sc, vk, &text)?;
            }
        }
        Ok(sc)
    }

    /// The text that identifies the problem (for a resumed run): version,
    /// base scenario, variables, objective, constraints, verdict, check and
    /// workspace grid. Not the budget, the seed's history or the threads.
    pub fn identity_text(&self) -> String {
        let mut s = format!(
            "cprrm {}\nscenario {:016x}\n",
            env!("CARGO_PKG_VERSION"),
            sweep::SweepIdentity::scenario_hash(&self.base)
        );
        for v in &self.variables {
            let keys: Vec<String> = v.keys.iter().map(VarKey::text).collect();
            s += &format!("vary {}={}:{} ({})\n", v.name, v.lo, v.hi, keys.join(","));
        }
        let sense = match self.objective.sense {
            Sense::Minimize => "minimize",
            Sense::Maximize => "maximize",
        };
        s += &format!("{sense} {}\n", self.objective.text());
        for c in &self.constraints {
            s += &format!("constraint {}\n", c.text());
        }
        s += &format!(
            "verdict {}\ncheck {}\nworkspace_resolution {}\n",
            self.verdict.map_or("none", Verdict::as_str),
            self.require_check,
            self.workspace_resolution
        );
        s
    }

    /// Whether an evaluation is feasible, its objective and its violation
    /// (see the module docs), from its measured values.
    pub fn judge(&self, e: &mut Evaluation) {
        e.objective = self.objective.value(&e.metrics);
        let mut violation = 0.0;
        for c in &self.constraints {
            match e.metrics[c.metric.index()].filter(|v| v.is_finite()) {
                Some(x) => violation += c.violation(x),
                None => violation += 1.0,
            }
        }
        if let Some(accepted) = self.verdict {
            match e.verdict {
                Some(v) if severity(v) <= severity(accepted) => {}
                _ => violation += 1.0,
            }
        }
        if self.require_check && e.check_passes != Some(true) {
            violation += 1.0;
        }
        e.violation = violation;
        e.feasible = e.objective.is_some() && violation == 0.0;
    }

    /// The ranking key of an evaluation: feasible by objective (smaller is
    /// better), then infeasible by violation, then those without objective.
    pub fn rank_key(&self, e: &Evaluation) -> (u8, f64) {
        match e.objective {
            Some(f) if e.feasible => (
                0,
                match self.objective.sense {
                    Sense::Minimize => f,
                    Sense::Maximize => -f,
                },
            ),
            Some(_) => (1, e.violation),
            None => (2, e.violation),
        }
    }
}

// ---------------------------------------------------------------------------
// Evaluation
// ---------------------------------------------------------------------------

/// One evaluated design.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Evaluation number, from 0 (the start design).
    pub index: usize,
    /// CMA-ES run (0 for the first; each IPOP restart adds one).
    pub restart: usize,
    /// Generation over all runs (0: the start design, then 1, 2, ...).
    pub generation: usize,
    /// The variable values as evaluated (integers rounded).
    pub x: Vec<f64>,
    /// The values as set, TOML text (one per variable).
    pub values: Vec<String>,
    /// The metric values, in the order of [`Metric::ALL`] (`None`: not
    /// computed, or the run stopped before it could be).
    pub metrics: Vec<Option<f64>>,
    /// The run's verdict, when a simulation ran.
    pub verdict: Option<Verdict>,
    /// Why the verdict is not `ok`.
    pub verdict_reasons: Vec<String>,
    /// Whether the reference check passed, when it ran.
    pub check_passes: Option<bool>,
    /// Why the scenario did not build or the run or a metric failed.
    pub error: Option<String>,
    /// The objective's value, when every term could be computed.
    pub objective: Option<f64>,
    /// Total violation of the constraints (0: all hold).
    pub violation: f64,
    /// Whether the design is feasible.
    pub feasible: bool,
}

impl Evaluation {
    /// The evaluation as one line of JSON text in which every number is a
    /// string in shortest round-trip form, so that
    /// [`Evaluation::from_record`] gives it back bit for bit: what a remote
    /// worker (a Dask task) returns to the optimiser.
    pub fn to_record(&self) -> String {
        let f = |x: f64| format!("{x}");
        let of = |x: Option<f64>| x.map(f);
        serde_json::json!({
            "index": self.index,
            "restart": self.restart,
            "generation": self.generation,
            "x": self.x.iter().map(|&v| f(v)).collect::<Vec<_>>(),
            "values": self.values,
            "metrics": self.metrics.iter().map(|&m| of(m)).collect::<Vec<_>>(),
            "verdict": self.verdict.map(Verdict::as_str),
            "verdict_reasons": self.verdict_reasons,
            "check_passes": self.check_passes,
            "error": self.error,
        })
        .to_string()
    }

    /// Read [`Evaluation::to_record`] back (the objective and feasibility
    /// are left for [`Problem::judge`]).
    ///
    /// # Errors
    /// What is malformed.
    pub fn from_record(text: &str) -> Result<Evaluation, String> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| format!("not an evaluation record: {e}"))?;
        let bad = |what: &str| format!("evaluation record: bad or missing `{what}`");
        let num = |x: &serde_json::Value, what: &str| -> Result<f64, String> {
            x.as_str()
                .and_then(|s| s.parse::<f64>().ok())
                .ok_or_else(|| bad(what))
        };
        let count = |what: &str| -> Result<usize, String> {
            v.get(what)
                .and_then(serde_json::Value::as_u64)
                .and_then(|n| usize::try_from(n).ok())
                .ok_or_else(|| bad(what))
        };
        let list = |what: &str| -> Result<&Vec<serde_json::Value>, String> {
            v.get(what)
                .and_then(serde_json::Value::as_array)
                .ok_or_else(|| bad(what))
        };
        let strings = |what: &str| -> Result<Vec<String>, String> {
            list(what)?
                .iter()
                .map(|s| s.as_str().map(str::to_string).ok_or_else(|| bad(what)))
                .collect()
        };
        let metrics = list("metrics")?
            .iter()
            .map(|m| {
                if m.is_null() {
                    Ok(None)
                } else {
                    num(m, "metrics").map(Some)
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        if metrics.len() != Metric::ALL.len() {
            return Err(bad("metrics"));
        }
        let verdict = match v.get("verdict").and_then(serde_json::Value::as_str) {
            None => None,
            Some("ok") => Some(Verdict::Ok),
            Some("warnings") => Some(Verdict::Warnings),
            Some("failed") => Some(Verdict::Failed),
            Some(_) => return Err(bad("verdict")),
        };
        Ok(Evaluation {
            index: count("index")?,
            restart: count("restart")?,
            generation: count("generation")?,
            x: list("x")?
                .iter()
                .map(|x| num(x, "x"))
                .collect::<Result<_, _>>()?,
            values: strings("values")?,
            metrics,
            verdict,
            verdict_reasons: strings("verdict_reasons")?,
            check_passes: v.get("check_passes").and_then(serde_json::Value::as_bool),
            error: v
                .get("error")
                .and_then(serde_json::Value::as_str)
                .map(str::to_string),
            objective: None,
            violation: 0.0,
            feasible: false,
        })
    }
}

/// Integrals over a run at its output samples: `|e|^2`, `sum i^2` and the
/// positive electrical power, by the trapezoidal rule.
#[derive(Debug, Default)]
struct RunIntegrals {
    last: Option<(f64, f64, f64, f64)>,
    t0: Option<f64>,
    n: usize,
    e2: f64,
    i2: f64,
    energy: f64,
}

impl Observer for RunIntegrals {
    fn wants_samples(&self) -> bool {
        true
    }
    fn sample(&mut self, s: &Sample, _power: Option<&PowerBalance>) {
        let e2: f64 = (0..3).map(|k| (s.p_ref[k] - s.p[k]).powi(2)).sum();
        let i2: f64 = s.i.iter().map(|i| i * i).sum();
        let p: f64 = s.u.iter().zip(&s.i).map(|(u, i)| (u * i).max(0.0)).sum();
        self.n = s.i.len();
        if let Some((t, a, b, c)) = self.last {
            let dt = s.t - t;
            self.e2 += 0.5 * dt * (a + e2);
            self.i2 += 0.5 * dt * (b + i2);
            self.energy += 0.5 * dt * (c + p);
        } else {
            self.t0 = Some(s.t);
        }
        self.last = Some((s.t, e2, i2, p));
    }
}

impl RunIntegrals {
    /// (RMS error, RMS current, energy), if the run covered a time span.
    fn results(&self) -> Option<(f64, f64, f64)> {
        let (t1, ..) = self.last?;
        let span = t1 - self.t0?;
        (span > 0.0 && self.n > 0).then(|| {
            (
                (self.e2 / span).sqrt(),
                (self.i2 / (span * self.n as f64)).sqrt(),
                self.energy,
            )
        })
    }
}

/// The scenario's tension limits as a [`TensionLimits`].
fn tension_limits(sc: &Scenario) -> Result<TensionLimits, String> {
    let lim = sc.tension_limits().map_err(|e| e.to_string())?;
    TensionLimits::new(
        lim.iter().map(|l| l.0).collect::<Vec<_>>().into(),
        lim.iter().map(|l| l.1).collect::<Vec<_>>().into(),
    )
    .map_err(|e| format!("tension limits: {e}"))
}

/// Evaluate the design `x` as evaluation `index`: build its scenario, run
/// what the problem's metrics and constraints need (the simulation through
/// [`sweep::run_model_with_summary`], the workspace volume, the reference
/// check), and judge it. A design that fails to build or whose run stops is
/// an infeasible evaluation with its error, never a panic.
pub fn evaluate(problem: &Problem, index: usize, x: &[f64]) -> Evaluation {
    let values = problem.values_text(x);
    let mut e = Evaluation {
        index,
        restart: 0,
        generation: 0,
        x: x.to_vec(),
        values: values.clone(),
        metrics: vec![None; Metric::ALL.len()],
        verdict: None,
        verdict_reasons: Vec::new(),
        check_passes: None,
        error: None,
        objective: None,
        violation: 0.0,
        feasible: false,
    };
    let built = problem.scenario_at(x).and_then(|sc| {
        let model = sc.build()?;
        Ok((sc, model))
    });
    let (sc, model) = match built {
        Ok(b) => b,
        Err(err) => {
            e.error = Some(err.to_string());
            if problem.needs_simulation() {
                e.verdict = Some(Verdict::Failed);
                e.verdict_reasons = vec![err.to_string()];
            }
            problem.judge(&mut e);
            return e;
        }
    };
    let used = problem.used_metrics();
    let mut errors: Vec<String> = Vec::new();
    let set = |e: &mut Evaluation, m: Metric, v: f64| {
        e.metrics[m.index()] = Some(v).filter(|v| v.is_finite());
    };
    if problem.needs_simulation() {
        let mut integrals = RunIntegrals::default();
        let (row, _, summary) =
            sweep::run_model_with_summary(index, values, &model, false, &mut integrals);
        e.verdict = Some(row.verdict());
        e.verdict_reasons = row.verdict_reasons();
        if let Some(err) = &row.error {
            errors.push(err.clone());
        }
        if let Some(m) = &row.metrics {
            let Metrics {
                max_position_error_m,
                max_theta_error_rad,
                max_abs_voltage_v,
                time_saturated_s,
                min_tension_n,
                time_negative_or_slack_s,
                region_switches,
                ..
            } = *m;
            set(&mut e, Metric::MaxPositionError, max_position_error_m);
            set(&mut e, Metric::MaxThetaError, max_theta_error_rad);
            set(&mut e, Metric::MaxAbsVoltage, max_abs_voltage_v);
            set(&mut e, Metric::TimeSaturated, time_saturated_s);
            set(&mut e, Metric::MinTension, min_tension_n);
            set(
                &mut e,
                Metric::TimeNegativeOrSlack,
                time_negative_or_slack_s,
            );
            set(&mut e, Metric::RegionSwitches, region_switches as f64);
            let peak = summary
                .max_abs_current_a
                .iter()
                .copied()
                .fold(0.0, f64::max);
            if !summary.max_abs_current_a.iter().any(|v| v.is_nan()) {
                set(&mut e, Metric::PeakCurrent, peak);
            }
            if let Ok(lim) = sc.tension_limits() {
                let margin = summary
                    .min_tension_n
                    .iter()
                    .zip(&lim)
                    .map(|(t, l)| t - l.0)
                    .fold(f64::INFINITY, f64::min);
                set(&mut e, Metric::MinTensionMargin, margin);
            }
            if let Some((rms_e, rms_i, energy)) = integrals.results() {
                set(&mut e, Metric::RmsPositionError, rms_e);
                set(&mut e, Metric::RmsCurrent, rms_i);
                set(&mut e, Metric::Energy, energy);
            }
        }
    }
    if used.contains(&Metric::WorkspaceVolume) {
        let n = model.n_cables();
        let method = if n == 3 {
            Method::Unique
        } else {
            Method::parse("optimal").expect("a method name")
        };
        let volume = |limits: cprrm::tension::TensionLimits| {
            if model.platform.is_some() {
                // A 6-DOF platform at its scenario's orientation, under
                // gravity, as `cprrm workspace` computes it.
                let robot = sc.platform_robot().map_err(|e| e.to_string())?;
                let feas = cprrm::platform_workspace::PlatformFeasibility {
                    gravity: true,
                    ..cprrm::platform_workspace::PlatformFeasibility::zero_wrench(method, limits)
                };
                cprrm::platform_workspace::volume(
                    &robot,
                    &robot.pose0.orientation,
                    &feas,
                    problem.workspace_resolution,
                )
                .map_err(|e| e.to_string())
            } else {
                workspace::volume(
                    &model,
                    &FeasibilitySpec::new(method, limits),
                    problem.workspace_resolution,
                )
                .map_err(|e| e.to_string())
            }
        };
        match tension_limits(&sc)
            .and_then(|limits| volume(limits).map_err(|err| format!("workspace volume: {err}")))
        {
            Ok(v) => set(&mut e, Metric::WorkspaceVolume, v.volume_m3),
            Err(err) => errors.push(err),
        }
    }
    if used.contains(&Metric::ReferenceCost) || problem.require_check {
        let report = tension_limits(&sc).and_then(|limits| {
            check::check_reference(
                &model,
                model.dt_out_s.max(0.01),
                &sc.controller.tension_method.method(),
                &limits,
            )
            .map_err(|err| format!("reference check: {err}"))
        });
        match report {
            Ok(r) => {
                e.check_passes = Some(r.passes());
                match &r.stopped {
                    Some((t, why)) => {
                        errors.push(format!("reference check stopped at t = {t:.3} s: {why}"))
                    }
                    None => set(&mut e, Metric::ReferenceCost, r.sum_squared_tension_n2),
                }
            }
            Err(err) => errors.push(err),
        }
    }
    if !errors.is_empty() {
        e.error = Some(errors.join("; "));
    }
    problem.judge(&mut e);
    e
}

// ---------------------------------------------------------------------------
// The optimiser
// ---------------------------------------------------------------------------

/// A design to evaluate: its evaluation number and variable values.
pub type Design = (usize, Vec<f64>);

/// How long to search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Seed of the random numbers.
    pub seed: u64,
    /// Evaluations at most, the start design included (>= 1).
    pub budget: usize,
    /// Population of the first CMA-ES run (default
    /// [`Cmaes::default_lambda`]); IPOP doubles it at each restart.
    pub lambda: Option<usize>,
}

/// Why the search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// The evaluation budget is spent.
    Budget,
    /// The caller stopped it (wall-time budget, Ctrl-C): resumable.
    Stopped,
    /// The caller's batch handler refused to go on (an output error).
    Aborted,
}

/// What a search did.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Every evaluation, in order (replayed and new).
    pub history: Vec<Evaluation>,
    /// How many of them were read back from a previous run.
    pub replayed: usize,
    /// Why it ended.
    pub ending: Ending,
    /// IPOP restarts made.
    pub restarts: usize,
}

impl Outcome {
    /// The best feasible evaluation (the smallest rank; ties to the
    /// earliest), if any is feasible.
    pub fn best<'a>(&'a self, problem: &Problem) -> Option<&'a Evaluation> {
        best_of(problem, &self.history)
    }
}

/// The best feasible evaluation of `history` (ties to the earliest).
pub fn best_of<'a>(problem: &Problem, history: &'a [Evaluation]) -> Option<&'a Evaluation> {
    history.iter().filter(|e| e.feasible).min_by(|a, b| {
        let (ka, kb) = (problem.rank_key(a), problem.rank_key(b));
        ka.1.total_cmp(&kb.1).then(a.index.cmp(&b.index))
    })
}

/// Evaluate the designs `(index, x)` of one batch on the current rayon
/// pool, in parallel; results in the order given. Each is [`evaluate`],
/// independent of the others and of the thread count.
pub fn evaluate_batch(problem: &Problem, batch: &[Design]) -> Vec<Evaluation> {
    batch
        .par_iter()
        .with_max_len(1)
        .map(|(i, x)| evaluate(problem, *i, x))
        .collect()
}

/// Run CMA-ES with IPOP restarts on `problem`.
///
/// Evaluation 0 is the start design; then each generation asks `lambda`
/// candidates, has `evaluate` evaluate those not in `replay` (a batch,
/// e.g. [`evaluate_batch`], or a cluster), hands the new evaluations to
/// `on_batch` (to write them; `false` aborts), and tells the ranks. The
/// search is a function of the seed and the evaluations' results alone, so
/// `replay` (the history of a killed run, read back) brings it to exactly
/// the state it had: a resumed run continues as if never stopped. `stop`
/// is asked before each batch (a wall-time budget).
///
/// # Errors
/// [`OptimizeError::Replay`] if `replay` is not this problem's history with
/// this seed (its values differ from the candidates asked).
pub fn run(
    problem: &Problem,
    settings: &Settings,
    replay: &[Evaluation],
    stop: &dyn Fn() -> bool,
    evaluate: &mut dyn FnMut(&[Design]) -> Vec<Evaluation>,
    on_batch: &mut dyn FnMut(&[Evaluation]) -> bool,
) -> Result<Outcome, OptimizeError> {
    let d = problem.variables.len();
    let budget = settings.budget.max(1);
    let mut rng = Rng::new(settings.seed);
    let mut history: Vec<Evaluation> = Vec::new();
    let mut replayed = 0usize;
    let mut restarts = 0usize;
    let mut generation = 0usize;
    let lambda0 = settings
        .lambda
        .unwrap_or_else(|| Cmaes::default_lambda(d))
        .max(2);
    // One batch: replay what the history has, evaluate the rest.
    let mut do_batch = |points: Vec<Vec<f64>>,
                        restart: usize,
                        generation: usize,
                        history: &mut Vec<Evaluation>,
                        replayed: &mut usize|
     -> Result<Option<Vec<Evaluation>>, OptimizeError> {
        let first = history.len();
        let mut todo = Vec::new();
        let mut batch: Vec<Option<Evaluation>> = Vec::with_capacity(points.len());
        for (j, x) in points.into_iter().enumerate() {
            let i = first + j;
            if let Some(r) = replay.get(i) {
                let want = problem.values_text(&x);
                if r.values != want || r.index != i {
                    return Err(OptimizeError::Replay(format!(
                        "evaluation {i} of the history has {} = {}, but this problem and seed ask {}: the history is of another problem, seed or version",
                        problem.variables.iter().map(|v| v.name.as_str()).collect::<Vec<_>>().join(", "),
                        r.values.join(", "),
                        want.join(", ")
                    )));
                }
                let mut r = r.clone();
                problem.judge(&mut r);
                *replayed += 1;
                batch.push(Some(r));
            } else {
                todo.push((i, x));
                batch.push(None);
            }
        }
        if !todo.is_empty() {
            if stop() {
                return Ok(None);
            }
            let mut new = evaluate(&todo).into_iter();
            for slot in batch.iter_mut().filter(|s| s.is_none()) {
                let mut e = new.next().expect("one evaluation per point");
                e.restart = restart;
                e.generation = generation;
                // Whatever evaluated it (a remote worker's record carries
                // only what it measured), the optimiser judges it.
                problem.judge(&mut e);
                *slot = Some(e);
            }
        }
        let batch: Vec<Evaluation> = batch.into_iter().map(|e| e.expect("filled")).collect();
        let fresh: Vec<Evaluation> = batch
            .iter()
            .filter(|e| e.index >= replay.len())
            .cloned()
            .collect();
        history.extend(batch.iter().cloned());
        if !fresh.is_empty() && !on_batch(&fresh) {
            return Err(OptimizeError::Problem(String::new()));
        }
        Ok(Some(batch))
    };

    let finish = |history: Vec<Evaluation>, replayed, ending, restarts| Outcome {
        history,
        replayed,
        ending,
        restarts,
    };
    macro_rules! batch_or_end {
        ($points:expr, $restart:expr, $generation:expr) => {
            match do_batch($points, $restart, $generation, &mut history, &mut replayed) {
                Ok(Some(b)) => b,
                Ok(None) => return Ok(finish(history, replayed, Ending::Stopped, restarts)),
                Err(OptimizeError::Problem(m)) if m.is_empty() => {
                    return Ok(finish(history, replayed, Ending::Aborted, restarts))
                }
                Err(e) => return Err(e),
            }
        };
    }
    let start = problem.start();
    batch_or_end!(vec![start.clone()], 0, 0);
    let unit_start: Vec<f64> = problem
        .variables
        .iter()
        .zip(&start)
        .map(|(v, &x)| (x - v.lo) / (v.hi - v.lo))
        .collect();
    let mut es = Cmaes::new(&unit_start, SIGMA0, lambda0);
    while history.len() < budget {
        generation += 1;
        let asked = es.ask(&mut rng);
        let take = asked.len().min(budget - history.len());
        let points: Vec<Vec<f64>> = asked[..take]
            .iter()
            .map(|u| {
                problem
                    .variables
                    .iter()
                    .zip(u)
                    .map(|(v, &u)| v.at_unit(u))
                    .collect()
            })
            .collect();
        let batch = batch_or_end!(points, restarts, generation);
        if take < asked.len() {
            break;
        }
        let keys: Vec<(u8, f64)> = batch.iter().map(|e| problem.rank_key(e)).collect();
        if es.tell(&keys).is_some() {
            restarts += 1;
            let mean: Vec<f64> = (0..d).map(|_| rng.uniform()).collect();
            es = Cmaes::new(&mean, SIGMA0, es.lambda * 2);
        }
    }
    Ok(finish(history, replayed, Ending::Budget, restarts))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn short_paper() -> Scenario {
        let mut s = Scenario::paper();
        s.set("simulation.duration_s", "0.3").unwrap();
        // A cheap run: the first 0.3 s of the motion, so stopping before
        // its end only warns.
        s.set("verdict.stopped_mid_path", "warn").unwrap();
        s
    }

    fn short_camera4() -> Scenario {
        let mut s = Scenario::preset("camera4").unwrap().0;
        s.set("simulation.duration_s", "0.3").unwrap();
        // A cheap run: the first 0.3 s of the motion, so stopping before
        // its end only warns.
        s.set("verdict.stopped_mid_path", "warn").unwrap();
        s
    }

    fn problem(
        vary: &[&str],
        objective: &str,
        constraints: &[&str],
    ) -> Result<Problem, OptimizeError> {
        problem_on(short_paper(), vary, objective, constraints)
    }

    fn problem_on(
        base: Scenario,
        vary: &[&str],
        objective: &str,
        constraints: &[&str],
    ) -> Result<Problem, OptimizeError> {
        let vars = vary
            .iter()
            .map(|t| Variable::parse(t))
            .collect::<Result<Vec<_>, _>>()?;
        let obj = Objective::parse(Sense::Minimize, objective)?;
        let cons = constraints
            .iter()
            .map(|t| Constraint::parse(t))
            .collect::<Result<Vec<_>, _>>()?;
        Problem::new(base, vars, obj, cons, Some(Verdict::Warnings), false, 6)
    }

    #[test]
    fn ties_expand_index_ranges_and_elements() {
        let v = Variable::parse("cable[1..3].anchor_m[2]=-0.2:0.0").unwrap();
        let keys: Vec<String> = v.keys.iter().map(VarKey::text).collect();
        assert_eq!(
            keys,
            [
                "cable[1].anchor_m[2]",
                "cable[2].anchor_m[2]",
                "cable[3].anchor_m[2]"
            ]
        );
        let v = Variable::parse("controller.kp,controller.ki=1:50").unwrap();
        assert_eq!(v.keys.len(), 2);
        assert_eq!(v.keys[1].element, None);
    }

    #[test]
    fn bad_input_is_refused_before_any_evaluation_naming_the_key() {
        let e = Variable::parse("controller.kp=300:10")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "--vary `controller.kp=300:10`: LO must be < HI, got 300 >= 10"
        );
        let e = problem(&["controller.kpp=1:2"], "max_position_error_m", &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("controller.kpp"), "{e}");
        let e = problem(&["model.formulation=1:2"], "max_position_error_m", &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("model.formulation is not a numeric key"), "{e}");
        let e = problem(&["controller.kp=1:2"], "max_position_eror_m", &[])
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("--minimize `max_position_eror_m`: unknown metric"),
            "{e}"
        );
        let e = problem(
            &["controller.kp=1:2"],
            "max_position_error_m",
            &["peak_current<=3"],
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("--constraint `peak_current<=3`: unknown metric"),
            "{e}"
        );
        let e = problem(&["trajectory.start_m[3]=0:1"], "max_position_error_m", &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("element 3 is out of range"), "{e}");
    }

    #[test]
    fn element_keys_set_one_coordinate_and_integers_round() {
        let p = problem_on(
            short_camera4(),
            &["cable[1..4].anchor_m[2]=-0.1:0.0", "winch.layers=2:20"],
            "reference_cost_n2",
            &[],
        )
        .unwrap();
        assert!(p.variables[1].integer && !p.variables[0].integer);
        let sc = p
            .scenario_at(&[-0.05, p.variables[1].at_unit(0.52)])
            .unwrap();
        let t = sc.to_toml_string();
        let base = p.base.to_toml_string();
        assert_ne!(t, base);
        for i in 1..=4 {
            match current_value(&sc, &format!("cable[{i}].anchor_m")) {
                Some(toml::Value::Array(a)) => assert_eq!(a[2].as_float(), Some(-0.05)),
                other => panic!("{other:?}"),
            }
        }
        assert_eq!(
            current_value(&sc, "winch.layers").and_then(|v| v.as_integer()),
            Some(11)
        );
    }

    #[test]
    fn a_6dof_platform_is_optimised_through_the_one_loop() {
        let mut base = Scenario::preset("ipanema1").unwrap().0;
        for (k, v) in [
            ("simulation.duration_s", "0.5"),
            ("verdict.stopped_mid_path", "warn"),
            ("controller.kind", "pid"),
        ] {
            base.set(k, v).unwrap();
        }
        let p = problem_on(
            base.clone(),
            &["controller.kp=100:2000"],
            "max_position_error_m",
            &[],
        )
        .unwrap();
        let soft = evaluate(&p, 0, &[100.0]);
        let stiff = evaluate(&p, 1, &[2000.0]);
        assert!(soft.error.is_none() && stiff.error.is_none(), "{soft:?}");
        // The stiffer PID follows the platform's path more closely.
        assert!(stiff.objective.unwrap() < soft.objective.unwrap());
        // The robot metric of a platform: its wrench-feasible volume.
        let p = problem_on(
            base,
            &["controller.kp=100:2000"],
            "workspace_volume_m3",
            &[],
        )
        .unwrap();
        let v = evaluate(&p, 0, &[100.0]);
        let vol = v.metrics[Metric::WorkspaceVolume.index()].unwrap();
        assert!(vol > 0.0 && vol < 24.0, "{vol} m^3 of the 24 m^3 box");
    }

    #[test]
    fn infeasible_designs_rank_after_feasible_ones_and_are_never_best() {
        let p = problem(
            &["controller.kp=10:300"],
            "max_position_error_m",
            &["max_abs_voltage_v<=3"],
        )
        .unwrap();
        let good = evaluate(&p, 0, &[40.0]);
        let hot = evaluate(&p, 1, &[300.0]);
        let (vg, vh) = (
            good.metrics[Metric::MaxAbsVoltage.index()].unwrap(),
            hot.metrics[Metric::MaxAbsVoltage.index()].unwrap(),
        );
        // Precondition: the stiff gain tracks better but breaks the bound.
        assert!(vg <= 3.0 && vh > 3.0, "{vg} {vh}");
        assert!(hot.objective.unwrap() < good.objective.unwrap());
        assert!(good.feasible && !hot.feasible && hot.violation > 0.0);
        assert!(p.rank_key(&good) < p.rank_key(&hot));
        let h = vec![hot.clone(), good.clone()];
        assert_eq!(best_of(&p, &h).unwrap().index, 0);
    }

    #[test]
    fn metrics_without_a_simulation_do_not_run_one() {
        let mut p = problem_on(
            short_camera4(),
            &["cable[1..4].anchor_m[2]=-0.1:0.0"],
            "reference_cost_n2",
            &[],
        )
        .unwrap();
        p.verdict = None;
        assert!(!p.needs_simulation());
        let e = evaluate(&p, 0, &[0.0]);
        assert!(e.verdict.is_none() && e.metrics[Metric::MaxPositionError.index()].is_none());
        let cost = e.metrics[Metric::ReferenceCost.index()].unwrap();
        // The camera hangs from 4 cables: the columns of A^T are unit
        // vectors, so |w| <= sum T_i <= sqrt(4 sum T_i^2), and each of the
        // 31 samples (0.3 s every 0.01 s) adds at least |w|^2 / 4, with
        // |w| >= m (g - |pddot|) near m g on the slow ramp.
        let w = 0.5 * 9.81;
        assert!(cost >= 31.0 * w * w / 4.0 * 0.95, "{cost}");
        // Lower anchors pull more sideways: the cost grows.
        let low = evaluate(&p, 1, &[-0.1]);
        assert!(low.metrics[Metric::ReferenceCost.index()].unwrap() > cost);
    }

    #[test]
    fn records_read_back_bit_for_bit() {
        let p = problem(
            &["controller.kp=20:200"],
            "max_position_error_m + 0.01*energy_j",
            &[],
        )
        .unwrap();
        let e = evaluate(&p, 3, &[77.123456789]);
        assert!(e.metrics[Metric::Energy.index()].is_some_and(|j| j > 0.0));
        let mut back = Evaluation::from_record(&e.to_record()).unwrap();
        p.judge(&mut back);
        assert_eq!(back, e);
    }

    #[test]
    fn the_search_is_the_same_replayed_and_at_any_thread_count() {
        let p = problem(
            &["controller.kp=20:200", "controller.kd=0.1:3"],
            "max_position_error_m",
            &[],
        )
        .unwrap();
        let s = Settings {
            seed: 5,
            budget: 14,
            lambda: Some(4),
        };
        let go = |threads: usize, replay: &[Evaluation], budget: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let s = Settings { budget, ..s };
            pool.install(|| {
                run(
                    &p,
                    &s,
                    replay,
                    &|| false,
                    &mut |b| evaluate_batch(&p, b),
                    &mut |_| true,
                )
                .unwrap()
            })
        };
        let one = go(1, &[], 14);
        let two = go(2, &[], 14);
        assert_eq!(one.history, two.history);
        assert_eq!(one.history.len(), 14);
        // Killed after 7 evaluations, resumed with the full budget.
        let part = go(1, &[], 7);
        let resumed = go(2, &part.history, 14);
        assert_eq!(resumed.replayed, 7);
        assert_eq!(resumed.history, one.history);
        let best = one.best(&p).unwrap();
        assert!(best.objective.unwrap() <= one.history[0].objective.unwrap());
        // A remote executor returns records, not judged evaluations: the
        // history is the same.
        let remote = run(
            &p,
            &s,
            &[],
            &|| false,
            &mut |b| {
                evaluate_batch(&p, b)
                    .iter()
                    .map(|e| Evaluation::from_record(&e.to_record()).unwrap())
                    .collect()
            },
            &mut |_| true,
        )
        .unwrap();
        assert_eq!(remote.history, one.history);
        // Another seed does not replay.
        let other = Settings { seed: 6, ..s };
        let e = run(
            &p,
            &other,
            &part.history,
            &|| false,
            &mut |b| evaluate_batch(&p, b),
            &mut |_| true,
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("another problem, seed or version"),
            "{e}"
        );
    }
}
