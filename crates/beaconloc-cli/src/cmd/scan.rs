//! `beaconloc scan`: a live table of the beacons in range.

use std::collections::{BTreeMap, VecDeque};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;

use beaconloc::rssi::filter::{FilterSpec, RssiFilter};
use beaconloc::{Beacon, PathLossModel};
use beaconloc_adv::{Frame, ReferenceDistance};
use beaconloc_ble::Scanner;

use super::common::usage;
use crate::live::{self, BeaconMap, ScanOpts};

#[derive(Debug, Args)]
pub struct ScanArgs {
    #[command(flatten)]
    pub scan: ScanOpts,
    /// beacons.csv: show its ids and use its models for the distance.
    #[arg(long)]
    pub beacons: Option<PathBuf>,
    /// RSSI filter for the filtered column (as `locate --filter`, one).
    #[arg(long, default_value = "ab")]
    pub filter: FilterSpec,
    /// Model for beacons without one (and frames without a reference RSSI): RSSI at 1 m, dBm.
    #[arg(long, default_value_t = PathLossModel::DEFAULT.rssi_at_1m_dbm, allow_hyphen_values = true)]
    pub rssi_at_1m: f64,
    /// Path-loss exponent of that model.
    #[arg(long, visible_alias = "exponent", default_value_t = PathLossModel::DEFAULT.path_loss_exponent)]
    pub path_loss_exponent: f64,
    /// Redraw every this many seconds.
    #[arg(long, default_value_t = 1.0)]
    pub interval: f64,
    /// Also list senders without a known beacon frame.
    #[arg(long)]
    pub all: bool,
}

struct Row {
    label: String,
    format: String,
    raw_dbm: i16,
    filter: Box<dyn RssiFilter>,
    model: PathLossModel,
    recent: VecDeque<Instant>,
    last: Instant,
}

/// Packets per second over this window.
const RATE_WINDOW: Duration = Duration::from_secs(2);

/// The model for a sender: its beacons.csv model, else the frame's own
/// reference RSSI (iBeacon / AltBeacon at 1 m; Eddystone at 0 m, which is
/// 41 dB above 1 m per the Eddystone specification), else the default.
fn model_for(frame: Option<&Frame>, beacon: Option<&Beacon>, default: PathLossModel) -> PathLossModel {
    if let Some(m) = beacon.and_then(|b| b.model) {
        return m;
    }
    match frame.and_then(Frame::reference_rssi) {
        Some((r, ReferenceDistance::OneMetre)) => PathLossModel { rssi_at_1m_dbm: f64::from(r), ..default },
        Some((r, ReferenceDistance::ZeroMetres)) => PathLossModel { rssi_at_1m_dbm: f64::from(r) - 41.0, ..default },
        None => default,
    }
}

fn table(rows: &BTreeMap<String, Row>, now: Instant) -> String {
    let mut s = format!(
        "{:<24} {:<14} {:>8} {:>9} {:>8} {:>9} {:>10}\n",
        "beacon", "format", "raw dBm", "filt dBm", "dist m", "packets/s", "last seen"
    );
    for r in rows.values() {
        let filt = r.filter.value();
        let dist = filt.map(|f| r.model.range_for(f));
        let rate = r.recent.iter().filter(|t| now.duration_since(**t) <= RATE_WINDOW).count() as f64 / RATE_WINDOW.as_secs_f64();
        s.push_str(&format!(
            "{:<24} {:<14} {:>8} {:>9} {:>8} {:>9.1} {:>8.1} s\n",
            r.label,
            r.format,
            r.raw_dbm,
            filt.map(|f| format!("{f:.1}")).unwrap_or_else(|| "-".into()),
            dist.map(|d| format!("{d:.2}")).unwrap_or_else(|| "-".into()),
            rate,
            now.duration_since(r.last).as_secs_f64()
        ));
    }
    if rows.is_empty() {
        s.push_str("(no beacons heard yet)\n");
    }
    s
}

/// Runs `beaconloc scan`.
pub fn run(a: ScanArgs) -> Result<()> {
    let cfg = a.scan.config(a.all)?;
    let spec = a.filter;
    let default = PathLossModel::new(a.rssi_at_1m, a.path_loss_exponent).map_err(|e| usage(format!("--rssi-at-1m / --path-loss-exponent: {e}")))?;
    if !(a.interval.is_finite() && a.interval > 0.0) {
        return Err(usage(format!("--interval {} must be > 0", a.interval)));
    }
    let beacons = match &a.beacons {
        Some(p) => beaconloc_io::read_beacons(p).with_context(|| format!("reading {}", p.display()))?,
        None => Vec::new(),
    };
    let map = BeaconMap::new(&beacons);
    let tty = std::io::stdout().is_terminal();
    let rt = live::runtime()?;
    rt.block_on(async {
        let mut scanner = Scanner::start(cfg).await.context("starting the BLE scanner")?;
        let mut rows: BTreeMap<String, Row> = BTreeMap::new();
        let mut redraw = tokio::time::interval(Duration::from_secs_f64(a.interval));
        let deadline = a.scan.deadline();
        tokio::pin!(deadline);
        let ctrl_c = tokio::signal::ctrl_c();
        tokio::pin!(ctrl_c);
        let t0 = Instant::now();
        loop {
            tokio::select! {
                e = scanner.next_event() => {
                    let Some(e) = e else { break };
                    let Some(adv) = live::report_event(e) else { continue };
                    let now = Instant::now();
                    let beacon = map.index(&adv).map(|i| &beacons[i]);
                    let label = match beacon {
                        Some(b) => b.id.0.clone(),
                        None => adv.frame.as_ref().and_then(Frame::beacon_key).filter(|k| k.len() <= 24).unwrap_or_else(|| adv.address.clone()),
                    };
                    let row = match rows.entry(adv.address.clone()) {
                        std::collections::btree_map::Entry::Occupied(o) => o.into_mut(),
                        std::collections::btree_map::Entry::Vacant(v) => v.insert(Row {
                            label,
                            format: adv.frame.map(|f| f.format().name().to_string()).unwrap_or_else(|| "-".into()),
                            raw_dbm: adv.rssi_dbm,
                            filter: spec.build().map_err(|e| usage(e.to_string()))?,
                            model: model_for(adv.frame.as_ref(), beacon, default),
                            recent: VecDeque::new(),
                            last: now,
                        }),
                    };
                    row.raw_dbm = adv.rssi_dbm;
                    row.filter.update(now.duration_since(t0).as_secs_f64(), f64::from(adv.rssi_dbm));
                    row.last = now;
                    row.recent.push_back(now);
                    while row.recent.front().is_some_and(|t| now.duration_since(*t) > RATE_WINDOW) {
                        row.recent.pop_front();
                    }
                }
                _ = redraw.tick() => {
                    let text = table(&rows, Instant::now());
                    let mut out = std::io::stdout().lock();
                    if tty {
                        write!(out, "\x1b[H\x1b[2J{text}")?;
                    } else {
                        writeln!(out, "{text}")?;
                    }
                    out.flush()?;
                }
                () = &mut deadline => break,
                _ = &mut ctrl_c => break,
            }
        }
        let st = scanner.stats();
        eprintln!("{} advertisements received, {} shown, {} filtered out, {} undecodable", st.received, st.delivered, st.filtered_out, st.undecodable);
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use beaconloc_adv::{EddystoneUid, IBeacon, LocationTag};

    #[test]
    fn distance_model_prefers_beacons_csv_then_the_frame() {
        let d = PathLossModel::DEFAULT;
        let ib = Frame::IBeacon(IBeacon { flags: None, uuid: [0; 16], major: 0, minor: 0, measured_power_dbm: -65 });
        assert_eq!(model_for(Some(&ib), None, d).rssi_at_1m_dbm, -65.0);
        let ed = Frame::EddystoneUid(EddystoneUid { flags: None, tx_power_0m_dbm: -20, namespace: [0; 10], instance: [0; 6], reserved: None });
        assert_eq!(model_for(Some(&ed), None, d).rssi_at_1m_dbm, -61.0);
        let tag = Frame::LocationTag(LocationTag::new(1, [0; 6]));
        assert_eq!(model_for(Some(&tag), None, d), d);
        let b = Beacon { model: Some(PathLossModel { rssi_at_1m_dbm: -50.0, path_loss_exponent: 3.0 }), ..Beacon::new("x", 0.0, 0.0) };
        assert_eq!(model_for(Some(&ib), Some(&b), d).path_loss_exponent, 3.0);
    }
}
