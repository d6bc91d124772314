//! `localizer: fused` (needs the `ros` feature): the laser + BLE localizer
//! of thesis section 5.6 inside the node, on the simulated `kidnap-twins`
//! building (seed 1: carried from room 1 to the same spot in its twin room
//! 2 at t = 90 s).
//! - Replayed through the node, `amcl_pose` is `beaconloc mcl --ble
//!   --walls` on the same data (read back from the node's recording).
//! - Live over DDS: Cyclone DDS (PyPI) stands in for the robot and nav2's
//!   map_server (the map latched before the node starts; /scan, /odom, tf,
//!   /clock), the BlueZ mock for the radio; `amcl_pose` and map -> odom
//!   track the truth and recover after the kidnapping.
//! - Bad fused parameters are usage errors naming them.
#![cfg(feature = "ros")]

mod common;
use common::{bin, ok_stderr as ok, run};

use std::path::{Path, PathBuf};
use std::process::Command;

const KIDNAP_T_S: f64 = 90.0;

fn python() -> Option<PathBuf> {
    common::ros_python()
}

fn simulate(dir: &Path) -> PathBuf {
    let out = dir.join("k");
    ok(bin().args(["simulate", "--preset", "kidnap-twins", "--seed", "1", "--out"]).arg(&out));
    out
}

/// The node's parameters: fused, as `mcl --ble --walls` runs (1000 BLE
/// particles, seed 1, the walls of `walls`, started at the first truth row).
fn params(dir: &Path, scenario: &Path, walls: &Path, extra: &str) -> PathBuf {
    let t = &beaconloc_io::read_scenario(scenario).unwrap().0.truth[0];
    let p = dir.join("fused.yaml");
    std::fs::write(
        &p,
        format!(
            "beacon_localization:\n  ros__parameters:\n    localizer: fused\n    particles: 1000\n    seed: 1\n    walls_file: {}\n    set_initial_pose: true\n    initial_pose: {{x: {}, y: {}, yaw: {}}}\n{extra}",
            walls.display(),
            t.x_m,
            t.y_m,
            t.theta_rad.unwrap()
        ),
    )
    .unwrap();
    p
}

fn poses(path: &Path) -> Vec<beaconloc::PoseEstimate> {
    beaconloc_io::read_poses(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn replayed_through_the_node_amcl_pose_is_mcl_on_the_same_data() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let k = simulate(d);
    let p = params(d, &k, &k, "");
    let bag = d.join("node.mcap");
    let err = ok(bin().arg("ros").arg("--replay").arg(&k).args(["--speed", "0", "--no-dds", "--params"]).arg(&p).arg("--record").arg(&bag));
    assert!(err.contains("fused laser + BLE localizer") && err.contains("path loss through the walls"), "{err}");
    assert!(err.contains("896 scans (0 before a map, 0 without a mount on /tf_static, 0 bad), 160 updates"), "{err}");
    // amcl_pose out of the recording.
    let rec = d.join("rec");
    ok(bin().arg("convert").arg(&bag).arg(&rec).arg("--beacons").arg(&k));
    let node = poses(&rec.join("amcl_poses.csv"));
    // `mcl` on the same data as messages carry it: scans in float32 and
    // stamps in nanoseconds (the scenario through a bag and back).
    let k2 = d.join("k2");
    ok(bin().arg("convert").arg(&k).arg(d.join("k.mcap")));
    ok(bin().arg("convert").arg(d.join("k.mcap")).arg(&k2).arg("--beacons").arg(&k));
    for f in ["map.yaml", "map.pgm", "scenario.yaml"] {
        std::fs::copy(k.join(f), k2.join(f)).unwrap();
    }
    let offline = d.join("mcl.csv");
    ok(bin().arg("mcl").arg(&k2).args(["--ble", "--walls", "--seed", "1", "--out"]).arg(&offline));
    let offline = poses(&offline);
    assert_eq!(node.len(), offline.len());
    let worst = node.iter().zip(&offline).map(|(a, b)| (a.t_s - b.t_s).abs().max((a.x_m - b.x_m).abs()).max((a.y_m - b.y_m).abs())).fold(0.0, f64::max);
    // Equal but for the last bits of the odometry and RSSI times (f64 seconds against ROS nanoseconds).
    assert!(worst < 1e-9, "largest difference {worst}");
}

#[test]
fn bad_fused_parameters_are_usage_errors_naming_them() {
    let dir = tempfile::tempdir().unwrap();
    let beacons = dir.path().join("b.csv");
    std::fs::write(&beacons, "id,x,y\nA,0,0\nB,5,0\nC,0,5\n").unwrap();
    for (yaml, says) in [
        ("localizer: amcl", "localizer"),
        ("odom_source: wheels", "odom_source"),
        ("localizer: fused\n    supervise: true", "supervise"),
        ("localizer: fused\n    laser_model_type: likelihood_field_prob", "laser_model_type"),
        ("localizer: fused\n    min_particles: 3000", "min_particles"),
        ("localizer: fused\n    laser_max_range: 0.0", "laser_max_range"),
        ("localizer: fused\n    set_initial_pose: true\n    initial_pose: {x: .nan}", "initial_pose"),
        ("localizer: fused\n    ble_gate: -1.0", "ble_gate"),
        ("localizer: fused\n    transform_tolerance: -1.0", "transform_tolerance"),
    ] {
        let p = dir.path().join("p.yaml");
        std::fs::write(&p, format!("beacon_localization:\n  ros__parameters:\n    {yaml}\n")).unwrap();
        let out = run(bin().arg("ros").arg("--params").arg(&p).arg("--beacons").arg(&beacons).args(["--no-dds", "--duration", "0"]));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{yaml}: {err}");
        assert!(err.contains(says), "{yaml}: {err}");
    }
}

/// The beacons under locationTAG addresses (what the mock advertises).
fn mac(i: usize) -> String {
    format!("C4:7C:8D:6A:13:{:02X}", i + 1)
}

/// `k` with every beacon id replaced by its [`mac`] (beacons, RSSI,
/// calibration, survey); the rest copied.
fn with_mac_ids(k: &Path, out: &Path) -> Vec<String> {
    std::fs::create_dir_all(out).unwrap();
    let ids: Vec<String> = beaconloc_io::read_beacons(&k.join("beacons.csv")).unwrap().into_iter().map(|b| b.id.0).collect();
    for f in std::fs::read_dir(k).unwrap() {
        let f = f.unwrap();
        let name = f.file_name().to_string_lossy().to_string();
        if ["beacons.csv", "rssi.csv", "calibration.csv", "fingerprints.csv"].contains(&name.as_str()) {
            let text = std::fs::read_to_string(f.path()).unwrap();
            let lines: Vec<String> = text
                .lines()
                .map(|l| l.split(',').map(|c| ids.iter().position(|id| id == c).map_or(c.to_string(), mac)).collect::<Vec<_>>().join(","))
                .collect();
            std::fs::write(out.join(&name), lines.join("\n") + "\n").unwrap();
        } else {
            std::fs::copy(f.path(), out.join(&name)).unwrap();
        }
    }
    ids
}

/// The truth position nearest in time to `t`.
fn truth_at(truth: &[beaconloc::TruthSample], t: f64) -> (f64, f64) {
    let i = truth.partition_point(|r| r.t_s < t);
    let near = [i.saturating_sub(1), i.min(truth.len() - 1)].into_iter().min_by(|a, b| (truth[*a].t_s - t).abs().total_cmp(&(truth[*b].t_s - t).abs())).unwrap();
    (truth[near].x_m, truth[near].y_m)
}

/// Seconds from the kidnapping until the error fell below 0.5 m and stayed
/// there to the end, at least 10 s (the kidnapped experiment's rule).
fn time_to_recover(errors: &[(f64, f64)]) -> Option<f64> {
    let r = beaconloc_experiments::recovery::recovery(errors, KIDNAP_T_S, 0.5, 10.0);
    r.time_to_recover_s
}

fn errors(truth: &[beaconloc::TruthSample], poses: impl Iterator<Item = (f64, f64, f64)>) -> Vec<(f64, f64)> {
    poses
        .map(|(t, x, y)| {
            let (tx, ty) = truth_at(truth, t);
            (t, (x - tx).hypot(y - ty))
        })
        .collect()
}

fn mean_before_kidnap(e: &[(f64, f64)]) -> f64 {
    let v: Vec<f64> = e.iter().filter(|x| x.0 < KIDNAP_T_S).map(|x| x.1).collect();
    assert!(!v.is_empty());
    v.iter().sum::<f64>() / v.len() as f64
}

/// Offline: `mcl --ble --walls` on the recording with filter seeds 1..=9,
/// the median time to recover.
fn offline_median_recovery(k: &Path, dir: &Path) -> f64 {
    let truth = beaconloc_io::read_scenario(k).unwrap().0.truth;
    let mut times: Vec<f64> = (1..=9)
        .map(|seed| {
            let out = dir.join(format!("mcl-{seed}.csv"));
            ok(bin().arg("mcl").arg(k).args(["--ble", "--walls", "--seed", &seed.to_string(), "--out"]).arg(&out));
            let e = errors(&truth, poses(&out).into_iter().map(|p| (p.t_s, p.x_m, p.y_m)));
            time_to_recover(&e).unwrap_or(f64::INFINITY)
        })
        .collect();
    times.sort_by(f64::total_cmp);
    eprintln!("offline recovery times over seeds 1-9: {times:?}");
    times[4]
}

/// Seconds of recorded time per wall-clock second in the live test.
const SPEED: f64 = 4.0;

#[test]
fn live_over_dds_the_fused_node_tracks_and_recovers_from_the_kidnapping() {
    let Some(py) = python() else { return };
    let Some(mock_py) = beaconloc_ble::mock::tools_or_skip("live_over_dds_the_fused_node") else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let k = simulate(d);
    let median = offline_median_recovery(&k, d);
    let m = d.join("m");
    let ids = with_mac_ids(&k, &m);
    // Odometry from /tf, as nav2_amcl reads it (the peer publishes /odom too; it is not subscribed).
    let p = params(d, &k, &m, "    use_sim_time: true\n    group_id: 7\n    tick_latency_s: 0.8\n    odom_source: tf\n");
    let s = beaconloc_io::read_scenario(&m).unwrap().0;
    assert!(s.rssi.iter().all(|r| r.rssi_dbm.fract() == 0.0), "BlueZ reports whole dBm; the simulator must too");

    let mock = beaconloc_ble::mock::MockBluez::start(&mock_py).unwrap();
    mock.add_adapter("hci0").unwrap();
    let frame = |i: usize| beaconloc_adv::Frame::LocationTag(beaconloc_adv::LocationTag::new(7, [0xC4, 0x7C, 0x8D, 0x6A, 0x13, i as u8 + 1]));
    let paths: Vec<String> = (0..ids.len()).map(|i| mock.add_beacon("hci0", &mac(i), 0, &frame(i)).unwrap()).collect();
    let rows: Vec<(String, f64, i16)> = s.rssi.iter().map(|r| (paths[r.beacon].clone(), r.t_s, r.rssi_dbm as i16)).collect();
    let cyclone = d.join("cyclonedds.xml");
    std::fs::write(&cyclone, r#"<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces></General></Domain></CycloneDDS>"#).unwrap();
    let start = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs_f64() + 12.0;
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/dds_peer.py");
    let peer = Command::new("unshare")
        .args(["-n", "sh", "-c", r#"ip link set lo up multicast on && ip route add 224.0.0.0/4 dev lo && exec "$0" "$@""#])
        .arg(&py)
        .arg(&script)
        .arg("--fused")
        .arg(env!("CARGO_BIN_EXE_beaconloc"))
        .arg(&p)
        .arg(m.join("beacons.csv"))
        .arg(&m)
        .arg(format!("{start:.3}"))
        .arg(SPEED.to_string())
        .env("CYCLONEDDS_URI", format!("file://{}", cyclone.display()))
        .env("ROS_DOMAIN_ID", "0")
        .env("DBUS_SYSTEM_BUS_ADDRESS", mock.bus_address())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The advertisements on the peer's schedule (returns when all are out).
    mock.replay(&rows, SPEED, start).unwrap();
    let out = peer.wait_with_output().unwrap();
    assert!(out.status.success(), "peer failed: {}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let log = v["node_stderr"].as_str().unwrap();
    eprintln!("{log}");
    assert_eq!(v["node_exit"], 0, "{log}");
    check_live(&v, &s, &k, median, log);
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

/// The must-show figures of the live run (see the test).
fn check_live(v: &serde_json::Value, s: &beaconloc::Scenario, k: &Path, median: f64, log: &str) {
    // The latched map reached the late node; every scan (the recording's
    // 896 and the two after the service calls) came in with its mount and
    // updated; the parameter set and the four service calls were applied.
    assert!(log.contains("fused: 1 maps (0 unusable, 0 changes), 898 scans (0 before a map, 0 without a mount on /tf_static, 0 bad)"), "{log}");
    assert!(log.contains("5 service calls and parameter sets applied (0 parameter sets failed)"), "{log}");
    // The recording's updates (the service calls after it are checked apart).
    let t_last = f(&v["t_last"]);
    let amcl: Vec<(f64, f64, f64)> = v["amcl"].as_array().unwrap().iter().map(|a| (f(&a[0]), f(&a[1]), f(&a[2]))).filter(|a| a.0 <= t_last + 1e-6).collect();
    assert!(amcl.len() >= 120, "{} amcl_pose; {log}", amcl.len());
    let bad: Vec<&serde_json::Value> =
        v["amcl"].as_array().unwrap().iter().filter(|a| f(&a[0]) <= t_last + 1e-6 && !(a[4] == "map" && f(&a[5]) > 0.0 && f(&a[7]) > 0.0)).collect();
    assert!(bad.is_empty(), "amcl_pose without a frame or covariance: {bad:?}");
    let e_amcl = errors(&s.truth, amcl.iter().copied());
    // map -> odom (stamped at the scan plus transform_tolerance, set to
    // 0.5 s through the parameter services), composed with the odometry
    // the update used.
    let k_odom = beaconloc_io::read_scenario(k).unwrap().0.odom;
    let composed: Vec<(f64, f64, f64)> = v["tf"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t[0] == "map" && t[1] == "odom" && f(&t[2]) - 0.5 <= t_last + 1e-6)
        .map(|t| {
            let ts = f(&t[2]) - 0.5;
            let (x, y, yaw) = (f(&t[3]), f(&t[4]), f(&t[5]));
            let o = k_odom[k_odom.partition_point(|o| o.t_s <= ts + 1e-6) - 1].pose_in_odom;
            let (sn, c) = yaw.sin_cos();
            (ts, x + c * o.x - sn * o.y, y + sn * o.x + c * o.y)
        })
        .collect();
    assert_eq!(composed.len(), amcl.len(), "one map -> odom per amcl_pose");
    let e_tf = errors(&s.truth, composed.iter().copied());
    let (before_amcl, before_tf) = (mean_before_kidnap(&e_amcl), mean_before_kidnap(&e_tf));
    let (rec_amcl, rec_tf) = (time_to_recover(&e_amcl), time_to_recover(&e_tf));
    eprintln!(
        "live: {} amcl_pose; mean error before the kidnapping {before_amcl:.3} m (map -> odom with odom: {before_tf:.3} m); recovered after {rec_amcl:?} s ({rec_tf:?} s); offline median {median:.1} s",
        amcl.len()
    );
    assert!(before_amcl < 0.1 && before_tf < 0.1, "{before_amcl} / {before_tf}");
    // Recovered: laser alone stays in the wrong room to the end (mcl.rs's
    // laser-only test), so this fails when the BLE side does not reach the
    // filter. How fast is a random draw, as offline across seeds (one in
    // nine takes 33 s there); the figures against the offline median are
    // printed above and written in docs/ros2.md, not asserted.
    assert!(rec_amcl.is_some() && rec_tf.is_some(), "no recovery: {rec_amcl:?} / {rec_tf:?}");
    // The particle clouds (best effort: some may be lost): every particle, weights summing to 1.
    let clouds = v["clouds"].as_array().unwrap();
    assert!(!clouds.is_empty() && clouds.iter().all(|c| f(&c[1]) >= 500.0 && (f(&c[2]) - 1.0).abs() < 1e-6), "{clouds:?}");
    // PoseArray (reliable): one per update.
    let arrays = v["pose_arrays"].as_array().unwrap();
    assert!(arrays.len() >= amcl.len() && arrays.iter().all(|a| f(&a[1]) >= 500.0), "{} arrays", arrays.len());
    check_parameters(&v["parameters"]);
    check_services(v, t_last);
}

/// `ros2 param list/get/set` through rcl_interfaces from the peer.
fn check_parameters(p: &serde_json::Value) {
    let names: Vec<&str> = p["names"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
    for n in ["localizer", "max_particles", "transform_tolerance", "initial_pose.x", "use_sim_time"] {
        assert!(names.contains(&n), "{n} not listed: {names:?}");
    }
    assert_eq!(p["before"], serde_json::json!(["fused", 2000, 1.0]));
    let set = p["set"].as_array().unwrap();
    // A live parameter takes effect; one read only at start is refused
    // with the reason; a value of the wrong type is refused.
    assert_eq!(set[0][0], true, "{set:?}");
    assert_eq!(set[1][0], false, "{set:?}");
    assert!(set[1][1].as_str().unwrap().contains("restart"), "{set:?}");
    assert_eq!(set[2][0], false, "{set:?}");
    assert_eq!(p["after"], serde_json::json!([0.5, 2000]));
}

/// nav2_amcl's services from the peer, after the recording.
fn check_services(v: &serde_json::Value, t_last: f64) {
    let s = &v["services"];
    for k in ["set_initial_pose", "request_nomotion_update", "reinitialize_global_localization"] {
        assert_eq!(s[k], true, "{k}: {s}");
    }
    // set_initial_pose (3, 3), then a scan without motion: the update
    // (forced by request_nomotion_update) is there.
    let a = &s["after_initial_pose"];
    assert!(a.is_array(), "no amcl_pose after set_initial_pose: {s}");
    assert!((f(&a[1]) - 3.0).hypot(f(&a[2]) - 3.0) < 0.5, "{a}");
    // After reinitialize_global_localization (and a forced update) a pose
    // comes; where is up to one laser update of uniform particles, which
    // may collapse the cloud anywhere, so the spread right after the reset
    // is checked in the core (amcl_fused.rs, nav2_services_...).
    assert!(s["after_global"].is_array(), "no amcl_pose after reinitialize_global_localization: {s}");
    // The cloud: tight around the set pose.
    let arrays = v["pose_arrays"].as_array().unwrap();
    let tight = arrays.iter().find(|c| (f(&c[0]) - (t_last + 1.0)).abs() < 1e-6).map(|c| f(&c[2]));
    assert!(tight.is_some_and(|x| x < 0.5), "{tight:?}");
}
