//! Tests of `cprrm::statics` on the presets and the paper case (moved out of
//! the physics crate, which has no scenarios).

use cprrm::platform::{self, PlatformRobot, Pose, Twist};
use cprrm::statics::*;
use cprrm::tension::Objective;
use cprrm::tension::{Method, TensionLimits};
use cprrm_scenario::Scenario;
use nalgebra::Vector3;

fn ipanema1() -> PlatformRobot {
    Scenario::preset("ipanema1")
        .unwrap()
        .0
        .platform_robot()
        .unwrap()
}

#[test]
fn closed_form_gives_the_mid_value_at_the_symmetric_pose() {
    let robot = ipanema1();
    let pose = Pose::at(Vector3::new(0.0, 0.0, 1.0));
    let limits = TensionLimits::uniform(8, 1.0, 10.0).unwrap();
    let s = platform_statics(&robot, &pose, Some(&[0.0; 6]), &limits, &Method::ClosedForm).unwrap();
    assert!(s.feasible);
    for t in &s.tensions_n {
        assert!((t - 5.5).abs() < 1e-12, "{t}");
    }
    assert!((s.margin_n - 4.5).abs() < 1e-12);
    // The default wrench is gravity: 25 kg cannot hang on 10 N cables.
    let s = platform_statics(&robot, &pose, None, &limits, &Method::ClosedForm).unwrap();
    assert_eq!(s.wrench, vec![0.0, 0.0, -25.0 * 9.81, 0.0, 0.0, 0.0]);
    assert!(!s.feasible);
}

#[test]
fn every_method_balances_the_wrench() {
    let robot = ipanema1();
    let pose = Pose::from_angles(Vector3::new(0.3, -0.2, 1.1), [0.05, -0.03, 0.1]).unwrap();
    let w = [1.0, -2.0, 3.0, 0.02, -0.01, 0.03];
    let limits = TensionLimits::uniform(8, 1.0, 100.0).unwrap();
    let methods = [
        Method::ClosedForm,
        Method::ImprovedClosedForm,
        Method::Optimal(Objective::default()),
        Method::Optimal(Objective::MinMax),
    ];
    let g = &robot.kin.geometry;
    let at = platform::structure_matrix(g, &pose);
    for m in &methods {
        let s = platform_statics(&robot, &pose, Some(&w), &limits, m).unwrap();
        assert!(
            s.feasible,
            "{m}: the pose must be feasible, else the test is moot"
        );
        // AT^T T + w = 0, recomputed here.
        let t = nalgebra::DVector::from_vec(s.tensions_n.clone());
        let r = at.transpose() * t + Twist::from_column_slice(&w);
        assert!(r.amax() < 1e-10, "{m}: residual {}", r.amax());
        assert!(s.residual < 1e-10);
    }
    // Unique: a 6-cable robot (cables 1-6 of IPAnema 1), any limits.
    let mut sc = Scenario::preset("ipanema1").unwrap().0;
    sc.cable.truncate(6);
    let six = sc.platform_robot().unwrap();
    let wide = TensionLimits::uniform(6, 0.0, 1e6).unwrap();
    let s = platform_statics(&six, &pose, Some(&w), &wide, &Method::Unique).unwrap();
    let at6 = platform::structure_matrix(&six.kin.geometry, &pose);
    let r = at6.transpose() * nalgebra::DVector::from_vec(s.tensions_n.clone())
        + Twist::from_column_slice(&w);
    assert!(r.amax() < 1e-10, "unique: residual {}", r.amax());
}

#[test]
fn point_mass_statics_match_the_3t_model() {
    let (sc, _) = Scenario::preset("camera4").unwrap();
    let model = sc.build().unwrap();
    let p = Vector3::new(0.3, 0.25, -0.25);
    let limits = TensionLimits::uniform(4, 0.1, 20.0).unwrap();
    let s = point_statics(&model, &p, None, &limits, &Method::ClosedForm).unwrap();
    assert_eq!(s.k, 3);
    assert_eq!(s.structure_matrix[0].len(), 3);
    // Gravity balanced: sum_i T_i u_i = m g e_z.
    let fz: f64 = (0..4)
        .map(|i| s.tensions_n[i] * s.structure_matrix[i][2])
        .sum();
    assert!((fz - 0.5 * 9.81).abs() < 1e-10, "{fz}");
    assert!(s.winch_angles_rad.is_some());
}

#[test]
fn bad_wrench_is_an_error() {
    let robot = ipanema1();
    let pose = Pose::at(Vector3::new(0.0, 0.0, 1.0));
    let limits = TensionLimits::uniform(8, 1.0, 10.0).unwrap();
    let e =
        platform_statics(&robot, &pose, Some(&[0.0; 3]), &limits, &Method::ClosedForm).unwrap_err();
    assert!(e.to_string().contains("6 components"), "{e}");
    let e = platform_statics(
        &robot,
        &pose,
        Some(&[0., 0., f64::NAN, 0., 0., 0.]),
        &limits,
        &Method::ClosedForm,
    )
    .unwrap_err();
    assert!(e.to_string().contains("component 3"), "{e}");
}
