//! Cross-checks against the independent numpy/scipy peers in
//! ../shared/peers, run on the same scenario in the same test.
//!
//! Needs the peers' Python (BEACONLOC_PEERS_PYTHON, set by .ci/run to a
//! venv with ../shared/peers/requirements.txt). Without it the tests print
//! why and pass, so `cargo test` works on a machine without the venv; CI
//! always sets it.

use std::path::{Path, PathBuf};
use std::process::Command;

fn python() -> Option<PathBuf> {
    match std::env::var_os("BEACONLOC_PEERS_PYTHON") {
        Some(p) => Some(PathBuf::from(p)),
        None => {
            eprintln!("BEACONLOC_PEERS_PYTHON is not set: peer cross-checks not run (.ci/run sets it)");
            None
        }
    }
}

fn peers() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/peers")
}

fn ok(cmd: &mut Command) -> String {
    let out = cmd.output().expect("spawn");
    assert!(out.status.success(), "{:?} failed:\n{}\n{}", cmd, String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// Our evaluator and the peer's evaluate.py give the same numbers for the
/// same poses file (the peer's poses, so neither side chose the input).
#[test]
fn evaluators_agree_on_peer_poses() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let poses = dir.path().join("peer_poses.csv");
    let scen = peers().join("example-scenario");
    ok(Command::new(&py).arg(peers().join("peer_locate.py")).arg(&scen).args(["--methods", "trilat_gn,knn3", "--filters", "ma", "--out"]).arg(&poses));
    let theirs: serde_json::Value =
        serde_json::from_str(&ok(Command::new(&py).arg(peers().join("evaluate.py")).arg(&scen).arg("--poses").arg(&poses).arg("--json"))).unwrap();
    let ours: serde_json::Value = serde_json::from_str(&ok(Command::new(env!("CARGO_BIN_EXE_beaconloc"))
        .arg("evaluate")
        .arg(&scen)
        .arg(&poses)
        .arg("--json")))
    .unwrap();
    let same = |theirs: &serde_json::Value, ours: &serde_json::Value| {
        for m in ["trilat_gn_ma5", "knn3_ma5"] {
            for k in ["count", "mean", "median", "p90", "rmse", "max"] {
                let a = theirs["methods"][m][k].as_f64().unwrap();
                let b = ours["methods"][m][k].as_f64().unwrap();
                assert!((a - b).abs() <= 1e-9 * a.abs().max(1.0), "{m} {k}: peer {a}, ours {b}");
            }
        }
    };
    same(&theirs, &ours);
    // Parked intervals only (scenario.yaml's static_intervals) and a start-up cut.
    let theirs: serde_json::Value = serde_json::from_str(&ok(Command::new(&py)
        .arg(peers().join("evaluate.py"))
        .arg(&scen)
        .arg("--poses")
        .arg(&poses)
        .args(["--json", "--static-only", "--t-min", "30"])))
    .unwrap();
    let ours: serde_json::Value = serde_json::from_str(&ok(Command::new(env!("CARGO_BIN_EXE_beaconloc"))
        .arg("evaluate")
        .arg(&scen)
        .arg(&poses)
        .args(["--json", "--static-only", "--t-min", "30"])))
    .unwrap();
    assert!(ours["methods"]["knn3_ma5"]["count"].as_u64().unwrap() < 350);
    same(&theirs, &ours);
}

/// On identical inputs our Gauss-Newton trilateration and the peer's agree
/// and our particle filter is at least as accurate as the peer's.
#[test]
fn never_worse_than_the_peer_method() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let scen = peers().join("example-scenario");
    let theirs = dir.path().join("peer.csv");
    let ours = dir.path().join("ours.csv");
    ok(Command::new(&py).arg(peers().join("peer_locate.py")).arg(&scen).args(["--methods", "trilat_gn,pf,knn3", "--filters", "ma", "--out"]).arg(&theirs));
    ok(Command::new(env!("CARGO_BIN_EXE_beaconloc")).arg("locate").arg(&scen).args(["--method", "trilat-gn,pf,knn3", "--filter", "ma5", "--out"]).arg(&ours));
    let ev = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&ok(Command::new(env!("CARGO_BIN_EXE_beaconloc")).arg("evaluate").arg(&scen).arg(p).arg("--json"))).unwrap()
    };
    let (t, o) = (ev(&theirs), ev(&ours));
    let m = |v: &serde_json::Value, k: &str| v["methods"][k]["mean"].as_f64().unwrap();
    eprintln!("peer trilat_gn_ma5 {:.3}, ours {:.3}", m(&t, "trilat_gn_ma5"), m(&o, "trilat-gn_ma5"));
    eprintln!("peer knn3_ma5 {:.3}, ours {:.3}", m(&t, "knn3_ma5"), m(&o, "knn3_ma5"));
    eprintln!("peer pf_ma5 {:.3}, ours {:.3}", m(&t, "pf_ma5"), m(&o, "pf_ma5"));
    assert!(m(&o, "pf_ma5") <= m(&t, "pf_ma5"));
    assert!(m(&o, "trilat-gn_ma5") <= m(&t, "trilat_gn_ma5") + 0.02);
    assert!(m(&o, "knn3_ma5") <= m(&t, "knn3_ma5") + 0.02);
}
