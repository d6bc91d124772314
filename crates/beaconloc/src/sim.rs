//! A scenario generator: beacons advertising on a schedule, a log-normal
//! radio channel, a differential-drive robot that drives between points and
//! parks at them, ground truth and noisy wheel odometry.
//!
//! It draws from the same models the estimators score with: RSSI from
//! [`PathLossModel::rssi_at`] plus Gaussian shadowing in dB (the
//! [`crate::pf::RssiLogNormal`] likelihood's model), and odometry from a
//! [`crate::pf::MotionModel`] applied to the true motion. So simulation and
//! estimation cannot disagree about physics.
//!
//! Pure: no I/O. The CLI writes the result as a scenario folder.

use rand::Rng;
use rand_distr::StandardNormal;

use crate::error::{finite, non_negative, positive, Error, Result};
use crate::pf::{MotionModel, OdomDelta, Particles};
use crate::{
    wrap_angle, Beacon, CalibrationSample, FingerprintRow, OdomSample, PathLossModel, Point2, Pose2,
    RssiSample, Scenario, TruthSample,
};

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

/// Radio channel and advertising parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadioConfig {
    /// Log-normal shadowing, std in dB, drawn independently per packet.
    pub sigma_db: f64,
    /// Probability that an advertisement is not received.
    pub loss_prob: f64,
    /// Receiver sensitivity: weaker packets are not received, dBm.
    pub floor_dbm: f64,
    /// Advertising interval, s (the thesis's beacons: 0.1 s).
    pub adv_interval_s: f64,
    /// BLE's random advertising delay, uniform in [0, this], s (spec: 10 ms).
    pub adv_jitter_s: f64,
    /// Offset of this receiver's RSSI against the beacons' calibration, dB.
    pub rx_offset_db: f64,
    /// Receiver height above the floor, m (beacons without a height are taken
    /// to be at this height).
    pub rx_z_m: f64,
}

impl Default for RadioConfig {
    fn default() -> Self {
        RadioConfig {
            sigma_db: 4.0,
            loss_prob: 0.1,
            floor_dbm: -100.0,
            adv_interval_s: 0.1,
            adv_jitter_s: 0.01,
            rx_offset_db: 0.0,
            rx_z_m: 0.0,
        }
    }
}

impl RadioConfig {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        non_negative("sigma_db", self.sigma_db)?;
        non_negative("loss_prob", self.loss_prob)?;
        if self.loss_prob >= 1.0 {
            return Err(Error::InvalidParameter {
                name: "loss_prob",
                value: self.loss_prob.to_string(),
                why: "must be in [0, 1)",
            });
        }
        finite("floor_dbm", self.floor_dbm)?;
        positive("adv_interval_s", self.adv_interval_s)?;
        non_negative("adv_jitter_s", self.adv_jitter_s)?;
        finite("rx_offset_db", self.rx_offset_db)?;
        finite("rx_z_m", self.rx_z_m)?;
        Ok(())
    }

    /// One RSSI draw, integer dBm like real receivers, for a beacon whose
    /// true model is `model` at slant range `range_m`; `None` when the packet
    /// falls below the sensitivity floor.
    pub fn draw_rssi<R: Rng + ?Sized>(&self, model: &PathLossModel, range_m: f64, rng: &mut R) -> Option<f64> {
        let noise: f64 = rng.sample(StandardNormal);
        let rssi = (model.rssi_at(range_m) + self.rx_offset_db + self.sigma_db * noise).round();
        (rssi >= self.floor_dbm).then_some(rssi)
    }
}

/// How the robot moves: from its start pose it turns towards each point,
/// drives straight to it, and parks there for `dwell_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteConfig {
    /// Start pose in the map frame.
    pub start: Pose2,
    /// Points to visit in order; the robot also parks at its start.
    pub points: Vec<Point2>,
    /// Time parked at each point (and at the start), s.
    pub dwell_s: f64,
    /// Driving speed, m/s.
    pub speed_mps: f64,
    /// Turning rate, rad/s.
    pub turn_rate_rps: f64,
    /// Ground-truth rate, Hz.
    pub truth_rate_hz: f64,
    /// Odometry rate, Hz.
    pub odom_rate_hz: f64,
}

impl RouteConfig {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        for p in &self.points {
            if !p.is_finite() {
                return Err(Error::NonFinite("route point"));
            }
        }
        finite("start.x", self.start.x)?;
        finite("start.y", self.start.y)?;
        finite("start.theta", self.start.theta)?;
        non_negative("dwell_s", self.dwell_s)?;
        positive("speed_mps", self.speed_mps)?;
        positive("turn_rate_rps", self.turn_rate_rps)?;
        positive("truth_rate_hz", self.truth_rate_hz)?;
        positive("odom_rate_hz", self.odom_rate_hz)?;
        Ok(())
    }
}

/// One piece of the route: the pose moves linearly from `from` to `to`
/// (heading along the shorter way) between `t0` and `t1`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    t0: f64,
    t1: f64,
    from: Pose2,
    to: Pose2,
}

/// The robot's true route as a function of time.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    segments: Vec<Segment>,
    /// Intervals `(t_start, t_end, point)` in which the robot is parked.
    pub parked: Vec<(f64, f64, Point2)>,
}

impl Route {
    /// Builds the route of `cfg`.
    pub fn new(cfg: &RouteConfig) -> Result<Self> {
        cfg.validate()?;
        let mut segs = Vec::new();
        let mut parked = Vec::new();
        let mut t = 0.0;
        let mut pose = cfg.start;
        let push = |segs: &mut Vec<Segment>, t: &mut f64, from: Pose2, to: Pose2, dur: f64| {
            if dur > 0.0 {
                segs.push(Segment { t0: *t, t1: *t + dur, from, to });
                *t += dur;
            }
        };
        parked.push((t, t + cfg.dwell_s, pose.position()));
        push(&mut segs, &mut t, pose, pose, cfg.dwell_s);
        for p in &cfg.points {
            let dx = p.x - pose.x;
            let dy = p.y - pose.y;
            let dist = dx.hypot(dy);
            if dist > 1e-9 {
                let heading = dy.atan2(dx);
                let turn = wrap_angle(heading - pose.theta);
                let turned = Pose2::new(pose.x, pose.y, pose.theta + turn);
                push(&mut segs, &mut t, pose, turned, turn.abs() / cfg.turn_rate_rps);
                let arrived = Pose2::new(p.x, p.y, turned.theta);
                push(&mut segs, &mut t, turned, arrived, dist / cfg.speed_mps);
                pose = arrived;
            }
            parked.push((t, t + cfg.dwell_s, pose.position()));
            push(&mut segs, &mut t, pose, pose, cfg.dwell_s);
        }
        if segs.is_empty() {
            return Err(Error::NotEnoughData("the route has zero duration".into()));
        }
        Ok(Route { segments: segs, parked })
    }

    /// Total duration, s.
    pub fn duration_s(&self) -> f64 {
        self.segments.last().map(|s| s.t1).unwrap_or(0.0)
    }

    /// True pose at `t_s` (clamped to the route's span). Headings are
    /// continuous (not wrapped) along the route.
    pub fn pose_at(&self, t_s: f64) -> Pose2 {
        let i = self.segments.partition_point(|s| s.t1 < t_s).min(self.segments.len() - 1);
        let s = &self.segments[i];
        let u = ((t_s - s.t0) / (s.t1 - s.t0)).clamp(0.0, 1.0);
        Pose2::new(
            s.from.x + u * (s.to.x - s.from.x),
            s.from.y + u * (s.to.y - s.from.y),
            s.from.theta + u * (s.to.theta - s.from.theta),
        )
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
}

/// What the simulator also knows beside the scenario: for reports.
#[derive(Debug, Clone, PartialEq)]
pub struct SimTruth {
    /// Advertisements sent.
    pub advertisements: usize,
    /// Advertisements received (= rows of rssi).
    pub received: usize,
    /// Parked intervals `(t_start, t_end, point)`.
    pub parked: Vec<(f64, f64, Point2)>,
}

fn slant_range(b: &Beacon, rx_z_m: f64, p: Point2) -> f64 {
    let dz = b.z_m.map(|z| z - rx_z_m).unwrap_or(0.0);
    let d = b.position.distance(&p);
    (d * d + dz * dz).sqrt()
}

/// Runs the simulation: advertisements and their reception along the route,
/// ground truth, odometry corrupted by `odom_noise`, and the calibration and
/// fingerprint surveys.
pub fn simulate<M: MotionModel, R: Rng + ?Sized>(
    cfg: &SimConfig,
    odom_noise: &M,
    rng: &mut R,
) -> Result<(Scenario, SimTruth)> {
    cfg.radio.validate()?;
    let route = Route::new(&cfg.route)?;
    if cfg.beacons.is_empty() {
        return Err(Error::NotEnoughData("no beacons".into()));
    }
    let duration = route.duration_s();
    let radio = &cfg.radio;

    // Ground truth.
    let n_truth = (duration * cfg.route.truth_rate_hz).floor() as usize;
    let truth: Vec<TruthSample> = (0..=n_truth)
        .map(|k| {
            let t = k as f64 / cfg.route.truth_rate_hz;
            let p = route.pose_at(t);
            TruthSample { t_s: t, x_m: p.x, y_m: p.y, theta_rad: Some(wrap_angle(p.theta)) }
        })
        .collect();

    // Odometry: the true motion between ticks, corrupted by the motion model,
    // integrated from (0, 0, 0) like a wheel-odometry node.
    let n_odom = (duration * cfg.route.odom_rate_hz).floor() as usize;
    let mut odom = Vec::with_capacity(n_odom + 1);
    let mut one = Particles::with_len(1);
    let mut prev_true = route.pose_at(0.0);
    odom.push(OdomSample { t_s: 0.0, pose_in_odom: Pose2::default() });
    for k in 1..=n_odom {
        let t = k as f64 / cfg.route.odom_rate_hz;
        let now_true = route.pose_at(t);
        let delta = OdomDelta::between(prev_true, now_true);
        // Zero motion gives zero odometry: encoders do not drift when parked.
        if delta.trans > 0.0 || delta.rot1 != 0.0 || delta.rot2 != 0.0 {
            odom_noise.predict(&mut one, &delta, 1.0 / cfg.route.odom_rate_hz, rng);
        }
        odom.push(OdomSample { t_s: t, pose_in_odom: Pose2::new(one.x[0], one.y[0], wrap_angle(one.theta[0])) });
        prev_true = now_true;
    }

    // Advertisements: each beacon starts at a random phase.
    let mut rssi = Vec::new();
    let mut sent = 0usize;
    for (bi, sb) in cfg.beacons.iter().enumerate() {
        let mut t = rng.random::<f64>() * radio.adv_interval_s;
        while t <= duration {
            sent += 1;
            if rng.random::<f64>() >= radio.loss_prob {
                let p = route.pose_at(t).position();
                let r = slant_range(&sb.beacon, radio.rx_z_m, p);
                if let Some(v) = radio.draw_rssi(&sb.true_model, r, rng) {
                    rssi.push(RssiSample { t_s: t, beacon: bi, rssi_dbm: v });
                }
            }
            t += radio.adv_interval_s + rng.random::<f64>() * radio.adv_jitter_s;
        }
    }
    rssi.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let received = rssi.len();

    // Calibration: receiver at the beacon's height, so distance is range.
    let mut calibration = Vec::new();
    for (bi, sb) in cfg.beacons.iter().enumerate() {
        for &d in &cfg.calibration_distances_m {
            positive("calibration distance", d)?;
            for _ in 0..cfg.calibration_samples {
                if let Some(v) = radio.draw_rssi(&sb.true_model, d, rng) {
                    calibration.push(CalibrationSample { beacon: bi, distance_m: d, rssi_dbm: v });
                }
            }
        }
    }

    // Fingerprint survey on a grid, half a spacing in from the corners.
    let mut fingerprints = Vec::new();
    if let Some(h) = cfg.fingerprint_spacing_m {
        positive("fingerprint_spacing_m", h)?;
        let (lo, hi) = cfg.area;
        let nx = ((hi.x - lo.x) / h).floor() as usize;
        let ny = ((hi.y - lo.y) / h).floor() as usize;
        for i in 0..nx {
            for j in 0..ny {
                let p = Point2::new(lo.x + (i as f64 + 0.5) * h, lo.y + (j as f64 + 0.5) * h);
                for (bi, sb) in cfg.beacons.iter().enumerate() {
                    let r = slant_range(&sb.beacon, radio.rx_z_m, p);
                    for _ in 0..cfg.fingerprint_samples {
                        if rng.random::<f64>() < radio.loss_prob {
                            continue;
                        }
                        if let Some(v) = radio.draw_rssi(&sb.true_model, r, rng) {
                            fingerprints.push(FingerprintRow { x_m: p.x, y_m: p.y, beacon: bi, rssi_dbm: v });
                        }
                    }
                }
            }
        }
    }

    let scenario = Scenario {
        beacons: cfg.beacons.iter().map(|b| b.beacon.clone()).collect(),
        rssi,
        odom,
        truth,
        calibration,
        fingerprints,
    };
    Ok((scenario, SimTruth { advertisements: sent, received, parked: route.parked.clone() }))
}

/// The thesis's experiment 5.5 as a simulation: a 7 x 5 m robotics lab,
/// beacons A, B and C on the walls (each with its own true model, none given
/// to the localizer), the robot parked for 20 s at each of 11 measurement
/// points, thesis-model odometry noise, a calibration survey at 0.5-6 m and
/// a 0.5 m fingerprint grid.
pub fn thesis_lab() -> SimConfig {
    let mk = |id: &str, x: f64, y: f64, a: f64, n: f64| SimBeacon {
        beacon: Beacon { z_m: Some(0.7), ..Beacon::new(id, x, y) },
        // Spread across beacons like real nRF51822 modules (a few dB, +-0.3 in n).
        true_model: PathLossModel { rssi_at_1m_dbm: a, exponent: n },
    };
    SimConfig {
        beacons: vec![
            mk("A", 0.3, 0.1, -58.4, 2.25),
            mk("B", 6.9, 2.6, -61.0, 1.95),
            mk("C", 1.2, 4.9, -56.9, 2.4),
        ],
        radio: RadioConfig { rx_z_m: 0.7, ..RadioConfig::default() },
        route: RouteConfig {
            start: Pose2::new(1.0, 1.0, 0.0),
            points: [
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
            ]
            .iter()
            .map(|&(x, y)| Point2::new(x, y))
            .collect(),
            dwell_s: 20.0,
            speed_mps: 0.3,
            turn_rate_rps: 0.8,
            truth_rate_hz: 10.0,
            odom_rate_hz: 20.0,
        },
        calibration_distances_m: vec![0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0],
        calibration_samples: 20,
        fingerprint_spacing_m: Some(0.5),
        fingerprint_samples: 10,
        area: (Point2::new(0.0, 0.0), Point2::new(7.0, 5.0)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pf::ThesisOdometry;

    fn run(seed: u64) -> (Scenario, SimTruth) {
        let noise = ThesisOdometry::new([0.01, 0.005, 0.01, 0.005]).unwrap();
        simulate(&thesis_lab(), &noise, &mut crate::seeded_rng(seed)).unwrap()
    }

    #[test]
    fn same_seed_same_scenario_other_seed_differs() {
        assert_eq!(run(5), run(5));
        assert_ne!(run(5).0.rssi, run(6).0.rssi);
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
        // About 10 advertisements per second per beacon, 10 % lost.
        let expected = 3.0 * route.duration_s() / 0.105;
        assert!((truth.advertisements as f64 - expected).abs() < 0.02 * expected, "{}", truth.advertisements);
        let frac = truth.received as f64 / truth.advertisements as f64;
        assert!((frac - 0.9).abs() < 0.02, "{frac}");
    }

    #[test]
    fn rssi_follows_the_true_model_on_average() {
        // Parked at the start: mean RSSI of beacon A against its model.
        let cfg = thesis_lab();
        let (s, _) = run(2);
        let start = cfg.route.start.position();
        let a = &cfg.beacons[0];
        let r = slant_range(&a.beacon, cfg.radio.rx_z_m, start);
        let v: Vec<f64> = s.rssi.iter().filter(|x| x.beacon == 0 && x.t_s < cfg.route.dwell_s).map(|x| x.rssi_dbm).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        assert!((mean - a.true_model.rssi_at(r)).abs() < 1.2, "{mean} vs {}", a.true_model.rssi_at(r));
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
        let mut cfg = thesis_lab();
        cfg.radio.loss_prob = 1.0;
        let noise = ThesisOdometry::new([0.0; 4]).unwrap();
        assert!(simulate(&cfg, &noise, &mut crate::seeded_rng(0)).is_err());
        let mut cfg = thesis_lab();
        cfg.route.speed_mps = 0.0;
        assert!(simulate(&cfg, &noise, &mut crate::seeded_rng(0)).is_err());
        let mut cfg = thesis_lab();
        cfg.route.points[0] = Point2::new(f64::NAN, 0.0);
        assert!(simulate(&cfg, &noise, &mut crate::seeded_rng(0)).is_err());
    }
}
