//! Solves per second of each trilateration solver with 3, 5 and 10 beacons.
//!
//! Each iteration solves a batch of precomputed noisy problems (random
//! layouts in a 20 m x 15 m room, range noise sigma = 0.3 m), so the
//! numbers include the spread of iteration counts of real problems.

use beaconloc::fix::trilat::{solve, RangeObs, Solver, TrilatConfig};
use beaconloc::{seeded_rng, Point2};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::Rng;
use rand_distr::StandardNormal;
use std::hint::black_box;

const BATCH: usize = 1000;

fn problems(n: usize, seed: u64) -> Vec<Vec<RangeObs>> {
    let mut rng = seeded_rng(seed);
    let mut out = Vec::with_capacity(BATCH);
    while out.len() < BATCH {
        let truth = Point2::new(rng.random_range(1.0..19.0), rng.random_range(1.0..14.0));
        let obs: Vec<RangeObs> = (0..n)
            .map(|_| {
                let b = Point2::new(rng.random_range(0.0..20.0), rng.random_range(0.0..15.0));
                let noise: f64 = rng.sample(StandardNormal);
                RangeObs::new(b, (b.distance(&truth) + 0.3 * noise).max(0.0), 0.3).expect("valid observation")
            })
            .collect();
        // Keep only problems every solver can fix, so each solver times the
        // same work rather than early rejections.
        if Solver::ALL.iter().all(|s| solve(&obs, &TrilatConfig::new(*s)).is_ok()) {
            out.push(obs);
        }
    }
    out
}

fn bench_solvers(c: &mut Criterion) {
    let mut group = c.benchmark_group("trilat");
    group.throughput(Throughput::Elements(BATCH as u64));
    for n in [3, 5, 10] {
        let batch = problems(n, 42 + n as u64);
        for solver in Solver::ALL {
            let cfg = TrilatConfig::new(solver);
            group.bench_with_input(BenchmarkId::new(solver.name(), n), &batch, |b, batch| {
                b.iter(|| {
                    let mut sum = 0.0;
                    for obs in batch {
                        if let Ok(fix) = solve(black_box(obs), &cfg) {
                            sum += fix.position.x;
                        }
                    }
                    black_box(sum)
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_solvers);
criterion_main!(benches);
