//! `cprrm interference`: do the cables touch each other, the platform or an
//! obstacle along the scenario's reference path?
//!
//! The numbers come from [`cprrm::interference::along_path`]; this module
//! adds the command line, `clearance.csv`, `interference.json`, the
//! clearance figure and the printed summary.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use cprrm::interference::{self, PathInterference};
use cprrm_scenario::Scenario;
use serde_json::json;

use crate::output::{atomic_write, ensure_dir};

const LONG_ABOUT: &str = "\
Check the cables for interference along the reference path.

Each cable is the straight segment from its platform attachment to its frame
anchor. Cable-cable: the smallest distance between the segments of two cables
(pairs that share an anchor or an attachment point are not compared: they
always meet there). Cable-platform (3R3T): a cable passing through the convex
hull of the platform's attachment points anywhere but at its own attachment.
Cable-obstacle: the distance to each [[obstacle]] of the scenario (boxes:
shape = \"box\", center_m, size_m; cylinders: shape = \"cylinder\", from_m,
to_m, radius_m). Two things touch at a distance <= interference.clearance_m
(default 0 m). The path is sampled evenly in time; the first contact is
located by bisection to 1e-9 s.

Output in --out: clearance.csv (t [s], cable_cable_m, cable_obstacle_m,
through_platform, contact), interference.json (first_contact with its time
and pairs, min_clearance with its pair and time) and clearance.svg/.png.

Examples:
    cprrm interference --preset ipanema1
    cprrm interference --scenario rig.toml --samples 2001 --out rig-int/";

/// Options of `cprrm interference`.
#[derive(Args, Debug, Clone)]
#[command(long_about = LONG_ABOUT)]
pub struct InterferenceArgs {
    /// Scenario TOML file [default: the embedded paper case study].
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    pub scenario: Option<PathBuf>,
    /// A built-in scenario instead of a file: `paper`, `camera4` or
    /// `ipanema1`.
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// Samples along the path, evenly spaced in time, 2 to 1000000.
    #[arg(long, value_name = "N", default_value_t = 1001)]
    pub samples: usize,
    /// Override a scenario key (`--set interference.clearance_m=0.002`).
    /// Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out/interference")]
    pub out: PathBuf,
    /// Do not print the summary.
    #[arg(long, short)]
    pub quiet: bool,
}

fn load(args: &InterferenceArgs) -> Result<Scenario> {
    let mut sc = match &args.scenario {
        Some(path) => Scenario::from_file(path)?,
        None => {
            Scenario::preset(args.preset.as_deref().unwrap_or("paper"))
                .context("--preset")?
                .0
        }
    };
    for kv in &args.set {
        let (k, v) = kv
            .split_once('=')
            .with_context(|| format!("--set expects KEY=VALUE, got `{kv}`"))?;
        sc.set(k.trim(), v.trim())
            .with_context(|| format!("--set {kv}"))?;
    }
    Ok(sc)
}

/// The interference of the scenario's reference path with `n_samples`
/// samples: `along_path` with the scenario's geometry, its path and its
/// `[interference]`/`[[obstacle]]` settings.
///
/// # Errors
/// A scenario that does not build, or bad obstacle keys.
pub fn along_reference(sc: &Scenario, n_samples: usize) -> Result<PathInterference> {
    let spec = sc.interference_spec()?;
    // One model for every robot: the reference pose (with the platform's
    // reference orientation for 3R3T) along the path.
    let model = sc.build()?;
    let g = model.dynamics.kin.geometry.clone();
    let duration = model.trajectory.duration();
    Ok(interference::along_path(
        &g,
        |t| model.reference_pose(t),
        duration,
        n_samples,
        &spec,
    ))
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x}")).unwrap_or_default()
}

/// Run `cprrm interference`.
///
/// # Errors
/// A bad option, a scenario that does not build or an unwritable output.
pub fn run(args: &InterferenceArgs) -> Result<()> {
    if !(2..=1_000_000).contains(&args.samples) {
        bail!("--samples must be in 2..=1000000, got {}", args.samples);
    }
    let sc = load(args)?;
    let rep = along_reference(&sc, args.samples)?;
    ensure_dir(&args.out)?;
    let mut csv = String::from("t,cable_cable_m,cable_obstacle_m,through_platform,contact\n");
    for s in &rep.samples {
        let through: Vec<String> = s.through_platform.iter().map(|c| c.to_string()).collect();
        let _ = writeln!(
            csv,
            "{},{},{},{},{}",
            s.t_s,
            opt(s.cable_cable_m),
            opt(s.cable_obstacle_m),
            through.join(" "),
            s.contact
        );
    }
    atomic_write(&args.out.join("clearance.csv"), csv.as_bytes())?;
    let mut text = String::new();
    let clearance = sc.interference.clearance_m;
    let _ = writeln!(
        text,
        "{}: {} cables, {} obstacles, contact at <= {clearance} m, {} samples",
        sc.name,
        sc.n_cables(),
        sc.obstacle.len(),
        rep.samples.len()
    );
    match &rep.first_contact {
        Some(fc) => {
            let pairs: Vec<String> = fc.pairs.iter().map(|p| p.to_string()).collect();
            let _ = writeln!(
                text,
                "first contact at t = {:.9} s: {}",
                fc.t_s,
                pairs.join(", ")
            );
        }
        None => {
            let _ = writeln!(text, "no contact along the path");
        }
    }
    if let Some((pair, d, t)) = &rep.min_clearance {
        let _ = writeln!(
            text,
            "smallest clearance {:.6} m ({pair}) at t = {t:.3} s",
            d
        );
    }
    let summary = json!({
        "scenario": sc.name,
        "clearance_m": clearance,
        "samples": rep.samples.len(),
        "first_contact": rep.first_contact.as_ref().map(|fc| json!({
            "t_s": fc.t_s,
            "pairs": fc.pairs,
            "names": fc.pairs.iter().map(|p| p.to_string()).collect::<Vec<_>>(),
        })),
        "min_clearance": rep.min_clearance.as_ref().map(|(p, d, t)| json!({
            "pair": p,
            "name": p.to_string(),
            "distance_m": d,
            "t_s": t,
        })),
    });
    atomic_write(
        &args.out.join("interference.json"),
        (serde_json::to_string_pretty(&summary)? + "\n").as_bytes(),
    )?;
    let series: Vec<(String, Vec<(f64, f64)>)> = [
        (
            "cable-cable",
            rep.samples
                .iter()
                .filter_map(|s| s.cable_cable_m.map(|d| (s.t_s, 1e3 * d)))
                .collect::<Vec<_>>(),
        ),
        (
            "cable-obstacle",
            rep.samples
                .iter()
                .filter_map(|s| s.cable_obstacle_m.map(|d| (s.t_s, 1e3 * d)))
                .collect(),
        ),
    ]
    .into_iter()
    .filter(|(_, v)| !v.is_empty())
    .map(|(n, v)| (n.to_string(), v))
    .collect();
    if !series.is_empty() {
        let mut series = series;
        let t_end = rep.samples.last().map_or(0.0, |s| s.t_s);
        series.push((
            "contact threshold".to_string(),
            vec![(0.0, 1e3 * clearance), (t_end, 1e3 * clearance)],
        ));
        crate::figures::line_plot(
            &args.out,
            "clearance",
            &format!("{}: smallest clearance along the path", sc.name),
            "t [s]",
            "clearance [mm]",
            &series,
        )?;
    }
    if !args.quiet {
        crate::output::emit(&format!("{text}wrote {}\n", args.out.display()))?;
    }
    Ok(())
}
