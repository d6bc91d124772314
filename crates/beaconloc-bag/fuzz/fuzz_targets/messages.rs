//! Arbitrary bytes as each message the node and the bag readers decode, in
//! CDR (ROS 2) and in the ROS 1 layout: an error or a message, never a
//! panic or an allocation sized by a garbage length.
#![no_main]

use beaconloc_bag::cdr;
use beaconloc_bag::msg::beaconloc_msgs::{BeaconMap, LocationTag};
use beaconloc_bag::msg::geometry_msgs::{PoseStamped, PoseWithCovarianceStamped};
use beaconloc_bag::msg::nav_msgs::{OccupancyGrid, Odometry};
use beaconloc_bag::msg::sensor_msgs::LaserScan;
use beaconloc_bag::msg::tf2_msgs::TFMessage;
use beaconloc_bag::ros1::FromRos1;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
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
});
