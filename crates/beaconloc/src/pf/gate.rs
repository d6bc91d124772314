//! When the filter runs ([`UpdateGate`]): after enough motion or time.

use crate::error::{non_negative, Result};
use crate::{wrap_angle, Error, Pose2};

/// Decides when the filter runs: only after enough motion, or when too much
/// time has passed (so a parked robot still gets refreshed).
///
/// Requires finite thresholds `>= 0` and `max_interval_s > 0` (may be
/// `+inf`: never update on time alone).
///
/// Reference: nav2_amcl `update_min_d` / `update_min_a`; thesis 4.3 (the
/// filter runs only when odometry reports motion above a threshold).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateGate {
    /// Translation that triggers an update, m.
    pub min_trans_m: f64,
    /// Rotation that triggers an update, rad.
    pub min_rot_rad: f64,
    /// Time since the last update that triggers one anyway, s.
    pub max_interval_s: f64,
}

impl UpdateGate {
    /// A validated gate.
    pub fn new(min_trans_m: f64, min_rot_rad: f64, max_interval_s: f64) -> Result<Self> {
        non_negative("min_trans_m", min_trans_m)?;
        non_negative("min_rot_rad", min_rot_rad)?;
        if max_interval_s.is_nan() || max_interval_s <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "max_interval_s",
                value: max_interval_s.to_string(),
                why: "must be > 0 (+inf disables it)",
            });
        }
        Ok(Self { min_trans_m, min_rot_rad, max_interval_s })
    }

    /// True when the motion from `last` (the pose at the last update) to
    /// `now` exceeds a threshold (`>`, as nav2_amcl), or `dt_since_last_s >=
    /// max_interval_s`. Non-finite input gives `false`.
    pub fn should_update(&self, last: Pose2, now: Pose2, dt_since_last_s: f64) -> bool {
        let d = (now.x - last.x).hypot(now.y - last.y);
        let a = wrap_angle(now.theta - last.theta).abs();
        if !(d.is_finite() && a.is_finite()) {
            return false;
        }
        d > self.min_trans_m || a > self.min_rot_rad || dt_since_last_s >= self.max_interval_s
    }
}
