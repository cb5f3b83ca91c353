//! The user guide's worked examples run as written: every command of the
//! `sh` blocks of `docs/guide.md`, in order, with the `cprrm` of this build
//! first on `PATH`, in a fresh directory holding the guide's scenario files
//! (`docs/examples/`). A command that fails, or a scenario file the guide
//! names that does not exist, fails the test.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The lines of the guide's ```sh blocks (comments and blank lines dropped).
fn guide_commands(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut inside = false;
    for line in text.lines() {
        let trimmed = line.trim();
        if trimmed.starts_with("```") {
            inside = !inside && trimmed == "```sh";
            continue;
        }
        if inside && !trimmed.is_empty() && !trimmed.starts_with('#') {
            out.push(trimmed.to_string());
        }
    }
    out
}

#[test]
fn every_command_of_the_guide_runs() {
    let guide = std::fs::read_to_string(repo().join("docs/guide.md")).unwrap();
    let commands = guide_commands(&guide);
    assert!(
        commands.len() >= 8,
        "the guide has {} commands",
        commands.len()
    );
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("guide");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("docs/examples")).unwrap();
    for entry in std::fs::read_dir(repo().join("docs/examples")).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(
            &path,
            dir.join("docs/examples").join(path.file_name().unwrap()),
        )
        .unwrap();
    }
    let bin = assert_cmd::cargo::cargo_bin("cprrm");
    let path = format!(
        "{}:{}",
        bin.parent().unwrap().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    for cmd in &commands {
        for word in cmd
            .split_whitespace()
            .filter(|w| w.starts_with("docs/examples/"))
        {
            assert!(
                dir.join(word).is_file(),
                "the guide names {word}, which does not exist"
            );
        }
        let out = Command::new("sh")
            .arg("-c")
            .arg(cmd)
            .current_dir(&dir)
            .env("PATH", &path)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "`{cmd}` failed:\n{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // The runs the guide describes wrote their outputs.
    for f in [
        "out/guide/studio4/report.html",
        "out/guide/studio4-anim/animation.gif",
        "out/guide/frame8/trace.csv",
        "out/guide/frame8/animation.html",
    ] {
        assert!(dir.join(f).is_file(), "{f} was not written");
    }
    // The worked examples are the robots the guide describes.
    for (file, n, pattern) in [("studio4.toml", 4, "3T"), ("frame8.toml", 8, "3R3T")] {
        let sc = cprrm_scenario::Scenario::from_file(dir.join("docs/examples").join(file)).unwrap();
        assert_eq!(sc.n_cables(), n, "{file}");
        assert_eq!(
            matches!(sc.robot.pattern, cprrm_scenario::PatternKind::R3T3),
            pattern == "3R3T",
            "{file}"
        );
    }
}
