//! `beaconloc experiment NAME --out DIR [--seed N]`: the thesis's chapter-5
//! experiments on simulated data, each into a report folder (CSV, PNG and
//! SVG plots, report.md); `all` runs every one into subfolders.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::builder::PossibleValuesParser;
use clap::Args;

#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// Experiment: rssi-variability (thesis 5.2), rssi-vs-distance (5.3),
    /// filters (5.4), localization (5.5), kidnapped (5.6), or all.
    #[arg(value_parser = PossibleValuesParser::new(beaconloc_experiments::names()))]
    pub name: String,
    /// Report folder (created; one that holds files needs --force, and
    /// then files of the same names in it are replaced).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub force: crate::cmd::common::ForceArg,
    /// Seed of the simulations (and of the particle filter); the same seed
    /// gives byte-identical files.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A few seeds of the many-run experiments (kidnapped): a smoke test in
    /// seconds, numbers too noisy to quote.
    #[arg(long)]
    pub quick: bool,
}

/// Runs `beaconloc experiment`.
pub fn run(a: ExperimentArgs) -> Result<()> {
    crate::cmd::common::check_out_dir(&a.out, &[], a.force.force)?;
    let started = Instant::now();
    let mut t = Instant::now();
    let scale = if a.quick { beaconloc_experiments::Scale::Quick } else { beaconloc_experiments::Scale::Full };
    let outcomes = beaconloc_experiments::run_scaled_observed(&a.name, a.seed, &a.out, scale, &mut |name, done| {
        if done {
            eprintln!("{name}: done in {:.1} s", t.elapsed().as_secs_f64());
        } else {
            t = Instant::now();
            eprintln!("{name}: running");
        }
    })
    .with_context(|| format!("experiment {} into {}", a.name, a.out.display()))?;
    for o in &outcomes {
        println!("{}", o.title);
        for (k, v) in &o.headline {
            println!("  {k}: {v}");
        }
    }
    // `all` also writes the top-level report.md.
    let files: usize = outcomes.iter().map(|o| o.files.len()).sum::<usize>() + usize::from(a.name == "all");
    eprintln!("wrote {files} files under {} in {:.1} s", a.out.display(), started.elapsed().as_secs_f64());
    Ok(())
}

#[cfg(test)]
mod tests {
    use beaconloc::FilterSpec;

    #[test]
    fn experiments_run_the_pipeline_with_the_locate_defaults() {
        let cli = crate::cmd::common::Tuning::default().locate_config(FilterSpec::default()).unwrap();
        let ours = beaconloc_experiments::setup::locate_config(FilterSpec::default(), 0).unwrap();
        assert_eq!(cli, ours);
    }
}
