//! `beaconloc supervise` end to end, on the simulated twin rooms (thesis
//! 5.6): the BLE fixes are `beaconloc locate --method pf --walls` on the
//! simulated folder; the laser localizer's poses are what AMCL does in twin
//! rooms, which look the same to a laser: the truth until the kidnapping,
//! then the same spot in the other room (the truth minus the jump).

mod common;

use std::path::{Path, PathBuf};

use beaconloc::PoseEstimate;
use common::{bin, ok, run};

struct Setup {
    _dir: tempfile::TempDir,
    scenario: PathBuf,
    ble: PathBuf,
    kidnapped: PathBuf,
    agreeing: PathBuf,
    t_kidnap: f64,
}

/// AMCL-like poses at 5 Hz from truth.csv (the simulator writes 10 Hz),
/// sigma 5 cm; from `t_kidnap` on, shifted by `-jump` when `kidnapped`.
fn amcl_poses(scenario: &Path, t_kidnap: f64, jump: (f64, f64), kidnapped: bool) -> Vec<PoseEstimate> {
    let (s, _) = beaconloc_io::read_scenario(scenario).unwrap();
    s.truth
        .iter()
        .step_by(2)
        .map(|t| {
            let off = if kidnapped && t.t_s >= t_kidnap { jump } else { (0.0, 0.0) };
            PoseEstimate {
                t_s: t.t_s,
                x_m: t.x_m - off.0,
                y_m: t.y_m - off.1,
                theta_rad: t.theta_rad,
                method: "amcl".into(),
                covariance: Some(beaconloc::Cov2 { xx: 0.0025, yy: 0.0025, xy: 0.0 }),
            }
        })
        .collect()
}

fn setup() -> Setup {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("twin");
    ok(bin().args(["simulate", "--preset", "twin-rooms", "--seed", "1", "--out"]).arg(&scenario));
    let ble = dir.path().join("ble.csv");
    ok(bin().arg("locate").arg(&scenario).args(["--method", "pf", "--walls", "--out"]).arg(&ble));
    let meta = beaconloc_io::read_sim_meta(&scenario).unwrap().expect("scenario.yaml with the simulation's metadata");
    assert_eq!(meta.kidnaps.len(), 1);
    let k = &meta.kidnaps[0];
    let jump = (k.to[0] - k.from[0], k.to[1] - k.from[1]);
    let kidnapped = dir.path().join("amcl_kidnapped.csv");
    beaconloc_io::write_poses(&kidnapped, &amcl_poses(&scenario, k.t, jump, true)).unwrap();
    let agreeing = dir.path().join("amcl_agreeing.csv");
    beaconloc_io::write_poses(&agreeing, &amcl_poses(&scenario, k.t, jump, false)).unwrap();
    Setup { _dir: dir, scenario, ble, kidnapped, agreeing, t_kidnap: k.t }
}

fn count(stdout: &str, what: &str) -> usize {
    let i = stdout.find(what).unwrap_or_else(|| panic!("no `{what}` in {stdout}"));
    let head = &stdout[..i];
    let start = head.trim_end().rfind(|c: char| !c.is_ascii_digit()).map_or(0, |p| p + 1);
    head.trim_end()[start..].parse().unwrap()
}

#[test]
fn supervise_twin_rooms_one_correct_reinit_after_the_kidnapping_and_none_when_agreeing() {
    let s = setup();
    let out = s.ble.with_file_name("initialpose.csv");
    // A cooldown past the end: the recorded laser poses never take the
    // re-initialization, so only the first one is meaningful.
    let stdout = ok(bin()
        .arg("supervise")
        .arg("--amcl")
        .arg(&s.kidnapped)
        .arg("--ble")
        .arg(&s.ble)
        .args(["--cooldown", "1000", "--truth"])
        .arg(&s.scenario)
        .arg("--out")
        .arg(&out));
    eprintln!("{stdout}");
    assert_eq!(count(&stdout, " re-initializations\n"), 1, "{stdout}");
    assert!(stdout.contains("1 of 1 re-initializations correct"), "{stdout}");
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,x,y,theta,var_x,var_y,cov_xy,var_theta,distance,disagreed_s,heading_from"));
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert!(lines.next().is_none());
    let v: Vec<f64> = row[..10].iter().map(|f| f.parse().unwrap()).collect();
    let (t, x, y) = (v[0], v[1], v[2]);
    // The hold (3 s) after the BLE filter itself has moved to room 2.
    assert!(t >= s.t_kidnap + 3.0 && t <= s.t_kidnap + 15.0, "re-init at {t}, kidnapped at {}", s.t_kidnap);
    assert!((8.0..=14.0).contains(&x) && (0.0..=5.0).contains(&y), "({x}, {y}) is not in room 2");
    let (truth, _) = beaconloc_io::read_scenario(&s.scenario).unwrap();
    let err = beaconloc::pipeline::metrics::truth_at(&truth.truth, t).unwrap().distance(&beaconloc::Point2::new(x, y));
    assert!(err < 2.5, "BLE fix {err} m from the truth");
    // Covariance: the BLE fix's plus the 1 m floor; yaw: AMCL's heading, variance pi^2/3.
    assert!(v[4] >= 1.0 && v[5] >= 1.0 && v[4] * v[5] > v[6] * v[6]);
    assert!((v[7] - std::f64::consts::PI.powi(2) / 3.0).abs() < 1e-12);
    assert!(v[8] > 3.0 && v[9] >= 3.0, "distance {} after {} s", v[8], v[9]);
    assert_eq!(row[10], "amcl");

    let stdout = ok(bin().arg("supervise").arg("--amcl").arg(&s.agreeing).arg("--ble").arg(&s.ble).arg("--truth").arg(&s.scenario));
    assert_eq!(count(&stdout, " re-initializations\n"), 0, "{stdout}");
    assert!(count(&stdout, " comparisons") > 200, "{stdout}");
}

#[test]
fn supervise_malformed_row_names_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let amcl = dir.path().join("amcl.csv");
    std::fs::write(&amcl, "t,x,y,theta,method,var_x,var_y,cov_xy\n0,1,1,0,amcl,0.01,0.01,0\n1,1,1,0,amcl,0.01,0.01,0\n").unwrap();
    let ble = dir.path().join("ble.csv");
    std::fs::write(&ble, "t,x,y,theta,method,var_x,var_y,cov_xy\n0,1,1,0,pf_ab,0.2,0.2,0\n1,1,one,0,pf_ab,0.2,0.2,0\n").unwrap();
    let out = run(bin().arg("supervise").arg("--amcl").arg(&amcl).arg("--ble").arg(&ble));
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("ble.csv line 3, column `y`: `one`"), "{err}");

    // A negative variance is refused by the reader, with its column.
    std::fs::write(&ble, "t,x,y,theta,method,var_x,var_y,cov_xy\n0,1,1,0,pf_ab,-0.2,0.2,0\n").unwrap();
    let out = run(bin().arg("supervise").arg("--amcl").arg(&amcl).arg("--ble").arg(&ble));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.code() == Some(1) && err.contains("ble.csv line 2, column `var_x`"), "{err}");

    // Several methods in one file: a usage error listing them, until one is chosen.
    std::fs::write(&ble, "t,x,y,theta,method,var_x,var_y,cov_xy\n0,1,1,0,pf_ab,0.2,0.2,0\n0,1,1,,knn3_ab,,,\n1,1,1,0,pf_ab,0.2,0.2,0\n").unwrap();
    let out = run(bin().arg("supervise").arg("--amcl").arg(&amcl).arg("--ble").arg(&ble));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.code() == Some(2) && err.contains("pf_ab, knn3_ab") && err.contains("--ble-method"), "{err}");
    let out = run(bin().arg("supervise").arg("--amcl").arg(&amcl).arg("--ble").arg(&ble).args(["--ble-method", "knn3_ab"]));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.code() == Some(2) && err.contains("no covariance"), "{err}");
    let stdout = ok(bin().arg("supervise").arg("--amcl").arg(&amcl).arg("--ble").arg(&ble).args(["--ble-method", "pf_ab"]));
    assert_eq!(count(&stdout, " comparisons"), 2, "{stdout}");

    // Bad settings are usage errors naming the parameter.
    let out = run(bin().arg("supervise").arg("--amcl").arg(&amcl).arg("--ble").arg(&ble).arg("--gate=-1"));
    assert!(out.status.code() == Some(2) && String::from_utf8_lossy(&out.stderr).contains("gate"));
}

#[test]
fn supervise_rows_going_back_in_time_are_counted_skips() {
    let dir = tempfile::tempdir().unwrap();
    let amcl = dir.path().join("amcl.csv");
    std::fs::write(&amcl, "t,x,y,theta,method,var_x,var_y,cov_xy\n0,9,1,0,amcl,0.01,0.01,0\n2,9,1,0,amcl,0.01,0.01,0\n1,9,1,0,amcl,0.01,0.01,0\n4,9,1,0,amcl,0.01,0.01,0\n").unwrap();
    let ble = dir.path().join("ble.csv");
    std::fs::write(&ble, "t,x,y,theta,method,var_x,var_y,cov_xy\n0,1,1,0,pf_ab,0.2,0.2,0\n2,1,1,0,pf_ab,0.2,0.2,0\n1.5,1,1,0,pf_ab,0.2,0.2,0\n4,1,1,0,pf_ab,0.2,0.2,0\n").unwrap();
    let stdout = ok(bin().arg("supervise").arg("--amcl").arg(&amcl).arg("--ble").arg(&ble));
    assert!(stdout.contains("2 time backwards"), "{stdout}");
    // 8 m apart: fires at t = 4, 4 s after the first disagreeing comparison.
    assert_eq!(count(&stdout, " re-initializations\n"), 1, "{stdout}");
    assert!(stdout.contains("re-init at t = 4.000 s") && stdout.contains("disagreed 4.00 s"), "{stdout}");
}
