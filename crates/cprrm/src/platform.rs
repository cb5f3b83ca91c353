//! 6-DOF platforms (motion pattern `3R3T`): the rigid body, its pose and its
//! kinematics (`model.md` section 8).
//!
//! A pose is the position `r` \[m\] of the platform's reference point and
//! its orientation `R`, a unit quaternion inside; files and the CLI give the
//! angles `(a, b, c)` \[rad\] with `R = Rx(a) Ry(b) Rz(c)`
//! ([`Pose::from_angles`], [`Pose::angles_rad`]). The twist `(v, omega)` is
//! in the world frame, packed as a [`Twist`] `[v; omega]`.
//!
//! Cable `i` is attached at `b_i` (platform frame; the route's
//! [`Route::attachment_m`]), so its world attachment point is
//! `P_i = r + R b_i` and, for each segment from a frame anchor `a`,
//! `e = (P_i - a)/|P_i - a|`. Then
//!
//! - `rho_i = sum |P_i - a|` over the route's segments ([`rho`]);
//! - `A = d rho / d x` (`n x 6`), row `i` = `[e^T, (R b_i x e)^T]` summed over
//!   the segments ([`jacobian`]); the cables exert the wrench `-A^T T`;
//! - the structure matrix of Pott's book and WireX is `AT = -A`
//!   ([`structure_matrix`]): row `i` = `[u_i, R b_i x u_i]` with
//!   `u_i = -e_i` pointing from the platform to the anchor;
//! - `rhoddot_i = e . Pddot + (|Pdot|^2 - (e . Pdot)^2)/l` per segment, with
//!   `Pdot = v + omega x R b_i` and
//!   `Pddot = vdot + omegadot x R b_i + omega x (omega x R b_i)`
//!   ([`rhoddot`]; the velocity-product term alone is [`adot_xdot`]).
//!
//! The forward kinematics from the free lengths ([`fk_lengths`]) is a
//! Levenberg-Marquardt iteration on the pose, with the orientation updated
//! by the rotation vector in the world frame (the same coordinates as the
//! columns of `A`); it reports the length residual. The winch angles follow
//! from the lengths through each cable's drum, as for a point mass
//! ([`calibrate`], [`ik`], [`fk`]).
//!
//! ```
//! use cprrm::geometry::{Geometry, Route};
//! use cprrm::platform::{self, Pose, DOF_3R3T};
//! use nalgebra::Vector3;
//!
//! // Eight cables from the corners of a 4 x 3 x 2 m frame to the corners
//! // of a 0.12 m platform (the `ipanema1` preset).
//! let mut routes = Vec::new();
//! for z in [2.0, 0.0] {
//!     for (sx, sy) in [(-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
//!         routes.push(Route {
//!             anchor_m: Vector3::new(2.0 * sx, 1.5 * sy, z),
//!             ring_end_m: None,
//!             attachment_m: Vector3::new(0.06 * sx, 0.06 * sy, 0.0),
//!         });
//!     }
//! }
//! let lower = Vector3::new(-2.0, -1.5, 0.0);
//! let upper = Vector3::new(2.0, 1.5, 2.0);
//! let g = Geometry::general(routes, lower, upper, DOF_3R3T)?;
//! let pose = Pose::from_angles(Vector3::new(0.0, 0.0, 1.0), [0.0; 3])?;
//! let rho = platform::rho(&g, &pose);
//! // By symmetry all eight free lengths are equal at the centre.
//! assert!(rho.iter().all(|l| (l - rho[0]).abs() < 1e-12));
//! // FK recovers the pose from the lengths.
//! let guess = Pose::from_angles(Vector3::new(0.1, 0.0, 0.9), [0.05, 0.0, 0.0])?;
//! let (found, residual) = platform::fk_lengths(&g, &rho, &guess)?;
//! assert!(residual < 1e-12 && (found.position_m - pose.position_m).norm() < 1e-10);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::geometry::{CableJacobian, CableVector, Geometry, Route};
use crate::kinematics::{Kinematics, KinematicsError};
use crate::winch::{Accounting, Winch};
use nalgebra::{Matrix3, Quaternion, SVector, UnitQuaternion, Vector3};
use std::sync::Arc;

/// Degrees of freedom of a rigid-body platform (motion pattern `3R3T`).
pub const DOF_3R3T: usize = 6;

/// A twist `[v; omega]` (world frame): velocity \[m/s\] of the reference
/// point and angular velocity \[rad/s\]; or an acceleration `[vdot; omegadot]`
/// \[m/s^2, rad/s^2\]; or a wrench `[f; m]` \[N, N m\] about the reference
/// point.
pub type Twist = SVector<f64, DOF_3R3T>;

/// Length tolerance \[m\] of [`fk_lengths`].
pub const FK_TOLERANCE_M: f64 = 1e-13;

/// Errors of the platform and its kinematics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlatformError {
    /// A pose or rigid-body value is NaN or infinite.
    #[error("{what} must be finite, got {value}")]
    NonFinite {
        /// What (`orientation angle a`, `quaternion w`, `mass`, ...).
        what: String,
        /// The value.
        value: f64,
    },
    /// A quaternion of zero length has no orientation.
    #[error("quaternion must have a non-zero length, got {norm:e}")]
    ZeroQuaternion {
        /// Its length.
        norm: f64,
    },
    /// The mass is not positive.
    #[error("mass must be > 0 kg, got {0}")]
    Mass(f64),
    /// The inertia tensor is not symmetric.
    #[error("inertia must be symmetric, entries ({row},{col}) = {a} and ({col},{row}) = {b} kg m^2 differ")]
    InertiaNotSymmetric {
        /// Row (1-based).
        row: usize,
        /// Column (1-based).
        col: usize,
        /// Entry `(row, col)`.
        a: f64,
        /// Entry `(col, row)`.
        b: f64,
    },
    /// The inertia tensor is not positive definite.
    #[error(
        "inertia must be positive definite, its smallest eigenvalue is {min_eigenvalue:e} kg m^2"
    )]
    InertiaNotPositiveDefinite {
        /// Smallest eigenvalue \[kg m^2\].
        min_eigenvalue: f64,
    },
    /// The structure matrix has rank below 6 at a pose: the cables cannot
    /// hold or move the platform in every direction.
    #[error("structure matrix is singular at position ({x:.6}, {y:.6}, {z:.6}) m: smallest/largest singular value {ratio:.3e}")]
    Singular {
        /// Position \[m\].
        x: f64,
        /// Position \[m\].
        y: f64,
        /// Position \[m\].
        z: f64,
        /// Smallest over largest singular value of `A`.
        ratio: f64,
    },
    /// The forward kinematics did not converge.
    #[error("6-DOF forward kinematics did not converge after {iterations} iterations (length residual {residual:.3e} m)")]
    NotConverged {
        /// Iterations taken.
        iterations: usize,
        /// Final residual `max_i |rho_i - target_i|` \[m\].
        residual: f64,
    },
    /// A winch or box failure of the cable-length bookkeeping.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
}

/// The pose of a platform: position and orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position `r` of the platform's reference point \[m\] (world frame).
    pub position_m: Vector3<f64>,
    /// Orientation `R` (platform frame to world frame).
    pub orientation: UnitQuaternion<f64>,
}

impl Pose {
    /// A pose from the position \[m\] and a unit quaternion.
    pub fn new(position_m: Vector3<f64>, orientation: UnitQuaternion<f64>) -> Self {
        Self {
            position_m,
            orientation,
        }
    }

    /// The position \[m\] with the identity orientation.
    pub fn at(position_m: Vector3<f64>) -> Self {
        Self::new(position_m, UnitQuaternion::identity())
    }

    /// A pose from the position \[m\] and the angles `(a, b, c)` \[rad\],
    /// `R = Rx(a) Ry(b) Rz(c)`. Errors on a non-finite value.
    pub fn from_angles(
        position_m: Vector3<f64>,
        angles_rad: [f64; 3],
    ) -> Result<Self, PlatformError> {
        check_finite("position", position_m.as_slice())?;
        for (name, v) in ["a", "b", "c"].iter().zip(angles_rad) {
            if !v.is_finite() {
                return Err(PlatformError::NonFinite {
                    what: format!("orientation angle {name}"),
                    value: v,
                });
            }
        }
        Ok(Self::new(position_m, rotation_from_angles(angles_rad)))
    }

    /// A pose from the position \[m\] and a quaternion `(w, x, y, z)`,
    /// normalised. Errors on a non-finite or zero quaternion.
    pub fn from_quaternion(
        position_m: Vector3<f64>,
        wxyz: [f64; 4],
    ) -> Result<Self, PlatformError> {
        check_finite("position", position_m.as_slice())?;
        for (name, v) in ["w", "x", "y", "z"].iter().zip(wxyz) {
            if !v.is_finite() {
                return Err(PlatformError::NonFinite {
                    what: format!("quaternion {name}"),
                    value: v,
                });
            }
        }
        let q = Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
        let norm = q.norm();
        if !(norm > 1e-300) {
            return Err(PlatformError::ZeroQuaternion { norm });
        }
        Ok(Self::new(position_m, UnitQuaternion::from_quaternion(q)))
    }

    /// The rotation matrix `R`.
    pub fn rotation(&self) -> Matrix3<f64> {
        self.orientation.to_rotation_matrix().into_inner()
    }

    /// The angles `(a, b, c)` \[rad\] with `R = Rx(a) Ry(b) Rz(c)`,
    /// `b` in `[-pi/2, pi/2]`.
    pub fn angles_rad(&self) -> [f64; 3] {
        angles_from_rotation(&self.rotation())
    }

    /// The pose moved by the twist increment `dx = [dr; dphi]`: `r + dr`,
    /// `exp(dphi) R` (`dphi` a world-frame rotation vector \[rad\]).
    pub fn step(&self, dx: &Twist) -> Self {
        let dr = Vector3::new(dx[0], dx[1], dx[2]);
        let dphi = Vector3::new(dx[3], dx[4], dx[5]);
        Self::new(
            self.position_m + dr,
            UnitQuaternion::from_scaled_axis(dphi) * self.orientation,
        )
    }
}

fn check_finite(what: &str, v: &[f64]) -> Result<(), PlatformError> {
    for (i, &x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(PlatformError::NonFinite {
                what: format!("{what}[{i}]"),
                value: x,
            });
        }
    }
    Ok(())
}

/// `R = Rx(a) Ry(b) Rz(c)` as a unit quaternion (angles \[rad\]).
pub fn rotation_from_angles([a, b, c]: [f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), b)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), c)
}

/// The angles `(a, b, c)` \[rad\] of `R = Rx(a) Ry(b) Rz(c)`:
/// `R_02 = sin b`, `(R_12, R_22) = cos b (-sin a, cos a)`,
/// `(R_01, R_00) = cos b (-sin c, cos c)`.
pub fn angles_from_rotation(r: &Matrix3<f64>) -> [f64; 3] {
    let b = r[(0, 2)].atan2(r[(0, 0)].hypot(r[(0, 1)]));
    let a = (-r[(1, 2)]).atan2(r[(2, 2)]);
    let c = (-r[(0, 1)]).atan2(r[(0, 0)]);
    // `+ 0.0` turns a negative zero into zero, for the printed output.
    [a + 0.0, b + 0.0, c + 0.0]
}

/// The rigid body of a 6-DOF platform.
#[derive(Debug, Clone, PartialEq)]
pub struct Platform {
    mass_kg: f64,
    inertia_kg_m2: Matrix3<f64>,
    com_m: Vector3<f64>,
}

impl Platform {
    /// A platform of mass `mass_kg` \[kg\], inertia tensor `inertia_kg_m2`
    /// \[kg m^2\] about its centre of mass in the platform frame, and centre
    /// of mass `com_m` \[m\] in the platform frame (relative to the reference
    /// point `r`). Checks: finite; mass > 0; inertia symmetric (to `1e-12`
    /// relative) and positive definite.
    pub fn new(
        mass_kg: f64,
        inertia_kg_m2: Matrix3<f64>,
        com_m: Vector3<f64>,
    ) -> Result<Self, PlatformError> {
        check_finite("mass", &[mass_kg])?;
        if mass_kg <= 0.0 {
            return Err(PlatformError::Mass(mass_kg));
        }
        check_finite("inertia", inertia_kg_m2.as_slice())?;
        check_finite("centre of mass", com_m.as_slice())?;
        let scale = inertia_kg_m2.amax();
        for row in 0..3 {
            for col in row + 1..3 {
                let (a, b) = (inertia_kg_m2[(row, col)], inertia_kg_m2[(col, row)]);
                if (a - b).abs() > 1e-12 * scale {
                    return Err(PlatformError::InertiaNotSymmetric {
                        row: row + 1,
                        col: col + 1,
                        a,
                        b,
                    });
                }
            }
        }
        let min_eigenvalue = inertia_kg_m2.symmetric_eigenvalues().min();
        if !(min_eigenvalue > 0.0) {
            return Err(PlatformError::InertiaNotPositiveDefinite { min_eigenvalue });
        }
        Ok(Self {
            mass_kg,
            inertia_kg_m2,
            com_m,
        })
    }

    /// Mass \[kg\].
    pub fn mass_kg(&self) -> f64 {
        self.mass_kg
    }

    /// Inertia tensor about the centre of mass, platform frame \[kg m^2\].
    pub fn inertia_kg_m2(&self) -> &Matrix3<f64> {
        &self.inertia_kg_m2
    }

    /// Centre of mass in the platform frame \[m\].
    pub fn com_m(&self) -> &Vector3<f64> {
        &self.com_m
    }

    /// The gravity wrench `[f; m]` \[N, N m\] on the platform at `pose`,
    /// about its reference point: `f = -m g e_z`, `m = (R c) x f`.
    pub fn gravity_wrench(&self, pose: &Pose, gravity_m_per_s2: f64) -> Twist {
        let f = Vector3::new(0.0, 0.0, -self.mass_kg * gravity_m_per_s2);
        let m = (pose.orientation * self.com_m).cross(&f);
        Twist::new(f.x, f.y, f.z, m.x, m.y, m.z)
    }
}

/// The world attachment point `P = r + R b` and the lever `R b` \[m\].
fn attachment(pose: &Pose, route: &Route) -> (Vector3<f64>, Vector3<f64>) {
    let rb = pose.orientation * route.attachment_m;
    (pose.position_m + rb, rb)
}

/// Free lengths `rho_i` \[m\] at `pose`.
pub fn rho(geometry: &Geometry, pose: &Pose) -> CableVector {
    rho_jacobian(geometry, pose).0
}

/// `A = d rho / d x` (`n x 6`) at `pose`, in the twist coordinates
/// `[v; omega]`.
pub fn jacobian(geometry: &Geometry, pose: &Pose) -> CableJacobian<DOF_3R3T> {
    rho_jacobian(geometry, pose).1
}

/// The structure matrix `AT = -A` of Pott and WireX: row `i` =
/// `[u_i, R b_i x u_i]`, `u_i` the unit vector from the platform towards the
/// anchor. Equilibrium under an external wrench `w` is `AT^T T + w = 0`.
pub fn structure_matrix(geometry: &Geometry, pose: &Pose) -> CableJacobian<DOF_3R3T> {
    -jacobian(geometry, pose)
}

/// `rho` and `A` in one pass over the segments.
pub fn rho_jacobian(geometry: &Geometry, pose: &Pose) -> (CableVector, CableJacobian<DOF_3R3T>) {
    let n = geometry.n();
    let mut rho = CableVector::zeros(n);
    let mut a = CableJacobian::<DOF_3R3T>::zeros(n);
    rho_jacobian_into(geometry, pose, &mut rho, &mut a);
    (rho, a)
}

/// [`rho_jacobian`] into the buffers (`n` and `n x 6`), the same numbers,
/// without allocating.
///
/// # Panics
/// If the buffers do not have one row per cable.
pub fn rho_jacobian_into(
    geometry: &Geometry,
    pose: &Pose,
    rho: &mut CableVector,
    a: &mut CableJacobian<DOF_3R3T>,
) {
    assert!(rho.len() == geometry.n() && a.nrows() == geometry.n());
    rho.fill(0.0);
    a.fill(0.0);
    let n = geometry.n();
    let a = a.as_mut_slice();
    for (i, route) in geometry.routes().iter().enumerate() {
        let (p, rb) = attachment(pose, route);
        for anchor in route.anchors() {
            let (l, _, e) = segment(&p, &anchor);
            rho[i] += l;
            add_row(a, n, i, &e, &rb.cross(&e));
        }
    }
}

/// A segment from the attachment `p` to `anchor`: its length `l` \[m\],
/// `1 / l` \[1/m\] and unit vector `e = (p - anchor) / l`.
#[inline(always)]
fn segment(p: &Vector3<f64>, anchor: &Vector3<f64>) -> (f64, f64, Vector3<f64>) {
    let d = p - anchor;
    let l = d.norm();
    let inv = l.recip();
    (l, inv, d * inv)
}

/// Add `[e, m]` to row `i` of the column-major `n x 6` matrix `a`.
#[inline(always)]
fn add_row(a: &mut [f64], n: usize, i: usize, e: &Vector3<f64>, m: &Vector3<f64>) {
    for c in 0..3 {
        a[c * n + i] += e[c];
        a[(c + 3) * n + i] += m[c];
    }
}

/// `rho`, `A` and `(Adot xdot)_i` \[m/s^2\] at `pose` with the twist `xdot`
/// in one pass over the segments: the numbers of [`rho_jacobian_into`] and
/// of [`rhoddot_into`] with a zero acceleration, bit for bit.
///
/// # Panics
/// If the buffers do not have one row per cable.
pub fn rho_jacobian_curvature_into(
    geometry: &Geometry,
    pose: &Pose,
    xdot: &Twist,
    rho: &mut CableVector,
    a: &mut CableJacobian<DOF_3R3T>,
    adot_xdot: &mut CableVector,
) {
    let n = geometry.n();
    assert!(rho.len() == n && a.nrows() == n && adot_xdot.len() == n);
    rho.fill(0.0);
    a.fill(0.0);
    adot_xdot.fill(0.0);
    let a = a.as_mut_slice();
    let v = Vector3::new(xdot[0], xdot[1], xdot[2]);
    let w = Vector3::new(xdot[3], xdot[4], xdot[5]);
    let zero = Vector3::zeros();
    for (i, route) in geometry.routes().iter().enumerate() {
        let (p, rb) = attachment(pose, route);
        let (pd, pdd) = attachment_rates(&rb, &v, &w, &zero, &zero);
        for anchor in route.anchors() {
            let (l, inv, e) = segment(&p, &anchor);
            rho[i] += l;
            add_row(a, n, i, &e, &rb.cross(&e));
            adot_xdot[i] += segment_rhoddot(inv, &e, &pd, &pdd);
        }
    }
}

/// The attachment's velocity `v + w x R b` and acceleration
/// `vd + wd x R b + w x (w x R b)` \[m/s, m/s^2\].
#[inline(always)]
fn attachment_rates(
    rb: &Vector3<f64>,
    v: &Vector3<f64>,
    w: &Vector3<f64>,
    vd: &Vector3<f64>,
    wd: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let pd = v + w.cross(rb);
    let pdd = vd + wd.cross(rb) + w.cross(&w.cross(rb));
    (pd, pdd)
}

/// One segment's `rhoddot`: `e . Pddot + (|Pdot|^2 - (e . Pdot)^2) / l`
/// (`inv_l = 1 / l`).
#[inline(always)]
fn segment_rhoddot(inv_l: f64, e: &Vector3<f64>, pd: &Vector3<f64>, pdd: &Vector3<f64>) -> f64 {
    let ep = e.dot(pd);
    e.dot(pdd) + (pd.norm_squared() - ep * ep) * inv_l
}

/// The velocity-product term `(Adot xdot)_i` \[m/s^2\] at `pose` with the
/// twist `xdot = [v; omega]`: per segment
/// `e . (omega x (omega x R b)) + (|Pdot|^2 - (e . Pdot)^2)/l`.
pub fn adot_xdot(geometry: &Geometry, pose: &Pose, xdot: &Twist) -> CableVector {
    rhoddot(geometry, pose, xdot, &Twist::zeros())
}

/// `rhoddot_i` \[m/s^2\] at `pose` with twist `xdot` and acceleration
/// `xddot = [vdot; omegadot]` (world frame).
pub fn rhoddot(geometry: &Geometry, pose: &Pose, xdot: &Twist, xddot: &Twist) -> CableVector {
    let mut out = CableVector::zeros(geometry.n());
    rhoddot_into(geometry, pose, xdot, xddot, &mut out);
    out
}

/// [`rhoddot`] into `out` (one entry per cable), without allocating.
///
/// # Panics
/// If `out` does not have one entry per cable.
pub fn rhoddot_into(
    geometry: &Geometry,
    pose: &Pose,
    xdot: &Twist,
    xddot: &Twist,
    out: &mut CableVector,
) {
    assert_eq!(out.len(), geometry.n(), "one entry per cable");
    let v = Vector3::new(xdot[0], xdot[1], xdot[2]);
    let w = Vector3::new(xdot[3], xdot[4], xdot[5]);
    let vd = Vector3::new(xddot[0], xddot[1], xddot[2]);
    let wd = Vector3::new(xddot[3], xddot[4], xddot[5]);
    out.fill(0.0);
    for (i, route) in geometry.routes().iter().enumerate() {
        let (p, rb) = attachment(pose, route);
        let (pd, pdd) = attachment_rates(&rb, &v, &w, &vd, &wd);
        for anchor in route.anchors() {
            let (_, inv, e) = segment(&p, &anchor);
            out[i] += segment_rhoddot(inv, &e, &pd, &pdd);
        }
    }
}

/// Smallest over largest singular value of `A` (0 for a rank-deficient or
/// non-finite `A`).
pub fn conditioning(a: &CableJacobian<DOF_3R3T>) -> f64 {
    if a.iter().any(|v| !v.is_finite()) || a.nrows() < DOF_3R3T {
        return 0.0;
    }
    let s = a.clone().svd(false, false).singular_values;
    let (lo, hi) = (s.min(), s.max());
    if hi > 0.0 {
        lo / hi
    } else {
        0.0
    }
}

/// Error unless `A` at `pose` has rank 6 (smallest over largest singular
/// value above `1e-9`).
pub fn check_regular(geometry: &Geometry, pose: &Pose) -> Result<(), PlatformError> {
    let ratio = conditioning(&jacobian(geometry, pose));
    if ratio > 1e-9 {
        Ok(())
    } else {
        let r = pose.position_m;
        Err(PlatformError::Singular {
            x: r.x,
            y: r.y,
            z: r.z,
            ratio,
        })
    }
}

/// Forward kinematics from the free lengths: the pose with
/// `rho(pose) = target` \[m\] (least squares for `n > 6`), by
/// Levenberg-Marquardt from `guess`. Returns the pose and the residual
/// `max_i |rho_i - target_i|` \[m\] (zero for consistent lengths, the misfit
/// otherwise).
///
/// Errors: [`PlatformError::NotConverged`] after 100 iterations.
pub fn fk_lengths(
    geometry: &Geometry,
    target: &CableVector,
    guess: &Pose,
) -> Result<(Pose, f64), PlatformError> {
    const MAX_ITER: usize = 100;
    let mut pose = *guess;
    let (rho0, mut a) = rho_jacobian(geometry, &pose);
    let mut r = rho0 - target;
    let mut cost = r.norm_squared();
    let mut lambda = 1e-6;
    let mut small_steps = 0;
    for _ in 0..MAX_ITER {
        if !cost.is_finite() {
            break;
        }
        if r.amax() <= FK_TOLERANCE_M {
            return Ok((pose, r.amax()));
        }
        let ata = a.transpose() * &a;
        let g = a.transpose() * &r;
        // Levenberg-Marquardt: (A^T A + lambda diag(A^T A)) dx = -A^T r.
        loop {
            let mut m = ata;
            for c in 0..DOF_3R3T {
                m[(c, c)] += lambda * ata[(c, c)].max(1e-12);
            }
            let Some(ch) = m.cholesky() else {
                lambda *= 10.0;
                if lambda > 1e12 {
                    break;
                }
                continue;
            };
            let dx = -ch.solve(&g);
            let trial = pose.step(&dx);
            let (rho_t, a_t) = rho_jacobian(geometry, &trial);
            let r_t = rho_t - target;
            let cost_t = r_t.norm_squared();
            if cost_t.is_finite() && cost_t <= cost {
                let tiny = dx.norm() <= 1e-15 * (1.0 + pose.position_m.norm());
                pose = trial;
                a = a_t;
                r = r_t;
                cost = cost_t;
                lambda = (lambda * 0.1).max(1e-12);
                small_steps = if tiny { small_steps + 1 } else { 0 };
                break;
            }
            lambda *= 10.0;
            if lambda > 1e12 {
                break;
            }
        }
        if lambda > 1e12 || small_steps >= 2 {
            // No descent left: a least-squares minimum (or round-off).
            return Ok((pose, r.amax()));
        }
    }
    Err(PlatformError::NotConverged {
        iterations: MAX_ITER,
        residual: r.amax(),
    })
}

/// Calibrate the cable bookkeeping of a platform robot at `pose0`, with the
/// wound lengths `wound0` \[m\] on the drums: `L_i = rho_i(pose0) + w_i + lw_i`.
/// Returns the kinematics and the initial winch angles \[rad\].
///
/// # Panics
/// If `winches` or `wound0` do not have one entry per cable (programmer
/// error).
pub fn calibrate(
    geometry: Geometry,
    winches: Vec<Arc<dyn Winch>>,
    accounting: Accounting,
    pose0: &Pose,
    wound0: &[f64],
) -> Result<(Kinematics, CableVector), PlatformError> {
    let rho0 = rho(&geometry, pose0);
    Ok(Kinematics::calibrate_with_rho(
        geometry,
        winches,
        accounting,
        &pose0.position_m,
        &rho0,
        wound0,
    )?)
}

/// Winch angles \[rad\] at `pose`: per winch, `w_i + lw_i = L_i - rho_i`.
pub fn ik(kin: &Kinematics, pose: &Pose) -> Result<CableVector, PlatformError> {
    kin.check_box(&pose.position_m)?;
    Ok(kin.angles_for_free_lengths(&rho(&kin.geometry, pose))?)
}

/// Forward kinematics from the winch angles \[rad\]: the free lengths
/// `L_i - w_i - lw_i`, then [`fk_lengths`] from `guess`. Returns the pose and
/// the length residual \[m\].
pub fn fk(kin: &Kinematics, theta: &[f64], guess: &Pose) -> Result<(Pose, f64), PlatformError> {
    let st = kin.eval_all(theta)?;
    let target = CableVector::from_fn(kin.n(), |i, _| {
        kin.lengths[i] - st[i].taken_up(kin.accounting)
    });
    let (pose, residual) = fk_lengths(&kin.geometry, &target, guess)?;
    kin.check_box(&pose.position_m)?;
    Ok((pose, residual))
}

/// A 6-DOF cable robot ready for the statics and the kinematics: frame,
/// routes and drums (with the calibrated lengths), the rigid body, one drive
/// per cable, the tension limits and the reference path's end poses. Built
/// from a scenario by `Scenario::platform_robot`.
#[derive(Debug, Clone)]
pub struct PlatformRobot {
    /// Frame, routes, winches, accounting and the cable lengths `L_i`,
    /// calibrated at [`PlatformRobot::pose0`].
    pub kin: Kinematics,
    /// The rigid body.
    pub platform: Platform,
    /// Gravity `g` \[m/s^2\].
    pub gravity_m_per_s2: f64,
    /// One drive (motor + gear) per cable.
    pub drives: Vec<crate::actuator::Drive>,
    /// Per-cable tension limits \[N\].
    pub limits: crate::tension::TensionLimits,
    /// Initial pose (the reference path's start).
    pub pose0: Pose,
    /// The reference path's end pose (a straight line at constant
    /// orientation).
    pub pose_end: Pose,
    /// Initial winch angles \[rad\], one per cable.
    pub theta0: CableVector,
}

impl PlatformRobot {
    /// Number of cables `n`.
    pub fn n_cables(&self) -> usize {
        self.kin.n()
    }

    /// The gravity wrench `[f; m]` \[N, N m\] at `pose`.
    pub fn gravity_wrench(&self, pose: &Pose) -> Twist {
        self.platform.gravity_wrench(pose, self.gravity_m_per_s2)
    }
}

/// The angle between two orientations \[rad\], in `[0, pi]`.
pub fn angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    a.angle_to(b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Route;
    use proptest::prelude::*;

    /// IPAnema 1 as the issue specifies it: anchors at `(+-2, +-1.5, 2)` and
    /// `(+-2, +-1.5, 0)`, order `(-,+), (+,+), (+,-), (-,-)`, top first;
    /// attachments `(+-0.06, +-0.06, 0)` in the same order.
    pub(crate) fn ipanema1() -> Geometry {
        let corners = [(-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)];
        let mut routes = Vec::new();
        for z in [2.0, 0.0] {
            for &(sx, sy) in &corners {
                routes.push(Route {
                    anchor_m: Vector3::new(2.0 * sx, 1.5 * sy, z),
                    ring_end_m: None,
                    attachment_m: Vector3::new(0.06 * sx, 0.06 * sy, 0.0),
                });
            }
        }
        Geometry::general(
            routes,
            Vector3::new(-2.0, -1.5, 0.0),
            Vector3::new(2.0, 1.5, 2.0),
            DOF_3R3T,
        )
        .unwrap()
    }

    #[test]
    fn ipanema1_lengths_at_centre_match_hand_derivation() {
        // At (0, 0, 1), identity: cable 1 runs from P = (-0.06, 0.06, 1) to
        // a = (-2, 1.5, 2): d = (1.94, -1.44, -1), so
        // rho = sqrt(1.94^2 + 1.44^2 + 1^2) = sqrt(6.8372). Every other
        // cable is a mirror image of it.
        let g = ipanema1();
        let rho = rho(&g, &Pose::at(Vector3::new(0.0, 0.0, 1.0)));
        let hand = (1.94f64 * 1.94 + 1.44 * 1.44 + 1.0).sqrt();
        assert!((hand - 2.614_804_008).abs() < 1e-9);
        for (i, l) in rho.iter().enumerate() {
            assert!((l - hand).abs() < 1e-14, "cable {}: {l} vs {hand}", i + 1);
        }
    }

    #[test]
    fn structure_matrix_row_points_to_the_anchor() {
        let g = ipanema1();
        let pose = Pose::at(Vector3::new(0.0, 0.0, 1.0));
        let at = structure_matrix(&g, &pose);
        // Cable 1: u = (-1.94, 1.44, 1)/rho, moment b x u with b = (-0.06, 0.06, 0).
        let u = Vector3::new(-1.94, 1.44, 1.0) / (1.94f64 * 1.94 + 1.44 * 1.44 + 1.0).sqrt();
        let m = Vector3::new(-0.06, 0.06, 0.0).cross(&u);
        for c in 0..3 {
            assert!((at[(0, c)] - u[c]).abs() < 1e-15);
            assert!((at[(0, c + 3)] - m[c]).abs() < 1e-15);
        }
        assert!(
            conditioning(&at) > 1e-3,
            "ipanema1 is regular at the centre"
        );
    }

    #[test]
    fn angles_round_trip_and_order() {
        let q = rotation_from_angles([0.3, -0.2, 0.5]);
        let r = q.to_rotation_matrix().into_inner();
        // R = Rx Ry Rz: R_02 = sin b.
        assert!((r[(0, 2)] - (-0.2f64).sin()).abs() < 1e-15);
        let back = angles_from_rotation(&r);
        for (x, y) in back.iter().zip([0.3, -0.2, 0.5]) {
            assert!((x - y).abs() < 1e-14);
        }
    }

    #[test]
    fn nan_angle_and_quaternion_are_errors() {
        let p = Vector3::new(0.0, 0.0, 1.0);
        let e = Pose::from_angles(p, [0.0, f64::NAN, 0.0]).unwrap_err();
        assert!(e.to_string().contains("orientation angle b"), "{e}");
        let e = Pose::from_quaternion(p, [1.0, f64::NAN, 0.0, 0.0]).unwrap_err();
        assert!(e.to_string().contains("quaternion x"), "{e}");
        assert!(Pose::from_quaternion(p, [0.0; 4]).is_err());
    }

    #[test]
    fn inertia_is_checked() {
        let c = Vector3::zeros();
        let bad = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -0.1));
        let e = Platform::new(1.0, bad, c).unwrap_err();
        assert!(e.to_string().contains("positive definite"), "{e}");
        let mut asym = Matrix3::identity();
        asym[(0, 1)] = 0.1;
        assert!(matches!(
            Platform::new(1.0, asym, c),
            Err(PlatformError::InertiaNotSymmetric { .. })
        ));
        assert!(Platform::new(0.0, Matrix3::identity(), c).is_err());
    }

    #[test]
    fn gravity_wrench_of_offset_com() {
        let p = Platform::new(2.0, Matrix3::identity(), Vector3::new(0.1, 0.0, 0.0)).unwrap();
        let w = p.gravity_wrench(&Pose::at(Vector3::zeros()), 10.0);
        // f = (0, 0, -20) N at (0.1, 0, 0): m = (0.1, 0, 0) x (0, 0, -20) = (0, 2, 0).
        assert_eq!(w, Twist::new(0.0, 0.0, -20.0, 0.0, 2.0, 0.0));
    }

    fn pose_strategy() -> impl Strategy<Value = (Pose, Twist, Twist)> {
        (
            (-1.0..1.0f64, -0.8..0.8f64, 0.4..1.6f64),
            (-0.5..0.5f64, -0.5..0.5f64, -0.5..0.5f64),
            prop::array::uniform6(-1.0..1.0f64),
            prop::array::uniform6(-1.0..1.0f64),
        )
            .prop_map(|((x, y, z), (a, b, c), v, acc)| {
                (
                    Pose::from_angles(Vector3::new(x, y, z), [a, b, c]).unwrap(),
                    Twist::from_row_slice(&v),
                    Twist::from_row_slice(&acc),
                )
            })
    }

    /// The pose along the motion with twist `v` and acceleration `acc`
    /// after time `t`, to second order: `r + v t + vdot t^2/2`, and the
    /// orientation `exp(omega t + omegadot t^2/2) R`. Its first and second
    /// derivatives at `t = 0` are `(v, omega)` and `(vdot, omegadot)` in the
    /// world frame (the orientation's second derivative also has
    /// `omega x omega = 0` only, so it is exact to second order).
    fn along(pose: &Pose, v: &Twist, acc: &Twist, t: f64) -> Pose {
        pose.step(&(v * t + acc * (0.5 * t * t)))
    }

    proptest! {
        #[test]
        fn lengths_jacobian_rhoddot_match_central_differences((pose, v, acc) in pose_strategy()) {
            let g = ipanema1();
            let h = 1e-4;
            // A: d rho along each twist coordinate.
            let a = jacobian(&g, &pose);
            for c in 0..DOF_3R3T {
                let mut e = Twist::zeros();
                e[c] = h;
                let fd = (rho(&g, &pose.step(&e)) - rho(&g, &pose.step(&-e))) / (2.0 * h);
                for i in 0..g.n() {
                    prop_assert!((fd[i] - a[(i, c)]).abs() < 1e-7, "A[{i},{c}] {} vs {}", a[(i, c)], fd[i]);
                }
            }
            // rhodot = A xdot and rhoddot along a curve through the pose.
            let r0 = rho(&g, &pose);
            let rp = rho(&g, &along(&pose, &v, &acc, h));
            let rm = rho(&g, &along(&pose, &v, &acc, -h));
            let rd_fd = (&rp - &rm) / (2.0 * h);
            let rdd_fd = (&rp - 2.0 * &r0 + &rm) / (h * h);
            let rd = &a * v;
            let rdd = rhoddot(&g, &pose, &v, &acc);
            for i in 0..g.n() {
                prop_assert!((rd[i] - rd_fd[i]).abs() < 1e-7, "rhodot {i}");
                prop_assert!((rdd[i] - rdd_fd[i]).abs() < 1e-5, "rhoddot {i}: {} vs {}", rdd[i], rdd_fd[i]);
            }
        }

        #[test]
        fn fk_inverts_ik((pose, v, _) in pose_strategy()) {
            let g = ipanema1();
            let target = rho(&g, &pose);
            // Start from a guess 5 cm and ~3 degrees off.
            let guess = pose.step(&(v * 0.05));
            let (found, residual) = fk_lengths(&g, &target, &guess).unwrap();
            prop_assert!(residual < 1e-12, "residual {residual}");
            prop_assert!((found.position_m - pose.position_m).amax() < 1e-10);
            prop_assert!(angle_between(&found.orientation, &pose.orientation) < 1e-10);
        }
    }
}
