//! Scenario text: loading files and presets, writing TOML, and the key
//! paths of [`Scenario::set`] (`winch[2].r0_m`), with errors that name the
//! key, the line and the column.

use super::*;
use std::path::Path;

impl Scenario {
    /// The paper's case study, parsed from [`PAPER_TOML`].
    ///
    /// # Panics
    ///
    /// If the embedded file does not parse (a build defect, caught by the
    /// tests).
    pub fn paper() -> Self {
        // The embedded files skip the array-length check (a test runs it).
        parse_typed(PAPER_TOML, "scenarios/paper.toml")
            .expect("the embedded scenarios/paper.toml parses")
    }

    /// A preset by name (see [`PRESETS`]) with its commented TOML text; an
    /// unknown name is an error that lists the presets.
    pub fn preset(name: &str) -> Result<(Self, &'static str), ScenarioError> {
        let (_, text) = PRESETS.iter().find(|(n, _)| *n == name).ok_or_else(|| {
            invalid(
                "--preset",
                format!(
                    "`{name}` is not a preset; the presets are {}",
                    PRESETS
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?;
        let sc = parse_typed(text, &format!("preset {name}"))?;
        Ok((sc, text))
    }

    /// Parse a scenario from TOML text. Unknown keys and values of the wrong
    /// type are errors that name the key and the line. Values are not
    /// range-checked here; see [`Scenario::build`].
    pub fn from_toml_str(text: &str) -> Result<Self, ScenarioError> {
        parse(text, STRING_SOURCE)
    }

    /// Read and parse a scenario file; errors name the file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Io {
            path: name.clone(),
            message: e.to_string(),
        })?;
        parse(&text, &name)
    }

    /// The scenario as TOML (without comments); [`Scenario::from_toml_str`]
    /// reads it back unchanged.
    ///
    /// # Panics
    ///
    /// Never for a [`Scenario`]: every field has a TOML representation.
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).expect("a scenario always serializes to TOML")
    }

    /// Override one value by its dotted key, as the CLI (`--formulation`,
    /// `--cable`, `--set key=value`) and parameter sweeps do.
    ///
    /// - `key` addresses a field: `controller.kp`, `model.formulation`,
    ///   `model.literal_map.cond_max`, `trajectory.v_max_m_per_s`;
    ///   `winch.r0_m` sets the key on all winches, `winch[2].r0_m` on winch 2
    ///   only (winch and cable numbers are 1-based, 1 to n).
    /// - `value` is a TOML value: `40`, `1e-3`, `nan`, `[0.0, 0.12]`,
    ///   `"paper"`; for string fields the quotes may be left out
    ///   (`model.formulation=paper`).
    ///
    /// Unknown keys and values of the wrong type are errors naming the key;
    /// on error `self` is unchanged. Ranges are checked by
    /// [`Scenario::build`], not here.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), ScenarioError> {
        let path = KeyPath::parse(key)?;
        let trimmed = value.trim();
        if trimmed.contains(['\n', '\r']) {
            // TOML would read the first line and take the rest as further
            // keys or a comment: refuse instead of dropping it.
            return Err(invalid(
                key,
                format!(
                    "cannot be set to a value of several lines, got `{}`",
                    trimmed.escape_debug()
                ),
            ));
        }
        let quoted = trimmed.starts_with('"') || trimmed.starts_with('\'');
        let parsed = parse_value(trimmed);
        match self.with_value(&path, key, parsed.clone(), trimmed) {
            Ok(s) => {
                *self = s;
                Ok(())
            }
            Err(first) => {
                // A bare word that TOML reads as a number or boolean may be
                // meant as a string (e.g. `name=2024`).
                if quoted || matches!(parsed, toml::Value::String(_)) {
                    return Err(first);
                }
                let as_string = toml::Value::String(trimmed.to_string());
                match self.with_value(&path, key, as_string, trimmed) {
                    Ok(s) => {
                        *self = s;
                        Ok(())
                    }
                    Err(_) => Err(first),
                }
            }
        }
    }

    /// The scenario with `value` at `path`, through the TOML data model, so
    /// that unknown keys and wrong types are caught as in a file.
    pub(crate) fn with_value(
        &self,
        path: &KeyPath,
        key: &str,
        value: toml::Value,
        shown: &str,
    ) -> Result<Self, ScenarioError> {
        let mut root = toml::Table::try_from(self).map_err(|e| {
            invalid(
                key,
                format!("cannot be set: the scenario does not serialize ({e})"),
            )
        })?;
        if path.head == "winch" || path.head == "cable" {
            let what = path.head.as_str();
            let noun = |count: usize| match (what, count) {
                ("winch", 1) => "winch",
                ("winch", _) => "winches",
                (_, 1) => "cable",
                _ => "cables",
            };
            let Some(toml::Value::Array(items)) = root.get_mut(what) else {
                return Err(invalid(
                    key,
                    format!("cannot be set: the scenario has no [[{what}]] tables"),
                ));
            };
            let n = items.len();
            if path.rest.is_empty() {
                return Err(invalid(
                    key,
                    format!("names a {what}, not a key; use e.g. {what}[2].{ex} or {what}.{ex} (all {})", noun(2),
                        ex = if what == "winch" { "r0_m" } else { "initial_wound_m" }),
                ));
            }
            let targets: Vec<usize> = match path.index {
                None => (0..n).collect(),
                Some(i) if (1..=n).contains(&i) => vec![i - 1],
                Some(i) => {
                    return Err(invalid(
                        key,
                        format!(
                            "addresses {what} {i}, but {what} numbers are 1-based, 1 to {n} (the scenario has {n} {})", noun(n)
                        ),
                    ))
                }
            };
            for i in targets {
                let Some(table) = items[i].as_table_mut() else {
                    return Err(invalid(
                        key,
                        format!("cannot be set: {what}[{}] is not a table", i + 1),
                    ));
                };
                set_in_table(table, &path.rest, value.clone(), key)?;
            }
        } else {
            let mut segments = vec![path.head.clone()];
            segments.extend(path.rest.iter().cloned());
            set_in_table(&mut root, &segments, value, key)?;
        }
        toml::Value::Table(root)
            .try_into::<Scenario>()
            .map_err(|e| {
                let message = one_line(e.message());
                if message.starts_with("unknown field") {
                    invalid(key, format!("is not a scenario key ({message})"))
                } else {
                    invalid(key, format!("cannot be set to `{shown}`: {message}"))
                }
            })
    }
}

/// A parsed dotted key: `head[index].rest...`.
pub(crate) struct KeyPath {
    pub(crate) head: String,
    pub(crate) index: Option<usize>,
    pub(crate) rest: Vec<String>,
}

impl KeyPath {
    pub(crate) fn parse(key: &str) -> Result<Self, ScenarioError> {
        let mut parts = key.split('.');
        let first = parts.next().unwrap_or_default();
        let rest: Vec<String> = parts.map(str::to_string).collect();
        let bad = |why: &str| invalid(key, format!("is not a valid key: {why}"));
        if first.is_empty() || rest.iter().any(|s| s.is_empty()) {
            return Err(bad("empty part; write e.g. controller.kp"));
        }
        let valid = |s: &str| {
            s.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        };
        if let Some(r) = rest.iter().find(|s| !valid(s)) {
            let why = if r.contains('[') {
                "indexing `[n]` is only supported as winch[n] and cable[n]".to_string()
            } else {
                format!("`{r}` is not a bare key")
            };
            return Err(bad(&why));
        }
        let (head, index) = match first.split_once('[') {
            None => (first.to_string(), None),
            Some((name, idx)) => {
                if name != "winch" && name != "cable" {
                    return Err(bad(
                        "indexing `[n]` is only supported as winch[n] and cable[n]",
                    ));
                }
                let n = idx
                    .strip_suffix(']')
                    .and_then(|s| s.trim().parse::<usize>().ok())
                    .ok_or_else(|| bad(&format!("write {name}[n] with n = 1, 2, ...")))?;
                if n == 0 {
                    return Err(invalid(
                        key,
                        format!("addresses {name} 0, but {name} numbers are 1-based"),
                    ));
                }
                (name.to_string(), Some(n))
            }
        };
        if !valid(&head) {
            return Err(bad(&format!("`{head}` is not a bare key")));
        }
        Ok(Self { head, index, rest })
    }
}

pub(crate) fn set_in_table(
    table: &mut toml::Table,
    segments: &[String],
    value: toml::Value,
    key: &str,
) -> Result<(), ScenarioError> {
    let (last, parents) = segments.split_last().expect("a key has at least one part");
    let mut t = table;
    for (k, seg) in parents.iter().enumerate() {
        let entry = t
            .entry(seg.clone())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            _ => {
                return Err(invalid(
                    key,
                    format!(
                        "is not a scenario key: `{}` is a value, not a section",
                        parents[..=k].join(".")
                    ),
                ))
            }
        };
    }
    t.insert(last.clone(), value);
    Ok(())
}

/// A command-line value as TOML; a bare word that is not TOML is a string.
pub(crate) fn parse_value(text: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_string()))
}

pub(crate) fn parse(text: &str, source_name: &str) -> Result<Scenario, ScenarioError> {
    let sc = parse_typed(text, source_name)?;
    // The typed reading keeps the first elements of an array that is too
    // long for its key (`start_m = [0.1, 0.1, -0.3, 99.0]`); compare every
    // array with what was kept, so that none is silently truncated.
    if let (Ok(raw), Ok(toml::Value::Table(kept))) = (
        toml::from_str::<toml::Table>(text),
        toml::Value::try_from(&sc),
    ) {
        if let Some(message) = array_length_mismatch(&raw, &kept, "") {
            return Err(ScenarioError::Parse {
                source_name: source_name.to_string(),
                message,
            });
        }
    }
    Ok(sc)
}

/// The first array of `raw` whose length differs from the same key's in
/// `kept` (the scenario as read), as `key: has 4 values, but takes 3`.
pub(crate) fn array_length_mismatch(
    raw: &toml::Table,
    kept: &toml::Table,
    prefix: &str,
) -> Option<String> {
    for (k, v) in raw {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (v, kept.get(k)) {
            (toml::Value::Table(r), Some(toml::Value::Table(t))) => {
                if let Some(m) = array_length_mismatch(r, t, &key) {
                    return Some(m);
                }
            }
            (toml::Value::Array(r), Some(toml::Value::Array(t))) => {
                if r.len() != t.len() {
                    return Some(format!(
                        "{key}: has {} values, but takes {}",
                        r.len(),
                        t.len()
                    ));
                }
                for (i, (a, b)) in r.iter().zip(t).enumerate() {
                    let item = format!("{key}[{}]", i + 1);
                    match (a, b) {
                        (toml::Value::Table(a), toml::Value::Table(b)) => {
                            if let Some(m) = array_length_mismatch(a, b, &item) {
                                return Some(m);
                            }
                        }
                        (toml::Value::Array(a), toml::Value::Array(b)) if a.len() != b.len() => {
                            return Some(format!(
                                "{item}: has {} values, but takes {}",
                                a.len(),
                                b.len()
                            ));
                        }
                        _ => {}
                    }
                }
            }
            _ => {}
        }
    }
    None
}

pub(crate) fn parse_typed(text: &str, source_name: &str) -> Result<Scenario, ScenarioError> {
    toml::from_str::<Scenario>(text).map_err(|e| {
        let mut message = String::new();
        let what = one_line(e.message());
        // A missing field is reported on its whole table: for the root table
        // the position says nothing, and the key on that line is not the one
        // missing (the message names it).
        let missing = what.starts_with("missing field");
        if let Some(span) = e.span().filter(|s| !(missing && s.start == 0)) {
            let (line, column) = line_column(text, span.start);
            message.push_str(&format!("{line}:{column}: "));
            if let Some(key) = key_at(text, span.start, missing) {
                message.push_str(&key);
                message.push_str(": ");
            }
        }
        message.push_str(&what);
        ScenarioError::Parse {
            source_name: source_name.to_string(),
            message,
        }
    })
}

pub(crate) fn one_line(s: &str) -> String {
    s.trim()
        .lines()
        .map(str::trim)
        .collect::<Vec<_>>()
        .join("; ")
}

/// 1-based line and column (in characters) of a byte offset.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = floor_char_boundary(text, offset);
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, text[line_start..offset].chars().count() + 1)
}

pub(crate) fn floor_char_boundary(text: &str, offset: usize) -> usize {
    let mut o = offset.min(text.len());
    while !text.is_char_boundary(o) {
        o -= 1;
    }
    o
}

/// The dotted key (`controller.kp`, `winch[2].r0_m`, `model.literal_map`) of
/// the line holding byte `offset`: the current table header plus the key
/// before `=` (on this line or, inside a multi-line array, the last one
/// above); with `table_only`, just the table. A line-based reading, good
/// for the files this schema describes; `None` where no key applies.
pub(crate) fn key_at(text: &str, offset: usize, table_only: bool) -> Option<String> {
    let offset = floor_char_boundary(text, offset);
    let mut table: Option<String> = None;
    let mut key: Option<String> = None;
    let mut winches = 0usize;
    let mut start = 0usize;
    for line in text.split_inclusive('\n') {
        let end = start + line.len();
        let t = line.trim();
        let is_header = t.starts_with('[');
        if let Some(inner) = t.strip_prefix("[[") {
            let name = inner
                .split("]]")
                .next()
                .unwrap_or_default()
                .trim()
                .to_string();
            if name == "winch" {
                winches += 1;
                table = Some(format!("winch[{winches}]"));
            } else {
                table = Some(name);
            }
            key = None;
        } else if let Some(inner) = t.strip_prefix('[') {
            table = Some(
                inner
                    .split(']')
                    .next()
                    .unwrap_or_default()
                    .trim()
                    .to_string(),
            );
            key = None;
        } else if !t.starts_with('#') {
            if let Some((k, _)) = t.split_once('=') {
                key = Some(k.trim().trim_matches(|c| c == '"' || c == '\'').to_string());
            }
        }
        if offset < end || end == text.len() {
            if is_header || table_only {
                return table;
            }
            return match (table, key) {
                (Some(t), Some(k)) => Some(format!("{t}.{k}")),
                (None, Some(k)) => Some(k),
                (Some(t), None) => Some(t),
                (None, None) => None,
            };
        }
        start = end;
    }
    None
}

// ---------------------------------------------------------------------------
// Validation: raw -> model
// ---------------------------------------------------------------------------
