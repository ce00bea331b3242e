//! Step-response log files (CSV) for the heading-model identification.
//!
//! # Format
//!
//! A header row and one row per sample, comma separated, no comment lines:
//!
//! ```text
//! time_s,reference_heading_rad,measured_heading_rad
//! -2.500000,0.000000,0.012345
//! ```
//!
//! Columns are found by name, so their order is free and extra columns are ignored.
//! The headings may be given in degrees instead by naming the columns
//! `reference_heading_deg` / `measured_heading_deg`; times are always seconds.

use std::path::Path;

/// A step-response log: time, reference (desired) heading and measured heading.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepLog {
    /// Sample times, s, strictly increasing.
    pub time_s: Vec<f64>,
    /// Reference (desired) heading sent to the vehicle, rad.
    pub reference_rad: Vec<f64>,
    /// Heading measured on board, rad.
    pub measured_rad: Vec<f64>,
}

/// Errors reading or writing a step-response log.
#[derive(Debug, thiserror::Error)]
pub enum StepLogError {
    /// The file could not be read or written.
    #[error("{file}: {error}")]
    Io {
        /// File path.
        file: String,
        /// Underlying error.
        error: std::io::Error,
    },
    /// A required column is missing from the header.
    #[error("{file}: line 1: missing column `{expected}` (header is `{found}`)")]
    MissingColumn {
        /// File path.
        file: String,
        /// Accepted names.
        expected: String,
        /// The header that was found.
        found: String,
    },
    /// A field is not a number or a row is malformed.
    #[error("{file}: line {line}: {message}")]
    Field {
        /// File path.
        file: String,
        /// One-based line number.
        line: u64,
        /// What was wrong and what was expected.
        message: String,
    },
    /// The file has a header and no samples.
    #[error("{file}: no data rows after the header")]
    Empty {
        /// File path.
        file: String,
    },
}

/// Largest magnitude of a time (s) or heading (rad or degrees) in a step log: a
/// heading of 1e6 degrees is 2 800 turns, a time of 1e6 s eleven days.
pub const MAX_STEP_LOG_VALUE: f64 = 1e6;

enum Unit {
    Rad,
    Deg,
}

fn find_column(
    header: &csv::StringRecord,
    base: &str,
    file: &str,
) -> Result<(usize, Unit), StepLogError> {
    let found: Vec<(usize, Unit, &str)> = header
        .iter()
        .enumerate()
        .filter_map(|(i, h)| {
            let h = h.trim();
            if h == format!("{base}_rad") {
                Some((i, Unit::Rad, h))
            } else if h == format!("{base}_deg") {
                Some((i, Unit::Deg, h))
            } else {
                None
            }
        })
        .collect();
    if found.len() > 1 {
        return Err(StepLogError::Field {
            file: file.into(),
            line: 1,
            message: format!(
                "columns {} both give the {}; keep one",
                found
                    .iter()
                    .map(|f| format!("`{}` (column {})", f.2, f.0 + 1))
                    .collect::<Vec<_>>()
                    .join(" and "),
                base.replace('_', " ")
            ),
        });
    }
    if let Some((i, u, _)) = found.into_iter().next() {
        return Ok((i, u));
    }
    Err(StepLogError::MissingColumn {
        file: file.into(),
        expected: format!("{base}_rad or {base}_deg"),
        found: header.iter().collect::<Vec<_>>().join(","),
    })
}

/// Parses a step-response log from CSV text. `file` names the source in errors.
pub fn parse_step_log(text: &str, file: &str) -> Result<StepLog, StepLogError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header = rdr
        .headers()
        .map_err(|e| StepLogError::Field {
            file: file.into(),
            line: 1,
            message: format!("cannot read the header: {e}"),
        })?
        .clone();
    for (i, h) in header.iter().enumerate() {
        let h = h.trim();
        if let Some(j) = header.iter().take(i).position(|o| o.trim() == h) {
            return Err(StepLogError::Field {
                file: file.into(),
                line: 1,
                message: format!(
                    "column `{h}` appears twice (columns {} and {}); keep one",
                    j + 1,
                    i + 1
                ),
            });
        }
    }
    let time_col = header
        .iter()
        .position(|h| h.trim() == "time_s")
        .ok_or_else(|| StepLogError::MissingColumn {
            file: file.into(),
            expected: "time_s".into(),
            found: header.iter().collect::<Vec<_>>().join(","),
        })?;
    let (ref_col, ref_unit) = find_column(&header, "reference_heading", file)?;
    let (meas_col, meas_unit) = find_column(&header, "measured_heading", file)?;
    let mut log = StepLog::default();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| StepLogError::Field {
            file: file.into(),
            line: e.position().map(|p| p.line()).unwrap_or(0),
            message: format!("malformed row: {e}"),
        })?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let get = |col: usize, name: &str| -> Result<f64, StepLogError> {
            let raw = rec.get(col).ok_or_else(|| StepLogError::Field {
                file: file.into(),
                line,
                message: format!("missing field `{name}` (expected {} fields)", header.len()),
            })?;
            raw.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && v.abs() <= MAX_STEP_LOG_VALUE)
                .ok_or_else(|| StepLogError::Field {
                    file: file.into(),
                    line,
                    message: format!(
                        "field `{name}` = `{raw}`: expected a finite number of at most {MAX_STEP_LOG_VALUE:e} in magnitude"
                    ),
                })
        };
        let t = get(time_col, "time_s")?;
        let r = get(ref_col, &header[ref_col])?;
        let m = get(meas_col, &header[meas_col])?;
        if let Some(&prev) = log.time_s.last() {
            if t <= prev {
                return Err(StepLogError::Field {
                    file: file.into(),
                    line,
                    message: format!("time_s = {t} does not increase (previous row {prev})"),
                });
            }
        }
        let conv = |v: f64, u: &Unit| match u {
            Unit::Rad => v,
            Unit::Deg => v.to_radians(),
        };
        log.time_s.push(t);
        log.reference_rad.push(conv(r, &ref_unit));
        log.measured_rad.push(conv(m, &meas_unit));
    }
    if log.time_s.is_empty() {
        return Err(StepLogError::Empty { file: file.into() });
    }
    Ok(log)
}

/// Reads a step-response log file.
pub fn read_step_log(path: &Path) -> Result<StepLog, StepLogError> {
    let file = path.display().to_string();
    let text = crate::formats::io::read_text_limited(path, crate::formats::io::MAX_TABLE_BYTES)
        .map_err(|error| StepLogError::Io {
            file: file.clone(),
            error,
        })?;
    parse_step_log(&text, &file)
}

/// Formats a log as CSV in radians with six decimals (micro-radian resolution, far
/// below any gyro's noise).
pub fn step_log_to_csv(log: &StepLog) -> String {
    let mut s = String::from("time_s,reference_heading_rad,measured_heading_rad\n");
    for i in 0..log.time_s.len() {
        s.push_str(&format!(
            "{:.6},{:.6},{:.6}\n",
            log.time_s[i], log.reference_rad[i], log.measured_rad[i]
        ));
    }
    s
}

/// Writes a log atomically.
pub fn write_step_log(path: &Path, log: &StepLog) -> Result<(), StepLogError> {
    crate::formats::io::write_atomic(path, step_log_to_csv(log).as_bytes()).map_err(|error| {
        StepLogError::Io {
            file: path.display().to_string(),
            error,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regress_round_trip_and_degree_columns() {
        let text = "measured_heading_deg,time_s,reference_heading_deg\n0,0,0\n45,0.1,90\n";
        let log = parse_step_log(text, "t.csv").unwrap();
        assert_eq!(log.time_s, vec![0.0, 0.1]);
        assert!((log.reference_rad[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((log.measured_rad[1] - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
        let again = parse_step_log(&step_log_to_csv(&log), "u.csv").unwrap();
        assert_eq!(again.time_s, log.time_s);
    }

    #[test]
    fn regress_bad_field_names_file_line_and_expectation() {
        let text = "time_s,reference_heading_rad,measured_heading_rad\n0,0,0\n0.1,abc,0\n";
        let err = parse_step_log(text, "log.csv").unwrap_err().to_string();
        assert!(err.contains("log.csv: line 3"), "{err}");
        assert!(
            err.contains("reference_heading_rad") && err.contains("finite number"),
            "{err}"
        );
    }

    #[test]
    fn regress_missing_column_and_non_increasing_time_are_errors() {
        let err = parse_step_log("time_s,reference_heading_rad\n0,0\n", "a.csv")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("measured_heading_rad or measured_heading_deg"),
            "{err}"
        );
        let err = parse_step_log(
            "time_s,reference_heading_rad,measured_heading_rad\n0,0,0\n0,0,0\n",
            "b.csv",
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("line 3") && err.contains("does not increase"),
            "{err}"
        );
        assert!(matches!(
            parse_step_log(
                "time_s,reference_heading_rad,measured_heading_rad\n",
                "c.csv"
            ),
            Err(StepLogError::Empty { .. })
        ));
    }
}
