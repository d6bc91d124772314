//! Test fixtures for the AMCL tests: occupancy grids built from rectangles,
//! scans simulated by ray casting on the same grid plus Gaussian noise, and
//! odometry along a driven path. Written for these tests (the laser
//! simulator of `beaconloc::sim` is another module's job).
#![allow(dead_code)]

use beaconloc::world::grid::{Cell, OccupancyGrid};
use beaconloc::world::laser::{LaserScan, LaserSpec};
use beaconloc::{wrap_angle, Point2, Pose2};
use rand::Rng;
use rand_distr::{Distribution, Normal};

pub const RES: f64 = 0.05;

/// An axis-aligned rectangle `[x0, x1) x [y0, y1)`, m.
#[derive(Clone, Copy)]
pub struct Rect(pub f64, pub f64, pub f64, pub f64);

/// A `w_m x h_m` grid, free except for a one-cell border of walls and the
/// occupied rectangles.
pub fn grid(w_m: f64, h_m: f64, occupied: &[Rect]) -> OccupancyGrid {
    let (w, h) = ((w_m / RES).round() as usize, (h_m / RES).round() as usize);
    let mut cells = vec![Cell::Free; w * h];
    for cy in 0..h {
        for cx in 0..w {
            let (x, y) = ((cx as f64 + 0.5) * RES, (cy as f64 + 0.5) * RES);
            let border = cx == 0 || cy == 0 || cx == w - 1 || cy == h - 1;
            if border || occupied.iter().any(|r| x >= r.0 && x < r.1 && y >= r.2 && y < r.3) {
                cells[cy * w + cx] = Cell::Occupied;
            }
        }
    }
    OccupancyGrid::new(RES, Point2::new(0.0, 0.0), w, h, cells).unwrap()
}

/// An L-shaped 8 x 6 m room (the upper-right 3.5 x 2.5 m blocked) with
/// three boxes: no two poses look alike.
pub fn l_room() -> OccupancyGrid {
    grid(8.0, 6.0, &[Rect(4.5, 8.0, 3.5, 6.0), Rect(1.0, 1.6, 4.2, 4.6), Rect(6.2, 6.6, 0.6, 1.6), Rect(2.8, 3.1, 0.0, 1.0)])
}

/// Twin rooms: two identical 4 x 4 m rooms side by side (x in [0, 4] and
/// [4, 8]) sharing a 0.1 m wall, each with the same two boxes, asymmetric
/// within a room (a pose is unique in its room, not in the building).
pub const ROOM_SHIFT_M: f64 = 4.0;
pub fn twin_rooms() -> OccupancyGrid {
    let mut occ = vec![Rect(3.95, 4.05, 0.0, 4.0)];
    for k in 0..2 {
        let dx = k as f64 * ROOM_SHIFT_M;
        // A block in the top-left corner, a box by the right wall, a pillar.
        occ.push(Rect(0.0 + dx, 1.1 + dx, 2.9, 4.0));
        occ.push(Rect(3.3 + dx, 3.6 + dx, 0.7, 1.5));
        occ.push(Rect(2.4 + dx, 2.6 + dx, 3.3, 3.5));
    }
    grid(8.0, 4.0, &occ)
}

/// A scan from `truth` on `g`: ray-cast ranges plus N(0, sigma), ranges at
/// or beyond the maximum reported as `inf` (no return).
pub fn scan<R: Rng>(g: &OccupancyGrid, spec: LaserSpec, truth: Pose2, t_s: f64, sigma_m: f64, rng: &mut R) -> LaserScan {
    let noise = Normal::new(0.0, sigma_m).unwrap();
    let lp = spec.laser_pose(truth);
    let ranges = (0..spec.n_beams)
        .map(|i| {
            let r = g.cast_ray(lp.position(), lp.theta + spec.angle(i), spec.range_max_m);
            if r >= spec.range_max_m {
                f64::INFINITY
            } else {
                (r + noise.sample(rng)).max(spec.range_min_m)
            }
        })
        .collect();
    LaserScan::new(t_s, spec, ranges).unwrap()
}

/// Pose on a circle of radius `r` around `c`, counter-clockwise at angular
/// speed `w` from phase `phase0`, heading along the motion.
pub fn on_circle(c: Point2, r: f64, phase0: f64, w: f64, t: f64) -> Pose2 {
    let a = phase0 + w * t;
    Pose2::new(c.x + r * a.cos(), c.y + r * a.sin(), wrap_angle(a + std::f64::consts::FRAC_PI_2))
}

/// Odometry: integrates the motion `prev -> cur` of the truth into the
/// odometry pose `odom` (in its own frame), with relative noise on the
/// increment.
pub fn integrate_odom<R: Rng>(odom: Pose2, prev: Pose2, cur: Pose2, rel_noise: f64, rng: &mut R) -> Pose2 {
    // The increment in prev's body frame.
    let (s, c) = prev.theta.sin_cos();
    let (dx, dy) = (cur.x - prev.x, cur.y - prev.y);
    let (bx, by) = (c * dx + s * dy, -s * dx + c * dy);
    let dth = wrap_angle(cur.theta - prev.theta);
    let n = Normal::new(0.0, 1.0).unwrap();
    let (bx, by, dth) = (
        bx * (1.0 + rel_noise * n.sample(rng)),
        by * (1.0 + rel_noise * n.sample(rng)),
        dth * (1.0 + rel_noise * n.sample(rng)),
    );
    let (s, c) = odom.theta.sin_cos();
    Pose2::new(odom.x + c * bx - s * by, odom.y + s * bx + c * by, wrap_angle(odom.theta + dth))
}

/// Position and heading error of an estimate.
pub fn errors(est: Pose2, truth: Pose2) -> (f64, f64) {
    (est.position().distance(&truth.position()), wrap_angle(est.theta - truth.theta).abs())
}
