//! Any cable robot, part 1: the n-cable plants against each other and
//! against physics, on the paper's CPRRM and on the `camera4` preset.

use cprrm::sim::{self, Observer, PowerRecorder, RunOutput, TraceRecorder};
use cprrm_scenario::Scenario;

fn preset(name: &str, sets: &[(&str, &str)]) -> Scenario {
    let (mut sc, _) = Scenario::preset(name).unwrap();
    for (k, v) in sets {
        sc.set(k, v).unwrap();
    }
    sc
}

fn run(sc: &Scenario) -> RunOutput {
    let model = sc.build().unwrap();
    let out = sim::run(&model);
    assert!(out.error.is_none(), "{:?}", out.error);
    out
}

/// Largest distance between the carrier positions of two traces on the same
/// output grid \[m\].
fn max_distance(a: &RunOutput, b: &RunOutput) -> f64 {
    assert_eq!(
        a.trace.samples.len(),
        b.trace.samples.len(),
        "same output grid"
    );
    a.trace
        .samples
        .iter()
        .zip(&b.trace.samples)
        .map(|(x, y)| {
            assert_eq!(x.t, y.t);
            (0..3)
                .map(|k| (x.p[k] - y.p[k]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max)
}

#[test]
fn the_two_rigid_formulations_agree_on_the_cprrm() {
    // model.md section 9: with the exact accounting on the two-cylinder
    // drum B = R is C1, so the winch-angle plant (state theta) and the
    // carrier-coordinate plant (state p) are the same physics. At a tight
    // tolerance they agree to far below a micrometre.
    let tight = [("simulation.rtol", "1e-10"), ("simulation.atol", "1e-12")];
    let mut winch = preset("paper", &tight);
    winch.set("model.rigid_state", "winch-angles").unwrap();
    let mut carrier = preset("paper", &tight);
    carrier.set("model.rigid_state", "carrier").unwrap();
    let (a, b) = (run(&winch), run(&carrier));
    assert_eq!(a.summary.plant, "winch-angles");
    assert_eq!(b.summary.plant, "carrier");
    let d = max_distance(&a, &b);
    assert!(d < 1e-8, "plants differ by {d:.3e} m");
    // The same region timeline, to the event location.
    for (ta, tb) in a.summary.regions.iter().zip(&b.summary.regions) {
        assert_eq!(ta.switches.len(), tb.switches.len());
        for (sa, sb) in ta.switches.iter().zip(&tb.switches) {
            assert!((sa.t_s - sb.t_s).abs() < 1e-6, "{sa:?} vs {sb:?}");
        }
    }
    // The tensions agree too, including cable 3's negative stretch.
    let ta = &a.summary.min_tension_n;
    let tb = &b.summary.min_tension_n;
    for i in 0..3 {
        assert!(
            (ta[i] - tb[i]).abs() < 1e-6,
            "T{}: {} vs {}",
            i + 1,
            ta[i],
            tb[i]
        );
    }
}

#[test]
fn camera4_tracks_the_path_with_all_tensions_positive() {
    let out = run(&preset("camera4", &[]));
    let s = &out.summary;
    assert_eq!(s.n_cables, 4);
    assert_eq!(s.plant, "carrier");
    assert_eq!(out.trace.n_cables(), 4);
    // Tracks the 0.346 m line to a few millimetres, as the paper's robot.
    assert!(s.max_position_error_m < 5e-3, "{}", s.max_position_error_m);
    let last = out.trace.samples.last().unwrap();
    let end = [0.4, 0.35, -0.15];
    let miss = (0..3)
        .map(|k| (last.p[k] - end[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    // 1.1 s after the motion, the PID's integrators are still pulling the
    // last 2 mm of sag out, as in the paper's case study.
    assert!(miss < 2.5e-3, "ends {miss} m from the target");
    // Each cable's tension interval is reported; here none goes negative.
    assert_eq!(s.min_tension_n.len(), 4);
    assert!(
        s.min_tension_n.iter().all(|t| *t > 0.0),
        "{:?}",
        s.min_tension_n
    );
    assert!(s.tension_intervals.is_empty());
    // The rigid bookkeeping rho + w + lw = L holds at every sample.
    assert!(
        s.max_constraint_residual_m < 1e-10,
        "{}",
        s.max_constraint_residual_m
    );
}

#[test]
fn camera4_power_balance_closes() {
    // Electrical input = copper + friction + gear losses + kinetic-energy rate
    // (drives and carrier) + potential-energy rate, at every sample.
    let model = preset("camera4", &[]).build().unwrap();
    let mut power = PowerRecorder::default();
    let out = sim::run_observed(&model, None, &mut power);
    assert!(out.error.is_none());
    assert_eq!(power.balance.len(), 6301);
    let peak = power
        .balance
        .iter()
        .map(|b| b.electrical.abs())
        .fold(0.0, f64::max);
    assert!(peak > 0.1, "precondition: the drives do work ({peak} W)");
    let worst = power
        .balance
        .iter()
        .map(|b| b.residual().abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-6 * peak,
        "residual {worst:.3e} W of a {peak:.3} W peak"
    );
}

#[test]
fn camera4_elastic_converges_to_rigid_as_ea_grows() {
    let tight = [("simulation.rtol", "1e-9"), ("simulation.atol", "1e-11")];
    let rigid = run(&preset("camera4", &tight));
    let mut errors = Vec::new();
    for ea in ["2e4", "2e5", "2e6"] {
        let mut sc = preset("camera4", &tight);
        sc.set("model.cable", "elastic").unwrap();
        sc.set("model.elastic.ea_n", ea).unwrap();
        sc.set("model.elastic.damping_time_s", "1e-4").unwrap();
        let e = run(&sc);
        assert!(
            e.summary.tension_intervals.is_empty(),
            "EA {ea}: a cable went slack"
        );
        errors.push(max_distance(&rigid, &e));
    }
    for w in errors.windows(2) {
        assert!(w[0] / w[1] > 5.0, "per decade of EA: {errors:?}");
    }
}

#[test]
fn observers_see_every_sample() {
    struct Count(usize, usize);
    impl Observer for Count {
        fn wants_samples(&self) -> bool {
            true
        }
        fn sample(&mut self, s: &sim::Sample, _: Option<&sim::PowerBalance>) {
            assert_eq!(s.tension.len(), 4);
            self.0 += 1;
        }
        fn progress(&mut self, _t: f64) {
            self.1 += 1;
        }
    }
    let model = preset("camera4", &[]).build().unwrap();
    let mut both = (Count(0, 0), TraceRecorder::default());
    let out = sim::run_observed(&model, None, &mut both);
    assert!(
        out.trace.samples.is_empty(),
        "run_observed leaves the trace to its observer"
    );
    assert_eq!(both.0 .0, 6301);
    assert_eq!(both.0 .1, 6301);
    assert_eq!(both.1.trace.samples.len(), 6301);
    // The trace columns have names, units and one value per sample.
    let cols = both.1.trace.columns();
    let names: Vec<&str> = cols.iter().map(|c| c.name.as_str()).collect();
    for want in ["t", "x", "T1", "T4", "theta4_ref", "region4"] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    let t4 = cols.iter().find(|c| c.name == "T4").unwrap();
    assert_eq!(t4.unit, "N");
}

/// The one-line error of building `sc`.
fn build_err(sc: &Scenario) -> String {
    sc.build().unwrap_err().to_string()
}

#[test]
fn bad_robots_are_refused_naming_the_key() {
    // Fewer cables than degrees of freedom.
    let mut sc = preset("camera4", &[]);
    sc.cable.truncate(2);
    let e = build_err(&sc);
    assert!(
        e.starts_with("cable has 2 [[cable]] tables, fewer than the 3 degrees of freedom"),
        "{e}"
    );

    // A route through an anchor at the attachment point.
    let sc = preset(
        "camera4",
        &[("trajectory.start_m", "[0.0, 0.0, -0.0000000001]")],
    );
    let e = build_err(&sc);
    assert!(e.starts_with("trajectory.start_m"), "{e}");

    // Tension limits with lo > hi.
    let sc = preset("camera4", &[("tension.min_n", "5"), ("tension.max_n", "1")]);
    assert_eq!(
        build_err(&sc),
        "tension.min_n = 5 N must be <= tension.max_n = 1 N"
    );
    let sc = preset("camera4", &[("cable[2].tension_min_n", "30")]);
    let e = build_err(&sc);
    assert!(
        e.starts_with("cable[2].tension_min_n = 30 N must be <="),
        "{e}"
    );

    // The literal map on a non-CPRRM robot.
    let sc = preset("camera4", &[("model.formulation", "paper")]);
    let e = build_err(&sc);
    assert!(e.starts_with("model.formulation = \"paper\" (the literal eq. (41) torque map) is defined only for the paper's 3-cable CPRRM"), "{e}");

    // The winch-angle state on 4 cables.
    let sc = preset("camera4", &[("model.rigid_state", "winch-angles")]);
    assert!(build_err(&sc).starts_with("model.rigid_state"));

    // An unknown preset.
    let e = Scenario::preset("camera5").unwrap_err().to_string();
    assert_eq!(
        e,
        "--preset `camera5` is not a preset; the presets are paper, camera4, ipanema1"
    );
}

#[test]
fn per_cable_overrides_change_only_their_drive() {
    let base = preset("camera4", &[]).build().unwrap();
    let sc = preset("camera4", &[("cable[3].motor", "{ resistance_ohm = 3.1 }")]);
    let m = sc.build().unwrap();
    let d = &m.dynamics.drives;
    assert_eq!(d[2].motor.resistance_ohm, 3.1);
    for i in [0, 1, 3] {
        assert_eq!(d[i], base.dynamics.drives[i]);
    }
    let sc = preset("camera4", &[("cable[3].motor", "{ resistance_ohm = -1 }")]);
    assert_eq!(
        build_err(&sc),
        "cable[3].motor.resistance_ohm must be > 0, got -1"
    );
}

#[test]
fn old_scenario_files_still_load_as_the_cprrm() {
    // Today's format: the box and three [[winch]] tables, no [[cable]].
    let sc = Scenario::paper();
    assert!(sc.cable.is_empty());
    let m = sc.build().unwrap();
    assert!(m.dynamics.kin.geometry.is_cprrm());
    assert_eq!(m.n_cables(), 3);
    assert_eq!(m.plant(), sim::Plant::WinchAngles);
}

#[test]
fn the_literal_map_is_singular_mid_path_with_either_velocity() {
    // model.md section 7: the E_d P_d^-1 term of eq. (41) divides by the
    // velocity components, so the map turns singular where one of them
    // nears zero while E does not: near t = 4.29 s with the actual velocity,
    // near t = 6.0 s (the end of the motion) with the reference velocity.
    for (source, near) in [("actual", 4.2865), ("reference", 6.0)] {
        let sc = preset(
            "paper",
            &[
                ("model.formulation", "paper"),
                ("model.literal_map.pd_source", source),
            ],
        );
        let out = sim::run(&sc.build().unwrap());
        let sg = out
            .summary
            .singularity
            .unwrap_or_else(|| panic!("{source}: no singularity: {:?}", out.error));
        assert!(
            (sg.t_s - near).abs() < 0.05,
            "{source}: singular at {} s",
            sg.t_s
        );
        assert!(sg.cond > 100.0, "{source}: condition number {}", sg.cond);
        assert!(!out.summary.completed);
        // The trace up to the stop is kept.
        assert!(out.trace.samples.last().unwrap().t > near - 0.1);
    }
}

#[test]
fn the_paper_written_as_cable_tables_gives_the_same_trace() {
    // The new format: the CPRRM's three routes as [[cable]] tables, cable 1
    // through the ring. It is recognised as the CPRRM and runs bit for bit
    // as the old format (the box and three [[winch]] tables).
    let text = format!(
        "{}\n{}",
        cprrm_scenario::PAPER_TOML,
        "[[cable]]\nanchor_m = [0.0, 0.0, 0.0]\nring_end_m = [0.0, 0.44, 0.0]\n\n\
         [[cable]]\nanchor_m = [0.5, 0.0, 0.0]\n\n[[cable]]\nanchor_m = [0.5, 0.44, 0.0]\n"
    );
    let new = Scenario::from_toml_str(&text).unwrap();
    assert_eq!(new.cable.len(), 3);
    for formulation in ["exact", "paper"] {
        let mut a = Scenario::paper();
        a.set("model.formulation", formulation).unwrap();
        let mut b = new.clone();
        b.set("model.formulation", formulation).unwrap();
        let (ma, mb) = (a.build().unwrap(), b.build().unwrap());
        assert!(mb.dynamics.kin.geometry.is_cprrm());
        let (ra, rb) = (sim::run(&ma), sim::run(&mb));
        assert_eq!(ra.trace.samples.len(), rb.trace.samples.len());
        assert!(ra.trace == rb.trace, "{formulation}: the traces differ");
        assert_eq!(ra.summary.t_reached_s, rb.summary.t_reached_s);
    }
}
