//! Figures: the paper's time plots (figures 3-16, plus tensions, currents and
//! a sketch of the robot), generic line plots and heatmaps.
//!
//! Every figure is written twice, as SVG and as PNG, through
//! [`crate::output`]'s atomic writes. A figure is first described as data
//! (panels of lines, shaded bands and horizontal rules), then one generic
//! renderer draws that description on either backend, so the two files always
//! show the same picture.
//!
//! Conventions: winch (cable) `i` has the same colour in every figure; a
//! reference is dashed, a real signal solid; with several runs the reference
//! (taken from the first run) is dashed black and each run has its own colour.
//! Stacked panels share the time axis. Lines are decimated to at most
//! [`MAX_POINTS`] points per series, keeping each bucket's extremes, and NaN
//! samples break a line instead of being drawn.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Once, OnceLock};

use anyhow::{anyhow, bail, Context, Result};
use cprrm::sim::{Sample, Trace};
use cprrm::winch::Region;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle};
use rayon::prelude::*;

use crate::output::{atomic_write, ensure_dir};

mod boundary;
pub use boundary::{boundary_3d, BoundaryView, MAX_BOUNDARY_POINTS};

/// Largest number of points drawn per line series; longer series are
/// decimated to the minimum and maximum of each bucket.
pub const MAX_POINTS: usize = 1200;

/// Font family name under which the bundled DejaVu Sans is registered.
const FONT: &str = "sans-serif";
static FONT_REGULAR: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static FONT_BOLD: &[u8] = include_bytes!("../assets/DejaVuSans-Bold.ttf");

/// Size of a one-panel figure \[px\].
const SIZE_SINGLE: (u32, u32) = (1100, 620);
/// Size of a figure of three stacked panels \[px\].
const SIZE_STACKED: (u32, u32) = (1100, 900);
/// Size of the robot sketch \[px\].
const SIZE_ROBOT: (u32, u32) = (1250, 640);
/// Size of a heatmap \[px\].
const SIZE_HEATMAP: (u32, u32) = (1100, 720);

/// Colours of winch (cable) 1, 2, 3, ...: blue, orange, green, then
/// purple, brown, pink, grey, olive (cycled beyond eight cables).
const WINCH_COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
];

/// Colour of winch (cable) `w` (0-based).
fn winch_color(w: usize) -> RGBColor {
    WINCH_COLORS[w % WINCH_COLORS.len()]
}

/// Colours of compared runs and generic series.
const RUN_COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Shading of intervals of negative tension.
const NEGATIVE_COLOR: RGBColor = RGBColor(214, 39, 40);
/// Near-black of every reference line, dashed and drawn on top of the real
/// signals, so that it contrasts with every winch and run colour.
const REFERENCE_COLOR: RGBColor = RGBColor(20, 20, 20);
/// Colour of a single run's real path in the robot sketch (no cable's).
const SINGLE_PATH_COLOR: RGBColor = RGBColor(0, 150, 150);
/// Opacity of shaded bands.
const BAND_ALPHA: f64 = 0.18;
/// Grey of heatmap cells without a value.
const MISSING_COLOR: RGBColor = RGBColor(185, 185, 185);

/// One run to plot: a label for the legend and its recorded trace.
#[derive(Debug, Clone, Copy)]
pub struct Run<'a> {
    /// Label of the run in legends (e.g. the scenario name).
    pub label: &'a str,
    /// The recorded trace.
    pub trace: &'a Trace,
}

/// A written figure: its SVG and PNG files, and the PNG's bytes as written
/// (so that a report embeds the picture of this run, never a file another
/// run may have replaced since).
#[derive(Clone, PartialEq, Eq)]
pub struct Figure {
    /// Figure number (the paper's numbering for figures 3-16; `None` for
    /// sweep plots and maps).
    pub number: Option<u32>,
    /// File stem, e.g. `fig03_speed`.
    pub stem: String,
    /// Title, without the number.
    pub title: String,
    /// Path of the SVG file.
    pub svg: PathBuf,
    /// Path of the PNG file.
    pub png: PathBuf,
    /// The PNG image written to [`Figure::png`].
    png_data: Arc<[u8]>,
}

impl std::fmt::Debug for Figure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Figure")
            .field("number", &self.number)
            .field("stem", &self.stem)
            .field("title", &self.title)
            .field("svg", &self.svg)
            .field("png", &self.png)
            .field("png_bytes", &self.png_data.len())
            .finish()
    }
}

impl Figure {
    /// The PNG image as it was written to [`Figure::png`] (from memory).
    pub fn png_bytes(&self) -> &[u8] {
        &self.png_data
    }

    /// Caption: `Figure 3. Title`, or the bare title without a number.
    pub fn caption(&self) -> String {
        match self.number {
            Some(n) => format!("Figure {n}. {}", self.title),
            None => self.title.clone(),
        }
    }
}

/// What the robot sketch and the figures need to know about the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSketch {
    /// Workspace box `[d, s, v]` \[m\] (x, y, z extents; origin at an upper
    /// corner, z up, so the box spans `z` in `[-v, 0]`).
    pub box_m: [f64; 3],
    /// Hanging points (guide pulleys) \[m\].
    pub anchors: Vec<[f64; 3]>,
    /// The cables, in order (cable `i` is index `i - 1`): each drawn from
    /// its anchor to the carrier, and on to its ring end for a ring route.
    pub cables: Vec<SketchCable>,
    /// Rated motor voltage \[V\] (paper: 12), drawn as `+-` rules in figure 4.
    pub rated_voltage_v: f64,
    /// Whether the cables are elastic (unilateral): the tension figure then
    /// shades the slack intervals (`T <= 0`) of each cable; for rigid
    /// cables, the intervals of negative tension.
    pub elastic: bool,
}

/// One cable of a [`RobotSketch`]: its route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SketchCable {
    /// Frame anchor (guide pulley) where the cable leaves the frame \[m\].
    pub anchor_m: [f64; 3],
    /// For a ring route (cable 1 of the paper's CPRRM): the second anchor
    /// where the cable ends after the ring on the carrier \[m\].
    pub ring_end_m: Option<[f64; 3]>,
    /// Attachment on the carrier, as an offset from the carrier point \[m\].
    pub attachment_m: [f64; 3],
}

impl RobotSketch {
    /// The sketch of `model`'s robot: its box, hanging points, cable routes,
    /// rated voltage and cable model.
    pub fn of(model: &cprrm::sim::Model) -> Self {
        let g = &model.dynamics.kin.geometry;
        let ext = g.extent();
        Self {
            box_m: [ext.x, ext.y, ext.z],
            anchors: g.hanging_points().iter().map(|a| [a.x, a.y, a.z]).collect(),
            cables: g
                .routes()
                .iter()
                .map(|r| SketchCable {
                    anchor_m: [r.anchor_m.x, r.anchor_m.y, r.anchor_m.z],
                    ring_end_m: r.ring_end_m.map(|e| [e.x, e.y, e.z]),
                    attachment_m: [r.attachment_m.x, r.attachment_m.y, r.attachment_m.z],
                })
                .collect(),
            rated_voltage_v: model.rated_voltage_v,
            elastic: matches!(model.cable, cprrm::dynamics::CableModel::Elastic(_)),
        }
    }
}

/// Colour scale of a [`heatmap`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HeatmapScale {
    /// Viridis from the smallest to the largest value.
    #[default]
    Sequential,
    /// Blue (negative) - white (zero) - red (positive), symmetric about zero;
    /// for signed quantities such as the minimum tension.
    Diverging,
}

// ---------------------------------------------------------------------------
// Figure descriptions
// ---------------------------------------------------------------------------

/// A polyline (possibly broken at NaN samples).
#[derive(Debug, Clone)]
struct Line {
    label: String,
    color: RGBColor,
    dashed: bool,
    width: u32,
    markers: bool,
    segments: Vec<Vec<(f64, f64)>>,
}

/// Shaded x intervals spanning the panel's height.
#[derive(Debug, Clone)]
struct Band {
    label: String,
    color: RGBColor,
    intervals: Vec<(f64, f64)>,
}

/// A horizontal rule.
#[derive(Debug, Clone)]
struct Rule {
    label: Option<String>,
    y: f64,
    color: RGBColor,
    dashed: bool,
}

/// One chart of a [`PanelChart`].
#[derive(Debug, Clone, Default)]
struct Panel {
    y_label: String,
    lines: Vec<Line>,
    bands: Vec<Band>,
    rules: Vec<Rule>,
    /// Vertical marks (e.g. the paper's design point of a sweep).
    marks: Vec<DesignMark>,
}

/// A mark at the design point of a sweep: the base scenario's value of the
/// swept key(s), drawn as a dashed vertical line in a line plot and as a
/// ringed cross in a heatmap, and named in the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignMark {
    /// Legend label, e.g. `paper design point (controller.kp = 75.5)`.
    pub label: String,
    /// x of the mark (the first axis's value).
    pub x: f64,
    /// y of the mark in a heatmap (the second axis's value); unused in a
    /// line plot.
    pub y: Option<f64>,
}

/// Colour of a [`DesignMark`].
const MARK_COLOR: RGBColor = RGBColor(214, 39, 40);

/// Panels stacked vertically, sharing the x axis.
#[derive(Debug, Clone)]
struct PanelChart {
    x_label: String,
    x_range: (f64, f64),
    panels: Vec<Panel>,
}

/// A picture of the robot: top and side views.
#[derive(Debug, Clone)]
struct RobotChart {
    box_m: [f64; 3],
    anchors: Vec<[f64; 3]>,
    cables: Vec<SketchCable>,
    reference: Vec<[f64; 3]>,
    real: Vec<(String, RGBColor, Vec<[f64; 3]>)>,
    start: [f64; 3],
    /// The reached end (the first run's last position).
    end: [f64; 3],
    /// The target: the reference's last position.
    target: [f64; 3],
}

/// A colour map over a grid.
#[derive(Debug, Clone)]
struct HeatChart {
    x_label: String,
    y_label: String,
    xs: Vec<f64>,
    ys: Vec<f64>,
    values: Vec<Vec<f64>>,
    colorbar_label: String,
    overlay: Vec<(String, Vec<(f64, f64)>)>,
    scale: HeatmapScale,
    mark: Option<DesignMark>,
}

#[derive(Debug, Clone)]
enum Chart {
    Panels(PanelChart),
    Robot(RobotChart),
    Heat(HeatChart),
    Boundary(Box<boundary::BoundaryChart>),
}

/// A figure to be written.
#[derive(Debug, Clone)]
struct Job {
    number: Option<u32>,
    stem: String,
    title: String,
    chart: Chart,
}

impl Job {
    fn size(&self) -> (u32, u32) {
        match &self.chart {
            Chart::Panels(c) if c.panels.len() > 1 => SIZE_STACKED,
            Chart::Panels(_) => SIZE_SINGLE,
            Chart::Robot(_) => SIZE_ROBOT,
            Chart::Heat(_) => SIZE_HEATMAP,
            Chart::Boundary(_) => boundary::SIZE_BOUNDARY,
        }
    }

    fn heading(&self) -> String {
        match self.number {
            Some(n) => format!("Figure {n}. {}", self.title),
            None => self.title.clone(),
        }
    }
}

// ---------------------------------------------------------------------------
// Public entry points
// ---------------------------------------------------------------------------

/// Write figures 3-19 of one or several runs into `dir` (created if needed),
/// each as `<stem>.svg` and `<stem>.png`. With one run, reference and real
/// signals are drawn; with several, the first run's reference once and every
/// run's real signal, labelled.
///
/// # Errors
/// If `runs` is empty, a trace is empty, or a file cannot be written.
pub fn write_run_figures(dir: &Path, runs: &[Run], sketch: &RobotSketch) -> Result<Vec<Figure>> {
    let jobs = run_jobs(runs, sketch)?;
    ensure_dir(dir)?;
    register_fonts();
    jobs.par_iter().map(|job| write_job(dir, job)).collect()
}

/// Image format of a figure rendered to bytes ([`render_run_figures`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Format {
    /// SVG text (UTF-8), as written to `<stem>.svg`.
    #[default]
    Svg,
    /// PNG image, the same picture as `<stem>.png`.
    Png,
}

impl Format {
    /// The format of a name: `svg` or `png` (any case).
    ///
    /// # Errors
    /// For any other name.
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "svg" => Ok(Self::Svg),
            "png" => Ok(Self::Png),
            other => bail!("unknown figure format `{other}`: use \"svg\" or \"png\""),
        }
    }

    /// The file extension, `svg` or `png`.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Svg => "svg",
            Self::Png => "png",
        }
    }
}

/// Render figures 3-19 of one or several runs (as [`write_run_figures`]
/// draws them) to bytes in `format`, without touching the file system:
/// `(stem, bytes)` pairs in figure order, e.g. `("fig03_speed", <svg>)`.
///
/// # Errors
/// If `runs` is empty, a trace is empty, or drawing fails.
pub fn render_run_figures(
    runs: &[Run],
    sketch: &RobotSketch,
    format: Format,
) -> Result<Vec<(String, Vec<u8>)>> {
    let jobs = run_jobs(runs, sketch)?;
    register_fonts();
    jobs.par_iter()
        .map(|job| {
            let bytes = match format {
                Format::Svg => render_svg(job)?.into_bytes(),
                Format::Png => render_png(job)?,
            };
            Ok((job.stem.clone(), bytes))
        })
        .collect()
}

/// Write a line plot (lines with point markers, one colour per series) as
/// `<stem>.svg` and `<stem>.png` in `dir`. NaN points are skipped.
///
/// # Errors
/// If there is no finite point to draw, or a file cannot be written.
pub fn line_plot(
    dir: &Path,
    stem: &str,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<Figure> {
    line_plot_with_mark(dir, stem, title, x_label, y_label, series, None)
}

/// [`line_plot`] with an optional [`DesignMark`] (a dashed vertical line at
/// `mark.x`, within the x range shown).
///
/// # Errors
/// If there is no finite point to draw, or a file cannot be written.
pub fn line_plot_with_mark(
    dir: &Path,
    stem: &str,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    mark: Option<&DesignMark>,
) -> Result<Figure> {
    let mut lines = Vec::with_capacity(series.len());
    let (mut x_lo, mut x_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (k, (label, points)) in series.iter().enumerate() {
        let segments = finite_segments(points.iter().copied());
        for &(x, _) in segments.iter().flatten() {
            x_lo = x_lo.min(x);
            x_hi = x_hi.max(x);
        }
        lines.push(Line {
            label: label.clone(),
            color: RUN_COLORS[k % RUN_COLORS.len()],
            dashed: false,
            width: 2,
            markers: true,
            segments: segments.into_iter().map(decimate).collect(),
        });
    }
    if !x_lo.is_finite() {
        bail!("line plot {stem}: no finite point to draw");
    }
    let marks: Vec<DesignMark> = mark
        .filter(|m| m.x.is_finite())
        .cloned()
        .into_iter()
        .collect();
    for m in &marks {
        x_lo = x_lo.min(m.x);
        x_hi = x_hi.max(m.x);
    }
    let chart = PanelChart {
        x_label: x_label.to_string(),
        x_range: padded_range(x_lo, x_hi, 0.03),
        panels: vec![Panel {
            y_label: y_label.to_string(),
            lines,
            marks,
            ..Panel::default()
        }],
    };
    let job = Job {
        number: None,
        stem: stem.to_string(),
        title: title.to_string(),
        chart: Chart::Panels(chart),
    };
    ensure_dir(dir)?;
    register_fonts();
    write_job(dir, &job)
}

/// Write a heatmap of `values[iy][ix]` over the grid `xs` x `ys` (cell
/// centres, strictly increasing) with a colour bar, as `<stem>.svg` and
/// `<stem>.png` in `dir`. NaN cells (missing or failed) are drawn grey.
/// `overlay` polylines (e.g. the path) are drawn on top and named in the
/// legend.
///
/// # Errors
/// If the grid is empty or not strictly increasing, `values` does not match
/// it, or a file cannot be written.
// The positional form mirrors the other plot helpers and the command's call
// sites; a parameter struct would only rename the same eleven arguments.
#[allow(clippy::too_many_arguments)]
pub fn heatmap(
    dir: &Path,
    stem: &str,
    title: &str,
    x_label: &str,
    y_label: &str,
    xs: &[f64],
    ys: &[f64],
    values: &[Vec<f64>],
    colorbar_label: &str,
    overlay: &[(String, Vec<(f64, f64)>)],
    scale: HeatmapScale,
) -> Result<Figure> {
    heatmap_with_mark(
        dir,
        stem,
        title,
        x_label,
        y_label,
        xs,
        ys,
        values,
        colorbar_label,
        overlay,
        scale,
        None,
    )
}

/// [`heatmap`] with an optional [`DesignMark`] at `(mark.x, mark.y)` (drawn
/// if both are finite and inside the grid).
///
/// # Errors
/// As [`heatmap`].
#[allow(clippy::too_many_arguments)]
pub fn heatmap_with_mark(
    dir: &Path,
    stem: &str,
    title: &str,
    x_label: &str,
    y_label: &str,
    xs: &[f64],
    ys: &[f64],
    values: &[Vec<f64>],
    colorbar_label: &str,
    overlay: &[(String, Vec<(f64, f64)>)],
    scale: HeatmapScale,
    mark: Option<&DesignMark>,
) -> Result<Figure> {
    check_axis(stem, "xs", xs)?;
    check_axis(stem, "ys", ys)?;
    if values.len() != ys.len() {
        bail!(
            "heatmap {stem}: {} value rows for {} ys",
            values.len(),
            ys.len()
        );
    }
    if let Some((iy, row)) = values.iter().enumerate().find(|(_, r)| r.len() != xs.len()) {
        bail!(
            "heatmap {stem}: row {iy} has {} values for {} xs",
            row.len(),
            xs.len()
        );
    }
    let job = Job {
        number: None,
        stem: stem.to_string(),
        title: title.to_string(),
        chart: Chart::Heat(HeatChart {
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            xs: xs.to_vec(),
            ys: ys.to_vec(),
            values: values.to_vec(),
            colorbar_label: colorbar_label.to_string(),
            overlay: overlay.to_vec(),
            scale,
            mark: mark
                .filter(|m| m.x.is_finite() && m.y.is_some_and(f64::is_finite))
                .cloned(),
        }),
    };
    ensure_dir(dir)?;
    register_fonts();
    write_job(dir, &job)
}

/// The unit of a scenario key from its suffix, as the TOML keys carry
/// them (`v_max_m_per_s` gives `m/s`, `rated_voltage_v` gives `V`,
/// `drum_inertia_kg_m2` gives `kg m²`, `viscous_friction_nm_s_per_rad`
/// gives `N m s/rad`); `None` for a key without one (`controller.kp`).
pub fn key_unit(key: &str) -> Option<String> {
    let last = key.rsplit('.').next().unwrap_or(key);
    let last = last.split('[').next().unwrap_or(last);
    // The PID gains carry no suffix; their units are the scenario's.
    if key.starts_with("controller.") {
        match last {
            "kp" => return Some("V/rad".into()),
            "ki" => return Some("V/(rad s)".into()),
            "kd" => return Some("V s/rad".into()),
            _ => {}
        }
    }
    let unit = |t: &str| -> Option<&'static str> {
        Some(match t {
            "m" => "m",
            "s" => "s",
            "v" => "V",
            "n" => "N",
            "a" => "A",
            "kg" => "kg",
            "rad" => "rad",
            "ohm" => "Ω",
            "nm" => "N m",
            "mib" => "MiB",
            "m2" => "m²",
            "s2" => "s²",
            "s3" => "s³",
            "per" => "/",
            _ => return None,
        })
    };
    let tokens: Vec<&str> = last.split('_').collect();
    // The longest run of unit tokens at the end, leaving a name in front.
    let mut start = tokens.len();
    while start > 1 && unit(tokens[start - 1]).is_some() {
        start -= 1;
    }
    let tail = &tokens[start..];
    if tail.is_empty() || tail[tail.len() - 1] == "per" {
        return None;
    }
    // `kp_task_per_s2`: a unit of `1/s²`.
    let mut out = String::from(if tail[0] == "per" { "1" } else { "" });
    for t in tail {
        let u = unit(t)?;
        if u == "/" {
            out.push('/');
        } else {
            if !out.is_empty() && !out.ends_with('/') {
                out.push(' ');
            }
            out.push_str(u);
        }
    }
    Some(out)
}

/// An axis label for a scenario key: `key [unit]` (see [`key_unit`]), or
/// the key alone when it names no unit.
pub fn key_axis_label(key: &str) -> String {
    match key_unit(key) {
        Some(u) => format!("{key} [{u}]"),
        None => key.to_string(),
    }
}

/// The number at a dotted scenario key (`controller.kp`,
/// `winch[2].r0_m`, tables numbered from 1) in a serialized scenario; a key
/// over an array without an index (`winch.r0_m`) gives the value all items
/// share. `None` when the key is absent, not a number, or differs between
/// items.
pub fn key_value(scenario: &serde_json::Value, key: &str) -> Option<f64> {
    fn walk(v: &serde_json::Value, parts: &[&str]) -> Option<f64> {
        let Some((head, rest)) = parts.split_first() else {
            return v.as_f64();
        };
        let (name, index) = match head.split_once('[') {
            Some((n, i)) => (n, Some(i.strip_suffix(']')?.trim().parse::<usize>().ok()?)),
            None => (*head, None),
        };
        let child = v.get(name)?;
        match (child, index) {
            (serde_json::Value::Array(items), Some(i)) => walk(items.get(i.checked_sub(1)?)?, rest),
            (serde_json::Value::Array(items), None) => {
                let mut vals = items.iter().map(|it| walk(it, rest));
                let first = vals.next()??;
                vals.all(|x| x == Some(first)).then_some(first)
            }
            (_, Some(_)) => None,
            (c, None) => walk(c, rest),
        }
    }
    let parts: Vec<&str> = key.split('.').collect();
    walk(scenario, &parts).filter(|x| x.is_finite())
}

fn check_axis(stem: &str, name: &str, v: &[f64]) -> Result<()> {
    if v.is_empty() {
        bail!("heatmap {stem}: {name} is empty");
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        bail!("heatmap {stem}: {name} contains the non-finite value {x}");
    }
    if let Some(w) = v.windows(2).find(|w| w[1] <= w[0]) {
        bail!(
            "heatmap {stem}: {name} must be strictly increasing, got {} then {}",
            w[0],
            w[1]
        );
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Building the run figures
// ---------------------------------------------------------------------------

/// How the three components of a quantity are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layout {
    /// One chart when their ranges overlap, stacked panels otherwise.
    Auto,
    /// Always three stacked panels.
    Stacked,
}

/// Names of a quantity's components.
#[derive(Clone, Copy)]
enum Names {
    /// The three Cartesian components (`x`, `y`, `z`).
    Axes([&'static str; 3]),
    /// One per cable, numbered 1..n (`θ` gives `θ1`, `dR/dt` gives `dR1/dt`).
    Cables(&'static str),
}

impl Names {
    fn list(self, n: usize) -> Vec<String> {
        match self {
            Names::Axes(a) => a.iter().map(|s| s.to_string()).collect(),
            Names::Cables(sym) => (1..=n)
                .map(|i| match sym.split_once('/') {
                    Some((head, tail)) => format!("{head}{i}/{tail}"),
                    None => format!("{sym}{i}"),
                })
                .collect(),
        }
    }
}

/// A quantity of the trace with one component per axis or per cable.
struct Quantity {
    number: u32,
    stem: &'static str,
    /// Title; `{}` stands for the list of component names.
    title: &'static str,
    /// Axis label of the one-chart layout, without unit (`θ`).
    symbol: &'static str,
    /// Names of the components (`θ1`, `x`).
    names: Names,
    unit: &'static str,
    real: fn(&Sample) -> Vec<f64>,
    reference: Option<fn(&Sample) -> Vec<f64>>,
    layout: Layout,
    shade_smvar: bool,
}

impl Quantity {
    fn title(&self, n: usize) -> String {
        self.title.replace("{}", &self.names.list(n).join(", "))
    }
}

fn sub(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

fn quantities() -> Vec<Quantity> {
    let q = |number, stem, title, symbol, names, unit, real, reference| Quantity {
        number,
        stem,
        title,
        symbol,
        names,
        unit,
        real,
        reference,
        layout: Layout::Auto,
        shade_smvar: false,
    };
    let w = Names::Cables;
    vec![
        q(
            5,
            "fig05_theta",
            "Winch angles {}",
            "θ",
            w("θ"),
            "rad",
            |s| s.theta.to_vec(),
            Some(|s| s.theta_ref.to_vec()),
        ),
        q(
            6,
            "fig06_theta_error",
            "Angle errors Δθ = θref − θ",
            "θref − θ",
            w("Δθ"),
            "rad",
            |s| sub(&s.theta_ref, &s.theta),
            None,
        ),
        q(
            7,
            "fig07_omega",
            "Winch angular velocities {}",
            "ω",
            w("ω"),
            "rad/s",
            |s| s.omega.to_vec(),
            Some(|s| s.omega_ref.to_vec()),
        ),
        q(
            8,
            "fig08_position",
            "Camera carrier position {}",
            "position",
            Names::Axes(["x", "y", "z"]),
            "m",
            |s| s.p.to_vec(),
            Some(|s| s.p_ref.to_vec()),
        ),
        q(
            9,
            "fig09_position_error",
            "Position error pref − p",
            "pref − p",
            Names::Axes(["Δx", "Δy", "Δz"]),
            "m",
            |s| sub(&s.p_ref, &s.p),
            None,
        ),
        q(
            10,
            "fig10_velocity",
            "Camera carrier velocity {}",
            "velocity",
            Names::Axes(["vx", "vy", "vz"]),
            "m/s",
            |s| s.v.to_vec(),
            Some(|s| s.v_ref.to_vec()),
        ),
        q(
            11,
            "fig11_torque",
            "Winch load torques {}",
            "M",
            w("M"),
            "N m",
            |s| s.m.to_vec(),
            Some(|s| s.m_ref.to_vec()),
        ),
        Quantity {
            layout: Layout::Stacked,
            shade_smvar: true,
            ..q(
                12,
                "fig12_radius",
                "Winding radii (moment arms) {}",
                "R",
                w("R"),
                "m",
                |s| s.r.to_vec(),
                None,
            )
        },
        Quantity {
            layout: Layout::Stacked,
            shade_smvar: true,
            ..q(
                13,
                "fig13_radius_rate",
                "Radius rates {}",
                "dR/dt",
                w("dR/dt"),
                "m/s",
                |s| s.dr_dt.to_vec(),
                None,
            )
        },
        Quantity {
            shade_smvar: true,
            ..q(
                14,
                "fig14_free_length",
                "Free cable lengths {}",
                "lw",
                w("lw"),
                "m",
                |s| s.lw.to_vec(),
                None,
            )
        },
        Quantity {
            shade_smvar: true,
            ..q(
                15,
                "fig15_free_length_rate",
                "Free length rates {}",
                "dlw/dt",
                w("dlw/dt"),
                "m/s",
                |s| s.dlw_dt.to_vec(),
                None,
            )
        },
        Quantity {
            shade_smvar: true,
            ..q(
                16,
                "fig16_gamma",
                "Cable inclinations {}",
                "γ",
                w("γ"),
                "rad",
                |s| s.gamma.to_vec(),
                None,
            )
        },
        q(
            18,
            "fig18_current",
            "Motor currents {}",
            "i",
            w("i"),
            "A",
            |s| s.i.to_vec(),
            None,
        ),
    ]
}

fn run_jobs(runs: &[Run], sketch: &RobotSketch) -> Result<Vec<Job>> {
    let first = runs.first().ok_or_else(|| anyhow!("no runs to plot"))?;
    for run in runs {
        if run.trace.samples.is_empty() {
            bail!("run '{}' has an empty trace: nothing to plot", run.label);
        }
    }
    let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
    for run in runs {
        for s in &run.trace.samples {
            if s.t.is_finite() {
                t0 = t0.min(s.t);
                t1 = t1.max(s.t);
            }
        }
    }
    if !t0.is_finite() {
        bail!("run '{}' has no finite sample time", first.label);
    }
    let x_range = padded_range(t0, t1, 0.0);
    let n = first.trace.n_cables();
    let cables = |sym: &str| {
        Names::Cables("")
            .list(n)
            .iter()
            .map(|i| format!("{sym}{i}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let panels = |panels: Vec<Panel>| {
        Chart::Panels(PanelChart {
            x_label: "t [s]".to_string(),
            x_range,
            panels,
        })
    };

    let mut jobs = Vec::new();
    if first.trace.is_platform() {
        jobs.push(Job {
            number: None,
            stem: "platform_orientation".into(),
            title: "Platform orientation (a, b, c), R = Rx(a) Ry(b) Rz(c), and its reference"
                .into(),
            chart: panels(orientation_panels(runs)),
        });
    }
    jobs.push(Job {
        number: Some(3),
        stem: "fig03_speed".into(),
        title: "Composite speed vc of the camera carrier".into(),
        chart: panels(vec![speed_panel(runs)]),
    });
    jobs.push(Job {
        number: Some(4),
        stem: "fig04_voltage".into(),
        title: format!(
            "Control signals (motor voltages) {}, rating ±{} V",
            cables("u"),
            fmt_num(sketch.rated_voltage_v)
        ),
        chart: panels(voltage_panels(runs, sketch.rated_voltage_v)),
    });
    for q in quantities() {
        if q.number == 18 {
            jobs.push(Job {
                number: Some(17),
                stem: "fig17_tension".into(),
                title: format!("Cable tensions {}", cables("T")),
                chart: panels(tension_panels(runs, sketch.elastic)),
            });
        }
        jobs.push(Job {
            number: Some(q.number),
            stem: q.stem.into(),
            title: q.title(n),
            chart: panels(quantity_panels(&q, runs)),
        });
    }
    for job in &mut jobs {
        if let Chart::Panels(c) = &mut job.chart {
            for p in &mut c.panels {
                references_on_top(&mut p.lines);
            }
        }
    }
    jobs.push(Job {
        number: Some(19),
        stem: "fig19_robot".into(),
        title: "The robot: workspace box, cables and carrier path".into(),
        chart: Chart::Robot(robot_chart(runs, sketch)),
    });
    Ok(jobs)
}

/// Polyline of one scalar of a trace, broken at NaN and decimated.
fn trace_line(trace: &Trace, f: impl Fn(&Sample) -> f64) -> Vec<Vec<(f64, f64)>> {
    finite_segments(trace.samples.iter().map(|s| (s.t, f(s))))
        .into_iter()
        .map(decimate)
        .collect()
}

/// A solid line; 3 px wide so that a dashed reference on top leaves it
/// visible.
fn real_line(label: String, color: RGBColor, segments: Vec<Vec<(f64, f64)>>) -> Line {
    Line {
        label,
        color,
        dashed: false,
        width: 3,
        markers: false,
        segments,
    }
}

fn reference_line(label: String, color: RGBColor, segments: Vec<Vec<(f64, f64)>>) -> Line {
    Line {
        label,
        color,
        dashed: true,
        width: 2,
        markers: false,
        segments,
    }
}

/// The real line of run `k` of `n`: with several runs the first is drawn
/// wider, so that it still shows where a later run covers it.
fn run_line(
    label: String,
    color: RGBColor,
    segments: Vec<Vec<(f64, f64)>>,
    k: usize,
    n: usize,
) -> Line {
    let mut line = real_line(label, color, segments);
    if n > 1 {
        line.width = if k == 0 { 4 } else { 2 };
    }
    line
}

fn run_color(k: usize) -> RGBColor {
    RUN_COLORS[k % RUN_COLORS.len()]
}

/// Reorder `lines` so that the dashed references come after (are drawn on
/// top of) every real line, keeping the order within each group: a real
/// line drawn later would hide the reference of an earlier component.
fn references_on_top(lines: &mut [Line]) {
    lines.sort_by_key(|l| l.dashed);
}

fn speed_panel(runs: &[Run]) -> Panel {
    let mut panel = Panel {
        y_label: "vc [m/s]".into(),
        ..Panel::default()
    };
    let single = runs.len() == 1;
    for (k, run) in runs.iter().enumerate() {
        let label = if single {
            "vc real".to_string()
        } else {
            run.label.to_string()
        };
        panel.lines.push(run_line(
            label,
            run_color(k),
            trace_line(run.trace, |s| s.vc),
            k,
            runs.len(),
        ));
    }
    panel.lines.push(reference_line(
        "vc reference".into(),
        REFERENCE_COLOR,
        trace_line(runs[0].trace, |s| s.vc_ref),
    ));
    panel
}

/// One panel per orientation angle of a 6-DOF platform: each run's angle,
/// and the reference dashed on top.
fn orientation_panels(runs: &[Run]) -> Vec<Panel> {
    let single = runs.len() == 1;
    (0..3)
        .map(|c| {
            let name = ["a", "b", "c"][c];
            let mut panel = Panel {
                y_label: format!("{name} [rad]"),
                ..Panel::default()
            };
            for (k, run) in runs.iter().enumerate() {
                let label = if single {
                    format!("{name} real")
                } else {
                    format!("{name} {}", run.label)
                };
                panel.lines.push(run_line(
                    label,
                    run_color(k),
                    trace_line(run.trace, |s| {
                        s.orientation.map_or(f64::NAN, |o| o.angles[c])
                    }),
                    k,
                    runs.len(),
                ));
            }
            panel.lines.push(reference_line(
                format!("{name} reference"),
                REFERENCE_COLOR,
                trace_line(runs[0].trace, |s| {
                    s.orientation.map_or(f64::NAN, |o| o.angles_ref[c])
                }),
            ));
            panel
        })
        .collect()
}

fn voltage_panels(runs: &[Run], rated: f64) -> Vec<Panel> {
    let rules = |panel: &mut Panel| {
        if rated.is_finite() && rated > 0.0 {
            for (y, label) in [
                (rated, Some(format!("±{} V rating", fmt_num(rated)))),
                (-rated, None),
            ] {
                panel.rules.push(Rule {
                    label,
                    y,
                    color: NEGATIVE_COLOR,
                    dashed: true,
                });
            }
        }
    };
    if runs.len() == 1 {
        let mut panel = Panel {
            y_label: "u [V]".into(),
            ..Panel::default()
        };
        for w in 0..runs[0].trace.n_cables() {
            panel.lines.push(real_line(
                format!("u{}", w + 1),
                winch_color(w),
                trace_line(runs[0].trace, |s| s.u[w]),
            ));
        }
        rules(&mut panel);
        vec![panel]
    } else {
        (0..runs[0].trace.n_cables())
            .map(|w| {
                let mut panel = Panel {
                    y_label: format!("u{} [V]", w + 1),
                    ..Panel::default()
                };
                for (k, run) in runs.iter().enumerate() {
                    panel.lines.push(run_line(
                        run.label.to_string(),
                        run_color(k),
                        trace_line(run.trace, |s| s.u[w]),
                        k,
                        runs.len(),
                    ));
                }
                rules(&mut panel);
                panel
            })
            .collect()
    }
}

/// The tension panels. Rigid cables: intervals of negative tension shaded
/// red. Elastic cables: each cable's slack intervals (`T <= 0`, the cable
/// cannot pull) shaded in its colour.
fn tension_panels(runs: &[Run], elastic: bool) -> Vec<Panel> {
    let zero = || Rule {
        label: Some("T = 0".into()),
        y: 0.0,
        color: BLACK,
        dashed: false,
    };
    let slack = |s: &Sample, w: usize| s.tension[w] <= 0.0;
    if runs.len() == 1 {
        let trace = runs[0].trace;
        let mut panel = Panel {
            y_label: "T [N]".into(),
            ..Panel::default()
        };
        if elastic {
            for w in 0..trace.n_cables() {
                let iv = intervals(trace, |s| slack(s, w));
                if !iv.is_empty() {
                    panel.bands.push(Band {
                        label: format!("cable {} slack (T{} = 0)", w + 1, w + 1),
                        color: winch_color(w),
                        intervals: iv,
                    });
                }
            }
        } else {
            let negative = intervals(trace, |s| s.tension.iter().any(|&t| t < 0.0));
            if !negative.is_empty() {
                panel.bands.push(Band {
                    label: "T < 0 (a cable would push)".into(),
                    color: NEGATIVE_COLOR,
                    intervals: negative,
                });
            }
        }
        for w in 0..trace.n_cables() {
            panel.lines.push(real_line(
                format!("T{}", w + 1),
                winch_color(w),
                trace_line(trace, |s| s.tension[w]),
            ));
        }
        panel.rules.push(zero());
        vec![panel]
    } else {
        (0..runs[0].trace.n_cables())
            .map(|w| {
                let mut panel = Panel {
                    y_label: format!("T{} [N]", w + 1),
                    ..Panel::default()
                };
                let bad: Vec<(f64, f64)> = runs
                    .iter()
                    .flat_map(|r| {
                        if elastic {
                            intervals(r.trace, |s| slack(s, w))
                        } else {
                            intervals(r.trace, |s| s.tension[w] < 0.0)
                        }
                    })
                    .collect();
                if !bad.is_empty() {
                    panel.bands.push(Band {
                        label: if elastic {
                            format!("cable {} slack in some run", w + 1)
                        } else {
                            format!("T{} < 0 in some run", w + 1)
                        },
                        color: NEGATIVE_COLOR,
                        intervals: bad,
                    });
                }
                for (k, run) in runs.iter().enumerate() {
                    panel.lines.push(run_line(
                        run.label.to_string(),
                        run_color(k),
                        trace_line(run.trace, |s| s.tension[w]),
                        k,
                        runs.len(),
                    ));
                }
                panel.rules.push(zero());
                panel
            })
            .collect()
    }
}

/// Whether three components are better drawn in one chart: every
/// component's own span is a fair share of the common span.
fn ranges_overlap(lines: &[Vec<&Line>]) -> bool {
    let spans: Vec<(f64, f64)> = lines
        .iter()
        .map(|ls| {
            let (lo, hi) = y_extent(ls.iter().copied());
            (lo, hi)
        })
        .collect();
    let lo = spans.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
    let hi = spans.iter().map(|s| s.1).fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi.is_finite()) {
        return true;
    }
    let common = hi - lo;
    if common <= 0.0 {
        return true;
    }
    spans
        .iter()
        .all(|&(a, b)| a.is_finite() && (b - a) >= 0.25 * common)
}

fn quantity_panels(q: &Quantity, runs: &[Run]) -> Vec<Panel> {
    let single = runs.len() == 1;
    let names = q.names.list(runs[0].trace.n_cables());
    let per_cable = matches!(q.names, Names::Cables(_));
    // Colour of component w: the winch's for cables, else by axis.
    let color_of = |w: usize| winch_color(w);
    let smvar_band = |w: usize| -> Option<Band> {
        let iv = intervals(runs[0].trace, |s| s.region[w] == Region::Smvar);
        (q.shade_smvar && !iv.is_empty()).then(|| Band {
            label: if single {
                format!("smvar, winch {}", w + 1)
            } else {
                format!("smvar, winch {} ({})", w + 1, runs[0].label)
            },
            color: winch_color(w),
            intervals: iv,
        })
    };
    // Lines of each component, for either layout.
    let component = |w: usize, stacked: bool| -> Vec<Line> {
        let mut lines = Vec::new();
        for (k, run) in runs.iter().enumerate() {
            let real = trace_line(run.trace, |s| (q.real)(s)[w]);
            let (label, color) = match (single, stacked, q.reference.is_some()) {
                (true, _, true) => (format!("{} real", names[w]), color_of(w)),
                (true, _, false) => (names[w].to_string(), color_of(w)),
                (false, _, _) => (run.label.to_string(), run_color(k)),
            };
            lines.push(run_line(label, color, real, k, runs.len()));
        }
        if let Some(reference) = q.reference {
            // One contrasting colour for every reference, drawn dashed on
            // top of its real line (see `references_on_top`).
            let color = REFERENCE_COLOR;
            lines.push(reference_line(
                format!("{} reference", names[w]),
                color,
                trace_line(runs[0].trace, |s| reference(s)[w]),
            ));
        }
        lines
    };

    let stacked: Vec<Vec<Line>> = (0..names.len()).map(|w| component(w, true)).collect();
    let refs: Vec<Vec<&Line>> = stacked.iter().map(|ls| ls.iter().collect()).collect();
    let one_chart = single
        && match q.layout {
            Layout::Stacked => false,
            Layout::Auto => ranges_overlap(&refs) && !q.shade_smvar,
        };
    let _ = per_cable;
    if one_chart {
        let mut panel = Panel {
            y_label: format!("{} [{}]", q.symbol, q.unit),
            ..Panel::default()
        };
        for w in 0..names.len() {
            panel.lines.extend(component(w, false));
        }
        vec![panel]
    } else {
        stacked
            .into_iter()
            .enumerate()
            .map(|(w, lines)| Panel {
                y_label: format!("{} [{}]", names[w], q.unit),
                lines,
                bands: smvar_band(w).into_iter().collect(),
                rules: Vec::new(),
                marks: Vec::new(),
            })
            .collect()
    }
}

fn robot_chart(runs: &[Run], sketch: &RobotSketch) -> RobotChart {
    let path = |trace: &Trace, f: fn(&Sample) -> [f64; 3]| -> Vec<[f64; 3]> {
        let pts: Vec<[f64; 3]> = trace
            .samples
            .iter()
            .map(f)
            .filter(|p| p.iter().all(|v| v.is_finite()))
            .collect();
        let step = pts.len().div_ceil(MAX_POINTS).max(1);
        let mut out: Vec<[f64; 3]> = pts.iter().step_by(step).copied().collect();
        if let Some(&last) = pts.last() {
            if out.last() != Some(&last) {
                out.push(last);
            }
        }
        out
    };
    let first = runs[0].trace;
    let real_first = path(first, |s| s.p);
    let start = real_first.first().copied().unwrap_or([f64::NAN; 3]);
    let end = real_first.last().copied().unwrap_or([f64::NAN; 3]);
    let reference = path(first, |s| s.p_ref);
    let target = reference.last().copied().unwrap_or([f64::NAN; 3]);
    RobotChart {
        box_m: sketch.box_m,
        anchors: sketch.anchors.clone(),
        cables: sketch.cables.clone(),
        target,
        reference,
        real: runs
            .iter()
            .enumerate()
            .map(|(k, r)| {
                // One run: a colour no cable has (cable 1 is blue).
                let (label, color) = if runs.len() == 1 {
                    ("real path".to_string(), SINGLE_PATH_COLOR)
                } else {
                    (format!("real path ({})", r.label), run_color(k))
                };
                (label, color, path(r.trace, |s| s.p))
            })
            .collect(),
        start,
        end,
    }
}

// ---------------------------------------------------------------------------
// Data helpers
// ---------------------------------------------------------------------------

/// Split a polyline at non-finite points.
fn finite_segments(points: impl Iterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut segments = Vec::new();
    let mut current = Vec::new();
    for (x, y) in points {
        if x.is_finite() && y.is_finite() {
            current.push((x, y));
        } else if !current.is_empty() {
            segments.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        segments.push(current);
    }
    segments
}

/// Reduce a polyline to at most [`MAX_POINTS`] points, keeping the first and
/// last points and each bucket's minimum and maximum (in their order).
fn decimate(points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    if points.len() <= MAX_POINTS {
        return points;
    }
    let buckets = (MAX_POINTS - 2) / 2;
    let inner = &points[1..points.len() - 1];
    let mut out = Vec::with_capacity(MAX_POINTS);
    out.push(points[0]);
    for b in 0..buckets {
        let lo = b * inner.len() / buckets;
        let hi = ((b + 1) * inner.len() / buckets).max(lo + 1);
        let chunk = &inner[lo..hi.min(inner.len())];
        let (mut i_min, mut i_max) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[i_min].1 {
                i_min = i;
            }
            if p.1 > chunk[i_max].1 {
                i_max = i;
            }
        }
        let (a, b) = (i_min.min(i_max), i_min.max(i_max));
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    out.push(points[points.len() - 1]);
    out
}

/// Ramer-Douglas-Peucker simplification of a polyline in pixel space
/// (`x * sx`, `y * sy`): keep the points farther than `eps` pixels from the
/// chord of the points kept around them.
fn simplify(points: &[(f64, f64)], sx: f64, sy: f64, eps: f64) -> Vec<(f64, f64)> {
    let n = points.len();
    if n <= 2 || !(sx.is_finite() && sy.is_finite()) {
        return points.to_vec();
    }
    let px = |i: usize| (points[i].0 * sx, points[i].1 * sy);
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut stack = vec![(0usize, n - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (px(a), px(b));
        let (dx, dy) = (pb.0 - pa.0, pb.1 - pa.1);
        let len = dx.hypot(dy);
        let (mut worst, mut worst_d) = (a, -1.0);
        for i in a + 1..b {
            let p = px(i);
            let d = if len > 0.0 {
                ((p.0 - pa.0) * dy - (p.1 - pa.1) * dx).abs() / len
            } else {
                (p.0 - pa.0).hypot(p.1 - pa.1)
            };
            if d > worst_d {
                worst = i;
                worst_d = d;
            }
        }
        if worst_d > eps {
            keep[worst] = true;
            stack.push((a, worst));
            stack.push((worst, b));
        }
    }
    points
        .iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(*p))
        .collect()
}

/// Time intervals over which `pred` holds, widened by half a sample interval
/// on each side so that a single sample stays visible.
fn intervals(trace: &Trace, pred: impl Fn(&Sample) -> bool) -> Vec<(f64, f64)> {
    let s = &trace.samples;
    let mut out = Vec::new();
    let mut k = 0;
    while k < s.len() {
        if !pred(&s[k]) {
            k += 1;
            continue;
        }
        let a = k;
        while k + 1 < s.len() && pred(&s[k + 1]) {
            k += 1;
        }
        let b = k;
        let left = if a > 0 {
            0.5 * (s[a - 1].t + s[a].t)
        } else {
            s[a].t
        };
        let right = if b + 1 < s.len() {
            0.5 * (s[b].t + s[b + 1].t)
        } else {
            s[b].t
        };
        if left.is_finite() && right.is_finite() {
            out.push((left, right));
        }
        k += 1;
    }
    out
}

/// Smallest and largest finite y of some lines (infinite if none).
fn y_extent<'a>(lines: impl Iterator<Item = &'a Line>) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for l in lines {
        for &(_, y) in l.segments.iter().flatten() {
            lo = lo.min(y);
            hi = hi.max(y);
        }
    }
    (lo, hi)
}

/// `[lo, hi]` widened by `frac` of its span on each side; a zero span is
/// widened by 5 % of the value (or 1 for zero).
fn padded_range(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let mag = lo.abs().max(hi.abs());
    if span <= 1e-12 * mag || span == 0.0 {
        let half = if mag > 0.0 { 0.05 * mag } else { 1.0 };
        return (lo - half, hi + half);
    }
    (lo - frac * span, hi + frac * span)
}

/// A short number: integers plainly, others with up to 4 significant digits.
fn fmt_num(v: f64) -> String {
    if v == v.trunc() && v.abs() < 1e9 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// A tick-label formatter for an axis spanning `[lo, hi]` with about `n`
/// ticks: fixed decimals suited to the tick step, scientific notation for
/// very small or very large magnitudes.
fn tick_formatter(lo: f64, hi: f64, n: usize) -> impl Fn(&f64) -> String {
    let mag = lo.abs().max(hi.abs());
    let step = ((hi - lo).abs() / n.max(1) as f64).max(f64::MIN_POSITIVE);
    let sci = mag >= 1e5 || (mag > 0.0 && mag < 1e-3);
    let decimals = ((-step.log10()).floor() + 1.0).clamp(0.0, 9.0) as usize;
    move |v: &f64| {
        let v = *v;
        if v == 0.0 || v.abs() < 1e-9 * mag {
            return "0".to_string();
        }
        if sci {
            let s = format!("{v:.2e}");
            // 1.50e-4 -> 1.5e-4
            match s.split_once('e') {
                Some((m, e)) if m.contains('.') => {
                    format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
                }
                _ => s,
            }
        } else {
            let s = format!("{v:.decimals$}");
            let s = if s.contains('.') {
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                s
            };
            if s == "-0" {
                "0".to_string()
            } else {
                s
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Rendering
// ---------------------------------------------------------------------------

/// Register the bundled fonts once.
///
/// # Panics
/// If the bundled font files are invalid (a build error, not a run-time
/// condition).
pub(crate) fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let ok = register_font(FONT, FontStyle::Normal, FONT_REGULAR).is_ok()
            && register_font(FONT, FontStyle::Bold, FONT_BOLD).is_ok();
        assert!(ok, "bundled DejaVu Sans font is invalid");
    });
}

type DrawResult<T, DB> = Result<T, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn drawing_error<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

/// Render a job to `<stem>.svg` and `<stem>.png` in `dir`; the figure keeps
/// the PNG bytes it wrote.
fn write_job(dir: &Path, job: &Job) -> Result<Figure> {
    let svg_path = dir.join(format!("{}.svg", job.stem));
    let png_path = dir.join(format!("{}.png", job.stem));
    let svg = render_svg(job)?;
    atomic_write(&svg_path, svg.as_bytes()).with_context(|| format!("figure {}", job.stem))?;
    let png = render_png(job)?;
    atomic_write(&png_path, &png).with_context(|| format!("figure {}", job.stem))?;
    Ok(Figure {
        number: job.number,
        stem: job.stem.clone(),
        title: job.title.clone(),
        svg: svg_path,
        png: png_path,
        png_data: png.into(),
    })
}

/// A job as SVG text.
fn render_svg(job: &Job) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, job.size()).into_drawing_area();
        draw_job(&root, job, Strokes::Vector).map_err(drawing_error)?;
        root.present().map_err(drawing_error)?;
    }
    Ok(svg)
}

/// A job as PNG bytes (drawn as [`write_job`] draws the `.png` file).
fn render_png(job: &Job) -> Result<Vec<u8>> {
    use image::ImageEncoder as _;
    let (w, h) = job.size();
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = GlyphFix(BitMapBackend::with_buffer(&mut rgb, (w, h))).into_drawing_area();
        draw_job(&root, job, Strokes::Brush).map_err(drawing_error)?;
        root.present().map_err(drawing_error)?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&rgb, w, h, image::ColorType::Rgb8)
        .with_context(|| format!("figure {}: PNG encoding", job.stem))?;
    Ok(png)
}

/// The bitmap backend with text drawn by ab_glyph directly.
///
/// plotters 0.3.7 (`style/font/ab_glyph.rs`) places each glyph's coverage
/// at the pen position and drops the glyph's left side bearing
/// (`px_bounds().min.x`), so glyphs with a wide bearing sit too far left and
/// leave a gap after them: "0.0182" reads "0.01 82", "Figure 12" reads
/// "Figure 1 2". This wrapper draws each glyph at its pen position plus its
/// bearing, at sub-pixel positions, with kerning, and otherwise keeps
/// plotters' layout (the same anchor and vertical placement), so that text
/// boxes and label areas are unchanged. Everything else goes to the inner
/// backend.
pub(crate) struct GlyphFix<B>(pub(crate) B);

/// The bundled fonts, parsed once: regular and bold.
fn glyph_fonts() -> &'static (ab_glyph::FontRef<'static>, ab_glyph::FontRef<'static>) {
    static FONTS: OnceLock<(ab_glyph::FontRef<'static>, ab_glyph::FontRef<'static>)> =
        OnceLock::new();
    FONTS.get_or_init(|| {
        // The bundled files are valid fonts (checked by `register_fonts`
        // and the tests); a failure is a build error.
        let regular = ab_glyph::FontRef::try_from_slice(FONT_REGULAR)
            .expect("bundled DejaVu Sans font is invalid");
        let bold = ab_glyph::FontRef::try_from_slice(FONT_BOLD)
            .expect("bundled DejaVu Sans Bold font is invalid");
        (regular, bold)
    })
}

/// Coverage of the glyphs of `text` at `size` px: `(x, y, coverage)` with
/// `x` from the start of the text box and `y` as plotters places it
/// (the glyph's top at `size / 2 + bounds.min.y`).
fn glyph_coverage(
    font: &ab_glyph::FontRef<'static>,
    size: f32,
    text: &str,
    mut put: impl FnMut(i32, i32, f32),
) {
    use ab_glyph::{Font as _, ScaleFont as _};
    let font = font.as_scaled(size);
    let mut pen = 0f32;
    let mut prev = None;
    for c in text.chars() {
        let id = font.glyph_id(c);
        if let Some(p) = prev {
            pen += font.kern(p, id);
        }
        prev = Some(id);
        let glyph = id.with_scale_and_position(size, ab_glyph::point(pen, 0.0));
        if let Some(outline) = font.outline_glyph(glyph) {
            let b = outline.px_bounds();
            let (x0, y0) = (b.min.x as i32, (size / 2.0 + b.min.y) as i32);
            outline.draw(|x, y, a| put(x0 + x as i32, y0 + y as i32, a));
        }
        pen += font.h_advance(id);
    }
}

impl<B: DrawingBackend> DrawingBackend for GlyphFix<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), BackendError<B::ErrorType>> {
        self.0.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), BackendError<B::ErrorType>> {
        self.0.present()
    }
    fn draw_pixel(
        &mut self,
        point: plotters_backend::BackendCoord,
        color: plotters_backend::BackendColor,
    ) -> Result<(), BackendError<B::ErrorType>> {
        self.0.draw_pixel(point, color)
    }
    fn draw_line<S: plotters_backend::BackendStyle>(
        &mut self,
        from: plotters_backend::BackendCoord,
        to: plotters_backend::BackendCoord,
        style: &S,
    ) -> Result<(), BackendError<B::ErrorType>> {
        self.0.draw_line(from, to, style)
    }
    fn draw_rect<S: plotters_backend::BackendStyle>(
        &mut self,
        upper_left: plotters_backend::BackendCoord,
        bottom_right: plotters_backend::BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), BackendError<B::ErrorType>> {
        self.0.draw_rect(upper_left, bottom_right, style, fill)
    }
    fn draw_path<S: plotters_backend::BackendStyle, I: IntoIterator<Item = (i32, i32)>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), BackendError<B::ErrorType>> {
        self.0.draw_path(path, style)
    }
    fn draw_circle<S: plotters_backend::BackendStyle>(
        &mut self,
        center: plotters_backend::BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), BackendError<B::ErrorType>> {
        self.0.draw_circle(center, radius, style, fill)
    }
    fn fill_polygon<S: plotters_backend::BackendStyle, I: IntoIterator<Item = (i32, i32)>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), BackendError<B::ErrorType>> {
        self.0.fill_polygon(vert, style)
    }
    fn blit_bitmap(
        &mut self,
        pos: plotters_backend::BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), BackendError<B::ErrorType>> {
        self.0.blit_bitmap(pos, size, src)
    }
    fn estimate_text_size<TStyle: plotters_backend::BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Result<(u32, u32), BackendError<B::ErrorType>> {
        self.0.estimate_text_size(text, style)
    }

    /// As plotters' default `draw_text`, with the glyphs of [`glyph_coverage`].
    fn draw_text<TStyle: plotters_backend::BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: plotters_backend::BackendCoord,
    ) -> Result<(), BackendError<B::ErrorType>> {
        use plotters_backend::text_anchor::{HPos, VPos};
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let ((min_x, min_y), (max_x, max_y)) = style
            .layout_box(text)
            .map_err(|e| plotters_backend::DrawingErrorKind::FontError(Box::new(e)))?;
        let (width, height) = (max_x - min_x, max_y - min_y);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -width,
            HPos::Center => -width / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -height / 2,
            VPos::Bottom => -height,
        };
        let fonts = glyph_fonts();
        let font = match style.style() {
            plotters_backend::FontStyle::Bold => &fonts.1,
            _ => &fonts.0,
        };
        let trans = style.transform();
        let (w, h) = self.0.get_size();
        let mut result = Ok(());
        glyph_coverage(font, style.size() as f32, text, |x, y, a| {
            if result.is_err() {
                return;
            }
            let (x, y) = trans.transform(x + dx - min_x, y + dy - min_y);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && x < w as i32 && y >= 0 && y < h as i32 {
                let c = plotters_backend::BackendColor {
                    alpha: color.alpha * f64::from(a.clamp(0.0, 1.0)),
                    rgb: color.rgb,
                };
                result = self.0.draw_pixel((x, y), c);
            }
        });
        result
    }
}

type BackendError<E> = plotters_backend::DrawingErrorKind<E>;

/// How wide lines are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Strokes {
    /// With the backend's stroke width (SVG).
    Vector,
    /// As copies of a 1 px line under a square brush. The bitmap backend
    /// polygonises wide polylines on integer pixels, which beads and spikes
    /// on dense curves; 1 px lines have no joins to get wrong.
    Brush,
}

fn draw_job<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    job: &Job,
    strokes: Strokes,
) -> DrawResult<(), DB> {
    root.fill(&WHITE)?;
    // `FontDesc::style` keeps the regular glyphs; name the style up front.
    let title_style = (FONT, 24, FontStyle::Bold).into_font().color(&BLACK);
    let body = root
        .margin(6, 0, 0, 0)
        .titled(&job.heading(), title_style)?;
    match &job.chart {
        Chart::Panels(c) => draw_panels(&body, c, strokes),
        Chart::Robot(c) => draw_robot(&body, c, strokes),
        Chart::Heat(c) => draw_heatmap(&body, c, strokes),
        Chart::Boundary(c) => boundary::draw_boundary(&body, c, strokes),
    }
}

/// An entry of a legend column.
#[derive(Debug, Clone)]
struct LegendEntry {
    label: String,
    color: RGBColor,
    kind: LegendKind,
}

#[derive(Debug, Clone, Copy)]
enum LegendKind {
    Line {
        dashed: bool,
        width: u32,
        markers: bool,
    },
    /// A filled square with this opacity.
    Patch(f64),
    Marker(MarkerShape),
}

#[derive(Debug, Clone, Copy)]
enum MarkerShape {
    Circle,
    Square,
    Triangle,
    /// A hollow ring (the target), drawn around whatever lies there.
    Ring,
    /// A cross in a white ring (a design point on a heatmap).
    Cross,
}

const LEGEND_FONT: u32 = 16;
const LEGEND_ROW: i32 = 24;

fn legend_style() -> TextStyle<'static> {
    (FONT, LEGEND_FONT)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center))
}

/// Width of a legend column that fits every label \[px\].
fn legend_width<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    labels: impl Iterator<Item = String>,
) -> DrawResult<u32, DB> {
    let style = legend_style();
    let mut w = 0;
    for l in labels {
        w = w.max(area.estimate_text_size(&l, &style)?.0);
    }
    Ok((w + 76).clamp(120, 480))
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[LegendEntry],
    top: i32,
) -> DrawResult<(), DB> {
    let style = legend_style();
    let (x0, x1) = (8, 42);
    for (k, e) in entries.iter().enumerate() {
        let y = top + LEGEND_ROW / 2 + k as i32 * LEGEND_ROW;
        match e.kind {
            LegendKind::Line {
                dashed,
                width,
                markers,
            } => {
                let st = e.color.stroke_width(width.max(1) + 1);
                if dashed {
                    area.draw(&PathElement::new(vec![(x0, y), (x0 + 9, y)], st))?;
                    area.draw(&PathElement::new(vec![(x0 + 14, y), (x0 + 23, y)], st))?;
                    area.draw(&PathElement::new(vec![(x0 + 28, y), (x1, y)], st))?;
                } else {
                    area.draw(&PathElement::new(vec![(x0, y), (x1, y)], st))?;
                }
                if markers {
                    area.draw(&Circle::new(((x0 + x1) / 2, y), 4, e.color.filled()))?;
                }
            }
            LegendKind::Patch(alpha) => {
                area.draw(&Rectangle::new(
                    [(x0, y - 8), (x1, y + 8)],
                    e.color.mix(alpha).filled(),
                ))?;
                area.draw(&Rectangle::new(
                    [(x0, y - 8), (x1, y + 8)],
                    e.color.mix(0.6).stroke_width(1),
                ))?;
            }
            LegendKind::Marker(shape) => {
                draw_marker(area, ((x0 + x1) / 2, y), shape, e.color)?;
            }
        }
        area.draw_text(&e.label, &style, (x1 + 10, y))?;
    }
    Ok(())
}

fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    shape: MarkerShape,
    color: RGBColor,
) -> DrawResult<(), DB> {
    match shape {
        MarkerShape::Circle => {
            area.draw(&Circle::new((x, y), 7, color.filled()))?;
            area.draw(&Circle::new((x, y), 7, BLACK.stroke_width(1)))?;
        }
        MarkerShape::Square => {
            area.draw(&Rectangle::new(
                [(x - 6, y - 6), (x + 6, y + 6)],
                color.filled(),
            ))?;
            area.draw(&Rectangle::new(
                [(x - 6, y - 6), (x + 6, y + 6)],
                BLACK.stroke_width(1),
            ))?;
        }
        MarkerShape::Cross => {
            area.draw(&Circle::new((x, y), 11, WHITE.filled()))?;
            area.draw(&Circle::new((x, y), 11, color.stroke_width(2)))?;
            for d in -1..=1 {
                area.draw(&PathElement::new(
                    vec![(x - 7 + d, y - 7), (x + 7 + d, y + 7)],
                    color.stroke_width(1),
                ))?;
                area.draw(&PathElement::new(
                    vec![(x - 7 + d, y + 7), (x + 7 + d, y - 7)],
                    color.stroke_width(1),
                ))?;
            }
        }
        MarkerShape::Ring => {
            for r in 10..=12 {
                area.draw(&Circle::new((x, y), r, color.stroke_width(1)))?;
            }
        }
        MarkerShape::Triangle => {
            let pts = vec![(x, y - 8), (x - 7, y + 6), (x + 7, y + 6)];
            area.draw(&Polygon::new(pts.clone(), color.filled()))?;
            let mut closed = pts;
            closed.push((x, y - 8));
            area.draw(&PathElement::new(closed, BLACK.stroke_width(1)))?;
        }
    }
    Ok(())
}

fn panel_legend(panel: &Panel) -> Vec<LegendEntry> {
    let mut out: Vec<LegendEntry> = panel
        .lines
        .iter()
        .map(|l| LegendEntry {
            label: l.label.clone(),
            color: l.color,
            kind: LegendKind::Line {
                dashed: l.dashed,
                width: l.width,
                markers: l.markers,
            },
        })
        .collect();
    out.extend(panel.rules.iter().filter_map(|r| {
        r.label.as_ref().map(|label| LegendEntry {
            label: label.clone(),
            color: r.color,
            kind: LegendKind::Line {
                dashed: r.dashed,
                width: 1,
                markers: false,
            },
        })
    }));
    out.extend(panel.marks.iter().map(|m| LegendEntry {
        label: m.label.clone(),
        color: MARK_COLOR,
        kind: LegendKind::Line {
            dashed: true,
            width: 2,
            markers: false,
        },
    }));
    out.extend(panel.bands.iter().map(|b| LegendEntry {
        label: b.label.clone(),
        color: b.color,
        kind: LegendKind::Patch(BAND_ALPHA + 0.07),
    }));
    out
}

fn panel_y_range(panel: &Panel) -> (f64, f64) {
    let (mut lo, mut hi) = y_extent(panel.lines.iter());
    for r in &panel.rules {
        if r.y.is_finite() {
            lo = lo.min(r.y);
            hi = hi.max(r.y);
        }
    }
    padded_range(lo, hi, 0.06)
}

fn draw_panels<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &PanelChart,
    strokes: Strokes,
) -> DrawResult<(), DB> {
    let legends: Vec<Vec<LegendEntry>> = c.panels.iter().map(panel_legend).collect();
    let legend_w = legend_width(area, legends.iter().flatten().map(|e| e.label.clone()))?;
    let (w, h) = area.dim_in_pixel();
    let (plots, legend_col) = area.split_horizontally(w.saturating_sub(legend_w));
    let n = c.panels.len().max(1) as u32;
    // The bottom panel also holds the x-axis description.
    let extra = 30;
    let panel_h = h.saturating_sub(extra) / n;
    let breaks: Vec<u32> = (1..n).map(|k| k * panel_h).collect();
    let plot_areas = plots.split_by_breakpoints([] as [u32; 0], &breaks);
    let legend_areas = legend_col.split_by_breakpoints([] as [u32; 0], &breaks);
    for (k, panel) in c.panels.iter().enumerate() {
        let last = k + 1 == c.panels.len();
        draw_panel(&plot_areas[k], panel, c, last, strokes)?;
        draw_legend(&legend_areas[k], &legends[k], 14)?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    c: &PanelChart,
    last: bool,
    strokes: Strokes,
) -> DrawResult<(), DB> {
    let (x0, x1) = c.x_range;
    let (y0, y1) = panel_y_range(panel);
    let mut chart = ChartBuilder::on(area)
        .margin_top(12)
        .margin_bottom(4)
        .margin_left(8)
        .margin_right(16)
        .x_label_area_size(if last { 58 } else { 30 })
        .y_label_area_size(88)
        .build_cartesian_2d(x0..x1, y0..y1)?;

    for band in &panel.bands {
        let style = band.color.mix(BAND_ALPHA).filled();
        chart.draw_series(
            band.intervals
                .iter()
                .map(|&(a, b)| Rectangle::new([(a.max(x0), y0), (b.min(x1), y1)], style)),
        )?;
    }

    let x_fmt = tick_formatter(x0, x1, 10);
    let y_fmt = tick_formatter(y0, y1, 6);
    chart
        .configure_mesh()
        .x_labels(12)
        .y_labels(if c.panels.len() > 1 { 6 } else { 9 })
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .x_desc(if last { c.x_label.as_str() } else { "" })
        .y_desc(panel.y_label.as_str())
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.04))
        .draw()?;

    for r in &panel.rules {
        let width = if r.label.is_some() || r.dashed { 2 } else { 1 };
        let pen = Pen::new(r.color, width, r.dashed, strokes);
        stroke(&chart, &[(x0, r.y), (x1, r.y)], pen)?;
    }
    for m in &panel.marks {
        let pen = Pen::new(MARK_COLOR, 2, true, strokes);
        stroke(&chart, &[(m.x, y0), (m.x, y1)], pen)?;
    }
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let (sx, sy) = (f64::from(pw) / (x1 - x0), f64::from(ph) / (y1 - y0));
    for line in &panel.lines {
        let pen = Pen::new(line.color, line.width, line.dashed, strokes);
        for seg in &line.segments {
            // Drop points that lie within a fraction of a pixel of the line
            // through their neighbours: fewer, longer segments draw thick
            // lines more cleanly (markers keep every point).
            let simplified;
            let seg = if line.markers {
                seg
            } else {
                simplified = simplify(seg, sx, sy, 0.2);
                &simplified
            };
            stroke(&chart, seg, pen)?;
            if line.markers {
                chart.draw_series(seg.iter().map(|&p| Circle::new(p, 4, line.color.filled())))?;
            }
        }
    }
    Ok(())
}

/// How to draw a polyline.
#[derive(Debug, Clone, Copy)]
struct Pen {
    color: RGBColor,
    width: u32,
    dashed: bool,
    strokes: Strokes,
}

impl Pen {
    fn new(color: RGBColor, width: u32, dashed: bool, strokes: Strokes) -> Self {
        Self {
            color,
            width,
            dashed,
            strokes,
        }
    }
}

/// Pixel offsets of a square brush of `width` px with the corners cut off.
fn brush_offsets(width: u32) -> Vec<(i32, i32)> {
    let w = width.max(1) as i32;
    let lo = -((w - 1) / 2);
    let hi = lo + w - 1;
    let c = 0.5 * f64::from(lo + hi);
    let r2 = (0.5 * f64::from(w)).powi(2);
    let mut out = Vec::new();
    for dx in lo..=hi {
        for dy in lo..=hi {
            if (f64::from(dx) - c).powi(2) + (f64::from(dy) - c).powi(2) <= r2 {
                out.push((dx, dy));
            }
        }
    }
    out
}

/// Draw a polyline given in data coordinates.
fn stroke<DB: DrawingBackend>(
    chart: &ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    points: &[(f64, f64)],
    pen: Pen,
) -> DrawResult<(), DB> {
    let area = chart.plotting_area().strip_coord_spec();
    let (bx, by) = area.get_base_pixel();
    let mut px: Vec<(i32, i32)> = Vec::with_capacity(points.len());
    for p in points {
        let (x, y) = chart.backend_coord(p);
        let q = (x - bx, y - by);
        if px.last() != Some(&q) {
            px.push(q);
        }
    }
    if px.len() < 2 {
        return Ok(());
    }
    let (offsets, style) = match pen.strokes {
        Strokes::Vector => (vec![(0, 0)], pen.color.stroke_width(pen.width)),
        Strokes::Brush => (brush_offsets(pen.width), pen.color.stroke_width(1)),
    };
    for (dx, dy) in offsets {
        let shifted: Vec<(i32, i32)> = px.iter().map(|&(x, y)| (x + dx, y + dy)).collect();
        if pen.dashed {
            area.draw(&DashedPathElement::new(shifted, 9, 6, style))?;
        } else {
            area.draw(&PathElement::new(shifted, style))?;
        }
    }
    Ok(())
}

/// Ranges that show `[lo, hi]` (x and y) with equal scales on a plot area
/// of `w` x `h` pixels.
fn equal_aspect(x: (f64, f64), y: (f64, f64), w: u32, h: u32) -> ((f64, f64), (f64, f64)) {
    let (dx, dy) = ((x.1 - x.0).max(1e-9), (y.1 - y.0).max(1e-9));
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    let scale = (w / dx).min(h / dy);
    let (hx, hy) = (0.5 * w / scale, 0.5 * h / scale);
    let (cx, cy) = (0.5 * (x.0 + x.1), 0.5 * (y.0 + y.1));
    ((cx - hx, cx + hx), (cy - hy, cy + hy))
}

fn robot_legend(c: &RobotChart) -> Vec<LegendEntry> {
    let [d, s, v] = c.box_m;
    let mut out = vec![
        LegendEntry {
            label: format!(
                "workspace box {} × {} × {} m",
                fmt_num(d),
                fmt_num(s),
                fmt_num(v)
            ),
            color: RGBColor(90, 90, 90),
            kind: LegendKind::Line {
                dashed: false,
                width: 1,
                markers: false,
            },
        },
        LegendEntry {
            label: "hanging points".into(),
            color: RGBColor(120, 120, 120),
            kind: LegendKind::Marker(MarkerShape::Triangle),
        },
        LegendEntry {
            label: "cables at start".into(),
            color: RGBColor(150, 150, 150),
            kind: LegendKind::Line {
                dashed: false,
                width: 1,
                markers: false,
            },
        },
    ];
    out.extend(c.cables.iter().enumerate().map(|(i, cable)| LegendEntry {
        label: match cable.ring_end_m {
            Some(_) => format!("cable {} at the end: anchor → ring → end", i + 1),
            None => format!("cable {} at the end", i + 1),
        },
        color: winch_color(i),
        kind: LegendKind::Line {
            dashed: false,
            width: 2,
            markers: false,
        },
    }));
    out.extend([LegendEntry {
        label: "reference path".into(),
        color: REFERENCE_COLOR,
        kind: LegendKind::Line {
            dashed: true,
            width: 2,
            markers: false,
        },
    }]);
    out.extend(c.real.iter().map(|(label, color, _)| LegendEntry {
        label: label.clone(),
        color: *color,
        kind: LegendKind::Line {
            dashed: false,
            width: 2,
            markers: false,
        },
    }));
    out.push(LegendEntry {
        label: "start".into(),
        color: RGBColor(44, 160, 44),
        kind: LegendKind::Marker(MarkerShape::Circle),
    });
    out.push(LegendEntry {
        label: "target (reference end)".into(),
        color: BLACK,
        kind: LegendKind::Marker(MarkerShape::Ring),
    });
    out.push(LegendEntry {
        label: "reached end".into(),
        color: NEGATIVE_COLOR,
        kind: LegendKind::Marker(MarkerShape::Square),
    });
    out
}

fn draw_robot<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &RobotChart,
    strokes: Strokes,
) -> DrawResult<(), DB> {
    let legend = robot_legend(c);
    let legend_w = legend_width(area, legend.iter().map(|e| e.label.clone()))?;
    let (w, _) = area.dim_in_pixel();
    let (views, legend_col) = area.split_horizontally(w.saturating_sub(legend_w));
    let halves = views.split_evenly((1, 2));
    // (axis index of horizontal, axis index of vertical, caption, labels)
    let specs = [
        (0usize, 1usize, "Top view (x-y)", "x [m]", "y [m]"),
        (0, 2, "Side view (x-z)", "x [m]", "z [m]"),
    ];
    for (view, &(ix, iy, caption, xl, yl)) in halves.iter().zip(specs.iter()) {
        let view = view.titled(caption, (FONT, 19).into_font().color(&BLACK))?;
        draw_robot_view(&view, c, (ix, iy), (xl, yl), strokes)?;
    }
    draw_legend(&legend_col, &legend, 40)
}

fn draw_robot_view<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &RobotChart,
    (ix, iy): (usize, usize),
    (x_label, y_label): (&str, &str),
    strokes: Strokes,
) -> DrawResult<(), DB> {
    let [d, s, v] = c.box_m;
    let lo = [0.0, 0.0, -v];
    let hi = [d, s, 0.0];
    // Extent: the box, anchors and paths.
    let (mut xr, mut yr) = (
        (lo[ix].min(hi[ix]), lo[ix].max(hi[ix])),
        (lo[iy].min(hi[iy]), lo[iy].max(hi[iy])),
    );
    let mut grow = |p: &[f64; 3]| {
        if p[ix].is_finite() && p[iy].is_finite() {
            xr = (xr.0.min(p[ix]), xr.1.max(p[ix]));
            yr = (yr.0.min(p[iy]), yr.1.max(p[iy]));
        }
    };
    c.anchors.iter().for_each(&mut grow);
    c.reference.iter().for_each(&mut grow);
    c.real.iter().flat_map(|r| r.2.iter()).for_each(&mut grow);
    let pad = 0.06 * (xr.1 - xr.0).max(yr.1 - yr.0).max(1e-3);
    let xr = (xr.0 - pad, xr.1 + pad);
    let yr = (yr.0 - pad, yr.1 + pad);
    let (margin, x_area, y_area) = (12u32, 50u32, 70u32);
    let (w, h) = area.dim_in_pixel();
    let (xr, yr) = equal_aspect(
        xr,
        yr,
        w.saturating_sub(2 * margin + y_area),
        h.saturating_sub(2 * margin + x_area),
    );
    let mut chart = ChartBuilder::on(area)
        .margin(margin)
        .x_label_area_size(x_area)
        .y_label_area_size(y_area)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
    let x_fmt = tick_formatter(xr.0, xr.1, 8);
    let y_fmt = tick_formatter(yr.0, yr.1, 8);
    chart
        .configure_mesh()
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .bold_line_style(BLACK.mix(0.10))
        .light_line_style(BLACK.mix(0.03))
        .draw()?;
    let pt = |p: &[f64; 3]| (p[ix], p[iy]);
    // Box outline.
    chart.draw_series(std::iter::once(Rectangle::new(
        [(lo[ix], lo[iy]), (hi[ix], hi[iy])],
        RGBColor(90, 90, 90).stroke_width(2),
    )))?;
    let finite = |p: &[f64; 3]| p.iter().all(|v| v.is_finite());
    let at = |p: &[f64; 3], off: &[f64; 3]| [p[0] + off[0], p[1] + off[1], p[2] + off[2]];
    // The cables at the start (thin grey) and at the reached end (each in
    // its winch's colour, numbered; a ring route runs anchor -> ring on the
    // carrier -> its end anchor).
    if finite(&c.start) {
        let pen = Pen::new(RGBColor(150, 150, 150), 1, false, strokes);
        if c.cables.is_empty() {
            for a in &c.anchors {
                stroke(&chart, &[pt(a), pt(&c.start)], pen)?;
            }
        }
        for cable in &c.cables {
            let b = at(&c.start, &cable.attachment_m);
            let mut route = vec![pt(&cable.anchor_m), pt(&b)];
            route.extend(cable.ring_end_m.as_ref().map(pt));
            stroke(&chart, &route, pen)?;
        }
    }
    if finite(&c.end) {
        for (i, cable) in c.cables.iter().enumerate() {
            let b = at(&c.end, &cable.attachment_m);
            let mut route = vec![pt(&cable.anchor_m), pt(&b)];
            route.extend(cable.ring_end_m.as_ref().map(pt));
            stroke(&chart, &route, Pen::new(winch_color(i), 2, false, strokes))?;
        }
    }
    for (k, (_, color, path)) in c.real.iter().enumerate() {
        let width = if k == 0 && c.real.len() > 1 { 5 } else { 3 };
        let pts: Vec<(f64, f64)> = path.iter().map(pt).collect();
        stroke(&chart, &pts, Pen::new(*color, width, false, strokes))?;
    }
    let pts: Vec<(f64, f64)> = c.reference.iter().map(pt).collect();
    stroke(&chart, &pts, Pen::new(REFERENCE_COLOR, 2, true, strokes))?;
    // Markers in pixel coordinates.
    let plot = chart.plotting_area();
    let to_px = |p: (f64, f64)| plot.map_coordinate(&p);
    let root = plot.strip_coord_spec();
    let base = root.get_base_pixel();
    let rel = |p: (i32, i32)| (p.0 - base.0, p.1 - base.1);
    for a in &c.anchors {
        if a[ix].is_finite() && a[iy].is_finite() {
            draw_marker(
                &root,
                rel(to_px(pt(a))),
                MarkerShape::Triangle,
                RGBColor(120, 120, 120),
            )?;
        }
    }
    if c.start.iter().all(|v| v.is_finite()) {
        draw_marker(
            &root,
            rel(to_px(pt(&c.start))),
            MarkerShape::Circle,
            RGBColor(44, 160, 44),
        )?;
    }
    if c.end.iter().all(|v| v.is_finite()) {
        draw_marker(
            &root,
            rel(to_px(pt(&c.end))),
            MarkerShape::Square,
            NEGATIVE_COLOR,
        )?;
    }
    if c.target.iter().all(|v| v.is_finite()) {
        draw_marker(&root, rel(to_px(pt(&c.target))), MarkerShape::Ring, BLACK)?;
    }
    // Each cable's number in a badge on its segment to the carrier, at a
    // different fraction of the way for each cable, so that cables that
    // coincide in a projection keep their numbers apart.
    if finite(&c.end) {
        let style = (FONT, 17, FontStyle::Bold)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Center));
        for (i, cable) in c.cables.iter().enumerate() {
            let (a, q) = (pt(&cable.anchor_m), pt(&at(&c.end, &cable.attachment_m)));
            let f = 0.22 + 0.16 * (i % 4) as f64;
            let p = rel(to_px((a.0 + f * (q.0 - a.0), a.1 + f * (q.1 - a.1))));
            root.draw(&Circle::new(p, 11, WHITE.filled()))?;
            root.draw(&Circle::new(p, 11, winch_color(i).stroke_width(2)))?;
            root.draw(&Text::new(format!("{}", i + 1), p, style.clone()))?;
        }
    }
    Ok(())
}

/// Piecewise-linear colour map through evenly spaced stops, `t` in `[0, 1]`.
fn colormap(stops: &[(u8, u8, u8)], t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let k = (t.floor() as usize).min(stops.len() - 2);
    let f = t - k as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (stops[k], stops[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 44, 122),
    (59, 81, 139),
    (44, 113, 142),
    (33, 144, 141),
    (39, 173, 129),
    (92, 200, 99),
    (170, 220, 50),
    (253, 231, 37),
];

const DIVERGING: [(u8, u8, u8); 5] = [
    (33, 102, 172),
    (103, 169, 207),
    (247, 247, 247),
    (239, 138, 98),
    (178, 24, 43),
];

impl HeatChart {
    /// The value range of the colour scale.
    fn value_range(&self) -> (f64, f64) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in self.values.iter().flatten().filter(|v| v.is_finite()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        match self.scale {
            HeatmapScale::Sequential => padded_range(lo, hi, 0.0),
            HeatmapScale::Diverging => {
                let a = lo.abs().max(hi.abs());
                if a.is_finite() && a > 0.0 {
                    (-a, a)
                } else {
                    (-1.0, 1.0)
                }
            }
        }
    }

    fn color(&self, v: f64, (lo, hi): (f64, f64)) -> RGBColor {
        if !v.is_finite() {
            return MISSING_COLOR;
        }
        let t = (v - lo) / (hi - lo);
        match self.scale {
            HeatmapScale::Sequential => colormap(&VIRIDIS, t),
            HeatmapScale::Diverging => colormap(&DIVERGING, t),
        }
    }
}

/// Cell edges around strictly increasing centres.
fn cell_edges(c: &[f64]) -> Vec<f64> {
    if c.len() == 1 {
        let half = if c[0] != 0.0 { 0.05 * c[0].abs() } else { 0.5 };
        return vec![c[0] - half, c[0] + half];
    }
    let mut e = Vec::with_capacity(c.len() + 1);
    e.push(c[0] - 0.5 * (c[1] - c[0]));
    e.extend(c.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    e.push(c[c.len() - 1] + 0.5 * (c[c.len() - 1] - c[c.len() - 2]));
    e
}

fn draw_heatmap<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &HeatChart,
    strokes: Strokes,
) -> DrawResult<(), DB> {
    let any_missing = c.values.iter().flatten().any(|v| !v.is_finite());
    let mut legend: Vec<LegendEntry> = c
        .overlay
        .iter()
        .enumerate()
        .map(|(k, (label, _))| LegendEntry {
            label: label.clone(),
            color: overlay_color(k),
            kind: LegendKind::Line {
                dashed: false,
                width: 2,
                markers: false,
            },
        })
        .collect();
    if let Some(m) = &c.mark {
        legend.push(LegendEntry {
            label: m.label.clone(),
            color: MARK_COLOR,
            kind: LegendKind::Marker(MarkerShape::Cross),
        });
    }
    if any_missing {
        legend.push(LegendEntry {
            label: "no value (failed or missing)".into(),
            color: MISSING_COLOR,
            kind: LegendKind::Patch(1.0),
        });
    }
    let legend_w = legend_width(area, legend.iter().map(|e| e.label.clone()))?.max(200);
    let (w, h) = area.dim_in_pixel();
    let (main, side) = area.split_horizontally(w.saturating_sub(legend_w));
    let legend_h = (legend.len() as u32 * LEGEND_ROW as u32 + 30).min(h / 2);
    let (bar_area, legend_area) = side.split_vertically(h.saturating_sub(legend_h));

    let xe = cell_edges(&c.xs);
    let ye = cell_edges(&c.ys);
    let (x0, x1) = (xe[0], xe[xe.len() - 1]);
    let (y0, y1) = (ye[0], ye[ye.len() - 1]);
    let mut chart = ChartBuilder::on(&main)
        .margin_top(12)
        .margin_bottom(8)
        .margin_left(8)
        .margin_right(16)
        .x_label_area_size(58)
        .y_label_area_size(88)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let x_fmt = tick_formatter(x0, x1, 10);
    let y_fmt = tick_formatter(y0, y1, 10);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(10)
        .y_labels(10)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .x_desc(c.x_label.as_str())
        .y_desc(c.y_label.as_str())
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .draw()?;
    let range = c.value_range();
    chart.draw_series(c.values.iter().enumerate().flat_map(|(iy, row)| {
        let (xe, ye) = (&xe, &ye);
        row.iter().enumerate().map(move |(ix, &v)| {
            Rectangle::new(
                [(xe[ix], ye[iy]), (xe[ix + 1], ye[iy + 1])],
                c.color(v, range).filled(),
            )
        })
    }))?;
    for (k, (_, pts)) in c.overlay.iter().enumerate() {
        for seg in finite_segments(pts.iter().copied()) {
            // A white halo keeps the line visible on any colour.
            stroke(&chart, &seg, Pen::new(WHITE, 6, false, strokes))?;
            stroke(&chart, &seg, Pen::new(overlay_color(k), 2, false, strokes))?;
        }
    }

    if let Some(m) = &c.mark {
        let (mx, my) = (m.x, m.y.unwrap_or(f64::NAN));
        if (x0..=x1).contains(&mx) && (y0..=y1).contains(&my) {
            let plot = chart.plotting_area();
            let p = plot.map_coordinate(&(mx, my));
            let root = plot.strip_coord_spec();
            let base = root.get_base_pixel();
            draw_marker(
                &root,
                (p.0 - base.0, p.1 - base.1),
                MarkerShape::Cross,
                MARK_COLOR,
            )?;
        }
    }

    // Colour bar.
    let (lo, hi) = range;
    draw_colour_bar(
        &bar_area,
        (lo, hi),
        c.colorbar_label.as_str(),
        20,
        200,
        |v| c.color(v, range),
    )?;
    draw_legend(&legend_area, &legend, 0)
}

/// A vertical colour bar in `area`: about 40 px wide at its left, the
/// values `lo..hi` labelled to its right with `label`, `steps` bands each
/// filled with `color` of the band's middle value, framed in black.
fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (lo, hi): (f64, f64),
    label: &str,
    margin_bottom: u32,
    steps: usize,
    color: impl Fn(f64) -> RGBColor,
) -> DrawResult<(), DB> {
    let bar_margin_right = area.dim_in_pixel().0.saturating_sub(12 + 110 + 40).max(8);
    let mut bar = ChartBuilder::on(area)
        .margin_top(12)
        .margin_bottom(margin_bottom)
        .margin_left(12)
        .margin_right(bar_margin_right)
        .x_label_area_size(0)
        .right_y_label_area_size(110)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    let b_fmt = tick_formatter(lo, hi, 8);
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .set_all_tick_mark_size(6)
        .y_labels(8)
        .y_label_formatter(&b_fmt)
        .y_desc(label)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .draw()?;
    bar.draw_series((0..steps).map(|k| {
        let a = lo + (hi - lo) * k as f64 / steps as f64;
        let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], color(0.5 * (a + b)).filled())
    }))?;
    bar.draw_series(std::iter::once(Rectangle::new(
        [(0.0, lo), (1.0, hi)],
        BLACK.stroke_width(1),
    )))?;
    Ok(())
}

fn overlay_color(k: usize) -> RGBColor {
    [BLACK, RGBColor(214, 39, 40), RGBColor(148, 103, 189)][k % 3]
}

// ---------------------------------------------------------------------------
// Synthetic data
// ---------------------------------------------------------------------------

/// Synthetic traces from analytic functions, for tests, the `figures_demo`
/// example and smoke checks of the plotting code. Not physics.
pub mod synthetic {
    use cprrm::sim::{Sample, Trace};
    use cprrm::winch::Region;
    use std::f64::consts::PI;

    use super::RobotSketch;

    /// Trapezoidal profile normalised to `[0, 1]` over `[0, t_end]`, with
    /// acceleration phases of `t_acc`: position and rate.
    fn trapezoid(t: f64, t_end: f64, t_acc: f64) -> (f64, f64) {
        let t = t.clamp(0.0, t_end);
        let v = 1.0 / (t_end - t_acc);
        let a = v / t_acc;
        if t < t_acc {
            (0.5 * a * t * t, a * t)
        } else if t < t_end - t_acc {
            (0.5 * a * t_acc * t_acc + v * (t - t_acc), v)
        } else {
            let r = t_end - t;
            (1.0 - 0.5 * a * r * r, a * r)
        }
    }

    /// A trace of `n` samples over 6.3 s: a straight-line move with a
    /// trapezoidal speed profile, small tracking errors, winches that pass
    /// through `con` and `smvar` arcs, and a short interval where cable 3's
    /// tension is negative (around t = 3.1 s).
    ///
    /// # Panics
    /// If `n < 2`.
    pub fn trace(n: usize) -> Trace {
        assert!(n >= 2, "a synthetic trace needs at least two samples");
        let t_end = 6.3;
        let p0 = [0.35, 0.30, -0.55];
        let p1 = [0.70, 0.65, -0.30];
        let theta0 = [21.0, 30.0, 38.0];
        let dtheta = [9.0, -7.0, 5.0];
        let (r0, c, g) = (0.018, 0.0004, 0.12);
        let samples = (0..n)
            .map(|k| {
                let t = t_end * k as f64 / (n - 1) as f64;
                let (sg, dsg) = trapezoid(t, t_end, 1.0);
                let (sr, dsr) = trapezoid(t - 0.04, t_end, 1.0);
                let err = 2e-3 * (-t).exp() * (7.0 * t).sin();
                let derr = 2e-3 * (-t).exp() * (7.0 * (7.0 * t).cos() - (7.0 * t).sin());
                let mut s = Sample {
                    t,
                    orientation: None,
                    p: [0.0; 3],
                    p_ref: [0.0; 3],
                    v: [0.0; 3],
                    v_ref: [0.0; 3],
                    vc: 0.0,
                    vc_ref: 0.0,
                    theta: vec![0.0; 3].into(),
                    theta_ref: vec![0.0; 3].into(),
                    omega: vec![0.0; 3].into(),
                    omega_ref: vec![0.0; 3].into(),
                    u: vec![0.0; 3].into(),
                    i: vec![0.0; 3].into(),
                    m: vec![0.0; 3].into(),
                    m_ref: vec![0.0; 3].into(),
                    tension: vec![0.0; 3].into(),
                    r: vec![0.0; 3].into(),
                    dr_dt: vec![0.0; 3].into(),
                    lw: vec![0.0; 3].into(),
                    dlw_dt: vec![0.0; 3].into(),
                    gamma: vec![0.0; 3].into(),
                    region: vec![Region::Con; 3].into(),
                };
                for a in 0..3 {
                    let d = p1[a] - p0[a];
                    s.p_ref[a] = p0[a] + d * sg;
                    s.v_ref[a] = d * dsg;
                    s.p[a] = p0[a] + d * sr + err * (a as f64 + 1.0) / 3.0;
                    s.v[a] = d * dsr + derr * (a as f64 + 1.0) / 3.0;

                    s.theta_ref[a] = theta0[a] + dtheta[a] * sg;
                    s.omega_ref[a] = dtheta[a] * dsg;
                    s.theta[a] = theta0[a] + dtheta[a] * sr + 5.0 * err;
                    s.omega[a] = dtheta[a] * dsr + 5.0 * derr;

                    // Two-cylinder drum: even arcs con, odd arcs smvar.
                    let u = s.theta[a];
                    let j = (u / PI).floor();
                    let phi = u - j * PI;
                    let (r, dr) = if (j as i64) % 2 == 0 {
                        s.region[a] = Region::Con;
                        (r0 + j * c, 0.0)
                    } else {
                        s.region[a] = Region::Smvar;
                        (r0 + (j - 1.0) * c + c * (1.0 - phi.cos()), c * phi.sin())
                    };
                    s.r[a] = r;
                    s.dr_dt[a] = dr * s.omega[a];
                    s.gamma[a] = (r / g).asin();
                    s.lw[a] = (g * g - r * r).sqrt();
                    s.dlw_dt[a] = -r / s.lw[a] * s.dr_dt[a];

                    s.m_ref[a] = 0.25 + 0.05 * a as f64 + 0.02 * dsg;
                    s.m[a] = s.m_ref[a] + 0.03 * (-2.0 * t).exp() * (25.0 * t).sin();
                    s.u[a] = 2.0 * s.omega[a] + 4.0 * s.m[a] + 0.5 * (a as f64 - 1.0);
                    s.i[a] = 0.4 * s.m[a] + 0.02 * s.omega[a];
                    s.tension[a] = 12.0 + 4.0 * a as f64 + 3.0 * (1.3 * t + a as f64).sin();
                }
                // Cable 3 goes slack-negative for a moment.
                s.tension[2] -= 25.0 * (-((t - 3.1) / 0.12).powi(2)).exp();
                s.vc = (s.v[0].powi(2) + s.v[1].powi(2) + s.v[2].powi(2)).sqrt();
                s.vc_ref = (s.v_ref[0].powi(2) + s.v_ref[1].powi(2) + s.v_ref[2].powi(2)).sqrt();
                s
            })
            .collect();
        Trace { samples }
    }

    /// The robot of the synthetic trace: a 1.0 x 0.9 x 0.8 m box with the
    /// four hanging points at its upper corners, the paper's three cables
    /// (cable 1 through the ring), rigid, and a 12 V rating.
    pub fn sketch() -> RobotSketch {
        let (d, s, v) = (1.0, 0.9, 0.8);
        let cable = |a: [f64; 3], ring: Option<[f64; 3]>| super::SketchCable {
            anchor_m: a,
            ring_end_m: ring,
            attachment_m: [0.0; 3],
        };
        RobotSketch {
            box_m: [d, s, v],
            anchors: vec![[0.0, 0.0, 0.0], [0.0, s, 0.0], [d, 0.0, 0.0], [d, s, 0.0]],
            cables: vec![
                cable([0.0, 0.0, 0.0], Some([0.0, s, 0.0])),
                cable([d, 0.0, 0.0], None),
                cable([d, s, 0.0], None),
            ],
            rated_voltage_v: 12.0,
            elastic: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::scratch_dir;

    fn assert_svg(path: &Path) {
        let text = std::fs::read_to_string(path).unwrap();
        let head = text.trim_start();
        assert!(
            head.starts_with("<svg") || head.starts_with("<?xml"),
            "{} does not start like an SVG",
            path.display()
        );
        assert!(text.contains("</svg>"), "{} is not closed", path.display());
    }

    fn assert_png(path: &Path) {
        let bytes = std::fs::read(path).unwrap();
        assert!(
            bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
            "{} is not a PNG",
            path.display()
        );
        assert!(
            bytes.len() > 5_000,
            "{} is suspiciously small",
            path.display()
        );
    }

    #[test]
    fn all_run_figures_are_written_as_svg_and_png() {
        let trace = synthetic::trace(2000);
        // Precondition: the trace exercises the shading.
        assert!(trace
            .samples
            .iter()
            .any(|s| s.region.contains(&Region::Smvar)));
        assert!(trace
            .samples
            .iter()
            .any(|s| s.tension.iter().any(|&t| t < 0.0)));
        let dir = scratch_dir("figures");
        let runs = [Run {
            label: "synthetic",
            trace: &trace,
        }];
        let figs = write_run_figures(&dir, &runs, &synthetic::sketch()).unwrap();
        assert_eq!(figs.len(), 17);
        let numbers: Vec<u32> = figs.iter().map(|f| f.number.unwrap()).collect();
        assert_eq!(numbers, (3..=19).collect::<Vec<_>>());
        for f in &figs {
            assert!(f.stem.starts_with(&format!("fig{:02}_", f.number.unwrap())));
            assert_svg(&f.svg);
            assert_png(&f.png);
        }
        // Only the figures are left in the directory: no temporary files.
        let count = std::fs::read_dir(&dir).unwrap().count();
        assert_eq!(count, 2 * figs.len());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn figures_render_to_bytes_as_the_files_show_them() {
        let trace = synthetic::trace(300);
        let runs = [Run {
            label: "synthetic",
            trace: &trace,
        }];
        let dir = scratch_dir("bytes");
        let files = write_run_figures(&dir, &runs, &synthetic::sketch()).unwrap();
        let svg = render_run_figures(&runs, &synthetic::sketch(), Format::Svg).unwrap();
        assert_eq!(svg.len(), files.len());
        for ((stem, bytes), f) in svg.iter().zip(&files) {
            assert_eq!(stem, &f.stem);
            assert_eq!(bytes, &std::fs::read(&f.svg).unwrap(), "{stem}");
        }
        let png = render_run_figures(&runs, &synthetic::sketch(), Format::Png).unwrap();
        for (stem, bytes) in &png {
            assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{stem}");
            assert!(bytes.len() > 5_000, "{stem}");
        }
        assert_eq!(Format::parse("PNG").unwrap(), Format::Png);
        assert!(Format::parse("pdf").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn comparison_of_two_runs_and_nan_samples() {
        let a = synthetic::trace(500);
        let mut b = synthetic::trace(400);
        for s in &mut b.samples[100..120] {
            s.theta[0] = f64::NAN;
            s.p[1] = f64::NAN;
        }
        let dir = scratch_dir("compare");
        let runs = [
            Run {
                label: "exact",
                trace: &a,
            },
            Run {
                label: "paper",
                trace: &b,
            },
        ];
        let figs = write_run_figures(&dir, &runs, &synthetic::sketch()).unwrap();
        assert_eq!(figs.len(), 17);
        let svg = std::fs::read_to_string(&figs[2].svg).unwrap();
        assert!(svg.contains("exact") && svg.contains("paper"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn empty_trace_and_no_runs_are_errors() {
        let dir = scratch_dir("empty");
        let empty = Trace::default();
        let err = write_run_figures(
            &dir,
            &[Run {
                label: "nothing",
                trace: &empty,
            }],
            &synthetic::sketch(),
        )
        .unwrap_err();
        assert!(format!("{err:#}").contains("nothing"));
        assert!(write_run_figures(&dir, &[], &synthetic::sketch()).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn constant_signal_gets_a_padded_range() {
        assert_eq!(padded_range(0.0, 0.0, 0.05), (-1.0, 1.0));
        let (lo, hi) = padded_range(0.018, 0.018, 0.05);
        assert!(lo < 0.018 && hi > 0.018 && hi - lo > 1e-4);
        assert_eq!(
            padded_range(f64::INFINITY, f64::NEG_INFINITY, 0.1),
            (-1.0, 1.0)
        );
    }

    #[test]
    fn decimation_keeps_extremes_and_ends() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|k| {
                (
                    k as f64,
                    if k == 4321 {
                        50.0
                    } else {
                        (k as f64 * 0.01).sin()
                    },
                )
            })
            .collect();
        let d = decimate(pts.clone());
        assert!(d.len() <= MAX_POINTS);
        assert_eq!(d.first(), pts.first());
        assert_eq!(d.last(), pts.last());
        assert!(d.contains(&(4321.0, 50.0)));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "x order kept");
    }

    #[test]
    fn simplify_drops_collinear_points_and_keeps_corners() {
        let mut pts: Vec<(f64, f64)> = (0..=100).map(|k| (k as f64, 0.0)).collect();
        pts.extend((1..=100).map(|k| (100.0, k as f64)));
        let s = simplify(&pts, 1.0, 1.0, 0.25);
        assert_eq!(s, vec![(0.0, 0.0), (100.0, 0.0), (100.0, 100.0)]);
        // A curve keeps enough points to stay within the tolerance.
        let curve: Vec<(f64, f64)> = (0..1000)
            .map(|k| (k as f64 * 0.001, (k as f64 * 0.01).sin()))
            .collect();
        let s = simplify(&curve, 700.0, 100.0, 0.25);
        assert!(s.len() > 20 && s.len() < 300, "{}", s.len());
    }

    #[test]
    fn intervals_find_runs_of_a_predicate() {
        let trace = synthetic::trace(631);
        let neg = intervals(&trace, |s| s.tension[2] < 0.0);
        assert_eq!(neg.len(), 1);
        let (a, b) = neg[0];
        assert!(a < 3.1 && b > 3.1 && b - a < 0.5, "{a} {b}");
    }

    #[test]
    fn tick_labels_are_short() {
        let f = tick_formatter(0.0, 6.3, 10);
        assert_eq!(f(&0.5), "0.5");
        assert_eq!(f(&2.0), "2");
        let f = tick_formatter(-2e-4, 3e-4, 6);
        assert_eq!(f(&1.5e-4), "1.5e-4");
        let f = tick_formatter(0.0178, 0.0232, 6);
        assert_eq!(f(&0.019), "0.019");
    }

    #[test]
    fn heatmap_with_missing_cells_and_overlay() {
        let dir = scratch_dir("heatmap");
        let xs: Vec<f64> = (0..20).map(|k| 0.05 * k as f64).collect();
        let ys: Vec<f64> = (0..15).map(|k| 0.06 * k as f64).collect();
        let values: Vec<Vec<f64>> = ys
            .iter()
            .map(|&y| {
                xs.iter()
                    .map(|&x| if x > 0.8 && y > 0.6 { f64::NAN } else { x - y })
                    .collect()
            })
            .collect();
        let overlay = vec![("path".to_string(), vec![(0.1, 0.1), (0.7, 0.5)])];
        for scale in [HeatmapScale::Sequential, HeatmapScale::Diverging] {
            let fig = heatmap(
                &dir,
                "map",
                "Minimum tension",
                "x [m]",
                "y [m]",
                &xs,
                &ys,
                &values,
                "min T [N]",
                &overlay,
                scale,
            )
            .unwrap();
            assert_eq!(fig.number, None);
            assert_svg(&fig.svg);
            assert_png(&fig.png);
        }
        // All cells missing still renders.
        let nan = vec![vec![f64::NAN; 2]; 1];
        heatmap(
            &dir,
            "nan",
            "All failed",
            "x",
            "y",
            &[0.0, 1.0],
            &[0.0],
            &nan,
            "v",
            &[],
            HeatmapScale::Sequential,
        )
        .unwrap();
        // Shape mismatch is an error that says so.
        let err = heatmap(
            &dir,
            "bad",
            "Bad",
            "x",
            "y",
            &[0.0, 1.0],
            &[0.0],
            &[vec![1.0]],
            "v",
            &[],
            HeatmapScale::Sequential,
        )
        .unwrap_err();
        assert!(err.to_string().contains("row 0"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn line_plot_writes_both_formats_and_rejects_empty_data() {
        let dir = scratch_dir("line");
        let series = vec![
            (
                "a".to_string(),
                vec![(1.0, 2.0), (2.0, f64::NAN), (3.0, 1.0)],
            ),
            ("b".to_string(), vec![(1.0, 1.5), (2.0, 1.7), (3.0, 1.9)]),
        ];
        let fig = line_plot(&dir, "sweep", "Sweep", "k [-]", "e [m]", &series).unwrap();
        assert_svg(&fig.svg);
        assert_png(&fig.png);
        let empty = vec![("a".to_string(), vec![(f64::NAN, 1.0)])];
        assert!(line_plot(&dir, "empty", "Empty", "x", "y", &empty).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Regression: in fig05, fig07, fig08 and fig10 the dashed references
    /// were drawn before later components' real lines, and in a darker shade
    /// of the same colour, so the real lines hid them.
    #[test]
    fn references_are_drawn_last_in_a_contrasting_colour() {
        let trace = synthetic::trace(300);
        let runs = [Run {
            label: "synthetic",
            trace: &trace,
        }];
        let jobs = run_jobs(&runs, &synthetic::sketch()).unwrap();
        let mut checked = 0;
        for job in &jobs {
            let Chart::Panels(c) = &job.chart else {
                continue;
            };
            for p in &c.panels {
                let first_dashed = p.lines.iter().position(|l| l.dashed);
                let last_solid = p.lines.iter().rposition(|l| !l.dashed);
                if let (Some(d), Some(r)) = (first_dashed, last_solid) {
                    assert!(r < d, "{}: a real line is drawn over a reference", job.stem);
                    checked += 1;
                }
                for l in p.lines.iter().filter(|l| l.dashed) {
                    assert_eq!(l.color, REFERENCE_COLOR, "{}", job.stem);
                    assert!(
                        p.lines
                            .iter()
                            .filter(|m| !m.dashed)
                            .all(|m| m.color != l.color),
                        "{}",
                        job.stem
                    );
                }
            }
        }
        // Figures 3, 5, 7, 8, 10 and 11 have references.
        assert!(
            checked >= 6,
            "precondition: {checked} panels with references"
        );
    }

    /// Ink columns of `text` drawn at x = 20 by a backend.
    fn ink_columns(text: &str, fix: bool) -> Vec<u32> {
        register_fonts();
        let (w, h) = (300u32, 80u32);
        let mut rgb = vec![255u8; (w * h * 3) as usize];
        {
            let style = (FONT, 40)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Left, VPos::Top));
            let bitmap = BitMapBackend::with_buffer(&mut rgb, (w, h));
            if fix {
                let root = GlyphFix(bitmap).into_drawing_area();
                root.draw_text(text, &style, (20, 10)).unwrap();
                root.present().unwrap();
            } else {
                let root = bitmap.into_drawing_area();
                root.draw_text(text, &style, (20, 10)).unwrap();
                root.present().unwrap();
            }
        }
        (0..w)
            .filter(|&x| (0..h).any(|y| rgb[((y * w + x) * 3) as usize] < 128))
            .collect()
    }

    /// Regression: PNG text read "Figure 1 2." and "0.01 82": plotters'
    /// ab_glyph backend drops each glyph's left bearing.
    #[test]
    fn png_text_keeps_each_glyphs_left_bearing() {
        use ab_glyph::{Font as _, ScaleFont as _};
        let font = &glyph_fonts().0;
        let scaled = font.as_scaled(40.0);
        let one = scaled.glyph_id('1');
        let lsb = scaled.h_side_bearing(one);
        // Precondition: '1' has a wide left bearing (the gap before it).
        assert!(lsb > 3.0, "{lsb}");
        let ours = ink_columns("1", true);
        // (within a pixel: anti-aliased edges)
        let start = ours[0] as f32;
        assert!(
            (start - (20.0 + lsb)).abs() <= 1.0,
            "ink at {start}, bearing {lsb}"
        );
        // "11": the two strokes are one advance apart, as the font says.
        let two = ink_columns("11", true);
        let second = two
            .windows(2)
            .find(|p| p[1] > p[0] + 1)
            .map(|p| p[1])
            .unwrap();
        let advance = scaled.h_advance(one);
        assert!(((second - ours[0]) as f32 - advance).abs() <= 1.0);
        // plotters' own drawing starts the ink at the pen (the bug fixed).
        let plain = ink_columns("1", false)[0] as f32;
        assert!(
            plain <= 21.0 && start - plain > 2.0,
            "plotters {plain}, ours {start}"
        );
        // "0.0182": every gap between glyphs is narrower than a digit.
        let cols = ink_columns("0.0182", true);
        let gaps: Vec<u32> = cols
            .windows(2)
            .map(|p| p[1] - p[0] - 1)
            .filter(|&g| g > 0)
            .collect();
        assert_eq!(gaps.len(), 5, "six glyphs apart: {gaps:?}");
        assert!(gaps.iter().all(|&g| (g as f32) < 0.4 * advance), "{gaps:?}");
    }

    /// Regression: the robot view drew four anonymous hanging points and
    /// cables for a 3-cable robot, and no target.
    #[test]
    fn robot_view_names_each_cable_the_ring_route_and_the_target() {
        let trace = synthetic::trace(300);
        let runs = [Run {
            label: "synthetic",
            trace: &trace,
        }];
        let chart = robot_chart(&runs, &synthetic::sketch());
        assert_eq!(chart.cables.len(), 3);
        let labels: Vec<String> = robot_legend(&chart).into_iter().map(|e| e.label).collect();
        assert!(
            labels
                .iter()
                .any(|l| l.starts_with("cable 1") && l.contains("ring")),
            "{labels:?}"
        );
        assert!(
            labels.iter().any(|l| l == "cable 3 at the end"),
            "{labels:?}"
        );
        assert!(!labels.iter().any(|l| l.starts_with("cable 4")));
        assert!(labels.iter().any(|l| l.starts_with("target")));
        let last_ref = trace.samples.last().unwrap().p_ref;
        assert_eq!(chart.target, last_ref);
        assert_ne!(chart.target, chart.end, "precondition: the carrier lags");
        let svg = render_svg(&run_jobs(&runs, &synthetic::sketch()).unwrap()[16]).unwrap();
        for n in [
            "cable 1 at the end",
            "target (reference end)",
            "reached end",
        ] {
            assert!(svg.contains(n), "{n}");
        }
    }

    /// Regression: with elastic cables the slack intervals (T = 0) were not
    /// shaded in the tension figure.
    #[test]
    fn elastic_slack_intervals_are_shaded() {
        let mut trace = synthetic::trace(631);
        for s in &mut trace.samples {
            s.tension[2] = s.tension[2].max(0.0);
        }
        let runs = [Run {
            label: "elastic",
            trace: &trace,
        }];
        let rigid = tension_panels(&runs, false);
        assert!(
            rigid[0].bands.is_empty(),
            "precondition: no negative tension"
        );
        let elastic = tension_panels(&runs, true);
        let band = elastic[0]
            .bands
            .iter()
            .find(|b| b.label.starts_with("cable 3 slack"));
        let band = band.expect("cable 3's slack is shaded");
        assert_eq!(band.intervals.len(), 1);
        let (a, b) = band.intervals[0];
        assert!(a < 3.1 && b > 3.1, "{a} {b}");
        assert_eq!(band.color, winch_color(2));
    }

    #[test]
    fn key_units_come_from_the_suffix() {
        let u = |k: &str| key_unit(k);
        assert_eq!(u("trajectory.v_max_m_per_s").as_deref(), Some("m/s"));
        assert_eq!(u("motor.rated_voltage_v").as_deref(), Some("V"));
        assert_eq!(u("winch[2].r0_m").as_deref(), Some("m"));
        assert_eq!(u("trajectory.ramp_s").as_deref(), Some("s"));
        assert_eq!(u("cable.ea_n").as_deref(), Some("N"));
        assert_eq!(u("workspace.s_m").as_deref(), Some("m"));
        assert_eq!(u("carrier.gravity_m_per_s2").as_deref(), Some("m/s²"));
        assert_eq!(u("gear.drum_inertia_kg_m2").as_deref(), Some("kg m²"));
        assert_eq!(
            u("motor.viscous_friction_nm_s_per_rad").as_deref(),
            Some("N m s/rad")
        );
        assert_eq!(
            u("motor.torque_constant_nm_per_a").as_deref(),
            Some("N m/A")
        );
        assert_eq!(u("motor.resistance_ohm").as_deref(), Some("Ω"));
        assert_eq!(u("controller.kp").as_deref(), Some("V/rad"));
        assert_eq!(u("controller.kd").as_deref(), Some("V s/rad"));
        assert_eq!(u("controller.kp_task_per_s2").as_deref(), Some("1/s²"));
        assert_eq!(u("winch.kind"), None);
        assert_eq!(u("simulation.rtol"), None);
        assert_eq!(key_axis_label("winch.layers"), "winch.layers");
        assert_eq!(key_axis_label("motor.u_max_v"), "motor.u_max_v [V]");
    }

    #[test]
    fn key_values_are_read_from_a_serialized_scenario() {
        let v = serde_json::json!({
            "controller": {"kp": 75.5, "kind": "pid"},
            "winch": [{"r0_m": 0.0164}, {"r0_m": 0.0164}, {"r0_m": 0.02}],
            "motor": {"u_max_v": 12}
        });
        assert_eq!(key_value(&v, "controller.kp"), Some(75.5));
        assert_eq!(key_value(&v, "motor.u_max_v"), Some(12.0));
        assert_eq!(key_value(&v, "winch[3].r0_m"), Some(0.02));
        assert_eq!(key_value(&v, "winch[1].r0_m"), Some(0.0164));
        assert_eq!(key_value(&v, "winch.r0_m"), None, "items differ");
        assert_eq!(key_value(&v, "winch[0].r0_m"), None);
        assert_eq!(key_value(&v, "winch[9].r0_m"), None);
        assert_eq!(key_value(&v, "controller.kind"), None);
        assert_eq!(key_value(&v, "controller.nope"), None);
    }

    #[test]
    fn design_marks_are_drawn_and_named() {
        let dir = scratch_dir("marks");
        let series = vec![("a".to_string(), vec![(50.0, 2.0), (60.0, 1.0), (70.0, 1.5)])];
        let mark = DesignMark {
            label: "paper design point (controller.kp = 75.5)".into(),
            x: 75.5,
            y: Some(0.9),
        };
        let fig = line_plot_with_mark(
            &dir,
            "sweep",
            "Sweep",
            &key_axis_label("controller.kp"),
            "e [mm]",
            &series,
            Some(&mark),
        )
        .unwrap();
        let svg = std::fs::read_to_string(&fig.svg).unwrap();
        assert!(svg.contains("paper design point (controller.kp = 75.5)"));
        let xs = [50.0, 60.0, 70.0, 80.0];
        let ys = [0.5, 0.9, 1.3];
        let values = vec![vec![1.0; 4]; 3];
        let fig = heatmap_with_mark(
            &dir,
            "map",
            "Map",
            "kp",
            "kd [-]",
            &xs,
            &ys,
            &values,
            "e",
            &[],
            HeatmapScale::Sequential,
            Some(&mark),
        )
        .unwrap();
        let svg = std::fs::read_to_string(&fig.svg).unwrap();
        assert!(svg.contains("paper design point"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
