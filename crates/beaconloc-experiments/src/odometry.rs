//! Odometry that calibrates itself, measured: the kidnapped experiment's
//! `fused-radiomap` and `ble-pf-radiomap` on the kidnap-twins building's
//! self-surveyed radio map, driven with wheel odometry whose wheel radius
//! and track width are assumed wrong, the fused filter with its online
//! calibration ([`beaconloc::pf::odometry_gains`]) off and on, against the
//! same drives with perfect odometry.

use std::sync::Arc;

use beaconloc::pf::{OdometryCalibration, OdometryGains};
use beaconloc::radiomap::RssiMap;
use beaconloc::sim::OdometryErrors;

use crate::kidnap_trials::{normal_drive_with, Trial};
use crate::kidnapped::{fused_localizer, run_method, Ev, MethodKey, Prepared, Start};
use crate::recovery::errors_against;
use crate::Result;

/// The systematic errors the issue asks about: wheel radius 3 % and track
/// width 15 % too large.
pub const WHEEL_RADIUS_ERROR: f64 = 0.03;
/// See [`WHEEL_RADIUS_ERROR`].
pub const TRACK_ERROR: f64 = 0.15;
/// The gains are read once the robot has driven this far, m.
pub const READ_AFTER_M: f64 = 100.0;

/// Distance the truth drives, m, and the time it first reaches
/// [`READ_AFTER_M`].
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

fn mean_error(errors: &[(f64, f64)]) -> f64 {
    errors.iter().map(|e| e.1).sum::<f64>() / errors.len().max(1) as f64
}

/// The kidnapped experiment's `fused-radiomap` on `p` from the known
/// start, calibrating with `cal`: its mean error and the gains when the
/// truth reached `t_read` (else at the end).
fn run_fused(p: &Prepared, cal: Option<OdometryCalibration>, seed: u64, t_read: Option<f64>) -> Result<(f64, Option<OdometryGains>)> {
    let mut loc = fused_localizer(p, MethodKey::FusedMap, Start::Known, seed, cal)?;
    let mut poses = Vec::new();
    let mut gains_at = None;
    for &e in &p.events {
        match e {
            Ev::Rssi(r) => loc.push_rssi(r),
            Ev::Odom(o) => loc.push_odom(o),
            Ev::Scan(sc) => {
                if let Some(pose) = loc.push_scan(sc) {
                    poses.push(pose);
                }
                if gains_at.is_none() && t_read.is_some_and(|t| sc.t_s >= t) {
                    gains_at = loc.odometry_gains();
                }
            }
        }
    }
    Ok((mean_error(&errors_against(&p.trial().route, &poses)), gains_at.or(loc.odometry_gains())))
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
        let good = normal_drive_with(s, DRIVE_S, OdometryErrors::default())?;
        let biased = normal_drive_with(s, DRIVE_S, bad)?;
        let (good, biased) = (Prepared::new(&good, Some(map.clone()))?, Prepared::new(&biased, Some(map.clone()))?);
        let (driven_m, t_read) = driven(biased.trial());
        let ble = |p: &Prepared| -> Result<f64> { Ok(mean_error(&run_method(p, MethodKey::BlePfMap, Start::Known, s, None)?.errors)) };
        let f0 = run_fused(&good, None, s, None)?.0;
        let f1 = run_fused(&biased, None, s, None)?.0;
        let (f2, gains) = run_fused(&biased, Some(OdometryCalibration::default()), s, t_read)?;
        Ok(OdoRow { seed: s, driven_m, fused_m: [f0, f1, f2], ble_m: [ble(&good)?, ble(&biased)?], gains })
    })
}
