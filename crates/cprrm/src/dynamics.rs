//! Torque maps (eq. 41 and virtual work), cable tensions and the forward
//! dynamics of the CPRRM with rigid or elastic cables (`model.md` section 4).
//!
//! Notation: `F = m (pddot + g e_z)` is the force the cables must exert on the
//! carrier, `M_M` the winch load torques, and eq. (42) reads
//! `u = G_v thetaddot + L_v thetadot + S_v M_M` per winch.

use crate::actuator::{Drive, DriveCoefficients};
use crate::geometry::{CableJacobian, CableVector};
use crate::kinematics::{Kinematics, KinematicsError};
use crate::winch::{Accounting, WinchState};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};

/// Errors of the dynamics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DynamicsError {
    /// Kinematics failure (out of the box, past the drum's range, ...).
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// The literal torque map of eq. (41) is singular.
    #[error("torque map of eq. (41) singular at t = {t:.4} s (condition number {cond:.2e})")]
    SingularTorqueMap {
        /// Time \[s\].
        t: f64,
        /// Condition number (1-norm) of `J_M + E_d P_d^-1`.
        cond: f64,
    },
    /// A winch crosses one drum junction back and forth without end (a
    /// sliding mode the model cannot resolve): the right-hand side jumps
    /// there, as when elastic cables meet the jump of `w = theta R` of a
    /// standard drum under the paper's accounting.
    #[error(
        "winch {winch} chatters across the drum junction at theta = {theta:.4} rad: {crossings} crossings between t = {t_start:.4} s and {t:.4} s; the taken-up length w + lw jumps there, and the model has no unique motion at such a jump (with a standard drum use formulation `exact`)"
    )]
    Chattering {
        /// Winch number (1-3).
        winch: usize,
        /// The junction angle \[rad\].
        theta: f64,
        /// Crossings counted.
        crossings: usize,
        /// Time of the first counted crossing \[s\].
        t_start: f64,
        /// Time of the last \[s\].
        t: f64,
    },
    /// The cable Jacobian or the mass matrix of the winch equations is singular.
    #[error("singular {what} at t = {t:.4} s")]
    Singular {
        /// Which matrix.
        what: &'static str,
        /// Time \[s\].
        t: f64,
    },
}

/// The carrier: a point mass under gravity.
///
/// Also the scenario's table of the same name (every key optional).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Carrier {
    /// Mass `m` \[kg\] (paper: 0.319).
    pub mass_kg: f64,
    /// Gravity `g` [m/s^2] (9.81).
    pub gravity_m_per_s2: f64,
}

impl Default for Carrier {
    fn default() -> Self {
        Self {
            mass_kg: 0.319,
            gravity_m_per_s2: crate::geometry::STANDARD_GRAVITY,
        }
    }
}

/// Model formulation: the wound-length accounting plus the torque map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum Formulation {
    /// Exact wound length, virtual-work torque map: `M_M = R T` (default).
    #[default]
    #[serde(rename = "exact")]
    Exact,
    /// The paper's `w = theta R` accounting with the virtual-work map
    /// `M_M = B T`, `B = R + theta R' + lw'`.
    #[serde(rename = "paper-vw")]
    PaperVw,
    /// The literal eq. (30), (41), (42): `w = theta R` and
    /// `M_M = -(J_M + E_d P_d^-1)^-T F`.
    #[serde(rename = "paper")]
    Paper,
}

impl Formulation {
    /// All formulations, in the order used by comparisons.
    pub const ALL: [Formulation; 3] =
        [Formulation::Exact, Formulation::PaperVw, Formulation::Paper];

    /// Name used in scenarios and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Formulation::Exact => "exact",
            Formulation::PaperVw => "paper-vw",
            Formulation::Paper => "paper",
        }
    }

    /// Parse a name (`exact`, `paper-vw`, `paper`).
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.as_str() == name)
    }

    /// The wound-length accounting of this formulation.
    pub fn accounting(self) -> Accounting {
        match self {
            Formulation::Exact => Accounting::Exact,
            Formulation::PaperVw | Formulation::Paper => Accounting::Paper,
        }
    }
}

/// Which velocity the literal map's `P_d = diag(pdot)` uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum PdSource {
    /// The actual carrier velocity (the literal reading; default).
    #[default]
    Actual,
    /// The reference carrier velocity.
    Reference,
}

/// Options of the literal eq. (41) torque map.
///
/// Also the scenario's table of the same name (every key optional).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LiteralMap {
    /// Velocity used in `P_d` (default actual).
    pub pd_source: PdSource,
    /// Below `|pdot_i| < eps` [m/s] the term `E_i / pdot_i` is dropped
    /// (default 1e-9 m/s).
    pub eps_m_per_s: f64,
    /// The run stops with [`DynamicsError::SingularTorqueMap`] when the
    /// map's 1-norm condition number exceeds this (default 100; `J_M` alone
    /// stays below 20 on the case-study path).
    pub cond_max: f64,
}

impl Default for LiteralMap {
    fn default() -> Self {
        Self {
            pd_source: PdSource::Actual,
            eps_m_per_s: 1e-9,
            cond_max: 100.0,
        }
    }
}

/// Elastic cable parameters.
///
/// Also the scenario's table of the same name (every key optional).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ElasticCable {
    /// Axial stiffness `EA` \[N\] (default 2000, a 0.8 mm polymer cable);
    /// cable `i` has `k_i = EA / L_i`.
    pub ea_n: f64,
    /// Stiffness-proportional damping time `beta` \[s\]: `c_i = beta k_i`
    /// (default 1e-3 s).
    pub damping_time_s: f64,
}

impl Default for ElasticCable {
    fn default() -> Self {
        Self {
            ea_n: 2000.0,
            damping_time_s: 1e-3,
        }
    }
}

/// Cable model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum CableModel {
    /// Rigid, bilateral cables: the carrier follows the winches exactly and
    /// a tension may come out negative (default).
    #[default]
    Rigid,
    /// Elastic, unilateral cables: `T = max(0, k stretch + c stretch_rate)`.
    Elastic(ElasticCable),
}

impl CableModel {
    /// Name used in scenarios and on the command line.
    pub fn as_str(&self) -> &'static str {
        match self {
            CableModel::Rigid => "rigid",
            CableModel::Elastic(_) => "elastic",
        }
    }
}

/// The robot's dynamic model.
#[derive(Debug, Clone)]
pub struct Dynamics {
    /// Kinematics (frame, winches, accounting, cable lengths).
    pub kin: Kinematics,
    /// Carrier.
    pub carrier: Carrier,
    /// One drive per cable.
    pub drives: Vec<Drive>,
    /// Formulation.
    pub formulation: Formulation,
    /// Options of the literal map (used by [`Formulation::Paper`]).
    pub literal: LiteralMap,
    coeffs: Vec<DriveCoefficients>,
}

/// Result of the rigid-cable forward dynamics at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidEval {
    /// Carrier velocity [m/s].
    pub pdot: Vector3<f64>,
    /// Carrier acceleration [m/s^2].
    pub pddot: Vector3<f64>,
    /// Winch accelerations [rad/s^2].
    pub thetaddot: Vector3<f64>,
    /// Load torques `M_M` [N m].
    pub m_m: Vector3<f64>,
    /// Cable tensions `T = -A^-T F` \[N\].
    pub tension: Vector3<f64>,
    /// Condition number of the torque map (1 for virtual work).
    pub cond: f64,
}

/// Result of the elastic-cable dynamics at one instant, for a task space of
/// dimension `K`.
#[derive(Debug, Clone, PartialEq)]
pub struct ElasticEval<const K: usize> {
    /// The cables' wrench on the body `-A^T T` \[N, N m\].
    pub force: SVector<f64, K>,
    /// Winch accelerations [rad/s^2].
    pub thetaddot: CableVector,
    /// Load torques `M_M = B T` [N m].
    pub m_m: CableVector,
    /// Cable tensions \[N\] (>= 0).
    pub tension: CableVector,
    /// Cable stretch `rho + w + lw - L` \[m\].
    pub stretch: CableVector,
}

/// The per-cable outputs of [`Dynamics::carrier_rigid_into`], each of `n`
/// entries.
#[derive(Debug)]
pub struct CarrierOut<'a> {
    /// Winch rates [rad/s].
    pub thetadot: &'a mut [f64],
    /// Winch accelerations [rad/s^2].
    pub thetaddot: &'a mut [f64],
    /// Cable tensions \[N\].
    pub tension: &'a mut [f64],
    /// Load torques `M_M = B T` [N m].
    pub m_m: &'a mut [f64],
}

/// The per-cable outputs of [`Dynamics::elastic_into`], each of `n` entries.
#[derive(Debug)]
pub struct ElasticOut<'a> {
    /// Cable tensions \[N\] (>= 0).
    pub tension: &'a mut [f64],
    /// Cable stretch `rho + w + lw - L` \[m\].
    pub stretch: &'a mut [f64],
    /// Load torques `M_M = B T` [N m].
    pub m_m: &'a mut [f64],
    /// Winch accelerations [rad/s^2].
    pub thetaddot: &'a mut [f64],
}

/// Result of the rigid-cable dynamics in carrier coordinates at one instant
/// (any `n >= K`, `model.md` section 9), for a task space of dimension `K`.
#[derive(Debug, Clone, PartialEq)]
pub struct CarrierEval<const K: usize> {
    /// Acceleration `xddot` [m/s^2, rad/s^2].
    pub pddot: SVector<f64, K>,
    /// Winch rates `thetadot = -D^-1 A xdot` [rad/s].
    pub thetadot: CableVector,
    /// Winch accelerations [rad/s^2].
    pub thetaddot: CableVector,
    /// Load torques `M_M = B T` [N m].
    pub m_m: CableVector,
    /// Cable tensions from the drive equations \[N\] (negative = the rigid
    /// model lets the cable push).
    pub tension: CableVector,
}

fn cond_1(m: &Matrix3<f64>, inv: &Matrix3<f64>) -> f64 {
    let norm1 = |x: &Matrix3<f64>| {
        (0..3)
            .map(|c| (0..3).map(|r| x[(r, c)].abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    norm1(m) * norm1(inv)
}

impl Dynamics {
    /// Assemble the model. The kinematics' accounting must match the
    /// formulation's.
    ///
    /// # Panics
    /// If `kin.accounting != formulation.accounting()` (programmer error).
    pub fn new(
        kin: Kinematics,
        carrier: Carrier,
        drives: Vec<Drive>,
        formulation: Formulation,
        literal: LiteralMap,
    ) -> Self {
        assert_eq!(
            kin.accounting,
            formulation.accounting(),
            "kinematics accounting must match the formulation"
        );
        assert_eq!(drives.len(), kin.n(), "one drive per cable");
        let coeffs = drives.iter().map(|d| d.coefficients()).collect();
        Self {
            kin,
            carrier,
            drives,
            formulation,
            literal,
            coeffs,
        }
    }

    /// The coefficients of eq. (42) of each drive.
    pub fn coefficients(&self) -> &[DriveCoefficients] {
        &self.coeffs
    }

    fn gravity_force(&self) -> Vector3<f64> {
        Vector3::new(
            0.0,
            0.0,
            self.carrier.mass_kg * self.carrier.gravity_m_per_s2,
        )
    }

    /// The torque map `K` with `M_M = K F`, i.e. `K = -N^-T`, and the
    /// condition number of `N`. `a_inv` is `A^-1`; `pd` is the velocity used
    /// in the literal map's `P_d`.
    #[allow(clippy::too_many_arguments)]
    fn torque_map(
        &self,
        t: f64,
        p: &Vector3<f64>,
        a_inv: &Matrix3<f64>,
        st: &[WinchState],
        b: &Vector3<f64>,
        thetadot: &Vector3<f64>,
        pd: &Vector3<f64>,
    ) -> Result<(Matrix3<f64>, f64), DynamicsError> {
        match self.formulation {
            Formulation::Exact | Formulation::PaperVw => {
                // N = diag(1/B) A, so -N^-T = -diag(B) A^-T.
                let mut k = -a_inv.transpose();
                for i in 0..3 {
                    for c in 0..3 {
                        k[(i, c)] *= b[i];
                    }
                }
                Ok((k, 1.0))
            }
            Formulation::Paper => {
                let mut n = self.kin.j_m(p, st);
                let e = self.kin.e_vec(st, thetadot);
                for i in 0..3 {
                    if pd[i].abs() >= self.literal.eps_m_per_s {
                        n[(i, i)] += e[i] / pd[i];
                    }
                }
                let inv = n.try_inverse();
                let cond = inv.map_or(f64::INFINITY, |inv| cond_1(&n, &inv));
                if !(cond <= self.literal.cond_max) {
                    return Err(DynamicsError::SingularTorqueMap { t, cond });
                }
                let inv = inv.expect("finite condition number implies invertible");
                Ok((-inv.transpose(), cond))
            }
        }
    }

    fn a_inverse(&self, t: f64, a: &Matrix3<f64>) -> Result<Matrix3<f64>, DynamicsError> {
        a.try_inverse().ok_or(DynamicsError::Singular {
            what: "cable Jacobian A",
            t,
        })
    }

    /// Rigid-cable forward dynamics at time `t` \[s\]: given the carrier
    /// position `p` (from the forward kinematics), the winch states, winch
    /// rates `thetadot` and voltages `u`, solve eq. (42) with
    /// `pdot = -A^-1 B thetadot` and
    /// `pddot = -A^-1 (B thetaddot + Bdot thetadot + Adot pdot)` for
    /// `thetaddot`. `pdot_ref` is used only by the literal map with
    /// [`PdSource::Reference`].
    pub fn rigid(
        &self,
        t: f64,
        p: &Vector3<f64>,
        st: &[WinchState],
        thetadot: &Vector3<f64>,
        u: &Vector3<f64>,
        pdot_ref: &Vector3<f64>,
    ) -> Result<RigidEval, DynamicsError> {
        let a = self.kin.geometry.rho_jacobian3(p).1;
        self.rigid_with_jacobian(t, p, &a, st, thetadot, u, pdot_ref)
    }

    /// [`Dynamics::rigid`] with `A = d rho/dp` at `p` already known (the
    /// forward kinematics returns it).
    #[allow(clippy::too_many_arguments)]
    pub fn rigid_with_jacobian(
        &self,
        t: f64,
        p: &Vector3<f64>,
        a: &Matrix3<f64>,
        st: &[WinchState],
        thetadot: &Vector3<f64>,
        u: &Vector3<f64>,
        pdot_ref: &Vector3<f64>,
    ) -> Result<RigidEval, DynamicsError> {
        let acc = self.kin.accounting;
        let a_inv = self.a_inverse(t, a)?;
        let b = self.kin.b(st);
        let db = Vector3::from_fn(|i, _| st[i].db(acc));
        let pdot = -(a_inv * b.component_mul(thetadot));
        let adot_pdot = self.kin.geometry.rho_jacobian_curvature3(p, &pdot).2;
        // c0 = Bdot thetadot + Adot pdot, Bdot_i = B_i' thetadot_i.
        let c0 = db.component_mul(&thetadot.component_mul(thetadot)) + adot_pdot;
        let pd = match self.literal.pd_source {
            PdSource::Actual => pdot,
            PdSource::Reference => *pdot_ref,
        };
        let (k, cond) = self.torque_map(t, p, &a_inv, st, &b, thetadot, &pd)?;
        let m = self.carrier.mass_kg;
        // pddot = Q (B thetaddot + c0) with Q = -A^-1;
        // M = K m (pddot + g e_z) = K m Q B thetaddot + K (m Q c0 + m g e_z).
        let kq = k * (-m * a_inv);
        let m0 = k * (-m * (a_inv * c0)) + k * self.gravity_force();
        let mut mat = Matrix3::zeros();
        let mut rhs = Vector3::zeros();
        for i in 0..3 {
            let c = &self.coeffs[i];
            for j in 0..3 {
                mat[(i, j)] = c.s_v * kq[(i, j)] * b[j];
            }
            mat[(i, i)] += c.g_v;
            rhs[i] = u[i] - c.l_v * thetadot[i] - c.s_v * m0[i];
        }
        let thetaddot = mat
            .try_inverse()
            .map(|m| m * rhs)
            .ok_or(DynamicsError::Singular {
                what: "winch mass matrix",
                t,
            })?;
        let pddot = -(a_inv * (b.component_mul(&thetaddot) + c0));
        let force = m * pddot + self.gravity_force();
        let m_m = k * force;
        let tension = -(a_inv.transpose() * force);
        Ok(RigidEval {
            pdot,
            pddot,
            thetaddot,
            m_m,
            tension,
            cond,
        })
    }

    /// Load torques `M_ref` [N m] for the reference motion `(p, pdot, pddot)`
    /// with the reference winch states and rates, through this formulation's
    /// torque map (the literal map uses `P_d = pdot` here).
    pub fn reference_torques(
        &self,
        t: f64,
        p: &Vector3<f64>,
        pdot: &Vector3<f64>,
        pddot: &Vector3<f64>,
        st: &[WinchState],
        thetadot: &Vector3<f64>,
    ) -> Result<Vector3<f64>, DynamicsError> {
        let a = self.kin.geometry.rho_jacobian3(p).1;
        let a_inv = self.a_inverse(t, &a)?;
        let b = self.kin.b(st);
        let (k, _) = self.torque_map(t, p, &a_inv, st, &b, thetadot, pdot)?;
        Ok(k * (self.carrier.mass_kg * pddot + self.gravity_force()))
    }

    /// Elastic-cable dynamics for any `n` and any task space of dimension
    /// `K`: tensions `T_i = max(0, k_i s_i + c_i sdot_i)` with stretch
    /// `s = rho + w + lw - L0` over the unstretched lengths `L0` \[m\],
    /// `k_i = EA/L0_i`, `c_i = beta k_i`, `sdot = A xdot + B thetadot`;
    /// eq. (42) with `M_M = B T`; and the cable wrench `f = -A^T T` on the
    /// body (its acceleration is the task space's, [`crate::task::TaskSpace::acceleration`]).
    /// `rho` and `A` are those of the current pose.
    #[allow(clippy::too_many_arguments)]
    pub fn elastic<const K: usize>(
        &self,
        cable: &ElasticCable,
        unstretched: &[f64],
        rho: &CableVector,
        a: &CableJacobian<K>,
        xdot: &SVector<f64, K>,
        st: &[WinchState],
        thetadot: &[f64],
        u: &[f64],
    ) -> ElasticEval<K> {
        let n = self.kin.n();
        let mut tension = CableVector::zeros(n);
        let mut stretch = CableVector::zeros(n);
        let mut m_m = CableVector::zeros(n);
        let mut thetaddot = CableVector::zeros(n);
        let force = self.elastic_into(
            cable,
            unstretched,
            rho.as_slice(),
            a,
            xdot,
            st,
            thetadot,
            u,
            ElasticOut {
                tension: tension.as_mut_slice(),
                stretch: stretch.as_mut_slice(),
                m_m: m_m.as_mut_slice(),
                thetaddot: thetaddot.as_mut_slice(),
            },
        );
        ElasticEval {
            force,
            thetaddot,
            m_m,
            tension,
            stretch,
        }
    }

    /// [`Dynamics::elastic`] into the caller's buffers (the closed loop's
    /// right-hand side allocates nothing); returns the cables' wrench on the
    /// body `-A^T T` \[N, N m\]. The same numbers, to the bit: the sums run
    /// in the order of nalgebra's products that [`Dynamics::elastic`] used.
    #[allow(clippy::too_many_arguments)]
    pub fn elastic_into<const K: usize>(
        &self,
        cable: &ElasticCable,
        unstretched: &[f64],
        rho: &[f64],
        a: &CableJacobian<K>,
        xdot: &SVector<f64, K>,
        st: &[WinchState],
        thetadot: &[f64],
        u: &[f64],
        out: ElasticOut<'_>,
    ) -> SVector<f64, K> {
        let acc = self.kin.accounting;
        let n = self.kin.n();
        for i in 0..n {
            // `(A xdot)_i`, summed over the columns in order as `A * xdot`.
            let mut ap = xdot[0] * a[(i, 0)];
            for c in 1..K {
                ap += xdot[c] * a[(i, c)];
            }
            let l = unstretched[i];
            let k = cable.ea_n / l;
            let b = st[i].b(acc);
            out.stretch[i] = rho[i] + st[i].taken_up(acc) - l;
            let rate = ap + b * thetadot[i];
            out.tension[i] = (k * out.stretch[i] + cable.damping_time_s * k * rate).max(0.0);
            out.m_m[i] = b * out.tension[i];
            let c = &self.coeffs[i];
            out.thetaddot[i] = (u[i] - c.l_v * thetadot[i] - c.s_v * out.m_m[i]) / c.g_v;
        }
        // `-(A^T T)`, summed over the cables in order as `A^T * T`.
        SVector::<f64, K>::from_fn(|c, _| {
            let mut f = out.tension[0] * a[(0, c)];
            for j in 1..n {
                f += out.tension[j] * a[(j, c)];
            }
            -f
        })
    }

    /// Rigid-cable dynamics in carrier coordinates, any `n >= K`, for a
    /// point mass (`K = 3`) or a rigid body (`K = 6`) (`model.md` section
    /// 9): the state is the body's `(x, xdot)`, the winch states `st` are
    /// `IK(x)`, `thetadot = -D^-1 A xdot` with `D = diag(B)`, and
    ///
    /// `(M + A^T D^-1 S^-1 G D^-1 A) xddot =
    ///   -A^T D^-1 S^-1 (u - L_v thetadot + G D^-1 (Adot xdot + B' thetadot^2)) + w_g - c`,
    ///
    /// with `mass_free = (M, w_g - c)` from the task space
    /// ([`crate::task::TaskSpace::mass_and_free_wrench`]).
    ///
    /// The tensions then follow from the drives,
    /// `T_i = (u_i - G_v,i thetaddot_i - L_v,i thetadot_i) / (S_v,i B_i)`.
    /// Where `B` is continuous this is the physics of [`Dynamics::rigid`].
    #[allow(clippy::too_many_arguments)]
    pub fn carrier_rigid<const K: usize>(
        &self,
        t: f64,
        a: &CableJacobian<K>,
        adot_pdot: &[f64],
        st: &[WinchState],
        pdot: &SVector<f64, K>,
        u: &[f64],
        mass_free: (SMatrix<f64, K, K>, SVector<f64, K>),
    ) -> Result<CarrierEval<K>, DynamicsError> {
        let n = self.kin.n();
        let mut thetadot = CableVector::zeros(n);
        let mut thetaddot = CableVector::zeros(n);
        let mut tension = CableVector::zeros(n);
        let mut m_m = CableVector::zeros(n);
        let pddot = self.carrier_rigid_into(
            t,
            a,
            adot_pdot,
            st,
            pdot,
            u,
            mass_free,
            CarrierOut {
                thetadot: thetadot.as_mut_slice(),
                thetaddot: thetaddot.as_mut_slice(),
                tension: tension.as_mut_slice(),
                m_m: m_m.as_mut_slice(),
            },
        )?;
        Ok(CarrierEval {
            pddot,
            thetadot,
            thetaddot,
            m_m,
            tension,
        })
    }

    /// [`Dynamics::carrier_rigid`] into the per-cable buffers of `out`,
    /// allocating nothing; returns `xddot`.
    #[allow(clippy::too_many_arguments)]
    pub fn carrier_rigid_into<const K: usize>(
        &self,
        t: f64,
        a: &CableJacobian<K>,
        adot_pdot: &[f64],
        st: &[WinchState],
        pdot: &SVector<f64, K>,
        u: &[f64],
        mass_free: (SMatrix<f64, K, K>, SVector<f64, K>),
        out: CarrierOut<'_>,
    ) -> Result<SVector<f64, K>, DynamicsError> {
        let acc = self.kin.accounting;
        let n = self.kin.n();
        let CarrierOut {
            thetadot,
            thetaddot,
            tension,
            m_m,
        } = out;
        let (mut mat, mut rhs) = mass_free;
        // Per cable: w_i = G/(S B^2) (the reflected inertia along e_i) and
        // f_i = (u - L thetadot + G/B c_i)/(S B), the drive's pull; c_i is
        // kept in `thetaddot` until the solve.
        for i in 0..n {
            let b = st[i].b(acc);
            let db = st[i].db(acc);
            let ap: f64 = (0..K).map(|c| a[(i, c)] * pdot[c]).sum();
            thetadot[i] = -ap / b;
            let c_i = adot_pdot[i] + db * thetadot[i] * thetadot[i];
            thetaddot[i] = c_i;
            let co = &self.coeffs[i];
            let w = co.g_v / (co.s_v * b * b);
            let f = (u[i] - co.l_v * thetadot[i] + co.g_v / b * c_i) / (co.s_v * b);
            for r in 0..K {
                rhs[r] -= a[(i, r)] * f;
                for c in 0..K {
                    mat[(r, c)] += a[(i, r)] * w * a[(i, c)];
                }
            }
        }
        let pddot = mat
            .cholesky()
            .map(|ch| ch.solve(&rhs))
            .ok_or(DynamicsError::Singular {
                what: "carrier mass matrix",
                t,
            })?;
        for i in 0..n {
            let b = st[i].b(acc);
            let co = &self.coeffs[i];
            let apdd: f64 = (0..K).map(|c| a[(i, c)] * pddot[c]).sum();
            thetaddot[i] = -(apdd + thetaddot[i]) / b;
            tension[i] = (u[i] - co.g_v * thetaddot[i] - co.l_v * thetadot[i]) / (co.s_v * b);
            m_m[i] = b * tension[i];
        }
        Ok(pddot)
    }
}
