//! The closed loop as a hybrid system: plant, controller and reference at
//! one instant ([`HybridSystem`]), with the drum-junction events.

use super::*;
use crate::control::{ControlContext, ControlOutput, ElasticContext, ReferencePoint, SampledData};
use crate::dynamics::{CarrierOut, DynamicsError, ElasticOut};
use crate::geometry::{CableJacobian, CableVector};
use crate::integrate::{Direction, EventAction, HybridSystem};
use crate::kinematics::WinchStates;
use crate::platform::Pose;
use crate::task::{OrientationReference, TaskSpace};
use crate::trajectory::Reference;
use crate::winch::WinchError;
use nalgebra::{SMatrix, SVector, Vector3};

/// Crossings of one drum junction within [`CHATTER_WINDOW_S`] that stop a
/// run as chattering. A winch crosses a junction once per pass (every `pi`
/// rad on the two-cylinder winch: about twice a second in the case study),
/// or twice when it turns back there; fifty within 10 ms is a sliding mode.
pub const CHATTER_CROSSINGS: usize = 50;

/// The window \[s\] of [`CHATTER_CROSSINGS`].
pub const CHATTER_WINDOW_S: f64 = 0.01;

/// Everything the closed loop computes at one instant besides the winch
/// states (which stay in [`ClosedLoop::st`] and the reference solver). Kept
/// in the closed loop and overwritten in place, so an evaluation allocates
/// nothing for the 3-cable plant.
#[derive(Debug, Clone)]
pub(super) struct Eval<const K: usize> {
    pub(super) r: Reference,
    /// The reference orientation (the identity for a point mass).
    pub(super) r_rot: OrientationReference,
    /// The pose `x` (identity orientation for a point mass).
    pub(super) pose: Pose,
    /// The twist `xdot` (`pdot` for a point mass).
    pub(super) xdot: SVector<f64, K>,
    /// `xddot`.
    pub(super) xddot: SVector<f64, K>,
    /// The angle of `R_ref R^T` \[rad\] (0 for a point mass).
    pub(super) orientation_error: f64,
    pub(super) theta: Vec<f64>,
    pub(super) thetadot: Vec<f64>,
    pub(super) thetaddot: Vec<f64>,
    pub(super) theta_ref: Vec<f64>,
    pub(super) thetadot_ref: Vec<f64>,
    pub(super) ctrl: ControlOutput,
    pub(super) m_m: Vec<f64>,
    pub(super) tension: Vec<f64>,
    pub(super) cond: f64,
    pub(super) residual: f64,
}

impl<const K: usize> Eval<K> {
    pub(super) fn new(n: usize, nz: usize) -> Self {
        Self {
            r: Reference {
                p: Vector3::zeros(),
                pdot: Vector3::zeros(),
                pddot: Vector3::zeros(),
            },
            r_rot: OrientationReference::identity(),
            pose: Pose::at(Vector3::zeros()),
            xdot: SVector::zeros(),
            xddot: SVector::zeros(),
            orientation_error: 0.0,
            theta: vec![0.0; n],
            thetadot: vec![0.0; n],
            thetaddot: vec![0.0; n],
            theta_ref: vec![0.0; n],
            thetadot_ref: vec![0.0; n],
            ctrl: ControlOutput::new(n, nz),
            m_m: vec![0.0; n],
            tension: vec![0.0; n],
            cond: 1.0,
            residual: 0.0,
        }
    }
}

/// The state of a sampled-data controller between its instants.
#[derive(Debug, Clone)]
pub(super) struct Sampled {
    pub(super) spec: SampledData,
    /// Index of the next control instant `k h`.
    pub(super) k: u64,
    /// Voltages held now \[V\].
    pub(super) held: Vec<f64>,
    /// Voltages computed but not yet applied (with a one-period delay) \[V\].
    pub(super) pending: Vec<f64>,
    /// Saturation flags of the held voltages.
    pub(super) saturated: Vec<bool>,
    /// Controller states, advanced by forward Euler at each instant.
    pub(super) z: Vec<f64>,
    /// Measured angles of the last instant \[rad\] (`None` before the first).
    pub(super) last_measured: Option<Vec<f64>>,
    pub(super) measured: Vec<f64>,
    pub(super) rates: Vec<f64>,
    pub(super) out: ControlOutput,
}

/// The closed loop as an ODE system: the plant, the reference solver and the
/// controller joined. It knows the drums only through the [`Winch`] trait.
pub(super) struct ClosedLoop<'m, S: TaskSpace<K>, const K: usize> {
    pub(super) model: &'m Model,
    /// The body of the task space (point mass or rigid body).
    pub(super) body: S,
    pub(super) plant: Plant,
    pub(super) n: usize,
    /// Whether the controller believes the plant's geometry, so that it may
    /// take `A` at the reference pose from the reference solver.
    pub(super) controller_shares_geometry: bool,
    /// Unstretched cable lengths for the elastic model \[m\].
    pub(super) unstretched: Vec<f64>,
    pub(super) arcs: Vec<usize>,
    pub(super) p_guess: Vector3<f64>,
    pub(super) pdot_guess: Vector3<f64>,
    pub(super) t_guess: f64,
    /// Plant winch states of the last evaluation (also the warm start of
    /// `theta -> u` and, for the carrier plant, of `p -> theta`).
    pub(super) st: WinchStates,
    pub(super) reference: ReferenceSolver,
    pub(super) nz: usize,
    pub(super) ev: Eval<K>,
    /// Sampled-data state (`None`: continuous time).
    pub(super) sampled: Option<Sampled>,
    /// Buffers of the carrier and elastic plants: `rho`, `A`, `Adot xdot`,
    /// and the elastic cables' stretch.
    pub(super) rho: CableVector,
    pub(super) a: CableJacobian<K>,
    pub(super) adot: CableVector,
    /// `A xdot` of the carrier plant \[m/s\] (a buffer).
    pub(super) a_xdot: CableVector,
    pub(super) stretch: Vec<f64>,
    pub(super) switches: Vec<(usize, RegionSwitch)>,
    pub(super) layer_changes: Vec<(usize, LayerChange)>,
    /// Per winch: the junction crossed last, how often in a row, and the
    /// time of the first of those crossings \[s\] (chattering detection).
    pub(super) crossings: Vec<(usize, usize, f64)>,
    /// The summary's reductions: fed at the output samples by the run's
    /// observer and at the ends of accepted steps without a sample by
    /// [`HybridSystem::on_step`].
    pub(super) reducer: Reducer,
    /// Whether the plant is elastic (slack is `T <= 0`, not `T < 0`).
    pub(super) elastic: bool,
}

impl<S: TaskSpace<K>, const K: usize> ClosedLoop<'_, S, K> {
    pub(super) fn kin(&self) -> &crate::kinematics::Kinematics {
        &self.model.dynamics.kin
    }

    /// Offset of the controller states in the ODE state.
    pub(super) fn zoff(&self) -> usize {
        self.plant.dim(self.n, S::NPOS + K)
    }

    /// Controller states in the ODE state: all of them in continuous time,
    /// none in sampled data (they advance at the control instants).
    pub(super) fn ode_controller_states(&self) -> usize {
        if self.sampled.is_some() {
            0
        } else {
            self.nz
        }
    }

    /// One control instant of the sampled-data controller at `(t, y)`:
    /// measure, compute, hold (`model.md` section 11).
    pub(super) fn control_sample(&mut self, t: f64, y: &[f64]) -> Result<(), DynamicsError> {
        let model = self.model;
        // The plant's angles and rates, and the reference, at t.
        self.evaluate(t, y, None, true)?;
        let n = self.n;
        let reference = ReferencePoint {
            p: self.ev.r.p,
            pdot: self.ev.r.pdot,
            pddot: self.ev.r.pddot,
            orientation: self.ev.r_rot,
            theta: &self.ev.theta_ref,
            thetadot: &self.ev.thetadot_ref,
            thetaddot: &self.reference.thetaddot,
            states: &self.reference.st,
            platform_jacobian: shared_jacobian(self.controller_shares_geometry, &self.reference, t),
        };
        let sd = self.sampled.as_mut().expect("sampled-data state");
        let h = sd.spec.period_s;
        let sensors = &model.sensors;
        for i in 0..n {
            sd.measured[i] = sd
                .spec
                .measure_angle(sensors.angle(i, sd.k, self.ev.theta[i]));
        }
        for i in 0..n {
            sd.rates[i] = if sd.spec.quantizes() {
                sd.last_measured
                    .as_ref()
                    .map_or(0.0, |last| (sd.measured[i] - last[i]) / h)
            } else {
                sensors.rate(i, sd.k, self.ev.thetadot[i])
            };
        }
        let ctx = ControlContext {
            t,
            theta: &sd.measured,
            thetadot: &sd.rates,
            reference,
            dynamics: &model.controller_dynamics,
            platform: model.controller_platform.as_ref(),
            elastic: match &self.plant {
                Plant::Elastic(cable) => Some(ElasticContext {
                    cable,
                    unstretched: &self.unstretched,
                }),
                _ => None,
            },
        };
        model.controller.output(&ctx, &sd.z, &mut sd.out);
        for (z, dz) in sd.z.iter_mut().zip(&sd.out.dz) {
            *z += h * dz;
        }
        // The applied voltages, into the buffers: with a delay they wait
        // one period in `pending` while the last ones are held.
        if sd.spec.delay {
            std::mem::swap(&mut sd.held, &mut sd.pending);
        }
        let applied = if sd.spec.delay {
            &mut sd.pending
        } else {
            &mut sd.held
        };
        applied.clear();
        applied.extend(sd.out.u.iter().map(|&u| sd.spec.apply_voltage(u)));
        sd.saturated.copy_from_slice(&sd.out.saturated);
        match &mut sd.last_measured {
            Some(last) => last.clone_from(&sd.measured),
            None => sd.last_measured = Some(sd.measured.clone()),
        }
        sd.k += 1;
        Ok(())
    }

    /// Winch states on the held arcs at the angles `theta`, with the drum's
    /// range checked, into `self.st`.
    pub(super) fn update_states(&mut self, theta: &[f64]) -> Result<(), DynamicsError> {
        let kin = &self.model.dynamics.kin;
        for (i, &th) in theta[..self.n].iter().enumerate() {
            let w = &kin.winches[i];
            // Allow the held arc's extension a hair beyond the drum ends only
            // within an integration stage; a real excursion is an error.
            let slack = 1e-9;
            if th < -slack || th > w.theta_max() + slack || !th.is_finite() {
                w.check_theta(th).map_err(|e| winch_err(i, e))?;
            }
            self.st[i] = w.eval_on_arc_near(th, self.arcs[i], &self.st[i]);
        }
        Ok(())
    }

    /// The carrier plant's inverse kinematics: on each held arc (extended
    /// beyond its ends within a stage), Newton for `w + lw = L - rho(p)`
    /// from the last state, into `self.st`. Needs `self.rho` at `p`.
    pub(super) fn solve_states_from_lengths(&mut self) -> Result<(), DynamicsError> {
        let kin = &self.model.dynamics.kin;
        let acc = kin.accounting;
        for i in 0..self.n {
            let w = &kin.winches[i];
            let target = kin.lengths[i] - self.rho[i];
            let arc = self.arcs[i];
            let mut st = self.st[i];
            let linear = w.theta_of_taken_up_linear(target, acc);
            let mut th = linear.unwrap_or(st.theta);
            let mut converged = linear.is_some_and(f64::is_finite);
            // Newton where the drum has no closed form.
            let newton_steps = if converged { 0 } else { 40 };
            for _ in 0..newton_steps {
                st = w.eval_on_arc_near(th, arc, &st);
                let f = st.taken_up(acc) - target;
                let b = st.b(acc);
                if !(b > 0.0) || !f.is_finite() {
                    break;
                }
                let dth = f / b;
                th -= dth;
                if dth.abs() <= 1e-14 * (1.0 + th.abs()) {
                    converged = true;
                    break;
                }
            }
            let slack = 1e-9;
            if !converged || !th.is_finite() || th < -slack || th > w.theta_max() + slack {
                // Out of the drum's range (or no angle on the held arc):
                // name it through the drum's own inversion.
                w.check_theta(th).map_err(|e| winch_err(i, e))?;
                let th = w
                    .theta_from_taken_up(target, acc)
                    .map_err(|e| winch_err(i, e))?;
                w.check_theta(th).map_err(|e| winch_err(i, e))?;
            }
            self.st[i] = w.eval_on_arc_near(th, arc, &st);
        }
        Ok(())
    }

    /// The winch angles at the state `y` into `self.ev.theta` (the carrier
    /// plant solves them from `p`), with `self.st` updated.
    pub(super) fn angles(&mut self, y: &[f64]) -> Result<(), DynamicsError> {
        if self.plant.angles_are_states() {
            self.update_states(y)?;
            self.ev.theta.copy_from_slice(&y[..self.n]);
        } else {
            let (pose, xdot) = S::read(y);
            self.kin().check_box(&pose.position_m)?;
            let geo = &self.model.dynamics.kin.geometry;
            S::rho_jacobian_curvature_into(
                geo,
                &pose,
                &xdot,
                &mut self.rho,
                &mut self.a,
                &mut self.adot,
            );
            self.solve_states_from_lengths()?;
            for i in 0..self.n {
                self.ev.theta[i] = self.st[i].theta;
            }
        }
        Ok(())
    }

    /// The closed loop at `(t, y)` into `self.ev`; the reference from
    /// `shared` when it holds `t`.
    pub(super) fn evaluate(
        &mut self,
        t: f64,
        y: &[f64],
        shared: Option<&RefPoint>,
        with_reference: bool,
    ) -> Result<(), DynamicsError> {
        let model = self.model;
        let dynamics = &model.dynamics;
        let n = self.n;
        self.angles(y)?;
        let r = model.trajectory.eval(t);
        let r_rot = model.reference_orientation(t);
        let acc = dynamics.kin.accounting;
        // Winch rates: states, or from the body's twist.
        match self.plant {
            Plant::Carrier => {
                let (_, xdot) = S::read(y);
                // `&self.a * xdot` without allocating (the same gemv).
                self.a_xdot.gemv(1.0, &self.a, &xdot, 0.0);
                for i in 0..n {
                    self.ev.thetadot[i] = -self.a_xdot[i] / self.st[i].b(acc);
                }
            }
            _ => self.ev.thetadot.copy_from_slice(&y[n..2 * n]),
        }
        if self.sampled.is_none() || with_reference {
            self.reference.solve(model, t, &r, &r_rot, shared)?;
            for i in 0..n {
                self.ev.theta_ref[i] = self.reference.st[i].theta;
                self.ev.thetadot_ref[i] = self.reference.thetadot[i];
            }
        }
        match &self.sampled {
            None => {
                let zoff = self.zoff();
                let z = &y[zoff..zoff + self.nz];
                let ctx = ControlContext {
                    t,
                    theta: &self.ev.theta,
                    thetadot: &self.ev.thetadot,
                    reference: ReferencePoint {
                        p: r.p,
                        pdot: r.pdot,
                        pddot: r.pddot,
                        orientation: r_rot,
                        theta: &self.ev.theta_ref,
                        thetadot: &self.ev.thetadot_ref,
                        thetaddot: &self.reference.thetaddot,
                        states: &self.reference.st,
                        platform_jacobian: shared_jacobian(
                            self.controller_shares_geometry,
                            &self.reference,
                            t,
                        ),
                    },
                    dynamics: &model.controller_dynamics,
                    platform: model.controller_platform.as_ref(),
                    elastic: match &self.plant {
                        Plant::Elastic(cable) => Some(ElasticContext {
                            cable,
                            unstretched: &self.unstretched,
                        }),
                        _ => None,
                    },
                };
                model.controller.output(&ctx, z, &mut self.ev.ctrl);
            }
            Some(sd) => {
                self.ev.ctrl.u.copy_from_slice(&sd.held);
                self.ev.ctrl.saturated.copy_from_slice(&sd.saturated);
            }
        }
        let u = &self.ev.ctrl.u;
        match self.plant {
            Plant::WinchAngles => {
                let thetadot = Vector3::new(y[3], y[4], y[5]);
                let u3 = Vector3::new(u[0], u[1], u[2]);
                let st = &self.st;
                // Predict from the last solution to save a Newton step.
                let guess = self.p_guess + self.pdot_guess * (t - self.t_guess);
                let (p, a) = match dynamics.kin.fk_states_jacobian(st, &guess) {
                    Ok(pa) => pa,
                    Err(_) => dynamics.kin.fk_states_jacobian(st, &self.p_guess)?,
                };
                let ev = dynamics.rigid_with_jacobian(t, &p, &a, st, &thetadot, &u3, &r.pdot)?;
                self.p_guess = p;
                self.pdot_guess = ev.pdot;
                self.t_guess = t;
                let out = &mut self.ev;
                // Only a point mass has this plant (`Plant::check`): K = 3.
                let widen = |v: &Vector3<f64>| SVector::<f64, K>::from_fn(|i, _| v[i]);
                out.pose = Pose::at(p);
                out.xdot = widen(&ev.pdot);
                out.xddot = widen(&ev.pddot);
                out.thetaddot.copy_from_slice(ev.thetaddot.as_slice());
                out.m_m.copy_from_slice(ev.m_m.as_slice());
                out.tension.copy_from_slice(ev.tension.as_slice());
                out.cond = ev.cond;
                // The bookkeeping residual is a diagnostic of the samples
                // only (see `bookkeeping_residual`), not of every stage.
                out.residual = f64::NAN;
            }
            Plant::Carrier => {
                let (pose, xdot) = S::read(y);
                let mass_free = self.body.mass_and_free_wrench(&pose, &xdot);
                let xddot = dynamics.carrier_rigid_into(
                    t,
                    &self.a,
                    self.adot.as_slice(),
                    &self.st,
                    &xdot,
                    u,
                    mass_free,
                    CarrierOut {
                        // The rates are `self.ev.thetadot` already; the
                        // elastic plant's stretch buffer is free here.
                        thetadot: &mut self.stretch,
                        thetaddot: &mut self.ev.thetaddot,
                        tension: &mut self.ev.tension,
                        m_m: &mut self.ev.m_m,
                    },
                )?;
                let out = &mut self.ev;
                out.xddot = xddot;
                out.pose = pose;
                out.xdot = xdot;
                out.cond = 1.0;
                out.residual = f64::NAN;
            }
            Plant::Elastic(cable) => {
                let (pose, xdot) = S::read(&y[2 * n..]);
                dynamics.kin.check_box(&pose.position_m)?;
                S::rho_jacobian_into(&dynamics.kin.geometry, &pose, &mut self.rho, &mut self.a);
                let force = dynamics.elastic_into(
                    &cable,
                    &self.unstretched,
                    self.rho.as_slice(),
                    &self.a,
                    &xdot,
                    &self.st,
                    &y[n..2 * n],
                    u,
                    ElasticOut {
                        tension: &mut self.ev.tension,
                        stretch: &mut self.stretch,
                        m_m: &mut self.ev.m_m,
                        thetaddot: &mut self.ev.thetaddot,
                    },
                );
                let xddot = self.body.acceleration(&pose, &xdot, &force).ok_or(
                    DynamicsError::Singular {
                        what: "platform mass matrix",
                        t,
                    },
                )?;
                let out = &mut self.ev;
                out.pose = pose;
                out.xdot = xdot;
                out.xddot = xddot;
                out.cond = 1.0;
                out.residual = self.stretch.iter().fold(0.0, |m: f64, s| m.max(s.abs()));
            }
        }
        self.ev.r = r;
        self.ev.r_rot = r_rot;
        if model.platform.is_some() {
            self.ev.orientation_error = self.ev.pose.orientation.angle_to(&r_rot.q);
        }
        Ok(())
    }
}

impl<S: TaskSpace<K>, const K: usize> HybridSystem for ClosedLoop<'_, S, K> {
    type Error = DynamicsError;

    fn dim(&self) -> usize {
        self.plant.dim(self.n, S::NPOS + K) + self.ode_controller_states()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), DynamicsError> {
        self.evaluate(t, y, None, false)?;
        let n = self.n;
        let ev = &self.ev;
        match self.plant {
            Plant::WinchAngles => {
                dydt[..n].copy_from_slice(&y[n..2 * n]);
                dydt[n..2 * n].copy_from_slice(&ev.thetaddot);
            }
            Plant::Carrier => {
                S::pose_rate(y, &mut dydt[..S::NPOS]);
                dydt[S::NPOS..S::NPOS + K].copy_from_slice(ev.xddot.as_slice());
            }
            Plant::Elastic(_) => {
                dydt[..n].copy_from_slice(&y[n..2 * n]);
                dydt[n..2 * n].copy_from_slice(&ev.thetaddot);
                let b = 2 * n;
                S::pose_rate(&y[b..], &mut dydt[b..b + S::NPOS]);
                dydt[b + S::NPOS..b + S::NPOS + K].copy_from_slice(ev.xddot.as_slice());
            }
        }
        if self.sampled.is_none() {
            let zoff = self.zoff();
            dydt[zoff..zoff + self.nz].copy_from_slice(&ev.ctrl.dz[..self.nz]);
        }
        Ok(())
    }

    fn on_step(&mut self, t: f64, _y: &[f64], next_output: Option<f64>) {
        // A step that holds an output time is resolved by its samples; one
        // that holds none (a step longer than the output interval, or a
        // coarse interval) adds its end point, which the last rhs call
        // evaluated: the states of `self.ev` read here (tensions, voltages,
        // rates, carrier and reference position) are not touched by the
        // event functions evaluated since.
        if next_output.is_none_or(|to| to > t) {
            // The angles are those of the step end where they are states
            // (the carrier plant's event functions solve them anew), and
            // the reference angles are solved at every rhs call in
            // continuous time only.
            let theta = self.plant.angles_are_states() && self.sampled.is_none();
            let drives = &self.model.dynamics.drives;
            self.reducer.fold(t, &self.ev, self.elastic, drives, theta);
        }
    }

    fn n_events(&self) -> usize {
        2 * self.n
    }

    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        if !self.plant.angles_are_states() {
            // The angles follow from p; where they cannot be solved the
            // next evaluation reports it, so keep the last ones here.
            let _ = self.angles(y);
        }
        let kin = &self.model.dynamics.kin;
        for i in 0..self.n {
            let w = &kin.winches[i];
            let th = if self.plant.angles_are_states() {
                y[i]
            } else {
                self.st[i].theta
            };
            g[2 * i] = th - w.arc_start(self.arcs[i]);
            g[2 * i + 1] = th - w.arc_start(self.arcs[i] + 1);
        }
    }

    fn event_direction(&self, k: usize) -> Direction {
        if k % 2 == 0 {
            Direction::Falling
        } else {
            Direction::Rising
        }
    }

    fn on_event(&mut self, k: usize, t: f64, y: &mut [f64]) -> Result<EventAction, DynamicsError> {
        let i = k / 2;
        let model = self.model;
        let kin = &model.dynamics.kin;
        let w = &kin.winches[i];
        let arc = self.arcs[i];
        let theta = if self.plant.angles_are_states() {
            y[i]
        } else {
            self.st[i].theta
        };
        let new_arc = if k % 2 == 0 {
            if arc == 0 {
                return Err(winch_err(i, WinchError::BelowAttachment { theta }));
            }
            arc - 1
        } else {
            if arc + 1 >= w.n_arcs() {
                return Err(winch_err(
                    i,
                    WinchError::OverCapacity {
                        theta,
                        theta_max: w.theta_max(),
                        layers: w.layers(),
                    },
                ));
            }
            arc + 1
        };
        let junction = arc.max(new_arc);
        let th_j = w.arc_start(junction);
        if self.plant.angles_are_states() {
            // Snap the angle onto the junction.
            y[i] = th_j;
        }
        // Chattering: the same junction crossed back and forth many times
        // within a short window.
        let c = &mut self.crossings[i];
        if c.0 == junction && t - c.2 <= CHATTER_WINDOW_S {
            c.1 += 1;
        } else {
            *c = (junction, 1, t);
        }
        if c.1 >= CHATTER_CROSSINGS {
            return Err(DynamicsError::Chattering {
                winch: i + 1,
                theta: th_j,
                crossings: c.1,
                t_start: c.2,
                t,
            });
        }
        self.arcs[i] = new_arc;
        let st = w.eval_on_arc(th_j, new_arc);
        let prev = w.eval_on_arc(th_j, arc);
        if !self.plant.angles_are_states() {
            // The carrier plant's angle is solved on the new arc from here.
            self.st[i] = st;
        }
        if st.region != prev.region {
            self.switches.push((
                i,
                RegionSwitch {
                    t_s: t,
                    region: st.region,
                    arc: new_arc,
                    r_m: st.r,
                },
            ));
        } else {
            self.layer_changes.push((
                i,
                LayerChange {
                    t_s: t,
                    arc: new_arc,
                    r_before_m: prev.r,
                    r_m: st.r,
                },
            ));
        }
        Ok(EventAction::Continue)
    }

    fn on_breakpoint(&mut self, t: f64, y: &mut [f64]) -> Result<(), DynamicsError> {
        if let Some(sd) = &self.sampled {
            let due = sd.spec.instant(sd.k);
            if t >= due - 1e-12 * due.abs().max(1.0) {
                self.control_sample(t, y)?;
            }
        }
        Ok(())
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let path = self.model.trajectory.next_breakpoint(t);
        let control = self.sampled.as_ref().map(|sd| {
            let mut k = sd.k;
            while sd.spec.instant(k) <= t {
                k += 1;
            }
            sd.spec.instant(k)
        });
        match (path, control) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
}

/// `A` at the reference pose of `t` from the reference solver, for a
/// controller that believes the plant's geometry (`shares`; platforms).
fn shared_jacobian(
    shares: bool,
    reference: &ReferenceSolver,
    t: f64,
) -> Option<&crate::geometry::CableJacobian<6>> {
    shares.then(|| reference.platform_jacobian(t)).flatten()
}

/// `max_i |rho_i(p) + w_i + lw_i - L_i|` \[m\]: how well a rigid-cable
/// sample keeps the cable-length bookkeeping.
pub(super) fn bookkeeping_residual<S: TaskSpace<K>, const K: usize>(sys: &ClosedLoop<S, K>) -> f64 {
    let kin = sys.kin();
    let residual = |rho: &[f64]| {
        (0..sys.n)
            .map(|i| (rho[i] + sys.st[i].taken_up(kin.accounting) - kin.lengths[i]).abs())
            .fold(0.0, f64::max)
    };
    if sys.n == 3 && sys.model.platform.is_none() {
        return residual(
            kin.geometry
                .rho_jacobian3(&sys.ev.pose.position_m)
                .0
                .as_slice(),
        );
    }
    if !sys.plant.angles_are_states() {
        // The carrier plant solved its winch states from `rho` at this
        // pose (`ClosedLoop::angles`): the same numbers, already there.
        return residual(sys.rho.as_slice());
    }
    residual(S::rho_jacobian(&kin.geometry, &sys.ev.pose).0.as_slice())
}

/// The sample at `t`, after `sys.evaluate(t, y)`.
pub(super) fn sample_of<S: TaskSpace<K>, const K: usize>(
    sys: &ClosedLoop<S, K>,
    t: f64,
) -> Result<Sample, DynamicsError> {
    let dynamics = &sys.model.dynamics;
    let ev = &sys.ev;
    let r = &ev.r;
    let n = sys.n;
    let m_ref = reference_torques(sys, t)?;
    let st = &sys.st;
    let a3 = |v: &Vector3<f64>| [v[0], v[1], v[2]];
    let omega = vals(&ev.thetadot);
    fn per(n: usize, f: impl Fn(usize) -> f64) -> CableValues {
        if n <= INLINE_CABLES {
            let mut buf = [0.0; INLINE_CABLES];
            for (i, b) in buf.iter_mut().enumerate().take(n) {
                *b = f(i);
            }
            CableValues::from_buf_and_len(buf, n)
        } else {
            (0..n).map(f).collect()
        }
    }
    fn vals(v: &[f64]) -> CableValues {
        if v.len() <= INLINE_CABLES {
            let mut buf = [0.0; INLINE_CABLES];
            buf[..v.len()].copy_from_slice(v);
            CableValues::from_buf_and_len(buf, v.len())
        } else {
            CableValues::from_slice(v)
        }
    }
    let v = S::linear(&ev.xdot);
    let orientation = sys.model.platform.as_ref().map(|_| OrientationSample {
        angles: ev.pose.angles_rad(),
        angles_ref: Pose::new(r.p, ev.r_rot.q).angles_rad(),
        w: [ev.xdot[3], ev.xdot[4], ev.xdot[5]],
        w_ref: a3(&ev.r_rot.omega),
    });
    Ok(Sample {
        t,
        p: a3(&ev.pose.position_m),
        p_ref: a3(&r.p),
        v: a3(&v),
        v_ref: a3(&r.pdot),
        vc: v.norm(),
        vc_ref: r.pdot.norm(),
        orientation,
        theta: vals(&ev.theta),
        theta_ref: vals(&ev.theta_ref),
        i: per(n, |i| dynamics.drives[i].current(ev.ctrl.u[i], omega[i])),
        omega_ref: vals(&ev.thetadot_ref),
        u: vals(&ev.ctrl.u),
        m: vals(&ev.m_m),
        m_ref,
        tension: vals(&ev.tension),
        r: per(n, |i| st[i].r),
        dr_dt: per(n, |i| st[i].dr * omega[i]),
        lw: per(n, |i| st[i].lw),
        dlw_dt: per(n, |i| st[i].dlw * omega[i]),
        gamma: per(n, |i| st[i].gamma),
        region: st.iter().map(|s| s.region).collect(),
        omega,
    })
}

/// Load torques `M_ref` [N m] of the reference motion: through the
/// formulation's torque map for the 3-cable winch-angle plant; for any other
/// robot `M_ref,i = B_i T_ref,i` with `T_ref` the least-norm solution of
/// `-A^T T = m (pddot_ref + g e_z)`.
pub(super) fn reference_torques<S: TaskSpace<K>, const K: usize>(
    sys: &ClosedLoop<S, K>,
    t: f64,
) -> Result<CableValues, DynamicsError> {
    let dynamics = &sys.model.dynamics;
    let r = &sys.ev.r;
    let st = sys.reference.states();
    if sys.n == 3 && sys.model.platform.is_none() {
        let td = Vector3::new(
            sys.ev.thetadot_ref[0],
            sys.ev.thetadot_ref[1],
            sys.ev.thetadot_ref[2],
        );
        let m = dynamics.reference_torques(t, &r.p, &r.pdot, &r.pddot, st, &td)?;
        return Ok(CableValues::from_slice(m.as_slice()));
    }
    // The wrench the cables supply, `-A^T T = W = M xddot_ref + c - w_g`.
    let pose = Pose::new(r.p, sys.ev.r_rot.q);
    let (xdot, xddot) = S::reference_twist(&r.pdot, &r.pddot, &sys.ev.r_rot);
    let (mm, free) = sys.body.mass_and_free_wrench(&pose, &xdot);
    let force = mm * xddot - free;
    let acc = dynamics.kin.accounting;
    let singular = DynamicsError::Singular {
        what: "cable Jacobian A",
        t,
    };
    // A platform's `A` at this pose: the reference solver's, when it
    // solved this instant itself.
    if let Some(a) = sys.reference.platform_jacobian(t) {
        let force = nalgebra::SVector::<f64, 6>::from_column_slice(force.as_slice());
        return least_norm_torques(a, &force, st, acc).ok_or(singular);
    }
    let (_, a) = S::rho_jacobian(&dynamics.kin.geometry, &pose);
    least_norm_torques(&a, &force, st, acc).ok_or(singular)
}

/// `M_i = B_i T_i` for the least-norm tensions `T = A y`, `(A^T A) y =
/// -force`; `None` when `A^T A` is singular.
fn least_norm_torques<const J: usize>(
    a: &crate::geometry::CableJacobian<J>,
    force: &nalgebra::SVector<f64, J>,
    st: &[crate::winch::WinchState],
    acc: crate::winch::Accounting,
) -> Option<CableValues> {
    let ata: SMatrix<f64, J, J> = a.tr_mul(a);
    let y = ata.cholesky()?.solve(&-force);
    Some(
        (0..a.nrows())
            .map(|i| st[i].b(acc) * a.row(i).transpose().dot(&y))
            .collect(),
    )
}
