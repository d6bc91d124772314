//! Arbitrary bytes as each scenario CSV (see `checks::scenario_file`).
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    for name in checks::FILES {
        checks::scenario_file(name, data);
    }
});
