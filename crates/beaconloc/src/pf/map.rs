//! Map constraints: particles stay in the free cells of an occupancy grid.
//!
//! With a [`MapConstraint`] set on the [`ParticleFilter`](super::ParticleFilter),
//! a particle whose move (motion model or post-resampling jitter) crosses
//! or ends in a cell that is not free stays where it was, and its weight is
//! multiplied by [`MapConstraint::blocked_weight`]; [`FreeSpace`] draws new
//! particles (initialization, augmented-MCL injection) only in free cells.
//! Together they guarantee that no particle ever sits in a wall, provided
//! the grid has a free cell.
//!
//! Staying put with weight 1 is a Metropolis rejection: with a symmetric
//! random walk it keeps the particle density uniform over free space up to
//! the walls (killing blocked particles instead would thin the cloud near
//! walls). With odometry, a move through a wall contradicts the particle's
//! hypothesis, so a weight of 0 (nav2_amcl and Probabilistic Robotics
//! section 8.3.5 drop such particles) is the right choice.
//!
//! Reference: Probabilistic Robotics section 8.3.5 (map-consistent motion:
//! `p(x' | u, x, m)` is zero where the map says the pose cannot be);
//! nav2_amcl's free-space pose generator (`uniformPoseGenerator`).

use std::sync::Arc;

use crate::error::Result;
use crate::world::grid::OccupancyGrid;
use crate::{Error, Pose2};

use super::ParticleSource;

/// An occupancy grid the particles must respect, and what a blocked move costs.
///
/// Requires a grid with at least one free cell and `blocked_weight` in [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct MapConstraint {
    grid: Arc<OccupancyGrid>,
    free: Arc<Vec<(usize, usize)>>,
    blocked_weight: f64,
}

impl MapConstraint {
    /// A validated constraint.
    pub fn new(grid: Arc<OccupancyGrid>, blocked_weight: f64) -> Result<Self> {
        if !(0.0..=1.0).contains(&blocked_weight) {
            return Err(Error::InvalidParameter {
                name: "blocked_weight",
                value: blocked_weight.to_string(),
                why: "must be in [0, 1]",
            });
        }
        let free = grid.free_cells();
        if free.is_empty() {
            return Err(Error::NotEnoughData("the occupancy grid has no free cell".into()));
        }
        Ok(Self { grid, free: Arc::new(free), blocked_weight })
    }

    /// The grid.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// Factor applied to the weight of a particle whose move was blocked.
    pub fn blocked_weight(&self) -> f64 {
        self.blocked_weight
    }

    /// A source of particles uniform over the free cells (see [`FreeSpace`]).
    pub fn free_space(&self) -> FreeSpace<'_> {
        FreeSpace { grid: &self.grid, free: &self.free }
    }
}

/// Poses uniform over the free cells of a grid, uniform heading.
///
/// Reference: nav2_amcl `uniformPoseGenerator` (draws from the free cells).
#[derive(Debug, Clone, Copy)]
pub struct FreeSpace<'a> {
    grid: &'a OccupancyGrid,
    free: &'a [(usize, usize)],
}

impl ParticleSource for FreeSpace<'_> {
    fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> Pose2 {
        let (cx, cy) = self.free[rng.random_range(0..self.free.len())];
        let r = self.grid.resolution_m();
        let o = self.grid.origin();
        // Strictly inside the cell: a point on the upper edge would belong
        // to the neighbour, which may not be free.
        let u = rng.random::<f64>() * (1.0 - 1e-9);
        let v = rng.random::<f64>() * (1.0 - 1e-9);
        let t = std::f64::consts::PI * (2.0 * rng.random::<f64>() - 1.0);
        Pose2::new(o.x + (cx as f64 + u) * r, o.y + (cy as f64 + v) * r, t)
    }
}

/// Another source restricted to free space: draws from `inner` until the
/// pose is free (at most `tries` times), then falls back to [`FreeSpace`].
#[derive(Debug, Clone, Copy)]
pub struct Restricted<'a, S> {
    /// The source whose poses are kept when free.
    pub inner: &'a S,
    /// The map.
    pub map: &'a MapConstraint,
    /// Draws from `inner` before falling back.
    pub tries: usize,
}

impl<S: ParticleSource> ParticleSource for Restricted<'_, S> {
    fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> Pose2 {
        for _ in 0..self.tries {
            let p = self.inner.sample(rng);
            if self.map.grid.is_free(p.position()) {
                return p;
            }
        }
        self.map.free_space().sample(rng)
    }
}
