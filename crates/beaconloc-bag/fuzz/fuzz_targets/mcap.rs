//! Arbitrary bytes as an MCAP file (see `checks::mcap`).
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::mcap(data));
