//! The particle filter ([`ParticleFilter`]): predict, weigh, resample,
//! inject, estimate (augmented Monte Carlo localization).

use super::particles::gather_systematic;
use super::{
    estimate, resample, BeaconObs, Estimate, EstimateKind, GaussianAround, MapConstraint, MeasurementModel, MotionModel, OdomDelta,
    ParticleSource, Particles, PfConfig, RecoveryAverages, Resampler, ResamplerKind, Restricted, UniformBox,
};
use crate::error::Result;
use crate::{wrap_angle, Point2, Pose2};
use rand_distr::{Binomial, Distribution, StandardNormal};

/// What one [`ParticleFilter::update`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateOutcome {
    /// True when the set was resampled.
    pub resampled: bool,
    /// Number of random particles injected (augmented MCL).
    pub injected: usize,
    /// Effective sample size after weighing, before resampling.
    pub n_eff: f64,
    /// Weighted mean likelihood of the observations, `sum w_i p(z | x_i)`
    /// with the weights before the update (0 when it underflows; see
    /// `log_mean_likelihood`).
    pub mean_likelihood: f64,
    /// Its natural log (finite unless `recovered`).
    pub log_mean_likelihood: f64,
    /// True when every weight underflowed or a likelihood was NaN: the
    /// weights were reset to equal, nothing else was done.
    pub recovered: bool,
}

/// Augmented Monte Carlo localization over (x, y, theta).
///
/// Requires a valid [`PfConfig`]. Until [`ParticleFilter::init_uniform`] or
/// [`ParticleFilter::init_gaussian`] is called, all particles sit at the
/// origin.
///
/// Reference: Probabilistic Robotics table 8.3, p. 258 (augmented MCL);
/// nav2_amcl `pf.c` (`pf_update_sensor`, `pf_update_resample`); thesis 3.3.
#[derive(Debug, Clone)]
pub struct ParticleFilter {
    cfg: PfConfig,
    particles: Particles,
    scratch: Particles,
    weights: Vec<f64>,
    indices: Vec<usize>,
    /// Augmented MCL's likelihood averages.
    averages: RecoveryAverages,
    /// Occupancy grid the particles must stay in, when set.
    map: Option<MapConstraint>,
    /// Particles whose last motion step was blocked by the map.
    blocked_last_predict: usize,
}

impl ParticleFilter {
    /// A filter with `cfg.n_particles` particles at the origin.
    pub fn new(cfg: PfConfig) -> Result<Self> {
        cfg.validate()?;
        let n = cfg.n_particles;
        Ok(ParticleFilter {
            cfg,
            particles: Particles::with_len(n),
            scratch: Particles::with_len(n),
            weights: Vec::with_capacity(n),
            indices: Vec::with_capacity(n),
            averages: RecoveryAverages::default(),
            map: None,
            blocked_last_predict: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PfConfig {
        &self.cfg
    }

    /// The particle set (log-weights normalized after every update).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// Sets (or, with `None`, removes) the occupancy grid the particles
    /// must stay in (see [`super::map`]). Particles already in non-free cells are
    /// not moved: set the map before initializing.
    pub fn set_map(&mut self, map: Option<MapConstraint>) {
        self.map = map;
    }

    /// The map constraint, when set.
    pub fn map(&self) -> Option<&MapConstraint> {
        self.map.as_ref()
    }

    /// How many particles the map stopped in the last [`ParticleFilter::predict`].
    pub fn blocked_last_predict(&self) -> usize {
        self.blocked_last_predict
    }

    /// Draws every particle from `src` (restricted to free space when a map
    /// is set) with equal weights.
    pub fn init_from_source<S: ParticleSource, R: rand::Rng + ?Sized>(&mut self, src: &S, rng: &mut R) {
        self.init_from(src, rng);
    }

    fn init_from<S: ParticleSource, R: rand::Rng + ?Sized>(&mut self, src: &S, rng: &mut R) {
        let p = &mut self.particles;
        for i in 0..p.len() {
            let s = match &self.map {
                Some(m) => Restricted { inner: src, map: m, tries: 64 }.sample(rng),
                None => src.sample(rng),
            };
            p.x[i] = s.x;
            p.y[i] = s.y;
            p.theta[i] = s.theta;
        }
        p.reset_weights();
        self.reset_averages();
    }

    fn reset_averages(&mut self) {
        self.averages = RecoveryAverages::default();
    }

    /// Spreads the particles uniformly over the box `[min, max]` with uniform
    /// headings (global localization). Errors as [`UniformBox::new`].
    pub fn init_uniform<R: rand::Rng + ?Sized>(&mut self, min: Point2, max: Point2, rng: &mut R) -> Result<()> {
        let src = UniformBox::new(min, max)?;
        self.init_from(&src, rng);
        Ok(())
    }

    /// Draws the particles around `pose` (tracking from a known start).
    /// Errors as [`GaussianAround::new`].
    pub fn init_gaussian<R: rand::Rng + ?Sized>(
        &mut self,
        pose: Pose2,
        sigma_xy_m: f64,
        sigma_theta_rad: f64,
        rng: &mut R,
    ) -> Result<()> {
        let src = GaussianAround::new(pose, sigma_xy_m, sigma_theta_rad)?;
        self.init_from(&src, rng);
        Ok(())
    }

    /// Moves every particle with `motion` (see [`MotionModel`]). With a map
    /// set, a particle whose move crosses or ends in a non-free cell stays
    /// where it was and its weight is multiplied by the map's
    /// [`MapConstraint::blocked_weight`].
    pub fn predict<M: MotionModel, R: rand::Rng + ?Sized>(
        &mut self,
        motion: &M,
        delta: &OdomDelta,
        dt_s: f64,
        rng: &mut R,
    ) {
        self.blocked_last_predict = 0;
        if self.map.is_none() {
            motion.predict(&mut self.particles, delta, dt_s, rng);
            return;
        }
        let n = self.particles.len();
        if self.scratch.len() != n {
            self.scratch = Particles::with_len(n);
        }
        self.scratch.x.copy_from_slice(&self.particles.x);
        self.scratch.y.copy_from_slice(&self.particles.y);
        motion.predict(&mut self.particles, delta, dt_s, rng);
        if let Some(m) = &self.map {
            let penalty = m.blocked_weight().ln();
            self.blocked_last_predict = keep_in_free_space(m.grid(), &self.scratch, &mut self.particles, penalty);
        }
    }

    /// Probability `max(0, 1 - w_fast / w_slow)` that a resampled particle is
    /// replaced by a random one at the next resampling (0 before the first
    /// update or with augmentation off).
    ///
    /// Reference: Probabilistic Robotics table 8.3, line 12.
    pub fn injection_probability(&self) -> f64 {
        if !self.cfg.augmented() {
            return 0.0;
        }
        self.averages.injection_probability()
    }

    /// Weighs the particles with `model` and `obs`, updates the short- and
    /// long-term likelihood averages, resamples when `N_eff <
    /// resample_neff_frac * N` or when particles are injected, and replaces
    /// each resampled particle by one from `inject` with probability
    /// [`ParticleFilter::injection_probability`] (the count is drawn
    /// binomially, the rest resampled from the weights).
    ///
    /// Requires nothing of `obs`: an empty slice only refreshes the averages
    /// with likelihood 1. When a likelihood is NaN or every weight
    /// underflows the weights are reset to equal and the outcome says
    /// `recovered` (never NaN poses).
    ///
    /// Two documented departures from nav2_amcl. The averages are
    /// bias-corrected: the k-th likelihood since initialization enters with
    /// weight `max(alpha, 1/k)`, so they are plain means until `1 / alpha`
    /// updates have been seen (nav2_amcl and the book start them at 0, which
    /// keeps injection off for about `1 / alpha_slow` updates, 17 minutes at
    /// 1 Hz with 0.001). After an injection `w_fast` restarts from `w_slow`,
    /// so recovery injects at most about `alpha_fast * N` particles per
    /// update instead of spiralling into complete randomness (nav2_amcl
    /// resets both to 0 for that purpose, which again disables recovery for
    /// about `1 / alpha_slow` updates).
    ///
    /// Reference: Probabilistic Robotics table 8.3, p. 258; nav2_amcl
    /// `pf_update_sensor` / `pf_update_resample`.
    pub fn update<M: MeasurementModel, S: ParticleSource, R: rand::Rng + ?Sized>(
        &mut self,
        model: &M,
        obs: &[BeaconObs],
        inject: &S,
        rng: &mut R,
    ) -> UpdateOutcome {
        let n = self.particles.len();
        if self.scratch.len() != n {
            // Only if a custom motion model changed the set's size.
            self.scratch = Particles::with_len(n);
        }
        model.weigh(&mut self.particles, obs);
        let Some(sums) = self.particles.relative_weights(&mut self.weights) else {
            self.particles.reset_weights();
            return UpdateOutcome {
                resampled: false,
                injected: 0,
                n_eff: n as f64,
                mean_likelihood: 0.0,
                log_mean_likelihood: f64::NEG_INFINITY,
                recovered: true,
            };
        };
        let (log_mean, n_eff) = (sums.log_sum, sums.n_eff);

        let mut k = 0;
        if self.cfg.augmented() {
            // Bias-corrected averages: the k-th sample since initialization
            // gets weight max(alpha, 1/k), so early on they are plain means
            // rather than being dragged towards a zero start.
            self.averages.push(self.cfg.alpha_slow, self.cfg.alpha_fast, log_mean);
            let p = self.injection_probability();
            if p > 0.0 {
                k = Binomial::new(n as u64, p.min(1.0)).map(|b| b.sample(rng) as usize).unwrap_or(0);
            }
        }

        let resampled = k > 0 || n_eff < self.cfg.resample_neff_frac * n as f64;
        if !resampled {
            self.particles.shift_log_weights(log_mean);
        } else {
            let (src, dst) = (&self.particles, &mut self.scratch);
            if self.cfg.resampler == ResamplerKind::Systematic {
                // Fused: the walk copies the particles itself, skipping the
                // index array (a write and a read of n words). `sums.sum` is
                // bit-identical to the total `resample_n` would compute.
                if n > k {
                    let u0 = resample::systematic_offset(sums.sum, n - k, rng);
                    gather_systematic(&self.weights, n - k, sums.sum, u0, src, dst);
                }
            } else {
                self.cfg.resampler.resample_n(&self.weights, n - k, &mut self.indices, rng);
                for (j, &i) in self.indices.iter().enumerate() {
                    dst.x[j] = src.x[i];
                    dst.y[j] = src.y[i];
                    dst.theta[j] = src.theta[i];
                }
            }
            for j in n - k..n {
                let s = match &self.map {
                    Some(m) => Restricted { inner: inject, map: m, tries: 64 }.sample(rng),
                    None => inject.sample(rng),
                };
                dst.x[j] = s.x;
                dst.y[j] = s.y;
                dst.theta[j] = s.theta;
            }
            std::mem::swap(&mut self.particles, &mut self.scratch);
            self.particles.reset_weights();
            self.jitter(rng);
            if k > 0 {
                // Restart the short-term average from the long-term one so
                // the injection rate is bounded by about alpha_fast per
                // update instead of spiralling towards 1.
                self.averages.restart_fast();
            }
        }
        UpdateOutcome {
            resampled,
            injected: k,
            n_eff,
            mean_likelihood: log_mean.exp(),
            log_mean_likelihood: log_mean,
            recovered: false,
        }
    }

    fn jitter<R: rand::Rng + ?Sized>(&mut self, rng: &mut R) {
        let (sxy, st) = (self.cfg.jitter_xy_m, self.cfg.jitter_theta_rad);
        if sxy > 0.0 && self.map.is_some() {
            // `scratch` holds the pre-resampling set: free to overwrite.
            self.scratch.x.copy_from_slice(&self.particles.x);
            self.scratch.y.copy_from_slice(&self.particles.y);
        }
        let p = &mut self.particles;
        if sxy > 0.0 {
            for (x, y) in p.x.iter_mut().zip(p.y.iter_mut()) {
                let a: f64 = StandardNormal.sample(rng);
                let b: f64 = StandardNormal.sample(rng);
                *x += sxy * a;
                *y += sxy * b;
            }
        }
        if st > 0.0 {
            for t in p.theta.iter_mut() {
                let a: f64 = StandardNormal.sample(rng);
                *t = wrap_angle(*t + st * a);
            }
        }
        if let (true, Some(m)) = (sxy > 0.0, &self.map) {
            // Jitter is a numerical device, not evidence: undo it without penalty.
            keep_in_free_space(m.grid(), &self.scratch, &mut self.particles, 0.0);
        }
    }

    /// The estimate of kind `kind` (see [`estimate::estimate`]).
    pub fn estimate(&self, kind: EstimateKind) -> Estimate {
        estimate::estimate(&self.particles, kind)
    }
}

/// Puts back every particle of `now` whose straight move from `before`
/// leaves free space, adding `log_penalty` to its log-weight; returns how
/// many were put back.
fn keep_in_free_space(grid: &crate::world::grid::OccupancyGrid, before: &Particles, now: &mut Particles, log_penalty: f64) -> usize {
    let mut blocked = 0;
    for i in 0..now.len().min(before.len()) {
        let a = Point2::new(before.x[i], before.y[i]);
        let b = Point2::new(now.x[i], now.y[i]);
        if !grid.segment_is_free(a, b) {
            now.x[i] = a.x;
            now.y[i] = a.y;
            now.log_w[i] += log_penalty;
            blocked += 1;
        }
    }
    blocked
}
