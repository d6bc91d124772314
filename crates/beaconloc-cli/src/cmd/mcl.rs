//! `beaconloc mcl`: laser Monte Carlo localization (nav2_amcl's filter,
//! [`beaconloc::amcl`]) over a scenario folder's `scans.csv`, `odom.csv`
//! and map, optionally fused with the BLE beacons (`--ble`): the streaming
//! [`FusedLocalizer`] replayed offline, poses written as poses.csv.
//!
//! Reference: nav2_amcl (`amcl_node.cpp` parameters and defaults);
//! Probabilistic Robotics chapters 6 and 8.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::Args;

use beaconloc::amcl::{
    AmclConfig, BeamModel, BeamModelConfig, FusedConfig, FusedLocalizer, FusionMode, LaserModel, LaserModelKind,
    LikelihoodField, LikelihoodFieldConfig,
};
use beaconloc::world::grid::OccupancyGrid;
use beaconloc::world::laser::LaserScan;
use beaconloc::pipeline::{Calibrate, LocateConfig, LocateObserver};
use beaconloc::pf::motion::BOOK_ALPHA;
use beaconloc::pf::{BookOdometry, OdometryCalibration};
use beaconloc::{OdomSample, PathLossModel, Pose2, PoseEstimate, RssiSample, Scenario};
use beaconloc_io::format_f64;

use super::common::{self, choice, usage, Alpha};
use crate::progress::Bar;

/// nav2_amcl's `initial_cov_xx`/`yy` default (0.25 m^2) as a std, m.
const INITIAL_SIGMA_XY_M: f64 = 0.5;
/// nav2_amcl's `initial_cov_aa` default ((pi/12)^2 rad^2) as a std, rad.
const INITIAL_SIGMA_THETA_RAD: f64 = std::f64::consts::PI / 12.0;
/// augmented MCL's rates of `--recovery` (nav2_amcl's suggested
/// `recovery_alpha_slow`, `recovery_alpha_fast`).
const RECOVERY_ALPHAS: (f64, f64) = (0.001, 0.1);

/// `beaconloc mcl`.
#[derive(Debug, Args)]
pub struct MclArgs {
    /// Scenario folder with scans.csv, odom.csv and map.yaml (and, with
    /// --ble, beacons.csv and rssi.csv).
    pub scenario: PathBuf,
    /// Output poses.csv (t,x,y,theta,method,var_x,var_y,cov_xy; method
    /// `amcl`, or `amcl-ble` with --ble).
    #[arg(long, value_name = "POSES.csv")]
    pub out: PathBuf,
    #[command(flatten)]
    pub force: crate::cmd::common::ForceArg,
    /// Fuse the BLE beacons: their RSSI likelihood weighs the laser
    /// particles too, and recovery draws from a BLE particle filter's
    /// posterior (which also re-seeds half the particles when laser and BLE
    /// disagree, see --gate). Turns augmented-MCL recovery on. Add --walls
    /// when scenario.yaml has them: on kidnap-twins the BLE side needs them
    /// to tell the twin rooms apart.
    #[arg(long)]
    pub ble: bool,
    /// Occupancy grid (ROS map_server YAML) [default: SCENARIO/map.yaml].
    #[arg(long, value_name = "MAP.yaml")]
    pub map: Option<PathBuf>,
    /// Laser model (nav2_amcl `laser_model_type`).
    #[arg(long, value_parser = choice::<LaserModelKind>(), default_value_t = LaserModelKind::LikelihoodField)]
    pub laser_model: LaserModelKind,
    /// Augmented MCL (alpha_slow 0.001, alpha_fast 0.1): inject random
    /// particles over free space (with --ble: from the BLE posterior) when
    /// the laser likelihood drops. Off by default, as in nav2_amcl; on with --ble.
    #[arg(long)]
    pub recovery: bool,
    /// Global localization: start uniformly over free space (the default
    /// when the scenario has no truth.csv).
    #[arg(long, conflicts_with = "initial_pose")]
    pub global: bool,
    /// Start around this pose in the map frame: `X,Y,THETA` or
    /// `X,Y,THETA,SIGMA_XY,SIGMA_THETA` (m, rad; default sigmas nav2's 0.5 m
    /// and pi/12) [default: the first row of truth.csv, as after an
    /// /initialpose at the true start; without truth.csv: --global].
    #[arg(long, value_name = "X,Y,THETA", allow_hyphen_values = true)]
    pub initial_pose: Option<String>,
    /// Fewest particles (nav2 `min_particles`).
    #[arg(long, default_value_t = 500)]
    pub min_particles: usize,
    /// Most particles, and the count of global localization (nav2 `max_particles`).
    #[arg(long, default_value_t = 2000)]
    pub max_particles: usize,
    /// KLD-sampling error bound (nav2 `pf_err`).
    #[arg(long, default_value_t = 0.05)]
    pub pf_err: f64,
    /// KLD-sampling quantile (nav2 `pf_z`).
    #[arg(long, default_value_t = 0.99)]
    pub pf_z: f64,
    /// Slow likelihood average rate (nav2 `recovery_alpha_slow`) [default: 0, or 0.001 with --recovery / --ble].
    #[arg(long)]
    pub alpha_slow: Option<f64>,
    /// Fast likelihood average rate (nav2 `recovery_alpha_fast`) [default: 0, or 0.1 with --recovery / --ble].
    #[arg(long)]
    pub alpha_fast: Option<f64>,
    /// Update after this much translation, m (nav2 `update_min_d`).
    #[arg(long, default_value_t = 0.25)]
    pub update_min_d: f64,
    /// Update after this much rotation, rad (nav2 `update_min_a`).
    #[arg(long, default_value_t = 0.2)]
    pub update_min_a: f64,
    /// Weight of the laser hit term (nav2 `z_hit`).
    #[arg(long, default_value_t = 0.5)]
    pub z_hit: f64,
    /// Weight of the laser random term (nav2 `z_rand`).
    #[arg(long, default_value_t = 0.5)]
    pub z_rand: f64,
    /// Std of the laser hit term, m (nav2 `sigma_hit`).
    #[arg(long, default_value_t = 0.2)]
    pub sigma_hit: f64,
    /// Beams used per scan (nav2 `max_beams`).
    #[arg(long, default_value_t = 60)]
    pub max_beams: usize,
    /// Laser range cut-off, m (nav2 `laser_max_range`) [default: the largest range_max in scans.csv].
    #[arg(long)]
    pub laser_max_range: Option<f64>,
    /// Odometry noise alpha1..alpha4 of the `diff` motion model (nav2 alpha1..alpha4).
    #[arg(long, value_name = "A1,A2,A3,A4", default_value_t = Alpha(BOOK_ALPHA))]
    pub odom_alpha: Alpha,
    /// With --ble: use the walls of SCENARIO/scenario.yaml in the RSSI
    /// likelihood (as `beaconloc locate --walls`).
    #[arg(long, requires = "ble")]
    pub walls: bool,
    /// With --ble: the BLE likelihood, as `locate --radio-map`: `auto`
    /// (SCENARIO/radiomap.csv, else a map fitted on the survey when it
    /// predicts held-out readings better), `off` (path loss) or a file.
    /// Ignored with --walls.
    #[arg(long, value_name = "auto|off|FILE", default_value = "auto")]
    pub radio_map: String,
    /// With --ble: BLE particle filter particles (half of `locate`'s 2000: the
    /// BLE likelihood is the cost of fusion, and 1000 track as well).
    #[arg(long, default_value_t = 1000, requires = "ble")]
    pub ble_particles: usize,
    /// With --ble: Mahalanobis distance between the laser pose and the BLE
    /// fix above which they disagree (3.72: chi-square 2 dof, 99.9 %).
    #[arg(long, default_value_t = 3.72)]
    pub gate: f64,
    /// With --ble: seconds of continuous disagreement before re-seeding.
    #[arg(long, default_value_t = 3.0)]
    pub hold: f64,
    /// With --ble: least seconds between two re-seedings.
    #[arg(long, default_value_t = 10.0)]
    pub cooldown: f64,
    /// Seed of the filters' random numbers.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Calibrate the odometry's wheel-radius and track scales online from
    /// the filter's confident poses and predict with the corrected
    /// odometry; the scales found are printed at the end (see
    /// docs/laser-mcl-and-supervisor.md).
    #[arg(long)]
    pub calibrate_odometry: bool,
    /// Write one row per filter update: t,n_particles,injected,reinit,mahalanobis
    /// (mahalanobis empty without --ble or without a BLE fix).
    #[arg(long, value_name = "EVENTS.csv")]
    pub events: Option<PathBuf>,
}

/// The finite numbers of a comma-separated flag value.
fn numbers(flag: &str, s: &str) -> Result<Vec<f64>> {
    let v = common::numbers(flag, s)?;
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(usage(format!("--{flag} `{s}`: {x} is not finite")));
    }
    Ok(v)
}

/// `--initial-pose`: the pose and its two stds.
fn parse_initial_pose(s: &str) -> Result<(Pose2, f64, f64)> {
    let v = numbers("initial-pose", s)?;
    match *v.as_slice() {
        [x, y, th] => Ok((Pose2::new(x, y, th), INITIAL_SIGMA_XY_M, INITIAL_SIGMA_THETA_RAD)),
        [x, y, th, sxy, sth] => Ok((Pose2::new(x, y, th), sxy, sth)),
        _ => Err(usage(format!("--initial-pose `{s}`: expected X,Y,THETA or X,Y,THETA,SIGMA_XY,SIGMA_THETA"))),
    }
}

/// Where the filter starts, and why (for stderr).
fn start_pose(a: &MclArgs, s: &Scenario, parsed: Option<(Pose2, f64, f64)>) -> (Option<(Pose2, f64, f64)>, String) {
    if a.global {
        return (None, "global localization (--global)".into());
    }
    if let Some(p) = parsed {
        return (Some(p), format!("around --initial-pose ({}, {}, {})", p.0.x, p.0.y, p.0.theta));
    }
    match s.truth.first() {
        Some(t) => {
            // Without a recorded heading the start heading is unknown.
            let (theta, sth) = match t.theta_rad {
                Some(th) => (th, INITIAL_SIGMA_THETA_RAD),
                None => (0.0, std::f64::consts::PI),
            };
            let p = Pose2::new(t.x_m, t.y_m, theta);
            let why = format!(
                "around the first truth.csv row (t = {} s: {}, {}, {}; std {} m, {:.3} rad); --global or --initial-pose to change",
                t.t_s, t.x_m, t.y_m, theta, INITIAL_SIGMA_XY_M, sth
            );
            (Some((p, INITIAL_SIGMA_XY_M, sth)), why)
        }
        None => (None, "global localization (no truth.csv and no --initial-pose)".into()),
    }
}

/// The validated filter and laser-model settings from the flags (the laser
/// range filled in later from the scans).
fn fused_config(a: &MclArgs) -> Result<FusedConfig> {
    let (slow0, fast0) = if a.recovery || a.ble { RECOVERY_ALPHAS } else { (0.0, 0.0) };
    let amcl = AmclConfig {
        min_particles: a.min_particles,
        max_particles: a.max_particles,
        pf_err: a.pf_err,
        pf_z: a.pf_z,
        alpha_slow: a.alpha_slow.unwrap_or(slow0),
        alpha_fast: a.alpha_fast.unwrap_or(fast0),
        update_min_d_m: a.update_min_d,
        update_min_a_rad: a.update_min_a,
        ..AmclConfig::default()
    };
    let cfg = FusedConfig {
        mode: if a.ble { FusionMode::Fused } else { FusionMode::LaserOnly },
        amcl,
        gate_threshold: a.gate,
        gate_hold_s: a.hold,
        gate_cooldown_s: a.cooldown,
        seed: a.seed,
        odometry_calibration: a.calibrate_odometry.then(OdometryCalibration::default),
        ..FusedConfig::default()
    };
    cfg.validate().map_err(|e| usage(e.to_string()))?;
    Ok(cfg)
}

/// stderr at the end of a run: the odometry scales found (with
/// --calibrate-odometry), the filter's counts, and what was dropped.
fn report_stats<L: LaserModel, M: beaconloc::pf::MotionModel>(label: &str, loc: &FusedLocalizer<L, M>) {
    if let Some(g) = loc.odometry_gains() {
        eprintln!("{}", g.summary());
    }
    let st = loc.stats();
    eprintln!(
        "{label}: {} scans, {} updates, {} gated (moved less than --update-min-d / --update-min-a), {} skipped (bad or out of order), \
         {} injections ({} particles), {} re-initializations ({} particles), {} weight resets",
        st.scans,
        st.updates,
        st.gated_scans,
        st.skipped_scans,
        st.collapse_injections,
        st.injected_particles,
        st.reinits,
        st.reinit_particles,
        st.weight_resets
    );
    let mut notes = Vec::new();
    if st.nan_ranges > 0 {
        notes.push(format!("{} NaN ranges", st.nan_ranges));
    }
    if st.dropped_odometry > 0 {
        notes.push(format!("{} odometry samples dropped (non-finite or out of order)", st.dropped_odometry));
    }
    if let Some(b) = loc.ble_stats() {
        if b.dropped_samples > 0 {
            notes.push(format!("{} BLE samples dropped (out of order)", b.dropped_samples));
        }
    }
    if !notes.is_empty() {
        eprintln!("{label}: {}", notes.join("; "));
    }
}

fn laser_model(a: &MclArgs, grid: &Arc<OccupancyGrid>, max_range_m: f64) -> Result<Box<dyn LaserModel>> {
    Ok(match a.laser_model {
        LaserModelKind::LikelihoodField => {
            let cfg = LikelihoodFieldConfig {
                z_hit: a.z_hit,
                z_rand: a.z_rand,
                sigma_hit_m: a.sigma_hit,
                max_beams: a.max_beams,
                laser_max_range_m: max_range_m,
                ..LikelihoodFieldConfig::default()
            };
            cfg.validate().map_err(|e| usage(format!("laser model: {e}")))?;
            Box::new(LikelihoodField::new(grid, cfg)?)
        }
        LaserModelKind::Beam => {
            let cfg = BeamModelConfig {
                z_hit: a.z_hit,
                z_rand: a.z_rand,
                sigma_hit_m: a.sigma_hit,
                max_beams: a.max_beams,
                laser_max_range_m: max_range_m,
                ..BeamModelConfig::default()
            };
            cfg.validate().map_err(|e| usage(format!("laser model: {e}")))?;
            Box::new(BeamModel::new(grid.clone(), cfg)?)
        }
    })
}

fn load_map(a: &MclArgs) -> Result<OccupancyGrid> {
    let grid = match &a.map {
        Some(p) => beaconloc_io::read_map(p).with_context(|| format!("reading the map {}", p.display()))?,
        None => beaconloc_io::read_scenario_map(&a.scenario)
            .with_context(|| format!("reading the map of {}", a.scenario.display()))?
            .with_context(|| {
                format!("{}: no map (mcl needs an occupancy grid: pass --map MAP.yaml)", a.scenario.join("map.yaml").display())
            })?,
    };
    eprintln!("map: {} x {} cells of {} m, {} free", grid.width(), grid.height(), grid.resolution_m(), grid.free_cells().len());
    Ok(grid)
}

/// The BLE side: `locate`'s defaults, `--walls`, the start, `--seed`.
fn ble_config(a: &MclArgs, grid: &Arc<OccupancyGrid>, start: Option<(Pose2, f64, f64)>) -> Result<LocateConfig> {
    let mut c = LocateConfig::default();
    c.pf.map = Some(grid.clone());
    c.pf.seed = a.seed;
    c.pf.core.n_particles = a.ble_particles;
    c.pf.initial_pose = start;
    if a.walls {
        c.pf.walls = Some(Arc::new(common::walls_of(&a.scenario)?));
    }
    c.validate().map_err(|e| usage(format!("BLE settings: {e}")))?;
    Ok(c)
}

/// One time-ordered input event.
enum Ev<'a> {
    Rssi(RssiSample),
    Odom(OdomSample),
    Scan(&'a LaserScan),
}

/// Every sample of `s` in time order; at equal times RSSI, then odometry,
/// then scans (the order [`FusedLocalizer`] requires: a scan is weighed
/// with the odometry and RSSI of its instant).
fn events(s: &Scenario, ble: bool) -> Vec<(f64, Ev<'_>)> {
    let mut v: Vec<(f64, u8, Ev)> = Vec::with_capacity(s.rssi.len() + s.odom.len() + s.scans.len());
    if ble {
        v.extend(s.rssi.iter().map(|r| (r.t_s, 0, Ev::Rssi(*r))));
    }
    v.extend(s.odom.iter().map(|o| (o.t_s, 1, Ev::Odom(*o))));
    v.extend(s.scans.iter().map(|sc| (sc.t_s, 2, Ev::Scan(sc))));
    v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    v.into_iter().map(|e| (e.0, e.2)).collect()
}

/// One row of `--events`.
struct UpdateRow {
    t_s: f64,
    n_particles: usize,
    injected: usize,
    reinit: bool,
    mahalanobis: Option<f64>,
}

fn write_events(path: &Path, rows: &[UpdateRow]) -> Result<()> {
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    let io = |e| anyhow::Error::new(e).context(format!("writing {}", path.display()));
    writeln!(w, "t,n_particles,injected,reinit,mahalanobis").map_err(io)?;
    for r in rows {
        writeln!(
            w,
            "{},{},{},{},{}",
            format_f64(r.t_s),
            r.n_particles,
            r.injected,
            u8::from(r.reinit),
            r.mahalanobis.map(format_f64).unwrap_or_default()
        )
        .map_err(io)?;
    }
    w.flush().map_err(io)?;
    Ok(())
}

/// Runs `beaconloc mcl`.
pub fn run(a: MclArgs) -> Result<()> {
    // Settings first: a typo in a flag should not wait for a large folder to load.
    let cfg0 = fused_config(&a)?;
    let inputs: Vec<&Path> = [Some(a.scenario.as_path()), a.map.as_deref()].into_iter().flatten().collect();
    crate::cmd::common::check_out_file(&a.out, &inputs, a.force.force)?;
    let initial = a.initial_pose.as_deref().map(parse_initial_pose).transpose()?;
    let motion = BookOdometry::new(a.odom_alpha.0).map_err(|e| usage(format!("--odom-alpha: {e}")))?;
    if let Some(r) = a.laser_max_range {
        if !(r.is_finite() && r > 0.0) {
            return Err(usage(format!("--laser-max-range {r} must be finite and > 0")));
        }
    }

    let s = common::load(&a.scenario)?;
    let scans_path = a.scenario.join("scans.csv");
    if s.scans.is_empty() {
        if scans_path.exists() {
            bail!("{}: no laser scans (mcl needs rows with a `ranges` column)", scans_path.display());
        }
        bail!("{}: not found (mcl needs laser scans)", scans_path.display());
    }
    let grid = Arc::new(load_map(&a)?);
    let max_range_m = match a.laser_max_range {
        Some(r) => r,
        None => s.scans.iter().map(|sc| sc.spec.range_max_m).filter(|r| r.is_finite() && *r > 0.0).fold(f64::NAN, f64::max),
    };
    if !max_range_m.is_finite() {
        bail!("{}: no scan has a finite, positive range_max; pass --laser-max-range", scans_path.display());
    }
    let laser = laser_model(&a, &grid, max_range_m)?;

    let (start, why) = start_pose(&a, &s, initial);
    eprintln!("start: {why}");
    let cfg = FusedConfig { initial_pose: start, ..cfg0 };
    cfg.validate().map_err(|e| usage(format!("--initial-pose: {e}")))?;
    let (ble, models): (LocateConfig, Vec<PathLossModel>) = if a.ble {
        let mut c = ble_config(&a, &grid, start)?;
        let models = common::models_for(&s, (Calibrate::PerBeacon, PathLossModel::DEFAULT, false));
        if a.walls {
            eprintln!("measurement model: path loss through the walls (--walls)");
        } else if let Some(map) = common::radio_map_for(&a.scenario, &a.radio_map, &s, &models, &c)? {
            c.pf.radio_map = Some(map);
        }
        (c, models)
    } else {
        (LocateConfig::default(), Vec::new())
    };
    let mut loc = FusedLocalizer::new(grid.clone(), laser, motion, &s.beacons, &models, &ble, cfg)
        .context("setting up the localizer")?;
    let label = loc.name();

    let evs = events(&s, a.ble);
    let (t0, t1) = (evs.first().map_or(0.0, |e| e.0), evs.last().map_or(0.0, |e| e.0));
    let mut bar = Bar::new(label);
    let mut poses: Vec<PoseEstimate> = Vec::new();
    let mut rows: Vec<UpdateRow> = Vec::new();
    for (i, (t, e)) in evs.iter().enumerate() {
        match e {
            Ev::Rssi(r) => loc.push_rssi(*r),
            Ev::Odom(o) => loc.push_odom(*o),
            Ev::Scan(sc) => {
                if let Some(p) = loc.push_scan(sc) {
                    if let Some(o) = loc.last_outcome() {
                        rows.push(UpdateRow {
                            t_s: o.t_s,
                            n_particles: o.n_particles,
                            injected: o.injected,
                            reinit: o.reinit,
                            mahalanobis: o.mahalanobis,
                        });
                    }
                    poses.push(p);
                }
            }
        }
        if i % 256 == 0 {
            bar.progress(t - t0, t1 - t0);
        }
    }
    drop(bar);

    report_stats(label, &loc);
    if poses.is_empty() {
        bail!("{}: no pose estimated (no scan could be used)", scans_path.display());
    }
    beaconloc_io::write_poses(&a.out, &poses).with_context(|| format!("writing {}", a.out.display()))?;
    eprintln!("wrote {}: {} rows", a.out.display(), poses.len());
    if let Some(p) = &a.events {
        write_events(p, &rows)?;
        eprintln!("wrote {}: {} rows", p.display(), rows.len());
    }
    Ok(())
}
