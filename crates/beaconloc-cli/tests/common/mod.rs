//! Helpers the end-to-end tests share: run the real `beaconloc` binary.
#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_beaconloc"))
}

/// Runs it and returns what it did, whatever the exit status.
pub fn run(cmd: &mut Command) -> Output {
    cmd.output().expect("run beaconloc")
}

/// Runs it, asserts success (printing both streams if not), returns stdout.
pub fn ok(cmd: &mut Command) -> String {
    let out = run(cmd);
    assert!(
        out.status.success(),
        "command failed ({:?}):\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// Runs it, asserts success (printing stderr if not), returns stderr: for
/// commands that report on stderr (convert, ros).
pub fn ok_stderr(cmd: &mut Command) -> String {
    let out = run(cmd);
    assert!(out.status.success(), "failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// `../shared` beside the checkout.
pub fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

/// The independent simulator's scenario (../shared/peers/example-scenario).
pub fn example() -> PathBuf {
    let p = shared().join("peers/example-scenario");
    assert!(p.join("beacons.csv").exists(), "{} is missing: the tests need ../shared beside the checkout", p.display());
    p
}

/// The Python with Cyclone DDS for the ROS 2 peer (`BEACONLOC_ROS_PYTHON`);
/// `None` (the test skips) when unset, except under CI=true, where it
/// must be set.
pub fn ros_python() -> Option<PathBuf> {
    match std::env::var_os("BEACONLOC_ROS_PYTHON") {
        Some(p) => Some(PathBuf::from(p)),
        None => {
            assert!(std::env::var("CI").as_deref() != Ok("true"), "CI=true but BEACONLOC_ROS_PYTHON is not set");
            eprintln!("skipped: BEACONLOC_ROS_PYTHON is not set (a venv with cyclonedds)");
            None
        }
    }
}
