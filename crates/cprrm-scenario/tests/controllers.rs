//! Control structures (issue "Control structures and trajectories"): the
//! model-based controllers against the paper's PID, and sampled data.

use cprrm::sim::{self, RunOutput};
use cprrm_scenario::Scenario;

fn paper(sets: &[(&str, &str)]) -> Scenario {
    let mut sc = Scenario::paper();
    for (k, v) in sets {
        sc.set(k, v).unwrap();
    }
    sc
}

fn run(sc: &Scenario) -> RunOutput {
    let out = sim::run(&sc.build().unwrap());
    assert!(out.error.is_none(), "{:?}", out.error);
    out
}

fn max_u(out: &RunOutput) -> f64 {
    out.summary
        .max_abs_voltage_v
        .iter()
        .copied()
        .fold(0.0, f64::max)
}

#[test]
fn model_based_controllers_cut_the_papers_tracking_error_tenfold() {
    let pid = run(&paper(&[]));
    let e_pid = pid.summary.max_position_error_m;
    assert!(
        e_pid > 1e-3,
        "precondition: the paper's PID lags by ~1.76 mm ({e_pid})"
    );
    for kind in ["pid-feedforward", "computed-torque"] {
        let out = run(&paper(&[("controller.kind", kind)]));
        let e = out.summary.max_position_error_m;
        assert!(
            e < 0.1 * e_pid,
            "{kind}: {e:.3e} m against the PID's {e_pid:.3e} m"
        );
        assert!(max_u(&out) < 12.0, "{kind}: {} V", max_u(&out));
    }
}

#[test]
fn model_based_controllers_track_camera4() {
    let (base, _) = Scenario::preset("camera4").unwrap();
    let e_pid = run(&base).summary.max_position_error_m;
    for kind in ["pid-feedforward", "computed-torque"] {
        let mut sc = base.clone();
        sc.set("controller.kind", kind).unwrap();
        let out = run(&sc);
        let e = out.summary.max_position_error_m;
        assert!(e < 0.1 * e_pid, "{kind}: {e:.3e} m against {e_pid:.3e} m");
        // The distribution keeps all four cables pulling.
        assert!(
            out.summary.min_tension_n.iter().all(|t| *t > 0.0),
            "{kind}: {:?}",
            out.summary.min_tension_n
        );
    }
}

#[test]
fn sampled_pid_at_1khz_with_a_4096_count_encoder_stays_within_twice_continuous() {
    let cont = run(&paper(&[])).summary.max_position_error_m;
    let samp = run(&paper(&[
        ("controller.period_s", "0.001"),
        ("controller.encoder_counts_per_turn", "4096"),
    ]))
    .summary
    .max_position_error_m;
    assert!(
        samp < 2.0 * cont,
        "sampled {samp:.4e} m, continuous {cont:.4e} m"
    );
    assert!(samp != cont, "precondition: the sampling changes something");
}

#[test]
fn longer_periods_and_coarser_encoders_degrade_tracking_monotonically() {
    let err = |period: &str, counts: &str| {
        run(&paper(&[
            ("controller.period_s", period),
            ("controller.encoder_counts_per_turn", counts),
        ]))
        .summary
        .max_position_error_m
    };
    let by_period: Vec<f64> = ["0.001", "0.004", "0.01"]
        .iter()
        .map(|h| err(h, "0"))
        .collect();
    for w in by_period.windows(2) {
        assert!(w[1] > w[0], "error by period {by_period:?}");
    }
    let by_counts: Vec<f64> = ["65536", "1024", "256"]
        .iter()
        .map(|c| err("0.002", c))
        .collect();
    for w in by_counts.windows(2) {
        assert!(w[1] > w[0], "error by encoder resolution {by_counts:?}");
    }
}

#[test]
fn a_control_period_off_the_output_grid_works() {
    // 0.7 ms against a 1 ms output interval: the voltage is held between
    // control instants, not between samples.
    let out = run(&paper(&[("controller.period_s", "0.0007")]));
    assert_eq!(out.trace.samples.len(), 6301);
    let s = &out.trace.samples;
    // Piecewise constant: some consecutive samples share a voltage, some
    // do not, as a 0.7 ms hold seen every 1 ms must.
    let changes = s.windows(2).filter(|w| w[0].u[0] != w[1].u[0]).count();
    assert!(changes > 1000 && changes < s.len(), "{changes} changes");
    assert!(out.summary.max_position_error_m < 3e-3);
}

#[test]
fn a_delay_and_a_coarse_dac_cost_accuracy() {
    // At a 10 ms period, one period of delay (20 ms of lag in all) pushes
    // the paper's PID, tuned without it, towards instability.
    let base = run(&paper(&[("controller.period_s", "0.01")]))
        .summary
        .max_position_error_m;
    let delayed = run(&paper(&[
        ("controller.period_s", "0.01"),
        ("controller.delay", "true"),
    ]))
    .summary
    .max_position_error_m;
    assert!(delayed > 10.0 * base, "delay {delayed} vs {base}");
    let out = run(&paper(&[
        ("controller.period_s", "0.002"),
        ("controller.voltage_resolution_v", "0.5"),
    ]));
    // Every applied voltage is a multiple of the resolution.
    for s in out.trace.samples.iter().skip(1) {
        for u in &s.u {
            assert!(((u / 0.5) - (u / 0.5).round()).abs() < 1e-9, "{u}");
        }
    }
}

#[test]
fn per_cable_gains_apply_to_their_cable() {
    let out = run(&paper(&[("controller.kp", "[75.5, 150.0, 75.5]")]));
    let base = run(&paper(&[]));
    let e = &out.summary.max_theta_error_rad;
    let e0 = &base.summary.max_theta_error_rad;
    assert!(
        e[1] < e0[1],
        "winch 2 with twice the gain: {} vs {}",
        e[1],
        e0[1]
    );
}

fn build_err(sets: &[(&str, &str)]) -> String {
    let mut sc = Scenario::paper();
    for (k, v) in sets {
        if let Err(e) = sc.set(k, v) {
            return e.to_string();
        }
    }
    sc.build().unwrap_err().to_string()
}

#[test]
fn bad_controllers_are_refused_naming_the_key() {
    let e = build_err(&[("controller.kind", "lqr")]);
    assert!(
        e.starts_with("controller.kind cannot be set to `lqr`"),
        "{e}"
    );
    assert!(e.contains("pid-feedforward"), "lists the kinds: {e}");
    assert_eq!(
        build_err(&[("controller.kp", "[1.0, 2.0]")]),
        "controller.kp has 2 values, but the robot has 3 cables: give one value for all cables or one per cable"
    );
    assert_eq!(
        build_err(&[("controller.period_s", "0")]),
        "controller.period_s must be > 0 (omit it for continuous time), got 0"
    );
    assert_eq!(
        build_err(&[("controller.period_s", "-0.001")]),
        "controller.period_s must be > 0 (omit it for continuous time), got -0.001"
    );
    assert_eq!(
        build_err(&[("controller.kd", "[0.9, -1, 0.9]")]),
        "controller.kd must be >= 0, got -1"
    );
}

#[test]
fn the_check_and_the_simulation_agree_where_the_motors_saturate() {
    // 2 m/s in 10 ms ramps: the inverse dynamics needs far more than 12 V
    // in both ramps; the simulated PID sits on its clamp there.
    let sc = paper(&[
        ("trajectory.v_max_m_per_s", "2.0"),
        ("trajectory.ramp_s", "0.01"),
    ]);
    let model = sc.build().unwrap();
    let lim = sc.tension_limits().unwrap();
    let limits = cprrm::tension::TensionLimits::new(
        lim.iter().map(|l| l.0).collect::<Vec<_>>().into(),
        lim.iter().map(|l| l.1).collect::<Vec<_>>().into(),
    )
    .unwrap();
    let report =
        cprrm::check::check_reference(&model, 1e-3, &cprrm::tension::Method::Unique, &limits)
            .unwrap();
    let volt: Vec<_> = report
        .violations
        .iter()
        .filter(|v| v.quantity == cprrm::check::Quantity::Voltage)
        .collect();
    assert!(!volt.is_empty(), "{report}");
    let out = sim::run(&model);
    let s = &out.summary;
    assert!(!s.saturation_intervals.is_empty(), "the run saturates");
    assert!(s.to_string().contains("CLAMPED"), "{s}");
    // The first clamping starts inside the first stretch the check flags.
    let first_sat = s.saturation_intervals[0];
    let first_check = volt[0];
    assert!(
        first_sat.t_start_s >= first_check.t_start_s
            && first_sat.t_start_s <= first_check.t_end_s + 1e-3,
        "simulation clamps at {:?}, the check flags {:?}",
        first_sat,
        first_check
    );
}
