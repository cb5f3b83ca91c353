//! The standard circular multi-layer drum, for contrast (`model.md` section 2).
//!
//! One groove, radial layers, one turn per layer: on layer `k` the moment arm
//! is `R_k = r0 + k dc`, constant, and the free length `lw = sqrt(|G|^2 - R^2)`
//! is constant too. At each layer change `R`, `lw` and `gamma` jump: this is the
//! "jumpy" winch that the paper rejects. The wound length `s` is continuous.

use super::{check_layers, positive, Guide, Region, Winch, WinchError, WinchState};
use std::f64::consts::TAU;

/// Standard circular drum wound in radial layers of one turn each.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiLayerDrum {
    r0: f64,
    dc: f64,
    layers: u32,
    guide: Guide,
}

impl MultiLayerDrum {
    /// Build a multi-layer drum: first-layer radius `r0_m` \[m\] (cable
    /// centreline), cable diameter \[m\], guide point \[m\] in the winch plane and
    /// capacity in layers.
    pub fn new(
        r0_m: f64,
        cable_diameter_m: f64,
        guide_point_m: [f64; 2],
        layers: u32,
    ) -> Result<Self, WinchError> {
        let r0 = positive("r0_m", r0_m)?;
        let dc = positive("cable_diameter_m", cable_diameter_m)?;
        check_layers(layers)?;
        let guide = Guide::new(guide_point_m, r0 + layers as f64 * dc)?;
        Ok(Self {
            r0,
            dc,
            layers,
            guide,
        })
    }

    /// Moment arm of layer `k` \[m\].
    pub fn layer_radius(&self, k: usize) -> f64 {
        self.r0 + k as f64 * self.dc
    }

    fn s_at_layer_start(&self, k: usize) -> f64 {
        let kf = k as f64;
        TAU * (kf * self.r0 + self.dc * kf * (kf - 1.0) / 2.0)
    }
}

impl Winch for MultiLayerDrum {
    fn kind(&self) -> &'static str {
        "multilayer"
    }

    fn theta_max(&self) -> f64 {
        TAU * self.layers as f64
    }

    fn layers(&self) -> u32 {
        self.layers
    }

    fn n_arcs(&self) -> usize {
        self.layers as usize
    }

    fn arc_start(&self, arc: usize) -> f64 {
        TAU * arc as f64
    }

    fn eval_on_arc(&self, theta: f64, arc: usize) -> WinchState {
        let r = self.layer_radius(arc);
        let (gamma, _, q) = self.guide.gamma(r);
        WinchState {
            theta,
            u: theta,
            r,
            dr: 0.0,
            ddr: 0.0,
            lw: q,
            dlw: 0.0,
            ddlw: 0.0,
            gamma,
            dgamma: 0.0,
            s: self.s_at_layer_start(arc) + r * (theta - self.arc_start(arc)),
            ds: r,
            dds: 0.0,
            region: Region::Con,
            arc,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::winch::Accounting;

    fn drum() -> MultiLayerDrum {
        MultiLayerDrum::new(0.0164, 0.0008, [0.0, 0.12], 12).unwrap()
    }

    #[test]
    fn radius_jumps_by_one_diameter_per_layer() {
        let d = drum();
        for k in 1..d.n_arcs() {
            let th = d.arc_start(k);
            let lo = d.eval_on_arc(th, k - 1);
            let hi = d.eval(th).unwrap();
            assert_eq!(hi.arc, k);
            assert!((hi.r - lo.r - 0.0008).abs() < 1e-15);
            assert!(hi.lw < lo.lw, "lw jumps down as R jumps up");
            assert!((hi.s - lo.s).abs() < 1e-14, "wound length is continuous");
        }
    }

    #[test]
    fn wound_length_inverts() {
        let d = drum();
        for s in [0.0, 0.1, 0.25618, 0.9] {
            let th = d.theta_from_wound(s).unwrap();
            assert!((d.eval(th).unwrap().s - s).abs() < 1e-12);
        }
        // lw jumps down at a layer change, so `s + lw` is not monotone there:
        // a length just below the jump is reached on the lower layer, just
        // before the junction. The inverse must still hit the target.
        let th = d.arc_start(3);
        let below = d.eval_on_arc(th, 2).taken_up(Accounting::Exact);
        let above = d.eval(th).unwrap().taken_up(Accounting::Exact);
        assert!(above < below, "precondition: w + lw jumps down");
        let mid = 0.5 * (below + above);
        let back = d.theta_from_taken_up(mid, Accounting::Exact).unwrap();
        let got = d.eval(back).unwrap().taken_up(Accounting::Exact);
        assert!((got - mid).abs() < 1e-12, "{got} vs {mid}");
        assert!(back < th && th - back < 1e-2);
    }
}
