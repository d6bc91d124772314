//! The fuzz targets' checks (fuzz/fuzz_targets) as a quick deterministic
//! run in the ordinary test suite: thousands of mutations of real scenario
//! files and of the example simulator configuration. The long runs are
//! `cargo fuzz run -s none -O scenario` and `... sim_config`
//! (docs/bad-input.md gives their counts).

use std::path::Path;

use rand::{Rng, SeedableRng};

#[path = "../fuzz/checks.rs"]
mod checks;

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
    let mut read = 0;
    let example = root().join("examples/example-scenario");
    for name in checks::FILES.into_iter().filter(|n| *n == "beacons.csv" || example.join(n).exists()) {
        let seed = if name == "beacons.csv" { checks::BEACONS.to_vec() } else { head(name, 40) };
        for _ in 0..500 {
            read += usize::from(checks::scenario_file(name, &mutate(&seed, &mut rng)));
        }
    }
    assert!(read > 100, "the mutations should leave many files readable: {read}");
}

#[test]
fn mutated_simulator_configs_validate_or_are_errors() {
    let seed = std::fs::read(root().join("examples/sim-config.yaml")).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(16);
    for _ in 0..1000 {
        checks::sim_config(&mutate(&seed, &mut rng));
    }
}

#[test]
fn mutated_maps_read_within_bounds_or_are_errors() {
    let dir = root().join("crates/beaconloc-io/fuzz/seeds/map");
    let mut paths: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    paths.sort();
    let mut rng = rand::rngs::StdRng::seed_from_u64(17);
    for p in paths {
        let seed = std::fs::read(&p).unwrap();
        let split = seed.iter().position(|&b| b == 0).unwrap();
        let g = beaconloc_io::read_map_bytes(&seed[..split], &seed[split + 1..], Path::new("m/map.yaml")).unwrap();
        assert!(g.width() >= 3, "{}", p.display());
        for _ in 0..1000 {
            checks::map(&mutate(&seed, &mut rng));
        }
    }
    // A PGM header that claims a huge image is refused before allocation.
    let yaml = b"image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n";
    let e = beaconloc_io::read_map_bytes(yaml, b"P5\n100000 100000\n255\n\0\0", Path::new("m/map.yaml")).unwrap_err().to_string();
    assert!(e.contains("more than a map may have"), "{e}");
}

#[test]
fn mutated_files_read_by_path_are_errors_or_within_bounds() {
    let dir = root().join("crates/beaconloc-io/fuzz/seeds/other_files");
    let mut paths: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    paths.sort();
    assert_eq!(paths.len(), 4);
    // What the fuzzer found: an amcl_poses.csv pose at 2e52 m read (it is
    // refused now, as in every other file).
    for e in std::fs::read_dir(root().join("crates/beaconloc-io/fuzz/regressions/other_files")).unwrap() {
        checks::other_file(&std::fs::read(e.unwrap().path()).unwrap());
    }
    let mut rng = rand::rngs::StdRng::seed_from_u64(18);
    for p in paths {
        let seed = std::fs::read(&p).unwrap();
        assert!(checks::other_file(&seed), "the seed {} must read", p.display());
        for _ in 0..300 {
            let mut m = mutate(&seed[1..], &mut rng);
            m.insert(0, seed[0]);
            checks::other_file(&m);
        }
    }
}
