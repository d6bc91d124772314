//! Arbitrary bytes as a scenario CSV (see `checks::scenario_file`): the
//! first byte picks the file, the rest is its content. One file an
//! execution, not all seven: building a CSV reader dominates the time.
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Some((&pick, rest)) = data.split_first() {
        checks::scenario_file(checks::FILES[pick as usize % checks::FILES.len()], rest);
    }
});
