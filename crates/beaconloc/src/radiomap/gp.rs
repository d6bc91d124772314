//! Gaussian-process regression in the plane: the residual of a beacon's
//! RSSI over its path-loss prior, as a function of the receiver's position.
//!
//! Inputs are surveyed points with the mean residual of `n_i` readings
//! there; the noise of a mean is `sigma_n^2 / n_i`, so a point read a
//! hundred times counts more than one read once. Hyperparameters (kernel
//! family, length scale, signal and noise variance) maximize the marginal
//! likelihood: for a fixed length scale and noise-to-signal ratio
//! `g = sigma_n^2 / sigma_f^2` the best signal variance has a closed form
//! (`sigma_f^2 = y' C^-1 y / n` for the correlation matrix `C`), so the
//! search is a grid over the length scale and `g` only, one Cholesky each.
//!
//! Written here rather than taken from a crate: it is a few dozen lines of
//! the product's core (a dense Cholesky of at most [`MAX_FIT_POINTS`]
//! points), and the crates that offer GPs (friedrich, linfa) fix the kernel
//! set and do not take per-point noise.
//!
//! Reference: B. Ferris, D. Haehnel, D. Fox, "Gaussian Processes for Signal
//! Strength-Based Location Estimation", RSS 2006 (the residual GP over a
//! path-loss mean); Rasmussen and Williams, "Gaussian Processes for Machine
//! Learning", 2006, algorithm 2.1 and eq. 4.14-4.17 (Matérn kernels).

use crate::error::{Error, Result};
use crate::pf::fastmath::exp_neg;
use crate::Point2;

/// Largest number of training points of one fit; larger surveys are
/// merged into spatial bins first ([`bin_points`]): a dense Cholesky of
/// 800 points is about 2e8 flops.
pub const MAX_FIT_POINTS: usize = 800;

/// Largest number of points the hyperparameter search uses (an evenly
/// spread subset): 240 factorizations of 160 points.
pub const MAX_SEARCH_POINTS: usize = 160;

/// The covariance family (stationary, isotropic).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// Squared exponential `exp(-r^2 / 2 l^2)`: very smooth fields.
    SquaredExponential,
    /// Matérn 3/2 `(1 + sqrt3 r / l) exp(-sqrt3 r / l)`.
    Matern32,
    /// Exponential (Matérn 1/2) `exp(-r / l)`: Gudmundson's shadowing.
    Exponential,
}

impl Kernel {
    /// Every family, in the order the search tries them.
    pub const ALL: [Kernel; 3] = [Kernel::SquaredExponential, Kernel::Matern32, Kernel::Exponential];

    /// The family's name in files and messages.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::SquaredExponential => "se",
            Kernel::Matern32 => "matern32",
            Kernel::Exponential => "exponential",
        }
    }

    /// The family named `s` (see [`Kernel::name`]).
    pub fn from_name(s: &str) -> Option<Kernel> {
        Kernel::ALL.into_iter().find(|k| k.name() == s)
    }

    /// Correlation at distance `r` for length scale `l` (the pipeline's
    /// fast `exp`, relative error below 1e-15).
    #[inline]
    pub fn corr(self, r: f64, l: f64) -> f64 {
        let u = r / l;
        match self {
            Kernel::SquaredExponential => exp_neg(-0.5 * u * u),
            Kernel::Matern32 => {
                let a = 3f64.sqrt() * u;
                (1.0 + a) * exp_neg(-a)
            }
            Kernel::Exponential => exp_neg(-u),
        }
    }
}

/// A GP's hyperparameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hyper {
    /// The covariance family.
    pub kernel: Kernel,
    /// Length scale, m.
    pub length_m: f64,
    /// Signal standard deviation `sigma_f`, dB.
    pub signal_db: f64,
    /// Noise standard deviation of one reading `sigma_n`, dB.
    pub noise_db: f64,
}

/// One training point: a position, the mean residual there and how many
/// readings the mean is of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainPoint {
    /// Position, m.
    pub at: Point2,
    /// Mean residual, dB.
    pub value: f64,
    /// Readings averaged (>= 1).
    pub count: f64,
}

/// A fitted GP: the training points, `alpha = K^-1 y` and the Cholesky
/// factor for predictive variances.
#[derive(Debug, Clone, PartialEq)]
pub struct Gp {
    /// The hyperparameters.
    pub hyper: Hyper,
    /// The marginal log-likelihood per training point at the optimum.
    pub log_ml_per_point: f64,
    points: Vec<TrainPoint>,
    alpha: Vec<f64>,
    /// Lower-triangular factor of `K + noise`, row-major `n x n`.
    chol: Vec<f64>,
}

/// In-place Cholesky factorization of the symmetric positive-definite
/// row-major `n x n` matrix `a` (lower triangle read and written).
/// Errors when a pivot is not positive (not positive definite).
fn cholesky(a: &mut [f64], n: usize) -> Result<()> {
    for j in 0..n {
        let d = a[j * n + j] - a[j * n..j * n + j].iter().map(|v| v * v).sum::<f64>();
        if d.is_nan() || d <= 0.0 {
            return Err(Error::IllConditioned(format!("GP covariance not positive definite at pivot {j}")));
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        // Column j below the diagonal (rows i > j): row j is in the head.
        let (head, tail) = a.split_at_mut((j + 1) * n);
        let row_j = &head[j * n..j * n + j];
        for row_i in tail.chunks_exact_mut(n) {
            let s = row_i[j] - row_i[..j].iter().zip(row_j).map(|(x, y)| x * y).sum::<f64>();
            row_i[j] = s / d;
        }
    }
    Ok(())
}

/// Solves `L v = b` in place (forward substitution).
fn forward(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let row = &l[i * n..i * n + i];
        let s: f64 = row.iter().zip(&b[..i]).map(|(a, x)| a * x).sum();
        b[i] = (b[i] - s) / l[i * n + i];
    }
}

/// Solves `L' v = b` in place (back substitution).
fn backward(l: &[f64], n: usize, b: &mut [f64]) {
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

/// The correlation matrix plus `g / count_i` on the diagonal, row-major
/// lower triangle filled.
fn corr_matrix(points: &[TrainPoint], kernel: Kernel, l: f64, g: f64) -> Vec<f64> {
    let n = points.len();
    let mut c = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..i {
            c[i * n + j] = kernel.corr(points[i].at.distance(&points[j].at), l);
        }
        // A jitter of 1e-8 keeps duplicates and tiny g factorizable.
        c[i * n + i] = 1.0 + g / points[i].count + 1e-8;
    }
    c
}

/// Profile marginal log-likelihood of `(kernel, l, g)`: the signal
/// variance at its closed-form optimum. Returns `(log_ml, sigma_f^2)`.
fn profile(points: &[TrainPoint], kernel: Kernel, l: f64, g: f64) -> Option<(f64, f64)> {
    let n = points.len();
    let mut c = corr_matrix(points, kernel, l, g);
    cholesky(&mut c, n).ok()?;
    let mut v: Vec<f64> = points.iter().map(|p| p.value).collect();
    forward(&c, n, &mut v);
    let quad: f64 = v.iter().map(|x| x * x).sum();
    let sf2 = (quad / n as f64).max(1e-6);
    let log_det: f64 = (0..n).map(|i| c[i * n + i].ln()).sum::<f64>() * 2.0;
    let nf = n as f64;
    let ll = -0.5 * quad / sf2 - 0.5 * log_det - 0.5 * nf * (sf2 * 2.0 * std::f64::consts::PI).ln();
    Some((ll, sf2))
}

/// Length scales the search tries, m.
const LENGTHS_M: [f64; 11] = [0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.5, 6.0, 9.0, 14.0];
/// Noise-to-signal variance ratios the search tries.
const RATIOS: [f64; 8] = [0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0];

/// Noise floor of one reading, dB: no fit claims readings more exact than
/// the integer dBm they are reported in allows.
pub const MIN_NOISE_DB: f64 = 0.5;

impl Gp {
    /// Fits `points` (at least 2, finite, counts `>= 1`, at most
    /// [`MAX_FIT_POINTS`]: bin larger sets with [`bin_points`]): the
    /// hyperparameters by marginal likelihood over a grid, unless `fixed`
    /// gives them.
    pub fn fit(points: Vec<TrainPoint>, fixed: Option<Hyper>) -> Result<Gp> {
        if points.len() < 2 {
            return Err(Error::NotEnoughData(format!("a GP needs at least 2 surveyed points, got {}", points.len())));
        }
        if points.len() > MAX_FIT_POINTS {
            return Err(Error::InvalidParameter { name: "points", value: points.len().to_string(), why: "too many for one GP: bin them first" });
        }
        if points.iter().any(|p| !p.at.is_finite() || !p.value.is_finite() || p.count.is_nan() || p.count < 1.0 || !p.count.is_finite()) {
            return Err(Error::NonFinite("GP training point"));
        }
        let hyper = match fixed {
            Some(h) => h,
            None => search(&points)?,
        };
        let n = points.len();
        let sf2 = hyper.signal_db * hyper.signal_db;
        let g = (hyper.noise_db * hyper.noise_db) / sf2;
        let mut chol = corr_matrix(&points, hyper.kernel, hyper.length_m, g);
        for v in chol.iter_mut() {
            *v *= sf2;
        }
        cholesky(&mut chol, n)?;
        let mut alpha: Vec<f64> = points.iter().map(|p| p.value).collect();
        forward(&chol, n, &mut alpha);
        let quad: f64 = alpha.iter().map(|x| x * x).sum();
        let log_det: f64 = (0..n).map(|i| chol[i * n + i].ln()).sum::<f64>() * 2.0;
        let log_ml = -0.5 * quad - 0.5 * log_det - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
        backward(&chol, n, &mut alpha);
        Ok(Gp { hyper, log_ml_per_point: log_ml / n as f64, points, alpha, chol })
    }

    /// The posterior mean of the residual at `p`, dB.
    pub fn mean(&self, p: Point2) -> f64 {
        let h = &self.hyper;
        let sf2 = h.signal_db * h.signal_db;
        self.points.iter().zip(&self.alpha).map(|(t, a)| a * sf2 * h.kernel.corr(t.at.distance(&p), h.length_m)).sum()
    }

    /// The posterior variance of the residual's mean at `p` (without the
    /// reading noise), dB^2: `sigma_f^2 - k' K^-1 k`, floored at 0.
    pub fn mean_variance(&self, p: Point2) -> f64 {
        let h = &self.hyper;
        let sf2 = h.signal_db * h.signal_db;
        let n = self.points.len();
        let mut v: Vec<f64> = self.points.iter().map(|t| sf2 * h.kernel.corr(t.at.distance(&p), h.length_m)).collect();
        forward(&self.chol, n, &mut v);
        (sf2 - v.iter().map(|x| x * x).sum::<f64>()).max(0.0)
    }

    /// The training points.
    pub fn points(&self) -> &[TrainPoint] {
        &self.points
    }
}

/// The marginal-likelihood grid search over kernel, length scale and
/// noise ratio, on at most [`MAX_SEARCH_POINTS`] evenly spread points.
fn search(points: &[TrainPoint]) -> Result<Hyper> {
    let subset: Vec<TrainPoint> = if points.len() > MAX_SEARCH_POINTS {
        let step = points.len() as f64 / MAX_SEARCH_POINTS as f64;
        (0..MAX_SEARCH_POINTS).map(|i| points[(i as f64 * step) as usize]).collect()
    } else {
        points.to_vec()
    };
    let mut best: Option<(f64, Hyper)> = None;
    for kernel in Kernel::ALL {
        for l in LENGTHS_M {
            for g in RATIOS {
                let Some((ll, sf2)) = profile(&subset, kernel, l, g) else { continue };
                let noise = (g * sf2).sqrt();
                if noise < MIN_NOISE_DB {
                    continue;
                }
                if best.is_none_or(|(b, _)| ll > b) {
                    best = Some((ll, Hyper { kernel, length_m: l, signal_db: sf2.sqrt(), noise_db: noise }));
                }
            }
        }
    }
    best.map(|(_, h)| h).ok_or_else(|| Error::IllConditioned("no GP hyperparameters gave a positive-definite covariance".into()))
}

/// Merges points into square bins (count-weighted means of position and
/// value, counts summed) until at most `max` remain; returns them as they
/// are when already few enough. Deterministic: bins in a fixed order.
pub fn bin_points(points: &[TrainPoint], max: usize) -> Vec<TrainPoint> {
    if points.len() <= max {
        return points.to_vec();
    }
    let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in points {
        x0 = x0.min(p.at.x);
        y0 = y0.min(p.at.y);
        x1 = x1.max(p.at.x);
        y1 = y1.max(p.at.y);
    }
    let span = (x1 - x0).max(y1 - y0).max(1e-3);
    // Start at the cell that would give `max` bins over a full square and
    // grow by 10 % until the occupied bins fit.
    let mut cell = span / (max as f64).sqrt();
    loop {
        let mut bins: std::collections::BTreeMap<(i64, i64), (f64, f64, f64, f64)> = Default::default();
        for p in points {
            let key = (((p.at.x - x0) / cell).floor() as i64, ((p.at.y - y0) / cell).floor() as i64);
            let e = bins.entry(key).or_insert((0.0, 0.0, 0.0, 0.0));
            e.0 += p.at.x * p.count;
            e.1 += p.at.y * p.count;
            e.2 += p.value * p.count;
            e.3 += p.count;
        }
        if bins.len() <= max {
            return bins.into_values().map(|(sx, sy, sv, c)| TrainPoint { at: Point2::new(sx / c, sy / c), value: sv / c, count: c }).collect();
        }
        cell *= 1.1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_known_system() {
        // [[4, 2], [2, 3]] = L L' with L = [[2, 0], [1, sqrt 2]].
        let mut a = vec![4.0, 0.0, 2.0, 3.0];
        cholesky(&mut a, 2).unwrap();
        assert!((a[0] - 2.0).abs() < 1e-12 && (a[2] - 1.0).abs() < 1e-12 && (a[3] - 2f64.sqrt()).abs() < 1e-12);
        let mut b = vec![2.0, 5.0];
        forward(&a, 2, &mut b);
        backward(&a, 2, &mut b);
        // x = A^-1 [2, 5] = [-0.5, 2].
        assert!((b[0] + 0.5).abs() < 1e-12 && (b[1] - 2.0).abs() < 1e-12, "{b:?}");
        let mut bad = vec![1.0, 0.0, 2.0, 1.0];
        assert!(cholesky(&mut bad, 2).is_err());
    }

    /// A smooth field sampled on a grid: the fit interpolates it between
    /// the points, picks a length scale near the truth and a small noise.
    #[test]
    fn recovers_a_smooth_field() {
        let f = |p: Point2| 6.0 * (p.x / 3.0).sin() * (p.y / 4.0).cos();
        let mut pts = Vec::new();
        for i in 0..12 {
            for j in 0..12 {
                let at = Point2::new(i as f64, j as f64);
                pts.push(TrainPoint { at, value: f(at), count: 10.0 });
            }
        }
        let gp = Gp::fit(pts, None).unwrap();
        for (x, y) in [(2.5, 3.5), (7.3, 1.1), (5.5, 9.5)] {
            let p = Point2::new(x, y);
            assert!((gp.mean(p) - f(p)).abs() < 0.3, "{p:?}: {} vs {}", gp.mean(p), f(p));
            assert!(gp.mean_variance(p) < 0.5);
        }
        // Far from the data the mean falls back to the prior (0) and the
        // variance to the signal's.
        let far = Point2::new(60.0, 60.0);
        assert!(gp.mean(far).abs() < 1e-6);
        let sf2 = gp.hyper.signal_db.powi(2);
        assert!((gp.mean_variance(far) - sf2).abs() < 1e-6 * sf2);
        assert!(gp.hyper.length_m >= 1.5, "{:?}", gp.hyper);
    }

    /// Pure noise (no spatial structure): the search puts it into the noise.
    #[test]
    fn white_noise_goes_to_the_noise_term() {
        let mut rng = crate::seeded_rng(3);
        use rand_distr::{Distribution, StandardNormal};
        let mut pts = Vec::new();
        for i in 0..10 {
            for j in 0..10 {
                let v: f64 = StandardNormal.sample(&mut rng);
                pts.push(TrainPoint { at: Point2::new(2.0 * i as f64, 2.0 * j as f64), value: 4.0 * v, count: 1.0 });
            }
        }
        let gp = Gp::fit(pts, None).unwrap();
        assert!(gp.hyper.noise_db > 2.0 * gp.hyper.signal_db || gp.hyper.length_m <= 0.5, "{:?}", gp.hyper);
    }

    #[test]
    fn binning_bounds_the_count_and_keeps_the_weighted_mean() {
        let pts: Vec<TrainPoint> =
            (0..5000).map(|i| TrainPoint { at: Point2::new((i % 100) as f64 * 0.1, (i / 100) as f64 * 0.2), value: (i % 7) as f64, count: 1.0 + (i % 3) as f64 }).collect();
        let b = bin_points(&pts, 300);
        assert!(b.len() <= 300 && b.len() > 100, "{}", b.len());
        let total = |v: &[TrainPoint]| (v.iter().map(|p| p.count).sum::<f64>(), v.iter().map(|p| p.value * p.count).sum::<f64>());
        let (c0, s0) = total(&pts);
        let (c1, s1) = total(&b);
        assert!((c0 - c1).abs() < 1e-9 && (s0 - s1).abs() < 1e-6 * s0);
    }

    #[test]
    fn bad_input_is_an_error() {
        let p = TrainPoint { at: Point2::new(0.0, 0.0), value: 1.0, count: 1.0 };
        assert!(Gp::fit(vec![p], None).is_err());
        assert!(Gp::fit(vec![p, TrainPoint { value: f64::NAN, ..p }], None).is_err());
        assert!(Gp::fit(vec![p, TrainPoint { count: 0.0, ..p }], None).is_err());
    }
}
