//! Scenario -> MCAP -> scenario on the independent example scenario, and
//! bad input: garbage files, missing topics and beacons.

use std::path::{Path, PathBuf};

use beaconloc_bag::convert::{scenario_from_bag, write_scenario_mcap, Topics};
use beaconloc_bag::read::ReadOptions;
use beaconloc_bag::read::Bag;
use beaconloc_bag::BagError;

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/peers/example-scenario")
}

#[test]
fn example_scenario_round_trips_through_mcap_exactly() {
    let (s, _) = beaconloc_io::read_scenario(&example()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let bag_path = dir.path().join("s.mcap");
    let extra: Vec<(String, Vec<u8>)> = ["calibration.csv", "fingerprints.csv", "scenario.yaml"]
        .iter()
        .map(|n| (n.to_string(), std::fs::read(example().join(n)).unwrap()))
        .collect();
    write_scenario_mcap(&bag_path, &s, &Topics::default(), &extra).unwrap();
    let bag = Bag::open(&bag_path).unwrap();
    let (back, report, meta) = scenario_from_bag(&bag, &Topics::default(), None).unwrap();
    // Times with up to 4 decimals, positions, RSSI, beacons and files come
    // back bit for bit; headings pass through a quaternion (to 1e-12 rad).
    assert_eq!(back.beacons, s.beacons);
    assert_eq!(back.rssi, s.rssi);
    assert_eq!(back.calibration, s.calibration);
    assert_eq!(back.fingerprints, s.fingerprints);
    assert_eq!(back.odom.len(), s.odom.len());
    for (a, b) in back.odom.iter().zip(&s.odom) {
        assert_eq!((a.t_s, a.pose_in_odom.x, a.pose_in_odom.y), (b.t_s, b.pose_in_odom.x, b.pose_in_odom.y));
        assert!(beaconloc::wrap_angle(a.pose_in_odom.theta - b.pose_in_odom.theta).abs() < 1e-12, "{a:?} vs {b:?}");
    }
    assert_eq!(back.truth.len(), s.truth.len());
    for (a, b) in back.truth.iter().zip(&s.truth) {
        assert_eq!((a.t_s, a.x_m, a.y_m), (b.t_s, b.x_m, b.y_m));
        assert!(beaconloc::wrap_angle(a.theta_rad.unwrap() - b.theta_rad.unwrap()).abs() < 1e-12, "{a:?} vs {b:?}");
    }
    assert!(report.unknown_beacons.is_empty() && report.non_finite.is_empty() && report.out_of_order.is_empty());
    assert_eq!(meta.as_deref(), Some(extra[2].1.as_slice()));
    assert_eq!(report.attachments, ["calibration.csv", "fingerprints.csv", "scenario.yaml"]);
}

#[test]
fn beacons_file_overrides_the_map_and_unknown_tags_are_counted() {
    let (s, _) = beaconloc_io::read_scenario(&example()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let bag_path = dir.path().join("s.mcap");
    write_scenario_mcap(&bag_path, &s, &Topics::default(), &[]).unwrap();
    let bag = Bag::open(&bag_path).unwrap();
    let only_a = vec![s.beacons[0].clone()];
    let (back, report, _) = scenario_from_bag(&bag, &Topics::default(), Some(only_a)).unwrap();
    assert_eq!(back.beacons.len(), 1);
    let a = s.rssi.iter().filter(|r| r.beacon == 0).count();
    assert_eq!(back.rssi.len(), a);
    let others: usize = report.unknown_beacons.values().sum();
    assert_eq!(others, s.rssi.len() - a);
}

#[test]
fn missing_topic_names_the_topics_there_are() {
    let (s, _) = beaconloc_io::read_scenario(&example()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let bag_path = dir.path().join("s.mcap");
    write_scenario_mcap(&bag_path, &s, &Topics::default(), &[]).unwrap();
    let bag = Bag::open(&bag_path).unwrap();
    let topics = Topics { rssi: "/robot1/beacon_localization/location_tag".into(), ..Topics::default() };
    let e = scenario_from_bag(&bag, &topics, None).unwrap_err();
    assert!(matches!(e, BagError::MissingTopic { .. }), "{e}");
    let text = e.to_string();
    assert!(text.contains("/beacon_localization/location_tag [beaconloc_msgs/msg/LocationTag"), "{text}");
}

#[test]
fn garbage_files_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in [
        ("junk.mcap", b"\x89MCAP0\r\n garbage garbage".to_vec()),
        ("junk.bag", b"#ROSBAG V2.0\nE\x00\x00\x00garbage".to_vec()),
        ("old.bag", b"#ROSBAG V1.2\n".to_vec()),
        ("text.txt", b"hello".to_vec()),
        ("junk.db3", b"SQLite format 3\0garbage".to_vec()),
    ] {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        let e = Bag::open(&p).unwrap_err();
        assert!(e.to_string().contains(name), "{name}: {e}");
    }
}

#[test]
fn a_scenario_folder_is_not_a_bag() {
    assert!(!beaconloc_bag::read::is_bag(&example()));
}

#[test]
fn a_flipped_bit_anywhere_in_an_mcap_is_an_error_naming_an_offset_never_a_panic() {
    // Issue 15: one flipped bit panicked with "capacity overflow", aborted
    // allocating 8e18 bytes, or silently changed RSSI values.
    let (s, _) = beaconloc_io::read_scenario(&example()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.mcap");
    write_scenario_mcap(&good, &s, &Topics::default(), &[]).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let bad = dir.path().join("bad.mcap");
    let step = bytes.len() / 97;
    let mut refused = 0;
    for k in 0..97 {
        let mut b = bytes.clone();
        b[8 + k * step] ^= 1 << (k % 8);
        std::fs::write(&bad, &b).unwrap();
        let e = Bag::open(&bad).expect_err("a flipped bit must not read as a good bag");
        assert!(e.to_string().contains("bad.mcap"), "{e}");
        refused += 1;
        // Without CRC checks the lengths are still bounded: an error or a
        // bag, never an allocation of exabytes (which would abort the test).
        let _ = Bag::open_with(&bad, ReadOptions { check_crc: false });
    }
    assert_eq!(refused, 97);
    let e = Bag::open(&{
        let mut b = bytes.clone();
        let mid = b.len() / 3;
        b[mid] ^= 0x10;
        std::fs::write(&bad, &b).unwrap();
        bad.clone()
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("at or before byte"), "{e}");
}
