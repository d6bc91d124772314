//! The UJI BLE RSS measurements database (Mendoza-Silva, Matey-Sanz,
//! Torres-Sospedra, Huerta; Universitat Jaume I, 2018; CC BY 4.0): RSS
//! fingerprints at surveyed points in two zones, a library (`lib`, 24
//! beacons, 3 phones, 2 campaigns) and an office (`geo`, 22 beacons, 1
//! phone, 3 transmit powers).
//!
//! Source files (`data/`): `dep/<zone>.csv` (`id,x,y`, the beacons),
//! `rss/<zone>_rss.csv` (one row per scan, one column per beacon, dBm,
//! **100 = not detected**), `rss/<zone>_tms.csv` (detection times, 0 = not
//! detected), `rss/<zone>_crd.csv` (`x,y` of the scan), `rss/<zone>_ids.csv`
//! (`phone*1e7 + power*1e6 + campaign*1e5 + point*100 + sample`). The four
//! `rss/` files are row-aligned.
//!
//! The scenario folder keeps that structure so that train and test can be
//! split by campaign or device instead of at random (consecutive scans at a
//! point are near-duplicates, so a random split flatters every method):
//! - `beacons.csv`: the beacons;
//! - `scans.csv` (an addition to the format, ignored by other readers):
//!   `scan,x,y,device,tx_power_dbm,campaign,point,sample,split`, one row per
//!   scan, also those in which no beacon was heard;
//! - `fingerprints.csv`: `x,y,beacon,rssi` as the format defines, plus
//!   `scan`, one row per heard beacon and scan.
//!
//! `split` is the upstream scripts' benchmark split (`splitTrnTst.m`): in the
//! library, campaign 2 (48 points) trains and campaign 3 (68 other points)
//! tests; the office has one campaign, so its "fullLimits" set of 48 points
//! (the border and the inner horizontal middle) trains and the other 20 test.
//!
//! Reference: G.M. Mendoza-Silva et al., "BLE RSS Measurements Dataset for
//! Research on Accurate Indoor Positioning", Data 4(1):12, 2019; upstream
//! `getFilterDefs.m` (phone, power and campaign codes) and `splitTrnTst.m`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use beaconloc::Beacon;

use super::{number, read_text, records, ImportReport};
use crate::IoError;

type Result<T> = std::result::Result<T, IoError>;

/// The raw value meaning "not detected".
pub const NOT_DETECTED: f64 = 100.0;

/// A readable BLE RSSI range, dBm; other values (except [`NOT_DETECTED`]) are skipped.
pub const RSSI_RANGE_DBM: (f64, f64) = (-127.0, 0.0);

/// A zone of the database.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Zone {
    /// The library (`lib`).
    Library,
    /// The Geotec office (`geo`).
    Office,
}

impl Zone {
    /// Both zones.
    pub const ALL: [Zone; 2] = [Zone::Library, Zone::Office];

    /// The file prefix: `lib` or `geo`.
    pub fn code(self) -> &'static str {
        match self {
            Zone::Library => "lib",
            Zone::Office => "geo",
        }
    }

    /// Parses `lib`/`library` or `geo`/`office`.
    pub fn parse(s: &str) -> Option<Zone> {
        match s {
            "lib" | "library" => Some(Zone::Library),
            "geo" | "office" | "geotec" => Some(Zone::Office),
            _ => None,
        }
    }

    fn phone(self, code: u64) -> Option<&'static str> {
        match (self, code) {
            (_, 1) => Some("A5"),
            (Zone::Library, 2) => Some("BQ"),
            (Zone::Library, 3) => Some("S6"),
            _ => None,
        }
    }

    fn tx_power_dbm(self, code: u64) -> Option<f64> {
        match (self, code) {
            (Zone::Office, 1) => Some(-4.0),
            (_, 2) => Some(-12.0),
            (Zone::Office, 3) => Some(-20.0),
            _ => None,
        }
    }

    fn campaigns(self) -> &'static [u64] {
        match self {
            Zone::Library => &[2, 3],
            Zone::Office => &[1],
        }
    }

    /// The upstream benchmark split for a scan at `point` of `campaign`.
    fn split(self, campaign: u64, point: u64) -> Split {
        match self {
            Zone::Library => {
                if campaign == 2 {
                    Split::Train
                } else {
                    Split::Test
                }
            }
            Zone::Office => {
                // splitTrnTst.m: geoFullLimits ∪ geoAllHorizInnerMiddle.
                const TRAIN: [u64; 48] = [
                    1, 2, 3, 4, 5, 7, 9, 10, 12, 14, 15, 17, 19, 20, 22, 24, 25, 27, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 42,
                    44, 45, 47, 49, 50, 52, 54, 55, 57, 59, 60, 62, 64, 65, 66, 67, 68,
                ];
                if TRAIN.contains(&point) {
                    Split::Train
                } else {
                    Split::Test
                }
            }
        }
    }
}

/// Training or test half of the benchmark split.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Split {
    /// The radio map.
    Train,
    /// The queries.
    Test,
}

impl Split {
    /// `train` or `test`.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
        }
    }
}

/// One scan: where it was taken, by which phone, and what it heard.
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    /// Scan number: the row of the source files (1-based).
    pub scan: usize,
    /// x of the surveyed point, m.
    pub x_m: f64,
    /// y of the surveyed point, m.
    pub y_m: f64,
    /// The phone (`A5`, `BQ`, `S6`).
    pub device: String,
    /// Beacons' transmit power, dBm.
    pub tx_power_dbm: f64,
    /// Collection campaign.
    pub campaign: u32,
    /// Point number within the campaign.
    pub point: u32,
    /// Sample number at the point (directions and repetitions).
    pub sample: u32,
    /// Benchmark split.
    pub split: Split,
    /// RSSI per beacon (in `beacons.csv` order), `None`: not detected.
    pub rssi_dbm: Vec<Option<f64>>,
}

/// A fingerprint survey: beacons and scans.
#[derive(Debug, Clone, PartialEq)]
pub struct Survey {
    /// The beacons.
    pub beacons: Vec<Beacon>,
    /// The scans, in source order.
    pub scans: Vec<Scan>,
}

fn read_deployment(path: &Path) -> Result<Vec<Beacon>> {
    let text = read_text(path, "the beacon deployment")?;
    let mut it = records(path, &text)?.into_iter();
    let Some((_, header)) = it.next() else { return Err(IoError::Empty { path: path.to_path_buf() }) };
    let cols: Vec<&str> = header.iter().collect();
    let col = |name: &str| {
        cols.iter().position(|c| c.eq_ignore_ascii_case(name)).ok_or_else(|| IoError::MissingColumn {
            path: path.to_path_buf(),
            column: name.into(),
            found: cols.join(","),
        })
    };
    let (ci, cx, cy) = (col("id")?, col("x")?, col("y")?);
    let mut out: Vec<Beacon> = Vec::new();
    let mut first_line: HashMap<String, u64> = HashMap::new();
    for (n, f) in it {
        if f.len() != cols.len() {
            return Err(IoError::FieldCount { path: path.to_path_buf(), line: n, expected: cols.len(), found: f.len() });
        }
        let id = f[ci].to_string();
        if id.is_empty() {
            return Err(IoError::Parse { path: path.to_path_buf(), line: n, column: Some("id".into()), field_index: None, value: String::new(), why: "is empty".into() });
        }
        if let Some(&first) = first_line.get(&id) {
            return Err(IoError::DuplicateBeacon { path: path.to_path_buf(), line: n, id, first_line: first });
        }
        first_line.insert(id.clone(), n);
        out.push(Beacon::new(id, number(path, n, "x", &f[cx])?, number(path, n, "y", &f[cy])?));
    }
    if out.is_empty() {
        return Err(IoError::Empty { path: path.to_path_buf() });
    }
    Ok(out)
}

/// Imports `zone` from the database folder `src` (the one holding `data/`,
/// or `data/` itself).
///
/// Errors, naming file, line and column: a missing file, a field count
/// that is not the number of beacons (or 2 for coordinates, 1 for ids), a
/// field that is not a number, the four `rss/` files disagreeing on the
/// number of rows, an id whose phone, power or campaign code is not one the
/// database defines for the zone. Skipped and counted: RSSI readings
/// outside [`RSSI_RANGE_DBM`] (other than 100). Noted: readings whose
/// detection time disagrees with the RSSI (time 0 with an RSSI, or the
/// reverse), scans in which no beacon was heard.
pub fn import_zone(src: &Path, zone: Zone) -> Result<(Survey, ImportReport)> {
    let data: PathBuf = if src.join("data").is_dir() { src.join("data") } else { src.to_path_buf() };
    let z = zone.code();
    let beacons = read_deployment(&data.join("dep").join(format!("{z}.csv")))?;
    let nb = beacons.len();
    let file = |kind: &str| data.join("rss").join(format!("{z}_{kind}.csv"));
    let (rss_p, tms_p, crd_p, ids_p) = (file("rss"), file("tms"), file("crd"), file("ids"));
    let rss_t = read_text(&rss_p, "the RSS fingerprints")?;
    let tms_t = read_text(&tms_p, "the detection times")?;
    let crd_t = read_text(&crd_p, "the scan coordinates")?;
    let ids_t = read_text(&ids_p, "the scan identifiers")?;
    let (rss_r, tms_r, crd_r, ids_r) = (records(&rss_p, &rss_t)?, records(&tms_p, &tms_t)?, records(&crd_p, &crd_t)?, records(&ids_p, &ids_t)?);
    for (p, r) in [(&tms_p, &tms_r), (&crd_p, &crd_r), (&ids_p, &ids_r)] {
        if r.len() != rss_r.len() {
            return Err(IoError::Parse {
                path: p.clone(),
                line: r.len() as u64 + 1,
                column: None,
                field_index: None,
                value: String::new(),
                why: format!("has {} rows but {} has {}: the rss/ files must be row-aligned", r.len(), rss_p.display(), rss_r.len()),
            });
        }
    }
    let mut report = ImportReport { source: format!("uji-ble-2018 zone {z} ({})", data.display()), ..Default::default() };
    let mut scans = Vec::with_capacity(rss_r.len());
    let (mut time_mismatch, mut empty) = (0usize, 0usize);
    let mut empty_by_split: HashMap<&'static str, usize> = HashMap::new();
    for (k, ((((n, rf), (tn, tf)), (cn, cf)), (inn, idf))) in rss_r.iter().zip(&tms_r).zip(&crd_r).zip(&ids_r).enumerate() {
        report.rows_read += 1;
        if rf.len() != nb {
            return Err(IoError::FieldCount { path: rss_p.clone(), line: *n, expected: nb, found: rf.len() });
        }
        if tf.len() != nb {
            return Err(IoError::FieldCount { path: tms_p.clone(), line: *tn, expected: nb, found: tf.len() });
        }
        if cf.len() != 2 {
            return Err(IoError::FieldCount { path: crd_p.clone(), line: *cn, expected: 2, found: cf.len() });
        }
        if idf.len() != 1 {
            return Err(IoError::FieldCount { path: ids_p.clone(), line: *inn, expected: 1, found: idf.len() });
        }
        let (x, y) = (number(&crd_p, *cn, "x", &cf[0])?, number(&crd_p, *cn, "y", &cf[1])?);
        let id_text = &idf[0];
        let id: u64 = id_text.parse().map_err(|_| IoError::Parse {
            path: ids_p.clone(),
            line: *inn,
            column: Some("id".into()),
            field_index: None,
            value: id_text.to_string(),
            why: "is not a non-negative integer".into(),
        })?;
        let (phone, power, campaign, point, sample) = (id / 10_000_000, id / 1_000_000 % 10, id / 100_000 % 10, id / 100 % 1000, id % 100);
        let bad_id = |why: String| IoError::Parse { path: ids_p.clone(), line: *inn, column: Some("id".into()), field_index: None, value: id_text.to_string(), why };
        let device = zone.phone(phone).ok_or_else(|| bad_id(format!("has phone code {phone}, not one of zone {z}'s")))?;
        let tx = zone.tx_power_dbm(power).ok_or_else(|| bad_id(format!("has power code {power}, not one of zone {z}'s")))?;
        if !zone.campaigns().contains(&campaign) {
            return Err(bad_id(format!("has campaign {campaign}, zone {z} has {:?}", zone.campaigns())));
        }
        let mut rssi = vec![None; nb];
        for b in 0..nb {
            let col = beacons[b].id.0.as_str();
            let v = number(&rss_p, *n, col, &rf[b])?;
            let t = number(&tms_p, *tn, col, &tf[b])?;
            let detected = v != NOT_DETECTED;
            if detected != (t != 0.0) {
                time_mismatch += 1;
            }
            if !detected {
                continue;
            }
            if !(RSSI_RANGE_DBM.0..=RSSI_RANGE_DBM.1).contains(&v) {
                report.skip(format!("RSSI outside [{}, {}] dBm (and not 100, not detected)", RSSI_RANGE_DBM.0, RSSI_RANGE_DBM.1));
                continue;
            }
            rssi[b] = Some(v);
        }
        let split = zone.split(campaign, point);
        if rssi.iter().all(Option::is_none) {
            empty += 1;
            *empty_by_split.entry(split.name()).or_default() += 1;
        }
        scans.push(Scan {
            scan: k + 1,
            x_m: x,
            y_m: y,
            device: device.to_string(),
            tx_power_dbm: tx,
            campaign: campaign as u32,
            point: point as u32,
            sample: sample as u32,
            split,
            rssi_dbm: rssi,
        });
    }
    report.rows_kept = scans.len();
    if time_mismatch > 0 {
        report.notes.push(format!("{time_mismatch} readings whose detection time disagrees with the RSSI (kept as the RSSI says)"));
    }
    if empty > 0 {
        let mut parts: Vec<String> = empty_by_split.iter().map(|(s, n)| format!("{n} {s}")).collect();
        parts.sort();
        report.notes.push(format!("{empty} scans heard no beacon ({}); they are in scans.csv, not in fingerprints.csv", parts.join(", ")));
    }
    Ok((Survey { beacons, scans }, report))
}

/// Writes `survey` as a scenario folder: beacons.csv, scans.csv and
/// fingerprints.csv (see the module documentation), each atomically.
pub fn write_survey(dir: &Path, survey: &Survey) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| IoError::Io { path: dir.to_path_buf(), source: e })?;
    crate::write_beacons(&dir.join("beacons.csv"), &survey.beacons)?;
    let f = crate::format_f64;
    write_csv(&dir.join(SCANS_FILE), &["scan", "x", "y", "device", "tx_power_dbm", "campaign", "point", "sample", "split"], survey.scans.iter().map(|s| {
        vec![s.scan.to_string(), f(s.x_m), f(s.y_m), s.device.clone(), f(s.tx_power_dbm), s.campaign.to_string(), s.point.to_string(), s.sample.to_string(), s.split.name().to_string()]
    }))?;
    write_csv(&dir.join("fingerprints.csv"), &["x", "y", "beacon", "rssi", "scan"], survey.scans.iter().flat_map(|s| {
        s.rssi_dbm.iter().enumerate().filter_map(move |(b, v)| {
            v.map(|v| vec![f(s.x_m), f(s.y_m), survey.beacons[b].id.0.clone(), f(v), s.scan.to_string()])
        })
    }))
}

/// The scan table's file name.
pub const SCANS_FILE: &str = "scans.csv";

fn write_csv(path: &Path, header: &[&str], rows: impl Iterator<Item = Vec<String>>) -> Result<()> {
    crate::write::write_atomic(path, header, |w| rows.into_iter().try_for_each(|r| w.row(&r)))
}

/// Reads a survey folder written by [`write_survey`]: beacons.csv, scans.csv
/// and fingerprints.csv with its `scan` column.
///
/// Errors as the scenario readers (file, line, column): missing columns,
/// non-numbers, a split other than train/test, a duplicate scan, a
/// fingerprint row whose scan or beacon is unknown, coordinates that differ
/// from its scan's.
pub fn read_survey(dir: &Path) -> Result<Survey> {
    let beacons = crate::read_beacons(dir)?;
    let index: HashMap<&str, usize> = beacons.iter().enumerate().map(|(i, b)| (b.id.0.as_str(), i)).collect();
    let scans_p = dir.join(SCANS_FILE);
    let text = read_text(&scans_p, "the survey's scans (an imported UJI zone)")?;
    let table = Table::parse(&scans_p, &text)?;
    let mut scans: Vec<Scan> = Vec::new();
    let mut by_id: HashMap<usize, usize> = HashMap::new();
    for (n, row) in table.rows() {
        table.check(n, row)?;
        let get = |c: &str| table.field(row, c);
        let int = |c: &str| -> Result<u64> {
            let t = get(c)?.trim();
            t.parse::<u64>().map_err(|_| IoError::Parse { path: scans_p.clone(), line: n, column: Some(c.into()), field_index: None, value: t.into(), why: "is not a non-negative integer".into() })
        };
        let scan = int("scan")? as usize;
        let split = match get("split")?.trim() {
            "train" => Split::Train,
            "test" => Split::Test,
            other => return Err(IoError::Parse { path: scans_p.clone(), line: n, column: Some("split".into()), field_index: None, value: other.into(), why: "is not train or test".into() }),
        };
        if by_id.insert(scan, scans.len()).is_some() {
            return Err(IoError::Parse { path: scans_p.clone(), line: n, column: Some("scan".into()), field_index: None, value: scan.to_string(), why: "appears twice".into() });
        }
        scans.push(Scan {
            scan,
            x_m: number(&scans_p, n, "x", get("x")?)?,
            y_m: number(&scans_p, n, "y", get("y")?)?,
            device: get("device")?.trim().to_string(),
            tx_power_dbm: number(&scans_p, n, "tx_power_dbm", get("tx_power_dbm")?)?,
            campaign: int("campaign")? as u32,
            point: int("point")? as u32,
            sample: int("sample")? as u32,
            split,
            rssi_dbm: vec![None; beacons.len()],
        });
    }
    let fp_p = dir.join("fingerprints.csv");
    let text = read_text(&fp_p, "the survey's fingerprints")?;
    let table = Table::parse(&fp_p, &text)?;
    for (n, row) in table.rows() {
        table.check(n, row)?;
        let get = |c: &str| table.field(row, c);
        let sid = get("scan")?.trim();
        let bad = |col: &str, v: &str, why: &str| IoError::Parse { path: fp_p.clone(), line: n, column: Some(col.into()), field_index: None, value: v.into(), why: why.into() };
        let k = sid.parse::<usize>().ok().and_then(|s| by_id.get(&s).copied()).ok_or_else(|| bad("scan", sid, "is not a scan of scans.csv"))?;
        let bid = get("beacon")?.trim();
        let b = *index.get(bid).ok_or_else(|| bad("beacon", bid, "is not in beacons.csv"))?;
        let (x, y) = (number(&fp_p, n, "x", get("x")?)?, number(&fp_p, n, "y", get("y")?)?);
        if x != scans[k].x_m || y != scans[k].y_m {
            return Err(bad("x", &format!("{x},{y}"), "differs from the scan's coordinates in scans.csv"));
        }
        scans[k].rssi_dbm[b] = Some(number(&fp_p, n, "rssi", get("rssi")?)?);
    }
    Ok(Survey { beacons, scans })
}

/// A headed CSV file, read by [`records`].
struct Table<'a> {
    path: &'a Path,
    cols: Vec<String>,
    body: Vec<(u64, csv::StringRecord)>,
}

impl<'a> Table<'a> {
    fn parse(path: &'a Path, text: &str) -> Result<Self> {
        let mut it = records(path, text)?.into_iter();
        let Some((_, header)) = it.next() else { return Err(IoError::Empty { path: path.to_path_buf() }) };
        let mut cols: Vec<String> = header.iter().map(str::to_string).collect();
        // A byte order mark is not whitespace: trimming leaves it on the first name.
        if let Some(first) = cols.first_mut() {
            if let Some(rest) = first.strip_prefix('\u{feff}') {
                *first = rest.trim().to_string();
            }
        }
        Ok(Self { path, cols, body: it.collect() })
    }

    fn rows(&self) -> impl Iterator<Item = (u64, &csv::StringRecord)> + '_ {
        self.body.iter().map(|(n, r)| (*n, r))
    }

    fn field<'r>(&self, row: &'r csv::StringRecord, col: &str) -> Result<&'r str> {
        let i = self.cols.iter().position(|c| c == col).ok_or_else(|| IoError::MissingColumn {
            path: self.path.to_path_buf(),
            column: col.into(),
            found: self.cols.join(","),
        })?;
        Ok(&row[i])
    }

    /// The row has as many fields as the header (so [`Table::field`] can index it).
    fn check(&self, line: u64, row: &csv::StringRecord) -> Result<()> {
        if row.len() != self.cols.len() {
            return Err(IoError::FieldCount { path: self.path.to_path_buf(), line, expected: self.cols.len(), found: row.len() });
        }
        Ok(())
    }
}
