//! The two-cylinder winch (two-centre spiral drum), `model.md` section 2.
//!
//! The drum cross-section is two half-cylinders joined on their flat faces:
//! radius `r0` centred on the axis, and radius `r0 + c` centred a distance `c`
//! off the axis, with `c = dc/2`. Cable wound in one groove keeps the shape, so
//! the cable centreline is a spiral of semicircular arcs:
//!
//! - arc `j = floor(u/pi)` has radius `r_j = r0 + j c` and centre
//!   `C_j = (0,0)` (even `j`, the paper's `con` area) or `(c,0)` (odd `j`,
//!   `smvar`);
//! - `P(u) = C_j + r_j (cos u, sin u)`, tangent `t(u) = (-sin u, cos u)`;
//! - moment arm `R = r_j + C_j.(cos u, sin u)`;
//! - free length `lw = -P.t + sqrt(|G|^2 - R^2)` (the `|P + lw t| = |G|`
//!   root, since `|P|^2 - (P.t)^2 = R^2`);
//! - winch angle `theta(u) = u - asin(R(u)/|G|) + asin(r0/|G|)`: the angle of
//!   the guide point seen in the drum frame is `u + acos(R/|G|)`, so this is
//!   the spec's `angle(P + lw t) - angle(G) - theta(0)` in closed form;
//! - `gamma = offset(G) + asin(R/|G|)`.
//!
//! From these, `d theta/du = 1 - R_u / sqrt(|G|^2 - R^2)` and the identity
//! `d(s + lw)/d theta = R` holds exactly.

use super::{check_layers, positive, Accounting, Guide, Region, Winch, WinchError, WinchState};
use std::f64::consts::PI;

/// `(sin, cos)` of `u + d` from those of `u`, for a tiny `d` (a Newton
/// correction): second order in `d`, so the error is below `d^3/6`. Falls back
/// to `sin_cos` when `d` is not tiny.
fn rotate(sin_u: f64, cos_u: f64, d: f64) -> (f64, f64) {
    if d.abs() > 1e-5 {
        // Not reached from converged Newton steps; kept exact regardless.
        let (sd, cd) = d.sin_cos();
        return (sin_u * cd + cos_u * sd, cos_u * cd - sin_u * sd);
    }
    let h = 0.5 * d * d;
    (sin_u * (1.0 - h) + cos_u * d, cos_u * (1.0 - h) - sin_u * d)
}

/// The paper's two-cylinder winch.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoCylinderWinch {
    /// Bare-drum radius `r0` \[m\] (default 0.0164): radius of the first cable
    /// layer's centreline on the centred half-cylinder.
    r0: f64,
    /// Cable diameter `dc` \[m\] (default 0.0008).
    dc: f64,
    /// Capacity in layers (turns); each layer is two arcs.
    layers: u32,
    guide: Guide,
    guide_point: [f64; 2],
    /// Junction angles `theta(j pi)`, `j = 0..=2 layers`.
    junctions: Vec<f64>,
    /// `asin(r_j/|G|)` per arc: the constant part of `theta(u)` on con arcs
    /// and the Newton start on smvar arcs.
    arc_asin: Vec<f64>,
    /// `sqrt(|G|^2 - r_j^2)` per arc: the free length on con arcs.
    arc_q: Vec<f64>,
}

impl TwoCylinderWinch {
    /// Build a two-cylinder winch.
    ///
    /// - `r0_m`: bare-drum radius \[m\], > 0;
    /// - `cable_diameter_m`: cable diameter \[m\], > 0;
    /// - `guide_point_m`: guide point `G` in the winch plane \[m\] from the drum
    ///   axis, `(x_w, y_w)`; must lie outside the full drum;
    /// - `layers`: capacity in layers, >= 1.
    pub fn new(
        r0_m: f64,
        cable_diameter_m: f64,
        guide_point_m: [f64; 2],
        layers: u32,
    ) -> Result<Self, WinchError> {
        let r0 = positive("r0_m", r0_m)?;
        let dc = positive("cable_diameter_m", cable_diameter_m)?;
        check_layers(layers)?;
        let r_max = r0 + layers as f64 * dc;
        let guide = Guide::new(guide_point_m, r_max)?;
        let mut w = Self {
            r0,
            dc,
            layers,
            guide,
            guide_point: guide_point_m,
            junctions: Vec::new(),
            arc_asin: Vec::new(),
            arc_q: Vec::new(),
        };
        w.arc_q = (0..=2 * layers as usize)
            .map(|j| (w.guide.dist.powi(2) - w.r_arc(j).powi(2)).sqrt())
            .collect();
        w.arc_asin = (0..=2 * layers as usize)
            .map(|j| (w.r_arc(j) / w.guide.dist).asin())
            .collect();
        w.junctions = (0..=2 * layers as usize)
            .map(|j| w.theta_of_u(j as f64 * PI, j))
            .collect();
        Ok(w)
    }

    /// The case-study winch of `model.md` section 6: `r0 = 0.0164 m`,
    /// `dc = 0.0008 m`, `G = (0, 0.12) m`, 12 layers.
    pub fn paper_default() -> Self {
        Self::new(0.0164, 0.0008, [0.0, 0.12], 12).expect("default parameters are valid")
    }

    /// Bare-drum radius `r0` \[m\].
    pub fn r0(&self) -> f64 {
        self.r0
    }

    /// Cable diameter \[m\].
    pub fn cable_diameter(&self) -> f64 {
        self.dc
    }

    /// Guide point \[m\] in the winch plane.
    pub fn guide_point(&self) -> [f64; 2] {
        self.guide_point
    }

    /// Half the cable diameter, `c` \[m\].
    fn c(&self) -> f64 {
        0.5 * self.dc
    }

    /// Radius `r_j` \[m\] of arc `j`.
    fn r_arc(&self, j: usize) -> f64 {
        self.r0 + j as f64 * self.c()
    }

    /// Moment arm and its first two `u`-derivatives on arc `j`.
    fn r_of_u(&self, u: f64, j: usize) -> (f64, f64, f64) {
        let r = self.r_arc(j);
        if j % 2 == 0 {
            (r, 0.0, 0.0)
        } else {
            let c = self.c();
            let (s, co) = u.sin_cos();
            (r + c * co, -c * s, -c * co)
        }
    }

    /// `theta(u)` on arc `j`.
    fn theta_of_u(&self, u: f64, j: usize) -> f64 {
        let off = self.arc_asin[0];
        if j % 2 == 0 {
            return u - self.arc_asin[j] + off;
        }
        let (r, _, _) = self.r_of_u(u, j);
        u - (r / self.guide.dist).asin() + off
    }

    /// Wound length at `u` on arc `j` and the cumulative length at arc start.
    fn s_of_u(&self, u: f64, j: usize) -> f64 {
        let jf = j as f64;
        PI * (jf * self.r0 + self.c() * jf * (jf - 1.0) / 2.0) + self.r_arc(j) * (u - jf * PI)
    }

    /// `u(theta)` on arc `j` with `(sin u, cos u)` (on even arcs `(0, 1)`,
    /// unused). On odd arcs: Newton on `theta(u) = u - asin(R/|G|) + off`,
    /// whose slope `1 - R_u/q` lies in `[1 - c/q, 1 + c/q]`.
    fn u_of_theta_sc(&self, theta: f64, j: usize, u_start: Option<f64>) -> (f64, f64, f64) {
        let g = self.guide.dist;
        let off = self.arc_asin[0];
        if j % 2 == 0 {
            return (theta + self.arc_asin[j] - off, 0.0, 1.0);
        }
        let c = self.c();
        let rj = self.r_arc(j);
        // The fixed point moves by at most asin(2c/|G|) over the arc from the
        // start guess, so a cold Newton needs 2-4 steps, a warm one 1.
        let mut u = u_start.unwrap_or(theta + self.arc_asin[j] - off);
        let mut last = f64::INFINITY;
        for _ in 0..12 {
            let (sn, co) = u.sin_cos();
            let r = rj + c * co;
            let ru = -c * sn;
            let q = (g * g - r * r).sqrt();
            let f = u - (r / g).asin() + off - theta;
            let du = f / (1.0 - ru / q);
            u -= du;
            // The next error is about (c/2q) du^2 <= 1e-3 du^2: below 1e-16
            // once |du| < 3e-7. Also stop at the round-off floor.
            if du.abs() <= 3e-7 || du.abs() >= last {
                let (sn, co) = rotate(sn, co, -du);
                return (u, sn, co);
            }
            last = du.abs();
        }
        let (sn, co) = u.sin_cos();
        (u, sn, co)
    }

    /// The full state at spiral parameter `u` on arc `j` (with `theta` =
    /// `theta(u)` already known).
    fn state_at_u(&self, theta: f64, u: f64, j: usize) -> WinchState {
        let (sn, co) = if j % 2 == 1 { u.sin_cos() } else { (0.0, 1.0) };
        self.state_at_u_sc(theta, u, j, (sn, co), None)
    }

    /// [`Self::state_at_u`] with `(sin u, cos u)` known and, optionally,
    /// `asin(R/|G|)` (which `theta(u)` already holds: `u + off - theta`).
    fn state_at_u_sc(
        &self,
        theta: f64,
        u: f64,
        j: usize,
        (sin_u, cos_u): (f64, f64),
        asin_r: Option<f64>,
    ) -> WinchState {
        let rj = self.r_arc(j);
        if j % 2 == 0 {
            // con: everything but the wound length is constant.
            return WinchState {
                theta,
                u,
                r: rj,
                dr: 0.0,
                ddr: 0.0,
                lw: self.arc_q[j],
                dlw: 0.0,
                ddlw: 0.0,
                gamma: self.guide.offset + self.arc_asin[j],
                dgamma: 0.0,
                s: self.s_of_u(u, j),
                ds: rj,
                dds: 0.0,
                region: Region::Con,
                arc: j,
            };
        }
        // smvar (odd arc): centre (c, 0).
        let c = self.c();
        let g = self.guide.dist;
        let (r, r_u, r_uu) = (rj + c * cos_u, -c * sin_u, -c * cos_u);
        let q = (g * g - r * r).sqrt();
        let gamma = self.guide.offset + asin_r.unwrap_or_else(|| (r / g).asin());
        // lw = -P.t + q; on odd arcs P.t = -c sin u.
        let lw = c * sin_u + q;
        // q_u = -R R_u / q.
        let q_u = -r * r_u / q;
        let q_uu = -(r_u * r_u + r * r_uu) / q - r * r * r_u * r_u / (q * q * q);
        let (lw_u, lw_uu) = (c * cos_u + q_u, -c * sin_u + q_uu);
        // theta_u = 1 - R_u/q, theta_uu = -(R_uu/q + R R_u^2/q^3).
        let th_u = 1.0 - r_u / q;
        let th_uu = -(r_uu / q + r * r_u * r_u / (q * q * q));
        let d1 = |x_u: f64| x_u / th_u;
        let d2 = |x_u: f64, x_uu: f64| (x_uu * th_u - x_u * th_uu) / (th_u * th_u * th_u);
        WinchState {
            theta,
            u,
            r,
            dr: d1(r_u),
            ddr: d2(r_u, r_uu),
            lw,
            dlw: d1(lw_u),
            ddlw: d2(lw_u, lw_uu),
            gamma,
            dgamma: d1(r_u) / q,
            s: self.s_of_u(u, j),
            ds: d1(rj),
            dds: d2(rj, 0.0),
            region: Region::Smvar,
            arc: j,
        }
    }
}

impl Winch for TwoCylinderWinch {
    fn kind(&self) -> &'static str {
        "two-cylinder"
    }

    fn theta_max(&self) -> f64 {
        *self.junctions.last().expect("at least one layer")
    }

    fn layers(&self) -> u32 {
        self.layers
    }

    fn n_arcs(&self) -> usize {
        2 * self.layers as usize
    }

    fn arc_start(&self, arc: usize) -> f64 {
        self.junctions[arc]
    }

    fn eval_on_arc(&self, theta: f64, arc: usize) -> WinchState {
        let (u, sn, co) = self.u_of_theta_sc(theta, arc, None);
        let asin_r = u + self.arc_asin[0] - theta;
        self.state_at_u_sc(theta, u, arc, (sn, co), Some(asin_r))
    }

    fn eval_on_arc_near(&self, theta: f64, arc: usize, hint: &WinchState) -> WinchState {
        // d u/d theta = 1/theta_u = ds/dtheta / r_j: predict u linearly.
        let start =
            (hint.arc == arc).then(|| hint.u + (theta - hint.theta) * hint.ds / self.r_arc(arc));
        let (u, sn, co) = self.u_of_theta_sc(theta, arc, start);
        // At the converged u, theta = u - asin(R/|G|) + off holds.
        let asin_r = u + self.arc_asin[0] - theta;
        self.state_at_u_sc(theta, u, arc, (sn, co), Some(asin_r))
    }

    /// Newton in the spiral parameter `u` (no inner inversion of
    /// `theta(u)`): exact accounting `s(u) + lw(u) = len`, paper accounting
    /// `theta(u) R(u) + lw(u) = len`.
    fn solve_taken_up_on_arc(
        &self,
        len: f64,
        acc: Accounting,
        arc: usize,
        hint: &WinchState,
    ) -> Option<WinchState> {
        let j = arc;
        if j >= self.n_arcs() || !len.is_finite() {
            return None;
        }
        let g = self.guide.dist;
        let off = self.arc_asin[0];
        let rj = self.r_arc(j);
        let odd = j % 2 == 1;
        let mut u = if hint.arc == j {
            // Predict from the hint: d(w + lw)/du = B dtheta/du = B r_j / s'.
            let slope = hint.b(acc) * rj / hint.ds;
            hint.u + (len - hint.taken_up(acc)) / slope
        } else {
            hint.theta + self.arc_asin[j] - off
        };
        let mut sc = (0.0, 1.0);
        if !odd && acc == Accounting::Exact {
            // s is linear and lw constant on a con arc.
            let lw = self.arc_q[j];
            u = j as f64 * PI + (len - lw - self.s_of_u(j as f64 * PI, j)) / rj;
        } else {
            let c = self.c();
            let mut converged = false;
            for _ in 0..20 {
                let (sn, co) = if odd { u.sin_cos() } else { (0.0, 1.0) };
                sc = (sn, co);
                let (r, r_u) = if odd {
                    (rj + c * co, -c * sn)
                } else {
                    (rj, 0.0)
                };
                let q = (g * g - r * r).sqrt();
                let (lw, lw_u) = if odd {
                    (c * sn + q, c * co - r * r_u / q)
                } else {
                    (q, 0.0)
                };
                let (f, f_u) = match acc {
                    Accounting::Exact => (self.s_of_u(u, j) + lw - len, rj + lw_u),
                    Accounting::Paper => {
                        let asin_r = if odd {
                            (r / g).asin()
                        } else {
                            self.arc_asin[j]
                        };
                        let th = u - asin_r + off;
                        let th_u = 1.0 - r_u / q;
                        (th * r + lw - len, th_u * r + th * r_u + lw_u)
                    }
                };
                let du = f / f_u;
                u -= du;
                // Quadratic convergence: the next error is about K du^2 with
                // K = |f_uu / 2 f_u| < 0.2 (exact: c/2r_j; paper: ~theta c/2R),
                // so |du| < 3e-8 leaves an error below 2e-16.
                if du.abs() <= 3e-8 {
                    converged = true;
                    sc = rotate(sc.0, sc.1, -du);
                    break;
                }
            }
            if !converged {
                return None;
            }
        }
        let (lo, hi) = (j as f64 * PI, (j + 1) as f64 * PI);
        let tol = 1e-12;
        if !(u >= lo - tol && u <= hi + tol) {
            return None;
        }
        if !odd {
            return Some(self.state_at_u(self.theta_of_u(u, j), u, j));
        }
        let asin_r = ((rj + self.c() * sc.1) / g).asin();
        let theta = u - asin_r + off;
        Some(self.state_at_u_sc(theta, u, j, sc, Some(asin_r)))
    }

    fn theta_from_wound(&self, s: f64) -> Result<f64, WinchError> {
        let s_max = self.s_of_u(self.n_arcs() as f64 * PI, self.n_arcs() - 1);
        if !s.is_finite() || !(0.0..=s_max).contains(&s) {
            return Err(WinchError::LengthOutOfRange {
                what: "wound length",
                value: s,
                min: 0.0,
                max: s_max,
            });
        }
        // Arc containing s: the largest j with S_j <= s.
        let mut j = 0;
        while j + 1 < self.n_arcs() && self.s_of_u((j + 1) as f64 * PI, j + 1) <= s {
            j += 1;
        }
        let u = j as f64 * PI + (s - self.s_of_u(j as f64 * PI, j)) / self.r_arc(j);
        Ok(self.theta_of_u(u, j))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn w() -> TwoCylinderWinch {
        TwoCylinderWinch::paper_default()
    }

    #[test]
    fn layer_radii_match_the_paper() {
        let w = w();
        // Even arcs 2, 4 carry the paper's 0.0172 m and 0.018 m layers.
        for (arc, r) in [(0, 0.0164), (2, 0.0172), (4, 0.0180), (6, 0.0188)] {
            let th = 0.5 * (w.arc_start(arc) + w.arc_start(arc + 1));
            let st = w.eval(th).unwrap();
            assert_eq!(st.region, Region::Con);
            assert!((st.r - r).abs() < 1e-12, "arc {arc}: R = {}", st.r);
            assert_eq!(st.dr, 0.0);
        }
    }

    #[test]
    fn spiral_is_continuous_at_junctions() {
        // P(u) from both arcs agrees at u = j pi.
        let w = w();
        for j in 1..w.n_arcs() {
            let u = j as f64 * PI;
            let p = |arc: usize| {
                let cx = if arc % 2 == 1 { w.c() } else { 0.0 };
                let r = w.r_arc(arc);
                (cx + r * u.cos(), r * u.sin())
            };
            let (a, b) = (p(j - 1), p(j));
            assert!((a.0 - b.0).abs() < 1e-15 && (a.1 - b.1).abs() < 1e-15);
            assert!((w.s_of_u(u, j - 1) - w.s_of_u(u, j)).abs() < 1e-15);
        }
    }

    #[test]
    fn wound_length_round_trip() {
        let w = w();
        for s in [0.0, 0.01, 0.241903, 0.256180, 0.5, 1.0] {
            let th = w.theta_from_wound(s).unwrap();
            let st = w.eval(th).unwrap();
            assert!((st.s - s).abs() < 1e-12, "s = {s}: got {}", st.s);
        }
        // Case-study calibration: winch 1 starts on the 0.018 m con layer.
        let st = w.eval(w.theta_from_wound(0.256180).unwrap()).unwrap();
        assert_eq!(st.region, Region::Con);
        assert!((st.r - 0.018).abs() < 1e-12);
    }

    #[test]
    fn out_of_range_is_an_error_with_numbers() {
        let w = w();
        let e = w.eval(-0.1).unwrap_err();
        assert!(matches!(e, WinchError::BelowAttachment { theta } if theta == -0.1));
        assert!(e.to_string().contains("-0.1"));
        let e = w.eval(w.theta_max() + 1.0).unwrap_err();
        assert!(matches!(e, WinchError::OverCapacity { layers: 12, .. }));
        assert!(w.eval(f64::NAN).is_err());
        assert!(w.theta_from_wound(-1e-3).is_err());
        assert!(w.theta_from_wound(100.0).is_err());
    }

    #[test]
    fn bad_parameters_name_the_key() {
        let e = TwoCylinderWinch::new(0.0164, -0.001, [0.0, 0.12], 12).unwrap_err();
        assert_eq!(
            e.to_string(),
            "cable_diameter_m must be finite and > 0, got -0.001"
        );
        let e = TwoCylinderWinch::new(f64::NAN, 0.0008, [0.0, 0.12], 12).unwrap_err();
        assert!(e.to_string().starts_with("r0_m"));
        let e = TwoCylinderWinch::new(0.0164, 0.0008, [0.0, 0.02], 12).unwrap_err();
        assert!(matches!(e, WinchError::GuideInsideDrum { .. }), "{e}");
        assert!(TwoCylinderWinch::new(0.0164, 0.0008, [0.0, 0.12], 0).is_err());
    }

    fn arc_interior(w: &TwoCylinderWinch, arc: usize, f: f64) -> f64 {
        w.arc_start(arc) + f * (w.arc_start(arc + 1) - w.arc_start(arc))
    }

    proptest! {
        #[test]
        fn exact_identity_d_s_plus_lw_is_r(arc in 0usize..16, f in 0.0..1.0f64) {
            let w = w();
            let st = w.eval_on_arc(arc_interior(&w, arc, f), arc);
            prop_assert!((st.ds + st.dlw - st.r).abs() <= 1e-9 * st.r);
            prop_assert!((st.b(Accounting::Exact) - st.r).abs() <= 1e-9 * st.r);
        }

        #[test]
        fn derivatives_match_finite_differences(arc in 0usize..16, f in 0.05..0.95f64) {
            let w = w();
            let th = arc_interior(&w, arc, f);
            let h = 1e-5;
            let a = w.eval_on_arc(th - h, arc);
            let b = w.eval_on_arc(th + h, arc);
            let st = w.eval_on_arc(th, arc);
            let fd = |x: f64, y: f64| (y - x) / (2.0 * h);
            prop_assert!((fd(a.r, b.r) - st.dr).abs() < 1e-9);
            prop_assert!((fd(a.dr, b.dr) - st.ddr).abs() < 1e-8);
            prop_assert!((fd(a.lw, b.lw) - st.dlw).abs() < 1e-9);
            prop_assert!((fd(a.dlw, b.dlw) - st.ddlw).abs() < 1e-8);
            prop_assert!((fd(a.s, b.s) - st.ds).abs() < 1e-9);
            prop_assert!((fd(a.gamma, b.gamma) - st.dgamma).abs() < 1e-8);
            prop_assert!((fd(a.ds, b.ds) - st.dds).abs() < 1e-8);
        }

        #[test]
        fn warm_started_eval_is_the_same(arc in 0usize..24, f in 0.0..1.0f64, df in -0.05..0.05f64) {
            let w = w();
            let th = arc_interior(&w, arc, f);
            let hint = w.eval_on_arc(arc_interior(&w, arc, (f + df).clamp(0.0, 1.0)), arc);
            let a = w.eval_on_arc(th, arc);
            let b = w.eval_on_arc_near(th, arc, &hint);
            prop_assert!((a.u - b.u).abs() < 4.0 * f64::EPSILON * a.u.max(1.0) && (a.r - b.r).abs() < 1e-16);
        }

        #[test]
        fn u_theta_round_trip(arc in 0usize..24, f in 0.0..1.0f64) {
            let w = w();
            let th = arc_interior(&w, arc, f);
            let st = w.eval_on_arc(th, arc);
            prop_assert!((w.theta_of_u(st.u, arc) - th).abs() < 1e-13);
        }

        #[test]
        fn arc_solver_agrees_with_the_global_inverse(theta in 0.0..70.0f64, dg in -0.3..0.3f64) {
            let w = w();
            for acc in [Accounting::Exact, Accounting::Paper] {
                let st = w.eval(theta).unwrap();
                let len = st.taken_up(acc);
                let hint = w.eval((theta + dg).clamp(0.0, w.theta_max())).unwrap();
                let got = w.solve_taken_up_on_arc(len, acc, st.arc, &hint);
                let got = got.expect("root is on this arc");
                prop_assert!((got.theta - theta).abs() < 1e-11, "{:?}: {} vs {}", acc, got.theta, theta);
                prop_assert!((got.taken_up(acc) - len).abs() < 1e-13);
                // A neighbouring arc does not claim the root (away from junctions).
                let (lo, hi) = (w.arc_start(st.arc), w.arc_start(st.arc + 1));
                if theta - lo > 1e-3 && hi - theta > 1e-3 {
                    prop_assert!(w.solve_taken_up_on_arc(len, acc, st.arc + 1, &st).is_none());
                }
            }
        }

        #[test]
        fn taken_up_inverts_for_both_accountings(theta in 0.0..70.0f64) {
            let w = w();
            for acc in [Accounting::Exact, Accounting::Paper] {
                let len = w.eval(theta).unwrap().taken_up(acc);
                let back = w.theta_from_taken_up(len, acc).unwrap();
                prop_assert!((back - theta).abs() < 1e-9, "{:?}: {} vs {}", acc, back, theta);
            }
        }
    }

    #[test]
    fn junctions_are_c1_in_r_and_gamma_with_lw_s_kinks() {
        let w = w();
        let c = 0.5 * w.cable_diameter();
        for j in 1..w.n_arcs() {
            let th = w.arc_start(j);
            let lo = w.eval_on_arc(th, j - 1);
            let hi = w.eval_on_arc(th, j);
            // R, gamma, lw, s continuous.
            assert!((lo.r - hi.r).abs() < 1e-14, "R jumps at {j}");
            assert!((lo.gamma - hi.gamma).abs() < 1e-12);
            assert!((lo.lw - hi.lw).abs() < 1e-14);
            assert!((lo.s - hi.s).abs() < 1e-14);
            // R and gamma have continuous slope (zero at both ends of smvar).
            assert!(lo.dr.abs() < 1e-15 && hi.dr.abs() < 1e-15);
            assert!((lo.dgamma - hi.dgamma).abs() < 1e-15);
            // lw and s slopes jump by -c and +c; their sum does not.
            assert!((hi.dlw - lo.dlw + c).abs() < 1e-12, "lw' jump at {j}");
            assert!((hi.ds - lo.ds - c).abs() < 1e-12, "s' jump at {j}");
            assert!(((hi.ds + hi.dlw) - (lo.ds + lo.dlw)).abs() < 1e-14);
        }
    }

    #[test]
    fn smvar_radius_rises_between_neighbouring_layers() {
        let w = w();
        let a = w.eval_on_arc(w.arc_start(5), 5);
        let m = w.eval_on_arc(arc_interior(&w, 5, 0.5), 5);
        let b = w.eval_on_arc(w.arc_start(6), 5);
        assert!((a.r - 0.0180).abs() < 1e-12 && (b.r - 0.0188).abs() < 1e-12);
        assert!(m.r > a.r && m.r < b.r && m.dr > 0.0);
        // lw falls as the cable winds onto a larger radius.
        assert!(b.lw < a.lw);
    }
}
