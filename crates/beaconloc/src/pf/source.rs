//! Where particles come from ([`ParticleSource`]): uniformly over a box
//! ([`UniformBox`]) or around a pose ([`GaussianAround`]).

use crate::error::{finite, non_negative, Result};
use crate::{wrap_angle, Error, Point2, Pose2};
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
