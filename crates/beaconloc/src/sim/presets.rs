//! Named simulation scenarios: the thesis's corridor and lab (chapter 5),
//! an office, a warehouse and two identical rooms for the kidnapped-robot
//! problem. Each is a plain [`SimConfig`]; change its fields to vary it.
//!
//! The beacons' true models are spread like real nRF51822 modules (a few
//! dB in `rssi_at_1m`, a few tenths in the exponent), drawn once from a
//! fixed seed per preset so a preset is always the same building; the
//! simulation's own seed draws the channel and the noise.

use rand::Rng;
use rand_distr::StandardNormal;

use super::{
    ChannelConfig, FadingConfig, Kidnap, OdometryConfig, OdometryErrors, RadioConfig, Route, RouteConfig, ScanConfig, ShadowingConfig,
    SimBeacon, SimConfig,
};
use crate::world::{Door, FloorPlan, Material, Room, Side, Wall};
use crate::error::{Error, Result};
use crate::{Beacon, PathLossModel, Point2, Pose2};

/// A preset's name and what it is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PresetInfo {
    /// The name `preset` and `beaconloc simulate --preset` take.
    pub name: &'static str,
    /// One line: size, beacons, walls, purpose.
    pub summary: &'static str,
}

/// Every preset, in the order the help lists them.
pub const PRESETS: &[PresetInfo] = &[
    PresetInfo {
        name: "thesis-corridor",
        summary: "1.5 x 20 m corridor, one beacon at one end, calibration survey 0.5-20 m with 100 samples per distance (thesis 5.2, 5.3)",
    },
    PresetInfo { name: "thesis-lab", summary: "7 x 5 m lab, beacons A, B, C, the robot parked 20 s at 11 points (thesis 5.5)" },
    PresetInfo { name: "office", summary: "20 x 10 m office: 7 rooms off a corridor, drywall and brick, doors, 10 beacons" },
    PresetInfo { name: "warehouse", summary: "60 x 40 m hall, 8 racks of shelving (attenuating), 32 ceiling beacons, 300 m of aisles at 1 m/s" },
    PresetInfo {
        name: "twin-rooms",
        summary: "two identical 6 x 5 m rooms joined by a corridor, 3 beacons each; the robot is kidnapped from room 1 to room 2",
    },
    PresetInfo {
        name: "kidnap-twins",
        summary: "two identical furnished 6 x 5 m rooms off a corridor, with a laser (URG-04LX); kidnapped from room 1 to room 2",
    },
    PresetInfo {
        name: "room-row",
        summary: "four identical furnished rooms along a 27 m corridor, with a laser; kidnapped from room 2 to room 4",
    },
];

const VALID: &str = "thesis-corridor, thesis-lab, office, warehouse, twin-rooms, kidnap-twins, room-row";

/// The preset called `name`.
///
/// ```
/// let cfg = beaconloc::sim::preset("office").unwrap();
/// assert!(cfg.beacons.len() >= 8);
/// assert!(beaconloc::sim::preset("castle").is_err());
/// ```
pub fn preset(name: &str) -> Result<SimConfig> {
    match name {
        "thesis-corridor" => Ok(thesis_corridor()),
        "thesis-lab" => Ok(thesis_lab()),
        "office" => office(),
        "warehouse" => warehouse(),
        "twin-rooms" => twin_rooms(),
        "kidnap-twins" => kidnap_twins(),
        "room-row" => room_row(),
        _ => Err(Error::UnknownChoice { kind: "preset", given: name.to_string(), valid: VALID.into() }),
    }
}

/// True models spread around `(rssi_at_1m, exponent)` by `(sd_db, sd_n)`,
/// from a fixed seed.
fn spread(n: usize, seed: u64, rssi_at_1m: f64, sd_db: f64, exponent: f64, sd_n: f64) -> Vec<PathLossModel> {
    let mut rng = crate::seeded_rng(seed);
    (0..n)
        .map(|_| {
            let a: f64 = rng.sample(StandardNormal);
            let b: f64 = rng.sample(StandardNormal);
            // Rounded so the preset's numbers read well in reports.
            let r = |v: f64, k: f64| (v * k).round() / k;
            PathLossModel { rssi_at_1m_dbm: r(rssi_at_1m + sd_db * a, 10.0), path_loss_exponent: r((exponent + sd_n * b).max(1.2), 100.0) }
        })
        .collect()
}

fn beacons(spec: &[(&str, f64, f64)], z_m: f64, models: Vec<PathLossModel>) -> Vec<SimBeacon> {
    spec.iter()
        .zip(models)
        .map(|(&(id, x, y), m)| SimBeacon { beacon: Beacon { z_m: Some(z_m), ..Beacon::new(id, x, y) }, true_model: m })
        .collect()
}

fn pts(v: &[(f64, f64)]) -> Vec<Point2> {
    v.iter().map(|&(x, y)| Point2::new(x, y)).collect()
}

/// The thesis's experiments 5.2 and 5.3: a 1.5 x 20 m corridor with
/// concrete walls, one beacon (A) at its west end at 0.7 m, the receiver at
/// the same height. The calibration survey walks down the corridor from
/// 0.5 to 20 m and records 100 packets at each distance (the RSSI time
/// series and histograms at 1 m and 5 m come from it, in file order). The
/// fast fading's K falls with distance (30 at 1 m, about 1 at 5 m, Rayleigh
/// beyond): near Gaussian at 1 m, skewed towards weak values at 5 m, the
/// spread growing with distance, as the thesis saw. The exponent is 1.6,
/// below free space: corridors guide the wave, which is why the curve
/// flattens beyond about 2 m. The robot parks 20 s at
/// 1, 2, 5, 10, 15 and 19.5 m.
pub fn thesis_corridor() -> SimConfig {
    let mut plan = FloorPlan::default();
    // Fixed inputs: cannot fail.
    let _ = plan.add_corridor("corridor", Point2::new(0.0, 0.0), Point2::new(20.0, 1.5), Material::Concrete);
    let beacon = SimBeacon {
        beacon: Beacon { z_m: Some(0.7), ..Beacon::new("A", 0.1, 0.75) },
        true_model: PathLossModel { rssi_at_1m_dbm: -59.0, path_loss_exponent: 1.6 },
    };
    let mut d: Vec<f64> = vec![0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0];
    d.extend([12.0, 14.0, 16.0, 18.0, 20.0]);
    SimConfig {
        beacons: vec![beacon],
        radio: RadioConfig {
            sigma_db: 1.0,
            loss_prob: 0.05,
            floor_dbm: -100.0,
            rx_z_m: 0.7,
            shadowing: ShadowingConfig { sigma_db: 2.5, decorrelation_m: 1.5, ..ShadowingConfig::default() },
            fading: FadingConfig { rician_k: Some(30.0), k_distance_exponent: 2.1 },
            channels: ChannelConfig { offsets_db: [0.0, -1.5, 1.0] },
            scan: ScanConfig { window_s: 2.0, gap_s: 0.2, gap_jitter_s: 0.3 },
            ..RadioConfig::default()
        },
        route: RouteConfig {
            start: Pose2::new(0.6, 0.75, 0.0),
            points: pts(&[(1.1, 0.75), (2.1, 0.75), (5.1, 0.75), (10.1, 0.75), (15.1, 0.75), (19.6, 0.75)]),
            dwell_s: 20.0,
            ..RouteConfig::default()
        },
        calibration_distances_m: d,
        calibration_samples: 100,
        fingerprint_spacing_m: Some(0.5),
        fingerprint_samples: 10,
        area: (Point2::new(0.0, 0.0), Point2::new(20.0, 1.5)),
        floor_plan: plan,
        odometry: OdometryConfig::default(),
        calibration_heading_rad: Some(0.0),
        laser: None,
    }
}

/// The thesis's experiment 5.5 as a simulation: a 7 x 5 m robotics lab
/// with brick walls and a door, beacons A, B and C on the walls (each with
/// its own true model, none given to the localizer), the robot parked for
/// 20 s at each of 11 measurement points, thesis-model odometry noise, a
/// calibration survey at 0.5-6 m and a 0.5 m fingerprint grid. The channel:
/// 2.5 dB shadowing correlated over 2 m, Rician fading (K = 6), per-channel
/// offsets, 10 % loss, and a listener deaf for 0.05-0.15 s between 1 s
/// scans.
pub fn thesis_lab() -> SimConfig {
    let mk = |id: &str, x: f64, y: f64, a: f64, n: f64| SimBeacon {
        beacon: Beacon { z_m: Some(0.7), ..Beacon::new(id, x, y) },
        // Spread across beacons like real nRF51822 modules (a few dB, +-0.3 in n).
        true_model: PathLossModel { rssi_at_1m_dbm: a, path_loss_exponent: n },
    };
    let mut plan = FloorPlan::default();
    let door = Door { side: Side::South, offset_m: 5.5, width_m: 0.9 };
    // Fixed inputs: cannot fail.
    let _ = plan.add_room("lab", Point2::new(0.0, 0.0), Point2::new(7.0, 5.0), Material::Brick, &[door]);
    SimConfig {
        beacons: vec![
            mk("A", 0.3, 0.1, -58.4, 2.25),
            mk("B", 6.9, 2.6, -61.0, 1.95),
            mk("C", 1.2, 4.9, -56.9, 2.4),
        ],
        radio: RadioConfig {
            sigma_db: 2.0,
            rx_z_m: 0.7,
            shadowing: ShadowingConfig { sigma_db: 0.0, decorrelation_m: 2.0, ..ShadowingConfig::default() },
            fading: FadingConfig { rician_k: Some(6.0), k_distance_exponent: 0.0 },
            channels: ChannelConfig { offsets_db: [0.0, -1.0, 0.8] },
            scan: ScanConfig { window_s: 1.0, gap_s: 0.05, gap_jitter_s: 0.1 },
            ..RadioConfig::default()
        },
        route: RouteConfig {
            start: Pose2::new(1.0, 1.0, 0.0),
            points: pts(&[
                (3.0, 1.0),
                (5.5, 1.2),
                (5.8, 3.8),
                (3.5, 2.5),
                (1.5, 3.9),
                (0.8, 2.2),
                (2.4, 2.0),
                (4.6, 3.2),
                (6.2, 0.8),
                (3.6, 4.2),
            ]),
            dwell_s: 20.0,
            speed_mps: 0.3,
            turn_rate_rps: 0.8,
            truth_rate_hz: 10.0,
            odom_rate_hz: 20.0,
            kidnaps: Vec::new(),
        },
        calibration_distances_m: vec![0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0],
        calibration_samples: 20,
        fingerprint_spacing_m: Some(0.5),
        fingerprint_samples: 10,
        area: (Point2::new(0.0, 0.0), Point2::new(7.0, 5.0)),
        floor_plan: plan,
        odometry: OdometryConfig::default(),
        calibration_heading_rad: None,
        laser: None,
    }
}

/// A 20 x 10 m office: brick outer walls; a 2 m corridor along the middle
/// (y 4-6); four rooms north of it and three south, with drywall
/// partitions and a 0.9 m door from each room to the corridor. Ten beacons
/// at 2.2 m: one per room, two in the corridor, one more in the large
/// south-west room. The robot (receiver at 0.3 m) drives the corridor and
/// into every room through its door, parking 3 s at each waypoint.
/// Odometry with 1 % wheel-radius and 2 % track-width errors.
pub fn office() -> Result<SimConfig> {
    let mut plan = FloorPlan::default();
    let (brick, drywall) = (Material::Brick.attenuation_db(), Material::Drywall.attenuation_db());
    let p = Point2::new;
    plan.add_room_db("building", p(0.0, 0.0), p(20.0, 10.0), brick, &[])?;
    plan.rooms.clear();
    plan.add_wall_with_gaps(p(0.0, 4.0), p(20.0, 4.0), drywall, &[(3.0, 0.9), (9.5, 0.9), (16.0, 0.9)])?;
    plan.add_wall_with_gaps(p(0.0, 6.0), p(20.0, 6.0), drywall, &[(2.0, 0.9), (7.0, 0.9), (12.0, 0.9), (17.0, 0.9)])?;
    for x in [7.0, 13.0] {
        plan.add_wall_with_gaps(p(x, 0.0), p(x, 4.0), drywall, &[])?;
    }
    for x in [5.0, 10.0, 15.0] {
        plan.add_wall_with_gaps(p(x, 6.0), p(x, 10.0), drywall, &[])?;
    }
    let room = |name: &str, lo: Point2, hi: Point2| Room { name: name.to_string(), lo, hi };
    plan.rooms = vec![
        room("S1", p(0.0, 0.0), p(7.0, 4.0)),
        room("S2", p(7.0, 0.0), p(13.0, 4.0)),
        room("S3", p(13.0, 0.0), p(20.0, 4.0)),
        room("corridor", p(0.0, 4.0), p(20.0, 6.0)),
        room("N1", p(0.0, 6.0), p(5.0, 10.0)),
        room("N2", p(5.0, 6.0), p(10.0, 10.0)),
        room("N3", p(10.0, 6.0), p(15.0, 10.0)),
        room("N4", p(15.0, 6.0), p(20.0, 10.0)),
    ];
    let spec = [
        ("S1a", 0.3, 0.3),
        ("S1b", 6.7, 3.7),
        ("S2", 10.0, 0.3),
        ("S3", 19.7, 0.3),
        ("C1", 5.0, 5.0),
        ("C2", 15.0, 5.0),
        ("N1", 0.3, 9.7),
        ("N2", 7.5, 9.7),
        ("N3", 14.7, 9.7),
        ("N4", 19.7, 9.7),
    ];
    let mut route_pts = vec![];
    for (x, north) in [(2.45, true), (3.45, false), (7.45, true), (9.95, false), (12.45, true), (16.45, false), (17.45, true)] {
        route_pts.extend([(x, 5.0), (x, if north { 8.5 } else { 2.0 }), (x, 5.0)]);
    }
    route_pts.push((19.0, 5.0));
    Ok(SimConfig {
        beacons: beacons(&spec, 2.2, spread(spec.len(), 301, -59.0, 2.0, 2.0, 0.15)),
        radio: RadioConfig {
            sigma_db: 1.5,
            loss_prob: 0.1,
            floor_dbm: -95.0,
            rx_z_m: 0.3,
            shadowing: ShadowingConfig { sigma_db: 3.0, decorrelation_m: 2.0, ..ShadowingConfig::default() },
            fading: FadingConfig { rician_k: Some(4.0), k_distance_exponent: 0.5 },
            channels: ChannelConfig { offsets_db: [0.0, -1.5, 1.0] },
            scan: ScanConfig { window_s: 1.0, gap_s: 0.1, gap_jitter_s: 0.1 },
            ..RadioConfig::default()
        },
        route: RouteConfig {
            start: Pose2::new(1.0, 5.0, 0.0),
            points: pts(&route_pts),
            dwell_s: 3.0,
            speed_mps: 0.5,
            ..RouteConfig::default()
        },
        calibration_distances_m: vec![0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0],
        calibration_samples: 30,
        fingerprint_spacing_m: Some(1.0),
        fingerprint_samples: 5,
        area: (p(0.0, 0.0), p(20.0, 10.0)),
        floor_plan: plan,
        odometry: OdometryConfig { errors: OdometryErrors::from_wheel_errors(0.01, 0.02)?, ..OdometryConfig::default() },
        calibration_heading_rad: None,
        laser: None,
    })
}

/// A 60 x 40 m warehouse hall with concrete outer walls and 8 racks of
/// shelving, each 48 m long and 1.2 m deep (y = 6 + 4 i), modelled as
/// closed rectangles of [`Material::Shelf`] faces (10 dB to cross a rack).
/// 32 beacons at 4 m: a 6 x 5 grid over the aisles plus two at the cross
/// aisles. The robot (receiver at 1 m) drives five long aisles at 1 m/s,
/// joined along the east and west cross aisles, parking 2 s at each end.
pub fn warehouse() -> Result<SimConfig> {
    let p = Point2::new;
    let mut plan = FloorPlan::default();
    plan.add_room("hall", p(0.0, 0.0), p(60.0, 40.0), Material::Concrete, &[])?;
    for i in 0..8 {
        let y = 6.0 + 4.0 * i as f64;
        plan.add_room(&format!("rack {}", i + 1), p(6.0, y), p(54.0, y + 1.2), Material::Shelf, &[])?;
    }
    let mut spec: Vec<(String, f64, f64)> = Vec::new();
    for (j, y) in [4.0, 12.6, 20.6, 28.6, 36.6].into_iter().enumerate() {
        for (i, x) in [5.0, 15.0, 25.0, 35.0, 45.0, 55.0].into_iter().enumerate() {
            spec.push((format!("W{}{}", (b'A' + j as u8) as char, i + 1), x, y));
        }
    }
    spec.push(("X1".into(), 3.0, 20.0));
    spec.push(("X2".into(), 57.0, 20.0));
    let spec_ref: Vec<(&str, f64, f64)> = spec.iter().map(|(s, x, y)| (s.as_str(), *x, *y)).collect();
    // Aisle centres: south of rack 1, then between racks 2-3, 4-5, 6-7, and north of rack 8.
    let aisles = [3.0, 12.6, 20.6, 28.6, 37.6];
    let mut route_pts = Vec::new();
    for (k, y) in aisles.into_iter().enumerate() {
        let (a, b) = if k % 2 == 0 { (3.0, 57.0) } else { (57.0, 3.0) };
        route_pts.push((a, y));
        route_pts.push((b, y));
    }
    Ok(SimConfig {
        beacons: beacons(&spec_ref, 4.0, spread(spec_ref.len(), 401, -59.0, 2.0, 2.1, 0.2)),
        radio: RadioConfig {
            sigma_db: 1.5,
            loss_prob: 0.15,
            floor_dbm: -98.0,
            rx_z_m: 1.0,
            shadowing: ShadowingConfig { sigma_db: 4.0, decorrelation_m: 3.0, ..ShadowingConfig::default() },
            fading: FadingConfig { rician_k: Some(2.0), k_distance_exponent: 0.3 },
            channels: ChannelConfig { offsets_db: [0.0, -1.0, 1.0] },
            scan: ScanConfig { window_s: 1.28, gap_s: 0.2, gap_jitter_s: 0.2 },
            ..RadioConfig::default()
        },
        route: RouteConfig {
            start: Pose2::new(3.0, 3.0, 0.0),
            points: pts(&route_pts),
            dwell_s: 2.0,
            speed_mps: 1.0,
            turn_rate_rps: 1.0,
            ..RouteConfig::default()
        },
        calibration_distances_m: vec![1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0],
        calibration_samples: 20,
        fingerprint_spacing_m: Some(2.0),
        fingerprint_samples: 5,
        area: (p(0.0, 0.0), p(60.0, 40.0)),
        floor_plan: plan,
        odometry: OdometryConfig { errors: OdometryErrors::from_wheel_errors(0.005, 0.01)?, ..OdometryConfig::default() },
        calibration_heading_rad: None,
        laser: None,
    })
}

/// The radio of the room presets (twin rooms, laser twins, room row): 1.5
/// dB per packet, 3 dB shadowing over 2 m, Rician K = 4, channel offsets,
/// 1 s scan windows with 0.1-0.2 s gaps, the receiver 0.3 m up.
fn room_radio() -> RadioConfig {
    RadioConfig {
        sigma_db: 1.5,
        rx_z_m: 0.3,
        shadowing: ShadowingConfig { sigma_db: 3.0, decorrelation_m: 2.0, ..ShadowingConfig::default() },
        fading: FadingConfig { rician_k: Some(4.0), k_distance_exponent: 0.0 },
        channels: ChannelConfig { offsets_db: [0.0, -1.0, 1.0] },
        scan: ScanConfig { window_s: 1.0, gap_s: 0.1, gap_jitter_s: 0.1 },
        ..RadioConfig::default()
    }
}

/// Two identical 6 x 5 m brick rooms, room 1 at x 0-6 and room 2 at x 8-14,
/// joined by a 2 m corridor (y 2-3) through 1 m doors in their facing
/// walls. Each room has three beacons at the same places relative to the
/// room (R1-A..C, R2-A..C): to a laser the rooms look the same, to BLE they
/// do not. The robot visits six points in room 1, is kidnapped half-way
/// through its stop at the last one to the same spot and heading in room
/// 2 (no odometry of the jump), and goes on through the same six points
/// there.
pub fn twin_rooms() -> Result<SimConfig> {
    let p = Point2::new;
    let mut plan = FloorPlan::default();
    plan.add_room("room 1", p(0.0, 0.0), p(6.0, 5.0), Material::Brick, &[Door { side: Side::East, offset_m: 2.0, width_m: 1.0 }])?;
    plan.add_room("room 2", p(8.0, 0.0), p(14.0, 5.0), Material::Brick, &[Door { side: Side::West, offset_m: 2.0, width_m: 1.0 }])?;
    plan.add_corridor("corridor", p(6.0, 2.0), p(8.0, 3.0), Material::Drywall)?;
    let rel = [("A", 0.3, 0.3), ("B", 5.7, 4.7), ("C", 0.3, 4.7)];
    let spec: Vec<(String, f64, f64)> = [(1, 0.0), (2, 8.0)]
        .into_iter()
        .flat_map(|(room, dx)| rel.iter().map(move |&(id, x, y)| (format!("R{room}-{id}"), x + dx, y)))
        .collect();
    let spec_ref: Vec<(&str, f64, f64)> = spec.iter().map(|(s, x, y)| (s.as_str(), *x, *y)).collect();
    let tour = [(3.0, 1.0), (5.0, 1.5), (4.5, 3.8), (2.0, 4.0), (1.0, 2.5), (3.0, 2.5)];
    let mut route_pts: Vec<(f64, f64)> = tour.to_vec();
    route_pts.extend(tour.iter().map(|&(x, y)| (x + 8.0, y)));
    let mut cfg = SimConfig {
        beacons: beacons(&spec_ref, 1.0, spread(spec_ref.len(), 501, -59.0, 2.0, 2.0, 0.15)),
        radio: room_radio(),
        route: RouteConfig {
            start: Pose2::new(1.0, 1.0, 0.0),
            points: pts(&route_pts),
            dwell_s: 10.0,
            ..RouteConfig::default()
        },
        calibration_distances_m: vec![0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0],
        calibration_samples: 20,
        fingerprint_spacing_m: Some(0.5),
        fingerprint_samples: 10,
        area: (p(0.0, 0.0), p(14.0, 5.0)),
        floor_plan: plan,
        odometry: OdometryConfig::default(),
        calibration_heading_rad: None,
        laser: None,
    };
    // Without the kidnapping the robot would drive from the last point of
    // room 1 to the first of room 2; stop 6 (index 6: the start is stop 0)
    // is the last one in room 1.
    let plain = Route::new(&cfg.route)?;
    let (t0, t1, _) = plain.parked[tour.len()];
    let t = 0.5 * (t0 + t1);
    let here = plain.pose_at(t);
    cfg.route.kidnaps = vec![Kidnap { t_s: t, to: Pose2::new(here.x + 8.0, here.y, here.theta) }];
    Ok(cfg)
}

/// Width of one room of [`room_row`], m (rooms are `ROW_PITCH_M` apart).
const ROW_ROOM_W: f64 = 6.0;
/// Distance between the west walls of neighbouring rooms of [`room_row`], m.
pub const ROW_PITCH_M: f64 = 7.0;

/// Beacon ids and positions.
type BeaconSpec = Vec<(String, f64, f64)>;

/// Rooms of a row in the laser presets: identical 6 x 5 m brick rooms north
/// of a 2 m corridor, each entered through a 1 m door at the same place in
/// its south wall, each furnished the same (a table, a cabinet on the north
/// wall, a pillar on the west side: they make a pose unique within a room,
/// not between rooms), each with three beacons at the same relative
/// places. Returns the plan and the beacon spec.
fn row_building(n_rooms: usize) -> Result<(FloorPlan, BeaconSpec)> {
    let p = Point2::new;
    let len = n_rooms as f64 * ROW_PITCH_M - (ROW_PITCH_M - ROW_ROOM_W);
    let mut plan = FloorPlan::default();
    let brick = Material::Brick.attenuation_db();
    // The corridor: south wall, closed ends, north wall open at the doors.
    plan.add_wall(Wall::of(Material::Brick, p(0.0, 0.0), p(len, 0.0))?);
    plan.add_wall(Wall::of(Material::Brick, p(0.0, 0.0), p(0.0, 2.0))?);
    plan.add_wall(Wall::of(Material::Brick, p(len, 0.0), p(len, 2.0))?);
    let doors: Vec<(f64, f64)> = (0..n_rooms).map(|k| (k as f64 * ROW_PITCH_M + 1.0, 1.0)).collect();
    plan.add_wall_with_gaps(p(0.0, 2.0), p(len, 2.0), brick, &doors)?;
    plan.rooms.push(Room { name: "corridor".into(), lo: p(0.0, 0.0), hi: p(len, 2.0) });
    let mut spec = Vec::new();
    for k in 0..n_rooms {
        let x0 = k as f64 * ROW_PITCH_M;
        let (lo, hi) = (p(x0, 2.0), p(x0 + ROW_ROOM_W, 7.0));
        plan.add_wall(Wall::of(Material::Brick, p(lo.x, lo.y), p(lo.x, hi.y))?);
        plan.add_wall(Wall::of(Material::Brick, p(hi.x, lo.y), p(hi.x, hi.y))?);
        plan.add_wall(Wall::of(Material::Brick, p(lo.x, hi.y), p(hi.x, hi.y))?);
        plan.rooms.push(Room { name: format!("room {}", k + 1), lo, hi });
        for (bx0, by0, bx1, by1, m) in [
            (3.5, 4.0, 4.3, 4.8, Material::Wood),  // table
            (0.3, 6.4, 1.5, 6.9, Material::Metal), // cabinet on the north wall
            (0.3, 3.4, 0.7, 3.8, Material::Concrete), // pillar
        ] {
            let (a, b) = (p(x0 + bx0, by0), p(x0 + bx1, by1));
            for (u, v) in [(p(a.x, a.y), p(b.x, a.y)), (p(b.x, a.y), p(b.x, b.y)), (p(b.x, b.y), p(a.x, b.y)), (p(a.x, b.y), p(a.x, a.y))] {
                plan.add_wall(Wall::of(m, u, v)?);
            }
        }
        for (id, bx, by) in [("A", 0.4, 2.4), ("B", 5.6, 6.6), ("C", 5.6, 2.4)] {
            spec.push((format!("R{}-{id}", k + 1), x0 + bx, by));
        }
    }
    Ok((plan, spec))
}

/// The tour of one room of [`row_building`], relative to its west wall.
const ROW_TOUR: [(f64, f64); 6] = [(2.0, 3.2), (5.0, 3.0), (5.0, 5.8), (2.5, 6.0), (1.5, 4.5), (3.0, 3.5)];

/// The seed of the shadowing of the row buildings' rooms ([`kidnap_twins`], [`room_row`]; see
/// [`super::ShadowingConfig::building_seed`]).
pub const ROW_BUILDING_SEED: u64 = 601;

/// A laser preset on [`row_building`]'s rooms: the same radio as
/// [`twin_rooms`], the thesis robot's URG-04LX at 5 Hz, 5 s stops.
fn row_config(n_rooms: usize, route_pts: Vec<(f64, f64)>) -> Result<SimConfig> {
    let (plan, spec) = row_building(n_rooms)?;
    let spec_ref: Vec<(&str, f64, f64)> = spec.iter().map(|(s, x, y)| (s.as_str(), *x, *y)).collect();
    let len = n_rooms as f64 * ROW_PITCH_M - (ROW_PITCH_M - ROW_ROOM_W);
    let p = Point2::new;
    let mut radio = room_radio();
    // One building, whatever the run's seed: the kidnapped experiment
    // learns its radio map on one drive and localizes on others.
    radio.shadowing.building_seed = Some(ROW_BUILDING_SEED);
    Ok(SimConfig {
        beacons: beacons(&spec_ref, 1.0, spread(spec_ref.len(), 601, -59.0, 2.0, 2.0, 0.15)),
        radio,
        route: RouteConfig { start: Pose2::new(3.0, 3.5, 0.0), points: pts(&route_pts), dwell_s: 5.0, ..RouteConfig::default() },
        calibration_distances_m: vec![0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0],
        calibration_samples: 20,
        fingerprint_spacing_m: Some(0.5),
        fingerprint_samples: 10,
        area: (p(0.0, 0.0), p(len, 7.0)),
        floor_plan: plan,
        odometry: OdometryConfig::default(),
        calibration_heading_rad: None,
        laser: Some(super::LaserConfig { rate_hz: 5.0, ..super::LaserConfig::default() }),
    })
}

fn tour_of(room: usize) -> impl Iterator<Item = (f64, f64)> {
    ROW_TOUR.iter().map(move |&(x, y)| (x + room as f64 * ROW_PITCH_M, y))
}

/// The laser kidnapped-robot preset: two rooms of `row_building` (x 0-6
/// and 7-13) whose laser views are the same: translated copies, doors,
/// furniture and beacons included. The robot tours room 1, and half-way
/// through its last stop there is carried to the same spot and heading in
/// room 2 (no odometry of the jump), then tours room 2. Scans, truth,
/// odometry and RSSI; `SimConfig::map_grid` is the map.
pub fn kidnap_twins() -> Result<SimConfig> {
    let mut route: Vec<(f64, f64)> = tour_of(0).collect();
    route.extend(tour_of(1));
    let mut cfg = row_config(2, route)?;
    let plain = Route::new(&cfg.route)?;
    let (t0, t1, _) = plain.parked[ROW_TOUR.len()];
    let t = 0.5 * (t0 + t1);
    let here = plain.pose_at(t);
    cfg.route.kidnaps = vec![Kidnap { t_s: t, to: Pose2::new(here.x + ROW_PITCH_M, here.y, here.theta) }];
    Ok(cfg)
}

/// Four rooms of `row_building` along a 27 m corridor: the robot tours
/// room 1, drives through the corridor into room 2 and tours it, and is
/// then carried to the same spot in room 4 and tours that. The
/// several-similar-rooms case: a laser localizer has four equally good
/// hypotheses after a kidnapping.
pub fn room_row() -> Result<SimConfig> {
    let door = |k: usize, y: f64| (k as f64 * ROW_PITCH_M + 1.5, y);
    let mut route: Vec<(f64, f64)> = tour_of(0).collect();
    route.extend([door(0, 2.8), door(0, 1.0), door(1, 1.0), door(1, 2.8)]);
    route.extend(tour_of(1));
    let n_before = route.len();
    route.extend(tour_of(3));
    let mut cfg = row_config(4, route)?;
    let plain = Route::new(&cfg.route)?;
    let (t0, t1, _) = plain.parked[n_before];
    let t = 0.5 * (t0 + t1);
    let here = plain.pose_at(t);
    cfg.route.kidnaps = vec![Kidnap { t_s: t, to: Pose2::new(here.x + 2.0 * ROW_PITCH_M, here.y, here.theta) }];
    Ok(cfg)
}
