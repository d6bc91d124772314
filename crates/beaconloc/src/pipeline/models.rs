//! Each beacon's path-loss model: from beacons.csv, a calibration fit, or
//! the default.

use std::fmt;

use super::config::Calibrate;
use crate::rssi::calibration::{fit_least_squares, samples_by_beacon};
use crate::{PathLossModel, Scenario};

/// Where a beacon's path-loss model came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelSource {
    /// The model columns of beacons.csv.
    BeaconsCsv,
    /// A least-squares fit to this beacon's calibration.csv samples.
    Calibration,
    /// A least-squares fit to all beacons' calibration samples together.
    PooledCalibration,
    /// The configured default model.
    Default,
}

impl fmt::Display for ModelSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ModelSource::BeaconsCsv => "beacons.csv",
            ModelSource::Calibration => "calibration.csv (per beacon)",
            ModelSource::PooledCalibration => "calibration.csv (pooled)",
            ModelSource::Default => "default",
        })
    }
}

/// One path-loss model per beacon: beacons.csv where it has one, else
/// calibration as `calibrate` says, else `default`. A fit that is badly
/// conditioned (the thesis's beacon C) is not used.
pub fn resolve_models(s: &Scenario, default: PathLossModel, calibrate: Calibrate) -> Vec<(PathLossModel, ModelSource)> {
    // Samples of beacons outside the list cannot occur in a scenario read
    // from disk; if a caller built one, no beacon gets a fitted model.
    let per_beacon = samples_by_beacon(&s.calibration, s.beacons.len()).unwrap_or_default();
    let all: Vec<(f64, f64)> = per_beacon.iter().flatten().copied().collect();
    let good = |v: &[(f64, f64)]| fit_least_squares(v, 3.0).ok().filter(|f| f.conditioning.ok).map(|f| f.model);
    let pooled = if calibrate == Calibrate::None { None } else { good(&all) };
    s.beacons
        .iter()
        .enumerate()
        .map(|(i, b)| {
            if let Some(m) = b.model {
                return (m, ModelSource::BeaconsCsv);
            }
            if calibrate == Calibrate::PerBeacon {
                if let Some(m) = per_beacon.get(i).and_then(|v| good(v)) {
                    return (m, ModelSource::Calibration);
                }
            }
            match pooled {
                Some(m) => (m, ModelSource::PooledCalibration),
                None => (default, ModelSource::Default),
            }
        })
        .collect()
}

