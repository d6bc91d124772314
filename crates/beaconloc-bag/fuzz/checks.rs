//! What the fuzz targets check, shared with the ordinary test suite
//! (`tests/fuzz_smoke.rs` includes this file): one definition, run by
//! libFuzzer for millions of inputs and by `cargo test` for thousands.

use std::path::Path;

use beaconloc_bag::cdr;
use beaconloc_bag::msg::beaconloc_msgs::{BeaconMap, LocationTag};
use beaconloc_bag::msg::geometry_msgs::{PoseStamped, PoseWithCovarianceStamped};
use beaconloc_bag::msg::nav_msgs::{OccupancyGrid, Odometry};
use beaconloc_bag::msg::sensor_msgs::LaserScan;
use beaconloc_bag::msg::tf2_msgs::TFMessage;
use beaconloc_bag::read::{rosbag2_file_names, Bag, ReadOptions};
use beaconloc_bag::ros1::FromRos1;

/// Bytes as an MCAP file, CRC checks on and off: nothing may panic, abort
/// or allocate without bound; a bag that reads has its messages in time
/// order.
pub fn mcap(data: &[u8]) {
    for check_crc in [true, false] {
        if let Ok(bag) = Bag::from_mcap_bytes(data, Path::new("fuzz.mcap"), ReadOptions { check_crc }) {
            assert!(bag.messages.windows(2).all(|w| w[0].log_time_ns <= w[1].log_time_ns));
        }
    }
}

/// Bytes as each message the node and the bag readers decode, in CDR
/// (ROS 2) and in the ROS 1 layout: an error or a message, never a panic.
pub fn messages(data: &[u8]) {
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

/// Bytes as a ROS 1 bag (a valid magic line put in front half the time,
/// so the fuzzer reaches the records): an error or a bag in time order.
pub fn ros1(data: &[u8]) {
    let with_magic = [beaconloc_bag::ros1_bag::MAGIC, data].concat();
    for bytes in [data, &with_magic[..]] {
        if let Ok(bag) = Bag::from_ros1_bytes(bytes, Path::new("fuzz.bag")) {
            assert!(bag.messages.windows(2).all(|w| w[0].log_time_ns <= w[1].log_time_ns));
            for m in &bag.messages {
                let _ = m.decode::<LocationTag>();
                let _ = m.decode::<Odometry>();
            }
        }
    }
}

/// Text as a rosbag2 metadata.yaml: an error or names of files inside the
/// bag folder.
pub fn rosbag2_metadata(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(names) = rosbag2_file_names(text, Path::new("metadata.yaml")) {
        for n in names {
            assert!(!n.is_empty() && !Path::new(&n).is_absolute() && !n.split('/').any(|c| c == ".."), "{n}");
        }
    }
}
