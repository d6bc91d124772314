//! Beacons: an identifier, a position in the map frame and an optional
//! calibrated path-loss model.

use crate::{PathLossModel, Point2};

/// A beacon's identifier: a MAC address such as `C4:7C:8D:6A:12:34` or a
/// short name such as `A` (dataset-format.md, `beacons.csv`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BeaconId(pub String);

impl std::fmt::Display for BeaconId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl From<&str> for BeaconId {
    fn from(s: &str) -> Self {
        BeaconId(s.to_string())
    }
}

/// A beacon at a known position.
#[derive(Debug, Clone, PartialEq)]
pub struct Beacon {
    /// Its identifier.
    pub id: BeaconId,
    /// Position in the map frame, m.
    pub position: Point2,
    /// Height above the floor, m, when known.
    pub z_m: Option<f64>,
    /// Its own calibrated path-loss model, when it has one.
    pub model: Option<PathLossModel>,
}

impl Beacon {
    /// A beacon without height or model.
    pub fn new(id: impl Into<String>, x_m: f64, y_m: f64) -> Self {
        Beacon { id: BeaconId(id.into()), position: Point2::new(x_m, y_m), z_m: None, model: None }
    }
}
