//! What a run found, in numbers: the [`Summary`] (`summary.json`) and its
//! intervals, judged into findings.

use super::*;
use crate::integrate::Stats;
use crate::winch::Region;
use serde::Serialize;

/// A closed time interval `[t_start, t_end]` \[s\] in which cable `cable`
/// (1-based) had a negative tension (rigid) or was slack (elastic).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TensionInterval {
    /// Cable number (1-based).
    pub cable: usize,
    /// Start \[s\].
    pub t_start_s: f64,
    /// End \[s\].
    pub t_end_s: f64,
    /// Smallest tension in the interval \[N\].
    pub min_tension_n: f64,
}

/// A closed interval `[t_start, t_end]` \[s\] of output samples in which
/// motor `motor` sat on the controller's voltage clamp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SaturationInterval {
    /// Motor number (1-based).
    pub motor: usize,
    /// First clamped sample \[s\].
    pub t_start_s: f64,
    /// Last clamped sample \[s\].
    pub t_end_s: f64,
}

/// One region change of a winch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RegionSwitch {
    /// Time \[s\] (located as an integration event).
    pub t_s: f64,
    /// The region entered.
    pub region: Region,
    /// Arc entered.
    pub arc: usize,
    /// Moment arm `R` at the switch \[m\].
    pub r_m: f64,
}

/// A change of cable layer within one region: a standard multi-layer drum's
/// step from one layer to the next, where `R` jumps by one cable diameter
/// (on the two-cylinder winch every arc change is a region switch instead).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LayerChange {
    /// Time \[s\] (located as an integration event).
    pub t_s: f64,
    /// Arc (layer) entered.
    pub arc: usize,
    /// Moment arm `R` just before the change \[m\].
    pub r_before_m: f64,
    /// Moment arm `R` just after the change \[m\].
    pub r_m: f64,
}

/// An interval in which a winch's reference cannot be followed: the target
/// cable length lies inside a jump of the taken-up length `w + lw`, so no
/// winch angle gives it. This happens on a standard multi-layer drum under
/// the paper's accounting `w = theta R`: `R` jumps by one cable diameter at
/// each layer change, so `w` jumps by `theta dc` (about 15 mm at 19 rad).
/// Over the interval the reference angle holds at the junction, with zero
/// rate, until the target leaves the jump. Intervals are resolved to the
/// output samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReferenceGap {
    /// Winch number (1-based).
    pub winch: usize,
    /// First sample in the jump \[s\].
    pub t_start_s: f64,
    /// Last sample in the jump \[s\].
    pub t_end_s: f64,
    /// The junction angle the reference holds at \[rad\].
    pub theta_rad: f64,
}

/// The region timeline of one winch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegionTimeline {
    /// Winch number (1-based).
    pub winch: usize,
    /// Region at t = 0.
    pub initial_region: Region,
    /// `R` at t = 0 \[m\].
    pub initial_r_m: f64,
    /// Switches in time order.
    pub switches: Vec<RegionSwitch>,
    /// Layer changes within a region, in time order.
    pub layer_changes: Vec<LayerChange>,
}

/// A singularity of the literal torque map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Singularity {
    /// Time \[s\].
    pub t_s: f64,
    /// Condition number.
    pub cond: f64,
}

/// A pair's closest approach.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Clearance {
    /// The two things ([`crate::interference::Pair`]: cables `a` and `b`,
    /// a cable and the platform, a cable and an obstacle).
    pub pair: crate::interference::Pair,
    /// Their distance \[m\] (0 for a cable through the platform).
    pub distance_m: f64,
    /// When \[s\].
    pub t_s: f64,
}

/// An interval of the summary's points in which one pair was in contact
/// (at or below `interference.clearance_m`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactInterval {
    /// The pair in contact.
    pub pair: crate::interference::Pair,
    /// First point in contact \[s\] (at the resolution of the summary's
    /// points: output samples and step ends, no bisection).
    pub t_start_s: f64,
    /// Last point in contact \[s\].
    pub t_end_s: f64,
    /// The smallest distance in the interval \[m\].
    pub min_distance_m: f64,
}

/// The interference of the cables along the simulated motion: the
/// straight cables at the simulated poses (not the reference's), checked at
/// the summary's points ([`crate::interference::at_pose`]).
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct InterferenceSummary {
    /// The contact distance \[m\] (`interference.clearance_m`).
    pub clearance_m: f64,
    /// Points checked (output samples and step ends).
    pub points: usize,
    /// The smallest clearance over the run, with its pair and time (`None`
    /// when no two things can be compared: cables that all meet at one
    /// carrier point, and no obstacle).
    pub min_clearance: Option<Clearance>,
    /// Every contact, in time order.
    pub contacts: Vec<ContactInterval>,
}

impl InterferenceSummary {
    /// The finding kind of a contact of `pair`.
    pub fn kind(pair: &crate::interference::Pair) -> FindingKind {
        match pair {
            crate::interference::Pair::CableCable { .. } => FindingKind::CableCableContact,
            crate::interference::Pair::CablePlatform { .. } => FindingKind::CablePlatformContact,
            crate::interference::Pair::CableObstacle { .. } => FindingKind::CableObstacleContact,
        }
    }
}

/// The cables of `pair`, 1-based.
fn pair_cables(pair: &crate::interference::Pair) -> Vec<usize> {
    match pair {
        crate::interference::Pair::CableCable { a, b } => vec![*a, *b],
        crate::interference::Pair::CablePlatform { cable }
        | crate::interference::Pair::CableObstacle { cable, .. } => vec![*cable],
    }
}

/// What a run found, in numbers. Serialized to `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// The overall verdict (see [`Verdict`]).
    pub verdict: Verdict,
    /// Why the verdict is not `ok`: the findings that warn or fail, one
    /// per entry, in words after their severity (`fail: tracking lost:
    /// ...`; empty for `ok`).
    pub verdict_reasons: Vec<String>,
    /// Every finding of the run (also those whose severity is `ignore`),
    /// with its kind, severity, cables, intervals and worst value.
    pub findings: Vec<Finding>,
    /// The severities the findings were judged with (`[verdict]`).
    pub severities: Severities,
    /// Formulation name.
    pub formulation: &'static str,
    /// Cable model name.
    pub cable: &'static str,
    /// Plant name (`winch-angles`, `carrier` or `elastic`).
    pub plant: &'static str,
    /// Number of cables.
    pub n_cables: usize,
    /// Whether the run reached `t_end`.
    pub completed: bool,
    /// The error that stopped the run, if any.
    pub error: Option<String>,
    /// Time reached \[s\].
    pub t_reached_s: f64,
    /// When the reference motion ends \[s\] (the trajectory's duration).
    pub motion_end_s: f64,
    /// Whether the run ended before the motion did (`simulation.duration_s`
    /// shorter than the trajectory): the carrier was stopped mid-path.
    pub stopped_mid_path: bool,
    /// Largest `|p_ref - p|` (Euclidean) \[m\]. Like every extreme of the
    /// summary, taken at the output samples and at the end of each
    /// accepted integration step that holds no output sample, so that a
    /// coarse output interval hides nothing the integrator resolved.
    pub max_position_error_m: f64,
    /// Largest `|p_ref - p|` per axis \[m\].
    pub max_position_error_xyz_m: [f64; 3],
    /// The motion pattern, `3T` (point mass) or `3R3T` (6-DOF platform).
    pub pattern: &'static str,
    /// Largest orientation error, the angle of `R_ref R^T` \[rad\]
    /// (platforms only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_orientation_error_rad: Option<f64>,
    /// The orientation tracking limit \[rad\] (platforms only,
    /// `simulation.tracking_limit_rad`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracking_limit_rad: Option<f64>,
    /// Largest `|theta_ref - theta|` per winch \[rad\] (at the output
    /// samples, and at the step ends too where the angles are states and
    /// the control continuous).
    pub max_theta_error_rad: Vec<f64>,
    /// The tracking limit \[m\] (`simulation.tracking_limit_m`).
    pub tracking_limit_m: f64,
    /// Whether `|p_ref - p|` exceeded the tracking limit.
    pub tracking_lost: bool,
    /// When `|p_ref - p|` first exceeded the tracking limit \[s\].
    pub tracking_lost_at_s: Option<f64>,
    /// Largest `|u|` per motor \[V\].
    pub max_abs_voltage_v: Vec<f64>,
    /// Rated voltage \[V\].
    pub rated_voltage_v: f64,
    /// `rated - max |u|` over all motors \[V\]; negative means the rating was
    /// exceeded (the controller clamps at its own limit).
    pub voltage_margin_v: f64,
    /// Time each motor spent on the controller's voltage clamp \[s\]
    /// (resolved to the output samples).
    pub time_saturated_s: Vec<f64>,
    /// The intervals of clamping, by motor and time.
    pub saturation_intervals: Vec<SaturationInterval>,
    /// Largest `|i|` per motor \[A\].
    pub max_abs_current_a: Vec<f64>,
    /// Peak current rating per motor \[A\] (`motor.rated_current_a`).
    pub rated_current_a: Vec<f64>,
    /// Intervals with `|i|` above the peak current rating (worst: `|i|`
    /// \[A\]).
    pub current_intervals: Vec<LimitInterval>,
    /// RMS current per motor over the run \[A\] (trapezoidal rule over
    /// the summary's points).
    pub rms_current_a: Vec<f64>,
    /// Continuous current rating per motor \[A\]
    /// (`motor.rated_continuous_current_a`).
    pub rated_continuous_current_a: Vec<f64>,
    /// Largest motor speed `N |thetadot|` per motor [rad/s].
    pub max_motor_speed_rad_per_s: Vec<f64>,
    /// Speed rating per motor [rad/s] (`motor.rated_speed_rad_per_s`).
    pub rated_speed_rad_per_s: Vec<f64>,
    /// Intervals with the motor speed above its rating (worst: [rad/s]).
    pub speed_intervals: Vec<LimitInterval>,
    /// Smallest tension per cable \[N\].
    pub min_tension_n: Vec<f64>,
    /// Intervals of negative tension (rigid) or slack cable (elastic).
    pub tension_intervals: Vec<TensionInterval>,
    /// Total time in which any cable had a negative tension or was slack \[s\].
    pub time_negative_or_slack_s: f64,
    /// Largest tension per cable \[N\].
    pub max_tension_n: Vec<f64>,
    /// Tension limits `[min, max]` per cable \[N\] (`tension.min_n`,
    /// `tension.max_n`, per-cable overrides).
    pub tension_limits_n: Vec<[f64; 2]>,
    /// Intervals with a tension below the cable's minimum (with a minimum
    /// of 0: negative for rigid cables, slack for elastic ones; worst: the
    /// smallest tension \[N\]).
    pub tension_below_min_intervals: Vec<LimitInterval>,
    /// Intervals with a tension above the cable's maximum (worst: the
    /// largest tension \[N\]).
    pub tension_above_max_intervals: Vec<LimitInterval>,
    /// Intervals with `|p_ref - p|` above the tracking limit (cable 0;
    /// worst \[m\]).
    pub tracking_intervals: Vec<LimitInterval>,
    /// Intervals in which a reference cable length lies in a jump of the
    /// taken-up length (see [`ReferenceGap`]); empty unless a drum's `R`
    /// jumps under the paper's accounting.
    pub reference_gaps: Vec<ReferenceGap>,
    /// Region timeline per winch.
    pub regions: Vec<RegionTimeline>,
    /// Number of region switches over all winches.
    pub region_switches: usize,
    /// Number of layer changes within a region over all winches (standard
    /// multi-layer drums; 0 for two-cylinder winches).
    pub layer_changes: usize,
    /// The literal map's singularity, if one stopped the run.
    pub singularity: Option<Singularity>,
    /// Largest condition number of the torque map met (1 for virtual work).
    pub max_torque_map_cond: f64,
    /// Largest cable-length bookkeeping residual `|rho + w + lw - L|` over
    /// the samples \[m\] (rigid cables; for elastic cables, the largest stretch).
    pub max_constraint_residual_m: f64,
    /// Interference of the cables (with each other, the platform and the
    /// obstacles) at the simulated poses.
    pub interference: InterferenceSummary,
    /// Integrator work counters, up to where the run ended or stopped.
    pub stats: Stats,
}

/// Ratings as written in a scenario: `5` when all motors share it, else
/// `5, 5, 2.5`.
pub(super) fn ratings(v: &[f64]) -> String {
    match v.split_first() {
        Some((first, rest)) if rest.iter().all(|x| x == first) => format!("{first}"),
        _ => list(v, |x| format!("{x}")),
    }
}

/// `a, b, c` of the values formatted by `f`.
pub(super) fn list(v: &[f64], f: impl Fn(f64) -> String) -> String {
    v.iter().map(|x| f(*x)).collect::<Vec<_>>().join(", ")
}

impl Summary {
    /// What exceeded its tracking limit, from when (`t` \[s\]), with the
    /// largest errors: the position, the orientation (platforms), or both.
    pub(super) fn tracking_lost_text(&self, t: f64) -> String {
        let mut what = Vec::new();
        if self.max_position_error_m > self.tracking_limit_m {
            what.push(format!(
                "|p_ref - p| exceeds the {:.4} mm limit (simulation.tracking_limit_m), max {:.4} mm",
                self.tracking_limit_m * 1e3,
                self.max_position_error_m * 1e3
            ));
        }
        if let (Some(e), Some(limit)) = (self.max_orientation_error_rad, self.tracking_limit_rad) {
            if e > limit {
                what.push(format!(
                    "the orientation error (the angle of R_ref R^T) exceeds the {:.4} mrad limit (simulation.tracking_limit_rad), max {:.4} mrad",
                    limit * 1e3,
                    e * 1e3
                ));
            }
        }
        format!("{} from t = {t:.4} s", what.join(" and "))
    }

    /// The findings, the verdict and its reasons, from the numbers of this
    /// summary and its [`Summary::severities`]. Run by [`run_observed`];
    /// call it again after changing a number or a severity.
    pub fn judge(&mut self) {
        let mut findings = Vec::new();
        let mut add = |kind: FindingKind,
                       cables: Vec<usize>,
                       intervals: Vec<LimitInterval>,
                       worst: Option<f64>,
                       limit: Option<f64>,
                       unit: &'static str,
                       reason: String| {
            findings.push(Finding {
                kind,
                severity: self.severities.of(kind),
                cables,
                intervals,
                worst,
                limit,
                unit,
                reason,
            });
        };
        let of_cable = |ivs: &[LimitInterval], c: usize| -> Vec<LimitInterval> {
            ivs.iter().filter(|iv| iv.cable == c).copied().collect()
        };
        let span =
            |ivs: &[LimitInterval]| -> f64 { ivs.iter().map(|iv| iv.t_end_s - iv.t_start_s).sum() };
        let count = |k: usize| if k == 1 { "" } else { "s" };
        if let Some(e) = &self.error {
            add(
                FindingKind::NumericalFailure,
                Vec::new(),
                Vec::new(),
                None,
                None,
                "s",
                format!("stopped at t = {:.4} s: {e}", self.t_reached_s),
            );
        }
        if self.stopped_mid_path {
            add(
                FindingKind::StoppedMidPath,
                Vec::new(),
                Vec::new(),
                Some(self.t_reached_s),
                Some(self.motion_end_s),
                "s",
                format!(
                    "the run ends at t = {:.3} s, before the reference motion ends at {:.3} s",
                    self.t_reached_s, self.motion_end_s
                ),
            );
        }
        for (i, t) in self.time_saturated_s.iter().enumerate() {
            if *t > 0.0 {
                let ivs: Vec<LimitInterval> = self
                    .saturation_intervals
                    .iter()
                    .filter(|iv| iv.motor == i + 1)
                    .map(|iv| LimitInterval {
                        cable: iv.motor,
                        t_start_s: iv.t_start_s,
                        t_end_s: iv.t_end_s,
                        worst: self.max_abs_voltage_v[i],
                    })
                    .collect();
                add(
                    FindingKind::VoltageClamp,
                    vec![i + 1],
                    ivs,
                    Some(*t),
                    None,
                    "s",
                    format!("motor {} on the voltage clamp for {t:.3} s", i + 1),
                );
            }
        }
        if self.voltage_margin_v < 0.0 {
            let motors: Vec<usize> = (0..self.max_abs_voltage_v.len())
                .filter(|&i| self.max_abs_voltage_v[i] > self.rated_voltage_v)
                .map(|i| i + 1)
                .collect();
            add(
                FindingKind::VoltageRating,
                motors,
                Vec::new(),
                Some(self.rated_voltage_v - self.voltage_margin_v),
                Some(self.rated_voltage_v),
                "V",
                format!(
                    "the voltage exceeds the {} V rating by {:.3} V",
                    self.rated_voltage_v, -self.voltage_margin_v
                ),
            );
        }
        for (k, (i, rated)) in self
            .max_abs_current_a
            .iter()
            .zip(&self.rated_current_a)
            .enumerate()
        {
            if i > rated {
                add(
                    FindingKind::PeakCurrent,
                    vec![k + 1],
                    of_cable(&self.current_intervals, k + 1),
                    Some(*i),
                    Some(*rated),
                    "A",
                    format!(
                        "motor {}: peak current {i:.3} A exceeds its {rated} A rating (motor.rated_current_a)",
                        k + 1
                    ),
                );
            }
        }
        for (k, (i, rated)) in self
            .rms_current_a
            .iter()
            .zip(&self.rated_continuous_current_a)
            .enumerate()
        {
            if i > rated {
                add(
                    FindingKind::RmsCurrent,
                    vec![k + 1],
                    Vec::new(),
                    Some(*i),
                    Some(*rated),
                    "A",
                    format!(
                        "motor {}: RMS current {i:.3} A over the run exceeds its {rated} A continuous rating (motor.rated_continuous_current_a)",
                        k + 1
                    ),
                );
            }
        }
        for (k, (w, rated)) in self
            .max_motor_speed_rad_per_s
            .iter()
            .zip(&self.rated_speed_rad_per_s)
            .enumerate()
        {
            if w > rated {
                let ivs = of_cable(&self.speed_intervals, k + 1);
                let first = ivs.first().map_or(0.0, |iv| iv.t_start_s);
                add(
                    FindingKind::Speed,
                    vec![k + 1],
                    ivs.clone(),
                    Some(*w),
                    Some(*rated),
                    "rad/s",
                    format!(
                        "motor {}: speed {w:.1} rad/s exceeds its {rated} rad/s rating (motor.rated_speed_rad_per_s) for {:.3} s from t = {first:.3} s",
                        k + 1,
                        span(&ivs)
                    ),
                );
            }
        }
        if let Some(t) = self.tracking_lost_at_s {
            add(
                FindingKind::TrackingLost,
                Vec::new(),
                self.tracking_intervals.clone(),
                Some(self.max_position_error_m),
                Some(self.tracking_limit_m),
                "m",
                format!("tracking lost: {}", self.tracking_lost_text(t)),
            );
        }
        let elastic = self.cable == "elastic";
        for c in 1..=self.n_cables {
            let [lo, hi] = self
                .tension_limits_n
                .get(c - 1)
                .copied()
                .unwrap_or([0.0, f64::INFINITY]);
            let ivs = of_cable(&self.tension_below_min_intervals, c);
            if let Some(first) = ivs.first() {
                let worst = ivs.iter().map(|iv| iv.worst).fold(f64::INFINITY, f64::min);
                let what = if lo > 0.0 {
                    format!("tension below its {lo} N minimum (tension.min_n)")
                } else if elastic {
                    "slack".to_string()
                } else {
                    "negative tension (the rigid model lets it push)".to_string()
                };
                let reason = format!(
                    "cable {c}: {what} for {:.3} s in {} interval{} (first from t = {:.3} s, min {worst:.4} N)",
                    span(&ivs),
                    ivs.len(),
                    count(ivs.len()),
                    first.t_start_s,
                );
                add(
                    FindingKind::TensionBelowMin,
                    vec![c],
                    ivs,
                    Some(worst),
                    Some(lo),
                    "N",
                    reason,
                );
            }
            let ivs = of_cable(&self.tension_above_max_intervals, c);
            if let Some(first) = ivs.first() {
                let worst = ivs
                    .iter()
                    .map(|iv| iv.worst)
                    .fold(f64::NEG_INFINITY, f64::max);
                let reason = format!(
                    "cable {c}: tension above its {hi} N maximum (tension.max_n) for {:.3} s in {} interval{} (first from t = {:.3} s, max {worst:.4} N)",
                    span(&ivs),
                    ivs.len(),
                    count(ivs.len()),
                    first.t_start_s,
                );
                add(
                    FindingKind::TensionAboveMax,
                    vec![c],
                    ivs,
                    Some(worst),
                    Some(hi),
                    "N",
                    reason,
                );
            }
        }
        for g in &self.reference_gaps {
            add(
                FindingKind::ReferenceGap,
                vec![g.winch],
                vec![LimitInterval {
                    cable: g.winch,
                    t_start_s: g.t_start_s,
                    t_end_s: g.t_end_s,
                    worst: g.theta_rad,
                }],
                None,
                None,
                "rad",
                format!(
                    "winch {}: the reference holds at a layer junction from t = {:.3} s to {:.3} s",
                    g.winch, g.t_start_s, g.t_end_s
                ),
            );
        }
        // One finding per pair that touched, with its intervals.
        let mut pairs: Vec<&crate::interference::Pair> = Vec::new();
        for c in &self.interference.contacts {
            if !pairs.contains(&&c.pair) {
                pairs.push(&c.pair);
            }
        }
        for pair in pairs {
            let ivs: Vec<&ContactInterval> = self
                .interference
                .contacts
                .iter()
                .filter(|c| &c.pair == pair)
                .collect();
            let cables = pair_cables(pair);
            let worst = ivs
                .iter()
                .map(|c| c.min_distance_m)
                .fold(f64::INFINITY, f64::min);
            let first = ivs[0];
            let last = ivs[ivs.len() - 1];
            let clearance = self.interference.clearance_m;
            let what = match pair {
                crate::interference::Pair::CablePlatform { cable } => {
                    format!("cable {cable} passes through the platform's hull")
                }
                other => {
                    format!("{other} touch (distance <= {clearance} m, interference.clearance_m)")
                }
            };
            let reason = format!(
                "{what}: first contact at t = {:.4} s, last at t = {:.4} s, in {} interval{}, min distance {:.4} mm",
                first.t_start_s,
                last.t_end_s,
                ivs.len(),
                count(ivs.len()),
                worst * 1e3
            );
            add(
                InterferenceSummary::kind(pair),
                cables.clone(),
                ivs.iter()
                    .map(|c| LimitInterval {
                        cable: cables[0],
                        t_start_s: c.t_start_s,
                        t_end_s: c.t_end_s,
                        worst: c.min_distance_m,
                    })
                    .collect(),
                Some(worst),
                Some(clearance),
                "m",
                reason,
            );
        }
        let worst = findings
            .iter()
            .map(|f| f.severity)
            .max()
            .unwrap_or(Severity::Ignore);
        self.verdict = match worst {
            Severity::Fail => Verdict::Failed,
            Severity::Warn => Verdict::Warnings,
            Severity::Ignore => Verdict::Ok,
        };
        self.verdict_reasons = findings
            .iter()
            .filter(|f| f.severity != Severity::Ignore)
            .map(|f| format!("{}: {}", f.severity.as_str(), f.reason))
            .collect();
        self.findings = findings;
    }

    /// `FAIL`, `WARN` or `IGNORE`: the severity of a finding of `kind`.
    pub(super) fn severity_word(&self, kind: FindingKind) -> String {
        self.findings
            .iter()
            .find(|x| x.kind == kind)
            .map_or(self.severities.of(kind), |x| x.severity)
            .as_str()
            .to_uppercase()
    }

    /// `, 4 cables in carrier coordinates` and the like; empty for the
    /// paper's 3-cable winch-angle plant, whose first line stays as it was.
    pub(super) fn plant_note(&self) -> String {
        match self.plant {
            "winch-angles" | "elastic" if self.n_cables == 3 => String::new(),
            "elastic" => format!(", {} cables", self.n_cables),
            p => format!(", {} cables, rigid state {p}", self.n_cables),
        }
    }
}

impl std::fmt::Display for Summary {
    /// The summary in words, one finding per line.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mm = |x: f64| x * 1e3;
        match &self.error {
            None => writeln!(
                f,
                "run: completed to t = {:.3} s (formulation {}, {} cables{})",
                self.t_reached_s,
                self.formulation,
                self.cable,
                self.plant_note()
            )?,
            Some(e) => writeln!(
                f,
                "run: STOPPED at t = {:.4} s (formulation {}, {} cables{}): {e}",
                self.t_reached_s,
                self.formulation,
                self.cable,
                self.plant_note()
            )?,
        }
        if self.stopped_mid_path && self.error.is_none() {
            writeln!(
                f,
                "  {}: the run ends at t = {:.3} s, before the reference motion ends at {:.3} s: the carrier stops mid-path (raise simulation.duration_s)",
                self.severity_word(FindingKind::StoppedMidPath),
                self.t_reached_s,
                self.motion_end_s
            )?;
        }
        let [ex, ey, ez] = self.max_position_error_xyz_m.map(mm);
        writeln!(
            f,
            "tracking: max |p_ref - p| = {:.4} mm (x {ex:.4}, y {ey:.4}, z {ez:.4} mm); max |theta_ref - theta| = {} rad",
            mm(self.max_position_error_m),
            list(&self.max_theta_error_rad, |v| format!("{v:.3e}"))
        )?;
        if let (Some(e), Some(limit)) = (self.max_orientation_error_rad, self.tracking_limit_rad) {
            writeln!(
                f,
                "orientation: max angle of R_ref R^T = {:.4} mrad (limit {:.4} mrad, simulation.tracking_limit_rad)",
                e * 1e3,
                limit * 1e3
            )?;
        }
        if let Some(t) = self.tracking_lost_at_s {
            writeln!(
                f,
                "  {}: tracking lost: {}",
                self.severity_word(FindingKind::TrackingLost),
                self.tracking_lost_text(t)
            )?;
        }
        let umax = self.max_abs_voltage_v.iter().copied().fold(0.0, f64::max);
        let clamped: f64 = self.time_saturated_s.iter().sum();
        let verdict = if clamped > 0.0 {
            "CLAMPED"
        } else if umax <= self.rated_voltage_v {
            "within"
        } else {
            "EXCEEDED"
        };
        writeln!(
            f,
            "voltage: max |u| = {} V against the {} V rating ({verdict}, margin {:.3} V)",
            list(&self.max_abs_voltage_v, |v| format!("{v:.3}")),
            self.rated_voltage_v,
            self.voltage_margin_v
        )?;
        if clamped > 0.0 {
            for (i, t) in self
                .time_saturated_s
                .iter()
                .enumerate()
                .filter(|(_, t)| **t > 0.0)
            {
                let ivs: Vec<String> = self
                    .saturation_intervals
                    .iter()
                    .filter(|iv| iv.motor == i + 1)
                    .take(3)
                    .map(|iv| format!("{:.3}-{:.3} s", iv.t_start_s, iv.t_end_s))
                    .collect();
                writeln!(
                    f,
                    "  motor {}: on the voltage clamp for {t:.3} s ({}{})",
                    i + 1,
                    ivs.join(", "),
                    if self
                        .saturation_intervals
                        .iter()
                        .filter(|iv| iv.motor == i + 1)
                        .count()
                        > 3
                    {
                        ", ..."
                    } else {
                        ""
                    }
                )?;
            }
        }
        let imax_over = self
            .max_abs_current_a
            .iter()
            .zip(&self.rated_current_a)
            .any(|(i, r)| i > r);
        let rms_over = self
            .rms_current_a
            .iter()
            .zip(&self.rated_continuous_current_a)
            .any(|(i, r)| i > r);
        writeln!(
            f,
            "current: max |i| = {} A against the {} A rating ({}); RMS {} A against the {} A continuous rating ({})",
            list(&self.max_abs_current_a, |v| format!("{v:.3}")),
            ratings(&self.rated_current_a),
            if imax_over { "EXCEEDED" } else { "within" },
            list(&self.rms_current_a, |v| format!("{v:.3}")),
            ratings(&self.rated_continuous_current_a),
            if rms_over { "EXCEEDED" } else { "within" }
        )?;
        let speed_over = self
            .max_motor_speed_rad_per_s
            .iter()
            .zip(&self.rated_speed_rad_per_s)
            .any(|(w, r)| w > r);
        writeln!(
            f,
            "speed: max N |thetadot| = {} rad/s against the {} rad/s rating ({})",
            list(&self.max_motor_speed_rad_per_s, |v| format!("{v:.1}")),
            ratings(&self.rated_speed_rad_per_s),
            if speed_over { "EXCEEDED" } else { "within" }
        )?;
        writeln!(
            f,
            "tensions: min T = {} N, max T = {} N, limits {} N",
            list(&self.min_tension_n, |v| format!("{v:.4}")),
            list(&self.max_tension_n, |v| format!("{v:.4}")),
            match self.tension_limits_n.split_first() {
                Some((first, rest)) if rest.iter().all(|x| x == first) =>
                    format!("{} to {}", first[0], first[1]),
                _ => self
                    .tension_limits_n
                    .iter()
                    .map(|[lo, hi]| format!("{lo} to {hi}"))
                    .collect::<Vec<_>>()
                    .join(", "),
            }
        )?;
        for (name, ivs) in [
            ("below", &self.tension_below_min_intervals),
            ("above", &self.tension_above_max_intervals),
        ] {
            for iv in ivs.iter() {
                let [lo, hi] = self
                    .tension_limits_n
                    .get(iv.cable - 1)
                    .copied()
                    .unwrap_or([0.0, f64::INFINITY]);
                let limit = if name == "below" { lo } else { hi };
                // A minimum of 0 is the sign check listed below.
                if name == "below" && limit <= 0.0 {
                    continue;
                }
                writeln!(
                    f,
                    "  cable {}: tension {name} its {limit} N limit from t = {:.3} s to {:.3} s (worst {:.4} N)",
                    iv.cable, iv.t_start_s, iv.t_end_s, iv.worst
                )?;
            }
        }
        let what = if self.cable == "elastic" {
            "slack"
        } else {
            "negative tension (the rigid model lets the cable push)"
        };
        if self.tension_intervals.is_empty() {
            writeln!(f, "  no interval with {what}")?;
        }
        for iv in &self.tension_intervals {
            writeln!(
                f,
                "  cable {}: {what} from t = {:.3} s to {:.3} s (min {:.4} N)",
                iv.cable, iv.t_start_s, iv.t_end_s, iv.min_tension_n
            )?;
        }
        for g in &self.reference_gaps {
            writeln!(
                f,
                "winch {}: the reference cable length lies in the jump of w + lw at the layer change at theta = {:.4} rad from t = {:.3} s to {:.3} s; no angle reaches it, so the reference holds at the junction",
                g.winch, g.theta_rad, g.t_start_s, g.t_end_s
            )?;
        }
        for tl in &self.regions {
            write!(
                f,
                "winch {}: starts in {} at R = {:.4} m",
                tl.winch, tl.initial_region, tl.initial_r_m
            )?;
            for sw in &tl.switches {
                write!(
                    f,
                    "; {} at t = {:.3} s (R = {:.4} m)",
                    sw.region, sw.t_s, sw.r_m
                )?;
            }
            if let Some(first) = tl.layer_changes.first() {
                let n = tl.layer_changes.len();
                let step = tl
                    .layer_changes
                    .iter()
                    .map(|c| (c.r_m - c.r_before_m).abs())
                    .fold(0.0, f64::max);
                write!(
                    f,
                    "; {n} layer change{}, R jumping by up to {step:.4} m (first at t = {:.3} s, R {:.4} -> {:.4} m)",
                    if n == 1 { "" } else { "s" },
                    first.t_s,
                    first.r_before_m,
                    first.r_m
                )?;
            }
            writeln!(f)?;
        }
        if let Some(sg) = &self.singularity {
            writeln!(
                f,
                "singularity: the literal eq. (41) torque map is singular at t = {:.4} s (condition number {:.3e})",
                sg.t_s, sg.cond
            )?;
        }
        let inter = &self.interference;
        if let Some(m) = &inter.min_clearance {
            writeln!(
                f,
                "interference: smallest clearance {:.4} mm ({}) at t = {:.3} s, over {} points; {}",
                m.distance_m * 1e3,
                m.pair,
                m.t_s,
                inter.points,
                if inter.contacts.is_empty() {
                    "no contact".to_string()
                } else {
                    format!(
                        "{} contact interval{}",
                        inter.contacts.len(),
                        if inter.contacts.len() == 1 { "" } else { "s" }
                    )
                }
            )?;
        }
        for c in inter.contacts.iter().take(5) {
            writeln!(
                f,
                "  {}: {} in contact from t = {:.4} s to {:.4} s (min distance {:.4} mm)",
                self.severity_word(InterferenceSummary::kind(&c.pair)),
                c.pair,
                c.t_start_s,
                c.t_end_s,
                c.min_distance_m * 1e3
            )?;
        }
        if inter.contacts.len() > 5 {
            writeln!(
                f,
                "  ... {} more contact intervals",
                inter.contacts.len() - 5
            )?;
        }
        let st = &self.stats;
        writeln!(
            f,
            "integrator: {} rhs evaluations, {} accepted and {} rejected steps, {} events",
            st.rhs_evals, st.accepted, st.rejected, st.events
        )?;
        write!(f, "verdict: {}", self.verdict.as_str().to_uppercase())?;
        let ignored = self
            .findings
            .iter()
            .filter(|x| x.severity == Severity::Ignore)
            .count();
        match self.verdict_reasons.as_slice() {
            [] => {}
            [one] => write!(f, ": {one}")?,
            many => {
                write!(f, ", {} findings:", many.len())?;
                for r in many {
                    write!(f, "\n  - {r}")?;
                }
            }
        }
        if ignored > 0 {
            write!(
                f,
                "{}({ignored} finding{} ignored by [verdict])",
                if self.verdict_reasons.len() > 1 {
                    "\n  "
                } else {
                    " "
                },
                if ignored == 1 { "" } else { "s" }
            )?;
        }
        Ok(())
    }
}
