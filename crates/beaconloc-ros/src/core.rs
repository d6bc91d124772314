//! The node without transport: samples in, ROS messages out.
//!
//! Requires validated [`Settings`] and the beacons (with their calibration
//! and survey, for models and kNN). Drives one [`OnlineLocator`], the
//! engine `beaconloc locate` also runs, so the node and the offline command
//! agree on the same samples in the same order. Pure apart from the
//! messages it builds; the DDS node, the MCAP recorder and the Foxglove
//! server all take its output.
//!
//! Outputs (thesis 4.2, names under `<robot>/beacon_localization`):
//! - `bl_pose`: `geometry_msgs/PoseWithCovarianceStamped` in the map frame.
//!   Covariance, row-major 6x6 over (x, y, z, roll, pitch, yaw): the
//!   method's 2x2 position covariance (particle spread, or the trilateration
//!   fit's inverse information); yaw variance from the particles' circular
//!   spread (`-2 ln R`, R the weighted mean resultant length), or 1e6 when
//!   the method has no heading; z, roll and pitch 1e6 (not measured), so a
//!   robot_localization EKF in 2-D mode fuses x and y (and yaw from the
//!   particle filter) only. A method without covariance (kNN) reports
//!   `fallback_sigma_m` squared.
//! - `tf`: map -> odom (map_from_base * inverse(odom_from_base) at the
//!   estimate's odometry sample) for an estimate with a heading when there
//!   is odometry; map -> base_link without odometry.
//! - `/map`: the scenario's occupancy grid, when it has a map.yaml.
//! - `tf_static`: map -> `<beacon_frame_prefix><id>` per beacon (the thesis's
//!   beacon_tf_publisher); `markers`: a cylinder and a label per beacon;
//!   `beacons`: the `beaconloc_msgs/BeaconMap`.
//! - `particle_cloud`: `geometry_msgs/PoseArray` of the particles (particle
//!   filter only, at most [`MAX_CLOUD_POSES`]).
//! - `distances/<filter>`: every beacon in range: filtered RSSI, range from
//!   its model, range sigma (`sigma_db` through the model's slope), position.
//! - `initialpose` (parameter `supervise`): the [`beaconloc::amcl::supervisor`]
//!   compares each estimate (with bl_pose's covariance, and the particles'
//!   heading variance) with the last `amcl_pose` and, when they disagree
//!   beyond the gate for the hold time, re-initializes AMCL at the estimate:
//!   covariance x, y, xy from the estimate (plus the sigma floor), yaw
//!   variance `supervisor_yaw_variance` around AMCL's heading, or the
//!   particles' heading and variance when that is at most 0.09 rad^2;
//!   nav2_amcl's `handleInitialPose` reads entries 0, 1, 6, 7 and 35.

use std::collections::HashMap;

use beaconloc::pipeline::{resolve_models, LocateStats, Method};
use beaconloc::pipeline::online::OnlineLocator;
use beaconloc::amcl::supervisor::{Reinit, Supervisor};
use beaconloc::{is_coordinate, Beacon, OdomSample, PathLossModel, Pose2, PoseEstimate, RssiSample, Scenario};
use beaconloc_bag::msg::beaconloc_msgs::{BeaconDistance, BeaconDistances, BeaconMap, LocationTag};
use beaconloc_bag::msg::builtin_interfaces::Time;
use beaconloc_bag::msg::geometry_msgs::{
    Point, Pose, PoseArray, PoseWithCovariance, PoseWithCovarianceStamped, Quaternion, Transform, TransformStamped, Vector3,
};
use beaconloc_bag::msg::std_msgs::{ColorRGBA, Header};
use beaconloc_bag::msg::tf2_msgs::TFMessage;
use beaconloc_bag::msg::visualization_msgs::{Marker, MarkerArray};

use crate::error::Result;
use crate::fused::FusedCore;
use crate::params::Settings;
use beaconloc_bag::msg::sensor_msgs::LaserScan;

/// Most particles published on `particle_cloud` (a 2000-particle cloud is
/// strided down; the full cloud would be 56 bytes a particle per update).
pub const MAX_CLOUD_POSES: usize = 500;

/// Variance reported for a quantity the method does not estimate.
pub const UNKNOWN_VARIANCE: f64 = 1e6;

/// What the node counted.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NodeStats {
    /// `location_tag` messages received.
    pub tags: usize,
    /// ... of beacons not in the map (skipped).
    pub unknown_tags: usize,
    /// ... of another group (skipped).
    pub other_group: usize,
    /// ... with a stamp that is not a finite time (skipped).
    pub bad_stamps: usize,
    /// Odometry messages received.
    pub odom: usize,
    /// ... without a usable pose (zero quaternion, non-finite or beyond
    /// [`beaconloc::MAX_COORD_M`]; skipped).
    pub bad_odom: usize,
    /// Poses estimated.
    pub poses: usize,
    /// `amcl_pose` messages received (supervisor on).
    pub amcl_poses: usize,
    /// ... with a stamp that is not a finite time or a position beyond
    /// [`beaconloc::MAX_COORD_M`] (skipped; other bad values are counted
    /// by the supervisor).
    pub bad_amcl_poses: usize,
    /// `/initialpose` messages received (live, supervisor off).
    pub initial_poses: usize,
    /// ... refused: a frame other than the map frame, a stamp that is not
    /// a finite time, a position beyond [`beaconloc::MAX_COORD_M`], a
    /// covariance that is not finite and positive semi-definite, or a
    /// method without particles.
    pub bad_initial_poses: usize,
}


/// map -> odom of a robot at `map_from_base` whose odometry reads
/// `odom_from_base`: map_from_base * inverse(odom_from_base).
pub fn map_from_odom(map_from_base: Pose2, odom_from_base: Pose2) -> Pose2 {
    let yaw = beaconloc::wrap_angle(map_from_base.theta - odom_from_base.theta);
    let (s, c) = yaw.sin_cos();
    let o = odom_from_base;
    Pose2::new(map_from_base.x - (c * o.x - s * o.y), map_from_base.y - (s * o.x + c * o.y), yaw)
}

/// The node's state: the localizer and what the messages need.
pub struct NodeCore {
    settings: Settings,
    locator: OnlineLocator,
    beacons: Vec<Beacon>,
    models: Vec<PathLossModel>,
    index: HashMap<String, usize>,
    with_odometry: bool,
    /// Recent odometry samples, for map -> odom at an estimate's time.
    odom: std::collections::VecDeque<OdomSample>,
    stats: NodeStats,
    map: Option<beaconloc_bag::msg::nav_msgs::OccupancyGrid>,
    supervisor: Option<Supervisor>,
    fused: Option<FusedCore>,
    /// What the node was built from (beacons, calibration, survey), for [`Self::reset`].
    base: Scenario,
    /// The map as read from its file, for [`Self::reset`].
    map_grid: Option<beaconloc::world::grid::OccupancyGrid>,
}

impl NodeCore {
    /// A node for the beacons of `s` (its calibration and fingerprints are
    /// used for models and kNN, its series are not). `with_odometry`: the
    /// particle filter ticks on odometry (else a random walk).
    pub fn new(settings: Settings, s: &Scenario, with_odometry: bool) -> Result<NodeCore> {
        if s.beacons.is_empty() {
            return Err(crate::error::NodeError::NoBeacons);
        }
        let models: Vec<PathLossModel> =
            resolve_models(s, settings.default_model, settings.calibrate).into_iter().map(|(m, _)| m).collect();
        let locator = OnlineLocator::new(&s.beacons, &models, &s.fingerprints, settings.method, &settings.config, with_odometry)?;
        let index = s.beacons.iter().enumerate().map(|(i, b)| (b.id.0.clone(), i)).collect();
        let supervisor = match &settings.supervisor {
            Some(c) => Some(Supervisor::new(c.clone())?),
            None => None,
        };
        let p = &settings.params;
        let fused = settings.fused.clone().map(|f| {
            let frames = [p.map_frame.as_str(), p.odom_frame.as_str(), p.base_frame.as_str()];
            let mut locate = settings.config.clone();
            // The BLE filter keeps its own gate (the parameters set AMCL's).
            locate.pf.gate = beaconloc::pipeline::LocateConfig::default().pf.gate;
            FusedCore::new(f, locate, &s.beacons, &models, frames)
        });
        Ok(NodeCore {
            settings,
            locator,
            beacons: s.beacons.clone(),
            models,
            index,
            with_odometry,
            odom: Default::default(),
            stats: NodeStats::default(),
            map: None,
            supervisor,
            fused,
            base: Scenario { beacons: s.beacons.clone(), calibration: s.calibration.clone(), fingerprints: s.fingerprints.clone(), ..Default::default() },
            map_grid: None,
        })
    }

    /// Starts the localizers afresh (a lifecycle cleanup): the filters
    /// rebuilt from the settings, the map kept, the counts kept.
    pub fn reset(&mut self) -> Result<()> {
        let mut fresh = NodeCore::new(self.settings.clone(), &self.base, self.with_odometry)?;
        match (self.map.take(), self.map_grid.take()) {
            (Some(m), Some(g)) => fresh.set_map_grid(m, g),
            (Some(m), None) => fresh.set_map(m),
            _ => {}
        }
        fresh.stats = std::mem::take(&mut self.stats);
        *self = fresh;
        Ok(())
    }

    /// Sets the occupancy grid published on `/map` (see [`crate::map`]).
    pub fn set_map(&mut self, map: beaconloc_bag::msg::nav_msgs::OccupancyGrid) {
        if let Some(f) = &mut self.fused {
            // The fused localizer's map too (it then needs no /map subscription).
            f.push_map(&map);
        }
        self.map = Some(map);
    }

    /// [`Self::set_map`] with the grid as read from its file: the fused
    /// localizer uses that grid (the message's resolution is a float32).
    pub fn set_map_grid(&mut self, map: beaconloc_bag::msg::nav_msgs::OccupancyGrid, grid: beaconloc::world::grid::OccupancyGrid) {
        if let Some(f) = &mut self.fused {
            f.set_map_grid(&map, grid.clone());
        }
        self.map = Some(map);
        self.map_grid = Some(grid);
    }

    /// The occupancy grid, stamped `t_s`, when there is one.
    pub fn map_msg(&self, t_s: f64) -> Option<beaconloc_bag::msg::nav_msgs::OccupancyGrid> {
        let mut m = self.map.clone()?;
        m.header.stamp = Time::from_secs_f64(t_s).unwrap_or_default();
        m.info.map_load_time = m.header.stamp;
        Some(m)
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The beacons.
    pub fn beacons(&self) -> &[Beacon] {
        &self.beacons
    }

    /// The path-loss model of each beacon.
    pub fn models(&self) -> &[PathLossModel] {
        &self.models
    }

    /// The localizer (e.g. for its particles).
    pub fn locator(&self) -> &OnlineLocator {
        &self.locator
    }

    /// The node's counts.
    pub fn stats(&self) -> &NodeStats {
        &self.stats
    }

    /// The localizer's counts.
    pub fn locate_stats(&self) -> LocateStats {
        self.locator.stats()
    }

    /// A received advertisement: group and beacon checked, then fed in.
    pub fn push_tag(&mut self, tag: &LocationTag, out: &mut Vec<PoseEstimate>) {
        self.stats.tags += 1;
        if self.settings.group_id.is_some_and(|g| g != tag.group_id) {
            self.stats.other_group += 1;
            return;
        }
        let Some(&beacon) = self.index.get(tag.tag_id.as_str()) else {
            self.stats.unknown_tags += 1;
            return;
        };
        if tag.header.stamp.nanosec >= 1_000_000_000 {
            self.stats.bad_stamps += 1;
            return;
        }
        self.push_rssi(RssiSample { t_s: tag.header.stamp.as_secs_f64(), beacon, rssi_dbm: tag.rssi }, out);
    }

    /// An RSSI sample (beacon = index into [`Self::beacons`]).
    pub fn push_rssi(&mut self, s: RssiSample, out: &mut Vec<PoseEstimate>) {
        if let Some(f) = &mut self.fused {
            f.push_rssi(s);
        }
        let n = out.len();
        self.locator.push_rssi(s, out);
        self.stats.poses += out.len() - n;
    }

    /// A received `nav_msgs/Odometry`.
    pub fn push_odometry(&mut self, m: &beaconloc_bag::msg::nav_msgs::Odometry, out: &mut Vec<PoseEstimate>) {
        self.stats.odom += 1;
        let p = m.pose.pose;
        match p.orientation.yaw() {
            Some(theta) if is_coordinate(p.position.x) && is_coordinate(p.position.y) && m.header.stamp.nanosec < 1_000_000_000 => {
                self.push_odom(OdomSample { t_s: m.header.stamp.as_secs_f64(), pose_in_odom: Pose2::new(p.position.x, p.position.y, theta) }, out)
            }
            _ => self.stats.bad_odom += 1,
        }
    }

    /// A cumulative odometry pose.
    pub fn push_odom(&mut self, s: OdomSample, out: &mut Vec<PoseEstimate>) {
        if self.odom.len() >= 256 {
            self.odom.pop_front();
        }
        self.odom.push_back(s);
        if let Some(f) = &mut self.fused {
            f.push_odom(s);
        }
        let n = out.len();
        self.locator.push_odom(s, out);
        self.stats.poses += out.len() - n;
    }

    /// The laser + BLE localizer (`localizer: fused`).
    pub fn fused(&self) -> Option<&FusedCore> {
        self.fused.as_ref()
    }

    /// ... mutable (maps, static transforms, services).
    pub fn fused_mut(&mut self) -> Option<&mut FusedCore> {
        self.fused.as_mut()
    }

    /// A received scan, for the fused localizer: its pose when it updated
    /// (`None` also when the localizer is not fused).
    pub fn push_scan(&mut self, m: &LaserScan) -> Option<PoseEstimate> {
        self.fused.as_mut()?.push_scan(m)
    }

    /// Sets a parameter on the running node (one of
    /// [`crate::params::LIVE_PARAMETERS`]); the reason when it cannot.
    pub fn set_parameter(&mut self, name: &str, value: &crate::params::ParamValue) -> std::result::Result<(), String> {
        self.settings.params.check_live(name, value)?;
        let mut p = self.settings.params.clone();
        p.apply(name, value)?;
        let s = p.validate().map_err(|e| e.to_string())?;
        self.settings.params = p;
        self.settings.group_id = s.group_id;
        if let (Some(f), Some(fs)) = (self.fused.as_mut(), s.fused.as_ref()) {
            f.set_transform_tolerance(fs.transform_tolerance_s);
        }
        Ok(())
    }

    /// The clock reached `now_s`.
    pub fn advance(&mut self, now_s: f64, out: &mut Vec<PoseEstimate>) {
        let n = out.len();
        self.locator.advance(now_s, out);
        self.stats.poses += out.len() - n;
    }

    /// The supervisor, when `supervise` is on (its counts, gate state).
    pub fn supervisor(&self) -> Option<&Supervisor> {
        self.supervisor.as_ref()
    }

    /// A received `amcl_pose`: its position, heading and x-y covariance
    /// stored for the next comparison (ignored when `supervise` is off).
    pub fn push_amcl_pose(&mut self, m: &PoseWithCovarianceStamped) {
        let Some(sup) = self.supervisor.as_mut() else { return };
        self.stats.amcl_poses += 1;
        let p = &m.pose.pose;
        if m.header.stamp.nanosec >= 1_000_000_000 || !(is_coordinate(p.position.x) && is_coordinate(p.position.y)) {
            self.stats.bad_amcl_poses += 1;
            return;
        }
        let c = &m.pose.covariance;
        sup.push_amcl_estimate(&PoseEstimate {
            t_s: m.header.stamp.as_secs_f64(),
            x_m: p.position.x,
            y_m: p.position.y,
            theta_rad: p.orientation.yaw(),
            method: "amcl".into(),
            covariance: Some(beaconloc::Cov2 { xx: c[0], yy: c[7], xy: c[1] }),
        });
    }

    /// An `/initialpose` (rviz's "2D Pose Estimate", or an operator): the
    /// particle filter's particles drawn anew around it, with its x-y
    /// covariance (entries 0, 1, 6, 7) and heading variance (35), as
    /// nav2_amcl's `handleInitialPose` reads them. Whether it was applied;
    /// a refused one is counted in [`NodeStats::bad_initial_poses`].
    pub fn push_initial_pose(&mut self, m: &PoseWithCovarianceStamped) -> bool {
        self.stats.initial_poses += 1;
        let p = &m.pose.pose;
        let c = &m.pose.covariance;
        let frame_ok = m.header.frame_id.is_empty() || m.header.frame_id.trim_start_matches('/') == self.settings.params.map_frame;
        let ok = frame_ok
            && m.header.stamp.nanosec < 1_000_000_000
            && is_coordinate(p.position.x)
            && is_coordinate(p.position.y)
            && p.orientation.yaw().is_some_and(|theta| {
                let cov = beaconloc::Cov2 { xx: c[0], yy: c[7], xy: c[1] };
                // A covariance that is not symmetric is not one.
                c[1] == c[6] && self.locator.set_pose(Pose2::new(p.position.x, p.position.y, theta), cov, c[35]).unwrap_or(false)
            });
        if !ok {
            self.stats.bad_initial_poses += 1;
        }
        if let (true, Some(f), Some(theta)) = (ok, self.fused.as_mut(), p.orientation.yaw()) {
            // nav2 reads the x-y block's diagonal and the yaw variance.
            f.set_initial_pose(Pose2::new(p.position.x, p.position.y, theta), c[0].max(c[7]).max(0.0).sqrt(), c[35].max(0.0).sqrt());
        }
        ok
    }

    /// Gives an estimate of the node's to the supervisor, with the
    /// covariance `bl_pose` reports; the `initialpose` message when the
    /// supervisor fires (always `None` when `supervise` is off).
    pub fn supervise(&mut self, e: &PoseEstimate) -> Option<PoseWithCovarianceStamped> {
        self.supervisor.as_ref()?;
        let msg = self.pose_msg(e);
        let c = &msg.pose.covariance;
        let cov = beaconloc::Cov2 { xx: c[0], yy: c[7], xy: c[1] };
        let heading_var = match (e.theta_rad, self.settings.method) {
            (Some(_), Method::ParticleFilter) => self.heading_variance(),
            _ => None,
        };
        let pose = Pose2::new(e.x_m, e.y_m, e.theta_rad.unwrap_or(f64::NAN));
        let r = self.supervisor.as_mut()?.push_ble_with_heading(e.t_s, pose, cov, heading_var)?;
        Some(self.initialpose_msg(&r))
    }

    /// The `initialpose` message of a re-initialization (map frame, stamped
    /// at the BLE fix; see the module docs for the covariance).
    pub fn initialpose_msg(&self, r: &Reinit) -> PoseWithCovarianceStamped {
        PoseWithCovarianceStamped {
            header: self.header(r.t_s),
            pose: PoseWithCovariance {
                pose: Pose { position: Point { x: r.pose.x, y: r.pose.y, z: 0.0 }, orientation: Quaternion::from_yaw(r.pose.theta) },
                covariance: r.covariance_6x6(),
            },
        }
    }

    fn header(&self, t_s: f64) -> Header {
        Header { stamp: Time::from_secs_f64(t_s).unwrap_or_default(), frame_id: self.settings.params.map_frame.clone() }
    }

    /// `bl_pose` for an estimate (see the module docs for the covariance).
    pub fn pose_msg(&self, e: &PoseEstimate) -> PoseWithCovarianceStamped {
        let mut cov = [0.0; 36];
        match e.covariance {
            Some(c) => {
                cov[0] = c.xx;
                cov[1] = c.xy;
                cov[6] = c.xy;
                cov[7] = c.yy;
            }
            None => {
                let v = self.settings.params.fallback_sigma_m.powi(2);
                cov[0] = v;
                cov[7] = v;
            }
        }
        cov[14] = UNKNOWN_VARIANCE;
        cov[21] = UNKNOWN_VARIANCE;
        cov[28] = UNKNOWN_VARIANCE;
        cov[35] = match (e.theta_rad, self.settings.method) {
            (Some(_), Method::ParticleFilter) => self.heading_variance().unwrap_or(UNKNOWN_VARIANCE),
            _ => UNKNOWN_VARIANCE,
        };
        PoseWithCovarianceStamped {
            header: self.header(e.t_s),
            pose: PoseWithCovariance {
                pose: Pose {
                    position: Point { x: e.x_m, y: e.y_m, z: 0.0 },
                    orientation: e.theta_rad.map(Quaternion::from_yaw).unwrap_or_default(),
                },
                covariance: cov,
            },
        }
    }

    /// The particles' heading variance, rad^2: `-2 ln R` (wrapped normal),
    /// at most pi^2 (no heading information).
    pub fn heading_variance(&self) -> Option<f64> {
        let p = self.locator.particles()?;
        let n = p.len();
        if n == 0 {
            return None;
        }
        let max = p.log_w[..n].iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        if !max.is_finite() {
            return None;
        }
        let (mut sw, mut c, mut s) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let w = (p.log_w[i] - max).exp();
            sw += w;
            c += w * p.theta[i].cos();
            s += w * p.theta[i].sin();
        }
        let r = (c * c + s * s).sqrt() / sw;
        let pi2 = std::f64::consts::PI * std::f64::consts::PI;
        Some(if r > 0.0 { (-2.0 * r.ln()).min(pi2) } else { pi2 })
    }

    /// The particle cloud (particle filter only), at most
    /// [`MAX_CLOUD_POSES`] evenly strided particles.
    pub fn particles_msg(&self, t_s: f64) -> Option<PoseArray> {
        let p = self.locator.particles()?;
        let n = p.len();
        let stride = n.div_ceil(MAX_CLOUD_POSES).max(1);
        Some(PoseArray {
            header: self.header(t_s),
            poses: (0..n)
                .step_by(stride)
                .map(|i| Pose { position: Point { x: p.x[i], y: p.y[i], z: 0.0 }, orientation: Quaternion::from_yaw(p.theta[i]) })
                .collect(),
        })
    }

    /// The tf for an estimate: map -> odom (with odometry and a heading) or
    /// map -> base_link (without odometry); `None` when neither applies.
    pub fn tf_msg(&self, e: &PoseEstimate) -> Option<TFMessage> {
        if self.fused.is_some() {
            // AMCL owns map -> odom (one publisher per transform).
            return None;
        }
        let p = &self.settings.params;
        let theta = e.theta_rad;
        let (child, t) = if self.with_odometry {
            let theta = theta?;
            // The odometry sample the estimate was made at (or the last before it).
            let o = self.odom.iter().rev().find(|o| o.t_s <= e.t_s + 1e-9)?.pose_in_odom;
            (p.odom_frame.clone(), map_from_odom(Pose2::new(e.x_m, e.y_m, theta), o))
        } else {
            (p.base_frame.clone(), Pose2::new(e.x_m, e.y_m, theta.unwrap_or(0.0)))
        };
        Some(TFMessage {
            transforms: vec![TransformStamped {
                header: self.header(e.t_s),
                child_frame_id: child,
                transform: Transform { translation: Vector3 { x: t.x, y: t.y, z: 0.0 }, rotation: Quaternion::from_yaw(t.theta) },
            }],
        })
    }

    /// odom -> base_link of an odometry sample (published when replaying,
    /// where the node also stands in for the robot's odometry).
    pub fn odom_tf(&self, o: &OdomSample) -> TFMessage {
        let p = &self.settings.params;
        TFMessage {
            transforms: vec![TransformStamped {
                header: Header { stamp: Time::from_secs_f64(o.t_s).unwrap_or_default(), frame_id: p.odom_frame.clone() },
                child_frame_id: p.base_frame.clone(),
                transform: Transform {
                    translation: Vector3 { x: o.pose_in_odom.x, y: o.pose_in_odom.y, z: 0.0 },
                    rotation: Quaternion::from_yaw(o.pose_in_odom.theta),
                },
            }],
        }
    }

    /// `distances/<filter>` at `now_s`: every beacon in range.
    pub fn distances_msg(&self, now_s: f64) -> BeaconDistances {
        let sigma_db = self.settings.config.sigma_db;
        BeaconDistances {
            header: self.header(now_s),
            filter: self.settings.config.filter.to_string(),
            beacons: self
                .locator
                .filtered(now_s)
                .into_iter()
                .filter_map(|f| {
                    let b = self.beacons.get(f.beacon)?;
                    let m = self.models.get(f.beacon)?;
                    let d = m.range_for(f.rssi_dbm);
                    Some(BeaconDistance {
                        tag_id: b.id.0.clone(),
                        rssi: f.rssi_dbm,
                        distance: d,
                        distance_sigma: m.range_sigma(d, sigma_db),
                        position: Point { x: b.position.x, y: b.position.y, z: b.z_m.unwrap_or(0.0) },
                    })
                })
                .collect(),
        }
    }

    /// map -> beacon frames, for `/tf_static`.
    pub fn beacons_tf(&self, t_s: f64) -> TFMessage {
        TFMessage {
            transforms: self
                .beacons
                .iter()
                .map(|b| TransformStamped {
                    header: self.header(t_s),
                    child_frame_id: self.settings.beacon_frame(&b.id.0),
                    transform: Transform {
                        translation: Vector3 { x: b.position.x, y: b.position.y, z: b.z_m.unwrap_or(0.0) },
                        rotation: Quaternion::default(),
                    },
                })
                .collect(),
        }
    }

    /// The beacons as markers: a blue cylinder (ns `beacons`) and a label
    /// (ns `beacon_labels`) each, in the map frame, never expiring.
    pub fn markers(&self, t_s: f64) -> MarkerArray {
        let mut markers = Vec::with_capacity(2 * self.beacons.len());
        for (i, b) in self.beacons.iter().enumerate() {
            let z = b.z_m.unwrap_or(0.0);
            let base = Marker {
                header: self.header(t_s),
                id: i as i32,
                action: Marker::ADD,
                pose: Pose { position: Point { x: b.position.x, y: b.position.y, z: z + 0.1 }, orientation: Quaternion::default() },
                frame_locked: false,
                ..Default::default()
            };
            markers.push(Marker {
                ns: "beacons".into(),
                type_: Marker::CYLINDER,
                scale: Vector3 { x: 0.15, y: 0.15, z: 0.2 },
                color: ColorRGBA { r: 0.1, g: 0.4, b: 1.0, a: 0.9 },
                ..base.clone()
            });
            markers.push(Marker {
                ns: "beacon_labels".into(),
                type_: Marker::TEXT_VIEW_FACING,
                pose: Pose { position: Point { x: b.position.x, y: b.position.y, z: z + 0.45 }, orientation: Quaternion::default() },
                scale: Vector3 { x: 0.0, y: 0.0, z: 0.25 },
                color: ColorRGBA { r: 1.0, g: 1.0, b: 1.0, a: 1.0 },
                text: b.id.0.clone(),
                ..base
            });
        }
        MarkerArray { markers }
    }

    /// The beacon map message.
    pub fn beacon_map(&self, t_s: f64) -> BeaconMap {
        let mut beacons = self.beacons.clone();
        // The models the node uses, so a reader sees what ranged the beacons.
        for (b, m) in beacons.iter_mut().zip(&self.models) {
            b.model = Some(*m);
        }
        beaconloc_bag::convert::beacon_map(&beacons, &self.settings.params.map_frame, Time::from_secs_f64(t_s).unwrap_or_default())
    }
}
