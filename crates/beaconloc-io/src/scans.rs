//! `scans.csv`: laser sweeps, one row per sweep (an addition to format
//! version 1; readers that do not know it ignore it).
//!
//! | column | meaning |
//! |---|---|
//! | `t` | time of the sweep, s |
//! | `angle_min` | angle of the first beam in the laser frame, rad |
//! | `angle_increment` | angle between beams, rad, `> 0` |
//! | `range_min`, `range_max` | valid range interval, m, `0 <= range_min < range_max` |
//! | `ranges` | one field: the ranges in m, separated by single spaces; `inf` is no return |
//! | `mount_x`, `mount_y`, `mount_theta` | optional: the laser's pose in the robot frame (m, m, rad); absent or empty is 0 |
//!
//! The number of beams is the number of ranges (the angle fields do not
//! fix it), and every sweep carries its own geometry, so sweeps of one
//! file may come from different lasers. Ranges follow REP 117 and
//! `sensor_msgs/LaserScan`: `inf` (no object detected), `-inf` (too close),
//! a finite value (inside or outside `[range_min, range_max]`; outside is
//! no return); `nan` (an erroneous reading) is read as `inf`, so a
//! scenario never holds a NaN from a file. Every other field must be a
//! finite number. Rows out of time order are sorted stably by `t` and
//! counted, as in `odom.csv`.
//!
//! Requires the column names above; unknown columns are ignored and listed
//! in the [`LoadReport`]. Errors name the file, the line and the column; a
//! bad range also gives its 0-based index in `ranges`.
//!
//! Reference: ROS `sensor_msgs/msg/LaserScan`; REP 117 ("Informational
//! Distance Measurements"); [`beaconloc::world::laser`].
//!
//! ```text
//! t,angle_min,angle_increment,range_min,range_max,ranges
//! 0.5,-1.5707963267948966,1.5707963267948966,0.02,4,1.25 inf 0.8
//! ```

use std::io::Read;
use std::path::Path;

use beaconloc::world::laser::{LaserScan, LaserSpec};
use beaconloc::Pose2;

use crate::read::{file_label, open_required, sort_by_time, Col, Row, Table};
use crate::write::{prepare, Prepared, RowWriter};
use crate::{IoError, LoadReport};

type Result<T> = std::result::Result<T, IoError>;

/// The file name inside a scenario folder.
pub const SCANS_FILE: &str = "scans.csv";

/// A laser localizer's estimates inside a scenario folder (nav2 AMCL's
/// `amcl_pose`, as `beaconloc convert` writes them from a bag), in the
/// poses.csv format with method `amcl`.
pub const AMCL_POSES_FILE: &str = "amcl_poses.csv";

/// The laser localizer's estimates of a scenario folder
/// (`dir/amcl_poses.csv`, read with [`crate::read_poses`], in file order),
/// or `None` when the folder has none.
///
/// Requires nothing; a file that is present but invalid is an error naming
/// file, line and column, never a silent `None`.
///
/// Reference: dataset-format.md, "Estimates written by a localizer"; nav2_amcl (`amcl_pose`).
pub fn read_scenario_amcl_poses(dir: &Path) -> Result<Option<Vec<beaconloc::PoseEstimate>>> {
    let path = dir.join(AMCL_POSES_FILE);
    match std::fs::metadata(&path) {
        Ok(_) => crate::read_poses(&path).map(Some),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(IoError::Io { path, source: e }),
    }
}

/// Laser sweeps of `scans.csv` (see the module documentation), sorted by time.
///
/// Requires columns `t,angle_min,angle_increment,range_min,range_max,ranges`
/// and optional `mount_x,mount_y,mount_theta`. Rows out of time order are
/// sorted stably by `t` and counted in `report.out_of_order_rows`.
///
/// Reference: ROS `sensor_msgs/msg/LaserScan`, REP 117.
///
/// ```no_run
/// let mut report = beaconloc_io::LoadReport::default();
/// let scans = beaconloc_io::read_scans("scenarios/s1/scans.csv".as_ref(), &mut report)?;
/// eprintln!("{} sweeps, {report}", scans.len());
/// # Ok::<(), beaconloc_io::IoError>(())
/// ```
pub fn read_scans(path: &Path, report: &mut LoadReport) -> Result<Vec<LaserScan>> {
    let input = open_required(path, "laser sweeps")?;
    let mut tab = Table::new(path, input)?;
    scans_from_table(&mut tab, report)
}

/// For [`crate::read_scenario`]: like [`read_scans`], except that the
/// survey table the UJI importer writes under the same name
/// ([`crate::import::uji`], columns `scan,...,split`, no `ranges`) is not
/// laser data: it is left unread and noted in `report.files_not_read`.
pub(crate) fn scenario_scans(path: &Path, input: impl Read, report: &mut LoadReport) -> Result<Vec<LaserScan>> {
    let mut tab = Table::new(path, input)?;
    if !tab.has_column("ranges") && tab.has_column("scan") && tab.has_column("split") {
        report.files_not_read.insert(
            file_label(path),
            "a fingerprint survey's scan table (UJI import), not laser sweeps (no `ranges` column)".into(),
        );
        return Ok(Vec::new());
    }
    scans_from_table(&mut tab, report)
}

fn scans_from_table<R: Read>(tab: &mut Table<R>, report: &mut LoadReport) -> Result<Vec<LaserScan>> {
    let label = file_label(tab.path());
    let t = tab.required("t")?;
    let angle_min = tab.required("angle_min")?;
    let angle_increment = tab.required("angle_increment")?;
    let range_min = tab.required("range_min")?;
    let range_max = tab.required("range_max")?;
    let ranges = tab.required("ranges")?;
    let mount = [tab.optional("mount_x"), tab.optional("mount_y"), tab.optional("mount_theta")];
    tab.report_unused(report);
    let cols = SpecCols { angle_min, angle_increment, range_min, range_max, ranges, mount };
    let mut out = Vec::new();
    let mut times = crate::time::Times::default();
    while let Some(row) = tab.next_row()? {
        let scan = scan_of(&row, t, &cols)?;
        times.push(row.line, scan.t_s);
        out.push(scan);
    }
    crate::read::settle_times(tab.path(), t, &times, &mut out, |s| &mut s.t_s, report)?;
    report.add_out_of_order(&label, sort_by_time(&mut out, |s| s.t_s));
    report.files_read.push(label);
    Ok(out)
}

struct SpecCols {
    angle_min: Col,
    angle_increment: Col,
    range_min: Col,
    range_max: Col,
    ranges: Col,
    mount: [Option<Col>; 3],
}

fn scan_of(row: &Row<'_>, t: Col, c: &SpecCols) -> Result<LaserScan> {
    let t_s = row.number(t)?;
    let angle_min_rad = row.number(c.angle_min)?;
    let angle_increment_rad = row.number(c.angle_increment)?;
    let range_min_m = row.number(c.range_min)?;
    let range_max_m = row.number(c.range_max)?;
    let mount = Pose2::new(
        row.optional_number(c.mount[0])?.unwrap_or(0.0),
        row.optional_number(c.mount[1])?.unwrap_or(0.0),
        row.optional_number(c.mount[2])?.unwrap_or(0.0),
    );
    let ranges_m = parse_ranges(row, c.ranges)?;
    let spec = LaserSpec { angle_min_rad, angle_increment_rad, n_beams: ranges_m.len(), range_min_m, range_max_m, mount };
    LaserScan::new(t_s, spec, ranges_m).map_err(|e| {
        let (col, why) = match &e {
            beaconloc::Error::InvalidParameter { name, why, .. } => {
                let col = match *name {
                    "angle_increment_rad" => c.angle_increment,
                    "range_min_m" => c.range_min,
                    "range_max_m" => c.range_max,
                    _ => c.ranges,
                };
                (col, (*why).to_string())
            }
            other => (c.ranges, other.to_string()),
        };
        row.error(col, row.text(col), why)
    })
}

/// The space-separated ranges of one row.
fn parse_ranges(row: &Row<'_>, c: Col) -> Result<Vec<f64>> {
    let text = row.text(c);
    if text.is_empty() {
        return Err(row.error(c, text, "is empty: a sweep needs at least one range"));
    }
    let mut out = Vec::with_capacity(text.len() / 4 + 1);
    for (i, token) in text.split(' ').enumerate() {
        let why = if token.is_empty() {
            "has an empty range (ranges are separated by single spaces)"
        } else {
            match token.parse::<f64>() {
                // REP 117's "erroneous reading": no return, as `inf`, so
                // that equality and sorting never meet a NaN.
                Ok(r) if r.is_nan() => {
                    out.push(f64::INFINITY);
                    continue;
                }
                Ok(r) => {
                    out.push(r);
                    continue;
                }
                Err(_) => "is not a number",
            }
        };
        return Err(row.error(c, token, format!("{why}: range {i} (0-based) of `ranges`")));
    }
    Ok(out)
}

/// A range as `scans.csv` writes it: shortest round-trip decimal, `inf`
/// for no return (and NaN), `-inf` for too close.
fn format_range(r: f64) -> String {
    if r.is_nan() || r == f64::INFINITY {
        "inf".to_string()
    } else if r == f64::NEG_INFINITY {
        "-inf".to_string()
    } else {
        crate::format_f64(r)
    }
}

/// `scans.csv` of `scans`, prepared under its temporary name (for
/// [`crate::write_scenario`], which renames every file at the end).
///
/// Requires what [`read_scans`] accepts: a valid spec ([`LaserSpec::validate`]),
/// finite times and one range per beam. The mount columns are written only
/// when some sweep has a non-zero mount.
pub(crate) fn prepare_scans(path: &Path, scans: &[LaserScan]) -> Result<Prepared> {
    let has_mount = scans.iter().any(|s| s.spec.mount != Pose2::new(0.0, 0.0, 0.0));
    let mut header = vec!["t", "angle_min", "angle_increment", "range_min", "range_max", "ranges"];
    if has_mount {
        header.extend(["mount_x", "mount_y", "mount_theta"]);
    }
    prepare(path, &header, |w| {
        for s in scans {
            w.row(&scan_row(w, s, has_mount)?)?;
        }
        Ok(())
    })
}

fn scan_row(w: &RowWriter, s: &LaserScan, has_mount: bool) -> Result<Vec<String>> {
    let t = w.num("t", s.t_s)?;
    if let Err(e) = s.spec.validate() {
        let column = match e {
            beaconloc::Error::InvalidParameter { name: "angle_increment_rad", .. }
            | beaconloc::Error::NonFinite("angle_increment_rad") => "angle_increment",
            beaconloc::Error::NonFinite("angle_min_rad") => "angle_min",
            beaconloc::Error::InvalidParameter { name: "range_min_m", .. } | beaconloc::Error::NonFinite("range_min_m") => {
                "range_min"
            }
            beaconloc::Error::InvalidParameter { name: "range_max_m", .. } | beaconloc::Error::NonFinite("range_max_m") => {
                "range_max"
            }
            beaconloc::Error::NonFinite(m) if m.starts_with("mount") => "mount_x",
            _ => "ranges",
        };
        return Err(w.refuse(column, format!("an invalid laser spec: {e}")));
    }
    if s.ranges_m.len() != s.spec.n_beams {
        return Err(w.refuse(
            "ranges",
            format!("{} ranges for a spec of {} beams: the file's beam count is the number of ranges", s.ranges_m.len(), s.spec.n_beams),
        ));
    }
    let mut row = vec![
        t,
        w.num("angle_min", s.spec.angle_min_rad)?,
        w.num("angle_increment", s.spec.angle_increment_rad)?,
        w.num("range_min", s.spec.range_min_m)?,
        w.num("range_max", s.spec.range_max_m)?,
        s.ranges_m.iter().map(|&r| format_range(r)).collect::<Vec<_>>().join(" "),
    ];
    if has_mount {
        let m = s.spec.mount;
        row.extend([w.num("mount_x", m.x)?, w.num("mount_y", m.y)?, w.num("mount_theta", m.theta)?]);
    }
    Ok(row)
}

/// Writes `scans.csv` (see the module documentation). Atomic: written to
/// `path.tmp`, then renamed.
///
/// Requires what [`read_scans`] accepts (valid specs, finite times, one
/// range per beam); NaN ranges are written as `inf`.
pub fn write_scans(path: &Path, scans: &[LaserScan]) -> Result<()> {
    prepare_scans(path, scans)?.commit()
}
