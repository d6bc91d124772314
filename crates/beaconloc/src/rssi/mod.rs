//! From a beacon's raw RSSI to a range: per-beacon filters (thesis eq.
//! 4.1-4.5), the log-distance path-loss model (eq. 2.9-2.12) and its
//! calibration from surveys or from readings at known poses.

pub mod calibration;
pub mod filter;
pub mod pathloss;

pub use filter::{FilterBank, FilterSpec, RssiFilter};
pub use pathloss::PathLossModel;
