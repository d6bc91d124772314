//! Point estimates from the particle set (thesis eq. 3.13).

use super::Particles;
use crate::error::{positive, Result};
use crate::{Cov2, Pose2};

/// How to turn the weighted particle set into one pose.
///
/// Reference: thesis section 3.3, eq. 3.13 (weighted mean) and the two
/// alternatives it names.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EstimateKind {
    /// The weighted mean (heading: weighted circular mean). Good for one
    /// cluster; lands between clusters when there are several.
    WeightedMean,
    /// The highest-weight particle. Robust to several clusters, noisy.
    Best,
    /// The weighted mean of the particles within `radius_m` of the best one:
    /// the mean of the dominant cluster.
    MeanNearBest {
        /// Radius around the best particle, m (> 0).
        radius_m: f64,
    },
}

impl EstimateKind {
    /// [`EstimateKind::MeanNearBest`] with a validated radius.
    pub fn mean_near_best(radius_m: f64) -> Result<Self> {
        Ok(EstimateKind::MeanNearBest { radius_m: positive("radius_m", radius_m)? })
    }
}

/// The radius of `near-best` when chosen by name, m.
pub const NEAR_BEST_RADIUS_M: f64 = 1.0;

/// By name: `mean`, `best`, `near-best` (radius [`NEAR_BEST_RADIUS_M`]; any
/// radius displays as `near-best`).
impl crate::choice::Choice for EstimateKind {
    const KIND: &'static str = "estimate";
    const ALL: &'static [Self] =
        &[EstimateKind::WeightedMean, EstimateKind::Best, EstimateKind::MeanNearBest { radius_m: NEAR_BEST_RADIUS_M }];
    fn name(&self) -> &'static str {
        match self {
            EstimateKind::WeightedMean => "mean",
            EstimateKind::Best => "best",
            EstimateKind::MeanNearBest { .. } => "near-best",
        }
    }
}

crate::choice_str!(EstimateKind);

/// A pose estimate with its spread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The pose.
    pub pose: Pose2,
    /// Weighted covariance of the positions of the particles used, about
    /// their weighted mean, m^2 (for [`EstimateKind::Best`]: all particles).
    pub covariance: Cov2,
    /// Weighted mean squared heading difference from the estimate's
    /// heading, rad^2 (differences wrapped to [-pi, pi)).
    pub var_theta: f64,
}

/// Weighted moments of the particles accepted by `keep`; weights are
/// `exp(log_w - max_log_w)`. `None` when no particle with a positive weight
/// is accepted.
fn moments(p: &Particles, max_lw: f64, keep: impl Fn(usize) -> bool) -> Option<(Pose2, Cov2, f64)> {
    let (mut sw, mut sx, mut sy, mut ss, mut sc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..p.len() {
        if !keep(i) {
            continue;
        }
        let w = (p.log_w[i] - max_lw).exp();
        sw += w;
        sx += w * p.x[i];
        sy += w * p.y[i];
        let (s, c) = p.theta[i].sin_cos();
        ss += w * s;
        sc += w * c;
    }
    if !(sw > 0.0 && sw.is_finite()) {
        return None;
    }
    let (mx, my) = (sx / sw, sy / sw);
    let mt = ss.atan2(sc);
    let (mut xx, mut yy, mut xy, mut tt) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..p.len() {
        if !keep(i) {
            continue;
        }
        let w = (p.log_w[i] - max_lw).exp() / sw;
        let (dx, dy) = (p.x[i] - mx, p.y[i] - my);
        let dt = crate::wrap_angle(p.theta[i] - mt);
        xx += w * dx * dx;
        yy += w * dy * dy;
        xy += w * dx * dy;
        tt += w * dt * dt;
    }
    Some((Pose2::new(mx, my, mt), Cov2 { xx, yy, xy }, tt))
}

/// The estimate of kind `kind` from `p`.
///
/// Requires nothing: an empty set, or weights that are all `-inf` or NaN,
/// give the unweighted mean of the set (or the zero pose with zero spread
/// for an empty set) instead of NaN.
pub fn estimate(p: &Particles, kind: EstimateKind) -> Estimate {
    let zero = Estimate { pose: Pose2::default(), covariance: Cov2::default(), var_theta: 0.0 };
    if p.is_empty() {
        return zero;
    }
    let (best, max_lw) = p
        .log_w
        .iter()
        .enumerate()
        .filter(|(_, w)| !w.is_nan())
        .fold((0, f64::NEG_INFINITY), |(bi, bw), (i, &w)| if w > bw { (i, w) } else { (bi, bw) });
    if max_lw == f64::NEG_INFINITY {
        let (pose, covariance, var_theta) = {
            let mut q = p.clone();
            q.log_w.fill(0.0);
            moments(&q, 0.0, |_| true).unwrap_or((Pose2::default(), Cov2::default(), 0.0))
        };
        return Estimate { pose, covariance, var_theta };
    }
    let all = moments(p, max_lw, |_| true);
    let (pose, covariance, var_theta) = match kind {
        EstimateKind::WeightedMean => all,
        EstimateKind::Best => all.map(|(_, c, _)| {
            let b = Pose2::new(p.x[best], p.y[best], p.theta[best]);
            // Heading spread about the reported heading, so it describes what
            // was returned.
            (b, c, heading_spread_about(p, max_lw, b.theta))
        }),
        EstimateKind::MeanNearBest { radius_m } => {
            let (bx, by) = (p.x[best], p.y[best]);
            let r2 = radius_m * radius_m;
            // The best particle itself is always inside, even for a
            // non-positive or NaN radius, so this never comes back empty.
            moments(p, max_lw, |i| i == best || (p.x[i] - bx).powi(2) + (p.y[i] - by).powi(2) <= r2)
        }
    }
    .unwrap_or((Pose2::new(p.x[best], p.y[best], p.theta[best]), Cov2::default(), 0.0));
    Estimate { pose, covariance, var_theta }
}

fn heading_spread_about(p: &Particles, max_lw: f64, theta: f64) -> f64 {
    let (mut sw, mut tt) = (0.0, 0.0);
    for i in 0..p.len() {
        let w = (p.log_w[i] - max_lw).exp();
        let d = crate::wrap_angle(p.theta[i] - theta);
        sw += w;
        tt += w * d * d;
    }
    if sw > 0.0 {
        tt / sw
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(pts: &[(f64, f64, f64, f64)]) -> Particles {
        let mut p = Particles::with_len(pts.len());
        for (i, &(x, y, t, w)) in pts.iter().enumerate() {
            p.x[i] = x;
            p.y[i] = y;
            p.theta[i] = t;
            p.log_w[i] = w.ln();
        }
        p
    }

    #[test]
    fn weighted_mean_and_covariance() {
        let p = set(&[(0.0, 0.0, 0.1, 1.0), (2.0, 0.0, -0.1, 1.0), (1.0, 3.0, 0.0, 2.0)]);
        let e = estimate(&p, EstimateKind::WeightedMean);
        assert!((e.pose.x - 1.0).abs() < 1e-12 && (e.pose.y - 1.5).abs() < 1e-12);
        assert!(e.pose.theta.abs() < 1e-12);
        assert!((e.covariance.xx - 0.5).abs() < 1e-12);
        assert!((e.covariance.yy - 2.25).abs() < 1e-12);
        assert!(e.covariance.xy.abs() < 1e-12);
        assert!((e.var_theta - 0.005).abs() < 1e-9);
    }

    #[test]
    fn heading_mean_is_circular() {
        let p = set(&[(0.0, 0.0, 3.1, 1.0), (0.0, 0.0, -3.1, 1.0)]);
        let e = estimate(&p, EstimateKind::WeightedMean);
        assert!((e.pose.theta.abs() - std::f64::consts::PI).abs() < 1e-9, "{}", e.pose.theta);
        assert!(e.var_theta < 0.01);
    }

    #[test]
    fn best_and_mean_near_best() {
        let p = set(&[(0.0, 0.0, 0.0, 1.0), (0.2, 0.0, 0.0, 3.0), (10.0, 0.0, 0.0, 2.5), (10.2, 0.0, 0.0, 2.5)]);
        let b = estimate(&p, EstimateKind::Best);
        assert_eq!((b.pose.x, b.pose.y), (0.2, 0.0));
        let m = estimate(&p, EstimateKind::mean_near_best(1.0).unwrap());
        assert!((m.pose.x - 0.15).abs() < 1e-12, "{}", m.pose.x);
        let w = estimate(&p, EstimateKind::WeightedMean);
        assert!(w.pose.x > 4.0);
        assert!(EstimateKind::mean_near_best(0.0).is_err());
    }

    #[test]
    fn degenerate_weights_give_finite_estimates() {
        let mut p = set(&[(1.0, 2.0, 0.0, 1.0), (3.0, 2.0, 0.0, 1.0)]);
        p.log_w = vec![f64::NAN, f64::NEG_INFINITY];
        for k in [EstimateKind::WeightedMean, EstimateKind::Best, EstimateKind::MeanNearBest { radius_m: 1.0 }] {
            let e = estimate(&p, k);
            assert!((e.pose.x - 2.0).abs() < 1e-12 && e.pose.y == 2.0, "{k:?} {e:?}");
        }
        let e = estimate(&Particles::with_len(0), EstimateKind::WeightedMean);
        assert_eq!(e.pose, Pose2::default());
    }
}
