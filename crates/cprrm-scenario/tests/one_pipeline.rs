//! One closed loop for every robot: point masses (3T) and 6-DOF platforms
//! (3R3T) through the same `sim::run`, with every controller, integrator
//! and cable model; a start in equilibrium that holds still; robots of
//! 3 to 12 cables.

use std::sync::Arc;

use cprrm::platform::Pose;
use cprrm::sim::{self, PowerRecorder, Start, Verdict};
use cprrm::trajectory::{Reference, Trajectory};
use cprrm_scenario::Scenario;
use nalgebra::Vector3;

fn preset(name: &str) -> Scenario {
    Scenario::preset(name).expect("a preset").0
}

fn set(sc: &mut Scenario, pairs: &[(&str, &str)]) {
    for (k, v) in pairs {
        sc.set(k, v).unwrap_or_else(|e| panic!("{k} = {v}: {e}"));
    }
}

/// The largest and smallest tension \[N\] of a trace.
fn tension_range(t: &sim::Trace) -> (f64, f64) {
    let all = t.samples.iter().flat_map(|s| s.tension.iter().copied());
    all.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
        (lo.min(x), hi.max(x))
    })
}

#[test]
fn ipanema1_is_ok_within_its_force_range_and_tracks_to_a_millimetre_and_a_milliradian() {
    for cable in ["\"rigid\"", "\"elastic\""] {
        let mut sc = preset("ipanema1");
        set(&mut sc, &[("model.cable", cable)]);
        let model = sc.build().unwrap();
        assert_eq!(model.dof(), 6);
        let out = sim::run(&model);
        let s = &out.summary;
        assert!(out.error.is_none(), "{cable}: {:?}", out.error);
        assert_eq!(s.verdict, Verdict::Ok, "{cable}: {:?}", s.verdict_reasons);
        assert_eq!(s.pattern, "3R3T");
        let (lo, hi) = tension_range(&out.trace);
        assert!(lo >= 10.0 && hi <= 720.0, "{cable}: tensions {lo}..{hi} N");
        assert!(
            s.max_position_error_m < 1e-3,
            "{cable}: {}",
            s.max_position_error_m
        );
        let angle = s.max_orientation_error_rad.expect("a platform");
        assert!(angle < 1e-3, "{cable}: {angle} rad");
        // The trace carries the orientation, the reference's too.
        assert!(out.trace.is_platform());
        assert_eq!(out.trace.samples.len(), 5001);
    }
}

/// A reference that holds `p` forever.
struct Hold(Vector3<f64>);

impl Trajectory for Hold {
    fn eval(&self, _t: f64) -> Reference {
        Reference {
            p: self.0,
            pdot: Vector3::zeros(),
            pddot: Vector3::zeros(),
        }
    }
    fn duration(&self) -> f64 {
        0.0
    }
    fn next_breakpoint(&self, _t: f64) -> Option<f64> {
        None
    }
    fn point_at_fraction(&self, _f: f64) -> Vector3<f64> {
        self.0
    }
    fn progress(&self, _t: f64) -> (f64, f64, f64) {
        (0.0, 0.0, 0.0)
    }
}

#[test]
fn a_run_started_in_equilibrium_holds_still() {
    for (name, controller) in [
        ("ipanema1", "\"pid-feedforward\""),
        ("ipanema1", "\"pid\""),
        ("camera4", "\"pid\""),
    ] {
        for cable in ["\"rigid\"", "\"elastic\""] {
            let mut sc = preset(name);
            set(
                &mut sc,
                &[
                    ("model.cable", cable),
                    ("controller.kind", controller),
                    ("simulation.start", "\"equilibrium\""),
                    ("simulation.duration_s", "1.0"),
                ],
            );
            let mut model = sc.build().unwrap();
            assert!(matches!(model.start, Start::Equilibrium { .. }));
            model.trajectory = Arc::new(Hold(model.p0));
            let out = sim::run(&model);
            assert!(out.error.is_none(), "{name} {cable}: {:?}", out.error);
            let moved = out
                .trace
                .samples
                .iter()
                .map(|s| (Vector3::from(s.p) - model.p0).norm())
                .fold(0.0, f64::max);
            assert!(
                moved < 1e-9,
                "{name} {controller} {cable}: moved {moved:e} m in 1 s"
            );
            // Not moot: the cables do carry the load.
            let (lo, _) = tension_range(&out.trace);
            assert!(lo > 0.0, "{name} {cable}: min tension {lo}");
        }
    }
}

#[test]
fn a_run_started_at_rest_drops_the_load_until_the_pid_catches_it() {
    // The contrast that makes the test above meaningful: the paper's start
    // (zero controller states) lets the platform sag.
    let mut sc = preset("ipanema1");
    set(
        &mut sc,
        &[
            ("controller.kind", "\"pid\""),
            ("simulation.start", "\"rest\""),
            ("simulation.duration_s", "1.0"),
        ],
    );
    let mut model = sc.build().unwrap();
    model.trajectory = Arc::new(Hold(model.p0));
    let out = sim::run(&model);
    let moved = out
        .trace
        .samples
        .iter()
        .map(|s| (Vector3::from(s.p) - model.p0).norm())
        .fold(0.0, f64::max);
    assert!(moved > 1e-4, "moved only {moved:e} m");
}

/// `ipanema1` on a helix while the platform turns by 0.2 rad about z
/// (slerp), with `controller` and `extra` keys.
fn helix_run(controller: &str, extra: &[(&str, &str)]) -> sim::RunOutput {
    let mut sc = preset("ipanema1");
    set(
        &mut sc,
        &[
            ("trajectory.path", "\"helix\""),
            ("trajectory.centre_m", "[0.0, 0.0, 1.0]"),
            ("trajectory.radius_m", "0.1"),
            ("trajectory.pitch_m", "0.1"),
            ("trajectory.turns", "0.5"),
            ("trajectory.v_max_m_per_s", "0.3"),
            ("trajectory.ramp_s", "0.3"),
            ("platform.orientation_end_rad", "[0.0, 0.0, 0.2]"),
            ("simulation.duration_s", "2.0"),
            ("simulation.output_interval_s", "0.01"),
            ("controller.kind", controller),
        ],
    );
    set(&mut sc, extra);
    let model = sc.build().unwrap();
    assert!(
        model.trajectory.duration() < 2.0,
        "the motion ends within the run"
    );
    sim::run(&model)
}

#[test]
fn a_helix_with_a_turn_runs_with_every_controller_sampled_or_not() {
    for controller in ["\"pid\"", "\"pid-feedforward\"", "\"computed-torque\""] {
        for period in [None, Some("0.001")] {
            let extra: Vec<(&str, &str)> = period
                .map(|h| ("controller.period_s", h))
                .into_iter()
                .collect();
            let out = helix_run(controller, &extra);
            let what = format!("{controller} period {period:?}");
            assert!(out.error.is_none(), "{what}: {:?}", out.error);
            let s = &out.summary;
            assert!(s.completed && !s.stopped_mid_path, "{what}");
            // The orientation reference turned by 0.2 rad about z, and the
            // platform followed it.
            let last = out.trace.samples.last().unwrap();
            let o = last.orientation.unwrap();
            assert!(
                (o.angles_ref[2] - 0.2).abs() < 1e-9,
                "{what}: {:?}",
                o.angles_ref
            );
            if controller != "\"pid\"" {
                // The model-based controllers follow it (a PID on the angles
                // alone lags the turn: 0.14 of 0.2 rad at the end).
                assert!((o.angles[2] - 0.2).abs() < 0.01, "{what}: {:?}", o.angles);
                assert!(
                    s.max_position_error_m < 0.01,
                    "{what}: {}",
                    s.max_position_error_m
                );
            }
        }
    }
}

#[test]
fn on_a_turning_helix_rk4_and_dormand_prince_agree_to_their_tolerance() {
    let ends: Vec<Pose> = [
        vec![
            ("simulation.method", "\"rk4\""),
            ("simulation.rk4_step_s", "1e-4"),
        ],
        vec![
            ("simulation.method", "\"dopri5\""),
            ("simulation.rtol", "1e-9"),
            ("simulation.atol", "1e-11"),
        ],
    ]
    .iter()
    .map(|extra| {
        let out = helix_run("\"pid-feedforward\"", extra);
        assert!(out.error.is_none(), "{:?}", out.error);
        let last = out.trace.samples.last().unwrap();
        Pose::from_angles(Vector3::from(last.p), last.orientation.unwrap().angles).unwrap()
    })
    .collect();
    let dp = (ends[0].position_m - ends[1].position_m).norm();
    let da = ends[0].orientation.angle_to(&ends[1].orientation);
    // RK4 at 0.1 ms (local error ~ h^5) against Dormand-Prince at 1e-9.
    assert!(
        dp < 1e-6 && da < 1e-5,
        "rk4 and dopri5 differ by {dp:e} m, {da:e} rad"
    );
}

#[test]
fn the_6dof_rigid_loop_closes_its_power_balance() {
    let mut sc = preset("ipanema1");
    set(
        &mut sc,
        &[
            ("platform.orientation_end_rad", "[0.05, -0.03, 0.2]"),
            ("platform.com_m", "[0.01, -0.02, 0.015]"),
            ("simulation.rtol", "1e-9"),
            ("simulation.atol", "1e-11"),
        ],
    );
    let model = sc.build().unwrap();
    let mut power = PowerRecorder::default();
    let out = sim::run_observed(&model, None, &mut power);
    assert!(out.error.is_none(), "{:?}", out.error);
    let peak = power
        .balance
        .iter()
        .map(|b| b.electrical.abs())
        .fold(0.0, f64::max);
    let worst = power
        .balance
        .iter()
        .map(|b| b.residual().abs())
        .fold(0.0, f64::max);
    assert!(peak > 10.0, "moot unless the drives work: {peak} W");
    assert!(
        worst < 1e-6 * peak,
        "power residual {worst:e} W of {peak} W"
    );
}

/// `camera4`'s TOML with the cables replaced by `anchors` (each with 0.4 m
/// wound), for point masses of any `n`.
fn point_mass(anchors: &[[f64; 3]]) -> Scenario {
    let (_, text) = Scenario::preset("camera4").unwrap();
    let head = text.split("\n[[cable]]").next().unwrap();
    let tail = &text[text.find("\n[[winch]]").unwrap()..];
    let mut toml = head.to_string();
    for a in anchors {
        toml.push_str(&format!(
            "\n[[cable]]\nanchor_m = [{}, {}, {}]\ninitial_wound_m = 0.40\n",
            a[0], a[1], a[2]
        ));
    }
    toml.push_str(tail);
    Scenario::from_toml_str(&toml).unwrap()
}

/// `n` anchors around the top of camera4's 0.6 x 0.5 box, corners first.
fn perimeter(n: usize) -> Vec<[f64; 3]> {
    let mut pts = vec![
        [0.0, 0.0, 0.0],
        [0.6, 0.0, 0.0],
        [0.6, 0.5, 0.0],
        [0.0, 0.5, 0.0],
    ];
    let mids = [
        [0.3, 0.0, 0.0],
        [0.6, 0.25, 0.0],
        [0.3, 0.5, 0.0],
        [0.0, 0.25, 0.0],
        [0.15, 0.0, 0.0],
        [0.45, 0.5, 0.0],
        [0.6, 0.125, 0.0],
        [0.0, 0.375, 0.0],
    ];
    pts.extend_from_slice(&mids);
    pts.truncate(n);
    pts
}

#[test]
fn point_masses_of_3_to_12_cables_run_rigid_and_elastic() {
    for n in [3, 4, 5, 8, 12] {
        for cable in ["\"rigid\"", "\"elastic\""] {
            let mut sc = point_mass(&perimeter(n));
            set(
                &mut sc,
                &[("model.cable", cable), ("simulation.duration_s", "2.0")],
            );
            let model = sc.build().unwrap();
            assert_eq!(model.n_cables(), n);
            let out = sim::run(&model);
            assert!(out.error.is_none(), "n = {n} {cable}: {:?}", out.error);
            assert_eq!(out.trace.n_cables(), n);
            assert!(out.summary.completed);
            assert!(
                out.summary.max_position_error_m < 0.01,
                "n = {n} {cable}: {}",
                out.summary.max_position_error_m
            );
        }
    }
}

/// `ipanema1`'s TOML with `extra` cable tables appended.
fn platform_with(extra: &[([f64; 3], [f64; 3])]) -> Scenario {
    let (_, text) = Scenario::preset("ipanema1").unwrap();
    let mut parts: Vec<&str> = text.split("\n[[cable]]").collect();
    let last = parts.pop().unwrap();
    let (last_cable, rest) = last.split_at(last.find("\n[[winch]]").unwrap());
    parts.push(last_cable);
    let head = parts[0];
    let mut toml = head.to_string();
    for c in &parts[1..] {
        toml.push_str("\n[[cable]]");
        toml.push_str(c);
    }
    for (a, b) in extra {
        toml.push_str(&format!(
            "\n[[cable]]\nanchor_m = [{}, {}, {}]\nattachment_m = [{}, {}, {}]\ninitial_wound_m = 4.0\n",
            a[0], a[1], a[2], b[0], b[1], b[2]
        ));
    }
    toml.push_str(rest);
    Scenario::from_toml_str(&toml).unwrap()
}

#[test]
fn platforms_of_8_and_12_cables_run_rigid_and_elastic() {
    let extra = [
        ([0.0, 1.5, 2.0], [0.0, 0.06, 0.0]),
        ([2.0, 0.0, 2.0], [0.06, 0.0, 0.0]),
        ([0.0, -1.5, 2.0], [0.0, -0.06, 0.0]),
        ([-2.0, 0.0, 2.0], [-0.06, 0.0, 0.0]),
    ];
    for (sc, n) in [(preset("ipanema1"), 8), (platform_with(&extra), 12)] {
        for cable in ["\"rigid\"", "\"elastic\""] {
            let mut sc = sc.clone();
            // The motion ends at 4.08 s.
            set(
                &mut sc,
                &[("model.cable", cable), ("simulation.duration_s", "4.2")],
            );
            let model = sc.build().unwrap();
            assert_eq!(model.n_cables(), n);
            let out = sim::run(&model);
            assert!(out.error.is_none(), "n = {n} {cable}: {:?}", out.error);
            assert_eq!(
                out.summary.verdict,
                Verdict::Ok,
                "n = {n} {cable}: {:?}",
                out.summary.verdict_reasons
            );
        }
    }
}

#[test]
fn the_3r3t_pid_is_the_3t_pid_with_its_anti_windup() {
    // Both patterns build the one `Pid`; with a 2 V clamp, the same numbers
    // give the same voltages and the same conditional integration.
    use cprrm::control::{ControlContext, ControlOutput, ReferencePoint};
    use cprrm::task::OrientationReference;
    let mut outs = Vec::new();
    for name in ["camera4", "ipanema1"] {
        let mut sc = preset(name);
        set(
            &mut sc,
            &[
                ("controller.kind", "\"pid\""),
                ("controller.u_max_v", "2.0"),
            ],
        );
        let model = sc.build().unwrap();
        let n = 4;
        let st = model
            .dynamics
            .kin
            .eval_all(&model.theta0.as_slice()[..n])
            .unwrap();
        let theta_ref = [0.1, -0.1, 0.001, -0.05];
        let ctx = ControlContext {
            t: 0.0,
            theta: &[0.0; 4],
            thetadot: &[0.0; 4],
            reference: ReferencePoint {
                p: model.p0,
                pdot: Vector3::zeros(),
                pddot: Vector3::zeros(),
                orientation: OrientationReference::identity(),
                theta: &theta_ref,
                thetadot: &[0.0; 4],
                thetaddot: &[0.0; 4],
                states: &st,
                platform_jacobian: None,
            },
            dynamics: &model.dynamics,
            platform: model.platform.as_ref().map(|pb| &pb.body),
            elastic: None,
        };
        let mut out = ControlOutput::new(n, n);
        model
            .controller
            .output(&ctx, &[1.0, 1.0, 0.0, 0.0], &mut out);
        outs.push(out);
    }
    assert_eq!(outs[0], outs[1]);
    let o = &outs[0];
    // Cable 1: 75.5 * 0.1 + 10.5 = 18 V, clamped at +2 V, e > 0 pushes it
    // further: no integration. Cable 2: -7.55 + 10.5 = 2.95 V, clamped, but
    // e < 0 unwinds it: integrates. Cable 3: 0.0755 V, free.
    assert_eq!(o.u[0], 2.0);
    assert!(o.saturated[0] && o.dz[0] == 0.0);
    assert!(o.saturated[1] && o.dz[1] == -0.1);
    assert!(!o.saturated[2] && o.dz[2] == 0.001);
}

#[test]
fn bad_6dof_settings_are_refused_by_key_not_panics() {
    for (key, value, named) in [
        ("simulation.duration_s", "1e300", "simulation.duration_s"),
        ("simulation.duration_s", "1e6", "simulation.duration_s"),
        ("simulation.rk4_step_s", "1e-300", "simulation.rk4_step_s"),
    ] {
        let mut sc = preset("ipanema1");
        if key == "simulation.rk4_step_s" {
            set(&mut sc, &[("simulation.method", "\"rk4\"")]);
        }
        sc.set(key, value).unwrap();
        let e = sc.build().unwrap_err().to_string();
        assert!(e.starts_with(named), "{key} = {value}: {e}");
    }
    // A centre of mass far outside the platform: a finished run or a named
    // error, never a panic.
    let mut sc = preset("ipanema1");
    sc.set("platform.com_m", "[1e7, 0.0, 0.0]").unwrap();
    match sc.build() {
        Err(e) => assert!(!e.to_string().is_empty()),
        Ok(model) => {
            let out = sim::run_observed(&model, None, &mut ());
            assert!(out.error.is_some() || out.summary.verdict != Verdict::Ok);
        }
    }
}

#[test]
fn robots_of_5_to_12_cables_pass_the_reference_check() {
    use cprrm::check::check_reference;
    use cprrm::tension::{Method, TensionLimits};
    let limits = |sc: &Scenario| {
        let l = sc.tension_limits().unwrap();
        TensionLimits::new(
            l.iter().map(|x| x.0).collect::<Vec<_>>().into(),
            l.iter().map(|x| x.1).collect::<Vec<_>>().into(),
        )
        .unwrap()
    };
    let extra = [
        ([0.0, 1.5, 2.0], [0.0, 0.06, 0.0]),
        ([2.0, 0.0, 2.0], [0.06, 0.0, 0.0]),
        ([0.0, -1.5, 2.0], [0.0, -0.06, 0.0]),
        ([-2.0, 0.0, 2.0], [-0.06, 0.0, 0.0]),
    ];
    let robots = [
        (point_mass(&perimeter(5)), 5),
        (point_mass(&perimeter(8)), 8),
        (point_mass(&perimeter(12)), 12),
        (platform_with(&extra), 12),
    ];
    for (sc, n) in robots {
        let m = sc.build().unwrap();
        assert_eq!(m.n_cables(), n);
        let r = check_reference(&m, 1e-3, &Method::ImprovedClosedForm, &limits(&sc)).unwrap();
        assert!(r.stopped.is_none(), "n = {n}: {r}");
        // Every sample of the whole run, each within the limits and ratings.
        let samples = (m.t_end_s / 1e-3 - 1e-9).ceil() as usize + 1;
        assert_eq!(r.samples, samples, "n = {n}");
        assert!(r.passes(), "n = {n}: {r}");
        assert_eq!(r.tension_range_n.len(), n);
    }
}
