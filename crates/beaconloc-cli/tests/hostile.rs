//! Hostile input through the real binary (issue 15): each case that used
//! to crash, hang, exhaust memory or destroy a file, now a clear error.

mod common;
use common::{bin, example, run};

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs `cmd`, killing it (and failing) if it takes longer than `limit`:
/// a hang must fail the test, not stall CI.
fn within(cmd: &mut Command, limit: Duration) -> Output {
    let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawn beaconloc");
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("{cmd:?} still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn copy_example(to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(example()).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// Replaces the first field of line `line` (1-based) of `path` with `value`.
fn set_first_field(path: &Path, line: usize, value: &str) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let rest = lines[line - 1].split_once(',').unwrap().1.to_string();
    lines[line - 1] = format!("{value},{rest}");
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

#[test]
fn a_timestamp_in_nanoseconds_is_an_error_by_line_not_a_hang() {
    let d = tempfile::tempdir().unwrap();
    let e = d.path().join("E");
    copy_example(&e);
    set_first_field(&e.join("rssi.csv"), 100, "1e16");
    let o = within(bin().arg("locate").arg(&e).args(["--method", "knn3", "--out"]).arg(d.path().join("p.csv")), Duration::from_secs(60));
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("rssi.csv line 100, column `t`: `10000000000000000`"), "{err}");
    assert!(!d.path().join("p.csv").exists());
}

#[test]
fn a_scenario_in_epoch_nanoseconds_runs_and_says_so() {
    let d = tempfile::tempdir().unwrap();
    let e = d.path().join("E");
    copy_example(&e);
    for f in ["rssi.csv", "odom.csv", "truth.csv"] {
        let p = e.join(f);
        let text = std::fs::read_to_string(&p).unwrap();
        let mut out = String::new();
        for (i, l) in text.lines().enumerate() {
            if i == 0 {
                out.push_str(l);
            } else {
                let (t, rest) = l.split_once(',').unwrap();
                let ns = ((t.parse::<f64>().unwrap() + 1.766e9) * 1e9) as u64;
                out.push_str(&format!("{ns},{rest}"));
            }
            out.push('\n');
        }
        std::fs::write(&p, out).unwrap();
    }
    let o = within(bin().arg("locate").arg(&e).args(["--method", "knn3", "--out"]).arg(d.path().join("p.csv")), Duration::from_secs(120));
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("rssi.csv:t: times in nanoseconds since the epoch, converted to seconds"), "{err}");
    let poses = beaconloc_io::read_poses(&d.path().join("p.csv")).unwrap();
    assert!(poses.len() > 100 && poses.iter().all(|p| p.t_s > 1.766e9 && p.t_s < 1.767e9));
}

#[test]
fn a_billion_particles_is_an_error_that_says_the_memory_needed() {
    let d = tempfile::tempdir().unwrap();
    let o = within(
        bin().arg("locate").arg(example()).args(["--method", "pf", "--particles", "1000000000", "--out"]).arg(d.path().join("p.csv")),
        Duration::from_secs(60),
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("about 96.0 GB of memory"), "{}", stderr(&o));
}

#[test]
fn files_larger_than_the_memory_are_refused_before_reading() {
    let d = tempfile::tempdir().unwrap();
    let e = d.path().join("E");
    copy_example(&e);
    // Sparse files of a terabyte: no disk used, a size no machine here holds.
    std::fs::File::options().append(true).open(e.join("rssi.csv")).unwrap().set_len(1 << 40).unwrap();
    let o = within(bin().arg("locate").arg(&e).args(["--out"]).arg(d.path().join("p.csv")), Duration::from_secs(60));
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("rssi.csv") && err.contains("GB of memory") && err.contains("available"), "{err}");
    let bag = d.path().join("big.mcap");
    let f = std::fs::File::create(&bag).unwrap();
    std::io::Write::write_all(&mut &f, b"\x89MCAP0\r\n").unwrap();
    f.set_len(1 << 40).unwrap();
    let o = within(bin().arg("convert").arg(&bag).arg(d.path().join("out")), Duration::from_secs(60));
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("big.mcap") && err.contains("GB of memory"), "{err}");
}

#[test]
fn a_simulated_laser_of_a_billion_hz_or_beams_is_refused() {
    let d = tempfile::tempdir().unwrap();
    for (key, value, needle) in [("rate_hz", "1e9", "more than 1e8 ranges"), ("n_beams", "1000000000", "must be <= 65536")] {
        let cfg = d.path().join(format!("{key}.yaml"));
        std::fs::write(&cfg, format!("preset: kidnap-twins\nlaser:\n  {key}: {value}\n")).unwrap();
        let o = within(bin().args(["simulate", "--config"]).arg(&cfg).arg("--out").arg(d.path().join(key)), Duration::from_secs(60));
        assert!(!o.status.success());
        assert!(stderr(&o).contains(needle), "{key}: {}", stderr(&o));
    }
}

#[test]
fn a_flipped_bit_in_an_mcap_is_an_error_with_its_offset() {
    let d = tempfile::tempdir().unwrap();
    let bag = d.path().join("x.mcap");
    let o = run(bin().arg("convert").arg(example()).arg(&bag));
    assert!(o.status.success(), "{}", stderr(&o));
    let mut bytes = std::fs::read(&bag).unwrap();
    let k = bytes.len() / 6;
    bytes[k] ^= 0x04;
    std::fs::write(&bag, &bytes).unwrap();
    let o = within(bin().arg("locate").arg(&bag).args(["--method", "knn3", "--out"]).arg(d.path().join("p.csv")), Duration::from_secs(60));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("at or before byte"), "{}", stderr(&o));
}

#[test]
fn no_command_overwrites_an_input_or_a_users_file_without_force() {
    let d = tempfile::tempdir().unwrap();
    let e = d.path().join("E");
    copy_example(&e);
    let rssi = std::fs::read(e.join("rssi.csv")).unwrap();
    // Its own input, even with --force.
    for force in [false, true] {
        let mut c = bin();
        c.arg("locate").arg(&e).args(["--method", "knn3", "--out"]).arg(e.join("rssi.csv"));
        if force {
            c.arg("--force");
        }
        let o = run(&mut c);
        assert!(!o.status.success() && stderr(&o).contains("is an input"), "{}", stderr(&o));
    }
    assert_eq!(std::fs::read(e.join("rssi.csv")).unwrap(), rssi);
    // A user's file: only with --force.
    let mine = d.path().join("mine.csv");
    std::fs::write(&mine, "precious").unwrap();
    let o = run(bin().arg("locate").arg(&e).args(["--method", "knn3", "--out"]).arg(&mine));
    assert!(!o.status.success() && stderr(&o).contains("pass --force"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&mine).unwrap(), "precious");
    let o = run(bin().arg("locate").arg(&e).args(["--method", "knn3", "--force", "--out"]).arg(&mine));
    assert!(o.status.success(), "{}", stderr(&o));
    // simulate, convert and import into a folder holding a user's files.
    let folder = d.path().join("folder");
    std::fs::create_dir(&folder).unwrap();
    std::fs::write(folder.join("notes.txt"), "mine").unwrap();
    let o = run(bin().args(["simulate", "--preset", "thesis-lab", "--out"]).arg(&folder));
    assert!(!o.status.success() && stderr(&o).contains("pass --force"), "{}", stderr(&o));
    let bag = d.path().join("x.mcap");
    assert!(run(bin().arg("convert").arg(&e).arg(&bag)).status.success());
    let o = run(bin().arg("convert").arg(&bag).arg(&folder));
    assert!(!o.status.success() && stderr(&o).contains("pass --force"), "{}", stderr(&o));
    let o = run(bin().arg("convert").arg(&e).arg(&bag));
    assert!(!o.status.success() && stderr(&o).contains("pass --force"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(folder.join("notes.txt")).unwrap(), "mine");
    // A user's PATH.tmp survives a write to PATH, and a symlink is not
    // replaced by a regular file.
    let out = d.path().join("p.csv");
    std::fs::write(d.path().join("p.csv.tmp"), "mine").unwrap();
    let o = run(bin().arg("locate").arg(&e).args(["--method", "knn3", "--out"]).arg(&out));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(d.path().join("p.csv.tmp")).unwrap(), "mine");
    #[cfg(unix)]
    {
        let link = d.path().join("link.csv");
        std::os::unix::fs::symlink(&mine, &link).unwrap();
        let o = run(bin().arg("locate").arg(&e).args(["--method", "knn3", "--force", "--out"]).arg(&link));
        assert!(!o.status.success() && stderr(&o).contains("not a regular file"), "{}", stderr(&o));
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    }
}

#[test]
fn calibrate_in_place_keeps_a_backup() {
    let d = tempfile::tempdir().unwrap();
    let e = d.path().join("E");
    copy_example(&e);
    let before = std::fs::read(e.join("beacons.csv")).unwrap();
    for k in 0..2 {
        let o = run(bin().arg("calibrate").arg(&e).arg("--in-place"));
        assert!(o.status.success(), "{}", stderr(&o));
        let backup = if k == 0 { e.join("beacons.csv.bak") } else { e.join("beacons.csv.bak.1") };
        assert!(backup.exists(), "run {k}: {}", stderr(&o));
    }
    assert_eq!(std::fs::read(e.join("beacons.csv.bak")).unwrap(), before);
}

#[test]
fn absurd_but_finite_flags_are_usage_errors_not_silent_nonsense() {
    // A period of 1e-300 s used to run to exit 0 with one estimate and
    // 1.8e19 skipped ticks.
    let d = tempfile::tempdir().unwrap();
    for (flag, value, says) in [
        ("--period", "1e-300", "`period_s` = 1e-300: must be within [0.001, 3600] s"),
        ("--period", "1e300", "`period_s` = 1e300"),
        ("--sigma-db", "1e308", "`sigma_db` = 1e308"),
        ("--walk-sigma", "1e308", "`random_walk_sigma_m` = 1e308"),
        ("--receiver-z", "1e308", "`receiver_z_m` = 1e308"),
    ] {
        let o = within(bin().arg("locate").arg(example()).args(["--method", "pf", flag, value, "--out"]).arg(d.path().join("p.csv")), Duration::from_secs(60));
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{flag} {value}: {}", stderr(&o));
    }
}
