//! Reads a flight log (CSV, `../shared/flight-log.md`) into columns, checking every row.
//!
//! * The header row follows the `# key: value` metadata lines; column order is free.
//! * Required columns (time, position, velocity, attitude, rate) must be present and measured in
//!   every row; a `nan` or empty cell there is an error, as is any cell of a known column that is
//!   not a number. Optional known columns may hold `nan` or be empty ("not measured").
//! * Unknown columns are kept by name and not parsed.
//! * Time must increase strictly; quaternions must be unit within 1 %.
//!
//! Every error names the file, the line and the column, and no row is skipped: a log either
//! loads whole or not at all.

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read};

/// Columns that every row must measure.
pub const REQUIRED_COLUMNS: [&str; 14] = [
    "t", "x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "wx", "wy", "wz",
];

/// Optional columns without a rotor index.
const OPTIONAL_COLUMNS: [&str; 14] = [
    "ax",
    "ay",
    "az",
    "voltage",
    "current",
    "energy",
    "power",
    "x_d",
    "y_d",
    "z_d",
    "roll_d",
    "pitch_d",
    "yaw_d",
    "d_surface",
];

/// Per-rotor column prefixes (`omega_1` ... `omega_n`).
pub const ROTOR_PREFIXES: [&str; 8] = [
    "omega",
    "thrust",
    "u",
    "alpha",
    "lambda",
    "d_surface",
    "omega_cmd",
    "alpha_cmd",
];

/// Largest accepted | |q| - 1 |.
const QUATERNION_TOLERANCE: f64 = 0.01;

#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("cannot read {file}: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: no header row (expected a line of column names after the '#' lines)")]
    NoHeader { file: String },
    #[error("{file}:{line}: missing required column \"{column}\" ({why})")]
    MissingColumn {
        file: String,
        line: usize,
        column: String,
        why: String,
    },
    #[error("{file}:{line}: column {index} \"{column}\" appears twice in the header")]
    DuplicateColumn {
        file: String,
        line: usize,
        index: usize,
        column: String,
    },
    #[error(
        "{file}:{line}: row has {found} fields but the header has {expected} (truncated or extra fields; first missing column: {first_missing})"
    )]
    FieldCount {
        file: String,
        line: usize,
        expected: usize,
        found: usize,
        first_missing: String,
    },
    #[error("{file}:{line}: column {index} \"{column}\": \"{text}\" is not a number")]
    BadNumber {
        file: String,
        line: usize,
        index: usize,
        column: String,
        text: String,
    },
    #[error(
        "{file}:{line}: column {index} \"{column}\": not measured ({text:?}), but every row needs this column"
    )]
    NotMeasured {
        file: String,
        line: usize,
        index: usize,
        column: String,
        text: String,
    },
    #[error("{file}:{line}: column {index} \"{column}\": value is infinite")]
    Infinite {
        file: String,
        line: usize,
        index: usize,
        column: String,
    },
    #[error(
        "{file}:{line}: column {index} \"t\": time {t} s does not increase (line {prev_line} has {prev} s)"
    )]
    TimeNotIncreasing {
        file: String,
        line: usize,
        index: usize,
        t: f64,
        prev_line: usize,
        prev: f64,
    },
    #[error(
        "{file}:{line}: columns qw, qx, qy, qz: quaternion norm {norm:.4} is not 1 (tolerance {QUATERNION_TOLERANCE})"
    )]
    Quaternion {
        file: String,
        line: usize,
        norm: f64,
    },
    #[error("{file}: the header is at line {line} but no data row follows")]
    Empty { file: String, line: usize },
    #[error("{file}: in-memory log: {why}")]
    Columns { file: String, why: String },
}

/// A flight log held as columns of numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct FlightLog {
    /// The file name, as given.
    pub file: String,
    /// `# key: value` lines before the header.
    pub metadata: Vec<(String, String)>,
    /// All column names, in file order (unknown ones included).
    pub header: Vec<String>,
    /// Line of the header in the file (1-based).
    pub header_line: usize,
    /// File line (1-based) of each row; for a log built in memory ([`FlightLog::from_columns`]),
    /// the row number (1-based).
    pub lines: Vec<usize>,
    /// Rows (0-based index) the source marked unusable, with the reason (e.g. a ULog row
    /// without a GPS fix). Always empty for a CSV log; identification honours it.
    pub excluded: Vec<(usize, String)>,
    columns: HashMap<String, Vec<f64>>,
}

/// Whether `name` is a column this reader parses (and so checks).
fn is_known(name: &str) -> bool {
    if REQUIRED_COLUMNS.contains(&name) || OPTIONAL_COLUMNS.contains(&name) {
        return true;
    }
    ROTOR_PREFIXES.iter().any(|p| {
        name.strip_prefix(p)
            .and_then(|rest| rest.strip_prefix('_'))
            .is_some_and(|idx| !idx.is_empty() && idx.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// A cell: `Some(value)` (NaN for "not measured"), or `None` for text that is not a number.
fn parse_cell(text: &str) -> Option<f64> {
    let t = text.trim();
    if t.is_empty() || t.eq_ignore_ascii_case("nan") {
        return Some(f64::NAN);
    }
    t.parse::<f64>().ok()
}

impl FlightLog {
    /// Reads and checks the log at `path`. A file that does not end with a newline was cut
    /// while being written (a killed process): its last, partial row is dropped.
    pub fn read(path: &std::path::Path) -> Result<FlightLog, LogError> {
        let file = path.display().to_string();
        let mut bytes = std::fs::read(path).map_err(|source| LogError::Io {
            file: file.clone(),
            source,
        })?;
        if bytes.last().is_some_and(|&b| b != b'\n') {
            let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
            tracing::warn!(%file, dropped = bytes.len() - keep, "flight log cut mid-row; partial row dropped");
            bytes.truncate(keep);
        }
        Self::parse(&file, bytes.as_slice())
    }

    /// Reads and checks a log from any reader; `file` names it in errors.
    pub fn parse(file: &str, reader: impl Read) -> Result<FlightLog, LogError> {
        let mut lines = BufReader::new(reader).lines();
        let mut metadata = Vec::new();
        let mut line_no = 0usize;
        let io = |source| LogError::Io {
            file: file.to_string(),
            source,
        };
        // metadata and header
        let header_text = loop {
            let Some(l) = lines.next() else {
                return Err(LogError::NoHeader {
                    file: file.to_string(),
                });
            };
            let l = l.map_err(io)?;
            line_no += 1;
            let t = l.trim();
            if let Some(meta) = t.strip_prefix('#') {
                if let Some((k, v)) = meta.split_once(':') {
                    metadata.push((k.trim().to_string(), v.trim().to_string()));
                }
            } else if !t.is_empty() {
                break l;
            }
        };
        let header_line = line_no;
        let header: Vec<String> = header_text
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        let mut slots: Vec<Option<usize>> = Vec::with_capacity(header.len());
        let mut names: Vec<String> = Vec::new();
        let mut seen = HashMap::new();
        for (index, name) in header.iter().enumerate() {
            if seen.insert(name.clone(), index).is_some() {
                return Err(LogError::DuplicateColumn {
                    file: file.to_string(),
                    line: header_line,
                    index: index + 1,
                    column: name.clone(),
                });
            }
            if is_known(name) {
                slots.push(Some(names.len()));
                names.push(name.clone());
            } else {
                slots.push(None);
            }
        }
        for column in REQUIRED_COLUMNS {
            if !seen.contains_key(column) {
                return Err(LogError::MissingColumn {
                    file: file.to_string(),
                    line: header_line,
                    column: column.to_string(),
                    why: "time, position, velocity, attitude and rate are required".into(),
                });
            }
        }
        let required: Vec<bool> = names
            .iter()
            .map(|n| REQUIRED_COLUMNS.contains(&n.as_str()))
            .collect();
        let t_slot = slots[seen["t"]].unwrap_or(0);
        let q_slots = ["qw", "qx", "qy", "qz"].map(|c| slots[seen[c]].unwrap_or(0));
        let mut data: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        let mut row_lines = Vec::new();
        let mut row = vec![0.0; names.len()];
        let mut prev: Option<(f64, usize)> = None;
        for l in lines {
            let l = l.map_err(io)?;
            line_no += 1;
            let text = l.trim_end_matches('\r');
            if text.trim().is_empty() || text.starts_with('#') {
                continue;
            }
            let mut found = 0usize;
            for (index, cell) in text.split(',').enumerate() {
                found += 1;
                let Some(Some(slot)) = slots.get(index) else {
                    continue;
                };
                let bad = |kind: fn(String, usize, usize, String, String) -> LogError| {
                    kind(
                        file.to_string(),
                        line_no,
                        index + 1,
                        header[index].clone(),
                        cell.trim().to_string(),
                    )
                };
                let x = parse_cell(cell).ok_or_else(|| {
                    bad(|file, line, index, column, text| LogError::BadNumber {
                        file,
                        line,
                        index,
                        column,
                        text,
                    })
                })?;
                if x.is_nan() && required[*slot] {
                    return Err(bad(|file, line, index, column, text| {
                        LogError::NotMeasured {
                            file,
                            line,
                            index,
                            column,
                            text,
                        }
                    }));
                }
                if x.is_infinite() {
                    return Err(LogError::Infinite {
                        file: file.to_string(),
                        line: line_no,
                        index: index + 1,
                        column: header[index].clone(),
                    });
                }
                row[*slot] = x;
            }
            if found != header.len() {
                return Err(LogError::FieldCount {
                    file: file.to_string(),
                    line: line_no,
                    expected: header.len(),
                    found,
                    first_missing: header.get(found).cloned().unwrap_or_else(|| "-".into()),
                });
            }
            let t = row[t_slot];
            if let Some((p, prev_line)) = prev
                && t <= p
            {
                return Err(LogError::TimeNotIncreasing {
                    file: file.to_string(),
                    line: line_no,
                    index: seen["t"] + 1,
                    t,
                    prev_line,
                    prev: p,
                });
            }
            prev = Some((t, line_no));
            let norm = q_slots
                .iter()
                .map(|s| row[*s] * row[*s])
                .sum::<f64>()
                .sqrt();
            if (norm - 1.0).abs() > QUATERNION_TOLERANCE {
                return Err(LogError::Quaternion {
                    file: file.to_string(),
                    line: line_no,
                    norm,
                });
            }
            for (column, x) in data.iter_mut().zip(&row) {
                column.push(*x);
            }
            row_lines.push(line_no);
        }
        if row_lines.is_empty() {
            return Err(LogError::Empty {
                file: file.to_string(),
                line: header_line,
            });
        }
        Ok(FlightLog {
            file: file.to_string(),
            metadata,
            header,
            header_line,
            lines: row_lines,
            excluded: Vec::new(),
            columns: names.into_iter().zip(data).collect(),
        })
    }

    /// A log built in memory (e.g. from a PX4 ULog), with the checks of [`FlightLog::parse`]
    /// that apply: every required column present, all columns as long as `t`, time strictly
    /// increasing, no infinite value. A required column may hold NaN only in a row listed in
    /// `excluded` (row index, reason); rows are numbered 1.. in [`FlightLog::lines`].
    pub fn from_columns(
        file: &str,
        metadata: Vec<(String, String)>,
        columns: Vec<(String, Vec<f64>)>,
        mut excluded: Vec<(usize, String)>,
    ) -> Result<FlightLog, LogError> {
        let bad = |why: String| LogError::Columns {
            file: file.to_string(),
            why,
        };
        let header: Vec<String> = columns.iter().map(|(n, _)| n.clone()).collect();
        let map: HashMap<String, Vec<f64>> = columns.into_iter().collect();
        if map.len() != header.len() {
            return Err(bad("a column name appears twice".into()));
        }
        for c in REQUIRED_COLUMNS {
            if !map.contains_key(c) {
                return Err(bad(format!("missing required column \"{c}\"")));
            }
        }
        let t = &map["t"];
        if t.is_empty() {
            return Err(bad("no rows".into()));
        }
        excluded.sort_by_key(|(k, _)| *k);
        excluded.dedup_by_key(|(k, _)| *k);
        let is_excluded = |k: usize| excluded.binary_search_by_key(&k, |(r, _)| *r).is_ok();
        if let Some((k, _)) = excluded.iter().find(|(k, _)| *k >= t.len()) {
            return Err(bad(format!("excluded row {k} is past the last row")));
        }
        for (name, col) in &map {
            if col.len() != t.len() {
                return Err(bad(format!(
                    "column \"{name}\" has {} rows, \"t\" has {}",
                    col.len(),
                    t.len()
                )));
            }
            if let Some(k) = col.iter().position(|x| x.is_infinite()) {
                return Err(bad(format!("column \"{name}\" row {k}: infinite value")));
            }
            if REQUIRED_COLUMNS.contains(&name.as_str())
                && let Some(k) = (0..col.len()).find(|&k| col[k].is_nan() && !is_excluded(k))
            {
                return Err(bad(format!(
                    "column \"{name}\" row {k}: not measured, but the row is not excluded"
                )));
            }
        }
        if let Some(k) = (0..t.len()).find(|&k| t[k].is_nan() || (k > 0 && t[k] <= t[k - 1])) {
            return Err(bad(format!("time does not increase at row {k}")));
        }
        let rows = t.len();
        Ok(FlightLog {
            file: file.to_string(),
            metadata,
            header,
            header_line: 0,
            lines: (1..=rows).collect(),
            excluded,
            columns: map,
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.lines.len()
    }

    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }

    /// A known column by name, if the log has it.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns.get(name).map(|v| v.as_slice())
    }

    /// A column that [`FlightLog::read`] guarantees (one of [`REQUIRED_COLUMNS`]).
    pub fn required(&self, name: &'static str) -> &[f64] {
        debug_assert!(REQUIRED_COLUMNS.contains(&name));
        self.columns.get(name).map_or(&[], |v| v.as_slice())
    }

    /// The columns `prefix_1` .. `prefix_n`, if all are present.
    pub fn rotor_columns(&self, prefix: &str, n: usize) -> Option<Vec<&[f64]>> {
        (1..=n)
            .map(|i| self.column(&format!("{prefix}_{i}")))
            .collect()
    }

    /// The first of `prefix_1` .. `prefix_n` that is missing, if any.
    pub fn first_missing_rotor_column(&self, prefix: &str, n: usize) -> Option<String> {
        (1..=n)
            .map(|i| format!("{prefix}_{i}"))
            .find(|c| self.column(c).is_none())
    }

    /// The metadata value of `key`.
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "t,x,y,z,vx,vy,vz,qw,qx,qy,qz,wx,wy,wz";

    fn row(t: f64) -> String {
        format!("{t},0,0,1,0,0,0,1,0,0,0,0,0,0")
    }

    #[test]
    fn a_minimal_log_reads_with_metadata_and_unknown_columns() {
        let text = format!(
            "# vehicle: config/vehicle.toml\n{HEAD},note\n{},hello\n{},\n",
            row(0.0),
            row(0.01)
        );
        let log = FlightLog::parse("a.csv", text.as_bytes()).unwrap();
        assert_eq!(log.len(), 2);
        assert_eq!(log.lines, vec![3, 4]);
        assert_eq!(log.meta("vehicle"), Some("config/vehicle.toml"));
        assert_eq!(log.required("z"), &[1.0, 1.0]);
        assert!(log.column("note").is_none());
        assert_eq!(log.header.last().map(String::as_str), Some("note"));
    }

    #[test]
    fn optional_columns_may_be_nan_or_empty() {
        let text = format!(
            "{HEAD},omega_1\n{},nan\n{},\n{},50\n",
            row(0.0),
            row(0.1),
            row(0.2)
        );
        let log = FlightLog::parse("a.csv", text.as_bytes()).unwrap();
        let w = log.column("omega_1").unwrap();
        assert!(w[0].is_nan() && w[1].is_nan() && w[2] == 50.0);
    }

    #[test]
    fn every_malformation_names_file_line_and_column() {
        let err = |text: String| {
            FlightLog::parse("f.csv", text.as_bytes())
                .unwrap_err()
                .to_string()
        };
        let e = err(format!("{HEAD}\n{}\n0.1,0,0\n", row(0.0)));
        assert!(
            e.starts_with("f.csv:3:")
                && e.contains("3 fields")
                && e.contains("first missing column: z"),
            "{e}"
        );
        let e = err(format!("{HEAD}\n{}\n{}\n", row(0.1), row(0.05)));
        assert!(
            e.starts_with("f.csv:3: column 1 \"t\"") && e.contains("line 2"),
            "{e}"
        );
        let e = err(format!("{HEAD}\n{}\n{}\n", row(0.0), row(0.0)));
        assert!(e.contains("does not increase"), "{e}");
        let e = err("t,x,y,z,vx,vy,qw,qx,qy,qz,wx,wy,wz\n".to_string());
        assert!(
            e.starts_with("f.csv:1: missing required column \"vz\""),
            "{e}"
        );
        let e = err(format!(
            "{HEAD}\n{}\n0.1,0,0,1,nan,0,0,1,0,0,0,0,0,0\n",
            row(0.0)
        ));
        assert!(
            e.starts_with("f.csv:3: column 5 \"vx\": not measured"),
            "{e}"
        );
        let e = err(format!("{HEAD},ax\n{},0.1.2\n", row(0.0)));
        assert!(
            e.starts_with("f.csv:2: column 15 \"ax\": \"0.1.2\" is not a number"),
            "{e}"
        );
        let e = err(format!("{HEAD}\n0,0,0,1,0,0,0,0.9,0,0,0,0,0,0\n"));
        assert!(e.starts_with("f.csv:2: columns qw, qx, qy, qz"), "{e}");
        let e = err(format!("# only metadata\n{HEAD}\n"));
        assert!(e.contains("no data row"), "{e}");
        let e = err(format!("{HEAD},x\n"));
        assert!(e.contains("column 15 \"x\" appears twice"), "{e}");
    }
}
