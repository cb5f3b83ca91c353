//! Time scalings `s(t)`: the distance \[m\] along a path as a function of
//! time \[s\], with its first and second derivative. All of them are rest to
//! rest: `s = 0` and at rest for `t <= 0`, `s = distance` and at rest from
//! `duration()` on.

use super::spline::{Ends, Spline};
use super::{positive, TrajectoryError};
use nalgebra::SVector;
use std::sync::Arc;

/// A time scaling along a path of length [`TimeScaling::distance`] \[m\].
pub trait TimeScaling: Send + Sync + std::fmt::Debug {
    /// `(s [m], sdot [m/s], sddot [m/s^2])` at time `t` \[s\]; clamped
    /// outside `[0, duration()]`; `sddot` right-continuous at breakpoints.
    fn eval(&self, t: f64) -> (f64, f64, f64);
    /// Duration of the motion \[s\].
    fn duration(&self) -> f64;
    /// Distance covered \[m\].
    fn distance(&self) -> f64;
    /// Sorted times \[s\], from 0 to `duration()`, where `sddot` (or, for a
    /// jerk-limited scaling, its derivative) jumps; smooth in between.
    fn breakpoints(&self) -> Vec<f64>;
}

/// Sorted and without (near) duplicates.
fn clean(mut b: Vec<f64>) -> Vec<f64> {
    b.sort_by(f64::total_cmp);
    b.dedup_by(|a, b| (*a - *b).abs() <= 1e-12);
    b
}

/// Trapezoidal speed profile along a path: the speed ramps linearly from 0 to
/// `v_max` over `ramp_s`, cruises, and ramps down to 0 over `ramp_s`.
///
/// If the distance is too short to reach `v_max` (`distance < v_max ramp_s`),
/// the profile is triangular with the same acceleration `a = v_max / ramp_s`:
/// it peaks at `sqrt(a distance) < v_max` after `sqrt(distance / a)` and has
/// no cruise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trapezoid {
    distance_m: f64,
    v_max_m_per_s: f64,
    ramp_s: f64,
    /// Acceleration magnitude [m/s^2].
    accel: f64,
    /// End of the acceleration phase \[s\].
    t1: f64,
    /// Start of the deceleration phase \[s\].
    t2: f64,
    /// End of the motion \[s\].
    t_end: f64,
    /// Peak speed reached [m/s].
    v_peak: f64,
}

impl Trapezoid {
    /// Profile over `distance_m` \[m\] with cruise speed `v_max_m_per_s` [m/s]
    /// (paper, corrected: 0.083) and ramp time `ramp_s` \[s\] (default 1).
    /// Each must be finite and > 0.
    pub fn new(distance_m: f64, v_max_m_per_s: f64, ramp_s: f64) -> Result<Self, TrajectoryError> {
        positive("trajectory.distance_m", distance_m)?;
        positive("trajectory.v_max_m_per_s", v_max_m_per_s)?;
        positive("trajectory.ramp_s", ramp_s)?;
        let accel = v_max_m_per_s / ramp_s;
        let (t1, t2, t_end, v_peak) = if distance_m >= v_max_m_per_s * ramp_s {
            let t_end = distance_m / v_max_m_per_s + ramp_s;
            (ramp_s, t_end - ramp_s, t_end, v_max_m_per_s)
        } else {
            let t1 = (distance_m / accel).sqrt();
            (t1, t1, 2.0 * t1, accel * t1)
        };
        Ok(Self {
            distance_m,
            v_max_m_per_s,
            ramp_s,
            accel,
            t1,
            t2,
            t_end,
            v_peak,
        })
    }

    /// Distance \[m\].
    pub fn distance(&self) -> f64 {
        self.distance_m
    }

    /// Requested cruise speed [m/s].
    pub fn v_max(&self) -> f64 {
        self.v_max_m_per_s
    }

    /// Ramp time \[s\] of the trapezoid.
    pub fn ramp(&self) -> f64 {
        self.ramp_s
    }

    /// Peak speed actually reached [m/s]: `v_max`, or less when triangular.
    pub fn peak_speed(&self) -> f64 {
        self.v_peak
    }

    /// Whether the distance is too short to reach `v_max`.
    pub fn is_triangular(&self) -> bool {
        self.t1 == self.t2
    }

    /// Duration \[s\]: `distance / v_max + ramp_s`, or `2 sqrt(distance / a)`
    /// when triangular.
    pub fn duration(&self) -> f64 {
        self.t_end
    }

    /// Times \[s\] where `sddot` jumps: start, end of ramp-up, start of
    /// ramp-down (absent when triangular), end.
    pub fn breakpoints(&self) -> Vec<f64> {
        let mut b = vec![0.0, self.t1, self.t2, self.t_end];
        b.dedup();
        b
    }

    /// `(s \[m\], sdot [m/s], sddot [m/s^2])` at time `t` \[s\]. Clamped: at rest
    /// at 0 before `t = 0`, at rest at `distance` from `duration()` on.
    /// `sddot` is right-continuous at the breakpoints.
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let a = self.accel;
        if t < 0.0 {
            (0.0, 0.0, 0.0)
        } else if t < self.t1 {
            (0.5 * a * t * t, a * t, a)
        } else if t < self.t2 {
            let s1 = 0.5 * a * self.t1 * self.t1;
            (s1 + self.v_peak * (t - self.t1), self.v_peak, 0.0)
        } else if t < self.t_end {
            let tau = self.t_end - t;
            (self.distance_m - 0.5 * a * tau * tau, a * tau, -a)
        } else {
            (self.distance_m, 0.0, 0.0)
        }
    }
}

impl TimeScaling for Trapezoid {
    fn eval(&self, t: f64) -> (f64, f64, f64) {
        Trapezoid::eval(self, t)
    }
    fn duration(&self) -> f64 {
        Trapezoid::duration(self)
    }
    fn distance(&self) -> f64 {
        self.distance_m
    }
    fn breakpoints(&self) -> Vec<f64> {
        Trapezoid::breakpoints(self)
    }
}

/// Jerk-limited ("S-curve") rest-to-rest scaling in seven phases: jerk
/// `+j, 0, -j` up to the cruise speed, cruise, `-j, 0, +j` down to rest.
/// Acceleration is continuous; the jerk jumps at the breakpoints.
///
/// Short distances do not reach `a_max` (phases 2 and 6 vanish) or `v_max`
/// (no cruise); with a given duration the cruise speed is lowered until the
/// motion takes exactly that long.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SCurve {
    distance: f64,
    jerk: f64,
    /// Duration of each jerk ramp \[s\].
    tj: f64,
    /// Duration of the acceleration phase (three first phases) \[s\].
    ta: f64,
    /// Cruise duration \[s\].
    tc: f64,
    /// Peak acceleration [m/s^2].
    a_peak: f64,
    /// Cruise speed [m/s].
    v_peak: f64,
    /// End of the motion \[s\].
    t_end: f64,
}

/// `(tj, ta, a_peak)` of the acceleration phase from rest to speed `v`.
fn accel_phase(v: f64, a: f64, j: f64) -> (f64, f64, f64) {
    if v * j >= a * a {
        (a / j, v / a + a / j, a)
    } else {
        let tj = (v / j).sqrt();
        (tj, 2.0 * tj, j * tj)
    }
}

impl SCurve {
    /// Fastest S-curve over `distance` \[m\] within `v_max` [m/s], `a_max`
    /// [m/s^2] and `j_max` [m/s^3]; with `duration_s` \[s\], the one that
    /// takes exactly that long (an error if it is shorter than the fastest).
    pub fn new(
        distance: f64,
        v_max: f64,
        a_max: f64,
        j_max: f64,
        duration_s: Option<f64>,
    ) -> Result<Self, TrajectoryError> {
        positive("trajectory.length_m", distance)?;
        positive("trajectory.v_max_m_per_s", v_max)?;
        positive("trajectory.a_max_m_per_s2", a_max)?;
        positive("trajectory.j_max_m_per_s3", j_max)?;
        let (a, j, l) = (a_max, j_max, distance);
        // Highest reachable cruise speed.
        let (_, ta, _) = accel_phase(v_max, a, j);
        let v_top = if v_max * ta <= l {
            v_max
        } else {
            let v = (0.5 * l * j.sqrt()).powf(2.0 / 3.0);
            if v * j < a * a {
                v
            } else {
                0.5 * (-a * a / j + (a * a * a * a / (j * j) + 4.0 * a * l).sqrt())
            }
            .min(v_max)
        };
        let total = |v: f64| {
            let (_, ta, _) = accel_phase(v, a, j);
            ta + l / v
        };
        let v_peak = match duration_s {
            None => v_top,
            Some(d) => {
                positive("trajectory.duration_s", d)?;
                let t_min = total(v_top);
                if d < t_min * (1.0 - 1e-12) {
                    return Err(TrajectoryError::Infeasible {
                        name: "trajectory.duration_s",
                        reason: format!(
                            "= {d} s is shorter than the s-curve allows: {l} m within v_max = {v_max} m/s, \
                             a_max = {a_max} m/s^2, j_max = {j_max} m/s^3 takes at least {t_min} s"
                        ),
                    });
                }
                // total(v) decreases in v on (0, v_top]: bisect.
                let (mut lo, mut hi) = (0.0, v_top);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    if total(mid) > d {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                hi
            }
        };
        let (tj, ta, a_peak) = accel_phase(v_peak, a, j);
        let mut me = Self {
            distance,
            jerk: j,
            tj,
            ta,
            tc: 0.0,
            a_peak,
            v_peak,
            t_end: 0.0,
        };
        let (s_a, _, _) = me.accel(ta);
        me.tc = (l - 2.0 * s_a) / v_peak;
        if me.tc < 1e-12 * ta {
            me.tc = 0.0; // no cruise (round-off)
        }
        me.t_end = 2.0 * ta + me.tc;
        Ok(me)
    }

    /// Cruise speed reached [m/s] (`v_max` unless the distance is short or a
    /// duration was given).
    pub fn peak_speed(&self) -> f64 {
        self.v_peak
    }

    /// Peak acceleration reached [m/s^2].
    pub fn peak_acceleration(&self) -> f64 {
        self.a_peak
    }

    /// `(s, sdot, sddot)` of the first half, `0 <= t <= t_end / 2`.
    fn accel(&self, t: f64) -> (f64, f64, f64) {
        let (j, ap, tj) = (self.jerk, self.a_peak, self.tj);
        let t2 = self.ta - tj;
        let (s1, v1) = (j * tj * tj * tj / 6.0, 0.5 * j * tj * tj);
        let h = t2 - tj;
        let (s2, v2) = (s1 + v1 * h + 0.5 * ap * h * h, v1 + ap * h);
        if t < tj {
            (j * t * t * t / 6.0, 0.5 * j * t * t, j * t)
        } else if t < t2 {
            let x = t - tj;
            (s1 + v1 * x + 0.5 * ap * x * x, v1 + ap * x, ap)
        } else if t < self.ta {
            let x = t - t2;
            (
                s2 + v2 * x + 0.5 * ap * x * x - j * x * x * x / 6.0,
                v2 + ap * x - 0.5 * j * x * x,
                ap - j * x,
            )
        } else {
            let x = tj;
            let s3 = s2 + v2 * x + 0.5 * ap * x * x - j * x * x * x / 6.0;
            (s3 + self.v_peak * (t - self.ta), self.v_peak, 0.0)
        }
    }
}

impl TimeScaling for SCurve {
    fn eval(&self, t: f64) -> (f64, f64, f64) {
        if t <= 0.0 {
            (0.0, 0.0, 0.0)
        } else if t >= self.t_end {
            (self.distance, 0.0, 0.0)
        } else if t <= 0.5 * self.t_end {
            self.accel(t)
        } else {
            let (s, v, a) = self.accel(self.t_end - t);
            (self.distance - s, v, -a)
        }
    }
    fn duration(&self) -> f64 {
        self.t_end
    }
    fn distance(&self) -> f64 {
        self.distance
    }
    fn breakpoints(&self) -> Vec<f64> {
        let (tj, ta, te) = (self.tj, self.ta, self.t_end);
        let mut b = vec![0.0, tj, ta - tj, te - ta + tj, te - tj, te];
        if self.tc > 0.0 {
            // Without a cruise the jerk stays -j through the middle.
            b.extend([ta, te - ta]);
        }
        clean(b)
    }
}

/// Quintic rest-to-rest scaling `s = L (10 x^3 - 15 x^4 + 6 x^5)`,
/// `x = t / T`: speed and acceleration are zero at both ends, the peak
/// speed is `1.875 L / T` at `T / 2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quintic {
    distance: f64,
    t_end: f64,
}

impl Quintic {
    /// Over `distance` \[m\] in `duration_s` \[s\].
    pub fn new(distance: f64, duration_s: f64) -> Result<Self, TrajectoryError> {
        positive("trajectory.length_m", distance)?;
        positive("trajectory.duration_s", duration_s)?;
        Ok(Self {
            distance,
            t_end: duration_s,
        })
    }

    /// Over `distance` \[m\] with peak speed `v_max` [m/s]: `T = 1.875 L /
    /// v_max`.
    pub fn with_peak_speed(distance: f64, v_max: f64) -> Result<Self, TrajectoryError> {
        positive("trajectory.v_max_m_per_s", v_max)?;
        Self::new(distance, 1.875 * distance / v_max)
    }
}

impl TimeScaling for Quintic {
    fn eval(&self, t: f64) -> (f64, f64, f64) {
        let (l, te) = (self.distance, self.t_end);
        if t <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        if t >= te {
            return (l, 0.0, 0.0);
        }
        let x = t / te;
        let x2 = x * x;
        (
            l * x2 * x * (10.0 + x * (-15.0 + 6.0 * x)),
            l / te * 30.0 * x2 * (1.0 + x * (-2.0 + x)),
            l / (te * te) * 60.0 * x * (1.0 + x * (-3.0 + 2.0 * x)),
        )
    }
    fn duration(&self) -> f64 {
        self.t_end
    }
    fn distance(&self) -> f64 {
        self.distance
    }
    fn breakpoints(&self) -> Vec<f64> {
        vec![0.0, self.t_end]
    }
}

/// Timed scaling: the distance `s_k` \[m\] is given at times `t_k` \[s\]
/// (from a file or with the spline's waypoints), interpolated by a cubic
/// spline that starts and ends at rest (clamped with zero speed). Times are
/// shifted so that the first is 0. Between the knots `s(t)` is C2; it is
/// monotonic only if the data are smooth enough.
#[derive(Debug, Clone, PartialEq)]
pub struct Timed {
    spline: Spline<1>,
    t0: f64,
    t_end: f64,
    distance: f64,
}

impl Timed {
    /// Through `(times[k], distances[k])`: at least 2 knots, times strictly
    /// increasing, distances starting at 0, all finite.
    pub fn new(times: &[f64], distances: &[f64]) -> Result<Self, TrajectoryError> {
        let name = "trajectory.times_s";
        if times.len() < 2 || times.len() != distances.len() {
            return Err(TrajectoryError::TooFewPoints {
                name,
                min: 2.max(distances.len()),
                count: times.len(),
            });
        }
        for (k, w) in times.windows(2).enumerate() {
            if !(w[1] > w[0]) || !w[0].is_finite() || !w[1].is_finite() {
                return Err(TrajectoryError::Waypoint {
                    name,
                    index: k + 2,
                    reason: format!("has time {} s, not after the previous {} s", w[1], w[0]),
                });
            }
        }
        let t0 = times[0];
        let u: Vec<f64> = times.iter().map(|t| t - t0).collect();
        let y: Vec<SVector<f64, 1>> = distances.iter().map(|&s| SVector::from([s])).collect();
        let zero = SVector::<f64, 1>::zeros();
        let t_end = u[u.len() - 1];
        Ok(Self {
            spline: Spline::new(u, y, Ends::Clamped(zero, zero)),
            t0,
            t_end,
            distance: distances[distances.len() - 1],
        })
    }

    /// The time \[s\] of the first knot in the data (subtracted from all).
    pub fn time_offset(&self) -> f64 {
        self.t0
    }
}

impl TimeScaling for Timed {
    fn eval(&self, t: f64) -> (f64, f64, f64) {
        if t <= 0.0 {
            return (self.spline.values()[0][0], 0.0, 0.0);
        }
        if t >= self.t_end {
            return (self.distance, 0.0, 0.0);
        }
        let [s, v, a] = self.spline.eval(t);
        (s[0], v[0], a[0])
    }
    fn duration(&self) -> f64 {
        self.t_end
    }
    fn distance(&self) -> f64 {
        self.distance
    }
    /// The start and the end: `s(t)` is C2 in between (its jerk jumps at
    /// the knots, which are not reported).
    fn breakpoints(&self) -> Vec<f64> {
        vec![0.0, self.t_end]
    }
}

/// Rest-to-rest scalings one after another: the motion stops at the end of
/// each (a stop waypoint) and starts the next from there.
#[derive(Debug, Clone)]
pub struct Stops {
    parts: Vec<Arc<dyn TimeScaling>>,
    /// Start time \[s\] and start distance \[m\] of each part, then the end.
    starts: Vec<(f64, f64)>,
}

impl Stops {
    /// The parts in order (at least one).
    pub fn new(parts: Vec<Arc<dyn TimeScaling>>) -> Self {
        assert!(!parts.is_empty(), "Stops needs at least one part");
        let mut starts = vec![(0.0, 0.0)];
        for p in &parts {
            let (t, s) = starts[starts.len() - 1];
            starts.push((t + p.duration(), s + p.distance()));
        }
        Self { parts, starts }
    }

    /// Times \[s\] at which the motion is at rest between parts.
    pub fn stop_times(&self) -> Vec<f64> {
        self.starts[1..self.parts.len()]
            .iter()
            .map(|&(t, _)| t)
            .collect()
    }
}

impl TimeScaling for Stops {
    fn eval(&self, t: f64) -> (f64, f64, f64) {
        let n = self.parts.len();
        let k = self.starts[1..n].partition_point(|&(tk, _)| tk <= t);
        let (t0, s0) = self.starts[k];
        let (s, v, a) = self.parts[k].eval(t - t0);
        (s0 + s, v, a)
    }
    fn duration(&self) -> f64 {
        self.starts[self.parts.len()].0
    }
    fn distance(&self) -> f64 {
        self.starts[self.parts.len()].1
    }
    fn breakpoints(&self) -> Vec<f64> {
        clean(
            self.parts
                .iter()
                .zip(&self.starts)
                .flat_map(|(p, &(t0, _))| p.breakpoints().into_iter().map(move |b| b + t0))
                .collect(),
        )
    }
}
