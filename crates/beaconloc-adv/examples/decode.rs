//! Advertisements from the air, decoded: an iBeacon and an Eddystone-UID
//! payload as a BLE scanner hands them over (AD structures: length, type,
//! data), and a truncated one, which is an error naming the byte at fault.
//!
//! Run with `cargo run --release -p beaconloc-adv --example decode`.

use beaconloc_adv::Frame;

fn main() {
    let ibeacon: &[u8] = &[
        0x02, 0x01, 0x06, // flags: LE general discoverable, no BR/EDR
        0x1A, 0xFF, 0x4C, 0x00, 0x02, 0x15, // manufacturer data: Apple, iBeacon, 21 bytes
        0xE2, 0xC5, 0x6D, 0xB5, 0xDF, 0xFB, 0x48, 0xD2, 0xB0, 0x60, 0xD0, 0xF5, 0xA7, 0x10, 0x96, 0xE0, // UUID
        0x00, 0x01, 0x00, 0x2A, // major 1, minor 42
        0xC5, // measured power at 1 m: -59 dBm
    ];
    let eddystone: &[u8] = &[
        0x02, 0x01, 0x06, // flags
        0x03, 0x03, 0xAA, 0xFE, // 16-bit service UUIDs: Eddystone
        0x17, 0x16, 0xAA, 0xFE, 0x00, 0xEB, // service data: Eddystone-UID, TX power at 0 m -21 dBm
        0x8B, 0x0C, 0xA7, 0x50, 0xE7, 0xA4, 0x7E, 0x21, 0x4B, 0x1C, // namespace
        0x00, 0x00, 0x00, 0x00, 0x00, 0x07, // instance
        0x00, 0x00, // reserved
    ];
    for (what, bytes) in [("iBeacon", ibeacon), ("Eddystone-UID", eddystone), ("truncated iBeacon", &ibeacon[..20])] {
        match Frame::decode(bytes) {
            Ok(Some(f)) => println!(
                "{what}: {} {} reference {:?}",
                f.format().name(),
                f.beacon_key().unwrap_or_default(),
                f.reference_rssi()
            ),
            Ok(None) => println!("{what}: no beacon frame"),
            Err(e) => println!("{what}: error: {e}"),
        }
    }
}
