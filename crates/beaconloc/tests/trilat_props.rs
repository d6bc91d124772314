//! Property tests of the trilateration solvers through the public API.

use beaconloc::fix::trilat::{solve, solve_from, NoFix, RangeObs, Solver, TrilatConfig};
use beaconloc::{seeded_rng, Cov2, Point2};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use rand::Rng;
use rand_distr::StandardNormal;

/// A random layout of 3 to 10 beacons in a 20 m x 15 m room (shifted by a
/// random map offset) and a true position inside the room, at least 0.5 m
/// from every beacon, with a well-spread layout: degenerate layouts are the
/// subject of their own tests.
fn layout() -> impl Strategy<Value = (Vec<Point2>, Point2)> {
    (3usize..=10, any::<u64>(), -100.0..100.0f64, -100.0..100.0f64).prop_filter_map(
        "degenerate layout",
        |(n, seed, ox, oy)| {
            let mut rng = seeded_rng(seed);
            let beacons: Vec<Point2> = (0..n)
                .map(|_| Point2::new(ox + rng.random_range(0.0..20.0), oy + rng.random_range(0.0..15.0)))
                .collect();
            let truth = Point2::new(ox + rng.random_range(1.0..19.0), oy + rng.random_range(1.0..14.0));
            let spread = scatter(&beacons);
            let (big, small) = spread.eigenvalues();
            let near = beacons.iter().any(|b| b.distance(&truth) < 0.5);
            (small > 0.02 * big && !near).then_some((beacons, truth))
        },
    )
}

fn scatter(b: &[Point2]) -> Cov2 {
    let n = b.len() as f64;
    let (mx, my) = (b.iter().map(|p| p.x).sum::<f64>() / n, b.iter().map(|p| p.y).sum::<f64>() / n);
    let mut c = Cov2::default();
    for p in b {
        c.xx += (p.x - mx) * (p.x - mx);
        c.yy += (p.y - my) * (p.y - my);
        c.xy += (p.x - mx) * (p.y - my);
    }
    c
}

/// Whether `p` is farther than `margin` outside the bounding box of `b`.
fn outside(b: &[Point2], p: Point2, margin: f64) -> bool {
    let lo_x = b.iter().map(|q| q.x).fold(f64::INFINITY, f64::min) - margin;
    let hi_x = b.iter().map(|q| q.x).fold(f64::NEG_INFINITY, f64::max) + margin;
    let lo_y = b.iter().map(|q| q.y).fold(f64::INFINITY, f64::min) - margin;
    let hi_y = b.iter().map(|q| q.y).fold(f64::NEG_INFINITY, f64::max) + margin;
    p.x < lo_x || p.x > hi_x || p.y < lo_y || p.y > hi_y
}

fn cfg(solver: Solver) -> TrilatConfig {
    TrilatConfig { tolerance_m: 1e-10, max_iterations: 200, ..TrilatConfig::new(solver) }
}

fn exact_obs(beacons: &[Point2], truth: Point2) -> Vec<RangeObs> {
    beacons.iter().map(|b| RangeObs::new(*b, b.distance(&truth), 0.3).unwrap()).collect()
}

proptest! {
    // A fixed seed keeps the suite deterministic; the properties were also run
    // with 8 x 4000 random-seed cases before committing.
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: RngSeed::Fixed(0x7121_1a7e), ..ProptestConfig::default() })]

    #[test]
    fn exact_ranges_give_exact_position_2d((beacons, truth) in layout(), weighted: bool) {
        let obs = exact_obs(&beacons, truth);
        for s in Solver::ALL {
            let fix = solve(&obs, &TrilatConfig { weighted, ..cfg(s) }).unwrap();
            prop_assert!(fix.position.distance(&truth) < 1e-6, "{s}: {:?} vs {truth:?}", fix.position);
            prop_assert!(fix.residual_rms_m < 1e-6);
            prop_assert_eq!(fix.outside_area, outside(&beacons, truth, cfg(s).area_margin_m));
            prop_assert_eq!(fix.beacons_used, beacons.len());
        }
    }

    #[test]
    fn exact_ranges_give_exact_position_3d((beacons, truth) in layout(), seed: u64, receiver_z in 0.0..1.5f64) {
        let mut rng = seeded_rng(seed);
        let obs: Vec<RangeObs> = beacons
            .iter()
            .map(|b| {
                let z = rng.random_range(0.0..3.5);
                let slant = b.distance(&truth).hypot(z - receiver_z);
                RangeObs::new(*b, slant, 0.3).unwrap().with_height(z).unwrap()
            })
            .collect();
        for s in Solver::ALL {
            let fix = solve(&obs, &TrilatConfig { receiver_z_m: Some(receiver_z), ..cfg(s) }).unwrap();
            prop_assert!(fix.position.distance(&truth) < 1e-6, "{s}: {:?} vs {truth:?}", fix.position);
        }
    }

    #[test]
    fn iterative_solvers_converge_from_a_perturbed_start(
        (beacons, truth) in layout(), dx in -0.7..0.7f64, dy in -0.7..0.7f64,
    ) {
        // Within a third of the distance to the nearest beacon the cost is
        // convex around the truth; farther out, 3 beacons can have other
        // local minima, which no local solver is expected to escape.
        let obs = exact_obs(&beacons, truth);
        let reach = beacons.iter().map(|b| b.distance(&truth)).fold(f64::INFINITY, f64::min) / 3.0;
        let start = Point2::new(truth.x + reach * dx, truth.y + reach * dy);
        for s in [Solver::GaussNewton, Solver::LevenbergMarquardt, Solver::Lbfgs] {
            let fix = solve_from(&obs, &cfg(s), start).unwrap();
            prop_assert!(fix.position.distance(&truth) < 1e-6, "{s}: {:?} vs {truth:?}", fix.position);
            prop_assert!(fix.converged, "{s}");
        }
    }

    #[test]
    fn gauss_newton_and_lm_agree_with_lbfgs_on_noisy_ranges(
        (beacons, truth) in layout(), seed: u64, weighted: bool,
    ) {
        let obs = noisy_obs(&beacons, truth, seed);
        let reference = solve(&obs, &TrilatConfig { weighted, ..cfg(Solver::Lbfgs) }).unwrap();
        for s in [Solver::GaussNewton, Solver::LevenbergMarquardt] {
            let fix = solve(&obs, &TrilatConfig { weighted, ..cfg(s) }).unwrap();
            prop_assert!(
                fix.position.distance(&reference.position) < 1e-5,
                "{s}: {:?} vs lbfgs {:?}", fix.position, reference.position
            );
            prop_assert!(fix.converged);
            // The same point gives the same error estimate.
            prop_assert!((fix.covariance.xx - reference.covariance.xx).abs() <= 1e-4 * reference.covariance.xx);
        }
    }

    /// Whatever finite input comes in, the result is an error or a fix
    /// without NaN or infinity.
    #[test]
    fn fix_is_never_non_finite(
        pts in proptest::collection::vec((-1e4..1e4f64, -1e4..1e4f64, 0.0..1e4f64, 1e-3..1e3f64), 0..8),
        solver_index in 0usize..4, weighted: bool,
    ) {
        let obs: Vec<RangeObs> =
            pts.iter().map(|&(x, y, r, s)| RangeObs::new(Point2::new(x, y), r, s).unwrap()).collect();
        let cfg = TrilatConfig { weighted, ..TrilatConfig::new(Solver::ALL[solver_index]) };
        if let Ok(fix) = solve(&obs, &cfg) {
            prop_assert!(fix.position.is_finite());
            prop_assert!(fix.covariance.xx.is_finite() && fix.covariance.yy.is_finite() && fix.covariance.xy.is_finite());
            prop_assert!(fix.covariance.xx > 0.0 && fix.covariance.yy > 0.0);
            prop_assert!(fix.residual_rms_m.is_finite());
        }
    }
}

fn room() -> Vec<Point2> {
    vec![Point2::new(0.0, 0.0), Point2::new(6.0, 0.0), Point2::new(6.0, 5.0), Point2::new(0.0, 5.0)]
}

#[test]
fn two_beacons_give_too_few_beacons() {
    let obs = exact_obs(&room()[..2], Point2::new(2.0, 2.0));
    for s in Solver::ALL {
        assert_eq!(solve(&obs, &cfg(s)), Err(NoFix::TooFewBeacons { have: 2, need: 3 }));
    }
    let four = exact_obs(&room(), Point2::new(2.0, 2.0));
    let strict = TrilatConfig { min_beacons: 5, ..cfg(Solver::GaussNewton) };
    assert_eq!(solve(&four, &strict), Err(NoFix::TooFewBeacons { have: 4, need: 5 }));
}

#[test]
fn collinear_beacons_give_collinear() {
    let line = [Point2::new(0.0, 0.0), Point2::new(2.0, 1.0), Point2::new(6.0, 3.0), Point2::new(9.0, 4.5)];
    let obs = exact_obs(&line, Point2::new(3.0, 4.0));
    for s in Solver::ALL {
        assert_eq!(solve(&obs, &cfg(s)), Err(NoFix::Collinear), "{s}");
    }
}

#[test]
fn nan_range_gives_non_finite_input() {
    let mut obs = exact_obs(&room(), Point2::new(2.0, 2.0));
    obs[1].range_m = f64::NAN;
    for s in Solver::ALL {
        assert_eq!(solve(&obs, &cfg(s)), Err(NoFix::NonFiniteInput), "{s}");
    }
}

#[test]
fn infinite_beacon_position_gives_non_finite_input() {
    let mut obs = exact_obs(&room(), Point2::new(2.0, 2.0));
    obs[3].beacon.y = f64::INFINITY;
    for s in Solver::ALL {
        assert_eq!(solve(&obs, &cfg(s)), Err(NoFix::NonFiniteInput), "{s}");
    }
}

#[test]
fn zero_sigma_gives_invalid_input() {
    let mut obs = exact_obs(&room(), Point2::new(2.0, 2.0));
    obs[0].sigma_m = 0.0;
    for s in Solver::ALL {
        assert_eq!(solve(&obs, &cfg(s)), Err(NoFix::InvalidInput { index: 0, why: "sigma_m must be > 0" }), "{s}");
    }
}

#[test]
fn far_away_solution_is_flagged_outside_area() {
    let far = Point2::new(40.0, -25.0);
    let obs = exact_obs(&room(), far);
    for s in Solver::ALL {
        let fix = solve(&obs, &cfg(s)).unwrap();
        assert!(fix.outside_area, "{s}");
        assert!(fix.position.distance(&far) < 1e-5, "{s}: {:?}", fix.position);
    }
    // Just inside the margin is not flagged.
    let near = Point2::new(7.5, 2.0);
    let fix = solve(&exact_obs(&room(), near), &cfg(Solver::GaussNewton)).unwrap();
    assert!(!fix.outside_area);
}

#[test]
fn same_input_gives_same_fix() {
    let mut rng = seeded_rng(7);
    let obs: Vec<RangeObs> = room()
        .iter()
        .map(|b| {
            let noise: f64 = rng.sample(StandardNormal);
            RangeObs::new(*b, b.distance(&Point2::new(2.0, 3.0)) + 0.3 * noise, 0.3).unwrap()
        })
        .collect();
    for s in Solver::ALL {
        assert_eq!(solve(&obs, &cfg(s)), solve(&obs, &cfg(s)));
    }
}

/// Noisy observations drawn the way the noisy-agreement property draws them.
fn noisy_obs(beacons: &[Point2], truth: Point2, seed: u64) -> Vec<RangeObs> {
    let mut rng = seeded_rng(seed);
    beacons
        .iter()
        .map(|b| {
            let sigma = rng.random_range(0.05..0.4);
            let noise: f64 = rng.sample(StandardNormal);
            RangeObs::new(*b, (b.distance(&truth) + sigma * noise).max(0.0), sigma).unwrap()
        })
        .collect()
}

/// Regression: plain Gauss-Newton overshot back and forth when a range to a
/// nearby beacon (1.08 m) disagreed with the others, and used all 200
/// iterations without converging; the parabolic step control fixes it.
#[test]
fn r_gauss_newton_overshoots_next_to_a_beacon() {
    let beacons = [
        Point2::new(11.660410008786446, 13.00898782550657),
        Point2::new(13.251941969926676, 7.270436268922676),
        Point2::new(17.70990811034977, 5.995305801234821),
    ];
    let obs = noisy_obs(&beacons, Point2::new(12.400400123324305, 12.062949953218448), 155926642954749599);
    let gn = solve(&obs, &cfg(Solver::GaussNewton)).unwrap();
    let lm = solve(&obs, &cfg(Solver::LevenbergMarquardt)).unwrap();
    assert!(gn.converged && gn.iterations < 20, "{gn:?}");
    assert!(gn.position.distance(&lm.position) < 1e-7, "{gn:?} vs {lm:?}");
}

/// Regression: L-BFGS's first step (a unit step along the raw gradient)
/// jumped from a poor linearized start into another basin of the cost
/// (residual rms 0.93 m instead of 0.23 m); whitening by `J^T W J` fixes it.
#[test]
fn r_lbfgs_first_step_jumps_to_another_basin() {
    let beacons = [
        Point2::new(11.968043625333888, 5.3159515649370235),
        Point2::new(8.221455274149925, 14.902822737942342),
        Point2::new(16.482951899531265, 2.4562158421698133),
        Point2::new(9.118647101734716, 14.402582163859392),
    ];
    let obs = noisy_obs(&beacons, Point2::new(7.519727317665628, 10.1065180797414), 13534434814450052488);
    let unweighted = |s| TrilatConfig { weighted: false, ..cfg(s) };
    let lbfgs = solve(&obs, &unweighted(Solver::Lbfgs)).unwrap();
    let gn = solve(&obs, &unweighted(Solver::GaussNewton)).unwrap();
    assert!(lbfgs.position.distance(&gn.position) < 1e-6, "{lbfgs:?} vs {gn:?}");
    assert!(lbfgs.residual_rms_m < 0.3, "{lbfgs:?}");
}

/// Regression: on this wildly inconsistent input the More-Thuente line
/// search cycled forever (argmin's line-search executor has no iteration
/// limit, argmin issue #497). A coarser bracket tolerance and an evaluation
/// budget make every L-BFGS solve end; whatever it returns must be finite.
#[test]
fn r_lbfgs_line_search_never_ends() {
    let obs = [
        RangeObs::new(Point2::new(4736.469481283959, 6071.748773002721), 867.4360598704967, 807.8465792485536),
        RangeObs::new(Point2::new(1480.046039593899, -4076.7021316619002), 15.836633947208245, 6.037111721742303),
        RangeObs::new(Point2::new(-5425.869164335806, 7433.18182479548), 5728.305014082475, 152.3215207256721),
        RangeObs::new(Point2::new(-4347.616602952993, 8469.959009956008), 849.1782532626013, 455.03969491310573),
    ]
    .map(Result::unwrap);
    let cfg = TrilatConfig { weighted: false, ..TrilatConfig::new(Solver::Lbfgs) };
    match solve(&obs, &cfg) {
        Ok(fix) => {
            assert!(fix.position.is_finite() && fix.covariance.xx.is_finite(), "{fix:?}");
            assert!(fix.iterations <= cfg.max_iterations);
        }
        Err(e) => assert_eq!(e, NoFix::Diverged),
    }
}
