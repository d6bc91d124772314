//! The one factory of the BLE measurement model: what the settings
//! ([`PfSettings`]) say becomes the likelihood the BLE particle filter
//! ([`super::online`]), the laser + BLE fused filter
//! ([`crate::amcl::FusedLocalizer`]) and everything built on them weigh
//! particles with.
//!
//! Requires validated settings ([`super::LocateConfig::validate`]: walls
//! and a detection floor only with the RSSI likelihood).
//!
//! Reference: thesis eq. 3.24-3.28 (range), the log-normal shadowing model
//! of thesis eq. 2.9-2.12 in dB with an outlier term (Probabilistic Robotics
//! section 6.3's `z_rand`), and the multi-wall model ([`crate::pf::walls`]).
//!
//! # Example
//! ```
//! use beaconloc::pf::{BeaconObs, MeasurementModel};
//! use beaconloc::pipeline::{ble_model::BleModel, LocateConfig};
//! use beaconloc::{PathLossModel, Point2};
//!
//! let model = BleModel::from_settings(&LocateConfig::default().pf).unwrap();
//! let m = PathLossModel::new(-59.0, 2.0).unwrap();
//! let obs = [BeaconObs { index: 0, beacon: Point2::new(3.0, 0.0), dz_m: 0.0, rssi_dbm: m.rssi_at(3.0), range_m: 3.0, model: m }];
//! assert!(model.log_likelihood(0.0, 0.0, &obs) > model.log_likelihood(0.0, 5.0, &obs));
//! ```

use std::sync::Arc;

use super::config::{LikelihoodChoice, PfSettings};
use crate::error::Result;
use crate::pf::measurement::OUTLIER_SPAN_DB;
use crate::pf::{BeaconObs, MeasurementModel, Particles, RadioMapLikelihood, RangeGaussian, RssiLogNormal, RssiThroughWalls};
use crate::rssi::filter::FilteredRssi;
use crate::world::{FloorPlan, NoObstacles, Obstacles};
use crate::{Beacon, PathLossModel};

/// The BLE likelihood chosen by [`PfSettings`].
#[derive(Debug, Clone)]
pub enum BleModel {
    /// Gaussian in range ([`LikelihoodChoice::Range`]).
    Range(RangeGaussian),
    /// Log-normal in dB with an outlier term ([`LikelihoodChoice::Rssi`]).
    Rssi(RssiLogNormal),
    /// The RSSI model with walls and/or conditioned on detection.
    RssiWalls {
        /// The free-space RSSI model.
        base: RssiLogNormal,
        /// The walls between particle and beacon; `None`: free space.
        walls: Option<Arc<FloorPlan>>,
        /// The receiver's sensitivity, dBm; `None`: not conditioned.
        detection_floor_dbm: Option<f64>,
    },
    /// The learned radio map ([`PfSettings::radio_map`]).
    RadioMap(Box<RadioMapLikelihood>),
}

impl BleModel {
    /// The model `pf` describes. Errors: invalid likelihood parameters.
    pub fn from_settings(pf: &PfSettings) -> Result<Self> {
        if let Some(map) = &pf.radio_map {
            let (_, eps) = pf.rssi_spread_and_outlier(0.0);
            return Ok(BleModel::RadioMap(Box::new(RadioMapLikelihood::new(map.clone(), eps, OUTLIER_SPAN_DB, pf.radio_map_budget)?)));
        }
        Ok(match pf.likelihood {
            LikelihoodChoice::Range { sigma_m, sigma_rel } => BleModel::Range(RangeGaussian::new(sigma_m, sigma_rel)?),
            LikelihoodChoice::Rssi { sigma_db, outlier_weight } => {
                let base = RssiLogNormal::new(sigma_db, outlier_weight, OUTLIER_SPAN_DB)?;
                match (&pf.walls, pf.detection_floor_dbm) {
                    (None, None) => BleModel::Rssi(base),
                    (walls, floor) => BleModel::RssiWalls { base, walls: walls.clone(), detection_floor_dbm: floor },
                }
            }
        })
    }

    fn with_walls<T>(
        base: &RssiLogNormal,
        walls: &Option<Arc<FloorPlan>>,
        floor: Option<f64>,
        f: impl FnOnce(&RssiThroughWalls<'_, dyn Obstacles + '_>) -> T,
    ) -> T {
        let obstacles: &dyn Obstacles = match walls {
            Some(p) => &**p,
            None => &NoObstacles,
        };
        f(&RssiThroughWalls { base: *base, obstacles, detection_floor_dbm: floor })
    }
}

impl MeasurementModel for BleModel {
    fn log_likelihood(&self, x: f64, y: f64, obs: &[BeaconObs]) -> f64 {
        match self {
            BleModel::Range(m) => m.log_likelihood(x, y, obs),
            BleModel::Rssi(m) => m.log_likelihood(x, y, obs),
            BleModel::RssiWalls { base, walls, detection_floor_dbm } => {
                Self::with_walls(base, walls, *detection_floor_dbm, |m| m.log_likelihood(x, y, obs))
            }
            BleModel::RadioMap(m) => m.log_likelihood(x, y, obs),
        }
    }

    fn weigh(&self, p: &mut Particles, obs: &[BeaconObs]) {
        match self {
            BleModel::Range(m) => m.weigh(p, obs),
            BleModel::Rssi(m) => m.weigh(p, obs),
            BleModel::RssiWalls { base, walls, detection_floor_dbm } => Self::with_walls(base, walls, *detection_floor_dbm, |m| m.weigh(p, obs)),
            BleModel::RadioMap(m) => m.weigh(p, obs),
        }
    }
}

impl BleModel {
    /// Weighs `p` with `obs` for an update `dt_s` seconds after the last:
    /// the radio map tempers by it ([`RadioMapLikelihood::over`]), the
    /// others do not depend on it.
    pub fn weigh_over(&self, p: &mut Particles, obs: &[BeaconObs], dt_s: f64) {
        match self {
            BleModel::RadioMap(m) => m.over(dt_s).weigh(p, obs),
            other => other.weigh(p, obs),
        }
    }

    /// True when beacons not heard are evidence for this model (the radio
    /// map): [`observations`] then adds them.
    pub fn uses_absence(&self) -> bool {
        matches!(self, BleModel::RadioMap(_))
    }
}

/// The observations of one update, the one place the BLE filter and the
/// fused filter build them: every beacon in `current` (the filter bank's
/// values) for which `take` is true, and with `absent`, every beacon not
/// in `current` at all as [`BeaconObs::not_heard`].
pub fn observations(
    beacons: &[Beacon],
    models: &[PathLossModel],
    receiver_z_m: Option<f64>,
    current: &[FilteredRssi],
    take: impl Fn(usize) -> bool,
    absent: bool,
    out: &mut Vec<BeaconObs>,
) {
    out.clear();
    for c in current {
        let b = c.beacon;
        if !take(b) {
            continue;
        }
        let m = models[b];
        let dz_m = match (beacons[b].z_m, receiver_z_m) {
            (Some(z), Some(rz)) => z - rz,
            _ => 0.0,
        };
        out.push(BeaconObs { index: b, beacon: beacons[b].position, dz_m, rssi_dbm: c.rssi_dbm, range_m: m.range_for(c.rssi_dbm), model: m });
    }
    if absent {
        for (b, beacon) in beacons.iter().enumerate() {
            if !current.iter().any(|c| c.beacon == b) {
                out.push(BeaconObs::not_heard(b, beacon.position, models[b]));
            }
        }
    }
}
