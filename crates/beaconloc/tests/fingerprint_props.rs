//! Fingerprinting: radio-map construction and k-nearest-neighbour fixes.

use beaconloc::fix::fingerprint::{locate, KnnConfig, RadioMap, WEIGHT_EPS_DB};
use beaconloc::{seeded_rng, Error, FingerprintRow, PathLossModel, Point2};
use proptest::prelude::*;
use rand::Rng;

/// A 5 x 5 grid, 1 m apart, with 3 beacons at the corners, RSSI from a
/// path-loss model.
fn grid_map() -> (RadioMap, Vec<Point2>) {
    let beacons = [Point2::new(-1.0, -1.0), Point2::new(5.0, -1.0), Point2::new(2.0, 5.0)];
    let model = PathLossModel::new(-59.0, 2.0).unwrap();
    let mut points = Vec::new();
    let mut rssi = Vec::new();
    for y in 0..5 {
        for x in 0..5 {
            let p = Point2::new(x as f64, y as f64);
            points.push(p);
            rssi.extend(beacons.iter().map(|b| Some(model.rssi_at(b.distance(&p)))));
        }
    }
    (RadioMap::from_vectors(points.clone(), rssi, 3).unwrap(), points)
}

fn cfg(k: usize) -> KnnConfig {
    KnnConfig { k, ..KnnConfig::default() }
}

#[test]
fn query_equal_to_reference_returns_that_point() {
    let (map, points) = grid_map();
    for (i, p) in points.iter().enumerate() {
        let fix = locate(&map, map.vector(i), &cfg(1), None).unwrap();
        assert_eq!(fix.position, *p);
        assert_eq!(fix.neighbours, vec![(i, 0.0)]);
        assert_eq!(fix.spread_m, 0.0);
    }
}

#[test]
fn weighted_equals_unweighted_when_distances_are_equal() {
    // Two points whose vectors are symmetric about the query.
    let map = RadioMap::from_vectors(
        vec![Point2::new(0.0, 0.0), Point2::new(2.0, 4.0), Point2::new(50.0, 50.0)],
        vec![Some(-60.0), Some(-70.0), Some(-64.0), Some(-66.0), Some(-95.0), Some(-95.0)],
        2,
    )
    .unwrap();
    let q = [Some(-62.0), Some(-68.0)];
    let plain = locate(&map, &q, &cfg(2), None).unwrap();
    let weighted = locate(&map, &q, &KnnConfig { weighted: true, ..cfg(2) }, None).unwrap();
    assert_eq!(plain.neighbours[0].1, plain.neighbours[1].1);
    assert_eq!(plain.position, Point2::new(1.0, 2.0));
    assert!((weighted.position.x - 1.0).abs() < 1e-12 && (weighted.position.y - 2.0).abs() < 1e-12);
    assert!((plain.spread_m - 5f64.sqrt()).abs() < 1e-12);
}

#[test]
fn weighting_pulls_towards_the_closer_neighbour() {
    let (map, points) = grid_map();
    // Between points 12 (2, 2) and 13 (3, 2), nearer 12.
    let q: Vec<Option<f64>> =
        map.vector(12).iter().zip(map.vector(13)).map(|(a, b)| Some(0.8 * a.unwrap() + 0.2 * b.unwrap())).collect();
    let plain = locate(&map, &q, &cfg(3), None).unwrap();
    let weighted = locate(&map, &q, &KnnConfig { weighted: true, ..cfg(3) }, None).unwrap();
    assert_eq!(plain.neighbours[0].0, 12);
    // Plain: the centroid of 11, 12, 13 is 12 itself.
    assert_eq!(plain.neighbours.iter().map(|n| n.0).collect::<Vec<_>>(), vec![12, 13, 11]);
    assert_eq!(plain.position, points[12]);
    // Weighted: 13 outweighs 11, so the fix moves towards 13, by the
    // documented weights 1 / (d + eps).
    let w: Vec<f64> = weighted.neighbours.iter().map(|n| 1.0 / (n.1 + WEIGHT_EPS_DB)).collect();
    let x = weighted.neighbours.iter().zip(&w).map(|(n, w)| w * points[n.0].x).sum::<f64>() / w.iter().sum::<f64>();
    assert!(weighted.position.x > 2.0);
    assert!((weighted.position.x - x).abs() < 1e-12 && weighted.position.y == 2.0);
    assert!(weighted.spread_m < plain.spread_m);
}

#[test]
fn ties_go_to_the_lower_index() {
    let map = RadioMap::from_vectors(
        vec![Point2::new(0.0, 0.0), Point2::new(1.0, 0.0), Point2::new(2.0, 0.0), Point2::new(3.0, 0.0)],
        vec![Some(-70.0), Some(-60.0), Some(-50.0), Some(-60.0)],
        1,
    )
    .unwrap();
    let fix = locate(&map, &[Some(-60.0)], &cfg(1), None).unwrap();
    assert_eq!(fix.neighbours, vec![(1, 0.0)]);
    let fix = locate(&map, &[Some(-60.0)], &cfg(3), None).unwrap();
    assert_eq!(fix.neighbours.iter().map(|n| n.0).collect::<Vec<_>>(), vec![1, 3, 0]);
}

#[test]
fn search_radius_excludes_far_points() {
    // Point 0 (far away) has exactly the query's vector; point 1, near the
    // previous fix, is the next best.
    let map = RadioMap::from_vectors(
        vec![Point2::new(20.0, 0.0), Point2::new(1.0, 0.0), Point2::new(0.0, 1.0)],
        vec![Some(-60.0), Some(-63.0), Some(-70.0)],
        1,
    )
    .unwrap();
    let q = [Some(-60.0)];
    let near = KnnConfig { search_radius_m: Some(3.0), ..cfg(1) };
    assert_eq!(locate(&map, &q, &cfg(1), Some(Point2::new(0.0, 0.0))).unwrap().neighbours[0].0, 0);
    assert_eq!(locate(&map, &q, &near, Some(Point2::new(0.0, 0.0))).unwrap().neighbours[0].0, 1);
    // k larger than the candidates inside: only those are used.
    let fix = locate(&map, &q, &KnnConfig { k: 3, ..near }, Some(Point2::new(0.0, 0.0))).unwrap();
    assert_eq!(fix.neighbours.len(), 2);
    // No previous fix: no restriction.
    assert_eq!(locate(&map, &q, &near, None).unwrap().neighbours[0].0, 0);
    // Nothing inside the radius: fall back to all points.
    assert_eq!(locate(&map, &q, &near, Some(Point2::new(-100.0, 0.0))).unwrap().neighbours[0].0, 0);
}

#[test]
fn missing_values_use_missing_dbm_on_both_sides() {
    let map = RadioMap::from_vectors(
        vec![Point2::new(0.0, 0.0), Point2::new(1.0, 0.0)],
        vec![Some(-60.0), None, Some(-60.0), Some(-80.0)],
        2,
    )
    .unwrap();
    // Beacon 1 unheard: matches point 0, where it was not heard either.
    let fix = locate(&map, &[Some(-60.0), None], &cfg(1), None).unwrap();
    assert_eq!(fix.neighbours, vec![(0, 0.0)]);
    assert_eq!(locate(&map, &[Some(-60.0), None], &cfg(2), None).unwrap().neighbours[1], (1, 20.0));
    // Heard at -85 dBm: closer to point 1 (5 dB) than to "missing" (15 dB).
    let fix = locate(&map, &[Some(-60.0), Some(-85.0)], &cfg(1), None).unwrap();
    assert_eq!(fix.neighbours, vec![(1, 5.0)]);
    // With missing at -90 dBm, point 0 is closer (5 dB vs 5 dB tie goes to 0).
    let cfg90 = KnnConfig { missing_dbm: -90.0, ..cfg(1) };
    let fix = locate(&map, &[Some(-60.0), Some(-85.0)], &cfg90, None).unwrap();
    assert_eq!(fix.neighbours, vec![(0, 5.0)]);
}

#[test]
fn errors_on_bad_input() {
    let (map, _) = grid_map();
    let q = map.vector(0).to_vec();
    assert!(matches!(locate(&map, &q[..2], &cfg(1), None), Err(Error::InvalidParameter { name: "observed", .. })));
    assert!(matches!(locate(&map, &q, &cfg(0), None), Err(Error::InvalidParameter { name: "k", .. })));
    assert_eq!(locate(&map, &[Some(f64::NAN), None, None], &cfg(1), None), Err(Error::NonFinite("observed rssi")));
    assert!(locate(&map, &q, &KnnConfig { missing_dbm: f64::NAN, ..cfg(1) }, None).is_err());
    assert!(locate(&map, &q, &KnnConfig { search_radius_m: Some(0.0), ..cfg(1) }, None).is_err());
    assert!(locate(&map, &q, &cfg(1), Some(Point2::new(f64::NAN, 0.0))).is_err());
    assert!(matches!(
        locate(&map, &[Some(-60.0), None, None], &KnnConfig { min_beacons: 2, ..cfg(1) }, None),
        Err(Error::NotEnoughData(_))
    ));
    assert!(locate(&map, &[None, None, None], &KnnConfig { min_beacons: 0, ..cfg(1) }, None).is_ok());
}

#[test]
fn from_rows_averages_and_validates() {
    let row = |x: f64, y: f64, beacon: usize, rssi_dbm: f64| FingerprintRow { x_m: x, y_m: y, beacon, rssi_dbm };
    let rows = [
        row(1.0, 2.0, 0, -60.0),
        row(3.0, 0.0, 1, -75.0),
        row(1.0 + 2e-7, 2.0, 0, -70.0),
        row(1.0, 2.0, 1, -80.0),
        row(1.0, 2.0 - 3e-7, 1, -81.0),
    ];
    let map = RadioMap::from_rows(&rows, 2).unwrap();
    assert_eq!(map.n_points(), 2);
    assert_eq!(map.points()[0], Point2::new(1.0, 2.0));
    assert_eq!(map.vector(0), &[Some(-65.0), Some(-80.5)]);
    assert_eq!(map.vector(1), &[None, Some(-75.0)]);
    assert!(matches!(RadioMap::from_rows(&[], 2), Err(Error::NotEnoughData(_))));
    assert!(RadioMap::from_rows(&rows, 0).is_err());
    assert!(RadioMap::from_rows(&rows, 1).is_err(), "beacon 1 out of range");
    assert!(RadioMap::from_rows(&[row(f64::INFINITY, 0.0, 0, -60.0)], 1).is_err());
    assert!(RadioMap::from_rows(&[row(0.0, 0.0, 0, f64::NAN)], 1).is_err());
    assert!(RadioMap::from_vectors(vec![Point2::new(0.0, 0.0)], vec![Some(-60.0)], 2).is_err());
    assert!(RadioMap::from_vectors(vec![], vec![], 2).is_err());
}

/// Reference brute force in f64 over Option values.
fn naive_knn(map: &RadioMap, q: &[Option<f64>], k: usize, missing: f64) -> Vec<usize> {
    let mut d: Vec<(f64, usize)> = (0..map.n_points())
        .map(|i| {
            let s: f64 = map
                .vector(i)
                .iter()
                .zip(q)
                .map(|(r, o)| (r.unwrap_or(missing) - o.unwrap_or(missing)).powi(2))
                .sum();
            (s, i)
        })
        .collect();
    d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    d.into_iter().take(k).map(|x| x.1).collect()
}

proptest! {
    #[test]
    fn matches_naive_search(seed in 0u64..500, n in 1usize..700, k in 1usize..8, missing_pct in 0u32..40) {
        // Integer-dBm values (as BLE reports them) keep f32 ranking exact.
        let mut rng = seeded_rng(seed);
        let nb = 4;
        let points: Vec<Point2> = (0..n).map(|_| Point2::new(rng.random_range(0.0..20.0), rng.random_range(0.0..20.0))).collect();
        let rssi: Vec<Option<f64>> = (0..n * nb)
            .map(|_| (rng.random_range(0..100) >= missing_pct).then(|| rng.random_range(-99i32..-40) as f64))
            .collect();
        let map = RadioMap::from_vectors(points.clone(), rssi, nb).unwrap();
        let q: Vec<Option<f64>> = (0..nb).map(|_| (rng.random_range(0..100) >= missing_pct).then(|| rng.random_range(-99i32..-40) as f64)).collect();
        let fix = locate(&map, &q, &KnnConfig { min_beacons: 0, ..cfg(k) }, None).unwrap();
        let expect = naive_knn(&map, &q, k, -100.0);
        let got: Vec<usize> = fix.neighbours.iter().map(|n| n.0).collect();
        prop_assert_eq!(&got, &expect);
        let (sx, sy) = expect.iter().fold((0.0, 0.0), |(sx, sy), &i| (sx + points[i].x, sy + points[i].y));
        let kk = expect.len() as f64;
        prop_assert!((fix.position.x - sx / kk).abs() < 1e-9 && (fix.position.y - sy / kk).abs() < 1e-9);
        prop_assert!(fix.spread_m >= 0.0 && fix.spread_m.is_finite());
    }

    #[test]
    fn radius_search_matches_naive_search_inside_the_radius(
        seed in 0u64..500, n in 1usize..700, k in 1usize..6, radius in 0.5f64..8.0,
    ) {
        let mut rng = seeded_rng(seed);
        let nb = 3;
        let points: Vec<Point2> = (0..n).map(|_| Point2::new(rng.random_range(0.0..20.0), rng.random_range(0.0..20.0))).collect();
        let rssi: Vec<Option<f64>> = (0..n * nb)
            .map(|_| (rng.random_range(0..100) >= 10).then(|| rng.random_range(-99i32..-40) as f64))
            .collect();
        let map = RadioMap::from_vectors(points.clone(), rssi.clone(), nb).unwrap();
        let q: Vec<Option<f64>> = (0..nb).map(|_| Some(rng.random_range(-99i32..-40) as f64)).collect();
        let centre = Point2::new(rng.random_range(0.0..20.0), rng.random_range(0.0..20.0));
        let cfg = KnnConfig { k, search_radius_m: Some(radius), min_beacons: 0, ..KnnConfig::default() };
        let fix = locate(&map, &q, &cfg, Some(centre)).unwrap();
        let inside: Vec<usize> = (0..n).filter(|&i| points[i].distance(&centre) <= radius).collect();
        let expect: Vec<usize> = if inside.is_empty() {
            naive_knn(&map, &q, k, -100.0)
        } else {
            let sub_points: Vec<Point2> = inside.iter().map(|&i| points[i]).collect();
            let sub_rssi: Vec<Option<f64>> = inside.iter().flat_map(|&i| rssi[i * nb..(i + 1) * nb].to_vec()).collect();
            let sub = RadioMap::from_vectors(sub_points, sub_rssi, nb).unwrap();
            naive_knn(&sub, &q, k, -100.0).into_iter().map(|s| inside[s]).collect()
        };
        let got: Vec<usize> = fix.neighbours.iter().map(|n| n.0).collect();
        prop_assert_eq!(got, expect);
    }

    #[test]
    fn fix_lies_in_the_neighbours_bounding_box(seed in 0u64..500, weighted in any::<bool>()) {
        let (map, points) = grid_map();
        let mut rng = seeded_rng(seed);
        let q: Vec<Option<f64>> = (0..3).map(|_| Some(rng.random_range(-80.0..-55.0))).collect();
        let fix = locate(&map, &q, &KnnConfig { k: 4, weighted, ..KnnConfig::default() }, None).unwrap();
        let xs = fix.neighbours.iter().map(|n| points[n.0].x);
        let (lo, hi) = xs.clone().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x), h.max(x)));
        prop_assert!(fix.position.x >= lo - 1e-12 && fix.position.x <= hi + 1e-12);
    }
}
