//! The pipeline flags shared by `locate`, `demo`, `run`, `view` and
//! `bench-dataset`, and their conversion into the core's validated
//! [`LocateConfig`]. Every default is the core's ([`LocateConfig::default`],
//! [`PathLossModel::DEFAULT`], the motion model's own noise), so what
//! `--help` documents is what the library does unless told otherwise.

use anyhow::{Context, Result};
use clap::Args;

use beaconloc::rssi::filter::FilterSpec;
use beaconloc::fix::fingerprint::KnnConfig;
use beaconloc::pipeline::{Calibrate, LikelihoodChoice, LikelihoodKind, LocateConfig, MotionChoice, MotionKind, PfSettings};
use beaconloc::pf::{EstimateKind, PfConfig, ResamplerKind, UpdateGate};
use beaconloc::PathLossModel;

use super::{choice, list_f64, usage, Alpha, FilterList};

/// The core's defaults, which the flags document.
fn d() -> LocateConfig {
    LocateConfig::default()
}

/// The default likelihood's kind, shadowing std and outlier weight.
fn default_likelihood() -> (LikelihoodKind, f64) {
    match d().pf.likelihood {
        LikelihoodChoice::Rssi { outlier_weight, .. } => (LikelihoodKind::Rssi, outlier_weight),
        LikelihoodChoice::Range { .. } => (LikelihoodKind::Range, 0.0),
    }
}

use beaconloc::pipeline::RANGE_SIGMA_M;

/// `--alpha`'s help, with each model's own noise.
fn alpha_help() -> String {
    format!(
        "Motion noise alpha1..alpha4, comma separated (default: thesis {}; book {})",
        Alpha(MotionKind::Thesis.default_alpha()),
        Alpha(MotionKind::Book.default_alpha())
    )
}

/// The knobs shared by `locate`, `demo`, `run`, `view` and `bench-dataset`.
#[derive(Debug, Args, Clone)]
pub struct Tuning {
    /// Models for beacons without one in beacons.csv: per-beacon (fit
    /// calibration.csv), pooled, or none (use --rssi-at-1m / --path-loss-exponent).
    #[arg(long, value_parser = choice::<Calibrate>(), default_value_t = Calibrate::PerBeacon)]
    pub calibrate: Calibrate,
    /// Default RSSI at 1 m, dBm.
    #[arg(long, default_value_t = PathLossModel::DEFAULT.rssi_at_1m_dbm, allow_hyphen_values = true)]
    pub rssi_at_1m: f64,
    /// Default path-loss exponent.
    #[arg(long, visible_alias = "exponent", default_value_t = PathLossModel::DEFAULT.path_loss_exponent)]
    pub path_loss_exponent: f64,
    /// Use the thesis's model `d = 10^((-rssi - a)/b)` for every beacon,
    /// given as A,B (its hand-tuned choice: 50,50). Overrides the others.
    #[arg(long, value_name = "A,B")]
    pub thesis_model: Option<String>,
    /// Shadowing std, dB: range uncertainty and the RSSI likelihood.
    #[arg(long, default_value_t = d().sigma_db)]
    pub sigma_db: f64,
    /// A beacon not heard for this long is dropped, s.
    #[arg(long, default_value_t = d().max_age_s)]
    pub max_age: f64,
    /// Time between trilateration / fingerprint fixes, s.
    #[arg(long, default_value_t = d().period_s)]
    pub period: f64,
    /// Receiver height above the floor, m (beacon z in beacons.csv makes ranges 3-D).
    #[arg(long)]
    pub receiver_z: Option<f64>,
    /// RSSI of beacons not heard, for fingerprinting, dBm.
    #[arg(long, default_value_t = d().knn.missing_dbm, allow_hyphen_values = true)]
    pub missing_rssi: f64,
    /// Fingerprinting: only search reference points this close to the previous fix, m.
    #[arg(long)]
    pub search_radius: Option<f64>,
    /// Particles.
    #[arg(long, default_value_t = d().pf.core.n_particles)]
    pub particles: usize,
    /// Receiver sensitivity, dBm: the particle filter's RSSI likelihood is
    /// conditioned on a packet being heard at all (removes the bias of far
    /// beacons heard only on their strong packets). Default: not conditioned.
    #[arg(long, value_name = "DBM", allow_hyphen_values = true)]
    pub detection_floor: Option<f64>,
    /// Resampler.
    #[arg(long, value_parser = choice::<ResamplerKind>(), default_value_t = d().pf.core.resampler)]
    pub resampler: ResamplerKind,
    /// Resample when the effective sample size falls below this fraction.
    #[arg(long, default_value_t = d().pf.core.resample_neff_frac)]
    pub neff: f64,
    /// Particle filter likelihood: rssi (log-normal, in dB) or range (thesis 3.26).
    #[arg(long, value_parser = choice::<LikelihoodKind>(), default_value_t = default_likelihood().0)]
    pub likelihood: LikelihoodKind,
    /// Range likelihood std, m (with --likelihood range).
    #[arg(long, default_value_t = RANGE_SIGMA_M)]
    pub sigma_range: f64,
    /// Weight of the outlier term of the RSSI likelihood.
    #[arg(long, default_value_t = default_likelihood().1)]
    pub outlier_weight: f64,
    /// Odometry motion model: thesis (eq. 3.18-3.21) or book (Prob. Robotics, nav2_amcl).
    #[arg(long, value_parser = choice::<MotionKind>(), default_value_t = d().pf.motion.kind())]
    pub motion: MotionKind,
    #[arg(long, value_name = "A1,A2,A3,A4", help = alpha_help())]
    pub alpha: Option<Alpha>,
    /// Random walk without odometry, m per sqrt(s).
    #[arg(long, default_value_t = d().pf.random_walk_sigma_m)]
    pub walk_sigma: f64,
    /// Update when odometry moved this far, m.
    #[arg(long, default_value_t = d().pf.gate.min_trans_m)]
    pub update_min_d: f64,
    /// Update when odometry turned this much, rad.
    #[arg(long, default_value_t = d().pf.gate.min_rot_rad)]
    pub update_min_a: f64,
    /// Update at least this often even when parked, s.
    #[arg(long, default_value_t = d().pf.gate.max_interval_s)]
    pub update_max_interval: f64,
    /// Augmented MCL slow average rate (nav2_amcl recovery_alpha_slow; 0 disables).
    #[arg(long, default_value_t = d().pf.core.alpha_slow)]
    pub alpha_slow: f64,
    /// Augmented MCL fast average rate (nav2_amcl recovery_alpha_fast; 0 disables).
    #[arg(long, default_value_t = d().pf.core.alpha_fast)]
    pub alpha_fast: f64,
    /// Pose estimate: mean, best, or near-best (mean within 1 m of the best).
    #[arg(long, value_parser = choice::<EstimateKind>(), default_value_t = d().pf.estimate)]
    pub estimate: EstimateKind,
    /// Start the particle filter around this pose in the map frame instead of
    /// uniformly over the area: `X,Y,THETA` or `X,Y,THETA,SIGMA_XY,SIGMA_THETA` (m, rad;
    /// default sigmas 0.5 m and 0.3 rad).
    #[arg(long, value_name = "X,Y,THETA", allow_hyphen_values = true)]
    pub initial_pose: Option<String>,
    /// Particle filter seed.
    #[arg(long, default_value_t = d().pf.seed)]
    pub seed: u64,
}

/// The default stds of `--initial-pose X,Y,THETA`: m, rad.
const INITIAL_SIGMAS: (f64, f64) = (0.5, 0.3);

impl Default for Tuning {
    /// The flags as `beaconloc locate` has them with none given.
    fn default() -> Self {
        use clap::Parser;
        #[derive(Parser)]
        struct Wrap {
            #[command(flatten)]
            t: Tuning,
        }
        Wrap::parse_from(["beaconloc"]).t
    }
}

impl Tuning {
    /// How to fill in models, and the default (or forced thesis) model;
    /// the flag is true when `--thesis-model` forces one model on every beacon.
    pub fn models(&self) -> Result<(Calibrate, PathLossModel, bool)> {
        if let Some(ab) = &self.thesis_model {
            let [a, b] = list_f64::<2>("thesis-model", ab)?;
            let m = PathLossModel::from_thesis_ab(a, b).map_err(|e| usage(format!("--thesis-model: {e}")))?;
            return Ok((Calibrate::None, m, true));
        }
        let m = PathLossModel::new(self.rssi_at_1m, self.path_loss_exponent).map_err(|e| usage(format!("default model: {e}")))?;
        Ok((self.calibrate, m, false))
    }

    /// One validated pipeline configuration per filter of a `--filter` list.
    pub fn locate_configs(&self, filters: &FilterList) -> Result<Vec<LocateConfig>> {
        filters.0.iter().map(|f| self.locate_config(*f)).collect()
    }

    /// `--initial-pose`: the pose and its two stds.
    fn initial_pose(&self) -> Result<Option<(beaconloc::Pose2, f64, f64)>> {
        let Some(p) = &self.initial_pose else { return Ok(None) };
        let (pose, sxy, sth) = match p.split(',').count() {
            3 => (list_f64::<3>("initial-pose", p)?, INITIAL_SIGMAS.0, INITIAL_SIGMAS.1),
            5 => {
                let a = list_f64::<5>("initial-pose", p)?;
                ([a[0], a[1], a[2]], a[3], a[4])
            }
            _ => return Err(usage(format!("--initial-pose `{p}`: expected X,Y,THETA or X,Y,THETA,SIGMA_XY,SIGMA_THETA"))),
        };
        Ok(Some((beaconloc::Pose2::new(pose[0], pose[1], pose[2]), sxy, sth)))
    }

    /// The validated pipeline configuration for `filter`: the core's
    /// defaults with the flags applied.
    pub fn locate_config(&self, filter: FilterSpec) -> Result<LocateConfig> {
        let likelihood = match self.likelihood {
            LikelihoodKind::Rssi => LikelihoodChoice::Rssi { sigma_db: self.sigma_db, outlier_weight: self.outlier_weight },
            LikelihoodKind::Range => LikelihoodChoice::Range { sigma_m: self.sigma_range, sigma_rel: 0.0 },
        };
        let base = d();
        let cfg = LocateConfig {
            filter,
            max_age_s: self.max_age,
            period_s: self.period,
            sigma_db: self.sigma_db,
            receiver_z_m: self.receiver_z,
            knn: KnnConfig { missing_dbm: self.missing_rssi, search_radius_m: self.search_radius, ..base.knn },
            pf: PfSettings {
                core: PfConfig {
                    n_particles: self.particles,
                    resampler: self.resampler,
                    resample_neff_frac: self.neff,
                    alpha_slow: self.alpha_slow,
                    alpha_fast: self.alpha_fast,
                    ..base.pf.core
                },
                motion: MotionChoice::new(self.motion, self.alpha.map(|a| a.0)),
                random_walk_sigma_m: self.walk_sigma,
                likelihood,
                gate: UpdateGate {
                    min_trans_m: self.update_min_d,
                    min_rot_rad: self.update_min_a,
                    max_interval_s: self.update_max_interval,
                },
                estimate: self.estimate,
                initial_pose: self.initial_pose()?,
                seed: self.seed,
                detection_floor_dbm: self.detection_floor,
                ..base.pf
            },
            ..base
        };
        cfg.validate().map_err(|e| usage(e.to_string())).context("invalid settings")?;
        Ok(cfg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The documented defaults are the core's: `locate` without flags runs
    /// `LocateConfig::default()` (it sets no field from data here; the map
    /// and walls come from `--map` / `--walls`).
    #[test]
    fn no_flags_is_the_core_default() {
        let t = Tuning::default();
        assert_eq!(t.locate_config(FilterSpec::default()).unwrap(), LocateConfig::default());
        assert_eq!(t.models().unwrap(), (Calibrate::PerBeacon, PathLossModel::DEFAULT, false));
    }

    #[test]
    fn flags_reach_the_config() {
        use clap::Parser;
        #[derive(Parser)]
        struct Wrap {
            #[command(flatten)]
            t: Tuning,
        }
        let w = Wrap::try_parse_from(["x", "--motion", "book", "--estimate", "near-best", "--likelihood", "range", "--initial-pose", "1,2,3"])
            .unwrap();
        let c = w.t.locate_config(FilterSpec::default()).unwrap();
        assert_eq!(c.pf.motion, MotionChoice::Book(beaconloc::pf::motion::BOOK_ALPHA));
        assert_eq!(c.pf.estimate, EstimateKind::MeanNearBest { radius_m: beaconloc::pf::estimate::NEAR_BEST_RADIUS_M });
        assert_eq!(c.pf.likelihood, LikelihoodChoice::Range { sigma_m: RANGE_SIGMA_M, sigma_rel: 0.0 });
        assert_eq!(c.pf.initial_pose, Some((beaconloc::Pose2::new(1.0, 2.0, 3.0), 0.5, 0.3)));
        let e = Wrap::try_parse_from(["x", "--motion", "fast"]).err().unwrap();
        assert!(e.to_string().contains("thesis, book"), "{e}");
    }
}
