//! The weighted particle set ([`Particles`]): structure-of-arrays with
//! log-domain weights, normalization, the effective sample size, and the
//! fused systematic resampling the filter's update uses.

use super::fastmath;
use super::resample;
#[cfg(doc)]
use super::{ParticleFilter, Systematic};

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
    pub(crate) fn shift_log_weights(&mut self, by: f64) {
        self.log_w.iter_mut().for_each(|v| *v -= by);
    }

    /// Writes `exp(log_w - max)` into `w` (unnormalized, largest 1) and
    /// returns its sums; `None` when a log-weight is NaN or `+inf`, or all
    /// are `-inf`. Leaves `log_w` alone.
    pub(crate) fn relative_weights(&self, w: &mut Vec<f64>) -> Option<WeightSums> {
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
    pub(crate) fn gather_systematic(weights: &[f64], m: usize, total: f64, u0: f64, src: &Particles, dst: &mut Particles) {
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
pub(crate) struct WeightSums {
    /// Their sum.
    pub(crate) sum: f64,
    /// `ln` of the sum of `exp(log_w)`.
    pub(crate) log_sum: f64,
    /// `sum^2 / sum of squares`: the effective sample size.
    pub(crate) n_eff: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pf::{Resampler, Systematic};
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
