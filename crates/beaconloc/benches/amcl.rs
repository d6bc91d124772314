//! Laser MCL throughput: likelihood-field and beam-model weighing in
//! particle-beams per second (60 beams, nav2's default), one AMCL update
//! (weigh, KLD resampling, clustering), and one full fused update (odometry,
//! scan: predict, laser + BLE weighing, resampling, gate).
//!
//! The map is a 20 x 15 m floor of 0.05 m cells with rooms and boxes;
//! particles are spread uniformly over its free space (global
//! localization: the cache-unfriendly case).
//!
//! Run: `cargo bench -p beaconloc --bench amcl -- --warm-up-time 1 --measurement-time 2`

use std::sync::Arc;

use beaconloc::amcl::*;
use beaconloc::world::grid::{Cell, OccupancyGrid};
use beaconloc::world::laser::{LaserScan, LaserSpec};
use beaconloc::pipeline::LocateConfig;
use beaconloc::pf::{BookOdometry, ParticleSource, Particles};
use beaconloc::{seeded_rng, Beacon, OdomSample, PathLossModel, Point2, Pose2, RssiSample};
use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;

const RES: f64 = 0.05;

fn floor() -> Arc<OccupancyGrid> {
    let (w, h) = (400usize, 300usize);
    let occupied = |x: f64, y: f64| {
        // Outer walls, two interior walls with doors, boxes.
        x < 0.1 || y < 0.1 || x > 19.9 || y > 14.9
            || ((x - 8.0).abs() < 0.06 && !(4.0..5.0).contains(&y))
            || ((y - 9.0).abs() < 0.06 && x > 8.0 && !(13.0..14.0).contains(&x))
            || ((2.0..3.0).contains(&x) && (2.0..2.6).contains(&y))
            || ((12.0..12.8).contains(&x) && (4.0..6.5).contains(&y))
            || ((15.0..16.0).contains(&x) && (11.0..12.0).contains(&y))
    };
    let cells = (0..w * h)
        .map(|i| {
            let (x, y) = (((i % w) as f64 + 0.5) * RES, ((i / w) as f64 + 0.5) * RES);
            if occupied(x, y) {
                Cell::Occupied
            } else {
                Cell::Free
            }
        })
        .collect();
    Arc::new(OccupancyGrid::new(RES, Point2::new(0.0, 0.0), w, h, cells).unwrap())
}

fn scan_at(g: &OccupancyGrid, truth: Pose2, t_s: f64) -> LaserScan {
    let spec = LaserSpec::urg_04lx();
    let ranges = (0..spec.n_beams)
        .map(|i| {
            let r = g.cast_ray(truth.position(), truth.theta + spec.angle(i), spec.range_max_m);
            if r >= spec.range_max_m {
                f64::INFINITY
            } else {
                r
            }
        })
        .collect();
    LaserScan::new(t_s, spec, ranges).unwrap()
}

fn spread(g: &Arc<OccupancyGrid>, n: usize) -> Particles {
    let amcl = Amcl::new(AmclConfig { min_particles: 1, max_particles: n, ..AmclConfig::default() }, g.clone()).unwrap();
    let src = amcl.map().free_space();
    let mut rng = seeded_rng(5);
    let mut p = Particles::with_len(n);
    for i in 0..n {
        let s = src.sample(&mut rng);
        p.x[i] = s.x;
        p.y[i] = s.y;
        p.theta[i] = s.theta;
    }
    p
}

fn bench_weigh(c: &mut Criterion) {
    let g = floor();
    let scan = scan_at(&g, Pose2::new(5.0, 6.0, 0.3), 0.0);
    let field = LikelihoodField::new(&g, LikelihoodFieldConfig::default()).unwrap();
    let beam = BeamModel::new(g.clone(), BeamModelConfig::default()).unwrap();
    let mut group = c.benchmark_group("laser_weigh");
    for n in [1_000usize, 10_000] {
        group.throughput(Throughput::Elements((n * 60) as u64));
        let mut p = spread(&g, n);
        group.bench_with_input(BenchmarkId::new("likelihood_field", n), &n, |b, _| b.iter(|| field.weigh(black_box(&mut p), &scan)));
        let nav2 = LikelihoodField::new(&g, LikelihoodFieldConfig { aggregation: Aggregation::Nav2Cubed, ..Default::default() }).unwrap();
        group.bench_with_input(BenchmarkId::new("likelihood_field_nav2", n), &n, |b, _| b.iter(|| nav2.weigh(black_box(&mut p), &scan)));
        if n == 10_000 {
            group.sample_size(10);
        }
        group.bench_with_input(BenchmarkId::new("beam_model", n), &n, |b, _| b.iter(|| beam.weigh(black_box(&mut p), &scan)));
    }
    group.finish();
}

fn bench_update(c: &mut Criterion) {
    let g = floor();
    let field = LikelihoodField::new(&g, LikelihoodFieldConfig::default()).unwrap();
    let scan = scan_at(&g, Pose2::new(5.0, 6.0, 0.3), 0.0);
    let mut group = c.benchmark_group("amcl_update");
    for n in [1_000usize, 10_000] {
        group.throughput(Throughput::Elements(n as u64));
        // min = max: KLD keeps the count fixed, so every iteration does the same work.
        let cfg = AmclConfig { min_particles: n, max_particles: n, ..AmclConfig::default() };
        let mut amcl = Amcl::new(cfg, g.clone()).unwrap();
        let mut rng = seeded_rng(6);
        amcl.init_global(&mut rng);
        // Each iteration starts from the same globally spread set (cloned
        // outside the timing).
        group.bench_with_input(BenchmarkId::new("likelihood_field", n), &n, |b, _| {
            b.iter_batched(
                || (amcl.clone(), seeded_rng(7)),
                |(mut a, mut r)| a.update_free_space(&field, black_box(&scan), &mut r),
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

fn bench_fused(c: &mut Criterion) {
    let g = floor();
    let beacons: Vec<Beacon> = [(1.0, 1.0), (7.0, 8.0), (10.0, 2.0), (18.0, 8.0), (12.0, 14.0), (3.0, 13.0)]
        .iter()
        .enumerate()
        .map(|(i, &(x, y))| Beacon::new(format!("b{i}"), x, y))
        .collect();
    let model = PathLossModel::new(-59.0, 2.0).unwrap();
    let models = vec![model; beacons.len()];
    let mut group = c.benchmark_group("fused_update");
    for n in [1_000usize, 5_000] {
        group.throughput(Throughput::Elements(n as u64));
        let field = LikelihoodField::new(&g, LikelihoodFieldConfig::default()).unwrap();
        let cfg = FusedConfig {
            amcl: AmclConfig { min_particles: n, max_particles: n, alpha_slow: 0.001, alpha_fast: 0.1, ..AmclConfig::default() },
            initial_pose: Some((Pose2::new(5.0, 6.0, 0.0), 0.3, 0.2)),
            ..FusedConfig::default()
        };
        let motion = BookOdometry::new(beaconloc::pf::motion::BOOK_ALPHA).unwrap();
        let mut loc = FusedLocalizer::new(g.clone(), field, motion, &beacons, &models, &LocateConfig::default(), cfg).unwrap();
        // Back and forth along x by 0.3 m per step: every scan updates.
        let scans = [scan_at(&g, Pose2::new(5.0, 6.0, 0.0), 0.0), scan_at(&g, Pose2::new(5.3, 6.0, 0.0), 0.0)];
        let mut k = 0u64;
        group.bench_with_input(BenchmarkId::new("scan_odom_rssi", n), &n, |b, _| {
            b.iter(|| {
                k += 1;
                let t = k as f64 * 0.2;
                let x = 5.0 + if k.is_multiple_of(2) { 0.0 } else { 0.3 };
                let truth = Pose2::new(x, 6.0, 0.0);
                for (i, bc) in beacons.iter().enumerate() {
                    let d = bc.position.distance(&truth.position());
                    loc.push_rssi(RssiSample { t_s: t, beacon: i, rssi_dbm: model.rssi_at(d) });
                }
                loc.push_odom(OdomSample { t_s: t, pose_in_odom: Pose2::new(x - 5.0, 0.0, 0.0) });
                let mut scan = scans[(k % 2) as usize].clone();
                scan.t_s = t;
                loc.push_scan(black_box(&scan))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_weigh, bench_update, bench_fused);
criterion_main!(benches);
