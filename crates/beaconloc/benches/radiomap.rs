//! Radio-map throughput: the radio-map likelihood's weigh at 1e4 and 1e5
//! particles with 10 beacons (criterion reports particle-beacon
//! evaluations per second: throughput is particles x beacons), and fitting
//! a map on a 5,000-point survey of 10 beacons (the 10 s budget).
//!
//! Run: `cargo bench -p beaconloc --bench radiomap -- --warm-up-time 1 --measurement-time 3`

use std::sync::Arc;

use beaconloc::pf::{BeaconObs, MeasurementModel, Particles, RadioMapLikelihood};
use beaconloc::radiomap::survey::SurveyPoint;
use beaconloc::radiomap::{MapConfig, RssiMap};
use beaconloc::{seeded_rng, Beacon, PathLossModel, Point2};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::Rng;
use std::hint::black_box;

const BEACONS: usize = 10;

fn beacons() -> Vec<Beacon> {
    (0..BEACONS).map(|i| Beacon::new(format!("B{i}"), 5.0 + 10.0 * (i % 5) as f64, if i < 5 { 2.0 } else { 18.0 })).collect()
}

/// A 50 x 20 m survey of `n` points with a wall at x = 25 and noise.
fn survey(n: usize) -> Vec<SurveyPoint> {
    let m = PathLossModel::DEFAULT;
    let bs = beacons();
    let mut rng = seeded_rng(3);
    (0..n)
        .map(|_| {
            let at = Point2::new(50.0 * rng.random::<f64>(), 20.0 * rng.random::<f64>());
            let rssi = bs
                .iter()
                .map(|b| {
                    let wall = if (at.x < 25.0) != (b.position.x < 25.0) { 8.0 } else { 0.0 };
                    let v = m.rssi_at(at.distance(&b.position).max(0.5)) - wall + 3.0 * (rng.random::<f64>() - 0.5);
                    (v > -95.0).then_some((v, 5))
                })
                .collect();
            SurveyPoint::new(at, rssi)
        })
        .collect()
}

fn bench_weigh(c: &mut Criterion) {
    let bs = beacons();
    let map = Arc::new(RssiMap::fit(&bs, &[PathLossModel::DEFAULT; BEACONS], &survey(1500), &MapConfig::default()).unwrap());
    let model = RadioMapLikelihood::new(map, 0.05, 60.0, 10.0).unwrap();
    let obs: Vec<BeaconObs> = bs
        .iter()
        .enumerate()
        .map(|(i, b)| BeaconObs { index: i, beacon: b.position, dz_m: 0.0, rssi_dbm: -70.0 - i as f64, range_m: 5.0, model: PathLossModel::DEFAULT })
        .collect();
    let mut g = c.benchmark_group("radiomap_weigh_10_beacons");
    for n in [10_000usize, 100_000] {
        g.throughput(Throughput::Elements((n * BEACONS) as u64));
        let mut p = Particles::with_len(n);
        let mut rng = seeded_rng(5);
        for i in 0..n {
            p.x[i] = 50.0 * rng.random::<f64>();
            p.y[i] = 20.0 * rng.random::<f64>();
        }
        g.bench_with_input(BenchmarkId::new("particles", n), &n, |b, _| b.iter(|| model.over(0.2).weigh(black_box(&mut p), &obs)));
    }
    g.finish();
}

fn bench_fit(c: &mut Criterion) {
    let bs = beacons();
    let pts = survey(5000);
    let mut g = c.benchmark_group("radiomap_fit");
    g.sample_size(10);
    g.bench_function("5000_points_10_beacons", |b| b.iter(|| RssiMap::fit(&bs, &[PathLossModel::DEFAULT; BEACONS], black_box(&pts), &MapConfig::default()).unwrap()));
    g.finish();
}

criterion_group!(benches, bench_weigh, bench_fit);
criterion_main!(benches);
