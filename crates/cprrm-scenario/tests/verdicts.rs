//! The overall verdict (`ok` / `warnings` / `failed`) says what the run
//! found, with the reasons, and never `ok` over a finding.

use cprrm::sim::{run_observed, Verdict};
use cprrm_scenario::Scenario;

fn summary_of(sets: &[(&str, &str)]) -> cprrm::sim::Summary {
    summary_in(Scenario::paper(), sets)
}

fn summary_in(mut sc: Scenario, sets: &[(&str, &str)]) -> cprrm::sim::Summary {
    for (k, v) in sets {
        sc.set(k, v).unwrap();
    }
    let model = sc.build().unwrap();
    run_observed(&model, None, &mut ()).summary
}

#[test]
fn the_paper_case_warns_of_the_pushing_cable_3_and_nothing_else() {
    let s = summary_of(&[]);
    assert_eq!(s.verdict, Verdict::Warnings);
    assert_eq!(s.verdict_reasons.len(), 1, "{:?}", s.verdict_reasons);
    assert!(s.verdict_reasons[0].starts_with("warn: cable 3: negative tension"));
}

#[test]
fn a_clamped_motor_is_a_warning_not_within() {
    // The reproducer: a motion too fast for the 12 V motors. The
    // clamp warns; the tracking it loses fails the run (issue 18).
    let s = summary_of(&[
        ("trajectory.v_max_m_per_s", "10"),
        ("trajectory.ramp_s", "0.001"),
    ]);
    assert!(s.time_saturated_s.iter().any(|t| *t > 0.0));
    assert_eq!(s.verdict, Verdict::Failed);
    assert!(
        s.verdict_reasons
            .iter()
            .any(|r| r.starts_with("warn: motor") && r.contains("on the voltage clamp")),
        "{:?}",
        s.verdict_reasons
    );
    let text = s.to_string();
    assert!(text.contains("verdict: FAILED"), "{text}");
    // Without the tracking finding, the clamp alone warns.
    let s = summary_of(&[
        ("trajectory.v_max_m_per_s", "10"),
        ("trajectory.ramp_s", "0.001"),
        ("verdict.tracking_lost", "warn"),
    ]);
    assert_eq!(s.verdict, Verdict::Warnings);
    assert!(s.to_string().contains("verdict: WARNINGS"));
}

#[test]
fn a_run_shorter_than_the_motion_fails() {
    let s = summary_of(&[("simulation.duration_s", "2")]);
    assert!(s.error.is_none());
    assert_eq!(s.verdict, Verdict::Failed);
    assert!(s
        .verdict_reasons
        .iter()
        .any(|r| r.contains("before the reference motion ends")));
}

#[test]
fn a_run_stopped_by_an_error_failed() {
    // A numerically impossible motor: the run stops at once.
    let s = summary_of(&[("motor.viscous_friction_nm_s_per_rad", "1e3")]);
    assert!(s.error.is_some());
    assert_eq!(s.verdict, Verdict::Failed);
    assert!(s.verdict_reasons[0].starts_with("fail: stopped at t ="));
}

#[test]
fn a_clean_run_is_ok() {
    // camera4: four cables, all taut, voltages within their rating. Its
    // motor 3 peaks at 5.10 A (started in equilibrium) against the preset's
    // 5 A current rating, which is a finding of its own:
    let (sc, _) = Scenario::preset("camera4").unwrap();
    let s = summary_in(sc.clone(), &[]);
    assert_eq!(s.verdict, Verdict::Warnings);
    assert_eq!(s.verdict_reasons.len(), 1, "{:?}", s.verdict_reasons);
    assert!(
        s.verdict_reasons[0].starts_with("warn: motor 3: peak current 5.09"),
        "{:?}",
        s.verdict_reasons
    );
    // With motors rated for 6 A nothing is left to report.
    let s = summary_in(sc, &[("motor.rated_current_a", "6")]);
    assert_eq!(s.verdict, Verdict::Ok, "{:?}", s.verdict_reasons);
    assert!(s.verdict_reasons.is_empty());
}

fn build_err(sets: &[(&str, &str)]) -> String {
    let mut sc = Scenario::paper();
    for (k, v) in sets {
        sc.set(k, v).unwrap();
    }
    sc.build().expect_err("must be refused").to_string()
}

// --- Issue 13, item 1: peak current against the motor's rating ------------

#[test]
fn a_clamped_motor_draws_more_than_its_rated_current() {
    let s = summary_of(&[
        ("trajectory.v_max_m_per_s", "10"),
        ("trajectory.ramp_s", "0.001"),
    ]);
    assert_eq!(s.rated_current_a, vec![5.0; 3]);
    let peak = s.max_abs_current_a.iter().copied().fold(0.0, f64::max);
    // Above the stall current 12 V / 1.55 Ohm = 7.7 A: the clamped motor is
    // back-driven, so its back-EMF adds to the supply.
    assert!(peak > 5.0, "{peak}");
    assert!(
        s.verdict_reasons
            .iter()
            .any(|r| r.contains("peak current") && r.contains("motor.rated_current_a")),
        "{:?}",
        s.verdict_reasons
    );
    assert!(s.to_string().contains("current: max |i| = "));
    // A motor rated for it is not flagged.
    let s = summary_of(&[
        ("trajectory.v_max_m_per_s", "10"),
        ("trajectory.ramp_s", "0.001"),
        ("motor.rated_current_a", "12"),
    ]);
    assert!(!s.verdict_reasons.iter().any(|r| r.contains("peak current")));
}

#[test]
fn the_paper_case_stays_within_its_current_rating() {
    let s = summary_of(&[]);
    assert_eq!(s.max_abs_current_a.len(), 3);
    assert!(s.max_abs_current_a.iter().all(|i| *i > 0.0 && *i < 5.0));
}

// --- Item 2: the tracking verdict -----------------------------------------

#[test]
fn tracking_is_lost_when_the_error_passes_the_limit() {
    let s = summary_of(&[
        ("trajectory.v_max_m_per_s", "10"),
        ("trajectory.ramp_s", "0.001"),
    ]);
    assert!(s.max_position_error_m > 0.01, "{}", s.max_position_error_m);
    assert!(s.tracking_lost);
    let t = s.tracking_lost_at_s.expect("when it was lost");
    assert!(t > 0.0 && t < s.t_reached_s, "{t}");
    assert!(
        s.verdict_reasons
            .iter()
            .any(|r| r.starts_with("fail: tracking lost")
                && r.contains("simulation.tracking_limit_m")),
        "{:?}",
        s.verdict_reasons
    );
    // The paper case tracks within the default 10 mm limit ...
    let s = summary_of(&[]);
    assert!(!s.tracking_lost && s.tracking_lost_at_s.is_none());
    assert_eq!(s.tracking_limit_m, 0.01);
    // ... but not within 1 mm (its error is 1.76 mm).
    let s = summary_of(&[("simulation.tracking_limit_m", "0.001")]);
    assert!(s.tracking_lost, "{}", s.max_position_error_m);
    assert_eq!(
        build_err(&[("simulation.tracking_limit_m", "0")]),
        "simulation.tracking_limit_m must be > 0, got 0"
    );
}

// --- Item 3: extremes between output samples -------------------------------

#[test]
fn a_coarse_output_interval_still_finds_the_pushing_cable_3() {
    // One output sample at t = 0 and one at the end: the negative T3 of the
    // case study lies between them, found at the accepted steps.
    let s = summary_of(&[("simulation.output_interval_s", "6.3")]);
    assert!(s.min_tension_n[2] < 0.0, "{:?}", s.min_tension_n);
    let fine = summary_of(&[]);
    assert!(
        (s.min_tension_n[2] - fine.min_tension_n[2]).abs() < 0.05 * fine.min_tension_n[2].abs(),
        "{} vs {}",
        s.min_tension_n[2],
        fine.min_tension_n[2]
    );
    assert!(s.tension_intervals.iter().any(|iv| iv.cable == 3));
    assert!(s
        .verdict_reasons
        .iter()
        .any(|r| r.starts_with("warn: cable 3: negative tension")));
    assert!(
        (s.max_position_error_m - fine.max_position_error_m).abs()
            < 0.05 * fine.max_position_error_m,
        "{} vs {}",
        s.max_position_error_m,
        fine.max_position_error_m
    );
    let imax = |s: &cprrm::sim::Summary| s.max_abs_current_a.iter().copied().fold(0.0, f64::max);
    assert!((imax(&s) - imax(&fine)).abs() < 0.05 * imax(&fine));
}

// --- Item 4: a stopped run counts its steps --------------------------------

#[test]
fn a_stopped_run_reports_its_true_step_counts() {
    // The literal eq. (41) map stops at its singularity near t = 4.29 s.
    let s = summary_of(&[("model.formulation", "paper")]);
    assert!(s.error.is_some());
    assert!(s.stats.accepted > 100, "{:?}", s.stats);
    assert!(s.stats.rhs_evals >= 6 * s.stats.accepted, "{:?}", s.stats);
    assert!(!s.to_string().contains(" 0 accepted and 0 rejected"));
}

// --- Item 5: a numerical failure is not a physical event -------------------

#[test]
fn a_stiff_motor_is_a_numerical_failure_naming_the_friction_key() {
    let s = summary_of(&[("motor.viscous_friction_nm_s_per_rad", "1e3")]);
    let e = s.error.as_deref().expect("must stop");
    assert!(!e.contains("unwound"), "{e}");
    assert!(e.contains("not a physical event"), "{e}");
    assert!(e.contains("motor.viscous_friction_nm_s_per_rad"), "{e}");
    assert_eq!(s.verdict, Verdict::Failed);
}

#[test]
fn a_max_step_below_the_integrator_minimum_is_refused_up_front() {
    assert_eq!(
        build_err(&[("simulation.max_step_s", "1e-13")]),
        "simulation.max_step_s must be >= the integrator's smallest step 1e-12 s, got 1e-13"
    );
}

#[test]
fn a_tiny_rk4_step_is_refused_with_its_step_count() {
    let e = build_err(&[
        ("simulation.method", "rk4"),
        ("simulation.rk4_step_s", "1e-9"),
    ]);
    assert!(
        e.starts_with("simulation.rk4_step_s = 1e-9 s over simulation.duration_s = 6.3 s means 6.300e9 rk4 steps, more than the limit of 1e7"),
        "{e}"
    );
    // The limit itself runs (checked by building only).
    let mut sc = Scenario::paper();
    sc.set("simulation.method", "rk4").unwrap();
    sc.set("simulation.rk4_step_s", "6.3e-7").unwrap();
    assert!(sc.build().is_ok());
}

#[test]
fn a_too_long_rk4_step_is_a_numerical_failure_with_a_clean_trace() {
    let mut sc = Scenario::paper();
    sc.set("simulation.method", "rk4").unwrap();
    sc.set("simulation.rk4_step_s", "0.05").unwrap();
    sc.set("motor.viscous_friction_nm_s_per_rad", "1").unwrap();
    let out = cprrm::sim::run(&sc.build().unwrap());
    let e = out.summary.error.as_deref().expect("must stop");
    assert!(!e.contains("unwound") && !e.contains("state index"), "{e}");
    assert!(e.contains("not a physical event"), "{e}");
    assert!(all_finite(&out.trace));
}

fn all_finite(trace: &cprrm::sim::Trace) -> bool {
    trace.columns().iter().all(|c| match &c.values {
        cprrm::sim::ColumnValues::Numbers(v) => v.iter().all(|x| x.is_finite()),
        cprrm::sim::ColumnValues::Names(_) => true,
    })
}

// --- Item 6: no NaN or inf in any output -----------------------------------

#[test]
fn implausible_physics_is_refused_naming_the_key() {
    for (key, value) in [
        ("gear.efficiency", "1e-300"),
        ("carrier.mass_kg", "1e300"),
        ("carrier.mass_kg", "1e-300"),
        ("gear.ratio", "1e300"),
        ("motor.resistance_ohm", "1e-300"),
        ("motor.rotor_inertia_kg_m2", "1e300"),
        ("carrier.gravity_m_per_s2", "1e300"),
    ] {
        let e = build_err(&[(key, value)]);
        assert!(
            e.starts_with(&format!("{key} must lie in the plausible range")),
            "{key}: {e}"
        );
    }
}

#[test]
fn extreme_but_plausible_physics_never_writes_a_non_finite_value() {
    let mut panics = 0;
    for (key, value) in [
        ("gear.efficiency", "0.01"),
        ("carrier.mass_kg", "1e6"),
        ("carrier.mass_kg", "1e-6"),
        ("motor.rotor_inertia_kg_m2", "1e-12"),
        ("motor.viscous_friction_nm_s_per_rad", "1e6"),
        ("gear.ratio", "1e5"),
        ("gear.ratio", "1e-3"),
        ("controller.kp", "1e9"),
        ("controller.kd", "1e6"),
    ] {
        let mut sc = Scenario::paper();
        sc.set(key, value).unwrap();
        sc.set("simulation.duration_s", "1").unwrap();
        let Ok(model) = sc.build() else { continue };
        let out =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| cprrm::sim::run(&model)));
        let Ok(out) = out else {
            panics += 1;
            continue;
        };
        assert!(all_finite(&out.trace), "{key} = {value}");
        if let Some(e) = &out.summary.error {
            assert!(!e.contains("state index"), "{key} = {value}: {e}");
        }
        let json = format!("{:?}", out.summary);
        assert!(!json.contains("NaN"), "{key} = {value}: {json}");
    }
    assert_eq!(panics, 0);
}

// --- Item 7: validation gaps ------------------------------------------------

#[test]
fn a_too_long_array_in_a_file_is_refused() {
    let text = Scenario::paper()
        .to_toml_string()
        .replace("start_m = [", "start_m = [99.0, ");
    let e = Scenario::from_toml_str(&text)
        .expect_err("four values for three")
        .to_string();
    assert!(
        e.contains("trajectory.start_m: has 4 values, but takes 3"),
        "{e}"
    );
    // The file as it is reads, and so do the embedded presets (which skip
    // the check when loaded).
    Scenario::from_toml_str(&Scenario::paper().to_toml_string()).unwrap();
    for name in ["paper", "camera4"] {
        let (_, text) = Scenario::preset(name).unwrap();
        Scenario::from_toml_str(text).unwrap();
    }
}

#[test]
fn a_set_value_of_several_lines_is_refused() {
    let mut sc = Scenario::paper();
    let e = sc
        .set("controller.kp", "60\nki = 3")
        .expect_err("two lines")
        .to_string();
    assert!(
        e.starts_with("controller.kp cannot be set to a value of several lines"),
        "{e}"
    );
    assert!(sc.set("controller.kp", "60\n# a comment").is_err());
    assert!(sc.set("controller.kp", " 60 ").is_ok());
}

#[test]
fn absurd_controller_gains_stop_on_a_step_budget_naming_the_keys() {
    // The sweep fuzz's hang: kp near the f64 limit made the clamped voltage
    // switch at every step, for hours. Now the step budget ends it.
    let s = summary_of(&[
        ("controller.kp", "5e307"),
        ("simulation.max_steps", "20000"),
    ]);
    assert_eq!(s.verdict, Verdict::Failed);
    let e = s.error.unwrap();
    assert!(e.contains("more than 20000 steps"), "{e}");
    assert!(e.contains("simulation.max_steps"), "{e}");
    assert!(e.contains("controller.kp"), "{e}");
    assert!(s.stats.accepted + s.stats.rejected >= 20000);
}

#[test]
fn a_stiff_closed_loop_names_the_controller_gains() {
    let s = summary_of(&[("controller.kp", "1e9")]);
    assert_eq!(s.verdict, Verdict::Failed);
    let e = s.error.unwrap();
    assert!(e.contains("not a physical event"), "{e}");
    assert!(e.contains("controller.kp"), "{e}");
}

#[test]
fn a_zero_step_budget_is_refused() {
    let mut sc = Scenario::paper();
    sc.set("simulation.max_steps", "0").unwrap();
    let e = sc.build().unwrap_err().to_string();
    assert!(e.contains("simulation.max_steps"), "{e}");
}
