//! A particle filter over the planar pose (x, y, theta), fusing odometry and
//! beacon observations: augmented Monte Carlo localization.
//!
//! - [`motion`]: how particles move ([`ThesisOdometry`], [`BookOdometry`],
//!   [`RandomWalk`]), thesis eq. 3.15-3.21.
//! - [`measurement`]: how they are weighed ([`RangeGaussian`], thesis
//!   eq. 3.24-3.28, and [`RssiLogNormal`]).
//! - [`resample`]: [`Systematic`] (the thesis's "SRR"), [`Stratified`],
//!   [`Multinomial`], [`Residual`].
//! - [`estimate`]: one pose from the set (thesis eq. 3.13).
//!
//! Particles are stored as structure-of-arrays with log-domain weights, and
//! [`ParticleFilter`] reuses its buffers, so a step allocates nothing.
//!
//! Reference: thesis sections 3.3 and 4.3; Probabilistic Robotics chapters
//! 4, 5, 8 (augmented MCL, table 8.3, p. 258); nav2_amcl `pf.c`.
//!
//! ```
//! use beaconloc::pf::*;
//! use beaconloc::{seeded_rng, PathLossModel, Point2, Pose2};
//! let mut rng = seeded_rng(7);
//! let mut pf = ParticleFilter::new(PfConfig { n_particles: 500, ..PfConfig::default() }).unwrap();
//! let room = UniformBox::new(Point2::new(0.0, 0.0), Point2::new(10.0, 10.0)).unwrap();
//! pf.init_uniform(room.min, room.max, &mut rng).unwrap();
//! let model = PathLossModel::new(-59.0, 2.0).unwrap();
//! let truth = Point2::new(3.0, 4.0);
//! let obs: Vec<BeaconObs> = [(0.0, 0.0), (10.0, 0.0), (0.0, 10.0), (10.0, 10.0)]
//!     .iter()
//!     .map(|&(x, y)| {
//!         let b = Point2::new(x, y);
//!         let r = b.distance(&truth);
//!         BeaconObs { beacon: b, dz_m: 0.0, rssi_dbm: model.rssi_at(r), range_m: r, model }
//!     })
//!     .collect();
//! let ranges = RangeGaussian::new(0.3, 0.0).unwrap();
//! let walk = RandomWalk::new(0.05, 0.0).unwrap();
//! for _ in 0..10 {
//!     pf.predict(&walk, &OdomDelta::default(), 1.0, &mut rng);
//!     pf.update(&ranges, &obs, &room, &mut rng);
//! }
//! let e = pf.estimate(EstimateKind::WeightedMean);
//! assert!(e.pose.position().distance(&truth) < 0.3);
//! ```

pub(crate) mod fastmath;

pub mod estimate;
pub mod map;
pub mod measurement;
pub mod motion;
pub mod resample;
pub mod walls;

pub use estimate::{Estimate, EstimateKind};
pub use map::{FreeSpace, MapConstraint, Restricted};
pub use measurement::{BeaconObs, MeasurementModel, RangeGaussian, RssiLogNormal};
pub use motion::{BookOdometry, MotionModel, OdomDelta, RandomWalk, ThesisOdometry};
pub use walls::RssiThroughWalls;
pub use resample::{Multinomial, Resampler, ResamplerKind, Residual, Stratified, Systematic};

use crate::error::{finite, non_negative, Result};
use crate::{wrap_angle, Error, Point2, Pose2};
use rand_distr::{Binomial, Distribution, StandardNormal};

/// A weighted particle set, structure-of-arrays: particle `i` is
/// `(x[i], y[i], theta[i])` with log-weight `log_w[i]`.
///
/// Requires the four vectors to have the same length (the methods here use
/// the shortest).
///
/// Reference: Probabilistic Robotics section 4.3.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Particles {
    /// x, m.
    pub x: Vec<f64>,
    /// y, m.
    pub y: Vec<f64>,
    /// Heading, rad, in [-pi, pi].
    pub theta: Vec<f64>,
    /// Natural log of the (not necessarily normalized) weight.
    pub log_w: Vec<f64>,
}

impl Particles {
    /// `n` particles at the origin with equal weights.
    pub fn with_len(n: usize) -> Self {
        let lw = if n == 0 { 0.0 } else { -(n as f64).ln() };
        Particles { x: vec![0.0; n], y: vec![0.0; n], theta: vec![0.0; n], log_w: vec![lw; n] }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len().min(self.y.len()).min(self.theta.len()).min(self.log_w.len())
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sets every log-weight to `-ln n` (equal normalized weights).
    pub fn reset_weights(&mut self) {
        let n = self.len();
        let lw = if n == 0 { 0.0 } else { -(n as f64).ln() };
        self.log_w.iter_mut().for_each(|w| *w = lw);
    }

    /// Normalizes the log-weights (log-sum-exp) and writes the normalized
    /// linear weights into `w`. Returns the log of the weights' sum before
    /// normalizing, or `None` (weights reset to equal, `w` filled equally)
    /// when a weight is NaN or `+inf`, or all are `-inf`.
    pub fn normalize_into(&mut self, w: &mut Vec<f64>) -> Option<f64> {
        let Some(s) = self.relative_weights(w) else {
            self.reset_weights();
            let n = self.len();
            w.clear();
            w.resize(n, 1.0 / n.max(1) as f64);
            return None;
        };
        let inv = 1.0 / s.sum;
        w.iter_mut().for_each(|v| *v *= inv);
        self.shift_log_weights(s.log_sum);
        Some(s.log_sum)
    }

    /// Subtracts `by` from every log-weight.
    fn shift_log_weights(&mut self, by: f64) {
        self.log_w.iter_mut().for_each(|v| *v -= by);
    }

    /// Writes `exp(log_w - max)` into `w` (unnormalized, largest 1) and
    /// returns its sums; `None` when a log-weight is NaN or `+inf`, or all
    /// are `-inf`. Leaves `log_w` alone.
    fn relative_weights(&self, w: &mut Vec<f64>) -> Option<WeightSums> {
        let n = self.len();
        let lw = &self.log_w[..n];
        w.clear();
        if n == 0 {
            return None;
        }
        // Four independent accumulators keep the reductions from being one
        // serial dependency chain (the order is fixed, so results are
        // reproducible). The plain sum turns NaN or +inf - inf into NaN.
        let (mut max, mut check) = ([f64::NEG_INFINITY; 4], [0.0f64; 4]);
        let mut chunks = lw.chunks_exact(4);
        for c in &mut chunks {
            for k in 0..4 {
                max[k] = if c[k] > max[k] { c[k] } else { max[k] };
                check[k] += c[k];
            }
        }
        for &v in chunks.remainder() {
            max[0] = if v > max[0] { v } else { max[0] };
            check[0] += v;
        }
        let max = max[0].max(max[1]).max(max[2].max(max[3]));
        if (check[0] + check[1] + check[2] + check[3]).is_nan() || !max.is_finite() {
            return None;
        }
        w.resize(n, 0.0);
        let (sum, sum_sq) = exp_shifted_sums(lw, max, w);
        Some(WeightSums { sum, log_sum: max + sum.ln(), n_eff: sum * sum / sum_sq })
    }

    /// The normalized linear weights (equal when degenerate, see
    /// [`Particles::normalize_into`]).
    pub fn normalized_weights(&self) -> Vec<f64> {
        let n = self.len();
        let mut w = Vec::with_capacity(n);
        match self.relative_weights(&mut w) {
            Some(s) => {
                let inv = 1.0 / s.sum;
                w.iter_mut().for_each(|v| *v *= inv);
            }
            None => {
                w.clear();
                w.resize(n, 1.0 / n.max(1) as f64);
            }
        }
        w
    }

    /// Effective sample size `1 / sum w_i^2` of the normalized weights, in
    /// [1, n] (0 for an empty set, n when the weights are degenerate, as
    /// they would be reset to equal).
    ///
    /// Reference: Liu (1996); Probabilistic Robotics p. 110 (resampling only
    /// when needed).
    pub fn effective_sample_size(&self) -> f64 {
        let mut w = Vec::with_capacity(self.len());
        match self.relative_weights(&mut w) {
            Some(s) => s.n_eff,
            None => self.len() as f64,
        }
    }
}

fastmath::multiversion! {
    /// `w[i] = exp(lw[i] - max)` for `lw[i] <= max`, and the sums of `w` and
    /// of its squares, in one pass.
    ///
    /// The sum is accumulated exactly as [`resample::total_weight`] does
    /// (four lanes, then the tail), so it is bit-identical to the total the
    /// resamplers compute from `w`; the fused resampling in
    /// [`ParticleFilter::update`] relies on that.
    fn exp_shifted_sums(lw: &[f64], max: f64, w: &mut [f64]) -> (f64, f64) {
        // Blocked: the exp loop vectorizes fully on its own, and the block
        // is still in L1 when it is summed. The block length is a multiple
        // of 4, so lane k still sums the indices = k mod 4.
        const SUM_BLOCK: usize = 512;
        let (mut s, mut s2) = ([0.0f64; 4], [0.0f64; 4]);
        let (mut tail, mut tail2) = (-0.0f64, 0.0f64);
        for (wb, lb) in w.chunks_mut(SUM_BLOCK).zip(lw.chunks(SUM_BLOCK)) {
            for (w, &l) in wb.iter_mut().zip(lb) {
                *w = fastmath::exp_neg(l - max);
            }
            let mut wc = wb.chunks_exact(4);
            for c in &mut wc {
                for k in 0..4 {
                    s[k] += c[k];
                    s2[k] += c[k] * c[k];
                }
            }
            for &v in wc.remainder() {
                tail += v;
                tail2 += v * v;
            }
        }
        (((s[0] + s[1]) + (s[2] + s[3])) + tail, ((s2[0] + s2[1]) + (s2[2] + s2[3])) + tail2)
    }
}

fastmath::multiversion! {
    /// Systematic resampling of `src` into the first `m` particles of `dst`
    /// with offset `u0`: the same walk, and so the same particles, as
    /// [`Systematic`]'s indices followed by a gather. Four copies are
    /// written unconditionally (vector stores) when they fit in `dst`; later
    /// particles, or the caller's injected ones beyond `m`, overwrite the
    /// excess. Requires `1 <= m <= dst.len()`, `weights.len() <= src.len()`,
    /// `total` positive and finite.
    fn gather_systematic(weights: &[f64], m: usize, total: f64, u0: f64, src: &Particles, dst: &mut Particles) {
        const SLACK: usize = resample::SYSTEMATIC_SLACK;
        let cap = dst.len();
        let (xs, ys, ts) = (&src.x[..weights.len()], &src.y[..weights.len()], &src.theta[..weights.len()]);
        let (dx, dy, dt) = (&mut dst.x[..cap], &mut dst.y[..cap], &mut dst.theta[..cap]);
        // `resample::systematic_walk` written out: a closure here is not
        // inlined into the AVX2 version, and the call costs a third.
        let inv_step = m as f64 / total;
        let (mut cum, mut pos, mut last) = (0.0, 0usize, 0usize);
        for (i, &w) in weights.iter().enumerate() {
            cum += w;
            let t = (cum - u0) * inv_step;
            let c = resample::ceil_slot(t, m);
            let (x, y, th) = (xs[i], ys[i], ts[i]);
            if c - pos <= SLACK && pos + SLACK <= cap {
                dx[pos..pos + SLACK].copy_from_slice(&[x; SLACK]);
                dy[pos..pos + SLACK].copy_from_slice(&[y; SLACK]);
                dt[pos..pos + SLACK].copy_from_slice(&[th; SLACK]);
            } else {
                dx[pos..c].fill(x);
                dy[pos..c].fill(y);
                dt[pos..c].fill(th);
            }
            pos = c;
            if w > 0.0 {
                last = i;
            }
        }
        dx[pos..m].fill(xs[last]);
        dy[pos..m].fill(ys[last]);
        dt[pos..m].fill(ts[last]);
    }
}

/// Sums of the relative weights `exp(log_w - max)`.
struct WeightSums {
    /// Their sum.
    sum: f64,
    /// `ln` of the sum of `exp(log_w)`.
    log_sum: f64,
    /// `sum^2 / sum of squares`: the effective sample size.
    n_eff: f64,
}

/// Where new particles come from: at initialization and when augmented MCL
/// injects random particles.
///
/// Requires deterministic output for a given RNG stream.
///
/// Reference: Probabilistic Robotics table 8.3, p. 258 (random particles
/// "according to p(x_t)"); nav2_amcl `uniformPoseGenerator`.
pub trait ParticleSource {
    /// One pose.
    fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> Pose2;
}

/// Uniform positions in an axis-aligned box, uniform heading.
///
/// Requires finite corners with `min <= max` in each coordinate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniformBox {
    /// Lower-left corner, m.
    pub min: Point2,
    /// Upper-right corner, m.
    pub max: Point2,
}

impl UniformBox {
    /// A validated box.
    pub fn new(min: Point2, max: Point2) -> Result<Self> {
        for (name, v) in [("min.x", min.x), ("min.y", min.y), ("max.x", max.x), ("max.y", max.y)] {
            finite(name, v)?;
        }
        if min.x > max.x || min.y > max.y {
            return Err(Error::InvalidParameter {
                name: "max",
                value: format!("({}, {})", max.x, max.y),
                why: "must be >= min in x and y",
            });
        }
        Ok(Self { min, max })
    }
}

impl ParticleSource for UniformBox {
    fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> Pose2 {
        let x = self.min.x + (self.max.x - self.min.x) * rng.random::<f64>();
        let y = self.min.y + (self.max.y - self.min.y) * rng.random::<f64>();
        let t = std::f64::consts::PI * (2.0 * rng.random::<f64>() - 1.0);
        Pose2::new(x, y, t)
    }
}

/// Gaussian around a pose: independent normal noise on x, y and theta.
///
/// Requires a finite pose and finite sigmas `>= 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussianAround {
    /// The mean pose.
    pub pose: Pose2,
    /// Standard deviation of x and y, m.
    pub sigma_xy_m: f64,
    /// Standard deviation of the heading, rad.
    pub sigma_theta_rad: f64,
}

impl GaussianAround {
    /// A validated source.
    pub fn new(pose: Pose2, sigma_xy_m: f64, sigma_theta_rad: f64) -> Result<Self> {
        finite("pose.x", pose.x)?;
        finite("pose.y", pose.y)?;
        finite("pose.theta", pose.theta)?;
        non_negative("sigma_xy_m", sigma_xy_m)?;
        non_negative("sigma_theta_rad", sigma_theta_rad)?;
        Ok(Self { pose, sigma_xy_m, sigma_theta_rad })
    }
}

impl ParticleSource for GaussianAround {
    fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> Pose2 {
        let n: [f64; 3] = [StandardNormal.sample(rng), StandardNormal.sample(rng), StandardNormal.sample(rng)];
        Pose2::new(
            self.pose.x + self.sigma_xy_m * n[0],
            self.pose.y + self.sigma_xy_m * n[1],
            wrap_angle(self.pose.theta + self.sigma_theta_rad * n[2]),
        )
    }
}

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

/// The filter's parameters.
///
/// Requires (checked by [`PfConfig::validate`]): `n_particles >= 1`,
/// `0 <= resample_neff_frac <= 1`, `0 <= alpha_slow < alpha_fast <= 1` or both
/// 0 (augmentation off), finite jitter `>= 0`.
///
/// Reference: Probabilistic Robotics table 8.3, p. 258 (`alpha_slow`,
/// `alpha_fast`); nav2_amcl parameters `recovery_alpha_slow`,
/// `recovery_alpha_fast`, `resample_interval`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PfConfig {
    /// Number of particles.
    pub n_particles: usize,
    /// Resampling scheme.
    pub resampler: ResamplerKind,
    /// Resample when the effective sample size is below this fraction of the
    /// particle count (1: every update, 0: only when injecting).
    pub resample_neff_frac: f64,
    /// Decay rate of the long-term average likelihood (0 with `alpha_fast` 0:
    /// no random injection).
    pub alpha_slow: f64,
    /// Decay rate of the short-term average likelihood.
    pub alpha_fast: f64,
    /// Standard deviation of Gaussian noise added to x and y after
    /// resampling (roughening), m.
    pub jitter_xy_m: f64,
    /// Standard deviation of noise added to the heading after resampling, rad.
    pub jitter_theta_rad: f64,
}

impl Default for PfConfig {
    /// 1000 particles, systematic resampling below N_eff = N/2, nav2_amcl's
    /// suggested recovery rates 0.001 / 0.1, no jitter.
    fn default() -> Self {
        PfConfig {
            n_particles: 1000,
            resampler: ResamplerKind::Systematic,
            resample_neff_frac: 0.5,
            alpha_slow: 0.001,
            alpha_fast: 0.1,
            jitter_xy_m: 0.0,
            jitter_theta_rad: 0.0,
        }
    }
}

impl PfConfig {
    /// Checks every parameter (see the type's docs).
    pub fn validate(&self) -> Result<()> {
        if self.n_particles == 0 {
            return Err(Error::InvalidParameter { name: "n_particles", value: "0".into(), why: "must be >= 1" });
        }
        let frac = non_negative("resample_neff_frac", self.resample_neff_frac)?;
        if frac > 1.0 {
            return Err(Error::InvalidParameter { name: "resample_neff_frac", value: frac.to_string(), why: "must be <= 1" });
        }
        RecoveryAverages::validate_rates(self.alpha_slow, self.alpha_fast)?;
        non_negative("jitter_xy_m", self.jitter_xy_m)?;
        non_negative("jitter_theta_rad", self.jitter_theta_rad)?;
        Ok(())
    }

    fn augmented(&self) -> bool {
        self.alpha_fast > 0.0
    }
}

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

/// `ln(e^a + e^b)`, either may be `-inf`.
fn log_add_exp(a: f64, b: f64) -> f64 {
    let hi = a.max(b);
    if hi == f64::NEG_INFINITY {
        return hi;
    }
    hi + (a.min(b) - hi).exp().ln_1p()
}

/// Augmented MCL's short- and long-term averages of the measurement
/// likelihood, in logs, shared by [`ParticleFilter`] and
/// [`crate::amcl::Amcl`].
///
/// Bias-corrected: the k-th likelihood since the last reset enters with
/// weight `max(alpha, 1/k)`, so they are plain means until `1 / alpha`
/// updates have been seen (nav2_amcl and the book start them at 0, which
/// keeps injection off for about `1 / alpha_slow` updates).
///
/// Reference: Probabilistic Robotics table 8.3, lines 10-12 (`w_slow`,
/// `w_fast`, `max(0, 1 - w_fast / w_slow)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecoveryAverages {
    /// `ln w_slow`, `-inf` before the first likelihood.
    log_w_slow: f64,
    /// `ln w_fast`.
    log_w_fast: f64,
    /// Likelihoods folded in since the last reset.
    n: u64,
}

impl Default for RecoveryAverages {
    fn default() -> Self {
        RecoveryAverages { log_w_slow: f64::NEG_INFINITY, log_w_fast: f64::NEG_INFINITY, n: 0 }
    }
}

impl RecoveryAverages {
    /// Checks decay rates: finite, `0 <= alpha_slow < alpha_fast <= 1`, or
    /// both 0 (augmentation off).
    pub fn validate_rates(alpha_slow: f64, alpha_fast: f64) -> Result<()> {
        let s = non_negative("alpha_slow", alpha_slow)?;
        let f = non_negative("alpha_fast", alpha_fast)?;
        if f > 1.0 {
            return Err(Error::InvalidParameter { name: "alpha_fast", value: f.to_string(), why: "must be <= 1" });
        }
        if !(s == 0.0 && f == 0.0) && s >= f {
            return Err(Error::InvalidParameter {
                name: "alpha_slow",
                value: s.to_string(),
                why: "must be < alpha_fast (or both 0 to disable random injection)",
            });
        }
        Ok(())
    }

    /// Folds in one update's `ln` mean likelihood with the decay rates
    /// `alpha_slow < alpha_fast`.
    pub fn push(&mut self, alpha_slow: f64, alpha_fast: f64, log_mean: f64) {
        self.n += 1;
        let k_inv = 1.0 / self.n as f64;
        let (s, f) = (alpha_slow.max(k_inv), alpha_fast.max(k_inv));
        self.log_w_slow = log_add_exp((1.0 - s).ln() + self.log_w_slow, s.ln() + log_mean);
        self.log_w_fast = log_add_exp((1.0 - f).ln() + self.log_w_fast, f.ln() + log_mean);
    }

    /// `max(0, 1 - w_fast / w_slow)`, 0 before the first likelihood.
    pub fn injection_probability(&self) -> f64 {
        if self.log_w_slow == f64::NEG_INFINITY {
            return 0.0;
        }
        (1.0 - (self.log_w_fast - self.log_w_slow).exp()).max(0.0)
    }

    /// Restarts the short-term average from the long-term one: after an
    /// injection, so recovery injects at most about `alpha_fast` of the
    /// particles per update instead of spiralling into complete
    /// randomness (nav2_amcl zeroes both, which disables recovery for about
    /// `1 / alpha_slow` updates).
    pub fn restart_fast(&mut self) {
        self.log_w_fast = self.log_w_slow;
    }

    /// `(ln w_slow, ln w_fast)`.
    pub fn logs(&self) -> (f64, f64) {
        (self.log_w_slow, self.log_w_fast)
    }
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
    /// must stay in (see [`map`]). Particles already in non-free cells are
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seeded_rng;

    /// The fused systematic resampling (dispatched, possibly AVX2) copies
    /// exactly the particles that `Systematic`'s indices select, including
    /// runs longer than the unconditional four copies, a destination with
    /// room for injected particles, and `n` not a multiple of four.
    #[test]
    fn fused_systematic_matches_indices_and_gather() {
        for (n, m) in [(1usize, 1usize), (7, 7), (1001, 1001), (1001, 990), (64, 3)] {
            let mut src = Particles::with_len(n);
            src.x = (0..n).map(|i| i as f64).collect();
            src.y = (0..n).map(|i| -(i as f64)).collect();
            src.theta = (0..n).map(|i| i as f64 * 1e-3).collect();
            // Mostly light weights, a few heavy ones (long runs), some zeros.
            let w: Vec<f64> = (0..n)
                .map(|i| match i % 13 {
                    0 => 40.0,
                    5 => 0.0,
                    _ => 0.1 + (i as f64 * 0.618).fract(),
                })
                .collect();
            let total = resample::total_weight(&w);
            for seed in 0..5 {
                let mut idx = Vec::new();
                Systematic.resample_n(&w, m, &mut idx, &mut seeded_rng(seed));
                let u0 = resample::systematic_offset(total, m, &mut seeded_rng(seed));
                let mut dst = Particles::with_len(n);
                gather_systematic(&w, m, total, u0, &src, &mut dst);
                for (j, &i) in idx.iter().enumerate() {
                    assert_eq!((dst.x[j], dst.y[j], dst.theta[j]), (src.x[i], src.y[i], src.theta[i]), "n {n} m {m} slot {j}");
                }
            }
        }
    }

    /// The fused exp-and-sum pass gives the same total as the resamplers'
    /// own summation, bit for bit (the fused resampling relies on it).
    #[test]
    fn relative_weight_sum_matches_resampler_total() {
        for n in [1usize, 3, 4, 5, 1000, 1003] {
            let mut p = Particles::with_len(n);
            p.log_w = (0..n).map(|i| -(((i * 7919) % 97) as f64) * 0.1).collect();
            let mut w = Vec::new();
            let s = p.relative_weights(&mut w).unwrap();
            assert_eq!(s.sum.to_bits(), resample::total_weight(&w).to_bits(), "n {n}");
            for (a, &l) in w.iter().zip(&p.log_w) {
                assert!((a - l.exp()).abs() <= 1e-15, "{a} vs {}", l.exp());
            }
        }
    }
}
