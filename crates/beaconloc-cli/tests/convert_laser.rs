//! `beaconloc convert` with laser sweeps and AMCL poses, end to end:
//! folder (scans.csv, amcl_poses.csv) -> MCAP (/scan, /tf_static,
//! /amcl_pose) -> folder gives the same sweeps and poses; other topic names
//! are followed.


mod common;
use common::{bin, example, ok, run};

use std::path::{Path, PathBuf};


const SCANS: &str = "t,angle_min,angle_increment,range_min,range_max,ranges,mount_x,mount_y,mount_theta
100.5,-2.0944,0.00613592,0.02,4,1.25 inf 0.8 -inf 3.999 0.015,0.12,-0.03,0.5
100.25,-1.5,0.5,0.1,5.6,2.5 2.75 3,0,0,0
";

const AMCL: &str = "t,x,y,theta,method,var_x,var_y,cov_xy
100.2,1.5,2.25,0.3,amcl,0.04,0.09,-0.01
100.7,1.75,2.5,-3.1,amcl,0.0225,0.0625,0.005
";

/// A copy of the example scenario with sweeps and AMCL poses.
fn scenario(dir: &Path) -> PathBuf {
    let src = dir.join("src");
    std::fs::create_dir_all(&src).unwrap();
    for f in ["beacons.csv", "rssi.csv", "odom.csv", "truth.csv"] {
        std::fs::copy(example().join(f), src.join(f)).unwrap();
    }
    std::fs::write(src.join("scans.csv"), SCANS).unwrap();
    std::fs::write(src.join("amcl_poses.csv"), AMCL).unwrap();
    src
}

#[test]
fn sweeps_and_amcl_poses_cross_a_bag_and_come_back() {
    let dir = tempfile::tempdir().unwrap();
    let src = scenario(dir.path());
    let bag = dir.path().join("run.mcap");
    let back = dir.path().join("back");
    let out = run(bin().arg("convert").arg(&src).arg(&bag));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let log = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(log.contains("2 laser sweeps, 2 AMCL pose messages"), "{log}");
    let out = run(bin().arg("convert").arg(&bag).arg(&back));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let log = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(log.contains("2 laser sweeps, 2 AMCL poses"), "{log}");
    assert!(!log.contains("without a /tf_static transform"), "{log}");

    let mut r = beaconloc_io::LoadReport::default();
    let want = beaconloc_io::read_scans(&src.join("scans.csv"), &mut r).unwrap();
    let got = beaconloc_io::read_scans(&back.join("scans.csv"), &mut r).unwrap();
    assert_eq!(got.len(), 2);
    for (a, b) in got.iter().zip(&want) {
        // Up to 6 significant digits cross the float32 fields unchanged.
        assert_eq!((a.t_s, &a.ranges_m), (b.t_s, &b.ranges_m));
        assert_eq!((a.spec.angle_min_rad, a.spec.angle_increment_rad), (b.spec.angle_min_rad, b.spec.angle_increment_rad));
        assert_eq!((a.spec.range_min_m, a.spec.range_max_m), (b.spec.range_min_m, b.spec.range_max_m));
        assert_eq!((a.spec.mount.x, a.spec.mount.y), (b.spec.mount.x, b.spec.mount.y));
        assert!((a.spec.mount.theta - b.spec.mount.theta).abs() < 1e-12);
    }
    let want = beaconloc_io::read_poses(&src.join("amcl_poses.csv")).unwrap();
    let got = beaconloc_io::read_poses(&back.join("amcl_poses.csv")).unwrap();
    assert_eq!(got.len(), want.len());
    for (a, b) in got.iter().zip(&want) {
        assert_eq!((a.t_s, a.x_m, a.y_m, &a.method, a.covariance), (b.t_s, b.x_m, b.y_m, &b.method, b.covariance));
        assert!(beaconloc::wrap_angle(a.theta_rad.unwrap() - b.theta_rad.unwrap()).abs() < 1e-12);
    }
}

#[test]
fn other_topic_names_are_followed() {
    let dir = tempfile::tempdir().unwrap();
    let src = scenario(dir.path());
    let bag = dir.path().join("run.mcap");
    ok(bin().arg("convert").arg(&src).arg(&bag).args(["--scan-topic", "/robot1/scan", "--amcl-topic", "/robot1/amcl_pose"]));
    let b = beaconloc_bag::read::Bag::open(&bag).unwrap();
    let topics = b.topics();
    assert_eq!(topics["/robot1/scan"], ("sensor_msgs/msg/LaserScan".to_string(), 2));
    assert_eq!(topics["/robot1/amcl_pose"], ("geometry_msgs/msg/PoseWithCovarianceStamped".to_string(), 2));
    assert_eq!(topics["/tf_static"].1, 1);

    // With the default topics nothing is found, and nothing is made up.
    let back = dir.path().join("back");
    ok(bin().arg("convert").arg(&bag).arg(&back));
    assert!(!back.join("scans.csv").exists() && !back.join("amcl_poses.csv").exists());
    let back2 = dir.path().join("back2");
    ok(bin().arg("convert").arg(&bag).arg(&back2).args(["--scan-topic", "/robot1/scan", "--amcl-topic", "/robot1/amcl_pose"]));
    assert!(back2.join("scans.csv").exists() && back2.join("amcl_poses.csv").exists());
}

#[test]
fn a_bad_scans_file_is_named_on_convert() {
    let dir = tempfile::tempdir().unwrap();
    let src = scenario(dir.path());
    std::fs::write(src.join("scans.csv"), "t,angle_min,angle_increment,range_min,range_max,ranges\n1,0,0.1,0,4,1 2;5 3\n").unwrap();
    let out = run(bin().arg("convert").arg(&src).arg(dir.path().join("x.mcap")));
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("scans.csv line 2, column `ranges`: `2;5` is not a number: range 1 (0-based)"), "{err}");
}
