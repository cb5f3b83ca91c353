//! The controller's sensors beside the encoder's quantisation
//! (`docs/model.md` section 14): an angle offset per cable, and zero-mean
//! Gaussian noise on the measured angles and rates, drawn once per control
//! instant of sampled-data control.
//!
//! **Generator.** Counter-based, so that a draw depends only on the seed,
//! the signal, the cable and the control instant, never on the order of
//! the draws, the thread count or which other signals are noisy: the
//! `k`-th value of stream `s` is the SplitMix64 output (Steele, Lea and
//! Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014;
//! the generator of `java.util.SplittableRandom`) of the state
//! `mix(seed ^ mix(s)) + (k + 1) gamma`. Two such outputs give a standard
//! normal value by the Box-Muller transform, with the logarithm and cosine
//! of the `libm` crate (a port of musl's), not the platform's, so that the
//! same seed gives the same trace to the bit on any machine. Written here
//! (30 lines) rather than taken from `rand`, whose value streams are not
//! promised stable across versions.

/// The SplitMix64 increment (the golden ratio in 64-bit fixed point).
const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// The SplitMix64 output function (a bijective 64-bit mix).
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The `k`-th 64-bit value of stream `stream` under `seed`.
fn value(seed: u64, stream: u64, k: u64) -> u64 {
    let start = mix(seed ^ mix(stream));
    mix(start.wrapping_add(k.wrapping_add(1).wrapping_mul(GAMMA)))
}

/// A standard normal value: draw `k` of stream `stream` under `seed`
/// (Box-Muller on the stream's values `2k` and `2k + 1`).
pub fn standard_normal(seed: u64, stream: u64, k: u64) -> f64 {
    let a = value(seed, stream, 2 * k);
    let b = value(seed, stream, 2 * k + 1);
    // u1 in (0, 1], u2 in [0, 1), 53 random bits each.
    let u1 = ((a >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64);
    let u2 = (b >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    (-2.0 * libm::log(u1)).sqrt() * libm::cos(std::f64::consts::TAU * u2)
}

/// The noisy signals, one stream per cable each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
enum Signal {
    Angle = 1,
    Rate = 2,
}

/// The stream of `signal` on cable `i` (0-based).
fn stream(signal: Signal, i: usize) -> u64 {
    ((signal as u64) << 32) | i as u64
}

/// The sensors of a sampled-data controller. The default is ideal: no
/// offset, no noise (the measured angle is the encoder's reading of the
/// true one, as without this model).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sensors {
    /// Constant offset `o_i` of each cable's angle sensor \[rad\]
    /// (`controller.encoder_offset_rad`; empty: none).
    pub encoder_offset_rad: Vec<f64>,
    /// Standard deviation of the angle noise `n_theta` \[rad\]
    /// (`controller.angle_noise_rad`, default 0).
    pub angle_noise_rad: f64,
    /// Standard deviation of the rate noise `n_omega` [rad/s] of a rate
    /// sensor (`controller.rate_noise_rad_per_s`, default 0).
    pub rate_noise_rad_per_s: f64,
    /// Seed of the generator (`simulation.seed`, default 0).
    pub seed: u64,
}

impl Sensors {
    /// Whether the sensors add nothing to the true angles and rates.
    pub fn is_ideal(&self) -> bool {
        self.encoder_offset_rad.iter().all(|o| *o == 0.0)
            && self.angle_noise_rad == 0.0
            && self.rate_noise_rad_per_s == 0.0
    }

    /// The angle \[rad\] that cable `i`'s sensor reads at control instant
    /// `k` before the encoder rounds it: `theta + o_i + n_theta`.
    pub fn angle(&self, i: usize, k: u64, theta: f64) -> f64 {
        let mut v = theta;
        if let Some(o) = self.encoder_offset_rad.get(i) {
            if *o != 0.0 {
                v += o;
            }
        }
        if self.angle_noise_rad > 0.0 {
            v += self.angle_noise_rad * standard_normal(self.seed, stream(Signal::Angle, i), k);
        }
        v
    }

    /// The rate [rad/s] that cable `i`'s rate sensor reads at control
    /// instant `k`: `thetadot + n_omega`.
    pub fn rate(&self, i: usize, k: u64, thetadot: f64) -> f64 {
        if self.rate_noise_rad_per_s > 0.0 {
            thetadot
                + self.rate_noise_rad_per_s * standard_normal(self.seed, stream(Signal::Rate, i), k)
        } else {
            thetadot
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_standard_normal() {
        let n = 200_000u64;
        let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
        for k in 0..n {
            let z = standard_normal(7, 3, k);
            assert!(z.is_finite());
            s1 += z;
            s2 += z * z;
            s4 += z * z * z * z;
        }
        let nf = n as f64;
        let mean = s1 / nf;
        let var = s2 / nf - mean * mean;
        // Standard errors: 1/sqrt(n) = 0.0022 for the mean, sqrt(2/n) =
        // 0.0032 for the variance; the fourth moment of a normal is 3.
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.015, "variance {var}");
        assert!((s4 / nf - 3.0).abs() < 0.1, "kurtosis {}", s4 / nf);
        // A share within one standard deviation of about 68.27 %.
        let within = (0..n)
            .filter(|&k| standard_normal(7, 3, k).abs() < 1.0)
            .count() as f64
            / nf;
        assert!((within - 0.6827).abs() < 0.005, "{within}");
    }

    #[test]
    fn streams_and_seeds_are_independent_and_reproducible() {
        // The same (seed, stream, k) always gives the same bits.
        assert_eq!(
            standard_normal(1, 5, 10).to_bits(),
            standard_normal(1, 5, 10).to_bits()
        );
        // Another seed, stream or instant gives another value, and the
        // correlation between two streams is small.
        assert_ne!(standard_normal(1, 5, 10), standard_normal(2, 5, 10));
        assert_ne!(standard_normal(1, 5, 10), standard_normal(1, 6, 10));
        let n = 50_000u64;
        let r: f64 = (0..n)
            .map(|k| {
                standard_normal(0, stream(Signal::Angle, 0), k)
                    * standard_normal(0, stream(Signal::Angle, 1), k)
            })
            .sum::<f64>()
            / n as f64;
        assert!(r.abs() < 0.02, "correlation {r}");
    }

    #[test]
    fn ideal_sensors_return_the_true_values_unchanged() {
        let s = Sensors::default();
        assert!(s.is_ideal());
        assert_eq!(s.angle(0, 3, 1.25).to_bits(), 1.25f64.to_bits());
        assert_eq!(s.rate(2, 3, -0.5).to_bits(), (-0.5f64).to_bits());
        let off = Sensors {
            encoder_offset_rad: vec![0.0, 0.01],
            ..Sensors::default()
        };
        assert!(!off.is_ideal());
        assert_eq!(off.angle(0, 0, 1.0), 1.0);
        assert_eq!(off.angle(1, 0, 1.0), 1.01);
    }
}
