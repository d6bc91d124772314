//! Importers for public BLE recordings: each turns a dataset's own files
//! into scenario folders (dataset-format.md), validating every row.
//!
//! - [`danis`]: the Daniş et al. "tetam" tracks (Boğaziçi University), one
//!   moving beacon heard by 12 fixed receivers, camera ground truth.
//! - [`uji`]: the UJI BLE RSS database (Mendoza-Silva et al. 2019), a
//!   fingerprint survey over 24 + 22 beacons with 3 phones, 3 transmit
//!   powers and 2 campaigns.
//!
//! Malformed rows (wrong field count, a field that is not a number) are
//! errors naming the file, line and column; rows that are well formed but
//! unusable (an unknown device, an impossible RSSI) are skipped and counted
//! per reason in the [`ImportReport`].

use std::fmt;

pub mod danis;
pub mod uji;

/// What an importer read, skipped and noticed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImportReport {
    /// What was imported (dataset and part).
    pub source: String,
    /// Data rows read.
    pub rows_read: usize,
    /// Rows written out (after skips).
    pub rows_kept: usize,
    /// Skipped rows per reason, in first-seen order.
    pub skipped: Vec<(String, usize)>,
    /// Other facts worth knowing (reordered rows, checks against truth).
    pub notes: Vec<String>,
}

impl ImportReport {
    /// Counts one skipped row for `why`.
    pub fn skip(&mut self, why: impl Into<String>) {
        let why = why.into();
        match self.skipped.iter_mut().find(|(w, _)| *w == why) {
            Some((_, n)) => *n += 1,
            None => self.skipped.push((why, 1)),
        }
    }

    /// Total skipped rows.
    pub fn skipped_rows(&self) -> usize {
        self.skipped.iter().map(|(_, n)| n).sum()
    }
}

impl fmt::Display for ImportReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}: {} rows read, {} kept, {} skipped", self.source, self.rows_read, self.rows_kept, self.skipped_rows())?;
        for (why, n) in &self.skipped {
            writeln!(f, "  skipped {n}: {why}")?;
        }
        for n in &self.notes {
            writeln!(f, "  note: {n}")?;
        }
        Ok(())
    }
}

/// A field parsed as a finite number, or an error naming file, line and column.
pub(crate) fn number(path: &std::path::Path, line: u64, column: &str, text: &str) -> Result<f64, crate::IoError> {
    let t = text.trim();
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(crate::IoError::NonFinite { path: path.to_path_buf(), line, column: column.to_string(), value: t.to_string() }),
        Err(_) => Err(crate::IoError::Parse {
            path: path.to_path_buf(),
            line,
            column: Some(column.to_string()),
            field_index: None,
            value: t.to_string(),
            why: "is not a number".into(),
        }),
    }
}

/// The data records of a comma-separated text, each with its line number
/// (1-based, as an editor shows it), read by the `csv` crate: no header
/// row (the caller takes the first record as one where there is one),
/// fields trimmed, quoting as CSV defines it, and any number of fields per
/// record (flexible), so that the importer can name the count it expected.
/// Blank lines (empty, or only whitespace) are skipped.
pub(crate) fn records(path: &std::path::Path, text: &str) -> Result<Vec<(u64, csv::StringRecord)>, crate::IoError> {
    let mut reader = csv::ReaderBuilder::new().has_headers(false).flexible(true).trim(csv::Trim::All).from_reader(text.as_bytes());
    let mut out = Vec::new();
    for rec in reader.records() {
        let rec = rec.map_err(|e| crate::read::csv_error(path, &[], e))?;
        if rec.len() == 1 && rec[0].is_empty() {
            continue;
        }
        let line = rec.position().map_or(0, csv::Position::line);
        out.push((line, rec));
    }
    Ok(out)
}

pub(crate) fn read_text(path: &std::path::Path, needed_for: &str) -> Result<String, crate::IoError> {
    std::fs::read(path)
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => crate::IoError::MissingFile { path: path.to_path_buf(), needed_for: needed_for.into() },
            _ => crate::IoError::Io { path: path.to_path_buf(), source: e },
        })
        .and_then(|b| {
            String::from_utf8(b).map_err(|e| {
                let at = e.utf8_error().valid_up_to();
                let line = 1 + e.as_bytes()[..at].iter().filter(|&&c| c == b'\n').count() as u64;
                crate::IoError::Parse {
                    path: path.to_path_buf(),
                    line,
                    column: None,
                    field_index: None,
                    value: String::new(),
                    why: "is not UTF-8 text".into(),
                }
            })
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_skip_blank_lines_and_keep_editor_line_numbers() {
        let p = std::path::Path::new("t.csv");
        let got = records(p, "a, b ,c\n\n   \n1,2\r\n\t\n3\n").unwrap();
        let lines: Vec<(u64, Vec<&str>)> = got.iter().map(|(n, r)| (*n, r.iter().collect())).collect();
        assert_eq!(lines, [(1, vec!["a", "b", "c"]), (4, vec!["1", "2"]), (6, vec!["3"])]);
    }

    #[test]
    fn records_follow_csv_quoting_and_any_field_count() {
        let got = records(std::path::Path::new("t.csv"), "\"x,y\",2\n1\n").unwrap();
        assert_eq!(got[0].1.iter().collect::<Vec<_>>(), ["x,y", "2"]);
        assert_eq!(got[1].1.len(), 1);
        assert!(records(std::path::Path::new("t.csv"), "").unwrap().is_empty());
    }
}
