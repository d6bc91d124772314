//! `beaconloc bench-dataset`: the accuracy tables of the README's "Results
//! on public recordings", computed from imported scenario folders by
//! [`beaconloc_experiments::public_recordings`]; this command reads the
//! folders, applies the flags and prints the tables.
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

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::Args;

use beaconloc::pipeline::metrics::ErrorStats;
use beaconloc::{FilterSpec, Scenario};
use beaconloc_experiments::public_recordings::{self as bench, SurveyScan, UjiResults};
use beaconloc_io::import::uji::{self, Split, Survey};

use super::common::{usage, Dataset, MethodList, Tuning};

/// Arguments of `beaconloc bench-dataset`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Dataset: uji-ble-2018 (DIR = one imported zone, e.g. OUT/lib) or
    /// danis-tetam (DIR = the import's output folder, one sub-folder per track).
    pub format: Dataset,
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
    pub method: MethodList,
    /// danis-tetam: RSSI filter (as `locate --filter`, one).
    #[arg(long, default_value = "ma5")]
    pub filter: FilterSpec,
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

/// Runs `beaconloc bench-dataset`.
pub fn run(a: BenchArgs) -> Result<()> {
    match a.format {
        Dataset::UjiBle2018 => bench_uji(&a),
        Dataset::DanisTetam => bench_danis(&a),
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

/// The survey in `a.dir`, only the scans of `--device` and `--tx-power`.
fn read_survey(a: &BenchArgs) -> Result<Survey> {
    let mut survey: Survey = uji::read_survey(&a.dir).with_context(|| format!("reading the survey {}", a.dir.display()))?;
    if let Some(d) = &a.device {
        if !survey.scans.iter().any(|s| s.device == *d) {
            return Err(usage(format!("--device `{d}`: no scan of that phone in {}", a.dir.display())));
        }
        survey.scans.retain(|s| s.device == *d);
    }
    if let Some(p) = a.tx_power {
        if !survey.scans.iter().any(|s| s.tx_power_dbm == p) {
            return Err(usage(format!("--tx-power {p}: no scan at that power in {}", a.dir.display())));
        }
        survey.scans.retain(|s| s.tx_power_dbm == p);
    }
    Ok(survey)
}

fn survey_scan(s: &uji::Scan) -> SurveyScan {
    SurveyScan { position: beaconloc::Point2::new(s.x_m, s.y_m), device: s.device.clone(), tx_power_dbm: s.tx_power_dbm, rssi_dbm: s.rssi_dbm.clone() }
}

fn bench_uji(a: &BenchArgs) -> Result<()> {
    let survey = read_survey(a)?;
    let half = |split: Split| -> Vec<SurveyScan> { survey.scans.iter().filter(|s| s.split == split).map(survey_scan).collect() };
    let (train, test_all) = (half(Split::Train), half(Split::Test));
    let train: Vec<&SurveyScan> = train.iter().collect();
    let test: Vec<&SurveyScan> = test_all.iter().filter(|s| s.heard_any()).collect();
    let train_heard = train.iter().filter(|s| s.heard_any()).count();
    if train_heard == 0 || test.is_empty() {
        bail!("{}: the split has no training or no test scan that heard a beacon", a.dir.display());
    }
    eprintln!(
        "{}: {} training scans ({} heard no beacon, left out), {} test scans ({} heard no beacon, left out)",
        a.dir.display(),
        train.len(),
        train.len() - train_heard,
        test_all.len(),
        test_all.len() - test.len()
    );
    let beacons: Vec<beaconloc::Point2> = survey.beacons.iter().map(|b| b.position).collect();
    let r = bench::uji_benchmark(&beacons, &train, &test, a.tuning.missing_rssi)?;
    let out = if a.json { uji_json(a, &r, train_heard, test.len())? } else { uji_tables(&r)? };
    std::io::stdout().lock().write_all(out.as_bytes())?;
    Ok(())
}

fn uji_json(a: &BenchArgs, r: &UjiResults, train_scans: usize, test_scans: usize) -> Result<String> {
    let v = serde_json::json!({
        "cross_device": r.cross_device.iter().map(|c| serde_json::json!({"test_phone": c.device, "offset_db": c.offset_db, "raw": stats_json(&c.raw), "offset_corrected": stats_json(&c.corrected)})).collect::<Vec<_>>(),
        "scenario": a.dir.display().to_string(),
        "train_scans": train_scans, "test_scans": test_scans,
        "rows": r.rows.iter().map(|r| serde_json::json!({"method": r.method, "map": r.map, "no_fix": r.no_fix, "stats": stats_json(&r.stats)})).collect::<Vec<_>>(),
        "per_device": r.per_device.iter().map(|d| serde_json::json!({"device": d.device, "naive_3nn": stats_json(&d.naive), "knn3": stats_json(&d.knn3)})).collect::<Vec<_>>(),
    });
    Ok(format!("{}\n", serde_json::to_string_pretty(&v)?))
}

fn uji_tables(r: &UjiResults) -> Result<String> {
    let mut out = String::new();
    writeln!(out, "| method | radio map | test scans | mean (m) | p75 (m) | median (m) |")?;
    writeln!(out, "|---|---|---|---|---|---|")?;
    for r in &r.rows {
        let (mean, med, p75, _) = stats_cells(&r.stats);
        let n = r.stats.map_or(0, |s| s.count);
        writeln!(out, "| {} | {} | {}{} | {mean} | {p75} | {med} |", r.method, r.map, n, if r.no_fix > 0 { format!(" ({} no fix)", r.no_fix) } else { String::new() })?;
    }
    if !r.per_device.is_empty() {
        writeln!(out, "\n| test phone | naive 3-NN mean / p75 (m) | beaconloc knn3 mean / p75 (m) |")?;
        writeln!(out, "|---|---|---|")?;
        for d in &r.per_device {
            let (nm, _, np, _) = stats_cells(&d.naive);
            let (om, _, op, _) = stats_cells(&d.knn3);
            writeln!(out, "| {} | {nm} / {np} | {om} / {op} |", d.device)?;
        }
    }
    if !r.cross_device.is_empty() {
        writeln!(out, "\n| test phone (radio map: the other phones) | its offset (dB) | knn3 raw mean / p75 (m) | knn3 offset-corrected mean / p75 (m) |")?;
        writeln!(out, "|---|---|---|---|")?;
        for c in &r.cross_device {
            let (rm, _, rp, _) = stats_cells(&c.raw);
            let (cm, _, cp, _) = stats_cells(&c.corrected);
            writeln!(out, "| {} | {:+.1} | {rm} / {rp} | {cm} / {cp} |", c.device, c.offset_db)?;
        }
    }
    Ok(out)
}

// ---------------------------------------------------------------- Danis

/// One imported track.
struct Track {
    name: String,
    dir: PathBuf,
    scenario: Scenario,
    /// Scored (held out in turn); the others only train.
    scored: bool,
}

/// The imported tracks under `root` (sorted), those in `only` (all
/// without) marked to be scored; all must list the same beacons.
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
            return Err(usage(format!("--tracks: no track `{missing}` in {}", root.display())));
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

fn bench_danis(a: &BenchArgs) -> Result<()> {
    let mut cfg = a.tuning.locate_config(a.filter)?;
    let tracks = load_tracks(&a.dir, a.tracks.as_deref())?;
    let mut table = String::new();
    let mut json = Vec::new();
    writeln!(table, "| track | method | models | mean (m) | median (m) | p90 (m) |")?;
    writeln!(table, "|---|---|---|---|---|---|")?;
    for (i, test) in tracks.iter().enumerate().filter(|(_, t)| t.scored) {
        let train: Vec<&Scenario> = tracks.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, t)| &t.scenario).collect();
        if a.map {
            let map = test.dir.join(beaconloc_io::MAP_FILE);
            cfg.pf.map = Some(Arc::new(beaconloc_io::read_map(&map).with_context(|| format!("reading {}", map.display()))?));
        }
        let r = bench::danis_track(&train, &test.scenario, &a.method.0, &cfg, a.tuning.receiver_z, a.map)
            .with_context(|| format!("track {} (calibrated from truth on the others)", test.name))?;
        for row in &r.rows {
            let (mean, med, _, p90) = stats_cells(&row.stats);
            writeln!(table, "| {} | {} | {} | {mean} | {med} | {p90} |", test.name, row.method, row.models)?;
            json.push(serde_json::json!({"track": test.name, "method": row.method, "models": row.models, "stats": stats_json(&row.stats)}));
        }
        let fit = &r.fit;
        eprintln!(
            "{}: calibrated on {} other tracks: pooled rssi_at_1m {:.2} dBm, n {:.3}, sigma {:.2} dB; per receiver sigma {:.2} dB",
            test.name,
            train.len(),
            fit.pooled.rssi_at_1m_dbm,
            fit.pooled.path_loss_exponent,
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
