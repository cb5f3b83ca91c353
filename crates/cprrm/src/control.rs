//! Winch-angle controllers (`docs/model.md`, section 5).
//!
//! A [`Controller`] is a pure function of the winch-angle error, its rate and
//! the controller's own states `z`. It does not integrate anything itself: it
//! returns `dz/dt` in [`ControlOutput::dz`], and the simulator appends `z` to
//! its ODE state, so the integrator (with its step control and event
//! location) integrates the controller too.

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
}

/// What a controller asks for at one instant, for `n` cables.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOutput {
    /// Motor voltages \[V\], already clamped to the controller's limit.
    pub u: Vec<f64>,
    /// Time derivatives of the controller states `z` (one per state).
    pub dz: Vec<f64>,
    /// Whether each voltage was clamped.
    pub saturated: Vec<bool>,
}

impl ControlOutput {
    /// Zero output for `n` cables and `nz` controller states.
    pub fn new(n: usize, nz: usize) -> Self {
        Self {
            u: vec![0.0; n],
            dz: vec![0.0; nz],
            saturated: vec![false; n],
        }
    }
}

/// A controller of the winch angles of an `n`-cable robot.
pub trait Controller: Send + Sync {
    /// Number of internal states `z` for `n` cables, integrated by the
    /// simulator from `ControlOutput::dz`; they start at 0.
    fn n_states(&self, n: usize) -> usize;

    /// Voltages and state derivatives into `out` (sized by
    /// [`ControlOutput::new`]) from the angle error `e = theta_ref - theta`
    /// \[rad\], its rate `edot` [rad/s] (one entry per cable) and the states
    /// `z` (`z.len() == n_states(n)`).
    fn output(&self, e: &[f64], edot: &[f64], z: &[f64], out: &mut ControlOutput);
}

/// PID on each winch angle (any number of cables) with the same gains, clamped to `+-u_max`, with
/// conditional-integration anti-windup:
/// `u = clamp(Kp e + Ki z + Kd edot, -u_max, u_max)`, `dz/dt = e`, except
/// `dz/dt = 0` while the output is clamped and `e` would drive it further
/// into the limit. The states `z = int e dt` [rad s] are the integrals.
///
/// Defaults are the paper's gains and the 12 V rated voltage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pid {
    /// Proportional gain `Kp` [V/rad] (paper: 75.5).
    pub kp: f64,
    /// Integral gain `Ki` [V/(rad s)] (paper: 10.5).
    pub ki: f64,
    /// Derivative gain `Kd` [V s/rad] (paper: 0.9).
    pub kd: f64,
    /// Voltage clamp \[V\] (paper: 12, the motor's rated voltage).
    pub u_max: f64,
}

impl Default for Pid {
    fn default() -> Self {
        Self {
            kp: 75.5,
            ki: 10.5,
            kd: 0.9,
            u_max: 12.0,
        }
    }
}

impl Pid {
    /// Checks the gains: all finite, `kp > 0`, `ki >= 0`, `kd >= 0`,
    /// `u_max > 0`. The error names the key, e.g. `controller.kp must be
    /// finite and > 0, got 0`.
    pub fn validate(&self) -> Result<(), ControlError> {
        let checks = [
            ("controller.kp", self.kp, "finite and > 0", self.kp > 0.0),
            ("controller.ki", self.ki, "finite and >= 0", self.ki >= 0.0),
            ("controller.kd", self.kd, "finite and >= 0", self.kd >= 0.0),
            (
                "controller.u_max",
                self.u_max,
                "finite and > 0",
                self.u_max > 0.0,
            ),
        ];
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

impl Controller for Pid {
    fn n_states(&self, n: usize) -> usize {
        n
    }

    /// # Panics
    ///
    /// If `z` or `out` are shorter than `e`.
    fn output(&self, e: &[f64], edot: &[f64], z: &[f64], out: &mut ControlOutput) {
        for k in 0..e.len() {
            let v = self.kp * e[k] + self.ki * z[k] + self.kd * edot[k];
            let clamped = v.abs() > self.u_max;
            out.u[k] = v.clamp(-self.u_max, self.u_max);
            out.saturated[k] = clamped;
            // With ki >= 0, integrating e of the sign of v grows |v|.
            out.dz[k] = if clamped && e[k] * v > 0.0 { 0.0 } else { e[k] };
        }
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
        pid.output(e, edot, z, &mut out);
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
        let bad = Pid {
            kp: 0.0,
            ..Pid::default()
        };
        assert_eq!(
            bad.validate().unwrap_err().to_string(),
            "controller.kp must be finite and > 0, got 0"
        );
        let bad = Pid {
            ki: f64::NAN,
            ..Pid::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("controller.ki"));
        let bad = Pid {
            kd: -0.9,
            ..Pid::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("controller.kd"));
        let bad = Pid {
            u_max: 0.0,
            ..Pid::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("controller.u_max"));
        assert_eq!(
            Pid {
                ki: 0.0,
                kd: 0.0,
                ..Pid::default()
            }
            .validate(),
            Ok(())
        );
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
            dt < c.g_v / (c.l_v + pid.kd),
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
                let v = pid.kp * e + pid.ki * z + pid.kd * edot;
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
