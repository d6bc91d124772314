//! The world the robot lives in, as every localizer and the simulator see
//! it: geometry and frames, beacons, the in-memory scenario, occupancy
//! grids, the laser's geometry and scans, and floor plans with the
//! [`Obstacles`] trait through which walls attenuate radio.
//!
//! Nothing here estimates or simulates anything: the localizers
//! ([`crate::pf`], [`crate::amcl`]) and the simulator ([`crate::sim`]) both
//! depend on this module, never on each other.

pub mod beacon;
pub mod floorplan;
pub mod geometry;
pub mod grid;
pub mod laser;
pub mod scenario;

pub use beacon::{Beacon, BeaconId};
pub use floorplan::{Door, FloorPlan, Material, NoObstacles, Obstacles, Room, Side, Wall};
pub use geometry::{wrap_angle, Cov2, Point2, Pose2};
pub use grid::{Cell, OccupancyGrid};
pub use laser::{LaserScan, LaserSpec};
pub use scenario::{CalibrationSample, FingerprintRow, OdomSample, PoseEstimate, RssiSample, Scenario, TruthSample};
