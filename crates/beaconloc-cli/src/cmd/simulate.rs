//! `beaconloc simulate`: a scenario folder from a preset or a
//! configuration file.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::builder::PossibleValuesParser;
use clap::Args;

use beaconloc::sim::{self, SimConfig, SimTruth, PRESETS};
use beaconloc::Scenario;

use super::common::usage;

#[derive(Debug, Args)]
#[command(after_help = presets_help())]
pub struct SimulateArgs {
    /// Preset to simulate (see the list below and --list-presets).
    #[arg(long, conflicts_with = "config", value_parser = PossibleValuesParser::new(PRESETS.iter().map(|p| p.name)), hide_possible_values = true)]
    pub preset: Option<String>,
    /// Simulator configuration file (YAML; see examples/sim-config.yaml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Output scenario folder (created; one that holds files needs --force).
    #[arg(long, required_unless_present = "list_presets")]
    pub out: Option<PathBuf>,
    /// Seed of the channel, the noise and the odometry.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print the presets and exit.
    #[arg(long)]
    pub list_presets: bool,
    #[command(flatten)]
    pub force: crate::cmd::common::ForceArg,
}

fn presets_help() -> String {
    let mut s = String::from("Presets:\n");
    for p in PRESETS {
        s.push_str(&format!("  {:<16} {}\n", p.name, p.summary));
    }
    s
}

fn valid_names() -> String {
    PRESETS.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
}

/// The configuration of preset `name`; an unknown name is a usage error
/// listing the valid ones.
pub fn preset_config(name: &str) -> Result<SimConfig> {
    sim::preset(name).map_err(|_| usage(format!("--preset `{name}` (valid: {})", valid_names())))
}

/// Simulates `cfg` with `seed`, with the thesis odometry model of
/// `cfg.odometry`.
pub fn run_config(cfg: &SimConfig, seed: u64) -> Result<(Scenario, SimTruth)> {
    let noise = cfg.odometry_noise()?;
    let mut rng = beaconloc::seeded_rng(seed);
    Ok(sim::simulate(cfg, &noise, &mut rng)?)
}

/// Simulates preset `name` with `seed` (what `simulate --preset` runs).
pub fn simulate_preset(name: &str, seed: u64) -> Result<(Scenario, SimTruth)> {
    run_config(&preset_config(name)?, seed)
}

/// scenario.yaml's common keys for a simulated scenario: what made it, and
/// where the robot was parked (for `evaluate --static-only`).
pub fn sim_meta(name: &str, seed: u64, truth: &SimTruth) -> beaconloc_io::ScenarioMeta {
    beaconloc_io::ScenarioMeta {
        name: Some(name.to_string()),
        description: Some(format!(
            "simulated by beaconloc {} ({name}, seed {seed}): {} of {} advertisements received ({} in scan gaps, {} lost, {} below the floor)",
            env!("CARGO_PKG_VERSION"),
            truth.received,
            truth.advertisements,
            truth.missed_in_scan_gaps,
            truth.lost,
            truth.below_floor
        )),
        seed: Some(seed),
        static_intervals: truth.parked.iter().map(|&(t0, t1, p)| vec![t0, t1, p.x, p.y]).collect(),
    }
}

/// Where a simulated scenario came from, for its scenario.yaml.
pub struct Provenance<'a> {
    /// The scenario's name.
    pub name: &'a str,
    /// The preset, or the configuration file's base preset.
    pub preset: Option<&'a str>,
    /// The seed.
    pub seed: u64,
    /// The configuration file's description.
    pub description: Option<&'a str>,
}

/// Writes a simulated scenario and its scenario.yaml (common and simulator keys).
pub fn write(dir: &std::path::Path, s: &Scenario, cfg: &SimConfig, truth: &SimTruth, from: &Provenance) -> Result<()> {
    beaconloc_io::write_scenario(dir, s).with_context(|| format!("writing {}", dir.display()))?;
    let mut meta = sim_meta(from.name, from.seed, truth);
    if let (Some(d), Some(m)) = (from.description, meta.description.as_mut()) {
        *m = format!("{d}\n{m}");
    }
    let simmeta = beaconloc_io::SimMeta::from_sim(cfg, truth, from.preset);
    beaconloc_io::write_sim_meta(dir, &meta, &simmeta)?;
    if cfg.laser.is_some() {
        // A laser localizer needs the map a mapping run would have made.
        let grid = cfg.map_grid()?;
        beaconloc_io::write_map(dir, "map", &grid).with_context(|| format!("writing the map into {}", dir.display()))?;
    }
    Ok(())
}

/// Runs `beaconloc simulate`.
pub fn run(a: SimulateArgs) -> Result<()> {
    if a.list_presets {
        print!("{}", presets_help());
        return Ok(());
    }
    let Some(out) = a.out else {
        return Err(usage("--out DIR is required"));
    };
    let (cfg, name, preset, description) = match (&a.preset, &a.config) {
        (Some(p), None) => (preset_config(p)?, p.clone(), Some(p.clone()), None),
        (None, Some(f)) => {
            let file = beaconloc_io::read_sim_config(f).with_context(|| format!("reading simulator configuration {}", f.display()))?;
            (file.config, file.name, file.preset, file.description)
        }
        (None, None) => {
            return Err(usage(format!("give --preset NAME (valid: {}) or --config FILE", valid_names())))
        }
        (Some(_), Some(_)) => return Err(usage("--preset and --config exclude each other")),
    };
    let inputs: Vec<&std::path::Path> = a.config.as_deref().into_iter().collect();
    crate::cmd::common::check_out_dir(&out, &inputs, a.force.force)?;
    let (s, truth) = run_config(&cfg, a.seed)?;
    let from = Provenance { name: &name, preset: preset.as_deref(), seed: a.seed, description: description.as_deref() };
    write(&out, &s, &cfg, &truth, &from)?;
    eprintln!(
        "wrote {}: {} beacons, {} of {} advertisements received, {} truth rows, {} odometry rows, {} calibration rows, {} fingerprint rows{}{}",
        out.display(),
        s.beacons.len(),
        truth.received,
        truth.advertisements,
        s.truth.len(),
        s.odom.len(),
        s.calibration.len(),
        s.fingerprints.len(),
        if s.scans.is_empty() { String::new() } else { format!(", {} laser sweeps and map.yaml", s.scans.len()) },
        if truth.kidnaps.is_empty() {
            String::new()
        } else {
            format!(", kidnapped at t = {}", truth.kidnaps.iter().map(|k| format!("{:.1} s", k.t_s)).collect::<Vec<_>>().join(", "))
        }
    );
    Ok(())
}
