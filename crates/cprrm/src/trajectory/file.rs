//! Timed poses (time \[s\], position \[m\]), interpolated by a cubic spline
//! in time ([`TimedSpline`]). The pose file that gives them (`trajectory.file`)
//! is read by the crate `cprrm-scenario` (`pose_file`).

use super::spline::{Ends, Spline};
use super::{Reference, Trajectory, TrajectoryError};
use nalgebra::Vector3;

/// The rows of a pose file: times \[s\] and positions \[m\].
#[derive(Debug, Clone, PartialEq)]
pub struct Poses {
    /// Times \[s\], strictly increasing.
    pub times: Vec<f64>,
    /// Positions \[m\].
    pub points: Vec<Vector3<f64>>,
}

/// Positions interpolated in time by a C2 cubic spline per axis, clamped
/// to start and end at rest (zero velocity). Time is shifted so that the
/// first row is `t = 0`; before it the carrier rests at the first point,
/// from the last row on at the last one.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedSpline {
    spline: Spline<3>,
    t_end: f64,
    t0: f64,
    /// Cumulative chord length at the knots \[m\].
    chord: Vec<f64>,
}

impl TimedSpline {
    /// Through `poses` (at least two rows, times strictly increasing).
    pub fn new(poses: &Poses) -> Result<Self, TrajectoryError> {
        let n = poses.times.len();
        if n < 2 || poses.points.len() != n {
            return Err(TrajectoryError::TooFewPoints {
                name: "trajectory.file",
                min: 2,
                count: n.min(poses.points.len()),
            });
        }
        let t0 = poses.times[0];
        let u: Vec<f64> = poses.times.iter().map(|t| t - t0).collect();
        if u.windows(2).any(|w| !(w[1] > w[0])) {
            return Err(TrajectoryError::InvalidParameter {
                name: "trajectory.file",
                requirement: "strictly increasing in time",
                value: f64::NAN,
            });
        }
        let mut chord = vec![0.0];
        for w in poses.points.windows(2) {
            chord.push(chord[chord.len() - 1] + (w[1] - w[0]).norm());
        }
        let t_end = u[n - 1];
        let zero = Vector3::zeros();
        Ok(Self {
            spline: Spline::new(u, poses.points.clone(), Ends::Clamped(zero, zero)),
            t_end,
            t0,
            chord,
        })
    }

    /// The time \[s\] of the file's first row (subtracted from all).
    pub fn time_offset(&self) -> f64 {
        self.t0
    }

    /// The data points \[m\].
    pub fn points(&self) -> &[Vector3<f64>] {
        self.spline.values()
    }
}

impl Trajectory for TimedSpline {
    fn eval(&self, t: f64) -> Reference {
        let at_rest = |p| Reference {
            p,
            pdot: Vector3::zeros(),
            pddot: Vector3::zeros(),
        };
        let pts = self.spline.values();
        if t <= 0.0 {
            return at_rest(pts[0]);
        }
        if t >= self.t_end {
            return at_rest(pts[pts.len() - 1]);
        }
        let [p, pdot, pddot] = self.spline.eval(t);
        Reference { p, pdot, pddot }
    }

    fn duration(&self) -> f64 {
        self.t_end
    }

    /// The start and the end: the spline is C2 in between (its jerk jumps
    /// at the rows, which are not reported).
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        [0.0, self.t_end].into_iter().find(|&b| b > t)
    }

    /// A timed spline has no path scaling of its own: its progress is a
    /// rest-to-rest quintic in the time fraction (the file's own timing
    /// still sets the position).
    fn progress(&self, t: f64) -> (f64, f64, f64) {
        super::quintic_progress(t, self.t_end)
    }

    /// By arc length approximated by the chord length between rows.
    fn point_at_fraction(&self, f: f64) -> Vector3<f64> {
        let n = self.chord.len();
        let total = self.chord[n - 1];
        let pts = self.spline.values();
        if total == 0.0 {
            return pts[0];
        }
        let target = f.clamp(0.0, 1.0) * total;
        let k = self.chord[1..n - 1].partition_point(|&c| c <= target);
        let (c0, c1) = (self.chord[k], self.chord[k + 1]);
        let knots = self.spline.knots();
        if c1 == c0 {
            return pts[k];
        }
        let t = knots[k] + (knots[k + 1] - knots[k]) * (target - c0) / (c1 - c0);
        self.spline.eval(t)[0]
    }
}
