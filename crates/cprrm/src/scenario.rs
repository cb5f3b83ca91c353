//! Scenarios: the TOML schema of a run, its validation into a
//! [`Model`], and the embedded default, the paper's case study
//! ([`PAPER_TOML`], the file `scenarios/paper.toml`).
//!
//! The raw serde structs ([`Scenario`] and its sections) hold what a file
//! says, typed but unchecked. [`Scenario::build`] is the one place that checks
//! it and turns it into a [`Model`], in the manner of ripgrep's low-args to
//! high-args step. Every error names the TOML key:
//!
//! ```
//! use cprrm::scenario::Scenario;
//!
//! let mut s = Scenario::paper();
//! s.set("winch[2].cable_diameter_m", "-0.001").unwrap();
//! assert_eq!(
//!     s.build().err().expect("a negative diameter is refused").to_string(),
//!     "winch[2].cable_diameter_m must be > 0, got -0.001"
//! );
//! ```
//!
//! Every section except `name` and the three `[[winch]]` tables may be
//! omitted, and so may every key inside a section: omitted values take the
//! case study's values (`docs/model.md`, sections 5 and 6). Unknown keys are
//! errors.
//!
//! Units live in the key names (`cable_diameter_m`); everything is SI.
//! Winch and cable numbers are 1-based in keys and messages: `winch[1]` is
//! the first `[[winch]]` table and drives cable 1. Every key, with its
//! type, unit, default and robots, is in the module [`mod@reference`]
//! (`docs/scenario.md`).

use crate::actuator::{ActuatorError, DcMotor, Drive, Gear};
use crate::control::ControlError;
use crate::dynamics::{CableModel, Carrier, Dynamics, ElasticCable, Formulation, LiteralMap};
use crate::geometry::{Geometry, Route, DOF_3T};
use crate::integrate::{DpOptions, Method};
use crate::kinematics::{Kinematics, KinematicsError};
use crate::platform::{self as pf, PlatformError, Pose};
use crate::sim::RigidState;
use crate::sim::{Model, PlatformBody, Sample, Start};
use crate::task::{OrientationProfile, RigidBody};
use crate::trajectory::{
    file, CubicSpline, Helix, Line, Path as TrajectoryPath, PathTrajectory, Polyline, Quintic,
    SCurve, SplineEnds, Stops, StraightLine, TimeScaling, Timed, TimedSpline, Trajectory,
    TrajectoryError, Trapezoid, Waypoint,
};
use crate::winch::{MultiLayerDrum, SingleLayerDrum, TwoCylinderWinch, Winch, WinchError};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

/// The default scenario, the paper's case study, with every key explained
/// (the file `scenarios/paper.toml`; `cprrm scenario` prints it).
pub const PAPER_TOML: &str = include_str!("../../../scenarios/paper.toml");

/// The `camera4` preset: a 4-cable point-mass camera robot (the file
/// `scenarios/camera4.toml`; `cprrm scenario --preset camera4` prints it).
pub const CAMERA4_TOML: &str = include_str!("../../../scenarios/camera4.toml");

/// The presets, by name, with their commented TOML: `paper` (the default,
/// the case study) and `camera4`.
pub const PRESETS: [(&str, &str); 3] = [
    ("paper", PAPER_TOML),
    ("camera4", CAMERA4_TOML),
    ("ipanema1", IPANEMA1_TOML),
];

/// The `ipanema1` preset: WireX's IPAnema 1 design, an 8-cable 6-DOF
/// (`3R3T`) platform robot (the file `scenarios/ipanema1.toml`).
pub const IPANEMA1_TOML: &str = include_str!("../../../scenarios/ipanema1.toml");

pub mod import;
mod platform;
pub mod reference;
pub use platform::PlatformSection;

/// Initial wound lengths `s_i(0)` \[m\] of the case study's calibration
/// (`model.md` section 5); the default of `winch[i].initial_wound_m`.
pub const PAPER_INITIAL_WOUND_M: [f64; 3] = [0.256180, 0.241903, 0.241903];

/// Source name used in parse errors of [`Scenario::from_toml_str`].
const STRING_SOURCE: &str = "<scenario>";

/// Number of points checked along the reference line for reachability.
const REACH_SAMPLES: usize = 32;

/// Errors of scenario parsing, overriding and validation. One line each; the
/// message names the TOML key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// A value is out of range or inconsistent with another, e.g.
    /// `carrier.mass_kg must be > 0, got 0`.
    #[error("{key} {reason}")]
    Invalid {
        /// The dotted TOML key (`winch[2].r0_m`, `controller.kp`).
        key: String,
        /// Why, with the offending value.
        reason: String,
    },
    /// The text is not valid TOML, has an unknown key or a value of the
    /// wrong type, e.g.
    /// ``scenarios/x.toml:3:1: carrier.mas_kg: unknown field `mas_kg`, ...``.
    #[error("{source_name}: {message}")]
    Parse {
        /// The file (or `<scenario>` for text).
        source_name: String,
        /// `line:column: key: what toml reported`, on one line.
        message: String,
    },
    /// The file could not be read.
    #[error("cannot read scenario {path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// The operating system's message.
        message: String,
    },
}

fn default_name() -> String {
    "unnamed".to_string()
}

fn invalid(key: impl Into<String>, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        key: key.into(),
        reason: reason.into(),
    }
}

// ---------------------------------------------------------------------------
// Schema
// ---------------------------------------------------------------------------

/// A scenario as written in TOML: the raw, unchecked values. Build the
/// simulation model with [`Scenario::build`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Free text naming the run (default `unnamed`; paper:
    /// `paper-case-study`). Optional so that a file holding only `[[winch]]`
    /// tables can be inspected with `cprrm winch`.
    #[serde(default = "default_name")]
    pub name: String,
    /// `[robot]`: the motion pattern (default `3T`, a point mass).
    #[serde(default)]
    pub robot: RobotSection,
    /// `[workspace]`: the box (default: the paper's 0.50 x 0.44 x 0.50 m).
    #[serde(default)]
    pub workspace: WorkspaceSection,
    /// `[[cable]]`: one table per cable with its route and per-cable
    /// overrides. Without any, the robot is the paper's CPRRM: three cables
    /// on the box corners, cable 1 through the ring.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cable: Vec<CableSection>,
    /// `[tension]`: tension limits of all cables (default 0 to 100 N).
    #[serde(default)]
    pub tension: TensionSection,
    /// `[carrier]`: the point mass (default: 0.319 kg, g = 9.81 m/s^2).
    #[serde(default)]
    pub carrier: CarrierSection,
    /// `[platform]`: the rigid body of a `3R3T` robot (required for it,
    /// refused for `3T`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub platform: Option<PlatformSection>,
    /// `[[winch]]`: the drums (required). Without `[[cable]]` tables exactly
    /// three (the CPRRM); with `n` cables either one table, shared by all,
    /// or `n`; table `i` (1-based) is winch `i` and drives cable `i`.
    pub winch: Vec<WinchSection>,
    /// `[motor]`: the DC motor of all three drives (default: the assumed
    /// 12 V coreless motor of `model.md` section 6).
    #[serde(default)]
    pub motor: MotorSection,
    /// `[gear]`: gear and drum of all three drives (default: direct drive).
    #[serde(default)]
    pub gear: GearSection,
    /// `[controller]`: PID gains (default: the paper's).
    #[serde(default)]
    pub controller: ControllerSection,
    /// `[trajectory]`: the reference line (default: the paper's).
    #[serde(default)]
    pub trajectory: TrajectorySection,
    /// `[model]`: formulation and cable model (default: exact, rigid).
    #[serde(default)]
    pub model: ModelSection,
    /// `[simulation]`: integration and output (default: 6.3 s, 1 ms output,
    /// Dormand-Prince).
    #[serde(default)]
    pub simulation: SimulationSection,
    /// `[[obstacle]]`: boxes and cylinders the cables must not touch
    /// ([`crate::interference`]); none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacle: Vec<ObstacleSection>,
    /// `[interference]`: when cables count as touching (default: 0 m).
    #[serde(default, skip_serializing_if = "InterferenceSection::is_default")]
    pub interference: InterferenceSection,
    /// `[verdict]`: the severity (`"ignore"`, `"warn"` or `"fail"`) of each
    /// kind of finding, and `strict` (default: see
    /// [`crate::sim::FindingKind`]; numerical failure, stopped mid-path and
    /// tracking lost fail, the rest warn).
    #[serde(default, skip_serializing_if = "is_default_verdict")]
    pub verdict: crate::sim::Severities,
}

fn is_default_verdict(v: &crate::sim::Severities) -> bool {
    *v == crate::sim::Severities::default()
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
    fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

impl Scenario {
    /// The obstacles of `[[obstacle]]`, checked: each key named with its
    /// table number in an error (`obstacle[2].size_m`).
    pub fn obstacles(&self) -> Result<Vec<crate::interference::Obstacle>, ScenarioError> {
        use crate::interference::Obstacle;
        self.obstacle
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let key = |k: &str| format!("obstacle[{}].{k}", i + 1);
                let name = o
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("obstacle {}", i + 1));
                let need = |k: &str, v: Option<[f64; 3]>| {
                    let v = v.ok_or_else(|| {
                        invalid(key(k), format!("is required for shape = {:?}", o.shape))
                    })?;
                    finite_all(&key(k), &v)?;
                    Ok::<_, ScenarioError>(v)
                };
                let refuse = |k: &str, given: bool| {
                    if given {
                        Err(invalid(
                            key(k),
                            format!("does not apply to shape = {:?}", o.shape),
                        ))
                    } else {
                        Ok(())
                    }
                };
                match o.shape.as_str() {
                    "box" => {
                        refuse("from_m", o.from_m.is_some())?;
                        refuse("to_m", o.to_m.is_some())?;
                        refuse("radius_m", o.radius_m.is_some())?;
                        let center_m = need("center_m", o.center_m)?;
                        let size_m = need("size_m", o.size_m)?;
                        for (axis, v) in ["x", "y", "z"].iter().zip(size_m) {
                            if !(v > 0.0) {
                                return Err(invalid(
                                    key("size_m"),
                                    format!("{axis} = {} m must be > 0", num(v)),
                                ));
                            }
                        }
                        Ok(Obstacle::Box {
                            name,
                            center_m,
                            size_m,
                        })
                    }
                    "cylinder" => {
                        refuse("center_m", o.center_m.is_some())?;
                        refuse("size_m", o.size_m.is_some())?;
                        let from_m = need("from_m", o.from_m)?;
                        let to_m = need("to_m", o.to_m)?;
                        let radius_m = o.radius_m.ok_or_else(|| {
                            invalid(key("radius_m"), "is required for shape = \"cylinder\"")
                        })?;
                        positive(&key("radius_m"), radius_m)?;
                        let len = (0..3)
                            .map(|j| (to_m[j] - from_m[j]).powi(2))
                            .sum::<f64>()
                            .sqrt();
                        if !(len > 0.0) {
                            return Err(invalid(
                                key("to_m"),
                                format!(
                                    "= {} m equals from_m: the cylinder has no length",
                                    nums(&to_m)
                                ),
                            ));
                        }
                        Ok(Obstacle::Cylinder {
                            name,
                            from_m,
                            to_m,
                            radius_m,
                        })
                    }
                    other => Err(invalid(
                        key("shape"),
                        format!("must be \"box\" or \"cylinder\", got {other:?}"),
                    )),
                }
            })
            .collect()
    }

    /// The interference settings: `[interference]` and `[[obstacle]]`,
    /// checked; the platform's hull is checked for `3R3T`.
    pub fn interference_spec(
        &self,
    ) -> Result<crate::interference::InterferenceSpec, ScenarioError> {
        non_negative("interference.clearance_m", self.interference.clearance_m)?;
        Ok(crate::interference::InterferenceSpec {
            clearance_m: self.interference.clearance_m,
            obstacles: self.obstacles()?,
            platform: self.robot.pattern == PatternKind::R3T3,
        })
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
    /// [`MultiLayerDrum`].
    #[serde(rename = "multilayer")]
    MultiLayer,
    /// `"single-layer"`: a one-layer drum of constant moment arm,
    /// [`SingleLayerDrum`].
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
    /// capacity (default: [`PAPER_INITIAL_WOUND_M`], i.e. 0.256180 m for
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
    pub fn method(self) -> crate::tension::Method {
        use crate::tension::{Method, Objective};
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

fn is_zero(v: &f64) -> bool {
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
        let g = crate::control::PidGains::default();
        let t = crate::control::TaskGains::default();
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
    /// [`crate::sim::DEFAULT_TRACKING_LIMIT_M`]): where `|p_ref - p|`
    /// exceeds it, the summary reports the tracking lost, from when.
    pub tracking_limit_m: f64,
    /// Largest trace a run may record \[MiB\], >= 1 (default 2048); see
    /// [`Scenario::estimated_trace_bytes`].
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
    /// [`crate::noise`]): the same seed gives the same trace to the bit.
    #[serde(skip_serializing_if = "is_zero_u64")]
    pub seed: u64,
}

fn is_zero_u64(v: &u64) -> bool {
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
fn geometry_dof(platform: bool) -> usize {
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
            tracking_limit_m: crate::sim::DEFAULT_TRACKING_LIMIT_M,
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

impl Scenario {
    /// The paper's case study, parsed from [`PAPER_TOML`].
    ///
    /// # Panics
    ///
    /// If the embedded file does not parse (a build defect, caught by the
    /// tests).
    pub fn paper() -> Self {
        // The embedded files skip the array-length check (a test runs it).
        parse_typed(PAPER_TOML, "scenarios/paper.toml")
            .expect("the embedded scenarios/paper.toml parses")
    }

    /// A preset by name (see [`PRESETS`]) with its commented TOML text; an
    /// unknown name is an error that lists the presets.
    pub fn preset(name: &str) -> Result<(Self, &'static str), ScenarioError> {
        let (_, text) = PRESETS.iter().find(|(n, _)| *n == name).ok_or_else(|| {
            invalid(
                "--preset",
                format!(
                    "`{name}` is not a preset; the presets are {}",
                    PRESETS
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?;
        let sc = parse_typed(text, &format!("preset {name}"))?;
        Ok((sc, text))
    }

    /// Parse a scenario from TOML text. Unknown keys and values of the wrong
    /// type are errors that name the key and the line. Values are not
    /// range-checked here; see [`Scenario::build`].
    pub fn from_toml_str(text: &str) -> Result<Self, ScenarioError> {
        parse(text, STRING_SOURCE)
    }

    /// Read and parse a scenario file; errors name the file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Io {
            path: name.clone(),
            message: e.to_string(),
        })?;
        parse(&text, &name)
    }

    /// The scenario as TOML (without comments); [`Scenario::from_toml_str`]
    /// reads it back unchanged.
    ///
    /// # Panics
    ///
    /// Never for a [`Scenario`]: every field has a TOML representation.
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).expect("a scenario always serializes to TOML")
    }

    /// Override one value by its dotted key, as the CLI (`--formulation`,
    /// `--cable`, `--set key=value`) and parameter sweeps do.
    ///
    /// - `key` addresses a field: `controller.kp`, `model.formulation`,
    ///   `model.literal_map.cond_max`, `trajectory.v_max_m_per_s`;
    ///   `winch.r0_m` sets the key on all winches, `winch[2].r0_m` on winch 2
    ///   only (winch and cable numbers are 1-based, 1 to n).
    /// - `value` is a TOML value: `40`, `1e-3`, `nan`, `[0.0, 0.12]`,
    ///   `"paper"`; for string fields the quotes may be left out
    ///   (`model.formulation=paper`).
    ///
    /// Unknown keys and values of the wrong type are errors naming the key;
    /// on error `self` is unchanged. Ranges are checked by
    /// [`Scenario::build`], not here.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), ScenarioError> {
        let path = KeyPath::parse(key)?;
        let trimmed = value.trim();
        if trimmed.contains(['\n', '\r']) {
            // TOML would read the first line and take the rest as further
            // keys or a comment: refuse instead of dropping it.
            return Err(invalid(
                key,
                format!(
                    "cannot be set to a value of several lines, got `{}`",
                    trimmed.escape_debug()
                ),
            ));
        }
        let quoted = trimmed.starts_with('"') || trimmed.starts_with('\'');
        let parsed = parse_value(trimmed);
        match self.with_value(&path, key, parsed.clone(), trimmed) {
            Ok(s) => {
                *self = s;
                Ok(())
            }
            Err(first) => {
                // A bare word that TOML reads as a number or boolean may be
                // meant as a string (e.g. `name=2024`).
                if quoted || matches!(parsed, toml::Value::String(_)) {
                    return Err(first);
                }
                let as_string = toml::Value::String(trimmed.to_string());
                match self.with_value(&path, key, as_string, trimmed) {
                    Ok(s) => {
                        *self = s;
                        Ok(())
                    }
                    Err(_) => Err(first),
                }
            }
        }
    }

    /// The scenario with `value` at `path`, through the TOML data model, so
    /// that unknown keys and wrong types are caught as in a file.
    fn with_value(
        &self,
        path: &KeyPath,
        key: &str,
        value: toml::Value,
        shown: &str,
    ) -> Result<Self, ScenarioError> {
        let mut root = toml::Table::try_from(self).map_err(|e| {
            invalid(
                key,
                format!("cannot be set: the scenario does not serialize ({e})"),
            )
        })?;
        if path.head == "winch" || path.head == "cable" {
            let what = path.head.as_str();
            let noun = |count: usize| match (what, count) {
                ("winch", 1) => "winch",
                ("winch", _) => "winches",
                (_, 1) => "cable",
                _ => "cables",
            };
            let Some(toml::Value::Array(items)) = root.get_mut(what) else {
                return Err(invalid(
                    key,
                    format!("cannot be set: the scenario has no [[{what}]] tables"),
                ));
            };
            let n = items.len();
            if path.rest.is_empty() {
                return Err(invalid(
                    key,
                    format!("names a {what}, not a key; use e.g. {what}[2].{ex} or {what}.{ex} (all {})", noun(2),
                        ex = if what == "winch" { "r0_m" } else { "initial_wound_m" }),
                ));
            }
            let targets: Vec<usize> = match path.index {
                None => (0..n).collect(),
                Some(i) if (1..=n).contains(&i) => vec![i - 1],
                Some(i) => {
                    return Err(invalid(
                        key,
                        format!(
                            "addresses {what} {i}, but {what} numbers are 1-based, 1 to {n} (the scenario has {n} {})", noun(n)
                        ),
                    ))
                }
            };
            for i in targets {
                let Some(table) = items[i].as_table_mut() else {
                    return Err(invalid(
                        key,
                        format!("cannot be set: {what}[{}] is not a table", i + 1),
                    ));
                };
                set_in_table(table, &path.rest, value.clone(), key)?;
            }
        } else {
            let mut segments = vec![path.head.clone()];
            segments.extend(path.rest.iter().cloned());
            set_in_table(&mut root, &segments, value, key)?;
        }
        toml::Value::Table(root)
            .try_into::<Scenario>()
            .map_err(|e| {
                let message = one_line(e.message());
                if message.starts_with("unknown field") {
                    invalid(key, format!("is not a scenario key ({message})"))
                } else {
                    invalid(key, format!("cannot be set to `{shown}`: {message}"))
                }
            })
    }
}

/// A parsed dotted key: `head[index].rest...`.
struct KeyPath {
    head: String,
    index: Option<usize>,
    rest: Vec<String>,
}

impl KeyPath {
    fn parse(key: &str) -> Result<Self, ScenarioError> {
        let mut parts = key.split('.');
        let first = parts.next().unwrap_or_default();
        let rest: Vec<String> = parts.map(str::to_string).collect();
        let bad = |why: &str| invalid(key, format!("is not a valid key: {why}"));
        if first.is_empty() || rest.iter().any(|s| s.is_empty()) {
            return Err(bad("empty part; write e.g. controller.kp"));
        }
        let valid = |s: &str| {
            s.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        };
        if let Some(r) = rest.iter().find(|s| !valid(s)) {
            let why = if r.contains('[') {
                "indexing `[n]` is only supported as winch[n] and cable[n]".to_string()
            } else {
                format!("`{r}` is not a bare key")
            };
            return Err(bad(&why));
        }
        let (head, index) = match first.split_once('[') {
            None => (first.to_string(), None),
            Some((name, idx)) => {
                if name != "winch" && name != "cable" {
                    return Err(bad(
                        "indexing `[n]` is only supported as winch[n] and cable[n]",
                    ));
                }
                let n = idx
                    .strip_suffix(']')
                    .and_then(|s| s.trim().parse::<usize>().ok())
                    .ok_or_else(|| bad(&format!("write {name}[n] with n = 1, 2, ...")))?;
                if n == 0 {
                    return Err(invalid(
                        key,
                        format!("addresses {name} 0, but {name} numbers are 1-based"),
                    ));
                }
                (name.to_string(), Some(n))
            }
        };
        if !valid(&head) {
            return Err(bad(&format!("`{head}` is not a bare key")));
        }
        Ok(Self { head, index, rest })
    }
}

fn set_in_table(
    table: &mut toml::Table,
    segments: &[String],
    value: toml::Value,
    key: &str,
) -> Result<(), ScenarioError> {
    let (last, parents) = segments.split_last().expect("a key has at least one part");
    let mut t = table;
    for (k, seg) in parents.iter().enumerate() {
        let entry = t
            .entry(seg.clone())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            _ => {
                return Err(invalid(
                    key,
                    format!(
                        "is not a scenario key: `{}` is a value, not a section",
                        parents[..=k].join(".")
                    ),
                ))
            }
        };
    }
    t.insert(last.clone(), value);
    Ok(())
}

/// A command-line value as TOML; a bare word that is not TOML is a string.
fn parse_value(text: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_string()))
}

fn parse(text: &str, source_name: &str) -> Result<Scenario, ScenarioError> {
    let sc = parse_typed(text, source_name)?;
    // The typed reading keeps the first elements of an array that is too
    // long for its key (`start_m = [0.1, 0.1, -0.3, 99.0]`); compare every
    // array with what was kept, so that none is silently truncated.
    if let (Ok(raw), Ok(toml::Value::Table(kept))) = (
        toml::from_str::<toml::Table>(text),
        toml::Value::try_from(&sc),
    ) {
        if let Some(message) = array_length_mismatch(&raw, &kept, "") {
            return Err(ScenarioError::Parse {
                source_name: source_name.to_string(),
                message,
            });
        }
    }
    Ok(sc)
}

/// The first array of `raw` whose length differs from the same key's in
/// `kept` (the scenario as read), as `key: has 4 values, but takes 3`.
fn array_length_mismatch(raw: &toml::Table, kept: &toml::Table, prefix: &str) -> Option<String> {
    for (k, v) in raw {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (v, kept.get(k)) {
            (toml::Value::Table(r), Some(toml::Value::Table(t))) => {
                if let Some(m) = array_length_mismatch(r, t, &key) {
                    return Some(m);
                }
            }
            (toml::Value::Array(r), Some(toml::Value::Array(t))) => {
                if r.len() != t.len() {
                    return Some(format!(
                        "{key}: has {} values, but takes {}",
                        r.len(),
                        t.len()
                    ));
                }
                for (i, (a, b)) in r.iter().zip(t).enumerate() {
                    let item = format!("{key}[{}]", i + 1);
                    match (a, b) {
                        (toml::Value::Table(a), toml::Value::Table(b)) => {
                            if let Some(m) = array_length_mismatch(a, b, &item) {
                                return Some(m);
                            }
                        }
                        (toml::Value::Array(a), toml::Value::Array(b)) if a.len() != b.len() => {
                            return Some(format!(
                                "{item}: has {} values, but takes {}",
                                a.len(),
                                b.len()
                            ));
                        }
                        _ => {}
                    }
                }
            }
            _ => {}
        }
    }
    None
}

fn parse_typed(text: &str, source_name: &str) -> Result<Scenario, ScenarioError> {
    toml::from_str::<Scenario>(text).map_err(|e| {
        let mut message = String::new();
        let what = one_line(e.message());
        // A missing field is reported on its whole table: for the root table
        // the position says nothing, and the key on that line is not the one
        // missing (the message names it).
        let missing = what.starts_with("missing field");
        if let Some(span) = e.span().filter(|s| !(missing && s.start == 0)) {
            let (line, column) = line_column(text, span.start);
            message.push_str(&format!("{line}:{column}: "));
            if let Some(key) = key_at(text, span.start, missing) {
                message.push_str(&key);
                message.push_str(": ");
            }
        }
        message.push_str(&what);
        ScenarioError::Parse {
            source_name: source_name.to_string(),
            message,
        }
    })
}

fn one_line(s: &str) -> String {
    s.trim()
        .lines()
        .map(str::trim)
        .collect::<Vec<_>>()
        .join("; ")
}

/// 1-based line and column (in characters) of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = floor_char_boundary(text, offset);
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, text[line_start..offset].chars().count() + 1)
}

fn floor_char_boundary(text: &str, offset: usize) -> usize {
    let mut o = offset.min(text.len());
    while !text.is_char_boundary(o) {
        o -= 1;
    }
    o
}

/// The dotted key (`controller.kp`, `winch[2].r0_m`, `model.literal_map`) of
/// the line holding byte `offset`: the current table header plus the key
/// before `=` (on this line or, inside a multi-line array, the last one
/// above); with `table_only`, just the table. A line-based reading, good
/// for the files this schema describes; `None` where no key applies.
fn key_at(text: &str, offset: usize, table_only: bool) -> Option<String> {
    let offset = floor_char_boundary(text, offset);
    let mut table: Option<String> = None;
    let mut key: Option<String> = None;
    let mut winches = 0usize;
    let mut start = 0usize;
    for line in text.split_inclusive('\n') {
        let end = start + line.len();
        let t = line.trim();
        let is_header = t.starts_with('[');
        if let Some(inner) = t.strip_prefix("[[") {
            let name = inner
                .split("]]")
                .next()
                .unwrap_or_default()
                .trim()
                .to_string();
            if name == "winch" {
                winches += 1;
                table = Some(format!("winch[{winches}]"));
            } else {
                table = Some(name);
            }
            key = None;
        } else if let Some(inner) = t.strip_prefix('[') {
            table = Some(
                inner
                    .split(']')
                    .next()
                    .unwrap_or_default()
                    .trim()
                    .to_string(),
            );
            key = None;
        } else if !t.starts_with('#') {
            if let Some((k, _)) = t.split_once('=') {
                key = Some(k.trim().trim_matches(|c| c == '"' || c == '\'').to_string());
            }
        }
        if offset < end || end == text.len() {
            if is_header || table_only {
                return table;
            }
            return match (table, key) {
                (Some(t), Some(k)) => Some(format!("{t}.{k}")),
                (None, Some(k)) => Some(k),
                (Some(t), None) => Some(t),
                (None, None) => None,
            };
        }
        start = end;
    }
    None
}

// ---------------------------------------------------------------------------
// Validation: raw -> model
// ---------------------------------------------------------------------------

/// A number as the error messages show it: TOML's `nan` and `inf`, plain
/// decimals in the usual range, exponent form outside it (`1e-5`).
pub fn format_number(v: f64) -> String {
    if v.is_nan() {
        "nan".to_string()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.to_string()
    } else if v == 0.0 || (1e-4..1e7).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn num(v: f64) -> String {
    format_number(v)
}

fn nums(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|&x| num(x)).collect();
    format!("[{}]", items.join(", "))
}

fn finite(key: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(key, format!("must be finite, got {}", num(v))))
    }
}

fn positive(key: &str, v: f64) -> Result<f64, ScenarioError> {
    if finite(key, v)? > 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("must be > 0, got {}", num(v))))
    }
}

fn non_negative(key: &str, v: f64) -> Result<f64, ScenarioError> {
    if finite(key, v)? >= 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("must be >= 0, got {}", num(v))))
    }
}

/// `v` rounded to 5 significant digits.
fn sig5(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return num(v);
    }
    let decimals = (4 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.decimals$}")
}

/// A drum's error with its lengths in mm and angles in rad, rounded to 5
/// significant digits.
fn winch_text(e: &WinchError) -> String {
    match e {
        WinchError::LengthOutOfRange {
            what,
            value,
            min,
            max,
        } => format!(
            "{what} = {} mm is outside the drum's range [{}, {}] mm",
            sig5(value * 1e3),
            sig5(min * 1e3),
            sig5(max * 1e3)
        ),
        WinchError::BelowAttachment { theta } => format!(
            "winch angle {} rad is below the attachment point (theta >= 0): the cable is fully unwound",
            sig5(*theta)
        ),
        WinchError::OverCapacity {
            theta,
            theta_max,
            layers,
        } => format!(
            "winch angle {} rad exceeds the drum capacity ({} rad, {layers} layers)",
            sig5(*theta),
            sig5(*theta_max)
        ),
        other => other.to_string(),
    }
}

/// `v` within the plausible range `[lo, hi]` of its key: values far
/// outside any real robot (`gear.efficiency = 1e-300`, `carrier.mass_kg =
/// 1e300`) would only overflow the equations to inf or NaN.
fn plausible(key: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ScenarioError> {
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(invalid(
            key,
            format!(
                "must lie in the plausible range [{}, {}], got {}",
                num(lo),
                num(hi),
                num(v)
            ),
        ))
    }
}

fn finite_all(key: &str, v: &[f64]) -> Result<(), ScenarioError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(invalid(key, format!("must be finite, got {}", nums(v))))
    }
}

/// A winch library error as a `winch[n].<key>` error.
fn winch_error(n: usize, e: WinchError) -> ScenarioError {
    let key = |k: &str| format!("winch[{n}].{k}");
    match e {
        WinchError::InvalidParameter {
            name,
            requirement,
            value,
        } => invalid(
            key(name),
            format!("must be {requirement}, got {}", num(value)),
        ),
        WinchError::GuideInsideDrum { guide_m, r_max_m } => invalid(
            key("guide_point_m"),
            format!(
                "is {guide_m:.4} m from the drum axis, inside the full drum \
                 (outermost moment arm {r_max_m:.4} m); it must be farther out"
            ),
        ),
        WinchError::NonFinite {
            what: "guide point",
            value,
        } => invalid(
            key("guide_point_m"),
            format!("must be finite, got {}", num(value)),
        ),
        other => invalid(format!("winch[{n}]"), format!("is invalid: {other}")),
    }
}

fn trajectory_error(e: TrajectoryError) -> ScenarioError {
    match e {
        TrajectoryError::InvalidParameter {
            name,
            requirement,
            value,
        } => invalid(name, format!("must be {requirement}, got {}", num(value))),
        TrajectoryError::CoincidentPoints { point } => invalid(
            "trajectory.end_m",
            format!(
                "equals trajectory.start_m = {}; a line needs distinct points",
                nums(&point)
            ),
        ),
        TrajectoryError::TooFewPoints { name, min, count } => {
            invalid(name, format!("needs at least {min} points, got {count}"))
        }
        TrajectoryError::Waypoint {
            name,
            index,
            reason,
        } => invalid(format!("{name}[{index}]"), reason),
        TrajectoryError::File { path, line, reason } => invalid(
            "trajectory.file",
            if line == 0 {
                format!("= \"{path}\" {reason}")
            } else {
                format!("= \"{path}\", line {line}: {reason}")
            },
        ),
        TrajectoryError::Infeasible { name, reason } => invalid(name, reason),
    }
}

/// What `[trajectory]` builds.
struct BuiltTrajectory {
    /// The reference motion.
    trajectory: Arc<dyn Trajectory>,
    /// Its point at `t = 0` \[m\], the initial carrier position.
    start: Vector3<f64>,
    /// Whether it is the straight line from `start_m` to `end_m`, whose
    /// errors name those keys.
    is_line: bool,
}

/// The workspace box as the error messages show it.
fn box_bounds(ws: &WorkspaceSection) -> String {
    format!(
        "the workspace box is 0 <= x <= {}, 0 <= y <= {}, -{} <= z < 0 m",
        num(ws.d_m),
        num(ws.s_m),
        num(ws.v_m)
    )
}

/// A point of the trajectory's data under `key`: finite, in the box, and not
/// on a cable's anchor.
fn trajectory_point(
    key: &str,
    p: [f64; 3],
    geometry: &Geometry,
    ws: &WorkspaceSection,
) -> Result<Vector3<f64>, ScenarioError> {
    finite_all(key, &p)?;
    let v = Vector3::from(p);
    let (lo, hi) = (geometry.lower(), geometry.upper());
    let point_mass_box =
        lo == Vector3::new(0.0, 0.0, -ws.v_m) && hi == Vector3::new(ws.d_m, ws.s_m, 0.0);
    if !geometry.contains(&v) && !point_mass_box {
        return Err(invalid(
            key,
            format!(
                "= {} m is outside the workspace box {} .. {} m (workspace.lower_m .. upper_m)",
                nums(&p),
                nums(lo.as_slice()),
                nums(hi.as_slice())
            ),
        ));
    }
    if !geometry.contains(&v) {
        return Err(invalid(
            key,
            format!(
                "= {} m is outside the workspace box 0 <= x <= {}, 0 <= y <= {}, -{} <= z < 0 m",
                nums(&p),
                num(ws.d_m),
                num(ws.s_m),
                num(ws.v_m)
            ),
        ));
    }
    if let Some(c) = geometry.degenerate_cable_at(&v) {
        return Err(invalid(
            key,
            format!(
                "= {} m puts cable {c}'s attachment on its anchor (a route of zero length, where the cable direction is undefined)",
                nums(&p)
            ),
        ));
    }
    Ok(v)
}

/// `[trajectory]`: the path and its time scaling, with the defaults that fit
/// the box. The paper's line with a trapezoid is a [`StraightLine`], as it
/// always was.
fn build_trajectory(
    tr: &TrajectorySection,
    ws: &WorkspaceSection,
    geometry: &Geometry,
) -> Result<BuiltTrajectory, ScenarioError> {
    let kind = tr.path.unwrap_or_default();
    let timing = tr.timing.unwrap_or(if kind == PathKind::File {
        TimingKind::Timed
    } else {
        TimingKind::Trapezoid
    });
    let point = |key: &str, p: [f64; 3]| trajectory_point(key, p, geometry, ws);
    if kind == PathKind::Line && timing == TimingKind::Trapezoid {
        let start = point("trajectory.start_m", tr.start_m)?;
        let end = point("trajectory.end_m", tr.end_m)?;
        positive("trajectory.v_max_m_per_s", tr.v_max_m_per_s)?;
        positive("trajectory.ramp_s", tr.ramp_s)?;
        let line =
            StraightLine::new(start, end, tr.v_max_m_per_s, tr.ramp_s).map_err(trajectory_error)?;
        return Ok(BuiltTrajectory {
            trajectory: Arc::new(line),
            start,
            is_line: true,
        });
    }
    let v_max = positive("trajectory.v_max_m_per_s", tr.v_max_m_per_s)?;
    let ramp = positive("trajectory.ramp_s", tr.ramp_s)?;
    let (lo, hi) = (geometry.lower(), geometry.upper());
    let point_mass_box =
        lo == Vector3::new(0.0, 0.0, -ws.v_m) && hi == Vector3::new(ws.d_m, ws.s_m, 0.0);
    // The box's extent `d x s x v` (a general box for a 3R3T platform).
    let (d, s, v) = (hi.x - lo.x, hi.y - lo.y, hi.z - lo.z);
    let waypoints = || -> Result<Vec<Vector3<f64>>, ScenarioError> {
        let given = tr.waypoints_m.clone().unwrap_or_else(|| {
            if point_mass_box {
                vec![
                    [0.3 * d, 0.3 * s, -0.6 * v],
                    [0.7 * d, 0.3 * s, -0.5 * v],
                    [0.7 * d, 0.7 * s, -0.4 * v],
                    [0.3 * d, 0.7 * s, -0.5 * v],
                ]
            } else {
                // The same square at fractions of a general box.
                let at = |f: [f64; 3]| [0, 1, 2].map(|c| lo[c] + f[c] * (hi[c] - lo[c]));
                vec![
                    at([0.3, 0.3, 0.4]),
                    at([0.7, 0.3, 0.5]),
                    at([0.7, 0.7, 0.6]),
                    at([0.3, 0.7, 0.5]),
                ]
            }
        });
        if given.len() < 2 {
            return Err(invalid(
                "trajectory.waypoints_m",
                format!("needs at least 2 points, got {}", given.len()),
            ));
        }
        given
            .iter()
            .enumerate()
            .map(|(i, p)| point(&format!("trajectory.waypoints_m[{}]", i + 1), *p))
            .collect()
    };
    let not_timed = || {
        invalid(
            "trajectory.timing",
            format!(
                "= \"timed\" takes the times from the data: use path = \"file\", or \"spline\" with times_s (path is \"{}\")",
                format!("{kind:?}").to_lowercase()
            ),
        )
    };
    let mut stops: Vec<f64> = Vec::new();
    let path: Arc<dyn TrajectoryPath> = match kind {
        PathKind::Line => {
            let start = point("trajectory.start_m", tr.start_m)?;
            let end = point("trajectory.end_m", tr.end_m)?;
            Arc::new(Line::new(start, end).map_err(trajectory_error)?)
        }
        PathKind::Waypoints => {
            let pts = waypoints()?;
            let interior = pts.len() - 2;
            let kinds: Vec<Waypoint> = match &tr.blend {
                Some(b) if b.len() != interior => {
                    return Err(invalid(
                        "trajectory.blend",
                        format!(
                            "has {} entries; it needs one per interior waypoint (all but the first and the last): {interior}",
                            b.len()
                        ),
                    ))
                }
                Some(b) => b
                    .iter()
                    .map(|&x| if x { Waypoint::Blend } else { Waypoint::Stop })
                    .collect(),
                None if tr.stop_at_waypoints == Some(true) => vec![Waypoint::Stop; interior],
                None => vec![Waypoint::Blend; interior],
            };
            let radius = positive(
                "trajectory.blend_radius_m",
                tr.blend_radius_m.unwrap_or(0.05 * d.min(s)),
            )?;
            let poly = Polyline::new(&pts, &kinds, radius).map_err(trajectory_error)?;
            stops = poly.stop_distances().to_vec();
            Arc::new(poly)
        }
        PathKind::Circle | PathKind::Helix => {
            let centre = tr.centre_m.unwrap_or(if point_mass_box {
                [0.5 * d, 0.5 * s, -0.5 * v]
            } else {
                [0, 1, 2].map(|c| 0.5 * (lo[c] + hi[c]))
            });
            finite_all("trajectory.centre_m", &centre)?;
            let normal = tr.normal.unwrap_or([0.0, 0.0, 1.0]);
            finite_all("trajectory.normal", &normal)?;
            let pitch = match (kind, tr.pitch_m) {
                (PathKind::Circle, Some(p)) if p != 0.0 => {
                    return Err(invalid(
                        "trajectory.pitch_m",
                        format!("= {} is for path = \"helix\"; a circle has none", num(p)),
                    ))
                }
                (PathKind::Circle, _) => 0.0,
                (_, p) => finite("trajectory.pitch_m", p.unwrap_or(0.1 * v))?,
            };
            Arc::new(
                Helix::new(
                    Vector3::from(centre),
                    positive(
                        "trajectory.radius_m",
                        tr.radius_m.unwrap_or(0.25 * d.min(s)),
                    )?,
                    Vector3::from(normal),
                    positive("trajectory.turns", tr.turns.unwrap_or(1.0))?,
                    pitch,
                )
                .map_err(trajectory_error)?,
            )
        }
        PathKind::Spline => {
            let pts = waypoints()?;
            let n = pts.len();
            let ends = match tr.spline_ends.unwrap_or_default() {
                SplineEndsKind::Natural => SplineEnds::Natural,
                SplineEndsKind::Clamped => SplineEnds::Clamped(
                    (pts[1] - pts[0]).normalize(),
                    (pts[n - 1] - pts[n - 2]).normalize(),
                ),
            };
            let spline = CubicSpline::new(&pts, ends).map_err(trajectory_error)?;
            if timing == TimingKind::Timed {
                let times = tr.times_s.as_ref().ok_or_else(|| {
                    invalid(
                        "trajectory.times_s",
                        "must be given for timing = \"timed\" with path = \"spline\": one time [s] per waypoint",
                    )
                })?;
                if times.len() != n {
                    return Err(invalid(
                        "trajectory.times_s",
                        format!(
                            "has {} entries; it needs one per waypoint: {n}",
                            times.len()
                        ),
                    ));
                }
                finite_all("trajectory.times_s", times)?;
                let scaling =
                    Timed::new(times, &spline.waypoint_distances()).map_err(trajectory_error)?;
                let traj = PathTrajectory::new(Arc::new(spline), Arc::new(scaling))
                    .map_err(trajectory_error)?;
                return finish(traj, geometry, ws);
            }
            Arc::new(spline)
        }
        PathKind::File => {
            let name = tr.file.as_ref().ok_or_else(|| {
                invalid(
                    "trajectory.file",
                    "must be given for path = \"file\": a CSV of rows t,x,y,z",
                )
            })?;
            let poses = file::read_csv(Path::new(name)).map_err(trajectory_error)?;
            for (k, p) in poses.points.iter().enumerate() {
                if !geometry.contains(p) {
                    return Err(invalid(
                        "trajectory.file",
                        format!(
                            "= \"{name}\": data row {} at {} m is outside the workspace box; {}",
                            k + 1,
                            nums(p.as_slice()),
                            box_bounds(ws)
                        ),
                    ));
                }
            }
            if timing == TimingKind::Timed {
                let traj = TimedSpline::new(&poses).map_err(trajectory_error)?;
                return finish(traj, geometry, ws);
            }
            let mut pts = poses.points.clone();
            pts.dedup();
            Arc::new(CubicSpline::new(&pts, SplineEnds::Natural).map_err(trajectory_error)?)
        }
    };
    // The time scaling, rest to rest between stops.
    let length = path.length();
    let mut bounds = vec![0.0];
    bounds.extend(stops.iter().copied());
    bounds.push(length);
    if let Some(t) = tr.duration_s {
        positive("trajectory.duration_s", t)?;
    }
    let part = |len: f64| -> Result<Arc<dyn TimeScaling>, ScenarioError> {
        let duration = tr.duration_s.map(|t| {
            if stops.is_empty() {
                t
            } else {
                t * len / length
            }
        });
        Ok(match timing {
            TimingKind::Trapezoid => {
                Arc::new(Trapezoid::new(len, v_max, ramp).map_err(trajectory_error)?)
            }
            TimingKind::SCurve => {
                let a = match tr.a_max_m_per_s2 {
                    Some(a) => positive("trajectory.a_max_m_per_s2", a)?,
                    None => v_max / ramp,
                };
                let j = match tr.j_max_m_per_s3 {
                    Some(j) => positive("trajectory.j_max_m_per_s3", j)?,
                    None => 4.0 * a / ramp,
                };
                Arc::new(SCurve::new(len, v_max, a, j, duration).map_err(trajectory_error)?)
            }
            TimingKind::Quintic => Arc::new(
                match duration {
                    Some(t) => Quintic::new(len, t),
                    None => Quintic::with_peak_speed(len, v_max),
                }
                .map_err(trajectory_error)?,
            ),
            TimingKind::Timed => return Err(not_timed()),
        })
    };
    let parts = bounds
        .windows(2)
        .map(|w| part(w[1] - w[0]))
        .collect::<Result<Vec<_>, _>>()?;
    let scaling: Arc<dyn TimeScaling> = if parts.len() == 1 {
        parts.into_iter().next().expect("one part")
    } else {
        Arc::new(Stops::new(parts))
    };
    let traj = PathTrajectory::new(path, scaling).map_err(trajectory_error)?;
    finish(traj, geometry, ws)
}

/// The built trajectory with its start point, checked like a given point,
/// and its sampled points checked against the box.
fn finish(
    traj: impl Trajectory + 'static,
    geometry: &Geometry,
    ws: &WorkspaceSection,
) -> Result<BuiltTrajectory, ScenarioError> {
    let start = trajectory_point("trajectory", traj.eval(0.0).p.into(), geometry, ws)?;
    for k in 0..=REACH_SAMPLES {
        let f = k as f64 / REACH_SAMPLES as f64;
        let p = traj.point_at_fraction(f);
        if !geometry.contains(&p) {
            return Err(invalid(
                "trajectory",
                format!(
                    "leaves the workspace box at {} m ({:.0}% along the path); {}",
                    nums(p.as_slice()),
                    100.0 * f,
                    box_bounds(ws)
                ),
            ));
        }
    }
    Ok(BuiltTrajectory {
        trajectory: Arc::new(traj),
        start,
        is_line: false,
    })
}

fn actuator_error(e: ActuatorError) -> ScenarioError {
    match e {
        ActuatorError::InvalidParameter {
            name,
            requirement,
            value,
        } => {
            let name = if name.contains('.') {
                name.to_string()
            } else {
                format!("gear.{name}")
            };
            invalid(name, format!("must be {requirement}, got {}", num(value)))
        }
    }
}

fn control_error(e: ControlError) -> ScenarioError {
    match e {
        ControlError::InvalidParameter {
            name,
            requirement,
            value,
        } => {
            let name = if name == "controller.u_max" {
                "controller.u_max_v"
            } else {
                name
            };
            invalid(name, format!("must be {requirement}, got {}", num(value)))
        }
        ControlError::GainCount { name, got, n } => invalid(
            name,
            format!("has {got} values, but the robot has {n} cables: give one value for all cables or one per cable"),
        ),
    }
}

impl Scenario {
    /// Upper estimate of the memory a recorded run takes \[bytes\]:
    /// `(duration_s / output_interval_s + 1) * size_of::<Sample>()`, rounded
    /// up; saturates at `u64::MAX` (and is 0 for non-finite inputs).
    pub fn estimated_trace_bytes(&self) -> u64 {
        let sim = &self.simulation;
        // A hair below the quotient, so that 6.3 / 0.001 = 6299.99.. and
        // 6300.00..1 both count 6300 intervals, as the output grid does.
        let samples = (sim.duration_s / sim.output_interval_s - 1e-9)
            .ceil()
            .max(0.0)
            + 1.0;
        // `as` saturates (and maps NaN to 0).
        (samples * std::mem::size_of::<Sample>() as f64) as u64
    }

    /// A reach error of the path, rounded, with the initial wound length
    /// that would fit the whole path (sampled at the reach points) when
    /// one does: shifting a drum's initial wound length by `d` shifts the
    /// taken-up length `w + lw` it needs at every point by about `d`.
    fn reach_text(
        &self,
        e: &KinematicsError,
        kin: &Kinematics,
        trajectory: &dyn Trajectory,
    ) -> String {
        let KinematicsError::Winch { winch, source } = e else {
            return e.to_string();
        };
        let text = format!("winch {winch}: {}", winch_text(source));
        let WinchError::LengthOutOfRange { min, max, .. } = source else {
            return text;
        };
        let i = winch - 1;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..=REACH_SAMPLES {
            let p = trajectory.point_at_fraction(k as f64 / REACH_SAMPLES as f64);
            let need = kin.lengths[i] - kin.geometry.rho(&p)[i];
            lo = lo.min(need);
            hi = hi.max(need);
        }
        let key = if self.cable.is_empty() {
            format!("winch[{winch}].initial_wound_m")
        } else {
            format!("cable[{winch}].initial_wound_m")
        };
        let wound = self.initial_wound(i);
        let (d_lo, d_hi) = (min - lo, max - hi);
        if !(d_lo.is_finite() && d_hi.is_finite()) {
            return text;
        }
        if d_lo > d_hi {
            return format!(
                "{text}; no {key} fits the whole path: it needs {} mm more cable than the drum's range",
                sig5((d_lo - d_hi) * 1e3)
            );
        }
        // The smallest change, kept 1 mm (or a quarter of the slack)
        // inside the range.
        let margin = (0.25 * (d_hi - d_lo)).min(1e-3);
        let d = 0.0f64.max(d_lo + margin).min(d_hi - margin);
        format!(
            "{text}; {key} = {} m (now {}) would fit the whole path",
            sig5(wound + d),
            sig5(wound)
        )
    }

    /// Number of cables: the `[[cable]]` tables, or 3 for the CPRRM.
    pub fn n_cables(&self) -> usize {
        if self.cable.is_empty() {
            3
        } else {
            self.cable.len()
        }
    }

    /// The `[[winch]]` table of cable `i` (0-based): its own, or the one
    /// shared by all.
    fn winch_table(&self, i: usize) -> usize {
        if self.winch.len() == 1 {
            0
        } else {
            i
        }
    }

    /// The drums, one per cable, checked. Needs only the `[[winch]]` (and
    /// `[[cable]]`) tables, so that a file holding only those (and `name`)
    /// serves the `cprrm winch` command.
    ///
    /// Checks: three tables for the CPRRM, one or one per cable otherwise;
    /// `r0_m` and `cable_diameter_m` finite and positive; `guide_point_m`
    /// finite and outside the full drum; `layers` in range;
    /// `initial_wound_m` finite, positive and within the drum's capacity.
    pub fn winch_models(&self) -> Result<Vec<Arc<dyn Winch>>, ScenarioError> {
        let n = self.n_cables();
        if self.cable.is_empty() && self.winch.len() != 3 {
            return Err(invalid(
                "winch",
                format!(
                    "must have exactly 3 [[winch]] tables (winch i drives cable i), got {}",
                    self.winch.len()
                ),
            ));
        }
        if !self.cable.is_empty() && self.winch.len() != 1 && self.winch.len() != n {
            return Err(invalid(
                "winch",
                format!(
                    "must have 1 [[winch]] table (shared by all cables) or one per [[cable]] ({n}), got {}",
                    self.winch.len()
                ),
            ));
        }
        (0..n).map(|i| self.winch_model(i)).collect()
    }

    /// Drum of cable `i` (0-based) with its initial wound length checked.
    fn winch_model(&self, i: usize) -> Result<Arc<dyn Winch>, ScenarioError> {
        let w = &self.winch[self.winch_table(i)];
        let n = self.winch_table(i) + 1;
        let key = |k: &str| {
            if k == "initial_wound_m"
                && self
                    .cable
                    .get(i)
                    .is_some_and(|c| c.initial_wound_m.is_some())
            {
                format!("cable[{}].{k}", i + 1)
            } else {
                format!("winch[{n}].{k}")
            }
        };
        positive(&key("r0_m"), w.r0_m)?;
        positive(&key("cable_diameter_m"), w.cable_diameter_m)?;
        finite_all(&key("guide_point_m"), &w.guide_point_m)?;
        if w.layers == 0 {
            return Err(invalid(key("layers"), "must be >= 1, got 0"));
        }
        let wound = positive(&key("initial_wound_m"), self.initial_wound(i))?;
        let drum: Arc<dyn Winch> = match w.kind {
            WinchKind::TwoCylinder => Arc::new(
                TwoCylinderWinch::new(w.r0_m, w.cable_diameter_m, w.guide_point_m, w.layers)
                    .map_err(|e| winch_error(n, e))?,
            ),
            WinchKind::MultiLayer => Arc::new(
                MultiLayerDrum::new(w.r0_m, w.cable_diameter_m, w.guide_point_m, w.layers)
                    .map_err(|e| winch_error(n, e))?,
            ),
            WinchKind::SingleLayer => Arc::new(
                SingleLayerDrum::new(w.r0_m, w.guide_point_m, w.layers)
                    .map_err(|e| winch_error(n, e))?,
            ),
        };
        let capacity = drum
            .eval(drum.theta_max())
            .map_err(|e| winch_error(n, e))?
            .s;
        if wound > capacity {
            return Err(invalid(
                key("initial_wound_m"),
                format!(
                    "must be <= the drum's capacity {capacity:.6} m ({} layers), got {}",
                    w.layers,
                    num(wound)
                ),
            ));
        }
        Ok(drum)
    }

    /// `initial_wound_m` of cable `i` (0-based), with its default.
    fn initial_wound(&self, i: usize) -> f64 {
        self.cable
            .get(i)
            .and_then(|c| c.initial_wound_m)
            .or(self.winch[self.winch_table(i)].initial_wound_m)
            .unwrap_or(PAPER_INITIAL_WOUND_M[i.min(2)])
    }

    /// The frame: the CPRRM box and routes, or the `[[cable]]` routes in the
    /// box. Checks the pattern, finiteness and the cable count.
    fn geometry(&self) -> Result<Geometry, ScenarioError> {
        let ws = &self.workspace;
        positive("workspace.d_m", ws.d_m)?;
        positive("workspace.s_m", ws.s_m)?;
        positive("workspace.v_m", ws.v_m)?;
        if self.robot.pattern == PatternKind::R3T3 {
            return Ok(self.platform_robot()?.kin.geometry);
        }
        self.check_point_mass_keys()?;
        if self.cable.is_empty() {
            return Geometry::cprrm(ws.d_m, ws.s_m, ws.v_m)
                .map_err(|e| invalid("workspace", e.to_string()));
        }
        if self.cable.len() < DOF_3T {
            return Err(invalid(
                "cable",
                format!(
                    "has {} [[cable]] tables, fewer than the {DOF_3T} degrees of freedom of a 3T (point-mass) carrier; a cable robot needs at least as many cables as degrees of freedom",
                    self.cable.len()
                ),
            ));
        }
        let routes = self.routes()?;
        let lower = Vector3::new(0.0, 0.0, -ws.v_m);
        let upper = Vector3::new(ws.d_m, ws.s_m, 0.0);
        Geometry::general(routes, lower, upper, DOF_3T).map_err(|e| invalid("cable", e.to_string()))
    }

    /// The `[[cable]]` routes, checked: an anchor each, finite points.
    fn routes(&self) -> Result<Vec<Route>, ScenarioError> {
        let mut routes = Vec::with_capacity(self.cable.len());
        for (i, c) in self.cable.iter().enumerate() {
            let key = |k: &str| format!("cable[{}].{k}", i + 1);
            let anchor = c.anchor_m.ok_or_else(|| {
                invalid(
                    key("anchor_m"),
                    "is required (the frame anchor [x, y, z] in m)",
                )
            })?;
            finite_all(&key("anchor_m"), &anchor)?;
            if let Some(e) = c.ring_end_m {
                finite_all(&key("ring_end_m"), &e)?;
            }
            let b = c.attachment_m.unwrap_or([0.0; 3]);
            finite_all(&key("attachment_m"), &b)?;
            routes.push(Route {
                anchor_m: Vector3::from(anchor),
                ring_end_m: c.ring_end_m.map(Vector3::from),
                attachment_m: Vector3::from(b),
            });
        }
        Ok(routes)
    }

    /// Tension limits `(lo, hi)` \[N\] per cable, checked: finite,
    /// `0 <= lo <= hi`.
    pub fn tension_limits(&self) -> Result<Vec<(f64, f64)>, ScenarioError> {
        let t = &self.tension;
        non_negative("tension.min_n", t.min_n)?;
        finite("tension.max_n", t.max_n)?;
        if t.min_n > t.max_n {
            return Err(invalid(
                "tension.min_n",
                format!(
                    "= {} N must be <= tension.max_n = {} N",
                    num(t.min_n),
                    num(t.max_n)
                ),
            ));
        }
        (0..self.n_cables())
            .map(|i| {
                let c = self.cable.get(i);
                let lo = c.and_then(|c| c.tension_min_n).unwrap_or(t.min_n);
                let hi = c.and_then(|c| c.tension_max_n).unwrap_or(t.max_n);
                let key = |k: &str| format!("cable[{}].{k}", i + 1);
                non_negative(&key("tension_min_n"), lo)?;
                finite(&key("tension_max_n"), hi)?;
                if lo > hi {
                    return Err(invalid(
                        key("tension_min_n"),
                        format!(
                            "= {} N must be <= the cable's largest tension {} N (tension limits with lo > hi)",
                            num(lo),
                            num(hi)
                        ),
                    ));
                }
                Ok((lo, hi))
            })
            .collect()
    }

    /// The `[motor]` and `[gear]` sections of cable `i` (0-based): the
    /// shared ones with the cable's overrides merged in.
    fn drive_sections(&self, i: usize) -> Result<(MotorSection, GearSection), ScenarioError> {
        let Some(c) = self.cable.get(i) else {
            return Ok((self.motor, self.gear));
        };
        fn merged<T: Serialize + serde::de::DeserializeOwned>(
            base: &T,
            over: &Option<toml::Table>,
            key: &str,
        ) -> Result<T, ScenarioError> {
            let Some(over) = over else {
                // The shared section, unchanged.
                return toml::Table::try_from(base)
                    .ok()
                    .and_then(|t| toml::Value::Table(t).try_into().ok())
                    .ok_or_else(|| invalid(key, "cannot be read"));
            };
            let mut t = toml::Table::try_from(base).map_err(|e| invalid(key, e.to_string()))?;
            for (k, v) in over {
                t.insert(k.clone(), v.clone());
            }
            toml::Value::Table(t)
                .try_into()
                .map_err(|e: toml::de::Error| invalid(key, one_line(e.message())))
        }
        let n = i + 1;
        Ok((
            merged(&self.motor, &c.motor, &format!("cable[{n}].motor"))?,
            merged(&self.gear, &c.gear, &format!("cable[{n}].gear"))?,
        ))
    }

    /// The drive of cable `i` (0-based), checked; errors name the shared
    /// key (`motor.resistance_ohm`) or the cable's override
    /// (`cable[2].motor.resistance_ohm`).
    fn drive(&self, i: usize) -> Result<Drive, ScenarioError> {
        let (m, g) = self.drive_sections(i)?;
        let over = |sec: &str, k: &str| -> String {
            let c = self.cable.get(i);
            let has = match sec {
                "motor" => c
                    .and_then(|c| c.motor.as_ref())
                    .is_some_and(|t| t.contains_key(k)),
                _ => c
                    .and_then(|c| c.gear.as_ref())
                    .is_some_and(|t| t.contains_key(k)),
            };
            if has {
                format!("cable[{}].{sec}.{k}", i + 1)
            } else {
                format!("{sec}.{k}")
            }
        };
        let motor = DcMotor {
            resistance_ohm: positive(&over("motor", "resistance_ohm"), m.resistance_ohm)?,
            torque_constant_nm_per_a: positive(
                &over("motor", "torque_constant_nm_per_a"),
                m.torque_constant_nm_per_a,
            )?,
            back_emf_v_s_per_rad: positive(
                &over("motor", "back_emf_v_s_per_rad"),
                m.back_emf_v_s_per_rad,
            )?,
            rotor_inertia_kg_m2: positive(
                &over("motor", "rotor_inertia_kg_m2"),
                m.rotor_inertia_kg_m2,
            )?,
            viscous_friction_nm_s_per_rad: non_negative(
                &over("motor", "viscous_friction_nm_s_per_rad"),
                m.viscous_friction_nm_s_per_rad,
            )?,
            rated_voltage_v: positive(&over("motor", "rated_voltage_v"), m.rated_voltage_v)?,
            rated_current_a: positive(&over("motor", "rated_current_a"), m.rated_current_a)?,
            rated_speed_rad_per_s: positive(
                &over("motor", "rated_speed_rad_per_s"),
                m.rated_speed_rad_per_s,
            )?,
            rated_continuous_current_a: m
                .rated_continuous_current_a
                .map(|a| positive(&over("motor", "rated_continuous_current_a"), a))
                .transpose()?,
        };
        positive(&over("gear", "ratio"), g.ratio)?;
        let eta = finite(&over("gear", "efficiency"), g.efficiency)?;
        if !(eta > 0.0 && eta <= 1.0) {
            return Err(invalid(
                over("gear", "efficiency"),
                format!("must be in (0, 1], got {}", num(eta)),
            ));
        }
        non_negative(&over("gear", "drum_inertia_kg_m2"), g.drum_inertia_kg_m2)?;
        for (sec, k, v, (lo, hi)) in [
            ("motor", "resistance_ohm", motor.resistance_ohm, (1e-6, 1e6)),
            (
                "motor",
                "torque_constant_nm_per_a",
                motor.torque_constant_nm_per_a,
                (1e-6, 1e3),
            ),
            (
                "motor",
                "back_emf_v_s_per_rad",
                motor.back_emf_v_s_per_rad,
                (1e-6, 1e3),
            ),
            (
                "motor",
                "rotor_inertia_kg_m2",
                motor.rotor_inertia_kg_m2,
                (1e-12, 1e3),
            ),
            (
                "motor",
                "viscous_friction_nm_s_per_rad",
                motor.viscous_friction_nm_s_per_rad,
                (0.0, 1e6),
            ),
            (
                "motor",
                "rated_voltage_v",
                motor.rated_voltage_v,
                (1e-3, 1e6),
            ),
            (
                "motor",
                "rated_current_a",
                motor.rated_current_a,
                (1e-6, 1e6),
            ),
            (
                "motor",
                "rated_speed_rad_per_s",
                motor.rated_speed_rad_per_s,
                (1e-3, 1e7),
            ),
            ("gear", "ratio", g.ratio, (1e-3, 1e5)),
            ("gear", "efficiency", g.efficiency, (0.01, 1.0)),
            (
                "gear",
                "drum_inertia_kg_m2",
                g.drum_inertia_kg_m2,
                (0.0, 1e6),
            ),
        ] {
            plausible(&over(sec, k), v, lo, hi)?;
        }
        let drive = Drive {
            motor,
            gear: Gear {
                ratio: g.ratio,
                efficiency: g.efficiency,
            },
            drum_inertia_kg_m2: g.drum_inertia_kg_m2,
        };
        drive.validate().map_err(actuator_error)?;
        Ok(drive)
    }

    /// The controller of `[controller]` for `n` cables with the voltage
    /// clamp defaulting to `rated` \[V\], and its sampling. Checks the gains
    /// (values and count), the task gains, the control period (> 0 when
    /// given) and the voltage resolution.
    #[allow(clippy::type_complexity)]
    pub fn controller_model(
        &self,
        n: usize,
        rated: f64,
    ) -> Result<
        (
            Arc<dyn crate::control::Controller>,
            Option<crate::control::SampledData>,
        ),
        ScenarioError,
    > {
        use crate::control::{ComputedTorque, PidFeedforward, PidGains, TaskGains};
        let c = &self.controller;
        let u_max = match c.u_max_v {
            Some(u) => positive("controller.u_max_v", u)?,
            None => rated,
        };
        let (kp, ki, kd) = (c.kp.values(), c.ki.values(), c.kd.values());
        for (key, v) in [
            ("controller.kp", &kp),
            ("controller.ki", &ki),
            ("controller.kd", &kd),
        ] {
            if v.len() != 1 && v.len() != n {
                return Err(invalid(
                    key,
                    format!(
                        "has {} values, but the robot has {n} cables: give one value for all cables or one per cable",
                        v.len()
                    ),
                ));
            }
            for x in v {
                if key == "controller.kp" {
                    positive(key, *x)?;
                } else {
                    non_negative(key, *x)?;
                }
            }
        }
        let m = kp.len().max(ki.len()).max(kd.len());
        let pick = |v: &Vec<f64>, i: usize| if v.len() == 1 { v[0] } else { v[i] };
        let pid = crate::control::Pid {
            gains: (0..m)
                .map(|i| PidGains {
                    kp: pick(&kp, i),
                    ki: pick(&ki, i),
                    kd: pick(&kd, i),
                })
                .collect(),
            u_max,
        };
        pid.validate().map_err(control_error)?;
        pid.check_count(n).map_err(control_error)?;
        let limits = self.tension_limits()?;
        let limits = crate::tension::TensionLimits::new(
            limits.iter().map(|l| l.0).collect::<Vec<_>>().into(),
            limits.iter().map(|l| l.1).collect::<Vec<_>>().into(),
        )
        .map_err(|e| invalid("tension", e.to_string()))?;
        let method = c.tension_method.method();
        let controller: Arc<dyn crate::control::Controller> = match c.kind {
            ControllerKind::Pid => Arc::new(pid),
            ControllerKind::PidFeedforward => Arc::new(PidFeedforward {
                pid,
                method,
                limits,
            }),
            ControllerKind::ComputedTorque => Arc::new(ComputedTorque {
                gains: TaskGains {
                    kp_per_s2: positive("controller.kp_task_per_s2", c.kp_task_per_s2)?,
                    kd_per_s: non_negative("controller.kd_task_per_s", c.kd_task_per_s)?,
                    ki_per_s3: non_negative("controller.ki_task_per_s3", c.ki_task_per_s3)?,
                },
                method,
                limits,
                u_max,
                dof: geometry_dof(self.robot.pattern == PatternKind::R3T3),
            }),
        };
        let sampling = match c.period_s {
            None => None,
            Some(h) => {
                let h = finite("controller.period_s", h)?;
                if !(h > 0.0) {
                    return Err(invalid(
                        "controller.period_s",
                        format!("must be > 0 (omit it for continuous time), got {}", num(h)),
                    ));
                }
                if h > self.simulation.duration_s {
                    return Err(invalid(
                        "controller.period_s",
                        format!(
                            "= {} s is longer than simulation.duration_s = {} s",
                            num(h),
                            num(self.simulation.duration_s)
                        ),
                    ));
                }
                Some(crate::control::SampledData {
                    period_s: h,
                    encoder_counts_per_turn: c.encoder_counts_per_turn,
                    voltage_resolution_v: non_negative(
                        "controller.voltage_resolution_v",
                        c.voltage_resolution_v,
                    )?,
                    delay: c.delay,
                })
            }
        };
        Ok((controller, sampling))
    }

    /// Check every value and build the simulation model. This is the only
    /// place a scenario is validated; the first problem found (in the order
    /// of the file) is returned, naming its key, e.g.
    /// `winch[2].cable_diameter_m must be > 0, got -0.001`.
    ///
    /// Checks, besides the per-key ranges documented on each field:
    /// finiteness everywhere (TOML allows `nan` and `inf`); exactly three
    /// winches and initial wound lengths within the drums
    /// ([`Scenario::winch_models`]); the trajectory's data points and sampled
    /// path points inside the box and reachable by the drums; `model.cable = "elastic"` not combined with
    /// `model.formulation = "paper"`; `output_interval_s <= duration_s`; and
    /// the trace estimate ([`Scenario::estimated_trace_bytes`]) within
    /// `simulation.max_trace_mib`.
    pub fn build(&self) -> Result<Model, ScenarioError> {
        // [workspace], [robot], [[cable]]; [platform] for a 6-DOF robot
        let ws = &self.workspace;
        let robot = match self.robot.pattern {
            PatternKind::R3T3 => Some(self.platform_robot()?),
            PatternKind::T3 => None,
        };
        let geometry = match &robot {
            Some(r) => r.kin.geometry.clone(),
            None => self.geometry()?,
        };
        let n = geometry.n();
        let is_cprrm = geometry.is_cprrm();
        let limits = self.tension_limits()?;

        // [carrier] (a platform's mass and gravity are [platform]'s)
        let carrier = match &robot {
            Some(r) => Carrier {
                mass_kg: r.platform.mass_kg(),
                gravity_m_per_s2: r.gravity_m_per_s2,
            },
            None => Carrier {
                mass_kg: plausible(
                    "carrier.mass_kg",
                    positive("carrier.mass_kg", self.carrier.mass_kg)?,
                    1e-6,
                    1e6,
                )?,
                gravity_m_per_s2: plausible(
                    "carrier.gravity_m_per_s2",
                    non_negative("carrier.gravity_m_per_s2", self.carrier.gravity_m_per_s2)?,
                    0.0,
                    1e3,
                )?,
            },
        };

        // [[winch]]
        let winches = self.winch_models()?;

        // [motor], [gear], with the per-cable overrides
        let drives = (0..n)
            .map(|i| self.drive(i))
            .collect::<Result<Vec<_>, _>>()?;
        let rated = drives
            .iter()
            .map(|d| d.motor.rated_voltage_v)
            .fold(f64::INFINITY, f64::min);

        // [controller]
        let (controller, sampling) = self.controller_model(n, rated)?;

        // [trajectory]
        let BuiltTrajectory {
            trajectory,
            start,
            is_line,
        } = build_trajectory(&self.trajectory, ws, &geometry)?;

        // [model]
        let md = &self.model;
        let formulation = md.formulation;
        let lm = &md.literal_map;
        non_negative("model.literal_map.eps_m_per_s", lm.eps_m_per_s)?;
        let cond_max = finite("model.literal_map.cond_max", lm.cond_max)?;
        if cond_max < 1.0 {
            return Err(invalid(
                "model.literal_map.cond_max",
                format!(
                    "must be >= 1 (a condition number is never below 1), got {}",
                    num(cond_max)
                ),
            ));
        }
        let literal = LiteralMap {
            pd_source: lm.pd_source,
            eps_m_per_s: lm.eps_m_per_s,
            cond_max,
        };
        let el = &md.elastic;
        let elastic = ElasticCable {
            ea_n: plausible(
                "model.elastic.ea_n",
                positive("model.elastic.ea_n", el.ea_n)?,
                1e-3,
                1e12,
            )?,
            damping_time_s: non_negative("model.elastic.damping_time_s", el.damping_time_s)?,
        };
        if formulation == Formulation::Paper && !geometry.is_cprrm() {
            return Err(invalid(
                "model.formulation",
                format!(
                    "= \"paper\" (the literal eq. (41) torque map) is defined only for the paper's 3-cable CPRRM; this robot has {n} [[cable]] tables: use \"exact\" or \"paper-vw\""
                ),
            ));
        }
        if md.rigid_state == RigidState::WinchAngles && n != 3 {
            return Err(invalid(
                "model.rigid_state",
                format!("= \"winch-angles\" needs exactly 3 cables (a square A), this robot has {n}: use \"carrier\" or \"auto\""),
            ));
        }
        if md.rigid_state == RigidState::Carrier && formulation == Formulation::Paper {
            return Err(invalid(
                "model.rigid_state",
                "= \"carrier\" cannot be combined with model.formulation = \"paper\": the literal eq. (41) map is written in winch angles; use \"winch-angles\" or \"auto\"",
            ));
        }
        let cable = match md.cable {
            CableKind::Rigid => CableModel::Rigid,
            CableKind::Elastic if formulation == Formulation::Paper => {
                return Err(invalid(
                    "model.cable",
                    "= \"elastic\" cannot be combined with model.formulation = \"paper\": \
                     the literal eq. (41) map needs rigid cables; use formulation \"exact\" or \"paper-vw\"",
                ))
            }
            CableKind::Elastic => CableModel::Elastic(elastic),
        };

        // [simulation]
        let sim = &self.simulation;
        let duration = positive("simulation.duration_s", sim.duration_s)?;
        let interval = positive("simulation.output_interval_s", sim.output_interval_s)?;
        if interval > duration {
            return Err(invalid(
                "simulation.output_interval_s",
                format!(
                    "must be <= simulation.duration_s = {} s, got {}",
                    num(duration),
                    num(interval)
                ),
            ));
        }
        let rk4_step = positive("simulation.rk4_step_s", sim.rk4_step_s)?;
        let rk4_steps = duration / rk4_step;
        if sim.method == MethodKind::Rk4 && rk4_steps > MAX_RK4_STEPS {
            return Err(invalid(
                "simulation.rk4_step_s",
                format!(
                    "= {} s over simulation.duration_s = {} s means {:.3e} rk4 steps, more than the limit of {:e}: raise rk4_step_s to at least {} s (or use method = \"dopri5\")",
                    num(rk4_step),
                    num(duration),
                    rk4_steps,
                    MAX_RK4_STEPS,
                    num(duration / MAX_RK4_STEPS)
                ),
            ));
        }
        let rtol = positive("simulation.rtol", sim.rtol)?;
        let atol = positive("simulation.atol", sim.atol)?;
        let max_step = positive("simulation.max_step_s", sim.max_step_s)?;
        let h_min = DpOptions::default().h_min;
        if max_step < h_min {
            return Err(invalid(
                "simulation.max_step_s",
                format!(
                    "must be >= the integrator's smallest step {} s, got {}",
                    num(h_min),
                    num(max_step)
                ),
            ));
        }
        let tracking_limit = positive("simulation.tracking_limit_m", sim.tracking_limit_m)?;
        if sim.max_steps == 0 {
            return Err(invalid("simulation.max_steps", "must be >= 1, got 0"));
        }
        if sim.max_trace_mib == 0 {
            return Err(invalid("simulation.max_trace_mib", "must be >= 1, got 0"));
        }
        let bytes = self.estimated_trace_bytes();
        if bytes > sim.max_trace_mib.saturating_mul(1 << 20) {
            return Err(invalid(
                "simulation.duration_s",
                format!(
                    "= {} s at simulation.output_interval_s = {} s needs a trace of about {:.0} MiB, \
                     more than simulation.max_trace_mib = {}",
                    num(duration),
                    num(interval),
                    bytes as f64 / (1u64 << 20) as f64,
                    sim.max_trace_mib
                ),
            ));
        }
        let method = match sim.method {
            MethodKind::Rk4 => Method::Rk4 { h: rk4_step },
            MethodKind::Dopri5 => Method::DormandPrince(DpOptions {
                rtol,
                atol,
                h_max: max_step,
                max_steps: usize::try_from(sim.max_steps).unwrap_or(usize::MAX),
                ..DpOptions::default()
            }),
        };

        // Calibration and reach.
        let wound0: Vec<f64> = (0..n).map(|i| self.initial_wound(i)).collect();
        let platform = match &robot {
            Some(r) => {
                let sec = self.platform.as_ref().expect("checked by platform_robot");
                let q0 = pf::rotation_from_angles(sec.orientation_rad);
                let orientation = match sec.orientation_end_rad {
                    None => OrientationProfile::Constant(q0),
                    Some(end) => {
                        finite_all("platform.orientation_end_rad", &end)?;
                        OrientationProfile::slerp(q0, pf::rotation_from_angles(end))
                    }
                };
                let limit = positive("simulation.tracking_limit_rad", sim.tracking_limit_rad)?;
                Some(PlatformBody {
                    body: RigidBody {
                        platform: r.platform.clone(),
                        gravity_m_per_s2: r.gravity_m_per_s2,
                    },
                    orientation,
                    tracking_limit_rad: limit,
                })
            }
            None => None,
        };
        let kin_error = |e: KinematicsError| match e {
            KinematicsError::Winch { winch, source } => invalid(
                if self.cable.is_empty() {
                    format!("winch[{winch}].initial_wound_m")
                } else {
                    format!("cable[{winch}].initial_wound_m")
                },
                format!("is invalid: {}", winch_text(&source)),
            ),
            other => invalid(
                "trajectory.start_m",
                format!("cannot be the initial pose: {other}"),
            ),
        };
        let (kin, theta0) = match &platform {
            Some(pb) => {
                let pose0 = Pose::new(start, pb.orientation.start());
                pf::check_regular(&geometry, &pose0).map_err(|e| {
                    invalid(
                        "trajectory.start_m",
                        format!(
                            "= {} m cannot be the initial pose: {e}",
                            nums(start.as_slice())
                        ),
                    )
                })?;
                pf::calibrate(geometry, winches, formulation.accounting(), &pose0, &wound0)
                    .map_err(|e| match e {
                        PlatformError::Kinematics(k) => kin_error(k),
                        other => invalid(
                            "trajectory.start_m",
                            format!("cannot be the initial pose: {other}"),
                        ),
                    })?
            }
            None => {
                Kinematics::calibrate(geometry, winches, formulation.accounting(), &start, &wound0)
                    .map_err(kin_error)?
            }
        };
        for k in 0..=REACH_SAMPLES {
            let f = k as f64 / REACH_SAMPLES as f64;
            let p = trajectory.point_at_fraction(f);
            let reach = match &platform {
                Some(pb) => {
                    let pose = Pose::new(p, pb.orientation.eval(f, 0.0, 0.0).q);
                    kin.check_box(&p)
                        .and_then(|()| kin.angles_for_free_lengths(&pf::rho(&kin.geometry, &pose)))
                }
                None => kin.ik(&p),
            };
            if let Err(e) = reach {
                let at = nums(p.as_slice());
                let e = self.reach_text(&e, &kin, trajectory.as_ref());
                return Err(if k == REACH_SAMPLES && is_line {
                    invalid(
                        "trajectory.end_m",
                        format!("= {at} m is out of the drums' reach: {e}"),
                    )
                } else {
                    invalid(
                        "trajectory",
                        format!(
                            "leaves the drums' reach at {at} m ({:.0}% along the {}): {e}",
                            100.0 * f,
                            if is_line { "line" } else { "path" }
                        ),
                    )
                });
            }
        }

        let start_rule = match sim.start.unwrap_or(if is_cprrm {
            StartKind::Rest
        } else {
            StartKind::Equilibrium
        }) {
            StartKind::Rest => Start::Rest,
            StartKind::Equilibrium => Start::Equilibrium {
                limits: crate::tension::TensionLimits::new(
                    limits.iter().map(|l| l.0).collect::<Vec<_>>().into(),
                    limits.iter().map(|l| l.1).collect::<Vec<_>>().into(),
                )
                .map_err(|e| invalid("tension", e.to_string()))?,
                method: if n == geometry_dof(platform.is_some()) {
                    crate::tension::Method::Unique
                } else {
                    self.controller.tension_method.method()
                },
            },
        };
        let dynamics = Dynamics::new(kin, carrier, drives, formulation, literal);
        let sensors = self.sensors(n)?;
        let (controller_dynamics, controller_platform) =
            self.controller_belief(&dynamics, platform.as_ref().map(|pb| &pb.body))?;
        Ok(Model {
            platform,
            controller_platform,
            start: start_rule,
            dynamics,
            controller_dynamics,
            sensors,
            cable,
            rigid_state: md.rigid_state,
            trajectory,
            controller,
            sampling,
            p0: start,
            theta0,
            t_end_s: duration,
            dt_out_s: interval,
            method,
            rated_voltage_v: rated,
            tracking_limit_m: tracking_limit,
            tension_limits_n: self.tension_limits()?,
            severities: self.verdict,
            interference: self.interference_spec()?,
        })
    }
}

/// Merge `over` into `base`, key by key; tables merge recursively, any
/// other value replaces the base's.
fn merge_table(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_table(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// The table at `path` in `root`, created empty where missing.
fn table_at<'a>(root: &'a mut toml::Table, path: &[&str]) -> Option<&'a mut toml::Table> {
    let mut t = root;
    for k in path {
        t = t
            .entry((*k).to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()?;
    }
    Some(t)
}

impl Scenario {
    /// The scenario as the controller believes it: this one with the
    /// `[controller.model]` overrides applied (and no controller model of
    /// its own). Errors name the `controller.model` key.
    pub fn controller_scenario(&self) -> Result<Scenario, ScenarioError> {
        let m = &self.controller.model;
        let mut root = toml::Table::try_from(self)
            .map_err(|e| invalid("controller.model", format!("cannot be applied: {e}")))?;
        if let Some(toml::Value::Table(c)) = root.get_mut("controller") {
            c.remove("model");
        }
        if m.platform.is_some() && self.platform.is_none() {
            return Err(invalid(
                "controller.model.platform",
                "is given, but the scenario has no [platform] (a 3T robot's body is [carrier])",
            ));
        }
        for (path, over) in [
            (&["carrier"][..], &m.carrier),
            (&["platform"][..], &m.platform),
            (&["motor"][..], &m.motor),
            (&["gear"][..], &m.gear),
            (&["model", "elastic"][..], &m.elastic),
        ] {
            if let Some(over) = over {
                let key = format!("controller.model.{}", path[path.len() - 1]);
                let t =
                    table_at(&mut root, path).ok_or_else(|| invalid(&key, "cannot be applied"))?;
                merge_table(t, over);
            }
        }
        if !m.cable.is_empty() {
            if m.cable.len() != self.cable.len() {
                return Err(invalid(
                    "controller.model.cable",
                    format!(
                        "has {} tables, but the scenario has {} [[cable]] tables: give one per cable (an empty table keeps a cable's values)",
                        m.cable.len(),
                        self.cable.len()
                    ),
                ));
            }
            if let Some(toml::Value::Array(items)) = root.get_mut("cable") {
                for (item, over) in items.iter_mut().zip(&m.cable) {
                    if let Some(t) = item.as_table_mut() {
                        merge_table(t, over);
                    }
                }
            }
        }
        if !m.winch.is_empty() {
            if m.winch.len() != self.winch.len() {
                return Err(invalid(
                    "controller.model.winch",
                    format!(
                        "has {} tables, but the scenario has {} [[winch]] tables: give one per winch table",
                        m.winch.len(),
                        self.winch.len()
                    ),
                ));
            }
            if let Some(toml::Value::Array(items)) = root.get_mut("winch") {
                for (item, over) in items.iter_mut().zip(&m.winch) {
                    if let Some(t) = item.as_table_mut() {
                        merge_table(t, over);
                    }
                }
            }
        }
        let mut sc: Scenario =
            toml::Value::Table(root)
                .try_into()
                .map_err(|e: toml::de::Error| {
                    invalid(
                        "controller.model",
                        format!("cannot be applied: {}", one_line(e.message())),
                    )
                })?;
        if let Some(scale) = &m.drum_radius_scale {
            let key = "controller.model.drum_radius_scale";
            let n = self.n_cables();
            let v = scale.values();
            if v.len() != 1 && v.len() != n {
                return Err(invalid(
                    key,
                    format!(
                        "has {} values, but the robot has {n} cables: give one value for all cables or one per cable",
                        v.len()
                    ),
                ));
            }
            for x in &v {
                plausible(key, positive(key, *x)?, 0.1, 10.0)?;
            }
            if sc.winch.len() == 1 && v.len() > 1 {
                sc.winch = vec![sc.winch[0]; n];
            }
            for (i, w) in sc.winch.iter_mut().enumerate() {
                w.r0_m *= if v.len() == 1 { v[0] } else { v[i] };
            }
        }
        Ok(sc)
    }

    /// For a robustness study (`cprrm sweep --plant-only`): hold what the
    /// controller believes of the plant key `key` (as for
    /// [`Scenario::set`]: `carrier.mass_kg`, `winch.r0_m`,
    /// `cable[2].motor.resistance_ohm`, ...) at this scenario's value, by
    /// writing that value into `[controller.model]`, so that setting `key`
    /// afterwards changes the plant only. Returns `false`, changing
    /// nothing, when `key` is not a plant key (`controller.kp`,
    /// `trajectory.*`, ...).
    ///
    /// # Errors
    /// If the key's value is not written in this scenario (an optional key
    /// left at its default: give it with `--set`).
    pub fn hold_controller_model(&mut self, key: &str) -> Result<bool, ScenarioError> {
        let path = KeyPath::parse(key)?;
        let root = toml::Table::try_from(&*self)
            .map_err(|e| invalid(key, format!("cannot be held: {e}")))?;
        fn value_at(t: &toml::Table, rest: &[String]) -> Option<toml::Value> {
            let (last, head) = rest.split_last()?;
            let mut t = t;
            for k in head {
                t = t.get(k)?.as_table()?;
            }
            t.get(last).cloned()
        }
        fn put(t: &mut toml::Table, rest: &[String], v: toml::Value) {
            let Some((last, head)) = rest.split_last() else {
                return;
            };
            let mut t = t;
            for k in head {
                let entry = t
                    .entry(k.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                let Some(next) = entry.as_table_mut() else {
                    return;
                };
                t = next;
            }
            t.insert(last.clone(), v);
        }
        let missing = || {
            invalid(
                key,
                "cannot be held for the controller: the scenario does not give its value (give it with --set)",
            )
        };
        if path.rest.is_empty() {
            return Ok(false);
        }
        let m = &mut self.controller.model;
        match path.head.as_str() {
            "carrier" | "platform" | "motor" | "gear" => {
                let section = root
                    .get(&path.head)
                    .and_then(toml::Value::as_table)
                    .ok_or_else(missing)?;
                let v = value_at(section, &path.rest).ok_or_else(missing)?;
                let slot = match path.head.as_str() {
                    "carrier" => &mut m.carrier,
                    "platform" => &mut m.platform,
                    "motor" => &mut m.motor,
                    _ => &mut m.gear,
                };
                put(slot.get_or_insert_with(toml::Table::new), &path.rest, v);
                Ok(true)
            }
            "model" if path.rest[0] == "elastic" && path.rest.len() > 1 => {
                let rest = &path.rest[1..];
                let section = root
                    .get("model")
                    .and_then(|t| t.get("elastic"))
                    .and_then(toml::Value::as_table)
                    .ok_or_else(missing)?;
                let v = value_at(section, rest).ok_or_else(missing)?;
                put(m.elastic.get_or_insert_with(toml::Table::new), rest, v);
                Ok(true)
            }
            "winch" | "cable" => {
                let items = root
                    .get(&path.head)
                    .and_then(toml::Value::as_array)
                    .ok_or_else(missing)?;
                let tables = if path.head == "winch" {
                    &mut m.winch
                } else {
                    &mut m.cable
                };
                if tables.is_empty() {
                    *tables = vec![toml::Table::new(); items.len()];
                }
                let targets: Vec<usize> = match path.index {
                    None => (0..items.len()).collect(),
                    Some(i) if (1..=items.len()).contains(&i) => vec![i - 1],
                    Some(_) => return Err(missing()),
                };
                for i in targets {
                    let t = items[i].as_table().ok_or_else(missing)?;
                    let v = value_at(t, &path.rest).ok_or_else(missing)?;
                    put(&mut tables[i], &path.rest, v);
                }
                Ok(true)
            }
            _ => Ok(false),
        }
    }

    /// The controller's model (`[controller.model]`): the plant's
    /// `dynamics` when no key is given, else the dynamics of
    /// [`Scenario::controller_scenario`], checked as any scenario is, with
    /// the error naming the `controller.model` key.
    pub fn controller_dynamics(&self, plant: &Dynamics) -> Result<Dynamics, ScenarioError> {
        self.controller_belief(plant, None).map(|(d, _)| d)
    }

    /// The controller's model: its [`Dynamics`] (see
    /// [`Scenario::controller_dynamics`]) and, for a 6-DOF platform, the
    /// rigid body it believes in (`[controller.model.platform]`; the
    /// plant's `platform` when no key is given).
    pub fn controller_belief(
        &self,
        plant: &Dynamics,
        platform: Option<&crate::task::RigidBody>,
    ) -> Result<(Dynamics, Option<crate::task::RigidBody>), ScenarioError> {
        if self.controller.model.is_empty() {
            return Ok((plant.clone(), platform.cloned()));
        }
        let sc = self.controller_scenario()?;
        sc.build()
            .map(|m| (m.dynamics, m.platform.map(|pb| pb.body)))
            .map_err(|e| match e {
                ScenarioError::Invalid { key, reason } => {
                    let key = if key.starts_with("winch") {
                        format!("controller.model.drum_radius_scale (as {key})")
                    } else {
                        format!(
                            "controller.model.{}",
                            key.strip_prefix("model.").unwrap_or(&key)
                        )
                    };
                    invalid(key, reason)
                }
                other => other,
            })
    }

    /// The controller's sensors (`docs/model.md` section 14), checked: each
    /// noise >= 0 and finite, the offsets one or one per cable; any of them
    /// without `controller.period_s` is refused naming both keys, as is rate
    /// noise with a quantising encoder (whose rates are differences of the
    /// measured angles) and current noise (no built-in controller reads the
    /// current).
    pub fn sensors(&self, n: usize) -> Result<crate::noise::Sensors, ScenarioError> {
        let c = &self.controller;
        let angle = non_negative("controller.angle_noise_rad", c.angle_noise_rad)?;
        let rate = non_negative("controller.rate_noise_rad_per_s", c.rate_noise_rad_per_s)?;
        let current = non_negative("controller.current_noise_a", c.current_noise_a)?;
        let offsets = c.encoder_offset_rad.values();
        finite_all("controller.encoder_offset_rad", &offsets)?;
        if offsets.len() != 1 && offsets.len() != n {
            return Err(invalid(
                "controller.encoder_offset_rad",
                format!(
                    "has {} values, but the robot has {n} cables: give one value for all cables or one per cable",
                    offsets.len()
                ),
            ));
        }
        if current > 0.0 {
            return Err(invalid(
                "controller.current_noise_a",
                format!(
                    "= {} A: no built-in controller reads the motor current, so the noise would change nothing; omit it",
                    num(current)
                ),
            ));
        }
        let given = [
            ("controller.angle_noise_rad", angle > 0.0),
            ("controller.rate_noise_rad_per_s", rate > 0.0),
            (
                "controller.encoder_offset_rad",
                offsets.iter().any(|o| *o != 0.0),
            ),
        ];
        if c.period_s.is_none() {
            if let Some((key, _)) = given.iter().find(|(_, g)| *g) {
                return Err(invalid(
                    *key,
                    "needs controller.period_s: sensor noise is drawn once per control instant of sampled-data control (a right-hand side that changed at every evaluation would break the adaptive integrator)",
                ));
            }
        }
        if rate > 0.0 && c.encoder_counts_per_turn > 0 {
            return Err(invalid(
                "controller.rate_noise_rad_per_s",
                format!(
                    "cannot be combined with controller.encoder_counts_per_turn = {}: the rates are then backward differences of the measured angles, not a rate sensor's (use controller.angle_noise_rad)",
                    c.encoder_counts_per_turn
                ),
            ));
        }
        Ok(crate::noise::Sensors {
            encoder_offset_rad: if offsets.iter().all(|o| *o == 0.0) {
                Vec::new()
            } else {
                (0..n)
                    .map(|i| {
                        if offsets.len() == 1 {
                            offsets[0]
                        } else {
                            offsets[i]
                        }
                    })
                    .collect()
            },
            angle_noise_rad: angle,
            rate_noise_rad_per_s: rate,
            seed: self.simulation.seed,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::CableModel;
    use crate::winch::Accounting;

    const WINCHES: &str = "[[winch]]\n[[winch]]\n[[winch]]\n";

    /// `name`, three default winches, then `extra` (which starts on line 5).
    fn minimal(extra: &str) -> String {
        format!("name = \"t\"\n{WINCHES}{extra}")
    }

    fn one_line_message(e: ScenarioError) -> String {
        let m = e.to_string();
        assert!(!m.contains('\n'), "error messages are one line: {m:?}");
        m
    }

    fn parse_err(text: &str) -> String {
        one_line_message(Scenario::from_toml_str(text).expect_err("parse must fail"))
    }

    fn build_err(s: &Scenario) -> String {
        match s.build() {
            Ok(_) => panic!("build must fail"),
            Err(e) => one_line_message(e),
        }
    }

    /// The paper scenario with overrides applied.
    fn paper_with(sets: &[(&str, &str)]) -> Scenario {
        let mut s = Scenario::paper();
        for (k, v) in sets {
            s.set(k, v).unwrap_or_else(|e| panic!("set {k}={v}: {e}"));
        }
        s
    }

    #[test]
    fn paper_toml_has_the_values_of_model_md_section_6() {
        let s = Scenario::paper();
        assert_eq!(s.name, "paper-case-study");
        let ws = s.workspace;
        assert_eq!((ws.d_m, ws.s_m, ws.v_m), (0.50, 0.44, 0.50));
        assert_eq!(s.carrier.mass_kg, 0.319);
        assert_eq!(s.carrier.gravity_m_per_s2, 9.81);
        let c = s.controller;
        assert_eq!(
            (c.kp.clone(), c.ki.clone(), c.kd.clone(), c.u_max_v),
            (Gain::One(75.5), Gain::One(10.5), Gain::One(0.9), Some(12.0))
        );
        assert_eq!(s.winch.len(), 3);
        let wound: Vec<_> = s.winch.iter().map(|w| w.initial_wound_m).collect();
        assert_eq!(wound, [Some(0.256180), Some(0.241903), Some(0.241903)]);
        for w in &s.winch {
            assert_eq!(w.kind, WinchKind::TwoCylinder);
            assert_eq!(
                (w.r0_m, w.cable_diameter_m, w.guide_point_m, w.layers),
                (0.0164, 0.0008, [0.0, 0.12], 12)
            );
        }
        let m = s.motor;
        assert_eq!(
            (
                m.resistance_ohm,
                m.torque_constant_nm_per_a,
                m.back_emf_v_s_per_rad
            ),
            (1.55, 0.0191, 0.0191)
        );
        assert_eq!(
            (m.rotor_inertia_kg_m2, m.viscous_friction_nm_s_per_rad),
            (1.3e-6, 2.3e-6)
        );
        assert_eq!(m.rated_voltage_v, 12.0);
        assert_eq!(
            (s.gear.ratio, s.gear.efficiency, s.gear.drum_inertia_kg_m2),
            (1.0, 1.0, 0.0)
        );
        let t = s.trajectory;
        assert_eq!((t.start_m, t.end_m), ([0.1, 0.1, -0.3], [0.4, 0.31, -0.1]));
        assert_eq!((t.v_max_m_per_s, t.ramp_s), (0.083, 1.0));
        assert_eq!(
            (s.model.formulation, s.model.cable),
            (Formulation::Exact, CableKind::Rigid)
        );
        assert_eq!(s.model.elastic.ea_n, 2000.0);
        assert_eq!(
            (s.simulation.duration_s, s.simulation.output_interval_s),
            (6.3, 0.001)
        );
        assert_eq!(s.simulation.method, MethodKind::Dopri5);
    }

    #[test]
    fn paper_builds_the_case_study_model() {
        let model = Scenario::paper()
            .build()
            .expect("the paper scenario builds");
        assert_eq!(
            (model.t_end_s, model.dt_out_s, model.rated_voltage_v),
            (6.3, 1e-3, 12.0)
        );
        assert_eq!(model.p0, Vector3::new(0.1, 0.1, -0.3));
        assert_eq!(model.cable, CableModel::Rigid);
        assert_eq!(model.dynamics.formulation, Formulation::Exact);
        assert_eq!(model.dynamics.carrier, Carrier::default());
        assert_eq!(model.dynamics.drives, [Drive::default(); 3]);
        assert_eq!(
            model.method,
            Method::DormandPrince(DpOptions {
                rtol: 1e-5,
                atol: 1e-7,
                h_max: 0.01,
                max_steps: 1_000_000,
                ..DpOptions::default()
            })
        );
        // 0.4173 m at 0.083 m/s with 1 s ramps: 6.03 s of motion.
        assert!(
            (model.trajectory.duration() - 6.028).abs() < 1e-3,
            "{}",
            model.trajectory.duration()
        );
        // The calibration equals one built by hand from the library defaults.
        let w: Arc<dyn Winch> = Arc::new(TwoCylinderWinch::paper_default());
        let (kin, theta0) = Kinematics::calibrate(
            Geometry::default(),
            vec![w.clone(), w.clone(), w],
            Accounting::Exact,
            &Vector3::new(0.1, 0.1, -0.3),
            &PAPER_INITIAL_WOUND_M,
        )
        .unwrap();
        assert_eq!(model.theta0, theta0);
        assert_eq!(model.dynamics.kin.lengths, kin.lengths);
        // The clamp is the rated 12 V.
        let mut out = crate::control::ControlOutput::new(3, model.controller.n_states(3));
        let st = model.dynamics.kin.eval_all(theta0.as_slice()).unwrap();
        let ctx = crate::control::ControlContext {
            t: 0.0,
            theta: &[0.0; 3],
            thetadot: &[0.0; 3],
            reference: crate::control::ReferencePoint {
                p: Vector3::new(0.1, 0.1, -0.3),
                pdot: Vector3::zeros(),
                pddot: Vector3::zeros(),
                orientation: crate::task::OrientationReference::identity(),
                theta: &[1e3; 3],
                thetadot: &[0.0; 3],
                thetaddot: &[0.0; 3],
                states: &st,
            },
            dynamics: &model.dynamics,
            platform: None,
            elastic: None,
        };
        model
            .controller
            .output(&ctx, &vec![0.0; out.dz.len()], &mut out);
        assert_eq!(out.u, vec![12.0; 3]);
        assert_eq!(out.saturated, vec![true; 3]);
    }

    #[test]
    fn paper_round_trips_through_toml() {
        let s = Scenario::paper();
        let text = s.to_toml_string();
        assert_eq!(Scenario::from_toml_str(&text).unwrap(), s, "{text}");
        let changed = paper_with(&[
            ("winch[2].layers", "7"),
            ("model.cable", "elastic"),
            ("controller.kp", "1e-7"),
        ]);
        assert_eq!(
            Scenario::from_toml_str(&changed.to_toml_string()).unwrap(),
            changed
        );
    }

    #[test]
    fn name_and_three_winch_tables_build_with_case_study_defaults() {
        for text in [
            minimal(""),
            "name = \"t\"\n[[winch]]\nkind = \"two-cylinder\"\n[[winch]]\nr0_m = 0.0164\n[[winch]]\nlayers = 12\n".to_string(),
        ] {
            let s = Scenario::from_toml_str(&text).unwrap();
            // The omitted options resolve to the values the file spells out.
            let mut resolved = s.clone();
            resolved.name = "paper-case-study".into();
            resolved.controller.u_max_v = Some(12.0);
            for (w, s0) in resolved.winch.iter_mut().zip(PAPER_INITIAL_WOUND_M) {
                w.initial_wound_m = Some(s0);
            }
            assert_eq!(resolved, Scenario::paper());
            let a = s.build().unwrap();
            let b = Scenario::paper().build().unwrap();
            assert_eq!((a.theta0, a.dynamics.kin.lengths), (b.theta0, b.dynamics.kin.lengths));
            assert_eq!((a.t_end_s, a.dt_out_s, a.method), (b.t_end_s, b.dt_out_s, b.method));
        }
    }

    #[test]
    fn a_built_scenario_runs() {
        let s = paper_with(&[
            ("simulation.duration_s", "0.05"),
            ("simulation.output_interval_s", "0.01"),
        ]);
        let out = crate::sim::run(&s.build().unwrap());
        assert!(out.error.is_none(), "{:?}", out.error);
        assert_eq!(out.trace.samples.len(), 6);
    }

    #[test]
    fn every_formulation_cable_method_and_drum_builds() {
        for f in ["exact", "paper-vw", "paper"] {
            for c in ["rigid", "elastic"] {
                for m in ["dopri5", "rk4"] {
                    let s = paper_with(&[
                        ("model.formulation", f),
                        ("model.cable", c),
                        ("simulation.method", m),
                    ]);
                    let built = s.build();
                    if f == "paper" && c == "elastic" {
                        assert!(built.is_err());
                    } else {
                        let model = built.unwrap_or_else(|e| panic!("{f} {c} {m}: {e}"));
                        assert_eq!(model.dynamics.formulation.as_str(), f);
                        assert_eq!(model.cable.as_str(), c);
                    }
                }
            }
        }
        for kind in ["multilayer", "single-layer"] {
            let s = paper_with(&[("winch.kind", kind)]);
            let w = s.winch_models().unwrap();
            assert!(w.iter().all(|w| w.kind() == kind));
            s.build().unwrap_or_else(|e| panic!("{kind}: {e}"));
        }
    }

    #[test]
    fn winch_models_need_only_the_winch_tables() {
        let s = Scenario::from_toml_str(&minimal("")).unwrap();
        let w = s.winch_models().unwrap();
        assert_eq!(w[0].kind(), "two-cylinder");
        assert_eq!(w[2].layers(), 12);
        // Other sections are not consulted.
        let mut bad = s.clone();
        bad.carrier.mass_kg = f64::NAN;
        assert!(bad.winch_models().is_ok());
    }

    #[test]
    fn unknown_key_names_key_and_line() {
        assert_eq!(
            parse_err(&minimal("[carrier]\nmas_kg = 1\n")),
            "<scenario>: 6:1: carrier.mas_kg: unknown field `mas_kg`, expected `mass_kg` or `gravity_m_per_s2`"
        );
        assert_eq!(
            parse_err("name = \"t\"\n[[winch]]\n[[winch]]\nradius_m = 1\n[[winch]]\n"),
            "<scenario>: 4:1: winch[2].radius_m: unknown field `radius_m`, expected one of `kind`, `r0_m`, \
             `cable_diameter_m`, `guide_point_m`, `layers`, `initial_wound_m`"
        );
    }

    #[test]
    fn wrong_type_names_key_and_line() {
        assert_eq!(
            parse_err(&minimal("[controller]\nkp = \"fast\"\n")),
            "<scenario>: 6:6: controller.kp: invalid type: string \"fast\", expected f64 or an array of f64 (one per cable)"
        );
        // Inside a multi-line array, the key is the one above.
        assert_eq!(
            parse_err(&minimal("[trajectory]\nstart_m = [\n  0.1,\n  0.2,\n]\n")),
            "<scenario>: 6:11: trajectory.start_m: invalid length 2, expected an array of length 3"
        );
    }

    #[test]
    fn unknown_names_list_the_allowed_values() {
        assert_eq!(
            parse_err(&minimal("[model]\nformulation = \"literal\"\n")),
            "<scenario>: 6:15: model.formulation: unknown variant `literal`, expected one of `exact`, `paper-vw`, `paper`"
        );
        assert_eq!(
            parse_err(&minimal("[model]\ncable = \"rope\"\n")),
            "<scenario>: 6:9: model.cable: unknown variant `rope`, expected `rigid` or `elastic`"
        );
        assert_eq!(
            parse_err(&minimal("[simulation]\nmethod = \"euler\"\n")),
            "<scenario>: 6:10: simulation.method: unknown variant `euler`, expected `dopri5` or `rk4`"
        );
        assert_eq!(
            parse_err("name = \"t\"\n[[winch]]\nkind = \"drum\"\n[[winch]]\n[[winch]]\n"),
            "<scenario>: 3:8: winch[1].kind: unknown variant `drum`, expected one of `two-cylinder`, `multilayer`, `single-layer`"
        );
    }

    #[test]
    fn missing_required_keys_are_named() {
        assert_eq!(
            parse_err("name = \"t\"\n"),
            "<scenario>: missing field `winch`"
        );
        // `name` is optional, so a winch-only file loads (for `cprrm winch`).
        let sc = Scenario::from_toml_str(WINCHES).unwrap();
        assert_eq!(sc.name, "unnamed");
    }

    #[test]
    fn file_errors_name_the_file() {
        let path =
            std::env::temp_dir().join(format!("cprrm-scenario-test-{}.toml", std::process::id()));
        std::fs::write(&path, minimal("[carrier]\nmass_kg = \"heavy\"\n")).unwrap();
        let err = one_line_message(Scenario::from_file(&path).unwrap_err());
        std::fs::remove_file(&path).unwrap();
        assert_eq!(
            err,
            format!(
                "{}: 6:11: carrier.mass_kg: invalid type: string \"heavy\", expected f64",
                path.display()
            )
        );
        let missing = std::env::temp_dir().join("cprrm-no-such-dir/none.toml");
        let err = one_line_message(Scenario::from_file(&missing).unwrap_err());
        assert!(
            err.starts_with(&format!("cannot read scenario {}: ", missing.display())),
            "{err}"
        );
    }

    #[test]
    fn zero_mass_is_rejected() {
        assert_eq!(
            build_err(&paper_with(&[("carrier.mass_kg", "0")])),
            "carrier.mass_kg must be > 0, got 0"
        );
        assert_eq!(
            build_err(&Scenario::from_toml_str(&minimal("[carrier]\nmass_kg = -0.3\n")).unwrap()),
            "carrier.mass_kg must be > 0, got -0.3"
        );
    }

    #[test]
    fn negative_cable_diameter_names_the_winch() {
        let s = Scenario::from_toml_str(
            "name = \"t\"\n[[winch]]\n[[winch]]\ncable_diameter_m = -0.001\n[[winch]]\n",
        )
        .unwrap();
        assert_eq!(
            build_err(&s),
            "winch[2].cable_diameter_m must be > 0, got -0.001"
        );
        assert_eq!(
            one_line_message(s.winch_models().unwrap_err()),
            "winch[2].cable_diameter_m must be > 0, got -0.001"
        );
        assert_eq!(
            build_err(&paper_with(&[("winch[3].r0_m", "0")])),
            "winch[3].r0_m must be > 0, got 0"
        );
        assert_eq!(
            build_err(&paper_with(&[("winch[1].layers", "0")])),
            "winch[1].layers must be >= 1, got 0"
        );
        assert_eq!(
            build_err(&paper_with(&[("winch[1].layers", "20000")])),
            "winch[1].layers must be between 1 and 10000, got 20000"
        );
    }

    #[test]
    fn non_finite_values_are_rejected() {
        let s = Scenario::from_toml_str(&minimal("[controller]\nkd = nan\n")).unwrap();
        assert_eq!(build_err(&s), "controller.kd must be finite, got nan");
        assert_eq!(
            build_err(&paper_with(&[("controller.kp", "nan")])),
            "controller.kp must be finite, got nan"
        );
        let s = Scenario::from_toml_str(&minimal("[simulation]\nduration_s = inf\n")).unwrap();
        assert_eq!(
            build_err(&s),
            "simulation.duration_s must be finite, got inf"
        );
        assert_eq!(
            build_err(&paper_with(&[("trajectory.end_m", "[0.4, -inf, -0.1]")])),
            "trajectory.end_m must be finite, got [0.4, -inf, -0.1]"
        );
        assert_eq!(
            build_err(&paper_with(&[("winch[2].guide_point_m", "[nan, 0.12]")])),
            "winch[2].guide_point_m must be finite, got [nan, 0.12]"
        );
        assert_eq!(
            build_err(&paper_with(&[("workspace.v_m", "-inf")])),
            "workspace.v_m must be finite, got -inf"
        );
    }

    #[test]
    fn gains_must_be_positive_or_non_negative() {
        assert_eq!(
            build_err(&paper_with(&[("controller.kp", "0")])),
            "controller.kp must be > 0, got 0"
        );
        assert_eq!(
            build_err(&paper_with(&[("controller.ki", "-1")])),
            "controller.ki must be >= 0, got -1"
        );
        // ki = kd = 0 (a P controller) is allowed.
        paper_with(&[("controller.ki", "0"), ("controller.kd", "0")])
            .build()
            .unwrap();
        assert_eq!(
            build_err(&paper_with(&[("gear.efficiency", "1.5")])),
            "gear.efficiency must be in (0, 1], got 1.5"
        );
    }

    #[test]
    fn start_point_outside_the_box_is_rejected() {
        assert_eq!(
            build_err(&paper_with(&[("trajectory.start_m", "[0.1, 0.1, 0.2]")])),
            "trajectory.start_m = [0.1, 0.1, 0.2] m is outside the workspace box \
             0 <= x <= 0.5, 0 <= y <= 0.44, -0.5 <= z < 0 m"
        );
        assert_eq!(
            build_err(&paper_with(&[("trajectory.end_m", "[0.6, 0.31, -0.1]")])),
            "trajectory.end_m = [0.6, 0.31, -0.1] m is outside the workspace box \
             0 <= x <= 0.5, 0 <= y <= 0.44, -0.5 <= z < 0 m"
        );
        assert_eq!(
            build_err(&paper_with(&[("trajectory.end_m", "[0.1, 0.1, -0.3]")])),
            "trajectory.end_m equals trajectory.start_m = [0.1, 0.1, -0.3]; a line needs distinct points"
        );
    }

    #[test]
    fn output_interval_longer_than_the_run_is_rejected() {
        assert_eq!(
            build_err(&paper_with(&[
                ("simulation.duration_s", "1"),
                ("simulation.output_interval_s", "2")
            ])),
            "simulation.output_interval_s must be <= simulation.duration_s = 1 s, got 2"
        );
    }

    #[test]
    fn too_long_a_run_is_refused_with_its_trace_estimate() {
        let size = std::mem::size_of::<Sample>() as u64;
        assert_eq!(Scenario::paper().estimated_trace_bytes(), 6301 * size);
        let s = paper_with(&[("simulation.duration_s", "1e9")]);
        assert_eq!(s.estimated_trace_bytes(), (1_000_000_000_000 + 1) * size);
        let mib = ((1_000_000_000_000u64 + 1) * size) as f64 / (1u64 << 20) as f64;
        assert_eq!(
            build_err(&s),
            format!(
                "simulation.duration_s = 1e9 s at simulation.output_interval_s = 0.001 s needs a trace \
                 of about {mib:.0} MiB, more than simulation.max_trace_mib = 2048"
            )
        );
        // Raising the limit is the way out.
        let mut big = paper_with(&[("simulation.duration_s", "100")]);
        assert!(big.build().is_ok(), "a 100 s run fits 2 GiB");
        big.set("simulation.max_trace_mib", "1").unwrap();
        assert!(build_err(&big).contains("more than simulation.max_trace_mib = 1"));
    }

    #[test]
    fn two_winches_are_rejected() {
        let s = Scenario::from_toml_str("name = \"t\"\n[[winch]]\n[[winch]]\n").unwrap();
        let msg = "winch must have exactly 3 [[winch]] tables (winch i drives cable i), got 2";
        assert_eq!(build_err(&s), msg);
        assert_eq!(one_line_message(s.winch_models().unwrap_err()), msg);
    }

    #[test]
    fn guide_point_inside_the_drum_is_rejected() {
        // 12 layers of 0.8 mm on r0 = 16.4 mm: the full drum reaches 26 mm.
        assert_eq!(
            build_err(&paper_with(&[("winch[3].guide_point_m", "[0.0, 0.02]")])),
            "winch[3].guide_point_m is 0.0200 m from the drum axis, inside the full drum \
             (outermost moment arm 0.0260 m); it must be farther out"
        );
    }

    #[test]
    fn initial_wound_length_must_fit_the_drum() {
        let msg = build_err(&paper_with(&[("winch[1].initial_wound_m", "100")]));
        assert!(
            msg.starts_with("winch[1].initial_wound_m must be <= the drum's capacity "),
            "{msg}"
        );
        assert!(msg.ends_with(" m (12 layers), got 100"), "{msg}");
        assert_eq!(
            build_err(&paper_with(&[("winch.initial_wound_m", "0")])),
            "winch[1].initial_wound_m must be > 0, got 0"
        );
    }

    #[test]
    fn unreachable_end_point_is_rejected() {
        // One turn of cable per drum cannot reach the far corner.
        let msg = build_err(&paper_with(&[
            ("winch.layers", "1"),
            ("winch.initial_wound_m", "0.05"),
            ("trajectory.end_m", "[0.45, 0.4, -0.45]"),
        ]));
        // Cable 1 pays out along the line; with 0.05 m wound, winch 1 runs
        // out of cable 16% of the way.
        assert!(
            msg.starts_with(
                "trajectory leaves the drums' reach at [0.1546875, 0.146875, -0.3234375] m \
                 (16% along the line): winch 1: "
            ),
            "{msg}"
        );
    }

    #[test]
    fn elastic_cables_with_the_literal_map_are_rejected() {
        assert_eq!(
            build_err(&paper_with(&[("model.cable", "elastic"), ("model.formulation", "paper")])),
            "model.cable = \"elastic\" cannot be combined with model.formulation = \"paper\": the literal \
             eq. (41) map needs rigid cables; use formulation \"exact\" or \"paper-vw\""
        );
    }

    #[test]
    fn set_changes_the_addressed_field() {
        let s = paper_with(&[("controller.kp", "40")]);
        assert_eq!(s.controller.kp, Gain::One(40.0));
        let s = paper_with(&[("winch.r0_m", "0.012")]);
        assert!(s.winch.iter().all(|w| w.r0_m == 0.012));
        let s = paper_with(&[("winch[2].r0_m", "0.012")]);
        let r0: Vec<_> = s.winch.iter().map(|w| w.r0_m).collect();
        assert_eq!(r0, [0.0164, 0.012, 0.0164]);
        let s = paper_with(&[("model.formulation", "paper")]);
        assert_eq!(s.model.formulation, Formulation::Paper);
        let s = paper_with(&[("model.formulation", "\"paper-vw\"")]);
        assert_eq!(s.model.formulation, Formulation::PaperVw);
        let s = paper_with(&[
            ("trajectory.end_m", "[0.3,0.3,-0.2]"),
            ("model.literal_map.cond_max", "1e8"),
        ]);
        assert_eq!(s.trajectory.end_m, [0.3, 0.3, -0.2]);
        assert_eq!(s.model.literal_map.cond_max, 1e8);
        let s = paper_with(&[
            ("controller.u_max_v", "9"),
            ("name", "2024"),
            ("winch[1].guide_point_m", "[0.01, 0.1]"),
        ]);
        assert_eq!((s.controller.u_max_v, s.name.as_str()), (Some(9.0), "2024"));
        assert_eq!(s.winch[0].guide_point_m, [0.01, 0.1]);
    }

    #[test]
    fn set_errors_name_the_key_and_leave_the_scenario_unchanged() {
        let mut s = Scenario::paper();
        let mut err = |k: &str, v: &str| one_line_message(s.set(k, v).unwrap_err());
        assert_eq!(
            err("winch[4].r0_m", "0.012"),
            "winch[4].r0_m addresses winch 4, but winch numbers are 1-based, 1 to 3 (the scenario has 3 winches)"
        );
        assert_eq!(
            err("winch[0].r0_m", "0.012"),
            "winch[0].r0_m addresses winch 0, but winch numbers are 1-based"
        );
        assert_eq!(
            err("controller.kq", "1"),
            "controller.kq is not a scenario key (unknown field `kq`, expected one of `kind`, `kp`, `ki`, `kd`, `u_max_v`, `kp_task_per_s2`, `kd_task_per_s`, `ki_task_per_s3`, `tension_method`, `period_s`, `encoder_counts_per_turn`, `voltage_resolution_v`, `delay`, `angle_noise_rad`, `rate_noise_rad_per_s`, `current_noise_a`, `encoder_offset_rad`, `model`)"
        );
        assert!(err("controler.kp", "1")
            .starts_with("controler.kp is not a scenario key (unknown field `controler`"));
        assert_eq!(
            err("controller.kp", "fast"),
            "controller.kp cannot be set to `fast`: invalid type: string \"fast\", expected f64 or an array of f64 (one per cable)"
        );
        assert_eq!(
            err("model.formulation", "literal"),
            "model.formulation cannot be set to `literal`: unknown variant `literal`, expected one of `exact`, `paper-vw`, `paper`"
        );
        assert_eq!(
            err("controller.kp.x", "1"),
            "controller.kp.x is not a scenario key: `controller.kp` is a value, not a section"
        );
        assert_eq!(
            err("trajectory.start_m[1]", "0.2"),
            "trajectory.start_m[1] is not a valid key: indexing `[n]` is only supported as winch[n] and cable[n]"
        );
        assert_eq!(
            err("winch[2]", "1"),
            "winch[2] names a winch, not a key; use e.g. winch[2].r0_m or winch.r0_m (all winches)"
        );
        assert_eq!(s, Scenario::paper());
    }

    #[test]
    fn set_errors_give_the_actual_number_of_cables_and_winches() {
        // camera4: four [[cable]] tables and one [[winch]] table shared by all.
        let (mut s, _) = Scenario::preset("camera4").unwrap();
        assert_eq!((s.n_cables(), s.winch.len()), (4, 1));
        let before = s.clone();
        let mut err = |k: &str, v: &str| one_line_message(s.set(k, v).unwrap_err());
        assert_eq!(
            err("cable[5].initial_wound_m", "0.3"),
            "cable[5].initial_wound_m addresses cable 5, but cable numbers are 1-based, 1 to 4 (the scenario has 4 cables)"
        );
        assert_eq!(
            err("winch[2].r0_m", "0.012"),
            "winch[2].r0_m addresses winch 2, but winch numbers are 1-based, 1 to 1 (the scenario has 1 winch)"
        );
        assert_eq!(
            err("cable[0].initial_wound_m", "0.3"),
            "cable[0].initial_wound_m addresses cable 0, but cable numbers are 1-based"
        );
        assert_eq!(
            err("cable[3]", "1"),
            "cable[3] names a cable, not a key; use e.g. cable[2].initial_wound_m or cable.initial_wound_m (all cables)"
        );
        assert_eq!(s, before);
        // In range, the same keys set the addressed table.
        s.set("cable[4].initial_wound_m", "0.3").unwrap();
        assert_eq!(s.cable[3].initial_wound_m, Some(0.3));
        assert_eq!(s.cable[0], before.cable[0]);
        assert_eq!(
            Scenario::preset("camera4")
                .unwrap()
                .0
                .build()
                .unwrap()
                .n_cables(),
            4
        );
    }
}
