//! `beaconloc run`: samples -> RSSI filter -> localizer -> poses, live from
//! the BLE scanner or replayed from a scenario folder, through one driver
//! (the core's streaming [`OnlineLocator`]).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{bail, Context, Result};
use clap::Args;
use tokio::sync::mpsc;

use beaconloc::pipeline::{resolve_models, Method};
use beaconloc::pipeline::merge::{merge, Event};
use beaconloc::pipeline::online::OnlineLocator;
use beaconloc::{Beacon, OdomSample, PathLossModel, PoseEstimate, RssiSample, Scenario};
use beaconloc_ble::Scanner;

use super::common::{self, usage, FilterList, Tuning};
use crate::live::{self, BeaconMap, Clock, ScanOpts};

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Localize live from the BLE scanner (needs --beacons).
    #[arg(long, conflicts_with = "replay", required_unless_present = "replay")]
    pub live: bool,
    /// Replay this scenario folder's rssi.csv (and odom.csv) through the
    /// same pipeline.
    #[arg(long, value_name = "SCENARIO")]
    pub replay: Option<PathBuf>,
    /// Replay speed: 1 (as recorded), N (N times faster) or max (as fast as
    /// possible; gives the same poses as `locate`).
    #[arg(long, default_value = "1")]
    pub speed: String,
    /// beacons.csv with positions and models (live: required; replay:
    /// default SCENARIO/beacons.csv). Live advertisements map onto its `id`s
    /// by frame id (locationTAG tag id) or sender address.
    #[arg(long)]
    pub beacons: Option<PathBuf>,
    /// One method: trilat (= trilat-gn), trilat-linear, trilat-gn,
    /// trilat-lm, trilat-lbfgs, knnK / wknnK (replay with fingerprints), pf.
    #[arg(long, default_value = "pf")]
    pub method: Method,
    /// With --replay and the particle filter: the measurement model, as
    /// `locate --radio-map` (`auto`: FOLDER/radiomap.csv, else a map fitted
    /// on the survey when it predicts held-out readings better; `off`: path
    /// loss; or a radiomap.csv file).
    #[arg(long, value_name = "auto|off|FILE", default_value = "auto")]
    pub radio_map: String,
    /// RSSI filter: recent, ma (= moving-average:5), maN, ab
    /// (= alpha-beta:0.35:0.02), alpha-beta:A:B, kalman, kalman:Q:R.
    #[arg(long, default_value = "ab")]
    pub filter: FilterList,
    /// poses.csv to write, a row per estimate, flushed as it comes.
    #[arg(long, default_value = "poses.csv")]
    pub out: PathBuf,
    #[command(flatten)]
    pub force: crate::cmd::common::ForceArg,
    /// Live: seconds of data per wall-clock second. Only for a
    /// time-compressed replay through a mocked BlueZ (tests): the localizer
    /// must see recorded time.
    #[arg(long, default_value_t = 1.0)]
    pub time_scale: f64,
    /// Live: Unix time of t = 0 (default: when scanning starts).
    #[arg(long)]
    pub time_origin: Option<f64>,
    /// Live: also write every sample fed to the localizer to this rssi.csv
    /// (`t,beacon,rssi`, t as the localizer saw it), so the run can be
    /// located again offline.
    #[arg(long, value_name = "FILE")]
    pub save_rssi: Option<PathBuf>,
    /// Live: wheel odometry as JSON lines, `{"t":UNIX_S,"x":M,"y":M,"theta":RAD}`
    /// (the cumulative pose in the odometry frame), from FILE (followed as
    /// it grows) or `-` (standard input), so the particle filter fuses it.
    /// Bad lines are skipped and counted.
    #[arg(long, value_name = "FILE|-", conflicts_with = "replay")]
    pub odom: Option<PathBuf>,
    #[command(flatten)]
    pub scan: ScanOpts,
    #[command(flatten)]
    pub tuning: Tuning,
}

/// What a source feeds the driver.
#[derive(Debug, Clone, Copy)]
pub enum Input {
    /// An RSSI sample.
    Rssi(RssiSample),
    /// A cumulative odometry pose.
    Odom(OdomSample),
    /// The source's clock reached this time.
    Clock(f64),
}

/// Writes each estimate as a JSON line to stdout and a row of poses.csv,
/// flushing both, so a crash loses nothing that was reported.
pub struct PoseSink {
    csv: BufWriter<File>,
    path: PathBuf,
    pub written: usize,
}

impl PoseSink {
    pub fn create(path: &Path, inputs: &[&Path], force: bool) -> Result<Self> {
        crate::cmd::common::check_out_file(path, inputs, force)?;
        let f = File::create(path).with_context(|| format!("creating {}", path.display()))?;
        let mut csv = BufWriter::new(f);
        writeln!(csv, "t,x,y,theta,method,var_x,var_y,cov_xy").with_context(|| format!("writing {}", path.display()))?;
        csv.flush()?;
        Ok(PoseSink { csv, path: path.to_path_buf(), written: 0 })
    }

    pub fn write(&mut self, p: &PoseEstimate) -> Result<()> {
        let f = beaconloc_io::format_f64;
        let opt = |v: Option<f64>| v.map(f).unwrap_or_default();
        let c = p.covariance;
        let method = if p.method.contains([',', '"', '\n']) { format!("\"{}\"", p.method.replace('"', "\"\"")) } else { p.method.clone() };
        writeln!(
            self.csv,
            "{},{},{},{},{},{},{},{}",
            f(p.t_s),
            f(p.x_m),
            f(p.y_m),
            opt(p.theta_rad),
            method,
            opt(c.map(|c| c.xx)),
            opt(c.map(|c| c.yy)),
            opt(c.map(|c| c.xy))
        )
        .and_then(|_| self.csv.flush())
        .with_context(|| format!("writing {}", self.path.display()))?;
        let json = serde_json::json!({
            "t": p.t_s, "x": p.x_m, "y": p.y_m, "theta": p.theta_rad, "method": p.method,
            "var_x": c.map(|c| c.xx), "var_y": c.map(|c| c.yy), "cov_xy": c.map(|c| c.xy),
        });
        let mut out = std::io::stdout().lock();
        writeln!(out, "{json}")?;
        out.flush()?;
        self.written += 1;
        Ok(())
    }
}

/// The one driver of both modes: every input goes into the localizer in
/// arrival order, every estimate out to the sink.
pub async fn drive(loc: &mut OnlineLocator, rx: &mut mpsc::Receiver<Input>, sink: &mut PoseSink) -> Result<()> {
    let mut out = Vec::new();
    while let Some(i) = rx.recv().await {
        match i {
            Input::Rssi(s) => loc.push_rssi(s, &mut out),
            Input::Odom(o) => loc.push_odom(o, &mut out),
            Input::Clock(t) => loc.advance(t, &mut out),
        }
        for p in out.drain(..) {
            sink.write(&p)?;
        }
    }
    Ok(())
}

/// A scenario's samples in the order `locate` feeds them
/// ([`beaconloc::pipeline::merge`]: RSSI at or before an odometry sample first), paced at `speed` x recorded time (`None`: as
/// fast as possible). Between samples the clock advances in 0.1 s steps of
/// wall time; it never passes the next sample, so the poses do not depend
/// on the speed.
pub async fn replay_source(s: &Scenario, speed: Option<f64>, tx: mpsc::Sender<Input>) {
    let items: Vec<Input> = merge(&s.rssi, &s.odom)
        .map(|e| match e {
            Event::Rssi(r) => Input::Rssi(r),
            Event::Odom(o) => Input::Odom(o),
        })
        .collect();
    let time = |i: &Input| match i {
        Input::Rssi(r) => r.t_s,
        Input::Odom(o) => o.t_s,
        Input::Clock(t) => *t,
    };
    let Some(t0) = items.first().map(time) else { return };
    let start = tokio::time::Instant::now();
    for item in items {
        if let Some(k) = speed {
            let t = time(&item);
            loop {
                let now = t0 + start.elapsed().as_secs_f64() * k;
                if now >= t {
                    break;
                }
                if tx.send(Input::Clock(now)).await.is_err() {
                    return;
                }
                tokio::time::sleep(Duration::from_secs_f64(((t - now) / k).min(0.1))).await;
            }
        }
        if tx.send(item).await.is_err() {
            return;
        }
    }
    if let Some(last) = s.rssi.last() {
        let _ = tx.send(Input::Clock(last.t_s)).await;
    }
}

/// How far behind the wall clock the live clock advances the localizer, s:
/// a fix waits this long for samples still on their way through D-Bus, so
/// it uses every sample received before its time.
const LIVE_LATENCY_S: f64 = 0.05;

/// What a live run received.
#[derive(Debug, Default, Clone, Copy)]
struct LiveCounts {
    known: u64,
    unknown: u64,
    odom: u64,
    odom_skipped: u64,
}

/// Skipped odometry lines reported one by one on stderr; the rest counted.
const ODOM_SKIPS_REPORTED: u64 = 5;

/// Live samples from the scanner: an advertisement of a known beacon
/// becomes an RSSI sample at its reception time; the clock ticks every
/// 0.1 s of wall time, [`LIVE_LATENCY_S`] behind. Odometry lines from
/// `odom` (see [`crate::odom_lines`]) go in as they arrive. Ends on Ctrl-C
/// or `--duration`. Samples go to `save` too, when given.
#[allow(clippy::too_many_arguments)]
async fn live_source(
    scanner: &mut Scanner,
    opts: &ScanOpts,
    map: &BeaconMap,
    ids: &[String],
    clock: Clock,
    tx: mpsc::Sender<Input>,
    mut save: Option<&mut BufWriter<File>>,
    mut odom: Option<mpsc::Receiver<crate::odom_lines::OdomMsg>>,
) -> Result<LiveCounts> {
    let mut c = LiveCounts::default();
    let mut tick = tokio::time::interval(Duration::from_millis(100));
    let deadline = opts.deadline();
    tokio::pin!(deadline);
    let ctrl_c = tokio::signal::ctrl_c();
    tokio::pin!(ctrl_c);
    loop {
        let input = tokio::select! {
            e = scanner.next_event() => match e {
                None => break,
                Some(e) => match live::report_event(e) {
                    None => continue,
                    Some(a) => match map.index(&a) {
                        Some(b) => {
                            c.known += 1;
                            let s = RssiSample { t_s: clock.t_s(a.unix_time_s), beacon: b, rssi_dbm: f64::from(a.rssi_dbm) };
                            if let Some(w) = save.as_mut() {
                                writeln!(w, "{},{},{}", beaconloc_io::format_f64(s.t_s), ids[b], a.rssi_dbm).context("writing --save-rssi")?;
                            }
                            Input::Rssi(s)
                        }
                        None => {
                            c.unknown += 1;
                            continue;
                        }
                    },
                },
            },
            m = async { odom.as_mut()?.recv().await }, if odom.is_some() => match m {
                None => {
                    eprintln!("odometry input ended after {} lines; localizing on without it", c.odom + c.odom_skipped);
                    odom = None;
                    continue;
                }
                Some(crate::odom_lines::OdomMsg::Skipped(line, why)) => {
                    c.odom_skipped += 1;
                    if c.odom_skipped <= ODOM_SKIPS_REPORTED {
                        eprintln!("--odom line {line}: skipped: {why}");
                    }
                    continue;
                }
                Some(crate::odom_lines::OdomMsg::Pose(p)) => {
                    c.odom += 1;
                    Input::Odom(OdomSample { t_s: clock.t_s(p.unix_s), pose_in_odom: beaconloc::Pose2::new(p.x_m, p.y_m, p.theta_rad) })
                }
            },
            _ = tick.tick() => {
                if let Some(w) = save.as_mut() {
                    w.flush().context("writing --save-rssi")?;
                }
                // The localizer's clock starts with the first call it gets;
                // before the first sample it must be the sample's, as offline.
                if c.known == 0 {
                    continue;
                }
                Input::Clock(clock.t_s(live::unix_now() - LIVE_LATENCY_S))
            }
            () = &mut deadline => break,
            _ = &mut ctrl_c => break,
        };
        if tx.send(input).await.is_err() {
            break;
        }
    }
    if let Some(w) = save.as_mut() {
        w.flush().context("writing --save-rssi")?;
    }
    if c.known > 0 {
        let _ = tx.send(Input::Clock(clock.now())).await;
    }
    Ok(c)
}

fn speed(s: &str) -> Result<Option<f64>> {
    if s.trim() == "max" {
        return Ok(None);
    }
    match s.trim().parse::<f64>() {
        Ok(k) if k.is_finite() && k > 0.0 => Ok(Some(k)),
        _ => Err(usage(format!("--speed `{s}` (valid: a number > 0, or max)"))),
    }
}

fn models(beacons: &[Beacon], tuning: &Tuning, s: Option<&Scenario>) -> Result<Vec<PathLossModel>> {
    let (calibrate, default, forced) = tuning.models()?;
    if forced {
        return Ok(vec![default; beacons.len()]);
    }
    let only = Scenario { beacons: beacons.to_vec(), ..Scenario::default() };
    let resolved = resolve_models(s.unwrap_or(&only), default, calibrate);
    for (b, (m, src)) in beacons.iter().zip(&resolved) {
        eprintln!("beacon {}: rssi_at_1m = {:.2} dBm, n = {:.3} ({src})", b.id, m.rssi_at_1m_dbm, m.path_loss_exponent);
    }
    Ok(resolved.into_iter().map(|(m, _)| m).collect())
}

/// Runs `beaconloc run`.
pub fn run(a: RunArgs) -> Result<()> {
    let method = a.method;
    let [filter] = a.filter.0[..] else {
        let names: Vec<String> = a.filter.0.iter().map(|f| f.to_string()).collect();
        return Err(usage(format!("--filter `{}`: run takes one filter", names.join(","))));
    };
    let cfg = a.tuning.locate_config(filter)?;
    if !(a.time_scale.is_finite() && a.time_scale > 0.0) {
        return Err(usage(format!("--time-scale {} must be > 0", a.time_scale)));
    }
    let rt = live::runtime()?;
    if let Some(dir) = &a.replay {
        let speed = speed(&a.speed)?;
        let (mut s, report) = beaconloc_io::read_scenario(dir).with_context(|| format!("reading scenario {}", dir.display()))?;
        let text = report.to_string();
        if !text.trim().is_empty() {
            eprintln!("{}", text.trim_end());
        }
        if let Some(b) = &a.beacons {
            s.beacons = beaconloc_io::read_beacons(b).with_context(|| format!("reading {}", b.display()))?;
        }
        if s.rssi.is_empty() {
            bail!("{}: no RSSI samples for known beacons", dir.display());
        }
        let models = models(&s.beacons, &a.tuning, Some(&s))?;
        let mut cfg = cfg;
        if matches!(method, beaconloc::pipeline::Method::ParticleFilter) {
            cfg.pf.radio_map = common::radio_map_for(dir, &a.radio_map, &s, &models, &cfg)?;
        }
        let mut loc = OnlineLocator::new(&s.beacons, &models, &s.fingerprints, method, &cfg, !s.odom.is_empty()).context("building the localizer")?;
        let mut sink = PoseSink::create(&a.out, &[dir.as_path()], a.force.force)?;
        let (tx, mut rx) = mpsc::channel(1024);
        rt.block_on(async {
            let (_, r) = tokio::join!(replay_source(&s, speed, tx), drive(&mut loc, &mut rx, &mut sink));
            r
        })?;
        summary(&loc, &sink, None);
        return Ok(());
    }
    let path = a.beacons.as_ref().ok_or_else(|| usage("--live needs --beacons FILE (ids, positions, models)"))?;
    let beacons = beaconloc_io::read_beacons(path).with_context(|| format!("reading {}", path.display()))?;
    let models = models(&beacons, &a.tuning, None)?;
    if matches!(method, Method::Knn { .. }) {
        return Err(usage("--live: fingerprinting needs a survey; use trilat or pf"));
    }
    let mut loc = OnlineLocator::new(&beacons, &models, &[], method, &cfg, a.odom.is_some()).context("building the localizer")?;
    let odom = a.odom.as_deref().map(crate::odom_lines::spawn).transpose()?;
    let scan_cfg = a.scan.config(false)?;
    let map = BeaconMap::new(&beacons);
    let mut sink = PoseSink::create(&a.out, &[path.as_path()], a.force.force)?;
    let ids: Vec<String> = beacons.iter().map(|b| b.id.0.clone()).collect();
    if ids.iter().any(|i| i.contains([',', '"', '\n'])) && a.save_rssi.is_some() {
        return Err(usage("--save-rssi: beacon ids with commas or quotes cannot be written plainly"));
    }
    let mut save = match &a.save_rssi {
        Some(p) => {
            common::check_out_file(p, &[path.as_path(), a.out.as_path()], a.force.force)?;
            let mut w = BufWriter::new(File::create(p).with_context(|| format!("creating {}", p.display()))?);
            writeln!(w, "t,beacon,rssi").with_context(|| format!("writing {}", p.display()))?;
            Some(w)
        }
        None => None,
    };
    let counts = rt.block_on(async {
        let mut scanner = Scanner::start(scan_cfg).await.context("starting the BLE scanner")?;
        let clock = match a.time_origin {
            Some(o) => Clock { origin_unix_s: o, scale: a.time_scale },
            None => Clock::starting_now(a.time_scale),
        };
        let (tx, mut rx) = mpsc::channel(16 * 1024);
        let (counts, r) = tokio::join!(live_source(&mut scanner, &a.scan, &map, &ids, clock, tx, save.as_mut(), odom), drive(&mut loc, &mut rx, &mut sink));
        r?;
        counts
    })?;
    summary(&loc, &sink, Some(counts));
    Ok(())
}

fn summary(loc: &OnlineLocator, sink: &PoseSink, counts: Option<LiveCounts>) {
    let st = loc.stats();
    let mut notes = Vec::new();
    if let Some(c) = counts {
        notes.push(format!("{} advertisements of known beacons, {} of others", c.known, c.unknown));
        if c.odom + c.odom_skipped > 0 {
            notes.push(format!("{} odometry lines used, {} skipped", c.odom, c.odom_skipped));
        }
    }
    for (why, n) in &st.no_fix {
        notes.push(format!("{n} x no fix: {why}"));
    }
    if st.outside_area > 0 {
        notes.push(format!("{} fixes flagged outside the beacons' area", st.outside_area));
    }
    if st.dropped_samples > 0 {
        notes.push(format!("{} samples dropped", st.dropped_samples));
    }
    if st.dropped_odometry > 0 {
        notes.push(format!("{} odometry samples dropped (older than the last, or not finite)", st.dropped_odometry));
    }
    let notes = if notes.is_empty() { String::new() } else { format!("; {}", notes.join("; ")) };
    eprintln!("{}: {} estimates written to {}{notes}", loc.name(), sink.written, sink.path.display());
}
