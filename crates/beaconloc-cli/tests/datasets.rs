//! End-to-end: `beaconloc import`, `bench-dataset`, `locate --map` and
//! `calibrate --from-truth` on the committed excerpts of the public
//! recordings, and on the recordings themselves (../shared/datasets, always
//! there in CI), where the README's claims are checked.

mod common;
use common::{bin, ok, run};

use std::path::{Path, PathBuf};
use std::process::Command;


fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../beaconloc-io/tests/data").join(name)
}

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



fn json(cmd: &mut Command) -> serde_json::Value {
    serde_json::from_str(&ok(cmd)).expect("prints JSON")
}

/// The mean of row (track, method, models) of `bench-dataset danis-tetam --json`.
fn danis_mean(rows: &serde_json::Value, track: &str, method: &str, models: &str) -> f64 {
    rows.as_array()
        .unwrap()
        .iter()
        .find(|r| r["track"] == track && r["method"] == method && r["models"].as_str().unwrap().starts_with(models))
        .and_then(|r| r["stats"]["mean"].as_f64())
        .unwrap_or_else(|| panic!("no row {track} / {method} / {models}"))
}

#[test]
fn import_usage_errors_and_existing_targets() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(bin().args(["import", "nope"]).arg(fixture("danis-mini")).arg("--out").arg(dir.path()));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("uji-ble-2018, danis-tetam"));
    let out = run(bin().args(["import", "danis-tetam"]).arg(fixture("danis-mini")).arg("--out").arg(dir.path()).args(["--track", "bogus"]));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("mini, other, all"));
    let out = run(bin().args(["import", "danis-tetam"]).arg(fixture("danis-mini")).arg("--out").arg(dir.path()).args(["--grid", "0.3"]));
    assert_eq!(out.status.code(), Some(2));
    ok(bin().args(["import", "danis-tetam"]).arg(fixture("danis-mini")).arg("--out").arg(dir.path()).args(["--grid", "1.0"]));
    let out = run(bin().args(["import", "danis-tetam"]).arg(fixture("danis-mini")).arg("--out").arg(dir.path()).args(["--grid", "1.0"]));
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--force"));
    ok(bin().args(["import", "danis-tetam"]).arg(fixture("danis-mini")).arg("--out").arg(dir.path()).args(["--grid", "1.0", "--force"]));
}

#[test]
fn danis_fixture_import_locate_with_map_calibrate_and_bench() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(bin().args(["import", "danis-tetam"]).arg(fixture("danis-mini")).arg("--out").arg(dir.path()).args(["--grid", "1.0"]));
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("skipped 1: RSSI outside [-127, 0] dBm"), "{err}");
    let mini = dir.path().join("mini");
    for f in ["beacons.csv", "rssi.csv", "truth.csv", "map.yaml", "map.pgm", "scenario.yaml"] {
        assert!(mini.join(f).is_file(), "{f} not written");
    }
    let poses = dir.path().join("poses.csv");
    let out = run(bin().arg("locate").arg(&mini).args(["--method", "pf", "--receiver-z", "1.8", "--particles", "300", "--map"]).arg(mini.join("map.yaml")).arg("--out").arg(&poses));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("map "), "the map is reported");
    // Calibrated from the other track's truth, written beside the scenario.
    let cal = dir.path().join("cal.csv");
    let out = ok(bin().arg("calibrate").arg(&mini).args(["--from-truth", "--receiver-z", "1.8", "--with"]).arg(dir.path().join("other")).arg("--out").arg(&cal).arg("--json"));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["pooled"]["path_loss_exponent"].as_f64().unwrap() > 0.0);
    let beacons = std::fs::read_to_string(&cal).unwrap();
    assert!(beacons.starts_with("id,x,y,z,rssi_at_1m,path_loss_exponent"), "{beacons}");
    // --with without --from-truth is a usage error.
    let out = run(bin().arg("calibrate").arg(&mini).arg("--with").arg(dir.path().join("other")));
    assert_eq!(out.status.code(), Some(2));
    let rows = json(bin().args(["bench-dataset", "danis-tetam"]).arg(dir.path()).args(["--json", "--map", "--receiver-z", "1.8", "--particles", "300", "--period", "0.25"]));
    for track in ["mini", "other"] {
        assert!(danis_mean(&rows, track, "naive 3-NN fingerprints", "radio map").is_finite());
        assert!(danis_mean(&rows, track, "particle filter + map", "per receiver").is_finite());
        assert!(danis_mean(&rows, track, "trilateration (Gauss-Newton)", "pooled").is_finite());
        // The leave-one-track-out radio map (the docs' long run on the
        // real tracks is `no-run`; this is the same code on the fixture).
        assert!(danis_mean(&rows, track, "particle filter + map + radio map", "radio map: other tracks' truth").is_finite());
    }
}

#[test]
fn uji_fixture_import_calibrate_and_bench() {
    let dir = tempfile::tempdir().unwrap();
    ok(bin().args(["import", "uji-ble-2018"]).arg(fixture("uji-mini")).arg("--out").arg(dir.path()).args(["--zone", "lib"]));
    let lib = dir.path().join("lib");
    for f in ["beacons.csv", "scans.csv", "fingerprints.csv", "scenario.yaml"] {
        assert!(lib.join(f).is_file(), "{f} not written");
    }
    let v = json(bin().args(["bench-dataset", "uji-ble-2018"]).arg(&lib).arg("--json"));
    let rows = v["rows"].as_array().unwrap();
    assert!(rows.iter().any(|r| r["method"].as_str().unwrap().starts_with("naive 3-NN") && r["stats"]["mean"].is_f64()));
    assert!(rows.iter().any(|r| r["method"].as_str().unwrap().starts_with("beaconloc wknn3") && r["stats"]["p75"].is_f64()));
    let out = ok(bin().arg("calibrate").arg(&lib).args(["--from-truth", "--out"]).arg(dir.path().join("b.csv")));
    assert!(out.contains("receiver offsets"), "{out}");
    assert!(dir.path().join("receivers.csv").is_file());
}

/// The README's "Results on public recordings": the particle filter with
/// the map beats the naive fingerprint baseline on every Danis track, and
/// per-receiver calibration from truth beats one pooled fit (mean over the
/// tracks, fitted on the other tracks) for trilateration and the filter.
#[test]
fn real_danis_claims_of_the_readme_hold() {
    let Some(src) = shared("danis-tetam") else { return };
    let dir = tempfile::tempdir().unwrap();
    ok(bin().args(["import", "danis-tetam"]).arg(&src).arg("--out").arg(dir.path()));
    let pf = json(bin().args(["bench-dataset", "danis-tetam"]).arg(dir.path()).args(README_PF).arg("--json"));
    let trilat = json(bin().args(["bench-dataset", "danis-tetam"]).arg(dir.path()).args(README_TRILAT).arg("--json"));
    let tracks: Vec<String> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect();
    assert_eq!(tracks.len(), 9);
    let (mut own_pf, mut pooled_pf, mut own_tri, mut pooled_tri) = (0.0, 0.0, 0.0, 0.0);
    for t in &tracks {
        let naive = danis_mean(&pf, t, "naive 3-NN fingerprints", "radio map");
        let p = danis_mean(&pf, t, "particle filter + map", "per receiver");
        assert!(p < naive, "{t}: particle filter {p} m, naive 3-NN {naive} m");
        own_pf += p;
        pooled_pf += danis_mean(&pf, t, "particle filter + map", "pooled");
        own_tri += danis_mean(&trilat, t, "trilateration (Gauss-Newton)", "per receiver");
        pooled_tri += danis_mean(&trilat, t, "trilateration (Gauss-Newton)", "pooled");
    }
    assert!(own_pf < pooled_pf, "per receiver {own_pf} vs pooled {pooled_pf} (sums over tracks)");
    assert!(own_tri < pooled_tri, "per receiver {own_tri} vs pooled {pooled_tri} (sums over tracks)");
}

/// The flags of the README's particle-filter rows.
const README_PF: &[&str] =
    &["--method", "pf", "--map", "--receiver-z", "1.8", "--filter", "recent", "--period", "0.25", "--sigma-db", "6", "--walk-sigma", "0.8"];
/// The flags of the README's trilateration rows.
const README_TRILAT: &[&str] = &["--method", "trilat", "--receiver-z", "1.8", "--filter", "ma5"];

#[test]
fn real_uji_library_reproduces_the_naive_baseline_scale() {
    let Some(src) = shared("uji-ble-2018") else { return };
    let dir = tempfile::tempdir().unwrap();
    ok(bin().args(["import", "uji-ble-2018"]).arg(&src).arg("--out").arg(dir.path()));
    let v = json(bin().args(["bench-dataset", "uji-ble-2018"]).arg(dir.path().join("lib")).arg("--json"));
    let naive = v["rows"][0]["stats"]["mean"].as_f64().unwrap();
    // The published split gives about 2.30 m; ours (all three phones,
    // scans that heard a beacon) is within half a metre of it.
    assert!((naive - 2.30).abs() < 0.5, "naive 3-NN {naive} m");
    assert_eq!(v["test_scans"], 1092);
}
