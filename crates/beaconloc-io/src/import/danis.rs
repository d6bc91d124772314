//! The Daniş et al. Position-Annotated BLE RSSI Dataset ("tetam",
//! Boğaziçi University): one moving BLE beacon heard by 12 fixed receivers
//! at known 3-D positions, with camera (ArUco marker) ground truth of about
//! 4 cm, and no odometry.
//!
//! By reciprocity the roles are swapped: the 12 receivers become the
//! scenario's beacons (`beacons.csv`, with their heights) and the moving
//! beacon becomes the robot (`truth.csv`). Each receiver is its own radio,
//! so each gets its own path-loss model (receivers differ by up to about
//! 20 dB at 1 m): per-device offsets are per-beacon `rssi_at_1m` here.
//!
//! Files read: `cnf/tetam.dev` (receiver MACs, positions and names),
//! `trk/<track>_all_sensors.mbd` (one line per packet:
//! `ts,sensorMAC,beaconMAC,RSSI,x,y,z,r11..r33`, x,y,z the beacon's true
//! position), `occ/tetam_<res>.occ` (occupancy grids, see
//! [`read_danis_occ`](crate::read_danis_occ)).
//!
//! Reference: F.S. Daniş, A.T. Naskali, A.T. Cemgil, C. Ersoy, "An Indoor
//! Localization Dataset and Data Collection Framework with High Precision
//! Position Annotation", Pervasive and Mobile Computing 81, 2022.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use beaconloc::{Beacon, RssiSample, Scenario, TruthSample};

use super::{number, read_text, records, ImportReport};
use crate::IoError;

type Result<T> = std::result::Result<T, IoError>;

/// Suffix of the merged track files.
const TRACK_SUFFIX: &str = "_all_sensors.mbd";

/// RSSI outside this range (dBm) is not a BLE reading: the files hold a few
/// positive values (29, 42 dBm), which no receiver can measure.
pub const RSSI_RANGE_DBM: (f64, f64) = (-127.0, 0.0);

/// A receiver of the dataset: its MAC (as in the track files), its name and
/// its position, as a [`Beacon`] (by reciprocity).
#[derive(Debug, Clone, PartialEq)]
pub struct Receiver {
    /// MAC address without separators, lower case (`b827eb4521b4`).
    pub mac: String,
    /// The beacon it becomes: id = the dataset's name (`sensor10`), position and height.
    pub beacon: Beacon,
}

/// Reads the receivers from `src/cnf/tetam.dev` (a line `Dongles:{...}`
/// holding a JSON object `mac: [[x, y, z], colour, name]`), in the file's
/// order.
pub fn read_receivers(src: &Path) -> Result<Vec<Receiver>> {
    let path = src.join("cnf").join("tetam.dev");
    let text = read_text(&path, "the receivers' positions")?;
    let bad = |line: u64, why: String| IoError::Parse { path: path.clone(), line, column: None, field_index: None, value: String::new(), why };
    let (n, json) = text
        .lines()
        .enumerate()
        .find_map(|(i, l)| l.trim().strip_prefix("Dongles:").map(|j| (i as u64 + 1, j.to_string())))
        .ok_or_else(|| bad(1, "has no `Dongles:{...}` line".into()))?;
    let entries: Ordered = serde_json::from_str(&json).map_err(|e| bad(n, format!("is not a JSON object: {e}")))?;
    let mut out = Vec::new();
    for (mac, v) in &entries.0 {
        let err = || bad(n, format!("receiver `{mac}`: expected [[x, y, z], colour, \"name\"]"));
        let arr = v.as_array().ok_or_else(err)?;
        let pos = arr.first().and_then(|p| p.as_array()).ok_or_else(err)?;
        let name = arr.get(2).and_then(|s| s.as_str()).ok_or_else(err)?;
        let xyz: Vec<f64> = pos.iter().filter_map(|c| c.as_f64()).filter(|c| c.is_finite()).collect();
        if xyz.len() != 3 || pos.len() != 3 {
            return Err(err());
        }
        let mut b = Beacon::new(name, xyz[0], xyz[1]);
        b.z_m = Some(xyz[2]);
        let mac = mac.to_ascii_lowercase();
        if out.iter().any(|r: &Receiver| r.mac == mac || r.beacon.id == b.id) {
            return Err(bad(n, format!("receiver `{mac}` ({name}) is listed twice")));
        }
        out.push(Receiver { mac, beacon: b });
    }
    if out.is_empty() {
        return Err(bad(n, "lists no receiver".into()));
    }
    Ok(out)
}

/// A JSON object's entries in file order (serde_json's map sorts its keys
/// unless a crate-wide feature is on).
struct Ordered(Vec<(String, serde_json::Value)>);

impl<'de> serde::Deserialize<'de> for Ordered {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Ordered;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON object")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut m: A) -> std::result::Result<Ordered, A::Error> {
                let mut v = Vec::new();
                while let Some(e) = m.next_entry::<String, serde_json::Value>()? {
                    v.push(e);
                }
                Ok(Ordered(v))
            }
        }
        d.deserialize_map(V)
    }
}

/// The track names in `src/trk/` (files `<track>_all_sensors.mbd`), sorted.
pub fn list_tracks(src: &Path) -> Result<Vec<String>> {
    let dir = src.join("trk");
    let rd = std::fs::read_dir(&dir).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => IoError::MissingFile { path: dir.clone(), needed_for: "the track recordings".into() },
        _ => IoError::Io { path: dir.clone(), source: e },
    })?;
    let mut names: Vec<String> = rd
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().to_str().and_then(|n| n.strip_suffix(TRACK_SUFFIX)).map(str::to_string))
        .collect();
    names.sort();
    Ok(names)
}

/// One imported track.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Track name (`straight_01`).
    pub name: String,
    /// The scenario: the 12 receivers as beacons, every packet as an RSSI
    /// sample of its receiver, the moving beacon's true position as truth.
    pub scenario: Scenario,
    /// The moving beacon's true height at each truth row, m (truth.csv's `z`).
    pub truth_z_m: Vec<f64>,
    /// What was read and skipped.
    pub report: ImportReport,
}

impl Track {
    /// Mean true height of the moving beacon, m: the receiver height to use
    /// for 3-D ranges (`--receiver-z`).
    pub fn mean_z_m(&self) -> Option<f64> {
        (!self.truth_z_m.is_empty()).then(|| self.truth_z_m.iter().sum::<f64>() / self.truth_z_m.len() as f64)
    }
}

/// Imports track `name` from `src/trk/<name>_all_sensors.mbd`.
///
/// Requires 16 comma-separated fields per line (read as CSV), all numbers
/// except the two MACs (an error names the file, line and column otherwise). Skipped
/// and counted: packets of an unknown receiver or of another beacon than
/// the dataset's one moving beacon (the most frequent MAC), RSSI outside
/// [`RSSI_RANGE_DBM`]. Rows out of time order are sorted (stable) and
/// counted. Truth gets one row per distinct packet time.
pub fn import_track(src: &Path, name: &str, receivers: &[Receiver]) -> Result<Track> {
    let path: PathBuf = src.join("trk").join(format!("{name}{TRACK_SUFFIX}"));
    let text = read_text(&path, "the track recording")?;
    let index: HashMap<&str, usize> = receivers.iter().enumerate().map(|(i, r)| (r.mac.as_str(), i)).collect();
    let mut report = ImportReport { source: format!("danis-tetam track {name} ({})", path.display()), ..Default::default() };
    const COLUMNS: [&str; 16] =
        ["ts", "sensorMAC", "beaconMAC", "RSSI", "x", "y", "z", "r11", "r12", "r13", "r21", "r22", "r23", "r31", "r32", "r33"];
    // (t, receiver, rssi, x, y, z, beacon MAC)
    let mut rows: Vec<(f64, usize, f64, f64, f64, f64, String)> = Vec::new();
    for (n, fields) in records(&path, &text)? {
        report.rows_read += 1;
        if fields.len() != COLUMNS.len() {
            return Err(IoError::FieldCount { path: path.clone(), line: n, expected: COLUMNS.len(), found: fields.len() });
        }
        let mut v = [0.0f64; 16];
        for (k, col) in COLUMNS.iter().enumerate() {
            if k == 1 || k == 2 {
                continue;
            }
            v[k] = number(&path, n, col, &fields[k])?;
        }
        let sensor = fields[1].to_ascii_lowercase();
        let Some(&r) = index.get(sensor.as_str()) else {
            report.skip(format!("receiver `{sensor}` not in cnf/tetam.dev"));
            continue;
        };
        if !(RSSI_RANGE_DBM.0..=RSSI_RANGE_DBM.1).contains(&v[3]) {
            report.skip(format!("RSSI outside [{}, {}] dBm", RSSI_RANGE_DBM.0, RSSI_RANGE_DBM.1));
            continue;
        }
        rows.push((v[0], r, v[3], v[4], v[5], v[6], fields[2].to_ascii_lowercase()));
    }
    // The recording follows one beacon; packets of any other are not part of it.
    let mut counts: HashMap<&str, usize> = HashMap::new();
    for r in &rows {
        *counts.entry(r.6.as_str()).or_default() += 1;
    }
    let main = counts.iter().max_by_key(|(m, c)| (**c, std::cmp::Reverse(**m))).map(|(m, _)| m.to_string()).unwrap_or_default();
    let before = rows.len();
    rows.retain(|r| r.6 == main);
    for _ in rows.len()..before {
        report.skip("packet of another beacon than the tracked one");
    }
    let out_of_order = rows.windows(2).filter(|w| w[1].0 < w[0].0).count();
    if out_of_order > 0 {
        report.notes.push(format!("{out_of_order} rows out of time order, sorted (stable)"));
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    report.rows_kept = rows.len();
    let mut s = Scenario { beacons: receivers.iter().map(|r| r.beacon.clone()).collect(), ..Default::default() };
    let mut truth_z = Vec::new();
    for r in &rows {
        s.rssi.push(RssiSample { t_s: r.0, beacon: r.1, rssi_dbm: r.2 });
        if s.truth.last().is_none_or(|t| t.t_s < r.0) {
            s.truth.push(TruthSample { t_s: r.0, x_m: r.3, y_m: r.4, theta_rad: None });
            truth_z.push(r.5);
        }
    }
    if !main.is_empty() {
        report.notes.push(format!("tracked beacon {main}; {} packets by {} receivers", rows.len(), receivers.len()));
    }
    Ok(Track { name: name.to_string(), scenario: s, truth_z_m: truth_z, report })
}

/// Fraction of `track`'s truth positions that lie in free cells of `grid`,
/// a check that the grid and the truth share a frame.
pub fn truth_in_free_space(track: &Track, grid: &beaconloc::world::grid::OccupancyGrid) -> f64 {
    let t = &track.scenario.truth;
    if t.is_empty() {
        return 0.0;
    }
    t.iter().filter(|p| grid.is_free(beaconloc::Point2::new(p.x_m, p.y_m))).count() as f64 / t.len() as f64
}

/// Writes `track` as a scenario folder in `dir`: beacons.csv (the
/// receivers, with heights), rssi.csv, truth.csv (with the beacon's true
/// height as an extra `z` column), scenario.yaml, and, when given, the
/// occupancy grid as map.yaml + map.pgm.
pub fn write_track(dir: &Path, track: &Track, grid: Option<&beaconloc::world::grid::OccupancyGrid>, source_note: &str) -> Result<()> {
    crate::write_scenario(dir, &track.scenario)?;
    write_truth_with_z(&dir.join("truth.csv"), &track.scenario.truth, &track.truth_z_m)?;
    if let Some(g) = grid {
        crate::write_map(dir, "map", g)?;
    }
    let meta = crate::ScenarioMeta {
        name: Some(format!("danis-tetam/{}", track.name)),
        description: Some(format!(
            "Imported by beaconloc {} from the Danis et al. Position-Annotated BLE RSSI Dataset (tetam, CC0), track {}{}. \
             Roles reversed by reciprocity: the 12 fixed receivers are the beacons, the moving beacon is the robot; \
             truth is the camera (ArUco) position of the moving beacon, mean height {} m (use --receiver-z). No odometry.",
            env!("CARGO_PKG_VERSION"),
            track.name,
            source_note,
            track.mean_z_m().map_or("unknown".to_string(), |z| format!("{z:.3}")),
        )),
        seed: None,
        static_intervals: Vec::new(),
    };
    crate::write_meta(dir, &meta)
}

fn write_truth_with_z(path: &Path, truth: &[TruthSample], z: &[f64]) -> Result<()> {
    let f = crate::format_f64;
    crate::write::write_atomic(path, &["t", "x", "y", "z"], |w| {
        truth.iter().zip(z).try_for_each(|(t, z)| w.row([f(t.t_s), f(t.x_m), f(t.y_m), f(*z)]))
    })
}
