//! `cprrm pose`: the statics of one pose, for scripts and cross-checks.
//!
//! The numbers come from [`cprrm::statics`]; this module adds the command
//! line, the JSON and the table.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use cprrm::platform::Pose;
use cprrm::statics::{self, PoseStatics};
use cprrm::tension::{Method, TensionLimits};
use cprrm_scenario::{PatternKind, Scenario};
use nalgebra::Vector3;
use serde_json::json;

const LONG_ABOUT: &str = "\
The statics of one pose: free cable lengths, structure matrix, tension
distribution and winch angles.

For a 6-DOF platform (robot.pattern = \"3R3T\", e.g. --preset ipanema1) the pose
is --position and --orientation (a, b, c) with R = Rx(a) Ry(b) Rz(c); for a
point mass (3T) the position only. The structure matrix AT = -A has one row
per cable, [u_i, R b_i x u_i] with u_i the unit vector from the platform to
the anchor (Pott, WireX); the tensions T balance the external wrench w,
AT^T T + w = 0, distributed by --method within --tension-limits.

JSON keys (--json; SI units): lengths_m, structure_matrix (n rows of k),
tensions_n, feasible, margin_n (to the nearest limit; negative outside),
residual (|AT^T T + w|_inf), winch_angles_rad (null when a drum cannot
reach the pose, with ik_error), and k, position_m, orientation_rad, wrench,
method, conditioning (smallest/largest singular value), tension_limits_n,
scenario.

Examples:
    cprrm pose --preset ipanema1 --position 0,0,1 --wrench 0,0,0,0,0,0 --tension-limits 1,10 --method closed-form
    cprrm pose --preset ipanema1 --position 0.3,0,1.2 --orientation 0.1,0,0 --json
    cprrm pose --preset camera4 --position 0.3,0.25,-0.25";

/// Options of `cprrm pose`.
#[derive(Args, Debug, Clone)]
#[command(long_about = LONG_ABOUT)]
pub struct PoseArgs {
    /// Scenario TOML file [default: the embedded paper case study].
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    pub scenario: Option<PathBuf>,
    /// A built-in scenario (help: the preset table).
    #[arg(long, value_name = "NAME", help = crate::commands::scenario::preset_help())]
    pub preset: Option<String>,
    /// Position `X,Y,Z` of the platform's reference point, in m.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub position: String,
    /// Orientation `A,B,C` in rad, R = Rx(A) Ry(B) Rz(C) (3R3T only)
    /// [default: 0,0,0].
    #[arg(long, value_name = "A,B,C", allow_hyphen_values = true)]
    pub orientation: Option<String>,
    /// The total external wrench on the platform: `FX,FY,FZ,MX,MY,MZ` (N, N m)
    /// about the reference point for 3R3T, `FX,FY,FZ` (N) for 3T [default:
    /// the gravity wrench of the platform's mass].
    #[arg(long, value_name = "FX,FY,FZ[,MX,MY,MZ]", allow_hyphen_values = true)]
    pub wrench: Option<String>,
    /// Tension limits `LO,HI` of every cable, in N [default: the scenario's].
    #[arg(long, value_name = "LO,HI")]
    pub tension_limits: Option<String>,
    /// `unique`, `closed-form`, `improved-closed-form` or `optimal`
    /// [default: `unique` for n = k cables, `optimal` otherwise].
    #[arg(long, value_name = "METHOD")]
    pub method: Option<String>,
    /// Override a scenario key (`--set platform.mass_kg=20`). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Parse `N` comma-separated finite numbers of option `name`.
fn parse_list(name: &str, what: &str, s: &str, n: usize) -> Result<Vec<f64>> {
    let values: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| anyhow!("{name} expects {what}, got `{s}`"))?;
    if values.len() != n {
        bail!(
            "{name} expects {what} ({n} numbers), got {} in `{s}`",
            values.len()
        );
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        bail!(
            "{name} must be finite, got {} in component {}",
            values[i],
            i + 1
        );
    }
    Ok(values)
}

fn load(args: &PoseArgs) -> Result<Scenario> {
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

fn limits_of(args: &PoseArgs, default: &[(f64, f64)]) -> Result<TensionLimits> {
    let lim: Vec<(f64, f64)> = match &args.tension_limits {
        Some(text) => {
            let v = parse_list("--tension-limits", "LO,HI [N]", text, 2)?;
            vec![(v[0], v[1]); default.len()]
        }
        None => default.to_vec(),
    };
    TensionLimits::new(
        lim.iter().map(|l| l.0).collect::<Vec<_>>().into(),
        lim.iter().map(|l| l.1).collect::<Vec<_>>().into(),
    )
    .map_err(|e| anyhow!("--tension-limits: {e}"))
}

fn method_of(args: &PoseArgs, n: usize, k: usize) -> Result<Method> {
    let method = match &args.method {
        Some(name) => Method::parse(name).map_err(|e| anyhow!("--method: {e}"))?,
        None if n == k => Method::Unique,
        None => Method::parse("optimal")?,
    };
    if method == Method::Unique && n != k {
        bail!("--method unique needs n = k: the robot has {n} cables and {k} degrees of freedom");
    }
    Ok(method)
}

/// A statics error prefixed with the option it comes from: `--wrench` or
/// `--tension-limits` for a value too large to compute with, `--position`
/// otherwise.
fn flag_error(e: statics::StaticsError) -> anyhow::Error {
    use cprrm::tension::TensionError;
    let flag = match &e {
        statics::StaticsError::Tension(TensionError::TooLarge { what, .. }) => {
            if what.starts_with("wrench") {
                "--wrench"
            } else {
                "--tension-limits"
            }
        }
        _ => "--position",
    };
    anyhow!("{flag}: {e}")
}

/// The statics of the pose of `args`, with the scenario's name.
///
/// # Errors
/// A bad option (the message names it), a scenario that does not load or
/// build, or a failed distribution.
pub fn compute(args: &PoseArgs) -> Result<(PoseStatics, TensionLimits, String)> {
    let sc = load(args)?;
    let p = parse_list("--position", "X,Y,Z [m]", &args.position, 3)?;
    let p = Vector3::new(p[0], p[1], p[2]);
    let k = if sc.robot.pattern == PatternKind::R3T3 {
        6
    } else {
        3
    };
    let wrench = args
        .wrench
        .as_deref()
        .map(|w| {
            let what = if k == 6 {
                "FX,FY,FZ,MX,MY,MZ [N, N m]"
            } else {
                "FX,FY,FZ [N] (a point mass takes no moment)"
            };
            parse_list("--wrench", what, w, k)
        })
        .transpose()?;
    let n = sc.n_cables();
    let method = method_of(args, n, k)?;
    let statics = if k == 6 {
        let robot = sc.platform_robot()?;
        let angles = match &args.orientation {
            Some(o) => {
                let v = parse_list("--orientation", "A,B,C [rad]", o, 3)?;
                [v[0], v[1], v[2]]
            }
            None => [0.0; 3],
        };
        let pose = Pose::from_angles(p, angles).map_err(|e| anyhow!("--orientation: {e}"))?;
        let lim: Vec<(f64, f64)> = (0..n)
            .map(|i| (robot.limits.lo()[i], robot.limits.hi()[i]))
            .collect();
        let limits = limits_of(args, &lim)?;
        let s = statics::platform_statics(&robot, &pose, wrench.as_deref(), &limits, &method)
            .map_err(flag_error)?;
        (s, limits)
    } else {
        if args.orientation.is_some() {
            bail!("--orientation needs a 6-DOF scenario (robot.pattern = \"3R3T\"); this one is a 3T point mass");
        }
        let model = sc.build()?;
        let limits = limits_of(args, &sc.tension_limits()?)?;
        let s = statics::point_statics(&model, &p, wrench.as_deref(), &limits, &method)
            .map_err(flag_error)?;
        (s, limits)
    };
    Ok((statics.0, statics.1, sc.name))
}

/// The JSON object of `cprrm pose --json`.
pub fn json_value(s: &PoseStatics, limits: &TensionLimits, name: &str) -> serde_json::Value {
    let mut v = serde_json::to_value(s).expect("statics serialize");
    let lim: Vec<[f64; 2]> = (0..limits.len())
        .map(|i| [limits.lo()[i], limits.hi()[i]])
        .collect();
    v["tension_limits_n"] = json!(lim);
    v["scenario"] = json!(name);
    v
}

/// The readable table of `cprrm pose`.
pub fn table(s: &PoseStatics, limits: &TensionLimits, name: &str) -> String {
    let mut out = String::new();
    let p = s.position_m;
    let _ = write!(
        out,
        "{name}: {} cables, k = {}; position ({}, {}, {}) m",
        s.lengths_m.len(),
        s.k,
        p[0],
        p[1],
        p[2]
    );
    if let Some(o) = s.orientation_rad {
        let _ = write!(
            out,
            ", orientation (a, b, c) = ({}, {}, {}) rad",
            o[0], o[1], o[2]
        );
    }
    out.push('\n');
    let w: Vec<String> = s.wrench.iter().map(|v| format!("{v}")).collect();
    let _ = writeln!(
        out,
        "external wrench w = ({}) {}; method {}",
        w.join(", "),
        if s.k == 6 { "N, N m" } else { "N" },
        s.method
    );
    let cols = if s.k == 6 {
        "     u_x      u_y      u_z   m_x [m]  m_y [m]  m_z [m]"
    } else {
        "     u_x      u_y      u_z"
    };
    let _ = writeln!(
        out,
        "cable  length [m] {cols}  tension [N]  limits [N]    winch angle [rad]"
    );
    for i in 0..s.lengths_m.len() {
        let _ = write!(out, "{:>5}  {:>10.6} ", i + 1, s.lengths_m[i]);
        for v in &s.structure_matrix[i] {
            let _ = write!(out, " {v:>8.5}");
        }
        let angle = s
            .winch_angles_rad
            .as_ref()
            .map_or("-".to_string(), |t| format!("{:.6}", t[i]));
        let _ = writeln!(
            out,
            "  {:>11.6}  {:>5} .. {:<5} {angle:>12}",
            s.tensions_n[i],
            limits.lo()[i],
            limits.hi()[i]
        );
    }
    let _ = writeln!(
        out,
        "feasible: {} (margin {:.6} N); residual |AT^T T + w| = {:.3e}; conditioning of A {:.4e}",
        if s.feasible { "yes" } else { "no" },
        s.margin_n,
        s.residual,
        s.conditioning
    );
    if let Some(e) = &s.ik_error {
        let _ = writeln!(out, "winch angles: {e}");
    }
    out
}

/// Run `cprrm pose`.
///
/// # Errors
/// As [`compute`], or when stdout cannot be written.
pub fn run(args: &PoseArgs) -> Result<()> {
    let (s, limits, name) = compute(args)?;
    let text = if args.json {
        serde_json::to_string_pretty(&json_value(&s, &limits, &name))? + "\n"
    } else {
        table(&s, &limits, &name)
    };
    crate::output::emit(&text)?;
    Ok(())
}
