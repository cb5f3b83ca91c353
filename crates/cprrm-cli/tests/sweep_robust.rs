//! `cprrm sweep` under the issue-13 attacks: honest verdicts and "best",
//! rows streamed to disk and resumed after `kill -9`, shard identity,
//! corrupted merge inputs, bit-identical rows at any thread count and equal
//! to `cprrm simulate`, and bounded `--vary`/`--threads`. Every failure must
//! be one line, exit 1 (runtime) or 2 (usage), and never a panic (101).

use assert_cmd::Command;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::{Duration, Instant};

/// A short motion in the middle of the box that ends well before the run
/// does (0.02 m in about 0.34 s of a 0.6 s run): the paper's robot tracks it
/// with all tensions positive, verdict `ok`.
const SHORT_OK: &str = "\
name = \"short-ok\"
[[winch]]
[[winch]]
[[winch]]
[trajectory]
start_m = [0.25, 0.22, -0.25]
end_m = [0.27, 0.22, -0.25]
ramp_s = 0.1
[simulation]
duration_s = 0.6
";

fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("cprrm-sweep-robust-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    fs::write(dir.join("ok.toml"), SHORT_OK).unwrap();
    dir
}

fn cprrm() -> Command {
    Command::cargo_bin("cprrm").expect("the cprrm binary is built")
}

fn run(args: &[&str]) -> Output {
    cprrm().args(args).output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn read(p: impl AsRef<Path>) -> String {
    let p = p.as_ref();
    fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Asserts success; returns stdout.
fn ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(
        o.status.success(),
        "cprrm {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

/// Asserts failure with `code`, one line on stderr, no panic; returns it.
fn fails(args: &[&str], code: i32) -> String {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(code), "cprrm {args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(
        !err.contains("panicked") && !err.contains("internal error"),
        "{err}"
    );
    err
}

/// The cells of column `name` of a sweep CSV.
fn column(csv: &str, name: &str) -> Vec<String> {
    // A plain CSV: the header is the first line.
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| {
            // Only the last two columns are ever quoted.
            l.split(',').nth(k).unwrap_or_default().to_string()
        })
        .collect()
}

#[test]
fn a_clamped_motor_is_a_warning_and_never_the_best_run() {
    //! The reproducer: `trajectory.v_max_m_per_s=10` with
    //! `ramp_s=0.001` sat on the voltage clamp, was reported "within, margin
    //! 0.000 V", and a sweep ranked such runs best.
    let dir = scratch("verdict");
    let sc = dir.join("ok.toml");
    let out = dir.join("out");
    let stdout = ok(&[
        "sweep",
        "--scenario",
        s(&sc),
        "--out",
        s(&out),
        "--vary",
        "trajectory.v_max_m_per_s=0.083,10",
        "--vary",
        "trajectory.ramp_s=0.1,0.001",
    ]);
    let csv = read(out.join("sweep.csv"));
    let verdicts = column(&csv, "verdict");
    let clamped: Vec<f64> = column(&csv, "time_saturated_s")
        .iter()
        .map(|c| c.parse().unwrap())
        .collect();
    assert_eq!(verdicts[0], "ok", "the gentle motion is ok:\n{csv}");
    assert_eq!(clamped[0], 0.0);
    // The fast motions sit on the clamp: a warning with its reason; the
    // abrupt one also loses its tracking (19.7 mm), which fails.
    assert_eq!(verdicts[2], "warnings", "{csv}");
    assert!(clamped[2] > 0.0 && clamped[3] > 0.0, "{csv}");
    assert_eq!(verdicts[3], "failed", "{csv}");
    let last = csv.lines().last().unwrap();
    assert!(
        last.contains("warn: motor 1 on the voltage clamp for"),
        "{last}"
    );
    assert!(last.contains("fail: tracking lost"), "{last}");
    assert!(
        stdout.contains("best by max |p_ref - p| (of the 1 ok runs): run 0 ("),
        "{stdout}"
    );

    // When every run is clamped, the summary says so and labels the best.
    let stdout = ok(&[
        "sweep",
        "--scenario",
        s(&sc),
        "--out",
        s(&dir.join("all-clamped")),
        "--set",
        "trajectory.ramp_s=0.001",
        // Both lose their tracking: judged a warning here, to see the
        // ranking of runs that all warn.
        "--set",
        "verdict.tracking_lost=warn",
        "--vary",
        "trajectory.v_max_m_per_s=10,20",
    ]);
    assert!(
        stdout.contains("sweep: 2 runs: 0 ok, 2 with warnings, 0 failed"),
        "{stdout}"
    );
    assert!(stdout.contains("no run is ok: "), "{stdout}");
    assert!(
        stdout.contains("best of the runs with warnings (NOT ok) by max |p_ref - p|: run "),
        "{stdout}"
    );
    assert!(stdout.contains("on the voltage clamp"), "{stdout}");
    assert!(!stdout.contains("best by max |p_ref - p| (of"), "{stdout}");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn no_nan_or_inf_in_sweep_csv() {
    //! `carrier.mass_kg=1e300` and `gear.efficiency=1e-300` wrote `inf`
    //! into sweep.csv.
    let dir = scratch("finite");
    let out = dir.join("out");
    let o = run(&[
        "sweep",
        "--scenario",
        s(&dir.join("ok.toml")),
        "--out",
        s(&out),
        "--vary",
        "carrier.mass_kg=1e300,1",
        "--vary",
        "gear.efficiency=1e-300,0.9",
    ]);
    assert_ne!(o.status.code(), Some(101));
    let csv = read(out.join("sweep.csv"));
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for name in &header[3..header.len() - 2] {
        for cell in column(&csv, name) {
            let l = cell.to_lowercase();
            assert!(
                !l.contains("inf") && !l.contains("nan"),
                "{name} = {cell}:\n{csv}"
            );
        }
    }
    fs::remove_dir_all(&dir).unwrap();
}

const GRID: [&str; 4] = [
    "--vary",
    "controller.kp=40:120:5",
    "--vary",
    "controller.kd=0.3:1.5:4",
];

#[test]
fn rows_are_bit_identical_across_threads_and_equal_to_simulate() {
    //! Rows differed at 1e-13 between `--threads 1` and `--threads 2`, and
    //! between identical runs at 3 or more threads.
    let dir = scratch("threads");
    let sc = dir.join("ok.toml");
    let mut first: Option<String> = None;
    for threads in ["1", "2", "3"] {
        let out = dir.join(format!("t{threads}"));
        ok(&[
            &["sweep", "-q", "--scenario", s(&sc), "--out", s(&out)][..],
            &GRID,
            &["--threads", threads],
        ]
        .concat());
        let csv = read(out.join("sweep.csv"));
        match &first {
            None => first = Some(csv),
            Some(f) => assert_eq!(&csv, f, "--threads {threads}"),
        }
    }
    // Each row equals `cprrm simulate` of its point, to the bit.
    let csv = first.unwrap();
    let errs = column(&csv, "max_position_error_m");
    let volts = column(&csv, "max_abs_voltage_v");
    let kps = column(&csv, "controller.kp");
    let kds = column(&csv, "controller.kd");
    for i in [0, 7, 19] {
        let out = dir.join(format!("sim{i}"));
        ok(&[
            "simulate",
            "-q",
            "--no-figures",
            "--scenario",
            s(&sc),
            "--out",
            s(&out),
            "--set",
            &format!("controller.kp={}", kps[i]),
            "--set",
            &format!("controller.kd={}", kds[i]),
        ]);
        let json: serde_json::Value =
            serde_json::from_str(&read(out.join("summary.json"))).unwrap();
        let e = json["max_position_error_m"].as_f64().unwrap();
        assert_eq!(
            e.to_bits(),
            errs[i].parse::<f64>().unwrap().to_bits(),
            "run {i}"
        );
        let u = json["max_abs_voltage_v"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .fold(0.0, f64::max);
        assert_eq!(
            u.to_bits(),
            volts[i].parse::<f64>().unwrap().to_bits(),
            "run {i}"
        );
        assert_eq!(json["verdict"], column(&csv, "verdict")[i].as_str());
        // The other summary figures of the row, to the bit as well (the
        // per-winch ones reduced as the row reduces them).
        let bits = |name: &str| column(&csv, name)[i].parse::<f64>().unwrap().to_bits();
        let each = |name: &str| -> Vec<f64> {
            json[name]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect()
        };
        for name in ["t_reached_s", "time_negative_or_slack_s"] {
            assert_eq!(
                json[name].as_f64().unwrap().to_bits(),
                bits(name),
                "run {i}: {name}"
            );
        }
        let theta = each("max_theta_error_rad").into_iter().fold(0.0, f64::max);
        assert_eq!(theta.to_bits(), bits("max_theta_error_rad"), "run {i}");
        let t_min = each("min_tension_n")
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        assert_eq!(t_min.to_bits(), bits("min_tension_n"), "run {i}");
        let sat = each("time_saturated_s").into_iter().fold(0.0, f64::max);
        assert_eq!(sat.to_bits(), bits("time_saturated_s"), "run {i}");
        assert_eq!(
            json["region_switches"].as_u64().unwrap().to_string(),
            column(&csv, "region_switches")[i],
            "run {i}"
        );
        assert_eq!(
            json["stats"]["rhs_evals"].as_u64().unwrap().to_string(),
            column(&csv, "rhs_evals")[i],
            "run {i}"
        );
    }
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_killed_sweep_resumes_from_its_streamed_rows() {
    //! Rows were held in memory and written at the end, so a killed sweep
    //! lost everything.
    let dir = scratch("resume");
    let sc = dir.join("ok.toml");
    let whole = dir.join("whole");
    let args = |out: &Path| -> Vec<String> {
        let mut v: Vec<String> = [
            "sweep",
            "-q",
            "--scenario",
            s(&sc),
            "--out",
            s(out),
            "--threads",
            "1",
        ]
        .iter()
        .map(|x| x.to_string())
        .collect();
        v.extend(GRID.iter().map(|x| x.to_string()));
        v
    };
    let a: Vec<String> = args(&whole);
    ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let want = read(whole.join("sweep.csv"));
    assert!(
        !whole.join("sweep.csv.partial").exists(),
        "removed at the end"
    );

    // Kill -9 once some rows are on disk.
    let out = dir.join("killed");
    let part = out.join("sweep.csv.partial");
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("cprrm"))
        .args(args(&out))
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        let rows = fs::read_to_string(&part).map_or(0, |t| t.lines().count().saturating_sub(2));
        if rows >= 3 || t0.elapsed() > Duration::from_secs(60) {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let streamed = read(&part);
    let n = streamed.lines().count() - 2;
    assert!((3..20).contains(&n), "{n} rows streamed before the kill");
    assert!(!out.join("sweep.csv").exists());
    // A torn last line, as a kill mid-write would leave.
    fs::write(&part, format!("{streamed}7,80,0.")).unwrap();

    // Without --resume the partial file is not overwritten.
    let b: Vec<String> = args(&out);
    let b: Vec<&str> = b.iter().map(String::as_str).collect();
    let err = fails(&b, 1);
    assert!(
        err.contains(
            "holds the rows of an unfinished (or running) sweep: continue it with --resume"
        ),
        "{err}"
    );
    // Another sweep's partial file is refused, naming what differs.
    let err = fails(
        &[&b[..], &["--resume", "--set", "controller.ki=11"]].concat(),
        1,
    );
    assert!(
        err.contains("sweep.csv.partial is of another sweep: the base scenario (after --set; hash"),
        "{err}"
    );
    let other_axes: Vec<&str> = b
        .iter()
        .map(|x| {
            if *x == "controller.kd=0.3:1.5:4" {
                "controller.kd=0.3:1.5:5"
            } else {
                x
            }
        })
        .collect();
    let err = fails(&[&other_axes[..], &["--resume"]].concat(), 1);
    assert!(err.contains("is of another sweep: the axes"), "{err}");

    let stdout = ok(&[&b[..], &["--resume"]]
        .concat()
        .into_iter()
        .filter(|x| *x != "-q")
        .collect::<Vec<_>>());
    assert!(
        stdout.contains(&format!("resumed: {n} runs read back from ")),
        "{stdout}"
    );
    assert_eq!(
        read(out.join("sweep.csv")),
        want,
        "the resumed sweep is the whole sweep"
    );
    assert!(!part.exists());
    // Resuming a finished sweep runs nothing and changes nothing.
    let stdout = ok(&[&b[..], &["--resume"]]
        .concat()
        .into_iter()
        .filter(|x| *x != "-q")
        .collect::<Vec<_>>());
    assert!(
        stdout.contains("resumed: 20 runs read back from "),
        "{stdout}"
    );
    assert!(stdout.contains(", 0 run now"), "{stdout}");
    assert_eq!(read(out.join("sweep.csv")), want);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn merge_refuses_shards_of_another_sweep_and_every_corruption() {
    //! Shards carried no identity (another sweep merged silently), a
    //! corrupted run index allocated 11 GB in 12 s, and ragged rows and
    //! `completed=maybe` were accepted.
    let dir = scratch("merge");
    let sc = dir.join("ok.toml");
    let sh = dir.join("sh");
    let shard = |k: &str, extra: &[&str]| {
        ok(&[
            &["sweep", "-q", "--scenario", s(&sc), "--out", s(&sh)][..],
            &GRID,
            &["--shard", k],
            extra,
        ]
        .concat());
    };
    shard("1/2", &[]);
    shard("2/2", &[]);
    let s1 = sh.join("sweep.shard-1-of-2.csv");
    let s2 = sh.join("sweep.shard-2-of-2.csv");
    let merged = dir.join("m.csv");
    ok(&["sweep", "merge", s(&s1), s(&s2), "--out", s(&merged)]);
    assert_eq!(column(&read(&merged), "index").len(), 20);

    // A shard of another sweep (another --set).
    let other = dir.join("other");
    ok(&[
        &["sweep", "-q", "--scenario", s(&sc), "--out", s(&other)][..],
        &GRID,
        &["--shard", "2/2", "--set", "controller.ki=11"],
    ]
    .concat());
    let o2 = other.join("sweep.shard-2-of-2.csv");
    let err = fails(&["sweep", "merge", s(&s1), s(&o2), "--out", s(&merged)], 1);
    assert!(
        err.contains(&format!(
            "{}: not the same sweep as {}: the base scenario (after --set; hash",
            o2.display(),
            s1.display()
        )),
        "{err}"
    );

    // --figures checks that --scenario/--set give the sweep's own base.
    let figs = dir.join("figs");
    let err = fails(
        &[
            "sweep",
            "merge",
            s(&s1),
            s(&s2),
            "--out",
            s(&merged),
            "--figures",
            s(&figs),
            "--scenario",
            s(&sc),
            "--set",
            "controller.ki=11",
        ],
        1,
    );
    assert!(err.contains("are not the sweep's base scenario"), "{err}");
    ok(&[
        "sweep",
        "merge",
        s(&s1),
        s(&s2),
        "--out",
        s(&merged),
        "--figures",
        s(&figs),
        "--scenario",
        s(&sc),
    ]);
    assert!(figs.join("sweep.html").is_file());

    // Corruptions of shard 2, each refused with a line naming the file.
    let text = read(&s2);
    let lines: Vec<&str> = text.lines().collect();
    let row = lines[3];
    let with_row = |r: &str| {
        let mut l = lines.clone();
        l[3] = r;
        l.join("\n") + "\n"
    };
    let mut cases: Vec<(String, Vec<u8>)> = vec![
        (
            "huge index".into(),
            with_row(&row.replacen(row.split(',').next().unwrap(), "18446744073709551615", 1))
                .into(),
        ),
        (
            "index 1e9".into(),
            with_row(&row.replacen(row.split(',').next().unwrap(), "999999999", 1)).into(),
        ),
        (
            "out of range".into(),
            with_row(&row.replacen(row.split(',').next().unwrap(), "20", 1)).into(),
        ),
        (
            "negative index".into(),
            with_row(&row.replacen(row.split(',').next().unwrap(), "-1", 1)).into(),
        ),
        (
            "maybe".into(),
            with_row(&row.replacen(",true,", ",maybe,", 1)).into(),
        ),
        (
            "verdict".into(),
            with_row(
                &row.replacen(",true,warnings,", ",true,great,", 1).replacen(
                    ",true,ok,",
                    ",true,great,",
                    1,
                ),
            )
            .into(),
        ),
        (
            "ragged short".into(),
            with_row(&row[..row.rfind(',').unwrap()]).into(),
        ),
        ("ragged long".into(), with_row(&format!("{row},x")).into()),
        (
            "nan cell".into(),
            with_row(&row.replacen(",0.6,", ",nan,", 1)).into(),
        ),
        ("duplicate".into(), (text.clone() + row + "\n").into()),
        ("unsorted".into(), {
            let mut l = lines.clone();
            l.swap(3, 4);
            (l.join("\n") + "\n").into()
        }),
        (
            "bad header".into(),
            text.replacen("verdict,", "verdikt,", 1).into(),
        ),
        ("empty".into(), Vec::new()),
        (
            "binary".into(),
            (0..4096u32).map(|i| (i * 7919 % 251) as u8).collect(),
        ),
        ("no line end".into(), vec![b'9'; 3 << 20]),
        ("not utf-8".into(), {
            let mut b = text.clone().into_bytes();
            let at = b.len() - 5;
            b[at] = 0xff;
            b
        }),
    ];
    // Cut short at many places, and bytes flipped at many places.
    for k in 1..=12 {
        let at = text.len() * k / 13;
        cases.push((format!("cut at {at}"), text.as_bytes()[..at].to_vec()));
        let mut b = text.clone().into_bytes();
        b[at] = b'#';
        cases.push((format!("byte {at} flipped"), b));
    }
    let bad = dir.join("sweep.shard-2-of-2.csv");
    let bad_side = dir.join("sweep.shard-2-of-2.json");
    let side = read(sh.join("sweep.shard-2-of-2.json"));
    assert!(side.contains("\"runs\": 20"), "{side}");
    // The identity is in the sidecar: a missing, bad or edited one is
    // refused, naming the file.
    fs::write(&bad, &text).unwrap();
    for (what, sidecar) in [
        ("no identity", None),
        (
            "bad identity",
            Some(side.replacen("\"runs\": 20", "\"runs\": 0", 1)),
        ),
        (
            "edited identity",
            Some(side.replacen("\"runs\": 20", "\"runs\": 21", 1)),
        ),
        (
            "foreign sidecar",
            Some("{\"format\": \"wirex\"}".to_string()),
        ),
    ] {
        let _ = fs::remove_file(&bad_side);
        if let Some(t) = &sidecar {
            fs::write(&bad_side, t).unwrap();
        }
        let o = run(&["sweep", "merge", s(&s1), s(&bad), "--out", s(&merged)]);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(1), "{what}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{what}: {err}");
        assert!(err.contains("sweep merge: "), "{what}: {err}");
    }
    fs::write(&bad_side, &side).unwrap();
    let mut refused = 0;
    for (what, bytes) in &cases {
        fs::write(&bad, bytes).unwrap();
        let o = run(&["sweep", "merge", s(&s1), s(&bad), "--out", s(&merged)]);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        if o.status.success() {
            // A flipped byte inside a message or the scenario-free header
            // can leave a valid file; then the merge must equal the honest one
            // in every run number.
            assert_eq!(column(&read(&merged), "index").len(), 20, "{what}");
            continue;
        }
        assert_eq!(o.status.code(), Some(1), "{what}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{what}: {err}");
        assert!(err.contains("sweep merge: "), "{what}: {err}");
        refused += 1;
    }
    assert!(
        refused >= cases.len() - 6,
        "{refused} of {} refused",
        cases.len()
    );
    eprintln!(
        "{} corrupted shard files: {refused} refused, 0 panics",
        cases.len()
    );
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn vary_threads_and_plan_size_are_bounded_usage_errors() {
    //! `--vary` failed above 2^63 values and overflowed near the f64 limits,
    //! key aliases passed the duplicate check, 10 000 threads hung, and the
    //! largest plan aborted on allocation.
    let dir = scratch("usage");
    let sc = dir.join("ok.toml");
    let out = dir.join("out");
    let base = ["sweep", "--scenario", s(&sc), "--out", s(&out)];
    let cases: &[(&[&str], &str)] = &[
        (&["--vary", "controller.kp=1:2:18446744073709551616"], "COUNT must be <= 1000000"),
        (&["--vary", "controller.kp=1:2:9223372036854775808"], "COUNT must be <= 1000000"),
        (&["--vary", "controller.kp=1:1e999:3"], "STOP must be finite"),
        (
            &["--vary", "winch[1].r0_m=0.015,0.016", "--vary", "winch[01].r0_m=0.017"],
            "are the same key (winch[1].r0_m)",
        ),
        (
            &["--vary", "winch[+1].r0_m=0.015", "--vary", "winch[1].r0_m=0.017"],
            "are the same key (winch[1].r0_m)",
        ),
        (
            &["--vary", "winch.r0_m=0.015", "--vary", "winch[3].r0_m=0.017"],
            "set the same value",
        ),
        (&["--vary", "controller.kp=40", "--threads", "0"], "--threads must be in 1..=256, got 0"),
        (&["--vary", "controller.kp=40", "--threads", "257"], "--threads must be in 1..=256, got 257"),
        (&["--vary", "controller.kp=40", "--threads", "10000"], "--threads must be in 1..=256, got 10000"),
        (
            &["--vary", "controller.kp=1:100:10000", "--vary", "controller.kd=1:100:10000"],
            "100000000 runs, more than the 1000000 one process runs: split the sweep with --shard K/N, N >= 100",
        ),
        (
            &["--vary", "controller.kp=1:100:10000", "--vary", "controller.kd=1:100:10001"],
            "the sweep has more than 100000000 runs",
        ),
        (&["--vary", "controler.kp=1,2"], "controler.kp is not a scenario key"),
        (
            &["--vary", "controller.kp=1", "--set", "controler.kd=1"],
            "--set controler.kd=1: controler.kd is not a scenario key",
        ),
    ];
    for (args, want) in cases {
        let t = Instant::now();
        let err = fails(&[&base[..], args].concat(), 2);
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(t.elapsed() < Duration::from_secs(20), "{args:?} is quick");
    }
    assert!(!out.join("sweep.csv").exists(), "nothing ran");
    // A shard of the largest plan is fine to plan (and refused only by size).
    let err = fails(
        &[
            &base[..],
            &[
                "--vary",
                "controller.kp=1:100:10000",
                "--vary",
                "controller.kd=1:100:10000",
                "--shard",
                "1/50",
            ],
        ]
        .concat(),
        2,
    );
    assert!(err.contains("2000000 runs in shard 1/50"), "{err}");
    // Ranges at the f64 limits give finite values, each run's own verdict
    // (here all fail, a runtime failure: exit 1, after writing the CSV).
    let err = fails(
        &[
            &base[..],
            &[
                "-q",
                "--vary",
                "carrier.mass_kg=-1.7976931348623157e308:1.7976931348623157e308:3",
            ],
        ]
        .concat(),
        1,
    );
    assert!(err.contains("all 3 runs failed"), "{err}");
    let csv = read(out.join("sweep.csv"));
    assert_eq!(
        column(&csv, "carrier.mass_kg"),
        ["-1.7976931348623157e308", "0", "1.7976931348623157e308"]
    );
    assert_eq!(column(&csv, "verdict"), ["failed", "failed", "failed"]);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn malformed_vary_specs_never_panic() {
    //! The `--vary` class of the adversarial inputs: every
    //! combination of odd keys and odd specs ends in a sweep or a one-line
    //! error with exit 1 or 2, never a panic.
    let dir = scratch("fuzz");
    let sc = dir.join("ok.toml");
    let keys = [
        "controller.kp",
        "winch[1].r0_m",
        "winch[0].r0_m",
        "winch[99].r0_m",
        "winch[-1].r0_m",
        "winch[\u{0661}].r0_m",
        "controller.kp[1]",
        "a..b",
        "",
    ];
    let specs = [
        "1:2:3",
        "1:2:0",
        "1:2:-1",
        "::",
        "1:2:3:4",
        "[1,2",
        "\"a",
        "nan:1:2",
        "1,,2",
        "",
        "x",
        "1:2:99999999999999999999999999",
    ];
    let (mut errors, mut sweeps) = (0, 0);
    for k in keys {
        for spec in specs {
            let vary = format!("{k}={spec}");
            let out = dir.join("out");
            let o = run(&[
                "sweep",
                "-q",
                "--threads",
                "1",
                "--scenario",
                s(&sc),
                "--out",
                s(&out),
                "--vary",
                &vary,
            ]);
            let err = String::from_utf8_lossy(&o.stderr).into_owned();
            let _ = fs::remove_dir_all(&out);
            match o.status.code() {
                Some(0) => sweeps += 1,
                Some(1 | 2) => {
                    assert_eq!(err.trim_end().lines().count(), 1, "{vary}: {err}");
                    errors += 1;
                }
                c => panic!("--vary {vary}: exit {c:?}: {err}"),
            }
        }
    }
    assert!(
        sweeps >= 1 && errors >= 90,
        "{sweeps} sweeps, {errors} errors"
    );
    eprintln!(
        "{} --vary specs: {sweeps} sweeps, {errors} one-line errors, 0 panics",
        keys.len() * specs.len()
    );
    fs::remove_dir_all(&dir).unwrap();
}
