//! Issue 18 from the command line: verdicts that follow the scenario's
//! limits and severities, one reference check, and the adversarial answers
//! of `sweep merge` and a resumed sweep.

use assert_cmd::Command;
use std::fs;
use std::path::{Path, PathBuf};

/// A short motion in the middle of the box (0.02 m in about 0.34 s of a
/// 0.6 s run): the paper's robot tracks it with all tensions positive.
const SHORT_OK: &str = "\
name = \"short-ok\"
[[winch]]
[[winch]]
[[winch]]
[trajectory]
start_m = [0.25, 0.22, -0.25]
end_m = [0.27, 0.22, -0.25]
ramp_s = 0.1
[simulation]
duration_s = 0.6
";

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cprrm-verdicts-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    fs::write(dir.join("ok.toml"), SHORT_OK).unwrap();
    dir
}

fn cprrm() -> Command {
    Command::cargo_bin("cprrm").expect("the cprrm binary is built")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs `cprrm args`; returns (exit code, stdout, stderr).
fn run(args: &[&str]) -> (i32, String, String) {
    let o = cprrm().args(args).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A PID that ran and has exited (so it is dead now, barring reuse).
fn dead_pid() -> u32 {
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let pid = child.id();
    child.wait().unwrap();
    assert!(
        !Path::new(&format!("/proc/{pid}")).exists(),
        "precondition: process {pid} is gone"
    );
    pid
}

#[test]
fn sweep_merge_refuses_to_overwrite_one_of_its_inputs() {
    //! `sweep merge --out` naming one of its shards replaced that shard by
    //! the merge.
    let dir = scratch("merge-out");
    let out = dir.join("shards");
    for shard in ["1/2", "2/2"] {
        let sc = dir.join("ok.toml");
        let (code, _, err) = run(&[
            "sweep",
            "-q",
            "--scenario",
            s(&sc),
            "--out",
            s(&out),
            "--vary",
            "controller.kp=60:80:2",
            "--shard",
            shard,
        ]);
        assert_eq!(code, 0, "{err}");
    }
    let shard1 = out.join("sweep.shard-1-of-2.csv");
    let shard2 = out.join("sweep.shard-2-of-2.csv");
    let before = fs::read(&shard1).unwrap();
    // Named the same, and by another spelling of the same path.
    let other_spelling = out.join("..").join("shards").join("sweep.shard-1-of-2.csv");
    for target in [&shard1, &other_spelling] {
        let (code, _, err) = run(&["sweep", "merge", s(&shard1), s(&shard2), "--out", s(target)]);
        assert_eq!(code, 1, "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(
            err.contains("--out") && err.contains("is one of the input files"),
            "{err}"
        );
        assert_eq!(fs::read(&shard1).unwrap(), before, "the shard is untouched");
    }
    // A new file is fine.
    let (code, _, err) = run(&[
        "sweep",
        "merge",
        s(&shard1),
        s(&shard2),
        "--out",
        s(&dir.join("all.csv")),
    ]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_resumed_sweep_removes_the_temporary_files_of_killed_runs() {
    //! A killed sweep's `.sweep.html.tmp-PID-N` survived the resumed run.
    let dir = scratch("stale-temps");
    let out = dir.join("out");
    let sc = dir.join("ok.toml");
    let args = [
        "sweep",
        "-q",
        "--scenario",
        s(&sc),
        "--out",
        s(&out),
        "--vary",
        "controller.kp=60:80:2",
    ];
    let (code, _, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    let pid = dead_pid();
    let stale = [
        out.join(format!(".sweep.html.tmp-{pid}-3")),
        out.join("figures")
            .join(format!(".tracking.svg.tmp-{pid}-0")),
    ];
    // A temporary file of a live process (this test) stays.
    let live = out.join(format!(".sweep.html.tmp-{}-0", std::process::id()));
    for f in stale.iter().chain([&live]) {
        fs::create_dir_all(f.parent().unwrap()).unwrap();
        fs::write(f, "cut mid-write").unwrap();
    }
    let (code, _, err) = run(&[&args[..], &["--resume"]].concat());
    assert_eq!(code, 0, "{err}");
    for f in &stale {
        assert!(!f.exists(), "{} survived the resumed run", f.display());
    }
    assert!(live.exists(), "a live process's file is not ours to remove");
}

#[test]
fn simulate_prints_exactly_what_check_prints() {
    //! `simulate` sampled its check every 10 ms, `cprrm check` every 1 ms,
    //! and the two gave different stretch ends.
    let dir = scratch("one-check");
    for preset in [&["--preset", "camera4"][..], &["--preset", "paper"][..]] {
        let sets = [
            "--set",
            "simulation.duration_s=1.5",
            "--set",
            "tension.min_n=3",
            "--set",
            "tension.max_n=10",
            // No tensions hold camera4 still within 3-10 N at its start:
            // started in equilibrium it would stop at t = 0.
            "--set",
            "simulation.start=rest",
        ];
        let (code, check, err) = run(&[&["check"][..], preset, &sets].concat());
        assert_eq!(code, 0, "{err}");
        assert!(
            check.starts_with("check (ideal inverse dynamics of the reference): "),
            "{check}"
        );
        assert!(check.contains("stretch"), "the limits are broken: {check}");
        let out = dir.join("run");
        let (code, sim, err) = run(&[
            &["simulate", "--no-figures", "--out", s(&out)][..],
            preset,
            &sets,
        ]
        .concat());
        assert_eq!(code, 0, "{err}");
        let at = sim.find("check (").expect("simulate prints the check");
        let end = sim.rfind("wrote ").expect("and where it wrote");
        assert_eq!(&sim[at..end], check, "to the character");
    }
}

#[test]
fn the_exit_status_follows_the_verdict_when_asked() {
    let dir = scratch("exit-status");
    let sc = dir.join("ok.toml");
    let out = dir.join("out");
    let base = [
        "simulate",
        "-q",
        "--no-figures",
        "--scenario",
        s(&sc),
        "--out",
        s(&out),
    ];
    let (code, _, err) = run(&[&base[..], &["--exit-status-from-verdict"]].concat());
    assert_eq!(code, 0, "an ok run: {err}");
    // A 50 N minimum tension: a warning (3), without the option 0.
    let low = ["--set", "tension.min_n=50"];
    let (code, _, _) = run(&[&base[..], &low[..]].concat());
    assert_eq!(code, 0);
    let (code, _, err) = run(&[&base[..], &low[..], &["--exit-status-from-verdict"]].concat());
    assert_eq!(code, 3, "{err}");
    assert!(err.is_empty(), "the summary says why, no error line: {err}");
    // --strict makes it fail (4), and so does a run stopped mid-path.
    let (code, _, _) = run(&[
        &base[..],
        &low[..],
        &["--strict", "--exit-status-from-verdict"],
    ]
    .concat());
    assert_eq!(code, 4);
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["verdict"], "failed");
    let f = &json["findings"][0];
    assert_eq!(f["kind"], "tension_below_min");
    assert_eq!(f["severity"], "fail");
    assert!(f["cables"].as_array().is_some_and(|c| !c.is_empty()));
    assert!(f["intervals"][0]["t_start_s"].is_number());
    assert!(f["worst"].as_f64().unwrap() < 50.0);
    let (code, _, _) = run(&[
        &base[..],
        &[
            "--set",
            "simulation.duration_s=0.2",
            "--exit-status-from-verdict",
        ],
    ]
    .concat());
    assert_eq!(code, 4);
}

#[test]
fn the_rig_with_3_to_10_n_limits_names_the_cables_and_the_limits() {
    let dir = scratch("rig");
    let (code, text, err) = run(&[
        "simulate",
        "--preset",
        "camera4",
        "--no-figures",
        "--out",
        s(&dir.join("out")),
        "--set",
        "tension.min_n=3",
        "--set",
        "tension.max_n=10",
        "--set",
        "simulation.start=rest",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(text.contains("verdict: WARNINGS"), "{text}");
    assert!(
        text.contains("- warn: cable ")
            && (text.contains("3 N minimum (tension.min_n)")
                || text.contains("10 N maximum (tension.max_n)")),
        "{text}"
    );
    // A bad severity is one line naming the key.
    let (code, _, err) = run(&["check", "--set", "verdict.speed=loud"]);
    assert_eq!(code, 1);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("verdict.speed"), "{err}");
}

#[test]
fn a_plant_only_sweep_reports_each_controller_s_robustness() {
    let dir = scratch("plant-only");
    let sc = dir.join("ok.toml");
    let out = dir.join("rob");
    let (code, text, err) = run(&[
        "sweep",
        "--scenario",
        s(&sc),
        "--out",
        s(&out),
        "--plant-only",
        "--vary",
        "controller.kind=pid,pid-feedforward",
        "--vary",
        "carrier.mass_kg=0.25:0.4:3",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        text.contains("robustness (the controller's model held at the base scenario"),
        "{text}"
    );
    for c in [
        "  pid: 3 runs, worst max |p_ref - p| ",
        "  pid-feedforward: 3 runs",
    ] {
        assert!(text.contains(c), "{text}");
    }
    let csv = fs::read_to_string(out.join("robustness.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(out.join("figures/robustness.svg").is_file());
    // The feedforward believes the base mass: its error grows with the
    // plant's mass error, unlike a sweep where the controller knows it.
    let knows = dir.join("knows");
    let (code, _, err) = run(&[
        "sweep",
        "-q",
        "--scenario",
        s(&sc),
        "--out",
        s(&knows),
        "--vary",
        "controller.kind=pid-feedforward",
        "--vary",
        "carrier.mass_kg=0.25:0.4:3",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_ne!(
        fs::read_to_string(knows.join("sweep.csv"))
            .unwrap()
            .lines()
            .nth(2),
        fs::read_to_string(out.join("sweep.csv"))
            .unwrap()
            .lines()
            .nth(5),
        "the held model changes the run at mass 0.25"
    );
    let (code, _, err) = run(&[
        "sweep",
        "--scenario",
        s(&sc),
        "--out",
        s(&dir.join("none")),
        "--plant-only",
        "--vary",
        "controller.kp=60:80:2",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--plant-only: no --vary key is of the plant"),
        "{err}"
    );
}
