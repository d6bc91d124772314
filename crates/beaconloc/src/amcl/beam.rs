//! The beam (ray casting) laser model (nav2_amcl `beam`).
//!
//! Each beam's measured range `z` is compared with the range `z*` a perfect
//! laser would measure from the particle's laser pose, found by ray casting
//! on the grid ([`OccupancyGrid::cast_ray`]), through the four-part mixture
//! of Probabilistic Robotics table 6.1: a Gaussian hit around `z*`, an
//! exponential for unexpected short readings, a point mass at `z_max` and a
//! uniform random term.
//!
//! With [`Aggregation::Product`] (the default) each part is the book's
//! normalized density on `[0, z_max]` (the hit Gaussian truncated and
//! renormalized, the short exponential renormalized on `[0, z*]`) and
//! beams multiply. [`Aggregation::Nav2Cubed`] is nav2_amcl's exact scoring:
//! unnormalized Gaussian and exponential, `p = 1 + sum pz^3`.
//!
//! Cost: one ray cast per beam and particle (O(range / cell) each); the
//! likelihood field is usually preferred for this reason.
//!
//! Reference: Probabilistic Robotics section 6.3, table 6.1, p. 158
//! (`beam_range_finder_model`), eq. 6.4-6.10; nav2_amcl `beam_model.cpp`.

use std::sync::Arc;

use super::likelihood_field::check_max_beams;
use super::{for_subsampled_beams, Aggregation, LaserModel, MAX_BEAMS};
use crate::error::{non_negative, positive, Error, Result};
use crate::world::grid::OccupancyGrid;
use crate::world::laser::LaserScan;
use crate::{Point2, Pose2};

/// Parameters of [`BeamModel`], nav2_amcl's names and defaults.
///
/// Requires the four weights `>= 0` with a positive sum (nav2's defaults sum
/// to 1.1; the book wants 1 for a density, not enforced), `sigma_hit_m >
/// 0`, `lambda_short > 0`, `laser_max_range_m > 0`, `1 <= max_beams <=`
/// [`MAX_BEAMS`], all finite ([`BeamModelConfig::validate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamModelConfig {
    /// Weight of the hit term (`z_hit`, 0.5).
    pub z_hit: f64,
    /// Weight of the short-reading term (`z_short`, 0.05).
    pub z_short: f64,
    /// Weight of the max-range point mass (`z_max`, 0.05).
    pub z_max: f64,
    /// Weight of the uniform term (`z_rand`, 0.5).
    pub z_rand: f64,
    /// Standard deviation of the hit term, m (`sigma_hit`, 0.2).
    pub sigma_hit_m: f64,
    /// Rate of the short-reading exponential, 1/m (`lambda_short`, 0.1).
    pub lambda_short: f64,
    /// The maximum range `z_max`, m (`laser_max_range`; a reading at or
    /// beyond it, or `+inf`, is a max-range reading). Default 4 m (URG-04LX).
    pub laser_max_range_m: f64,
    /// Beams used per scan, spread evenly (`max_beams`, 60).
    pub max_beams: usize,
    /// How beams combine.
    pub aggregation: Aggregation,
}

impl Default for BeamModelConfig {
    /// nav2_amcl's defaults, a 4 m range, the book's product.
    fn default() -> Self {
        BeamModelConfig {
            z_hit: 0.5,
            z_short: 0.05,
            z_max: 0.05,
            z_rand: 0.5,
            sigma_hit_m: 0.2,
            lambda_short: 0.1,
            laser_max_range_m: 4.0,
            max_beams: 60,
            aggregation: Aggregation::Product,
        }
    }
}

impl BeamModelConfig {
    /// Checks every parameter (see the type's docs).
    pub fn validate(&self) -> Result<()> {
        let mut sum = 0.0;
        for (name, v) in [("z_hit", self.z_hit), ("z_short", self.z_short), ("z_max", self.z_max), ("z_rand", self.z_rand)] {
            sum += non_negative(name, v)?;
        }
        if sum <= 0.0 {
            return Err(Error::InvalidParameter { name: "z_hit + z_short + z_max + z_rand", value: "0".into(), why: "must be > 0" });
        }
        positive("sigma_hit_m", self.sigma_hit_m)?;
        positive("lambda_short", self.lambda_short)?;
        positive("laser_max_range_m", self.laser_max_range_m)?;
        check_max_beams(self.max_beams)
    }

    /// The mixture `p(z | z*)` of one beam (table 6.1, or nav2's `pz`).
    /// `z` is the measured range, already known to be `<= z_max` (a max
    /// reading is passed as `z_max`); `z_star` in `[0, z_max]`.
    pub fn beam_density(&self, z: f64, z_star: f64) -> f64 {
        let zmax = self.laser_max_range_m;
        let s = self.sigma_hit_m;
        let l = self.lambda_short;
        let is_max = z >= zmax;
        match self.aggregation {
            Aggregation::Product => {
                let e = z - z_star;
                // N(z; z*, s) renormalized to [0, z_max].
                let mass = phi((zmax - z_star) / s) - phi(-z_star / s);
                let hit = if mass > 0.0 {
                    (-0.5 * e * e / (s * s)).exp() / (s * (2.0 * std::f64::consts::PI).sqrt()) / mass
                } else {
                    0.0
                };
                let short = if z_star > 0.0 && z <= z_star {
                    l * (-l * z).exp() / (1.0 - (-l * z_star).exp())
                } else {
                    0.0
                };
                let max = if is_max { 1.0 } else { 0.0 };
                let rand = if is_max { 0.0 } else { 1.0 / zmax };
                self.z_hit * hit + self.z_short * short + self.z_max * max + self.z_rand * rand
            }
            Aggregation::Nav2Cubed => {
                // beam_model.cpp, term by term.
                let e = z - z_star;
                let mut pz = self.z_hit * (-(e * e) / (2.0 * s * s)).exp();
                if e < 0.0 {
                    pz += self.z_short * l * (-l * z).exp();
                }
                if is_max {
                    pz += self.z_max;
                } else {
                    pz += self.z_rand / zmax;
                }
                pz
            }
        }
    }
}

/// Standard normal CDF.
fn phi(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// The beam model on one grid.
///
/// Requires a valid [`BeamModelConfig`]. NaN readings and readings below the
/// spec's `range_min_m` are skipped; `+inf`, readings at or beyond the
/// spec's `range_max_m` or `laser_max_range_m` are max-range readings
/// (scored at `z = z_max`, as in the book; nav2 only when exactly equal to
/// `range_max`).
///
/// Reference: Probabilistic Robotics table 6.1; nav2_amcl `BeamModel`.
#[derive(Debug, Clone)]
pub struct BeamModel {
    cfg: BeamModelConfig,
    grid: Arc<OccupancyGrid>,
}

impl BeamModel {
    /// A validated model over `grid`.
    pub fn new(grid: Arc<OccupancyGrid>, cfg: BeamModelConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(BeamModel { cfg, grid })
    }

    /// The configuration.
    pub fn config(&self) -> &BeamModelConfig {
        &self.cfg
    }

    /// The used beams as `(angle in the laser frame, range clipped to z_max)`.
    fn beams(&self, scan: &LaserScan, buf: &mut [[f64; 2]; MAX_BEAMS]) -> usize {
        let spec = &scan.spec;
        let zmax = self.cfg.laser_max_range_m;
        let mut k = 0;
        for_subsampled_beams(scan, self.cfg.max_beams, |i, r| {
            if r.is_nan() || r < spec.range_min_m {
                return;
            }
            let max_reading = r == f64::INFINITY || r >= spec.range_max_m || r >= zmax;
            buf[k] = [spec.angle(i), if max_reading { zmax } else { r }];
            k += 1;
        });
        k
    }

    fn score(&self, beams: &[[f64; 2]], laser: Pose2) -> f64 {
        let zmax = self.cfg.laser_max_range_m;
        let from = Point2::new(laser.x, laser.y);
        let mut acc = 0.0;
        for &[a, z] in beams {
            let z_star = self.grid.cast_ray(from, laser.theta + a, zmax);
            let pz = self.cfg.beam_density(z, z_star);
            acc += match self.cfg.aggregation {
                // A zero density (z_hit only, far off) must not give -inf.
                Aggregation::Product => pz.max(f64::MIN_POSITIVE).ln(),
                Aggregation::Nav2Cubed => pz * pz * pz,
            };
        }
        match self.cfg.aggregation {
            Aggregation::Product => acc,
            Aggregation::Nav2Cubed => (1.0 + acc).ln(),
        }
    }
}

impl LaserModel for BeamModel {
    fn log_likelihood(&self, pose: Pose2, scan: &LaserScan) -> f64 {
        let mut buf = [[0.0; 2]; MAX_BEAMS];
        let k = self.beams(scan, &mut buf);
        self.score(&buf[..k], scan.spec.laser_pose(pose))
    }

    fn weigh(&self, p: &mut crate::pf::Particles, scan: &LaserScan) {
        let mut buf = [[0.0; 2]; MAX_BEAMS];
        let k = self.beams(scan, &mut buf);
        for i in 0..p.len() {
            let lp = scan.spec.laser_pose(Pose2::new(p.x[i], p.y[i], p.theta[i]));
            p.log_w[i] += self.score(&buf[..k], lp);
        }
    }
}
