//! Importers (`beaconloc_io::import`) and occupancy grid files: committed
//! excerpts of the two public recordings (tests/data, see its README), bad
//! rows named by file and line, map round trips, and the real datasets in
//! `../shared/datasets` when they are there (always in CI).

use std::path::{Path, PathBuf};

use beaconloc::world::grid::{Cell, OccupancyGrid};
use beaconloc::Point2;
use beaconloc_io::import::{danis, uji};
use beaconloc_io::IoError;
use proptest::prelude::*;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

/// A copy of a fixture folder in a temporary directory, to damage.
fn copy_tree(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        let to = dst.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &to);
        } else {
            std::fs::copy(e.path(), to).unwrap();
        }
    }
}

fn replace_line(path: &Path, line: usize, text: &str) {
    let s = std::fs::read_to_string(path).unwrap();
    let mut lines: Vec<String> = s.lines().map(str::to_string).collect();
    lines[line - 1] = text.to_string();
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

/// The shared datasets, when present: `None` (with a printed reason) only
/// outside CI.
fn shared(name: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/datasets").join(name);
    if p.is_dir() {
        return Some(p);
    }
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!("CI=true but {} is missing: the real-data tests must run in CI", p.display());
    }
    eprintln!("skipping: {} not found (only outside CI)", p.display());
    None
}

// ----------------------------------------------------------------- Danis

#[test]
fn danis_fixture_imports_with_counted_skips() {
    let src = data("danis-mini");
    let receivers = danis::read_receivers(&src).unwrap();
    assert_eq!(receivers.len(), 12);
    assert_eq!(receivers[0].beacon.id.0, "sensor10");
    assert_eq!(receivers[0].mac, "b827eb4521b4");
    assert_eq!(receivers[0].beacon.z_m, Some(1.22));
    assert_eq!(receivers[11].beacon.id.0, "sensor42");
    assert_eq!(danis::list_tracks(&src).unwrap(), vec!["mini", "other"]);
    let t = danis::import_track(&src, "mini", &receivers).unwrap();
    assert_eq!(t.report.rows_read, 37);
    assert_eq!(t.report.rows_kept, 36);
    assert_eq!(t.report.skipped, vec![("RSSI outside [-127, 0] dBm".to_string(), 1)]);
    assert_eq!(t.scenario.rssi.len(), 36);
    assert!(t.scenario.rssi.windows(2).all(|w| w[0].t_s <= w[1].t_s));
    assert_eq!(t.scenario.rssi[0].rssi_dbm, -87.0);
    assert_eq!(t.scenario.beacons[t.scenario.rssi[0].beacon].id.0, "sensor10");
    assert_eq!(t.scenario.truth[0].x_m, 18.031);
    assert_eq!(t.truth_z_m.len(), t.scenario.truth.len());
    assert!((t.mean_z_m().unwrap() - 1.816).abs() < 0.05);
}

#[test]
fn danis_track_round_trips_through_a_scenario_folder() {
    let src = data("danis-mini");
    let receivers = danis::read_receivers(&src).unwrap();
    let t = danis::import_track(&src, "mini", &receivers).unwrap();
    let grid = beaconloc_io::read_danis_occ(&src.join("occ/tetam_1.0.occ")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    danis::write_track(dir.path(), &t, Some(&grid), "").unwrap();
    let (s, report) = beaconloc_io::read_scenario(dir.path()).unwrap();
    assert_eq!(s.beacons, t.scenario.beacons);
    assert_eq!(s.rssi, t.scenario.rssi);
    assert_eq!(s.truth, t.scenario.truth);
    assert_eq!(report.ignored_columns.get("truth.csv"), Some(&vec!["z".to_string()]));
    assert_eq!(beaconloc_io::read_map(&dir.path().join("map.yaml")).unwrap(), grid);
    let meta = beaconloc_io::read_meta(dir.path()).unwrap().unwrap();
    assert_eq!(meta.name.as_deref(), Some("danis-tetam/mini"));
}

#[test]
fn danis_bad_rows_are_named_by_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    copy_tree(&data("danis-mini"), dir.path());
    let receivers = danis::read_receivers(dir.path()).unwrap();
    let trk = dir.path().join("trk/mini_all_sensors.mbd");
    let good = std::fs::read_to_string(&trk).unwrap();

    replace_line(&trk, 7, "1581249601.6,b827eb4521b4,e78f135624ce,-80,18.0");
    match danis::import_track(dir.path(), "mini", &receivers) {
        Err(IoError::FieldCount { path, line: 7, expected: 16, found: 5 }) => assert_eq!(path, trk),
        other => panic!("{other:?}"),
    }
    std::fs::write(&trk, &good).unwrap();
    replace_line(&trk, 9, "1581249601.6,b827eb4521b4,e78f135624ce,strong,18.031,8.465,1.816,0.062,-0.0,-0.998,0.998,0.017,0.062,0.017,-1.0,0.002");
    let e = danis::import_track(dir.path(), "mini", &receivers).unwrap_err();
    assert_eq!(e.line(), Some(9));
    assert!(e.to_string().contains("RSSI") && e.to_string().contains("mini_all_sensors.mbd"), "{e}");
    std::fs::write(&trk, &good).unwrap();
    replace_line(&trk, 3, "1581249601.411019,0000deadbeef,e78f135624ce,-77,18.031,8.465,1.816,0.062,-0.0,-0.998,0.998,0.017,0.062,0.017,-1.0,0.002");
    replace_line(&trk, 4, "1581249601.42,000000000202,aaaaaaaaaaaa,-77,18.031,8.465,1.816,0.062,-0.0,-0.998,0.998,0.017,0.062,0.017,-1.0,0.002");
    replace_line(&trk, 5, "1581249601.43,000000000202,e78f135624ce,-77,nan,8.465,1.816,0.062,-0.0,-0.998,0.998,0.017,0.062,0.017,-1.0,0.002");
    assert!(matches!(danis::import_track(dir.path(), "mini", &receivers), Err(IoError::NonFinite { line: 5, .. })));
    replace_line(&trk, 5, "1581249601.43,000000000202,e78f135624ce,-77,18.031,8.465,1.816,0.062,-0.0,-0.998,0.998,0.017,0.062,0.017,-1.0,0.002");
    let t = danis::import_track(dir.path(), "mini", &receivers).unwrap();
    let why: Vec<&str> = t.report.skipped.iter().map(|(w, _)| w.as_str()).collect();
    assert!(why.contains(&"receiver `0000deadbeef` not in cnf/tetam.dev"), "{why:?}");
    assert!(why.contains(&"packet of another beacon than the tracked one"), "{why:?}");
    assert_eq!(t.report.skipped_rows(), 3);

    std::fs::write(dir.path().join("cnf/tetam.dev"), "Dongles:{\"b827eb4521b4\": [[7.00, 7.09], 1, \"sensor10\"]}\n").unwrap();
    let e = danis::read_receivers(dir.path()).unwrap_err();
    assert!(e.to_string().contains("tetam.dev line 1") && e.to_string().contains("b827eb4521b4"), "{e}");
    std::fs::write(dir.path().join("cnf/tetam.dev"), "Dongles:{\"aa\": [[1, 2, 3], 1, \"s1\"], \"AA\": [[1, 2, 3], 1, \"s2\"]}\n").unwrap();
    assert!(danis::read_receivers(dir.path()).unwrap_err().to_string().contains("listed twice"));
    std::fs::remove_file(dir.path().join("cnf/tetam.dev")).unwrap();
    assert!(matches!(danis::read_receivers(dir.path()), Err(IoError::MissingFile { .. })));
}

#[test]
fn danis_occupancy_grid_reads_and_rejects_bad_lines() {
    let g = beaconloc_io::read_danis_occ(&data("danis-mini/occ/tetam_1.0.occ")).unwrap();
    assert_eq!((g.width(), g.height(), g.resolution_m()), (3, 2, 1.0));
    // Coordinates are cell centres: cell (1, 0) spans x 0.5..1.5, y -0.5..0.5.
    assert_eq!(g.origin(), Point2::new(-0.5, -0.5));
    assert!(!g.is_free(Point2::new(1.2, 0.1)));
    assert!(g.is_free(Point2::new(0.1, 0.1)));
    assert!(g.is_free(Point2::new(2.3, 1.4)));
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.occ");
    for (text, line) in [
        ("[[0,0],[1,1]]::1.0\n[0.0, 0.0]::2\n", 2),
        ("[[0,0],[1,1]]::1.0\n[0.0, 0.0]::0\n[0.5, 0.0]::1\n", 3),
        ("[[0,0],[1,1]]::1.0\n[0.0, 0.0]::0\n[0.0, 0.0]::1\n", 3),
        ("[[0,0],[1,1]]::1.0\n[0.0; 0.0]::0\n", 2),
        ("[[0,0],[1,1]]::-1\n[0.0, 0.0]::0\n", 1),
        ("[[0,0],[1,1]]::1.0\n[0.0, 0.0]\n", 2),
        ("[[0,0],[1,1]]::0.1\n[0.0, 0.0]::0\n[900000.0, 900000.0]::0\n", 1),
    ] {
        std::fs::write(&p, text).unwrap();
        let e = beaconloc_io::read_danis_occ(&p).unwrap_err();
        assert_eq!(e.line(), Some(line), "{text:?}: {e}");
    }
    std::fs::write(&p, "").unwrap();
    assert!(matches!(beaconloc_io::read_danis_occ(&p), Err(IoError::Empty { .. })));
}

// ------------------------------------------------------------------- UJI

#[test]
fn uji_fixture_keeps_phones_campaigns_and_split() {
    let (survey, report) = uji::import_zone(&data("uji-mini"), uji::Zone::Library).unwrap();
    assert_eq!(survey.beacons.len(), 24);
    assert_eq!(survey.beacons[0].id.0, "23");
    assert_eq!(survey.scans.len(), 20);
    assert_eq!(report.rows_read, 20);
    let s0 = &survey.scans[0];
    assert_eq!((s0.device.as_str(), s0.tx_power_dbm, s0.campaign, s0.point, s0.sample), ("A5", -12.0, 2, 1, 1));
    assert_eq!(s0.split, uji::Split::Train);
    assert!(s0.rssi_dbm.iter().all(Option::is_none), "the first scan heard nothing (all 100)");
    assert_eq!(survey.scans[1].rssi_dbm[0], Some(-57.0));
    assert_eq!(survey.scans[1].rssi_dbm[2], None);
    let s = &survey.scans[14];
    assert_eq!((s.device.as_str(), s.campaign, s.split), ("S6", 3, uji::Split::Test));
    assert!(report.notes.iter().any(|n| n.contains("heard no beacon")), "{report}");
    // Written and read back: the same survey.
    let dir = tempfile::tempdir().unwrap();
    uji::write_survey(dir.path(), &survey).unwrap();
    assert_eq!(uji::read_survey(dir.path()).unwrap(), survey);
    // And a plain scenario reader sees ordinary fingerprints.
    let (sc, _) = beaconloc_io::read_scenario(dir.path()).unwrap();
    let heard: usize = survey.scans.iter().map(|s| s.rssi_dbm.iter().flatten().count()).sum();
    assert_eq!(sc.fingerprints.len(), heard);
}

#[test]
fn uji_bad_rows_are_named_by_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    copy_tree(&data("uji-mini"), dir.path());
    let rss = dir.path().join("data/rss/lib_rss.csv");
    let ids = dir.path().join("data/rss/lib_ids.csv");
    let crd = dir.path().join("data/rss/lib_crd.csv");
    let good_rss = std::fs::read_to_string(&rss).unwrap();
    let row = |v: &str| std::iter::repeat_n("100", 23).chain(std::iter::once(v)).collect::<Vec<_>>().join(",");

    replace_line(&rss, 4, &row("-6x"));
    let e = uji::import_zone(dir.path(), uji::Zone::Library).unwrap_err();
    assert!(e.to_string().contains("lib_rss.csv line 4, column `46`"), "{e}");
    replace_line(&rss, 4, "100,100");
    assert!(matches!(uji::import_zone(dir.path(), uji::Zone::Library), Err(IoError::FieldCount { line: 4, expected: 24, found: 2, .. })));
    replace_line(&rss, 4, &row("-250"));
    let (_, report) = uji::import_zone(dir.path(), uji::Zone::Library).unwrap();
    assert_eq!(report.skipped_rows(), 1, "{report}");
    std::fs::write(&rss, &good_rss).unwrap();

    replace_line(&ids, 6, "92200106");
    let e = uji::import_zone(dir.path(), uji::Zone::Library).unwrap_err();
    assert!(e.to_string().contains("lib_ids.csv line 6") && e.to_string().contains("phone code 9"), "{e}");
    replace_line(&ids, 6, "12200106");

    let s = std::fs::read_to_string(&crd).unwrap();
    std::fs::write(&crd, s.lines().take(19).collect::<Vec<_>>().join("\n") + "\n").unwrap();
    let e = uji::import_zone(dir.path(), uji::Zone::Library).unwrap_err();
    assert!(e.to_string().contains("lib_crd.csv") && e.to_string().contains("row-aligned"), "{e}");

    assert!(matches!(uji::import_zone(dir.path(), uji::Zone::Office), Err(IoError::MissingFile { .. })));
}

#[test]
fn survey_reader_names_bad_rows() {
    let (survey, _) = uji::import_zone(&data("uji-mini"), uji::Zone::Library).unwrap();
    let dir = tempfile::tempdir().unwrap();
    uji::write_survey(dir.path(), &survey).unwrap();
    let fp = dir.path().join("fingerprints.csv");
    let good = std::fs::read_to_string(&fp).unwrap();
    replace_line(&fp, 3, "29.22,12.91,99,-59,2");
    assert!(uji::read_survey(dir.path()).unwrap_err().to_string().contains("fingerprints.csv line 3, column `beacon`"));
    replace_line(&fp, 3, "29.22,12.91,24,-59,9999");
    assert!(uji::read_survey(dir.path()).unwrap_err().to_string().contains("fingerprints.csv line 3, column `scan`"));
    replace_line(&fp, 3, "1.0,12.91,24,-59,2");
    assert!(uji::read_survey(dir.path()).unwrap_err().to_string().contains("differs from the scan"));
    std::fs::write(&fp, good).unwrap();
    let sc = dir.path().join("scans.csv");
    replace_line(&sc, 2, "1,29.22,12.91,A5,-12,2,1,1,validation");
    assert!(uji::read_survey(dir.path()).unwrap_err().to_string().contains("scans.csv line 2, column `split`"));
}

// ------------------------------------------------------------ map files

fn arb_grid() -> impl Strategy<Value = OccupancyGrid> {
    (1usize..20, 1usize..20, 0.01..1.0f64, -20.0..20.0f64, -20.0..20.0f64).prop_flat_map(|(w, h, r, ox, oy)| {
        prop::collection::vec(prop_oneof![Just(Cell::Free), Just(Cell::Occupied), Just(Cell::Unknown)], w * h)
            .prop_map(move |c| OccupancyGrid::new(r, Point2::new(ox, oy), w, h, c).unwrap())
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn ros_map_round_trips(g in arb_grid()) {
        let dir = tempfile::tempdir().unwrap();
        let yaml = beaconloc_io::write_map(dir.path(), "map", &g).unwrap();
        prop_assert_eq!(beaconloc_io::read_map(&yaml).unwrap(), g);
    }
}

#[test]
fn ros_map_png_negate_alpha_and_top_row() {
    let dir = tempfile::tempdir().unwrap();
    // 2 x 2 RGBA: top-left black (occupied), top-right transparent, bottom
    // row white (free) and mid grey (unknown).
    let mut img = image::RgbaImage::new(2, 2);
    img.put_pixel(0, 0, image::Rgba([0, 0, 0, 255]));
    img.put_pixel(1, 0, image::Rgba([255, 255, 255, 0]));
    img.put_pixel(0, 1, image::Rgba([255, 255, 255, 255]));
    img.put_pixel(1, 1, image::Rgba([128, 128, 128, 255]));
    img.save(dir.path().join("m.png")).unwrap();
    let yaml = dir.path().join("m.yaml");
    std::fs::write(&yaml, "image: m.png\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
    let g = beaconloc_io::read_map(&yaml).unwrap();
    assert_eq!(g.cell(0, 1), Some(Cell::Occupied));
    assert_eq!(g.cell(1, 1), Some(Cell::Unknown));
    assert_eq!(g.cell(0, 0), Some(Cell::Free));
    assert_eq!(g.cell(1, 0), Some(Cell::Unknown));
    assert!(g.is_free(Point2::new(1.2, 2.2)));
    std::fs::write(&yaml, "image: m.png\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\nnegate: 1\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
    let g = beaconloc_io::read_map(&yaml).unwrap();
    assert_eq!(g.cell(0, 1), Some(Cell::Free));
    assert_eq!(g.cell(0, 0), Some(Cell::Occupied));
    for (bad, what) in [
        ("image: m.png\nresolution: 0.5\norigin: [1.0, 2.0, 0.3]\n", "yaw"),
        ("image: m.png\nresolution: 0\norigin: [1.0, 2.0, 0.0]\n", "resolution"),
        ("image: m.png\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\nfree_thresh: 0.9\n", "thresholds"),
        ("image: m.png\nresolution: 0.5\norigin: [1.0, 2.0]\n", "origin"),
        ("image: m.png\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\nmode: fancy\n", "mode"),
        ("image: missing.png\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\n", "missing.png"),
        ("resolution: [\n", "m.yaml"),
    ] {
        std::fs::write(&yaml, bad).unwrap();
        let e = beaconloc_io::read_map(&yaml).unwrap_err().to_string();
        assert!(e.contains(what), "{bad:?}: {e}");
    }
    std::fs::write(dir.path().join("junk.png"), b"not a png at all").unwrap();
    std::fs::write(&yaml, "image: junk.png\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\n").unwrap();
    assert!(beaconloc_io::read_map(&yaml).unwrap_err().to_string().contains("junk.png"));
}

// ------------------------------------------------------ the real datasets

#[test]
fn real_danis_tracks_import_and_match_their_grid() {
    let Some(src) = shared("danis-tetam") else { return };
    let receivers = danis::read_receivers(&src).unwrap();
    assert_eq!(receivers.len(), 12);
    let tracks = danis::list_tracks(&src).unwrap();
    assert_eq!(tracks.len(), 9);
    let grid = beaconloc_io::read_danis_occ(&src.join("occ/tetam_0.1.occ")).unwrap();
    assert_eq!((grid.width(), grid.height()), (208, 178));
    let (mut read, mut kept, mut in_free, mut truth) = (0, 0, 0.0, 0usize);
    for name in &tracks {
        let t = danis::import_track(&src, name, &receivers).unwrap();
        read += t.report.rows_read;
        kept += t.report.rows_kept;
        in_free += danis::truth_in_free_space(&t, &grid) * t.scenario.truth.len() as f64;
        truth += t.scenario.truth.len();
        let z = t.mean_z_m().unwrap();
        assert!((1.5..2.0).contains(&z), "{name}: mean beacon height {z}");
    }
    // SOURCE.md: 16,018 packets; two hold positive RSSI (+29, +42 dBm).
    assert_eq!(read, 16018);
    assert_eq!(kept, 16016);
    // 1 = occupied, 0 = free: the camera truth lies in free cells.
    let frac = in_free / truth as f64;
    assert!(frac > 0.97, "only {frac} of the truth in free cells");
    for res in ["0.2", "0.5", "1.0"] {
        beaconloc_io::read_danis_occ(&src.join(format!("occ/tetam_{res}.occ"))).unwrap();
    }
}

#[test]
fn real_uji_zones_import_with_the_benchmark_split() {
    let Some(src) = shared("uji-ble-2018") else { return };
    let (lib, _) = uji::import_zone(&src, uji::Zone::Library).unwrap();
    assert_eq!(lib.beacons.len(), 24);
    assert_eq!(lib.scans.len(), 2100);
    let train = lib.scans.iter().filter(|s| s.split == uji::Split::Train).count();
    assert_eq!((train, lib.scans.len() - train), (876, 1224));
    for (d, n) in [("A5", 696), ("BQ", 708), ("S6", 696)] {
        assert_eq!(lib.scans.iter().filter(|s| s.device == d).count(), n, "{d}");
    }
    let (geo, _) = uji::import_zone(&src, uji::Zone::Office).unwrap();
    assert_eq!(geo.beacons.len(), 22);
    assert_eq!(geo.scans.len(), 2652);
    for p in [-4.0, -12.0, -20.0] {
        assert_eq!(geo.scans.iter().filter(|s| s.tx_power_dbm == p).count(), 884);
    }
    // 48 of the 68 office points train.
    let mut pts: Vec<u32> = geo.scans.iter().filter(|s| s.split == uji::Split::Train).map(|s| s.point).collect();
    pts.sort();
    pts.dedup();
    assert_eq!(pts.len(), 48);
    // Train and test campaigns never share a surveyed point in the library.
    let key = |s: &uji::Scan| ((s.x_m * 100.0).round() as i64, (s.y_m * 100.0).round() as i64);
    let tr: std::collections::HashSet<_> = lib.scans.iter().filter(|s| s.split == uji::Split::Train).map(key).collect();
    assert!(lib.scans.iter().filter(|s| s.split == uji::Split::Test).all(|s| !tr.contains(&key(s))));
}

// ------------------------------------------------- garbage never panics

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Random bytes or mangled lines in any of the importers' files give
    /// an import or an error naming the file, never a panic.
    #[test]
    fn importers_survive_garbage(
        bytes in prop::collection::vec(any::<u8>(), 0..400),
        line in 1usize..20,
        text in "[-0-9a-f.,:\\[\\] eE]{0,60}",
        which in 0usize..6,
    ) {
        let dir = tempfile::tempdir().unwrap();
        copy_tree(&data("danis-mini"), &dir.path().join("danis"));
        copy_tree(&data("uji-mini"), &dir.path().join("uji"));
        let files = [
            dir.path().join("danis/trk/mini_all_sensors.mbd"),
            dir.path().join("danis/cnf/tetam.dev"),
            dir.path().join("danis/occ/tetam_1.0.occ"),
            dir.path().join("uji/data/rss/lib_rss.csv"),
            dir.path().join("uji/data/rss/lib_ids.csv"),
            dir.path().join("uji/data/dep/lib.csv"),
        ];
        let f = &files[which];
        if bytes.len() % 2 == 0 {
            std::fs::write(f, &bytes).unwrap();
        } else {
            let s = std::fs::read_to_string(f).unwrap();
            let mut lines: Vec<String> = s.lines().map(str::to_string).collect();
            let k = (line - 1) % lines.len().max(1);
            if lines.is_empty() { lines.push(String::new()); }
            lines[k] = text.clone();
            std::fs::write(f, lines.join("\n")).unwrap();
        }
        let check = |e: IoError| {
            let p = e.path().to_path_buf();
            assert!(files.iter().any(|f| p.starts_with(f) || f.starts_with(&p) || p.starts_with(dir.path())), "{e}");
        };
        match danis::read_receivers(&dir.path().join("danis")) {
            Ok(r) => { if let Err(e) = danis::import_track(&dir.path().join("danis"), "mini", &r) { check(e) } }
            Err(e) => check(e),
        }
        if let Err(e) = beaconloc_io::read_danis_occ(&files[2]) { check(e) }
        if let Err(e) = uji::import_zone(&dir.path().join("uji"), uji::Zone::Library) { check(e) }
    }
}
