//! The pipeline on hostile scenarios: never a panic, never a NaN pose, and
//! every refusal counted.

use beaconloc::pipeline::{locate, LocateConfig, Method};
use beaconloc::pf::PfConfig;
use beaconloc::fix::trilat::Solver;
use beaconloc::{Beacon, OdomSample, PathLossModel, Pose2, RssiSample, Scenario};
use proptest::prelude::*;

fn config() -> LocateConfig {
    // The `locate` defaults with a small cloud and no roughening.
    let mut c = LocateConfig::default();
    c.pf.core = PfConfig { n_particles: 300, ..PfConfig::default() };
    c
}

fn scenario(beacons: Vec<(f64, f64)>, rssi: Vec<(f64, usize, f64)>, odom: bool) -> Scenario {
    let n = beacons.len();
    Scenario {
        beacons: beacons.iter().enumerate().map(|(i, &(x, y))| Beacon::new(format!("b{i}"), x, y)).collect(),
        rssi: rssi.into_iter().map(|(t, b, r)| RssiSample { t_s: t, beacon: b % n, rssi_dbm: r }).collect(),
        odom: if odom {
            (0..40).map(|k| OdomSample { t_s: k as f64 * 0.5, pose_in_odom: Pose2::new(0.05 * k as f64, 0.0, 0.0) }).collect()
        } else {
            Vec::new()
        },
        ..Scenario::default()
    }
}

fn all_finite(poses: &[beaconloc::PoseEstimate]) -> bool {
    poses.iter().all(|p| p.x_m.is_finite() && p.y_m.is_finite() && p.theta_rad.is_none_or(f64::is_finite))
}

#[test]
fn coincident_beacons_give_counted_no_fix_and_a_finite_particle_filter() {
    let rssi: Vec<_> = (0..200).map(|k| (k as f64 * 0.1, k % 3, -60.0 - (k % 7) as f64)).collect();
    let s = scenario(vec![(1.0, 1.0), (1.0, 1.0), (1.0, 1.0)], rssi, true);
    let models = vec![PathLossModel::new(-59.0, 2.0).unwrap(); 3];
    let (poses, stats) = locate(&s, Method::Trilateration(Solver::GaussNewton), &models, &config(), &mut ()).unwrap();
    assert!(poses.is_empty());
    let refused: usize = stats.no_fix.iter().map(|(_, n)| n).sum();
    assert!(refused >= 15, "{stats:?}");
    assert!(stats.no_fix.iter().any(|(w, _)| w.contains("collinear") || w.contains("coincident")), "{stats:?}");
    let (poses, _) = locate(&s, Method::ParticleFilter, &models, &config(), &mut ()).unwrap();
    assert!(!poses.is_empty() && all_finite(&poses));
}

#[test]
fn two_beacons_give_too_few_and_no_rssi_is_an_error() {
    let rssi: Vec<_> = (0..50).map(|k| (k as f64 * 0.1, k % 2, -65.0)).collect();
    let s = scenario(vec![(0.0, 0.0), (5.0, 0.0)], rssi, false);
    let models = vec![PathLossModel::new(-59.0, 2.0).unwrap(); 2];
    let (poses, stats) = locate(&s, Method::Trilateration(Solver::LevenbergMarquardt), &models, &config(), &mut ()).unwrap();
    assert!(poses.is_empty());
    assert!(stats.no_fix.iter().any(|(w, n)| w.contains('3') && *n > 0), "{stats:?}");
    let empty = scenario(vec![(0.0, 0.0), (5.0, 0.0), (0.0, 5.0)], vec![], false);
    assert!(locate(&empty, Method::ParticleFilter, &models, &config(), &mut ()).is_err());
    // A model list that does not match the beacons is refused, not indexed out of bounds.
    assert!(locate(&s, Method::ParticleFilter, &models[..1], &config(), &mut ()).is_err());
}

/// Time going backwards in a scenario built in code (the readers sort and
/// count) is refused instead of running the filters backwards.
#[test]
fn unsorted_series_are_refused() {
    let mut rssi: Vec<_> = (0..50).map(|k| (k as f64 * 0.1, k % 3, -65.0)).collect();
    rssi.swap(10, 20);
    let s = scenario(vec![(0.0, 0.0), (5.0, 0.0), (0.0, 5.0)], rssi, true);
    let models = vec![PathLossModel::new(-59.0, 2.0).unwrap(); 3];
    let e = locate(&s, Method::ParticleFilter, &models, &config(), &mut ()).unwrap_err();
    assert!(e.to_string().contains("rssi"), "{e}");
    let mut s = scenario(vec![(0.0, 0.0), (5.0, 0.0), (0.0, 5.0)], vec![(0.0, 0, -60.0)], true);
    s.odom.swap(3, 4);
    let e = locate(&s, Method::ParticleFilter, &models, &config(), &mut ()).unwrap_err();
    assert!(e.to_string().contains("odom"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, rng_seed: proptest::test_runner::RngSeed::Fixed(3), ..ProptestConfig::default() })]

    /// Extreme but finite RSSI (a +20 dBm glitch, -150 dBm), bursts at one
    /// instant and far-apart beacons: every method returns finite poses.
    #[test]
    fn extreme_values_give_finite_poses(
        beacons in proptest::collection::vec((-1e4f64..1e4, -1e4f64..1e4), 3..6),
        rssi in proptest::collection::vec((0.0f64..20.0, 0usize..6, -150.0f64..20.0), 1..120),
        odom in any::<bool>(),
    ) {
        let mut rssi = rssi;
        rssi.sort_by(|a, b| a.0.total_cmp(&b.0));
        let s = scenario(beacons, rssi, odom);
        let models = vec![PathLossModel::new(-59.0, 2.0).unwrap(); s.beacons.len()];
        for m in [Method::Trilateration(Solver::Linear), Method::Trilateration(Solver::GaussNewton),
                  Method::Trilateration(Solver::LevenbergMarquardt), Method::Trilateration(Solver::Lbfgs), Method::ParticleFilter] {
            let (poses, _) = locate(&s, m, &models, &config(), &mut ()).unwrap();
            prop_assert!(all_finite(&poses), "{:?}", m);
        }
    }
}
