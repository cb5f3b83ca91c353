//! Model-based controllers: PID with the inverse-dynamics feedforward, and
//! task-space computed torque (`docs/model.md`, section 6).
//!
//! Both go through the tension distribution ([`crate::tension`]): the
//! wrench the cables must supply, `W = m (xddot + g e_z)` for a point mass,
//! is shared out as tensions `T` with `-A^T T = W`, and the drive equations
//! (eq. 42) turn the winch motion and `M = B T` into voltages.

use super::{ControlContext, ControlOutput, Controller, Pid};
use crate::dynamics::Dynamics;
use crate::geometry::CableVector;
use crate::tension::{distribute, Method, TensionLimits};
use crate::winch::WinchState;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Tensions \[N\] for the wrench `w` \[N\] at `p` \[m\]: the distribution of
/// `method` within `limits`; where it fails (a singular `A`), the
/// least-norm solution. The tensions are used whether or not they are
/// feasible: a rigid model lets a cable push, and the summary reports it.
fn tensions(
    dynamics: &Dynamics,
    p: &Vector3<f64>,
    w: &Vector3<f64>,
    method: &Method,
    limits: &TensionLimits,
) -> CableVector {
    let a = dynamics.kin.geometry.jacobian(p);
    match distribute(&a, w, limits, method) {
        Ok(d) => d.tensions,
        Err(_) => {
            let ata: Matrix3<f64> = a.transpose() * &a;
            let y = ata.lu().solve(&-w).unwrap_or_else(Vector3::zeros);
            a * y
        }
    }
}

/// The wrench \[N\] the cables must supply for the carrier acceleration
/// `a` [m/s^2]: `m (a + g e_z)`.
fn wrench(dynamics: &Dynamics, a: &Vector3<f64>) -> Vector3<f64> {
    let c = &dynamics.carrier;
    c.mass_kg * (a + Vector3::new(0.0, 0.0, c.gravity_m_per_s2))
}

/// The tension-distribution method of a model-based controller:
/// `unique` for a square `A`, else `method`.
fn method_for(n: usize, method: &Method) -> Method {
    if n == 3 {
        Method::Unique
    } else {
        method.clone()
    }
}

/// PID plus the inverse-dynamics feedforward of the reference:
/// `u = PID(e) + G thetaddot_ref + L_v thetadot_ref + S_v B T_ref`, with
/// `T_ref` the tension distribution of the reference wrench
/// `m (pddot_ref + g e_z)` at `p_ref` (the unique solve for 3 cables).
#[derive(Debug, Clone)]
pub struct PidFeedforward {
    /// The feedback PID (the clamp applies to the sum).
    pub pid: Pid,
    /// Tension distribution for `n > 3` cables (3 cables: the unique solve).
    pub method: Method,
    /// Tension limits of the distribution.
    pub limits: TensionLimits,
}

impl PidFeedforward {
    /// The feedforward voltages \[V\] at the reference of `ctx`.
    pub fn feedforward(&self, ctx: &ControlContext) -> Vec<f64> {
        let r = &ctx.reference;
        let d = ctx.dynamics;
        let n = r.theta.len();
        let t_ref = tensions(
            d,
            &r.p,
            &wrench(d, &r.pddot),
            &method_for(n, &self.method),
            &self.limits,
        );
        let acc = d.kin.accounting;
        let c = d.coefficients();
        (0..n)
            .map(|i| {
                // `B` of the controller's own drum at theta_ref (on the
                // reference's arc): a drum-radius error reaches it.
                let b = d.kin.winches[i]
                    .eval_on_arc_near(r.theta[i], r.states[i].arc, &r.states[i])
                    .b(acc);
                c[i].g_v * r.thetaddot[i] + c[i].l_v * r.thetadot[i] + c[i].s_v * b * t_ref[i]
            })
            .collect()
    }
}

impl Controller for PidFeedforward {
    fn n_states(&self, n: usize) -> usize {
        n
    }

    fn output(&self, ctx: &ControlContext, z: &[f64], out: &mut ControlOutput) {
        let (e, edot) = super::angle_errors(ctx);
        let ff = self.feedforward(ctx);
        self.pid.law(&e, &edot, z, Some(&ff), out);
    }

    fn name(&self) -> &'static str {
        "pid-feedforward"
    }
}

/// Task-space gains of [`ComputedTorque`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TaskGains {
    /// Position gain `Kp` [1/s^2] (default 900: a 30 rad/s loop).
    pub kp_per_s2: f64,
    /// Velocity gain `Kd` [1/s] (default 60: critically damped).
    pub kd_per_s: f64,
    /// Integral gain `Ki` [1/s^3] (default 0).
    pub ki_per_s3: f64,
}

impl Default for TaskGains {
    fn default() -> Self {
        Self {
            kp_per_s2: 900.0,
            kd_per_s: 60.0,
            ki_per_s3: 0.0,
        }
    }
}

/// Computed torque in task space:
/// `xddot_cmd = xddot_ref + Kp e_x + Kd edot_x + Ki int e_x`, with the pose
/// `x` estimated by forward kinematics of the measured angles (least squares
/// for `n > 3`) and `xdot` from `A xdot = -D thetadot`. The wrench
/// `m (xddot_cmd + g e_z)` is distributed as tensions `T`, and
/// `u_i = G_v thetaddot_cmd_i + L_v thetadot_i + S_v B_i T_i`, with
/// `thetaddot_cmd = -D^-1 (A xddot_cmd + Adot xdot + B' thetadot^2)`.
/// Clamped to `+-u_max`; the integral holds while any voltage is clamped.
#[derive(Debug, Clone)]
pub struct ComputedTorque {
    /// Task-space gains.
    pub gains: TaskGains,
    /// Tension distribution for `n > 3` cables (3 cables: the unique solve).
    pub method: Method,
    /// Tension limits of the distribution.
    pub limits: TensionLimits,
    /// Voltage clamp \[V\].
    pub u_max: f64,
}

impl Controller for ComputedTorque {
    fn n_states(&self, _n: usize) -> usize {
        3
    }

    fn output(&self, ctx: &ControlContext, z: &[f64], out: &mut ControlOutput) {
        let d = ctx.dynamics;
        let kin = &d.kin;
        let r = &ctx.reference;
        let n = ctx.theta.len();
        let acc = kin.accounting;
        // Winch states at the measured angles (the reference's where the
        // measurement is out of the drum's range).
        let st: Vec<WinchState> = kin
            .eval_all(ctx.theta)
            .unwrap_or_else(|_| r.states.to_vec());
        let x = kin.fk_states(&st, &r.p).unwrap_or(r.p);
        let (_, a, _) = kin.geometry.rho_jacobian_curvature(&x, &Vector3::zeros());
        // xdot from A xdot = -D thetadot, by least squares.
        let dtd = CableVector::from_fn(n, |i, _| -st[i].b(acc) * ctx.thetadot[i]);
        let ata: Matrix3<f64> = a.transpose() * &a;
        let xdot = ata.lu().solve(&(a.transpose() * &dtd)).unwrap_or(r.pdot);
        let (_, _, adot_xdot) = kin.geometry.rho_jacobian_curvature(&x, &xdot);
        let g = &self.gains;
        let e_x = r.p - x;
        let edot_x = r.pdot - xdot;
        let zi = Vector3::new(z[0], z[1], z[2]);
        let xddot = r.pddot + g.kp_per_s2 * e_x + g.kd_per_s * edot_x + g.ki_per_s3 * zi;
        let t = tensions(
            d,
            &x,
            &wrench(d, &xddot),
            &method_for(n, &self.method),
            &self.limits,
        );
        let axdd = &a * xddot;
        let c = d.coefficients();
        let mut any_clamped = false;
        for i in 0..n {
            let b = st[i].b(acc);
            let td = ctx.thetadot[i];
            let thetaddot = -(axdd[i] + adot_xdot[i] + st[i].db(acc) * td * td) / b;
            let v = c[i].g_v * thetaddot + c[i].l_v * td + c[i].s_v * b * t[i];
            let clamped = v.abs() > self.u_max;
            out.u[i] = v.clamp(-self.u_max, self.u_max);
            out.saturated[i] = clamped;
            any_clamped |= clamped;
        }
        for k in 0..3 {
            out.dz[k] = if any_clamped { 0.0 } else { e_x[k] };
        }
    }

    fn name(&self) -> &'static str {
        "computed-torque"
    }
}
