//! The node's parameters, from a ROS 2 parameter file.
//!
//! Requires a YAML file in the format `ros2 run ... --ros-args
//! --params-file` takes (design.ros2.org, "ROS 2 parameters"; rcl_yaml_param_parser):
//!
//! ```yaml
//! beacon_localization:        # the node name (or /**, or /<robot>/beacon_localization)
//!   ros__parameters:
//!     method: pf
//!     filter: ab
//! ```
//!
//! Every parameter is optional; the defaults are the core's
//! ([`LocateConfig::default`], [`PathLossModel::DEFAULT`], the motion
//! model's own noise), which are `beaconloc locate`'s defaults too, so the
//! node and the offline command give the same poses on the same data. A
//! choice (`calibrate`, `likelihood`, `motion`, `estimate`, `method`,
//! `filter`) is parsed by the core's `FromStr`, as the command line does. An
//! unknown parameter, a wrong type or a value out of range is an error
//! naming the parameter.

use std::path::Path;

use serde::{Deserialize, Serialize};

use beaconloc::rssi::filter::FilterSpec;
use beaconloc::pipeline::{Calibrate, LikelihoodChoice, LikelihoodKind, LocateConfig, Method, MotionChoice, MotionKind};
use beaconloc::pf::EstimateKind;
use beaconloc::amcl::supervisor::SupervisorConfig;
use beaconloc::amcl::{AmclConfig, FusedConfig, LaserModelKind, LikelihoodFieldConfig};
use beaconloc::pf::motion::BOOK_ALPHA;
use beaconloc::Pose2;
use beaconloc::PathLossModel;

use crate::error::{NodeError, Result};

/// The node's name, and the last part of its namespace `<robot>/beacon_localization`.
pub const NODE_NAME: &str = "beacon_localization";

/// Every parameter of the node, with its default.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeParams {
    /// Robot name: topics live under `/<robot>/beacon_localization` (empty: `/beacon_localization`).
    pub robot: String,
    /// Localizer: `pf`, `trilat-gn`, `trilat-lm`, `trilat-lbfgs`, `trilat-linear`, `knnK`, `wknnK`.
    pub method: String,
    /// RSSI filter: `ab` (alpha-beta 0.35 / 0.02, thesis setting 1), `ma5`, `recent`, `kalman`, `alpha-beta:A:B`, ...
    pub filter: String,
    /// The map frame (robot_localization's `world_frame`).
    pub map_frame: String,
    /// The odometry frame.
    pub odom_frame: String,
    /// The robot's frame.
    pub base_frame: String,
    /// Beacon frames are `<prefix><id>` (id characters other than letters, digits and `_` become `_`).
    pub beacon_frame_prefix: String,
    /// beacons.csv (or a scenario folder); empty: from the command line or the replayed data.
    pub beacons_file: String,
    /// Only advertisements of this group id are used (thesis 4.2.1); 0: every group.
    pub group_id: i64,
    /// Models for beacons without one: `per-beacon` (fit calibration.csv), `pooled`, `none`.
    pub calibrate: String,
    /// Default model: RSSI at 1 m, dBm.
    pub rssi_at_1m: f64,
    /// Default model: path-loss exponent.
    pub path_loss_exponent: f64,
    /// A beacon not heard for this long is out of range, s.
    pub max_age_s: f64,
    /// Time between trilateration / fingerprinting fixes and `distances` messages, s.
    pub period_s: f64,
    /// Shadowing std, dB (range uncertainty, RSSI likelihood).
    pub sigma_db: f64,
    /// Particles.
    pub particles: i64,
    /// Particle filter likelihood: `rssi` or `range` (thesis eq. 3.26).
    pub likelihood: String,
    /// Range likelihood std, m.
    pub sigma_range_m: f64,
    /// Odometry motion model: `thesis` (eq. 3.18-3.21) or `book` (Prob. Robotics table 5.6).
    pub motion: String,
    /// Motion noise alpha1..alpha4 (empty: the model's default).
    pub alpha: Vec<f64>,
    /// Update after this much travel, m (nav2_amcl `update_min_d`): the
    /// publishing filter's gate (the BLE particle filter's, default 0.2;
    /// with `localizer: fused` AMCL's, default nav2's 0.25, the BLE side
    /// then keeping its default).
    pub update_min_d: Option<f64>,
    /// Update after this much rotation, rad (nav2_amcl `update_min_a`;
    /// defaults 0.5 for the BLE filter, nav2's 0.2 for AMCL).
    pub update_min_a: Option<f64>,
    /// Update at least this often, s.
    pub update_max_interval_s: f64,
    /// Estimate: `mean`, `best`, `near-best`.
    pub estimate: String,
    /// Particle filter seed.
    pub seed: i64,
    /// Subscribe `odom` and fuse it (particle filter); false: random walk.
    pub use_odometry: bool,
    /// Odometry topic, relative to `/<robot>` unless absolute.
    pub odom_topic: String,
    /// Where live odometry comes from: `topic` (`nav_msgs/Odometry` on
    /// `odom_topic`) or `tf` (the `odom_frame` -> `base_frame` transform on
    /// `/tf`, as nav2_amcl reads it).
    pub odom_source: String,
    /// Live input: the clock is held this far behind the wall clock so
    /// late advertisements still reach their tick, s.
    pub tick_latency_s: f64,
    /// Position std reported for methods without a covariance (kNN), m.
    pub fallback_sigma_m: f64,
    /// A `map.yaml` (ROS map_server format) to publish on `/map`; empty:
    /// the replayed scenario folder's map.yaml, if any.
    pub map_file: String,
    /// A `radiomap.csv` ([`beaconloc::radiomap`], written by `beaconloc
    /// radiomap build`) for the particle filter's likelihood; empty: the
    /// replayed folder's radiomap.csv, if any, else path loss.
    pub radio_map_file: String,
    /// Publish map -> odom (or map -> base_link) on `/tf`; false when
    /// another node (robot_localization's EKF) owns that transform.
    pub publish_tf: bool,
    /// Supervise a laser localizer: subscribe `amcl_pose_topic` and publish
    /// `initialpose_topic` at the node's own BLE fix when they disagree
    /// (see [`beaconloc::amcl::supervisor`]).
    pub supervise: bool,
    /// The supervised localizer's pose (nav2_amcl's `amcl_pose`), relative to `/<robot>` unless absolute.
    pub amcl_pose_topic: String,
    /// Where re-initializations go (nav2_amcl's `initialpose`), relative to `/<robot>` unless absolute.
    pub initialpose_topic: String,
    /// Supervisor: Mahalanobis gate over (x, y), both covariances summed.
    pub supervisor_gate: f64,
    /// Supervisor: seconds of disagreement before a re-initialization.
    pub supervisor_hold_s: f64,
    /// Supervisor: seconds without another re-initialization after one.
    pub supervisor_cooldown_s: f64,
    /// Supervisor: BLE fixes with a larger position std are not acted on, m.
    pub supervisor_max_ble_sigma_m: f64,
    /// Supervisor: a BLE fix and an `amcl_pose` further apart in time are not compared, s.
    pub supervisor_max_age_s: f64,
    /// Supervisor: added in quadrature to the BLE fix's position std, m.
    pub supervisor_ble_sigma_floor_m: f64,
    /// Supervisor: yaw variance of a re-initialization keeping AMCL's heading, rad^2.
    pub supervisor_yaw_variance: f64,
    /// `ble` (the BLE localizer of `method` alone, publishing `bl_pose`) or
    /// `fused`: also AMCL on `/scan` and `/map` weighed by the BLE RSSI and
    /// recovering from the BLE posterior ([`beaconloc::amcl::fused`]),
    /// publishing `amcl_pose`, the particle clouds and map -> odom, as a
    /// drop-in for nav2_amcl.
    pub localizer: String,
    /// The clock from `/clock` (`rosgraph_msgs/Clock`, as `ros2 bag play
    /// --clock` or a simulator publishes it) instead of the wall clock.
    pub use_sim_time: bool,
    /// A `scenario.yaml` whose `walls` the BLE likelihood crosses (as
    /// `locate --walls`); empty: free-space path loss or the radio map.
    pub walls_file: String,
    /// Fused: the laser topic (`sensor_msgs/LaserScan`), relative to `/<robot>` unless absolute.
    pub scan_topic: String,
    /// Fused: the map topic (`nav_msgs/OccupancyGrid`, transient local),
    /// read when `map_file` is empty.
    pub map_topic: String,
    /// Fused (nav2_amcl): fewest particles.
    pub min_particles: i64,
    /// Fused (nav2_amcl): most particles, and the count of global localization.
    pub max_particles: i64,
    /// Fused (nav2_amcl): KLD-sampling error bound.
    pub pf_err: f64,
    /// Fused (nav2_amcl): KLD-sampling quantile.
    pub pf_z: f64,
    /// Fused (nav2_amcl): slow average of the laser likelihood (recovery).
    pub recovery_alpha_slow: f64,
    /// Fused (nav2_amcl): fast average of the laser likelihood (recovery).
    pub recovery_alpha_fast: f64,
    /// Fused (nav2_amcl): `likelihood_field` or `beam`.
    pub laser_model_type: String,
    /// Fused (nav2_amcl): weight of the laser hit term.
    pub z_hit: f64,
    /// Fused (nav2_amcl): weight of the laser random term.
    pub z_rand: f64,
    /// Fused (nav2_amcl): std of the hit term, m.
    pub sigma_hit: f64,
    /// Fused (nav2_amcl): beams used per scan.
    pub max_beams: i64,
    /// Fused (nav2_amcl): range cut-off, m; -1: each scan's `range_max`.
    pub laser_max_range: f64,
    /// Fused (nav2_amcl): odometry noise, rotation from rotation.
    pub alpha1: f64,
    /// Fused (nav2_amcl): odometry noise, rotation from translation.
    pub alpha2: f64,
    /// Fused (nav2_amcl): odometry noise, translation from translation.
    pub alpha3: f64,
    /// Fused (nav2_amcl): odometry noise, translation from rotation.
    pub alpha4: f64,
    /// Fused (nav2_amcl): map -> odom is stamped this far past the scan, s.
    pub transform_tolerance: f64,
    /// Fused (nav2_amcl): start around `initial_pose` instead of global localization.
    pub set_initial_pose: bool,
    /// Fused (nav2_amcl): the start pose of `set_initial_pose`.
    pub initial_pose: InitialPoseParam,
    /// Fused: Mahalanobis distance between AMCL and the BLE fix above which they disagree.
    pub ble_gate: f64,
    /// Fused: seconds of disagreement before re-seeding AMCL from the BLE posterior.
    pub ble_gate_hold_s: f64,
    /// Fused: least seconds between two re-seedings.
    pub ble_gate_cooldown_s: f64,
    /// Fused: fraction of AMCL's particles re-seeded when the gate fires.
    pub ble_reinit_fraction: f64,
    /// A managed (lifecycle) node: it starts unconfigured and publishes
    /// only while active, driven through `lifecycle_msgs` services (live
    /// runs; a replay is always active).
    pub managed: bool,
    /// Managed: configure and activate at start, as nav2's
    /// lifecycle_manager does with `autostart: true`.
    pub autostart: bool,
}

/// nav2_amcl's `initial_pose` parameter group.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialPoseParam {
    /// m, in the map frame.
    pub x: f64,
    /// m.
    pub y: f64,
    /// m (ignored: the filter is planar).
    pub z: f64,
    /// rad.
    pub yaw: f64,
}

/// A parameter's value as the ROS 2 parameter services carry it
/// (`rcl_interfaces/ParameterValue`, the types this node uses).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// Not set (an optional parameter left at its default).
    NotSet,
    /// `bool`.
    Bool(bool),
    /// `int64`.
    Integer(i64),
    /// `float64`.
    Double(f64),
    /// `string`.
    Str(String),
    /// `float64[]`.
    DoubleArray(Vec<f64>),
}

/// The parameters a running node changes when set (`ros2 param set`);
/// setting any other is refused: it takes effect only when the node starts.
pub const LIVE_PARAMETERS: &[&str] = &["publish_tf", "tick_latency_s", "fallback_sigma_m", "group_id", "transform_tolerance"];

impl NodeParams {
    /// Every parameter as the parameter services list it: nested groups
    /// flattened with dots (`initial_pose.x`), as ROS 2 does.
    pub fn as_parameters(&self) -> Vec<(String, ParamValue)> {
        fn walk(prefix: &str, v: &serde_yaml_ng::Value, out: &mut Vec<(String, ParamValue)>) {
            use serde_yaml_ng::Value as V;
            let value = match v {
                V::Mapping(m) => {
                    for (k, v) in m {
                        let k = k.as_str().unwrap_or_default();
                        let name = if prefix.is_empty() { k.to_string() } else { format!("{prefix}.{k}") };
                        walk(&name, v, out);
                    }
                    return;
                }
                V::Null => ParamValue::NotSet,
                V::Bool(b) => ParamValue::Bool(*b),
                V::Number(n) if n.is_i64() => ParamValue::Integer(n.as_i64().unwrap_or_default()),
                V::Number(n) => ParamValue::Double(n.as_f64().unwrap_or_default()),
                V::String(s) => ParamValue::Str(s.clone()),
                V::Sequence(items) => ParamValue::DoubleArray(items.iter().filter_map(|x| x.as_f64()).collect()),
                V::Tagged(t) => return walk(prefix, &t.value, out),
            };
            out.push((prefix.to_string(), value));
        }
        let mut out = Vec::new();
        if let Ok(v) = serde_yaml_ng::to_value(self) {
            walk("", &v, &mut out);
        }
        out
    }

    /// Whether `name` may be set to `value` on a running node: one of
    /// [`LIVE_PARAMETERS`], with its type and a valid value; the reason otherwise.
    pub fn check_live(&self, name: &str, value: &ParamValue) -> std::result::Result<(), String> {
        if self.value_of(name).as_ref() == Some(value) {
            // Setting the value it has (the services declaring it) changes nothing.
            return Ok(());
        }
        if !LIVE_PARAMETERS.contains(&name) {
            return Err(match self.as_parameters().iter().any(|(n, _)| n == name) {
                true => format!("`{name}` takes effect only when the node starts: set it in the parameter file and restart (live: {})", LIVE_PARAMETERS.join(", ")),
                false => format!("no parameter `{name}`"),
            });
        }
        let mut p = self.clone();
        p.apply(name, value)?;
        p.validate().map(|_| ()).map_err(|e| e.to_string())
    }

    /// The value of parameter `name` ([`Self::as_parameters`]'s names).
    pub fn value_of(&self, name: &str) -> Option<ParamValue> {
        self.as_parameters().into_iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }

    /// Sets `name` (one of [`LIVE_PARAMETERS`]) to `value`, checking its
    /// type; setting the value it has changes nothing.
    pub fn apply(&mut self, name: &str, value: &ParamValue) -> std::result::Result<(), String> {
        if self.value_of(name).as_ref() == Some(value) {
            return Ok(());
        }
        let wrong = |want: &str| Err(format!("`{name}` is a {want}, not {value:?}"));
        match (name, value) {
            ("publish_tf", ParamValue::Bool(b)) => self.publish_tf = *b,
            ("publish_tf", _) => return wrong("bool"),
            ("group_id", ParamValue::Integer(g)) => self.group_id = *g,
            ("group_id", _) => return wrong("integer"),
            ("tick_latency_s" | "fallback_sigma_m" | "transform_tolerance", v) => {
                let x = match v {
                    ParamValue::Double(x) => *x,
                    ParamValue::Integer(i) => *i as f64,
                    _ => return wrong("double"),
                };
                match name {
                    "tick_latency_s" => self.tick_latency_s = x,
                    "fallback_sigma_m" => self.fallback_sigma_m = x,
                    _ => self.transform_tolerance = x,
                }
            }
            _ => return Err(format!("`{name}` cannot be set on a running node")),
        }
        Ok(())
    }
}

/// The core's default likelihood: its name and outlier weight.
fn default_likelihood() -> (LikelihoodKind, f64) {
    match LocateConfig::default().pf.likelihood {
        LikelihoodChoice::Rssi { outlier_weight, .. } => (LikelihoodKind::Rssi, outlier_weight),
        LikelihoodChoice::Range { .. } => (LikelihoodKind::Range, 0.0),
    }
}

impl Default for NodeParams {
    /// The core's defaults (those of `beaconloc locate`), the ROS names
    /// (`map`, `odom`, `base_link`, ...) and the supervisor's defaults.
    fn default() -> Self {
        let d = LocateConfig::default();
        let a = FusedConfig::default();
        let lf = LikelihoodFieldConfig::default();
        NodeParams {
            robot: String::new(),
            method: "pf".into(),
            filter: "ab".into(),
            map_frame: "map".into(),
            odom_frame: "odom".into(),
            base_frame: "base_link".into(),
            beacon_frame_prefix: "beacon_".into(),
            beacons_file: String::new(),
            group_id: 0,
            calibrate: Calibrate::PerBeacon.to_string(),
            rssi_at_1m: PathLossModel::DEFAULT.rssi_at_1m_dbm,
            path_loss_exponent: PathLossModel::DEFAULT.path_loss_exponent,
            max_age_s: d.max_age_s,
            period_s: d.period_s,
            sigma_db: d.sigma_db,
            particles: d.pf.core.n_particles as i64,
            likelihood: default_likelihood().0.to_string(),
            sigma_range_m: beaconloc::pipeline::RANGE_SIGMA_M,
            motion: d.pf.motion.kind().to_string(),
            alpha: Vec::new(),
            update_min_d: None,
            update_min_a: None,
            update_max_interval_s: d.pf.gate.max_interval_s,
            estimate: d.pf.estimate.to_string(),
            seed: d.pf.seed as i64,
            use_odometry: true,
            odom_topic: "odom".into(),
            odom_source: "topic".into(),
            tick_latency_s: 0.2,
            fallback_sigma_m: 1.0,
            map_file: String::new(),
            radio_map_file: String::new(),
            publish_tf: true,
            supervise: false,
            amcl_pose_topic: "/amcl_pose".into(),
            initialpose_topic: "/initialpose".into(),
            supervisor_gate: SupervisorConfig::default().gate,
            supervisor_hold_s: SupervisorConfig::default().hold_s,
            supervisor_cooldown_s: SupervisorConfig::default().cooldown_s,
            supervisor_max_ble_sigma_m: SupervisorConfig::default().max_ble_sigma_m,
            supervisor_max_age_s: SupervisorConfig::default().max_age_s,
            supervisor_ble_sigma_floor_m: SupervisorConfig::default().ble_sigma_floor_m,
            supervisor_yaw_variance: SupervisorConfig::default().yaw_variance_rad2,
            localizer: "ble".into(),
            use_sim_time: false,
            walls_file: String::new(),
            scan_topic: "scan".into(),
            map_topic: "/map".into(),
            min_particles: a.amcl.min_particles as i64,
            max_particles: a.amcl.max_particles as i64,
            pf_err: a.amcl.pf_err,
            pf_z: a.amcl.pf_z,
            recovery_alpha_slow: a.amcl.alpha_slow,
            recovery_alpha_fast: a.amcl.alpha_fast,
            laser_model_type: "likelihood_field".into(),
            z_hit: lf.z_hit,
            z_rand: lf.z_rand,
            sigma_hit: lf.sigma_hit_m,
            max_beams: lf.max_beams as i64,
            laser_max_range: -1.0,
            alpha1: BOOK_ALPHA[0],
            alpha2: BOOK_ALPHA[1],
            alpha3: BOOK_ALPHA[2],
            alpha4: BOOK_ALPHA[3],
            transform_tolerance: 1.0,
            set_initial_pose: false,
            initial_pose: InitialPoseParam::default(),
            ble_gate: a.gate_threshold,
            ble_gate_hold_s: a.gate_hold_s,
            ble_gate_cooldown_s: a.gate_cooldown_s,
            ble_reinit_fraction: a.reinit_fraction,
            managed: false,
            autostart: true,
        }
    }
}

/// Validated settings derived from [`NodeParams`].
#[derive(Debug, Clone)]
pub struct Settings {
    /// The raw parameters.
    pub params: NodeParams,
    /// The localizer.
    pub method: Method,
    /// The pipeline configuration.
    pub config: LocateConfig,
    /// How models are filled in, and the default model.
    pub calibrate: Calibrate,
    /// The default path-loss model.
    pub default_model: PathLossModel,
    /// `/<robot>/beacon_localization` (or `/beacon_localization`).
    pub namespace: String,
    /// Absolute odometry topic.
    pub odom_topic: String,
    /// Group filter (None: all).
    pub group_id: Option<u32>,
    /// The supervisor's configuration, when `supervise` is on.
    pub supervisor: Option<SupervisorConfig>,
    /// Absolute `amcl_pose` topic.
    pub amcl_pose_topic: String,
    /// Absolute `initialpose` topic.
    pub initialpose_topic: String,
    /// The laser + BLE localizer's settings (`localizer: fused`).
    pub fused: Option<FusedSettings>,
    /// Absolute laser topic.
    pub scan_topic: String,
    /// Absolute map topic.
    pub map_topic: String,
}

/// `localizer: fused`: AMCL, its laser model and what the node adds.
#[derive(Debug, Clone, PartialEq)]
pub struct FusedSettings {
    /// The filter (fused mode; its `initial_pose` from `set_initial_pose`).
    pub config: FusedConfig,
    /// `laser_model_type`.
    pub laser_model: LaserModelKind,
    /// `z_hit`.
    pub z_hit: f64,
    /// `z_rand`.
    pub z_rand: f64,
    /// `sigma_hit`, m.
    pub sigma_hit_m: f64,
    /// `max_beams`.
    pub max_beams: usize,
    /// `laser_max_range`, m; `None`: the first scan's `range_max`.
    pub laser_max_range_m: Option<f64>,
    /// `alpha1`..`alpha4` of the odometry model (Probabilistic Robotics table 5.6, as nav2's `diff`).
    pub odom_alpha: [f64; 4],
    /// `transform_tolerance`, s.
    pub transform_tolerance_s: f64,
}

/// nav2_amcl's start covariance (amcl's `initial_cov_xx`/`yy` 0.25 m^2)
/// as a std, m, for `set_initial_pose`.
pub const INITIAL_SIGMA_XY_M: f64 = 0.5;
/// ... and `initial_cov_aa` ((pi/12)^2 rad^2) as a std, rad.
pub const INITIAL_SIGMA_THETA_RAD: f64 = std::f64::consts::PI / 12.0;

fn bad(name: &'static str, value: impl std::fmt::Display, why: impl Into<String>) -> NodeError {
    NodeError::Param { name, value: value.to_string(), why: why.into() }
}

fn is_ros_name(s: &str) -> bool {
    !s.is_empty()
        && s.split('/').all(|p| {
            !p.is_empty() && !p.starts_with(|c: char| c.is_ascii_digit()) && p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        })
}

impl NodeParams {
    /// Reads the section of `node_name` (or `/**`) from a ROS 2 parameter file.
    pub fn from_yaml_file(path: &Path) -> Result<NodeParams> {
        let text = std::fs::read_to_string(path).map_err(|source| NodeError::Io { path: path.to_path_buf(), source })?;
        NodeParams::from_yaml(&text).map_err(|e| match e {
            NodeError::ParamFile { reason, .. } => NodeError::ParamFile { path: path.display().to_string(), reason },
            other => other,
        })
    }

    /// Parses parameter-file text (see the module docs).
    pub fn from_yaml(text: &str) -> Result<NodeParams> {
        let file_err = |reason: String| NodeError::ParamFile { path: "<text>".into(), reason };
        let doc: serde_yaml_ng::Value = serde_yaml_ng::from_str(text).map_err(|e| file_err(e.to_string()))?;
        let map = doc.as_mapping().ok_or_else(|| file_err("expected `beacon_localization: ros__parameters: ...` at the top".into()))?;
        let mut keys = Vec::new();
        for (k, v) in map {
            let key = k.as_str().unwrap_or("");
            keys.push(key.to_string());
            let matches = key == "/**" || key.trim_start_matches('/').rsplit('/').next() == Some(NODE_NAME);
            if !matches {
                continue;
            }
            let Some(p) = v.get("ros__parameters") else {
                return Err(file_err(format!("`{key}` has no `ros__parameters` section")));
            };
            let params = p.as_mapping().ok_or_else(|| file_err(format!("`{key}.ros__parameters` is not a mapping")))?;
            // One parameter at a time first, so a type error names its parameter.
            for (name, value) in params {
                let mut one = serde_yaml_ng::Mapping::new();
                one.insert(name.clone(), value.clone());
                if let Err(e) = serde_yaml_ng::from_value::<NodeParams>(serde_yaml_ng::Value::Mapping(one)) {
                    let name = name.as_str().unwrap_or("?");
                    return Err(file_err(format!("{key}.ros__parameters.{name}: {e}")));
                }
            }
            return serde_yaml_ng::from_value(p.clone()).map_err(|e| file_err(format!("{key}.ros__parameters: {e}")));
        }
        Err(file_err(format!("no section for node `{NODE_NAME}` or `/**` (found: {})", keys.join(", "))))
    }

    /// The supervisor's configuration from the `supervisor_*` parameters
    /// (checked even when `supervise` is off).
    fn supervisor_config(&self) -> Result<SupervisorConfig> {
        let config = SupervisorConfig {
            gate: self.supervisor_gate,
            hold_s: self.supervisor_hold_s,
            cooldown_s: self.supervisor_cooldown_s,
            max_ble_sigma_m: self.supervisor_max_ble_sigma_m,
            max_age_s: self.supervisor_max_age_s,
            ble_sigma_floor_m: self.supervisor_ble_sigma_floor_m,
            yaw_variance_rad2: self.supervisor_yaw_variance,
            ..SupervisorConfig::default()
        };
        if let Err(e) = config.validate() {
            // The core names its field (`gate`, `hold_s`, ...); say which parameter that is.
            let field = match &e {
                beaconloc::Error::InvalidParameter { name, .. } | beaconloc::Error::NonFinite(name) => *name,
                _ => "",
            };
            let (name, value) = match field {
                "gate" => ("supervisor_gate", self.supervisor_gate),
                "hold_s" => ("supervisor_hold_s", self.supervisor_hold_s),
                "cooldown_s" => ("supervisor_cooldown_s", self.supervisor_cooldown_s),
                "max_ble_sigma_m" => ("supervisor_max_ble_sigma_m", self.supervisor_max_ble_sigma_m),
                "max_age_s" => ("supervisor_max_age_s", self.supervisor_max_age_s),
                "ble_sigma_floor_m" => ("supervisor_ble_sigma_floor_m", self.supervisor_ble_sigma_floor_m),
                _ => ("supervisor_yaw_variance", self.supervisor_yaw_variance),
            };
            return Err(bad(name, value, e.to_string()));
        }
        Ok(config)
    }

    /// Checks every parameter and builds the localizer's configuration.
    pub fn validate(&self) -> Result<Settings> {
        let method: Method = self.method.parse().map_err(|e: beaconloc::Error| bad("method", &self.method, e.to_string()))?;
        let filter: FilterSpec = self.filter.parse().map_err(|e: beaconloc::Error| bad("filter", &self.filter, e.to_string()))?;
        for (name, v) in [
            ("map_frame", &self.map_frame),
            ("odom_frame", &self.odom_frame),
            ("base_frame", &self.base_frame),
        ] {
            if !is_ros_name(v) {
                return Err(bad(name, v, "a frame name: letters, digits, `_`, `/`-separated parts, not starting with a digit"));
            }
        }
        if !self.beacon_frame_prefix.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(bad("beacon_frame_prefix", &self.beacon_frame_prefix, "letters, digits and `_` only"));
        }
        let namespace = if self.robot.is_empty() {
            format!("/{NODE_NAME}")
        } else if is_ros_name(self.robot.trim_matches('/')) {
            format!("/{}/{NODE_NAME}", self.robot.trim_matches('/'))
        } else {
            return Err(bad("robot", &self.robot, "a ROS name: letters, digits, `_`, not starting with a digit"));
        };
        let absolute = |name: &'static str, topic: &str| -> Result<String> {
            let t = if topic.starts_with('/') {
                topic.to_string()
            } else if self.robot.is_empty() {
                format!("/{topic}")
            } else {
                format!("/{}/{topic}", self.robot.trim_matches('/'))
            };
            if is_ros_name(t.trim_start_matches('/')) {
                Ok(t)
            } else {
                Err(bad(name, topic, "a ROS topic name"))
            }
        };
        let odom_topic = absolute("odom_topic", &self.odom_topic)?;
        self.check_odom_source()?;
        let amcl_pose_topic = absolute("amcl_pose_topic", &self.amcl_pose_topic)?;
        let initialpose_topic = absolute("initialpose_topic", &self.initialpose_topic)?;
        let supervisor = self.supervise.then_some(self.supervisor_config()?);
        let group_id = match self.group_id {
            0 => None,
            g if (1..=u32::MAX as i64).contains(&g) => Some(g as u32),
            g => return Err(bad("group_id", g, "0 (every group) or a uint32 group id")),
        };
        let calibrate: Calibrate = self.calibrate.parse().map_err(|e: beaconloc::Error| bad("calibrate", &self.calibrate, e.to_string()))?;
        let default_model = PathLossModel::new(self.rssi_at_1m, self.path_loss_exponent)
            .map_err(|e| bad("rssi_at_1m / path_loss_exponent", format!("{} / {}", self.rssi_at_1m, self.path_loss_exponent), e.to_string()))?;
        let positive = |name: &'static str, v: f64| if v.is_finite() && v > 0.0 { Ok(()) } else { Err(bad(name, v, "must be a positive number")) };
        positive("max_age_s", self.max_age_s)?;
        positive("period_s", self.period_s)?;
        positive("sigma_db", self.sigma_db)?;
        positive("sigma_range_m", self.sigma_range_m)?;
        positive("update_max_interval_s", self.update_max_interval_s)?;
        positive("fallback_sigma_m", self.fallback_sigma_m)?;
        for (name, v) in [
            ("update_min_d", self.update_min_d.unwrap_or(0.0)),
            ("update_min_a", self.update_min_a.unwrap_or(0.0)),
            ("tick_latency_s", self.tick_latency_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(name, v, "must be a non-negative number"));
            }
        }
        if !(1..=10_000_000).contains(&self.particles) {
            return Err(bad("particles", self.particles, "between 1 and 10000000"));
        }
        if self.seed < 0 {
            return Err(bad("seed", self.seed, "a non-negative integer"));
        }
        let kind: MotionKind = self.motion.parse().map_err(|e: beaconloc::Error| bad("motion", &self.motion, e.to_string()))?;
        let alpha = match self.alpha.as_slice() {
            [] => None,
            [a, b, c, d] if [a, b, c, d].iter().all(|x| x.is_finite() && **x >= 0.0) => Some([*a, *b, *c, *d]),
            _ => return Err(bad("alpha", format!("{:?}", self.alpha), "four non-negative numbers alpha1..alpha4, or empty")),
        };
        let likelihood = match self.likelihood.parse().map_err(|e: beaconloc::Error| bad("likelihood", &self.likelihood, e.to_string()))? {
            LikelihoodKind::Rssi => LikelihoodChoice::Rssi { sigma_db: self.sigma_db, outlier_weight: default_likelihood().1 },
            LikelihoodKind::Range => LikelihoodChoice::Range { sigma_m: self.sigma_range_m, sigma_rel: 0.0 },
        };
        let estimate: EstimateKind = self.estimate.parse().map_err(|e: beaconloc::Error| bad("estimate", &self.estimate, e.to_string()))?;
        // The rest at the core's defaults, as `beaconloc locate` leaves it.
        let mut config = LocateConfig { filter, max_age_s: self.max_age_s, period_s: self.period_s, sigma_db: self.sigma_db, ..LocateConfig::default() };
        config.pf.core.n_particles = self.particles as usize;
        config.pf.motion = MotionChoice::new(kind, alpha);
        config.pf.likelihood = likelihood;
        let fused = match self.localizer.as_str() {
            "ble" => None,
            // The fused localizer is the laser localizer: it needs no supervisor.
            "fused" if self.supervise => return Err(bad("supervise", true, "not with `localizer: fused`, which is the laser localizer (`localizer: ble` to supervise another AMCL)")),
            "fused" => Some(self.fused_settings()?),
            other => return Err(bad("localizer", other, "`ble` or `fused`")),
        };
        if fused.is_none() {
            // The gate of the filter that publishes (see the parameter's docs).
            config.pf.gate.min_trans_m = self.update_min_d.unwrap_or(config.pf.gate.min_trans_m);
            config.pf.gate.min_rot_rad = self.update_min_a.unwrap_or(config.pf.gate.min_rot_rad);
        }
        config.pf.gate.max_interval_s = self.update_max_interval_s;
        config.pf.estimate = estimate;
        config.pf.seed = self.seed as u64;
        config.validate().map_err(|e| bad("(pipeline)", "", e.to_string()))?;
        Ok(Settings {
            params: self.clone(),
            method,
            config,
            calibrate,
            default_model,
            namespace,
            odom_topic,
            group_id,
            supervisor,
            amcl_pose_topic,
            initialpose_topic,
            fused,
            scan_topic: absolute("scan_topic", &self.scan_topic)?,
            map_topic: absolute("map_topic", &self.map_topic)?,
        })
    }

    /// `odom_source`: `topic` or `tf`.
    fn check_odom_source(&self) -> Result<()> {
        match self.odom_source.as_str() {
            "topic" | "tf" => Ok(()),
            other => Err(bad("odom_source", other, "`topic` (nav_msgs/Odometry on odom_topic) or `tf` (odom_frame -> base_frame on /tf)")),
        }
    }

    /// The `localizer: fused` parameters, checked.
    fn fused_settings(&self) -> Result<FusedSettings> {
        let count = |name: &'static str, v: i64| usize::try_from(v).ok().filter(|n| (1..=10_000_000).contains(n)).ok_or_else(|| bad(name, v, "between 1 and 10000000"));
        let amcl = AmclConfig {
            min_particles: count("min_particles", self.min_particles)?,
            max_particles: count("max_particles", self.max_particles)?,
            pf_err: self.pf_err,
            pf_z: self.pf_z,
            alpha_slow: self.recovery_alpha_slow,
            alpha_fast: self.recovery_alpha_fast,
            update_min_d_m: self.update_min_d.unwrap_or(AmclConfig::default().update_min_d_m),
            update_min_a_rad: self.update_min_a.unwrap_or(AmclConfig::default().update_min_a_rad),
            ..AmclConfig::default()
        };
        // The core names its field; the parameter names are nav2's.
        let core_name = |e: &beaconloc::Error| match e {
            beaconloc::Error::InvalidParameter { name, .. } | beaconloc::Error::NonFinite(name) => *name,
            _ => "",
        };
        amcl.validate().map_err(|e| {
            let (name, v) = match core_name(&e) {
                "min_particles" | "max_particles" => ("min_particles / max_particles", format!("{} / {}", self.min_particles, self.max_particles)),
                "pf_err" => ("pf_err", self.pf_err.to_string()),
                "pf_z" => ("pf_z", self.pf_z.to_string()),
                "alpha_slow" | "alpha_fast" => ("recovery_alpha_slow / recovery_alpha_fast", format!("{} / {}", self.recovery_alpha_slow, self.recovery_alpha_fast)),
                _ => ("update_min_d / update_min_a", format!("{:?} / {:?}", self.update_min_d, self.update_min_a)),
            };
            bad(name, v, e.to_string())
        })?;
        let initial_pose = match self.set_initial_pose {
            false => None,
            true => {
                let p = self.initial_pose;
                if ![p.x, p.y, p.yaw].iter().all(|v| beaconloc::is_coordinate(*v)) {
                    return Err(bad("initial_pose", format!("{p:?}"), "x, y and yaw finite (x, y within 1e5 m)"));
                }
                Some((Pose2::new(p.x, p.y, p.yaw), INITIAL_SIGMA_XY_M, INITIAL_SIGMA_THETA_RAD))
            }
        };
        let config = FusedConfig {
            amcl,
            gate_threshold: self.ble_gate,
            gate_hold_s: self.ble_gate_hold_s,
            gate_cooldown_s: self.ble_gate_cooldown_s,
            reinit_fraction: self.ble_reinit_fraction,
            initial_pose,
            seed: self.seed as u64,
            ..FusedConfig::default()
        };
        config.validate().map_err(|e| {
            let (name, v) = match core_name(&e) {
                // The disagreement gate's names.
                "threshold" => ("ble_gate", self.ble_gate),
                "hold_s" => ("ble_gate_hold_s", self.ble_gate_hold_s),
                "cooldown_s" => ("ble_gate_cooldown_s", self.ble_gate_cooldown_s),
                _ => ("ble_reinit_fraction", self.ble_reinit_fraction),
            };
            bad(name, v, e.to_string())
        })?;
        let laser_model = match self.laser_model_type.as_str() {
            "likelihood_field" => LaserModelKind::LikelihoodField,
            "beam" => LaserModelKind::Beam,
            other => return Err(bad("laser_model_type", other, "`likelihood_field` or `beam` (likelihood_field_prob is not implemented)")),
        };
        let laser_max_range_m = match self.laser_max_range {
            -1.0 => None,
            r if r.is_finite() && r > 0.0 => Some(r),
            r => return Err(bad("laser_max_range", r, "-1 (each scan's range_max) or a positive range")),
        };
        let max_beams = usize::try_from(self.max_beams).ok().filter(|n| (2..=beaconloc::world::laser::MAX_SPEC_BEAMS).contains(n));
        let max_beams = max_beams.ok_or_else(|| bad("max_beams", self.max_beams, format!("between 2 and {}", beaconloc::world::laser::MAX_SPEC_BEAMS)))?;
        let lf = LikelihoodFieldConfig {
            z_hit: self.z_hit,
            z_rand: self.z_rand,
            sigma_hit_m: self.sigma_hit,
            max_beams,
            laser_max_range_m: laser_max_range_m.unwrap_or(1.0),
            ..LikelihoodFieldConfig::default()
        };
        lf.validate().map_err(|e| bad("z_hit / z_rand / sigma_hit", format!("{} / {} / {}", self.z_hit, self.z_rand, self.sigma_hit), e.to_string()))?;
        let odom_alpha = [self.alpha1, self.alpha2, self.alpha3, self.alpha4];
        beaconloc::pf::BookOdometry::new(odom_alpha).map_err(|e| bad("alpha1..alpha4", format!("{odom_alpha:?}"), e.to_string()))?;
        if !(self.transform_tolerance.is_finite() && self.transform_tolerance >= 0.0) {
            return Err(bad("transform_tolerance", self.transform_tolerance, "a non-negative number of seconds"));
        }
        Ok(FusedSettings {
            config,
            laser_model,
            z_hit: self.z_hit,
            z_rand: self.z_rand,
            sigma_hit_m: self.sigma_hit,
            max_beams,
            laser_max_range_m,
            odom_alpha,
            transform_tolerance_s: self.transform_tolerance,
        })
    }
}

impl Settings {
    /// The name of the `distances/<filter>` topic's last part: the filter's
    /// short label with characters ROS names refuse replaced by `_`.
    pub fn filter_topic(&self) -> String {
        let label: String = self.config.filter.label().chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
        format!("{}/distances/{label}", self.namespace)
    }

    /// The frame of beacon `id`.
    pub fn beacon_frame(&self, id: &str) -> String {
        let clean: String = id.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' }).collect();
        format!("{}{clean}", self.params.beacon_frame_prefix)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_locates_defaults() {
        let s = NodeParams::default().validate().unwrap();
        assert_eq!(s.method, Method::ParticleFilter);
        assert_eq!(s.namespace, "/beacon_localization");
        assert_eq!(s.odom_topic, "/odom");
        assert_eq!(s.filter_topic(), "/beacon_localization/distances/ab");
        assert_eq!(s.config.pf.core.n_particles, 2000);
        // The pipeline is the core's default one: what `beaconloc locate` runs without flags.
        assert_eq!(s.config, LocateConfig::default());
        assert_eq!((s.calibrate, s.default_model), (Calibrate::PerBeacon, PathLossModel::DEFAULT));
    }

    #[test]
    fn choices_parse_through_the_core_and_errors_list_the_valid_names() {
        let p = NodeParams::from_yaml(
            "beacon_localization:\n  ros__parameters:\n    motion: book\n    estimate: near-best\n    likelihood: range\n    calibrate: pooled\n",
        )
        .unwrap();
        let s = p.validate().unwrap();
        assert_eq!(s.config.pf.motion, MotionChoice::Book(beaconloc::pf::motion::BOOK_ALPHA));
        assert_eq!(s.config.pf.estimate, EstimateKind::MeanNearBest { radius_m: beaconloc::pf::estimate::NEAR_BEST_RADIUS_M });
        assert_eq!(s.config.pf.likelihood, LikelihoodChoice::Range { sigma_m: 1.0, sigma_rel: 0.0 });
        assert_eq!(s.calibrate, Calibrate::Pooled);
        for (yaml, name, valid) in [
            ("motion: fast", "motion", "thesis, book"),
            ("estimate: median", "estimate", "mean, best, near-best"),
            ("likelihood: gauss", "likelihood", "rssi, range"),
            ("calibrate: all", "calibrate", "per-beacon, pooled, none"),
        ] {
            let p = NodeParams::from_yaml(&format!("beacon_localization:\n  ros__parameters:\n    {yaml}\n")).unwrap();
            let e = p.validate().unwrap_err().to_string();
            assert!(e.contains(&format!("parameter `{name}`")) && e.contains(valid), "{yaml}: {e}");
        }
    }

    #[test]
    fn radio_map_file_is_a_parameter_and_empty_by_default() {
        assert_eq!(NodeParams::default().radio_map_file, "");
        let p = NodeParams::from_yaml("beacon_localization:\n  ros__parameters:\n    radio_map_file: /maps/radiomap.csv\n").unwrap();
        assert_eq!(p.radio_map_file, "/maps/radiomap.csv");
        assert!(NodeParams::from_yaml("beacon_localization:\n  ros__parameters:\n    radio_map_file: 3\n").is_err());
    }

    #[test]
    fn reads_the_ros2_parameter_file_format() {
        let p = NodeParams::from_yaml(
            "other_node:\n  ros__parameters:\n    x: 1\n/robot1/beacon_localization:\n  ros__parameters:\n    robot: robot1\n    method: trilat-gn\n    filter: ma5\n    particles: 500\n    alpha: [0.1, 0.1, 0.1, 0.1]\n",
        )
        .unwrap();
        assert_eq!((p.method.as_str(), p.filter.as_str(), p.particles), ("trilat-gn", "ma5", 500));
        let s = p.validate().unwrap();
        assert_eq!(s.namespace, "/robot1/beacon_localization");
        assert_eq!(s.odom_topic, "/robot1/odom");
        assert_eq!(s.config.pf.motion, MotionChoice::Thesis([0.1; 4]));
        assert_eq!(s.beacon_frame("C4:7C:8D:6A:12:34"), "beacon_C4_7C_8D_6A_12_34");
    }

    #[test]
    fn supervisor_parameters() {
        let s = NodeParams::default().validate().unwrap();
        assert_eq!((s.supervisor.as_ref(), s.amcl_pose_topic.as_str(), s.initialpose_topic.as_str()), (None, "/amcl_pose", "/initialpose"));
        let p = NodeParams::from_yaml(
            "beacon_localization:\n  ros__parameters:\n    robot: r1\n    supervise: true\n    amcl_pose_topic: amcl_pose\n    supervisor_hold_s: 5.0\n",
        )
        .unwrap();
        let s = p.validate().unwrap();
        let c = s.supervisor.unwrap();
        assert_eq!((c.hold_s, c.gate, c.cooldown_s), (5.0, 3.0, 10.0));
        assert_eq!((s.amcl_pose_topic.as_str(), s.initialpose_topic.as_str()), ("/r1/amcl_pose", "/initialpose"));
    }

    #[test]
    fn fused_parameters_take_nav2_amcl_names_and_defaults() {
        let s = NodeParams::from_yaml("beacon_localization:\n  ros__parameters:\n    localizer: fused\n").unwrap().validate().unwrap();
        let f = s.fused.unwrap();
        // nav2_amcl's defaults, recovery on; the BLE filter's gate untouched.
        assert_eq!((f.config.amcl.min_particles, f.config.amcl.max_particles, f.config.amcl.update_min_d_m, f.config.amcl.update_min_a_rad), (500, 2000, 0.25, 0.2));
        assert_eq!((f.config.amcl.alpha_slow, f.config.amcl.alpha_fast), (0.001, 0.1));
        assert_eq!((f.laser_model, f.max_beams, f.laser_max_range_m, f.transform_tolerance_s), (LaserModelKind::LikelihoodField, 60, None, 1.0));
        assert_eq!(f.config.initial_pose, None);
        assert_eq!(s.config.pf.gate, LocateConfig::default().pf.gate);
        assert_eq!((s.scan_topic.as_str(), s.map_topic.as_str()), ("/scan", "/map"));
        let p = NodeParams::from_yaml(
            "beacon_localization:\n  ros__parameters:\n    robot: r1\n    localizer: fused\n    update_min_d: 0.1\n    set_initial_pose: true\n    initial_pose: {x: 1.0, y: 2.0, yaw: 0.5}\n    laser_model_type: beam\n",
        )
        .unwrap();
        let s = p.validate().unwrap();
        let f = s.fused.unwrap();
        assert_eq!(f.config.amcl.update_min_d_m, 0.1);
        assert_eq!(s.config.pf.gate, LocateConfig::default().pf.gate);
        assert_eq!(f.config.initial_pose, Some((Pose2::new(1.0, 2.0, 0.5), INITIAL_SIGMA_XY_M, INITIAL_SIGMA_THETA_RAD)));
        assert_eq!((f.laser_model, s.scan_topic.as_str()), (LaserModelKind::Beam, "/r1/scan"));
        // Without fused, update_min_d is the BLE filter's gate.
        let s = NodeParams::from_yaml("beacon_localization:\n  ros__parameters:\n    update_min_d: 0.1\n").unwrap().validate().unwrap();
        assert_eq!((s.config.pf.gate.min_trans_m, s.fused.is_none()), (0.1, true));
    }

    #[test]
    fn parameters_are_listed_flattened_and_only_live_ones_may_change() {
        let p = NodeParams::default();
        let all = p.as_parameters();
        assert!(all.contains(&("initial_pose.x".to_string(), ParamValue::Double(0.0))));
        assert!(all.contains(&("localizer".to_string(), ParamValue::Str("ble".into()))));
        assert!(all.contains(&("update_min_d".to_string(), ParamValue::NotSet)));
        assert!(all.contains(&("alpha".to_string(), ParamValue::DoubleArray(vec![]))));
        assert_eq!(all.len(), all.iter().map(|(n, _)| n).collect::<std::collections::BTreeSet<_>>().len(), "names are unique");
        assert!(p.check_live("transform_tolerance", &ParamValue::Double(0.5)).is_ok());
        assert!(p.check_live("group_id", &ParamValue::Integer(7)).is_ok());
        // The value it has: nothing changes, so nothing is refused.
        assert!(p.check_live("max_particles", &ParamValue::Integer(2000)).is_ok());
        let e = p.check_live("max_particles", &ParamValue::Integer(100)).unwrap_err();
        assert!(e.contains("restart") && e.contains("publish_tf"), "{e}");
        assert!(p.check_live("publish_tf", &ParamValue::Str("yes".into())).unwrap_err().contains("bool"));
        assert!(p.check_live("tick_latency_s", &ParamValue::Double(-1.0)).unwrap_err().contains("tick_latency_s"));
        assert!(p.check_live("group_id", &ParamValue::Integer(-3)).is_err());
        assert!(p.check_live("no_such", &ParamValue::Bool(true)).unwrap_err().contains("no parameter"));
        let mut q = p.clone();
        q.apply("tick_latency_s", &ParamValue::Integer(1)).unwrap();
        assert_eq!(q.tick_latency_s, 1.0);
    }

    #[test]
    fn errors_name_the_parameter() {
        let e = NodeParams::from_yaml("/**:\n  ros__parameters:\n    partcles: 5\n").unwrap_err().to_string();
        assert!(e.contains("unknown field `partcles`"), "{e}");
        let e = NodeParams::from_yaml("/**:\n  ros__parameters:\n    particles: many\n").unwrap_err().to_string();
        assert!(e.contains("particles"), "{e}");
        let e = NodeParams::from_yaml("nav2:\n  ros__parameters: {}\n").unwrap_err().to_string();
        assert!(e.contains("no section for node `beacon_localization`") && e.contains("nav2"), "{e}");
        for (yaml, name) in [
            ("method: pff", "method"),
            ("filter: alpha-beta:2:0.1", "filter"),
            ("max_age_s: -1.0", "max_age_s"),
            ("particles: 0", "particles"),
            ("group_id: -3", "group_id"),
            ("map_frame: '1map'", "map_frame"),
            ("alpha: [0.1, 0.2]", "alpha"),
            ("motion: fast", "motion"),
            ("path_loss_exponent: -2.0", "path_loss_exponent"),
            ("period_s: .nan", "period_s"),
            ("supervisor_gate: -1.0", "supervisor_gate"),
            ("supervisor_hold_s: .nan", "supervisor_hold_s"),
            ("supervisor_yaw_variance: 0.0", "supervisor_yaw_variance"),
            ("amcl_pose_topic: 'a b'", "amcl_pose_topic"),
        ] {
            let p = NodeParams::from_yaml(&format!("beacon_localization:\n  ros__parameters:\n    {yaml}\n")).unwrap();
            let e = p.validate().unwrap_err().to_string();
            assert!(e.contains(name), "{yaml}: {e}");
        }
    }
}
