//! The initial state: at rest or in static equilibrium at the reference's
//! first pose ([`Start`]).

use super::*;
use crate::control::ControlOutput;
use crate::dynamics::DynamicsError;
use crate::geometry::{CableJacobian, CableVector};
use crate::platform::Pose;
use crate::task::TaskSpace;
use nalgebra::{SMatrix, SVector, Vector3};

/// The initial pose of `model`: `p0` with the reference's first
/// orientation.
pub(super) fn initial_pose(model: &Model) -> Pose {
    Pose::new(model.p0, model.reference_orientation(0.0).q)
}

pub(super) fn initial_state<S: TaskSpace<K>, const K: usize>(
    model: &Model,
    plant: Plant,
    nz: usize,
) -> Vec<f64> {
    let n = model.n_cables();
    let nz = if model.sampling.is_some() { 0 } else { nz };
    let mut y = vec![0.0; plant.dim(n, S::NPOS + K) + nz];
    let pose = initial_pose(model);
    match plant {
        Plant::WinchAngles => y[..n].copy_from_slice(model.theta0.as_slice()),
        Plant::Carrier => S::write_pose(&pose, &mut y),
        Plant::Elastic(_) => {
            y[..n].copy_from_slice(model.theta0.as_slice());
            S::write_pose(&pose, &mut y[2 * n..]);
        }
    }
    y
}

/// How a run starts (`simulation.start`, `model.md` section 13).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Start {
    /// The paper's start: winch angles from the calibration, the
    /// controller's states zero, elastic cables pre-stretched by the
    /// least-norm static tensions (those that are positive).
    #[default]
    Rest,
    /// Static equilibrium at the reference's first pose: the tensions
    /// `T0` of the static wrench by `method` within `limits` (refused if
    /// infeasible), elastic cables pre-stretched to carry them, the drives
    /// at their holding voltages `u_i = S_v,i B_i T0_i`, and the
    /// controller's states set so that its first output is that voltage.
    Equilibrium {
        /// The tension limits of the cables \[N\].
        limits: crate::tension::TensionLimits,
        /// The tension distribution method.
        method: crate::tension::Method,
    },
}

impl Start {
    /// `rest` or `equilibrium`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Start::Rest => "rest",
            Start::Equilibrium { .. } => "equilibrium",
        }
    }
}

/// The static tensions \[N\] at the initial pose of `model`: the least-norm
/// solution of `-A^T T = -w_g` (at rest: `c = 0`).
pub(super) fn least_norm_static<S: TaskSpace<K>, const K: usize>(
    model: &Model,
    body: &S,
    pose: &Pose,
) -> Result<CableVector, DynamicsError> {
    let (_, a) = S::rho_jacobian(&model.dynamics.kin.geometry, pose);
    let (_, free) = body.mass_and_free_wrench(pose, &SVector::zeros());
    let ata: SMatrix<f64, K, K> = a.transpose() * &a;
    let y = ata
        .cholesky()
        .ok_or(DynamicsError::Singular {
            what: "cable Jacobian A at the start",
            t: 0.0,
        })?
        .solve(&free);
    Ok(&a * y)
}

/// The equilibrium tensions \[N\] at the initial pose, by `method` within
/// `limits`; an error naming the pose and the limits if none is feasible.
pub(super) fn equilibrium_tensions<S: TaskSpace<K>, const K: usize>(
    model: &Model,
    body: &S,
    pose: &Pose,
    limits: &crate::tension::TensionLimits,
    method: &crate::tension::Method,
) -> Result<CableVector, SimError> {
    let (_, a) = S::rho_jacobian(&model.dynamics.kin.geometry, pose);
    let (_, free) = body.mass_and_free_wrench(pose, &SVector::zeros());
    // The solver of the feedforward's distribution, so that a model-based
    // controller starts on the tensions it will ask for.
    let d = crate::tension::TensionSolver::new()
        .distribution(&a, &(-free), limits, method)
        .map_err(|e| {
            SimError::Invalid(format!(
            "simulation.start = \"equilibrium\": no tension distribution at the start pose: {e}"
        ))
        })?;
    if !d.feasible {
        let p = pose.position_m;
        return Err(SimError::Invalid(format!(
            "simulation.start = \"equilibrium\": no feasible tensions hold the body still at the start pose ({:.4}, {:.4}, {:.4}) m within the tension limits {:.4}..{:.4} N (method {}: margin {:.4} N); move trajectory.start_m, widen tension.min_n/max_n, or use simulation.start = \"rest\"",
            p.x,
            p.y,
            p.z,
            limits.lo().min(),
            limits.hi().max(),
            method.as_str(),
            d.margin_n
        )));
    }
    Ok(d.tensions)
}

pub(super) fn new_system<S: TaskSpace<K>, const K: usize>(
    model: &Model,
    body: S,
) -> Result<(ClosedLoop<'_, S, K>, Option<Vec<f64>>), SimError> {
    let n = model.n_cables();
    let nz = model.controller.n_states(n);
    let plant = model.plant();
    plant.check(&model.dynamics, model.platform.is_some())?;
    let kin = &model.dynamics.kin;
    if model.theta0.len() != n {
        return Err(SimError::Invalid(format!(
            "the model has {n} cables but {} initial winch angles",
            model.theta0.len()
        )));
    }
    let st0 = kin
        .eval_all(model.theta0.as_slice())
        .map_err(DynamicsError::from)?;
    let pose0 = initial_pose(model);
    // The tensions the run starts with, and (in equilibrium) the drives'
    // holding voltages.
    let (t0, hold) = match &model.start {
        Start::Rest => {
            let t0 = if model.platform.is_none() {
                let ts = kin
                    .geometry
                    .static_tensions(
                        &model.p0,
                        model.dynamics.carrier.mass_kg,
                        model.dynamics.carrier.gravity_m_per_s2,
                    )
                    .map_err(|e| DynamicsError::Kinematics(e.into()))?;
                CableVector::from_column_slice(ts.t.as_slice())
            } else {
                least_norm_static(model, &body, &pose0)?
            };
            (t0, None)
        }
        Start::Equilibrium { limits, method } => {
            let t0 = equilibrium_tensions(model, &body, &pose0, limits, method)?;
            let acc = kin.accounting;
            let c = model.dynamics.coefficients();
            let hold: Vec<f64> = (0..n).map(|i| c[i].s_v * st0[i].b(acc) * t0[i]).collect();
            (t0, Some(hold))
        }
    };
    // Elastic cables start pre-stretched by the start tensions (those that
    // are positive): L0 = (rho + w + lw) / (1 + T+/EA).
    let mut unstretched: Vec<f64> = kin.lengths.iter().copied().collect();
    if let Plant::Elastic(c) = plant {
        for (i, l0) in unstretched.iter_mut().enumerate() {
            *l0 = kin.lengths[i] / (1.0 + t0[i].max(0.0) / c.ea_n);
        }
    }
    let sys = ClosedLoop {
        model,
        body,
        plant,
        n,
        controller_shares_geometry: model.controller_dynamics.kin.geometry
            == model.dynamics.kin.geometry,
        unstretched,
        arcs: st0.iter().map(|s| s.arc).collect(),
        p_guess: model.p0,
        pdot_guess: Vector3::zeros(),
        t_guess: 0.0,
        st: st0,
        reference: ReferenceSolver::new(model)?,
        nz,
        ev: Eval::new(n, nz),
        sampled: model.sampling.map(|spec| Sampled {
            spec,
            k: 0,
            held: hold.clone().unwrap_or_else(|| vec![0.0; n]),
            pending: hold.clone().unwrap_or_else(|| vec![0.0; n]),
            saturated: vec![false; n],
            z: vec![0.0; nz],
            last_measured: None,
            measured: vec![0.0; n],
            rates: vec![0.0; n],
            out: ControlOutput::new(n, nz),
        }),
        rho: CableVector::zeros(n),
        a: CableJacobian::<K>::zeros(n),
        adot: CableVector::zeros(n),
        a_xdot: CableVector::zeros(n),
        stretch: vec![0.0; n],
        switches: Vec::new(),
        layer_changes: Vec::new(),
        crossings: vec![(usize::MAX, 0, 0.0); n],
        reducer: Reducer::for_model(model),
        elastic: matches!(plant, Plant::Elastic(_)),
    };
    Ok((sys, hold))
}
