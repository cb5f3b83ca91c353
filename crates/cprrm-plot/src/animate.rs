//! The robot in motion: an animation of a run, as a self-contained HTML
//! fragment (canvas, inline script and data; no network) for `report.html`
//! and `cprrm animate`, and as an animated GIF for slides.
//!
//! The robot ([`Robot`]: the box, the frame anchors, the routes with the
//! CPRRM's ring route, the attachments) comes from the model's
//! [`Geometry`]; the motion ([`Motion`]) from the trace's columns, read by
//! name: `t`, `x`, `y`, `z`, `x_ref`, `y_ref`, `z_ref`, and for a 6-DOF
//! platform `a`, `b`, `c` (and `a_ref`, `b_ref`, `c_ref` when present),
//! `R = Rx(a) Ry(b) Rz(c)`. Cable `i` runs from its anchor `a_i` to its
//! platform point `p + R b_i` (and on to `a_i'` for a ring route), the
//! same points [`Animation::cable_ends_at`] computes, which is what the
//! browser test compares against the page.
//!
//! The page draws the frame, the numbered cables, the carrier (a dot) or
//! the platform (the box spanned by its attachments, in its orientation),
//! the reference path (dashed) and the path so far, with a time slider,
//! play/pause and a projection to choose: top (x-y), side (x-z), front
//! (y-z) or a 3-D orbit (drag to turn). A URL fragment `#t=3&view=side`
//! seeks to `t` \[s\] and pauses. After each frame the page writes what it
//! drew (time, pose, every cable's end points \[m\], and where the canvas
//! sits on the page with its scale) as JSON into
//! `<pre id="cprrm-anim-state">`, and any script error into
//! `<pre id="cprrm-anim-errors">`.

use std::fmt::Write as _;

use anyhow::{anyhow, bail, Context, Result};
use cprrm::geometry::Geometry;
use cprrm_scenario::{PatternKind, Scenario};
use nalgebra::{Matrix3, Vector3};
use plotters::prelude::*;

use crate::figures::{register_fonts, GlyphFix};

/// Most frames kept in the page's data (the trace is thinned to at most
/// this many samples, evenly, keeping the last).
pub const MAX_FRAMES: usize = 2000;

/// One cable of a [`Robot`]: its route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnimatedCable {
    /// Frame anchor `a_i` \[m\] (world frame).
    pub anchor_m: [f64; 3],
    /// Ring route: the second anchor `a_i'` \[m\] where the cable ends.
    pub ring_end_m: Option<[f64; 3]>,
    /// Attachment `b_i` \[m\] in the platform frame (for a point mass, an
    /// offset from the carrier point).
    pub attachment_m: [f64; 3],
}

/// The robot as drawn: its box, its cables and whether it is a 6-DOF
/// platform (then the attachments turn with the trace's `a, b, c`).
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Lower corner of the workspace box \[m\].
    pub box_lower_m: [f64; 3],
    /// Upper corner of the workspace box \[m\].
    pub box_upper_m: [f64; 3],
    /// The cables, cable `i` at index `i - 1`.
    pub cables: Vec<AnimatedCable>,
    /// `3R3T`: a rigid platform whose orientation the trace carries.
    pub platform: bool,
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl Robot {
    /// The robot of a geometry (`platform`: a `3R3T` body).
    pub fn from_geometry(g: &Geometry, platform: bool) -> Self {
        Self {
            box_lower_m: arr(&g.lower()),
            box_upper_m: arr(&g.upper()),
            cables: g
                .routes()
                .iter()
                .map(|r| AnimatedCable {
                    anchor_m: arr(&r.anchor_m),
                    ring_end_m: r.ring_end_m.as_ref().map(arr),
                    attachment_m: arr(&r.attachment_m),
                })
                .collect(),
            platform,
        }
    }

    /// The robot of a scenario, 3T or 3R3T, as the simulation builds it.
    ///
    /// # Errors
    /// The scenario's own one-line error (naming the key) if it does not
    /// build.
    pub fn of_scenario(sc: &Scenario) -> Result<Self> {
        Ok(match sc.robot.pattern {
            PatternKind::T3 => Self::from_geometry(&sc.build()?.dynamics.kin.geometry, false),
            PatternKind::R3T3 => Self::from_geometry(&sc.platform_robot()?.kin.geometry, true),
        })
    }
}

/// The motion of a run, from its trace columns (by name).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Motion {
    /// Times \[s\], increasing.
    pub t: Vec<f64>,
    /// Carrier or platform reference point \[m\].
    pub position_m: Vec<[f64; 3]>,
    /// Its reference \[m\].
    pub position_ref_m: Vec<[f64; 3]>,
    /// Orientation `(a, b, c)` \[rad\], `R = Rx(a) Ry(b) Rz(c)`; `None` for
    /// a point mass.
    pub angles_rad: Option<Vec<[f64; 3]>>,
    /// The reference orientation \[rad\], when the trace has it.
    pub angles_ref_rad: Option<Vec<[f64; 3]>>,
}

impl Motion {
    /// The motion from named columns. `t`, `x`, `y`, `z`, `x_ref`, `y_ref`,
    /// `z_ref` are required; `a`, `b`, `c` (all three or none) and `a_ref`,
    /// `b_ref`, `c_ref` are read when present. Other columns are ignored.
    ///
    /// # Errors
    /// A missing column, columns of different lengths, no sample, a
    /// non-finite value or times that do not increase, naming the column.
    pub fn from_columns<'a>(
        columns: impl IntoIterator<Item = (&'a str, &'a [f64])>,
    ) -> Result<Self> {
        let cols: Vec<(&str, &[f64])> = columns.into_iter().collect();
        let get = |name: &str| cols.iter().find(|(n, _)| *n == name).map(|(_, v)| *v);
        let need =
            |name: &str| get(name).ok_or_else(|| anyhow!("the trace has no column `{name}`"));
        let t = need("t")?;
        if t.is_empty() {
            bail!("the trace has no samples");
        }
        let len = t.len();
        let check = |name: &str, v: &[f64]| -> Result<()> {
            if v.len() != len {
                bail!(
                    "trace column `{name}` has {} values, `t` has {len}",
                    v.len()
                );
            }
            if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                bail!(
                    "trace column `{name}` is not finite at row {} ({})",
                    k + 1,
                    v[k]
                );
            }
            Ok(())
        };
        check("t", t)?;
        if let Some(k) = t.windows(2).position(|w| !(w[1] > w[0])) {
            bail!(
                "trace column `t` does not increase at row {} ({} after {})",
                k + 2,
                t[k + 1],
                t[k]
            );
        }
        let triple = |names: [&str; 3], required: bool| -> Result<Option<Vec<[f64; 3]>>> {
            let found: Vec<Option<&[f64]>> = names.iter().map(|n| get(n)).collect();
            if found.iter().all(Option::is_none) && !required {
                return Ok(None);
            }
            let mut vs = Vec::with_capacity(3);
            for (n, f) in names.iter().zip(&found) {
                let v = f.ok_or_else(|| anyhow!("the trace has no column `{n}`"))?;
                check(n, v)?;
                vs.push(v);
            }
            Ok(Some(
                (0..len).map(|k| [vs[0][k], vs[1][k], vs[2][k]]).collect(),
            ))
        };
        Ok(Self {
            t: t.to_vec(),
            position_m: triple(["x", "y", "z"], true)?.expect("required"),
            position_ref_m: triple(["x_ref", "y_ref", "z_ref"], true)?.expect("required"),
            angles_rad: triple(["a", "b", "c"], false)?,
            angles_ref_rad: triple(["a_ref", "b_ref", "c_ref"], false)?,
        })
    }

    /// The motion of a run's trace (its numeric columns, by name).
    ///
    /// # Errors
    /// As [`Motion::from_columns`].
    pub fn from_trace(trace: &cprrm::sim::Trace) -> Result<Self> {
        let cols = trace.columns();
        Self::from_columns(cols.iter().filter_map(|c| match &c.values {
            cprrm::sim::ColumnValues::Numbers(v) => Some((c.name.as_str(), v.as_slice())),
            cprrm::sim::ColumnValues::Names(_) => None,
        }))
    }

    /// The motion of a `trace.csv` text (a header line of column names,
    /// then rows of numbers; non-numeric columns such as the regions are
    /// skipped).
    ///
    /// # Errors
    /// No header, a ragged row, or as [`Motion::from_columns`].
    pub fn from_trace_csv(text: &str) -> Result<Self> {
        let mut lines = text.lines();
        let header: Vec<&str> = lines
            .next()
            .ok_or_else(|| anyhow!("the trace is empty (no header line)"))?
            .split(',')
            .map(str::trim)
            .collect();
        let wanted = [
            "t", "x", "y", "z", "x_ref", "y_ref", "z_ref", "a", "b", "c", "a_ref", "b_ref", "c_ref",
        ];
        let idx: Vec<(usize, &str)> = header
            .iter()
            .enumerate()
            .filter(|(_, n)| wanted.contains(n))
            .map(|(k, n)| (k, *n))
            .collect();
        let mut values: Vec<Vec<f64>> = vec![Vec::new(); idx.len()];
        for (row, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != header.len() {
                bail!(
                    "trace line {} has {} cells, the header {}",
                    row + 2,
                    cells.len(),
                    header.len()
                );
            }
            for (slot, (k, name)) in values.iter_mut().zip(&idx) {
                let cell = cells[*k].trim();
                slot.push(cell.parse::<f64>().map_err(|_| {
                    anyhow!(
                        "trace line {}, column `{name}`: `{cell}` is not a number",
                        row + 2
                    )
                })?);
            }
        }
        Self::from_columns(
            idx.iter()
                .zip(&values)
                .map(|((_, n), v)| (*n, v.as_slice())),
        )
    }

    /// The pose at `t` \[s\], linearly interpolated between samples (held
    /// before the first and after the last): position \[m\] and angles
    /// \[rad\] (zero for a point mass).
    pub fn pose_at(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        let n = self.t.len();
        let (k, w) = if t <= self.t[0] {
            (0, 0.0)
        } else if t >= self.t[n - 1] {
            (n - 1, 0.0)
        } else {
            let k = self.t.partition_point(|&x| x <= t) - 1;
            (k, (t - self.t[k]) / (self.t[k + 1] - self.t[k]))
        };
        let lerp = |v: &[[f64; 3]]| -> [f64; 3] {
            if w == 0.0 {
                return v[k];
            }
            std::array::from_fn(|i| v[k][i] + w * (v[k + 1][i] - v[k][i]))
        };
        let angles = self.angles_rad.as_deref().map_or([0.0; 3], lerp);
        (lerp(&self.position_m), angles)
    }
}

/// The end points of one cable at a time \[m\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableEnds {
    /// The frame anchor `a_i`.
    pub anchor_m: [f64; 3],
    /// The platform point `p + R b_i`.
    pub platform_m: [f64; 3],
    /// The ring route's second anchor `a_i'`.
    pub ring_end_m: Option<[f64; 3]>,
}

/// `R = Rx(a) Ry(b) Rz(c)` (angles \[rad\]), as [`cprrm::platform`] defines it.
pub fn rotation([a, b, c]: [f64; 3]) -> Matrix3<f64> {
    cprrm::platform::rotation_from_angles([a, b, c])
        .to_rotation_matrix()
        .into_inner()
}

/// A projection of the drawing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum View {
    /// Looking down: x to the right, y up.
    Top,
    /// From the front: x to the right, z up.
    Side,
    /// From the side: y to the right, z up.
    Front,
    /// An orthographic 3-D view: turned by `azimuth_rad` about z, looked at
    /// from `elevation_rad` above the horizon.
    Orbit {
        /// Turn about z \[rad\].
        azimuth_rad: f64,
        /// Height of the eye above the horizon \[rad\].
        elevation_rad: f64,
    },
}

impl View {
    /// The default 3-D view (the page's initial one).
    pub const ORBIT: View = View::Orbit {
        azimuth_rad: -0.6,
        elevation_rad: 0.45,
    };

    /// A view by name: `top`, `side`, `front` or `orbit`.
    ///
    /// # Errors
    /// Any other name, listing the four.
    pub fn parse(name: &str) -> Result<Self> {
        Ok(match name {
            "top" => View::Top,
            "side" => View::Side,
            "front" => View::Front,
            "orbit" | "3d" => View::ORBIT,
            other => bail!("--view must be top, side, front or orbit, got `{other}`"),
        })
    }

    /// Screen coordinates (right, up) \[m\] of a world point; the page's
    /// `project` does the same.
    pub fn project(&self, p: [f64; 3]) -> (f64, f64) {
        match *self {
            View::Top => (p[0], p[1]),
            View::Side => (p[0], p[2]),
            View::Front => (p[1], p[2]),
            View::Orbit {
                azimuth_rad: az,
                elevation_rad: el,
            } => {
                let u = az.cos() * p[0] + az.sin() * p[1];
                let w = -az.sin() * p[0] + az.cos() * p[1];
                (u, p[2] * el.cos() + w * el.sin())
            }
        }
    }
}

/// A run to animate: the robot and its motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Animation {
    /// The robot.
    pub robot: Robot,
    /// Its motion.
    pub motion: Motion,
}

/// Colours of the cables, cable `i` at `(i - 1) % 10` (matplotlib's tab10).
const CABLE_RGB: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

/// The 12 edges of the box with corners `lo`, `hi` (degenerate edges of a
/// flat box are dropped).
fn box_edges(lo: [f64; 3], hi: [f64; 3]) -> Vec<([f64; 3], [f64; 3])> {
    let corner = |m: usize| -> [f64; 3] {
        std::array::from_fn(|i| if m >> i & 1 == 1 { hi[i] } else { lo[i] })
    };
    let mut out = Vec::new();
    for m in 0..8usize {
        for i in 0..3 {
            if m >> i & 1 == 0 && hi[i] > lo[i] {
                out.push((corner(m), corner(m | 1 << i)));
            }
        }
    }
    out
}

impl Animation {
    /// An animation of `motion` on `robot`.
    ///
    /// # Errors
    /// A 6-DOF robot whose trace has no `a, b, c` columns.
    pub fn new(robot: Robot, motion: Motion) -> Result<Self> {
        if robot.platform && motion.angles_rad.is_none() {
            bail!("a 3R3T platform's trace needs the orientation columns `a`, `b`, `c`");
        }
        Ok(Self { robot, motion })
    }

    /// Start and end of the motion \[s\].
    pub fn time_span(&self) -> (f64, f64) {
        (self.motion.t[0], *self.motion.t.last().expect("not empty"))
    }

    /// Every cable's end points at `t` \[s\]: the anchor, the platform point
    /// `p + R b_i` and a ring route's second anchor.
    pub fn cable_ends_at(&self, t: f64) -> Vec<CableEnds> {
        let (p, angles) = self.motion.pose_at(t);
        let r = rotation(angles);
        let p = Vector3::from(p);
        self.robot
            .cables
            .iter()
            .map(|c| CableEnds {
                anchor_m: c.anchor_m,
                platform_m: arr(&(p + r * Vector3::from(c.attachment_m))),
                ring_end_m: c.ring_end_m,
            })
            .collect()
    }

    /// Edges of the platform's body at `t` \[m\]: the box its attachments
    /// span in the platform frame, turned and moved to the pose (empty for
    /// a point mass whose attachments all coincide).
    pub fn body_edges_at(&self, t: f64) -> Vec<([f64; 3], [f64; 3])> {
        let (lo, hi) = self.attachment_bounds();
        let (p, angles) = self.motion.pose_at(t);
        let r = rotation(angles);
        let p = Vector3::from(p);
        let place = |q: [f64; 3]| arr(&(p + r * Vector3::from(q)));
        box_edges(lo, hi)
            .into_iter()
            .map(|(a, b)| (place(a), place(b)))
            .collect()
    }

    fn attachment_bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for c in &self.robot.cables {
            for i in 0..3 {
                lo[i] = lo[i].min(c.attachment_m[i]);
                hi[i] = hi[i].max(c.attachment_m[i]);
            }
        }
        (lo, hi)
    }

    /// Indices of the samples kept in the page (at most [`MAX_FRAMES`],
    /// evenly, with the first and the last).
    fn frames(&self) -> Vec<usize> {
        let n = self.motion.t.len();
        let stride = n.div_ceil(MAX_FRAMES).max(1);
        let mut k: Vec<usize> = (0..n).step_by(stride).collect();
        if k.last() != Some(&(n - 1)) {
            k.push(n - 1);
        }
        k
    }

    /// The page's data as JSON: the robot, and the thinned motion (values
    /// rounded to 1e-7 m or rad).
    fn data_json(&self) -> String {
        let mut j = String::with_capacity(64 * 1024);
        let v3 = |j: &mut String, v: &[f64; 3]| {
            let _ = write!(j, "[{},{},{}]", r7(v[0]), r7(v[1]), r7(v[2]));
        };
        j.push_str("{\"box_lower_m\":");
        v3(&mut j, &self.robot.box_lower_m);
        j.push_str(",\"box_upper_m\":");
        v3(&mut j, &self.robot.box_upper_m);
        let _ = write!(j, ",\"platform\":{},\"cables\":[", self.robot.platform);
        for (k, c) in self.robot.cables.iter().enumerate() {
            if k > 0 {
                j.push(',');
            }
            j.push_str("{\"anchor_m\":");
            v3(&mut j, &c.anchor_m);
            j.push_str(",\"attachment_m\":");
            v3(&mut j, &c.attachment_m);
            j.push_str(",\"ring_end_m\":");
            match &c.ring_end_m {
                Some(e) => v3(&mut j, e),
                None => j.push_str("null"),
            }
            j.push('}');
        }
        j.push_str("],\"body_edges_m\":[");
        let (lo, hi) = self.attachment_bounds();
        for (k, (a, b)) in box_edges(lo, hi).iter().enumerate() {
            if k > 0 {
                j.push(',');
            }
            j.push('[');
            v3(&mut j, a);
            j.push(',');
            v3(&mut j, b);
            j.push(']');
        }
        j.push(']');
        let frames = self.frames();
        let m = &self.motion;
        let series = |j: &mut String, name: &str, v: Option<&Vec<[f64; 3]>>| {
            let _ = write!(j, ",\"{name}\":");
            let Some(v) = v else {
                j.push_str("null");
                return;
            };
            j.push('[');
            for (n, &k) in frames.iter().enumerate() {
                if n > 0 {
                    j.push(',');
                }
                let _ = write!(j, "{},{},{}", r7(v[k][0]), r7(v[k][1]), r7(v[k][2]));
            }
            j.push(']');
        };
        j.push_str(",\"t\":[");
        for (n, &k) in frames.iter().enumerate() {
            if n > 0 {
                j.push(',');
            }
            let _ = write!(j, "{}", r7(m.t[k]));
        }
        j.push(']');
        series(&mut j, "p", Some(&m.position_m));
        series(&mut j, "p_ref", Some(&m.position_ref_m));
        series(&mut j, "ori", m.angles_rad.as_ref());
        series(&mut j, "ori_ref", m.angles_ref_rad.as_ref());
        j.push('}');
        j
    }

    /// The animation as an HTML fragment (a `<section>` with its canvas,
    /// controls, data and script), for a page such as `report.html`.
    pub fn html_fragment(&self) -> String {
        let mut h = String::with_capacity(128 * 1024);
        h.push_str("<section class=\"animation\" id=\"cprrm-animation\">\n");
        let _ = writeln!(h, "<script>{ERROR_CAPTURE_JS}</script>");
        h.push_str(
            "<div class=\"anim-controls\">\
             <button type=\"button\" id=\"cprrm-play\">Pause</button> \
             <input type=\"range\" id=\"cprrm-slider\" min=\"0\" max=\"1\" step=\"any\" value=\"0\" aria-label=\"time\"> \
             <span id=\"cprrm-time\">t = 0.000 s</span> \
             <label>view <select id=\"cprrm-view\">\
             <option value=\"orbit\">3-D orbit</option>\
             <option value=\"top\">top (x-y)</option>\
             <option value=\"side\">side (x-z)</option>\
             <option value=\"front\">front (y-z)</option>\
             </select></label> \
             <label>speed <select id=\"cprrm-speed\">\
             <option value=\"0.25\">0.25x</option><option value=\"0.5\">0.5x</option>\
             <option value=\"1\" selected>1x</option><option value=\"2\">2x</option>\
             <option value=\"4\">4x</option></select></label></div>\n",
        );
        h.push_str(
            "<canvas id=\"cprrm-canvas\" width=\"800\" height=\"560\"></canvas>\n\
             <p class=\"anim-note\">Cables numbered 1..n from their anchors (squares) to the \
             carrier or platform; the reference path dashed grey, the path so far solid black. \
             In the 3-D view, drag to turn the robot. A link ending in <code>#t=3&amp;view=side</code> \
             opens at t = 3 s in the side view.</p>\n",
        );
        let _ = writeln!(
            h,
            "<script type=\"application/json\" id=\"cprrm-anim-data\">{}</script>",
            self.data_json()
        );
        h.push_str("<pre id=\"cprrm-anim-state\" hidden></pre>\n");
        let _ = writeln!(h, "<script>{ANIMATION_JS}</script>\n</section>");
        h
    }

    /// A complete page holding only the animation (what `cprrm animate`
    /// writes).
    pub fn standalone_html(&self, title: &str) -> String {
        let title = crate::report::escape(title);
        format!(
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
             <title>{title}</title>\n<style>{PAGE_CSS}{ANIMATION_CSS}</style>\n</head>\n<body>\n<main>\n<h1>{title}</h1>\n{}</main>\n</body>\n</html>\n",
            self.html_fragment()
        )
    }

    /// The run as an animated GIF of `frames` frames (evenly from the start
    /// to the end, each shown for `(t_end - t_start) / frames / speed`) of
    /// `width x height` pixels in `view`, looping.
    ///
    /// # Errors
    /// Fewer than 2 frames, a size outside 64..=4096 px, or a drawing or
    /// encoding failure.
    pub fn gif(
        &self,
        view: View,
        frames: usize,
        (width, height): (u32, u32),
        speed: f64,
    ) -> Result<Vec<u8>> {
        if frames < 2 {
            bail!("--frames must be >= 2, got {frames}");
        }
        for (name, v) in [("width", width), ("height", height)] {
            if !(64..=4096).contains(&v) {
                bail!("--size {name} must be 64 to 4096 px, got {v}");
            }
        }
        if !(speed.is_finite() && speed > 0.0) {
            bail!("--speed must be > 0, got {speed}");
        }
        register_fonts();
        let (t0, t1) = self.time_span();
        let delay_cs = (((t1 - t0) / (frames - 1) as f64 / speed) * 100.0)
            .round()
            .clamp(2.0, 65535.0) as u16;
        let fit = Fit::new(self, view, width, height);
        let mut out = Vec::new();
        {
            let mut enc = gif::Encoder::new(&mut out, width as u16, height as u16, &[])
                .context("GIF encoding")?;
            enc.set_repeat(gif::Repeat::Infinite)
                .context("GIF encoding")?;
            for k in 0..frames {
                let t = t0 + (t1 - t0) * k as f64 / (frames - 1) as f64;
                let mut rgb = vec![255u8; width as usize * height as usize * 3];
                self.draw_frame(&mut rgb, (width, height), view, &fit, t)?;
                let mut frame = gif::Frame::from_rgb_speed(width as u16, height as u16, &rgb, 10);
                frame.delay = delay_cs;
                enc.write_frame(&frame).context("GIF encoding")?;
            }
        }
        Ok(out)
    }

    /// Draw the robot at `t` into an RGB buffer.
    fn draw_frame(
        &self,
        rgb: &mut [u8],
        size: (u32, u32),
        view: View,
        fit: &Fit,
        t: f64,
    ) -> Result<()> {
        let err = |e: DrawingAreaErrorKind<_>| anyhow!("drawing the animation failed: {e}");
        let root = GlyphFix(BitMapBackend::with_buffer(rgb, size)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let px = |p: [f64; 3]| fit.pixel(view.project(p));
        let grey = RGBColor(170, 170, 170);
        for (a, b) in box_edges(self.robot.box_lower_m, self.robot.box_upper_m) {
            root.draw(&PathElement::new(vec![px(a), px(b)], grey.stroke_width(1)))
                .map_err(err)?;
        }
        let m = &self.motion;
        let path_ref: Vec<(i32, i32)> = m.position_ref_m.iter().map(|&p| px(p)).collect();
        for pair in path_ref.chunks(2).step_by(4) {
            root.draw(&PathElement::new(
                pair.to_vec(),
                RGBColor(136, 136, 136).stroke_width(1),
            ))
            .map_err(err)?;
        }
        let upto = m.t.partition_point(|&x| x <= t);
        let path: Vec<(i32, i32)> = m.position_m[..upto].iter().map(|&p| px(p)).collect();
        if path.len() > 1 {
            root.draw(&PathElement::new(path, BLACK.stroke_width(2)))
                .map_err(err)?;
        }
        for (a, b) in self.body_edges_at(t) {
            root.draw(&PathElement::new(vec![px(a), px(b)], BLACK.stroke_width(2)))
                .map_err(err)?;
        }
        let font = ("sans-serif", (size.1 as f64 / 30.0).max(11.0)).into_font();
        for (i, e) in self.cable_ends_at(t).iter().enumerate() {
            let (r, g, b) = CABLE_RGB[i % CABLE_RGB.len()];
            let colour = RGBColor(r, g, b);
            let mut pts = vec![px(e.anchor_m), px(e.platform_m)];
            if let Some(end) = e.ring_end_m {
                pts.push(px(end));
            }
            root.draw(&PathElement::new(pts.clone(), colour.stroke_width(2)))
                .map_err(err)?;
            let (ax, ay) = pts[0];
            root.draw(&Rectangle::new(
                [(ax - 3, ay - 3), (ax + 3, ay + 3)],
                colour.filled(),
            ))
            .map_err(err)?;
            let mid = ((pts[0].0 + pts[1].0) / 2, (pts[0].1 + pts[1].1) / 2);
            root.draw(&Text::new(
                format!("{}", i + 1),
                (mid.0 + 4, mid.1 - 4),
                font.color(&colour),
            ))
            .map_err(err)?;
        }
        let (p, _) = m.pose_at(t);
        let c = px(p);
        root.draw(&Circle::new(c, 4, BLACK.filled())).map_err(err)?;
        root.draw(&Text::new(
            format!("t = {t:.2} s"),
            (8, 6),
            font.color(&BLACK),
        ))
        .map_err(err)?;
        root.present().map_err(err)?;
        Ok(())
    }
}

/// The scale and offset that fit the whole robot and path into a picture.
struct Fit {
    scale: f64,
    centre: (f64, f64),
    size: (f64, f64),
}

impl Fit {
    fn new(a: &Animation, view: View, w: u32, h: u32) -> Self {
        let mut pts: Vec<[f64; 3]> = box_edges(a.robot.box_lower_m, a.robot.box_upper_m)
            .into_iter()
            .flat_map(|(p, q)| [p, q])
            .collect();
        for c in &a.robot.cables {
            pts.push(c.anchor_m);
            pts.extend(c.ring_end_m);
        }
        pts.extend(a.motion.position_m.iter().copied());
        let proj: Vec<(f64, f64)> = pts.iter().map(|&p| view.project(p)).collect();
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for (x, y) in proj {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        let margin = 0.08;
        let (w, h) = (w as f64, h as f64);
        let scale = ((w * (1.0 - 2.0 * margin)) / (x1 - x0).max(1e-9))
            .min((h * (1.0 - 2.0 * margin)) / (y1 - y0).max(1e-9));
        Self {
            scale,
            centre: ((x0 + x1) / 2.0, (y0 + y1) / 2.0),
            size: (w, h),
        }
    }

    fn pixel(&self, (x, y): (f64, f64)) -> (i32, i32) {
        (
            (self.size.0 / 2.0 + (x - self.centre.0) * self.scale).round() as i32,
            (self.size.1 / 2.0 - (y - self.centre.1) * self.scale).round() as i32,
        )
    }
}

/// A number rounded to 1e-7 (0.1 um or 0.1 urad), shortest form.
fn r7(v: f64) -> String {
    let r = (v * 1e7).round() / 1e7;
    let r = r + 0.0;
    let mut buf = ryu::Buffer::new();
    let s = buf.format(r);
    s.strip_suffix(".0").unwrap_or(s).to_string()
}

/// The page of [`Animation::standalone_html`] around the player.
const PAGE_CSS: &str = "\
body{font-family:'DejaVu Sans',Verdana,Arial,sans-serif;margin:0;color:#222;background:#fafafa}\
main{max-width:1100px;margin:0 auto;padding:1rem 1.5rem;background:#fff}";

/// Styles of the player (part of the report's CSS too).
pub const ANIMATION_CSS: &str = "\
.animation canvas{width:100%;max-width:800px;height:auto;border:1px solid #ccc;background:#fff;touch-action:none}\
.anim-controls{display:flex;flex-wrap:wrap;gap:.6rem;align-items:center;margin:.4rem 0}\
.anim-controls input[type=range]{flex:1;min-width:200px}\
.anim-note{font-size:.85rem;color:#555}";

/// Installed before the animation's script: records script errors and
/// `console.error` calls into `<pre id="cprrm-anim-errors">`.
const ERROR_CAPTURE_JS: &str = r#"(function(){
var errs=[];window.cprrmErrors=errs;
function show(){var e=document.getElementById('cprrm-anim-errors');
if(!e){e=document.createElement('pre');e.id='cprrm-anim-errors';e.hidden=true;(document.body||document.documentElement).appendChild(e);}
e.textContent=JSON.stringify(errs);}
window.addEventListener('error',function(ev){errs.push(String(ev.message||ev));show();});
window.addEventListener('unhandledrejection',function(ev){errs.push('unhandled rejection: '+String(ev.reason));show();});
var ce=console.error;console.error=function(){errs.push(Array.prototype.join.call(arguments,' '));show();return ce.apply(console,arguments);};
document.addEventListener('DOMContentLoaded',show);
})();"#;

/// The player: reads the data, draws a frame, runs the clock.
const ANIMATION_JS: &str = r#"(function(){
'use strict';
var D=JSON.parse(document.getElementById('cprrm-anim-data').textContent);
var cv=document.getElementById('cprrm-canvas'),cx=cv.getContext('2d');
var slider=document.getElementById('cprrm-slider'),play=document.getElementById('cprrm-play');
var label=document.getElementById('cprrm-time'),viewSel=document.getElementById('cprrm-view');
var speedSel=document.getElementById('cprrm-speed'),stateEl=document.getElementById('cprrm-anim-state');
var N=D.t.length,T0=D.t[0],T1=D.t[N-1];
var COLORS=['#1f77b4','#ff7f0e','#2ca02c','#d62728','#9467bd','#8c564b','#e377c2','#7f7f7f','#bcbd22','#17becf'];
var view='orbit',az=-0.6,el=0.45,t=T0,playing=true,last=null,drawn=0;
slider.min=T0;slider.max=T1;slider.step=(N>1)?(T1-T0)/(N-1):1;
function vec(a,k){return [a[3*k],a[3*k+1],a[3*k+2]];}
function rot(o){var a=o[0],b=o[1],c=o[2],ca=Math.cos(a),sa=Math.sin(a),cb=Math.cos(b),sb=Math.sin(b),cc=Math.cos(c),sc=Math.sin(c);
/* R = Rx(a) Ry(b) Rz(c) */
return [[cb*cc,-cb*sc,sb],[ca*sc+sa*sb*cc,ca*cc-sa*sb*sc,-sa*cb],[sa*sc-ca*sb*cc,sa*cc+ca*sb*sc,ca*cb]];}
function mul(R,v){return [R[0][0]*v[0]+R[0][1]*v[1]+R[0][2]*v[2],R[1][0]*v[0]+R[1][1]*v[1]+R[1][2]*v[2],R[2][0]*v[0]+R[2][1]*v[1]+R[2][2]*v[2]];}
function add(a,b){return [a[0]+b[0],a[1]+b[1],a[2]+b[2]];}
function lerp(a,k,w){var p=vec(a,k);if(w===0)return p;var q=vec(a,k+1);return [p[0]+w*(q[0]-p[0]),p[1]+w*(q[1]-p[1]),p[2]+w*(q[2]-p[2])];}
function locate(tt){if(tt<=T0)return [0,0];if(tt>=T1)return [N-1,0];var lo=0,hi=N-1;while(hi-lo>1){var m=(lo+hi)>>1;if(D.t[m]<=tt)lo=m;else hi=m;}return [lo,(tt-D.t[lo])/(D.t[lo+1]-D.t[lo])];}
function poseAt(tt){var kw=locate(tt),k=kw[0],w=kw[1];return {p:lerp(D.p,k,w),o:D.ori?lerp(D.ori,k,w):[0,0,0],k:k};}
function place(pose,b){return add(pose.p,mul(rot(pose.o),b));}
function project(p){if(view==='top')return [p[0],p[1]];if(view==='side')return [p[0],p[2]];if(view==='front')return [p[1],p[2]];
var u=Math.cos(az)*p[0]+Math.sin(az)*p[1],w=-Math.sin(az)*p[0]+Math.cos(az)*p[1];return [u,p[2]*Math.cos(el)+w*Math.sin(el)];}
function boxEdges(lo,hi){var out=[];function c(m){return [0,1,2].map(function(i){return (m>>i)&1?hi[i]:lo[i];});}
for(var m=0;m<8;m++)for(var i=0;i<3;i++)if(!((m>>i)&1)&&hi[i]>lo[i])out.push([c(m),c(m|(1<<i))]);return out;}
var BOX=boxEdges(D.box_lower_m,D.box_upper_m);
var fit=null;
function computeFit(){var pts=[];BOX.forEach(function(e){pts.push(e[0],e[1]);});D.cables.forEach(function(c){pts.push(c.anchor_m);if(c.ring_end_m)pts.push(c.ring_end_m);});
for(var k=0;k<N;k++)pts.push(vec(D.p,k));var x0=Infinity,x1=-Infinity,y0=Infinity,y1=-Infinity;
pts.forEach(function(p){var q=project(p);x0=Math.min(x0,q[0]);x1=Math.max(x1,q[0]);y0=Math.min(y0,q[1]);y1=Math.max(y1,q[1]);});
var m=0.08,s=Math.min(cv.width*(1-2*m)/Math.max(x1-x0,1e-9),cv.height*(1-2*m)/Math.max(y1-y0,1e-9));fit={s:s,cx:(x0+x1)/2,cy:(y0+y1)/2};}
function px(p){var q=project(p);return [cv.width/2+(q[0]-fit.cx)*fit.s,cv.height/2-(q[1]-fit.cy)*fit.s];}
function line(a,b){var p=px(a),q=px(b);cx.beginPath();cx.moveTo(p[0],p[1]);cx.lineTo(q[0],q[1]);cx.stroke();}
function polyline(a,n){if(n<2)return;cx.beginPath();var p=px(vec(a,0));cx.moveTo(p[0],p[1]);for(var k=1;k<n;k++){p=px(vec(a,k));cx.lineTo(p[0],p[1]);}cx.stroke();}
function r7(x){return Math.round(x*1e7)/1e7;}
function draw(){if(!fit)computeFit();cx.clearRect(0,0,cv.width,cv.height);cx.fillStyle='#fff';cx.fillRect(0,0,cv.width,cv.height);
cx.lineWidth=1;cx.strokeStyle='#aaa';BOX.forEach(function(e){line(e[0],e[1]);});
cx.strokeStyle='#888';cx.setLineDash([5,4]);polyline(D.p_ref,N);cx.setLineDash([]);
var pose=poseAt(t);cx.strokeStyle='#000';cx.lineWidth=2;polyline(D.p,pose.k+1);
cx.strokeStyle='#000';D.body_edges_m.forEach(function(e){line(place(pose,e[0]),place(pose,e[1]));});
var cables=[];cx.font='14px sans-serif';
D.cables.forEach(function(c,i){var col=COLORS[i%COLORS.length],end=place(pose,c.attachment_m);cx.strokeStyle=col;cx.fillStyle=col;cx.lineWidth=2;
line(c.anchor_m,end);if(c.ring_end_m)line(end,c.ring_end_m);var a=px(c.anchor_m),b=px(end);cx.fillRect(a[0]-3,a[1]-3,6,6);
cx.fillText(String(i+1),(a[0]+b[0])/2+4,(a[1]+b[1])/2-4);
cables.push({cable:i+1,anchor_m:c.anchor_m,platform_m:end.map(r7),ring_end_m:c.ring_end_m});});
var c=px(pose.p);cx.fillStyle='#000';cx.beginPath();cx.arc(c[0],c[1],4,0,2*Math.PI);cx.fill();
cx.fillText('t = '+t.toFixed(3)+' s',8,18);
label.textContent='t = '+t.toFixed(3)+' s';slider.value=t;drawn++;
var rect=cv.getBoundingClientRect();
stateEl.textContent=JSON.stringify({t:t,view:view,playing:playing,frames_drawn:drawn,position_m:pose.p.map(r7),orientation_rad:pose.o.map(r7),cables:cables,
canvas:{left:rect.left+cv.clientLeft+window.scrollX,top:rect.top+cv.clientTop+window.scrollY,css_width:cv.clientWidth,css_height:cv.clientHeight,width:cv.width,height:cv.height,scale:fit.s,centre_h:fit.cx,centre_v:fit.cy}});}
function tick(){var now=performance.now();if(playing&&last!==null){t+=(now-last)/1000*parseFloat(speedSel.value);if(t>T1)t=T0+(t-T1)%Math.max(T1-T0,1e-9);}last=now;if(playing)draw();}
play.addEventListener('click',function(){playing=!playing;play.textContent=playing?'Pause':'Play';last=null;draw();});
slider.addEventListener('input',function(){t=parseFloat(slider.value);playing=false;play.textContent='Play';draw();});
viewSel.addEventListener('change',function(){view=viewSel.value;fit=null;draw();});
var drag=null;cv.addEventListener('pointerdown',function(e){drag=[e.clientX,e.clientY,az,el];});
window.addEventListener('pointerup',function(){drag=null;});
cv.addEventListener('pointermove',function(e){if(!drag||view!=='orbit')return;az=drag[2]-(e.clientX-drag[0])*0.01;el=Math.max(-1.5,Math.min(1.5,drag[3]+(e.clientY-drag[1])*0.01));fit=null;draw();});
function fromHash(){var h=location.hash.replace(/^#/,'');if(!h)return;h.split('&').forEach(function(kv){var p=kv.split('='),k=p[0],v=decodeURIComponent(p[1]||'');
if(k==='t'&&isFinite(parseFloat(v))){t=Math.max(T0,Math.min(T1,parseFloat(v)));playing=false;play.textContent='Play';}
if(k==='view'&&['orbit','top','side','front'].indexOf(v)>=0){view=v;viewSel.value=v;fit=null;}});}
fromHash();window.addEventListener('hashchange',function(){fromHash();draw();});
draw();setInterval(tick,33);
})();"#;

#[cfg(test)]
mod tests {
    use super::*;

    fn camera4() -> Animation {
        let (sc, _) = Scenario::preset("camera4").unwrap();
        let model = sc.build().unwrap();
        let mut m = model.clone();
        m.t_end_s = 0.5;
        let out = cprrm::sim::run(&m);
        Animation::new(
            Robot::of_scenario(&sc).unwrap(),
            Motion::from_trace(&out.trace).unwrap(),
        )
        .unwrap()
    }

    #[test]
    fn cable_ends_are_the_anchors_and_the_carrier_and_their_lengths_match_rho() {
        let a = camera4();
        let (sc, _) = Scenario::preset("camera4").unwrap();
        let g = sc.build().unwrap().dynamics.kin.geometry;
        let t = 0.25;
        let (p, _) = a.motion.pose_at(t);
        let rho = g.rho(&Vector3::from(p));
        let ends = a.cable_ends_at(t);
        assert_eq!(ends.len(), 4);
        for (i, e) in ends.iter().enumerate() {
            let len = (Vector3::from(e.platform_m) - Vector3::from(e.anchor_m)).norm();
            assert!(
                (len - rho[i]).abs() < 1e-12,
                "cable {}: {len} against rho {}",
                i + 1,
                rho[i]
            );
        }
    }

    #[test]
    fn a_platform_turns_its_attachments_by_rx_ry_rz() {
        let robot = Robot {
            box_lower_m: [-1.0; 3],
            box_upper_m: [1.0; 3],
            cables: vec![AnimatedCable {
                anchor_m: [1.0, 1.0, 1.0],
                ring_end_m: None,
                attachment_m: [0.1, 0.0, 0.0],
            }],
            platform: true,
        };
        let half_pi = std::f64::consts::FRAC_PI_2;
        let motion = Motion::from_columns([
            ("t", &[0.0, 1.0][..]),
            ("x", &[0.0, 0.0][..]),
            ("y", &[0.0, 0.0][..]),
            ("z", &[0.5, 0.5][..]),
            ("x_ref", &[0.0, 0.0][..]),
            ("y_ref", &[0.0, 0.0][..]),
            ("z_ref", &[0.5, 0.5][..]),
            ("a", &[0.0, 0.0][..]),
            ("b", &[0.0, 0.0][..]),
            ("c", &[0.0, 2.0 * half_pi][..]),
        ])
        .unwrap();
        let a = Animation::new(robot, motion).unwrap();
        // Halfway, c = pi/2: the x attachment points along y.
        let e = a.cable_ends_at(0.5)[0].platform_m;
        assert!(
            (e[0]).abs() < 1e-12 && (e[1] - 0.1).abs() < 1e-12 && (e[2] - 0.5).abs() < 1e-12,
            "{e:?}"
        );
        // The body is the segment of the single attachment point: no edges.
        assert!(a.body_edges_at(0.5).is_empty());
    }

    #[test]
    fn the_csv_and_the_trace_give_the_same_motion_and_bad_traces_are_refused() {
        let (sc, _) = Scenario::preset("camera4").unwrap();
        let mut m = sc.build().unwrap();
        m.t_end_s = 0.2;
        let out = cprrm::sim::run(&m);
        let from_trace = Motion::from_trace(&out.trace).unwrap();
        let from_csv = Motion::from_trace_csv(&crate::output::trace_csv(&out.trace)).unwrap();
        assert_eq!(from_trace.t.len(), from_csv.t.len());
        for k in 0..from_trace.t.len() {
            for i in 0..3 {
                assert!((from_trace.position_m[k][i] - from_csv.position_m[k][i]).abs() < 1e-15);
            }
        }
        assert!(from_csv.angles_rad.is_none());
        let e = Motion::from_trace_csv("t,x,y,z\n0,0,0,0\n").unwrap_err();
        assert_eq!(e.to_string(), "the trace has no column `x_ref`");
        let e = Motion::from_trace_csv("t,x,y,z,x_ref,y_ref,z_ref\n0,0,0,0,0,0,0\n0,1,1,1,1,1,1\n")
            .unwrap_err();
        assert!(e.to_string().contains("does not increase at row 2"), "{e}");
        let e =
            Motion::from_trace_csv("t,x,y,z,x_ref,y_ref,z_ref,a\n0,0,0,0,0,0,0,0\n").unwrap_err();
        assert_eq!(e.to_string(), "the trace has no column `b`");
    }

    #[test]
    fn the_page_holds_its_data_and_script_and_no_network_address() {
        let a = camera4();
        let html = a.standalone_html("camera4 <run>");
        assert!(html.contains("<title>camera4 &lt;run&gt;</title>"));
        assert!(html.contains("id=\"cprrm-anim-data\""));
        assert!(html.contains("id=\"cprrm-anim-state\""));
        for forbidden in ["http://", "https://", "src=\""] {
            assert!(
                !html.contains(forbidden),
                "the page must be self-contained: {forbidden}"
            );
        }
        // The thinned data keeps the first and last samples.
        let start = html.find("\"t\":[").unwrap();
        let t_list = &html[start + 5..start + 5 + html[start + 5..].find(']').unwrap()];
        let ts: Vec<f64> = t_list.split(',').map(|s| s.parse().unwrap()).collect();
        assert_eq!(ts.first(), Some(&0.0));
        assert!((ts.last().unwrap() - a.time_span().1).abs() < 1e-7);
        assert!(ts.len() <= MAX_FRAMES + 1);
    }

    #[test]
    fn the_gif_has_the_frames_asked_for_and_its_cables_move() {
        let a = camera4();
        let bytes = a.gif(View::Side, 5, (160, 120), 1.0).unwrap();
        let mut opts = gif::DecodeOptions::new();
        opts.set_color_output(gif::ColorOutput::RGBA);
        let mut dec = opts.read_info(&bytes[..]).unwrap();
        let mut frames = Vec::new();
        while let Some(f) = dec.read_next_frame().unwrap() {
            frames.push(f.buffer.to_vec());
        }
        assert_eq!(frames.len(), 5);
        assert_ne!(
            frames[0], frames[4],
            "the robot moved between the first and the last frame"
        );
        assert!(a.gif(View::Side, 1, (160, 120), 1.0).is_err());
        assert_eq!(
            a.gif(View::Top, 3, (10, 120), 1.0).unwrap_err().to_string(),
            "--size width must be 64 to 4096 px, got 10"
        );
    }
}
