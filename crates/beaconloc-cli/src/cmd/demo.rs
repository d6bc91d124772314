//! `beaconloc demo`: the thesis's lab simulated and every method compared,
//! with no files needed.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use beaconloc::pipeline::{Calibrate, Method};
use beaconloc::pipeline::metrics;
use beaconloc::{sim, FilterSpec, PathLossModel};

use super::common::{self, FilterList, Tuning};
use super::simulate;
use crate::table;

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Seed of the simulation and of the particle filter.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also write the scenario, poses.csv and the evaluation to this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub force: crate::cmd::common::ForceArg,
    /// Print the evaluation as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `beaconloc demo`: `locate`'s defaults with the demo's seed.
pub fn run(a: DemoArgs) -> Result<()> {
    let (s, truth) = simulate::simulate_preset("thesis-lab", a.seed)?;
    let lab = sim::thesis_lab();
    let tuning = Tuning { seed: a.seed, ..Tuning::default() };
    eprintln!("beaconloc demo: the thesis's lab (experiment 5.5), simulated with seed {}", a.seed);
    let configs = tuning.locate_configs(&FilterList(vec![FilterSpec::default()]))?;
    let models = common::models_for(&s, tuning.models()?);
    let mut poses = common::run_all(&s, &Method::all(), &configs, &models)?;
    // The thesis's hand-tuned model (a = 50, b = 50) for every beacon.
    let hand = PathLossModel::from_thesis_ab(50.0, 50.0)?;
    let hand_models = common::models_for(&s, (Calibrate::None, hand, true));
    for mut p in common::run_all(&s, &[Method::Trilateration(beaconloc::fix::trilat::Solver::GaussNewton)], &configs, &hand_models)? {
        p.method = format!("{}_hand-tuned-50-50", p.method);
        poses.push(p);
    }
    let results = metrics::evaluate(&s.truth, &poses);
    if let Some(dir) = &a.out {
        crate::cmd::common::check_out_dir(dir, &[], a.force.force)?;
        let from = simulate::Provenance { name: "thesis-lab", preset: Some("thesis-lab"), seed: a.seed, description: None };
        simulate::write(dir, &s, &lab, &truth, &from)?;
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
