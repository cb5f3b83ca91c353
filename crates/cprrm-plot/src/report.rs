//! Self-contained HTML reports.
//!
//! A report is one HTML file with inline CSS and the figures embedded as
//! base64 PNG data URIs, so it opens offline in any browser and can be mailed
//! as a single file. Links to the SVG and PNG files are added when they sit
//! below the report's directory. All text is HTML-escaped.
//!
//! [`write_report`] writes the page of one run; [`write_page`] writes any
//! sequence of [`Section`]s (e.g. the page of a parameter sweep).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use base64::Engine as _;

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

/// Write the report of one run to `path`: title, the summary in words, a
/// table of the numbers in `summary_json`, every figure with its caption, and
/// the scenario TOML in full.
///
/// # Errors
/// If a figure's PNG cannot be read or the file cannot be written.
pub fn write_report(
    path: &Path,
    title: &str,
    scenario_toml: &str,
    summary_text: &str,
    summary_json: &serde_json::Value,
    figures: &[Figure],
) -> Result<()> {
    let page = Page {
        title,
        sections: vec![
            Section::Text {
                heading: "Summary",
                text: summary_text,
            },
            Section::Numbers {
                heading: "Key numbers",
                value: summary_json,
            },
            Section::Figures {
                heading: "Figures",
                figures,
            },
            Section::Code {
                heading: "Scenario",
                text: scenario_toml,
            },
        ],
    };
    write_page(path, &page)
}

/// Write `page` as one self-contained HTML file at `path` (atomically).
///
/// # Errors
/// If a figure's PNG cannot be read or the file cannot be written.
pub fn write_page(path: &Path, page: &Page) -> Result<()> {
    let base = path.parent().filter(|p| !p.as_os_str().is_empty());
    let html = render_page(page, base)?;
    atomic_write(path, html.as_bytes())
}

/// Render `page` to HTML. Figure files below `base_dir` get relative links.
///
/// # Errors
/// If a figure's PNG cannot be read.
pub fn render_page(page: &Page, base_dir: Option<&Path>) -> Result<String> {
    let mut h = String::with_capacity(64 * 1024);
    let title = escape(page.title);
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    let _ = writeln!(h, "<title>{title}</title>");
    let _ = writeln!(h, "<style>{CSS}</style>\n</head>\n<body>\n<main>");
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
    let png = std::fs::read(&f.png)
        .with_context(|| format!("cannot read figure {} for the report", f.png.display()))?;
    let data = base64::engine::general_purpose::STANDARD.encode(png);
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
";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figures::line_plot;
    use crate::output::scratch_dir;

    #[test]
    fn report_embeds_every_figure_and_escapes_text() {
        let dir = scratch_dir("report");
        // Two small figures keep this test quick; `figures` tests the run figures.
        let figs: Vec<Figure> = ["fig03_a", "fig04_b"]
            .iter()
            .enumerate()
            .map(|(k, stem)| {
                let points = vec![(0.0, 1.0), (1.0, 2.0 + k as f64)];
                let mut f = line_plot(
                    &dir,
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
            .collect();
        let toml = "name = \"a<b & c>\"\n[carrier]\nmass_kg = 2.5\n";
        let summary = serde_json::json!({
            "max_position_error_m": 0.0012345678,
            "steps": 6300,
            "ok": true,
            "winch": [{"r_min_m": 0.018}, {"r_min_m": 0.0184}],
            "tension": {"min_n": -3.5, "where": "<t=3.1 s>"},
            "theta_rad": [1.0, 2.5],
        });
        let path = dir.join("report.html");
        write_report(&path, "Run <1>", toml, "all good & fine", &summary, &figs).unwrap();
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
        assert_eq!(
            html.matches("src=\"data:image/png;base64,").count(),
            figs.len()
        );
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

    #[test]
    fn page_with_table_and_missing_png_errors() {
        let dir = scratch_dir("page");
        let fig = line_plot(
            &dir,
            "sweep",
            "Sweep",
            "k",
            "e",
            &[("a".to_string(), vec![(0.0, 1.0), (1.0, 2.0)])],
        )
        .unwrap();
        let columns = vec!["k".to_string(), "error <m>".to_string()];
        let rows = vec![vec!["1".to_string(), "0.5".to_string()]];
        let figures = vec![fig.clone()];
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
                Section::Figures {
                    heading: "Plots",
                    figures: &figures,
                },
            ],
        };
        let path = dir.join("index.html");
        write_page(&path, &page).unwrap();
        let html = std::fs::read_to_string(&path).unwrap();
        assert!(html.contains("<p>first</p>\n<p>second</p>"));
        assert!(html.contains("<th>error &lt;m&gt;</th>"));
        assert!(html.contains("Sweep</figcaption>") || html.contains("Sweep <span"));

        std::fs::remove_file(&fig.png).unwrap();
        let err = write_page(&path, &page).unwrap_err();
        assert!(format!("{err:#}").contains("sweep.png"), "{err:#}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn floats_are_short() {
        assert_eq!(fmt_float(0.018000000000000002), "0.018");
        assert_eq!(fmt_float(12345.678), "12345.7");
        assert_eq!(fmt_float(-2.5e-7), "-2.50000e-7");
    }
}
