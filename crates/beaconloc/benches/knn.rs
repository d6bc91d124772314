//! k-nearest-neighbour fingerprinting throughput: queries per second against
//! 1e3, 1e4 and 1e5 reference points, 5 beacons, k = 3 (the scipy cKDTree
//! peer in /work/shared/peers reaches 8147 queries/s at 1e5 points).
//!
//! The radio map is a square floor with 5 beacons and log-distance RSSI plus
//! fixed per-point shadowing, so neighbours are spatially coherent as in a
//! real survey; queries are the RSSI at random positions plus noise.

use beaconloc::fix::fingerprint::{locate, KnnConfig, RadioMap};
use beaconloc::{seeded_rng, PathLossModel, Point2};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use std::hint::black_box;

const N_BEACONS: usize = 5;
const SIDE_M: f64 = 50.0;

fn beacons() -> [Point2; N_BEACONS] {
    [
        Point2::new(0.0, 0.0),
        Point2::new(SIDE_M, 0.0),
        Point2::new(0.0, SIDE_M),
        Point2::new(SIDE_M, SIDE_M),
        Point2::new(SIDE_M / 2.0, SIDE_M / 2.0),
    ]
}

fn rssi_vector<R: Rng + ?Sized>(p: Point2, rng: &mut R, sigma_db: f64) -> Vec<Option<f64>> {
    let model = PathLossModel::new(-59.0, 2.2).unwrap();
    let noise = Normal::new(0.0, sigma_db).unwrap();
    beacons().iter().map(|b| Some(model.rssi_at(b.distance(&p)) + noise.sample(rng))).collect()
}

fn map_of(n: usize) -> RadioMap {
    let mut rng = seeded_rng(n as u64);
    let mut points = Vec::with_capacity(n);
    let mut rssi = Vec::with_capacity(n * N_BEACONS);
    for _ in 0..n {
        let p = Point2::new(rng.random_range(0.0..SIDE_M), rng.random_range(0.0..SIDE_M));
        rssi.extend(rssi_vector(p, &mut rng, 2.0));
        points.push(p);
    }
    RadioMap::from_vectors(points, rssi, N_BEACONS).unwrap()
}

fn bench_knn(c: &mut Criterion) {
    let mut group = c.benchmark_group("knn_locate");
    let cfg = KnnConfig { k: 3, ..KnnConfig::default() };
    let mut rng = seeded_rng(1);
    let queries: Vec<Vec<Option<f64>>> = (0..256)
        .map(|_| {
            let p = Point2::new(rng.random_range(0.0..SIDE_M), rng.random_range(0.0..SIDE_M));
            rssi_vector(p, &mut rng, 3.0)
        })
        .collect();
    for n in [1_000usize, 10_000, 100_000] {
        let map = map_of(n);
        group.throughput(Throughput::Elements(1));
        group.bench_with_input(BenchmarkId::new("brute_force_k3", n), &map, |b, map| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) % queries.len();
                black_box(locate(map, &queries[i], &cfg, None).unwrap())
            })
        });
        let radius = KnnConfig { search_radius_m: Some(5.0), ..cfg };
        group.bench_with_input(BenchmarkId::new("radius5m_k3", n), &map, |b, map| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) % queries.len();
                black_box(locate(map, &queries[i], &radius, Some(Point2::new(20.0, 30.0))).unwrap())
            })
        });
    }
    group.finish();
}

/// The peer's input (`bench_peers.py`'s `bench_knn`): 10 beacons placed
/// uniformly on a 20 m (1e3 points) or 50 m (1e5 points) square, RSSI
/// `-59 - 20 log10 d` plus 4 dB noise on both the map and the queries,
/// rounded to integer dBm and floored at -100, k = 3. Same shape of data,
/// our generator, so the queries/s can be set beside the peer's.
fn bench_knn_peer_input(c: &mut Criterion) {
    const NB: usize = 10;
    let mut group = c.benchmark_group("knn_peer_input");
    let cfg = KnnConfig { k: 3, ..KnnConfig::default() };
    for n in [1_000usize, 100_000] {
        let side = if n > 10_000 { 50.0 } else { 20.0 };
        let mut rng = seeded_rng(7 + n as u64);
        let bp: Vec<Point2> = (0..NB).map(|_| Point2::new(rng.random_range(0.0..side), rng.random_range(0.0..side))).collect();
        let noise = Normal::new(0.0, 4.0).unwrap();
        let vector = |rng: &mut beaconloc::SeededRng| -> (Point2, Vec<Option<f64>>) {
            let p = Point2::new(rng.random_range(0.0..side), rng.random_range(0.0..side));
            let v = bp
                .iter()
                .map(|b| {
                    let d = b.distance(&p).max(0.1);
                    Some((-59.0 - 20.0 * d.log10() + noise.sample(rng)).round().max(-100.0))
                })
                .collect();
            (p, v)
        };
        let mut points = Vec::with_capacity(n);
        let mut rssi = Vec::with_capacity(n * NB);
        for _ in 0..n {
            let (p, v) = vector(&mut rng);
            points.push(p);
            rssi.extend(v);
        }
        let map = RadioMap::from_vectors(points, rssi, NB).unwrap();
        let queries: Vec<Vec<Option<f64>>> = (0..1000).map(|_| vector(&mut rng).1).collect();
        group.throughput(Throughput::Elements(1));
        group.bench_with_input(BenchmarkId::new("k3_10_beacons", n), &map, |b, map| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) % queries.len();
                black_box(locate(map, &queries[i], &cfg, None).unwrap())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_knn, bench_knn_peer_input);
criterion_main!(benches);
