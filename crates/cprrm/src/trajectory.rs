//! Reference trajectories of the carrier (`docs/model.md`, section 5): a
//! straight line with a trapezoidal speed profile.
//!
//! Every path implements [`Trajectory`], so that the simulator can treat
//! future paths the same way. A path is C1 in time (position and velocity are
//! continuous); the acceleration jumps at *breakpoints*, which the simulator
//! should hit as integration step boundaries ([`Trajectory::next_breakpoint`]).

use nalgebra::Vector3;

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
}

/// Trapezoidal speed profile along a path: the speed ramps linearly from 0 to
/// `v_max` over `ramp_s`, cruises, and ramps down to 0 over `ramp_s`.
///
/// If the distance is too short to reach `v_max` (`distance < v_max ramp_s`),
/// the profile is triangular with the same acceleration `a = v_max / ramp_s`:
/// it peaks at `sqrt(a distance) < v_max` after `sqrt(distance / a)` and has
/// no cruise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrapezoidalProfile {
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

impl TrapezoidalProfile {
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
}

fn positive(name: &'static str, value: f64) -> Result<(), TrajectoryError> {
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
