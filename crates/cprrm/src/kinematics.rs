//! Inverse and forward kinematics, `J_M` (eq. 32), `E` (eq. 31) and the
//! carrier-velocity map, for the `exact` and `paper` accountings
//! (`model.md` section 3).
//!
//! The cable-length bookkeeping of cable `i` is
//! `rho_i(p) + w_i(theta_i) + lw_i(theta_i) = L_i`, with `L_i` fixed by the
//! initial calibration ([`Kinematics::calibrate`]).

use crate::geometry::{Geometry, GeometryError};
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
        /// Winch number (1-3).
        winch: usize,
        /// The drum's error.
        source: WinchError,
    },
    /// Geometry failure (singular `A`).
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// A point is outside the workspace box.
    #[error("carrier position ({x:.4}, {y:.4}, {z:.4}) m is outside the workspace box {d} x {s} x {v} m")]
    OutsideBox {
        /// Position \[m\].
        x: f64,
        /// Position \[m\].
        y: f64,
        /// Position \[m\].
        z: f64,
        /// Box length \[m\].
        d: f64,
        /// Box width \[m\].
        s: f64,
        /// Box height \[m\].
        v: f64,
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

/// The robot's kinematic model: frame, three winches, accounting and the
/// total cable lengths `L_i`.
#[derive(Debug, Clone)]
pub struct Kinematics {
    /// Workspace frame and routing.
    pub geometry: Geometry,
    /// The three winches (winch `i+1` drives cable `i+1`).
    pub winches: [Arc<dyn Winch>; 3],
    /// Wound-length accounting.
    pub accounting: Accounting,
    /// Total cable lengths `L_i` \[m\].
    pub lengths: Vector3<f64>,
}

/// Geometry of the three winches at a configuration.
pub type WinchStates = [WinchState; 3];

/// Tolerance of the forward kinematics on the cable lengths \[m\].
pub const FK_TOLERANCE_M: f64 = 1e-13;

impl Kinematics {
    /// Calibrate the bookkeeping: with the carrier at `p0` \[m\] and the wound
    /// lengths `wound0` \[m\] on the drums, fix `L_i = rho_i + w_i + lw_i`.
    /// Returns the model and the initial winch angles \[rad\].
    pub fn calibrate(
        geometry: Geometry,
        winches: [Arc<dyn Winch>; 3],
        accounting: Accounting,
        p0: &Vector3<f64>,
        wound0: [f64; 3],
    ) -> Result<(Self, Vector3<f64>), KinematicsError> {
        let mut kin = Self {
            geometry,
            winches,
            accounting,
            lengths: Vector3::zeros(),
        };
        kin.check_box(p0)?;
        let rho = geometry.rho(p0);
        let mut theta0 = Vector3::zeros();
        for i in 0..3 {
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
                d: g.d,
                s: g.s,
                v: g.v,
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

    /// Evaluate all three winches at `theta`.
    pub fn eval_all(&self, theta: &Vector3<f64>) -> Result<WinchStates, KinematicsError> {
        Ok([
            self.eval(0, theta[0])?,
            self.eval(1, theta[1])?,
            self.eval(2, theta[2])?,
        ])
    }

    /// Inverse kinematics `p -> theta` \[rad\]: solve
    /// `w_i + lw_i = L_i - rho_i(p)` per winch.
    pub fn ik(&self, p: &Vector3<f64>) -> Result<Vector3<f64>, KinematicsError> {
        self.check_box(p)?;
        let rho = self.geometry.rho(p);
        let mut theta = Vector3::zeros();
        for i in 0..3 {
            theta[i] = self.winches[i]
                .theta_from_taken_up(self.lengths[i] - rho[i], self.accounting)
                .map_err(|source| KinematicsError::Winch {
                    winch: i + 1,
                    source,
                })?;
        }
        Ok(theta)
    }

    /// Forward kinematics `theta -> p` \[m\] by Newton from `guess`.
    pub fn fk(
        &self,
        theta: &Vector3<f64>,
        guess: &Vector3<f64>,
    ) -> Result<Vector3<f64>, KinematicsError> {
        let st = self.eval_all(theta)?;
        self.fk_states(&st, guess)
    }

    /// Forward kinematics for given winch states (the arcs already chosen).
    pub fn fk_states(
        &self,
        st: &WinchStates,
        guess: &Vector3<f64>,
    ) -> Result<Vector3<f64>, KinematicsError> {
        self.fk_states_jacobian(st, guess).map(|(p, _)| p)
    }

    /// [`Kinematics::fk_states`] that also returns `A` at the solution.
    pub fn fk_states_jacobian(
        &self,
        st: &WinchStates,
        guess: &Vector3<f64>,
    ) -> Result<(Vector3<f64>, Matrix3<f64>), KinematicsError> {
        let target = Vector3::new(
            self.lengths[0] - st[0].taken_up(self.accounting),
            self.lengths[1] - st[1].taken_up(self.accounting),
            self.lengths[2] - st[2].taken_up(self.accounting),
        );
        self.fk_lengths_jacobian(&target, guess)
    }

    /// Solve `rho(p) = target` \[m\] by Newton from `guess`, with a step limit
    /// and a box check on the result.
    pub fn fk_lengths(
        &self,
        target: &Vector3<f64>,
        guess: &Vector3<f64>,
    ) -> Result<Vector3<f64>, KinematicsError> {
        self.fk_lengths_jacobian(target, guess).map(|(p, _)| p)
    }

    /// [`Kinematics::fk_lengths`] that also returns `A` at the solution.
    pub fn fk_lengths_jacobian(
        &self,
        target: &Vector3<f64>,
        guess: &Vector3<f64>,
    ) -> Result<(Vector3<f64>, Matrix3<f64>), KinematicsError> {
        const MAX_ITER: usize = 50;
        let mut p = *guess;
        let mut residual = f64::INFINITY;
        for it in 0..MAX_ITER {
            let (rho, a) = self.geometry.rho_jacobian(&p);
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
            // Limit the step to a tenth of the box to keep Newton inside it.
            let lim = 0.1 * self.geometry.d.min(self.geometry.s).min(self.geometry.v);
            let n = dp.norm();
            p -= if n > lim { dp * (lim / n) } else { dp };
            if it > 5 && residual < 1e-11 && dp.norm() < 1e-15 {
                // Round-off floor: accept.
                self.check_box(&p)?;
                return Ok((p, self.geometry.jacobian(&p)));
            }
        }
        Err(KinematicsError::NotConverged {
            iterations: MAX_ITER,
            residual,
        })
    }

    /// `J_M = diag(1/R) A` (eq. 32).
    pub fn j_m(&self, p: &Vector3<f64>, st: &WinchStates) -> Matrix3<f64> {
        let mut j = self.geometry.jacobian(p);
        for i in 0..3 {
            for c in 0..3 {
                j[(i, c)] /= st[i].r;
            }
        }
        j
    }

    /// `E = ((lw_i' + theta_i R_i') thetadot_i / R_i)` [rad/s] (eq. 31): the
    /// winding term of eq. (33).
    pub fn e_vec(&self, st: &WinchStates, thetadot: &Vector3<f64>) -> Vector3<f64> {
        Vector3::from_fn(|i, _| (st[i].dlw + st[i].theta * st[i].dr) * thetadot[i] / st[i].r)
    }

    /// `B = d(w + lw)/dtheta` per winch [m/rad] for this model's accounting.
    pub fn b(&self, st: &WinchStates) -> Vector3<f64> {
        Vector3::from_fn(|i, _| st[i].b(self.accounting))
    }

    /// Carrier velocity from winch rates: `pdot = -A^-1 diag(B) thetadot`.
    pub fn carrier_velocity(
        &self,
        p: &Vector3<f64>,
        st: &WinchStates,
        thetadot: &Vector3<f64>,
    ) -> Result<Vector3<f64>, KinematicsError> {
        let b = self.b(st);
        let rhs = -b.component_mul(thetadot);
        self.geometry
            .jacobian(p)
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
        st: &WinchStates,
        pdot: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.winch_rates_with_jacobian(&self.geometry.jacobian(p), st, pdot)
    }

    /// [`Kinematics::winch_rates`] with `A` at the carrier position already
    /// known.
    pub fn winch_rates_with_jacobian(
        &self,
        a: &Matrix3<f64>,
        st: &WinchStates,
        pdot: &Vector3<f64>,
    ) -> Vector3<f64> {
        let ap = a * pdot;
        let b = self.b(st);
        Vector3::from_fn(|i, _| -ap[i] / b[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::winch::{MultiLayerDrum, SingleLayerDrum, TwoCylinderWinch};
    use proptest::prelude::*;

    fn kin_with(acc: Accounting, wound: [f64; 3]) -> (Kinematics, Vector3<f64>) {
        let w: Arc<dyn Winch> = Arc::new(TwoCylinderWinch::paper_default());
        Kinematics::calibrate(
            Geometry::default(),
            [w.clone(), w.clone(), w],
            acc,
            &Vector3::new(0.1, 0.1, -0.3),
            wound,
        )
        .unwrap()
    }

    /// The case-study calibration.
    fn paper_kin(acc: Accounting) -> (Kinematics, Vector3<f64>) {
        kin_with(acc, [0.256180, 0.241903, 0.241903])
    }

    /// Enough cable on every drum to reach the whole box interior.
    fn roomy_kin(acc: Accounting) -> (Kinematics, Vector3<f64>) {
        kin_with(acc, [1.0, 1.0, 1.0])
    }

    fn accs() -> [Accounting; 2] {
        [Accounting::Exact, Accounting::Paper]
    }

    #[test]
    fn calibration_reproduces_the_start() {
        for acc in accs() {
            let (k, th0) = paper_kin(acc);
            let p = k.fk(&th0, &Vector3::new(0.25, 0.22, -0.25)).unwrap();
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
        let th = th0 - Vector3::new(12.0, 12.0, 12.0);
        let e = k.fk(&th, &Vector3::new(0.1, 0.1, -0.3)).unwrap_err();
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
                let back = k.fk(&th, &Vector3::new(0.25, 0.22, -0.25)).unwrap();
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
                let st = k.eval_all(&th).unwrap();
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
                [w.clone(), w.clone(), w],
                Accounting::Exact,
                &Vector3::new(0.1, 0.1, -0.3),
                [0.256180, 0.241903, 0.241903],
            )
            .unwrap();
            let p = Vector3::new(0.3, 0.2, -0.2);
            let th = k.ik(&p).unwrap();
            assert!((k.fk(&th, &Vector3::new(0.1, 0.1, -0.3)).unwrap() - p).norm() < 1e-10);
            assert!(th0.iter().all(|t| *t > 0.0));
        }
    }
}
