//! `cprrm import` through the binary: the written TOML loads in `cprrm pose`
//! and `cprrm simulate`, and gives the lengths and structure matrix of the
//! hand-written robot; bad files are refused with one line naming the
//! element and line.

use assert_cmd::Command;
use serde_json::Value;
use std::path::PathBuf;

const FIXTURES: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../cprrm-scenario/tests/fixtures/import"
);

fn cprrm() -> Command {
    Command::cargo_bin("cprrm").expect("the cprrm binary is built")
}

fn fixture(name: &str) -> String {
    format!("{FIXTURES}/{name}")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cprrm-import-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// `cprrm import ARGS --out FILE`; returns the TOML and stderr.
fn import(args: &[&str], out: &str) -> (String, String) {
    let path = tmp(out);
    let o = cprrm()
        .arg("import")
        .args(args)
        .arg("--out")
        .arg(&path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "stderr: {stderr}");
    (std::fs::read_to_string(&path).unwrap(), stderr)
}

fn pose(scenario: &str, position: &str, orientation: Option<&str>) -> Value {
    let mut c = cprrm();
    c.args([
        "pose",
        "--scenario",
        scenario,
        "--position",
        position,
        "--json",
    ]);
    if let Some(o) = orientation {
        c.args(["--orientation", o]);
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn close(a: &Value, b: &Value, key: &str) {
    let flat = |v: &Value| -> Vec<f64> {
        match &v[key] {
            Value::Array(rows) => rows
                .iter()
                .flat_map(|r| match r {
                    Value::Array(c) => c.iter().map(|x| x.as_f64().unwrap()).collect(),
                    x => vec![x.as_f64().unwrap()],
                })
                .collect(),
            other => panic!("{key}: {other}"),
        }
    };
    let (x, y) = (flat(a), flat(b));
    assert_eq!(x.len(), y.len(), "{key}");
    assert!(!x.is_empty());
    for (p, q) in x.iter().zip(&y) {
        assert!((p - q).abs() < 1e-9, "{key}: {p} vs {q}");
    }
}

#[test]
fn rig8_in_both_formats_gives_the_hand_written_statics() {
    let hand = fixture("rig8.toml");
    let (wirex, stderr) = import(&[&fixture("rig8.wcrfx")], "rig8w.toml");
    assert!(stderr.contains("not mapped (17)"), "{stderr}");
    assert!(wirex.contains("# - models/robot/platform@swing_angle = \"45.000000\""));
    // The CASPR bodies file finds its cables file beside it.
    let (caspr, _) = import(&[&fixture("rig8_bodies.xml")], "rig8c.toml");
    let w = tmp("rig8w.toml").display().to_string();
    let c = tmp("rig8c.toml").display().to_string();
    for (p, o) in [("0,0,0.9", "0,0,0"), ("0.4,-0.3,1.2", "0.05,-0.1,0.2")] {
        let h = pose(&hand, p, Some(o));
        for file in [&w, &c] {
            let v = pose(file, p, Some(o));
            close(&v, &h, "lengths_m");
            close(&v, &h, "structure_matrix");
            close(&v, &h, "tensions_n");
        }
    }
    assert!(caspr.contains("pattern = \"3R3T\""));
}

#[test]
fn hang4_point_mass_simulates_after_import() {
    // The cables file first, the bodies file named with --cables.
    let (_, stderr) = import(
        &[
            &fixture("hang4_cables.xml"),
            "--cables",
            &fixture("hang4_bodies.xml"),
        ],
        "hang4.toml",
    );
    assert!(stderr.contains("shifted by [0.4, 0.3, -2] m"), "{stderr}");
    let file = tmp("hang4.toml").display().to_string();
    let h = pose(&fixture("hang4.toml"), "0.2,0.45,-0.7", None);
    let v = pose(&file, "0.2,0.45,-0.7", None);
    close(&v, &h, "lengths_m");
    close(&v, &h, "structure_matrix");
    let out = tmp("hang4-run");
    let o = cprrm()
        .args(["simulate", "--scenario", &file, "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("verdict: OK"), "{stdout}");
}

fn refused(args: &[&str]) -> String {
    let o = cprrm().arg("import").args(args).output().unwrap();
    assert!(!o.status.success());
    assert!(o.stdout.is_empty(), "nothing written on a refusal");
    let e = String::from_utf8_lossy(&o.stderr).trim().to_string();
    assert_eq!(e.lines().count(), 1, "one line: {e}");
    e
}

#[test]
fn bad_files_are_refused_in_one_line() {
    let bad = tmp("bad.wcrfx");
    let text = std::fs::read_to_string(fixture("rig8.wcrfx"))
        .unwrap()
        .replace("mass=\"12.000000\"", "mass=\"heavy\"");
    std::fs::write(&bad, text).unwrap();
    let b = bad.display().to_string();
    let e = refused(&[&b]);
    assert!(
        e.contains("bad.wcrfx:39:5: <platform>: attribute mass must be a number, got \"heavy\""),
        "{e}"
    );
    let foreign = tmp("foreign.xml");
    std::fs::write(&foreign, "<?xml version=\"1.0\"?>\n<project/>\n").unwrap();
    let e = refused(&[&foreign.display().to_string()]);
    assert!(
        e.contains("foreign.xml:2:1: <project>: is not a robot file"),
        "{e}"
    );
    let e = refused(&[
        &fixture("rig8.wcrfx"),
        "--cables",
        &fixture("rig8_cables.xml"),
    ]);
    assert!(e.contains("is a WireX robot file"), "{e}");
    let lone = tmp("lone_bodies.xml");
    std::fs::copy(fixture("rig8_bodies.xml"), &lone).unwrap();
    let e = refused(&[&lone.display().to_string()]);
    assert!(
        e.contains("give the model's cables file with --cables FILE"),
        "{e}"
    );
    let e = refused(&[&fixture("missing.wcrfx")]);
    assert!(e.starts_with("error: cannot read"), "{e}");
}

#[test]
fn import_is_in_the_help() {
    let o = cprrm().arg("--help").output().unwrap();
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(help.contains("import"), "{help}");
}
