//! Self-contained HTML reports.
//!
//! A report is one HTML file with inline CSS and the figures embedded as
//! base64 PNG data URIs, so it opens offline in any browser and can be mailed
//! as a single file. The PNGs are embedded from memory, as the run rendered
//! them ([`Figure::png_bytes`]), never read back from disk, so a page cannot
//! mix this run's text with another run's pictures. Links to the SVG and PNG
//! files are added when they sit below the report's directory. All text is
//! HTML-escaped.
//!
//! [`write_report`] writes the page of one run ([`RunReport`]): the verdict
//! with its reasons, a per-cable table of the key numbers, the region
//! timelines (winch 1 next to the paper's Section 4 values for the paper's
//! case), the figures and the scenario. [`write_page`] writes any sequence
//! of [`Section`]s (e.g. the page of a parameter sweep).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use base64::Engine as _;
use cprrm::sim::{Summary, Verdict};

use crate::figures::Figure;
use crate::output::atomic_write;

/// A part of a [`Page`].
#[derive(Debug, Clone, Copy)]
pub enum Section<'a> {
    /// Pre-formatted text (kept as is, in a monospaced block).
    Text {
        /// Section heading.
        heading: &'a str,
        /// The text.
        text: &'a str,
    },
    /// Plain paragraphs; blank lines separate paragraphs.
    Paragraphs {
        /// Section heading (empty: none).
        heading: &'a str,
        /// The text.
        text: &'a str,
    },
    /// A key/value table of a JSON value: scalars of nested objects appear
    /// under dotted keys (`stats.max_error_m`), array items under `key[i]`.
    Numbers {
        /// Section heading.
        heading: &'a str,
        /// The value to tabulate.
        value: &'a serde_json::Value,
    },
    /// The verdict of a run (`ok`, `warnings` or `failed`), prominently,
    /// with its reasons as a list.
    Verdict {
        /// The verdict.
        verdict: Verdict,
        /// The reasons, one per finding.
        reasons: &'a [String],
    },
    /// A table with a header row.
    Table {
        /// Section heading.
        heading: &'a str,
        /// Column headers.
        columns: &'a [String],
        /// Rows of cells.
        rows: &'a [Vec<String>],
    },
    /// A source listing, e.g. the scenario TOML, in full.
    Code {
        /// Section heading.
        heading: &'a str,
        /// The listing.
        text: &'a str,
    },
    /// Trusted HTML made by this crate (the animation of
    /// [`crate::animate::Animation::html_fragment`]), kept as it is.
    Html {
        /// Section heading.
        heading: &'a str,
        /// The markup.
        html: &'a str,
    },
    /// Figures with their captions, embedded as PNG.
    Figures {
        /// Section heading.
        heading: &'a str,
        /// The figures.
        figures: &'a [Figure],
    },
}

/// A report page: a title and its sections, in order.
#[derive(Debug, Clone)]
pub struct Page<'a> {
    /// Page title (also the `<title>`).
    pub title: &'a str,
    /// Sections, in order.
    pub sections: Vec<Section<'a>>,
}

/// What the report of one run shows.
#[derive(Debug, Clone, Copy)]
pub struct RunReport<'a> {
    /// Page title.
    pub title: &'a str,
    /// The run's summary: verdict, key numbers, region timelines.
    pub summary: &'a Summary,
    /// The summary in words (as printed on stdout), shown in full.
    pub summary_text: &'a str,
    /// The figures of the run (their PNGs are embedded from memory).
    pub figures: &'a [Figure],
    /// The scenario TOML, shown in full.
    pub scenario_toml: &'a str,
    /// Whether the run is the paper's case study (its robot and reference):
    /// then winch 1's region timeline is set next to the paper's Section 4
    /// values ([`PAPER_WINCH1_TIMELINE`]).
    pub paper_case: bool,
    /// The robot in motion, shown after the verdict (`None`: no
    /// animation, e.g. an empty trace).
    pub animation: Option<&'a crate::animate::Animation>,
}

/// Winch 1's region switches in the paper's Section 4 (Filipovic and Kevac,
/// the text under Figures 12 and 13): `(time [s], region entered, R [m])`.
/// It winds in `con` at `R = 0.018` m until 0.8 s, is in `smvar` from 0.8 to
/// 3.2 s, back in `con` at 0.018 m from 3.2 to 4.2 s, in `smvar` from 4.2
/// to 5.2 s (R falls to 0.0172 m), in `con` at 0.0172 m from 5.2 to 5.8 s,
/// and in `smvar` from 5.8 s to the end. The paper gives no `R` at the last
/// switch.
pub const PAPER_WINCH1_TIMELINE: [(f64, &str, Option<f64>); 5] = [
    (0.8, "smvar", Some(0.018)),
    (3.2, "con", Some(0.018)),
    (4.2, "smvar", Some(0.018)),
    (5.2, "con", Some(0.0172)),
    (5.8, "smvar", None),
];

/// Write the report of one run to `path` (atomically): title, the verdict
/// with its reasons, the summary in words, a per-cable table of the key
/// numbers (cables numbered from 1), the region timelines, every figure
/// with its caption, and the scenario TOML in full.
///
/// # Errors
/// If the file cannot be written.
pub fn write_report(path: &Path, report: &RunReport) -> Result<()> {
    let s = report.summary;
    let (finding_cols, finding_rows) = findings_table(s);
    let (cable_cols, cable_rows) = cable_table(s);
    let (run_cols, run_rows) = run_table(s);
    let (tl_cols, tl_rows) = timeline_table(s);
    let (w1_cols, w1_rows) = winch1_table(s, report.paper_case);
    let w1_heading = if report.paper_case {
        "Winch 1 region timeline against the paper (Section 4)"
    } else {
        "Winch 1 region timeline"
    };
    let animation = report.animation.map(|a| a.html_fragment());
    let mut sections = vec![Section::Verdict {
        verdict: s.verdict,
        reasons: &s.verdict_reasons,
    }];
    if let Some(html) = &animation {
        sections.push(Section::Html {
            heading: "The robot in motion",
            html,
        });
    }
    sections.extend([
        Section::Table {
            heading: "Findings (severities from [verdict])",
            columns: &finding_cols,
            rows: &finding_rows,
        },
        Section::Table {
            heading: "Key numbers per cable",
            columns: &cable_cols,
            rows: &cable_rows,
        },
        Section::Table {
            heading: "Run",
            columns: &run_cols,
            rows: &run_rows,
        },
    ]);
    if !w1_rows.is_empty() {
        sections.push(Section::Table {
            heading: w1_heading,
            columns: &w1_cols,
            rows: &w1_rows,
        });
    }
    sections.extend([
        Section::Table {
            heading: "Region timelines",
            columns: &tl_cols,
            rows: &tl_rows,
        },
        Section::Text {
            heading: "Summary",
            text: report.summary_text,
        },
        Section::Figures {
            heading: "Figures",
            figures: report.figures,
        },
        Section::Code {
            heading: "Scenario",
            text: report.scenario_toml,
        },
    ]);
    let page = Page {
        title: report.title,
        sections,
    };
    write_page(path, &page)
}

/// A number with `digits` decimals, or `–` if it is not finite.
fn num(v: f64, digits: usize) -> String {
    if v.is_finite() {
        // `+ 0.0` turns -0.0 (an empty sum) into 0.0.
        let v = v + 0.0;
        format!("{v:.digits$}")
    } else {
        "–".to_string()
    }
}

/// A number in scientific notation with 3 decimals, or `–` if it is not
/// finite.
fn sci(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3e}")
    } else {
        "–".to_string()
    }
}

/// The per-cable table: one row per quantity, one column per cable 1..n.
/// One row per finding: kind, severity, cables, intervals, worst value and
/// limit.
fn findings_table(s: &Summary) -> (Vec<String>, Vec<Vec<String>>) {
    let cols = [
        "kind",
        "severity",
        "cables",
        "intervals",
        "worst",
        "limit",
        "finding",
    ]
    .map(String::from)
    .to_vec();
    let value = |v: Option<f64>, unit: &str| v.map_or(String::new(), |v| format!("{v:.4} {unit}"));
    let rows = s
        .findings
        .iter()
        .map(|f| {
            let ivs = match f.intervals.as_slice() {
                [] => String::new(),
                [one] => format!("{:.3}-{:.3} s", one.t_start_s, one.t_end_s),
                [first, rest @ ..] => format!(
                    "{:.3}-{:.3} s and {} more",
                    first.t_start_s,
                    first.t_end_s,
                    rest.len()
                ),
            };
            vec![
                f.kind.key().to_string(),
                f.severity.as_str().to_string(),
                f.cables
                    .iter()
                    .map(|c| c.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                ivs,
                value(f.worst, f.unit),
                value(f.limit, f.unit),
                f.reason.clone(),
            ]
        })
        .collect();
    (cols, rows)
}

fn cable_table(s: &Summary) -> (Vec<String>, Vec<Vec<String>>) {
    let n = s.n_cables;
    let mut cols = vec!["quantity".to_string()];
    cols.extend((1..=n).map(|i| format!("cable {i}")));
    let per = |label: String, f: &dyn Fn(usize) -> String| {
        let mut row = vec![label];
        row.extend((0..n).map(f));
        row
    };
    let get = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(f64::NAN);
    let slack_word = if s.cable == "elastic" {
        "slack"
    } else {
        "negative tension"
    };
    let bad_time = |i: usize| -> f64 {
        s.tension_intervals
            .iter()
            .filter(|iv| iv.cable == i + 1)
            .map(|iv| iv.t_end_s - iv.t_start_s)
            .sum()
    };
    let timeline = |i: usize| s.regions.iter().find(|r| r.winch == i + 1);
    let rows = vec![
        per(
            format!("max |u| [V] (rating {} V)", fmt_float(s.rated_voltage_v)),
            &|i| num(get(&s.max_abs_voltage_v, i), 3),
        ),
        per("time on the voltage clamp [s]".into(), &|i| {
            num(get(&s.time_saturated_s, i), 3)
        }),
        per("min T [N]".into(), &|i| num(get(&s.min_tension_n, i), 4)),
        per(format!("time with {slack_word} [s]"), &|i| {
            num(bad_time(i), 3)
        }),
        per("max |θref − θ| [rad]".into(), &|i| {
            sci(get(&s.max_theta_error_rad, i))
        }),
        per("R at start [m]".into(), &|i| {
            timeline(i).map_or("–".into(), |t| num(t.initial_r_m, 4))
        }),
        per("region at start".into(), &|i| {
            timeline(i).map_or("–".into(), |t| t.initial_region.as_str().to_string())
        }),
        per("region switches".into(), &|i| {
            timeline(i).map_or("–".into(), |t| t.switches.len().to_string())
        }),
        per("layer changes".into(), &|i| {
            timeline(i).map_or("–".into(), |t| t.layer_changes.len().to_string())
        }),
    ];
    (cols, rows)
}

/// The run-wide numbers: a quantity/value table.
fn run_table(s: &Summary) -> (Vec<String>, Vec<Vec<String>>) {
    let cols = vec!["quantity".to_string(), "value".to_string()];
    let mm = |v: f64| num(v * 1e3, 4);
    let [ex, ey, ez] = s.max_position_error_xyz_m;
    let mut rows = vec![
        vec![
            "model".into(),
            format!(
                "{} formulation, {} cables, {} plant, {} cables",
                s.formulation, s.cable, s.plant, s.n_cables
            ),
        ],
        vec![
            "run".into(),
            if s.completed {
                format!("completed to t = {} s", num(s.t_reached_s, 3))
            } else {
                format!("stopped at t = {} s", num(s.t_reached_s, 4))
            },
        ],
        vec!["motion ends at [s]".into(), num(s.motion_end_s, 3)],
        vec![
            "max |pref − p| [mm]".into(),
            format!(
                "{} (x {}, y {}, z {})",
                mm(s.max_position_error_m),
                mm(ex),
                mm(ey),
                mm(ez)
            ),
        ],
        vec![
            "voltage margin [V]".into(),
            format!(
                "{} (rating {} V minus the largest |u|)",
                num(s.voltage_margin_v, 3),
                fmt_float(s.rated_voltage_v)
            ),
        ],
        vec![
            "time with a negative or slack cable [s]".into(),
            num(s.time_negative_or_slack_s, 3),
        ],
        vec![
            "largest cable-length residual [m]".into(),
            sci(s.max_constraint_residual_m),
        ],
        vec![
            "integrator".into(),
            format!(
                "{} rhs evaluations, {} accepted and {} rejected steps, {} events",
                s.stats.rhs_evals, s.stats.accepted, s.stats.rejected, s.stats.events
            ),
        ],
    ];
    if let Some(e) = &s.error {
        rows.push(vec!["stopped by".into(), e.clone()]);
    }
    (cols, rows)
}

/// Every winch's timeline in one row: start, then each switch.
fn timeline_table(s: &Summary) -> (Vec<String>, Vec<Vec<String>>) {
    let cols = vec![
        "winch".to_string(),
        "at t = 0".to_string(),
        "switches: t [s] → region (R [m])".to_string(),
    ];
    let rows = s
        .regions
        .iter()
        .map(|r| {
            let switches: Vec<String> = r
                .switches
                .iter()
                .map(|w| {
                    format!(
                        "{} → {} ({})",
                        num(w.t_s, 3),
                        w.region.as_str(),
                        num(w.r_m, 4)
                    )
                })
                .collect();
            vec![
                r.winch.to_string(),
                format!(
                    "{} (R = {} m)",
                    r.initial_region.as_str(),
                    num(r.initial_r_m, 4)
                ),
                if switches.is_empty() {
                    "none".to_string()
                } else {
                    switches.join("; ")
                },
            ]
        })
        .collect();
    (cols, rows)
}

/// Winch 1's switches, one per row; for the paper's case, next to the
/// paper's [`PAPER_WINCH1_TIMELINE`] and the difference.
fn winch1_table(s: &Summary, paper: bool) -> (Vec<String>, Vec<Vec<String>>) {
    let Some(w1) = s.regions.iter().find(|r| r.winch == 1) else {
        return (Vec::new(), Vec::new());
    };
    let mut cols: Vec<String> = ["switch", "region entered", "cprrm t [s]", "cprrm R [m]"]
        .iter()
        .map(|c| c.to_string())
        .collect();
    if paper {
        cols.extend(
            ["paper t [s]", "paper R [m]", "cprrm − paper [s]"]
                .iter()
                .map(|c| c.to_string()),
        );
    }
    let n = if paper {
        w1.switches.len().max(PAPER_WINCH1_TIMELINE.len())
    } else {
        w1.switches.len()
    };
    let rows = (0..n)
        .map(|k| {
            let ours = w1.switches.get(k);
            let theirs = paper.then(|| PAPER_WINCH1_TIMELINE.get(k)).flatten();
            let region = ours
                .map(|w| w.region.as_str())
                .or(theirs.map(|p| p.1))
                .unwrap_or("–");
            let mut row = vec![
                (k + 1).to_string(),
                region.to_string(),
                ours.map_or("–".into(), |w| num(w.t_s, 3)),
                ours.map_or("–".into(), |w| num(w.r_m, 4)),
            ];
            if paper {
                row.push(theirs.map_or("–".into(), |p| num(p.0, 1)));
                row.push(theirs.and_then(|p| p.2).map_or("–".into(), |r| num(r, 4)));
                let same_region =
                    matches!((ours, theirs), (Some(w), Some(p)) if w.region.as_str() == p.1);
                row.push(match (ours, theirs) {
                    (Some(w), Some(p)) if same_region => format!("{:+.3}", w.t_s - p.0),
                    (Some(_), Some(_)) => "other region".into(),
                    _ => "–".into(),
                });
            }
            row
        })
        .collect();
    (cols, rows)
}

/// Write `page` as one self-contained HTML file at `path` (atomically).
///
/// # Errors
/// If the file cannot be written.
pub fn write_page(path: &Path, page: &Page) -> Result<()> {
    let base = path.parent().filter(|p| !p.as_os_str().is_empty());
    let html = render_page(page, base)?;
    atomic_write(path, html.as_bytes())
}

/// Render `page` to HTML. Figure files below `base_dir` get relative links.
///
/// # Errors
/// None today (the figures are embedded from memory); kept for renderers
/// that may fail.
pub fn render_page(page: &Page, base_dir: Option<&Path>) -> Result<String> {
    let mut h = String::with_capacity(64 * 1024);
    let title = escape(page.title);
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    let _ = writeln!(h, "<title>{title}</title>");
    let _ = writeln!(
        h,
        "<style>{CSS}{}</style>\n</head>\n<body>\n<main>",
        crate::animate::ANIMATION_CSS
    );
    let _ = writeln!(h, "<h1>{title}</h1>");

    let figures: Vec<&Figure> = page
        .sections
        .iter()
        .filter_map(|s| match s {
            Section::Figures { figures, .. } => Some(figures.iter()),
            _ => None,
        })
        .flatten()
        .collect();
    if figures.len() > 1 {
        h.push_str("<nav><strong>Figures:</strong> ");
        for (k, f) in figures.iter().enumerate() {
            if k > 0 {
                h.push_str(" · ");
            }
            let label = match f.number {
                Some(n) => format!("{n}"),
                None => f.title.clone(),
            };
            let _ = write!(
                h,
                "<a href=\"#{}\" title=\"{}\">{}</a>",
                escape(&f.stem),
                escape(&f.caption()),
                escape(&label)
            );
        }
        h.push_str("</nav>\n");
    }

    for section in &page.sections {
        match *section {
            Section::Text { heading, text } => {
                heading_html(&mut h, heading);
                let _ = writeln!(h, "<pre class=\"summary\">{}</pre>", escape(text));
            }
            Section::Paragraphs { heading, text } => {
                heading_html(&mut h, heading);
                for para in text.split("\n\n").map(str::trim).filter(|p| !p.is_empty()) {
                    let _ = writeln!(h, "<p>{}</p>", escape(para));
                }
            }
            Section::Numbers { heading, value } => {
                heading_html(&mut h, heading);
                let mut rows = Vec::new();
                flatten_json("", value, &mut rows);
                h.push_str("<table class=\"numbers\">\n<thead><tr><th>quantity</th><th>value</th></tr></thead>\n<tbody>\n");
                for (k, v) in rows {
                    let _ = writeln!(h, "<tr><td>{}</td><td>{}</td></tr>", escape(&k), escape(&v));
                }
                h.push_str("</tbody></table>\n");
            }
            Section::Verdict { verdict, reasons } => {
                let (class, words) = match verdict {
                    Verdict::Ok => ("ok", "nothing to report"),
                    Verdict::Warnings => ("warnings", "the run completed, with findings"),
                    Verdict::Failed => ("failed", "an error stopped the run"),
                };
                let _ = write!(
                    h,
                    "<section class=\"verdict {class}\">\n<p class=\"verdict-line\">Verdict: <strong>{}</strong> <span>({words})</span></p>\n",
                    escape(verdict.as_str())
                );
                if !reasons.is_empty() {
                    h.push_str("<ul>\n");
                    for r in reasons {
                        let _ = writeln!(h, "<li>{}</li>", escape(r));
                    }
                    h.push_str("</ul>\n");
                }
                h.push_str("</section>\n");
            }
            Section::Table {
                heading,
                columns,
                rows,
            } => {
                heading_html(&mut h, heading);
                h.push_str("<table>\n<thead><tr>");
                for c in columns {
                    let _ = write!(h, "<th>{}</th>", escape(c));
                }
                h.push_str("</tr></thead>\n<tbody>\n");
                for row in rows {
                    h.push_str("<tr>");
                    for cell in row {
                        let _ = write!(h, "<td>{}</td>", escape(cell));
                    }
                    h.push_str("</tr>\n");
                }
                h.push_str("</tbody></table>\n");
            }
            Section::Code { heading, text } => {
                heading_html(&mut h, heading);
                let _ = writeln!(h, "<pre class=\"code\">{}</pre>", escape(text));
            }
            Section::Html { heading, html } => {
                heading_html(&mut h, heading);
                h.push_str(html);
            }
            Section::Figures { heading, figures } => {
                heading_html(&mut h, heading);
                for f in figures {
                    figure_html(&mut h, f, base_dir)?;
                }
            }
        }
    }
    h.push_str("</main>\n</body>\n</html>\n");
    Ok(h)
}

fn heading_html(h: &mut String, heading: &str) {
    if !heading.is_empty() {
        let _ = writeln!(h, "<h2>{}</h2>", escape(heading));
    }
}

fn figure_html(h: &mut String, f: &Figure, base_dir: Option<&Path>) -> Result<()> {
    // From memory: the bytes this run rendered and wrote, not the file,
    // which a concurrent run may have replaced.
    let data = base64::engine::general_purpose::STANDARD.encode(f.png_bytes());
    let caption = escape(&f.caption());
    let _ = write!(
        h,
        "<figure id=\"{}\">\n<img src=\"data:image/png;base64,{data}\" alt=\"{caption}\">\n<figcaption>{caption}",
        escape(&f.stem)
    );
    let links: Vec<String> = [("SVG", &f.svg), ("PNG", &f.png)]
        .iter()
        .filter_map(|(name, p)| {
            let rel = base_dir.and_then(|b| p.strip_prefix(b).ok())?;
            Some(format!("<a href=\"{}\">{name}</a>", escape(&url_path(rel))))
        })
        .collect();
    if !links.is_empty() {
        let _ = write!(h, " <span class=\"links\">({})</span>", links.join(", "));
    }
    h.push_str("</figcaption>\n</figure>\n");
    Ok(())
}

/// A relative path as a URL path, with `/` separators and the characters
/// that would break a URL percent-encoded.
fn url_path(p: &Path) -> String {
    let parts: Vec<String> = p
        .components()
        .map(|c| {
            let s = c.as_os_str().to_string_lossy();
            let mut out = String::with_capacity(s.len());
            for ch in s.chars() {
                match ch {
                    '%' => out.push_str("%25"),
                    ' ' => out.push_str("%20"),
                    '#' => out.push_str("%23"),
                    '?' => out.push_str("%3F"),
                    _ => out.push(ch),
                }
            }
            out
        })
        .collect();
    parts.join("/")
}

/// Escape text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + s.len() / 8);
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(ch),
        }
    }
    out
}

/// Flatten a JSON value into `(dotted key, formatted value)` rows.
fn flatten_json(prefix: &str, v: &serde_json::Value, rows: &mut Vec<(String, String)>) {
    use serde_json::Value;
    let key = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match v {
        Value::Object(map) => {
            if map.is_empty() && !prefix.is_empty() {
                rows.push((prefix.to_string(), "{}".to_string()));
            }
            for (k, v) in map {
                flatten_json(&key(k), v, rows);
            }
        }
        Value::Array(items) if items.iter().all(is_scalar) => {
            let cells: Vec<String> = items.iter().map(fmt_scalar).collect();
            let name = if prefix.is_empty() { "value" } else { prefix };
            rows.push((name.to_string(), format!("[{}]", cells.join(", "))));
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                flatten_json(&format!("{prefix}[{i}]"), v, rows);
            }
        }
        scalar => {
            let name = if prefix.is_empty() { "value" } else { prefix };
            rows.push((name.to_string(), fmt_scalar(scalar)));
        }
    }
}

fn is_scalar(v: &serde_json::Value) -> bool {
    !matches!(
        v,
        serde_json::Value::Object(_) | serde_json::Value::Array(_)
    )
}

/// A JSON scalar for a table cell; floats with 6 significant digits.
fn fmt_scalar(v: &serde_json::Value) -> String {
    use serde_json::Value;
    match v {
        Value::Null => "–".to_string(),
        Value::Bool(b) => b.to_string(),
        Value::String(s) => s.clone(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.to_string()
            } else if let Some(u) = n.as_u64() {
                u.to_string()
            } else {
                n.as_f64().map_or_else(|| n.to_string(), fmt_float)
            }
        }
        other => other.to_string(),
    }
}

fn fmt_float(x: f64) -> String {
    if x == 0.0 {
        return "0".to_string();
    }
    let a = x.abs();
    if (1e-3..1e6).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.5e}")
    }
}

const CSS: &str = "
body { font-family: 'DejaVu Sans', Verdana, Arial, sans-serif; color: #222; background: #fafafa; margin: 0; }
main { max-width: 1180px; margin: 0 auto; padding: 1em 2em 3em; background: #fff; }
h1 { font-size: 1.6em; border-bottom: 2px solid #1f77b4; padding-bottom: .3em; }
h2 { font-size: 1.25em; margin-top: 1.8em; color: #1f4e79; }
nav { font-size: .9em; line-height: 1.8; }
nav a { text-decoration: none; color: #1f77b4; }
pre { background: #f4f4f4; border: 1px solid #ddd; padding: .8em 1em; overflow-x: auto; font-size: .88em; line-height: 1.35; }
pre.summary { white-space: pre-wrap; }
table { border-collapse: collapse; font-size: .9em; margin: .5em 0; }
th, td { border: 1px solid #ccc; padding: .25em .7em; text-align: left; vertical-align: top; }
th { background: #eef3f8; }
table.numbers td:nth-child(2) { font-family: 'DejaVu Sans Mono', monospace; text-align: right; }
figure { margin: 1.5em 0; page-break-inside: avoid; }
figure img { max-width: 100%; height: auto; border: 1px solid #e4e4e4; }
figcaption { font-size: .95em; margin-top: .3em; }
figcaption .links { font-size: .85em; color: #666; }
section.verdict { border-left: 8px solid; padding: .6em 1.2em; margin: 1em 0 1.5em; border-radius: 3px; }
section.verdict p.verdict-line { font-size: 1.35em; margin: .2em 0; }
section.verdict p.verdict-line strong { text-transform: uppercase; letter-spacing: .05em; }
section.verdict p.verdict-line span { font-size: .7em; color: #444; }
section.verdict ul { margin: .4em 0 .2em; }
section.verdict.ok { border-color: #2ca02c; background: #eef8ee; }
section.verdict.warnings { border-color: #e6a100; background: #fff7e0; }
section.verdict.failed { border-color: #d62728; background: #fdecec; }
";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figures::line_plot;
    use crate::output::scratch_dir;

    fn two_figures(dir: &Path) -> Vec<Figure> {
        ["fig03_a", "fig04_b"]
            .iter()
            .enumerate()
            .map(|(k, stem)| {
                let points = vec![(0.0, 1.0), (1.0, 2.0 + k as f64)];
                let mut f = line_plot(
                    dir,
                    stem,
                    "Speed <vc>",
                    "t [s]",
                    "v",
                    &[("a".into(), points)],
                )
                .unwrap();
                f.number = Some(3 + k as u32);
                f
            })
            .collect()
    }

    /// The paper's case, run once for the report tests.
    fn paper_summary() -> Summary {
        let model = cprrm_scenario::Scenario::paper().build().unwrap();
        cprrm::sim::run(&model).summary
    }

    /// The base64 payloads of the `<img>` tags, decoded.
    fn embedded(html: &str) -> Vec<Vec<u8>> {
        html.split("src=\"data:image/png;base64,")
            .skip(1)
            .map(|rest| {
                let b64 = &rest[..rest.find('"').unwrap()];
                base64::engine::general_purpose::STANDARD
                    .decode(b64)
                    .unwrap()
            })
            .collect()
    }

    #[test]
    fn page_embeds_every_figure_and_escapes_text() {
        let dir = scratch_dir("report");
        let figs = two_figures(&dir);
        let toml = "name = \"a<b & c>\"\n[carrier]\nmass_kg = 2.5\n";
        let summary = serde_json::json!({
            "max_position_error_m": 0.0012345678,
            "winch": [{"r_min_m": 0.018}, {"r_min_m": 0.0184}],
            "tension": {"min_n": -3.5, "where": "<t=3.1 s>"},
            "theta_rad": [1.0, 2.5],
        });
        let page = Page {
            title: "Run <1>",
            sections: vec![
                Section::Text {
                    heading: "Summary",
                    text: "all good & fine",
                },
                Section::Numbers {
                    heading: "Numbers",
                    value: &summary,
                },
                Section::Figures {
                    heading: "Figures",
                    figures: &figs,
                },
                Section::Code {
                    heading: "Scenario",
                    text: toml,
                },
            ],
        };
        let path = dir.join("report.html");
        write_page(&path, &page).unwrap();
        let html = std::fs::read_to_string(&path).unwrap();
        assert!(html.starts_with("<!DOCTYPE html>"));
        assert!(html.contains("<title>Run &lt;1&gt;</title>"));
        assert!(html.contains("name = &quot;a&lt;b &amp; c&gt;&quot;"));
        assert!(!html.contains("a<b") && !html.contains("<vc>"));
        assert!(html.contains("all good &amp; fine"));
        assert!(html.contains("&lt;t=3.1 s&gt;"));
        assert!(html.contains("<td>winch[1].r_min_m</td><td>0.0184</td>"));
        assert!(html.contains("<td>max_position_error_m</td><td>0.00123457</td>"));
        assert!(html.contains("<td>theta_rad</td><td>[1, 2.5]</td>"));
        assert_eq!(embedded(&html).len(), figs.len());
        for f in &figs {
            assert!(html.contains(&escape(&f.caption())), "{}", f.caption());
            assert!(html.contains(&format!("id=\"{}\"", f.stem)));
            assert!(html.contains(&format!("href=\"{}.svg\"", f.stem)));
        }
        assert!(
            !html.contains("http://") && !html.contains("https://"),
            "no network"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Regression: the report read the PNGs back from disk, so a second run
    /// into the same directory could put its figures under this run's text.
    #[test]
    fn report_embeds_the_pngs_this_run_rendered_not_the_files_on_disk() {
        let dir = scratch_dir("memory");
        let figs = two_figures(&dir);
        // Another run replaces one PNG and deletes the other.
        std::fs::write(&figs[0].png, b"\x89PNG\r\n\x1a\nsomeone else's picture").unwrap();
        std::fs::remove_file(&figs[1].png).unwrap();
        let page = Page {
            title: "Sweep",
            sections: vec![Section::Figures {
                heading: "Plots",
                figures: &figs,
            }],
        };
        let path = dir.join("index.html");
        write_page(&path, &page).unwrap();
        let html = std::fs::read_to_string(&path).unwrap();
        let images = embedded(&html);
        assert_eq!(images.len(), 2);
        for (img, f) in images.iter().zip(&figs) {
            assert!(img.starts_with(b"\x89PNG\r\n\x1a\n") && img.len() > 5_000);
            assert_eq!(img.as_slice(), f.png_bytes(), "{}", f.stem);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn page_with_table_and_paragraphs() {
        let columns = vec!["k".to_string(), "error <m>".to_string()];
        let rows = vec![vec!["1".to_string(), "0.5".to_string()]];
        let page = Page {
            title: "Sweep",
            sections: vec![
                Section::Paragraphs {
                    heading: "",
                    text: "first\n\nsecond",
                },
                Section::Table {
                    heading: "Cases",
                    columns: &columns,
                    rows: &rows,
                },
            ],
        };
        let html = render_page(&page, None).unwrap();
        assert!(html.contains("<p>first</p>\n<p>second</p>"));
        assert!(html.contains("<th>error &lt;m&gt;</th>"));
    }

    /// Regression: the key numbers were ~100 rows of flattened JSON with the
    /// winches numbered from 0, and the verdict was not shown.
    #[test]
    fn run_report_shows_the_verdict_a_per_cable_table_and_the_paper_timeline() {
        let dir = scratch_dir("run-report");
        let summary = paper_summary();
        // Precondition: the paper's case warns (cable 3 pushes, rigid model).
        assert_eq!(summary.verdict, Verdict::Warnings);
        assert!(!summary.verdict_reasons.is_empty());
        let figs = two_figures(&dir);
        let path = dir.join("report.html");
        let report = RunReport {
            title: "cprrm: paper-case-study",
            summary: &summary,
            summary_text: "run: completed",
            figures: &figs,
            scenario_toml: "name = \"paper-case-study\"\n",
            paper_case: true,
            animation: None,
        };
        write_report(&path, &report).unwrap();
        let html = std::fs::read_to_string(&path).unwrap();
        // The verdict comes first, before any table, with its reasons.
        let v = html
            .find("class=\"verdict warnings\"")
            .expect("verdict box");
        assert!(v < html.find("<table").unwrap());
        assert!(html.contains("Verdict: <strong>warnings</strong>"));
        for r in &summary.verdict_reasons {
            assert!(html.contains(&format!("<li>{}</li>", escape(r))), "{r}");
        }
        // Cables numbered from 1, as columns; no flattened JSON keys.
        assert!(
            html.contains("<th>quantity</th><th>cable 1</th><th>cable 2</th><th>cable 3</th></tr>")
        );
        assert!(!html.contains("cable 0") && !html.contains("[0]"));
        assert!(!html.contains("regions[") && !html.contains("stats.rhs_evals"));
        let row = |label: &str| {
            let start = html
                .find(&format!("<td>{label}"))
                .unwrap_or_else(|| panic!("{label}"));
            html[start..start + html[start..].find("</tr>").unwrap()].to_string()
        };
        let u = row("max |u| [V] (rating 12 V)");
        for v in &summary.max_abs_voltage_v {
            assert!(u.contains(&format!("<td>{v:.3}</td>")), "{u}");
        }
        assert!(row("min T [N]").contains(&format!("<td>{:.4}</td>", summary.min_tension_n[2])));
        assert!(html.contains("<td>time on the voltage clamp [s]"));
        assert!(html.contains("<td>max |θref − θ| [rad]"));
        // Winch 1's timeline next to the paper's Section 4 values.
        assert!(html.contains("against the paper (Section 4)"));
        let w1 = &summary.regions[0].switches;
        assert_eq!(w1.len(), PAPER_WINCH1_TIMELINE.len(), "precondition");
        for (w, p) in w1.iter().zip(PAPER_WINCH1_TIMELINE) {
            assert_eq!(w.region.as_str(), p.1);
            let cells = format!(
                "<td>{}</td><td>{:.3}</td><td>{:.4}</td><td>{:.1}</td>",
                p.1, w.t_s, w.r_m, p.0
            );
            assert!(html.contains(&cells), "{cells}");
            assert!((w.t_s - p.0).abs() < 0.3, "within 0.3 s of the paper");
        }
        // Not the paper's case: no paper column.
        let other = RunReport {
            paper_case: false,
            animation: None,
            ..report
        };
        write_report(&path, &other).unwrap();
        let html = std::fs::read_to_string(&path).unwrap();
        assert!(!html.contains("paper t [s]") && html.contains("Winch 1 region timeline"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn floats_are_short() {
        assert_eq!(fmt_float(0.018000000000000002), "0.018");
        assert_eq!(fmt_float(12345.678), "12345.7");
        assert_eq!(fmt_float(-2.5e-7), "-2.50000e-7");
    }
}
