//! The simulator's scenario.yaml keys and configuration files.

use std::path::Path;

use beaconloc_io::{parse_sim_config, read_meta, read_sim_config, read_sim_meta, write_sim_meta, KidnapMeta, ScenarioMeta, SimMeta};

#[test]
fn sim_meta_round_trips_beside_the_common_keys() {
    let dir = tempfile::tempdir().unwrap();
    let meta = ScenarioMeta { name: Some("twin".into()), seed: Some(4), static_intervals: vec![vec![0.0, 10.0]], ..ScenarioMeta::default() };
    let sim = SimMeta {
        preset: Some("twin-rooms".into()),
        area: Some([0.0, 0.0, 14.0, 5.0]),
        walls: vec![[0.0, 0.0, 6.0, 0.0, 8.0]],
        kidnaps: vec![KidnapMeta { t: 115.25, from: [3.0, 2.5, 0.1], to: [11.0, 2.5, 0.1] }],
        ..SimMeta::default()
    };
    write_sim_meta(dir.path(), &meta, &sim).unwrap();
    assert_eq!(read_meta(dir.path()).unwrap(), Some(meta));
    assert_eq!(read_sim_meta(dir.path()).unwrap(), Some(sim));
    assert_eq!(read_sim_meta(&dir.path().join("absent")).unwrap(), None);
    let bad = SimMeta { kidnaps: vec![KidnapMeta { t: f64::NAN, from: [0.0; 3], to: [0.0; 3] }], ..SimMeta::default() };
    assert!(write_sim_meta(dir.path(), &ScenarioMeta::default(), &bad).is_err());
}

#[test]
fn the_peers_scenario_yaml_reads_as_sim_meta() {
    // The peers' generator writes `beacons_true` in the same shape (plus a
    // `fit` key, ignored) and many keys of its own.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/peers/example-scenario");
    if !dir.join("scenario.yaml").exists() {
        eprintln!("skipped: {} not found", dir.display());
        return;
    }
    let sim = read_sim_meta(&dir).unwrap().unwrap();
    assert_eq!(sim.beacons_true.len(), 3);
    assert_eq!(sim.beacons_true[0].id, "A");
    assert!(sim.kidnaps.is_empty() && sim.walls.is_empty());
}

#[test]
fn config_overrides_a_preset_field_by_field() {
    let p = Path::new("over.yaml");
    let f = parse_sim_config(
        "preset: thesis-lab\nradio:\n  shadowing: {sigma_db: 3.5}\n  fading: {enabled: false}\nroute:\n  dwell_s: 5\n  kidnaps: [{t: 30, to: [5, 3, 1.5]}]\nfingerprints: {enabled: false}\n",
        p,
    )
    .unwrap();
    let base = beaconloc::sim::thesis_lab();
    assert_eq!(f.name, "thesis-lab");
    assert_eq!(f.config.radio.shadowing.sigma_db, 3.5);
    assert_eq!(f.config.radio.shadowing.decorrelation_m, base.radio.shadowing.decorrelation_m);
    assert_eq!(f.config.radio.fading.rician_k, None);
    assert_eq!(f.config.route.dwell_s, 5.0);
    assert_eq!(f.config.route.points, base.route.points);
    assert_eq!(f.config.route.kidnaps.len(), 1);
    assert_eq!(f.config.fingerprint_spacing_m, None);
    assert_eq!(f.config.beacons, base.beacons);
    // An empty override is the preset itself.
    assert_eq!(parse_sim_config("preset: office\n", p).unwrap().config, beaconloc::sim::preset("office").unwrap());
}

#[test]
fn a_building_seed_is_read_and_kept_unless_given() {
    let p = Path::new("b.yaml");
    // kidnap-twins sets its own; a config can replace it or leave it.
    let own = beaconloc::sim::kidnap_twins().unwrap().radio.shadowing.building_seed;
    assert!(own.is_some());
    let f = parse_sim_config("preset: kidnap-twins\nradio: {shadowing: {building_seed: 7}}\n", p).unwrap();
    assert_eq!(f.config.radio.shadowing.building_seed, Some(7));
    let f = parse_sim_config("preset: kidnap-twins\nradio: {shadowing: {sigma_db: 2}}\n", p).unwrap();
    assert_eq!(f.config.radio.shadowing.building_seed, own);
    assert!(parse_sim_config("preset: office\nradio: {shadowing: {building_seed: -1}}\n", p).is_err());
}

#[test]
fn a_laser_section_adds_or_removes_the_laser() {
    let p = Path::new("laser.yaml");
    let f = parse_sim_config("preset: thesis-lab\nlaser: {rate_hz: 2, range_max_m: 5.6, sigma_m: 0.02, mount: [0.1, 0, 0]}\n", p).unwrap();
    let l = f.config.laser.unwrap();
    assert_eq!((l.rate_hz, l.spec.range_max_m, l.noise.sigma_m, l.spec.mount.x), (2.0, 5.6, 0.02, 0.1));
    assert_eq!(l.spec.n_beams, beaconloc::world::laser::LaserSpec::urg_04lx().n_beams, "unset keys keep the URG-04LX");
    assert!(parse_sim_config("preset: kidnap-twins\nlaser: {enabled: false}\n", p).unwrap().config.laser.is_none());
    let e = parse_sim_config("preset: thesis-lab\nlaser: {range_min_m: 9}\n", p).unwrap_err().to_string();
    assert!(e.contains("laser.yaml") && e.contains("laser") && e.contains("range_min_m"), "{e}");
    let e = parse_sim_config("preset: thesis-lab\nlaser: {beams: 9}\n", p).unwrap_err().to_string();
    assert!(e.contains("beams"), "{e}");
}

#[test]
fn the_committed_example_config_is_valid() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/sim-config.yaml");
    let f = read_sim_config(&path).unwrap();
    assert_eq!(f.config.beacons.len(), 4);
    assert_eq!(f.config.floor_plan.rooms.len(), 3);
    assert_eq!(f.config.floor_plan.walls.len(), 4 + 2 + 1);
    assert!((f.config.odometry.errors.translation_scale - 1.01).abs() < 1e-12);
}

#[test]
fn garbage_config_is_an_error_naming_the_file() {
    let p = Path::new("g.yaml");
    for text in ["", "[1, 2", "preset: 3\n", "beacons: 7\n", "area: [0, 0, -1, 5]\npreset: office\n", "\u{feff}\u{0}\u{7f}"] {
        let e = parse_sim_config(text, p).unwrap_err();
        assert!(e.to_string().contains("g.yaml"), "{text:?}: {e}");
    }
}

mod garbage {
    use super::*;
    use proptest::prelude::*;

    fn example() -> String {
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/sim-config.yaml")).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn random_text_never_panics(text in "\\PC{0,200}") {
            let _ = parse_sim_config(&text, Path::new("r.yaml"));
        }

        #[test]
        fn a_mangled_example_never_panics(edits in prop::collection::vec((0usize..4000, prop::sample::select(vec!["-", "1e308", "nan", ".", "[", "}", "0", "-1e9", "x", "\n", " "])), 1..6)) {
            let mut text = example();
            prop_assume!(text.is_ascii());
            for (at, s) in edits {
                let mut i = at % text.len();
                while !text.is_char_boundary(i) {
                    i -= 1;
                }
                text.replace_range(i..(i + 1).min(text.len()).max(i), s);
            }
            if let Err(e) = parse_sim_config(&text, Path::new("m.yaml")) {
                prop_assert!(e.to_string().contains("m.yaml"), "{}", e);
            }
        }
    }
}
