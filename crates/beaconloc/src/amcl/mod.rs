//! Laser Monte Carlo localization with nav2_amcl's features, and its fusion
//! with BLE: the kidnapped robot, solved (thesis section 5.6, planned and
//! never done there).
//!
//! - [`LaserModel`]: how a particle explains a [`LaserScan`]:
//!   [`LikelihoodField`] (nav2 `likelihood_field`, Probabilistic Robotics
//!   table 6.3) and [`BeamModel`] (nav2 `beam`, table 6.1, ray casting with
//!   [`crate::world::grid::OccupancyGrid::cast_ray`]).
//! - [`kld`]: KLD-sampling, the particle count from the number of occupied
//!   histogram bins ([`kld_bound`], Fox 2003, table 8.4).
//! - [`Amcl`]: the filter: a variable particle count by KLD resampling,
//!   augmented MCL (`alpha_slow` / `alpha_fast`), `resample_interval`,
//!   global localization over free space, `/initialpose`, and the weighted
//!   mean of the heaviest cluster as the pose ([`cluster`]).
//! - [`DisagreementGate`] (from [`crate::amcl::supervisor`]): "laser and BLE have disagreed for long enough",
//!   shared with the AMCL supervisor.
//! - [`FusedLocalizer`]: the streaming engine: laser scans, odometry and
//!   RSSI in; AMCL weighs laser and BLE, and keeps a BLE-only particle
//!   filter whose posterior supplies the particles injected when the laser
//!   likelihood collapses or laser and BLE disagree.
//!
//! Particles are the crate's structure-of-arrays [`Particles`] with log
//! weights; the models add to `log_w` and never allocate per particle.
//!
//! Reference: nav2_amcl (`amcl_node.cpp`, `pf/pf.c`, `pf/pf_kdtree.c`,
//! `sensors/laser/likelihood_field_model.cpp`, `beam_model.cpp`);
//! Probabilistic Robotics chapters 6 and 8; Fox, "Adapting the sample size
//! in particle filters through KLD-sampling", IJRR 22(12), 2003.
//!
//! ```
//! use std::sync::Arc;
//! use beaconloc::amcl::{Amcl, AmclConfig, LikelihoodField, LikelihoodFieldConfig};
//! use beaconloc::world::grid::{Cell, OccupancyGrid};
//! use beaconloc::world::laser::{LaserScan, LaserSpec};
//! use beaconloc::{seeded_rng, Point2, Pose2};
//! // A 4 x 3 m room of 0.1 m cells with walls all round.
//! let (w, h) = (40, 30);
//! let cells = (0..w * h)
//!     .map(|i| { let (x, y) = (i % w, i / w);
//!         if x == 0 || y == 0 || x == w - 1 || y == h - 1 { Cell::Occupied } else { Cell::Free } })
//!     .collect();
//! let grid = Arc::new(OccupancyGrid::new(0.1, Point2::new(0.0, 0.0), w, h, cells).unwrap());
//! let field = LikelihoodField::new(&grid, LikelihoodFieldConfig::default()).unwrap();
//! let mut amcl = Amcl::new(AmclConfig::default(), grid.clone()).unwrap();
//! let mut rng = seeded_rng(1);
//! amcl.init_pose(Pose2::new(1.0, 1.0, 0.0), 0.2, 0.2, &mut rng).unwrap();
//! let spec = LaserSpec::urg_04lx();
//! let truth = Pose2::new(1.1, 1.0, 0.05);
//! let ranges = (0..spec.n_beams).map(|i| grid.cast_ray(truth.position(), truth.theta + spec.angle(i), spec.range_max_m)).collect();
//! let scan = LaserScan::new(0.0, spec, ranges).unwrap();
//! for _ in 0..5 {
//!     amcl.update_free_space(&field, &scan, &mut rng);
//! }
//! assert!(amcl.estimate().pose.position().distance(&truth.position()) < 0.1);
//! ```

pub mod beam;
pub mod cluster;
pub mod filter;
pub mod fused;
pub mod kld;
pub mod likelihood_field;
pub mod supervisor;

pub use beam::{BeamModel, BeamModelConfig};
pub use cluster::AmclEstimate;
pub use filter::{Amcl, AmclConfig, AmclStats, AmclUpdate};
pub use fused::{BlePosterior, FusedConfig, FusedLocalizer, FusedOutcome, FusedStats, FusionMode};
pub use supervisor::{mahalanobis, DisagreementGate, Supervisor, SupervisorConfig};
pub use kld::{kld_bound, normal_upper_quantile};
pub use likelihood_field::{LikelihoodField, LikelihoodFieldConfig};

use crate::world::laser::LaserScan;
use crate::pf::Particles;
use crate::Pose2;

/// Most beams a model evaluates per scan (its endpoints live on the stack).
pub const MAX_BEAMS: usize = 2048;

/// How per-beam likelihoods become a particle's weight factor.
///
/// Reference: Probabilistic Robotics tables 6.1 and 6.3 (product of
/// densities, beams independent); nav2_amcl `likelihood_field_model.cpp`
/// and `beam_model.cpp` (`p = 1 + sum pz^3`, "ad-hoc weighting scheme for
/// combining beam probs; works well, though...").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Aggregation {
    /// `ln p = sum_beams ln pz`, with the normalized densities of the book:
    /// a proper likelihood, so averages and BLE fusion are consistent.
    #[default]
    Product,
    /// nav2_amcl's: unnormalized Gaussians, `p = 1 + sum_beams pz^3`
    /// (`ln p` added to the log-weight). Much flatter than the product,
    /// which makes nav2 tolerant of unmodelled obstacles but slow to
    /// disambiguate.
    Nav2Cubed,
}

/// The laser models by name, as nav2_amcl's `laser_model_type`:
/// `likelihood-field` ([`LikelihoodField`]) or `beam` ([`BeamModel`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LaserModelKind {
    /// [`LikelihoodField`].
    LikelihoodField,
    /// [`BeamModel`].
    Beam,
}

impl crate::choice::Choice for LaserModelKind {
    const KIND: &'static str = "laser model";
    const ALL: &'static [Self] = &[LaserModelKind::LikelihoodField, LaserModelKind::Beam];
    fn name(&self) -> &'static str {
        match self {
            LaserModelKind::LikelihoodField => "likelihood-field",
            LaserModelKind::Beam => "beam",
        }
    }
}

crate::choice_str!(LaserModelKind);

/// A laser measurement model: how well a robot pose explains a scan.
///
/// Requires the likelihood to be comparable between particles of one scan
/// (a density in the same units for all). Beams that are not returns
/// ([`crate::world::laser::LaserSpec::is_return`]) are handled as the model's docs
/// say; no input makes it panic or return NaN for a finite pose.
///
/// Reference: Probabilistic Robotics chapter 6; nav2_amcl `Laser::sensorUpdate`.
pub trait LaserModel {
    /// `ln p(scan | robot at pose)`.
    fn log_likelihood(&self, pose: Pose2, scan: &LaserScan) -> f64;

    /// Adds `ln p(scan | particle)` to every particle's log-weight.
    /// Implementors override it with a loop computing the same values faster.
    fn weigh(&self, p: &mut Particles, scan: &LaserScan) {
        for i in 0..p.len() {
            p.log_w[i] += self.log_likelihood(Pose2::new(p.x[i], p.y[i], p.theta[i]), scan);
        }
    }
}

/// A boxed model (e.g. `Box<dyn LaserModel>`, to choose the model at run
/// time) is a model.
impl<T: LaserModel + ?Sized> LaserModel for Box<T> {
    fn log_likelihood(&self, pose: Pose2, scan: &LaserScan) -> f64 {
        (**self).log_likelihood(pose, scan)
    }
    fn weigh(&self, p: &mut Particles, scan: &LaserScan) {
        (**self).weigh(p, scan)
    }
}

/// Index of the `j`-th of `m` beams spread evenly over `n` (both ends
/// included). nav2_amcl steps by `(n - 1) / (m - 1)` rounded down, which can
/// use more than `m` beams (62 of 682 for 60) and misses the last ones.
fn beam_index(j: usize, m: usize, n: usize) -> usize {
    if m >= n {
        j
    } else if m == 1 {
        (n - 1) / 2
    } else {
        // Rounded to nearest; exact in integers.
        (2 * j * (n - 1) + (m - 1)) / (2 * (m - 1))
    }
}

/// Calls `f(beam index, range)` for the evenly subsampled beams of `scan`
/// (at most `max_beams`, see [`beam_index`]).
fn for_subsampled_beams(scan: &LaserScan, max_beams: usize, mut f: impl FnMut(usize, f64)) {
    let n = scan.spec.n_beams.min(scan.ranges_m.len());
    if n == 0 {
        return;
    }
    let m = max_beams.min(n);
    for j in 0..m {
        let i = beam_index(j, m, n);
        f(i, scan.ranges_m[i]);
    }
}

#[cfg(test)]
mod tests;
