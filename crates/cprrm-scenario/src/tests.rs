use super::*;
use cprrm::actuator::Drive;
use cprrm::dynamics::{CableModel, Carrier, Formulation};
use cprrm::geometry::Geometry;
use cprrm::integrate::{DpOptions, Method};
use cprrm::kinematics::Kinematics;
use cprrm::sim::Sample;
use cprrm::winch::Accounting;
use cprrm::winch::{TwoCylinderWinch, Winch};
use nalgebra::Vector3;
use std::sync::Arc;

const WINCHES: &str = "[[winch]]\n[[winch]]\n[[winch]]\n";

/// `name`, three default winches, then `extra` (which starts on line 5).
fn minimal(extra: &str) -> String {
    format!("name = \"t\"\n{WINCHES}{extra}")
}

fn one_line_message(e: ScenarioError) -> String {
    let m = e.to_string();
    assert!(!m.contains('\n'), "error messages are one line: {m:?}");
    m
}

fn parse_err(text: &str) -> String {
    one_line_message(Scenario::from_toml_str(text).expect_err("parse must fail"))
}

fn build_err(s: &Scenario) -> String {
    match s.build() {
        Ok(_) => panic!("build must fail"),
        Err(e) => one_line_message(e),
    }
}

/// The paper scenario with overrides applied.
fn paper_with(sets: &[(&str, &str)]) -> Scenario {
    let mut s = Scenario::paper();
    for (k, v) in sets {
        s.set(k, v).unwrap_or_else(|e| panic!("set {k}={v}: {e}"));
    }
    s
}

#[test]
fn paper_toml_has_the_values_of_model_md_section_6() {
    let s = Scenario::paper();
    assert_eq!(s.name, "paper-case-study");
    let ws = s.workspace;
    assert_eq!((ws.d_m, ws.s_m, ws.v_m), (0.50, 0.44, 0.50));
    assert_eq!(s.carrier.mass_kg, 0.319);
    assert_eq!(s.carrier.gravity_m_per_s2, 9.81);
    let c = s.controller;
    assert_eq!(
        (c.kp.clone(), c.ki.clone(), c.kd.clone(), c.u_max_v),
        (Gain::One(75.5), Gain::One(10.5), Gain::One(0.9), Some(12.0))
    );
    assert_eq!(s.winch.len(), 3);
    let wound: Vec<_> = s.winch.iter().map(|w| w.initial_wound_m).collect();
    assert_eq!(wound, [Some(0.256180), Some(0.241903), Some(0.241903)]);
    for w in &s.winch {
        assert_eq!(w.kind, WinchKind::TwoCylinder);
        assert_eq!(
            (w.r0_m, w.cable_diameter_m, w.guide_point_m, w.layers),
            (0.0164, 0.0008, [0.0, 0.12], 12)
        );
    }
    let m = s.motor;
    assert_eq!(
        (
            m.resistance_ohm,
            m.torque_constant_nm_per_a,
            m.back_emf_v_s_per_rad
        ),
        (1.55, 0.0191, 0.0191)
    );
    assert_eq!(
        (m.rotor_inertia_kg_m2, m.viscous_friction_nm_s_per_rad),
        (1.3e-6, 2.3e-6)
    );
    assert_eq!(m.rated_voltage_v, 12.0);
    assert_eq!(
        (s.gear.ratio, s.gear.efficiency, s.gear.drum_inertia_kg_m2),
        (1.0, 1.0, 0.0)
    );
    let t = s.trajectory;
    assert_eq!((t.start_m, t.end_m), ([0.1, 0.1, -0.3], [0.4, 0.31, -0.1]));
    assert_eq!((t.v_max_m_per_s, t.ramp_s), (0.083, 1.0));
    assert_eq!(
        (s.model.formulation, s.model.cable),
        (Formulation::Exact, CableKind::Rigid)
    );
    assert_eq!(s.model.elastic.ea_n, 2000.0);
    assert_eq!(
        (s.simulation.duration_s, s.simulation.output_interval_s),
        (6.3, 0.001)
    );
    assert_eq!(s.simulation.method, MethodKind::Dopri5);
}

#[test]
fn paper_builds_the_case_study_model() {
    let model = Scenario::paper()
        .build()
        .expect("the paper scenario builds");
    assert_eq!(
        (model.t_end_s, model.dt_out_s, model.rated_voltage_v),
        (6.3, 1e-3, 12.0)
    );
    assert_eq!(model.p0, Vector3::new(0.1, 0.1, -0.3));
    assert_eq!(model.cable, CableModel::Rigid);
    assert_eq!(model.dynamics.formulation, Formulation::Exact);
    assert_eq!(model.dynamics.carrier, Carrier::default());
    assert_eq!(model.dynamics.drives, [Drive::default(); 3]);
    assert_eq!(
        model.method,
        Method::DormandPrince(DpOptions {
            rtol: 1e-5,
            atol: 1e-7,
            h_max: 0.01,
            max_steps: 1_000_000,
            ..DpOptions::default()
        })
    );
    // 0.4173 m at 0.083 m/s with 1 s ramps: 6.03 s of motion.
    assert!(
        (model.trajectory.duration() - 6.028).abs() < 1e-3,
        "{}",
        model.trajectory.duration()
    );
    // The calibration equals one built by hand from the library defaults.
    let w: Arc<dyn Winch> = Arc::new(TwoCylinderWinch::paper_default());
    let (kin, theta0) = Kinematics::calibrate(
        Geometry::default(),
        vec![w.clone(), w.clone(), w],
        Accounting::Exact,
        &Vector3::new(0.1, 0.1, -0.3),
        &PAPER_INITIAL_WOUND_M,
    )
    .unwrap();
    assert_eq!(model.theta0, theta0);
    assert_eq!(model.dynamics.kin.lengths, kin.lengths);
    // The clamp is the rated 12 V.
    let mut out = cprrm::control::ControlOutput::new(3, model.controller.n_states(3));
    let st = model.dynamics.kin.eval_all(theta0.as_slice()).unwrap();
    let ctx = cprrm::control::ControlContext {
        t: 0.0,
        theta: &[0.0; 3],
        thetadot: &[0.0; 3],
        reference: cprrm::control::ReferencePoint {
            p: Vector3::new(0.1, 0.1, -0.3),
            pdot: Vector3::zeros(),
            pddot: Vector3::zeros(),
            orientation: cprrm::task::OrientationReference::identity(),
            theta: &[1e3; 3],
            thetadot: &[0.0; 3],
            thetaddot: &[0.0; 3],
            states: &st,
            platform_jacobian: None,
        },
        dynamics: &model.dynamics,
        platform: None,
        elastic: None,
    };
    model
        .controller
        .output(&ctx, &vec![0.0; out.dz.len()], &mut out);
    assert_eq!(out.u, vec![12.0; 3]);
    assert_eq!(out.saturated, vec![true; 3]);
}

#[test]
fn paper_round_trips_through_toml() {
    let s = Scenario::paper();
    let text = s.to_toml_string();
    assert_eq!(Scenario::from_toml_str(&text).unwrap(), s, "{text}");
    let changed = paper_with(&[
        ("winch[2].layers", "7"),
        ("model.cable", "elastic"),
        ("controller.kp", "1e-7"),
    ]);
    assert_eq!(
        Scenario::from_toml_str(&changed.to_toml_string()).unwrap(),
        changed
    );
}

#[test]
fn name_and_three_winch_tables_build_with_case_study_defaults() {
    for text in [
        minimal(""),
        "name = \"t\"\n[[winch]]\nkind = \"two-cylinder\"\n[[winch]]\nr0_m = 0.0164\n[[winch]]\nlayers = 12\n".to_string(),
    ] {
        let s = Scenario::from_toml_str(&text).unwrap();
        // The omitted options resolve to the values the file spells out.
        let mut resolved = s.clone();
        resolved.name = "paper-case-study".into();
        resolved.controller.u_max_v = Some(12.0);
        for (w, s0) in resolved.winch.iter_mut().zip(PAPER_INITIAL_WOUND_M) {
            w.initial_wound_m = Some(s0);
        }
        assert_eq!(resolved, Scenario::paper());
        let a = s.build().unwrap();
        let b = Scenario::paper().build().unwrap();
        assert_eq!((a.theta0, a.dynamics.kin.lengths), (b.theta0, b.dynamics.kin.lengths));
        assert_eq!((a.t_end_s, a.dt_out_s, a.method), (b.t_end_s, b.dt_out_s, b.method));
    }
}

#[test]
fn a_built_scenario_runs() {
    let s = paper_with(&[
        ("simulation.duration_s", "0.05"),
        ("simulation.output_interval_s", "0.01"),
    ]);
    let out = cprrm::sim::run(&s.build().unwrap());
    assert!(out.error.is_none(), "{:?}", out.error);
    assert_eq!(out.trace.samples.len(), 6);
}

#[test]
fn every_formulation_cable_method_and_drum_builds() {
    for f in ["exact", "paper-vw", "paper"] {
        for c in ["rigid", "elastic"] {
            for m in ["dopri5", "rk4"] {
                let s = paper_with(&[
                    ("model.formulation", f),
                    ("model.cable", c),
                    ("simulation.method", m),
                ]);
                let built = s.build();
                if f == "paper" && c == "elastic" {
                    assert!(built.is_err());
                } else {
                    let model = built.unwrap_or_else(|e| panic!("{f} {c} {m}: {e}"));
                    assert_eq!(model.dynamics.formulation.as_str(), f);
                    assert_eq!(model.cable.as_str(), c);
                }
            }
        }
    }
    for kind in ["multilayer", "single-layer"] {
        let s = paper_with(&[("winch.kind", kind)]);
        let w = s.winch_models().unwrap();
        assert!(w.iter().all(|w| w.kind() == kind));
        s.build().unwrap_or_else(|e| panic!("{kind}: {e}"));
    }
}

#[test]
fn winch_models_need_only_the_winch_tables() {
    let s = Scenario::from_toml_str(&minimal("")).unwrap();
    let w = s.winch_models().unwrap();
    assert_eq!(w[0].kind(), "two-cylinder");
    assert_eq!(w[2].layers(), 12);
    // Other sections are not consulted.
    let mut bad = s.clone();
    bad.carrier.mass_kg = f64::NAN;
    assert!(bad.winch_models().is_ok());
}

#[test]
fn unknown_key_names_key_and_line() {
    assert_eq!(
        parse_err(&minimal("[carrier]\nmas_kg = 1\n")),
        "<scenario>: 6:1: carrier.mas_kg: unknown field `mas_kg`, expected `mass_kg` or `gravity_m_per_s2`"
    );
    assert_eq!(
        parse_err("name = \"t\"\n[[winch]]\n[[winch]]\nradius_m = 1\n[[winch]]\n"),
        "<scenario>: 4:1: winch[2].radius_m: unknown field `radius_m`, expected one of `kind`, `r0_m`, \
         `cable_diameter_m`, `guide_point_m`, `layers`, `initial_wound_m`"
    );
}

#[test]
fn wrong_type_names_key_and_line() {
    assert_eq!(
        parse_err(&minimal("[controller]\nkp = \"fast\"\n")),
        "<scenario>: 6:6: controller.kp: invalid type: string \"fast\", expected f64 or an array of f64 (one per cable)"
    );
    // Inside a multi-line array, the key is the one above.
    assert_eq!(
        parse_err(&minimal("[trajectory]\nstart_m = [\n  0.1,\n  0.2,\n]\n")),
        "<scenario>: 6:11: trajectory.start_m: invalid length 2, expected an array of length 3"
    );
}

#[test]
fn unknown_names_list_the_allowed_values() {
    assert_eq!(
        parse_err(&minimal("[model]\nformulation = \"literal\"\n")),
        "<scenario>: 6:15: model.formulation: unknown variant `literal`, expected one of `exact`, `paper-vw`, `paper`"
    );
    assert_eq!(
        parse_err(&minimal("[model]\ncable = \"rope\"\n")),
        "<scenario>: 6:9: model.cable: unknown variant `rope`, expected `rigid` or `elastic`"
    );
    assert_eq!(
        parse_err(&minimal("[simulation]\nmethod = \"euler\"\n")),
        "<scenario>: 6:10: simulation.method: unknown variant `euler`, expected `dopri5` or `rk4`"
    );
    assert_eq!(
        parse_err("name = \"t\"\n[[winch]]\nkind = \"drum\"\n[[winch]]\n[[winch]]\n"),
        "<scenario>: 3:8: winch[1].kind: unknown variant `drum`, expected one of `two-cylinder`, `multilayer`, `single-layer`"
    );
}

#[test]
fn missing_required_keys_are_named() {
    assert_eq!(
        parse_err("name = \"t\"\n"),
        "<scenario>: missing field `winch`"
    );
    // `name` is optional, so a winch-only file loads (for `cprrm winch`).
    let sc = Scenario::from_toml_str(WINCHES).unwrap();
    assert_eq!(sc.name, "unnamed");
}

#[test]
fn file_errors_name_the_file() {
    let path =
        std::env::temp_dir().join(format!("cprrm-scenario-test-{}.toml", std::process::id()));
    std::fs::write(&path, minimal("[carrier]\nmass_kg = \"heavy\"\n")).unwrap();
    let err = one_line_message(Scenario::from_file(&path).unwrap_err());
    std::fs::remove_file(&path).unwrap();
    assert_eq!(
        err,
        format!(
            "{}: 6:11: carrier.mass_kg: invalid type: string \"heavy\", expected f64",
            path.display()
        )
    );
    let missing = std::env::temp_dir().join("cprrm-no-such-dir/none.toml");
    let err = one_line_message(Scenario::from_file(&missing).unwrap_err());
    assert!(
        err.starts_with(&format!("cannot read scenario {}: ", missing.display())),
        "{err}"
    );
}

#[test]
fn zero_mass_is_rejected() {
    assert_eq!(
        build_err(&paper_with(&[("carrier.mass_kg", "0")])),
        "carrier.mass_kg must be > 0, got 0"
    );
    assert_eq!(
        build_err(&Scenario::from_toml_str(&minimal("[carrier]\nmass_kg = -0.3\n")).unwrap()),
        "carrier.mass_kg must be > 0, got -0.3"
    );
}

#[test]
fn negative_cable_diameter_names_the_winch() {
    let s = Scenario::from_toml_str(
        "name = \"t\"\n[[winch]]\n[[winch]]\ncable_diameter_m = -0.001\n[[winch]]\n",
    )
    .unwrap();
    assert_eq!(
        build_err(&s),
        "winch[2].cable_diameter_m must be > 0, got -0.001"
    );
    assert_eq!(
        one_line_message(s.winch_models().unwrap_err()),
        "winch[2].cable_diameter_m must be > 0, got -0.001"
    );
    assert_eq!(
        build_err(&paper_with(&[("winch[3].r0_m", "0")])),
        "winch[3].r0_m must be > 0, got 0"
    );
    assert_eq!(
        build_err(&paper_with(&[("winch[1].layers", "0")])),
        "winch[1].layers must be >= 1, got 0"
    );
    assert_eq!(
        build_err(&paper_with(&[("winch[1].layers", "20000")])),
        "winch[1].layers must be between 1 and 10000, got 20000"
    );
}

#[test]
fn non_finite_values_are_rejected() {
    let s = Scenario::from_toml_str(&minimal("[controller]\nkd = nan\n")).unwrap();
    assert_eq!(build_err(&s), "controller.kd must be finite, got nan");
    assert_eq!(
        build_err(&paper_with(&[("controller.kp", "nan")])),
        "controller.kp must be finite, got nan"
    );
    let s = Scenario::from_toml_str(&minimal("[simulation]\nduration_s = inf\n")).unwrap();
    assert_eq!(
        build_err(&s),
        "simulation.duration_s must be finite, got inf"
    );
    assert_eq!(
        build_err(&paper_with(&[("trajectory.end_m", "[0.4, -inf, -0.1]")])),
        "trajectory.end_m must be finite, got [0.4, -inf, -0.1]"
    );
    assert_eq!(
        build_err(&paper_with(&[("winch[2].guide_point_m", "[nan, 0.12]")])),
        "winch[2].guide_point_m must be finite, got [nan, 0.12]"
    );
    assert_eq!(
        build_err(&paper_with(&[("workspace.v_m", "-inf")])),
        "workspace.v_m must be finite, got -inf"
    );
}

#[test]
fn gains_must_be_positive_or_non_negative() {
    assert_eq!(
        build_err(&paper_with(&[("controller.kp", "0")])),
        "controller.kp must be > 0, got 0"
    );
    assert_eq!(
        build_err(&paper_with(&[("controller.ki", "-1")])),
        "controller.ki must be >= 0, got -1"
    );
    // ki = kd = 0 (a P controller) is allowed.
    paper_with(&[("controller.ki", "0"), ("controller.kd", "0")])
        .build()
        .unwrap();
    assert_eq!(
        build_err(&paper_with(&[("gear.efficiency", "1.5")])),
        "gear.efficiency must be in (0, 1], got 1.5"
    );
}

#[test]
fn start_point_outside_the_box_is_rejected() {
    assert_eq!(
        build_err(&paper_with(&[("trajectory.start_m", "[0.1, 0.1, 0.2]")])),
        "trajectory.start_m = [0.1, 0.1, 0.2] m is outside the workspace box \
         0 <= x <= 0.5, 0 <= y <= 0.44, -0.5 <= z < 0 m"
    );
    assert_eq!(
        build_err(&paper_with(&[("trajectory.end_m", "[0.6, 0.31, -0.1]")])),
        "trajectory.end_m = [0.6, 0.31, -0.1] m is outside the workspace box \
         0 <= x <= 0.5, 0 <= y <= 0.44, -0.5 <= z < 0 m"
    );
    assert_eq!(
        build_err(&paper_with(&[("trajectory.end_m", "[0.1, 0.1, -0.3]")])),
        "trajectory.end_m equals trajectory.start_m = [0.1, 0.1, -0.3]; a line needs distinct points"
    );
}

#[test]
fn output_interval_longer_than_the_run_is_rejected() {
    assert_eq!(
        build_err(&paper_with(&[
            ("simulation.duration_s", "1"),
            ("simulation.output_interval_s", "2")
        ])),
        "simulation.output_interval_s must be <= simulation.duration_s = 1 s, got 2"
    );
}

#[test]
fn too_long_a_run_is_refused_with_its_trace_estimate() {
    let size = std::mem::size_of::<Sample>() as u64;
    assert_eq!(Scenario::paper().estimated_trace_bytes(), 6301 * size);
    let s = paper_with(&[("simulation.duration_s", "1e9")]);
    assert_eq!(s.estimated_trace_bytes(), (1_000_000_000_000 + 1) * size);
    let mib = ((1_000_000_000_000u64 + 1) * size) as f64 / (1u64 << 20) as f64;
    assert_eq!(
        build_err(&s),
        format!(
            "simulation.duration_s = 1e9 s at simulation.output_interval_s = 0.001 s needs a trace \
             of about {mib:.0} MiB, more than simulation.max_trace_mib = 2048"
        )
    );
    // Raising the limit is the way out.
    let mut big = paper_with(&[("simulation.duration_s", "100")]);
    assert!(big.build().is_ok(), "a 100 s run fits 2 GiB");
    big.set("simulation.max_trace_mib", "1").unwrap();
    assert!(build_err(&big).contains("more than simulation.max_trace_mib = 1"));
}

#[test]
fn two_winches_are_rejected() {
    let s = Scenario::from_toml_str("name = \"t\"\n[[winch]]\n[[winch]]\n").unwrap();
    let msg = "winch must have exactly 3 [[winch]] tables (winch i drives cable i), got 2";
    assert_eq!(build_err(&s), msg);
    assert_eq!(one_line_message(s.winch_models().unwrap_err()), msg);
}

#[test]
fn guide_point_inside_the_drum_is_rejected() {
    // 12 layers of 0.8 mm on r0 = 16.4 mm: the full drum reaches 26 mm.
    assert_eq!(
        build_err(&paper_with(&[("winch[3].guide_point_m", "[0.0, 0.02]")])),
        "winch[3].guide_point_m is 0.0200 m from the drum axis, inside the full drum \
         (outermost moment arm 0.0260 m); it must be farther out"
    );
}

#[test]
fn initial_wound_length_must_fit_the_drum() {
    let msg = build_err(&paper_with(&[("winch[1].initial_wound_m", "100")]));
    assert!(
        msg.starts_with("winch[1].initial_wound_m must be <= the drum's capacity "),
        "{msg}"
    );
    assert!(msg.ends_with(" m (12 layers), got 100"), "{msg}");
    assert_eq!(
        build_err(&paper_with(&[("winch.initial_wound_m", "0")])),
        "winch[1].initial_wound_m must be > 0, got 0"
    );
}

#[test]
fn unreachable_end_point_is_rejected() {
    // One turn of cable per drum cannot reach the far corner.
    let msg = build_err(&paper_with(&[
        ("winch.layers", "1"),
        ("winch.initial_wound_m", "0.05"),
        ("trajectory.end_m", "[0.45, 0.4, -0.45]"),
    ]));
    // Cable 1 pays out along the line; with 0.05 m wound, winch 1 runs
    // out of cable 16% of the way.
    assert!(
        msg.starts_with(
            "trajectory leaves the drums' reach at [0.1546875, 0.146875, -0.3234375] m \
             (16% along the line): winch 1: "
        ),
        "{msg}"
    );
}

#[test]
fn elastic_cables_with_the_literal_map_are_rejected() {
    assert_eq!(
        build_err(&paper_with(&[("model.cable", "elastic"), ("model.formulation", "paper")])),
        "model.cable = \"elastic\" cannot be combined with model.formulation = \"paper\": the literal \
         eq. (41) map needs rigid cables; use formulation \"exact\" or \"paper-vw\""
    );
}

#[test]
fn set_changes_the_addressed_field() {
    let s = paper_with(&[("controller.kp", "40")]);
    assert_eq!(s.controller.kp, Gain::One(40.0));
    let s = paper_with(&[("winch.r0_m", "0.012")]);
    assert!(s.winch.iter().all(|w| w.r0_m == 0.012));
    let s = paper_with(&[("winch[2].r0_m", "0.012")]);
    let r0: Vec<_> = s.winch.iter().map(|w| w.r0_m).collect();
    assert_eq!(r0, [0.0164, 0.012, 0.0164]);
    let s = paper_with(&[("model.formulation", "paper")]);
    assert_eq!(s.model.formulation, Formulation::Paper);
    let s = paper_with(&[("model.formulation", "\"paper-vw\"")]);
    assert_eq!(s.model.formulation, Formulation::PaperVw);
    let s = paper_with(&[
        ("trajectory.end_m", "[0.3,0.3,-0.2]"),
        ("model.literal_map.cond_max", "1e8"),
    ]);
    assert_eq!(s.trajectory.end_m, [0.3, 0.3, -0.2]);
    assert_eq!(s.model.literal_map.cond_max, 1e8);
    let s = paper_with(&[
        ("controller.u_max_v", "9"),
        ("name", "2024"),
        ("winch[1].guide_point_m", "[0.01, 0.1]"),
    ]);
    assert_eq!((s.controller.u_max_v, s.name.as_str()), (Some(9.0), "2024"));
    assert_eq!(s.winch[0].guide_point_m, [0.01, 0.1]);
}

#[test]
fn set_errors_name_the_key_and_leave_the_scenario_unchanged() {
    let mut s = Scenario::paper();
    let mut err = |k: &str, v: &str| one_line_message(s.set(k, v).unwrap_err());
    assert_eq!(
        err("winch[4].r0_m", "0.012"),
        "winch[4].r0_m addresses winch 4, but winch numbers are 1-based, 1 to 3 (the scenario has 3 winches)"
    );
    assert_eq!(
        err("winch[0].r0_m", "0.012"),
        "winch[0].r0_m addresses winch 0, but winch numbers are 1-based"
    );
    assert_eq!(
        err("controller.kq", "1"),
        "controller.kq is not a scenario key (unknown field `kq`, expected one of `kind`, `kp`, `ki`, `kd`, `u_max_v`, `kp_task_per_s2`, `kd_task_per_s`, `ki_task_per_s3`, `tension_method`, `period_s`, `encoder_counts_per_turn`, `voltage_resolution_v`, `delay`, `angle_noise_rad`, `rate_noise_rad_per_s`, `current_noise_a`, `encoder_offset_rad`, `model`)"
    );
    assert!(err("controler.kp", "1")
        .starts_with("controler.kp is not a scenario key (unknown field `controler`"));
    assert_eq!(
        err("controller.kp", "fast"),
        "controller.kp cannot be set to `fast`: invalid type: string \"fast\", expected f64 or an array of f64 (one per cable)"
    );
    assert_eq!(
        err("model.formulation", "literal"),
        "model.formulation cannot be set to `literal`: unknown variant `literal`, expected one of `exact`, `paper-vw`, `paper`"
    );
    assert_eq!(
        err("controller.kp.x", "1"),
        "controller.kp.x is not a scenario key: `controller.kp` is a value, not a section"
    );
    assert_eq!(
        err("trajectory.start_m[1]", "0.2"),
        "trajectory.start_m[1] is not a valid key: indexing `[n]` is only supported as winch[n] and cable[n]"
    );
    assert_eq!(
        err("winch[2]", "1"),
        "winch[2] names a winch, not a key; use e.g. winch[2].r0_m or winch.r0_m (all winches)"
    );
    assert_eq!(s, Scenario::paper());
}

#[test]
fn set_errors_give_the_actual_number_of_cables_and_winches() {
    // camera4: four [[cable]] tables and one [[winch]] table shared by all.
    let (mut s, _) = Scenario::preset("camera4").unwrap();
    assert_eq!((s.n_cables(), s.winch.len()), (4, 1));
    let before = s.clone();
    let mut err = |k: &str, v: &str| one_line_message(s.set(k, v).unwrap_err());
    assert_eq!(
        err("cable[5].initial_wound_m", "0.3"),
        "cable[5].initial_wound_m addresses cable 5, but cable numbers are 1-based, 1 to 4 (the scenario has 4 cables)"
    );
    assert_eq!(
        err("winch[2].r0_m", "0.012"),
        "winch[2].r0_m addresses winch 2, but winch numbers are 1-based, 1 to 1 (the scenario has 1 winch)"
    );
    assert_eq!(
        err("cable[0].initial_wound_m", "0.3"),
        "cable[0].initial_wound_m addresses cable 0, but cable numbers are 1-based"
    );
    assert_eq!(
        err("cable[3]", "1"),
        "cable[3] names a cable, not a key; use e.g. cable[2].initial_wound_m or cable.initial_wound_m (all cables)"
    );
    assert_eq!(s, before);
    // In range, the same keys set the addressed table.
    s.set("cable[4].initial_wound_m", "0.3").unwrap();
    assert_eq!(s.cable[3].initial_wound_m, Some(0.3));
    assert_eq!(s.cable[0], before.cable[0]);
    assert_eq!(
        Scenario::preset("camera4")
            .unwrap()
            .0
            .build()
            .unwrap()
            .n_cables(),
        4
    );
}
