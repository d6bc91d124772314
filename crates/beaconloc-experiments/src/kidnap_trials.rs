//! The runs of the kidnapped-robot experiment (thesis 5.6): each a
//! simulation of the `kidnap-twins` building (two identical furnished rooms
//! off a corridor, a laser, three beacons per room) with its own seed.
//!
//! - [`kidnap_trial`]: the robot tours room 1 and is carried into room 2,
//!   either to the same spot and heading (a laser sees nothing change) or to
//!   a random free pose there (a laser sees everything change but cannot
//!   tell the rooms apart), then tours room 2.
//! - [`normal_drive`]: no kidnapping, minutes of driving through both rooms
//!   and the corridor, for counting false re-initializations.
//! - The same building from an unknown start is global localization (the
//!   kidnap trial with the filter started uniform).

use rand::Rng;

use beaconloc::world::grid::OccupancyGrid;
use beaconloc::sim::{self, Kidnap, Route, SimConfig, ROW_PITCH_M};
use beaconloc::{Point2, Pose2, Scenario};

use crate::{Error, Result};

/// Where a trial's kidnapping takes the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Destination {
    /// The same spot and heading in the other room: nothing changes for a
    /// laser.
    SameSpot,
    /// A random free pose in the other room.
    Elsewhere,
}

impl Destination {
    /// Short name for tables and files.
    pub fn name(self) -> &'static str {
        match self {
            Destination::SameSpot => "same spot",
            Destination::Elsewhere => "elsewhere",
        }
    }
}

/// One simulated run and what is known about it.
#[derive(Debug, Clone)]
pub struct Trial {
    /// The simulation seed.
    pub seed: u64,
    /// The configuration simulated.
    pub cfg: SimConfig,
    /// The data a localizer gets (scans, odometry, RSSI, surveys).
    pub scenario: Scenario,
    /// The true route (exact poses at any time).
    pub route: Route,
    /// The kidnapping, if any: when, and where from and to.
    pub kidnap: Option<sim::KidnapEvent>,
    /// The map a mapping run would give.
    pub map: OccupancyGrid,
}

/// A trial's own stream for choosing the destination, apart from the
/// simulation's.
fn trial_rng(seed: u64) -> beaconloc::SeededRng {
    beaconloc::seeded_rng(seed ^ 0x6b69_646e_6170_0001)
}

/// A free pose in room `room` (0-based) of the building, at least
/// `clearance_m` from anything occupied on `map`, with a random heading.
fn free_pose_in_room<R: Rng + ?Sized>(map: &OccupancyGrid, room: usize, clearance_m: f64, rng: &mut R) -> Result<Pose2> {
    let df = map.distance_field();
    let x0 = room as f64 * ROW_PITCH_M;
    for _ in 0..10_000 {
        let p = Point2::new(x0 + rng.random_range(0.0..6.0), rng.random_range(2.0..7.0));
        if map.is_free(p) && df.at(p).is_some_and(|d| d >= clearance_m) {
            return Ok(Pose2::new(p.x, p.y, rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)));
        }
    }
    Err(Error::NotEnoughData(format!("no free pose with {clearance_m} m clearance in room {}", room + 1)))
}

fn run(seed: u64, cfg: SimConfig) -> Result<Trial> {
    let route = Route::new(&cfg.route)?;
    let (scenario, truth) = sim::simulate(&cfg, &cfg.odometry_noise()?, &mut beaconloc::seeded_rng(seed))?;
    let map = cfg.map_grid()?;
    Ok(Trial { seed, kidnap: truth.kidnaps.first().copied(), cfg, scenario, route, map })
}

/// The kidnap trial of `seed`: [`sim::kidnap_twins`] with the kidnapping
/// taken to `dest`.
pub fn kidnap_trial(seed: u64, dest: Destination) -> Result<Trial> {
    let mut cfg = sim::kidnap_twins()?;
    let k = cfg.route.kidnaps[0];
    let to = match dest {
        Destination::SameSpot => k.to,
        Destination::Elsewhere => free_pose_in_room(&cfg.map_grid()?, 1, 0.45, &mut trial_rng(seed))?,
    };
    cfg.route.kidnaps = vec![Kidnap { t_s: k.t_s, to }];
    run(seed, cfg)
}

/// The room-row trial of `seed`: [`sim::room_row`] (four look-alike rooms;
/// the robot tours room 1 and room 2 and is carried from room 2 to room 4)
/// with the kidnapping taken to `dest` in room 4.
pub fn row_trial(seed: u64, dest: Destination) -> Result<Trial> {
    let mut cfg = sim::room_row()?;
    let k = cfg.route.kidnaps[0];
    let to = match dest {
        Destination::SameSpot => k.to,
        Destination::Elsewhere => free_pose_in_room(&cfg.map_grid()?, 3, 0.45, &mut trial_rng(seed))?,
    };
    cfg.route.kidnaps = vec![Kidnap { t_s: k.t_s, to }];
    run(seed, cfg)
}

/// A drive through [`sim::room_row`] without the kidnapping (the route of
/// its trials), for the building's self-survey.
pub fn row_drive(seed: u64) -> Result<Trial> {
    let mut cfg = sim::room_row()?;
    cfg.route.kidnaps.clear();
    run(seed, cfg)
}

/// The tour of room `k`'s six points, then out through its door into the
/// corridor and in through room `next`'s door.
fn tour_and_cross(k: usize, next: usize) -> Vec<(f64, f64)> {
    let x = |room: usize, dx: f64| room as f64 * ROW_PITCH_M + dx;
    let mut v: Vec<(f64, f64)> =
        [(2.0, 3.2), (5.0, 3.0), (5.0, 5.8), (2.5, 6.0), (1.5, 4.5), (3.0, 3.5)].iter().map(|&(dx, y)| (x(k, dx), y)).collect();
    v.extend([(x(k, 1.5), 2.8), (x(k, 1.5), 1.0), (x(next, 1.5), 1.0), (x(next, 1.5), 2.8)]);
    v
}

/// A normal drive of `seed`: no kidnapping, back and forth between the two
/// rooms (a tour of each, the corridor between) for at least `min_s`
/// seconds.
pub fn normal_drive(seed: u64, min_s: f64) -> Result<Trial> {
    normal_drive_with(seed, min_s, sim::OdometryErrors::default())
}

/// [`normal_drive`] with systematic odometry `errors`.
pub fn normal_drive_with(seed: u64, min_s: f64, errors: sim::OdometryErrors) -> Result<Trial> {
    normal_drive_odometry(seed, min_s, sim::OdometryConfig { errors, ..sim::OdometryConfig::default() })
}

/// [`normal_drive`] with the wheel odometry's systematic errors and
/// random noise both given.
pub fn normal_drive_odometry(seed: u64, min_s: f64, odometry: sim::OdometryConfig) -> Result<Trial> {
    let mut cfg = sim::kidnap_twins()?;
    cfg.odometry = odometry;
    cfg.route.kidnaps.clear();
    let mut pts = Vec::new();
    loop {
        pts.extend(tour_and_cross(0, 1));
        pts.extend(tour_and_cross(1, 0));
        cfg.route.points = pts.iter().map(|&(x, y)| Point2::new(x, y)).collect();
        if Route::new(&cfg.route)?.duration_s() >= min_s {
            break;
        }
    }
    run(seed, cfg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trials_kidnap_into_the_other_room_and_are_reproducible() {
        let same = kidnap_trial(3, Destination::SameSpot).unwrap();
        let k = same.kidnap.unwrap();
        assert!((k.to.x - k.from.x - ROW_PITCH_M).abs() < 1e-9 && (k.to.y - k.from.y).abs() < 1e-9);
        let e1 = kidnap_trial(3, Destination::Elsewhere).unwrap();
        let e2 = kidnap_trial(3, Destination::Elsewhere).unwrap();
        let k1 = e1.kidnap.unwrap();
        assert_eq!(Some(k1), e2.kidnap);
        assert_eq!(e1.scenario, e2.scenario);
        assert!(k1.to.x > ROW_PITCH_M && k1.to.x < ROW_PITCH_M + 6.0 && e1.map.is_free(k1.to.position()));
        let other = kidnap_trial(4, Destination::Elsewhere).unwrap().kidnap.unwrap();
        assert_ne!(other.to, k1.to);
        assert!(!same.scenario.scans.is_empty() && !same.scenario.odom.is_empty() && !same.scenario.rssi.is_empty());
    }

    #[test]
    fn a_normal_drive_visits_both_rooms_and_is_never_kidnapped() {
        let d = normal_drive(1, 400.0).unwrap();
        assert!(d.kidnap.is_none());
        assert!(d.route.duration_s() >= 400.0);
        let xs: Vec<f64> = d.scenario.truth.iter().map(|t| t.x_m).collect();
        assert!(xs.iter().any(|&x| x < 6.0) && xs.iter().any(|&x| x > 7.0));
        // Never through a wall: every truth sample is in free space.
        assert!(d.scenario.truth.iter().all(|t| d.map.is_free(Point2::new(t.x_m, t.y_m))));
    }
}
