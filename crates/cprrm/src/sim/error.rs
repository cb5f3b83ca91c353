//! Errors of a run, with the state's names and the hints that make a
//! numerical failure readable.

use super::*;
use crate::dynamics::DynamicsError;
use crate::integrate::IntegrateError;

/// Errors of a simulation run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The model failed (singular map, kinematics out of range, ...).
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// The integrator failed.
    #[error("{0}")]
    Integrate(String),
    /// Invalid run options.
    #[error("{0}")]
    Invalid(String),
    /// A numerical failure (a blow-up to non-finite values, a stiff
    /// problem, a step too long): not a physical event. The message names
    /// the keys that likely cause it.
    #[error("{0}")]
    Numerical(String),
}

/// The name of state `index` of `plant` for `n` cables, 1-based per cable
/// (`thetadot2`, `pz`), with its unit.
pub(super) fn state_name(plant: Plant, n: usize, platform: bool, index: usize) -> String {
    let xyz = ["x", "y", "z"];
    let body = if platform { 13 } else { 6 };
    let (angles, carrier) = match plant {
        Plant::WinchAngles => (Some(0), None),
        Plant::Carrier => (None, Some(0)),
        Plant::Elastic(_) => (Some(0), Some(2 * n)),
    };
    if let Some(a) = angles {
        if (a..a + n).contains(&index) {
            return format!("theta{} [rad]", index - a + 1);
        }
        if (a + n..a + 2 * n).contains(&index) {
            return format!("thetadot{} [rad/s]", index - a - n + 1);
        }
    }
    if let Some(c) = carrier {
        if (c..c + 3).contains(&index) {
            return format!("carrier position {} [m]", xyz[index - c]);
        }
        if platform {
            if (c + 3..c + 7).contains(&index) {
                return format!(
                    "platform quaternion q{} [-]",
                    ["w", "x", "y", "z"][index - c - 3]
                );
            }
            if (c + 7..c + 10).contains(&index) {
                return format!("platform velocity v{} [m/s]", xyz[index - c - 7]);
            }
            if (c + 10..c + 13).contains(&index) {
                return format!("platform angular velocity w{} [rad/s]", xyz[index - c - 10]);
            }
        } else if (c + 3..c + 6).contains(&index) {
            return format!("carrier velocity v{} [m/s]", xyz[index - c - 3]);
        }
    }
    format!("controller state {}", index + 1 - plant.dim(n, body))
}

/// The model's fastest time constant and the keys that set it: where a
/// numerical failure most likely comes from.
pub(super) fn stiffness_hint(model: &Model) -> String {
    let mut fastest: Option<(f64, String)> = None;
    let mut consider = |tau: f64, what: String| {
        if tau.is_finite() && fastest.as_ref().is_none_or(|(t, _)| tau < *t) {
            fastest = Some((tau, what));
        }
    };
    for (i, d) in model.dynamics.drives.iter().enumerate() {
        let c = d.coefficients();
        let m = &d.motor;
        let friction = d.gear.ratio * m.resistance_ohm * m.viscous_friction_nm_s_per_rad
            / m.torque_constant_nm_per_a;
        let keys = if friction > d.gear.ratio * m.back_emf_v_s_per_rad {
            format!(
                "motor.viscous_friction_nm_s_per_rad = {:e} N m s/rad against the inertias motor.rotor_inertia_kg_m2 = {:e} kg m^2 and gear.drum_inertia_kg_m2",
                m.viscous_friction_nm_s_per_rad, m.rotor_inertia_kg_m2
            )
        } else {
            format!(
                "motor.back_emf_v_s_per_rad, motor.torque_constant_nm_per_a and motor.resistance_ohm against the inertias motor.rotor_inertia_kg_m2 = {:e} kg m^2 and gear.drum_inertia_kg_m2, with gear.ratio and gear.efficiency",
                m.rotor_inertia_kg_m2
            )
        };
        consider(
            c.g_v / c.l_v,
            format!("the drive of cable {} (G_v / L_v), set by {keys}", i + 1),
        );
    }
    if let Plant::Elastic(e) = model.plant() {
        let l = model
            .dynamics
            .kin
            .lengths
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let m = model.dynamics.carrier.mass_kg;
        consider(
            (m * l / e.ea_n).sqrt(),
            format!(
                "the elastic cable (sqrt(m L / EA)), set by model.elastic.ea_n = {:e} N and carrier.mass_kg = {:e} kg",
                e.ea_n, m
            ),
        );
    }
    match fastest {
        Some((tau, what)) => format!(
            "the model's fastest time constant is {tau:.3e} s, {what} (the paper's drive: 5.5e-3 s): check those keys, and the controller gains (controller.kp, controller.kd), whose very high values make the closed loop stiff too"
        ),
        None => "check the motor, gear and carrier keys for implausible values".to_string(),
    }
}

/// An integrator error as a run error: a numerical failure names the
/// state and the keys that likely cause it.
pub(super) fn integrate_error(
    model: &Model,
    plant: Plant,
    e: IntegrateError<DynamicsError>,
) -> SimError {
    match e {
        IntegrateError::System(d) => SimError::Dynamics(d),
        IntegrateError::NonFinite { t, index } => SimError::Numerical(format!(
            "the state {} became non-finite at t = {t:.6} s: a numerical blow-up, not a physical event; {}",
            state_name(plant, model.n_cables(), model.platform.is_some(), index),
            stiffness_hint(model)
        )),
        e @ IntegrateError::TooManySteps { .. } => SimError::Numerical(format!(
            "{e} (simulation.max_steps): a numerical failure, not a physical event; the step size collapsed, as when very high controller gains make the clamped voltage switch at every step; {}; raise simulation.max_steps only if the run needs that many steps",
            stiffness_hint(model)
        )),
        e @ (IntegrateError::Stiff { .. }
        | IntegrateError::StepTooLong { .. }
        | IntegrateError::StepTooSmall { .. }) => SimError::Numerical(format!(
            "{e}: a numerical failure, not a physical event; {}",
            stiffness_hint(model)
        )),
        other => SimError::Integrate(other.to_string()),
    }
}

/// Whether every number of `s` is finite: a sum is finite only if its terms
/// are (a sum that overflows says no, and the caller then looks closer).
#[inline]
// All 14 fields at one cable index per pass: a range loop reads clearest.
#[allow(clippy::needless_range_loop)]
pub(super) fn sample_is_finite(s: &Sample) -> bool {
    let n = s.tension.len();
    let f: [&[f64]; 14] = [
        &s.theta,
        &s.theta_ref,
        &s.omega,
        &s.omega_ref,
        &s.u,
        &s.i,
        &s.m,
        &s.m_ref,
        &s.tension,
        &s.r,
        &s.dr_dt,
        &s.lw,
        &s.dlw_dt,
        &s.gamma,
    ];
    if f.iter().any(|v| v.len() != n) {
        return false;
    }
    let mut acc = s.t + s.vc + s.vc_ref;
    for k in 0..3 {
        acc += s.p[k] + s.p_ref[k] + s.v[k] + s.v_ref[k];
    }
    if let Some(o) = &s.orientation {
        for k in 0..3 {
            acc += o.angles[k] + o.angles_ref[k] + o.w[k] + o.w_ref[k];
        }
    }
    for i in 0..n {
        acc += f[0][i] + f[1][i] + f[2][i] + f[3][i] + f[4][i] + f[5][i] + f[6][i];
        acc += f[7][i] + f[8][i] + f[9][i] + f[10][i] + f[11][i] + f[12][i] + f[13][i];
    }
    acc.is_finite()
}

/// The first trace column of `s` holding a non-finite value, by its
/// `trace.csv` name.
pub(super) fn non_finite_column(s: &Sample) -> Option<String> {
    if sample_is_finite(s) {
        return None;
    }
    let bad = |v: &[f64]| v.iter().any(|x| !x.is_finite());
    if !s.t.is_finite() {
        return Some("t".into());
    }
    for (name, v) in [
        ("x", &s.p[..]),
        ("x_ref", &s.p_ref[..]),
        ("vx", &s.v[..]),
        ("vx_ref", &s.v_ref[..]),
    ] {
        if bad(v) {
            return Some(format!("the carrier column {name} (or its y, z)"));
        }
    }
    if !(s.vc.is_finite() && s.vc_ref.is_finite()) {
        return Some("vc".into());
    }
    if let Some(o) = &s.orientation {
        for (name, v) in [
            ("a", &o.angles[..]),
            ("a_ref", &o.angles_ref[..]),
            ("wx", &o.w[..]),
            ("wx_ref", &o.w_ref[..]),
        ] {
            if bad(v) {
                return Some(format!("the platform column {name} (or its siblings)"));
            }
        }
    }
    for (stem, _, field) in CABLE_FIELDS {
        if let Some(i) = field(s).iter().position(|x| !x.is_finite()) {
            return Some(stem.replace("{}", &(i + 1).to_string()));
        }
    }
    None
}

impl From<IntegrateError<DynamicsError>> for SimError {
    fn from(e: IntegrateError<DynamicsError>) -> Self {
        match e {
            IntegrateError::System(d) => SimError::Dynamics(d),
            other => SimError::Integrate(other.to_string()),
        }
    }
}
