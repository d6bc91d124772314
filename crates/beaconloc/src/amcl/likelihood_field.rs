//! The likelihood field laser model (nav2_amcl `likelihood_field`).
//!
//! Each beam's endpoint, projected into the map from the particle's laser
//! pose, is scored by its distance `d` to the nearest obstacle:
//! `pz = z_hit N(d; 0, sigma_hit) + z_rand / z_max`, with `d` capped at
//! `max_occ_dist` (and set to it for endpoints off the map). The per-cell
//! score is precomputed from the grid's exact Euclidean distance transform
//! ([`crate::world::grid::OccupancyGrid::distance_field`]) into a flat `f32`
//! table, so a beam costs a multiply-add projection and one lookup.
//!
//! Differences from nav2_amcl, on purpose: with [`Aggregation::Product`]
//! (the default) the Gaussian is normalized (`1 / (sigma sqrt(2 pi))`), so
//! `pz` is a density, and beams multiply (`ln p = sum ln pz`) as in
//! Probabilistic Robotics; nav2 drops the normalization and uses
//! `p = 1 + sum pz^3`, available as [`Aggregation::Nav2Cubed`]. Beams are
//! spread evenly over the scan including both ends (see `max_beams`).
//!
//! Reference: Probabilistic Robotics table 6.3, p. 172
//! (`likelihood_field_range_finder_model`); nav2_amcl
//! `likelihood_field_model.cpp` and `map_cspace.cpp`
//! (`laser_likelihood_max_dist`).

use super::{for_subsampled_beams, Aggregation, LaserModel, MAX_BEAMS};
use crate::error::{non_negative, positive, Error, Result};
use crate::world::grid::OccupancyGrid;
use crate::world::laser::LaserScan;
use crate::pf::Particles;
use crate::{Point2, Pose2};

/// Parameters of [`LikelihoodField`], nav2_amcl's names in brackets.
///
/// Requires `z_hit, z_rand >= 0` with `z_hit + z_rand > 0`, `sigma_hit_m >
/// 0`, `max_occ_dist_m > 0`, `laser_max_range_m > 0`, `1 <= max_beams <=`
/// [`MAX_BEAMS`], all finite ([`LikelihoodFieldConfig::validate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LikelihoodFieldConfig {
    /// Weight of the Gaussian hit term (`z_hit`, nav2 default 0.5).
    pub z_hit: f64,
    /// Weight of the uniform random term (`z_rand`, nav2 default 0.5).
    pub z_rand: f64,
    /// Standard deviation of the hit term, m (`sigma_hit`, nav2 default 0.2).
    pub sigma_hit_m: f64,
    /// Distances to obstacles are capped here, m
    /// (`laser_likelihood_max_dist`, nav2 default 2.0).
    pub max_occ_dist_m: f64,
    /// `z_max` of the random term, and beams at or beyond it are skipped, m
    /// (`laser_max_range`; nav2's default 100 m means "use the scan's
    /// `range_max`"; the table is precomputed, so it is fixed here: the
    /// default is the URG-04LX's 4 m).
    pub laser_max_range_m: f64,
    /// Beams used per scan, spread evenly (`max_beams`, nav2 default 60).
    pub max_beams: usize,
    /// How beams combine (nav2 sums cubes; default: the book's product).
    pub aggregation: Aggregation,
}

impl Default for LikelihoodFieldConfig {
    /// nav2_amcl's defaults (z_hit 0.5, z_rand 0.5, sigma_hit 0.2 m,
    /// max_occ_dist 2 m, 60 beams), a 4 m range (URG-04LX), the book's product.
    fn default() -> Self {
        LikelihoodFieldConfig {
            z_hit: 0.5,
            z_rand: 0.5,
            sigma_hit_m: 0.2,
            max_occ_dist_m: 2.0,
            laser_max_range_m: 4.0,
            max_beams: 60,
            aggregation: Aggregation::Product,
        }
    }
}

impl LikelihoodFieldConfig {
    /// Checks every parameter (see the type's docs).
    pub fn validate(&self) -> Result<()> {
        let zh = non_negative("z_hit", self.z_hit)?;
        let zr = non_negative("z_rand", self.z_rand)?;
        if zh + zr <= 0.0 {
            return Err(Error::InvalidParameter { name: "z_hit + z_rand", value: "0".into(), why: "must be > 0" });
        }
        positive("sigma_hit_m", self.sigma_hit_m)?;
        positive("max_occ_dist_m", self.max_occ_dist_m)?;
        positive("laser_max_range_m", self.laser_max_range_m)?;
        check_max_beams(self.max_beams)
    }

    /// The per-beam score at obstacle distance `d`: `ln pz` for the product,
    /// `pz^3` (nav2's unnormalized `pz`) for nav2's sum.
    fn beam_score(&self, d: f64) -> f64 {
        let s = self.sigma_hit_m;
        let rand = self.z_rand / self.laser_max_range_m;
        match self.aggregation {
            Aggregation::Product => {
                let norm = 1.0 / (s * (2.0 * std::f64::consts::PI).sqrt());
                (self.z_hit * norm * (-0.5 * d * d / (s * s)).exp() + rand).ln()
            }
            Aggregation::Nav2Cubed => {
                let pz = self.z_hit * (-d * d / (2.0 * s * s)).exp() + rand;
                pz * pz * pz
            }
        }
    }
}

pub(super) fn check_max_beams(m: usize) -> Result<()> {
    if m == 0 || m > MAX_BEAMS {
        return Err(Error::InvalidParameter { name: "max_beams", value: m.to_string(), why: "must be in 1..=2048" });
    }
    Ok(())
}

/// The likelihood field over one grid: a flat table of per-beam scores,
/// one per cell.
///
/// Requires a valid [`LikelihoodFieldConfig`]. Beams that are not returns
/// of the scan's spec, or at or beyond `laser_max_range_m`, are skipped (as
/// nav2 skips max-range and NaN readings); an endpoint off the grid scores
/// as `max_occ_dist_m` from any obstacle.
///
/// Reference: Probabilistic Robotics table 6.3; nav2_amcl
/// `LikelihoodFieldModel::sensorFunction`.
#[derive(Debug, Clone, PartialEq)]
pub struct LikelihoodField {
    cfg: LikelihoodFieldConfig,
    origin: Point2,
    inv_res: f64,
    width: usize,
    height: usize,
    /// Per-beam score per cell (see `LikelihoodFieldConfig::beam_score`).
    table: Vec<f32>,
    /// The score of an endpoint off the grid.
    off_map: f32,
}

impl LikelihoodField {
    /// Precomputes the field for `grid` (one distance transform, O(cells)).
    pub fn new(grid: &OccupancyGrid, cfg: LikelihoodFieldConfig) -> Result<Self> {
        cfg.validate()?;
        let df = grid.distance_field();
        let cap = cfg.max_occ_dist_m;
        let table = df.values().iter().map(|&d| cfg.beam_score(d.min(cap)) as f32).collect();
        Ok(LikelihoodField {
            cfg,
            origin: grid.origin(),
            inv_res: 1.0 / grid.resolution_m(),
            width: grid.width(),
            height: grid.height(),
            table,
            off_map: cfg.beam_score(cap) as f32,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &LikelihoodFieldConfig {
        &self.cfg
    }

    /// The per-beam score (as stored, see [`Aggregation`]) of an endpoint
    /// at `p`: `ln pz` for the product, `pz^3` for nav2's sum.
    pub fn beam_score_at(&self, p: Point2) -> f64 {
        f64::from(self.lookup(p.x, p.y))
    }

    #[inline(always)]
    fn lookup(&self, ex: f64, ey: f64) -> f32 {
        let fx = (ex - self.origin.x) * self.inv_res;
        let fy = (ey - self.origin.y) * self.inv_res;
        // NaN fails both comparisons and lands off the map.
        if fx >= 0.0 && fy >= 0.0 && fx < self.width as f64 && fy < self.height as f64 {
            self.table[fy as usize * self.width + fx as usize]
        } else {
            self.off_map
        }
    }

    /// The used beams' endpoints in the laser frame, into `buf`; returns
    /// how many.
    fn endpoints(&self, scan: &LaserScan, buf: &mut [[f64; 2]; MAX_BEAMS]) -> usize {
        let mut k = 0;
        let (spec, zmax) = (&scan.spec, self.cfg.laser_max_range_m);
        for_subsampled_beams(scan, self.cfg.max_beams, |i, r| {
            if spec.is_return(r) && r < zmax {
                let (s, c) = spec.angle(i).sin_cos();
                buf[k] = [r * c, r * s];
                k += 1;
            }
        });
        k
    }

    /// Sum of scores of `beams` (laser frame) for a laser at `(lx, ly)`
    /// with heading cosine/sine `(c, s)`.
    #[inline(always)]
    fn score(&self, beams: &[[f64; 2]], lx: f64, ly: f64, c: f64, s: f64) -> f64 {
        let mut acc = 0.0f64;
        for &[bx, by] in beams {
            acc += f64::from(self.lookup(lx + c * bx - s * by, ly + s * bx + c * by));
        }
        match self.cfg.aggregation {
            Aggregation::Product => acc,
            Aggregation::Nav2Cubed => (1.0 + acc).ln(),
        }
    }
}

impl LaserModel for LikelihoodField {
    fn log_likelihood(&self, pose: Pose2, scan: &LaserScan) -> f64 {
        let mut buf = [[0.0; 2]; MAX_BEAMS];
        let k = self.endpoints(scan, &mut buf);
        let lp = scan.spec.laser_pose(pose);
        let (s, c) = lp.theta.sin_cos();
        self.score(&buf[..k], lp.x, lp.y, c, s)
    }

    fn weigh(&self, p: &mut Particles, scan: &LaserScan) {
        let mut buf = [[0.0; 2]; MAX_BEAMS];
        let k = self.endpoints(scan, &mut buf);
        let beams = &buf[..k];
        let m = scan.spec.mount;
        let (ms, mc) = m.theta.sin_cos();
        let n = p.len();
        let (xs, ys, ts, lws) = (&p.x[..n], &p.y[..n], &p.theta[..n], &mut p.log_w[..n]);
        for i in 0..n {
            let (s, c) = ts[i].sin_cos();
            // Laser pose by angle addition: no second sin_cos per particle.
            let lx = xs[i] + c * m.x - s * m.y;
            let ly = ys[i] + s * m.x + c * m.y;
            let (ls, lc) = (s * mc + c * ms, c * mc - s * ms);
            lws[i] += self.score(beams, lx, ly, lc, ls);
        }
    }
}
