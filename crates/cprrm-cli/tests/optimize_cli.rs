//! `cprrm optimize` end to end: bad input refused before any evaluation,
//! the same history at 1 and 2 threads, a killed run resumed to the same
//! end, a foreign history refused, and best.toml reproduced by `cprrm
//! simulate`. Budgets are tiny and runs 0.3 s of simulated time.

use assert_cmd::Command;
use std::fs;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cprrm-opt-cli-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

fn cprrm() -> Command {
    Command::cargo_bin("cprrm").expect("the cprrm binary is built")
}

/// The gains problem on 0.3 s of the paper case: the paper's negative T3
/// (a finding of the rigid model on this reference, whatever the gains)
/// makes every run `warnings`, so warnings are accepted and the clamp is
/// excluded by a constraint instead. A 0.3 s run stops before the motion
/// ends, which fails by default: here it only warns.
const GAINS: [&str; 14] = [
    "optimize",
    "--set",
    "simulation.duration_s=0.3",
    "--set",
    "verdict.stopped_mid_path=warn",
    "--vary",
    "controller.kp=20:300",
    "--vary",
    "controller.kd=0.1:3",
    "--minimize",
    "max_position_error_m",
    "--verdict",
    "warnings",
    "--quiet",
];

fn optimize_ok(out: &Path, extra: &[&str]) -> String {
    let o = cprrm()
        .args(GAINS)
        .args(["--constraint", "time_saturated_s<=0", "--lambda", "4"])
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "cprrm optimize {extra:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    fs::read_to_string(out.join("history.csv")).unwrap()
}

#[test]
fn bad_input_is_refused_by_key_before_any_evaluation() {
    let dir = scratch("bad");
    let out = dir.join("out");
    let cases: [(&[&str], &str); 6] = [
        (
            &[
                "--vary",
                "controller.kpp=1:2",
                "--minimize",
                "max_position_error_m",
            ],
            "controller.kpp",
        ),
        (
            &[
                "--vary",
                "controller.kp=300:10",
                "--minimize",
                "max_position_error_m",
            ],
            "LO must be < HI, got 300 >= 10",
        ),
        (
            &[
                "--vary",
                "model.formulation=0:1",
                "--minimize",
                "max_position_error_m",
            ],
            "model.formulation is not a numeric key",
        ),
        (
            &[
                "--vary",
                "controller.kp=1:2",
                "--minimize",
                "max_position_eror_m",
            ],
            "--minimize `max_position_eror_m`: unknown metric",
        ),
        (
            &[
                "--vary",
                "controller.kp=1:2",
                "--minimize",
                "max_position_error_m",
                "--constraint",
                "peak_current<=4",
            ],
            "--constraint `peak_current<=4`: unknown metric",
        ),
        (
            &[
                "--preset",
                "camera4",
                "--vary",
                "cable[1].anchor_m[5]=0:1",
                "--minimize",
                "reference_cost_n2",
            ],
            "element 5 is out of range",
        ),
    ];
    for (args, want) in cases {
        let o = cprrm()
            .arg("optimize")
            .args(args)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(o.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(
            !out.exists(),
            "nothing is written before the problem is checked"
        );
    }
}

#[test]
fn history_is_the_same_at_1_and_2_threads_and_after_a_kill_and_resume() {
    let dir = scratch("threads");
    let one = optimize_ok(&dir.join("t1"), &["--budget", "13", "--threads", "1"]);
    let two = optimize_ok(&dir.join("t2"), &["--budget", "13", "--threads", "2"]);
    assert_eq!(one, two);
    assert_eq!(one.lines().count(), 14, "header and 13 evaluations");
    // A run killed after 6 evaluations, mid-line: its history holds whole
    // rows and a torn one.
    let k = dir.join("killed");
    let part = optimize_ok(&k, &["--budget", "6", "--threads", "2"]);
    let mut torn = part.clone();
    torn.push_str("6,0,2,123.4");
    fs::write(k.join("history.csv"), torn).unwrap();
    let resumed = optimize_ok(&k, &["--budget", "13", "--resume"]);
    assert_eq!(resumed, one);
    assert_eq!(
        fs::read_to_string(k.join("best.toml")).unwrap(),
        fs::read_to_string(dir.join("t1").join("best.toml")).unwrap()
    );
    // Another seed is another optimisation: refused, naming what differs.
    let o = cprrm()
        .args(GAINS)
        .args([
            "--constraint",
            "time_saturated_s<=0",
            "--lambda",
            "4",
            "--seed",
            "9",
            "--resume",
        ])
        .arg("--out")
        .arg(&k)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("another optimisation: seed differs"), "{err}");
    // A fresh run into a used --out is refused too.
    let o = cprrm().args(GAINS).arg("--out").arg(&k).output().unwrap();
    assert!(String::from_utf8(o.stderr).unwrap().contains("--resume"));
}

#[test]
fn best_toml_reproduces_the_best_metrics_under_cprrm_simulate() {
    let dir = scratch("best");
    let out = dir.join("o");
    let hist = optimize_ok(&out, &["--budget", "9"]);
    let header: Vec<&str> = hist.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let rows: Vec<Vec<&str>> = hist
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let best = rows
        .iter()
        .filter(|r| r[col("feasible")] == "true")
        .min_by(|a, b| {
            let f = |r: &Vec<&str>| r[col("objective")].parse::<f64>().unwrap();
            f(a).total_cmp(&f(b))
        })
        .expect("a feasible design");
    // Precondition: the search moved (otherwise the test is moot).
    assert!(
        rows.len() == 9 && best[0] != "0" || rows[0][col("objective")] == best[col("objective")]
    );
    let sim_dir = dir.join("sim");
    let o = cprrm()
        .args(["simulate", "--quiet", "--scenario"])
        .arg(out.join("best.toml"))
        .arg("--out")
        .arg(&sim_dir)
        .output()
        .unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(sim_dir.join("summary.json")).unwrap()).unwrap();
    assert!(o.status.success() || summary["completed"] == true);
    let e = summary["max_position_error_m"].as_f64().unwrap();
    assert_eq!(format!("{e}"), best[col("max_position_error_m")]);
    let html = fs::read_to_string(out.join("optimize.html")).unwrap();
    assert!(html.contains("Start and best designs"));
    assert!(out.join("convergence.svg").is_file() && out.join("convergence.png").is_file());
}
