//! `beaconloc ros` end to end (needs the `ros` feature):
//! - replaying the independent example scenario through the node gives the
//!   poses of `beaconloc locate` on the folder, bit for bit (read back from
//!   the node's MCAP recording);
//! - live over DDS with Cyclone DDS (PyPI `cyclonedds`) as the ROS 2 peer,
//!   both inside a network namespace with only loopback (`unshare -n`):
//!   odometry and advertisements go in, bl_pose, tf, tf_static and
//!   distances come out, with the right values;
//! - bad parameter files are usage errors naming the parameter.
#![cfg(feature = "ros")]

mod common;
use common::{bin, example, ok_stderr as ok};

use std::path::{Path, PathBuf};
use std::process::Command;

use beaconloc_bag::msg::geometry_msgs::PoseWithCovarianceStamped;
use beaconloc_bag::read::Bag;


fn python() -> Option<PathBuf> {
    common::ros_python()
}

fn poses_csv(path: &Path) -> Vec<(f64, f64, f64)> {
    beaconloc_io::read_poses(path).unwrap().into_iter().map(|p| (p.t_s, p.x_m, p.y_m)).collect()
}

fn recorded_poses(bag: &Path) -> Vec<(f64, f64, f64)> {
    let bag = Bag::open(bag).unwrap();
    bag.on_topic("/beacon_localization/bl_pose")
        .map(|m| {
            let p: PoseWithCovarianceStamped = beaconloc_bag::cdr::decode(&m.data).unwrap();
            (p.header.stamp.as_secs_f64(), p.pose.pose.position.x, p.pose.pose.position.y)
        })
        .collect()
}

#[test]
fn replay_through_the_node_gives_locates_poses() {
    let dir = tempfile::tempdir().unwrap();
    for (method, filter) in [("pf", "ab"), ("trilat-gn", "ma5"), ("knn3", "ab")] {
        let params = dir.path().join(format!("{method}.yaml"));
        std::fs::write(&params, format!("beacon_localization:\n  ros__parameters:\n    method: {method}\n    filter: {filter}\n    seed: 3\n")).unwrap();
        let bag = dir.path().join(format!("{method}.mcap"));
        ok(bin().arg("ros").arg("--replay").arg(example()).args(["--speed", "0", "--no-dds", "--params"]).arg(&params).arg("--record").arg(&bag));
        let csv = dir.path().join(format!("{method}.csv"));
        ok(bin().arg("locate").arg(example()).args(["--method", method, "--filter", filter, "--seed", "3", "--out"]).arg(&csv));
        let (node, offline) = (recorded_poses(&bag), poses_csv(&csv));
        assert!(offline.len() > 300, "{method}: {}", offline.len());
        assert_eq!(node.len(), offline.len(), "{method}");
        for (a, b) in node.iter().zip(&offline) {
            assert!((a.0 - b.0).abs() < 1e-9, "{method}: t {} vs {}", a.0, b.0);
            assert_eq!((a.1, a.2), (b.1, b.2), "{method} at t = {}", b.0);
        }
    }
}

#[test]
fn bad_parameters_are_usage_errors_naming_them() {
    let dir = tempfile::tempdir().unwrap();
    for (yaml, name) in [("particles: -5", "particles"), ("filtre: ab", "filtre"), ("method: magic", "method")] {
        let p = dir.path().join("p.yaml");
        std::fs::write(&p, format!("beacon_localization:\n  ros__parameters:\n    {yaml}\n")).unwrap();
        let out = bin().arg("ros").arg("--params").arg(&p).arg("--replay").arg(example()).arg("--no-dds").output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{yaml}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(name), "{yaml}: {err}");
    }
}

/// Runs the DDS peer's live mode (`peer_args` before its operands) against
/// the node with `params` (a ros__parameters body) and three beacons, in a
/// loopback-only network namespace; the peer's JSON report.
fn live_peer(py: &Path, peer_args: &[&str], params_body: &str) -> serde_json::Value {
    for tool in ["unshare", "ip"] {
        let found = Command::new("sh").args(["-c", &format!("command -v {tool}")]).output().is_ok_and(|o| o.status.success());
        assert!(found, "{tool} is needed for the network namespace (util-linux, iproute2)");
    }
    let dir = tempfile::tempdir().unwrap();
    let beacons = dir.path().join("beacons.csv");
    std::fs::write(&beacons, "id,x,y,rssi_at_1m,path_loss_exponent\nA,0,0,-59,2\nB,6,0,-59,2\nC,0,6,-59,2\n").unwrap();
    let params = dir.path().join("params.yaml");
    std::fs::write(&params, format!("beacon_localization:\n  ros__parameters:\n{params_body}")).unwrap();
    let cyclone = dir.path().join("cyclonedds.xml");
    std::fs::write(&cyclone, r#"<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces></General></Domain></CycloneDDS>"#).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/dds_peer.py");
    // Only loopback in a fresh network namespace: nothing leaves the machine.
    let out = Command::new("unshare")
        .args(["-n", "sh", "-c", r#"ip link set lo up multicast on && ip route add 224.0.0.0/4 dev lo && exec "$0" "$@""#])
        .arg(py)
        .arg(&script)
        .args(peer_args)
        .arg(env!("CARGO_BIN_EXE_beaconloc"))
        .arg(&params)
        .arg(&beacons)
        .env("CYCLONEDDS_URI", format!("file://{}", cyclone.display()))
        .env("ROS_DOMAIN_ID", "0")
        .output()
        .unwrap();
    assert!(out.status.success(), "peer failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The numbers of the node's summary line holding `key`, in order.
fn summary_numbers(log: &str, key: &str) -> Vec<usize> {
    let line = log.lines().find(|l| l.contains(key)).unwrap_or_else(|| panic!("no `{key}` line in {log}"));
    line.split(|c: char| !c.is_ascii_digit()).filter(|t| !t.is_empty()).map(|t| t.parse().unwrap()).collect()
}

#[test]
fn live_over_dds_with_cyclonedds() {
    let Some(py) = python() else { return };
    let v = live_peer(&py, &[], "    method: pf\n    filter: ab\n    group_id: 7\n");
    let log = v["node_stderr"].as_str().unwrap();
    eprintln!("matched after {} s\n{log}", v["matched_after_s"]);
    assert_eq!(v["node_exit"], 0, "{log}");
    // 60 rounds of 3 known tags and 1 unknown, and 60 odometry messages, were
    // sent; the node reads best effort, so allow a few lost on a loaded machine
    // (here every one arrives: "received 240 location_tag (60 unknown ...), 60 odometry").
    let n = summary_numbers(log, "poses; received");
    // poses, tags, unknown, other group, odometry, unusable, dropped
    let (tags, unknown, odom) = (n[1], n[2], n[4]);
    assert!((228..=240).contains(&tags), "{log}");
    assert!(unknown * 4 <= tags + 3 && unknown * 4 + 12 >= tags, "{log}");
    assert!((57..=60).contains(&odom), "{log}");
    assert!(log.contains("0 other group") && log.contains("(0 unusable)"), "{log}");

    // bl_pose: the particle filter ticks on the peer's odometry (at least once a
    // second when parked), so every pose carries one of its stamps (to the
    // 0.24 us an f64 of an epoch time resolves).
    let sent: Vec<f64> = v["sent_odom"].as_array().unwrap().iter().map(|s| s[0].as_f64().unwrap() + s[1].as_f64().unwrap() * 1e-9).collect();
    let poses = v["poses"].as_array().unwrap();
    assert!(poses.len() >= 4, "{} poses", poses.len());
    for p in poses {
        let t = p[0].as_f64().unwrap() + p[1].as_f64().unwrap() * 1e-9;
        assert!(sent.iter().any(|s| (s - t).abs() < 1e-6), "pose at {t} is not at an odometry stamp");
        assert_eq!(p[2], "map");
        let cov: Vec<f64> = p[5].as_array().unwrap().iter().map(|c| c.as_f64().unwrap()).collect();
        assert!(cov[0] > 0.0 && cov[7] > 0.0 && cov[0] * cov[7] > cov[1] * cov[1] && cov[1] == cov[6]);
        assert!(cov[35] > 0.0 && cov[14] == 1e6);
    }
    let last = poses.last().unwrap();
    let (x, y) = (last[3].as_f64().unwrap(), last[4].as_f64().unwrap());
    assert!(((x - 2.0).powi(2) + (y - 3.0).powi(2)).sqrt() < 1.0, "last pose ({x}, {y}), robot at (2, 3)");

    // tf: map -> odom with each pose (odometry at the origin: the pose itself).
    let tf = v["tf"].as_array().unwrap();
    assert_eq!(tf.len(), poses.len());
    assert_eq!((tf[0][0].as_str(), tf[0][1].as_str()), (Some("map"), Some("odom")));
    assert!((tf.last().unwrap()[2].as_f64().unwrap() - x).abs() < 1e-12);

    // tf_static: one frame per beacon, at its position.
    let st = v["tf_static"].as_array().unwrap();
    for (id, bx, by) in [("A", 0.0, 0.0), ("B", 6.0, 0.0), ("C", 0.0, 6.0)] {
        let t = st.iter().find(|t| t[1] == format!("beacon_{id}")).unwrap_or_else(|| panic!("no beacon_{id} in {st:?}"));
        assert_eq!((t[0].as_str(), t[2].as_f64(), t[3].as_f64()), (Some("map"), Some(bx), Some(by)));
    }

    // distances/ab: the exact RSSI the peer sent, and the true ranges from (2, 3).
    let d = v["distances"].as_array().unwrap().iter().find(|d| d[2].as_array().unwrap().len() == 3).expect("distances with 3 beacons");
    assert_eq!(d[1], "alpha-beta:0.35:0.02");
    for b in d[2].as_array().unwrap() {
        let (bx, by) = (b[4].as_f64().unwrap(), b[5].as_f64().unwrap());
        let range = ((bx - 2.0f64).powi(2) + (by - 3.0f64).powi(2)).sqrt();
        assert!((b[1].as_f64().unwrap() - (-59.0 - 20.0 * range.log10())).abs() < 1e-9, "{b:?}");
        assert!((b[2].as_f64().unwrap() - range).abs() < 1e-9, "{b:?}");
        assert!(b[3].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn an_initialpose_from_the_peer_moves_the_filter_and_bad_ones_are_refused() {
    let Some(py) = python() else { return };
    let v = live_peer(&py, &["--initialpose"], "    method: pf\n    filter: ab\n    group_id: 7\n");
    let log = v["node_stderr"].as_str().unwrap();
    assert_eq!(v["node_exit"], 0, "{log}");
    assert!(log.contains("3 initialpose received, 1 applied, 2 refused"), "{log}");
    let sent = &v["initialpose_sent"][0];
    let t_init = sent[0].as_f64().unwrap() + sent[1].as_f64().unwrap() * 1e-9;
    let poses: Vec<(f64, f64, f64)> = v["poses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p[0].as_f64().unwrap() + p[1].as_f64().unwrap() * 1e-9, p[3].as_f64().unwrap(), p[4].as_f64().unwrap()))
        .collect();
    let dist = |p: &(f64, f64, f64), x: f64, y: f64| ((p.1 - x).powi(2) + (p.2 - y).powi(2)).sqrt();
    // Before: at the robot, (2, 3), as the RSSI says. The first estimate after
    // the initial pose: at it, (5, 5), 3.6 m away.
    let before: Vec<_> = poses.iter().filter(|p| p.0 < t_init).collect();
    let after: Vec<_> = poses.iter().filter(|p| p.0 > t_init).collect();
    assert!(!before.is_empty() && !after.is_empty(), "{poses:?}");
    assert!(dist(before.last().unwrap(), 2.0, 3.0) < 1.0, "{poses:?}");
    assert!(dist(after[0], 5.0, 5.0) < 0.5, "first pose after the initial pose {:?}, all {poses:?}", after[0]);
}

#[test]
fn garbage_on_every_subscribed_topic_is_counted_and_never_stops_the_node() {
    let Some(py) = python() else { return };
    let v = live_peer(&py, &["--garbage"], "    method: pf\n    filter: ab\n    group_id: 7\n    supervise: true\n");
    let log = v["node_stderr"].as_str().unwrap();
    eprintln!("{log}");
    assert_eq!(v["node_exit"], 0, "{log}");
    let g = &v["garbage"];
    for topic in ["location_tag", "odom", "amcl_pose"] {
        assert!(g["matched"][topic].as_u64().unwrap() >= 1, "the garbage writer on {topic} never matched: {g}");
    }
    // skipped: bad stamps; undecodable (location_tag, odometry, amcl_pose)
    let skipped = summary_numbers(log, "samples that did not decode");
    let (bad_stamps, tag_bad, odom_bad, amcl_bad) = (skipped[0], skipped[2], skipped[3], skipped[4]);
    let n = summary_numbers(log, "poses; received");
    // poses, tags, unknown, other group, odometry, unusable, dropped
    let (tags, odom, unusable, dropped) = (n[1] - 50, n[4] - 20, n[5], n[6]);
    // The 50 advertisements and 20 odometry messages with absurd values
    // (RSSI 81, +-1e308, NaN; nanoseconds 1.5e9; x = 1e308, zero quaternion)
    // are each counted where they are refused.
    assert_eq!(bad_stamps, 10, "{log}");
    assert_eq!(unusable, 20, "{log}");
    assert!(dropped >= 40, "{log}");
    let sent = |t: &str| g["sent"][t].as_u64().unwrap() as usize;
    // Every garbage sample is accounted for: it did not decode, or it decoded
    // (into absurd values) and was received and checked like any other; the
    // node reads best effort, so allow a few lost.
    assert!(tag_bad > sent("location_tag") / 2, "{log}");
    assert!(odom_bad > sent("odom") / 2 && amcl_bad > sent("amcl_pose") / 2, "{log}");
    assert!(tag_bad + tags >= sent("location_tag") + 228 && tag_bad + tags <= sent("location_tag") + 240, "{log}");
    assert!(odom_bad + odom >= sent("odom") + 57 && odom_bad + odom <= sent("odom") + 60, "{log}");
    // The valid messages after the garbage still localize the robot at (2, 3).
    let poses = v["poses"].as_array().unwrap();
    assert!(poses.len() >= 4, "{} poses", poses.len());
    let last = poses.last().unwrap();
    let (x, y) = (last[3].as_f64().unwrap(), last[4].as_f64().unwrap());
    assert!(((x - 2.0).powi(2) + (y - 3.0).powi(2)).sqrt() < 1.0, "last pose ({x}, {y}), robot at (2, 3)");
    assert!(poses.iter().all(|p| p[3].as_f64().unwrap().is_finite() && p[4].as_f64().unwrap().is_finite()));
}

/// Beacons of the scan-chain tests: ids (locationTAG tag ids) and positions.
const CHAIN_IDS: [&str; 3] = ["C4:7C:8D:6A:12:01", "C4:7C:8D:6A:12:02", "C4:7C:8D:6A:12:03"];
const CHAIN_AT: [(f64, f64); 3] = [(0.0, 0.0), (6.0, 0.0), (0.0, 6.0)];
const CHAIN_ROUNDS: usize = 30;

/// The RSSI the mock sends for beacon `i` in round `k` (the robot parked at
/// (2, 3): each beacon's model RSSI there, whole dBm, varied a little).
fn chain_rssi(i: usize, k: usize) -> i16 {
    let (x, y) = CHAIN_AT[i];
    (-59.0 - 20.0 * ((x - 2.0f64).powi(2) + (y - 3.0f64).powi(2)).sqrt().log10()).round() as i16 - (k % 3) as i16
}

/// `ros --scan` (`--scan-only` when `only`) with the BlueZ mock as the radio
/// and the Cyclone peer in a loopback-only network namespace: the mock sends
/// CHAIN_ROUNDS rounds of the three beacons and one unknown locationTAG;
/// gives the peer's report and the beacons.csv text.
fn scan_chain(py: &Path, mock_py: &str, dir: &Path, only: bool) -> (serde_json::Value, String) {
    scan_chain_with(py, mock_py, dir, only, 5.0, "", CHAIN_ROUNDS)
}

/// [`scan_chain`] for `seconds`, with `extra` parameter lines and `rounds`
/// rounds of advertisements, 120 ms apart.
fn scan_chain_with(py: &Path, mock_py: &str, dir: &Path, only: bool, seconds: f64, extra: &str, rounds: usize) -> (serde_json::Value, String) {
    let (ids, at) = (CHAIN_IDS, CHAIN_AT);
    let mut csv = String::from("id,x,y,rssi_at_1m,path_loss_exponent\n");
    for (id, (x, y)) in ids.iter().zip(at) {
        csv += &format!("{id},{x},{y},-59,2\n");
    }
    let beacons = dir.join("beacons.csv");
    std::fs::write(&beacons, &csv).unwrap();
    let params = dir.join("params.yaml");
    std::fs::write(&params, format!("beacon_localization:\n  ros__parameters:\n    method: pf\n    filter: ab\n    group_id: 7\n{extra}")).unwrap();
    let cyclone = dir.join("cyclonedds.xml");
    std::fs::write(&cyclone, r#"<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces></General></Domain></CycloneDDS>"#).unwrap();
    let mock = beaconloc_ble::mock::MockBluez::start(mock_py).unwrap();
    mock.add_adapter("hci0").unwrap();
    let frame = |last: u8| beaconloc_adv::Frame::LocationTag(beaconloc_adv::LocationTag::new(7, [0xC4, 0x7C, 0x8D, 0x6A, 0x12, last]));
    let paths: Vec<String> = (0..3).map(|i| mock.add_beacon("hci0", ids[i], 0, &frame(i as u8 + 1)).unwrap()).collect();
    let other = mock.add_beacon("hci0", "C4:7C:8D:6A:12:09", 0, &frame(9)).unwrap();
    let ready = dir.join("ready");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/dds_peer.py");
    // The peer and the node in a loopback-only network namespace; the mocked
    // bluetoothd's bus is a socket file, reachable from inside it.
    let peer = Command::new("unshare")
        .args(["-n", "sh", "-c", r#"ip link set lo up multicast on && ip route add 224.0.0.0/4 dev lo && exec "$0" "$@""#])
        .arg(py)
        .arg(&script)
        .arg("--scan-chain")
        .arg(env!("CARGO_BIN_EXE_beaconloc"))
        .arg(&params)
        .arg(&beacons)
        .arg(&ready)
        .arg(seconds.to_string())
        .arg(if only { "only" } else { "full" })
        .env("CYCLONEDDS_URI", format!("file://{}", cyclone.display()))
        .env("ROS_DOMAIN_ID", "0")
        .env("DBUS_SYSTEM_BUS_ADDRESS", mock.bus_address())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while !ready.exists() {
        assert!(t0.elapsed().as_secs() < 60, "the peer never matched the node");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    // And a locationTAG of the same group that is not in beacons.csv.
    let mut sent_at = Vec::new();
    for k in 0..rounds {
        let mut rows: Vec<(String, i16)> = (0..3).map(|i| (paths[i].clone(), chain_rssi(i, k))).collect();
        sent_at.push(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs_f64());
        rows.push((other.clone(), -50));
        mock.advertise_many(&rows).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(120));
    }
    let out = peer.wait_with_output().unwrap();
    assert!(out.status.success(), "peer failed: {}", String::from_utf8_lossy(&out.stderr));
    let mut v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v["advertised_at"] = serde_json::json!(sent_at);
    (v, csv)
}

/// Every advertisement of a known beacon reached the peer as a location_tag
/// with its RSSI, group and frame, in order.
fn assert_all_tags(v: &serde_json::Value) {
    let tags = v["tags"].as_array().unwrap();
    assert_eq!(tags.len(), 3 * CHAIN_ROUNDS);
    for (i, id) in CHAIN_IDS.iter().enumerate() {
        let mine: Vec<i64> = tags.iter().filter(|t| t[3] == *id).map(|t| t[5].as_f64().unwrap() as i64).collect();
        let want: Vec<i64> = (0..CHAIN_ROUNDS).map(|k| chain_rssi(i, k) as i64).collect();
        assert_eq!(mine, want, "{id}");
    }
    assert!(tags.iter().all(|t| t[4] == 7 && t[2] == "base_link"));
}

#[test]
fn the_thesis_chain_live_the_node_scans_publishes_location_tag_and_localizes_with_peer_odometry() {
    let Some(py) = python() else { return };
    let Some(mock_py) = beaconloc_ble::mock::tools_or_skip("the_thesis_chain_live") else { return };
    let dir = tempfile::tempdir().unwrap();
    let (v, csv) = scan_chain(&py, &mock_py, dir.path(), false);
    let rounds = CHAIN_ROUNDS;
    let log = v["node_stderr"].as_str().unwrap();
    eprintln!("{log}");
    assert_eq!(v["node_exit"], 0, "{log}");
    // Every advertisement of a known beacon reached the peer as a
    // location_tag with its RSSI; the unknown one was counted, not published.
    let scan = summary_numbers(log, "scanner:");
    assert_eq!((scan[0], scan[1], scan[2]), (3 * rounds, rounds, 0), "{log}");
    assert_all_tags(&v);
    let tags = v["tags"].as_array().unwrap();
    // bl_pose, fused with the peer's odometry, near the robot.
    let poses = v["poses"].as_array().unwrap();
    assert!(poses.len() >= 3, "{} poses; {log}", poses.len());
    let last = poses.last().unwrap();
    let (x, y) = (last[2].as_f64().unwrap(), last[3].as_f64().unwrap());
    assert!(((x - 2.0).powi(2) + (y - 3.0).powi(2)).sqrt() < 1.5, "last pose ({x}, {y}), robot at (2, 3)");
    // `locate` on the same samples: the tags the node published and the
    // odometry the peer sent, as a scenario folder.
    let scen = dir.path().join("recorded");
    std::fs::create_dir_all(&scen).unwrap();
    std::fs::write(scen.join("beacons.csv"), &csv).unwrap();
    let secs = |sec: &serde_json::Value, ns: &serde_json::Value| sec.as_f64().unwrap() + ns.as_f64().unwrap() * 1e-9;
    let mut rows = String::from("t,beacon,rssi\n");
    for t in tags {
        rows += &format!("{},{},{}\n", beaconloc_io::format_f64(secs(&t[0], &t[1])), t[3].as_str().unwrap(), t[5]);
    }
    std::fs::write(scen.join("rssi.csv"), rows).unwrap();
    let mut odom = String::from("t,x,y,theta\n");
    for o in v["sent_odom"].as_array().unwrap() {
        odom += &format!("{},0,0,0\n", beaconloc_io::format_f64(secs(&o[0], &o[1])));
    }
    std::fs::write(scen.join("odom.csv"), odom).unwrap();
    let off = dir.path().join("offline.csv");
    ok(bin().arg("locate").arg(&scen).args(["--method", "pf", "--filter", "ab", "--out"]).arg(&off));
    let offline = beaconloc_io::read_poses(&off).unwrap();
    let live: Vec<(f64, f64, f64)> = poses.iter().map(|p| (secs(&p[0], &p[1]), p[2].as_f64().unwrap(), p[3].as_f64().unwrap())).collect();
    let same = live.iter().filter(|l| offline.iter().any(|o| (o.t_s - l.0).abs() < 1e-6 && (o.x_m - l.1).abs() < 1e-9 && (o.y_m - l.2).abs() < 1e-9)).count();
    eprintln!("{same} of {} live poses equal locate's on the recorded samples ({} offline poses)", live.len(), offline.len());
    // The node's reorder buffer feeds the samples in locate's order, so every
    // live pose is locate's, bit for bit.
    assert_eq!(same, live.len(), "live {live:?}\noffline {offline:?}");
    eprintln!("{}", chain_latency(&v));
}

/// Latency (measured, never asserted: timing on a loaded CI machine says
/// nothing) of a scan-chain run: from the mock sending the newest
/// advertisement a pose could use (the last round sent before the pose's
/// stamp) to the pose's arrival at the peer. It includes the node's reorder
/// buffer (`tick_latency_s`, 0.2 s) and the wait for the odometry sample
/// that ticks the filter.
fn chain_latency(v: &serde_json::Value) -> String {
    let secs = |sec: &serde_json::Value, ns: &serde_json::Value| sec.as_f64().unwrap() + ns.as_f64().unwrap() * 1e-9;
    let sent: Vec<f64> = v["advertised_at"].as_array().unwrap().iter().map(|t| t.as_f64().unwrap()).collect();
    let poses = v["poses"].as_array().unwrap();
    // Poses while the mock advertises (after it stops, the newest
    // advertisement only gets older).
    let last_sent = sent.iter().copied().fold(f64::NAN, f64::max);
    let mut lat: Vec<f64> = poses
        .iter()
        .filter_map(|p| {
            let stamp = secs(&p[0], &p[1]);
            let newest = sent.iter().copied().filter(|s| *s <= stamp).fold(f64::NAN, f64::max);
            (newest.is_finite() && stamp <= last_sent + 0.12).then(|| p[4].as_f64().unwrap() - newest)
        })
        .collect();
    let mut age: Vec<f64> = poses.iter().map(|p| p[4].as_f64().unwrap() - secs(&p[0], &p[1])).collect();
    if lat.is_empty() || age.is_empty() {
        return "latency: no poses".into();
    }
    lat.sort_by(f64::total_cmp);
    age.sort_by(f64::total_cmp);
    let q = |v: &[f64], f: f64| v[((v.len() as f64 * f) as usize).min(v.len() - 1)];
    format!(
        "latency, advertisement at the mock to bl_pose at the peer: p50 {:.3} s, p99 {:.3} s, max {:.3} s over {} poses; pose age on arrival (arrival - stamp): p50 {:.3} s, p99 {:.3} s",
        q(&lat, 0.5),
        q(&lat, 0.99),
        lat[lat.len() - 1],
        lat.len(),
        q(&age, 0.5),
        q(&age, 0.99)
    )
}

/// The latency of the live chain at 2000 particles, the filter ticking on
/// every odometry sample (10 Hz; `update_max_interval_s: 0.1`), over a
/// minute. Run by hand, not in CI (it only prints):
/// `cargo test --release -p beaconloc-cli --features ros --test ros -- --ignored latency --nocapture`
#[test]
#[ignore = "a measurement, run by hand (a minute): prints the latency"]
fn latency_of_the_thesis_chain_at_2000_particles() {
    let Some(py) = python() else { return };
    let Some(mock_py) = beaconloc_ble::mock::tools_or_skip("latency_of_the_thesis_chain") else { return };
    let dir = tempfile::tempdir().unwrap();
    let (v, _) = scan_chain_with(&py, &mock_py, dir.path(), false, 60.0, "    particles: 2000\n    update_max_interval_s: 0.1\n", 480);
    let log = v["node_stderr"].as_str().unwrap();
    assert_eq!(v["node_exit"], 0, "{log}");
    eprintln!("{}", chain_latency(&v));
}

#[test]
fn scan_only_publishes_every_advertisement_and_localizes_nothing() {
    let Some(py) = python() else { return };
    let Some(mock_py) = beaconloc_ble::mock::tools_or_skip("scan_only_publishes_every_advertisement") else { return };
    let dir = tempfile::tempdir().unwrap();
    let (v, _) = scan_chain(&py, &mock_py, dir.path(), true);
    let log = v["node_stderr"].as_str().unwrap();
    assert_eq!(v["node_exit"], 0, "{log}");
    assert_all_tags(&v);
    // known, published, other senders, dropped
    let scan = summary_numbers(log, "scanner:");
    assert_eq!((scan[0], scan[1], scan[2], scan[3]), (3 * CHAIN_ROUNDS, 3 * CHAIN_ROUNDS, CHAIN_ROUNDS, 0), "{log}");
    assert!(v["poses"].as_array().unwrap().is_empty(), "{log}");
}

#[test]
fn foxglove_client_receives_and_decodes_the_node_messages() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("pf.csv");
    ok(bin().arg("locate").arg(example()).args(["--method", "pf", "--out"]).arg(&csv));
    let offline = poses_csv(&csv);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/foxglove_client.py");
    let out = Command::new(&py).arg(&script).arg(env!("CARGO_BIN_EXE_beaconloc")).arg(example()).output().unwrap();
    assert!(out.status.success(), "client failed: {}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["subprotocol"], "foxglove.sdk.v1");
    assert_eq!(v["node_exit"], 0);
    for c in v["channels"].as_array().unwrap() {
        assert_eq!((c["encoding"].as_str(), c["schemaEncoding"].as_str()), (Some("cdr"), Some("ros2msg")), "{c}");
    }
    let m = &v["messages"];
    // bl_pose: the offline poses (the client joins a little after the start).
    let poses = m["/beacon_localization/bl_pose"].as_array().unwrap();
    assert!(poses.len() >= 20, "{}", poses.len());
    for p in poses {
        let t = p[0].as_f64().unwrap() + p[1].as_f64().unwrap() * 1e-9;
        let row = offline.iter().find(|r| (r.0 - t).abs() < 1e-9).unwrap_or_else(|| panic!("no offline pose at {t}"));
        // JSON carries the f64s; serde_json's default parser may land one ulp off.
        assert!((p[3].as_f64().unwrap() - row.1).abs() < 1e-12 && (p[4].as_f64().unwrap() - row.2).abs() < 1e-12, "{p} vs {row:?}");
        assert_eq!(p[2], "map");
        assert!(p[5].as_f64().unwrap() > 0.0 && p[6].as_f64().unwrap() > 0.0);
    }
    let markers = m["/beacon_localization/markers"][0].as_array().unwrap();
    assert_eq!(markers.len(), 6);
    let labels: Vec<&str> = markers.iter().filter(|k| k[2] == 9).map(|k| k[3].as_str().unwrap()).collect();
    assert_eq!(labels, ["A", "B", "C"]);
    let st = m["/tf_static"][0].as_array().unwrap();
    assert_eq!(st[1], serde_json::json!(["map", "beacon_B", 7.95, 3.2486]));
    let cloud = &m["/beacon_localization/particle_cloud"][0];
    assert_eq!((cloud[0].as_str(), cloud[1].as_u64()), (Some("map"), Some(500)));
}

#[test]
fn replay_over_dds_gives_locates_poses_to_cyclonedds() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("pf.csv");
    ok(bin().arg("locate").arg(example()).args(["--method", "pf", "--out"]).arg(&csv));
    let offline = poses_csv(&csv);
    let cyclone = dir.path().join("cyclonedds.xml");
    std::fs::write(&cyclone, r#"<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces></General></Domain></CycloneDDS>"#).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/dds_peer.py");
    let out = Command::new("unshare")
        .args(["-n", "sh", "-c", r#"ip link set lo up multicast on && ip route add 224.0.0.0/4 dev lo && exec "$0" "$@""#])
        .arg(&py)
        .arg(&script)
        .arg("--replay")
        .arg(env!("CARGO_BIN_EXE_beaconloc"))
        .arg(example())
        .env("CYCLONEDDS_URI", format!("file://{}", cyclone.display()))
        .env("ROS_DOMAIN_ID", "0")
        .output()
        .unwrap();
    assert!(out.status.success(), "peer failed: {}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let log = v["node_stderr"].as_str().unwrap();
    assert_eq!(v["node_exit"], 0, "{log}");
    assert!(log.contains("1 subscriber(s) of /beacon_localization/bl_pose"), "{log}");
    let poses = v["poses"].as_array().unwrap();
    // Reliable, and the node waited for the match: every pose arrives, in order.
    assert_eq!(poses.len(), offline.len(), "{log}");
    for (p, row) in poses.iter().zip(&offline) {
        let t = p[0].as_f64().unwrap() + p[1].as_f64().unwrap() * 1e-9;
        assert!((t - row.0).abs() < 1e-9, "{t} vs {}", row.0);
        assert!((p[2].as_f64().unwrap() - row.1).abs() < 1e-12 && (p[3].as_f64().unwrap() - row.2).abs() < 1e-12, "{p} vs {row:?}");
    }
}

#[test]
fn recorded_node_bag_with_a_map_reads_identically_in_rosbags_and_mcap_ros2() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let scen = dir.path().join("scen");
    std::fs::create_dir(&scen).unwrap();
    for f in ["beacons.csv", "rssi.csv", "odom.csv", "calibration.csv"] {
        std::fs::copy(example().join(f), scen.join(f)).unwrap();
    }
    // An 8 x 6 m room at 0.5 m per pixel: walls black, inside white.
    let (w, h) = (16usize, 12usize);
    let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
    for r in 0..h {
        for c in 0..w {
            pgm.push(if r == 0 || c == 0 || r == h - 1 || c == w - 1 { 0 } else { 254 });
        }
    }
    std::fs::write(scen.join("lab.pgm"), pgm).unwrap();
    std::fs::write(scen.join("map.yaml"), "image: lab.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
    let bag = dir.path().join("node.mcap");
    let log = ok(bin().arg("ros").arg("--replay").arg(&scen).args(["--speed", "0", "--no-dds", "--record"]).arg(&bag));
    assert!(log.contains("map: ") && log.contains("on /map"), "{log}");

    let b = Bag::open(&bag).unwrap();
    let m = b.on_topic("/map").next().expect("a /map message");
    let grid: beaconloc_bag::msg::nav_msgs::OccupancyGrid = beaconloc_bag::cdr::decode(&m.data).unwrap();
    assert_eq!((grid.info.width, grid.info.height, grid.info.resolution), (16, 12, 0.5));
    assert_eq!(grid.data.iter().filter(|&&c| c == 100).count(), 2 * 16 + 2 * 10);
    assert_eq!(grid.header.frame_id, "map");

    // Every message the node recorded (poses, tf, markers, particles, map, ...)
    // decodes in both peers and re-encodes to the same bytes.
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../beaconloc-bag/tests/peers/bag_peer.py");
    let msgs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../ros/beaconloc_msgs/msg");
    let out = Command::new(&py).arg(&script).arg("read").arg(&bag).arg(&msgs).output().unwrap();
    assert!(out.status.success(), "peer failed: {}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let n = v["messages"].as_u64().unwrap();
    assert_eq!(n as usize, b.messages.len());
    assert_eq!(v["identical_rosbags"].as_u64().unwrap(), n);
    assert_eq!(v["identical_mcap_ros2"].as_u64().unwrap(), n);
    for t in ["/map", "/tf", "/tf_static", "/beacon_localization/markers", "/beacon_localization/particle_cloud", "/beacon_localization/distances/ab", "/beacon_localization/bl_pose"] {
        assert!(v["topics"][t]["count"].as_u64().unwrap_or(0) > 0, "{t} missing");
    }
}

/// The first `t_end_s` seconds of the example scenario, in a new folder.
fn example_head(dir: &Path, t_end_s: f64) -> PathBuf {
    let (mut s, _) = beaconloc_io::read_scenario(&example()).unwrap();
    s.rssi.retain(|r| r.t_s <= t_end_s);
    s.odom.retain(|o| o.t_s <= t_end_s);
    s.truth.retain(|t| t.t_s <= t_end_s);
    let out = dir.join("head");
    beaconloc_io::write_scenario(&out, &s).unwrap();
    out
}

fn stamp(p: &serde_json::Value) -> f64 {
    p[0].as_f64().unwrap() + p[1].as_f64().unwrap() * 1e-9
}

/// Runs dds_peer.py --supervise MODE against `beaconloc ros --replay --supervise`.
fn supervise_over_dds(py: &Path, mode: &str, scenario: &Path, params: &Path, dir: &Path) -> serde_json::Value {
    let cyclone = dir.join("cyclonedds.xml");
    std::fs::write(&cyclone, r#"<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces></General></Domain></CycloneDDS>"#).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/dds_peer.py");
    let out = Command::new("unshare")
        .args(["-n", "sh", "-c", r#"ip link set lo up multicast on && ip route add 224.0.0.0/4 dev lo && exec "$0" "$@""#])
        .arg(py)
        .arg(&script)
        .args(["--supervise", mode, env!("CARGO_BIN_EXE_beaconloc")])
        .arg(scenario)
        .arg(params)
        .env("CYCLONEDDS_URI", format!("file://{}", cyclone.display()))
        .env("ROS_DOMAIN_ID", "0")
        .output()
        .unwrap();
    assert!(out.status.success(), "peer failed: {}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["node_exit"], 0, "{}", v["node_stderr"]);
    v
}

#[test]
fn supervise_over_dds_reinitializes_a_far_amcl_once_and_an_agreeing_one_never() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let scenario = example_head(dir.path(), 60.0);
    // Replayed 10x faster than recorded, the peer's amcl_pose (stamped with
    // the last bl_pose it received) lags the node's clock by up to ~2
    // recorded seconds: a wider max age than the live default of 1 s.
    let params = dir.path().join("params.yaml");
    std::fs::write(&params, "beacon_localization:\n  ros__parameters:\n    supervisor_max_age_s: 3.0\n").unwrap();

    let v = supervise_over_dds(&py, "far", &scenario, &params, dir.path());
    let log = v["node_stderr"].as_str().unwrap();
    eprintln!("far: {} amcl_pose sent\n{log}", v["amcl_sent"]);
    assert!(log.contains("supervising /amcl_pose"), "{log}");
    let poses = v["poses"].as_array().unwrap();
    let inits = v["initialposes"].as_array().unwrap();
    assert!(poses.len() > 40, "{} poses", poses.len());
    // One re-initialization: AMCL (the peer) takes it and agrees from then on.
    assert_eq!(inits.len(), 1, "{log}");
    assert!(log.contains(" 1 re-initializations"), "{log}");
    let init = &inits[0];
    let t = stamp(init);
    // After the hold (3 s of recorded time) from the first comparable fix.
    let t0 = stamp(&poses[0]);
    eprintln!("initialpose at t = {t:.3} s, first bl_pose at {t0:.3} s");
    assert!(t >= t0 + 3.0 && t <= t0 + 15.0, "initialpose at {t}, first bl_pose at {t0}");
    // At the node's own BLE fix of that instant, with its covariance plus the 1 m floor.
    let fix = poses.iter().find(|p| (stamp(p) - t).abs() < 1e-6).unwrap_or_else(|| panic!("no bl_pose at {t}"));
    assert_eq!(init[2], "map");
    assert_eq!((init[3].as_f64(), init[4].as_f64()), (fix[3].as_f64(), fix[4].as_f64()));
    let (ci, cf) = (init[7].as_array().unwrap(), fix[7].as_array().unwrap());
    let c = |a: &Vec<serde_json::Value>, i: usize| a[i].as_f64().unwrap();
    assert!((c(ci, 0) - (c(cf, 0) + 1.0)).abs() < 1e-12 && (c(ci, 7) - (c(cf, 7) + 1.0)).abs() < 1e-12, "{ci:?} vs {cf:?}");
    assert_eq!((c(ci, 1), c(ci, 6)), (c(cf, 1), c(cf, 1)));
    // Yaw: AMCL's (the peer's identity quaternion) with pi^2/3, or the particles' own when tight.
    let uniform = std::f64::consts::PI.powi(2) / 3.0;
    if (c(ci, 35) - uniform).abs() < 1e-12 {
        assert_eq!((init[5].as_f64(), init[6].as_f64()), (Some(0.0), Some(1.0)));
    } else {
        assert!(c(ci, 35) <= 0.09 && c(ci, 35) == c(cf, 35), "{ci:?}");
    }

    let v = supervise_over_dds(&py, "agree", &scenario, &params, dir.path());
    let log = v["node_stderr"].as_str().unwrap();
    eprintln!("agree: {} amcl_pose sent\n{log}", v["amcl_sent"]);
    assert_eq!(v["initialposes"].as_array().unwrap().len(), 0, "{log}");
    let line = log.lines().find(|l| l.starts_with("supervisor: ")).unwrap_or_else(|| panic!("no supervisor summary in {log}"));
    let comparisons: usize = line.split(", ").find(|f| f.ends_with(" comparisons")).and_then(|f| f.split(' ').next()).unwrap().parse().unwrap();
    assert!(comparisons > 20 && line.contains(" 0 re-initializations"), "{line}");
}

#[test]
fn supervise_without_dds_is_a_usage_error() {
    let out = bin().args(["ros", "--supervise", "--no-dds", "--replay"]).arg(example()).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs DDS"));
}

/// Stand-ins for the `launch` modules a ROS 2 install provides, enough to
/// run the bringup launch file's logic: it yields the command it starts.
const LAUNCH_STUB: &str = r#"
import json, runpy, sys, types
class LaunchConfiguration:
    def __init__(self, name): self.name = name
    def perform(self, context): return context[self.name]
class DeclareLaunchArgument:
    def __init__(self, name, default_value=None, description=""): self.name, self.default = name, default_value
class ExecuteProcess:
    def __init__(self, cmd, **kw): self.cmd = cmd
class OpaqueFunction:
    def __init__(self, function): self.function = function
class LaunchDescription:
    def __init__(self, entities): self.entities = entities
launch = types.ModuleType("launch"); launch.LaunchDescription = LaunchDescription
actions = types.ModuleType("launch.actions")
actions.DeclareLaunchArgument, actions.ExecuteProcess, actions.OpaqueFunction = DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
subs = types.ModuleType("launch.substitutions"); subs.LaunchConfiguration = LaunchConfiguration
sys.modules.update({"launch": launch, "launch.actions": actions, "launch.substitutions": subs})
ld = runpy.run_path(sys.argv[1])["generate_launch_description"]()
context = {e.name: e.default for e in ld.entities if isinstance(e, DeclareLaunchArgument)}
context.update(json.loads(sys.argv[2]))
fn = [e for e in ld.entities if isinstance(e, OpaqueFunction)][0]
print(json.dumps(fn.function(context)[0].cmd))
"#;

#[test]
fn the_bringup_package_parameters_load_and_its_launch_file_starts_a_valid_command() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let bringup = root.join("ros/beaconloc_bringup");
    let params = bringup.join("config/robot.yaml");
    beaconloc_ros::params::NodeParams::from_yaml_file(&params).unwrap().validate().unwrap();
    // The nav2_amcl drop-in's parameters: fused, managed, odometry from tf.
    let fused = beaconloc_ros::params::NodeParams::from_yaml_file(&bringup.join("config/fused.yaml")).unwrap().validate().unwrap();
    assert!(fused.fused.is_some() && fused.params.managed && fused.params.odom_source == "tf");
    let launch = bringup.join("launch/beaconloc.launch.py");
    let beacons = root.join("examples/example-scenario/beacons.csv");
    for (scan, want_scan) in [("false", false), ("true", true)] {
        let args = serde_json::json!({"beacons_file": beacons, "scan": scan, "beaconloc": env!("CARGO_BIN_EXE_beaconloc")});
        let out = Command::new("python3").args(["-c", LAUNCH_STUB]).arg(&launch).arg(args.to_string()).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let cmd: Vec<String> = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(cmd[1..3], ["ros", "--params"]);
        assert_eq!(Path::new(&cmd[3]).canonicalize().unwrap(), params.canonicalize().unwrap(), "the package's own parameters by default");
        assert_eq!(cmd.contains(&"--scan".to_string()), want_scan, "{cmd:?}");
        // Every flag it passes is one the node knows (clap stops at --help
        // only after the flags before it parsed).
        let check = Command::new(&cmd[0]).args(&cmd[1..]).arg("--help").output().unwrap();
        assert!(check.status.success(), "{cmd:?}: {}", String::from_utf8_lossy(&check.stderr));
    }
}

#[test]
fn a_managed_node_publishes_only_while_active_and_takes_each_lifecycle_transition() {
    let Some(py) = python() else { return };
    let v = live_peer(&py, &["--lifecycle"], "    method: pf\n    filter: ab\n    group_id: 7\n    managed: true\n    autostart: false\n");
    let log = v["node_stderr"].as_str().unwrap();
    eprintln!("{log}");
    let s = &v["steps"];
    // Unconfigured, then inactive: nothing published (not even the latched
    // beacon frames), an activate before configure refused.
    assert_eq!((s["initial_state"].as_u64(), s["poses_unconfigured"].as_u64()), (Some(1), Some(0)), "{s}");
    assert_eq!((&s["activate_unconfigured"], &s["configure"]), (&serde_json::json!(false), &serde_json::json!(true)), "{s}");
    assert_eq!((s["state_after_configure"].as_u64(), s["poses_inactive"].as_u64(), s["tf_static_inactive"].as_u64()), (Some(2), Some(0), Some(0)), "{s}");
    assert_eq!(s["available_inactive"], serde_json::json!(["activate", "cleanup", "shutdown"]));
    // Active: bl_pose (the robot is parked: the filter updates every
    // update_max_interval_s, 1 s, over the 3 s fed) and the static frames.
    assert_eq!((&s["activate"], s["state_after_activate"].as_u64()), (&serde_json::json!(true), Some(3)), "{s}");
    assert!(s["poses_active"].as_u64().unwrap() >= 2 && s["tf_static_active"].as_u64().unwrap() >= 1, "{s}");
    // Deactivated: none after (half a second for what was in flight).
    assert_eq!((&s["deactivate"], s["poses_after_deactivate"].as_u64()), (&serde_json::json!(true), Some(0)), "{s}");
    assert_eq!((&s["cleanup"], s["state_after_cleanup"].as_u64(), &s["shutdown"]), (&serde_json::json!(true), Some(1), &serde_json::json!(true)), "{s}");
    // Shutdown ends the node by itself, cleanly.
    assert_eq!(v["node_exit"], 0, "{log}");
    assert_eq!(
        v["events"],
        serde_json::json!([[1, "configure", 1, 2], [3, "activate", 2, 3], [4, "deactivate", 3, 2], [2, "cleanup", 2, 1], [5, "shutdown", 1, 4]])
    );
    assert!(log.contains("inputs dropped while the managed node was not active"), "{log}");
}
