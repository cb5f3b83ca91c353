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

/// `ipanema1` with the attachments of cables 1 and 2 swapped, so that the
/// two cross where the platform's yaw `c` is 0 (derived in
/// `tests/findings.rs`, `crossed_ipanema`), turning from `c0` to `c1`
/// [rad] along a 0.1 m path, with a contact clearance of 5 mm.
fn crossed_ipanema(c0: f64, c1: f64) -> Scenario {
    let mut sc = Scenario::preset("ipanema1").unwrap().0;
    for (k, v) in [
        ("cable[1].attachment_m", "[0.06, 0.06, 0.0]".to_string()),
        ("cable[2].attachment_m", "[-0.06, 0.06, 0.0]".to_string()),
        ("trajectory.start_m", "[0.0, 0.0, 1.0]".to_string()),
        ("trajectory.end_m", "[0.1, 0.0, 1.0]".to_string()),
        ("platform.orientation_rad", format!("[0.0, 0.0, {c0}]")),
        ("platform.orientation_end_rad", format!("[0.0, 0.0, {c1}]")),
        ("simulation.duration_s", "2.5".to_string()),
        ("interference.clearance_m", "0.005".to_string()),
    ] {
        sc.set(k, &v).unwrap();
    }
    sc
}

#[test]
fn check_names_the_crossing_cables_of_the_reference_and_not_a_clear_path() {
    let r = check(&crossed_ipanema(-0.05, 0.05));
    assert!(!r.passes());
    assert_eq!(r.contacts.len(), 1, "{r}");
    let c = &r.contacts[0];
    assert_eq!(c.pair, cprrm::interference::Pair::CableCable { a: 1, b: 2 });
    // The yaw passes 0 halfway along the symmetric timing; the stretch
    // within 5 mm brackets that instant.
    let tf = crossed_ipanema(-0.05, 0.05).build().unwrap().t_end_s;
    let mid = {
        let m = crossed_ipanema(-0.05, 0.05).build().unwrap();
        let mut lo = 0.0;
        let mut hi = tf;
        for _ in 0..60 {
            let t = 0.5 * (lo + hi);
            let yaw = m.reference_orientation(t).q.euler_angles().2;
            if yaw < 0.0 {
                lo = t
            } else {
                hi = t
            }
        }
        lo
    };
    assert!(
        c.t_start_s <= mid && mid <= c.t_end_s,
        "{c:?}, yaw 0 at {mid}"
    );
    assert!(c.min_distance_m < 0.005 && c.min_distance_m >= 0.0);
    assert!(r.to_string().contains("cables 1 and 2 touch"), "{r}");
    // On a path that stays on one side of the crossing, the cables keep
    // more than 5 mm apart.
    let clear = check(&crossed_ipanema(0.2, 0.3));
    assert!(clear.contacts.is_empty(), "{clear}");
}
