//! Geometric paths `p(s)` over their arc length `s` in `[0, L]` \[m\], with
//! the unit tangent `p'(s)` and the curvature vector `p''(s)` \[1/m\].

use super::spline::{Ends, Spline};
use super::{positive, TrajectoryError};
use nalgebra::Vector3;
use std::f64::consts::PI;

/// Point, tangent and curvature vector of a path at one arc length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// The point `p(s)` \[m\].
    pub p: Vector3<f64>,
    /// `dp/ds`, a unit vector where the path is regular \[-\].
    pub dp: Vector3<f64>,
    /// `d^2p/ds^2`, the curvature vector \[1/m\] (right-continuous at
    /// breakpoints).
    pub ddp: Vector3<f64>,
}

/// A geometric path parametrised by arc length.
pub trait Path: Send + Sync + std::fmt::Debug {
    /// Length `L` \[m\].
    fn length(&self) -> f64;
    /// Point and derivatives at arc length `s` \[m\], clamped to `[0, L]`.
    fn eval(&self, s: f64) -> PathPoint;
    /// Point \[m\] at arc length `s` \[m\] (clamped).
    fn point(&self, s: f64) -> Vector3<f64> {
        self.eval(s).p
    }
    /// Sorted interior arc lengths \[m\] where the curvature (or, at a stop
    /// waypoint, the tangent) jumps; the path is C2 in between.
    fn breakpoints(&self) -> Vec<f64>;
}

fn finite_point(name: &'static str, p: &Vector3<f64>) -> Result<(), TrajectoryError> {
    match p.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(TrajectoryError::InvalidParameter {
            name,
            requirement: "finite",
            value,
        }),
        None => Ok(()),
    }
}

/// The straight segment from `start` to `end`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    start: Vector3<f64>,
    dir: Vector3<f64>,
    length: f64,
}

impl Line {
    /// From `start` to `end` \[m\]; errors if they coincide or are not
    /// finite.
    pub fn new(start: Vector3<f64>, end: Vector3<f64>) -> Result<Self, TrajectoryError> {
        finite_point("trajectory.start_m", &start)?;
        finite_point("trajectory.end_m", &end)?;
        let d = end - start;
        let length = d.norm();
        if length == 0.0 {
            return Err(TrajectoryError::CoincidentPoints {
                point: start.into(),
            });
        }
        Ok(Self {
            start,
            dir: d / length,
            length,
        })
    }
}

impl Path for Line {
    fn length(&self) -> f64 {
        self.length
    }
    fn eval(&self, s: f64) -> PathPoint {
        let s = s.clamp(0.0, self.length);
        PathPoint {
            p: self.start + self.dir * s,
            dp: self.dir,
            ddp: Vector3::zeros(),
        }
    }
    fn breakpoints(&self) -> Vec<f64> {
        Vec::new()
    }
}

/// What the motion does at an interior waypoint of a [`Polyline`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Waypoint {
    /// Come to rest at the waypoint (the path has a corner there).
    Stop,
    /// Round the corner by a circular arc tangent to both segments and keep
    /// the speed.
    Blend,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    Line {
        a: Vector3<f64>,
        dir: Vector3<f64>,
        len: f64,
    },
    /// `c + r (cos(phi) u + sin(phi) v)`, `phi` in `[0, angle]`.
    Arc {
        c: Vector3<f64>,
        r: f64,
        u: Vector3<f64>,
        v: Vector3<f64>,
        angle: f64,
    },
}

impl Piece {
    fn len(&self) -> f64 {
        match *self {
            Piece::Line { len, .. } => len,
            Piece::Arc { r, angle, .. } => r * angle,
        }
    }

    fn eval(&self, s: f64) -> PathPoint {
        match *self {
            Piece::Line { a, dir, .. } => PathPoint {
                p: a + dir * s,
                dp: dir,
                ddp: Vector3::zeros(),
            },
            Piece::Arc { c, r, u, v, .. } => {
                let (sin, cos) = (s / r).sin_cos();
                let radial = u * cos + v * sin;
                PathPoint {
                    p: c + radial * r,
                    dp: v * cos - u * sin,
                    ddp: -radial / r,
                }
            }
        }
    }
}

/// Straight segments through waypoints; each interior waypoint stops the
/// motion ([`Waypoint::Stop`], a corner) or is blended ([`Waypoint::Blend`]:
/// the corner is replaced by a circular arc, so the path is C1 and the speed
/// is kept). The blended path passes near, not through, the waypoint.
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    pieces: Vec<Piece>,
    /// Start arc length of each piece \[m\], then the total.
    starts: Vec<f64>,
    /// Arc lengths of the stop waypoints \[m\].
    stops: Vec<f64>,
}

impl Polyline {
    /// Through `points` \[m\] (at least 2, consecutive ones distinct);
    /// `kinds` has one entry per interior waypoint (`points.len() - 2`).
    /// A blend's arc has radius `blend_radius_m` \[m\], reduced where the
    /// arc would use more than half of an adjacent segment.
    pub fn new(
        points: &[Vector3<f64>],
        kinds: &[Waypoint],
        blend_radius_m: f64,
    ) -> Result<Self, TrajectoryError> {
        let name = "trajectory.waypoints_m";
        if points.len() < 2 {
            return Err(TrajectoryError::TooFewPoints {
                name,
                min: 2,
                count: points.len(),
            });
        }
        assert_eq!(
            kinds.len(),
            points.len() - 2,
            "one kind per interior waypoint"
        );
        if kinds.contains(&Waypoint::Blend) {
            positive("trajectory.blend_radius_m", blend_radius_m)?;
        }
        for p in points {
            finite_point(name, p)?;
        }
        for (k, w) in points.windows(2).enumerate() {
            if (w[1] - w[0]).norm() == 0.0 {
                return Err(TrajectoryError::Waypoint {
                    name,
                    index: k + 2,
                    reason: format!("repeats waypoint {}", k + 1),
                });
            }
        }
        // Tangent distance of each interior waypoint's arc, and the arc.
        let n = points.len();
        let mut cut = vec![0.0; n];
        let mut arcs: Vec<Option<Piece>> = vec![None; n];
        for i in 1..n - 1 {
            if kinds[i - 1] == Waypoint::Stop {
                continue;
            }
            let (a, b, c) = (points[i - 1], points[i], points[i + 1]);
            let (d1, d2) = ((b - a).normalize(), (c - b).normalize());
            let theta = d1.dot(&d2).clamp(-1.0, 1.0).acos();
            if theta < 1e-9 {
                continue;
            }
            if theta > PI - 1e-6 {
                return Err(TrajectoryError::Waypoint {
                    name,
                    index: i + 1,
                    reason: "turns back on the path, so it cannot be blended; make it a stop"
                        .to_string(),
                });
            }
            let half = (theta / 2.0).tan();
            let limit = 0.5 * (b - a).norm().min((c - b).norm());
            let r = blend_radius_m.min(limit / half);
            let t = r * half;
            cut[i] = t;
            let n1 = (d2 - d1 * d1.dot(&d2)).normalize();
            let t1 = b - d1 * t;
            arcs[i] = Some(Piece::Arc {
                c: t1 + n1 * r,
                r,
                u: -n1,
                v: d1,
                angle: theta,
            });
        }
        let mut pieces = Vec::new();
        let mut stop_after = Vec::new();
        for k in 0..n - 1 {
            let (a, b) = (points[k], points[k + 1]);
            let dir = (b - a).normalize();
            let len = (b - a).norm() - cut[k] - cut[k + 1];
            if len > 1e-15 {
                pieces.push(Piece::Line {
                    a: a + dir * cut[k],
                    dir,
                    len,
                });
            }
            if let Some(arc) = arcs[k + 1] {
                pieces.push(arc);
            }
            if k + 1 < n - 1 && kinds[k] == Waypoint::Stop {
                stop_after.push(pieces.len());
            }
        }
        let mut starts = vec![0.0];
        for p in &pieces {
            starts.push(starts[starts.len() - 1] + p.len());
        }
        let stops = stop_after.into_iter().map(|k| starts[k]).collect();
        Ok(Self {
            pieces,
            starts,
            stops,
        })
    }

    /// Arc lengths \[m\] of the stop waypoints, in order.
    pub fn stop_distances(&self) -> &[f64] {
        &self.stops
    }
}

impl Path for Polyline {
    fn length(&self) -> f64 {
        self.starts[self.pieces.len()]
    }
    fn eval(&self, s: f64) -> PathPoint {
        let n = self.pieces.len();
        let s = s.clamp(0.0, self.length());
        let k = self.starts[1..n].partition_point(|&b| b <= s);
        let local = (s - self.starts[k]).min(self.pieces[k].len());
        self.pieces[k].eval(local)
    }
    fn breakpoints(&self) -> Vec<f64> {
        self.starts[1..self.pieces.len()].to_vec()
    }
}

/// A helix about the axis through `centre` along the unit `normal`:
/// `centre + r (cos(phi) u + sin(phi) v) + pitch phi / (2 pi) normal`, `phi`
/// from 0 to `2 pi turns`, with `u` the x axis projected on the plane normal
/// to `normal` (the y axis if `normal` is along x) and `v = normal x u`. A
/// pitch of 0 is a circle (in the plane through `centre`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Helix {
    centre: Vector3<f64>,
    radius: f64,
    n: Vector3<f64>,
    u: Vector3<f64>,
    v: Vector3<f64>,
    /// Rise per radian \[m\].
    rise: f64,
    /// Arc length per radian \[m\].
    k: f64,
    length: f64,
}

impl Helix {
    /// Helix of `radius_m` \[m\] (> 0) about `centre_m` \[m\], axis `normal`
    /// (any non-zero vector; normalised), `turns` (> 0) turns rising by
    /// `pitch_m` \[m\] per turn (any sign; 0: a circle).
    pub fn new(
        centre_m: Vector3<f64>,
        radius_m: f64,
        normal: Vector3<f64>,
        turns: f64,
        pitch_m: f64,
    ) -> Result<Self, TrajectoryError> {
        finite_point("trajectory.centre_m", &centre_m)?;
        finite_point("trajectory.normal", &normal)?;
        positive("trajectory.radius_m", radius_m)?;
        positive("trajectory.turns", turns)?;
        if !pitch_m.is_finite() {
            return Err(TrajectoryError::InvalidParameter {
                name: "trajectory.pitch_m",
                requirement: "finite",
                value: pitch_m,
            });
        }
        let norm = normal.norm();
        if norm == 0.0 || !norm.is_finite() {
            return Err(TrajectoryError::InvalidParameter {
                name: "trajectory.normal",
                requirement: "non-zero (its length)",
                value: norm,
            });
        }
        let n = normal / norm;
        let ex = Vector3::x();
        let mut u = ex - n * n.dot(&ex);
        if u.norm() < 1e-6 {
            let ey = Vector3::y();
            u = ey - n * n.dot(&ey);
        }
        let u = u.normalize();
        let v = n.cross(&u);
        let rise = pitch_m / (2.0 * PI);
        let k = (radius_m * radius_m + rise * rise).sqrt();
        Ok(Self {
            centre: centre_m,
            radius: radius_m,
            n,
            u,
            v,
            rise,
            k,
            length: 2.0 * PI * turns * k,
        })
    }
}

impl Path for Helix {
    fn length(&self) -> f64 {
        self.length
    }
    fn eval(&self, s: f64) -> PathPoint {
        let phi = s.clamp(0.0, self.length) / self.k;
        let (sin, cos) = phi.sin_cos();
        let radial = self.u * cos + self.v * sin;
        let tangent = self.v * cos - self.u * sin;
        PathPoint {
            p: self.centre + radial * self.radius + self.n * (self.rise * phi),
            dp: (tangent * self.radius + self.n * self.rise) / self.k,
            ddp: -radial * (self.radius / (self.k * self.k)),
        }
    }
    fn breakpoints(&self) -> Vec<f64> {
        Vec::new()
    }
}

/// End conditions of a [`CubicSpline`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SplineEnds {
    /// Zero second derivative at both ends.
    Natural,
    /// Given tangents `dp/du` \[-\] at the first and last waypoint (`u` is
    /// the chord length).
    Clamped(Vector3<f64>, Vector3<f64>),
}

/// Gauss-Legendre 5-point nodes and weights on `[-1, 1]`.
const GL5: [(f64, f64); 5] = [
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.0, 0.568_888_888_888_888_9),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// Quadrature cells per spline segment.
const CELLS: usize = 8;

/// A C2 cubic spline through waypoints, parametrised by the cumulative chord
/// length `u` and re-parametrised by arc length: `s(u)` by 5-point
/// Gauss-Legendre quadrature on 8 cells per segment, inverted by Newton's
/// method. The curvature is continuous, so there are no breakpoints.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    spline: Spline<3>,
    /// Cell boundaries in `u` and the arc length there.
    cells: Vec<(f64, f64)>,
}

impl CubicSpline {
    /// Through `points` \[m\] (at least 2, consecutive ones distinct).
    pub fn new(points: &[Vector3<f64>], ends: SplineEnds) -> Result<Self, TrajectoryError> {
        let name = "trajectory.waypoints_m";
        if points.len() < 2 {
            return Err(TrajectoryError::TooFewPoints {
                name,
                min: 2,
                count: points.len(),
            });
        }
        let mut u = vec![0.0];
        for (k, w) in points.windows(2).enumerate() {
            finite_point(name, &w[0])?;
            finite_point(name, &w[1])?;
            let h = (w[1] - w[0]).norm();
            if h == 0.0 {
                return Err(TrajectoryError::Waypoint {
                    name,
                    index: k + 2,
                    reason: format!("repeats waypoint {}", k + 1),
                });
            }
            u.push(u[k] + h);
        }
        let ends = match ends {
            SplineEnds::Natural => Ends::Natural,
            SplineEnds::Clamped(a, b) => Ends::Clamped(a, b),
        };
        let spline = Spline::new(u.clone(), points.to_vec(), ends);
        let mut me = Self {
            spline,
            cells: Vec::new(),
        };
        let mut cells = vec![(0.0, 0.0)];
        for w in u.windows(2) {
            for c in 1..=CELLS {
                let (u0, s0) = cells[cells.len() - 1];
                let u1 = if c == CELLS {
                    w[1]
                } else {
                    w[0] + (w[1] - w[0]) * c as f64 / CELLS as f64
                };
                cells.push((u1, s0 + me.integral(u0, u1)));
            }
        }
        me.cells = cells;
        Ok(me)
    }

    /// `|dp/du|` at `u`.
    fn speed(&self, u: f64) -> f64 {
        self.spline.eval(u)[1].norm()
    }

    /// Arc length from `a` to `b` by 5-point Gauss-Legendre.
    fn integral(&self, a: f64, b: f64) -> f64 {
        let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
        h * GL5
            .iter()
            .map(|&(x, w)| w * self.speed(m + h * x))
            .sum::<f64>()
    }

    /// Arc length \[m\] at each waypoint, from 0 to the length.
    pub fn waypoint_distances(&self) -> Vec<f64> {
        self.cells.iter().step_by(CELLS).map(|&(_, s)| s).collect()
    }

    /// The spline parameter `u` (chord length) at arc length `s` \[m\].
    pub fn parameter_at(&self, s: f64) -> f64 {
        let n = self.cells.len();
        let s = s.clamp(0.0, self.cells[n - 1].1);
        let i = self.cells[1..n - 1].partition_point(|&(_, sc)| sc <= s);
        let ((u0, s0), (u1, s1)) = (self.cells[i], self.cells[i + 1]);
        let mut u = u0 + (u1 - u0) * (s - s0) / (s1 - s0);
        for _ in 0..50 {
            let f = s0 + self.integral(u0, u) - s;
            let next = (u - f / self.speed(u)).clamp(u0, u1);
            let done = (next - u).abs() <= 1e-15 * (1.0 + u.abs());
            u = next;
            if done {
                break;
            }
        }
        u
    }
}

impl Path for CubicSpline {
    fn length(&self) -> f64 {
        self.cells[self.cells.len() - 1].1
    }
    fn eval(&self, s: f64) -> PathPoint {
        let u = self.parameter_at(s);
        let [p, d, dd] = self.spline.eval(u);
        let speed = d.norm();
        let t = d / speed;
        PathPoint {
            p,
            dp: t,
            ddp: (dd - t * t.dot(&dd)) / (speed * speed),
        }
    }
    fn breakpoints(&self) -> Vec<f64> {
        Vec::new()
    }
}
