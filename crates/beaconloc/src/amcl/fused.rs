//! [`FusedLocalizer`]: AMCL on laser and BLE together, re-seeded from a
//! BLE-only posterior when the laser gets lost (thesis section 5.6).
//!
//! What each sensor contributes. The laser pins the pose to a few
//! centimetres once AMCL is in the right place, but in a building with
//! look-alike rooms it cannot tell which one, and after a kidnapping it
//! keeps tracking the wrong one (or, with uniform recovery, re-converges to
//! any look-alike). BLE beacons have identities: their RSSI is coarse (a
//! metre or two) but it knows the room. So:
//!
//! 1. AMCL's particles are weighed by the laser AND by the BLE RSSI
//!    likelihood (the same [`crate::pf::RssiLogNormal`] / [`crate::pf::RssiThroughWalls`] /
//!    [`crate::pf::RangeGaussian`] model and filtered RSSI as the BLE filter), which
//!    breaks the symmetry between look-alike places.
//! 2. A BLE-only particle filter (an [`OnlineLocator`] with the PF method,
//!    driven by the same odometry and kept in the map's free space) runs
//!    alongside and is never disturbed by the laser.
//! 3. Recovery draws from the BLE posterior instead of uniformly: when the
//!    laser likelihood collapses (augmented MCL's `1 - w_fast / w_slow`),
//!    and when AMCL and BLE disagree ([`DisagreementGate`]: Mahalanobis
//!    distance between the AMCL pose and the BLE fix, with both
//!    covariances, above a threshold for `hold_s`), which replaces the
//!    lightest `reinit_fraction` of AMCL's particles.
//!
//! Injected particles take their position from a BLE particle (drawn by
//! weight, plus a little jitter), their heading from it when the BLE
//! headings agree (circular std below `ble_heading_max_std_rad`) and
//! uniformly otherwise; they are restricted to free space.
//!
//! Streaming like [`OnlineLocator`]: push RSSI and odometry as they arrive,
//! push a scan to get a pose (or `None` when the robot has not moved enough
//! since the last update, as nav2). Bad input (non-finite or backwards
//! times, scans whose ranges do not match their spec, non-finite odometry)
//! is a counted skip ([`FusedStats`]), never a panic; NaN ranges are
//! skipped beam by beam by the laser models and counted.
//!
//! Reference: nav2_amcl `amcl_node.cpp` (`laserReceived`: odometry delta,
//! update thresholds, resampling, publishing the heaviest cluster);
//! Probabilistic Robotics section 8.3.5 (kidnapped robot, augmented MCL).

use std::sync::Arc;

use rand_distr::{Distribution, StandardNormal};

use super::filter::{Amcl, AmclConfig};
use super::supervisor::{mahalanobis, DisagreementGate};
use super::{AmclEstimate, LaserModel};
use crate::error::{non_negative, Error, Result};
use crate::world::grid::OccupancyGrid;
use crate::world::laser::LaserScan;
use crate::pipeline::ble_model::BleModel;
use crate::pipeline::config::{LocateConfig, LocateStats, Method};
use crate::pipeline::online::OnlineLocator;
use crate::pf::estimate::{estimate, Estimate, EstimateKind};
use crate::pf::{
    BeaconObs, MotionModel, OdomDelta, OdometryCalibration, OdometryCalibrator, ParticleSource, Particles, UpdateGate,
};
use crate::{wrap_angle, Beacon, OdomSample, PathLossModel, Pose2, PoseEstimate, RssiSample, SeededRng};

/// Which sensors the localizer uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FusionMode {
    /// nav2_amcl: laser only, recovery (if `alpha_fast > 0`) uniform over
    /// free space; RSSI samples are ignored (counted).
    LaserOnly,
    /// Laser and BLE weighing, recovery from the BLE posterior.
    Fused,
}

/// The fused localizer's parameters.
///
/// Requires a valid `amcl`; `gate_threshold > 0`, `gate_hold_s,
/// gate_cooldown_s >= 0`, `reinit_fraction` in [0, 1], `inject_jitter_xy_m
/// >= 0`, `ble_heading_max_std_rad >= 0`, finite; a finite `initial_pose`
/// with sigmas `>= 0` ([`FusedConfig::validate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusedConfig {
    /// Laser only or fused.
    pub mode: FusionMode,
    /// The AMCL filter.
    pub amcl: AmclConfig,
    /// Mahalanobis distance above which AMCL and BLE disagree (3.72: the
    /// chi-square 2-dof 99.9 % point).
    pub gate_threshold: f64,
    /// How long they must disagree before re-seeding, s.
    pub gate_hold_s: f64,
    /// Least time between two re-seedings, s.
    pub gate_cooldown_s: f64,
    /// Added to the BLE covariance's diagonal, squared, for the gate, m
    /// (as [`crate::amcl::supervisor::SupervisorConfig::ble_sigma_floor_m`]).
    pub ble_sigma_floor_m: f64,
    /// Fraction of AMCL's particles (the lightest) replaced from the BLE
    /// posterior when the gate fires.
    pub reinit_fraction: f64,
    /// Weigh AMCL's particles with the BLE likelihood too (fused mode).
    pub weigh_ble: bool,
    /// Std of the jitter added to injected BLE positions, m.
    pub inject_jitter_xy_m: f64,
    /// Injected particles take the BLE particle's heading when the BLE
    /// headings' circular std is below this, rad; else a uniform heading.
    pub ble_heading_max_std_rad: f64,
    /// Start around this pose (std in m and rad) instead of global
    /// localization over free space.
    pub initial_pose: Option<(Pose2, f64, f64)>,
    /// Seed of AMCL's random numbers (the BLE filter uses the
    /// [`LocateConfig`]'s seed).
    pub seed: u64,
    /// Calibrate the odometry online ([`crate::pf::odometry_gains`]) from
    /// the filter's own confident poses: AMCL then predicts with the
    /// corrected odometry. `None`: the odometry as it is.
    pub odometry_calibration: Option<OdometryCalibration>,
}

impl Default for FusedConfig {
    /// Fused; nav2_amcl's defaults with recovery on (alpha_slow 0.001,
    /// alpha_fast 0.1); gate 3.72 held 3 s, cooldown 10 s, a 1 m BLE sigma floor; half the
    /// particles re-seeded; 0.1 m jitter; BLE headings used below 20
    /// degrees of spread; global localization; seed 1.
    fn default() -> Self {
        FusedConfig {
            mode: FusionMode::Fused,
            amcl: AmclConfig { alpha_slow: 0.001, alpha_fast: 0.1, ..AmclConfig::default() },
            gate_threshold: 3.72,
            gate_hold_s: 3.0,
            gate_cooldown_s: 10.0,
            ble_sigma_floor_m: 1.0,
            reinit_fraction: 0.5,
            weigh_ble: true,
            inject_jitter_xy_m: 0.1,
            ble_heading_max_std_rad: 20f64.to_radians(),
            initial_pose: None,
            seed: 1,
            odometry_calibration: None,
        }
    }
}

impl FusedConfig {
    /// Checks every parameter (see the type's docs).
    pub fn validate(&self) -> Result<()> {
        self.amcl.validate()?;
        DisagreementGate::new(self.gate_threshold, self.gate_hold_s, self.gate_cooldown_s)?;
        let f = non_negative("reinit_fraction", self.reinit_fraction)?;
        if f > 1.0 {
            return Err(Error::InvalidParameter { name: "reinit_fraction", value: f.to_string(), why: "must be <= 1" });
        }
        non_negative("inject_jitter_xy_m", self.inject_jitter_xy_m)?;
        non_negative("ble_sigma_floor_m", self.ble_sigma_floor_m)?;
        non_negative("ble_heading_max_std_rad", self.ble_heading_max_std_rad)?;
        if let Some((p, sxy, st)) = self.initial_pose {
            crate::pf::GaussianAround::new(p, sxy, st)?;
        }
        if let Some(c) = &self.odometry_calibration {
            c.validate()?;
        }
        Ok(())
    }
}

/// Poses drawn from a BLE particle set: a particle by weight, its position
/// plus Gaussian jitter, its heading (when `use_heading`) or a uniform one.
///
/// Requires `cumulative` to be the running sum of the set's normalized
/// weights (built by [`BlePosterior::build`]).
#[derive(Debug, Clone, Copy)]
pub struct BlePosterior<'a> {
    particles: &'a Particles,
    cumulative: &'a [f64],
    jitter_xy_m: f64,
    use_heading: bool,
}

impl<'a> BlePosterior<'a> {
    /// A source over `particles`, using `buf` for the cumulative weights.
    /// Headings are used when their weighted circular std is below
    /// `heading_max_std_rad`. An empty set gives a source that returns the
    /// origin (callers restrict to free space, which replaces it).
    pub fn build(particles: &'a Particles, buf: &'a mut Vec<f64>, jitter_xy_m: f64, heading_max_std_rad: f64) -> Self {
        let w = particles.normalized_weights();
        buf.clear();
        let mut acc = 0.0;
        let (mut s, mut c) = (0.0, 0.0);
        for (i, &wi) in w.iter().enumerate() {
            acc += wi;
            buf.push(acc);
            let (si, ci) = particles.theta[i].sin_cos();
            s += wi * si;
            c += wi * ci;
        }
        let r = s.hypot(c).min(1.0);
        // Circular std sqrt(-2 ln R); R = 0 (no agreement) gives inf.
        let std = (-2.0 * r.ln()).sqrt();
        BlePosterior { particles, cumulative: buf, jitter_xy_m, use_heading: std < heading_max_std_rad }
    }

    /// True when injected headings come from the BLE particles.
    pub fn uses_heading(&self) -> bool {
        self.use_heading
    }
}

impl ParticleSource for BlePosterior<'_> {
    fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> Pose2 {
        let n = self.cumulative.len().min(self.particles.len());
        let t_uniform = std::f64::consts::PI * (2.0 * rng.random::<f64>() - 1.0);
        if n == 0 {
            return Pose2::new(0.0, 0.0, t_uniform);
        }
        let total = self.cumulative[n - 1];
        let u = rng.random::<f64>() * total;
        let i = self.cumulative[..n].partition_point(|&c| c <= u).min(n - 1);
        let (a, b): (f64, f64) = (StandardNormal.sample(rng), StandardNormal.sample(rng));
        let p = self.particles;
        let theta = if self.use_heading { wrap_angle(p.theta[i]) } else { t_uniform };
        Pose2::new(p.x[i] + self.jitter_xy_m * a, p.y[i] + self.jitter_xy_m * b, theta)
    }
}

/// What the localizer did since it was built.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FusedStats {
    /// Scans pushed.
    pub scans: u64,
    /// Scans that ran an AMCL update.
    pub updates: u64,
    /// Scans skipped as bad input: non-finite or backwards time, an invalid
    /// spec, or a range count that differs from the spec's.
    pub skipped_scans: u64,
    /// Scans not used because the robot had not moved enough (nav2's
    /// `update_min_d` / `update_min_a`).
    pub gated_scans: u64,
    /// NaN ranges in the used scans (skipped beam by beam).
    pub nan_ranges: u64,
    /// Odometry samples dropped: non-finite, or older than the last one.
    pub dropped_odometry: u64,
    /// RSSI samples ignored in laser-only mode.
    pub ignored_rssi: u64,
    /// Updates in which augmented MCL injected particles (laser likelihood
    /// collapse).
    pub collapse_injections: u64,
    /// Particles injected by augmented MCL.
    pub injected_particles: u64,
    /// Times the disagreement gate fired and AMCL was re-seeded from BLE.
    pub reinits: u64,
    /// Particles replaced by those re-seedings.
    pub reinit_particles: u64,
    /// AMCL updates whose weights were degenerate and reset.
    pub weight_resets: u64,
}

/// What the last update did (for the experiment's event log).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusedOutcome {
    /// Scan time, s.
    pub t_s: f64,
    /// AMCL's estimate after the update.
    pub estimate: AmclEstimate,
    /// The BLE fix (weighted mean and covariance of the BLE particles).
    pub ble_fix: Option<Estimate>,
    /// Mahalanobis distance between AMCL and BLE, when both exist.
    pub mahalanobis: Option<f64>,
    /// Particles injected by augmented MCL at this update.
    pub injected: usize,
    /// True when the disagreement gate fired at this update.
    pub reinit: bool,
    /// Particles after the update.
    pub n_particles: usize,
}

/// The BLE side: the BLE-only filter and the AMCL weighing.
struct Ble {
    locator: OnlineLocator,
    model: BleModel,
    receiver_z_m: Option<f64>,
    obs: Vec<BeaconObs>,
    out: Vec<PoseEstimate>,
    cumulative: Vec<f64>,
}

/// The streaming laser + BLE localizer (see the module docs).
///
/// Requires a grid with a free cell; in fused mode at least one beacon and
/// one path-loss model per beacon. Samples of each stream in time order;
/// every RSSI sample at or before an odometry sample's time pushed before
/// it (as [`OnlineLocator`]); odometry before the scans it moves.
pub struct FusedLocalizer<L: LaserModel, M: MotionModel> {
    cfg: FusedConfig,
    amcl: Amcl,
    laser: L,
    motion: M,
    ble: Option<Ble>,
    gate: DisagreementGate,
    update_gate: UpdateGate,
    rng: SeededRng,
    /// Latest odometry sample.
    odom: Option<(f64, Pose2)>,
    /// Time and odometry pose of the last AMCL update.
    last_update: Option<(f64, Pose2)>,
    last_scan_t: Option<f64>,
    stats: FusedStats,
    outcome: Option<FusedOutcome>,
    calibrator: Option<OdometryCalibrator>,
    /// The next scan updates whatever the motion (nav2's `request_nomotion_update`).
    force_update: bool,
}

impl<L: LaserModel, M: MotionModel> FusedLocalizer<L, M> {
    /// Builds the localizer. `locate` configures the BLE side (RSSI filter,
    /// staleness, the BLE particle filter and its likelihood, which also
    /// weighs AMCL's particles); its map is set to `grid` when it has none.
    /// In laser-only mode `beacons`, `models` and `locate` are not used.
    ///
    /// Errors: an invalid configuration, no free cell, or (fused) no
    /// beacons or a model count that differs from the beacon count.
    pub fn new(
        grid: Arc<OccupancyGrid>,
        laser: L,
        motion: M,
        beacons: &[Beacon],
        models: &[PathLossModel],
        locate: &LocateConfig,
        cfg: FusedConfig,
    ) -> Result<Self> {
        cfg.validate()?;
        let mut rng = crate::seeded_rng(cfg.seed);
        let mut amcl = Amcl::new(cfg.amcl, grid.clone())?;
        match cfg.initial_pose {
            Some((p, sxy, st)) => amcl.init_pose(p, sxy, st, &mut rng)?,
            None => amcl.init_global(&mut rng),
        }
        let ble = match cfg.mode {
            FusionMode::LaserOnly => None,
            FusionMode::Fused => {
                let mut lc = locate.clone();
                if lc.pf.map.is_none() {
                    lc.pf.map = Some(grid.clone());
                }
                let locator = OnlineLocator::new(beacons, models, &[], Method::ParticleFilter, &lc, true)?;
                Some(Ble {
                    locator,
                    model: BleModel::from_settings(&lc.pf)?,
                    receiver_z_m: lc.receiver_z_m,
                    obs: Vec::with_capacity(beacons.len()),
                    out: Vec::new(),
                    cumulative: Vec::new(),
                })
            }
        };
        let calibrator = cfg.odometry_calibration.map(OdometryCalibrator::new).transpose()?;
        Ok(FusedLocalizer {
            gate: DisagreementGate::new(cfg.gate_threshold, cfg.gate_hold_s, cfg.gate_cooldown_s)?,
            update_gate: cfg.amcl.gate(),
            cfg,
            amcl,
            laser,
            motion,
            ble,
            rng,
            odom: None,
            last_update: None,
            last_scan_t: None,
            stats: FusedStats::default(),
            outcome: None,
            calibrator,
            force_update: false,
        })
    }

    /// The odometry calibrator's gains ([`FusedConfig::odometry_calibration`]);
    /// `None` when not calibrating.
    pub fn odometry_gains(&self) -> Option<crate::pf::OdometryGains> {
        self.calibrator.as_ref().map(|c| c.gains())
    }

    /// The method label for poses.csv: `amcl` or `amcl-ble`.
    pub fn name(&self) -> &'static str {
        match self.cfg.mode {
            FusionMode::LaserOnly => "amcl",
            FusionMode::Fused => "amcl-ble",
        }
    }

    /// Feeds one RSSI sample to the BLE side (ignored, counted, in
    /// laser-only mode; bad samples are counted by the BLE side, see
    /// [`FusedLocalizer::ble_stats`]).
    pub fn push_rssi(&mut self, s: RssiSample) {
        match &mut self.ble {
            Some(b) => {
                b.locator.push_rssi(s, &mut b.out);
                b.out.clear();
            }
            None => self.stats.ignored_rssi += 1,
        }
    }

    /// Feeds one cumulative odometry pose (to AMCL's next prediction and to
    /// the BLE filter). A non-finite sample or one older than the last is
    /// dropped and counted.
    pub fn push_odom(&mut self, s: OdomSample) {
        let p = s.pose_in_odom;
        let ok = s.t_s.is_finite() && p.x.is_finite() && p.y.is_finite() && p.theta.is_finite();
        if !ok || self.odom.is_some_and(|(t, _)| s.t_s < t) {
            self.stats.dropped_odometry += 1;
            return;
        }
        self.odom = Some((s.t_s, p));
        if let Some(b) = &mut self.ble {
            b.locator.push_odom(s, &mut b.out);
            b.out.clear();
        }
    }

    /// Feeds one scan: predicts AMCL with the odometry since its last
    /// update, weighs (laser, and BLE in fused mode), resamples, checks the
    /// disagreement gate; returns the pose, or `None` when the scan was
    /// skipped (bad input, counted) or the robot has not moved enough since
    /// the last update. The first scan always updates. Without any
    /// odometry the robot is taken to stand still.
    pub fn push_scan(&mut self, scan: &LaserScan) -> Option<PoseEstimate> {
        self.stats.scans += 1;
        let t = scan.t_s;
        let bad = !t.is_finite()
            || self.last_scan_t.is_some_and(|l| t < l)
            || scan.spec.validate().is_err()
            || scan.ranges_m.len() != scan.spec.n_beams;
        if bad {
            self.stats.skipped_scans += 1;
            return None;
        }
        self.last_scan_t = Some(t);
        let odom_now = self.odom.map(|(_, p)| p).unwrap_or_default();
        let dt = self.last_update.map_or(1.0, |(t_prev, _)| t - t_prev);
        if let Some((t_prev, odom_prev)) = self.last_update {
            if !std::mem::take(&mut self.force_update) && !self.update_gate.should_update(odom_prev, odom_now, t - t_prev) {
                self.stats.gated_scans += 1;
                return None;
            }
            let mut delta = OdomDelta::between(odom_prev, odom_now);
            if let Some(c) = &self.calibrator {
                delta = c.corrected(&delta);
            }
            self.amcl.predict(&self.motion, &delta, t - t_prev, &mut self.rng);
        }
        self.last_update = Some((t, odom_now));
        self.stats.updates += 1;
        self.stats.nan_ranges += scan.ranges_m.iter().filter(|r| r.is_nan()).count() as u64;

        let laser = &self.laser;
        let (update, ble_fix, mahal, reinit) = match &mut self.ble {
            None => {
                let map = self.amcl.map().clone();
                let u = self.amcl.update_with(|p| laser.weigh(p, scan), |_| {}, &map.free_space(), 0.0, &mut self.rng);
                (u, None, None, false)
            }
            Some(b) => {
                let (beacons, models) = (b.locator.beacons(), b.locator.models());
                let absent = b.model.uses_absence();
                crate::pipeline::ble_model::observations(beacons, models, b.receiver_z_m, &b.locator.filtered(t), |_| true, absent, &mut b.obs);
                let ble_particles = b.locator.particles().expect("the BLE side runs the particle filter");
                let fix = estimate(ble_particles, EstimateKind::WeightedMean);
                let src =
                    BlePosterior::build(ble_particles, &mut b.cumulative, self.cfg.inject_jitter_xy_m, self.cfg.ble_heading_max_std_rad);
                let (obs, model, weigh_ble) = (&b.obs, &b.model, self.cfg.weigh_ble);
                let u = self.amcl.update_with(
                    |p| laser.weigh(p, scan),
                    |p| {
                        if weigh_ble && obs.iter().any(|o| o.heard()) {
                            model.weigh_over(p, obs, dt)
                        }
                    },
                    &src,
                    0.0,
                    &mut self.rng,
                );
                let e = self.amcl.estimate();
                // The BLE cloud is tighter than its error: the floor keeps
                // ordinary BLE error from looking like a kidnapping.
                let floor = self.cfg.ble_sigma_floor_m * self.cfg.ble_sigma_floor_m;
                let ble_cov = crate::Cov2 { xx: fix.covariance.xx + floor, yy: fix.covariance.yy + floor, xy: fix.covariance.xy };
                let d = mahalanobis(e.pose.position(), e.covariance, fix.pose.position(), ble_cov).unwrap_or(f64::NAN);
                let fire = self.gate.step(t, d);
                if fire {
                    let m = self.amcl.replace_lightest(self.cfg.reinit_fraction, &src, &mut self.rng);
                    self.stats.reinits += 1;
                    self.stats.reinit_particles += m as u64;
                }
                (u, Some(fix), d.is_finite().then_some(d), fire)
            }
        };
        if update.injected > 0 {
            self.stats.collapse_injections += 1;
            self.stats.injected_particles += update.injected as u64;
        }
        if update.recovered {
            self.stats.weight_resets += 1;
        }
        let e = self.amcl.estimate();
        if let (Some(c), Some((_, odom))) = (&mut self.calibrator, self.odom) {
            // A re-initialization moved the pose without the robot moving.
            let sd = if reinit { f64::INFINITY } else { e.covariance.xx.max(e.covariance.yy).sqrt() };
            c.observe(t, e.pose, sd, e.var_theta.sqrt(), odom);
        }
        self.outcome = Some(FusedOutcome {
            t_s: t,
            estimate: e,
            ble_fix,
            mahalanobis: mahal,
            injected: update.injected,
            reinit,
            n_particles: self.amcl.particles().len(),
        });
        Some(PoseEstimate {
            t_s: t,
            x_m: e.pose.x,
            y_m: e.pose.y,
            theta_rad: Some(e.pose.theta),
            method: self.name().to_string(),
            covariance: Some(e.covariance),
        })
    }

    /// AMCL's particles.
    pub fn particles(&self) -> &Particles {
        self.amcl.particles()
    }

    /// The AMCL filter.
    pub fn amcl(&self) -> &Amcl {
        &self.amcl
    }

    /// AMCL's current estimate.
    pub fn estimate(&self) -> AmclEstimate {
        self.amcl.estimate()
    }

    /// The BLE filter's particles (fused mode).
    pub fn ble_particles(&self) -> Option<&Particles> {
        self.ble.as_ref().and_then(|b| b.locator.particles())
    }

    /// The BLE fix now: weighted mean and covariance of the BLE particles
    /// (fused mode).
    pub fn ble_fix(&self) -> Option<Estimate> {
        self.ble_particles().map(|p| estimate(p, EstimateKind::WeightedMean))
    }

    /// The BLE side's own counters (dropped RSSI samples and so on).
    pub fn ble_stats(&self) -> Option<LocateStats> {
        self.ble.as_ref().map(|b| b.locator.stats())
    }

    /// The disagreement gate.
    pub fn gate(&self) -> &DisagreementGate {
        &self.gate
    }

    /// Counters since construction.
    pub fn stats(&self) -> FusedStats {
        self.stats
    }

    /// What the last update did.
    pub fn last_outcome(&self) -> Option<&FusedOutcome> {
        self.outcome.as_ref()
    }

    /// The configuration.
    pub fn config(&self) -> &FusedConfig {
        &self.cfg
    }

    /// The next scan updates the filter even when the robot has not moved
    /// (nav2_amcl's `request_nomotion_update` service).
    pub fn request_update(&mut self) {
        self.force_update = true;
    }

    /// Restarts AMCL uniformly over free space (nav2_amcl's
    /// `reinitialize_global_localization` service); the disagreement gate
    /// forgets its state.
    pub fn reinitialize_global(&mut self) {
        self.amcl.init_global(&mut self.rng);
        self.gate.reset();
    }

    /// Re-initializes AMCL around `pose` (nav2's `/initialpose`); the
    /// disagreement gate forgets its state.
    pub fn set_initial_pose(&mut self, pose: Pose2, sigma_xy_m: f64, sigma_theta_rad: f64) -> Result<()> {
        self.amcl.init_pose(pose, sigma_xy_m, sigma_theta_rad, &mut self.rng)?;
        self.gate.reset();
        Ok(())
    }
}
