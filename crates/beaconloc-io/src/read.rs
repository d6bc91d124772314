//! Readers: one per file of the format, plus [`read_scenario`] for a whole
//! folder.

use std::cmp::Ordering;
use std::collections::HashMap;
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use beaconloc::{
    Beacon, BeaconId, CalibrationSample, Cov2, FingerprintRow, OdomSample, PathLossModel, Point2, PoseEstimate,
    Pose2, RssiSample, Scenario, TruthSample,
};
use csv::{ReaderBuilder, StringRecord, Trim};

use crate::{IoError, LoadReport};

type Result<T> = std::result::Result<T, IoError>;

/// File names of format version 1.
pub(crate) const BEACONS: &str = "beacons.csv";
pub(crate) const RSSI: &str = "rssi.csv";
pub(crate) const ODOM: &str = "odom.csv";
pub(crate) const TRUTH: &str = "truth.csv";
pub(crate) const CALIBRATION: &str = "calibration.csv";
pub(crate) const FINGERPRINTS: &str = "fingerprints.csv";

/// The name a report files things under: the file name, or the whole path
/// when it has none.
pub(crate) fn file_label(path: &Path) -> String {
    path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}

fn io_error(path: &Path, source: std::io::Error) -> IoError {
    IoError::Io { path: path.to_path_buf(), source }
}

/// Memory a scenario CSV takes per byte of its text, at most (a row of
/// rssi.csv is about 16 bytes of text and 24 of sample, before sorting).
const CSV_MEMORY_FACTOR: u64 = 3;

pub(crate) fn open_required(path: &Path, needed_for: &str) -> Result<File> {
    crate::memory::check_fits(path, CSV_MEMORY_FACTOR, needed_for)?;
    match File::open(path) {
        Ok(f) => Ok(f),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            Err(IoError::MissingFile { path: path.to_path_buf(), needed_for: needed_for.to_string() })
        }
        Err(e) => Err(io_error(path, e)),
    }
}

fn open_optional(path: &Path) -> Result<Option<File>> {
    crate::memory::check_fits(path, CSV_MEMORY_FACTOR, "the rows")?;
    match File::open(path) {
        Ok(f) => Ok(Some(f)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(io_error(path, e)),
    }
}

/// A column found in the header.
#[derive(Clone, Copy)]
pub(crate) struct Col {
    pub(crate) name: &'static str,
    pub(crate) idx: usize,
}

/// A CSV file being read: header map, and which columns were used so the
/// rest can be reported as ignored.
pub(crate) struct Table<R: Read> {
    path: PathBuf,
    reader: csv::Reader<R>,
    names: Vec<String>,
    used: Vec<bool>,
    record: StringRecord,
}

impl<R: Read> Table<R> {
    pub(crate) fn new(path: &Path, input: R) -> Result<Self> {
        let mut reader = ReaderBuilder::new().trim(Trim::All).flexible(false).from_reader(input);
        let header = reader.headers().map_err(|e| csv_error(path, &[], e))?.clone();
        let mut names: Vec<String> = header.iter().map(str::to_string).collect();
        // Spreadsheet programs on Windows start UTF-8 files with a byte order
        // mark; it is not whitespace, so trimming leaves it on the first name.
        if let Some(first) = names.first_mut() {
            if let Some(rest) = first.strip_prefix('\u{feff}') {
                *first = rest.trim().to_string();
            }
        }
        if names.iter().all(String::is_empty) {
            return Err(IoError::Empty { path: path.to_path_buf() });
        }
        for (i, n) in names.iter().enumerate() {
            if !n.is_empty() && names[..i].contains(n) {
                return Err(IoError::DuplicateColumn { path: path.to_path_buf(), column: n.clone() });
            }
        }
        let used = vec![false; names.len()];
        Ok(Table { path: path.to_path_buf(), reader, names, used, record: StringRecord::new() })
    }

    /// The file being read.
    pub(crate) fn path(&self) -> &Path {
        &self.path
    }

    /// Whether the header has `name`, without marking it used.
    pub(crate) fn has_column(&self, name: &str) -> bool {
        self.names.iter().any(|n| n == name)
    }

    pub(crate) fn optional(&mut self, name: &'static str) -> Option<Col> {
        let idx = self.names.iter().position(|n| n == name)?;
        self.used[idx] = true;
        Some(Col { name, idx })
    }

    pub(crate) fn required(&mut self, name: &'static str) -> Result<Col> {
        self.optional(name).ok_or_else(|| IoError::MissingColumn {
            path: self.path.clone(),
            column: name.to_string(),
            found: self.names.join(","),
        })
    }

    /// Records the columns no reader asked for in `report`.
    pub(crate) fn report_unused(&self, report: &mut LoadReport) {
        let unused: Vec<String> = self
            .names
            .iter()
            .zip(&self.used)
            .filter(|(n, used)| !**used && !n.is_empty())
            .map(|(n, _)| n.clone())
            .collect();
        report.add_ignored_columns(&file_label(&self.path), unused);
    }

    /// The next data row, or `None` at the end of the file.
    pub(crate) fn next_row(&mut self) -> Result<Option<Row<'_>>> {
        match self.reader.read_record(&mut self.record) {
            Ok(false) => Ok(None),
            Ok(true) => {
                let line = self.record.position().map_or(0, csv::Position::line);
                Ok(Some(Row { path: &self.path, line, rec: &self.record }))
            }
            Err(e) => Err(csv_error(&self.path, &self.names, e)),
        }
    }
}

pub(crate) fn csv_error(path: &Path, names: &[String], e: csv::Error) -> IoError {
    let line = e.position().map_or(0, csv::Position::line);
    match e.into_kind() {
        csv::ErrorKind::Io(source) => io_error(path, source),
        csv::ErrorKind::Utf8 { pos, err } => IoError::Parse {
            path: path.to_path_buf(),
            line: pos.map_or(line, |p| p.line()),
            column: names.get(err.field()).filter(|n| !n.is_empty()).cloned(),
            field_index: Some(err.field()),
            value: String::new(),
            why: format!("is not valid UTF-8 (after {} valid bytes)", err.valid_up_to()),
        },
        csv::ErrorKind::UnequalLengths { pos, expected_len, len } => IoError::FieldCount {
            path: path.to_path_buf(),
            line: pos.map_or(line, |p| p.line()),
            expected: usize::try_from(expected_len).unwrap_or(usize::MAX),
            found: usize::try_from(len).unwrap_or(usize::MAX),
        },
        other => IoError::Parse {
            path: path.to_path_buf(),
            line,
            column: None,
            field_index: None,
            value: String::new(),
            why: format!("is not valid CSV ({other:?})"),
        },
    }
}

/// One data row with its line number, for errors that name both.
pub(crate) struct Row<'a> {
    pub(crate) path: &'a Path,
    pub(crate) line: u64,
    rec: &'a StringRecord,
}

impl Row<'_> {
    pub(crate) fn text(&self, c: Col) -> &str {
        self.rec.get(c.idx).unwrap_or("")
    }

    pub(crate) fn error(&self, c: Col, value: &str, why: impl Into<String>) -> IoError {
        IoError::Parse {
            path: self.path.to_path_buf(),
            line: self.line,
            column: Some(c.name.to_string()),
            field_index: Some(c.idx),
            value: value.to_string(),
            why: why.into(),
        }
    }

    fn parse_number(&self, c: Col, v: &str) -> Result<f64> {
        match v.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(_) => Err(IoError::NonFinite {
                path: self.path.to_path_buf(),
                line: self.line,
                column: c.name.to_string(),
                value: v.to_string(),
            }),
            Err(_) => Err(self.error(c, v, "is not a number")),
        }
    }

    /// A required finite number.
    pub(crate) fn number(&self, c: Col) -> Result<f64> {
        let v = self.text(c);
        if v.is_empty() {
            return Err(self.error(c, v, "is empty, a number is required"));
        }
        self.parse_number(c, v)
    }

    /// A required coordinate, m: finite and within
    /// [`beaconloc::MAX_COORD_M`] of the origin (a building, not a planet:
    /// beyond it distances squared overflow and every pose becomes NaN).
    pub(crate) fn coordinate(&self, c: Col) -> Result<f64> {
        let v = self.number(c)?;
        if v.abs() > beaconloc::MAX_COORD_M {
            return Err(self.error(c, self.text(c), format!("is beyond {} m, the largest coordinate beaconloc accepts", beaconloc::MAX_COORD_M)));
        }
        Ok(v)
    }

    /// A required RSSI, dBm, within [`beaconloc::RSSI_RANGE_DBM`] (what
    /// a BLE controller can report).
    pub(crate) fn rssi(&self, c: Col) -> Result<f64> {
        let v = self.number(c)?;
        let (lo, hi) = beaconloc::RSSI_RANGE_DBM;
        if !(lo..=hi).contains(&v) {
            return Err(self.error(c, self.text(c), format!("is outside [{lo}, {hi}] dBm, the RSSI a BLE receiver can report")));
        }
        Ok(v)
    }

    /// A finite number in an optional column; an empty field or an absent
    /// column is `None`.
    pub(crate) fn optional_number(&self, c: Option<Col>) -> Result<Option<f64>> {
        match c {
            None => Ok(None),
            Some(c) => {
                let v = self.text(c);
                if v.is_empty() {
                    Ok(None)
                } else {
                    self.parse_number(c, v).map(Some)
                }
            }
        }
    }

    fn non_empty(&self, c: Col, what: &str) -> Result<&str> {
        let v = self.text(c);
        if v.is_empty() {
            Err(self.error(c, v, format!("is empty, {what} is required")))
        } else {
            Ok(v)
        }
    }
}

/// Settles the time column `col` of `path` collected in `times` (one per
/// row of `out`, in order): its unit recognized, refused rows named by
/// line ([`crate::time`]), and a column not in seconds converted, noted in
/// `report.time_units`.
pub(crate) fn settle_times<T>(
    path: &Path,
    col: Col,
    times: &crate::time::Times,
    out: &mut [T],
    t: impl Fn(&mut T) -> &mut f64,
    report: &mut LoadReport,
) -> Result<()> {
    let unit = times.settle(path, col)?;
    if unit != crate::time::TimeUnit::Seconds {
        let k = unit.per_second();
        for r in out.iter_mut() {
            *t(r) /= k;
        }
        report.time_units.insert(format!("{}:{}", file_label(path), col.name), unit.name().to_string());
    }
    Ok(())
}

/// Stable sort by time; returns how many rows were out of order, i.e.
/// earlier than some row above them.
pub(crate) fn sort_by_time<T>(rows: &mut [T], t: impl Fn(&T) -> f64) -> usize {
    let mut latest = f64::NEG_INFINITY;
    let mut out_of_order = 0;
    for r in rows.iter() {
        let tr = t(r);
        if tr < latest {
            out_of_order += 1;
        } else {
            latest = tr;
        }
    }
    if out_of_order > 0 {
        // Every time was checked finite, so `partial_cmp` is total here;
        // unlike `total_cmp` it keeps -0 and +0 as equal, hence in file order.
        rows.sort_by(|a, b| t(a).partial_cmp(&t(b)).unwrap_or(Ordering::Equal));
    }
    out_of_order
}

/// Looks beacon ids up in `beacons.csv` order.
struct BeaconIndex<'a>(HashMap<&'a str, usize>);

impl<'a> BeaconIndex<'a> {
    fn new(beacons: &'a [Beacon]) -> Self {
        BeaconIndex(beacons.iter().enumerate().map(|(i, b)| (b.id.0.as_str(), i)).collect())
    }
    fn get(&self, id: &str) -> Option<usize> {
        self.0.get(id).copied()
    }
}

/// The beacons of `beacons.csv`.
///
/// The largest path-loss exponent beacons.csv may give.
pub const MAX_PATH_LOSS_EXPONENT: f64 = 10.0;

/// Requires columns `id,x,y`; optional `z,rssi_at_1m,path_loss_exponent`
/// (`rssi_at_1m` within [`beaconloc::RSSI_RANGE_DBM`], the exponent in
/// (0, [`MAX_PATH_LOSS_EXPONENT`]]).
/// `dir_or_file` is either the scenario folder (then `beacons.csv` in it is
/// read) or the file itself. At least one beacon, unique non-empty ids; the
/// model is `Some` when both model fields are given, `None` when both are
/// empty, and an error when only one is. Unknown columns are ignored.
///
/// Reference: dataset-format.md, `beacons.csv`.
pub fn read_beacons(dir_or_file: &Path) -> Result<Vec<Beacon>> {
    let path = if dir_or_file.is_dir() { dir_or_file.join(BEACONS) } else { dir_or_file.to_path_buf() };
    read_beacons_into(&path, &mut LoadReport::default())
}

fn read_beacons_into(path: &Path, report: &mut LoadReport) -> Result<Vec<Beacon>> {
    let file = open_required(path, "beacon ids and positions; every scenario must have it")?;
    beacons_from(path, file, report)
}

fn beacons_from(path: &Path, input: impl Read, report: &mut LoadReport) -> Result<Vec<Beacon>> {
    let mut t = Table::new(path, input)?;
    let id = t.required("id")?;
    let x = t.required("x")?;
    let y = t.required("y")?;
    let z = t.optional("z");
    let a = t.optional("rssi_at_1m");
    let n = t.optional("path_loss_exponent");
    t.report_unused(report);
    let mut first_line: HashMap<String, u64> = HashMap::new();
    let mut beacons = Vec::new();
    while let Some(row) = t.next_row()? {
        let id_text = row.non_empty(id, "a beacon id")?;
        if let Some(&first) = first_line.get(id_text) {
            return Err(IoError::DuplicateBeacon {
                path: path.to_path_buf(),
                line: row.line,
                id: id_text.to_string(),
                first_line: first,
            });
        }
        let position = Point2::new(row.coordinate(x)?, row.coordinate(y)?);
        let z_m = row.optional_number(z)?;
        if let (Some(c), Some(v)) = (z, z_m) {
            if v.abs() > beaconloc::MAX_COORD_M {
                return Err(row.error(c, row.text(c), format!("is beyond {} m, the largest coordinate beaconloc accepts", beaconloc::MAX_COORD_M)));
            }
        }
        let (rssi_1m, exponent) = (row.optional_number(a)?, row.optional_number(n)?);
        let (lo, hi) = beaconloc::RSSI_RANGE_DBM;
        if let (Some(c), Some(v)) = (a, rssi_1m) {
            if !(lo..=hi).contains(&v) {
                return Err(row.error(c, row.text(c), format!("is outside [{lo}, {hi}] dBm, what a BLE receiver can report")));
            }
        }
        if let (Some(c), Some(v)) = (n, exponent) {
            if v > MAX_PATH_LOSS_EXPONENT {
                return Err(row.error(c, row.text(c), format!("is above {MAX_PATH_LOSS_EXPONENT}: no building attenuates that fast (free space is 2, dense indoor about 4-6)")));
            }
        }
        let model = match (rssi_1m, exponent) {
            (None, None) => None,
            (Some(rssi_at_1m), Some(exponent)) => Some(PathLossModel::new(rssi_at_1m, exponent).map_err(|e| {
                let col = match &e {
                    beaconloc::Error::InvalidParameter { name, .. } if *name == "rssi_at_1m" => a,
                    _ => n,
                };
                let col = col.unwrap_or(Col { name: "path_loss_exponent", idx: 0 });
                let why = match e {
                    beaconloc::Error::InvalidParameter { why, .. } => why.to_string(),
                    other => other.to_string(),
                };
                row.error(col, row.text(col), why)
            })?),
            (Some(_), None) => return Err(half_model(&row, n, "path_loss_exponent", "rssi_at_1m")),
            (None, Some(_)) => return Err(half_model(&row, a, "rssi_at_1m", "path_loss_exponent")),
        };
        first_line.insert(id_text.to_string(), row.line);
        beacons.push(Beacon { id: BeaconId(id_text.to_string()), position, z_m, model });
    }
    if beacons.is_empty() {
        return Err(IoError::Empty { path: path.to_path_buf() });
    }
    report.files_read.push(file_label(path));
    Ok(beacons)
}

fn half_model(row: &Row<'_>, missing: Option<Col>, missing_name: &'static str, given: &str) -> IoError {
    let why = format!("is empty or absent but `{given}` is given: give both model columns or neither");
    match missing {
        Some(c) => row.error(c, "", why),
        None => IoError::Parse {
            path: row.path.to_path_buf(),
            line: row.line,
            column: Some(missing_name.to_string()),
            field_index: None,
            value: String::new(),
            why,
        },
    }
}

/// The received advertisements of `rssi.csv`, sorted by time.
///
/// Requires columns `t,beacon,rssi` and the scenario's `beacons`. Rows whose
/// beacon is not in `beacons` are skipped and counted in
/// `report.unknown_beacon_rows`; rows out of time order are sorted stably by
/// `t` and counted in `report.out_of_order_rows`.
///
/// Reference: dataset-format.md, `rssi.csv`.
pub fn read_rssi(path: &Path, beacons: &[Beacon], report: &mut LoadReport) -> Result<Vec<RssiSample>> {
    rssi_from(path, open_required(path, "RSSI samples")?, beacons, report)
}

fn rssi_from(path: &Path, input: impl Read, beacons: &[Beacon], report: &mut LoadReport) -> Result<Vec<RssiSample>> {
    let index = BeaconIndex::new(beacons);
    let label = file_label(path);
    let mut tab = Table::new(path, input)?;
    let t = tab.required("t")?;
    let beacon = tab.required("beacon")?;
    let rssi = tab.required("rssi")?;
    tab.report_unused(report);
    let mut out = Vec::new();
    let mut times = crate::time::Times::default();
    while let Some(row) = tab.next_row()? {
        let t_s = row.number(t)?;
        let id = row.non_empty(beacon, "a beacon id")?;
        let rssi_dbm = row.rssi(rssi)?;
        match index.get(id) {
            Some(beacon) => {
                times.push(row.line, t_s);
                out.push(RssiSample { t_s, beacon, rssi_dbm })
            }
            None => report.add_unknown_beacon(&label, id),
        }
    }
    settle_times(path, t, &times, &mut out, |s| &mut s.t_s, report)?;
    report.add_out_of_order(&label, sort_by_time(&mut out, |s| s.t_s));
    report.files_read.push(label);
    Ok(out)
}

/// The wheel odometry of `odom.csv`, sorted by time.
///
/// Requires columns `t,x,y,theta` (a cumulative pose in the odometry
/// frame; `theta` is kept as given, not wrapped). Rows out of time order are
/// sorted stably by `t` and counted in `report.out_of_order_rows`.
///
/// Reference: dataset-format.md, `odom.csv`.
pub fn read_odom(path: &Path, report: &mut LoadReport) -> Result<Vec<OdomSample>> {
    odom_from(path, open_required(path, "wheel odometry")?, report)
}

fn odom_from(path: &Path, input: impl Read, report: &mut LoadReport) -> Result<Vec<OdomSample>> {
    let label = file_label(path);
    let mut tab = Table::new(path, input)?;
    let t = tab.required("t")?;
    let x = tab.required("x")?;
    let y = tab.required("y")?;
    let theta = tab.required("theta")?;
    tab.report_unused(report);
    let mut out = Vec::new();
    let mut times = crate::time::Times::default();
    while let Some(row) = tab.next_row()? {
        let t_s = row.number(t)?;
        times.push(row.line, t_s);
        out.push(OdomSample { t_s, pose_in_odom: Pose2::new(row.coordinate(x)?, row.coordinate(y)?, row.number(theta)?) });
    }
    settle_times(path, t, &times, &mut out, |s| &mut s.t_s, report)?;
    report.add_out_of_order(&label, sort_by_time(&mut out, |s| s.t_s));
    report.files_read.push(label);
    Ok(out)
}

/// The ground truth of `truth.csv`, sorted by time.
///
/// Requires columns `t,x,y`; optional `theta` (empty field: `None`). Rows
/// out of time order are sorted stably by `t` and counted in
/// `report.out_of_order_rows`.
///
/// Reference: dataset-format.md, `truth.csv`.
pub fn read_truth(path: &Path, report: &mut LoadReport) -> Result<Vec<TruthSample>> {
    truth_from(path, open_required(path, "ground truth")?, report)
}

fn truth_from(path: &Path, input: impl Read, report: &mut LoadReport) -> Result<Vec<TruthSample>> {
    let label = file_label(path);
    let mut tab = Table::new(path, input)?;
    let t = tab.required("t")?;
    let x = tab.required("x")?;
    let y = tab.required("y")?;
    let theta = tab.optional("theta");
    tab.report_unused(report);
    let mut out = Vec::new();
    let mut times = crate::time::Times::default();
    while let Some(row) = tab.next_row()? {
        let t_s = row.number(t)?;
        times.push(row.line, t_s);
        out.push(TruthSample { t_s, x_m: row.coordinate(x)?, y_m: row.coordinate(y)?, theta_rad: row.optional_number(theta)? });
    }
    settle_times(path, t, &times, &mut out, |s| &mut s.t_s, report)?;
    report.add_out_of_order(&label, sort_by_time(&mut out, |s| s.t_s));
    report.files_read.push(label);
    Ok(out)
}

/// The calibration samples of `calibration.csv`, in file order.
///
/// Requires columns `beacon,distance,rssi`, a distance `> 0`, and the
/// scenario's `beacons`; rows for other beacons are skipped and counted in
/// `report.unknown_beacon_rows`.
///
/// Reference: dataset-format.md, `calibration.csv`.
pub fn read_calibration(path: &Path, beacons: &[Beacon], report: &mut LoadReport) -> Result<Vec<CalibrationSample>> {
    calibration_from(path, open_required(path, "path-loss calibration")?, beacons, report)
}

fn calibration_from(
    path: &Path,
    input: impl Read,
    beacons: &[Beacon],
    report: &mut LoadReport,
) -> Result<Vec<CalibrationSample>> {
    let index = BeaconIndex::new(beacons);
    let label = file_label(path);
    let mut tab = Table::new(path, input)?;
    let beacon = tab.required("beacon")?;
    let distance = tab.required("distance")?;
    let rssi = tab.required("rssi")?;
    tab.report_unused(report);
    let mut out = Vec::new();
    while let Some(row) = tab.next_row()? {
        let id = row.non_empty(beacon, "a beacon id")?;
        let distance_m = row.number(distance)?;
        if distance_m <= 0.0 {
            return Err(row.error(distance, row.text(distance), "must be > 0 (a distance in metres)"));
        }
        if distance_m > beaconloc::MAX_COORD_M {
            return Err(row.error(distance, row.text(distance), format!("is beyond {} m, the largest distance beaconloc accepts", beaconloc::MAX_COORD_M)));
        }
        let rssi_dbm = row.rssi(rssi)?;
        match index.get(id) {
            Some(beacon) => out.push(CalibrationSample { beacon, distance_m, rssi_dbm }),
            None => report.add_unknown_beacon(&label, id),
        }
    }
    report.files_read.push(label);
    Ok(out)
}

/// The survey rows of `fingerprints.csv`, in file order (not averaged:
/// averaging repeated rows is the fingerprinting algorithm's job).
///
/// Requires columns `x,y,beacon,rssi` and the scenario's `beacons`; rows for
/// other beacons are skipped and counted in `report.unknown_beacon_rows`.
///
/// Reference: dataset-format.md, `fingerprints.csv`.
pub fn read_fingerprints(path: &Path, beacons: &[Beacon], report: &mut LoadReport) -> Result<Vec<FingerprintRow>> {
    fingerprints_from(path, open_required(path, "fingerprinting (offline survey)")?, beacons, report)
}

fn fingerprints_from(
    path: &Path,
    input: impl Read,
    beacons: &[Beacon],
    report: &mut LoadReport,
) -> Result<Vec<FingerprintRow>> {
    let index = BeaconIndex::new(beacons);
    let label = file_label(path);
    let mut tab = Table::new(path, input)?;
    let x = tab.required("x")?;
    let y = tab.required("y")?;
    let beacon = tab.required("beacon")?;
    let rssi = tab.required("rssi")?;
    tab.report_unused(report);
    let mut out = Vec::new();
    while let Some(row) = tab.next_row()? {
        let x_m = row.coordinate(x)?;
        let y_m = row.coordinate(y)?;
        let id = row.non_empty(beacon, "a beacon id")?;
        let rssi_dbm = row.rssi(rssi)?;
        match index.get(id) {
            Some(beacon) => out.push(FingerprintRow { x_m, y_m, beacon, rssi_dbm }),
            None => report.add_unknown_beacon(&label, id),
        }
    }
    report.files_read.push(label);
    Ok(out)
}

/// A localizer's estimates from `poses.csv`, in file order (several methods
/// may be interleaved, so they are not sorted).
///
/// Requires columns `t,x,y,theta,method` (an empty `theta` is `None`, an
/// empty `method` is an error) and optional `var_x,var_y,cov_xy`: the
/// covariance is `Some` when all three are given, `None` when all three are
/// empty, and an error when only some are; variances must be `>= 0`.
///
/// Reference: dataset-format.md, "Estimates written by a localizer".
pub fn read_poses(path: &Path) -> Result<Vec<PoseEstimate>> {
    let input = open_required(path, "pose estimates")?;
    let mut tab = Table::new(path, input)?;
    let t = tab.required("t")?;
    let x = tab.required("x")?;
    let y = tab.required("y")?;
    let theta = tab.required("theta")?;
    let method = tab.required("method")?;
    let cov_cols = [tab.optional("var_x"), tab.optional("var_y"), tab.optional("cov_xy")];
    let mut out = Vec::new();
    while let Some(row) = tab.next_row()? {
        let t_s = row.number(t)?;
        // Within the bounds of every other file: 1e300 would overflow the
        // squared errors `evaluate` takes.
        let x_m = row.coordinate(x)?;
        let y_m = row.coordinate(y)?;
        let theta_rad = row.optional_number(Some(theta))?;
        let method = row.non_empty(method, "a method label")?.to_string();
        let values = [
            row.optional_number(cov_cols[0])?,
            row.optional_number(cov_cols[1])?,
            row.optional_number(cov_cols[2])?,
        ];
        let covariance = match values {
            [None, None, None] => None,
            [Some(xx), Some(yy), Some(xy)] => {
                for (v, c) in [(xx, cov_cols[0]), (yy, cov_cols[1])] {
                    if let (true, Some(c)) = (v < 0.0, c) {
                        return Err(row.error(c, row.text(c), "must be >= 0 (a variance)"));
                    }
                }
                Some(Cov2 { xx, yy, xy })
            }
            _ => {
                const NAMES: [&str; 3] = ["var_x", "var_y", "cov_xy"];
                let missing = (0..3).find(|&i| values[i].is_none()).unwrap_or(0);
                return Err(IoError::Parse {
                    path: path.to_path_buf(),
                    line: row.line,
                    column: Some(NAMES[missing].to_string()),
                    field_index: cov_cols[missing].map(|c| c.idx),
                    value: String::new(),
                    why: "is empty or absent while other covariance columns are given: \
                          give var_x, var_y and cov_xy together or none"
                        .to_string(),
                });
            }
        };
        out.push(PoseEstimate { t_s, x_m, y_m, theta_rad, method, covariance });
    }
    Ok(out)
}

/// A whole scenario folder.
///
/// Requires `dir/beacons.csv`; every other file of format version 1
/// (`rssi.csv`, `odom.csv`, `truth.csv`, `calibration.csv`,
/// `fingerprints.csv`, and the laser sweeps of `scans.csv`, see
/// [`read_scans`](crate::read_scans)) is optional and an absent one gives an
/// empty series (listed in `LoadReport::files_absent`, except `scans.csv`,
/// which is an addition to the format); a UJI survey's
/// `scans.csv` (no `ranges` column) is left unread and listed in
/// `LoadReport::files_not_read`. `map.yaml` ([`read_scenario_map`](crate::read_scenario_map))
/// and `scenario.yaml` are not read here. Skipped rows, reordered rows and ignored columns are in the
/// returned [`LoadReport`].
///
/// Reference: dataset-format.md.
///
/// ```no_run
/// let (scenario, report) = beaconloc_io::read_scenario("scenarios/s1".as_ref())?;
/// eprintln!("{report}");
/// # Ok::<(), beaconloc_io::IoError>(())
/// ```
pub fn read_scenario(dir: &Path) -> Result<(Scenario, LoadReport)> {
    let mut report = LoadReport::default();
    let beacons = read_beacons_into(&dir.join(BEACONS), &mut report)?;
    let mut optional = |name: &str| -> Result<Option<(PathBuf, File)>> {
        let path = dir.join(name);
        let file = open_optional(&path)?;
        if file.is_none() {
            report.files_absent.push(name.to_string());
        }
        Ok(file.map(|f| (path, f)))
    };
    let scans_path = dir.join(crate::scans::SCANS_FILE);
    let files = Inputs {
        rssi: optional(RSSI)?,
        odom: optional(ODOM)?,
        truth: optional(TRUTH)?,
        calibration: optional(CALIBRATION)?,
        fingerprints: optional(FINGERPRINTS)?,
        // An addition to format version 1 that few folders have: its
        // absence is not news, so it is not listed in `files_absent`.
        scans: open_optional(&scans_path)?.map(|f| (scans_path, f)),
    };
    assemble(dir, beacons, files, report)
}

/// The optional files of a scenario, each with the path its errors name.
struct Inputs<R> {
    rssi: Option<(PathBuf, R)>,
    odom: Option<(PathBuf, R)>,
    truth: Option<(PathBuf, R)>,
    calibration: Option<(PathBuf, R)>,
    fingerprints: Option<(PathBuf, R)>,
    scans: Option<(PathBuf, R)>,
}

/// Reads every given file of `files` against `beacons` and checks the
/// series share a clock: what [`read_scenario`] and
/// [`read_scenario_bytes`] share.
fn assemble<R: Read>(dir: &Path, beacons: Vec<Beacon>, files: Inputs<R>, mut report: LoadReport) -> Result<(Scenario, LoadReport)> {
    let r = &mut report;
    let rssi = files.rssi.map(|(p, f)| rssi_from(&p, f, &beacons, r)).transpose()?.unwrap_or_default();
    let odom = files.odom.map(|(p, f)| odom_from(&p, f, r)).transpose()?.unwrap_or_default();
    let truth = files.truth.map(|(p, f)| truth_from(&p, f, r)).transpose()?.unwrap_or_default();
    let calibration = files.calibration.map(|(p, f)| calibration_from(&p, f, &beacons, r)).transpose()?.unwrap_or_default();
    let fingerprints = files.fingerprints.map(|(p, f)| fingerprints_from(&p, f, &beacons, r)).transpose()?.unwrap_or_default();
    let scans = files.scans.map(|(p, f)| crate::scans::scenario_scans(&p, f, r)).transpose()?.unwrap_or_default();
    let spans = [
        (RSSI, span(rssi.iter().map(|s| s.t_s))),
        (ODOM, span(odom.iter().map(|s| s.t_s))),
        (TRUTH, span(truth.iter().map(|s| s.t_s))),
        (crate::scans::SCANS_FILE, span(scans.iter().map(|s| s.t_s))),
    ];
    check_one_clock(dir, &spans)?;
    Ok((Scenario { beacons, rssi, odom, truth, calibration, fingerprints, scans }, report))
}

/// [`read_scenario`] on files held in memory: `files` maps file names of
/// the format (`beacons.csv`, `rssi.csv`, ..., `scans.csv`) to their
/// bytes; errors name them under `memory/`. The same readers and checks
/// as for a folder (for tests and fuzzing).
pub fn read_scenario_bytes(files: &[(&str, &[u8])]) -> Result<(Scenario, LoadReport)> {
    let dir = Path::new("memory");
    let get = |n: &str| files.iter().find(|(name, _)| *name == n).map(|(_, b)| (dir.join(n), *b));
    let mut report = LoadReport::default();
    let (beacons_path, beacons_bytes) =
        get(BEACONS).ok_or_else(|| IoError::MissingFile { path: dir.join(BEACONS), needed_for: "beacon ids and positions".into() })?;
    let beacons = beacons_from(&beacons_path, beacons_bytes, &mut report)?;
    let inputs = Inputs {
        rssi: get(RSSI),
        odom: get(ODOM),
        truth: get(TRUTH),
        calibration: get(CALIBRATION),
        fingerprints: get(FINGERPRINTS),
        scans: get(crate::scans::SCANS_FILE),
    };
    assemble(dir, beacons, inputs, report)
}

/// First and last of `times` (`None`: empty).
fn span(times: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    times.fold(None, |acc, t| Some(acc.map_or((t, t), |(lo, hi): (f64, f64)| (lo.min(t), hi.max(t)))))
}

/// The time series of one scenario must share a clock: together they may
/// span at most [`crate::time::MAX_SPAN_S`] (one file in epoch seconds and
/// another from the run's start would make a localizer tick through 56
/// years).
fn check_one_clock(dir: &Path, spans: &[(&str, Option<(f64, f64)>)]) -> Result<()> {
    let given: Vec<(&str, (f64, f64))> = spans.iter().filter_map(|(n, s)| s.map(|s| (*n, s))).collect();
    let Some(first) = given.iter().min_by(|a, b| a.1 .0.total_cmp(&b.1 .0)) else { return Ok(()) };
    let Some(last) = given.iter().max_by(|a, b| a.1 .1.total_cmp(&b.1 .1)) else { return Ok(()) };
    if last.1 .1 - first.1 .0 > crate::time::MAX_SPAN_S {
        return Err(IoError::Inconsistent {
            path: dir.to_path_buf(),
            why: format!(
                "the files do not share a clock: {} starts at t = {} s and {} ends at t = {} s, more than a scenario may span ({:e} s); give every file's t on the same clock (all from the run's start, or all since the epoch)",
                first.0,
                first.1 .0,
                last.0,
                last.1 .1,
                crate::time::MAX_SPAN_S
            ),
        });
    }
    Ok(())
}
