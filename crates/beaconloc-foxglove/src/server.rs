//! The Foxglove WebSocket server and the replay that feeds it.
//!
//! Requires: a free TCP address; a scenario sorted by time.
//!
//! The one server path of the workspace: [`LiveView`] (`beaconloc view`,
//! Foxglove's own schemas) and [`TopicServer`] (`beaconloc ros
//! --foxglove`, the ROS node's CDR messages) start their servers and make
//! their raw channels here.
//!
//! The channels (see the crate docs for the table) live on a private
//! [`foxglove::Context`], so two live views in one process do not mix.
//! The static messages (the map and the beacons' transforms) are sent to
//! every new subscriber when it subscribes, and to everyone at the start
//! of each replay pass, so a client that connects late still sees the map.
//!
//! Reference: the Foxglove WebSocket protocol
//! (<https://github.com/foxglove/ws-protocol>, spec `foxglove.websocket.v1`)
//! as implemented by the Foxglove SDK's `WebSocketServer`.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use beaconloc::pipeline::{LocateConfig, LocateStats, Method};
use beaconloc::pipeline::online::{beacon_bounds, OnlineLocator};
use beaconloc::{PathLossModel, PoseEstimate, Scenario};
use foxglove::messages::{log, FrameTransforms, Grid, Log, PoseInFrame, PosesInFrame, SceneUpdate};
use foxglove::websocket::{Capability, ChannelView, Client, ServerListener};
use foxglove::{Channel, Context, Encode, PartialMetadata, RawChannel, Schema, WebSocketServer, WebSocketServerHandle};

use crate::convert;
use crate::replay::{events, time_offset_s, Event, Pacer, Speed};
use crate::{Error, topics};

/// Where and how to serve.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServeOptions {
    /// Host or IP address to bind.
    pub host: String,
    /// TCP port (0: any free port, see [`LiveView::port`]).
    pub port: u16,
    /// Messages queued per client before the oldest are dropped (the
    /// SDK's default is 1024).
    pub backlog: usize,
}

impl Default for ServeOptions {
    /// 127.0.0.1:8765 (Foxglove's default connection), backlog 1024.
    fn default() -> Self {
        ServeOptions { host: "127.0.0.1".into(), port: 8765, backlog: 1024 }
    }
}

/// What one replay needs besides the scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayConfig {
    /// The localization method.
    pub method: Method,
    /// The pipeline settings (as `beaconloc locate` builds them).
    pub cfg: LocateConfig,
    /// One path-loss model per beacon.
    pub models: Vec<PathLossModel>,
    /// Replay speed.
    pub speed: Speed,
    /// Start again from the beginning after the end (after
    /// [`LOOP_PAUSE`]), forever.
    pub looped: bool,
}

/// What a replay did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReplayReport {
    /// Passes through the scenario completed.
    pub passes: u64,
    /// Pose estimates the localizer produced.
    pub estimates: u64,
    /// Messages logged on the channels (those with a subscriber).
    pub messages: u64,
    /// Messages or particles not published because a value was not finite.
    pub skipped_non_finite: u64,
    /// Scenario time covered by one pass, s.
    pub data_s: f64,
    /// Wall time of the last pass, s.
    pub wall_s: f64,
    /// The localizer's own report of the last pass.
    pub stats: LocateStats,
}

struct Channels {
    map: Channel<SceneUpdate>,
    particles: Channel<PosesInFrame>,
    pose: Channel<PoseInFrame>,
    covariance: Channel<SceneUpdate>,
    truth: Channel<PoseInFrame>,
    distances: Arc<RawChannel>,
    tf: Channel<FrameTransforms>,
    log: Channel<Log>,
    radio_map: Channel<Grid>,
}

/// The static messages, re-sent to each new subscriber.
#[derive(Default)]
struct Latched {
    map: Option<SceneUpdate>,
    beacon_tf: Option<FrameTransforms>,
    radio_map: Option<Grid>,
}

/// When the last subscription came, for the start of the replay.
#[derive(Default)]
struct Gate {
    last_subscribe: Mutex<Option<Instant>>,
    cv: Condvar,
}

struct Shared {
    ch: Channels,
    latched: Mutex<Latched>,
    gate: Gate,
    /// The replay's current log time, ns.
    now_ns: AtomicU64,
}

/// Logs `msg` at `log_ns` when someone subscribes to `ch`, and counts it.
fn log_counted<T: Encode>(ch: &Channel<T>, msg: &T, log_ns: u64, report: &mut ReplayReport) {
    if ch.has_sinks() {
        ch.log_with_meta(msg, PartialMetadata::with_log_time(log_ns));
        report.messages += 1;
    }
}

/// Non-decreasing; a NaN compares false, so it counts as out of order.
fn sorted(t: impl Iterator<Item = f64>) -> bool {
    t.is_sorted_by(|a, b| a <= b)
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic elsewhere leaves plain data behind; keep serving it.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

struct Listener(Arc<Shared>);

impl ServerListener for Listener {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let sh = &self.0;
        let meta = PartialMetadata::with_log_time(sh.now_ns.load(Ordering::Relaxed));
        {
            let l = lock(&sh.latched);
            if channel.id() == sh.ch.map.id() {
                if let Some(m) = &l.map {
                    sh.ch.map.log_with_meta_to_sink(m, meta, client.sink_id());
                }
            } else if channel.id() == sh.ch.tf.id() {
                if let Some(t) = &l.beacon_tf {
                    sh.ch.tf.log_with_meta_to_sink(t, meta, client.sink_id());
                }
            } else if channel.id() == sh.ch.radio_map.id() {
                if let Some(g) = &l.radio_map {
                    sh.ch.radio_map.log_with_meta_to_sink(g, meta, client.sink_id());
                }
            }
        }
        *lock(&sh.gate.last_subscribe) = Some(Instant::now());
        sh.gate.cv.notify_all();
    }
}

/// Starts a Foxglove WebSocket server named `beaconloc` on `ctx`: the one
/// place where both live views, [`LiveView`] (`beaconloc view`) and
/// [`TopicServer`] (`beaconloc ros --foxglove`), start theirs.
fn start_server(
    ctx: &Arc<Context>,
    opts: &ServeOptions,
    capabilities: impl IntoIterator<Item = Capability>,
    listener: Option<Arc<dyn ServerListener>>,
) -> Result<WebSocketServerHandle, Error> {
    let mut server = WebSocketServer::new()
        .name("beaconloc")
        .bind(opts.host.clone(), opts.port)
        .context(ctx)
        .capabilities(capabilities)
        .message_backlog_size(opts.backlog.max(1));
    if let Some(l) = listener {
        server = server.listener(l);
    }
    server.start_blocking().map_err(|e| Error::Server { addr: format!("{}:{}", opts.host, opts.port), why: e.to_string() })
}

/// A channel on `ctx` for messages the caller encodes itself, in
/// `encoding` with `schema`.
fn raw_channel(ctx: &Arc<Context>, topic: &str, encoding: &str, schema: Schema) -> Result<Arc<RawChannel>, Error> {
    ctx.channel_builder(topic)
        .message_encoding(encoding)
        .schema(schema)
        .build_raw()
        .map_err(|e| Error::Channel(topic.to_string(), e.to_string()))
}

/// A Foxglove WebSocket server whose channels are made on first use, one
/// per topic, for messages the caller has already encoded: the ROS node's
/// live view (`beaconloc_ros::foxglove`), which sends its ROS 2 messages
/// as CDR with `ros2msg` schemas, as an MCAP bag holds them.
///
/// Requires a free TCP address. The channels live on a private
/// [`foxglove::Context`], as [`LiveView`]'s do.
///
/// # Example
/// ```no_run
/// use beaconloc_foxglove::server::{ServeOptions, TopicServer};
/// # fn main() -> Result<(), beaconloc_foxglove::Error> {
/// let mut server = TopicServer::start(&ServeOptions { port: 0, ..ServeOptions::default() })?;
/// let schema = || Ok::<_, beaconloc_foxglove::Error>(foxglove::Schema::new("std_msgs/msg/String", "ros2msg", b"string data\n".to_vec()));
/// server.log("/chatter", "cdr", schema, &[0, 1, 0, 0, 3, 0, 0, 0, b'h', b'i', 0])?;
/// server.stop();
/// # Ok(()) }
/// ```
pub struct TopicServer {
    server: WebSocketServerHandle,
    channels: HashMap<String, Arc<RawChannel>>,
    // Dropping the context closes the channels; keep it for the server's life.
    ctx: Arc<Context>,
}

impl TopicServer {
    /// Starts the server (no channels yet).
    ///
    /// Errors: the address cannot be bound.
    pub fn start(opts: &ServeOptions) -> Result<TopicServer, Error> {
        let ctx = Context::new();
        let server = start_server(&ctx, opts, [], None)?;
        Ok(TopicServer { server, channels: HashMap::new(), ctx })
    }

    /// The TCP port the server listens on.
    pub fn port(&self) -> u16 {
        self.server.port()
    }

    /// Logs `data` on `topic` now; the topic's first message creates its
    /// channel with `encoding` and the schema `schema` gives (asked for
    /// once per topic).
    ///
    /// Errors: `schema`'s, or the channel cannot be created.
    pub fn log<E: From<Error>>(
        &mut self,
        topic: &str,
        encoding: &str,
        schema: impl FnOnce() -> Result<Schema, E>,
        data: &[u8],
    ) -> Result<(), E> {
        let channel = match self.channels.get(topic) {
            Some(c) => c,
            None => {
                let c = raw_channel(&self.ctx, topic, encoding, schema()?)?;
                self.channels.entry(topic.to_string()).or_insert(c)
            }
        };
        channel.log_with_meta(data, PartialMetadata::default());
        Ok(())
    }

    /// Stops the server, letting its tasks finish.
    pub fn stop(self) {
        self.server.stop().wait_blocking();
    }
}

/// A running Foxglove WebSocket server with beaconloc's channels.
pub struct LiveView {
    shared: Arc<Shared>,
    server: WebSocketServerHandle,
    /// Last wall time the server time was broadcast.
    last_time_broadcast: Mutex<Option<Instant>>,
    // Dropping the context closes the channels; keep it for the server's life.
    _ctx: Arc<Context>,
}

/// The pause between two passes of a looped replay.
pub const LOOP_PAUSE: Duration = Duration::from_secs(1);

/// Server time goes on the control queue, which drops a client that falls
/// behind: broadcast it at most this often.
const TIME_BROADCAST_EVERY: Duration = Duration::from_millis(50);

impl LiveView {
    /// Creates the channels and starts the server.
    ///
    /// Errors: the address cannot be bound, or a channel cannot be made.
    pub fn start(opts: &ServeOptions) -> Result<LiveView, Error> {
        let ctx = Context::new();
        let distances_schema = serde_json::to_vec(&convert::distances_schema())
            .map_err(|e| Error::Channel(topics::DISTANCES.into(), e.to_string()))?;
        let distances =
            raw_channel(&ctx, topics::DISTANCES, "json", Schema::new("beaconloc.Distances", "jsonschema", distances_schema))?;
        let ch = Channels {
            map: ctx.channel_builder(topics::MAP).build(),
            particles: ctx.channel_builder(topics::PARTICLES).build(),
            pose: ctx.channel_builder(topics::POSE).build(),
            covariance: ctx.channel_builder(topics::POSE_COVARIANCE).build(),
            truth: ctx.channel_builder(topics::TRUTH).build(),
            distances,
            tf: ctx.channel_builder(topics::TF).build(),
            log: ctx.channel_builder(topics::LOG).build(),
            radio_map: ctx.channel_builder(topics::RADIO_MAP).build(),
        };
        let shared = Arc::new(Shared { ch, latched: Mutex::default(), gate: Gate::default(), now_ns: AtomicU64::new(0) });
        let server = start_server(&ctx, opts, [Capability::Time], Some(Arc::new(Listener(shared.clone()))))?;
        Ok(LiveView { shared, server, last_time_broadcast: Mutex::new(None), _ctx: ctx })
    }

    /// The TCP port the server listens on.
    pub fn port(&self) -> u16 {
        self.server.port()
    }

    /// Clients connected now.
    pub fn client_count(&self) -> usize {
        self.server.client_count()
    }

    /// Blocks until a client has subscribed to some channel and no further
    /// subscription has come for `settle` (a client subscribes to its
    /// channels one after another; the replay should not start in between).
    pub fn wait_for_subscriber(&self, settle: Duration) {
        let gate = &self.shared.gate;
        let mut last = lock(&gate.last_subscribe);
        loop {
            match *last {
                Some(t) if t.elapsed() >= settle => return,
                Some(t) => last = gate.cv.wait_timeout(last, settle - t.elapsed()).unwrap_or_else(|e| e.into_inner()).0,
                None => last = gate.cv.wait(last).unwrap_or_else(|e| e.into_inner()),
            }
        }
    }

    /// Blocks until no client is connected, checking every `poll`.
    pub fn wait_for_clients_to_leave(&self, poll: Duration) {
        while self.client_count() > 0 {
            std::thread::sleep(poll);
        }
    }

    /// Stops the server, letting its tasks finish.
    pub fn stop(self) {
        self.server.stop().wait_blocking();
    }

    fn set_now(&self, log_ns: u64, force_broadcast: bool) {
        self.shared.now_ns.store(log_ns, Ordering::Relaxed);
        let mut last = lock(&self.last_time_broadcast);
        if force_broadcast || last.is_none_or(|t| t.elapsed() >= TIME_BROADCAST_EVERY) {
            self.server.broadcast_time(log_ns);
            *last = Some(Instant::now());
        }
    }

    fn log_line(&self, t_s: f64, level: log::Level, text: &str, report: &mut ReplayReport) {
        if let (Some(m), Some(ns)) = (convert::log_message(t_s, level, text), convert::nanos(t_s)) {
            log_counted(&self.shared.ch.log, &m, ns, report);
        }
    }

    /// Publishes the map, the beacons' frames and the particle filter's
    /// radio map (to every subscriber) and keeps them for later subscribers.
    fn publish_static(&self, s: &Scenario, cfg: &LocateConfig, t_s: f64, report: &mut ReplayReport) {
        let area = beacon_bounds(&s.beacons, cfg.pf.margin_m);
        let map = convert::map_scene(&s.beacons, area, t_s);
        let tf = convert::beacon_transforms(&s.beacons, t_s);
        let radio_map = cfg.pf.radio_map.as_ref().and_then(|m| convert::radio_map_grid(m, &s.beacons, t_s, convert::MAX_RADIO_MAP_BYTES)).map(|g| g.0);
        let ch = &self.shared.ch;
        if let Some(ns) = convert::nanos(t_s) {
            if let Some(m) = &map {
                log_counted(&ch.map, m, ns, report);
            }
            if let Some(t) = &tf {
                log_counted(&ch.tf, t, ns, report);
            }
            if let Some(g) = &radio_map {
                log_counted(&ch.radio_map, g, ns, report);
            }
        }
        *lock(&self.shared.latched) = Latched { map, beacon_tf: tf, radio_map };
    }

    /// Publishes a batch of estimates the localizer just produced, at
    /// replay time `now_s`: for each, the pose, its covariance ellipse and
    /// map -> base_link; then the particle cloud and the filtered ranges as
    /// they are now (a periodic fix is computed when the first sample after
    /// its tick arrives, so the filters may already hold that sample).
    fn publish_estimates(
        &self,
        out: &[PoseEstimate],
        loc: &OnlineLocator,
        now_s: f64,
        filter: &str,
        off: f64,
        report: &mut ReplayReport,
    ) {
        let ch = &self.shared.ch;
        for e in out {
            report.estimates += 1;
            let Some(ns) = convert::nanos(e.t_s + off) else {
                report.skipped_non_finite += 1;
                continue;
            };
            match convert::estimate_pose(e, off) {
                Some(p) => log_counted(&ch.pose, &p, ns, report),
                None => report.skipped_non_finite += 1,
            }
            if let Some(u) = convert::covariance_scene(e, off) {
                log_counted(&ch.covariance, &u, ns, report);
            }
            if let Some(t) = convert::robot_transform(e, off) {
                log_counted(&ch.tf, &t, ns, report);
            }
        }
        if out.is_empty() {
            return;
        }
        if let (true, Some(ns)) = (ch.distances.has_sinks(), convert::nanos(now_s + off)) {
            let current = loc.filtered(now_s);
            if let Some((v, skipped)) = convert::distances(now_s + off, filter, &current, loc.beacons(), loc.models()) {
                report.skipped_non_finite += skipped as u64;
                ch.distances.log_with_meta(v.to_string().as_bytes(), PartialMetadata::with_log_time(ns));
                report.messages += 1;
            }
        }
        let (Some(last), Some(particles)) = (out.last(), loc.particles()) else { return };
        if !ch.particles.has_sinks() {
            return;
        }
        if let (Some((m, skipped)), Some(ns)) = (convert::particle_poses(particles, last.t_s + off), convert::nanos(last.t_s + off)) {
            report.skipped_non_finite += skipped as u64;
            log_counted(&ch.particles, &m, ns, report);
        }
    }

    /// Replays the scenario through a fresh [`OnlineLocator`] per pass and
    /// publishes what it estimates; with `looped`, forever. Call
    /// [`Self::wait_for_subscriber`] first to lose nothing.
    ///
    /// Errors: no RSSI samples, series not sorted by time, or a
    /// configuration the localizer refuses.
    pub fn replay(&self, s: &Scenario, rc: &ReplayConfig) -> Result<ReplayReport, Error> {
        if s.rssi.is_empty() {
            return Err(Error::NoRssi);
        }
        for (name, ok) in [
            ("rssi", sorted(s.rssi.iter().map(|r| r.t_s))),
            ("odom", sorted(s.odom.iter().map(|o| o.t_s))),
            ("truth", sorted(s.truth.iter().map(|t| t.t_s))),
        ] {
            if !ok {
                return Err(Error::Unsorted(name));
            }
        }
        let evs = events(s);
        let off = time_offset_s(s);
        let t_first = evs.first().map_or(0.0, Event::t_s);
        let t_last_rssi = s.rssi[s.rssi.len() - 1].t_s;
        let t_end = evs.last().map_or(0.0, Event::t_s);
        let filter = rc.cfg.filter.label();
        let mut report = ReplayReport { data_s: t_end - t_first, ..ReplayReport::default() };
        loop {
            let mut loc = OnlineLocator::new(&s.beacons, &rc.models, &s.fingerprints, rc.method, &rc.cfg, !s.odom.is_empty())?;
            if report.passes > 0 {
                // Let the end state stay on screen and the clients' queues
                // drain, then, as time jumps back to the start, tell them to
                // drop what they hold.
                std::thread::sleep(LOOP_PAUSE);
                self.server.clear_session(None);
            }
            let wall0 = Instant::now();
            if let Some(ns) = convert::nanos(t_first + off) {
                self.set_now(ns, true);
            }
            self.publish_static(s, &rc.cfg, t_first + off, &mut report);
            let start = format!("replay started: pass {}, {}, {} s of data", report.passes + 1, loc.name(), t_end - t_first);
            self.log_line(t_first + off, log::Level::Info, &start, &mut report);
            let pacer = Pacer::start(rc.speed, t_first);
            let mut out = Vec::new();
            for e in &evs {
                let t = e.t_s();
                pacer.wait_until(t);
                if let Some(ns) = convert::nanos(t + off) {
                    self.set_now(ns, false);
                }
                match *e {
                    Event::Rssi(r) => loc.push_rssi(r, &mut out),
                    Event::Odom(o) => loc.push_odom(o, &mut out),
                    Event::Truth(tr) => match (convert::truth_pose(&tr, off), convert::nanos(t + off)) {
                        (Some(p), Some(ns)) => log_counted(&self.shared.ch.truth, &p, ns, &mut report),
                        _ => report.skipped_non_finite += 1,
                    },
                }
                if !out.is_empty() {
                    self.publish_estimates(&out, &loc, t, &filter, off, &mut report);
                    out.clear();
                }
            }
            loc.advance(t_last_rssi, &mut out);
            self.publish_estimates(&out, &loc, t_last_rssi.max(t_end), &filter, off, &mut report);
            report.passes += 1;
            report.wall_s = wall0.elapsed().as_secs_f64();
            report.stats = loc.stats();
            if let Some(ns) = convert::nanos(t_end + off) {
                self.set_now(ns, true);
            }
            let done = format!(
                "replay finished: pass {}, {} estimates, {} messages, {:.3} s wall",
                report.passes, report.estimates, report.messages, report.wall_s
            );
            self.log_line(t_end + off, log::Level::Info, &done, &mut report);
            if !rc.looped {
                return Ok(report);
            }
        }
    }
}
