//! The paper case's trace.csv, byte for byte: making runs cheaper (issue 21)
//! must not change what they compute or how trace.csv prints it.
//!
//! Each trace is pinned by its length and FNV-1a hash, taken from
//! `cprrm simulate --no-figures --quiet` (plus `--formulation paper` or
//! `--cable elastic`) at commit 6c69533, before the fast-loop work. The
//! numbers depend on the platform's `libm` (`sin`, `cos`, `asin`): on
//! another one than the project's x86-64 glibc they may differ in the last
//! digit, and this test says so rather than that the model changed.

use cprrm_scenario::Scenario;

/// FNV-1a, 64 bit: a stable hash without a dependency.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn trace_of(overrides: &[(&str, &str)]) -> String {
    let mut sc = Scenario::paper();
    for (k, v) in overrides {
        sc.set(k, v).expect("a scenario key");
    }
    let out = cprrm::sim::run(&sc.build().expect("the paper case builds"));
    cprrm_plot::output::trace_csv(&out.trace)
}

fn check(name: &str, text: &str, len: usize, lines: usize, hash: u64) {
    let got = (text.len(), text.lines().count(), fnv1a(text.as_bytes()));
    assert_eq!(
        got,
        (len, lines, hash),
        "{name}: trace.csv (bytes, lines, FNV-1a) changed; its first sample row is\n{}\n(on a platform other than x86-64 glibc the libm may differ in the last digit)",
        text.lines().nth(1).unwrap_or("")
    );
}

#[test]
fn default_trace_is_unchanged() {
    check(
        "default",
        &trace_of(&[]),
        6_764_230,
        6302,
        0xbe59_d9f7_d561_3649,
    );
}

#[test]
fn literal_formulation_trace_is_unchanged() {
    // Stops at the singular torque map of eq. (41), 4.286 s in.
    check(
        "--formulation paper",
        &trace_of(&[("model.formulation", "paper")]),
        4_589_187,
        4288,
        0x3fed_93fc_9048_e328,
    );
}

#[test]
fn elastic_trace_is_unchanged() {
    check(
        "--cable elastic",
        &trace_of(&[("model.cable", "elastic")]),
        6_701_245,
        6302,
        0xbfd9_ecf0_7ef2_1009,
    );
}
