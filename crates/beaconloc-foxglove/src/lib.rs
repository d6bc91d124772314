//! # beaconloc-foxglove: beaconloc's live data in Foxglove
//!
//! A Foxglove WebSocket server (the official Foxglove SDK,
//! [`foxglove::WebSocketServer`]) fed by the streaming localizer
//! [`beaconloc::pipeline::online::OnlineLocator`]: a scenario is replayed in time
//! order at the recorded speed (or faster), and every estimate, the
//! particle cloud, the filtered ranges and the ground truth go out on the
//! channels below, with the scenario's time as log time. Foxglove (app or
//! web) connects to `ws://127.0.0.1:8765` and shows the map, beacons,
//! particles and pose in its 3D panel, as RViz would.
//!
//! Requires: a scenario folder read by `beaconloc-io` (sorted by time).
//! An adapter at the edge: it converts core types to Foxglove messages
//! ([`convert`], pure) and paces the replay ([`replay`]); the core does no
//! I/O. Values that are not finite are never published (counted in
//! [`server::ReplayReport::skipped_non_finite`]).
//!
//! Reference: Foxglove WebSocket protocol `foxglove.websocket.v1`
//! (<https://github.com/foxglove/ws-protocol>); message schemas
//! <https://docs.foxglove.dev/docs/visualization/message-schemas/introduction>.
//!
//! | topic | schema (encoding) | what |
//! |---|---|---|
//! | `/beaconloc/map` | `foxglove.SceneUpdate` (protobuf) | the area outline (entity `area`) and one cube + text label per beacon (`beacon/<id>`) |
//! | `/beaconloc/particles` | `foxglove.PosesInFrame` (protobuf) | the particle cloud after each update (particle filter only) |
//! | `/beaconloc/pose` | `foxglove.PoseInFrame` (protobuf) | each estimate, frame `map` |
//! | `/beaconloc/pose/covariance` | `foxglove.SceneUpdate` (protobuf) | the estimate's 95 % covariance ellipse (entity `pose_covariance`, metadata `var_x`, `var_y`, `cov_xy`) |
//! | `/beaconloc/truth` | `foxglove.PoseInFrame` (protobuf) | truth.csv, when the scenario has it |
//! | `/beaconloc/distances` | `beaconloc.Distances` (json, JSON schema) | per beacon in range: filtered RSSI, model distance, position |
//! | `/tf` | `foxglove.FrameTransforms` (protobuf) | map -> base_link per estimate; map -> `beacon/<id>` at the start |
//! | `/beaconloc/log` | `foxglove.Log` (protobuf) | replay started / finished |
//! | `/beaconloc/radio_map` | `foxglove.Grid` (protobuf) | the particle filter's radio map, once at the start when it has one: fields `strongest_dbm` and per beacon `<id>/mean_dbm`, `<id>/sd_db`, `<id>/p_heard` (pick one as the 3D panel's color field) |
//!
//! # Example
//! ```no_run
//! use beaconloc_foxglove::server::{LiveView, ReplayConfig, ServeOptions};
//! use beaconloc_foxglove::replay::Speed;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let (scenario, _) = beaconloc_io::read_scenario("scenario".as_ref())?;
//! let default = beaconloc::PathLossModel::DEFAULT;
//! let models = beaconloc::pipeline::resolve_models(&scenario, default, beaconloc::pipeline::Calibrate::PerBeacon)
//!     .into_iter().map(|(m, _)| m).collect();
//! let view = LiveView::start(&ServeOptions::default())?;
//! view.wait_for_subscriber(std::time::Duration::from_millis(200));
//! let rc = ReplayConfig { method: "pf".parse()?, cfg: Default::default(), models, speed: Speed::Factor(1.0), looped: false };
//! let report = view.replay(&scenario, &rc)?;
//! println!("{} estimates", report.estimates);
//! # Ok(()) }
//! ```
#![deny(missing_docs)]

pub mod convert;
pub mod replay;
pub mod server;

/// The channel names.
pub mod topics {
    /// The map and beacons (SceneUpdate).
    pub const MAP: &str = "/beaconloc/map";
    /// The particle cloud (PosesInFrame).
    pub const PARTICLES: &str = "/beaconloc/particles";
    /// The estimated pose (PoseInFrame).
    pub const POSE: &str = "/beaconloc/pose";
    /// The estimate's covariance ellipse (SceneUpdate).
    pub const POSE_COVARIANCE: &str = "/beaconloc/pose/covariance";
    /// The ground truth (PoseInFrame).
    pub const TRUTH: &str = "/beaconloc/truth";
    /// Filtered RSSI and distance per beacon (JSON).
    pub const DISTANCES: &str = "/beaconloc/distances";
    /// Transforms (FrameTransforms).
    pub const TF: &str = "/tf";
    /// Replay status lines (Log).
    pub const LOG: &str = "/beaconloc/log";
    /// The particle filter's radio map (Grid), when it has one.
    pub const RADIO_MAP: &str = "/beaconloc/radio_map";
}

/// What can go wrong in the live view.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The WebSocket server could not start (address in use, bad host).
    #[error("cannot start the Foxglove WebSocket server on {addr}: {why}")]
    Server {
        /// host:port asked for.
        addr: String,
        /// The SDK's message.
        why: String,
    },
    /// A channel could not be created.
    #[error("cannot create channel {0}: {1}")]
    Channel(String, String),
    /// A replay speed that is neither a positive factor nor `max`.
    #[error("speed `{0}`: expected a factor > 0 (1 = as recorded, 10 = ten times faster) or max")]
    InvalidSpeed(String),
    /// The scenario has nothing to localize from.
    #[error("the scenario has no RSSI samples for known beacons")]
    NoRssi,
    /// A series of the scenario is not sorted by time.
    #[error("{0} samples must be sorted by time")]
    Unsorted(&'static str),
    /// The localizer refused its configuration.
    #[error(transparent)]
    Locator(#[from] beaconloc::Error),
}
