//! What `scan`, `record` and `run --live` share: the scanner flags, mapping
//! advertisements onto beacons.csv, the clock, and JSON for advertisements.

use std::time::{Duration, SystemTime};

use anyhow::Result;
use clap::Args;

use beaconloc::Beacon;
use beaconloc_adv::{Format, Frame};
use beaconloc_ble::{Advertisement, BeaconFilter, ScanConfig, ScanEvent, ScanMode};

use crate::cmd::common::usage;

/// Scanner flags shared by `scan`, `record` and `run --live`.
#[derive(Debug, Args, Clone)]
pub struct ScanOpts {
    /// Bluetooth adapter (default: hci0, else BlueZ's first).
    #[arg(long)]
    pub adapter: Option<String>,
    /// Passive scanning through BlueZ's advertisement-monitor API (needs
    /// bluetoothd -E / Experimental = true) instead of active discovery.
    #[arg(long)]
    pub passive: bool,
    /// Keep only manufacturer data of these company ids, comma separated
    /// (0xFFFF or 65535; the thesis's beacons use 0xFFFF).
    #[arg(long, value_name = "ID,..")]
    pub company: Option<String>,
    /// Keep only locationTAG frames of these group ids, comma separated.
    #[arg(long, value_name = "ID,..")]
    pub group_id: Option<String>,
    /// Keep only these formats, comma separated: locationtag, ibeacon,
    /// altbeacon, eddystone-uid, eddystone-tlm.
    #[arg(long, value_name = "FORMAT,..")]
    pub format: Option<String>,
    /// Do not power the adapter on when it is off.
    #[arg(long)]
    pub no_power_on: bool,
    /// Stop after this many seconds (default: until Ctrl-C).
    #[arg(long)]
    pub duration: Option<f64>,
}

fn parse_int(flag: &str, s: &str) -> Result<u64> {
    let s = s.trim();
    let r = match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        Some(h) => u64::from_str_radix(h, 16),
        None => s.parse(),
    };
    r.map_err(|e| usage(format!("--{flag} `{s}`: {e}")))
}

fn list<T>(flag: &str, s: &Option<String>, f: impl Fn(&str) -> Result<T>) -> Result<Vec<T>> {
    match s {
        None => Ok(Vec::new()),
        Some(s) => s.split(',').filter(|p| !p.trim().is_empty()).map(|p| f(p.trim())).collect::<Result<_>>().map_err(|e| e.context(format!("--{flag}"))),
    }
}

impl ScanOpts {
    /// The validated scanner configuration; `include_unknown` delivers
    /// advertisements without a known frame too.
    pub fn config(&self, include_unknown: bool) -> Result<ScanConfig> {
        let company_ids = list("company", &self.company, |p| {
            let v = parse_int("company", p)?;
            u16::try_from(v).map_err(|_| usage(format!("--company {p}: a company id is 16 bits")))
        })?;
        let group_ids = list("group-id", &self.group_id, |p| {
            let v = parse_int("group-id", p)?;
            u32::try_from(v).map_err(|_| usage(format!("--group-id {p}: a group id is 32 bits")))
        })?;
        let formats = list("format", &self.format, |p| p.parse::<Format>().map_err(|e| usage(e.to_string())))?;
        if let Some(d) = self.duration {
            if !(d.is_finite() && d > 0.0) {
                return Err(usage(format!("--duration {d} must be > 0")));
            }
        }
        Ok(ScanConfig {
            adapter: self.adapter.clone(),
            mode: if self.passive { ScanMode::Passive } else { ScanMode::Active },
            filter: BeaconFilter { company_ids, group_ids, formats, include_unknown },
            power_on: !self.no_power_on,
            ..ScanConfig::default()
        })
    }

    /// The `--duration` as a deadline future (pending forever without one).
    pub async fn deadline(&self) {
        match self.duration {
            Some(d) => tokio::time::sleep(Duration::from_secs_f64(d)).await,
            None => std::future::pending().await,
        }
    }
}

/// Maps advertisements onto the beacons of a beacons.csv: a beacon whose
/// `id` equals (ignoring case) the frame's id (locationTAG tag id, iBeacon
/// `UUID/major/minor`, AltBeacon id, Eddystone `namespace/instance`) or the
/// sender's address.
#[derive(Debug, Clone)]
pub struct BeaconMap {
    ids: Vec<String>,
}

impl BeaconMap {
    /// For these beacons.
    pub fn new(beacons: &[Beacon]) -> Self {
        BeaconMap { ids: beacons.iter().map(|b| b.id.0.to_ascii_uppercase()).collect() }
    }

    /// The beacon index of this advertisement.
    pub fn index(&self, a: &Advertisement) -> Option<usize> {
        let by = |k: &str| self.ids.iter().position(|id| *id == k.to_ascii_uppercase());
        a.frame.as_ref().and_then(Frame::beacon_key).and_then(|k| by(&k)).or_else(|| by(&a.address))
    }
}

/// Time stamps for live samples: `(unix_time - origin) * scale` seconds.
/// `scale` > 1 only makes sense for a time-compressed replay through a
/// mocked BlueZ (tests), where the localizer must see recorded time.
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    /// Unix time of t = 0.
    pub origin_unix_s: f64,
    /// Seconds of data per wall-clock second.
    pub scale: f64,
}

impl Clock {
    /// A clock with t = 0 now.
    pub fn starting_now(scale: f64) -> Self {
        Clock { origin_unix_s: unix_now(), scale }
    }

    /// Data time of a wall-clock instant.
    pub fn t_s(&self, unix_s: f64) -> f64 {
        (unix_s - self.origin_unix_s) * self.scale
    }

    /// Data time now.
    pub fn now(&self) -> f64 {
        self.t_s(unix_now())
    }
}

/// Seconds since the Unix epoch.
pub fn unix_now() -> f64 {
    SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// One advertisement as a JSON object (the raw log of `record`).
pub fn advertisement_json(a: &Advertisement, t_s: f64, beacon: Option<&str>) -> serde_json::Value {
    let manufacturer: serde_json::Map<String, serde_json::Value> =
        a.manufacturer_data.iter().map(|(k, v)| (format!("0x{k:04x}"), serde_json::Value::String(hex(v)))).collect();
    let service: serde_json::Map<String, serde_json::Value> =
        a.service_data.iter().map(|(k, v)| (k.clone(), serde_json::Value::String(hex(v)))).collect();
    serde_json::json!({
        "t": t_s,
        "unix_time": a.unix_time_s,
        "adapter": a.adapter,
        "address": a.address,
        "rssi": a.rssi_dbm,
        "tx_power": a.tx_power_dbm,
        "name": a.name,
        "beacon": beacon,
        "format": a.frame.map(|f| f.format().name()),
        "frame_id": a.frame.as_ref().and_then(Frame::beacon_key),
        "group_id": a.frame.as_ref().and_then(Frame::group_id),
        "reference_rssi": a.frame.as_ref().and_then(Frame::reference_rssi).map(|r| r.0),
        "decode_error": a.decode_error.as_ref().map(|e| e.to_string()),
        "manufacturer_data": manufacturer,
        "service_data": service,
    })
}

/// Prints the scanner's non-advertisement events to stderr; returns the
/// advertisement, if that is what it was.
pub fn report_event(e: ScanEvent) -> Option<Box<Advertisement>> {
    match e {
        ScanEvent::Advertisement(a) => return Some(a),
        ScanEvent::Scanning { adapter, address, mode } => {
            eprintln!("scanning on {adapter} ({address}), {}", if mode == ScanMode::Active { "active LE discovery, duplicate data on" } else { "passive (advertisement monitor)" })
        }
        ScanEvent::AdapterLost { adapter, reason } => eprintln!("adapter {adapter} lost: {reason}; reconnecting"),
        ScanEvent::Retrying { attempt, delay, error } => eprintln!("reconnect attempt {attempt} failed: {error}; next in {:.1} s", delay.as_secs_f64()),
        ScanEvent::AdapterBack { adapter, after } => eprintln!("adapter {adapter} back after {:.1} s", after.as_secs_f64()),
        ScanEvent::DeviceTracked { .. } | ScanEvent::DeviceLost { .. } => {}
        _ => {}
    }
    None
}

/// A tokio runtime for the BLE commands (bluer runs on tokio).
pub fn runtime() -> Result<tokio::runtime::Runtime> {
    Ok(tokio::runtime::Builder::new_current_thread().enable_all().build()?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use beaconloc_adv::LocationTag;

    fn adv(address: &str, frame: Option<Frame>) -> Advertisement {
        Advertisement {
            t_s: 0.0,
            unix_time_s: 0.0,
            adapter: "hci0".into(),
            address: address.into(),
            rssi_dbm: -60,
            tx_power_dbm: None,
            name: None,
            frame,
            telemetry: None,
            decode_error: None,
            manufacturer_data: vec![],
            service_data: vec![],
        }
    }

    #[test]
    fn beacons_map_by_tag_id_then_address_ignoring_case() {
        let map = BeaconMap::new(&[Beacon::new("c4:7c:8d:6a:12:34", 0.0, 0.0), Beacon::new("AA:BB:CC:DD:EE:FF", 1.0, 0.0)]);
        let tag = Frame::LocationTag(LocationTag::new(1, [0xC4, 0x7C, 0x8D, 0x6A, 0x12, 0x34]));
        assert_eq!(map.index(&adv("11:11:11:11:11:11", Some(tag))), Some(0));
        assert_eq!(map.index(&adv("aa:bb:cc:dd:ee:ff", None)), Some(1));
        assert_eq!(map.index(&adv("11:11:11:11:11:11", None)), None);
    }

    #[test]
    fn scan_flags_parse_and_reject() {
        let o = ScanOpts { adapter: None, passive: true, company: Some("0xFFFF,76".into()), group_id: Some("7".into()), format: Some("locationtag".into()), no_power_on: false, duration: None };
        let c = o.config(false).unwrap();
        assert_eq!(c.filter.company_ids, vec![0xFFFF, 76]);
        assert_eq!(c.filter.group_ids, vec![7]);
        assert_eq!(c.mode, ScanMode::Passive);
        let bad = ScanOpts { company: Some("0x10000".into()), ..o.clone() };
        assert!(bad.config(false).is_err());
        let bad = ScanOpts { format: Some("eddystone".into()), ..o };
        assert!(format!("{:#}", bad.config(false).unwrap_err()).contains("eddystone-uid"));
    }

    #[test]
    fn clock_scales_from_origin() {
        let c = Clock { origin_unix_s: 100.0, scale: 10.0 };
        assert_eq!(c.t_s(101.5), 15.0);
    }
}
