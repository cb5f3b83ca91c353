//! # cprrm-scenario: scenarios, presets and design loops over the physics
//!
//! The physics library `cprrm` reads and writes no files. This crate holds
//! what does: the TOML schema of a run and its validation into a
//! [`cprrm::sim::Model`] (this page), the presets, the key paths of
//! [`Scenario::set`] and their reference ([`mod@reference`]), the robot
//! files of other tools ([`import`]), parameter sweeps with their CSV files
//! ([`sweep`]) and the optimiser ([`optimize`]).
//!
//! ## The whole pipeline in one example
//!
//! ```
//! use cprrm_scenario::Scenario;
//! use cprrm::winch::Region;
//!
//! // The paper's Section 4 case study, from the embedded scenario.
//! let model = Scenario::paper().build()?;
//! let out = cprrm::sim::run(&model);
//! assert!(out.error.is_none());
//!
//! let s = &out.summary;
//! // The motors stay well inside their 12 V rating ...
//! assert!(s.max_abs_voltage_v.iter().all(|u| *u < 12.0));
//! // ... winch 1 starts on the 0.018 m layer, in `con`, and leaves it ~0.8 s in ...
//! assert_eq!(s.regions[0].initial_region, Region::Con);
//! assert!((s.regions[0].switches[0].t_s - 0.8).abs() < 0.05);
//! // ... and the rigid model lets cable 3 push over the first part of the path.
//! assert!(s.tension_intervals.iter().any(|iv| iv.cable == 3 && iv.min_tension_n < 0.0));
//!
//! // The 1 ms trace holds every signal of the paper's figures 3-16.
//! assert_eq!(out.trace.samples.len(), 6301);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Scenarios: the TOML schema of a run, its validation into a
//! [`Model`](cprrm::sim::Model), and the embedded default, the paper's case study
//! ([`PAPER_TOML`], the file `scenarios/paper.toml`).
//!
//! The raw serde structs ([`Scenario`] and its sections) hold what a file
//! says, typed but unchecked. [`Scenario::build`] is the one place that checks
//! it and turns it into a [`Model`](cprrm::sim::Model), in the manner of ripgrep's low-args to
//! high-args step. Every error names the TOML key:
//!
//! ```
//! use cprrm_scenario::Scenario;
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

use cprrm::dynamics::{Carrier, Formulation};
use cprrm::kinematics::KinematicsError;
use serde::{Deserialize, Serialize};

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
pub mod optimize;
mod platform;
pub mod pose_file;
pub mod reference;
pub mod sweep;
pub use platform::PlatformSection;

mod belief;
mod build;
mod schema;
mod text;
mod trajectory;
mod validate;

pub use schema::*;
use text::*;
use trajectory::*;
pub use validate::*;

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
    /// ([`cprrm::interference`]); none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacle: Vec<ObstacleSection>,
    /// `[interference]`: when cables count as touching (default: 0 m).
    #[serde(default, skip_serializing_if = "InterferenceSection::is_default")]
    pub interference: InterferenceSection,
    /// `[verdict]`: the severity (`"ignore"`, `"warn"` or `"fail"`) of each
    /// kind of finding, and `strict` (default: see
    /// [`cprrm::sim::FindingKind`]; numerical failure, stopped mid-path and
    /// tracking lost fail, the rest warn).
    #[serde(default, skip_serializing_if = "is_default_verdict")]
    pub verdict: cprrm::sim::Severities,
}

#[cfg(test)]
mod tests;
