//! Issue 18: every finding has a kind and a severity from `[verdict]`; the
//! tension limits, the RMS current and the speed rating are judged; the
//! controller has a model of its own and sensors with seeded noise.

use cprrm::sim::{run, run_observed, FindingKind, Severity, Summary, Trace, Verdict};
use cprrm_scenario::Scenario;

fn with(mut sc: Scenario, sets: &[(&str, &str)]) -> Scenario {
    for (k, v) in sets {
        sc.set(k, v)
            .unwrap_or_else(|e| panic!("--set {k}={v}: {e}"));
    }
    sc
}

fn summary(sc: &Scenario) -> Summary {
    run_observed(&sc.build().unwrap(), None, &mut ()).summary
}

fn camera4() -> Scenario {
    Scenario::preset("camera4").unwrap().0
}

fn kinds(s: &Summary) -> Vec<FindingKind> {
    s.findings.iter().map(|f| f.kind).collect()
}

#[test]
fn tension_limits_are_judged_per_cable_with_the_limit_named() {
    //! The reproducer: `Summary::judge` looked only at the sign of
    //! the tension, so a 4-cable rig at 1.06-13.67 N under 3-10 N limits
    //! was `ok`.
    // Started in equilibrium, camera4 has no tensions within 3-10 N at its
    // start and stops at t = 0 saying so (the last assertion); from rest
    // (the reproducer's start) it runs and crosses the limits.
    let sc = with(
        camera4(),
        &[
            ("tension.min_n", "3"),
            ("tension.max_n", "10"),
            ("simulation.start", "rest"),
        ],
    );
    let s = summary(&sc);
    let at_rest = with(
        camera4(),
        &[("tension.min_n", "3"), ("tension.max_n", "10")],
    );
    let e = summary(&at_rest);
    assert_eq!(e.verdict, Verdict::Failed);
    assert!(
        e.verdict_reasons[0].contains("within the tension limits 3.0000..10.0000 N"),
        "{:?}",
        e.verdict_reasons
    );
    let low: Vec<_> = s
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::TensionBelowMin)
        .collect();
    let high: Vec<_> = s
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::TensionAboveMax)
        .collect();
    assert!(
        !low.is_empty() || !high.is_empty(),
        "{:?}",
        s.verdict_reasons
    );
    for f in low.iter().chain(&high) {
        assert_eq!(f.severity, Severity::Warn);
        assert_eq!(f.cables.len(), 1);
        let c = f.cables[0];
        assert!(!f.intervals.is_empty() && f.intervals.iter().all(|iv| iv.cable == c));
        let worst = f.worst.unwrap();
        // The worst value is the extreme of that cable's trace.
        if f.kind == FindingKind::TensionBelowMin {
            assert!(worst < 3.0 && worst == s.min_tension_n[c - 1], "{f:?}");
            assert_eq!(f.limit, Some(3.0));
            assert!(f.reason.contains(&format!("cable {c}")) && f.reason.contains("3 N minimum"));
        } else {
            assert!(worst > 10.0 && worst == s.max_tension_n[c - 1], "{f:?}");
            assert_eq!(f.limit, Some(10.0));
            assert!(f.reason.contains(&format!("cable {c}")) && f.reason.contains("10 N maximum"));
        }
    }
    assert_ne!(s.verdict, Verdict::Ok);
    assert!(s
        .verdict_reasons
        .iter()
        .any(|r| r.starts_with("warn: cable ") && r.contains("(tension.m")));
    // camera4 started at rest with zero voltage: at t = 0 its tensions are
    // below the preset's 0.1 N minimum, a finding of one instant. Started
    // in equilibrium (its default), or within 0.01-20 N, it has none.
    let s = summary(&with(camera4(), &[("simulation.start", "rest")]));
    let start: Vec<_> = s
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::TensionBelowMin)
        .collect();
    assert_eq!(start.len(), 4, "{:?}", s.verdict_reasons);
    assert!(start.iter().all(|f| f.intervals[0].t_start_s == 0.0));
    for s in [
        summary(&camera4()),
        summary(&with(
            camera4(),
            &[("tension.min_n", "0.01"), ("simulation.start", "rest")],
        )),
    ] {
        assert!(
            !kinds(&s).contains(&FindingKind::TensionBelowMin)
                && !kinds(&s).contains(&FindingKind::TensionAboveMax),
            "{:?}",
            s.verdict_reasons
        );
    }
}

#[test]
fn a_five_metre_per_second_run_fails() {
    let s = summary(&with(
        Scenario::paper(),
        &[
            ("trajectory.v_max_m_per_s", "5"),
            ("trajectory.ramp_s", "0.05"),
        ],
    ));
    assert_eq!(s.verdict, Verdict::Failed, "{:?}", s.verdict_reasons);
    let f = s
        .findings
        .iter()
        .find(|f| f.kind == FindingKind::TrackingLost)
        .expect("tracking lost");
    assert_eq!(f.severity, Severity::Fail);
    assert!(f.worst.unwrap() > f.limit.unwrap());
    assert!(!f.intervals.is_empty());
    assert!(s.to_string().contains("verdict: FAILED"));
}

#[test]
fn verdict_severities_change_the_verdict_and_strict_fails_everything() {
    // The paper case: one finding, cable 3 pushing, a warning.
    let base = Scenario::paper();
    let s = summary(&base);
    assert_eq!(s.verdict, Verdict::Warnings);
    assert_eq!(kinds(&s), vec![FindingKind::TensionBelowMin]);
    let s = summary(&with(
        base.clone(),
        &[("verdict.tension_below_min", "ignore")],
    ));
    assert_eq!(s.verdict, Verdict::Ok);
    assert!(s.verdict_reasons.is_empty());
    assert_eq!(s.findings[0].severity, Severity::Ignore, "still listed");
    assert!(s.to_string().contains("(1 finding ignored by [verdict])"));
    let s = summary(&with(
        base.clone(),
        &[("verdict.tension_below_min", "fail")],
    ));
    assert_eq!(s.verdict, Verdict::Failed);
    let s = summary(&with(base.clone(), &[("verdict.strict", "true")]));
    assert_eq!(s.verdict, Verdict::Failed);
    assert!(s.verdict_reasons[0].starts_with("fail: cable 3"));
}

#[test]
fn a_bad_verdict_kind_or_severity_is_a_one_line_error_naming_the_key() {
    let mut sc = Scenario::paper();
    let e = sc
        .set("verdict.tracking_lost", "fatal")
        .unwrap_err()
        .to_string();
    assert!(!e.contains('\n'), "{e}");
    assert!(e.starts_with("verdict.tracking_lost"), "{e}");
    assert!(e.contains("fatal") && e.contains("ignore"), "{e}");
    let e = sc
        .set("verdict.tracking_lots", "warn")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("verdict.tracking_lots is not a scenario key"),
        "{e}"
    );
    let text = format!(
        "{}\n[verdict]\npeak_current = \"loud\"\n",
        Scenario::paper().to_toml_string()
    );
    let e = Scenario::from_toml_str(&text).unwrap_err().to_string();
    assert!(!e.contains('\n'), "{e}");
    assert!(e.contains("verdict.peak_current"), "{e}");
}

#[test]
fn rms_current_and_speed_are_judged_against_their_ratings() {
    let base = Scenario::paper();
    let s = summary(&base);
    // RMS below the peak, and the paper's motors within 600 rad/s.
    for m in 0..3 {
        assert!(s.rms_current_a[m] > 0.0 && s.rms_current_a[m] < s.max_abs_current_a[m]);
        assert!(s.max_motor_speed_rad_per_s[m] > 0.0);
    }
    assert_eq!(
        s.rated_continuous_current_a,
        vec![5.0; 3],
        "defaults to the peak rating"
    );
    // A thermal rating below the run's RMS current of motor 1.
    let limit = 0.5 * s.rms_current_a[0];
    let s2 = summary(&with(
        base.clone(),
        &[("motor.rated_continuous_current_a", &limit.to_string())],
    ));
    let f = s2
        .findings
        .iter()
        .find(|f| f.kind == FindingKind::RmsCurrent && f.cables == vec![1])
        .expect("motor 1 over its continuous rating");
    assert_eq!(f.worst, Some(s.rms_current_a[0]));
    assert!(f.reason.contains("motor.rated_continuous_current_a"));
    // A speed rating below the run's peak speed of motor 2.
    let w = 0.5 * s.max_motor_speed_rad_per_s[1];
    let s3 = summary(&with(
        base,
        &[("motor.rated_speed_rad_per_s", &w.to_string())],
    ));
    let f = s3
        .findings
        .iter()
        .find(|f| f.kind == FindingKind::Speed && f.cables == vec![2])
        .expect("motor 2 over its speed rating");
    assert!(!f.intervals.is_empty());
    assert!(f.reason.contains("motor.rated_speed_rad_per_s"));
    let e = with(
        Scenario::paper(),
        &[("motor.rated_continuous_current_a", "-1")],
    )
    .build()
    .unwrap_err()
    .to_string();
    assert_eq!(e, "motor.rated_continuous_current_a must be > 0, got -1");
}

fn trace_bits(t: &Trace) -> Vec<u64> {
    t.columns()
        .iter()
        .flat_map(|c| match &c.values {
            cprrm::sim::ColumnValues::Numbers(v) => v.iter().map(|x| x.to_bits()).collect(),
            cprrm::sim::ColumnValues::Names(_) => Vec::new(),
        })
        .collect()
}

/// camera4 at 1 kHz with noisy sensors, for 1.5 s.
fn noisy(seed: &str) -> Scenario {
    with(
        camera4(),
        &[
            ("controller.period_s", "0.001"),
            ("controller.rate_noise_rad_per_s", "0.01"),
            ("controller.angle_noise_rad", "1e-4"),
            ("simulation.duration_s", "1.5"),
            ("simulation.seed", seed),
        ],
    )
}

#[test]
fn the_same_seed_gives_the_same_trace_at_any_thread_count_and_another_seed_does_not() {
    let model = noisy("7").build().unwrap();
    let at = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        // Four runs at once on the pool: the draws cannot depend on the
        // order in which the threads run.
        let traces: Vec<Vec<u64>> = pool.install(|| {
            use rayon::prelude::*;
            (0..4)
                .into_par_iter()
                .map(|_| trace_bits(&run(&model).trace))
                .collect()
        });
        traces
    };
    let one = at(1);
    let four = at(4);
    assert!(one.iter().chain(&four).all(|t| *t == one[0]));
    let other = trace_bits(&run(&noisy("8").build().unwrap()).trace);
    assert_ne!(other, one[0], "another seed, another trace");
    let quiet = with(
        noisy("7"),
        &[
            ("controller.rate_noise_rad_per_s", "0"),
            ("controller.angle_noise_rad", "0"),
        ],
    );
    assert_ne!(
        trace_bits(&run(&quiet.build().unwrap()).trace),
        one[0],
        "the noise acts"
    );
}

#[test]
fn noise_without_a_control_period_is_refused_naming_both_keys() {
    for key in [
        "controller.angle_noise_rad",
        "controller.rate_noise_rad_per_s",
        "controller.encoder_offset_rad",
    ] {
        let e = with(Scenario::paper(), &[(key, "0.01")])
            .build()
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(key) && e.contains("needs controller.period_s"),
            "{e}"
        );
        assert!(!e.contains('\n'));
    }
    let e = with(
        Scenario::paper(),
        &[
            ("controller.period_s", "0.001"),
            ("controller.angle_noise_rad", "-1"),
        ],
    )
    .build()
    .unwrap_err()
    .to_string();
    assert_eq!(e, "controller.angle_noise_rad must be >= 0, got -1");
    let e = with(
        Scenario::paper(),
        &[
            ("controller.period_s", "0.001"),
            ("controller.current_noise_a", "0.1"),
        ],
    )
    .build()
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("controller.current_noise_a = 0.1 A: no built-in controller reads"),
        "{e}"
    );
}

#[test]
fn an_encoder_offset_shifts_the_pid_s_hold_point() {
    // A constant offset on every angle: the PID holds the measured angle at
    // theta_ref, so the true angle settles about `offset` away from it.
    let base = with(
        Scenario::paper(),
        &[
            ("controller.period_s", "0.001"),
            ("simulation.duration_s", "6.3"),
        ],
    );
    let clean = summary(&base);
    let shifted = summary(&with(base, &[("controller.encoder_offset_rad", "0.01")]));
    let e0 = clean
        .max_theta_error_rad
        .iter()
        .copied()
        .fold(0.0, f64::max);
    let e1 = shifted
        .max_theta_error_rad
        .iter()
        .copied()
        .fold(0.0, f64::max);
    assert!(e1 > e0 + 0.005, "{e0} -> {e1}");
}

#[test]
fn the_controller_s_model_is_the_plant_unless_overridden() {
    //! `ControlContext::dynamics` was the plant's own.
    let ff = with(Scenario::paper(), &[("controller.kind", "pid-feedforward")]);
    let model = ff.build().unwrap();
    assert_eq!(
        model.controller_dynamics.carrier, model.dynamics.carrier,
        "no overrides: the same"
    );
    let exact = summary(&ff);
    let wrong = with(ff.clone(), &[("controller.model.carrier.mass_kg", "0.35")]);
    let m = wrong.build().unwrap();
    assert_eq!(m.controller_dynamics.carrier.mass_kg, 0.35);
    assert_eq!(m.dynamics.carrier.mass_kg, 0.319, "the plant keeps its own");
    let off = summary(&wrong);
    // The feedforward's mass error shows in the tracking.
    assert!(
        off.max_position_error_m > 2.0 * exact.max_position_error_m,
        "{} vs {}",
        off.max_position_error_m,
        exact.max_position_error_m
    );
    // Motor and drum overrides reach the controller's model too.
    let m = with(
        ff.clone(),
        &[
            ("controller.model.motor.resistance_ohm", "1.6275"),
            ("controller.model.drum_radius_scale", "1.02"),
        ],
    )
    .build()
    .unwrap();
    assert_eq!(m.controller_dynamics.drives[0].motor.resistance_ohm, 1.6275);
    assert_eq!(m.dynamics.drives[0].motor.resistance_ohm, 1.55);
    let r = |d: &cprrm::dynamics::Dynamics| d.kin.winches[0].eval(0.0).unwrap().r;
    assert!((r(&m.controller_dynamics) / r(&m.dynamics) - 1.02).abs() < 1e-9);
    // A bad override names its controller.model key.
    let e = with(ff.clone(), &[("controller.model.carrier.mass_kg", "-1")])
        .build()
        .unwrap_err()
        .to_string();
    assert_eq!(e, "controller.model.carrier.mass_kg must be > 0, got -1");
    let e = with(ff, &[("controller.model.drum_radius_scale", "[1, 1]")])
        .build()
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("controller.model.drum_radius_scale has 2 values"),
        "{e}"
    );
}

#[test]
fn holding_the_controller_s_model_leaves_it_at_the_base_while_the_plant_varies() {
    let mut sc = with(camera4(), &[("controller.kind", "pid-feedforward")]);
    assert!(sc.hold_controller_model("carrier.mass_kg").unwrap());
    assert!(sc.hold_controller_model("winch.r0_m").unwrap());
    assert!(sc.hold_controller_model("motor.resistance_ohm").unwrap());
    assert!(
        !sc.hold_controller_model("controller.kp").unwrap(),
        "not a plant key"
    );
    assert!(!sc.hold_controller_model("trajectory.ramp_s").unwrap());
    let base = sc.build().unwrap();
    let sc = with(
        sc,
        &[
            ("carrier.mass_kg", "0.6"),
            ("winch.r0_m", "0.017"),
            ("motor.resistance_ohm", "1.7"),
        ],
    );
    let m = sc.build().unwrap();
    assert_eq!(m.dynamics.carrier.mass_kg, 0.6);
    assert_eq!(m.controller_dynamics.carrier, base.dynamics.carrier);
    assert_eq!(m.dynamics.drives[0].motor.resistance_ohm, 1.7);
    assert_eq!(
        m.controller_dynamics.drives[0].motor.resistance_ohm,
        base.dynamics.drives[0].motor.resistance_ohm
    );
    let r = |d: &cprrm::dynamics::Dynamics| d.kin.winches[0].eval(0.0).unwrap().r;
    assert_eq!(r(&m.controller_dynamics), r(&base.dynamics));
    assert_ne!(r(&m.dynamics), r(&base.dynamics));
}

/// `ipanema1` (8 cables) with the attachments of cables 1 and 2 swapped,
/// so that the two cross: cable 1 runs from its anchor A1 = (-2, 1.5, 2) m
/// to the platform point b1 = (0.06, 0.06, 0) m, cable 2 from
/// A2 = (2, 1.5, 2) m to b2 = (-0.06, 0.06, 0) m. Derived by hand: both
/// anchors are at z = 2 and both attachments at the platform's height, so
/// at the same fraction s of their lengths the cables are at the same
/// height; with the platform at any position P and turned by R = Rz(c)
/// they meet iff `(1 - s)(A1 - A2) = s R (b2 - b1)`, i.e. iff
/// `(-4, 0, 0)` and `(-0.12 cos c, -0.12 sin c, 0)` are parallel: at c = 0
/// (for every P), at s = 4 / 4.12, inside both cables. For c != 0 they
/// are skew, on the side of the crossing given by the sign of c. The path
/// runs from (0, 0, 1) to (0.1, 0, 1) m while the platform turns about z
/// from `c0` to `c1` [rad].
fn crossed_ipanema(c0: f64, c1: f64) -> Scenario {
    with(
        Scenario::preset("ipanema1").unwrap().0,
        &[
            ("cable[1].attachment_m", "[0.06, 0.06, 0.0]"),
            ("cable[2].attachment_m", "[-0.06, 0.06, 0.0]"),
            ("trajectory.start_m", "[0.0, 0.0, 1.0]"),
            ("trajectory.end_m", "[0.1, 0.0, 1.0]"),
            ("platform.orientation_rad", &format!("[0.0, 0.0, {c0}]")),
            ("platform.orientation_end_rad", &format!("[0.0, 0.0, {c1}]")),
            ("simulation.duration_s", "2.5"),
            ("simulation.output_interval_s", "0.01"),
        ],
    )
}

#[test]
fn crossed_cables_touch_along_the_simulated_path_with_the_pair_named() {
    // Through x = 0: cables 1 and 2 pass through each other there.
    let sc = crossed_ipanema(-0.05, 0.05);
    let out = run(&sc.build().unwrap());
    let s = &out.summary;
    assert!(s.completed, "{:?}", s.error);
    let contact: Vec<_> = s
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::CableCableContact)
        .collect();
    assert_eq!(contact.len(), 1, "{:?}", s.findings);
    let f = contact[0];
    assert_eq!(f.cables, vec![1, 2]);
    assert_eq!(f.severity, Severity::Fail);
    assert_eq!(s.verdict, Verdict::Failed);
    assert!(f.reason.starts_with("cables 1 and 2 touch"), "{}", f.reason);
    assert!(
        s.verdict_reasons
            .iter()
            .any(|r| r.starts_with("fail: cables 1 and 2 touch")),
        "{:?}",
        s.verdict_reasons
    );
    assert_eq!(f.worst, Some(0.0));
    // The contact is where the simulated platform's angle c passes 0:
    // between the two output samples around it (the summary's points are
    // the samples and the step ends between them).
    let samples = &out.trace.samples;
    let c = |k: usize| samples[k].orientation.as_ref().unwrap().angles[2];
    let k = (0..samples.len()).position(|k| c(k) >= 0.0).unwrap();
    assert!(k > 0 && c(k - 1) < 0.0);
    let t_contact = s.interference.contacts[0].t_start_s;
    assert!(
        t_contact >= samples[k - 1].t && t_contact <= samples[k].t,
        "contact at {t_contact}, c = 0 between {} and {}",
        samples[k - 1].t,
        samples[k].t
    );
    assert_eq!(s.interference.contacts.len(), 1);
    assert!(s.interference.points >= samples.len());
    let text = s.to_string();
    assert!(text.contains("FAIL: cables 1 and 2 in contact"), "{text}");

    // [verdict] makes it a warning.
    let warn = with(sc, &[("verdict.cable_cable_contact", "warn")]);
    let w = run_observed(&warn.build().unwrap(), None, &mut ()).summary;
    let f = w
        .findings
        .iter()
        .find(|f| f.kind == FindingKind::CableCableContact)
        .unwrap();
    assert_eq!(f.severity, Severity::Warn);
    assert_ne!(w.verdict, Verdict::Failed, "{:?}", w.verdict_reasons);
}

#[test]
fn crossed_cables_on_a_path_that_stays_on_one_side_clear() {
    // c >= 0.02 rad all along: cables 1 and 2 never meet; their smallest
    // clearance is measured, and no contact is found.
    let sc = crossed_ipanema(0.02, 0.08);
    let s = run_observed(&sc.build().unwrap(), None, &mut ()).summary;
    assert!(s.completed, "{:?}", s.error);
    assert!(
        !s.findings.iter().any(|f| matches!(
            f.kind,
            FindingKind::CableCableContact
                | FindingKind::CablePlatformContact
                | FindingKind::CableObstacleContact
        )),
        "{:?}",
        s.findings
    );
    assert!(s.interference.contacts.is_empty());
    let m = s.interference.min_clearance.as_ref().unwrap();
    assert!(m.distance_m > 1e-3, "{m:?}");
    // Starting nearer c = 0, the clearance is smaller, between the same
    // pair.
    let nearer = crossed_ipanema(0.005, 0.08);
    let n = run_observed(&nearer.build().unwrap(), None, &mut ()).summary;
    let mn = n.interference.min_clearance.as_ref().unwrap();
    assert!(
        n.interference.contacts.is_empty(),
        "{:?}",
        n.interference.contacts
    );
    assert_eq!(
        mn.pair,
        cprrm::interference::Pair::CableCable { a: 1, b: 2 }
    );
    assert!(mn.distance_m < m.distance_m, "{mn:?} vs {m:?}");
}
