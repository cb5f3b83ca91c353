//! `cprrm` end to end: scenario validation and option errors as one-line
//! messages that name the key, the `winch` table, the printed scenario, the
//! case study's outputs (trace, summary, figures, report), the literal
//! formulation's singularity, the winch comparison, the help texts and the
//! exit codes (0 success, 1 error, 2 usage).
//!
//! The full default simulation runs twice (once through `simulate`, once with
//! no arguments); everything else is short or skips the figures.

use assert_cmd::Command;
use cprrm_scenario::Scenario;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;

/// The three `[[winch]]` tables every scenario needs; the rest defaults to
/// the case study.
const WINCHES: &str = "[[winch]]\n[[winch]]\n[[winch]]\n";

/// The 17 figures of a run, without extension.
const FIGURES: [&str; 17] = [
    "fig03_speed",
    "fig04_voltage",
    "fig05_theta",
    "fig06_theta_error",
    "fig07_omega",
    "fig08_position",
    "fig09_position_error",
    "fig10_velocity",
    "fig11_torque",
    "fig12_radius",
    "fig13_radius_rate",
    "fig14_free_length",
    "fig15_free_length_rate",
    "fig16_gamma",
    "fig17_tension",
    "fig18_current",
    "fig19_robot",
];

/// The columns of `trace.csv`.
const TRACE_HEADER: &str = "t,x,y,z,x_ref,y_ref,z_ref,vx,vy,vz,vx_ref,vy_ref,vz_ref,vc,vc_ref,\
theta1,theta2,theta3,theta1_ref,theta2_ref,theta3_ref,omega1,omega2,omega3,omega1_ref,omega2_ref,\
omega3_ref,u1,u2,u3,i1,i2,i3,M1,M2,M3,M1_ref,M2_ref,M3_ref,T1,T2,T3,R1,R2,R3,dR1,dR2,dR3,lw1,lw2,\
lw3,dlw1,dlw2,dlw3,gamma1,gamma2,gamma3,region1,region2,region3";

/// A fresh scratch directory under the system temp directory, named after
/// the test and the process; removed when dropped (also when the test fails).
struct Scratch(PathBuf);

impl Scratch {
    fn new(test: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("cprrm-cli-{test}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }

    fn path(&self, rel: &str) -> PathBuf {
        self.0.join(rel)
    }

    /// Write `text` to `rel` and return its path.
    fn write(&self, rel: &str, text: &str) -> PathBuf {
        let p = self.path(rel);
        fs::write(&p, text).unwrap();
        p
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

fn cprrm() -> Command {
    Command::cargo_bin("cprrm").expect("the cprrm binary is built")
}

fn run(cmd: &mut Command) -> Output {
    cmd.output().expect("cprrm runs")
}

fn stdout_of(out: &Output) -> String {
    String::from_utf8(out.stdout.clone()).expect("stdout is UTF-8")
}

fn stderr_of(out: &Output) -> String {
    String::from_utf8(out.stderr.clone()).expect("stderr is UTF-8")
}

/// Assert `out` is a clean failure: exit code 1 and exactly one stderr line
/// `error: ...` without a panic or backtrace hint. Returns the message after
/// `error: `.
fn one_line_error(out: &Output) -> String {
    let err = stderr_of(out);
    assert_eq!(out.status.code(), Some(1), "exit code 1; stderr: {err}");
    assert!(
        err.ends_with('\n') && err.matches('\n').count() == 1,
        "stderr is one line: {err:?}"
    );
    assert!(!err.contains("panicked"), "no panic: {err}");
    assert!(!err.contains("RUST_BACKTRACE"), "no backtrace hint: {err}");
    err.strip_prefix("error: ")
        .unwrap_or_else(|| panic!("stderr starts with `error: `: {err:?}"))
        .trim_end()
        .to_string()
}

/// Assert `out` succeeded (exit code 0); returns stdout.
fn success(out: &Output) -> String {
    assert_eq!(
        out.status.code(),
        Some(0),
        "exit code 0; stderr: {}",
        stderr_of(out)
    );
    stdout_of(out)
}

fn read(p: impl AsRef<Path>) -> String {
    let p = p.as_ref();
    fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn read_json(p: impl AsRef<Path>) -> serde_json::Value {
    serde_json::from_str(&read(p)).expect("summary.json parses")
}

/// `cprrm simulate --scenario <file> --out <dir>` on a scenario holding
/// `text`; asserts a one-line failure that wrote no output directory, and
/// returns the message and the scenario's path.
fn simulate_refuses(test: &str, text: &str) -> (String, String) {
    let dir = Scratch::new(test);
    let file = dir.write("scenario.toml", text);
    let out_dir = dir.path("out");
    let out = run(cprrm()
        .arg("simulate")
        .arg("--scenario")
        .arg(&file)
        .arg("--out")
        .arg(&out_dir)
        .arg("-q"));
    let msg = one_line_error(&out);
    assert!(
        !out_dir.exists(),
        "a refused scenario writes nothing ({msg})"
    );
    (msg, file.display().to_string())
}

/// A CSV field as a number; `what` says where it is, for the message.
fn parse_f64(field: &str, what: &str) -> f64 {
    field
        .parse::<f64>()
        .unwrap_or_else(|e| panic!("{what}: `{field}` is not a number: {e}"))
}

// ---------------------------------------------------------------------------
// Scenario validation through `cprrm simulate`
// ---------------------------------------------------------------------------

#[test]
fn unknown_key_names_the_key_and_line() {
    let (msg, file) = simulate_refuses(
        "unknown-key",
        &format!("{WINCHES}[carrier]\nmas_kg = 1.0\n"),
    );
    assert_eq!(
        msg,
        format!(
            "{file}: 5:1: carrier.mas_kg: unknown field `mas_kg`, expected `mass_kg` or `gravity_m_per_s2`"
        )
    );
    // Without the winch tables the unknown key is still what is reported.
    let (msg, file) = simulate_refuses("unknown-key-alone", "[carrier]\nmas_kg = 1.0\n");
    assert!(
        msg.starts_with(&format!(
            "{file}: 2:1: carrier.mas_kg: unknown field `mas_kg`"
        )),
        "{msg}"
    );
}

#[test]
fn wrong_type_names_the_key() {
    let (msg, file) = simulate_refuses(
        "wrong-type",
        &format!("{WINCHES}[controller]\nkp = \"fast\"\n"),
    );
    assert_eq!(
        msg,
        format!("{file}: 5:6: controller.kp: invalid type: string \"fast\", expected f64 or an array of f64 (one per cable)")
    );
}

#[test]
fn non_positive_values_name_the_key_and_the_bound() {
    let cases = [
        (
            format!("{WINCHES}[carrier]\nmass_kg = 0\n"),
            "carrier.mass_kg must be > 0, got 0",
        ),
        (
            "[[winch]]\n[[winch]]\nr0_m = -0.01\n[[winch]]\n".to_string(),
            "winch[2].r0_m must be > 0, got -0.01",
        ),
        (
            "[[winch]]\n[[winch]]\n[[winch]]\ncable_diameter_m = -0.001\n".to_string(),
            "winch[3].cable_diameter_m must be > 0, got -0.001",
        ),
        (
            format!("{WINCHES}[controller]\nkp = 0\n"),
            "controller.kp must be > 0, got 0",
        ),
        (
            format!("{WINCHES}[controller]\nkd = -1\n"),
            "controller.kd must be >= 0, got -1",
        ),
        (
            format!("{WINCHES}[simulation]\nduration_s = 0\n"),
            "simulation.duration_s must be > 0, got 0",
        ),
    ];
    for (k, (text, expected)) in cases.iter().enumerate() {
        let (msg, _) = simulate_refuses(&format!("non-positive-{k}"), text);
        assert_eq!(msg, *expected, "scenario:\n{text}");
    }
}

#[test]
fn non_finite_values_are_refused() {
    let (msg, _) = simulate_refuses("nan", &format!("{WINCHES}[controller]\nkp = nan\n"));
    assert_eq!(msg, "controller.kp must be finite, got nan");
    let (msg, _) = simulate_refuses("inf", &format!("{WINCHES}[simulation]\nduration_s = inf\n"));
    assert_eq!(msg, "simulation.duration_s must be finite, got inf");
}

#[test]
fn end_point_outside_the_box_is_refused() {
    let (msg, _) = simulate_refuses(
        "outside",
        &format!("{WINCHES}[trajectory]\nend_m = [0.6, 0.31, -0.1]\n"),
    );
    assert_eq!(
        msg,
        "trajectory.end_m = [0.6, 0.31, -0.1] m is outside the workspace box \
         0 <= x <= 0.5, 0 <= y <= 0.44, -0.5 <= z < 0 m"
    );
}

#[test]
fn output_interval_longer_than_the_run_is_refused() {
    let (msg, _) = simulate_refuses(
        "interval",
        &format!("{WINCHES}[simulation]\nduration_s = 1\noutput_interval_s = 2\n"),
    );
    assert_eq!(
        msg,
        "simulation.output_interval_s must be <= simulation.duration_s = 1 s, got 2"
    );
}

#[test]
fn a_trace_too_large_to_hold_is_refused_with_its_size() {
    let (msg, _) = simulate_refuses(
        "huge",
        &format!("{WINCHES}[simulation]\nduration_s = 1e9\n"),
    );
    // The estimate is 1e12 + 1 samples of the library's Sample.
    let mut sc = Scenario::paper();
    sc.set("simulation.duration_s", "1e9").unwrap();
    let mib = sc.estimated_trace_bytes() as f64 / (1u64 << 20) as f64;
    assert!(
        mib > 1e8,
        "precondition: 1e12 samples take > 1e8 MiB ({mib})"
    );
    assert_eq!(
        msg,
        format!(
            "simulation.duration_s = 1e9 s at simulation.output_interval_s = 0.001 s needs a trace \
             of about {mib:.0} MiB, more than simulation.max_trace_mib = 2048"
        )
    );
}

#[test]
fn bad_overrides_name_the_option_and_the_allowed_values() {
    let dir = Scratch::new("overrides");
    let out_dir = dir.path("out");
    let refuse = |args: &[&str]| {
        let out = run(cprrm()
            .arg("simulate")
            .args(args)
            .arg("--out")
            .arg(&out_dir));
        let msg = one_line_error(&out);
        assert!(!out_dir.exists(), "nothing written for {args:?}");
        msg
    };
    assert_eq!(
        refuse(&["--set", "controller.kq=1"]),
        "--set controller.kq=1: controller.kq is not a scenario key \
         (unknown field `kq`, expected one of `kind`, `kp`, `ki`, `kd`, `u_max_v`, `kp_task_per_s2`, `kd_task_per_s`, `ki_task_per_s3`, `tension_method`, `period_s`, `encoder_counts_per_turn`, `voltage_resolution_v`, `delay`, `angle_noise_rad`, `rate_noise_rad_per_s`, `current_noise_a`, `encoder_offset_rad`, `model`)"
    );
    assert_eq!(
        refuse(&["--set", "winch[4].r0_m=0.01"]),
        "--set winch[4].r0_m=0.01: winch[4].r0_m addresses winch 4, but winch numbers are \
         1-based, 1 to 3 (the scenario has 3 winches)"
    );
    assert_eq!(
        refuse(&["--set", "controller.kp"]),
        "--set expects KEY=VALUE, got `controller.kp`"
    );

    // A valid override that the validator refuses still names the key.
    assert_eq!(
        refuse(&["--set", "controller.kp=0"]),
        "controller.kp must be > 0, got 0"
    );
}

#[test]
fn a_missing_scenario_file_is_named() {
    let dir = Scratch::new("missing-file");
    let missing = dir.path("no-such-dir/none.toml");
    let out = run(cprrm()
        .arg("simulate")
        .arg("--scenario")
        .arg(&missing)
        .arg("--out")
        .arg(dir.path("out")));
    let msg = one_line_error(&out);
    assert!(
        msg.starts_with(&format!("cannot read scenario {}: ", missing.display())),
        "{msg}"
    );
}

// ---------------------------------------------------------------------------
// `cprrm winch`
// ---------------------------------------------------------------------------

#[test]
fn winch_option_errors_name_the_option() {
    let refuse = |args: &[&str]| one_line_error(&run(cprrm().arg("winch").args(args)));
    assert_eq!(
        refuse(&["--from", "-1"]),
        "--from must be >= 0 rad (the cable's attachment point; 0 = fully unwound), got -1"
    );
    assert_eq!(
        refuse(&["--winch", "4"]),
        "--winch must be 1 to 3 (the robot's 3 cables, one winch each), got 4"
    );
    assert_eq!(
        refuse(&["--winch", "0"]),
        "--winch must be 1 to 3 (the robot's 3 cables, one winch each), got 0"
    );
    assert_eq!(refuse(&["--points", "1"]), "--points must be >= 2, got 1");
    let msg = refuse(&["--to", "1000"]);
    assert!(
        msg.starts_with("--to = 1000 rad exceeds the capacity of winch 1 (")
            && msg.ends_with(" rad, 12 layers)"),
        "{msg}"
    );
    assert_eq!(
        refuse(&["--from", "6", "--to", "5"]),
        "--to must be > --from (6), got 5"
    );
    // Non-finite angles are named as the scenario messages name them.
    assert_eq!(
        refuse(&["--from", "nan"]),
        "--from must be a finite angle [rad], got nan"
    );
    assert_eq!(
        refuse(&["--to", "inf"]),
        "--to must be a finite angle [rad], got inf"
    );
}

#[test]
fn winch_scenario_errors_name_the_key() {
    let dir = Scratch::new("winch-scenario");
    // Files holding only the three [[winch]] tables (no name).
    let thin = dir.write(
        "thin.toml",
        "[[winch]]\n[[winch]]\ncable_diameter_m = -0.001\n[[winch]]\n",
    );
    let msg = one_line_error(&run(cprrm().arg("winch").arg("--scenario").arg(&thin)));
    assert_eq!(msg, "winch[2].cable_diameter_m must be > 0, got -0.001");
    let guide = dir.write(
        "guide.toml",
        "[[winch]]\n[[winch]]\n[[winch]]\nguide_point_m = [0.0, 0.02]\n",
    );
    let msg = one_line_error(&run(cprrm()
        .args(["winch", "--winch", "3", "--scenario"])
        .arg(&guide)));
    assert_eq!(
        msg,
        "winch[3].guide_point_m is 0.0200 m from the drum axis, inside the full drum \
         (outermost moment arm 0.0260 m); it must be farther out"
    );
    // A valid winch-only file is accepted.
    let ok = dir.write("ok.toml", WINCHES);
    let table = success(&run(cprrm()
        .args(["winch", "--points", "2", "--scenario"])
        .arg(&ok)));
    assert_eq!(table.lines().count(), 3, "{table}");
}

#[test]
fn winch_table_alternates_constant_and_smoothly_varying_arcs() {
    let out = run(cprrm().args([
        "winch", "--winch", "1", "--from", "9", "--to", "21", "--points", "400",
    ]));
    let table = success(&out);
    let mut lines = table.lines();
    assert_eq!(
        lines.next(),
        Some("theta,u,R,dR_dtheta,lw,dlw_dtheta,gamma,wound,region")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 400);
    let col = |r: &[&str], i: usize| parse_f64(r[i], "winch table");
    assert!((col(&rows[0], 0) - 9.0).abs() < 1e-12);
    assert!((col(&rows[399], 0) - 21.0).abs() < 1e-12);

    // Runs of equal region: (region, first theta, R values, dR values).
    let mut runs: Vec<(&str, f64, Vec<f64>, Vec<f64>)> = Vec::new();
    for r in &rows {
        assert_eq!(r.len(), 9, "{r:?}");
        for i in 0..8 {
            assert!(col(r, i).is_finite(), "{r:?}");
        }
        match runs.last_mut() {
            Some(run) if run.0 == r[8] => {
                run.2.push(col(r, 2));
                run.3.push(col(r, 3));
            }
            _ => runs.push((r[8], col(r, 0), vec![col(r, 2)], vec![col(r, 3)])),
        }
    }
    let names: Vec<&str> = runs.iter().map(|r| r.0).collect();
    assert_eq!(names, ["con", "smvar", "con", "smvar", "con"]);
    // A switch about every half turn (pi rad; the grid spacing is 0.03 rad).
    for w in runs[1..].windows(2) {
        let step = w[1].1 - w[0].1;
        assert!(
            (step - std::f64::consts::PI).abs() < 0.1,
            "arcs switch every half turn, got {step} rad"
        );
    }
    // On the constant arcs R is one layer radius after another, 0.8 mm apart.
    let con: Vec<_> = runs.iter().filter(|r| r.0 == "con").collect();
    for (run, expected) in con.iter().zip([0.0172, 0.0180, 0.0188]) {
        for (&r, &dr) in run.2.iter().zip(&run.3) {
            assert!(
                (r - expected).abs() < 1e-9,
                "R = {r} on the arc of {expected}"
            );
            assert!(dr.abs() < 1e-12, "dR/dtheta = {dr} on a constant arc");
        }
    }
}

// ---------------------------------------------------------------------------
// `cprrm scenario`
// ---------------------------------------------------------------------------

#[test]
fn printed_scenario_parses_and_simulates() {
    let printed = success(&run(cprrm().arg("scenario")));
    assert!(printed.starts_with('#'), "starts with a comment");
    let table: toml::Table = toml::from_str(&printed).expect("the printed scenario is TOML");
    assert_eq!(table["controller"]["kp"].as_float(), Some(75.5));
    assert_eq!(table["winch"].as_array().map(Vec::len), Some(3));
    assert_eq!(
        Scenario::from_toml_str(&printed).unwrap(),
        Scenario::paper()
    );

    let dir = Scratch::new("printed");
    let file = dir.write("printed.toml", &printed);
    let out_dir = dir.path("out");
    let stdout = success(&run(cprrm()
        .arg("simulate")
        .arg("--scenario")
        .arg(&file)
        .args([
            "--no-figures",
            "--set",
            "simulation.duration_s=0.3",
            "--out",
        ])
        .arg(&out_dir)));
    assert!(stdout.contains("run: completed to t = 0.300 s"), "{stdout}");
    assert_eq!(read(out_dir.join("trace.csv")).lines().count(), 1 + 301);
    assert_eq!(read_json(out_dir.join("summary.json"))["completed"], true);
    assert!(!out_dir.join("report.html").exists(), "--no-figures");
}

// ---------------------------------------------------------------------------
// `cprrm simulate`
// ---------------------------------------------------------------------------

#[test]
fn case_study_writes_trace_summary_figures_and_report() {
    let dir = Scratch::new("case-study");
    let out_dir = dir.path("out");
    let stdout = success(&run(cprrm().arg("simulate").arg("--out").arg(&out_dir)));
    assert!(stdout.contains("run: completed to t = 6.300 s"), "{stdout}");

    // trace.csv: the header, 6301 samples of finite numbers and regions.
    let trace = read(out_dir.join("trace.csv"));
    let mut lines = trace.lines();
    assert_eq!(lines.next(), Some(TRACE_HEADER));
    let columns: Vec<&str> = TRACE_HEADER.split(',').collect();
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 6301);
    let u = ["u1", "u2", "u3"].map(|c| columns.iter().position(|h| *h == c).unwrap());
    let mut max_u: f64 = 0.0;
    let mut last_t = f64::NAN;
    for (k, row) in rows.iter().enumerate() {
        let fields: Vec<&str> = row.split(',').collect();
        assert_eq!(fields.len(), columns.len(), "row {k}: {row}");
        let (numbers, regions) = fields.split_at(columns.len() - 3);
        let values: Vec<f64> = numbers
            .iter()
            .zip(&columns)
            .map(|(f, c)| {
                let v = parse_f64(f, &format!("row {k}, {c}"));
                assert!(v.is_finite(), "row {k}, {c} = {v}");
                v
            })
            .collect();
        for r in regions {
            assert!(matches!(*r, "con" | "smvar"), "row {k}: region {r}");
        }
        max_u = u.iter().map(|&i| values[i].abs()).fold(max_u, f64::max);
        last_t = values[0];
    }
    assert!((last_t - 6.3).abs() < 1e-9, "last t = {last_t}");
    assert!(max_u < 12.0, "max |u| = {max_u} V within the 12 V rating");

    // summary.json.
    let summary = read_json(out_dir.join("summary.json"));
    assert_eq!(summary["completed"], true);
    let r0 = summary["regions"][0]["initial_r_m"].as_f64().unwrap();
    assert!((r0 - 0.018).abs() < 1e-12, "initial R = {r0}");
    let first = summary["regions"][0]["switches"][0]["t_s"]
        .as_f64()
        .unwrap();
    assert!((0.75..0.85).contains(&first), "first switch at {first} s");
    let intervals = summary["tension_intervals"].as_array().unwrap();
    assert!(
        intervals.iter().any(|i| i["cable"] == 3),
        "cable 3 pushes for a while: {intervals:?}"
    );

    // The figures, as SVG and PNG.
    for stem in FIGURES {
        let svg = read(out_dir.join(format!("{stem}.svg")));
        assert!(svg.contains("</svg>"), "{stem}.svg is complete");
        let png = fs::read(out_dir.join(format!("{stem}.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "{stem}.png is a PNG");
        assert!(
            png.len() > 5_000,
            "{stem}.png has content ({} B)",
            png.len()
        );
    }

    // The report is self-contained.
    let html = read(out_dir.join("report.html"));
    assert_eq!(html.matches("data:image/png;base64,").count(), 17);
    for remote in ["src=\"http", "src='http", "url(http", "@import"] {
        assert!(
            !html.contains(remote),
            "report loads nothing remote ({remote})"
        );
    }

    // Only the outputs are left: no temporary files.
    let mut names: Vec<String> = fs::read_dir(&out_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    for n in &names {
        assert!(!n.contains(".tmp") && !n.starts_with('.'), "left over: {n}");
    }
    let figures = names.iter().filter(|n| n.starts_with("fig")).count();
    assert_eq!(figures, 2 * FIGURES.len(), "{names:?}");
}

#[test]
fn literal_formulation_stops_at_the_singularity_and_keeps_the_trace() {
    let dir = Scratch::new("paper");
    let out_dir = dir.path("out");
    let out = run(cprrm()
        .args([
            "simulate",
            "--formulation",
            "paper",
            "--no-figures",
            "-q",
            "--out",
        ])
        .arg(&out_dir));
    let msg = one_line_error(&out);
    assert!(msg.contains("singular") && msg.contains("t = 4.2"), "{msg}");
    assert!(msg.contains("trace.csv"), "says where the trace is: {msg}");

    let trace = read(out_dir.join("trace.csv"));
    assert!(trace.starts_with(TRACE_HEADER));
    let last = trace.lines().last().unwrap();
    let t = parse_f64(last.split(',').next().unwrap(), "last t");
    assert!((4.2..4.3).contains(&t), "the trace stops at t = {t}");
    let summary = read_json(out_dir.join("summary.json"));
    assert_eq!(summary["completed"], false);
    let ts = summary["singularity"]["t_s"].as_f64().unwrap();
    assert!((4.2..4.3).contains(&ts), "singular at {ts}");
    assert!(summary["singularity"]["cond"].as_f64().unwrap() > 100.0);
    assert!(!out_dir.join("report.html").exists(), "--no-figures");
}

// ---------------------------------------------------------------------------
// `cprrm compare`
// ---------------------------------------------------------------------------

#[test]
fn compare_winches_shows_the_jump_of_a_standard_drum() {
    let dir = Scratch::new("compare");
    let out_dir = dir.path("cmp");
    let stdout = success(&run(cprrm()
        .args(["compare", "--what", "winches", "-q", "--out"])
        .arg(&out_dir)));
    assert!(stdout.is_empty(), "-q prints nothing: {stdout}");
    let overlays = out_dir.join("winches");
    for ext in ["png", "svg"] {
        assert!(overlays.join(format!("fig12_radius.{ext}")).is_file());
    }
    assert!(
        !out_dir.join("formulations").exists(),
        "only --what winches"
    );

    let mut csv = csv::Reader::from_path(overlays.join("compare.csv")).unwrap();
    let header = csv.headers().unwrap().clone();
    let at = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (variant, completed, jump) = (at("variant"), at("completed"), at("max R jump [m]"));
    let (switches, layers) = (at("region switches"), at("layer changes"));
    let mut jumps = Vec::new();
    let mut counts = Vec::new();
    for rec in csv.records() {
        let rec = rec.unwrap();
        assert_eq!(&rec[completed], "true", "{rec:?}");
        jumps.push((rec[variant].to_string(), parse_f64(&rec[jump], "jump")));
        let n = |i: usize| rec[i].parse::<usize>().unwrap();
        counts.push((n(switches), n(layers)));
    }
    let labels: Vec<&str> = jumps.iter().map(|(l, _)| l.as_str()).collect();
    assert_eq!(
        labels,
        ["two-cylinder", "standard multi-layer", "single-layer"]
    );
    // A standard drum's moment arm jumps by one cable diameter; the
    // two-cylinder winch's changes smoothly.
    assert!((jumps[1].1 - 0.0008).abs() < 1e-9, "{jumps:?}");
    assert!(jumps[0].1 < 1e-4, "{jumps:?}");
    // The two-cylinder winch switches region at every arc change; the
    // standard drum changes layer within con; the single layer does neither.
    assert!(counts[0].0 > 0 && counts[0].1 == 0, "{counts:?}");
    assert!(counts[1].0 == 0 && counts[1].1 > 0, "{counts:?}");
    assert_eq!(counts[2], (0, 0), "{counts:?}");
}

// ---------------------------------------------------------------------------
// Help, defaults, exit codes
// ---------------------------------------------------------------------------

#[test]
fn help_texts_give_units_and_defaults() {
    let help = |args: &[&str]| success(&run(cprrm().args(args)));
    let expect = |args: &[&str], fragments: &[&str]| {
        let text = help(args);
        for f in fragments {
            assert!(
                text.contains(f),
                "`cprrm {}` mentions {f}:\n{text}",
                args.join(" ")
            );
        }
    };
    expect(&["--help"], &["SI (m, s, rad, V", "out/", "cprrm scenario"]);
    expect(
        &["simulate", "--help"],
        &[
            "[default: out]",
            "--set",
            "[default: the scenario's, `exact`]",
        ],
    );
    expect(
        &["winch", "--help"],
        &[
            "[rad]",
            "[default: 1]",
            "[default: 0]",
            "[default: 400]",
            "[default: the drum's capacity]",
        ],
    );
    expect(&["scenario", "--help"], &["TOML"]);
    expect(
        &["compare", "--help"],
        &["[default: all]", "[default: out/compare]"],
    );
    expect(
        &["sweep", "--help"],
        &["in the key's unit", "[default: out/sweep]"],
    );
    expect(
        &["workspace", "--help"],
        &["[m]", "[V]", "[default: 41]", "[default: out/workspace]"],
    );
}

#[test]
fn no_arguments_runs_the_case_study_into_out() {
    let dir = Scratch::new("no-args");
    let stdout = success(&run(cprrm().current_dir(&dir.0)));
    assert!(stdout.contains("run: completed"), "{stdout}");
    for f in [
        "trace.csv",
        "summary.json",
        "report.html",
        "fig12_radius.png",
    ] {
        assert!(dir.path("out").join(f).is_file(), "out/{f} exists");
    }
}

#[test]
fn usage_errors_exit_with_2() {
    for args in [
        &["simulate", "--bogus"][..],
        &["bogus"],
        &["winch", "--points", "many"],
    ] {
        let out = run(cprrm().args(args));
        let err = stderr_of(&out);
        assert_eq!(out.status.code(), Some(2), "cprrm {args:?}: {err}");
        assert!(err.starts_with("error: "), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let err = stderr_of(&run(cprrm().args(["simulate", "--bogus"])));
    assert!(err.contains("unexpected argument '--bogus'"), "{err}");
}

#[test]
fn check_reports_the_papers_negative_t3_and_json() {
    let out = Command::cargo_bin("cprrm")
        .unwrap()
        .arg("check")
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("cable 3: tension below 0 N from t = 0.000 s"),
        "{text}"
    );
    let out = Command::cargo_bin("cprrm")
        .unwrap()
        .args(["check", "--preset", "camera4", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["violations"].as_array().unwrap().len(), 0, "{v}");
    assert_eq!(v["samples"], 6301);
    let out = Command::cargo_bin("cprrm")
        .unwrap()
        .args(["check", "--dt", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--dt must be > 0 s, got 0"));
}

#[test]
fn compare_controllers_writes_overlays_and_a_csv() {
    let dir = std::env::temp_dir().join(format!("cprrm-cmp-ctrl-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::cargo_bin("cprrm")
        .unwrap()
        .args([
            "compare",
            "--controllers",
            "pid,pid-feedforward,computed-torque",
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
    let csv = std::fs::read_to_string(dir.join("controllers/compare.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 4, "{csv}");
    assert!(rows[1].starts_with("pid,") && rows[2].starts_with("pid-feedforward,"));
    for fig in [
        "fig04_voltage.png",
        "fig09_position_error.png",
        "fig17_tension.png",
    ] {
        assert!(dir.join("controllers").join(fig).exists(), "{fig}");
    }
    let bad = Command::cargo_bin("cprrm")
        .unwrap()
        .args(["compare", "--controllers", "pid,lqr", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("`lqr` is not a controller"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_closed_pipe_ends_quietly_and_a_full_device_is_one_line() {
    //! `cprrm simulate | head` used to panic with exit 101.
    use std::process::Stdio;
    let dir = std::env::temp_dir().join(format!("cprrm-pipe-{}", std::process::id()));
    for args in [vec!["check"], vec!["simulate", "--no-figures", "--out"]] {
        let mut cmd = std::process::Command::new(assert_cmd::cargo::cargo_bin("cprrm"));
        cmd.args(&args);
        if args[0] == "simulate" {
            cmd.arg(&dir);
        }
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Close the pipe before the command writes (simulate and check
        // compute first), as `| head -0` would.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{args:?}: {:?} {err}", out.status);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    if std::path::Path::new("/dev/full").exists() {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = std::process::Command::new(assert_cmd::cargo::cargo_bin("cprrm"))
            .arg("scenario")
            .stdout(full)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.starts_with("error: cannot write to standard output"),
            "{err}"
        );
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 13: a bad `--formulation` or `--cable` is a usage error (exit 2,
/// as the README says), listing the allowed values.
#[test]
fn a_bad_formulation_or_cable_is_a_usage_error() {
    let dir = Scratch::new("usage-formulation");
    let out_dir = dir.path("out");
    for (opt, allowed) in [
        ("--formulation", "[possible values: exact, paper-vw, paper]"),
        ("--cable", "[possible values: rigid, elastic]"),
    ] {
        let out = run(cprrm()
            .arg("simulate")
            .args([opt, "bogus"])
            .arg("--out")
            .arg(&out_dir));
        let err = stderr_of(&out);
        assert_eq!(out.status.code(), Some(2), "{opt}: {err}");
        assert!(
            err.contains("invalid value 'bogus'") && err.contains(allowed),
            "{err}"
        );
        assert!(!out_dir.exists());
    }
}

/// Issue 13: `cprrm --scenario FILE` without a command simulates, as
/// `cprrm simulate --scenario FILE` does.
#[test]
fn top_level_options_simulate() {
    let dir = Scratch::new("top-level");
    let (_, text) = Scenario::preset("paper").unwrap();
    let file = dir.write(
        "mine.toml",
        &text.replace("duration_s = 6.3 ", "duration_s = 0.2 "),
    );
    let top = dir.path("top");
    let sub = dir.path("sub");
    success(&run(cprrm()
        .arg("--scenario")
        .arg(&file)
        .args(["--no-figures", "--quiet", "--out"])
        .arg(&top)));
    success(&run(cprrm()
        .arg("simulate")
        .arg("--scenario")
        .arg(&file)
        .args(["--no-figures", "--quiet", "--out"])
        .arg(&sub)));
    let trace = read(top.join("trace.csv"));
    assert!(
        trace.lines().count() > 150,
        "{} lines",
        trace.lines().count()
    );
    assert_eq!(trace, read(sub.join("trace.csv")));
    // A command after top-level options is refused as usage.
    let out = run(cprrm().arg("--quiet").arg("check"));
    assert_eq!(out.status.code(), Some(2), "{}", stderr_of(&out));
}

/// Issue 13: the drum-reach error rounds its numbers (mm, 5 significant
/// digits) and suggests an initial wound length that fits the path.
#[test]
fn the_drum_reach_error_is_rounded_and_suggests_a_wound_length() {
    let dir = Scratch::new("reach");
    let out = run(cprrm()
        .arg("simulate")
        .args(["--set", "winch[1].initial_wound_m=0.05", "--out"])
        .arg(dir.path("out")));
    let msg = one_line_error(&out);
    assert!(
        msg.contains("winch 1: w + lw = 110.94 mm is outside the drum's range [118.87, 1700.5] mm"),
        "{msg}"
    );
    let fit = msg
        .split("winch[1].initial_wound_m = ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .unwrap_or_else(|| panic!("a suggestion: {msg}"));
    // The suggestion runs.
    success(&run(cprrm()
        .arg("simulate")
        .args(["--set", &format!("winch[1].initial_wound_m={fit}")])
        .args(["--no-figures", "--quiet", "--out"])
        .arg(dir.path("fit"))));
}

/// Issue 13: a trace too large for memory exits 1 with a message instead of
/// aborting on the allocation (here under an address-space limit of 2 GB).
#[cfg(target_os = "linux")]
#[test]
fn a_trace_too_large_for_memory_is_a_clean_error() {
    let dir = Scratch::new("huge-trace");
    let bin = assert_cmd::cargo::cargo_bin("cprrm");
    let script = format!(
        "ulimit -v 700000; exec '{}' simulate --no-figures --quiet --out '{}' \
         --set simulation.duration_s=2e4 --set simulation.output_interval_s=1e-4 \
         --set simulation.max_trace_mib=100000000",
        bin.display(),
        dir.path("out").display()
    );
    let out = std::process::Command::new("sh")
        .arg("-c")
        .arg(&script)
        .output()
        .unwrap();
    let msg = one_line_error(&out);
    assert!(msg.contains("the trace does not fit in memory"), "{msg}");
}

/// Issue 13: a numerical blow-up never reaches trace.csv as `nan` or `inf`,
/// and the error names a key, not a state index.
#[test]
fn a_numerical_failure_writes_only_finite_numbers() {
    let dir = Scratch::new("blow-up");
    let out_dir = dir.path("out");
    let out = run(cprrm()
        .arg("simulate")
        .args(["--set", "simulation.method=rk4"])
        .args(["--set", "simulation.rk4_step_s=0.05"])
        .args(["--set", "motor.viscous_friction_nm_s_per_rad=1"])
        .args(["--no-figures", "--quiet", "--out"])
        .arg(&out_dir));
    let msg = one_line_error(&out);
    assert!(msg.contains("not a physical event"), "{msg}");
    assert!(!msg.contains("state index"), "{msg}");
    let trace = read(out_dir.join("trace.csv")).to_lowercase();
    assert!(!trace.contains("nan") && !trace.contains("inf"));
    let summary = read(out_dir.join("summary.json")).to_lowercase();
    assert!(
        !summary.contains("nan") && !summary.contains("inf"),
        "{summary}"
    );
}
