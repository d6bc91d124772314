//! `beaconloc record DIR`: append live advertisements to a scenario folder.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Read, Write};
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

/// An append-only file written in whole lines: lines gather in memory and
/// go to the file in one `write` call at each flush, so a process killed
/// (even by SIGKILL) leaves the file ending at a line's end, with at most
/// the lines since the last flush lost.
struct LineFile {
    file: File,
    path: PathBuf,
    buf: Vec<u8>,
}

/// Lines held before an early flush (bounds memory under a flood).
const LINE_BUFFER_BYTES: usize = 1 << 20;

impl LineFile {
    /// Appends `line` and a newline (flushed early when the buffer is full).
    fn line(&mut self, line: std::fmt::Arguments<'_>) -> Result<()> {
        self.buf.write_fmt(line).expect("writing to memory");
        self.buf.push(b'\n');
        if self.buf.len() >= LINE_BUFFER_BYTES {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<()> {
        if !self.buf.is_empty() {
            self.file.write_all(&self.buf).with_context(|| format!("writing {}", self.path.display()))?;
            self.buf.clear();
        }
        Ok(())
    }
}

/// Opens `path` for appending in whole lines. A file whose last line has no
/// newline (a recorder cut off mid-write by a crash or power loss) has that
/// fragment moved to `PATH.torn` (appended, never lost) and cut from the
/// file, which then ends at a line's end again.
fn open_lines(path: &Path) -> Result<LineFile> {
    let mut file = OpenOptions::new().create(true).read(true).append(true).open(path).with_context(|| format!("opening {} for appending", path.display()))?;
    let len = file.metadata().with_context(|| format!("reading {}", path.display()))?.len();
    if len > 0 {
        use std::io::{Seek, SeekFrom};
        // The fragment after the last newline, at most one line's worth back.
        let back = len.min(64 << 10);
        let mut tail = vec![0u8; back as usize];
        file.seek(SeekFrom::Start(len - back)).and_then(|_| file.read_exact(&mut tail)).with_context(|| format!("reading {}", path.display()))?;
        if tail.last() != Some(&b'\n') {
            let keep = match tail.iter().rposition(|&c| c == b'\n') {
                Some(i) => len - back + i as u64 + 1,
                None if back == len => 0,
                None => bail!("{}: its last line is longer than 64 KiB and has no end; not a file this command wrote", path.display()),
            };
            let fragment = &tail[(keep - (len - back)) as usize..];
            let torn = PathBuf::from(format!("{}.torn", path.display()));
            let mut t = OpenOptions::new().create(true).append(true).open(&torn).with_context(|| format!("opening {}", torn.display()))?;
            t.write_all(fragment).and_then(|_| t.write_all(b"\n")).with_context(|| format!("writing {}", torn.display()))?;
            file.set_len(keep).with_context(|| format!("cutting the incomplete last line of {}", path.display()))?;
            eprintln!(
                "{}: its last line ({} bytes) was incomplete (a recording cut off); moved to {} and cut",
                path.display(),
                fragment.len(),
                torn.display()
            );
        }
    }
    Ok(LineFile { file, path: path.to_path_buf(), buf: Vec::new() })
}

/// Opens `path` for appending; writes `header` when the file is new or
/// empty, and refuses a file whose header differs (it is someone else's).
fn append_csv(path: &Path, header: &str) -> Result<LineFile> {
    // First cut a torn last line (which may be a torn header).
    let mut w = open_lines(path)?;
    let existing = w.file.metadata().with_context(|| format!("reading {}", path.display()))?.len() > 0;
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
    if !existing {
        w.line(format_args!("{header}"))?;
        w.flush()?;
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
    let mut log = open_lines(&log_path)?;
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
                            rssi.line(format_args!("{},{},{}", beaconloc_io::format_f64(t), csv_field(id), adv.rssi_dbm))?;
                            rows += 1;
                        }
                        None => unknown += 1,
                    }
                    log.line(format_args!("{}", live::advertisement_json(&adv, t, beacon)))?;
                }
                _ = flush.tick() => {
                    rssi.flush()?;
                    log.flush()?;
                }
                () = &mut deadline => break,
                _ = &mut ctrl_c => break,
            }
        }
        Ok(())
    });
    rssi.flush()?;
    log.flush()?;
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
            w.line(format_args!("2,A,-61")).unwrap();
            w.flush().unwrap();
        }
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "t,beacon,rssi\n1,A,-60\n2,A,-61\n");
        std::fs::write(&p, "x,y\n").unwrap();
        assert!(append_csv(&p, RSSI_HEADER).is_err());
        let fresh = d.path().join("new.csv");
        drop(append_csv(&fresh, RSSI_HEADER).unwrap());
        assert_eq!(std::fs::read_to_string(&fresh).unwrap(), "t,beacon,rssi\n");
    }

    #[test]
    fn a_torn_last_line_is_moved_aside_and_lines_resume_whole() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("rssi.csv");
        std::fs::write(&p, "t,beacon,rssi\n1,A,-60\n2,A,-6").unwrap();
        let mut w = append_csv(&p, RSSI_HEADER).unwrap();
        w.line(format_args!("3,A,-62")).unwrap();
        w.flush().unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "t,beacon,rssi\n1,A,-60\n3,A,-62\n");
        assert_eq!(std::fs::read_to_string(d.path().join("rssi.csv.torn")).unwrap(), "2,A,-6\n");
        // A file that is one torn line (the header cut mid-write) starts over.
        let q = d.path().join("new.jsonl");
        std::fs::write(&q, "{\"t\":1").unwrap();
        drop(open_lines(&q).unwrap());
        assert_eq!(std::fs::read_to_string(&q).unwrap(), "");
    }
}
