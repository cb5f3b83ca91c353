//! `cprrm workspace --metric NAME`: the options, CSV columns, JSON and
//! summary lines of the per-point metrics of [`cprrm::metrics`], shared by
//! the 3T and the 3R3T workspace.

use std::fmt::Write as _;

use anyhow::{bail, Result};
use cprrm::metrics::{Metric, PoseMetrics};
use serde_json::{json, Value};

/// The metrics of `--metric` (repeatable, comma-separated, or `all`) for a
/// robot of `k` degrees of freedom, in the order given, without repeats.
///
/// # Errors
/// An unknown name (listing the names), or `stiffness-rotational` for a
/// point mass.
pub fn parse(list: &[String], k: usize) -> Result<Vec<Metric>> {
    let mut out: Vec<Metric> = Vec::new();
    for name in list.iter().flat_map(|s| s.split(',')) {
        let name = name.trim();
        if name.is_empty() {
            continue;
        }
        let add: Vec<Metric> = if name == "all" {
            Metric::ALL
                .into_iter()
                .filter(|m| m.applies_to(k))
                .collect()
        } else {
            let m = Metric::parse(name).map_err(|e| anyhow::anyhow!("--metric: {e}, or all"))?;
            if !m.applies_to(k) {
                bail!(
                    "--metric {}: a 3T point mass has no orientation; the rotational stiffness needs a 6-DOF scenario (robot.pattern = \"3R3T\")",
                    m.as_str()
                );
            }
            vec![m]
        };
        for m in add {
            if !out.contains(&m) {
                out.push(m);
            }
        }
    }
    Ok(out)
}

/// The unit of a metric's column, for the JSON.
pub fn unit(m: Metric, k: usize) -> &'static str {
    match m {
        Metric::CapacityMargin if k == 3 => "N",
        Metric::CapacityMargin => "N and N m (unscaled wrench space)",
        Metric::TensionFactor | Metric::ConditionNumber => "-",
        Metric::StiffnessTranslational => "N/m",
        Metric::StiffnessRotational => "N m/rad",
    }
}

/// `,capacity_margin,...` for a CSV header.
pub fn header(ms: &[Metric]) -> String {
    ms.iter().map(|m| format!(",{}", m.column())).collect()
}

/// Append one row's values (empty cells where a value does not exist).
pub fn push_row(line: &mut String, m: &PoseMetrics) {
    for (_, v) in &m.values {
        line.push(',');
        if let Some(v) = v {
            let _ = write!(line, "{v}");
        }
    }
}

/// Statistics of each metric over the points where `keep` holds: count,
/// min, max, mean, and where the minimum is.
pub fn summary(
    ms: &[Metric],
    k: usize,
    values: &[PoseMetrics],
    points: &[[f64; 3]],
    keep: &[bool],
) -> Value {
    let mut obj = serde_json::Map::new();
    for (j, &m) in ms.iter().enumerate() {
        let mut n = 0usize;
        let mut sum = 0.0;
        let mut min: Option<(f64, [f64; 3])> = None;
        let mut max: Option<f64> = None;
        for (i, v) in values.iter().enumerate() {
            if !keep[i] {
                continue;
            }
            if let Some(x) = v.values[j].1 {
                n += 1;
                sum += x;
                if min.is_none_or(|(lo, _)| x < lo) {
                    min = Some((x, points[i]));
                }
                max = Some(max.map_or(x, |hi: f64| hi.max(x)));
            }
        }
        obj.insert(
            m.column().to_string(),
            json!({
                "unit": unit(m, k),
                "points": n,
                "min": min.map(|(x, _)| x),
                "min_at_m": min.map(|(_, p)| p),
                "max": max,
                "mean": (n > 0).then(|| sum / n as f64),
            }),
        );
    }
    Value::Object(obj)
}

/// One summary line per metric: `capacity_margin [N]: 0.1 .. 2.3 (mean
/// 1.2) over 812 feasible grid points`.
pub fn words(out: &mut String, label: &str, stats: &Value) {
    if let Value::Object(map) = stats {
        for (name, s) in map {
            let unit = s["unit"].as_str().unwrap_or("");
            match (s["min"].as_f64(), s["max"].as_f64(), s["mean"].as_f64()) {
                (Some(lo), Some(hi), Some(mean)) => {
                    let _ = writeln!(
                        out,
                        "  {name} [{unit}]: {lo:.6} .. {hi:.6} (mean {mean:.6}) over {} {label}",
                        s["points"]
                    );
                }
                _ => {
                    let _ = writeln!(out, "  {name} [{unit}]: no value over the {label}");
                }
            }
        }
    }
}

/// The title of a metric's figure.
fn title(m: Metric) -> &'static str {
    match m {
        Metric::CapacityMargin => "Capacity margin",
        Metric::TensionFactor => "Tension factor min T / max T",
        Metric::ConditionNumber => "Condition number of A",
        Metric::StiffnessTranslational => "Smallest translational stiffness",
        Metric::StiffnessRotational => "Smallest rotational stiffness",
    }
}

/// One heatmap with a colour bar per metric, on the horizontal plane of the
/// grid nearest `z_m` (the path's start height), with the path projected
/// onto it: `metric_<column>_z_start.svg` and `.png` in `dir`. The grid is
/// `xs` x `ys` x `zs` (cell centres) and `values[ix + nx (iy + ny iz)]`;
/// cells without a value are grey. The capacity margin is drawn everywhere
/// on the diverging scale (white: zero, the boundary); the others on
/// viridis over the `feasible` points only (grey elsewhere: the
/// distribution of an infeasible point says little).
///
/// # Errors
/// A figure that cannot be written.
#[allow(clippy::too_many_arguments)]
pub fn figures(
    dir: &std::path::Path,
    ms: &[Metric],
    k: usize,
    xs: &[f64],
    ys: &[f64],
    zs: &[f64],
    values: &[PoseMetrics],
    feasible: &[bool],
    z_m: f64,
    path: &[[f64; 3]],
) -> Result<Vec<crate::figures::Figure>> {
    use crate::figures::{self, HeatmapScale};
    let iz = (0..zs.len())
        .min_by(|&a, &b| (zs[a] - z_m).abs().total_cmp(&(zs[b] - z_m).abs()))
        .unwrap_or(0);
    let (nx, ny) = (xs.len(), ys.len());
    let overlay = vec![(
        "path (projected)".to_string(),
        path.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
    )];
    let mut out = Vec::with_capacity(ms.len());
    for (j, &m) in ms.iter().enumerate() {
        let grid: Vec<Vec<f64>> = (0..ny)
            .map(|iy| {
                (0..nx)
                    .map(|ix| {
                        let i = ix + nx * (iy + ny * iz);
                        let shown = m == Metric::CapacityMargin || feasible[i];
                        values[i].values[j].1.filter(|_| shown).unwrap_or(f64::NAN)
                    })
                    .collect()
            })
            .collect();
        let scale = if m == Metric::CapacityMargin {
            HeatmapScale::Diverging
        } else {
            HeatmapScale::Sequential
        };
        out.push(figures::heatmap(
            dir,
            &format!("metric_{}_z_start", m.column()),
            &format!(
                "{}{}, plane z = {:.3} m (path start height)",
                title(m),
                if m == Metric::CapacityMargin {
                    ""
                } else {
                    " (feasible points)"
                },
                zs[iz]
            ),
            "x [m]",
            "y [m]",
            xs,
            ys,
            &grid,
            &format!("{} [{}]", m.column(), unit(m, k)),
            &overlay,
            scale,
        )?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_all_and_errors() {
        let v = parse(&["tension-factor,condition-number".into(), "all".into()], 3).unwrap();
        assert_eq!(v.len(), 4, "{v:?}");
        assert_eq!(v[0], Metric::TensionFactor);
        assert_eq!(parse(&["all".into()], 6).unwrap().len(), 5);
        let e = parse(&["stiffness-rotational".into()], 3)
            .unwrap_err()
            .to_string();
        assert!(e.contains("6-DOF"), "{e}");
        let e = parse(&["margin".into()], 3).unwrap_err().to_string();
        assert!(e.starts_with("--metric: unknown metric `margin`"), "{e}");
    }
}
