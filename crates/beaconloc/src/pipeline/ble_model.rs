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
//! let obs = [BeaconObs { beacon: Point2::new(3.0, 0.0), dz_m: 0.0, rssi_dbm: m.rssi_at(3.0), range_m: 3.0, model: m }];
//! assert!(model.log_likelihood(0.0, 0.0, &obs) > model.log_likelihood(0.0, 5.0, &obs));
//! ```

use std::sync::Arc;

use super::config::{LikelihoodChoice, PfSettings};
use crate::error::Result;
use crate::pf::measurement::OUTLIER_SPAN_DB;
use crate::pf::{BeaconObs, MeasurementModel, Particles, RangeGaussian, RssiLogNormal, RssiThroughWalls};
use crate::world::{FloorPlan, NoObstacles, Obstacles};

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
}

impl BleModel {
    /// The model `pf` describes. Errors: invalid likelihood parameters.
    pub fn from_settings(pf: &PfSettings) -> Result<Self> {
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
        }
    }

    fn weigh(&self, p: &mut Particles, obs: &[BeaconObs]) {
        match self {
            BleModel::Range(m) => m.weigh(p, obs),
            BleModel::Rssi(m) => m.weigh(p, obs),
            BleModel::RssiWalls { base, walls, detection_floor_dbm } => Self::with_walls(base, walls, *detection_floor_dbm, |m| m.weigh(p, obs)),
        }
    }
}
