//! A 3-D view of a workspace boundary: the boundary points of a grid
//! workspace, or the triangle mesh of a hull, in an isometric projection,
//! with the frame anchors, the box and the reference path.
//!
//! Drawn with plotters' 3-D chart. plotters puts its second axis on the
//! screen's vertical, so the robot's `z` (up) is the chart's second axis and
//! `-y` its third (with `+y` the picture would be mirrored: a left-handed
//! frame); the third axis's tick labels are negated back to `y`. The axes
//! are drawn with equal scales (a metre is as long on every axis), so the
//! view shows the workspace's true proportions. Everything is painted back
//! to front by its projected depth, except the path, drawn last (it runs
//! inside the workspace, behind its front boundary).

use super::*;

/// Most boundary points drawn as dots; beyond, every k-th point is drawn
/// (evenly thinned, the same points in the SVG and the PNG).
pub const MAX_BOUNDARY_POINTS: usize = 6000;

/// Most mesh triangles drawn with their edges outlined (a denser mesh is
/// drawn shaded only, its edges would be a smear).
const MAX_OUTLINED_TRIANGLES: usize = 2048;

/// Size of the 3-D view \[px\].
pub(super) const SIZE_BOUNDARY: (u32, u32) = (1100, 860);

/// Colour of the hull mesh (shaded by the angle to the light).
const MESH_COLOR: RGBColor = RGBColor(70, 130, 180);
/// Colour of the frame anchors.
const ANCHOR_COLOR: RGBColor = RGBColor(214, 39, 40);
/// Colour of the box edges.
const BOX_COLOR: RGBColor = RGBColor(120, 120, 120);

/// What to draw in a 3-D view of a workspace boundary ([`boundary_3d`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BoundaryView {
    /// Points of the boundary \[m\]: a grid workspace's boundary points, or
    /// the vertices of [`BoundaryView::triangles`].
    pub points: Vec<[f64; 3]>,
    /// Triangles over `points` (indices), for a hull mesh; empty to draw the
    /// points as dots coloured by their height `z`.
    pub triangles: Vec<[usize; 3]>,
    /// Legend label of the boundary, e.g. `boundary points of the 41^3 grid`.
    pub label: String,
    /// Frame anchors (guide pulleys) \[m\], drawn and numbered.
    pub anchors: Vec<[f64; 3]>,
    /// The workspace box `(lower, upper)` corners \[m\], drawn as dashed
    /// edges; `None` to omit.
    pub box_m: Option<([f64; 3], [f64; 3])>,
    /// The reference path \[m\], drawn as a line (may be empty).
    pub path: Vec<[f64; 3]>,
}

/// The boundary view as drawn: validated and thinned.
#[derive(Debug, Clone)]
pub(super) struct BoundaryChart {
    pub(super) view: BoundaryView,
    /// Indices of the points drawn as dots (all of them up to
    /// [`MAX_BOUNDARY_POINTS`]); empty for a mesh.
    pub(super) dots: Vec<usize>,
}

/// Write a 3-D view of a workspace boundary as `<stem>.svg` and `<stem>.png`
/// in `dir`: an isometric projection (yaw 45 deg, pitch 35.26 deg) with
/// equal scales on the three axes, labelled in m; the boundary as dots
/// coloured by height (with a colour bar) or as a shaded mesh, the frame
/// anchors as numbered red squares, the box's edges dashed and the path as
/// a black line.
///
/// # Errors
/// If there is no point, a coordinate is not finite, a triangle names a
/// point that does not exist, or a file cannot be written.
pub fn boundary_3d(dir: &Path, stem: &str, title: &str, view: &BoundaryView) -> Result<Figure> {
    let chart = boundary_chart(stem, view)?;
    let job = Job {
        number: None,
        stem: stem.to_string(),
        title: title.to_string(),
        chart: Chart::Boundary(Box::new(chart)),
    };
    ensure_dir(dir)?;
    register_fonts();
    write_job(dir, &job)
}

fn boundary_chart(stem: &str, view: &BoundaryView) -> Result<BoundaryChart> {
    if view.points.is_empty() {
        bail!("3-D view {stem}: no boundary point to draw");
    }
    let finite = |p: &[f64; 3]| p.iter().all(|v| v.is_finite());
    let all = view
        .points
        .iter()
        .chain(&view.anchors)
        .chain(&view.path)
        .chain(view.box_m.iter().flat_map(|(a, b)| [a, b]));
    if let Some(p) = all.clone().find(|p| !finite(p)) {
        bail!("3-D view {stem}: a point is not finite: {p:?}");
    }
    let n = view.points.len();
    if let Some(t) = view.triangles.iter().find(|t| t.iter().any(|&i| i >= n)) {
        bail!("3-D view {stem}: triangle {t:?} names a point beyond the {n} points");
    }
    let dots = if view.triangles.is_empty() {
        let step = n.div_ceil(MAX_BOUNDARY_POINTS).max(1);
        (0..n).step_by(step).collect()
    } else {
        Vec::new()
    };
    Ok(BoundaryChart {
        view: view.clone(),
        dots,
    })
}

impl BoundaryChart {
    /// The bounds `(lo, hi)` of everything drawn \[m\], padded by 4 %.
    fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let v = &self.view;
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let all = v
            .points
            .iter()
            .chain(&v.anchors)
            .chain(&v.path)
            .chain(v.box_m.iter().flat_map(|(a, b)| [a, b]));
        for p in all {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let span = (0..3).map(|k| hi[k] - lo[k]).fold(0.0_f64, f64::max);
        let pad = 0.04 * span.max(1e-3);
        for k in 0..3 {
            lo[k] -= pad;
            hi[k] += pad;
        }
        (lo, hi)
    }

    /// The range of the dots' heights `z` \[m\] (the colour bar's).
    fn z_range(&self) -> (f64, f64) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &i in &self.dots {
            lo = lo.min(self.view.points[i][2]);
            hi = hi.max(self.view.points[i][2]);
        }
        padded_range(lo, hi, 0.0)
    }
}

/// A 3-D chart in plotters' coordinates `(x, z, -y)` of the robot's
/// `(x, y, z)` \[m\].
type Chart3d<'a, DB> = ChartContext<
    'a,
    DB,
    plotters::coord::ranged3d::Cartesian3d<RangedCoordf64, RangedCoordf64, RangedCoordf64>,
>;

/// The robot's point `p` in plotters' coordinates (its second axis is up,
/// its third is `-y` to keep the frame right-handed).
fn c3(p: &[f64; 3]) -> (f64, f64, f64) {
    (p[0], p[2], -p[1])
}

/// Pixel of the robot's point `p`, relative to `base`.
fn pixel<DB: DrawingBackend>(
    chart: &Chart3d<'_, DB>,
    p: &[f64; 3],
    base: (i32, i32),
) -> (i32, i32) {
    let (x, y) = chart.plotting_area().map_coordinate(&c3(p));
    (x - base.0, y - base.1)
}

/// Projected depth of the robot's point `p` (larger: farther away).
fn depth<DB: DrawingBackend>(chart: &Chart3d<'_, DB>, p: &[f64; 3]) -> i32 {
    let (x, y, z) = c3(p);
    chart.as_coord_spec().projected_depth(&x, &y, &z)
}

pub(super) fn draw_boundary<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &BoundaryChart,
    strokes: Strokes,
) -> DrawResult<(), DB> {
    let v = &c.view;
    let mesh = !v.triangles.is_empty();
    let mut legend = vec![LegendEntry {
        label: v.label.clone(),
        color: if mesh {
            MESH_COLOR
        } else {
            colormap(&VIRIDIS, 0.5)
        },
        kind: if mesh {
            LegendKind::Patch(1.0)
        } else {
            LegendKind::Marker(MarkerShape::Circle)
        },
    }];
    if !v.anchors.is_empty() {
        legend.push(LegendEntry {
            label: format!("frame anchors ({})", v.anchors.len()),
            color: ANCHOR_COLOR,
            kind: LegendKind::Marker(MarkerShape::Square),
        });
    }
    if v.box_m.is_some() {
        legend.push(LegendEntry {
            label: "workspace box".into(),
            color: BOX_COLOR,
            kind: LegendKind::Line {
                dashed: true,
                width: 1,
                markers: false,
            },
        });
    }
    if v.path.len() >= 2 {
        legend.push(LegendEntry {
            label: "reference path".into(),
            color: BLACK,
            kind: LegendKind::Line {
                dashed: false,
                width: 2,
                markers: false,
            },
        });
    }
    let legend_w = legend_width(area, legend.iter().map(|e| e.label.clone()))?.max(220);
    let (w, h) = area.dim_in_pixel();
    let (main, side) = area.split_horizontally(w.saturating_sub(legend_w));

    let (lo, hi) = c.bounds();
    let mut chart = ChartBuilder::on(&main)
        .margin(24)
        .margin_right(80)
        .build_cartesian_3d(lo[0]..hi[0], lo[2]..hi[2], -hi[1]..-lo[1])?;
    // Equal scales: the longest extent gets `full` pixels.
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let longest = ext.iter().fold(0.0_f64, |a, &b| a.max(b));
    let (mw, mh) = main.dim_in_pixel();
    let full = 0.62 * f64::from(mw.min(mh));
    let px = |e: f64| ((full * e / longest).round() as i32).max(1);
    chart.set_3d_pixel_range((px(ext[0]), px(ext[2]), px(ext[1])));
    chart.with_projection(|mut pb| {
        // Isometric: 45 deg about the vertical, then atan(1/sqrt 2) down.
        pb.yaw = std::f64::consts::FRAC_PI_4;
        pb.pitch = (1.0 / 2f64.sqrt()).atan();
        pb.scale = 1.0;
        pb.into_matrix()
    });
    // plotters' panels and grid lines; its own axes sit on edges chosen by
    // depth ties, which move with the ranges, so the ticks and labels are
    // drawn here on fixed edges: x along the front-left bottom edge
    // (y = lo, z = lo), y along the front-right one (x = hi, z = lo), z up
    // the right vertical edge (x = hi, y = hi).
    let blank = |_: &f64| String::new();
    chart
        .configure_axes()
        .x_labels(6)
        .y_labels(6)
        .z_labels(6)
        .x_formatter(&blank)
        .y_formatter(&blank)
        .z_formatter(&blank)
        .tick_size(0)
        .max_light_lines(1)
        .draw()?;

    let plot = chart.plotting_area().strip_coord_spec();
    let base = plot.get_base_pixel();
    let tick_style = (FONT, 14).into_font().color(&BLACK);
    let title_style = (FONT, 18).into_font().color(&BLACK);
    for (axis, title) in [(0usize, "x [m]"), (1, "y [m]"), (2, "z [m]")] {
        // A point of the edge at coordinate `t` along `axis`, and the
        // outward direction (in the robot's frame) of its labels.
        let out: [f64; 3] = match axis {
            0 => [0.0, -1.0, -0.3],
            1 => [1.0, 0.0, -0.3],
            _ => [1.0, 1.0, 0.0],
        };
        let edge = |t: f64| -> [f64; 3] {
            match axis {
                0 => [t, lo[1], lo[2]],
                1 => [hi[0], t, lo[2]],
                _ => [hi[0], hi[1], t],
            }
        };
        let (a, b) = (
            pixel(&chart, &edge(lo[axis]), base),
            pixel(&chart, &edge(hi[axis]), base),
        );
        plot.draw(&PathElement::new(
            vec![a, b],
            BLACK.mix(0.8).stroke_width(1),
        ))?;
        // The outward direction on the screen, unit length.
        let mid = edge(0.5 * (lo[axis] + hi[axis]));
        let step = 0.05 * longest;
        let shifted = [
            mid[0] + step * out[0],
            mid[1] + step * out[1],
            mid[2] + step * out[2],
        ];
        let (p0, p1) = (pixel(&chart, &mid, base), pixel(&chart, &shifted, base));
        let (dx, dy) = (f64::from(p1.0 - p0.0), f64::from(p1.1 - p0.1));
        let norm = dx.hypot(dy).max(1e-9);
        let (ux, uy) = (dx / norm, dy / norm);
        // Labels sit on the side of their anchor facing the edge.
        let pos = {
            let h = if ux > 0.35 {
                HPos::Left
            } else if ux < -0.35 {
                HPos::Right
            } else {
                HPos::Center
            };
            let v = if uy > 0.35 {
                VPos::Top
            } else if uy < -0.35 {
                VPos::Bottom
            } else {
                VPos::Center
            };
            Pos::new(h, v)
        };
        let at = |p: (i32, i32), dist: f64| {
            (
                p.0 + (ux * dist).round() as i32,
                p.1 + (uy * dist).round() as i32,
            )
        };
        let fmt = tick_formatter(lo[axis], hi[axis], 6);
        let ticks = RangedCoordf64::from(lo[axis]..hi[axis]).key_points(6);
        for t in ticks {
            let p = pixel(&chart, &edge(t), base);
            plot.draw(&PathElement::new(
                vec![p, at(p, 6.0)],
                BLACK.stroke_width(1),
            ))?;
            plot.draw(&Text::new(fmt(&t), at(p, 9.0), tick_style.clone().pos(pos)))?;
        }
        let m = pixel(&chart, &mid, base);
        plot.draw(&Text::new(title, at(m, 46.0), title_style.clone().pos(pos)))?;
    }

    // Everything at once, back to front.
    enum Item {
        Dot(usize),
        Triangle(usize),
        Edge([f64; 3], [f64; 3]),
        Path(usize),
        Anchor(usize),
    }
    let mut items: Vec<(i32, Item)> = Vec::new();
    for &i in &c.dots {
        items.push((depth(&chart, &v.points[i]), Item::Dot(i)));
    }
    for (k, t) in v.triangles.iter().enumerate() {
        let d = t.iter().map(|&i| depth(&chart, &v.points[i])).sum::<i32>() / 3;
        items.push((d, Item::Triangle(k)));
    }
    if let Some((a, b)) = v.box_m {
        let corner = |m: usize| {
            [
                if m & 1 == 0 { a[0] } else { b[0] },
                if m & 2 == 0 { a[1] } else { b[1] },
                if m & 4 == 0 { a[2] } else { b[2] },
            ]
        };
        for m in 0..8usize {
            for bit in [1usize, 2, 4] {
                if m & bit == 0 {
                    let (p, q) = (corner(m), corner(m | bit));
                    let mid = [
                        0.5 * (p[0] + q[0]),
                        0.5 * (p[1] + q[1]),
                        0.5 * (p[2] + q[2]),
                    ];
                    items.push((depth(&chart, &mid), Item::Edge(p, q)));
                }
            }
        }
    }
    for (k, a) in v.anchors.iter().enumerate() {
        items.push((depth(&chart, a), Item::Anchor(k)));
    }
    items.sort_by_key(|item| std::cmp::Reverse(item.0));
    items.extend((1..v.path.len()).map(|k| (i32::MIN, Item::Path(k))));

    let (z_lo, z_hi) = c.z_range();
    // Light from above, over the viewer's shoulder (robot coordinates).
    let light = {
        let l: [f64; 3] = [0.4, -0.5, 1.0];
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        [l[0] / n, l[1] / n, l[2] / n]
    };
    let outline = v.triangles.len() <= MAX_OUTLINED_TRIANGLES;
    let label_style = (FONT, 14)
        .into_font()
        .color(&ANCHOR_COLOR)
        .pos(Pos::new(HPos::Left, VPos::Bottom));
    for (_, item) in &items {
        match *item {
            Item::Dot(i) => {
                let p = &v.points[i];
                let t = (p[2] - z_lo) / (z_hi - z_lo);
                let col = colormap(&VIRIDIS, t);
                plot.draw(&Circle::new(pixel(&chart, p, base), 3, col.filled()))?;
            }
            Item::Triangle(k) => {
                let t = v.triangles[k];
                let [a, b, cc] = t.map(|i| v.points[i]);
                let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let w = [cc[0] - a[0], cc[1] - a[1], cc[2] - a[2]];
                let n = [
                    u[1] * w[2] - u[2] * w[1],
                    u[2] * w[0] - u[0] * w[2],
                    u[0] * w[1] - u[1] * w[0],
                ];
                let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                let lit = if len > 0.0 {
                    ((n[0] * light[0] + n[1] * light[1] + n[2] * light[2]) / len).abs()
                } else {
                    0.5
                };
                let f = 0.35 + 0.65 * lit;
                let shade = |c: u8| (f * f64::from(c) + (1.0 - f) * 20.0).round() as u8;
                let col = RGBColor(
                    shade(MESH_COLOR.0),
                    shade(MESH_COLOR.1),
                    shade(MESH_COLOR.2),
                );
                let pts: Vec<(i32, i32)> =
                    [a, b, cc].iter().map(|p| pixel(&chart, p, base)).collect();
                plot.draw(&Polygon::new(pts.clone(), col.filled()))?;
                if outline {
                    let mut closed = pts;
                    closed.push(closed[0]);
                    plot.draw(&PathElement::new(
                        closed,
                        RGBColor(30, 60, 90).mix(0.5).stroke_width(1),
                    ))?;
                }
            }
            Item::Edge(p, q) => {
                let pts = vec![pixel(&chart, &p, base), pixel(&chart, &q, base)];
                plot.draw(&DashedPathElement::new(
                    pts,
                    7,
                    5,
                    BOX_COLOR.stroke_width(1),
                ))?;
            }
            Item::Path(k) => {
                let pts = [
                    pixel(&chart, &v.path[k - 1], base),
                    pixel(&chart, &v.path[k], base),
                ];
                let (offsets, style) = match strokes {
                    Strokes::Vector => (vec![(0, 0)], BLACK.stroke_width(2)),
                    Strokes::Brush => (brush_offsets(2), BLACK.stroke_width(1)),
                };
                for (dx, dy) in offsets {
                    let shifted: Vec<(i32, i32)> =
                        pts.iter().map(|&(x, y)| (x + dx, y + dy)).collect();
                    plot.draw(&PathElement::new(shifted, style))?;
                }
            }
            Item::Anchor(k) => {
                let (x, y) = pixel(&chart, &v.anchors[k], base);
                draw_marker(&plot, (x, y), MarkerShape::Square, ANCHOR_COLOR)?;
                plot.draw(&Text::new(
                    format!("{}", k + 1),
                    (x + 8, y - 4),
                    label_style.clone(),
                ))?;
            }
        }
    }

    // Legend, and for dots a colour bar of the height.
    let legend_h = (legend.len() as u32 * LEGEND_ROW as u32 + 40).min(h / 2);
    let (legend_area, bar_area) = side.split_vertically(legend_h);
    draw_legend(&legend_area, &legend, 24)?;
    if !mesh {
        draw_colour_bar(
            &bar_area,
            (z_lo, z_hi),
            "height of the boundary point z [m]",
            60,
            100,
            |z| colormap(&VIRIDIS, (z - z_lo) / (z_hi - z_lo)),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("cprrm-plot-boundary-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    /// `n` points spread over the sphere of radius 0.5 m around (1, 1, 1)
    /// (a Fibonacci lattice).
    fn sphere(n: usize) -> Vec<[f64; 3]> {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        (0..n)
            .map(|k| {
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let phi = golden * k as f64;
                [
                    1.0 + 0.5 * r * phi.cos(),
                    1.0 + 0.5 * r * phi.sin(),
                    1.0 + 0.5 * z,
                ]
            })
            .collect()
    }

    fn view(points: Vec<[f64; 3]>, triangles: Vec<[usize; 3]>) -> BoundaryView {
        BoundaryView {
            points,
            triangles,
            label: "test boundary".into(),
            anchors: vec![
                [0.0, 0.0, 2.0],
                [2.0, 0.0, 2.0],
                [2.0, 2.0, 2.0],
                [0.0, 2.0, 2.0],
            ],
            box_m: Some(([0.0, 0.0, 0.0], [2.0, 2.0, 2.0])),
            path: vec![[0.8, 1.0, 1.0], [1.2, 1.0, 1.1]],
        }
    }

    fn count(svg: &Path, tag: &str) -> usize {
        std::fs::read_to_string(svg).unwrap().matches(tag).count()
    }

    /// Share of the PNG's pixels that are strongly coloured (not white, not
    /// grey, not black): the boundary's dots or mesh.
    fn coloured_share(png: &[u8]) -> f64 {
        let img = image::load_from_memory(png).unwrap().to_rgb8();
        let coloured = img
            .pixels()
            .filter(|p| {
                let [r, g, b] = p.0.map(i32::from);
                r.max(g).max(b) - r.min(g).min(b) > 40
            })
            .count();
        coloured as f64 / f64::from(img.width() * img.height())
    }

    #[test]
    fn every_boundary_point_is_one_dot_and_a_mesh_one_polygon_per_triangle() {
        let dir = scratch("count");
        let small = boundary_3d(&dir, "small", "t", &view(sphere(100), vec![])).unwrap();
        let n_small = count(&small.svg, "<circle");
        let large = boundary_3d(&dir, "large", "t", &view(sphere(400), vec![])).unwrap();
        assert_eq!(count(&large.svg, "<circle") - n_small, 300);
        // Dots cover a visible part of the picture; the PNG is the SVG's.
        let share = coloured_share(large.png_bytes());
        assert!(share > 0.01, "coloured share {share}");
        assert_eq!(std::fs::read(&large.png).unwrap(), large.png_bytes());

        let mesh = |depth: usize| {
            let (v, t) = cprrm::workspace::subdivided_octahedron(depth);
            let pts = v
                .iter()
                .map(|p| [1.0 + 0.5 * p.x, 1.0 + 0.5 * p.y, 1.0 + 0.5 * p.z])
                .collect();
            (pts, t)
        };
        let (p1, t1) = mesh(1);
        let (p2, t2) = mesh(2);
        assert_eq!((t1.len(), t2.len()), (32, 128));
        let m1 = boundary_3d(&dir, "m1", "t", &view(p1, t1)).unwrap();
        let m2 = boundary_3d(&dir, "m2", "t", &view(p2, t2)).unwrap();
        assert_eq!(count(&m2.svg, "<polygon") - count(&m1.svg, "<polygon"), 96);
        // A mesh draws no dots (nor a colour bar of their height).
        assert_eq!(count(&m2.svg, "<circle"), count(&m1.svg, "<circle"));
        let share = coloured_share(m2.png_bytes());
        assert!(share > 0.03, "coloured share {share}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn many_points_are_thinned_evenly_and_bad_views_are_refused() {
        // Every 2nd point of 2 MAX, every 3rd of one more.
        let c = boundary_chart("t", &view(sphere(2 * MAX_BOUNDARY_POINTS), vec![])).unwrap();
        assert_eq!(c.dots.len(), MAX_BOUNDARY_POINTS);
        assert!(c.dots.windows(2).all(|w| w[1] - w[0] == 2));
        let c = boundary_chart("t", &view(sphere(2 * MAX_BOUNDARY_POINTS + 1), vec![])).unwrap();
        assert_eq!(c.dots.len(), (2 * MAX_BOUNDARY_POINTS + 1).div_ceil(3));
        assert!(c.dots.windows(2).all(|w| w[1] - w[0] == 3));
        let c = boundary_chart("t", &view(sphere(MAX_BOUNDARY_POINTS), vec![])).unwrap();
        assert_eq!(c.dots.len(), MAX_BOUNDARY_POINTS);

        let err = boundary_chart("t", &view(vec![], vec![])).unwrap_err();
        assert!(err.to_string().contains("no boundary point"), "{err}");
        let err = boundary_chart("t", &view(sphere(3), vec![[0, 1, 3]])).unwrap_err();
        assert!(err.to_string().contains("[0, 1, 3]"), "{err}");
        let mut v = view(sphere(3), vec![]);
        v.anchors[1][2] = f64::NAN;
        let err = boundary_chart("t", &v).unwrap_err();
        assert!(err.to_string().contains("not finite"), "{err}");
    }
}
