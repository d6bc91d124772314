//! `beaconloc calibrate`: path-loss models fitted to calibration.csv
//! (least squares, two-point, polynomials), or with `--from-truth` to
//! readings taken at known positions (with receiver offsets), written into
//! an updated beacons.csv.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;

use beaconloc::rssi::calibration::from_truth::{
    fit_from_truth, readings_from_truth, FromTruthConfig, RobustLoss, TruthReading, CAUCHY_C, HUBER_K,
};
use beaconloc::rssi::calibration::{fit_least_squares, fit_polynomial, fit_two_point, samples_by_beacon, FitMethod, PathLossFit};
use beaconloc::{Beacon, Point2};
use beaconloc_io::import::uji;

use super::common::{self, choice, usage};

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Scenario folder with beacons.csv and calibration.csv (with
    /// --from-truth: rssi.csv and truth.csv, or an imported survey).
    pub scenario: PathBuf,
    /// Fit used for the written models: ls (least squares with outlier
    /// rejection), two-point (thesis eq. 2.8).
    #[arg(long, default_value = "ls")]
    pub fit: FitMethod,
    /// Outlier rejection threshold, in robust standard deviations.
    #[arg(long, default_value_t = 3.0)]
    pub outlier_k: f64,
    /// Where to write the updated beacons.csv (default: SCENARIO/beacons.calibrated.csv).
    #[arg(long, conflicts_with = "in_place")]
    pub out: Option<PathBuf>,
    /// Overwrite SCENARIO/beacons.csv, after copying it to
    /// SCENARIO/beacons.csv.bak (or .bak.1, .bak.2... when that exists).
    #[arg(long)]
    pub in_place: bool,
    #[command(flatten)]
    pub force: crate::cmd::common::ForceArg,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub truth: FromTruthArgs,
}

/// `--loss`'s help, with the constants of the robust losses.
fn loss_help() -> String {
    format!("Robust loss: huber (k = {HUBER_K}), cauchy (c = {CAUCHY_C}) or ls (plain least squares)")
}

/// The `--from-truth` flags of `beaconloc calibrate`.
#[derive(Debug, Args, Clone)]
pub struct FromTruthArgs {
    /// Fit from known poses instead of calibration.csv: every RSSI sample of
    /// rssi.csv paired with truth.csv at its time (or, in an imported UJI
    /// survey, every scan at its surveyed point, per phone), giving each
    /// beacon's rssi_at_1m and exponent and each receiver's offset.
    #[arg(long)]
    pub from_truth: bool,
    /// More scenario folders with the same beacons and known poses to fit
    /// on together (e.g. the other tracks of a recording), repeatable.
    #[arg(long = "with", value_name = "DIR", requires = "from_truth")]
    pub with: Vec<PathBuf>,
    #[arg(long, help = loss_help(), value_parser = choice::<RobustLoss>(), default_value_t = FromTruthConfig::default().loss, requires = "from_truth")]
    pub loss: RobustLoss,
    /// Receiver height, m (beacon z in beacons.csv makes distances 3-D).
    #[arg(long, requires = "from_truth")]
    pub receiver_z: Option<f64>,
    /// Std of the prior pulling each beacon's rssi_at_1m to the pooled fit, dB (inf: none).
    #[arg(long, default_value_t = FromTruthConfig::default().prior_sigma_rssi_at_1m_db, requires = "from_truth")]
    pub prior_sigma_rssi: f64,
    /// Std of the prior pulling each beacon's exponent to the pooled fit (inf: none).
    #[arg(long, default_value_t = FromTruthConfig::default().prior_sigma_exponent, requires = "from_truth")]
    pub prior_sigma_exponent: f64,
}

fn fit_label(f: &PathLossFit) -> String {
    if f.conditioning.ok {
        "ok".into()
    } else {
        format!("ILL-CONDITIONED: {}", f.conditioning.reasons.join("; "))
    }
}

/// Runs `beaconloc calibrate`.
pub fn run(a: CalibrateArgs) -> Result<()> {
    // The written models come from one of the two fits that give a
    // path-loss model; the polynomials are only reported.
    let fit_name = match a.fit {
        FitMethod::LeastSquares => "ls",
        FitMethod::TwoPoint => "two-point",
        FitMethod::Polynomial { .. } => return Err(usage(format!("--fit `{}` (valid: ls, two-point)", a.fit))),
    };
    if !(a.outlier_k.is_finite() && a.outlier_k > 0.0) {
        return Err(usage(format!("--outlier-k {} must be > 0", a.outlier_k)));
    }
    if a.truth.from_truth {
        return from_truth(&a);
    }
    from_calibration_csv(&a, fit_name)
}

/// The fits to calibration.csv, per beacon and pooled; `fit_name` chooses
/// the one written.
fn from_calibration_csv(a: &CalibrateArgs, fit_name: &str) -> Result<()> {
    let s = common::load(&a.scenario)?;
    if s.calibration.is_empty() {
        bail!("{}: calibration.csv is missing or empty; calibration needs it", a.scenario.display());
    }
    let mut beacons = s.beacons.clone();
    let mut json = Vec::new();
    // The table is printed after beacons.csv is written, so a reader that
    // closes the pipe early (`| head`) cannot stop the file from being written.
    let mut out = String::new();
    let per_beacon = samples_by_beacon(&s.calibration, s.beacons.len())?;
    let pooled: Vec<(f64, f64)> = per_beacon.iter().flatten().copied().collect();
    // (label, samples, beacon index; None for the pooled fit)
    type Row = (String, Vec<(f64, f64)>, Option<usize>);
    let mut rows: Vec<Row> = s
        .beacons
        .iter()
        .zip(per_beacon)
        .enumerate()
        .map(|(i, (b, samples))| (b.id.to_string(), samples, Some(i)))
        .collect();
    rows.push(("(pooled)".into(), pooled, None));
    if !a.json {
        writeln!(out, "{:<20} {:>5} {:<10} {:>10} {:>7} {:>9}  conditioning", "beacon", "n", "fit", "rssi@1m", "n_exp", "sigma_dB")?;
    }
    for (name, samples, idx) in rows {
        if samples.is_empty() {
            writeln!(out, "{name:<20} no calibration samples")?;
            continue;
        }
        let ls = fit_least_squares(&samples, a.outlier_k);
        let tp = fit_two_point(&samples);
        let polys: Vec<_> = [2usize, 3].iter().map(|&o| (o, fit_polynomial(&samples, o))).collect();
        for (fname, fit) in [("ls", &ls), ("two-point", &tp)] {
            match fit {
                Ok(f) => {
                    if a.json {
                        json.push(serde_json::json!({"beacon": name, "fit": fname, "rssi_at_1m": f.model.rssi_at_1m_dbm,
                            "path_loss_exponent": f.model.path_loss_exponent, "residual_sigma_db": f.residual_sigma_db,
                            "used": f.n_used, "rejected": f.n_rejected, "ok": f.conditioning.ok, "reasons": f.conditioning.reasons}));
                    } else {
                        writeln!(out, "{:<20} {:>5} {:<10} {:>10.2} {:>7.3} {:>9.2}  {}", name, f.n_used, fname,
                            f.model.rssi_at_1m_dbm, f.model.path_loss_exponent, f.residual_sigma_db, fit_label(f))?;
                    }
                }
                Err(e) => writeln!(out, "{name:<20} {fname}: no fit: {e}")?,
            }
        }
        for (o, p) in &polys {
            match p {
                Ok(p) if !a.json => writeln!(out, "{:<20} {:>5} {:<10} {:>10} {:>7} {:>9.2}  coefficients {:?}", name, samples.len(),
                    format!("poly{o}"), "", "", p.residual_sigma_db, p.coeffs.iter().map(|c| (c * 1e4).round() / 1e4).collect::<Vec<_>>())?,
                Ok(p) => json.push(serde_json::json!({"beacon": name, "fit": format!("poly{o}"), "coefficients": p.coeffs, "residual_sigma_db": p.residual_sigma_db})),
                Err(e) => writeln!(out, "{name:<20} poly{o}: no fit: {e}")?,
            }
        }
        if let Some(i) = idx {
            let chosen = if a.fit == FitMethod::TwoPoint { &tp } else { &ls };
            match chosen {
                Ok(f) if f.conditioning.ok => beacons[i].model = Some(f.model),
                Ok(f) => eprintln!("beacon {name}: {fit_name} fit not written ({}); keeping its previous model", fit_label(f)),
                Err(e) => eprintln!("beacon {name}: no fit ({e}); keeping its previous model"),
            }
        }
    }
    if a.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&json)?)?;
    }
    let dest = destination(a)?;
    beaconloc_io::write_beacons(&dest, &beacons).with_context(|| format!("writing {}", dest.display()))?;
    eprintln!("wrote {}", dest.display());
    std::io::stdout().lock().write_all(out.as_bytes())?;
    Ok(())
}

/// Where the calibrated beacons go: SCENARIO/beacons.csv with
/// `--in-place` (backed up first), else `--out` or
/// SCENARIO/beacons.calibrated.csv, checked like every output.
fn destination(a: &CalibrateArgs) -> Result<PathBuf> {
    let beacons = a.scenario.join("beacons.csv");
    if !a.in_place {
        let dest = a.out.clone().unwrap_or_else(|| a.scenario.join("beacons.calibrated.csv"));
        crate::cmd::common::check_out_file(&dest, &[&a.scenario], a.force.force)?;
        return Ok(dest);
    }
    beaconloc_io::safe::ensure_replaceable(&beacons)?;
    let mut backup = a.scenario.join("beacons.csv.bak");
    let mut k = 1;
    while std::fs::symlink_metadata(&backup).is_ok() {
        backup = a.scenario.join(format!("beacons.csv.bak.{k}"));
        k += 1;
        if k > 10_000 {
            anyhow::bail!("{}: 10000 backups already; remove some", a.scenario.display());
        }
    }
    std::fs::copy(&beacons, &backup).with_context(|| format!("backing up {} to {}", beacons.display(), backup.display()))?;
    eprintln!("backed up {} to {}", beacons.display(), backup.display());
    Ok(beacons)
}

/// Readings of one folder: a survey (scans.csv) or RSSI + truth.
fn readings_of(dir: &Path, beacons: &[Beacon], receivers: &mut Vec<String>, z: Option<f64>) -> Result<(Vec<TruthReading>, String)> {
    let index = |id: &str| beacons.iter().position(|b| b.id.0 == id);
    if dir.join(uji::SCANS_FILE).is_file() {
        let survey = uji::read_survey(dir)?;
        let mut out = Vec::new();
        for s in &survey.scans {
            let r = match receivers.iter().position(|d| *d == s.device) {
                Some(r) => r,
                None => {
                    receivers.push(s.device.clone());
                    receivers.len() - 1
                }
            };
            for (b, v) in s.rssi_dbm.iter().enumerate() {
                let (Some(v), Some(bi)) = (v, index(&survey.beacons[b].id.0)) else { continue };
                let d = Point2::new(s.x_m, s.y_m).distance(&beacons[bi].position);
                out.push(TruthReading { beacon: bi, receiver: r, distance_m: d.max(0.01), rssi_dbm: *v });
            }
        }
        let note = format!("{}: {} readings from {} scans", dir.display(), out.len(), survey.scans.len());
        return Ok((out, note));
    }
    let (s, _report) = beaconloc_io::read_scenario(dir).with_context(|| format!("reading {}", dir.display()))?;
    if s.truth.is_empty() {
        bail!("{}: truth.csv is missing or empty; --from-truth needs known poses", dir.display());
    }
    let r = match receivers.iter().position(|d| d == "robot") {
        Some(r) => r,
        None => {
            receivers.push("robot".into());
            receivers.len() - 1
        }
    };
    let (mut own, outside) = readings_from_truth(&s, z, r);
    // Map this folder's beacon indices onto the first folder's.
    for rd in &mut own {
        rd.beacon = index(&s.beacons[rd.beacon].id.0)
            .with_context(|| format!("{}: beacon `{}` is not in the first folder's beacons.csv", dir.display(), s.beacons[rd.beacon].id))?;
    }
    let note = format!("{}: {} readings ({} RSSI samples outside the truth's time span skipped)", dir.display(), own.len(), outside);
    Ok((own, note))
}

/// `beaconloc calibrate SCENARIO --from-truth ...`.
fn from_truth(a: &CalibrateArgs) -> Result<()> {
    let t = &a.truth;
    let cfg = FromTruthConfig { loss: t.loss, prior_sigma_rssi_at_1m_db: t.prior_sigma_rssi, prior_sigma_exponent: t.prior_sigma_exponent, ..FromTruthConfig::default() };
    cfg.validate().map_err(|e| usage(format!("--from-truth settings: {e}")))?;
    if t.receiver_z.is_some_and(|z| !z.is_finite()) {
        return Err(usage("--receiver-z must be finite"));
    }
    let beacons = beaconloc_io::read_beacons(&a.scenario)?;
    let mut receivers: Vec<String> = Vec::new();
    let mut readings = Vec::new();
    for dir in std::iter::once(&a.scenario).chain(&t.with) {
        let (r, note) = readings_of(dir, &beacons, &mut receivers, t.receiver_z)?;
        eprintln!("{note}");
        readings.extend(r);
    }
    let fit = fit_from_truth(&readings, beacons.len(), receivers.len().max(1), &cfg).context("fitting from truth")?;
    let mut out = String::new();
    writeln!(out, "{:<20} {:>7} {:>10} {:>7}  source", "beacon", "n", "rssi@1m", "n_exp")?;
    let mut updated = beacons.clone();
    for (i, b) in beacons.iter().enumerate() {
        let (m, src) = match fit.models[i] {
            Some(m) => (m, "own fit"),
            None => (fit.pooled, "pooled (too few readings)"),
        };
        if fit.readings_per_beacon[i] == 0 {
            writeln!(out, "{:<20} {:>7} no readings; keeping its previous model", b.id, 0)?;
            continue;
        }
        updated[i].model = Some(m);
        writeln!(out, "{:<20} {:>7} {:>10.2} {:>7.3}  {src}", b.id, fit.readings_per_beacon[i], m.rssi_at_1m_dbm, m.path_loss_exponent)?;
    }
    writeln!(out, "{:<20} {:>7} {:>10.2} {:>7.3}  residual sigma {:.2} dB (per beacon {:.2} dB)", "(pooled)", readings.len(), fit.pooled.rssi_at_1m_dbm, fit.pooled.path_loss_exponent, fit.pooled_residual_sigma_db, fit.residual_sigma_db)?;
    if receivers.len() > 1 {
        writeln!(out, "\nreceiver offsets (dB, relative to {}; a receiver's rssi_at_1m is the beacon's plus its offset):", receivers[fit.reference_receiver])?;
        for (r, name) in receivers.iter().enumerate() {
            writeln!(out, "  {name:<10} {:>+7.2}  ({} readings)", fit.receiver_offsets_db[r], fit.readings_per_receiver[r])?;
        }
    }
    for b in &fit.at_bounds {
        writeln!(out, "at bound: {b}")?;
    }
    if !fit.converged {
        writeln!(out, "note: IRLS stopped after {} iterations without meeting the tolerance", fit.iterations)?;
    }
    let dest = destination(a)?;
    beaconloc_io::write_beacons(&dest, &updated).with_context(|| format!("writing {}", dest.display()))?;
    eprintln!("wrote {}", dest.display());
    if receivers.len() > 1 {
        let p = dest.with_file_name("receivers.csv");
        let mut text = String::from("receiver,offset_db,readings\n");
        let by: BTreeMap<&str, (f64, usize)> =
            receivers.iter().enumerate().map(|(r, n)| (n.as_str(), (fit.receiver_offsets_db[r], fit.readings_per_receiver[r]))).collect();
        for (n, (o, c)) in by {
            writeln!(text, "{n},{},{c}", beaconloc_io::format_f64(o))?;
        }
        crate::cmd::common::check_out_file(&p, &[&a.scenario], a.force.force || a.in_place)?;
        beaconloc_io::safe::write_bytes_atomic(&p, text.as_bytes()).with_context(|| format!("writing {}", p.display()))?;
        eprintln!("wrote {}", p.display());
    }
    if a.json {
        let v = serde_json::json!({
            "beacons": beacons.iter().enumerate().map(|(i, b)| serde_json::json!({"id": b.id.0, "readings": fit.readings_per_beacon[i],
                "rssi_at_1m": fit.models[i].map(|m| m.rssi_at_1m_dbm), "path_loss_exponent": fit.models[i].map(|m| m.path_loss_exponent)})).collect::<Vec<_>>(),
            "pooled": {"rssi_at_1m": fit.pooled.rssi_at_1m_dbm, "path_loss_exponent": fit.pooled.path_loss_exponent, "residual_sigma_db": fit.pooled_residual_sigma_db},
            "residual_sigma_db": fit.residual_sigma_db,
            "receivers": receivers.iter().enumerate().map(|(r, n)| serde_json::json!({"receiver": n, "offset_db": fit.receiver_offsets_db[r], "readings": fit.readings_per_receiver[r]})).collect::<Vec<_>>(),
            "at_bounds": fit.at_bounds, "converged": fit.converged, "iterations": fit.iterations,
        });
        out = serde_json::to_string_pretty(&v)? + "\n";
    }
    std::io::stdout().lock().write_all(out.as_bytes())?;
    Ok(())
}
