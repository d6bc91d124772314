//! `scans.csv` (laser sweeps) and the scenario's `map.yaml`: write then read
//! gives the same sweeps; bad input is an error naming file, line, column
//! and, for a range, its index; a UJI survey's `scans.csv` is left alone.

use std::fs;

use beaconloc::world::laser::{LaserScan, LaserSpec};
use beaconloc::{Beacon, BeaconId, Point2, Pose2, Scenario};
use beaconloc_io::{read_scans, read_scenario, read_scenario_map, write_scans, write_scenario, IoError, LoadReport};
use proptest::prelude::*;

fn beacons() -> Vec<Beacon> {
    vec![Beacon { id: BeaconId("A".into()), position: Point2::new(1.0, 2.0), z_m: None, model: None }]
}

fn finite() -> impl Strategy<Value = f64> {
    use proptest::num::f64::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    prop_oneof![(POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO), -10.0..10.0f64]
}

fn range() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => 0.0..6.0f64,
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => finite(),
    ]
}

fn scan(with_mount: bool) -> impl Strategy<Value = LaserScan> {
    (
        // Times of one run: the reader refuses a file spanning more than
        // `beaconloc_io::time::MAX_SPAN_S`.
        finite().prop_filter("a time of one run", |t| t.abs() <= 1e6),
        finite(),
        prop_oneof![1e-6..1.0f64, proptest::num::f64::POSITIVE],
        0.0..1.0f64,
        1.0..100.0f64,
        proptest::collection::vec(range(), 1..40),
        (finite(), finite(), finite()),
    )
        .prop_map(move |(t_s, angle_min_rad, angle_increment_rad, range_min_m, range_max_m, ranges_m, (x, y, th))| {
            let mount = if with_mount { Pose2::new(x, y, th) } else { Pose2::default() };
            let spec = LaserSpec { angle_min_rad, angle_increment_rad, n_beams: ranges_m.len(), range_min_m, range_max_m, mount };
            LaserScan::new(t_s, spec, ranges_m).expect("a valid scan")
        })
}

fn sorted(mut v: Vec<LaserScan>) -> Vec<LaserScan> {
    // Stable and with -0 == +0, as the reader sorts.
    v.sort_by(|a, b| a.t_s.partial_cmp(&b.t_s).unwrap());
    v
}

proptest! {
    #[test]
    fn scans_round_trip_through_a_scenario_folder(with_mount in any::<bool>(), scans in proptest::collection::vec(scan(false), 0..8), mounted in proptest::collection::vec(scan(true), 0..3)) {
        let mut all = scans;
        if with_mount {
            all.extend(mounted);
        }
        let s = Scenario { beacons: beacons(), scans: sorted(all), ..Default::default() };
        let dir = tempfile::tempdir().unwrap();
        write_scenario(dir.path(), &s).unwrap();
        prop_assert_eq!(dir.path().join("scans.csv").exists(), !s.scans.is_empty());
        let (back, report) = read_scenario(dir.path()).unwrap();
        prop_assert!(report.is_clean(), "{}", report);
        prop_assert_eq!(back.scans, s.scans);
    }

    #[test]
    fn unsorted_scans_are_sorted_and_counted(scans in proptest::collection::vec(scan(false), 1..10)) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("scans.csv");
        write_scans(&p, &scans).unwrap();
        let mut report = LoadReport::default();
        let back = read_scans(&p, &mut report).unwrap();
        prop_assert_eq!(&back, &sorted(scans.clone()));
        let mut latest = f64::NEG_INFINITY;
        let late = scans.iter().filter(|s| { let l = s.t_s < latest; latest = latest.max(s.t_s); l }).count();
        prop_assert_eq!(report.out_of_order_rows.get("scans.csv").copied().unwrap_or(0), late);
    }

    #[test]
    fn garbage_in_ranges_never_panics(text in "[0-9a-z .+-]{0,30}") {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("scans.csv");
        fs::write(&p, format!("t,angle_min,angle_increment,range_min,range_max,ranges\n0,0,0.1,0,4,{text}\n")).unwrap();
        match read_scans(&p, &mut LoadReport::default()) {
            Ok(s) => prop_assert_eq!(s[0].ranges_m.len(), text.trim().split(' ').count()),
            Err(e) => prop_assert!(e.to_string().contains("scans.csv line 2, column `ranges`"), "{}", e),
        }
    }
}

const HEADER: &str = "t,angle_min,angle_increment,range_min,range_max,ranges";

fn read_text(body: &str) -> Result<Vec<LaserScan>, IoError> {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("scans.csv");
    fs::write(&p, body).unwrap();
    read_scans(&p, &mut LoadReport::default())
}

fn err(body: &str) -> String {
    read_text(body).unwrap_err().to_string()
}

#[test]
fn a_hand_written_file_reads_with_its_geometry() {
    let s = read_text(&format!(
        "{HEADER},mount_x,mount_theta,note\n1.5,-1.5,0.5,0.02,4,1.25 inf nan -inf 0.01 4 9,0.1,,x\n0.5,0,1,0,10,3,,0.5,y\n"
    ))
    .unwrap();
    assert_eq!(s.len(), 2);
    assert_eq!(s[0].t_s, 0.5, "sorted by time");
    assert_eq!(s[0].spec.mount, Pose2::new(0.0, 0.0, 0.5));
    let b = &s[1];
    assert_eq!(b.spec.n_beams, 7);
    assert_eq!(b.spec.mount, Pose2::new(0.1, 0.0, 0.0));
    assert_eq!(b.ranges_m[..2], [1.25, f64::INFINITY]);
    assert_eq!(b.ranges_m[2], f64::INFINITY, "NaN is read as no return");
    assert_eq!(b.ranges_m[3], f64::NEG_INFINITY);
    // Below range_min, at range_max and beyond are kept but are not returns.
    assert_eq!(b.n_returns(), 1);
    assert!((b.spec.angle(6) - 1.5).abs() < 1e-12);
}

#[test]
fn a_bad_range_names_line_column_and_index() {
    let e = err(&format!("{HEADER}\n0,0,0.1,0,4,1 2 3\n0,0,0.1,0,4,1 2 x3 4\n"));
    assert_eq!(e.matches("scans.csv line 3, column `ranges`").count(), 1, "{e}");
    assert!(e.contains("`x3` is not a number: range 2 (0-based)"), "{e}");
    let e = err(&format!("{HEADER}\n0,0,0.1,0,4,1  2\n"));
    assert!(e.contains("line 2, column `ranges`") && e.contains("range 1 (0-based)") && e.contains("single spaces"), "{e}");
    let e = err(&format!("{HEADER}\n0,0,0.1,0,4,\n"));
    assert!(e.contains("line 2, column `ranges`") && e.contains("at least one range"), "{e}");
}

#[test]
fn non_finite_or_invalid_geometry_is_an_error_naming_the_column() {
    for (row, col) in [
        ("0,nan,0.1,0,4,1", "angle_min"),
        ("0,0,inf,0,4,1", "angle_increment"),
        ("0,0,0.1,-inf,4,1", "range_min"),
        ("inf,0,0.1,0,4,1", "t"),
        ("0,0,0,0,4,1", "angle_increment"),
        ("0,0,-0.1,0,4,1", "angle_increment"),
        ("0,0,0.1,5,4,1", "range_min"),
        ("0,0,0.1,-1,4,1", "range_min"),
        ("0,0,0.1,0,0,1", "range_max"),
        ("0,0,0.1,0,4,1,nan", "mount_x"),
    ] {
        let e = if col == "mount_x" { err(&format!("{HEADER},mount_x\n{row}\n")) } else { err(&format!("{HEADER}\n{row}\n")) };
        assert!(e.contains(&format!("scans.csv line 2, column `{col}`")), "{row}: {e}");
    }
    let e = err("t,angle_min,angle_increment,range_min,range_max\n0,0,1,0,4\n");
    assert!(e.contains("column `ranges`: required column is missing"), "{e}");
}

#[test]
fn writer_refuses_what_the_reader_would_reject_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("scans.csv");
    let good = LaserScan::new(0.0, LaserSpec { n_beams: 2, ..LaserSpec::urg_04lx() }, vec![1.0, f64::NAN]).unwrap();
    let mut short = good.clone();
    short.ranges_m.pop();
    let mut bad_spec = good.clone();
    bad_spec.spec.range_min_m = 9.0;
    let mut bad_t = good.clone();
    bad_t.t_s = f64::NAN;
    for (scan, col) in [(short, "ranges"), (bad_spec, "range_min"), (bad_t, "t")] {
        let e = write_scans(&p, &[good.clone(), scan]).unwrap_err().to_string();
        assert!(e.contains(&format!("line 3, column `{col}`")), "{e}");
        assert!(!p.exists() && !dir.path().join("scans.csv.tmp").exists());
    }
    write_scans(&p, &[good]).unwrap();
    let text = fs::read_to_string(&p).unwrap();
    assert!(text.ends_with(",1 inf\n"), "NaN is written as inf: {text}");
    assert!(!text.contains("mount"), "no mount columns for scans at the robot's centre: {text}");
}

#[test]
fn stale_scans_are_removed_and_a_uji_survey_table_is_not_laser_data() {
    let dir = tempfile::tempdir().unwrap();
    let scan = LaserScan::new(0.0, LaserSpec { n_beams: 1, ..LaserSpec::urg_04lx() }, vec![1.0]).unwrap();
    let mut s = Scenario { beacons: beacons(), scans: vec![scan], ..Default::default() };
    write_scenario(dir.path(), &s).unwrap();
    assert_eq!(read_scenario(dir.path()).unwrap().0.scans.len(), 1);
    s.scans.clear();
    write_scenario(dir.path(), &s).unwrap();
    assert!(!dir.path().join("scans.csv").exists());

    fs::write(dir.path().join("scans.csv"), "scan,x,y,device,tx_power_dbm,campaign,point,sample,split\n0,1,2,S6,-12,2,1,1,train\n").unwrap();
    let (back, report) = read_scenario(dir.path()).unwrap();
    assert!(back.scans.is_empty());
    assert!(report.files_not_read.contains_key("scans.csv"));
    assert!(report.to_string().contains("scans.csv: not read: a fingerprint survey's scan table"), "{report}");
    // Read on its own, it is an error, not a silent skip.
    let e = read_scans(&dir.path().join("scans.csv"), &mut LoadReport::default()).unwrap_err().to_string();
    assert!(e.contains("column `t`: required column is missing"), "{e}");
}

#[test]
fn the_scenario_map_is_optional_but_never_silently_broken() {
    let dir = tempfile::tempdir().unwrap();
    assert!(read_scenario_map(dir.path()).unwrap().is_none());
    use beaconloc::world::grid::{Cell, OccupancyGrid};
    let cells = (0..32).map(|i| if i % 8 == 0 || i >= 24 { Cell::Occupied } else { Cell::Free }).collect();
    let grid = OccupancyGrid::new(0.25, Point2::new(-1.0, 0.5), 8, 4, cells).unwrap();
    beaconloc_io::write_map(dir.path(), "map", &grid).unwrap();
    assert_eq!(read_scenario_map(dir.path()).unwrap(), Some(grid));
    fs::remove_file(dir.path().join("map.pgm")).unwrap();
    let e = read_scenario_map(dir.path()).unwrap_err().to_string();
    assert!(e.contains("map.pgm"), "{e}");
}

#[test]
fn amcl_poses_are_optional_and_read_as_poses() {
    let dir = tempfile::tempdir().unwrap();
    assert!(beaconloc_io::read_scenario_amcl_poses(dir.path()).unwrap().is_none());
    let p = dir.path().join("amcl_poses.csv");
    fs::write(&p, "t,x,y,theta,method,var_x,var_y,cov_xy\n1,2,3,0.5,amcl,0.1,0.2,0\n").unwrap();
    let poses = beaconloc_io::read_scenario_amcl_poses(dir.path()).unwrap().unwrap();
    assert_eq!((poses.len(), poses[0].method.as_str(), poses[0].covariance.map(|c| c.yy)), (1, "amcl", Some(0.2)));
    fs::write(&p, "t,x,y,theta,method,var_x,var_y,cov_xy\n1,2,3,0.5,amcl,-0.1,0.2,0\n").unwrap();
    let e = beaconloc_io::read_scenario_amcl_poses(dir.path()).unwrap_err().to_string();
    assert!(e.contains("amcl_poses.csv line 2, column `var_x`"), "{e}");
}
