//! The pose file of `trajectory.file`: a CSV of timed poses, `t,x,y,z` or
//! `t,x,y,z,a,b,c` (time \[s\], position \[m\], orientation \[rad\]),
//! parsed into the physics library's [`Poses`] for its
//! [`TimedSpline`](cprrm::trajectory::file::TimedSpline).
//!
//! A first line that is not numeric is a header; empty lines and lines
//! starting with `#` are skipped, and so is a UTF-8 byte-order mark. Times must
//! increase strictly, every value must be finite, and at least two rows are
//! needed. The orientation columns are checked and not used: a platform's
//! orientation along a timed path comes from `platform.orientation_*`.

use cprrm::trajectory::file::Poses;
use cprrm::trajectory::TrajectoryError;
use nalgebra::Vector3;

/// Parse the CSV `text` of the file `name` (named in errors with the line).
/// A UTF-8 byte-order mark at the start (written by some spreadsheet
/// exports) is not part of the first field.
pub fn parse_csv(text: &str, name: &str) -> Result<Poses, TrajectoryError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let err = |line: usize, reason: String| TrajectoryError::File {
        path: name.to_string(),
        line,
        reason,
    };
    const COLUMNS: [&str; 7] = ["t", "x", "y", "z", "a", "b", "c"];
    let mut times: Vec<f64> = Vec::new();
    let mut points = Vec::new();
    let mut columns: Option<usize> = None;
    let mut seen_content = false;
    let mut last_line = 0;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        last_line = line;
        let t = raw.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = t.split(',').map(str::trim).collect();
        let parsed: Vec<Option<f64>> = fields.iter().map(|f| f.parse::<f64>().ok()).collect();
        let first = !seen_content;
        seen_content = true;
        if first && parsed.iter().any(Option::is_none) {
            continue; // header
        }
        if fields.len() != 4 && fields.len() != 7 {
            return Err(err(
                line,
                format!(
                    "has {} columns; expected t,x,y,z or t,x,y,z,a,b,c",
                    fields.len()
                ),
            ));
        }
        match columns {
            Some(c) if c != fields.len() => {
                return Err(err(
                    line,
                    format!("has {} columns, the rows above {c}", fields.len()),
                ))
            }
            _ => columns = Some(fields.len()),
        }
        let mut row = [0.0; 7];
        for (k, (f, v)) in fields.iter().zip(&parsed).enumerate() {
            let v =
                v.ok_or_else(|| err(line, format!("{} = `{f}` is not a number", COLUMNS[k])))?;
            if !v.is_finite() {
                return Err(err(line, format!("{} = {v} is not finite", COLUMNS[k])));
            }
            row[k] = v;
        }
        if let Some(&prev) = times.last() {
            if row[0] <= prev {
                return Err(err(
                    line,
                    format!(
                        "t = {} s is not after the previous row's {prev} s; times must increase",
                        row[0]
                    ),
                ));
            }
        }
        times.push(row[0]);
        points.push(Vector3::new(row[1], row[2], row[3]));
    }
    if times.len() < 2 {
        return Err(err(
            last_line,
            format!(
                "has {} data rows; a trajectory needs at least 2",
                times.len()
            ),
        ));
    }
    Ok(Poses { times, points })
}

/// Read and parse the pose file at `path`.
pub fn read_csv(path: &std::path::Path) -> Result<Poses, TrajectoryError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| TrajectoryError::File {
        path: name.clone(),
        line: 0,
        reason: format!("cannot be read: {e}"),
    })?;
    parse_csv(&text, &name)
}

#[cfg(test)]
mod tests {
    //! Regression: a headerless file that starts with a UTF-8 byte-order
    //! mark lost its first row (the BOM made it a "header").
    use super::*;
    use cprrm::trajectory::file::TimedSpline;
    use cprrm::trajectory::Trajectory;

    #[test]
    fn a_byte_order_mark_does_not_drop_the_first_row() {
        let plain = "0,0,0,0\n1,0.1,0,0\n2,0.2,0,0\n";
        let with_bom = format!("\u{feff}{plain}");
        let a = parse_csv(plain, "plain.csv").unwrap();
        let b = parse_csv(&with_bom, "bom.csv").unwrap();
        assert_eq!(b.times, vec![0.0, 1.0, 2.0]);
        assert_eq!(a, b);
        let spline = TimedSpline::new(&b).unwrap();
        assert_eq!(spline.duration(), 2.0);
        // A header after the mark is still a header.
        let header = format!("\u{feff}t,x,y,z\n{plain}");
        assert_eq!(parse_csv(&header, "h.csv").unwrap(), a);
    }
}
