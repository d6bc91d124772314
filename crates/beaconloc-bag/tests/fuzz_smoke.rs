//! The fuzz targets' checks (fuzz/fuzz_targets) as a quick deterministic
//! run in the ordinary test suite: the regression inputs the fuzzer found,
//! and a few thousand mutations of a real MCAP and of real messages. The
//! long runs are `cargo fuzz run -s none -O mcap` and `... messages`
//! (docs/bad-input.md gives their counts).

use std::path::Path;

use beaconloc_bag::cdr;
use beaconloc_bag::convert::{write_scenario_mcap, Topics};
use beaconloc_bag::msg::beaconloc_msgs::{BeaconMap, LocationTag};
use beaconloc_bag::msg::geometry_msgs::{PoseStamped, PoseWithCovarianceStamped};
use beaconloc_bag::msg::nav_msgs::{OccupancyGrid, Odometry};
use beaconloc_bag::msg::sensor_msgs::LaserScan;
use beaconloc_bag::msg::tf2_msgs::TFMessage;
use beaconloc_bag::read::{Bag, ReadOptions};
use beaconloc_bag::ros1::FromRos1;
use rand::{Rng, SeedableRng};

fn mcap_target(data: &[u8]) {
    for check_crc in [true, false] {
        if let Ok(bag) = Bag::from_mcap_bytes(data, Path::new("smoke.mcap"), ReadOptions { check_crc }) {
            assert!(bag.messages.windows(2).all(|w| w[0].log_time_ns <= w[1].log_time_ns));
        }
    }
}

fn messages_target(data: &[u8]) {
    let _ = cdr::decode::<LocationTag>(data);
    let _ = cdr::decode::<BeaconMap>(data);
    let _ = cdr::decode::<Odometry>(data);
    let _ = cdr::decode::<OccupancyGrid>(data);
    let _ = cdr::decode::<LaserScan>(data);
    let _ = cdr::decode::<TFMessage>(data);
    let _ = cdr::decode::<PoseStamped>(data);
    let _ = cdr::decode::<PoseWithCovarianceStamped>(data);
    let _ = LocationTag::from_ros1(data);
    let _ = BeaconMap::from_ros1(data);
    let _ = Odometry::from_ros1(data);
    let _ = LaserScan::from_ros1(data);
    let _ = TFMessage::from_ros1(data);
    let _ = PoseStamped::from_ros1(data);
    let _ = PoseWithCovarianceStamped::from_ros1(data);
}

/// `seed` with 1-8 random bytes changed, inserted or removed.
fn mutate(seed: &[u8], rng: &mut impl Rng) -> Vec<u8> {
    let mut v = seed.to_vec();
    for _ in 0..rng.random_range(1..=8) {
        let at = rng.random_range(0..v.len().max(1));
        match rng.random_range(0..3) {
            0 if !v.is_empty() => v[at] = rng.random(),
            1 => v.insert(at.min(v.len()), rng.random()),
            _ if !v.is_empty() => {
                v.remove(at);
            }
            _ => {}
        }
    }
    v
}

#[test]
fn the_fuzzers_findings_and_thousands_of_mutations_are_errors_not_panics() {
    let regressions = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions/mcap");
    for e in std::fs::read_dir(&regressions).unwrap() {
        mcap_target(&std::fs::read(e.unwrap().path()).unwrap());
    }
    // A real MCAP: the example scenario's first seconds.
    let (mut s, _) = beaconloc_io::read_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/example-scenario")).unwrap();
    s.rssi.retain(|r| r.t_s < 5.0);
    s.odom.retain(|o| o.t_s < 5.0);
    s.truth.retain(|t| t.t_s < 5.0);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.mcap");
    write_scenario_mcap(&path, &s, &Topics::default(), &[]).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert!(Bag::from_mcap_bytes(&bytes, &path, ReadOptions::default()).is_ok());
    let bag = Bag::open(&path).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(15);
    for _ in 0..2000 {
        mcap_target(&mutate(&bytes, &mut rng));
    }
    for m in bag.messages.iter().take(20) {
        for _ in 0..200 {
            messages_target(&mutate(&m.data, &mut rng));
        }
    }
}
