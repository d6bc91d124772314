//! # beaconloc-bag: ROS messages and bag files, without a ROS install
//!
//! - [`msg`]: the ROS message types the system uses (`std_msgs`,
//!   `geometry_msgs`, `nav_msgs`, `sensor_msgs/LaserScan`, `tf2_msgs`, `visualization_msgs` and this
//!   project's `beaconloc_msgs`) as serde structs, with their `.msg`
//!   definitions and the concatenated schema text of rosbag2 / MCAP.
//! - [`cdr`]: ROS 2 CDR with the encapsulation header; [`ros1`]: the ROS 1
//!   layout of the messages a scenario needs.
//! - [`read`]: MCAP, rosbag2 (sqlite3 or MCAP storage) and ROS 1 `.bag`
//!   (format 2.0) into one list of messages; [`write`](mod@write): MCAP in the ROS 2
//!   profile.
//! - [`convert`]: bags to [`beaconloc::Scenario`] and back; [`laser`]:
//!   `sensor_msgs/LaserScan`, laser mounts from `/tf_static` and
//!   `amcl_pose` to and from the core types.
//!
//! Cross-checked in tests against independent Python implementations
//! (`rosbags`, `mcap`, `mcap-ros2-support`): they read our bags with their
//! own type definitions, and we read theirs.
//!
//! ```no_run
//! use beaconloc_bag::{convert, read::Bag};
//! let bag = Bag::open(std::path::Path::new("run.mcap"))?;
//! let (scenario, report, _) = convert::scenario_from_bag(&bag, &convert::Topics::default(), None)?;
//! eprintln!("{report}{} advertisements", scenario.rssi.len());
//! # Ok::<(), beaconloc_bag::BagError>(())
//! ```
#![deny(missing_docs)]

pub mod cdr;
pub mod convert;
mod error;
pub mod laser;
pub mod msg;
pub mod read;
pub mod ros1;
pub mod ros1_bag;
pub mod write;

pub use error::{BagError, Result};
