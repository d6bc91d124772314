//! A simulated 2-D laser range finder: rays cast on the floor plan's wall
//! segments (the exact geometry, not the rasterized map the localizer is
//! given, so the localizer meets the map error a real one does), with range
//! noise growing with distance, missed returns and spurious short readings
//! (people, chair legs), quantized to millimetres as a Hokuyo reports them.
//!
//! Also [`floor_plan_grid`]: the occupancy grid a mapping run would give for
//! a floor plan (walls thickened, rooms free, the rest unknown), written as
//! the scenario's `map.yaml`.
//!
//! Reference: Probabilistic Robotics section 6.3 (the beam model's four
//! error sources: measurement noise, unexpected objects, failures, random
//! measurements); Hokuyo URG-04LX-UG01 specification (accuracy +-30 mm to
//! 1 m, +-3 % of the reading to 4 m; 1 mm resolution).

use rand::Rng;
use rand_distr::StandardNormal;

use crate::world::FloorPlan;
use super::route::Route;
use crate::error::{finite, non_negative, positive, Error, Result};
use crate::world::grid::{Cell, OccupancyGrid};
use crate::world::laser::{LaserScan, LaserSpec};
use crate::{Point2, Pose2};

/// How the simulated laser errs.
///
/// Requires finite values; `sigma_m, sigma_rel >= 0`; probabilities in
/// `[0, 1]` with `p_dropout + p_short <= 1`; `quantum_m >= 0` (0: no
/// quantization).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserNoise {
    /// Range noise standard deviation at zero range, m.
    pub sigma_m: f64,
    /// Growth of the standard deviation with range (0.01: 1 cm per metre).
    pub sigma_rel: f64,
    /// Probability that a beam gives no return (dark or specular surface).
    pub p_dropout: f64,
    /// Probability that a beam hits something not on the map: the reading is
    /// uniform between `range_min` and the true range.
    pub p_short: f64,
    /// Reported ranges are rounded to a multiple of this, m.
    pub quantum_m: f64,
}

impl Default for LaserNoise {
    /// A URG-04LX: 1 cm plus 1 % of the range (its +-30 mm / +-3 % accuracy
    /// read as 3 sigma), 1 % dropouts, 0.5 % short readings, 1 mm steps.
    fn default() -> Self {
        LaserNoise { sigma_m: 0.01, sigma_rel: 0.01, p_dropout: 0.01, p_short: 0.005, quantum_m: 0.001 }
    }
}

impl LaserNoise {
    /// Checks every field (see the type's docs).
    pub fn validate(&self) -> Result<()> {
        non_negative("laser sigma_m", self.sigma_m)?;
        non_negative("laser sigma_rel", self.sigma_rel)?;
        let pd = non_negative("laser p_dropout", self.p_dropout)?;
        let ps = non_negative("laser p_short", self.p_short)?;
        if pd + ps > 1.0 {
            return Err(Error::InvalidParameter {
                name: "laser p_dropout + p_short",
                value: (pd + ps).to_string(),
                why: "must be <= 1",
            });
        }
        non_negative("laser quantum_m", self.quantum_m)?;
        Ok(())
    }
}

/// A laser on the simulated robot.
///
/// Requires a valid spec and noise and `rate_hz > 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserConfig {
    /// Geometry and mounting.
    pub spec: LaserSpec,
    /// Sweeps per second.
    pub rate_hz: f64,
    /// Error model.
    pub noise: LaserNoise,
}

impl Default for LaserConfig {
    /// The thesis robot's URG-04LX at 10 Hz with its default noise.
    fn default() -> Self {
        LaserConfig { spec: LaserSpec::urg_04lx(), rate_hz: 10.0, noise: LaserNoise::default() }
    }
}

impl LaserConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        self.spec.validate()?;
        positive("laser rate_hz", self.rate_hz)?;
        self.noise.validate()
    }
}

/// Distance along the ray from `o` in direction `(dx, dy)` (unit) to the
/// nearest wall of `plan`, or `None` if no wall is hit within `max_m`.
pub fn cast(plan: &FloorPlan, o: Point2, dx: f64, dy: f64, max_m: f64) -> Option<f64> {
    let mut best = max_m;
    let mut hit = false;
    for w in &plan.walls {
        let (ex, ey) = (w.b.x - w.a.x, w.b.y - w.a.y);
        // Solve o + t d = a + u e for t >= 0, u in [0, 1] (Cramer's rule).
        let den = dx * ey - dy * ex;
        if den.abs() < 1e-12 {
            // Parallel: a ray grazing a wall along its length sees its end
            // face, which the neighbouring walls of a room already give.
            continue;
        }
        let (ax, ay) = (w.a.x - o.x, w.a.y - o.y);
        let t = (ax * ey - ay * ex) / den;
        let u = (ax * dy - ay * dx) / den;
        if t >= 0.0 && t < best && (0.0..=1.0).contains(&u) {
            best = t;
            hit = true;
        }
    }
    hit.then_some(best)
}

/// One noise-free sweep from the robot pose `robot`: the true range per
/// beam, `f64::INFINITY` where nothing is within `range_max`.
pub fn true_ranges(plan: &FloorPlan, spec: &LaserSpec, robot: Pose2) -> Vec<f64> {
    let lp = spec.laser_pose(robot);
    let o = lp.position();
    (0..spec.n_beams)
        .map(|i| {
            let (s, c) = (lp.theta + spec.angle(i)).sin_cos();
            cast(plan, o, c, s, spec.range_max_m).unwrap_or(f64::INFINITY)
        })
        .collect()
}

/// Applies `noise` to one true range (see [`LaserNoise`]); no return is
/// `f64::INFINITY`.
pub fn noisy_range<R: Rng + ?Sized>(spec: &LaserSpec, noise: &LaserNoise, r_true: f64, rng: &mut R) -> f64 {
    let u: f64 = rng.random();
    if !spec.is_return(r_true) || u < noise.p_dropout {
        return f64::INFINITY;
    }
    let z = if u < noise.p_dropout + noise.p_short {
        spec.range_min_m + rng.random::<f64>() * (r_true - spec.range_min_m)
    } else {
        let e: f64 = rng.sample(StandardNormal);
        r_true + (noise.sigma_m + noise.sigma_rel * r_true) * e
    };
    let z = if noise.quantum_m > 0.0 { (z / noise.quantum_m).round() * noise.quantum_m } else { z };
    // Beyond range_max, or below range_min where a real sensor reports an
    // error code: no return either way.
    if spec.is_return(z) {
        z
    } else {
        f64::INFINITY
    }
}

/// The sweeps of `cfg` along `route`, the first at `t = 0`, each taken at
/// the true pose of its time (so a kidnapping shows in the next sweep).
pub fn scans<R: Rng + ?Sized>(plan: &FloorPlan, cfg: &LaserConfig, route: &Route, rng: &mut R) -> Result<Vec<LaserScan>> {
    cfg.validate()?;
    let n = (route.duration_s() * cfg.rate_hz).floor() as usize;
    let mut out = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 / cfg.rate_hz;
        let ranges = true_ranges(plan, &cfg.spec, route.pose_at(t))
            .into_iter()
            .map(|r| noisy_range(&cfg.spec, &cfg.noise, r, rng))
            .collect();
        out.push(LaserScan::new(t, cfg.spec, ranges)?);
    }
    Ok(out)
}

/// The most cells [`floor_plan_grid`] builds (a typo in the resolution must
/// give an error, not exhaust the memory).
pub const MAX_GRID_CELLS: usize = 50_000_000;

/// The occupancy grid of `plan` over the box `lo`-`hi` at `resolution_m`:
/// cells whose centre is within `wall_thickness_m / 2` of a wall are
/// occupied, cells inside a room (or corridor) are free, the rest unknown.
///
/// Requires `resolution_m > 0`, `wall_thickness_m >= 0`, `lo < hi`, and at
/// most [`MAX_GRID_CELLS`] cells. A wall thinner than a cell still blocks:
/// every cell its segment passes through is occupied.
pub fn floor_plan_grid(plan: &FloorPlan, lo: Point2, hi: Point2, resolution_m: f64, wall_thickness_m: f64) -> Result<OccupancyGrid> {
    let res = positive("resolution_m", resolution_m)?;
    let half = non_negative("wall_thickness_m", wall_thickness_m)? / 2.0;
    finite("lo.x", lo.x)?;
    finite("lo.y", lo.y)?;
    finite("hi.x", hi.x)?;
    finite("hi.y", hi.y)?;
    if !(lo.x < hi.x && lo.y < hi.y) {
        return Err(Error::InvalidParameter { name: "grid box", value: format!("{lo:?} - {hi:?}"), why: "lo must be below and left of hi" });
    }
    let w = ((hi.x - lo.x) / res).ceil();
    let h = ((hi.y - lo.y) / res).ceil();
    if w * h > MAX_GRID_CELLS as f64 {
        return Err(Error::InvalidParameter {
            name: "resolution_m",
            value: res.to_string(),
            why: "the grid would have more than 5e7 cells",
        });
    }
    let (w, h) = (w as usize, h as usize);
    let mut cells = vec![Cell::Unknown; w * h];
    for cy in 0..h {
        for cx in 0..w {
            let c = Point2::new(lo.x + (cx as f64 + 0.5) * res, lo.y + (cy as f64 + 0.5) * res);
            if plan.rooms.iter().any(|r| r.contains(c)) {
                cells[cy * w + cx] = Cell::Free;
            }
        }
    }
    let mut grid = OccupancyGrid::new(res, lo, w, h, cells.clone())?;
    for wall in &plan.walls {
        let (x0, x1) = (wall.a.x.min(wall.b.x) - half, wall.a.x.max(wall.b.x) + half);
        let (y0, y1) = (wall.a.y.min(wall.b.y) - half, wall.a.y.max(wall.b.y) + half);
        let cx0 = (((x0 - lo.x) / res).floor().max(0.0) as usize).min(w - 1);
        let cx1 = (((x1 - lo.x) / res).floor().max(0.0) as usize).min(w - 1);
        let cy0 = (((y0 - lo.y) / res).floor().max(0.0) as usize).min(h - 1);
        let cy1 = (((y1 - lo.y) / res).floor().max(0.0) as usize).min(h - 1);
        for cy in cy0..=cy1 {
            for cx in cx0..=cx1 {
                let c = Point2::new(lo.x + (cx as f64 + 0.5) * res, lo.y + (cy as f64 + 0.5) * res);
                if point_segment_distance(c, wall.a, wall.b) <= half {
                    cells[cy * w + cx] = Cell::Occupied;
                }
            }
        }
        grid.visit_segment(wall.a, wall.b, |cx, cy| {
            if cx >= 0 && cy >= 0 && (cx as usize) < w && (cy as usize) < h {
                cells[cy as usize * w + cx as usize] = Cell::Occupied;
            }
            true
        });
    }
    grid = OccupancyGrid::new(res, lo, w, h, cells)?;
    Ok(grid)
}

fn point_segment_distance(p: Point2, a: Point2, b: Point2) -> f64 {
    let (ex, ey) = (b.x - a.x, b.y - a.y);
    let l2 = ex * ex + ey * ey;
    let u = if l2 > 0.0 { (((p.x - a.x) * ex + (p.y - a.y) * ey) / l2).clamp(0.0, 1.0) } else { 0.0 };
    let (qx, qy) = (a.x + u * ex, a.y + u * ey);
    ((p.x - qx).powi(2) + (p.y - qy).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::RouteConfig;
    use crate::world::{Material, Wall};
    use std::f64::consts::{FRAC_PI_2, PI};

    fn square_room() -> FloorPlan {
        let mut plan = FloorPlan::default();
        plan.add_room("r", Point2::new(0.0, 0.0), Point2::new(4.0, 3.0), Material::Brick, &[]).unwrap();
        plan
    }

    #[test]
    fn rays_hit_the_nearest_wall_at_the_analytic_range() {
        let plan = square_room();
        let o = Point2::new(1.0, 1.0);
        assert!((cast(&plan, o, 1.0, 0.0, 10.0).unwrap() - 3.0).abs() < 1e-12);
        assert!((cast(&plan, o, -1.0, 0.0, 10.0).unwrap() - 1.0).abs() < 1e-12);
        assert!((cast(&plan, o, 0.0, 1.0, 10.0).unwrap() - 2.0).abs() < 1e-12);
        // 45 degrees: hits the north wall (y = 3) after 2 * sqrt(2).
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!((cast(&plan, o, s, s, 10.0).unwrap() - 2.0 * 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(cast(&plan, o, 1.0, 0.0, 2.5), None, "beyond max range");
    }

    #[test]
    fn a_sweep_uses_the_mount_and_the_heading() {
        let plan = square_room();
        let spec = LaserSpec {
            angle_min_rad: -FRAC_PI_2,
            angle_increment_rad: FRAC_PI_2,
            n_beams: 3,
            range_min_m: 0.02,
            range_max_m: 10.0,
            mount: Pose2::new(0.5, 0.0, 0.0),
        };
        // Facing +y from (1, 1): the laser sits at (1, 1.5); beams right (+x), ahead (+y), left (-x).
        let r = true_ranges(&plan, &spec, Pose2::new(1.0, 1.0, FRAC_PI_2));
        assert!((r[0] - 3.0).abs() < 1e-9 && (r[1] - 1.5).abs() < 1e-9 && (r[2] - 1.0).abs() < 1e-9, "{r:?}");
        let r = true_ranges(&plan, &spec, Pose2::new(1.0, 1.0, PI));
        assert!((r[1] - 0.5).abs() < 1e-9, "{r:?}");
    }

    #[test]
    fn doors_let_rays_through() {
        let mut plan = FloorPlan::default();
        let door = crate::world::Door { side: crate::world::Side::East, offset_m: 1.0, width_m: 1.0 };
        plan.add_room("r", Point2::new(0.0, 0.0), Point2::new(4.0, 3.0), Material::Brick, &[door]).unwrap();
        plan.add_wall(Wall::of(Material::Brick, Point2::new(6.0, -5.0), Point2::new(6.0, 5.0)).unwrap());
        assert!((cast(&plan, Point2::new(1.0, 1.5), 1.0, 0.0, 10.0).unwrap() - 5.0).abs() < 1e-12);
        assert!((cast(&plan, Point2::new(1.0, 0.5), 1.0, 0.0, 10.0).unwrap() - 3.0).abs() < 1e-12);
    }

    #[test]
    fn noise_has_the_configured_spread_and_failure_rates() {
        let spec = LaserSpec::urg_04lx();
        let noise = LaserNoise { quantum_m: 0.0, ..LaserNoise::default() };
        let mut rng = crate::seeded_rng(7);
        let n = 100_000;
        let (mut miss, mut short, mut sum, mut sum2, mut k) = (0, 0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let z = noisy_range(&spec, &noise, 3.0, &mut rng);
            if z.is_infinite() {
                miss += 1;
            } else if z < 2.8 {
                short += 1;
            } else {
                sum += z;
                sum2 += z * z;
                k += 1.0;
            }
        }
        let mean = sum / k;
        let sd = (sum2 / k - mean * mean).sqrt();
        assert!((mean - 3.0).abs() < 1e-3, "mean {mean}");
        assert!((sd - 0.04).abs() < 1e-3, "sd {sd} (expected 0.01 + 0.01 * 3)");
        let (pm, ps) = (miss as f64 / n as f64, short as f64 / n as f64);
        assert!((pm - 0.01).abs() < 0.002, "dropouts {pm}");
        // Short readings are uniform on [0.02, 3]: 93 % of them fall below 2.8.
        assert!((ps - 0.005 * 2.78 / 2.98).abs() < 0.001, "short {ps}");
        assert!(noisy_range(&spec, &noise, f64::INFINITY, &mut rng).is_infinite());
        assert!(noisy_range(&spec, &noise, 5.0, &mut rng).is_infinite(), "beyond range_max: no return");
    }

    #[test]
    fn sweeps_follow_the_route_and_are_reproducible() {
        let plan = square_room();
        let route = Route::new(&RouteConfig {
            start: Pose2::new(1.0, 1.5, 0.0),
            points: vec![Point2::new(3.0, 1.5)],
            dwell_s: 1.0,
            ..RouteConfig::default()
        })
        .unwrap();
        let cfg = LaserConfig { noise: LaserNoise { sigma_m: 0.0, sigma_rel: 0.0, p_dropout: 0.0, p_short: 0.0, quantum_m: 0.0 }, ..LaserConfig::default() };
        let a = scans(&plan, &cfg, &route, &mut crate::seeded_rng(1)).unwrap();
        assert_eq!(a.len(), (route.duration_s() * 10.0).floor() as usize + 1);
        let mid = cfg.spec.n_beams / 2;
        // Straight ahead (+x) at the start: 3 m to the east wall; at the end 1 m.
        assert!((a[0].ranges_m[mid] - 3.0).abs() < 1e-4, "beam {mid} is half a step off forward");
        assert!((a.last().unwrap().ranges_m[mid] - 1.0).abs() < 1e-4);
        let noisy = LaserConfig::default();
        let b = scans(&plan, &noisy, &route, &mut crate::seeded_rng(3)).unwrap();
        let c = scans(&plan, &noisy, &route, &mut crate::seeded_rng(3)).unwrap();
        assert_eq!(b, c);
        let bad = LaserConfig { rate_hz: f64::NAN, ..LaserConfig::default() };
        assert!(scans(&plan, &bad, &route, &mut crate::seeded_rng(3)).is_err());
    }

    #[test]
    fn the_grid_has_walls_rooms_and_unknown_outside() {
        let plan = square_room();
        let g = floor_plan_grid(&plan, Point2::new(-1.0, -1.0), Point2::new(5.0, 4.0), 0.05, 0.1).unwrap();
        assert_eq!((g.width(), g.height()), (120, 100));
        assert_eq!(g.cell_at(Point2::new(2.0, 1.5)), Cell::Free);
        assert_eq!(g.cell_at(Point2::new(4.0, 1.5)), Cell::Occupied);
        assert_eq!(g.cell_at(Point2::new(0.03, 1.5)), Cell::Occupied, "within half the thickness");
        assert_eq!(g.cell_at(Point2::new(4.5, 1.5)), Cell::Unknown);
        let df = g.distance_field();
        // Nearest occupied cell: the north wall's, centred at y = 2.975.
        assert!((df.at(Point2::new(2.025, 1.525)).unwrap() - 1.45).abs() < 1e-9);
        assert!(floor_plan_grid(&plan, Point2::new(0.0, 0.0), Point2::new(5.0, 4.0), 1e-5, 0.1).is_err(), "too many cells");
        assert!(floor_plan_grid(&plan, Point2::new(5.0, 0.0), Point2::new(0.0, 4.0), 0.05, 0.1).is_err());
    }
}
