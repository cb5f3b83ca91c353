//! `cprrm simulate` for a 6-DOF (`3R3T`) scenario: the closed loop of
//! [`cprrm::platform_sim`], written as `trace.csv` (with the orientation
//! columns `a, b, c` and their references) and `summary.json`. No figures
//! or report yet.

use std::path::Path;

use anyhow::{bail, Result};
use cprrm::platform_sim;
use cprrm::scenario::Scenario;
use serde_json::json;

use crate::output::{atomic_write, ensure_dir};

/// Run a `3R3T` scenario and write its outputs to `out`.
///
/// # Errors
/// A scenario that does not build, a run that stops early (the trace up to
/// then is written), or an unwritable output.
pub fn run(sc: &Scenario, out: &Path, quiet: bool) -> Result<()> {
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
        "error": r.error,
        "wall_s": wall,
    });
    atomic_write(
        &out.join("summary.json"),
        (serde_json::to_string_pretty(&summary)? + "\n").as_bytes(),
    )?;
    if !quiet {
        crate::output::emit(&format!(
            "{}: 3R3T, {n} cables, {} plant; {t_reached:.3} s simulated in {wall:.2} s\n\
             max position error {:.4e} m, max orientation error {:.4e} rad\n\
             min tension {:.3} N, max |u| {:.3} V\n\
             (figures and report.html are not written for 3R3T yet)\nwrote {}\n",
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
