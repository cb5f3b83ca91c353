//! An observer can end a run early through `Observer::keep_going`.

use cprrm::sim::{run_observed, Observer};
use cprrm_scenario::Scenario;

/// Stops after `limit` output samples.
struct StopAfter {
    seen: usize,
    limit: usize,
}

impl Observer for StopAfter {
    fn progress(&mut self, _t: f64) {
        self.seen += 1;
    }
    fn keep_going(&self) -> bool {
        self.seen < self.limit
    }
}

#[test]
fn an_observer_that_says_stop_ends_the_run_at_that_sample() {
    let mut sc = Scenario::paper();
    sc.set("simulation.duration_s", "0.5").unwrap();
    let model = sc.build().unwrap();
    let mut obs = StopAfter { seen: 0, limit: 10 };
    let out = run_observed(&model, None, &mut obs);
    assert!(out.error.is_none());
    assert_eq!(obs.seen, 10);
    // The 10th output sample is t = 9 dt_out.
    assert!((out.summary.t_reached_s - 9.0 * model.dt_out_s).abs() < 1e-12);
}
