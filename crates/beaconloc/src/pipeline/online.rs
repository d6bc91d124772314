//! The streaming localizer: RSSI and odometry samples in as they arrive,
//! pose estimates out as soon as they are due.
//!
//! One engine serves every consumer: the offline pipeline
//! ([`crate::pipeline::offline::locate`]) is a loop that feeds a scenario's samples in
//! time order, and the live scanner, the replay and the ROS 2 node feed the
//! same [`OnlineLocator`] from their own sources. So a recording located
//! offline and the same recording replayed live give the same poses.
//!
//! Requires: samples of one stream in time order. A sample older than its
//! beacon's last one, or with a non-finite time or value, is dropped and
//! counted ([`LocateStats::dropped_samples`]), never an error: a live source
//! must not stop the localizer.
//!
//! Clock: trilateration and fingerprinting fix once per `period_s` at
//! `floor(t_first) + k * period_s`; the particle filter ticks on every
//! odometry sample (or every `period_s` with a random walk without
//! odometry). A tick uses every RSSI sample at or before its time; a tick is
//! processed when a later sample arrives, on [`OnlineLocator::advance`]
//! (a wall clock, or the end of the data), or, for odometry ticks, on
//! [`OnlineLocator::push_odom`].
//!
//! Pure: no I/O, no clock of its own; time comes with the samples.
//!
//! # Example
//! ```
//! use beaconloc::pipeline::{LocateConfig, Method};
//! use beaconloc::pipeline::online::OnlineLocator;
//! use beaconloc::{Beacon, PathLossModel, RssiSample};
//!
//! let beacons = vec![Beacon::new("A", 0.0, 0.0), Beacon::new("B", 5.0, 0.0), Beacon::new("C", 0.0, 5.0)];
//! let model = PathLossModel { rssi_at_1m_dbm: -59.0, path_loss_exponent: 2.0 };
//! let cfg = LocateConfig::default();
//! let method: Method = "trilat-gn".parse().unwrap();
//! let mut loc = OnlineLocator::new(&beacons, &[model; 3], &[], method, &cfg, false).unwrap();
//! let mut out = Vec::new();
//! for k in 0..30 {
//!     let t_s = 0.1 * k as f64;
//!     for (b, rssi) in [(0, -66.0), (1, -69.0), (2, -69.0)] {
//!         loc.push_rssi(RssiSample { t_s, beacon: b, rssi_dbm: rssi }, &mut out);
//!     }
//! }
//! loc.advance(3.0, &mut out);
//! assert_eq!(out.len(), 3); // fixes at t = 1, 2 and 3 s
//! assert_eq!(loc.name(), "trilat-gn_ab");
//! ```

use crate::error::{Error, Result};
use crate::rssi::filter::{FilterBank, FilteredRssi};
use crate::fix::fingerprint::{self, KnnConfig, RadioMap};
use super::ble_model::BleModel;
use super::config::{label, LocateConfig, LocateStats, Method};
use crate::pf::{AnyMotion, BeaconObs, OdomDelta, ParticleFilter, Particles, RandomWalk, UniformBox};
use crate::fix::trilat::{self, RangeObs, TrilatConfig};
use crate::{Beacon, Cov2, FingerprintRow, OdomSample, PathLossModel, Point2, Pose2, PoseEstimate, RssiSample, SeededRng};

/// Above this many periodic ticks between two samples, the clock jumps
/// instead of solving each (a live source that slept for hours, or a
/// garbage timestamp); the skipped ticks are counted as no-fix.
const MAX_TICKS_PER_GAP: f64 = 100_000.0;

/// A streaming localizer for one method: feed samples, collect estimates.
///
/// Requires: one path-loss model per beacon; for kNN methods, fingerprint
/// rows with one value per beacon. See the module docs for the clock.
pub struct OnlineLocator {
    name: String,
    beacons: Vec<Beacon>,
    models: Vec<PathLossModel>,
    sigma_db: f64,
    receiver_z_m: Option<f64>,
    period_s: f64,
    bank: FilterBank,
    stats: LocateStats,
    engine: Engine,
}

enum Engine {
    Periodic(Box<PeriodicState>),
    Pf(Box<PfState>),
}

/// The once-per-period localizers, resolved with their settings.
enum Periodic {
    Trilateration(TrilatConfig),
    Knn(Box<RadioMap>, KnnConfig),
}

struct PeriodicState {
    solver: Periodic,
    /// The next fix time; set by the first sample.
    tick: Option<f64>,
    previous: Option<Point2>,
    obs: Vec<RangeObs>,
}

struct PfState {
    pf: ParticleFilter,
    rng: SeededRng,
    source: UniformBox,
    likelihood: BleModel,
    walk: AnyMotion,
    motion: Option<AnyMotion>,
    gate: crate::pf::UpdateGate,
    estimate: crate::pf::EstimateKind,
    /// Beacons heard since the last update.
    fresh: Vec<bool>,
    /// The filter's clock: time and odometry pose of the last update.
    last: Option<(f64, Option<Pose2>)>,
    /// Without odometry: the first sample's time and the next tick number.
    walk_clock: Option<(f64, u64)>,
    obs: Vec<BeaconObs>,
}

/// The beacons' bounding box grown by `margin` on every side.
pub fn beacon_bounds(beacons: &[Beacon], margin: f64) -> (Point2, Point2) {
    let mut lo = Point2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for b in beacons {
        lo.x = lo.x.min(b.position.x);
        lo.y = lo.y.min(b.position.y);
        hi.x = hi.x.max(b.position.x);
        hi.y = hi.y.max(b.position.y);
    }
    (Point2::new(lo.x - margin, lo.y - margin), Point2::new(hi.x + margin, hi.y + margin))
}

impl OnlineLocator {
    /// Builds the localizer. `with_odometry` selects the particle filter's
    /// clock: odometry samples (and the configured motion model) or a random
    /// walk every `period_s`; the periodic methods ignore it.
    ///
    /// Errors: invalid configuration, a model count that differs from the
    /// beacon count, no beacons, or (kNN) an unusable radio map.
    pub fn new(
        beacons: &[Beacon],
        models: &[PathLossModel],
        fingerprints: &[FingerprintRow],
        method: Method,
        cfg: &LocateConfig,
        with_odometry: bool,
    ) -> Result<Self> {
        cfg.validate()?;
        if beacons.is_empty() {
            return Err(Error::NotEnoughData("no beacons".into()));
        }
        if models.len() != beacons.len() {
            return Err(Error::InvalidParameter {
                name: "models",
                value: models.len().to_string(),
                why: "need one path-loss model per beacon",
            });
        }
        let engine = match method {
            Method::ParticleFilter => Engine::Pf(Box::new(PfState::new(beacons, cfg, with_odometry)?)),
            Method::Trilateration(solver) => Engine::Periodic(Box::new(PeriodicState::new(Periodic::Trilateration(
                TrilatConfig { solver, receiver_z_m: cfg.receiver_z_m, ..cfg.trilat },
            )))),
            Method::Knn { k, weighted } => Engine::Periodic(Box::new(PeriodicState::new(Periodic::Knn(
                Box::new(RadioMap::from_rows(fingerprints, beacons.len())?),
                KnnConfig { k, weighted, ..cfg.knn },
            )))),
        };
        Ok(OnlineLocator {
            name: label(&method, &cfg.filter),
            beacons: beacons.to_vec(),
            models: models.to_vec(),
            sigma_db: cfg.sigma_db,
            receiver_z_m: cfg.receiver_z_m,
            period_s: cfg.period_s,
            bank: FilterBank::new(cfg.filter, beacons.len(), cfg.max_age_s)?,
            stats: LocateStats::default(),
            engine,
        })
    }

    /// The method label written to poses.csv, e.g. `pf_ab`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The beacons this localizer was built with (indices of samples refer
    /// to this list).
    pub fn beacons(&self) -> &[Beacon] {
        &self.beacons
    }

    /// Feeds one RSSI sample (`beacon` indexes [`Self::beacons`]). Ticks due
    /// strictly before the sample's time are processed first, their
    /// estimates appended to `out`. An unknown index, a non-finite time, an
    /// RSSI outside [`crate::RSSI_RANGE_DBM`] (what no BLE controller
    /// reports: +81 dBm, 1e308), or a sample older than its beacon's last
    /// one is dropped and counted.
    pub fn push_rssi(&mut self, s: RssiSample, out: &mut Vec<PoseEstimate>) {
        let (lo, hi) = crate::RSSI_RANGE_DBM;
        if s.beacon >= self.beacons.len() || !s.t_s.is_finite() || !(lo..=hi).contains(&s.rssi_dbm) {
            self.stats.dropped_samples += 1;
            return;
        }
        self.run_ticks_before(s.t_s, out);
        match self.bank.push(s.beacon, s.t_s, s.rssi_dbm) {
            Ok(_) => {
                if let Engine::Pf(p) = &mut self.engine {
                    p.fresh[s.beacon] = true;
                }
            }
            Err(_) => self.stats.dropped_samples += 1,
        }
    }

    /// Feeds one cumulative odometry pose. With odometry the particle filter
    /// ticks here (every RSSI sample at or before `s.t_s` must have been
    /// pushed already); other methods and a filter without odometry ignore
    /// it. A non-finite sample, one beyond [`crate::MAX_COORD_M`] (finite,
    /// but its first difference overflows) or one older than the last is
    /// dropped and counted in [`LocateStats::dropped_odometry`], whatever
    /// fed it (a file, `run --live --odom`, DDS).
    pub fn push_odom(&mut self, s: OdomSample, out: &mut Vec<PoseEstimate>) {
        let Engine::Pf(p) = &mut self.engine else { return };
        if p.motion.is_none() {
            return;
        }
        let pose = s.pose_in_odom;
        let finite = s.t_s.is_finite() && crate::is_coordinate(pose.x) && crate::is_coordinate(pose.y) && pose.theta.is_finite();
        let backwards = p.last.is_some_and(|(t, _)| s.t_s < t);
        if !finite || backwards {
            self.stats.dropped_odometry += 1;
            return;
        }
        match p.last {
            None => p.last = Some((s.t_s, Some(pose))),
            Some(_) => {
                let name = &self.name;
                let ctx = TickCtx {
                    beacons: &self.beacons,
                    models: &self.models,
                    receiver_z_m: self.receiver_z_m,
                    bank: &self.bank,
                    name,
                };
                p.tick(s.t_s, Some(pose), &ctx, &mut self.stats, out);
            }
        }
    }

    /// The clock reached `now_s` (a wall clock live, or the last sample's
    /// time at the end of the data): processes the periodic ticks due at or
    /// before it. Odometry ticks are not driven by the clock. Before the
    /// first RSSI sample it does nothing: the clock starts with the data.
    pub fn advance(&mut self, now_s: f64, out: &mut Vec<PoseEstimate>) {
        if !now_s.is_finite() {
            return;
        }
        // A tick at exactly now_s is due: every sample at now_s has arrived.
        self.run_ticks(now_s, true, out);
    }

    fn run_ticks_before(&mut self, t_s: f64, out: &mut Vec<PoseEstimate>) {
        self.run_ticks(t_s, false, out);
    }

    fn run_ticks(&mut self, t_s: f64, inclusive: bool, out: &mut Vec<PoseEstimate>) {
        // The inclusive bound tolerates the rounding of the accumulated tick.
        let due = |tick: f64| if inclusive { tick <= t_s + 1e-9 } else { tick < t_s };
        let period = self.period_s;
        let ctx = TickCtx {
            beacons: &self.beacons,
            models: &self.models,
            receiver_z_m: self.receiver_z_m,
            bank: &self.bank,
            name: &self.name,
        };
        match &mut self.engine {
            Engine::Periodic(p) => {
                // The clock starts with the first sample, not with a wall
                // clock that ran before anything was heard.
                if inclusive && p.tick.is_none() {
                    return;
                }
                let tick = *p.tick.get_or_insert(t_s.floor() + period);
                if (t_s - tick) / period > MAX_TICKS_PER_GAP {
                    let skipped = ((t_s - tick) / period).floor();
                    self.stats.record_no_fix("clock jumped ahead".into(), skipped as usize);
                    p.tick = Some(tick + skipped * period);
                }
                while let Some(tick) = p.tick.filter(|&t| due(t)) {
                    p.solve(tick, &ctx, self.sigma_db, &mut self.stats, out);
                    let next = tick + period;
                    // At 1e16 s (nanoseconds read as seconds) adding the
                    // period gives the same time back: the clock would
                    // never advance. One solve per sample then, each
                    // skipped tick counted.
                    if next <= tick {
                        self.stats.record_no_fix("clock too coarse for the period at this time".into(), 1);
                        p.tick = Some(t_s.max(tick).next_up());
                        break;
                    }
                    p.tick = Some(next);
                }
            }
            Engine::Pf(p) => {
                if p.motion.is_some() || (inclusive && p.walk_clock.is_none()) {
                    return;
                }
                let (t0, _) = *p.walk_clock.get_or_insert((t_s, 1));
                let n_due = if inclusive {
                    ((t_s - t0) / period).floor()
                } else {
                    // Ticks strictly before t_s: the same formula as the
                    // inclusive bound, minus a tick landing exactly on t_s.
                    let n = ((t_s - t0) / period).floor();
                    if t0 + n * period < t_s { n } else { n - 1.0 }
                };
                let Some((_, k)) = p.walk_clock else { return };
                if n_due - k as f64 > MAX_TICKS_PER_GAP {
                    let skipped = (n_due - k as f64).floor() as u64;
                    self.stats.record_no_fix("clock jumped ahead".into(), skipped as usize);
                    p.walk_clock = Some((t0, k + skipped));
                    p.last = None;
                }
                while let Some((_, k)) = p.walk_clock.filter(|&(_, k)| (k as f64) <= n_due) {
                    let t = t0 + k as f64 * period;
                    match p.last {
                        // The first tick only starts the filter's clock.
                        None => p.last = Some((t, None)),
                        Some(_) => p.tick(t, None, &ctx, &mut self.stats, out),
                    }
                    p.walk_clock = Some((t0, k + 1));
                }
            }
        }
    }

    /// The filtered RSSI of every beacon heard within the staleness window
    /// at `now_s` (for a live table or the `distances` topic).
    pub fn filtered(&self, now_s: f64) -> Vec<FilteredRssi> {
        self.bank.current(now_s)
    }

    /// The beacons' path-loss models, one per beacon.
    pub fn models(&self) -> &[PathLossModel] {
        &self.models
    }

    /// Re-initializes the particle filter around `pose` with the x-y
    /// covariance `cov` and heading variance `var_theta_rad2` (an
    /// `/initialpose`): every particle drawn anew, weights equal. Gives
    /// `Ok(false)` for methods without particles (nothing to move), an
    /// error for a pose or covariance [`crate::pf::GaussianCov`] refuses.
    pub fn set_pose(&mut self, pose: Pose2, cov: crate::Cov2, var_theta_rad2: f64) -> Result<bool> {
        let src = crate::pf::GaussianCov::new(pose, cov, var_theta_rad2)?;
        match &mut self.engine {
            Engine::Pf(p) => {
                p.pf.init_from_source(&src, &mut p.rng);
                Ok(true)
            }
            Engine::Periodic(_) => Ok(false),
        }
    }

    /// The particle cloud (particle filter only).
    pub fn particles(&self) -> Option<&Particles> {
        match &self.engine {
            Engine::Pf(p) => Some(p.pf.particles()),
            Engine::Periodic(_) => None,
        }
    }

    /// What the run produced besides poses so far.
    pub fn stats(&self) -> LocateStats {
        let mut s = self.stats.clone();
        s.dropped_samples += self.bank.dropped_out_of_order() as usize;
        s
    }
}

/// What a tick reads from the locator, borrowed apart from the engine.
struct TickCtx<'a> {
    beacons: &'a [Beacon],
    models: &'a [PathLossModel],
    receiver_z_m: Option<f64>,
    bank: &'a FilterBank,
    name: &'a str,
}

impl PeriodicState {
    fn new(solver: Periodic) -> Self {
        PeriodicState { solver, tick: None, previous: None, obs: Vec::new() }
    }

    fn solve(&mut self, tick: f64, ctx: &TickCtx<'_>, sigma_db: f64, stats: &mut LocateStats, out: &mut Vec<PoseEstimate>) {
        let estimate = |p: Point2, covariance: Cov2| PoseEstimate {
            t_s: tick,
            x_m: p.x,
            y_m: p.y,
            theta_rad: None,
            method: ctx.name.to_string(),
            covariance: Some(covariance),
        };
        match &self.solver {
            Periodic::Trilateration(tcfg) => {
                self.obs.clear();
                for c in ctx.bank.current(tick) {
                    let m = &ctx.models[c.beacon];
                    let range_m = m.range_for(c.rssi_dbm);
                    let beacon = &ctx.beacons[c.beacon];
                    self.obs.push(RangeObs {
                        beacon: beacon.position,
                        beacon_z_m: beacon.z_m,
                        range_m,
                        sigma_m: m.range_sigma(range_m, sigma_db).max(0.05),
                    });
                }
                match trilat::solve(&self.obs, tcfg) {
                    Ok(fix) => {
                        if fix.outside_area {
                            stats.outside_area += 1;
                        }
                        out.push(estimate(fix.position, fix.covariance));
                    }
                    Err(why) => stats.record_no_fix(why.to_string(), 1),
                }
            }
            Periodic::Knn(map, kcfg) => {
                match fingerprint::locate(map, &ctx.bank.current_vector(tick), kcfg, self.previous) {
                    Ok(fix) => {
                        self.previous = Some(fix.position);
                        let var = fix.spread_m * fix.spread_m;
                        out.push(estimate(fix.position, Cov2 { xx: var, yy: var, xy: 0.0 }));
                    }
                    Err(e) => stats.record_no_fix(e.to_string(), 1),
                }
            }
        }
    }
}

impl PfState {
    fn new(beacons: &[Beacon], cfg: &LocateConfig, with_odometry: bool) -> Result<Self> {
        let st = &cfg.pf;
        let mut rng = crate::seeded_rng(st.seed);
        let (lo, hi) = beacon_bounds(beacons, st.margin_m);
        let source = UniformBox::new(lo, hi)?;
        let mut pf = ParticleFilter::new(st.core)?;
        if let Some(grid) = &st.map {
            // Odometry through a wall contradicts the particle; a random-walk
            // proposal into one is just rejected (see pf::map).
            let blocked_weight = if with_odometry { 0.0 } else { 1.0 };
            pf.set_map(Some(crate::pf::MapConstraint::new(grid.clone(), blocked_weight)?));
        }
        match st.initial_pose {
            Some((pose, sigma_xy, sigma_theta)) => pf.init_gaussian(pose, sigma_xy, sigma_theta, &mut rng)?,
            None => pf.init_uniform(lo, hi, &mut rng)?,
        }
        let likelihood = BleModel::from_settings(st)?;
        let walk = AnyMotion::Walk(RandomWalk::new(st.random_walk_sigma_m, 0.5)?);
        let motion = if with_odometry {
            Some(st.motion.model()?)
        } else {
            None
        };
        Ok(PfState {
            pf,
            rng,
            source,
            likelihood,
            walk,
            motion,
            gate: st.gate,
            estimate: st.estimate,
            fresh: vec![false; beacons.len()],
            last: None,
            walk_clock: None,
            obs: Vec::new(),
        })
    }

    /// One filter step at `t` (odometry pose `pose`, or none for the random
    /// walk): gate, predict, weigh with the beacons heard since the last
    /// update, estimate. Requires `self.last` to be set.
    fn tick(
        &mut self,
        t: f64,
        pose: Option<Pose2>,
        ctx: &TickCtx<'_>,
        stats: &mut LocateStats,
        out: &mut Vec<PoseEstimate>,
    ) {
        let Some((last_t, last_pose)) = self.last else { return };
        let go = match (pose, last_pose) {
            (Some(now), Some(prev)) => self.gate.should_update(prev, now, t - last_t),
            _ => true,
        };
        if !go {
            return;
        }
        match (&self.motion, pose, last_pose) {
            (Some(m), Some(now), Some(prev)) => self.pf.predict(m, &OdomDelta::between(prev, now), t - last_t, &mut self.rng),
            _ => self.pf.predict(&self.walk, &OdomDelta { rot1: 0.0, trans: 0.0, rot2: 0.0 }, t - last_t, &mut self.rng),
        }
        let fresh = &self.fresh;
        super::ble_model::observations(
            ctx.beacons,
            ctx.models,
            ctx.receiver_z_m,
            &ctx.bank.current(t),
            |b| fresh[b],
            self.likelihood.uses_absence(),
            &mut self.obs,
        );
        self.fresh.iter_mut().for_each(|f| *f = false);
        if self.obs.iter().any(|o| o.heard()) {
            let dt = t - last_t;
            let outcome = match &self.likelihood {
                // Tempered by the time since the last update, and sensor
                // resetting: injected particles come from the map's
                // likelihood of these readings, not from anywhere.
                BleModel::RadioMap(m) => self.pf.update(&m.over(dt), &self.obs, &m.source(&self.obs, dt), &mut self.rng),
                _ => self.pf.update(&self.likelihood, &self.obs, &self.source, &mut self.rng),
            };
            if outcome.recovered {
                stats.pf_weight_resets += 1;
            }
        }
        let e = self.pf.estimate(self.estimate);
        out.push(PoseEstimate {
            t_s: t,
            x_m: e.pose.x,
            y_m: e.pose.y,
            theta_rad: self.motion.as_ref().map(|_| e.pose.theta),
            method: ctx.name.to_string(),
            covariance: Some(e.covariance),
        });
        self.last = Some((t, pose));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::offline::locate;
    use crate::pf::ThesisOdometry;
    use crate::sim::{simulate, thesis_lab};
    use crate::Scenario;

    fn lab(seed: u64) -> Scenario {
        let noise = ThesisOdometry::new(crate::pf::motion::THESIS_ALPHA).unwrap();
        simulate(&thesis_lab(), &noise, &mut crate::seeded_rng(seed)).unwrap().0
    }

    fn cfg() -> LocateConfig {
        let mut c = LocateConfig::default();
        c.pf.core.n_particles = 300;
        c
    }

    fn models(s: &Scenario) -> Vec<PathLossModel> {
        vec![PathLossModel { rssi_at_1m_dbm: -59.0, path_loss_exponent: 2.0 }; s.beacons.len()]
    }

    /// A live source: samples as they come, and a wall clock that ticks
    /// every 0.25 s once every sample up to it has arrived.
    fn live(s: &Scenario, method: Method, odom: bool) -> Vec<PoseEstimate> {
        let mut loc = OnlineLocator::new(&s.beacons, &models(s), &s.fingerprints, method, &cfg(), odom).unwrap();
        let mut out = Vec::new();
        let (mut r, mut o) = (0, 0);
        let mut clock = s.rssi[0].t_s;
        let t_last = s.rssi[s.rssi.len() - 1].t_s;
        while clock < t_last + 0.25 {
            let now = clock.min(t_last);
            while o < s.odom.len() && odom && s.odom[o].t_s <= now {
                while r < s.rssi.len() && s.rssi[r].t_s <= s.odom[o].t_s {
                    loc.push_rssi(s.rssi[r], &mut out);
                    r += 1;
                }
                loc.push_odom(s.odom[o], &mut out);
                o += 1;
            }
            while r < s.rssi.len() && s.rssi[r].t_s <= now {
                loc.push_rssi(s.rssi[r], &mut out);
                r += 1;
            }
            loc.advance(now, &mut out);
            clock += 0.25;
        }
        out
    }

    #[test]
    fn live_feeding_with_a_wall_clock_gives_the_offline_poses() {
        let s = lab(5);
        let mut no_odom = s.clone();
        no_odom.odom.clear();
        for (method, scenario, odom) in [
            ("trilat-gn", &s, true),
            ("knn3", &s, true),
            ("pf", &s, true),
            ("pf", &no_odom, false),
        ] {
            let m: Method = method.parse().unwrap();
            let (offline, _) = locate(scenario, m, &models(scenario), &cfg(), &mut ()).unwrap();
            let online = live(scenario, m, odom);
            assert!(offline.len() > 100, "{method}: {}", offline.len());
            assert_eq!(online, offline, "{method} (odometry: {odom})");
        }
    }

    #[test]
    fn bad_samples_are_counted_not_fatal() {
        let s = lab(2);
        for method in ["trilat-gn", "pf"] {
            let mut loc =
                OnlineLocator::new(&s.beacons, &models(&s), &[], method.parse().unwrap(), &cfg(), false).unwrap();
            let mut out = Vec::new();
            for r in &s.rssi[..200] {
                loc.push_rssi(*r, &mut out);
            }
            let n = out.len();
            loc.push_rssi(RssiSample { t_s: f64::NAN, beacon: 0, rssi_dbm: -60.0 }, &mut out);
            loc.push_rssi(RssiSample { t_s: f64::INFINITY, beacon: 0, rssi_dbm: -60.0 }, &mut out);
            loc.push_rssi(RssiSample { t_s: 5.0, beacon: 99, rssi_dbm: -60.0 }, &mut out);
            loc.push_rssi(RssiSample { t_s: 5.0, beacon: 0, rssi_dbm: f64::NEG_INFINITY }, &mut out);
            // Older than beacon 0's last sample: time went backwards.
            loc.push_rssi(RssiSample { t_s: 0.0, beacon: 0, rssi_dbm: -60.0 }, &mut out);
            // Readings no BLE controller reports.
            let last = s.rssi[199].t_s;
            loc.push_rssi(RssiSample { t_s: last, beacon: 1, rssi_dbm: 81.0 }, &mut out);
            loc.push_rssi(RssiSample { t_s: last, beacon: 1, rssi_dbm: 1e308 }, &mut out);
            assert_eq!(loc.stats().dropped_samples, 7, "{method}");
            loc.advance(f64::NAN, &mut out);
            assert_eq!(out.len(), n, "{method}: garbage produced estimates");
            assert!(out.iter().all(|p| p.x_m.is_finite() && p.y_m.is_finite()));
        }
    }

    #[test]
    fn a_clock_jump_of_years_is_skipped_and_counted_not_looped() {
        let s = lab(3);
        for method in ["trilat-gn", "pf"] {
            let mut loc =
                OnlineLocator::new(&s.beacons, &models(&s), &[], method.parse().unwrap(), &cfg(), false).unwrap();
            let mut out = Vec::new();
            loc.push_rssi(s.rssi[0], &mut out);
            let t = s.rssi[0].t_s + 1e9;
            loc.push_rssi(RssiSample { t_s: t, ..s.rssi[1] }, &mut out);
            loc.advance(t + 3.0, &mut out);
            let jumped: usize =
                loc.stats().no_fix.iter().filter(|(w, _)| w.contains("clock")).map(|(_, n)| n).sum();
            assert!(jumped > 900_000_000, "{method}: {:?}", loc.stats());
            assert!(out.len() < 10, "{method}: {}", out.len());
        }
    }

    #[test]
    fn a_time_so_large_the_period_vanishes_does_not_stall_the_clock() {
        // One advertisement stamped in nanoseconds among seconds (t = 1e16,
        // where 1e16 + 0.5 == 1e16): the loop used to add the period
        // forever. A live or DDS source is not validated like a file.
        let s = lab(3);
        for method in ["trilat-gn", "knn3", "pf"] {
            let fp = if method == "knn3" { s.fingerprints.clone() } else { Vec::new() };
            let mut loc = OnlineLocator::new(&s.beacons, &models(&s), &fp, method.parse().unwrap(), &cfg(), false).unwrap();
            let mut out = Vec::new();
            for r in &s.rssi[..50] {
                loc.push_rssi(*r, &mut out);
            }
            for k in 0..5 {
                loc.push_rssi(RssiSample { t_s: 1e16 + 4.0 * k as f64, ..s.rssi[50] }, &mut out);
            }
            loc.advance(1e16 + 40.0, &mut out);
            assert!(out.len() < 100, "{method}: {}", out.len());
            assert!(out.iter().all(|p| p.x_m.is_finite() && p.y_m.is_finite()), "{method}");
        }
    }

    #[test]
    fn advancing_before_the_first_sample_does_not_move_the_clock() {
        let s = lab(6);
        for method in ["trilat-gn", "pf"] {
            let m: Method = method.parse().unwrap();
            let mut a = OnlineLocator::new(&s.beacons, &models(&s), &[], m, &cfg(), false).unwrap();
            let mut b = OnlineLocator::new(&s.beacons, &models(&s), &[], m, &cfg(), false).unwrap();
            let (mut out_a, mut out_b) = (Vec::new(), Vec::new());
            // A live wall clock ticking while nothing is heard yet.
            for k in 0..10 {
                a.advance(s.rssi[0].t_s - 5.0 + 0.37 * k as f64, &mut out_a);
            }
            assert!(out_a.is_empty());
            for r in &s.rssi[..2000] {
                a.push_rssi(*r, &mut out_a);
                b.push_rssi(*r, &mut out_b);
            }
            assert!(!out_b.is_empty());
            assert_eq!(out_a, out_b, "{method}");
        }
    }

    #[test]
    fn odometry_going_backwards_nan_or_absurd_is_dropped() {
        let s = lab(4);
        let mut loc = OnlineLocator::new(&s.beacons, &models(&s), &[], Method::ParticleFilter, &cfg(), true).unwrap();
        let mut out = Vec::new();
        loc.push_odom(s.odom[10], &mut out);
        loc.push_odom(s.odom[5], &mut out);
        let mut bad = s.odom[11];
        bad.pose_in_odom.x = f64::NAN;
        loc.push_odom(bad, &mut out);
        // Finite, but beyond any building: its difference to the last overflows.
        bad.pose_in_odom.x = 1e308;
        loc.push_odom(bad, &mut out);
        assert_eq!(loc.stats().dropped_odometry, 3);
        assert!(out.is_empty());
    }

    #[test]
    fn wrong_model_count_and_no_beacons_are_errors() {
        let s = lab(1);
        let one = [PathLossModel { rssi_at_1m_dbm: -59.0, path_loss_exponent: 2.0 }];
        assert!(OnlineLocator::new(&s.beacons, &one, &[], Method::ParticleFilter, &cfg(), false).is_err());
        assert!(OnlineLocator::new(&[], &[], &[], Method::ParticleFilter, &cfg(), false).is_err());
        // kNN without a radio map.
        assert!(OnlineLocator::new(&s.beacons, &models(&s), &[], "knn3".parse().unwrap(), &cfg(), false).is_err());
    }
}
