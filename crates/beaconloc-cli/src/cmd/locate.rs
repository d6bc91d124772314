//! `beaconloc locate`: poses from a scenario folder (or a bag), every
//! method and filter asked for, into one poses.csv.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use beaconloc::pipeline::Method;

use super::common::{self, usage, BagArgs, FilterList, MethodList, Tuning};

#[derive(Debug, Args)]
pub struct LocateArgs {
    /// Scenario folder, or a bag (MCAP file, rosbag2 folder, ROS 1 .bag).
    pub scenario: PathBuf,
    /// Methods, comma separated: trilat (= trilat-gn), trilat-linear,
    /// trilat-gn, trilat-lm, trilat-lbfgs, knn (= knn3), knnK, wknn, wknnK,
    /// pf, or all.
    #[arg(long, default_value = "all")]
    pub method: MethodList,
    /// RSSI filters, comma separated: recent, ma (= moving-average:5), maN,
    /// moving-average:N, ab (= alpha-beta:0.35:0.02), alpha-beta:A:B,
    /// kalman, kalman:Q:R.
    #[arg(long, default_value = "ab")]
    pub filter: FilterList,
    /// Output poses.csv (default: SCENARIO/poses.csv, or BAG.poses.csv beside a bag).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Occupancy grid (ROS map_server YAML, e.g. SCENARIO/map.yaml): particles
    /// of the particle filter cannot cross or enter non-free cells.
    #[arg(long, value_name = "MAP.yaml")]
    pub map: Option<PathBuf>,
    /// Use the walls listed in SCENARIO/scenario.yaml (`walls`: rows
    /// `[x1, y1, x2, y2, attenuation_db]`, written by `simulate`) in the
    /// particle filter's RSSI likelihood: a beacon behind a wall is expected
    /// weaker by the wall's attenuation.
    #[arg(long)]
    pub walls: bool,
    /// The particle filter's measurement model: `auto` uses
    /// SCENARIO/radiomap.csv when there is one, else fits a radio map on
    /// SCENARIO/fingerprints.csv and keeps it if it predicts held-out survey
    /// readings better than path loss (stderr says which was chosen);
    /// `off` always uses path loss; a file path uses that radio map.
    #[arg(long, value_name = "auto|off|FILE", default_value = "auto")]
    pub radio_map: String,
    #[command(flatten)]
    pub tuning: Tuning,
    /// SCENARIO may also be a bag (MCAP file, rosbag2 folder, ROS 1 .bag).
    #[command(flatten)]
    pub bag: BagArgs,
    #[command(flatten)]
    pub force: common::ForceArg,
}

/// Runs `beaconloc locate`.
pub fn run(a: LocateArgs) -> Result<()> {
    // Settings first: a typo in a flag should not wait for a large folder to load.
    let mut configs = a.tuning.locate_configs(&a.filter)?;
    let choice = a.tuning.models()?;
    if let Some(map) = &a.map {
        common::attach_map(&mut configs, map)?;
    }
    let out = a.out.clone().unwrap_or_else(|| common::default_poses_path(&a.scenario));
    let radio_map_input = a.scenario.join(beaconloc_io::RADIOMAP_FILE);
    let inputs: Vec<&Path> = [Some(a.scenario.as_path()), a.map.as_deref(), Some(radio_map_input.as_path())].into_iter().flatten().collect();
    common::check_out_file(&out, &inputs, a.force.force)?;
    let s = match common::load_if_bag(&a.scenario, &a.bag)? {
        Some(s) => s,
        None => common::load(&a.scenario)?,
    };
    if a.walls {
        let plan = std::sync::Arc::new(common::walls_of(&a.scenario)?);
        for c in &mut configs {
            c.pf.walls = Some(plan.clone());
            c.validate().map_err(|e| usage(format!("--walls: {e}")))?;
        }
    }
    let models = common::models_for(&s, choice);
    if a.method.0.contains(&Method::ParticleFilter) {
        if a.walls {
            if a.radio_map != "auto" && a.radio_map != "off" {
                return Err(usage("--walls and --radio-map FILE: a radio map already holds the walls; give one of them"));
            }
            eprintln!("measurement model: path loss through the walls (--walls)");
        } else if let Some(map) = common::radio_map_for(&a.scenario, &a.radio_map, &s, &models, &configs[0])? {
            for c in &mut configs {
                c.pf.radio_map = Some(map.clone());
            }
        }
    }
    let poses = common::run_all(&s, &a.method.0, &configs, &models)?;
    beaconloc_io::write_poses(&out, &poses).with_context(|| format!("writing {}", out.display()))?;
    eprintln!("wrote {}: {} rows", out.display(), poses.len());
    Ok(())
}
