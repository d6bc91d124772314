//! The log-distance path-loss model (thesis eq. 2.9-2.12).
//!
//! `rssi(d) = rssi_at_1m - 10 n log10(d)`, so
//! `d = 10 ^ ((rssi_at_1m - rssi) / (10 n))`. The thesis writes the same
//! model as `d = 10 ^ ((-rssi - a) / b)` with `rssi_at_1m = -a`, `n = b / 10`.

use crate::error::{finite, positive, Result};

/// Smallest range the model returns, m: below this the far-field model is
/// meaningless and `log10` would diverge.
pub const MIN_RANGE_M: f64 = 0.01;

/// A log-distance path-loss model.
///
/// Requires a finite `rssi_at_1m_dbm` and a finite exponent `> 0`.
///
/// Reference: thesis eq. 2.9-2.12; dataset-format.md.
///
/// ```
/// use beaconloc::PathLossModel;
/// let m = PathLossModel::new(-59.0, 2.0).unwrap();
/// assert!((m.rssi_at(10.0) - (-79.0)).abs() < 1e-12);
/// assert!((m.range_for(-79.0) - 10.0).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathLossModel {
    /// RSSI at 1 m, dBm.
    pub rssi_at_1m_dbm: f64,
    /// Path-loss exponent n (free space: 2).
    pub path_loss_exponent: f64,
}

impl PathLossModel {
    /// The model for a beacon without one (no beacons.csv model and no
    /// calibration): -59 dBm at 1 m, free-space exponent 2. The default of
    /// `beaconloc locate`, the ROS node and `beaconloc mcl --ble`.
    pub const DEFAULT: PathLossModel = PathLossModel { rssi_at_1m_dbm: -59.0, path_loss_exponent: 2.0 };

    /// A validated model.
    pub fn new(rssi_at_1m_dbm: f64, path_loss_exponent: f64) -> Result<Self> {
        finite("rssi_at_1m", rssi_at_1m_dbm)?;
        positive("path_loss_exponent", path_loss_exponent)?;
        Ok(Self { rssi_at_1m_dbm, path_loss_exponent })
    }

    /// From the thesis's `(a, b)` parameters: `d = 10^((-rssi - a)/b)`.
    pub fn from_thesis_ab(a: f64, b: f64) -> Result<Self> {
        Self::new(-a, b / 10.0)
    }

    /// Expected RSSI at `range_m` (clamped to [`MIN_RANGE_M`]), dBm.
    #[inline]
    pub fn rssi_at(&self, range_m: f64) -> f64 {
        self.rssi_at_1m_dbm - 10.0 * self.path_loss_exponent * range_m.max(MIN_RANGE_M).log10()
    }

    /// Expected RSSI from the squared range (saves a square root), dBm.
    #[inline]
    pub fn rssi_at_sq(&self, range_sq_m2: f64) -> f64 {
        self.rssi_at_1m_dbm - 5.0 * self.path_loss_exponent * range_sq_m2.max(MIN_RANGE_M * MIN_RANGE_M).log10()
    }

    /// Range that gives `rssi_dbm`, m (at least [`MIN_RANGE_M`]).
    #[inline]
    pub fn range_for(&self, rssi_dbm: f64) -> f64 {
        10f64.powf((self.rssi_at_1m_dbm - rssi_dbm) / (10.0 * self.path_loss_exponent)).max(MIN_RANGE_M)
    }

    /// How many metres of range one dB of RSSI moves at `range_m`:
    /// `|dd/drssi| = d ln 10 / (10 n)`. Large values mean a few dB of
    /// noise become metres of error (the thesis's beacon C, n = 0.098).
    pub fn range_sensitivity_m_per_db(&self, range_m: f64) -> f64 {
        range_m * std::f64::consts::LN_10 / (10.0 * self.path_loss_exponent)
    }

    /// Standard deviation of the range implied by `sigma_db` of log-normal
    /// shadowing at `range_m`, first order, m.
    pub fn range_sigma(&self, range_m: f64, sigma_db: f64) -> f64 {
        self.range_sensitivity_m_per_db(range_m) * sigma_db
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn thesis_ab_conversion() {
        let m = PathLossModel::from_thesis_ab(50.167, 28.480).unwrap();
        assert_eq!(m.rssi_at_1m_dbm, -50.167);
        assert!((m.path_loss_exponent - 2.848).abs() < 1e-12);
    }
    #[test]
    fn rejects_bad_parameters() {
        assert!(PathLossModel::new(f64::NAN, 2.0).is_err());
        assert!(PathLossModel::new(-59.0, 0.0).is_err());
        assert!(PathLossModel::new(-59.0, f64::INFINITY).is_err());
    }
    #[test]
    fn round_trip() {
        let m = PathLossModel::new(-61.5, 2.7).unwrap();
        for d in [0.1, 0.5, 1.0, 3.3, 17.0] {
            assert!((m.range_for(m.rssi_at(d)) - d).abs() < 1e-9 * d);
            assert!((m.rssi_at_sq(d * d) - m.rssi_at(d)).abs() < 1e-9);
        }
    }
}
