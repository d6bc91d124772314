//! `beaconloc view` end to end: the real binary serves the example
//! scenario (../shared/peers/example-scenario) at `--speed max`, and an
//! independent Python Foxglove WebSocket client
//! (crates/beaconloc-foxglove/tests/foxglove_client.py, `websockets` +
//! `protobuf`) subscribes, decodes every message with the advertised
//! schemas and compares the values with beacons.csv, truth.csv and the
//! poses.csv `beaconloc locate` writes for the same method.
//!
//! The Python comes from BEACONLOC_FOX_PYTHON (.ci/run sets it to its venv)
//! or $HOME/fox-venv. Without one the test prints why and passes, except
//! under CI=true, where it fails.

mod common;
use common::{bin, example};

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};


fn client_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../beaconloc-foxglove/tests/foxglove_client.py")
}

fn probe_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../beaconloc-foxglove/tests/foxglove_probe.py")
}

fn python() -> Option<PathBuf> {
    let candidates = std::env::var_os("BEACONLOC_FOX_PYTHON")
        .map(PathBuf::from)
        .into_iter()
        .chain(std::env::var_os("HOME").map(|h| PathBuf::from(h).join("fox-venv/bin/python")));
    for p in candidates {
        let ok = Command::new(&p)
            .args(["-c", "import websockets, google.protobuf"])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if ok {
            return Some(p);
        }
    }
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!("CI: no Python with websockets and protobuf (.ci/run installs $HOME/fox-venv and sets BEACONLOC_FOX_PYTHON)");
    }
    eprintln!("skipped: no Python with websockets and protobuf (set BEACONLOC_FOX_PYTHON or make $HOME/fox-venv)");
    None
}

/// Kills the server if the test fails before it exits by itself.
struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        if self.0.try_wait().ok().flatten().is_none() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

/// Starts `beaconloc view` with `args` on a free port; returns it, its URL
/// and its stderr lines.
fn serve(args: &[&str]) -> (Server, String, mpsc::Receiver<String>) {
    let mut child = bin()
        .arg("view")
        .arg(example())
        .args(args)
        .args(["--addr", "127.0.0.1:0"])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .expect("spawn beaconloc view");
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let server = Server(child);
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let line = rx.recv_timeout(deadline.saturating_duration_since(Instant::now())).expect("view printed no URL");
        if let Some(rest) = line.split("serving ").nth(1) {
            let url = rest.split_whitespace().next().unwrap().to_string();
            return (server, url, rx);
        }
    }
}

fn locate(args: &[&str], out: &Path) {
    let o = bin().arg("locate").arg(example()).args(args).arg("--out").arg(out).output().unwrap();
    assert!(o.status.success(), "locate: {}", String::from_utf8_lossy(&o.stderr));
}

fn check_live_view(args: &[&str], particles: Option<usize>, client_args: &[&str]) -> Option<serde_json::Value> {
    let py = python()?;
    let dir = tempfile::tempdir().unwrap();
    let poses = dir.path().join("poses.csv");
    locate(args, &poses);
    let max: Vec<&str> = args.iter().copied().chain(["--speed", "max", "--backlog", "100000"]).collect();
    let (mut server, url, lines) = serve(&max);
    let mut cmd = Command::new(py);
    cmd.arg(client_script()).args(["--url", &url, "--timeout", "120"]).arg("--scenario").arg(example()).arg("--poses").arg(&poses);
    if let Some(n) = particles {
        cmd.args(["--particles", &n.to_string()]);
    }
    cmd.args(client_args);
    let o = cmd.output().unwrap();
    assert!(
        o.status.success(),
        "client: {}\n{}",
        String::from_utf8_lossy(&o.stderr),
        String::from_utf8_lossy(&o.stdout)
    );
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).expect("client summary");
    // The server ends by itself once the client has left.
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(s) = server.0.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < deadline, "view did not exit after the client left");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success());
    let log: Vec<String> = lines.try_iter().collect();
    let replayed = log.iter().find(|l| l.contains("replayed")).expect("no replay summary");
    eprintln!("{replayed}\nclient: {summary}");
    assert!(replayed.contains(", 0 not finite"), "{replayed}");
    Some(summary)
}

#[test]
fn view_serves_the_poses_of_locate_to_a_foxglove_client() {
    let args = ["--method", "pf", "--filter", "ab", "--particles", "500"];
    let Some(s) = check_live_view(&args, Some(500), &[]) else { return };
    let per = &s["per_topic"];
    assert!(per["/beaconloc/pose"].as_u64().unwrap() > 100, "{s}");
    assert_eq!(per["/beaconloc/particles"], per["/beaconloc/pose"]);
    assert_eq!(per["/beaconloc/map"], 1);
    assert!(s["ranges"].as_u64().unwrap() > 0);
}

/// The radio map the filter runs on goes out as one foxglove.Grid, equal
/// to radiomap.csv cell for cell (checked by the client), and the poses
/// are still `locate`'s with the same map.
#[test]
fn view_publishes_the_radio_map_the_filter_uses() {
    if python().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("radiomap.csv");
    let o = bin().args(["radiomap", "build"]).arg(example()).arg("--out").arg(&map).output().unwrap();
    assert!(o.status.success(), "radiomap build: {}", String::from_utf8_lossy(&o.stderr));
    let map_s = map.to_str().unwrap();
    let args = ["--method", "pf", "--filter", "ab", "--particles", "300", "--radio-map", map_s];
    let Some(s) = check_live_view(&args, Some(300), &["--radio-map", map_s]) else { return };
    assert_eq!(s["per_topic"]["/beaconloc/radio_map"], 1, "{s}");
    assert!(s["radio_map_cells"].as_u64().unwrap() > 100, "{s}");
}

#[test]
fn view_serves_trilateration_without_a_cloud() {
    let args = ["--method", "trilat-gn", "--filter", "ma5"];
    let Some(s) = check_live_view(&args, None, &[]) else { return };
    assert_eq!(s["per_topic"]["/beaconloc/particles"], 0, "{s}");
    assert!(s["per_topic"]["/beaconloc/pose"].as_u64().unwrap() > 100, "{s}");
}

#[test]
fn view_refuses_bad_flags_with_usage_errors() {
    for bad in [
        &["--speed", "0"][..],
        &["--speed", "fast"],
        &["--method", "pf,trilat"],
        &["--filter", "ab,ma5"],
        &["--addr", "localhost"],
        &["--backlog", "0"],
        &["--method", "nope"],
    ] {
        let o = bin().arg("view").arg(example()).args(bad).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let o = bin().args(["view", "/nonexistent/scenario", "--addr", "127.0.0.1:0"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
}

fn probe(py: &Path, url: &str, topics: &str, finished: u32, max_wait_s: f64) -> Child {
    Command::new(py)
        .arg(probe_script())
        .args(["--url", url, "--topics", topics, "--finished", &finished.to_string(), "--max-wait", &max_wait_s.to_string()])
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn probe")
}

fn probe_result(c: Child) -> serde_json::Value {
    let o = c.wait_with_output().unwrap();
    assert!(o.status.success(), "probe failed");
    serde_json::from_slice(&o.stdout).expect("probe output")
}

#[test]
fn view_loops_and_sends_the_map_to_late_subscribers() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let poses = dir.path().join("poses.csv");
    let method = ["--method", "trilat-gn", "--filter", "ab"];
    locate(&method, &poses);
    let rows = std::fs::read_to_string(&poses).unwrap().lines().count() - 1;
    // 382.8 s of data at 200x: a pass takes about 1.9 s.
    let args: Vec<&str> = method.iter().copied().chain(["--speed", "200", "--loop"]).collect();
    let (_server, url, _lines) = serve(&args);
    let first = probe(&py, &url, "/beaconloc/log,/beaconloc/pose", 2, 60.0);
    std::thread::sleep(Duration::from_millis(1000));
    // Subscribes in the middle of the first pass, long after the map went out.
    let late = probe_result(probe(&py, &url, "/beaconloc/map,/tf", 0, 1.0));
    assert_eq!(late["map_entities"], serde_json::json!(["area", "beacon/A", "beacon/B", "beacon/C"]), "{late}");
    let children = late["tf_children"].as_array().unwrap();
    for f in ["beacon/A", "beacon/B", "beacon/C", "base_link"] {
        assert!(children.iter().any(|c| c == f), "{f} missing: {late}");
    }
    let first = probe_result(first);
    assert_eq!(first["finished"], 2, "{first}");
    assert_eq!(first["counts"]["/beaconloc/pose"].as_u64().unwrap() as usize, 2 * rows, "{first}");
    // The second pass reset the session: a second serverInfo (a third may
    // come too: control messages do not wait for the data queue).
    assert!(first["server_infos"].as_u64().unwrap() >= 2, "{first}");
}
