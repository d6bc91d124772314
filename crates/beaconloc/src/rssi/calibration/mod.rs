//! Fitting RSSI-against-distance models to calibration samples (thesis
//! chapter 2.2 and section 5.3): the log-distance model by least squares
//! with outlier rejection (eq. 2.9-2.12), two-point logarithmic
//! interpolation (eq. 2.8) and low-order polynomials (eq. 2.3-2.5), with a
//! conditioning report that flags fits which would turn a few dB of noise
//! into metres of range error (the thesis's beacon C, b = 0.984).
//!
//! Samples are `(distance_m, rssi_dbm)` pairs.

use std::fmt;
use std::str::FromStr;

use crate::error::{Error, Result};
use crate::{CalibrationSample, PathLossModel};

pub mod from_truth;

/// How a calibration is fitted.
///
/// Parses `least-squares` / `ls`, `two-point` / `interpolation`, `poly2`,
/// `poly3`; [`Display`](fmt::Display) writes the first form.
///
/// Reference: thesis section 2.2.1-2.2.3.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FitMethod {
    /// [`fit_least_squares`] (thesis eq. 2.9-2.12, `curve_fit` in 5.3).
    LeastSquares,
    /// [`fit_two_point`] (thesis eq. 2.8, "interpolation" in table 5.1).
    TwoPoint,
    /// [`fit_polynomial`] of the given order, 2 or 3 (thesis eq. 2.3-2.5).
    Polynomial {
        /// Polynomial order.
        order: usize,
    },
}

impl fmt::Display for FitMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FitMethod::LeastSquares => f.write_str("least-squares"),
            FitMethod::TwoPoint => f.write_str("two-point"),
            FitMethod::Polynomial { order } => write!(f, "poly{order}"),
        }
    }
}

impl FromStr for FitMethod {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "least-squares" | "ls" => Ok(FitMethod::LeastSquares),
            "two-point" | "interpolation" => Ok(FitMethod::TwoPoint),
            "poly2" => Ok(FitMethod::Polynomial { order: 2 }),
            "poly3" => Ok(FitMethod::Polynomial { order: 3 }),
            _ => Err(Error::UnknownChoice {
                kind: "fit method",
                given: s.to_string(),
                valid: "least-squares (ls), two-point (interpolation), poly2, poly3".into(),
            }),
        }
    }
}

/// Smallest physically plausible indoor path-loss exponent.
pub const MIN_PLAUSIBLE_EXPONENT: f64 = 1.0;
/// Largest physically plausible indoor path-loss exponent.
pub const MAX_PLAUSIBLE_EXPONENT: f64 = 6.0;
/// Largest acceptable standard error of the exponent, relative to it.
pub const MAX_RELATIVE_STD_ERR_EXPONENT: f64 = 0.25;
/// Distance at which the range sensitivity is judged, m.
pub const SENSITIVITY_RANGE_M: f64 = 5.0;
/// Largest acceptable range change for 1 dB at [`SENSITIVITY_RANGE_M`], m.
pub const MAX_RANGE_PER_DB_AT_5M: f64 = 1.5;

/// Whether a fitted model can be trusted for ranging, and if not, why.
///
/// `ok` is true exactly when `reasons` is empty.
///
/// Reference: thesis section 5.5 (beacon C's b = 0.984, a fit whose ranges
/// scattered far outside the map).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Conditioning {
    /// True when no reason was found.
    pub ok: bool,
    /// Human-readable reasons, empty when `ok`.
    pub reasons: Vec<String>,
}

impl Conditioning {
    fn from_reasons(reasons: Vec<String>) -> Self {
        Self { ok: reasons.is_empty(), reasons }
    }

    /// The checks that need only the model: a plausible exponent and a
    /// range sensitivity at 5 m of at most 1.5 m per dB. Useful for models
    /// read from `beacons.csv` or a table.
    ///
    /// ```
    /// use beaconloc::{rssi::calibration::Conditioning, PathLossModel};
    /// let c = PathLossModel::from_thesis_ab(68.215, 0.984).unwrap();
    /// assert!(!Conditioning::of_model(&c).ok);
    /// let a = PathLossModel::from_thesis_ab(50.167, 28.480).unwrap();
    /// assert!(Conditioning::of_model(&a).ok);
    /// ```
    pub fn of_model(model: &PathLossModel) -> Self {
        Self::from_reasons(model_reasons(model))
    }
}

fn model_reasons(model: &PathLossModel) -> Vec<String> {
    let mut reasons = Vec::new();
    let n = model.path_loss_exponent;
    if !(MIN_PLAUSIBLE_EXPONENT..=MAX_PLAUSIBLE_EXPONENT).contains(&n) {
        reasons.push(format!(
            "path-loss exponent {n:.4} outside the plausible indoor range [{MIN_PLAUSIBLE_EXPONENT}, {MAX_PLAUSIBLE_EXPONENT}]"
        ));
    }
    let m_per_db = model.range_sensitivity_m_per_db(SENSITIVITY_RANGE_M);
    if m_per_db > MAX_RANGE_PER_DB_AT_5M {
        reasons.push(format!(
            "1 dB of RSSI moves the range at {SENSITIVITY_RANGE_M} m by {m_per_db:.2} m (more than {MAX_RANGE_PER_DB_AT_5M} m)"
        ));
    }
    reasons
}

fn fit_reasons(model: &PathLossModel, std_err_exponent: f64, n_distinct: usize, n_used: usize) -> Vec<String> {
    let mut reasons = model_reasons(model);
    if n_distinct < 3 {
        reasons.push(format!("only {n_distinct} distinct distances: the log-distance shape cannot be checked"));
    }
    if n_used < 3 {
        reasons.push(format!("only {n_used} samples used: no residual degrees of freedom"));
    }
    if std_err_exponent.is_finite() && std_err_exponent > MAX_RELATIVE_STD_ERR_EXPONENT * model.path_loss_exponent {
        reasons.push(format!(
            "standard error of the exponent {std_err_exponent:.3} is more than {:.0} % of the exponent {:.3}",
            MAX_RELATIVE_STD_ERR_EXPONENT * 100.0,
            model.path_loss_exponent
        ));
    }
    reasons
}

/// A fitted log-distance path-loss model and its quality.
///
/// Standard errors and `residual_sigma_db` are `f64::INFINITY` when the
/// samples used leave no residual degree of freedom (fewer than 3): the
/// noise cannot be estimated, so nothing is known about it.
///
/// Reference: thesis eq. 2.9-2.12 and table 5.1.
#[derive(Debug, Clone, PartialEq)]
pub struct PathLossFit {
    /// The fitted model.
    pub model: PathLossModel,
    /// Residual standard deviation, dB (`sqrt(SSR / (m - 2))` over the
    /// samples used for least squares, over all samples for two-point).
    pub residual_sigma_db: f64,
    /// Samples used in the final fit.
    pub n_used: usize,
    /// Samples rejected as outliers.
    pub n_rejected: usize,
    /// Standard error of `model.rssi_at_1m_dbm`, dB.
    pub std_err_rssi_at_1m: f64,
    /// Standard error of `model.path_loss_exponent`.
    pub std_err_exponent: f64,
    /// Whether the model is fit for ranging.
    pub conditioning: Conditioning,
    /// How it was fitted.
    pub method: FitMethod,
}

fn check_samples(samples: &[(f64, f64)]) -> Result<()> {
    if samples.is_empty() {
        return Err(Error::NotEnoughData("no calibration samples".to_string()));
    }
    for &(d, rssi) in samples {
        if !d.is_finite() {
            return Err(Error::NonFinite("distance_m"));
        }
        if !rssi.is_finite() {
            return Err(Error::NonFinite("rssi_dbm"));
        }
        if d <= 0.0 {
            return Err(Error::InvalidParameter { name: "distance_m", value: d.to_string(), why: "must be > 0" });
        }
    }
    Ok(())
}

/// Two distances closer than this (relative) count as the same point.
const SAME_DISTANCE_REL: f64 = 1e-9;

fn same_distance(a: f64, b: f64) -> bool {
    (a - b).abs() <= SAME_DISTANCE_REL * a.max(b)
}

fn count_distinct(distances: impl Iterator<Item = f64>) -> usize {
    let mut d: Vec<f64> = distances.collect();
    d.sort_by(f64::total_cmp);
    d.dedup_by(|a, b| same_distance(*a, *b));
    d.len()
}

/// Ordinary least squares of `y = a + b x`.
struct Line {
    a: f64,
    b: f64,
    ssr: f64,
    se_a: f64,
    se_b: f64,
}

fn fit_line(points: impl Iterator<Item = (f64, f64)> + Clone) -> Option<Line> {
    let m = points.clone().count();
    if m < 2 {
        return None;
    }
    let mf = m as f64;
    let (sx, sy) = points.clone().fold((0.0, 0.0), |(sx, sy), (x, y)| (sx + x, sy + y));
    let (xm, ym) = (sx / mf, sy / mf);
    // Centred sums: the raw normal equations lose digits when log10(d) has a
    // large mean compared to its spread.
    let (sxx, sxy) = points.clone().fold((0.0, 0.0), |(sxx, sxy), (x, y)| {
        (sxx + (x - xm) * (x - xm), sxy + (x - xm) * (y - ym))
    });
    if sxx <= 0.0 {
        return None;
    }
    let b = sxy / sxx;
    let a = ym - b * xm;
    let ssr: f64 = points.map(|(x, y)| (y - a - b * x).powi(2)).sum();
    let (se_a, se_b) = if m > 2 {
        let s2 = ssr / (mf - 2.0);
        ((s2 * (1.0 / mf + xm * xm / sxx)).sqrt(), (s2 / sxx).sqrt())
    } else {
        (f64::INFINITY, f64::INFINITY)
    };
    Some(Line { a, b, ssr, se_a, se_b })
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Floor of the robust sigma, dB: on noise-free data the MAD is rounding
/// noise, and rejecting against it would drop good samples at random. RSSI
/// is reported in whole dBm, so 0.01 dB is far below any real noise.
const MIN_ROBUST_SIGMA_DB: f64 = 0.01;
/// Maximum rounds of outlier rejection.
const MAX_REJECTION_ROUNDS: usize = 10;

fn model_from_line(line: &Line) -> Result<PathLossModel> {
    let exponent = -line.b / 10.0;
    if exponent.is_nan() || exponent <= 0.0 {
        return Err(Error::IllConditioned(format!(
            "RSSI does not fall with distance (fitted exponent {exponent:.4})"
        )));
    }
    PathLossModel::new(line.a, exponent)
}

/// Least-squares fit of `rssi = A - 10 n log10(d)` with iterative outlier
/// rejection.
///
/// Requires finite samples with `d > 0`, at least two distinct distances,
/// and `outlier_k > 0` (`f64::INFINITY` disables rejection). After each fit
/// the residuals' robust sigma (1.4826 times their median absolute
/// deviation) is computed; samples whose residual is more than
/// `outlier_k` sigmas from the median residual are left out of the next fit
/// (a sample left out earlier can come back), until the set is stable or
/// after 10 rounds. A round that would leave fewer than two distinct
/// distances is not applied. Errors with [`Error::IllConditioned`] when the
/// RSSI does not fall with distance (exponent `<= 0`).
///
/// Reference: thesis eq. 2.9-2.12 and section 5.3 ("after removing
/// outliers"); Hampel's MAD scale estimate.
///
/// ```
/// use beaconloc::{rssi::calibration::fit_least_squares, PathLossModel};
/// let truth = PathLossModel::new(-59.0, 2.0).unwrap();
/// let s: Vec<(f64, f64)> = [0.5, 1.0, 2.0, 4.0].iter().map(|&d| (d, truth.rssi_at(d))).collect();
/// let fit = fit_least_squares(&s, 3.0).unwrap();
/// assert!((fit.model.path_loss_exponent - 2.0).abs() < 1e-9);
/// ```
pub fn fit_least_squares(samples: &[(f64, f64)], outlier_k: f64) -> Result<PathLossFit> {
    check_samples(samples)?;
    if outlier_k.is_nan() || outlier_k <= 0.0 {
        return Err(Error::InvalidParameter {
            name: "outlier_k",
            value: outlier_k.to_string(),
            why: "must be > 0 (infinity disables rejection)",
        });
    }
    let n_distinct_all = count_distinct(samples.iter().map(|s| s.0));
    if n_distinct_all < 2 {
        return Err(Error::NotEnoughData("fewer than 2 distinct distances".to_string()));
    }
    let xy: Vec<(f64, f64)> = samples.iter().map(|&(d, r)| (d.log10(), r)).collect();
    let mut keep = vec![true; xy.len()];
    let fit_kept = |keep: &[bool]| {
        fit_line(xy.iter().zip(keep).filter(|(_, &k)| k).map(|(p, _)| *p))
            .ok_or_else(|| Error::NotEnoughData("fewer than 2 distinct distances".to_string()))
    };
    let mut line = fit_kept(&keep)?;
    if outlier_k.is_finite() {
        let mut residuals = vec![0.0; xy.len()];
        let mut scratch = Vec::with_capacity(xy.len());
        for _ in 0..MAX_REJECTION_ROUNDS {
            for (r, &(x, y)) in residuals.iter_mut().zip(&xy) {
                *r = y - line.a - line.b * x;
            }
            scratch.clear();
            scratch.extend(residuals.iter().zip(&keep).filter(|(_, &k)| k).map(|(r, _)| *r));
            let med = median(&mut scratch);
            scratch.iter_mut().for_each(|r| *r = (*r - med).abs());
            let sigma = (1.4826 * median(&mut scratch)).max(MIN_ROBUST_SIGMA_DB);
            let next: Vec<bool> = residuals.iter().map(|r| (r - med).abs() <= outlier_k * sigma).collect();
            if next == keep {
                break;
            }
            let distinct = count_distinct(samples.iter().zip(&next).filter(|(_, &k)| k).map(|(s, _)| s.0));
            if distinct < 2 {
                break;
            }
            keep = next;
            line = fit_kept(&keep)?;
        }
    }
    let model = model_from_line(&line)?;
    let n_used = keep.iter().filter(|&&k| k).count();
    let n_distinct = count_distinct(samples.iter().zip(&keep).filter(|(_, &k)| k).map(|(s, _)| s.0));
    let residual_sigma_db = if n_used > 2 { (line.ssr / (n_used as f64 - 2.0)).sqrt() } else { f64::INFINITY };
    let std_err_exponent = line.se_b / 10.0;
    Ok(PathLossFit {
        model,
        residual_sigma_db,
        n_used,
        n_rejected: samples.len() - n_used,
        std_err_rssi_at_1m: line.se_a,
        std_err_exponent,
        conditioning: Conditioning::from_reasons(fit_reasons(&model, std_err_exponent, n_distinct, n_used)),
        method: FitMethod::LeastSquares,
    })
}

/// Two-point logarithmic interpolation (thesis eq. 2.8):
/// `P = (P1 - P2)(log d - log d2)/(log d1 - log d2) + P2`, with `P1` the
/// mean RSSI at the smallest distance `d1` and `P2` at the largest `d2`.
///
/// Requires finite samples with `d > 0` and at least two distinct
/// distances. Eq. 2.8 is exactly a log-distance model, returned as one.
/// `residual_sigma_db` is over all samples (`m - 2` degrees of freedom);
/// the standard errors propagate the pooled spread of the two groups into
/// their means. Errors with [`Error::IllConditioned`] when `P1 <= P2`.
///
/// Reference: thesis eq. 2.6-2.8.
pub fn fit_two_point(samples: &[(f64, f64)]) -> Result<PathLossFit> {
    check_samples(samples)?;
    let d1 = samples.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
    let d2 = samples.iter().map(|s| s.0).fold(0.0, f64::max);
    if same_distance(d1, d2) {
        return Err(Error::NotEnoughData("fewer than 2 distinct distances".to_string()));
    }
    let group = |d: f64| -> Vec<f64> { samples.iter().filter(|s| same_distance(s.0, d)).map(|s| s.1).collect() };
    let (g1, g2) = (group(d1), group(d2));
    let mean = |g: &[f64]| g.iter().sum::<f64>() / g.len() as f64;
    let (p1, p2) = (mean(&g1), mean(&g2));
    let (l1, l2) = (d1.log10(), d2.log10());
    let slope = (p1 - p2) / (l1 - l2);
    let line_a = p2 - slope * l2;
    let m = samples.len();
    let ssr: f64 = samples.iter().map(|&(d, r)| (r - line_a - slope * d.log10()).powi(2)).sum();
    let (m1, m2) = (g1.len(), g2.len());
    let within: f64 = g1.iter().map(|r| (r - p1).powi(2)).sum::<f64>() + g2.iter().map(|r| (r - p2).powi(2)).sum::<f64>();
    let (se_a, se_b) = if m1 + m2 > 2 {
        let s2 = within / (m1 + m2 - 2) as f64;
        let (v1, v2) = (s2 / m1 as f64, s2 / m2 as f64);
        let dl2 = (l1 - l2).powi(2);
        (((l1 * l1 * v2 + l2 * l2 * v1) / dl2).sqrt(), ((v1 + v2) / dl2).sqrt())
    } else {
        (f64::INFINITY, f64::INFINITY)
    };
    let line = Line { a: line_a, b: slope, ssr, se_a, se_b };
    let model = model_from_line(&line)?;
    let std_err_exponent = se_b / 10.0;
    let n_distinct = count_distinct(samples.iter().map(|s| s.0));
    Ok(PathLossFit {
        model,
        residual_sigma_db: if m > 2 { (ssr / (m - 2) as f64).sqrt() } else { f64::INFINITY },
        n_used: m1 + m2,
        n_rejected: 0,
        std_err_rssi_at_1m: se_a,
        std_err_exponent,
        conditioning: Conditioning::from_reasons(fit_reasons(&model, std_err_exponent, n_distinct, m1 + m2)),
        method: FitMethod::TwoPoint,
    })
}

/// [`fit_least_squares`] over the samples of several beacons together: one
/// model for beacons of the same make, when each has too few samples.
pub fn fit_pooled(per_beacon: &[Vec<(f64, f64)>], outlier_k: f64) -> Result<PathLossFit> {
    let all: Vec<(f64, f64)> = per_beacon.iter().flatten().copied().collect();
    fit_least_squares(&all, outlier_k)
}

/// Splits calibration samples into `(distance_m, rssi_dbm)` lists by
/// beacon index. Errors on an index `>= n_beacons`.
pub fn samples_by_beacon(samples: &[CalibrationSample], n_beacons: usize) -> Result<Vec<Vec<(f64, f64)>>> {
    let mut out = vec![Vec::new(); n_beacons];
    for s in samples {
        out.get_mut(s.beacon)
            .ok_or(Error::InvalidParameter { name: "beacon", value: s.beacon.to_string(), why: "beacon index out of range" })?
            .push((s.distance_m, s.rssi_dbm));
    }
    Ok(out)
}

/// The variable a polynomial RSSI model is a polynomial in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolyVariable {
    /// The distance in metres, as in thesis eq. 2.3. Not nested with the
    /// log-distance model, so it can fit log-shaped data worse than it.
    Distance,
    /// `log10` of the distance: order 1 is the log-distance model, so any
    /// higher order fits at least as well as [`fit_least_squares`] without
    /// rejection.
    Log10Distance,
}

/// A polynomial RSSI(d) model fitted by least squares.
///
/// Requires nothing beyond its construction by [`fit_polynomial`] or
/// [`fit_polynomial_in`]. Valid only on the fitted distances
/// `[d_min_m, d_max_m]`: [`PolynomialFit::range_for`] never extrapolates.
///
/// Reference: thesis eq. 2.3-2.5.
#[derive(Debug, Clone, PartialEq)]
pub struct PolynomialFit {
    /// Coefficients `a_0..a_order` of the polynomial in [`Self::variable`]
    /// (thesis eq. 2.3: `rssi = a_0 + a_1 x + ... + a_n x^n`).
    pub coeffs: Vec<f64>,
    /// What `x` is.
    pub variable: PolyVariable,
    /// Residual standard deviation `sqrt(SSR / (m - order - 1))`, dB;
    /// infinite when no degree of freedom is left.
    pub residual_sigma_db: f64,
    /// Root-mean-square residual `sqrt(SSR / m)`, dB: comparable across
    /// models with different numbers of parameters.
    pub rms_residual_db: f64,
    /// Samples used.
    pub n_used: usize,
    /// Smallest fitted distance, m.
    pub d_min_m: f64,
    /// Largest fitted distance, m.
    pub d_max_m: f64,
    // The fit is done, and evaluated, in u = (x - centre) / half_width in
    // [-1, 1]: the raw Vandermonde in d (0.1..20 m, cubed) is badly scaled.
    centre: f64,
    half_width: f64,
    scaled: Vec<f64>,
    monotone: bool,
}

impl PolynomialFit {
    fn x_of(&self, d: f64) -> f64 {
        match self.variable {
            PolyVariable::Distance => d,
            PolyVariable::Log10Distance => d.log10(),
        }
    }

    fn eval_u(&self, u: f64) -> f64 {
        self.scaled.iter().rev().fold(0.0, |acc, c| acc * u + c)
    }

    /// The model's RSSI at `d` (m, `> 0`), dBm; extrapolates outside the
    /// fitted range (check [`Self::d_min_m`], [`Self::d_max_m`]).
    pub fn rssi_at(&self, d: f64) -> f64 {
        self.eval_u((self.x_of(d) - self.centre) / self.half_width)
    }

    /// True when the polynomial is strictly monotone on the fitted range,
    /// so that RSSI maps back to one distance.
    pub fn is_monotone(&self) -> bool {
        self.monotone
    }

    /// The distance in `[d_min_m, d_max_m]` with RSSI `rssi_dbm`, m, found by
    /// bisection. `None` when the polynomial is not monotone there, the
    /// RSSI is outside the values it takes there, or `rssi_dbm` is not finite.
    pub fn range_for(&self, rssi_dbm: f64) -> Option<f64> {
        if !self.monotone || !rssi_dbm.is_finite() {
            return None;
        }
        let (mut lo, mut hi) = (-1.0_f64, 1.0_f64);
        let (f_lo, f_hi) = (self.eval_u(lo) - rssi_dbm, self.eval_u(hi) - rssi_dbm);
        // An RSSI equal to an end value, up to rounding, is at that end.
        let tol = 1e-12 * (1.0 + rssi_dbm.abs());
        if f_lo.abs() <= tol {
            return Some(self.d_of_u(lo));
        }
        if f_hi.abs() <= tol {
            return Some(self.d_of_u(hi));
        }
        if f_lo.signum() == f_hi.signum() {
            return None;
        }
        let lo_sign = f_lo.signum();
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if (self.eval_u(mid) - rssi_dbm).signum() == lo_sign {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(self.d_of_u(0.5 * (lo + hi)))
    }

    fn d_of_u(&self, u: f64) -> f64 {
        let x = self.centre + u * self.half_width;
        let d = match self.variable {
            PolyVariable::Distance => x,
            PolyVariable::Log10Distance => 10f64.powf(x),
        };
        d.clamp(self.d_min_m, self.d_max_m)
    }
}

/// Least-squares polynomial in `d` of order 2 or 3 (thesis eq. 2.3-2.5).
///
/// See [`fit_polynomial_in`].
pub fn fit_polynomial(samples: &[(f64, f64)], order: usize) -> Result<PolynomialFit> {
    fit_polynomial_in(samples, order, PolyVariable::Distance)
}

/// Least-squares polynomial of order 2 or 3 in `variable`.
///
/// Requires finite samples with `d > 0` and at least `order + 1` distinct
/// distances. Solved by Householder QR of the Vandermonde matrix in the
/// variable scaled to [-1, 1], which keeps the condition number small.
///
/// Reference: thesis eq. 2.3-2.5.
///
/// ```
/// use beaconloc::rssi::calibration::fit_polynomial;
/// let s: Vec<(f64, f64)> = (1..=8).map(|i| { let d = i as f64 * 0.5; (d, -50.0 - 4.0 * d + 0.2 * d * d) }).collect();
/// let p = fit_polynomial(&s, 2).unwrap();
/// assert!((p.coeffs[1] + 4.0).abs() < 1e-9 && (p.rssi_at(3.0) - (-60.2)).abs() < 1e-9);
/// assert!((p.range_for(-60.2).unwrap() - 3.0).abs() < 1e-9);
/// ```
pub fn fit_polynomial_in(samples: &[(f64, f64)], order: usize, variable: PolyVariable) -> Result<PolynomialFit> {
    check_samples(samples)?;
    if !(2..=3).contains(&order) {
        return Err(Error::InvalidParameter { name: "poly_order", value: order.to_string(), why: "must be 2 or 3" });
    }
    let n_distinct = count_distinct(samples.iter().map(|s| s.0));
    if n_distinct < order + 1 {
        return Err(Error::NotEnoughData(format!(
            "a polynomial of order {order} needs {} distinct distances, got {n_distinct}",
            order + 1
        )));
    }
    let to_x = |d: f64| match variable {
        PolyVariable::Distance => d,
        PolyVariable::Log10Distance => d.log10(),
    };
    let d_min_m = samples.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
    let d_max_m = samples.iter().map(|s| s.0).fold(0.0, f64::max);
    let (x_min, x_max) = (to_x(d_min_m), to_x(d_max_m));
    let centre = 0.5 * (x_min + x_max);
    let half_width = 0.5 * (x_max - x_min);
    let p = order + 1;
    let m = samples.len();
    let mut a = vec![0.0; m * p];
    let mut y: Vec<f64> = samples.iter().map(|s| s.1).collect();
    for (i, &(d, _)) in samples.iter().enumerate() {
        let u = (to_x(d) - centre) / half_width;
        let mut pow = 1.0;
        for j in 0..p {
            a[i * p + j] = pow;
            pow *= u;
        }
    }
    let scaled = householder_lstsq(&mut a, &mut y, m, p)
        .ok_or_else(|| Error::IllConditioned("polynomial Vandermonde matrix is rank deficient".to_string()))?;
    let ssr: f64 = y[p..].iter().map(|r| r * r).sum();
    let coeffs = unscale(&scaled, centre, half_width);
    let monotone = strictly_monotone_on_unit(&scaled);
    Ok(PolynomialFit {
        coeffs,
        variable,
        residual_sigma_db: if m > p { (ssr / (m - p) as f64).sqrt() } else { f64::INFINITY },
        rms_residual_db: (ssr / m as f64).sqrt(),
        n_used: m,
        d_min_m,
        d_max_m,
        centre,
        half_width,
        scaled,
        monotone,
    })
}

/// Solves `min |A c - y|` for row-major `A` (m x p, m >= p) in place by
/// Householder QR. Returns `c`; on return `y[p..]` holds the residual's
/// components orthogonal to the column space, so `|y[p..]|^2` is the SSR.
fn householder_lstsq(a: &mut [f64], y: &mut [f64], m: usize, p: usize) -> Option<Vec<f64>> {
    let col_norm_max = (0..p)
        .map(|j| (0..m).map(|i| a[i * p + j].powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    for k in 0..p {
        let norm = (k..m).map(|i| a[i * p + k].powi(2)).sum::<f64>().sqrt();
        if norm <= 1e-12 * col_norm_max {
            return None;
        }
        let alpha = if a[k * p + k] > 0.0 { -norm } else { norm };
        // v = x - alpha e1, stored in place of column k below the diagonal.
        a[k * p + k] -= alpha;
        let vtv: f64 = (k..m).map(|i| a[i * p + k].powi(2)).sum();
        for j in k + 1..p {
            let s: f64 = (k..m).map(|i| a[i * p + k] * a[i * p + j]).sum::<f64>() * 2.0 / vtv;
            for i in k..m {
                a[i * p + j] -= s * a[i * p + k];
            }
        }
        let s: f64 = (k..m).map(|i| a[i * p + k] * y[i]).sum::<f64>() * 2.0 / vtv;
        for i in k..m {
            y[i] -= s * a[i * p + k];
        }
        a[k * p + k] = alpha;
    }
    let mut c = vec![0.0; p];
    for k in (0..p).rev() {
        let s: f64 = (k + 1..p).map(|j| a[k * p + j] * c[j]).sum();
        c[k] = (y[k] - s) / a[k * p + k];
    }
    Some(c)
}

/// Coefficients in `x` from coefficients in `u = (x - c) / h`.
fn unscale(scaled: &[f64], c: f64, h: f64) -> Vec<f64> {
    // sum_j s_j ((x - c)/h)^j, expanded with the binomial theorem.
    let p = scaled.len();
    let mut out = vec![0.0; p];
    for (j, &s) in scaled.iter().enumerate() {
        let sj = s / h.powi(j as i32);
        let mut binom = 1.0;
        for (i, o) in out.iter_mut().enumerate().take(j + 1) {
            // term: C(j, i) x^i (-c)^(j-i)
            *o += sj * binom * (-c).powi((j - i) as i32);
            binom = binom * (j - i) as f64 / (i + 1) as f64;
        }
    }
    out
}

/// True when the polynomial with coefficients `s` (in `u`) is strictly
/// monotone on [-1, 1]: its derivative does not change sign inside, and is
/// not identically zero.
fn strictly_monotone_on_unit(s: &[f64]) -> bool {
    // Derivative coefficients.
    let dcoef: Vec<f64> = s.iter().enumerate().skip(1).map(|(j, c)| j as f64 * c).collect();
    let eval = |u: f64| dcoef.iter().rev().fold(0.0, |acc, c| acc * u + c);
    let scale = dcoef.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
    if scale == 0.0 {
        return false;
    }
    let tiny = 1e-12 * scale;
    // Critical points inside (-1, 1): roots of the derivative (degree <= 2).
    let mut roots = Vec::new();
    match dcoef.len() {
        2 if dcoef[1].abs() > tiny => roots.push(-dcoef[0] / dcoef[1]),
        3 => {
            let (c0, c1, c2) = (dcoef[0], dcoef[1], dcoef[2]);
            if c2.abs() > tiny {
                let disc = c1 * c1 - 4.0 * c2 * c0;
                if disc >= 0.0 {
                    let sq = disc.sqrt();
                    // Numerically stable quadratic roots.
                    let q = -0.5 * (c1 + c1.signum() * sq);
                    if q != 0.0 {
                        roots.push(q / c2);
                        roots.push(c0 / q);
                    } else {
                        roots.push(0.0);
                    }
                }
            } else if c1.abs() > tiny {
                roots.push(-c0 / c1);
            }
        }
        _ => {}
    }
    // Sample the derivative's sign between consecutive critical points.
    let mut cuts: Vec<f64> = roots.into_iter().filter(|r| *r > -1.0 && *r < 1.0).collect();
    cuts.push(-1.0);
    cuts.push(1.0);
    cuts.sort_by(f64::total_cmp);
    let mut sign = 0.0;
    for w in cuts.windows(2) {
        let v = eval(0.5 * (w[0] + w[1]));
        if v.abs() <= tiny {
            return false;
        }
        if sign != 0.0 && v.signum() != sign {
            return false;
        }
        sign = v.signum();
    }
    true
}
