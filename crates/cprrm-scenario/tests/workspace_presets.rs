//! Tests of `cprrm::workspace` on the presets and the paper case (moved out of
//! the physics crate, which has no scenarios).

use cprrm::dynamics::Formulation;
use cprrm::geometry::CableVector;
use cprrm::sim::Model;
use cprrm::tension::{Method, Objective, TensionError, TensionLimits};
use cprrm::workspace::*;
use cprrm_scenario::Scenario;
use nalgebra::Vector3;

/// The paper case study (rigid cables) with `formulation`.
fn model(formulation: Formulation) -> Model {
    let mut sc = Scenario::paper();
    sc.model.formulation = formulation;
    sc.build().unwrap()
}

fn start() -> Vector3<f64> {
    Vector3::new(0.1, 0.1, -0.3)
}

#[test]
fn start_point_needs_cable_3_to_push_until_16_5_percent() {
    let m = model(Formulation::Exact);
    let r = evaluate(&m, &start()).unwrap();
    let expect = [1.6145, 1.6279, -0.6690];
    let st = m
        .dynamics
        .kin
        .geometry
        .static_tensions(&start(), 0.319, 9.81)
        .unwrap();
    for (i, e) in expect.iter().enumerate() {
        assert!(
            (r.tensions[i] - e).abs() < 5e-5,
            "T{} = {}",
            i + 1,
            r.tensions[i]
        );
        assert!((r.tensions[i] - st.t[i]).abs() < 1e-12);
    }
    assert!(!r.feasible);
    assert_eq!(r.min_tension_n, r.tensions[2]);

    let rep = path_feasibility(&m, 301, false, &FeasibilitySpec::positive(3)).unwrap();
    assert!(!rep.dynamic);
    assert_eq!(rep.infeasible.len(), 1, "{:#?}", rep.infeasible);
    let s = &rep.infeasible[0];
    assert_eq!((s.f_start, s.t_start_s), (0.0, 0.0));
    assert_eq!(s.cables, vec![3]);
    assert!((0.160..0.170).contains(&s.f_end), "f_end = {}", s.f_end);
    assert!((s.min_tension_n - expect[2]).abs() < 5e-5);
    // At the located end the tension of cable 3 crosses zero.
    let at_end = traj_tensions(&m, s.t_end_s, false);
    assert!(at_end[2].abs() < 1e-6, "T3 = {} at the end", at_end[2]);
    assert!(at_end[0] > 0.0 && at_end[1] > 0.0);
    assert!(traj_tensions(&m, s.t_end_s - 1e-8, false)[2] < 0.0);
    assert!(traj_tensions(&m, s.t_end_s + 1e-8, false)[2] > 0.0);
    // The fraction is the distance travelled over the length.
    let p_end = m.trajectory.eval(s.t_end_s).p;
    let f = (p_end - start()).norm() / rep.length_m;
    assert!((s.f_end - f).abs() < 1e-12);
    // The end of the path is feasible, the start is not.
    assert!(!rep.samples[0].feasible && rep.samples.last().unwrap().feasible);
    assert_eq!(rep.samples.last().unwrap().f, 1.0);
}

fn traj_tensions(m: &Model, t: f64, dynamic: bool) -> CableVector {
    let d = path_distribution(
        m,
        &m.trajectory.eval(t),
        dynamic,
        &FeasibilitySpec::positive(3),
    )
    .unwrap();
    CableVector::from_column_slice(d.tensions.as_slice())
}

/// The feasible region is a wedge around the mid-plane `y = s/2`, with
/// its apex at the wall `x = 0` and widening towards `x = d`; cable 3
/// would push below it (`y < s/2`), cable 2 above it.
#[test]
fn feasible_region_is_a_wedge_about_y_half_s() {
    let m = model(Formulation::Exact);
    let mid = evaluate(&m, &Vector3::new(0.25, 0.22, -0.2)).unwrap();
    assert!(mid.feasible && mid.holdable, "{mid:?}");
    let below = evaluate(&m, &start()).unwrap();
    assert!(below.tensions[2] < 0.0 && below.tensions[1] > 0.0);
    let above = evaluate(&m, &Vector3::new(0.1, 0.34, -0.3)).unwrap();
    assert!(above.tensions[1] < 0.0 && above.tensions[2] > 0.0);

    let w = map(
        &m,
        &GridSpec {
            nx: 21,
            ny: 21,
            nz: 10,
        },
    )
    .unwrap();
    let iz = w.nearest(Axis::Z, -0.2);
    assert!((w.zs[iz] + 0.2).abs() <= 0.025 + 1e-12);
    let s = w.slice(Axis::Z, iz, Field::MinTension);
    let t = |ix: usize, iy: usize| s.values[iy][ix].unwrap();
    let ny = w.spec.ny;
    let centre = ny / 2;
    assert!(
        (w.ys[centre] - 0.22).abs() < 1e-12,
        "precondition: a row on y = s/2"
    );
    let mut prev_width = 0;
    for ix in 0..w.spec.nx {
        // Mirror symmetry y -> s - y (cables 2 and 3 swap).
        for iy in 0..ny {
            assert!((t(ix, iy) - t(ix, ny - 1 - iy)).abs() < 1e-9);
        }
        let feasible: Vec<usize> = (0..ny).filter(|&iy| t(ix, iy) > 0.0).collect();
        assert!(
            feasible.contains(&centre),
            "x = {}: y = s/2 infeasible",
            w.xs[ix]
        );
        let width = feasible.len();
        assert_eq!(
            feasible.last().unwrap() - feasible[0] + 1,
            width,
            "one interval in y"
        );
        assert!(width >= prev_width, "the wedge widens with x");
        prev_width = width;
    }
    assert!(t(0, 0) < 0.0 && t(0, ny - 1) < 0.0, "apex at x = 0");
    assert!(t(5, 0) < 0.0 && t(5, ny - 1) < 0.0);
    assert_eq!(prev_width, ny, "near x = d the whole width is feasible");
}

#[test]
fn grid_indices_and_fractions() {
    let m = model(Formulation::Exact);
    let spec = GridSpec {
        nx: 5,
        ny: 7,
        nz: 9,
    };
    let w = map(&m, &spec).unwrap();
    assert_eq!(w.points.len(), 5 * 7 * 9);
    assert_eq!((w.xs.len(), w.ys.len(), w.zs.len()), (5, 7, 9));
    let [d, s, v] = w.geometry.cprrm_box().expect("the paper's frame");
    // Cell centres: half a cell from every face and from z = 0.
    assert!((w.xs[0] - d / 10.0).abs() < 1e-15 && (w.xs[4] - 0.9 * d).abs() < 1e-15);
    assert!((w.ys[0] - s / 14.0).abs() < 1e-15);
    assert!((w.zs[0] + v * (1.0 - 1.0 / 18.0)).abs() < 1e-15);
    assert!((w.zs[8] + v / 18.0).abs() < 1e-15);
    for iz in 0..9 {
        for iy in 0..7 {
            for ix in 0..5 {
                let r = w.at(ix, iy, iz);
                assert_eq!(r.p, [w.xs[ix], w.ys[iy], w.zs[iz]]);
                assert_eq!(*r, evaluate(&m, &Vector3::from(r.p)).unwrap());
            }
        }
    }
    let n_feasible = w.points.iter().filter(|r| r.feasible).count();
    assert_eq!(w.feasible_fraction, n_feasible as f64 / 315.0);
    assert!(w.feasible_fraction > 0.0 && w.feasible_fraction < 1.0);
    assert!(w.holdable_fraction <= w.feasible_fraction);
    let s = w.slice(Axis::Y, 2, Field::Tension(2));
    assert_eq!((s.us.len(), s.vs.len()), (5, 9));
    assert_eq!(s.values[8][3], Some(w.at(3, 2, 8).tensions[2]));
    let s = w.slice(Axis::X, 4, Field::VoltageMargin);
    assert_eq!(s.values[6][1], w.at(4, 1, 6).voltage_margin_v);
    assert_eq!(w.slice_z(3)[5][1], w.at(1, 5, 3).min_tension_n);
    assert_eq!(w.slice_y(6)[2][4], w.at(4, 6, 2).min_tension_n);
    assert_eq!(w.nearest(Axis::X, 10.0), 4);
}

#[test]
fn hold_voltage_is_s_v_r_t_for_exact_accounting() {
    let m = model(Formulation::Exact);
    let r = evaluate(&m, &start()).unwrap();
    let u = r.hold_voltage_v.unwrap();
    // Default motor: S_v = R_r / C_M = 1.55 / 0.0191 V/(N m); winch 1
    // starts on the 0.018 m layer.
    let s_v = 1.55 / 0.0191;
    assert!(
        (u[0] - s_v * 0.018 * r.tensions[0]).abs() < 1e-12,
        "u1 = {}",
        u[0]
    );
    assert!((u[0] - 2.358).abs() < 1e-3);
    let kin = &m.dynamics.kin;
    let st = kin.eval_all(kin.ik(&start()).unwrap().as_slice()).unwrap();
    for i in 0..3 {
        assert!((u[i] - s_v * st[i].r * r.tensions[i]).abs() < 1e-12);
    }
    assert!(
        u[2] < 0.0,
        "cable 3 pushes, so its motor pulls the other way"
    );
    assert_eq!(
        r.voltage_margin_v,
        Some(12.0 - u[0].abs().max(u[1].abs()).max(u[2].abs()))
    );
}

#[test]
fn hold_voltage_uses_b_for_the_paper_vw_formulation() {
    let m = model(Formulation::PaperVw);
    let p = Vector3::new(0.25, 0.22, -0.2);
    let r = evaluate(&m, &p).unwrap();
    let kin = &m.dynamics.kin;
    let st = kin.eval_all(kin.ik(&p).unwrap().as_slice()).unwrap();
    let s_v = m.dynamics.coefficients()[0].s_v;
    for (i, w) in st.iter().enumerate() {
        let b = w.r + w.theta * w.dr + w.dlw;
        assert!((r.hold_voltage_v.as_ref().unwrap()[i] - s_v * b * r.tensions[i]).abs() < 1e-12);
    }
}

#[test]
fn dynamic_reference_matches_finite_differences() {
    let m = model(Formulation::Exact);
    let kin = &m.dynamics.kin;
    let h = 1e-5;
    for t in [0.5, 3.0, 5.5] {
        let w = reference_winch_motion(&m, t).unwrap();
        let (wp, wm) = (
            reference_winch_motion(&m, t + h).unwrap(),
            reference_winch_motion(&m, t - h).unwrap(),
        );
        for i in 0..3 {
            let arc = |th: f64| kin.winches[i].arc_of(th).unwrap();
            assert_eq!(
                arc(wp.theta[i]),
                arc(wm.theta[i]),
                "precondition: no junction near t = {t}"
            );
        }
        let fd_td = (&wp.thetadot - &wm.thetadot) / (2.0 * h);
        let fd_th = (&wp.theta - &wm.theta) / (2.0 * h);
        assert!(
            (&fd_td - &w.thetaddot).amax() < 1e-6,
            "t = {t}: {fd_td} vs {}",
            w.thetaddot
        );
        assert!((&fd_th - &w.thetadot).amax() < 1e-6);
        assert!(
            w.thetaddot.amax() > 1e-3,
            "precondition: a non-trivial acceleration"
        );
    }
}

#[test]
fn dynamic_tensions_equal_static_ones_in_the_cruise() {
    let m = model(Formulation::Exact);
    let stat = path_feasibility(&m, 121, false, &FeasibilitySpec::positive(3)).unwrap();
    let dynm = path_feasibility(&m, 121, true, &FeasibilitySpec::positive(3)).unwrap();
    assert!(dynm.dynamic);
    let mut cruise = 0;
    for (a, b) in stat.samples.iter().zip(&dynm.samples) {
        assert_eq!((a.t, a.f, a.p), (b.t, b.f, b.p));
        let diff = (0..3)
            .map(|i| (a.tensions[i] - b.tensions[i]).abs())
            .fold(0.0, f64::max);
        if a.t > 1.1 && a.t < 4.9 {
            cruise += 1;
            assert!(diff < 1e-12, "t = {}: {diff}", a.t);
        } else if a.t > 0.1 && a.t < 0.9 {
            assert!(
                diff > 1e-3,
                "t = {}: the acceleration must change the tensions",
                a.t
            );
        }
    }
    assert!(cruise > 50);
    // In the ramps, Newton's law: m pddot = -A^T T - m g e_z.
    for t in [0.5, 5.5] {
        let r = m.trajectory.eval(t);
        let tension = traj_tensions(&m, t, true);
        let a = m.dynamics.kin.geometry.jacobian(&r.p);
        let lhs = 0.319 * r.pddot;
        let rhs = -a.transpose() * &tension - Vector3::new(0.0, 0.0, 0.319 * 9.81);
        assert!(
            r.pddot.norm() > 0.05,
            "precondition: accelerating at t = {t}"
        );
        assert!((lhs - rhs).norm() < 1e-12, "t = {t}: {lhs} vs {rhs}");
    }
    // The feed-forward voltage in the cruise: L_v thetadot + S_v R T (G_v
    // thetaddot is small but not zero: Adot pdot).
    let s = &dynm.samples[60];
    let c = m.dynamics.coefficients();
    let w = reference_winch_motion(&m, s.t).unwrap();
    let kin = &m.dynamics.kin;
    let st = kin.eval_all(w.theta.as_slice()).unwrap();
    for i in 0..3 {
        let u = c[i].g_v * w.thetaddot[i]
            + c[i].l_v * w.thetadot[i]
            + c[i].s_v * st[i].r * s.tensions[i];
        assert!((s.voltage.as_ref().unwrap()[i] - u).abs() < 1e-9);
    }
    // The initial infeasible stretch ends in the cruise, so at the same point.
    assert_eq!(dynm.infeasible.len(), 1);
    assert!((dynm.infeasible[0].t_end_s - stat.infeasible[0].t_end_s).abs() < 2e-9);
}

#[test]
fn invalid_grids_are_refused_with_the_numbers() {
    let m = model(Formulation::Exact);
    let e = map(
        &m,
        &GridSpec {
            nx: 1,
            ny: 21,
            nz: 21,
        },
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "resolution must be >= 2 per axis, got 1 (nx)"
    );
    let e = map(
        &m,
        &GridSpec {
            nx: 5,
            ny: 5,
            nz: 0,
        },
    )
    .unwrap_err();
    assert_eq!(
        e,
        WorkspaceError::Resolution {
            axis: "nz",
            value: 0
        }
    );
    let e = map(&m, &GridSpec::uniform(465)).unwrap_err();
    assert!(
        matches!(
            e,
            WorkspaceError::TooManyPoints {
                count: 100_544_625,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("100544625"), "{e}");
    let e = map(
        &m,
        &GridSpec {
            nx: usize::MAX,
            ny: usize::MAX,
            nz: 2,
        },
    )
    .unwrap_err();
    assert!(
        matches!(e, WorkspaceError::TooManyPoints { .. }),
        "no overflow: {e}"
    );
    assert_eq!(GridSpec::uniform(464).validate().unwrap(), 99_897_344);
    assert_eq!(
        path_feasibility(&m, 1, false, &FeasibilitySpec::positive(3)).unwrap_err(),
        WorkspaceError::Samples(1)
    );
}

fn preset(name: &str) -> (Model, TensionLimits) {
    let sc = Scenario::preset(name).unwrap().0;
    let lim = sc.tension_limits().unwrap();
    let limits = TensionLimits::new(
        lim.iter().map(|l| l.0).collect::<Vec<_>>().into(),
        lim.iter().map(|l| l.1).collect::<Vec<_>>().into(),
    )
    .unwrap();
    (sc.build().unwrap(), limits)
}

fn all_methods() -> Vec<Method> {
    vec![
        Method::Unique,
        Method::ClosedForm,
        Method::ImprovedClosedForm,
        Method::Optimal(Objective::default()),
        Method::Optimal(Objective::MinMax),
    ]
}

#[test]
fn paper_start_is_infeasible_for_every_method() {
    let (m, limits) = preset("paper");
    for method in all_methods() {
        let feas = FeasibilitySpec::new(method.clone(), limits.clone());
        let r = evaluate_with(&m, &start(), &feas).unwrap();
        assert!(!r.feasible, "{method}: {r:?}");
        assert!(!is_feasible(&m, &start(), &feas).unwrap());
    }
    // Unique with lo = 0 is today's "all T > 0": T3 = -0.669 N.
    let r = evaluate_with(&m, &start(), &FeasibilitySpec::new(Method::Unique, limits)).unwrap();
    assert!((r.tensions[2] + 0.669).abs() < 5e-4, "{r:?}");
    assert_eq!(r.tensions, evaluate(&m, &start()).unwrap().tensions);
}

#[test]
fn camera4_middle_is_feasible_with_every_method() {
    let (m, _) = preset("camera4");
    let g = &m.dynamics.kin.geometry;
    assert_eq!(g.n(), 4);
    let mid = (g.lower() + g.upper()) * 0.5;
    let limits = TensionLimits::uniform(4, 0.1, 20.0).unwrap();
    for method in all_methods() {
        let feas = FeasibilitySpec::new(method.clone(), limits.clone());
        if method == Method::Unique {
            // Four cables, three DOF: no unique solution.
            assert!(matches!(
                evaluate_with(&m, &mid, &feas),
                Err(WorkspaceError::Tension(TensionError::NotSquare {
                    n: 4,
                    k: 3
                }))
            ));
            continue;
        }
        let r = evaluate_with(&m, &mid, &feas).unwrap();
        assert!(r.feasible, "{method}: {r:?}");
        assert!(r.tensions.iter().all(|&t| (0.1..=20.0).contains(&t)));
        assert!(r.margin_n >= 0.0);
        // Equilibrium: -A^T T = m g e_z.
        let a = g.jacobian(&mid);
        let t = nalgebra::DVector::from_vec(r.tensions.clone());
        let f = -(a.transpose() * t);
        assert!((f - gravity_force(&m)).norm() < 1e-8, "{method}: {f}");
    }
    // A large extra force pushing up-and-sideways makes it infeasible.
    let mut feas = FeasibilitySpec::new(Method::Optimal(Objective::default()), limits);
    feas.extra_wrenches =
        FeasibilitySpec::box_corners(Vector3::new(-0.1, -0.1, -0.1), Vector3::new(0.1, 0.1, 0.1));
    assert_eq!(feas.extra_wrenches.len(), 8);
    assert!(is_feasible(&m, &mid, &feas).unwrap());
    feas.extra_wrenches = vec![Vector3::new(0.0, 0.0, -100.0)];
    assert!(!is_feasible(&m, &mid, &feas).unwrap());
}

#[test]
fn camera4_optimal_contains_the_closed_forms() {
    let (m, limits) = preset("camera4");
    let spec = GridSpec::uniform(9);
    let w = |method: Method| {
        map_with(&m, &spec, &FeasibilitySpec::new(method, limits.clone())).unwrap()
    };
    let cf = w(Method::ClosedForm);
    let icf = w(Method::ImprovedClosedForm);
    let opt = w(Method::Optimal(Objective::default()));
    assert_eq!(opt.method, "optimal");
    for i in 0..cf.points.len() {
        let p = cf.points[i].p;
        assert!(!cf.points[i].feasible || opt.points[i].feasible, "{p:?}");
        assert!(!icf.points[i].feasible || opt.points[i].feasible, "{p:?}");
        assert!(!cf.points[i].feasible || icf.points[i].feasible, "{p:?}");
    }
    assert!(opt.feasible_fraction > 0.0);
    assert!(opt.feasible_fraction >= icf.feasible_fraction);
    assert!(icf.feasible_fraction >= cf.feasible_fraction);
}

fn volumes(m: &Model, feas: &FeasibilitySpec) -> Vec<WorkspaceVolume> {
    [10, 20, 40]
        .iter()
        .map(|&n| volume(m, feas, n).unwrap())
        .collect()
}

fn assert_converges(label: &str, v: &[WorkspaceVolume]) {
    let x: Vec<f64> = v.iter().map(|v| v.volume_m3).collect();
    let (d1, d2) = ((x[1] - x[0]).abs(), (x[2] - x[1]).abs());
    assert!(d2 < d1, "{label}: volumes {x:?}");
    for v in v {
        assert!(v.fraction > 0.0 && v.fraction < 1.0, "{label}: {v:?}");
        assert_eq!(v.cells, v.n_per_axis.pow(3));
        assert!(v.switches > 0);
        // The refinement moves the count by less than the switching cells.
        let cell = v.box_volume_m3 / v.cells as f64;
        let coarse = v.feasible_cells as f64 * cell;
        assert!((v.volume_m3 - coarse).abs() <= v.switches as f64 * cell);
        for e in v.estimates_m3 {
            assert!(
                (e - v.volume_m3).abs() < 0.1 * v.box_volume_m3,
                "{label}: {v:?}"
            );
        }
    }
}

#[test]
fn volume_converges_with_the_grid_for_paper_and_camera4() {
    let (m, limits) = preset("paper");
    let v = volumes(&m, &FeasibilitySpec::new(Method::Unique, limits));
    assert_converges("paper", &v);
    let (m, limits) = preset("camera4");
    let v = volumes(
        &m,
        &FeasibilitySpec::new(Method::Optimal(Objective::default()), limits),
    );
    assert_converges("camera4", &v);
}

#[test]
fn volume_without_switches_is_the_cell_count() {
    // A grid of 2 whose 8 centres agree has no switch: the count times the
    // cell volume.
    let (m, _) = preset("camera4");
    let feas = FeasibilitySpec::new(
        Method::Optimal(Objective::default()),
        TensionLimits::uniform(4, 0.0, 1e3).unwrap(),
    );
    let v = volume(&m, &feas, 2).unwrap();
    let cell = v.box_volume_m3 / 8.0;
    if v.switches == 0 {
        assert!((v.volume_m3 - v.feasible_cells as f64 * cell).abs() < 1e-15);
    }
    assert_eq!(
        volume(&m, &feas, 1).unwrap_err(),
        WorkspaceError::Resolution {
            axis: "nx",
            value: 1
        }
    );
}

#[test]
fn subdivided_octahedron_counts_and_orientation() {
    for d in 0..4 {
        let (v, t) = subdivided_octahedron(d);
        assert_eq!(t.len(), 8 << (2 * d));
        assert_eq!(v.len(), (4usize << (2 * d)) + 2);
        for u in &v {
            assert!((u.norm() - 1.0).abs() < 1e-15);
        }
        // Counter-clockwise from outside: every tetrahedron positive.
        for &[i, j, k] in &t {
            assert!(v[i].cross(&v[j]).dot(&v[k]) > 0.0);
        }
    }
}

/// The hull of a ball of radius 0.5 m: its vertices on the sphere to the
/// bisection tolerance, its volume and surface below the ball's and
/// converging to them with the depth (an inscribed polyhedron).
#[test]
fn hull_of_a_ball_converges_to_its_volume_and_surface() {
    let c = Vector3::new(0.3, -0.2, 1.0);
    let ball = |p: &Vector3<f64>| Ok((p - c).norm() <= 0.5);
    let exact_v = 4.0 / 3.0 * std::f64::consts::PI * 0.125;
    let exact_s = 4.0 * std::f64::consts::PI * 0.25;
    let mut last = 0.0;
    for d in 0..6 {
        let spec = HullSpec {
            tolerance_m: 1e-9,
            ..HullSpec::wirex([c.x, c.y, c.z], d)
        };
        let h = hull_of(&spec, ball).unwrap();
        for v in &h.vertices {
            assert!(((Vector3::from(*v) - c).norm() - 0.5).abs() < 1e-9);
        }
        assert!(
            h.volume_m3 < exact_v && h.volume_m3 > last,
            "depth {d}: {}",
            h.volume_m3
        );
        assert!(h.surface_m2 < exact_s * 1.0001);
        last = h.volume_m3;
    }
    assert!(
        (last - exact_v).abs() / exact_v < 2e-3,
        "{last} vs {exact_v}"
    );
}

#[test]
fn grid_boundary_is_the_shell_of_a_full_grid_and_the_rim_of_a_ball() {
    let spec = GridSpec {
        nx: 5,
        ny: 6,
        nz: 7,
    };
    let n = 5 * 6 * 7;
    assert_eq!(grid_boundary(&spec, &vec![true; n]).len(), n - 3 * 4 * 5);
    assert!(grid_boundary(&spec, &vec![false; n]).is_empty());
    // A ball of radius 2.5 cells around the centre (2, 3, 3): its
    // boundary points are those with an outside neighbour, and no
    // inside point of the ball (all six neighbours in) is among them.
    let inside = |ix: usize, iy: usize, iz: usize| {
        let d = |a: usize, c: f64| a as f64 - c;
        d(ix, 2.0).powi(2) + d(iy, 3.0).powi(2) + d(iz, 3.0).powi(2) <= 2.5f64.powi(2)
    };
    let mut feasible = vec![false; n];
    for iz in 0..7 {
        for iy in 0..6 {
            for ix in 0..5 {
                feasible[ix + 5 * (iy + 6 * iz)] = inside(ix, iy, iz);
            }
        }
    }
    let b = grid_boundary(&spec, &feasible);
    let idx = |ix: usize, iy: usize, iz: usize| ix + 5 * (iy + 6 * iz);
    assert!(b.contains(&idx(2, 3, 1))); // 2 cells below the centre: the rim
    assert!(!b.contains(&idx(2, 3, 3))); // the centre
    for &i in &b {
        assert!(feasible[i]);
    }
    let interior = feasible.iter().filter(|f| **f).count() - b.len();
    // The ball's interior: the points whose six neighbours are all in.
    let mut expect = 0;
    for iz in 1..6 {
        for iy in 1..5 {
            for ix in 1..4 {
                if inside(ix, iy, iz)
                    && inside(ix - 1, iy, iz)
                    && inside(ix + 1, iy, iz)
                    && inside(ix, iy - 1, iz)
                    && inside(ix, iy + 1, iz)
                    && inside(ix, iy, iz - 1)
                    && inside(ix, iy, iz + 1)
                {
                    expect += 1;
                }
            }
        }
    }
    assert!(expect > 0);
    assert_eq!(interior, expect);
}
