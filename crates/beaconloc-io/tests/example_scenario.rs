//! Reads the shared example scenario (made by `bench/gen_scenario.py --seed
//! 101`, see its `scenario.yaml`) and checks the row counts of every file.

use std::path::Path;

use beaconloc_io::{read_scenario, write_scenario};

const EXAMPLE: &str = "/work/shared/peers/example-scenario";

#[test]
fn example_scenario_has_the_documented_row_counts() {
    let dir = Path::new(EXAMPLE);
    if !dir.exists() {
        eprintln!("note: {EXAMPLE} does not exist on this machine; example_scenario test skipped");
        return;
    }
    let (s, report) = read_scenario(dir).expect("the example scenario reads");
    assert_eq!(s.beacons.len(), 3);
    assert_eq!(s.rssi.len(), 9833);
    assert_eq!(s.odom.len(), 7657);
    assert_eq!(s.truth.len(), 3829);
    assert_eq!(s.calibration.len(), 875);
    assert_eq!(s.fingerprints.len(), 5181);
    assert!(report.is_clean(), "{report}");
    assert_eq!(report.files_read.len(), 6);

    let ids: Vec<&str> = s.beacons.iter().map(|b| b.id.0.as_str()).collect();
    assert_eq!(ids, ["A", "B", "C"]);
    let a = s.beacons[0].model.expect("beacon A has a fitted model");
    assert_eq!((a.rssi_at_1m_dbm, a.path_loss_exponent), (-60.787, 2.2236));
    assert!(s.rssi.windows(2).all(|w| w[0].t_s <= w[1].t_s));
    assert!(s.truth.iter().all(|t| t.theta_rad.is_some()));

    // Writing it out and reading it back loses nothing.
    let out = tempfile::tempdir().expect("tempdir");
    write_scenario(out.path(), &s).expect("write");
    let (back, _) = read_scenario(out.path()).expect("read back");
    assert_eq!(back, s);
}
