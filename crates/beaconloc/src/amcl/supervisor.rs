//! A supervisor for an existing laser localizer (nav2_amcl): it notices
//! when the laser pose and the BLE fix disagree for too long (the kidnapped
//! robot, twin rooms) and says where to re-initialize it.
//!
//! Requires two streams of timed 2-D estimates with covariances: the laser
//! localizer's (`amcl_pose`) and the BLE localizer's (the RSSI particle
//! filter's fix). The laser pose is precise but can be confidently wrong
//! (twin rooms look the same to a laser; a carried robot's odometry does
//! not move); the BLE fix is coarse but never confused between rooms,
//! because every room has its own beacons. When the two disagree beyond a
//! Mahalanobis gate for `hold_s` seconds, [`Supervisor::push_ble`] returns a
//! [`Reinit`]: a pose and covariance to publish on `/initialpose`.
//!
//! Reference: thesis section 5.6 (the kidnapped robot); Probabilistic
//! Robotics p. 256 (the kidnapped robot problem) and p. 218 (Mahalanobis
//! gating of a measurement against an estimate, chi-square with 2 degrees
//! of freedom); nav2_amcl `AmclNode::handleInitialPose`, which spreads its
//! particles by the covariance's x, y, xy and yaw entries of the
//! `geometry_msgs/PoseWithCovarianceStamped` it receives.
//!
//! Heading of the re-initialization (the choice documented here): BLE gives
//! no heading of its own, and a particle filter's heading is only as good
//! as its odometry. So the re-initialization keeps the laser localizer's
//! last heading with [`SupervisorConfig::yaw_variance_rad2`] (default
//! pi^2/3, the variance of a heading uniform on the circle: "heading
//! unknown", so AMCL's particles cover every heading and its laser model
//! picks the right one), unless the BLE fix comes with a heading variance
//! at most [`SupervisorConfig::ble_heading_max_var_rad2`] (a particle cloud
//! whose headings agree, after odometry has moved it), in which case the
//! BLE heading and its own variance are used.
//!
//! ```
//! use beaconloc::amcl::supervisor::{Supervisor, SupervisorConfig};
//! use beaconloc::{Cov2, Pose2};
//! let mut sup = Supervisor::new(SupervisorConfig::default())?;
//! let tight = Cov2 { xx: 0.01, yy: 0.01, xy: 0.0 };
//! let ble = Cov2 { xx: 0.25, yy: 0.25, xy: 0.0 };
//! let mut fired = Vec::new();
//! for k in 0..10 {
//!     let t = k as f64;
//!     // AMCL believes it is in the twin room, 8 m away from the BLE fix.
//!     sup.push_amcl(t, Pose2::new(10.0, 2.0, 0.5), tight);
//!     if let Some(r) = sup.push_ble(t, Pose2::new(2.0, 2.0, 0.0), ble) {
//!         fired.push(r);
//!     }
//! }
//! assert_eq!(fired.len(), 1);
//! assert_eq!(fired[0].t_s, 3.0); // after hold_s = 3 s of disagreement
//! assert_eq!((fired[0].pose.x, fired[0].pose.theta), (2.0, 0.5)); // BLE position, AMCL heading
//! # Ok::<(), beaconloc::Error>(())
//! ```

use std::f64::consts::PI;

use crate::error::{Error, Result};
use crate::world::geometry::{Cov2, Point2, Pose2};
use crate::world::scenario::PoseEstimate;

/// Mahalanobis distance between two position estimates with independent
/// errors: `sqrt(d^T (a_cov + b_cov)^-1 d)`, `d = a - b`.
///
/// Requires finite inputs. `None` when the summed covariance is not
/// positive definite (a zero, negative or non-finite variance, or a
/// determinant at or below `1e-12` of the trace squared), or any input is
/// not finite. Symmetric in its two estimates.
///
/// Reference: Probabilistic Robotics p. 218 (the Mahalanobis distance of
/// the innovation, whose covariance is the sum of both uncertainties).
pub fn mahalanobis(a: Point2, a_cov: Cov2, b: Point2, b_cov: Cov2) -> Option<f64> {
    let s = Cov2 { xx: a_cov.xx + b_cov.xx, yy: a_cov.yy + b_cov.yy, xy: a_cov.xy + b_cov.xy };
    let (dx, dy) = (a.x - b.x, a.y - b.y);
    if ![s.xx, s.yy, s.xy, dx, dy].iter().all(|v| v.is_finite()) || s.xx <= 0.0 || s.yy <= 0.0 {
        return None;
    }
    let det = s.xx * s.yy - s.xy * s.xy;
    let tr = s.xx + s.yy;
    if det <= 1e-12 * tr * tr {
        return None;
    }
    // d^T S^-1 d with S^-1 = [yy -xy; -xy xx] / det.
    let q = (s.yy * dx * dx - 2.0 * s.xy * dx * dy + s.xx * dy * dy) / det;
    q.is_finite().then(|| q.max(0.0).sqrt())
}

/// A debounced threshold on a disagreement measure: fires once when the
/// measure stays above `threshold` for `hold_s` seconds, then stays quiet
/// for `cooldown_s` seconds.
///
/// Requires the times given to [`step`](Self::step) not to decrease (a
/// smaller time is ignored: `step` returns false and the state is kept).
/// Meant for any "two estimators disagree" test, e.g. a Mahalanobis
/// distance between a laser pose and a BLE fix ([`Supervisor`] uses it so),
/// or a fused laser + BLE filter's innovation.
///
/// Semantics, for each `step(t, distance)`:
/// - during the cooldown (`t < last firing + cooldown_s`) nothing is
///   tracked and it returns false: the re-initialized localizer is given
///   time to converge, and a disagreement that began before or during the
///   cooldown must be seen again for a full `hold_s` after it;
/// - `distance <= threshold` ends a disagreement (returns false);
/// - `distance > threshold` (including `+inf`) starts one at `t` or
///   continues it; once `t - start >= hold_s` it fires (returns true), ends
///   the disagreement and starts the cooldown;
/// - a NaN distance carries no information: ignored, returns false.
///
/// The hold is measured between the times of the steps, so it can only be
/// as fine as the steps are frequent, and one step above the threshold
/// after a long silence continues a disagreement begun before it: the
/// caller steps only on comparable data ([`Supervisor`] drops stale pairs).
///
/// Reference: the same hold-then-act debounce nav2's `recoveries` and
/// robot_localization's rejection thresholds use; a Mahalanobis threshold
/// `g` on two dimensions corresponds to a chi-square(2) probability
/// `1 - exp(-g^2 / 2)` (g = 3: 98.9 %).
///
/// ```
/// use beaconloc::amcl::supervisor::DisagreementGate;
/// let mut g = DisagreementGate::new(3.0, 2.0, 5.0)?;
/// assert!(!g.step(0.0, 9.0)); // disagreement starts
/// assert!(!g.step(1.0, 9.0));
/// assert!(g.step(2.0, 9.0)); // held 2 s: fire
/// assert!(!g.step(3.0, 9.0)); // cooldown until t = 7
/// # Ok::<(), beaconloc::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct DisagreementGate {
    threshold: f64,
    hold_s: f64,
    cooldown_s: f64,
    since_s: Option<f64>,
    cooldown_until_s: Option<f64>,
    last_t_s: Option<f64>,
}

impl DisagreementGate {
    /// A gate. `threshold` finite and `> 0`; `hold_s` finite and `>= 0`
    /// (0: fire on the first step above the threshold); `cooldown_s` finite
    /// and `>= 0`.
    pub fn new(threshold: f64, hold_s: f64, cooldown_s: f64) -> Result<DisagreementGate> {
        crate::error::positive("threshold", threshold)?;
        crate::error::non_negative("hold_s", hold_s)?;
        crate::error::non_negative("cooldown_s", cooldown_s)?;
        Ok(DisagreementGate { threshold, hold_s, cooldown_s, since_s: None, cooldown_until_s: None, last_t_s: None })
    }

    /// The threshold on the distance.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// How long the distance must stay above the threshold, s.
    pub fn hold_s(&self) -> f64 {
        self.hold_s
    }

    /// Quiet time after firing, s.
    pub fn cooldown_s(&self) -> f64 {
        self.cooldown_s
    }

    /// When the current disagreement began, if one is going on.
    pub fn disagreeing_since(&self) -> Option<f64> {
        self.since_s
    }

    /// True while the cooldown after a firing lasts at time `t_s`.
    pub fn in_cooldown(&self, t_s: f64) -> bool {
        self.cooldown_until_s.is_some_and(|u| t_s < u)
    }

    /// One observation of the disagreement measure at time `t_s`; true when
    /// the gate fires (see the type's docs).
    pub fn step(&mut self, t_s: f64, distance: f64) -> bool {
        if !t_s.is_finite() || self.last_t_s.is_some_and(|last| t_s < last) || distance.is_nan() {
            return false;
        }
        self.last_t_s = Some(t_s);
        if self.in_cooldown(t_s) {
            self.since_s = None;
            return false;
        }
        if distance <= self.threshold {
            self.since_s = None;
            return false;
        }
        let since = *self.since_s.get_or_insert(t_s);
        if t_s - since >= self.hold_s {
            self.since_s = None;
            self.cooldown_until_s = Some(t_s + self.cooldown_s);
            return true;
        }
        false
    }

    /// Forgets any disagreement and cooldown (e.g. after the localizer was
    /// re-initialized by someone else).
    pub fn reset(&mut self) {
        self.since_s = None;
        self.cooldown_until_s = None;
    }
}

/// The supervisor's parameters. Build with struct update syntax from
/// [`Default`]; [`Supervisor::new`] validates.
#[derive(Debug, Clone, PartialEq)]
pub struct SupervisorConfig {
    /// Mahalanobis distance over (x, y), with the sum of both covariances,
    /// above which they disagree. Default 3.0 (chi-square 2 dof: 98.9 % of
    /// agreeing pairs fall inside).
    pub gate: f64,
    /// How long they must disagree before a re-initialization, s. Default 3.
    pub hold_s: f64,
    /// After a re-initialization, no other for this long, s (AMCL
    /// reconverges meanwhile). Default 10.
    pub cooldown_s: f64,
    /// A BLE fix whose largest position standard deviation (square root of
    /// the larger eigenvalue of its covariance) exceeds this is too
    /// uncertain to act on and is skipped, m. Default 2.
    pub max_ble_sigma_m: f64,
    /// A BLE fix and the last laser pose more than this far apart in time
    /// are not compared (stale), s; `f64::INFINITY`: never stale. Default 1.
    /// nav2_amcl publishes `amcl_pose` only after a filter update, i.e.
    /// when the robot moves, so a parked robot is compared again once it
    /// moves.
    pub max_age_s: f64,
    /// Added to the BLE covariance's diagonal, squared, for the gate and
    /// the re-initialization, m. Default 1: an RSSI particle filter's cloud
    /// is tighter than its error (on the simulated twin rooms, `locate
    /// --method pf --walls`, its spread was 0.05-0.3 m at errors near 1 m),
    /// and without a floor every such moment looks like a kidnapping (see
    /// README "AMCL supervisor" for the measurements behind the value).
    pub ble_sigma_floor_m: f64,
    /// Yaw variance of a re-initialization that keeps AMCL's heading,
    /// rad^2. Default pi^2/3 (a uniform heading's variance).
    pub yaw_variance_rad2: f64,
    /// A BLE fix whose heading variance is at most this gives the
    /// re-initialization's heading (with its own variance), rad^2.
    /// Default 0.09 (0.3 rad, 17 degrees).
    pub ble_heading_max_var_rad2: f64,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        SupervisorConfig {
            gate: 3.0,
            hold_s: 3.0,
            cooldown_s: 10.0,
            max_ble_sigma_m: 2.0,
            max_age_s: 1.0,
            ble_sigma_floor_m: 1.0,
            yaw_variance_rad2: PI * PI / 3.0,
            ble_heading_max_var_rad2: 0.09,
        }
    }
}

impl SupervisorConfig {
    /// Checks every field: `gate`, `max_ble_sigma_m` and `yaw_variance_rad2`
    /// finite and `> 0`; `hold_s`, `cooldown_s`, `ble_sigma_floor_m` and
    /// `ble_heading_max_var_rad2` finite and `>= 0`; `max_age_s` `> 0`
    /// (infinity allowed).
    pub fn validate(&self) -> Result<()> {
        use crate::error::{non_negative, positive};
        positive("gate", self.gate)?;
        non_negative("hold_s", self.hold_s)?;
        non_negative("cooldown_s", self.cooldown_s)?;
        positive("max_ble_sigma_m", self.max_ble_sigma_m)?;
        if self.max_age_s.is_nan() || self.max_age_s <= 0.0 {
            return Err(Error::InvalidParameter { name: "max_age_s", value: self.max_age_s.to_string(), why: "must be > 0 (inf: never stale)" });
        }
        non_negative("ble_sigma_floor_m", self.ble_sigma_floor_m)?;
        positive("yaw_variance_rad2", self.yaw_variance_rad2)?;
        non_negative("ble_heading_max_var_rad2", self.ble_heading_max_var_rad2)?;
        Ok(())
    }
}

/// Where a re-initialization's heading came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeadingSource {
    /// The laser localizer's last heading, with the configured large variance.
    Amcl,
    /// The BLE fix's heading, with its own (small) variance.
    Ble,
    /// Neither had one: heading 0 with the configured large variance.
    Unknown,
}

/// A re-initialization to send to the laser localizer (`/initialpose`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reinit {
    /// When, s (the BLE fix's time).
    pub t_s: f64,
    /// Position of the BLE fix; heading as [`heading_source`](Self::heading_source) says.
    pub pose: Pose2,
    /// Position covariance: the BLE fix's (plus the floor), m^2.
    pub cov: Cov2,
    /// Heading variance, rad^2.
    pub var_theta_rad2: f64,
    /// Where the heading came from.
    pub heading_source: HeadingSource,
    /// The Mahalanobis distance that fired.
    pub distance: f64,
    /// How long they had disagreed, s.
    pub disagreed_s: f64,
    /// The laser position it was compared with (the belief being replaced).
    pub amcl_position: Point2,
    /// That laser pose's time, s.
    pub amcl_t_s: f64,
}

impl Reinit {
    /// The row-major 6x6 covariance over (x, y, z, roll, pitch, yaw) of a
    /// `geometry_msgs/PoseWithCovariance`, as nav2_amcl's
    /// `handleInitialPose` reads it (entries 0, 1, 6, 7 and 35); z, roll and
    /// pitch are left 0, which AMCL ignores.
    pub fn covariance_6x6(&self) -> [f64; 36] {
        let mut c = [0.0; 36];
        c[0] = self.cov.xx;
        c[1] = self.cov.xy;
        c[6] = self.cov.xy;
        c[7] = self.cov.yy;
        c[35] = self.var_theta_rad2;
        c
    }
}

/// Samples the supervisor did not use, by reason.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SkipCounts {
    /// A time, coordinate, heading or covariance entry was NaN or infinite.
    pub non_finite: usize,
    /// Earlier than the previous sample of the same stream.
    pub time_backwards: usize,
    /// A covariance that is not a covariance (negative variance, negative
    /// determinant), or a pair whose summed covariance is not positive
    /// definite (both zero): no Mahalanobis distance.
    pub singular_covariance: usize,
    /// A BLE fix more than `max_age_s` from the last laser pose.
    pub stale: usize,
    /// A BLE fix wider than `max_ble_sigma_m`.
    pub ble_too_uncertain: usize,
    /// An estimate without a covariance (the estimate adapters only).
    pub no_covariance: usize,
    /// A BLE fix before any laser pose.
    pub no_amcl_yet: usize,
}

impl SkipCounts {
    /// All skips.
    pub fn total(&self) -> usize {
        self.non_finite + self.time_backwards + self.singular_covariance + self.stale + self.ble_too_uncertain + self.no_covariance + self.no_amcl_yet
    }
}

/// What the supervisor counted.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SupervisorStats {
    /// Laser poses accepted.
    pub amcl_poses: usize,
    /// BLE fixes accepted (compared or not).
    pub ble_fixes: usize,
    /// Mahalanobis distances computed.
    pub comparisons: usize,
    /// ... above the gate.
    pub disagreeing: usize,
    /// Disagreement episodes begun (outside cooldowns).
    pub episodes: usize,
    /// Re-initializations returned.
    pub reinits: usize,
    /// Samples skipped, by reason.
    pub skipped: SkipCounts,
}

#[derive(Debug, Clone, Copy)]
struct Amcl {
    t_s: f64,
    position: Point2,
    theta: Option<f64>,
    cov: Cov2,
}

/// The supervisor: the last laser pose, and a [`DisagreementGate`] stepped
/// on each BLE fix with the Mahalanobis distance between them.
///
/// Requires a valid [`SupervisorConfig`]. Each stream's times must not
/// decrease (an earlier sample is a counted skip); the two streams may
/// interleave in any order. Never panics: bad samples are counted in
/// [`SupervisorStats::skipped`]. See the module docs for the reference and
/// the heading choice.
#[derive(Debug, Clone)]
pub struct Supervisor {
    config: SupervisorConfig,
    gate: DisagreementGate,
    amcl: Option<Amcl>,
    last_ble_t_s: Option<f64>,
    last_distance: Option<f64>,
    stats: SupervisorStats,
}

fn cov_finite(c: &Cov2) -> bool {
    c.xx.is_finite() && c.yy.is_finite() && c.xy.is_finite()
}

fn cov_valid(c: &Cov2) -> bool {
    c.xx >= 0.0 && c.yy >= 0.0 && c.xx * c.yy - c.xy * c.xy >= -1e-12 * (c.xx + c.yy).powi(2)
}

impl Supervisor {
    /// A supervisor; the configuration is validated.
    pub fn new(config: SupervisorConfig) -> Result<Supervisor> {
        config.validate()?;
        let gate = DisagreementGate::new(config.gate, config.hold_s, config.cooldown_s)?;
        Ok(Supervisor { config, gate, amcl: None, last_ble_t_s: None, last_distance: None, stats: SupervisorStats::default() })
    }

    /// The configuration.
    pub fn config(&self) -> &SupervisorConfig {
        &self.config
    }

    /// The counts so far.
    pub fn stats(&self) -> &SupervisorStats {
        &self.stats
    }

    /// The gate (its current disagreement and cooldown).
    pub fn gate(&self) -> &DisagreementGate {
        &self.gate
    }

    /// The Mahalanobis distance of the last comparison.
    pub fn last_distance(&self) -> Option<f64> {
        self.last_distance
    }

    /// A laser localizer pose (`amcl_pose`) at `t_s` with its position
    /// covariance. Stored for the next BLE fix; a bad one is a counted skip.
    pub fn push_amcl(&mut self, t_s: f64, pose: Pose2, cov: Cov2) {
        self.push_amcl_inner(t_s, pose.position(), Some(pose.theta), cov);
    }

    /// [`push_amcl`](Self::push_amcl) from an estimate: `theta_rad: None`
    /// is a pose without heading, `covariance: None` a counted skip.
    pub fn push_amcl_estimate(&mut self, e: &PoseEstimate) {
        match e.covariance {
            Some(cov) => self.push_amcl_inner(e.t_s, Point2::new(e.x_m, e.y_m), e.theta_rad, cov),
            None => self.stats.skipped.no_covariance += 1,
        }
    }

    fn push_amcl_inner(&mut self, t_s: f64, position: Point2, theta: Option<f64>, cov: Cov2) {
        let sk = &mut self.stats.skipped;
        if !t_s.is_finite() || !position.is_finite() || theta.is_some_and(|th| !th.is_finite()) || !cov_finite(&cov) {
            sk.non_finite += 1;
            return;
        }
        if self.amcl.is_some_and(|a| t_s < a.t_s) {
            sk.time_backwards += 1;
            return;
        }
        if !cov_valid(&cov) {
            sk.singular_covariance += 1;
            return;
        }
        self.stats.amcl_poses += 1;
        self.amcl = Some(Amcl { t_s, position, theta, cov });
    }

    /// A BLE fix at `t_s` with its position covariance; its heading is not
    /// used. Compares it with the last laser pose and returns a
    /// re-initialization when the gate fires.
    pub fn push_ble(&mut self, t_s: f64, pose: Pose2, cov: Cov2) -> Option<Reinit> {
        self.push_ble_with_heading(t_s, pose, cov, None)
    }

    /// [`push_ble`](Self::push_ble) with the BLE heading's variance (e.g.
    /// the particles' circular variance): at most
    /// [`SupervisorConfig::ble_heading_max_var_rad2`], the BLE heading is
    /// the re-initialization's. A non-finite or negative `var_theta_rad2`
    /// counts as no heading.
    pub fn push_ble_with_heading(&mut self, t_s: f64, pose: Pose2, cov: Cov2, var_theta_rad2: Option<f64>) -> Option<Reinit> {
        let heading = match var_theta_rad2 {
            Some(v) if v.is_finite() && v >= 0.0 && pose.theta.is_finite() => Some((pose.theta, v)),
            _ => None,
        };
        self.push_ble_inner(t_s, pose.position(), cov, heading)
    }

    /// [`push_ble`](Self::push_ble) from an estimate (`covariance: None`
    /// is a counted skip; its heading is not used).
    pub fn push_ble_estimate(&mut self, e: &PoseEstimate) -> Option<Reinit> {
        match e.covariance {
            Some(cov) => self.push_ble_inner(e.t_s, Point2::new(e.x_m, e.y_m), cov, None),
            None => {
                self.stats.skipped.no_covariance += 1;
                None
            }
        }
    }

    fn push_ble_inner(&mut self, t_s: f64, position: Point2, cov: Cov2, heading: Option<(f64, f64)>) -> Option<Reinit> {
        let sk = &mut self.stats.skipped;
        if !t_s.is_finite() || !position.is_finite() || !cov_finite(&cov) {
            sk.non_finite += 1;
            return None;
        }
        if self.last_ble_t_s.is_some_and(|last| t_s < last) {
            sk.time_backwards += 1;
            return None;
        }
        if !cov_valid(&cov) {
            sk.singular_covariance += 1;
            return None;
        }
        self.last_ble_t_s = Some(t_s);
        self.stats.ble_fixes += 1;
        let floor = self.config.ble_sigma_floor_m * self.config.ble_sigma_floor_m;
        let cov = Cov2 { xx: cov.xx + floor, yy: cov.yy + floor, xy: cov.xy };
        if cov.eigenvalues().0.sqrt() > self.config.max_ble_sigma_m {
            self.stats.skipped.ble_too_uncertain += 1;
            return None;
        }
        let Some(amcl) = self.amcl else {
            self.stats.skipped.no_amcl_yet += 1;
            return None;
        };
        if (t_s - amcl.t_s).abs() > self.config.max_age_s {
            self.stats.skipped.stale += 1;
            return None;
        }
        let Some(distance) = mahalanobis(amcl.position, amcl.cov, position, cov) else {
            self.stats.skipped.singular_covariance += 1;
            return None;
        };
        self.stats.comparisons += 1;
        self.last_distance = Some(distance);
        if distance > self.config.gate {
            self.stats.disagreeing += 1;
        }
        // The gate's clock: the later of the pair, which never decreases
        // because each stream's times do not.
        let t_gate = t_s.max(amcl.t_s);
        let before = self.gate.disagreeing_since();
        let fired = self.gate.step(t_gate, distance);
        let since = if fired { before.unwrap_or(t_gate) } else { self.gate.disagreeing_since()? };
        if before.is_none() {
            self.stats.episodes += 1;
        }
        if !fired {
            return None;
        }
        self.stats.reinits += 1;
        let big = self.config.yaw_variance_rad2;
        let (theta, var_theta_rad2, heading_source) = match (heading, amcl.theta) {
            (Some((th, v)), _) if v <= self.config.ble_heading_max_var_rad2 => (th, v, HeadingSource::Ble),
            (_, Some(th)) => (th, big, HeadingSource::Amcl),
            _ => (0.0, big, HeadingSource::Unknown),
        };
        Some(Reinit {
            t_s,
            pose: Pose2::new(position.x, position.y, theta),
            cov,
            var_theta_rad2,
            heading_source,
            distance,
            disagreed_s: t_gate - since,
            amcl_position: amcl.position,
            amcl_t_s: amcl.t_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const TIGHT: Cov2 = Cov2 { xx: 0.01, yy: 0.01, xy: 0.0 };
    const BLE: Cov2 = Cov2 { xx: 0.25, yy: 0.25, xy: 0.0 };

    /// Without the BLE sigma floor, so the distances are the plain formula's.
    fn sup() -> Supervisor {
        Supervisor::new(SupervisorConfig { ble_sigma_floor_m: 0.0, ..Default::default() }).unwrap()
    }

    /// One pair a second at t = 0..n; AMCL at `amcl(t)`, BLE at (2, 2).
    fn drive(s: &mut Supervisor, times: impl IntoIterator<Item = f64>, amcl: impl Fn(f64) -> Pose2) -> Vec<Reinit> {
        let mut out = Vec::new();
        for t in times {
            s.push_amcl(t, amcl(t), TIGHT);
            out.extend(s.push_ble(t, Pose2::new(2.0, 2.0, 0.0), BLE));
        }
        out
    }

    #[test]
    fn supervisor_no_reinit_while_they_agree() {
        let mut s = sup();
        // 0.5 m apart with sigma_sum = 0.51 m: distance 0.98, inside the gate.
        let r = drive(&mut s, (0..100).map(|k| k as f64 * 0.5), |_| Pose2::new(2.5, 2.0, 0.0));
        assert!(r.is_empty());
        assert_eq!(s.stats().comparisons, 100);
        assert_eq!((s.stats().episodes, s.stats().reinits, s.stats().skipped.total()), (0, 0, 0));
        assert!((s.last_distance().unwrap() - 0.5 / 0.26f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn supervisor_one_reinit_after_hold_then_cooldown() {
        let mut s = sup();
        // Twin room 8 m away for 30 s, at 2 Hz.
        let r = drive(&mut s, (0..60).map(|k| k as f64 * 0.5), |_| Pose2::new(10.0, 2.0, 1.0));
        // Fires at t = 3 (held 3 s), then cooldown until 13, again at 16, cooldown to 26, again at 29.
        let times: Vec<f64> = r.iter().map(|r| r.t_s).collect();
        assert_eq!(times, [3.0, 16.0, 29.0]);
        let first = r[0];
        assert_eq!((first.pose.x, first.pose.y, first.pose.theta), (2.0, 2.0, 1.0));
        assert_eq!(first.heading_source, HeadingSource::Amcl);
        assert_eq!(first.var_theta_rad2, PI * PI / 3.0);
        assert_eq!(first.cov, BLE);
        assert_eq!(first.disagreed_s, 3.0);
        assert_eq!((first.amcl_position, first.amcl_t_s), (Point2::new(10.0, 2.0), 3.0));
        assert!((first.distance - 8.0 / 0.26f64.sqrt()).abs() < 1e-9);
        assert_eq!(s.stats().reinits, 3);
        assert_eq!(s.stats().episodes, 3);
        let c = first.covariance_6x6();
        assert_eq!((c[0], c[7], c[1], c[6], c[35]), (0.25, 0.25, 0.0, 0.0, PI * PI / 3.0));
    }

    #[test]
    fn supervisor_reinit_then_agreement_is_quiet() {
        let mut s = sup();
        // AMCL wrong until it is re-initialized, then right.
        let mut out = Vec::new();
        let mut reinitialized = false;
        for k in 0..40 {
            let t = k as f64 * 0.5;
            let x = if reinitialized { 2.1 } else { 10.0 };
            s.push_amcl(t, Pose2::new(x, 2.0, 0.0), TIGHT);
            if let Some(r) = s.push_ble(t, Pose2::new(2.0, 2.0, 0.0), BLE) {
                reinitialized = true;
                out.push(r);
            }
        }
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].t_s, 3.0);
    }

    #[test]
    fn supervisor_short_disagreement_never_fires() {
        let mut s = sup();
        // 2.5 s wrong, 1 s right, repeated: never 3 s in a row.
        let r = drive(&mut s, (0..200).map(|k| k as f64 * 0.5), |t| if t % 3.5 < 2.75 { Pose2::new(10.0, 2.0, 0.0) } else { Pose2::new(2.0, 2.0, 0.0) });
        assert!(r.is_empty());
        assert!(s.stats().episodes > 20, "{:?}", s.stats());
    }

    #[test]
    fn supervisor_sigma_floor_widens_the_ble_covariance() {
        let mut s = Supervisor::new(SupervisorConfig::default()).unwrap();
        // 2 m apart: outside the gate with the raw covariances (3.9), inside with the 1 m floor (1.77).
        let r = drive(&mut s, (0..20).map(|k| k as f64), |_| Pose2::new(4.0, 2.0, 0.0));
        assert!(r.is_empty());
        assert!((s.last_distance().unwrap() - 2.0 / 1.26f64.sqrt()).abs() < 1e-12);
        let mut s = sup();
        let r = drive(&mut s, (0..20).map(|k| k as f64), |_| Pose2::new(4.0, 2.0, 0.0));
        assert_eq!(r.len(), 2);
    }

    #[test]
    fn supervisor_ble_heading_when_its_spread_is_small() {
        let mut s = sup();
        let mut out = Vec::new();
        for k in 0..10 {
            let t = k as f64;
            s.push_amcl(t, Pose2::new(10.0, 2.0, 1.0), TIGHT);
            out.extend(s.push_ble_with_heading(t, Pose2::new(2.0, 2.0, -0.5), BLE, Some(0.01)));
        }
        assert_eq!(out.len(), 1);
        assert_eq!((out[0].pose.theta, out[0].var_theta_rad2, out[0].heading_source), (-0.5, 0.01, HeadingSource::Ble));
        // A wide BLE heading is not used.
        let mut s = sup();
        let mut out = Vec::new();
        for k in 0..10 {
            let t = k as f64;
            s.push_amcl(t, Pose2::new(10.0, 2.0, 1.0), TIGHT);
            out.extend(s.push_ble_with_heading(t, Pose2::new(2.0, 2.0, -0.5), BLE, Some(1.0)));
        }
        assert_eq!(out[0].heading_source, HeadingSource::Amcl);
    }

    #[test]
    fn supervisor_nan_and_singular_are_counted_skips() {
        let mut s = sup();
        s.push_amcl(f64::NAN, Pose2::new(1.0, 1.0, 0.0), TIGHT);
        s.push_amcl(0.0, Pose2::new(f64::INFINITY, 1.0, 0.0), TIGHT);
        s.push_amcl(0.0, Pose2::new(1.0, 1.0, f64::NAN), TIGHT);
        s.push_amcl(0.0, Pose2::new(1.0, 1.0, 0.0), Cov2 { xx: f64::NAN, yy: 1.0, xy: 0.0 });
        assert_eq!(s.stats().skipped.non_finite, 4);
        s.push_amcl(0.0, Pose2::new(1.0, 1.0, 0.0), Cov2 { xx: -1.0, yy: 1.0, xy: 0.0 });
        s.push_amcl(0.0, Pose2::new(1.0, 1.0, 0.0), Cov2 { xx: 1.0, yy: 1.0, xy: 2.0 });
        assert_eq!(s.stats().skipped.singular_covariance, 2);
        assert_eq!(s.stats().amcl_poses, 0);
        assert!(s.push_ble(0.0, Pose2::new(1.0, 1.0, 0.0), BLE).is_none());
        assert_eq!(s.stats().skipped.no_amcl_yet, 1);
        // Both covariances zero: the sum is singular, no distance.
        let zero = Cov2::default();
        s.push_amcl(1.0, Pose2::new(1.0, 1.0, 0.0), zero);
        assert!(s.push_ble(1.0, Pose2::new(5.0, 1.0, 0.0), zero).is_none());
        assert_eq!(s.stats().skipped.singular_covariance, 3);
        assert_eq!(s.stats().comparisons, 0);
        assert!(s.push_ble(1.5, Pose2::new(5.0, f64::NAN, 0.0), BLE).is_none());
        assert_eq!(s.stats().skipped.non_finite, 5);
        // A zero AMCL covariance with a real BLE one is fine.
        assert!(s.push_ble(1.5, Pose2::new(1.0, 1.0, 0.0), BLE).is_none());
        assert_eq!(s.stats().comparisons, 1);
    }

    #[test]
    fn supervisor_time_backwards_stale_and_wide_are_counted_skips() {
        let mut s = sup();
        s.push_amcl(10.0, Pose2::new(1.0, 1.0, 0.0), TIGHT);
        s.push_amcl(9.0, Pose2::new(1.0, 1.0, 0.0), TIGHT);
        assert_eq!(s.stats().skipped.time_backwards, 1);
        assert!(s.push_ble(10.0, Pose2::new(1.0, 1.0, 0.0), BLE).is_none());
        assert!(s.push_ble(9.5, Pose2::new(1.0, 1.0, 0.0), BLE).is_none());
        assert_eq!(s.stats().skipped.time_backwards, 2);
        assert!(s.push_ble(11.5, Pose2::new(1.0, 1.0, 0.0), BLE).is_none());
        assert_eq!(s.stats().skipped.stale, 1);
        assert!(s.push_ble(11.5, Pose2::new(1.0, 1.0, 0.0), Cov2 { xx: 9.0, yy: 0.1, xy: 0.0 }).is_none());
        assert_eq!(s.stats().skipped.ble_too_uncertain, 1);
        assert_eq!(s.stats().comparisons, 1);
        let e = PoseEstimate { t_s: 12.0, x_m: 1.0, y_m: 1.0, theta_rad: None, method: "pf".into(), covariance: None };
        assert!(s.push_ble_estimate(&e).is_none());
        s.push_amcl_estimate(&e);
        assert_eq!(s.stats().skipped.no_covariance, 2);
    }

    #[test]
    fn supervisor_stale_amcl_pose_never_fires() {
        let mut s = sup();
        s.push_amcl(0.0, Pose2::new(10.0, 2.0, 0.0), TIGHT);
        for k in 0..30 {
            assert!(s.push_ble(2.0 + k as f64, Pose2::new(2.0, 2.0, 0.0), BLE).is_none());
        }
        assert_eq!(s.stats().skipped.stale, 30);
    }

    #[test]
    fn supervisor_config_is_validated() {
        for bad in [
            SupervisorConfig { gate: 0.0, ..Default::default() },
            SupervisorConfig { gate: f64::NAN, ..Default::default() },
            SupervisorConfig { hold_s: -1.0, ..Default::default() },
            SupervisorConfig { cooldown_s: f64::INFINITY, ..Default::default() },
            SupervisorConfig { max_ble_sigma_m: 0.0, ..Default::default() },
            SupervisorConfig { max_age_s: f64::NAN, ..Default::default() },
            SupervisorConfig { max_age_s: 0.0, ..Default::default() },
            SupervisorConfig { yaw_variance_rad2: 0.0, ..Default::default() },
            SupervisorConfig { ble_sigma_floor_m: -0.1, ..Default::default() },
            SupervisorConfig { ble_heading_max_var_rad2: f64::NAN, ..Default::default() },
        ] {
            assert!(Supervisor::new(bad.clone()).is_err(), "{bad:?}");
        }
        assert!(Supervisor::new(SupervisorConfig { max_age_s: f64::INFINITY, ..Default::default() }).is_ok());
        assert!(DisagreementGate::new(-1.0, 1.0, 1.0).is_err());
    }

    #[test]
    fn supervisor_gate_ignores_nan_and_backwards_time() {
        let mut g = DisagreementGate::new(3.0, 2.0, 5.0).unwrap();
        assert!(!g.step(0.0, 10.0));
        assert!(!g.step(1.0, f64::NAN));
        assert_eq!(g.disagreeing_since(), Some(0.0));
        assert!(!g.step(0.5, 10.0));
        assert!(g.step(2.0, f64::INFINITY));
        assert!(g.in_cooldown(6.9) && !g.in_cooldown(7.0));
        g.reset();
        assert!(!g.in_cooldown(3.0));
    }

    fn cov_strategy() -> impl Strategy<Value = Cov2> {
        (0.001f64..4.0, 0.001f64..4.0, -0.99f64..0.99).prop_map(|(a, b, r)| Cov2 { xx: a, yy: b, xy: r * (a * b).sqrt() })
    }

    proptest! {
        #[test]
        fn supervisor_prop_mahalanobis_symmetric_and_scaled(
            ax in -50.0f64..50.0, ay in -50.0f64..50.0, bx in -50.0f64..50.0, by in -50.0f64..50.0,
            ca in cov_strategy(), cb in cov_strategy(), k in 0.1f64..10.0,
        ) {
            let (a, b) = (Point2::new(ax, ay), Point2::new(bx, by));
            let d1 = mahalanobis(a, ca, b, cb).unwrap();
            let d2 = mahalanobis(b, cb, a, ca).unwrap();
            prop_assert!((d1 - d2).abs() <= 1e-9 * (1.0 + d1));
            // Scaling both covariances by k^2 divides the distance by k.
            let s = |c: Cov2| Cov2 { xx: c.xx * k * k, yy: c.yy * k * k, xy: c.xy * k * k };
            let d3 = mahalanobis(a, s(ca), b, s(cb)).unwrap();
            prop_assert!((d3 * k - d1).abs() <= 1e-8 * (1.0 + d1));
            // With an isotropic sum it is the Euclidean distance over sigma.
            let iso = Cov2 { xx: ca.xx, yy: ca.xx, xy: 0.0 };
            let d4 = mahalanobis(a, iso, b, iso).unwrap();
            prop_assert!((d4 - a.distance(&b) / (2.0 * ca.xx).sqrt()).abs() <= 1e-9 * (1.0 + d4));
        }

        #[test]
        fn supervisor_prop_gate_symmetric_in_its_inputs(
            steps in proptest::collection::vec((0.01f64..2.0, -20.0f64..20.0, -20.0f64..20.0), 1..80),
            ca in cov_strategy(), cb in cov_strategy(),
        ) {
            // Swapping which stream is AMCL and which is BLE gives the same firings.
            let cfg = SupervisorConfig { max_ble_sigma_m: 10.0, hold_s: 1.5, cooldown_s: 4.0, ble_sigma_floor_m: 0.0, ..Default::default() };
            let (mut s1, mut s2) = (Supervisor::new(cfg.clone()).unwrap(), Supervisor::new(cfg).unwrap());
            let mut t = 0.0;
            let (mut f1, mut f2) = (Vec::new(), Vec::new());
            for (dt, x, y) in steps {
                t += dt;
                let (p, q) = (Pose2::new(x, y, 0.0), Pose2::new(0.0, 0.0, 0.0));
                s1.push_amcl(t, p, ca);
                f1.extend(s1.push_ble(t, q, cb).map(|r| (r.t_s, r.distance)));
                s2.push_amcl(t, q, cb);
                f2.extend(s2.push_ble(t, p, ca).map(|r| (r.t_s, r.distance)));
            }
            prop_assert_eq!(f1.len(), f2.len());
            for (a, b) in f1.iter().zip(&f2) {
                prop_assert_eq!(a.0, b.0);
                prop_assert!((a.1 - b.1).abs() <= 1e-9 * (1.0 + a.1));
            }
        }

        #[test]
        fn supervisor_prop_gate_fires_only_after_hold_and_respects_cooldown(
            steps in proptest::collection::vec((0.01f64..1.0, 0.0f64..6.0), 1..200),
            hold in 0.0f64..3.0, cooldown in 0.0f64..5.0,
        ) {
            let mut g = DisagreementGate::new(3.0, hold, cooldown).unwrap();
            let mut t = 0.0;
            let mut above_since: Option<f64> = None;
            let mut last_fire: Option<f64> = None;
            for (dt, d) in steps {
                t += dt;
                let cooling = last_fire.is_some_and(|f| t < f + cooldown);
                if cooling || d <= 3.0 { above_since = None; } else if above_since.is_none() { above_since = Some(t); }
                let fired = g.step(t, d);
                if fired {
                    // Every step since the start of the episode was above the threshold for >= hold.
                    let since = above_since.unwrap();
                    prop_assert!(t - since >= hold);
                    prop_assert!(!cooling);
                    last_fire = Some(t);
                    above_since = None;
                } else if let Some(since) = above_since {
                    prop_assert!(t - since < hold);
                }
            }
        }

        #[test]
        fn supervisor_prop_never_panics_on_garbage(
            xs in proptest::collection::vec((any::<f64>(), any::<f64>(), any::<f64>(), any::<f64>(), any::<f64>(), any::<bool>()), 0..60),
        ) {
            let mut s = sup();
            for (t, x, y, v, c, amcl) in xs {
                let cov = Cov2 { xx: v, yy: v.abs(), xy: c };
                if amcl { s.push_amcl(t, Pose2::new(x, y, c), cov); } else if let Some(r) = s.push_ble(t, Pose2::new(x, y, 0.0), cov) {
                    prop_assert!(r.distance > 3.0 && r.pose.x.is_finite());
                }
            }
            let st = s.stats();
            prop_assert!(st.comparisons <= st.ble_fixes && st.reinits <= st.episodes);
        }
    }
}
