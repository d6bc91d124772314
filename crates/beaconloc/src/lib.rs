//! # beaconloc: indoor robot localization from BLE beacon RSSI
//!
//! The pure-algorithm core of the project: no files, sockets, async or logger
//! backend. Adapters (scenario CSV folders, BlueZ, ROS 2, the CLI) live in
//! other crates and convert to and from the types defined here.
//!
//! The pipeline follows the 2017 thesis "System lokalizacji robota mobilnego w
//! pomieszczeniu zamkniętym na podstawie siły sygnału radiowego":
//! per-beacon RSSI filter ([`filter`], thesis eq. 4.1-4.5) -> range through the
//! log-distance path-loss model ([`pathloss`], eq. 2.9-2.12) -> position by
//! trilateration ([`trilat`], eq. 3.2-3.9), fingerprinting ([`fingerprint`],
//! section 3.1) or a particle filter fusing odometry ([`pf`], eq. 3.10-3.28).
//!
//! Randomness is always passed in (`&mut impl Rng`); the same seed gives the
//! same output on every machine.
#![deny(missing_docs)]

pub mod amcl;
pub mod beacon;
pub mod calibration;
pub mod error;
pub mod filter;
pub mod fingerprint;
pub mod geometry;
pub mod grid;
pub mod laser;
pub mod metrics;
pub mod pathloss;
pub mod pf;
pub mod scenario;
pub mod locate;
pub mod merge;
pub mod online;
pub mod sim;
pub mod supervisor;
pub mod trilat;

pub use beacon::{Beacon, BeaconId};
pub use error::Error;
pub use filter::{FilterBank, FilterSpec, RssiFilter};
pub use geometry::{wrap_angle, Cov2, Point2, Pose2};
pub use pathloss::PathLossModel;
pub use scenario::{CalibrationSample, FingerprintRow, OdomSample, PoseEstimate, RssiSample, Scenario, TruthSample};

/// The random number generator the project seeds everywhere: Xoshiro256++
/// is fast, small and has a fixed, documented output stream on every
/// platform (unlike `rand::rngs::SmallRng`, whose algorithm may change).
pub type SeededRng = rand_xoshiro::Xoshiro256PlusPlus;

/// A [`SeededRng`] from a 64-bit seed.
pub fn seeded_rng(seed: u64) -> SeededRng {
    use rand::SeedableRng;
    SeededRng::seed_from_u64(seed)
}
