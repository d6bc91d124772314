//! KLD-sampling: the particle count after resampling is the bound for the
//! occupied bins, large for a spread set, `min_particles` for a
//! concentrated one; the bound is monotone.

mod amcl_fixtures;

use std::sync::Arc;

use amcl_fixtures::*;
use beaconloc::amcl::{kld_bound, Amcl, AmclConfig, LaserModel};
use beaconloc::world::laser::{LaserScan, LaserSpec};
use beaconloc::{seeded_rng, Pose2};
use proptest::prelude::*;

/// A model that says nothing: resampling alone decides the count.
struct Flat;
impl LaserModel for Flat {
    fn log_likelihood(&self, _pose: Pose2, _scan: &LaserScan) -> f64 {
        0.0
    }
}

fn flat_scan() -> LaserScan {
    let spec = LaserSpec::urg_04lx();
    LaserScan::new(0.0, spec, vec![1.0; spec.n_beams]).unwrap()
}

fn limit(cfg: &AmclConfig, k: usize) -> usize {
    kld_bound(k, cfg.pf_err, cfg.pf_z).clamp(cfg.min_particles, cfg.max_particles)
}

#[test]
fn spread_sets_keep_many_particles_concentrated_ones_shrink_to_min() {
    let g = Arc::new(l_room());
    let cfg = AmclConfig { min_particles: 100, max_particles: 5000, ..AmclConfig::default() };
    let mut amcl = Amcl::new(cfg, g).unwrap();
    let mut rng = seeded_rng(3);
    amcl.init_global(&mut rng);
    let u = amcl.update_free_space(&Flat, &flat_scan(), &mut rng);
    assert!(u.resampled);
    assert_eq!(u.n_particles, amcl.particles().len());
    assert_eq!(u.n_particles, limit(&cfg, u.occupied_bins), "{u:?}");
    assert!(u.n_particles > 3000, "{u:?}");

    amcl.init_pose(Pose2::new(2.0, 2.0, 0.3), 0.02, 0.01, &mut rng).unwrap();
    let u = amcl.update_free_space(&Flat, &flat_scan(), &mut rng);
    assert!(u.occupied_bins <= 8, "{u:?}");
    assert_eq!(u.n_particles, cfg.min_particles, "{u:?}");

    // In between: a 1 m cloud.
    amcl.init_pose(Pose2::new(2.0, 2.0, 0.3), 0.5, 0.3, &mut rng).unwrap();
    let u = amcl.update_free_space(&Flat, &flat_scan(), &mut rng);
    assert_eq!(u.n_particles, limit(&cfg, u.occupied_bins), "{u:?}");
    assert!(u.n_particles > cfg.min_particles && u.n_particles < cfg.max_particles, "{u:?}");
}

#[test]
fn resample_interval_and_stats() {
    let g = Arc::new(l_room());
    let cfg = AmclConfig { resample_interval: 3, ..AmclConfig::default() };
    let mut amcl = Amcl::new(cfg, g).unwrap();
    let mut rng = seeded_rng(4);
    let r: Vec<bool> = (0..6).map(|_| amcl.update_free_space(&Flat, &flat_scan(), &mut rng).resampled).collect();
    assert_eq!(r, vec![false, false, true, false, false, true]);
    let s = amcl.stats();
    assert_eq!((s.updates, s.resamples, s.injection_events), (6, 2, 0));
}

#[test]
fn invalid_configs_are_errors() {
    let g = Arc::new(l_room());
    let bad = [
        AmclConfig { min_particles: 0, ..AmclConfig::default() },
        AmclConfig { min_particles: 3000, ..AmclConfig::default() },
        AmclConfig { pf_err: 0.0, ..AmclConfig::default() },
        AmclConfig { pf_z: f64::NAN, ..AmclConfig::default() },
        AmclConfig { bin_xy_m: -1.0, ..AmclConfig::default() },
        AmclConfig { alpha_slow: 0.2, alpha_fast: 0.1, ..AmclConfig::default() },
        AmclConfig { resample_interval: 0, ..AmclConfig::default() },
        AmclConfig { update_min_d_m: f64::INFINITY, ..AmclConfig::default() },
    ];
    for c in bad {
        assert!(Amcl::new(c, g.clone()).is_err(), "{c:?}");
    }
}

proptest! {
    #[test]
    fn bound_is_monotone(k in 2usize..20_000, err in 0.001f64..0.5, z in -1.0f64..5.0, dk in 1usize..100) {
        prop_assert!(kld_bound(k + dk, err, z) >= kld_bound(k, err, z));
        prop_assert!(kld_bound(k, err * 1.5, z) <= kld_bound(k, err, z));
        prop_assert!(kld_bound(k, err, z + 0.5) >= kld_bound(k, err, z));
    }

    #[test]
    fn resampled_count_is_the_limit_of_its_bins(
        min in 1usize..400,
        extra in 0usize..3000,
        sigma in 0.01f64..3.0,
        seed in 0u64..1000,
    ) {
        let g = Arc::new(l_room());
        let cfg = AmclConfig { min_particles: min, max_particles: min + extra, ..AmclConfig::default() };
        let mut amcl = Amcl::new(cfg, g).unwrap();
        let mut rng = seeded_rng(seed);
        amcl.init_pose(Pose2::new(2.0, 2.0, 0.0), sigma, sigma, &mut rng).unwrap();
        let u = amcl.update_free_space(&Flat, &flat_scan(), &mut rng);
        prop_assert_eq!(u.n_particles, limit(&cfg, u.occupied_bins));
        prop_assert!(amcl.particles().x.iter().all(|x| x.is_finite()));
    }
}
