//! Cross-checks with independent Python implementations (PyPI `rosbags`,
//! `mcap`, `mcap-ros2-support`), driven by `tests/peers/bag_peer.py`:
//! they read our MCAP with their own type definitions and re-encode every
//! message to the same bytes; they write MCAP, rosbag2 (sqlite3 and MCAP
//! storage) and ROS 1 bags (bz2, lz4, none) that we must read with the
//! right values.
//!
//! The Python comes from `BEACONLOC_ROS_PYTHON` (`.ci/run` makes a venv
//! and sets it). Without it the tests print why and pass, except under
//! `CI=true`, where a missing peer is a failure.

use std::path::{Path, PathBuf};
use std::process::Command;

use beaconloc_bag::convert::{scenario_from_bag, write_scenario_mcap, Topics};
use beaconloc_bag::read::{Bag, BagFormat};

fn python() -> Option<PathBuf> {
    match std::env::var_os("BEACONLOC_ROS_PYTHON") {
        Some(p) => Some(PathBuf::from(p)),
        None => {
            assert!(
                std::env::var("CI").as_deref() != Ok("true"),
                "CI=true but BEACONLOC_ROS_PYTHON is not set: .ci/run must install the ROS peers venv"
            );
            eprintln!("skipped: BEACONLOC_ROS_PYTHON is not set (a venv with rosbags, mcap, mcap-ros2-support)");
            None
        }
    }
}

fn manifest() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn msg_dir() -> PathBuf {
    manifest().join("../../ros/beaconloc_msgs/msg")
}

fn example() -> PathBuf {
    manifest().join("../../../shared/peers/example-scenario")
}

fn peer(py: &Path, args: &[&std::ffi::OsStr]) -> serde_json::Value {
    let out = Command::new(py).arg(manifest().join("tests/peers/bag_peer.py")).args(args).output().expect("run python");
    assert!(out.status.success(), "peer failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("peer JSON")
}

#[test]
fn python_peers_read_our_mcap_and_reencode_identical_bytes() {
    let Some(py) = python() else { return };
    let (s, _) = beaconloc_io::read_scenario(&example()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("s.mcap");
    let extra = vec![("calibration.csv".to_string(), std::fs::read(example().join("calibration.csv")).unwrap())];
    write_scenario_mcap(&bag, &s, &Topics::default(), &extra).unwrap();
    let v = peer(&py, &["read".as_ref(), bag.as_os_str(), msg_dir().as_os_str()]);

    let n = v["messages"].as_u64().unwrap();
    assert_eq!(n as usize, 1 + s.rssi.len() + s.odom.len() + s.truth.len());
    assert_eq!(v["profile"], "ros2");
    assert_eq!(v["schema_encodings"], serde_json::json!(["ros2msg"]));
    assert_eq!(v["message_encodings"], serde_json::json!(["cdr"]));
    assert_eq!(v["identical_mcap_ros2"].as_u64().unwrap(), n, "mcap-ros2-support re-encoded different bytes");
    assert_eq!(v["identical_rosbags"].as_u64().unwrap(), n, "rosbags re-encoded different bytes");
    assert_eq!(v["attachments"][0]["name"], "calibration.csv");

    let tags = &v["topics"]["/beacon_localization/location_tag"];
    assert_eq!(tags["type"], "beaconloc_msgs/msg/LocationTag");
    assert_eq!(tags["count"].as_u64().unwrap() as usize, s.rssi.len());
    let (first, last) = (&s.rssi[0], s.rssi.last().unwrap());
    assert_eq!(tags["first"]["tag_id"], s.beacons[first.beacon].id.0.as_str());
    assert_eq!(tags["first"]["rssi"].as_f64().unwrap(), first.rssi_dbm);
    let stamp = |j: &serde_json::Value| j[0].as_f64().unwrap() + j[1].as_f64().unwrap() * 1e-9;
    assert!((stamp(&tags["first"]["stamp"]) - first.t_s).abs() < 1e-9);
    assert!((stamp(&tags["last"]["stamp"]) - last.t_s).abs() < 1e-6);
    assert_eq!(tags["last"]["rssi"].as_f64().unwrap(), last.rssi_dbm);

    let odom = &v["topics"]["/odom"];
    assert_eq!(odom["type"], "nav_msgs/msg/Odometry");
    let o = s.odom.last().unwrap().pose_in_odom;
    assert_eq!(odom["last"]["x"].as_f64().unwrap(), o.x);
    assert_eq!(odom["last"]["y"].as_f64().unwrap(), o.y);
    let yaw = 2.0 * odom["last"]["qz"].as_f64().unwrap().atan2(odom["last"]["qw"].as_f64().unwrap());
    assert!((beaconloc::wrap_angle(yaw - o.theta)).abs() < 1e-12);

    let map = &v["topics"]["/beacon_localization/beacons"]["first"]["beacons"];
    for (b, j) in s.beacons.iter().zip(map.as_array().unwrap()) {
        assert_eq!(j[0], b.id.0.as_str());
        assert_eq!(j[1].as_f64().unwrap(), b.position.x);
        assert_eq!(j[2].as_f64().unwrap(), b.position.y);
        assert_eq!(j[5].as_bool().unwrap(), b.model.is_some());
        assert_eq!(j[6].as_f64().unwrap(), b.model.unwrap().rssi_at_1m_dbm);
    }
    let truth = &v["topics"]["/ground_truth"];
    assert_eq!(truth["count"].as_u64().unwrap() as usize, s.truth.len());
    assert_eq!(truth["first"]["x"].as_f64().unwrap(), s.truth[0].x_m);
}

/// The content bag_peer.py writes (its `content()` and `BEACONS`), recomputed.
struct PeerContent {
    tags: Vec<(f64, &'static str, f64)>,
    odom: Vec<(f64, f64, f64, f64)>,
    truth: Vec<(f64, f64, f64, f64)>,
}

fn peer_content() -> PeerContent {
    let t = |sec: i64, nsec: i64| (sec as f64) + (nsec as f64) * 1e-9;
    let tags = (0..60)
        .map(|k: i64| {
            (t(1_700_000_000 + k / 10, (k % 10) * 100_000_000 + 1234), ["A", "B", "C", "Z"][(k % 4) as usize], -60.0 - (k % 17) as f64 + 0.25)
        })
        .collect();
    let odom = (0..40)
        .map(|k: i64| (t(1_700_000_000 + k / 20, (k % 20) * 50_000_000), 0.01 * k as f64, -0.02 * k as f64, 0.05 * k as f64 - 1.0))
        .collect();
    let truth = (0..20)
        .map(|k: i64| (t(1_700_000_000 + k / 5, (k % 5) * 200_000_000), 3.0 + 0.1 * k as f64, 2.0 - 0.05 * k as f64, 0.3 - 0.1 * k as f64))
        .collect();
    PeerContent { tags, odom, truth }
}

#[test]
fn we_read_bags_written_by_rosbags_and_mcap_ros2() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let v = peer(&py, &["write".as_ref(), dir.path().as_os_str(), msg_dir().as_os_str()]);
    let written: Vec<String> = v["written"].as_array().unwrap().iter().map(|x| x.as_str().unwrap().to_string()).collect();
    assert_eq!(written, ["plain.mcap", "ros1_bz2.bag", "ros1_lz4.bag", "ros1_plain.bag", "rosbag2_mcap", "rosbag2_sqlite"]);
    let want = peer_content();
    for (name, format) in [
        ("plain.mcap", BagFormat::Mcap),
        ("rosbag2_sqlite", BagFormat::Rosbag2),
        ("rosbag2_mcap", BagFormat::Rosbag2),
        ("ros1_bz2.bag", BagFormat::Ros1),
        ("ros1_lz4.bag", BagFormat::Ros1),
        ("ros1_plain.bag", BagFormat::Ros1),
    ] {
        let path = dir.path().join(name);
        assert!(beaconloc_bag::read::is_bag(&path), "{name} not recognised as a bag");
        let bag = Bag::open(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(bag.format, format, "{name}");
        let (s, report, _) = scenario_from_bag(&bag, &Topics::default(), None).unwrap_or_else(|e| panic!("{name}: {e}"));

        let ids: Vec<&str> = s.beacons.iter().map(|b| b.id.0.as_str()).collect();
        assert_eq!(ids, ["A", "B", "C"], "{name}");
        assert_eq!((s.beacons[0].position.x, s.beacons[0].position.y), (1.0, 2.0));
        assert_eq!(s.beacons[1].z_m, Some(1.25), "{name}");
        assert_eq!(s.beacons[0].z_m, None, "{name}");
        let m = s.beacons[2].model.unwrap();
        assert_eq!((m.rssi_at_1m_dbm, m.path_loss_exponent), (-61.0, 1.8), "{name}");
        assert!(s.beacons[1].model.is_none(), "{name}");

        // The unknown tag Z is a counted skip.
        assert_eq!(report.unknown_beacons.get("Z"), Some(&15), "{name}");
        let tags: Vec<_> = want.tags.iter().filter(|t| t.1 != "Z").collect();
        assert_eq!(s.rssi.len(), tags.len(), "{name}");
        for (got, w) in s.rssi.iter().zip(&tags) {
            assert!((got.t_s - w.0).abs() < 1e-6, "{name}: t {} vs {}", got.t_s, w.0);
            assert_eq!(s.beacons[got.beacon].id.0, w.1, "{name}");
            assert_eq!(got.rssi_dbm, w.2, "{name}");
        }
        // Stamps to the nanosecond in the messages (an f64 of an epoch time holds about 0.2 us).
        let first = bag.on_topic("beacon_localization/location_tag").next().unwrap();
        let tag: beaconloc_bag::msg::beaconloc_msgs::LocationTag = first.decode().unwrap();
        assert_eq!((tag.header.stamp.sec, tag.header.stamp.nanosec, tag.group_id), (1_700_000_000, 1234, 7), "{name}");
        assert_eq!(tag.header.frame_id, "base_link", "{name}");

        assert_eq!(s.odom.len(), want.odom.len(), "{name}");
        for (got, w) in s.odom.iter().zip(&want.odom) {
            assert!((got.t_s - w.0).abs() < 1e-6);
            assert_eq!((got.pose_in_odom.x, got.pose_in_odom.y), (w.1, w.2), "{name}");
            assert!(beaconloc::wrap_angle(got.pose_in_odom.theta - w.3).abs() < 1e-12, "{name}");
        }
        assert_eq!(s.truth.len(), want.truth.len(), "{name}");
        for (got, w) in s.truth.iter().zip(&want.truth) {
            assert!((got.t_s - w.0).abs() < 1e-6);
            assert_eq!((got.x_m, got.y_m), (w.1, w.2), "{name}");
            assert!(beaconloc::wrap_angle(got.theta_rad.unwrap() - w.3).abs() < 1e-12, "{name}");
        }
        check_laser(name, &s, &bag, &report);
    }
}

/// The sweeps, mount and AMCL poses bag_peer.py writes (its `laser_content()`).
fn check_laser(name: &str, s: &beaconloc::Scenario, bag: &Bag, report: &beaconloc_bag::convert::BagReport) {
    use beaconloc_bag::laser::f64_of_f32;
    assert!(report.invalid.is_empty() && report.scans_without_mount.is_empty(), "{name}: {report}");
    assert_eq!(s.scans.len(), 10, "{name}");
    for (k, sc) in s.scans.iter().enumerate() {
        let t = (1_700_000_000 + k / 5) as f64 + ((k % 5) * 200_000_000 + 77) as f64 * 1e-9;
        assert!((sc.t_s - t).abs() < 1e-6, "{name}: t {} vs {t}", sc.t_s);
        let mut want: Vec<f64> = (0..7).map(|i| f64_of_f32((0.5 + 0.1 * k as f64 + 0.25 * i as f64) as f32)).collect();
        want[3] = f64::INFINITY;
        if k % 3 == 0 {
            want[5] = f64::INFINITY; // NaN, an erroneous reading, is no return
        }
        if k == 9 {
            want.reverse(); // written clockwise
        }
        assert_eq!(sc.ranges_m, want, "{name} scan {k}");
        let sp = &sc.spec;
        assert_eq!((sp.angle_min_rad, sp.angle_increment_rad, sp.n_beams), (-1.5, 0.5, 7), "{name} scan {k}");
        assert_eq!((sp.range_min_m, sp.range_max_m), (0.02, 4.0), "{name}");
        assert_eq!((sp.mount.x, sp.mount.y), (0.15, -0.05), "{name}");
        assert!((sp.mount.theta - 0.1).abs() < 1e-12, "{name}: {:?}", sp.mount);
    }
    let mut r = beaconloc_bag::convert::BagReport::default();
    let poses = beaconloc_bag::convert::amcl_poses_from_bag(bag, "/amcl_pose", &mut r).unwrap();
    assert_eq!(poses.len(), 5, "{name}");
    for (k, p) in poses.iter().enumerate() {
        let t = (1_700_000_000 + k / 2) as f64 + ((k % 2) * 500_000_000 + 9) as f64 * 1e-9;
        assert!((p.t_s - t).abs() < 1e-6, "{name}");
        assert_eq!((p.x_m, p.y_m, p.method.as_str()), (2.0 + 0.1 * k as f64, 1.0 - 0.2 * k as f64, "amcl"), "{name}");
        assert!(beaconloc::wrap_angle(p.theta_rad.unwrap() - 0.2 * k as f64).abs() < 1e-12, "{name}");
        assert_eq!(p.covariance, Some(beaconloc::Cov2 { xx: 0.04 + 0.01 * k as f64, yy: 0.09, xy: 0.005 }), "{name}");
    }
}

#[test]
fn python_peers_read_our_laser_scans_and_amcl_poses_identically() {
    use beaconloc::world::laser::{LaserScan, LaserSpec};
    let Some(py) = python() else { return };
    let (mut s, _) = beaconloc_io::read_scenario(&example()).unwrap();
    let t0 = s.rssi[0].t_s;
    let spec = LaserSpec { mount: beaconloc::Pose2::new(0.12, -0.03, 0.5), ..LaserSpec::urg_04lx() };
    s.scans = (0..5)
        .map(|k| {
            let ranges = (0..spec.n_beams)
                .map(|i| match (i + k) % 50 {
                    0 => f64::INFINITY,
                    1 => f64::NEG_INFINITY,
                    j => 0.02 + 0.001 * (j * 37 % 3000) as f64,
                })
                .collect();
            LaserScan::new(t0 + 0.1 * k as f64, spec, ranges).unwrap()
        })
        .collect();
    let other = LaserSpec { angle_min_rad: -1.0, angle_increment_rad: 0.25, n_beams: 9, range_min_m: 0.1, range_max_m: 30.0, mount: beaconloc::Pose2::default() };
    s.scans.push(LaserScan::new(t0 + 0.55, other, vec![1.5; 9]).unwrap());
    let amcl = vec![beaconloc::PoseEstimate {
        t_s: t0 + 0.2,
        x_m: 1.25,
        y_m: -0.5,
        theta_rad: Some(0.75),
        method: "amcl".into(),
        covariance: Some(beaconloc::Cov2 { xx: 0.04, yy: 0.09, xy: -0.01 }),
    }];
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("s.mcap");
    beaconloc_bag::convert::write_scenario_mcap_with(&bag, &s, &Topics::default(), &[], &amcl).unwrap();
    let v = peer(&py, &["read".as_ref(), bag.as_os_str(), msg_dir().as_os_str()]);
    let n = v["messages"].as_u64().unwrap();
    assert_eq!(n as usize, 1 + s.rssi.len() + s.odom.len() + s.truth.len() + s.scans.len() + 1 + amcl.len());
    assert_eq!(v["identical_mcap_ros2"].as_u64().unwrap(), n, "mcap-ros2-support re-encoded different bytes");
    assert_eq!(v["identical_rosbags"].as_u64().unwrap(), n, "rosbags re-encoded different bytes");

    let scan = &v["topics"]["/scan"];
    assert_eq!(scan["type"], "sensor_msgs/msg/LaserScan");
    assert_eq!(scan["count"].as_u64().unwrap(), 6);
    // float32 values; serde_json's default float parsing can be one f64 ulp
    // off, never enough to change the f32.
    let f = |j: &serde_json::Value| -> f32 {
        match j.as_str() {
            Some(t) => t.parse().unwrap(),
            None => j.as_f64().unwrap() as f32,
        }
    };
    let first = &scan["first"];
    assert_eq!(first["stamp"][2], "laser");
    assert_eq!(f(&first["angle_min"]), spec.angle_min_rad as f32);
    assert_eq!(f(&first["angle_increment"]), spec.angle_increment_rad as f32);
    assert_eq!(f(&first["angle_max"]), spec.angle(681) as f32);
    assert_eq!((f(&first["range_min"]), f(&first["range_max"])), (0.02, 4.0));
    let ranges: Vec<f32> = first["ranges"].as_array().unwrap().iter().map(f).collect();
    let want: Vec<f32> = s.scans[0].ranges_m.iter().map(|&r| r as f32).collect();
    assert_eq!(ranges, want);
    assert!(first["intensities"].as_array().unwrap().is_empty());
    let last = &scan["last"];
    assert_eq!(last["stamp"][2], "laser_1", "a second mount gets its own frame");
    assert_eq!(last["ranges"].as_array().unwrap().len(), 9);

    let tf = &v["topics"]["/tf_static"]["first"]["transforms"];
    assert_eq!(tf[0][0], "base_link");
    assert_eq!(tf[0][1], "laser");
    assert_eq!((tf[0][2].as_f64().unwrap(), tf[0][3].as_f64().unwrap()), (0.12, -0.03));
    assert!((2.0 * tf[0][4].as_f64().unwrap().atan2(tf[0][5].as_f64().unwrap()) - 0.5).abs() < 1e-12);
    assert_eq!(tf[1][1], "laser_1");

    let pose = &v["topics"]["/amcl_pose"]["first"];
    assert_eq!(pose["stamp"][2], "map");
    assert_eq!((pose["x"].as_f64().unwrap(), pose["y"].as_f64().unwrap()), (1.25, -0.5));
    let cov: Vec<f64> = pose["cov"].as_array().unwrap().iter().map(|c| c.as_f64().unwrap()).collect();
    assert_eq!((cov[0], cov[1], cov[6], cov[7]), (0.04, -0.01, -0.01, 0.09));
}
