//! Arbitrary bytes as each file of a scenario folder (a fixed beacons.csv
//! for the others; the bytes themselves as beacons.csv too): an error or a
//! scenario, never a panic; what reads is within the format's bounds.
#![no_main]

use beaconloc_io::read_scenario_bytes;
use libfuzzer_sys::fuzz_target;

const BEACONS: &[u8] = b"id,x,y,rssi_at_1m,path_loss_exponent\nA,0,0,-60,2\nB,5,0,-61,2.1\nC,0,4,-59,2.2\n";

fuzz_target!(|data: &[u8]| {
    let _ = read_scenario_bytes(&[("beacons.csv", data)]);
    for name in ["rssi.csv", "odom.csv", "truth.csv", "calibration.csv", "fingerprints.csv", "scans.csv"] {
        if let Ok((s, _)) = read_scenario_bytes(&[("beacons.csv", BEACONS), (name, data)]) {
            let (lo, hi) = beaconloc::RSSI_RANGE_DBM;
            assert!(s.rssi.iter().all(|r| r.t_s.is_finite() && (lo..=hi).contains(&r.rssi_dbm)));
            assert!(s.truth.iter().all(|t| t.x_m.abs() <= beaconloc::MAX_COORD_M && t.y_m.abs() <= beaconloc::MAX_COORD_M));
        }
    }
});
