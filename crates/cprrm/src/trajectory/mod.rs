//! Reference trajectories of the carrier (`docs/model.md`, sections 5 and
//! 12): a geometric path `p(s)` over its arc length `s` \[m\] and a time
//! scaling `s(t)` that gives the speed and acceleration along it.
//!
//! - [`path`]: the paths, [`Line`], [`Polyline`] (waypoints that stop or
//!   blend), [`Helix`] (a circle when the pitch is 0) and [`CubicSpline`];
//! - [`timing`]: the time scalings, [`Trapezoid`] (the paper's),
//!   [`SCurve`] (jerk-limited, seven phases), [`Quintic`] (rest to rest) and
//!   [`Timed`] (the time comes from the data), chained rest to rest by
//!   [`Stops`];
//! - [`file`](mod@file): a CSV file of timed poses, interpolated by a cubic spline in
//!   time ([`TimedSpline`]);
//! - [`PathTrajectory`]: a path with a time scaling, and [`StraightLine`],
//!   the paper's line with its trapezoid, kept bit for bit.
//!
//! Every trajectory implements [`Trajectory`], so that the simulator treats
//! them the same way. A trajectory is C1 in time (position and velocity are
//! continuous), except at the corners of a stop waypoint, where it is at
//! rest; the acceleration jumps at *breakpoints*, which the simulator should
//! hit as integration step boundaries ([`Trajectory::next_breakpoint`]).
//!
//! Orientation (the `a, b, c` columns of a pose file, interpolated by slerp)
//! is for 6-DOF platforms, which do not exist yet: the columns are read and
//! checked, and ignored.

pub mod file;
pub mod path;
mod spline;
pub mod timing;

pub use file::TimedSpline;
pub use path::{CubicSpline, Helix, Line, Path, PathPoint, Polyline, SplineEnds, Waypoint};
pub use timing::{Quintic, SCurve, Stops, TimeScaling, Timed, Trapezoid};

/// The paper's trapezoidal profile, by its former name (now [`Trapezoid`]).
pub type TrapezoidalProfile = Trapezoid;

use nalgebra::Vector3;
use std::sync::Arc;

/// Errors of trajectory construction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// A parameter is out of range.
    #[error("{name} must be {requirement}, got {value}")]
    InvalidParameter {
        /// Parameter name (`trajectory.v_max_m_per_s`, `trajectory.start[0]`).
        name: &'static str,
        /// What the value must satisfy.
        requirement: &'static str,
        /// The value that was given.
        value: f64,
    },
    /// Start and end point coincide, so the line has no direction.
    #[error(
        "trajectory.start and trajectory.end coincide at {point:?} m; a line needs distinct points"
    )]
    CoincidentPoints {
        /// The common point \[m\].
        point: [f64; 3],
    },
    /// Too few points to make a path (`waypoints`, rows of a file).
    #[error("{name} needs at least {min} points, got {count}")]
    TooFewPoints {
        /// What was given (`trajectory.waypoints_m`).
        name: &'static str,
        /// How many are needed.
        min: usize,
        /// How many were given.
        count: usize,
    },
    /// Waypoint `index` (1-based) is invalid: repeats the previous one, or a
    /// blend that turns back on itself.
    #[error("{name}: waypoint {index} {reason}")]
    Waypoint {
        /// The key (`trajectory.waypoints_m`).
        name: &'static str,
        /// 1-based waypoint number.
        index: usize,
        /// Why.
        reason: String,
    },
    /// A pose file cannot be read or has a bad row.
    #[error("{path}:{line}: {reason}")]
    File {
        /// The file as given.
        path: String,
        /// 1-based line number (0: the file as a whole).
        line: usize,
        /// Why, with the offending value.
        reason: String,
    },
    /// The limits of a time scaling cannot meet a requirement, e.g. a given
    /// duration shorter than the limits allow.
    #[error("{name} {reason}")]
    Infeasible {
        /// The key (`trajectory.duration_s`).
        name: &'static str,
        /// Why, with the numbers.
        reason: String,
    },
}

/// Reference state of the carrier at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// Position `p_ref` \[m\].
    pub p: Vector3<f64>,
    /// Velocity `pdot_ref` [m/s].
    pub pdot: Vector3<f64>,
    /// Acceleration `pddot_ref` [m/s^2] (right-continuous at breakpoints).
    pub pddot: Vector3<f64>,
}

/// A carrier reference path in time.
pub trait Trajectory: Send + Sync {
    /// Reference at time `t` \[s\]; at rest at the start for `t < 0` and at the
    /// end for `t >= duration()`.
    fn eval(&self, t: f64) -> Reference;
    /// Duration of the motion \[s\].
    fn duration(&self) -> f64;
    /// First time strictly after `t` \[s\] at which the acceleration jumps, if
    /// any.
    fn next_breakpoint(&self, t: f64) -> Option<f64>;
    /// Point \[m\] at path fraction `f` in [0, 1] (clamped), by arc length.
    fn point_at_fraction(&self, f: f64) -> Vector3<f64>;
    /// The progress along the motion at `t` \[s\]: the fraction `s` in
    /// `[0, 1]` and its rates `sdot` \[1/s\], `sddot` \[1/s^2\]. The
    /// orientation of a 6-DOF platform follows it (`model.md` section 13),
    /// so that rotation and translation share one time scaling.
    fn progress(&self, t: f64) -> (f64, f64, f64);
}

/// The progress of a path of length `length` \[m\] traversed by the
/// scaling `(s, sdot, sddot)` \[m, m/s, m/s^2\]; at rest on a zero-length
/// path (a pure rotation runs on the time fraction, quintic).
fn progress_of(
    length: f64,
    (s, sdot, sddot): (f64, f64, f64),
    t: f64,
    duration: f64,
) -> (f64, f64, f64) {
    if length > 0.0 {
        (s / length, sdot / length, sddot / length)
    } else {
        quintic_progress(t, duration)
    }
}

/// A rest-to-rest quintic in the time fraction `tau = t / duration`:
/// `s = 10 tau^3 - 15 tau^4 + 6 tau^5`, with its rates.
pub(crate) fn quintic_progress(t: f64, duration: f64) -> (f64, f64, f64) {
    if !(duration > 0.0) || t >= duration {
        return (1.0, 0.0, 0.0);
    }
    if t <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    let tau = t / duration;
    let (t2, t3) = (tau * tau, tau * tau * tau);
    let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
    let sd = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / duration;
    let sdd = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (duration * duration);
    (s, sd, sdd)
}

/// A path traversed with a time scaling: `p(t) = path(s(t))`, so
/// `pdot = p'(s) sdot` and `pddot = p''(s) sdot^2 + p'(s) sddot` (primes are
/// derivatives in the arc length `s` \[m\]).
///
/// Its breakpoints are those of the time scaling and the times at which the
/// path's curvature jumps (the path's breakpoints, mapped through `s(t)`).
#[derive(Debug, Clone)]
pub struct PathTrajectory {
    path: Arc<dyn Path>,
    timing: Arc<dyn TimeScaling>,
    /// Sorted, deduplicated breakpoints in time \[s\].
    breaks: Vec<f64>,
}

impl PathTrajectory {
    /// `path` traversed by `timing`. Errors if the scaling's distance is not
    /// the path's length (to a relative 1e-9).
    pub fn new(path: Arc<dyn Path>, timing: Arc<dyn TimeScaling>) -> Result<Self, TrajectoryError> {
        let (l, d) = (path.length(), timing.distance());
        if (l - d).abs() > 1e-9 * l.max(d) {
            return Err(TrajectoryError::Infeasible {
                name: "trajectory.timing",
                reason: format!("covers {d} m, but the path is {l} m long"),
            });
        }
        let mut breaks = timing.breakpoints();
        for sb in path.breakpoints() {
            breaks.push(time_at_distance(timing.as_ref(), sb));
        }
        breaks.retain(|b| b.is_finite());
        breaks.sort_by(f64::total_cmp);
        breaks.dedup_by(|a, b| (*a - *b).abs() <= 1e-12);
        Ok(Self {
            path,
            timing,
            breaks,
        })
    }

    /// The geometric path.
    pub fn path(&self) -> &dyn Path {
        self.path.as_ref()
    }

    /// The time scaling.
    pub fn timing(&self) -> &dyn TimeScaling {
        self.timing.as_ref()
    }

    /// Times \[s\] at which the acceleration (or, for an S-curve, the jerk)
    /// jumps, sorted.
    pub fn breakpoints(&self) -> &[f64] {
        &self.breaks
    }
}

/// The first time \[s\] at which `timing` reaches distance `s` \[m\], by
/// bisection (a time scaling is nondecreasing in `s`).
fn time_at_distance(timing: &dyn TimeScaling, s: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, timing.duration());
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if timing.eval(mid).0 < s {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

impl Trajectory for PathTrajectory {
    fn eval(&self, t: f64) -> Reference {
        let (s, sdot, sddot) = self.timing.eval(t);
        let q = self.path.eval(s);
        Reference {
            p: q.p,
            pdot: q.dp * sdot,
            pddot: q.ddp * (sdot * sdot) + q.dp * sddot,
        }
    }

    fn duration(&self) -> f64 {
        self.timing.duration()
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.breaks.iter().copied().find(|&b| b > t)
    }

    fn point_at_fraction(&self, f: f64) -> Vector3<f64> {
        self.path.eval(f.clamp(0.0, 1.0) * self.path.length()).p
    }

    fn progress(&self, t: f64) -> (f64, f64, f64) {
        progress_of(
            self.path.length(),
            self.timing.eval(t),
            t,
            self.timing.duration(),
        )
    }
}

/// Straight line from `start` to `end` with a [`TrapezoidalProfile`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StraightLine {
    start: Vector3<f64>,
    end: Vector3<f64>,
    /// Unit direction.
    dir: Vector3<f64>,
    profile: TrapezoidalProfile,
}

impl StraightLine {
    /// Line from `start` to `end` \[m\] with cruise speed `v_max` [m/s] and
    /// ramp time `ramp_s` \[s\]. The paper case is [`StraightLine::paper`].
    ///
    /// Errors on non-finite coordinates, coincident points and non-finite
    /// or non-positive `v_max`, `ramp_s`.
    pub fn new(
        start: Vector3<f64>,
        end: Vector3<f64>,
        v_max: f64,
        ramp_s: f64,
    ) -> Result<Self, TrajectoryError> {
        const NAMES: [[&str; 3]; 2] = [
            [
                "trajectory.start[0]",
                "trajectory.start[1]",
                "trajectory.start[2]",
            ],
            [
                "trajectory.end[0]",
                "trajectory.end[1]",
                "trajectory.end[2]",
            ],
        ];
        for (point, names) in [start, end].iter().zip(NAMES) {
            for (&value, name) in point.iter().zip(names) {
                if !value.is_finite() {
                    return Err(TrajectoryError::InvalidParameter {
                        name,
                        requirement: "finite",
                        value,
                    });
                }
            }
        }
        let delta = end - start;
        let length = delta.norm();
        if length == 0.0 {
            return Err(TrajectoryError::CoincidentPoints {
                point: start.into(),
            });
        }
        positive("trajectory.length_m", length)?;
        let profile = TrapezoidalProfile::new(length, v_max, ramp_s)?;
        Ok(Self {
            start,
            end,
            dir: delta / length,
            profile,
        })
    }

    /// The paper's case study (section 5): `(0.1, 0.1, -0.3)` to
    /// `(0.4, 0.31, -0.1)` m, `v_max = 0.083` m/s, 1 s ramps; 0.4173 m in
    /// about 6.03 s.
    pub fn paper() -> Self {
        Self::new(
            Vector3::new(0.1, 0.1, -0.3),
            Vector3::new(0.4, 0.31, -0.1),
            0.083,
            1.0,
        )
        .expect("the paper's line is valid")
    }

    /// Start point \[m\].
    pub fn start(&self) -> Vector3<f64> {
        self.start
    }

    /// End point \[m\].
    pub fn end(&self) -> Vector3<f64> {
        self.end
    }

    /// The speed profile along the line.
    pub fn profile(&self) -> &TrapezoidalProfile {
        &self.profile
    }

    /// Length \[m\].
    pub fn length(&self) -> f64 {
        self.profile.distance()
    }

    /// Duration \[s\].
    pub fn duration(&self) -> f64 {
        self.profile.duration()
    }

    /// Times \[s\] where the acceleration jumps.
    pub fn breakpoints(&self) -> Vec<f64> {
        self.profile.breakpoints()
    }

    /// Point \[m\] at fraction `f` of the length, clamped to [0, 1]; exactly
    /// `start` at 0 and `end` at 1.
    pub fn point_at_fraction(&self, f: f64) -> Vector3<f64> {
        let f = f.clamp(0.0, 1.0);
        self.start * (1.0 - f) + self.end * f
    }

    /// Reference at time `t` \[s\] (see [`Trajectory::eval`]).
    pub fn eval(&self, t: f64) -> Reference {
        let (s, sdot, sddot) = self.profile.eval(t);
        Reference {
            p: self.point_at_fraction(s / self.length()),
            pdot: self.dir * sdot,
            pddot: self.dir * sddot,
        }
    }
}

impl Trajectory for StraightLine {
    fn eval(&self, t: f64) -> Reference {
        StraightLine::eval(self, t)
    }

    fn duration(&self) -> f64 {
        StraightLine::duration(self)
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.breakpoints().into_iter().find(|&b| b > t)
    }

    fn point_at_fraction(&self, f: f64) -> Vector3<f64> {
        StraightLine::point_at_fraction(self, f)
    }

    fn progress(&self, t: f64) -> (f64, f64, f64) {
        progress_of(self.length(), self.profile.eval(t), t, self.duration())
    }
}

/// `Ok` if `value` is finite and > 0, else [`TrajectoryError::InvalidParameter`].
pub(crate) fn positive(name: &'static str, value: f64) -> Result<(), TrajectoryError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(TrajectoryError::InvalidParameter {
            name,
            requirement: "finite and > 0",
            value,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Three-point Gauss-Legendre rule of `f` over `[a, b]`: exact for
    /// quintics, and it never samples the ends, where `sddot` jumps.
    fn gauss3(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
        let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
        let x = (0.6_f64).sqrt();
        h * (5.0 * f(m - h * x) + 8.0 * f(m) + 5.0 * f(m + h * x)) / 9.0
    }

    /// Integrates piecewise between breakpoints, so the quadrature is exact
    /// on the polynomial pieces.
    fn integral(p: &TrapezoidalProfile, f: impl Fn(f64) -> f64 + Copy, t: f64) -> f64 {
        let mut knots: Vec<f64> = p.breakpoints().into_iter().filter(|&b| b < t).collect();
        knots.push(t);
        knots.windows(2).map(|w| gauss3(f, w[0], w[1])).sum()
    }

    #[test]
    fn paper_line_length_and_duration() {
        let line = StraightLine::paper();
        assert_relative_eq!(line.length(), 0.4173, epsilon = 1e-4);
        assert_relative_eq!(
            line.duration(),
            line.length() / 0.083 + 1.0,
            max_relative = 1e-14
        );
        assert_relative_eq!(line.duration(), 6.0272, epsilon = 1e-4);
        assert!(!line.profile().is_triangular());
        assert_eq!(line.breakpoints().len(), 4);
        assert_eq!(line.eval(line.duration()).p, line.end());
        assert_eq!(line.eval(1e3).p, line.end());
        assert_eq!(line.eval(0.0).p, line.start());
        assert_eq!(line.eval(-1.0).pdot, Vector3::zeros());
    }

    #[test]
    fn peak_speed_is_v_max_during_cruise() {
        let line = StraightLine::paper();
        let r = line.eval(3.0);
        assert_relative_eq!(r.pdot.norm(), 0.083, max_relative = 1e-14);
        assert_eq!(r.pddot, Vector3::zeros());
        // Velocity points along the line.
        let dir = (line.end() - line.start()).normalize();
        assert_relative_eq!(r.pdot.normalize(), dir, epsilon = 1e-14);
    }

    #[test]
    fn derivatives_integrate_back() {
        for p in [
            TrapezoidalProfile::new(0.4173, 0.083, 1.0).unwrap(),
            TrapezoidalProfile::new(0.05, 0.083, 1.0).unwrap(),
        ] {
            for k in 0..=20 {
                let t = p.duration() * (k as f64 / 20.0) * 1.1;
                let s = integral(&p, |t| p.eval(t).1, t);
                let sdot = integral(&p, |t| p.eval(t).2, t);
                assert_relative_eq!(s, p.eval(t).0, epsilon = 1e-12);
                assert_relative_eq!(sdot, p.eval(t).1, epsilon = 1e-12);
            }
        }
    }

    #[test]
    fn position_and_velocity_are_continuous_at_breakpoints() {
        let line = StraightLine::paper();
        let eps = 1e-9;
        for b in line.breakpoints() {
            let (l, r) = (line.eval(b - eps), line.eval(b + eps));
            assert!((l.p - r.p).norm() < 1e-9, "p jumps at {b}");
            assert!((l.pdot - r.pdot).norm() < 1e-8, "pdot jumps at {b}");
        }
        // ...while the acceleration does jump there (otherwise moot).
        let b = line.breakpoints()[1];
        assert!((line.eval(b - eps).pddot - line.eval(b + eps).pddot).norm() > 0.08);
    }

    #[test]
    fn next_breakpoint_walks_the_corners() {
        let line = StraightLine::paper();
        let t_end = line.duration();
        assert_eq!(line.next_breakpoint(-1.0), Some(0.0));
        assert_eq!(line.next_breakpoint(0.0), Some(1.0));
        assert_eq!(line.next_breakpoint(1.0), Some(t_end - 1.0));
        assert_eq!(line.next_breakpoint(t_end - 1.0), Some(t_end));
        assert_eq!(line.next_breakpoint(t_end), None);
    }

    #[test]
    fn short_distance_gives_triangle_with_same_acceleration() {
        let (d, v, ramp) = (0.05, 0.083, 1.0);
        let p = TrapezoidalProfile::new(d, v, ramp).unwrap();
        assert!(d < v * ramp, "precondition: too short for the trapezoid");
        assert!(p.is_triangular());
        let a = v / ramp;
        assert_relative_eq!(p.duration(), 2.0 * (d / a).sqrt(), max_relative = 1e-14);
        assert_relative_eq!(p.peak_speed(), (a * d).sqrt(), max_relative = 1e-14);
        assert!(p.peak_speed() < v);
        assert_eq!(p.breakpoints().len(), 3);
        assert_eq!(p.eval(0.1).2, a);
        let (s, sdot, _) = p.eval(p.duration() / 2.0);
        assert_relative_eq!(s, d / 2.0, max_relative = 1e-12);
        assert_relative_eq!(sdot, p.peak_speed(), max_relative = 1e-12);
        assert_eq!(p.eval(p.duration()), (d, 0.0, 0.0));
        // Exactly at the boundary both formulas agree.
        let edge = TrapezoidalProfile::new(v * ramp, v, ramp).unwrap();
        assert_relative_eq!(edge.duration(), 2.0 * ramp, max_relative = 1e-14);
    }

    #[test]
    fn fraction_is_by_arc_length() {
        let line = StraightLine::paper();
        let q = line.point_at_fraction(0.25);
        assert_relative_eq!(
            (q - line.start()).norm(),
            0.25 * line.length(),
            max_relative = 1e-12
        );
        assert_eq!(line.point_at_fraction(1.5), line.end());
        assert_eq!(line.point_at_fraction(-0.5), line.start());
    }

    #[test]
    fn errors_name_the_parameter() {
        let a = Vector3::new(0.1, 0.1, -0.3);
        let b = Vector3::new(0.4, 0.31, -0.1);
        let msg = |r: Result<StraightLine, TrajectoryError>| r.unwrap_err().to_string();
        assert_eq!(
            msg(StraightLine::new(a, b, -0.083, 1.0)),
            "trajectory.v_max_m_per_s must be finite and > 0, got -0.083"
        );
        assert_eq!(
            msg(StraightLine::new(a, b, 0.083, f64::NAN)),
            "trajectory.ramp_s must be finite and > 0, got NaN"
        );
        assert_eq!(
            msg(StraightLine::new(
                a,
                Vector3::new(0.4, f64::INFINITY, 0.0),
                0.083,
                1.0
            )),
            "trajectory.end[1] must be finite, got inf"
        );
        assert!(matches!(
            StraightLine::new(a, a, 0.083, 1.0),
            Err(TrajectoryError::CoincidentPoints { .. })
        ));
    }
}
