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
        let (code, _, err) = run(&[
            "sweep",
            "-q",
            "--scenario",
            s(&dir.join("ok.toml")),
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
    let args = [
        "sweep",
        "-q",
        "--scenario",
        s(&dir.join("ok.toml")),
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
