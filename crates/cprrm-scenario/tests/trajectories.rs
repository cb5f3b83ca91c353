//! Trajectories (`docs/model.md` section 12): paths and time scalings are
//! as smooth as they claim, jump only at their breakpoints, respect their
//! limits; the scenario builds every kind with its defaults and names the
//! key of every bad input.

use cprrm::sim;
use cprrm::trajectory::{
    CubicSpline, Helix, Line, Path, PathTrajectory, Polyline, Quintic, SCurve, SplineEnds, Stops,
    StraightLine, TimeScaling, Timed, TimedSpline, Trajectory, Trapezoid, Waypoint,
};
use cprrm_scenario::Scenario;
use nalgebra::Vector3;
use proptest::prelude::*;
use std::sync::Arc;

fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

fn corners() -> Vec<Vector3<f64>> {
    vec![
        v(0.15, 0.13, -0.30),
        v(0.35, 0.13, -0.25),
        v(0.35, 0.31, -0.20),
        v(0.15, 0.31, -0.25),
    ]
}

/// Every path kind, with a name.
fn paths() -> Vec<(&'static str, Arc<dyn Path>)> {
    vec![
        (
            "line",
            Arc::new(Line::new(v(0.1, 0.1, -0.3), v(0.4, 0.31, -0.1)).unwrap()),
        ),
        (
            "blended polyline",
            Arc::new(Polyline::new(&corners(), &[Waypoint::Blend, Waypoint::Blend], 0.03).unwrap()),
        ),
        (
            "polyline with a stop",
            Arc::new(Polyline::new(&corners(), &[Waypoint::Blend, Waypoint::Stop], 0.03).unwrap()),
        ),
        (
            "helix",
            Arc::new(Helix::new(v(0.3, 0.25, -0.25), 0.125, v(0.0, 0.2, 1.0), 1.5, 0.05).unwrap()),
        ),
        (
            "circle",
            Arc::new(Helix::new(v(0.3, 0.25, -0.25), 0.1, v(0.0, 0.0, 1.0), 1.0, 0.0).unwrap()),
        ),
        (
            "natural spline",
            Arc::new(CubicSpline::new(&corners(), SplineEnds::Natural).unwrap()),
        ),
        (
            "clamped spline",
            Arc::new(
                CubicSpline::new(
                    &corners(),
                    SplineEnds::Clamped(v(1.0, 0.0, 0.0), v(0.0, -1.0, 0.0)),
                )
                .unwrap(),
            ),
        ),
    ]
}

/// Every time scaling kind, with a name.
fn timings() -> Vec<(&'static str, Arc<dyn TimeScaling>)> {
    let l = 0.4173;
    vec![
        (
            "trapezoid",
            Arc::new(Trapezoid::new(l, 0.083, 1.0).unwrap()),
        ),
        (
            "triangle",
            Arc::new(Trapezoid::new(0.05, 0.083, 1.0).unwrap()),
        ),
        (
            "s-curve",
            Arc::new(SCurve::new(l, 0.083, 0.083, 0.332, None).unwrap()),
        ),
        (
            "s-curve, a_max not reached",
            Arc::new(SCurve::new(l, 0.083, 0.5, 0.1, None).unwrap()),
        ),
        (
            "s-curve, v_max not reached",
            Arc::new(SCurve::new(0.02, 0.083, 0.083, 0.332, None).unwrap()),
        ),
        (
            "s-curve, given duration",
            Arc::new(SCurve::new(l, 0.083, 0.083, 0.332, Some(9.0)).unwrap()),
        ),
        ("quintic", Arc::new(Quintic::new(l, 6.0).unwrap())),
        (
            "timed",
            Arc::new(Timed::new(&[0.0, 1.0, 2.5, 4.0], &[0.0, 0.05, 0.3, l]).unwrap()),
        ),
        (
            "stops",
            Arc::new(Stops::new(vec![
                Arc::new(Trapezoid::new(0.1, 0.083, 1.0).unwrap()),
                Arc::new(Quintic::new(l - 0.1, 4.0).unwrap()),
            ])),
        ),
    ]
}

/// Distance from `x` to the nearest of `breaks`.
fn gap(x: f64, breaks: &[f64]) -> f64 {
    breaks
        .iter()
        .map(|b| (x - b).abs())
        .fold(f64::INFINITY, f64::min)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    /// Central differences of the point and the tangent match the tangent
    /// and the curvature vector away from the breakpoints, and the tangent
    /// has unit length (the parameter is the arc length).
    #[test]
    fn paths_are_c2_between_breakpoints(f in 0.0..1.0f64) {
        let h = 1e-5;
        for (name, path) in paths() {
            let l = path.length();
            let s = h + f * (l - 2.0 * h);
            if gap(s, &path.breakpoints()) < 2.0 * h {
                continue;
            }
            let q = path.eval(s);
            let (a, b) = (path.eval(s - h), path.eval(s + h));
            let dp = (b.p - a.p) / (2.0 * h);
            let ddp = (b.dp - a.dp) / (2.0 * h);
            prop_assert!((q.dp.norm() - 1.0).abs() < 1e-9, "{name}: |p'| = {}", q.dp.norm());
            prop_assert!((dp - q.dp).norm() < 1e-6, "{name} at s = {s}: p' {} vs {}", q.dp, dp);
            // A cubic spline is C2 with jumps of the third derivative at its
            // knots, which are not breakpoints: a difference across one is off
            // by up to h |jump| / 2 (1.7e-4 seen on the clamped spline), where
            // a jump of p'' itself would be off by half that jump.
            prop_assert!((ddp - q.ddp).norm() < 1e-5 + 100.0 * h, "{name} at s = {s}: p'' {} vs {}", q.ddp, ddp);
        }
    }

    /// The same for the time scalings: `s`, `sdot`, `sddot` consistent
    /// between breakpoints.
    #[test]
    fn timings_are_c2_between_breakpoints(f in 0.0..1.0f64) {
        let h = 1e-5;
        for (name, tsc) in timings() {
            let t = h + f * (tsc.duration() - 2.0 * h);
            if gap(t, &tsc.breakpoints()) < 2.0 * h {
                continue;
            }
            let (_, sd, sdd) = tsc.eval(t);
            let (a, b) = (tsc.eval(t - h), tsc.eval(t + h));
            let fd1 = (b.0 - a.0) / (2.0 * h);
            let fd2 = (b.1 - a.1) / (2.0 * h);
            prop_assert!((fd1 - sd).abs() < 1e-8, "{name} at t = {t}: sdot {sd} vs {fd1}");
            prop_assert!((fd2 - sdd).abs() < 1e-7, "{name} at t = {t}: sddot {sdd} vs {fd2}");
        }
    }

    /// Every path with every timing, as a trajectory in time: velocity and
    /// acceleration are the derivatives of the position and the velocity.
    #[test]
    fn path_trajectories_are_c2_between_breakpoints(f in 0.0..1.0f64) {
        let h = 1e-5;
        for (pname, path) in paths() {
            for (tname, _) in timings() {
                if tname == "stops" || tname == "triangle" || tname == "s-curve, v_max not reached" {
                    continue;
                }
                let tsc = rescale(tname, path.length());
                let tr = PathTrajectory::new(path.clone(), tsc).unwrap();
                let t = h + f * (tr.duration() - 2.0 * h);
                if gap(t, tr.breakpoints()) < 2.0 * h {
                    continue;
                }
                let r = tr.eval(t);
                let (a, b) = (tr.eval(t - h), tr.eval(t + h));
                let v = (b.p - a.p) / (2.0 * h);
                let acc = (b.pdot - a.pdot) / (2.0 * h);
                prop_assert!((v - r.pdot).norm() < 1e-8, "{pname}/{tname} at {t}: v {} vs {}", r.pdot, v);
                prop_assert!((acc - r.pddot).norm() < 1e-6, "{pname}/{tname} at {t}: a {} vs {}", r.pddot, acc);
            }
        }
    }
}

/// The timing `name` of [`timings`] over `length` \[m\].
fn rescale(name: &str, length: f64) -> Arc<dyn TimeScaling> {
    match name {
        "trapezoid" => Arc::new(Trapezoid::new(length, 0.083, 1.0).unwrap()),
        "s-curve" => Arc::new(SCurve::new(length, 0.083, 0.083, 0.332, None).unwrap()),
        "s-curve, a_max not reached" => {
            Arc::new(SCurve::new(length, 0.083, 0.5, 0.1, None).unwrap())
        }
        "s-curve, given duration" => {
            Arc::new(SCurve::new(length, 0.083, 0.083, 0.332, Some(length / 0.05)).unwrap())
        }
        "quintic" => Arc::new(Quintic::new(length, 6.0).unwrap()),
        "timed" => Arc::new(
            Timed::new(
                &[0.0, 1.0, 2.5, 4.0],
                &[0.0, 0.1 * length, 0.7 * length, length],
            )
            .unwrap(),
        ),
        other => panic!("no timing {other}"),
    }
}

/// Right minus left value of `f` at `b`.
fn jump(f: impl Fn(f64) -> f64, b: f64) -> f64 {
    f(b + 1e-9) - f(b - 1e-9)
}

#[test]
fn timings_jump_only_at_their_breakpoints() {
    for (name, tsc) in timings() {
        let bs = tsc.breakpoints();
        assert_eq!(bs[0], 0.0, "{name}");
        assert!((bs[bs.len() - 1] - tsc.duration()).abs() < 1e-12, "{name}");
        for &b in &bs {
            // Position and speed are continuous everywhere.
            assert!(jump(|t| tsc.eval(t).0, b).abs() < 1e-9, "{name}: s at {b}");
            assert!(
                jump(|t| tsc.eval(t).1, b).abs() < 1e-8,
                "{name}: sdot at {b}"
            );
        }
        let accel_jumps: Vec<f64> = bs
            .iter()
            .map(|&b| jump(|t| tsc.eval(t).2, b).abs())
            .collect();
        match name {
            "trapezoid" | "triangle" | "stops" => {
                // Every breakpoint of a trapezoid is a jump of sddot.
                for (b, j) in bs.iter().zip(&accel_jumps) {
                    if name != "stops" {
                        assert!(*j > 0.05, "{name}: sddot does not jump at {b}");
                    }
                }
            }
            _ => {
                // Acceleration-continuous scalings: jerk jumps instead.
                for (b, j) in bs.iter().zip(&accel_jumps) {
                    let interior = *b > 0.0 && *b < tsc.duration();
                    if interior || name.starts_with("quintic") || name.starts_with("s-curve") {
                        assert!(*j < 1e-7, "{name}: sddot jumps by {j} at {b}");
                    }
                }
            }
        }
        if name.starts_with("s-curve") {
            let jerk = |t: f64| (tsc.eval(t + 1e-7).2 - tsc.eval(t).2) / 1e-7;
            for &b in &bs[1..bs.len() - 1] {
                let dj = (jerk(b + 1e-6) - jerk(b - 2e-6)).abs();
                assert!(dj > 1e-3, "{name}: the jerk does not change at {b}");
            }
        }
    }
}

#[test]
fn blended_polyline_jumps_in_curvature_only_at_its_breakpoints() {
    let poly = Polyline::new(&corners(), &[Waypoint::Blend, Waypoint::Blend], 0.03).unwrap();
    let bs = poly.breakpoints();
    // Two arcs between three segments: four junctions.
    assert_eq!(bs.len(), 4, "{bs:?}");
    for &b in &bs {
        let (l, r) = (poly.eval(b - 1e-10), poly.eval(b + 1e-10));
        assert!((l.p - r.p).norm() < 1e-9, "p at {b}");
        assert!((l.dp - r.dp).norm() < 1e-8, "tangent at {b}: C1");
        // Curvature 1/R on the arc, 0 on the line.
        let dk = (r.ddp.norm() - l.ddp.norm()).abs();
        assert!((dk - 1.0 / 0.03).abs() < 1e-6, "curvature jump {dk} at {b}");
    }
    // In time: the trajectory's acceleration jumps at the mapped breakpoints.
    let tr = PathTrajectory::new(
        Arc::new(poly.clone()),
        Arc::new(Trapezoid::new(poly.length(), 0.083, 1.0).unwrap()),
    )
    .unwrap();
    assert_eq!(tr.breakpoints().len(), 4 + 4);
    for &b in tr.breakpoints() {
        let (l, r) = (tr.eval(b - 1e-9), tr.eval(b + 1e-9));
        assert!((l.pdot - r.pdot).norm() < 1e-8, "velocity at {b}");
        assert!(
            (l.pddot - r.pddot).norm() > 1e-3,
            "acceleration does not jump at {b}"
        );
    }
}

#[test]
fn s_curve_never_exceeds_its_limits() {
    for (l, vm, am, jm, dur) in [
        (0.4173, 0.083, 0.083, 0.332, None),
        (0.4173, 0.083, 0.5, 0.1, None),
        (0.02, 0.083, 0.083, 0.332, None),
        (0.001, 0.083, 0.083, 0.332, None),
        (0.4173, 0.083, 0.083, 0.332, Some(9.0)),
        (1.0, 0.5, 2.0, 10.0, None),
    ] {
        let c = SCurve::new(l, vm, am, jm, dur).unwrap();
        let dt = 1e-4;
        let n = (c.duration() / dt).ceil() as usize + 10;
        let (mut vpk, mut apk, mut jpk) = (0.0_f64, 0.0_f64, 0.0_f64);
        let mut prev = c.eval(-dt);
        for k in 0..=n {
            let t = k as f64 * dt;
            let cur = c.eval(t);
            assert!(cur.0 >= prev.0 - 1e-15, "s decreases at {t}");
            assert!(cur.1 >= -1e-15, "backwards at {t}");
            vpk = vpk.max(cur.1.abs());
            apk = apk.max(cur.2.abs());
            jpk = jpk.max(((cur.2 - prev.2) / dt).abs());
            prev = cur;
        }
        assert!(vpk <= vm * (1.0 + 1e-12), "speed {vpk} > {vm}");
        assert!(apk <= am * (1.0 + 1e-12), "acceleration {apk} > {am}");
        assert!(jpk <= jm * (1.0 + 1e-9), "jerk {jpk} > {jm}");
        assert_eq!(c.eval(c.duration()), (l, 0.0, 0.0));
        if let Some(d) = dur {
            assert!((c.duration() - d).abs() < 1e-9, "{} vs {d}", c.duration());
        }
    }
    // The long case reaches every limit (so the bounds above are tight).
    let c = SCurve::new(0.4173, 0.083, 0.083, 0.332, None).unwrap();
    assert!((c.peak_speed() - 0.083).abs() < 1e-15);
    assert!((c.peak_acceleration() - 0.083).abs() < 1e-15);
    // The short ones do not.
    let c = SCurve::new(0.02, 0.083, 0.083, 0.332, None).unwrap();
    assert!(c.peak_speed() < 0.083);
    let c = SCurve::new(0.4173, 0.083, 0.5, 0.1, None).unwrap();
    assert!(c.peak_acceleration() < 0.5);
}

#[test]
fn quintic_starts_and_ends_at_rest() {
    let q = Quintic::new(0.4173, 6.0).unwrap();
    for t in [0.0, 1e-12, 6.0 - 1e-12, 6.0] {
        let (_, v, a) = q.eval(t);
        assert!(v.abs() < 1e-12 && a.abs() < 1e-12, "at {t}: {v}, {a}");
    }
    assert_eq!(q.eval(0.0).0, 0.0);
    assert_eq!(q.eval(6.0).0, 0.4173);
    let (s, v, a) = q.eval(3.0);
    assert!((s - 0.4173 / 2.0).abs() < 1e-15);
    assert!((v - 1.875 * 0.4173 / 6.0).abs() < 1e-15);
    assert!(a.abs() < 1e-15);
    let q = Quintic::with_peak_speed(0.4173, 0.083).unwrap();
    assert!((q.eval(q.duration() / 2.0).1 - 0.083).abs() < 1e-15);
}

/// The paper's line sampled every `dt` \[s\] into a CSV in a temporary
/// directory, read back as a file path: the largest deviation from the line
/// \[m\] everywhere (at the rows and between them, every `dt / 10`) and
/// farther than 20 ms from the trapezoid's corners.
fn file_deviation(dt: f64) -> (f64, f64) {
    let line = StraightLine::paper();
    let dir = std::env::temp_dir().join(format!("cprrm-traj-{}-{dt}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("paper.csv");
    let n = (line.duration() / dt).ceil() as usize;
    let mut text = String::from("t,x,y,z\n");
    for k in 0..=n {
        let t = k as f64 * dt;
        let p = line.eval(t).p;
        text.push_str(&format!("{t:?},{:?},{:?},{:?}\n", p.x, p.y, p.z));
    }
    std::fs::write(&path, text).unwrap();
    let poses = cprrm_scenario::pose_file::read_csv(&path).unwrap();
    assert_eq!(poses.times.len(), n + 1);
    let tr = TimedSpline::new(&poses).unwrap();
    let (mut worst, mut smooth) = (0.0_f64, 0.0_f64);
    let corners = line.breakpoints();
    for k in 0..=(n * 10) {
        let t = k as f64 * dt / 10.0;
        let e = (tr.eval(t).p - line.eval(t).p).norm();
        worst = worst.max(e);
        if gap(t, &corners) > 0.02 {
            smooth = smooth.max(e);
        }
    }
    // Through the scenario: the timed file is the default timing.
    let mut sc = Scenario::paper();
    sc.set("trajectory.path", "file").unwrap();
    sc.set(
        "trajectory.file",
        &format!("{:?}", path.display().to_string()),
    )
    .unwrap();
    let m = sc.build().unwrap();
    assert_eq!(m.p0, line.start());
    assert!((m.trajectory.eval(3.0).p - line.eval(3.0).p).norm() < 1e-9);
    std::fs::remove_dir_all(&dir).ok();
    (worst, smooth)
}

/// A file sampled from the paper's line/trapezoid reproduces it. A C2 spline
/// cannot follow the trapezoid's acceleration jumps `da = 0.083 m/s^2`
/// exactly: near a corner it deviates by about `da h^2 / 32` (2.6e-9 m at
/// h = 1 ms), so 1e-9 m holds everywhere from 0.5 ms rows, and away from the
/// corners at 1 ms.
#[test]
fn file_sampled_from_the_paper_line_reproduces_it() {
    let (worst, smooth) = file_deviation(1e-3);
    eprintln!("1 ms rows: max {worst:e} m, {smooth:e} m away from the corners");
    assert!(smooth < 1e-9, "away from the corners: {smooth:e} m");
    assert!(
        worst < 0.083 * 1e-6 / 32.0 * 1.1,
        "near the corners: {worst:e} m"
    );
    let (worst, _) = file_deviation(0.5e-3);
    eprintln!("0.5 ms rows: max {worst:e} m");
    assert!(worst < 1e-9, "0.5 ms rows: {worst:e} m");
}

/// A blended waypoint keeps the speed; a stop waypoint brings the motion to
/// rest.
#[test]
fn blend_keeps_speed_and_stop_stops() {
    let pts = corners();
    let speed_near = |kinds: &[Waypoint], waypoint: usize| -> f64 {
        let poly = Polyline::new(&pts, kinds, 0.03).unwrap();
        let stops = poly.stop_distances().to_vec();
        let mut bounds = vec![0.0];
        bounds.extend(&stops);
        bounds.push(poly.length());
        let parts: Vec<Arc<dyn TimeScaling>> = bounds
            .windows(2)
            .map(|w| Arc::new(Trapezoid::new(w[1] - w[0], 0.083, 1.0).unwrap()) as _)
            .collect();
        let tr = PathTrajectory::new(Arc::new(poly), Arc::new(Stops::new(parts))).unwrap();
        // Minimum speed while the carrier is closest to the waypoint.
        let w = pts[waypoint];
        let dt = 1e-3;
        let (mut best, mut speed) = (f64::INFINITY, 0.0);
        for k in 0..=((tr.duration() / dt) as usize) {
            let r = tr.eval(k as f64 * dt);
            let d = (r.p - w).norm();
            if d < best {
                best = d;
                speed = r.pdot.norm();
            }
        }
        speed
    };
    let blended = speed_near(&[Waypoint::Blend, Waypoint::Stop], 1);
    let stopped = speed_near(&[Waypoint::Blend, Waypoint::Stop], 2);
    assert!(blended > 0.08, "speed at the blend: {blended}");
    assert!(stopped < 1e-3, "speed at the stop: {stopped}");
    // And the scenario does the same with its keys.
    let mut sc = Scenario::paper();
    sc.set("trajectory.path", "waypoints").unwrap();
    sc.set("trajectory.blend", "[true, false]").unwrap();
    let m = sc.build().unwrap();
    let mut min_interior = f64::INFINITY;
    let t_end = m.trajectory.duration();
    for k in 1..1000 {
        let t = t_end * k as f64 / 1000.0;
        min_interior = min_interior.min(m.trajectory.eval(t).pdot.norm());
    }
    assert!(min_interior < 1e-3, "the stop is at rest");
}

#[test]
fn default_scenario_builds_the_paper_line_bit_for_bit() {
    let m = Scenario::paper().build().unwrap();
    let line = StraightLine::paper();
    for k in 0..=700 {
        let t = k as f64 * 0.01 - 0.2;
        assert_eq!(m.trajectory.eval(t), line.eval(t), "at {t}");
        assert_eq!(m.trajectory.next_breakpoint(t), line.next_breakpoint(t));
    }
    assert_eq!(m.p0, line.start());
    // The TOML of the default has no new keys.
    let text = Scenario::paper().to_toml_string();
    assert!(!text.contains("path ="), "{text}");
}

#[test]
fn every_kind_builds_with_its_defaults() {
    for preset in ["paper", "camera4"] {
        for path in ["line", "waypoints", "circle", "helix", "spline"] {
            for timing in ["trapezoid", "s-curve", "quintic"] {
                let (mut sc, _) = Scenario::preset(preset).unwrap();
                sc.set("trajectory.path", path).unwrap();
                sc.set("trajectory.timing", timing).unwrap();
                let m = sc
                    .build()
                    .unwrap_or_else(|e| panic!("{preset} {path} {timing}: {e}"));
                assert_eq!(m.p0, m.trajectory.eval(0.0).p);
                assert_eq!(m.trajectory.eval(0.0).pdot, Vector3::zeros());
            }
        }
        let (mut sc, _) = Scenario::preset(preset).unwrap();
        sc.set("trajectory.path", "spline").unwrap();
        sc.set("trajectory.timing", "timed").unwrap();
        sc.set("trajectory.times_s", "[0.0, 2.0, 5.0, 7.0]")
            .unwrap();
        let m = sc.build().unwrap();
        assert!((m.trajectory.duration() - 7.0).abs() < 1e-12);
    }
}

/// The helix on camera4, simulated end to end: the carrier follows it.
#[test]
fn helix_on_camera4_tracks_within_10_mm() {
    let (mut sc, _) = Scenario::preset("camera4").unwrap();
    sc.set("trajectory.path", "helix").unwrap();
    let probe = sc.build().unwrap();
    let t_end = probe.trajectory.duration();
    sc.set(
        "simulation.duration_s",
        &format!("{}", (t_end + 0.3).ceil()),
    )
    .unwrap();
    let model = sc.build().unwrap();
    let out = sim::run(&model);
    assert!(out.error.is_none(), "{:?}", out.error);
    let e = out.summary.max_position_error_m;
    eprintln!(
        "helix on camera4: {t_end:.3} s, max position error {:.3} mm",
        e * 1e3
    );
    assert!(e < 0.010, "max position error {e} m");
    // It did move around the circle: the last sample is near the start.
    let last = out.trace.samples.last().unwrap();
    let end = model.trajectory.eval(t_end).p;
    assert!((Vector3::from(last.p) - end).norm() < 0.002);
    assert!((end - model.p0).norm() > 0.04, "one turn of a rising helix");
}

// ---------------------------------------------------------------------------
// Bad inputs: one line, naming the key
// ---------------------------------------------------------------------------

fn build_err(sets: &[(&str, &str)]) -> String {
    let (mut sc, _) = Scenario::preset("camera4").unwrap();
    for (k, val) in sets {
        sc.set(k, val).unwrap();
    }
    let e = match sc.build() {
        Ok(_) => panic!("build must fail: {sets:?}"),
        Err(e) => e.to_string(),
    };
    assert!(!e.contains('\n'), "one line: {e:?}");
    e
}

#[test]
fn unknown_kinds_name_the_key() {
    let mut sc = Scenario::paper();
    let e = sc.set("trajectory.path", "zigzag").unwrap_err().to_string();
    assert!(e.starts_with("trajectory.path"), "{e}");
    assert!(e.contains("unknown variant `zigzag`"), "{e}");
    let e = sc
        .set("trajectory.timing", "bang-bang")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("trajectory.timing"), "{e}");
    let toml = "name = \"t\"\n[[winch]]\n[[winch]]\n[[winch]]\n[trajectory]\npath = \"zigzag\"\n";
    let e = Scenario::from_toml_str(toml).unwrap_err().to_string();
    assert!(
        e.contains("6:8: trajectory.path: unknown variant `zigzag`"),
        "{e}"
    );
    assert_eq!(
        build_err(&[("trajectory.path", "waypoints"), ("trajectory.timing", "timed")]),
        "trajectory.timing = \"timed\" takes the times from the data: use path = \"file\", or \"spline\" with times_s (path is \"waypoints\")"
    );
}

#[test]
fn bad_files_name_the_file_and_the_line() {
    let dir = std::env::temp_dir().join(format!("cprrm-traj-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let check = |name: &str, text: &str, expected: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let shown = p.display().to_string();
        let e = build_err(&[
            ("trajectory.path", "file"),
            ("trajectory.file", &format!("{shown:?}")),
        ]);
        assert_eq!(e, format!("trajectory.file = \"{shown}\", line {expected}"));
    };
    check(
        "back.csv",
        "t,x,y,z\n0,0.3,0.25,-0.25\n0.5,0.3,0.25,-0.25\n0.4,0.3,0.25,-0.25\n",
        "4: t = 0.4 s is not after the previous row's 0.5 s; times must increase",
    );
    check(
        "same.csv",
        "0,0.3,0.25,-0.25\n0,0.3,0.25,-0.25\n",
        "2: t = 0 s is not after the previous row's 0 s; times must increase",
    );
    check(
        "nan.csv",
        "# a comment\nt,x,y,z\n0,0.3,0.25,-0.25\n1,0.3,nan,-0.25\n",
        "4: y = NaN is not finite",
    );
    check(
        "one.csv",
        "t,x,y,z\n0,0.3,0.25,-0.25\n",
        "2: has 1 data rows; a trajectory needs at least 2",
    );
    check(
        "cols.csv",
        "0,0.3,0.25\n",
        "1: has 3 columns; expected t,x,y,z or t,x,y,z,a,b,c",
    );
    check(
        "word.csv",
        "t,x,y,z\n0,0.3,0.25,-0.25\n1,0.3,abc,-0.25\n",
        "3: y = `abc` is not a number",
    );
    // Outside the box, by row; missing file; no file key.
    let p = dir.join("out.csv");
    std::fs::write(&p, "0,0.3,0.25,-0.25\n1,0.9,0.25,-0.25\n").unwrap();
    let shown = p.display().to_string();
    let e = build_err(&[
        ("trajectory.path", "file"),
        ("trajectory.file", &format!("{shown:?}")),
    ]);
    assert!(
        e.starts_with(&format!("trajectory.file = \"{shown}\": data row 2 at [0.9, 0.25, -0.25] m is outside the workspace box")),
        "{e}"
    );
    let e = build_err(&[
        ("trajectory.path", "file"),
        ("trajectory.file", "\"/nonexistent/x.csv\""),
    ]);
    assert!(
        e.starts_with("trajectory.file = \"/nonexistent/x.csv\" cannot be read"),
        "{e}"
    );
    assert_eq!(
        build_err(&[("trajectory.path", "file")]),
        "trajectory.file must be given for path = \"file\": a CSV of rows t,x,y,z"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_waypoints_are_named_by_index() {
    assert_eq!(
        build_err(&[
            ("trajectory.path", "waypoints"),
            ("trajectory.waypoints_m", "[[0.2, 0.2, -0.3], [0.3, 0.3, -0.3], [0.7, 0.3, -0.3]]"),
        ]),
        "trajectory.waypoints_m[3] = [0.7, 0.3, -0.3] m is outside the workspace box 0 <= x <= 0.6, 0 <= y <= 0.5, -0.5 <= z < 0 m"
    );
    assert_eq!(
        build_err(&[
            ("trajectory.path", "spline"),
            (
                "trajectory.waypoints_m",
                "[[0.2, 0.2, -0.3], [0.2, 0.2, -0.3]]"
            ),
        ]),
        "trajectory.waypoints_m[2] repeats waypoint 1"
    );
    assert_eq!(
        build_err(&[
            ("trajectory.path", "waypoints"),
            ("trajectory.waypoints_m", "[[0.2, 0.2, -0.3]]"),
        ]),
        "trajectory.waypoints_m needs at least 2 points, got 1"
    );
    assert_eq!(
        build_err(&[("trajectory.path", "waypoints"), ("trajectory.blend", "[true]")]),
        "trajectory.blend has 1 entries; it needs one per interior waypoint (all but the first and the last): 2"
    );
    assert_eq!(
        build_err(&[
            ("trajectory.path", "waypoints"),
            (
                "trajectory.waypoints_m",
                "[[0.2, 0.2, -0.3], [0.3, 0.3, -0.3], [0.2, 0.2, -0.3]]"
            ),
        ]),
        "trajectory.waypoints_m[2] turns back on the path, so it cannot be blended; make it a stop"
    );
    // A helix that leaves the box.
    let e = build_err(&[
        ("trajectory.path", "helix"),
        ("trajectory.radius_m", "0.28"),
    ]);
    assert!(
        e.starts_with("trajectory leaves the workspace box at "),
        "{e}"
    );
}

#[test]
fn infeasible_s_curve_says_so_with_the_numbers() {
    let e = build_err(&[
        ("trajectory.timing", "s-curve"),
        ("trajectory.duration_s", "3"),
    ]);
    assert!(
        e.starts_with("trajectory.duration_s = 3 s is shorter than the s-curve allows: 0.34641016151377546 m within v_max = 0.083 m/s, a_max = 0.083 m/s^2, j_max = 0.332 m/s^3 takes at least "),
        "{e}"
    );
    let direct = SCurve::new(0.4, 0.1, 0.1, 0.4, Some(1.0))
        .unwrap_err()
        .to_string();
    assert!(direct.contains("takes at least 5.25"), "{direct}");
}

#[test]
fn non_positive_limits_are_refused() {
    let cases: [(&[(&str, &str)], &str); 9] = [
        (
            &[
                ("trajectory.timing", "s-curve"),
                ("trajectory.a_max_m_per_s2", "0"),
            ],
            "trajectory.a_max_m_per_s2 must be > 0, got 0",
        ),
        (
            &[
                ("trajectory.timing", "s-curve"),
                ("trajectory.j_max_m_per_s3", "-1"),
            ],
            "trajectory.j_max_m_per_s3 must be > 0, got -1",
        ),
        (
            &[
                ("trajectory.timing", "quintic"),
                ("trajectory.duration_s", "0"),
            ],
            "trajectory.duration_s must be > 0, got 0",
        ),
        (
            &[
                ("trajectory.timing", "s-curve"),
                ("trajectory.v_max_m_per_s", "nan"),
            ],
            "trajectory.v_max_m_per_s must be finite, got nan",
        ),
        (
            &[
                ("trajectory.path", "helix"),
                ("trajectory.radius_m", "-0.1"),
            ],
            "trajectory.radius_m must be > 0, got -0.1",
        ),
        (
            &[("trajectory.path", "circle"), ("trajectory.turns", "0")],
            "trajectory.turns must be > 0, got 0",
        ),
        (
            &[
                ("trajectory.path", "waypoints"),
                ("trajectory.blend_radius_m", "0"),
            ],
            "trajectory.blend_radius_m must be > 0, got 0",
        ),
        (
            &[
                ("trajectory.path", "circle"),
                ("trajectory.normal", "[0, 0, 0]"),
            ],
            "trajectory.normal must be non-zero (its length), got 0",
        ),
        (
            &[("trajectory.path", "circle"), ("trajectory.pitch_m", "0.1")],
            "trajectory.pitch_m = 0.1 is for path = \"helix\"; a circle has none",
        ),
    ];
    for (sets, expected) in cases {
        assert_eq!(build_err(sets), expected);
    }
}
