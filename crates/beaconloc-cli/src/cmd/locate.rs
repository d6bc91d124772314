//! The subcommands.

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use beaconloc::calibration::{fit_least_squares, fit_polynomial, fit_two_point, samples_by_beacon, PathLossFit};
use beaconloc::locate::{self, resolve_models, Calibrate, LocateConfig, Method, ModelSource};
use beaconloc::metrics;
use beaconloc::sim;
use beaconloc::{PathLossModel, PoseEstimate, Scenario};

use crate::cmd_simulate;
use crate::config::{self, CalibrateArgs, Cli, Command, DemoArgs, EvaluateArgs, LocateArgs, Tuning};
use crate::progress::Bar;
use crate::table;

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Demo(a) => demo(a),
        Command::Locate(a) => locate_cmd(*a),
        Command::Evaluate(a) => evaluate_cmd(a),
        Command::Calibrate(a) => calibrate_cmd(a),
        Command::Simulate(a) => cmd_simulate::simulate_cmd(a),
        Command::Import(a) => crate::cmd_import::run(a),
        Command::BenchDataset(a) => crate::cmd_bench::run(*a),
        Command::Experiment(a) => crate::cmd_experiment::run(a),
        Command::View(a) => crate::cmd_view::run(*a),
        Command::Convert(a) => crate::cmd_convert::run(a),
        #[cfg(feature = "ros")]
        Command::Ros(a) => crate::cmd_ros::run(*a),
        Command::Scan(a) => crate::cmd_scan::run(a),
        Command::Record(a) => crate::cmd_record::run(a),
        Command::Run(a) => crate::cmd_run::run(*a),
        Command::Supervise(a) => crate::cmd_supervise::run(*a),
        Command::Mcl(a) => crate::cmd_mcl::run(*a),
    }
}

pub(crate) fn load(dir: &Path) -> Result<Scenario> {
    let (s, report) =
        beaconloc_io::read_scenario(dir).with_context(|| format!("reading scenario {}", dir.display()))?;
    let text = report.to_string();
    if !text.trim().is_empty() {
        eprint!("{text}");
        if !text.ends_with('\n') {
            eprintln!();
        }
    }
    Ok(s)
}

/// Models for every beacon, as [`Tuning::models`] chose, printed to stderr
/// with where each came from.
pub(crate) fn models_for(s: &Scenario, choice: (Calibrate, PathLossModel, bool)) -> Vec<PathLossModel> {
    let (calibrate, default, forced) = choice;
    let resolved: Vec<(PathLossModel, ModelSource)> = if forced {
        s.beacons.iter().map(|_| (default, ModelSource::Default)).collect()
    } else {
        resolve_models(s, default, calibrate)
    };
    for (b, (m, src)) in s.beacons.iter().zip(&resolved) {
        eprintln!(
            "beacon {}: rssi_at_1m = {:.2} dBm, n = {:.3} ({})",
            b.id,
            m.rssi_at_1m_dbm,
            m.exponent,
            if forced { "--thesis-model".to_string() } else { src.to_string() }
        );
    }
    resolved.into_iter().map(|(m, _)| m).collect()
}

/// Runs every (method, configuration) pair; prints what gave no fix.
fn run_all(s: &Scenario, methods: &[Method], configs: &[LocateConfig], models: &[PathLossModel]) -> Result<Vec<PoseEstimate>> {
    let mut all = Vec::new();
    for cfg in configs {
        for m in methods {
            if matches!(m, Method::Knn { .. }) && s.fingerprints.is_empty() {
                eprintln!("{}: skipped, the scenario has no fingerprints.csv", m.label());
                continue;
            }
            let label = locate::label(m, &cfg.filter);
            let mut bar = Bar::new(&label);
            let (poses, stats) = locate::locate(s, *m, models, cfg, &mut bar).with_context(|| format!("method {label}"))?;
            drop(bar);
            let mut notes = Vec::new();
            for (why, n) in &stats.no_fix {
                notes.push(format!("{n} x no fix: {why}"));
            }
            if stats.outside_area > 0 {
                notes.push(format!("{} fixes flagged outside the beacons' area", stats.outside_area));
            }
            if stats.pf_weight_resets > 0 {
                notes.push(format!("{} weight collapses reset", stats.pf_weight_resets));
            }
            if stats.dropped_samples > 0 {
                notes.push(format!("{} out-of-order samples dropped", stats.dropped_samples));
            }
            eprintln!("{label}: {} estimates{}{}", poses.len(), if notes.is_empty() { "" } else { "; " }, notes.join("; "));
            all.extend(poses);
        }
    }
    Ok(all)
}

fn locate_cmd(a: LocateArgs) -> Result<()> {
    // Settings first: a typo in a flag should not wait for a large folder to load.
    let methods = config::methods(&a.method)?;
    let mut configs = a.tuning.locate_configs(&a.filter)?;
    let choice = a.tuning.models()?;
    if let Some(map) = &a.map {
        crate::cmd_bench::attach_map(&mut configs, map)?;
    }
    let s = match crate::cmd_convert::load_if_bag(&a.scenario, &a.bag)? {
        Some(s) => s,
        None => load(&a.scenario)?,
    };
    if a.walls {
        let plan = std::sync::Arc::new(walls_of(&a.scenario)?);
        for c in &mut configs {
            c.pf.walls = Some(plan.clone());
            c.validate().map_err(|e| config::UsageError(format!("--walls: {e}")))?;
        }
    }
    let models = models_for(&s, choice);
    let poses = run_all(&s, &methods, &configs, &models)?;
    let out = a.out.unwrap_or_else(|| crate::cmd_convert::default_poses_path(&a.scenario));
    beaconloc_io::write_poses(&out, &poses).with_context(|| format!("writing {}", out.display()))?;
    eprintln!("wrote {}: {} rows", out.display(), poses.len());
    Ok(())
}

/// The walls of `dir/scenario.yaml` as a floor plan; an error names the
/// file and the row when there are none or one is invalid.
pub(crate) fn walls_of(dir: &Path) -> Result<beaconloc::sim::FloorPlan> {
    let path = dir.join(beaconloc_io::META_FILE);
    let meta = beaconloc_io::read_sim_meta(dir)?.with_context(|| format!("--walls needs {}", path.display()))?;
    if meta.walls.is_empty() {
        bail!("{}: no `walls` (needed by --walls)", path.display());
    }
    Ok(meta.floor_plan(&path)?)
}

fn evaluate_cmd(a: EvaluateArgs) -> Result<()> {
    let s = load(&a.scenario)?;
    if s.truth.is_empty() {
        bail!("{}: truth.csv is missing or empty; evaluation needs ground truth", a.scenario.display());
    }
    let mut poses = beaconloc_io::read_poses(&a.poses).with_context(|| format!("reading {}", a.poses.display()))?;
    if let Some(t_min) = a.t_min {
        if !t_min.is_finite() {
            return Err(anyhow::Error::new(config::UsageError(format!("--t-min {t_min} must be finite"))));
        }
        poses.retain(|p| p.t_s >= t_min);
    }
    if a.static_only {
        let meta = beaconloc_io::read_meta(&a.scenario)?.with_context(|| {
            format!("--static-only needs {}", a.scenario.join(beaconloc_io::META_FILE).display())
        })?;
        let parked = meta.parked_intervals(&a.scenario.join(beaconloc_io::META_FILE))?;
        if parked.is_empty() {
            bail!("{}: no static_intervals (needed for --static-only)", a.scenario.join(beaconloc_io::META_FILE).display());
        }
        poses.retain(|p| parked.iter().any(|&(t0, t1)| p.t_s >= t0 && p.t_s <= t1));
    }
    let results = metrics::evaluate(&s.truth, &poses);
    let mut out = std::io::stdout().lock();
    if a.json {
        let name = a.scenario.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        let mut v = table::accuracy_json(&name, &results);
        v["static_only"] = serde_json::json!(a.static_only);
        v["t_min"] = serde_json::json!(a.t_min);
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        write!(out, "{}", table::accuracy(&results))?;
    }
    Ok(())
}

fn fit_label(f: &PathLossFit) -> String {
    if f.conditioning.ok {
        "ok".into()
    } else {
        format!("ILL-CONDITIONED: {}", f.conditioning.reasons.join("; "))
    }
}

fn calibrate_cmd(a: CalibrateArgs) -> Result<()> {
    if a.fit != "ls" && a.fit != "two-point" {
        return Err(anyhow::Error::new(config::UsageError(format!("--fit `{}` (valid: ls, two-point)", a.fit))));
    }
    if !(a.outlier_k.is_finite() && a.outlier_k > 0.0) {
        return Err(anyhow::Error::new(config::UsageError(format!("--outlier-k {} must be > 0", a.outlier_k))));
    }
    if a.truth.from_truth {
        return crate::cmd_truth::run(&a);
    }
    let s = load(&a.scenario)?;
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
                            "path_loss_exponent": f.model.exponent, "residual_sigma_db": f.residual_sigma_db,
                            "used": f.n_used, "rejected": f.n_rejected, "ok": f.conditioning.ok, "reasons": f.conditioning.reasons}));
                    } else {
                        writeln!(out, "{:<20} {:>5} {:<10} {:>10.2} {:>7.3} {:>9.2}  {}", name, f.n_used, fname,
                            f.model.rssi_at_1m_dbm, f.model.exponent, f.residual_sigma_db, fit_label(f))?;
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
            let chosen = if a.fit == "two-point" { &tp } else { &ls };
            match chosen {
                Ok(f) if f.conditioning.ok => beacons[i].model = Some(f.model),
                Ok(f) => eprintln!("beacon {name}: {} fit not written ({}); keeping its previous model", a.fit, fit_label(f)),
                Err(e) => eprintln!("beacon {name}: no fit ({e}); keeping its previous model"),
            }
        }
    }
    if a.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&json)?)?;
    }
    let dest: PathBuf = if a.in_place {
        a.scenario.join("beacons.csv")
    } else {
        a.out.unwrap_or_else(|| a.scenario.join("beacons.calibrated.csv"))
    };
    beaconloc_io::write_beacons(&dest, &beacons).with_context(|| format!("writing {}", dest.display()))?;
    eprintln!("wrote {}", dest.display());
    std::io::stdout().lock().write_all(out.as_bytes())?;
    Ok(())
}

fn demo(a: DemoArgs) -> Result<()> {
    let (s, truth) = cmd_simulate::simulate_preset("thesis-lab", a.seed)?;
    let lab = sim::thesis_lab();
    let mut tuning = default_tuning();
    tuning.seed = a.seed;
    eprintln!("beaconloc demo: the thesis's lab (experiment 5.5), simulated with seed {}", a.seed);
    let configs = tuning.locate_configs("ab")?;
    let models = models_for(&s, tuning.models()?);
    let mut poses = run_all(&s, &Method::all(), &configs, &models)?;
    // The thesis's hand-tuned model (a = 50, b = 50) for every beacon.
    let hand = PathLossModel::from_thesis_ab(50.0, 50.0)?;
    let hand_models = models_for(&s, (Calibrate::None, hand, true));
    for mut p in run_all(&s, &[Method::Trilateration(beaconloc::trilat::Solver::GaussNewton)], &configs, &hand_models)? {
        p.method = format!("{}_hand-tuned-50-50", p.method);
        poses.push(p);
    }
    let results = metrics::evaluate(&s.truth, &poses);
    if let Some(dir) = &a.out {
        let from = cmd_simulate::Provenance { name: "thesis-lab", preset: Some("thesis-lab"), seed: a.seed, description: None };
        cmd_simulate::write(dir, &s, &lab, &truth, &from)?;
        let p = dir.join("poses.csv");
        beaconloc_io::write_poses(&p, &poses).with_context(|| format!("writing {}", p.display()))?;
        eprintln!("wrote {} and {}", dir.display(), p.display());
    }
    let mut out = std::io::stdout().lock();
    if a.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&table::accuracy_json("demo:thesis-lab", &results))?)?;
    } else {
        writeln!(out, "Position error against ground truth, m (thesis lab, 3 beacons, 11 parked points, seed {}):", a.seed)?;
        write!(out, "{}", table::accuracy(&results))?;
    }
    Ok(())
}

/// The defaults of `beaconloc locate`, for the demo.
pub fn default_tuning() -> Tuning {
    use clap::Parser;
    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        t: Tuning,
    }
    Wrap::parse_from(["demo"]).t
}
