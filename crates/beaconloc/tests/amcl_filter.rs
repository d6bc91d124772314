//! The AMCL filter's bookkeeping: degenerate weights, augmented-MCL
//! injection on a likelihood collapse, re-seeding from another belief,
//! the BLE posterior source.

mod amcl_fixtures;

use std::cell::Cell;
use std::sync::Arc;

use amcl_fixtures::*;
use beaconloc::amcl::{Amcl, AmclConfig, BlePosterior, LaserModel};
use beaconloc::world::laser::{LaserScan, LaserSpec};
use beaconloc::pf::{GaussianAround, ParticleSource, Particles};
use beaconloc::{seeded_rng, wrap_angle, Pose2};

/// A model whose per-particle log-likelihood is set by the test.
struct Scripted(Cell<f64>);
impl LaserModel for Scripted {
    fn log_likelihood(&self, _pose: Pose2, _scan: &LaserScan) -> f64 {
        self.0.get()
    }
}

fn any_scan() -> LaserScan {
    let spec = LaserSpec::urg_04lx();
    LaserScan::new(0.0, spec, vec![1.0; spec.n_beams]).unwrap()
}

#[test]
fn nan_likelihoods_reset_the_weights_and_are_counted() {
    let mut amcl = Amcl::new(AmclConfig::default(), Arc::new(l_room())).unwrap();
    let mut rng = seeded_rng(1);
    let m = Scripted(Cell::new(f64::NAN));
    let u = amcl.update_free_space(&m, &any_scan(), &mut rng);
    assert!(u.recovered);
    assert_eq!(amcl.stats().weight_resets, 1);
    let e = amcl.estimate();
    assert!(e.pose.x.is_finite() && e.pose.y.is_finite() && e.pose.theta.is_finite());
    assert!(amcl.particles().log_w.iter().all(|w| w.is_finite()));
}

#[test]
fn a_likelihood_collapse_injects_particles_and_is_bounded() {
    let cfg = AmclConfig { alpha_slow: 0.001, alpha_fast: 0.1, ..AmclConfig::default() };
    let mut amcl = Amcl::new(cfg, Arc::new(l_room())).unwrap();
    let mut rng = seeded_rng(2);
    amcl.init_pose(Pose2::new(2.0, 2.0, 0.0), 0.1, 0.05, &mut rng).unwrap();
    let m = Scripted(Cell::new(0.0));
    for _ in 0..20 {
        assert_eq!(amcl.update_free_space(&m, &any_scan(), &mut rng).injected, 0);
    }
    assert_eq!(amcl.injection_probability(), 0.0);
    // The scan suddenly explains nothing: every particle 1e-6 as likely.
    m.0.set((1e-6f64).ln());
    let u = amcl.update_free_space(&m, &any_scan(), &mut rng);
    // w_fast fell to about 0.9 of w_slow: some 10 % are injected, not all.
    assert!(u.injection_probability > 0.05 && u.injection_probability < 0.2, "{u:?}");
    assert!(u.injected > 0 && u.injected < u.n_particles / 2, "{u:?}");
    assert_eq!(amcl.stats().injection_events, 1);
    // After the injection w_fast restarted from w_slow.
    let (slow, fast) = amcl.likelihood_averages();
    assert_eq!(slow, fast);
}

/// Heavier the further right (log-likelihood = x).
struct Right;
impl LaserModel for Right {
    fn log_likelihood(&self, pose: Pose2, _scan: &LaserScan) -> f64 {
        pose.x
    }
}

#[test]
fn replace_lightest_keeps_the_heaviest() {
    // A long resampling interval: the update weighs and keeps the weights.
    let cfg = AmclConfig { resample_interval: 1000, min_particles: 100, max_particles: 100, ..AmclConfig::default() };
    let mut amcl = Amcl::new(cfg, Arc::new(l_room())).unwrap();
    let mut rng = seeded_rng(3);
    amcl.init_pose(Pose2::new(2.0, 2.0, 0.0), 0.3, 0.1, &mut rng).unwrap();
    let src = GaussianAround::new(Pose2::new(6.0, 1.0, 0.0), 0.05, 0.05).unwrap();
    let scan = any_scan();
    let u = amcl.update_with(|p| Right.weigh(p, &scan), |_| {}, &src, 0.0, &mut rng);
    assert!(!u.resampled);
    let mut sorted = amcl.particles().x.clone();
    sorted.sort_by(f64::total_cmp);
    let cut = sorted[30];
    assert_eq!(amcl.replace_lightest(0.3, &src, &mut rng), 30);
    let p = amcl.particles();
    let moved: Vec<usize> = (0..100).filter(|&i| (p.x[i] - 6.0).abs() < 0.3).collect();
    assert_eq!(moved.len(), 30);
    assert!((0..100).filter(|i| !moved.contains(i)).all(|i| p.x[i] >= cut));
    assert!(p.log_w.iter().all(|&w| (w + 100f64.ln()).abs() < 1e-12), "weights reset to equal");
    assert_eq!(amcl.stats().replacements, 1);
    assert_eq!(amcl.replace_lightest(f64::NAN, &src, &mut rng), 0);
    assert_eq!(amcl.replace_lightest(0.0, &src, &mut rng), 0);
}

#[test]
fn ble_posterior_uses_headings_only_when_they_agree() {
    let mut p = Particles::with_len(200);
    let mut rng = seeded_rng(4);
    for i in 0..200 {
        p.x[i] = 3.0 + 0.01 * (i % 10) as f64;
        p.y[i] = 1.0;
        p.theta[i] = 0.5 + 0.01 * ((i % 7) as f64 - 3.0);
    }
    let mut buf = Vec::new();
    let src = BlePosterior::build(&p, &mut buf, 0.0, 0.3);
    assert!(src.uses_heading());
    for _ in 0..50 {
        let s = src.sample(&mut rng);
        assert!((3.0..3.1).contains(&s.x) && s.y == 1.0 && (s.theta - 0.5).abs() <= 0.031, "{s:?}");
    }
    for i in 0..200 {
        p.theta[i] = wrap_angle(i as f64 * 0.7);
    }
    let mut buf = Vec::new();
    let src = BlePosterior::build(&p, &mut buf, 0.1, 0.3);
    assert!(!src.uses_heading());
    let spread = (0..200).map(|_| src.sample(&mut rng).theta).fold((f64::MAX, f64::MIN), |(lo, hi), t| (lo.min(t), hi.max(t)));
    assert!(spread.0 < -2.5 && spread.1 > 2.5, "{spread:?}");
    // An empty set never panics.
    let empty = Particles::with_len(0);
    let mut buf = Vec::new();
    let s = BlePosterior::build(&empty, &mut buf, 0.1, 0.3).sample(&mut rng);
    assert!(s.x.is_finite());
}
