//! `localizer: fused`: the laser + BLE localizer of thesis section 5.6
//! ([`beaconloc::amcl::FusedLocalizer`], which `beaconloc mcl --ble` runs
//! offline) inside the node, as a drop-in for nav2_amcl.
//!
//! Requires the node's validated [`FusedSettings`], its beacons and models,
//! and the BLE side's [`LocateConfig`] (walls or radio map included). Pure:
//! messages in, messages out.
//!
//! In: `/map` (`nav_msgs/OccupancyGrid`; a map that differs from the one in
//! use restarts the filter around its last estimate, as nav2 does on a new
//! map), `/tf_static` (the laser mount: the scan's frame in the base frame,
//! through any chain of static transforms; a scan whose frame has no path
//! to the base frame is a counted skip, as nav2 waits for tf), `/scan`,
//! the node's RSSI samples and odometry.
//!
//! The filter starts at the first usable scan after a map (the laser
//! model's range cut-off is the first scan's `range_max` unless
//! `laser_max_range` is set): around `initial_pose` with `set_initial_pose`,
//! else (nav2's default) global localization over free space. RSSI before
//! the start is counted and dropped; the last odometry sample is kept.
//!
//! Out, per filter update (nav2_amcl's messages):
//! - `amcl_pose`: `PoseWithCovarianceStamped` in the map frame, stamped at
//!   the scan; covariance x, y, xy of the heaviest cluster and its heading
//!   variance (entry 35), z, roll, pitch [`crate::core::UNKNOWN_VARIANCE`].
//! - `particle_cloud`: `nav2_msgs/ParticleCloud` (every particle, weights
//!   normalized), and `particlecloud`: `geometry_msgs/PoseArray`.
//! - map -> odom on `/tf` (REP-105: never map -> base_link): the estimate
//!   composed with the inverse of the odometry pose the update used,
//!   stamped at the scan plus `transform_tolerance`, as nav2 post-dates it.

use std::collections::VecDeque;
use std::sync::Arc;

use beaconloc::amcl::{BeamModel, BeamModelConfig, FusedLocalizer, LaserModel, LaserModelKind, LikelihoodField, LikelihoodFieldConfig};
use beaconloc::pf::BookOdometry;
use beaconloc::pipeline::LocateConfig;
use beaconloc::world::grid::OccupancyGrid as Grid;
use beaconloc::world::laser::LaserScan;
use beaconloc::{Beacon, OdomSample, PathLossModel, Pose2, PoseEstimate, RssiSample};
use beaconloc_bag::laser::{scan_from_msg, StaticTree};
use beaconloc_bag::msg::builtin_interfaces::Time;
use beaconloc_bag::msg::geometry_msgs::{Point, Pose, PoseArray, PoseWithCovariance, PoseWithCovarianceStamped, Quaternion, Transform, TransformStamped, Vector3};
use beaconloc_bag::msg::nav2_msgs::{Particle, ParticleCloud};
use beaconloc_bag::msg::nav_msgs::OccupancyGrid;
use beaconloc_bag::msg::sensor_msgs::LaserScan as LaserScanMsg;
use beaconloc_bag::msg::std_msgs::Header;
use beaconloc_bag::msg::tf2_msgs::TFMessage;

use crate::core::UNKNOWN_VARIANCE;
use crate::params::{FusedSettings, INITIAL_SIGMA_THETA_RAD, INITIAL_SIGMA_XY_M};

/// Odometry samples kept for map -> odom at an update's time.
const ODOM_KEPT: usize = 256;

/// What the fused localizer counted (its filter's own counts are in
/// [`FusedCore::localizer`]'s `stats`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct FusedNodeStats {
    /// Maps received.
    pub maps: usize,
    /// ... that could not be used (size, rotation; the last reason in `last_error`).
    pub bad_maps: usize,
    /// ... that replaced a different map in use (the filter restarted).
    pub map_changes: usize,
    /// Scans received.
    pub scans: usize,
    /// ... before any map (skipped).
    pub scans_without_map: usize,
    /// ... in a frame with no static transform path to the base frame (skipped).
    pub scans_without_tf: usize,
    /// ... that do not describe a sweep (no ranges, bad angles; skipped).
    pub bad_scans: usize,
    /// Filter updates (poses published).
    pub updates: usize,
    /// RSSI samples before the filter started (dropped).
    pub rssi_before_start: usize,
    /// The filter could not be built (the reason in `last_error`).
    pub failed_starts: usize,
    /// The last reason a map or a start failed.
    pub last_error: Option<String>,
}

/// The fused localizer and what its messages need.
pub struct FusedCore {
    settings: FusedSettings,
    locate: LocateConfig,
    beacons: Vec<Beacon>,
    models: Vec<PathLossModel>,
    map_frame: String,
    odom_frame: String,
    base_frame: String,
    map_msg: Option<OccupancyGrid>,
    grid: Option<Arc<Grid>>,
    loc: Option<FusedLocalizer<Box<dyn LaserModel>, BookOdometry>>,
    /// Where the next start is: `initial_pose`, an `/initialpose` that came
    /// before the filter, or the last estimate when the map changed.
    start: Option<(Pose2, f64, f64)>,
    tree: StaticTree,
    odom: VecDeque<OdomSample>,
    stats: FusedNodeStats,
}

impl FusedCore {
    /// A localizer waiting for its map and first scan. `locate` configures
    /// the BLE side (its map is set to the received one).
    pub fn new(settings: FusedSettings, locate: LocateConfig, beacons: &[Beacon], models: &[PathLossModel], frames: [&str; 3]) -> FusedCore {
        let [map_frame, odom_frame, base_frame] = frames.map(str::to_string);
        FusedCore {
            start: settings.config.initial_pose,
            settings,
            locate,
            beacons: beacons.to_vec(),
            models: models.to_vec(),
            map_frame,
            odom_frame,
            base_frame,
            map_msg: None,
            grid: None,
            loc: None,
            tree: StaticTree::default(),
            odom: VecDeque::new(),
            stats: FusedNodeStats::default(),
        }
    }

    /// The counts.
    pub fn stats(&self) -> &FusedNodeStats {
        &self.stats
    }

    /// The running filter (after the first usable scan).
    pub fn localizer(&self) -> Option<&FusedLocalizer<Box<dyn LaserModel>, BookOdometry>> {
        self.loc.as_ref()
    }

    /// Whether a usable map has arrived.
    pub fn has_map(&self) -> bool {
        self.grid.is_some()
    }

    /// A received map. The same map again (a latched re-send) changes
    /// nothing; a different one replaces it and the filter restarts at the
    /// next scan around its last estimate. Whether the map was usable.
    pub fn push_map(&mut self, m: &OccupancyGrid) -> bool {
        self.stats.maps += 1;
        if self.map_msg.as_ref().is_some_and(|cur| cur.info.width == m.info.width && cur.info.height == m.info.height && cur.info.resolution == m.info.resolution && cur.info.origin == m.info.origin && cur.data == m.data) {
            return true;
        }
        match crate::map::grid_of_msg(m) {
            Ok(g) if !g.free_cells().is_empty() => {
                if let Some(loc) = &self.loc {
                    let e = loc.estimate();
                    self.start = Some((e.pose, INITIAL_SIGMA_XY_M, INITIAL_SIGMA_THETA_RAD));
                    self.stats.map_changes += 1;
                }
                self.loc = None;
                self.grid = Some(Arc::new(g));
                let mut kept = m.clone();
                kept.header = Header::default();
                self.map_msg = Some(kept);
                true
            }
            Ok(_) => self.map_failed("the map has no free cell".into()),
            Err(why) => self.map_failed(why),
        }
    }

    /// A map read from a file by the node: `m` its message, `grid` the
    /// grid as read (exact, where the message's resolution is a float32).
    pub fn set_map_grid(&mut self, m: &OccupancyGrid, grid: Grid) {
        if self.push_map(m) {
            self.grid = Some(Arc::new(grid));
        }
    }

    fn map_failed(&mut self, why: String) -> bool {
        self.stats.bad_maps += 1;
        self.stats.last_error = Some(format!("map: {why}"));
        false
    }

    /// Static transforms (`/tf_static`): the laser's mount.
    pub fn push_tf_static(&mut self, m: &TFMessage) {
        self.tree.add(&m.transforms);
    }

    /// An RSSI sample (beacon = index into the node's beacons).
    pub fn push_rssi(&mut self, s: RssiSample) {
        match &mut self.loc {
            Some(l) => l.push_rssi(s),
            None => self.stats.rssi_before_start += 1,
        }
    }

    /// A cumulative odometry pose.
    pub fn push_odom(&mut self, s: OdomSample) {
        if self.odom.len() >= ODOM_KEPT {
            self.odom.pop_front();
        }
        self.odom.push_back(s);
        if let Some(l) = &mut self.loc {
            l.push_odom(s);
        }
    }

    /// A received scan: the filter's pose when it updated (see the module
    /// docs for skips and the start).
    pub fn push_scan(&mut self, m: &LaserScanMsg) -> Option<PoseEstimate> {
        self.stats.scans += 1;
        if self.grid.is_none() {
            self.stats.scans_without_map += 1;
            return None;
        }
        let frame = if m.header.frame_id.is_empty() { self.base_frame.as_str() } else { m.header.frame_id.as_str() };
        let Some(mount) = self.tree.pose_in(frame, &self.base_frame) else {
            self.stats.scans_without_tf += 1;
            return None;
        };
        let scan = match scan_from_msg(m, mount) {
            Ok(s) if m.header.stamp.nanosec < 1_000_000_000 => s,
            _ => {
                self.stats.bad_scans += 1;
                return None;
            }
        };
        if self.loc.is_none() && !self.start_filter(&scan) {
            return None;
        }
        let e = self.loc.as_mut()?.push_scan(&scan)?;
        self.stats.updates += 1;
        Some(e)
    }

    /// Builds the filter on the map with the scan's range cut-off.
    fn start_filter(&mut self, scan: &LaserScan) -> bool {
        let Some(grid) = self.grid.clone() else { return false };
        let s = &self.settings;
        let max_range_m = s.laser_max_range_m.unwrap_or(scan.spec.range_max_m);
        let laser: std::result::Result<Box<dyn LaserModel>, beaconloc::Error> = match s.laser_model {
            LaserModelKind::LikelihoodField => {
                let cfg = LikelihoodFieldConfig { z_hit: s.z_hit, z_rand: s.z_rand, sigma_hit_m: s.sigma_hit_m, max_beams: s.max_beams, laser_max_range_m: max_range_m, ..LikelihoodFieldConfig::default() };
                cfg.validate().and_then(|_| LikelihoodField::new(&grid, cfg)).map(|l| Box::new(l) as Box<dyn LaserModel>)
            }
            LaserModelKind::Beam => {
                let cfg = BeamModelConfig { z_hit: s.z_hit, z_rand: s.z_rand, sigma_hit_m: s.sigma_hit_m, max_beams: s.max_beams, laser_max_range_m: max_range_m, ..BeamModelConfig::default() };
                cfg.validate().and_then(|_| BeamModel::new(grid.clone(), cfg)).map(|l| Box::new(l) as Box<dyn LaserModel>)
            }
        };
        let built = laser.and_then(|laser| {
            let motion = BookOdometry::new(s.odom_alpha)?;
            let mut locate = self.locate.clone();
            locate.pf.map = Some(grid.clone());
            locate.pf.initial_pose = self.start;
            let cfg = beaconloc::amcl::FusedConfig { initial_pose: self.start, ..s.config };
            FusedLocalizer::new(grid, laser, motion, &self.beacons, &self.models, &locate, cfg)
        });
        match built {
            Ok(mut loc) => {
                if let Some(o) = self.odom.back() {
                    loc.push_odom(*o);
                }
                self.loc = Some(loc);
                true
            }
            Err(e) => {
                self.stats.failed_starts += 1;
                self.stats.last_error = Some(format!("starting the filter: {e}"));
                false
            }
        }
    }

    /// `/initialpose` (or the `set_initial_pose` service): AMCL restarts
    /// around `pose`; before the filter runs, it is where it will start.
    pub fn set_initial_pose(&mut self, pose: Pose2, sigma_xy_m: f64, sigma_theta_rad: f64) -> bool {
        match &mut self.loc {
            Some(l) => l.set_initial_pose(pose, sigma_xy_m, sigma_theta_rad).is_ok(),
            None => {
                self.start = Some((pose, sigma_xy_m, sigma_theta_rad));
                true
            }
        }
    }

    /// `transform_tolerance`, s (a live parameter).
    pub fn set_transform_tolerance(&mut self, s: f64) {
        self.settings.transform_tolerance_s = s;
    }

    /// `reinitialize_global_localization`: uniform over free space (before
    /// the filter runs: it will start so).
    pub fn reinitialize_global(&mut self) {
        match &mut self.loc {
            Some(l) => l.reinitialize_global(),
            None => self.start = None,
        }
    }

    /// `request_nomotion_update`: the next scan updates.
    pub fn request_nomotion_update(&mut self) {
        if let Some(l) = &mut self.loc {
            l.request_update();
        }
    }

    fn header(&self, t_s: f64) -> Header {
        Header { stamp: Time::from_secs_f64(t_s).unwrap_or_default(), frame_id: self.map_frame.clone() }
    }

    /// `amcl_pose` of an update (see the module docs).
    pub fn amcl_pose_msg(&self, e: &PoseEstimate) -> PoseWithCovarianceStamped {
        let mut cov = [0.0; 36];
        if let Some(c) = e.covariance {
            cov[0] = c.xx;
            cov[1] = c.xy;
            cov[6] = c.xy;
            cov[7] = c.yy;
        }
        cov[14] = UNKNOWN_VARIANCE;
        cov[21] = UNKNOWN_VARIANCE;
        cov[28] = UNKNOWN_VARIANCE;
        cov[35] = self.loc.as_ref().map_or(UNKNOWN_VARIANCE, |l| l.estimate().var_theta);
        PoseWithCovarianceStamped {
            header: self.header(e.t_s),
            pose: PoseWithCovariance {
                pose: Pose { position: Point { x: e.x_m, y: e.y_m, z: 0.0 }, orientation: Quaternion::from_yaw(e.theta_rad.unwrap_or(0.0)) },
                covariance: cov,
            },
        }
    }

    /// AMCL's particles as `nav2_msgs/ParticleCloud` and `PoseArray`.
    pub fn cloud_msgs(&self, t_s: f64) -> Option<(ParticleCloud, PoseArray)> {
        let p = self.loc.as_ref()?.particles();
        let w = p.normalized_weights();
        let poses: Vec<Pose> = (0..p.len())
            .map(|i| Pose { position: Point { x: p.x[i], y: p.y[i], z: 0.0 }, orientation: Quaternion::from_yaw(p.theta[i]) })
            .collect();
        let cloud = ParticleCloud { header: self.header(t_s), particles: poses.iter().zip(&w).map(|(pose, w)| Particle { pose: *pose, weight: *w }).collect() };
        Some((cloud, PoseArray { header: self.header(t_s), poses }))
    }

    /// map -> odom for an update: `None` without odometry at or before it.
    pub fn tf_msg(&self, e: &PoseEstimate) -> Option<TFMessage> {
        let theta = e.theta_rad?;
        let o = self.odom.iter().rev().find(|o| o.t_s <= e.t_s + 1e-9).map_or(Pose2::new(0.0, 0.0, 0.0), |o| o.pose_in_odom);
        let t = crate::core::map_from_odom(Pose2::new(e.x_m, e.y_m, theta), o);
        Some(TFMessage {
            transforms: vec![TransformStamped {
                header: self.header(e.t_s + self.settings.transform_tolerance_s),
                child_frame_id: self.odom_frame.clone(),
                transform: Transform { translation: Vector3 { x: t.x, y: t.y, z: 0.0 }, rotation: Quaternion::from_yaw(t.theta) },
            }],
        })
    }
}
