//! Arbitrary text as a simulator configuration: an error naming the file
//! or a configuration that validates, never a panic (a configuration that
//! reads is bounded in size by `SimConfig::validate`).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(f) = beaconloc_io::parse_sim_config(text, Path::new("fuzz.yaml")) {
            assert!(f.config.validate().is_ok());
        }
    }
});
