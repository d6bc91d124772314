//! Arbitrary bytes as a ROS 1 bag (see `checks::ros1`).
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::ros1(data));
