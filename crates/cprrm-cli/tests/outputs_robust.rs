//! Outputs that survive concurrency and `kill -9`: a run locks its `--out`
//! directory (a second concurrent run refuses with a one-line error naming
//! the lock), its report embeds the figures it rendered (never files that
//! another run replaced), and a run removes the temporary files and the lock
//! that killed runs left behind.

use base64::Engine as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// A PID that does not run: above the kernel's largest `pid_max` (2^22).
const DEAD_PID: u32 = 4_194_999;

fn cprrm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cprrm"))
}

/// A fresh scratch directory, removed when dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn new(test: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("cprrm-robust-{test}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// Hidden files left in `dir`: temporary files and locks.
fn leftovers(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    v.sort();
    v
}

/// `(stem, png bytes)` of the images embedded in a report.
fn embedded(html: &str) -> Vec<(String, Vec<u8>)> {
    html.split("<figure id=\"")
        .skip(1)
        .map(|rest| {
            let stem = rest[..rest.find('"').unwrap()].to_string();
            let at = rest.find("base64,").unwrap() + "base64,".len();
            let b64 = &rest[at..at + rest[at..].find('"').unwrap()];
            let png = base64::engine::general_purpose::STANDARD
                .decode(b64)
                .unwrap();
            (stem, png)
        })
        .collect()
}

/// The report, the summary and the figures of `dir` all come from one run:
/// each embedded image is the PNG file on disk, and the report's key numbers
/// are summary.json's.
fn assert_one_run(dir: &Path) {
    let html = fs::read_to_string(dir.join("report.html")).unwrap();
    let images = embedded(&html);
    assert_eq!(images.len(), 17, "17 figures embedded");
    for (stem, png) in &images {
        let disk = fs::read(dir.join(format!("{stem}.png"))).unwrap();
        assert!(disk == *png, "{stem}.png on disk is not the embedded one");
    }
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let u1 = json["max_abs_voltage_v"][0].as_f64().unwrap();
    let row = format!("<td>max |u| [V] (rating 12 V)</td><td>{u1:.3}</td>");
    assert!(html.contains(&row), "report and summary.json differ: {row}");
}

/// Regression: two runs into one `--out` could leave a report whose text
/// came from one run and whose figures came from the other (the report read
/// the PNGs back from disk).
#[test]
fn concurrent_runs_into_one_out_never_mix_and_the_losers_refuse_in_one_line() {
    let scratch = Scratch::new("concurrent");
    let out = scratch.0.join("out");
    let mut refused = 0;
    let mut succeeded = 0;
    for round in 0..3 {
        // Two scenarios with different numbers, started together.
        let children: Vec<_> = (0..6)
            .map(|k| {
                let mut c = cprrm();
                c.args(["simulate", "-q", "--out"]).arg(&out);
                if (k + round) % 2 == 1 {
                    c.args(["--set", "controller.kp=40"]);
                }
                c.stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for child in children {
            let o = child.wait_with_output().unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            if o.status.success() {
                succeeded += 1;
            } else {
                refused += 1;
                assert_eq!(o.status.code(), Some(1), "{err}");
                assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
                assert!(
                    err.contains(".cprrm.lock") && err.contains("in use"),
                    "{err}"
                );
                assert!(!err.contains("panicked"), "{err}");
            }
        }
        assert_one_run(&out);
        assert_eq!(
            leftovers(&out),
            Vec::<String>::new(),
            "no lock or temp file left"
        );
    }
    assert!(succeeded >= 3, "at least one run per round succeeds");
    eprintln!("{succeeded} runs succeeded, {refused} refused");
}

/// A lock held by a live process makes a run refuse, naming the lock; the
/// output directory is left as it was.
#[test]
fn a_live_lock_is_refused_and_nothing_is_written() {
    let scratch = Scratch::new("live-lock");
    let out = scratch.0.join("out");
    fs::create_dir_all(&out).unwrap();
    // PID 1 runs (init) and has no recorded start time: live.
    fs::write(out.join(".cprrm.lock"), "1\n").unwrap();
    let o = cprrm()
        .args(["simulate", "-q", "--no-figures", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("process 1") && err.contains(".cprrm.lock"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(!out.join("trace.csv").exists());
}

/// Regression: `kill -9` left `.NAME.tmp-PID-N` files of 16-58 MB that later
/// runs never removed. A run removes those of dead PIDs, and takes over the
/// lock of a killed run.
#[test]
fn a_run_removes_the_temp_files_and_the_lock_of_killed_runs() {
    let scratch = Scratch::new("stale");
    let out = scratch.0.join("out");
    fs::create_dir_all(&out).unwrap();
    let big = vec![b'1'; 16 << 20];
    let stale = [
        format!(".trace.csv.tmp-{DEAD_PID}-0"),
        format!(".fig05_theta.png.tmp-{DEAD_PID}-7.png"),
        format!(".report.html.tmp-{DEAD_PID}-33"),
    ];
    for name in &stale {
        fs::write(out.join(name), &big).unwrap();
    }
    // A temporary file of a live process (PID 1) is not ours to remove.
    let live = ".summary.json.tmp-1-0".to_string();
    fs::write(out.join(&live), b"{").unwrap();
    fs::write(out.join(".cprrm.lock"), format!("{DEAD_PID} 99\n")).unwrap();
    let o = cprrm()
        .args(["simulate", "-q", "--no-figures", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(leftovers(&out), vec![live]);
    assert!(out.join("trace.csv").exists());
}

/// Real kills: runs killed with SIGKILL at various moments, then one more
/// run; afterwards there is no temporary file and no lock, and the outputs
/// are one complete run.
#[test]
fn runs_killed_mid_write_leave_nothing_after_the_next_run() {
    let scratch = Scratch::new("kill");
    let out = scratch.0.join("out");
    let mut killed_with_leftovers = 0;
    for k in 0..6u64 {
        let mut child = cprrm()
            .args(["simulate", "-q", "--out"])
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(60 + 70 * k));
        let _ = child.kill(); // SIGKILL on Unix
        let _ = child.wait();
        if out.is_dir() && !leftovers(&out).is_empty() {
            killed_with_leftovers += 1;
        }
    }
    let o = cprrm()
        .args(["simulate", "-q", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(leftovers(&out), Vec::<String>::new());
    assert_one_run(&out);
    eprintln!("{killed_with_leftovers} of 6 kills left files behind");
}

/// Regression: the sweep figures' axes had no units and no mark at the
/// base scenario's (the paper's) design point.
#[test]
fn sweep_figures_have_units_and_the_design_point() {
    let scratch = Scratch::new("sweep-marks");
    let out = scratch.0.join("sweep");
    let o = cprrm()
        .args([
            "sweep",
            "--vary",
            "controller.kp=60,90",
            "--vary",
            "winch[1].r0_m=0.015,0.017",
            "--set",
            "simulation.duration_s=0.3",
            "--set",
            "simulation.output_interval_s=0.01",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line = fs::read_to_string(out.join("figures/sweep_max_position_error.svg")).unwrap();
    assert!(
        line.contains("controller.kp = 75.5"),
        "the paper's kp is marked"
    );
    let map = fs::read_to_string(out.join("figures/heatmap_max_position_error.svg")).unwrap();
    assert!(map.contains("winch[1].r0_m [m]"), "the y axis has its unit");
    assert!(
        map.contains("design point (75.5, 0.0164)"),
        "the paper's design point"
    );
}
