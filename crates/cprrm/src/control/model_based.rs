//! Model-based controllers: PID with the inverse-dynamics feedforward, and
//! task-space computed torque (`docs/model.md`, section 6).
//!
//! Both go through the tension distribution ([`crate::tension`]): the
//! wrench the cables must supply, `W = m (xddot + g e_z)` for a point mass,
//! is shared out as tensions `T` with `-A^T T = W`, and the drive equations
//! (eq. 42) turn the winch motion and `M = B T` into voltages.

use super::{ControlContext, ControlOutput, Controller, Pid};
use crate::geometry::{CableJacobian, CableVector};
use crate::platform::Pose;
use crate::task::{PointMass, ReferenceDistribution, RigidBody, TaskSpace};
use crate::tension::{Method, TensionLimits, TensionSolver};
use crate::winch::WinchState;
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Tensions \[N\] for the wrench `w` \[N, N m\] the cables must supply
/// (`-A^T T = w`): the distribution of `method` within `limits`; where it
/// fails (a singular `A`), the least-norm solution. The tensions are used
/// whether or not they are feasible: a rigid model lets a cable push, and
/// the summary reports it.
fn tensions<const K: usize>(
    a: &CableJacobian<K>,
    w: &SVector<f64, K>,
    method: &Method,
    limits: &TensionLimits,
    solver: &mut TensionSolver,
) -> CableVector {
    match solver.distribute(a, w, limits, method) {
        Ok(_) => CableVector::from_column_slice(solver.tensions()),
        Err(_) => least_norm(a, w),
    }
}

/// The least-norm tensions of `-A^T T = w` (zero for a singular `A`).
fn least_norm<const K: usize>(a: &CableJacobian<K>, w: &SVector<f64, K>) -> CableVector {
    let ata: SMatrix<f64, K, K> = a.transpose() * a;
    let y = ata
        .cholesky()
        .map_or_else(SVector::zeros, |ch| ch.solve(&-w));
    a * y
}

/// The wrench \[N, N m\] the cables must supply for the acceleration
/// `xddot` at `pose` with twist `xdot`: `W = M xddot + c - w_g` (for a
/// point mass `m (xddot + g e_z)`).
fn wrench<S: TaskSpace<K>, const K: usize>(
    body: &S,
    pose: &Pose,
    xdot: &SVector<f64, K>,
    xddot: &SVector<f64, K>,
) -> SVector<f64, K> {
    let (mm, free) = body.mass_and_free_wrench(pose, xdot);
    mm * xddot - free
}

/// The tension-distribution method a model-based controller of an
/// `n`-cable robot with `k` degrees of freedom uses: `unique` for a square
/// structure matrix, else `method`.
pub fn method_for(n: usize, k: usize, method: &Method) -> &Method {
    const UNIQUE: Method = Method::Unique;
    if n == k {
        &UNIQUE
    } else {
        method
    }
}

/// The point mass of a context (`dynamics.carrier`).
fn point_mass(ctx: &ControlContext) -> PointMass {
    let c = &ctx.dynamics.carrier;
    PointMass {
        mass_kg: c.mass_kg,
        gravity_m_per_s2: c.gravity_m_per_s2,
    }
}

/// The tensions of the reference wrench along the reference of `ctx`
/// ([`crate::task::reference_distribution`]) into `t_ref`; the least-norm
/// solution where the distribution fails.
fn reference_tensions<S: TaskSpace<K>, const K: usize>(
    body: &S,
    ctx: &ControlContext,
    method: &Method,
    limits: &TensionLimits,
    dist: &mut ReferenceDistribution<K>,
    t_ref: &mut Vec<f64>,
) {
    let r = &ctx.reference;
    let geometry = &ctx.dynamics.kin.geometry;
    let reference = crate::trajectory::Reference {
        p: r.p,
        pdot: r.pdot,
        pddot: r.pddot,
    };
    let method = method_for(r.theta.len(), K, method);
    t_ref.clear();
    let known_a = r.platform_jacobian.map(|a| a.as_slice());
    match dist.solve(
        body,
        geometry,
        &reference,
        &r.orientation,
        limits,
        method,
        known_a,
    ) {
        Ok(_) => t_ref.extend_from_slice(dist.tensions()),
        Err(_) => {
            let pose = S::reference_pose(&r.p, &r.orientation);
            let (xdot, xddot) = S::reference_twist(&r.pdot, &r.pddot, &r.orientation);
            let (_, a) = S::rho_jacobian(geometry, &pose);
            t_ref.extend(least_norm(&a, &wrench(body, &pose, &xdot, &xddot)).iter());
        }
    }
}

/// The buffers and caches a built-in model-based controller keeps from one
/// instant of a run to the next ([`ControlOutput::workspace`]): the
/// feedforward of the last reference instant, the reference's inverse
/// dynamics with the tension solver's warm start, and the angle errors.
///
/// The feedforward depends on the reference only, not on the state: it is
/// kept with the reference it was computed from (bit for bit: time, task
/// and joint reference, winch states, model) and reused when the next
/// instant has the same (Dormand-Prince's last two stages share their
/// time, and the reference solver then returns the same reference), so the
/// numbers are those of solving it again.
#[derive(Debug, Clone, Default)]
pub struct ControlWorkspace {
    point_mass: ReferenceDistribution<3>,
    platform: ReferenceDistribution<6>,
    solver: TensionSolver,
    /// The bits of the reference the feedforward below was computed from
    /// (empty: none).
    key: Vec<u64>,
    /// The bits of the current instant's reference.
    key_now: Vec<u64>,
    /// Feedforward voltages \[V\] at `key`.
    u_ff: Vec<f64>,
    /// Reference tensions \[N\] at `key`.
    t_ref: Vec<f64>,
    e: Vec<f64>,
    edot: Vec<f64>,
}

impl ControlWorkspace {
    /// Whether the feedforward kept is that of the reference of `ctx`; if
    /// not, its key becomes that reference's.
    fn holds(&mut self, ctx: &ControlContext) -> bool {
        let r = &ctx.reference;
        let k = &mut self.key_now;
        k.clear();
        k.push(ctx.t.to_bits());
        k.push(std::ptr::from_ref(ctx.dynamics) as usize as u64);
        k.push(
            ctx.platform
                .map_or(0, |p| std::ptr::from_ref(p) as usize as u64),
        );
        let o = &r.orientation;
        for v in [r.p, r.pdot, r.pddot, o.omega, o.omegadot] {
            k.extend(v.iter().map(|x| x.to_bits()));
        }
        k.extend(o.q.coords.iter().map(|x| x.to_bits()));
        for v in [r.theta, r.thetadot, r.thetaddot] {
            k.push(v.len() as u64);
            k.extend(v.iter().map(|x| x.to_bits()));
        }
        for st in r.states {
            k.extend(
                [
                    st.theta, st.u, st.r, st.dr, st.ddr, st.lw, st.dlw, st.ddlw, st.gamma,
                    st.dgamma, st.s, st.ds, st.dds,
                ]
                .iter()
                .map(|x| x.to_bits()),
            );
            k.push(st.region as u64);
            k.push(st.arc as u64);
        }
        if self.key == self.key_now {
            return true;
        }
        std::mem::swap(&mut self.key, &mut self.key_now);
        false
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
        let mut ws = ControlWorkspace::default();
        self.feedforward_into(ctx, &mut ws);
        ws.u_ff
    }

    /// The feedforward voltages and the reference tensions `T_ref` \[N\]
    /// they hold into `ws.u_ff` and `ws.t_ref`, unless they are those of
    /// this reference already.
    fn feedforward_into(&self, ctx: &ControlContext, ws: &mut ControlWorkspace) {
        if ws.holds(ctx) {
            return;
        }
        let r = &ctx.reference;
        let d = ctx.dynamics;
        let n = r.theta.len();
        // The one branch on the motion pattern.
        match ctx.platform {
            None => reference_tensions(
                &point_mass(ctx),
                ctx,
                &self.method,
                &self.limits,
                &mut ws.point_mass,
                &mut ws.t_ref,
            ),
            Some(body) => reference_tensions(
                body,
                ctx,
                &self.method,
                &self.limits,
                &mut ws.platform,
                &mut ws.t_ref,
            ),
        }
        let acc = d.kin.accounting;
        let c = d.coefficients();
        let t_ref = &ws.t_ref;
        ws.u_ff.clear();
        ws.u_ff.extend((0..n).map(|i| {
            // `B` of the controller's own drum at theta_ref (on the
            // reference's arc): a drum-radius error reaches it.
            let b = d.kin.winches[i]
                .eval_on_arc_near(r.theta[i], r.states[i].arc, &r.states[i])
                .b(acc);
            c[i].g_v * r.thetaddot[i] + c[i].l_v * r.thetadot[i] + c[i].s_v * b * t_ref[i]
        }));
    }
}

/// Add to the angle errors `e` the winch-angle offsets \[rad\] that wind
/// up the stretch of elastic cables at the tensions `t_ref` \[N\]: the
/// reference angles of the rigid inverse kinematics take up `L_i - rho_i`;
/// a cable of unstretched length `L0_i` carrying `T_i` needs
/// `L0_i (1 + T_i/EA) - rho_i`, so each angle moves by
/// `(L0_i (1 + T_i/EA) - L_i) / B_i`. Nothing for rigid cables.
fn add_stretch_offsets(ctx: &ControlContext, t_ref: &[f64], e: &mut [f64]) {
    let Some(el) = ctx.elastic else {
        return;
    };
    let kin = &ctx.dynamics.kin;
    let acc = kin.accounting;
    let r = &ctx.reference;
    for (i, e) in e.iter_mut().enumerate().take(r.theta.len()) {
        let l0 = el.unstretched[i];
        let need = l0 * (1.0 + t_ref[i].max(0.0) / el.cable.ea_n);
        *e += (need - kin.lengths[i]) / r.states[i].b(acc);
    }
}

impl Controller for PidFeedforward {
    fn n_states(&self, n: usize) -> usize {
        n
    }

    fn output(&self, ctx: &ControlContext, z: &[f64], out: &mut ControlOutput) {
        // The workspace is out of `out` while `out` takes the law's output.
        let mut ws = std::mem::take(&mut out.workspace);
        self.feedforward_into(ctx, &mut ws);
        let ControlWorkspace {
            e,
            edot,
            t_ref,
            u_ff,
            ..
        } = &mut ws;
        super::angle_errors_into(ctx, e, edot);
        // Elastic cables: the winch winds the stretch up too.
        add_stretch_offsets(ctx, t_ref, e);
        self.pid.law(e, edot, z, Some(u_ff), out);
        out.workspace = ws;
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

/// The state of the platform (or point mass) as a controller can know it
/// from its measurements: [`estimate`].
#[derive(Debug, Clone)]
pub struct Estimate<const K: usize> {
    /// The pose by forward kinematics of the measured angles (least squares
    /// for `n > K`), from the reference pose as the first guess; the
    /// reference pose itself where forward kinematics fails.
    pub pose: Pose,
    /// The twist `xdot` \[m/s, rad/s\] from `A xdot = -D thetadot` by least
    /// squares (the reference's where `A^T A` is singular); for a platform
    /// `(v, omega)` with `omega` in the world frame.
    pub xdot: SVector<f64, K>,
    /// The structure matrix `A = d rho / dx` (n x K) at [`Estimate::pose`]:
    /// the cables' wrench is `-A^T T`.
    pub structure_matrix: CableJacobian<K>,
    /// The winch states at the measured angles (the reference's where a
    /// measured angle is outside its drum's range).
    pub states: Vec<WinchState>,
}

/// The pose, twist and structure matrix of `ctx`'s robot estimated from its
/// measured angles and rates, in the task space `S`: what task-space
/// computed torque and a Python controller (`cprrm.simulate(...,
/// controller=f)`) work with.
pub fn estimate<S: TaskSpace<K>, const K: usize>(ctx: &ControlContext) -> Estimate<K> {
    let kin = &ctx.dynamics.kin;
    let r = &ctx.reference;
    let n = ctx.theta.len();
    let acc = kin.accounting;
    let pose_ref = S::reference_pose(&r.p, &r.orientation);
    let (xdot_ref, _) = S::reference_twist(&r.pdot, &r.pddot, &r.orientation);
    // Winch states at the measured angles (the reference's where the
    // measurement is out of the drum's range).
    let st: Vec<WinchState> = kin
        .eval_all(ctx.theta)
        .unwrap_or_else(|_| r.states.to_vec());
    let x = S::fk(kin, &st, &pose_ref).unwrap_or(pose_ref);
    let (_, a) = S::rho_jacobian(&kin.geometry, &x);
    // xdot from A xdot = -D thetadot, by least squares.
    let dtd = CableVector::from_fn(n, |i, _| -st[i].b(acc) * ctx.thetadot[i]);
    let ata: SMatrix<f64, K, K> = a.transpose() * &a;
    let xdot = ata
        .cholesky()
        .map_or(xdot_ref, |ch| ch.solve(&(a.transpose() * &dtd)));
    Estimate {
        pose: x,
        xdot,
        structure_matrix: a,
        states: st,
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
    /// Degrees of freedom of the task space, 3 (`3T`) or 6 (`3R3T`): the
    /// number of integral states. For a platform the same gains act on
    /// the rotation: `e_R = log(R_ref R^T)` \[rad\], `Kp` [1/s^2] and `Kd`
    /// [1/s] per axis.
    pub dof: usize,
}

impl ComputedTorque {
    /// The law in the task space `S`: see the type's docs.
    fn law<S: TaskSpace<K>, const K: usize>(
        &self,
        body: &S,
        ctx: &ControlContext,
        z: &[f64],
        out: &mut ControlOutput,
    ) {
        let d = ctx.dynamics;
        let kin = &d.kin;
        let r = &ctx.reference;
        let n = ctx.theta.len();
        let acc = kin.accounting;
        let pose_ref = S::reference_pose(&r.p, &r.orientation);
        let (xdot_ref, xddot_ref) = S::reference_twist(&r.pdot, &r.pddot, &r.orientation);
        let Estimate {
            pose: x,
            xdot,
            structure_matrix: a,
            states: st,
        } = estimate::<S, K>(ctx);
        let mut rho = CableVector::zeros(n);
        let mut a2 = CableJacobian::<K>::zeros(n);
        let mut adot_xdot = CableVector::zeros(n);
        S::rho_jacobian_curvature_into(&kin.geometry, &x, &xdot, &mut rho, &mut a2, &mut adot_xdot);
        let g = &self.gains;
        let e_x = S::pose_error(&pose_ref, &x);
        let edot_x = xdot_ref - xdot;
        let zi = SVector::<f64, K>::from_fn(|i, _| z[i]);
        let xddot = xddot_ref + g.kp_per_s2 * e_x + g.kd_per_s * edot_x + g.ki_per_s3 * zi;
        let t = tensions(
            &a,
            &wrench(body, &x, &xdot, &xddot),
            method_for(n, K, &self.method),
            &self.limits,
            &mut out.workspace.solver,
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
        for k in 0..K {
            out.dz[k] = if any_clamped { 0.0 } else { e_x[k] };
        }
    }
}

impl Controller for ComputedTorque {
    fn n_states(&self, _n: usize) -> usize {
        self.dof
    }

    fn output(&self, ctx: &ControlContext, z: &[f64], out: &mut ControlOutput) {
        match ctx.platform {
            None => self.law(&point_mass(ctx), ctx, z, out),
            Some(body) => self.law::<RigidBody, 6>(body, ctx, z, out),
        }
    }

    fn name(&self) -> &'static str {
        "computed-torque"
    }
}
