//! The trace as columns: recorded during the run or converted after it, the
//! same numbers, and back to samples exactly.

use cprrm::sim::{run, run_observed, ColumnRecorder, ColumnValues, Trace};
use cprrm_scenario::Scenario;

fn paper(duration: &str) -> cprrm::sim::Model {
    let mut sc = Scenario::paper();
    sc.set("simulation.duration_s", duration).unwrap();
    sc.build().unwrap()
}

#[test]
fn columns_recorded_during_the_run_equal_the_converted_trace() {
    let model = paper("1.5");
    let out = run(&model);
    let mut rec = ColumnRecorder::for_model(&model);
    let again = run_observed(&model, None, &mut rec);
    assert_eq!(again.summary, out.summary);
    assert_eq!(rec.len(), out.trace.samples.len());
    let live = rec.into_columns();
    let after = out.trace.columns();
    assert_eq!(live, after);
    // t, 12 position/velocity columns, 2 speeds, 14 per cable, a region per cable.
    assert_eq!(live.len(), 15 + 15 * 3);
    assert_eq!(live[0].name, "t");
    assert_eq!(live[0].unit, "s");
    let m = out.trace.samples.len();
    assert!(matches!(&live.last().unwrap().values, ColumnValues::Names(v) if v.len() == m));
}

#[test]
fn from_columns_inverts_columns_exactly() {
    for (sc, dur) in [
        (Scenario::paper(), "2.0"),
        (Scenario::preset("camera4").unwrap().0, "1.0"),
    ] {
        let mut sc = sc;
        sc.set("simulation.duration_s", dur).unwrap();
        let out = run(&sc.build().unwrap());
        assert!(!out.trace.samples.is_empty());
        let back = Trace::from_columns(&out.trace.columns()).unwrap();
        assert_eq!(back, out.trace);
    }
    // The empty trace too.
    let empty = Trace::default();
    assert_eq!(Trace::from_columns(&empty.columns()).unwrap(), empty);
}

#[test]
fn from_columns_names_the_bad_column() {
    let out = run(&paper("0.2"));
    let cols = out.trace.columns();

    let mut renamed = cols.clone();
    renamed[5].name = "wrong".into();
    let e = Trace::from_columns(&renamed).unwrap_err();
    assert!(e.contains("`wrong` where `y_ref` belongs"), "{e}");

    let mut short = cols.clone();
    if let ColumnValues::Numbers(v) = &mut short[20].values {
        v.pop();
    }
    let e = Trace::from_columns(&short).unwrap_err();
    assert!(
        e.contains(&format!("column `{}` has", cols[20].name)),
        "{e}"
    );

    let e = Trace::from_columns(&cols[..cols.len() - 1]).unwrap_err();
    assert!(e.contains("15 + 15 n"), "{e}");

    let mut region = cols.clone();
    if let ColumnValues::Names(v) = &mut region.last_mut().unwrap().values {
        v[0] = "layer";
    }
    let e = Trace::from_columns(&region).unwrap_err();
    assert!(e.contains("`region3` row 0"), "{e}");
}

#[test]
fn a_recorder_reserved_too_small_grows_and_loses_nothing() {
    let model = paper("1.5");
    let out = run(&model);
    let mut rec = ColumnRecorder::with_capacity(1);
    let again = run_observed(&model, None, &mut rec);
    assert!(again.error.is_none());
    assert_eq!(rec.into_columns(), out.trace.columns());
}
