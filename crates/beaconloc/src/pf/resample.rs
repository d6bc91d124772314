//! Resampling: draw particle indices in proportion to their weights.
//!
//! All four schemes are unbiased (the expected number of copies of particle
//! `i` is `n w_i`); they differ in variance and cost. Systematic is the
//! thesis's "SRR" and nav2_amcl's low-variance sampler.
//!
//! Reference: Probabilistic Robotics table 4.4 (low-variance sampler, p. 110);
//! Douc, Cappé, Moulines, "Comparison of resampling schemes for particle
//! filtering" (2005).

use rand_distr::{Distribution, Exp1};

/// A resampling scheme.
///
/// Requires `weights` non-negative and finite; they need not be normalized.
/// When they do not sum to a positive finite value, every implementation
/// here returns the evenly spread indices `j * N / n` (no information, so no
/// preference), never panics.
///
/// Reference: Douc, Cappé, Moulines (2005).
pub trait Resampler {
    /// Clears `out` and fills it with `n` indices into `weights`, in
    /// non-decreasing order.
    fn resample_n<R: rand::Rng + ?Sized>(&self, weights: &[f64], n: usize, out: &mut Vec<usize>, rng: &mut R);

    /// [`Resampler::resample_n`] with `n = weights.len()`: keeps the particle
    /// count.
    fn resample<R: rand::Rng + ?Sized>(&self, weights: &[f64], out: &mut Vec<usize>, rng: &mut R) {
        self.resample_n(weights, weights.len(), out, rng);
    }
}

/// The sum of the weights, or `None` when it is not positive and finite, in
/// which case `out` already holds the evenly spread fallback. Leaves `out`
/// alone otherwise (callers clear or overwrite it).
fn total_or_fallback(weights: &[f64], n: usize, out: &mut Vec<usize>) -> Option<f64> {
    if weights.is_empty() || n == 0 {
        out.clear();
        return None;
    }
    let total = total_weight(weights);
    if total.is_finite() && total > 0.0 {
        Some(total)
    } else {
        let m = weights.len();
        out.clear();
        out.extend((0..n).map(|j| j * m / n));
        None
    }
}

/// The sum of `weights` in a fixed order: four interleaved accumulators
/// (the sum is otherwise one long dependency chain), then the tail.
pub(crate) fn total_weight(weights: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let mut chunks = weights.chunks_exact(4);
    for c in &mut chunks {
        for k in 0..4 {
            acc[k] += c[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + chunks.remainder().iter().sum::<f64>()
}

/// Walks the cumulative weights once, emitting the index under each of the
/// sorted points `u_j` (scaled to the total); `next_u` yields them.
#[inline]
fn walk_sorted(weights: &[f64], n: usize, out: &mut Vec<usize>, mut next_u: impl FnMut(usize) -> f64) {
    let last = weights.len() - 1;
    let mut i = 0;
    let mut cum = weights[0];
    for j in 0..n {
        let u = next_u(j);
        while u >= cum && i < last {
            i += 1;
            cum += weights[i];
        }
        out.push(i);
    }
}

/// Systematic (low-variance) resampling: one uniform offset, `n` evenly
/// spaced points. O(N + n), lowest variance in practice; the thesis's "SRR".
///
/// Reference: Probabilistic Robotics table 4.4, p. 110; nav2_amcl.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Systematic;

impl Resampler for Systematic {
    fn resample_n<R: rand::Rng + ?Sized>(&self, weights: &[f64], n: usize, out: &mut Vec<usize>, rng: &mut R) {
        let Some(total) = total_or_fallback(weights, n, out) else { return };
        let u0 = systematic_offset(total, n, rng);
        // Writing four copies unconditionally into slack space (and fixing
        // up rare larger counts) replaces the data-dependent inner loop,
        // whose branch mispredicted about once per particle.
        out.resize(n + SYSTEMATIC_SLACK, 0);
        let (pos, last_positive) = systematic_walk(weights, n, total, u0, |i, pos, c| {
            if c - pos <= SYSTEMATIC_SLACK {
                out[pos..pos + SYSTEMATIC_SLACK].fill(i);
            } else {
                out[pos..c].fill(i);
            }
        });
        out[pos..n].fill(last_positive);
        out.truncate(n);
    }
}

/// Copies written unconditionally per particle by the systematic walks.
pub(crate) const SYSTEMATIC_SLACK: usize = 4;

/// The systematic scheme's random offset `u0` in `[0, total / n)` (one
/// uniform draw).
#[inline]
pub(crate) fn systematic_offset<R: rand::Rng + ?Sized>(total: f64, n: usize, rng: &mut R) -> f64 {
    rng.random::<f64>() * (total / n as f64)
}

/// `min(ceil(max(t, 0)), n)`: how many systematic slots lie below `t`.
///
/// Through `i64` rather than `usize`: x86-64 has single instructions for
/// `f64 <-> i64` but none for `u64`, whose conversions take a dozen and
/// dominated the walk. Clamping to `n` first keeps the cast exact (`n`
/// counts particles, far below 2^53) and gives the same result.
#[inline(always)]
pub(crate) fn ceil_slot(t: f64, n: usize) -> usize {
    let t = t.max(0.0).min(n as f64);
    let tr = t as i64;
    (tr + i64::from((tr as f64) < t)) as usize
}

/// The systematic walk: particle `i` gets the points `u0 + j step` below its
/// cumulative weight `C_i` and not below `C_{i-1}`, i.e. the output slots
/// `pos..c` with `c = ceil((C_i - u0) / step)` (clamped to `n`) and `pos`
/// the previous `c`; `emit(i, pos, c)` is called for every particle, also
/// when `pos == c`. Returns the final `pos` (rounding can leave the last
/// slots unassigned) and the last particle with a positive weight, to fill
/// them with. Requires `total` positive and finite, `n >= 1`.
#[inline(always)]
pub(crate) fn systematic_walk(
    weights: &[f64],
    n: usize,
    total: f64,
    u0: f64,
    mut emit: impl FnMut(usize, usize, usize),
) -> (usize, usize) {
    let inv_step = n as f64 / total;
    let (mut cum, mut pos, mut last_positive) = (0.0, 0usize, 0usize);
    for (i, &w) in weights.iter().enumerate() {
        cum += w;
        let t = (cum - u0) * inv_step;
        let c = ceil_slot(t, n);
        emit(i, pos, c);
        pos = c;
        if w > 0.0 {
            last_positive = i;
        }
    }
    (pos, last_positive)
}

/// Stratified resampling: one uniform point in each of `n` equal strata.
/// O(N + n).
///
/// Reference: Kitagawa (1996); Douc et al. (2005).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stratified;

impl Resampler for Stratified {
    fn resample_n<R: rand::Rng + ?Sized>(&self, weights: &[f64], n: usize, out: &mut Vec<usize>, rng: &mut R) {
        let Some(total) = total_or_fallback(weights, n, out) else { return };
        let step = total / n as f64;
        out.clear();
        out.reserve(n);
        walk_sorted(weights, n, out, |j| (j as f64 + rng.random::<f64>()) * step);
    }
}

/// Descending order statistics of `k` uniforms on [0, 1), one per call:
/// `U_(k) = U_(k+1) V^(1/k)` with `V = exp(-E)` (Bentley and Saxe 1980), so
/// multinomial draws need neither a sort nor a binary search.
struct DescendingUniforms {
    left: usize,
    u: f64,
}

impl DescendingUniforms {
    fn new(k: usize) -> Self {
        Self { left: k, u: 1.0 }
    }
    fn next<R: rand::Rng + ?Sized>(&mut self, rng: &mut R) -> Option<f64> {
        if self.left == 0 {
            return None;
        }
        let e: f64 = Exp1.sample(rng);
        self.u *= (-e / self.left as f64).exp();
        self.left -= 1;
        Some(self.u)
    }
}

/// Fills `out` (already `n` long) from the top: particle `i` gets
/// `base(i)` deterministic copies plus the random points falling in its
/// share `frac(i)` of `frac_total`; `k` random points in all. O(N + n).
fn fill_descending<R: rand::Rng + ?Sized>(
    len: usize,
    out: &mut [usize],
    k: usize,
    frac_total: f64,
    base: impl Fn(usize) -> usize,
    frac: impl Fn(usize) -> f64,
    rng: &mut R,
) {
    let mut pos = out.len();
    let mut points = DescendingUniforms::new(k);
    let mut next = points.next(rng).map(|u| u * frac_total);
    let mut cum_below = frac_total;
    for i in (0..len).rev() {
        cum_below -= frac(i);
        let mut copies = base(i);
        while let Some(u) = next {
            if u < cum_below && i > 0 {
                break;
            }
            copies += 1;
            next = points.next(rng).map(|u| u * frac_total);
        }
        let copies = copies.min(pos);
        out[pos - copies..pos].fill(i);
        pos -= copies;
    }
    // Only reachable through rounding of the deterministic part: keep the
    // count anyway.
    out[..pos].fill(0);
}

/// Multinomial resampling: `n` independent draws from the weights (the
/// textbook scheme, highest variance). O(N + n) via sorted uniforms.
///
/// Reference: Gordon, Salmond, Smith (1993); Douc et al. (2005).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Multinomial;

impl Resampler for Multinomial {
    fn resample_n<R: rand::Rng + ?Sized>(&self, weights: &[f64], n: usize, out: &mut Vec<usize>, rng: &mut R) {
        let Some(total) = total_or_fallback(weights, n, out) else { return };
        out.resize(n, 0);
        out.truncate(n);
        fill_descending(weights.len(), out, n, total, |_| 0, |i| weights[i], rng);
    }
}

/// Residual resampling: `floor(n w_i)` deterministic copies, the remaining
/// `n - sum floor(n w_i)` drawn multinomially from the fractional parts.
///
/// Reference: Liu and Chen (1998); Douc et al. (2005).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Residual;

impl Resampler for Residual {
    fn resample_n<R: rand::Rng + ?Sized>(&self, weights: &[f64], n: usize, out: &mut Vec<usize>, rng: &mut R) {
        let Some(total) = total_or_fallback(weights, n, out) else { return };
        let scale = n as f64 / total;
        let (mut floors, mut frac_total) = (0usize, 0.0);
        for &w in weights {
            let v = w * scale;
            floors += v as usize;
            frac_total += v - v.floor();
        }
        out.resize(n, 0);
        out.truncate(n);
        let k = n.saturating_sub(floors);
        fill_descending(weights.len(), out, k, frac_total, |i| (weights[i] * scale) as usize, |i| {
            let v = weights[i] * scale;
            v - v.floor()
        }, rng);
    }
}

/// The built-in resamplers, chosen by name (`systematic`, `stratified`,
/// `multinomial`, `residual`).
///
/// ```
/// use beaconloc::pf::ResamplerKind;
/// let k: ResamplerKind = "residual".parse().unwrap();
/// assert_eq!(k.to_string(), "residual");
/// assert!("srr".parse::<ResamplerKind>().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ResamplerKind {
    /// [`Systematic`], the default (thesis "SRR").
    #[default]
    Systematic,
    /// [`Stratified`].
    Stratified,
    /// [`Multinomial`].
    Multinomial,
    /// [`Residual`].
    Residual,
}

impl ResamplerKind {
    /// All kinds, in a fixed order.
    pub const ALL: [ResamplerKind; 4] =
        [ResamplerKind::Systematic, ResamplerKind::Stratified, ResamplerKind::Multinomial, ResamplerKind::Residual];
    /// The valid names, comma separated.
    pub const NAMES: &'static str = "systematic, stratified, multinomial, residual";

    /// The name `FromStr` accepts.
    pub fn name(&self) -> &'static str {
        match self {
            ResamplerKind::Systematic => "systematic",
            ResamplerKind::Stratified => "stratified",
            ResamplerKind::Multinomial => "multinomial",
            ResamplerKind::Residual => "residual",
        }
    }
}

impl crate::choice::Choice for ResamplerKind {
    const KIND: &'static str = "resampler";
    const ALL: &'static [Self] = &ResamplerKind::ALL;
    fn name(&self) -> &'static str {
        ResamplerKind::name(self)
    }
}

crate::choice_str!(ResamplerKind);

impl Resampler for ResamplerKind {
    fn resample_n<R: rand::Rng + ?Sized>(&self, weights: &[f64], n: usize, out: &mut Vec<usize>, rng: &mut R) {
        match self {
            ResamplerKind::Systematic => Systematic.resample_n(weights, n, out, rng),
            ResamplerKind::Stratified => Stratified.resample_n(weights, n, out, rng),
            ResamplerKind::Multinomial => Multinomial.resample_n(weights, n, out, rng),
            ResamplerKind::Residual => Residual.resample_n(weights, n, out, rng),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seeded_rng;

    /// The `i64` slot count equals the previous `usize` formula, including
    /// exact integers, values just around them, negative and NaN; beyond
    /// `usize::MAX`, where that formula overflowed, it is `n`.
    #[test]
    fn ceil_slot_matches_usize_formula() {
        let old = |t: f64, n: usize| {
            let tr = t.max(0.0) as usize;
            (tr + usize::from((tr as f64) < t)).min(n)
        };
        let mut ts = vec![f64::NAN, -1.0, -0.0, 0.0, 1e-300, 1e18, f64::NEG_INFINITY];
        for k in 0..2000 {
            let v = k as f64 * 0.5;
            ts.extend([v, v.next_up(), v.next_down(), v + 0.123]);
        }
        for n in [1usize, 7, 1000, 1_000_000] {
            for &t in &ts {
                assert_eq!(ceil_slot(t, n), old(t, n), "t {t} n {n}");
            }
            assert_eq!(ceil_slot(1e30, n), n);
            assert_eq!(ceil_slot(f64::INFINITY, n), n);
        }
    }

    #[test]
    fn names_round_trip() {
        for k in ResamplerKind::ALL {
            assert_eq!(k.to_string().parse::<ResamplerKind>().unwrap(), k);
        }
        match "bogus".parse::<ResamplerKind>() {
            Err(crate::Error::UnknownChoice { kind: "resampler", given, .. }) => assert_eq!(given, "bogus"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn degenerate_weights_fall_back_evenly() {
        let mut rng = seeded_rng(3);
        let mut out = Vec::new();
        for k in ResamplerKind::ALL {
            k.resample(&[0.0, 0.0, 0.0, 0.0], &mut out, &mut rng);
            assert_eq!(out, vec![0, 1, 2, 3], "{k}");
            k.resample(&[f64::NAN, 1.0], &mut out, &mut rng);
            assert_eq!(out, vec![0, 1], "{k}");
            k.resample(&[], &mut out, &mut rng);
            assert!(out.is_empty());
        }
    }

    #[test]
    fn single_heavy_particle_takes_all() {
        let mut rng = seeded_rng(4);
        let mut out = Vec::new();
        let mut w = vec![0.0; 50];
        w[17] = 1.0;
        for k in ResamplerKind::ALL {
            k.resample(&w, &mut out, &mut rng);
            assert!(out.iter().all(|&i| i == 17), "{k}: {out:?}");
        }
    }

    #[test]
    fn residual_copies_integer_parts() {
        let mut rng = seeded_rng(8);
        let mut out = Vec::new();
        Residual.resample(&[0.5, 0.25, 0.25, 0.0], &mut out, &mut rng);
        assert_eq!(out, vec![0, 0, 1, 2]);
    }
}
