//! End-to-end tests of `beaconloc mcl` on the simulated `kidnap-twins`
//! building (seed 1: the robot is carried from room 1 to the same spot in
//! its twin room 2, 7 m away, at t = 90 s; data end at t ~ 179 s).

mod common;

use std::path::{Path, PathBuf};

use common::{bin, ok, run};

const KIDNAP_T_S: f64 = 90.0;

fn simulate(dir: &Path) -> PathBuf {
    let out = dir.join("k");
    ok(bin().args(["simulate", "--preset", "kidnap-twins", "--seed", "1", "--out"]).arg(&out));
    assert!(out.join("scans.csv").is_file() && out.join("map.yaml").is_file(), "simulate wrote no scans.csv / map.yaml");
    out
}

/// Rows of a CSV file as header-keyed string maps (the files here have no
/// quoted fields).
fn rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    lines
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            assert_eq!(v.len(), header.len(), "{}: `{l}`", path.display());
            header.iter().zip(v).map(|(h, x)| (h.to_string(), x.to_string())).collect()
        })
        .collect()
}

fn num(row: &std::collections::HashMap<String, String>, k: &str) -> f64 {
    row[k].parse().unwrap_or_else(|e| panic!("column {k} `{}`: {e}", row[k]))
}

/// `(t, position error)` of every pose in `poses` against the truth row
/// nearest in time (truth is at 10 Hz, poses at scan times on that grid).
fn errors(scenario: &Path, poses: &Path, method: &str) -> Vec<(f64, f64)> {
    let truth: Vec<(f64, f64, f64)> =
        rows(&scenario.join("truth.csv")).iter().map(|r| (num(r, "t"), num(r, "x"), num(r, "y"))).collect();
    rows(poses)
        .iter()
        .map(|p| {
            assert_eq!(p["method"], method);
            for k in ["theta", "var_x", "var_y", "cov_xy"] {
                assert!(num(p, k).is_finite(), "{k} missing");
            }
            let t = num(p, "t");
            let nearest = truth.iter().min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs())).unwrap();
            assert!((nearest.0 - t).abs() < 0.06, "no truth row near t = {t}");
            (t, (num(p, "x") - nearest.1).hypot(num(p, "y") - nearest.2))
        })
        .collect()
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    assert!(n > 0, "no values");
    s / n as f64
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).to_string()
}

#[test]
fn laser_only_tracks_until_the_kidnapping_and_then_stays_in_the_wrong_room() {
    let tmp = tempfile::tempdir().unwrap();
    let s = simulate(tmp.path());
    let poses = tmp.path().join("p.csv");
    let events = tmp.path().join("events.csv");
    let out = run(bin().arg("mcl").arg(&s).arg("--out").arg(&poses).arg("--events").arg(&events));
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("start: around the first truth.csv row"), "{err}");
    assert!(err.contains("updates") && err.contains("gated") && err.contains("re-initializations"), "{err}");

    let e = errors(&s, &poses, "amcl");
    let before = mean(e.iter().filter(|x| x.0 < KIDNAP_T_S).map(|x| x.1));
    assert!(before < 0.15, "mean error before the kidnapping {before} m");
    let t_end = e.last().unwrap().0;
    let last = mean(e.iter().filter(|x| x.0 > t_end - 30.0).map(|x| x.1));
    assert!((6.0..8.0).contains(&last), "laser-only without recovery should stay in room 1 (~7 m off): {last} m");

    // `evaluate` reads the file and scores the same method.
    let table = ok(bin().arg("evaluate").arg(&s).arg(&poses));
    assert!(table.lines().any(|l| l.starts_with("amcl ")), "{table}");

    let ev = rows(&events);
    assert_eq!(ev.len(), e.len(), "one events row per update");
    assert!(ev.iter().all(|r| r["mahalanobis"].is_empty() && r["reinit"] == "0" && num(r, "n_particles") >= 500.0));

    // The supervisor takes these poses as amcl_pose.
    let ble = tmp.path().join("pf.csv");
    ok(bin().arg("locate").arg(&s).args(["--method", "pf", "--out"]).arg(&ble));
    let sup = run(bin().arg("supervise").arg("--amcl").arg(&poses).arg("--ble").arg(&ble));
    assert!(sup.status.success(), "{}", stderr(&sup));
}

#[test]
fn fused_with_ble_recovers_from_the_kidnapping() {
    let tmp = tempfile::tempdir().unwrap();
    let s = simulate(tmp.path());
    let poses = tmp.path().join("p.csv");
    let events = tmp.path().join("events.csv");
    let out = run(bin().arg("mcl").arg(&s).args(["--ble", "--walls", "--out"]).arg(&poses).arg("--events").arg(&events));
    assert!(out.status.success(), "{}", stderr(&out));

    let e = errors(&s, &poses, "amcl-ble");
    let before = mean(e.iter().filter(|x| x.0 < KIDNAP_T_S).map(|x| x.1));
    assert!(before < 0.15, "mean error before the kidnapping {before} m");
    let t_end = e.last().unwrap().0;
    let worst_last = e.iter().filter(|x| x.0 > t_end - 30.0).map(|x| x.1).fold(0.0, f64::max);
    assert!(worst_last < 0.5, "largest error over the last 30 s {worst_last} m");

    let ev = rows(&events);
    assert_eq!(ev.len(), e.len());
    assert!(ev.iter().any(|r| !r["mahalanobis"].is_empty()), "no BLE comparison in events.csv");
    let recoveries = ev.iter().filter(|r| num(r, "t") > KIDNAP_T_S && (r["reinit"] == "1" || num(r, "injected") > 0.0)).count();
    assert!(recoveries > 0, "no re-initialization or injection after the kidnapping");
}

#[test]
fn beam_model_tracks_and_global_start_without_truth() {
    let tmp = tempfile::tempdir().unwrap();
    let s = simulate(tmp.path());
    let poses = tmp.path().join("beam.csv");
    ok(bin().arg("mcl").arg(&s).args(["--laser-model", "beam", "--out"]).arg(&poses));
    let e = errors(&s, &poses, "amcl");
    let before = mean(e.iter().filter(|x| x.0 < KIDNAP_T_S).map(|x| x.1));
    assert!(before < 0.2, "beam model: mean error before the kidnapping {before} m");

    // Same seed, same output.
    let again = tmp.path().join("beam2.csv");
    ok(bin().arg("mcl").arg(&s).args(["--laser-model", "beam", "--out"]).arg(&again));
    assert_eq!(std::fs::read(&poses).unwrap(), std::fs::read(&again).unwrap());

    // Without truth.csv the start is global.
    let truth = std::fs::read(s.join("truth.csv")).unwrap();
    std::fs::remove_file(s.join("truth.csv")).unwrap();
    let out = run(bin().arg("mcl").arg(&s).arg("--out").arg(tmp.path().join("g.csv")));
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("global localization (no truth.csv"), "{}", stderr(&out));
    std::fs::write(s.join("truth.csv"), truth).unwrap();

    // --initial-pose is used.
    let out = run(bin().arg("mcl").arg(&s).args(["--initial-pose", "3,3.5,0,0.2,0.1", "--out"]).arg(tmp.path().join("i.csv")));
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("around --initial-pose (3, 3.5, 0)"), "{}", stderr(&out));
}

#[test]
fn bad_input_is_an_error_naming_what_is_wrong() {
    let tmp = tempfile::tempdir().unwrap();
    let s = simulate(tmp.path());
    let p = tmp.path().join("p.csv");
    let mcl = |dir: &Path, extra: &[&str]| run(bin().arg("mcl").arg(dir).arg("--force").arg("--out").arg(&p).args(extra));

    // Malformed flags: usage errors, exit 2, before any file is read.
    for (flags, says) in [
        (&["--initial-pose", "1,2"][..], "--initial-pose `1,2`"),
        (&["--initial-pose", "1,x,0"][..], "--initial-pose `1,x,0`"),
        (&["--initial-pose", "1,2,NaN"][..], "not finite"),
        (&["--laser-model", "sonar"][..], "[possible values: likelihood-field, beam]"),
        (&["--odom-alpha", "0.2,0.2"][..], "--odom-alpha"),
        (&["--min-particles", "3000"][..], "min_particles"),
    ] {
        let out = mcl(&s, flags);
        assert_eq!(out.status.code(), Some(2), "{flags:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(says), "{flags:?}: {}", stderr(&out));
    }

    // A mangled scans.csv row: the file, line and column are named.
    let bad = tmp.path().join("bad");
    std::fs::create_dir(&bad).unwrap();
    for f in std::fs::read_dir(&s).unwrap() {
        let f = f.unwrap();
        std::fs::copy(f.path(), bad.join(f.file_name())).unwrap();
    }
    let text = std::fs::read_to_string(bad.join("scans.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut fields: Vec<String> = lines[2].split(',').map(str::to_string).collect();
    fields[1] = "abc".into();
    lines[2] = fields.join(",");
    std::fs::write(bad.join("scans.csv"), lines.join("\n") + "\n").unwrap();
    let out = mcl(&bad, &[]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("scans.csv line 3") && err.contains("angle_min") && err.contains("abc"), "{err}");

    // No scans.csv.
    std::fs::remove_file(bad.join("scans.csv")).unwrap();
    let out = mcl(&bad, &[]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("scans.csv: not found"), "{}", stderr(&out));
    std::fs::copy(s.join("scans.csv"), bad.join("scans.csv")).unwrap();

    // No map.
    std::fs::remove_file(bad.join("map.yaml")).unwrap();
    let out = mcl(&bad, &[]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("map.yaml: no map") && stderr(&out).contains("--map"), "{}", stderr(&out));
    // ... unless one is given.
    let out = mcl(&bad, &["--map", s.join("map.yaml").to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let out = mcl(&bad, &["--map", "/nonexistent/map.yaml"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("/nonexistent/map.yaml"), "{}", stderr(&out));
}

#[test]
fn calibrate_odometry_finds_the_wheel_errors_the_simulator_put_in() {
    // kidnap-twins with a wheel radius 3 % and a track 15 % too large: the
    // fused filter's calibrator finds both, with the right signs and sizes
    // (`experiment radiomap` measures the accuracy over 100 m; this drive
    // has only about 20 m of confident poses, so the bounds are wide but
    // exclude no calibration at all, 0 %, and an inverted one), and the
    // filter tracks as well as without the bias.
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("biased.yaml");
    std::fs::write(&cfg, "preset: kidnap-twins\nodometry:\n  wheel_radius_error: 0.03\n  track_width_error: 0.15\n").unwrap();
    let s = tmp.path().join("b");
    ok(bin().args(["simulate", "--seed", "1", "--config"]).arg(&cfg).arg("--out").arg(&s));
    let poses = tmp.path().join("p.csv");
    let out = run(bin().arg("mcl").arg(&s).args(["--ble", "--calibrate-odometry", "--out"]).arg(&poses));
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    let line = err.lines().find(|l| l.starts_with("odometry calibration after")).unwrap_or_else(|| panic!("no calibration line:\n{err}"));
    let pct = |key: &str| -> f64 {
        let rest = &line[line.find(key).unwrap_or_else(|| panic!("{key} in `{line}`")) + key.len()..];
        rest.trim_start().split(' ').next().unwrap().parse().unwrap_or_else(|e| panic!("{key} in `{line}`: {e}"))
    };
    let (radius, track) = (pct("wheel radius"), pct("track"));
    assert!(radius > 0.5 && radius < 8.0 && track > 7.0 && track < 30.0, "{line}");
    let e = errors(&s, &poses, "amcl-ble");
    let before = mean(e.iter().filter(|x| x.0 < KIDNAP_T_S).map(|x| x.1));
    assert!(before < 0.15, "mean error before the kidnapping {before} m");
}
