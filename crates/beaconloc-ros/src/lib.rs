//! # beaconloc-ros: the ROS 2 node, without a ROS install
//!
//! The thesis's nodes (section 4.2: beacon_listener's `location_tag`,
//! rssi2distance's `distances/<filter>`, the localizer's `bl_pose`,
//! beacon_tf_publisher's tf) as one node under `<robot>/beacon_localization`,
//! around the same [`beaconloc::pipeline::online::OnlineLocator`] that `beaconloc
//! locate` runs.
//!
//! - [`params`]: the ROS 2 YAML parameter file, validated.
//! - [`map`]: a scenario's `map.yaml` (read by `beaconloc_io`) as a
//!   `nav_msgs/OccupancyGrid`.
//! - [`core`]: the node without transport (samples in, messages out).
//! - [`lifecycle`]: the managed-node state machine.
//! - [`fused`]: `localizer: fused`, the laser + BLE localizer as a drop-in
//!   for nav2_amcl.
//! - [`node`]: the loop (replay or live), topics and QoS, and the [`node::Sink`]s:
//!   memory, MCAP recording.
//! - `dds` (cargo feature `dds`): publishers and subscriptions over DDS with
//!   `ros2-client` on RustDDS, interoperable with ROS 2 (Humble and later).
//! - `foxglove` (cargo feature `foxglove`): the same messages served over
//!   the Foxglove WebSocket protocol.
//!
//! Without features the crate builds with no network dependency, so the
//! node's logic is tested everywhere.
#![deny(missing_docs)]

pub mod core;
#[cfg(feature = "dds")]
pub mod dds;
mod error;
pub mod fused;
pub mod lifecycle;
#[cfg(feature = "foxglove")]
pub mod foxglove;
pub mod map;
pub mod node;
pub mod params;

pub use error::{NodeError, Result};
