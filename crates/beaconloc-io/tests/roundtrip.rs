//! Writing then reading gives back the same data; writers refuse what the
//! readers would reject and never leave a half-written or stale file.

use std::fs;

use beaconloc::{
    Beacon, BeaconId, CalibrationSample, Cov2, FingerprintRow, OdomSample, PathLossModel, Point2, PoseEstimate,
    Pose2, RssiSample, Scenario, TruthSample,
};
use beaconloc_io::{format_f64, read_poses, read_scenario, write_beacons, write_poses, write_scenario, IoError};
use proptest::prelude::*;

/// Any finite f64, including subnormals, zeros and extremes.
fn finite() -> impl Strategy<Value = f64> {
    use proptest::num::f64::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    prop_oneof![
        (POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO),
        -100.0..100.0f64,
        (-1000i32..1000).prop_map(|i| f64::from(i) / 8.0),
    ]
}

/// [`finite`] within what the readers accept as a coordinate.
fn coord() -> impl Strategy<Value = f64> {
    finite().prop_filter("a coordinate", |v| v.abs() <= beaconloc::MAX_COORD_M)
}

/// [`finite`] within what the readers accept as times of one scenario.
fn time() -> impl Strategy<Value = f64> {
    finite().prop_filter("a time of one run", |v| v.abs() <= 1e6)
}

/// An RSSI a BLE receiver can report, on a 1/8 dB grid and anywhere.
fn rssi() -> impl Strategy<Value = f64> {
    let (lo, hi) = beaconloc::RSSI_RANGE_DBM;
    prop_oneof![lo..=hi, (-1016i32..=160).prop_map(|i| f64::from(i) / 8.0)]
}

fn positive() -> impl Strategy<Value = f64> {
    use proptest::num::f64::{NORMAL, POSITIVE, SUBNORMAL};
    prop_oneof![POSITIVE | NORMAL | SUBNORMAL, 0.01..50.0f64]
}

fn beacon(i: usize) -> impl Strategy<Value = Beacon> {
    // Ids start with `b{i}|` so they are unique and never start or end with
    // whitespace; the middle may hold commas, quotes and spaces, which the
    // writer must quote.
    (
        "[A-Za-z0-9:,\" _-]{0,8}",
        coord(),
        coord(),
        proptest::option::of(coord()),
        proptest::option::of((rssi(), positive().prop_filter("an exponent", |n| *n <= beaconloc_io::MAX_PATH_LOSS_EXPONENT))),
    )
        .prop_map(move |(name, x, y, z_m, model)| Beacon {
            id: BeaconId(format!("b{i}|{name}|")),
            position: Point2::new(x, y),
            z_m,
            model: model.map(|(a, n)| PathLossModel::new(a, n).expect("finite a, positive n")),
        })
}

fn sorted<T>(mut v: Vec<T>, t: impl Fn(&T) -> f64) -> Vec<T> {
    v.sort_by(|a, b| t(a).total_cmp(&t(b)));
    v
}

fn scenario() -> impl Strategy<Value = Scenario> {
    (1usize..5)
        .prop_flat_map(|n| {
            let beacons: Vec<_> = (0..n).map(beacon).collect();
            (
                beacons,
                proptest::collection::vec((time(), 0..n, rssi()), 0..20),
                proptest::collection::vec((time(), coord(), coord(), finite()), 0..20),
                proptest::collection::vec((time(), coord(), coord(), proptest::option::of(finite())), 0..20),
                proptest::collection::vec((0..n, positive().prop_filter("a distance", |d| *d <= beaconloc::MAX_COORD_M), rssi()), 0..10),
                proptest::collection::vec((coord(), coord(), 0..n, rssi()), 0..10),
            )
        })
        .prop_map(|(beacons, rssi, odom, truth, calibration, fingerprints)| Scenario {
            beacons,
            rssi: sorted(rssi.into_iter().map(|(t_s, beacon, rssi_dbm)| RssiSample { t_s, beacon, rssi_dbm }).collect(), |r| r.t_s),
            odom: sorted(
                odom.into_iter().map(|(t_s, x, y, th)| OdomSample { t_s, pose_in_odom: Pose2::new(x, y, th) }).collect(),
                |o| o.t_s,
            ),
            truth: sorted(
                truth.into_iter().map(|(t_s, x_m, y_m, theta_rad)| TruthSample { t_s, x_m, y_m, theta_rad }).collect(),
                |t| t.t_s,
            ),
            calibration: calibration
                .into_iter()
                .map(|(beacon, distance_m, rssi_dbm)| CalibrationSample { beacon, distance_m, rssi_dbm })
                .collect(),
            fingerprints: fingerprints
                .into_iter()
                .map(|(x_m, y_m, beacon, rssi_dbm)| FingerprintRow { x_m, y_m, beacon, rssi_dbm })
                .collect(),
            scans: Vec::new(),
        })
}

fn pose() -> impl Strategy<Value = PoseEstimate> {
    (
        finite(),
        coord(),
        coord(),
        proptest::option::of(finite()),
        "[a-z][a-z_ -]{0,10}[a-z]",
        proptest::option::of((0.0..10.0f64, 0.0..10.0f64, -5.0..5.0f64)),
    )
        .prop_map(|(t_s, x_m, y_m, theta_rad, method, cov)| PoseEstimate {
            t_s,
            x_m,
            y_m,
            theta_rad,
            method,
            covariance: cov.map(|(xx, yy, xy)| Cov2 { xx, yy, xy }),
        })
}

/// Bit-exact comparison: `Debug` prints the shortest round-trip form of
/// every f64 and tells -0.0 from 0.0, which `PartialEq` does not.
fn bits(s: &impl std::fmt::Debug) -> String {
    format!("{s:?}")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn scenario_round_trips_through_a_folder(s in scenario()) {
        let dir = tempfile::tempdir().expect("tempdir");
        write_scenario(dir.path(), &s).expect("write");
        let (back, report) = read_scenario(dir.path()).expect("read");
        prop_assert_eq!(bits(&back), bits(&s));
        prop_assert!(report.is_clean(), "{}", report);
        let leftovers: Vec<_> = fs::read_dir(dir.path()).expect("list").filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp")).collect();
        prop_assert!(leftovers.is_empty());
    }

    #[test]
    fn poses_round_trip(poses in proptest::collection::vec(pose(), 0..20)) {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("poses.csv");
        write_poses(&path, &poses).expect("write");
        prop_assert_eq!(bits(&read_poses(&path).expect("read")), bits(&poses));
    }

    #[test]
    fn format_f64_is_lossless(x in finite()) {
        let text = format_f64(x);
        prop_assert_eq!(text.parse::<f64>().expect("parses").to_bits(), x.to_bits());
        let plain = x.to_string();
        prop_assert!(text.len() <= plain.len());
    }
}

fn small_scenario() -> Scenario {
    Scenario {
        beacons: vec![Beacon::new("A", 0.0, 0.0), Beacon::new("B", 4.0, 0.0)],
        rssi: vec![RssiSample { t_s: 0.0, beacon: 1, rssi_dbm: -70.0 }],
        truth: vec![TruthSample { t_s: 0.0, x_m: 1.0, y_m: 1.0, theta_rad: None }],
        ..Scenario::default()
    }
}

#[test]
fn empty_series_are_not_written_and_stale_files_are_removed() {
    let dir = tempfile::tempdir().expect("tempdir");
    fs::write(dir.path().join("odom.csv"), "t,x,y,theta\n0,9,9,9\n").expect("stale file");
    fs::write(dir.path().join("scenario.yaml"), "name: keep me\n").expect("metadata");
    let s = small_scenario();
    write_scenario(dir.path(), &s).expect("write");
    let mut names: Vec<String> =
        fs::read_dir(dir.path()).expect("list").map(|e| e.expect("entry").file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["beacons.csv", "rssi.csv", "scenario.yaml", "truth.csv"]);
    assert_eq!(fs::read_to_string(dir.path().join("beacons.csv")).expect("read"), "id,x,y\nA,0,0\nB,4,0\n");
    assert_eq!(fs::read_to_string(dir.path().join("truth.csv")).expect("read"), "t,x,y\n0,1,1\n");
    assert_eq!(read_scenario(dir.path()).expect("read").0, s);
}

#[test]
fn write_scenario_creates_nested_folders() {
    let dir = tempfile::tempdir().expect("tempdir");
    let nested = dir.path().join("a/b/c");
    write_scenario(&nested, &small_scenario()).expect("write");
    assert!(nested.join("beacons.csv").is_file());
}

#[test]
fn refused_value_leaves_the_folder_untouched() {
    let dir = tempfile::tempdir().expect("tempdir");
    let good = small_scenario();
    write_scenario(dir.path(), &good).expect("write");
    let before = fs::read_to_string(dir.path().join("rssi.csv")).expect("read");

    let mut bad = good.clone();
    bad.beacons[0].position.x = 7.0;
    bad.rssi.push(RssiSample { t_s: 1.0, beacon: 0, rssi_dbm: f64::NAN });
    let e = write_scenario(dir.path(), &bad).unwrap_err();
    assert!(matches!(&e, IoError::Unwritable { line: 3, column, .. } if column == "rssi"), "{e:?}");
    assert!(e.to_string().contains("rssi.csv line 3, column `rssi`"), "{e}");
    // Neither the valid beacons.csv nor the refused rssi.csv was replaced.
    assert_eq!(read_scenario(dir.path()).expect("read").0, good);
    assert_eq!(fs::read_to_string(dir.path().join("rssi.csv")).expect("read"), before);
    assert!(fs::read_dir(dir.path()).expect("list").all(|e| !e.expect("entry").path().to_string_lossy().ends_with(".tmp")));
}

#[test]
fn writer_refuses_what_the_reader_would_reject() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut s = small_scenario();
    s.rssi[0].beacon = 5;
    let e = write_scenario(dir.path(), &s).unwrap_err();
    assert!(e.to_string().contains("rssi.csv line 2, column `beacon`: cannot write beacon index 5"), "{e}");

    let mut s = small_scenario();
    s.calibration.push(CalibrationSample { beacon: 0, distance_m: 0.0, rssi_dbm: -59.0 });
    let e = write_scenario(dir.path(), &s).unwrap_err();
    assert!(e.to_string().contains("calibration.csv line 2, column `distance`"), "{e}");

    let path = dir.path().join("beacons.csv");
    for (beacons, needle) in [
        (vec![Beacon::new("A", 0.0, 0.0), Beacon::new("A", 1.0, 0.0)], "line 3, column `id`: cannot write beacon id `A` twice"),
        (vec![Beacon::new(" A", 0.0, 0.0)], "line 2, column `id`"),
        (vec![Beacon::new("", 0.0, 0.0)], "line 2, column `id`: cannot write an empty beacon id"),
        (vec![], "at least one"),
        (vec![Beacon::new("A", f64::INFINITY, 0.0)], "line 2, column `x`"),
    ] {
        let e = write_beacons(&path, &beacons).unwrap_err();
        assert!(matches!(e, IoError::Unwritable { .. }), "{e:?}");
        assert!(e.to_string().contains(needle), "`{e}` lacks `{needle}`");
    }
    let mut b = Beacon::new("A", 0.0, 0.0);
    b.model = Some(PathLossModel { rssi_at_1m_dbm: -59.0, path_loss_exponent: -2.0 });
    let e = write_beacons(&path, &[b]).unwrap_err();
    assert!(e.to_string().contains("column `path_loss_exponent`"), "{e}");
    assert!(!path.exists(), "nothing was ever written");

    let p = PoseEstimate { t_s: 0.0, x_m: 0.0, y_m: 0.0, theta_rad: None, method: String::new(), covariance: None };
    let e = write_poses(&dir.path().join("poses.csv"), &[p]).unwrap_err();
    assert!(e.to_string().contains("poses.csv line 2, column `method`"), "{e}");
}

#[test]
fn numbers_are_written_compactly() {
    for (x, text) in [(0.0, "0"), (-59.0, "-59"), (0.1, "0.1"), (2.2236, "2.2236"), (1e-9, "1e-9"), (3e20, "3e20"), (123456.0, "123456")] {
        assert_eq!(format_f64(x), text);
    }
}
