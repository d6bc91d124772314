//! Arbitrary bytes as a rosbag2 metadata.yaml (see `checks::rosbag2_metadata`).
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::rosbag2_metadata(data));
