//! `cprrm workspace`: the feasibility map and the path check of the case
//! study, end to end through the binary.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use assert_cmd::Command;

/// A fresh, unique output directory under the system's temp dir.
fn temp_out(tag: &str) -> PathBuf {
    static N: AtomicU32 = AtomicU32::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let dir = std::env::temp_dir().join(format!(
        "cprrm-workspace-{tag}-{}-{n}-{nanos}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn cprrm() -> Command {
    Command::cargo_bin("cprrm").expect("the cprrm binary is built")
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn case_study_map_finds_cable_3_pushing_until_16_5_percent() {
    let dir = temp_out("default");
    let out = cprrm()
        .args(["workspace", "--resolution", "11", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "stdout:\n{stdout}\nstderr:\n{stderr}");

    // The words: the fractions and the stretch, from the start to ~16.5 %.
    assert!(stdout.contains("feasible"), "{stdout}");
    assert!(stdout.contains("holdable"), "{stdout}");
    let line = stdout
        .lines()
        .find(|l| l.starts_with("path: infeasible from 0.0 % to"))
        .unwrap_or_else(|| panic!("no infeasible stretch reported:\n{stdout}"));
    assert!(
        line.contains("to 16.4") || line.contains("to 16.5"),
        "{line}"
    );
    assert!(line.contains("cable 3"), "{line}");
    assert!(line.contains("T3 = -0.669 N"), "{line}");
    assert!(
        stdout.contains("T = (1.6145, 1.6279, -0.6690) N"),
        "{stdout}"
    );

    // grid.csv: a header and 11^3 rows of 13 cells.
    let grid = read(&dir.join("grid.csv"));
    let mut lines = grid.lines();
    assert_eq!(
        lines.next().unwrap(),
        "x,y,z,T1,T2,T3,min_tension,feasible,u1_hold,u2_hold,u3_hold,voltage_margin,holdable"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 1331);
    assert!(rows.iter().all(|r| r.split(',').count() == 13));
    assert!(rows.iter().any(|r| r.contains(",true,")));
    assert!(rows.iter().any(|r| r.contains(",false,")));

    let path = read(&dir.join("path.csv"));
    assert!(path.starts_with("f,t,x,y,z,T1,T2,T3,min_tension,feasible,u1,u2,u3\n"));
    assert_eq!(path.lines().count(), 602, "default --samples 601");
    assert!(!dir.join("path_dynamic.csv").exists());

    // workspace.json: the first stretch ends near 16.5 % of the path.
    let json: serde_json::Value =
        serde_json::from_str(&read(&dir.join("workspace.json"))).expect("workspace.json parses");
    let stretch = &json["static"]["infeasible"][0];
    let f_end = stretch["f_end"].as_f64().unwrap();
    assert!((0.160..0.170).contains(&f_end), "f_end = {f_end}");
    assert_eq!(stretch["f_start"].as_f64(), Some(0.0));
    assert_eq!(stretch["cables"], serde_json::json!([3]));
    assert_eq!(json["grid"]["nx"], 11);
    assert_eq!(json["grid"]["points"], 1331);
    let feasible = json["feasible_fraction"].as_f64().unwrap();
    let holdable = json["holdable_fraction"].as_f64().unwrap();
    assert!(feasible > 0.0 && feasible < 1.0 && holdable <= feasible);
    assert!(json["dynamic"].is_null());

    // Every figure listed exists, complete.
    let figures = json["figures"].as_array().unwrap();
    assert!(figures.len() >= 7, "{figures:?}");
    for f in figures {
        let svg = dir.join(f["svg"].as_str().unwrap());
        let png = dir.join(f["png"].as_str().unwrap());
        assert!(read(&svg).contains("</svg>"), "{}", svg.display());
        let bytes = std::fs::read(&png).unwrap();
        assert!(
            bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
            "{} is not a PNG",
            png.display()
        );
    }
    for f in json["files"].as_array().unwrap() {
        assert!(dir.join(f.as_str().unwrap()).is_file(), "{f}");
    }
    let html = read(&dir.join("workspace.html"));
    assert!(html.contains("data:image/png;base64,"));
    assert!(html.contains("16.4") || html.contains("16.5"));

    // The 3-D view: one dot per boundary point of the grid, counted here
    // from grid.csv (feasible, with an infeasible neighbour or on the
    // grid's outer layer), plus the legend's marker (a disc and its ring).
    assert!(
        figures.iter().any(|f| f["stem"] == "boundary_3d"),
        "{figures:?}"
    );
    assert!(html.contains("Boundary of the wrench-feasible workspace (isometric view)"));
    let n = 11;
    let feasible: Vec<bool> = rows
        .iter()
        .map(|r| r.split(',').nth(7) == Some("true"))
        .collect();
    let at = |ix: usize, iy: usize, iz: usize| feasible[ix + n * (iy + n * iz)];
    let mut boundary = 0;
    for iz in 0..n {
        for iy in 0..n {
            for ix in 0..n {
                let edge = [ix, iy, iz].iter().any(|&i| i == 0 || i == n - 1);
                if at(ix, iy, iz)
                    && (edge
                        || !at(ix - 1, iy, iz)
                        || !at(ix + 1, iy, iz)
                        || !at(ix, iy - 1, iz)
                        || !at(ix, iy + 1, iz)
                        || !at(ix, iy, iz - 1)
                        || !at(ix, iy, iz + 1))
                {
                    boundary += 1;
                }
            }
        }
    }
    let feasible_count = feasible.iter().filter(|f| **f).count();
    assert!(
        boundary > 0 && boundary < feasible_count,
        "{boundary} of {feasible_count}"
    );
    let svg = read(&dir.join("boundary_3d.svg"));
    assert_eq!(svg.matches("<circle").count(), boundary + 2);
    assert!(
        svg.contains(&format!(
            "boundary points of the 11 x 11 x 11 grid ({boundary})"
        )),
        "legend"
    );
    for label in ["x [m]", "y [m]", "z [m]"] {
        assert!(svg.contains(label), "{label}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn resolution_below_two_is_refused_in_one_line() {
    let dir = temp_out("bad-resolution");
    let out = cprrm()
        .args(["workspace", "--resolution", "1", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("--resolution"), "{stderr}");
    assert!(stderr.contains("got 1"), "{stderr}");
    assert!(!dir.exists(), "nothing is written on a bad option");
}

#[test]
fn bad_options_name_themselves() {
    for (args, needle) in [
        (vec!["--resolution", "200"], "--resolution"),
        (vec!["--resolution", "4,4"], "--resolution"),
        (vec!["--samples", "1"], "--samples"),
        (vec!["--set", "carrier.mass_kg"], "--set"),
        (vec!["--set", "carrier.no_such_key=1"], "no_such_key"),
    ] {
        let out = cprrm()
            .arg("workspace")
            .args(&args)
            .args(["--out"])
            .arg(temp_out("bad"))
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.trim_end().lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
}

#[test]
fn dynamic_writes_the_path_with_accelerations() {
    let dir = temp_out("dynamic");
    let out = cprrm()
        .args([
            "workspace",
            "--resolution",
            "5,6,7",
            "--samples",
            "121",
            "--dynamic",
            "--quiet",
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
    assert!(out.stdout.is_empty(), "--quiet prints nothing");
    let text = read(&dir.join("path_dynamic.csv"));
    assert!(text.starts_with("f,t,x,y,z,T1,T2,T3,min_tension,feasible,u1,u2,u3\n"));
    assert_eq!(text.lines().count(), 122);
    assert_eq!(read(&dir.join("grid.csv")).lines().count(), 5 * 6 * 7 + 1);
    let json: serde_json::Value = serde_json::from_str(&read(&dir.join("workspace.json"))).unwrap();
    let d = &json["dynamic"];
    assert_eq!(d["dynamic"], true);
    let f_end = d["infeasible"][0]["f_end"].as_f64().unwrap();
    assert!((0.160..0.170).contains(&f_end), "f_end = {f_end}");
    assert!(d["voltage"]["max_abs_voltage_v"].as_f64().unwrap() > 0.0);
    assert!(json["files"]
        .as_array()
        .unwrap()
        .iter()
        .any(|f| f == "path_dynamic.csv"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn heavier_carrier_via_set_changes_no_static_feasibility() {
    // Static feasibility is a direction question: -A^T T = m g e_z scales T
    // with m, so the map's fractions do not depend on the mass.
    let run = |extra: &[&str]| {
        let dir = temp_out("mass");
        let out = cprrm()
            .args([
                "workspace",
                "--resolution",
                "6",
                "--samples",
                "51",
                "--quiet",
            ])
            .args(extra)
            .arg("--out")
            .arg(&dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let json: serde_json::Value =
            serde_json::from_str(&read(&dir.join("workspace.json"))).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        json
    };
    let base = run(&[]);
    let heavy = run(&["--set", "carrier.mass_kg=0.638"]);
    assert_eq!(base["feasible_fraction"], heavy["feasible_fraction"]);
    let t = |j: &serde_json::Value| {
        j["static"]["infeasible"][0]["min_tension_n"]
            .as_f64()
            .unwrap()
    };
    assert!((t(&heavy) - 2.0 * t(&base)).abs() < 1e-9, "T scales with m");
}

#[test]
fn camera4_preset_reports_the_wrench_feasible_volume() {
    let dir = temp_out("camera4");
    let out = cprrm()
        .args([
            "workspace",
            "--preset",
            "camera4",
            "--resolution",
            "7",
            "--volume-resolution",
            "6",
            "--samples",
            "21",
            "--quiet",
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
    let json: serde_json::Value = serde_json::from_str(&read(&dir.join("workspace.json"))).unwrap();
    assert_eq!(json["method"], "optimal");
    assert_eq!(json["tension_limits_n"][3], serde_json::json!([0.1, 20.0]));
    let v = &json["volume"];
    assert_eq!(v["method"], "optimal");
    assert_eq!(v["n_per_axis"], 6);
    let box_v = v["box_volume_m3"].as_f64().unwrap();
    assert!((box_v - 0.6 * 0.5 * 0.5).abs() < 1e-12, "{v}");
    let frac = v["fraction"].as_f64().unwrap();
    assert!(frac > 0.5 && frac < 1.0, "{v}");
    assert!((v["volume_m3"].as_f64().unwrap() - frac * box_v).abs() < 1e-12);
    let grid = read(&dir.join("grid.csv"));
    assert!(
        grid.starts_with("x,y,z,T1,T2,T3,T4,min_tension,feasible,"),
        "{grid}"
    );

    // Printed: the volume with the method and the grid.
    let out = cprrm()
        .args([
            "workspace",
            "--preset",
            "camera4",
            "--method",
            "closed-form",
            "--tension-limits",
            "0.1,20",
            "--resolution",
            "5",
            "--volume-resolution",
            "4",
            "--samples",
            "11",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .find(|l| l.starts_with("wrench-feasible volume (method closed-form, 4^3 cells"))
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(line.contains("m^3") && line.contains("% of the"), "{line}");
}

#[test]
fn bad_tension_limits_are_refused_in_one_line() {
    for (value, why) in [
        ("5,1", "LO > HI"),
        ("NaN,3", "not a finite number"),
        ("1", "missing comma"),
    ] {
        let dir = temp_out("bad-limits");
        let out = cprrm()
            .args(["workspace", "--tension-limits", value, "--out"])
            .arg(&dir)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{value}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
        assert!(stderr.contains("--tension-limits"), "{stderr}");
        assert!(stderr.contains(why), "{stderr}");
        assert!(!dir.exists(), "nothing is written on a bad option");
    }
}

fn json_file(path: &Path) -> serde_json::Value {
    serde_json::from_str(&read(path)).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Issue 18: one tension set per point, from the method named, the same as
/// `cprrm pose --method` at that point.
#[test]
fn the_path_start_has_one_tension_set_the_same_as_pose() {
    let dir = temp_out("one-set");
    let out = cprrm()
        .args([
            "workspace",
            "--preset",
            "camera4",
            "--resolution",
            "4",
            "--volume-resolution",
            "3",
            "--samples",
            "11",
            "--method",
            "optimal",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("(method optimal, as every tension of this summary)"),
        "{stdout}"
    );
    let j = json_file(&dir.join("workspace.json"));
    let start: Vec<f64> =
        serde_json::from_value(j["path"]["start_static_tensions_n"].clone()).unwrap();
    // path.csv's first row: the same tensions, read by column name.
    let csv = read(&dir.join("path.csv"));
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|c| c.parse::<f64>().unwrap_or(f64::NAN))
        .collect();
    let col = |name: &str| row[header.iter().position(|h| *h == name).unwrap()];
    for (i, t) in start.iter().enumerate() {
        assert_eq!(col(&format!("T{}", i + 1)), *t);
    }
    let pos = format!("{},{},{}", col("x"), col("y"), col("z"));
    let out = cprrm()
        .args([
            "pose",
            "--preset",
            "camera4",
            "--position",
            &pos,
            "--method",
            "optimal",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let p: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let pose_t: Vec<f64> = serde_json::from_value(p["tensions_n"].clone()).unwrap();
    for (a, b) in start.iter().zip(&pose_t) {
        assert!(
            (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
            "{start:?} vs {pose_t:?}"
        );
    }
}

/// The hull with WireX's settings writes `volume_m3` and `surface_m2`.
#[test]
fn ipanema1_hull_volume_and_surface_in_the_json() {
    let dir = temp_out("hull");
    let out = cprrm()
        .args([
            "workspace",
            "--preset",
            "ipanema1",
            "--no-gravity",
            "--tension-limits",
            "1,10",
            "--method",
            "closed-form",
            "--orientation",
            "0,0,0",
            "--volume-method",
            "hull",
            "--hull-center",
            "0,0,1",
            "--hull-depth",
            "2",
            "--threads",
            "2",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j = json_file(&dir.join("workspace.json"));
    assert_eq!(j["volume_method"], "hull");
    assert_eq!(j["hull"]["triangles"], 128);
    assert_eq!(j["hull"]["rays"], 66);
    let v = j["volume_m3"].as_f64().unwrap();
    let s = j["surface_m2"].as_f64().unwrap();
    // Between the inscribed-octahedron bound and the frame's 24 m^3.
    assert!(v > 3.0 && v < 24.0, "{v}");
    assert!(s > 10.0 && s < 52.0, "{s}");
    assert!(
        stdout.contains("hull around (0, 0, 1) m, depth 2"),
        "{stdout}"
    );
    // The 3-D view draws the hull's 128 triangles (and the 8 anchors).
    assert_eq!(j["figures"][0]["stem"], "boundary_3d");
    let svg = read(&dir.join("boundary_3d.svg"));
    assert!(svg.matches("<polygon").count() >= 128, "mesh polygons");
    assert!(svg.contains("hull mesh, depth 2 (128 triangles)"));
    assert!(svg.contains("frame anchors (8)"));
    assert!(std::fs::read(dir.join("boundary_3d.png")).unwrap().len() > 20_000);
}

fn one_line_error(args: &[&str]) -> String {
    let dir = temp_out("err");
    let out = cprrm().args(args).arg("--out").arg(&dir).output().unwrap();
    assert!(!out.status.success(), "{args:?} succeeded");
    let e = String::from_utf8_lossy(&out.stderr).trim().to_string();
    assert_eq!(e.lines().count(), 1, "{e}");
    e
}

#[test]
fn bad_hull_settings_are_one_line_errors_naming_the_option() {
    let base = [
        "workspace",
        "--preset",
        "ipanema1",
        "--no-gravity",
        "--tension-limits",
        "1,10",
        "--method",
        "closed-form",
        "--volume-method",
        "hull",
    ];
    let with = |extra: &[&str]| {
        let mut v: Vec<&str> = base.to_vec();
        v.extend_from_slice(extra);
        one_line_error(&v)
    };
    let e = with(&["--hull-center", "1.95,1.45,1.9"]);
    assert!(
        e.contains("--hull-center (1.95, 1.45, 1.9) m is not feasible"),
        "{e}"
    );
    let e = with(&["--hull-center", "0,0,1", "--hull-depth", "9"]);
    assert!(e.contains("--hull-depth must be at most 8, got 9"), "{e}");
    let e = with(&["--hull-center", "0,0"]);
    assert!(e.contains("--hull-center"), "{e}");
    let e = with(&["--hull-center", "0,0,1", "--hull-ray=-1"]);
    assert!(e.contains("--hull-ray = -1"), "{e}");
    let e = one_line_error(&["workspace", "--volume-method", "mesh"]);
    assert!(
        e.contains("--volume-method must be `grid` or `hull`, got `mesh`"),
        "{e}"
    );
    let e = one_line_error(&["workspace", "--threads", "0"]);
    assert!(e.contains("--threads"), "{e}");
}
