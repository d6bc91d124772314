//! Accuracy metrics: position error of estimates against ground truth.
//!
//! Each estimate at time `t` is compared with the ground truth linearly
//! interpolated at `t`; estimates before the first or after the last truth
//! sample are not scored (no extrapolation), as dataset-format.md specifies.

use std::collections::BTreeMap;

use crate::{Point2, PoseEstimate, TruthSample};

/// Ground truth position at `t_s`, linearly interpolated; `None` outside the
/// truth's time span or when `truth` is empty. `truth` must be sorted by time.
pub fn truth_at(truth: &[TruthSample], t_s: f64) -> Option<Point2> {
    let first = truth.first()?;
    let last = truth.last()?;
    if !(t_s >= first.t_s && t_s <= last.t_s) {
        return None;
    }
    // First sample with time > t_s; the segment is [i-1, i].
    let i = truth.partition_point(|s| s.t_s <= t_s);
    if i == 0 {
        return Some(Point2::new(first.x_m, first.y_m));
    }
    if i >= truth.len() {
        return Some(Point2::new(last.x_m, last.y_m));
    }
    let a = &truth[i - 1];
    let b = &truth[i];
    let span = b.t_s - a.t_s;
    let u = if span > 0.0 { (t_s - a.t_s) / span } else { 0.0 };
    Some(Point2::new(a.x_m + u * (b.x_m - a.x_m), a.y_m + u * (b.y_m - a.y_m)))
}

/// Summary statistics of a set of position errors, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorStats {
    /// Number of scored estimates.
    pub count: usize,
    /// Mean error.
    pub mean_m: f64,
    /// Median error.
    pub median_m: f64,
    /// 75th percentile.
    pub p75_m: f64,
    /// 90th percentile.
    pub p90_m: f64,
    /// Root mean square error.
    pub rmse_m: f64,
    /// Largest error.
    pub max_m: f64,
}

/// Percentile `q` in [0, 100] of sorted data with linear interpolation
/// between closest ranks (numpy's default), `None` when empty.
pub fn percentile_sorted(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let pos = (q / 100.0).clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    let f = pos - lo as f64;
    Some(sorted[lo] + f * (sorted[hi] - sorted[lo]))
}

impl ErrorStats {
    /// Statistics of `errors_m` (any order); `None` when empty. Non-finite
    /// errors are not expected here: callers score only finite estimates.
    pub fn from_errors(errors_m: &[f64]) -> Option<Self> {
        if errors_m.is_empty() {
            return None;
        }
        let mut e: Vec<f64> = errors_m.to_vec();
        e.sort_by(f64::total_cmp);
        let n = e.len() as f64;
        let mean = e.iter().sum::<f64>() / n;
        let rmse = (e.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
        Some(ErrorStats {
            count: e.len(),
            mean_m: mean,
            median_m: percentile_sorted(&e, 50.0)?,
            p75_m: percentile_sorted(&e, 75.0)?,
            p90_m: percentile_sorted(&e, 90.0)?,
            rmse_m: rmse,
            max_m: *e.last()?,
        })
    }
}

/// The evaluation of one method.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodEvaluation {
    /// Estimates the method produced.
    pub estimates: usize,
    /// Estimates that could be scored (inside the truth's time span, finite).
    pub scored: usize,
    /// Error statistics of the scored estimates; `None` if none was scored.
    pub stats: Option<ErrorStats>,
    /// Availability: the fraction of the truth's whole seconds that hold at
    /// least one scored estimate of this method, in [0, 1].
    pub availability: f64,
    /// Each scored estimate's time and error, in input order.
    pub errors: Vec<(f64, f64)>,
}

/// Scores every method found in `poses` against `truth` (sorted by time).
///
/// Availability counts one-second bins `[t0 + k, t0 + k + 1)` over the
/// truth's span: a method that publishes once per second everywhere scores
/// 1.0; one that only publishes after motion (the thesis's particle filter)
/// scores less.
pub fn evaluate(truth: &[TruthSample], poses: &[PoseEstimate]) -> BTreeMap<String, MethodEvaluation> {
    let mut out: BTreeMap<String, MethodEvaluation> = BTreeMap::new();
    for p in poses {
        let m = out.entry(p.method.clone()).or_insert_with(|| MethodEvaluation {
            estimates: 0,
            scored: 0,
            stats: None,
            availability: 0.0,
            errors: Vec::new(),
        });
        m.estimates += 1;
        if !(p.x_m.is_finite() && p.y_m.is_finite()) {
            continue;
        }
        if let Some(g) = truth_at(truth, p.t_s) {
            m.scored += 1;
            m.errors.push((p.t_s, g.distance(&Point2::new(p.x_m, p.y_m))));
        }
    }
    let (t0, t1) = match (truth.first(), truth.last()) {
        (Some(a), Some(b)) => (a.t_s, b.t_s),
        _ => (0.0, 0.0),
    };
    let n_bins = ((t1 - t0).floor() as usize).max(1);
    for m in out.values_mut() {
        let errs: Vec<f64> = m.errors.iter().map(|e| e.1).collect();
        m.stats = ErrorStats::from_errors(&errs);
        // Scored estimates lie inside [t0, t1], so every bin index is valid.
        let mut bins = vec![false; n_bins];
        for &(t, _) in &m.errors {
            bins[((t - t0).floor() as usize).min(n_bins - 1)] = true;
        }
        m.availability = bins.iter().filter(|b| **b).count() as f64 / n_bins as f64;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ts(t: f64, x: f64, y: f64) -> TruthSample {
        TruthSample { t_s: t, x_m: x, y_m: y, theta_rad: None }
    }

    #[test]
    fn interpolates_and_never_extrapolates() {
        let tr = vec![ts(0.0, 0.0, 0.0), ts(1.0, 2.0, 0.0), ts(2.0, 2.0, 2.0)];
        assert_eq!(truth_at(&tr, 0.5), Some(Point2::new(1.0, 0.0)));
        assert_eq!(truth_at(&tr, 1.5), Some(Point2::new(2.0, 1.0)));
        assert_eq!(truth_at(&tr, 2.0), Some(Point2::new(2.0, 2.0)));
        assert_eq!(truth_at(&tr, -0.1), None);
        assert_eq!(truth_at(&tr, 2.1), None);
        assert_eq!(truth_at(&[], 0.0), None);
        assert_eq!(truth_at(&tr, f64::NAN), None);
    }

    #[test]
    fn percentiles_match_numpy_linear() {
        // numpy.percentile([1,2,3,4], 90) = 3.7, median 2.5
        let v = [1.0, 2.0, 3.0, 4.0];
        assert!((percentile_sorted(&v, 90.0).unwrap() - 3.7).abs() < 1e-12);
        assert!((percentile_sorted(&v, 50.0).unwrap() - 2.5).abs() < 1e-12);
        let s = ErrorStats::from_errors(&[3.0, 4.0, 1.0, 2.0]).unwrap();
        assert_eq!(s.max_m, 4.0);
        assert!((s.rmse_m - (7.5f64).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn evaluate_scores_per_method() {
        let tr: Vec<_> = (0..=10).map(|i| ts(i as f64, i as f64, 0.0)).collect();
        let est = |t: f64, x: f64, m: &str| PoseEstimate {
            t_s: t,
            x_m: x,
            y_m: 0.0,
            theta_rad: None,
            method: m.into(),
            covariance: None,
        };
        let poses = vec![est(0.5, 0.5, "a"), est(1.5, 2.5, "a"), est(20.0, 0.0, "a"), est(3.0, 3.0, "b")];
        let r = evaluate(&tr, &poses);
        let a = &r["a"];
        assert_eq!((a.estimates, a.scored), (3, 2));
        assert!((a.stats.unwrap().mean_m - 0.5).abs() < 1e-12);
        assert!((a.availability - 0.2).abs() < 1e-12);
        assert_eq!(r["b"].stats.unwrap().max_m, 0.0);
    }
}
