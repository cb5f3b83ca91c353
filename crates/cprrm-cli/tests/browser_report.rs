//! The animation of `report.html` (and of `cprrm animate`) in a real
//! browser: headless Chromium loads the page without script errors, the
//! animation runs, and at a stated time the cable end points the page draws
//! agree with `trace.csv` at that time; a screenshot at that time shows the
//! cables where the trace puts them (`target/tmp/browser/paper/report-t3-top.png`).
//!
//! Needs Debian's `chromium` (`/usr/bin/chromium`, or `CPRRM_CHROMIUM`).
//! Without it the tests print why and pass, unless `CPRRM_REQUIRE_BROWSER`
//! is set, as `.ci/run` does: then a missing browser fails them.

use std::path::{Path, PathBuf};
use std::process::Command;

use assert_cmd::cargo::CommandCargoExt;
use cprrm_scenario::Scenario;
use nalgebra::Vector3;

/// The browser, or `None` (with the reason printed) when the test is to be
/// skipped.
fn chromium() -> Option<PathBuf> {
    let candidates: Vec<PathBuf> = std::env::var_os("CPRRM_CHROMIUM")
        .map(PathBuf::from)
        .into_iter()
        .chain(["/usr/bin/chromium", "/usr/bin/chromium-browser"].map(PathBuf::from))
        .collect();
    if let Some(found) = candidates.into_iter().find(|p| p.is_file()) {
        return Some(found);
    }
    let why = "no chromium at /usr/bin/chromium (apt-get install chromium) or $CPRRM_CHROMIUM";
    if std::env::var_os("CPRRM_REQUIRE_BROWSER").is_some() {
        panic!("CPRRM_REQUIRE_BROWSER is set but there is {why}");
    }
    eprintln!("browser test skipped: {why}");
    None
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("browser")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Chromium headless, as `.ci/run`'s machine allows it, with a fresh
/// profile; returns stdout and checks that the page logged nothing to its
/// console.
fn browse(chrome: &Path, profile: &Path, extra: &[&str], url: &str) -> String {
    let out = Command::new(chrome)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--force-device-scale-factor=1",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("chromium starts");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "chromium failed: {stderr}");
    let console: Vec<&str> = stderr.lines().filter(|l| l.contains(":CONSOLE")).collect();
    assert!(
        console.is_empty(),
        "the page wrote to its console: {console:#?}"
    );
    String::from_utf8(out.stdout).unwrap()
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&amp;", "&")
}

/// The JSON text of `<pre id="ID" ...>` in a dumped DOM.
fn pre_json(dom: &str, id: &str) -> serde_json::Value {
    let open = format!("id=\"{id}\"");
    let at = dom
        .find(&open)
        .unwrap_or_else(|| panic!("the page has no #{id}:\n{}", &dom[..dom.len().min(2000)]));
    let start = at + dom[at..].find('>').unwrap() + 1;
    let end = start + dom[start..].find("</pre>").unwrap();
    serde_json::from_str(&unescape(&dom[start..end]))
        .unwrap_or_else(|e| panic!("#{id} is not JSON ({e}): {}", &dom[start..end]))
}

/// A column of a trace.csv by name.
fn column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header
        .iter()
        .position(|h| *h == name)
        .unwrap_or_else(|| panic!("trace.csv has no column {name}"));
    lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

/// The row of `t` in the trace (the sample at that time).
fn row_at(t: &[f64], at: f64) -> usize {
    let k = t
        .iter()
        .position(|&x| (x - at).abs() < 1e-9)
        .unwrap_or_else(|| panic!("the trace has no sample at t = {at}"));
    k
}

fn v3(v: &serde_json::Value) -> Vector3<f64> {
    let a = v.as_array().expect("a point is an array");
    Vector3::new(
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    )
}

fn assert_no_page_errors(dom: &str) {
    let errors = pre_json(dom, "cprrm-anim-errors");
    assert_eq!(errors, serde_json::json!([]), "script errors on the page");
}

/// The paper's case: report.html at t = 3 s in the side view.
#[test]
fn report_animation_runs_and_draws_the_cables_where_the_trace_says() {
    let Some(chrome) = chromium() else { return };
    let dir = tmp_dir("paper");
    let run = dir.join("run");
    let status = Command::cargo_bin("cprrm")
        .unwrap()
        .args(["simulate", "--quiet", "--out"])
        .arg(&run)
        .status()
        .unwrap();
    assert!(status.success());
    let page = run.join("report.html");
    let url = format!("file://{}", page.display());
    let csv = std::fs::read_to_string(run.join("trace.csv")).unwrap();

    // The animation runs: 2.5 s of (virtual) time after loading, the clock
    // has advanced and frames were drawn.
    let dom = browse(
        &chrome,
        &dir.join("profile1"),
        &["--virtual-time-budget=2500", "--dump-dom"],
        &url,
    );
    assert_no_page_errors(&dom);
    let state = pre_json(&dom, "cprrm-anim-state");
    assert_eq!(state["playing"], true);
    let t_played = state["t"].as_f64().unwrap();
    assert!(
        t_played > 1.0,
        "the animation did not run: t = {t_played} s after 2.5 s"
    );
    assert!(state["frames_drawn"].as_u64().unwrap() > 10, "{state}");

    // At the stated time the page's cable ends are the trace's.
    let at = 3.0;
    let seek = format!("{url}#t={at}&view=top");
    // The window of the screenshot below, so that the canvas sits where it
    // is drawn there.
    let window = "--window-size=1200,1400";
    let dom = browse(
        &chrome,
        &dir.join("profile2"),
        &["--virtual-time-budget=500", window, "--dump-dom"],
        &seek,
    );
    assert_no_page_errors(&dom);
    let state = pre_json(&dom, "cprrm-anim-state");
    assert_eq!(state["t"].as_f64().unwrap(), at);
    assert_eq!(state["playing"], false);
    let k = row_at(&column(&csv, "t"), at);
    let p = Vector3::new(
        column(&csv, "x")[k],
        column(&csv, "y")[k],
        column(&csv, "z")[k],
    );
    let geometry = Scenario::paper().build().unwrap().dynamics.kin.geometry;
    let cables = state["cables"].as_array().unwrap();
    assert_eq!(cables.len(), 3);
    let mut worst = 0.0f64;
    for (i, (c, route)) in cables.iter().zip(geometry.routes()).enumerate() {
        assert_eq!(c["cable"].as_u64(), Some(i as u64 + 1));
        let end = v3(&c["platform_m"]);
        let anchor = v3(&c["anchor_m"]);
        worst = worst
            .max((end - p).amax())
            .max((anchor - route.anchor_m).amax());
        assert_eq!(
            c["ring_end_m"].is_null(),
            route.ring_end_m.is_none(),
            "cable {}",
            i + 1
        );
    }
    assert!(
        worst < 1e-6,
        "the page's cable ends differ from trace.csv at t = {at} s by {worst} m"
    );
    eprintln!("paper, t = {at} s: the page's cable ends within {worst:.1e} m of trace.csv");

    // The screenshot at that time (top view, where the paper's three cables
    // do not overlap): each cable's colour along the segment from its
    // anchor to the trace's carrier position, projected with the page's
    // scale.
    let shot = dir.join("report-t3-top.png");
    browse(
        &chrome,
        &dir.join("profile3"),
        &[
            "--virtual-time-budget=500",
            window,
            &format!("--screenshot={}", shot.display()),
        ],
        &seek,
    );
    let canvas = &state["canvas"];
    let (img, width) = read_png(&shot);
    let colours = [(31, 119, 180), (255, 127, 14), (44, 160, 44)];
    for (i, route) in geometry.routes().iter().enumerate() {
        let mut hits = 0;
        let mut probed = Vec::new();
        for w in [0.3, 0.5, 0.7] {
            let q = route.anchor_m + (p - route.anchor_m) * w;
            let (x, y) = to_screen(canvas, q.x, q.y);
            probed.push((x, y));
            if near_colour(&img, width, x, y, colours[i]) {
                hits += 1;
            }
        }
        assert!(
            hits >= 2,
            "cable {} is not drawn where the trace puts it ({hits} of 3 points, pixels {probed:?}, canvas {canvas})",
            i + 1
        );
    }
    eprintln!("screenshot at t = {at} s: {}", shot.display());
}

/// A 6-DOF platform: `cprrm animate --run` on a 3R3T run; the attachments
/// turn with the trace's a, b, c.
#[test]
fn animate_page_turns_the_platform_with_the_trace() {
    let Some(chrome) = chromium() else { return };
    let dir = tmp_dir("ipanema1");
    let run = dir.join("run");
    // A turn along the path (slerp to c = 0.2 rad): the feedforward holds
    // a constant orientation to 1e-7 rad, which would test nothing of R.
    let common = [
        "--preset",
        "ipanema1",
        "--set",
        "simulation.duration_s=1",
        "--set",
        "platform.orientation_end_rad=[0.05,-0.03,0.2]",
    ];
    let status = Command::cargo_bin("cprrm")
        .unwrap()
        .args(["simulate", "--quiet", "--no-figures"])
        .args(common)
        .arg("--out")
        .arg(&run)
        .status()
        .unwrap();
    assert!(status.success());
    let status = Command::cargo_bin("cprrm")
        .unwrap()
        .args(["animate", "--quiet", "--no-gif", "--run"])
        .arg(&run)
        .args(common)
        .arg("--out")
        .arg(&run)
        .status()
        .unwrap();
    assert!(status.success());
    let at = 0.5;
    let url = format!(
        "file://{}#t={at}&view=orbit",
        run.join("animation.html").display()
    );
    let dom = browse(
        &chrome,
        &dir.join("profile"),
        &["--virtual-time-budget=500", "--dump-dom"],
        &url,
    );
    assert_no_page_errors(&dom);
    let state = pre_json(&dom, "cprrm-anim-state");
    let csv = std::fs::read_to_string(run.join("trace.csv")).unwrap();
    let k = row_at(&column(&csv, "t"), at);
    let get = |n: &str| column(&csv, n)[k];
    let p = Vector3::new(get("x"), get("y"), get("z"));
    let r = cprrm::platform::rotation_from_angles([get("a"), get("b"), get("c")]);
    let (sc, _) = Scenario::preset("ipanema1").unwrap();
    let cables = state["cables"].as_array().unwrap();
    assert_eq!(cables.len(), 8);
    let mut worst = 0.0f64;
    for (c, section) in cables.iter().zip(&sc.cable) {
        let b = Vector3::from(section.attachment_m.unwrap());
        worst = worst.max((v3(&c["platform_m"]) - (p + r * b)).amax());
    }
    assert!(
        worst < 1e-6,
        "the page's attachments differ from p + R b of trace.csv by {worst} m"
    );
    eprintln!("ipanema1, t = {at} s: the page's attachments within {worst:.1e} m of p + R b");
    let angle = get("a").abs() + get("b").abs() + get("c").abs();
    assert!(
        angle > 1e-6,
        "the platform did not turn, so the test of R is moot"
    );
}

fn read_png(path: &Path) -> (Vec<u8>, usize) {
    let img = image::open(path)
        .expect("the screenshot is a PNG")
        .to_rgb8();
    let w = img.width() as usize;
    (img.into_raw(), w)
}

/// Page pixel of the world point `(h, v)` in the page's view, from the
/// canvas' place on the page and its scale (`canvas` of the page's state).
fn to_screen(canvas: &serde_json::Value, h: f64, v: f64) -> (i64, i64) {
    let f = |k: &str| canvas[k].as_f64().unwrap();
    let (sx, sy) = (f("css_width") / f("width"), f("css_height") / f("height"));
    let px = f("width") / 2.0 + (h - f("centre_h")) * f("scale");
    let py = f("height") / 2.0 - (v - f("centre_v")) * f("scale");
    (
        (f("left") + px * sx).round() as i64,
        (f("top") + py * sy).round() as i64,
    )
}

fn near_colour(img: &[u8], width: usize, x: i64, y: i64, (r, g, b): (i32, i32, i32)) -> bool {
    let height = img.len() / 3 / width;
    for dy in -2..=2 {
        for dx in -2..=2 {
            let (xx, yy) = (x + dx, y + dy);
            if xx < 0 || yy < 0 || xx as usize >= width || yy as usize >= height {
                continue;
            }
            let k = 3 * (yy as usize * width + xx as usize);
            let d = (img[k] as i32 - r).abs()
                + (img[k + 1] as i32 - g).abs()
                + (img[k + 2] as i32 - b).abs();
            if d < 90 {
                return true;
            }
        }
    }
    false
}
