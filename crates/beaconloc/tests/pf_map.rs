//! The particle filter with an occupancy grid: no particle ever ends a step
//! inside a wall, whatever the motion, the resampling jitter or the
//! augmented-MCL injection do.

use std::sync::Arc;

use beaconloc::world::grid::{Cell, OccupancyGrid};
use beaconloc::pf::*;
use beaconloc::{seeded_rng, PathLossModel, Point2, Pose2};
use proptest::prelude::*;

/// A 10 x 6 m room of 0.25 m cells with a wall at x in [4.5, 5) that has a
/// door at y in [4, 5), and a pillar.
fn room() -> OccupancyGrid {
    let (w, h, r) = (40usize, 24usize, 0.25);
    let mut cells = vec![Cell::Free; w * h];
    for cy in 0..h {
        for cx in 0..w {
            let (x, y) = ((cx as f64 + 0.5) * r, (cy as f64 + 0.5) * r);
            let wall = (4.5..5.0).contains(&x) && !(4.0..5.0).contains(&y);
            let pillar = (7.0..8.0).contains(&x) && (1.0..2.0).contains(&y);
            let border = cx == 0 || cy == 0 || cx == w - 1 || cy == h - 1;
            if wall || pillar || border {
                cells[cy * w + cx] = Cell::Occupied;
            }
        }
    }
    OccupancyGrid::new(r, Point2::new(0.0, 0.0), w, h, cells).unwrap()
}

fn all_free(pf: &ParticleFilter, g: &OccupancyGrid) -> bool {
    let p = pf.particles();
    (0..p.len()).all(|i| g.is_free(Point2::new(p.x[i], p.y[i])))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn particles_never_end_in_a_wall(
        seed in any::<u64>(),
        walk in 0.05..1.5f64,
        blocked_weight in prop_oneof![Just(0.0), Just(1.0), 0.0..1.0f64],
        truth in (0.5..9.5f64, 0.5..5.5f64),
        steps in 1usize..15,
    ) {
        let g = Arc::new(room());
        let mut rng = seeded_rng(seed);
        let cfg = PfConfig { n_particles: 300, jitter_xy_m: 0.1, alpha_slow: 0.05, alpha_fast: 0.5, ..PfConfig::default() };
        let mut pf = ParticleFilter::new(cfg).unwrap();
        pf.set_map(Some(MapConstraint::new(g.clone(), blocked_weight).unwrap()));
        pf.init_uniform(Point2::new(-1.0, -1.0), Point2::new(11.0, 7.0), &mut rng).unwrap();
        prop_assert!(all_free(&pf, &g));
        let model = PathLossModel::new(-59.0, 2.0).unwrap();
        let truth = Point2::new(truth.0, truth.1);
        let obs: Vec<BeaconObs> = [(0.5, 0.5), (9.5, 0.5), (0.5, 5.5), (9.5, 5.5)]
            .iter()
            .map(|&(x, y)| {
                let b = Point2::new(x, y);
                let r = b.distance(&truth);
                BeaconObs { index: 0, beacon: b, dz_m: 0.0, rssi_dbm: model.rssi_at(r) + 3.0, range_m: r, model }
            })
            .collect();
        let motion = RandomWalk::new(walk, 0.3).unwrap();
        let inject = UniformBox::new(Point2::new(-1.0, -1.0), Point2::new(11.0, 7.0)).unwrap();
        let lik = RssiLogNormal::new(4.0, 0.05, 60.0).unwrap();
        for _ in 0..steps {
            pf.predict(&motion, &OdomDelta::default(), 1.0, &mut rng);
            prop_assert!(all_free(&pf, &g), "after predict");
            pf.update(&lik, &obs, &inject, &mut rng);
            prop_assert!(all_free(&pf, &g), "after update");
            let e = pf.estimate(EstimateKind::WeightedMean);
            prop_assert!(e.pose.x.is_finite() && e.pose.y.is_finite());
        }
    }
}

/// Odometry that drives every particle 3 m to the right: the ones that
/// would go through the wall stay, and with weight 0 the filter drops them.
#[test]
fn odometry_through_a_wall_is_stopped() {
    let g = Arc::new(room());
    let mut rng = seeded_rng(3);
    let mut pf = ParticleFilter::new(PfConfig { n_particles: 200, ..PfConfig::default() }).unwrap();
    pf.set_map(Some(MapConstraint::new(g.clone(), 0.0).unwrap()));
    pf.init_gaussian(Pose2::new(3.5, 2.0, 0.0), 0.2, 0.01, &mut rng).unwrap();
    let motion = ThesisOdometry::new([0.0, 0.0, 0.0, 0.0]).unwrap();
    pf.predict(&motion, &OdomDelta { rot1: 0.0, trans: 3.0, rot2: 0.0 }, 1.0, &mut rng);
    assert_eq!(pf.blocked_last_predict(), 200);
    assert!(all_free(&pf, &g));
    let p = pf.particles();
    assert!(p.x.iter().all(|&x| x < 4.5));
    // Without a map the same move ends beyond the wall.
    let mut free = ParticleFilter::new(PfConfig { n_particles: 200, ..PfConfig::default() }).unwrap();
    free.init_gaussian(Pose2::new(3.5, 2.0, 0.0), 0.2, 0.01, &mut rng).unwrap();
    free.predict(&motion, &OdomDelta { rot1: 0.0, trans: 3.0, rot2: 0.0 }, 1.0, &mut rng);
    assert!(free.particles().x.iter().all(|&x| x > 5.0));
}

#[test]
fn map_constraint_validates() {
    let g = Arc::new(OccupancyGrid::new(1.0, Point2::new(0.0, 0.0), 1, 1, vec![Cell::Occupied]).unwrap());
    assert!(MapConstraint::new(g, 0.5).is_err());
    assert!(MapConstraint::new(Arc::new(room()), 1.5).is_err());
    assert!(MapConstraint::new(Arc::new(room()), f64::NAN).is_err());
}

/// The hook in the pipeline: `PfSettings::map` reaches the filter, with
/// odometry (the simulated thesis lab) and without (its RSSI alone). The
/// free space is a convex rectangle, so every weighted-mean estimate must
/// lie inside it (a mean of points in a convex set stays in it).
#[test]
fn locate_with_a_map_keeps_estimates_in_free_space() {
    use beaconloc::pipeline::{locate, LocateConfig, Method};
    let cfg_sim = beaconloc::sim::thesis_lab();
    let noise = ThesisOdometry::new(beaconloc::pf::motion::THESIS_ALPHA).unwrap();
    let (s, _) = beaconloc::sim::simulate(&cfg_sim, &noise, &mut seeded_rng(5)).unwrap();
    // 0.2 m cells over [-5, 15] x [-5, 15]; free only in [2, 4] x [1, 3].
    let (w, h, r) = (100usize, 100usize, 0.2);
    let mut cells = vec![Cell::Occupied; w * h];
    for cy in 0..h {
        for cx in 0..w {
            let (x, y) = (-5.0 + (cx as f64 + 0.5) * r, -5.0 + (cy as f64 + 0.5) * r);
            if (2.0..4.0).contains(&x) && (1.0..3.0).contains(&y) {
                cells[cy * w + cx] = Cell::Free;
            }
        }
    }
    let grid = Arc::new(OccupancyGrid::new(r, Point2::new(-5.0, -5.0), w, h, cells).unwrap());
    let models = vec![PathLossModel::new(-59.0, 2.0).unwrap(); s.beacons.len()];
    let mut cfg = LocateConfig::default();
    cfg.pf.core.n_particles = 300;
    cfg.pf.map = Some(grid);
    for scenario in [s.clone(), beaconloc::Scenario { odom: Vec::new(), ..s.clone() }] {
        let (poses, _) = locate(&scenario, Method::ParticleFilter, &models, &cfg, &mut ()).unwrap();
        assert!(poses.len() > 10);
        for p in &poses {
            assert!((2.0..=4.0).contains(&p.x_m) && (1.0..=3.0).contains(&p.y_m), "estimate ({}, {}) outside the free space", p.x_m, p.y_m);
        }
    }
    // Without the map the same run leaves the rectangle.
    cfg.pf.map = None;
    let (poses, _) = locate(&s, Method::ParticleFilter, &models, &cfg, &mut ()).unwrap();
    assert!(poses.iter().any(|p| !((2.0..=4.0).contains(&p.x_m) && (1.0..=3.0).contains(&p.y_m))));
}
