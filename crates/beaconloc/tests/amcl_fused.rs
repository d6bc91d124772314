//! The whole point (thesis 5.6): twin rooms, BLE beacons in each, the robot
//! is kidnapped from room 1 to room 2 with odometry running on. Fused
//! laser + BLE recovers; laser-only AMCL without augmentation does not.
//! Plus the streaming API's handling of bad input and the disagreement gate.

mod amcl_fixtures;

use std::f64::consts::PI;
use std::sync::Arc;

use amcl_fixtures::*;
use beaconloc::amcl::{AmclConfig, FusedConfig, FusedLocalizer, FusionMode, LikelihoodField, LikelihoodFieldConfig};
use beaconloc::world::laser::{LaserScan, LaserSpec};
use beaconloc::pipeline::LocateConfig;
use beaconloc::pf::BookOdometry;
use beaconloc::{seeded_rng, Beacon, OdomSample, PathLossModel, Point2, Pose2, RssiSample};
use rand_distr::{Distribution, Normal};

const KIDNAP_S: f64 = 20.0;
const END_S: f64 = 60.0;
const R: f64 = 0.8;
const W: f64 = 0.375;

/// Three beacons per room at the same places in both rooms.
fn beacons() -> Vec<Beacon> {
    let mut v = Vec::new();
    for (k, name) in [(0.0, ["A", "B", "C"]), (ROOM_SHIFT_M, ["D", "E", "F"])] {
        v.push(Beacon::new(name[0], 0.3 + k, 0.3));
        v.push(Beacon::new(name[1], 3.7 + k, 2.0));
        v.push(Beacon::new(name[2], 1.8 + k, 3.7));
    }
    v
}

/// The odometry-driving path (a circle in room 1) and the truth: the same
/// circle until the kidnapping, then the twin room's circle half a turn on.
fn base(t: f64) -> Pose2 {
    on_circle(Point2::new(2.0, 2.0), R, 0.0, W, t)
}
fn truth(t: f64) -> Pose2 {
    if t < KIDNAP_S {
        base(t)
    } else {
        on_circle(Point2::new(2.0 + ROOM_SHIFT_M, 2.0), R, PI, W, t)
    }
}

/// Runs one localizer over the kidnapping; returns (t, position error) per
/// update and the reinits counted before the kidnapping.
fn run(mode: FusionMode, amcl: AmclConfig, seed: u64) -> (Vec<(f64, f64)>, u64, FusedLocalizerT) {
    let g = Arc::new(twin_rooms());
    let field = LikelihoodField::new(&g, LikelihoodFieldConfig::default()).unwrap();
    let motion = BookOdometry::new(beaconloc::pf::motion::BOOK_ALPHA).unwrap();
    let bs = beacons();
    let model = PathLossModel::new(-59.0, 2.0).unwrap();
    let models = vec![model; bs.len()];
    let cfg = FusedConfig { mode, amcl, initial_pose: Some((truth(0.0), 0.2, 0.1)), seed, ..FusedConfig::default() };
    let mut loc = FusedLocalizer::new(g.clone(), field, motion, &bs, &models, &LocateConfig::default(), cfg).unwrap();
    let mut rng = seeded_rng(500 + seed);
    let shadow = Normal::new(0.0, 3.0).unwrap();
    let spec = LaserSpec::urg_04lx();
    let mut odom = Pose2::default();
    let mut errs = Vec::new();
    let mut reinits_before = 0;
    let steps = (END_S / 0.1).round() as usize;
    for k in 1..=steps {
        let t = k as f64 * 0.1;
        let x = truth(t);
        // Each beacon advertises at 10 Hz and is heard every time.
        for (b, beacon) in bs.iter().enumerate() {
            let d = beacon.position.distance(&x.position());
            loc.push_rssi(RssiSample { t_s: t, beacon: b, rssi_dbm: model.rssi_at(d) + shadow.sample(&mut rng) });
        }
        odom = integrate_odom(odom, base(t - 0.1), base(t), 0.02, &mut rng);
        loc.push_odom(OdomSample { t_s: t, pose_in_odom: odom });
        if k.is_multiple_of(2) {
            if let Some(e) = loc.push_scan(&scan(&g, spec, x, t, 0.02, &mut rng)) {
                errs.push((t, Point2::new(e.x_m, e.y_m).distance(&x.position())));
            }
        }
        if t < KIDNAP_S {
            reinits_before = loc.stats().reinits;
        }
    }
    (errs, reinits_before, loc)
}

type FusedLocalizerT = FusedLocalizer<LikelihoodField, BookOdometry>;

/// The first time after which every error stays below `tol`.
fn settled_at(errs: &[(f64, f64)], after: f64, tol: f64) -> Option<f64> {
    let late: Vec<_> = errs.iter().filter(|(t, _)| *t >= after).collect();
    let last_bad = late.iter().rposition(|(_, e)| *e >= tol);
    match last_bad {
        None => late.first().map(|(t, _)| *t),
        Some(i) => late.get(i + 1).map(|(t, _)| *t),
    }
}

#[test]
fn fused_recovers_from_the_kidnapping_laser_only_does_not() {
    for seed in [1, 2, 3] {
        let fused_cfg = FusedConfig::default().amcl;
        let (errs, reinits_before, loc) = run(FusionMode::Fused, fused_cfg, seed);
        let tracked = errs.iter().filter(|(t, _)| (5.0..KIDNAP_S).contains(t)).all(|(_, e)| *e < 0.3);
        assert!(tracked, "seed {seed}: lost before the kidnapping: {errs:?}");
        assert_eq!(reinits_before, 0, "seed {seed}: false re-initialization before the kidnapping");
        let back = settled_at(&errs, KIDNAP_S, 0.5).unwrap_or(f64::INFINITY);
        eprintln!("seed {seed}: fused settled {:.1} s after the kidnapping; {:?}", back - KIDNAP_S, loc.stats());
        assert!(back - KIDNAP_S <= 25.0, "seed {seed}: fused did not recover: {errs:?} {:?}", loc.stats());
        let s = loc.stats();
        assert!(s.reinits + s.collapse_injections >= 1, "{s:?}");

        let plain = AmclConfig { alpha_slow: 0.0, alpha_fast: 0.0, ..AmclConfig::default() };
        let (errs, _, loc) = run(FusionMode::LaserOnly, plain, seed);
        let late: Vec<f64> = errs.iter().filter(|(t, _)| *t >= 40.0).map(|(_, e)| *e).collect();
        assert!(!late.is_empty() && late.iter().all(|&e| e > 2.0), "seed {seed}: laser-only recovered? {late:?}");
        assert_eq!(loc.stats().injected_particles, 0);
    }
}

#[test]
fn bad_input_is_a_counted_skip() {
    let g = Arc::new(twin_rooms());
    let field = LikelihoodField::new(&g, LikelihoodFieldConfig::default()).unwrap();
    let motion = BookOdometry::new(beaconloc::pf::motion::BOOK_ALPHA).unwrap();
    let bs = beacons();
    let models = vec![PathLossModel::new(-59.0, 2.0).unwrap(); bs.len()];
    let cfg = FusedConfig { initial_pose: Some((Pose2::new(2.0, 2.0, 0.0), 0.2, 0.1)), ..FusedConfig::default() };
    let mut loc = FusedLocalizer::new(g.clone(), field, motion, &bs, &models, &LocateConfig::default(), cfg).unwrap();
    let spec = LaserSpec::urg_04lx();
    let mut rng = seeded_rng(9);
    let good = scan(&g, spec, Pose2::new(2.0, 2.0, 0.0), 1.0, 0.02, &mut rng);
    assert!(loc.push_scan(&good).is_some());
    let mut nan_time = good.clone();
    nan_time.t_s = f64::NAN;
    assert!(loc.push_scan(&nan_time).is_none());
    let mut back = good.clone();
    back.t_s = 0.5;
    assert!(loc.push_scan(&back).is_none());
    let mut short = good.clone();
    short.t_s = 2.0;
    short.ranges_m.truncate(10);
    assert!(loc.push_scan(&short).is_none());
    let mut bad_spec = good.clone();
    bad_spec.t_s = 2.0;
    bad_spec.spec.angle_increment_rad = f64::NAN;
    assert!(loc.push_scan(&bad_spec).is_none());
    assert_eq!(loc.stats().skipped_scans, 4);
    loc.push_odom(OdomSample { t_s: 2.0, pose_in_odom: Pose2::new(f64::NAN, 0.0, 0.0) });
    loc.push_odom(OdomSample { t_s: 2.0, pose_in_odom: Pose2::new(0.5, 0.0, 0.0) });
    loc.push_odom(OdomSample { t_s: 1.5, pose_in_odom: Pose2::new(0.6, 0.0, 0.0) });
    assert_eq!(loc.stats().dropped_odometry, 2);
    loc.push_rssi(RssiSample { t_s: f64::NAN, beacon: 0, rssi_dbm: -60.0 });
    loc.push_rssi(RssiSample { t_s: 2.0, beacon: 99, rssi_dbm: -60.0 });
    assert_eq!(loc.ble_stats().unwrap().dropped_samples, 2);
    // NaN ranges: used, beam by beam skipped, counted; the pose stays finite.
    let mut nan_ranges = scan(&g, spec, Pose2::new(2.5, 2.0, 0.0), 2.0, 0.02, &mut rng);
    for r in nan_ranges.ranges_m.iter_mut().step_by(3) {
        *r = f64::NAN;
    }
    let e = loc.push_scan(&nan_ranges).expect("moved 0.5 m: an update");
    assert!(e.x_m.is_finite() && e.y_m.is_finite());
    assert_eq!(loc.stats().nan_ranges, 228);
    // All NaN: nothing to weigh with, still no NaN pose.
    let all_nan = LaserScan { t_s: 3.0, spec, ranges_m: vec![f64::NAN; spec.n_beams] };
    loc.push_odom(OdomSample { t_s: 3.0, pose_in_odom: Pose2::new(1.0, 0.0, 0.0) });
    let e = loc.push_scan(&all_nan).expect("an update");
    assert!(e.x_m.is_finite() && e.theta_rad.is_some_and(f64::is_finite));
    assert_eq!(loc.stats().weight_resets, 0);
    // Laser-only ignores RSSI, counted.
    let field = LikelihoodField::new(&g, LikelihoodFieldConfig::default()).unwrap();
    let lo = FusedConfig { mode: FusionMode::LaserOnly, ..FusedConfig::default() };
    let mut l = FusedLocalizer::new(g, field, BookOdometry::new(beaconloc::pf::motion::BOOK_ALPHA).unwrap(), &[], &[], &LocateConfig::default(), lo).unwrap();
    l.push_rssi(RssiSample { t_s: 0.0, beacon: 0, rssi_dbm: -60.0 });
    assert_eq!(l.stats().ignored_rssi, 1);
    assert_eq!(l.name(), "amcl");
    assert!(l.ble_fix().is_none());
}

#[test]
fn invalid_fused_configs_are_errors() {
    let g = Arc::new(twin_rooms());
    let bs = beacons();
    let models = vec![PathLossModel::new(-59.0, 2.0).unwrap(); bs.len()];
    let mk = |cfg: FusedConfig, bs: &[Beacon], models: &[PathLossModel]| {
        let field = LikelihoodField::new(&g, LikelihoodFieldConfig::default()).unwrap();
        FusedLocalizer::new(g.clone(), field, BookOdometry::new(beaconloc::pf::motion::BOOK_ALPHA).unwrap(), bs, models, &LocateConfig::default(), cfg).is_err()
    };
    for cfg in [
        FusedConfig { gate_threshold: 0.0, ..FusedConfig::default() },
        FusedConfig { gate_hold_s: -1.0, ..FusedConfig::default() },
        FusedConfig { reinit_fraction: 1.5, ..FusedConfig::default() },
        FusedConfig { inject_jitter_xy_m: f64::NAN, ..FusedConfig::default() },
        FusedConfig { initial_pose: Some((Pose2::new(f64::NAN, 0.0, 0.0), 0.1, 0.1)), ..FusedConfig::default() },
        FusedConfig { amcl: AmclConfig { min_particles: 0, ..AmclConfig::default() }, ..FusedConfig::default() },
    ] {
        assert!(mk(cfg, &bs, &models), "{cfg:?}");
    }
    // Fused needs beacons and one model each.
    assert!(mk(FusedConfig::default(), &[], &[]));
    assert!(mk(FusedConfig::default(), &bs, &models[..2]));
}

/// Laser-only AMCL with augmented MCL (uniform recovery over free space,
/// nav2's with recovery on) keeps injecting after the kidnapping, but
/// uniform guesses rarely hit the right pose, and the twin rooms look
/// alike: 40 s later it is mostly still lost or in the wrong room (when
/// written: right in 1 of 6 seeds, the twin room in 1, lost in 4), while
/// the fused localizer is right in all 6.
#[test]
fn uniform_recovery_is_slow_or_wrong_ble_recovery_is_not() {
    let aug = FusedConfig::default().amcl;
    let (mut laser_right, mut fused_right) = (0, 0);
    for seed in 1..=6 {
        let (errs, _, loc) = run(FusionMode::LaserOnly, aug, seed);
        assert!(loc.stats().injected_particles > 0);
        if errs.iter().filter(|(t, _)| *t >= 50.0).all(|(_, d)| *d < 0.5) {
            laser_right += 1;
        }
        let (errs, _, _) = run(FusionMode::Fused, aug, seed);
        if errs.iter().filter(|(t, _)| *t >= 50.0).all(|(_, d)| *d < 0.5) {
            fused_right += 1;
        }
    }
    eprintln!("right 10 s before the end: laser-only {laser_right} of 6, fused {fused_right} of 6");
    assert_eq!(fused_right, 6);
    assert!(laser_right <= 3, "laser-only right in {laser_right} of 6");
}

/// The std of the particles' x, m.
fn spread_x(p: &beaconloc::pf::Particles) -> f64 {
    let n = p.len() as f64;
    let m = p.x.iter().sum::<f64>() / n;
    (p.x.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt()
}

#[test]
fn nav2_services_reinitialize_globally_and_force_an_update_without_motion() {
    let g = Arc::new(twin_rooms());
    let spec = LaserSpec::urg_04lx();
    let mut rng = seeded_rng(3);
    let field = LikelihoodField::new(&g, LikelihoodFieldConfig::default()).unwrap();
    let bs = beacons();
    let models = vec![PathLossModel::new(-59.0, 2.0).unwrap(); bs.len()];
    let start = Pose2::new(2.5, 2.0, 0.0);
    let cfg = FusedConfig { initial_pose: Some((start, 0.1, 0.05)), ..FusedConfig::default() };
    let mut loc = FusedLocalizer::new(g.clone(), field, BookOdometry::new(beaconloc::pf::motion::BOOK_ALPHA).unwrap(), &bs, &models, &LocateConfig::default(), cfg).unwrap();
    loc.push_odom(OdomSample { t_s: 0.0, pose_in_odom: Pose2::new(0.0, 0.0, 0.0) });
    assert!(loc.push_scan(&scan(&g, spec, start, 0.0, 0.02, &mut rng)).is_some(), "the first scan updates");
    // Standing still: gated, unless an update is requested (once).
    assert!(loc.push_scan(&scan(&g, spec, start, 0.2, 0.02, &mut rng)).is_none());
    loc.request_update();
    assert!(loc.push_scan(&scan(&g, spec, start, 0.4, 0.02, &mut rng)).is_some());
    assert!(loc.push_scan(&scan(&g, spec, start, 0.6, 0.02, &mut rng)).is_none(), "one forced update per request");
    assert!(spread_x(loc.particles()) < 0.3);
    // Global: every particle anew over the free space of both rooms.
    loc.reinitialize_global();
    assert_eq!(loc.particles().len(), AmclConfig::default().max_particles);
    assert!(spread_x(loc.particles()) > 1.0, "{}", spread_x(loc.particles()));
}
