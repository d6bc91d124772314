//! A scenario folder written and read back: simulate the thesis's lab,
//! write it as CSV files (with its map) into a temporary folder, read the
//! folder back and check that nothing changed on the way.
//!
//! Run with `cargo run --release -p beaconloc-io --example roundtrip`.

use std::error::Error;

use beaconloc::sim;

fn main() -> Result<(), Box<dyn Error>> {
    let cfg = sim::thesis_lab();
    let (scenario, _) = sim::simulate(&cfg, &cfg.odometry_noise()?, &mut beaconloc::seeded_rng(7))?;

    let dir = tempfile::tempdir()?;
    beaconloc_io::write_scenario(dir.path(), &scenario)?;
    beaconloc_io::write_map(dir.path(), "map", &cfg.map_grid()?)?;

    let (back, report) = beaconloc_io::read_scenario(dir.path())?;
    let map = beaconloc_io::read_scenario_map(dir.path())?.ok_or("map.yaml was not found")?;
    println!(
        "{} beacons, {} RSSI rows, {} odometry rows, {} truth rows, map {} x {} cells",
        back.beacons.len(),
        back.rssi.len(),
        back.odom.len(),
        back.truth.len(),
        map.width(),
        map.height()
    );
    println!("{report}");
    // Numbers are written as the shortest text that parses back to the same value.
    println!("identical after the round trip: {}", back == scenario);
    Ok(())
}
