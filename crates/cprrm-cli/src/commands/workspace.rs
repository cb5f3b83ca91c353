//! `cprrm workspace`: where the carrier can be held at all, and where the
//! reference path leaves that region.
//!
//! The numbers come from [`cprrm::workspace`] (static tensions and hold
//! voltages on a grid over the box, and along the path); this module adds the
//! command line, the CSV and JSON files, the heatmaps, the HTML page and the
//! printed summary.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use cprrm::metrics::{Metric, PoseMetrics};
use cprrm::sim::Model;
use cprrm::tension::{Method, TensionLimits};
use cprrm::workspace::{
    self, Axis, FeasibilitySpec, Field, GridSpec, PathReport, PathSample, PathStretch,
    WorkspaceMap, WorkspaceVolume,
};
use cprrm_scenario::{Scenario, PAPER_TOML};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::figures::{self, Figure, HeatmapScale};
use crate::output::{atomic_write, OutDirLock};
use crate::report::{self, Page, Section};

/// Most grid points the command accepts (`128^3`): the map of that many
/// points takes a few seconds, a few hundred MB of memory and of `grid.csv`.
/// The library's own limit ([`workspace::MAX_GRID_POINTS`]) is higher.
pub const MAX_POINTS: u128 = 128 * 128 * 128;

/// Most path samples the command accepts.
pub const MAX_SAMPLES: usize = 1_000_000;

/// Header of `grid.csv`.
pub const GRID_HEADER: &str =
    "x,y,z,T1,T2,T3,min_tension,feasible,u1_hold,u2_hold,u3_hold,voltage_margin,holdable";

/// [`GRID_HEADER`] for a robot of `n` cables (`T1..Tn`, `u1_hold..un_hold`).
pub fn grid_header(n: usize) -> String {
    let t: Vec<String> = (1..=n).map(|i| format!("T{i}")).collect();
    let u: Vec<String> = (1..=n).map(|i| format!("u{i}_hold")).collect();
    format!(
        "x,y,z,{},min_tension,feasible,{},voltage_margin,holdable",
        t.join(","),
        u.join(",")
    )
}

/// [`PATH_HEADER`] for a robot of `n` cables.
pub fn path_header(n: usize) -> String {
    let t: Vec<String> = (1..=n).map(|i| format!("T{i}")).collect();
    let u: Vec<String> = (1..=n).map(|i| format!("u{i}")).collect();
    format!(
        "f,t,x,y,z,{},min_tension,feasible,{}",
        t.join(","),
        u.join(",")
    )
}

/// Header of `path.csv` and `path_dynamic.csv`.
pub const PATH_HEADER: &str = "f,t,x,y,z,T1,T2,T3,min_tension,feasible,u1,u2,u3";

const LONG_ABOUT: &str = "\
Map where the carrier can be held at rest, and check the reference path.

On a grid over the workspace box (cell centres: x_i = (i + 1/2) d / nx, and
likewise y in [0, s] and z in [-v, 0]) the static cable tensions solve
-A^T T = m g e_z, distributed by --method (unique for 3 cables: the one
solution; closed-form, improved-closed-form or optimal for more). A point is
(wrench-)feasible when that distribution lies within --tension-limits (the
scenario's [tension] limits by default; the rigid model lets a cable push, a
real one goes slack), and holdable when
it is feasible, the drums reach it (inverse kinematics) and the hold voltages
u_i = S_v,i M_i are within the rated voltage. The reference path is sampled
evenly in time; the ends of every infeasible stretch (some T_i <= 0) are
located by bisection to 1e-9 s. --wrench-vertex and --acceleration-bound
add a set of external wrenches and the d'Alembert wrenches of bounded
accelerations: every vertex must be balanced too. The wrench-feasible volume is computed on a
--volume-resolution grid with the boundary located by bisection along x, y
and z (cprrm::workspace::volume). With --dynamic the path is checked again with the reference
accelerations included, T = -A^-T m (pddot_ref + g e_z), together with the
feed-forward voltage of eq. (42) along it.

Output in --out (SI units: m, s, N, V; path fraction f in [0, 1] is the
distance travelled over the path length):
  grid.csv          one row per grid point, x fastest, then y, then z:
                    x,y,z [m], T1,T2,T3 [N], min_tension [N], feasible,
                    u1_hold,u2_hold,u3_hold [V], voltage_margin [V] (rated
                    minus the largest |u_i|), holdable; the voltage cells are
                    empty where the inverse kinematics fails
  path.csv          f, t [s], x,y,z [m], T1,T2,T3 [N], min_tension [N],
                    feasible, u1,u2,u3 [V] (hold voltages at rest)
  path_dynamic.csv  the same with the accelerations, u = feed-forward voltage
                    (with --dynamic)
  workspace.json    grid, method, tension_limits_n, volume (volume_m3,
                    box_volume_m3, fraction, percent, method, n_per_axis),
                    feasible and holdable fractions, the infeasible
                    stretches of the path (f_start, f_end, t_start_s, t_end_s,
                    cables, min_tension_n), voltages along the path, figures
  *.svg, *.png      minimum-tension heatmaps (white = zero = the feasibility
                    boundary) on horizontal planes at the heights of the path
                    start, middle and end and on vertical planes at y = s/2
                    and at the start's y, with the path projected onto them;
                    the hold-voltage margin at the start height; the minimum
                    tension along the path
  boundary_3d.svg/.png  the boundary in 3-D (isometric, equal scales, in
                    m): the feasible grid points with an infeasible
                    neighbour or on the box (coloured by height), or with
                    --volume-method hull the hull's mesh; the anchors, the
                    box and the path (3R3T: the volume grid's boundary
                    cell centres, or the hull)
  workspace.html    the summary, the stretches and the figures in one page
  with --metric     the metric columns at the end of grid.csv and path.csv
                    (capacity_margin [N], tension_factor, condition_number,
                    stiffness_translational_n_per_m; empty where a value
                    does not exist), workspace.json's `metrics` (min,
                    max, mean over the feasible grid points and the path),
                    and metric_<column>_z_start.svg/.png: each metric on
                    the plane of the path start with a colour bar (3R3T:
                    the same files, with a metric grid.csv and path.csv)

Examples:
    cprrm workspace
    cprrm workspace --resolution 81,71,41 --dynamic
    cprrm workspace --set carrier.mass_kg=0.5 --out heavy/
    cprrm workspace --preset camera4 --metric all
    cprrm workspace --preset camera4 --acceleration-bound 2 --wrench-vertex 1,0,0 --wrench-vertex -1,0,0";

/// Options of `cprrm workspace`.
// The field docs are clap's help text: `[N]`, `[kg]` are units, not links.
#[allow(rustdoc::broken_intra_doc_links)]
#[derive(Args, Debug, Clone)]
#[command(long_about = LONG_ABOUT)]
pub struct WorkspaceArgs {
    /// Scenario TOML file [default: the embedded paper case study; see
    /// `cprrm scenario`].
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    pub scenario: Option<PathBuf>,
    /// A built-in scenario (help: the preset table).
    #[arg(long, value_name = "NAME", help = crate::commands::scenario::preset_help())]
    pub preset: Option<String>,
    /// Tension distribution that decides feasibility: `unique`,
    /// `closed-form`, `improved-closed-form` or `optimal` [default: `unique`
    /// for 3 cables, `optimal` otherwise].
    #[arg(long, value_name = "METHOD")]
    pub method: Option<String>,
    /// Tension limits `LO,HI` [N] of every cable, `0 <= LO <= HI` [default:
    /// the scenario's `[tension]` limits].
    #[arg(long, value_name = "LO,HI")]
    pub tension_limits: Option<String>,
    /// Cells per axis of the grid of the wrench-feasible volume (refined at
    /// the boundary by bisection), >= 2.
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub volume_resolution: usize,
    /// Override a scenario key, e.g. `--set carrier.mass_kg=0.5` [kg] or
    /// `--set trajectory.end_m=[0.4,0.22,-0.1]` [m]; the unit is in the
    /// key's name. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Grid points per axis over the box: `N` for all three axes, or
    /// `NX,NY,NZ`; each >= 2, at most 2097152 (128^3) points in all.
    #[arg(long, value_name = "N|NX,NY,NZ", default_value = "41")]
    pub resolution: String,
    /// Samples along the reference path, evenly spaced in time over the
    /// motion, >= 2 (the default samples the case study's 6.03 s every
    /// 10 ms).
    #[arg(long, value_name = "N", default_value_t = 601)]
    pub samples: usize,
    /// Also check the path with the reference accelerations included, and
    /// the feed-forward voltage [V] needed along it (writes
    /// path_dynamic.csv) [default: off].
    #[arg(long)]
    pub dynamic: bool,
    /// Output directory for grid.csv, path.csv, workspace.json, the figures
    /// and workspace.html.
    #[arg(long, value_name = "DIR", default_value = "out/workspace")]
    pub out: PathBuf,
    /// Do not print the summary [default: off].
    #[arg(long, short)]
    pub quiet: bool,
    /// 3R3T only: the fixed orientation `A,B,C` (rad) of the volume, R =
    /// Rx(A) Ry(B) Rz(C) [default: the scenario's platform.orientation_rad].
    #[arg(long, value_name = "A,B,C", allow_hyphen_values = true)]
    pub orientation: Option<String>,
    /// 3R3T only: test the zero wrench instead of gravity [default: off].
    #[arg(long)]
    pub no_gravity: bool,
    /// How the volume is estimated: `grid` (the --volume-resolution grid
    /// refined at the boundary by bisection, clipped to the box) or `hull`
    /// (WireX's: rays from --hull-center through the vertices of an
    /// octahedron subdivided --hull-depth times, each bisected to the
    /// boundary; volume and surface; not clipped to the box).
    #[arg(long, value_name = "grid|hull", default_value = "grid")]
    pub volume_method: String,
    /// The hull's centre `X,Y,Z` [m]; it must be feasible [default: the
    /// centre of the box].
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub hull_center: Option<String>,
    /// The hull's subdivision depth D: 8 4^D triangles, 4^(D+1) + 2 rays;
    /// at most 8.
    #[arg(long, value_name = "D", default_value_t = 3)]
    pub hull_depth: usize,
    /// Length [m] of every ray of the hull (the far end of the bisection).
    #[arg(long, value_name = "M", default_value_t = 12.0)]
    pub hull_ray: f64,
    /// The hull's bisection stops at an interval this long [m].
    #[arg(long, value_name = "M", default_value_t = 1e-4)]
    pub hull_tolerance: f64,
    /// 3R3T only: `constant` (the --orientation alone), `total` (every
    /// orientation of --orientation-set must be feasible) or `inclusion`
    /// (at least one).
    #[arg(long, value_name = "MODE", default_value = "constant")]
    pub orientation_mode: String,
    /// 3R3T only: the orientations of `total`/`inclusion`, `A,B,C;A,B,C;...`
    /// in rad (R = Rx(A) Ry(B) Rz(C)).
    #[arg(long, value_name = "A,B,C;...", allow_hyphen_values = true)]
    pub orientation_set: Option<String>,
    /// Worker threads for the grid, the bisections and the hull's rays, 1 to
    /// 256 [default: the machine's cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Per-point metrics, added as columns of grid.csv and path.csv and
    /// summarised in workspace.json: `capacity-margin` (distance of the
    /// required wrench to the boundary of the available wrench set),
    /// `tension-factor` (min T / max T), `condition-number` (of A),
    /// `stiffness-translational` [N/m], `stiffness-rotational` [N m/rad]
    /// (3R3T), or `all`; repeatable or comma-separated. 3R3T: grid.csv on
    /// the --resolution grid at the fixed orientation.
    #[arg(long = "metric", value_name = "NAME")]
    pub metric: Vec<String>,
    /// A vertex of the set of external wrenches on the carrier or platform,
    /// `FX,FY,FZ` [N] (3T) or `FX,FY,FZ,MX,MY,MZ` [N, N m] about the
    /// reference point (3R3T); repeatable. A point is feasible when gravity
    /// plus every vertex is balanced (3T: and gravity alone); the feasible
    /// wrenches are a convex set, so the vertices stand for their polytope.
    #[arg(
        long = "wrench-vertex",
        value_name = "FX,FY,FZ[,MX,MY,MZ]",
        allow_hyphen_values = true
    )]
    pub wrench_vertex: Vec<String>,
    /// Dynamic feasibility: every translational acceleration with
    /// |a_x|, |a_y|, |a_z| <= A [m/s^2] (the 8 corners; constant velocity
    /// otherwise, no angular velocity) must be feasible, its d'Alembert
    /// wrench -m a (3R3T: with the moment -(R c) x m a) added to each
    /// wrench vertex.
    #[arg(long, value_name = "A", allow_hyphen_values = true)]
    pub acceleration_bound: Option<f64>,
}

/// `--wrench-vertex` values with `k` components each.
pub(crate) fn wrench_vertices(args: &WorkspaceArgs, k: usize) -> Result<Vec<Vec<f64>>> {
    let what = if k == 3 {
        "FX,FY,FZ [N]"
    } else {
        "FX,FY,FZ,MX,MY,MZ [N, N m]"
    };
    args.wrench_vertex
        .iter()
        .map(|s| {
            let v: Vec<f64> = s
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| anyhow!("--wrench-vertex expects {what}, got `{s}`"))?;
            if v.len() != k || v.iter().any(|x| !x.is_finite()) {
                bail!(
                    "--wrench-vertex expects {k} finite numbers {what} for this {} robot, got `{s}`",
                    if k == 3 { "3T" } else { "3R3T" }
                );
            }
            Ok(v)
        })
        .collect()
}

/// `--acceleration-bound`, checked.
pub(crate) fn acceleration_bound(args: &WorkspaceArgs) -> Result<Option<f64>> {
    match args.acceleration_bound {
        Some(a) if !(a.is_finite() && a >= 0.0) => {
            bail!("--acceleration-bound must be finite and >= 0 m/s^2, got {a}")
        }
        other => Ok(other),
    }
}

/// `--method` for an `n`-cable robot with `k` degrees of freedom (3 for a
/// point mass, 6 for a platform): `unique` by default for `n = k`, else
/// `optimal`; `unique` refused for `n != k`.
pub(crate) fn method_arg(args: &WorkspaceArgs, n: usize, k: usize) -> Result<Method> {
    let method = match &args.method {
        Some(name) => Method::parse(name).map_err(|e| anyhow!("--method: {e}"))?,
        None if n == k => Method::Unique,
        None => Method::parse("optimal")?,
    };
    if method == Method::Unique && n != k {
        let pattern = if k == 6 {
            "3R3T platform"
        } else {
            "3T point mass"
        };
        bail!("--method unique needs {k} cables for a {pattern}, the scenario has {n}");
    }
    Ok(method)
}

/// Parse `--hull-center X,Y,Z` [m].
pub(crate) fn parse_point(flag: &str, s: &str) -> Result<[f64; 3]> {
    parse_triple(flag, s, "X,Y,Z [m]")
}

/// Three finite numbers `A,B,C` of the option `flag`, described in errors
/// as `what` (`"X,Y,Z [m]"`, `"A,B,C [rad]"`).
pub(crate) fn parse_triple(flag: &str, s: &str, what: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| anyhow!("{flag} expects {what}, got `{s}`"))?;
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
        bail!("{flag} expects three finite numbers {what}, got `{s}`");
    }
    Ok([v[0], v[1], v[2]])
}

/// The hull settings of the options, around `default_center` [m].
pub(crate) fn hull_spec(
    args: &WorkspaceArgs,
    default_center: [f64; 3],
) -> Result<workspace::HullSpec> {
    let center_m = match &args.hull_center {
        Some(c) => parse_point("--hull-center", c)?,
        None => default_center,
    };
    if args.hull_depth > workspace::MAX_HULL_DEPTH {
        bail!(
            "--hull-depth must be at most {}, got {} ({} triangles)",
            workspace::MAX_HULL_DEPTH,
            args.hull_depth,
            8u128 << (2 * args.hull_depth.min(60))
        );
    }
    Ok(workspace::HullSpec {
        center_m,
        depth: args.hull_depth,
        ray_m: args.hull_ray,
        tolerance_m: args.hull_tolerance,
    })
}

/// Whether `--volume-method` is `hull` (else `grid`).
pub(crate) fn uses_hull(args: &WorkspaceArgs) -> Result<bool> {
    match args.volume_method.as_str() {
        "grid" => Ok(false),
        "hull" => Ok(true),
        other => bail!("--volume-method must be `grid` or `hull`, got `{other}`"),
    }
}

/// The JSON of a hull.
pub(crate) fn hull_json(h: &workspace::WorkspaceHull, seconds: f64) -> Value {
    json!({
        "method": "hull",
        "volume_m3": h.volume_m3,
        "surface_m2": h.surface_m2,
        "center_m": h.spec.center_m,
        "depth": h.spec.depth,
        "triangles": h.triangles.len(),
        "rays": h.vertices.len(),
        "ray_m": h.spec.ray_m,
        "tolerance_m": h.spec.tolerance_m,
        "open_rays": h.open_rays,
        "evaluations": h.evaluations,
        "seconds": seconds,
        "evaluations_per_s": h.evaluations as f64 / seconds.max(1e-9),
    })
}

/// The hull's line of the summary.
pub(crate) fn hull_words(h: &workspace::WorkspaceHull, seconds: f64) -> String {
    let c = h.spec.center_m;
    let mut s = format!(
        "hull around ({}, {}, {}) m, depth {} ({} triangles, {} rays of {} m bisected to {} m): \
         volume {:.6} m^3, surface {:.6} m^2 ({} evaluations in {:.3} s, {:.0} per s)",
        c[0],
        c[1],
        c[2],
        h.spec.depth,
        h.triangles.len(),
        h.vertices.len(),
        h.spec.ray_m,
        h.spec.tolerance_m,
        h.volume_m3,
        h.surface_m2,
        h.evaluations,
        seconds,
        h.evaluations as f64 / seconds.max(1e-9)
    );
    if h.open_rays > 0 {
        let _ = write!(
            s,
            "; {} rays feasible to their end (the set reaches beyond {} m)",
            h.open_rays, h.spec.ray_m
        );
    }
    s
}

/// Run `cprrm workspace` on `--threads` worker threads.
///
/// # Errors
/// As [`run_here`], or a bad `--threads`.
pub fn run(args: &WorkspaceArgs) -> Result<()> {
    let threads = match args.threads {
        Some(n) if n == 0 || n > super::sweep::MAX_THREADS => bail!(
            "--threads must be in 1..={}, got {n}",
            super::sweep::MAX_THREADS
        ),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;
    pool.install(|| run_here(args))
}

/// Run `cprrm workspace` on the current thread pool.
///
/// # Errors
/// If an option is invalid (the message names it), the scenario does not
/// load or build, the analysis fails (a singular `A` or torque map), or a
/// file cannot be written.
pub fn run_here(args: &WorkspaceArgs) -> Result<()> {
    let spec = parse_resolution(&args.resolution)?;
    if args.samples < 2 {
        bail!("--samples must be >= 2, got {}", args.samples);
    }
    if args.samples > MAX_SAMPLES {
        bail!(
            "--samples must be at most {MAX_SAMPLES}, got {}",
            args.samples
        );
    }
    if !(2..=128).contains(&args.volume_resolution) {
        bail!(
            "--volume-resolution must be in 2..=128, got {}",
            args.volume_resolution
        );
    }
    let hull_mode = uses_hull(args)?;
    let (scenario, scenario_text) = load_scenario(args)?;
    if scenario.robot.pattern == cprrm_scenario::PatternKind::R3T3 {
        return super::platform_workspace::run(args, &scenario);
    }
    if args.orientation.is_some()
        || args.no_gravity
        || args.orientation_set.is_some()
        || args.orientation_mode != "constant"
    {
        bail!(
            "--orientation, --orientation-mode, --orientation-set and --no-gravity need a 6-DOF \
             scenario (robot.pattern = \"3R3T\")"
        );
    }
    let metrics = super::workspace_metrics::parse(&args.metric, 3)?;
    let model = scenario.build()?;
    let feas = feasibility(args, &scenario)?;

    let wmap = workspace::map_with(&model, &spec, &feas).context("workspace map")?;
    let volume = workspace::volume(&model, &feas, args.volume_resolution)
        .context("wrench-feasible volume")?;
    let hull = if hull_mode {
        let g = &model.dynamics.kin.geometry;
        let c = g.lower() + 0.5 * g.extent();
        let spec = hull_spec(args, [c.x, c.y, c.z])?;
        let started = std::time::Instant::now();
        let h = workspace::hull(&model, &feas, &spec).context("hull")?;
        Some((h, started.elapsed().as_secs_f64()))
    } else {
        None
    };
    let stat =
        workspace::path_feasibility(&model, args.samples, false, &feas).context("path check")?;
    let dynm = if args.dynamic {
        Some(
            workspace::path_feasibility(&model, args.samples, true, &feas)
                .context("--dynamic path check")?,
        )
    } else {
        None
    };
    let ea_n = scenario.model.elastic.ea_n;
    let metrics_at = |points: Vec<[f64; 3]>| -> Result<Option<Vec<PoseMetrics>>> {
        if metrics.is_empty() {
            return Ok(None);
        }
        let v = points
            .par_iter()
            .map(|p| workspace::point_metrics(&model, &Vector3::from(*p), &feas, &metrics, ea_n))
            .collect::<Result<Vec<_>, _>>()
            .context("--metric")?;
        Ok(Some(v))
    };
    let grid_metrics = metrics_at(wmap.points.iter().map(|r| r.p).collect())?;
    let path_metrics = metrics_at(stat.samples.iter().map(|r| r.p).collect())?;
    // The path's first sample is the start: its tensions are the map's and
    // `cprrm pose --method`'s at that point (one distribution, `feas`).
    let start_tensions = stat.samples[0].tensions.clone();

    // Held while the files are written, so that they all come from this run.
    let _lock = OutDirLock::acquire(&args.out)?;
    let dir = args.out.as_path();
    let grid_extra = grid_metrics.as_deref().map(|v| (&metrics[..], v));
    let path_extra = path_metrics.as_deref().map(|v| (&metrics[..], v));
    atomic_write(
        &dir.join("grid.csv"),
        grid_csv(&wmap, grid_extra).as_bytes(),
    )?;
    atomic_write(
        &dir.join("path.csv"),
        path_csv(&stat.samples, path_extra).as_bytes(),
    )?;
    if let Some(d) = &dynm {
        atomic_write(
            &dir.join("path_dynamic.csv"),
            path_csv(&d.samples, None).as_bytes(),
        )?;
    }

    let mut figures = write_figures(dir, &model, &wmap, &stat, dynm.as_ref())?;
    let path3: Vec<[f64; 3]> = stat.samples.iter().map(|r| r.p).collect();
    let (points, triangles, label) = match &hull {
        Some((h, _)) => (
            h.vertices.clone(),
            h.triangles.clone(),
            format!(
                "hull mesh, depth {} ({} triangles)",
                h.spec.depth,
                h.triangles.len()
            ),
        ),
        None => {
            let b = wmap.boundary_points();
            let label = format!(
                "boundary points of the {} x {} x {} grid ({})",
                spec.nx,
                spec.ny,
                spec.nz,
                b.len()
            );
            (b, Vec::new(), label)
        }
    };
    if !points.is_empty() {
        figures.push(boundary_figure(
            dir,
            &model.dynamics.kin.geometry,
            points,
            triangles,
            label,
            path3,
            "wrench-feasible workspace",
        )?);
    }
    if let Some(g) = &grid_metrics {
        let path3: Vec<[f64; 3]> = stat.samples.iter().map(|r| r.p).collect();
        figures.extend(super::workspace_metrics::figures(
            dir,
            &metrics,
            3,
            &wmap.xs,
            &wmap.ys,
            &wmap.zs,
            g,
            &wmap.points.iter().map(|r| r.feasible).collect::<Vec<_>>(),
            stat.samples[0].p[2],
            &path3,
        )?);
    }

    let mut text = summary_text(
        &scenario,
        &wmap,
        &volume,
        &stat,
        dynm.as_ref(),
        &start_tensions,
    );
    let mut summary = summary_json(
        &scenario,
        &wmap,
        &volume,
        &stat,
        dynm.as_ref(),
        &start_tensions,
        &figures,
        dir,
    );
    if let (Some(g), Some(pm)) = (&grid_metrics, &path_metrics) {
        use super::workspace_metrics as wm;
        let points: Vec<[f64; 3]> = wmap.points.iter().map(|r| r.p).collect();
        let feasible: Vec<bool> = wmap.points.iter().map(|r| r.feasible).collect();
        let grid_stats = wm::summary(&metrics, 3, g, &points, &feasible);
        let path_points: Vec<[f64; 3]> = stat.samples.iter().map(|r| r.p).collect();
        let path_stats = wm::summary(&metrics, 3, pm, &path_points, &vec![true; pm.len()]);
        let _ = writeln!(text, "metrics (--metric) over the feasible grid points:");
        wm::words(&mut text, "feasible grid points", &grid_stats);
        let _ = writeln!(text, "metrics along the path:");
        wm::words(&mut text, "path samples", &path_stats);
        summary["metrics"] = json!({
            "names": metrics.iter().map(|m| m.column()).collect::<Vec<_>>(),
            "grid_feasible": grid_stats,
            "path": path_stats,
        });
    }
    match &hull {
        Some((h, secs)) => {
            let _ = writeln!(text, "{}", hull_words(h, *secs));
            summary["volume_method"] = json!("hull");
            summary["volume_m3"] = json!(h.volume_m3);
            summary["surface_m2"] = json!(h.surface_m2);
            summary["hull"] = hull_json(h, *secs);
        }
        None => {
            summary["volume_method"] = json!("grid");
            summary["volume_m3"] = json!(volume.volume_m3);
            summary["surface_m2"] = Value::Null;
        }
    }
    let json_text = serde_json::to_string_pretty(&summary)? + "\n";
    atomic_write(&dir.join("workspace.json"), json_text.as_bytes())?;

    let (columns, rows) = stretch_table(&stat, dynm.as_ref());
    let title = format!("Workspace feasibility: {}", scenario.name);
    let page = Page {
        title: &title,
        sections: vec![
            Section::Text {
                heading: "Summary",
                text: &text,
            },
            Section::Table {
                heading: "Infeasible stretches of the path",
                columns: &columns,
                rows: &rows,
            },
            Section::Figures {
                heading: "Figures",
                figures: &figures,
            },
            Section::Numbers {
                heading: "Key numbers",
                value: &summary,
            },
            Section::Code {
                heading: "Scenario",
                text: &scenario_text,
            },
        ],
    };
    report::write_page(&dir.join("workspace.html"), &page)?;

    if !args.quiet {
        crate::output::emit(&format!("{text}wrote {}\n", dir.display()))?;
    }
    Ok(())
}

/// Parse `--resolution`: `N` or `NX,NY,NZ`, each >= 2, at most
/// [`MAX_POINTS`] points.
pub(crate) fn parse_resolution(s: &str) -> Result<GridSpec> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let bad = || anyhow!("--resolution expects N or NX,NY,NZ (integers >= 2), got `{s}`");
    let values: Vec<usize> = parts
        .iter()
        .map(|p| p.parse::<usize>().map_err(|_| bad()))
        .collect::<Result<_>>()?;
    let spec = match values[..] {
        [n] => {
            if n < 2 {
                bail!("--resolution must be >= 2 per axis, got {n}");
            }
            GridSpec::uniform(n)
        }
        [nx, ny, nz] => {
            for (axis, n) in [("NX", nx), ("NY", ny), ("NZ", nz)] {
                if n < 2 {
                    bail!("--resolution must be >= 2 per axis, got {n} for {axis}");
                }
            }
            GridSpec { nx, ny, nz }
        }
        _ => return Err(bad()),
    };
    let count = (spec.nx as u128)
        .saturating_mul(spec.ny as u128)
        .saturating_mul(spec.nz as u128);
    if count > MAX_POINTS {
        bail!(
            "--resolution {s} gives {} x {} x {} = {count} grid points, more than the limit of \
             {MAX_POINTS} (128^3)",
            spec.nx,
            spec.ny,
            spec.nz
        );
    }
    Ok(spec)
}

/// Parse `--tension-limits LO,HI` [N].
pub(crate) fn parse_tension_limits(s: &str) -> Result<(f64, f64)> {
    let bad = |why: &str| {
        anyhow!("--tension-limits expects LO,HI [N] with 0 <= LO <= HI, got `{s}`: {why}")
    };
    let (lo, hi) = s.split_once(',').ok_or_else(|| bad("missing comma"))?;
    let num = |v: &str| {
        v.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad("not a finite number"))
    };
    let (lo, hi) = (num(lo)?, num(hi)?);
    if lo < 0.0 {
        return Err(bad("LO < 0"));
    }
    if lo > hi {
        return Err(bad("LO > HI"));
    }
    Ok((lo, hi))
}

/// The feasibility test of the options: `--method` (default `unique` for 3
/// cables, `optimal` otherwise) and `--tension-limits` (default the
/// scenario's).
fn feasibility(args: &WorkspaceArgs, sc: &Scenario) -> Result<FeasibilitySpec> {
    let n = sc.n_cables();
    let limits: Vec<(f64, f64)> = match &args.tension_limits {
        Some(text) => vec![parse_tension_limits(text)?; n],
        None => sc.tension_limits()?,
    };
    let method = method_arg(args, n, 3)?;
    let limits = TensionLimits::new(
        limits.iter().map(|l| l.0).collect::<Vec<_>>().into(),
        limits.iter().map(|l| l.1).collect::<Vec<_>>().into(),
    )
    .map_err(|e| anyhow!("--tension-limits: {e}"))?;
    let external: Vec<Vector3<f64>> = wrench_vertices(args, 3)?
        .iter()
        .map(|v| Vector3::new(v[0], v[1], v[2]))
        .collect();
    Ok(FeasibilitySpec::new(method, limits).with_wrench_set(
        &external,
        sc.carrier.mass_kg,
        acceleration_bound(args)?,
    ))
}

/// The scenario with the `--set` overrides, and its text for the report.
fn load_scenario(args: &WorkspaceArgs) -> Result<(Scenario, String)> {
    let (mut sc, text) = match &args.scenario {
        Some(path) => {
            let sc = Scenario::from_file(path)?;
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            (sc, text)
        }
        None => match args.preset.as_deref() {
            None => (Scenario::paper(), PAPER_TOML.to_string()),
            Some(name) => {
                let (sc, text) = Scenario::preset(name).context("--preset")?;
                (sc, text.to_string())
            }
        },
    };
    for kv in &args.set {
        let (k, v) = kv
            .split_once('=')
            .with_context(|| format!("--set expects KEY=VALUE, got `{kv}`"))?;
        sc.set(k.trim(), v.trim())
            .with_context(|| format!("--set {kv}"))?;
    }
    // With overrides, the report shows the effective scenario.
    let text = if args.set.is_empty() {
        text
    } else {
        sc.to_toml_string()
    };
    Ok((sc, text))
}

// ---------------------------------------------------------------------------
// CSV
// ---------------------------------------------------------------------------

fn push_opt(line: &mut String, v: Option<f64>) {
    line.push(',');
    if let Some(v) = v {
        let _ = write!(line, "{v}");
    }
}

/// Metric columns appended to a CSV: the metrics and one value set per row.
type Extra<'a> = Option<(&'a [Metric], &'a [PoseMetrics])>;

fn grid_csv(w: &WorkspaceMap, extra: Extra) -> String {
    let mut s = String::with_capacity(160 * (w.points.len() + 1));
    let n = w.points.first().map_or(3, |r| r.tensions.len());
    s.push_str(&grid_header(n));
    if let Some((ms, _)) = extra {
        s.push_str(&super::workspace_metrics::header(ms));
    }
    s.push('\n');
    for (row, r) in w.points.iter().enumerate() {
        let [x, y, z] = r.p;
        let _ = write!(s, "{x},{y},{z}");
        for t in &r.tensions {
            let _ = write!(s, ",{t}");
        }
        let _ = write!(s, ",{},{}", r.min_tension_n, r.feasible);
        for i in 0..n {
            push_opt(&mut s, r.hold_voltage_v.as_ref().map(|u| u[i]));
        }
        push_opt(&mut s, r.voltage_margin_v);
        let _ = write!(s, ",{}", r.holdable);
        if let Some((_, v)) = extra {
            super::workspace_metrics::push_row(&mut s, &v[row]);
        }
        s.push('\n');
    }
    s
}

fn path_csv(samples: &[PathSample], extra: Extra) -> String {
    let mut s = String::with_capacity(200 * (samples.len() + 1));
    let n = samples.first().map_or(3, |r| r.tensions.len());
    s.push_str(&path_header(n));
    if let Some((ms, _)) = extra {
        s.push_str(&super::workspace_metrics::header(ms));
    }
    s.push('\n');
    for (row, r) in samples.iter().enumerate() {
        let [x, y, z] = r.p;
        let _ = write!(s, "{},{},{x},{y},{z}", r.f, r.t);
        for t in &r.tensions {
            let _ = write!(s, ",{t}");
        }
        let _ = write!(s, ",{},{}", r.min_tension_n, r.feasible);
        for i in 0..n {
            push_opt(&mut s, r.voltage.as_ref().map(|u| u[i]));
        }
        if let Some((_, v)) = extra {
            super::workspace_metrics::push_row(&mut s, &v[row]);
        }
        s.push('\n');
    }
    s
}

// ---------------------------------------------------------------------------
// Words
// ---------------------------------------------------------------------------

/// The smallest tension of each cable of `stretch` over the samples inside
/// it, for the cables it names.
fn cable_minima(report: &PathReport, stretch: &PathStretch) -> Vec<(usize, f64)> {
    stretch
        .cables
        .iter()
        .map(|&c| {
            let m = report
                .samples
                .iter()
                .filter(|s| s.t >= stretch.t_start_s && s.t <= stretch.t_end_s)
                .map(|s| s.tensions[c - 1])
                .fold(f64::INFINITY, f64::min);
            (c, m)
        })
        .collect()
}

fn join_and(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [a] => a.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// `infeasible from 0.0 % to 16.45 % of the path (t = ...): cable 3 would
/// have to push (min T3 = -0.669 N)`; a cable below a positive lower limit
/// or above its upper limit is named with that limit.
fn stretch_words(report: &PathReport, s: &PathStretch, limits: &[(f64, f64)]) -> String {
    let minima = cable_minima(report, s);
    let mut parts = Vec::new();
    let pushing: Vec<usize> = s
        .cables
        .iter()
        .copied()
        .filter(|&c| limits[c - 1].0 == 0.0)
        .collect();
    if !pushing.is_empty() {
        let cables = join_and(&pushing.iter().map(|c| c.to_string()).collect::<Vec<_>>());
        let noun = if pushing.len() == 1 {
            "cable"
        } else {
            "cables"
        };
        let mins = minima
            .iter()
            .filter(|(c, _)| pushing.contains(c))
            .map(|(c, m)| format!("min T{c} = {m:.3} N"))
            .collect::<Vec<_>>()
            .join(", ");
        parts.push(format!("{noun} {cables} would have to push ({mins})"));
    }
    for &(c, m) in minima.iter().filter(|(c, _)| !pushing.contains(c)) {
        parts.push(format!(
            "cable {c} below its lower limit {} N (min T{c} = {m:.3} N)",
            limits[c - 1].0
        ));
    }
    for &c in &s.cables_above {
        let max = report
            .samples
            .iter()
            .filter(|x| x.t >= s.t_start_s && x.t <= s.t_end_s)
            .map(|x| x.tensions[c - 1])
            .fold(f64::NEG_INFINITY, f64::max);
        parts.push(format!(
            "cable {c} above its upper limit {} N (max T{c} = {max:.3} N)",
            limits[c - 1].1
        ));
    }
    if parts.is_empty() {
        parts.push("the distribution is not in equilibrium".to_string());
    }
    format!(
        "infeasible from {} % to {} % of the path (t = {:.3} s to {:.3} s): {}",
        percent(s.f_start),
        percent(s.f_end),
        s.t_start_s,
        s.t_end_s,
        parts.join("; ")
    )
}

/// A path fraction in percent: `0.0`, `16.45`.
fn percent(f: f64) -> String {
    let p = 100.0 * f;
    if p == 0.0 || p == 100.0 {
        format!("{p:.1}")
    } else {
        format!("{p:.2}")
    }
}

/// Largest `|u_i|` along the path: (value [V], winch 1-3, sample).
fn max_voltage(report: &PathReport) -> Option<(f64, usize, &PathSample)> {
    report
        .samples
        .iter()
        .filter_map(|s| s.voltage.as_ref().map(|u| (s, u)))
        .flat_map(|(s, u)| u.iter().enumerate().map(move |(i, v)| (v.abs(), i + 1, s)))
        .max_by(|a, b| a.0.total_cmp(&b.0))
}

fn path_words(out: &mut String, label: &str, report: &PathReport, w: &WorkspaceMap, what_u: &str) {
    let rated = w.rated_voltage_v;
    if report.infeasible.is_empty() {
        let low = report
            .samples
            .iter()
            .min_by(|a, b| a.min_tension_n.total_cmp(&b.min_tension_n))
            .expect("a path report has >= 2 samples");
        let _ = writeln!(
            out,
            "{label}: feasible along the whole path (smallest tension {:.3} N at {} % of the path)",
            low.min_tension_n,
            percent(low.f)
        );
    }
    for s in &report.infeasible {
        let _ = writeln!(
            out,
            "{label}: {}",
            stretch_words(report, s, &w.tension_limits)
        );
    }
    let missing = report
        .samples
        .iter()
        .filter(|s| s.voltage.is_none())
        .count();
    match max_voltage(report) {
        Some((u, i, s)) => {
            let verdict = if u <= rated {
                format!("within the rated {rated} V")
            } else {
                format!("above the rated {rated} V")
            };
            let _ = writeln!(
                out,
                "{label}: {what_u} up to |u{i}| = {u:.3} V (at {} % of the path, t = {:.3} s), \
                 {verdict}",
                percent(s.f),
                s.t
            );
        }
        None => {
            let _ = writeln!(out, "{label}: no {what_u}: the drums do not reach the path");
        }
    }
    if missing > 0 {
        let _ = writeln!(
            out,
            "{label}: the drums do not reach {missing} of {} samples (no voltage there)",
            report.samples.len()
        );
    }
}

fn limits_words(w: &WorkspaceMap) -> String {
    let (lo, hi) = w
        .tension_limits
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, l| {
            (a.0.min(l.0), a.1.max(l.1))
        });
    format!("{lo}..{hi} N")
}

fn summary_text(
    sc: &Scenario,
    w: &WorkspaceMap,
    vol: &WorkspaceVolume,
    stat: &PathReport,
    dynm: Option<&PathReport>,
    start_tensions: &[f64],
) -> String {
    let ext = w.geometry.extent();
    let s = &w.spec;
    let p0 = stat.samples[0].p;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "scenario {}: {} x {} x {} grid ({} points) over the {} x {} x {} m box",
        sc.name,
        s.nx,
        s.ny,
        s.nz,
        w.points.len(),
        ext.x,
        ext.y,
        ext.z
    );
    let _ = writeln!(
        out,
        "feasible (method {}, tensions within {} at rest): {:.2} % of the grid points",
        w.method,
        limits_words(w),
        100.0 * w.feasible_fraction
    );
    let _ = writeln!(
        out,
        "wrench-feasible volume (method {}, {}^3 cells refined by bisection): {:.6} m^3 = {:.2} % \
         of the {:.6} m^3 box",
        vol.method,
        vol.n_per_axis,
        vol.volume_m3,
        100.0 * vol.fraction,
        vol.box_volume_m3
    );
    let _ = writeln!(
        out,
        "holdable (feasible, reachable by the drums, hold voltage within {} V): {:.2} % of the \
         box volume",
        w.rated_voltage_v,
        100.0 * w.holdable_fraction
    );
    let frac = |pred: &dyn Fn(&workspace::PointResult) -> bool| {
        100.0 * w.points.iter().filter(|r| r.feasible && pred(r)).count() as f64
            / w.points.len() as f64
    };
    let unreachable = frac(&|r| r.hold_voltage_v.is_none());
    let over = frac(&|r| r.voltage_margin_v.is_some_and(|m| m < 0.0));
    let _ = writeln!(
        out,
        "feasible but not holdable: {unreachable:.2} % of the box out of the drums' reach \
         (inverse kinematics fails), {over:.2} % needing more than {} V",
        w.rated_voltage_v
    );
    let _ = writeln!(
        out,
        "path start ({}, {}, {}) m: static T = ({}) N (method {}, as every tension of this \
         summary)",
        p0[0],
        p0[1],
        p0[2],
        start_tensions
            .iter()
            .map(|t| format!("{t:.4}"))
            .collect::<Vec<_>>()
            .join(", "),
        w.method
    );
    path_words(&mut out, "path", stat, w, "hold voltage");
    if let Some(d) = dynm {
        path_words(
            &mut out,
            "path with accelerations",
            d,
            w,
            "feed-forward voltage",
        );
    }
    out
}

// ---------------------------------------------------------------------------
// JSON and the table
// ---------------------------------------------------------------------------

fn stretch_json(report: &PathReport, s: &PathStretch) -> Value {
    json!({
        "f_start": s.f_start,
        "f_end": s.f_end,
        "t_start_s": s.t_start_s,
        "t_end_s": s.t_end_s,
        "cables": s.cables,
        "cables_above_max": s.cables_above,
        "min_tension_n": s.min_tension_n,
        "cable_min_tension_n": cable_minima(report, s).iter().map(|m| m.1).collect::<Vec<_>>(),
    })
}

fn path_json(report: &PathReport, rated: f64) -> Value {
    let infeasible: Vec<Value> = report
        .infeasible
        .iter()
        .map(|s| stretch_json(report, s))
        .collect();
    let infeasible_fraction: f64 = report.infeasible.iter().map(|s| s.f_end - s.f_start).sum();
    let voltage = max_voltage(report).map(|(u, i, s)| {
        json!({
            "max_abs_voltage_v": u,
            "winch": i,
            "f": s.f,
            "t_s": s.t,
            "within_rated": u <= rated,
        })
    });
    json!({
        "dynamic": report.dynamic,
        "infeasible": infeasible,
        "infeasible_fraction": infeasible_fraction,
        "voltage": voltage,
        "samples_unreachable": report.samples.iter().filter(|s| s.voltage.is_none()).count(),
    })
}

#[allow(clippy::too_many_arguments)]
fn summary_json(
    sc: &Scenario,
    w: &WorkspaceMap,
    vol: &WorkspaceVolume,
    stat: &PathReport,
    dynm: Option<&PathReport>,
    start_tensions: &[f64],
    figures: &[Figure],
    dir: &Path,
) -> Value {
    let ext = w.geometry.extent();
    let rel = |p: &Path| {
        p.strip_prefix(dir)
            .unwrap_or(p)
            .to_string_lossy()
            .into_owned()
    };
    let mut files = vec!["grid.csv", "path.csv"];
    if dynm.is_some() {
        files.push("path_dynamic.csv");
    }
    files.extend(["workspace.json", "workspace.html"]);
    json!({
        "scenario": sc.name,
        "grid": {
            "nx": w.spec.nx,
            "ny": w.spec.ny,
            "nz": w.spec.nz,
            "points": w.points.len(),
            "placement": "cell centres",
            "x_m": [w.xs[0], w.xs[w.xs.len() - 1]],
            "y_m": [w.ys[0], w.ys[w.ys.len() - 1]],
            "z_m": [w.zs[0], w.zs[w.zs.len() - 1]],
        },
        "box_m": [ext.x, ext.y, ext.z],
        "rated_voltage_v": w.rated_voltage_v,
        "feasible_fraction": w.feasible_fraction,
        "holdable_fraction": w.holdable_fraction,
        "method": w.method,
        "tension_limits_n": w.tension_limits,
        "volume": {
            "volume_m3": vol.volume_m3,
            "box_volume_m3": vol.box_volume_m3,
            "fraction": vol.fraction,
            "percent": 100.0 * vol.fraction,
            "method": vol.method,
            "n_per_axis": vol.n_per_axis,
            "cells": vol.cells,
            "switches": vol.switches,
            "estimates_m3": vol.estimates_m3,
        },
        "path": {
            "samples": stat.samples.len(),
            "length_m": stat.length_m,
            "duration_s": stat.duration_s,
            "start_m": stat.samples[0].p,
            "end_m": stat.samples[stat.samples.len() - 1].p,
            "start_static_tensions_n": start_tensions,
        },
        "static": path_json(stat, w.rated_voltage_v),
        "dynamic": dynm.map(|d| path_json(d, w.rated_voltage_v)),
        "figures": figures.iter().map(|f| json!({
            "stem": f.stem,
            "title": f.title,
            "svg": rel(&f.svg),
            "png": rel(&f.png),
        })).collect::<Vec<_>>(),
        "files": files,
    })
}

fn stretch_table(stat: &PathReport, dynm: Option<&PathReport>) -> (Vec<String>, Vec<Vec<String>>) {
    let columns = [
        "check",
        "from [% of path]",
        "to [% of path]",
        "from t [s]",
        "to t [s]",
        "cables that push",
        "min tension [N]",
    ]
    .map(String::from)
    .to_vec();
    let mut rows = Vec::new();
    for (label, report) in
        std::iter::once(("static", stat)).chain(dynm.map(|d| ("with accelerations", d)))
    {
        if report.infeasible.is_empty() {
            rows.push(vec![
                label.to_string(),
                "feasible along the whole path".into(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
            ]);
        }
        for s in &report.infeasible {
            let mins = cable_minima(report, s)
                .iter()
                .map(|(c, m)| format!("T{c} = {m:.4}"))
                .collect::<Vec<_>>()
                .join(", ");
            rows.push(vec![
                label.to_string(),
                percent(s.f_start),
                percent(s.f_end),
                format!("{:.3}", s.t_start_s),
                format!("{:.3}", s.t_end_s),
                join_and(&s.cables.iter().map(|c| c.to_string()).collect::<Vec<_>>()),
                mins,
            ]);
        }
    }
    (columns, rows)
}

// ---------------------------------------------------------------------------
// Figures
// ---------------------------------------------------------------------------

/// Most points per line of the path plot (it draws a marker at each).
const PLOT_POINTS: usize = 150;

/// Quantile of `|value|` above which a heatmap's colours saturate, when the
/// largest `|value|` exceeds it by more than [`CLIP_RATIO`]: near the cable
/// plane `z = 0` the tensions grow without bound and would wash out the
/// rest of the plane. The CSV keeps the true values.
const CLIP_QUANTILE: f64 = 0.9;

/// See [`CLIP_QUANTILE`].
const CLIP_RATIO: f64 = 2.0;

/// Clamp `values` to `+-c`, `c` the [`CLIP_QUANTILE`] of `|value|`, when the
/// largest `|value|` exceeds `CLIP_RATIO c`; return `c` if it clipped. NaN
/// cells stay NaN.
fn clip_outliers(mut values: Vec<Vec<f64>>) -> (Vec<Vec<f64>>, Option<f64>) {
    let mut a: Vec<f64> = values
        .iter()
        .flatten()
        .filter(|v| v.is_finite())
        .map(|v| v.abs())
        .collect();
    if a.is_empty() {
        return (values, None);
    }
    a.sort_by(f64::total_cmp);
    let q = a[((a.len() - 1) as f64 * CLIP_QUANTILE).round() as usize];
    let max = a[a.len() - 1];
    if !(q > 0.0) || max <= CLIP_RATIO * q {
        return (values, None);
    }
    let c = q * 1.25;
    for v in values.iter_mut().flatten() {
        if v.is_finite() {
            *v = v.clamp(-c, c);
        }
    }
    (values, Some(c))
}

/// A number with 2 significant digits: `3.1`, `12`, `0.047`.
fn short_number(x: f64) -> String {
    let digits = (1 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

/// A heatmap to draw: a plane of the map, its field and overlays.
struct HeatJob {
    stem: String,
    title: String,
    axis: Axis,
    index: usize,
    field: Field,
    colorbar: String,
}

/// The path points inside `[t0, t1]`, with the located ends, as 3-D points.
fn stretch_points(model: &Model, report: &PathReport, s: &PathStretch) -> Vec<[f64; 3]> {
    let p = |t: f64| {
        let p = model.trajectory.eval(t).p;
        [p.x, p.y, p.z]
    };
    let mut pts = vec![p(s.t_start_s)];
    pts.extend(
        report
            .samples
            .iter()
            .filter(|x| x.t > s.t_start_s && x.t < s.t_end_s)
            .map(|x| x.p),
    );
    pts.push(p(s.t_end_s));
    pts
}

/// All infeasible stretches of `report` as one polyline broken by NaN.
fn stretches_polyline(model: &Model, report: &PathReport) -> Vec<[f64; 3]> {
    let mut out = Vec::new();
    for (k, s) in report.infeasible.iter().enumerate() {
        if k > 0 {
            out.push([f64::NAN; 3]);
        }
        out.extend(stretch_points(model, report, s));
    }
    out
}

/// Whether two reports have the same infeasible stretches (to 1e-6 of the
/// path), so that one overlay line shows both.
fn same_stretches(a: &PathReport, b: &PathReport) -> bool {
    a.infeasible.len() == b.infeasible.len()
        && a.infeasible.iter().zip(&b.infeasible).all(|(x, y)| {
            (x.f_start - y.f_start).abs() < 1e-6
                && (x.f_end - y.f_end).abs() < 1e-6
                && x.cables == y.cables
        })
}

fn cables_phrase(report: &PathReport) -> String {
    let mut cables: Vec<usize> = report
        .infeasible
        .iter()
        .flat_map(|s| s.cables.iter().copied())
        .collect();
    cables.sort_unstable();
    cables.dedup();
    let list = join_and(&cables.iter().map(|c| c.to_string()).collect::<Vec<_>>());
    if cables.len() == 1 {
        format!("cable {list} pushes")
    } else {
        format!("cables {list} push")
    }
}

/// The 3-D view `boundary_3d.svg/.png` of a workspace boundary (`points`,
/// with `triangles` for a hull mesh), with `geometry`'s anchors and box and
/// the path.
pub(crate) fn boundary_figure(
    dir: &Path,
    geometry: &cprrm::geometry::Geometry,
    points: Vec<[f64; 3]>,
    triangles: Vec<[usize; 3]>,
    label: String,
    path: Vec<[f64; 3]>,
    what: &str,
) -> Result<Figure> {
    let (lo, ext) = (geometry.lower(), geometry.extent());
    let hi = lo + ext;
    let view = figures::BoundaryView {
        points,
        triangles,
        label,
        anchors: geometry
            .hanging_points()
            .iter()
            .map(|a| [a.x, a.y, a.z])
            .collect(),
        box_m: Some(([lo.x, lo.y, lo.z], [hi.x, hi.y, hi.z])),
        path,
    };
    figures::boundary_3d(
        dir,
        "boundary_3d",
        &format!("Boundary of the {what} (isometric view)"),
        &view,
    )
}

fn write_figures(
    dir: &Path,
    model: &Model,
    w: &WorkspaceMap,
    stat: &PathReport,
    dynm: Option<&PathReport>,
) -> Result<Vec<Figure>> {
    let first = stat.samples[0].p;
    let last = stat.samples[stat.samples.len() - 1].p;
    let z_mid = 0.5 * (first[2] + last[2]);
    let half_s = w.geometry.lower().y + 0.5 * w.geometry.extent().y;

    let mut jobs = Vec::new();
    for (stem, what, z) in [
        ("min_tension_z_start", "start", first[2]),
        ("min_tension_z_mid", "mid", z_mid),
        ("min_tension_z_end", "end", last[2]),
    ] {
        let index = w.nearest(Axis::Z, z);
        jobs.push(HeatJob {
            stem: stem.into(),
            title: format!(
                "Minimum tension at rest, plane z = {:.3} m (path {what} height)",
                w.zs[index]
            ),
            axis: Axis::Z,
            index,
            field: Field::MinTension,
            colorbar: "minimum tension [N]".into(),
        });
    }
    for (stem, what, y) in [
        ("min_tension_y_mid", "y = s/2", half_s),
        ("min_tension_y_start", "the start's y", first[1]),
    ] {
        let index = w.nearest(Axis::Y, y);
        jobs.push(HeatJob {
            stem: stem.into(),
            title: format!(
                "Minimum tension at rest, plane y = {:.3} m ({what})",
                w.ys[index]
            ),
            axis: Axis::Y,
            index,
            field: Field::MinTension,
            colorbar: "minimum tension [N]".into(),
        });
    }
    let index = w.nearest(Axis::Z, first[2]);
    jobs.push(HeatJob {
        stem: "voltage_margin_z_start".into(),
        title: format!(
            "Hold-voltage margin, plane z = {:.3} m (path start height)",
            w.zs[index]
        ),
        axis: Axis::Z,
        index,
        field: Field::VoltageMargin,
        colorbar: format!("margin {} V - max |u| [V]", w.rated_voltage_v),
    });

    let path3: Vec<[f64; 3]> = stat.samples.iter().map(|s| s.p).collect();
    let stat_bad = stretches_polyline(model, stat);
    let dyn_bad = dynm.map(|d| stretches_polyline(model, d));

    let mut figs: Vec<Figure> = jobs
        .par_iter()
        .map(|job| {
            let slice = w.slice(job.axis, job.index, job.field);
            let values: Vec<Vec<f64>> = slice
                .values
                .iter()
                .map(|row| row.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
                .collect();
            let (values, clip) = clip_outliers(values);
            let colorbar = match clip {
                Some(c) => format!("{} (clipped at ±{})", job.colorbar, short_number(c)),
                None => job.colorbar.clone(),
            };
            let (iu, iv, xl, yl) = match job.axis {
                Axis::Z => (0, 1, "x [m]", "y [m]"),
                Axis::Y => (0, 2, "x [m]", "z [m]"),
                Axis::X => (1, 2, "y [m]", "z [m]"),
            };
            let project = |pts: &[[f64; 3]]| -> Vec<(f64, f64)> {
                pts.iter().map(|p| (p[iu], p[iv])).collect()
            };
            let mut overlay = vec![("path (projected)".to_string(), project(&path3))];
            let same = dynm.is_some_and(|d| same_stretches(stat, d));
            if !stat.infeasible.is_empty() {
                let when = if same {
                    "at rest and with accelerations"
                } else {
                    "at rest"
                };
                overlay.push((
                    format!("infeasible {when} ({})", cables_phrase(stat)),
                    project(&stat_bad),
                ));
            }
            if let (Some(d), Some(bad)) = (dynm, &dyn_bad) {
                if !d.infeasible.is_empty() && !same {
                    overlay.push((
                        format!("infeasible with accelerations ({})", cables_phrase(d)),
                        project(bad),
                    ));
                }
            }
            figures::heatmap(
                dir,
                &job.stem,
                &job.title,
                xl,
                yl,
                &slice.us,
                &slice.vs,
                &values,
                &colorbar,
                &overlay,
                HeatmapScale::Diverging,
            )
        })
        .collect::<Result<_>>()?;

    // At most about PLOT_POINTS markers per line, and always the last sample.
    let pct = |r: &PathReport| -> Vec<(f64, f64)> {
        let n = r.samples.len();
        let step = n.div_ceil(PLOT_POINTS).max(1);
        (0..n)
            .filter(|&j| j % step == 0 || j == n - 1)
            .map(|j| (100.0 * r.samples[j].f, r.samples[j].min_tension_n))
            .collect()
    };
    let mut series = vec![("at rest (static)".to_string(), pct(stat))];
    if let Some(d) = dynm {
        series.push(("with the reference accelerations".to_string(), pct(d)));
    }
    series.push((
        "zero (below: a cable pushes)".to_string(),
        vec![(0.0, 0.0), (100.0, 0.0)],
    ));
    figs.push(figures::line_plot(
        dir,
        "path_min_tension",
        "Minimum cable tension along the path",
        "path fraction [%]",
        "minimum tension [N]",
        &series,
    )?);
    Ok(figs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution_forms_and_errors_name_the_option() {
        assert_eq!(parse_resolution("41").unwrap(), GridSpec::uniform(41));
        assert_eq!(
            parse_resolution("5, 6,7").unwrap(),
            GridSpec {
                nx: 5,
                ny: 6,
                nz: 7
            }
        );
        let e = parse_resolution("1").unwrap_err().to_string();
        assert_eq!(e, "--resolution must be >= 2 per axis, got 1");
        let e = parse_resolution("4,1,4").unwrap_err().to_string();
        assert_eq!(e, "--resolution must be >= 2 per axis, got 1 for NY");
        for bad in ["", "a", "4,4", "4,4,4,4", "-3", "2.5"] {
            let e = parse_resolution(bad).unwrap_err().to_string();
            assert!(e.starts_with("--resolution expects"), "{bad}: {e}");
        }
        assert!(parse_resolution("128").is_ok());
        let e = parse_resolution("129").unwrap_err().to_string();
        assert!(e.contains("2146689") && e.contains("--resolution"), "{e}");
        let e = parse_resolution(&format!("{0},{0},2", usize::MAX))
            .unwrap_err()
            .to_string();
        assert!(e.contains("more than the limit"), "{e}");
    }

    #[test]
    fn percent_and_lists_read_as_words() {
        assert_eq!(percent(0.0), "0.0");
        assert_eq!(percent(0.16449), "16.45");
        assert_eq!(percent(1.0), "100.0");
        assert_eq!(
            join_and(&["1".into(), "2".into(), "3".into()]),
            "1, 2 and 3"
        );
    }
}
