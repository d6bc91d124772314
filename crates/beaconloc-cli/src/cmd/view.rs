//! `beaconloc view`: replay a scenario live to Foxglove.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Args;

use beaconloc::pipeline::Method;
use beaconloc_foxglove::replay::Speed;
use beaconloc_foxglove::server::{LiveView, ReplayConfig, ServeOptions};

use super::common::{self, usage, FilterList, MethodList, Tuning};

/// A client subscribes to its channels one message at a time; the replay
/// starts once they have stopped coming for this long.
const SETTLE: Duration = Duration::from_millis(300);

#[derive(Debug, Args)]
pub struct ViewArgs {
    /// Scenario folder.
    pub scenario: PathBuf,
    /// Method (one): trilat (= trilat-gn), trilat-linear, trilat-gn,
    /// trilat-lm, trilat-lbfgs, knn (= knn3), knnK, wknn, wknnK, pf.
    #[arg(long, default_value = "pf")]
    pub method: MethodList,
    /// RSSI filter (one): recent, ma (= moving-average:5), maN,
    /// moving-average:N, ab (= alpha-beta:0.35:0.02), alpha-beta:A:B,
    /// kalman, kalman:Q:R.
    #[arg(long, default_value = "ab")]
    pub filter: FilterList,
    /// Address of the Foxglove WebSocket server, IP:PORT (port 0: any free
    /// port, printed at start).
    #[arg(long, default_value = "127.0.0.1:8765")]
    pub addr: String,
    /// Replay speed: 1 = as recorded, N = N times faster, max = no waiting.
    #[arg(long, default_value = "1")]
    pub speed: String,
    /// Start again from the beginning at the end, until interrupted.
    #[arg(long = "loop")]
    pub looped: bool,
    /// Messages queued per client before the oldest are dropped. With
    /// --speed max a client slower than the replay needs room for all of it.
    #[arg(long, default_value_t = 1024)]
    pub backlog: usize,
    /// The particle filter's measurement model, as `locate --radio-map`:
    /// `auto` uses SCENARIO/radiomap.csv when there is one, else fits a
    /// radio map on fingerprints.csv and keeps it if it predicts held-out
    /// survey readings better than path loss (stderr says which); `off`:
    /// path loss; a file: that radio map. The map in use is published on
    /// /beaconloc/radio_map.
    #[arg(long, value_name = "auto|off|FILE", default_value = "auto")]
    pub radio_map: String,
    #[command(flatten)]
    pub tuning: Tuning,
}

/// Runs `beaconloc view`.
pub fn run(a: ViewArgs) -> Result<()> {
    let [method]: [Method; 1] = a.method.0.clone().try_into().map_err(|_| {
        let labels: Vec<String> = a.method.0.iter().map(Method::label).collect();
        usage(format!("--method `{}`: view runs one method", labels.join(",")))
    })?;
    let mut configs = a.tuning.locate_configs(&a.filter)?;
    if configs.len() != 1 {
        let names: Vec<String> = a.filter.0.iter().map(|f| f.to_string()).collect();
        return Err(usage(format!("--filter `{}`: view runs one filter", names.join(","))));
    }
    let mut cfg = configs.remove(0);
    let speed: Speed = a.speed.parse().map_err(|e: beaconloc_foxglove::Error| usage(format!("--speed: {e}")))?;
    let addr: SocketAddr =
        a.addr.parse().map_err(|e| usage(format!("--addr `{}`: {e} (expected IP:PORT, e.g. 127.0.0.1:8765)", a.addr)))?;
    if a.backlog == 0 {
        return Err(usage("--backlog must be at least 1"));
    }
    let choice = a.tuning.models()?;
    let s = common::load(&a.scenario)?;
    if matches!(method, Method::Knn { .. }) && s.fingerprints.is_empty() {
        anyhow::bail!("{}: fingerprinting needs fingerprints.csv", a.scenario.display());
    }
    let models = common::models_for(&s, choice);
    if method == Method::ParticleFilter {
        cfg.pf.radio_map = common::radio_map_for(&a.scenario, &a.radio_map, &s, &models, &cfg)?;
    }
    // The SDK binds "host:port", so an IPv6 host goes in brackets.
    let host = if addr.is_ipv6() { format!("[{}]", addr.ip()) } else { addr.ip().to_string() };
    let opts = ServeOptions { host: host.clone(), port: addr.port(), backlog: a.backlog };
    let view = LiveView::start(&opts)?;
    eprintln!("beaconloc view: serving ws://{host}:{} (Foxglove: Open connection > Foxglove WebSocket)", view.port());
    eprintln!("beaconloc view: the replay starts when a client subscribes");
    view.wait_for_subscriber(SETTLE);
    let rc = ReplayConfig { method, cfg, models, speed, looped: a.looped };
    let report = view.replay(&s, &rc).with_context(|| format!("replaying {}", a.scenario.display()))?;
    let rate = if report.wall_s > 0.0 { report.messages as f64 / report.wall_s } else { f64::INFINITY };
    eprintln!(
        "beaconloc view: replayed {:.1} s of data in {:.3} s: {} estimates, {} messages ({:.0} messages/s), {} not finite and not published",
        report.data_s, report.wall_s, report.estimates, report.messages, rate, report.skipped_non_finite
    );
    for (why, n) in &report.stats.no_fix {
        eprintln!("beaconloc view: {n} x no fix: {why}");
    }
    eprintln!("beaconloc view: replay finished; serving until the last client disconnects (Ctrl-C to stop)");
    view.wait_for_clients_to_leave(Duration::from_millis(100));
    view.stop();
    Ok(())
}
