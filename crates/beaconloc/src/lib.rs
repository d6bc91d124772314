//! # beaconloc: indoor robot localization from BLE beacon RSSI
//!
//! The pure-algorithm core of the project: no files, sockets, async or logger
//! backend. Adapters (scenario CSV folders, BlueZ, ROS 2, the CLI) live in
//! other crates and convert to and from the types defined here.
//!
//! The pipeline follows the 2017 thesis "System lokalizacji robota mobilnego w
//! pomieszczeniu zamkniętym na podstawie siły sygnału radiowego":
//! per-beacon RSSI filter ([`rssi::filter`], thesis eq. 4.1-4.5) -> range through the
//! log-distance path-loss model ([`rssi::pathloss`], eq. 2.9-2.12) -> position by
//! trilateration ([`fix::trilat`], eq. 3.2-3.9), fingerprinting ([`fix::fingerprint`],
//! section 3.1) or a particle filter fusing odometry ([`pf`], eq. 3.10-3.28).
//!
//! Randomness is always passed in (`&mut impl Rng`); the same seed gives the
//! same output on every machine.
//!
//! # Where things live
//! - [`world`]: geometry and frames, beacons, the in-memory scenario,
//!   occupancy grids, laser scans, floor plans and the [`world::Obstacles`]
//!   trait.
//! - [`rssi`]: per-beacon filters, the path-loss model, calibration.
//! - [`fix`]: one-shot fixes: trilateration, fingerprinting (k-NN).
//! - [`pf`]: the particle filter: particles, motion and measurement models,
//!   resampling, estimates, map and wall constraints.
//! - [`amcl`]: laser Monte Carlo localization (nav2_amcl's features), the
//!   laser + BLE fused localizer and the AMCL supervisor.
//! - [`radiomap`]: per-beacon RSSI mean, spread and detection probability
//!   over the building, learned from a survey or the robot's own drives
//!   (Gaussian-process residual over the path-loss prior), on a grid.
//! - [`pipeline`]: settings and defaults ([`pipeline::LocateConfig`]), the
//!   one BLE measurement-model factory, the streaming
//!   [`pipeline::OnlineLocator`], the offline loop and accuracy metrics.
//! - [`sim`]: the simulator (radio channel, routes, laser, presets); it
//!   implements the world's traits and is never imported to localize.
//! - [`choice`]: named settings shared by the CLI and the ROS 2 node.
//!
//! # Example
//! ```
//! use beaconloc::pipeline::{locate, resolve_models, Calibrate, LocateConfig, Method};
//! use beaconloc::sim::{simulate, thesis_lab};
//! use beaconloc::{pf::ThesisOdometry, pf::motion::THESIS_ALPHA, seeded_rng, PathLossModel};
//!
//! let (scenario, _) = simulate(&thesis_lab(), &ThesisOdometry::new(THESIS_ALPHA).unwrap(), &mut seeded_rng(1)).unwrap();
//! let models: Vec<PathLossModel> = resolve_models(&scenario, PathLossModel::DEFAULT, Calibrate::PerBeacon)
//!     .into_iter()
//!     .map(|(m, _)| m)
//!     .collect();
//! let (poses, _stats) = locate(&scenario, Method::ParticleFilter, &models, &LocateConfig::default(), &mut ()).unwrap();
//! assert!(!poses.is_empty());
//! ```
#![deny(missing_docs)]

pub mod amcl;
pub mod choice;
pub mod error;
pub mod fix;
pub mod pf;
pub mod pipeline;
pub mod radiomap;
pub mod rssi;
pub mod sim;
pub mod world;

pub use error::Error;

/// Coordinates (beacons, surveys, poses, the simulator's route, area and
/// walls) must lie within this distance of the origin, m: a building, not
/// a planet (beyond it squared distances lose their precision, and at
/// 1e154 they overflow to infinity and every pose becomes NaN).
pub const MAX_COORD_M: f64 = 1e5;

/// Whether `v` is a coordinate beaconloc accepts: finite and within
/// [`MAX_COORD_M`] of the origin (NaN and infinities are not).
#[inline]
pub fn is_coordinate(v: f64) -> bool {
    v.abs() <= MAX_COORD_M
}

/// The RSSI a BLE controller can report, dBm: the HCI LE advertising
/// report's range, -127 to +20 (Bluetooth Core 5.x, Vol 4 Part E 7.7.65.2;
/// 127 there means "not available", not a reading).
pub const RSSI_RANGE_DBM: (f64, f64) = (-127.0, 20.0);
pub use rssi::{FilterBank, FilterSpec, PathLossModel, RssiFilter};
pub use world::{
    wrap_angle, Beacon, BeaconId, CalibrationSample, Cov2, FingerprintRow, OdomSample, Point2, Pose2, PoseEstimate, RssiSample,
    Scenario, TruthSample,
};

/// The random number generator the project seeds everywhere: Xoshiro256++
/// is fast, small and has a fixed, documented output stream on every
/// platform (unlike `rand::rngs::SmallRng`, whose algorithm may change).
pub type SeededRng = rand_xoshiro::Xoshiro256PlusPlus;

/// A [`SeededRng`] from a 64-bit seed.
pub fn seeded_rng(seed: u64) -> SeededRng {
    use rand::SeedableRng;
    SeededRng::seed_from_u64(seed)
}
