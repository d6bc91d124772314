//! The pipeline's settings: the method, the particle filter's model
//! choices, [`LocateConfig`] with the defaults of `beaconloc locate`, and
//! what a run reports besides poses ([`LocateStats`]).

use crate::choice::Choice;
use crate::error::{positive, Error, Result};
use crate::fix::fingerprint::KnnConfig;
use crate::fix::trilat::{Solver, TrilatConfig};
use crate::pf::{AnyMotion, BookOdometry, EstimateKind, PfConfig, ThesisOdometry, UpdateGate};
use crate::rssi::filter::FilterSpec;
use crate::Pose2;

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

    /// The motion model itself: the one factory the BLE filter, the fused
    /// filter and the adapters build odometry models with.
    pub fn model(&self) -> Result<AnyMotion> {
        Ok(match *self {
            MotionChoice::Thesis(a) => AnyMotion::Thesis(ThesisOdometry::new(a)?),
            MotionChoice::Book(a) => AnyMotion::Book(BookOdometry::new(a)?),
        })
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

/// The std of [`LikelihoodChoice::Range`] when the range likelihood is
/// chosen by name, m.
pub const RANGE_SIGMA_M: f64 = 1.0;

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
    /// Random walk when there is no odometry: m per sqrt(s)
    /// (default [`RANDOM_WALK_SIGMA_M`]).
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
    pub map: Option<std::sync::Arc<crate::world::grid::OccupancyGrid>>,
    /// Walls between particle and beacon lower the expected RSSI by their
    /// attenuation ([`crate::pf::RssiThroughWalls`]); needs the RSSI
    /// likelihood. `None`: free space.
    pub walls: Option<std::sync::Arc<crate::world::FloorPlan>>,
    /// The receiver's sensitivity, dBm: the RSSI likelihood is conditioned
    /// on a packet being heard at all (see
    /// [`crate::pf::RssiThroughWalls::detection_floor_dbm`]); needs the RSSI
    /// likelihood. `None`: not conditioned.
    pub detection_floor_dbm: Option<f64>,
    /// A learned radio map ([`crate::radiomap`]): when set, the BLE
    /// likelihood is [`crate::pf::RadioMapLikelihood`] on it (with the RSSI
    /// likelihood's outlier weight), beacons not heard count as evidence,
    /// and `likelihood`'s own model is not used. Excludes `walls` and
    /// `detection_floor_dbm` (the map holds both).
    pub radio_map: Option<std::sync::Arc<crate::radiomap::RssiMap>>,
    /// The radio-map likelihood's evidence budget, in beacons per second
    /// (see [`crate::pf::RadioMapLikelihood`]), > 0.
    pub radio_map_budget: f64,
}

/// Weight of the RSSI likelihoods' uniform outlier term `locate` uses.
pub const OUTLIER_WEIGHT: f64 = 0.05;

/// The default random walk without odometry, m per sqrt(s). Chosen on the
/// simulator: the four presets with a survey, their odometry removed,
/// driven at 0.3, 0.6, 1.0 and 1.4 m/s (robots to walking people), seeds
/// 1-3, the default filter with `auto`'s model. Of 0.3, 0.5, 0.7, 0.8, 1.0,
/// 1.2 and 1.5, 1.0 had the lowest mean error (0.81 m) and the lowest mean
/// ratio to each run's best (1.06). The earlier 0.3 was 1.32 times the best
/// on average, worst at walking speed, where the cloud cannot keep up.
/// `beaconloc experiment radiomap` re-runs the sweep (its random-walk
/// section and `random_walk.csv`).
pub const RANDOM_WALK_SIGMA_M: f64 = 1.0;

/// The radio-map likelihood's evidence budget `locate` uses, in beacons
/// per second: chosen on the simulator's presets (`beaconloc experiment
/// radiomap`), never on the recordings it is checked on.
pub const RADIO_MAP_BUDGET: f64 = 10.0;

impl PfSettings {
    /// The RSSI likelihoods' `(sigma_db, outlier_weight)`: the configured
    /// ones with the RSSI likelihood, else `sigma_db` and
    /// [`OUTLIER_WEIGHT`] (what the radio map and its cross-validation use
    /// whatever `likelihood` says).
    pub fn rssi_spread_and_outlier(&self, sigma_db: f64) -> (f64, f64) {
        match self.likelihood {
            LikelihoodChoice::Rssi { sigma_db, outlier_weight } => (sigma_db, outlier_weight),
            LikelihoodChoice::Range { .. } => (sigma_db, OUTLIER_WEIGHT),
        }
    }
}

/// Everything [`super::locate`] needs besides the scenario.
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
                random_walk_sigma_m: RANDOM_WALK_SIGMA_M,
                likelihood: LikelihoodChoice::Rssi { sigma_db: 4.0, outlier_weight: OUTLIER_WEIGHT },
                gate: UpdateGate { min_trans_m: 0.2, min_rot_rad: 0.5, max_interval_s: 1.0 },
                margin_m: 1.0,
                estimate: EstimateKind::WeightedMean,
                initial_pose: None,
                seed: 0,
                map: None,
                walls: None,
                detection_floor_dbm: None,
                radio_map: None,
                radio_map_budget: RADIO_MAP_BUDGET,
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
        // Finite but absurd values ran to exit 0 with nothing useful (a
        // period of 1e-300 s: 1.8e19 ticks skipped and one estimate).
        within("period_s", self.period_s, PERIOD_RANGE_S, "must be within [0.001, 3600] s")?;
        within("max_age_s", self.max_age_s, (1e-3, 86_400.0), "must be within [0.001, 86400] s")?;
        within("sigma_db", self.sigma_db, (1e-3, 100.0), "must be within [0.001, 100] dB")?;
        within("random_walk_sigma_m", self.pf.random_walk_sigma_m, (1e-6, 100.0), "must be within [1e-6, 100] m per sqrt(s)")?;
        if let Some(z) = self.receiver_z_m {
            within("receiver_z_m", z, (-crate::MAX_COORD_M, crate::MAX_COORD_M), "must be within 100000 m")?;
        }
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
        if self.pf.radio_map.is_some() && (self.pf.walls.is_some() || self.pf.detection_floor_dbm.is_some()) {
            return Err(Error::InvalidParameter {
                name: "radio_map",
                value: "with walls or a detection floor".into(),
                why: "a radio map already holds the walls and where beacons are heard: use one or the other",
            });
        }
        if !(self.pf.radio_map_budget > 0.0 && self.pf.radio_map_budget <= 1e6) {
            return Err(Error::InvalidParameter { name: "radio_map_budget", value: self.pf.radio_map_budget.to_string(), why: "must be in (0, 1e6] beacons" });
        }
        Ok(())
    }
}

/// The tick period `period_s` may have, s: a millisecond to an hour.
pub const PERIOD_RANGE_S: (f64, f64) = (1e-3, 3600.0);

fn within(name: &'static str, v: f64, (lo, hi): (f64, f64), why: &'static str) -> Result<()> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        let value = if v != 0.0 && (v.abs() >= 1e6 || v.abs() < 1e-4) { format!("{v:e}") } else { v.to_string() };
        Err(Error::InvalidParameter { name, value, why })
    }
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

