//! The overall verdict (`ok` / `warnings` / `failed`) says what the run
//! found, with the reasons, and never `ok` over a finding.

use cprrm::scenario::Scenario;
use cprrm::sim::{run_observed, Verdict};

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
    assert!(s.verdict_reasons[0].starts_with("cable 3: negative tension"));
}

#[test]
fn a_clamped_motor_is_a_warning_not_within() {
    // The reproducer: a motion too fast for the 12 V motors.
    let s = summary_of(&[
        ("trajectory.v_max_m_per_s", "10"),
        ("trajectory.ramp_s", "0.001"),
    ]);
    assert!(s.time_saturated_s.iter().any(|t| *t > 0.0));
    assert_eq!(s.verdict, Verdict::Warnings);
    assert!(
        s.verdict_reasons
            .iter()
            .any(|r| r.contains("on the voltage clamp")),
        "{:?}",
        s.verdict_reasons
    );
    let text = s.to_string();
    assert!(text.contains("verdict: WARNINGS"), "{text}");
}

#[test]
fn a_run_shorter_than_the_motion_warns() {
    let s = summary_of(&[("simulation.duration_s", "2")]);
    assert!(s.error.is_none());
    assert_eq!(s.verdict, Verdict::Warnings);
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
    assert!(s.verdict_reasons[0].starts_with("stopped at t ="));
}

#[test]
fn a_clean_run_is_ok() {
    // camera4: four cables, all taut, motors well within their rating.
    let (sc, _) = Scenario::preset("camera4").unwrap();
    let s = summary_in(sc, &[]);
    assert_eq!(s.verdict, Verdict::Ok, "{:?}", s.verdict_reasons);
    assert!(s.verdict_reasons.is_empty());
}
