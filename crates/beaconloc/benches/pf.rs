//! Particle-filter throughput: predict, weigh (range and RSSI models),
//! resample and the full step, at 1e3..1e6 particles with 5 beacons.
//! Throughput is in particles, so criterion reports particle-steps/s.
//!
//! Run: `cargo bench -p beaconloc --bench pf -- --warm-up-time 1 --measurement-time 2`

use beaconloc::pf::*;
use beaconloc::{seeded_rng, PathLossModel, Point2, Pose2};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;

const SIZES: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];

fn beacons_obs() -> Vec<BeaconObs> {
    let model = PathLossModel::new(-59.0, 2.2).unwrap();
    let truth = Point2::new(3.2, 4.1);
    [(0.0, 0.0), (10.0, 0.0), (0.0, 10.0), (10.0, 10.0), (5.0, 5.0)]
        .iter()
        .map(|&(x, y)| {
            let b = Point2::new(x, y);
            let r = b.distance(&truth) + 0.2;
            BeaconObs { index: 0, beacon: b, dz_m: 1.5, rssi_dbm: model.rssi_at(r) - 1.0, range_m: r, model }
        })
        .collect()
}

fn filter(n: usize) -> ParticleFilter {
    let cfg = PfConfig { n_particles: n, resample_neff_frac: 1.0, ..PfConfig::default() };
    let mut pf = ParticleFilter::new(cfg).unwrap();
    pf.init_uniform(Point2::new(0.0, 0.0), Point2::new(10.0, 10.0), &mut seeded_rng(1)).unwrap();
    pf
}

fn particles(n: usize) -> Particles {
    filter(n).particles().clone()
}

fn bench_predict(c: &mut Criterion) {
    let delta = OdomDelta::between(Pose2::new(0.0, 0.0, 0.0), Pose2::new(0.3, 0.05, 0.1));
    let thesis = ThesisOdometry::new(beaconloc::pf::motion::THESIS_ALPHA).unwrap();
    let walk = RandomWalk::new(0.1, 0.05).unwrap();
    let mut g = c.benchmark_group("predict");
    for n in SIZES {
        if n == 1_000_000 {
            g.sample_size(10);
        }
        g.throughput(Throughput::Elements(n as u64));
        let mut p = particles(n);
        let mut rng = seeded_rng(2);
        g.bench_with_input(BenchmarkId::new("thesis_odometry", n), &n, |b, _| {
            b.iter(|| thesis.predict(black_box(&mut p), &delta, 1.0, &mut rng))
        });
        g.bench_with_input(BenchmarkId::new("random_walk", n), &n, |b, _| {
            b.iter(|| walk.predict(black_box(&mut p), &delta, 1.0, &mut rng))
        });
    }
    g.finish();
}

fn bench_weigh(c: &mut Criterion) {
    let obs = beacons_obs();
    let range = RangeGaussian::new(0.3, 0.1).unwrap();
    let rssi = RssiLogNormal::new(4.0, 0.05, 60.0).unwrap();
    let mut g = c.benchmark_group("weigh_5_beacons");
    for n in SIZES {
        if n == 1_000_000 {
            g.sample_size(10);
        }
        g.throughput(Throughput::Elements(n as u64));
        let mut p = particles(n);
        g.bench_with_input(BenchmarkId::new("range_gaussian", n), &n, |b, _| b.iter(|| range.weigh(black_box(&mut p), &obs)));
        g.bench_with_input(BenchmarkId::new("rssi_lognormal", n), &n, |b, _| b.iter(|| rssi.weigh(black_box(&mut p), &obs)));
    }
    g.finish();
}

fn bench_resample(c: &mut Criterion) {
    let obs = beacons_obs();
    let mut g = c.benchmark_group("resample");
    for n in SIZES {
        if n == 1_000_000 {
            g.sample_size(10);
        }
        g.throughput(Throughput::Elements(n as u64));
        let mut p = particles(n);
        RangeGaussian::new(0.5, 0.1).unwrap().weigh(&mut p, &obs);
        let w = p.normalized_weights();
        let mut out = Vec::with_capacity(n);
        let mut rng = seeded_rng(3);
        for kind in ResamplerKind::ALL {
            g.bench_with_input(BenchmarkId::new(kind.name(), n), &n, |b, _| {
                b.iter(|| kind.resample(black_box(&w), &mut out, &mut rng))
            });
        }
    }
    g.finish();
}

fn bench_full_step(c: &mut Criterion) {
    let obs = beacons_obs();
    let delta = OdomDelta::between(Pose2::new(0.0, 0.0, 0.0), Pose2::new(0.3, 0.05, 0.1));
    let motion = ThesisOdometry::new(beaconloc::pf::motion::THESIS_ALPHA).unwrap();
    let range = RangeGaussian::new(0.3, 0.1).unwrap();
    let rssi = RssiLogNormal::new(4.0, 0.05, 60.0).unwrap();
    let room = UniformBox::new(Point2::new(0.0, 0.0), Point2::new(10.0, 10.0)).unwrap();
    let mut g = c.benchmark_group("full_step_5_beacons");
    for n in SIZES {
        if n == 1_000_000 {
            g.sample_size(10);
        }
        g.throughput(Throughput::Elements(n as u64));
        let mut rng = seeded_rng(4);
        let mut pf = filter(n);
        g.bench_with_input(BenchmarkId::new("range_gaussian", n), &n, |b, _| {
            b.iter(|| {
                pf.predict(&motion, &delta, 1.0, &mut rng);
                black_box(pf.update(&range, &obs, &room, &mut rng))
            })
        });
        let mut pf = filter(n);
        g.bench_with_input(BenchmarkId::new("rssi_lognormal", n), &n, |b, _| {
            b.iter(|| {
                pf.predict(&motion, &delta, 1.0, &mut rng);
                black_box(pf.update(&rssi, &obs, &room, &mut rng))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_predict, bench_weigh, bench_resample, bench_full_step);
criterion_main!(benches);
