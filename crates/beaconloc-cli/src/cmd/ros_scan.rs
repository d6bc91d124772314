//! `beaconloc ros --scan`: the BLE scanner inside the node (the thesis's
//! beacon_listener). Advertisements of known beacons become
//! `beaconloc_msgs/LocationTag` messages that feed the localizer and are
//! published on `location_tag` for other nodes; odometry still comes from
//! the ROS graph.
//!
//! The scanner runs on a thread of its own (with its own async runtime, as
//! `scan` and `run --live` drive it), handing messages to the node's loop
//! through a bounded channel: a stalled node drops (and counts) samples
//! rather than growing without bound.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::Arc;

use anyhow::{Context, Result};

use beaconloc::{Beacon, RssiSample};
use beaconloc_bag::msg::beaconloc_msgs::LocationTag;
use beaconloc_bag::msg::nav_msgs::Odometry;
use beaconloc_ble::{Scanner, ScanConfig};
use beaconloc_ros::dds::DdsInput;
use beaconloc_ros::node::{Out, Sink, Source};

use crate::live::{self, BeaconMap};

/// Messages held between the scanner and the node's loop.
const QUEUE: usize = 65_536;

/// What the scanner thread counted.
#[derive(Debug, Default)]
pub struct ScanCounts {
    /// Advertisements of beacons in the map.
    pub known: AtomicU64,
    /// Advertisements of other senders (not published).
    pub unknown: AtomicU64,
    /// Dropped because the node's loop fell behind by [`QUEUE`] messages.
    pub dropped: AtomicU64,
}

/// The scanner's advertisements and the graph's odometry, as one source.
pub struct ScanSource {
    rx: Receiver<LocationTag>,
    odom: Option<DdsInput>,
    counts: Arc<ScanCounts>,
}

impl ScanSource {
    /// Starts scanning with `cfg` for `beacons` (messages stamped with the
    /// reception time, in `frame_id`), returning once the scanner runs (or
    /// with its error). `odom`: the DDS odometry subscription.
    pub fn start(cfg: ScanConfig, beacons: &[Beacon], frame_id: &str, odom: Option<DdsInput>) -> Result<ScanSource> {
        let (tx, rx) = sync_channel(QUEUE);
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<()>>();
        let counts = Arc::new(ScanCounts::default());
        let (beacons, frame_id, c) = (beacons.to_vec(), frame_id.to_string(), counts.clone());
        std::thread::Builder::new()
            .name("ble-scan".into())
            .spawn(move || scan_thread(cfg, beacons, frame_id, tx, ready_tx, c))
            .context("starting the scanner thread")?;
        ready_rx.recv().context("the scanner thread ended before starting")??;
        Ok(ScanSource { rx, odom, counts })
    }

    /// The scanner's counts so far.
    pub fn counts(&self) -> &ScanCounts {
        &self.counts
    }

    /// The odometry subscription's skipped samples.
    pub fn odom_input(&self) -> Option<&DdsInput> {
        self.odom.as_ref()
    }
}

fn scan_thread(cfg: ScanConfig, beacons: Vec<Beacon>, frame_id: String, tx: SyncSender<LocationTag>, ready: std::sync::mpsc::Sender<Result<()>>, counts: Arc<ScanCounts>) {
    let rt = match live::runtime() {
        Ok(rt) => rt,
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    rt.block_on(async move {
        let mut scanner = match Scanner::start(cfg).await.context("starting the BLE scanner") {
            Ok(s) => s,
            Err(e) => {
                let _ = ready.send(Err(e));
                return;
            }
        };
        let _ = ready.send(Ok(()));
        let map = BeaconMap::new(&beacons);
        while let Some(e) = scanner.next_event().await {
            let Some(a) = live::report_event(e) else { continue };
            let Some(b) = map.index(&a) else {
                counts.unknown.fetch_add(1, Ordering::Relaxed);
                continue;
            };
            counts.known.fetch_add(1, Ordering::Relaxed);
            let sample = RssiSample { t_s: a.unix_time_s, beacon: b, rssi_dbm: f64::from(a.rssi_dbm) };
            let Ok(mut msg) = beaconloc_bag::convert::location_tag_msg(&sample, &beacons, &frame_id) else { continue };
            msg.group_id = a.frame.as_ref().and_then(|f| f.group_id()).unwrap_or(0);
            match tx.try_send(msg) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) => {
                    counts.dropped.fetch_add(1, Ordering::Relaxed);
                }
                Err(TrySendError::Disconnected(_)) => return,
            }
        }
    });
}

impl Source for ScanSource {
    fn poll(&mut self, tags: &mut Vec<LocationTag>, odom: &mut Vec<Odometry>) -> beaconloc_ros::Result<()> {
        tags.extend(self.rx.try_iter().take(QUEUE));
        if let Some(o) = self.odom.as_mut() {
            // The DDS input holds no location_tag subscription in scan mode.
            o.poll(tags, odom)?;
        }
        Ok(())
    }

    fn poll_initial_poses(&mut self, poses: &mut Vec<beaconloc_bag::msg::geometry_msgs::PoseWithCovarianceStamped>) -> beaconloc_ros::Result<()> {
        match self.odom.as_mut() {
            Some(o) => o.poll_initial_poses(poses),
            None => Ok(()),
        }
    }

    fn poll_fused(
        &mut self,
        scans: &mut Vec<beaconloc_bag::msg::sensor_msgs::LaserScan>,
        maps: &mut Vec<beaconloc_bag::msg::nav_msgs::OccupancyGrid>,
        tf_static: &mut Vec<beaconloc_bag::msg::tf2_msgs::TFMessage>,
    ) -> beaconloc_ros::Result<()> {
        match self.odom.as_mut() {
            Some(o) => o.poll_fused(scans, maps, tf_static),
            None => Ok(()),
        }
    }

    fn poll_commands(&mut self, commands: &mut Vec<beaconloc_ros::node::Command>) -> beaconloc_ros::Result<()> {
        match self.odom.as_mut() {
            Some(o) => o.poll_commands(commands),
            None => Ok(()),
        }
    }

    fn sim_time(&mut self) -> Option<f64> {
        self.odom.as_mut()?.sim_time()
    }

    fn publishes_tags(&self) -> bool {
        true
    }
}

/// `--scan-only`: publishes every scanned advertisement of a known beacon
/// on `topic` through `sinks` until `stop` or `duration`; prints the counts.
pub fn publish_only(src: &mut ScanSource, sinks: &mut [&mut dyn Sink], topic: &str, stop: &std::sync::atomic::AtomicBool, duration: Option<std::time::Duration>) -> Result<()> {
    let start = std::time::Instant::now();
    let (mut tags, mut odom) = (Vec::new(), Vec::new());
    let mut sent = 0u64;
    while !stop.load(Ordering::Relaxed) && duration.is_none_or(|d| start.elapsed() < d) {
        src.poll(&mut tags, &mut odom)?;
        for t in tags.drain(..) {
            let out = Out::Tag(t);
            for s in sinks.iter_mut() {
                s.send(topic, &out)?;
            }
            sent += 1;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let c = src.counts();
    eprintln!(
        "scanner: {} advertisements of known beacons, {sent} published on {topic}, {} of other senders, {} dropped (the node fell behind)",
        c.known.load(Ordering::Relaxed),
        c.unknown.load(Ordering::Relaxed),
        c.dropped.load(Ordering::Relaxed)
    );
    Ok(())
}
