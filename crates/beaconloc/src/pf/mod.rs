//! A particle filter over the planar pose (x, y, theta), fusing odometry and
//! beacon observations: augmented Monte Carlo localization.
//!
//! - [`motion`]: how particles move ([`ThesisOdometry`], [`BookOdometry`],
//!   [`RandomWalk`]), thesis eq. 3.15-3.21.
//! - [`measurement`]: how they are weighed ([`RangeGaussian`], thesis
//!   eq. 3.24-3.28, [`RssiLogNormal`], and [`RadioMapLikelihood`] on a
//!   learned radio map).
//! - [`resample`]: [`Systematic`] (the thesis's "SRR"), [`Stratified`],
//!   [`Multinomial`], [`Residual`].
//! - [`estimate`]: one pose from the set (thesis eq. 3.13).
//!
//! Particles are stored as structure-of-arrays with log-domain weights, and
//! [`ParticleFilter`] reuses its buffers, so a step allocates nothing.
//!
//! Reference: thesis sections 3.3 and 4.3; Probabilistic Robotics chapters
//! 4, 5, 8 (augmented MCL, table 8.3, p. 258); nav2_amcl `pf.c`.
//!
//! ```
//! use beaconloc::pf::*;
//! use beaconloc::{seeded_rng, PathLossModel, Point2, Pose2};
//! let mut rng = seeded_rng(7);
//! let mut pf = ParticleFilter::new(PfConfig { n_particles: 500, ..PfConfig::default() }).unwrap();
//! let room = UniformBox::new(Point2::new(0.0, 0.0), Point2::new(10.0, 10.0)).unwrap();
//! pf.init_uniform(room.min, room.max, &mut rng).unwrap();
//! let model = PathLossModel::new(-59.0, 2.0).unwrap();
//! let truth = Point2::new(3.0, 4.0);
//! let obs: Vec<BeaconObs> = [(0.0, 0.0), (10.0, 0.0), (0.0, 10.0), (10.0, 10.0)]
//!     .iter()
//!     .map(|&(x, y)| {
//!         let b = Point2::new(x, y);
//!         let r = b.distance(&truth);
//!         BeaconObs { index: 0, beacon: b, dz_m: 0.0, rssi_dbm: model.rssi_at(r), range_m: r, model }
//!     })
//!     .collect();
//! let ranges = RangeGaussian::new(0.3, 0.0).unwrap();
//! let walk = RandomWalk::new(0.05, 0.0).unwrap();
//! for _ in 0..10 {
//!     pf.predict(&walk, &OdomDelta::default(), 1.0, &mut rng);
//!     pf.update(&ranges, &obs, &room, &mut rng);
//! }
//! let e = pf.estimate(EstimateKind::WeightedMean);
//! assert!(e.pose.position().distance(&truth) < 0.3);
//! ```

pub(crate) mod fastmath;

pub mod config;
pub mod estimate;
pub mod filter;
pub mod gate;
pub mod map;
pub mod measurement;
pub mod motion;
pub mod odometry_gains;
pub mod particles;
pub mod radiomap;
pub mod recovery;
pub mod resample;
pub mod source;
pub mod walls;

pub use estimate::{Estimate, EstimateKind};
pub use map::{FreeSpace, MapConstraint, Restricted};
pub use measurement::{BeaconObs, MeasurementModel, RangeGaussian, RssiLogNormal};
pub use odometry_gains::{OdometryCalibration, OdometryCalibrator, OdometryGains};
pub use motion::{AnyMotion, BookOdometry, MotionModel, OdomDelta, RandomWalk, ThesisOdometry};
pub use radiomap::{MapLikelihoodSource, RadioMapLikelihood};
pub use walls::RssiThroughWalls;
pub use resample::{Multinomial, Resampler, ResamplerKind, Residual, Stratified, Systematic};
pub use config::PfConfig;
pub use filter::{ParticleFilter, UpdateOutcome};
pub use gate::UpdateGate;
pub use particles::Particles;
pub use recovery::RecoveryAverages;
pub use source::{GaussianAround, GaussianCov, ParticleSource, UniformBox};
