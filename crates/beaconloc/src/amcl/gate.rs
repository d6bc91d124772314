//! When do laser and BLE disagree for real? A Mahalanobis gate with a hold
//! time and a cooldown.
//!
//! The laser localizer (AMCL) is precise but can be confidently wrong after
//! a kidnapping or in a map with look-alike places; the BLE fix is coarse
//! but knows which room it is in. Their disagreement is measured by the
//! Mahalanobis distance between the two position estimates with both
//! covariances, `d = sqrt(dp^T (C_laser + C_ble)^-1 dp)` ([`mahalanobis`]):
//! under "both right", `d^2` is chi-square with 2 degrees of freedom, so a
//! threshold of 3.03 / 3.72 / 4.29 is exceeded by chance with probability
//! 1 % / 0.1 % / 0.01 % per independent look. BLE errors are strongly
//! correlated in time (shadowing, filter lag), so one look is not enough:
//! [`DisagreementGate`] fires only after `d` stayed above the threshold for
//! `hold_s` seconds, and then not again for `cooldown_s` seconds (the
//! re-initialized filter needs time to converge, and a supervisor must not
//! spam `/initialpose`).
//!
//! Used by [`super::FusedLocalizer`] to re-seed AMCL from the BLE posterior;
//! made for an AMCL supervisor too (watch `amcl_pose` and the BLE pose,
//! publish `/initialpose` when [`DisagreementGate::step`] returns true).
//!
//! Reference: Bar-Shalom, Li, Kirubarajan, "Estimation with Applications to
//! Tracking and Navigation" (2001), section 5.4 (normalized innovation
//! squared and chi-square gates).

use crate::error::{non_negative, positive, Result};
use crate::{Cov2, Point2};

/// Smallest variance added to each axis of the summed covariance, m^2: two
/// point estimates with zero covariance still get a finite distance.
pub const MIN_VARIANCE_M2: f64 = 1e-6;

/// Mahalanobis distance between two position estimates with covariances
/// `ca` and `cb`: `sqrt(d^T (ca + cb)^-1 d)`, `d = a - b`.
///
/// Requires nothing: the summed covariance gets [`MIN_VARIANCE_M2`] on its
/// diagonal, and a non-positive-definite sum (from garbage input) is
/// replaced by its diagonal part; non-finite input gives NaN (which the
/// gate treats as "no information").
///
/// ```
/// use beaconloc::amcl::mahalanobis;
/// use beaconloc::{Cov2, Point2};
/// let c = Cov2 { xx: 0.5, yy: 0.5, xy: 0.0 };
/// let d = mahalanobis(Point2::new(0.0, 0.0), c, Point2::new(3.0, 4.0), c);
/// assert!((d - 5.0).abs() < 1e-5); // 5 m over a 1 m combined std
/// ```
pub fn mahalanobis(a: Point2, ca: Cov2, b: Point2, cb: Cov2) -> f64 {
    let (dx, dy) = (a.x - b.x, a.y - b.y);
    let mut xx = ca.xx + cb.xx + MIN_VARIANCE_M2;
    let mut yy = ca.yy + cb.yy + MIN_VARIANCE_M2;
    let mut xy = ca.xy + cb.xy;
    if !(dx.is_finite() && dy.is_finite() && xx.is_finite() && yy.is_finite() && xy.is_finite()) {
        return f64::NAN;
    }
    xx = xx.max(MIN_VARIANCE_M2);
    yy = yy.max(MIN_VARIANCE_M2);
    let mut det = xx * yy - xy * xy;
    if det <= 0.0 {
        xy = 0.0;
        det = xx * yy;
    }
    // (dx, dy) S^-1 (dx, dy)^T with S^-1 = [yy -xy; -xy xx] / det.
    ((yy * dx * dx - 2.0 * xy * dx * dy + xx * dy * dy) / det).max(0.0).sqrt()
}

/// Fires when a distance stayed above a threshold for a hold time, at most
/// once per cooldown.
///
/// Requires a finite threshold `> 0` and finite `hold_s, cooldown_s >= 0`
/// ([`DisagreementGate::new`]). Feed it in time order; a step with a
/// non-finite or earlier time is ignored (returns false, state kept); a
/// NaN distance (no BLE fix) ends the current disagreement.
///
/// Semantics of [`DisagreementGate::step`]`(t, d)`: the disagreement starts
/// at the first step with `d > threshold` and lasts while every following
/// step has `d > threshold`; the gate fires at the first step with `t -
/// start >= hold_s` and `t - last_fire >= cooldown_s`; firing ends the
/// disagreement (a new one must last `hold_s` again).
///
/// ```
/// use beaconloc::amcl::DisagreementGate;
/// let mut g = DisagreementGate::new(3.0, 2.0, 10.0).unwrap();
/// assert!(!g.step(0.0, 5.0)); // disagreement starts
/// assert!(!g.step(1.0, 5.0));
/// assert!(g.step(2.0, 5.0)); // held for 2 s: fire
/// assert!(!g.step(5.0, 5.0)); // cooling down
/// assert!(!g.step(11.0, 1.0)); // agreement again
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisagreementGate {
    threshold: f64,
    hold_s: f64,
    cooldown_s: f64,
    since: Option<f64>,
    last_fire: Option<f64>,
    last_t: Option<f64>,
    fired: u64,
}

impl DisagreementGate {
    /// A gate on Mahalanobis distance `threshold` (not squared), held for
    /// `hold_s`, re-armed after `cooldown_s`.
    pub fn new(threshold: f64, hold_s: f64, cooldown_s: f64) -> Result<Self> {
        positive("threshold", threshold)?;
        non_negative("hold_s", hold_s)?;
        non_negative("cooldown_s", cooldown_s)?;
        Ok(DisagreementGate { threshold, hold_s, cooldown_s, since: None, last_fire: None, last_t: None, fired: 0 })
    }

    /// The distance threshold.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// The hold time, s.
    pub fn hold_s(&self) -> f64 {
        self.hold_s
    }

    /// The cooldown, s.
    pub fn cooldown_s(&self) -> f64 {
        self.cooldown_s
    }

    /// One look at time `t_s` with distance `distance`; true when the gate
    /// fires (see the type's docs).
    pub fn step(&mut self, t_s: f64, distance: f64) -> bool {
        if !t_s.is_finite() || self.last_t.is_some_and(|l| t_s < l) {
            return false;
        }
        self.last_t = Some(t_s);
        if distance.is_nan() || distance <= self.threshold {
            self.since = None;
            return false;
        }
        let since = *self.since.get_or_insert(t_s);
        let cooled = self.last_fire.is_none_or(|f| t_s - f >= self.cooldown_s);
        if t_s - since >= self.hold_s && cooled {
            self.since = None;
            self.last_fire = Some(t_s);
            self.fired += 1;
            return true;
        }
        false
    }

    /// Start time of the current disagreement, if one is running.
    pub fn disagreeing_since(&self) -> Option<f64> {
        self.since
    }

    /// Time of the last firing.
    pub fn last_fire(&self) -> Option<f64> {
        self.last_fire
    }

    /// How often it fired.
    pub fn fired(&self) -> u64 {
        self.fired
    }

    /// Forgets the running disagreement, the cooldown and the clock (after
    /// an external re-initialization).
    pub fn reset(&mut self) {
        self.since = None;
        self.last_fire = None;
        self.last_t = None;
    }
}
