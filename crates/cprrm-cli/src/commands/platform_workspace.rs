//! `cprrm workspace` for a 6-DOF (`3R3T`) scenario: the wrench-feasible
//! volume at a fixed orientation, the orientation ranges at the path's
//! start and the path check, from [`cprrm::platform_workspace`].

use std::fmt::Write as _;

use anyhow::{anyhow, bail, Context, Result};
use cprrm::platform;
use cprrm::platform_workspace::{self as pw, OrientationSet, PlatformFeasibility};
use cprrm::tension::TensionLimits;
use cprrm_scenario::Scenario;
use serde_json::json;

use super::workspace::{
    hull_json, hull_spec, hull_words, method_arg, parse_tension_limits, parse_triple, uses_hull,
    WorkspaceArgs,
};
use crate::output::{atomic_write, ensure_dir};

/// Samples along the reference line for the path check.
const PATH_SAMPLES: usize = 101;

/// Scan step and limit \[rad\] of the orientation ranges.
const ANGLE_STEP_RAD: f64 = 0.02;
const ANGLE_MAX_RAD: f64 = std::f64::consts::FRAC_PI_2;

/// The orientations of `--orientation-mode` and `--orientation-set`, with
/// `base` for `constant`.
fn orientation_set(
    args: &WorkspaceArgs,
    base: nalgebra::UnitQuaternion<f64>,
) -> Result<OrientationSet> {
    let list = |text: &str| -> Result<Vec<nalgebra::UnitQuaternion<f64>>> {
        text.split(';')
            .filter(|t| !t.trim().is_empty())
            .map(|t| {
                let v = parse_triple("--orientation-set", t, "A,B,C [rad] per orientation")?;
                Ok(platform::rotation_from_angles(v))
            })
            .collect()
    };
    match (args.orientation_mode.as_str(), &args.orientation_set) {
        ("constant", None) => Ok(OrientationSet::Constant(base)),
        ("constant", Some(_)) => {
            bail!("--orientation-set needs --orientation-mode total or inclusion")
        }
        (mode @ ("total" | "inclusion"), Some(text)) => {
            let qs = list(text)?;
            if qs.is_empty() {
                bail!("--orientation-set is empty: give at least one orientation A,B,C [rad]");
            }
            Ok(if mode == "total" {
                OrientationSet::Total(qs)
            } else {
                OrientationSet::Inclusion(qs)
            })
        }
        ("total" | "inclusion", None) => bail!(
            "--orientation-mode {} needs --orientation-set A,B,C;A,B,C;... [rad]",
            args.orientation_mode
        ),
        (other, _) => {
            bail!("--orientation-mode must be constant, total or inclusion, got `{other}`")
        }
    }
}

/// Run `cprrm workspace` on a `3R3T` scenario.
///
/// # Errors
/// A bad option, a scenario that does not build, a failed analysis or an
/// unwritable output.
pub fn run(args: &WorkspaceArgs, sc: &Scenario) -> Result<()> {
    if args.dynamic {
        bail!("--dynamic is not available for 3R3T scenarios yet (no 6-DOF inverse dynamics)");
    }
    let metrics = super::workspace_metrics::parse(&args.metric, 6)?;
    let grid_spec = super::workspace::parse_resolution(&args.resolution)?;
    let robot = sc.platform_robot()?;
    let n = robot.n_cables();
    let limits = match &args.tension_limits {
        Some(t) => {
            let (lo, hi) = parse_tension_limits(t)?;
            TensionLimits::uniform(n, lo, hi).map_err(|e| anyhow!("--tension-limits: {e}"))?
        }
        None => robot.limits.clone(),
    };
    let method = method_arg(args, n, 6)?;
    let angles = match &args.orientation {
        Some(o) => parse_triple("--orientation", o, "A,B,C [rad]")?,
        None => robot.pose0.angles_rad(),
    };
    let q = platform::rotation_from_angles(angles);
    let set = orientation_set(args, q)?;
    let a_max = super::workspace::acceleration_bound(args)?;
    if a_max.is_some_and(|a| a > 0.0)
        && !matches!(set, OrientationSet::Constant(_))
        && robot.platform.com_m().norm() > 0.0
    {
        bail!("--acceleration-bound with --orientation-mode {}: the inertial moment (R c) x m a depends on the orientation; use the constant mode, or a platform with its centre of mass at the reference point", set.kind());
    }
    let external: Vec<platform::Twist> = super::workspace::wrench_vertices(args, 6)?
        .iter()
        .map(|v| platform::Twist::from_column_slice(v))
        .collect();
    let feas = PlatformFeasibility {
        gravity: !args.no_gravity,
        ..PlatformFeasibility::zero_wrench(method, limits.clone())
    }
    .with_wrench_set(&external, &robot.platform, &q, a_max);
    let hull_mode = uses_hull(args)?;
    let started = std::time::Instant::now();
    let (vol, hull) = if hull_mode {
        let g = &robot.kin.geometry;
        let c = g.lower() + 0.5 * g.extent();
        let spec = hull_spec(args, [c.x, c.y, c.z])?;
        (
            None,
            Some(pw::hull(&robot, &set, &feas, &spec).context("hull")?),
        )
    } else {
        let v = pw::volume_for(&robot, &set, &feas, args.volume_resolution)
            .context("wrench-feasible volume")?;
        (Some(v), None)
    };
    let volume_s = started.elapsed().as_secs_f64();
    let start = robot.pose0.position_m;
    let ranges =
        pw::orientation_ranges(&robot, &start, angles, &feas, ANGLE_STEP_RAD, ANGLE_MAX_RAD)
            .context("orientation ranges")?;
    let mut path = Vec::with_capacity(PATH_SAMPLES);
    for k in 0..PATH_SAMPLES {
        let f = k as f64 / (PATH_SAMPLES - 1) as f64;
        let p = start.lerp(&robot.pose_end.position_m, f);
        path.push((f, pw::is_feasible_for(&robot, &p, &set, &feas)?));
    }
    let infeasible = path.iter().filter(|(_, ok)| !ok).count();

    // --metric: the grid at the base orientation, and the path.
    let metric_files = if metrics.is_empty() {
        None
    } else {
        let ea_n = sc.model.elastic.ea_n;
        let g = &robot.kin.geometry;
        let (lo, ext) = (g.lower(), g.extent());
        let axis = |lo: f64, len: f64, m: usize| -> Vec<f64> {
            (0..m)
                .map(|i| lo + (i as f64 + 0.5) * len / m as f64)
                .collect()
        };
        let (xs, ys, zs) = (
            axis(lo.x, ext.x, grid_spec.nx),
            axis(lo.y, ext.y, grid_spec.ny),
            axis(lo.z, ext.z, grid_spec.nz),
        );
        let mut points = Vec::with_capacity(xs.len() * ys.len() * zs.len());
        for &z in &zs {
            for &y in &ys {
                for &x in &xs {
                    points.push([x, y, z]);
                }
            }
        }
        let eval = |p: &[f64; 3]| -> Result<(bool, cprrm::metrics::PoseMetrics)> {
            let pos = nalgebra::Vector3::from(*p);
            let ok = pw::is_feasible_for(&robot, &pos, &set, &feas)?;
            let m = pw::pose_metrics(&robot, &platform::Pose::new(pos, q), &feas, &metrics, ea_n)?;
            Ok((ok, m))
        };
        use rayon::prelude::*;
        let grid: Vec<(bool, cprrm::metrics::PoseMetrics)> = points
            .par_iter()
            .map(eval)
            .collect::<Result<_>>()
            .context("--metric")?;
        let line: Vec<[f64; 3]> = path
            .iter()
            .map(|(f, _)| {
                let p = start.lerp(&robot.pose_end.position_m, *f);
                [p.x, p.y, p.z]
            })
            .collect();
        let along: Vec<(bool, cprrm::metrics::PoseMetrics)> = line
            .par_iter()
            .map(eval)
            .collect::<Result<_>>()
            .context("--metric")?;
        Some((points, grid, line, along, xs, ys, zs))
    };

    let wrench = if feas.gravity { "gravity" } else { "zero" };
    let mut text = String::new();
    let _ = writeln!(
        text,
        "{}: 3R3T, {n} cables; {wrench} wrench, method {}, tension limits {} .. {} N",
        sc.name,
        feas.method.as_str(),
        limits.lo().min(),
        limits.hi().max()
    );
    let orientation_words = match &set {
        OrientationSet::Constant(_) => format!(
            "at orientation ({}, {}, {}) rad",
            angles[0], angles[1], angles[2]
        ),
        other => format!(
            "{} orientation workspace of {} orientations",
            other.kind(),
            other.len()
        ),
    };
    if let Some(vol) = &vol {
        let _ = writeln!(
            text,
            "wrench-feasible volume {orientation_words}: {:.6} m^3 = {:.2} % of the {:.3} m^3 box ({}^3 cells, {} feasible centres, {} boundary crossings bisected; {} evaluations in {:.1} s)",
            vol.volume_m3,
            100.0 * vol.fraction,
            vol.box_volume_m3,
            vol.n_per_axis,
            vol.feasible_cells,
            vol.switches,
            vol.evaluations,
            volume_s
        );
    }
    if let Some(h) = &hull {
        let _ = writeln!(text, "{orientation_words}: {}", hull_words(h, volume_s));
    }
    let _ = writeln!(
        text,
        "orientation ranges at the path start ({}, {}, {}) m, one angle at a time:",
        start.x, start.y, start.z
    );
    for r in &ranges {
        if r.feasible_at_base {
            let _ = writeln!(
                text,
                "  {}: {:.6} .. {:.6} rad ({:.3} .. {:.3} deg){}",
                r.angle,
                r.lo_rad,
                r.hi_rad,
                r.lo_rad.to_degrees(),
                r.hi_rad.to_degrees(),
                if r.open_lo || r.open_hi {
                    " (scan limit reached)"
                } else {
                    ""
                }
            );
        } else {
            let _ = writeln!(text, "  {}: the base orientation is infeasible", r.angle);
        }
    }
    let _ = writeln!(
        text,
        "path: {} of {PATH_SAMPLES} samples along the line infeasible",
        infeasible
    );
    let volume_json = vol.as_ref().map(|vol| {
        json!({
            "volume_m3": vol.volume_m3,
            "estimates_m3": vol.estimates_m3,
            "box_volume_m3": vol.box_volume_m3,
            "fraction": vol.fraction,
            "n_per_axis": vol.n_per_axis,
            "feasible_cells": vol.feasible_cells,
            "switches": vol.switches,
            "seconds": volume_s,
            "evaluations": vol.evaluations,
            "evaluations_per_s": vol.evaluations as f64 / volume_s.max(1e-9),
        })
    });
    let summary = json!({
        "scenario": sc.name,
        "pattern": "3R3T",
        "wrench": wrench,
        "method": feas.method.as_str(),
        "tension_limits_n": (0..n).map(|i| [limits.lo()[i], limits.hi()[i]]).collect::<Vec<_>>(),
        "orientation_rad": angles,
        "orientation_mode": set.kind(),
        "orientations": set.len(),
        "volume_method": if hull.is_some() { "hull" } else { "grid" },
        "volume_m3": hull.as_ref().map_or_else(|| vol.as_ref().map(|v| v.volume_m3), |h| Some(h.volume_m3)),
        "surface_m2": hull.as_ref().map(|h| h.surface_m2),
        "volume": volume_json,
        "hull": hull.as_ref().map(|h| hull_json(h, volume_s)),
        "orientation_ranges": ranges,
        "path": {
            "samples": PATH_SAMPLES,
            "infeasible_samples": infeasible,
        },
    });
    let mut summary = summary;
    ensure_dir(&args.out)?;
    if let Some((points, grid, line, along, xs, ys, zs)) = &metric_files {
        use super::workspace_metrics as wm;
        let cols = wm::header(&metrics);
        let mut csv = format!("x,y,z,feasible{cols}\n");
        for (p, (ok, m)) in points.iter().zip(grid) {
            let _ = write!(csv, "{},{},{},{ok}", p[0], p[1], p[2]);
            wm::push_row(&mut csv, m);
            csv.push('\n');
        }
        atomic_write(&args.out.join("grid.csv"), csv.as_bytes())?;
        let mut csv = format!("f,x,y,z,feasible{cols}\n");
        for ((p, (ok, m)), (f, _)) in line.iter().zip(along).zip(&path) {
            let _ = write!(csv, "{f},{},{},{},{ok}", p[0], p[1], p[2]);
            wm::push_row(&mut csv, m);
            csv.push('\n');
        }
        atomic_write(&args.out.join("path.csv"), csv.as_bytes())?;
        let values: Vec<cprrm::metrics::PoseMetrics> = grid.iter().map(|g| g.1.clone()).collect();
        let feasible_at: Vec<bool> = grid.iter().map(|g| g.0).collect();
        let figs = wm::figures(
            &args.out,
            &metrics,
            6,
            xs,
            ys,
            zs,
            &values,
            &feasible_at,
            start.z,
            line,
        )?;
        let keep: Vec<bool> = grid.iter().map(|g| g.0).collect();
        let grid_stats = wm::summary(&metrics, 6, &values, points, &keep);
        let values: Vec<cprrm::metrics::PoseMetrics> = along.iter().map(|g| g.1.clone()).collect();
        let path_stats = wm::summary(&metrics, 6, &values, line, &vec![true; line.len()]);
        let feasible = keep.iter().filter(|k| **k).count();
        let _ = writeln!(
            text,
            "metrics (--metric) at orientation ({}, {}, {}) rad on the {} x {} x {} grid ({feasible} of {} points feasible), over the feasible points:",
            angles[0], angles[1], angles[2], grid_spec.nx, grid_spec.ny, grid_spec.nz, points.len()
        );
        wm::words(&mut text, "feasible grid points", &grid_stats);
        let _ = writeln!(text, "metrics along the path:");
        wm::words(&mut text, "path samples", &path_stats);
        summary["metrics"] = json!({
            "names": metrics.iter().map(|m| m.column()).collect::<Vec<_>>(),
            "grid": { "nx": grid_spec.nx, "ny": grid_spec.ny, "nz": grid_spec.nz, "points": points.len(), "feasible_points": feasible, "placement": "cell centres" },
            "grid_feasible": grid_stats,
            "path": path_stats,
            "files": ["grid.csv", "path.csv"],
            "figures": figs.iter().map(|f| json!({
                "stem": f.stem,
                "title": f.title,
                "svg": f.svg.file_name().map(|n| n.to_string_lossy().into_owned()),
                "png": f.png.file_name().map(|n| n.to_string_lossy().into_owned()),
            })).collect::<Vec<_>>(),
        });
    }
    // The 3-D view of the boundary: the hull's mesh, or the boundary cell
    // centres of the volume grid.
    let path3: Vec<[f64; 3]> = path
        .iter()
        .map(|(f, _)| {
            let p = start.lerp(&robot.pose_end.position_m, *f);
            [p.x, p.y, p.z]
        })
        .collect();
    let (points, triangles, label) = match (&hull, &vol) {
        (Some(h), _) => (
            h.vertices.clone(),
            h.triangles.clone(),
            format!(
                "hull mesh, depth {} ({} triangles)",
                h.spec.depth,
                h.triangles.len()
            ),
        ),
        (None, Some(v)) => (
            v.boundary_m.clone(),
            Vec::new(),
            format!(
                "boundary cell centres of the {0}^3 volume grid ({1})",
                v.n_per_axis,
                v.boundary_m.len()
            ),
        ),
        (None, None) => (Vec::new(), Vec::new(), String::new()),
    };
    if !points.is_empty() {
        let f = super::workspace::boundary_figure(
            &args.out,
            &robot.kin.geometry,
            points,
            triangles,
            label,
            path3,
            &format!("wrench-feasible workspace, {orientation_words}"),
        )?;
        summary["figures"] = json!([{
            "stem": f.stem,
            "title": f.title,
            "svg": "boundary_3d.svg",
            "png": "boundary_3d.png",
        }]);
    }
    let json_text = serde_json::to_string_pretty(&summary)? + "\n";
    atomic_write(&args.out.join("workspace.json"), json_text.as_bytes())?;
    if !args.quiet {
        crate::output::emit(&format!("{text}wrote {}\n", args.out.display()))?;
    }
    Ok(())
}
