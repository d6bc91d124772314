//! Arbitrary text as a simulator configuration (see `checks::sim_config`).
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::sim_config(data));
