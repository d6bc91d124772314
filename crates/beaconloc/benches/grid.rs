//! Occupancy-grid costs the particle filter pays with a map: one segment
//! check per particle and motion step, and the distance transform a
//! likelihood-field model builds once per map.
//!
//! The grid is the size of the Danis "tetam" 0.1 m grid (208 x 178 cells)
//! with 40 % of the cells occupied in 3 x 3 m blocks, moves are 0.5 m in a
//! random direction from random free points (a random walk of 0.8 m/sqrt(s)
//! at 4 Hz moves about 0.4 m).

use beaconloc::world::grid::{Cell, OccupancyGrid};
use beaconloc::{seeded_rng, Point2};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rand::Rng;
use std::hint::black_box;

fn tetam_like() -> OccupancyGrid {
    let (w, h, r) = (208usize, 178usize, 0.1);
    let mut cells = vec![Cell::Free; w * h];
    for cy in 0..h {
        for cx in 0..w {
            let (x, y) = (cx as f64 * r, cy as f64 * r);
            if (x % 5.0) > 1.5 && (x % 5.0) < 4.5 && (y % 5.0) > 1.5 && (y % 5.0) < 4.5 {
                cells[cy * w + cx] = Cell::Occupied;
            }
        }
    }
    OccupancyGrid::new(r, Point2::new(0.0, 0.0), w, h, cells).unwrap()
}

fn bench(c: &mut Criterion) {
    let g = tetam_like();
    let free = g.free_cells();
    let mut rng = seeded_rng(1);
    let moves: Vec<(Point2, Point2)> = (0..4096)
        .map(|_| {
            let (cx, cy) = free[rng.random_range(0..free.len())];
            let a = g.cell_center(cx as i64, cy as i64);
            let t: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            (a, Point2::new(a.x + 0.5 * t.cos(), a.y + 0.5 * t.sin()))
        })
        .collect();
    let mut group = c.benchmark_group("grid");
    group.throughput(Throughput::Elements(moves.len() as u64));
    group.bench_function("segment_is_free 0.5 m, 0.1 m cells", |b| {
        b.iter(|| moves.iter().filter(|(a, e)| g.segment_is_free(black_box(*a), black_box(*e))).count())
    });
    group.finish();
    c.bench_function("distance_field 208 x 178", |b| b.iter(|| black_box(&g).distance_field()));
}

criterion_group!(benches, bench);
criterion_main!(benches);
