//! `beaconloc evaluate`: poses.csv scored against the scenario's truth.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;

use beaconloc::pipeline::metrics;

use super::common::{self, usage};
use crate::table;

#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// Scenario folder with truth.csv.
    pub scenario: PathBuf,
    /// poses.csv to score.
    pub poses: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Ignore estimates before this time, s (e.g. the filter's start-up).
    #[arg(long, allow_hyphen_values = true)]
    pub t_min: Option<f64>,
    /// Score only estimates inside scenario.yaml's `static_intervals`
    /// (the robot parked at a measurement point, as in thesis 5.5).
    #[arg(long)]
    pub static_only: bool,
}

/// Runs `beaconloc evaluate`.
pub fn run(a: EvaluateArgs) -> Result<()> {
    let s = common::load(&a.scenario)?;
    if s.truth.is_empty() {
        bail!("{}: truth.csv is missing or empty; evaluation needs ground truth", a.scenario.display());
    }
    let mut poses = beaconloc_io::read_poses(&a.poses).with_context(|| format!("reading {}", a.poses.display()))?;
    if let Some(t_min) = a.t_min {
        if !t_min.is_finite() {
            return Err(usage(format!("--t-min {t_min} must be finite")));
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
