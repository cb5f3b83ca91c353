//! `cprrm workspace --metric`: the metric columns of grid.csv and path.csv
//! agree with the feasibility column and with `cprrm pose`, for the 3T
//! `camera4` and an 8-cable 3R3T platform; bad names are refused in one
//! line.

use assert_cmd::Command;
use serde_json::Value;
use std::path::{Path, PathBuf};

const RIG8: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../cprrm-scenario/tests/fixtures/import/rig8.toml"
);

fn cprrm() -> Command {
    Command::cargo_bin("cprrm").expect("the cprrm binary is built")
}

fn out_dir(name: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("metrics-{name}"))
}

fn run(args: &[&str], dir: &Path) -> String {
    let o = cprrm()
        .arg("workspace")
        .args(args)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// The CSV as a header and rows of cells.
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

#[test]
fn point_mass_metric_columns_agree_with_feasibility_and_pose() {
    let dir = out_dir("camera4");
    let stdout = run(
        &[
            "--preset",
            "camera4",
            "--metric",
            "capacity-margin,condition-number",
            "--metric",
            "tension-factor",
            "--resolution",
            "7",
            "--tension-limits",
            "1,6",
            "--volume-resolution",
            "4",
            "--samples",
            "11",
        ],
        &dir,
    );
    assert!(stdout.contains("capacity_margin [N]:"), "{stdout}");
    let (h, rows) = csv(&dir.join("grid.csv"));
    let (f, cm) = (col(&h, "feasible"), col(&h, "capacity_margin"));
    let tf = col(&h, "tension_factor");
    assert_eq!(h.last().unwrap(), "tension_factor");
    let mut kinds = [0, 0];
    for r in &rows {
        let s: f64 = r[cm].parse().unwrap();
        let ok = r[f] == "true";
        // The optimal method is exact: feasible iff the required wrench is
        // inside the available wrench set.
        if s.abs() > 1e-6 {
            assert_eq!(ok, s > 0.0, "row {r:?}");
            kinds[usize::from(ok)] += 1;
        }
        if ok {
            let t: f64 = r[tf].parse().unwrap();
            assert!(t > 0.0 && t <= 1.0, "tension factor {t}");
        }
    }
    assert!(kinds[0] > 0 && kinds[1] > 0, "{kinds:?}");
    // The path's first row: the condition number is 1 / pose's conditioning.
    let (h, rows) = csv(&dir.join("path.csv"));
    let c: f64 = rows[0][col(&h, "condition_number")].parse().unwrap();
    let o = cprrm()
        .args([
            "pose",
            "--preset",
            "camera4",
            "--position",
            "0.2,0.15,-0.35",
            "--json",
        ])
        .output()
        .unwrap();
    let pose: Value = serde_json::from_slice(&o.stdout).unwrap();
    let conditioning = pose["conditioning"].as_f64().unwrap();
    assert!(
        (c * conditioning - 1.0).abs() < 1e-9,
        "{c} vs 1/{conditioning}"
    );
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("workspace.json")).unwrap())
            .unwrap();
    let m = &j["metrics"]["grid_feasible"]["capacity_margin"];
    assert!(m["min"].as_f64().unwrap() >= 0.0, "{m}");
    assert_eq!(m["unit"], "N");
    // One cross section with a colour bar per metric, in the page's figures.
    let stems: Vec<&str> = j["figures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["stem"].as_str().unwrap())
        .collect();
    for stem in [
        "metric_capacity_margin_z_start",
        "metric_condition_number_z_start",
        "metric_tension_factor_z_start",
    ] {
        assert!(stems.contains(&stem), "{stems:?}");
        assert!(dir.join(format!("{stem}.png")).is_file());
    }
}

#[test]
fn platform_metrics_grid_and_path() {
    let dir = out_dir("rig8");
    run(
        &[
            "--scenario",
            RIG8,
            "--metric",
            "all",
            "--resolution",
            "5",
            "--volume-resolution",
            "4",
        ],
        &dir,
    );
    let (h, rows) = csv(&dir.join("grid.csv"));
    assert_eq!(rows.len(), 125);
    let (f, cm) = (col(&h, "feasible"), col(&h, "capacity_margin"));
    let kr = col(&h, "stiffness_rotational_nm_per_rad");
    let mut feasible = 0;
    for r in &rows {
        let s: f64 = r[cm].parse().unwrap();
        if s.abs() > 1e-6 {
            assert_eq!(r[f] == "true", s > 0.0, "row {r:?}");
        }
        if r[f] == "true" {
            feasible += 1;
            // Taut cables hold the orientation: positive rotational stiffness.
            assert!(r[kr].parse::<f64>().unwrap() > 0.0, "{r:?}");
        }
    }
    assert!(feasible > 0);
    let (h, rows) = csv(&dir.join("path.csv"));
    assert_eq!(rows.len(), 101);
    assert_eq!(&h[..5], ["f", "x", "y", "z", "feasible"]);
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("workspace.json")).unwrap())
            .unwrap();
    assert_eq!(j["metrics"]["names"].as_array().unwrap().len(), 5);
    assert_eq!(j["metrics"]["figures"].as_array().unwrap().len(), 5);
    assert!(dir
        .join("metric_stiffness_rotational_nm_per_rad_z_start.svg")
        .is_file());
}

#[test]
fn bad_metric_names_are_refused_in_one_line() {
    for (args, want) in [
        (
            vec!["--metric", "margin"],
            "--metric: unknown metric `margin`",
        ),
        (
            vec!["--preset", "camera4", "--metric", "stiffness-rotational"],
            "needs a 6-DOF scenario",
        ),
    ] {
        let o = cprrm()
            .arg("workspace")
            .args(&args)
            .arg("--out")
            .arg(out_dir("bad"))
            .output()
            .unwrap();
        assert!(!o.status.success());
        let e = String::from_utf8_lossy(&o.stderr).trim().to_string();
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(e.contains(want), "{e}");
    }
}

fn volume(args: &[&str], name: &str) -> f64 {
    let dir = out_dir(name);
    let mut all = vec![
        "--preset",
        "camera4",
        "--resolution",
        "5",
        "--volume-resolution",
        "6",
        "--samples",
        "11",
        "-q",
    ];
    all.extend_from_slice(args);
    run(&all, &dir);
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("workspace.json")).unwrap())
            .unwrap();
    j["volume_m3"].as_f64().unwrap()
}

#[test]
fn acceleration_bound_and_wrench_vertices_shrink_the_volume() {
    let still = volume(&[], "still");
    assert!(still > 0.0);
    assert_eq!(volume(&["--acceleration-bound", "0"], "a0"), still);
    let moving = volume(&["--acceleration-bound", "3"], "a3");
    assert!(moving < 0.95 * still && moving > 0.0, "{moving} vs {still}");
    // A sideways push of 1 N on the carrier, both ways.
    let pushed = volume(
        &["--wrench-vertex", "1,0,0", "--wrench-vertex", "-1,0,0"],
        "push",
    );
    assert!(pushed < still, "{pushed} vs {still}");
    for (args, want) in [
        (
            vec!["--acceleration-bound", "-1"],
            "--acceleration-bound must be finite and >= 0 m/s^2, got -1",
        ),
        (
            vec!["--wrench-vertex", "1,2"],
            "--wrench-vertex expects 3 finite numbers FX,FY,FZ [N] for this 3T robot, got `1,2`",
        ),
    ] {
        let o = cprrm()
            .args(["workspace", "--preset", "camera4"])
            .args(&args)
            .arg("--out")
            .arg(out_dir("bad2"))
            .output()
            .unwrap();
        assert!(!o.status.success());
        let e = String::from_utf8_lossy(&o.stderr).trim().to_string();
        assert_eq!(e, format!("error: {want}"));
    }
}
