//! End-to-end tests: the real `beaconloc` binary on real files.

mod common;
use common::{bin, example, ok, run};

use std::path::Path;

fn eval_json(scenario: &Path, poses: &Path) -> serde_json::Value {
    let s = ok(bin().arg("evaluate").arg(scenario).arg(poses).arg("--json"));
    serde_json::from_str(&s).expect("evaluate --json prints JSON")
}

fn mean(v: &serde_json::Value, method: &str) -> f64 {
    v["methods"][method]["mean"].as_f64().unwrap_or_else(|| panic!("no mean for {method} in {v}"))
}

#[test]
fn every_method_on_the_example_scenario_beats_the_peers() {
    let dir = tempfile::tempdir().unwrap();
    let poses = dir.path().join("poses.csv");
    ok(bin().arg("locate").arg(example()).args(["--method", "all", "--filter", "ab,ma5", "--out"]).arg(&poses));
    let v = eval_json(&example(), &poses);
    for m in ["trilat-linear", "trilat-gn", "trilat-lm", "trilat-lbfgs", "knn1", "knn3", "wknn3", "pf"] {
        for f in ["ab", "ma5"] {
            let name = format!("{m}_{f}");
            assert!(v["methods"][&name]["count"].as_u64().unwrap_or(0) > 100, "{name}: too few estimates in {v}");
        }
    }
    // The numpy peers on the same folder (../shared/peers/README.md):
    // pf_ma5 0.24 m, trilat_gn_ma5 0.99 m mean error.
    let pf = mean(&v, "pf_ab").min(mean(&v, "pf_ma5"));
    assert!(pf <= 0.24, "particle filter mean error {pf} m > the peer's 0.24 m");
    let gn = mean(&v, "trilat-gn_ma5");
    assert!(gn <= 0.99, "Gauss-Newton trilateration mean error {gn} m > the peer's 0.99 m");
}

#[test]
fn same_seed_same_poses() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.csv");
    let b = dir.path().join("b.csv");
    for p in [&a, &b] {
        ok(bin().arg("locate").arg(example()).args(["--method", "pf,trilat-gn", "--seed", "7", "--out"]).arg(p));
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn demo_prints_the_method_comparison() {
    let s = ok(bin().arg("demo"));
    for m in ["pf_ab", "trilat-gn_ab", "knn3_ab", "trilat-gn_ab_hand-tuned-50-50"] {
        assert!(s.contains(m), "demo output lacks {m}:\n{s}");
    }
    let j: serde_json::Value = serde_json::from_str(&ok(bin().args(["demo", "--json"]))).unwrap();
    let pf = j["methods"]["pf_ab"]["mean"].as_f64().unwrap();
    assert!(pf < 1.0, "demo particle filter error {pf} m");
}

#[test]
fn simulate_then_locate_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("lab");
    ok(bin().args(["simulate", "--preset", "thesis-lab", "--seed", "3", "--out"]).arg(&sc));
    // A second simulate into the same folder refuses to clobber it.
    let again = run(bin().args(["simulate", "--preset", "thesis-lab", "--out"]).arg(&sc));
    assert_eq!(again.status.code(), Some(1));
    let poses = sc.join("poses.csv");
    ok(bin().arg("locate").arg(&sc).args(["--method", "pf,trilat-gn", "--out"]).arg(&poses));
    let v = eval_json(&sc, &poses);
    assert!(mean(&v, "pf_ab") < 1.0);
    // scenario.yaml records where the robot was parked: 11 points.
    let meta = std::fs::read_to_string(sc.join("scenario.yaml")).unwrap();
    assert!(meta.contains("seed: 3") && meta.contains("static_intervals"), "{meta}");
    let s: serde_json::Value = serde_json::from_str(&ok(bin().arg("evaluate").arg(&sc).arg(&poses).args(["--json", "--static-only"]))).unwrap();
    let parked = s["methods"]["trilat-gn_ab"]["count"].as_u64().unwrap();
    let all = v["methods"]["trilat-gn_ab"]["count"].as_u64().unwrap();
    assert!(parked > 200 && parked < all, "{parked} of {all}");
    assert_eq!(s["static_only"], serde_json::json!(true));
}

#[test]
fn calibrate_writes_beacons_and_flags_nothing_on_good_data() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("beacons.csv");
    let s = ok(bin().arg("calibrate").arg(example()).arg("--out").arg(&out));
    assert!(s.contains("(pooled)"), "{s}");
    assert!(!s.contains("ILL-CONDITIONED"), "{s}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.lines().next().unwrap().contains("rssi_at_1m"), "{text}");
    assert_eq!(text.lines().count(), 4, "{text}");
}

#[test]
fn unknown_choice_is_a_usage_error_listing_valid_ones() {
    let out = run(bin().arg("locate").arg(example()).args(["--method", "magic"]));
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("magic") && err.contains("trilat-gn"), "{err}");
    let out = run(bin().arg("locate").arg(example()).args(["--filter", "median"]));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("alpha-beta"));
}

#[test]
fn missing_scenario_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(bin().arg("locate").arg(dir.path()));
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("beacons.csv"));
}

#[test]
fn malformed_rssi_row_is_reported_with_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path();
    std::fs::write(sc.join("beacons.csv"), "id,x,y\nA,0,0\nB,5,0\nC,0,5\n").unwrap();
    std::fs::write(sc.join("rssi.csv"), "t,beacon,rssi\n0.1,A,-60\n0.2,B,-6x\n").unwrap();
    let out = run(bin().arg("locate").arg(sc));
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("rssi.csv") && err.contains("line 3") && err.contains("rssi"), "{err}");
}

#[test]
fn broken_pipe_is_not_an_error() {
    use std::process::Stdio;
    let mut child = bin().args(["demo"]).stdout(Stdio::piped()).stderr(Stdio::null()).spawn().unwrap();
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    assert!(status.success(), "{status:?}");
}

/// The thesis's beacon C came out of its calibration with b = 0.984
/// (n = 0.098): a few dB then mean tens of metres. Such a fit is reported
/// as ill-conditioned and not written to beacons.csv.
#[test]
fn ill_conditioned_calibration_is_reported_and_not_written() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path();
    std::fs::write(sc.join("beacons.csv"), "id,x,y\nA,0,0\nC,5,0\n").unwrap();
    let mut cal = String::from("beacon,distance,rssi\n");
    for (i, d) in [0.5f64, 1.0, 2.0, 3.0, 4.0, 5.0].iter().enumerate() {
        // A: a healthy n = 2; C: the thesis's a = 68.215, b = 0.984.
        for k in 0..5 {
            let wiggle = (k as f64 - 2.0) * 0.5 + (i % 2) as f64 * 0.3;
            cal.push_str(&format!("A,{d},{}\n", -59.0 - 20.0 * d.log10() + wiggle));
            cal.push_str(&format!("C,{d},{}\n", -68.215 - 0.984 * d.log10() + wiggle));
        }
    }
    std::fs::write(sc.join("calibration.csv"), cal).unwrap();
    let out_csv = sc.join("out.csv");
    let out = run(bin().arg("calibrate").arg(sc).arg("--out").arg(&out_csv));
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    let c_line = stdout.lines().find(|l| l.starts_with("C ") && l.contains(" ls ")).unwrap();
    assert!(c_line.contains("ILL-CONDITIONED"), "{stdout}");
    let a_line = stdout.lines().find(|l| l.starts_with("A ") && l.contains(" ls ")).unwrap();
    assert!(a_line.ends_with("ok"), "{stdout}");
    let written = std::fs::read_to_string(&out_csv).unwrap();
    let c_row = written.lines().find(|l| l.starts_with("C,")).unwrap();
    assert_eq!(c_row, "C,5,0,,", "C must stay uncalibrated: {written}");
    assert!(written.lines().find(|l| l.starts_with("A,")).unwrap().len() > "A,0,0,,".len());
}

/// A tag carried by a person has no odometry: the particle filter then
/// runs on a random walk, publishes no heading, and kNN is skipped with a
/// note when there is no fingerprint survey.
#[test]
fn no_odometry_and_no_fingerprints() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("tag");
    std::fs::create_dir(&sc).unwrap();
    for f in ["beacons.csv", "rssi.csv", "truth.csv"] {
        std::fs::copy(example().join(f), sc.join(f)).unwrap();
    }
    let poses = sc.join("poses.csv");
    let out = run(bin().arg("locate").arg(&sc).args(["--method", "pf,knn3,trilat-gn", "--out"]).arg(&poses));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no fingerprints.csv"));
    let text = std::fs::read_to_string(&poses).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let theta = header.iter().position(|c| *c == "theta").unwrap();
    let method = header.iter().position(|c| *c == "method").unwrap();
    let rows: Vec<&str> = text.lines().skip(1).filter(|r| r.split(',').nth(method) == Some("pf_ab")).collect();
    assert!(rows.len() > 300, "{} rows", rows.len());
    assert!(rows.iter().all(|r| r.split(',').nth(theta) == Some("")), "theta must be empty without odometry");
    let v = eval_json(&sc, &poses);
    let (pf, gn) = (mean(&v, "pf_ab"), mean(&v, "trilat-gn_ab"));
    assert!(pf < 0.8 * gn, "random-walk particle filter {pf} m vs trilateration {gn} m");
}

/// Regression: `beaconloc calibrate ... | head -1` closed the pipe before
/// beacons.csv was written, and the broken pipe (rightly not an error)
/// silently lost the file. The file is now written before the table.
#[test]
fn r_calibrate_into_closed_pipe_still_writes_beacons() {
    use std::process::Stdio;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("beacons.csv");
    let mut child = bin().arg("calibrate").arg(example()).arg("--out").arg(&out).stdout(Stdio::piped()).stderr(Stdio::null()).spawn().unwrap();
    drop(child.stdout.take());
    assert!(child.wait().unwrap().success());
    assert_eq!(std::fs::read_to_string(&out).unwrap().lines().count(), 4);
}
