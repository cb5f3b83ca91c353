//! The task space of a robot: the one place that knows the motion pattern.
//!
//! The closed loop ([`crate::sim`]) is one loop for every robot, generic
//! over a [`TaskSpace`] of dimension `K`: a point mass ([`PointMass`], `3T`,
//! `K = 3`) or a rigid body ([`RigidBody`], `3R3T`, `K = 6`). Everything
//! else (winches, drives, tensions, controllers, integrators, observers) is
//! shared. `model.md` sections 8, 9 and 13.
//!
//! The state of the body in the ODE is `[position-level; velocity-level]`:
//! `[p; pdot]` (3 + 3) for a point mass, `[r; q; v; omega]` (3 + 4 + 3 + 3)
//! for a rigid body, with `q = (w, x, y, z)` a quaternion that is read
//! normalised (the physics never sees its norm, and `qdot = [0, omega] q / 2`
//! keeps the norm in exact arithmetic), and the twist in the world frame.

use crate::geometry::{CableJacobian, CableVector, Geometry, DOF_3T};
use crate::kinematics::Kinematics;
use crate::platform::{self, Platform, Pose, DOF_3R3T};
use crate::tension::{Solved, TensionSolver};
use crate::winch::WinchState;
use nalgebra::{Matrix3, Quaternion, SMatrix, SVector, UnitQuaternion, Vector3};

/// The reference orientation at one instant (world frame): `R_ref`, its
/// angular velocity `omega_ref` \[rad/s\] and acceleration `omegadot_ref`
/// \[rad/s^2\]. The identity at rest for a point mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationReference {
    /// `R_ref` as a unit quaternion.
    pub q: UnitQuaternion<f64>,
    /// `omega_ref` \[rad/s\].
    pub omega: Vector3<f64>,
    /// `omegadot_ref` \[rad/s^2\].
    pub omegadot: Vector3<f64>,
}

impl OrientationReference {
    /// The identity orientation at rest.
    pub fn identity() -> Self {
        Self {
            q: UnitQuaternion::identity(),
            omega: Vector3::zeros(),
            omegadot: Vector3::zeros(),
        }
    }
}

/// The reference orientation of a 6-DOF platform along the path
/// (`model.md` section 13): constant, or a slerp from a start to an end
/// orientation with the path's own time scaling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OrientationProfile {
    /// `R_ref = R0` throughout.
    Constant(UnitQuaternion<f64>),
    /// `R_ref(s) = exp(s phi n) R0` with the path fraction `s` in `[0, 1]`:
    /// a rotation about the fixed world axis `n` by `phi` \[rad\] in all.
    /// Then `omega_ref = n phi sdot`, `omegadot_ref = n phi sddot`, exactly.
    Slerp {
        /// `R0`.
        start: UnitQuaternion<f64>,
        /// The unit axis `n` (world frame).
        axis: Vector3<f64>,
        /// The angle `phi` \[rad\], in `[0, pi]`.
        angle_rad: f64,
    },
}

impl OrientationProfile {
    /// The slerp from `start` to `end` (the shorter way round).
    pub fn slerp(start: UnitQuaternion<f64>, end: UnitQuaternion<f64>) -> Self {
        let rel = end * start.inverse();
        match rel.axis_angle() {
            Some((axis, angle)) if angle > 0.0 => OrientationProfile::Slerp {
                start,
                axis: axis.into_inner(),
                angle_rad: angle,
            },
            _ => OrientationProfile::Constant(start),
        }
    }

    /// The start orientation.
    pub fn start(&self) -> UnitQuaternion<f64> {
        match self {
            OrientationProfile::Constant(q) => *q,
            OrientationProfile::Slerp { start, .. } => *start,
        }
    }

    /// The reference at the path fraction `s` with its rates `sdot` \[1/s\]
    /// and `sddot` \[1/s^2\].
    pub fn eval(&self, s: f64, sdot: f64, sddot: f64) -> OrientationReference {
        match *self {
            OrientationProfile::Constant(q) => OrientationReference {
                q,
                omega: Vector3::zeros(),
                omegadot: Vector3::zeros(),
            },
            OrientationProfile::Slerp {
                start,
                axis,
                angle_rad,
            } => OrientationReference {
                q: UnitQuaternion::from_scaled_axis(axis * (angle_rad * s)) * start,
                omega: axis * (angle_rad * sdot),
                omegadot: axis * (angle_rad * sddot),
            },
        }
    }
}

/// The rotation vector `log(R_ref R^T)` \[rad\] (angle times axis, world
/// frame): the orientation error of `model.md` section 13, valid up to `pi`.
pub fn orientation_error(q_ref: &UnitQuaternion<f64>, q: &UnitQuaternion<f64>) -> Vector3<f64> {
    (q_ref * q.inverse()).scaled_axis()
}

/// A motion pattern: the task space of dimension `K` and its rigid body.
///
/// Implemented by [`PointMass`] (`K = 3`) and [`RigidBody`] (`K = 6`); the
/// closed loop, the reference solver and the controllers call these and
/// nothing else that depends on the pattern.
pub trait TaskSpace<const K: usize>: Send + Sync {
    /// Position-level entries of the state (3: `p`; 7: `r`, `q`).
    const NPOS: usize;

    /// The pose and the twist of the state `y = [position-level; twist]`.
    fn read(y: &[f64]) -> (Pose, SVector<f64, K>);

    /// Write `pose` into the position-level entries `y[..NPOS]`.
    fn write_pose(pose: &Pose, y: &mut [f64]);

    /// The position-level derivative of the state `y` into `out[..NPOS]`:
    /// `pdot`, or `(v, [0, omega] q / 2)`.
    fn pose_rate(y: &[f64], out: &mut [f64]);

    /// `rho(x)`, `A(x)` (`n x K`) and `(Adot xdot)` at `pose` with twist
    /// `xdot`, into the buffers.
    fn rho_jacobian_curvature_into(
        geometry: &Geometry,
        pose: &Pose,
        xdot: &SVector<f64, K>,
        rho: &mut CableVector,
        a: &mut CableJacobian<K>,
        adot: &mut CableVector,
    );

    /// `rho(x)` and `A(x)` at `pose`.
    fn rho_jacobian(geometry: &Geometry, pose: &Pose) -> (CableVector, CableJacobian<K>);

    /// [`TaskSpace::rho_jacobian`] into the buffers, the same numbers; the
    /// default copies from it, a point mass allocates nothing.
    fn rho_jacobian_into(
        geometry: &Geometry,
        pose: &Pose,
        rho: &mut CableVector,
        a: &mut CableJacobian<K>,
    ) {
        let (r, j) = Self::rho_jacobian(geometry, pose);
        rho.copy_from(&r);
        a.copy_from(&j);
    }

    /// The mass matrix `M` \[kg, kg m\] and the wrench `w_g - c` \[N, N m\]
    /// (gravity less the velocity terms) at `pose` with twist `xdot`.
    fn mass_and_free_wrench(
        &self,
        pose: &Pose,
        xdot: &SVector<f64, K>,
    ) -> (SMatrix<f64, K, K>, SVector<f64, K>);

    /// The acceleration of the body under the cable wrench `f = -A^T T`
    /// \[N, N m\]: `M xddot = f + w_g - c`.
    fn acceleration(
        &self,
        pose: &Pose,
        xdot: &SVector<f64, K>,
        f: &SVector<f64, K>,
    ) -> Option<SVector<f64, K>>;

    /// The twist and its rate of the reference: `(pdot, pddot)` or
    /// `([pdot; omega], [pddot; omegadot])`.
    fn reference_twist(
        pdot: &Vector3<f64>,
        pddot: &Vector3<f64>,
        o: &OrientationReference,
    ) -> (SVector<f64, K>, SVector<f64, K>);

    /// The linear part `v` of a twist.
    fn linear(x: &SVector<f64, K>) -> Vector3<f64> {
        Vector3::new(x[0], x[1], x[2])
    }

    /// The task-space error `[e_r; e_R]` of `pose` against the reference
    /// pose (`e_R = log(R_ref R^T)` for a rigid body).
    fn pose_error(reference: &Pose, pose: &Pose) -> SVector<f64, K>;

    /// Kinetic energy rate \[W\] `d/dt(E_kin)` from the twist and its rate,
    /// and the potential energy rate \[W\] against gravity.
    fn energy_rates(
        &self,
        pose: &Pose,
        xdot: &SVector<f64, K>,
        xddot: &SVector<f64, K>,
    ) -> (f64, f64);

    /// Forward kinematics: the pose whose free lengths are those of the
    /// winch states `st` (least squares for `n > K`), from `guess`.
    fn fk(kin: &Kinematics, st: &[WinchState], guess: &Pose) -> Option<Pose>;

    /// The pose of a reference: position and orientation.
    fn reference_pose(p: &Vector3<f64>, o: &OrientationReference) -> Pose;
}

/// A point mass (`3T`, `K = 3`): the CPRRM's carrier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMass {
    /// Mass \[kg\].
    pub mass_kg: f64,
    /// Gravity \[m/s^2\] (along `-z`).
    pub gravity_m_per_s2: f64,
}

impl TaskSpace<DOF_3T> for PointMass {
    const NPOS: usize = 3;

    fn read(y: &[f64]) -> (Pose, Vector3<f64>) {
        (
            Pose::at(Vector3::new(y[0], y[1], y[2])),
            Vector3::new(y[3], y[4], y[5]),
        )
    }

    fn write_pose(pose: &Pose, y: &mut [f64]) {
        y[..3].copy_from_slice(pose.position_m.as_slice());
    }

    fn pose_rate(y: &[f64], out: &mut [f64]) {
        out[..3].copy_from_slice(&y[3..6]);
    }

    fn rho_jacobian_curvature_into(
        geometry: &Geometry,
        pose: &Pose,
        xdot: &Vector3<f64>,
        rho: &mut CableVector,
        a: &mut CableJacobian<DOF_3T>,
        adot: &mut CableVector,
    ) {
        geometry.rho_jacobian_curvature_into(&pose.position_m, xdot, rho, a, adot);
    }

    fn rho_jacobian(geometry: &Geometry, pose: &Pose) -> (CableVector, CableJacobian<DOF_3T>) {
        geometry.rho_jacobian(&pose.position_m)
    }

    fn rho_jacobian_into(
        geometry: &Geometry,
        pose: &Pose,
        rho: &mut CableVector,
        a: &mut CableJacobian<DOF_3T>,
    ) {
        geometry.rho_jacobian_into(&pose.position_m, rho, a);
    }

    fn mass_and_free_wrench(
        &self,
        _pose: &Pose,
        _xdot: &Vector3<f64>,
    ) -> (Matrix3<f64>, Vector3<f64>) {
        (
            Matrix3::identity() * self.mass_kg,
            -Vector3::new(0.0, 0.0, self.mass_kg * self.gravity_m_per_s2),
        )
    }

    fn acceleration(
        &self,
        _pose: &Pose,
        _xdot: &Vector3<f64>,
        f: &Vector3<f64>,
    ) -> Option<Vector3<f64>> {
        // The same operations as the CPRRM's elastic plant always did:
        // `-(A^T T)/m - g e_z`.
        Some(f / self.mass_kg - Vector3::new(0.0, 0.0, self.gravity_m_per_s2))
    }

    fn reference_twist(
        pdot: &Vector3<f64>,
        pddot: &Vector3<f64>,
        _o: &OrientationReference,
    ) -> (Vector3<f64>, Vector3<f64>) {
        (*pdot, *pddot)
    }

    fn pose_error(reference: &Pose, pose: &Pose) -> Vector3<f64> {
        reference.position_m - pose.position_m
    }

    fn energy_rates(&self, _pose: &Pose, xdot: &Vector3<f64>, xddot: &Vector3<f64>) -> (f64, f64) {
        (
            self.mass_kg * xdot.dot(xddot),
            self.mass_kg * self.gravity_m_per_s2 * xdot.z,
        )
    }

    fn fk(kin: &Kinematics, st: &[WinchState], guess: &Pose) -> Option<Pose> {
        kin.fk_states(st, &guess.position_m).ok().map(Pose::at)
    }

    fn reference_pose(p: &Vector3<f64>, _o: &OrientationReference) -> Pose {
        Pose::at(*p)
    }
}

/// A rigid body (`3R3T`, `K = 6`): a 6-DOF platform.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBody {
    /// Mass, inertia and centre of mass.
    pub platform: Platform,
    /// Gravity \[m/s^2\] (along `-z`).
    pub gravity_m_per_s2: f64,
}

fn skew(s: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -s.z, s.y, s.z, 0.0, -s.x, -s.y, s.x, 0.0)
}

fn twist(v: &Vector3<f64>, w: &Vector3<f64>) -> SVector<f64, DOF_3R3T> {
    SVector::<f64, DOF_3R3T>::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

fn split(x: &SVector<f64, DOF_3R3T>) -> (Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(x[0], x[1], x[2]),
        Vector3::new(x[3], x[4], x[5]),
    )
}

impl RigidBody {
    /// The centre-of-mass offset `s = R c` \[m\] and the world inertia
    /// about the centre of mass `I_w = R I_body R^T` \[kg m^2\].
    fn offset_inertia(&self, pose: &Pose) -> (Vector3<f64>, Matrix3<f64>) {
        let r = pose.rotation();
        (
            r * self.platform.com_m(),
            r * self.platform.inertia_kg_m2() * r.transpose(),
        )
    }

    /// `M` and `c` about the reference point (Newton-Euler):
    ///
    /// ```text
    /// M = [ m I3      -m [s]x ]     c = [ m omega x (omega x s) ]
    ///     [ m [s]x     I_O    ]         [ omega x (I_O omega)   ]
    /// ```
    ///
    /// with `I_O = I_w + m (|s|^2 I3 - s s^T)`.
    pub fn mass_matrix_bias(
        &self,
        pose: &Pose,
        xdot: &SVector<f64, DOF_3R3T>,
    ) -> (SMatrix<f64, DOF_3R3T, DOF_3R3T>, SVector<f64, DOF_3R3T>) {
        let m = self.platform.mass_kg();
        let (s, i_w) = self.offset_inertia(pose);
        let i_o = i_w + m * (Matrix3::identity() * s.norm_squared() - s * s.transpose());
        let sx = skew(&s);
        let mut mm = SMatrix::<f64, DOF_3R3T, DOF_3R3T>::zeros();
        mm.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * m));
        mm.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-m * sx));
        mm.fixed_view_mut::<3, 3>(3, 0).copy_from(&(m * sx));
        mm.fixed_view_mut::<3, 3>(3, 3).copy_from(&i_o);
        let (_, w) = split(xdot);
        (
            mm,
            twist(&(m * w.cross(&w.cross(&s))), &w.cross(&(i_o * w))),
        )
    }

    /// Kinetic energy \[J\]: `m |v_c|^2 / 2 + omega . I_w omega / 2`.
    pub fn kinetic_energy(&self, pose: &Pose, xdot: &SVector<f64, DOF_3R3T>) -> f64 {
        let m = self.platform.mass_kg();
        let (s, i_w) = self.offset_inertia(pose);
        let (v, w) = split(xdot);
        let vc = v + w.cross(&s);
        0.5 * m * vc.norm_squared() + 0.5 * w.dot(&(i_w * w))
    }

    /// Angular momentum about the world origin \[kg m^2/s\].
    pub fn angular_momentum(&self, pose: &Pose, xdot: &SVector<f64, DOF_3R3T>) -> Vector3<f64> {
        let m = self.platform.mass_kg();
        let (s, i_w) = self.offset_inertia(pose);
        let (v, w) = split(xdot);
        let rc = pose.position_m + s;
        m * rc.cross(&(v + w.cross(&s))) + i_w * w
    }
}

impl TaskSpace<DOF_3R3T> for RigidBody {
    const NPOS: usize = 7;

    fn read(y: &[f64]) -> (Pose, SVector<f64, DOF_3R3T>) {
        let q = Quaternion::new(y[3], y[4], y[5], y[6]);
        (
            Pose::new(
                Vector3::new(y[0], y[1], y[2]),
                UnitQuaternion::from_quaternion(q),
            ),
            SVector::<f64, DOF_3R3T>::from_column_slice(&y[7..13]),
        )
    }

    fn write_pose(pose: &Pose, y: &mut [f64]) {
        y[..3].copy_from_slice(pose.position_m.as_slice());
        let q = pose.orientation.quaternion();
        y[3..7].copy_from_slice(&[q.w, q.i, q.j, q.k]);
    }

    fn pose_rate(y: &[f64], out: &mut [f64]) {
        out[..3].copy_from_slice(&y[7..10]);
        let q = Quaternion::new(y[3], y[4], y[5], y[6]);
        let qhat = q / q.norm();
        let qd = Quaternion::new(0.0, y[10], y[11], y[12]) * qhat * 0.5;
        out[3..7].copy_from_slice(&[qd.w, qd.i, qd.j, qd.k]);
    }

    fn rho_jacobian_curvature_into(
        geometry: &Geometry,
        pose: &Pose,
        xdot: &SVector<f64, DOF_3R3T>,
        rho: &mut CableVector,
        a: &mut CableJacobian<DOF_3R3T>,
        adot: &mut CableVector,
    ) {
        let n = geometry.n();
        if rho.len() != n || a.nrows() != n || adot.len() != n {
            *rho = CableVector::zeros(n);
            *a = CableJacobian::<DOF_3R3T>::zeros(n);
            *adot = CableVector::zeros(n);
        }
        platform::rho_jacobian_curvature_into(geometry, pose, xdot, rho, a, adot);
    }

    fn rho_jacobian_into(
        geometry: &Geometry,
        pose: &Pose,
        rho: &mut CableVector,
        a: &mut CableJacobian<DOF_3R3T>,
    ) {
        let n = geometry.n();
        if rho.len() != n || a.nrows() != n {
            *rho = CableVector::zeros(n);
            *a = CableJacobian::<DOF_3R3T>::zeros(n);
        }
        platform::rho_jacobian_into(geometry, pose, rho, a);
    }

    fn rho_jacobian(geometry: &Geometry, pose: &Pose) -> (CableVector, CableJacobian<DOF_3R3T>) {
        platform::rho_jacobian(geometry, pose)
    }

    fn mass_and_free_wrench(
        &self,
        pose: &Pose,
        xdot: &SVector<f64, DOF_3R3T>,
    ) -> (SMatrix<f64, DOF_3R3T, DOF_3R3T>, SVector<f64, DOF_3R3T>) {
        let (mm, c) = self.mass_matrix_bias(pose, xdot);
        (
            mm,
            self.platform.gravity_wrench(pose, self.gravity_m_per_s2) - c,
        )
    }

    fn acceleration(
        &self,
        pose: &Pose,
        xdot: &SVector<f64, DOF_3R3T>,
        f: &SVector<f64, DOF_3R3T>,
    ) -> Option<SVector<f64, DOF_3R3T>> {
        let (mm, free) = self.mass_and_free_wrench(pose, xdot);
        mm.cholesky().map(|ch| ch.solve(&(f + free)))
    }

    fn reference_twist(
        pdot: &Vector3<f64>,
        pddot: &Vector3<f64>,
        o: &OrientationReference,
    ) -> (SVector<f64, DOF_3R3T>, SVector<f64, DOF_3R3T>) {
        (twist(pdot, &o.omega), twist(pddot, &o.omegadot))
    }

    fn pose_error(reference: &Pose, pose: &Pose) -> SVector<f64, DOF_3R3T> {
        twist(
            &(reference.position_m - pose.position_m),
            &orientation_error(&reference.orientation, &pose.orientation),
        )
    }

    fn energy_rates(
        &self,
        pose: &Pose,
        xdot: &SVector<f64, DOF_3R3T>,
        xddot: &SVector<f64, DOF_3R3T>,
    ) -> (f64, f64) {
        let m = self.platform.mass_kg();
        let (s, i_w) = self.offset_inertia(pose);
        let (v, w) = split(xdot);
        let (vd, wd) = split(xddot);
        let vc = v + w.cross(&s);
        let ac = vd + wd.cross(&s) + w.cross(&w.cross(&s));
        let kinetic = m * vc.dot(&ac) + w.dot(&(i_w * wd));
        let gravity = -self
            .platform
            .gravity_wrench(pose, self.gravity_m_per_s2)
            .dot(xdot);
        (kinetic, gravity)
    }

    fn fk(kin: &Kinematics, st: &[WinchState], guess: &Pose) -> Option<Pose> {
        let target = CableVector::from_fn(kin.n(), |i, _| {
            kin.lengths[i] - st[i].taken_up(kin.accounting)
        });
        platform::fk_lengths(&kin.geometry, &target, guess)
            .ok()
            .map(|(pose, _)| pose)
    }

    fn reference_pose(p: &Vector3<f64>, o: &OrientationReference) -> Pose {
        Pose::new(*p, o.q)
    }
}

/// The tension distribution of the wrench that the body needs to follow
/// a reference (position `p`, velocity `pdot`, acceleration `pddot`,
/// orientation `o`): `W = M xddot_ref + c - w_g` at the reference pose,
/// shared out by `method` within `limits` (`-A^T T = W`). The one inverse
/// dynamics of the reference, for the feedforward, the reference check and
/// the analyses; [`ReferenceDistribution`] is the same with its buffers
/// kept. [`Method::Optimal`](crate::tension::Method::Optimal)'s nearest QP
/// is solved by [`TensionSolver`]'s active-set method.
///
/// # Errors
/// The tension distribution's (a singular `A`, an infeasible QP, ...).
pub fn reference_distribution<S: TaskSpace<K>, const K: usize>(
    body: &S,
    geometry: &Geometry,
    r: &crate::trajectory::Reference,
    o: &OrientationReference,
    limits: &crate::tension::TensionLimits,
    method: &crate::tension::Method,
) -> Result<crate::tension::Distribution, crate::tension::TensionError> {
    let mut d = ReferenceDistribution::<K>::new();
    let s = d.solve(body, geometry, r, o, limits, method, None)?;
    Ok(crate::tension::Distribution {
        tensions: CableVector::from_column_slice(d.tensions()),
        feasible: s.feasible,
        margin_n: s.margin_n,
        residual: s.residual,
        method: method.clone(),
    })
}

/// [`reference_distribution`] with its buffers (`rho`, `A`, the tension
/// solver and its warm start) kept from one call to the next: once they
/// have the robot's size, a call allocates nothing (for the nearest QP and
/// a body whose [`TaskSpace::rho_jacobian_into`] does not).
#[derive(Debug, Clone)]
pub struct ReferenceDistribution<const K: usize> {
    rho: CableVector,
    a: CableJacobian<K>,
    solver: TensionSolver,
}

impl<const K: usize> Default for ReferenceDistribution<K> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const K: usize> ReferenceDistribution<K> {
    /// Empty buffers; they grow to the robot's size on first use.
    pub fn new() -> Self {
        Self {
            rho: CableVector::zeros(0),
            a: CableJacobian::<K>::zeros(0),
            solver: TensionSolver::new(),
        }
    }

    /// The distribution of [`reference_distribution`], its tensions in
    /// [`ReferenceDistribution::tensions`]. `known_a`: `A` at the reference
    /// pose in `geometry` (column-major, `n x K`) when the caller has it
    /// already; `None` computes it.
    ///
    /// # Errors
    /// As [`reference_distribution`].
    // The inputs of `reference_distribution` and the caller's `A`.
    #[allow(clippy::too_many_arguments)]
    pub fn solve<S: TaskSpace<K>>(
        &mut self,
        body: &S,
        geometry: &Geometry,
        r: &crate::trajectory::Reference,
        o: &OrientationReference,
        limits: &crate::tension::TensionLimits,
        method: &crate::tension::Method,
        known_a: Option<&[f64]>,
    ) -> Result<Solved, crate::tension::TensionError> {
        let pose = S::reference_pose(&r.p, o);
        let (xdot, xddot) = S::reference_twist(&r.pdot, &r.pddot, o);
        let n = geometry.n();
        if self.a.nrows() != n {
            self.rho = CableVector::zeros(n);
            self.a = CableJacobian::<K>::zeros(n);
        }
        match known_a.filter(|a| a.len() == n * K) {
            // The same numbers, computed by the caller at this pose.
            Some(a) => self.a.as_mut_slice().copy_from_slice(a),
            None => S::rho_jacobian_into(geometry, &pose, &mut self.rho, &mut self.a),
        }
        let (mm, free) = body.mass_and_free_wrench(&pose, &xdot);
        self.solver
            .distribute(&self.a, &(mm * xddot - free), limits, method)
    }

    /// The tensions \[N\] of the last successful
    /// [`ReferenceDistribution::solve`].
    pub fn tensions(&self) -> &[f64] {
        self.solver.tensions()
    }

    /// `A` at the reference pose of the last solve.
    pub fn jacobian(&self) -> &CableJacobian<K> {
        &self.a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slerp_rates_are_the_derivatives_of_the_orientation() {
        let q0 = platform::rotation_from_angles([0.1, -0.2, 0.3]);
        let q1 = platform::rotation_from_angles([-0.2, 0.1, 0.7]);
        let prof = OrientationProfile::slerp(q0, q1);
        assert!((prof.eval(1.0, 0.0, 0.0).q.angle_to(&q1)) < 1e-12);
        assert!((prof.eval(0.0, 0.0, 0.0).q.angle_to(&q0)) < 1e-15);
        // s(t) = t^2 / 2: sdot = t, sddot = 1.
        let at = |t: f64| prof.eval(0.5 * t * t, t, 1.0);
        let (t, h) = (0.6, 1e-6);
        let r = at(t);
        // omega from the finite difference of R: (R(t+h) R(t-h)^T) ~ exp(2 h omega).
        let w_fd = (at(t + h).q * at(t - h).q.inverse()).scaled_axis() / (2.0 * h);
        assert!(
            (w_fd - r.omega).norm() < 1e-7 * r.omega.norm(),
            "{w_fd} vs {}",
            r.omega
        );
        let wd_fd = (at(t + h).omega - at(t - h).omega) / (2.0 * h);
        assert!(
            (wd_fd - r.omegadot).norm() < 1e-7,
            "{wd_fd} vs {}",
            r.omegadot
        );
    }

    #[test]
    fn orientation_error_is_the_rotation_vector() {
        let q = platform::rotation_from_angles([0.2, 0.1, -0.4]);
        let d = Vector3::new(0.3, -2.0, 1.1);
        let q_ref = UnitQuaternion::from_scaled_axis(d) * q;
        assert!((orientation_error(&q_ref, &q) - d).norm() < 1e-12);
    }

    /// A free rigid body (no cables, no gravity) as an ODE of the task
    /// space's state `[r; q; v; omega]`.
    struct FreeBody(RigidBody);

    impl crate::integrate::HybridSystem for FreeBody {
        type Error = std::convert::Infallible;
        fn dim(&self) -> usize {
            13
        }
        fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) -> Result<(), Self::Error> {
            let (pose, xdot) = RigidBody::read(y);
            RigidBody::pose_rate(y, &mut d[..7]);
            let a = self
                .0
                .acceleration(&pose, &xdot, &SVector::zeros())
                .expect("M is positive definite");
            d[7..13].copy_from_slice(a.as_slice());
            Ok(())
        }
    }

    #[test]
    fn free_motion_conserves_energy_and_angular_momentum() {
        // An asymmetric inertia and an offset centre of mass, tumbling: the
        // task space's M and c, the quaternion rate and the integrator.
        let inertia = Matrix3::new(0.04, 0.003, -0.002, 0.003, 0.05, 0.001, -0.002, 0.001, 0.07);
        let platform = Platform::new(25.0, inertia, Vector3::new(0.01, -0.02, 0.015)).unwrap();
        let body = RigidBody {
            platform,
            gravity_m_per_s2: 0.0,
        };
        let pose0 = Pose::new(
            Vector3::new(0.1, 0.2, 1.0),
            platform::rotation_from_angles([0.2, -0.1, 0.3]),
        );
        let x0 = SVector::<f64, 6>::new(0.1, -0.05, 0.02, 1.5, -2.0, 3.0);
        let mut y0 = vec![0.0; 13];
        RigidBody::write_pose(&pose0, &mut y0);
        y0[7..13].copy_from_slice(x0.as_slice());
        let e0 = body.kinetic_energy(&pose0, &x0);
        let l0 = body.angular_momentum(&pose0, &x0);
        let mut sys = FreeBody(body.clone());
        let method = crate::integrate::Method::Rk4 { h: 1e-3 };
        let (y, _, _) =
            crate::integrate::integrate(&mut sys, &method, 0.0, &y0, 2.0, 0.5, |_, _, _| {
                Ok(crate::integrate::EventAction::Continue)
            })
            .unwrap();
        let (pose, x) = RigidBody::read(&y);
        let e = body.kinetic_energy(&pose, &x);
        let l = body.angular_momentum(&pose, &x);
        assert!(((e - e0) / e0).abs() < 1e-9, "energy {e0} -> {e}");
        assert!((l - l0).norm() / l0.norm() < 1e-9, "momentum {l0} -> {l}");
        let qn = (0..4).map(|k| y[3 + k] * y[3 + k]).sum::<f64>().sqrt();
        assert!((qn - 1.0).abs() < 1e-9, "|q| = {qn}");
        // Not moot: the body turned by more than a radian.
        assert!(pose.orientation.angle_to(&pose0.orientation) > 1.0);
    }

    #[test]
    fn quaternion_rate_keeps_the_norm() {
        let pose = Pose::new(
            Vector3::new(1.0, 2.0, 3.0),
            platform::rotation_from_angles([0.4, -0.3, 0.2]),
        );
        let mut y = [0.0; 13];
        RigidBody::write_pose(&pose, &mut y);
        y[7..13].copy_from_slice(&[0.1, 0.2, 0.3, 1.5, -0.7, 2.0]);
        let mut out = [0.0; 7];
        RigidBody::pose_rate(&y, &mut out);
        let q_dot_q: f64 = (0..4).map(|k| y[3 + k] * out[3 + k]).sum();
        assert!(q_dot_q.abs() < 1e-15, "d|q|^2/dt = {q_dot_q}");
        let (back, tw) = RigidBody::read(&y);
        assert!(back.orientation.angle_to(&pose.orientation) < 1e-15);
        assert_eq!(tw[3], 1.5);
    }
}
