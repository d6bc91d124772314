//! `beaconloc convert` and `beaconloc locate BAG`, end to end on the
//! independent example scenario.

mod common;
use common::{bin, example, ok_stderr as ok, run};

use std::path::Path;


#[test]
fn locate_reads_a_bag_as_it_reads_the_folder() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("run.mcap");
    let back = dir.path().join("back");
    ok(bin().arg("convert").arg(example()).arg(&bag));
    let log = ok(bin().arg("convert").arg(&bag).arg(&back));
    assert!(log.contains("9833 RSSI"), "{log}");
    for f in ["beacons.csv", "rssi.csv", "odom.csv", "truth.csv", "calibration.csv", "fingerprints.csv", "scenario.yaml"] {
        assert!(back.join(f).exists(), "{f} missing");
    }
    assert_eq!(std::fs::read(back.join("rssi.csv")).unwrap(), std::fs::read(example().join("rssi.csv")).unwrap());

    let poses = |input: &Path, methods: &str, name: &str| -> Vec<u8> {
        let out = dir.path().join(name);
        ok(bin().arg("locate").arg(input).args(["--method", methods, "--filter", "ab,ma5", "--out"]).arg(&out));
        std::fs::read(out).unwrap()
    };
    // Trilateration and fingerprinting use RSSI only, which crosses the bag bit for bit.
    assert_eq!(poses(&bag, "trilat-gn,knn3", "a.csv"), poses(&example(), "trilat-gn,knn3", "b.csv"));
    // The particle filter also uses odometry headings, which pass through a
    // quaternion (1e-16 rad): the bag and the folder converted from it agree exactly.
    assert_eq!(poses(&bag, "pf", "c.csv"), poses(&back, "pf", "d.csv"));

    // The default output sits beside the bag.
    ok(bin().arg("locate").arg(&bag).args(["--method", "trilat-gn"]));
    assert!(dir.path().join("run.poses.csv").exists());
}

#[test]
fn locate_on_a_bag_without_the_topic_names_the_topics() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("run.mcap");
    ok(bin().arg("convert").arg(example()).arg(&bag));
    let out = run(bin().arg("locate").arg(&bag).args(["--rssi-topic", "/robot7/beacon_localization/location_tag"]));
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no topic `/robot7/beacon_localization/location_tag`"), "{err}");
    assert!(err.contains("/odom [nav_msgs/msg/Odometry, 7657]"), "{err}");
}

#[test]
fn locate_on_a_bag_with_a_beacons_file() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("run.mcap");
    ok(bin().arg("convert").arg(example()).arg(&bag));
    let log = ok(bin().arg("locate").arg(&bag).arg("--beacons").arg(example().join("beacons.csv")).args(["--method", "trilat-gn"]));
    assert!(log.contains("beacons from the beacons file"), "{log}");
}

#[test]
fn convert_refuses_an_output_that_is_not_mcap() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(bin().arg("convert").arg(example()).arg(dir.path().join("x.bag")));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("name the output *.mcap"));
}
