//! The offline localization pipeline: a time-ordered [`Scenario`] in, pose
//! estimates out, for every method the crate has.
//!
//! It feeds the scenario's samples in time order to the streaming
//! [`OnlineLocator`], the engine the live scanner, the replay and the ROS 2
//! node use too, so offline and live give the same poses. Per beacon, RSSI
//! goes through a [`crate::FilterBank`] (with its staleness window), then:
//! - trilateration and fingerprinting produce one fix every `period_s`
//!   from the beacons heard within `window_s`;
//! - the particle filter predicts on every odometry sample that passes the
//!   [`UpdateGate`] (or every `period_s` with a random walk when there is no
//!   odometry) and weighs with the beacons heard since its last update.
//!
//! Pure: progress goes to a [`LocateObserver`], not to a terminal.

use std::fmt;

use crate::calibration::{fit_least_squares, samples_by_beacon};
use crate::choice::Choice;
use crate::error::{positive, Error, Result};
use crate::filter::FilterSpec;
use crate::fingerprint::KnnConfig;
use crate::online::OnlineLocator;
use crate::pf::{EstimateKind, PfConfig, UpdateGate};
use crate::trilat::{Solver, TrilatConfig};
use crate::{PathLossModel, Pose2, PoseEstimate, Scenario};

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

/// How to fill in beacons that have no model in beacons.csv
/// (`per-beacon`, `pooled`, `none`).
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

impl Choice for Calibrate {
    const KIND: &'static str = "calibration";
    const ALL: &'static [Self] = &[Calibrate::PerBeacon, Calibrate::Pooled, Calibrate::None];
    fn name(&self) -> &'static str {
        match self {
            Calibrate::PerBeacon => "per-beacon",
            Calibrate::Pooled => "pooled",
            Calibrate::None => "none",
        }
    }
}

crate::choice_str!(Calibrate);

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
        let bad = || Error::UnknownChoice { kind: "method", given: s.to_string(), valid: VALID.into() };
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

impl MotionChoice {
    /// The model `kind` with noise `alpha` (its defaults when `None`).
    pub fn new(kind: MotionKind, alpha: Option<[f64; 4]>) -> Self {
        let a = alpha.unwrap_or(kind.default_alpha());
        match kind {
            MotionKind::Thesis => MotionChoice::Thesis(a),
            MotionKind::Book => MotionChoice::Book(a),
        }
    }

    /// Which model this is.
    pub fn kind(&self) -> MotionKind {
        match self {
            MotionChoice::Thesis(_) => MotionKind::Thesis,
            MotionChoice::Book(_) => MotionKind::Book,
        }
    }
}

/// The odometry motion models by name (`thesis`, `book`), without their noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionKind {
    /// [`crate::pf::ThesisOdometry`] (thesis eq. 3.18-3.21).
    Thesis,
    /// [`crate::pf::BookOdometry`] (Probabilistic Robotics table 5.6, nav2_amcl).
    Book,
}

impl MotionKind {
    /// The noise the model uses unless told otherwise:
    /// [`crate::pf::motion::THESIS_ALPHA`] or [`crate::pf::motion::BOOK_ALPHA`].
    pub fn default_alpha(self) -> [f64; 4] {
        match self {
            MotionKind::Thesis => crate::pf::motion::THESIS_ALPHA,
            MotionKind::Book => crate::pf::motion::BOOK_ALPHA,
        }
    }
}

impl Choice for MotionKind {
    const KIND: &'static str = "motion model";
    const ALL: &'static [Self] = &[MotionKind::Thesis, MotionKind::Book];
    fn name(&self) -> &'static str {
        match self {
            MotionKind::Thesis => "thesis",
            MotionKind::Book => "book",
        }
    }
}

crate::choice_str!(MotionKind);

/// The particle filter's BLE likelihoods by name (`rssi`, `range`), without
/// their parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LikelihoodKind {
    /// [`LikelihoodChoice::Rssi`].
    Rssi,
    /// [`LikelihoodChoice::Range`].
    Range,
}

impl Choice for LikelihoodKind {
    const KIND: &'static str = "likelihood";
    const ALL: &'static [Self] = &[LikelihoodKind::Rssi, LikelihoodKind::Range];
    fn name(&self) -> &'static str {
        match self {
            LikelihoodKind::Rssi => "rssi",
            LikelihoodKind::Range => "range",
        }
    }
}

crate::choice_str!(LikelihoodKind);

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
    /// Occupancy grid the particles must stay in (see [`crate::pf::map`]):
    /// a move through or into a non-free cell is undone, with weight 0 when
    /// odometry drove it and weight 1 for the random walk. `None`: no map.
    pub map: Option<std::sync::Arc<crate::grid::OccupancyGrid>>,
    /// Walls between particle and beacon lower the expected RSSI by their
    /// attenuation ([`crate::pf::RssiThroughWalls`]); needs the RSSI
    /// likelihood. `None`: free space.
    pub walls: Option<std::sync::Arc<crate::sim::FloorPlan>>,
    /// The receiver's sensitivity, dBm: the RSSI likelihood is conditioned
    /// on a packet being heard at all (see
    /// [`crate::pf::RssiThroughWalls::detection_floor_dbm`]); needs the RSSI
    /// likelihood. `None`: not conditioned.
    pub detection_floor_dbm: Option<f64>,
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

impl Default for LocateConfig {
    /// The `beaconloc locate` defaults: alpha-beta 0.35 / 0.02 (the thesis's
    /// setting 1), a 2 s staleness window, one fix per second, 4 dB
    /// shadowing, Gauss-Newton, 3-NN, and a 2000-particle filter with the
    /// thesis's odometry noise, the RSSI-domain likelihood, nav2_amcl's
    /// update gate (0.2 m, 0.5 rad) and recovery rates, seed 0.
    fn default() -> Self {
        LocateConfig {
            filter: FilterSpec::default(),
            max_age_s: 2.0,
            period_s: 1.0,
            sigma_db: 4.0,
            receiver_z_m: None,
            trilat: TrilatConfig::new(Solver::GaussNewton),
            knn: KnnConfig::default(),
            pf: PfSettings {
                core: PfConfig { n_particles: 2000, jitter_xy_m: 0.02, jitter_theta_rad: 0.01, ..PfConfig::default() },
                motion: MotionChoice::new(MotionKind::Thesis, None),
                random_walk_sigma_m: 0.3,
                likelihood: LikelihoodChoice::Rssi { sigma_db: 4.0, outlier_weight: 0.05 },
                gate: UpdateGate { min_trans_m: 0.2, min_rot_rad: 0.5, max_interval_s: 1.0 },
                margin_m: 1.0,
                estimate: EstimateKind::WeightedMean,
                initial_pose: None,
                seed: 0,
                map: None,
                walls: None,
                detection_floor_dbm: None,
            },
        }
    }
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
        if let Some(f) = self.pf.detection_floor_dbm {
            crate::error::finite("detection_floor_dbm", f)?;
        }
        if (self.pf.walls.is_some() || self.pf.detection_floor_dbm.is_some()) && !matches!(self.pf.likelihood, LikelihoodChoice::Rssi { .. }) {
            return Err(Error::InvalidParameter {
                name: "walls / detection_floor_dbm",
                value: "with the range likelihood".into(),
                why: "they act on RSSI: use the rssi likelihood",
            });
        }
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
    /// RSSI samples dropped: out of time order, an unknown beacon index, or
    /// a non-finite time or value.
    pub dropped_samples: usize,
    /// Odometry samples dropped: non-finite, or older than the last one.
    pub dropped_odometry: usize,
}

impl LocateStats {
    /// Counts `n` fix attempts that failed for `why`.
    pub fn record_no_fix(&mut self, why: String, n: usize) {
        match self.no_fix.iter_mut().find(|(w, _)| *w == why) {
            Some((_, c)) => *c += n,
            None => self.no_fix.push((why, n)),
        }
    }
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
    let mut loc = OnlineLocator::new(&s.beacons, models, &s.fingerprints, method, cfg, !s.odom.is_empty())?;
    let t_first = s.rssi[0].t_s;
    let t_last = s.rssi[s.rssi.len() - 1].t_s;
    let total = t_last - t_first;
    let mut out = Vec::new();
    let mut next = 0usize;
    // Every RSSI sample at or before an odometry sample goes in first: a
    // tick uses the samples up to its own time.
    for o in &s.odom {
        while next < s.rssi.len() && s.rssi[next].t_s <= o.t_s {
            loc.push_rssi(s.rssi[next], &mut out);
            next += 1;
        }
        loc.push_odom(*o, &mut out);
        observer.progress((o.t_s - t_first).clamp(0.0, total), total);
    }
    for (k, r) in s.rssi[next..].iter().enumerate() {
        loc.push_rssi(*r, &mut out);
        if k % 1024 == 0 {
            observer.progress(r.t_s - t_first, total);
        }
    }
    loc.advance(t_last, &mut out);
    observer.progress(total, total);
    Ok((out, loc.stats()))
}
