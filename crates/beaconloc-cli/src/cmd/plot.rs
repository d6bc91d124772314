//! `beaconloc plot`: a scenario and a poses file as one figure: the map,
//! walls and beacons, each method's track against the truth, and the
//! position error over time (`beaconloc_experiments::track`).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;

use beaconloc_experiments::track::{write_track_plot, TrackPlot};

use super::common;

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Scenario folder (beacons.csv; truth.csv, map.yaml and the walls of
    /// scenario.yaml are drawn when present).
    pub scenario: PathBuf,
    /// Poses to draw, as `locate` writes them [default: SCENARIO/poses.csv].
    #[arg(long, value_name = "POSES.csv")]
    pub poses: Option<PathBuf>,
    /// Draw only these methods (labels of poses.csv such as `pf_ab`;
    /// repeatable or comma separated) [default: every method in the file].
    #[arg(long, value_name = "LABEL", value_delimiter = ',')]
    pub method: Vec<String>,
    /// The figure; `.png` or `.svg` chooses the format [default: SCENARIO/plot.png].
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub force: crate::cmd::common::ForceArg,
}

/// Runs `beaconloc plot`.
pub fn run(a: PlotArgs) -> Result<()> {
    let s = common::load(&a.scenario)?;
    let poses_path = a.poses.clone().unwrap_or_else(|| a.scenario.join("poses.csv"));
    let mut poses = beaconloc_io::read_poses(&poses_path).with_context(|| format!("reading {}", poses_path.display()))?;
    if !a.method.is_empty() {
        let known: Vec<String> = labels(&poses);
        if let Some(m) = a.method.iter().find(|m| !known.contains(m)) {
            bail!("--method {m}: not in {} (it has: {})", poses_path.display(), known.join(", "));
        }
        poses.retain(|p| a.method.contains(&p.method));
    }
    let map = beaconloc_io::read_scenario_map(&a.scenario)?;
    let walls: Vec<(f64, f64, f64, f64)> = match beaconloc_io::read_sim_meta(&a.scenario)? {
        Some(meta) => meta.walls.iter().map(|w| (w[0], w[1], w[2], w[3])).collect(),
        None => Vec::new(),
    };
    let out = a.out.clone().unwrap_or_else(|| a.scenario.join("plot.png"));
    crate::cmd::common::check_out_file(&out, &[&a.scenario], a.force.force)?;
    let plot = TrackPlot { scenario: &s, map: map.as_ref(), walls: &walls, poses: &poses };
    let summary = write_track_plot(&plot, &out).with_context(|| format!("plotting {}", out.display()))?;
    for m in &summary.methods {
        match m.error {
            Some(e) => eprintln!("{}: {} estimates, mean error {:.2} m, p90 {:.2} m", m.label, m.poses, e.mean_m, e.p90_m),
            None => eprintln!("{}: {} estimates (no truth to score against)", m.label, m.poses),
        }
    }
    if summary.off_plot > 0 {
        eprintln!("{} estimates fall outside the drawn area (counted in the errors, not drawn)", summary.off_plot);
    }
    eprintln!("wrote {}", out.display());
    Ok(())
}

/// The method labels of `poses`, in order of first appearance.
fn labels(poses: &[beaconloc::PoseEstimate]) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for p in poses {
        if !v.contains(&p.method) {
            v.push(p.method.clone());
        }
    }
    v
}
