//! Odometry that calibrates itself, measured: the BLE particle filter on
//! the kidnap-twins building's self-surveyed radio map, driven with wheel
//! odometry whose wheel radius and track width are assumed wrong, with the
//! online calibration ([`beaconloc::pf::odometry_gains`]) off and on,
//! against the same drives with perfect odometry.

use std::sync::Arc;

use beaconloc::amcl::{FusedConfig, FusedLocalizer, LikelihoodField, LikelihoodFieldConfig};
use beaconloc::pf::{BookOdometry, OdometryCalibration, OdometryGains};
use beaconloc::pipeline::online::OnlineLocator;
use beaconloc::pipeline::{LocateConfig, Method};
use beaconloc::radiomap::RssiMap;
use beaconloc::sim::OdometryErrors;

use crate::kidnap_trials::{normal_drive_with, Trial};
use crate::kidnapped::{events, fitted_models, Ev};
use crate::recovery::errors_against;
use crate::Result;

/// The systematic errors the issue asks about: wheel radius 3 % and track
/// width 15 % too large.
pub const WHEEL_RADIUS_ERROR: f64 = 0.03;
/// See [`WHEEL_RADIUS_ERROR`].
pub const TRACK_ERROR: f64 = 0.15;
/// The gains are read once the robot has driven this far, m.
pub const READ_AFTER_M: f64 = 100.0;

/// One drive's outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdoRun {
    /// Mean position error over the drive, m.
    pub mean_error_m: f64,
    /// The filter's gains when the truth had driven [`READ_AFTER_M`]
    /// (`None`: not calibrating, or a shorter drive).
    pub gains_at: Option<OdometryGains>,
    /// The gains at the end of the drive.
    pub gains_end: Option<OdometryGains>,
    /// Metres driven.
    pub driven_m: f64,
}

/// A normal kidnap-twins drive of `seed` lasting at least `min_s`, with
/// odometry `errors`.
pub fn drive(seed: u64, min_s: f64, errors: OdometryErrors) -> Result<Trial> {
    normal_drive_with(seed, min_s, errors)
}

/// Which localizer a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Localizer {
    /// The BLE particle filter alone.
    Ble,
    /// Laser + BLE fused (AMCL with nav2's odometry noise).
    Fused,
}

/// Runs `which` on `trial` with `map`, the fused filter calibrating the
/// odometry with `cal` (`None`: off; the BLE filter never does), from
/// seed `seed`.
pub fn run_with(which: Localizer, trial: &Trial, map: &Arc<RssiMap>, cal: Option<OdometryCalibration>, seed: u64) -> Result<OdoRun> {
    match which {
        Localizer::Ble => run(trial, map, seed),
        Localizer::Fused => run_fused(trial, map, cal, seed),
    }
}

/// Distance driven by the truth at each truth sample's time, and the time
/// it first reaches [`READ_AFTER_M`].
fn driven(trial: &Trial) -> (f64, Option<f64>) {
    let s = &trial.scenario;
    let mut acc = 0.0;
    let mut t_read = None;
    for w in s.truth.windows(2) {
        acc += (w[1].x_m - w[0].x_m).hypot(w[1].y_m - w[0].y_m);
        if t_read.is_none() && acc >= READ_AFTER_M {
            t_read = Some(w[1].t_s);
        }
    }
    (acc, t_read)
}

/// Laser + BLE fused on `trial` (the kidnapped experiment's settings, the
/// known start), calibrating with `cal`.
pub fn run_fused(trial: &Trial, map: &Arc<RssiMap>, cal: Option<OdometryCalibration>, seed: u64) -> Result<OdoRun> {
    let s = &trial.scenario;
    let models = fitted_models(trial)?;
    let grid = Arc::new(trial.map.clone());
    let mut c = LocateConfig::default();
    c.pf.radio_map = Some(map.clone());
    c.pf.map = Some(grid.clone());
    c.pf.seed = seed;
    c.pf.core.n_particles = 1000;
    c.pf.initial_pose = Some((trial.cfg.route.start, 0.2, 0.1));
    let field = LikelihoodField::new(&grid, LikelihoodFieldConfig::default())?;
    let fc = FusedConfig { initial_pose: Some((trial.cfg.route.start, 0.2, 0.1)), seed, odometry_calibration: cal, ..FusedConfig::default() };
    let motion = BookOdometry::new(beaconloc::pf::motion::BOOK_ALPHA)?;
    let mut loc = FusedLocalizer::new(grid, field, motion, &s.beacons, &models, &c, fc)?;
    let (driven_m, t_read) = driven(trial);
    let mut poses = Vec::new();
    let mut gains_at = None;
    for e in events(s) {
        match e {
            Ev::Rssi(r) => loc.push_rssi(r),
            Ev::Odom(o) => loc.push_odom(o),
            Ev::Scan(sc) => {
                if let Some(p) = loc.push_scan(sc) {
                    poses.push(p);
                }
                if gains_at.is_none() && t_read.is_some_and(|t| sc.t_s >= t) {
                    gains_at = loc.odometry_gains();
                }
            }
        }
    }
    let errors = errors_against(&trial.route, &poses);
    let mean_error_m = errors.iter().map(|e| e.1).sum::<f64>() / errors.len().max(1) as f64;
    Ok(OdoRun { mean_error_m, gains_at, gains_end: loc.odometry_gains(), driven_m })
}

/// Runs the BLE particle filter (locate's defaults, 1000 particles, the
/// known start; it does not calibrate its odometry) on `trial` with `map`,
/// from filter seed `seed`.
pub fn run(trial: &Trial, map: &Arc<RssiMap>, seed: u64) -> Result<OdoRun> {
    let s = &trial.scenario;
    let models = fitted_models(trial)?;
    let mut c = LocateConfig::default();
    c.pf.radio_map = Some(map.clone());
    c.pf.map = Some(Arc::new(trial.map.clone()));
    c.pf.seed = seed;
    c.pf.core.n_particles = 1000;
    c.pf.initial_pose = Some((trial.cfg.route.start, 0.2, 0.1));
    let mut loc = OnlineLocator::new(&s.beacons, &models, &[], Method::ParticleFilter, &c, true)?;
    let (acc, _) = driven(trial);
    let mut poses = Vec::new();
    for e in events(s) {
        match e {
            Ev::Rssi(r) => loc.push_rssi(r, &mut poses),
            Ev::Odom(o) => loc.push_odom(o, &mut poses),
            Ev::Scan(_) => {}
        }
    }
    let errors = errors_against(&trial.route, &poses);
    let mean_error_m = errors.iter().map(|e| e.1).sum::<f64>() / errors.len().max(1) as f64;
    Ok(OdoRun { mean_error_m, gains_at: None, gains_end: None, driven_m: acc })
}

/// One drive of the odometry section: the fused filter with perfect
/// odometry, with the biased odometry, and with the biased odometry
/// calibrating itself; the BLE particle filter with perfect and biased
/// odometry (it leaves calibration off: see [`beaconloc::pf::odometry_gains`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdoRow {
    /// The drive's simulation seed.
    pub seed: u64,
    /// Metres driven.
    pub driven_m: f64,
    /// Fused mean errors, m: perfect, biased, biased and calibrating.
    pub fused_m: [f64; 3],
    /// BLE particle filter mean errors, m: perfect, biased.
    pub ble_m: [f64; 2],
    /// The calibrated fused filter's gains after [`READ_AFTER_M`] (or at
    /// the end of a shorter drive).
    pub gains: Option<OdometryGains>,
}

/// Seconds each drive lasts at least (about 100 m in kidnap-twins).
pub const DRIVE_S: f64 = 400.0;
/// Drive seeds are `seed + SEED_OFFSET + k`: never the seeds the
/// calibration's settings were chosen on (501-512).
pub const SEED_OFFSET: u64 = 600;

/// The section's numbers: `n` drives from `seed`, on the building's
/// self-surveyed radio map `map`.
pub fn compute(seed: u64, n: u64, map: &Arc<RssiMap>) -> Result<Vec<OdoRow>> {
    let bad = OdometryErrors::from_wheel_errors(WHEEL_RADIUS_ERROR, TRACK_ERROR)?;
    let seeds: Vec<u64> = (0..n).map(|k| seed + SEED_OFFSET + k).collect();
    crate::par_map(&seeds, |&s| {
        let good = drive(s, DRIVE_S, OdometryErrors::default())?;
        let biased = drive(s, DRIVE_S, bad)?;
        let cal = Some(OdometryCalibration::default());
        let f0 = run_fused(&good, map, None, s)?;
        let f1 = run_fused(&biased, map, None, s)?;
        let f2 = run_fused(&biased, map, cal, s)?;
        let b0 = run(&good, map, s)?;
        let b1 = run(&biased, map, s)?;
        Ok(OdoRow {
            seed: s,
            driven_m: f2.driven_m,
            fused_m: [f0.mean_error_m, f1.mean_error_m, f2.mean_error_m],
            ble_m: [b0.mean_error_m, b1.mean_error_m],
            gains: f2.gains_at.or(f2.gains_end),
        })
    })
}
