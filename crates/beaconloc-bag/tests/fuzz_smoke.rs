//! The fuzz targets' checks (fuzz/fuzz_targets) as a quick deterministic
//! run in the ordinary test suite: the regression inputs the fuzzer found,
//! and a few thousand mutations of a real MCAP and of real messages. The
//! long runs are `cargo fuzz run -s none -O mcap` and `... messages`
//! (docs/bad-input.md gives their counts).

use std::path::Path;

use beaconloc_bag::convert::{write_scenario_mcap, Topics};
use beaconloc_bag::read::Bag;
use rand::{Rng, SeedableRng};

#[path = "../fuzz/checks.rs"]
mod checks;

/// `seed` with 1-8 random bytes changed, inserted or removed.
fn mutate(seed: &[u8], rng: &mut impl Rng) -> Vec<u8> {
    let mut v = seed.to_vec();
    for _ in 0..rng.random_range(1..=8) {
        let at = rng.random_range(0..v.len().max(1));
        match rng.random_range(0..3) {
            0 if !v.is_empty() => v[at] = rng.random(),
            1 => v.insert(at.min(v.len()), rng.random()),
            _ if !v.is_empty() => {
                v.remove(at);
            }
            _ => {}
        }
    }
    v
}

#[test]
fn the_fuzzers_findings_and_thousands_of_mutations_are_errors_not_panics() {
    let regressions = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions/mcap");
    for e in std::fs::read_dir(&regressions).unwrap() {
        checks::mcap(&std::fs::read(e.unwrap().path()).unwrap());
    }
    // A real MCAP: the example scenario's first seconds.
    let (mut s, _) = beaconloc_io::read_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/example-scenario")).unwrap();
    s.rssi.retain(|r| r.t_s < 5.0);
    s.odom.retain(|o| o.t_s < 5.0);
    s.truth.retain(|t| t.t_s < 5.0);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.mcap");
    write_scenario_mcap(&path, &s, &Topics::default(), &[]).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert!(Bag::from_mcap_bytes(&bytes, &path, beaconloc_bag::read::ReadOptions::default()).is_ok());
    let bag = Bag::open(&path).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(15);
    for _ in 0..2000 {
        checks::mcap(&mutate(&bytes, &mut rng));
    }
    for m in bag.messages.iter().take(20) {
        for _ in 0..200 {
            checks::messages(&mutate(&m.data, &mut rng));
        }
    }
}

/// The seed files of a fuzz target (`fuzz/seeds/NAME`, written by the
/// `rosbags` peer), sorted by name.
fn seeds(name: &str) -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds").join(name);
    let mut paths: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    paths.sort();
    paths.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

#[test]
fn ros1_bags_by_the_peer_read_and_their_mutations_are_errors_not_panics() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(151);
    for seed in seeds("ros1") {
        let bag = Bag::from_ros1_bytes(&seed, Path::new("seed.bag")).unwrap();
        assert!(bag.messages.len() > 100, "{} messages", bag.messages.len());
        for _ in 0..700 {
            checks::ros1(&mutate(&seed, &mut rng));
        }
        // Every cut of the file is an error or a shorter bag, never a panic.
        for n in (0..seed.len()).step_by(97) {
            checks::ros1(&seed[..n]);
        }
    }
}

#[test]
fn rosbag2_metadata_mutations_are_errors_or_names_inside_the_folder() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(152);
    for seed in seeds("rosbag2_metadata") {
        let text = String::from_utf8(seed.clone()).unwrap();
        assert_eq!(beaconloc_bag::read::rosbag2_file_names(&text, Path::new("m.yaml")).unwrap().len(), 1);
        for _ in 0..1000 {
            checks::rosbag2_metadata(&mutate(&seed, &mut rng));
        }
    }
    for bad in ["/etc/passwd", "../other/x.db3", "a/../../x.mcap", ""] {
        let text = format!("rosbag2_bagfile_information:\n  relative_file_paths:\n  - '{bad}'\n");
        let e = beaconloc_bag::read::rosbag2_file_names(&text, Path::new("m.yaml")).unwrap_err().to_string();
        assert!(e.contains("not a file inside the bag folder"), "{bad}: {e}");
    }
}
