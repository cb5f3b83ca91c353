use super::*;
use std::io::Read as _;

fn axis(t: &str) -> Axis {
    Axis::parse(t).unwrap_or_else(|e| panic!("{t}: {e}"))
}

fn short_base() -> Scenario {
    let mut s = Scenario::paper();
    s.set("simulation.duration_s", "0.2").unwrap();
    s
}

fn plan(axes: &[&str]) -> Plan {
    Plan::new(&Scenario::paper(), axes.iter().map(|t| axis(t)).collect()).unwrap()
}

#[test]
fn range_gives_count_values_from_start_to_stop() {
    let a = axis("controller.kd=0.3:1.5:5");
    assert_eq!(a.key, "controller.kd");
    let want = [0.3, 0.6, 0.9, 1.2, 1.5];
    let got = a.numeric.as_ref().unwrap();
    assert_eq!(got.len(), 5);
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() <= 1e-12, "{got:?}");
    }
    assert_eq!(a.values, ["0.3", "0.6", "0.9", "1.2", "1.5"]);
    assert_eq!(axis("controller.kp=40:120:9").values[1], "50");
    assert_eq!(axis("controller.kp=40:120:1").values, ["40"]);
    // Descending and through zero.
    assert_eq!(axis("x.y=0.2:-0.1:4").values, ["0.2", "0.1", "0", "-0.1"]);
}

#[test]
fn lists_keep_values_and_respect_brackets_and_quotes() {
    let a = axis("winch.r0_m=0.012, 0.016,0.020");
    assert_eq!(a.values, ["0.012", "0.016", "0.020"]);
    assert_eq!(a.numeric, Some(vec![0.012, 0.016, 0.020]));
    let a = axis("model.formulation=exact,paper");
    assert_eq!(a.values, ["exact", "paper"]);
    assert_eq!(a.numeric, None);
    let a = axis("trajectory.end_m=[0.4,0.31,-0.1],[0.3,0.3,-0.2]");
    assert_eq!(a.values, ["[0.4,0.31,-0.1]", "[0.3,0.3,-0.2]"]);
    let a = axis("name=\"a,b\",'c:d'");
    assert_eq!(a.values, ["\"a,b\"", "'c:d'"]);
}

#[test]
fn malformed_axes_name_the_text_and_the_reason() {
    let err = |t: &str| Axis::parse(t).unwrap_err().to_string();
    assert_eq!(
        err("controller.kp"),
        "axis `controller.kp`: expected KEY=START:STOP:COUNT or KEY=V1,V2,... (missing `=`)"
    );
    assert_eq!(
        err("controller.kp=40:120:0"),
        "axis `controller.kp=40:120:0`: COUNT must be >= 1, got 0"
    );
    assert_eq!(
        err("controller.kp=40:120:2.5"),
        "axis `controller.kp=40:120:2.5`: COUNT must be a whole number >= 1, got `2.5`"
    );
    assert_eq!(
        err("controller.kp=40:120"),
        "axis `controller.kp=40:120`: a range is START:STOP:COUNT, got 2 part(s) separated by `:`"
    );
    assert!(err("controller.kp=a:120:3").contains("START must be a number, got `a`"));
    assert!(err("controller.kp=1:inf:3").contains("STOP must be finite, got inf"));
    assert_eq!(
        err("controller.kp="),
        "axis `controller.kp=`: controller.kp has an empty list of values"
    );
    assert!(err("controller.kp=1,,2").contains("value 2 of controller.kp is empty"));
    assert!(err("=1,2").contains("the key before `=` is empty"));
    // Non-finite list values never reach a run (nor the CSV).
    for v in ["nan", "inf", "-inf", "1e999", "NaN"] {
        assert!(
            err(&format!("controller.kp=40,{v}")).ends_with(&format!(
                "value 2 of controller.kp must be a finite number, got {v}"
            )),
            "{v}"
        );
    }
}

#[test]
fn plan_checks_keys_before_any_run() {
    let e = Plan::new(&Scenario::paper(), vec![axis("controler.kp=1,2")])
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("axis `controler.kp=1,2`: controler.kp is not a scenario key"),
        "{e}"
    );
    let e = Plan::new(
        &Scenario::paper(),
        vec![axis("model.formulation=exact,papr")],
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("model.formulation cannot be set to `papr`"),
        "{e}"
    );
    let e = Plan::new(
        &Scenario::paper(),
        vec![axis("controller.kp=1,2"), axis("controller.kp=3")],
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "controller.kp is swept by two axes; give all its values in one"
    );
    assert!(Plan::new(&Scenario::paper(), vec![]).is_err());
    // Out-of-range values are per-run errors, not plan errors.
    assert!(Plan::new(&Scenario::paper(), vec![axis("controller.kp=-1")]).is_ok());
}

#[test]
fn product_is_row_major_with_the_last_axis_fastest() {
    let p = plan(&["controller.kp=40:120:9", "controller.kd=0.3:1.5:5"]);
    assert_eq!(p.total, 45);
    assert_eq!(p.point(0), ["40", "0.3"]);
    assert_eq!(p.point(1), ["40", "0.6"]);
    assert_eq!(p.point(4), ["40", "1.5"]);
    assert_eq!(p.point(5), ["50", "0.3"]);
    assert_eq!(p.point(44), ["120", "1.5"]);
    let mut seen = std::collections::HashSet::new();
    for i in 0..p.total {
        assert!(seen.insert(p.point(i)), "point {i} repeats");
    }
    let s = p.scenario(&Scenario::paper(), 7).unwrap();
    assert_eq!(
        (s.controller.kp.clone(), s.controller.kd.clone()),
        (crate::Gain::One(50.0), crate::Gain::One(0.9))
    );
}

#[test]
fn shards_cover_every_run_exactly_once() {
    let total = 45;
    for n in 1..=7 {
        let mut next = 0;
        for k in 1..=n {
            let r = Shard { k, n }.range(total);
            assert_eq!(r.start, next, "shard {k}/{n} is contiguous");
            assert!(
                r.len() == total / n || r.len() == total / n + 1,
                "{k}/{n}: {r:?}"
            );
            next = r.end;
        }
        assert_eq!(next, total, "the {n} shards reach the end");
    }
    // More shards than runs: some are empty, none overlap.
    let lens: Vec<usize> = (1..=5).map(|k| Shard { k, n: 5 }.range(3).len()).collect();
    assert_eq!(lens.iter().sum::<usize>(), 3);
}

#[test]
fn shard_parse_errors_are_clear() {
    assert_eq!(Shard::parse("2/7").unwrap(), Shard { k: 2, n: 7 });
    let err = |t: &str| Shard::parse(t).unwrap_err().to_string();
    assert_eq!(
        err("3/2"),
        "shard `3/2`: K must be in 1..=2 (shards are numbered from 1), got 3"
    );
    assert_eq!(
        err("0/2"),
        "shard `0/2`: K must be in 1..=2 (shards are numbered from 1), got 0"
    );
    assert_eq!(err("1/0"), "shard `1/0`: N must be >= 1, got 0");
    assert!(err("2").contains("expected K/N"));
    assert!(err("a/2").contains("K must be a whole number, got `a`"));
}

fn fake_rows(p: &Plan) -> Vec<Row> {
    (0..p.total)
        .map(|i| Row {
            index: i,
            values: p.point(i).iter().map(|s| s.to_string()).collect(),
            metrics: (i % 7 != 3).then(|| Metrics {
                verdict: match i % 5 {
                    0 => Verdict::Failed,
                    1 => Verdict::Ok,
                    _ => Verdict::Warnings,
                },
                verdict_reasons: match i % 5 {
                    0 => vec![format!("stopped at t = 0.1 s: failed, \"run\" {i}")],
                    1 => vec![],
                    _ => vec![
                        "motor 1 on the voltage clamp for 0.500 s".into(),
                        "x".into(),
                    ],
                },
                max_position_error_m: 1e-4 * i as f64,
                max_theta_error_rad: 0.1,
                max_abs_voltage_v: 3.0,
                time_saturated_s: if i % 5 >= 2 { 0.5 } else { 0.0 },
                min_tension_n: -0.5,
                time_negative_or_slack_s: 0.0,
                region_switches: i,
                completed: i % 5 != 0,
                t_reached_s: 6.3,
                rhs_evals: 1000,
            }),
            error: (i % 5 == 0).then(|| format!("failed, \"run\" {i}")),
        })
        .collect()
}

/// A sweep file: the identity line, the header and the rows.
fn file(p: &Plan, rows: &[Row]) -> String {
    SweepIdentity::new(&Scenario::paper(), p).line() + &csv(p, rows)
}

#[test]
fn the_sidecar_carries_the_identity_and_a_plain_csv_reads_through_it() {
    let p = plan(&["controller.kp=40:120:3"]);
    let rows = fake_rows(&p);
    let id = SweepIdentity::new(&Scenario::paper(), &p);
    assert_eq!(SweepIdentity::from_json(&id.to_json()).unwrap(), id);
    let dir = std::env::temp_dir().join(format!("cprrm-sidecar-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv_path = dir.join("sweep.csv");
    let side = sidecar_path(&csv_path);
    assert_eq!(side, dir.join("sweep.json"));
    let plain = csv(&p, &rows);
    assert!(plain.starts_with("index,"), "the header is the first line");
    // Without a sidecar, a plain CSV has no identity: refused by name.
    let e = identified_reader("sweep.csv", Box::new(plain.as_bytes()), &side)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("sweep.csv: no sweep identity: its sidecar"),
        "{e}"
    );
    std::fs::write(&side, id.to_json()).unwrap();
    let mut text = String::new();
    identified_reader("sweep.csv", Box::new(plain.as_bytes()), &side)
        .unwrap()
        .read_to_string(&mut text)
        .unwrap();
    assert_eq!(text, file(&p, &rows));
    assert_eq!(parse_csv("sweep.csv", &text).unwrap().rows, rows);
    // A partial file's identity line is read as it is.
    let own = file(&p, &rows);
    let mut back = String::new();
    identified_reader("p", Box::new(own.as_bytes()), &dir.join("none.json"))
        .unwrap()
        .read_to_string(&mut back)
        .unwrap();
    assert_eq!(back, own);
    // A foreign or edited sidecar is refused.
    std::fs::write(&side, "{\"format\": \"other\"}").unwrap();
    assert!(identified_reader("sweep.csv", Box::new(plain.as_bytes()), &side).is_err());
    let edited = id.to_json().replace("\"runs\": 3", "\"runs\": 0");
    std::fs::write(&side, edited).unwrap();
    assert!(identified_reader("sweep.csv", Box::new(plain.as_bytes()), &side).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn csv_columns_and_quoting() {
    let p = plan(&["controller.kp=40,60", "model.formulation=exact,paper"]);
    assert_eq!(
        csv_header(&p),
        "index,controller.kp,model.formulation,completed,verdict,t_reached_s,\
         max_position_error_m,max_theta_error_rad,max_abs_voltage_v,time_saturated_s,\
         min_tension_n,time_negative_or_slack_s,region_switches,rhs_evals,\
         verdict_reasons,error\n"
    );
    let rows = fake_rows(&p);
    assert_eq!(
        csv_row(&rows[0]),
        "0,40,exact,false,failed,6.3,0,0.1,3,0,-0.5,0,0,1000,\
         \"stopped at t = 0.1 s: failed, \"\"run\"\" 0\",\"failed, \"\"run\"\" 0\"\n"
    );
    assert_eq!(
        csv_row(&rows[1]),
        "1,40,paper,true,ok,6.3,0.0001,0.1,3,0,-0.5,0,1,1000,,\n"
    );
    assert_eq!(
        csv_row(&rows[2]),
        "2,60,exact,true,warnings,6.3,0.0002,0.1,3,0.5,-0.5,0,2,1000,\
         motor 1 on the voltage clamp for 0.500 s; x,\n"
    );
    assert_eq!(
        csv_row(&rows[3]),
        "3,60,paper,false,failed,,,,,,,,,,the run did not start,\n"
    );
    let n = csv_header(&p).split(',').count();
    for r in &rows {
        // Quoted commas aside, every line has the header's columns.
        let line = csv_row(r);
        let unquoted = line.split('"').step_by(2).collect::<String>();
        assert_eq!(unquoted.split(',').count(), n, "{line}");
    }
}

#[test]
fn non_finite_metrics_are_empty_cells_and_a_failed_verdict() {
    //! `carrier.mass_kg=1e300` put `inf` into sweep.csv: no output may
    //! hold `nan` or `inf`.
    let base = short_base();
    let out = sim::run(&base.build().unwrap());
    let mut s = out.summary.clone();
    // Stopped mid-path: a failure by default (issue 18's `[verdict]`).
    assert_eq!(s.verdict, Verdict::Failed, "stops mid-path: {s:?}");
    s.max_abs_voltage_v[1] = f64::INFINITY;
    s.min_tension_n[0] = f64::NAN;
    let m = Metrics::from_summary(&s);
    assert_eq!(m.verdict, Verdict::Failed);
    let last = m.verdict_reasons.last().unwrap();
    assert_eq!(
        last,
        "non-finite max_abs_voltage_v, min_tension_n (a numerical blow-up; the cell is left empty)"
    );
    let p = plan(&["controller.kp=40"]);
    let row = Row {
        index: 0,
        values: vec!["40".into()],
        metrics: Some(m),
        error: None,
    };
    let line = csv_row(&row);
    assert!(!line.contains("inf") && !line.contains("NaN"), "{line}");
    let back = parse_csv("s.csv", &file(&p, std::slice::from_ref(&row))).unwrap();
    let m = back.rows[0].metrics.as_ref().unwrap();
    assert!(m.max_abs_voltage_v.is_nan() && m.min_tension_n.is_nan());
    assert_eq!(back.rows[0].verdict(), Verdict::Failed);
}

#[test]
fn csv_reads_back_into_the_same_rows_and_plan() {
    let p = plan(&[
        "controller.kp=40:60:3",
        "trajectory.end_m=[0.4,0.31,-0.1],[0.3,0.3,-0.2]",
        "model.formulation=exact,paper",
    ]);
    let rows = fake_rows(&p);
    let text = file(&p, &rows);
    let back = parse_csv("s.csv", &text).unwrap();
    let want: Vec<String> = p.axes.iter().map(|a| a.key.clone()).collect();
    assert_eq!(back.keys, want);
    assert_eq!(back.rows, rows);
    assert_eq!(back.identity, SweepIdentity::new(&Scenario::paper(), &p));
    let q = Plan::from_rows(&Scenario::paper(), &back.keys, &back.rows).unwrap();
    assert_eq!(q, p);
    // CRLF line ends (a CSV saved on Windows) read the same.
    let crlf = text.replace('\n', "\r\n");
    assert_eq!(parse_csv("s.csv", &crlf).unwrap().rows, rows);
}

#[test]
fn unreadable_csv_names_the_file_line_and_cell() {
    let p = plan(&["controller.kp=40,60"]);
    let text = file(&p, &fake_rows(&p));
    let e = |t: &str| parse_csv("s.csv", t).unwrap_err().to_string();
    assert_eq!(e(""), "s.csv: empty file, not a sweep CSV");
    let no_identity = csv(&p, &fake_rows(&p));
    assert!(
        e(&no_identity).starts_with("s.csv:1: no sweep identity"),
        "{}",
        e(&no_identity)
    );
    let ident = SweepIdentity::new(&Scenario::paper(), &p).line();
    assert!(
        e(&format!("{ident}a,b\n")).starts_with("s.csv:2: not a sweep CSV header"),
        "{}",
        e("a,b\n")
    );
    let row1 = "1,60,true,ok,6.3,0.0001,";
    assert!(text.contains(row1), "{text}");
    let short = text.replace(row1, "1,60,true,ok,6.3,");
    assert_eq!(
        e(&short),
        "s.csv:4: 14 fields where the header has 15 (a ragged row)"
    );
    let bad = text.replace(row1, "1,60,true,ok,6.3,x,");
    assert_eq!(
        e(&bad),
        "s.csv:4: max_position_error_m = `x` is not a finite number"
    );
    let inf = text.replace(row1, "1,60,true,ok,6.3,inf,");
    assert_eq!(
        e(&inf),
        "s.csv:4: max_position_error_m = `inf` is not a finite number"
    );
    let maybe = text.replace(row1, "1,60,maybe,ok,6.3,0.0001,");
    assert_eq!(
        e(&maybe),
        "s.csv:4: completed = `maybe` is not true or false"
    );
    let verdict = text.replace(row1, "1,60,true,fine,6.3,0.0001,");
    assert_eq!(
        e(&verdict),
        "s.csv:4: verdict = `fine` is not ok, warnings or failed"
    );
    let out = text.replace(row1, "2,60,true,ok,6.3,0.0001,");
    assert_eq!(
        e(&out),
        "s.csv:4: `2` is not a run number of this sweep (0 to 1)"
    );
    let huge = text.replace(row1, "99999999999999999999999,60,true,ok,6.3,0.0001,");
    assert!(e(&huge).starts_with("s.csv:4: `99999999999999999999999` is not a run number"));
    let open = text
        .replacen("\"stopped", "\"open, stopped", 1)
        .replace("0\",\"failed", "0,failed");
    assert!(e(&open).starts_with("s.csv:3: "), "{}", e(&open));
    let cut = &text[..text.len() - 1];
    assert_eq!(
        e(cut),
        "s.csv:4: the last line has no line end (the file was cut short?)"
    );
    let ctrl = text.replace(row1, "1,60,true,ok,6.3,0.0\u{b}1,");
    assert_eq!(
        e(&ctrl),
        "s.csv:4: max_position_error_m = `0.0\\u{b}1` is not a finite number"
    );
    let long_cell = text.replace(row1, &format!("1,60,true,ok,6.3,{},", "7x".repeat(500)));
    assert!(
        e(&long_cell).ends_with("7x7x...` is not a finite number"),
        "{}",
        e(&long_cell)
    );
    let long = format!("{text}{}\n", "9".repeat(MAX_LINE_BYTES + 1));
    assert!(
        e(&long).starts_with("s.csv:5: a line longer than"),
        "{}",
        e(&long)
    );
}

#[test]
fn merged_shards_equal_the_unsharded_csv() {
    let p = plan(&["controller.kp=40:120:9", "controller.kd=0.3:1.5:5"]);
    let rows = fake_rows(&p);
    // The merge is a plain CSV: its identity goes to the sidecar.
    let whole = csv(&p, &rows);
    for n in 1..=7 {
        // Shards given in reverse order: the merge sorts.
        let shards: Vec<(String, String)> = (1..=n)
            .rev()
            .map(|k| {
                let r = p.shard(Shard { k, n });
                (format!("shard {k}"), file(&p, &rows[r]))
            })
            .collect();
        assert_eq!(merge_csv(&shards, Some(45)).unwrap(), whole, "n = {n}");
        assert_eq!(merge_csv(&shards, None).unwrap(), whole, "n = {n}");
    }
    // Interleaved sorted files merge too.
    let even: Vec<Row> = rows.iter().filter(|r| r.index % 2 == 0).cloned().collect();
    let odd: Vec<Row> = rows.iter().filter(|r| r.index % 2 == 1).cloned().collect();
    let two = [
        ("a".to_string(), file(&p, &odd)),
        ("b".to_string(), file(&p, &even)),
    ];
    assert_eq!(merge_csv(&two, None).unwrap(), whole);
}

#[test]
fn merge_rejects_mixed_duplicate_missing_and_foreign_shards() {
    let p = plan(&["controller.kp=40:120:9", "controller.kd=0.3:1.5:5"]);
    let rows = fake_rows(&p);
    let part = |r: Range<usize>| file(&p, &rows[r]);
    let named = |v: Vec<String>| -> Vec<(String, String)> {
        v.into_iter()
            .enumerate()
            .map(|(i, t)| (format!("f{}", i + 1), t))
            .collect()
    };
    let e = merge_csv(&named(vec![part(0..20), part(15..45)]), None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "run 15 appears twice (in f1 and f2); were shards of different splits mixed?"
    );
    let e = merge_csv(&named(vec![part(0..10), part(22..45)]), None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "12 of 45 runs missing (first: 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, ...); \
         was a shard not run or its file not given?"
    );
    // A missing last shard shows against the identity's number of runs.
    let first = named(vec![part(0..22)]);
    assert!(merge_csv(&first, None)
        .unwrap_err()
        .to_string()
        .starts_with("23 of 45 runs missing (first: 22, 23"));
    assert_eq!(
        merge_csv(&named(vec![part(0..45)]), Some(40))
            .unwrap_err()
            .to_string(),
        "--total 40, but the files are of a sweep of 45 runs"
    );
    // Another sweep: other axes, another scenario.
    let other = plan(&["controller.kp=40:120:9", "controller.ki=0.3:1.5:5"]);
    let e = merge_csv(
        &named(vec![part(0..20), file(&other, &fake_rows(&other)[20..])]),
        None,
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .starts_with("f2: not the same sweep as f1: the axes (--vary keys or values; hash "),
        "{e}"
    );
    let mut base2 = Scenario::paper();
    base2.set("controller.ki", "11").unwrap();
    let foreign = SweepIdentity::new(&base2, &p).line() + &csv(&p, &rows[20..]);
    let e = merge_csv(&named(vec![part(0..20), foreign]), None).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("f2: not the same sweep as f1: the base scenario (after --set; hash "),
        "{e}"
    );
    let e = merge_csv(&named(vec![String::new()]), None).unwrap_err();
    assert_eq!(e.to_string(), "f1: empty file, not a sweep CSV");
    assert!(merge_csv(&[], None).is_err());
    // Duplicates within a file and unsorted files.
    let mut dup = rows[0..5].to_vec();
    dup.push(rows[4].clone());
    let e = merge_csv(&named(vec![file(&p, &dup)]), None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "f1:8: run 4 appears twice in f1 (lines 7 and 8)"
    );
    let mut unsorted = rows.clone();
    unsorted.swap(3, 4);
    let e = merge_csv(&named(vec![file(&p, &unsorted)]), None).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("f1:7: run 3 after run 4: the file is not sorted"),
        "{e}"
    );
}

#[test]
fn a_corrupted_run_index_does_not_allocate() {
    //! `sweep merge` with a corrupted run index allocated 11 GB in 12 s
    //! (it listed every missing run up to the index). Now the index is
    //! checked against the identity's runs, and missing runs are
    //! counted, not listed.
    let p = plan(&["controller.kp=40:120:9", "controller.kd=0.3:1.5:5"]);
    let rows = fake_rows(&p);
    let text = file(&p, &rows[..3]).replace("\n2,", "\n18446744073709551615,");
    let e = merge_csv(&[("f".into(), text)], None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "f:5: `18446744073709551615` is not a run number of this sweep (0 to 44)"
    );
    // The largest plan: counting its missing runs is immediate.
    let big = plan(&["controller.kp=1:100:10000", "controller.kd=1:100:10000"]);
    assert_eq!(big.total, MAX_RUNS);
    let ident = SweepIdentity::new(&Scenario::paper(), &big).line();
    let row = Row {
        index: MAX_RUNS - 1,
        ..rows[1].clone()
    };
    let text = ident + &csv(&big, &[row]);
    let t = std::time::Instant::now();
    let e = merge_csv(&[("f".into(), text)], None).unwrap_err();
    assert!(t.elapsed().as_secs_f64() < 1.0);
    assert!(
        e.to_string()
            .starts_with("99999999 of 100000000 runs missing (first: 0, 1,"),
        "{e}"
    );
}

#[test]
fn rows_that_are_not_a_whole_product_have_no_plan() {
    let base = Scenario::paper();
    let p = plan(&["controller.kp=40,60", "controller.kd=0.3,0.9"]);
    let keys: Vec<String> = p.axes.iter().map(|a| a.key.clone()).collect();
    let rows = fake_rows(&p);
    let e = Plan::from_rows(&base, &keys, &rows[..3]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "3 rows, but their values span a product of 4 runs: not a whole sweep"
    );
    let mut swapped = rows.clone();
    swapped[1].values = rows[2].values.clone();
    swapped[2].values = rows[1].values.clone();
    let e = Plan::from_rows(&base, &keys, &swapped).unwrap_err();
    assert_eq!(
        e.to_string(),
        "row 2 (run 1, values 60, 0.3) is not run 1 of the product of the values (40, 0.9)"
    );
}

#[test]
fn a_bad_value_fails_its_run_only() {
    let base = short_base();
    let p = Plan::new(&base, vec![axis("controller.kp=40,-1")]).unwrap();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let rows = run_sweep(&base, &p, &[0, 1], false, &|_| {
        done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    });
    assert_eq!(done.into_inner(), 2);
    let (good, bad) = (&rows[0].0, &rows[1].0);
    assert!(rows.iter().all(|(_, t)| t.is_none()), "no traces kept");
    assert_eq!((good.index, bad.index), (0, 1));
    assert!(good.completed() && good.error.is_none(), "{good:?}");
    let m = good.metrics.as_ref().unwrap();
    assert!((m.t_reached_s - 0.2).abs() < 1e-9, "{m:?}");
    assert!(m.rhs_evals > 0 && m.min_tension_n.is_finite() && m.max_abs_voltage_v > 0.0);
    assert_eq!(bad.values, ["-1"]);
    assert!(!bad.completed() && bad.metrics.is_none());
    assert_eq!(
        bad.error.as_deref(),
        Some("controller.kp must be > 0, got -1")
    );
}

#[test]
fn a_run_stopping_on_an_error_keeps_its_metrics_and_trace() {
    // The literal map's condition number exceeds 1 from the start, so
    // cond_max = 1 stops the run at once; 100 lets it complete.
    let mut base = short_base();
    base.set("model.formulation", "paper").unwrap();
    let p = Plan::new(&base, vec![axis("model.literal_map.cond_max=1,100")]).unwrap();
    let rows = run_sweep(&base, &p, &[1, 0], true, &|_| {});
    let (good, good_trace) = &rows[0];
    let (bad, bad_trace) = &rows[1];
    assert_eq!(
        (good.index, bad.index),
        (1, 0),
        "results in the order of indices"
    );
    assert!(good.completed(), "{good:?}");
    assert!(!good_trace.as_ref().unwrap().samples.is_empty());
    let e = bad.error.as_deref().expect("cond_max = 1 stops the run");
    assert!(e.contains("singular"), "{e}");
    let m = bad.metrics.as_ref().expect("the run started");
    assert!(!m.completed && m.t_reached_s < 0.2, "{m:?}");
    assert!(bad_trace.is_some());
    assert!(csv_row(bad).starts_with("0,1,false,"));
}

#[test]
fn streaming_hands_over_traces_only_when_recording() {
    let base = short_base();
    let p = Plan::new(&base, vec![axis("controller.kp=60:80:2")]).unwrap();
    let seen = std::sync::Mutex::new(Vec::new());
    let rows = run_sweep_streaming(&base, &p, &[0, 1], true, &|r, t| {
        seen.lock()
            .unwrap()
            .push((r.index, t.map(|t| t.samples.len())));
        true
    });
    assert!(rows.iter().all(Row::completed));
    let mut seen = seen.into_inner().unwrap();
    seen.sort();
    assert_eq!(seen, [(0, Some(201)), (1, Some(201))]);
    let rows2 = run_sweep_streaming(&base, &p, &[0, 1], false, &|_, t| {
        assert!(t.is_none());
        true
    });
    assert_eq!(rows, rows2, "deterministic, recording or not");
    // A `false` stops the sweep: runs not yet started are skipped.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let stopped = one.install(|| run_sweep_streaming(&base, &p, &[0, 1], false, &|_, _| false));
    assert_eq!(stopped.len(), 1, "{stopped:?}");
    assert_eq!(rows, rows2, "deterministic, recording or not");
}

#[test]
fn rows_are_bit_identical_to_standalone_runs_at_any_thread_count() {
    //! Rows differed at 1e-13 between `--threads 1` and `--threads 2`:
    //! runs that shared a reference table took its Newton solutions,
    //! reached from other warm starts than their own. Every row must
    //! equal the run of `cprrm simulate`, whatever shares its sweep.
    let base = short_base();
    let p = plan(&["controller.kp=40:120:3", "controller.kd=0.3,0.9"]);
    let all: Vec<usize> = (0..p.total).collect();
    let at = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run_sweep(&base, &p, &all, false, &|_| {}))
            .into_iter()
            .map(|(r, _)| r)
            .collect::<Vec<_>>()
    };
    let one = at(1);
    for threads in [2, 3] {
        assert_eq!(at(threads), one, "{threads} threads");
    }
    for (i, row) in one.iter().enumerate() {
        let alone = sim::run(&p.scenario(&base, i).unwrap().build().unwrap());
        let m = row.metrics.as_ref().unwrap();
        assert_eq!(*m, Metrics::from_summary(&alone.summary), "run {i}");
        assert_eq!(
            m.max_position_error_m.to_bits(),
            alone.summary.max_position_error_m.to_bits()
        );
    }
    // Different values give different runs.
    let (a, b) = (&one[0], &one[p.total - 1]);
    assert_ne!(
        a.metrics.as_ref().unwrap().max_position_error_m,
        b.metrics.as_ref().unwrap().max_position_error_m
    );
}

#[test]
fn aliases_of_one_key_are_one_axis() {
    //! `winch[1]`, `winch[01]` and `winch[+1]` got past the
    //! duplicate-axis check, and rows reported values never simulated.
    let base = Scenario::paper();
    let e = |a: &str, b: &str| {
        Plan::new(&base, vec![axis(a), axis(b)])
            .unwrap_err()
            .to_string()
    };
    assert_eq!(
        e("winch[1].r0_m=0.015,0.016", "winch[01].r0_m=0.017"),
        "winch[1].r0_m and winch[01].r0_m are the same key (winch[1].r0_m), swept by two axes; give all its values in one"
    );
    assert!(e("winch[+1].r0_m=0.015", "winch[1].r0_m=0.017")
        .contains("are the same key (winch[1].r0_m)"));
    assert!(e("winch.r0_m=0.015", "winch[2].r0_m=0.017")
        .starts_with("winch.r0_m and winch[2].r0_m set the same value"));
    assert!(e("model.elastic.ea_n=1000", "model.elastic={ea_n=2000}")
        .starts_with("model.elastic.ea_n and model.elastic set the same value"));
    // Different winches, or different keys, are different axes.
    let p = Plan::new(
        &base,
        vec![
            axis("winch[01].r0_m=0.015,0.016"),
            axis("winch[2].r0_m=0.017"),
        ],
    )
    .unwrap();
    assert_eq!(p.axes[0].key, "winch[1].r0_m", "the key in one spelling");
    assert!(Plan::new(
        &base,
        vec![axis("controller.kp=40"), axis("controller.kd=1")]
    )
    .is_ok());
    assert_eq!(canonical_key("winch[ 007 ].r0_m"), "winch[7].r0_m");
    assert_eq!(canonical_key("winch[x].r0_m"), "winch[x].r0_m");
}

#[test]
fn ranges_near_the_limits_are_finite_and_counts_above_2_63_are_too_many() {
    //! `--vary` ranges failed above 2^63 values and overflowed to `inf`
    //! near the f64 limits.
    let err = |t: &str| Axis::parse(t).unwrap_err().to_string();
    for count in [
        "9223372036854775809",
        "18446744073709551616",
        "1000001",
        "+99999999999999999999999",
    ] {
        let e = err(&format!("controller.kp=1:2:{count}"));
        assert!(
            e.ends_with(&format!(
                "COUNT must be <= 1000000, got {}",
                count.trim_start_matches('+')
            )),
            "{e}"
        );
    }
    let a = axis("carrier.mass_kg=-1.7976931348623157e308:1.7976931348623157e308:5");
    let xs = a.numeric.as_ref().unwrap();
    assert!(xs.iter().all(|x| x.is_finite()), "{xs:?}");
    assert_eq!(xs[2], 0.0);
    assert_eq!(a.values[0], "-1.7976931348623157e308");
    assert!(a.values.iter().all(|v| v.len() < 30), "{:?}", a.values);
    let a = axis("carrier.mass_kg=1.7976931348623e308:1.7976931348623157e308:7");
    assert!(a.numeric.unwrap().iter().all(|x| x.is_finite()));
    let a = axis("carrier.mass_kg=1e299:1e300:3");
    assert_eq!(a.values, ["1e299", "5.5e299", "1e300"]);
    // The values are TOML floats the scenario takes.
    let mut s = Scenario::paper();
    s.set("carrier.mass_kg", &a.values[1]).unwrap();
    assert!(err("controller.kp=1:1e400:3").contains("STOP must be finite, got inf"));
    assert!(err("controller.kp=nan:1:3").contains("START must be finite, got NaN"));
}
