//! `beaconloc ros`: the ROS 2 node over DDS (no ROS install needed), with
//! an optional MCAP recording and Foxglove live view.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Args;

use beaconloc::Scenario;
use beaconloc_ros::core::NodeCore;
use beaconloc_ros::dds::{DdsAmcl, DdsInput, DdsNode, InputMode};
use beaconloc_ros::foxglove::FoxgloveSink;
use beaconloc_ros::node::{McapSink, Node, Sink, TopicNames};
use beaconloc_ros::params::{NodeParams, Settings};

use super::common::{self, usage, BagArgs};

/// `beaconloc ros`.
#[derive(Debug, Args)]
pub struct RosArgs {
    /// ROS 2 parameter file (`beacon_localization: ros__parameters: ...`); see README "ROS 2".
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Replay a scenario folder or bag instead of subscribing `location_tag` and odometry.
    #[arg(long, conflicts_with = "scan")]
    pub replay: Option<PathBuf>,
    /// Scan BLE advertisements here (BlueZ) instead of subscribing
    /// `location_tag`: the node publishes them on `location_tag` for other
    /// nodes and localizes on them, with odometry from the ROS graph.
    #[arg(long)]
    pub scan: bool,
    /// With --scan: only scan and publish `location_tag` (the thesis's
    /// beacon_listener alone, for a split deployment where another node
    /// localizes); no localizer, no odometry.
    #[arg(long, requires = "scan")]
    pub scan_only: bool,
    /// With --scan: the Bluetooth adapter (default: hci0, else BlueZ's first).
    #[arg(long, requires = "scan")]
    pub adapter: Option<String>,
    /// With --scan: passive scanning (BlueZ's advertisement monitor; needs
    /// bluetoothd -E) instead of active discovery.
    #[arg(long, requires = "scan")]
    pub passive: bool,
    /// Replay speed against the wall clock (1 = real time, 0 = as fast as possible).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Before replaying, wait up to this long for a `bl_pose` subscriber, s.
    #[arg(long, default_value_t = 0.0)]
    pub wait_subscribers: f64,
    /// Record everything published to this MCAP bag (ROS 2 profile).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Serve the same messages over the Foxglove WebSocket protocol on HOST:PORT (port 0: any free port).
    #[arg(long, value_name = "HOST:PORT")]
    pub foxglove: Option<String>,
    /// Do not join DDS (record and/or serve Foxglove only).
    #[arg(long)]
    pub no_dds: bool,
    /// Stop after this many seconds (live), or keep serving this long after a replay ends.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Supervise a laser localizer (the `supervise` parameter): subscribe
    /// `amcl_pose_topic` (default /amcl_pose) and publish /initialpose at the
    /// node's BLE fix when they disagree beyond `supervisor_gate` for
    /// `supervisor_hold_s` (README "AMCL supervisor").
    #[arg(long)]
    pub supervise: bool,
    /// Topics of a replayed bag, and --beacons (a beacons.csv, or a scenario
    /// folder whose calibration.csv and fingerprints.csv are used too; it
    /// overrides the `beacons_file` parameter).
    #[command(flatten)]
    pub bag: BagArgs,
}

fn beacons_scenario(path: &std::path::Path) -> Result<Scenario> {
    if path.is_dir() {
        let (s, _) = beaconloc_io::read_scenario(path).with_context(|| format!("reading {}", path.display()))?;
        Ok(Scenario { beacons: s.beacons, calibration: s.calibration, fingerprints: s.fingerprints, ..Default::default() })
    } else {
        let beacons = beaconloc_io::read_beacons(path).with_context(|| format!("reading beacons {}", path.display()))?;
        Ok(Scenario { beacons, ..Default::default() })
    }
}

/// The flags checked and the parameter file read into validated settings.
fn settings(a: &RosArgs) -> Result<Settings> {
    if !(a.speed.is_finite() && a.speed >= 0.0) {
        return Err(usage(format!("--speed {}: must be 0 (as fast as possible) or positive", a.speed)));
    }
    for (flag, v) in [("--wait-subscribers", Some(a.wait_subscribers)), ("--duration", a.duration)] {
        if let Some(v) = v {
            if !(v.is_finite() && v >= 0.0) {
                return Err(usage(format!("{flag} {v}: must be a non-negative number of seconds")));
            }
        }
    }
    let mut params = match &a.params {
        Some(p) => NodeParams::from_yaml_file(p).map_err(|e| usage(e.to_string()))?,
        None => NodeParams::default(),
    };
    params.supervise |= a.supervise;
    if params.supervise && a.no_dds {
        return Err(usage("--supervise (or the `supervise` parameter) needs DDS for amcl_pose: drop --no-dds"));
    }
    params.validate().map_err(|e| usage(e.to_string()))
}

/// The replayed data (with --replay) and the beacons the node localizes
/// against: --beacons, the `beacons_file` parameter, or the replayed data's.
fn inputs(a: &RosArgs, settings: &Settings) -> Result<(Option<Scenario>, Scenario)> {
    let replay: Option<Scenario> = match &a.replay {
        Some(p) => Some(match common::load_if_bag(p, &a.bag)? {
            Some(s) => s,
            None => beaconloc_io::read_scenario(p).with_context(|| format!("reading scenario {}", p.display()))?.0,
        }),
        None => None,
    };
    let beacons_path = a.bag.beacons.clone().or_else(|| (!settings.params.beacons_file.is_empty()).then(|| PathBuf::from(&settings.params.beacons_file)));
    let mut base = match (&beacons_path, &replay) {
        (Some(p), _) => beacons_scenario(p)?,
        (None, Some(s)) => Scenario { beacons: s.beacons.clone(), calibration: s.calibration.clone(), fingerprints: s.fingerprints.clone(), ..Default::default() },
        (None, None) => return Err(usage(beaconloc_ros::NodeError::NoBeacons.to_string())),
    };
    if let (Some(r), Some(_)) = (&replay, &beacons_path) {
        // Replayed samples index the replay's beacons; the map must agree.
        if r.beacons.iter().map(|b| &b.id).ne(base.beacons.iter().map(|b| &b.id)) {
            anyhow::bail!("--beacons lists other beacons (or another order) than the replayed data");
        }
        base.beacons = r.beacons.clone();
    }
    Ok((replay, base))
}

/// The localizer, with the map to publish on /map when there is one.
fn node_core(a: &RosArgs, settings: &Settings, base: &Scenario, replay: Option<&Scenario>) -> Result<NodeCore> {
    let with_odometry = settings.params.use_odometry && replay.is_none_or(|s| !s.odom.is_empty());
    let radio_map = match (&settings.params.radio_map_file, &a.replay) {
        (f, _) if !f.is_empty() => Some(PathBuf::from(f)),
        (_, Some(dir)) if dir.join(beaconloc_io::RADIOMAP_FILE).is_file() => Some(dir.join(beaconloc_io::RADIOMAP_FILE)),
        _ => None,
    };
    let mut settings = settings.clone();
    if !settings.params.walls_file.is_empty() {
        // A scenario folder, or its scenario.yaml.
        let p = PathBuf::from(&settings.params.walls_file);
        let dir = match p.file_name().is_some_and(|n| n == beaconloc_io::META_FILE) {
            true => p.parent().map(std::path::Path::to_path_buf).unwrap_or_default(),
            false => p.clone(),
        };
        let walls = common::walls_of(&dir).with_context(|| format!("the walls_file parameter {}", p.display()))?;
        eprintln!("measurement model: path loss through the walls of {}", p.display());
        settings.config.pf.walls = Some(std::sync::Arc::new(walls));
    } else {
    match radio_map {
        Some(path) => {
            let (map, skipped) = beaconloc_io::read_radiomap(&path, &base.beacons).with_context(|| format!("reading the radio map {}", path.display()))?;
            eprintln!("measurement model: radio map {} ({} x {} cells of {:.2} m, {skipped} rows of other beacons skipped)", path.display(), map.width, map.height, map.resolution_m);
            settings.config.pf.radio_map = Some(std::sync::Arc::new(map));
        }
        None => eprintln!("measurement model: path loss (no radio_map_file, no radiomap.csv in the replayed folder)"),
    }
    }
    let mut core = NodeCore::new(settings.clone(), base, with_odometry).context("starting the localizer")?;
    let map_yaml = match (&settings.params.map_file, &a.replay) {
        (f, _) if !f.is_empty() => Some(PathBuf::from(f)),
        (_, Some(dir)) if dir.join("map.yaml").exists() => Some(dir.join("map.yaml")),
        _ => None,
    };
    if let Some(y) = map_yaml {
        let grid = beaconloc_io::read_map(&y).with_context(|| format!("reading map {}", y.display()))?;
        let msg = beaconloc_ros::map::grid_msg(&grid, &settings.params.map_frame).with_context(|| format!("reading map {}", y.display()))?;
        core.set_map_grid(msg, grid);
        eprintln!("map: {} on /map", y.display());
    }
    Ok(core)
}

/// Where the node's messages go (and its live input comes from).
struct Transports {
    dds: Option<DdsNode>,
    input: Option<DdsInput>,
    amcl: Option<DdsAmcl>,
    mcap: Option<McapSink>,
    fox: Option<FoxgloveSink>,
}

impl Transports {
    fn open(a: &RosArgs, settings: &Settings, topics: &TopicNames, live: bool) -> Result<Transports> {
        let mut dds = None;
        let mut input = None;
        if !a.no_dds {
            let mode = match (live, a.scan) {
                (false, _) => InputMode::Replay,
                (true, false) => InputMode::Subscribe,
                (true, true) => InputMode::Scan,
            };
            let (node, inp) = DdsNode::new(settings, topics, mode).context("joining DDS")?;
            dds = Some(node);
            input = inp;
        }
        let amcl = match (dds.as_mut(), &settings.supervisor) {
            (Some(d), Some(_)) => Some(d.subscribe_amcl(topics).context("subscribing amcl_pose")?),
            _ => None,
        };
        let mcap = match &a.record {
            Some(p) => Some(McapSink::create(p).with_context(|| format!("creating {}", p.display()))?),
            None => None,
        };
        let fox = match &a.foxglove {
            Some(addr) => Some(FoxgloveSink::start(addr)?),
            None => None,
        };
        Ok(Transports { dds, input, amcl, mcap, fox })
    }

    /// Every transport the node publishes to.
    fn sinks(&mut self) -> Vec<&mut dyn Sink> {
        let mut sinks: Vec<&mut dyn Sink> = Vec::new();
        if let Some(d) = self.dds.as_mut() {
            sinks.push(d);
        }
        if let Some(m) = self.mcap.as_mut() {
            sinks.push(m);
        }
        if let Some(f) = self.fox.as_mut() {
            sinks.push(f);
        }
        sinks
    }

    /// Writes the bag's index and stops the Foxglove server.
    fn close(self) -> Result<()> {
        if let Some(m) = self.mcap {
            m.finish()?;
        }
        if let Some(f) = self.fox {
            f.stop();
        }
        Ok(())
    }
}

/// What the node will do, to stderr.
fn banner(settings: &Settings, core: &NodeCore, topics: &TopicNames, t: &Transports, live: bool, scan: bool) {
    eprintln!("node {} ({}, filter {}), publishing {}, {}, {}, /tf, /tf_static", settings.namespace, core.locator().name(), settings.config.filter, topics.pose, topics.distances, topics.markers);
    let odom = match settings.params.odom_source.as_str() {
        "tf" => format!("{} -> {} on {} (odometry)", settings.params.odom_frame, settings.params.base_frame, topics.tf),
        _ => format!("{} (nav_msgs/Odometry)", topics.odom),
    };
    if live && scan {
        eprintln!("scanning BLE here, publishing {} (beaconloc_msgs/LocationTag); subscribed: {odom}", topics.location_tag);
    } else if live {
        eprintln!("subscribed: {} (beaconloc_msgs/LocationTag), {odom}, {} (geometry_msgs/PoseWithCovarianceStamped)", topics.location_tag, topics.initialpose);
    }
    if let Some(f) = &t.fox {
        eprintln!("foxglove: ws://127.0.0.1:{}", f.port());
    }
    if let Some(f) = &settings.fused {
        let start = match f.config.initial_pose {
            Some((p, _, _)) => format!("around initial_pose ({}, {}, {})", p.x, p.y, p.theta),
            None => "global localization".into(),
        };
        eprintln!(
            "fused laser + BLE localizer (nav2_amcl drop-in): {} on {}, map from {}, mounts from {}; publishing {}, {}, {}, map -> odom on /tf; start: {start}",
            f.laser_model,
            topics.scan,
            if settings.params.map_file.is_empty() { topics.map.as_str() } else { settings.params.map_file.as_str() },
            topics.tf_static,
            topics.amcl_pose,
            topics.amcl_cloud,
            topics.amcl_poses
        );
    }
    if settings.params.use_sim_time {
        eprintln!("use_sim_time: the clock is {}", topics.clock);
    }
    if let Some(c) = &settings.supervisor {
        eprintln!(
            "supervising {} (geometry_msgs/PoseWithCovarianceStamped): gate {}, hold {} s, cooldown {} s; re-initializations on {}",
            topics.amcl_pose, c.gate, c.hold_s, c.cooldown_s, topics.initialpose
        );
    }
}

/// The scanner of `--scan`: the adapter and mode flags, the `group_id`
/// parameter as the scanner's group filter.
fn scan_config(a: &RosArgs, settings: &Settings) -> Result<beaconloc_ble::ScanConfig> {
    let opts = crate::live::ScanOpts {
        adapter: a.adapter.clone(),
        passive: a.passive,
        company: None,
        group_id: settings.group_id.map(|g| g.to_string()),
        format: None,
        no_power_on: false,
        duration: None,
    };
    opts.config(false)
}

/// Runs `beaconloc ros`.
pub fn run(a: RosArgs) -> Result<()> {
    let settings = settings(&a)?;
    let (replay, base) = inputs(&a, &settings)?;
    let topics = TopicNames::new(&settings);
    // Built before joining DDS (a bad map is an error before any network),
    // except for --scan-only, which has no localizer.
    let core = match a.scan_only {
        true => None,
        false => Some(node_core(&a, &settings, &base, replay.as_ref())?),
    };
    let mut t = Transports::open(&a, &settings, &topics, replay.is_none())?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed)).context("installing the Ctrl-C handler")?;
    }
    let Some(core) = core else {
        if t.dds.is_none() && t.mcap.is_none() && t.fox.is_none() {
            return Err(usage("--scan-only publishes location_tag: drop --no-dds, or --record or --foxglove"));
        }
        eprintln!("node {}: scanning BLE only, publishing {} (beaconloc_msgs/LocationTag)", settings.namespace, topics.location_tag);
        // No localizer to build: the beacons are all the listener needs.
        let mut src = crate::cmd::ros_scan::ScanSource::start(scan_config(&a, &settings)?, &base.beacons, &settings.params.base_frame, None)?;
        crate::cmd::ros_scan::publish_only(&mut src, &mut t.sinks(), &topics.location_tag, &stop, a.duration.map(Duration::from_secs_f64))?;
        return t.close();
    };
    banner(&settings, &core, &topics, &t, replay.is_none(), a.scan);
    if let (Some(d), Some(_)) = (&t.dds, &replay) {
        if a.wait_subscribers > 0.0 {
            let n = d.wait_for_pose_subscribers(Duration::from_secs_f64(a.wait_subscribers));
            eprintln!("{n} subscriber(s) of {}", topics.pose);
        }
    }

    let mut input = t.input.take();
    let mut scanner = match a.scan {
        true => Some(crate::cmd::ros_scan::ScanSource::start(scan_config(&a, &settings)?, core.beacons(), &settings.params.base_frame, input.take())?),
        false => None,
    };
    let mut amcl = t.amcl.take();
    let mut node = Node::new(core, t.sinks());
    if let Some(src) = amcl.as_mut() {
        node = node.with_amcl_source(src);
    }
    if settings.params.managed && replay.is_none() {
        let ns = settings.namespace.as_str();
        match settings.params.autostart {
            true => eprintln!("managed node {ns}: configured and activated at start (autostart); lifecycle services {ns}/change_state, get_state, ..."),
            false => {
                eprintln!("managed node {ns}: unconfigured, publishing nothing until activated through {ns}/change_state");
                node = node.starting_inactive();
            }
        }
    }
    let duration = a.duration.map(Duration::from_secs_f64);
    match (&replay, input.as_mut()) {
        (Some(s), _) => {
            node.replay(s, a.speed, &stop)?;
            if let Some(d) = duration {
                // Keep the transports up for late subscribers (Foxglove, reliable DDS readers).
                let end = std::time::Instant::now() + d;
                while !stop.load(Ordering::Relaxed) && std::time::Instant::now() < end {
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        }
        (None, _) if scanner.is_some() => node.live(scanner.as_mut().expect("checked"), &stop, duration)?,
        (None, Some(inp)) => node.live(inp, &stop, duration)?,
        (None, None) => return Err(usage("live input needs DDS: drop --no-dds, or pass --replay")),
    }
    // The node borrows the inputs; what they counted is printed once it is done.
    let st = summary(node);
    if st.initial_poses > 0 {
        eprintln!("{} initialpose received, {} applied, {} refused", st.initial_poses, st.initial_poses - st.bad_initial_poses, st.bad_initial_poses);
    }
    if let Some(s) = &scanner {
        let c = s.counts();
        eprintln!(
            "scanner: {} advertisements of known beacons published on {}, {} of other senders, {} dropped (the node fell behind)",
            c.known.load(Ordering::Relaxed),
            topics.location_tag,
            c.unknown.load(Ordering::Relaxed),
            c.dropped.load(Ordering::Relaxed)
        );
    }
    let mut undecodable = match &scanner {
        Some(s) => s.odom_input().map(|i| i.undecodable()).unwrap_or_default(),
        None => input.as_ref().map(|i| i.undecodable()).unwrap_or_default(),
    };
    undecodable.amcl_pose = amcl.as_ref().map_or(0, |a| a.undecodable());
    eprintln!(
        "skipped: {} location_tag with a bad stamp; {} samples that did not decode ({} location_tag, {} odometry, {} amcl_pose, {} initialpose, {} scan/map/tf_static/clock, {} service requests)",
        st.bad_stamps,
        undecodable.location_tag + undecodable.odom + undecodable.amcl_pose + undecodable.initialpose + undecodable.fused + undecodable.services,
        undecodable.location_tag,
        undecodable.odom,
        undecodable.amcl_pose,
        undecodable.initialpose,
        undecodable.fused,
        undecodable.services
    );
    t.close()
}

/// What the node received, did and sent, to stderr; gives its counts.
fn summary(node: Node<'_>) -> beaconloc_ros::core::NodeStats {
    let st = node.core().stats().clone();
    let ls = node.core().locate_stats();
    if let Some(sup) = node.core().supervisor() {
        let v = sup.stats();
        let k = &v.skipped;
        eprintln!(
            "supervisor: {} amcl_pose received ({} bad stamps), {} comparisons, {} above the gate, {} disagreement episodes, {} re-initializations; skipped {} non-finite, {} time backwards, {} singular covariance, {} stale, {} BLE too uncertain, {} before the first amcl_pose",
            st.amcl_poses,
            st.bad_amcl_poses,
            v.comparisons,
            v.disagreeing,
            v.episodes,
            v.reinits,
            k.non_finite,
            k.time_backwards,
            k.singular_covariance,
            k.stale,
            k.ble_too_uncertain,
            k.no_amcl_yet
        );
    }
    if let Some(f) = node.core().fused() {
        let k = f.stats();
        eprintln!(
            "fused: {} maps ({} unusable, {} changes), {} scans ({} before a map, {} without a mount on /tf_static, {} bad), {} updates; {} RSSI samples before the start{}",
            k.maps,
            k.bad_maps,
            k.map_changes,
            k.scans,
            k.scans_without_map,
            k.scans_without_tf,
            k.bad_scans,
            k.updates,
            k.rssi_before_start,
            k.last_error.as_ref().map(|e| format!("; last error: {e}")).unwrap_or_default()
        );
        if let Some(l) = f.localizer() {
            let st = l.stats();
            let ble_dropped = l.ble_stats().map_or(0, |b| b.dropped_samples);
            eprintln!(
                "fused: {} injections ({} particles), {} re-initializations from the BLE posterior ({} particles); {} gated scans, {} skipped (bad or out of order), {} odometry samples and {} BLE samples dropped (out of order)",
                st.collapse_injections, st.injected_particles, st.reinits, st.reinit_particles, st.gated_scans, st.skipped_scans, st.dropped_odometry, ble_dropped
            );
        }
    }
    let report = node.into_report();
    if report.commands > 0 {
        eprintln!("{} service calls and parameter sets applied ({} parameter sets failed)", report.commands, report.failed_commands);
    }
    if report.inactive_inputs > 0 {
        eprintln!("{} inputs dropped while the managed node was not active", report.inactive_inputs);
    }
    eprintln!(
        "{} poses; received {} location_tag ({} unknown beacons, {} other group), {} odometry ({} unusable); {} samples dropped by the localizer",
        report.pose_count,
        st.tags,
        st.unknown_tags,
        st.other_group,
        st.odom,
        st.bad_odom,
        ls.dropped_samples
    );
    for (topic, n) in &report.sent {
        eprintln!("  sent {n} on {topic}");
    }
    st
}
