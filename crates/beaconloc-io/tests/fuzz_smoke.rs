//! The fuzz targets' checks (fuzz/fuzz_targets) as a quick deterministic
//! run in the ordinary test suite: thousands of mutations of real scenario
//! files and of the example simulator configuration. The long runs are
//! `cargo fuzz run -s none -O scenario` and `... sim_config`
//! (docs/bad-input.md gives their counts).

use std::path::Path;

use beaconloc_io::{parse_sim_config, read_scenario_bytes};
use rand::{Rng, SeedableRng};

const BEACONS: &[u8] = b"id,x,y,rssi_at_1m,path_loss_exponent\nA,0,0,-60,2\nB,5,0,-61,2.1\nC,0,4,-59,2.2\n";

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// The first `lines` lines of an example scenario file.
fn head(name: &str, lines: usize) -> Vec<u8> {
    let text = std::fs::read_to_string(root().join("examples/example-scenario").join(name)).unwrap();
    text.lines().take(lines).map(|l| format!("{l}\n")).collect::<String>().into_bytes()
}

/// `seed` with 1-8 random bytes changed (often to digits, signs and
/// separators, which reach the number parsers), inserted or removed.
fn mutate(seed: &[u8], rng: &mut impl Rng) -> Vec<u8> {
    const BYTES: &[u8] = b"0123456789.-+eE,\n\"nNaIif ";
    let mut v = seed.to_vec();
    for _ in 0..rng.random_range(1..=8) {
        let at = rng.random_range(0..v.len().max(1));
        let b = if rng.random_bool(0.7) { BYTES[rng.random_range(0..BYTES.len())] } else { rng.random() };
        match rng.random_range(0..3) {
            0 if !v.is_empty() => v[at] = b,
            1 => v.insert(at.min(v.len()), b),
            _ if !v.is_empty() => {
                v.remove(at);
            }
            _ => {}
        }
    }
    v
}

#[test]
fn mutated_scenario_files_read_within_bounds_or_are_errors() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(15);
    let (lo, hi) = beaconloc::RSSI_RANGE_DBM;
    let mut read = 0;
    for name in ["beacons.csv", "rssi.csv", "odom.csv", "truth.csv", "calibration.csv", "fingerprints.csv"] {
        let seed = if name == "beacons.csv" { BEACONS.to_vec() } else { head(name, 40) };
        for _ in 0..500 {
            let data = mutate(&seed, &mut rng);
            let files: Vec<(&str, &[u8])> = if name == "beacons.csv" { vec![(name, &data)] } else { vec![("beacons.csv", BEACONS), (name, &data)] };
            if let Ok((s, _)) = read_scenario_bytes(&files) {
                read += 1;
                assert!(s.rssi.iter().all(|r| r.t_s.is_finite() && (lo..=hi).contains(&r.rssi_dbm)), "{name}");
                assert!(s.truth.iter().all(|t| t.x_m.abs() <= beaconloc::MAX_COORD_M), "{name}");
                assert!(s.beacons.iter().all(|b| b.position.x.abs() <= beaconloc::MAX_COORD_M), "{name}");
            }
        }
    }
    assert!(read > 100, "the mutations should leave many files readable: {read}");
}

#[test]
fn mutated_simulator_configs_validate_or_are_errors() {
    let seed = std::fs::read(root().join("examples/sim-config.yaml")).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(16);
    for _ in 0..1000 {
        let data = mutate(&seed, &mut rng);
        if let Ok(text) = std::str::from_utf8(&data) {
            if let Ok(f) = parse_sim_config(text, Path::new("smoke.yaml")) {
                assert!(f.config.validate().is_ok());
            }
        }
    }
}
