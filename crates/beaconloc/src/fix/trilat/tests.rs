use super::*;
use proptest::prelude::*;

fn square() -> [Point2; 4] {
    [Point2::new(0.0, 0.0), Point2::new(10.0, 0.0), Point2::new(10.0, 8.0), Point2::new(0.0, 8.0)]
}

fn exact(beacons: &[Point2], truth: Point2, sigma: f64) -> Vec<RangeObs> {
    beacons.iter().map(|b| RangeObs::new(*b, b.distance(&truth), sigma).unwrap()).collect()
}

fn tight(solver: Solver) -> TrilatConfig {
    TrilatConfig { tolerance_m: 1e-10, ..TrilatConfig::new(solver) }
}

#[test]
fn solver_names_round_trip() {
    for s in Solver::ALL {
        assert_eq!(s.to_string().parse::<Solver>().unwrap(), s);
    }
    assert_eq!("GN".parse::<Solver>().unwrap(), Solver::GaussNewton);
    assert_eq!("lm".parse::<Solver>().unwrap(), Solver::LevenbergMarquardt);
}

#[test]
fn unknown_solver_lists_valid_names() {
    match "newton-raphson".parse::<Solver>() {
        Err(Error::UnknownChoice { kind, given, valid }) => {
            assert_eq!(kind, "solver");
            assert_eq!(given, "newton-raphson");
            for s in Solver::ALL {
                assert!(valid.contains(s.name()), "{valid} lacks {s}");
            }
        }
        other => panic!("expected UnknownChoice, got {other:?}"),
    }
}

#[test]
fn config_validation_rejects_each_bad_field() {
    let ok = TrilatConfig::new(Solver::GaussNewton);
    assert_eq!(ok.validate(), Ok(()));
    let bad = [
        TrilatConfig { max_iterations: 0, ..ok },
        TrilatConfig { tolerance_m: 0.0, ..ok },
        TrilatConfig { tolerance_m: f64::NAN, ..ok },
        TrilatConfig { min_beacons: 2, ..ok },
        TrilatConfig { area_margin_m: -1.0, ..ok },
        TrilatConfig { receiver_z_m: Some(f64::INFINITY), ..ok },
    ];
    let obs = exact(&square(), Point2::new(3.0, 4.0), 0.3);
    for cfg in bad {
        assert!(cfg.validate().is_err(), "{cfg:?}");
        assert!(matches!(solve(&obs, &cfg), Err(NoFix::InvalidConfig(_))), "{cfg:?}");
    }
}

#[test]
fn range_obs_constructor_validates() {
    let b = Point2::new(1.0, 2.0);
    assert!(RangeObs::new(b, 3.0, 0.5).is_ok());
    assert!(RangeObs::new(b, -1.0, 0.5).is_err());
    assert!(RangeObs::new(b, 3.0, 0.0).is_err());
    assert!(RangeObs::new(Point2::new(f64::NAN, 0.0), 3.0, 0.5).is_err());
    assert!(RangeObs::new(b, 3.0, 0.5).unwrap().with_height(f64::NAN).is_err());
    assert_eq!(RangeObs::new(b, 3.0, 0.5).unwrap().with_height(2.5).unwrap().beacon_z_m, Some(2.5));
}

#[test]
fn every_solver_recovers_exact_position() {
    let truth = Point2::new(3.2, 5.9);
    for n in 3..=4 {
        let obs = exact(&square()[..n], truth, 0.4);
        for s in Solver::ALL {
            let fix = solve(&obs, &tight(s)).unwrap();
            assert!(fix.position.distance(&truth) < 1e-7, "{s} n={n}: {:?}", fix.position);
            assert!(fix.residual_rms_m < 1e-7);
            assert!(fix.converged);
            assert_eq!(fix.beacons_used, n);
            assert!(!fix.outside_area);
        }
    }
}

#[test]
fn slant_ranges_are_projected_to_the_floor() {
    assert_eq!(project_range(5.0, 0.1, 3.0).0, 4.0);
    assert_eq!(project_range(5.0, 0.1, -3.0).0, 4.0);
    // A slant range shorter than the height difference projects to 0.
    assert_eq!(project_range(2.0, 0.1, 3.0).0, 0.0);
    // Without a height difference nothing changes, sigma included.
    assert_eq!(project_range(5.0, 0.1, 0.0), (5.0, 0.1));
    // Near the vertical the horizontal sigma grows but stays finite.
    let (_, s) = project_range(3.0, 0.1, 3.0);
    assert!(s > 0.1 && s.is_finite());
    assert_eq!(project_range(0.0, 0.1, 1.0), (0.0, 0.1));

    let truth = Point2::new(6.5, 2.5);
    let (rz, heights) = (0.4, [0.5, 3.0, 1.0, 2.8]);
    let obs: Vec<RangeObs> = square()
        .iter()
        .zip(heights)
        .map(|(b, z)| {
            let slant = b.distance(&truth).hypot(z - rz);
            RangeObs::new(*b, slant, 0.3).unwrap().with_height(z).unwrap()
        })
        .collect();
    for s in Solver::ALL {
        let cfg = TrilatConfig { receiver_z_m: Some(rz), ..tight(s) };
        let fix = solve(&obs, &cfg).unwrap();
        assert!(fix.position.distance(&truth) < 1e-7, "{s}: {:?}", fix.position);
        // Ignoring the heights treats slant ranges as horizontal: wrong fix.
        let flat = solve(&obs, &tight(s)).unwrap();
        assert!(flat.position.distance(&truth) > 0.1, "{s}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { rng_seed: proptest::test_runner::RngSeed::Fixed(0x3a7), ..ProptestConfig::default() })]

    #[test]
    fn jacobian_matches_finite_differences(
        bx in -20.0..20.0f64, by in -20.0..20.0f64, r in 0.0..30.0f64,
        px in -20.0..20.0f64, py in -20.0..20.0f64,
    ) {
        let m = Meas { x: bx, y: by, r, var: 1.0, w: 1.0 };
        let p = Point2::new(px, py);
        prop_assume!(p.distance(&Point2::new(bx, by)) > 1e-2);
        let (_, ux, uy) = Model::residual(&m, p);
        let h = 1e-6;
        let f = |q: Point2| Model::residual(&m, q).0;
        let jx = (f(Point2::new(px + h, py)) - f(Point2::new(px - h, py))) / (2.0 * h);
        let jy = (f(Point2::new(px, py + h)) - f(Point2::new(px, py - h))) / (2.0 * h);
        prop_assert!((jx - (-ux)).abs() < 1e-6, "{jx} vs {}", -ux);
        prop_assert!((jy - (-uy)).abs() < 1e-6, "{jy} vs {}", -uy);
    }

    #[test]
    fn gradient_matches_finite_differences_of_the_cost(
        px in -5.0..15.0f64, py in -5.0..15.0f64,
        r in proptest::collection::vec(0.5..15.0f64, 4),
        s in proptest::collection::vec(0.05..2.0f64, 4),
        weighted: bool,
    ) {
        let obs: Vec<RangeObs> =
            square().iter().zip(&r).zip(&s).map(|((b, r), s)| RangeObs::new(*b, *r, *s).unwrap()).collect();
        let model = Model { obs: &obs, receiver_z_m: None, weighted };
        let p = Point2::new(px, py);
        prop_assume!(square().iter().all(|b| b.distance(&p) > 1e-2));
        let ne = model.normal(p);
        let h = 1e-6;
        let gx = (model.cost(Point2::new(px + h, py)) - model.cost(Point2::new(px - h, py))) / (2.0 * h);
        let gy = (model.cost(Point2::new(px, py + h)) - model.cost(Point2::new(px, py - h))) / (2.0 * h);
        let scale = 1.0 + ne.cost;
        prop_assert!((gx - 2.0 * ne.gx).abs() < 1e-5 * scale, "{gx} vs {}", 2.0 * ne.gx);
        prop_assert!((gy - 2.0 * ne.gy).abs() < 1e-5 * scale, "{gy} vs {}", 2.0 * ne.gy);
        prop_assert!((ne.cost - model.cost(p)).abs() <= 1e-12 * scale);
    }
}

#[test]
fn weighted_centroid_weighs_by_inverse_variance() {
    let b = square();
    let obs = [
        RangeObs::new(b[0], 1.0, 1.0).unwrap(),
        RangeObs::new(b[1], 1.0, 0.5).unwrap(),
        RangeObs::new(b[2], 1.0, 1.0).unwrap(),
    ];
    let model = Model { obs: &obs, receiver_z_m: None, weighted: true };
    let c = model.weighted_centroid();
    // Weights 1, 4, 1.
    assert!((c.x - 50.0 / 6.0).abs() < 1e-12 && (c.y - 8.0 / 6.0).abs() < 1e-12, "{c:?}");
}

#[test]
fn linear_solution_is_the_least_squares_one_for_many_beacons() {
    // With inconsistent ranges, the normal-equation solution must make the
    // differenced residuals orthogonal to the columns of A.
    let b = square();
    let r = [6.0, 7.5, 6.2, 5.1];
    let obs: Vec<RangeObs> = b.iter().zip(r).map(|(b, r)| RangeObs::new(*b, r, 1.0).unwrap()).collect();
    let model = Model { obs: &obs, receiver_z_m: None, weighted: false };
    let p = linear::solve(&model).unwrap();
    let (mut ox, mut oy) = (0.0, 0.0);
    for i in 1..4 {
        let (ax, ay) = (b[i].x - b[0].x, b[i].y - b[0].y);
        let c = 0.5 * (ax * ax + ay * ay + r[0] * r[0] - r[i] * r[i]);
        let e = ax * (p.x - b[0].x) + ay * (p.y - b[0].y) - c;
        ox += ax * e;
        oy += ay * e;
    }
    assert!(ox.abs() < 1e-9 && oy.abs() < 1e-9, "{ox} {oy}");
}

#[test]
fn gauss_newton_recovers_from_a_poor_start_by_step_halving() {
    let truth = Point2::new(7.0, 6.0);
    let obs = exact(&square(), truth, 0.2);
    for s in [Solver::GaussNewton, Solver::LevenbergMarquardt, Solver::Lbfgs] {
        let fix = solve_from(&obs, &tight(s), Point2::new(-3.0, 14.0)).unwrap();
        assert!(fix.position.distance(&truth) < 1e-6, "{s}: {:?}", fix.position);
        assert!(fix.iterations >= 2, "{s}: {}", fix.iterations);
    }
}

#[test]
fn iteration_limit_is_reported_as_not_converged() {
    let truth = Point2::new(7.0, 6.0);
    let obs = exact(&square(), truth, 0.2);
    for s in [Solver::GaussNewton, Solver::LevenbergMarquardt, Solver::Lbfgs] {
        let cfg = TrilatConfig { max_iterations: 1, ..tight(s) };
        let fix = solve_from(&obs, &cfg, Point2::new(-30.0, 40.0)).unwrap();
        assert!(!fix.converged, "{s}");
        assert_eq!(fix.iterations, 1, "{s}");
    }
}

#[test]
fn non_finite_start_is_rejected() {
    let obs = exact(&square(), Point2::new(1.0, 1.0), 0.2);
    let cfg = TrilatConfig::new(Solver::GaussNewton);
    assert_eq!(solve_from(&obs, &cfg, Point2::new(f64::NAN, 0.0)), Err(NoFix::NonFiniteInput));
}

#[test]
fn negative_range_and_nan_height_are_rejected() {
    let mut obs = exact(&square(), Point2::new(1.0, 1.0), 0.2);
    obs[2].range_m = -0.1;
    let cfg = TrilatConfig::new(Solver::GaussNewton);
    assert!(matches!(solve(&obs, &cfg), Err(NoFix::InvalidInput { index: 2, .. })));
    let mut obs = exact(&square(), Point2::new(1.0, 1.0), 0.2);
    obs[1].beacon_z_m = Some(f64::NAN);
    assert_eq!(solve(&obs, &cfg), Err(NoFix::NonFiniteInput));
}

#[test]
fn coincident_beacons_are_collinear() {
    let b = Point2::new(4.0, 4.0);
    let obs = [RangeObs::new(b, 1.0, 0.1).unwrap(); 4];
    assert_eq!(solve(&obs, &TrilatConfig::new(Solver::Linear)), Err(NoFix::Collinear));
}

#[test]
fn collinearity_test_is_not_fooled_by_far_map_coordinates() {
    let off = Point2::new(1e6, -2e6);
    let b: Vec<Point2> = square().iter().map(|p| Point2::new(p.x + off.x, p.y + off.y)).collect();
    let truth = Point2::new(off.x + 4.0, off.y + 3.0);
    let fix = solve(&exact(&b, truth, 0.2), &tight(Solver::GaussNewton)).unwrap();
    assert!(fix.position.distance(&truth) < 1e-6, "{:?}", fix.position);
    let line: Vec<Point2> = (0..4).map(|i| Point2::new(off.x + i as f64, off.y + 2.0 * i as f64)).collect();
    assert_eq!(solve(&exact(&line, truth, 0.2), &tight(Solver::GaussNewton)), Err(NoFix::Collinear));
}

#[test]
fn covariance_grows_when_ranges_disagree() {
    let truth = Point2::new(4.0, 3.0);
    let clean = exact(&square(), truth, 0.1);
    let mut noisy = clean.clone();
    for (o, e) in noisy.iter_mut().zip([0.8, -0.9, 0.7, -0.6]) {
        o.range_m += e;
    }
    for weighted in [true, false] {
        let cfg = TrilatConfig { weighted, ..TrilatConfig::new(Solver::GaussNewton) };
        let a = solve(&clean, &cfg).unwrap();
        let b = solve(&noisy, &cfg).unwrap();
        let (ta, tb) = (a.covariance.xx + a.covariance.yy, b.covariance.xx + b.covariance.yy);
        assert!(ta > 0.0, "exact ranges still carry their stated sigma");
        assert!(tb > 10.0 * ta, "weighted={weighted}: {ta} -> {tb}");
        assert!(b.residual_rms_m > 0.1);
        let (l1, l2) = b.covariance.eigenvalues();
        assert!(l1 >= l2 && l2 > 0.0);
    }
}

#[test]
fn covariance_matches_the_stated_sigma_for_a_symmetric_layout() {
    // Four beacons on a circle around the fix: J^T J = diag(2, 2), so with
    // weights 1 / sigma^2 the covariance is sigma^2 / 2 per axis.
    let sigma = 0.3;
    let truth = Point2::new(0.0, 0.0);
    let b = [Point2::new(5.0, 0.0), Point2::new(0.0, 5.0), Point2::new(-5.0, 0.0), Point2::new(0.0, -5.0)];
    let fix = solve(&exact(&b, truth, sigma), &TrilatConfig::new(Solver::GaussNewton)).unwrap();
    assert!((fix.covariance.xx - sigma * sigma / 2.0).abs() < 1e-12);
    assert!((fix.covariance.yy - sigma * sigma / 2.0).abs() < 1e-12);
    assert!(fix.covariance.xy.abs() < 1e-12);
}

#[test]
fn weighting_trusts_the_precise_ranges() {
    let truth = Point2::new(4.0, 3.0);
    let mut obs = exact(&square(), truth, 0.05);
    // One range far off but declared imprecise.
    obs[1].range_m += 3.0;
    obs[1].sigma_m = 10.0;
    let w = solve(&obs, &TrilatConfig::new(Solver::GaussNewton)).unwrap();
    let u = solve(&obs, &TrilatConfig { weighted: false, ..TrilatConfig::new(Solver::GaussNewton) }).unwrap();
    assert!(w.position.distance(&truth) < 0.1 * u.position.distance(&truth), "{:?} {:?}", w.position, u.position);
}

#[test]
fn position_solver_trait_matches_free_function() {
    let obs = exact(&square(), Point2::new(2.0, 7.0), 0.2);
    let cfg = TrilatConfig::new(Solver::LevenbergMarquardt);
    let dynamic: &dyn PositionSolver = &cfg;
    assert_eq!(dynamic.solve(&obs), solve(&obs, &cfg));
}

#[test]
fn no_fix_reasons_read_well() {
    assert_eq!(NoFix::TooFewBeacons { have: 2, need: 3 }.to_string(), "too few beacons in range: have 2, need 3");
    assert!(NoFix::Collinear.to_string().contains("collinear"));
}
