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
    /// The same calibrator's fed the true poses ([`truth_fed_gains`]).
    pub truth_fed: OdometryGains,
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
        let truth_fed = truth_fed_gains(&biased, OdometryCalibration::default(), t_read)?;
        Ok(OdoRow { seed: s, driven_m, fused_m: [f0, f1, f2], ble_m: [ble(&good)?, ble(&biased)?], gains, truth_fed })
    })
}

/// The odometry-error sweep's levels: (wheel radius error, track error),
/// from perfect to twice the case, and the case reversed.
pub const SWEEP_LEVELS: [(f64, f64); 5] = [(0.0, 0.0), (0.01, 0.05), (0.03, 0.15), (0.06, 0.30), (-0.03, -0.15)];

/// The `--quick` sweep: twice the case only (the quick odometry
/// section already runs perfect odometry and the case on the same
/// drive; without the perfect level the ratios are left blank).
pub const QUICK_SWEEP_LEVELS: [(f64, f64); 1] = [(0.06, 0.30)];

/// One level of the sweep, averaged over its drives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepRow {
    /// The wheel radius error put into the odometry.
    pub wheel_radius_error: f64,
    /// The track error put into the odometry.
    pub track_error: f64,
    /// Mean error over the drives, m: fused, fused calibrating, BLE PF.
    pub mean_m: [f64; 3],
    /// Mean absolute error of the calibrating filter's scales after
    /// [`READ_AFTER_M`]: radius, track (`None`: no gains on any drive).
    pub scale_error: Option<(f64, f64)>,
}

/// The sweep: every level of `levels` (e.g. [`SWEEP_LEVELS`]) on the `n`
/// drives of [`compute`] (the same seeds, so each level sees the same
/// routes and noise draws and differs only in the systematic error).
pub fn sweep(seed: u64, n: u64, map: &Arc<RssiMap>, levels: &[(f64, f64)]) -> Result<Vec<SweepRow>> {
    let jobs: Vec<(usize, u64)> = (0..levels.len()).flat_map(|l| (0..n).map(move |k| (l, seed + SEED_OFFSET + k))).collect();
    let runs = crate::par_map(&jobs, |&(l, s)| {
        let (wr, tr) = levels[l];
        let trial = normal_drive_with(s, DRIVE_S, OdometryErrors::from_wheel_errors(wr, tr)?)?;
        let p = Prepared::new(&trial, Some(map.clone()))?;
        let (_, t_read) = driven(p.trial());
        let f0 = run_fused(&p, None, s, None)?.0;
        let (f1, gains) = run_fused(&p, Some(OdometryCalibration::default()), s, t_read)?;
        let b = mean_error(&run_method(&p, MethodKey::BlePfMap, Start::Known, s, None)?.errors);
        Ok((l, [f0, f1, b], gains.map(|g| ((g.wheel_radius_error() - wr).abs(), (g.track_error() - tr).abs()))))
    })?;
    Ok(levels
        .iter()
        .enumerate()
        .map(|(l, &(wr, tr))| {
            let mine: Vec<_> = runs.iter().filter(|r| r.0 == l).collect();
            let k = mine.len().max(1) as f64;
            let mean_m = [0, 1, 2].map(|i| mine.iter().map(|r| r.1[i]).sum::<f64>() / k);
            let g: Vec<(f64, f64)> = mine.iter().filter_map(|r| r.2).collect();
            let scale_error = (!g.is_empty()).then(|| (g.iter().map(|x| x.0).sum::<f64>() / g.len() as f64, g.iter().map(|x| x.1).sum::<f64>() / g.len() as f64));
            SweepRow { wheel_radius_error: wr, track_error: tr, mean_m, scale_error }
        })
        .collect())
}

/// The sweep's section of report.md, and its CSV `odometry_sweep.csv` in
/// `dir`; `n` is the drives per level.
pub fn write_sweep(rows: &[SweepRow], n: u64, seed: u64, md: &mut String, dir: &std::path::Path) -> Result<std::path::PathBuf> {
    use crate::report::{md_table, num, Csv};
    use std::fmt::Write as _;
    let _ = writeln!(
        md,
        "\n## Odometry-error sweep\n\nThe same {n} kidnap-twins drive(s) per level (seeds {}..{}), the self-surveyed radio map, the known start, with the wheel radius and track width assumed wrong by the amounts in the first two columns. Mean error in m, and the ratio to the perfect-odometry row; scale errors are the calibrating filter's after {READ_AFTER_M} m, mean absolute.\n",
        seed + SEED_OFFSET,
        seed + SEED_OFFSET + n.max(1) - 1
    );
    let base = rows.iter().find(|r| r.wheel_radius_error == 0.0 && r.track_error == 0.0).map(|r| r.mean_m);
    let pct = |v: f64| format!("{:+.0} %", 100.0 * v);
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let mut v = vec![pct(r.wheel_radius_error), pct(r.track_error)];
            for i in 0..3 {
                let ratio = base.filter(|b| b[i] > 0.0).map_or(String::new(), |b| format!(" ({:.2})", r.mean_m[i] / b[i]));
                v.push(format!("{:.3}{ratio}", r.mean_m[i]));
            }
            v.push(r.scale_error.map_or("-".into(), |(a, b)| format!("{:.1} % / {:.1} %", 100.0 * a, 100.0 * b)));
            v
        })
        .collect();
    md.push_str(&md_table(&["wheel radius", "track", "fused", "fused, calibrating", "BLE PF", "scale errors found (radius / track)"], &table));
    let mut csv = Csv::new(&["wheel_radius_error", "track_error", "fused_m", "fused_calibrating_m", "ble_pf_m", "radius_scale_abs_error", "track_scale_abs_error"]);
    for r in rows {
        let mut row = vec![num(r.wheel_radius_error), num(r.track_error)];
        row.extend(r.mean_m.iter().map(|x| num(*x)));
        row.push(r.scale_error.map_or(String::new(), |x| num(x.0)));
        row.push(r.scale_error.map_or(String::new(), |x| num(x.1)));
        csv.row(row);
    }
    csv.write(&dir.join("odometry_sweep.csv"))
}

/// The same calibrator fed the true poses at the filter's scan times
/// (position and heading std 0) instead of the filter's: its gains when
/// the truth reached `t_read` (else at the end). What is left is the
/// random odometry noise's share, a floor no localizer's poses can beat.
/// With the thesis's noise (variance `a3` m^2 per m driven and `a2` rad^2
/// per m, each of `rot1` and `rot2`, [`beaconloc::pf::motion::THESIS_ALPHA`])
/// the translation scale of 100 m carries an error of about
/// `sqrt(a3 / 100 m)` = 1 % (one std) however it is estimated, and the
/// heading a random walk of `sqrt(2 a2 100 m)` = 1 rad against the few
/// tens of radians the drive turns.
pub fn truth_fed_gains(p: &Prepared, cal: OdometryCalibration, t_read: Option<f64>) -> Result<OdometryGains> {
    let mut c = beaconloc::pf::OdometryCalibrator::new(cal)?;
    let mut odom = None;
    for &ev in &p.events {
        match ev {
            Ev::Odom(o) => odom = Some(o.pose_in_odom),
            Ev::Scan(sc) => {
                if t_read.is_some_and(|t| sc.t_s >= t) {
                    return Ok(c.gains());
                }
                if let Some(o) = odom {
                    c.observe(sc.t_s, p.trial().route.pose_at(sc.t_s), 0.0, 0.0, o);
                }
            }
            Ev::Rssi(_) => {}
        }
    }
    Ok(c.gains())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kidnap_trials::normal_drive_odometry;
    use beaconloc::sim::OdometryConfig;

    #[test]
    fn fed_the_truth_without_random_noise_the_calibrator_finds_the_scales() {
        // The floor of `truth_fed_gains` is the random odometry noise: with
        // none, the calibrator fed true poses finds the systematic errors.
        let errors = OdometryErrors::from_wheel_errors(WHEEL_RADIUS_ERROR, TRACK_ERROR).unwrap();
        let t = normal_drive_odometry(3, 150.0, OdometryConfig { alpha: [0.0; 4], errors }).unwrap();
        let p = Prepared::new(&t, None).unwrap();
        let g = truth_fed_gains(&p, OdometryCalibration::default(), None).unwrap();
        assert!((g.wheel_radius_error() - WHEEL_RADIUS_ERROR).abs() < 2e-3, "{}", g.summary());
        assert!((g.track_error() - TRACK_ERROR).abs() < 5e-3, "{}", g.summary());
        assert!(g.fixes > 20, "{}", g.summary());
    }
}
