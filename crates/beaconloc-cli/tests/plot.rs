//! `beaconloc plot` end to end: the example scenario located, then drawn as
//! PNG and SVG; a method filter; bad input is an error naming it.

mod common;

use common::{bin, example, ok, ok_stderr, run};

#[test]
fn plot_png_and_svg_of_a_located_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let poses = dir.path().join("poses.csv");
    ok(bin().arg("locate").arg(example()).args(["--method", "pf,knn3", "--filter", "ab", "--out"]).arg(&poses));

    let png = dir.path().join("track.png");
    let err = ok_stderr(bin().arg("plot").arg(example()).arg("--poses").arg(&poses).arg("--out").arg(&png));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert!(err.contains("pf_ab: ") && err.contains("knn3_ab: "), "{err}");
    assert!(err.contains("mean error"), "the example has truth: errors are reported\n{err}");

    let svg = dir.path().join("track.svg");
    ok_stderr(bin().arg("plot").arg(example()).arg("--poses").arg(&poses).args(["--method", "pf_ab", "--out"]).arg(&svg));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") || text.contains("<svg"), "not an SVG");
    assert!(text.contains("pf_ab"), "the legend names the method");
    assert!(!text.contains("knn3_ab"), "--method keeps only pf_ab");
}

#[test]
fn plot_errors_name_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let poses = dir.path().join("poses.csv");
    ok(bin().arg("locate").arg(example()).args(["--method", "trilat", "--filter", "ab", "--out"]).arg(&poses));

    let out = run(bin().arg("plot").arg(example()).arg("--poses").arg(&poses).args(["--method", "pf_xx", "--out"]).arg(dir.path().join("a.png")));
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("pf_xx") && err.contains("trilat-gn_ab"), "{err}");

    let jpg = dir.path().join("a.jpg");
    let out = run(bin().arg("plot").arg(example()).arg("--poses").arg(&poses).arg("--out").arg(&jpg));
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("a.jpg"));
    assert!(!jpg.exists());

    let out = run(bin().arg("plot").arg(example()).arg("--poses").arg(dir.path().join("missing.csv")));
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.csv"));
}
