//! `beaconloc bench-dataset`: the accuracy tables of the README's "Results
//! on public recordings", computed from imported scenario folders.
//!
//! - `uji-ble-2018 ZONE_DIR`: fingerprinting on the upstream benchmark split
//!   (scans.csv's `split`), beaconloc's kNN and weighted kNN beside a naive
//!   3-NN (Euclidean on raw RSSI, not detected = -101, every training scan
//!   a reference), mean and 75th percentile error.
//! - `danis-tetam ROOT`: per track, leave-one-track-out: path-loss models
//!   calibrated from truth on the other tracks (per receiver, and one
//!   pooled model for comparison), trilateration and the particle filter
//!   (no odometry, with or without the occupancy grid) on the held-out
//!   track, beside a naive 3-NN fingerprint baseline whose radio map is the
//!   other tracks' 1-s windows.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::Args;

use beaconloc::calibration::from_truth::{fit_from_truth, readings_from_truth, FromTruthConfig, FromTruthFit};
use beaconloc::fingerprint::{self, KnnConfig, RadioMap};
use beaconloc::locate::{self, LocateConfig, Method};
use beaconloc::metrics::{self, ErrorStats};
use beaconloc::trilat::Solver;
use beaconloc::{PathLossModel, Point2, Scenario};
use beaconloc_io::import::uji::{self, Split, Survey};

use crate::config::{Tuning, UsageError};

/// Arguments of `beaconloc bench-dataset`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Dataset: uji-ble-2018 (DIR = one imported zone, e.g. OUT/lib) or
    /// danis-tetam (DIR = the import's output folder, one sub-folder per track).
    pub format: String,
    /// The imported folder (see `beaconloc import`).
    pub dir: PathBuf,
    /// danis-tetam: use each track's map.yaml in the particle filter.
    #[arg(long)]
    pub map: bool,
    /// danis-tetam: tracks to score, comma separated (default: all folders).
    #[arg(long)]
    pub tracks: Option<String>,
    /// danis-tetam: methods to run, comma separated (as `locate --method`).
    #[arg(long, default_value = "trilat,pf")]
    pub method: String,
    /// danis-tetam: RSSI filter (as `locate --filter`, one).
    #[arg(long, default_value = "ma5")]
    pub filter: String,
    /// uji-ble-2018: only scans of this phone (A5, BQ, S6), in both halves of the split.
    #[arg(long)]
    pub device: Option<String>,
    /// uji-ble-2018: only scans at this transmit power, dBm (the office: -4, -12, -20).
    #[arg(long, allow_hyphen_values = true)]
    pub tx_power: Option<f64>,
    /// Print JSON instead of Markdown tables.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub tuning: Tuning,
}

/// Reads `map` and puts it in every configuration's particle filter.
pub fn attach_map(configs: &mut [LocateConfig], map: &Path) -> Result<()> {
    let grid = Arc::new(beaconloc_io::read_map(map).with_context(|| format!("reading the map {}", map.display()))?);
    eprintln!(
        "map {}: {} x {} cells of {} m, {} free",
        map.display(),
        grid.width(),
        grid.height(),
        grid.resolution_m(),
        grid.free_cells().len()
    );
    for c in configs {
        c.pf.map = Some(grid.clone());
    }
    Ok(())
}

/// Runs `beaconloc bench-dataset`.
pub fn run(a: BenchArgs) -> Result<()> {
    match a.format.as_str() {
        "uji-ble-2018" => bench_uji(&a),
        "danis-tetam" => bench_danis(&a),
        other => Err(anyhow::Error::new(UsageError(format!("bench-dataset format `{other}` (valid: uji-ble-2018, danis-tetam)")))),
    }
}

fn stats_cells(s: &Option<ErrorStats>) -> (String, String, String, String) {
    match s {
        Some(s) => (format!("{:.2}", s.mean_m), format!("{:.2}", s.median_m), format!("{:.2}", s.p75_m), format!("{:.2}", s.p90_m)),
        None => ("-".into(), "-".into(), "-".into(), "-".into()),
    }
}

fn stats_json(s: &Option<ErrorStats>) -> serde_json::Value {
    match s {
        Some(s) => serde_json::json!({"count": s.count, "mean": s.mean_m, "median": s.median_m, "p75": s.p75_m, "p90": s.p90_m}),
        None => serde_json::Value::Null,
    }
}

// ------------------------------------------------------------------ UJI

/// Naive 3-NN: every training scan a reference, Euclidean on raw RSSI
/// with not detected = -101 dBm, ties to the earlier scan.
fn naive_3nn(train: &[&uji::Scan], query: &uji::Scan) -> Point2 {
    let v = |o: Option<f64>| o.unwrap_or(-101.0);
    let mut best: Vec<(f64, usize)> = train
        .iter()
        .enumerate()
        .map(|(i, s)| (s.rssi_dbm.iter().zip(&query.rssi_dbm).map(|(a, b)| (v(*a) - v(*b)).powi(2)).sum::<f64>(), i))
        .collect();
    best.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let k = best.len().min(3);
    let (sx, sy) = best[..k].iter().fold((0.0, 0.0), |(x, y), &(_, i)| (x + train[i].x_m, y + train[i].y_m));
    Point2::new(sx / k as f64, sy / k as f64)
}

struct UjiRow {
    method: String,
    map: String,
    stats: Option<ErrorStats>,
    no_fix: usize,
}

fn bench_uji(a: &BenchArgs) -> Result<()> {
    let mut survey: Survey = uji::read_survey(&a.dir).with_context(|| format!("reading the survey {}", a.dir.display()))?;
    if let Some(d) = &a.device {
        if !survey.scans.iter().any(|s| s.device == *d) {
            return Err(anyhow::Error::new(UsageError(format!("--device `{d}`: no scan of that phone in {}", a.dir.display()))));
        }
        survey.scans.retain(|s| s.device == *d);
    }
    if let Some(p) = a.tx_power {
        if !survey.scans.iter().any(|s| s.tx_power_dbm == p) {
            return Err(anyhow::Error::new(UsageError(format!("--tx-power {p}: no scan at that power in {}", a.dir.display()))));
        }
        survey.scans.retain(|s| s.tx_power_dbm == p);
    }
    let nb = survey.beacons.len();
    let train: Vec<&uji::Scan> = survey.scans.iter().filter(|s| s.split == Split::Train).collect();
    let test_all: Vec<&uji::Scan> = survey.scans.iter().filter(|s| s.split == Split::Test).collect();
    let heard = |s: &&uji::Scan| s.rssi_dbm.iter().any(Option::is_some);
    let train_heard: Vec<&uji::Scan> = train.iter().copied().filter(heard).collect();
    let test: Vec<&uji::Scan> = test_all.iter().copied().filter(heard).collect();
    if train_heard.is_empty() || test.is_empty() {
        bail!("{}: the split has no training or no test scan that heard a beacon", a.dir.display());
    }
    eprintln!(
        "{}: {} training scans ({} heard no beacon, left out), {} test scans ({} heard no beacon, left out)",
        a.dir.display(),
        train.len(),
        train.len() - train_heard.len(),
        test_all.len(),
        test_all.len() - test.len()
    );
    let mut rows: Vec<UjiRow> = Vec::new();
    let err = |p: Point2, s: &uji::Scan| p.distance(&Point2::new(s.x_m, s.y_m));
    // Naive baseline, with and without the empty training scans.
    for (label, tr) in [("every training scan", &train), ("training scans that heard a beacon", &train_heard)] {
        let e: Vec<f64> = test.iter().map(|q| err(naive_3nn(tr, q), q)).collect();
        rows.push(UjiRow { method: "naive 3-NN (raw RSSI, missing = -101)".into(), map: label.into(), stats: ErrorStats::from_errors(&e), no_fix: 0 });
    }
    // beaconloc: a radio map averaged per surveyed point (the thesis's 3.1),
    // and one with every scan as its own reference.
    let by_point = {
        let mut rows = Vec::new();
        for s in &train_heard {
            for (b, v) in s.rssi_dbm.iter().enumerate() {
                if let Some(v) = v {
                    rows.push(beaconloc::FingerprintRow { x_m: s.x_m, y_m: s.y_m, beacon: b, rssi_dbm: *v });
                }
            }
        }
        RadioMap::from_rows(&rows, nb)?
    };
    let per_scan = RadioMap::from_vectors(
        train_heard.iter().map(|s| Point2::new(s.x_m, s.y_m)).collect(),
        train_heard.iter().flat_map(|s| s.rssi_dbm.iter().copied()).collect(),
        nb,
    )?;
    for (map_label, map) in [("mean per surveyed point", &by_point), ("every training scan", &per_scan)] {
        for (k, weighted) in [(3usize, false), (3, true), (5, false), (5, true)] {
            let cfg = KnnConfig { k, weighted, missing_dbm: a.tuning.missing_rssi, ..KnnConfig::default() };
            let mut e = Vec::new();
            let mut no_fix = 0;
            for q in &test {
                match fingerprint::locate(map, &q.rssi_dbm, &cfg, None) {
                    Ok(fix) => e.push(err(fix.position, q)),
                    Err(_) => no_fix += 1,
                }
            }
            rows.push(UjiRow {
                method: format!("beaconloc {}{k} (missing = {})", if weighted { "wknn" } else { "knn" }, a.tuning.missing_rssi),
                map: map_label.into(),
                stats: ErrorStats::from_errors(&e),
                no_fix,
            });
        }
    }
    // Beacons transmitting at several powers (the office): one map per power,
    // each test scan against the map of its own power.
    let mut powers: Vec<f64> = train_heard.iter().map(|s| s.tx_power_dbm).collect();
    powers.sort_by(f64::total_cmp);
    powers.dedup();
    if powers.len() > 1 {
        let mut maps = Vec::new();
        for &p in &powers {
            let rows: Vec<beaconloc::FingerprintRow> = train_heard
                .iter()
                .filter(|s| s.tx_power_dbm == p)
                .flat_map(|s| s.rssi_dbm.iter().enumerate().filter_map(move |(b, v)| v.map(|v| beaconloc::FingerprintRow { x_m: s.x_m, y_m: s.y_m, beacon: b, rssi_dbm: v })))
                .collect();
            maps.push((p, RadioMap::from_rows(&rows, nb)?));
        }
        for (k, weighted) in [(3usize, false), (3, true), (5, false), (5, true)] {
            let cfg = KnnConfig { k, weighted, missing_dbm: a.tuning.missing_rssi, ..KnnConfig::default() };
            let mut e = Vec::new();
            let mut no_fix = 0;
            for q in &test {
                let Some((_, map)) = maps.iter().find(|(p, _)| *p == q.tx_power_dbm) else {
                    no_fix += 1;
                    continue;
                };
                match fingerprint::locate(map, &q.rssi_dbm, &cfg, None) {
                    Ok(fix) => e.push(err(fix.position, q)),
                    Err(_) => no_fix += 1,
                }
            }
            rows.push(UjiRow {
                method: format!("beaconloc {}{k} (missing = {})", if weighted { "wknn" } else { "knn" }, a.tuning.missing_rssi),
                map: "mean per surveyed point and transmit power".into(),
                stats: ErrorStats::from_errors(&e),
                no_fix,
            });
        }
    }
    // Per device: the naive baseline and knn3 on the point-averaged map,
    // test scans of one phone at a time.
    let mut devices: Vec<&str> = test.iter().map(|s| s.device.as_str()).collect();
    devices.sort();
    devices.dedup();
    let mut per_device = Vec::new();
    if devices.len() > 1 {
        for d in &devices {
            let q: Vec<&&uji::Scan> = test.iter().filter(|s| s.device == *d).collect();
            let naive: Vec<f64> = q.iter().map(|s| err(naive_3nn(&train_heard, s), s)).collect();
            let cfg = KnnConfig { k: 3, weighted: false, missing_dbm: a.tuning.missing_rssi, ..KnnConfig::default() };
            let ours: Vec<f64> =
                q.iter().filter_map(|s| fingerprint::locate(&by_point, &s.rssi_dbm, &cfg, None).ok().map(|f| err(f.position, s))).collect();
            per_device.push((d.to_string(), ErrorStats::from_errors(&naive), ErrorStats::from_errors(&ours)));
        }
    }
    let cross = if devices.len() > 1 { cross_device(&survey, &train_heard, &test, a.tuning.missing_rssi)? } else { Vec::new() };
    let mut out = String::new();
    if a.json {
        let v = serde_json::json!({
            "cross_device": cross.iter().map(|(d, raw, corr, off)| serde_json::json!({"test_phone": d, "offset_db": off, "raw": stats_json(raw), "offset_corrected": stats_json(corr)})).collect::<Vec<_>>(),
            "scenario": a.dir.display().to_string(),
            "train_scans": train_heard.len(), "test_scans": test.len(),
            "rows": rows.iter().map(|r| serde_json::json!({"method": r.method, "map": r.map, "no_fix": r.no_fix, "stats": stats_json(&r.stats)})).collect::<Vec<_>>(),
            "per_device": per_device.iter().map(|(d, n, o)| serde_json::json!({"device": d, "naive_3nn": stats_json(n), "knn3": stats_json(o)})).collect::<Vec<_>>(),
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        writeln!(out, "| method | radio map | test scans | mean (m) | p75 (m) | median (m) |")?;
        writeln!(out, "|---|---|---|---|---|---|")?;
        for r in &rows {
            let (mean, med, p75, _) = stats_cells(&r.stats);
            let n = r.stats.map_or(0, |s| s.count);
            writeln!(out, "| {} | {} | {}{} | {mean} | {p75} | {med} |", r.method, r.map, n, if r.no_fix > 0 { format!(" ({} no fix)", r.no_fix) } else { String::new() })?;
        }
        if !per_device.is_empty() {
            writeln!(out, "\n| test phone | naive 3-NN mean / p75 (m) | beaconloc knn3 mean / p75 (m) |")?;
            writeln!(out, "|---|---|---|")?;
            for (d, n, o) in &per_device {
                let (nm, _, np, _) = stats_cells(n);
                let (om, _, op, _) = stats_cells(o);
                writeln!(out, "| {d} | {nm} / {np} | {om} / {op} |")?;
            }
        }
        if !cross.is_empty() {
            writeln!(out, "\n| test phone (radio map: the other phones) | its offset (dB) | knn3 raw mean / p75 (m) | knn3 offset-corrected mean / p75 (m) |")?;
            writeln!(out, "|---|---|---|---|")?;
            for (d, raw, corr, off) in &cross {
                let (rm, _, rp, _) = stats_cells(raw);
                let (cm, _, cp, _) = stats_cells(corr);
                writeln!(out, "| {d} | {off:+.1} | {rm} / {rp} | {cm} / {cp} |")?;
            }
        }
    }
    std::io::stdout().lock().write_all(out.as_bytes())?;
    Ok(())
}

/// One leave-one-phone-out row: phone, raw, offset-corrected, its offset.
type CrossDevice = (String, Option<ErrorStats>, Option<ErrorStats>, f64);

/// Leave one phone out: the radio map (mean per surveyed point) from the
/// other phones' training scans, queries from the held-out phone's test
/// scans, with raw RSSI and with every scan's RSSI minus its phone's offset.
/// The offsets come from `calibrate --from-truth`'s fit on the training
/// scans only (all phones, at the training campaign's points), so the test
/// points stay unseen. Returns (phone, raw, corrected, its offset relative
/// to the map's phones' mean).
fn cross_device(
    survey: &Survey,
    train: &[&uji::Scan],
    test: &[&uji::Scan],
    missing_dbm: f64,
) -> Result<Vec<CrossDevice>> {
    let mut devices: Vec<String> = train.iter().map(|s| s.device.clone()).collect();
    devices.sort();
    devices.dedup();
    let dev = |name: &str| devices.iter().position(|d| d == name);
    let mut readings = Vec::new();
    for s in train {
        let Some(r) = dev(&s.device) else { continue };
        for (b, v) in s.rssi_dbm.iter().enumerate() {
            if let Some(v) = v {
                let d = Point2::new(s.x_m, s.y_m).distance(&survey.beacons[b].position);
                readings.push(beaconloc::calibration::from_truth::TruthReading { beacon: b, receiver: r, distance_m: d.max(0.01), rssi_dbm: *v });
            }
        }
    }
    let fit = fit_from_truth(&readings, survey.beacons.len(), devices.len(), &FromTruthConfig::default())?;
    let offset = |name: &str| dev(name).map_or(0.0, |r| fit.receiver_offsets_db[r]);
    let nb = survey.beacons.len();
    let mut out = Vec::new();
    for held in &devices {
        let map_scans: Vec<&&uji::Scan> = train.iter().filter(|s| s.device != *held).collect();
        let queries: Vec<&&uji::Scan> = test.iter().filter(|s| s.device == *held).collect();
        if map_scans.is_empty() || queries.is_empty() {
            continue;
        }
        let cfg = KnnConfig { k: 3, weighted: false, missing_dbm, ..KnnConfig::default() };
        let mut stats = Vec::new();
        for corrected in [false, true] {
            let shift = |s: &uji::Scan| if corrected { offset(&s.device) } else { 0.0 };
            let rows: Vec<beaconloc::FingerprintRow> = map_scans
                .iter()
                .flat_map(|s| {
                    let sh = shift(s);
                    s.rssi_dbm.iter().enumerate().filter_map(move |(b, v)| v.map(|v| beaconloc::FingerprintRow { x_m: s.x_m, y_m: s.y_m, beacon: b, rssi_dbm: v - sh }))
                })
                .collect();
            let map = RadioMap::from_rows(&rows, nb)?;
            let e: Vec<f64> = queries
                .iter()
                .filter_map(|q| {
                    let sh = shift(q);
                    let obs: Vec<Option<f64>> = q.rssi_dbm.iter().map(|v| v.map(|v| v - sh)).collect();
                    fingerprint::locate(&map, &obs, &cfg, None).ok().map(|f| f.position.distance(&Point2::new(q.x_m, q.y_m)))
                })
                .collect();
            stats.push(ErrorStats::from_errors(&e));
        }
        let others: Vec<f64> = devices.iter().filter(|d| *d != held).map(|d| offset(d)).collect();
        let rel = offset(held) - others.iter().sum::<f64>() / others.len().max(1) as f64;
        out.push((held.clone(), stats[0], stats[1], rel));
    }
    Ok(out)
}

// ---------------------------------------------------------------- Danis

struct Track {
    name: String,
    dir: PathBuf,
    scenario: Scenario,
    /// Scored (held out in turn); the others only train.
    scored: bool,
}

fn load_tracks(root: &Path, only: Option<&str>) -> Result<Vec<Track>> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(root)
        .with_context(|| format!("reading {}", root.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("beacons.csv").is_file() && p.join("truth.csv").is_file())
        .collect();
    dirs.sort();
    if dirs.len() < 2 {
        bail!("{}: need at least two imported tracks (folders with beacons.csv and truth.csv) for leave-one-track-out", root.display());
    }
    let wanted: Option<Vec<&str>> = only.map(|l| l.split(',').map(str::trim).filter(|s| !s.is_empty()).collect());
    let mut out = Vec::new();
    for dir in dirs {
        let name = dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        let (scenario, _report) = beaconloc_io::read_scenario(&dir).with_context(|| format!("reading {}", dir.display()))?;
        let scored = wanted.as_ref().is_none_or(|w| w.contains(&name.as_str()));
        out.push(Track { name, dir, scenario, scored });
    }
    if let Some(w) = &wanted {
        if let Some(missing) = w.iter().find(|n| !out.iter().any(|t| t.name == **n)) {
            return Err(anyhow::Error::new(UsageError(format!("--tracks: no track `{missing}` in {}", root.display()))));
        }
    }
    let ids = |t: &Track| t.scenario.beacons.iter().map(|b| b.id.0.clone()).collect::<Vec<_>>();
    let first = ids(&out[0]);
    for t in &out[1..] {
        if ids(t) != first {
            bail!("{}: its beacons.csv lists other beacons (or another order) than {}", t.dir.display(), out[0].dir.display());
        }
    }
    Ok(out)
}

/// Mean RSSI per beacon in 1-s windows from the first sample, with the mean
/// true position in each window: the naive baseline's fingerprints.
fn windows(s: &Scenario) -> Vec<(Vec<Option<f64>>, Point2)> {
    let Some(first) = s.rssi.first() else { return Vec::new() };
    let t0 = first.t_s;
    // Per window: per-beacon (sum, count), and the truth's x sum, y sum, count.
    type Bin = (Vec<(f64, u32)>, f64, f64, u32);
    let mut bins: BTreeMap<i64, Bin> = BTreeMap::new();
    let nb = s.beacons.len();
    for r in &s.rssi {
        let k = ((r.t_s - t0) / 1.0).floor() as i64;
        let e = bins.entry(k).or_insert_with(|| (vec![(0.0, 0); nb], 0.0, 0.0, 0));
        e.0[r.beacon].0 += r.rssi_dbm;
        e.0[r.beacon].1 += 1;
    }
    for t in &s.truth {
        let k = ((t.t_s - t0) / 1.0).floor() as i64;
        if let Some(e) = bins.get_mut(&k) {
            e.1 += t.x_m;
            e.2 += t.y_m;
            e.3 += 1;
        }
    }
    bins.into_values()
        .filter(|e| e.3 > 0)
        .map(|(v, sx, sy, n)| (v.into_iter().map(|(s, c)| (c > 0).then(|| s / c as f64)).collect(), Point2::new(sx / n as f64, sy / n as f64)))
        .collect()
}

fn naive_fingerprint_errors(train: &[&Track], test: &Track) -> Vec<f64> {
    let reference: Vec<(Vec<Option<f64>>, Point2)> = train.iter().flat_map(|t| windows(&t.scenario)).collect();
    let v = |o: Option<f64>| o.unwrap_or(-100.0);
    windows(&test.scenario)
        .iter()
        .map(|(q, truth)| {
            let mut d: Vec<(f64, usize)> = reference
                .iter()
                .enumerate()
                .map(|(i, (r, _))| (r.iter().zip(q).map(|(a, b)| (v(*a) - v(*b)).powi(2)).sum::<f64>(), i))
                .collect();
            d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let k = d.len().min(3);
            let (sx, sy) = d[..k].iter().fold((0.0, 0.0), |(x, y), &(_, i)| (x + reference[i].1.x, y + reference[i].1.y));
            Point2::new(sx / k as f64, sy / k as f64).distance(truth)
        })
        .collect()
}

fn fit_on(train: &[&Track], receiver_z_m: Option<f64>) -> Result<FromTruthFit> {
    let mut readings = Vec::new();
    for t in train {
        readings.extend(readings_from_truth(&t.scenario, receiver_z_m, 0).0);
    }
    let n = train[0].scenario.beacons.len();
    Ok(fit_from_truth(&readings, n, 1, &FromTruthConfig::default())?)
}

fn bench_danis(a: &BenchArgs) -> Result<()> {
    let methods = crate::config::methods(&a.method)?;
    let mut cfg = a.tuning.locate_config(a.filter.parse().map_err(|e: beaconloc::Error| anyhow::Error::new(UsageError(e.to_string())))?)?;
    let tracks = load_tracks(&a.dir, a.tracks.as_deref())?;
    let mut table = String::new();
    let mut json = Vec::new();
    let z = a.tuning.receiver_z;
    writeln!(table, "| track | method | models | mean (m) | median (m) | p90 (m) |")?;
    writeln!(table, "|---|---|---|---|---|---|")?;
    for (i, test) in tracks.iter().enumerate().filter(|(_, t)| t.scored) {
        let train: Vec<&Track> = tracks.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, t)| t).collect();
        let fit = fit_on(&train, z).with_context(|| format!("calibrating from truth without {}", test.name))?;
        let nb = test.scenario.beacons.len();
        let own: Vec<PathLossModel> = fit.models.iter().map(|m| m.unwrap_or(fit.pooled)).collect();
        let pooled = vec![fit.pooled; nb];
        if a.map {
            let map = test.dir.join(beaconloc_io::MAP_FILE);
            cfg.pf.map = Some(Arc::new(beaconloc_io::read_map(&map).with_context(|| format!("reading {}", map.display()))?));
        }
        let mut rows: Vec<(String, String, Option<ErrorStats>)> = Vec::new();
        let naive = naive_fingerprint_errors(&train, test);
        rows.push(("naive 3-NN fingerprints".into(), "radio map: other tracks' 1-s windows".into(), ErrorStats::from_errors(&naive)));
        for m in &methods {
            if matches!(m, Method::Knn { .. }) {
                continue;
            }
            for (label, models) in [("per receiver, from truth", &own), ("pooled, from truth", &pooled)] {
                let (poses, _stats) = locate::locate(&test.scenario, *m, models, &cfg, &mut ()).with_context(|| format!("{} on {}", m.label(), test.name))?;
                let eval = metrics::evaluate(&test.scenario.truth, &poses);
                let st = eval.values().next().and_then(|e| e.stats);
                let name = match m {
                    Method::ParticleFilter if a.map => "particle filter + map".to_string(),
                    Method::ParticleFilter => "particle filter".to_string(),
                    Method::Trilateration(Solver::GaussNewton) => "trilateration (Gauss-Newton)".to_string(),
                    other => other.label(),
                };
                rows.push((name, label.into(), st));
            }
        }
        for (method, models, st) in &rows {
            let (mean, med, _, p90) = stats_cells(st);
            writeln!(table, "| {} | {method} | {models} | {mean} | {med} | {p90} |", test.name)?;
            json.push(serde_json::json!({"track": test.name, "method": method, "models": models, "stats": stats_json(st)}));
        }
        eprintln!(
            "{}: calibrated on {} other tracks: pooled rssi_at_1m {:.2} dBm, n {:.3}, sigma {:.2} dB; per receiver sigma {:.2} dB",
            test.name,
            train.len(),
            fit.pooled.rssi_at_1m_dbm,
            fit.pooled.exponent,
            fit.pooled_residual_sigma_db,
            fit.residual_sigma_db
        );
    }
    let mut out = std::io::stdout().lock();
    if a.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&json)?)?;
    } else {
        out.write_all(table.as_bytes())?;
    }
    Ok(())
}
