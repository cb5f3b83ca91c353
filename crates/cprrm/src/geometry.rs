//! Workspace frame, hanging points, cable routing and `A = d rho/dp`
//! (`model.md` section 1; the paper's eq. 1-10).
//!
//! The origin is at an upper corner of the `d x s x v` box, `z` points up, so
//! the carrier has `z < 0`. Cable 1 leaves winch 1 over `(0,0,0)`, runs through
//! a frictionless ring on the carrier and ends at `(0,s,0)`:
//! `rho1 = k + n` (eq. 5). Cable 2 runs to `(d,0,0)` (`rho2 = h`, eq. 6) and
//! cable 3 to `(d,s,0)` (`rho3 = m`, eq. 7).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Standard gravity [m/s^2] used by the paper's case study.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// Errors of the workspace geometry.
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
}

/// The CPRRM frame: workspace box and the cable routing of Figure 2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Geometry {
    /// Box length `d` along x \[m\] (paper: 0.50).
    pub d: f64,
    /// Box width `s` along y \[m\] (paper: 0.44).
    pub s: f64,
    /// Box height `v` along -z \[m\] (paper: 0.50).
    pub v: f64,
}

impl Default for Geometry {
    fn default() -> Self {
        Self {
            d: 0.50,
            s: 0.44,
            v: 0.50,
        }
    }
}

/// Static equilibrium of the carrier at a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticTensions {
    /// Cable tensions \[N\] solving `-A^T T = m g e_z`.
    pub t: Vector3<f64>,
    /// Whether all three tensions are positive (a real cable can only pull).
    pub feasible: bool,
}

impl Geometry {
    /// Build the frame, checking that every dimension is finite and positive.
    pub fn new(d: f64, s: f64, v: f64) -> Result<Self, GeometryError> {
        for (name, value) in [("d_m", d), ("s_m", s), ("v_m", v)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(GeometryError::InvalidDimension { name, value });
            }
        }
        Ok(Self { d, s, v })
    }

    /// The four hanging points (guide pulleys) \[m\]: `(0,0,0)`, `(0,s,0)`,
    /// `(d,0,0)`, `(d,s,0)`.
    pub fn hanging_points(&self) -> [Vector3<f64>; 4] {
        [
            Vector3::zeros(),
            Vector3::new(0.0, self.s, 0.0),
            Vector3::new(self.d, 0.0, 0.0),
            Vector3::new(self.d, self.s, 0.0),
        ]
    }

    /// The anchors of each cable's segments: cable 1 has two (through the
    /// ring), cables 2 and 3 one each.
    fn segments(&self) -> [(usize, Vector3<f64>); 4] {
        let h = self.hanging_points();
        [(0, h[0]), (0, h[1]), (1, h[2]), (2, h[3])]
    }

    /// Cable lengths in the workspace, `rho = (k + n, h, m)` \[m\] (eq. 1-7).
    pub fn rho(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let mut rho = Vector3::zeros();
        for (i, a) in self.segments() {
            rho[i] += (p - a).norm();
        }
        rho
    }

    /// `A = d rho / d p` (3x3): row i sums the unit vectors `(p - a)/|p - a|`
    /// over cable i's segments. The cables pull the carrier with `-A^T T`.
    pub fn jacobian(&self, p: &Vector3<f64>) -> Matrix3<f64> {
        self.rho_jacobian(p).1
    }

    /// `rho`, `A` and `Adot pdot` together; `(Adot pdot)_i` sums
    /// `(|pdot|^2 - (e.pdot)^2)/l` over cable i's segments.
    pub fn rho_jacobian_curvature(
        &self,
        p: &Vector3<f64>,
        pdot: &Vector3<f64>,
    ) -> (Vector3<f64>, Matrix3<f64>, Vector3<f64>) {
        let mut rho = Vector3::zeros();
        let mut a = Matrix3::zeros();
        let mut adot_pdot = Vector3::zeros();
        let v2 = pdot.norm_squared();
        for (i, anchor) in self.segments() {
            let d = p - anchor;
            let l = d.norm();
            let e = d / l;
            rho[i] += l;
            for c in 0..3 {
                a[(i, c)] += e[c];
            }
            let ev = e.dot(pdot);
            adot_pdot[i] += (v2 - ev * ev) / l;
        }
        (rho, a, adot_pdot)
    }

    /// `rho` and `A` in one pass over the segments.
    pub fn rho_jacobian(&self, p: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
        let mut rho = Vector3::zeros();
        let mut a = Matrix3::zeros();
        for (i, anchor) in self.segments() {
            let d = p - anchor;
            let l = d.norm();
            rho[i] += l;
            for c in 0..3 {
                a[(i, c)] += d[c] / l;
            }
        }
        (rho, a)
    }

    /// `Adot pdot` [m/s^2].
    pub fn adot_pdot(&self, p: &Vector3<f64>, pdot: &Vector3<f64>) -> Vector3<f64> {
        self.rho_jacobian_curvature(p, pdot).2
    }

    /// Static tensions at `p` for a carrier of mass `mass_kg` \[kg\] under
    /// gravity `g` [m/s^2]: the solution of `-A^T T = m g e_z`.
    pub fn static_tensions(
        &self,
        p: &Vector3<f64>,
        mass_kg: f64,
        g: f64,
    ) -> Result<StaticTensions, GeometryError> {
        let a = self.jacobian(p);
        let rhs = Vector3::new(0.0, 0.0, -mass_kg * g);
        let t = a
            .transpose()
            .lu()
            .solve(&rhs)
            .filter(|t| t.iter().all(|v| v.is_finite()))
            .ok_or(GeometryError::Singular {
                x: p.x,
                y: p.y,
                z: p.z,
            })?;
        Ok(StaticTensions {
            t,
            feasible: t.iter().all(|&v| v > 0.0),
        })
    }

    /// Whether `p` lies inside the workspace box (`0 <= x <= d`,
    /// `0 <= y <= s`, `-v <= z < 0`).
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        (0.0..=self.d).contains(&p.x)
            && (0.0..=self.s).contains(&p.y)
            && p.z >= -self.v
            && p.z < 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn static_tensions_at_case_study_start() {
        let g = Geometry::default();
        let st = g
            .static_tensions(&Vector3::new(0.1, 0.1, -0.3), 0.319, 9.81)
            .unwrap();
        let expect = [1.6145, 1.6279, -0.6690];
        for (i, (got, want)) in st.t.iter().zip(expect).enumerate() {
            assert!((got - want).abs() < 5e-5, "T{} = {got}", i + 1);
        }
        assert!(!st.feasible, "cable 3 must push at the start point");
        // Equilibrium: the cable force -A^T T balances gravity, m g e_z.
        let f = -g.jacobian(&Vector3::new(0.1, 0.1, -0.3)).transpose() * st.t;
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
        assert!(Geometry::new(0.5, -0.44, 0.5).is_err());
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
