//! `beaconloc record DIR`: append live advertisements to a scenario folder.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{bail, Context, Result};
use clap::Args;

use beaconloc_ble::Scanner;

use crate::live::{self, BeaconMap, ScanOpts};

#[derive(Debug, Args)]
pub struct RecordArgs {
    /// Scenario folder: created if missing; rssi.csv and advertisements.jsonl
    /// in it are appended to, never overwritten.
    pub dir: PathBuf,
    /// beacons.csv mapping advertisements to beacon ids (default:
    /// DIR/beacons.csv; copied into DIR when DIR has none).
    #[arg(long)]
    pub beacons: Option<PathBuf>,
    #[command(flatten)]
    pub scan: ScanOpts,
}

/// rssi.csv's columns, in dataset-format.md's order.
const RSSI_HEADER: &str = "t,beacon,rssi";
/// The raw advertisement log, one JSON object a line.
pub const ADV_LOG: &str = "advertisements.jsonl";

/// Opens `path` for appending; writes `header` when the file is new or
/// empty, and refuses a file whose header differs (it is someone else's).
fn append_csv(path: &Path, header: &str) -> Result<BufWriter<File>> {
    let existing = path.exists() && std::fs::metadata(path).map(|m| m.len() > 0).unwrap_or(false);
    if existing {
        let mut first = String::new();
        BufReader::new(File::open(path).with_context(|| format!("opening {}", path.display()))?)
            .read_line(&mut first)
            .with_context(|| format!("reading {}", path.display()))?;
        let cols: Vec<&str> = first.trim().split(',').map(str::trim).collect();
        if cols != header.split(',').collect::<Vec<_>>() {
            bail!("{}: header `{}` is not `{header}`; refusing to append to it", path.display(), first.trim());
        }
    }
    let f = OpenOptions::new().create(true).append(true).open(path).with_context(|| format!("opening {} for appending", path.display()))?;
    let mut w = BufWriter::new(f);
    if !existing {
        writeln!(w, "{header}").with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(w)
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Runs `beaconloc record`.
pub fn run(a: RecordArgs) -> Result<()> {
    let cfg = a.scan.config(true)?;
    std::fs::create_dir_all(&a.dir).with_context(|| format!("creating {}", a.dir.display()))?;
    let in_dir = a.dir.join("beacons.csv");
    let source = match (&a.beacons, in_dir.exists()) {
        (Some(b), false) => {
            std::fs::copy(b, &in_dir).with_context(|| format!("copying {} to {}", b.display(), in_dir.display()))?;
            Some(b.clone())
        }
        (Some(b), true) => Some(b.clone()),
        (None, true) => Some(in_dir.clone()),
        (None, false) => None,
    };
    let beacons = match &source {
        Some(p) => beaconloc_io::read_beacons(p).with_context(|| format!("reading {}", p.display()))?,
        None => {
            eprintln!("no beacons.csv in {} and no --beacons: every advertisement goes to {ADV_LOG} only", a.dir.display());
            Vec::new()
        }
    };
    let map = BeaconMap::new(&beacons);
    let rssi_path = a.dir.join("rssi.csv");
    let log_path = a.dir.join(ADV_LOG);
    let mut rssi = append_csv(&rssi_path, RSSI_HEADER)?;
    let mut log = BufWriter::new(
        OpenOptions::new().create(true).append(true).open(&log_path).with_context(|| format!("opening {}", log_path.display()))?,
    );
    let (mut rows, mut unknown) = (0u64, 0u64);
    let rt = live::runtime()?;
    let r: Result<()> = rt.block_on(async {
        let mut scanner = Scanner::start(cfg).await.context("starting the BLE scanner")?;
        eprintln!("recording into {} (t = Unix time, s)", a.dir.display());
        // At most a second of data is lost if the process dies.
        let mut flush = tokio::time::interval(Duration::from_secs(1));
        let deadline = a.scan.deadline();
        tokio::pin!(deadline);
        let ctrl_c = tokio::signal::ctrl_c();
        tokio::pin!(ctrl_c);
        loop {
            tokio::select! {
                e = scanner.next_event() => {
                    let Some(e) = e else { break };
                    let Some(adv) = live::report_event(e) else { continue };
                    let t = adv.unix_time_s;
                    let beacon = map.index(&adv).map(|i| beacons[i].id.0.as_str());
                    match beacon {
                        Some(id) => {
                            writeln!(rssi, "{},{},{}", beaconloc_io::format_f64(t), csv_field(id), adv.rssi_dbm)
                                .with_context(|| format!("writing {}", rssi_path.display()))?;
                            rows += 1;
                        }
                        None => unknown += 1,
                    }
                    writeln!(log, "{}", live::advertisement_json(&adv, t, beacon)).with_context(|| format!("writing {}", log_path.display()))?;
                }
                _ = flush.tick() => {
                    rssi.flush().with_context(|| format!("writing {}", rssi_path.display()))?;
                    log.flush().with_context(|| format!("writing {}", log_path.display()))?;
                }
                () = &mut deadline => break,
                _ = &mut ctrl_c => break,
            }
        }
        Ok(())
    });
    rssi.flush().with_context(|| format!("writing {}", rssi_path.display()))?;
    log.flush().with_context(|| format!("writing {}", log_path.display()))?;
    r?;
    eprintln!("{rows} rows appended to {}; {unknown} advertisements of unknown senders logged in {} only", rssi_path.display(), log_path.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn append_keeps_existing_rows_and_refuses_foreign_header() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("rssi.csv");
        std::fs::write(&p, "t,beacon,rssi\n1,A,-60\n").unwrap();
        {
            let mut w = append_csv(&p, RSSI_HEADER).unwrap();
            writeln!(w, "2,A,-61").unwrap();
        }
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "t,beacon,rssi\n1,A,-60\n2,A,-61\n");
        std::fs::write(&p, "x,y\n").unwrap();
        assert!(append_csv(&p, RSSI_HEADER).is_err());
        let fresh = d.path().join("new.csv");
        drop(append_csv(&fresh, RSSI_HEADER).unwrap());
        assert_eq!(std::fs::read_to_string(&fresh).unwrap(), "t,beacon,rssi\n");
    }
}
