//! Newton-Euler dynamics of a 6-DOF platform (`model.md` section 9): the
//! rigid body alone and with rigid cables in carrier coordinates, any
//! `n >= 6`, each cable with its own drum and drive.
//!
//! About the reference point `r`, with the centre of mass at `s = R c`
//! (world frame), the twist `xdot = [v; omega]` and `xddot = [vdot; omegadot]`:
//!
//! ```text
//! M = [ m I3      -m [s]x ]     c = [ m omega x (omega x s) ]
//!     [ m [s]x     I_O    ]         [ omega x (I_O omega)   ]
//! ```
//!
//! with `I_O = R I_body R^T + m (|s|^2 I3 - s s^T)`; the equation of motion is
//! `M xddot + c = -A^T T + w_g`, `w_g` the gravity wrench
//! ([`crate::platform::Platform::gravity_wrench`]). For `s = 0` this is
//! `M = diag(m I3, I_w)`, `c = [0; omega x I_w omega]`, as in `model.md`.
//!
//! With rigid cables the winch side is that of the point mass: per cable
//! `rho_i + ell_i(theta_i) = L_i`, `thetadot = -D^-1 A xdot`,
//! `thetaddot = -D^-1 (A xddot + Adot xdot + B' thetadot^2)` and the drive
//! `u = G thetaddot + L_v thetadot + S B T`. Putting `T` into the platform
//! equation gives the `6 x 6` symmetric positive definite system
//! ([`PlatformDynamics::rigid`])
//!
//! ```text
//! (M + A^T D^-1 S^-1 G D^-1 A) xddot
//!     = -A^T D^-1 S^-1 (u - L_v thetadot + G D^-1 (Adot xdot + B' thetadot^2)) - c + w_g.
//! ```
//!
//! Elastic cables ([`PlatformDynamics::elastic`]) integrate the winch
//! states with the platform's. What is not here yet: the closed loop
//! (controller, reference, trace) for `3R3T`; `cprrm simulate` refuses such
//! scenarios.

use crate::actuator::DriveCoefficients;
use crate::dynamics::ElasticCable;
use crate::geometry::CableVector;
use crate::platform::{self, PlatformError, PlatformRobot, Pose, Twist};
use nalgebra::{DVector, Matrix3, Quaternion, SMatrix, UnitQuaternion, Vector3};

/// The `6 x 6` mass matrix.
pub type MassMatrix = SMatrix<f64, 6, 6>;

/// The rigid-cable dynamics at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformEval {
    /// Acceleration `[vdot; omegadot]` \[m/s^2, rad/s^2\].
    pub xddot: Twist,
    /// Winch angles \[rad\].
    pub theta: CableVector,
    /// Winch rates `thetadot = -D^-1 A xdot` \[rad/s\].
    pub thetadot: CableVector,
    /// Winch accelerations \[rad/s^2\].
    pub thetaddot: CableVector,
    /// Cable tensions from the drives \[N\] (negative: the rigid model lets
    /// a cable push).
    pub tension: CableVector,
}

/// The dynamics of a [`PlatformRobot`].
#[derive(Debug, Clone)]
pub struct PlatformDynamics {
    /// The robot.
    pub robot: PlatformRobot,
    coeffs: Vec<DriveCoefficients>,
}

fn skew(s: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -s.z, s.y, s.z, 0.0, -s.x, -s.y, s.x, 0.0)
}

fn split(x: &Twist) -> (Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(x[0], x[1], x[2]),
        Vector3::new(x[3], x[4], x[5]),
    )
}

impl PlatformDynamics {
    /// The dynamics of `robot`, with the drive coefficients of eq. (42).
    pub fn new(robot: PlatformRobot) -> Self {
        let coeffs = robot.drives.iter().map(|d| d.coefficients()).collect();
        Self { robot, coeffs }
    }

    /// The centre-of-mass offset `s = R c` \[m\] and the world inertia
    /// `I_w = R I_body R^T` \[kg m^2\] at `pose`.
    fn offset_inertia(&self, pose: &Pose) -> (Vector3<f64>, Matrix3<f64>) {
        let p = &self.robot.platform;
        let r = pose.rotation();
        (r * p.com_m(), r * p.inertia_kg_m2() * r.transpose())
    }

    /// `M` and `c` \[N, N m\] at `pose` with twist `xdot` (see the module
    /// docs).
    pub fn mass_matrix_bias(&self, pose: &Pose, xdot: &Twist) -> (MassMatrix, Twist) {
        let m = self.robot.platform.mass_kg();
        let (s, i_w) = self.offset_inertia(pose);
        let i_o = i_w + m * (Matrix3::identity() * s.norm_squared() - s * s.transpose());
        let sx = skew(&s);
        let mut mm = MassMatrix::zeros();
        mm.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * m));
        mm.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-m * sx));
        mm.fixed_view_mut::<3, 3>(3, 0).copy_from(&(m * sx));
        mm.fixed_view_mut::<3, 3>(3, 3).copy_from(&i_o);
        let (_, w) = split(xdot);
        let cf = m * w.cross(&w.cross(&s));
        let cm = w.cross(&(i_o * w));
        (mm, Twist::new(cf.x, cf.y, cf.z, cm.x, cm.y, cm.z))
    }

    /// The acceleration of the free body under the external wrench `w`
    /// \[N, N m\] about the reference point: `M xddot + c = w` (no cables,
    /// no gravity unless in `w`).
    pub fn free_acceleration(&self, pose: &Pose, xdot: &Twist, w: &Twist) -> Twist {
        let (mm, c) = self.mass_matrix_bias(pose, xdot);
        mm.cholesky()
            .expect("M is positive definite for m > 0 and a positive definite inertia")
            .solve(&(w - c))
    }

    /// Kinetic energy \[J\]: `m |v_c|^2 / 2 + omega . I_w omega / 2`, with the
    /// centre-of-mass velocity `v_c = v + omega x s`.
    pub fn kinetic_energy(&self, pose: &Pose, xdot: &Twist) -> f64 {
        let m = self.robot.platform.mass_kg();
        let (s, i_w) = self.offset_inertia(pose);
        let (v, w) = split(xdot);
        let vc = v + w.cross(&s);
        0.5 * m * vc.norm_squared() + 0.5 * w.dot(&(i_w * w))
    }

    /// Angular momentum about the world origin \[kg m^2/s\]:
    /// `m r_c x v_c + I_w omega`.
    pub fn angular_momentum(&self, pose: &Pose, xdot: &Twist) -> Vector3<f64> {
        let m = self.robot.platform.mass_kg();
        let (s, i_w) = self.offset_inertia(pose);
        let (v, w) = split(xdot);
        let rc = pose.position_m + s;
        m * rc.cross(&(v + w.cross(&s))) + i_w * w
    }

    /// `d/dt` of the kinetic energy \[W\] from the accelerations:
    /// `m v_c . a_c + omega . I_w omegadot`, with
    /// `a_c = vdot + omegadot x s + omega x (omega x s)` (independent of `M`
    /// and `c`, for the power balance).
    pub fn kinetic_power(&self, pose: &Pose, xdot: &Twist, xddot: &Twist) -> f64 {
        let m = self.robot.platform.mass_kg();
        let (s, i_w) = self.offset_inertia(pose);
        let (v, w) = split(xdot);
        let (vd, wd) = split(xddot);
        let vc = v + w.cross(&s);
        let ac = vd + wd.cross(&s) + w.cross(&w.cross(&s));
        m * vc.dot(&ac) + w.dot(&(i_w * wd))
    }

    /// The rigid-cable dynamics in carrier coordinates at `pose`, twist
    /// `xdot`, under the winch voltages `u` \[V\] (one per cable): the
    /// system of the module docs, then the winch motion and the tensions.
    ///
    /// Errors: a pose out of the box or of a drum's range.
    ///
    /// # Panics
    /// If `u` does not have one voltage per cable (programmer error).
    pub fn rigid(
        &self,
        pose: &Pose,
        xdot: &Twist,
        u: &[f64],
    ) -> Result<PlatformEval, PlatformError> {
        let kin = &self.robot.kin;
        let n = kin.n();
        assert_eq!(u.len(), n, "one voltage per cable");
        let acc = kin.accounting;
        let theta = platform::ik(kin, pose)?;
        let st = kin.eval_all(theta.as_slice())?;
        let a = platform::jacobian(&kin.geometry, pose);
        let adx = platform::adot_xdot(&kin.geometry, pose, xdot);
        let axd = &a * xdot;
        let (mut mat, c) = self.mass_matrix_bias(pose, xdot);
        let mut rhs = self.robot.gravity_wrench(pose) - c;
        let mut thetadot = CableVector::zeros(n);
        let mut c_i = CableVector::zeros(n);
        for i in 0..n {
            let b = st[i].b(acc);
            let db = st[i].db(acc);
            thetadot[i] = -axd[i] / b;
            c_i[i] = adx[i] + db * thetadot[i] * thetadot[i];
            let co = &self.coeffs[i];
            // The reflected drive inertia along row i, and the drive's pull.
            let w = co.g_v / (co.s_v * b * b);
            let f = (u[i] - co.l_v * thetadot[i] + co.g_v / b * c_i[i]) / (co.s_v * b);
            for r in 0..6 {
                rhs[r] -= a[(i, r)] * f;
                for col in 0..6 {
                    mat[(r, col)] += a[(i, r)] * w * a[(i, col)];
                }
            }
        }
        let xddot = mat
            .cholesky()
            .expect("M + A^T W A is positive definite")
            .solve(&rhs);
        let axdd = &a * xddot;
        let mut thetaddot = CableVector::zeros(n);
        let mut tension = CableVector::zeros(n);
        for i in 0..n {
            let b = st[i].b(acc);
            let co = &self.coeffs[i];
            thetaddot[i] = -(axdd[i] + c_i[i]) / b;
            tension[i] = (u[i] - co.g_v * thetaddot[i] - co.l_v * thetadot[i]) / (co.s_v * b);
        }
        Ok(PlatformEval {
            xddot,
            theta,
            thetadot,
            thetaddot,
            tension,
        })
    }

    /// The power balance of the drives and the platform at one instant
    /// \[W\]: `sum u_i thetadot_i / S_i - sum L_i thetadot_i^2 / S_i`
    /// (electrical input less the losses, referred to the winch) minus
    /// `d/dt(E_kin + sum G_i thetadot_i^2 / (2 S_i))` minus the power against
    /// gravity `-w_g . xdot`. Zero for the exact dynamics.
    pub fn power_residual(&self, pose: &Pose, xdot: &Twist, u: &[f64], e: &PlatformEval) -> f64 {
        let mut input = 0.0;
        let mut drive_kinetic = 0.0;
        for (i, co) in self.coeffs.iter().enumerate() {
            let thd = e.thetadot[i];
            input += (u[i] - co.l_v * thd) * thd / co.s_v;
            drive_kinetic += co.g_v / co.s_v * thd * e.thetaddot[i];
        }
        let gravity = -self.robot.gravity_wrench(pose).dot(xdot);
        input - drive_kinetic - self.kinetic_power(pose, xdot, &e.xddot) - gravity
    }
}

/// One classical RK4 step of `h` \[s\] of the pose and twist under the
/// acceleration `f(pose, xdot)`; the orientation follows
/// `qdot = [0, omega] q / 2` and is renormalised.
pub fn rk4_step<F>(
    pose: &Pose,
    xdot: &Twist,
    h: f64,
    mut f: F,
) -> Result<(Pose, Twist), PlatformError>
where
    F: FnMut(&Pose, &Twist) -> Result<Twist, PlatformError>,
{
    let none = DVector::zeros(0);
    let (p, x, _) = rk4_step_with(pose, xdot, &none, h, |p, x, _| {
        Ok((f(p, x)?, DVector::zeros(0)))
    })?;
    Ok((p, x))
}

/// [`rk4_step`] with further states `z` (e.g. the winch angles and rates
/// of the elastic plant): `f(pose, xdot, z)` returns `(xddot, zdot)`.
pub fn rk4_step_with<F>(
    pose: &Pose,
    xdot: &Twist,
    z: &DVector<f64>,
    h: f64,
    mut f: F,
) -> Result<(Pose, Twist, DVector<f64>), PlatformError>
where
    F: FnMut(&Pose, &Twist, &DVector<f64>) -> Result<(Twist, DVector<f64>), PlatformError>,
{
    let qdot = |q: &Quaternion<f64>, x: &Twist| Quaternion::new(0.0, x[3], x[4], x[5]) * q * 0.5;
    let lin = |x: &Twist| Vector3::new(x[0], x[1], x[2]);
    let q0 = *pose.orientation.quaternion();
    let r0 = pose.position_m;
    let mk = |r: Vector3<f64>, q: Quaternion<f64>| Pose::new(r, UnitQuaternion::from_quaternion(q));
    // Stage k: state (r, q, x, z), derivatives (dr, dq, dx, dz).
    let (k1x, k1z) = f(pose, xdot, z)?;
    let (k1r, k1q) = (lin(xdot), qdot(&q0, xdot));
    let (x2, q2, z2) = (
        xdot + k1x * (0.5 * h),
        q0 + k1q * (0.5 * h),
        z + &k1z * (0.5 * h),
    );
    let (k2x, k2z) = f(&mk(r0 + k1r * (0.5 * h), q2), &x2, &z2)?;
    let (k2r, k2q) = (lin(&x2), qdot(&q2, &x2));
    let (x3, q3, z3) = (
        xdot + k2x * (0.5 * h),
        q0 + k2q * (0.5 * h),
        z + &k2z * (0.5 * h),
    );
    let (k3x, k3z) = f(&mk(r0 + k2r * (0.5 * h), q3), &x3, &z3)?;
    let (k3r, k3q) = (lin(&x3), qdot(&q3, &x3));
    let (x4, q4, z4) = (xdot + k3x * h, q0 + k3q * h, z + &k3z * h);
    let (k4x, k4z) = f(&mk(r0 + k3r * h, q4), &x4, &z4)?;
    let (k4r, k4q) = (lin(&x4), qdot(&q4, &x4));
    let r = r0 + (k1r + k2r * 2.0 + k3r * 2.0 + k4r) * (h / 6.0);
    let q = q0 + (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0);
    let x = xdot + (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * (h / 6.0);
    let zn = z + (k1z + k2z * 2.0 + k3z * 2.0 + k4z) * (h / 6.0);
    Ok((mk(r, q), x, zn))
}

/// The elastic-cable dynamics at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct ElasticPlatformEval {
    /// Platform acceleration `[vdot; omegadot]`.
    pub xddot: Twist,
    /// Winch accelerations \[rad/s^2\].
    pub thetaddot: CableVector,
    /// Cable tensions \[N\], `>= 0`.
    pub tension: CableVector,
}

impl PlatformDynamics {
    /// Elastic cables, any `n` (`model.md` sections 4 and 9): the stretch
    /// `s_i = rho_i + w_i + lw_i - L0_i` over the unstretched lengths
    /// `unstretched` \[m\], `T_i = max(0, k_i s_i + beta k_i sdot_i)` with
    /// `k_i = EA/L0_i` and `sdot_i = (A xdot)_i + B_i thetadot_i`; the
    /// platform `M xddot + c = -A^T T + w_g` and the drives
    /// `G thetaddot = u - L_v thetadot - S B T`.
    ///
    /// Errors: a winch angle out of its drum's range.
    #[allow(clippy::too_many_arguments)]
    pub fn elastic(
        &self,
        cable: &ElasticCable,
        unstretched: &[f64],
        pose: &Pose,
        xdot: &Twist,
        theta: &[f64],
        thetadot: &[f64],
        u: &[f64],
    ) -> Result<ElasticPlatformEval, PlatformError> {
        let kin = &self.robot.kin;
        let n = kin.n();
        let acc = kin.accounting;
        let st = kin.eval_all(theta)?;
        let (rho, a) = platform::rho_jacobian(&kin.geometry, pose);
        let axd = &a * xdot;
        let mut tension = CableVector::zeros(n);
        let mut thetaddot = CableVector::zeros(n);
        for i in 0..n {
            let l0 = unstretched[i];
            let k = cable.ea_n / l0;
            let b = st[i].b(acc);
            let stretch = rho[i] + st[i].taken_up(acc) - l0;
            let rate = axd[i] + b * thetadot[i];
            tension[i] = (k * stretch + cable.damping_time_s * k * rate).max(0.0);
            let co = &self.coeffs[i];
            thetaddot[i] = (u[i] - co.l_v * thetadot[i] - co.s_v * b * tension[i]) / co.g_v;
        }
        let w = self.robot.gravity_wrench(pose) - a.transpose() * &tension;
        let xddot = self.free_acceleration(pose, xdot, &w);
        Ok(ElasticPlatformEval {
            xddot,
            thetaddot,
            tension,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::platform::Platform;
    use crate::scenario::Scenario;

    fn ipanema1() -> PlatformDynamics {
        PlatformDynamics::new(
            Scenario::preset("ipanema1")
                .unwrap()
                .0
                .platform_robot()
                .unwrap(),
        )
    }

    #[test]
    fn free_motion_conserves_energy_and_angular_momentum() {
        // Cables removed, drives detached, no gravity: a tumbling body with
        // an asymmetric inertia and an offset centre of mass.
        let mut d = ipanema1();
        let inertia = Matrix3::new(0.04, 0.003, -0.002, 0.003, 0.05, 0.001, -0.002, 0.001, 0.07);
        d.robot.platform = Platform::new(25.0, inertia, Vector3::new(0.01, -0.02, 0.015)).unwrap();
        let mut pose = Pose::from_angles(Vector3::new(0.1, 0.2, 1.0), [0.2, -0.1, 0.3]).unwrap();
        let mut x = Twist::new(0.1, -0.05, 0.02, 1.5, -2.0, 3.0);
        let e0 = d.kinetic_energy(&pose, &x);
        let l0 = d.angular_momentum(&pose, &x);
        let h = 1e-3;
        for _ in 0..2000 {
            (pose, x) = rk4_step(&pose, &x, h, |p, xd| {
                Ok(d.free_acceleration(p, xd, &Twist::zeros()))
            })
            .unwrap();
        }
        let e = d.kinetic_energy(&pose, &x);
        let l = d.angular_momentum(&pose, &x);
        assert!(((e - e0) / e0).abs() < 1e-9, "energy {e0} -> {e}");
        assert!((l - l0).norm() / l0.norm() < 1e-9, "momentum {l0} -> {l}");
        // The motion is not trivial: the body turned by more than a radian.
        assert!(
            pose.orientation
                .angle_to(&platform::rotation_from_angles([0.2, -0.1, 0.3]))
                > 1.0
        );
    }

    #[test]
    fn power_balance_closes_with_cables() {
        let mut d = ipanema1();
        d.robot.platform = Platform::new(
            25.0,
            Matrix3::new(0.04, 0.003, 0.0, 0.003, 0.05, 0.0, 0.0, 0.0, 0.07),
            Vector3::new(0.0, 0.01, -0.02),
        )
        .unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..50 {
            let f = k as f64 / 50.0;
            let pose = Pose::from_angles(
                Vector3::new(-0.5 + f, 0.4 - 0.6 * f, 0.8 + 0.4 * f),
                [0.1 * f, -0.05, 0.08 * (1.0 - f)],
            )
            .unwrap();
            let x = Twist::new(0.3 - f, 0.2, -0.1 * f, 0.5 * f, -0.4, 0.3);
            let u: Vec<f64> = (0..8)
                .map(|i| 5.0 + 3.0 * ((i as f64) * 1.3 + f).sin())
                .collect();
            let e = d.rigid(&pose, &x, &u).unwrap();
            let input: f64 = (0..8).map(|i| (u[i] * e.thetadot[i]).abs()).sum();
            worst = worst.max(d.power_residual(&pose, &x, &u, &e).abs() / input);
        }
        assert!(worst < 1e-6, "relative power residual {worst:e}");
        assert!(worst < 1e-10, "in fact to round-off: {worst:e}");
    }

    #[test]
    fn point_mass_is_the_special_case() {
        // camera4 as a 6-DOF platform: attachments at the reference point,
        // a negligible inertia. Open loop, constant voltages: the translation
        // must follow the 3T carrier plant.
        let (sc, _) = Scenario::preset("camera4").unwrap();
        let model = sc.build().unwrap();
        let dy = &model.dynamics;
        let robot = PlatformRobot {
            kin: dy.kin.clone(),
            platform: Platform::new(
                dy.carrier.mass_kg,
                Matrix3::identity() * 1e-9,
                Vector3::zeros(),
            )
            .unwrap(),
            gravity_m_per_s2: dy.carrier.gravity_m_per_s2,
            drives: dy.drives.clone(),
            limits: crate::tension::TensionLimits::uniform(4, 0.0, 100.0).unwrap(),
            pose0: Pose::at(model.p0),
            pose_end: Pose::at(model.p0),
            theta0: model.theta0.clone(),
        };
        let d = PlatformDynamics::new(robot);
        // Voltages that hold the carrier roughly and let it drift.
        let u = [2.0, 1.9, 2.1, 2.0];
        let h = 1e-4;
        let mut pose = Pose::at(model.p0);
        let mut x6 = Twist::zeros();
        let mut p = model.p0;
        let mut v = Vector3::zeros();
        let carrier = |p: &Vector3<f64>, v: &Vector3<f64>| {
            let theta = dy.kin.ik(p).unwrap();
            let st = dy.kin.eval_all(theta.as_slice()).unwrap();
            let (_, a, c) = dy.kin.geometry.rho_jacobian_curvature(p, v);
            dy.carrier_rigid(0.0, &a, c.as_slice(), &st, v, &u)
                .unwrap()
                .pddot
        };
        for _ in 0..2000 {
            (pose, x6) = rk4_step(&pose, &x6, h, |p, xd| Ok(d.rigid(p, xd, &u)?.xddot)).unwrap();
            let k1 = carrier(&p, &v);
            let k2 = carrier(&(p + v * (0.5 * h)), &(v + k1 * (0.5 * h)));
            let k3 = carrier(
                &(p + (v + k1 * (0.5 * h)) * (0.5 * h)),
                &(v + k2 * (0.5 * h)),
            );
            let k4 = carrier(&(p + (v + k2 * (0.5 * h)) * h), &(v + k3 * h));
            // RK4 for p'' = f(p, p'): positions from the velocity stages.
            let v2 = v + k1 * (0.5 * h);
            let v3 = v + k2 * (0.5 * h);
            let v4 = v + k3 * h;
            p += (v + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
            v += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        let moved = (p - model.p0).norm();
        assert!(
            moved > 1e-3,
            "the test is moot unless the carrier moves: {moved}"
        );
        let err = (pose.position_m - p).norm();
        assert!(
            err < 1e-9,
            "translation differs by {err:e} m after 0.2 s ({moved:.4} m moved)"
        );
        let w = Vector3::new(x6[3], x6[4], x6[5]);
        assert!(w.norm() < 1e-12, "no rotation: {w}");
    }

    #[test]
    fn elastic_converges_to_rigid_as_ea_grows() {
        let d = ipanema1();
        let kin = &d.robot.kin;
        let acc = kin.accounting;
        let pose0 = d.robot.pose0;
        // Hold voltages for a gravity distribution in 50..500 N, then a 5 %
        // step: both plants start at rest in equilibrium.
        let limits = crate::tension::TensionLimits::uniform(8, 50.0, 500.0).unwrap();
        let s = crate::statics::platform_statics(
            &d.robot,
            &pose0,
            None,
            &limits,
            &crate::tension::Method::ClosedForm,
        )
        .unwrap();
        assert!(s.feasible);
        let th0 = d.robot.theta0.clone();
        let st = kin.eval_all(th0.as_slice()).unwrap();
        let hold: Vec<f64> = (0..8)
            .map(|i| d.coeffs[i].s_v * st[i].b(acc) * s.tensions_n[i])
            .collect();
        let u: Vec<f64> = hold.iter().map(|v| 1.05 * v).collect();
        let h = 1e-4;
        let steps = 1000;
        let (mut pr, mut xr) = (pose0, Twist::zeros());
        for _ in 0..steps {
            (pr, xr) = rk4_step(&pr, &xr, h, |p, xd| Ok(d.rigid(p, xd, &u)?.xddot)).unwrap();
        }
        let moved = (pr.position_m - pose0.position_m).norm();
        assert!(moved > 1e-3, "moot unless the platform moves: {moved}");
        let mut errs = Vec::new();
        for ea in [1e5, 1e6, 1e7] {
            let cable = ElasticCable {
                ea_n: ea,
                damping_time_s: 1e-3,
            };
            let rho0 = platform::rho(&kin.geometry, &pose0);
            // L0 with the hold tension's stretch: T = EA (l - L0)/L0.
            let l0: Vec<f64> = (0..8)
                .map(|i| (rho0[i] + st[i].taken_up(acc)) / (1.0 + s.tensions_n[i] / ea))
                .collect();
            let (mut pe, mut xe) = (pose0, Twist::zeros());
            let mut z = DVector::zeros(16);
            z.rows_mut(0, 8).copy_from(&th0);
            for _ in 0..steps {
                (pe, xe, z) = rk4_step_with(&pe, &xe, &z, h, |p, xd, z| {
                    let (th, thd) = (z.rows(0, 8), z.rows(8, 8));
                    let e = d.elastic(&cable, &l0, p, xd, th.as_slice(), thd.as_slice(), &u)?;
                    let mut zd = DVector::zeros(16);
                    zd.rows_mut(0, 8).copy_from(&thd);
                    zd.rows_mut(8, 8).copy_from(&e.thetaddot);
                    Ok((e.xddot, zd))
                })
                .unwrap();
            }
            let err =
                (pe.position_m - pr.position_m).norm() + pe.orientation.angle_to(&pr.orientation);
            errs.push(err);
        }
        // Each tenfold EA cuts the difference (about tenfold).
        assert!(
            errs[1] < 0.3 * errs[0] && errs[2] < 0.3 * errs[1],
            "{errs:?}"
        );
        eprintln!(
            "elastic - rigid after 0.1 s ({moved:.4e} m moved), EA = 1e5, 1e6, 1e7 N: {errs:?}"
        );
    }
}
