//! The scenario's integrator defaults against a tight run of the paper case.

use cprrm::sim::run;
use cprrm_scenario::Scenario;
use nalgebra::Vector3;

#[test]
fn default_tolerance_matches_a_tight_run() {
    // The scenario default (rtol 1e-5, atol 1e-7) against rtol 1e-11.
    let default = run(&Scenario::paper().build().unwrap());
    let mut sc = Scenario::paper();
    sc.set("simulation.rtol", "1e-11").unwrap();
    sc.set("simulation.atol", "1e-13").unwrap();
    let tight = run(&sc.build().unwrap());
    assert_eq!(default.trace.samples.len(), tight.trace.samples.len());
    let mut worst_p = 0.0f64;
    let mut worst_u = 0.0f64;
    for (a, b) in default.trace.samples.iter().zip(&tight.trace.samples) {
        assert_eq!(a.u.len(), 3);
        assert_eq!(b.u.len(), 3);
        worst_p = worst_p.max((Vector3::from(a.p) - Vector3::from(b.p)).amax());
        for (ua, ub) in a.u.iter().zip(&b.u) {
            worst_u = worst_u.max((ua - ub).abs());
        }
    }
    assert!(
        worst_p < 1e-8 && worst_u < 1e-4,
        "position {worst_p:e} m, voltage {worst_u:e} V"
    );
}
