//! [`Amcl`]: adaptive (KLD-sampling), augmented Monte Carlo localization
//! with a laser, as nav2_amcl runs it.

use std::sync::Arc;


use super::cluster::{AmclEstimate, Clusterer};
use super::kld::{limit_table, Binning, KeySet};
use super::LaserModel;
use crate::error::{finite, non_negative, positive, Error, Result};
use crate::world::grid::OccupancyGrid;
use crate::world::laser::LaserScan;
use crate::pf::{GaussianAround, MapConstraint, MotionModel, OdomDelta, ParticleSource, Particles, RecoveryAverages, Restricted, UpdateGate};
use crate::Pose2;

/// The filter's parameters, nav2_amcl's names and defaults.
///
/// Requires (checked by [`AmclConfig::validate`]): `1 <= min_particles <=
/// max_particles`; `0 < pf_err < 1`; finite `pf_z`; bin sizes `> 0`;
/// `0 <= alpha_slow < alpha_fast <= 1` or both 0 (no random injection);
/// `resample_interval >= 1`; finite thresholds `>= 0`.
///
/// Reference: nav2_amcl parameters (`min_particles`, `max_particles`,
/// `pf_err`, `pf_z`, `recovery_alpha_slow`, `recovery_alpha_fast`,
/// `resample_interval`, `update_min_d`, `update_min_a`); Probabilistic
/// Robotics tables 8.3 and 8.4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AmclConfig {
    /// Fewest particles after resampling (`min_particles`, 500).
    pub min_particles: usize,
    /// Most particles, and the count of global localization (`max_particles`, 2000).
    pub max_particles: usize,
    /// KLD error bound epsilon (`pf_err`, 0.05).
    pub pf_err: f64,
    /// KLD normal quantile, used as nav2 uses it (`pf_z`, 0.99; see
    /// [`super::kld`]: pass [`super::normal_upper_quantile`]`(0.01)` for a
    /// true 99 %).
    pub pf_z: f64,
    /// Histogram bin edge in x and y, m (nav2's kd-tree: 0.5).
    pub bin_xy_m: f64,
    /// Histogram bin in heading, rad (nav2: 10 degrees).
    pub bin_theta_rad: f64,
    /// Decay rate of the long-term likelihood average (`recovery_alpha_slow`,
    /// nav2 default 0: off; 0.001 suggested).
    pub alpha_slow: f64,
    /// Decay rate of the short-term average (`recovery_alpha_fast`, default
    /// 0: off; 0.1 suggested).
    pub alpha_fast: f64,
    /// Resample every this many updates (`resample_interval`, 1).
    pub resample_interval: usize,
    /// Translation that triggers an update, m (`update_min_d`, 0.25).
    pub update_min_d_m: f64,
    /// Rotation that triggers an update, rad (`update_min_a`, 0.2).
    pub update_min_a_rad: f64,
}

impl Default for AmclConfig {
    /// nav2_amcl's defaults (recovery off).
    fn default() -> Self {
        AmclConfig {
            min_particles: 500,
            max_particles: 2000,
            pf_err: 0.05,
            pf_z: 0.99,
            bin_xy_m: 0.5,
            bin_theta_rad: 10f64.to_radians(),
            alpha_slow: 0.0,
            alpha_fast: 0.0,
            resample_interval: 1,
            update_min_d_m: 0.25,
            update_min_a_rad: 0.2,
        }
    }
}

impl AmclConfig {
    /// Checks every parameter (see the type's docs).
    pub fn validate(&self) -> Result<()> {
        if self.min_particles == 0 || self.min_particles > self.max_particles {
            return Err(Error::InvalidParameter {
                name: "min_particles",
                value: format!("{} (max {})", self.min_particles, self.max_particles),
                why: "must be in 1..=max_particles",
            });
        }
        let e = positive("pf_err", self.pf_err)?;
        if e >= 1.0 {
            return Err(Error::InvalidParameter { name: "pf_err", value: e.to_string(), why: "must be < 1" });
        }
        finite("pf_z", self.pf_z)?;
        positive("bin_xy_m", self.bin_xy_m)?;
        positive("bin_theta_rad", self.bin_theta_rad)?;
        RecoveryAverages::validate_rates(self.alpha_slow, self.alpha_fast)?;
        if self.resample_interval == 0 {
            return Err(Error::InvalidParameter { name: "resample_interval", value: "0".into(), why: "must be >= 1" });
        }
        non_negative("update_min_d_m", self.update_min_d_m)?;
        non_negative("update_min_a_rad", self.update_min_a_rad)?;
        Ok(())
    }

    /// The update thresholds as an [`UpdateGate`] (no time trigger, as nav2).
    pub fn gate(&self) -> UpdateGate {
        UpdateGate { min_trans_m: self.update_min_d_m, min_rot_rad: self.update_min_a_rad, max_interval_s: f64::INFINITY }
    }

    fn augmented(&self) -> bool {
        self.alpha_fast > 0.0
    }
}

/// What one [`Amcl::update`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AmclUpdate {
    /// True when the set was resampled (KLD).
    pub resampled: bool,
    /// Particles drawn from the injection source at this resampling.
    pub injected: usize,
    /// Particles after the update.
    pub n_particles: usize,
    /// Histogram bins the new set occupies (0 when not resampled).
    pub occupied_bins: usize,
    /// `ln` of the weighted mean laser likelihood `sum w_i p(z | x_i)`
    /// (`-inf` when `recovered`).
    pub log_mean_likelihood: f64,
    /// Probability with which each resampled particle came from the source:
    /// `max(augmented MCL's 1 - w_fast / w_slow, forced)`.
    pub injection_probability: f64,
    /// True when the weights were degenerate (NaN, or all zero) and were
    /// reset to equal: counted in [`AmclStats::weight_resets`].
    pub recovered: bool,
}

/// Counters since construction.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AmclStats {
    /// Measurement updates.
    pub updates: u64,
    /// KLD resamplings.
    pub resamples: u64,
    /// Resamplings that injected at least one particle.
    pub injection_events: u64,
    /// Particles injected in all.
    pub injected_particles: u64,
    /// Updates whose weights were degenerate and reset.
    pub weight_resets: u64,
    /// Calls of [`Amcl::init_global`].
    pub global_inits: u64,
    /// Calls of [`Amcl::init_pose`].
    pub pose_inits: u64,
    /// Calls of [`Amcl::replace_lightest`] that replaced particles.
    pub replacements: u64,
}


/// Adaptive augmented MCL on an occupancy grid.
///
/// Requires a valid [`AmclConfig`] and a grid with a free cell. Starts with
/// `max_particles` particles spread over free space (as
/// [`Amcl::init_global`] without counting it). Log-weights are normalized
/// after every update; poses are never NaN for finite inputs.
///
/// Resampling draws particles one by one, multinomially from the weights
/// (or, with the injection probability, from the source), and stops as soon
/// as the count reaches `clamp(kld_bound(k), min, max)` for the `k` bins
/// occupied so far, so the final count equals that limit for the final `k`.
///
/// Two departures from nav2_amcl, shared with [`crate::pf::ParticleFilter`]:
/// the likelihood averages are bias-corrected (plain means until `1 /
/// alpha` updates; nav2 starts them at the first value) and are fed the
/// weighted mean likelihood `sum w_i p_i` (nav2 divides the weight total by
/// the particle count, which with a varying count moves `w_fast / w_slow`
/// by itself); after an injection `w_fast` restarts from `w_slow` (nav2
/// zeroes both, disabling recovery for about `1 / alpha_slow` updates).
///
/// Reference: Probabilistic Robotics tables 8.3 and 8.4; nav2_amcl `pf.c`
/// (`pf_update_sensor`, `pf_update_resample`, `pf_init`, `pf_init_model`).
#[derive(Debug, Clone)]
pub struct Amcl {
    cfg: AmclConfig,
    map: MapConstraint,
    bins: Binning,
    limits: Vec<usize>,
    particles: Particles,
    next: Particles,
    weights: Vec<f64>,
    cumulative: Vec<f64>,
    occupied: KeySet,
    clusterer: Clusterer,
    order: Vec<usize>,
    averages: RecoveryAverages,
    updates_since_resample: usize,
    estimate: AmclEstimate,
    stats: AmclStats,
}

impl Amcl {
    /// A filter on `grid`, its particles uniform over free space (seeded
    /// with 0: call an `init_*` with your generator to choose).
    pub fn new(cfg: AmclConfig, grid: Arc<OccupancyGrid>) -> Result<Self> {
        cfg.validate()?;
        let map = MapConstraint::new(grid, 0.0)?;
        let max = cfg.max_particles;
        let mut a = Amcl {
            cfg,
            map,
            bins: Binning::new(cfg.bin_xy_m, cfg.bin_theta_rad),
            limits: limit_table(cfg.min_particles, max, cfg.pf_err, cfg.pf_z),
            particles: Particles::with_len(0),
            next: Particles::with_len(0),
            weights: Vec::with_capacity(max),
            cumulative: Vec::with_capacity(max),
            occupied: KeySet::with_capacity_and_hasher(2 * max, Default::default()),
            clusterer: Clusterer::default(),
            order: Vec::with_capacity(max),
            averages: RecoveryAverages::default(),
            updates_since_resample: 0,
            estimate: AmclEstimate::default(),
            stats: AmclStats::default(),
        };
        for v in [&mut a.particles, &mut a.next] {
            v.x.reserve(max);
            v.y.reserve(max);
            v.theta.reserve(max);
            v.log_w.reserve(max);
        }
        let free = a.map.clone();
        a.fill_from(max, &free.free_space(), &mut crate::seeded_rng(0));
        Ok(a)
    }

    /// The configuration.
    pub fn config(&self) -> &AmclConfig {
        &self.cfg
    }

    /// The grid.
    pub fn grid(&self) -> &OccupancyGrid {
        self.map.grid()
    }

    /// The map constraint (grid and its free cells); `free_space()` on it
    /// is the uniform source of laser-only recovery.
    pub fn map(&self) -> &MapConstraint {
        &self.map
    }

    /// The particle set (log-weights normalized).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// Counters since construction.
    pub fn stats(&self) -> AmclStats {
        self.stats
    }

    /// The heaviest cluster's estimate after the last update or initialization.
    pub fn estimate(&self) -> AmclEstimate {
        self.estimate
    }

    /// `max(0, 1 - w_fast / w_slow)`: the augmented-MCL injection
    /// probability at the next resampling (0 with recovery off or before
    /// the first update).
    pub fn injection_probability(&self) -> f64 {
        if !self.cfg.augmented() {
            return 0.0;
        }
        self.averages.injection_probability()
    }

    /// `ln w_slow` and `ln w_fast` (`-inf` before the first update).
    pub fn likelihood_averages(&self) -> (f64, f64) {
        self.averages.logs()
    }

    /// Global localization: `max_particles` particles uniform over free
    /// space with uniform headings (nav2's `global_localization` service).
    pub fn init_global<R: rand::Rng + ?Sized>(&mut self, rng: &mut R) {
        let map = self.map.clone();
        self.fill_from(self.cfg.max_particles, &map.free_space(), rng);
        self.stats.global_inits += 1;
    }

    /// Restarts around `pose`: `max_particles` particles, independent
    /// Gaussians on x, y (`sigma_xy_m`) and heading (`sigma_theta_rad`), as
    /// nav2's `/initialpose` handler (`pf_init` with `pf_init_model`; nav2
    /// takes the full covariance of the message, we take its diagonal).
    /// Samples in non-free cells are redrawn (then uniform over free space
    /// after 64 tries). Errors as [`GaussianAround::new`].
    pub fn init_pose<R: rand::Rng + ?Sized>(&mut self, pose: Pose2, sigma_xy_m: f64, sigma_theta_rad: f64, rng: &mut R) -> Result<()> {
        let src = GaussianAround::new(pose, sigma_xy_m, sigma_theta_rad)?;
        self.init_from(self.cfg.max_particles, &src, rng);
        self.stats.pose_inits += 1;
        Ok(())
    }

    /// Restarts with `n` particles (clipped to `min..=max_particles`) from
    /// `src`, restricted to free space, with equal weights; resets the
    /// likelihood averages.
    pub fn init_from<S: ParticleSource, R: rand::Rng + ?Sized>(&mut self, n: usize, src: &S, rng: &mut R) {
        let n = n.clamp(self.cfg.min_particles, self.cfg.max_particles);
        let map = self.map.clone();
        self.fill_from(n, &Restricted { inner: src, map: &map, tries: 64 }, rng);
    }

    fn fill_from<S: ParticleSource, R: rand::Rng + ?Sized>(&mut self, n: usize, src: &S, rng: &mut R) {
        let p = &mut self.particles;
        p.x.clear();
        p.y.clear();
        p.theta.clear();
        p.log_w.clear();
        for _ in 0..n {
            let s = src.sample(rng);
            p.x.push(s.x);
            p.y.push(s.y);
            p.theta.push(s.theta);
        }
        p.log_w.resize(n, -(n as f64).ln());
        self.averages = RecoveryAverages::default();
        self.updates_since_resample = 0;
        self.refresh_estimate();
    }

    /// Moves every particle with `motion` (nav2 does not test the map
    /// here: particles driven into walls lose their weight to the laser).
    pub fn predict<M: MotionModel, R: rand::Rng + ?Sized>(&mut self, motion: &M, delta: &OdomDelta, dt_s: f64, rng: &mut R) {
        motion.predict(&mut self.particles, delta, dt_s, rng);
    }

    /// Weighs with `model` and `scan`, then as [`Amcl::update_with`] with
    /// nothing else and no forced injection.
    pub fn update<L: LaserModel, S: ParticleSource, R: rand::Rng + ?Sized>(
        &mut self,
        model: &L,
        scan: &LaserScan,
        inject: &S,
        rng: &mut R,
    ) -> AmclUpdate {
        self.update_with(|p| model.weigh(p, scan), |_| {}, inject, 0.0, rng)
    }

    /// [`Amcl::update`] with injection uniform over free space (laser-only
    /// recovery, nav2's `uniformPoseGenerator`).
    pub fn update_free_space<L: LaserModel, R: rand::Rng + ?Sized>(&mut self, model: &L, scan: &LaserScan, rng: &mut R) -> AmclUpdate {
        let map = self.map.clone();
        self.update(model, scan, &map.free_space(), rng)
    }

    /// One measurement update with caller-supplied weighing.
    ///
    /// 1. `laser` adds the laser log-likelihood to `log_w`; its weighted mean
    ///    feeds the `w_slow` / `w_fast` averages (so another sensor's
    ///    changing scale cannot fake a collapse).
    /// 2. `extra` adds any other log-likelihood (BLE in the fused localizer).
    /// 3. Every `resample_interval`-th update, or when `forced > 0`, KLD
    ///    resampling; each new particle comes from `inject` (restricted to
    ///    free space) with probability `max(injection_probability, forced)`.
    /// 4. The heaviest cluster's estimate is refreshed.
    ///
    /// Degenerate weights (a NaN likelihood, or all `-inf`) are reset to
    /// equal and counted; the update then still resamples as scheduled.
    pub fn update_with<W, X, S, R>(&mut self, laser: W, extra: X, inject: &S, forced: f64, rng: &mut R) -> AmclUpdate
    where
        W: FnOnce(&mut Particles),
        X: FnOnce(&mut Particles),
        S: ParticleSource,
        R: rand::Rng + ?Sized,
    {
        self.stats.updates += 1;
        laser(&mut self.particles);
        let mut recovered = false;
        let log_mean = match self.particles.normalize_into(&mut self.weights) {
            Some(l) => l,
            None => {
                recovered = true;
                f64::NEG_INFINITY
            }
        };
        if !recovered && self.cfg.augmented() {
            self.averages.push(self.cfg.alpha_slow, self.cfg.alpha_fast, log_mean);
        }
        extra(&mut self.particles);
        if self.particles.normalize_into(&mut self.weights).is_none() {
            recovered = true;
        }
        if recovered {
            self.stats.weight_resets += 1;
        }
        let forced = if forced.is_nan() { 0.0 } else { forced.clamp(0.0, 1.0) };
        let p_inject = self.injection_probability().max(forced).min(1.0);
        self.updates_since_resample += 1;
        let due = self.updates_since_resample >= self.cfg.resample_interval || forced > 0.0;
        let (mut injected, mut k) = (0, 0);
        if due {
            (injected, k) = self.resample_kld(p_inject, inject, rng);
            self.updates_since_resample = 0;
            self.stats.resamples += 1;
            if injected > 0 {
                self.stats.injection_events += 1;
                self.stats.injected_particles += injected as u64;
                // Bounded recovery: restart the short-term average from the
                // long-term one instead of letting it spiral into randomness.
                self.averages.restart_fast();
            }
        }
        self.refresh_estimate();
        AmclUpdate {
            resampled: due,
            injected,
            n_particles: self.particles.len(),
            occupied_bins: k,
            log_mean_likelihood: log_mean,
            injection_probability: p_inject,
            recovered,
        }
    }

    /// KLD resampling into `next`, then swapped in. Returns (injected, bins).
    /// Requires `weights` to hold the normalized weights of `particles`.
    fn resample_kld<S: ParticleSource, R: rand::Rng + ?Sized>(&mut self, p_inject: f64, inject: &S, rng: &mut R) -> (usize, usize) {
        let n_old = self.particles.len();
        self.cumulative.clear();
        let mut acc = 0.0;
        for &w in &self.weights[..n_old] {
            acc += w;
            self.cumulative.push(acc);
        }
        let total = acc;
        let next = &mut self.next;
        next.x.clear();
        next.y.clear();
        next.theta.clear();
        next.log_w.clear();
        self.occupied.clear();
        let (mut injected, max) = (0usize, self.cfg.max_particles);
        let restricted = Restricted { inner: inject, map: &self.map, tries: 64 };
        while next.x.len() < max {
            let pose = if n_old == 0 || (p_inject > 0.0 && rng.random::<f64>() < p_inject) {
                injected += 1;
                restricted.sample(rng)
            } else {
                let u = rng.random::<f64>() * total;
                // First index whose cumulative weight exceeds u.
                let i = self.cumulative.partition_point(|&c| c <= u).min(n_old - 1);
                Pose2::new(self.particles.x[i], self.particles.y[i], self.particles.theta[i])
            };
            next.x.push(pose.x);
            next.y.push(pose.y);
            next.theta.push(pose.theta);
            self.occupied.insert(self.bins.key(pose.x, pose.y, pose.theta));
            if next.x.len() >= self.limits[self.occupied.len().min(max)] {
                break;
            }
        }
        let n = next.x.len();
        next.log_w.resize(n, -(n as f64).ln());
        std::mem::swap(&mut self.particles, &mut self.next);
        (injected, self.occupied.len())
    }

    /// Replaces the `ceil(fraction * n)` lightest particles by draws from
    /// `src` (restricted to free space), sets all weights equal and restarts
    /// `w_fast` from `w_slow`: a re-initialization from another sensor's
    /// belief that keeps the best laser hypotheses. Returns how many were
    /// replaced (0 for a non-positive or NaN fraction).
    pub fn replace_lightest<S: ParticleSource, R: rand::Rng + ?Sized>(&mut self, fraction: f64, src: &S, rng: &mut R) -> usize {
        let n = self.particles.len();
        if fraction.is_nan() || fraction <= 0.0 || n == 0 {
            return 0;
        }
        let m = ((fraction.min(1.0) * n as f64).ceil() as usize).min(n);
        self.order.clear();
        self.order.extend(0..n);
        let lw = &self.particles.log_w;
        // NaN weights sort as the lightest.
        let key = |i: usize| if lw[i].is_nan() { f64::NEG_INFINITY } else { lw[i] };
        if m < n {
            self.order.select_nth_unstable_by(m, |&a, &b| key(a).total_cmp(&key(b)));
        }
        let restricted = Restricted { inner: src, map: &self.map, tries: 64 };
        for &i in &self.order[..m] {
            let s = restricted.sample(rng);
            self.particles.x[i] = s.x;
            self.particles.y[i] = s.y;
            self.particles.theta[i] = s.theta;
        }
        self.particles.reset_weights();
        self.averages.restart_fast();
        self.updates_since_resample = 0;
        self.stats.replacements += 1;
        self.refresh_estimate();
        m
    }

    fn refresh_estimate(&mut self) {
        // Degenerate weights are reset to equal here (never after an update,
        // which already checked them).
        let _ = self.particles.normalize_into(&mut self.weights);
        self.estimate = self.clusterer.estimate(&self.particles, &self.weights, &self.bins);
    }
}
