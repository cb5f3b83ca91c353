//! 6-DOF platforms through every command of the pipeline: `simulate` rigid
//! and elastic, `check`, `compare`, `workspace` and `sweep`. A 6-cable one
//! (n = k = 6: `robocrane6`, an octahedral suspended platform,
//! `crates/cprrm-scenario/tests/fixtures/robocrane6.toml`), whose tensions are
//! unique (the structure matrix is square), and the 8-cable `ipanema1`
//! preset, whose tensions are distributed.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use assert_cmd::Command;

const ROBOT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../cprrm-scenario/tests/fixtures/robocrane6.toml"
);

fn temp_out(tag: &str) -> PathBuf {
    static N: AtomicU32 = AtomicU32::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    let dir =
        std::env::temp_dir().join(format!("cprrm-platform6-{tag}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Runs `cprrm ARGS` (with `--out DIR` if given), asserts success,
/// returns stdout.
fn run(args: &[&str], dir: Option<&Path>) -> String {
    let mut cmd = Command::cargo_bin("cprrm").unwrap();
    cmd.args(args);
    if let Some(dir) = dir {
        cmd.arg("--out").arg(dir);
    }
    let out = cmd.output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{args:?}\nstdout:\n{stdout}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

fn run_ok(args: &[&str], dir: &Path) -> String {
    run(args, Some(dir))
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

#[test]
fn six_cables_simulate_rigid_and_elastic_within_limits() {
    for cable in ["rigid", "elastic"] {
        let dir = temp_out(cable);
        let stdout = run_ok(
            &[
                "simulate",
                "--scenario",
                ROBOT,
                "--cable",
                cable,
                "--no-figures",
                "--quiet",
            ],
            &dir,
        );
        assert!(stdout.is_empty(), "{stdout}");
        let s = json(&dir.join("summary.json"));
        assert_eq!(s["n_cables"], 6, "{cable}");
        assert_eq!(s["verdict"], "ok", "{cable}: {}", s["verdict_reasons"]);
        assert_eq!(s["completed"], true);
        // Tracking within 1 mm and 1 mrad, every tension inside [10, 720] N.
        let e = s["max_position_error_m"].as_f64().unwrap();
        assert!(e < 1e-3, "{cable}: {e} m");
        let o = s["max_orientation_error_rad"].as_f64().unwrap();
        assert!(o < 1e-3, "{cable}: {o} rad");
        for (lo, hi) in s["min_tension_n"]
            .as_array()
            .unwrap()
            .iter()
            .zip(s["max_tension_n"].as_array().unwrap())
        {
            let (lo, hi) = (lo.as_f64().unwrap(), hi.as_f64().unwrap());
            assert!(lo >= 10.0 && hi <= 720.0, "{cable}: {lo}..{hi} N");
        }
        // The trace has one column of each cable quantity per cable.
        let trace = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
        let header = trace.lines().next().unwrap();
        assert!(header.contains("T6") && !header.contains("T7"), "{header}");
    }
}

/// `check`, `compare`, `workspace` and `sweep` of the robot given by `robot`
/// (`--scenario FILE` or `--preset NAME`); `method` is the tension
/// distribution `check` must name.
fn check_compare_workspace_and_sweep(robot: &[&str], method: &str) {
    // `check`: the reference within the tension limits and the ratings.
    let stdout = run(&[&["check"], robot].concat(), None);
    assert!(
        stdout.contains(&format!("tensions by {method}")),
        "{stdout}"
    );
    assert!(stdout.contains("stays within"), "{stdout}");

    let stdout = run_ok(
        &[
            &["compare"][..],
            robot,
            &[
                "--controllers",
                "pid,pid-feedforward,computed-torque",
                "--set",
                "simulation.duration_s=1",
                "--set",
                "verdict.stopped_mid_path=ignore",
            ],
        ]
        .concat(),
        &temp_out("compare"),
    );
    for c in ["pid", "pid-feedforward", "computed-torque"] {
        assert!(stdout.contains(c), "{c}: {stdout}");
    }

    // `workspace`: the constant-orientation wrench-feasible volume, a
    // positive part of the frame's 24 m^3 that holds the path's start.
    let dir = temp_out("workspace");
    run_ok(
        &[
            &["workspace"][..],
            robot,
            &["--resolution", "5", "--volume-resolution", "8"],
        ]
        .concat(),
        &dir,
    );
    let w = json(&dir.join("workspace.json"));
    let v = w["volume_m3"].as_f64().unwrap();
    assert!(v > 0.01 && v < 24.0, "{v} m^3");

    // `sweep`: two gains, both rows complete and bit-identical in their
    // metrics to a `simulate` of the same point.
    let dir = temp_out("sweep");
    run_ok(
        &[
            &["sweep"][..],
            robot,
            &[
                "--set",
                "simulation.duration_s=1",
                "--set",
                "verdict.stopped_mid_path=ignore",
                "--vary",
                "controller.kp=40,80",
                "--quiet",
            ],
        ]
        .concat(),
        &dir,
    );
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2, "{csv}");
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for r in &rows {
        assert_eq!(r[col("completed")], "true", "{csv}");
    }
    let sim = temp_out("sweep-point");
    run_ok(
        &[
            &["simulate"][..],
            robot,
            &[
                "--set",
                "simulation.duration_s=1",
                "--set",
                "verdict.stopped_mid_path=ignore",
                "--set",
                "controller.kp=80",
                "--no-figures",
                "--quiet",
            ],
        ]
        .concat(),
        &sim,
    );
    let s = json(&sim.join("summary.json"));
    let e: f64 = rows[1][col("max_position_error_m")].parse().unwrap();
    assert_eq!(e, s["max_position_error_m"].as_f64().unwrap());
}

#[test]
fn six_cables_check_compare_workspace_and_sweep() {
    // Tensions from the unique solution of the square system.
    check_compare_workspace_and_sweep(&["--scenario", ROBOT], "unique");
}

#[test]
fn ipanema1_check_compare_workspace_and_sweep() {
    check_compare_workspace_and_sweep(&["--preset", "ipanema1"], "optimal");
}

#[test]
fn sweep_refuses_an_unknown_preset_listing_the_presets() {
    let out = Command::cargo_bin("cprrm")
        .unwrap()
        .args([
            "sweep",
            "--preset",
            "bogus",
            "--vary",
            "controller.kp=40,80",
        ])
        .arg("--out")
        .arg(temp_out("bogus"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(e.contains("bogus") && e.contains("ipanema1"), "{e}");
}
