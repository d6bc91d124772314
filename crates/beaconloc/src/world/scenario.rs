//! In-memory form of a scenario folder (dataset-format.md, version 1).
//!
//! Adapters (the `beaconloc-io` crate, bag readers, the BlueZ recorder)
//! fill these; algorithms read them. Beacons are referred to by their index
//! in [`Scenario::beacons`], so lookups in the hot loops are array indexing.

use crate::{Beacon, Cov2, Pose2};

/// One received advertisement (`rssi.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RssiSample {
    /// Reception time, s.
    pub t_s: f64,
    /// Index into [`Scenario::beacons`].
    pub beacon: usize,
    /// Received signal strength, dBm.
    pub rssi_dbm: f64,
}

/// A cumulative wheel-odometry pose in the odometry frame (`odom.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdomSample {
    /// Time, s.
    pub t_s: f64,
    /// Pose in the odometry frame.
    pub pose_in_odom: Pose2,
}

/// A ground-truth pose in the map frame (`truth.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthSample {
    /// Time, s.
    pub t_s: f64,
    /// x, m.
    pub x_m: f64,
    /// y, m.
    pub y_m: f64,
    /// Heading, rad, when recorded.
    pub theta_rad: Option<f64>,
}

/// An RSSI sample at a known distance (`calibration.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationSample {
    /// Index into [`Scenario::beacons`].
    pub beacon: usize,
    /// Distance from the beacon, m.
    pub distance_m: f64,
    /// Received signal strength, dBm.
    pub rssi_dbm: f64,
}

/// One row of an offline survey (`fingerprints.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FingerprintRow {
    /// Reference point x, m.
    pub x_m: f64,
    /// Reference point y, m.
    pub y_m: f64,
    /// Index into [`Scenario::beacons`].
    pub beacon: usize,
    /// Received signal strength, dBm.
    pub rssi_dbm: f64,
}

/// A localizer's estimate (`poses.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct PoseEstimate {
    /// Time, s.
    pub t_s: f64,
    /// x, m.
    pub x_m: f64,
    /// y, m.
    pub y_m: f64,
    /// Heading, rad, for methods that estimate one.
    pub theta_rad: Option<f64>,
    /// Method label, e.g. `pf_alpha-beta`.
    pub method: String,
    /// Position covariance, when the method gives one.
    pub covariance: Option<Cov2>,
}

/// A whole scenario in memory. Every series is sorted by time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scenario {
    /// The beacons (`beacons.csv`), in file order.
    pub beacons: Vec<Beacon>,
    /// Received advertisements, sorted by time.
    pub rssi: Vec<RssiSample>,
    /// Wheel odometry, sorted by time (empty: none recorded).
    pub odom: Vec<OdomSample>,
    /// Ground truth, sorted by time (empty: none recorded).
    pub truth: Vec<TruthSample>,
    /// Calibration samples.
    pub calibration: Vec<CalibrationSample>,
    /// Fingerprint survey rows.
    pub fingerprints: Vec<FingerprintRow>,
    /// Laser sweeps (`scans.csv`), sorted by time (empty: none recorded).
    pub scans: Vec<crate::world::laser::LaserScan>,
}

impl Scenario {
    /// Index of the beacon with this id.
    pub fn beacon_index(&self, id: &str) -> Option<usize> {
        self.beacons.iter().position(|b| b.id.0 == id)
    }
}
