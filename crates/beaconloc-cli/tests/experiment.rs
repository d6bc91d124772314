//! End-to-end tests of `beaconloc experiment`: the real binary, real files.

mod common;
use common::bin;



#[test]
fn experiment_writes_a_report_folder() {
    let d = tempfile::tempdir().unwrap();
    let out = bin().args(["experiment", "filters", "--seed", "3", "--out"]).arg(d.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["report.md", "filters.png", "filters.svg", "series.csv", "mean_response.csv", "mean_response.png"] {
        assert!(d.path().join(f).is_file(), "{f} missing");
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("moving average N = 5: settling"), "{stdout}");
    let report = std::fs::read_to_string(d.path().join("report.md")).unwrap();
    assert!(report.contains("| alpha-beta settings 1 (0.35 / 0.02) |"), "{report}");
}

#[test]
fn unknown_experiment_is_a_usage_error_listing_the_valid_ones() {
    let d = tempfile::tempdir().unwrap();
    let out = bin().args(["experiment", "kidnapped-by-aliens", "--out"]).arg(d.path().join("x")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    for n in ["rssi-variability", "rssi-vs-distance", "filters", "localization", "all"] {
        assert!(err.contains(n), "{err}");
    }
    assert!(!d.path().join("x").exists());
}

#[test]
fn all_links_every_experiment_from_the_top_report() {
    let d = tempfile::tempdir().unwrap();
    let out = bin().args(["experiment", "all", "--quick", "--out"]).arg(d.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let top = std::fs::read_to_string(d.path().join("report.md")).unwrap();
    for n in ["rssi-variability", "rssi-vs-distance", "filters", "localization", "kidnapped"] {
        assert!(top.contains(&format!("]({n}/report.md)")), "{top}");
        assert!(d.path().join(n).join("report.md").is_file());
    }
}
