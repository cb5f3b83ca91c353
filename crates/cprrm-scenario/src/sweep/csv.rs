//! The sweep's files: `sweep.csv` written row by row (a plain CSV that
//! `pandas.read_csv` reads), its identity in the `sweep.json` sidecar, the
//! bounded reader of partial and streamed files (`--resume`), and the merge of
//! shards.

use super::*;
use crate::Scenario;
use cprrm::sim::Verdict;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::io::{BufRead, Write};

/// The first line of a partial sweep file (and the stream form that
/// [`SweepReader`] reads): the sweep's identity. A finished `sweep.csv` is
/// a plain CSV whose identity is in its sidecar, [`sidecar_path`].
pub(super) const IDENTITY_PREFIX: &str = "# cprrm sweep";

/// The sidecar of a sweep CSV, holding its identity as JSON
/// (`sweep.csv` -> `sweep.json`, `sweep.shard-1-of-2.csv` ->
/// `sweep.shard-1-of-2.json`).
pub fn sidecar_path(csv: &std::path::Path) -> std::path::PathBuf {
    csv.with_extension("json")
}

/// A sweep file as [`SweepReader`] reads it: `reader` itself when it starts
/// with an identity line (a partial file), else the identity of the
/// sidecar at `sidecar` followed by `reader` (a finished, plain CSV).
///
/// # Errors
/// [`SweepError::Merge`] naming the file when it has neither an identity
/// line nor a readable, valid sidecar.
pub fn identified_reader<'a>(
    name: &str,
    mut reader: Box<dyn BufRead + 'a>,
    sidecar: &std::path::Path,
) -> Result<Box<dyn BufRead + 'a>, SweepError> {
    let head = reader
        .fill_buf()
        .map_err(|e| SweepError::Merge(format!("{name}: cannot read: {e}")))?;
    if head.starts_with(IDENTITY_PREFIX.as_bytes()) {
        return Ok(reader);
    }
    let side = sidecar.display();
    let text = std::fs::read_to_string(sidecar).map_err(|e| {
        SweepError::Merge(format!(
            "{name}: no sweep identity: its sidecar {side} cannot be read ({e}); cprrm sweep writes it beside the CSV"
        ))
    })?;
    let identity =
        SweepIdentity::from_json(&text).map_err(|e| SweepError::Merge(format!("{side}: {e}")))?;
    Ok(Box::new(std::io::Read::chain(
        std::io::Cursor::new(identity.line().into_bytes()),
        reader,
    )))
}

/// Quote a CSV field if it holds a comma, quote or line break.
pub(super) fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The header line of the sweep CSV (with its newline): `index`, one column
/// per axis named by its key, then [`METRIC_COLUMNS`].
pub fn csv_header(plan: &Plan) -> String {
    let mut cols: Vec<String> = vec!["index".into()];
    cols.extend(plan.axes.iter().map(|a| csv_field(&a.key)));
    cols.extend(METRIC_COLUMNS.iter().map(|c| c.to_string()));
    cols.join(",") + "\n"
}

/// A float cell: shortest round-trip form; empty when not finite (no output
/// holds `nan` or `inf`; the verdict says why, see [`Metrics::from_summary`]).
pub(super) fn float_cell(s: &mut String, x: f64) {
    s.push(',');
    if x.is_finite() {
        let _ = write!(s, "{x}");
    }
}

/// One line of the sweep CSV (with its newline). Floats are written in
/// shortest round-trip form; a run that never started has `completed`
/// false, verdict `failed` and empty metric cells; `verdict_reasons` are
/// joined by `; `; `error` is empty for a good run; text cells are quoted
/// when they hold a comma or quote.
pub fn csv_row(row: &Row) -> String {
    let mut s = row.index.to_string();
    for v in &row.values {
        s.push(',');
        s.push_str(&csv_field(v));
    }
    let _ = write!(s, ",{},{}", row.completed(), row.verdict());
    match &row.metrics {
        Some(m) => {
            for x in m.floats() {
                float_cell(&mut s, x);
            }
            let _ = write!(s, ",{},{}", m.region_switches, m.rhs_evals);
        }
        None => s.push_str(",,,,,,,,,"),
    }
    // One line per run, whatever the messages.
    let one_line = |t: &str| csv_field(&t.replace(['\r', '\n'], " "));
    s.push(',');
    s.push_str(&one_line(&row.verdict_reasons().join("; ")));
    s.push(',');
    if let Some(e) = &row.error {
        s.push_str(&one_line(e));
    }
    s.push('\n');
    s
}

/// The header and one line per row, in the order given (no identity line;
/// a file of a sweep starts with [`SweepIdentity::line`]).
pub fn csv(plan: &Plan, rows: &[Row]) -> String {
    let mut s = csv_header(plan);
    for r in rows {
        s.push_str(&csv_row(r));
    }
    s
}

// ---------------------------------------------------------------------------
// Identity
// ---------------------------------------------------------------------------

/// 64-bit FNV-1a: a hash that is the same on every machine and build (the
/// shards of a sweep run anywhere), unlike `std`'s `DefaultHasher`.
pub(super) fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

pub(super) const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// What makes two sweep files parts of one sweep: the cprrm version, the
/// base scenario (its TOML after `--set`), the axes (keys and values) and
/// the number of runs. Written as the first line of every sweep CSV file
/// (whole sweeps, shards, partial files); [`merge_streams`] and a resumed
/// sweep refuse files of another sweep.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepIdentity {
    /// Version of the cprrm library that ran the sweep.
    pub version: String,
    /// FNV-1a hash of the base scenario's TOML ([`Scenario::to_toml_string`]).
    pub scenario: u64,
    /// FNV-1a hash of the axes' keys and values, in order.
    pub axes: u64,
    /// Number of runs of the whole sweep ([`Plan::total`]).
    pub runs: usize,
}

impl SweepIdentity {
    /// The identity of the sweep of `plan` over `base`.
    pub fn new(base: &Scenario, plan: &Plan) -> SweepIdentity {
        let mut h = FNV_OFFSET;
        for a in &plan.axes {
            h = fnv1a(a.key.as_bytes(), h);
            for v in &a.values {
                h = fnv1a(&[0x1f], h);
                h = fnv1a(v.as_bytes(), h);
            }
            h = fnv1a(&[0x1e], h);
        }
        SweepIdentity {
            version: env!("CARGO_PKG_VERSION").to_string(),
            scenario: Self::scenario_hash(base),
            axes: h,
            runs: plan.total,
        }
    }

    /// The hash of a base scenario, as in [`SweepIdentity::scenario`].
    pub fn scenario_hash(base: &Scenario) -> u64 {
        fnv1a(base.to_toml_string().as_bytes(), FNV_OFFSET)
    }

    /// The identity line (with its newline):
    /// `# cprrm sweep version=0.1.0 scenario=<16 hex> axes=<16 hex> runs=45`.
    pub fn line(&self) -> String {
        format!(
            "{IDENTITY_PREFIX} version={} scenario={:016x} axes={:016x} runs={}\n",
            self.version, self.scenario, self.axes, self.runs
        )
    }

    /// The sidecar's JSON (with a final newline): `{"format": "cprrm
    /// sweep", "version": "0.1.0", "scenario": "<16 hex>", "axes": "<16
    /// hex>", "runs": 45}`.
    pub fn to_json(&self) -> String {
        let v = serde_json::json!({
            "format": "cprrm sweep",
            "version": self.version,
            "scenario": format!("{:016x}", self.scenario),
            "axes": format!("{:016x}", self.axes),
            "runs": self.runs,
        });
        serde_json::to_string_pretty(&v).expect("a JSON object") + "\n"
    }

    /// Read a sidecar's JSON, as [`SweepIdentity::to_json`] writes it.
    ///
    /// # Errors
    /// What is wrong with it, for a file message.
    pub fn from_json(text: &str) -> Result<SweepIdentity, String> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| format!("not a sweep sidecar (JSON: {e})"))?;
        if v.get("format").and_then(|f| f.as_str()) != Some("cprrm sweep") {
            return Err("not a sweep sidecar: it needs \"format\": \"cprrm sweep\"".into());
        }
        let text = |k: &str| {
            v.get(k)
                .map(|x| match x {
                    serde_json::Value::String(s) => s.clone(),
                    other => other.to_string(),
                })
                .ok_or_else(|| format!("incomplete sweep sidecar: no \"{k}\""))
        };
        let line = format!(
            "{IDENTITY_PREFIX} version={} scenario={} axes={} runs={}",
            text("version")?,
            text("scenario")?,
            text("axes")?,
            text("runs")?
        );
        Self::parse(&line)
    }

    /// Read an identity line (without its newline).
    ///
    /// # Errors
    /// What is wrong with the line, for a file message.
    pub fn parse(line: &str) -> Result<SweepIdentity, String> {
        let rest = line.strip_prefix(IDENTITY_PREFIX).ok_or_else(|| {
            format!("no sweep identity: the first line must start with `{IDENTITY_PREFIX} version=` (a file written by cprrm sweep, unedited)")
        })?;
        let (mut version, mut scenario, mut axes, mut runs) = (None, None, None, None);
        for item in rest.split_whitespace() {
            let bad = || format!("malformed sweep identity item `{}`", shown(item));
            let (k, v) = item.split_once('=').ok_or_else(bad)?;
            let hex = |v: &str| {
                (v.len() == 16)
                    .then(|| u64::from_str_radix(v, 16).ok())
                    .flatten()
                    .ok_or_else(bad)
            };
            match k {
                "version" if !v.is_empty() => version = Some(v.to_string()),
                "scenario" => scenario = Some(hex(v)?),
                "axes" => axes = Some(hex(v)?),
                "runs" => {
                    runs = Some(
                        v.parse::<usize>()
                            .ok()
                            .filter(|&r| (1..=MAX_RUNS).contains(&r))
                            .ok_or_else(bad)?,
                    )
                }
                _ => return Err(bad()),
            }
        }
        match (version, scenario, axes, runs) {
            (Some(version), Some(scenario), Some(axes), Some(runs)) => Ok(SweepIdentity {
                version,
                scenario,
                axes,
                runs,
            }),
            _ => Err("incomplete sweep identity: it needs version, scenario, axes and runs".into()),
        }
    }

    /// What differs from `other`, in words (empty if nothing does).
    pub fn differences(&self, other: &SweepIdentity) -> Vec<String> {
        let mut d = Vec::new();
        if self.version != other.version {
            d.push(format!(
                "cprrm version {} vs {}",
                self.version, other.version
            ));
        }
        if self.scenario != other.scenario {
            d.push(format!(
                "the base scenario (after --set; hash {:016x} vs {:016x})",
                self.scenario, other.scenario
            ));
        }
        if self.axes != other.axes {
            d.push(format!(
                "the axes (--vary keys or values; hash {:016x} vs {:016x})",
                self.axes, other.axes
            ));
        }
        if self.runs != other.runs {
            d.push(format!(
                "the number of runs, {} vs {}",
                self.runs, other.runs
            ));
        }
        d
    }
}

// ---------------------------------------------------------------------------
// Reading sweep files
// ---------------------------------------------------------------------------

/// Split one line of a sweep CSV into its fields, undoing the quoting of
/// [`csv_row`] (RFC 4180: a quoted field may hold commas and doubled quotes).
pub(super) fn split_csv_line(line: &str) -> Result<Vec<String>, &'static str> {
    let mut fields = Vec::new();
    let mut chars = line.chars().peekable();
    loop {
        let mut field = String::new();
        if chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next() {
                    Some('"') if chars.peek() == Some(&'"') => {
                        chars.next();
                        field.push('"');
                    }
                    Some('"') => break,
                    Some(c) => field.push(c),
                    None => return Err("a quoted field is not closed"),
                }
            }
            match chars.next() {
                None => {
                    fields.push(field);
                    return Ok(fields);
                }
                Some(',') => {}
                Some(_) => return Err("text after a closing quote"),
            }
        } else {
            loop {
                match chars.next() {
                    None => {
                        fields.push(field);
                        return Ok(fields);
                    }
                    Some(',') => break,
                    Some(c) => field.push(c),
                }
            }
        }
        fields.push(field);
    }
}

/// A cell as shown in an error: control characters escaped (a message is
/// one line), and at most 40 characters (a corrupted cell may be long).
pub(super) fn shown(cell: &str) -> String {
    let mut out = String::new();
    for c in cell.chars().take(40) {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    if cell.chars().count() > 40 {
        out.push_str("...");
    }
    out
}

/// How one bounded line read ended.
pub(super) enum LineEnd {
    /// A line with its `\n` (not in the buffer).
    Newline,
    /// The last line of the file, without a line end.
    Eof,
}

/// Read one line into `buf` (without `\n`), at most [`MAX_LINE_BYTES`];
/// `None` at the end of the input.
pub(super) fn read_line_bounded(
    r: &mut dyn BufRead,
    buf: &mut Vec<u8>,
) -> Result<Option<LineEnd>, String> {
    buf.clear();
    loop {
        let avail = match r.fill_buf() {
            Ok(a) => a,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(format!("cannot read: {e}")),
        };
        if avail.is_empty() {
            return Ok((!buf.is_empty()).then_some(LineEnd::Eof));
        }
        let (take, found) = match avail.iter().position(|&b| b == b'\n') {
            Some(i) => (i, true),
            None => (avail.len(), false),
        };
        if buf.len() + take > MAX_LINE_BYTES {
            return Err(format!(
                "a line longer than {MAX_LINE_BYTES} bytes (not a sweep CSV, or corrupted)"
            ));
        }
        buf.extend_from_slice(&avail[..take]);
        r.consume(take + usize::from(found));
        if found {
            return Ok(Some(LineEnd::Newline));
        }
    }
}

/// A sweep CSV file read line by line, in bounded memory: its identity, its
/// header, then one checked [`Row`] at a time.
pub struct SweepReader<'a> {
    pub(super) name: String,
    pub(super) reader: Box<dyn BufRead + 'a>,
    pub(super) buf: Vec<u8>,
    pub(super) line_no: usize,
    /// Bytes up to the end of the last whole line read.
    pub(super) bytes_whole: u64,
    pub(super) identity: SweepIdentity,
    pub(super) header: String,
    pub(super) keys: Vec<String>,
    /// A last line without a line end was met (and not returned).
    pub(super) torn_tail: bool,
    /// Whether a torn last line is dropped (a partial file of a killed
    /// sweep) rather than an error.
    pub(super) allow_torn_tail: bool,
}

impl<'a> SweepReader<'a> {
    /// Open a sweep CSV: read and check its identity line and header. `name`
    /// names the file in errors. With `allow_torn_tail`, a last line without
    /// a line end (a sweep killed while writing it) is dropped, see
    /// [`SweepReader::torn_tail`].
    ///
    /// # Errors
    /// [`SweepError::Merge`] naming the file and line.
    pub fn new(
        name: &str,
        reader: Box<dyn BufRead + 'a>,
        allow_torn_tail: bool,
    ) -> Result<SweepReader<'a>, SweepError> {
        let mut r = SweepReader {
            name: name.to_string(),
            reader,
            buf: Vec::new(),
            line_no: 0,
            bytes_whole: 0,
            identity: SweepIdentity {
                version: String::new(),
                scenario: 0,
                axes: 0,
                runs: 0,
            },
            header: String::new(),
            keys: Vec::new(),
            torn_tail: false,
            allow_torn_tail,
        };
        let first = r
            .next_line()?
            .ok_or_else(|| r.err_file("empty file, not a sweep CSV"))?;
        r.identity = SweepIdentity::parse(&first).map_err(|e| r.err(&e))?;
        let header = r
            .next_line()?
            .ok_or_else(|| r.err_file("no header line after the identity"))?;
        let cols = split_csv_line(&header).map_err(|e| r.err(e))?;
        let n_axes = cols.len().saturating_sub(1 + METRIC_COLUMNS.len());
        if cols.first().map(String::as_str) != Some("index")
            || cols.len() < 2 + METRIC_COLUMNS.len()
            || cols[1 + n_axes..] != METRIC_COLUMNS
        {
            return Err(r.err(&format!(
                "not a sweep CSV header: expected `index`, the axis keys, then {}",
                METRIC_COLUMNS.join(",")
            )));
        }
        r.keys = cols[1..1 + n_axes].to_vec();
        r.header = header;
        Ok(r)
    }

    /// The file's sweep identity.
    pub fn identity(&self) -> &SweepIdentity {
        &self.identity
    }

    /// The header line (without its newline).
    pub fn header(&self) -> &str {
        &self.header
    }

    /// The axis keys of the header.
    pub fn keys(&self) -> &[String] {
        &self.keys
    }

    /// The number of the last line read (1-based).
    pub fn line_no(&self) -> usize {
        self.line_no
    }

    /// Bytes of the file up to the end of the last whole line read: the
    /// length to cut a partial file to before appending to it.
    pub fn bytes_whole(&self) -> u64 {
        self.bytes_whole
    }

    /// Whether a last line without a line end was dropped.
    pub fn torn_tail(&self) -> bool {
        self.torn_tail
    }

    pub(super) fn err(&self, m: &str) -> SweepError {
        SweepError::Merge(format!("{}:{}: {m}", self.name, self.line_no))
    }

    pub(super) fn err_file(&self, m: &str) -> SweepError {
        SweepError::Merge(format!("{}: {m}", self.name))
    }

    /// The next line (CR stripped), `None` at the end.
    pub(super) fn next_line(&mut self) -> Result<Option<String>, SweepError> {
        let end = read_line_bounded(&mut *self.reader, &mut self.buf)
            .map_err(|e| SweepError::Merge(format!("{}:{}: {e}", self.name, self.line_no + 1)))?;
        let Some(end) = end else { return Ok(None) };
        self.line_no += 1;
        if let LineEnd::Eof = end {
            if self.allow_torn_tail {
                self.torn_tail = true;
                return Ok(None);
            }
            return Err(self.err("the last line has no line end (the file was cut short?)"));
        }
        self.bytes_whole += self.buf.len() as u64 + 1;
        let text = std::str::from_utf8(&self.buf)
            .map_err(|_| self.err("not UTF-8 text"))?
            .trim_end_matches('\r')
            .to_string();
        Ok(Some(text))
    }

    /// The next row and its line (without line end), skipping empty lines;
    /// `None` at the end. Every cell is checked: the field count, the run
    /// number (below the identity's number of runs), `completed`, the
    /// verdict and every number.
    ///
    /// # Errors
    /// [`SweepError::Merge`] naming the file and line.
    pub fn next_row(&mut self) -> Result<Option<(Row, String)>, SweepError> {
        loop {
            let Some(line) = self.next_line()? else {
                return Ok(None);
            };
            if line.is_empty() {
                continue;
            }
            let row = self.parse_row(&line)?;
            return Ok(Some((row, line)));
        }
    }

    pub(super) fn parse_row(&self, line: &str) -> Result<Row, SweepError> {
        let n_axes = self.keys.len();
        let ncols = 1 + n_axes + METRIC_COLUMNS.len();
        let f = split_csv_line(line).map_err(|e| self.err(e))?;
        if f.len() != ncols {
            return Err(self.err(&format!(
                "{} fields where the header has {ncols} (a ragged row)",
                f.len()
            )));
        }
        let index = f[0]
            .parse::<usize>()
            .ok()
            .filter(|i| f[0].bytes().all(|b| b.is_ascii_digit()) && *i < self.identity.runs)
            .ok_or_else(|| {
                self.err(&format!(
                    "`{}` is not a run number of this sweep (0 to {})",
                    shown(&f[0]),
                    self.identity.runs - 1
                ))
            })?;
        let m = &f[1 + n_axes..];
        let col = |name: &str| {
            METRIC_COLUMNS
                .iter()
                .position(|c| *c == name)
                .expect("a metric column")
        };
        let completed = match m[0].as_str() {
            "true" => true,
            "false" => false,
            other => {
                return Err(self.err(&format!(
                    "completed = `{}` is not true or false",
                    shown(other)
                )))
            }
        };
        let verdict = match m[1].as_str() {
            "ok" => Verdict::Ok,
            "warnings" => Verdict::Warnings,
            "failed" => Verdict::Failed,
            other => {
                return Err(self.err(&format!(
                    "verdict = `{}` is not ok, warnings or failed",
                    shown(other)
                )))
            }
        };
        let floats_at = col("t_reached_s");
        let counts_at = col("region_switches");
        let metric_cells = &m[floats_at..counts_at + 2];
        let reasons = &m[col("verdict_reasons")];
        let error = &m[col("error")];
        let metrics = if metric_cells.iter().all(String::is_empty) {
            if completed || verdict != Verdict::Failed {
                return Err(self.err(
                    "a run without metrics must have completed = false and verdict = failed",
                ));
            }
            None
        } else {
            let mut x = [0.0; 7];
            for (k, slot) in x.iter_mut().enumerate() {
                let c = &m[floats_at + k];
                *slot = if c.is_empty() {
                    f64::NAN
                } else {
                    c.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| {
                            self.err(&format!(
                                "{} = `{}` is not a finite number",
                                FLOAT_COLUMNS[k],
                                shown(c)
                            ))
                        })?
                };
            }
            if !x[0].is_finite() {
                return Err(self.err("t_reached_s is empty in a row with metrics"));
            }
            let count = |k: usize| -> Result<u64, SweepError> {
                let c = &m[counts_at + k];
                c.parse::<u64>().map_err(|_| {
                    self.err(&format!(
                        "{} = `{}` is not a count",
                        METRIC_COLUMNS[counts_at + k],
                        shown(c)
                    ))
                })
            };
            let region_switches =
                usize::try_from(count(0)?).map_err(|_| self.err("region_switches is too large"))?;
            Some(Metrics {
                verdict,
                verdict_reasons: if reasons.is_empty() {
                    Vec::new()
                } else {
                    reasons.split("; ").map(str::to_string).collect()
                },
                t_reached_s: x[0],
                max_position_error_m: x[1],
                max_theta_error_rad: x[2],
                max_abs_voltage_v: x[3],
                time_saturated_s: x[4],
                min_tension_n: x[5],
                time_negative_or_slack_s: x[6],
                region_switches,
                rhs_evals: count(1)?,
                completed,
            })
        };
        if verdict == Verdict::Ok && !reasons.is_empty() {
            return Err(self.err("verdict = ok with verdict_reasons"));
        }
        if verdict != Verdict::Ok && reasons.is_empty() {
            return Err(self.err(&format!("verdict = {verdict} without verdict_reasons")));
        }
        Ok(Row {
            index,
            values: f[1..1 + n_axes].to_vec(),
            metrics,
            error: (!error.is_empty()).then(|| error.clone()),
        })
    }
}

/// A sweep CSV file read whole, as [`parse_csv`] gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepCsv {
    /// The sweep's identity (the first line).
    pub identity: SweepIdentity,
    /// The axis keys of the header.
    pub keys: Vec<String>,
    /// The rows, in file order.
    pub rows: Vec<Row>,
}

/// Read a sweep CSV as a sweep writes it: the identity line, the header and
/// one [`Row`] per line, in file order. `name` names the file in errors.
///
/// # Errors
/// [`SweepError::Merge`] naming the file and line, for a missing or
/// malformed identity, a header that is not a sweep CSV's, a line with the
/// wrong number of fields, a run number outside the sweep, or a cell that is
/// not a value of its column.
pub fn parse_csv(name: &str, text: &str) -> Result<SweepCsv, SweepError> {
    let mut r = SweepReader::new(name, Box::new(text.as_bytes()), false)?;
    let mut rows = Vec::new();
    while let Some((row, _)) = r.next_row()? {
        rows.push(row);
    }
    Ok(SweepCsv {
        identity: r.identity.clone(),
        keys: r.keys.clone(),
        rows,
    })
}

/// What [`merge_streams`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Merged {
    /// The sweep's identity.
    pub identity: SweepIdentity,
    /// Number of rows written.
    pub runs: usize,
}

/// Merge sweep CSV files (the shards of one sweep, in any order) into one
/// sorted by run number, written to `out` as a plain CSV (the header, then
/// the rows; the sweep's identity, [`Merged::identity`], goes to the
/// sidecar). `inputs` are `(name, reader)` pairs, each with its identity
/// line first (see [`identified_reader`]); names appear in errors.
///
/// Memory stays bounded whatever the files hold: each file is read a line
/// at a time (lines of at most [`MAX_LINE_BYTES`]) and the files are merged
/// as sorted streams, so each must be sorted by run number, as every sweep
/// writes its CSV. Checks that all files are of one sweep (the same
/// [`SweepIdentity`] and header), that every line is a whole row of valid
/// cells, and that every run of the sweep appears exactly once. On an error
/// `out` holds part of the merge: write it to a temporary file.
///
/// # Errors
/// [`SweepError::Merge`] for no input, a file of another sweep (naming what
/// differs), a malformed line (naming file and line), an unsorted file, or
/// duplicate or missing runs; with `expected_total`, also when the sweep
/// has another number of runs.
pub fn merge_streams<'a>(
    inputs: Vec<(String, Box<dyn BufRead + 'a>)>,
    out: &mut dyn Write,
    expected_total: Option<usize>,
) -> Result<Merged, SweepError> {
    let merr = |m: String| SweepError::Merge(m);
    if inputs.is_empty() {
        return Err(merr("nothing to merge: no input files".into()));
    }
    let mut readers = Vec::with_capacity(inputs.len());
    for (name, reader) in inputs {
        let r = SweepReader::new(&name, reader, false)?;
        if let Some(first) = readers.first() {
            let first: &SweepReader = first;
            let d = first.identity.differences(&r.identity);
            if !d.is_empty() {
                return Err(merr(format!(
                    "{name}: not the same sweep as {}: {} differ{}",
                    first.name,
                    d.join("; "),
                    if d.len() == 1 { "s" } else { "" }
                )));
            }
            if r.header != first.header {
                return Err(merr(format!(
                    "{name}:2: header differs from {}'s (not the same sweep?): `{}` vs `{}`",
                    first.name,
                    shown(&r.header),
                    shown(&first.header)
                )));
            }
        }
        readers.push(r);
    }
    let identity = readers[0].identity.clone();
    let total = identity.runs;
    if let Some(t) = expected_total.filter(|&t| t != total) {
        return Err(merr(format!(
            "--total {t}, but the files are of a sweep of {total} runs"
        )));
    }
    let io = |e: std::io::Error| merr(format!("cannot write the merged CSV: {e}"));
    out.write_all(readers[0].header.as_bytes()).map_err(io)?;
    out.write_all(b"\n").map_err(io)?;
    // The head row of each file: (run number, its line, the line number).
    let mut heads: Vec<Option<(usize, String, usize)>> = Vec::with_capacity(readers.len());
    let mut heap = BinaryHeap::new();
    for (k, r) in readers.iter_mut().enumerate() {
        let head = r
            .next_row()?
            .map(|(row, line)| (row.index, line, r.line_no));
        if let Some((i, _, _)) = &head {
            heap.push(Reverse((*i, k)));
        }
        heads.push(head);
    }
    let mut next = 0usize;
    let mut last_from: Option<(usize, usize)> = None; // (file, line) of run next - 1
    let mut missing = 0usize;
    let mut listed: Vec<String> = Vec::new();
    let mut note_missing = |from: usize, to: usize, missing: &mut usize| {
        *missing += to - from;
        for i in from..to.min(from + MISSING_LISTED) {
            if listed.len() < MISSING_LISTED {
                listed.push(i.to_string());
            }
        }
    };
    let mut written = 0usize;
    while let Some(Reverse((i, k))) = heap.pop() {
        let (_, line, ln) = heads[k].take().expect("a head for each heap entry");
        if i < next {
            let (pk, pln) = last_from.expect("a run was written before");
            let (a, b) = (&readers[pk].name, &readers[k].name);
            return Err(merr(if pk == k {
                format!("{b}:{ln}: run {i} appears twice in {b} (lines {pln} and {ln})")
            } else {
                format!(
                    "run {i} appears twice (in {a} and {b}); were shards of different splits mixed?"
                )
            }));
        }
        if i > next {
            note_missing(next, i, &mut missing);
        }
        out.write_all(line.as_bytes()).map_err(io)?;
        out.write_all(b"\n").map_err(io)?;
        written += 1;
        next = i + 1;
        last_from = Some((k, ln));
        let r = &mut readers[k];
        if let Some((row, line)) = r.next_row()? {
            if row.index < i {
                return Err(merr(format!(
                    "{}:{}: run {} after run {i}: the file is not sorted by run number (merge the finished CSV files; a .partial file is continued with --resume)",
                    r.name, r.line_no, row.index
                )));
            }
            heap.push(Reverse((row.index, k)));
            heads[k] = Some((row.index, line, r.line_no));
        }
    }
    if next < total {
        note_missing(next, total, &mut missing);
    }
    if missing > 0 {
        return Err(merr(format!(
            "{missing} of {total} runs missing (first: {}{}); was a shard not run or its file not given?",
            listed.join(", "),
            if missing > MISSING_LISTED { ", ..." } else { "" }
        )));
    }
    Ok(Merged {
        identity,
        runs: written,
    })
}

/// [`merge_streams`] of texts held in memory: `(name, text)` pairs; the
/// merged CSV as text.
///
/// # Errors
/// As [`merge_streams`].
pub fn merge_csv(
    inputs: &[(String, String)],
    expected_total: Option<usize>,
) -> Result<String, SweepError> {
    let streams: Vec<(String, Box<dyn BufRead + '_>)> = inputs
        .iter()
        .map(|(n, t)| (n.clone(), Box::new(t.as_bytes()) as Box<dyn BufRead + '_>))
        .collect();
    let mut out = Vec::new();
    merge_streams(streams, &mut out, expected_total)?;
    String::from_utf8(out).map_err(|_| SweepError::Merge("the merged CSV is not UTF-8".into()))
}
