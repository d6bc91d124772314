//! The node's loop: inputs (a replayed scenario, or live subscriptions)
//! into [`NodeCore`], its messages out to every [`Sink`] (DDS publishers,
//! an MCAP recording, the Foxglove server, a test's memory).
//!
//! Requires a [`NodeCore`]. Replay feeds the samples in exactly the order
//! `beaconloc::pipeline::locate` does ([`beaconloc::pipeline::merge`]: every RSSI
//! sample at or before an odometry sample first, then the odometry, then
//! the rest; then the clock to the last sample), so the poses are the offline command's, bit for
//! bit. `speed` paces the replay against the wall clock (1 = real time;
//! 0 = as fast as possible).
//!
//! Topics and QoS (what [`TopicNames`] and the DDS node use):
//!
//! | topic | type | QoS |
//! |---|---|---|
//! | `<ns>/location_tag` | `beaconloc_msgs/LocationTag` | in: best effort, keep last 100 (matches reliable and best-effort publishers); out (replay): reliable, keep last 100 |
//! | `<odom_topic>` (default `/odom`) | `nav_msgs/Odometry` | in: best effort, keep last 50 |
//! | `<ns>/bl_pose` | `geometry_msgs/PoseWithCovarianceStamped` | reliable, volatile, keep last 10 |
//! | `<ns>/particle_cloud` | `geometry_msgs/PoseArray` | reliable, volatile, keep last 1 |
//! | `<ns>/distances/<filter>` | `beaconloc_msgs/BeaconDistances` | reliable, volatile, keep last 10 |
//! | `/tf` | `tf2_msgs/TFMessage` | reliable, volatile, keep last 100 (tf2's) |
//! | `/tf_static` | `tf2_msgs/TFMessage` | reliable, transient local, keep last 1 (tf2's static) |
//! | `<ns>/markers` | `visualization_msgs/MarkerArray` | reliable, transient local, keep last 1 |
//! | `<ns>/beacons` | `beaconloc_msgs/BeaconMap` | reliable, transient local, keep last 1 |
//! | `/map` | `nav_msgs/OccupancyGrid` (when there is a map.yaml) | reliable, transient local, keep last 1 |
//! | `<amcl_pose_topic>` (default `/amcl_pose`; `supervise` on) | `geometry_msgs/PoseWithCovarianceStamped` | in: best effort, keep last 10 (matches nav2_amcl's reliable transient-local publisher) |
//! | `<initialpose_topic>` (default `/initialpose`; `supervise` on) | `geometry_msgs/PoseWithCovarianceStamped` | reliable, volatile, keep last 10 (nav2_amcl subscribes with the system default: reliable, volatile) |
//!
//! `<ns>` is `/<robot>/beacon_localization`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use beaconloc::pipeline::merge::{merge, Event};
use beaconloc::{PoseEstimate, Scenario};
use beaconloc_bag::msg::beaconloc_msgs::{BeaconDistances, BeaconMap, LocationTag};
use beaconloc_bag::msg::geometry_msgs::{PoseArray, PoseWithCovarianceStamped};
use beaconloc_bag::msg::nav2_msgs::ParticleCloud;
use beaconloc_bag::msg::nav_msgs::{OccupancyGrid, Odometry};
use beaconloc_bag::msg::sensor_msgs::LaserScan;
use beaconloc_bag::msg::tf2_msgs::TFMessage;
use beaconloc_bag::msg::visualization_msgs::MarkerArray;
use beaconloc_bag::msg::RosMessage;

use crate::core::NodeCore;
use crate::error::Result;
use crate::params::Settings;

/// One outgoing message.
#[derive(Debug, Clone, PartialEq)]
pub enum Out {
    /// `bl_pose`.
    Pose(Box<PoseWithCovarianceStamped>),
    /// `particle_cloud`.
    Particles(PoseArray),
    /// `/tf`.
    Tf(TFMessage),
    /// `/tf_static`.
    TfStatic(TFMessage),
    /// `distances/<filter>`.
    Distances(BeaconDistances),
    /// `markers`.
    Markers(MarkerArray),
    /// `beacons`.
    Beacons(BeaconMap),
    /// `/map`.
    Map(Box<OccupancyGrid>),
    /// `location_tag` (replay only: the node stands in for beacon_listener).
    Tag(LocationTag),
    /// `initialpose` (supervisor: re-initialize AMCL at the BLE fix).
    InitialPose(Box<PoseWithCovarianceStamped>),
    /// `amcl_pose` (`localizer: fused`).
    AmclPose(Box<PoseWithCovarianceStamped>),
    /// `particle_cloud` (`localizer: fused`).
    ParticleCloud(Box<ParticleCloud>),
    /// `particlecloud` (`localizer: fused`).
    AmclPoses(PoseArray),
}

impl Out {
    /// The message's ROS 2 type name.
    pub fn type_name(&self) -> &'static str {
        match self {
            Out::Pose(_) => PoseWithCovarianceStamped::TYPE_NAME,
            Out::Particles(_) => PoseArray::TYPE_NAME,
            Out::Tf(_) | Out::TfStatic(_) => TFMessage::TYPE_NAME,
            Out::Distances(_) => BeaconDistances::TYPE_NAME,
            Out::Markers(_) => MarkerArray::TYPE_NAME,
            Out::Beacons(_) => BeaconMap::TYPE_NAME,
            Out::Map(_) => OccupancyGrid::TYPE_NAME,
            Out::Tag(_) => LocationTag::TYPE_NAME,
            Out::InitialPose(_) | Out::AmclPose(_) => PoseWithCovarianceStamped::TYPE_NAME,
            Out::ParticleCloud(_) => ParticleCloud::TYPE_NAME,
            Out::AmclPoses(_) => PoseArray::TYPE_NAME,
        }
    }

    /// Its topic.
    pub fn topic<'a>(&self, t: &'a TopicNames) -> &'a str {
        match self {
            Out::Pose(_) => &t.pose,
            Out::Particles(_) => &t.particles,
            Out::Tf(_) => &t.tf,
            Out::TfStatic(_) => &t.tf_static,
            Out::Distances(_) => &t.distances,
            Out::Markers(_) => &t.markers,
            Out::Beacons(_) => &t.beacons,
            Out::Map(_) => &t.map,
            Out::Tag(_) => &t.location_tag,
            Out::InitialPose(_) => &t.initialpose,
            Out::AmclPose(_) => &t.amcl_pose,
            Out::ParticleCloud(_) => &t.amcl_cloud,
            Out::AmclPoses(_) => &t.amcl_poses,
        }
    }

    /// CDR bytes with the encapsulation header.
    pub fn to_cdr(&self) -> Result<Vec<u8>> {
        use beaconloc_bag::cdr::encode;
        Ok(match self {
            Out::Pose(m) => encode(m.as_ref())?,
            Out::Particles(m) => encode(m)?,
            Out::Tf(m) | Out::TfStatic(m) => encode(m)?,
            Out::Distances(m) => encode(m)?,
            Out::Markers(m) => encode(m)?,
            Out::Beacons(m) => encode(m)?,
            Out::Map(m) => encode(m.as_ref())?,
            Out::Tag(m) => encode(m)?,
            Out::InitialPose(m) | Out::AmclPose(m) => encode(m.as_ref())?,
            Out::ParticleCloud(m) => encode(m.as_ref())?,
            Out::AmclPoses(m) => encode(m)?,
        })
    }
}

/// Absolute topic names of a node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicNames {
    /// `<ns>/bl_pose`.
    pub pose: String,
    /// `<ns>/particle_cloud`.
    pub particles: String,
    /// `/tf`.
    pub tf: String,
    /// `/tf_static`.
    pub tf_static: String,
    /// `<ns>/distances/<filter>`.
    pub distances: String,
    /// `<ns>/markers`.
    pub markers: String,
    /// `<ns>/beacons`.
    pub beacons: String,
    /// `<ns>/location_tag`.
    pub location_tag: String,
    /// `/map`.
    pub map: String,
    /// The odometry topic.
    pub odom: String,
    /// The supervised localizer's pose (`/amcl_pose`).
    pub amcl_pose: String,
    /// Re-initializations (`/initialpose`).
    pub initialpose: String,
    /// The fused localizer's `particle_cloud` (`nav2_msgs/ParticleCloud`).
    pub amcl_cloud: String,
    /// ... and `particlecloud` (`geometry_msgs/PoseArray`).
    pub amcl_poses: String,
    /// The laser (`/scan`).
    pub scan: String,
    /// The simulated clock (`/clock`).
    pub clock: String,
}

impl TopicNames {
    /// The names for these settings.
    pub fn new(s: &Settings) -> TopicNames {
        let ns = &s.namespace;
        TopicNames {
            pose: format!("{ns}/bl_pose"),
            particles: format!("{ns}/particle_cloud"),
            tf: "/tf".into(),
            tf_static: "/tf_static".into(),
            distances: s.filter_topic(),
            markers: format!("{ns}/markers"),
            beacons: format!("{ns}/beacons"),
            location_tag: format!("{ns}/location_tag"),
            map: s.map_topic.clone(),
            odom: s.odom_topic.clone(),
            amcl_pose: s.amcl_pose_topic.clone(),
            initialpose: s.initialpose_topic.clone(),
            amcl_cloud: robot_topic(s, "particle_cloud"),
            amcl_poses: robot_topic(s, "particlecloud"),
            scan: s.scan_topic.clone(),
            clock: "/clock".into(),
        }
    }
}

/// `/<robot>/<name>`, or `/<name>` without a robot name.
fn robot_topic(s: &Settings, name: &str) -> String {
    match s.params.robot.trim_matches('/') {
        "" => format!("/{name}"),
        r => format!("/{r}/{name}"),
    }
}

/// Where the node's messages go. One required method.
pub trait Sink {
    /// Publishes `out` on `topic`.
    fn send(&mut self, topic: &str, out: &Out) -> Result<()>;
}

/// A sink that keeps every message (tests, and `--dry-run` style use).
#[derive(Debug, Default)]
pub struct MemorySink {
    /// (topic, message) in publishing order.
    pub messages: Vec<(String, Out)>,
}

impl Sink for MemorySink {
    fn send(&mut self, topic: &str, out: &Out) -> Result<()> {
        self.messages.push((topic.to_string(), out.clone()));
        Ok(())
    }
}

/// A sink that records to an MCAP bag (ROS 2 profile), log time = header stamp.
pub struct McapSink {
    rec: beaconloc_bag::write::McapRecorder<std::io::BufWriter<std::fs::File>>,
}

impl McapSink {
    /// Creates the file.
    pub fn create(path: &std::path::Path) -> Result<McapSink> {
        Ok(McapSink { rec: beaconloc_bag::write::McapRecorder::create_in_place(path)? })
    }

    /// Writes the index and closes the file.
    pub fn finish(self) -> Result<()> {
        Ok(self.rec.finish()?)
    }
}

fn stamp_ns(out: &Out) -> u64 {
    let t = match out {
        Out::Pose(m) => m.header.stamp,
        Out::Particles(m) => m.header.stamp,
        Out::Tf(m) | Out::TfStatic(m) => m.transforms.first().map(|t| t.header.stamp).unwrap_or_default(),
        Out::Distances(m) => m.header.stamp,
        Out::Markers(m) => m.markers.first().map(|k| k.header.stamp).unwrap_or_default(),
        Out::Beacons(m) => m.header.stamp,
        Out::Map(m) => m.header.stamp,
        Out::Tag(m) => m.header.stamp,
        Out::InitialPose(m) | Out::AmclPose(m) => m.header.stamp,
        Out::ParticleCloud(m) => m.header.stamp,
        Out::AmclPoses(m) => m.header.stamp,
    };
    u64::try_from(t.as_nanos()).unwrap_or(0)
}

impl Sink for McapSink {
    fn send(&mut self, topic: &str, out: &Out) -> Result<()> {
        Ok(self.rec.write_cdr(topic, out.type_name(), stamp_ns(out), &out.to_cdr()?)?)
    }
}

/// A request to the running node (a service call, a parameter set).
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// `reinitialize_global_localization` (std_srvs/Empty): the fused
    /// localizer restarts uniformly over free space.
    ReinitializeGlobal,
    /// `request_nomotion_update` (std_srvs/Empty): the next scan updates
    /// the fused localizer even without motion.
    NomotionUpdate,
    /// `set_initial_pose` (nav2_msgs/SetInitialPose): as an `/initialpose`.
    SetInitialPose(Box<PoseWithCovarianceStamped>),
    /// A parameter set through the parameter services, already accepted
    /// by [`crate::params::NodeParams::check_live`].
    SetParameter(String, crate::params::ParamValue),
    /// A lifecycle transition the node's [`crate::lifecycle::Lifecycle`]
    /// took (managed nodes): its effect on the loop.
    Lifecycle(crate::lifecycle::Transition),
}

/// Live input: whatever arrived since the last call.
pub trait Source {
    /// Appends the advertisements and odometry received since the last call.
    fn poll(&mut self, tags: &mut Vec<LocationTag>, odom: &mut Vec<Odometry>) -> Result<()>;

    /// Appends the `/initialpose` messages received since the last call
    /// (none by default).
    fn poll_initial_poses(&mut self, _poses: &mut Vec<PoseWithCovarianceStamped>) -> Result<()> {
        Ok(())
    }

    /// Appends the scans, maps and static transforms received since the
    /// last call (`localizer: fused`; none by default).
    fn poll_fused(&mut self, _scans: &mut Vec<LaserScan>, _maps: &mut Vec<OccupancyGrid>, _tf_static: &mut Vec<TFMessage>) -> Result<()> {
        Ok(())
    }

    /// Appends the commands received since the last call (none by default).
    fn poll_commands(&mut self, _commands: &mut Vec<Command>) -> Result<()> {
        Ok(())
    }

    /// The latest `/clock` time, s (`use_sim_time`; `None` before the
    /// first, and always without sim time).
    fn sim_time(&mut self) -> Option<f64> {
        None
    }

    /// Whether the advertisements are the node's own (its scanner's), to
    /// be published on `location_tag` for other nodes; those of the ROS
    /// graph (the default) are not published again.
    fn publishes_tags(&self) -> bool {
        false
    }
}

/// The supervised localizer's poses (`amcl_pose`), live in replay and
/// live runs alike. One required method.
pub trait AmclSource {
    /// Appends the poses received since the last call.
    fn poll_amcl(&mut self, poses: &mut Vec<PoseWithCovarianceStamped>) -> Result<()>;
}

/// A live input waiting in the reorder buffer of [`Node::live`].
enum Ev {
    Tag(LocationTag),
    Odom(Box<Odometry>),
    Scan(Box<LaserScan>),
}

impl NodeCore {
    /// Feeds one input of the reorder buffer; a scan's fused pose goes to `amcl`.
    fn push_input(&mut self, ev: Ev, out: &mut Vec<PoseEstimate>, amcl: &mut Vec<PoseEstimate>) {
        match ev {
            Ev::Tag(t) => self.push_tag(&t, out),
            Ev::Odom(o) => self.push_odometry(&o, out),
            Ev::Scan(m) => amcl.extend(self.push_scan(&m)),
        }
    }
}

/// Most inputs held in [`Node::live`]'s reorder buffer (a second of a
/// thousand beacons at 10 Hz is 10000).
const MAX_PENDING: usize = 100_000;

/// What a run did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunReport {
    /// Messages sent, per topic.
    pub sent: std::collections::BTreeMap<String, usize>,
    /// Estimates made.
    pub pose_count: usize,
    /// The estimates, in order, when [`Node::keeping_poses`] asked for
    /// them (a node running for days keeps none: memory stays flat).
    pub poses: Vec<PoseEstimate>,
    /// Fused localizer updates (`amcl_pose` messages).
    pub amcl_count: usize,
    /// Commands applied: service calls and parameter sets (refused sets
    /// never reach the node: the parameter service answers them).
    pub commands: usize,
    /// Inputs dropped while a managed node was not active.
    pub inactive_inputs: usize,
    /// ... of which parameter sets the node could not apply (the reasons
    /// on stderr; the services' check passed, so none is expected).
    pub failed_commands: usize,
    /// ... their poses, as `poses`.
    pub amcl_poses: Vec<PoseEstimate>,
}

/// The node: its core, topic names and sinks.
pub struct Node<'a> {
    core: NodeCore,
    topics: TopicNames,
    sinks: Vec<&'a mut dyn Sink>,
    report: RunReport,
    amcl: Option<&'a mut dyn AmclSource>,
    amcl_buf: Vec<PoseWithCovarianceStamped>,
    keep_poses: bool,
    /// Processing and publishing (a managed node outside `active`: neither).
    active: bool,
    /// A lifecycle shutdown ended the run.
    finished: bool,
}

impl<'a> Node<'a> {
    /// A node publishing to `sinks`.
    pub fn new(core: NodeCore, sinks: Vec<&'a mut dyn Sink>) -> Node<'a> {
        let topics = TopicNames::new(core.settings());
        Node { core, topics, sinks, report: RunReport::default(), amcl: None, amcl_buf: Vec::new(), keep_poses: false, active: true, finished: false }
    }

    /// A managed node that starts unconfigured: nothing processed or
    /// published until a lifecycle activate ([`Command::Lifecycle`]).
    pub fn starting_inactive(mut self) -> Node<'a> {
        self.active = false;
        self
    }

    /// Keeps every estimate in [`RunReport::poses`] (for tests and short
    /// replays; off by default, so that a long run's memory stays flat).
    pub fn keeping_poses(mut self) -> Node<'a> {
        self.keep_poses = true;
        self
    }

    /// Reads `amcl_pose` from `source` during the run, for the supervisor
    /// (which the `supervise` parameter turns on).
    pub fn with_amcl_source(mut self, source: &'a mut dyn AmclSource) -> Node<'a> {
        self.amcl = Some(source);
        self
    }

    fn poll_amcl(&mut self) -> Result<()> {
        if let Some(src) = self.amcl.as_mut() {
            src.poll_amcl(&mut self.amcl_buf)?;
            for m in self.amcl_buf.drain(..) {
                self.core.push_amcl_pose(&m);
            }
        }
        Ok(())
    }

    /// The core.
    pub fn core(&self) -> &NodeCore {
        &self.core
    }

    /// The topic names.
    pub fn topics(&self) -> &TopicNames {
        &self.topics
    }

    /// Ends the run, giving what it did.
    pub fn into_report(self) -> RunReport {
        self.report
    }

    fn send(&mut self, out: Out) -> Result<()> {
        if !self.active {
            // A managed node publishes nothing outside `active` (nav2's rule).
            return Ok(());
        }
        let topic = out.topic(&self.topics).to_string();
        for s in self.sinks.iter_mut() {
            s.send(&topic, &out)?;
        }
        *self.report.sent.entry(topic).or_default() += 1;
        Ok(())
    }

    /// Publishes the beacon frames, markers and map (at start, and again
    /// now and then for late subscribers of volatile transports).
    pub fn publish_static(&mut self, t_s: f64) -> Result<()> {
        self.send(Out::TfStatic(self.core.beacons_tf(t_s)))?;
        self.send(Out::Markers(self.core.markers(t_s)))?;
        self.send(Out::Beacons(self.core.beacon_map(t_s)))?;
        if let Some(m) = self.core.map_msg(t_s) {
            self.send(Out::Map(Box::new(m)))?;
        }
        Ok(())
    }

    fn publish_estimates(&mut self, est: &mut Vec<PoseEstimate>) -> Result<()> {
        for e in est.drain(..) {
            self.send(Out::Pose(Box::new(self.core.pose_msg(&e))))?;
            if self.core.settings().params.publish_tf {
                if let Some(tf) = self.core.tf_msg(&e) {
                    self.send(Out::Tf(tf))?;
                }
            }
            if let Some(cloud) = self.core.particles_msg(e.t_s) {
                self.send(Out::Particles(cloud))?;
            }
            if let Some(init) = self.core.supervise(&e) {
                self.send(Out::InitialPose(Box::new(init)))?;
            }
            self.report.pose_count += 1;
            if self.keep_poses {
                self.report.poses.push(e);
            }
        }
        Ok(())
    }

    /// The fused localizer's updates: `amcl_pose`, map -> odom (with
    /// `publish_tf`), the particle clouds.
    fn publish_amcl(&mut self, est: &mut Vec<PoseEstimate>) -> Result<()> {
        for e in est.drain(..) {
            let Some(f) = self.core.fused() else { continue };
            let pose = f.amcl_pose_msg(&e);
            let tf = f.tf_msg(&e).filter(|_| self.core.settings().params.publish_tf);
            let clouds = f.cloud_msgs(e.t_s);
            self.send(Out::AmclPose(Box::new(pose)))?;
            if let Some(tf) = tf {
                self.send(Out::Tf(tf))?;
            }
            if let Some((cloud, poses)) = clouds {
                self.send(Out::ParticleCloud(Box::new(cloud)))?;
                self.send(Out::AmclPoses(poses))?;
            }
            self.report.amcl_count += 1;
            if self.keep_poses {
                self.report.amcl_poses.push(e);
            }
        }
        Ok(())
    }

    /// The replayed scans as messages, in frames whose mounts go out on
    /// `/tf_static` and into the fused localizer.
    fn replay_scans(&mut self, s: &Scenario, t0: f64) -> Result<Vec<LaserScan>> {
        if self.core.fused().is_none() || s.scans.is_empty() {
            return Ok(Vec::new());
        }
        let base = self.core.settings().params.base_frame.clone();
        let (mounts, frames) = beaconloc_bag::laser::mount_frames(&s.scans, &base, beaconloc_bag::msg::builtin_interfaces::Time::from_secs_f64(t0)?);
        let tf = TFMessage { transforms: mounts };
        if let Some(f) = self.core.fused_mut() {
            f.push_tf_static(&tf);
        }
        if !tf.transforms.is_empty() {
            self.send(Out::TfStatic(tf))?;
        }
        s.scans.iter().zip(&frames).map(|(sc, frame)| Ok(beaconloc_bag::laser::laser_scan_msg(sc, frame)?)).collect()
    }

    /// Replays a scenario (see the module docs). Stops early when `stop` is set.
    pub fn replay(&mut self, s: &Scenario, speed: f64, stop: &AtomicBool) -> Result<()> {
        let Some(t0) = s.rssi.first().map(|r| r.t_s) else { return Ok(()) };
        let t_last = s.rssi.last().map_or(t0, |r| r.t_s);
        let start = Instant::now();
        let pace = |t: f64| {
            if speed > 0.0 {
                let due = Duration::from_secs_f64(((t - t0) / speed).max(0.0));
                if let Some(wait) = due.checked_sub(start.elapsed()) {
                    std::thread::sleep(wait);
                }
            }
        };
        self.publish_static(t0)?;
        // Fused: every scan goes in after the samples at or before its time (as `mcl`).
        let scans = self.replay_scans(s, t0)?;
        let mut scans = scans.iter().peekable();
        let mut amcl = Vec::new();
        let period = self.core.settings().config.period_s;
        let mut next_distances = t0.floor() + period;
        let mut est = Vec::new();
        let mut last_static = Instant::now();
        for ev in merge(&s.rssi, &s.odom) {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            let t = ev.t_s();
            pace(t);
            self.poll_amcl()?;
            while let Some(sc) = scans.next_if(|sc| sc.header.stamp.as_secs_f64() < t) {
                amcl.extend(self.core.push_scan(sc));
                self.publish_amcl(&mut amcl)?;
            }
            if speed > 0.0 && last_static.elapsed() >= Duration::from_secs(2) {
                // For late subscribers of volatile transports (Foxglove).
                last_static = Instant::now();
                self.publish_static(t)?;
            }
            while t >= next_distances {
                self.send(Out::Distances(self.core.distances_msg(next_distances)))?;
                next_distances += period;
            }
            match ev {
                Event::Rssi(r) => {
                    let tag = beaconloc_bag::convert::location_tag_msg(&r, self.core.beacons(), &self.core.settings().params.base_frame)?;
                    self.send(Out::Tag(tag))?;
                    self.core.push_rssi(r, &mut est);
                }
                Event::Odom(o) => {
                    self.send(Out::Tf(self.core.odom_tf(&o)))?;
                    self.core.push_odom(o, &mut est);
                }
            }
            self.publish_estimates(&mut est)?;
        }
        for sc in scans {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            amcl.extend(self.core.push_scan(sc));
            self.publish_amcl(&mut amcl)?;
        }
        self.core.advance(t_last, &mut est);
        self.publish_estimates(&mut est)
    }

    /// Received maps and static transforms into the fused localizer.
    fn take_latched(&mut self, maps: &mut Vec<OccupancyGrid>, tf_static: &mut Vec<TFMessage>) {
        let Some(f) = self.core.fused_mut() else {
            maps.clear();
            tf_static.clear();
            return;
        };
        for m in maps.drain(..) {
            f.push_map(&m);
        }
        for m in tf_static.drain(..) {
            f.push_tf_static(&m);
        }
    }

    /// Applies a command when it arrives.
    fn apply(&mut self, c: Command) {
        self.report.commands += 1;
        match c {
            Command::ReinitializeGlobal => {
                if let Some(f) = self.core.fused_mut() {
                    f.reinitialize_global();
                }
            }
            Command::NomotionUpdate => {
                if let Some(f) = self.core.fused_mut() {
                    f.request_nomotion_update();
                }
            }
            Command::SetInitialPose(m) => {
                self.core.push_initial_pose(&m);
            }
            Command::SetParameter(name, value) => {
                if let Err(e) = self.core.set_parameter(&name, &value) {
                    self.report.failed_commands += 1;
                    eprintln!("parameter {name}: {e}");
                }
            }
            Command::Lifecycle(t) => {
                use crate::lifecycle::Transition;
                eprintln!("lifecycle: {}", t.label());
                match t {
                    // The localizer was built at start (a bad parameter or map stops the node before it joins DDS).
                    Transition::Configure => {}
                    Transition::Activate => {
                        self.active = true;
                        let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64());
                        if let Err(e) = self.publish_static(now) {
                            eprintln!("lifecycle: publishing the static messages: {e}");
                        }
                    }
                    Transition::Deactivate => self.active = false,
                    Transition::Cleanup => {
                        if let Err(e) = self.core.reset() {
                            self.report.failed_commands += 1;
                            eprintln!("lifecycle: cleanup: {e}");
                        }
                    }
                    Transition::Shutdown => {
                        self.active = false;
                        self.finished = true;
                    }
                }
            }
        }
    }

    /// Runs on live input until `stop` is set or `duration` passes. The
    /// clock is the wall clock (seconds since the epoch, as ROS stamps
    /// are) held back by `tick_latency_s`; inputs wait in a reorder buffer
    /// until the clock reaches their stamp and go in in stamp order
    /// (advertisements before odometry at equal stamps), as offline: an
    /// advertisement from the node's own scanner stamped just after an
    /// odometry message still on its way through DDS goes in after it.
    /// Samples arriving later than `tick_latency_s` go in as they come.
    pub fn live(&mut self, source: &mut dyn Source, stop: &AtomicBool, duration: Option<Duration>) -> Result<()> {
        let start = Instant::now();
        let wall = || std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64());
        let sim = self.core.settings().params.use_sim_time;
        let period = Duration::from_secs_f64(self.core.settings().config.period_s);
        // With sim time the node's clock is /clock's (none yet: nothing is due).
        let clock = |src: &mut dyn Source| if sim { src.sim_time() } else { Some(wall()) };
        self.publish_static(clock(source).unwrap_or(0.0))?;
        let mut last_static = Instant::now();
        let mut last_distances = Instant::now();
        let (mut tags, mut odom) = (Vec::new(), Vec::new());
        let mut est = Vec::new();
        let mut pending: Vec<(i64, u8, Ev)> = Vec::new();
        let mut initial = Vec::new();
        let (mut scans, mut maps, mut tf_static, mut amcl) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut commands = Vec::new();
        while !stop.load(Ordering::Relaxed) && duration.is_none_or(|d| start.elapsed() < d) {
            // Read each time round: `tick_latency_s` may be set live.
            let latency = self.core.settings().params.tick_latency_s;
            source.poll(&mut tags, &mut odom)?;
            source.poll_commands(&mut commands)?;
            for c in commands.drain(..) {
                self.apply(c);
            }
            if self.finished {
                break;
            }
            source.poll_fused(&mut scans, &mut maps, &mut tf_static)?;
            // The map and the mounts apply when they arrive, active or not
            // (they are latched: they will not come again).
            self.take_latched(&mut maps, &mut tf_static);
            if !self.active {
                // Not processing: what arrives is dropped, and counted.
                self.report.inactive_inputs += tags.len() + odom.len() + pending.len() + scans.len();
                tags.clear();
                odom.clear();
                pending.clear();
                scans.clear();
                let _ = clock(source);
                std::thread::sleep(Duration::from_millis(10));
                continue;
            }
            let now = clock(source);
            if sim && source.publishes_tags() {
                // The node's own advertisements carry the node's clock (and
                // before the first /clock there is no time to give them).
                if now.is_none() {
                    tags.clear();
                }
                let stamp = beaconloc_bag::msg::builtin_interfaces::Time::from_secs_f64(now.unwrap_or(0.0)).unwrap_or_default();
                for t in tags.iter_mut() {
                    t.header.stamp = stamp;
                }
            }
            self.poll_amcl()?;
            // A command, applied when it arrives.
            source.poll_initial_poses(&mut initial)?;
            for m in initial.drain(..) {
                self.core.push_initial_pose(&m);
            }
            if source.publishes_tags() {
                for t in &tags {
                    self.send(Out::Tag(t.clone()))?;
                }
            }
            pending.extend(tags.drain(..).map(|t| (t.header.stamp.as_nanos(), 0, Ev::Tag(t))));
            pending.extend(odom.drain(..).map(|o| (o.header.stamp.as_nanos(), 1, Ev::Odom(Box::new(o)))));
            pending.extend(scans.drain(..).map(|m| (m.header.stamp.as_nanos(), 2, Ev::Scan(Box::new(m)))));
            pending.sort_by_key(|(t, k, _)| (*t, *k));
            let Some(now) = now.map(|t| t - latency) else {
                // No clock yet (sim time): hold everything, within bound.
                let over = pending.len().saturating_sub(MAX_PENDING);
                pending.drain(..over);
                std::thread::sleep(Duration::from_millis(10));
                continue;
            };
            // Due: stamped at or before the held-back clock; and the oldest
            // beyond MAX_PENDING (stamps far in the future cannot hold the
            // buffer without bound).
            let due_ns = (now * 1e9) as i64;
            let due = pending.partition_point(|(t, _, _)| *t <= due_ns).max(pending.len().saturating_sub(MAX_PENDING));
            for (_, _, ev) in pending.drain(..due) {
                self.core.push_input(ev, &mut est, &mut amcl);
                self.publish_amcl(&mut amcl)?;
            }
            self.core.advance(now, &mut est);
            self.publish_estimates(&mut est)?;
            if last_distances.elapsed() >= period {
                last_distances = Instant::now();
                self.send(Out::Distances(self.core.distances_msg(now)))?;
            }
            if last_static.elapsed() >= Duration::from_secs(5) {
                last_static = Instant::now();
                self.publish_static(now + latency)?;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        // What is still held goes in at the end, in order (nothing received is lost).
        for (_, _, ev) in pending.drain(..) {
            self.core.push_input(ev, &mut est, &mut amcl);
            self.publish_amcl(&mut amcl)?;
        }
        self.publish_estimates(&mut est)
    }
}
