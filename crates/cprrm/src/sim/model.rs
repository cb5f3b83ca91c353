//! What is simulated: the [`Model`] (robot, drives, controller, reference,
//! integrator) and the [`Plant`] that moves.

use super::*;
use crate::control::{Controller, SampledData};
use crate::dynamics::{CableModel, Dynamics, ElasticCable, Formulation};
use crate::geometry::CableVector;
use crate::integrate::Method;
use crate::platform::Pose;
use crate::task::{OrientationProfile, OrientationReference, RigidBody};
use crate::trajectory::Trajectory;
use nalgebra::Vector3;
use serde::Serialize;
use std::sync::Arc;

/// Which state describes rigid cables (`model.cable = "rigid"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, serde::Deserialize, Default)]
pub enum RigidState {
    /// The winch angles `theta`, with the carrier from the forward
    /// kinematics (`model.md` section 4): 3 cables only. The paper's
    /// formulation, and the only one for the literal eq. (41) map.
    #[serde(rename = "winch-angles")]
    WinchAngles,
    /// The carrier's position and velocity, with `theta = IK(x)` (`model.md`
    /// section 9): any `n >= 3`.
    #[serde(rename = "carrier")]
    Carrier,
    /// [`RigidState::WinchAngles`] for 3 cables, else
    /// [`RigidState::Carrier`] (default).
    #[default]
    #[serde(rename = "auto")]
    Auto,
}

impl RigidState {
    /// All choices.
    pub const ALL: [RigidState; 3] = [
        RigidState::Auto,
        RigidState::WinchAngles,
        RigidState::Carrier,
    ];

    /// Name used in scenarios.
    pub fn as_str(self) -> &'static str {
        match self {
            RigidState::WinchAngles => "winch-angles",
            RigidState::Carrier => "carrier",
            RigidState::Auto => "auto",
        }
    }
}

/// The plant a run integrates: the cable model and, for rigid cables, the
/// state that describes them. One interface for all three: the closed loop
/// asks it for the winch states, the accelerations and the tensions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Plant {
    /// Rigid cables, state `[theta, thetadot]` (3 cables).
    WinchAngles,
    /// Rigid cables, state `[p, pdot]` (any `n >= 3`).
    Carrier,
    /// Elastic cables, state `[theta, thetadot, p, pdot]` (any `n`).
    Elastic(ElasticCable),
}

impl Plant {
    /// The plant of `cable` with rigid state `rigid` for an `n`-cable robot.
    pub fn select(cable: CableModel, rigid: RigidState, n: usize) -> Self {
        match (cable, rigid) {
            (CableModel::Elastic(c), _) => Plant::Elastic(c),
            (CableModel::Rigid, RigidState::WinchAngles) => Plant::WinchAngles,
            (CableModel::Rigid, RigidState::Carrier) => Plant::Carrier,
            (CableModel::Rigid, RigidState::Auto) => {
                if n == 3 {
                    Plant::WinchAngles
                } else {
                    Plant::Carrier
                }
            }
        }
    }

    /// Short name (`winch-angles`, `carrier`, `elastic`).
    pub fn as_str(&self) -> &'static str {
        match self {
            Plant::WinchAngles => "winch-angles",
            Plant::Carrier => "carrier",
            Plant::Elastic(_) => "elastic",
        }
    }

    /// Number of plant states for `n` cables and a body of `body` states
    /// (6 for a point mass, 13 for a rigid body).
    pub fn dim(&self, n: usize, body: usize) -> usize {
        match self {
            Plant::WinchAngles => 2 * n,
            Plant::Carrier => body,
            Plant::Elastic(_) => 2 * n + body,
        }
    }

    /// Whether the winch angles are states (else they follow from `p`).
    pub(super) fn angles_are_states(&self) -> bool {
        !matches!(self, Plant::Carrier)
    }

    /// Check that this plant can simulate `dynamics`; the message names the
    /// keys to change.
    pub fn check(&self, dynamics: &Dynamics, platform: bool) -> Result<(), SimError> {
        let n = dynamics.kin.n();
        if platform && matches!(self, Plant::WinchAngles) {
            return Err(SimError::Invalid(
                "model.rigid_state = \"winch-angles\" is the 3-cable point mass's state; a 6-DOF platform (robot.pattern = \"3R3T\") runs in carrier coordinates: use \"carrier\" or \"auto\"".into(),
            ));
        }
        if platform && n < 6 && !matches!(self, Plant::Elastic(_)) {
            return Err(SimError::Invalid(format!(
                "a 6-DOF platform with rigid cables needs at least 6 cables (a full-rank n x 6 A), this one has {n}: add [[cable]] tables or use model.cable = \"elastic\""
            )));
        }
        let literal = dynamics.formulation == Formulation::Paper;
        if literal && !dynamics.kin.geometry.is_cprrm() {
            return Err(SimError::Invalid(format!(
                "model.formulation = \"paper\" (the literal eq. (41) map) is defined only for the 3-cable CPRRM of the paper; this robot has {n} cables on its own routes: use formulation \"exact\" or \"paper-vw\""
            )));
        }
        match self {
            Plant::WinchAngles if n != 3 => Err(SimError::Invalid(format!(
                "model.rigid_state = \"winch-angles\" needs exactly 3 cables (a square A), this robot has {n}: use \"carrier\" or \"auto\""
            ))),
            Plant::Carrier if literal => Err(SimError::Invalid(
                "model.formulation = \"paper\" (the literal eq. (41) map) needs model.rigid_state = \"winch-angles\" (or \"auto\")".into(),
            )),
            Plant::Elastic(_) if literal => Err(SimError::Invalid(
                "the literal eq. (41) torque map (formulation `paper`) needs rigid cables; use `exact` or `paper-vw` with elastic cables".into(),
            )),
            _ => Ok(()),
        }
    }
}

/// Everything a run needs: the plant, the reference, the controller and the
/// integration settings.
#[derive(Clone)]
pub struct Model {
    /// Plant dynamics (kinematics with the robot's routes and winches,
    /// carrier, one drive per cable, formulation).
    pub dynamics: Dynamics,
    /// The controller's model of the dynamics (`[controller.model]`): what
    /// the controller believes, seen by it through
    /// [`ControlContext::dynamics`](crate::control::ControlContext::dynamics); equal to `dynamics` without overrides.
    pub controller_dynamics: Dynamics,
    /// The controller's sensors (offsets and noise of sampled data).
    pub sensors: crate::noise::Sensors,
    /// Cable model.
    pub cable: CableModel,
    /// The state of rigid cables (default [`RigidState::Auto`]).
    pub rigid_state: RigidState,
    /// Reference trajectory of the carrier.
    pub trajectory: Arc<dyn Trajectory>,
    /// Controller of the winch drives.
    pub controller: Arc<dyn Controller>,
    /// Sampled-data control (`None`: continuous time, the paper's).
    pub sampling: Option<SampledData>,
    /// Initial carrier position \[m\] (at rest).
    pub p0: Vector3<f64>,
    /// Initial winch angles \[rad\] (from the calibration), one per cable.
    pub theta0: CableVector,
    /// Simulated time \[s\] (paper: 6.3).
    pub t_end_s: f64,
    /// Output (trace) interval \[s\] (default 1e-3).
    pub dt_out_s: f64,
    /// Integration method.
    pub method: Method,
    /// Rated motor voltage \[V\] (for the summary's margin).
    pub rated_voltage_v: f64,
    /// Tracking limit \[m\]: the run's tracking is lost (a verdict reason)
    /// where `|p_ref - p|` exceeds it (`simulation.tracking_limit_m`,
    /// default [`DEFAULT_TRACKING_LIMIT_M`]).
    pub tracking_limit_m: f64,
    /// The rigid body and its reference orientation for a 6-DOF platform
    /// (`3R3T`); `None` for a point mass (`3T`), whose mass is
    /// `dynamics.carrier`'s. For a platform, `dynamics.carrier` holds the
    /// platform's mass and gravity too.
    pub platform: Option<PlatformBody>,
    /// The rigid body the controller believes in (`[controller.model.platform]`,
    /// else the plant's); `None` for a point mass.
    pub controller_platform: Option<RigidBody>,
    /// How the run starts (`simulation.start`).
    pub start: Start,
    /// Tension limits `(min, max)` \[N\] per cable, against which the
    /// summary judges the tensions (`tension.min_n`, `tension.max_n` and
    /// the per-cable overrides; empty: 0 to infinity).
    pub tension_limits_n: Vec<(f64, f64)>,
    /// The severity of each finding kind (`[verdict]`).
    pub severities: Severities,
    /// What the run checks for interference at its summary's points
    /// (`[interference]`, `[[obstacle]]`; the platform's hull for 3R3T).
    pub interference: crate::interference::InterferenceSpec,
}

/// The body of a 6-DOF platform in a [`Model`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformBody {
    /// Mass, inertia and centre of mass, with gravity.
    pub body: RigidBody,
    /// The reference orientation along the path.
    pub orientation: OrientationProfile,
    /// Orientation tracking limit \[rad\] (`simulation.tracking_limit_rad`):
    /// tracking is lost where the angle of `R_ref R^T` exceeds it.
    pub tracking_limit_rad: f64,
}

/// Default tracking limit \[m\] (`simulation.tracking_limit_m`): 10 mm,
/// about six times the paper case's largest error (1.76 mm), so that a
/// run tracking as well as the case study is `ok` and one that drifts by
/// centimetres (a motor on its clamp) is not.
pub const DEFAULT_TRACKING_LIMIT_M: f64 = 0.01;

impl Model {
    /// Number of cables `n`.
    pub fn n_cables(&self) -> usize {
        self.dynamics.kin.n()
    }

    /// The plant this model runs on.
    pub fn plant(&self) -> Plant {
        Plant::select(self.cable, self.rigid_state, self.n_cables())
    }

    /// Degrees of freedom of the task space: 3 (`3T`) or 6 (`3R3T`).
    pub fn dof(&self) -> usize {
        if self.platform.is_some() {
            6
        } else {
            3
        }
    }

    /// The reference orientation at `t` \[s\] (the identity at rest for a
    /// point mass), on the path's own time scaling.
    pub fn reference_orientation(&self, t: f64) -> OrientationReference {
        match &self.platform {
            None => OrientationReference::identity(),
            Some(pb) => {
                let (s, sdot, sddot) = self.trajectory.progress(t);
                pb.orientation.eval(s, sdot, sddot)
            }
        }
    }

    /// The reference pose at `t` \[s\].
    pub fn reference_pose(&self, t: f64) -> Pose {
        Pose::new(self.trajectory.eval(t).p, self.reference_orientation(t).q)
    }
}

impl std::fmt::Debug for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Model")
            .field("dynamics", &self.dynamics)
            .field("cable", &self.cable)
            .field("rigid_state", &self.rigid_state)
            .field("controller", &self.controller.name())
            .field("sampling", &self.sampling)
            .field("p0", &self.p0)
            .field("theta0", &self.theta0)
            .field("t_end_s", &self.t_end_s)
            .field("dt_out_s", &self.dt_out_s)
            .field("method", &self.method)
            .field("rated_voltage_v", &self.rated_voltage_v)
            .field("tracking_limit_m", &self.tracking_limit_m)
            .field("tension_limits_n", &self.tension_limits_n)
            .field("severities", &self.severities)
            .finish_non_exhaustive()
    }
}
