//! Where particles come from ([`ParticleSource`]): uniformly over a box
//! ([`UniformBox`]), around a pose ([`GaussianAround`]), or around a pose
//! with a full x-y covariance ([`GaussianCov`], an `/initialpose`).

use crate::error::{finite, non_negative, Result};
use crate::{wrap_angle, Cov2, Error, Point2, Pose2};
use rand_distr::{Distribution, StandardNormal};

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

/// Gaussian around a pose with a full x-y covariance and an independent
/// heading variance: what a `geometry_msgs/PoseWithCovarianceStamped` on
/// `/initialpose` gives (entries 0, 1, 6, 7 and 35, the ones nav2_amcl's
/// `handleInitialPose` reads). Sampled through the covariance's Cholesky
/// factor.
///
/// Requires a finite pose, a symmetric positive semi-definite x-y
/// covariance and a heading variance `>= 0`, all finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussianCov {
    /// The mean pose.
    pub pose: Pose2,
    /// Lower Cholesky factor of the x-y covariance: `[l11, l21, l22]`.
    chol: [f64; 3],
    /// Standard deviation of the heading, rad.
    sigma_theta_rad: f64,
}

impl GaussianCov {
    /// A validated source.
    pub fn new(pose: Pose2, cov: Cov2, var_theta_rad2: f64) -> Result<Self> {
        finite("pose.x", pose.x)?;
        finite("pose.y", pose.y)?;
        finite("pose.theta", pose.theta)?;
        for (name, v) in [("cov.xx", cov.xx), ("cov.yy", cov.yy), ("cov.xy", cov.xy), ("var_theta", var_theta_rad2)] {
            finite(name, v)?;
        }
        non_negative("cov.xx", cov.xx)?;
        non_negative("cov.yy", cov.yy)?;
        non_negative("var_theta", var_theta_rad2)?;
        let l11 = cov.xx.sqrt();
        let l21 = if l11 > 0.0 { cov.xy / l11 } else { 0.0 };
        let rest = cov.yy - l21 * l21;
        // A little slack for rounding in a covariance that is singular.
        if rest < -1e-12 * cov.yy.max(1.0) || (l11 == 0.0 && cov.xy != 0.0) {
            return Err(Error::InvalidParameter {
                name: "cov",
                value: format!("[{}, {}; {}, {}]", cov.xx, cov.xy, cov.xy, cov.yy),
                why: "must be positive semi-definite (xy^2 <= xx * yy)",
            });
        }
        Ok(Self { pose, chol: [l11, l21, rest.max(0.0).sqrt()], sigma_theta_rad: var_theta_rad2.sqrt() })
    }
}

impl ParticleSource for GaussianCov {
    fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> Pose2 {
        let n: [f64; 3] = [StandardNormal.sample(rng), StandardNormal.sample(rng), StandardNormal.sample(rng)];
        let [l11, l21, l22] = self.chol;
        Pose2::new(
            self.pose.x + l11 * n[0],
            self.pose.y + l21 * n[0] + l22 * n[1],
            wrap_angle(self.pose.theta + self.sigma_theta_rad * n[2]),
        )
    }
}

#[cfg(test)]
mod cov_tests {
    use super::*;

    #[test]
    fn samples_have_the_covariance_asked_for_and_bad_ones_are_refused() {
        let cov = Cov2 { xx: 0.04, yy: 0.09, xy: 0.03 };
        let src = GaussianCov::new(Pose2::new(5.0, -2.0, 1.0), cov, 0.01).unwrap();
        let mut rng = crate::seeded_rng(3);
        let n = 40_000;
        let s: Vec<Pose2> = (0..n).map(|_| src.sample(&mut rng)).collect();
        let mean = |f: &dyn Fn(&Pose2) -> f64| s.iter().map(f).sum::<f64>() / n as f64;
        let (mx, my) = (mean(&|p| p.x), mean(&|p| p.y));
        let (vxx, vyy, vxy) = (mean(&|p| (p.x - mx).powi(2)), mean(&|p| (p.y - my).powi(2)), mean(&|p| (p.x - mx) * (p.y - my)));
        assert!((mx - 5.0).abs() < 0.005 && (my + 2.0).abs() < 0.005, "{mx} {my}");
        assert!((vxx - 0.04).abs() < 0.002 && (vyy - 0.09).abs() < 0.004 && (vxy - 0.03).abs() < 0.002, "{vxx} {vyy} {vxy}");
        assert!(GaussianCov::new(Pose2::new(0.0, 0.0, 0.0), Cov2 { xx: 0.01, yy: 0.01, xy: 0.02 }, 0.0).is_err());
        assert!(GaussianCov::new(Pose2::new(0.0, 0.0, 0.0), Cov2 { xx: -1.0, yy: 0.01, xy: 0.0 }, 0.0).is_err());
        assert!(GaussianCov::new(Pose2::new(f64::NAN, 0.0, 0.0), Cov2 { xx: 0.0, yy: 0.0, xy: 0.0 }, 0.0).is_err());
        // A point (all zero) is allowed: every particle at the pose.
        let p = GaussianCov::new(Pose2::new(1.0, 2.0, 0.5), Cov2 { xx: 0.0, yy: 0.0, xy: 0.0 }, 0.0).unwrap();
        assert_eq!(p.sample(&mut rng), Pose2::new(1.0, 2.0, 0.5));
    }
}
