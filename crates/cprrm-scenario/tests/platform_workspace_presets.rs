//! Tests of `cprrm::platform_workspace` on the presets and the paper case (moved out of
//! the physics crate, which has no scenarios).

use cprrm::platform::{self, PlatformRobot, Pose};
use cprrm::platform_workspace::*;
use cprrm::tension::{Method, TensionLimits};
use cprrm::workspace::HullSpec;
use cprrm_scenario::Scenario;
use nalgebra::{UnitQuaternion, Vector3};

fn ipanema1() -> PlatformRobot {
    Scenario::preset("ipanema1")
        .unwrap()
        .0
        .platform_robot()
        .unwrap()
}

fn zero(method: Method) -> PlatformFeasibility {
    PlatformFeasibility::zero_wrench(method, TensionLimits::uniform(8, 1.0, 10.0).unwrap())
}

#[test]
fn centre_is_feasible_and_a_face_point_is_not() {
    let r = ipanema1();
    let f = zero(Method::ClosedForm);
    assert!(is_feasible(&r, &Pose::at(Vector3::new(0.0, 0.0, 1.0)), &f).unwrap());
    // Near the frame's corner the platform cannot be held with 1..10 N.
    assert!(!is_feasible(&r, &Pose::at(Vector3::new(1.95, 1.45, 1.9)), &f).unwrap());
    // With gravity (25 kg) and 10 N cables nothing is feasible.
    let g = PlatformFeasibility::gravity(Method::ClosedForm, f.limits.clone());
    assert!(!is_feasible(&r, &Pose::at(Vector3::new(0.0, 0.0, 1.0)), &g).unwrap());
}

#[test]
fn the_path_lies_in_the_zero_wrench_workspace() {
    let r = ipanema1();
    let f = zero(Method::Optimal(Default::default()));
    for k in 0..=20 {
        let p = r
            .pose0
            .position_m
            .lerp(&r.pose_end.position_m, k as f64 / 20.0);
        assert!(
            is_feasible(&r, &Pose::new(p, r.pose0.orientation), &f).unwrap(),
            "{p}"
        );
    }
}

#[test]
fn volume_is_symmetric_and_bounded_by_the_box() {
    let r = ipanema1();
    let v = volume(
        &r,
        &UnitQuaternion::identity(),
        &zero(Method::ClosedForm),
        8,
    )
    .unwrap();
    assert!(v.volume_m3 > 0.0 && v.volume_m3 < v.box_volume_m3);
    // The exact test can only find more than the conservative closed form.
    let o = volume(
        &r,
        &UnitQuaternion::identity(),
        &zero(Method::Optimal(Default::default())),
        8,
    )
    .unwrap();
    assert!(
        o.volume_m3 >= v.volume_m3 - 1e-9,
        "{} < {}",
        o.volume_m3,
        v.volume_m3
    );
}

#[test]
fn orientation_ranges_at_the_centre_are_symmetric() {
    let r = ipanema1();
    let f = zero(Method::ClosedForm);
    let ranges =
        orientation_ranges(&r, &Vector3::new(0.0, 0.0, 1.0), [0.0; 3], &f, 0.05, 1.5).unwrap();
    for g in &ranges {
        assert!(g.feasible_at_base);
        assert!(g.hi_rad > 0.0 && g.lo_rad < 0.0, "{g:?}");
        // The robot is symmetric under mirror images through the centre.
        assert!((g.hi_rad + g.lo_rad).abs() < 1e-9, "{g:?}");
    }
}

/// Issue 18: with a zero wrench the equilibrium tolerance scales with
/// the tensions, so `pose` (the statics) and the workspace agree at
/// every limit set, from 0-0 N to 0-1e12 N, and with the large limits
/// (T = 0 balances w = 0) every pose is feasible.
#[test]
fn pose_and_workspace_agree_at_every_limit_set_with_a_zero_wrench() {
    let r = ipanema1();
    let points = [
        Vector3::new(0.31, -0.2, 1.1),
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(1.5, 1.0, 0.4),
        Vector3::new(-1.9, 1.4, 1.9),
    ];
    let methods = [
        Method::ClosedForm,
        Method::ImprovedClosedForm,
        Method::Optimal(Default::default()),
    ];
    for (lo, hi) in [
        (0.0, 0.0),
        (0.0, 1.0),
        (1.0, 10.0),
        (0.0, 1e6),
        (0.0, 1e9),
        (0.0, 1e12),
    ] {
        let limits = TensionLimits::uniform(8, lo, hi).unwrap();
        for m in &methods {
            let f = PlatformFeasibility::zero_wrench(m.clone(), limits.clone());
            for p in &points {
                let pose = Pose::at(*p);
                let ws = is_feasible(&r, &pose, &f).unwrap();
                let st = cprrm::statics::platform_statics(&r, &pose, Some(&[0.0; 6]), &limits, m)
                    .unwrap();
                assert_eq!(ws, st.feasible, "{lo}..{hi} N, {m}, {p}: {st:?}");
                if lo == 0.0 {
                    // T = 0 is an equilibrium within the limits; the
                    // closed form's T is the projection of f_m, which
                    // need not be within them, but the optimum is.
                    if matches!(m, Method::Optimal(_)) || hi == 0.0 {
                        assert!(ws, "{lo}..{hi} N, {m}, {p}: {st:?}");
                    }
                }
            }
        }
    }
    // The point: 0..1e6 N, closed form, feasible.
    let limits = TensionLimits::uniform(8, 0.0, 1e6).unwrap();
    let st = cprrm::statics::platform_statics(
        &r,
        &Pose::at(points[0]),
        Some(&[0.0; 6]),
        &limits,
        &Method::ClosedForm,
    )
    .unwrap();
    assert!(st.feasible, "{st:?}");
    assert!(st.margin_n > 3e5, "{}", st.margin_n);
}

/// Issue 18: a wrench of 1e308 N is refused with its component, not
/// answered with NaN tensions.
#[test]
fn a_huge_wrench_is_refused_not_answered_with_nan() {
    let r = ipanema1();
    let limits = TensionLimits::uniform(8, 1.0, 10.0).unwrap();
    let e = cprrm::statics::platform_statics(
        &r,
        &Pose::at(Vector3::new(0.0, 0.0, 1.0)),
        Some(&[1e308, 0.0, 0.0, 0.0, 0.0, 0.0]),
        &limits,
        &Method::ClosedForm,
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("wrench component 1") && msg.contains("1e308"),
        "{msg}"
    );
    // At the cap the answer is still a number.
    let st = cprrm::statics::platform_statics(
        &r,
        &Pose::at(Vector3::new(0.0, 0.0, 1.0)),
        Some(&[1e150, 0.0, 0.0, 0.0, 0.0, 0.0]),
        &limits,
        &Method::ClosedForm,
    )
    .unwrap();
    assert!(st.tensions_n.iter().all(|t| t.is_finite()) && !st.feasible);
}

/// The hull with WireX's settings (zero wrench, closed form, 1-10 N,
/// identity, centre (0, 0, 1), rays of 12 m bisected to 1e-4 m): the
/// mesh counts of the subdivided octahedron, the boundary points on the
/// boundary, and a volume near the grid's.
#[test]
fn ipanema1_hull_with_wirex_settings() {
    let r = ipanema1();
    let f = zero(Method::ClosedForm);
    let set = OrientationSet::Constant(UnitQuaternion::identity());
    let h = hull(&r, &set, &f, &HullSpec::wirex([0.0, 0.0, 1.0], 3)).unwrap();
    assert_eq!(h.triangles.len(), 512);
    assert_eq!(h.vertices.len(), 258);
    assert_eq!(h.open_rays, 0);
    // 17 halvings of 12 m reach 9.2e-5 m <= 1e-4 m, after one test of
    // the far end: 18 evaluations per ray, and the centre's.
    assert_eq!(h.evaluations, 1 + 258 * 18);
    let c = Vector3::new(0.0, 0.0, 1.0);
    for v in &h.vertices {
        let v = Vector3::from(*v);
        let u = (v - c).normalize();
        let ok = |l: f64| is_feasible(&r, &Pose::at(v + l * u), &f).unwrap();
        assert!(ok(-1e-4) && !ok(1e-4), "{v}");
    }
    let grid = volume(&r, &UnitQuaternion::identity(), &f, 12).unwrap();
    let rel = (h.volume_m3 - grid.volume_m3).abs() / grid.volume_m3;
    assert!(
        rel < 0.05,
        "hull {} m^3, grid {} m^3",
        h.volume_m3,
        grid.volume_m3
    );
    assert!(h.surface_m2 > 0.0);
    // An infeasible centre is refused, naming the option.
    let e = hull(&r, &set, &f, &HullSpec::wirex([1.95, 1.45, 1.9], 3)).unwrap_err();
    assert!(
        e.to_string().contains("--hull-center (1.95, 1.45, 1.9)"),
        "{e}"
    );
    let e = hull(&r, &set, &f, &HullSpec::wirex([0.0, 0.0, 1.0], 9)).unwrap_err();
    assert!(e.to_string().contains("--hull-depth = 9"), "{e}");
}

/// Total and inclusion orientation workspaces: total is inside the
/// constant one of each member, inclusion contains it.
#[test]
fn total_is_within_constant_is_within_inclusion() {
    let r = ipanema1();
    let f = zero(Method::ClosedForm);
    let qs: Vec<_> = [[0.0, 0.0, 0.0], [0.03, 0.0, 0.0], [0.0, -0.03, 0.02]]
        .iter()
        .map(|a| platform::rotation_from_angles(*a))
        .collect();
    let total = OrientationSet::Total(qs.clone());
    let incl = OrientationSet::Inclusion(qs.clone());
    let mut seen = [0; 3];
    for i in 0..9 {
        for j in 0..7 {
            for k in 0..5 {
                let p = Vector3::new(
                    -1.8 + 0.45 * i as f64,
                    -1.35 + 0.45 * j as f64,
                    0.2 + 0.4 * k as f64,
                );
                let t = is_feasible_for(&r, &p, &total, &f).unwrap();
                let u = is_feasible_for(&r, &p, &incl, &f).unwrap();
                let each: Vec<bool> = qs
                    .iter()
                    .map(|q| is_feasible(&r, &Pose::new(p, *q), &f).unwrap())
                    .collect();
                assert_eq!(t, each.iter().all(|&b| b), "{p}");
                assert_eq!(u, each.iter().any(|&b| b), "{p}");
                seen[0] += t as usize;
                seen[1] += u as usize;
                seen[2] += (u && !t) as usize;
            }
        }
    }
    assert!(seen[0] > 0 && seen[2] > 0, "{seen:?}");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
    /// Wrench-closure contains wrench-feasible: a pose that balances the
    /// zero wrench within any limits with a positive lower limit has
    /// positive tensions in the null space of `A^T`, so it is in closure.
    #[test]
    fn wrench_closure_contains_wrench_feasible(
        x in -1.9f64..1.9,
        y in -1.4f64..1.4,
        z in 0.1f64..1.9,
        a in -0.2f64..0.2,
        lo in 0.01f64..5.0,
        span in 0.0f64..50.0,
    ) {
        let r = ipanema1();
        let pose = Pose::from_angles(Vector3::new(x, y, z), [a, 0.5 * a, -a]).unwrap();
        let limits = TensionLimits::uniform(8, lo, lo + span).unwrap();
        for m in [Method::ClosedForm, Method::Optimal(Default::default())] {
            let f = PlatformFeasibility::zero_wrench(m, limits.clone());
            if is_feasible(&r, &pose, &f).unwrap() {
                proptest::prop_assert!(is_wrench_closure(&r, &pose).unwrap(), "{:?}", pose);
            }
        }
    }
}

#[test]
fn closure_holds_at_the_centre_and_not_outside_the_frame() {
    let r = ipanema1();
    assert!(is_wrench_closure(&r, &Pose::at(Vector3::new(0.0, 0.0, 1.0))).unwrap());
    // Above the frame every cable pulls down: no closure.
    assert!(!is_wrench_closure(&r, &Pose::at(Vector3::new(0.0, 0.0, 2.5))).unwrap());
}
