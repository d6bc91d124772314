//! Garbage in never panics: arbitrary bytes in every scenario file give an
//! error or a successful read, and an error always names the file.

use proptest::prelude::*;

fn files() -> [&'static str; 6] {
    ["beacons.csv", "rssi.csv", "odom.csv", "truth.csv", "calibration.csv", "fingerprints.csv"]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(11), ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(which in 0usize..6, bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("beacons.csv"), "id,x,y\nA,0,0\nB,4,0\nC,0,4\n").unwrap();
        let name = files()[which];
        std::fs::write(dir.path().join(name), &bytes).unwrap();
        if let Err(e) = beaconloc_io::read_scenario(dir.path()) {
            prop_assert!(e.to_string().contains(name), "{e}");
        }
    }

    #[test]
    fn mangled_valid_rows_never_panic(which in 1usize..6, row in "[-0-9a-zA-Z.,eE+ \"\n]{0,60}") {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("beacons.csv"), "id,x,y\nA,0,0\nB,4,0\nC,0,4\n").unwrap();
        let header = ["", "t,beacon,rssi", "t,x,y,theta", "t,x,y", "beacon,distance,rssi", "x,y,beacon,rssi"][which];
        let name = files()[which];
        std::fs::write(dir.path().join(name), format!("{header}\n{row}\n")).unwrap();
        match beaconloc_io::read_scenario(dir.path()) {
            Ok((s, _)) => {
                prop_assert!(s.rssi.iter().all(|r| r.t_s.is_finite() && r.rssi_dbm.is_finite()));
                prop_assert!(s.odom.iter().all(|o| o.pose_in_odom.x.is_finite() && o.pose_in_odom.theta.is_finite()));
            }
            Err(e) => prop_assert!(e.to_string().contains(name), "{e}"),
        }
    }
}
