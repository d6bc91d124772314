//! From BlueZ's view of an advertisement to an `rssi.csv` row, without
//! BlueZ: the properties bluetoothd reports for a device (name,
//! manufacturer data, service data, RSSI) are decoded into a beacon frame
//! with the crate's pure API, passed through the thesis's filter (locationTAG
//! frames of group 42 only, section 4.2.1), and written as the scenario
//! format's `t,beacon,rssi` rows.
//!
//! Run with `cargo run --release -p beaconloc-ble --example rssi_rows`.

use std::collections::HashMap;

use beaconloc_adv::{Frame, IBeacon, LocationTag};
use beaconloc_ble::event::advertising_data;
use beaconloc_ble::BeaconFilter;

fn main() {
    let filter = BeaconFilter { group_ids: vec![42], ..BeaconFilter::default() };
    let tag = |group, id| Frame::LocationTag(LocationTag::new(group, id));
    let ibeacon = Frame::IBeacon(IBeacon { flags: None, uuid: [0xE2; 16], major: 1, minor: 2, measured_power_dbm: -59 });
    // (time s, name, frame, RSSI dBm) as a scan would deliver them.
    let heard = [
        (0.12, Some("locationTAG"), tag(42, [0xC4, 0x7C, 0x8D, 0x6A, 0x12, 0x34]), -71),
        (0.15, None, ibeacon, -64),
        (0.31, Some("locationTAG"), tag(7, [0xC4, 0x7C, 0x8D, 0x6A, 0x00, 0x01]), -80),
        (0.42, Some("locationTAG"), tag(42, [0xC4, 0x7C, 0x8D, 0x6A, 0x12, 0x35]), -77),
    ];
    println!("t,beacon,rssi");
    for (t_s, name, frame, rssi_dbm) in heard {
        // BlueZ hands over the payload as properties, not raw bytes.
        let manufacturer: HashMap<u16, Vec<u8>> =
            frame.company_id().zip(frame.manufacturer_payload()).into_iter().collect();
        let ad = advertising_data(name, &manufacturer, &HashMap::new());
        let companies: Vec<u16> = ad.manufacturer.iter().map(|m| m.0).collect();
        match Frame::from_advertising_data(&ad) {
            Ok(Some(f)) if filter.accepts(Some(&f), &companies) => {
                println!("{t_s},{},{rssi_dbm}", f.beacon_key().unwrap_or_default());
            }
            Ok(f) => eprintln!("{t_s}: filtered out ({})", f.map_or("no beacon frame", |f| f.format().name())),
            Err(e) => eprintln!("{t_s}: does not decode: {e}"),
        }
    }
}
