//! The raw sections of a scenario file, typed but unchecked: what each
//! table and key of the TOML says, with its serde defaults.

use cprrm::actuator::{DcMotor, Gear};
use cprrm::dynamics::{Carrier, ElasticCable, Formulation, LiteralMap};
use cprrm::geometry::Geometry;
use cprrm::integrate::DpOptions;
use cprrm::sim::RigidState;
use cprrm::trajectory::StraightLine;
use cprrm::winch::{TwoCylinderWinch, Winch};
use serde::{Deserialize, Serialize};

pub(crate) fn is_default_verdict(v: &cprrm::sim::Severities) -> bool {
    *v == cprrm::sim::Severities::default()
}

/// One `[[obstacle]]` table: an axis-aligned box (`shape = "box"`,
/// `center_m`, `size_m`) or a solid cylinder (`shape = "cylinder"`,
/// `from_m`, `to_m`: the centres of its end faces, `radius_m`), in the
/// world frame \[m\].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSection {
    /// A name for the reports (default `obstacle N`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// `"box"` or `"cylinder"`.
    pub shape: String,
    /// Box: centre \[m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center_m: Option<[f64; 3]>,
    /// Box: edge lengths along x, y, z \[m\], each > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_m: Option<[f64; 3]>,
    /// Cylinder: centre of one end face \[m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_m: Option<[f64; 3]>,
    /// Cylinder: centre of the other end face \[m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to_m: Option<[f64; 3]>,
    /// Cylinder: radius \[m\], > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_m: Option<f64>,
}

/// `[interference]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct InterferenceSection {
    /// Distance \[m\] at or below which a cable touches another cable or
    /// an obstacle (e.g. the cable diameter), >= 0 (default 0).
    pub clearance_m: f64,
}

impl InterferenceSection {
    pub(crate) fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// The motion pattern: `pattern` in `[robot]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum PatternKind {
    /// `"3T"`: a point mass with 3 translational degrees of freedom (default).
    #[default]
    #[serde(rename = "3T")]
    T3,
    /// `"3R3T"`: a rigid body with 6 degrees of freedom (not simulated yet:
    /// refused with a message).
    #[serde(rename = "3R3T")]
    R3T3,
}

/// `[robot]`: the robot's motion pattern.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct RobotSection {
    /// `"3T"` (default) or `"3R3T"`.
    pub pattern: PatternKind,
}

/// One `[[cable]]` table: the cable's route and its per-cable overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct CableSection {
    /// Frame anchor `a_i` \[m\] (world frame): the guide pulley where the
    /// cable leaves the frame towards the carrier. Required.
    pub anchor_m: Option<[f64; 3]>,
    /// Ring route: the anchor `a_i'` \[m\] where the cable ends fixed after
    /// running through a ring on the carrier (the CPRRM's cable 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ring_end_m: Option<[f64; 3]>,
    /// Attachment `b_i` \[m\] on the carrier, relative to its reference
    /// point (default `[0, 0, 0]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub attachment_m: Option<[f64; 3]>,
    /// Wound length at t = 0 \[m\] (default: the winch table's
    /// `initial_wound_m`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_wound_m: Option<f64>,
    /// Smallest allowed tension \[N\] (default `tension.min_n`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tension_min_n: Option<f64>,
    /// Largest allowed tension \[N\] (default `tension.max_n`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tension_max_n: Option<f64>,
    /// Keys of `[motor]` that differ for this cable's drive.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motor: Option<toml::Table>,
    /// Keys of `[gear]` that differ for this cable's drive.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gear: Option<toml::Table>,
}

/// `[tension]`: the tension limits used by the tension distribution, the
/// workspace and the path checks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TensionSection {
    /// Smallest allowed tension \[N\], >= 0 (default 0).
    pub min_n: f64,
    /// Largest allowed tension \[N\], >= min_n (default 100).
    pub max_n: f64,
}

impl Default for TensionSection {
    fn default() -> Self {
        Self {
            min_n: 0.0,
            max_n: 100.0,
        }
    }
}

/// `[workspace]`: the box `d x s x v`; the origin is at an upper corner, `z`
/// points up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorkspaceSection {
    /// Box length `d` along x \[m\], > 0 (paper: 0.50).
    pub d_m: f64,
    /// Box width `s` along y \[m\], > 0 (paper: 0.44).
    pub s_m: f64,
    /// Box height `v` along -z \[m\], > 0 (paper: 0.50).
    pub v_m: f64,
    /// `3R3T` only: the lower corner of the box \[m\] (world frame), instead
    /// of `d_m`, `s_m`, `v_m`; given together with `upper_m`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower_m: Option<[f64; 3]>,
    /// `3R3T` only: the upper corner of the box \[m\]; the platform's
    /// reference point stays strictly below `upper_m[2]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub upper_m: Option<[f64; 3]>,
}

impl Default for WorkspaceSection {
    fn default() -> Self {
        let [d, s, v] = Geometry::default()
            .cprrm_box()
            .expect("the default is the CPRRM");
        Self {
            d_m: d,
            s_m: s,
            v_m: v,
            lower_m: None,
            upper_m: None,
        }
    }
}

/// `[carrier]`: the carrier, a point mass under gravity: the domain type
/// [`Carrier`] itself (keys `mass_kg`, > 0, and `gravity_m_per_s2`, >= 0).
pub type CarrierSection = Carrier;

/// The drum of a winch: `kind` in a `[[winch]]` table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum WinchKind {
    /// `"two-cylinder"`: the paper's winch, [`TwoCylinderWinch`] (default).
    #[default]
    #[serde(rename = "two-cylinder")]
    TwoCylinder,
    /// `"multilayer"`: a circular drum wound in radial layers,
    /// [`MultiLayerDrum`](cprrm::winch::MultiLayerDrum).
    #[serde(rename = "multilayer")]
    MultiLayer,
    /// `"single-layer"`: a one-layer drum of constant moment arm,
    /// [`SingleLayerDrum`](cprrm::winch::SingleLayerDrum).
    #[serde(rename = "single-layer")]
    SingleLayer,
}

/// One `[[winch]]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WinchSection {
    /// Drum kind (default `two-cylinder`).
    pub kind: WinchKind,
    /// Bare-drum radius `r0` \[m\] (the first layer's cable centreline), > 0
    /// (default 0.0164, assumed).
    pub r0_m: f64,
    /// Cable diameter `dc` \[m\], > 0 (default 0.0008, from the paper's layer
    /// radii). Not used by the `single-layer` geometry, but still checked.
    pub cable_diameter_m: f64,
    /// Guide point `G = (x_w, y_w)` in the winch plane \[m\] from the drum
    /// axis; must lie outside the full drum (default `[0.0, 0.12]`, assumed).
    pub guide_point_m: [f64; 2],
    /// Capacity in layers (in turns for `single-layer`), >= 1 (default 12).
    pub layers: u32,
    /// Wound length `s_i(0)` at t = 0 \[m\], > 0 and at most the drum's
    /// capacity (default: [`PAPER_INITIAL_WOUND_M`](crate::PAPER_INITIAL_WOUND_M), i.e. 0.256180 m for
    /// winch 1 and 0.241903 m for winches 2 and 3).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_wound_m: Option<f64>,
}

impl Default for WinchSection {
    fn default() -> Self {
        let w = TwoCylinderWinch::paper_default();
        Self {
            kind: WinchKind::TwoCylinder,
            r0_m: w.r0(),
            cable_diameter_m: w.cable_diameter(),
            guide_point_m: w.guide_point(),
            layers: w.layers(),
            initial_wound_m: None,
        }
    }
}

/// `[motor]`: the DC motor of every drive (eq. 42), referred to its own
/// shaft: the domain type [`DcMotor`] itself. Defaults: the assumed 12 V,
/// 26 mm coreless motor (`model.md` s. 6).
pub type MotorSection = DcMotor;

/// `[gear]`: gear and drum inertia of all three drives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GearSection {
    /// Ratio `N`, motor turns per winch turn [-], > 0 (default 1).
    pub ratio: f64,
    /// Efficiency `eta` [-], in (0, 1] (default 1).
    pub efficiency: f64,
    /// Drum inertia `J_d` about the winch axis [kg m^2], >= 0 (default 0).
    pub drum_inertia_kg_m2: f64,
}

impl Default for GearSection {
    fn default() -> Self {
        let g = Gear::default();
        Self {
            ratio: g.ratio,
            efficiency: g.efficiency,
            drum_inertia_kg_m2: 0.0,
        }
    }
}

/// A gain: one value for all cables, or one per cable.
#[derive(Debug, Clone, PartialEq)]
pub enum Gain {
    /// The same value on every cable.
    One(f64),
    /// One value per cable (cable `i + 1` at index `i`).
    PerCable(Vec<f64>),
}

impl Gain {
    /// Whether every value is 0.
    pub fn is_zero(&self) -> bool {
        self.values().iter().all(|v| *v == 0.0)
    }

    /// The values (one, or one per cable).
    pub fn values(&self) -> Vec<f64> {
        match self {
            Gain::One(v) => vec![*v],
            Gain::PerCable(v) => v.clone(),
        }
    }
}

impl Serialize for Gain {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Gain::One(v) => s.serialize_f64(*v),
            Gain::PerCable(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Gain {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Gain;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("f64 or an array of f64 (one per cable)")
            }
            fn visit_f64<E>(self, v: f64) -> Result<Gain, E> {
                Ok(Gain::One(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Gain, E> {
                Ok(Gain::One(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Gain, E> {
                Ok(Gain::One(v as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Gain, A::Error> {
                let mut out = Vec::new();
                while let Some(v) = seq.next_element::<f64>()? {
                    out.push(v);
                }
                Ok(Gain::PerCable(out))
            }
        }
        d.deserialize_any(V)
    }
}

/// The controller: `kind` in `[controller]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum ControllerKind {
    /// `"pid"`: the paper's PID on the winch angles (default).
    #[default]
    #[serde(rename = "pid")]
    Pid,
    /// `"pid-feedforward"`: PID plus the inverse-dynamics feedforward of the
    /// reference through the tension distribution.
    #[serde(rename = "pid-feedforward")]
    PidFeedforward,
    /// `"computed-torque"`: task-space computed torque from the pose
    /// estimated by forward kinematics of the measured angles.
    #[serde(rename = "computed-torque")]
    ComputedTorque,
}

impl ControllerKind {
    /// All kinds, in the order of comparisons.
    pub const ALL: [ControllerKind; 3] = [
        ControllerKind::Pid,
        ControllerKind::PidFeedforward,
        ControllerKind::ComputedTorque,
    ];

    /// Name in scenarios and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Pid => "pid",
            ControllerKind::PidFeedforward => "pid-feedforward",
            ControllerKind::ComputedTorque => "computed-torque",
        }
    }
}

/// The tension distribution of the model-based controllers for robots of
/// more than 3 cables: `tension_method` in `[controller]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum TensionMethodKind {
    /// `"closed-form"` (Pott 2009).
    #[serde(rename = "closed-form")]
    ClosedForm,
    /// `"improved-closed-form"` (Pott 2014).
    #[serde(rename = "improved-closed-form")]
    ImprovedClosedForm,
    /// `"optimal"`: nearest to the mid-limits by a QP (default).
    #[default]
    #[serde(rename = "optimal")]
    Optimal,
}

impl TensionMethodKind {
    /// The library's method.
    pub fn method(self) -> cprrm::tension::Method {
        use cprrm::tension::{Method, Objective};
        match self {
            TensionMethodKind::ClosedForm => Method::ClosedForm,
            TensionMethodKind::ImprovedClosedForm => Method::ImprovedClosedForm,
            TensionMethodKind::Optimal => Method::Optimal(Objective::default()),
        }
    }
}

/// `[controller]`: the controller and how it is sampled. Default: the
/// paper's continuous PID, the same gains on every cable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerSection {
    /// `"pid"` (default), `"pid-feedforward"` or `"computed-torque"`.
    pub kind: ControllerKind,
    /// Proportional gain `Kp` [V/rad], > 0 (paper: 75.5); one value or one
    /// per cable (`pid`, `pid-feedforward`).
    pub kp: Gain,
    /// Integral gain `Ki` [V/(rad s)], >= 0 (paper: 10.5); one or per cable.
    pub ki: Gain,
    /// Derivative gain `Kd` [V s/rad], >= 0 (paper: 0.9); one or per cable.
    pub kd: Gain,
    /// Voltage clamp \[V\], > 0 (default: the smallest
    /// `motor.rated_voltage_v`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub u_max_v: Option<f64>,
    /// `computed-torque`: task-space position gain [1/s^2], > 0 (default
    /// 900, a 30 rad/s loop).
    pub kp_task_per_s2: f64,
    /// `computed-torque`: task-space velocity gain [1/s], >= 0 (default 60,
    /// critically damped).
    pub kd_task_per_s: f64,
    /// `computed-torque`: task-space integral gain [1/s^3], >= 0 (default 0).
    pub ki_task_per_s3: f64,
    /// Tension distribution of the model-based controllers for more than 3
    /// cables: `"optimal"` (default), `"closed-form"` or
    /// `"improved-closed-form"` (3 cables: the unique solve).
    pub tension_method: TensionMethodKind,
    /// Control period \[s\], > 0, for sampled-data control with a
    /// zero-order hold (omitted: continuous time, the paper's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub period_s: Option<f64>,
    /// Sampled data: encoder counts per winch turn (0: ideal, default).
    pub encoder_counts_per_turn: u32,
    /// Sampled data: voltage resolution \[V\], >= 0 (0: none, default).
    pub voltage_resolution_v: f64,
    /// Sampled data: apply each voltage one period late (default false).
    pub delay: bool,
    /// Sampled data: standard deviation of the angle sensor's Gaussian
    /// noise \[rad\], >= 0 (default 0), drawn once per control instant
    /// (`docs/model.md` section 14; needs `period_s`).
    #[serde(skip_serializing_if = "is_zero")]
    pub angle_noise_rad: f64,
    /// Sampled data: standard deviation of the rate sensor's Gaussian noise
    /// [rad/s], >= 0 (default 0; needs `period_s`, and an ideal encoder,
    /// since with `encoder_counts_per_turn` the rates are differences of
    /// the measured angles).
    #[serde(skip_serializing_if = "is_zero")]
    pub rate_noise_rad_per_s: f64,
    /// Sampled data: standard deviation of the current sensor's noise
    /// \[A\], at least 0 (default 0). No built-in controller reads the motor
    /// current, so a positive value is refused rather than ignored.
    #[serde(skip_serializing_if = "is_zero")]
    pub current_noise_a: f64,
    /// Sampled data: constant offset of each angle sensor \[rad\], one value
    /// or one per cable (default 0; needs `period_s`).
    #[serde(skip_serializing_if = "Gain::is_zero")]
    pub encoder_offset_rad: Gain,
    /// `[controller.model]`: what the controller believes, as overrides of
    /// the plant's parameters (default: none, the controller's model is
    /// the plant).
    #[serde(skip_serializing_if = "ControllerModelSection::is_empty")]
    pub model: ControllerModelSection,
}

pub(crate) fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// `[controller.model]`: the parameters the controller believes
/// (`docs/model.md` section 14), as overrides of the scenario's own; every
/// table mirrors the scenario's and every key is optional (absent: the
/// plant's value). Feedforward, computed torque, the forward kinematics
/// inside the controller and the tension distribution it calls use this
/// model; the plant always uses the scenario itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerModelSection {
    /// `[controller.model.carrier]`: keys of `[carrier]` (`mass_kg`, ...).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub carrier: Option<toml::Table>,
    /// `[controller.model.platform]`: keys of `[platform]` (3R3T).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub platform: Option<toml::Table>,
    /// `[controller.model.motor]`: keys of `[motor]` (`resistance_ohm`, ...).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motor: Option<toml::Table>,
    /// `[controller.model.gear]`: keys of `[gear]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gear: Option<toml::Table>,
    /// `[controller.model.elastic]`: keys of `[model.elastic]` (`ea_n`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elastic: Option<toml::Table>,
    /// `[[controller.model.cable]]`: per-cable overrides as in `[[cable]]`
    /// (table `i` for cable `i`; the robot must have `[[cable]]` tables).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub cable: Vec<toml::Table>,
    /// `[[controller.model.winch]]`: keys of the `[[winch]]` tables, one
    /// table per winch table of the scenario (`r0_m`, ...).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub winch: Vec<toml::Table>,
    /// Scale of each drum's bare radius `r0` [-], > 0 (one value or one per
    /// cable; default 1): the controller believes `r0` times this.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub drum_radius_scale: Option<Gain>,
}

impl ControllerModelSection {
    /// Whether no key is given (the controller's model is the plant).
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }
}

impl Default for ControllerSection {
    fn default() -> Self {
        let g = cprrm::control::PidGains::default();
        let t = cprrm::control::TaskGains::default();
        Self {
            kind: ControllerKind::Pid,
            kp: Gain::One(g.kp),
            ki: Gain::One(g.ki),
            kd: Gain::One(g.kd),
            u_max_v: None,
            kp_task_per_s2: t.kp_per_s2,
            kd_task_per_s: t.kd_per_s,
            ki_task_per_s3: t.ki_per_s3,
            tension_method: TensionMethodKind::Optimal,
            period_s: None,
            encoder_counts_per_turn: 0,
            voltage_resolution_v: 0.0,
            delay: false,
            angle_noise_rad: 0.0,
            rate_noise_rad_per_s: 0.0,
            current_noise_a: 0.0,
            encoder_offset_rad: Gain::One(0.0),
            model: ControllerModelSection::default(),
        }
    }
}

/// `[trajectory]`: a geometric path and a time scaling along it
/// (`docs/model.md` section 6). The default is the paper's straight line
/// from `start_m` to `end_m` with a trapezoidal speed profile; the carrier
/// starts at rest at the trajectory's point at `t = 0` (for a line,
/// `start_m`).
///
/// Every optional key has a default that fits the workspace box `d x s x v`
/// (`[workspace]`), so each `path` runs as it is. Keys that do not apply to
/// the chosen `path` and `timing` are ignored (`start_m` and `end_m` apply
/// to the line only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrajectorySection {
    /// The path: `"line"` (default), `"waypoints"`, `"circle"`, `"helix"`,
    /// `"spline"` or `"file"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<PathKind>,
    /// The time scaling: `"trapezoid"` (default; for `path = "file"`:
    /// `"timed"`), `"s-curve"`, `"quintic"` or `"timed"` (`path = "file"`,
    /// or `"spline"` with `times_s`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timing: Option<TimingKind>,
    /// Start point of the line and initial carrier position \[m\], inside
    /// the box (paper: `[0.1, 0.1, -0.3]`).
    pub start_m: [f64; 3],
    /// End point of the line \[m\], inside the box and distinct from the
    /// start (paper: `[0.4, 0.31, -0.1]`).
    pub end_m: [f64; 3],
    /// Cruise (trapezoid, s-curve) or peak (quintic) speed [m/s], > 0
    /// (default 0.083; the paper prints 0.83, which contradicts its own
    /// timeline, `model.md` section 5).
    pub v_max_m_per_s: f64,
    /// Duration of each speed ramp of the trapezoid \[s\], > 0 (default 1).
    pub ramp_s: f64,
    /// Waypoints of `path = "waypoints"` or `"spline"` \[m\], at least 2,
    /// each inside the box (default: the four corners
    /// `[0.3 d, 0.3 s, -0.6 v]`, `[0.7 d, 0.3 s, -0.5 v]`,
    /// `[0.7 d, 0.7 s, -0.4 v]`, `[0.3 d, 0.7 s, -0.5 v]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub waypoints_m: Option<Vec<[f64; 3]>>,
    /// Per interior waypoint (all but the first and the last), whether the
    /// corner is blended (`true`) or the motion stops there (`false`).
    /// Default: all blended, unless `stop_at_waypoints = true`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub blend: Option<Vec<bool>>,
    /// Stop at every interior waypoint (default false: blend them); `blend`
    /// takes precedence.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop_at_waypoints: Option<bool>,
    /// Radius of the blending arcs \[m\], > 0 (default `0.05 min(d, s)`),
    /// reduced where an arc would use more than half of a segment.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub blend_radius_m: Option<f64>,
    /// End conditions of `path = "spline"`: `"natural"` (default) or
    /// `"clamped"` (tangent along the first and last chord).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spline_ends: Option<SplineEndsKind>,
    /// Times of the waypoints \[s\] for `path = "spline"` with
    /// `timing = "timed"`: one per waypoint, strictly increasing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub times_s: Option<Vec<f64>>,
    /// Centre of the circle or helix \[m\] (default: the middle of the box,
    /// `[d/2, s/2, -v/2]`); the helix rises from it along `normal`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub centre_m: Option<[f64; 3]>,
    /// Radius of the circle or helix \[m\], > 0 (default `0.25 min(d, s)`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius_m: Option<f64>,
    /// Axis of the circle or helix \[-\], non-zero (default `[0, 0, 1]`).
    /// The motion starts at `centre + radius u`, `u` the x axis projected
    /// on the plane normal to it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normal: Option<[f64; 3]>,
    /// Number of turns of the circle or helix \[-\], > 0 (default 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turns: Option<f64>,
    /// Rise of the helix per turn along `normal` \[m\] (default `0.1 v`; 0 is
    /// a circle). Not allowed with `path = "circle"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pitch_m: Option<f64>,
    /// CSV file of timed poses for `path = "file"`: rows `t,x,y,z` or
    /// `t,x,y,z,a,b,c` (\[s\], \[m\], \[rad\]; header optional; orientation
    /// ignored), relative to the current directory.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// Acceleration limit of the s-curve [m/s^2], > 0 (default
    /// `v_max_m_per_s / ramp_s`, the trapezoid's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub a_max_m_per_s2: Option<f64>,
    /// Jerk limit of the s-curve [m/s^3], > 0 (default
    /// `4 a_max_m_per_s2 / ramp_s`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub j_max_m_per_s3: Option<f64>,
    /// Duration of the motion \[s\], > 0: required length of the s-curve
    /// (at most its limits allow) or of the quintic (default for the
    /// quintic: `1.875 L / v_max_m_per_s`, so that it peaks at `v_max`).
    /// With stop waypoints it is shared in proportion to the lengths.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
}

impl Default for TrajectorySection {
    fn default() -> Self {
        let line = StraightLine::paper();
        Self {
            path: None,
            timing: None,
            start_m: line.start().into(),
            end_m: line.end().into(),
            v_max_m_per_s: line.profile().v_max(),
            ramp_s: line.profile().ramp(),
            waypoints_m: None,
            blend: None,
            stop_at_waypoints: None,
            blend_radius_m: None,
            spline_ends: None,
            times_s: None,
            centre_m: None,
            radius_m: None,
            normal: None,
            turns: None,
            pitch_m: None,
            file: None,
            a_max_m_per_s2: None,
            j_max_m_per_s3: None,
            duration_s: None,
        }
    }
}

/// Path kind: `trajectory.path`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PathKind {
    /// `"line"`: from `start_m` to `end_m` (default).
    #[default]
    Line,
    /// `"waypoints"`: a polyline through `waypoints_m`, stopping at or
    /// blending each interior waypoint.
    Waypoints,
    /// `"circle"`: `turns` turns of radius `radius_m` about `centre_m`.
    Circle,
    /// `"helix"`: a circle rising by `pitch_m` per turn.
    Helix,
    /// `"spline"`: a cubic spline through `waypoints_m`.
    Spline,
    /// `"file"`: timed poses from the CSV `file`.
    File,
}

/// Time scaling kind: `trajectory.timing`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TimingKind {
    /// `"trapezoid"`: `v_max_m_per_s` with ramps of `ramp_s` (the paper's).
    Trapezoid,
    /// `"s-curve"`: jerk-limited, `v_max_m_per_s`, `a_max_m_per_s2`,
    /// `j_max_m_per_s3`, optionally `duration_s`.
    SCurve,
    /// `"quintic"`: rest to rest over `duration_s`.
    Quintic,
    /// `"timed"`: the times come from the data (`file`, or `times_s`).
    Timed,
}

/// Spline end conditions: `trajectory.spline_ends`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SplineEndsKind {
    /// `"natural"`: zero curvature at the ends (default).
    #[default]
    Natural,
    /// `"clamped"`: tangent along the first and the last chord.
    Clamped,
}

/// Cable model name: `model.cable`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum CableKind {
    /// `"rigid"`: rigid, bilateral cables (default).
    #[default]
    Rigid,
    /// `"elastic"`: elastic, unilateral cables (see `[model.elastic]`).
    Elastic,
}

/// `[model]`: which model to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct ModelSection {
    /// `"exact"` (default), `"paper-vw"` or `"paper"`; see [`Formulation`].
    pub formulation: Formulation,
    /// `"rigid"` (default) or `"elastic"`. `elastic` cannot be combined with
    /// the literal `paper` formulation.
    pub cable: CableKind,
    /// State of rigid cables: `"auto"` (default: the winch angles for 3
    /// cables, the carrier's position otherwise), `"winch-angles"` or
    /// `"carrier"`; see [`RigidState`].
    pub rigid_state: RigidState,
    /// `[model.literal_map]`: options of the literal eq. (41) map, used only
    /// by `formulation = "paper"` (but always checked).
    pub literal_map: LiteralMapSection,
    /// `[model.elastic]`: used only by `cable = "elastic"` (but always
    /// checked).
    pub elastic: ElasticSection,
}

/// `[model.literal_map]`: the domain type [`LiteralMap`] itself (keys
/// `pd_source`, `eps_m_per_s` >= 0, `cond_max` >= 1).
pub type LiteralMapSection = LiteralMap;

/// `[model.elastic]`: the domain type [`ElasticCable`] itself (keys `ea_n`
/// > 0, `damping_time_s` >= 0).
pub type ElasticSection = ElasticCable;

/// Integration method name: `simulation.method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum MethodKind {
    /// `"dopri5"`: adaptive Dormand-Prince 5(4) (default).
    #[default]
    Dopri5,
    /// `"rk4"`: classical Runge-Kutta with the fixed step `rk4_step_s`.
    Rk4,
}

/// Largest number of fixed steps an `rk4` run may take
/// (`simulation.duration_s / simulation.rk4_step_s`): 10^7, the
/// Dormand-Prince step limit; at about 10 us a step for the paper's robot,
/// a couple of minutes. A smaller `rk4_step_s` is refused up front.
pub const MAX_RK4_STEPS: f64 = 1e7;

/// `[simulation]`: integration and output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimulationSection {
    /// Simulated time \[s\], > 0 (default 6.3).
    pub duration_s: f64,
    /// Trace sample interval \[s\], > 0 and <= `duration_s` (default 0.001).
    pub output_interval_s: f64,
    /// `"dopri5"` (default) or `"rk4"`.
    pub method: MethodKind,
    /// RK4 step \[s\], > 0 (default 1e-4); used only by `rk4`, and at most
    /// [`MAX_RK4_STEPS`] steps over `duration_s`.
    pub rk4_step_s: f64,
    /// Dormand-Prince relative tolerance [-], > 0 (default 1e-5: carrier
    /// positions agree with an rtol 1e-11 run to 2e-9 m, voltages to 3e-5 V).
    pub rtol: f64,
    /// Dormand-Prince absolute tolerance [state units], > 0 (default 1e-7).
    pub atol: f64,
    /// Dormand-Prince largest step \[s\], >= the integrator's smallest step
    /// (1e-12 s) (default 0.01).
    pub max_step_s: f64,
    /// Tracking limit \[m\], > 0 (default 0.01, see
    /// [`cprrm::sim::DEFAULT_TRACKING_LIMIT_M`]): where `|p_ref - p|`
    /// exceeds it, the summary reports the tracking lost, from when.
    pub tracking_limit_m: f64,
    /// Largest trace a run may record \[MiB\], >= 1 (default 2048); see
    /// [`Scenario::estimated_trace_bytes`](crate::Scenario::estimated_trace_bytes).
    pub max_trace_mib: u64,
    /// Dormand-Prince step budget [-], >= 1 (default 1,000,000; the case
    /// study takes about 1,250): a run that needs more stops with a
    /// numerical failure naming this key, instead of running for hours (a
    /// voltage clamp with very high gains chatters at every step).
    pub max_steps: u64,
    /// How the run starts: `"equilibrium"` (static equilibrium at the
    /// reference's first pose: the tensions of the static wrench within the
    /// limits, the drives at their holding voltages, a bumpless controller
    /// start) or `"rest"` (the paper's: zero controller states). Default:
    /// `rest` for the paper's CPRRM (in either format: its start needs
    /// cable 3 to push, so it has no equilibrium within the limits),
    /// `equilibrium` for every other robot. `model.md` section 13.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start: Option<StartKind>,
    /// Orientation tracking limit \[rad\], > 0 (default 0.01; 3R3T only):
    /// where the angle of `R_ref R^T` exceeds it, tracking is lost.
    pub tracking_limit_rad: f64,
    /// Seed of the sensor noise's generator (default 0; see
    /// [`cprrm::noise`]): the same seed gives the same trace to the bit.
    #[serde(skip_serializing_if = "is_zero_u64")]
    pub seed: u64,
}

pub(crate) fn is_zero_u64(v: &u64) -> bool {
    *v == 0
}

/// `simulation.start`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StartKind {
    /// Zero controller states, the paper's start.
    Rest,
    /// Static equilibrium with a bumpless controller.
    Equilibrium,
}

/// Degrees of freedom of the task space: 6 for a platform, else 3.
pub(crate) fn geometry_dof(platform: bool) -> usize {
    if platform {
        6
    } else {
        3
    }
}

impl Default for SimulationSection {
    fn default() -> Self {
        Self {
            duration_s: 6.3,
            output_interval_s: 1e-3,
            method: MethodKind::Dopri5,
            rk4_step_s: 1e-4,
            rtol: 1e-5,
            atol: 1e-7,
            max_step_s: DpOptions::default().h_max,
            tracking_limit_m: cprrm::sim::DEFAULT_TRACKING_LIMIT_M,
            max_trace_mib: 2048,
            max_steps: DEFAULT_MAX_STEPS,
            start: None,
            tracking_limit_rad: 0.01,
            seed: 0,
        }
    }
}

/// Default of `simulation.max_steps`.
pub const DEFAULT_MAX_STEPS: u64 = 1_000_000;

// ---------------------------------------------------------------------------
// Parsing and serialization
// ---------------------------------------------------------------------------
