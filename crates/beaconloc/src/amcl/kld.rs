//! KLD-sampling: how many particles a set needs, from how many histogram
//! bins it occupies.
//!
//! With `k` occupied bins, drawing
//! `n = (k - 1) / (2 eps) * (1 - 2 / (9 (k - 1)) + sqrt(2 / (9 (k - 1))) z)^3`
//! samples keeps the Kullback-Leibler divergence between the sample-based
//! and the true posterior below `eps` with probability `1 - delta`, where
//! `z = z_{1-delta}` is the upper `1 - delta` quantile of the standard
//! normal (Wilson-Hilferty approximation of the chi-square quantile).
//!
//! **nav2_amcl's `pf_z`.** nav2 documents `pf_z` as that quantile and
//! plugs it straight into the formula, with default 0.99: so nav2 runs
//! with `z = 0.99`, i.e. `1 - delta = Phi(0.99) = 0.839`, not the 99 %
//! confidence the value suggests (that would be `z = 2.326`, from
//! [`normal_upper_quantile`]`(0.01)`). [`kld_bound`] takes `z` as nav2
//! does, so nav2 configurations carry over unchanged; pass
//! `normal_upper_quantile(delta)` for Fox's intent (19 % more
//! particles at k = 100, eps = 0.05: 1347 instead of 1129).
//!
//! **k = 1.** The bound is 0 for one bin (one bin is represented exactly by
//! any sample); the caller clips to `min_particles`. nav2_amcl returns
//! `max_samples` for `k <= 1` (the original Player `amcl` returned
//! `min_samples`).
//!
//! Reference: Fox 2003 (IJRR 22(12), eq. 13); Probabilistic Robotics table
//! 8.4, p. 264 (`KLD_Sampling_MCL`); nav2_amcl `pf.c` `pf_resample_limit`,
//! `pf_kdtree.c` (bins of 0.5 m, 0.5 m, 10 degrees).

use std::collections::HashSet;
use std::hash::{BuildHasherDefault, Hasher};

/// The KLD bound: particles needed for `k` occupied bins, error `pf_err`,
/// normal quantile `z` (nav2's `pf_z`, see the module docs), rounded up.
///
/// Requires nothing: `k <= 1` gives 0; a non-positive or non-finite
/// `pf_err`, or a non-finite `z`, gives `usize::MAX` (the caller clips to
/// its maximum), as does an overflowing result.
///
/// ```
/// use beaconloc::amcl::kld_bound;
/// assert_eq!(kld_bound(1, 0.05, 0.99), 0);
/// assert_eq!(kld_bound(2, 0.05, 0.99), 20);
/// assert!(kld_bound(100, 0.05, 0.99) > kld_bound(50, 0.05, 0.99));
/// ```
pub fn kld_bound(k: usize, pf_err: f64, z: f64) -> usize {
    if k <= 1 {
        return 0;
    }
    if !(pf_err > 0.0 && pf_err.is_finite() && z.is_finite()) {
        return usize::MAX;
    }
    let km1 = (k - 1) as f64;
    let b = 2.0 / (9.0 * km1);
    let x = 1.0 - b + b.sqrt() * z;
    let n = (km1 / (2.0 * pf_err) * x * x * x).ceil();
    if n.is_nan() || n >= usize::MAX as f64 {
        return usize::MAX;
    }
    // A very negative z can make x negative: no bound below 0.
    n.max(0.0) as usize
}

/// The upper `delta` quantile of the standard normal: `z` with
/// `P(Z > z) = delta`, for `delta` in (0, 1) (NaN otherwise).
///
/// Acklam's rational approximation (relative error 1.15e-9) refined by one
/// Halley step on `erfc`, accurate to about 1e-15.
///
/// Reference: P. J. Acklam, "An algorithm for computing the inverse normal
/// cumulative distribution function" (2003).
///
/// ```
/// use beaconloc::amcl::normal_upper_quantile;
/// assert!((normal_upper_quantile(0.01) - 2.326347874040841).abs() < 1e-12);
/// ```
pub fn normal_upper_quantile(delta: f64) -> f64 {
    if !(delta > 0.0 && delta < 1.0) {
        return f64::NAN;
    }
    // Lower quantile of p = 1 - delta is minus the upper one of delta... by
    // symmetry z_upper(delta) = -Phi^-1(delta).
    -inverse_normal_cdf(delta)
}

fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e+01,
        2.209460984245205e+02,
        -2.759285104469687e+02,
        1.383_577_518_672_69e+02,
        -3.066479806614716e+01,
        2.506628277459239e+00,
    ];
    const B: [f64; 5] =
        [-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02, 6.680131188771972e+01, -1.328068155288572e+01];
    const C: [f64; 6] = [
        -7.784894002430293e-03,
        -3.223964580411365e-01,
        -2.400758277161838e+00,
        -2.549732539343734e+00,
        4.374664141464968e+00,
        2.938163982698783e+00,
    ];
    const D: [f64; 4] = [7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00, 3.754408661907416e+00];
    let lo = 0.02425;
    let x = if p < lo {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5]) / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - lo {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5]) / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    // Halley refinement.
    let e = 0.5 * libm::erfc(-x / std::f64::consts::SQRT_2) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (x * x / 2.0).exp();
    x - u / (1.0 + x * u / 2.0)
}

/// The histogram bin of a pose: `floor(x / bin_xy)`, `floor(y / bin_xy)`
/// and the heading bin (wrapping at +-pi), packed into one `u64`.
///
/// Requires positive bin sizes (checked by the owners). Non-finite poses
/// land in some bin (saturating casts) rather than panicking.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Binning {
    inv_xy: f64,
    inv_theta: f64,
    /// Heading bins around the circle.
    n_theta: i64,
}

impl Binning {
    /// Bins of `bin_xy_m` by `bin_xy_m` by `bin_theta_rad`.
    pub(crate) fn new(bin_xy_m: f64, bin_theta_rad: f64) -> Self {
        let n_theta = ((2.0 * std::f64::consts::PI / bin_theta_rad).ceil() as i64).max(1);
        Binning { inv_xy: 1.0 / bin_xy_m, inv_theta: 1.0 / bin_theta_rad, n_theta }
    }

    /// Integer bin coordinates.
    #[inline]
    pub(crate) fn coords(&self, x: f64, y: f64, theta: f64) -> (i64, i64, i64) {
        let ix = (x * self.inv_xy).floor() as i64;
        let iy = (y * self.inv_xy).floor() as i64;
        let it = (((theta + std::f64::consts::PI) * self.inv_theta).floor() as i64).rem_euclid(self.n_theta);
        (ix, iy, it)
    }

    /// Packs bin coordinates (x and y modulo 2^24, heading modulo 2^16).
    #[inline]
    pub(crate) fn pack(&self, (ix, iy, it): (i64, i64, i64)) -> u64 {
        let m24 = (1u64 << 24) - 1;
        ((ix as u64 & m24) << 40) | ((iy as u64 & m24) << 16) | (it.rem_euclid(self.n_theta) as u64 & 0xffff)
    }

    /// The packed key of a pose.
    #[inline]
    pub(crate) fn key(&self, x: f64, y: f64, theta: f64) -> u64 {
        self.pack(self.coords(x, y, theta))
    }

    /// Heading bins around the circle.
    #[cfg(test)]
    pub(crate) fn n_theta(&self) -> i64 {
        self.n_theta
    }
}

/// A fast hasher for packed bin keys (multiply-shift; the keys are not
/// adversarial, and SipHash would cost more than the rest of the step).
#[derive(Default, Clone, Copy)]
pub(crate) struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ u64::from(b)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }
    fn write_u64(&mut self, k: u64) {
        let h = (k ^ (k >> 29)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = h ^ (h >> 32);
    }
}

/// A set of packed bin keys with [`KeyHasher`].
pub(crate) type KeySet = HashSet<u64, BuildHasherDefault<KeyHasher>>;

/// The particle count KLD resampling stops at for `k` occupied bins:
/// `clamp(kld_bound(k), min, max)`, for every `k` in `0..=max`.
pub(crate) fn limit_table(min: usize, max: usize, pf_err: f64, z: f64) -> Vec<usize> {
    (0..=max).map(|k| kld_bound(k, pf_err, z).clamp(min, max)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bound_matches_hand_computation() {
        // k = 100, eps = 0.05, z = 0.99: 990 (1 - 2/891 + sqrt(2/891) 0.99)^3.
        let b: f64 = 2.0 / 891.0;
        let expect = (990.0 * (1.0 - b + b.sqrt() * 0.99).powi(3)).ceil() as usize;
        assert_eq!(kld_bound(100, 0.05, 0.99), expect);
        assert_eq!(expect, 1129);
        // Fox's 99 %: z = 2.326.
        assert_eq!(kld_bound(100, 0.05, normal_upper_quantile(0.01)), 1347);
        assert_eq!(kld_bound(0, 0.05, 0.99), 0);
        assert_eq!(kld_bound(10, 0.0, 0.99), usize::MAX);
        assert_eq!(kld_bound(10, 0.05, f64::NAN), usize::MAX);
    }

    #[test]
    fn quantiles() {
        for (delta, z) in [(0.5, 0.0), (0.16, 0.994457883209753), (0.025, 1.959963984540054), (1e-6, 4.753424308822899)] {
            assert!((normal_upper_quantile(delta) - z).abs() < 1e-12, "{delta}");
        }
        assert!(normal_upper_quantile(0.0).is_nan());
        assert!(normal_upper_quantile(f64::NAN).is_nan());
        // nav2's pf_z = 0.99 used as a quantile means delta = 1 - Phi(0.99) = 0.161.
        let delta = 0.5 * libm::erfc(0.99 / std::f64::consts::SQRT_2);
        assert!((delta - 0.1611).abs() < 1e-4, "{delta}");
    }

    #[test]
    fn bins_wrap_in_heading() {
        let b = Binning::new(0.5, 10f64.to_radians());
        assert_eq!(b.n_theta(), 36);
        assert_eq!(b.coords(0.26, -0.1, 0.0), (0, -1, 18));
        assert_eq!(b.coords(0.0, 0.0, std::f64::consts::PI).2, 0);
        assert_eq!(b.coords(0.0, 0.0, -std::f64::consts::PI).2, 0);
        assert_ne!(b.key(0.0, 0.0, 0.0), b.key(0.6, 0.0, 0.0));
        assert_eq!(b.key(f64::NAN, 0.0, f64::NAN), b.key(f64::NAN, 0.0, f64::NAN));
    }
}
