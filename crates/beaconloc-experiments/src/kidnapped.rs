//! Experiment 5.6, the kidnapped robot (planned in the thesis, never run
//! there): a laser localizer cannot tell twin rooms apart and does not
//! notice being carried from one to the other; BLE beacons can.
//!
//! On [`crate::kidnap_trials`]' runs (the `kidnap-twins` building, many
//! seeds, the robot carried from room 1 to room 2, to the same spot or
//! elsewhere) five localizers are scored:
//!
//! | key | what |
//! |---|---|
//! | `amcl` | laser MCL as nav2_amcl ships it (likelihood field, KLD, no recovery) |
//! | `amcl-recovery` | the same with augmented MCL (`alpha_slow` 0.001, `alpha_fast` 0.1): uniform injection over free space |
//! | `ble-pf` | the BLE particle filter alone (RSSI likelihood through the walls, odometry, map) |
//! | `fused` | [`beaconloc::amcl::FusedLocalizer`]: laser and BLE weigh the same particles, recovery draws from the BLE posterior |
//! | `amcl+supervisor` | `amcl` watched by [`beaconloc::amcl::supervisor::Supervisor`], which sends `/initialpose` at the BLE fix when they disagree |
//! | `ble-pf-radiomap` | `ble-pf` on a radio map the robot learned itself (no walls given): one laser-localized drive per building, its confident poses only |
//! | `fused-radiomap` | `fused` with that radio map as its BLE likelihood |
//!
//! Per method: success rate (recovered: error below 0.5 m and staying
//! there to the end, at least 10 s), time to recover, error after
//! recovery; re-initializations per hour on normal drives without a
//! kidnapping (any of them is false); global localization from an unknown
//! start. Plots of the error over time with the kidnapping marked.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use beaconloc::amcl::{AmclConfig, FusedConfig, FusedLocalizer, FusionMode, LikelihoodField, LikelihoodFieldConfig};
use beaconloc::world::laser::LaserScan;
use beaconloc::pipeline::{resolve_models, Calibrate, LocateConfig, Method};
use beaconloc::pipeline::online::OnlineLocator;
use beaconloc::pf::{BookOdometry, OdometryCalibration};
use beaconloc::amcl::supervisor::{Supervisor, SupervisorConfig};
use beaconloc::world::grid::OccupancyGrid;
use beaconloc::world::FloorPlan;
use beaconloc::{OdomSample, PathLossModel, PoseEstimate, RssiSample, Scenario};

use beaconloc::radiomap::survey::{self, TrustedPose};
use beaconloc::radiomap::{MapConfig, RssiMap};

use crate::kidnap_trials::{kidnap_trial, normal_drive, row_drive, row_trial, Destination, Trial};
use crate::plot::{self, colors, Chart, Figure, Legend, Series, Style};
use crate::recovery::{errors_against, median_with_failures, recovery, Recovery};
use crate::report::{self, fixed, md_table, num, Csv};
use crate::{Error, Experiment, Outcome, Result, Scale};

/// The localizers compared, in report order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MethodKey {
    /// Laser MCL, no recovery.
    Amcl,
    /// Laser MCL with augmented-MCL recovery.
    AmclRecovery,
    /// BLE particle filter alone.
    BlePf,
    /// Laser and BLE fused, BLE-posterior recovery.
    Fused,
    /// Laser MCL re-initialized by the supervisor.
    Supervised,
    /// BLE particle filter alone on the self-surveyed radio map.
    BlePfMap,
    /// Laser and BLE fused, BLE on the self-surveyed radio map.
    FusedMap,
}

impl MethodKey {
    /// Every method, in report order.
    pub const ALL: [MethodKey; 7] =
        [MethodKey::Amcl, MethodKey::AmclRecovery, MethodKey::BlePf, MethodKey::Fused, MethodKey::Supervised, MethodKey::BlePfMap, MethodKey::FusedMap];

    /// Short name for files and tables.
    pub fn key(self) -> &'static str {
        match self {
            MethodKey::Amcl => "amcl",
            MethodKey::AmclRecovery => "amcl-recovery",
            MethodKey::BlePf => "ble-pf",
            MethodKey::Fused => "fused",
            MethodKey::Supervised => "amcl+supervisor",
            MethodKey::BlePfMap => "ble-pf-radiomap",
            MethodKey::FusedMap => "fused-radiomap",
        }
    }

    /// Name for the report.
    pub fn name(self) -> &'static str {
        match self {
            MethodKey::Amcl => "laser AMCL (nav2 defaults, no recovery)",
            MethodKey::AmclRecovery => "laser AMCL + augmented MCL",
            MethodKey::BlePf => "BLE particle filter alone",
            MethodKey::Fused => "laser + BLE fused",
            MethodKey::Supervised => "laser AMCL + BLE supervisor",
            MethodKey::BlePfMap => "BLE particle filter alone, self-surveyed radio map",
            MethodKey::FusedMap => "laser + BLE fused, self-surveyed radio map",
        }
    }

    fn color(self) -> plotters::style::RGBColor {
        match self {
            MethodKey::Amcl => colors::GREY,
            MethodKey::AmclRecovery => colors::ORANGE,
            MethodKey::BlePf => colors::BLUE,
            MethodKey::Fused => colors::GREEN,
            MethodKey::Supervised => colors::PURPLE,
            MethodKey::BlePfMap => colors::CYAN,
            MethodKey::FusedMap => colors::OLIVE,
        }
    }
}

/// How the localizer starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// Around the true start pose (0.2 m, 0.1 rad), as after `/initialpose`.
    Known,
    /// Nothing known: uniform over free space (global localization).
    Unknown,
}

/// One method's run on one trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The method.
    pub method: MethodKey,
    /// Its estimates.
    pub poses: Vec<PoseEstimate>,
    /// `(t, error)` of each estimate against the exact truth.
    pub errors: Vec<(f64, f64)>,
    /// Times of its re-initializations: the supervisor's `/initialpose`,
    /// the fused gate's re-seedings, and updates that replaced at least
    /// [`BIG_INJECTION`] of the particles (events closer than
    /// [`EVENT_MERGE_S`] are one).
    pub reinits: Vec<f64>,
}

/// An update that replaces at least this fraction of the particles counts
/// as a re-initialization. Augmented MCL's background injections stay near
/// `alpha_fast` (10 %) per update here (the short-term average restarts
/// after each), so they are recovery attempts, not re-initializations.
pub const BIG_INJECTION: f64 = 0.5;
/// Re-initializations closer than this are one event, s.
pub const EVENT_MERGE_S: f64 = 5.0;
/// Error below which a localizer counts as recovered, m.
pub const RECOVERED_M: f64 = 0.5;
/// How long it must stay recovered before the data end, s.
pub const MIN_HOLD_S: f64 = 10.0;

fn push_event(v: &mut Vec<f64>, t: f64) {
    if v.last().is_none_or(|&l| t - l >= EVENT_MERGE_S) {
        v.push(t);
    }
}

/// One time-ordered input event.
#[derive(Clone, Copy)]
pub(crate) enum Ev<'a> {
    Rssi(RssiSample),
    Odom(OdomSample),
    Scan(&'a LaserScan),
}

/// Every sample of `s` in time order; at equal times RSSI, then odometry,
/// then scans (the order the streaming localizers require).
fn events(s: &Scenario) -> Vec<Ev<'_>> {
    let mut v: Vec<(f64, u8, Ev)> = Vec::with_capacity(s.rssi.len() + s.odom.len() + s.scans.len());
    v.extend(s.rssi.iter().map(|r| (r.t_s, 0, Ev::Rssi(*r))));
    v.extend(s.odom.iter().map(|o| (o.t_s, 1, Ev::Odom(*o))));
    v.extend(s.scans.iter().map(|sc| (sc.t_s, 2, Ev::Scan(sc))));
    v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    v.into_iter().map(|e| e.2).collect()
}

/// What every method of a trial shares, computed once: the merged input
/// stream, the fitted models, the map, its likelihood field and the walls.
pub struct Prepared<'a> {
    trial: &'a Trial,
    pub(crate) events: Vec<Ev<'a>>,
    models: Vec<PathLossModel>,
    grid: Arc<OccupancyGrid>,
    field: LikelihoodField,
    walls: Arc<FloorPlan>,
    radio_map: Option<Arc<RssiMap>>,
}

impl<'a> Prepared<'a> {
    /// The trial it was prepared from.
    pub fn trial(&self) -> &'a Trial {
        self.trial
    }

    /// The same preparation with another radio map (nothing recomputed).
    pub fn with_radio_map(&self, radio_map: Option<Arc<RssiMap>>) -> Prepared<'a> {
        Prepared {
            trial: self.trial,
            events: self.events.clone(),
            models: self.models.clone(),
            grid: self.grid.clone(),
            field: self.field.clone(),
            walls: self.walls.clone(),
            radio_map,
        }
    }

    /// The path-loss models fitted from the trial's calibration survey.
    pub fn models(&self) -> &[PathLossModel] {
        &self.models
    }

    /// Prepares `trial` for [`run_method`]; `radio_map` is the building's
    /// self-surveyed map for the `*-radiomap` methods.
    pub fn new(trial: &'a Trial, radio_map: Option<Arc<RssiMap>>) -> Result<Self> {
        let grid = Arc::new(trial.map.clone());
        Ok(Prepared {
            trial,
            events: events(&trial.scenario),
            models: fitted_models(trial)?,
            field: LikelihoodField::new(&grid, LikelihoodFieldConfig::default())?,
            grid,
            walls: Arc::new(trial.cfg.floor_plan.clone()),
            radio_map,
        })
    }
}

/// The BLE side's settings: `beaconloc locate`'s defaults with the map
/// and `seed`, and either the walls (the floor plan the map came from) or,
/// for the `*-radiomap` methods, the self-surveyed radio map instead.
fn ble_config(p: &Prepared, seed: u64, method: MethodKey, start: Start) -> Result<LocateConfig> {
    let mut c = LocateConfig::default();
    if matches!(method, MethodKey::BlePfMap | MethodKey::FusedMap) {
        let map = p.radio_map.clone().ok_or_else(|| Error::NotEnoughData("no self-surveyed radio map for this building".into()))?;
        c.pf.radio_map = Some(map);
    } else {
        c.pf.walls = Some(p.walls.clone());
    }
    c.pf.map = Some(p.grid.clone());
    c.pf.seed = seed;
    // Half the CLI's 2000: the walls make the BLE likelihood the cost of
    // this experiment, and 1000 particles track as well here.
    c.pf.core.n_particles = 1000;
    if start == Start::Known {
        // The BLE side knows the start as well as the laser side does.
        c.pf.initial_pose = Some((p.trial.cfg.route.start, 0.2, 0.1));
    }
    c.validate()?;
    Ok(c)
}

/// The laser localizer of `method` (`amcl`, `amcl-recovery`, `fused`,
/// `fused-radiomap`, and the supervisor's `amcl`) on `p` from `start`, calibrating its odometry with
/// `cal` (`None`: off, as every method of this experiment).
pub(crate) fn fused_localizer(
    p: &Prepared,
    method: MethodKey,
    start: Start,
    seed: u64,
    cal: Option<OdometryCalibration>,
) -> Result<FusedLocalizer<LikelihoodField, BookOdometry>> {
    let (mode, rec) = match method {
        MethodKey::Amcl | MethodKey::Supervised => (FusionMode::LaserOnly, false),
        MethodKey::AmclRecovery => (FusionMode::LaserOnly, true),
        _ => (FusionMode::Fused, true),
    };
    let ble = ble_config(p, seed, method, start)?;
    let cfg = FusedConfig { odometry_calibration: cal, ..fused_config(p.trial, mode, rec, start, seed) };
    let s = &p.trial.scenario;
    Ok(FusedLocalizer::new(p.grid.clone(), p.field.clone(), motion()?, &s.beacons, &p.models, &ble, cfg)?)
}

/// The path-loss models fitted from the trial's calibration survey.
fn fitted_models(trial: &Trial) -> Result<Vec<PathLossModel>> {
    let default = PathLossModel::DEFAULT;
    Ok(resolve_models(&trial.scenario, default, Calibrate::PerBeacon).into_iter().map(|r| r.0).collect())
}

/// nav2_amcl's `diff` motion model with its default alphas (0.2 each).
fn motion() -> Result<BookOdometry> {
    Ok(BookOdometry::new(beaconloc::pf::motion::BOOK_ALPHA)?)
}

fn fused_config(trial: &Trial, mode: FusionMode, recovery_on: bool, start: Start, seed: u64) -> FusedConfig {
    let amcl = if recovery_on { AmclConfig { alpha_slow: 0.001, alpha_fast: 0.1, ..AmclConfig::default() } } else { AmclConfig::default() };
    let initial_pose = match start {
        Start::Known => Some((trial.cfg.route.start, 0.2, 0.1)),
        Start::Unknown => None,
    };
    FusedConfig { mode, amcl, initial_pose, seed, ..FusedConfig::default() }
}

/// Runs `method` on the prepared trial from `start`, with `seed` for its
/// random numbers. The supervisor watches the BLE particle filter's fixes:
/// pass that method's run as `ble_run` to reuse it (it is independent of
/// the laser), or `None` to compute it.
pub fn run_method(p: &Prepared, method: MethodKey, start: Start, seed: u64, ble_run: Option<&Run>) -> Result<Run> {
    let trial = p.trial;
    let s = &trial.scenario;
    let models = &p.models;
    let mut poses = Vec::new();
    let mut reinits = Vec::new();
    match method {
        MethodKey::BlePf | MethodKey::BlePfMap => {
            let ble = ble_config(p, seed, method, start)?;
            let mut loc = OnlineLocator::new(&s.beacons, models, &[], Method::ParticleFilter, &ble, true)?;
            for &e in &p.events {
                match e {
                    Ev::Rssi(r) => loc.push_rssi(r, &mut poses),
                    Ev::Odom(o) => loc.push_odom(o, &mut poses),
                    Ev::Scan(_) => {}
                }
            }
        }
        MethodKey::Amcl | MethodKey::AmclRecovery | MethodKey::Fused | MethodKey::FusedMap => {
            let mut loc = fused_localizer(p, method, start, seed, None)?;
            for &e in &p.events {
                match e {
                    Ev::Rssi(r) => loc.push_rssi(r),
                    Ev::Odom(o) => loc.push_odom(o),
                    Ev::Scan(sc) => {
                        if let Some(p) = loc.push_scan(sc) {
                            if let Some(o) = loc.last_outcome() {
                                if o.reinit || o.injected as f64 >= BIG_INJECTION * o.n_particles as f64 {
                                    push_event(&mut reinits, o.t_s);
                                }
                            }
                            poses.push(p);
                        }
                    }
                }
            }
        }
        MethodKey::Supervised => {
            let own;
            let ble_run = match ble_run {
                Some(r) => r,
                None => {
                    own = run_method(p, MethodKey::BlePf, start, seed, None)?;
                    &own
                }
            };
            let mut loc = fused_localizer(p, method, start, seed, None)?;
            let mut sup = Supervisor::new(SupervisorConfig::default())?;
            let mut fixes = ble_run.poses.iter().peekable();
            for &e in &p.events {
                let t = match &e {
                    Ev::Rssi(r) => r.t_s,
                    Ev::Odom(o) => o.t_s,
                    Ev::Scan(sc) => sc.t_s,
                };
                // The BLE filter published these before this sample arrived.
                while let Some(f) = fixes.next_if(|f| f.t_s < t) {
                    if let Some(r) = sup.push_ble_estimate(f) {
                        let sxy = r.cov.xx.max(r.cov.yy).sqrt();
                        loc.set_initial_pose(r.pose, sxy, r.var_theta_rad2.sqrt())?;
                        push_event(&mut reinits, r.t_s);
                    }
                }
                match e {
                    Ev::Rssi(_) => {}
                    Ev::Odom(o) => loc.push_odom(o),
                    Ev::Scan(sc) => {
                        if let Some(p) = loc.push_scan(sc) {
                            sup.push_amcl_estimate(&p);
                            poses.push(p);
                        }
                    }
                }
            }
        }
    }
    let errors = errors_against(&trial.route, &poses);
    Ok(Run { method, poses, errors, reinits })
}

/// One kidnap trial scored for every method.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialResult {
    /// The building: `kidnap-twins` or `room-row`.
    pub building: &'static str,
    /// The simulation seed.
    pub seed: u64,
    /// Where the robot was taken.
    pub destination: Destination,
    /// When, s.
    pub t_kidnap_s: f64,
    /// Each method's run and its recovery, in [`MethodKey::ALL`] order.
    pub runs: Vec<(Run, Recovery)>,
}

/// Global localization on one drive, every method from an unknown start.
#[derive(Debug, Clone, PartialEq)]
pub struct GlobalResult {
    /// The simulation seed.
    pub seed: u64,
    /// Each method's run and its convergence (the "event" is the start).
    pub runs: Vec<(Run, Recovery)>,
}

/// False re-initializations of one method over the normal drives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FalseReinits {
    /// The method.
    pub method: MethodKey,
    /// Re-initializations counted.
    pub count: usize,
    /// Hours driven.
    pub hours: f64,
    /// Mean error over the drives, m.
    pub mean_error_m: f64,
}

/// The experiment's numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Kidnapped {
    /// The first seed.
    pub seed: u64,
    /// Kidnap trials, both destinations.
    pub trials: Vec<TrialResult>,
    /// Global-localization runs.
    pub global: Vec<GlobalResult>,
    /// Re-initializations on normal drives, per method.
    pub false_reinits: Vec<FalseReinits>,
}

/// How many seeds of each part the experiment runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sizes {
    /// Kidnap trials per destination.
    pub kidnap_seeds: u64,
    /// Global-localization drives.
    pub global_seeds: u64,
    /// Normal drives.
    pub drive_seeds: u64,
    /// Room-row trials (four look-alike rooms) per destination.
    pub row_seeds: u64,
    /// Length of each normal drive, s.
    pub drive_s: u64,
}

impl Sizes {
    /// What `beaconloc experiment kidnapped` runs: 20 kidnap trials per
    /// destination, 10 global localizations, 6 normal drives of at least 6
    /// minutes (two round trips through both rooms, about 10 minutes each:
    /// an hour in all).
    pub const FULL: Sizes = Sizes { kidnap_seeds: 20, global_seeds: 10, drive_seeds: 6, drive_s: 360, row_seeds: 5 };
    /// `--quick`: one trial of each kind, one drive of one round trip (about
    /// 5 minutes).
    pub const QUICK: Sizes = Sizes { kidnap_seeds: 1, global_seeds: 1, drive_seeds: 1, drive_s: 120, row_seeds: 0 };
}

/// The methods' seed for trial `seed` (apart from the simulation's).
fn method_seed(seed: u64) -> u64 {
    seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ 0x5eed
}

/// Every method on `trial` from `start` (the BLE filter's run shared with
/// the supervisor).
fn run_all(trial: &Trial, start: Start, seed: u64, radio_map: Option<Arc<RssiMap>>) -> Result<Vec<Run>> {
    let p = Prepared::new(trial, radio_map)?;
    let ble = run_method(&p, MethodKey::BlePf, start, seed, None)?;
    MethodKey::ALL
        .iter()
        .map(|&m| if m == MethodKey::BlePf { Ok(ble.clone()) } else { run_method(&p, m, start, seed, Some(&ble)) })
        .collect()
}

/// One unit of work of [`compute`].
#[derive(Debug, Clone, Copy)]
enum Job {
    Kidnap(u64, Destination),
    Row(u64, Destination),
    Global(u64),
    Drive(u64, u64),
}

enum JobResult {
    Kidnap(TrialResult),
    Global(GlobalResult),
    Drive(Vec<Run>, f64),
}

/// The self-surveyed radio maps, per building.
#[derive(Clone)]
pub struct LearnedMaps {
    /// kidnap-twins'.
    pub twins: Arc<RssiMap>,
    /// room-row's (`None` when no room-row trial runs).
    pub row: Option<Arc<RssiMap>>,
}

/// The simulation seed of the drive each building's radio map is learned
/// from (never a trial's).
pub const SURVEY_SEED: u64 = 77_777;
/// Largest position std of a laser pose the self-survey learns from, m.
pub const SURVEY_MAX_STD_M: f64 = 0.15;

/// A building's radio map learned as a robot would: laser AMCL (nav2
/// defaults, known start) over one normal drive, its poses with a position
/// std of at most [`SURVEY_MAX_STD_M`] labelling each 1-s window of the
/// drive's RSSI, fitted over the drive's calibrated path-loss models. No
/// truth is used.
pub fn learn_map(drive: &Trial) -> Result<(Arc<RssiMap>, usize)> {
    let p = Prepared::new(drive, None)?;
    let run = run_method(&p, MethodKey::Amcl, Start::Known, SURVEY_SEED, None)?;
    let trusted: Vec<TrustedPose> = run
        .poses
        .iter()
        .filter(|e| e.covariance.is_some_and(|c| c.xx.max(c.yy).sqrt() <= SURVEY_MAX_STD_M))
        .map(|e| TrustedPose { t_s: e.t_s, at: beaconloc::Point2::new(e.x_m, e.y_m) })
        .collect();
    let s = &drive.scenario;
    let points = survey::from_recording(&s.rssi, &trusted, s.beacons.len(), 1.0, 0.75);
    let map = RssiMap::fit(&s.beacons, &p.models, &points, &MapConfig::default())?;
    Ok((Arc::new(map), points.len()))
}

fn run_job(job: Job, maps: &LearnedMaps) -> Result<JobResult> {
    Ok(match job {
        Job::Kidnap(ts, dest) | Job::Row(ts, dest) => {
            let (building, trial) = match job {
                Job::Row(..) => ("room-row", row_trial(ts, dest)?),
                _ => ("kidnap-twins", kidnap_trial(ts, dest)?),
            };
            let kid = trial.kidnap.ok_or_else(|| Error::NotEnoughData("the trial has no kidnapping".into()))?;
            let map = if building == "room-row" { maps.row.clone() } else { Some(maps.twins.clone()) };
            let runs = run_all(&trial, Start::Known, method_seed(ts), map)?
                .into_iter()
                .map(|run| {
                    let rec = recovery(&run.errors, kid.t_s, RECOVERED_M, MIN_HOLD_S);
                    (run, rec)
                })
                .collect();
            JobResult::Kidnap(TrialResult { building, seed: ts, destination: dest, t_kidnap_s: kid.t_s, runs })
        }
        Job::Global(ts) => {
            let trial = normal_drive(ts, 180.0)?;
            let runs = run_all(&trial, Start::Unknown, method_seed(ts), Some(maps.twins.clone()))?
                .into_iter()
                .map(|run| {
                    let rec = recovery(&run.errors, 0.0, RECOVERED_M, MIN_HOLD_S);
                    (run, rec)
                })
                .collect();
            JobResult::Global(GlobalResult { seed: ts, runs })
        }
        Job::Drive(ts, len_s) => {
            let trial = normal_drive(ts, len_s as f64)?;
            JobResult::Drive(run_all(&trial, Start::Known, method_seed(ts), Some(maps.twins.clone()))?, trial.route.duration_s() / 3600.0)
        }
    })
}

/// Runs the experiment from `seed` with `sizes`, on as many threads as the
/// machine has (the result does not depend on it).
pub fn compute(seed: u64, sizes: Sizes) -> Result<Kidnapped> {
    // The long drives first, so the threads finish together.
    let mut jobs: Vec<Job> = (0..sizes.drive_seeds).map(|k| Job::Drive(seed.wrapping_add(2000 + k), sizes.drive_s)).collect();
    for dest in [Destination::SameSpot, Destination::Elsewhere] {
        jobs.extend((0..sizes.row_seeds).map(|k| Job::Row(seed.wrapping_add(3000 + k), dest)));
    }
    jobs.extend((0..sizes.global_seeds).map(|k| Job::Global(seed.wrapping_add(1000 + k))));
    for dest in [Destination::SameSpot, Destination::Elsewhere] {
        jobs.extend((0..sizes.kidnap_seeds).map(|k| Job::Kidnap(seed.wrapping_add(k), dest)));
    }
    let twins = learn_map(&normal_drive(SURVEY_SEED, 360.0)?)?.0;
    let row = if sizes.row_seeds > 0 { Some(learn_map(&row_drive(SURVEY_SEED)?)?.0) } else { None };
    let maps = LearnedMaps { twins, row };
    let mut trials = Vec::new();
    let mut global = Vec::new();
    let mut false_reinits: Vec<FalseReinits> =
        MethodKey::ALL.iter().map(|&method| FalseReinits { method, count: 0, hours: 0.0, mean_error_m: 0.0 }).collect();
    let mut err_sums = vec![(0.0, 0usize); MethodKey::ALL.len()];
    for r in crate::par_map(&jobs, |&job| run_job(job, &maps))? {
        match r {
            JobResult::Kidnap(t) => trials.push(t),
            JobResult::Global(g) => global.push(g),
            JobResult::Drive(runs, hours) => {
                for (i, run) in runs.iter().enumerate() {
                    false_reinits[i].count += run.reinits.len();
                    false_reinits[i].hours += hours;
                    err_sums[i].0 += run.errors.iter().map(|e| e.1).sum::<f64>();
                    err_sums[i].1 += run.errors.len();
                }
            }
        }
    }
    for (f, (s, n)) in false_reinits.iter_mut().zip(err_sums) {
        f.mean_error_m = if n > 0 { s / n as f64 } else { f64::NAN };
    }
    Ok(Kidnapped { seed, trials, global, false_reinits })
}

/// Per method and destination (`None`: both): trials, successes, median
/// time to recover (failures as infinitely slow), mean error after.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// The method.
    pub method: MethodKey,
    /// Trials.
    pub n: usize,
    /// Trials that recovered.
    pub recovered: usize,
    /// Median time to recover over all trials, s (`None`: half or more failed).
    pub median_s: Option<f64>,
    /// Median over the successful trials only, s.
    pub median_success_s: Option<f64>,
    /// Mean error after recovery over the successful trials, m.
    pub error_after_m: Option<f64>,
}

impl Summary {
    /// Success rate in [0, 1].
    pub fn rate(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.recovered as f64 / self.n as f64
        }
    }
}

fn summarize<'a>(method: MethodKey, recs: impl Iterator<Item = &'a Recovery>) -> Summary {
    let recs: Vec<&Recovery> = recs.collect();
    let times: Vec<Option<f64>> = recs.iter().map(|r| r.time_to_recover_s).collect();
    let ok: Vec<Option<f64>> = times.iter().copied().filter(|t| t.is_some()).collect();
    let after: Vec<f64> = recs.iter().filter_map(|r| r.error_after_m).collect();
    Summary {
        method,
        n: recs.len(),
        recovered: ok.len(),
        median_s: median_with_failures(&times),
        median_success_s: median_with_failures(&ok),
        error_after_m: (!after.is_empty()).then(|| after.iter().sum::<f64>() / after.len() as f64),
    }
}

impl Kidnapped {
    /// Name on the command line.
    pub const NAME: &'static str = "kidnapped";
    /// Title.
    pub const TITLE: &'static str = "5.6 The kidnapped robot: laser AMCL, BLE, fused, and a supervisor";

    /// The kidnap summary of `method` over the twin-room trials with `dest`
    /// (`None`: all).
    pub fn summary(&self, method: MethodKey, dest: Option<Destination>) -> Summary {
        self.summary_in("kidnap-twins", method, dest)
    }

    /// [`Kidnapped::summary`] over the trials in `building`.
    pub fn summary_in(&self, building: &str, method: MethodKey, dest: Option<Destination>) -> Summary {
        let i = MethodKey::ALL.iter().position(|&m| m == method).unwrap_or(0);
        summarize(
            method,
            self.trials.iter().filter(|t| t.building == building && dest.is_none_or(|d| t.destination == d)).map(|t| &t.runs[i].1),
        )
    }

    /// Median times to recover of `a` and `b` over the trials both
    /// recovered from, and how many those are.
    pub fn paired(&self, a: MethodKey, b: MethodKey) -> (usize, Option<f64>, Option<f64>) {
        let ia = MethodKey::ALL.iter().position(|&m| m == a).unwrap_or(0);
        let ib = MethodKey::ALL.iter().position(|&m| m == b).unwrap_or(0);
        let both: Vec<(f64, f64)> = self
            .trials
            .iter()
            .filter(|t| t.building == "kidnap-twins")
            .filter_map(|t| Some((t.runs[ia].1.time_to_recover_s?, t.runs[ib].1.time_to_recover_s?)))
            .collect();
        let ta: Vec<Option<f64>> = both.iter().map(|p| Some(p.0)).collect();
        let tb: Vec<Option<f64>> = both.iter().map(|p| Some(p.1)).collect();
        (both.len(), median_with_failures(&ta), median_with_failures(&tb))
    }

    /// The global-localization summary of `method`.
    pub fn global_summary(&self, method: MethodKey) -> Summary {
        let i = MethodKey::ALL.iter().position(|&m| m == method).unwrap_or(0);
        summarize(method, self.global.iter().map(|g| &g.runs[i].1))
    }

    /// False re-initializations per hour of `method`.
    pub fn false_per_hour(&self, method: MethodKey) -> f64 {
        self.false_reinits.iter().find(|f| f.method == method).map(|f| if f.hours > 0.0 { f.count as f64 / f.hours } else { 0.0 }).unwrap_or(0.0)
    }
}

fn opt(v: Option<f64>, d: usize) -> String {
    v.map(|x| fixed(x, d)).unwrap_or_else(|| "-".into())
}

fn error_chart(title: String, runs: &[(Run, Recovery)], t_event: Option<f64>, t_end: f64) -> Chart {
    let y_max = 8.0;
    let mut series = Vec::new();
    for (run, _) in runs {
        let pts: Vec<(f64, f64)> = run.errors.iter().map(|&(t, e)| (t, e.min(y_max))).collect();
        series.push(Series::new(run.method.key(), run.method.color(), Style::Line(2), pts));
    }
    series.push(Series::new("0.5 m", colors::BLACK, Style::Dashed(1), vec![(0.0, RECOVERED_M), (t_end, RECOVERED_M)]));
    if let Some(t) = t_event {
        series.push(Series::new("kidnapping", colors::RED, Style::Dashed(3), vec![(t, 0.0), (t, y_max)]));
    }
    Chart {
        title,
        x_label: "time [s]".into(),
        y_label: format!("position error [m] (clipped at {y_max})"),
        x_range: (0.0, t_end),
        y_range: (0.0, y_max),
        series,
        legend: Legend::UpperLeft,
    }
}

/// Writes the report folder: per-trial CSV, error-over-time plots, the
/// recovery-time CDF, and `report.md`.
pub fn write(r: &Kidnapped, dir: &Path) -> Result<Outcome> {
    report::create_dir(dir)?;
    let mut files = write_csvs(r, dir)?;
    files.extend(write_error_plot(r, dir)?);
    files.extend(write_cdf_plot(r, dir)?);
    let md_path = dir.join("report.md");
    report::write_file(&md_path, report_md(r).as_bytes())?;
    files.push(md_path);
    Ok(Outcome { name: Kidnapped::NAME, title: Kidnapped::TITLE, headline: headline(r), files })
}

/// The twin-room trials of the first seed (one per destination), the ones
/// plotted and dumped in full.
fn first_seed_twins(r: &Kidnapped) -> impl Iterator<Item = &TrialResult> {
    r.trials.iter().filter(|t| t.seed == r.seed && t.building == "kidnap-twins")
}

/// `trials.csv`, `global.csv` and `errors_first_seed.csv`, in that order.
fn write_csvs(r: &Kidnapped, dir: &Path) -> Result<Vec<PathBuf>> {
    Ok(vec![
        trials_csv(r).write(&dir.join("trials.csv"))?,
        global_csv(r).write(&dir.join("global.csv"))?,
        errors_csv(r).write(&dir.join("errors_first_seed.csv"))?,
    ])
}

/// Per kidnap trial and method: whether and how fast it recovered.
fn trials_csv(r: &Kidnapped) -> Csv {
    let mut t = Csv::new(&["building", "seed", "destination", "t_kidnap", "method", "recovered", "time_to_recover_s", "error_after_m", "reinits", "estimates"]);
    for tr in &r.trials {
        for (run, rec) in &tr.runs {
            t.row(vec![
                tr.building.into(),
                tr.seed.to_string(),
                tr.destination.name().into(),
                num(tr.t_kidnap_s),
                run.method.key().into(),
                rec.recovered_at_s.is_some().to_string(),
                rec.time_to_recover_s.map(num).unwrap_or_default(),
                rec.error_after_m.map(num).unwrap_or_default(),
                run.reinits.len().to_string(),
                run.poses.len().to_string(),
            ]);
        }
    }
    t
}

/// Per global-localization drive and method: whether and how fast it converged.
fn global_csv(r: &Kidnapped) -> Csv {
    let mut g = Csv::new(&["seed", "method", "converged", "time_to_converge_s", "error_after_m"]);
    for gr in &r.global {
        for (run, rec) in &gr.runs {
            g.row(vec![
                gr.seed.to_string(),
                run.method.key().into(),
                rec.recovered_at_s.is_some().to_string(),
                rec.time_to_recover_s.map(num).unwrap_or_default(),
                rec.error_after_m.map(num).unwrap_or_default(),
            ]);
        }
    }
    g
}

/// Every error over time of the first seed's twin-room trials.
fn errors_csv(r: &Kidnapped) -> Csv {
    let mut e = Csv::new(&["seed", "destination", "method", "t", "error_m"]);
    for tr in first_seed_twins(r) {
        for (run, _) in &tr.runs {
            for &(time, err) in &run.errors {
                e.row(vec![tr.seed.to_string(), tr.destination.name().into(), run.method.key().into(), num(time), num(err)]);
            }
        }
    }
    e
}

/// The time of the last error of any of `runs`.
fn last_error_t(runs: &[(Run, Recovery)]) -> f64 {
    runs.iter().flat_map(|(run, _)| run.errors.last().map(|e| e.0)).fold(0.0, f64::max)
}

/// The error over time of the first seed's kidnappings and of the first
/// global localization, one panel each (`error_over_time`).
fn write_error_plot(r: &Kidnapped, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut panels = Vec::new();
    for tr in first_seed_twins(r) {
        panels.push(error_chart(
            format!("Kidnapped to the {} in room 2 (seed {})", tr.destination.name(), tr.seed),
            &tr.runs,
            Some(tr.t_kidnap_s),
            last_error_t(&tr.runs),
        ));
    }
    if let Some(gr) = r.global.first() {
        panels.push(error_chart(format!("Global localization, unknown start (seed {})", gr.seed), &gr.runs, None, last_error_t(&gr.runs)));
    }
    plot::save(&Figure { width: 1400, height: 500 * panels.len() as u32, cols: 1, panels }, dir, "error_over_time")
}

/// The step curve of the fraction of twin-room trials that the method at
/// `i` of [`MethodKey::ALL`] recovered from within t.
fn recovery_steps(r: &Kidnapped, i: usize) -> Vec<(f64, f64)> {
    let twins = r.trials.iter().filter(|t| t.building == "kidnap-twins");
    let mut times: Vec<f64> = twins.clone().filter_map(|t| t.runs[i].1.time_to_recover_s).collect();
    times.sort_by(f64::total_cmp);
    let n = twins.count().max(1) as f64;
    let mut pts = vec![(0.0, 0.0)];
    for (k, &tt) in times.iter().enumerate() {
        pts.push((tt, k as f64 / n));
        pts.push((tt, (k + 1) as f64 / n));
    }
    pts
}

/// The recovery-time CDF per method, each curve carried on to the right
/// edge (the longest time to recover, at least 10 s) at its final fraction
/// (`recovery_cdf`).
fn write_cdf_plot(r: &Kidnapped, dir: &Path) -> Result<Vec<PathBuf>> {
    let steps: Vec<Vec<(f64, f64)>> = (0..MethodKey::ALL.len()).map(|i| recovery_steps(r, i)).collect();
    let max_t = steps.iter().flatten().map(|p| p.0).fold(10.0, f64::max);
    let series: Vec<Series> = MethodKey::ALL
        .into_iter()
        .zip(steps)
        .map(|(m, mut pts)| {
            let last = pts.last().map(|p| p.1).unwrap_or(0.0);
            pts.push((max_t * 1.05, last));
            Series::new(m.key(), m.color(), Style::Line(3), pts)
        })
        .collect();
    let cdf = Chart {
        title: "Recovered within t after the kidnapping (all trials; the rest never recovered)".into(),
        x_label: "time after the kidnapping [s]".into(),
        y_label: "fraction of trials".into(),
        x_range: (0.0, max_t * 1.05),
        y_range: (0.0, 1.02),
        series,
        legend: Legend::LowerRight,
    };
    plot::save(&Figure::single(cdf, 1200, 700), dir, "recovery_cdf")
}

/// `report.md`: the setup, the recovery tables, global localization, the
/// false re-initializations and the figures.
fn report_md(r: &Kidnapped) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# {}\n", Kidnapped::TITLE);
    let _ = writeln!(
        md,
        "Made by `beaconloc experiment kidnapped --seed {}`. The `kidnap-twins` building: two identical furnished 6 x 5 m rooms off a corridor, three beacons per room, the thesis robot's URG-04LX laser (240 degrees, 4 m) at 5 Hz. The robot tours room 1 and is carried into room 2 (no odometry of it), to the same spot and heading or to a random free pose, then tours room 2. Recovered: the error fell below {RECOVERED_M} m and stayed there to the end (at least {MIN_HOLD_S} s). Medians count failures as infinitely slow (`-`: half or more failed).\n",
        r.seed
    );
    md_kidnap_tables(&mut md, r);
    md_fused_vs_augmented(&mut md, r);
    md_room_row(&mut md, r);
    md_global(&mut md, r);
    md_false_reinits(&mut md, r);
    let _ = writeln!(md, "{}", report::md_figure("error_over_time", "Error over time for the first seed; the kidnapping is the red dashed line."));
    let _ = writeln!(md, "{}", report::md_figure("recovery_cdf", "Fraction of trials recovered within a time after the kidnapping."));
    md
}

/// The columns of a recovery table, one row per [`summary_row`].
const SUMMARY_HEADER: [&str; 6] = ["method", "trials", "recovered", "median time to recover [s]", "median over successes [s]", "error after [m]"];

/// A [`Summary`] as a table row.
fn summary_row(s: Summary) -> Vec<String> {
    vec![
        s.method.name().to_string(),
        s.n.to_string(),
        format!("{} ({:.0} %)", s.recovered, 100.0 * s.rate()),
        opt(s.median_s, 1),
        opt(s.median_success_s, 1),
        opt(s.error_after_m, 3),
    ]
}

/// The twin-room recovery tables: all trials, then per destination.
fn md_kidnap_tables(md: &mut String, r: &Kidnapped) {
    for (title, dest) in [("All kidnap trials", None), ("Same spot and heading", Some(Destination::SameSpot)), ("Elsewhere in room 2", Some(Destination::Elsewhere))] {
        let _ = writeln!(md, "## {title}\n");
        let rows: Vec<Vec<String>> = MethodKey::ALL.iter().map(|&m| summary_row(r.summary(m, dest))).collect();
        let _ = writeln!(md, "{}", md_table(&SUMMARY_HEADER, &rows));
    }
}

/// How many times faster the fused filter recovers than laser-only
/// augmented MCL, by median over all twin-room trials.
fn speedup(r: &Kidnapped) -> String {
    let fused = r.summary(MethodKey::Fused, None);
    let aug = r.summary(MethodKey::AmclRecovery, None);
    match (fused.median_s, aug.median_s) {
        (Some(f), Some(a)) if f > 0.0 => format!("{:.1}x", a / f),
        (Some(_), None) => "unbounded (laser-only augmented MCL recovered in fewer than half the trials)".into(),
        _ => "-".into(),
    }
}

/// The fused filter against augmented MCL: the speed-up over all trials and
/// the medians over the trials both recovered from.
fn md_fused_vs_augmented(md: &mut String, r: &Kidnapped) {
    let _ = writeln!(md, "Fused vs laser-only augmented MCL, median time to recover over all trials: {}.", speedup(r));
    let (n_both, pf, pa) = r.paired(MethodKey::Fused, MethodKey::AmclRecovery);
    let _ = writeln!(
        md,
        "Over the {n_both} trials both recovered from (augmented MCL's lucky ones: its uniform injection landed in the right room): fused {} s, augmented MCL {} s.\n",
        opt(pf, 1),
        opt(pa, 1)
    );
}

/// The `room-row` recovery table, if those trials were run.
fn md_room_row(md: &mut String, r: &Kidnapped) {
    if !r.trials.iter().any(|t| t.building == "room-row") {
        return;
    }
    let _ = writeln!(
        md,
        "## Four look-alike rooms (`room-row`)\n\nThe robot tours rooms 1 and 2 and is carried from room 2 to room 4 (t = 240 s), to the same spot or a random free pose there.\n"
    );
    let rows: Vec<Vec<String>> = MethodKey::ALL.iter().map(|&m| summary_row(r.summary_in("room-row", m, None))).collect();
    let _ = writeln!(md, "{}", md_table(&SUMMARY_HEADER, &rows));
}

/// The global-localization table.
fn md_global(md: &mut String, r: &Kidnapped) {
    let _ = writeln!(md, "## Global localization from an unknown start\n");
    let rows: Vec<Vec<String>> = MethodKey::ALL.iter().map(|&m| summary_row(r.global_summary(m))).collect();
    let _ = writeln!(md, "{}", md_table(&["method", "drives", "converged", "median time [s]", "median over successes [s]", "error after [m]"], &rows));
}

/// The false re-initializations on the normal drives.
fn md_false_reinits(md: &mut String, r: &Kidnapped) {
    let _ = writeln!(md, "## Re-initializations during normal driving (no kidnapping: every one is false)\n");
    let rows: Vec<Vec<String>> = r
        .false_reinits
        .iter()
        .map(|f| vec![f.method.name().to_string(), f.count.to_string(), fixed(f.hours, 2), fixed(r.false_per_hour(f.method), 2), fixed(f.mean_error_m, 3)])
        .collect();
    let _ = writeln!(md, "{}", md_table(&["method", "re-initializations", "hours driven", "per hour", "mean error [m]"], &rows));
}

/// The summary lines: the fused filter's recoveries, its speed against
/// augmented MCL, and its false re-initializations.
fn headline(r: &Kidnapped) -> Vec<(String, String)> {
    let fused = r.summary(MethodKey::Fused, None);
    let aug = r.summary(MethodKey::AmclRecovery, None);
    vec![
        ("fused recovered".to_string(), format!("{} of {} trials", fused.recovered, fused.n)),
        ("median time to recover, fused / laser augmented MCL".to_string(), format!("{} s / {} s ({})", opt(fused.median_s, 1), opt(aug.median_s, 1), speedup(r))),
        ("false re-initializations per hour, fused".to_string(), fixed(r.false_per_hour(MethodKey::Fused), 2)),
    ]
}

/// The experiment in the registry.
pub struct KidnappedExperiment;

impl Experiment for KidnappedExperiment {
    fn name(&self) -> &'static str {
        Kidnapped::NAME
    }
    fn title(&self) -> &'static str {
        Kidnapped::TITLE
    }
    fn run(&self, seed: u64, out_dir: &Path) -> Result<Outcome> {
        self.run_scaled(seed, out_dir, Scale::Full)
    }
    fn run_scaled(&self, seed: u64, out_dir: &Path, scale: Scale) -> Result<Outcome> {
        let sizes = match scale {
            Scale::Full => Sizes::FULL,
            Scale::Quick => Sizes::QUICK,
        };
        write(&compute(seed, sizes)?, out_dir)
    }
}


#[cfg(test)]
mod tests {
    use super::*;

    /// The point of the experiment, on one seed of each kind: after the
    /// kidnapping to the same spot the laser alone never notices, fused and
    /// supervised recover; nothing re-initializes on a normal drive with a
    /// known start (seed 1, `--quick` sizes).
    #[test]
    fn fused_and_supervised_recover_where_the_laser_alone_does_not() {
        let r = compute(1, Sizes { row_seeds: 1, ..Sizes::QUICK }).unwrap();
        assert_eq!(r.trials.len(), 4);
        let same = r.trials.iter().find(|t| t.destination == Destination::SameSpot && t.building == "kidnap-twins").unwrap();
        let rec = |t: &TrialResult, m: MethodKey| t.runs[MethodKey::ALL.iter().position(|&k| k == m).unwrap()].1;
        assert_eq!(rec(same, MethodKey::Amcl).recovered_at_s, None);
        assert_eq!(rec(same, MethodKey::AmclRecovery).recovered_at_s, None, "a laser sees nothing change");
        for t in &r.trials {
            for m in [MethodKey::FusedMap, MethodKey::BlePfMap, MethodKey::Fused, MethodKey::Supervised] {
                let s = rec(t, m);
                eprintln!("{} {:?} {}: {s:?}", t.building, t.destination, m.key());
                // On the self-surveyed radio map within 30 s; on path loss
                // and walls, which cannot know the building's shadowing,
                // within 90 s.
                let limit = if matches!(m, MethodKey::FusedMap | MethodKey::BlePfMap) { 30.0 } else { 90.0 };
                assert!(s.time_to_recover_s.is_some_and(|x| x < limit), "{} {:?} {}: {s:?}", t.building, t.destination, m.key());
                let accuracy = if m == MethodKey::BlePfMap { 0.3 } else { 0.1 };
                assert!(s.error_after_m.unwrap() < accuracy);
            }
        }
        for f in &r.false_reinits {
            assert_eq!(f.count, 0, "{}", f.method.key());
            assert!(f.hours > 0.05, "one round trip: about 5 minutes");
        }
        // Laser localization is centimetres when right; BLE alone is not.
        let err = |m: MethodKey| r.false_reinits.iter().find(|f| f.method == m).unwrap().mean_error_m;
        assert!(err(MethodKey::Fused) < 0.1 && err(MethodKey::BlePf) > 0.2);
    }

    #[test]
    fn recovery_events_are_merged() {
        let mut v = Vec::new();
        for t in [1.0, 2.0, 6.5, 20.0] {
            push_event(&mut v, t);
        }
        assert_eq!(v, [1.0, 6.5, 20.0]);
    }
}
