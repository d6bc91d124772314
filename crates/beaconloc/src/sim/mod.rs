//! A scenario generator: beacons advertising on a schedule over three
//! channels, a radio channel with walls, spatially correlated shadowing and
//! Rician fading, a differential-drive robot that drives between points,
//! parks at them and can be kidnapped, ground truth, wheel odometry with
//! random and systematic errors, and calibration and fingerprint surveys
//! taken through the same channel.
//!
//! It draws from the same models the estimators score with: RSSI from
//! [`PathLossModel::rssi_at`] plus Gaussian noise in dB (the
//! [`crate::pf::RssiLogNormal`] likelihood's model), and odometry from a
//! [`crate::pf::MotionModel`] applied to the true motion. So simulation and
//! estimation cannot disagree about physics; what the simulator adds
//! (walls, correlated shadowing, fading, gaps) is what the estimators must
//! be robust to.
//!
//! - the floor plan it simulates is the world's ([`crate::world::floorplan`]: walls,
//!   rooms, doors, corridors; the [`Obstacles`] trait through which it asks what the walls attenuate).
//! - [`channel`]: [`RadioConfig`], shadowing field, fading, channels, scan gaps.
//! - [`route`]: [`RouteConfig`], [`Route`], kidnappings, odometry errors.
//! - [`presets`]: the named scenarios ([`preset`], [`PRESETS`]).
//!
//! Pure: no I/O. The CLI writes the result as a scenario folder.

pub mod channel;
pub mod laser;
pub mod presets;
pub mod route;

use rand::Rng;

use crate::error::{positive, Error, Result};
use crate::pf::MotionModel;
use crate::{Beacon, CalibrationSample, FingerprintRow, PathLossModel, Point2, RssiSample, Scenario};

pub use channel::{
    rician_power_gain, ChannelConfig, FadingConfig, RadioConfig, ScanConfig, ScanSchedule, ShadowingConfig, ShadowingField,
    ADV_CHANNELS,
};
pub use laser::{floor_plan_grid, LaserConfig, LaserNoise};
use crate::world::{FloorPlan, Obstacles};
pub use presets::{kidnap_twins, office, preset, room_row, thesis_corridor, thesis_lab, twin_rooms, warehouse, PresetInfo, PRESETS, ROW_PITCH_M};
pub use route::{Kidnap, KidnapEvent, OdometryErrors, Route, RouteConfig};

/// A simulated beacon: what the localizer is told (`beacon`) and the
/// radio truth it does not know (`true_model`, the real height).
#[derive(Debug, Clone, PartialEq)]
pub struct SimBeacon {
    /// Public description, as written to beacons.csv (id, position, height,
    /// and whatever model the localizer is given, often none).
    pub beacon: Beacon,
    /// The beacon's real path-loss parameters.
    pub true_model: PathLossModel,
}

/// The odometry the simulated robot reports: the thesis motion model's
/// noise parameters (what [`SimConfig::odometry_noise`] builds, for callers
/// that do not bring their own [`MotionModel`]) and systematic errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryConfig {
    /// `alpha1..alpha4` of [`crate::pf::ThesisOdometry`] (thesis eq. 3.18-3.20).
    pub alpha: [f64; 4],
    /// Wheel-radius and track-width scale errors.
    pub errors: OdometryErrors,
}

impl Default for OdometryConfig {
    /// The thesis model with `alpha = THESIS_ALPHA` (the CLI's
    /// default) and no systematic error.
    fn default() -> Self {
        OdometryConfig { alpha: crate::pf::motion::THESIS_ALPHA, errors: OdometryErrors::default() }
    }
}

/// Everything a simulation needs.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// The beacons.
    pub beacons: Vec<SimBeacon>,
    /// Radio parameters.
    pub radio: RadioConfig,
    /// The robot's route.
    pub route: RouteConfig,
    /// Distances of the calibration survey, m (empty: no calibration.csv).
    pub calibration_distances_m: Vec<f64>,
    /// Samples per beacon and distance in the calibration survey.
    pub calibration_samples: usize,
    /// Fingerprint survey: grid spacing, m, over `area` (None: no survey).
    pub fingerprint_spacing_m: Option<f64>,
    /// Advertisements recorded per beacon at each survey point.
    pub fingerprint_samples: usize,
    /// The area of the survey grid: lower-left and upper-right corners.
    pub area: (Point2, Point2),
    /// Walls and rooms (empty by default: open space).
    pub floor_plan: FloorPlan,
    /// Odometry noise and systematic errors.
    pub odometry: OdometryConfig,
    /// Direction from each beacon along which the calibration survey walks
    /// away, rad; `None` (the default): the direction, of 16, with line of
    /// sight to the most survey distances.
    pub calibration_heading_rad: Option<f64>,
    /// A laser range finder on the robot (None, the default: no scans).
    pub laser: Option<LaserConfig>,
}

impl Default for SimConfig {
    /// No beacons (add some), the default radio and route, no surveys.
    fn default() -> Self {
        SimConfig {
            beacons: Vec::new(),
            radio: RadioConfig::default(),
            route: RouteConfig::default(),
            calibration_distances_m: Vec::new(),
            calibration_samples: 0,
            fingerprint_spacing_m: None,
            fingerprint_samples: 0,
            area: (Point2::new(0.0, 0.0), Point2::new(1.0, 1.0)),
            floor_plan: FloorPlan::default(),
            odometry: OdometryConfig::default(),
            calibration_heading_rad: None,
            laser: None,
        }
    }
}

impl SimConfig {
    /// Checks the whole configuration: radio, route, floor plan, beacons,
    /// surveys.
    pub fn validate(&self) -> Result<()> {
        self.radio.validate()?;
        self.route.validate()?;
        self.floor_plan.validate()?;
        self.odometry.errors.validate()?;
        crate::pf::ThesisOdometry::new(self.odometry.alpha)?;
        if self.beacons.is_empty() {
            return Err(Error::NotEnoughData("no beacons".into()));
        }
        for b in &self.beacons {
            if !b.beacon.position.is_finite() {
                return Err(Error::NonFinite("beacon position"));
            }
            if let Some(z) = b.beacon.z_m {
                crate::error::finite("beacon z", z)?;
            }
            crate::error::finite("true_model.rssi_at_1m", b.true_model.rssi_at_1m_dbm)?;
            positive("true_model.path_loss_exponent", b.true_model.path_loss_exponent)?;
        }
        for &d in &self.calibration_distances_m {
            positive("calibration distance", d)?;
        }
        if let Some(h) = self.fingerprint_spacing_m {
            positive("fingerprint_spacing_m", h)?;
        }
        let (lo, hi) = self.area;
        if !lo.is_finite() || !hi.is_finite() {
            return Err(Error::NonFinite("area"));
        }
        if let Some(h) = self.calibration_heading_rad {
            crate::error::finite("calibration_heading_rad", h)?;
        }
        if let Some(l) = &self.laser {
            l.validate()?;
        }
        let far = |p: Point2| p.x.abs() > MAX_COORD_M || p.y.abs() > MAX_COORD_M;
        let too_far = self.beacons.iter().any(|b| far(b.beacon.position))
            || self.route.points.iter().any(|&p| far(p))
            || far(self.route.start.position())
            || self.route.kidnaps.iter().any(|k| far(k.to.position()))
            || far(lo)
            || far(hi)
            || self.floor_plan.walls.iter().any(|w| far(w.a) || far(w.b))
            || self.calibration_distances_m.iter().any(|&d| d > MAX_COORD_M);
        if too_far {
            return Err(Error::InvalidParameter {
                name: "coordinates",
                value: format!("beyond {MAX_COORD_M} m"),
                why: "every position must lie within 100 km of the origin",
            });
        }
        if let Some(l) = &self.laser {
            let values = self.expected_duration_s() * l.rate_hz * l.spec.n_beams as f64;
            if values > MAX_LASER_VALUES {
                return Err(Error::InvalidParameter {
                    name: "laser",
                    value: format!("about {values:.3e} ranges ({:.1} GB)", values * 8.0 / 1e9),
                    why: "the simulation's laser would generate more than 1e8 ranges: check its rate_hz and n_beams",
                });
            }
        }
        let rows = self.expected_rows()?;
        if rows > MAX_ROWS {
            return Err(Error::InvalidParameter {
                name: "size",
                value: format!("about {rows:.3e} rows"),
                why: "the simulation would generate more than 5e7 rows: check the route's speed, rates, survey spacing and samples",
            });
        }
        Ok(())
    }

    /// About how many rows (advertisements, truth, odometry, calibration and
    /// fingerprint samples) a run generates: the route's length over its
    /// speeds, times the rates.
    pub fn expected_rows(&self) -> Result<f64> {
        let r = &self.route;
        let dur = self.expected_duration_s();
        let per_s = r.truth_rate_hz + r.odom_rate_hz + self.beacons.len() as f64 / self.radio.adv_interval_s;
        let survey = self.calibration_distances_m.len() as f64 * self.calibration_samples as f64 * self.beacons.len() as f64;
        let grid = match self.fingerprint_spacing_m {
            Some(h) => {
                let (lo, hi) = self.area;
                ((hi.x - lo.x) / h).max(0.0) * ((hi.y - lo.y) / h).max(0.0) * self.fingerprint_samples as f64 * self.beacons.len() as f64
            }
            None => 0.0,
        };
        Ok(dur * per_s + survey + grid)
    }

    /// About how long the route takes, s: its legs over the speed, a half
    /// turn at each point, the dwells.
    pub fn expected_duration_s(&self) -> f64 {
        let r = &self.route;
        let mut dur = r.dwell_s * (r.points.len() + 1) as f64;
        let mut at = r.start.position();
        for p in &r.points {
            // A turn is at most half a revolution.
            dur += at.distance(p) / r.speed_mps + std::f64::consts::PI / r.turn_rate_rps;
            at = *p;
        }
        for k in &r.kidnaps {
            dur += k.to.position().distance(&at) / r.speed_mps + std::f64::consts::PI / r.turn_rate_rps;
        }
        dur
    }

    /// The occupancy grid of the floor plan over `area` plus a 0.5 m margin,
    /// at 5 cm with walls 10 cm thick: the `map.yaml` a mapping run would
    /// give (see [`floor_plan_grid`]).
    pub fn map_grid(&self) -> Result<crate::world::grid::OccupancyGrid> {
        let (lo, hi) = self.area;
        let m = 0.5;
        floor_plan_grid(&self.floor_plan, Point2::new(lo.x - m, lo.y - m), Point2::new(hi.x + m, hi.y + m), 0.05, 0.1)
    }

    /// The thesis odometry model of `self.odometry.alpha`.
    pub fn odometry_noise(&self) -> Result<crate::pf::ThesisOdometry> {
        crate::pf::ThesisOdometry::new(self.odometry.alpha)
    }
}

/// Coordinates (beacons, route, area, walls) must lie within this distance
/// of the origin, m (the crate's bound; the shadowing field's phases stay
/// accurate within it too).
pub use crate::MAX_COORD_M;

/// The most rows (advertisements, truth, odometry and survey samples
/// together) one simulation may generate: a typo in a configuration (a
/// speed of 1e-9 m/s) must give an error, not exhaust the memory.
pub const MAX_ROWS: f64 = 5e7;

/// The most laser ranges (sweeps times beams) one simulation may generate:
/// 1e8, 0.8 GB of f64 (a day of a 10 Hz, 682-beam URG-04LX is 5.9e8: long
/// runs go without the laser, or at a lower rate).
pub const MAX_LASER_VALUES: f64 = 1e8;

/// What the simulator also knows beside the scenario: for reports.
#[derive(Debug, Clone, PartialEq)]
pub struct SimTruth {
    /// Advertisements sent.
    pub advertisements: usize,
    /// Advertisements received (= rows of rssi).
    pub received: usize,
    /// Parked intervals `(t_start, t_end, point)`.
    pub parked: Vec<(f64, f64, Point2)>,
    /// Kidnappings, in time order.
    pub kidnaps: Vec<KidnapEvent>,
    /// Advertisements sent while the receiver was between scans.
    pub missed_in_scan_gaps: usize,
    /// Advertisements lost to random packet loss.
    pub lost: usize,
    /// Advertisements that arrived below the sensitivity floor.
    pub below_floor: usize,
}

fn slant_range(b: &Beacon, rx_z_m: f64, p: Point2) -> f64 {
    let dz = b.z_m.map(|z| z - rx_z_m).unwrap_or(0.0);
    let d = b.position.distance(&p);
    (d * d + dz * dz).sqrt()
}

/// The deterministic part of one beacon's channel at a receiver position:
/// minus the walls, plus its shadowing. Remembers the last position, as a
/// parked receiver asks for the same one many times.
struct LinkCache<'a, O: Obstacles + ?Sized> {
    beacon: &'a Beacon,
    field: &'a ShadowingField,
    obstacles: &'a O,
    last: Option<(Point2, f64)>,
}

impl<O: Obstacles + ?Sized> LinkCache<'_, O> {
    fn extra_db(&mut self, p: Point2) -> f64 {
        match self.last {
            Some((q, v)) if q == p => v,
            _ => {
                let v = self.field.value_db(p) - self.obstacles.attenuation_db(self.beacon.position, p);
                self.last = Some((p, v));
                v
            }
        }
    }
}

/// Runs the simulation with the walls of `cfg.floor_plan`: see
/// [`simulate_with`].
pub fn simulate<M: MotionModel, R: Rng + ?Sized>(
    cfg: &SimConfig,
    odom_noise: &M,
    rng: &mut R,
) -> Result<(Scenario, SimTruth)> {
    simulate_with(cfg, &cfg.floor_plan, odom_noise, rng)
}

/// Runs the simulation: advertisements and their reception along the route,
/// ground truth, odometry corrupted by `odom_noise` (after the systematic
/// errors of `cfg.odometry.errors`), and the calibration and fingerprint
/// surveys, with `obstacles` as the walls (`cfg.floor_plan` is not used:
/// pass it, or an occupancy grid, or [`crate::world::NoObstacles`]).
///
/// The random stream is consumed in a fixed order (shadowing fields, scan
/// schedule, odometry, advertisements beacon by beacon, calibration,
/// fingerprints), so the same seed gives the same scenario.
///
/// Surveys: the calibration survey records `calibration_samples` received
/// packets per beacon and distance (a person waits for them; packet loss
/// and scan gaps only cost time), at the beacon's height so distance is
/// range, walking away along `calibration_heading_rad`. The fingerprint
/// survey listens to `fingerprint_samples` advertisements per beacon and
/// point and keeps those received. Both see the same shadowing fields,
/// walls and fading as the robot.
pub fn simulate_with<M: MotionModel, O: Obstacles + ?Sized, R: Rng + ?Sized>(
    cfg: &SimConfig,
    obstacles: &O,
    odom_noise: &M,
    rng: &mut R,
) -> Result<(Scenario, SimTruth)> {
    cfg.validate()?;
    let route = Route::new(&cfg.route)?;
    let duration = route.duration_s();
    let radio = &cfg.radio;

    let mut building_rng = radio.shadowing.building_seed.map(crate::seeded_rng);
    let fields: Vec<ShadowingField> = cfg
        .beacons
        .iter()
        .map(|_| {
            if radio.shadowing.sigma_db <= 0.0 {
                return Ok(ShadowingField::zero());
            }
            match building_rng.as_mut() {
                Some(b) => ShadowingField::new(&radio.shadowing, b),
                None => ShadowingField::new(&radio.shadowing, rng),
            }
        })
        .collect::<Result<_>>()?;
    let scan = ScanSchedule::new(&radio.scan, duration, rng)?;

    let truth = route.truth(cfg.route.truth_rate_hz);
    let odom = route.odometry(cfg.route.odom_rate_hz, &cfg.odometry.errors, odom_noise, rng);

    // Advertisements: each beacon starts at a random phase and channel.
    let mut rssi = Vec::new();
    let mut st = SimTruth {
        advertisements: 0,
        received: 0,
        parked: route.parked.clone(),
        kidnaps: route.kidnaps.clone(),
        missed_in_scan_gaps: 0,
        lost: 0,
        below_floor: 0,
    };
    for (bi, sb) in cfg.beacons.iter().enumerate() {
        let mut link = LinkCache { beacon: &sb.beacon, field: &fields[bi], obstacles, last: None };
        let mut t = rng.random::<f64>() * radio.adv_interval_s;
        let mut channel = rng.random_range(0..3usize);
        while t <= duration {
            st.advertisements += 1;
            if !scan.listening(t) {
                st.missed_in_scan_gaps += 1;
            } else if rng.random::<f64>() < radio.loss_prob {
                st.lost += 1;
            } else {
                let p = route.pose_at(t).position();
                let r = slant_range(&sb.beacon, radio.rx_z_m, p);
                let extra = link.extra_db(p) + radio.channels.offsets_db[channel];
                match radio.draw_rssi_with(&sb.true_model, r, extra, rng) {
                    Some(v) => rssi.push(RssiSample { t_s: t, beacon: bi, rssi_dbm: v }),
                    None => st.below_floor += 1,
                }
            }
            channel = (channel + 1) % 3;
            t += radio.adv_interval_s + rng.random::<f64>() * radio.adv_jitter_s;
        }
    }
    rssi.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    st.received = rssi.len();

    let calibration = calibration_survey(cfg, &fields, obstacles, rng);
    let fingerprints = fingerprint_survey(cfg, &fields, obstacles, rng);
    // Last, so a laser leaves every other series of a seed unchanged. It
    // sees `cfg.floor_plan` whatever `obstacles` the radio was given.
    let scans = match &cfg.laser {
        Some(l) => laser::scans(&cfg.floor_plan, l, &route, rng)?,
        None => Vec::new(),
    };

    let scenario = Scenario {
        beacons: cfg.beacons.iter().map(|b| b.beacon.clone()).collect(),
        rssi,
        odom,
        truth,
        calibration,
        fingerprints,
        scans,
    };
    Ok((scenario, st))
}

/// The calibration direction for `beacon`: `cfg.calibration_heading_rad`,
/// or the first of 16 directions with line of sight to the most survey
/// distances.
pub fn calibration_heading<O: Obstacles + ?Sized>(cfg: &SimConfig, beacon: &Beacon, obstacles: &O) -> f64 {
    if let Some(h) = cfg.calibration_heading_rad {
        return h;
    }
    let mut best = (0usize, 0.0);
    for i in 0..16 {
        let h = i as f64 * std::f64::consts::TAU / 16.0;
        let los = cfg
            .calibration_distances_m
            .iter()
            .filter(|&&d| {
                let q = Point2::new(beacon.position.x + d * h.cos(), beacon.position.y + d * h.sin());
                obstacles.attenuation_db(beacon.position, q) == 0.0
            })
            .count();
        if los > best.0 {
            best = (los, h);
        }
    }
    best.1
}

fn calibration_survey<O: Obstacles + ?Sized, R: Rng + ?Sized>(
    cfg: &SimConfig,
    fields: &[ShadowingField],
    obstacles: &O,
    rng: &mut R,
) -> Vec<CalibrationSample> {
    let radio = &cfg.radio;
    let mut out = Vec::new();
    for (bi, sb) in cfg.beacons.iter().enumerate() {
        let h = calibration_heading(cfg, &sb.beacon, obstacles);
        let mut channel = 0usize;
        for &d in &cfg.calibration_distances_m {
            let p = Point2::new(sb.beacon.position.x + d * h.cos(), sb.beacon.position.y + d * h.sin());
            let base = fields[bi].value_db(p) - obstacles.attenuation_db(sb.beacon.position, p);
            let mut got = 0;
            // A patient surveyor, but not an endless one below the floor.
            for _ in 0..cfg.calibration_samples.saturating_mul(20) {
                if got == cfg.calibration_samples {
                    break;
                }
                let extra = base + radio.channels.offsets_db[channel];
                channel = (channel + 1) % 3;
                if let Some(v) = radio.draw_rssi_with(&sb.true_model, d, extra, rng) {
                    out.push(CalibrationSample { beacon: bi, distance_m: d, rssi_dbm: v });
                    got += 1;
                }
            }
        }
    }
    out
}

fn fingerprint_survey<O: Obstacles + ?Sized, R: Rng + ?Sized>(
    cfg: &SimConfig,
    fields: &[ShadowingField],
    obstacles: &O,
    rng: &mut R,
) -> Vec<FingerprintRow> {
    let radio = &cfg.radio;
    let mut out = Vec::new();
    let Some(h) = cfg.fingerprint_spacing_m else { return out };
    // The grid starts half a spacing in from the corners.
    let (lo, hi) = cfg.area;
    let nx = ((hi.x - lo.x) / h).floor().max(0.0) as usize;
    let ny = ((hi.y - lo.y) / h).floor().max(0.0) as usize;
    for i in 0..nx {
        for j in 0..ny {
            let p = Point2::new(lo.x + (i as f64 + 0.5) * h, lo.y + (j as f64 + 0.5) * h);
            for (bi, sb) in cfg.beacons.iter().enumerate() {
                let r = slant_range(&sb.beacon, radio.rx_z_m, p);
                let base = fields[bi].value_db(p) - obstacles.attenuation_db(sb.beacon.position, p);
                for k in 0..cfg.fingerprint_samples {
                    if rng.random::<f64>() < radio.loss_prob {
                        continue;
                    }
                    let extra = base + radio.channels.offsets_db[k % 3];
                    if let Some(v) = radio.draw_rssi_with(&sb.true_model, r, extra, rng) {
                        out.push(FingerprintRow { x_m: p.x, y_m: p.y, beacon: bi, rssi_dbm: v });
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pf::ThesisOdometry;
    use crate::world::{Material, NoObstacles, Wall};
    use crate::Pose2;

    fn run(seed: u64) -> (Scenario, SimTruth) {
        let noise = ThesisOdometry::new(crate::pf::motion::THESIS_ALPHA).unwrap();
        simulate(&thesis_lab(), &noise, &mut crate::seeded_rng(seed)).unwrap()
    }

    fn mean_sd(v: &[f64]) -> (f64, f64) {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        (m, (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)).sqrt())
    }

    #[test]
    fn same_seed_same_scenario_other_seed_differs() {
        assert_eq!(run(5), run(5));
        assert_ne!(run(5).0.rssi, run(6).0.rssi);
        for p in PRESETS {
            let cfg = preset(p.name).unwrap();
            let noise = cfg.odometry_noise().unwrap();
            let a = simulate(&cfg, &noise, &mut crate::seeded_rng(9)).unwrap();
            let b = simulate(&cfg, &noise, &mut crate::seeded_rng(9)).unwrap();
            assert_eq!(a, b, "preset {}", p.name);
        }
    }

    #[test]
    fn route_parks_at_every_point_and_truth_follows_it() {
        let cfg = thesis_lab();
        let route = Route::new(&cfg.route).unwrap();
        assert_eq!(route.parked.len(), cfg.route.points.len() + 1);
        for (a, b, p) in &route.parked {
            let mid = route.pose_at(0.5 * (a + b)).position();
            assert!(mid.distance(p) < 1e-9);
        }
        let (s, truth) = run(1);
        assert!((s.truth.last().unwrap().t_s - route.duration_s()).abs() <= 0.1);
        // About 10 advertisements per second per beacon.
        let expected = 3.0 * route.duration_s() / 0.105;
        assert!((truth.advertisements as f64 - expected).abs() < 0.02 * expected, "{}", truth.advertisements);
        // Scan gaps of 0.05 + U(0, 0.1) s after each 1 s window: 1/11 deaf;
        // then 10 % lost; nothing falls below -100 dBm in a 7 x 5 m lab.
        let deaf = truth.missed_in_scan_gaps as f64 / truth.advertisements as f64;
        assert!((deaf - 0.1 / 1.1).abs() < 0.01, "{deaf}");
        let lost = truth.lost as f64 / (truth.advertisements - truth.missed_in_scan_gaps) as f64;
        assert!((lost - 0.1).abs() < 0.015, "{lost}");
        assert_eq!(truth.received + truth.lost + truth.missed_in_scan_gaps + truth.below_floor, truth.advertisements);
        assert_eq!(truth.received, s.rssi.len());
        assert!(s.rssi.iter().all(|r| r.rssi_dbm == r.rssi_dbm.round()), "integer dBm");
    }

    #[test]
    fn odometry_is_exact_while_parked() {
        let (s, _) = run(3);
        let cfg = thesis_lab();
        let parked_end = (cfg.route.dwell_s * cfg.route.odom_rate_hz) as usize;
        assert!(s.odom[..parked_end].iter().all(|o| o.pose_in_odom == Pose2::default()));
        let last = s.odom.last().unwrap().pose_in_odom;
        assert!(last.x.is_finite() && last.y.is_finite());
    }

    #[test]
    fn bad_config_is_rejected() {
        let noise = ThesisOdometry::new([0.0; 4]).unwrap();
        let bad: [fn(&mut SimConfig); 19] = [
            |c| c.radio.loss_prob = 1.0,
            |c| c.route.speed_mps = 0.0,
            |c| c.route.points[0] = Point2::new(f64::NAN, 0.0),
            |c| c.radio.shadowing.decorrelation_m = -1.0,
            |c| c.radio.fading.rician_k = Some(f64::INFINITY),
            |c| c.radio.channels.offsets_db[1] = f64::NAN,
            |c| c.radio.scan.window_s = 0.0,
            |c| c.odometry.errors.translation_scale = -1.0,
            |c| c.beacons.clear(),
            |c| c.beacons[0].true_model.path_loss_exponent = 0.0,
            |c| c.calibration_distances_m.push(0.0),
            |c| c.route.kidnaps.push(Kidnap { t_s: f64::NAN, to: Pose2::default() }),
            |c| c.route.speed_mps = 1e-9,
            |c| c.fingerprint_spacing_m = Some(1e-4),
            |c| c.beacons[0].beacon.position.x = 1e9,
            |c| c.radio.shadowing.modes = usize::MAX,
            |c| c.radio.shadowing.decorrelation_m = 1e-9,
            |c| c.fingerprint_samples = usize::MAX,
            |c| c.calibration_samples = usize::MAX,
        ];
        for (i, f) in bad.iter().enumerate() {
            let mut cfg = thesis_lab();
            f(&mut cfg);
            assert!(simulate(&cfg, &noise, &mut crate::seeded_rng(0)).is_err(), "case {i}");
        }
    }

    /// Three beacons and a receiver driving 4 km in a straight line (2000
    /// correlation lengths of 2 m: the mean of the shadowing over the run
    /// then has a standard deviation of about sigma sqrt(2 L / D) = 0.13 dB
    /// for sigma = 4 dB):
    /// residuals of the received RSSI against the true model, with the
    /// receiver's x for each.
    fn long_run(radio: RadioConfig) -> Vec<Vec<(f64, f64)>> {
        long_run_seed(radio, 42)
    }

    fn long_run_seed(radio: RadioConfig, seed: u64) -> Vec<Vec<(f64, f64)>> {
        let mk = |id: &str, x: f64, y: f64, a: f64, n: f64| SimBeacon {
            beacon: Beacon::new(id, x, y),
            true_model: PathLossModel { rssi_at_1m_dbm: a, path_loss_exponent: n },
        };
        let cfg = SimConfig {
            beacons: vec![mk("a", 0.0, 30.0, -59.0, 2.0), mk("b", 2000.0, -20.0, -62.0, 2.3), mk("c", 4000.0, 5.0, -57.0, 1.8)],
            radio,
            route: RouteConfig { points: vec![Point2::new(4000.0, 0.0)], dwell_s: 0.0, speed_mps: 1.0, ..RouteConfig::default() },
            ..SimConfig::default()
        };
        let noise = ThesisOdometry::new([0.0; 4]).unwrap();
        let (s, truth) = simulate(&cfg, &noise, &mut crate::seeded_rng(seed)).unwrap();
        assert_eq!(truth.received, truth.advertisements);
        let route = Route::new(&cfg.route).unwrap();
        let mut out = vec![Vec::new(); 3];
        for r in &s.rssi {
            let p = route.pose_at(r.t_s).position();
            let b = &cfg.beacons[r.beacon];
            let expect = b.true_model.rssi_at(b.beacon.position.distance(&p));
            out[r.beacon].push((p.x, r.rssi_dbm - expect));
        }
        out
    }

    /// The decorrelation distance: least-squares fit of `ln rho(d) = -d / L`
    /// to the empirical autocorrelation in 0.2 m lag bins, over the lags
    /// where `rho > 1/e` (the far lags' logarithms are noisy; over 8 seeds
    /// x 3 beacons this estimator's spread was 6.5 % with 512 modes).
    fn correlation_length(v: &[(f64, f64)]) -> f64 {
        let (m, sd) = mean_sd(&v.iter().map(|x| x.1).collect::<Vec<_>>());
        let bin = 0.2;
        let nb = 40;
        let mut sum = vec![0.0; nb];
        let mut cnt = vec![0usize; nb];
        for i in 0..v.len() {
            for j in i + 1..v.len() {
                let d = v[j].0 - v[i].0;
                let k = (d / bin).floor() as usize;
                if k >= nb {
                    break;
                }
                sum[k] += (v[i].1 - m) * (v[j].1 - m);
                cnt[k] += 1;
            }
        }
        let (mut sdd, mut sdl) = (0.0, 0.0);
        for k in 0..nb {
            let rho = sum[k] / cnt[k] as f64 / (sd * sd);
            let d = (k as f64 + 0.5) * bin;
            if rho > (-1.0f64).exp() {
                sdd += d * d;
                sdl += d * rho.ln();
            }
        }
        -sdd / sdl
    }

    fn shadowing_only(sigma_db: f64, decorrelation_m: f64) -> RadioConfig {
        RadioConfig {
            sigma_db: 0.0,
            loss_prob: 0.0,
            floor_dbm: -1e6,
            integer_dbm: false,
            shadowing: ShadowingConfig { sigma_db, decorrelation_m, ..ShadowingConfig::default() },
            ..RadioConfig::default()
        }
    }

    #[test]
    fn shadowing_matches_the_configured_model_on_a_long_run() {
        for (sigma, dc) in [(4.0, 2.0), (3.0, 1.0)] {
            for (b, v) in long_run(shadowing_only(sigma, dc)).iter().enumerate() {
                assert!(v.len() > 36_000);
                let (mean, sd) = mean_sd(&v.iter().map(|x| x.1).collect::<Vec<_>>());
                assert!(mean.abs() < 0.5, "beacon {b}: mean path-loss error {mean} dB");
                assert!((sd / sigma - 1.0).abs() < 0.1, "beacon {b}: sigma {sd} vs {sigma}");
                let l = correlation_length(v);
                eprintln!("shadowing sigma {sigma} dB, L {dc} m, beacon {b}: mean {mean:.3} dB, sigma {sd:.3} dB, L {l:.3} m");
                assert!((l / dc - 1.0).abs() < 0.2, "beacon {b}: correlation length {l} vs {dc}");
            }
        }
    }

    #[test]
    fn the_whole_channel_adds_up_on_a_long_run() {
        // Rayleigh fading (mean -2.51 dB, sd 5.57 dB), 2 dB receiver noise,
        // 3 dB shadowing, integer rounding (variance 1/12), a receiver offset
        // and channel offsets averaging zero.
        let radio = RadioConfig {
            sigma_db: 2.0,
            integer_dbm: true,
            rx_offset_db: 1.5,
            fading: FadingConfig { rician_k: Some(0.0), k_distance_exponent: 0.0 },
            channels: ChannelConfig { offsets_db: [-1.0, 0.0, 1.0] },
            ..shadowing_only(3.0, 2.0)
        };
        let rayleigh_mean = -10.0 * 0.5772156649 / std::f64::consts::LN_10;
        let rayleigh_sd = 5.57;
        let want_sd = (9.0f64 + rayleigh_sd * rayleigh_sd + 4.0 + 2.0 / 3.0 + 1.0 / 12.0).sqrt();
        for (b, v) in long_run(radio).iter().enumerate() {
            let (mean, sd) = mean_sd(&v.iter().map(|x| x.1).collect::<Vec<_>>());
            eprintln!("whole channel, beacon {b}: mean {mean:.3} dB (want {:.3}), sd {sd:.3} dB (want {want_sd:.3})", rayleigh_mean + 1.5);
            assert!((mean - rayleigh_mean - 1.5).abs() < 0.5, "beacon {b}: mean {mean}");
            assert!((sd / want_sd - 1.0).abs() < 0.05, "beacon {b}: sd {sd} vs {want_sd}");
        }
    }

    #[test]
    fn revisiting_a_point_sees_the_same_shadowing() {
        // Drive away and come back: the channel's mean at the start point is
        // the same both times, because shadowing is a function of position.
        let cfg = SimConfig {
            beacons: vec![SimBeacon { beacon: Beacon::new("a", 0.0, 3.0), true_model: PathLossModel { rssi_at_1m_dbm: -59.0, path_loss_exponent: 2.0 } }],
            radio: RadioConfig { sigma_db: 0.0, ..shadowing_only(4.0, 1.0) },
            route: RouteConfig { points: vec![Point2::new(30.0, 0.0), Point2::new(0.0, 0.0)], dwell_s: 5.0, speed_mps: 1.0, ..RouteConfig::default() },
            ..SimConfig::default()
        };
        let (s, _) = simulate(&cfg, &ThesisOdometry::new([0.0; 4]).unwrap(), &mut crate::seeded_rng(3)).unwrap();
        let route = Route::new(&cfg.route).unwrap();
        let at = |k: usize| -> Vec<f64> {
            let (a, b, _) = route.parked[k];
            s.rssi.iter().filter(|r| r.t_s >= a && r.t_s <= b).map(|r| r.rssi_dbm).collect()
        };
        let (first, last) = (at(0), at(2));
        assert!(first.iter().chain(&last).all(|&v| v == first[0]), "{first:?} {last:?}");
        assert!(at(1).iter().all(|&v| v != first[0]));
    }

    #[test]
    fn a_building_seed_gives_every_run_the_same_shadowing() {
        // Parked at one point: without noise the RSSI there is the path
        // loss plus that beacon's shadowing at the point.
        let cfg = |building_seed| SimConfig {
            beacons: vec![SimBeacon { beacon: Beacon::new("a", 0.0, 3.0), true_model: PathLossModel { rssi_at_1m_dbm: -59.0, path_loss_exponent: 2.0 } }],
            radio: RadioConfig {
                sigma_db: 0.0,
                shadowing: ShadowingConfig { building_seed, ..shadowing_only(4.0, 1.0).shadowing },
                ..shadowing_only(4.0, 1.0)
            },
            route: RouteConfig { points: vec![Point2::new(2.0, 1.0)], dwell_s: 2.0, speed_mps: 1.0, ..RouteConfig::default() },
            ..SimConfig::default()
        };
        let first = |c: &SimConfig, seed: u64| {
            let (s, _) = simulate(c, &ThesisOdometry::new([0.0; 4]).unwrap(), &mut crate::seeded_rng(seed)).unwrap();
            s.rssi.last().unwrap().rssi_dbm
        };
        let fixed = cfg(Some(9));
        assert_eq!(first(&fixed, 1), first(&fixed, 2));
        assert_ne!(first(&fixed, 1), first(&cfg(Some(10)), 1));
        let per_run = cfg(None);
        assert_ne!(first(&per_run, 1), first(&per_run, 2));
    }

    #[test]
    fn walls_cost_their_attenuation_per_wall_crossed() {
        let base = SimConfig {
            beacons: vec![SimBeacon { beacon: Beacon::new("a", 0.0, 0.0), true_model: PathLossModel { rssi_at_1m_dbm: -59.0, path_loss_exponent: 2.0 } }],
            radio: RadioConfig { floor_dbm: -200.0, fading: FadingConfig { rician_k: Some(3.0), k_distance_exponent: 0.0 }, ..RadioConfig::default() },
            route: RouteConfig { start: Pose2::new(6.0, 0.0, 0.0), dwell_s: 30.0, ..RouteConfig::default() },
            calibration_distances_m: vec![1.0, 8.0],
            calibration_samples: 10,
            calibration_heading_rad: Some(0.0),
            ..SimConfig::default()
        };
        let noise = ThesisOdometry::new([0.0; 4]).unwrap();
        let (open, _) = simulate(&base, &noise, &mut crate::seeded_rng(1)).unwrap();
        let mut walled = base.clone();
        for x in [2.0, 3.0, 4.0] {
            walled.floor_plan.add_wall(Wall::new(Point2::new(x, -1.0), Point2::new(x, 1.0), 4.0).unwrap());
        }
        walled.floor_plan.add_wall(Wall::of(Material::Concrete, Point2::new(7.0, -1.0), Point2::new(7.0, 1.0)).unwrap());
        let (w, _) = simulate(&walled, &noise, &mut crate::seeded_rng(1)).unwrap();
        // Walls draw no random numbers: the same packets, each 12 dB weaker
        // (integer losses, so rounding to integer dBm keeps the difference).
        assert_eq!(open.rssi.len(), w.rssi.len());
        for (a, b) in open.rssi.iter().zip(&w.rssi) {
            assert_eq!(a.rssi_dbm - b.rssi_dbm, 12.0);
        }
        // The calibration survey at 1 m crosses nothing; at 8 m all four walls.
        for (a, b) in open.calibration.iter().zip(&w.calibration) {
            let want = if a.distance_m == 1.0 { 0.0 } else { 12.0 + 12.0 };
            assert_eq!(a.rssi_dbm - b.rssi_dbm, want);
        }
        // Through the trait, any obstacle model plugs in.
        let (none, _) = simulate_with(&walled, &NoObstacles, &noise, &mut crate::seeded_rng(1)).unwrap();
        assert_eq!(none, open);
    }

    #[test]
    fn the_calibration_survey_walks_away_in_line_of_sight() {
        let cfg = preset("office").unwrap();
        for b in &cfg.beacons {
            let h = calibration_heading(&cfg, &b.beacon, &cfg.floor_plan);
            let p = Point2::new(b.beacon.position.x + h.cos(), b.beacon.position.y + h.sin());
            assert_eq!(cfg.floor_plan.attenuation_db(b.beacon.position, p), 0.0, "beacon {}", b.beacon.id);
        }
        let noise = cfg.odometry_noise().unwrap();
        let (s, _) = simulate(&cfg, &noise, &mut crate::seeded_rng(0)).unwrap();
        for (bi, _) in cfg.beacons.iter().enumerate() {
            for &d in &cfg.calibration_distances_m {
                let n = s.calibration.iter().filter(|c| c.beacon == bi && c.distance_m == d).count();
                assert_eq!(n, cfg.calibration_samples);
            }
        }
    }

    /// The point of the laser presets: at the kidnapping the laser sees
    /// (almost) the same before and after, the map has the rooms free and
    /// the walls occupied, and the simulated sweeps match the map.
    #[test]
    fn laser_twins_look_the_same_to_a_laser() {
        for name in ["kidnap-twins", "room-row"] {
            let cfg = preset(name).unwrap();
            let spec = cfg.laser.unwrap().spec;
            let k = cfg.route.kidnaps[0];
            let route = Route::new(&cfg.route).unwrap();
            let before = route.pose_at(k.t_s - 0.01);
            let after = route.pose_at(k.t_s);
            assert!(before.position().distance(&after.position()) > 6.9, "{name}: a real jump");
            let a = laser::true_ranges(&cfg.floor_plan, &spec, before);
            let b = laser::true_ranges(&cfg.floor_plan, &spec, after);
            let same = a.iter().zip(&b).filter(|(x, y)| x == y || (*x - *y).abs() < 1e-6).count();
            assert!(same as f64 > 0.9 * spec.n_beams as f64, "{name}: {same} of {} beams equal", spec.n_beams);
            let grid = cfg.map_grid().unwrap();
            assert!(grid.is_free(Point2::new(3.0, 4.5)) && grid.is_free(Point2::new(1.5, 1.0)));
            assert_eq!(grid.cell_at(Point2::new(3.0, 7.0)), crate::world::grid::Cell::Occupied);
            assert_eq!(grid.cell_at(Point2::new(6.5, 4.0)), crate::world::grid::Cell::Unknown, "between rooms");
            // Every noise-free return ends within a cell or so of an occupied cell.
            let df = grid.distance_field();
            let lp = spec.laser_pose(before);
            for (i, r) in a.iter().enumerate().filter(|(_, r)| r.is_finite()) {
                let th = lp.theta + spec.angle(i);
                let e = Point2::new(lp.x + r * th.cos(), lp.y + r * th.sin());
                assert!(df.at(e).unwrap() <= 0.051, "{name}: beam {i} ends {} m from the map", df.at(e).unwrap());
            }
        }
        let (s, _) = {
            let cfg = preset("kidnap-twins").unwrap();
            simulate(&cfg, &cfg.odometry_noise().unwrap(), &mut crate::seeded_rng(2)).unwrap()
        };
        assert!((s.scans.len() as f64 - s.truth.last().unwrap().t_s * 5.0).abs() <= 1.0);
        assert!(s.scans.iter().all(|sc| sc.n_returns() > 300));
    }

    #[test]
    fn presets_are_what_they_say() {
        let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
        assert_eq!(names, ["thesis-corridor", "thesis-lab", "office", "warehouse", "twin-rooms", "kidnap-twins", "room-row"]);
        assert!(matches!(preset("nope"), Err(Error::UnknownChoice { .. })));
        assert_eq!(preset("thesis-lab").unwrap(), thesis_lab());
        let corridor = preset("thesis-corridor").unwrap();
        assert_eq!(corridor.beacons.len(), 1);
        assert_eq!(corridor.area.1, Point2::new(20.0, 1.5));
        assert!(corridor.calibration_samples >= 100);
        assert!(corridor.calibration_distances_m.contains(&1.0) && corridor.calibration_distances_m.contains(&5.0));
        assert_eq!(corridor.calibration_distances_m.first(), Some(&0.5));
        assert_eq!(corridor.calibration_distances_m.last(), Some(&20.0));
        let lab = preset("thesis-lab").unwrap();
        assert_eq!((lab.beacons.len(), lab.route.points.len() + 1), (3, 11));
        let office = preset("office").unwrap();
        assert!(office.beacons.len() >= 8 && office.floor_plan.rooms.len() >= 5 && office.floor_plan.walls.len() > 10);
        let wh = preset("warehouse").unwrap();
        assert!(wh.beacons.len() >= 30);
        assert!(wh.floor_plan.walls.iter().filter(|w| w.attenuation_db == Material::Shelf.attenuation_db()).count() >= 16);
        let twin = preset("twin-rooms").unwrap();
        assert_eq!(twin.route.kidnaps.len(), 1);
        let kt = preset("kidnap-twins").unwrap();
        let row = preset("room-row").unwrap();
        assert!(kt.laser.is_some() && row.laser.is_some() && twin.laser.is_none());
        assert_eq!((kt.beacons.len(), row.beacons.len()), (6, 12));
        for cfg in [corridor, lab, office, wh, twin, kt, row] {
            cfg.validate().unwrap();
            let ids: std::collections::HashSet<_> = cfg.beacons.iter().map(|b| b.beacon.id.clone()).collect();
            assert_eq!(ids.len(), cfg.beacons.len());
            // The route and every beacon stay inside the plan's area.
            let (lo, hi) = cfg.area;
            let inside = |p: Point2| p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y;
            assert!(cfg.route.points.iter().all(|&p| inside(p)) && cfg.beacons.iter().all(|b| inside(b.beacon.position)));
        }
    }

    #[test]
    fn the_robot_never_drives_through_a_wall() {
        for name in ["thesis-lab", "office", "warehouse", "twin-rooms", "thesis-corridor"] {
            let cfg = preset(name).unwrap();
            let route = Route::new(&cfg.route).unwrap();
            let truth = route.truth(10.0);
            let kidnap_times: Vec<f64> = route.kidnaps.iter().map(|k| k.t_s).collect();
            for w in truth.windows(2) {
                if kidnap_times.iter().any(|&t| t > w[0].t_s && t <= w[1].t_s) {
                    continue;
                }
                let (a, b) = (Point2::new(w[0].x_m, w[0].y_m), Point2::new(w[1].x_m, w[1].y_m));
                assert_eq!(cfg.floor_plan.walls_crossed(a, b), 0, "{name}: at t = {}", w[1].t_s);
            }
        }
    }

    #[test]
    fn twin_rooms_kidnapping_jumps_the_truth_not_the_odometry() {
        let cfg = preset("twin-rooms").unwrap();
        let noise = cfg.odometry_noise().unwrap();
        let (s, truth) = simulate(&cfg, &noise, &mut crate::seeded_rng(2)).unwrap();
        assert_eq!(truth.kidnaps.len(), 1);
        let k = truth.kidnaps[0];
        assert_eq!(cfg.floor_plan.room_at(k.from.position()).unwrap().name, "room 1");
        assert_eq!(cfg.floor_plan.room_at(k.to.position()).unwrap().name, "room 2");
        assert!((k.to.x - k.from.x - 8.0).abs() < 1e-9 && k.to.theta == k.from.theta);
        let i = s.truth.partition_point(|t| t.t_s < k.t_s);
        let jump = (s.truth[i].x_m - s.truth[i - 1].x_m).hypot(s.truth[i].y_m - s.truth[i - 1].y_m);
        assert!((jump - 8.0).abs() < 1e-6, "truth jump {jump}");
        let j = s.odom.partition_point(|o| o.t_s < k.t_s);
        let o = (s.odom[j].pose_in_odom.x - s.odom[j - 1].pose_in_odom.x).hypot(s.odom[j].pose_in_odom.y - s.odom[j - 1].pose_in_odom.y);
        assert_eq!(o, 0.0, "parked through the jump: the wheels did not turn");
        // Room 2's beacons are heard far better after the jump than before.
        let mean_of = |lo: f64, hi: f64, ids: std::ops::Range<usize>| {
            let v: Vec<f64> = s.rssi.iter().filter(|r| r.t_s >= lo && r.t_s < hi && ids.contains(&r.beacon)).map(|r| r.rssi_dbm).collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        let before = mean_of(k.t_s - 5.0, k.t_s, 3..6);
        let after = mean_of(k.t_s, k.t_s + 5.0, 3..6);
        assert!(after - before > 8.0, "room 2 beacons: {before} -> {after} dBm");
    }

    #[test]
    fn corridor_rssi_is_gaussian_near_and_skewed_far() {
        let cfg = preset("thesis-corridor").unwrap();
        let noise = cfg.odometry_noise().unwrap();
        let (s, _) = simulate(&cfg, &noise, &mut crate::seeded_rng(4)).unwrap();
        let skew = |d: f64| {
            let v: Vec<f64> = s.calibration.iter().filter(|c| c.distance_m == d).map(|c| c.rssi_dbm).collect();
            let (m, sd) = mean_sd(&v);
            v.iter().map(|x| ((x - m) / sd).powi(3)).sum::<f64>() / v.len() as f64
        };
        // Averaged over seeds would be cleaner; one seed, 100 samples each,
        // still shows the sign: weak-side tail at 5 m (Rician K about 1).
        assert!(skew(5.0) < -0.3, "skew at 5 m {}", skew(5.0));
        assert!(skew(1.0) > skew(5.0));
    }
}
