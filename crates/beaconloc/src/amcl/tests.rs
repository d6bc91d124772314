//! Unit tests of the laser models against hand-computed cases.

use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::Arc;

use super::*;
use crate::world::grid::{Cell, OccupancyGrid};
use crate::world::laser::{LaserScan, LaserSpec};
use crate::{Point2, Pose2};

/// A `w x h` grid of `res` cells, occupied where `occ(cx, cy)`.
fn grid_with(w: usize, h: usize, res: f64, occ: impl Fn(usize, usize) -> bool) -> OccupancyGrid {
    let cells = (0..w * h).map(|i| if occ(i % w, i / w) { Cell::Occupied } else { Cell::Free }).collect();
    OccupancyGrid::new(res, Point2::new(0.0, 0.0), w, h, cells).unwrap()
}

/// One beam straight ahead.
fn one_beam(range_max: f64) -> LaserSpec {
    LaserSpec { angle_min_rad: 0.0, angle_increment_rad: 0.01, n_beams: 1, range_min_m: 0.02, range_max_m: range_max, mount: Pose2::default() }
}

fn gauss(d: f64, s: f64) -> f64 {
    (-0.5 * d * d / (s * s)).exp() / (s * (2.0 * PI).sqrt())
}

/// A wall: column 50 (x in [5.0, 5.1)) of a 10 x 4 m grid of 0.1 m cells.
fn wall() -> OccupancyGrid {
    grid_with(100, 40, 0.1, |cx, _| cx == 50)
}

#[test]
fn likelihood_field_single_beam_is_the_analytic_mixture() {
    let g = wall();
    let cfg = LikelihoodFieldConfig { laser_max_range_m: 8.0, ..LikelihoodFieldConfig::default() };
    let lf = LikelihoodField::new(&g, cfg).unwrap();
    // The endpoint lands in cell 47, 3 cells (0.3 m, centre to centre) from the wall.
    let pose = Pose2::new(1.05, 2.05, 0.0);
    let scan = LaserScan::new(0.0, one_beam(8.0), vec![3.7]).unwrap();
    let expect = (0.5 * gauss(0.3, 0.2) + 0.5 / 8.0).ln();
    let got = lf.log_likelihood(pose, &scan);
    assert!((got - expect).abs() < 1e-6, "{got} vs {expect}");
    // Endpoint exactly in the wall: d = 0.
    let scan0 = LaserScan::new(0.0, one_beam(8.0), vec![4.0]).unwrap();
    let expect0 = (0.5 * gauss(0.0, 0.2) + 0.5 / 8.0).ln();
    assert!((lf.log_likelihood(pose, &scan0) - expect0).abs() < 1e-6);
    // Far from the wall: capped at max_occ_dist = 2 m.
    let far = Pose2::new(0.05, 2.05, PI);
    let scan_far = LaserScan::new(0.0, one_beam(8.0), vec![0.5]).unwrap();
    let expect_cap = (0.5 * gauss(2.0, 0.2) + 0.5 / 8.0).ln();
    // Endpoint at x = -0.45 is off the map: d = max_occ_dist too.
    assert!((lf.log_likelihood(far, &scan_far) - expect_cap).abs() < 1e-6);
    // weigh adds the same value to every particle.
    let mut p = crate::pf::Particles::with_len(2);
    p.x = vec![1.05, 0.05];
    p.y = vec![2.05, 2.05];
    p.theta = vec![0.0, PI];
    p.log_w = vec![0.0, 0.0];
    lf.weigh(&mut p, &scan);
    assert!((p.log_w[0] - expect).abs() < 1e-6);
}

#[test]
fn likelihood_field_rotated_pose_and_mount() {
    // A horizontal wall: row 30 (y in [3.0, 3.1)).
    let g = grid_with(40, 40, 0.1, |_, cy| cy == 30);
    let lf = LikelihoodField::new(&g, LikelihoodFieldConfig::default()).unwrap();
    // Robot at (1.05, 0.55) facing +y; laser mounted 0.2 m ahead, so at
    // y = 0.75; a 2.05 m beam ends at y = 2.8, cell 28: 0.2 m from the wall.
    let spec = LaserSpec { mount: Pose2::new(0.2, 0.0, 0.0), ..one_beam(4.0) };
    let scan = LaserScan::new(0.0, spec, vec![2.05]).unwrap();
    let pose = Pose2::new(1.05, 0.55, FRAC_PI_2);
    let expect = (0.5 * gauss(0.2, 0.2) + 0.5 / 4.0).ln();
    assert!((lf.log_likelihood(pose, &scan) - expect).abs() < 1e-6);
    let mut p = crate::pf::Particles::with_len(1);
    p.x[0] = pose.x;
    p.y[0] = pose.y;
    p.theta[0] = pose.theta;
    p.log_w[0] = 0.0;
    lf.weigh(&mut p, &scan);
    assert!((p.log_w[0] - expect).abs() < 1e-6, "{}", p.log_w[0]);
    // A mount rotated by +90 degrees on a robot facing +x looks the same way.
    let spec_r = LaserSpec { mount: Pose2::new(0.0, 0.2, FRAC_PI_2), ..one_beam(4.0) };
    let scan_r = LaserScan::new(0.0, spec_r, vec![2.05]).unwrap();
    let got = lf.log_likelihood(Pose2::new(1.05, 0.55, 0.0), &scan_r);
    assert!((got - expect).abs() < 1e-6, "{got}");
}

#[test]
fn likelihood_field_skips_max_range_and_nan_beams() {
    let g = wall();
    let lf = LikelihoodField::new(&g, LikelihoodFieldConfig::default()).unwrap();
    let spec = LaserSpec { n_beams: 4, ..one_beam(4.0) };
    let pose = Pose2::new(1.05, 2.05, 0.0);
    let scan = LaserScan::new(0.0, spec, vec![4.0, f64::NAN, f64::INFINITY, 0.001]).unwrap();
    assert_eq!(lf.log_likelihood(pose, &scan), 0.0);
    let mut p = crate::pf::Particles::with_len(3);
    lf.weigh(&mut p, &scan);
    assert!(p.log_w.iter().all(|&w| w == -(3f64).ln()));
}

#[test]
fn likelihood_field_nav2_aggregation() {
    let g = wall();
    let cfg = LikelihoodFieldConfig { aggregation: Aggregation::Nav2Cubed, laser_max_range_m: 8.0, ..LikelihoodFieldConfig::default() };
    let lf = LikelihoodField::new(&g, cfg).unwrap();
    let spec = LaserSpec { n_beams: 2, ..one_beam(8.0) };
    let scan = LaserScan::new(0.0, spec, vec![3.7, 3.7]).unwrap();
    let pz = 0.5 * (-0.09f64 / 0.08).exp() + 0.5 / 8.0;
    // Both beams nearly straight ahead: same endpoint cell.
    let expect = (1.0 + 2.0 * pz * pz * pz).ln();
    let got = lf.log_likelihood(Pose2::new(1.05, 2.05, 0.0), &scan);
    assert!((got - expect).abs() < 1e-6, "{got} vs {expect}");
}

#[test]
fn subsampling_spreads_beams_over_the_whole_scan() {
    let idx: Vec<usize> = (0..60).map(|j| beam_index(j, 60, 682)).collect();
    assert_eq!(idx[0], 0);
    assert_eq!(idx[59], 681);
    assert!(idx.windows(2).all(|w| w[1] > w[0]));
    assert_eq!(beam_index(0, 1, 682), 340);
    assert_eq!((0..5).map(|j| beam_index(j, 10, 5)).collect::<Vec<_>>(), vec![0, 1, 2, 3, 4]);
}

#[test]
fn bad_configs_are_errors() {
    let g = wall();
    let bad = [
        LikelihoodFieldConfig { z_hit: -0.1, ..Default::default() },
        LikelihoodFieldConfig { z_hit: 0.0, z_rand: 0.0, ..Default::default() },
        LikelihoodFieldConfig { sigma_hit_m: 0.0, ..Default::default() },
        LikelihoodFieldConfig { max_occ_dist_m: f64::NAN, ..Default::default() },
        LikelihoodFieldConfig { max_beams: 0, ..Default::default() },
        LikelihoodFieldConfig { max_beams: MAX_BEAMS + 1, ..Default::default() },
    ];
    for c in bad {
        assert!(LikelihoodField::new(&g, c).is_err(), "{c:?}");
    }
    let g = Arc::new(g);
    assert!(BeamModel::new(g.clone(), BeamModelConfig { lambda_short: 0.0, ..Default::default() }).is_err());
    assert!(BeamModel::new(g.clone(), BeamModelConfig { z_hit: 0.0, z_short: 0.0, z_max: 0.0, z_rand: 0.0, ..Default::default() }).is_err());
    assert!(BeamModel::new(g, BeamModelConfig { sigma_hit_m: f64::INFINITY, ..Default::default() }).is_err());
}

#[test]
fn beam_model_matches_the_hand_computed_mixture() {
    let g = Arc::new(wall());
    let cfg = BeamModelConfig { laser_max_range_m: 8.0, ..BeamModelConfig::default() };
    let bm = BeamModel::new(g.clone(), cfg).unwrap();
    // From x = 1.0 the wall's face at x = 5.0 is 4.0 m ahead: z* = 4.
    let pose = Pose2::new(1.0, 2.05, 0.0);
    assert!((g.cast_ray(pose.position(), 0.0, 8.0) - 4.0).abs() < 1e-12);
    let (zs, zmax, s, l) = (4.0f64, 8.0f64, 0.2f64, 0.1f64);
    let phi = |x: f64| 0.5 * libm::erfc(-x / 2f64.sqrt());
    let eta_hit = 1.0 / (phi((zmax - zs) / s) - phi(-zs / s));
    let eta_short = 1.0 / (1.0 - (-l * zs).exp());
    for z in [3.8f64, 4.1, 2.0] {
        let short = if z <= zs { eta_short * l * (-l * z).exp() } else { 0.0 };
        let p = 0.5 * eta_hit * gauss(z - zs, s) + 0.05 * short + 0.5 / zmax;
        let scan = LaserScan::new(0.0, one_beam(8.0), vec![z]).unwrap();
        let got = bm.log_likelihood(pose, &scan);
        assert!((got - p.ln()).abs() < 1e-9, "z {z}: {got} vs {}", p.ln());
    }
    // A max-range reading (inf): hit at z_max, no short (z > z*), the point mass.
    let scan = LaserScan::new(0.0, one_beam(8.0), vec![f64::INFINITY]).unwrap();
    let p = 0.5 * eta_hit * gauss(zmax - zs, s) + 0.05;
    assert!((bm.log_likelihood(pose, &scan) - p.ln()).abs() < 1e-9);
    // NaN: skipped.
    let scan = LaserScan::new(0.0, one_beam(8.0), vec![f64::NAN]).unwrap();
    assert_eq!(bm.log_likelihood(pose, &scan), 0.0);
    // weigh agrees with log_likelihood.
    let scan = LaserScan::new(0.0, one_beam(8.0), vec![3.8]).unwrap();
    let mut ps = crate::pf::Particles::with_len(1);
    ps.x[0] = pose.x;
    ps.y[0] = pose.y;
    ps.log_w[0] = 0.0;
    bm.weigh(&mut ps, &scan);
    assert!((ps.log_w[0] - bm.log_likelihood(pose, &scan)).abs() < 1e-12);
}

#[test]
fn beam_model_nav2_terms() {
    let g = Arc::new(wall());
    let cfg = BeamModelConfig { laser_max_range_m: 8.0, aggregation: Aggregation::Nav2Cubed, ..BeamModelConfig::default() };
    let bm = BeamModel::new(g, cfg).unwrap();
    let pose = Pose2::new(1.0, 2.05, 0.0);
    let z = 3.8f64;
    let e = z - 4.0;
    let pz = 0.5 * (-(e * e) / (2.0 * 0.04)).exp() + 0.05 * 0.1 * (-0.1 * z).exp() + 0.5 / 8.0;
    let scan = LaserScan::new(0.0, one_beam(8.0), vec![z]).unwrap();
    assert!((bm.log_likelihood(pose, &scan) - (1.0 + pz.powi(3)).ln()).abs() < 1e-12);
}

#[test]
fn the_true_pose_scores_best() {
    // An L-shaped room: the likelihood peaks at the pose the scan came from.
    let g = Arc::new(grid_with(60, 50, 0.1, |cx, cy| cx == 0 || cy == 0 || cx == 59 || cy == 49 || (cx >= 30 && cy >= 25)));
    let spec = LaserSpec::urg_04lx();
    let truth = Pose2::new(1.5, 1.2, 0.4);
    let ranges = (0..spec.n_beams).map(|i| g.cast_ray(truth.position(), truth.theta + spec.angle(i), spec.range_max_m)).collect();
    let scan = LaserScan::new(0.0, spec, ranges).unwrap();
    let lf = LikelihoodField::new(&g, LikelihoodFieldConfig::default()).unwrap();
    let bm = BeamModel::new(g.clone(), BeamModelConfig::default()).unwrap();
    let boxed: Box<dyn LaserModel> = Box::new(lf.clone());
    for m in [&lf as &dyn LaserModel, &bm as &dyn LaserModel, &boxed as &dyn LaserModel] {
        let best = m.log_likelihood(truth, &scan);
        for off in [Pose2::new(1.8, 1.2, 0.4), Pose2::new(1.5, 1.5, 0.4), Pose2::new(1.5, 1.2, 0.7)] {
            assert!(best > m.log_likelihood(off, &scan), "{off:?}");
        }
    }
}
