//! Winches: the drum geometry that maps the winch angle `theta` to the moment
//! arm `R`, the free cable length `lw`, the inclination `gamma` and the wound
//! length `s`.
//!
//! Every drum implements [`Winch`]. Everything above this module (kinematics,
//! dynamics, simulation) sees a drum only through that trait.
//!
//! Conventions (see `docs/model.md`, section 2):
//! - `theta` \[rad\] is the winch angle measured from the cable's attachment
//!   point; it grows as cable is wound on. `theta = 0` means fully unwound.
//! - A drum is a sequence of *arcs* (index `arc`). On each arc the geometry is
//!   an analytic function of `theta`; arcs meet at *junctions*, where some
//!   derivatives jump. [`Winch::eval_on_arc`] evaluates one arc's formulas, also
//!   a little beyond its ends, so that an integrator can hold the arc fixed over
//!   a step and switch it at a located event.

mod multilayer;
mod single_layer;
mod two_cylinder;

pub use multilayer::MultiLayerDrum;
pub use single_layer::SingleLayerDrum;
pub use two_cylinder::TwoCylinderWinch;

use serde::{Deserialize, Serialize};

/// `v` for a message: 6 significant digits, or 3 in exponent form below
/// 1e-4 (a round-off angle prints as `-1.400e-15`, not 17 digits).
fn short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        format!("{v}")
    } else if v.abs() < 1e-4 {
        format!("{v:.3e}")
    } else {
        let decimals = (5 - v.abs().log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    }
}

/// Errors of winch geometry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WinchError {
    /// A construction parameter is out of range.
    #[error("{name} must be {requirement}, got {value}")]
    InvalidParameter {
        /// Parameter name (the TOML key, without the winch index).
        name: &'static str,
        /// What the value must satisfy.
        requirement: &'static str,
        /// The value that was given.
        value: f64,
    },
    /// The guide point lies inside the fully wound drum.
    #[error(
        "guide point at {} m from the drum axis lies inside the drum \
         (outermost moment arm {} m); it must be farther out",
        short(*guide_m),
        short(*r_max_m)
    )]
    GuideInsideDrum {
        /// Distance of the guide point from the axis \[m\].
        guide_m: f64,
        /// Largest moment arm of the full drum \[m\].
        r_max_m: f64,
    },
    /// The angle is below the attachment point: the cable would be more than
    /// fully unwound.
    #[error(
        "winch angle {} rad is below the attachment point (theta >= 0): the cable is fully unwound",
        short(*theta)
    )]
    BelowAttachment {
        /// The requested angle \[rad\].
        theta: f64,
    },
    /// The angle asks for more cable than the drum holds.
    #[error(
        "winch angle {} rad exceeds the drum capacity ({} rad, {layers} layers)",
        short(*theta),
        short(*theta_max)
    )]
    OverCapacity {
        /// The requested angle \[rad\].
        theta: f64,
        /// The largest angle the drum holds \[rad\].
        theta_max: f64,
        /// Capacity in layers.
        layers: u32,
    },
    /// A wound or cable length is outside what the drum can represent.
    #[error(
        "{what} = {} m is outside the drum's range [{}, {}] m",
        short(*value),
        short(*min),
        short(*max)
    )]
    LengthOutOfRange {
        /// Which length (`wound length`, `w + lw`).
        what: &'static str,
        /// The requested length \[m\].
        value: f64,
        /// Smallest representable value \[m\].
        min: f64,
        /// Largest representable value \[m\].
        max: f64,
    },
    /// A non-finite input.
    #[error("{what} is not finite ({value})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Its value.
        value: f64,
    },
}

/// The two areas of the paper's winch: constant radius (`con`) and smoothly
/// variable radius (`smvar`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Region {
    /// Constant moment arm: `R`, `lw` and `gamma` are constant.
    Con,
    /// Smoothly varying moment arm.
    Smvar,
}

impl Region {
    /// The paper's name of the region: `con` or `smvar`.
    pub fn as_str(self) -> &'static str {
        match self {
            Region::Con => "con",
            Region::Smvar => "smvar",
        }
    }
}

impl std::fmt::Display for Region {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Wound-length accounting of the cable-length bookkeeping
/// `rho_i(p) + w_i(theta_i) + lw_i(theta_i) = L_i` (`model.md` section 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Accounting {
    /// `w = s(theta)`, the arc length wound on the profile (the default).
    #[default]
    Exact,
    /// `w = theta * R(theta)`, the paper's eq. (11)-(13).
    Paper,
}

impl Accounting {
    /// Name used in scenarios and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Accounting::Exact => "exact",
            Accounting::Paper => "paper",
        }
    }
}

/// The geometry of a drum at one angle. All derivatives are with respect to
/// `theta`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WinchState {
    /// Winch angle \[rad\] from the attachment point.
    pub theta: f64,
    /// Spiral parameter `u` \[rad\] of the cable's leaving point.
    pub u: f64,
    /// Moment arm `R` \[m\]: distance from the axis to the free cable line.
    pub r: f64,
    /// `dR/dtheta` [m/rad].
    pub dr: f64,
    /// `d^2R/dtheta^2` [m/rad^2].
    pub ddr: f64,
    /// Free cable length `lw` \[m\] from the drum to the guide point.
    pub lw: f64,
    /// `dlw/dtheta` [m/rad].
    pub dlw: f64,
    /// `d^2lw/dtheta^2` [m/rad^2].
    pub ddlw: f64,
    /// Inclination `gamma` \[rad\] of the free cable to the winch's `y_w` axis.
    pub gamma: f64,
    /// `dgamma/dtheta` \[1\].
    pub dgamma: f64,
    /// Wound length `s` \[m\] (arc length of cable on the drum).
    pub s: f64,
    /// `ds/dtheta` [m/rad].
    pub ds: f64,
    /// `d^2s/dtheta^2` [m/rad^2].
    pub dds: f64,
    /// Region (`con` or `smvar`).
    pub region: Region,
    /// Arc index (for the two-cylinder winch, `floor(u/pi)`; for the
    /// multi-layer drum, the layer).
    pub arc: usize,
}

impl WinchState {
    /// Wound length `w` \[m\] under an accounting.
    pub fn w(&self, acc: Accounting) -> f64 {
        match acc {
            Accounting::Exact => self.s,
            Accounting::Paper => self.theta * self.r,
        }
    }

    /// `B = d(w + lw)/dtheta` [m/rad] under an accounting. For
    /// [`Accounting::Exact`] this equals `R` (exactly, for the two-cylinder
    /// winch); for [`Accounting::Paper`] it is `R + theta R' + lw'` (eq. 21-23).
    pub fn b(&self, acc: Accounting) -> f64 {
        match acc {
            Accounting::Exact => self.ds + self.dlw,
            Accounting::Paper => self.r + self.theta * self.dr + self.dlw,
        }
    }

    /// `dB/dtheta` [m/rad^2] under an accounting.
    pub fn db(&self, acc: Accounting) -> f64 {
        match acc {
            Accounting::Exact => self.dds + self.ddlw,
            Accounting::Paper => 2.0 * self.dr + self.theta * self.ddr + self.ddlw,
        }
    }

    /// Cable taken up by the winch, `w + lw` \[m\], under an accounting.
    pub fn taken_up(&self, acc: Accounting) -> f64 {
        self.w(acc) + self.lw
    }
}

/// A winch drum. Implementations: [`TwoCylinderWinch`], [`MultiLayerDrum`],
/// [`SingleLayerDrum`].
pub trait Winch: std::fmt::Debug + Send + Sync {
    /// Short kind name (`two-cylinder`, `multilayer`, `single-layer`).
    fn kind(&self) -> &'static str;

    /// Largest angle the drum holds \[rad\].
    fn theta_max(&self) -> f64;

    /// Capacity in layers.
    fn layers(&self) -> u32;

    /// Number of arcs of the drum.
    fn n_arcs(&self) -> usize;

    /// Angle of the junction at the start of `arc` \[rad\]; `arc_start(0) == 0`
    /// and `arc_start(n_arcs()) == theta_max()`.
    fn arc_start(&self, arc: usize) -> f64;

    /// Evaluate the formulas of `arc` at `theta`. `theta` may lie slightly
    /// outside the arc; the arc's analytic formulas are then extended. No range
    /// check is done beyond finiteness of the result.
    fn eval_on_arc(&self, theta: f64, arc: usize) -> WinchState;

    /// The arc that contains `theta` (the upper arc at a junction).
    fn arc_of(&self, theta: f64) -> Result<usize, WinchError> {
        self.check_theta(theta)?;
        let n = self.n_arcs();
        // Binary search over the monotone junction angles.
        let (mut lo, mut hi) = (0usize, n);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.arc_start(mid) <= theta {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(lo)
    }

    /// Check that `theta` is finite and within `[0, theta_max]`.
    fn check_theta(&self, theta: f64) -> Result<(), WinchError> {
        if !theta.is_finite() {
            return Err(WinchError::NonFinite {
                what: "winch angle",
                value: theta,
            });
        }
        if theta < 0.0 {
            return Err(WinchError::BelowAttachment { theta });
        }
        if theta > self.theta_max() {
            return Err(WinchError::OverCapacity {
                theta,
                theta_max: self.theta_max(),
                layers: self.layers(),
            });
        }
        Ok(())
    }

    /// Evaluate the geometry at `theta` \[rad\], with a range check.
    fn eval(&self, theta: f64) -> Result<WinchState, WinchError> {
        let arc = self.arc_of(theta)?;
        Ok(self.eval_on_arc(theta, arc))
    }

    /// [`Winch::eval_on_arc`] warm-started from a nearby state `hint` (for
    /// example the previous evaluation). Same result; implementations whose
    /// `theta -> u` map needs an inner solve use the hint to start it.
    fn eval_on_arc_near(&self, theta: f64, arc: usize, hint: &WinchState) -> WinchState {
        let _ = hint;
        self.eval_on_arc(theta, arc)
    }

    /// Solve `w + lw = len` \[m\] under `acc` on one `arc`, by Newton from the
    /// nearby state `hint`. `None` when the root is not on this arc or Newton
    /// fails; callers then try a neighbouring arc or
    /// [`Winch::theta_from_taken_up`]. Used for warm-started inverse
    /// kinematics in the simulation loop.
    fn solve_taken_up_on_arc(
        &self,
        len: f64,
        acc: Accounting,
        arc: usize,
        hint: &WinchState,
    ) -> Option<WinchState> {
        if arc >= self.n_arcs() {
            return None;
        }
        let (lo, hi) = (self.arc_start(arc), self.arc_start(arc + 1));
        if let Some(th) = self.theta_of_taken_up_linear(len, acc) {
            let tol = 1e-12;
            return (th >= lo - tol && th <= hi + tol).then(|| self.eval_on_arc(th, arc));
        }
        let mut th = hint.theta.clamp(lo, hi);
        for _ in 0..30 {
            let st = self.eval_on_arc(th, arc);
            let f = st.taken_up(acc) - len;
            let d = st.b(acc);
            if !(d > 0.0) {
                return None;
            }
            let dth = f / d;
            th -= dth;
            if dth.abs() <= 1e-14 * (1.0 + th.abs()) {
                let tol = 1e-12;
                return (th >= lo - tol && th <= hi + tol).then(|| self.eval_on_arc(th, arc));
            }
        }
        None
    }

    /// The angle at which `w + lw = len` \[m\] under `acc` in closed form,
    /// for a drum on which `w + lw` is linear in `theta` (the single-layer
    /// drum); `None` (the default) where it is not, and the callers iterate.
    fn theta_of_taken_up_linear(&self, len: f64, acc: Accounting) -> Option<f64> {
        let _ = (len, acc);
        None
    }

    /// Invert the wound length: the angle at which `s(theta) = s` \[m\].
    fn theta_from_wound(&self, s: f64) -> Result<f64, WinchError> {
        invert_monotone(self, s, "wound length", |st| st.s, |st| st.ds)
    }

    /// Invert the taken-up length: the angle at which `w + lw = len` \[m\]
    /// under `acc`. Where the function jumps (the multi-layer drum), a value
    /// inside the jump maps to the junction angle.
    fn theta_from_taken_up(&self, len: f64, acc: Accounting) -> Result<f64, WinchError> {
        invert_monotone(self, len, "w + lw", |st| st.taken_up(acc), |st| st.b(acc))
    }
}

/// Safeguarded Newton (bisection fallback) for a monotone increasing function
/// of `theta` over `[0, theta_max]`.
fn invert_monotone<W: Winch + ?Sized>(
    winch: &W,
    target: f64,
    what: &'static str,
    f: impl Fn(&WinchState) -> f64,
    df: impl Fn(&WinchState) -> f64,
) -> Result<f64, WinchError> {
    if !target.is_finite() {
        return Err(WinchError::NonFinite {
            what,
            value: target,
        });
    }
    let (mut lo, mut hi) = (0.0, winch.theta_max());
    let f_lo = f(&winch.eval(lo)?);
    let f_hi = f(&winch.eval(hi)?);
    if target < f_lo || target > f_hi {
        return Err(WinchError::LengthOutOfRange {
            what,
            value: target,
            min: f_lo,
            max: f_hi,
        });
    }
    // Start from the linear interpolate.
    let mut x = lo + (hi - lo) * (target - f_lo) / (f_hi - f_lo);
    let tol = 1e-14 * (1.0 + winch.theta_max());
    for _ in 0..200 {
        let st = winch.eval(x)?;
        let r = f(&st) - target;
        if r == 0.0 {
            return Ok(x);
        }
        if r < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let d = df(&st);
        let mut next = x - r / d;
        if !(d > 0.0 && next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - x).abs() <= tol || hi - lo <= tol {
            return Ok(next);
        }
        x = next;
    }
    Ok(x)
}

/// Capacity of a layered drum: 1 to 10000 layers.
pub(crate) fn check_layers(layers: u32) -> Result<(), WinchError> {
    if layers == 0 || layers > 10_000 {
        return Err(WinchError::InvalidParameter {
            name: "layers",
            requirement: "between 1 and 10000",
            value: layers as f64,
        });
    }
    Ok(())
}

/// A checked, strictly positive, finite parameter.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, WinchError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(WinchError::InvalidParameter {
            name,
            requirement: "finite and > 0",
            value,
        })
    }
}

/// The guide point's position in the winch plane: distance from the axis \[m\]
/// and its angle to `y_w` \[rad\]; the inclination of a free cable with moment
/// arm `R` is `gamma = offset + asin(R/|G|)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Guide {
    /// `|G|` \[m\].
    pub dist: f64,
    /// Angle of `G` from `y_w` towards `-x_w` \[rad\] (0 for the defaults).
    pub offset: f64,
}

impl Guide {
    pub(crate) fn new(g: [f64; 2], r_max: f64) -> Result<Self, WinchError> {
        for v in g {
            if !v.is_finite() {
                return Err(WinchError::NonFinite {
                    what: "guide point",
                    value: v,
                });
            }
        }
        let dist = (g[0] * g[0] + g[1] * g[1]).sqrt();
        if dist <= r_max {
            return Err(WinchError::GuideInsideDrum {
                guide_m: dist,
                r_max_m: r_max,
            });
        }
        // Angle from +y_w, positive towards -x_w (counter-clockwise).
        let offset = (-g[0]).atan2(g[1]);
        Ok(Self { dist, offset })
    }

    /// `gamma`, `dgamma/dR` and `sqrt(|G|^2 - R^2)` for a moment arm `r`.
    pub(crate) fn gamma(&self, r: f64) -> (f64, f64, f64) {
        let q = (self.dist * self.dist - r * r).sqrt();
        (self.offset + (r / self.dist).asin(), 1.0 / q, q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_round_their_numbers() {
        let e = WinchError::BelowAttachment {
            theta: -1.4000000000000014e-15,
        };
        assert_eq!(
            e.to_string(),
            "winch angle -1.400e-15 rad is below the attachment point (theta >= 0): the cable is fully unwound"
        );
        let e = WinchError::LengthOutOfRange {
            what: "w + lw",
            value: 0.11093956506384162,
            min: 0.11887405099516042,
            max: 1.7005121745741159,
        };
        assert_eq!(
            e.to_string(),
            "w + lw = 0.110940 m is outside the drum's range [0.118874, 1.70051] m"
        );
    }
}
