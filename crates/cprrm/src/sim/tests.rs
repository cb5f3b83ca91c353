use super::*;
use crate::actuator::Drive;
use crate::control::Pid;
use crate::dynamics::{CableModel, Dynamics, DynamicsError, ElasticCable, Formulation};
use crate::dynamics::{Carrier, LiteralMap, PdSource};
use crate::geometry::Geometry;
use crate::integrate::DpOptions;
use crate::integrate::Method;
use crate::kinematics::Kinematics;
use crate::trajectory::StraightLine;
use crate::winch::TwoCylinderWinch;
use crate::winch::{Accounting, Region, Winch};
use nalgebra::Vector3;
use std::sync::Arc;

/// The case study, built by hand (independent of the scenario parser).
pub(crate) fn paper_model(formulation: Formulation, cable: CableModel, method: Method) -> Model {
    let w: Arc<dyn Winch> = Arc::new(TwoCylinderWinch::paper_default());
    let p0 = Vector3::new(0.1, 0.1, -0.3);
    let (kin, theta0) = Kinematics::calibrate(
        Geometry::default(),
        vec![w.clone(), w.clone(), w],
        formulation.accounting(),
        &p0,
        &[0.256180, 0.241903, 0.241903],
    )
    .unwrap();
    let dynamics = Dynamics::new(
        kin,
        Carrier::default(),
        vec![Drive::default(); 3],
        formulation,
        LiteralMap::default(),
    );
    Model {
        controller_dynamics: dynamics.clone(),
        dynamics,
        sensors: crate::noise::Sensors::default(),
        cable,
        rigid_state: RigidState::Auto,
        trajectory: Arc::new(StraightLine::paper()),
        controller: Arc::new(Pid::default()),
        sampling: None,
        p0,
        theta0,
        t_end_s: 6.3,
        dt_out_s: 1e-3,
        method,
        rated_voltage_v: 12.0,
        tracking_limit_m: DEFAULT_TRACKING_LIMIT_M,
        platform: None,
        controller_platform: None,
        start: Start::Rest,
        tension_limits_n: Vec::new(),
        severities: Severities::default(),
        interference: Default::default(),
    }
}

pub(crate) fn dp(rtol: f64) -> Method {
    Method::DormandPrince(DpOptions {
        rtol,
        atol: rtol * 1e-2,
        ..DpOptions::default()
    })
}

/// A run that records no trace.
pub(crate) fn run_untraced(model: &Model) -> RunOutput {
    run_observed(model, None, &mut ())
}

/// A run on a shared reference table, with or without its trace.
fn run_with_reference(model: &Model, record: bool, table: &ReferenceSamples) -> RunOutput {
    if record {
        let mut rec = TraceRecorder::default();
        let mut out = run_observed(model, Some(table), &mut rec);
        assert!(
            out.trace.samples.is_empty(),
            "run_observed returns no trace"
        );
        out.trace = rec.trace;
        out
    } else {
        run_observed(model, Some(table), &mut ())
    }
}

/// A run with its trace and the power balance at every sample.
fn run_with_power(model: &Model) -> (RunOutput, Vec<PowerBalance>) {
    let mut obs = (TraceRecorder::default(), PowerRecorder::default());
    let mut out = run_observed(model, None, &mut obs);
    out.trace = obs.0.trace;
    (out, obs.1.balance)
}

fn with_winches(mut m: Model, w: Arc<dyn Winch>) -> Model {
    let (kin, theta0) = Kinematics::calibrate(
        m.dynamics.kin.geometry.clone(),
        vec![w.clone(), w.clone(), w],
        m.dynamics.formulation.accounting(),
        &m.p0,
        &[0.256180, 0.241903, 0.241903],
    )
    .unwrap();
    m.dynamics = Dynamics::new(
        kin,
        m.dynamics.carrier,
        m.dynamics.drives,
        m.dynamics.formulation,
        m.dynamics.literal,
    );
    m.theta0 = theta0;
    m
}

#[test]
fn case_study_facts() {
    let m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-8));
    let out = run(&m);
    assert!(out.error.is_none(), "{:?}", out.error);
    let s = &out.summary;
    // On the two-cylinder winch every arc change is a region switch, and
    // every reference length has its angle.
    assert_eq!(s.layer_changes, 0);
    assert!(s.reference_gaps.is_empty(), "{:?}", s.reference_gaps);
    assert!(s.regions.iter().all(|tl| tl.layer_changes.is_empty()));
    assert_eq!(out.trace.samples.len(), 6301, "1 ms trace over 6.3 s");
    assert!(
        s.max_abs_voltage_v.iter().all(|u| *u < 12.0),
        "{:?}",
        s.max_abs_voltage_v
    );
    // Winch 1 starts in con on the 0.018 m layer and leaves it ~0.8 s in.
    let w1 = &s.regions[0];
    assert_eq!(w1.initial_region, Region::Con);
    assert!((w1.initial_r_m - 0.018).abs() < 1e-12);
    let first = w1.switches[0];
    assert_eq!(first.region, Region::Smvar);
    assert!(
        (first.t_s - 0.8).abs() < 0.05,
        "leaves con at {}",
        first.t_s
    );
    // Cable 3 would have to push over the first part of the path.
    let iv = s
        .tension_intervals
        .iter()
        .find(|iv| iv.cable == 3)
        .expect("T3 < 0 interval");
    assert!(
        iv.t_start_s < 0.05 && iv.t_end_s > 0.5 && iv.min_tension_n < -0.5,
        "{iv:?}"
    );
    // The region switches in the trace happen where the summary says.
    let k = out
        .trace
        .samples
        .iter()
        .position(|x| x.region[0] == Region::Smvar)
        .unwrap();
    assert!((out.trace.samples[k].t - first.t_s).abs() <= 1e-3 + 1e-12);
}

#[test]
fn rigid_exact_keeps_the_cable_length_bookkeeping() {
    let m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-8));
    let out = run(&m);
    assert!(out.error.is_none());
    assert!(
        out.summary.max_constraint_residual_m < 1e-9,
        "{}",
        out.summary.max_constraint_residual_m
    );
    // Independently of the loop's own check: rho(p) + s + lw = L at every sample.
    let kin = &m.dynamics.kin;
    for x in out.trace.samples.iter().step_by(97) {
        let rho = kin.geometry.rho(&Vector3::from(x.p));
        for i in 0..3 {
            let st = kin.eval(i, x.theta[i]).unwrap();
            let res = rho[i] + st.s + st.lw - kin.lengths[i];
            assert!(
                res.abs() < 1e-9,
                "t = {}: cable {} residual {res}",
                x.t,
                i + 1
            );
        }
    }
}

#[test]
fn power_balance_closes_for_virtual_work_maps() {
    for f in [Formulation::Exact, Formulation::PaperVw] {
        let m = paper_model(f, CableModel::Rigid, dp(1e-8));
        let (out, power) = run_with_power(&m);
        assert!(out.error.is_none());
        assert_eq!(power.len(), out.trace.samples.len());
        let peak = power.iter().map(|p| p.electrical.abs()).fold(0.0, f64::max);
        assert!(peak > 0.1, "precondition: the motors draw power ({peak} W)");
        let worst = power.iter().map(|p| p.residual().abs()).fold(0.0, f64::max);
        assert!(
            worst < 1e-6 * peak,
            "{f:?}: residual {worst} W of peak {peak} W"
        );
    }
}

#[test]
fn literal_map_balances_power_only_with_the_actual_velocity() {
    //! Eq. (41) with `P_d = diag(pdot)` of the actual motion satisfies the
    //! virtual-work identity (34) by construction, so power balances up to
    //! the singularity. With the reference velocity in `P_d` it does not:
    //! the motors then do work that the carrier never receives.
    let balance = |src: PdSource| {
        let mut m = paper_model(Formulation::Paper, CableModel::Rigid, dp(1e-8));
        m.dynamics.literal.pd_source = src;
        m.t_end_s = 4.0;
        let (out, power) = run_with_power(&m);
        assert!(out.error.is_none(), "{src:?}: {:?}", out.error);
        let peak = power.iter().map(|p| p.electrical.abs()).fold(0.0, f64::max);
        let worst = power.iter().map(|p| p.residual().abs()).fold(0.0, f64::max);
        worst / peak
    };
    let actual = balance(PdSource::Actual);
    let reference = balance(PdSource::Reference);
    assert!(actual < 1e-6, "actual P_d: relative residual {actual}");
    assert!(
        reference > 1e-5 && reference > 1e3 * actual,
        "reference P_d: relative residual {reference} (actual {actual})"
    );
}

#[test]
fn a_shared_reference_table_is_used_and_changes_nothing() {
    let mut m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-6));
    m.t_end_s = 2.0;
    let table = ReferenceSamples::new(&m).unwrap();
    assert_eq!(table.len(), 2001, "t = 0 and every 1 ms to 2 s");
    assert!(table.fits(&m));
    let a = run(&m);
    let b = run_with_reference(&m, true, &table);
    assert!(
        a.error.is_none() && b.error.is_none(),
        "{:?} {:?}",
        a.error,
        b.error
    );
    assert_eq!(a.trace.samples.len(), b.trace.samples.len());
    let max_diff = |f: &dyn Fn(&Sample) -> Vec<f64>| {
        a.trace
            .samples
            .iter()
            .zip(&b.trace.samples)
            .flat_map(|(x, y)| {
                let (fx, fy) = (f(x), f(y));
                assert_eq!((fx.len(), fy.len()), (3, 3));
                (0..3).map(move |i| (fx[i] - fy[i]).abs())
            })
            .fold(0.0, f64::max)
    };
    // Same Newton solutions, reached from other warm starts: round-off.
    assert!(max_diff(&|s| s.theta_ref.to_vec()) < 1e-13, "theta_ref");
    assert!(max_diff(&|s| s.omega_ref.to_vec()) < 1e-11, "omega_ref");
    assert!(max_diff(&|s| s.p.to_vec()) < 1e-12, "p");
    assert!(max_diff(&|s| s.u.to_vec()) < 1e-9, "u");
    assert!(max_diff(&|s| s.tension.to_vec()) < 1e-9, "tension");

    // The samples really come from the table: a tampered entry shows.
    let mut tampered = table.clone();
    tampered.points[1000].st[0].theta += 1e-3;
    let c = run_with_reference(&m, true, &tampered);
    let s = &c.trace.samples[1000];
    assert!((s.t - 1.0).abs() < 1e-12);
    let honest = b.trace.samples[1000].theta_ref[0];
    assert!((s.theta_ref[0] - honest - 1e-3).abs() < 1e-12, "{s:?}");

    // Other gains share the robot, path and grid, so the table fits.
    let mut other = m.clone();
    other.controller = Arc::new(Pid::uniform(40.0, 10.5, 0.9, 12.0));
    assert!(table.fits(&other));
    let d = run_with_reference(&other, false, &table);
    assert!(d.error.is_none(), "{:?}", d.error);
    assert!(d.summary.max_position_error_m > a.summary.max_position_error_m);
}

#[test]
fn a_reference_table_of_another_robot_or_grid_is_refused() {
    let m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-6));
    let table = ReferenceSamples::new(&m).unwrap();
    let w: Arc<dyn Winch> =
        Arc::new(TwoCylinderWinch::new(0.015, 0.0008, [0.0, 0.12], 12).unwrap());
    let mut coarse = m.clone();
    coarse.dt_out_s = 2e-3;
    let paper_acc = paper_model(Formulation::PaperVw, CableModel::Rigid, dp(1e-6));
    for other in [with_winches(m.clone(), w), coarse, paper_acc] {
        assert!(!table.fits(&other));
        let out = run_with_reference(&other, false, &table);
        match out.error {
            Some(SimError::Invalid(msg)) => {
                assert!(msg.contains("another robot, path or output grid"), "{msg}")
            }
            e => panic!("expected a refusal, got {e:?}"),
        }
        assert!(!out.summary.completed);
    }
}

#[test]
fn a_reference_table_stops_where_the_path_leaves_the_box() {
    let mut m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-6));
    // Run the line on past its end, out of the box (y > s = 0.44 m).
    m.trajectory = Arc::new(
        StraightLine::new(
            Vector3::new(0.1, 0.1, -0.3),
            Vector3::new(0.1, 1.0, -0.3),
            0.2,
            0.5,
        )
        .unwrap(),
    );
    m.t_end_s = 4.0;
    let table = ReferenceSamples::new(&m).unwrap();
    assert!(table.len() > 100 && table.len() < 4001, "{}", table.len());
    let last = table.points.last().unwrap();
    assert!(last.p.y <= 0.44 && last.p.y > 0.43, "{:?}", last.p);
    // The run reports the box error itself, as without a table.
    let a = run_untraced(&m);
    let b = run_with_reference(&m, false, &table);
    assert_eq!(
        a.error.as_ref().map(|e| e.to_string()),
        b.error.as_ref().map(|e| e.to_string())
    );
    assert!(b.error.is_some());
}

#[test]
fn rk4_is_fourth_order_against_tight_dopri() {
    let mut reference = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-12));
    reference.t_end_s = 1.5;
    reference.dt_out_s = 0.5;
    let end = |m: &Model| {
        let out = run(m);
        assert!(out.error.is_none(), "{:?}", out.error);
        let x = out.trace.samples.last().unwrap();
        assert!((x.t - 1.5).abs() < 1e-12);
        [&x.theta[..], &x.omega[..]].concat()
    };
    let y_ref = end(&reference);
    let err = |h: f64| {
        let mut m = reference.clone();
        m.method = Method::Rk4 { h };
        let y = end(&m);
        y.iter()
            .zip(&y_ref)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let (e1, e2, e3) = (err(4e-3), err(2e-3), err(1e-3));
    let (r1, r2) = (e1 / e2, e2 / e3);
    assert!(
        (12.0..20.0).contains(&r1) && (12.0..20.0).contains(&r2),
        "errors {e1:e} {e2:e} {e3:e}: ratios {r1} {r2}"
    );
}

#[test]
fn a_standard_drum_reports_its_layer_changes() {
    let dc = 0.0008;
    let w: Arc<dyn Winch> =
        Arc::new(crate::winch::MultiLayerDrum::new(0.0164, dc, [0.0, 0.12], 12).unwrap());
    let m = with_winches(
        paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-6)),
        w,
    );
    let out = run(&m);
    assert!(out.error.is_none(), "{:?}", out.error);
    let s = &out.summary;
    assert_eq!(s.region_switches, 0, "one region: con");
    let n: usize = s.regions.iter().map(|tl| tl.layer_changes.len()).sum();
    assert_eq!(s.layer_changes, n);
    assert!(n >= 3, "{n} layer changes");
    for tl in &s.regions {
        for c in &tl.layer_changes {
            // R jumps by one cable diameter, and the trace shows it.
            assert!(((c.r_m - c.r_before_m).abs() - dc).abs() < 1e-12, "{c:?}");
            let k = out.trace.samples.iter().position(|x| x.t > c.t_s).unwrap();
            let r = |x: &Sample| x.r[tl.winch - 1];
            let before = r(&out.trace.samples[k - 1]);
            assert!(
                (before - c.r_before_m).abs() < 1e-12
                    && (r(&out.trace.samples[k]) - c.r_m).abs() < 1e-12
            );
        }
    }
    let text = s.to_string();
    assert!(
        text.contains("layer changes, R jumping by up to 0.0008 m"),
        "{text}"
    );
    // Exact accounting: w + lw steps down by the change of lw only, so
    // every length has an angle.
    assert!(s.reference_gaps.is_empty(), "{:?}", s.reference_gaps);
}

#[test]
fn paper_accounting_on_a_standard_drum_holds_the_reference_in_the_jumps() {
    let dc = 0.0008;
    let w: Arc<dyn Winch> =
        Arc::new(crate::winch::MultiLayerDrum::new(0.0164, dc, [0.0, 0.12], 12).unwrap());
    let m = with_winches(
        paper_model(Formulation::PaperVw, CableModel::Rigid, dp(1e-5)),
        w.clone(),
    );
    let out = run(&m);
    assert!(out.error.is_none(), "{:?}", out.error);
    let s = &out.summary;
    assert!(s.reference_gaps.len() >= 3, "{:?}", s.reference_gaps);
    let junctions: Vec<f64> = (1..w.n_arcs()).map(|j| w.arc_start(j)).collect();
    for g in &s.reference_gaps {
        assert!(
            junctions.iter().any(|j| (j - g.theta_rad).abs() < 1e-12),
            "{g:?}"
        );
        let k = g.winch - 1;
        let inside: Vec<&Sample> = out
            .trace
            .samples
            .iter()
            .filter(|x| x.t >= g.t_start_s && x.t <= g.t_end_s)
            .collect();
        assert!(!inside.is_empty());
        for x in inside {
            assert_eq!(x.theta_ref[k], g.theta_rad, "held at t = {}", x.t);
            assert_eq!(x.omega_ref[k], 0.0, "zero rate at t = {}", x.t);
        }
        // The sample after is outside the jump.
        let after = out.trace.samples.iter().find(|x| x.t > g.t_end_s).unwrap();
        assert!(after.theta_ref[k] != g.theta_rad);
    }
    // A held reference is continuous in time, so the integrator takes an
    // ordinary number of steps (a reference switching between the two
    // sides of the jump took 600 times as many).
    assert!(s.stats.rhs_evals < 30_000, "{}", s.stats.rhs_evals);
    let text = s.to_string();
    assert!(
        text.contains("lies in the jump of w + lw at the layer change"),
        "{text}"
    );
}

#[test]
fn chattering_across_a_jump_stops_the_run_with_the_junction() {
    // Elastic cables turn the jump of w = theta R (standard drum, paper
    // accounting) into a force jump; the winch slides along the junction.
    let w: Arc<dyn Winch> =
        Arc::new(crate::winch::MultiLayerDrum::new(0.0164, 0.0008, [0.0, 0.12], 12).unwrap());
    let cable = CableModel::Elastic(ElasticCable {
        ea_n: 2000.0,
        damping_time_s: 1e-3,
    });
    let m = with_winches(
        paper_model(Formulation::PaperVw, cable, dp(1e-5)),
        w.clone(),
    );
    let out = run_untraced(&m);
    match &out.error {
        Some(SimError::Dynamics(DynamicsError::Chattering {
            winch,
            theta,
            crossings,
            t_start,
            t,
        })) => {
            let junctions: Vec<f64> = (1..w.n_arcs()).map(|j| w.arc_start(j)).collect();
            assert!(junctions.contains(theta), "{theta}");
            assert!((1..=3).contains(winch));
            assert_eq!(*crossings, CHATTER_CROSSINGS);
            assert!(t - t_start <= CHATTER_WINDOW_S, "{t_start} {t}");
        }
        e => panic!("expected chattering, got {e:?}"),
    }
    assert!(!out.summary.completed);
    let msg = out.summary.error.as_deref().unwrap();
    assert!(msg.contains("chatters across the drum junction"), "{msg}");
    // The same drum with exact accounting runs through.
    let m = with_winches(paper_model(Formulation::Exact, cable, dp(1e-5)), w);
    let out = run_untraced(&m);
    assert!(out.error.is_none(), "{:?}", out.error);
}

#[test]
fn single_layer_drum_makes_the_formulations_agree() {
    let w: Arc<dyn Winch> =
        Arc::new(crate::winch::SingleLayerDrum::new(0.018, [0.0, 0.12], 40).unwrap());
    let traces: Vec<Trace> = Formulation::ALL
        .iter()
        .map(|&f| {
            let mut m = with_winches(paper_model(f, CableModel::Rigid, dp(1e-10)), w.clone());
            m.t_end_s = 3.0;
            let out = run(&m);
            assert!(out.error.is_none(), "{f:?}: {:?}", out.error);
            out.trace
        })
        .collect();
    for other in &traces[1..] {
        assert_eq!(other.samples.len(), traces[0].samples.len());
        for (a, b) in traces[0].samples.iter().zip(&other.samples) {
            for i in 0..3 {
                assert!((a.theta[i] - b.theta[i]).abs() < 1e-9, "t = {}", a.t);
                assert!((a.m[i] - b.m[i]).abs() < 1e-9);
                assert!((a.p[i] - b.p[i]).abs() < 1e-9);
            }
        }
    }
}

#[test]
fn elastic_converges_to_rigid_as_ea_grows() {
    // Start at 25 % of the case-study path, where all static tensions are
    // positive, so that neither model has a slack or pushing cable.
    let line = StraightLine::paper();
    let start = line.point_at_fraction(0.25);
    let mut rigid = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-9));
    rigid.trajectory = Arc::new(StraightLine::new(start, line.end(), 0.083, 1.0).unwrap());
    rigid.p0 = start;
    let w: Arc<dyn Winch> = Arc::new(TwoCylinderWinch::paper_default());
    rigid = with_winches(rigid, w);
    rigid.t_end_s = 3.0;
    let r = run(&rigid);
    assert!(r.error.is_none(), "{:?}", r.error);
    assert!(
        r.summary.tension_intervals.is_empty(),
        "precondition: tensions positive throughout"
    );
    let mut errs = Vec::new();
    for ea in [2e3, 2e4, 2e5] {
        let mut m = rigid.clone();
        m.cable = CableModel::Elastic(ElasticCable {
            ea_n: ea,
            damping_time_s: 1e-3,
        });
        let e = run(&m);
        assert!(e.error.is_none(), "EA {ea}: {:?}", e.error);
        assert!(e.summary.tension_intervals.is_empty(), "EA {ea}: no slack");
        let err = r
            .trace
            .samples
            .iter()
            .zip(&e.trace.samples)
            .map(|(a, b)| (Vector3::from(a.p) - Vector3::from(b.p)).norm())
            .fold(0.0, f64::max);
        errs.push(err);
    }
    // Stretch ~ T L / EA: the difference falls about tenfold per decade.
    assert!(
        errs[1] < 0.2 * errs[0] && errs[2] < 0.2 * errs[1],
        "position differences {errs:?}"
    );
}

#[test]
fn paper_formulation_stops_at_the_singularity_with_a_partial_trace() {
    let m = paper_model(Formulation::Paper, CableModel::Rigid, dp(1e-8));
    let out = run(&m);
    let Some(SimError::Dynamics(DynamicsError::SingularTorqueMap { t, cond })) = out.error else {
        panic!("expected the singularity, got {:?}", out.error)
    };
    assert!(
        (t - 4.29).abs() < 0.05 && cond > 100.0,
        "t = {t}, cond = {cond}"
    );
    assert!(
        out.summary.stats.rhs_evals > 1000,
        "work counted up to the stop"
    );
    let s = out.summary.singularity.expect("reported in the summary");
    assert_eq!(s.t_s, t);
    let last = out.trace.samples.last().unwrap();
    assert!(
        last.t > 4.2 && last.t <= t,
        "trace up to the singularity, last {}",
        last.t
    );
    assert!(out
        .trace
        .samples
        .iter()
        .all(|x| x.m.iter().all(|v| v.is_finite())));
}

#[test]
fn driving_out_of_the_box_is_a_clear_error() {
    let mut m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-8));
    // A reference that leaves the box through its top face (z > 0); all
    // cables wind, so the drums hold enough cable.
    m.trajectory = Arc::new(
        StraightLine::new(
            Vector3::new(0.1, 0.1, -0.3),
            Vector3::new(0.2, 0.15, 0.05),
            0.1,
            0.5,
        )
        .unwrap(),
    );
    let out = run(&m);
    let msg = out.error.expect("must fail").to_string();
    assert!(msg.contains("outside the workspace box"), "{msg}");
    assert!(!out.summary.completed);
}

#[test]
fn paying_out_past_the_wound_length_is_a_clear_error() {
    let mut m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-8));
    // Little cable on drum 1; a move away from its hanging point needs more.
    let w: Arc<dyn Winch> = Arc::new(TwoCylinderWinch::paper_default());
    let (kin, theta0) = Kinematics::calibrate(
        m.dynamics.kin.geometry.clone(),
        vec![w.clone(), w.clone(), w],
        Accounting::Exact,
        &m.p0,
        &[0.02, 0.241903, 0.241903],
    )
    .unwrap();
    m.dynamics = Dynamics::new(
        kin,
        m.dynamics.carrier,
        m.dynamics.drives,
        m.dynamics.formulation,
        m.dynamics.literal,
    );
    m.theta0 = theta0;
    let out = run(&m);
    let msg = out.error.expect("must fail").to_string();
    assert!(msg.contains("winch 1") && msg.contains("unwound"), "{msg}");
}
