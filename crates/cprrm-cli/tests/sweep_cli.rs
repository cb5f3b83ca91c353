//! `cprrm sweep` end to end: the grid's CSV and figures, failing values,
//! shards merged back into the unsharded CSV, and one-line errors for bad
//! options. Runs are kept short (0.5 s of simulated time).

use assert_cmd::Command;
use std::fs;
use std::path::{Path, PathBuf};

/// A short scenario: the case study's defaults, 0.5 s long.
const SHORT: &str = "\
name = \"sweep-test\"
[[winch]]
[[winch]]
[[winch]]
[simulation]
duration_s = 0.5
# 0.5 s of the 6.3 s motion: stopping there warns instead of failing.
[verdict]
stopped_mid_path = \"warn\"
";

/// A fresh scratch directory holding the short scenario as `short.toml`.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cprrm-sweep-cli-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    fs::write(dir.join("short.toml"), SHORT).unwrap();
    dir
}

fn cprrm() -> Command {
    Command::cargo_bin("cprrm").expect("the cprrm binary is built")
}

/// `cprrm sweep --scenario short.toml --out <dir>/<out> -q <args>`; asserts
/// success and returns stdout.
fn sweep_ok(dir: &Path, out: &str, args: &[&str]) -> String {
    let output = cprrm()
        .arg("sweep")
        .arg("--scenario")
        .arg(dir.join("short.toml"))
        .arg("--out")
        .arg(dir.join(out))
        .args(args)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "cprrm sweep {args:?} failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).unwrap()
}

/// Stderr of a failing `cprrm` call, asserted to be a single line.
fn one_line_error(args: &[&str]) -> String {
    let output = cprrm().args(args).output().unwrap();
    assert!(!output.status.success(), "cprrm {args:?} must fail");
    let err = String::from_utf8(output.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    err
}

fn read(p: impl AsRef<Path>) -> String {
    let p = p.as_ref();
    fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

const GRID: [&str; 4] = [
    "--vary",
    "controller.kp=40:120:3",
    "--vary",
    "controller.kd=0.3:1.5:2",
];

#[test]
fn grid_writes_six_rows_heatmaps_and_a_page_and_shards_merge_back() {
    let dir = scratch("grid");
    let stdout = sweep_ok(&dir, "all", &GRID);
    // 0.5 s of the 6.3 s motion: every run stops mid-path, with a warning.
    assert!(
        stdout.starts_with("sweep: 6 runs: 0 ok, 6 with warnings, 0 failed, "),
        "{stdout}"
    );
    assert!(stdout.contains("runs/s on "), "{stdout}");
    assert!(stdout.contains("no run is ok: "), "{stdout}");
    assert!(
        stdout.contains("best of the runs with warnings (NOT ok) by max |p_ref - p|: run "),
        "{stdout}"
    );

    let csv = read(dir.join("all/sweep.csv"));
    let lines: Vec<&str> = csv.lines().collect();
    // A plain CSV (header first, as pandas.read_csv expects); the identity
    // is in the sidecar.
    assert_eq!(lines.len(), 7, "header and 6 rows:\n{csv}");
    assert!(lines[0].starts_with("index,controller.kp,"), "{}", lines[0]);
    let side: serde_json::Value = serde_json::from_str(&read(dir.join("all/sweep.json"))).unwrap();
    assert_eq!(side["format"], "cprrm sweep");
    assert_eq!(side["runs"], 6);
    assert_eq!(
        lines[0],
        "index,controller.kp,controller.kd,completed,verdict,t_reached_s,max_position_error_m,\
         max_theta_error_rad,max_abs_voltage_v,time_saturated_s,min_tension_n,\
         time_negative_or_slack_s,region_switches,rhs_evals,verdict_reasons,error"
    );
    // Row-major, the last axis fastest.
    let points: Vec<String> = lines[1..]
        .iter()
        .map(|l| l.split(',').take(4).collect::<Vec<_>>().join(","))
        .collect();
    assert_eq!(
        points,
        [
            "0,40,0.3,true",
            "1,40,1.5,true",
            "2,80,0.3,true",
            "3,80,1.5,true",
            "4,120,0.3,true",
            "5,120,1.5,true"
        ]
    );
    for stem in ["max_position_error", "max_abs_voltage", "min_tension"] {
        for ext in ["svg", "png"] {
            let f = dir.join(format!("all/figures/heatmap_{stem}.{ext}"));
            assert!(f.is_file(), "{} exists", f.display());
        }
    }
    assert!(dir
        .join("all/figures/sweep_max_position_error.png")
        .is_file());
    let html = read(dir.join("all/sweep.html"));
    assert!(html.contains("controller.kd") && html.contains("data:image/png;base64,"));

    // Two shards, merged in the wrong order, give the unsharded CSV.
    let s2 = sweep_ok(
        &dir,
        "shards",
        &[&GRID[..], &["--shard", "2/2", "-q"]].concat(),
    );
    assert!(s2.is_empty(), "--quiet prints nothing: {s2}");
    let s1 = sweep_ok(&dir, "shards", &[&GRID[..], &["--shard", "1/2"]].concat());
    assert!(s1.contains("(shard 1/2: runs 0 to 2 of 6)"), "{s1}");
    assert!(!dir.join("shards/sweep.csv").exists());
    assert!(
        !dir.join("shards/figures").exists(),
        "no figures for a shard"
    );
    let shard1 = dir.join("shards/sweep.shard-1-of-2.csv");
    let shard2 = dir.join("shards/sweep.shard-2-of-2.csv");
    assert_eq!(read(&shard1).lines().count(), 4);
    let merged = dir.join("merged/all.csv");
    let renamed = dir.join("shards/first.csv");
    fs::copy(&shard1, &renamed).unwrap();
    // A renamed shard takes its sidecar along.
    fs::copy(
        dir.join("shards/sweep.shard-1-of-2.json"),
        dir.join("shards/first.json"),
    )
    .unwrap();
    cprrm()
        .args(["sweep", "merge"])
        .arg(&shard2)
        .arg(&shard1)
        .arg("--out")
        .arg(&merged)
        .assert()
        .success();
    assert_eq!(read(&merged), csv);
    assert_eq!(
        read(dir.join("merged/all.json")),
        read(dir.join("all/sweep.json")),
        "the merge writes the whole sweep's sidecar"
    );

    // The merged CSV draws the unsharded sweep's figures and page.
    let out = cprrm()
        .args(["sweep", "merge"])
        .arg(&shard1)
        .arg(&shard2)
        .arg("--out")
        .arg(&merged)
        .arg("--figures")
        .arg(dir.join("merged"))
        .arg("--scenario")
        .arg(dir.join("short.toml"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        stdout.contains("sweep: 6 runs: 0 ok, 6 with warnings, 0 failed\n"),
        "{stdout}"
    );
    assert!(
        stdout.contains("best of the runs with warnings (NOT ok)"),
        "{stdout}"
    );
    let names = |d: PathBuf| {
        let mut v: Vec<String> = fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(
        names(dir.join("merged/figures")),
        names(dir.join("all/figures"))
    );
    let page = read(dir.join("merged/sweep.html"));
    assert!(page.contains("sweep-test") && page.contains("data:image/png;base64,"));
    // Half a sweep is refused: the identity knows it has 6 runs.
    let err = one_line_error(&[
        "sweep",
        "merge",
        renamed.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
        "--figures",
        dir.join("merged").to_str().unwrap(),
    ]);
    assert!(
        err.contains("3 of 6 runs missing (first: 3, 4, 5)"),
        "{err}"
    );

    // A missing shard is refused, by name and by count.
    let err = one_line_error(&[
        "sweep",
        "merge",
        shard1.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(err.contains("shard 2 of 2 missing"), "{err}");
    let err = one_line_error(&[
        "sweep",
        "merge",
        renamed.to_str().unwrap(),
        "--total",
        "6",
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(
        err.contains("3 of 6 runs missing (first: 3, 4, 5)"),
        "{err}"
    );
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failing_value_is_a_row_not_an_abort() {
    let dir = scratch("failing");
    let stdout = sweep_ok(
        &dir,
        "out",
        &["--vary", "controller.kp=-1,60", "--keep-traces"],
    );
    assert!(
        stdout.contains("2 runs: 0 ok, 1 with warnings, 1 failed"),
        "{stdout}"
    );
    assert!(
        stdout.contains(
            "first failure: run 0 (controller.kp = -1): controller.kp must be > 0, got -1"
        ),
        "{stdout}"
    );
    let csv = read(dir.join("out/sweep.csv"));
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3, "{csv}");
    assert_eq!(
        lines[1],
        "0,-1,false,failed,,,,,,,,,,\"controller.kp must be > 0, got -1\",\"controller.kp must be > 0, got -1\""
    );
    assert!(
        lines[2].starts_with("1,60,true,warnings,0.5,"),
        "{}",
        lines[2]
    );
    assert!(lines[2].ends_with(','), "no error: {}", lines[2]);
    // The good run's trace is kept, with the columns of `cprrm simulate`.
    let trace = read(dir.join("out/traces/run-1.csv"));
    assert!(trace.starts_with("t,x,y,z,"), "{}", &trace[..40]);
    assert_eq!(trace.lines().count(), 1 + 501);
    assert!(
        !dir.join("out/traces/run-0.csv").exists(),
        "run 0 never started"
    );
    // A one-axis sweep gets line plots, no heatmaps.
    assert!(dir.join("out/figures/sweep_max_abs_voltage.svg").is_file());
    assert!(!dir.join("out/figures/heatmap_max_abs_voltage.svg").exists());
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_options_fail_before_any_run_with_one_line_naming_the_key() {
    let dir = scratch("bad");
    let sc = dir.join("short.toml");
    let sc = sc.to_str().unwrap();
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    let base = ["sweep", "--scenario", sc, "--out", out, "--vary"];
    let err = one_line_error(&[&base[..], &["controler.kp=40,60"]].concat());
    assert!(
        err.starts_with(
            "error: --vary: axis `controler.kp=40,60`: controler.kp is not a scenario key"
        ),
        "{err}"
    );
    let err = one_line_error(&[&base[..], &["controller.kp=40:120:0"]].concat());
    assert_eq!(
        err.trim_end(),
        "error: --vary: axis `controller.kp=40:120:0`: COUNT must be >= 1, got 0"
    );
    let err = one_line_error(&[&base[..], &["controller.kp=fast,slow"]].concat());
    assert!(
        err.contains("controller.kp cannot be set to `fast`"),
        "{err}"
    );
    assert!(!dir.join("out/sweep.csv").exists(), "nothing ran");
    // clap's own errors for --shard are not one line, but name the rule.
    let output = cprrm()
        .args([&base[..], &["controller.kp=40,60", "--shard", "3/2"]].concat())
        .output()
        .unwrap();
    assert!(!output.status.success());
    let err = String::from_utf8(output.stderr).unwrap();
    assert!(err.contains("K must be in 1..=2"), "{err}");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn help_documents_units_defaults_and_sharding() {
    let output = cprrm().args(["sweep", "--help"]).output().unwrap();
    assert!(output.status.success());
    let help = String::from_utf8(output.stdout).unwrap();
    for needle in [
        "--vary <KEY=SPEC>",
        "START:STOP:COUNT",
        "--shard <K/N>",
        "SLURM_ARRAY_TASK_ID",
        "cprrm sweep merge",
        "[default: out/sweep]",
        "--threads <N>",
        "--keep-traces",
    ] {
        assert!(help.contains(needle), "`{needle}` in --help:\n{help}");
    }
    let output = cprrm().args(["sweep", "merge", "--help"]).output().unwrap();
    assert!(output.status.success());
    assert!(String::from_utf8(output.stdout)
        .unwrap()
        .contains("--total <N>"));
}
