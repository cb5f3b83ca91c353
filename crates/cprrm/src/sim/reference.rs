//! The reference in winch coordinates: inverse kinematics of the path at
//! the output samples and at any instant the loop needs.

use super::*;
use crate::dynamics::DynamicsError;
use crate::geometry::{CableJacobian, CableVector, DOF_3T};
use crate::integrate::output_times;
use crate::kinematics::{KinematicsError, WinchStates};
use crate::platform::{self, Pose};
use crate::task::{OrientationReference, RigidBody, TaskSpace};
use crate::trajectory::Reference;
use crate::winch::{Accounting, Winch, WinchError, WinchState};
use nalgebra::Vector3;

/// The reference in winch coordinates at one instant: `theta_ref =
/// IK(p_ref)` and `thetadot_ref`, with the winch states.
#[derive(Debug, Clone)]
pub(super) struct RefPoint {
    /// Time \[s\].
    pub(super) t: f64,
    /// `p_ref(t)` \[m\], the point the angles belong to.
    pub(super) p: Vector3<f64>,
    /// Reference winch rates [rad/s].
    pub(super) thetadot: Vec<f64>,
    /// Reference winch accelerations [rad/s^2].
    pub(super) thetaddot: Vec<f64>,
    /// Reference winch states (with the angles).
    pub(super) st: WinchStates,
    /// Per winch: the target length lies in a jump of `w + lw`.
    pub(super) gap: Vec<bool>,
}

/// The reference motion in winch coordinates (`theta_ref = IK(p_ref)`,
/// `thetadot_ref` and the winch states) at a model's output times.
///
/// Every run computes these at each output sample. Runs that share the
/// robot, the winches and their calibration, the path, the duration and the
/// output interval (a sweep over controller, motor, gear or carrier
/// parameters) can share one table through [`run_observed`] instead: each
/// run then solves the reference inverse kinematics only at its integration
/// stages. The table holds the same Newton solutions, so results agree with
/// [`run`] to round-off.
///
/// The table stops at the first output time where the reference cannot be
/// solved (for example, a path that leaves the box); a run computes what
/// lies beyond, and reports that error itself.
#[derive(Debug, Clone)]
pub struct ReferenceSamples {
    pub(super) points: Vec<RefPoint>,
    /// Model fingerprint: calibrated lengths \[m\], start angles \[rad\],
    /// accounting, output interval and duration \[s\].
    pub(super) lengths: CableVector,
    pub(super) theta0: CableVector,
    pub(super) accounting: Accounting,
    pub(super) dt_out_s: f64,
    pub(super) t_end_s: f64,
}

impl ReferenceSamples {
    /// Solve the reference of `model` at its output times.
    pub fn new(model: &Model) -> Result<Self, SimError> {
        let mut solver = ReferenceSolver::new(model)?;
        let kin = &model.dynamics.kin;
        let mut points = Vec::new();
        let times = std::iter::once(0.0).chain(output_times(0.0, model.t_end_s, model.dt_out_s));
        for t in times {
            let r = model.trajectory.eval(t);
            let o = model.reference_orientation(t);
            if solver.solve(model, t, &r, &o, None).is_err() {
                break;
            }
            points.push(RefPoint {
                t,
                p: r.p,
                thetadot: solver.thetadot.clone(),
                thetaddot: solver.thetaddot.clone(),
                st: solver.st.clone(),
                gap: solver.gap.clone(),
            });
        }
        Ok(Self {
            points,
            lengths: kin.lengths.clone(),
            theta0: model.theta0.clone(),
            accounting: kin.accounting,
            dt_out_s: model.dt_out_s,
            t_end_s: model.t_end_s,
        })
    }

    /// Number of output times covered (from `t = 0`).
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether no output time is covered (the reference fails at `t = 0`).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Whether the table was made for a model like `model`: the same
    /// calibrated cable lengths, start angles, accounting, output interval
    /// and duration. (At each use, the point `p_ref` is also compared
    /// exactly.)
    pub fn fits(&self, model: &Model) -> bool {
        let kin = &model.dynamics.kin;
        self.lengths == kin.lengths
            && self.theta0 == model.theta0
            && self.accounting == kin.accounting
            && self.dt_out_s == model.dt_out_s
            && self.t_end_s == model.t_end_s
    }
}

/// If `len` lies inside an upward jump of the taken-up length `w + lw` at
/// either end of `arc` (so that no angle gives it), the state at that
/// junction on the arc below it.
pub(super) fn jump_at(w: &dyn Winch, len: f64, acc: Accounting, arc: usize) -> Option<WinchState> {
    [arc, arc + 1]
        .into_iter()
        .filter(|&j| j >= 1 && j < w.n_arcs())
        .find_map(|j| {
            let th = w.arc_start(j);
            let below = w.eval_on_arc(th, j - 1);
            let above = w.eval_on_arc(th, j);
            (below.taken_up(acc) < len && len < above.taken_up(acc)).then_some(below)
        })
}

pub(super) fn winch_err(i: usize, source: WinchError) -> DynamicsError {
    DynamicsError::Kinematics(KinematicsError::Winch {
        winch: i + 1,
        source,
    })
}

/// The one task-to-joint reference solver: `theta_ref = IK(p_ref)` per
/// winch, warm-started from the last solution, with `thetadot_ref =
/// -D^-1 A pdot_ref`. A length inside a jump of `w + lw` has no angle: the
/// reference holds at the junction, with zero rate, and `gap` says so (see
/// [`ReferenceGap`]).
#[derive(Debug, Clone)]
pub struct ReferenceSolver {
    /// Time \[s\] of the last solution (NaN: none); Dormand-Prince evaluates
    /// its last two stages at the same time.
    pub(super) t: f64,
    /// Reference winch states (with the angles) at `t`; also the warm start
    /// of the next solve.
    pub(super) st: WinchStates,
    /// Reference winch rates [rad/s] at `t`.
    pub(super) thetadot: Vec<f64>,
    /// Reference winch accelerations [rad/s^2] at `t` (zero unless
    /// `accelerations` is set).
    pub(super) thetaddot: Vec<f64>,
    /// Whether to solve the accelerations (the controller uses them).
    pub(super) accelerations: bool,
    /// Per winch: the reference at `t` lies in a jump of `w + lw`.
    pub(super) gap: Vec<bool>,
    /// Buffers for `rho(p_ref)` and `A(p_ref)` (robots of other than 3
    /// cables; 3-cable robots use fixed-size ones).
    pub(super) rho: CableVector,
    pub(super) a: CableJacobian<DOF_3T>,
    pub(super) ap: Vec<f64>,
    /// Buffers of the accelerations (`A pddot_ref`, `Adot pdot_ref`) and
    /// of a 6-DOF platform (`A`, `A xdot`, `A xddot + Adot xdot`), so that
    /// a solve allocates nothing.
    pub(super) a6: CableJacobian<6>,
    pub(super) ap6: CableVector,
    pub(super) apdd: CableVector,
    pub(super) adot: CableVector,
    /// Time \[s\] at which `a6` holds `A` at the reference pose (NaN:
    /// never, or the last instant came from a shared table).
    pub(super) a6_t: f64,
}

impl ReferenceSolver {
    /// A solver warm-started at the model's initial angles.
    pub fn new(model: &Model) -> Result<Self, DynamicsError> {
        let kin = &model.dynamics.kin;
        let st0 = kin
            .eval_all(model.theta0.as_slice())
            .map_err(DynamicsError::from)?;
        let n = kin.n();
        Ok(Self {
            t: f64::NAN,
            st: st0,
            thetadot: vec![0.0; n],
            thetaddot: vec![0.0; n],
            accelerations: model.controller.uses_reference_acceleration(),
            gap: vec![false; n],
            rho: CableVector::zeros(n),
            a: CableJacobian::<DOF_3T>::zeros(n),
            ap: vec![0.0; n],
            a6: CableJacobian::<6>::zeros(n),
            ap6: CableVector::zeros(n),
            apdd: CableVector::zeros(n),
            adot: CableVector::zeros(n),
            a6_t: f64::NAN,
        })
    }

    /// A solver that also solves the reference accelerations
    /// `thetaddot_ref`, whatever the model's controller needs.
    pub fn with_accelerations(model: &Model) -> Result<Self, DynamicsError> {
        let mut s = Self::new(model)?;
        s.accelerations = true;
        Ok(s)
    }

    /// Solve the reference of `model` at `t` \[s\] (warm-started from the
    /// last solve).
    pub fn solve_at(&mut self, model: &Model, t: f64) -> Result<(), DynamicsError> {
        let r = model.trajectory.eval(t);
        let o = model.reference_orientation(t);
        self.solve(model, t, &r, &o, None)
    }

    /// `A` (`n x 6`) at the reference pose of instant `t`, when the last
    /// solve computed it there (a 6-DOF platform's).
    pub(super) fn platform_jacobian(&self, t: f64) -> Option<&CableJacobian<6>> {
        (self.a6_t == t && self.t == t).then_some(&self.a6)
    }

    /// Reference winch states (with the angles) of the last solve.
    pub fn states(&self) -> &[WinchState] {
        &self.st
    }

    /// Reference winch rates [rad/s] of the last solve.
    pub fn rates(&self) -> &[f64] {
        &self.thetadot
    }

    /// Reference winch accelerations [rad/s^2] of the last solve: the time
    /// derivative of `A pdot + B thetadot = 0`,
    /// `thetaddot_i = -((A pddot + Adot pdot)_i + B_i' thetadot_i^2) / B_i`
    /// (zero where the reference holds in a jump, and zero when the
    /// controller does not use them, see
    /// [`Controller::uses_reference_acceleration`](crate::control::Controller::uses_reference_acceleration)).
    pub fn accelerations(&self) -> &[f64] {
        &self.thetaddot
    }

    /// Per winch, whether the last reference lies in a jump of `w + lw`.
    pub fn gaps(&self) -> &[bool] {
        &self.gap
    }

    /// Solve the reference at `t` (point `p_ref`, velocity `pdot_ref`), or
    /// take it from `shared` when that holds this instant.
    // Several arrays indexed by cable: range loops read clearest.
    #[allow(clippy::needless_range_loop)]
    pub(super) fn solve(
        &mut self,
        model: &Model,
        t: f64,
        r: &Reference,
        o: &OrientationReference,
        shared: Option<&RefPoint>,
    ) -> Result<(), DynamicsError> {
        if self.t == t {
            return Ok(());
        }
        let (p_ref, pdot_ref) = (&r.p, &r.pdot);
        if let Some(rp) = shared.filter(|rp| rp.t == t && rp.p == *p_ref) {
            self.thetadot.copy_from_slice(&rp.thetadot);
            self.thetaddot.copy_from_slice(&rp.thetaddot);
            self.gap.copy_from_slice(&rp.gap);
            self.st.copy_from_slice(&rp.st);
            self.t = t;
            return Ok(());
        }
        // Invalid until every winch is solved.
        self.t = f64::NAN;
        self.a6_t = f64::NAN;
        let kin = &model.dynamics.kin;
        kin.check_box(p_ref)?;
        let n = kin.n();
        let fixed;
        // A 6-DOF platform: `rho`, `A xdot` and `A xddot + Adot xdot` at
        // the reference pose and twist.
        let platform_terms = model.platform.is_some();
        if platform_terms {
            let pose = Pose::new(*p_ref, o.q);
            let (xdot, xddot) = RigidBody::reference_twist(pdot_ref, &r.pddot, o);
            if self.accelerations {
                platform::rho_jacobian_curvature_into(
                    &kin.geometry,
                    &pose,
                    &xdot,
                    &mut self.rho,
                    &mut self.a6,
                    &mut self.apdd,
                );
                self.apdd.gemv(1.0, &self.a6, &xddot, 1.0);
            } else {
                platform::rho_jacobian_into(&kin.geometry, &pose, &mut self.rho, &mut self.a6);
            }
            self.ap6.gemv(1.0, &self.a6, &xdot, 0.0);
            self.a6_t = t;
        }
        let (rho, ap): (&[f64], &[f64]) = if platform_terms {
            (self.rho.as_slice(), self.ap6.as_slice())
        } else if n == 3 {
            // Fixed-size types for the 3-cable robots (the same numbers).
            let (rho, a) = kin.geometry.rho_jacobian3(p_ref);
            fixed = (rho, a * pdot_ref);
            (fixed.0.as_slice(), fixed.1.as_slice())
        } else {
            kin.geometry
                .rho_jacobian_into(p_ref, &mut self.rho, &mut self.a);
            for i in 0..n {
                self.ap[i] = (0..3).map(|c| self.a[(i, c)] * pdot_ref[c]).sum();
            }
            (self.rho.as_slice(), &self.ap)
        };
        let acc = kin.accounting;
        for i in 0..n {
            let target = kin.lengths[i] - rho[i];
            let w = &kin.winches[i];
            let guess = &self.st[i];
            let arc = guess.arc;
            let warm = w
                .solve_taken_up_on_arc(target, acc, arc, guess)
                .or_else(|| {
                    arc.checked_sub(1)
                        .and_then(|a| w.solve_taken_up_on_arc(target, acc, a, guess))
                })
                .or_else(|| w.solve_taken_up_on_arc(target, acc, arc + 1, guess));
            let (st, gap) = match warm {
                Some(st) => (st, false),
                None => match jump_at(w.as_ref(), target, acc, arc) {
                    Some(st) => (st, true),
                    None => {
                        let th = w
                            .theta_from_taken_up(target, acc)
                            .map_err(|e| winch_err(i, e))?;
                        let st = w.eval(th).map_err(|e| winch_err(i, e))?;
                        // A value inside a jump maps to the junction angle.
                        match jump_at(w.as_ref(), target, acc, st.arc) {
                            Some(held) => (held, true),
                            None => (st, false),
                        }
                    }
                },
            };
            self.st[i] = st;
            self.gap[i] = gap;
        }
        for i in 0..n {
            // The angle holds at a junction inside a jump: its rate is zero.
            self.thetadot[i] = if self.gap[i] {
                0.0
            } else {
                -ap[i] / self.st[i].b(acc)
            };
        }
        if self.accelerations {
            let fixed;
            let (apdd, adot): (&[f64], &[f64]) = if platform_terms {
                // `A xddot + Adot xdot` in one, from the solve above.
                self.adot.fill(0.0);
                (self.apdd.as_slice(), self.adot.as_slice())
            } else if n == 3 {
                let (_, a, adot) = kin.geometry.rho_jacobian_curvature3(p_ref, pdot_ref);
                fixed = (a * r.pddot, adot);
                (fixed.0.as_slice(), fixed.1.as_slice())
            } else {
                kin.geometry.rho_jacobian_curvature_into(
                    p_ref,
                    pdot_ref,
                    &mut self.rho,
                    &mut self.a,
                    &mut self.adot,
                );
                self.apdd.gemv(1.0, &self.a, &r.pddot, 0.0);
                (self.apdd.as_slice(), self.adot.as_slice())
            };
            for i in 0..n {
                let td = self.thetadot[i];
                self.thetaddot[i] = if self.gap[i] {
                    0.0
                } else {
                    -(apdd[i] + adot[i] + self.st[i].db(acc) * td * td) / self.st[i].b(acc)
                };
            }
        }
        self.t = t;
        Ok(())
    }
}
