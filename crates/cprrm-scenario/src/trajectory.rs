//! `[trajectory]` built into the library's path and timing, every point
//! checked against the workspace box.

use super::*;
use cprrm::geometry::Geometry;
use cprrm::trajectory::{
    CubicSpline, Helix, Line, Path as TrajectoryPath, PathTrajectory, Polyline, Quintic, SCurve,
    SplineEnds, Stops, StraightLine, TimeScaling, Timed, TimedSpline, Trajectory, Trapezoid,
    Waypoint,
};
use nalgebra::Vector3;
use std::path::Path;
use std::sync::Arc;

/// What `[trajectory]` builds.
pub(crate) struct BuiltTrajectory {
    /// The reference motion.
    pub(crate) trajectory: Arc<dyn Trajectory>,
    /// Its point at `t = 0` \[m\], the initial carrier position.
    pub(crate) start: Vector3<f64>,
    /// Whether it is the straight line from `start_m` to `end_m`, whose
    /// errors name those keys.
    pub(crate) is_line: bool,
}

/// The workspace box as the error messages show it.
pub(crate) fn box_bounds(ws: &WorkspaceSection) -> String {
    format!(
        "the workspace box is 0 <= x <= {}, 0 <= y <= {}, -{} <= z < 0 m",
        num(ws.d_m),
        num(ws.s_m),
        num(ws.v_m)
    )
}

/// A point of the trajectory's data under `key`: finite, in the box, and not
/// on a cable's anchor.
pub(crate) fn trajectory_point(
    key: &str,
    p: [f64; 3],
    geometry: &Geometry,
    ws: &WorkspaceSection,
) -> Result<Vector3<f64>, ScenarioError> {
    finite_all(key, &p)?;
    let v = Vector3::from(p);
    let (lo, hi) = (geometry.lower(), geometry.upper());
    let point_mass_box =
        lo == Vector3::new(0.0, 0.0, -ws.v_m) && hi == Vector3::new(ws.d_m, ws.s_m, 0.0);
    if !geometry.contains(&v) && !point_mass_box {
        return Err(invalid(
            key,
            format!(
                "= {} m is outside the workspace box {} .. {} m (workspace.lower_m .. upper_m)",
                nums(&p),
                nums(lo.as_slice()),
                nums(hi.as_slice())
            ),
        ));
    }
    if !geometry.contains(&v) {
        return Err(invalid(
            key,
            format!(
                "= {} m is outside the workspace box 0 <= x <= {}, 0 <= y <= {}, -{} <= z < 0 m",
                nums(&p),
                num(ws.d_m),
                num(ws.s_m),
                num(ws.v_m)
            ),
        ));
    }
    if let Some(c) = geometry.degenerate_cable_at(&v) {
        return Err(invalid(
            key,
            format!(
                "= {} m puts cable {c}'s attachment on its anchor (a route of zero length, where the cable direction is undefined)",
                nums(&p)
            ),
        ));
    }
    Ok(v)
}

/// `[trajectory]`: the path and its time scaling, with the defaults that fit
/// the box. The paper's line with a trapezoid is a [`StraightLine`], as it
/// always was.
pub(crate) fn build_trajectory(
    tr: &TrajectorySection,
    ws: &WorkspaceSection,
    geometry: &Geometry,
) -> Result<BuiltTrajectory, ScenarioError> {
    let kind = tr.path.unwrap_or_default();
    let timing = tr.timing.unwrap_or(if kind == PathKind::File {
        TimingKind::Timed
    } else {
        TimingKind::Trapezoid
    });
    let point = |key: &str, p: [f64; 3]| trajectory_point(key, p, geometry, ws);
    if kind == PathKind::Line && timing == TimingKind::Trapezoid {
        let start = point("trajectory.start_m", tr.start_m)?;
        let end = point("trajectory.end_m", tr.end_m)?;
        positive("trajectory.v_max_m_per_s", tr.v_max_m_per_s)?;
        positive("trajectory.ramp_s", tr.ramp_s)?;
        let line =
            StraightLine::new(start, end, tr.v_max_m_per_s, tr.ramp_s).map_err(trajectory_error)?;
        return Ok(BuiltTrajectory {
            trajectory: Arc::new(line),
            start,
            is_line: true,
        });
    }
    let v_max = positive("trajectory.v_max_m_per_s", tr.v_max_m_per_s)?;
    let ramp = positive("trajectory.ramp_s", tr.ramp_s)?;
    let (lo, hi) = (geometry.lower(), geometry.upper());
    let point_mass_box =
        lo == Vector3::new(0.0, 0.0, -ws.v_m) && hi == Vector3::new(ws.d_m, ws.s_m, 0.0);
    // The box's extent `d x s x v` (a general box for a 3R3T platform).
    let (d, s, v) = (hi.x - lo.x, hi.y - lo.y, hi.z - lo.z);
    let waypoints = || -> Result<Vec<Vector3<f64>>, ScenarioError> {
        let given = tr.waypoints_m.clone().unwrap_or_else(|| {
            if point_mass_box {
                vec![
                    [0.3 * d, 0.3 * s, -0.6 * v],
                    [0.7 * d, 0.3 * s, -0.5 * v],
                    [0.7 * d, 0.7 * s, -0.4 * v],
                    [0.3 * d, 0.7 * s, -0.5 * v],
                ]
            } else {
                // The same square at fractions of a general box.
                let at = |f: [f64; 3]| [0, 1, 2].map(|c| lo[c] + f[c] * (hi[c] - lo[c]));
                vec![
                    at([0.3, 0.3, 0.4]),
                    at([0.7, 0.3, 0.5]),
                    at([0.7, 0.7, 0.6]),
                    at([0.3, 0.7, 0.5]),
                ]
            }
        });
        if given.len() < 2 {
            return Err(invalid(
                "trajectory.waypoints_m",
                format!("needs at least 2 points, got {}", given.len()),
            ));
        }
        given
            .iter()
            .enumerate()
            .map(|(i, p)| point(&format!("trajectory.waypoints_m[{}]", i + 1), *p))
            .collect()
    };
    let not_timed = || {
        invalid(
            "trajectory.timing",
            format!(
                "= \"timed\" takes the times from the data: use path = \"file\", or \"spline\" with times_s (path is \"{}\")",
                format!("{kind:?}").to_lowercase()
            ),
        )
    };
    let mut stops: Vec<f64> = Vec::new();
    let path: Arc<dyn TrajectoryPath> = match kind {
        PathKind::Line => {
            let start = point("trajectory.start_m", tr.start_m)?;
            let end = point("trajectory.end_m", tr.end_m)?;
            Arc::new(Line::new(start, end).map_err(trajectory_error)?)
        }
        PathKind::Waypoints => {
            let pts = waypoints()?;
            let interior = pts.len() - 2;
            let kinds: Vec<Waypoint> = match &tr.blend {
                Some(b) if b.len() != interior => {
                    return Err(invalid(
                        "trajectory.blend",
                        format!(
                            "has {} entries; it needs one per interior waypoint (all but the first and the last): {interior}",
                            b.len()
                        ),
                    ))
                }
                Some(b) => b
                    .iter()
                    .map(|&x| if x { Waypoint::Blend } else { Waypoint::Stop })
                    .collect(),
                None if tr.stop_at_waypoints == Some(true) => vec![Waypoint::Stop; interior],
                None => vec![Waypoint::Blend; interior],
            };
            let radius = positive(
                "trajectory.blend_radius_m",
                tr.blend_radius_m.unwrap_or(0.05 * d.min(s)),
            )?;
            let poly = Polyline::new(&pts, &kinds, radius).map_err(trajectory_error)?;
            stops = poly.stop_distances().to_vec();
            Arc::new(poly)
        }
        PathKind::Circle | PathKind::Helix => {
            let centre = tr.centre_m.unwrap_or(if point_mass_box {
                [0.5 * d, 0.5 * s, -0.5 * v]
            } else {
                [0, 1, 2].map(|c| 0.5 * (lo[c] + hi[c]))
            });
            finite_all("trajectory.centre_m", &centre)?;
            let normal = tr.normal.unwrap_or([0.0, 0.0, 1.0]);
            finite_all("trajectory.normal", &normal)?;
            let pitch = match (kind, tr.pitch_m) {
                (PathKind::Circle, Some(p)) if p != 0.0 => {
                    return Err(invalid(
                        "trajectory.pitch_m",
                        format!("= {} is for path = \"helix\"; a circle has none", num(p)),
                    ))
                }
                (PathKind::Circle, _) => 0.0,
                (_, p) => finite("trajectory.pitch_m", p.unwrap_or(0.1 * v))?,
            };
            Arc::new(
                Helix::new(
                    Vector3::from(centre),
                    positive(
                        "trajectory.radius_m",
                        tr.radius_m.unwrap_or(0.25 * d.min(s)),
                    )?,
                    Vector3::from(normal),
                    positive("trajectory.turns", tr.turns.unwrap_or(1.0))?,
                    pitch,
                )
                .map_err(trajectory_error)?,
            )
        }
        PathKind::Spline => {
            let pts = waypoints()?;
            let n = pts.len();
            let ends = match tr.spline_ends.unwrap_or_default() {
                SplineEndsKind::Natural => SplineEnds::Natural,
                SplineEndsKind::Clamped => SplineEnds::Clamped(
                    (pts[1] - pts[0]).normalize(),
                    (pts[n - 1] - pts[n - 2]).normalize(),
                ),
            };
            let spline = CubicSpline::new(&pts, ends).map_err(trajectory_error)?;
            if timing == TimingKind::Timed {
                let times = tr.times_s.as_ref().ok_or_else(|| {
                    invalid(
                        "trajectory.times_s",
                        "must be given for timing = \"timed\" with path = \"spline\": one time [s] per waypoint",
                    )
                })?;
                if times.len() != n {
                    return Err(invalid(
                        "trajectory.times_s",
                        format!(
                            "has {} entries; it needs one per waypoint: {n}",
                            times.len()
                        ),
                    ));
                }
                finite_all("trajectory.times_s", times)?;
                let scaling =
                    Timed::new(times, &spline.waypoint_distances()).map_err(trajectory_error)?;
                let traj = PathTrajectory::new(Arc::new(spline), Arc::new(scaling))
                    .map_err(trajectory_error)?;
                return finish(traj, geometry, ws);
            }
            Arc::new(spline)
        }
        PathKind::File => {
            let name = tr.file.as_ref().ok_or_else(|| {
                invalid(
                    "trajectory.file",
                    "must be given for path = \"file\": a CSV of rows t,x,y,z",
                )
            })?;
            let poses = pose_file::read_csv(Path::new(name)).map_err(trajectory_error)?;
            for (k, p) in poses.points.iter().enumerate() {
                if !geometry.contains(p) {
                    return Err(invalid(
                        "trajectory.file",
                        format!(
                            "= \"{name}\": data row {} at {} m is outside the workspace box; {}",
                            k + 1,
                            nums(p.as_slice()),
                            box_bounds(ws)
                        ),
                    ));
                }
            }
            if timing == TimingKind::Timed {
                let traj = TimedSpline::new(&poses).map_err(trajectory_error)?;
                return finish(traj, geometry, ws);
            }
            let mut pts = poses.points.clone();
            pts.dedup();
            Arc::new(CubicSpline::new(&pts, SplineEnds::Natural).map_err(trajectory_error)?)
        }
    };
    // The time scaling, rest to rest between stops.
    let length = path.length();
    let mut bounds = vec![0.0];
    bounds.extend(stops.iter().copied());
    bounds.push(length);
    if let Some(t) = tr.duration_s {
        positive("trajectory.duration_s", t)?;
    }
    let part = |len: f64| -> Result<Arc<dyn TimeScaling>, ScenarioError> {
        let duration = tr.duration_s.map(|t| {
            if stops.is_empty() {
                t
            } else {
                t * len / length
            }
        });
        Ok(match timing {
            TimingKind::Trapezoid => {
                Arc::new(Trapezoid::new(len, v_max, ramp).map_err(trajectory_error)?)
            }
            TimingKind::SCurve => {
                let a = match tr.a_max_m_per_s2 {
                    Some(a) => positive("trajectory.a_max_m_per_s2", a)?,
                    None => v_max / ramp,
                };
                let j = match tr.j_max_m_per_s3 {
                    Some(j) => positive("trajectory.j_max_m_per_s3", j)?,
                    None => 4.0 * a / ramp,
                };
                Arc::new(SCurve::new(len, v_max, a, j, duration).map_err(trajectory_error)?)
            }
            TimingKind::Quintic => Arc::new(
                match duration {
                    Some(t) => Quintic::new(len, t),
                    None => Quintic::with_peak_speed(len, v_max),
                }
                .map_err(trajectory_error)?,
            ),
            TimingKind::Timed => return Err(not_timed()),
        })
    };
    let parts = bounds
        .windows(2)
        .map(|w| part(w[1] - w[0]))
        .collect::<Result<Vec<_>, _>>()?;
    let scaling: Arc<dyn TimeScaling> = if parts.len() == 1 {
        parts.into_iter().next().expect("one part")
    } else {
        Arc::new(Stops::new(parts))
    };
    let traj = PathTrajectory::new(path, scaling).map_err(trajectory_error)?;
    finish(traj, geometry, ws)
}

/// The built trajectory with its start point, checked like a given point,
/// and its sampled points checked against the box.
pub(crate) fn finish(
    traj: impl Trajectory + 'static,
    geometry: &Geometry,
    ws: &WorkspaceSection,
) -> Result<BuiltTrajectory, ScenarioError> {
    let start = trajectory_point("trajectory", traj.eval(0.0).p.into(), geometry, ws)?;
    for k in 0..=REACH_SAMPLES {
        let f = k as f64 / REACH_SAMPLES as f64;
        let p = traj.point_at_fraction(f);
        if !geometry.contains(&p) {
            return Err(invalid(
                "trajectory",
                format!(
                    "leaves the workspace box at {} m ({:.0}% along the path); {}",
                    nums(p.as_slice()),
                    100.0 * f,
                    box_bounds(ws)
                ),
            ));
        }
    }
    Ok(BuiltTrajectory {
        trajectory: Arc::new(traj),
        start,
        is_line: false,
    })
}
