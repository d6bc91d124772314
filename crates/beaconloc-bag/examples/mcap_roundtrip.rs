//! A scenario through a ROS 2 bag and back, without ROS: simulate the
//! thesis's lab, write it as MCAP (beacon map, `location_tag`
//! advertisements, odometry, ground truth), open the bag, count its
//! messages per topic and read the scenario back out of it.
//!
//! Run with `cargo run --release -p beaconloc-bag --example mcap_roundtrip`.

use std::error::Error;

use beaconloc::sim;
use beaconloc_bag::convert::{self, Topics};
use beaconloc_bag::read::Bag;

fn main() -> Result<(), Box<dyn Error>> {
    let cfg = sim::thesis_lab();
    let (scenario, _) = sim::simulate(&cfg, &cfg.odometry_noise()?, &mut beaconloc::seeded_rng(3))?;

    let dir = tempfile::tempdir()?;
    let path = dir.path().join("lab.mcap");
    let topics = Topics::default();
    convert::write_scenario_mcap(&path, &scenario, &topics, &[])?;

    let bag = Bag::open(&path)?;
    println!("{}: {} messages, {} bytes", path.file_name().unwrap_or_default().to_string_lossy(), bag.messages.len(), std::fs::metadata(&path)?.len());
    for (topic, (type_name, n)) in bag.topics() {
        println!("  {topic:<36} {type_name:<32} {n}");
    }
    let (back, report, _) = convert::scenario_from_bag(&bag, &topics, None)?;
    print!("{report}");
    println!(
        "back: {} beacons, {} advertisements ({} written), {} odometry, {} truth",
        back.beacons.len(),
        back.rssi.len(),
        scenario.rssi.len(),
        back.odom.len(),
        back.truth.len()
    );
    Ok(())
}
