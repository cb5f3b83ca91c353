//! Tests of `cprrm::check` on the presets and the paper case (moved out of
//! the physics crate, which has no scenarios).

use cprrm::check::*;
use cprrm::tension::{Method, TensionLimits};
use cprrm_scenario::Scenario;

fn limits(sc: &Scenario) -> TensionLimits {
    let l = sc.tension_limits().unwrap();
    TensionLimits::new(
        l.iter().map(|x| x.0).collect::<Vec<_>>().into(),
        l.iter().map(|x| x.1).collect::<Vec<_>>().into(),
    )
    .unwrap()
}

fn check(sc: &Scenario) -> CheckReport {
    let m = sc.build().unwrap();
    check_reference(&m, 1e-3, &Method::ClosedForm, &limits(sc)).unwrap()
}

#[test]
fn the_papers_start_needs_cable_3_to_push() {
    // model.md section 7: T3 = -0.669 N at rest at the start point; the
    // inverse dynamics adds the small start acceleration.
    let r = check(&Scenario::paper());
    assert_eq!(r.samples, 6301);
    let v = r
        .violations
        .iter()
        .find(|v| v.quantity == Quantity::Tension && v.cable == 3)
        .expect("a negative T3");
    assert_eq!(v.t_start_s, 0.0);
    assert!(v.worst < -0.6 && v.limit == 0.0, "{v:?}");
    assert!(v.t_end_s > 0.5 && v.t_end_s < 2.0, "{v:?}");
    // The paper's voltages and currents stay within the ratings.
    assert!(
        r.violations.iter().all(|v| v.quantity == Quantity::Tension),
        "{r}"
    );
    assert!(r.max_abs_voltage_v.iter().all(|u| *u < 12.0));
    assert!(
        r.to_string()
            .contains("cable 3: tension below 0 N from t = 0.000 s"),
        "{r}"
    );
}

#[test]
fn a_fast_reference_breaks_the_voltage_rating_during_its_ramps() {
    let mut sc = Scenario::paper();
    // 2 m/s reached in 10 ms: 200 m/s^2 needs about 60 N of cable force.
    sc.set("trajectory.v_max_m_per_s", "2.0").unwrap();
    sc.set("trajectory.ramp_s", "0.01").unwrap();
    let r = check(&sc);
    let volt: Vec<&Violation> = r
        .violations
        .iter()
        .filter(|v| v.quantity == Quantity::Voltage)
        .collect();
    assert!(!volt.is_empty(), "{r}");
    // The ramps are the first and last 10 ms of the 0.219 s motion.
    let end = 0.4173 / 2.0 + 0.01;
    for v in &volt {
        let in_ramp =
            v.t_end_s <= 0.011 || (v.t_start_s >= end - 0.011 && v.t_end_s <= end + 0.001);
        assert!(in_ramp, "{v:?} (motion ends at {end} s)");
        assert!(v.worst > 12.0);
    }
}

#[test]
fn camera4_passes_and_a_too_low_upper_limit_does_not() {
    let (sc, _) = Scenario::preset("camera4").unwrap();
    let r = check(&sc);
    assert!(r.passes(), "{r}");
    let mut tight = sc.clone();
    tight.set("tension.max_n", "2.0").unwrap();
    let r = check(&tight);
    assert!(
        r.violations
            .iter()
            .any(|v| v.quantity == Quantity::Tension && v.limit == 2.0),
        "{r}"
    );
    assert!(!r.passes());
}

#[test]
fn a_bad_interval_is_refused() {
    let sc = Scenario::paper();
    let m = sc.build().unwrap();
    assert_eq!(
        check_reference(&m, 0.0, &Method::ClosedForm, &limits(&sc)).unwrap_err(),
        CheckError::Interval(0.0)
    );
}
