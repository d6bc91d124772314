//! Laser sweeps and AMCL poses through an MCAP bag: scenario -> MCAP ->
//! scenario gives the sweeps back (times to the nanosecond, float32 values
//! as their shortest decimals, mounts through /tf_static) and the poses.

use std::path::{Path, PathBuf};

use beaconloc::world::laser::{LaserScan, LaserSpec};
use beaconloc::{Cov2, PoseEstimate, Pose2};
use beaconloc_bag::convert::{amcl_poses_from_bag, scenario_from_bag, write_scenario_mcap_with, BagReport, Topics};
use beaconloc_bag::read::Bag;
use proptest::prelude::*;

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/peers/example-scenario")
}

/// Ranges with up to 4 decimals (what a driver's millimetres give), and
/// the no-return markers.
fn range() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => (0i32..60_000).prop_map(|mm| f64::from(mm) / 10_000.0),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
    ]
}

fn scan(t0: f64) -> impl Strategy<Value = LaserScan> {
    (
        0i64..100_000_000,
        -31_416i32..0,
        1i32..10_000,
        0i32..100,
        (1i32..600).prop_map(|d| f64::from(d) / 10.0),
        proptest::collection::vec(range(), 1..30),
        prop_oneof![Just((0.0, 0.0, 0.0)), Just((0.15, -0.05, 0.1)), Just((-0.2, 0.0, std::f64::consts::PI))],
    )
        .prop_map(move |(dt_us, amin, inc, rmin, rmax, ranges, (mx, my, mth))| {
            let spec = LaserSpec {
                angle_min_rad: f64::from(amin) / 10_000.0,
                angle_increment_rad: f64::from(inc) / 100_000.0,
                n_beams: ranges.len(),
                range_min_m: f64::from(rmin) / 1000.0,
                range_max_m: rmax,
                mount: Pose2::new(mx, my, mth),
            };
            // Microsecond times after a simulator's zero: exact through
            // nanosecond stamps (epoch times come back within one ulp).
            let t = format!("{:.6}", t0 + dt_us as f64 * 1e-6).parse().unwrap();
            LaserScan::new(t, spec, ranges).unwrap()
        })
}

fn assert_scans_match(back: &[LaserScan], want: &[LaserScan]) {
    assert_eq!(back.len(), want.len());
    for (a, b) in back.iter().zip(want) {
        assert_eq!(a.t_s, b.t_s);
        assert_eq!(a.ranges_m, b.ranges_m);
        let (sa, sb) = (&a.spec, &b.spec);
        assert_eq!(
            (sa.angle_min_rad, sa.angle_increment_rad, sa.n_beams, sa.range_min_m, sa.range_max_m),
            (sb.angle_min_rad, sb.angle_increment_rad, sb.n_beams, sb.range_min_m, sb.range_max_m)
        );
        // The mount passes a quaternion: x, y exact, the heading to 1e-12.
        assert_eq!((sa.mount.x, sa.mount.y), (sb.mount.x, sb.mount.y));
        assert!(beaconloc::wrap_angle(sa.mount.theta - sb.mount.theta).abs() < 1e-12, "{:?} vs {:?}", sa.mount, sb.mount);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn sweeps_and_amcl_poses_round_trip_through_mcap(
        mut scans in proptest::collection::vec(scan(100.0), 1..12),
        amcl in proptest::collection::vec((0i64..1_000_000, -500i32..500, -500i32..500, -314i32..314, 1i32..1000), 0..6),
    ) {
        let (mut s, _) = beaconloc_io::read_scenario(&example()).unwrap();
        scans.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        s.scans = scans;
        let amcl: Vec<PoseEstimate> = amcl
            .into_iter()
            .map(|(ms, x, y, th, v)| PoseEstimate {
                t_s: format!("{:.3}", 100.0 + ms as f64 / 1000.0).parse().unwrap(),
                x_m: f64::from(x) / 100.0,
                y_m: f64::from(y) / 100.0,
                theta_rad: Some(f64::from(th) / 100.0),
                method: "amcl".into(),
                covariance: Some(Cov2 { xx: f64::from(v) / 1e4, yy: f64::from(v) / 2e4, xy: -f64::from(v) / 1e5 }),
            })
            .collect();
        let mut amcl_sorted = amcl.clone();
        amcl_sorted.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.mcap");
        write_scenario_mcap_with(&path, &s, &Topics::default(), &[], &amcl_sorted).unwrap();
        let bag = Bag::open(&path).unwrap();
        let (back, report, _) = scenario_from_bag(&bag, &Topics::default(), None).unwrap();
        prop_assert!(report.invalid.is_empty() && report.scans_without_mount.is_empty(), "{}", report);
        assert_scans_match(&back.scans, &s.scans);
        prop_assert_eq!(&back.rssi, &s.rssi);
        let mut r = BagReport::default();
        let poses = amcl_poses_from_bag(&bag, "/amcl_pose", &mut r).unwrap();
        prop_assert_eq!(poses.len(), amcl_sorted.len());
        for (a, b) in poses.iter().zip(&amcl_sorted) {
            prop_assert_eq!((a.t_s, a.x_m, a.y_m, &a.method, a.covariance), (b.t_s, b.x_m, b.y_m, &b.method, b.covariance));
            prop_assert!(beaconloc::wrap_angle(a.theta_rad.unwrap() - b.theta_rad.unwrap()).abs() < 1e-12);
        }
    }
}

#[test]
fn a_bag_without_laser_topics_has_no_scans_and_no_amcl_poses() {
    let (s, _) = beaconloc_io::read_scenario(&example()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.mcap");
    write_scenario_mcap_with(&path, &s, &Topics::default(), &[], &[]).unwrap();
    let bag = Bag::open(&path).unwrap();
    assert!(!bag.has_topic("/scan") && !bag.has_topic("/tf_static"));
    let (back, _, _) = scenario_from_bag(&bag, &Topics::default(), None).unwrap();
    assert!(back.scans.is_empty());
    assert!(amcl_poses_from_bag(&bag, "/amcl_pose", &mut BagReport::default()).unwrap().is_empty());
}

#[test]
fn a_sweep_beyond_float32_is_an_encode_error() {
    let (mut s, _) = beaconloc_io::read_scenario(&example()).unwrap();
    let spec = LaserSpec { n_beams: 1, range_max_m: 1e300, ..LaserSpec::urg_04lx() };
    s.scans = vec![LaserScan::new(s.rssi[0].t_s, spec, vec![1.0]).unwrap()];
    let dir = tempfile::tempdir().unwrap();
    let e = write_scenario_mcap_with(&dir.path().join("s.mcap"), &s, &Topics::default(), &[], &[]).unwrap_err().to_string();
    assert!(e.contains("range_max = 1e300 does not fit a float32"), "{e}");
}
