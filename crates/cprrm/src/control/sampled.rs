//! Sampled-data control (`docs/model.md`, section 6): a control period, a
//! zero-order hold, an encoder, a voltage resolution and an optional
//! one-period delay.

use serde::{Deserialize, Serialize};

/// How a digital controller meets the plant. The default is continuous
/// time, as in the paper.
///
/// At every control instant `t_k = k h` the controller reads the encoder
/// (the angle rounded to whole counts), estimates the rates by the backward
/// difference of the measured angles (the exact rates with an ideal
/// encoder, `encoder_counts_per_turn = 0`), computes its voltages, which
/// are rounded to the voltage resolution and held constant until the next
/// instant (zero-order hold), or from the next instant on with `delay`. Its
/// own states advance by one forward-Euler step of `h` per instant. The
/// trace shows at `t_k` the voltage held up to `t_k`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SampledData {
    /// Control period `h` \[s\], > 0.
    pub period_s: f64,
    /// Encoder counts per winch turn (0: an ideal encoder, no rounding).
    pub encoder_counts_per_turn: u32,
    /// Voltage resolution \[V\] of the drive's input (0: none).
    pub voltage_resolution_v: f64,
    /// Apply each computed voltage one period late.
    pub delay: bool,
}

impl SampledData {
    /// The angle \[rad\] the encoder reports for `theta` \[rad\].
    pub fn measure_angle(&self, theta: f64) -> f64 {
        if self.encoder_counts_per_turn == 0 {
            theta
        } else {
            let q = std::f64::consts::TAU / f64::from(self.encoder_counts_per_turn);
            (theta / q).round() * q
        }
    }

    /// The voltage \[V\] the drive applies for the command `u` \[V\].
    pub fn apply_voltage(&self, u: f64) -> f64 {
        if self.voltage_resolution_v > 0.0 {
            (u / self.voltage_resolution_v).round() * self.voltage_resolution_v
        } else {
            u
        }
    }

    /// Whether the encoder rounds (the rates then come from differences).
    pub fn quantizes(&self) -> bool {
        self.encoder_counts_per_turn > 0
    }

    /// The control instant `k h` \[s\].
    pub fn instant(&self, k: u64) -> f64 {
        k as f64 * self.period_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_encoder_rounds_to_whole_counts_and_the_dac_to_its_step() {
        let s = SampledData {
            period_s: 1e-3,
            encoder_counts_per_turn: 4096,
            voltage_resolution_v: 0.01,
            delay: false,
        };
        let q = std::f64::consts::TAU / 4096.0;
        let m = s.measure_angle(10.0);
        assert!((m - 10.0).abs() <= 0.5 * q + 1e-15);
        assert!(((m / q) - (m / q).round()).abs() < 1e-9, "a whole count");
        assert!((s.apply_voltage(4.56789) - 4.57).abs() < 1e-12);
        let ideal = SampledData {
            encoder_counts_per_turn: 0,
            voltage_resolution_v: 0.0,
            ..s
        };
        assert_eq!(ideal.measure_angle(10.0), 10.0);
        assert_eq!(ideal.apply_voltage(4.56789), 4.56789);
        assert_eq!(s.instant(3), 3.0 * 1e-3);
    }
}
