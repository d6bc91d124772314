//! The offline localization pipeline: a time-ordered [`Scenario`] in, pose
//! estimates out, for every method the crate has.
//!
//! Per beacon, RSSI goes through a [`FilterBank`] (with its staleness
//! window), then:
//! - trilateration and fingerprinting produce one fix every `period_s`
//!   from the beacons heard within `window_s`;
//! - the particle filter predicts on every odometry sample that passes the
//!   [`UpdateGate`] (or every `period_s` with a random walk when there is no
//!   odometry) and weighs with the beacons heard since its last update.
//!
//! Pure: progress goes to a [`LocateObserver`], not to a terminal.

use std::fmt;

use crate::calibration::{fit_least_squares, samples_by_beacon};
use crate::error::{positive, Error, Result};
use crate::filter::{FilterBank, FilterSpec};
use crate::fingerprint::{self, KnnConfig, RadioMap};
use crate::pf::{
    BeaconObs, BookOdometry, EstimateKind, OdomDelta, ParticleFilter, PfConfig,
    RandomWalk, RangeGaussian, RssiLogNormal, ThesisOdometry, UniformBox, UpdateGate,
};
use crate::trilat::{self, RangeObs, Solver, TrilatConfig};
use crate::{Cov2, PathLossModel, Point2, Pose2, PoseEstimate, Scenario};

/// Where a beacon's path-loss model came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelSource {
    /// The model columns of beacons.csv.
    BeaconsCsv,
    /// A least-squares fit to this beacon's calibration.csv samples.
    Calibration,
    /// A least-squares fit to all beacons' calibration samples together.
    PooledCalibration,
    /// The configured default model.
    Default,
}

impl fmt::Display for ModelSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ModelSource::BeaconsCsv => "beacons.csv",
            ModelSource::Calibration => "calibration.csv (per beacon)",
            ModelSource::PooledCalibration => "calibration.csv (pooled)",
            ModelSource::Default => "default",
        })
    }
}

/// How to fill in beacons that have no model in beacons.csv.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Calibrate {
    /// Use the default model.
    None,
    /// Fit each beacon to its own calibration samples (pooled fit if it has
    /// too few, then the default).
    PerBeacon,
    /// One pooled fit for all.
    Pooled,
}

/// One path-loss model per beacon: beacons.csv where it has one, else
/// calibration as `calibrate` says, else `default`. A fit that is badly
/// conditioned (the thesis's beacon C) is not used.
pub fn resolve_models(s: &Scenario, default: PathLossModel, calibrate: Calibrate) -> Vec<(PathLossModel, ModelSource)> {
    // Samples of beacons outside the list cannot occur in a scenario read
    // from disk; if a caller built one, no beacon gets a fitted model.
    let per_beacon = samples_by_beacon(&s.calibration, s.beacons.len()).unwrap_or_default();
    let all: Vec<(f64, f64)> = per_beacon.iter().flatten().copied().collect();
    let good = |v: &[(f64, f64)]| fit_least_squares(v, 3.0).ok().filter(|f| f.conditioning.ok).map(|f| f.model);
    let pooled = if calibrate == Calibrate::None { None } else { good(&all) };
    s.beacons
        .iter()
        .enumerate()
        .map(|(i, b)| {
            if let Some(m) = b.model {
                return (m, ModelSource::BeaconsCsv);
            }
            if calibrate == Calibrate::PerBeacon {
                if let Some(m) = per_beacon.get(i).and_then(|v| good(v)) {
                    return (m, ModelSource::Calibration);
                }
            }
            match pooled {
                Some(m) => (m, ModelSource::PooledCalibration),
                None => (default, ModelSource::Default),
            }
        })
        .collect()
}

/// A localization method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Trilateration with the given solver.
    Trilateration(Solver),
    /// k nearest neighbours in signal space (thesis 3.1).
    Knn {
        /// Neighbours.
        k: usize,
        /// Distance-weighted centroid.
        weighted: bool,
    },
    /// The particle filter.
    ParticleFilter,
}

impl Method {
    /// Every method, in the order reports list them.
    pub fn all() -> Vec<Method> {
        let mut v: Vec<Method> = Solver::ALL.iter().map(|s| Method::Trilateration(*s)).collect();
        v.push(Method::Knn { k: 1, weighted: false });
        v.push(Method::Knn { k: 3, weighted: false });
        v.push(Method::Knn { k: 3, weighted: true });
        v.push(Method::ParticleFilter);
        v
    }

    /// The label used in poses.csv, without the filter suffix.
    pub fn label(&self) -> String {
        match self {
            Method::Trilateration(s) => format!(
                "trilat-{}",
                match s {
                    Solver::Linear => "linear",
                    Solver::GaussNewton => "gn",
                    Solver::LevenbergMarquardt => "lm",
                    Solver::Lbfgs => "lbfgs",
                }
            ),
            Method::Knn { k, weighted: false } => format!("knn{k}"),
            Method::Knn { k, weighted: true } => format!("wknn{k}"),
            Method::ParticleFilter => "pf".into(),
        }
    }
}

impl std::str::FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        const VALID: &str = "trilat (= trilat-gn), trilat-linear, trilat-gn, trilat-lm, trilat-lbfgs, knn, knnK, wknn, wknnK, pf";
        let bad = || Error::UnknownChoice { kind: "method", given: s.to_string(), valid: VALID };
        let s = s.trim().to_ascii_lowercase();
        if s == "pf" || s == "particle-filter" {
            return Ok(Method::ParticleFilter);
        }
        if s == "trilat" {
            return Ok(Method::Trilateration(Solver::GaussNewton));
        }
        if let Some(rest) = s.strip_prefix("trilat-") {
            return rest.parse::<Solver>().map(Method::Trilateration).map_err(|_| bad());
        }
        for (prefix, weighted) in [("wknn", true), ("knn", false)] {
            if let Some(rest) = s.strip_prefix(prefix) {
                let k = if rest.is_empty() { 3 } else { rest.parse::<usize>().map_err(|_| bad())? };
                if k == 0 {
                    return Err(bad());
                }
                return Ok(Method::Knn { k, weighted });
            }
        }
        Err(bad())
    }
}

/// Odometry motion model choice for the particle filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotionChoice {
    /// Thesis eq. 3.18-3.21 (variance linear in the motion).
    Thesis([f64; 4]),
    /// Probabilistic Robotics table 5.6 / nav2_amcl (variance in squared motion).
    Book([f64; 4]),
}

/// Measurement model choice for the particle filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LikelihoodChoice {
    /// Gaussian in range (thesis 3.24-3.28), sigma in m plus a fraction of the range.
    Range {
        /// Fixed part of the std, m.
        sigma_m: f64,
        /// Part proportional to the measured range.
        sigma_rel: f64,
    },
    /// Log-normal shadowing: Gaussian in dB, with a uniform outlier term.
    Rssi {
        /// Shadowing std, dB.
        sigma_db: f64,
        /// Weight of the outlier term.
        outlier_weight: f64,
    },
}

/// The particle filter's settings in the pipeline.
#[derive(Debug, Clone, PartialEq)]
pub struct PfSettings {
    /// Filter core settings (particles, resampling, augmented MCL).
    pub core: PfConfig,
    /// Motion model when there is odometry.
    pub motion: MotionChoice,
    /// Random walk when there is no odometry: m per sqrt(s).
    pub random_walk_sigma_m: f64,
    /// Measurement model.
    pub likelihood: LikelihoodChoice,
    /// When to update (nav2_amcl update_min_d / update_min_a, plus a maximum interval).
    pub gate: UpdateGate,
    /// The initial cloud and injected particles cover the beacons' bounding
    /// box grown by this margin, m.
    pub margin_m: f64,
    /// How the published pose is taken from the cloud.
    pub estimate: EstimateKind,
    /// Start around this pose (with std in m and rad) instead of uniformly
    /// over the area (nav2_amcl's `initial_pose`).
    pub initial_pose: Option<(Pose2, f64, f64)>,
    /// Seed of the filter's random numbers.
    pub seed: u64,
}

/// Everything [`locate`] needs besides the scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct LocateConfig {
    /// Per-beacon RSSI filter.
    pub filter: FilterSpec,
    /// A beacon not heard for this long is dropped from the estimate, s.
    pub max_age_s: f64,
    /// Interval between trilateration / fingerprinting fixes, s.
    pub period_s: f64,
    /// Shadowing std assumed when turning RSSI into range uncertainty, dB.
    pub sigma_db: f64,
    /// Receiver height, m; with beacon heights, ranges become 3-D.
    pub receiver_z_m: Option<f64>,
    /// Trilateration settings (its `solver` is replaced by the method's).
    pub trilat: TrilatConfig,
    /// Fingerprinting settings (k and weighting replaced by the method's).
    pub knn: KnnConfig,
    /// Particle filter settings.
    pub pf: PfSettings,
}

impl LocateConfig {
    /// Checks the pipeline's own parameters (the parts check theirs).
    pub fn validate(&self) -> Result<()> {
        positive("max_age_s", self.max_age_s)?;
        positive("period_s", self.period_s)?;
        positive("sigma_db", self.sigma_db)?;
        positive("random_walk_sigma_m", self.pf.random_walk_sigma_m)?;
        self.filter.validate()?;
        self.trilat.validate()?;
        self.pf.core.validate()?;
        Ok(())
    }
}

/// Progress of a long run, for a progress bar (observers instead of prints).
pub trait LocateObserver {
    /// `done_s` of `total_s` seconds of data processed.
    fn progress(&mut self, done_s: f64, total_s: f64);
}

/// An observer that ignores everything.
impl LocateObserver for () {
    fn progress(&mut self, _done_s: f64, _total_s: f64) {}
}

/// What a run produced besides poses.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LocateStats {
    /// Fix attempts that gave no fix, with the reason and how often.
    pub no_fix: Vec<(String, usize)>,
    /// Fixes flagged as far outside the beacons' area (still reported).
    pub outside_area: usize,
    /// Particle filter updates in which the weights collapsed and were reset.
    pub pf_weight_resets: usize,
    /// RSSI samples the filter bank dropped (out of time order, or rejected).
    pub dropped_samples: usize,
}

impl LocateStats {
    fn no_fix(&mut self, why: String) {
        match self.no_fix.iter_mut().find(|(w, _)| *w == why) {
            Some((_, n)) => *n += 1,
            None => self.no_fix.push((why, 1)),
        }
    }
}

fn bounds(s: &Scenario, margin: f64) -> (Point2, Point2) {
    let mut lo = Point2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for b in &s.beacons {
        lo.x = lo.x.min(b.position.x);
        lo.y = lo.y.min(b.position.y);
        hi.x = hi.x.max(b.position.x);
        hi.y = hi.y.max(b.position.y);
    }
    (Point2::new(lo.x - margin, lo.y - margin), Point2::new(hi.x + margin, hi.y + margin))
}

/// The method label written to poses.csv: `<method>_<filter>`, e.g. `pf_ab`.
pub fn label(method: &Method, filter: &FilterSpec) -> String {
    format!("{}_{}", method.label(), filter.label())
}

/// Runs `method` over the scenario. `models` gives each beacon's path-loss
/// model (see [`resolve_models`]).
pub fn locate<O: LocateObserver>(
    s: &Scenario,
    method: Method,
    models: &[PathLossModel],
    cfg: &LocateConfig,
    observer: &mut O,
) -> Result<(Vec<PoseEstimate>, LocateStats)> {
    cfg.validate()?;
    if models.len() != s.beacons.len() {
        return Err(Error::InvalidParameter {
            name: "models",
            value: models.len().to_string(),
            why: "need one path-loss model per beacon",
        });
    }
    if s.rssi.is_empty() {
        return Err(Error::NotEnoughData("no RSSI samples for known beacons".into()));
    }
    // Readers sort by time (and count what they reordered); a scenario built
    // in code must be sorted too, or time would run backwards in the filters.
    let backwards = |a: f64, b: f64| a.is_nan() || b.is_nan() || a > b;
    if s.rssi.windows(2).any(|w| backwards(w[0].t_s, w[1].t_s)) {
        return Err(Error::InvalidParameter { name: "rssi", value: "unsorted".into(), why: "samples must be sorted by time" });
    }
    if s.odom.windows(2).any(|w| backwards(w[0].t_s, w[1].t_s)) {
        return Err(Error::InvalidParameter { name: "odom", value: "unsorted".into(), why: "samples must be sorted by time" });
    }
    let periodic = match method {
        Method::ParticleFilter => return locate_pf(s, models, cfg, observer),
        Method::Trilateration(solver) => {
            Periodic::Trilateration(TrilatConfig { solver, receiver_z_m: cfg.receiver_z_m, ..cfg.trilat })
        }
        Method::Knn { k, weighted } => Periodic::Knn(
            Box::new(RadioMap::from_rows(&s.fingerprints, s.beacons.len())?),
            KnnConfig { k, weighted, ..cfg.knn },
        ),
    };
    locate_periodic(s, &periodic, &label(&method, &cfg.filter), models, cfg, observer)
}

/// The once-per-period localizers, resolved with their settings.
enum Periodic {
    Trilateration(TrilatConfig),
    Knn(Box<RadioMap>, KnnConfig),
}

fn locate_periodic<O: LocateObserver>(
    s: &Scenario,
    periodic: &Periodic,
    name: &str,
    models: &[PathLossModel],
    cfg: &LocateConfig,
    observer: &mut O,
) -> Result<(Vec<PoseEstimate>, LocateStats)> {
    let mut bank = FilterBank::new(cfg.filter, s.beacons.len(), cfg.max_age_s)?;
    let mut stats = LocateStats::default();
    let estimate = |t_s: f64, p: Point2, covariance: Cov2| PoseEstimate {
        t_s,
        x_m: p.x,
        y_m: p.y,
        theta_rad: None,
        method: name.to_string(),
        covariance: Some(covariance),
    };
    let t_first = s.rssi[0].t_s;
    let t_last = s.rssi[s.rssi.len() - 1].t_s;
    let mut out = Vec::new();
    let mut next = 0usize;
    let mut tick = t_first.floor() + cfg.period_s;
    let mut previous: Option<Point2> = None;
    let mut obs: Vec<RangeObs> = Vec::new();
    while tick <= t_last + 1e-9 {
        while next < s.rssi.len() && s.rssi[next].t_s <= tick {
            let r = &s.rssi[next];
            if bank.push(r.beacon, r.t_s, r.rssi_dbm).is_err() {
                stats.dropped_samples += 1;
            }
            next += 1;
        }
        match periodic {
            Periodic::Trilateration(tcfg) => {
                obs.clear();
                for c in bank.current(tick) {
                    let m = &models[c.beacon];
                    let range_m = m.range_for(c.rssi_dbm);
                    let beacon = &s.beacons[c.beacon];
                    obs.push(RangeObs {
                        beacon: beacon.position,
                        beacon_z_m: beacon.z_m,
                        range_m,
                        sigma_m: m.range_sigma(range_m, cfg.sigma_db).max(0.05),
                    });
                }
                match trilat::solve(&obs, tcfg) {
                    Ok(fix) => {
                        if fix.outside_area {
                            stats.outside_area += 1;
                        }
                        out.push(estimate(tick, fix.position, fix.covariance));
                    }
                    Err(why) => stats.no_fix(why.to_string()),
                }
            }
            Periodic::Knn(map, kcfg) => match fingerprint::locate(map, &bank.current_vector(tick), kcfg, previous) {
                Ok(fix) => {
                    previous = Some(fix.position);
                    let var = fix.spread_m * fix.spread_m;
                    out.push(estimate(tick, fix.position, Cov2 { xx: var, yy: var, xy: 0.0 }));
                }
                Err(e) => stats.no_fix(e.to_string()),
            },
        }
        observer.progress(tick - t_first, t_last - t_first);
        tick += cfg.period_s;
    }
    stats.dropped_samples += bank.dropped_out_of_order() as usize;
    Ok((out, stats))
}

enum AnyMotion {
    Thesis(ThesisOdometry),
    Book(BookOdometry),
    Walk(RandomWalk),
}

impl AnyMotion {
    fn predict<R: rand::Rng + ?Sized>(&self, pf: &mut ParticleFilter, d: &OdomDelta, dt: f64, rng: &mut R) {
        match self {
            AnyMotion::Thesis(m) => pf.predict(m, d, dt, rng),
            AnyMotion::Book(m) => pf.predict(m, d, dt, rng),
            AnyMotion::Walk(m) => pf.predict(m, d, dt, rng),
        }
    }
}

enum AnyLikelihood {
    Range(RangeGaussian),
    Rssi(RssiLogNormal),
}

fn locate_pf<O: LocateObserver>(
    s: &Scenario,
    models: &[PathLossModel],
    cfg: &LocateConfig,
    observer: &mut O,
) -> Result<(Vec<PoseEstimate>, LocateStats)> {
    let name = label(&Method::ParticleFilter, &cfg.filter);
    let st = &cfg.pf;
    let mut rng = crate::seeded_rng(st.seed);
    let mut bank = FilterBank::new(cfg.filter, s.beacons.len(), cfg.max_age_s)?;
    let mut stats = LocateStats::default();
    let (lo, hi) = bounds(s, st.margin_m);
    let source = UniformBox::new(lo, hi)?;
    let mut pf = ParticleFilter::new(st.core)?;
    match st.initial_pose {
        Some((pose, sigma_xy, sigma_theta)) => pf.init_gaussian(pose, sigma_xy, sigma_theta, &mut rng)?,
        None => pf.init_uniform(lo, hi, &mut rng)?,
    }
    let likelihood = match st.likelihood {
        LikelihoodChoice::Range { sigma_m, sigma_rel } => AnyLikelihood::Range(RangeGaussian::new(sigma_m, sigma_rel)?),
        LikelihoodChoice::Rssi { sigma_db, outlier_weight } => {
            AnyLikelihood::Rssi(RssiLogNormal::new(sigma_db, outlier_weight, 60.0)?)
        }
    };
    let walk = AnyMotion::Walk(RandomWalk::new(st.random_walk_sigma_m, 0.5)?);
    let motion = if s.odom.is_empty() {
        None
    } else {
        Some(match st.motion {
            MotionChoice::Thesis(a) => AnyMotion::Thesis(ThesisOdometry::new(a)?),
            MotionChoice::Book(a) => AnyMotion::Book(BookOdometry::new(a)?),
        })
    };
    let dz = |b: usize| match (s.beacons[b].z_m, cfg.receiver_z_m) {
        (Some(z), Some(rz)) => z - rz,
        _ => 0.0,
    };

    // The clock: odometry samples when there are any, else a fixed period.
    let t_first = s.rssi[0].t_s;
    let t_last = s.rssi[s.rssi.len() - 1].t_s;
    let ticks: Vec<(f64, Option<Pose2>)> = if s.odom.is_empty() {
        let n = ((t_last - t_first) / cfg.period_s).floor() as usize;
        (1..=n).map(|k| (t_first + k as f64 * cfg.period_s, None)).collect()
    } else {
        s.odom.iter().map(|o| (o.t_s, Some(o.pose_in_odom))).collect()
    };
    let mut next = 0usize;
    let mut fresh = vec![false; s.beacons.len()];
    let mut last_pose = ticks.first().and_then(|t| t.1);
    let mut last_t = ticks.first().map(|t| t.0).unwrap_or(t_first);
    let mut obs: Vec<BeaconObs> = Vec::new();
    let mut out = Vec::new();
    for &(t, pose) in ticks.iter().skip(1) {
        while next < s.rssi.len() && s.rssi[next].t_s <= t {
            let r = &s.rssi[next];
            match bank.push(r.beacon, r.t_s, r.rssi_dbm) {
                Ok(_) => fresh[r.beacon] = true,
                Err(_) => stats.dropped_samples += 1,
            }
            next += 1;
        }
        let go = match (pose, last_pose) {
            (Some(now), Some(prev)) => st.gate.should_update(prev, now, t - last_t),
            _ => true,
        };
        if !go {
            continue;
        }
        match (&motion, pose, last_pose) {
            (Some(m), Some(now), Some(prev)) => m.predict(&mut pf, &OdomDelta::between(prev, now), t - last_t, &mut rng),
            _ => walk.predict(&mut pf, &OdomDelta { rot1: 0.0, trans: 0.0, rot2: 0.0 }, t - last_t, &mut rng),
        }
        obs.clear();
        for c in bank.current(t) {
            let (b, rssi) = (c.beacon, c.rssi_dbm);
            if !fresh[b] {
                continue;
            }
            let m = models[b];
            obs.push(BeaconObs {
                beacon: s.beacons[b].position,
                dz_m: dz(b),
                rssi_dbm: rssi,
                range_m: m.range_for(rssi),
                model: m,
            });
        }
        fresh.iter_mut().for_each(|f| *f = false);
        if !obs.is_empty() {
            let outcome = match &likelihood {
                AnyLikelihood::Range(l) => pf.update(l, &obs, &source, &mut rng),
                AnyLikelihood::Rssi(l) => pf.update(l, &obs, &source, &mut rng),
            };
            if outcome.recovered {
                stats.pf_weight_resets += 1;
            }
        }
        let e = pf.estimate(st.estimate);
        out.push(PoseEstimate {
            t_s: t,
            x_m: e.pose.x,
            y_m: e.pose.y,
            theta_rad: motion.as_ref().map(|_| e.pose.theta),
            method: name.clone(),
            covariance: Some(e.covariance),
        });
        last_pose = pose;
        last_t = t;
        observer.progress(t - t_first, t_last - t_first);
    }
    stats.dropped_samples += bank.dropped_out_of_order() as usize;
    Ok((out, stats))
}
