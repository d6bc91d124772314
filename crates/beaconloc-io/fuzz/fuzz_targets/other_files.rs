//! Arbitrary bytes as the scenario files read by path (see `checks::other_file`).
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    checks::other_file(data);
});
