//! A scenario in, poses out: simulate the thesis's lab (section 5.5), run
//! the particle filter over it as `beaconloc locate` does, and score the
//! poses against the ground truth.
//!
//! Run with `cargo run --release -p beaconloc --example locate_lab`.

use beaconloc::pipeline::{self, resolve_models, Calibrate, LocateConfig, Method};
use beaconloc::pipeline::metrics;
use beaconloc::{sim, PathLossModel};

fn main() -> Result<(), beaconloc::Error> {
    // The simulated lab: beacons A, B, C, a robot parked at 11 points, seed 1.
    let cfg = sim::thesis_lab();
    let (scenario, _) = sim::simulate(&cfg, &cfg.odometry_noise()?, &mut beaconloc::seeded_rng(1))?;

    // Each beacon's path-loss model, fitted from the scenario's calibration survey.
    let fallback = PathLossModel::new(-59.0, 2.0)?;
    let models: Vec<PathLossModel> =
        resolve_models(&scenario, fallback, Calibrate::PerBeacon).into_iter().map(|(m, _)| m).collect();

    // The particle filter over the RSSI and odometry, then the poses scored.
    let (poses, _) = pipeline::locate(&scenario, Method::ParticleFilter, &models, &LocateConfig::default(), &mut ())?;
    for (method, eval) in metrics::evaluate(&scenario.truth, &poses) {
        if let Some(s) = eval.stats {
            println!("{method}: {} poses, mean error {:.2} m, p90 {:.2} m", poses.len(), s.mean_m, s.p90_m);
        }
    }
    Ok(())
}
