//! What a read skipped, reordered or ignored, so that nothing is dropped
//! silently.

use std::collections::BTreeMap;
use std::fmt;

/// A summary of everything a read accepted with a change: rows skipped
/// because their beacon is not in `beacons.csv`, rows sorted back into time
/// order, columns that were not used, and files left unread.
///
/// Files are named by their file name (`rssi.csv`). Entries exist only for
/// files where something happened (no `0` counts).
///
/// ```
/// use beaconloc_io::LoadReport;
/// let mut r = LoadReport::default();
/// assert!(r.is_clean());
/// r.unknown_beacon_rows.entry("rssi.csv".into()).or_default().insert("Z".into(), 12);
/// assert_eq!(r.to_string().lines().last().unwrap(), "rssi.csv: 12 rows for unknown beacon `Z` skipped");
/// ```
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LoadReport {
    /// Per file, per beacon id: rows skipped because the id is not in
    /// `beacons.csv`.
    pub unknown_beacon_rows: BTreeMap<String, BTreeMap<String, usize>>,
    /// Per file: rows whose time is earlier than some row above them. Such
    /// rows are accepted and the series is sorted stably by time.
    pub out_of_order_rows: BTreeMap<String, usize>,
    /// Per file: header columns that were not used (unknown to format
    /// version 1, so possibly a misspelt optional column).
    pub ignored_columns: BTreeMap<String, Vec<String>>,
    /// Files read, in the order they were read.
    pub files_read: Vec<String>,
    /// Optional files that were looked for by `read_scenario` and are absent.
    pub files_absent: Vec<String>,
    /// Files present under a name of the format but holding something else,
    /// left unread, with why (a UJI survey's `scans.csv` is not laser sweeps).
    pub files_not_read: BTreeMap<String, String>,
    /// Per `file:column`: time columns found in a unit other than seconds
    /// (nanoseconds since the epoch...), converted to seconds.
    pub time_units: BTreeMap<String, String>,
}

impl LoadReport {
    /// True when nothing was skipped, reordered or ignored.
    pub fn is_clean(&self) -> bool {
        self.unknown_beacon_rows.is_empty()
            && self.out_of_order_rows.is_empty()
            && self.ignored_columns.is_empty()
            && self.files_not_read.is_empty()
            && self.time_units.is_empty()
    }

    /// Total rows skipped for unknown beacons, over all files.
    pub fn skipped_rows(&self) -> usize {
        self.unknown_beacon_rows.values().flat_map(|m| m.values()).sum()
    }

    pub(crate) fn add_unknown_beacon(&mut self, file: &str, id: &str) {
        *self.unknown_beacon_rows.entry(file.to_string()).or_default().entry(id.to_string()).or_default() += 1;
    }

    pub(crate) fn add_out_of_order(&mut self, file: &str, rows: usize) {
        if rows > 0 {
            *self.out_of_order_rows.entry(file.to_string()).or_default() += rows;
        }
    }

    pub(crate) fn add_ignored_columns(&mut self, file: &str, columns: Vec<String>) {
        if !columns.is_empty() {
            self.ignored_columns.entry(file.to_string()).or_default().extend(columns);
        }
    }
}

fn rows(n: usize) -> &'static str {
    if n == 1 {
        "row"
    } else {
        "rows"
    }
}

impl fmt::Display for LoadReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.files_read.is_empty() {
            write!(f, "no file read")?;
        } else {
            write!(f, "read {}", self.files_read.join(", "))?;
        }
        if !self.files_absent.is_empty() {
            write!(f, "; absent: {}", self.files_absent.join(", "))?;
        }
        for (file, why) in &self.files_not_read {
            write!(f, "\n{file}: not read: {why}")?;
        }
        for (file, cols) in &self.ignored_columns {
            let list: Vec<String> = cols.iter().map(|c| format!("`{c}`")).collect();
            write!(f, "\n{file}: unknown column{} {} ignored", if cols.len() == 1 { "" } else { "s" }, list.join(", "))?;
        }
        for (file, unit) in &self.time_units {
            write!(f, "\n{file}: times in {unit}, converted to seconds")?;
        }
        for (file, n) in &self.out_of_order_rows {
            write!(f, "\n{file}: {n} {} out of time order, sorted by t", rows(*n))?;
        }
        for (file, per_id) in &self.unknown_beacon_rows {
            for (id, n) in per_id {
                write!(f, "\n{file}: {n} {} for unknown beacon `{id}` skipped", rows(*n))?;
            }
        }
        Ok(())
    }
}
