//! `cprrm pose`: the statics of one pose through the binary, for the
//! 6-DOF `ipanema1` and the 3T `camera4`.

use assert_cmd::Command;
use serde_json::Value;

fn cprrm() -> Command {
    Command::cargo_bin("cprrm").expect("the cprrm binary is built")
}

fn json(args: &[&str]) -> Value {
    let out = cprrm()
        .arg("pose")
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "stderr: {stderr}");
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

fn error(args: &[&str]) -> String {
    let out = cprrm().arg("pose").args(args).output().unwrap();
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr).trim().to_string();
    assert_eq!(e.lines().count(), 1, "one line: {e}");
    e
}

#[test]
fn ipanema1_at_the_centre_holds_the_mid_value() {
    let v = json(&[
        "--preset",
        "ipanema1",
        "--position",
        "0,0,1",
        "--wrench",
        "0,0,0,0,0,0",
        "--tension-limits",
        "1,10",
        "--method",
        "closed-form",
    ]);
    for key in [
        "lengths_m",
        "structure_matrix",
        "tensions_n",
        "feasible",
        "margin_n",
        "residual",
        "winch_angles_rad",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    let t = v["tensions_n"].as_array().unwrap();
    assert_eq!(t.len(), 8);
    assert!(t.iter().all(|t| (t.as_f64().unwrap() - 5.5).abs() < 1e-12));
    assert_eq!(v["feasible"], true);
    assert!((v["margin_n"].as_f64().unwrap() - 4.5).abs() < 1e-12);
    let at = v["structure_matrix"].as_array().unwrap();
    assert_eq!(at.len(), 8);
    assert_eq!(at[0].as_array().unwrap().len(), 6);
    // Row 1: u_1 points from the platform (-0.06, 0.06, 1) to the anchor
    // (-2, 1.5, 2): its x is negative, its z positive.
    assert!(at[0][0].as_f64().unwrap() < 0.0 && at[0][2].as_f64().unwrap() > 0.0);
    let rho = v["lengths_m"][3].as_f64().unwrap();
    assert!((rho - (1.94f64 * 1.94 + 1.44 * 1.44 + 1.0).sqrt()).abs() < 1e-12);
}

#[test]
fn default_wrench_is_gravity_and_the_table_prints() {
    let v = json(&[
        "--preset",
        "ipanema1",
        "--position",
        "0.2,-0.1,1.1",
        "--orientation",
        "0.05,-0.02,0.1",
    ]);
    let w: Vec<f64> = v["wrench"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(w, vec![0.0, 0.0, -25.0 * 9.81, 0.0, 0.0, 0.0]);
    assert!(v["residual"].as_f64().unwrap() < 1e-9);
    let out = cprrm()
        .args(["pose", "--preset", "ipanema1", "--position", "0,0,1"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    // Gravity within the preset's 10-720 N: held.
    assert!(
        text.contains("tension [N]") && text.contains("feasible: yes"),
        "{text}"
    );
}

#[test]
fn point_mass_pose_has_three_columns() {
    let v = json(&["--preset", "camera4", "--position", "0.3,0.25,-0.25"]);
    assert_eq!(v["k"], 3);
    assert_eq!(v["structure_matrix"][0].as_array().unwrap().len(), 3);
    assert_eq!(v["feasible"], true);
}

#[test]
fn bad_options_are_one_line_errors_naming_the_option() {
    let e = error(&[
        "--preset",
        "ipanema1",
        "--position",
        "0,0,1",
        "--orientation",
        "0,nan,0",
    ]);
    assert!(e.contains("--orientation must be finite"), "{e}");
    let e = error(&[
        "--preset",
        "ipanema1",
        "--position",
        "0,0,1",
        "--wrench",
        "1,2,3",
    ]);
    assert!(e.contains("--wrench expects"), "{e}");
    let e = error(&["--preset", "ipanema1", "--position", "0,0,3"]);
    assert!(e.contains("--position") && e.contains("outside"), "{e}");
    let e = error(&[
        "--preset",
        "ipanema1",
        "--position",
        "0,0,1",
        "--method",
        "unique",
    ]);
    assert!(e.contains("--method unique needs n = k"), "{e}");
    let e = error(&[
        "--preset",
        "camera4",
        "--position",
        "0.3,0.25,-0.25",
        "--orientation",
        "0,0,0",
    ]);
    assert!(e.contains("--orientation needs a 6-DOF scenario"), "{e}");
}

fn summary_verdict(dir: &std::path::Path) -> String {
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    summary["verdict"].as_str().unwrap().to_string()
}

#[test]
fn simulate_ipanema1_writes_orientation_columns() {
    let dir = std::env::temp_dir().join(format!("cprrm-ipanema1-sim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = cprrm()
        .args([
            "simulate",
            "--preset",
            "ipanema1",
            "--set",
            "simulation.duration_s=0.5",
            // The first 0.5 s of the motion: stopping there is no finding.
            "--set",
            "verdict.stopped_mid_path=ignore",
            "-q",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let trace = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    let header = trace.lines().next().unwrap();
    // The 3T columns, then the orientation, then the cables: one schema.
    assert!(
        header.starts_with(
            "t,x,y,z,x_ref,y_ref,z_ref,vx,vy,vz,vx_ref,vy_ref,vz_ref,vc,vc_ref,a,b,c,a_ref,b_ref,c_ref,wx,wy,wz,wx_ref,wy_ref,wz_ref,theta1,"
        ),
        "{header}"
    );
    assert_eq!(summary_verdict(&dir), "ok");
    assert_eq!(trace.lines().count(), 502);
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert!(summary["max_position_error_m"].as_f64().unwrap() < 0.01);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 18: the equilibrium tolerance scales with the tensions.
#[test]
fn zero_wrench_with_large_limits_is_feasible() {
    let v = json(&[
        "--preset",
        "ipanema1",
        "--position",
        "0.31,-0.2,1.1",
        "--wrench",
        "0,0,0,0,0,0",
        "--tension-limits",
        "0,1e6",
        "--method",
        "closed-form",
    ]);
    assert_eq!(v["feasible"], true, "{v}");
}

/// Issue 18: `--wrench 1e308` is an error naming the option, not `null`s.
#[test]
fn a_huge_wrench_is_refused() {
    let e = error(&[
        "--preset",
        "ipanema1",
        "--position",
        "0,0,1",
        "--wrench",
        "1e308,0,0,0,0,0",
    ]);
    assert!(e.starts_with("error: --wrench: wrench component 1"), "{e}");
}
