//! Interference of the cables (`model.md` section 10, WireX's
//! `Interference.cpp`, CASPR's interference conditions): with each other,
//! with the platform's body and with obstacles, at one pose and along a
//! path.
//!
//! A cable is the straight segment from its platform attachment
//! `P_i = r + R b_i` to its frame anchor `a_i` (and, for a ring route, on to
//! its second anchor). Three kinds of contact:
//!
//! - **cable-cable**: the minimum distance between two segments of different
//!   cables (closest points of two segments, Ericson 2005, section 5.1.9).
//!   Two segments that share an end point (the same anchor, or the same
//!   attachment: a point mass, or cables attached at one point like
//!   `ipanema1`'s `i` and `i + 4`) always touch there, so they are not
//!   compared;
//! - **cable-platform**: a cable passes through the convex hull of the
//!   platform's attachment points (a polygon when they are coplanar)
//!   anywhere but at its own attachment;
//! - **cable-obstacle**: the distance from a segment to a box or a cylinder
//!   ([`Obstacle`]), minimised along the segment (the distance to a convex
//!   set is convex along a line).
//!
//! Two things are in contact when their distance is at most
//! [`InterferenceSpec::clearance_m`] (for example the cable diameter for
//! cable-cable, 0 for exact touching).

use crate::geometry::Geometry;
use crate::platform::Pose;
use nalgebra::Vector3;
use serde::Serialize;

/// Distance \[m\] below which a point counts as on a plane of the
/// platform's hull.
const PLANE_TOL_M: f64 = 1e-9;

/// An obstacle in the world frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Obstacle {
    /// An axis-aligned box.
    Box {
        /// Its name (for the reports).
        name: String,
        /// Centre \[m\].
        center_m: [f64; 3],
        /// Edge lengths along x, y, z \[m\], each > 0.
        size_m: [f64; 3],
    },
    /// A solid cylinder between the centres of its end faces.
    Cylinder {
        /// Its name.
        name: String,
        /// Centre of one end face \[m\].
        from_m: [f64; 3],
        /// Centre of the other \[m\].
        to_m: [f64; 3],
        /// Radius \[m\], > 0.
        radius_m: f64,
    },
}

impl Obstacle {
    /// The obstacle's name.
    pub fn name(&self) -> &str {
        match self {
            Obstacle::Box { name, .. } | Obstacle::Cylinder { name, .. } => name,
        }
    }

    /// Distance \[m\] from `q` to the obstacle (0 inside).
    pub fn distance(&self, q: &Vector3<f64>) -> f64 {
        match self {
            Obstacle::Box {
                center_m, size_m, ..
            } => {
                let d = (q - Vector3::from(*center_m)).abs() - Vector3::from(*size_m) * 0.5;
                d.map(|v| v.max(0.0)).norm()
            }
            Obstacle::Cylinder {
                from_m,
                to_m,
                radius_m,
                ..
            } => {
                let a = Vector3::from(*from_m);
                let axis = Vector3::from(*to_m) - a;
                let len = axis.norm();
                let u = axis / len;
                let s = (q - a).dot(&u);
                let r = (q - a - s * u).norm();
                let dr = (r - radius_m).max(0.0);
                let ds = if s < 0.0 {
                    -s
                } else if s > len {
                    s - len
                } else {
                    0.0
                };
                (dr * dr + ds * ds).sqrt()
            }
        }
    }

    /// The smallest distance \[m\] from the segment `p..q` to the obstacle:
    /// golden-section search of the convex distance along the segment.
    pub fn segment_distance(&self, p: &Vector3<f64>, q: &Vector3<f64>) -> f64 {
        let f = |t: f64| self.distance(&(p + (q - p) * t));
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut a, mut b) = (0.0, 1.0);
        let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
        let (mut fc, mut fd) = (f(c), f(d));
        for _ in 0..80 {
            if fc <= fd {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = f(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = f(d);
            }
        }
        f(0.0).min(f(1.0)).min(fc).min(fd)
    }
}

/// What is checked, and when things count as touching.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct InterferenceSpec {
    /// Distance \[m\] at or below which two things are in contact (>= 0).
    pub clearance_m: f64,
    /// The obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Whether to check the cables against the platform's hull (3R3T).
    pub platform: bool,
}

/// Two things that touch, or their closest approach.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Pair {
    /// Cables `a < b` (1-based).
    CableCable {
        /// The first cable.
        a: usize,
        /// The second cable.
        b: usize,
    },
    /// A cable (1-based) through the platform's hull.
    CablePlatform {
        /// The cable.
        cable: usize,
    },
    /// A cable (1-based) and an obstacle (by name).
    CableObstacle {
        /// The cable.
        cable: usize,
        /// The obstacle's name.
        obstacle: String,
    },
}

impl std::fmt::Display for Pair {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Pair::CableCable { a, b } => write!(f, "cables {a} and {b}"),
            Pair::CablePlatform { cable } => write!(f, "cable {cable} and the platform"),
            Pair::CableObstacle { cable, obstacle } => {
                write!(f, "cable {cable} and obstacle {obstacle:?}")
            }
        }
    }
}

/// The interference at one pose.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct PoseInterference {
    /// The closest pair of cables and their distance \[m\] (`None` with
    /// fewer than two comparable cables).
    pub cable_cable: Option<(Pair, f64)>,
    /// The closest cable-obstacle pair and its distance \[m\] (`None`
    /// without obstacles).
    pub cable_obstacle: Option<(Pair, f64)>,
    /// The cables that pass through the platform's hull.
    pub through_platform: Vec<usize>,
    /// Every pair at or below the clearance.
    pub contacts: Vec<(Pair, f64)>,
}

impl PoseInterference {
    /// Whether nothing touches.
    pub fn is_free(&self) -> bool {
        self.contacts.is_empty()
    }

    /// The smallest clearance \[m\] of the cable-cable and cable-obstacle
    /// pairs (`+inf` when there is none; 0 for a cable through the platform).
    pub fn min_distance_m(&self) -> f64 {
        let mut d = f64::INFINITY;
        for (_, v) in self.cable_cable.iter().chain(self.cable_obstacle.iter()) {
            d = d.min(*v);
        }
        if !self.through_platform.is_empty() {
            d = 0.0;
        }
        d
    }
}

/// Closest distance \[m\] between segments `p1..q1` and `p2..q2` (Ericson,
/// Real-Time Collision Detection, 5.1.9).
pub fn segment_segment_distance(
    p1: &Vector3<f64>,
    q1: &Vector3<f64>,
    p2: &Vector3<f64>,
    q2: &Vector3<f64>,
) -> f64 {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.dot(&d1);
    let e = d2.dot(&d2);
    let f = d2.dot(&r);
    let eps = 1e-30;
    let (s, t);
    if a <= eps && e <= eps {
        return r.norm();
    }
    if a <= eps {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= eps {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > eps * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    ((p1 + d1 * s) - (p2 + d2 * t)).norm()
}

/// The cables' segments at `pose`: `(cable 0-based, attachment, anchor)`.
pub fn cable_segments(geometry: &Geometry, pose: &Pose) -> Vec<Segment> {
    Checker::new(geometry, &InterferenceSpec::default())
        .segments(pose)
        .to_vec()
}

/// The half-spaces `n . x <= h` of the convex hull of `points` (brute force
/// over triples, for the few attachment points of a platform). Coplanar
/// points give their polygon: the plane twice and the in-plane edges.
/// Empty when the points span less than a plane.
pub fn hull_halfspaces(points: &[Vector3<f64>]) -> Vec<(Vector3<f64>, f64)> {
    let m = points.len();
    let mut planes: Vec<(Vector3<f64>, f64)> = Vec::new();
    let mut flat_normal = None;
    let push = |planes: &mut Vec<(Vector3<f64>, f64)>, n: Vector3<f64>, h: f64| {
        if !planes
            .iter()
            .any(|(o, oh)| (o - n).norm() < 1e-9 && (oh - h).abs() < PLANE_TOL_M)
        {
            planes.push((n, h));
        }
    };
    for i in 0..m {
        for j in i + 1..m {
            for k in j + 1..m {
                let n = (points[j] - points[i]).cross(&(points[k] - points[i]));
                if n.norm() < 1e-12 {
                    continue;
                }
                let n = n.normalize();
                let h = n.dot(&points[i]);
                let side: Vec<f64> = points.iter().map(|p| n.dot(p) - h).collect();
                let above = side.iter().any(|&s| s > PLANE_TOL_M);
                let below = side.iter().any(|&s| s < -PLANE_TOL_M);
                match (above, below) {
                    (false, false) => flat_normal = Some(n),
                    (false, true) => push(&mut planes, n, h),
                    (true, false) => push(&mut planes, -n, -h),
                    (true, true) => {}
                }
            }
        }
    }
    if let (Some(n), true) = (flat_normal, planes.is_empty()) {
        let h = n.dot(&points[0]);
        push(&mut planes, n, h);
        push(&mut planes, -n, -h);
        for i in 0..m {
            for j in 0..m {
                if i == j {
                    continue;
                }
                let e = n.cross(&(points[j] - points[i]));
                if e.norm() < 1e-12 {
                    continue;
                }
                let e = e.normalize();
                let h = e.dot(&points[i]);
                if points.iter().all(|p| e.dot(p) - h <= PLANE_TOL_M) {
                    push(&mut planes, e, h);
                }
            }
        }
    }
    planes
}

/// Whether the segment from `p` (a cable's attachment, on the hull) to `q`
/// enters the hull `planes` anywhere farther than `clearance + 1e-9` m from
/// `p` (Cyrus-Beck clipping).
fn crosses_hull(planes: &[(Vector3<f64>, f64)], p: &Vector3<f64>, q: &Vector3<f64>) -> bool {
    if planes.is_empty() {
        return false;
    }
    let d = q - p;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (n, h) in planes {
        let num = h + PLANE_TOL_M - n.dot(p);
        let den = n.dot(&d);
        if den.abs() < 1e-300 {
            if num < 0.0 {
                return false;
            }
        } else if den > 0.0 {
            t1 = t1.min(num / den);
        } else {
            t0 = t0.max(num / den);
        }
        if t0 > t1 {
            return false;
        }
    }
    t1 * d.norm() > 10.0 * PLANE_TOL_M
}

/// The interference at `pose` of the cables of `geometry` under `spec`
/// (a [`Checker`] for one pose; prepare one [`Checker`] to check many).
pub fn at_pose(geometry: &Geometry, pose: &Pose, spec: &InterferenceSpec) -> PoseInterference {
    Checker::new(geometry, spec).at_pose(pose)
}

/// Whether two points coincide (within 1e-12 m): segments that share an end
/// point touch there and are not compared.
fn close(a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
    (a - b).norm_squared() < 1e-24
}

/// One cable segment at a pose: its cable (0-based), the platform attachment
/// and the frame anchor \[m\].
pub type Segment = (usize, Vector3<f64>, Vector3<f64>);

/// The interference checks of one robot, prepared once for many poses: the
/// segments' anchors, the platform's hull in its body frame (the hull of
/// `R b_i + r` is `R hull(b_i) + r`, so it is computed once, not at every
/// pose), and the buffers of the last pose, so that a check allocates
/// nothing while nothing touches.
#[derive(Debug, Clone)]
pub struct Checker {
    spec: InterferenceSpec,
    /// Per cable: its attachment in the platform frame \[m\].
    attachments: Vec<Vector3<f64>>,
    /// Per segment: its cable and frame anchor \[m\].
    anchors: Vec<(usize, Vector3<f64>)>,
    /// The half-spaces `n . b <= h` of the attachments' hull in the
    /// platform frame (empty without the platform check).
    hull: Vec<(Vector3<f64>, f64)>,
    /// The pairs of segments `(x, y, k)` that can be compared: of
    /// different cables, with different anchors and attachments (`k`
    /// numbers every pair, compared or not, in [`cable_segments`] order).
    pairs: Vec<(usize, usize, usize)>,
    /// The segments at the last pose.
    segments: Vec<Segment>,
    /// The hull at the last pose.
    planes: Vec<(Vector3<f64>, f64)>,
}

impl Checker {
    /// Prepare the checks of `spec` for the cables of `geometry`.
    pub fn new(geometry: &Geometry, spec: &InterferenceSpec) -> Self {
        let attachments: Vec<Vector3<f64>> =
            geometry.routes().iter().map(|r| r.attachment_m).collect();
        let anchors: Vec<(usize, Vector3<f64>)> = geometry
            .routes()
            .iter()
            .enumerate()
            .flat_map(|(i, r)| r.anchors().map(move |a| (i, a)))
            .collect();
        let mut pairs = Vec::new();
        let mut k = 0;
        for (x, (ci, ai)) in anchors.iter().enumerate() {
            for (y, (cj, aj)) in anchors.iter().enumerate().skip(x + 1) {
                let (bi, bj) = (&attachments[*ci], &attachments[*cj]);
                if ci != cj && !close(ai, aj) && !close(bi, bj) {
                    pairs.push((x, y, k));
                }
                k += 1;
            }
        }
        let hull = if spec.platform {
            hull_halfspaces(&attachments)
        } else {
            Vec::new()
        };
        Self {
            spec: spec.clone(),
            attachments,
            anchors,
            hull,
            pairs,
            segments: Vec::new(),
            planes: Vec::new(),
        }
    }

    /// The spec checked.
    pub fn spec(&self) -> &InterferenceSpec {
        &self.spec
    }

    /// The cables' segments at `pose`, as [`cable_segments`] gives them.
    pub fn segments(&mut self, pose: &Pose) -> &[Segment] {
        self.place(pose);
        &self.segments
    }

    fn place(&mut self, pose: &Pose) {
        self.segments.clear();
        for &(i, a) in &self.anchors {
            let p = pose.position_m + pose.orientation * self.attachments[i];
            self.segments.push((i, p, a));
        }
    }

    /// The interference at `pose`.
    pub fn at_pose(&mut self, pose: &Pose) -> PoseInterference {
        self.at_pose_with(pose, |_, _, _, _| {})
    }

    /// The interference at `pose`, calling `pair(k, s_i, s_j, d)` for each
    /// compared pair of segments of different cables with their distance
    /// `d` \[m\]; `k` numbers every pair of segments (compared or not) in
    /// [`cable_segments`] order.
    pub fn at_pose_with(
        &mut self,
        pose: &Pose,
        mut pair: impl FnMut(usize, &Segment, &Segment, f64),
    ) -> PoseInterference {
        if self.pairs.is_empty() && self.spec.obstacles.is_empty() && self.hull.is_empty() {
            // Nothing to compare (a point mass's cables all meet at it).
            return PoseInterference::default();
        }
        self.place(pose);
        let segs = &self.segments;
        let spec = &self.spec;
        let mut contacts = Vec::new();
        let mut cable_cable: Option<(Pair, f64)> = None;
        for &(x, y, k) in &self.pairs {
            let (si, sj) = (&segs[x], &segs[y]);
            let ((ci, pi, ai), (cj, pj, aj)) = (si, sj);
            // A cable attached where another leaves the frame touches it there.
            if close(pi, aj) || close(ai, pj) {
                continue;
            }
            let d = segment_segment_distance(pi, ai, pj, aj);
            pair(k, si, sj, d);
            let cc = || Pair::CableCable {
                a: ci.min(cj) + 1,
                b: ci.max(cj) + 1,
            };
            if d <= spec.clearance_m {
                contacts.push((cc(), d));
            }
            if cable_cable.as_ref().is_none_or(|(_, m)| d < *m) {
                cable_cable = Some((cc(), d));
            }
        }
        // The closest cable-obstacle pair by index, named at the end.
        let mut cable_obstacle: Option<(usize, usize, f64)> = None;
        for (oi, o) in spec.obstacles.iter().enumerate() {
            for (ci, p, a) in segs {
                let d = o.segment_distance(p, a);
                if d <= spec.clearance_m {
                    contacts.push((
                        Pair::CableObstacle {
                            cable: ci + 1,
                            obstacle: o.name().to_string(),
                        },
                        d,
                    ));
                }
                if cable_obstacle.is_none_or(|(_, _, m)| d < m) {
                    cable_obstacle = Some((oi, *ci, d));
                }
            }
        }
        let cable_obstacle = cable_obstacle.map(|(oi, ci, d)| {
            (
                Pair::CableObstacle {
                    cable: ci + 1,
                    obstacle: spec.obstacles[oi].name().to_string(),
                },
                d,
            )
        });
        let mut through_platform = Vec::new();
        // The hull is empty without the platform check.
        if !self.hull.is_empty() {
            self.planes.clear();
            for (n, h) in &self.hull {
                let n = pose.orientation * n;
                self.planes.push((n, h + n.dot(&pose.position_m)));
            }
            for (ci, p, a) in segs {
                if crosses_hull(&self.planes, p, a) && !through_platform.contains(&(ci + 1)) {
                    through_platform.push(ci + 1);
                    contacts.push((Pair::CablePlatform { cable: ci + 1 }, 0.0));
                }
            }
        }
        PoseInterference {
            cable_cable,
            cable_obstacle,
            through_platform,
            contacts,
        }
    }
}

/// One sample of [`along_path`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClearanceSample {
    /// Time \[s\].
    pub t_s: f64,
    /// Smallest cable-cable distance \[m\] (`None`: nothing to compare).
    pub cable_cable_m: Option<f64>,
    /// Smallest cable-obstacle distance \[m\] (`None`: no obstacle).
    pub cable_obstacle_m: Option<f64>,
    /// Cables through the platform's hull.
    pub through_platform: Vec<usize>,
    /// Whether something is in contact.
    pub contact: bool,
}

/// The first contact along a path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FirstContact {
    /// Time \[s\], located by bisection to [`CONTACT_TIME_TOLERANCE_S`]
    /// between the last free sample and the first one in contact (0 when the
    /// path starts in contact).
    pub t_s: f64,
    /// The pairs in contact there.
    pub pairs: Vec<Pair>,
}

/// Time tolerance \[s\] of the first contact's bisection.
pub const CONTACT_TIME_TOLERANCE_S: f64 = 1e-9;

/// The interference along a path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathInterference {
    /// Samples, evenly spaced in time over `[0, duration]`.
    pub samples: Vec<ClearanceSample>,
    /// The first contact, if any.
    pub first_contact: Option<FirstContact>,
    /// The smallest distance \[m\] over the samples (cable-cable and
    /// cable-obstacle), with its pair and time.
    pub min_clearance: Option<(Pair, f64, f64)>,
}

/// The interference of the cables of `geometry` along the path
/// `pose_at(t)`, `t` in `[0, duration_s]`, at `n_samples >= 2` instants
/// evenly spaced, with the first contact located by bisection. This is the
/// function for `check` and a run's verdict: any pose function (a 3T
/// carrier is `Pose::at(p)`) and the spec of the scenario.
///
/// # Panics
/// If `n_samples < 2` or `duration_s` is not finite and >= 0 (programmer
/// errors; the CLI validates both).
pub fn along_path<F>(
    geometry: &Geometry,
    pose_at: F,
    duration_s: f64,
    n_samples: usize,
    spec: &InterferenceSpec,
) -> PathInterference
where
    F: Fn(f64) -> Pose + Sync,
{
    assert!(n_samples >= 2, "at least two samples");
    assert!(duration_s.is_finite() && duration_s >= 0.0, "a duration");
    use rayon::prelude::*;
    let last = n_samples - 1;
    let times: Vec<f64> = (0..n_samples)
        .map(|j| {
            if j == last {
                duration_s
            } else {
                duration_s * j as f64 / last as f64
            }
        })
        .collect();
    let states: Vec<PoseInterference> = times
        .par_iter()
        .map_init(
            || Checker::new(geometry, spec),
            |c, &t| c.at_pose(&pose_at(t)),
        )
        .collect();
    let samples = times
        .iter()
        .zip(&states)
        .map(|(&t, s)| ClearanceSample {
            t_s: t,
            cable_cable_m: s.cable_cable.as_ref().map(|c| c.1),
            cable_obstacle_m: s.cable_obstacle.as_ref().map(|c| c.1),
            through_platform: s.through_platform.clone(),
            contact: !s.is_free(),
        })
        .collect::<Vec<_>>();
    let first_contact = states.iter().position(|s| !s.is_free()).map(|j| {
        if j == 0 {
            return FirstContact {
                t_s: times[0],
                pairs: states[0].contacts.iter().map(|c| c.0.clone()).collect(),
            };
        }
        let (mut lo, mut hi) = (times[j - 1], times[j]);
        let mut at_hi = states[j].clone();
        let mut checker = Checker::new(geometry, spec);
        while hi - lo > CONTACT_TIME_TOLERANCE_S {
            let mid = 0.5 * (lo + hi);
            let s = checker.at_pose(&pose_at(mid));
            if s.is_free() {
                lo = mid;
            } else {
                hi = mid;
                at_hi = s;
            }
        }
        FirstContact {
            t_s: hi,
            pairs: at_hi.contacts.iter().map(|c| c.0.clone()).collect(),
        }
    });
    let mut min_clearance: Option<(Pair, f64, f64)> = None;
    for (t, s) in times.iter().zip(&states) {
        for (p, d) in s.cable_cable.iter().chain(s.cable_obstacle.iter()) {
            if min_clearance.as_ref().is_none_or(|m| *d < m.1) {
                min_clearance = Some((p.clone(), *d, *t));
            }
        }
    }
    PathInterference {
        samples,
        first_contact,
        min_clearance,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Route;

    /// A crossed 8-cable robot: cables 1 and 2 are the test pair, derived by
    /// hand. Cable 1 runs in the plane y = 0 from the anchor a1 = (-1, 0, 1)
    /// to the attachment b1 = (0.1, 0, 0); cable 2 in the plane x = 0 from
    /// a2 = (0, -1, 6/11) to b2 = (0, 0.2, 0). With the platform at the
    /// origin, cable 1 is (-1 + 1.1 s, 0, 1 - s) and meets the z axis at
    /// s = 1/1.1, z = 1/11; cable 2 is (0, -1 + 1.2 u, (6/11)(1 - u)) and
    /// meets it at u = 1/1.2, z = (6/11)(0.2/1.2) = 1/11: they touch at
    /// (0, 0, 1/11). The other six cables go to far corners below.
    fn crossed() -> Geometry {
        let mut routes = vec![
            Route {
                anchor_m: Vector3::new(-1.0, 0.0, 1.0),
                ring_end_m: None,
                attachment_m: Vector3::new(0.1, 0.0, 0.0),
            },
            Route {
                anchor_m: Vector3::new(0.0, -1.0, 6.0 / 11.0),
                ring_end_m: None,
                attachment_m: Vector3::new(0.0, 0.2, 0.0),
            },
        ];
        for (a, b) in [
            ((1.0, 1.0, 1.0), (0.05, 0.05, 0.0)),
            ((1.0, -1.0, 1.0), (0.05, -0.05, 0.0)),
            ((1.0, 1.0, -1.0), (0.05, 0.05, -0.05)),
            ((1.0, -1.0, -1.0), (0.05, -0.05, -0.05)),
            ((-1.0, 1.0, -1.0), (-0.05, 0.05, -0.05)),
            ((-1.0, -1.0, -1.0), (-0.05, -0.05, -0.05)),
        ] {
            routes.push(Route {
                anchor_m: Vector3::new(a.0, a.1, a.2),
                ring_end_m: None,
                attachment_m: Vector3::new(b.0, b.1, b.2),
            });
        }
        Geometry::general(
            routes,
            Vector3::new(-0.5, -0.5, -0.5),
            Vector3::new(0.5, 0.5, 0.5),
            6,
        )
        .unwrap()
    }

    /// The distance between the lines of cables 1 and 2 with the platform
    /// at `(dx, 0, 0)`, by hand: the scalar triple product
    /// `(a2 - a1) . ((P + b1 - a1) x (P + b2 - a1))` is `-dx / 11` (the
    /// `dx` terms of the last two rows cancel but for the `-5/11 * 0.2 dx`
    /// of the first), over `|d1 x d2|` with `d1 = (1.1 + dx, 0, -1)` and
    /// `d2 = (dx, 1.2, -6/11)`.
    fn line_distance(dx: f64) -> f64 {
        let d1 = Vector3::new(1.1 + dx, 0.0, -1.0);
        let d2 = Vector3::new(dx, 1.2, -6.0 / 11.0);
        (dx / 11.0).abs() / d1.cross(&d2).norm()
    }

    fn spec() -> InterferenceSpec {
        InterferenceSpec {
            clearance_m: 1e-9,
            ..InterferenceSpec::default()
        }
    }

    #[test]
    fn crossed_cables_touch_at_the_derived_pose_with_the_right_pair() {
        let g = crossed();
        let r = at_pose(&g, &Pose::at(Vector3::zeros()), &spec());
        assert_eq!(r.contacts.len(), 1, "{:?}", r.contacts);
        assert_eq!(r.contacts[0].0, Pair::CableCable { a: 1, b: 2 });
        assert!(r.contacts[0].1 < 1e-12, "{}", r.contacts[0].1);
    }

    #[test]
    fn one_millimetre_away_the_cables_clear() {
        let g = crossed();
        let p = Pose::at(Vector3::new(0.001, 0.0, 0.0));
        let r = at_pose(&g, &p, &spec());
        assert!(r.is_free(), "{:?}", r.contacts);
        let (pair, d) = r.cable_cable.clone().unwrap();
        assert_eq!(pair, Pair::CableCable { a: 1, b: 2 });
        // The closest points are near the crossing, inside both segments,
        // so the segments' distance is the lines': 4.83e-5 m.
        let hand = line_distance(0.001);
        assert!((hand - 4.828e-5).abs() < 1e-8, "{hand}");
        assert!((d - hand).abs() < 1e-12, "{d} vs {hand}");
    }

    #[test]
    fn along_a_path_the_first_contact_is_located() {
        // From x = -0.01 to x = +0.01 m in 1 s: the distance is
        // line_distance(x), about 0.0483 |x|, so a clearance of 1e-6 m is
        // reached at |x| = 2.07e-5 m, t = 0.5 - 2.07e-5 / 0.02 s.
        let g = crossed();
        let path = |t: f64| Pose::at(Vector3::new(-0.01 + 0.02 * t, 0.0, 0.0));
        let spec = InterferenceSpec {
            clearance_m: 1e-6,
            ..InterferenceSpec::default()
        };
        let rep = along_path(&g, path, 1.0, 101, &spec);
        let fc = rep.first_contact.expect("a contact");
        assert_eq!(fc.pairs, vec![Pair::CableCable { a: 1, b: 2 }]);
        let x = -0.01 + 0.02 * fc.t_s;
        assert!(
            (line_distance(x) - 1e-6).abs() < 1e-12,
            "{}",
            line_distance(x)
        );
        assert!(fc.t_s < 0.5 && fc.t_s > 0.498, "{}", fc.t_s);
        let (pair, d, t) = rep.min_clearance.unwrap();
        assert_eq!(pair, Pair::CableCable { a: 1, b: 2 });
        assert!(d < 1e-12 && (t - 0.5).abs() < 1e-12, "{d} at {t}");
    }

    #[test]
    fn segment_distances_match_hand_values() {
        let o = Vector3::zeros();
        let x = Vector3::new(1.0, 0.0, 0.0);
        // Parallel segments 0.3 apart.
        let d = segment_segment_distance(
            &o,
            &x,
            &Vector3::new(0.5, 0.3, 0.0),
            &Vector3::new(2.0, 0.3, 0.0),
        );
        assert!((d - 0.3).abs() < 1e-15);
        // End to end beyond the ends: (1,0,0) to (2,1,0) is sqrt(2).
        let d = segment_segment_distance(
            &o,
            &x,
            &Vector3::new(2.0, 1.0, 0.0),
            &Vector3::new(2.0, 2.0, 0.0),
        );
        assert!((d - 2f64.sqrt()).abs() < 1e-15);
        // Skew lines: x axis and the line y = 0.5 parallel to z at x = 0.5,
        // offset 0.2 in... distance 0.5.
        let d = segment_segment_distance(
            &o,
            &x,
            &Vector3::new(0.5, 0.5, -1.0),
            &Vector3::new(0.5, 0.5, 1.0),
        );
        assert!((d - 0.5).abs() < 1e-15);
    }

    #[test]
    fn obstacles_are_measured_and_touched() {
        let b = Obstacle::Box {
            name: "table".into(),
            center_m: [0.0, 0.0, -0.5],
            size_m: [1.0, 1.0, 0.2],
        };
        // Top face at z = -0.4; a point 0.1 above its centre.
        assert!((b.distance(&Vector3::new(0.0, 0.0, -0.3)) - 0.1).abs() < 1e-15);
        // A corner: (0.5, 0.5, -0.4) to (0.8, 0.9, -0.4) is 0.5.
        assert!((b.distance(&Vector3::new(0.8, 0.9, -0.4)) - 0.5).abs() < 1e-15);
        assert_eq!(b.distance(&Vector3::new(0.1, 0.1, -0.5)), 0.0);
        let c = Obstacle::Cylinder {
            name: "post".into(),
            from_m: [0.0, 0.0, 0.0],
            to_m: [0.0, 0.0, 1.0],
            radius_m: 0.1,
        };
        assert!((c.distance(&Vector3::new(0.3, 0.0, 0.5)) - 0.2).abs() < 1e-15);
        assert!((c.distance(&Vector3::new(0.0, 0.0, 1.5)) - 0.5).abs() < 1e-15);
        // A segment passing 0.05 beside the post.
        let d = c.segment_distance(
            &Vector3::new(-1.0, 0.15, 0.5),
            &Vector3::new(1.0, 0.15, 0.5),
        );
        assert!((d - 0.05).abs() < 1e-9, "{d}");
        let d = c.segment_distance(
            &Vector3::new(-1.0, 0.05, 0.5),
            &Vector3::new(1.0, 0.05, 0.5),
        );
        assert_eq!(d, 0.0);
    }

    #[test]
    fn a_cable_through_the_platform_is_found() {
        // A flat square platform (+-0.1, +-0.1, 0) and one cable attached at
        // (0.1, 0.1, 0) whose anchor is across the platform, below it at
        // (-1, -1, -0.5): the segment passes the platform's plane z = 0 only
        // at its attachment, so it does not cross. An anchor at
        // (-1, -1, +0.0) in the plane drags it across the square: it does.
        let square = [(0.1, 0.1), (-0.1, 0.1), (-0.1, -0.1), (0.1, -0.1)];
        let mk = |first: Vector3<f64>| {
            let mut routes: Vec<Route> = square
                .iter()
                .map(|&(x, y)| Route {
                    anchor_m: Vector3::new(3.0 * x / 0.1, 3.0 * y / 0.1, 1.0),
                    ring_end_m: None,
                    attachment_m: Vector3::new(x, y, 0.0),
                })
                .collect();
            routes[0].anchor_m = first;
            Geometry::general(
                routes,
                Vector3::new(-1.0, -1.0, -1.0),
                Vector3::new(1.0, 1.0, 0.9),
                3,
            )
            .unwrap()
        };
        let spec = InterferenceSpec {
            platform: true,
            ..InterferenceSpec::default()
        };
        let pose = Pose::at(Vector3::zeros());
        let r = at_pose(&mk(Vector3::new(-1.0, -1.0, -0.5)), &pose, &spec);
        assert!(r.through_platform.is_empty(), "{r:?}");
        let r = at_pose(&mk(Vector3::new(-1.0, -1.0, 0.0)), &pose, &spec);
        assert_eq!(r.through_platform, vec![1]);
        assert_eq!(r.contacts[0].0, Pair::CablePlatform { cable: 1 });
        // The other cables leave upwards: none crosses.
        let r = at_pose(&mk(Vector3::new(3.0, 3.0, 1.0)), &pose, &spec);
        assert!(r.is_free(), "{r:?}");
    }

    /// The checker rotates and shifts the hull it built once in the
    /// platform frame; at any pose that is the hull of the world points,
    /// plane for plane, and it finds the same crossings (the anchors stay
    /// put, so a rotated box has cables through it).
    #[test]
    fn the_body_frame_hull_is_the_hull_at_every_pose() {
        // A box platform (8 attachments, 6 faces), ipanema1-like.
        let corners: Vec<Vector3<f64>> = (0..8)
            .map(|k| {
                let s = |b: usize| if k & b == 0 { -1.0 } else { 1.0 };
                Vector3::new(0.1 * s(1), 0.07 * s(2), 0.05 * s(4))
            })
            .collect();
        let routes: Vec<Route> = corners
            .iter()
            .map(|b| Route {
                anchor_m: b * 20.0,
                ring_end_m: None,
                attachment_m: *b,
            })
            .collect();
        let g = Geometry::general(
            routes,
            Vector3::new(-3.0, -3.0, -3.0),
            Vector3::new(3.0, 3.0, 3.0),
            3,
        )
        .unwrap();
        let spec = InterferenceSpec {
            platform: true,
            ..InterferenceSpec::default()
        };
        let mut checker = Checker::new(&g, &spec);
        for (k, (angles, r)) in [
            ([0.0, 0.0, 0.0], Vector3::zeros()),
            ([0.3, -0.2, 1.1], Vector3::new(0.4, -0.3, 0.2)),
            ([-1.2, 0.7, -2.5], Vector3::new(-0.5, 0.1, -0.6)),
        ]
        .into_iter()
        .enumerate()
        {
            let pose = Pose::new(r, crate::platform::rotation_from_angles(angles));
            let world: Vec<Vector3<f64>> = corners
                .iter()
                .map(|b| pose.position_m + pose.orientation * b)
                .collect();
            let direct = hull_halfspaces(&world);
            let got = checker.at_pose(&pose);
            // The crossings by the hull of the world points.
            let expected: Vec<usize> = (0..8)
                .filter(|&i| crosses_hull(&direct, &world[i], &(corners[i] * 20.0)))
                .map(|i| i + 1)
                .collect();
            assert_eq!(got.through_platform, expected, "pose {k}");
            assert_eq!(checker.planes.len(), 6, "pose {k}");
            assert_eq!(direct.len(), 6, "pose {k}");
            for (n, h) in &checker.planes {
                assert!(
                    direct
                        .iter()
                        .any(|(m, e)| (n - m).norm() < 1e-12 && (h - e).abs() < 1e-12),
                    "pose {k}: plane {n:?} . x <= {h} not in the direct hull"
                );
            }
        }
        // A cable of corner 1 whose anchor is the opposite corner pushed
        // out: it runs through the box at the rotated pose, found by both.
        let pose = Pose::new(
            Vector3::new(0.4, -0.3, 0.2),
            crate::platform::rotation_from_angles([0.3, -0.2, 1.1]),
        );
        let mut routes = g.routes().to_vec();
        routes[0].anchor_m = pose.position_m + pose.orientation * (corners[7] * 3.0);
        let g2 = Geometry::general(
            routes,
            Vector3::new(-3.0, -3.0, -3.0),
            Vector3::new(3.0, 3.0, 3.0),
            3,
        )
        .unwrap();
        let r = Checker::new(&g2, &spec).at_pose(&pose);
        assert_eq!(r.through_platform, vec![1], "{r:?}");
    }
}
