//! The BLE commands end to end: the real `beaconloc` binary against a
//! mocked bluetoothd (python-dbusmock with the project's template) on a
//! private D-Bus. Each test has its own bus (children get
//! `DBUS_SYSTEM_BUS_ADDRESS`), so they can run in parallel.

mod common;
use common::{bin, ok};

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use beaconloc::pipeline::metrics;
use beaconloc_adv::{Frame, LocationTag};
use beaconloc_ble::mock::{tools_or_skip, MockBluez};


fn unix_now() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs_f64()
}

/// A running `beaconloc` whose stderr lines arrive on a channel; killed on drop.
struct Running {
    child: Child,
    lines: mpsc::Receiver<String>,
    stderr: Vec<String>,
    stdout: std::thread::JoinHandle<String>,
}

impl Running {
    fn spawn(cmd: &mut Command) -> Running {
        let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawn beaconloc");
        let err = child.stderr.take().unwrap();
        // Read stdout as it comes: a full pipe would block the child.
        let mut out = child.stdout.take().unwrap();
        let stdout = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = std::io::Read::read_to_string(&mut out, &mut s);
            s
        });
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for l in BufReader::new(err).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        Running { child, lines, stderr: Vec::new(), stdout }
    }

    /// Waits for a stderr line containing `text`.
    fn wait_for(&mut self, text: &str, timeout: Duration) {
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            if let Ok(l) = self.lines.recv_timeout(Duration::from_millis(50)) {
                let hit = l.contains(text);
                self.stderr.push(l);
                if hit {
                    return;
                }
            }
            if let Ok(Some(st)) = self.child.try_wait() {
                self.drain();
                panic!("beaconloc exited ({st}) before printing `{text}`; stderr:\n{}", self.stderr.join("\n"));
            }
        }
        panic!("no `{text}` on stderr in {timeout:?}; stderr:\n{}", self.stderr.join("\n"));
    }

    fn drain(&mut self) {
        while let Ok(l) = self.lines.recv_timeout(Duration::from_millis(200)) {
            self.stderr.push(l);
        }
    }

    /// Waits for the exit; returns (stdout, stderr).
    fn finish(mut self, timeout: Duration) -> (String, String) {
        let t0 = Instant::now();
        loop {
            match self.child.try_wait() {
                Ok(Some(st)) => {
                    self.drain();
                    let err = self.stderr.join("\n");
                    assert!(st.success(), "beaconloc failed ({st}); stderr:\n{err}");
                    let done = std::mem::replace(&mut self.stdout, std::thread::spawn(String::new));
                    return (done.join().unwrap(), err);
                }
                _ if t0.elapsed() > timeout => panic!("beaconloc still running after {timeout:?}; stderr:\n{}", self.stderr.join("\n")),
                _ => {
                    if let Ok(l) = self.lines.recv_timeout(Duration::from_millis(50)) {
                        self.stderr.push(l);
                    }
                }
            }
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn tag(last: u8) -> Frame {
    Frame::LocationTag(LocationTag::new(7, [0xC4, 0x7C, 0x8D, 0x6A, 0x12, last]))
}

fn on_bus<'a>(cmd: &'a mut Command, mock: &MockBluez) -> &'a mut Command {
    cmd.env("DBUS_SYSTEM_BUS_ADDRESS", mock.bus_address())
}

/// A number after `prefix` in a stderr line (`"123 advertisements"`).
fn number_before(text: &str, suffix: &str) -> u64 {
    let i = text.find(suffix).unwrap_or_else(|| panic!("no `{suffix}` in:\n{text}"));
    text[..i].rsplit(|c: char| !c.is_ascii_digit()).next().and_then(|d| d.parse().ok()).unwrap_or_else(|| panic!("no count before `{suffix}` in:\n{text}"))
}

#[test]
fn scan_without_dbus_is_a_clear_error() {
    let out = bin().args(["scan", "--duration", "1"]).env("DBUS_SYSTEM_BUS_ADDRESS", "unix:path=/nonexistent/beaconloc").output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("system D-Bus"), "{err}");
}

#[test]
fn scan_shows_a_table_of_beacons() {
    let Some(py) = tools_or_skip("scan_shows_a_table_of_beacons") else { return };
    let mock = MockBluez::start(&py).unwrap();
    mock.add_adapter("hci0").unwrap();
    let mut run = Running::spawn(on_bus(bin().args(["scan", "--duration", "3", "--interval", "0.5", "--format", "locationtag"]), &mock));
    run.wait_for("scanning on hci0", Duration::from_secs(20));
    let p = mock.add_beacon("hci0", "C4:7C:8D:6A:12:01", -60, &tag(1)).unwrap();
    for k in 0..20 {
        mock.advertise(&p, -60 - k % 3, None).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    let (out, err) = run.finish(Duration::from_secs(30));
    let last = out.rsplit("beacon ").next().unwrap();
    assert!(out.contains("filt dBm") && out.contains("packets/s"), "{out}");
    assert!(last.contains("C4:7C:8D:6A:12:01") && last.contains("locationtag"), "{out}");
    assert_eq!(number_before(&err, " advertisements received"), 21, "{err}");
}

/// What the record tests share: a temporary folder with `rec` (the
/// recording, not yet made) and a beacons.csv of two locationTAG beacons,
/// and the mock with an adapter and those two beacons (their D-Bus paths).
struct RecordSetup {
    dir: tempfile::TempDir,
    rec: std::path::PathBuf,
    beacons: std::path::PathBuf,
    mock: MockBluez,
    a: String,
    b: String,
}

fn record_setup(py: &str) -> RecordSetup {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("rec");
    let beacons = dir.path().join("beacons.csv");
    std::fs::write(&beacons, "id,x,y\nC4:7C:8D:6A:12:01,0,0\nC4:7C:8D:6A:12:02,5,0\n").unwrap();
    let mock = MockBluez::start(py).unwrap();
    mock.add_adapter("hci0").unwrap();
    let a = mock.add_beacon("hci0", "C4:7C:8D:6A:12:01", 0, &tag(1)).unwrap();
    let b = mock.add_beacon("hci0", "C4:7C:8D:6A:12:02", 0, &tag(2)).unwrap();
    RecordSetup { dir, rec, beacons, mock, a, b }
}

#[test]
fn record_appends_rssi_and_raw_log_and_never_clobbers() {
    let Some(py) = tools_or_skip("record_appends_rssi_and_raw_log_and_never_clobbers") else { return };
    let RecordSetup { dir: _dir, rec, beacons, mock, a, b } = record_setup(&py);
    let other = mock.add_device("hci0", "AA:00:00:00:00:01", "phone", 0, Some((0x004C, vec![0x10, 0x05, 1, 2, 3, 4, 5])), None).unwrap();
    for round in 0..2 {
        let mut run = Running::spawn(on_bus(bin().arg("record").arg(&rec).arg("--beacons").arg(&beacons).args(["--duration", "4"]), &mock));
        run.wait_for("recording into", Duration::from_secs(20));
        std::thread::sleep(Duration::from_millis(300));
        let rows: Vec<(String, i16)> = (0..50).flat_map(|k| [(a.clone(), -50 - k % 7), (b.clone(), -70), (other.clone(), -40)]).collect();
        mock.advertise_many(&rows).unwrap();
        if round == 0 {
            // Flushed at least every second: the rows are on disk while recording.
            std::thread::sleep(Duration::from_millis(1500));
            let text = std::fs::read_to_string(rec.join("rssi.csv")).unwrap();
            assert_eq!(text.lines().count(), 1 + 100, "{text}");
        }
        let (_, err) = run.finish(Duration::from_secs(30));
        assert_eq!(number_before(&err, " rows appended"), 100, "{err}");
        assert_eq!(number_before(&err, " advertisements of unknown senders"), 50, "{err}");
    }
    let text = std::fs::read_to_string(rec.join("rssi.csv")).unwrap();
    assert_eq!(text.lines().filter(|l| l.starts_with("t,")).count(), 1, "one header after appending");
    assert_eq!(text.lines().count(), 1 + 200);
    assert_eq!(std::fs::read_to_string(rec.join("beacons.csv")).unwrap(), std::fs::read_to_string(&beacons).unwrap());
    let log = std::fs::read_to_string(rec.join("advertisements.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = log.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 300);
    let unknown = lines.iter().filter(|v| v["beacon"].is_null()).count();
    assert_eq!(unknown, 100);
    assert!(lines.iter().any(|v| v["format"] == "locationtag" && v["group_id"] == 7 && v["manufacturer_data"]["0xffff"].is_string()));
    // The folder is a scenario: the reader maps every row onto beacons.csv.
    let (s, _) = beaconloc_io::read_scenario(&rec).unwrap();
    assert_eq!(s.rssi.len(), 200);
}

#[test]
fn record_killed_by_sigkill_loses_at_most_the_last_second_and_its_files_load() {
    let Some(py) = tools_or_skip("record_killed_by_sigkill_loses_at_most_the_last_second_and_its_files_load") else { return };
    let RecordSetup { dir: _dir, rec, beacons, mock, a, b } = record_setup(&py);
    let mut run = Running::spawn(on_bus(bin().arg("record").arg(&rec).arg("--beacons").arg(&beacons).args(["--duration", "120"]), &mock));
    run.wait_for("recording into", Duration::from_secs(20));
    std::thread::sleep(Duration::from_millis(300));
    // Advertisements for about 3.5 s, then SIGKILL (Child::kill) with no warning.
    let rows: Vec<(String, i16)> = (0..5).flat_map(|k| [(a.clone(), -50 - k), (b.clone(), -70)]).collect();
    for _ in 0..35 {
        mock.advertise_many(&rows).unwrap();
        std::thread::sleep(Duration::from_millis(100));
    }
    let t_kill = unix_now();
    run.child.kill().unwrap();
    run.child.wait().unwrap();
    // The files load as they are, and hold all but at most the last second
    // (flushed every second; half a second more for a loaded machine).
    let (s, _) = beaconloc_io::read_scenario(&rec).unwrap();
    let last = s.rssi.iter().map(|r| r.t_s).fold(f64::MIN, f64::max);
    assert!(last >= t_kill - 1.5, "last row at {last}, killed at {t_kill}: {:.2} s lost", t_kill - last);
    let log = std::fs::read_to_string(rec.join("advertisements.jsonl")).unwrap();
    assert!(log.ends_with('\n'));
    for l in log.lines() {
        serde_json::from_str::<serde_json::Value>(l).unwrap_or_else(|e| panic!("{l}: {e}"));
    }
    let before = s.rssi.len();
    assert!(before >= 200, "{before} rows");
    // A new recording appends after the last whole line.
    let mut run = Running::spawn(on_bus(bin().arg("record").arg(&rec).args(["--duration", "3"]), &mock));
    run.wait_for("recording into", Duration::from_secs(20));
    std::thread::sleep(Duration::from_millis(300));
    mock.advertise_many(&rows).unwrap();
    let (_, err) = run.finish(Duration::from_secs(30));
    assert_eq!(number_before(&err, " rows appended"), 10, "{err}");
    let (s, _) = beaconloc_io::read_scenario(&rec).unwrap();
    assert_eq!(s.rssi.len(), before + 10);
}

#[test]
fn run_live_fuses_odometry_json_lines_from_stdin_and_skips_bad_ones() {
    let Some(py) = tools_or_skip("run_live_fuses_odometry_json_lines_from_stdin_and_skips_bad_ones") else { return };
    let dir = tempfile::tempdir().unwrap();
    let beacons = dir.path().join("beacons.csv");
    let ids = ["C4:7C:8D:6A:12:01", "C4:7C:8D:6A:12:02", "C4:7C:8D:6A:12:03"];
    let at = [(0.0, 0.0), (6.0, 0.0), (0.0, 6.0)];
    let mut csv = String::from("id,x,y,rssi_at_1m,path_loss_exponent\n");
    for (id, (x, y)) in ids.iter().zip(at) {
        csv += &format!("{id},{x},{y},-59,2\n");
    }
    std::fs::write(&beacons, csv).unwrap();
    let mock = MockBluez::start(&py).unwrap();
    mock.add_adapter("hci0").unwrap();
    let paths: Vec<String> = (0..3).map(|i| mock.add_beacon("hci0", ids[i], 0, &tag(i as u8 + 1)).unwrap()).collect();
    // The robot parked at (2, 3): each beacon's model RSSI there, whole dBm.
    let rssi: Vec<i16> = at.iter().map(|(x, y)| (-59.0 - 20.0 * ((x - 2.0f64).powi(2) + (y - 3.0f64).powi(2)).sqrt().log10()).round() as i16).collect();
    let origin = unix_now();
    let out = dir.path().join("poses.csv");
    let mut cmd = bin();
    cmd.args(["run", "--live", "--beacons"]).arg(&beacons).args(["--method", "pf", "--group-id", "7", "--odom", "-", "--duration", "9"]);
    cmd.args(["--time-origin", &origin.to_string()]).arg("--out").arg(&out).stdin(Stdio::piped());
    let mut run = Running::spawn(on_bus(&mut cmd, &mock));
    let mut stdin = run.child.stdin.take().unwrap();
    run.wait_for("scanning on hci0", Duration::from_secs(20));
    let mut sent = Vec::new();
    for k in 0..60 {
        let rows: Vec<(String, i16)> = (0..3).map(|i| (paths[i].clone(), rssi[i])).collect();
        mock.advertise_many(&rows).unwrap();
        std::thread::sleep(Duration::from_millis(20));
        let t = unix_now();
        use std::io::Write;
        writeln!(stdin, "{{\"t\":{t},\"x\":0.0,\"y\":0.0,\"theta\":0.0}}").unwrap();
        sent.push(t - origin);
        if k == 10 {
            writeln!(stdin, "not json").unwrap();
            writeln!(stdin, "{{\"t\":{t},\"x\":1e308,\"y\":0,\"theta\":0}}").unwrap();
        }
        stdin.flush().unwrap();
        std::thread::sleep(Duration::from_millis(80));
    }
    drop(stdin);
    let (_, err) = run.finish(Duration::from_secs(30));
    assert!(err.contains("60 odometry lines used, 2 skipped"), "{err}");
    assert!(err.contains("--odom line 12: skipped: not an odometry object") && err.contains("--odom line 13: skipped: x = 1e308"), "{err}");
    assert!(err.contains("odometry input ended after 62 lines"), "{err}");
    // The filter ticks on the odometry (at least once a second when
    // parked): every pose is at one of its stamps.
    let poses = beaconloc_io::read_poses(&out).unwrap();
    assert!(poses.len() >= 4, "{} poses; {err}", poses.len());
    for p in &poses {
        assert!(sent.iter().any(|s| (s - p.t_s).abs() < 1e-5), "pose at {} is not at an odometry stamp", p.t_s);
        assert!(p.theta_rad.is_some());
    }
    let last = poses.last().unwrap();
    assert!(((last.x_m - 2.0).powi(2) + (last.y_m - 3.0).powi(2)).sqrt() < 1.5, "last pose ({}, {})", last.x_m, last.y_m);
}

#[test]
fn run_replay_at_max_speed_gives_the_poses_of_locate() {
    let dir = tempfile::tempdir().unwrap();
    let scen = dir.path().join("lab");
    ok(bin().args(["simulate", "--preset", "thesis-lab", "--seed", "2", "--out"]).arg(&scen));
    let off = dir.path().join("offline.csv");
    ok(bin().arg("locate").arg(&scen).args(["--method", "trilat,pf", "--filter", "ab", "--out"]).arg(&off));
    let offline = beaconloc_io::read_poses(&off).unwrap();
    for (m, label) in [("trilat", "trilat-gn_ab"), ("pf", "pf_ab")] {
        let out = dir.path().join(format!("{m}.csv"));
        let stdout = ok(bin().args(["run", "--replay"]).arg(&scen).args(["--speed", "max", "--method", m, "--out"]).arg(&out));
        let replayed = beaconloc_io::read_poses(&out).unwrap();
        let want: Vec<_> = offline.iter().filter(|p| p.method == label).cloned().collect();
        assert!(want.len() > 100);
        assert_eq!(replayed, want, "{m}");
        assert_eq!(stdout.lines().count(), want.len(), "one JSON line per pose");
        let first: serde_json::Value = serde_json::from_str(stdout.lines().next().unwrap()).unwrap();
        assert_eq!(first["method"], label);
    }
    // Refuses to overwrite without --force.
    let out = bin().args(["run", "--replay"]).arg(&scen).args(["--speed", "max", "--method", "trilat", "--out"]).arg(dir.path().join("trilat.csv")).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
}

/// Ids of the live beacons: the locationTAG tag ids.
fn live_id(i: usize) -> String {
    format!("C4:7C:8D:6A:12:{:02X}", i + 1)
}

#[test]
fn live_run_through_mocked_bluez_matches_offline_locate() {
    let Some(py) = tools_or_skip("live_run_through_mocked_bluez_matches_offline_locate") else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The thesis lab simulated (beaconloc::sim::thesis_lab), calibrated.
    let scen = d.join("lab");
    ok(bin().args(["simulate", "--preset", "thesis-lab", "--seed", "1", "--out"]).arg(&scen));
    ok(bin().arg("calibrate").arg(&scen).arg("--out").arg(d.join("calibrated.csv")));
    let calibrated = beaconloc_io::read_beacons(&d.join("calibrated.csv")).unwrap();
    let (s, _) = beaconloc_io::read_scenario(&scen).unwrap();
    // Offline reference: same beacons and models, no odometry (a live run
    // has none), located by `locate`.
    let off = d.join("offline");
    std::fs::create_dir_all(&off).unwrap();
    for f in ["rssi.csv", "truth.csv"] {
        std::fs::copy(scen.join(f), off.join(f)).unwrap();
    }
    std::fs::copy(d.join("calibrated.csv"), off.join("beacons.csv")).unwrap();
    ok(bin().arg("locate").arg(&off).args(["--method", "trilat,pf", "--filter", "ab", "--out"]).arg(off.join("poses.csv")));
    let offline = metrics::evaluate(&s.truth, &beaconloc_io::read_poses(&off.join("poses.csv")).unwrap());

    // Live: the same beacons under their locationTAG ids.
    let mut live_beacons = calibrated.clone();
    for (i, b) in live_beacons.iter_mut().enumerate() {
        b.id = beaconloc::BeaconId(live_id(i));
    }
    let live_csv = d.join("live-beacons.csv");
    beaconloc_io::write_beacons(&live_csv, &live_beacons).unwrap();
    let mock = MockBluez::start(&py).unwrap();
    mock.add_adapter("hci0").unwrap();
    let paths: Vec<String> = (0..3).map(|i| mock.add_beacon("hci0", &live_id(i), 0, &tag(i as u8 + 1)).unwrap()).collect();
    let rows: Vec<(String, f64, i16)> = s.rssi.iter().map(|r| (paths[r.beacon].clone(), r.t_s, r.rssi_dbm.round() as i16)).collect();
    assert!(s.rssi.iter().all(|r| r.rssi_dbm.fract() == 0.0), "BlueZ reports whole dBm; the simulator must too");
    // 8 x faster than recorded (the localizer sees recorded time): fast
    // enough for CI, slow enough that a loaded machine's scheduling delays
    // stay well below the filters' time scales.
    let speed = 8.0;
    let start = unix_now() + 5.0;
    let t_end = s.rssi.last().unwrap().t_s;
    // A generous tail: the mock catching up after a busy moment must not
    // push advertisements past the scanners' deadline.
    let duration = start - unix_now() + t_end / speed + 4.0;
    let mut runs = Vec::new();
    for m in ["trilat", "pf"] {
        let mut cmd = bin();
        cmd.args(["run", "--live", "--beacons"]).arg(&live_csv).args(["--method", m, "--filter", "ab", "--group-id", "7"]);
        cmd.args(["--time-scale", &speed.to_string(), "--time-origin", &start.to_string(), "--duration", &format!("{duration:.3}")]);
        cmd.arg("--out").arg(d.join(format!("live-{m}.csv"))).arg("--save-rssi").arg(d.join(format!("live-{m}-rssi.csv")));
        let mut r = Running::spawn(on_bus(&mut cmd, &mock));
        r.wait_for("scanning on hci0", Duration::from_secs(20));
        runs.push((m, r));
    }
    assert!(unix_now() < start - 1.0, "the scanners took too long to start");
    mock.replay(&rows, speed, start).unwrap();
    let mut results = Vec::new();
    for (m, r) in runs {
        let (stdout, err) = r.finish(Duration::from_secs_f64(duration + 60.0));
        let (sent, pending) = mock.counts().unwrap();
        assert_eq!(pending, 0);
        assert_eq!(sent as usize, rows.len());
        // Every advertisement the mock sent reached the localizer.
        assert_eq!(number_before(&err, " advertisements of known beacons"), sent, "{m}: {err}");
        let poses = beaconloc_io::read_poses(&d.join(format!("live-{m}.csv"))).unwrap();
        assert_eq!(stdout.lines().count(), poses.len());
        // The same engine offline on the samples the live run fed it: the
        // live path adds nothing but arrival times.
        let again = d.join(format!("again-{m}"));
        std::fs::create_dir_all(&again).unwrap();
        std::fs::copy(&live_csv, again.join("beacons.csv")).unwrap();
        std::fs::copy(d.join(format!("live-{m}-rssi.csv")), again.join("rssi.csv")).unwrap();
        ok(bin().arg("locate").arg(&again).args(["--method", m, "--filter", "ab", "--out"]).arg(again.join("poses.csv")));
        let offline_again = beaconloc_io::read_poses(&again.join("poses.csv")).unwrap();
        let same = offline_again.iter().filter(|p| poses.contains(p)).count();
        let saved = beaconloc_io::read_scenario(&again).unwrap().0.rssi;
        let last_sample = saved.last().unwrap().t_s;
        // Arrival time minus recorded time, in recorded seconds (the mock
        // sends in time order, so the rows pair up).
        assert_eq!(saved.len(), s.rssi.len());
        assert!(saved.iter().zip(&s.rssi).all(|(l, o)| l.rssi_dbm == o.rssi_dbm && l.beacon == o.beacon), "{m}: samples out of order");
        let mut lag: Vec<f64> = saved.iter().zip(&s.rssi).map(|(l, o)| l.t_s - o.t_s).collect();
        lag.sort_by(f64::total_cmp);
        eprintln!(
            "{m}: arrival lag in recorded time: median {:.3} s, p99 {:.3} s, max {:.3} s (x{speed} compression)",
            lag[lag.len() / 2],
            lag[lag.len() * 99 / 100],
            lag[lag.len() - 1]
        );
        let extra_after = poses.iter().filter(|p| p.t_s > last_sample).count();
        eprintln!(
            "{m}: {same} of the {} poses `locate` gives on the live run's own samples are in its output ({} poses, {extra_after} of them after the last sample)",
            offline_again.len(),
            poses.len()
        );
        // A fix waits 50 ms of wall time for samples in flight; on a loaded
        // machine a rare sample may take longer and change one fix.
        assert!(same as f64 >= 0.97 * offline_again.len() as f64, "{m}: only {same} of {} reproduced", offline_again.len());
        results.push((m, metrics::evaluate(&s.truth, &poses)));
    }
    for (m, live) in &results {
        let label = if *m == "trilat" { "trilat-gn_ab" } else { "pf_ab" };
        let (l, o) = (&live[label], &offline[label]);
        let (ls, os) = (l.stats.as_ref().unwrap(), o.stats.as_ref().unwrap());
        eprintln!(
            "{label}: live {} estimates, mean {:.3} m, median {:.3} m, p90 {:.3} m; offline {} estimates, mean {:.3} m, median {:.3} m, p90 {:.3} m",
            ls.count, ls.mean_m, ls.median_m, ls.p90_m, os.count, os.mean_m, os.median_m, os.p90_m
        );
        assert!((ls.count as f64 - os.count as f64).abs() <= 0.05 * os.count as f64, "{label}: {} vs {} estimates", ls.count, os.count);
        // Arrival times (not send times) are the only difference, checked
        // exactly above; on a loaded machine they cost a few centimetres.
        assert!((ls.mean_m - os.mean_m).abs() <= 0.05 + 0.2 * os.mean_m, "{label}: live mean {} vs offline {}", ls.mean_m, os.mean_m);
    }
}
