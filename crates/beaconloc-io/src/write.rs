//! Writers. Each file is written to a temporary file beside it (see
//! [`crate::safe`]: never a user's file), synced, then renamed over
//! `NAME`, so a crash leaves either the old file or the new one, never half
//! of one; a target that is not a regular file is refused. Values the readers would reject are refused before anything is
//! renamed.

use std::collections::HashMap;
use std::fs::{self, File};
use std::path::{Path, PathBuf};

use beaconloc::{Beacon, PathLossModel, PoseEstimate, Scenario};

use crate::read::{BEACONS, CALIBRATION, FINGERPRINTS, ODOM, RSSI, TRUTH};
use crate::IoError;

type Result<T> = std::result::Result<T, IoError>;

/// `x` as the shortest text that parses back to exactly `x`: plain decimal
/// (`0.25`, `-59`) unless scientific notation is shorter (`1e-9`, `3e20`).
///
/// Requires nothing; a non-finite `x` gives `NaN`/`inf`, which the writers
/// refuse before calling this.
///
/// ```
/// use beaconloc_io::format_f64;
/// assert_eq!(format_f64(-59.0), "-59");
/// assert_eq!(format_f64(0.1), "0.1");
/// assert_eq!(format_f64(1e-12), "1e-12");
/// assert_eq!(format_f64(1e-12).parse::<f64>().unwrap(), 1e-12);
/// ```
pub fn format_f64(x: f64) -> String {
    let plain = format!("{x}");
    let sci = format!("{x:e}");
    if sci.len() < plain.len() {
        sci
    } else {
        plain
    }
}

/// Writes the rows of one file; knows the line each row lands on so that a
/// refused value is reported where it would have been.
pub(crate) struct RowWriter {
    writer: csv::Writer<File>,
    path: PathBuf,
    tmp: PathBuf,
    line: u64,
}

impl RowWriter {
    pub(crate) fn refuse(&self, column: &str, why: impl Into<String>) -> IoError {
        IoError::Unwritable { path: self.path.clone(), line: self.line + 1, column: column.to_string(), why: why.into() }
    }

    pub(crate) fn num(&self, column: &str, x: f64) -> Result<String> {
        if x.is_finite() {
            Ok(format_f64(x))
        } else {
            Err(self.refuse(column, format!("{x}: the format allows only finite numbers")))
        }
    }

    /// A coordinate: finite and within [`beaconloc::MAX_COORD_M`], the
    /// bound every reader applies.
    pub(crate) fn coord(&self, column: &str, x: f64) -> Result<String> {
        if x.abs() > beaconloc::MAX_COORD_M {
            return Err(self.refuse(column, format!("{x:e} m: beyond {} m, the largest coordinate the readers accept", beaconloc::MAX_COORD_M)));
        }
        self.num(column, x)
    }

    fn opt_num(&self, column: &str, x: Option<f64>) -> Result<String> {
        x.map_or_else(|| Ok(String::new()), |x| self.num(column, x))
    }

    /// Text that reads back unchanged: the reader trims fields, and an empty
    /// field is "no value".
    fn text<'a>(&self, column: &str, s: &'a str) -> Result<&'a str> {
        if s.is_empty() {
            Err(self.refuse(column, "an empty value"))
        } else if s.trim() != s {
            Err(self.refuse(column, format!("`{s}`: leading or trailing whitespace would be trimmed on reading")))
        } else {
            Ok(s)
        }
    }

    pub(crate) fn row<I, T>(&mut self, fields: I) -> Result<()>
    where
        I: IntoIterator<Item = T>,
        T: AsRef<[u8]>,
    {
        self.writer.write_record(fields).map_err(|e| csv_io(&self.tmp, e))?;
        self.line += 1;
        Ok(())
    }
}

fn csv_io(path: &Path, e: csv::Error) -> IoError {
    let source = match e.into_kind() {
        csv::ErrorKind::Io(source) => source,
        other => std::io::Error::other(format!("{other:?}")),
    };
    IoError::Io { path: path.to_path_buf(), source }
}

fn io_error(path: &Path, source: std::io::Error) -> IoError {
    IoError::Io { path: path.to_path_buf(), source }
}

/// A file fully written to its temporary name, waiting to be renamed.
#[must_use = "a prepared file is only visible once committed"]
pub(crate) struct Prepared {
    tmp: PathBuf,
    path: PathBuf,
}

impl Prepared {
    pub(crate) fn commit(self) -> Result<()> {
        let result = fs::rename(&self.tmp, &self.path).map_err(|e| io_error(&self.path, e));
        if result.is_err() {
            self.discard();
        }
        result
    }

    fn discard(&self) {
        // Best effort: the error being returned is the one that matters, and
        // a leftover `.tmp` is never read as data.
        let _ = fs::remove_file(&self.tmp);
    }
}

/// Writes `header`, then whatever `body` writes, to `path.tmp` and syncs it;
/// on any error removes the temporary file. `path` itself is untouched
/// until [`Prepared::commit`].
pub(crate) fn prepare(path: &Path, header: &[&str], body: impl FnOnce(&mut RowWriter) -> Result<()>) -> Result<Prepared> {
    let (tmp, file) = crate::safe::create_temp_beside(path)?;
    let mut w = RowWriter { writer: csv::Writer::from_writer(file), path: path.to_path_buf(), tmp: tmp.clone(), line: 0 };
    let prepared = Prepared { tmp: tmp.clone(), path: path.to_path_buf() };
    let result = w.row(header).and_then(|()| body(&mut w)).and_then(|()| {
        let file = w.writer.into_inner().map_err(|e| io_error(&tmp, e.into_error()))?;
        file.sync_all().map_err(|e| io_error(&tmp, e))
    });
    match result {
        Ok(()) => Ok(prepared),
        Err(e) => {
            prepared.discard();
            Err(e)
        }
    }
}

/// Writes `path` atomically: to `path.tmp`, synced, then renamed.
pub(crate) fn write_atomic(path: &Path, header: &[&str], body: impl FnOnce(&mut RowWriter) -> Result<()>) -> Result<()> {
    prepare(path, header, body)?.commit()
}

/// Writes the survey rows `rows` (beacons named by `beacons`' ids) as a
/// `fingerprints.csv` file at `path`, atomically.
pub fn write_fingerprints(path: &Path, beacons: &[Beacon], rows: &[beaconloc::FingerprintRow]) -> Result<()> {
    write_atomic(path, &["x", "y", "beacon", "rssi"], |w| {
        let ids = check_beacon_ids(w, beacons)?;
        for f in rows {
            let row = [w.coord("x", f.x_m)?, w.coord("y", f.y_m)?, beacon_id(w, &ids, f.beacon)?.to_string(), w.num("rssi", f.rssi_dbm)?];
            w.row(&row)?;
        }
        Ok(())
    })
}

/// Checks the ids are writable and unique; returns them by index.
fn check_beacon_ids<'a>(w: &RowWriter, beacons: &'a [Beacon]) -> Result<Vec<&'a str>> {
    let mut seen: HashMap<&str, usize> = HashMap::new();
    let mut ids = Vec::with_capacity(beacons.len());
    for (i, b) in beacons.iter().enumerate() {
        let id = b.id.0.as_str();
        let line = i as u64 + 2;
        let refuse = |why: String| IoError::Unwritable { path: w.path.clone(), line, column: "id".into(), why };
        if id.is_empty() {
            return Err(refuse("an empty beacon id".into()));
        }
        if id.trim() != id {
            return Err(refuse(format!("beacon id `{id}`: leading or trailing whitespace would be trimmed on reading")));
        }
        if let Some(first) = seen.insert(id, i) {
            return Err(refuse(format!("beacon id `{id}` twice (also on line {})", first + 2)));
        }
        ids.push(id);
    }
    Ok(ids)
}

/// Writes `beacons.csv`.
///
/// Requires at least one beacon, unique non-empty ids without surrounding
/// whitespace, finite coordinates and valid models (what
/// [`read_beacons`](crate::read_beacons) accepts). Columns `z` and
/// `rssi_at_1m,path_loss_exponent` are written only when some beacon has
/// them. Atomic: written to `path.tmp`, then renamed.
///
/// Reference: dataset-format.md, `beacons.csv`.
pub fn write_beacons(path: &Path, beacons: &[Beacon]) -> Result<()> {
    prepare_beacons(path, beacons)?.commit()
}

fn prepare_beacons(path: &Path, beacons: &[Beacon]) -> Result<Prepared> {
    let has_z = beacons.iter().any(|b| b.z_m.is_some());
    let has_model = beacons.iter().any(|b| b.model.is_some());
    let mut header = vec!["id", "x", "y"];
    if has_z {
        header.push("z");
    }
    if has_model {
        header.extend(["rssi_at_1m", "path_loss_exponent"]);
    }
    prepare(path, &header, |w| {
        if beacons.is_empty() {
            return Err(w.refuse("id", "a scenario without beacons: beacons.csv needs at least one"));
        }
        check_beacon_ids(w, beacons)?;
        for b in beacons {
            let mut row = vec![b.id.0.clone(), w.coord("x", b.position.x)?, w.coord("y", b.position.y)?];
            if has_z {
                row.push(w.opt_num("z", b.z_m)?);
            }
            if has_model {
                match b.model {
                    Some(m) => {
                        if let Err(e) = PathLossModel::new(m.rssi_at_1m_dbm, m.path_loss_exponent) {
                            return Err(w.refuse("path_loss_exponent", format!("an invalid model: {e}")));
                        }
                        // The bounds read_beacons applies.
                        let (lo, hi) = beaconloc::RSSI_RANGE_DBM;
                        if !(lo..=hi).contains(&m.rssi_at_1m_dbm) {
                            return Err(w.refuse("rssi_at_1m", format!("{} dBm: outside [{lo}, {hi}], what a BLE receiver can report", m.rssi_at_1m_dbm)));
                        }
                        if m.path_loss_exponent > crate::MAX_PATH_LOSS_EXPONENT {
                            return Err(w.refuse("path_loss_exponent", format!("{}: above {}", m.path_loss_exponent, crate::MAX_PATH_LOSS_EXPONENT)));
                        }
                        row.push(w.num("rssi_at_1m", m.rssi_at_1m_dbm)?);
                        row.push(w.num("path_loss_exponent", m.path_loss_exponent)?);
                    }
                    None => row.extend([String::new(), String::new()]),
                }
            }
            w.row(&row)?;
        }
        Ok(())
    })
}

fn beacon_id<'a>(w: &RowWriter, ids: &[&'a str], index: usize) -> Result<&'a str> {
    ids.get(index).copied().ok_or_else(|| {
        w.refuse("beacon", format!("beacon index {index}: the scenario has only {} beacons", ids.len()))
    })
}

/// Removes a file the scenario no longer has, so reading the folder back
/// gives what was written.
fn remove_stale(path: &Path) -> Result<()> {
    match fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(io_error(path, e)),
    }
}

/// Writes a whole scenario folder.
///
/// Creates `dir` (and its parents) when needed. `beacons.csv` is always
/// written; every other series is written only when non-empty, and when it
/// is empty a file of that name left in `dir` from before is removed, so
/// that [`read_scenario`](crate::read_scenario) gives back exactly `s`.
/// Requires what the readers accept (see [`write_beacons`]), beacon indices
/// in range and calibration distances `> 0`; series are written in the
/// order given, so a scenario sorted by time (as [`Scenario`] requires)
/// reads back unchanged. Each file is written atomically.
///
/// Reference: dataset-format.md.
pub fn write_scenario(dir: &Path, s: &Scenario) -> Result<()> {
    fs::create_dir_all(dir).map_err(|e| io_error(dir, e))?;
    let mut prepared = Vec::new();
    let mut stale = Vec::new();
    let result = prepare_all(dir, s, &mut prepared, &mut stale);
    if let Err(e) = result {
        for p in &prepared {
            p.discard();
        }
        return Err(e);
    }
    // Renames last, so that a refused value leaves the folder untouched.
    let mut pending = prepared.into_iter();
    while let Some(p) = pending.next() {
        if let Err(e) = p.commit() {
            pending.for_each(|rest| rest.discard());
            return Err(e);
        }
    }
    for path in stale {
        remove_stale(&path)?;
    }
    Ok(())
}

fn prepare_all(dir: &Path, s: &Scenario, prepared: &mut Vec<Prepared>, stale: &mut Vec<PathBuf>) -> Result<()> {
    prepared.push(prepare_beacons(&dir.join(BEACONS), &s.beacons)?);
    let ids: Vec<&str> = s.beacons.iter().map(|b| b.id.0.as_str()).collect();

    let path = dir.join(RSSI);
    if s.rssi.is_empty() {
        stale.push(path);
    } else {
        prepared.push(prepare(&path, &["t", "beacon", "rssi"], |w| {
            for r in &s.rssi {
                let row = [w.num("t", r.t_s)?, beacon_id(w, &ids, r.beacon)?.to_string(), w.num("rssi", r.rssi_dbm)?];
                w.row(&row)?;
            }
            Ok(())
        })?);
    }

    let path = dir.join(ODOM);
    if s.odom.is_empty() {
        stale.push(path);
    } else {
        prepared.push(prepare(&path, &["t", "x", "y", "theta"], |w| {
            for o in &s.odom {
                let p = o.pose_in_odom;
                let row = [w.num("t", o.t_s)?, w.coord("x", p.x)?, w.coord("y", p.y)?, w.num("theta", p.theta)?];
                w.row(&row)?;
            }
            Ok(())
        })?);
    }

    let path = dir.join(TRUTH);
    if s.truth.is_empty() {
        stale.push(path);
    } else {
        let has_theta = s.truth.iter().any(|r| r.theta_rad.is_some());
        let header: &[&str] = if has_theta { &["t", "x", "y", "theta"] } else { &["t", "x", "y"] };
        prepared.push(prepare(&path, header, |w| {
            for r in &s.truth {
                let mut row = vec![w.num("t", r.t_s)?, w.coord("x", r.x_m)?, w.coord("y", r.y_m)?];
                if has_theta {
                    row.push(w.opt_num("theta", r.theta_rad)?);
                }
                w.row(&row)?;
            }
            Ok(())
        })?);
    }

    let path = dir.join(CALIBRATION);
    if s.calibration.is_empty() {
        stale.push(path);
    } else {
        prepared.push(prepare(&path, &["beacon", "distance", "rssi"], |w| {
            for c in &s.calibration {
                let id = beacon_id(w, &ids, c.beacon)?;
                let distance = w.num("distance", c.distance_m)?;
                if c.distance_m <= 0.0 {
                    return Err(w.refuse("distance", format!("{distance}: a distance must be > 0")));
                }
                let row = [id.to_string(), distance, w.num("rssi", c.rssi_dbm)?];
                w.row(&row)?;
            }
            Ok(())
        })?);
    }

    let path = dir.join(FINGERPRINTS);
    if s.fingerprints.is_empty() {
        stale.push(path);
    } else {
        prepared.push(prepare(&path, &["x", "y", "beacon", "rssi"], |w| {
            for f in &s.fingerprints {
                let row = [
                    w.coord("x", f.x_m)?,
                    w.coord("y", f.y_m)?,
                    beacon_id(w, &ids, f.beacon)?.to_string(),
                    w.num("rssi", f.rssi_dbm)?,
                ];
                w.row(&row)?;
            }
            Ok(())
        })?);
    }

    let path = dir.join(crate::scans::SCANS_FILE);
    if s.scans.is_empty() {
        stale.push(path);
    } else {
        prepared.push(crate::scans::prepare_scans(&path, &s.scans)?);
    }
    Ok(())
}

/// Writes a localizer's estimates as `poses.csv`.
///
/// Requires finite numbers, a non-empty method label without surrounding
/// whitespace, and variances `>= 0` (what [`read_poses`](crate::read_poses)
/// accepts). Columns `var_x,var_y,cov_xy` are written only when some
/// estimate has a covariance. Atomic: written to `path.tmp`, then renamed.
///
/// Reference: dataset-format.md, "Estimates written by a localizer".
pub fn write_poses(path: &Path, poses: &[PoseEstimate]) -> Result<()> {
    let has_cov = poses.iter().any(|p| p.covariance.is_some());
    let mut header = vec!["t", "x", "y", "theta", "method"];
    if has_cov {
        header.extend(["var_x", "var_y", "cov_xy"]);
    }
    write_atomic(path, &header, |w| {
        for p in poses {
            let mut row = vec![
                w.num("t", p.t_s)?,
                w.coord("x", p.x_m)?,
                w.coord("y", p.y_m)?,
                w.opt_num("theta", p.theta_rad)?,
                w.text("method", &p.method)?.to_string(),
            ];
            if has_cov {
                match p.covariance {
                    Some(c) => {
                        for (name, v) in [("var_x", c.xx), ("var_y", c.yy)] {
                            let text = w.num(name, v)?;
                            if v < 0.0 {
                                return Err(w.refuse(name, format!("{text}: a variance must be >= 0")));
                            }
                            row.push(text);
                        }
                        row.push(w.num("cov_xy", c.xy)?);
                    }
                    None => row.extend([String::new(), String::new(), String::new()]),
                }
            }
            w.row(&row)?;
        }
        Ok(())
    })
}
