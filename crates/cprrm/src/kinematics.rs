//! Inverse and forward kinematics, `J_M` (eq. 32), `E` (eq. 31) and the
//! carrier-velocity map, for the `exact` and `paper` accountings
//! (`model.md` section 3).
//!
//! The cable-length bookkeeping of cable `i` is
//! `rho_i(p) + w_i(theta_i) + lw_i(theta_i) = L_i`, with `L_i` fixed by the
//! initial calibration ([`Kinematics::calibrate`]).

use crate::geometry::{CableJacobian, CableVector, Geometry, GeometryError, DOF_3T};
use crate::winch::{Accounting, Winch, WinchError, WinchState};
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;

/// Errors of the kinematics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KinematicsError {
    /// A winch angle or length is out of the drum's range.
    #[error("winch {winch}: {source}")]
    Winch {
        /// Winch number (1-based).
        winch: usize,
        /// The drum's error.
        source: WinchError,
    },
    /// Geometry failure (singular `A`).
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// A point is outside the workspace box.
    #[error(
        "carrier position ({x:.4}, {y:.4}, {z:.4}) m is outside the workspace box {}",
        box_text(lower, upper)
    )]
    OutsideBox {
        /// Position \[m\].
        x: f64,
        /// Position \[m\].
        y: f64,
        /// Position \[m\].
        z: f64,
        /// Lower corner of the box \[m\].
        lower: [f64; 3],
        /// Upper corner of the box \[m\].
        upper: [f64; 3],
    },
    /// Newton's method for the forward kinematics did not converge.
    #[error("forward kinematics did not converge after {iterations} Newton iterations (residual {residual:.3e} m)")]
    NotConverged {
        /// Iterations taken.
        iterations: usize,
        /// Final length residual \[m\].
        residual: f64,
    },
}

/// `d x s x v m` for a box with a corner at the origin, else its corners.
fn box_text(lower: &[f64; 3], upper: &[f64; 3]) -> String {
    if lower[0] == 0.0 && lower[1] == 0.0 && upper[2] == 0.0 {
        format!("{} x {} x {} m", upper[0], upper[1], -lower[2])
    } else {
        format!(
            "[{}, {}] x [{}, {}] x [{}, {}] m",
            lower[0], upper[0], lower[1], upper[1], lower[2], upper[2]
        )
    }
}

/// The robot's kinematic model: frame and routes, one winch per cable,
/// accounting and the total cable lengths `L_i`.
#[derive(Debug, Clone)]
pub struct Kinematics {
    /// Frame and cable routes.
    pub geometry: Geometry,
    /// The winches (winch `i+1` drives cable `i+1`).
    pub winches: Vec<Arc<dyn Winch>>,
    /// Wound-length accounting.
    pub accounting: Accounting,
    /// Total cable lengths `L_i` \[m\].
    pub lengths: CableVector,
}

/// Geometry of the winches at a configuration, winch `i+1` at index `i`.
pub type WinchStates = Vec<WinchState>;

/// Tolerance of the forward kinematics on the cable lengths \[m\].
pub const FK_TOLERANCE_M: f64 = 1e-13;

impl Kinematics {
    /// Calibrate the bookkeeping: with the carrier at `p0` \[m\] and the wound
    /// lengths `wound0` \[m\] on the drums (one per cable), fix
    /// `L_i = rho_i + w_i + lw_i`. Returns the model and the initial winch
    /// angles \[rad\].
    ///
    /// # Panics
    /// If `winches` or `wound0` do not have one entry per cable (programmer
    /// error).
    pub fn calibrate(
        geometry: Geometry,
        winches: Vec<Arc<dyn Winch>>,
        accounting: Accounting,
        p0: &Vector3<f64>,
        wound0: &[f64],
    ) -> Result<(Self, CableVector), KinematicsError> {
        let rho = geometry.rho(p0);
        Self::calibrate_with_rho(geometry, winches, accounting, p0, &rho, wound0)
    }

    /// [`Kinematics::calibrate`] of a body whose reference point is at
    /// `position` \[m\] and whose cables' free lengths there are `rho`
    /// \[m\] (a point mass's, or a platform's at its pose).
    ///
    /// # Panics
    /// As [`Kinematics::calibrate`].
    pub fn calibrate_with_rho(
        geometry: Geometry,
        winches: Vec<Arc<dyn Winch>>,
        accounting: Accounting,
        position: &Vector3<f64>,
        rho: &CableVector,
        wound0: &[f64],
    ) -> Result<(Self, CableVector), KinematicsError> {
        let n = geometry.n();
        assert_eq!(winches.len(), n, "one winch per cable");
        assert_eq!(wound0.len(), n, "one initial wound length per cable");
        let mut kin = Self {
            geometry,
            winches,
            accounting,
            lengths: CableVector::zeros(n),
        };
        kin.check_box(position)?;
        let mut theta0 = CableVector::zeros(n);
        for i in 0..n {
            let th = kin.winches[i]
                .theta_from_wound(wound0[i])
                .map_err(|source| KinematicsError::Winch {
                    winch: i + 1,
                    source,
                })?;
            let st = kin.eval(i, th)?;
            theta0[i] = th;
            kin.lengths[i] = rho[i] + st.taken_up(accounting);
        }
        Ok((kin, theta0))
    }

    /// Number of cables `n`.
    pub fn n(&self) -> usize {
        self.winches.len()
    }

    /// Error unless `p` is inside the box.
    pub fn check_box(&self, p: &Vector3<f64>) -> Result<(), KinematicsError> {
        if self.geometry.contains(p) {
            Ok(())
        } else {
            let g = &self.geometry;
            Err(KinematicsError::OutsideBox {
                x: p.x,
                y: p.y,
                z: p.z,
                lower: g.lower().into(),
                upper: g.upper().into(),
            })
        }
    }

    /// Evaluate winch `i` (0-based) at `theta`, with range checks.
    pub fn eval(&self, i: usize, theta: f64) -> Result<WinchState, KinematicsError> {
        self.winches[i]
            .eval(theta)
            .map_err(|source| KinematicsError::Winch {
                winch: i + 1,
                source,
            })
    }

    /// Evaluate every winch at `theta` (one angle per cable).
    pub fn eval_all(&self, theta: &[f64]) -> Result<WinchStates, KinematicsError> {
        theta
            .iter()
            .enumerate()
            .map(|(i, &th)| self.eval(i, th))
            .collect()
    }

    /// Inverse kinematics `p -> theta` \[rad\]: solve
    /// `w_i + lw_i = L_i - rho_i(p)` per winch.
    pub fn ik(&self, p: &Vector3<f64>) -> Result<CableVector, KinematicsError> {
        self.check_box(p)?;
        self.angles_for_free_lengths(&self.geometry.rho(p))
    }

    /// The winch angles \[rad\] that leave the free lengths `rho` \[m\]:
    /// per winch, `w_i + lw_i = L_i - rho_i` (any platform's IK after its
    /// own `rho`).
    pub fn angles_for_free_lengths(
        &self,
        rho: &CableVector,
    ) -> Result<CableVector, KinematicsError> {
        let mut theta = CableVector::zeros(self.n());
        for i in 0..self.n() {
            theta[i] = self.winches[i]
                .theta_from_taken_up(self.lengths[i] - rho[i], self.accounting)
                .map_err(|source| KinematicsError::Winch {
                    winch: i + 1,
                    source,
                })?;
        }
        Ok(theta)
    }

    /// Forward kinematics `theta -> p` \[m\] from `guess`: Newton for 3
    /// cables, Gauss-Newton (least squares) for more.
    pub fn fk(&self, theta: &[f64], guess: &Vector3<f64>) -> Result<Vector3<f64>, KinematicsError> {
        let st = self.eval_all(theta)?;
        self.fk_states(&st, guess)
    }

    /// Forward kinematics for given winch states (the arcs already chosen).
    pub fn fk_states(
        &self,
        st: &[WinchState],
        guess: &Vector3<f64>,
    ) -> Result<Vector3<f64>, KinematicsError> {
        let target: CableVector = CableVector::from_fn(self.n(), |i, _| {
            self.lengths[i] - st[i].taken_up(self.accounting)
        });
        if self.n() == 3 {
            let t3 = Vector3::new(target[0], target[1], target[2]);
            self.fk_lengths_jacobian(&t3, guess).map(|(p, _)| p)
        } else {
            self.fk_lengths_least_squares(&target, guess)
                .map(|(p, _)| p)
        }
    }

    /// [`Kinematics::fk_states`] of a 3-cable robot that also returns `A` at
    /// the solution.
    ///
    /// # Panics
    /// If the robot does not have 3 cables (programmer error).
    pub fn fk_states_jacobian(
        &self,
        st: &[WinchState],
        guess: &Vector3<f64>,
    ) -> Result<(Vector3<f64>, Matrix3<f64>), KinematicsError> {
        let target = Vector3::new(
            self.lengths[0] - st[0].taken_up(self.accounting),
            self.lengths[1] - st[1].taken_up(self.accounting),
            self.lengths[2] - st[2].taken_up(self.accounting),
        );
        self.fk_lengths_jacobian(&target, guess)
    }

    /// Newton's step limit: a tenth of the box's smallest edge \[m\].
    fn step_limit(&self) -> f64 {
        0.1 * self.geometry.extent().min()
    }

    /// Solve `rho(p) = target` \[m\] by Newton from `guess` (3 cables), with
    /// a step limit and a box check on the result.
    pub fn fk_lengths(
        &self,
        target: &Vector3<f64>,
        guess: &Vector3<f64>,
    ) -> Result<Vector3<f64>, KinematicsError> {
        self.fk_lengths_jacobian(target, guess).map(|(p, _)| p)
    }

    /// [`Kinematics::fk_lengths`] that also returns `A` at the solution.
    ///
    /// # Panics
    /// If the robot does not have 3 cables (programmer error).
    pub fn fk_lengths_jacobian(
        &self,
        target: &Vector3<f64>,
        guess: &Vector3<f64>,
    ) -> Result<(Vector3<f64>, Matrix3<f64>), KinematicsError> {
        const MAX_ITER: usize = 50;
        let mut p = *guess;
        let mut residual = f64::INFINITY;
        let lim = self.step_limit();
        for it in 0..MAX_ITER {
            let (rho, a) = self.geometry.rho_jacobian3(&p);
            let r = rho - target;
            residual = r.amax();
            if !residual.is_finite() {
                break;
            }
            if residual <= FK_TOLERANCE_M {
                self.check_box(&p)?;
                return Ok((p, a));
            }
            // Closed-form 3x3 inverse (cheaper than a general LU).
            let Some(a_inv) = a.try_inverse() else {
                return Err(GeometryError::Singular {
                    x: p.x,
                    y: p.y,
                    z: p.z,
                }
                .into());
            };
            let dp = a_inv * r;
            // Limit the step to keep Newton inside the box.
            let n = dp.norm();
            p -= if n > lim { dp * (lim / n) } else { dp };
            if it > 5 && residual < 1e-11 && dp.norm() < 1e-15 {
                // Round-off floor: accept.
                self.check_box(&p)?;
                return Ok((p, self.geometry.rho_jacobian3(&p).1));
            }
        }
        Err(KinematicsError::NotConverged {
            iterations: MAX_ITER,
            residual,
        })
    }

    /// Least-squares forward kinematics for any `n >= 3`: Gauss-Newton on
    /// `min |rho(p) - target|^2` from `guess`. Returns the point and the
    /// residual `max_i |rho_i(p) - target_i|` \[m\] (zero for consistent
    /// lengths, the misfit otherwise).
    pub fn fk_lengths_least_squares(
        &self,
        target: &CableVector,
        guess: &Vector3<f64>,
    ) -> Result<(Vector3<f64>, f64), KinematicsError> {
        const MAX_ITER: usize = 60;
        let mut p = *guess;
        let lim = self.step_limit();
        let mut residual = f64::INFINITY;
        for _ in 0..MAX_ITER {
            let (rho, a) = self.geometry.rho_jacobian(&p);
            let r = rho - target;
            residual = r.amax();
            if !residual.is_finite() {
                break;
            }
            let ata: Matrix3<f64> = a.transpose() * &a;
            let g: Vector3<f64> = a.transpose() * &r;
            let Some(ch) = ata.cholesky() else {
                return Err(GeometryError::Singular {
                    x: p.x,
                    y: p.y,
                    z: p.z,
                }
                .into());
            };
            let dp = ch.solve(&g);
            let n = dp.norm();
            p -= if n > lim { dp * (lim / n) } else { dp };
            if n <= 1e-14 * (1.0 + p.norm()) {
                self.check_box(&p)?;
                let r = self.geometry.rho(&p) - target;
                return Ok((p, r.amax()));
            }
        }
        Err(KinematicsError::NotConverged {
            iterations: MAX_ITER,
            residual,
        })
    }

    /// `J_M = diag(1/R) A` (eq. 32), for a 3-cable robot.
    ///
    /// # Panics
    /// If the robot does not have 3 cables (programmer error).
    pub fn j_m(&self, p: &Vector3<f64>, st: &[WinchState]) -> Matrix3<f64> {
        let mut j = self.geometry.rho_jacobian3(p).1;
        for i in 0..3 {
            for c in 0..3 {
                j[(i, c)] /= st[i].r;
            }
        }
        j
    }

    /// `E = ((lw_i' + theta_i R_i') thetadot_i / R_i)` [rad/s] (eq. 31): the
    /// winding term of eq. (33), for a 3-cable robot.
    pub fn e_vec(&self, st: &[WinchState], thetadot: &Vector3<f64>) -> Vector3<f64> {
        Vector3::from_fn(|i, _| (st[i].dlw + st[i].theta * st[i].dr) * thetadot[i] / st[i].r)
    }

    /// `B = d(w + lw)/dtheta` per winch [m/rad] for this model's accounting
    /// (first three winches).
    pub fn b(&self, st: &[WinchState]) -> Vector3<f64> {
        Vector3::from_fn(|i, _| st[i].b(self.accounting))
    }

    /// `B = d(w + lw)/dtheta` per winch [m/rad], one per cable.
    pub fn b_all(&self, st: &[WinchState]) -> CableVector {
        CableVector::from_fn(st.len(), |i, _| st[i].b(self.accounting))
    }

    /// Carrier velocity from winch rates of a 3-cable robot:
    /// `pdot = -A^-1 diag(B) thetadot`.
    pub fn carrier_velocity(
        &self,
        p: &Vector3<f64>,
        st: &[WinchState],
        thetadot: &Vector3<f64>,
    ) -> Result<Vector3<f64>, KinematicsError> {
        let b = self.b(st);
        let rhs = -b.component_mul(thetadot);
        self.geometry
            .rho_jacobian3(p)
            .1
            .lu()
            .solve(&rhs)
            .ok_or_else(|| GeometryError::Singular {
                x: p.x,
                y: p.y,
                z: p.z,
            })
            .map_err(Into::into)
    }

    /// Winch rates from the carrier velocity: `thetadot = -diag(1/B) A pdot`.
    /// For the paper accounting this is eq. (33) solved for `thetadot`
    /// (`E` contains `thetadot`).
    pub fn winch_rates(
        &self,
        p: &Vector3<f64>,
        st: &[WinchState],
        pdot: &Vector3<f64>,
    ) -> CableVector {
        self.winch_rates_with_jacobian(&self.geometry.jacobian(p), st, pdot)
    }

    /// [`Kinematics::winch_rates`] with `A` at the carrier position already
    /// known.
    pub fn winch_rates_with_jacobian(
        &self,
        a: &CableJacobian<DOF_3T>,
        st: &[WinchState],
        pdot: &Vector3<f64>,
    ) -> CableVector {
        let ap = a * pdot;
        CableVector::from_fn(self.n(), |i, _| -ap[i] / st[i].b(self.accounting))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::winch::{MultiLayerDrum, SingleLayerDrum, TwoCylinderWinch};
    use proptest::prelude::*;

    fn kin_with(acc: Accounting, wound: [f64; 3]) -> (Kinematics, CableVector) {
        let w: Arc<dyn Winch> = Arc::new(TwoCylinderWinch::paper_default());
        Kinematics::calibrate(
            Geometry::default(),
            vec![w.clone(), w.clone(), w],
            acc,
            &Vector3::new(0.1, 0.1, -0.3),
            &wound,
        )
        .unwrap()
    }

    /// The case-study calibration.
    fn paper_kin(acc: Accounting) -> (Kinematics, CableVector) {
        kin_with(acc, [0.256180, 0.241903, 0.241903])
    }

    /// Enough cable on every drum to reach the whole box interior.
    fn roomy_kin(acc: Accounting) -> (Kinematics, CableVector) {
        kin_with(acc, [1.0, 1.0, 1.0])
    }

    fn accs() -> [Accounting; 2] {
        [Accounting::Exact, Accounting::Paper]
    }

    #[test]
    fn calibration_reproduces_the_start() {
        for acc in accs() {
            let (k, th0) = paper_kin(acc);
            let p = k
                .fk(th0.as_slice(), &Vector3::new(0.25, 0.22, -0.25))
                .unwrap();
            assert!((p - Vector3::new(0.1, 0.1, -0.3)).norm() < 1e-12);
            let st = k.eval(0, th0[0]).unwrap();
            assert!(
                (st.r - 0.018).abs() < 1e-12,
                "winch 1 starts on the 0.018 m layer"
            );
        }
    }

    #[test]
    fn fk_outside_box_is_an_error() {
        let (k, th0) = paper_kin(Accounting::Exact);
        // Pay out a lot of cable on all winches: the carrier drops below the box.
        let th = &th0 - CableVector::from_element(3, 12.0);
        let e = k
            .fk(th.as_slice(), &Vector3::new(0.1, 0.1, -0.3))
            .unwrap_err();
        assert!(matches!(e, KinematicsError::OutsideBox { .. }), "{e}");
        assert!(k.ik(&Vector3::new(0.7, 0.1, -0.3)).is_err());
    }

    proptest! {
        #[test]
        fn fk_ik_round_trips(x in 0.05..0.45f64, y in 0.05..0.39, z in -0.45..-0.05f64) {
            for acc in accs() {
                let (k, _) = roomy_kin(acc);
                let p = Vector3::new(x, y, z);
                prop_assert!(k.geometry.contains(&p));
                let th = k.ik(&p).unwrap();
                let back = k.fk(th.as_slice(), &Vector3::new(0.25, 0.22, -0.25)).unwrap();
                prop_assert!((back - p).norm() < 1e-10, "{:?}: FK(IK(p)) = {:?}", acc, back);
                let th2 = k.ik(&back).unwrap();
                prop_assert!((th2 - th).amax() < 1e-10, "IK(FK(theta))");
            }
        }

        #[test]
        fn j_m_is_minus_the_ik_derivative(x in 0.05..0.45f64, y in 0.05..0.39, z in -0.45..-0.05f64) {
            let p = Vector3::new(x, y, z);
            for acc in accs() {
                let (k, _) = roomy_kin(acc);
                let th = k.ik(&p).unwrap();
                let st = k.eval_all(th.as_slice()).unwrap();
                let h = 1e-7;
                // Skip points within h of a junction, where the derivative is one-sided.
                let near = (0..3).any(|i| {
                    let w = &k.winches[i];
                    let a = w.arc_of(th[i]).unwrap();
                    (th[i] - w.arc_start(a)).abs() < 1e-4 || (w.arc_start(a + 1) - th[i]).abs() < 1e-4
                });
                if near { continue; }
                let jm = k.j_m(&p, &st);
                let a = k.geometry.jacobian(&p);
                let b = k.b(&st);
                for c in 0..3 {
                    let mut dp = Vector3::zeros();
                    dp[c] = h;
                    let fd = (k.ik(&(p + dp)).unwrap() - k.ik(&(p - dp)).unwrap()) / (2.0 * h);
                    for i in 0..3 {
                        // dtheta/dp = -diag(1/B) A; with exact accounting B = R, so -J_M.
                        prop_assert!((fd[i] + a[(i, c)] / b[i]).abs() < 1e-5 * (1.0 + fd[i].abs()));
                        if acc == Accounting::Exact {
                            prop_assert!((fd[i] + jm[(i, c)]).abs() < 1e-5 * (1.0 + fd[i].abs()));
                        }
                    }
                }
                // Eq. (33): thetadot = -J_M pdot - E for the rates of winch_rates().
                let pdot = Vector3::new(0.03, -0.02, 0.05);
                let td = k.winch_rates(&p, &st, &pdot);
                prop_assert_eq!(td.len(), 3);
                let td = Vector3::new(td[0], td[1], td[2]);
                let e = k.e_vec(&st, &td);
                let rhs = -jm * pdot - e;
                match acc {
                    Accounting::Paper => prop_assert!((td - rhs).amax() < 1e-10),
                    Accounting::Exact => {
                        let back = k.carrier_velocity(&p, &st, &td).unwrap();
                        prop_assert!((back - pdot).amax() < 1e-12);
                    }
                }
            }
        }
    }

    #[test]
    fn other_drums_plug_in() {
        let ml: Arc<dyn Winch> =
            Arc::new(MultiLayerDrum::new(0.0164, 0.0008, [0.0, 0.12], 12).unwrap());
        let sl: Arc<dyn Winch> = Arc::new(SingleLayerDrum::new(0.018, [0.0, 0.12], 20).unwrap());
        for w in [ml, sl] {
            let (k, th0) = Kinematics::calibrate(
                Geometry::default(),
                vec![w.clone(), w.clone(), w],
                Accounting::Exact,
                &Vector3::new(0.1, 0.1, -0.3),
                &[0.256180, 0.241903, 0.241903],
            )
            .unwrap();
            let p = Vector3::new(0.3, 0.2, -0.2);
            let th = k.ik(&p).unwrap();
            assert!(
                (k.fk(th.as_slice(), &Vector3::new(0.1, 0.1, -0.3)).unwrap() - p).norm() < 1e-10
            );
            assert!(th0.iter().all(|t| *t > 0.0));
        }
    }
}
