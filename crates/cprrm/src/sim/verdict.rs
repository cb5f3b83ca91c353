//! The verdict of a run: [`Finding`]s, their [`FindingKind`]s and
//! [`Severity`], as the scenario's `[verdict]` table sets them.

use serde::{Deserialize, Serialize};

/// The overall verdict of a run, from its [`Finding`]s and their
/// [`Severity`]: `failed` if any finding fails (by default a numerical
/// failure, a run stopped mid-path, lost tracking, cables touching each
/// other or an obstacle), `warnings` if any warns
/// (a clamped motor, a cable below its minimum tension, a current above its
/// rating, ...), else `ok`. The reasons are in [`Summary::verdict_reasons`](super::Summary::verdict_reasons).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Completed, with no finding against it.
    Ok,
    /// A finding warns (see the reasons).
    Warnings,
    /// A finding fails (see the reasons).
    Failed,
}

impl Verdict {
    /// `ok`, `warnings` or `failed`.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Ok => "ok",
            Verdict::Warnings => "warnings",
            Verdict::Failed => "failed",
        }
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What a finding of a run is about (`docs/model.md` section 14). Its
/// `[verdict]` key, and its name in `summary.json`, is the snake_case name
/// (`tension_below_min`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FindingKind {
    /// The run stopped on an error (a numerical failure, or a state the
    /// model cannot continue from). Default `fail`: nothing after it was
    /// computed, so no number of the run describes the motion.
    NumericalFailure,
    /// The run ended before the reference motion did. Default `fail`: the
    /// robot did not perform the motion asked of it, and the extremes miss
    /// the rest of the path.
    StoppedMidPath,
    /// `|p_ref - p|` exceeded `simulation.tracking_limit_m`. Default
    /// `fail`: the robot did not follow the path.
    TrackingLost,
    /// A cable's tension below its minimum (`tension.min_n`; with a minimum
    /// of 0, a rigid cable pushing or an elastic one slack). Default `warn`:
    /// the rigid model keeps the numbers computable, so the run says where
    /// a real cable would have gone slack, rather than hiding the rest.
    TensionBelowMin,
    /// A cable's tension above its maximum (`tension.max_n`). Default
    /// `warn`: a limit with a safety factor, which a design study probes.
    TensionAboveMax,
    /// A motor on the controller's voltage clamp. Default `warn`: the clamp
    /// is designed behaviour (the motor gives what it can); its effect on
    /// the motion is judged by `tracking_lost`.
    VoltageClamp,
    /// The voltage above the motor's `rated_voltage_v` (a clamp set above
    /// the rating). Default `warn`: short excursions are common practice.
    VoltageRating,
    /// Peak current above `motor.rated_current_a`. Default `warn`: a peak
    /// rating is a short-time one, and a drive limits its current.
    PeakCurrent,
    /// RMS current over the run above `motor.rated_continuous_current_a`.
    /// Default `warn`: the thermal limit depends on the duty cycle, of which
    /// one run is a sample.
    RmsCurrent,
    /// Motor speed `N |thetadot|` above `motor.rated_speed_rad_per_s`.
    /// Default `warn`: a rating with margin, not a breakage.
    Speed,
    /// A winch's reference held at a layer junction (a jump of `w + lw`).
    /// Default `warn`: the reference, not the robot, is unfollowable there.
    ReferenceGap,
    /// Two cables closer than `interference.clearance_m` at a simulated
    /// pose (the pair named). Default `fail`: crossed cables that touch
    /// rub, wear and change each other's length; the model, which lets them
    /// pass through each other, no longer describes the robot.
    CableCableContact,
    /// A cable through the convex hull of the platform's attachment points
    /// (3R3T). Default `warn`: the hull is the largest body the attachments
    /// can span; a real platform may be smaller (a frame, a cross), so the
    /// contact is likely but not certain.
    CablePlatformContact,
    /// A cable closer than `interference.clearance_m` to an `[[obstacle]]`.
    /// Default `fail`: the scenario declared the obstacle so that the
    /// cables keep clear of it.
    CableObstacleContact,
}

impl FindingKind {
    /// Every kind, in the order of the verdict's reasons.
    pub const ALL: [FindingKind; 14] = [
        FindingKind::NumericalFailure,
        FindingKind::StoppedMidPath,
        FindingKind::VoltageClamp,
        FindingKind::VoltageRating,
        FindingKind::PeakCurrent,
        FindingKind::RmsCurrent,
        FindingKind::Speed,
        FindingKind::TrackingLost,
        FindingKind::TensionBelowMin,
        FindingKind::TensionAboveMax,
        FindingKind::ReferenceGap,
        FindingKind::CableCableContact,
        FindingKind::CablePlatformContact,
        FindingKind::CableObstacleContact,
    ];

    /// The `[verdict]` key: `tension_below_min`, ...
    pub fn key(self) -> &'static str {
        match self {
            FindingKind::NumericalFailure => "numerical_failure",
            FindingKind::StoppedMidPath => "stopped_mid_path",
            FindingKind::TrackingLost => "tracking_lost",
            FindingKind::TensionBelowMin => "tension_below_min",
            FindingKind::TensionAboveMax => "tension_above_max",
            FindingKind::VoltageClamp => "voltage_clamp",
            FindingKind::VoltageRating => "voltage_rating",
            FindingKind::PeakCurrent => "peak_current",
            FindingKind::RmsCurrent => "rms_current",
            FindingKind::Speed => "speed",
            FindingKind::ReferenceGap => "reference_gap",
            FindingKind::CableCableContact => "cable_cable_contact",
            FindingKind::CablePlatformContact => "cable_platform_contact",
            FindingKind::CableObstacleContact => "cable_obstacle_contact",
        }
    }

    /// The default severity (documented on each kind).
    pub fn default_severity(self) -> Severity {
        match self {
            FindingKind::NumericalFailure
            | FindingKind::StoppedMidPath
            | FindingKind::TrackingLost
            | FindingKind::CableCableContact
            | FindingKind::CableObstacleContact => Severity::Fail,
            _ => Severity::Warn,
        }
    }
}

/// How much a finding counts: `ignore` (listed, but no reason), `warn` or
/// `fail`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// Listed among the findings; not a reason of the verdict.
    Ignore,
    /// Makes the verdict at least `warnings`.
    Warn,
    /// Makes the verdict `failed`.
    Fail,
}

impl Severity {
    /// `ignore`, `warn` or `fail`.
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Ignore => "ignore",
            Severity::Warn => "warn",
            Severity::Fail => "fail",
        }
    }
}

/// The severity of each finding kind: the scenario's `[verdict]` table
/// (every key optional, defaults in [`FindingKind::default_severity`]),
/// and `strict`, which makes every finding fail (`--strict`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Severities {
    /// [`FindingKind::NumericalFailure`] (default `fail`).
    pub numerical_failure: Severity,
    /// [`FindingKind::StoppedMidPath`] (default `fail`).
    pub stopped_mid_path: Severity,
    /// [`FindingKind::TrackingLost`] (default `fail`).
    pub tracking_lost: Severity,
    /// [`FindingKind::TensionBelowMin`] (default `warn`).
    pub tension_below_min: Severity,
    /// [`FindingKind::TensionAboveMax`] (default `warn`).
    pub tension_above_max: Severity,
    /// [`FindingKind::VoltageClamp`] (default `warn`).
    pub voltage_clamp: Severity,
    /// [`FindingKind::VoltageRating`] (default `warn`).
    pub voltage_rating: Severity,
    /// [`FindingKind::PeakCurrent`] (default `warn`).
    pub peak_current: Severity,
    /// [`FindingKind::RmsCurrent`] (default `warn`).
    pub rms_current: Severity,
    /// [`FindingKind::Speed`] (default `warn`).
    pub speed: Severity,
    /// [`FindingKind::ReferenceGap`] (default `warn`).
    pub reference_gap: Severity,
    /// [`FindingKind::CableCableContact`] (default `fail`).
    pub cable_cable_contact: Severity,
    /// [`FindingKind::CablePlatformContact`] (default `warn`).
    pub cable_platform_contact: Severity,
    /// [`FindingKind::CableObstacleContact`] (default `fail`).
    pub cable_obstacle_contact: Severity,
    /// Every finding fails, whatever its severity (default false;
    /// `--strict`).
    pub strict: bool,
}

impl Default for Severities {
    fn default() -> Self {
        let d = FindingKind::default_severity;
        Self {
            numerical_failure: d(FindingKind::NumericalFailure),
            stopped_mid_path: d(FindingKind::StoppedMidPath),
            tracking_lost: d(FindingKind::TrackingLost),
            tension_below_min: d(FindingKind::TensionBelowMin),
            tension_above_max: d(FindingKind::TensionAboveMax),
            voltage_clamp: d(FindingKind::VoltageClamp),
            voltage_rating: d(FindingKind::VoltageRating),
            peak_current: d(FindingKind::PeakCurrent),
            rms_current: d(FindingKind::RmsCurrent),
            speed: d(FindingKind::Speed),
            reference_gap: d(FindingKind::ReferenceGap),
            cable_cable_contact: d(FindingKind::CableCableContact),
            cable_platform_contact: d(FindingKind::CablePlatformContact),
            cable_obstacle_contact: d(FindingKind::CableObstacleContact),
            strict: false,
        }
    }
}

impl Severities {
    /// The severity a finding of `kind` gets (`fail` for all when strict).
    pub fn of(&self, kind: FindingKind) -> Severity {
        if self.strict {
            return Severity::Fail;
        }
        match kind {
            FindingKind::NumericalFailure => self.numerical_failure,
            FindingKind::StoppedMidPath => self.stopped_mid_path,
            FindingKind::TrackingLost => self.tracking_lost,
            FindingKind::TensionBelowMin => self.tension_below_min,
            FindingKind::TensionAboveMax => self.tension_above_max,
            FindingKind::VoltageClamp => self.voltage_clamp,
            FindingKind::VoltageRating => self.voltage_rating,
            FindingKind::PeakCurrent => self.peak_current,
            FindingKind::RmsCurrent => self.rms_current,
            FindingKind::Speed => self.speed,
            FindingKind::ReferenceGap => self.reference_gap,
            FindingKind::CableCableContact => self.cable_cable_contact,
            FindingKind::CablePlatformContact => self.cable_platform_contact,
            FindingKind::CableObstacleContact => self.cable_obstacle_contact,
        }
    }
}

/// A closed interval `[t_start, t_end]` \[s\] of the summary's points in
/// which one quantity of cable (or motor) `cable` was beyond its limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LimitInterval {
    /// Cable or motor number (1-based; 0 for the whole robot, as for the
    /// tracking error).
    pub cable: usize,
    /// First point beyond the limit \[s\].
    pub t_start_s: f64,
    /// Last point beyond the limit \[s\].
    pub t_end_s: f64,
    /// The worst value in the interval, in the unit of its finding.
    pub worst: f64,
}

/// One finding of a run: its kind and severity, the cables or motors
/// concerned, the intervals, the worst value against its limit, and the
/// reason in words.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// What it is about.
    pub kind: FindingKind,
    /// How much it counts (from `[verdict]`).
    pub severity: Severity,
    /// Cables (or their motors), 1-based; empty when the finding concerns
    /// the whole run.
    pub cables: Vec<usize>,
    /// Where it holds, in time order (empty for a finding over the whole
    /// run, such as the RMS current).
    pub intervals: Vec<LimitInterval>,
    /// The worst value, in `unit` (`None` when there is none, as for a
    /// numerical failure).
    pub worst: Option<f64>,
    /// The limit it breaks, in `unit`.
    pub limit: Option<f64>,
    /// Unit of `worst` and `limit` (`N`, `A`, `rad/s`, `V`, `m`, `s`).
    pub unit: &'static str,
    /// The finding in words.
    pub reason: String,
}

/// Intervals per cable in which a quantity is beyond its limit, with the
/// worst value of each: the summary's running reduction for one finding.
#[derive(Debug, Clone, Default)]
pub(super) struct Exceedances {
    pub(super) open: Vec<Option<LimitInterval>>,
    pub(super) closed: Vec<LimitInterval>,
}

impl Exceedances {
    pub(super) fn new(n: usize) -> Self {
        Self {
            open: vec![None; n],
            closed: Vec::new(),
        }
    }

    /// Fold in `value` of cable `i` (0-based) at `t`: `bad` whether it is
    /// beyond its limit; `lower` whether smaller values are worse.
    pub(super) fn push(&mut self, i: usize, t: f64, bad: bool, value: f64, lower: bool) {
        match (&mut self.open[i], bad) {
            (Some(iv), true) => {
                iv.t_end_s = t;
                let worse = if lower {
                    value < iv.worst
                } else {
                    value > iv.worst
                };
                if worse {
                    iv.worst = value;
                }
            }
            (None, true) => {
                self.open[i] = Some(LimitInterval {
                    cable: i + 1,
                    t_start_s: t,
                    t_end_s: t,
                    worst: value,
                })
            }
            (Some(_), false) => self.closed.push(self.open[i].take().expect("open")),
            (None, false) => {}
        }
    }

    /// The intervals, in time order then by cable.
    pub(super) fn finish(mut self) -> Vec<LimitInterval> {
        for iv in self.open.iter_mut().filter_map(Option::take) {
            self.closed.push(iv);
        }
        self.closed.sort_by(|a, b| {
            a.t_start_s
                .total_cmp(&b.t_start_s)
                .then(a.cable.cmp(&b.cable))
        });
        self.closed
    }
}
