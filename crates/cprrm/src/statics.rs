//! The statics of one pose (`cprrm pose`, the Python `pose`): free lengths,
//! structure matrix, tension distribution and winch angles, for a point
//! mass (`3T`, `k = 3`) and for a 6-DOF platform (`3R3T`, `k = 6`)
//! (`model.md` sections 8 and 10).
//!
//! The wrench `w` is the total *external* wrench on the platform (default:
//! gravity); the cables balance it, `AT^T T + w = 0` with the structure
//! matrix `AT = -A` (Pott, WireX), i.e. they supply `W = -w`
//! ([`crate::tension`]).

use crate::geometry::{CableVector, DOF_3T};
use crate::platform::{self, PlatformError, PlatformRobot, Pose, Twist, DOF_3R3T};
use crate::sim::Model;
use crate::tension::{self, CableJacobian, Method, TensionError, TensionLimits};
use nalgebra::{SVector, Vector3};
use serde::Serialize;

/// Errors of [`point_statics`] and [`platform_statics`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StaticsError {
    /// The position is outside the workspace box (or not finite).
    #[error("position {} m is outside the workspace box {} .. {} m", fmt3(.position), fmt3(.lower), fmt3(.upper))]
    OutsideBox {
        /// Position \[m\].
        position: [f64; 3],
        /// Lower corner \[m\].
        lower: [f64; 3],
        /// Upper corner \[m\].
        upper: [f64; 3],
    },
    /// The wrench does not have `k` components.
    #[error("wrench must have {k} components (k = {k} degrees of freedom), got {got}")]
    WrenchLength {
        /// Degrees of freedom.
        k: usize,
        /// Components given.
        got: usize,
    },
    /// A wrench component is NaN or infinite.
    #[error("wrench component {index} must be finite, got {value}")]
    WrenchNotFinite {
        /// Component (1-based).
        index: usize,
        /// The value.
        value: f64,
    },
    /// The tension distribution failed.
    #[error(transparent)]
    Tension(#[from] TensionError),
    /// The pose is invalid.
    #[error(transparent)]
    Platform(#[from] PlatformError),
}

fn fmt3(p: &[f64; 3]) -> String {
    format!("({}, {}, {})", p[0], p[1], p[2])
}

/// The statics of one pose.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoseStatics {
    /// Degrees of freedom `k` (3 or 6).
    pub k: usize,
    /// Position of the reference point \[m\].
    pub position_m: [f64; 3],
    /// Orientation `(a, b, c)` \[rad\], `R = Rx(a) Ry(b) Rz(c)` (`3R3T`
    /// only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub orientation_rad: Option<[f64; 3]>,
    /// The external wrench `w` \[N, N m\] (k components).
    pub wrench: Vec<f64>,
    /// Free cable lengths `rho_i` \[m\].
    pub lengths_m: Vec<f64>,
    /// The structure matrix `AT = -A`, n rows of k: row `i` =
    /// `[u_i, R b_i x u_i]`, `u_i` from the platform towards the anchor.
    pub structure_matrix: Vec<Vec<f64>>,
    /// Cable tensions \[N\].
    pub tensions_n: Vec<f64>,
    /// Within the limits and in equilibrium.
    pub feasible: bool,
    /// Distance to the nearest tension limit \[N\], negative outside.
    pub margin_n: f64,
    /// Equilibrium residual `|AT^T T + w|_inf` \[N, N m\].
    pub residual: f64,
    /// The distribution method.
    pub method: &'static str,
    /// Smallest over largest singular value of `A`.
    pub conditioning: f64,
    /// Winch angles \[rad\] by each cable's drum; `None` when a drum cannot
    /// reach the pose (see `ik_error`).
    pub winch_angles_rad: Option<Vec<f64>>,
    /// Why the winch angles are missing.
    pub ik_error: Option<String>,
}

fn wrench_of<const K: usize>(
    w: Option<&[f64]>,
    default: SVector<f64, K>,
) -> Result<SVector<f64, K>, StaticsError> {
    let Some(w) = w else { return Ok(default) };
    if w.len() != K {
        return Err(StaticsError::WrenchLength { k: K, got: w.len() });
    }
    if let Some(i) = w.iter().position(|v| !v.is_finite()) {
        return Err(StaticsError::WrenchNotFinite {
            index: i + 1,
            value: w[i],
        });
    }
    Ok(SVector::<f64, K>::from_column_slice(w))
}

/// The statics of a pose of a task space of dimension `K` (3T or 3R3T):
/// the tension distribution of `w` through `a`, the structure matrix, its
/// conditioning and the inverse kinematics `ik`, in one [`PoseStatics`].
#[allow(clippy::too_many_arguments)]
fn statics_of<const K: usize>(
    position: &Vector3<f64>,
    orientation_rad: Option<[f64; 3]>,
    rho: &CableVector,
    a: &CableJacobian<K>,
    w: &SVector<f64, K>,
    limits: &TensionLimits,
    method: &Method,
    ik: Result<CableVector, String>,
) -> Result<PoseStatics, StaticsError> {
    // The cables supply W = -w.
    let d = tension::distribute_or_fallback(a, &(-w), limits, method)?;
    let rows = (0..a.nrows())
        .map(|i| (0..K).map(|c| -a[(i, c)]).collect())
        .collect();
    let s = a.clone().svd(false, false).singular_values;
    let conditioning = if s.max() > 0.0 {
        s.min() / s.max()
    } else {
        0.0
    };
    let (winch_angles_rad, ik_error) = match ik {
        Ok(t) => (Some(t.iter().copied().collect()), None),
        Err(e) => (None, Some(e)),
    };
    Ok(PoseStatics {
        k: K,
        position_m: (*position).into(),
        orientation_rad,
        wrench: w.iter().copied().collect(),
        lengths_m: rho.iter().copied().collect(),
        structure_matrix: rows,
        tensions_n: d.tensions.iter().copied().collect(),
        feasible: d.feasible,
        margin_n: d.margin_n,
        residual: d.residual,
        method: d.method.as_str(),
        conditioning,
        winch_angles_rad,
        ik_error,
    })
}

/// The statics of a point mass (`3T`) at `p` \[m\] under the external force
/// `wrench` \[N\] (default gravity, `[0, 0, -m g]`).
pub fn point_statics(
    model: &Model,
    p: &Vector3<f64>,
    wrench: Option<&[f64]>,
    limits: &TensionLimits,
    method: &Method,
) -> Result<PoseStatics, StaticsError> {
    let kin = &model.dynamics.kin;
    let g = &kin.geometry;
    if !(p.iter().all(|v| v.is_finite()) && g.contains(p)) {
        return Err(StaticsError::OutsideBox {
            position: (*p).into(),
            lower: g.lower().into(),
            upper: g.upper().into(),
        });
    }
    let c = &model.dynamics.carrier;
    let w = wrench_of::<DOF_3T>(
        wrench,
        Vector3::new(0.0, 0.0, -c.mass_kg * c.gravity_m_per_s2),
    )?;
    let (rho, a) = g.rho_jacobian(p);
    let ik = kin.ik(p).map_err(|e| e.to_string());
    statics_of(p, None, &rho, &a, &w, limits, method, ik)
}

/// The statics of a 6-DOF platform at `pose` under the external wrench
/// `wrench` `[f; m]` \[N, N m\] about the reference point (default gravity,
/// [`PlatformRobot::gravity_wrench`]).
pub fn platform_statics(
    robot: &PlatformRobot,
    pose: &Pose,
    wrench: Option<&[f64]>,
    limits: &TensionLimits,
    method: &Method,
) -> Result<PoseStatics, StaticsError> {
    let g = &robot.kin.geometry;
    let p = pose.position_m;
    if !(p.iter().all(|v| v.is_finite()) && g.contains(&p)) {
        return Err(StaticsError::OutsideBox {
            position: p.into(),
            lower: g.lower().into(),
            upper: g.upper().into(),
        });
    }
    let w: Twist = wrench_of::<DOF_3R3T>(wrench, robot.gravity_wrench(pose))?;
    let (rho, a) = platform::rho_jacobian(g, pose);
    let ik = platform::ik(&robot.kin, pose).map_err(|e| e.to_string());
    statics_of(
        &p,
        Some(pose.angles_rad()),
        &rho,
        &a,
        &w,
        limits,
        method,
        ik,
    )
}
