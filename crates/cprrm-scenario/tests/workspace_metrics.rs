//! The workspace metrics against the workspace they describe: the capacity
//! margin is zero on the boundary that the hull's bisection finds (with the
//! exact, `optimal`, feasibility test), positive inside and negative
//! outside, for a point mass (3T) and an 8-cable platform (3R3T).

use cprrm::metrics::{Metric, PoseMetrics};
use cprrm::platform::Pose;
use cprrm::platform_workspace::{self as pw, OrientationSet, PlatformFeasibility};
use cprrm::tension::{Method, TensionLimits};
use cprrm::workspace::{self, FeasibilitySpec, HullSpec};
use cprrm_scenario::Scenario;
use nalgebra::{UnitQuaternion, Vector3};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/import");

fn margin(m: &PoseMetrics) -> f64 {
    assert_eq!(m.values[0].0, Metric::CapacityMargin);
    m.values[0].1.expect("a regular structure matrix")
}

#[test]
fn point_mass_capacity_margin_vanishes_on_the_bisected_boundary() {
    let sc = Scenario::from_file(format!("{DIR}/hang4.toml")).unwrap();
    let model = sc.build().unwrap();
    let lim = sc.tension_limits().unwrap();
    let limits = TensionLimits::new(
        lim.iter().map(|l| l.0).collect::<Vec<_>>().into(),
        lim.iter().map(|l| l.1).collect::<Vec<_>>().into(),
    )
    .unwrap();
    let feas = FeasibilitySpec::new(Method::parse("optimal").unwrap(), limits);
    let which = [Metric::CapacityMargin];
    let centre = [0.4, 0.3, -0.4];
    let inside =
        workspace::point_metrics(&model, &Vector3::from(centre), &feas, &which, 2000.0).unwrap();
    // Precondition: the centre is well inside (the 0.5 N floor and the
    // 30 N ceiling are far from the 2.36 N each cable carries).
    assert!(margin(&inside) > 1.0, "{}", margin(&inside));
    let spec = HullSpec {
        center_m: centre,
        depth: 2,
        ray_m: 2.0,
        tolerance_m: 1e-9,
    };
    let hull = workspace::hull(&model, &feas, &spec).unwrap();
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for v in &hull.vertices {
        let p = Vector3::from(*v);
        if (p - Vector3::from(centre)).norm() > spec.ray_m - 1e-6 {
            continue; // an open ray: its end is not a boundary
        }
        let s = margin(&workspace::point_metrics(&model, &p, &feas, &which, 2000.0).unwrap());
        worst = worst.max(s.abs());
        checked += 1;
    }
    assert!(checked > 50, "only {checked} closed rays");
    assert!(worst < 1e-6, "capacity margin {worst} N on the boundary");
}

#[test]
fn point_mass_margin_sign_is_the_feasibility_on_a_grid() {
    let sc = Scenario::from_file(format!("{DIR}/hang4.toml")).unwrap();
    let model = sc.build().unwrap();
    let feas = FeasibilitySpec::new(
        Method::parse("optimal").unwrap(),
        TensionLimits::uniform(4, 0.5, 30.0).unwrap(),
    );
    let mut both = [0, 0];
    for ix in 0..9 {
        for iy in 0..7 {
            for iz in 0..8 {
                let p = Vector3::new(
                    0.05 + 0.7 * ix as f64 / 8.0,
                    0.05 + 0.5 * iy as f64 / 6.0,
                    -0.02 - 0.76 * iz as f64 / 7.0,
                );
                let ok = workspace::is_feasible(&model, &p, &feas).unwrap();
                let s = margin(
                    &workspace::point_metrics(&model, &p, &feas, &[Metric::CapacityMargin], 1.0)
                        .unwrap(),
                );
                if s.abs() > 1e-6 {
                    assert_eq!(ok, s > 0.0, "at {p:?}: feasible {ok}, margin {s}");
                    both[usize::from(ok)] += 1;
                }
            }
        }
    }
    // Both kinds of point occur: otherwise the test is moot.
    assert!(both[0] > 10 && both[1] > 10, "{both:?}");
}

#[test]
fn platform_capacity_margin_vanishes_on_the_bisected_boundary() {
    let sc = Scenario::from_file(format!("{DIR}/rig8.toml")).unwrap();
    let robot = sc.platform_robot().unwrap();
    let feas =
        PlatformFeasibility::gravity(Method::parse("optimal").unwrap(), robot.limits.clone());
    let q = UnitQuaternion::from_euler_angles(0.1, 0.0, 0.0);
    let which = [Metric::CapacityMargin, Metric::ConditionNumber];
    let centre = [0.0, 0.0, 0.9];
    let inside = pw::pose_metrics(
        &robot,
        &Pose::new(Vector3::from(centre), q),
        &feas,
        &which,
        1e5,
    )
    .unwrap();
    assert!(margin(&inside) > 1.0, "{}", margin(&inside));
    let spec = HullSpec {
        center_m: centre,
        depth: 1,
        ray_m: 4.0,
        tolerance_m: 1e-9,
    };
    let hull = pw::hull(&robot, &OrientationSet::Constant(q), &feas, &spec).unwrap();
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for v in &hull.vertices {
        let p = Vector3::from(*v);
        if (p - Vector3::from(centre)).norm() > spec.ray_m - 1e-6 {
            continue;
        }
        let m = pw::pose_metrics(&robot, &Pose::new(p, q), &feas, &which, 1e5).unwrap();
        worst = worst.max(margin(&m).abs());
        checked += 1;
    }
    assert!(checked >= 15, "only {checked} closed rays");
    assert!(worst < 1e-6, "capacity margin {worst} on the boundary");
}

#[test]
fn ipanema1_condition_number_at_the_centre_is_the_hand_derived_194_over_3() {
    // At (0, 0, 1) every cable runs along (sx 1.94, sy 1.44, sz 1) / L from
    // its attachment (sx 0.06, sy 0.06, 0): the moment rows are
    // (0.06 sy sz, -0.06 sx sz, -0.03 sx sy) / L and every cross sum
    // cancels over the 8 sign patterns, so A^T A = 8 / L^2 diag(1.94^2,
    // 1.44^2, 1, 0.06^2, 0.06^2, 0.03^2): cond A = 1.94 / 0.03.
    let (sc, _) = Scenario::preset("ipanema1").unwrap();
    let robot = sc.platform_robot().unwrap();
    let feas =
        PlatformFeasibility::gravity(Method::parse("optimal").unwrap(), robot.limits.clone());
    let pose = Pose::new(Vector3::new(0.0, 0.0, 1.0), UnitQuaternion::identity());
    let m = pw::pose_metrics(&robot, &pose, &feas, &[Metric::ConditionNumber], 2e5).unwrap();
    let c = m.values[0].1.unwrap();
    assert!((c - 1.94 / 0.03).abs() < 1e-9, "{c}");
}

#[test]
fn acceleration_bound_shrinks_the_capacity_margin_by_m_a_to_sqrt3_m_a() {
    // The corners m a_c of the acceleration box shift the required wrench
    // by m a |n|_1 along each facet normal n (1 <= |n|_1 <= sqrt 3), and a
    // point is dynamic-feasible exactly where that margin is positive.
    let sc = Scenario::from_file(format!("{DIR}/hang4.toml")).unwrap();
    let model = sc.build().unwrap();
    let base = FeasibilitySpec::new(
        Method::parse("optimal").unwrap(),
        TensionLimits::uniform(4, 0.5, 30.0).unwrap(),
    );
    let a = 2.0;
    let m_a = sc.carrier.mass_kg * a;
    let dynamic = base
        .clone()
        .with_wrench_set(&[], sc.carrier.mass_kg, Some(a));
    assert_eq!(dynamic.extra_wrenches.len(), 8);
    assert_eq!(base.clone().with_wrench_set(&[], 0.6, Some(0.0)), base);
    let which = [Metric::CapacityMargin];
    let mut counts = [0, 0];
    for ix in 0..6 {
        for iz in 0..6 {
            let p = Vector3::new(0.1 + 0.12 * ix as f64, 0.3, -0.05 - 0.14 * iz as f64);
            let s0 = margin(&workspace::point_metrics(&model, &p, &base, &which, 1.0).unwrap());
            let s = margin(&workspace::point_metrics(&model, &p, &dynamic, &which, 1.0).unwrap());
            assert!(
                s <= s0 - m_a + 1e-9 && s >= s0 - 3f64.sqrt() * m_a - 1e-9,
                "{s0} -> {s}"
            );
            let ok = workspace::is_feasible(&model, &p, &dynamic).unwrap();
            if s.abs() > 1e-6 {
                assert_eq!(ok, s > 0.0, "at {p:?}");
                counts[usize::from(ok)] += 1;
            }
        }
    }
    assert!(counts[0] > 0 && counts[1] > 0, "{counts:?}");
}

#[test]
fn platform_wrench_vertex_moves_the_margin_by_at_most_its_norm() {
    let sc = Scenario::from_file(format!("{DIR}/rig8.toml")).unwrap();
    let robot = sc.platform_robot().unwrap();
    let q = UnitQuaternion::identity();
    let base =
        PlatformFeasibility::gravity(Method::parse("optimal").unwrap(), robot.limits.clone());
    let zero = base.clone().with_wrench_set(
        &[cprrm::platform::Twist::zeros()],
        &robot.platform,
        &q,
        None,
    );
    let w = cprrm::platform::Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 2.0);
    let pushed = base
        .clone()
        .with_wrench_set(&[w], &robot.platform, &q, None);
    let pose = Pose::new(Vector3::new(0.2, 0.1, 0.9), q);
    let which = [Metric::CapacityMargin];
    let s0 = margin(&pw::pose_metrics(&robot, &pose, &base, &which, 1.0).unwrap());
    let sz = margin(&pw::pose_metrics(&robot, &pose, &zero, &which, 1.0).unwrap());
    let s = margin(&pw::pose_metrics(&robot, &pose, &pushed, &which, 1.0).unwrap());
    assert!((sz - s0).abs() < 1e-12, "{sz} vs {s0}");
    // The margin is a distance: a wrench shift of |w| moves it by at most
    // |w| (either way: here towards the set's centre).
    assert!(
        (s - s0).abs() > 1e-3 && (s - s0).abs() <= w.norm() + 1e-9,
        "{s0} -> {s}"
    );
    // The acceleration box: 8 vertices, and the margin falls.
    let dynamic = base.with_wrench_set(&[], &robot.platform, &q, Some(1.0));
    assert_eq!(dynamic.wrenches.len(), 8);
    let sd = margin(&pw::pose_metrics(&robot, &pose, &dynamic, &which, 1.0).unwrap());
    // The box holds the zero acceleration, so the margin can only fall, by
    // at most the largest corner wrench.
    let largest = dynamic
        .wrenches
        .iter()
        .map(|w| w.norm())
        .fold(0.0, f64::max);
    assert!(sd < s0 - 1e-3 && sd >= s0 - largest - 1e-9, "{s0} -> {sd}");
}
