//! The single-layer drum (von Zitzewitz et al.): `R`, `lw` and `gamma` are
//! constant, `s = r0 theta`.

use super::{positive, Guide, Region, Winch, WinchError, WinchState};
use std::f64::consts::TAU;

/// A drum that winds one layer (it translates along its axis as it turns),
/// so the moment arm never changes.
#[derive(Debug, Clone, PartialEq)]
pub struct SingleLayerDrum {
    r0: f64,
    turns: u32,
    /// The constant `gamma` \[rad\] and free length `lw` \[m\] at `r0`
    /// (the guide's, computed once).
    gamma: f64,
    lw: f64,
}

impl SingleLayerDrum {
    /// Build a single-layer drum: cable-centreline radius `r0_m` \[m\], guide
    /// point \[m\] in the winch plane and capacity in turns.
    pub fn new(r0_m: f64, guide_point_m: [f64; 2], turns: u32) -> Result<Self, WinchError> {
        let r0 = positive("r0_m", r0_m)?;
        if turns == 0 || turns > 1_000_000 {
            return Err(WinchError::InvalidParameter {
                name: "layers",
                requirement: "between 1 and 1000000 (turns of the single layer)",
                value: turns as f64,
            });
        }
        let guide = Guide::new(guide_point_m, r0)?;
        let (gamma, _, lw) = guide.gamma(r0);
        Ok(Self {
            r0,
            turns,
            gamma,
            lw,
        })
    }
}

impl Winch for SingleLayerDrum {
    fn kind(&self) -> &'static str {
        "single-layer"
    }

    fn theta_max(&self) -> f64 {
        TAU * self.turns as f64
    }

    fn layers(&self) -> u32 {
        self.turns
    }

    fn n_arcs(&self) -> usize {
        1
    }

    fn arc_start(&self, arc: usize) -> f64 {
        if arc == 0 {
            0.0
        } else {
            self.theta_max()
        }
    }

    /// `w + lw = r0 theta + lw` under both accountings (`s = theta R`).
    fn theta_of_taken_up_linear(&self, len: f64, _acc: super::Accounting) -> Option<f64> {
        Some((len - self.lw) / self.r0)
    }

    fn eval_on_arc(&self, theta: f64, _arc: usize) -> WinchState {
        let (gamma, q) = (self.gamma, self.lw);
        WinchState {
            theta,
            u: theta,
            r: self.r0,
            dr: 0.0,
            ddr: 0.0,
            lw: q,
            dlw: 0.0,
            ddlw: 0.0,
            gamma,
            dgamma: 0.0,
            s: self.r0 * theta,
            ds: self.r0,
            dds: 0.0,
            region: Region::Con,
            arc: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::winch::Accounting;

    #[test]
    fn accountings_coincide() {
        let d = SingleLayerDrum::new(0.018, [0.0, 0.12], 20).unwrap();
        for th in [0.0, 1.0, 10.0, 50.0] {
            let st = d.eval(th).unwrap();
            assert_eq!(st.w(Accounting::Exact), st.w(Accounting::Paper));
            assert_eq!(st.b(Accounting::Exact), st.b(Accounting::Paper));
            assert_eq!(st.r, 0.018);
        }
        assert!(d.eval(-1.0).is_err());
    }
}
