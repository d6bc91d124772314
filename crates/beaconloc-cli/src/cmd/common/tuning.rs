//! Command-line arguments (clap derive) and their conversion into the core's
//! validated configurations.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};

use beaconloc::filter::FilterSpec;
use beaconloc::fingerprint::KnnConfig;
use beaconloc::locate::{Calibrate, LikelihoodChoice, LocateConfig, Method, MotionChoice, PfSettings};
use beaconloc::pf::{EstimateKind, PfConfig, ResamplerKind, UpdateGate};
use beaconloc::trilat::{Solver, TrilatConfig};
use beaconloc::PathLossModel;

/// A mistake in the command line (exit code 2), as opposed to bad data.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Indoor robot localization from BLE beacon RSSI.
#[derive(Debug, Parser)]
#[command(name = "beaconloc", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the main job on the embedded default scenario (the thesis's lab:
    /// beacons A, B, C, the robot parked at 11 points) and print the method
    /// comparison. Needs no files.
    Demo(DemoArgs),
    /// Estimate poses from a scenario folder and write poses.csv.
    Locate(Box<LocateArgs>),
    /// Score poses.csv against the scenario's truth.csv.
    Evaluate(EvaluateArgs),
    /// Fit path-loss models to calibration.csv (or, with --from-truth, to
    /// readings at known poses) and write an updated beacons.csv.
    Calibrate(CalibrateArgs),
    /// Write a simulated scenario folder from a preset or a configuration file.
    Simulate(crate::cmd_simulate::SimulateArgs),
    /// Import a public recording (uji-ble-2018, danis-tetam) into scenario folders.
    Import(crate::cmd_import::ImportArgs),
    /// Accuracy tables on imported public recordings (the README's "Results
    /// on public recordings").
    BenchDataset(Box<crate::cmd_bench::BenchArgs>),
    /// Run a thesis chapter-5 experiment on simulated data and write its
    /// report folder (plots, CSVs, report.md).
    Experiment(crate::cmd_experiment::ExperimentArgs),
    /// Replay a scenario through the streaming localizer and serve the map,
    /// beacons, particles, pose and ranges live to Foxglove over its
    /// WebSocket protocol (connect Foxglove to ws://127.0.0.1:8765).
    View(Box<crate::cmd_view::ViewArgs>),
    /// Turn a bag (MCAP, rosbag2, ROS 1) into a scenario folder, or a scenario folder into an MCAP bag.
    Convert(crate::cmd_convert::ConvertArgs),
    /// Run the ROS 2 node over DDS (needs the `ros` feature): live on
    /// `location_tag` and `odom`, or replaying a scenario or bag.
    #[cfg(feature = "ros")]
    Ros(Box<crate::cmd_ros::RosArgs>),
    /// Show the BLE beacons in range as a live table (BlueZ).
    Scan(crate::cmd_scan::ScanArgs),
    /// Append live BLE advertisements to a scenario folder (BlueZ).
    Record(crate::cmd_record::RecordArgs),
    /// Localize live from BLE (--live) or replay a scenario (--replay)
    /// through the same streaming pipeline; poses as JSON lines and poses.csv.
    Run(Box<crate::cmd_run::RunArgs>),
    /// Watch a laser localizer's poses (amcl_pose) against the BLE fixes and
    /// write the /initialpose re-initializations a disagreement calls for.
    Supervise(Box<crate::cmd_supervise::SuperviseArgs>),
    /// Laser Monte Carlo localization (nav2_amcl) over a scenario's
    /// scans.csv, odometry and map, optionally fused with BLE (--ble).
    Mcl(Box<crate::cmd_mcl::MclArgs>),
}

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Seed of the simulation and of the particle filter.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also write the scenario, poses.csv and the evaluation to this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the evaluation as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// Scenario folder with truth.csv.
    pub scenario: PathBuf,
    /// poses.csv to score.
    pub poses: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Ignore estimates before this time, s (e.g. the filter's start-up).
    #[arg(long, allow_hyphen_values = true)]
    pub t_min: Option<f64>,
    /// Score only estimates inside scenario.yaml's `static_intervals`
    /// (the robot parked at a measurement point, as in thesis 5.5).
    #[arg(long)]
    pub static_only: bool,
}

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Scenario folder with beacons.csv and calibration.csv (with
    /// --from-truth: rssi.csv and truth.csv, or an imported survey).
    pub scenario: PathBuf,
    /// Fit used for the written models: ls (least squares with outlier
    /// rejection), two-point (thesis eq. 2.8).
    #[arg(long, default_value = "ls")]
    pub fit: String,
    /// Outlier rejection threshold, in robust standard deviations.
    #[arg(long, default_value_t = 3.0)]
    pub outlier_k: f64,
    /// Where to write the updated beacons.csv (default: SCENARIO/beacons.calibrated.csv).
    #[arg(long, conflicts_with = "in_place")]
    pub out: Option<PathBuf>,
    /// Overwrite SCENARIO/beacons.csv.
    #[arg(long)]
    pub in_place: bool,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub truth: crate::cmd_truth::FromTruthArgs,
}

#[derive(Debug, Args)]
pub struct LocateArgs {
    /// Scenario folder, or a bag (MCAP file, rosbag2 folder, ROS 1 .bag).
    pub scenario: PathBuf,
    /// Methods, comma separated: trilat (= trilat-gn), trilat-linear,
    /// trilat-gn, trilat-lm, trilat-lbfgs, knn (= knn3), knnK, wknn, wknnK,
    /// pf, or all.
    #[arg(long, default_value = "all")]
    pub method: String,
    /// RSSI filters, comma separated: recent, ma (= moving-average:5), maN,
    /// moving-average:N, ab (= alpha-beta:0.35:0.02), alpha-beta:A:B,
    /// kalman, kalman:Q:R.
    #[arg(long, default_value = "ab")]
    pub filter: String,
    /// Output poses.csv (default: SCENARIO/poses.csv, or BAG.poses.csv beside a bag).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Occupancy grid (ROS map_server YAML, e.g. SCENARIO/map.yaml): particles
    /// of the particle filter cannot cross or enter non-free cells.
    #[arg(long, value_name = "MAP.yaml")]
    pub map: Option<PathBuf>,
    /// Use the walls listed in SCENARIO/scenario.yaml (`walls`: rows
    /// `[x1, y1, x2, y2, attenuation_db]`, written by `simulate`) in the
    /// particle filter's RSSI likelihood: a beacon behind a wall is expected
    /// weaker by the wall's attenuation.
    #[arg(long)]
    pub walls: bool,
    #[command(flatten)]
    pub tuning: Tuning,
    /// SCENARIO may also be a bag (MCAP file, rosbag2 folder, ROS 1 .bag).
    #[command(flatten)]
    pub bag: crate::cmd_convert::BagArgs,
}

/// The knobs shared by `locate` and `demo`.
#[derive(Debug, Args, Clone)]
pub struct Tuning {
    /// Models for beacons without one in beacons.csv: per-beacon (fit
    /// calibration.csv), pooled, or none (use --rssi-at-1m / --exponent).
    #[arg(long, default_value = "per-beacon")]
    pub calibrate: String,
    /// Default RSSI at 1 m, dBm.
    #[arg(long, default_value_t = -59.0, allow_hyphen_values = true)]
    pub rssi_at_1m: f64,
    /// Default path-loss exponent.
    #[arg(long, default_value_t = 2.0)]
    pub exponent: f64,
    /// Use the thesis's model `d = 10^((-rssi - a)/b)` for every beacon,
    /// given as A,B (its hand-tuned choice: 50,50). Overrides the others.
    #[arg(long, value_name = "A,B")]
    pub thesis_model: Option<String>,
    /// Shadowing std, dB: range uncertainty and the RSSI likelihood.
    #[arg(long, default_value_t = 4.0)]
    pub sigma_db: f64,
    /// A beacon not heard for this long is dropped, s.
    #[arg(long, default_value_t = 2.0)]
    pub max_age: f64,
    /// Time between trilateration / fingerprint fixes, s.
    #[arg(long, default_value_t = 1.0)]
    pub period: f64,
    /// Receiver height above the floor, m (beacon z in beacons.csv makes ranges 3-D).
    #[arg(long)]
    pub receiver_z: Option<f64>,
    /// RSSI of beacons not heard, for fingerprinting, dBm.
    #[arg(long, default_value_t = -100.0, allow_hyphen_values = true)]
    pub missing_rssi: f64,
    /// Fingerprinting: only search reference points this close to the previous fix, m.
    #[arg(long)]
    pub search_radius: Option<f64>,
    /// Particles.
    #[arg(long, default_value_t = 2000)]
    pub particles: usize,
    /// Receiver sensitivity, dBm: the particle filter's RSSI likelihood is
    /// conditioned on a packet being heard at all (removes the bias of far
    /// beacons heard only on their strong packets). Default: not conditioned.
    #[arg(long, value_name = "DBM", allow_hyphen_values = true)]
    pub detection_floor: Option<f64>,
    /// Resampler: systematic, stratified, multinomial, residual.
    #[arg(long, default_value = "systematic")]
    pub resampler: String,
    /// Resample when the effective sample size falls below this fraction.
    #[arg(long, default_value_t = 0.5)]
    pub neff: f64,
    /// Particle filter likelihood: rssi (log-normal, in dB) or range (thesis 3.26).
    #[arg(long, default_value = "rssi")]
    pub likelihood: String,
    /// Range likelihood std, m (with --likelihood range).
    #[arg(long, default_value_t = 1.0)]
    pub sigma_range: f64,
    /// Weight of the outlier term of the RSSI likelihood.
    #[arg(long, default_value_t = 0.05)]
    pub outlier_weight: f64,
    /// Odometry motion model: thesis (eq. 3.18-3.21) or book (Prob. Robotics, nav2_amcl).
    #[arg(long, default_value = "thesis")]
    pub motion: String,
    /// Motion noise alpha1..alpha4, comma separated (default: thesis
    /// 0.01,0.005,0.01,0.005; book 0.2,0.2,0.2,0.2).
    #[arg(long, value_name = "A1,A2,A3,A4")]
    pub alpha: Option<String>,
    /// Random walk without odometry, m per sqrt(s).
    #[arg(long, default_value_t = 0.3)]
    pub walk_sigma: f64,
    /// Update when odometry moved this far, m.
    #[arg(long, default_value_t = 0.2)]
    pub update_min_d: f64,
    /// Update when odometry turned this much, rad.
    #[arg(long, default_value_t = 0.5)]
    pub update_min_a: f64,
    /// Update at least this often even when parked, s.
    #[arg(long, default_value_t = 1.0)]
    pub update_max_interval: f64,
    /// Augmented MCL slow average rate (nav2_amcl recovery_alpha_slow; 0 disables).
    #[arg(long, default_value_t = 0.001)]
    pub alpha_slow: f64,
    /// Augmented MCL fast average rate (nav2_amcl recovery_alpha_fast; 0 disables).
    #[arg(long, default_value_t = 0.1)]
    pub alpha_fast: f64,
    /// Pose estimate: mean, best, or near-best (mean within 1 m of the best).
    #[arg(long, default_value = "mean")]
    pub estimate: String,
    /// Start the particle filter around this pose in the map frame instead of
    /// uniformly over the area: `X,Y,THETA` or `X,Y,THETA,SIGMA_XY,SIGMA_THETA` (m, rad;
    /// default sigmas 0.5 m and 0.3 rad).
    #[arg(long, value_name = "X,Y,THETA", allow_hyphen_values = true)]
    pub initial_pose: Option<String>,
    /// Particle filter seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

fn usage(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(UsageError(msg.into()))
}

fn list_f64<const N: usize>(flag: &str, s: &str) -> Result<[f64; N]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| usage(format!("--{flag} `{s}`: {e}")))?;
    v.try_into().map_err(|_| usage(format!("--{flag} `{s}`: expected {N} comma-separated numbers")))
}

/// Methods from `--method`.
pub fn methods(s: &str) -> Result<Vec<Method>> {
    if s.trim() == "all" {
        return Ok(Method::all());
    }
    s.split(',').filter(|p| !p.trim().is_empty()).map(|p| p.parse::<Method>().map_err(|e| usage(e.to_string()))).collect()
}

/// Filters from `--filter`.
pub fn filters(s: &str) -> Result<Vec<FilterSpec>> {
    s.split(',').filter(|p| !p.trim().is_empty()).map(|p| p.parse::<FilterSpec>().map_err(|e| usage(e.to_string()))).collect()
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
        let c = match self.calibrate.as_str() {
            "per-beacon" => Calibrate::PerBeacon,
            "pooled" => Calibrate::Pooled,
            "none" => Calibrate::None,
            other => return Err(usage(format!("--calibrate `{other}` (valid: per-beacon, pooled, none)"))),
        };
        let m = PathLossModel::new(self.rssi_at_1m, self.exponent).map_err(|e| usage(format!("default model: {e}")))?;
        Ok((c, m, false))
    }

    /// One validated pipeline configuration per filter in `filters` (the
    /// `--filter` list).
    pub fn locate_configs(&self, filters: &str) -> Result<Vec<LocateConfig>> {
        self::filters(filters)?.into_iter().map(|f| self.locate_config(f)).collect()
    }

    /// The validated pipeline configuration for `filter`.
    pub fn locate_config(&self, filter: FilterSpec) -> Result<LocateConfig> {
        let resampler: ResamplerKind = self.resampler.parse().map_err(|e: beaconloc::Error| usage(e.to_string()))?;
        let motion = match self.motion.as_str() {
            "thesis" => MotionChoice::Thesis(match &self.alpha {
                Some(a) => list_f64::<4>("alpha", a)?,
                None => [0.01, 0.005, 0.01, 0.005],
            }),
            "book" => MotionChoice::Book(match &self.alpha {
                Some(a) => list_f64::<4>("alpha", a)?,
                None => [0.2, 0.2, 0.2, 0.2],
            }),
            other => return Err(usage(format!("--motion `{other}` (valid: thesis, book)"))),
        };
        let likelihood = match self.likelihood.as_str() {
            "rssi" => LikelihoodChoice::Rssi { sigma_db: self.sigma_db, outlier_weight: self.outlier_weight },
            "range" => LikelihoodChoice::Range { sigma_m: self.sigma_range, sigma_rel: 0.0 },
            other => return Err(usage(format!("--likelihood `{other}` (valid: rssi, range)"))),
        };
        let estimate = match self.estimate.as_str() {
            "mean" => EstimateKind::WeightedMean,
            "best" => EstimateKind::Best,
            "near-best" => EstimateKind::MeanNearBest { radius_m: 1.0 },
            other => return Err(usage(format!("--estimate `{other}` (valid: mean, best, near-best)"))),
        };
        let core = PfConfig {
            n_particles: self.particles,
            resampler,
            resample_neff_frac: self.neff,
            alpha_slow: self.alpha_slow,
            alpha_fast: self.alpha_fast,
            jitter_xy_m: 0.02,
            jitter_theta_rad: 0.01,
        };
        let cfg = LocateConfig {
            filter,
            max_age_s: self.max_age,
            period_s: self.period,
            sigma_db: self.sigma_db,
            receiver_z_m: self.receiver_z,
            trilat: TrilatConfig::new(Solver::GaussNewton),
            knn: KnnConfig {
                k: 3,
                weighted: false,
                missing_dbm: self.missing_rssi,
                search_radius_m: self.search_radius,
                min_beacons: 1,
            },
            pf: PfSettings {
                core,
                motion,
                random_walk_sigma_m: self.walk_sigma,
                likelihood,
                gate: UpdateGate {
                    min_trans_m: self.update_min_d,
                    min_rot_rad: self.update_min_a,
                    max_interval_s: self.update_max_interval,
                },
                margin_m: 1.0,
                estimate,
                initial_pose: match &self.initial_pose {
                    None => None,
                    Some(p) => {
                        let v: Vec<&str> = p.split(',').collect();
                        let (pose, sxy, sth) = match v.len() {
                            3 => (list_f64::<3>("initial-pose", p)?, 0.5, 0.3),
                            5 => {
                                let a = list_f64::<5>("initial-pose", p)?;
                                ([a[0], a[1], a[2]], a[3], a[4])
                            }
                            _ => return Err(usage(format!("--initial-pose `{p}`: expected X,Y,THETA or X,Y,THETA,SIGMA_XY,SIGMA_THETA"))),
                        };
                        Some((beaconloc::Pose2::new(pose[0], pose[1], pose[2]), sxy, sth))
                    }
                },
                seed: self.seed,
                map: None,
                walls: None,
                detection_floor_dbm: self.detection_floor,
            },
        };
        cfg.validate().map_err(|e| usage(e.to_string())).context("invalid settings")?;
        Ok(cfg)
    }
}
