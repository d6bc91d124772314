//! scenario.yaml: the keys beaconloc reads, other tools' keys ignored.

use std::path::Path;

use beaconloc_io::{read_meta, write_meta, IoError, ScenarioMeta};

#[test]
fn reads_the_peers_scenario_yaml_and_ignores_unknown_keys() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/peers/example-scenario");
    let meta = read_meta(&dir).unwrap().expect("the example has a scenario.yaml");
    assert_eq!(meta.seed, Some(101));
    assert_eq!(meta.name.as_deref(), Some("s1_thesis_static"));
    let iv = meta.parked_intervals(&dir).unwrap();
    assert_eq!(iv.len(), 11);
    assert_eq!(iv[0], (0.0, 20.0));
    assert_eq!(iv[10], (362.8269, 382.8269));
}

#[test]
fn absent_file_is_none_and_round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(read_meta(dir.path()).unwrap(), None);
    let m = ScenarioMeta {
        name: Some("lab".into()),
        description: Some("two lines\nof text".into()),
        seed: Some(7),
        static_intervals: vec![vec![0.0, 20.0, 1.0, 1.0], vec![27.86, 47.86]],
    };
    write_meta(dir.path(), &m).unwrap();
    assert_eq!(read_meta(dir.path()).unwrap(), Some(m));
    assert!(!dir.path().join("scenario.yaml.tmp").exists());
}

#[test]
fn malformed_yaml_names_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scenario.yaml"), "name: x\nseed: 3\nstatic_intervals:\n  - [0, 1\n").unwrap();
    let e = read_meta(dir.path()).unwrap_err();
    assert!(matches!(e, IoError::Yaml { line: Some(_), .. }), "{e:?}");
    assert!(e.to_string().contains("scenario.yaml line"), "{e}");
}

#[test]
fn wrong_types_and_bad_intervals_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scenario.yaml"), "seed: minus one\n").unwrap();
    assert!(read_meta(dir.path()).unwrap_err().to_string().contains("scenario.yaml"));
    for bad in ["static_intervals:\n  - [5.0, 1.0]\n", "static_intervals:\n  - [1.0]\n", "static_intervals:\n  - [.nan, 1.0]\n"] {
        std::fs::write(dir.path().join("scenario.yaml"), bad).unwrap();
        let e = read_meta(dir.path()).unwrap_err();
        assert!(e.to_string().contains("static_intervals[0]"), "{bad}: {e}");
    }
    let m = ScenarioMeta { static_intervals: vec![vec![2.0, 1.0]], ..ScenarioMeta::default() };
    assert!(write_meta(dir.path(), &m).is_err());
}
