//! `cprrm simulate` for a 6-DOF (`3R3T`) scenario: the closed loop of
//! [`cprrm::platform_sim`], written as `trace.csv` (with the orientation
//! columns `a, b, c` and their references), `summary.json` and the figures
//! (orientation, its error, and the robot in top and side views, with the
//! platform and all `n` cables at the start and the end). No report yet.

use std::path::Path;

use anyhow::{bail, Result};
use cprrm::platform::{PlatformRobot, Pose};
use cprrm::platform_sim::{self, PlatformRun};
use cprrm::scenario::Scenario;
use nalgebra::Vector3;
use serde_json::json;

use crate::figures::line_plot;
use crate::output::{atomic_write, ensure_dir};

type Series = Vec<(String, Vec<(f64, f64)>)>;

/// The orientation, its error and the robot views; returns how many
/// figures were written.
fn write_figures(dir: &Path, robot: &PlatformRobot, r: &PlatformRun) -> Result<usize> {
    if r.samples.is_empty() {
        return Ok(0);
    }
    let names = ["a", "b", "c"];
    let mut orient: Series = Vec::new();
    for (k, name) in names.iter().enumerate() {
        orient.push((
            name.to_string(),
            r.samples.iter().map(|s| (s.t, s.angles_rad[k])).collect(),
        ));
        orient.push((
            format!("{name}_ref"),
            r.samples
                .iter()
                .map(|s| (s.t, s.angles_ref_rad[k]))
                .collect(),
        ));
    }
    line_plot(
        dir,
        "platform_orientation",
        "Platform orientation (a, b, c) and reference",
        "t [s]",
        "angle [rad]",
        &orient,
    )?;
    let mut err: Series = Vec::new();
    for (k, name) in names.iter().enumerate() {
        err.push((
            format!("{name} - {name}_ref"),
            r.samples
                .iter()
                .map(|s| (s.t, s.angles_rad[k] - s.angles_ref_rad[k]))
                .collect(),
        ));
    }
    line_plot(
        dir,
        "platform_orientation_error",
        "Orientation error",
        "t [s]",
        "error [rad]",
        &err,
    )?;
    let pos_err: Series = vec![(
        "|r - r_ref|".to_string(),
        r.samples
            .iter()
            .map(|s| {
                let d: f64 = (0..3)
                    .map(|c| (s.position_m[c] - s.position_ref_m[c]).powi(2))
                    .sum();
                (s.t, d.sqrt())
            })
            .collect(),
    )];
    line_plot(
        dir,
        "platform_position_error",
        "Position error",
        "t [s]",
        "error [m]",
        &pos_err,
    )?;
    // The robot: cables from the anchors to the attachments, the platform
    // outline and the path, at the end pose.
    let last = r.samples.last().expect("not empty");
    let pose = Pose::from_angles(Vector3::from(last.position_m), last.angles_rad)
        .map_err(|e| anyhow::anyhow!("robot view: {e}"))?;
    for (stem, title, (i, j), (xl, yl)) in [
        (
            "platform_robot_top",
            "Robot at the end, top view",
            (0, 1),
            ("x [m]", "y [m]"),
        ),
        (
            "platform_robot_side",
            "Robot at the end, side view",
            (0, 2),
            ("x [m]", "z [m]"),
        ),
    ] {
        let mut series: Series = Vec::new();
        let mut outline = Vec::new();
        for (k, route) in robot.kin.geometry.routes().iter().enumerate() {
            let p = pose.position_m + pose.orientation * route.attachment_m;
            outline.push((p[i], p[j]));
            for a in route.anchors() {
                series.push((format!("cable {}", k + 1), vec![(a[i], a[j]), (p[i], p[j])]));
            }
        }
        series.push(("platform".to_string(), outline));
        series.push((
            "path".to_string(),
            r.samples
                .iter()
                .map(|s| (s.position_m[i], s.position_m[j]))
                .collect(),
        ));
        line_plot(dir, stem, title, xl, yl, &series)?;
    }
    Ok(5)
}

/// Run a `3R3T` scenario and write its outputs to `out`.
///
/// # Errors
/// A scenario that does not build, a run that stops early (the trace up to
/// then is written), or an unwritable output.
pub fn run(sc: &Scenario, out: &Path, quiet: bool, figures: bool) -> Result<()> {
    let (robot, settings, line) = sc.platform_simulation()?;
    let n = robot.n_cables();
    let started = std::time::Instant::now();
    let r = platform_sim::run(&robot, line.as_ref(), &settings);
    let wall = started.elapsed().as_secs_f64();
    ensure_dir(out)?;
    atomic_write(
        &out.join("trace.csv"),
        platform_sim::trace_csv(&r, n).as_bytes(),
    )?;
    let t_reached = r.samples.last().map_or(0.0, |s| s.t);
    let summary = json!({
        "scenario": sc.name,
        "pattern": "3R3T",
        "cables": n,
        "plant": if settings.elastic.is_some() { "platform-elastic" } else { "platform-rigid" },
        "t_reached_s": t_reached,
        "max_position_error_m": r.max_position_error_m,
        "max_orientation_error_rad": r.max_orientation_error_rad,
        "min_tension_n": r.min_tension_n,
        "max_abs_voltage_v": r.max_abs_voltage_v,
        "time_negative_or_slack_s": r.time_negative_or_slack_s,
        "time_saturated_s": r.time_saturated_s,
        "tracking_lost_at_s": r.tracking_lost_at_s,
        "motion_end_s": r.motion_end_s,
        "completed": r.error.is_none(),
        "error": r.error,
        "verdict": r.verdict,
        "verdict_reasons": r.verdict_reasons,
    });
    atomic_write(
        &out.join("summary.json"),
        (serde_json::to_string_pretty(&summary)? + "\n").as_bytes(),
    )?;
    let written = if figures {
        write_figures(out, &robot, &r)?
    } else {
        0
    };
    if !quiet {
        crate::output::emit(&format!(
            "{}: 3R3T, {n} cables, {} plant; {t_reached:.3} s simulated in {wall:.2} s\n\
             max position error {:.4e} m, max orientation error {:.4e} rad\n\
             min tension {:.3} N, max |u| {:.3} V\n\
             verdict: {}{}\n\
             {written} figures (report.html is not written for 3R3T yet)\nwrote {}\n",
            sc.name,
            if settings.elastic.is_some() {
                "elastic"
            } else {
                "rigid"
            },
            r.max_position_error_m,
            r.max_orientation_error_rad,
            r.min_tension_n,
            r.max_abs_voltage_v,
            r.verdict.as_str().to_uppercase(),
            r.verdict_reasons
                .iter()
                .map(|x| format!("\n  - {x}"))
                .collect::<String>(),
            out.display()
        ))?;
    }
    if let Some(e) = &r.error {
        bail!(
            "{e} (the trace up to t = {t_reached:.4} s is in {})",
            out.join("trace.csv").display()
        );
    }
    Ok(())
}
