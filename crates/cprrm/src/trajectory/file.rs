//! Timed poses from a CSV file, `t,x,y,z` or `t,x,y,z,a,b,c` (time \[s\],
//! position \[m\], orientation \[rad\]), interpolated by a cubic spline in
//! time ([`TimedSpline`]).
//!
//! A first line that is not numeric is a header; empty lines and lines
//! starting with `#` are skipped, and so is a UTF-8 byte-order mark. Times must increase strictly, every value
//! must be finite, and at least two rows are needed. The orientation columns
//! are checked and ignored: slerp interpolation is for 6-DOF platforms,
//! which do not exist yet.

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

/// Parse the CSV `text` of the file `name` (named in errors with the line).
/// A UTF-8 byte-order mark at the start (written by some spreadsheet
/// exports) is not part of the first field.
pub fn parse_csv(text: &str, name: &str) -> Result<Poses, TrajectoryError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let err = |line: usize, reason: String| TrajectoryError::File {
        path: name.to_string(),
        line,
        reason,
    };
    const COLUMNS: [&str; 7] = ["t", "x", "y", "z", "a", "b", "c"];
    let mut times: Vec<f64> = Vec::new();
    let mut points = Vec::new();
    let mut columns: Option<usize> = None;
    let mut seen_content = false;
    let mut last_line = 0;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        last_line = line;
        let t = raw.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = t.split(',').map(str::trim).collect();
        let parsed: Vec<Option<f64>> = fields.iter().map(|f| f.parse::<f64>().ok()).collect();
        let first = !seen_content;
        seen_content = true;
        if first && parsed.iter().any(Option::is_none) {
            continue; // header
        }
        if fields.len() != 4 && fields.len() != 7 {
            return Err(err(
                line,
                format!(
                    "has {} columns; expected t,x,y,z or t,x,y,z,a,b,c",
                    fields.len()
                ),
            ));
        }
        match columns {
            Some(c) if c != fields.len() => {
                return Err(err(
                    line,
                    format!("has {} columns, the rows above {c}", fields.len()),
                ))
            }
            _ => columns = Some(fields.len()),
        }
        let mut row = [0.0; 7];
        for (k, (f, v)) in fields.iter().zip(&parsed).enumerate() {
            let v =
                v.ok_or_else(|| err(line, format!("{} = `{f}` is not a number", COLUMNS[k])))?;
            if !v.is_finite() {
                return Err(err(line, format!("{} = {v} is not finite", COLUMNS[k])));
            }
            row[k] = v;
        }
        if let Some(&prev) = times.last() {
            if row[0] <= prev {
                return Err(err(
                    line,
                    format!(
                        "t = {} s is not after the previous row's {prev} s; times must increase",
                        row[0]
                    ),
                ));
            }
        }
        times.push(row[0]);
        points.push(Vector3::new(row[1], row[2], row[3]));
    }
    if times.len() < 2 {
        return Err(err(
            last_line,
            format!(
                "has {} data rows; a trajectory needs at least 2",
                times.len()
            ),
        ));
    }
    Ok(Poses { times, points })
}

/// Read and parse the pose file at `path`.
pub fn read_csv(path: &std::path::Path) -> Result<Poses, TrajectoryError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| TrajectoryError::File {
        path: name.clone(),
        line: 0,
        reason: format!("cannot be read: {e}"),
    })?;
    parse_csv(&text, &name)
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

#[cfg(test)]
mod tests {
    //! Regression: a headerless file that starts with a UTF-8 byte-order
    //! mark lost its first row (the BOM made it a "header").
    use super::*;

    #[test]
    fn a_byte_order_mark_does_not_drop_the_first_row() {
        let plain = "0,0,0,0\n1,0.1,0,0\n2,0.2,0,0\n";
        let with_bom = format!("\u{feff}{plain}");
        let a = parse_csv(plain, "plain.csv").unwrap();
        let b = parse_csv(&with_bom, "bom.csv").unwrap();
        assert_eq!(b.times, vec![0.0, 1.0, 2.0]);
        assert_eq!(a, b);
        let spline = TimedSpline::new(&b).unwrap();
        assert_eq!(spline.duration(), 2.0);
        // A header after the mark is still a header.
        let header = format!("\u{feff}t,x,y,z\n{plain}");
        assert_eq!(parse_csv(&header, "h.csv").unwrap(), a);
    }
}
