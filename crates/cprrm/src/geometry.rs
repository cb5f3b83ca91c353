//! The frame, the cable routes and `A = d rho/dx` for any number of cables
//! (`model.md` sections 1 and 8; the paper's eq. 1-10).
//!
//! A [`Geometry`] is a list of [`Route`]s plus the box the platform may move
//! in. A route leaves its winch's guide pulley at the frame anchor `a_i` and
//! runs to the platform attachment `b_i`. A *ring* route (cable 1 of the
//! CPRRM) runs `a_i -> ring -> a_i'` and ends fixed at `a_i'`, so one tension
//! acts along both segments and the free length is their sum.
//!
//! [`Geometry::cprrm`] builds the paper's robot: the origin at an upper corner
//! of the `d x s x v` box, `z` up, so the carrier has `z < 0`. Cable 1 leaves
//! winch 1 over `(0,0,0)`, runs through a ring on the carrier and ends at
//! `(0,s,0)`: `rho1 = k + n` (eq. 5). Cable 2 runs to `(d,0,0)` (`rho2 = h`,
//! eq. 6) and cable 3 to `(d,s,0)` (`rho3 = m`, eq. 7).
//!
//! Cable space (`n`) and task space (`k`) are different types: lengths are
//! [`CableVector`]s, `A` is a [`CableJacobian`] (`n x k`, with `k` a type
//! parameter). For the 3-cable robots whose `A` is square, [`Geometry::rho_jacobian3`]
//! gives the same numbers in fixed-size types, for the hot loops of the
//! winch-angle plant.

use nalgebra::{Const, DVector, Dim, Dyn, Matrix, Matrix3, OMatrix, StorageMut, Vector3, U1, U3};

/// Standard gravity [m/s^2] used by the paper's case study.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// Degrees of freedom of a point-mass platform (motion pattern `3T`).
pub const DOF_3T: usize = 3;

/// A vector over the cables (length `n`): lengths \[m\], tensions \[N\], ...
pub type CableVector = DVector<f64>;

/// `A = d rho/dx`: `n` rows (cables) of `K` columns (task space).
pub type CableJacobian<const K: usize> = OMatrix<f64, Dyn, Const<K>>;

/// Errors of the geometry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GeometryError {
    /// A box dimension is not finite and positive.
    #[error("workspace.{name} must be finite and > 0, got {value}")]
    InvalidDimension {
        /// Key name (`d_m`, `s_m`, `v_m`).
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// The carrier sits on a hanging point or on the cable plane, where `A`
    /// is undefined or singular.
    #[error("cable Jacobian A is singular at p = ({x:.6}, {y:.6}, {z:.6}) m")]
    Singular {
        /// Position \[m\].
        x: f64,
        /// Position \[m\].
        y: f64,
        /// Position \[m\].
        z: f64,
    },
    /// A robot with fewer cables than degrees of freedom cannot be held.
    #[error("{what}: {n} cables for a {pattern} platform with {k} degrees of freedom; a cable robot needs at least k cables")]
    TooFewCables {
        /// Where (`cable`).
        what: &'static str,
        /// Cables given.
        n: usize,
        /// Degrees of freedom.
        k: usize,
        /// Motion pattern name.
        pattern: &'static str,
    },
    /// A coordinate is not finite.
    #[error("{key} must be finite, got {value}")]
    NonFinite {
        /// The key (`cable[2].anchor_m[0]`).
        key: String,
        /// The value.
        value: f64,
    },
    /// The workspace bounds are empty.
    #[error("workspace bounds: lower_m must be below upper_m on every axis, got lower {lower:?} m and upper {upper:?} m")]
    EmptyBounds {
        /// Lower corner \[m\].
        lower: [f64; 3],
        /// Upper corner \[m\].
        upper: [f64; 3],
    },
}

/// Round-off tolerance \[m\] of the closed faces of the workspace box
/// ([`Geometry::contains`]).
pub const BOX_TOL_M: f64 = 1e-9;

/// One cable's route from its frame anchor to the platform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Route {
    /// Frame anchor `a_i` \[m\]: the guide pulley where the cable leaves the
    /// frame towards the platform (world frame).
    pub anchor_m: Vector3<f64>,
    /// For a ring route: the second anchor `a_i'` \[m\] where the cable ends
    /// fixed after passing through a frictionless ring at the attachment.
    /// `None` for a plain route.
    pub ring_end_m: Option<Vector3<f64>>,
    /// Attachment `b_i` \[m\] in the platform frame (for a point mass, an
    /// offset from the carrier point; usually zero).
    pub attachment_m: Vector3<f64>,
}

impl Route {
    /// A plain route from `anchor` \[m\] to the carrier point.
    pub fn to_point(anchor: Vector3<f64>) -> Self {
        Self {
            anchor_m: anchor,
            ring_end_m: None,
            attachment_m: Vector3::zeros(),
        }
    }

    /// A ring route `anchor -> ring at the carrier point -> end` \[m\].
    pub fn ring(anchor: Vector3<f64>, end: Vector3<f64>) -> Self {
        Self {
            anchor_m: anchor,
            ring_end_m: Some(end),
            attachment_m: Vector3::zeros(),
        }
    }

    /// The route's frame anchors: one, or two for a ring route.
    pub fn anchors(&self) -> impl Iterator<Item = Vector3<f64>> + '_ {
        std::iter::once(self.anchor_m).chain(self.ring_end_m)
    }
}

/// The frame of a cable robot: its cable routes and the box the platform's
/// reference point may move in.
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    routes: Vec<Route>,
    /// The segments `(cable, anchor, attachment)` of all routes, flattened
    /// for the hot loops.
    segments: Vec<(usize, Vector3<f64>, Vector3<f64>)>,
    /// Whether any attachment is off the carrier point.
    attached: bool,
    /// Lower corner of the workspace box \[m\].
    lower: Vector3<f64>,
    /// Upper corner of the workspace box \[m\]; the platform must stay
    /// strictly below `upper.z` (the anchor plane of a suspended robot).
    upper: Vector3<f64>,
    /// `(d, s, v)` \[m\] when this is the CPRRM frame of [`Geometry::cprrm`].
    cprrm: Option<[f64; 3]>,
}

impl Default for Geometry {
    /// The paper's CPRRM frame, `0.50 x 0.44 x 0.50` m.
    fn default() -> Self {
        Self::cprrm(0.50, 0.44, 0.50).expect("the paper's box is valid")
    }
}

/// Static equilibrium of the carrier at a point.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticTensions {
    /// Cable tensions \[N\] solving `-A^T T = m g e_z` (for `n > 3`, the
    /// least-norm solution).
    pub t: CableVector,
    /// Whether all tensions are positive (a real cable can only pull).
    pub feasible: bool,
}

impl Geometry {
    /// The CPRRM frame of the paper (Figure 2): box `d x s x v` \[m\], cable 1
    /// over `(0,0,0)` through the ring to `(0,s,0)`, cable 2 to `(d,0,0)`,
    /// cable 3 to `(d,s,0)`. Checks that every dimension is finite and
    /// positive.
    pub fn cprrm(d: f64, s: f64, v: f64) -> Result<Self, GeometryError> {
        for (name, value) in [("d_m", d), ("s_m", s), ("v_m", v)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(GeometryError::InvalidDimension { name, value });
            }
        }
        let h = Self::box_corners(d, s);
        let routes = vec![
            Route::ring(h[0], h[1]),
            Route::to_point(h[2]),
            Route::to_point(h[3]),
        ];
        Ok(Self {
            segments: Self::flatten(&routes),
            attached: routes.iter().any(|r| r.attachment_m != Vector3::zeros()),
            routes,
            lower: Vector3::new(0.0, 0.0, -v),
            upper: Vector3::new(d, s, 0.0),
            cprrm: Some([d, s, v]),
        })
    }

    /// [`Geometry::cprrm`] under its former name.
    pub fn new(d: f64, s: f64, v: f64) -> Result<Self, GeometryError> {
        Self::cprrm(d, s, v)
    }

    /// A general frame: `routes` and the workspace box `[lower, upper]` \[m\].
    /// Checks finiteness, a non-empty box and at least `k` cables.
    pub fn general(
        routes: Vec<Route>,
        lower: Vector3<f64>,
        upper: Vector3<f64>,
        k: usize,
    ) -> Result<Self, GeometryError> {
        if routes.len() < k {
            return Err(GeometryError::TooFewCables {
                what: "cable",
                n: routes.len(),
                k,
                pattern: if k == 6 { "3R3T" } else { "3T" },
            });
        }
        for (i, r) in routes.iter().enumerate() {
            let pts = [
                ("anchor_m", Some(r.anchor_m)),
                ("ring_end_m", r.ring_end_m),
                ("attachment_m", Some(r.attachment_m)),
            ];
            for (name, p) in pts {
                if let Some(p) = p {
                    for c in 0..3 {
                        if !p[c].is_finite() {
                            return Err(GeometryError::NonFinite {
                                key: format!("cable[{}].{name}[{c}]", i + 1),
                                value: p[c],
                            });
                        }
                    }
                }
            }
        }
        let ok =
            (0..3).all(|c| lower[c].is_finite() && upper[c].is_finite() && lower[c] < upper[c]);
        if !ok {
            return Err(GeometryError::EmptyBounds {
                lower: lower.into(),
                upper: upper.into(),
            });
        }
        // The paper's robot written out cable by cable is the CPRRM.
        let (d, s, v) = (upper.x - lower.x, upper.y - lower.y, upper.z - lower.z);
        let cprrm = (lower.x == 0.0 && lower.y == 0.0 && upper.z == 0.0)
            .then(|| Self::cprrm(d, s, v).ok())
            .flatten()
            .filter(|c| c.routes == routes)
            .map(|_| [d, s, v]);
        Ok(Self {
            segments: Self::flatten(&routes),
            attached: routes.iter().any(|r| r.attachment_m != Vector3::zeros()),
            routes,
            lower,
            upper,
            cprrm,
        })
    }

    fn flatten(routes: &[Route]) -> Vec<(usize, Vector3<f64>, Vector3<f64>)> {
        routes
            .iter()
            .enumerate()
            .flat_map(|(i, r)| r.anchors().map(move |a| (i, a, r.attachment_m)))
            .collect()
    }

    fn box_corners(d: f64, s: f64) -> [Vector3<f64>; 4] {
        [
            Vector3::zeros(),
            Vector3::new(0.0, s, 0.0),
            Vector3::new(d, 0.0, 0.0),
            Vector3::new(d, s, 0.0),
        ]
    }

    /// Number of cables `n`.
    pub fn n(&self) -> usize {
        self.routes.len()
    }

    /// The cable routes, cable `i + 1` at index `i`.
    pub fn routes(&self) -> &[Route] {
        &self.routes
    }

    /// Lower corner of the workspace box \[m\].
    pub fn lower(&self) -> Vector3<f64> {
        self.lower
    }

    /// Upper corner of the workspace box \[m\].
    pub fn upper(&self) -> Vector3<f64> {
        self.upper
    }

    /// Edge lengths of the workspace box \[m\].
    pub fn extent(&self) -> Vector3<f64> {
        self.upper - self.lower
    }

    /// `(d, s, v)` \[m\] if this is the paper's CPRRM frame.
    pub fn cprrm_box(&self) -> Option<[f64; 3]> {
        self.cprrm
    }

    /// Whether this is the paper's 3-cable CPRRM frame (the literal eq. (41)
    /// map and the winch-angle plant are defined for it only).
    pub fn is_cprrm(&self) -> bool {
        self.cprrm.is_some()
    }

    /// The distinct frame anchors (hanging points) \[m\], in cable order.
    pub fn hanging_points(&self) -> Vec<Vector3<f64>> {
        let mut out: Vec<Vector3<f64>> = Vec::new();
        for a in self.routes.iter().flat_map(|r| r.anchors()) {
            if !out.contains(&a) {
                out.push(a);
            }
        }
        out
    }

    /// `rho`, `A` and `Adot xdot` into any storage with `n` rows (the
    /// dynamically sized [`CableVector`]/[`CableJacobian`] or, for `n = 3`,
    /// `Vector3`/`Matrix3`). Row `i` of `A` sums the unit vectors
    /// `e = (P - a)/|P - a|` over cable `i`'s segments, and
    /// `(Adot xdot)_i` sums `(|v|^2 - (e.v)^2)/l`.
    fn accumulate<R: Dim, S1, S2, S3>(
        &self,
        p: &Vector3<f64>,
        pdot: Option<&Vector3<f64>>,
        rho: &mut Matrix<f64, R, U1, S1>,
        a: &mut Matrix<f64, R, U3, S2>,
        adot_pdot: &mut Matrix<f64, R, U1, S3>,
    ) where
        S1: StorageMut<f64, R, U1>,
        S2: StorageMut<f64, R, U3>,
        S3: StorageMut<f64, R, U1>,
    {
        rho.fill(0.0);
        a.fill(0.0);
        match pdot {
            None => {
                for &(i, anchor, b) in &self.segments {
                    let d = if self.attached {
                        (p + b) - anchor
                    } else {
                        p - anchor
                    };
                    let l = d.norm();
                    let e = d / l;
                    rho[i] += l;
                    for c in 0..3 {
                        a[(i, c)] += e[c];
                    }
                }
            }
            Some(v) => {
                adot_pdot.fill(0.0);
                let v2 = v.norm_squared();
                for &(i, anchor, b) in &self.segments {
                    let d = if self.attached {
                        (p + b) - anchor
                    } else {
                        p - anchor
                    };
                    let l = d.norm();
                    let e = d / l;
                    rho[i] += l;
                    for c in 0..3 {
                        a[(i, c)] += e[c];
                    }
                    let ev = e.dot(v);
                    adot_pdot[i] += (v2 - ev * ev) / l;
                }
            }
        }
    }

    /// Free cable lengths `rho(p)` \[m\] (for the CPRRM `rho = (k + n, h, m)`,
    /// eq. 1-7).
    pub fn rho(&self, p: &Vector3<f64>) -> CableVector {
        self.rho_jacobian(p).0
    }

    /// `A = d rho / d p` (`n x 3`): the cables pull the carrier with `-A^T T`.
    pub fn jacobian(&self, p: &Vector3<f64>) -> CableJacobian<DOF_3T> {
        self.rho_jacobian(p).1
    }

    /// `rho` and `A` in one pass over the segments.
    pub fn rho_jacobian(&self, p: &Vector3<f64>) -> (CableVector, CableJacobian<DOF_3T>) {
        let n = self.n();
        let mut rho = CableVector::zeros(n);
        let mut a = CableJacobian::<DOF_3T>::zeros(n);
        let mut c = CableVector::zeros(n);
        self.accumulate(p, None, &mut rho, &mut a, &mut c);
        (rho, a)
    }

    /// `rho`, `A` and `Adot pdot` [m/s^2] together.
    pub fn rho_jacobian_curvature(
        &self,
        p: &Vector3<f64>,
        pdot: &Vector3<f64>,
    ) -> (CableVector, CableJacobian<DOF_3T>, CableVector) {
        let n = self.n();
        let mut rho = CableVector::zeros(n);
        let mut a = CableJacobian::<DOF_3T>::zeros(n);
        let mut c = CableVector::zeros(n);
        self.accumulate(p, Some(pdot), &mut rho, &mut a, &mut c);
        (rho, a, c)
    }

    /// `rho`, `A` and `Adot pdot` into caller-owned buffers of `n` rows (no
    /// allocation; for the simulation loop).
    pub fn rho_jacobian_curvature_into(
        &self,
        p: &Vector3<f64>,
        pdot: &Vector3<f64>,
        rho: &mut CableVector,
        a: &mut CableJacobian<DOF_3T>,
        adot_pdot: &mut CableVector,
    ) {
        self.accumulate(p, Some(pdot), rho, a, adot_pdot);
    }

    /// `rho` and `A` into caller-owned buffers of `n` rows (no allocation).
    pub fn rho_jacobian_into(
        &self,
        p: &Vector3<f64>,
        rho: &mut CableVector,
        a: &mut CableJacobian<DOF_3T>,
    ) {
        rho.fill(0.0);
        a.fill(0.0);
        for &(i, anchor, b) in &self.segments {
            let d = (p + b) - anchor;
            let l = d.norm();
            let e = d / l;
            rho[i] += l;
            for c in 0..3 {
                a[(i, c)] += e[c];
            }
        }
    }

    /// `Adot pdot` [m/s^2].
    pub fn adot_pdot(&self, p: &Vector3<f64>, pdot: &Vector3<f64>) -> CableVector {
        self.rho_jacobian_curvature(p, pdot).2
    }

    /// `rho` and `A` of a 3-cable robot in fixed-size types (the same numbers
    /// as [`Geometry::rho_jacobian`]).
    ///
    /// # Panics
    /// If the robot does not have exactly 3 cables (programmer error).
    pub fn rho_jacobian3(&self, p: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
        assert_eq!(self.n(), 3, "rho_jacobian3 needs a 3-cable robot");
        if let Some([d, s, _]) = self.cprrm {
            return Self::cprrm_rho_jacobian(d, s, p);
        }
        let mut rho = Vector3::zeros();
        let mut a = Matrix3::zeros();
        let mut c = Vector3::zeros();
        self.accumulate(p, None, &mut rho, &mut a, &mut c);
        (rho, a)
    }

    /// The CPRRM's four segments unrolled (the hot loop of the paper's
    /// case study): the same numbers as the general accumulation.
    fn cprrm_rho_jacobian(d: f64, s: f64, p: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
        let h = Self::box_corners(d, s);
        let mut rho = Vector3::zeros();
        let mut a = Matrix3::zeros();
        for (i, anchor) in [(0, h[0]), (0, h[1]), (1, h[2]), (2, h[3])] {
            let dd = p - anchor;
            let l = dd.norm();
            let e = dd / l;
            rho[i] += l;
            for c in 0..3 {
                a[(i, c)] += e[c];
            }
        }
        (rho, a)
    }

    /// [`Geometry::cprrm_rho_jacobian`] with `Adot pdot`.
    fn cprrm_rho_jacobian_curvature(
        d: f64,
        s: f64,
        p: &Vector3<f64>,
        pdot: &Vector3<f64>,
    ) -> (Vector3<f64>, Matrix3<f64>, Vector3<f64>) {
        let h = Self::box_corners(d, s);
        let mut rho = Vector3::zeros();
        let mut a = Matrix3::zeros();
        let mut adot_pdot = Vector3::zeros();
        let v2 = pdot.norm_squared();
        for (i, anchor) in [(0, h[0]), (0, h[1]), (1, h[2]), (2, h[3])] {
            let dd = p - anchor;
            let l = dd.norm();
            let e = dd / l;
            rho[i] += l;
            for c in 0..3 {
                a[(i, c)] += e[c];
            }
            let ev = e.dot(pdot);
            adot_pdot[i] += (v2 - ev * ev) / l;
        }
        (rho, a, adot_pdot)
    }

    /// [`Geometry::rho_jacobian3`] with `Adot pdot`.
    ///
    /// # Panics
    /// If the robot does not have exactly 3 cables (programmer error).
    pub fn rho_jacobian_curvature3(
        &self,
        p: &Vector3<f64>,
        pdot: &Vector3<f64>,
    ) -> (Vector3<f64>, Matrix3<f64>, Vector3<f64>) {
        assert_eq!(self.n(), 3, "rho_jacobian_curvature3 needs a 3-cable robot");
        if let Some([d, s, _]) = self.cprrm {
            return Self::cprrm_rho_jacobian_curvature(d, s, p, pdot);
        }
        let mut rho = Vector3::zeros();
        let mut a = Matrix3::zeros();
        let mut c = Vector3::zeros();
        self.accumulate(p, Some(pdot), &mut rho, &mut a, &mut c);
        (rho, a, c)
    }

    /// Static tensions at `p` for a carrier of mass `mass_kg` \[kg\] under
    /// gravity `g` [m/s^2]: the solution of `-A^T T = m g e_z`, unique for
    /// `n = 3` and of least norm for `n > 3` (the tension distribution of
    /// [`crate::tension`] chooses within limits).
    pub fn static_tensions(
        &self,
        p: &Vector3<f64>,
        mass_kg: f64,
        g: f64,
    ) -> Result<StaticTensions, GeometryError> {
        let singular = GeometryError::Singular {
            x: p.x,
            y: p.y,
            z: p.z,
        };
        let rhs = Vector3::new(0.0, 0.0, -mass_kg * g);
        let t = if self.n() == 3 {
            let (_, a) = self.rho_jacobian3(p);
            let t = a.transpose().lu().solve(&rhs).ok_or(singular.clone())?;
            CableVector::from_column_slice(t.as_slice())
        } else {
            // Least norm: T = A (A^T A)^-1 rhs.
            let a = self.jacobian(p);
            let ata: Matrix3<f64> = a.transpose() * &a;
            let y = ata.cholesky().ok_or(singular.clone())?.solve(&rhs);
            a * y
        };
        if !t.iter().all(|v| v.is_finite()) {
            return Err(singular);
        }
        Ok(StaticTensions {
            feasible: t.iter().all(|&v| v > 0.0),
            t,
        })
    }

    /// Whether `p` lies inside the workspace box: the one box rule, used by
    /// the scenario's validation and by the run alike. The box is closed at
    /// its sides and bottom and open at its top (the anchor plane of a
    /// suspended robot, where `A` is singular): `lower - tol <= p` and
    /// `x, y <= upper + tol`, `z < upper.z`, with the round-off tolerance
    /// `tol = `[`BOX_TOL_M`]. For the CPRRM `0 <= x <= d`, `0 <= y <= s`,
    /// `-v <= z < 0`. The tolerance keeps a point on a closed face inside
    /// when it is recomputed (a forward kinematics that returns
    /// `z = -1e-17` for a start on `z = 0`).
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        let t = BOX_TOL_M;
        (self.lower.x - t..=self.upper.x + t).contains(&p.x)
            && (self.lower.y - t..=self.upper.y + t).contains(&p.y)
            && p.z >= self.lower.z - t
            && p.z < self.upper.z
    }

    /// Whether `p` \[m\] puts some cable's attachment on one of its anchors
    /// (a zero-length segment, where `A` is undefined). Returns the cable
    /// number (1-based).
    pub fn degenerate_cable_at(&self, p: &Vector3<f64>) -> Option<usize> {
        self.routes
            .iter()
            .position(|r| {
                let point = p + r.attachment_m;
                r.anchors().any(|a| (point - a).norm() < 1e-9)
            })
            .map(|i| i + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn static_tensions_at_case_study_start() {
        let g = Geometry::default();
        let p = Vector3::new(0.1, 0.1, -0.3);
        let st = g.static_tensions(&p, 0.319, 9.81).unwrap();
        let expect = [1.6145, 1.6279, -0.6690];
        for (i, (got, want)) in st.t.iter().zip(expect).enumerate() {
            assert!((got - want).abs() < 5e-5, "T{} = {got}", i + 1);
        }
        assert!(!st.feasible, "cable 3 must push at the start point");
        // Equilibrium: the cable force -A^T T balances gravity, m g e_z.
        let f = -g.jacobian(&p).transpose() * &st.t;
        assert!((f - Vector3::new(0.0, 0.0, 0.319 * 9.81)).norm() < 1e-12);
    }

    #[test]
    fn case_study_end_is_feasible() {
        let g = Geometry::default();
        let st = g
            .static_tensions(&Vector3::new(0.4, 0.31, -0.1), 0.319, 9.81)
            .unwrap();
        assert!(st.feasible, "{:?}", st.t);
    }

    #[test]
    fn box_membership() {
        let g = Geometry::default();
        assert!(g.contains(&Vector3::new(0.1, 0.1, -0.3)));
        assert!(!g.contains(&Vector3::new(0.6, 0.1, -0.3)));
        assert!(!g.contains(&Vector3::new(0.1, 0.1, 0.01)));
        assert!(!g.contains(&Vector3::new(0.1, 0.1, -0.51)));
        // The closed faces keep a round-off error inside, not more; the top
        // (the anchor plane) is open.
        assert!(g.contains(&Vector3::new(-1e-17, 0.1, -0.5 - 1e-16)));
        assert!(!g.contains(&Vector3::new(-2e-9, 0.1, -0.3)));
        assert!(!g.contains(&Vector3::new(0.1, 0.1, -0.5 - 2e-9)));
        assert!(!g.contains(&Vector3::new(0.1, 0.1, 0.0)));
        assert!(Geometry::cprrm(0.5, -0.44, 0.5).is_err());
    }

    #[test]
    fn cprrm_lengths_follow_the_papers_equations() {
        // eq. (1)-(7): rho1 = k + n through the ring, rho2 = h, rho3 = m,
        // written out by hand from the corner coordinates.
        let (d, s) = (0.5, 0.44);
        let g = Geometry::cprrm(d, s, 0.5).unwrap();
        let (x, y, z): (f64, f64, f64) = (0.13, 0.29, -0.21);
        let k = (x * x + y * y + z * z).sqrt();
        let n = (x * x + (s - y) * (s - y) + z * z).sqrt();
        let h = ((d - x) * (d - x) + y * y + z * z).sqrt();
        let m = ((d - x) * (d - x) + (s - y) * (s - y) + z * z).sqrt();
        let rho = g.rho(&Vector3::new(x, y, z));
        assert!((rho[0] - (k + n)).abs() < 1e-15);
        assert!((rho[1] - h).abs() < 1e-15);
        assert!((rho[2] - m).abs() < 1e-15);
    }

    #[test]
    fn fixed_and_dynamic_storage_give_identical_numbers() {
        let g = Geometry::default();
        let p = Vector3::new(0.21, 0.17, -0.33);
        let v = Vector3::new(0.03, -0.01, 0.02);
        let (r3, a3, c3) = g.rho_jacobian_curvature3(&p, &v);
        let (r, a, c) = g.rho_jacobian_curvature(&p, &v);
        for i in 0..3 {
            assert_eq!(r3[i], r[i]);
            assert_eq!(c3[i], c[i]);
            for j in 0..3 {
                assert_eq!(a3[(i, j)], a[(i, j)]);
            }
        }
    }

    #[test]
    fn too_few_cables_and_bad_bounds_are_refused() {
        let routes = vec![Route::to_point(Vector3::zeros()); 2];
        let e = Geometry::general(routes, -Vector3::repeat(1.0), Vector3::zeros(), 3).unwrap_err();
        assert!(e.to_string().contains("2 cables"), "{e}");
        let routes = vec![Route::to_point(Vector3::zeros()); 3];
        let e = Geometry::general(routes, Vector3::zeros(), Vector3::zeros(), 3).unwrap_err();
        assert!(matches!(e, GeometryError::EmptyBounds { .. }), "{e}");
    }

    #[test]
    fn least_norm_static_tensions_of_a_symmetric_four_cable_robot() {
        // Four cables from the corners (+-1, +-1, 0) to (0, 0, -1): each makes
        // the angle acos(1/sqrt 3) with the vertical, so by symmetry
        // 4 T / sqrt(3) = m g.
        let corners = [(-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)];
        let routes = corners
            .iter()
            .map(|&(x, y)| Route::to_point(Vector3::new(x, y, 0.0)))
            .collect();
        let g = Geometry::general(
            routes,
            Vector3::new(-1.0, -1.0, -2.0),
            Vector3::new(1.0, 1.0, 0.0),
            3,
        )
        .unwrap();
        let st = g
            .static_tensions(&Vector3::new(0.0, 0.0, -1.0), 1.0, 9.81)
            .unwrap();
        let want = 9.81 * 3f64.sqrt() / 4.0;
        for t in st.t.iter() {
            assert!((t - want).abs() < 1e-12, "{t} vs {want}");
        }
        assert!(st.feasible);
    }

    proptest! {
        #[test]
        fn jacobian_is_the_derivative_of_rho(x in 0.02..0.48f64, y in 0.02..0.42, z in -0.48..-0.02f64) {
            let g = Geometry::default();
            let p = Vector3::new(x, y, z);
            prop_assert!(g.contains(&p), "precondition: inside the box");
            let a = g.jacobian(&p);
            let h = 1e-6;
            for c in 0..3 {
                let mut dp = Vector3::zeros();
                dp[c] = h;
                let fd = (g.rho(&(p + dp)) - g.rho(&(p - dp))) / (2.0 * h);
                for i in 0..3 {
                    prop_assert!((fd[i] - a[(i, c)]).abs() < 1e-8);
                }
            }
        }

        #[test]
        fn curvature_term_is_the_time_derivative_of_a(x in 0.02..0.48f64, y in 0.02..0.42, z in -0.48..-0.02f64,
                                                       vx in -1.0..1.0f64, vy in -1.0..1.0f64, vz in -1.0..1.0f64) {
            let g = Geometry::default();
            let p = Vector3::new(x, y, z);
            let v = Vector3::new(vx, vy, vz);
            let h = 1e-6;
            let fd = (g.jacobian(&(p + v * h)) - g.jacobian(&(p - v * h))) / (2.0 * h) * v;
            prop_assert!((fd - g.adot_pdot(&p, &v)).norm() < 1e-6 * (1.0 + v.norm_squared()));
        }
    }
}
