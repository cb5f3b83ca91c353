//! Controllers of the winch drives (`docs/model.md`, section 6; the
//! specification's sections 5 and 11).
//!
//! A [`Controller`] sees a [`ControlContext`]: the time, the measured winch
//! angles and rates, the full reference (the carrier's position, velocity
//! and acceleration, and their inverse kinematics `theta_ref`,
//! `thetadot_ref`, `thetaddot_ref`) and the model. It returns the motor
//! voltages and the time derivatives of its own states `z`. It integrates
//! nothing itself: in continuous time the simulator appends `z` to its ODE
//! state, and in sampled data ([`SampledData`]) it advances `z` by one
//! forward-Euler step per control period, as a digital controller does.
//!
//! Three controllers are built in, any number of cables each:
//! - [`Pid`]: the paper's PID on the winch angles, gains per cable;
//! - [`PidFeedforward`]: the PID plus the inverse-dynamics feedforward of the
//!   reference through the tension distribution;
//! - [`ComputedTorque`]: task-space computed torque from the pose estimated
//!   by forward kinematics of the measured angles.
//!
//! A user controller is one `impl Controller` in one file.

mod model_based;
mod sampled;

pub use model_based::{
    estimate, method_for, ComputedTorque, ControlWorkspace, Estimate, PidFeedforward, TaskGains,
};
pub use sampled::SampledData;

use crate::dynamics::Dynamics;
use crate::task::{OrientationReference, RigidBody};
use crate::winch::WinchState;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Errors of controller parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// A parameter is out of range.
    #[error("{name} must be {requirement}, got {value}")]
    InvalidParameter {
        /// Parameter name (`controller.kp`).
        name: &'static str,
        /// What the value must satisfy.
        requirement: &'static str,
        /// The value that was given.
        value: f64,
    },
    /// Per-cable gains of the wrong count.
    #[error("{name} has {got} values, but the robot has {n} cables: give one value for all cables or one per cable")]
    GainCount {
        /// Parameter name (`controller.kp`).
        name: &'static str,
        /// Values given.
        got: usize,
        /// Cables.
        n: usize,
    },
}

/// What a controller asks for at one instant, for `n` cables, and the
/// buffers it keeps from one instant to the next.
///
/// The simulator keeps one per run and hands it to every
/// [`Controller::output`] call of the run, so [`ControlOutput::workspace`]
/// carries a built-in controller's caches and buffers between instants
/// (a user controller may ignore it). Equality compares the outputs only.
#[derive(Debug, Clone)]
pub struct ControlOutput {
    /// Motor voltages \[V\], already clamped to the controller's limit.
    pub u: Vec<f64>,
    /// Time derivatives of the controller states `z` (one per state).
    pub dz: Vec<f64>,
    /// Whether each voltage was clamped.
    pub saturated: Vec<bool>,
    /// The built-in controllers' buffers and caches (see
    /// [`ControlWorkspace`]).
    pub workspace: ControlWorkspace,
}

impl PartialEq for ControlOutput {
    fn eq(&self, other: &Self) -> bool {
        self.u == other.u && self.dz == other.dz && self.saturated == other.saturated
    }
}

impl ControlOutput {
    /// Zero output for `n` cables and `nz` controller states.
    pub fn new(n: usize, nz: usize) -> Self {
        Self {
            u: vec![0.0; n],
            dz: vec![0.0; nz],
            saturated: vec![false; n],
            workspace: ControlWorkspace::default(),
        }
    }
}

/// The reference at one instant, in task and in joint space.
#[derive(Debug, Clone, Copy)]
pub struct ReferencePoint<'a> {
    /// Carrier position `p_ref` \[m\].
    pub p: Vector3<f64>,
    /// Carrier velocity `pdot_ref` [m/s].
    pub pdot: Vector3<f64>,
    /// Carrier acceleration `pddot_ref` [m/s^2].
    pub pddot: Vector3<f64>,
    /// The reference orientation with its angular velocity and
    /// acceleration (world frame; the identity at rest for a point mass).
    pub orientation: OrientationReference,
    /// `theta_ref = IK(p_ref)` \[rad\], one per cable.
    pub theta: &'a [f64],
    /// `thetadot_ref` [rad/s].
    pub thetadot: &'a [f64],
    /// `thetaddot_ref` [rad/s^2]: the time derivative of `A pdot + B
    /// thetadot = 0`.
    pub thetaddot: &'a [f64],
    /// The winch states at `theta_ref` (moment arms, `B`, ...).
    pub states: &'a [WinchState],
    /// `A = d rho / d x` (`n x 6`) at the reference pose, as the reference
    /// solver computed it for a 6-DOF platform, given only to a controller
    /// that believes the plant's geometry (`None` otherwise, and for a point
    /// mass): a controller may use it instead of computing it again.
    pub platform_jacobian: Option<&'a crate::geometry::CableJacobian<6>>,
}

/// What a controller sees at one instant.
#[derive(Debug, Clone, Copy)]
pub struct ControlContext<'a> {
    /// Time \[s\].
    pub t: f64,
    /// Measured winch angles \[rad\] (quantized by the encoder in sampled
    /// data).
    pub theta: &'a [f64],
    /// Measured winch rates [rad/s].
    pub thetadot: &'a [f64],
    /// The reference.
    pub reference: ReferencePoint<'a>,
    /// The model: kinematics, carrier, drives.
    pub dynamics: &'a Dynamics,
    /// The rigid body of a 6-DOF platform (`None` for a point mass, whose
    /// mass is `dynamics.carrier`'s).
    pub platform: Option<&'a RigidBody>,
    /// Elastic cables: their stiffness and unstretched lengths, so that a
    /// model-based controller can wind up the stretch its tensions cause
    /// (`None` for rigid cables).
    pub elastic: Option<ElasticContext<'a>>,
}

/// The elastic cables as a controller sees them.
#[derive(Debug, Clone, Copy)]
pub struct ElasticContext<'a> {
    /// `EA` and the damping.
    pub cable: &'a crate::dynamics::ElasticCable,
    /// Unstretched lengths `L0_i` \[m\], one per cable (the calibrated
    /// lengths `L_i` are `dynamics.kin.lengths`).
    pub unstretched: &'a [f64],
}

/// A controller of the winch drives of an `n`-cable robot.
pub trait Controller: Send + Sync {
    /// Number of internal states `z` for `n` cables; they start at 0.
    fn n_states(&self, n: usize) -> usize;

    /// Voltages and state derivatives into `out` (sized by
    /// [`ControlOutput::new`]) from the context and the states `z`
    /// (`z.len() == n_states(n)`).
    fn output(&self, ctx: &ControlContext, z: &[f64], out: &mut ControlOutput);

    /// Short name (`pid`, `pid-feedforward`, `computed-torque`).
    fn name(&self) -> &'static str {
        "custom"
    }

    /// Whether the controller reads `thetaddot_ref`
    /// ([`ReferencePoint::thetaddot`]); when it says no, the simulator
    /// saves solving it and the slice holds zeros.
    fn uses_reference_acceleration(&self) -> bool {
        true
    }

    /// Set the states `z` so that the first output, at zero error, is the
    /// holding voltage `u_hold` \[V\] (a bumpless start in static
    /// equilibrium, `simulation.start = "equilibrium"`). The default leaves
    /// the states at zero: right for a controller whose feedforward holds
    /// the load by itself.
    fn bumpless_states(&self, _u_hold: &[f64], _z: &mut [f64]) {}
}

/// The gains of one PID loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PidGains {
    /// Proportional gain `Kp` [V/rad] (paper: 75.5).
    pub kp: f64,
    /// Integral gain `Ki` [V/(rad s)] (paper: 10.5).
    pub ki: f64,
    /// Derivative gain `Kd` [V s/rad] (paper: 0.9).
    pub kd: f64,
}

impl Default for PidGains {
    fn default() -> Self {
        Self {
            kp: 75.5,
            ki: 10.5,
            kd: 0.9,
        }
    }
}

/// PID on each winch angle (any number of cables), clamped to `+-u_max`,
/// with conditional-integration anti-windup:
/// `u = clamp(Kp e + Ki z + Kd edot, -u_max, u_max)`, `dz/dt = e`, except
/// `dz/dt = 0` while the output is clamped and `e` would drive it further
/// into the limit, where `e = theta_ref - theta`. The states
/// `z = int e dt` [rad s] are the integrals.
///
/// Defaults are the paper's gains, the same on every cable, and the 12 V
/// rated voltage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pid {
    /// Gains: one set for all cables, or one per cable.
    pub gains: Vec<PidGains>,
    /// Voltage clamp \[V\] (paper: 12, the motor's rated voltage).
    pub u_max: f64,
}

impl Default for Pid {
    fn default() -> Self {
        Self {
            gains: vec![PidGains::default()],
            u_max: 12.0,
        }
    }
}

impl Pid {
    /// Checks the gains: all finite, `kp > 0`, `ki >= 0`, `kd >= 0`,
    /// `u_max > 0`. The error names the key, e.g. `controller.kp must be
    /// finite and > 0, got 0`.
    pub fn validate(&self) -> Result<(), ControlError> {
        let mut checks = Vec::new();
        for g in &self.gains {
            checks.push(("controller.kp", g.kp, "finite and > 0", g.kp > 0.0));
            checks.push(("controller.ki", g.ki, "finite and >= 0", g.ki >= 0.0));
            checks.push(("controller.kd", g.kd, "finite and >= 0", g.kd >= 0.0));
        }
        checks.push((
            "controller.u_max",
            self.u_max,
            "finite and > 0",
            self.u_max > 0.0,
        ));
        for (name, value, requirement, ok) in checks {
            if !(ok && value.is_finite()) {
                return Err(ControlError::InvalidParameter {
                    name,
                    requirement,
                    value,
                });
            }
        }
        Ok(())
    }
}

impl Pid {
    /// The paper's PID with gains `kp`, `ki`, `kd` on every cable and the
    /// clamp `u_max` \[V\].
    pub fn uniform(kp: f64, ki: f64, kd: f64, u_max: f64) -> Self {
        Self {
            gains: vec![PidGains { kp, ki, kd }],
            u_max,
        }
    }

    /// Check that the gains fit an `n`-cable robot: one set, or `n`.
    pub fn check_count(&self, n: usize) -> Result<(), ControlError> {
        if self.gains.len() == 1 || self.gains.len() == n {
            Ok(())
        } else {
            Err(ControlError::GainCount {
                name: "controller.kp",
                got: self.gains.len(),
                n,
            })
        }
    }

    /// The gains of cable `k` (0-based).
    pub fn gains_of(&self, k: usize) -> &PidGains {
        &self.gains[if self.gains.len() == 1 { 0 } else { k }]
    }

    /// The PID law on errors `e`, `edot` with states `z` into `out`, adding
    /// `u_ff` \[V\] (feedforward; `None` for none) before the clamp.
    ///
    /// # Panics
    ///
    /// If `z`, `edot` or `out` are shorter than `e`.
    pub fn law(
        &self,
        e: &[f64],
        edot: &[f64],
        z: &[f64],
        u_ff: Option<&[f64]>,
        out: &mut ControlOutput,
    ) {
        for k in 0..e.len() {
            let g = self.gains_of(k);
            let mut v = g.kp * e[k] + g.ki * z[k] + g.kd * edot[k];
            if let Some(ff) = u_ff {
                v += ff[k];
            }
            let clamped = v.abs() > self.u_max;
            out.u[k] = v.clamp(-self.u_max, self.u_max);
            out.saturated[k] = clamped;
            // With ki >= 0, integrating e of the sign of v grows |v|.
            out.dz[k] = if clamped && e[k] * v > 0.0 { 0.0 } else { e[k] };
        }
    }
}

/// `e = theta_ref - theta` and `edot = thetadot_ref - thetadot` of a
/// context, into `e` and `edot` (resized to the cables; no allocation once
/// they have the size).
pub(crate) fn angle_errors_into(ctx: &ControlContext, e: &mut Vec<f64>, edot: &mut Vec<f64>) {
    let r = &ctx.reference;
    e.clear();
    e.extend(r.theta.iter().zip(ctx.theta).map(|(a, b)| a - b));
    edot.clear();
    edot.extend(r.thetadot.iter().zip(ctx.thetadot).map(|(a, b)| a - b));
}

impl Controller for Pid {
    fn n_states(&self, n: usize) -> usize {
        n
    }

    // Five arrays indexed by cable: a range loop reads clearest.
    #[allow(clippy::needless_range_loop)]
    fn output(&self, ctx: &ControlContext, z: &[f64], out: &mut ControlOutput) {
        let r = &ctx.reference;
        for k in 0..ctx.theta.len() {
            let e = r.theta[k] - ctx.theta[k];
            let edot = r.thetadot[k] - ctx.thetadot[k];
            let g = self.gains_of(k);
            let v = g.kp * e + g.ki * z[k] + g.kd * edot;
            let clamped = v.abs() > self.u_max;
            out.u[k] = v.clamp(-self.u_max, self.u_max);
            out.saturated[k] = clamped;
            out.dz[k] = if clamped && e * v > 0.0 { 0.0 } else { e };
        }
    }

    fn name(&self) -> &'static str {
        "pid"
    }

    /// `z_i = u_hold,i / Ki_i`, so that `Ki z = u_hold` at zero error
    /// (`model.md` section 13). With `Ki = 0` the state stays zero: such a
    /// PID cannot hold a load without an error, and its run starts with
    /// the load dropping by that error.
    fn bumpless_states(&self, u_hold: &[f64], z: &mut [f64]) {
        for (k, (z, u)) in z.iter_mut().zip(u_hold).enumerate() {
            let ki = self.gains_of(k).ki;
            *z = if ki > 0.0 { u / ki } else { 0.0 };
        }
    }

    fn uses_reference_acceleration(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuator::Drive;

    fn v3(x: f64) -> [f64; 3] {
        [x, -x, 0.5 * x]
    }

    /// The PID's output for 3 cables.
    fn out3(pid: &Pid, e: &[f64; 3], edot: &[f64; 3], z: &[f64; 3]) -> ControlOutput {
        let mut out = ControlOutput::new(3, pid.n_states(3));
        pid.law(e, edot, z, None, &mut out);
        out
    }

    #[test]
    fn unclamped_output_is_the_pid_formula() {
        let pid = Pid::default();
        let (e, edot, z) = (v3(0.01), v3(-0.2), [0.05, -0.03, 0.0]);
        let out = out3(&pid, &e, &edot, &z);
        for k in 0..3 {
            let expected = 75.5 * e[k] + 10.5 * z[k] + 0.9 * edot[k];
            assert!((out.u[k] - expected).abs() < 1e-14, "winch {k}");
            assert!(expected.abs() < 12.0, "precondition: unclamped");
            assert_eq!(out.dz[k], e[k]);
            assert!(!out.saturated[k]);
        }
    }

    #[test]
    fn output_is_clamped_to_rated_voltage() {
        let pid = Pid::default();
        let out = out3(&pid, &v3(1.0), &[0.0; 3], &[0.0; 3]);
        assert_eq!(out.u, vec![12.0, -12.0, 12.0]);
        assert_eq!(out.saturated, vec![true; 3]);
    }

    #[test]
    fn anti_windup_stops_integration_only_into_the_limit() {
        let pid = Pid::default();
        let zero = [0.0; 3];
        // Saturated high, e > 0 pushes further: hold.
        let out = out3(&pid, &[1.0, 0.0, 0.0], &zero, &[0.0; 3]);
        assert!(out.saturated[0] && out.dz[0] == 0.0);
        // Saturated high by the integral, e < 0 pulls out: integrate.
        let out = out3(&pid, &[-0.01, 0.0, 0.0], &zero, &[5.0, 0.0, 0.0]);
        assert!(out.u[0] == 12.0 && out.saturated[0]);
        assert_eq!(out.dz[0], -0.01);
        // Saturated low, e < 0: hold; e > 0: integrate.
        let out = out3(&pid, &[-1.0, 0.0, 0.0], &zero, &[0.0; 3]);
        assert!(out.u[0] == -12.0 && out.dz[0] == 0.0);
        let out = out3(&pid, &[0.01, 0.0, 0.0], &zero, &[-5.0, 0.0, 0.0]);
        assert!(out.u[0] == -12.0 && out.dz[0] == 0.01);
    }

    #[test]
    fn validate_names_the_key() {
        assert_eq!(Pid::default().validate(), Ok(()));
        let bad = Pid::uniform(0.0, 10.5, 0.9, 12.0);
        assert_eq!(
            bad.validate().unwrap_err().to_string(),
            "controller.kp must be finite and > 0, got 0"
        );
        let bad = Pid::uniform(75.5, f64::NAN, 0.9, 12.0);
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("controller.ki"));
        let bad = Pid::uniform(75.5, 10.5, -0.9, 12.0);
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("controller.kd"));
        let bad = Pid::uniform(75.5, 10.5, 0.9, 0.0);
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("controller.u_max"));
        assert_eq!(Pid::uniform(75.5, 0.0, 0.0, 12.0).validate(), Ok(()));
    }

    /// Closed loop of winch 1 with the default direct drive, eq. (42):
    /// `G_v thetaddot + L_v thetadot + load_v = u`, a constant load voltage
    /// `load_v = S_v M_M`, step reference `theta_ref`. Explicit Euler.
    /// `anti_windup = false` integrates `e` always. Returns
    /// `(max overshoot \[rad\], final error \[rad\])`.
    fn step_response(theta_ref: f64, load_v: f64, t_end: f64, anti_windup: bool) -> (f64, f64) {
        let c = Drive::default().coefficients();
        let pid = Pid::default();
        let dt = 2e-5;
        assert!(
            dt < c.g_v / (c.l_v + pid.gains_of(0).kd),
            "precondition: Euler resolves the fast pole"
        );
        let (mut theta, mut w, mut z) = (0.0_f64, 0.0_f64, 0.0_f64);
        let mut overshoot = 0.0_f64;
        for _ in 0..(t_end / dt).round() as usize {
            let (e, edot) = (theta_ref - theta, -w);
            let (u, dz) = if anti_windup {
                let out = out3(&pid, &[e, 0.0, 0.0], &[edot, 0.0, 0.0], &[z, 0.0, 0.0]);
                (out.u[0], out.dz[0])
            } else {
                let g = pid.gains_of(0);
                let v = g.kp * e + g.ki * z + g.kd * edot;
                (v.clamp(-pid.u_max, pid.u_max), e)
            };
            let wdot = (u - c.l_v * w - load_v) / c.g_v;
            theta += dt * w;
            w += dt * wdot;
            z += dt * dz;
            overshoot = overshoot.max(theta - theta_ref);
        }
        (overshoot, theta_ref - theta)
    }

    #[test]
    fn pid_removes_step_error_under_constant_load() {
        let load_v = 2.0;
        // Proportional action alone would leave load_v / kp = 0.026 rad.
        let (_, e_short) = step_response(1.0, load_v, 1.0, true);
        assert!(
            e_short > 0.5 * load_v / 75.5,
            "precondition: the integral is needed ({e_short})"
        );
        let (overshoot, e_final) = step_response(1.0, load_v, 60.0, true);
        assert!(e_final.abs() < 1e-4, "final error {e_final} rad");
        assert!(overshoot < 1e-3, "overshoot {overshoot} rad");
    }

    #[test]
    fn anti_windup_limits_overshoot_after_long_saturation() {
        // 200 rad against a load of 11 V: about 4 s at the 12 V clamp.
        let (theta_ref, load_v, t_end) = (200.0, 11.0, 30.0);
        let (with, e_with) = step_response(theta_ref, load_v, t_end, true);
        let (without, _) = step_response(theta_ref, load_v, t_end, false);
        assert!(
            without > 10.0,
            "precondition: windup overshoots ({without} rad)"
        );
        assert!(
            with < 0.01 && with < 0.1 * without,
            "overshoot {with} rad with, {without} rad without anti-windup"
        );
        assert!(e_with.abs() < 0.05, "final error {e_with} rad");
    }
}
