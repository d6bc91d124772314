//! Bags to scenarios and back.
//!
//! Requires: for bag to scenario, the beacons (a `beacons.csv` passed in,
//! or a `beaconloc_msgs/BeaconMap` recorded in the bag). Topic to file
//! (the defaults of [`Topics`], the node's names under the namespace
//! `beacon_localization`):
//!
//! | topic | type | scenario |
//! |---|---|---|
//! | `/beacon_localization/location_tag` | `beaconloc_msgs/LocationTag` | `rssi.csv` (header stamp, tag id, rssi) |
//! | `/odom` | `nav_msgs/Odometry` | `odom.csv` (header stamp, x, y, yaw) |
//! | `/ground_truth` | `geometry_msgs/PoseStamped`, `PoseWithCovarianceStamped` or `nav_msgs/Odometry` | `truth.csv` |
//! | `/beacon_localization/beacons` | `beaconloc_msgs/BeaconMap` | `beacons.csv` |
//! | `/scan` | `sensor_msgs/LaserScan` | `scans.csv` (mount from `/tf_static`, see [`crate::laser`]) |
//! | `/amcl_pose` | `geometry_msgs/PoseWithCovarianceStamped` | `amcl_poses.csv` ([`amcl_poses_from_bag`]; poses.csv columns, method `amcl`) |
//! | MCAP attachments | `calibration.csv`, `fingerprints.csv`, `scenario.yaml` | the same files |
//!
//! Times are the messages' header stamps (nanoseconds), turned into the
//! nearest `f64` of the decimal value (so a time with up to 9 decimals
//! written from a CSV comes back identical). A truth pose with a zero
//! quaternion has no heading. Counted skips, never errors: messages of
//! beacons not in the map, non-finite values, laser sweeps the scenario
//! cannot hold (no ranges, zero angle increment...). A sweep whose frame has
//! no transform in `/tf_static` is kept with the laser at the robot's
//! centre, and counted. Series are sorted stably by
//! time, as the CSV reader does, and reordered messages counted.

use std::collections::BTreeMap;
use std::path::Path;

use beaconloc::{
    Beacon, BeaconId, OdomSample, PathLossModel, Point2, Pose2, PoseEstimate, RssiSample, Scenario, TruthSample,
};

use crate::error::{BagError, Result};
use crate::msg::beaconloc_msgs::{self as bm, BeaconMap, LocationTag};
use crate::msg::builtin_interfaces::Time;
use crate::msg::geometry_msgs::{Point, Pose, PoseStamped, PoseWithCovariance, PoseWithCovarianceStamped, Quaternion};
use crate::msg::nav_msgs::Odometry;
use crate::msg::sensor_msgs::LaserScan as LaserScanMsg;
use crate::msg::tf2_msgs::TFMessage;
use crate::msg::std_msgs::Header;
use crate::msg::RosMessage;
use crate::read::{decode_topic, Bag};
use crate::write::McapRecorder;

/// The topics a scenario is read from and written to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topics {
    /// `beaconloc_msgs/LocationTag` advertisements.
    pub rssi: String,
    /// `nav_msgs/Odometry`.
    pub odom: String,
    /// Ground truth.
    pub truth: String,
    /// `beaconloc_msgs/BeaconMap`.
    pub beacons: String,
    /// `sensor_msgs/LaserScan` sweeps.
    pub scan: String,
    /// `geometry_msgs/PoseWithCovarianceStamped` of a laser localizer (nav2 AMCL's `amcl_pose`).
    pub amcl: String,
    /// `tf2_msgs/TFMessage` static transforms, where a laser's mount is read from and written to.
    pub tf_static: String,
}

impl Default for Topics {
    fn default() -> Self {
        Topics {
            rssi: "/beacon_localization/location_tag".into(),
            odom: "/odom".into(),
            truth: "/ground_truth".into(),
            beacons: "/beacon_localization/beacons".into(),
            scan: "/scan".into(),
            amcl: "/amcl_pose".into(),
            tf_static: "/tf_static".into(),
        }
    }
}

/// What reading a bag into a scenario counted.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BagReport {
    /// Messages used, per topic.
    pub used: BTreeMap<String, usize>,
    /// Advertisements of beacons not in the map, per id.
    pub unknown_beacons: BTreeMap<String, usize>,
    /// Messages skipped for a non-finite value, per topic.
    pub non_finite: BTreeMap<String, usize>,
    /// Messages out of time order (re-sorted), per topic.
    pub out_of_order: BTreeMap<String, usize>,
    /// Where the beacons came from.
    pub beacons_from: String,
    /// Scenario files read from MCAP attachments.
    pub attachments: Vec<String>,
    /// Messages skipped for an unknown encoding, per topic.
    pub skipped_encoding: BTreeMap<String, usize>,
    /// Messages skipped because the scenario cannot hold them (a laser
    /// sweep without ranges or with a zero angle increment...), per topic.
    pub invalid: BTreeMap<String, usize>,
    /// Laser sweeps whose frame has no transform in `/tf_static`, per frame:
    /// kept with the laser at the robot's centre.
    pub scans_without_mount: BTreeMap<String, usize>,
}

impl std::fmt::Display for BagReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let list = |m: &BTreeMap<String, usize>| m.iter().map(|(k, v)| format!("{k}: {v}")).collect::<Vec<_>>().join(", ");
        writeln!(f, "beacons from {}", self.beacons_from)?;
        writeln!(f, "messages used: {}", list(&self.used))?;
        if !self.attachments.is_empty() {
            writeln!(f, "attachments read: {}", self.attachments.join(", "))?;
        }
        if !self.unknown_beacons.is_empty() {
            writeln!(f, "skipped advertisements of beacons not in the map: {}", list(&self.unknown_beacons))?;
        }
        if !self.non_finite.is_empty() {
            writeln!(f, "skipped messages with non-finite values: {}", list(&self.non_finite))?;
        }
        if !self.out_of_order.is_empty() {
            writeln!(f, "messages out of time order (sorted): {}", list(&self.out_of_order))?;
        }
        if !self.invalid.is_empty() {
            writeln!(f, "skipped messages the scenario cannot hold: {}", list(&self.invalid))?;
        }
        if !self.scans_without_mount.is_empty() {
            writeln!(f, "laser frames without a /tf_static transform (mount taken as the robot's centre): {}", list(&self.scans_without_mount))?;
        }
        if !self.skipped_encoding.is_empty() {
            writeln!(f, "skipped messages of other encodings: {}", list(&self.skipped_encoding))?;
        }
        Ok(())
    }
}

/// A scenario from a bag, with the report and the raw `scenario.yaml`
/// attachment when there is one.
pub fn scenario_from_bag(
    bag: &Bag,
    topics: &Topics,
    beacons: Option<Vec<Beacon>>,
) -> Result<(Scenario, BagReport, Option<Vec<u8>>)> {
    let mut report = BagReport { skipped_encoding: bag.skipped_encoding.clone(), ..Default::default() };
    let beacons = scenario_beacons(bag, topics, beacons, &mut report)?;
    if !bag.has_topic(&topics.rssi) {
        return Err(BagError::MissingTopic {
            path: bag.path.clone(),
            topic: topics.rssi.clone(),
            available: bag.topics().iter().map(|(t, (ty, n))| format!("{t} [{ty}, {n}]")).collect::<Vec<_>>().join(", "),
        });
    }
    let mut s = Scenario { beacons, ..Default::default() };
    s.rssi = rssi_from_bag(bag, topics, &s.beacons, &mut report)?;
    if bag.has_topic(&topics.odom) {
        s.odom = odom_from_bag(bag, topics, &mut report)?;
    }
    if bag.has_topic(&topics.truth) {
        s.truth = truth_from_bag(bag, topics, &mut report)?;
    }
    if bag.has_topic(&topics.scan) {
        s.scans = scans_from_bag(bag, topics, &mut report)?;
    }
    read_csv_attachments(bag, &mut s, &mut report)?;
    let meta = bag.attachment(beaconloc_io::META_FILE).map(|d| d.to_vec());
    if meta.is_some() {
        report.attachments.push(beaconloc_io::META_FILE.to_string());
    }
    Ok((s, report, meta))
}

/// The scenario's beacons: `given` (a beacons file) when there is one,
/// else the last `BeaconMap` on `topics.beacons`; `report.beacons_from`
/// says which.
fn scenario_beacons(bag: &Bag, topics: &Topics, given: Option<Vec<Beacon>>, report: &mut BagReport) -> Result<Vec<Beacon>> {
    if let Some(b) = given {
        report.beacons_from = "the beacons file".into();
        return Ok(b);
    }
    let maps = decode_topic::<BeaconMap>(bag, &topics.beacons)?;
    let (_, _, map) = maps.last().ok_or_else(|| BagError::Format {
        path: bag.path.clone(),
        reason: format!("no beacons: pass a beacons.csv, or record a beaconloc_msgs/BeaconMap on {}", topics.beacons),
    })?;
    report.beacons_from = format!("{} in the bag", topics.beacons);
    beacons_from_map(map, &topics.beacons)
}

/// The advertisements on `topics.rssi` of the `beacons`, sorted by time;
/// other beacons' and non-finite ones are counted skips.
fn rssi_from_bag(bag: &Bag, topics: &Topics, beacons: &[Beacon], report: &mut BagReport) -> Result<Vec<RssiSample>> {
    let index: BTreeMap<&str, usize> = beacons.iter().enumerate().map(|(i, b)| (b.id.0.as_str(), i)).collect();
    let mut rssi = Vec::new();
    for (_, _, m) in decode_topic::<LocationTag>(bag, &topics.rssi)? {
        let t_s = m.header.stamp.as_secs_f64();
        if !m.rssi.is_finite() {
            *report.non_finite.entry(topics.rssi.clone()).or_default() += 1;
            continue;
        }
        match index.get(m.tag_id.as_str()) {
            Some(&beacon) => rssi.push(RssiSample { t_s, beacon, rssi_dbm: m.rssi }),
            None => *report.unknown_beacons.entry(m.tag_id.clone()).or_default() += 1,
        }
    }
    report.used.insert(topics.rssi.clone(), rssi.len());
    Ok(sorted(rssi, |r| r.t_s, &topics.rssi, report))
}

/// The odometry on `topics.odom`, sorted by time; a non-finite position or
/// heading is a counted skip.
fn odom_from_bag(bag: &Bag, topics: &Topics, report: &mut BagReport) -> Result<Vec<OdomSample>> {
    let mut odom = Vec::new();
    for (_, _, m) in decode_topic::<Odometry>(bag, &topics.odom)? {
        let p = m.pose.pose;
        match p.orientation.yaw() {
            Some(theta) if p.position.x.is_finite() && p.position.y.is_finite() => odom.push(OdomSample {
                t_s: m.header.stamp.as_secs_f64(),
                pose_in_odom: Pose2::new(p.position.x, p.position.y, theta),
            }),
            _ => *report.non_finite.entry(topics.odom.clone()).or_default() += 1,
        }
    }
    report.used.insert(topics.odom.clone(), odom.len());
    Ok(sorted(odom, |o| o.t_s, &topics.odom, report))
}

/// The ground truth on `topics.truth` (any of the three pose types),
/// sorted by time; a non-finite position is a counted skip, a zero
/// quaternion a truth without heading.
fn truth_from_bag(bag: &Bag, topics: &Topics, report: &mut BagReport) -> Result<Vec<TruthSample>> {
    let mut truth = Vec::new();
    for (h, p) in truth_poses(bag, &topics.truth)? {
        if !(p.position.x.is_finite() && p.position.y.is_finite()) {
            *report.non_finite.entry(topics.truth.clone()).or_default() += 1;
            continue;
        }
        truth.push(TruthSample { t_s: h.stamp.as_secs_f64(), x_m: p.position.x, y_m: p.position.y, theta_rad: p.orientation.yaw() });
    }
    report.used.insert(topics.truth.clone(), truth.len());
    Ok(sorted(truth, |t| t.t_s, &topics.truth, report))
}

/// The stamped poses on `topic`, decoded by the type of its first message:
/// `PoseStamped`, `PoseWithCovarianceStamped` or `Odometry`.
fn truth_poses(bag: &Bag, topic: &str) -> Result<Vec<(Header, Pose)>> {
    let ty = bag.on_topic(topic).next().map(|m| m.type_name.clone()).unwrap_or_default();
    Ok(if ty == PoseStamped::TYPE_NAME {
        decode_topic::<PoseStamped>(bag, topic)?.into_iter().map(|(_, _, m)| (m.header, m.pose)).collect()
    } else if ty == PoseWithCovarianceStamped::TYPE_NAME {
        decode_topic::<PoseWithCovarianceStamped>(bag, topic)?.into_iter().map(|(_, _, m)| (m.header, m.pose.pose)).collect()
    } else if ty == Odometry::TYPE_NAME {
        decode_topic::<Odometry>(bag, topic)?.into_iter().map(|(_, _, m)| (m.header, m.pose.pose)).collect()
    } else {
        return Err(BagError::Message {
            topic: topic.to_string(),
            index: 0,
            t_s: 0.0,
            reason: format!("ground truth of type {ty} (expected geometry_msgs/PoseStamped, PoseWithCovarianceStamped or nav_msgs/Odometry)"),
        });
    })
}

/// The `calibration.csv` and `fingerprints.csv` attachments into `s`,
/// each listed in `report.attachments`.
fn read_csv_attachments(bag: &Bag, s: &mut Scenario, report: &mut BagReport) -> Result<()> {
    // Calibration and survey files have no ROS message: `convert` carries
    // them as MCAP attachments, read back through the CSV reader so they
    // get the same validation and error messages.
    let wanted = ["calibration.csv", "fingerprints.csv"];
    if !wanted.iter().any(|n| bag.attachment(n).is_some()) {
        return Ok(());
    }
    let dir = tempfile::tempdir().map_err(|source| BagError::Io { path: std::env::temp_dir(), source })?;
    let mut io_report = beaconloc_io::LoadReport::default();
    for name in wanted {
        let Some(data) = bag.attachment(name) else { continue };
        let p = dir.path().join(name);
        std::fs::write(&p, data).map_err(|source| BagError::Io { path: p.clone(), source })?;
        if name == "calibration.csv" {
            s.calibration = beaconloc_io::read_calibration(&p, &s.beacons, &mut io_report)?;
        } else {
            s.fingerprints = beaconloc_io::read_fingerprints(&p, &s.beacons, &mut io_report)?;
        }
        report.attachments.push(name.to_string());
    }
    Ok(())
}

/// The laser sweeps on `topics.scan`, each with its laser's mount from
/// `topics.tf_static`, sorted by time (see [`crate::laser`] for the
/// conversions and the module docs for what is counted).
pub fn scans_from_bag(bag: &Bag, topics: &Topics, report: &mut BagReport) -> Result<Vec<beaconloc::world::laser::LaserScan>> {
    let mut tree = crate::laser::StaticTree::default();
    if bag.has_topic(&topics.tf_static) {
        for (_, _, m) in decode_topic::<TFMessage>(bag, &topics.tf_static)? {
            tree.add(&m.transforms);
        }
    }
    let mut scans = Vec::new();
    for (_, _, m) in decode_topic::<LaserScanMsg>(bag, &topics.scan)? {
        let mount = tree.pose_in_root(&m.header.frame_id).unwrap_or_else(|| {
            *report.scans_without_mount.entry(m.header.frame_id.clone()).or_default() += 1;
            Pose2::new(0.0, 0.0, 0.0)
        });
        match crate::laser::scan_from_msg(&m, mount) {
            Ok(scan) => scans.push(scan),
            Err(_) => *report.invalid.entry(topics.scan.clone()).or_default() += 1,
        }
    }
    report.used.insert(topics.scan.clone(), scans.len());
    Ok(sorted(scans, |s| s.t_s, &topics.scan, report))
}

/// The laser localizer's estimates on `topic` (nav2 AMCL's `amcl_pose`) as
/// poses.csv rows with method `amcl`, sorted by time; empty when the bag
/// has no such topic. Non-finite positions or covariances and negative
/// variances are counted skips in `report.non_finite`.
pub fn amcl_poses_from_bag(bag: &Bag, topic: &str, report: &mut BagReport) -> Result<Vec<PoseEstimate>> {
    if !bag.has_topic(topic) {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    for (_, _, m) in decode_topic::<PoseWithCovarianceStamped>(bag, topic)? {
        match crate::laser::pose_estimate_of(&m, "amcl") {
            Some(e) => out.push(e),
            None => *report.non_finite.entry(topic.to_string()).or_default() += 1,
        }
    }
    report.used.insert(topic.to_string(), out.len());
    Ok(sorted(out, |e| e.t_s, topic, report))
}

fn sorted<T>(mut v: Vec<T>, t: impl Fn(&T) -> f64, topic: &str, report: &mut BagReport) -> Vec<T> {
    let mut latest = f64::NEG_INFINITY;
    let mut late = 0;
    for x in &v {
        if t(x) < latest {
            late += 1;
        }
        latest = latest.max(t(x));
    }
    if late > 0 {
        report.out_of_order.insert(topic.to_string(), late);
        v.sort_by(|a, b| t(a).total_cmp(&t(b)));
    }
    v
}

/// The beacons of a `BeaconMap` message, validated like beacons.csv.
pub fn beacons_from_map(map: &BeaconMap, topic: &str) -> Result<Vec<Beacon>> {
    let bad = |reason: String| BagError::Message { topic: topic.to_string(), index: 0, t_s: map.header.stamp.as_secs_f64(), reason };
    let mut out: Vec<Beacon> = Vec::with_capacity(map.beacons.len());
    for b in &map.beacons {
        if b.id.trim().is_empty() {
            return Err(bad("a beacon with an empty id".into()));
        }
        if out.iter().any(|o| o.id.0 == b.id) {
            return Err(bad(format!("beacon {} twice", b.id)));
        }
        if !(b.position.x.is_finite() && b.position.y.is_finite() && (!b.has_z || b.position.z.is_finite())) {
            return Err(bad(format!("beacon {}: non-finite position", b.id)));
        }
        let model = if b.has_model {
            Some(PathLossModel::new(b.rssi_at_1m, b.path_loss_exponent).map_err(|e| bad(format!("beacon {}: {e}", b.id)))?)
        } else {
            None
        };
        out.push(Beacon {
            id: BeaconId(b.id.clone()),
            position: Point2::new(b.position.x, b.position.y),
            z_m: b.has_z.then_some(b.position.z),
            model,
        });
    }
    if out.is_empty() {
        return Err(bad("an empty beacon map".into()));
    }
    Ok(out)
}

/// The `BeaconMap` message of `beacons` in `frame_id` at `stamp`.
pub fn beacon_map(beacons: &[Beacon], frame_id: &str, stamp: Time) -> BeaconMap {
    BeaconMap {
        header: Header { stamp, frame_id: frame_id.to_string() },
        beacons: beacons
            .iter()
            .map(|b| bm::Beacon {
                id: b.id.0.clone(),
                position: Point { x: b.position.x, y: b.position.y, z: b.z_m.unwrap_or(0.0) },
                has_z: b.z_m.is_some(),
                has_model: b.model.is_some(),
                rssi_at_1m: b.model.map_or(0.0, |m| m.rssi_at_1m_dbm),
                path_loss_exponent: b.model.map_or(0.0, |m| m.path_loss_exponent),
            })
            .collect(),
    }
}

/// The `nav_msgs/Odometry` of an odometry sample (zero twist and covariance:
/// a scenario records neither).
pub fn odometry_msg(o: &OdomSample, odom_frame: &str, base_frame: &str) -> Result<Odometry> {
    let p = o.pose_in_odom;
    Ok(Odometry {
        header: Header { stamp: Time::from_secs_f64(o.t_s)?, frame_id: odom_frame.to_string() },
        child_frame_id: base_frame.to_string(),
        pose: PoseWithCovariance {
            pose: Pose { position: Point { x: p.x, y: p.y, z: 0.0 }, orientation: Quaternion::from_yaw(p.theta) },
            covariance: [0.0; 36],
        },
        twist: Default::default(),
    })
}

/// The `LocationTag` of an RSSI sample.
pub fn location_tag_msg(r: &RssiSample, beacons: &[Beacon], receiver_frame: &str) -> Result<LocationTag> {
    let id = beacons.get(r.beacon).map(|b| b.id.0.clone()).ok_or_else(|| BagError::Encode {
        type_name: LocationTag::TYPE_NAME.into(),
        reason: format!("beacon index {} out of range ({} beacons)", r.beacon, beacons.len()),
    })?;
    Ok(LocationTag {
        header: Header { stamp: Time::from_secs_f64(r.t_s)?, frame_id: receiver_frame.to_string() },
        tag_id: id,
        group_id: 0,
        rssi: r.rssi_dbm,
    })
}

fn log_time(t: Time) -> u64 {
    // MCAP log times are unsigned; a scenario may start before zero, and
    // the header stamps keep the real time.
    u64::try_from(t.as_nanos()).unwrap_or(0)
}

/// Writes a scenario as an MCAP bag: the beacon map, the advertisements,
/// odometry and ground truth as messages in time order, and `extra`
/// files (calibration.csv, fingerprints.csv, scenario.yaml) as attachments.
/// Laser sweeps go on `topics.scan`, with `base_link -> laser` on
/// `topics.tf_static`, as [`write_scenario_mcap_with`] writes them.
pub fn write_scenario_mcap(path: &Path, s: &Scenario, topics: &Topics, extra: &[(String, Vec<u8>)]) -> Result<()> {
    write_scenario_mcap_with(path, s, topics, extra, &[])
}

/// [`write_scenario_mcap`], plus a laser localizer's estimates (an
/// `amcl_poses.csv`) on `topics.amcl` as `PoseWithCovarianceStamped` in
/// `map`. Laser sweeps are `sensor_msgs/LaserScan` in frame `laser`
/// (`laser_1`, `laser_2`... for further distinct mounts), the transforms
/// from `base_link` (the mounts) on `topics.tf_static` once at the start
/// when there are sweeps.
pub fn write_scenario_mcap_with(
    path: &Path,
    s: &Scenario,
    topics: &Topics,
    extra: &[(String, Vec<u8>)],
    amcl: &[PoseEstimate],
) -> Result<()> {
    enum Item {
        Rssi(usize),
        Odom(usize),
        Truth(usize),
        Scan(usize),
        Amcl(usize),
    }
    let mut items: Vec<(f64, Item)> = Vec::with_capacity(s.rssi.len() + s.odom.len() + s.truth.len());
    items.extend(s.rssi.iter().enumerate().map(|(i, r)| (r.t_s, Item::Rssi(i))));
    items.extend(s.odom.iter().enumerate().map(|(i, o)| (o.t_s, Item::Odom(i))));
    items.extend(s.truth.iter().enumerate().map(|(i, t)| (t.t_s, Item::Truth(i))));
    items.extend(s.scans.iter().enumerate().map(|(i, t)| (t.t_s, Item::Scan(i))));
    items.extend(amcl.iter().enumerate().map(|(i, t)| (t.t_s, Item::Amcl(i))));
    items.sort_by(|a, b| a.0.total_cmp(&b.0));
    let t0 = Time::from_secs_f64(items.first().map_or(0.0, |i| i.0))?;

    let mut rec = McapRecorder::create(path)?;
    rec.write(&topics.beacons, log_time(t0), &beacon_map(&s.beacons, "map", t0))?;
    let (mounts, scan_frames) = crate::laser::mount_frames(&s.scans, "base_link", t0);
    if !s.scans.is_empty() {
        rec.write(&topics.tf_static, log_time(t0), &TFMessage { transforms: mounts })?;
    }
    for (_, item) in &items {
        match *item {
            Item::Rssi(i) => {
                let m = location_tag_msg(&s.rssi[i], &s.beacons, "base_link")?;
                rec.write(&topics.rssi, log_time(m.header.stamp), &m)?;
            }
            Item::Odom(i) => {
                let m = odometry_msg(&s.odom[i], "odom", "base_link")?;
                rec.write(&topics.odom, log_time(m.header.stamp), &m)?;
            }
            Item::Truth(i) => {
                let t = &s.truth[i];
                let m = PoseStamped {
                    header: Header { stamp: Time::from_secs_f64(t.t_s)?, frame_id: "map".into() },
                    pose: Pose {
                        position: Point { x: t.x_m, y: t.y_m, z: 0.0 },
                        orientation: match t.theta_rad {
                            Some(th) => Quaternion::from_yaw(th),
                            None => Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 0.0 },
                        },
                    },
                };
                rec.write(&topics.truth, log_time(m.header.stamp), &m)?;
            }
            Item::Scan(i) => {
                let m = crate::laser::laser_scan_msg(&s.scans[i], &scan_frames[i])?;
                rec.write(&topics.scan, log_time(m.header.stamp), &m)?;
            }
            Item::Amcl(i) => {
                let m = crate::laser::pose_with_covariance_msg(&amcl[i], "map")?;
                rec.write(&topics.amcl, log_time(m.header.stamp), &m)?;
            }
        }
    }
    for (name, data) in extra {
        let media = if name.ends_with(".csv") { "text/csv" } else if name.ends_with(".yaml") { "application/yaml" } else { "application/octet-stream" };
        rec.attach(name, media, data)?;
    }
    rec.finish()
}
