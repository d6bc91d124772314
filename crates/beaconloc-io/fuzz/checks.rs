//! What the fuzz targets check, shared with the ordinary test suite
//! (`tests/fuzz_smoke.rs` includes this file): one definition, run by
//! libFuzzer for millions of inputs and by `cargo test` for thousands.

use std::path::Path;

use beaconloc_io::{parse_sim_config, read_scenario_bytes};

/// The beacons the other scenario files are read against.
pub const BEACONS: &[u8] = b"id,x,y,rssi_at_1m,path_loss_exponent\nA,0,0,-60,2\nB,5,0,-61,2.1\nC,0,4,-59,2.2\n";

/// The scenario files the checks feed.
pub const FILES: [&str; 7] = ["beacons.csv", "rssi.csv", "odom.csv", "truth.csv", "calibration.csv", "fingerprints.csv", "scans.csv"];

/// `data` as the scenario file `name` (beside [`BEACONS`], or as
/// beacons.csv itself): an error or a scenario within the format's bounds,
/// never a panic. Returns whether it read.
pub fn scenario_file(name: &str, data: &[u8]) -> bool {
    let files: Vec<(&str, &[u8])> = if name == "beacons.csv" { vec![(name, data)] } else { vec![("beacons.csv", BEACONS), (name, data)] };
    let Ok((s, _)) = read_scenario_bytes(&files) else { return false };
    let (lo, hi) = beaconloc::RSSI_RANGE_DBM;
    let near = |v: f64| v.abs() <= beaconloc::MAX_COORD_M;
    assert!(s.rssi.iter().all(|r| r.t_s.is_finite() && (lo..=hi).contains(&r.rssi_dbm)), "{name}");
    assert!(s.truth.iter().all(|t| near(t.x_m) && near(t.y_m)), "{name}");
    assert!(s.beacons.iter().all(|b| near(b.position.x) && near(b.position.y)), "{name}");
    true
}

/// Text as a simulator configuration: an error or a configuration that
/// validates, never a panic.
pub fn sim_config(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(f) = parse_sim_config(text, Path::new("fuzz.yaml")) {
            assert!(f.config.validate().is_ok());
        }
    }
}

/// Bytes as a map: the YAML up to the first NUL byte, the image after it
/// (`seeds/map` holds such pairs): an error or a grid within the bounds.
pub fn map(data: &[u8]) {
    let split = data.iter().position(|&b| b == 0).unwrap_or(data.len());
    let (yaml, image) = (&data[..split], data.get(split + 1..).unwrap_or(&[]));
    if let Ok(g) = beaconloc_io::read_map_bytes(yaml, image, Path::new("fuzz/map.yaml")) {
        assert!((g.width() * g.height()) as u64 <= beaconloc_io::MAX_MAP_CELLS);
        assert!(g.resolution_m().is_finite() && g.resolution_m() > 0.0);
    }
}

/// The scenario files read from a folder by path rather than from bytes:
/// radiomap.csv (against [`BEACONS`]), poses.csv, amcl_poses.csv and
/// scenario.yaml (both its readers). The first byte picks the file; the
/// rest is written to it in a folder of this process's own. An error or a
/// value within the format's bounds, never a panic. Returns whether it read.
pub fn other_file(data: &[u8]) -> bool {
    use std::sync::OnceLock;
    static DIR: OnceLock<std::path::PathBuf> = OnceLock::new();
    let Some((&pick, body)) = data.split_first() else { return false };
    let dir = DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("beaconloc-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    });
    const NAMES: [&str; 4] = ["radiomap.csv", "poses.csv", "amcl_poses.csv", "scenario.yaml"];
    let name = NAMES[pick as usize % NAMES.len()];
    for n in NAMES {
        let _ = std::fs::remove_file(dir.join(n));
    }
    std::fs::write(dir.join(name), body).unwrap();
    let near = |v: f64| v.is_finite() && v.abs() <= beaconloc::MAX_COORD_M;
    match name {
        "radiomap.csv" => {
            let beacons = beaconloc_io::read_scenario_bytes(&[("beacons.csv", BEACONS)]).unwrap().0.beacons;
            let Ok((map, _)) = beaconloc_io::read_radiomap(&dir.join(name), &beacons) else { return false };
            assert!(map.resolution_m.is_finite() && map.resolution_m > 0.0);
        }
        "poses.csv" => {
            let Ok(p) = beaconloc_io::read_poses(&dir.join(name)) else { return false };
            assert!(p.iter().all(|e| e.t_s.is_finite() && near(e.x_m) && near(e.y_m)));
        }
        "amcl_poses.csv" => {
            let Ok(Some(p)) = beaconloc_io::read_scenario_amcl_poses(dir) else { return false };
            assert!(p.iter().all(|e| e.t_s.is_finite() && near(e.x_m) && near(e.y_m)));
        }
        _ => {
            let meta = beaconloc_io::read_meta(dir);
            let sim = beaconloc_io::read_sim_meta(dir);
            return matches!(meta, Ok(Some(_))) || matches!(sim, Ok(Some(_)));
        }
    }
    true
}
