//! `cprrm interference`: cable contacts along the path, through the binary.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering};

use assert_cmd::Command;

fn temp(tag: &str) -> PathBuf {
    static N: AtomicU32 = AtomicU32::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!(
        "cprrm-interference-{tag}-{}-{n}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn cprrm() -> Command {
    Command::cargo_bin("cprrm").expect("the cprrm binary is built")
}

/// `ipanema1` with `extra` TOML appended, written to a temp file.
fn ipanema1_with(extra: &str) -> PathBuf {
    let out = cprrm()
        .args(["scenario", "--preset", "ipanema1"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap() + extra;
    let dir = temp("scenario");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rig.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_box_around_an_anchor_touches_that_cable_from_the_start() {
    let rig = ipanema1_with(
        "\n[[obstacle]]\nname = \"pulley1\"\nshape = \"box\"\ncenter_m = [-2.0, 1.5, 2.0]\nsize_m = [0.1, 0.1, 0.1]\n",
    );
    let dir = temp("box");
    let out = cprrm()
        .args(["interference", "--samples", "21", "--scenario"])
        .arg(&rig)
        .arg("--out")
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
        stdout.contains("first contact at t = 0.000000000 s: cable 1 and obstacle \"pulley1\""),
        "{stdout}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("interference.json")).unwrap())
            .unwrap();
    assert_eq!(j["first_contact"]["t_s"], 0.0);
    assert_eq!(j["first_contact"]["pairs"][0]["kind"], "cable-obstacle");
    assert_eq!(j["first_contact"]["pairs"][0]["cable"], 1);
    let csv = std::fs::read_to_string(dir.join("clearance.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header,
        [
            "t",
            "cable_cable_m",
            "cable_obstacle_m",
            "through_platform",
            "contact"
        ]
    );
    assert_eq!(lines.count(), 21);
    assert!(dir.join("clearance.svg").exists());
}

#[test]
fn an_obstacle_with_a_negative_size_is_refused_naming_the_key() {
    let rig = ipanema1_with(
        "\n[[obstacle]]\nshape = \"box\"\ncenter_m = [0.0, 0.0, 1.0]\nsize_m = [0.1, -0.2, 0.1]\n",
    );
    let out = cprrm()
        .args(["interference", "--scenario"])
        .arg(&rig)
        .arg("--out")
        .arg(temp("neg"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr).trim().to_string();
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(
        e.contains("obstacle[1].size_m") && e.contains("y = -0.2 m must be > 0"),
        "{e}"
    );
    let rig = ipanema1_with(
        "\n[[obstacle]]\nshape = \"cylinder\"\nfrom_m = [0.0, 0.0, 0.0]\nto_m = [0.0, 0.0, 1.0]\nradius_m = -0.1\n",
    );
    let out = cprrm()
        .args(["interference", "--scenario"])
        .arg(&rig)
        .arg("--out")
        .arg(temp("negr"))
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr).trim().to_string();
    assert!(
        !out.status.success() && e.contains("obstacle[1].radius_m"),
        "{e}"
    );
}
