//! Arbitrary bytes as a map YAML and its image (see `checks::map`).
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::map(data));
