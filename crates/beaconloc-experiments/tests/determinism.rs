//! Same seed, same bytes: every experiment twice into two folders, every
//! file compared; another seed changes the data.

use std::collections::BTreeMap;
use std::path::Path;

fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

#[test]
fn same_seed_gives_byte_identical_files() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let quick = beaconloc_experiments::Scale::Quick;
    let oa = beaconloc_experiments::run_scaled_observed("all", 5, a.path(), quick, &mut |_, _| {}).unwrap();
    beaconloc_experiments::run_scaled_observed("all", 5, b.path(), quick, &mut |_, _| {}).unwrap();
    let (fa, fb) = (files(a.path()), files(b.path()));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    for (name, bytes) in &fa {
        assert!(bytes == &fb[name], "{name} differs between two runs with the same seed");
    }
    // Every file an experiment reports is there, plus the top-level report.
    let reported: usize = oa.iter().map(|o| o.files.len()).sum();
    assert_eq!(fa.len(), reported + 1);
    for e in beaconloc_experiments::registry() {
        assert!(fa.contains_key(&format!("{}/report.md", e.name())), "{} has no report.md", e.name());
        let pngs = fa.keys().filter(|k| k.starts_with(&format!("{}/", e.name())) && k.ends_with(".png")).count();
        let svgs = fa.keys().filter(|k| k.starts_with(&format!("{}/", e.name())) && k.ends_with(".svg")).count();
        let csvs = fa.keys().filter(|k| k.starts_with(&format!("{}/", e.name())) && k.ends_with(".csv")).count();
        assert!(pngs >= 1 && pngs == svgs && csvs >= 1, "{}: {pngs} png, {svgs} svg, {csvs} csv", e.name());
    }
    for (name, bytes) in &fa {
        if name.ends_with(".png") {
            assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{name} is not a PNG");
        }
        if name.ends_with(".svg") {
            let text = std::str::from_utf8(bytes).unwrap();
            assert!(text.contains("<svg") && text.contains("<text"), "{name}: no SVG or no text in it");
        }
    }
}

#[test]
fn another_seed_changes_the_data() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    beaconloc_experiments::run("rssi-variability", 1, a.path()).unwrap();
    beaconloc_experiments::run("rssi-variability", 2, b.path()).unwrap();
    assert_ne!(files(a.path())["timeseries.csv"], files(b.path())["timeseries.csv"]);
}

#[test]
fn unknown_name_lists_the_valid_ones() {
    let d = tempfile::tempdir().unwrap();
    let e = beaconloc_experiments::run("kidnapped-robot", 1, d.path()).unwrap_err().to_string();
    for n in ["rssi-variability", "rssi-vs-distance", "filters", "localization", "all"] {
        assert!(e.contains(n), "{e}");
    }
    assert!(std::fs::read_dir(d.path()).unwrap().next().is_none(), "nothing is written for an unknown name");
}
