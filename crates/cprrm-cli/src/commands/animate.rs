//! `cprrm animate`: the robot in motion, alone: `animation.html` (the
//! report's player: frame, numbered cables, carrier or platform, path and
//! reference, time slider, play/pause, top/side/front/3-D views) and
//! `animation.gif` for slides. The motion is simulated from the scenario,
//! or read from an existing run's `trace.csv` (`--run DIR`), by column
//! name.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use cprrm_plot::animate::{Animation, Motion, Robot, View};
use cprrm_scenario::Scenario;

use crate::output::{atomic_write, ensure_dir, OutDirLock};

const LONG_ABOUT: &str = "\
The robot in motion: writes animation.html (self-contained: the frame and its
anchors, the cables numbered, the carrier or the 6-DOF platform in its
orientation, the reference path and the path so far, a time slider,
play/pause and a top, side, front or 3-D orbit view) and animation.gif (for
slides) into --out.

The robot comes from the scenario (--scenario or --preset, with --set); the
motion is simulated from it, or read from the trace.csv of an earlier run
(--run DIR, the directory `cprrm simulate --out DIR` wrote; give the same
scenario). report.html of `cprrm simulate` holds the same player.

Examples:
    cprrm animate --preset camera4 --out cam4-anim
    cprrm animate --preset ipanema1 --view side --frames 80 --out ipanema-anim
    cprrm simulate --out run && cprrm animate --run run --out run";

/// Options of `cprrm animate`.
#[derive(Args, Debug, Clone)]
#[command(long_about = LONG_ABOUT)]
pub struct AnimateArgs {
    /// Scenario TOML file [default: the embedded paper case study].
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    pub scenario: Option<PathBuf>,
    /// A built-in scenario (help: the preset table).
    #[arg(long, value_name = "NAME", help = crate::commands::scenario::preset_help())]
    pub preset: Option<String>,
    /// Override any scenario key, e.g. `--set simulation.duration_s=2`.
    /// Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Animate this run's `trace.csv` instead of simulating.
    #[arg(long, value_name = "DIR")]
    pub run: Option<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out/animate")]
    pub out: PathBuf,
    /// Projection of the GIF: `orbit` (3-D), `top` (x-y), `side` (x-z) or
    /// `front` (y-z). The HTML page offers all four.
    #[arg(long, value_name = "VIEW", default_value = "orbit")]
    pub view: String,
    /// Frames of the GIF, evenly over the run.
    #[arg(long, value_name = "N", default_value_t = 60)]
    pub frames: usize,
    /// GIF size `WIDTHxHEIGHT` in pixels.
    #[arg(long, value_name = "WxH", default_value = "640x480")]
    pub size: String,
    /// Playback speed of the GIF (2 = twice real time).
    #[arg(long, value_name = "X", default_value_t = 1.0)]
    pub speed: f64,
    /// Write animation.html only.
    #[arg(long)]
    pub no_gif: bool,
    /// Do not print what was written.
    #[arg(long, short)]
    pub quiet: bool,
}

fn parse_size(s: &str) -> Result<(u32, u32)> {
    let bad = || anyhow::anyhow!("--size must be WIDTHxHEIGHT in pixels, e.g. 640x480, got `{s}`");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    Ok((
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    ))
}

fn load(args: &AnimateArgs) -> Result<Scenario> {
    let mut sc = match &args.scenario {
        Some(path) => Scenario::from_file(path)?,
        None => Scenario::preset(args.preset.as_deref().unwrap_or("paper"))?.0,
    };
    for kv in &args.set {
        let (k, v) = kv
            .split_once('=')
            .with_context(|| format!("--set expects KEY=VALUE, got `{kv}`"))?;
        sc.set(k.trim(), v)?;
    }
    Ok(sc)
}

/// The motion of the scenario's run (simulated here), and the error that
/// stopped it early, if one did (the motion up to then is kept).
fn simulate(sc: &Scenario) -> Result<(Motion, Option<String>)> {
    // The one closed loop for every robot.
    let out = cprrm::sim::run(&sc.build()?);
    if out.trace.samples.is_empty() {
        bail!(
            "the run recorded no sample: {}",
            out.error.map(|e| e.to_string()).unwrap_or_default()
        );
    }
    Ok((
        Motion::from_trace(&out.trace)?,
        out.error.map(|e| e.to_string()),
    ))
}

/// Run `cprrm animate`.
///
/// # Errors
/// A bad option or scenario (one line naming it), a run directory without
/// a readable trace, a trace whose cables are not the scenario's, or an
/// unwritable output.
pub fn run(args: &AnimateArgs) -> Result<()> {
    let view = View::parse(&args.view)?;
    let size = parse_size(&args.size)?;
    if args.frames < 2 {
        bail!("--frames must be >= 2, got {}", args.frames);
    }
    if !(args.speed.is_finite() && args.speed > 0.0) {
        bail!("--speed must be > 0, got {}", args.speed);
    }
    let sc = load(args)?;
    let robot = Robot::of_scenario(&sc)?;
    let (motion, stopped) = match &args.run {
        Some(dir) => {
            let path = dir.join("trace.csv");
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("--run: cannot read {}", path.display()))?;
            let n_trace = text.lines().next().map_or(0, |h| {
                h.split(',')
                    .filter(|c| c.starts_with('T') && c[1..].parse::<usize>().is_ok())
                    .count()
            });
            if n_trace != robot.cables.len() {
                bail!(
                    "--run: {} has {n_trace} cables (columns T1..), the scenario {}; give the run's own --scenario or --preset",
                    path.display(),
                    robot.cables.len()
                );
            }
            let m = Motion::from_trace_csv(&text)
                .with_context(|| format!("--run: {}", path.display()))?;
            (m, None)
        }
        None => simulate(&sc)?,
    };
    let anim = Animation::new(robot, motion)?;
    ensure_dir(&args.out)?;
    let lock = OutDirLock::acquire(&args.out)?;
    let html_path = args.out.join("animation.html");
    atomic_write(
        &html_path,
        anim.standalone_html(&format!("cprrm: {} in motion", sc.name))
            .as_bytes(),
    )?;
    let mut wrote = vec![html_path.display().to_string()];
    if !args.no_gif {
        let gif_path = args.out.join("animation.gif");
        atomic_write(&gif_path, &anim.gif(view, args.frames, size, args.speed)?)?;
        wrote.push(gif_path.display().to_string());
    }
    drop(lock);
    if !args.quiet {
        let (t0, t1) = anim.time_span();
        let mut text = format!(
            "{}: {} cables, t = {t0:.3} to {t1:.3} s\n",
            sc.name,
            anim.robot.cables.len()
        );
        if let Some(e) = &stopped {
            text.push_str(&format!("the run stopped early: {e}\n"));
        }
        text.push_str(&format!("wrote {}\n", wrote.join(", ")));
        crate::output::emit(&text)?;
    }
    Ok(())
}
