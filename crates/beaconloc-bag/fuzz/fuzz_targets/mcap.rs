//! Arbitrary bytes as an MCAP file, with CRC checks on and off: nothing
//! may panic, abort or allocate without bound (the reader bounds every
//! length), and with CRCs on a bag either reads or is an error.
#![no_main]

use std::path::Path;

use beaconloc_bag::read::{Bag, ReadOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let name = Path::new("fuzz.mcap");
    for check_crc in [true, false] {
        if let Ok(bag) = Bag::from_mcap_bytes(data, name, ReadOptions { check_crc }) {
            assert!(bag.messages.windows(2).all(|w| w[0].log_time_ns <= w[1].log_time_ns));
        }
    }
});
