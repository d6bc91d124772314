//! The node over DDS: `ros2-client` on RustDDS, pure Rust, interoperable
//! with ROS 2 nodes (rmw_fastrtps, rmw_cyclonedds) on the same domain.
//!
//! Requires the cargo feature `dds`. The domain is `ROS_DOMAIN_ID` (default
//! 0). Topics are the ROS names of [`TopicNames`]; on the wire they carry the
//! `rt/` prefix and the DDS type names `pkg::msg::dds_::Type_`, as rmw does
//! (design.ros2.org, "Topic and Service name mapping to DDS"). QoS: see
//! [`crate::node`].

use std::time::{Duration, Instant};

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, NodeName, NodeOptions, ParameterValue, Publisher, QosProfile, Server, ServiceMapping,
    ServiceTypeName, Subscription,
};

use beaconloc_bag::msg::beaconloc_msgs::{BeaconDistances, BeaconMap, LocationTag};
use beaconloc_bag::msg::geometry_msgs::{PoseArray, PoseWithCovarianceStamped};
use beaconloc_bag::msg::nav2_msgs::ParticleCloud;
use beaconloc_bag::msg::nav_msgs::{OccupancyGrid, Odometry};
use beaconloc_bag::msg::rosgraph_msgs::Clock;
use beaconloc_bag::msg::sensor_msgs::LaserScan;
use beaconloc_bag::msg::tf2_msgs::TFMessage;
use beaconloc_bag::msg::visualization_msgs::MarkerArray;
use beaconloc_bag::msg::RosMessage;

use crate::error::{NodeError, Result};
use crate::node::{AmclSource, Command, Out, Sink, Source, TopicNames};
use crate::lifecycle::{Lifecycle, State as LifecycleState, Transition};
use crate::params::{ParamValue, Settings, NODE_NAME};

fn dds<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> NodeError + '_ {
    move |e| NodeError::Dds(format!("{what}: {e:?}"))
}

fn reliable(depth: usize, durability: Durability) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(durability)
        .history(History::KeepLast { depth })
}

/// A subscription that also receives what a transient-local writer holds
/// (nav2's map_server's `/map`, tf2's `/tf_static`).
fn latched_in(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth })
}

fn best_effort(depth: usize) -> QosProfile {
    QosProfile::subscription_default().history(History::KeepLast { depth })
}

fn type_name<T: RosMessage>() -> MessageTypeName {
    let mut parts = T::TYPE_NAME.split('/');
    let pkg = parts.next().unwrap_or_default();
    let ty = parts.next_back().unwrap_or_default();
    MessageTypeName::new(pkg, ty)
}

/// The node's DDS entities: publishers, and (live) subscriptions.
pub struct DdsNode {
    node: ros2_client::Node,
    pose: Publisher<PoseWithCovarianceStamped>,
    particles: Publisher<PoseArray>,
    tf: Publisher<TFMessage>,
    tf_static: Publisher<TFMessage>,
    distances: Publisher<BeaconDistances>,
    markers: Publisher<MarkerArray>,
    beacons: Publisher<BeaconMap>,
    map: Publisher<OccupancyGrid>,
    tag: Option<Publisher<LocationTag>>,
    initialpose: Option<Publisher<PoseWithCovarianceStamped>>,
    amcl: Option<AmclPublishers>,
    // Declared last: dropped after the entities it owns.
    _context: Context,
}

/// The fused localizer's publishers (nav2_amcl's QoS).
struct AmclPublishers {
    pose: Publisher<PoseWithCovarianceStamped>,
    cloud: Publisher<ParticleCloud>,
    poses: Publisher<PoseArray>,
}

/// The fused localizer's subscriptions.
struct FusedInput {
    scan: Subscription<LaserScan>,
    map: Option<Subscription<OccupancyGrid>>,
    tf_static: Subscription<TFMessage>,
}

/// `std_srvs/srv/Empty`'s request and response (an empty ROS structure
/// carries one placeholder byte on the wire, as rosidl generates it).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EmptyMessage {
    /// rosidl's `structure_needs_at_least_one_member`.
    pub structure_needs_at_least_one_member: u8,
}
impl ros2_client::Message for EmptyMessage {}

/// `nav2_msgs/srv/SetInitialPose` request.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SetInitialPoseRequest {
    /// The pose, as on `/initialpose`.
    pub pose: PoseWithCovarianceStamped,
}
impl ros2_client::Message for SetInitialPoseRequest {}

/// nav2_amcl's services (fused localizer), served with the "enhanced"
/// RPC-over-DDS mapping of rmw_fastrtps (and of ros2-client's own
/// parameter services).
struct Services {
    reinit: Server<EmptyMessage, EmptyMessage>,
    nomotion: Server<EmptyMessage, EmptyMessage>,
    initial: Server<SetInitialPoseRequest, EmptyMessage>,
}

/// `lifecycle_msgs/msg/State`.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StateMsg {
    /// The state id (1 unconfigured, 2 inactive, 3 active, 4 finalized).
    pub id: u8,
    /// Its label.
    pub label: String,
}
impl ros2_client::Message for StateMsg {}

/// `lifecycle_msgs/msg/Transition`.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TransitionMsg {
    /// The transition id (1 configure, 2 cleanup, 3 activate, 4 deactivate, 5-7 shutdown).
    pub id: u8,
    /// Its label (used when the id is 0, as rclcpp does).
    pub label: String,
}

/// `lifecycle_msgs/srv/ChangeState` request.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ChangeStateRequest {
    /// The transition asked for.
    pub transition: TransitionMsg,
}
impl ros2_client::Message for ChangeStateRequest {}

/// `lifecycle_msgs/srv/ChangeState` response.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ChangeStateResponse {
    /// Whether the transition was taken.
    pub success: bool,
}
impl ros2_client::Message for ChangeStateResponse {}

/// `lifecycle_msgs/srv/GetState` response.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GetStateResponse {
    /// The state now.
    pub current_state: StateMsg,
}
impl ros2_client::Message for GetStateResponse {}

/// `lifecycle_msgs/msg/TransitionDescription`.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TransitionDescription {
    /// The transition.
    pub transition: TransitionMsg,
    /// From.
    pub start_state: StateMsg,
    /// To.
    pub goal_state: StateMsg,
}

/// `lifecycle_msgs/srv/GetAvailableTransitions` response.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GetAvailableTransitionsResponse {
    /// The transitions valid now.
    pub available_transitions: Vec<TransitionDescription>,
}
impl ros2_client::Message for GetAvailableTransitionsResponse {}

/// `lifecycle_msgs/srv/GetAvailableStates` response.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GetAvailableStatesResponse {
    /// Every primary state.
    pub available_states: Vec<StateMsg>,
}
impl ros2_client::Message for GetAvailableStatesResponse {}

/// `lifecycle_msgs/msg/TransitionEvent`, on `<node>/transition_event`.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TransitionEvent {
    /// Nanoseconds since the epoch.
    pub timestamp: u64,
    /// The transition.
    pub transition: TransitionMsg,
    /// From.
    pub start_state: StateMsg,
    /// To.
    pub goal_state: StateMsg,
}

impl RosMessage for TransitionEvent {
    const TYPE_NAME: &'static str = "lifecycle_msgs/msg/TransitionEvent";
    const DEFINITION: &'static str = "uint64 timestamp\nTransition transition\nState start_state\nState goal_state\n";
}

fn state_msg(s: LifecycleState) -> StateMsg {
    StateMsg { id: s.id(), label: s.label().into() }
}

/// A managed node's lifecycle services, its state machine and its
/// `transition_event` publisher. One event per transition, from its start
/// to its goal primary state (rclcpp also reports the intermediate states,
/// `configuring` and so on, which this node passes through at once).
struct LifecycleServers {
    machine: Lifecycle,
    change: Server<ChangeStateRequest, ChangeStateResponse>,
    get: Server<EmptyMessage, GetStateResponse>,
    transitions: Server<EmptyMessage, GetAvailableTransitionsResponse>,
    states: Server<EmptyMessage, GetAvailableStatesResponse>,
    events: Publisher<TransitionEvent>,
}

impl LifecycleServers {
    /// Takes `t` if valid: the event published, the command queued.
    fn take(&mut self, t: Transition, commands: &mut Vec<Command>) -> bool {
        let Some((start, goal)) = self.machine.take(t) else { return false };
        let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
        let _ = self.events.publish(TransitionEvent {
            timestamp: now,
            transition: TransitionMsg { id: t.id_from(start), label: t.label().into() },
            start_state: state_msg(start),
            goal_state: state_msg(goal),
        });
        commands.push(Command::Lifecycle(t));
        true
    }

    fn poll(&mut self, commands: &mut Vec<Command>, bad: &mut usize) {
        for _ in 0..MAX_TAKE_PER_POLL {
            match self.change.receive_request() {
                Ok(Some((id, r))) => {
                    let t = match r.transition.id {
                        0 => [Transition::Configure, Transition::Cleanup, Transition::Activate, Transition::Deactivate, Transition::Shutdown]
                            .into_iter()
                            .find(|t| t.label() == r.transition.label),
                        n => Transition::from_id(n),
                    };
                    let success = t.is_some_and(|t| self.take(t, commands));
                    let _ = self.change.send_response(id, ChangeStateResponse { success });
                }
                Ok(None) => break,
                Err(_) => *bad += 1,
            }
        }
        while let Ok(Some((id, _))) = self.get.receive_request() {
            let _ = self.get.send_response(id, GetStateResponse { current_state: state_msg(self.machine.state()) });
        }
        while let Ok(Some((id, _))) = self.transitions.receive_request() {
            let from = self.machine.state();
            let available_transitions = self
                .machine
                .available()
                .into_iter()
                .map(|(t, goal)| TransitionDescription {
                    transition: TransitionMsg { id: t.id_from(from), label: t.label().into() },
                    start_state: state_msg(from),
                    goal_state: state_msg(goal),
                })
                .collect();
            let _ = self.transitions.send_response(id, GetAvailableTransitionsResponse { available_transitions });
        }
        while let Ok(Some((id, _))) = self.states.receive_request() {
            let all = [LifecycleState::Unconfigured, LifecycleState::Inactive, LifecycleState::Active, LifecycleState::Finalized];
            let _ = self.states.send_response(id, GetAvailableStatesResponse { available_states: all.into_iter().map(state_msg).collect() });
        }
    }
}

impl Services {
    /// nav2_amcl's three services under `ns`.
    fn create(node: &mut ros2_client::Node, ns: &str) -> Result<Services> {
        let qos = QosProfile::publisher_default().history(History::KeepLast { depth: 10 });
        let server = |name: &str, pkg: &str, ty: &str| {
            let n = Name::new(ns, name).map_err(dds(name))?;
            Ok::<_, NodeError>((n, ServiceTypeName::new(pkg, ty)))
        };
        let (r, rt) = server("reinitialize_global_localization", "std_srvs", "Empty")?;
        let (m, mt) = server("request_nomotion_update", "std_srvs", "Empty")?;
        let (i, it) = server("set_initial_pose", "nav2_msgs", "SetInitialPose")?;
        Ok(Services {
            reinit: node.create_server(ServiceMapping::Enhanced, &r, &rt, qos.clone(), qos.clone()).map_err(dds("reinitialize_global_localization"))?,
            nomotion: node.create_server(ServiceMapping::Enhanced, &m, &mt, qos.clone(), qos.clone()).map_err(dds("request_nomotion_update"))?,
            initial: node.create_server(ServiceMapping::Enhanced, &i, &it, qos.clone(), qos).map_err(dds("set_initial_pose"))?,
        })
    }
}

impl LifecycleServers {
    /// The lifecycle services of the node under `ns` (unconfigured; with
    /// `autostart` configured and activated at once, as nav2's
    /// lifecycle_manager does).
    fn create(node: &mut ros2_client::Node, ns: &str, autostart: bool) -> Result<LifecycleServers> {
        let base = if ns.is_empty() { format!("/{NODE_NAME}") } else { format!("{ns}/{NODE_NAME}") };
        let qos = QosProfile::publisher_default().history(History::KeepLast { depth: 10 });
        let name = |n: &str| Name::new(&base, n).map_err(dds(n));
        let ty = |t: &str| ServiceTypeName::new("lifecycle_msgs", t);
        let server = |n: &str, t: &str| {
            let name = name(n)?;
            Ok::<_, NodeError>((name, ty(t)))
        };
        let (c, ct) = server("change_state", "ChangeState")?;
        let (g, gt) = server("get_state", "GetState")?;
        let (tr, trt) = server("get_available_transitions", "GetAvailableTransitions")?;
        let (st, stt) = server("get_available_states", "GetAvailableStates")?;
        let topic = Name::parse(&format!("{base}/transition_event")).map_err(dds("transition_event"))?;
        let t = node.create_topic(&topic, type_name::<TransitionEvent>(), &reliable(10, Durability::Volatile)).map_err(dds("transition_event"))?;
        let mut l = LifecycleServers {
            machine: Lifecycle::new(),
            change: node.create_server(ServiceMapping::Enhanced, &c, &ct, qos.clone(), qos.clone()).map_err(dds("change_state"))?,
            get: node.create_server(ServiceMapping::Enhanced, &g, &gt, qos.clone(), qos.clone()).map_err(dds("get_state"))?,
            transitions: node.create_server(ServiceMapping::Enhanced, &tr, &trt, qos.clone(), qos.clone()).map_err(dds("get_available_transitions"))?,
            states: node.create_server(ServiceMapping::Enhanced, &st, &stt, qos.clone(), qos).map_err(dds("get_available_states"))?,
            events: node.create_publisher(&t, None).map_err(dds("transition_event"))?,
        };
        if autostart {
            let mut ignored = Vec::new();
            l.take(Transition::Configure, &mut ignored);
            l.take(Transition::Activate, &mut ignored);
        }
        Ok(l)
    }
}

/// `ros2 param set`s the parameter services accepted, for the node's loop.
type ParamSets = std::sync::mpsc::Receiver<(String, ParamValue)>;

fn to_ros(v: &ParamValue) -> ParameterValue {
    match v {
        ParamValue::NotSet => ParameterValue::NotSet,
        ParamValue::Bool(b) => ParameterValue::Boolean(*b),
        ParamValue::Integer(i) => ParameterValue::Integer(*i),
        ParamValue::Double(x) => ParameterValue::Double(*x),
        ParamValue::Str(s) => ParameterValue::String(s.clone()),
        ParamValue::DoubleArray(v) => ParameterValue::DoubleArray(v.clone()),
    }
}

fn from_ros(v: &ParameterValue) -> Option<ParamValue> {
    Some(match v {
        ParameterValue::NotSet => ParamValue::NotSet,
        ParameterValue::Boolean(b) => ParamValue::Bool(*b),
        ParameterValue::Integer(i) => ParamValue::Integer(*i),
        ParameterValue::Double(x) => ParamValue::Double(*x),
        ParameterValue::String(s) => ParamValue::Str(s.clone()),
        ParameterValue::DoubleArray(v) => ParamValue::DoubleArray(v.clone()),
        _ => return None,
    })
}

/// The node's options: every parameter declared with its value, a
/// validator that accepts [`crate::params::LIVE_PARAMETERS`] only (and
/// nothing in a replay), and a set action that hands accepted sets to the
/// node's loop through `tx`.
fn node_options(settings: &Settings, live: bool, tx: std::sync::mpsc::Sender<(String, ParamValue)>) -> NodeOptions {
    let mut o = NodeOptions::new();
    for (name, v) in settings.params.as_parameters() {
        // ros2-client declares use_sim_time itself.
        if name != "use_sim_time" {
            o = o.declare_parameter(&name, to_ros(&v));
        }
    }
    let current = std::sync::Arc::new(std::sync::Mutex::new(settings.params.clone()));
    let check = current.clone();
    let tx = std::sync::Mutex::new(tx);
    o.parameter_validator(Box::new(move |name, value| {
        let v = from_ros(value).ok_or_else(|| format!("`{name}`: a value of a type this node has no parameter of"))?;
        let params = check.lock().map_err(|_| "parameter state poisoned".to_string())?;
        if params.value_of(name).as_ref() == Some(&v) {
            // Declaring it, or setting the value it has: nothing changes.
            return Ok(());
        }
        if !live {
            return Err("a replay takes no parameter changes".into());
        }
        params.check_live(name, &v)
    }))
    .parameter_set_action(Box::new(move |name, value| {
        let v = from_ros(value).ok_or_else(|| format!("`{name}`: unsupported type"))?;
        let mut params = current.lock().map_err(|_| "parameter state poisoned".to_string())?;
        if name == "use_sim_time" || params.value_of(name).as_ref() == Some(&v) {
            // Declared at start, or set to the value it has: nothing to do.
            return Ok(());
        }
        params.apply(name, &v)?;
        tx.lock().map_err(|_| "parameter channel poisoned".to_string())?.send((name.to_string(), v)).map_err(|_| "the node has stopped".to_string())
    }))
}

/// Where a node's advertisements come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputMode {
    /// A replay: nothing subscribed; the replayed advertisements are
    /// published on `location_tag`.
    Replay,
    /// Live from the ROS graph: `location_tag` and odometry subscribed.
    Subscribe,
    /// Live from the node's own BLE scanner: its advertisements published
    /// on `location_tag` (the thesis's beacon_listener), odometry
    /// subscribed.
    Scan,
}

/// Takes the requests `server` holds (at most [`MAX_TAKE_PER_POLL`]), each
/// as the command `f` makes of it, and answers each with an empty response;
/// counts requests that do not decode in `bad`.
fn serve<Req: ros2_client::Message + Clone + 'static>(
    server: &Server<Req, EmptyMessage>,
    commands: &mut Vec<Command>,
    bad: &mut usize,
    f: impl Fn(Req) -> Command,
) {
    for _ in 0..MAX_TAKE_PER_POLL {
        match server.receive_request() {
            Ok(Some((id, r))) => {
                commands.push(f(r));
                let _ = server.send_response(id, EmptyMessage::default());
            }
            Ok(None) => break,
            Err(_) => *bad += 1,
        }
    }
}

/// Where live odometry comes from (`odom_source`).
enum OdomInput {
    /// `nav_msgs/Odometry` on the odometry topic.
    Topic(Subscription<Odometry>),
    /// The `parent` -> `child` (odom -> base_link) transform on `/tf`.
    Tf { sub: Subscription<TFMessage>, parent: String, child: String },
}

/// An odom -> base_link transform as the `nav_msgs/Odometry` it stands for
/// (pose only).
fn odometry_of_tf(t: &beaconloc_bag::msg::geometry_msgs::TransformStamped) -> Odometry {
    let mut o = Odometry { header: t.header.clone(), child_frame_id: t.child_frame_id.clone(), ..Default::default() };
    o.pose.pose.position.x = t.transform.translation.x;
    o.pose.pose.position.y = t.transform.translation.y;
    o.pose.pose.position.z = t.transform.translation.z;
    o.pose.pose.orientation = t.transform.rotation;
    o
}

/// The live node's subscriptions: `location_tag` (unless the node scans)
/// and odometry.
pub struct DdsInput {
    tag_in: Option<Subscription<LocationTag>>,
    odom_in: OdomInput,
    initial_in: Option<Subscription<PoseWithCovarianceStamped>>,
    fused: Option<FusedInput>,
    services: Option<Services>,
    lifecycle: Option<LifecycleServers>,
    param_sets: ParamSets,
    clock: Option<Subscription<Clock>>,
    sim_time: Option<f64>,
    undecodable: Undecodable,
}

/// Samples that arrived but did not decode as their topic's type, per
/// subscription (skipped; RustDDS moves past each one).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Undecodable {
    /// On `location_tag`.
    pub location_tag: usize,
    /// On `odom`.
    pub odom: usize,
    /// On `amcl_pose` (supervisor on).
    pub amcl_pose: usize,
    /// On `/initialpose` (supervisor off).
    pub initialpose: usize,
    /// On `/scan`, `/map`, `/tf_static` (fused) and `/clock` (sim time).
    pub fused: usize,
    /// Service requests (nav2_amcl's services).
    pub services: usize,
}

/// Most samples taken from one subscription in one poll: a flood on one
/// topic cannot starve the others or the clock.
const MAX_TAKE_PER_POLL: usize = 10_000;

/// Takes what `sub` holds (at most [`MAX_TAKE_PER_POLL`]) into `out`,
/// counting samples that do not decode in `bad`.
fn take_all<T: 'static + serde::de::DeserializeOwned>(sub: &Subscription<T>, out: &mut Vec<T>, bad: &mut usize) {
    for _ in 0..MAX_TAKE_PER_POLL {
        match sub.take() {
            Ok(Some((m, _))) => out.push(m),
            Ok(None) => break,
            Err(_) => *bad += 1,
        }
    }
}

impl DdsInput {
    /// The samples skipped so far because they did not decode.
    pub fn undecodable(&self) -> Undecodable {
        self.undecodable
    }
}

impl DdsNode {
    /// Joins the domain and creates the node `<ns>` / `beacon_localization`,
    /// with the subscriptions (the [`DdsInput`], live modes) and the
    /// `location_tag` publisher (replay and scan) of `mode`.
    pub fn new(settings: &Settings, topics: &TopicNames, mode: InputMode) -> Result<(DdsNode, Option<DdsInput>)> {
        let domain = match std::env::var("ROS_DOMAIN_ID") {
            Ok(v) if !v.trim().is_empty() => v.trim().parse::<u16>().ok().filter(|d| *d <= 232).ok_or_else(|| NodeError::Param {
                name: "ROS_DOMAIN_ID",
                value: v.clone(),
                why: "a domain id 0-232".into(),
            })?,
            _ => 0,
        };
        let context = Context::with_options(ContextOptions::new().domain_id(domain)).map_err(dds("joining the DDS domain"))?;
        let ns = settings.namespace.trim_end_matches(NODE_NAME).trim_end_matches('/');
        let node_name = NodeName::new(if ns.is_empty() { "/" } else { ns }, NODE_NAME).map_err(dds("node name"))?;
        let (param_tx, param_sets) = std::sync::mpsc::channel();
        let options = node_options(settings, mode != InputMode::Replay, param_tx);
        let mut node = context.new_node(node_name, options).map_err(dds("creating the node"))?;
        if let Ok(spinner) = node.spinner() {
            // Graph and parameter services; the pub/sub below works without it.
            std::thread::Builder::new()
                .name("ros2-spinner".into())
                .spawn(move || {
                    let _ = futures::executor::block_on(spinner.spin());
                })
                .map_err(|e| NodeError::Dds(format!("spinner thread: {e}")))?;
        }
        fn publisher<T: RosMessage>(node: &mut ros2_client::Node, topic: &str, qos: QosProfile) -> Result<Publisher<T>> {
            let name = Name::parse(topic).map_err(dds(topic))?;
            let t = node.create_topic(&name, type_name::<T>(), &qos).map_err(dds(topic))?;
            node.create_publisher::<T>(&t, None).map_err(dds(topic))
        }
        fn subscription<T: RosMessage + 'static>(node: &mut ros2_client::Node, topic: &str, qos: QosProfile) -> Result<Subscription<T>> {
            let name = Name::parse(topic).map_err(dds(topic))?;
            let t = node.create_topic(&name, type_name::<T>(), &qos).map_err(dds(topic))?;
            node.create_subscription::<T>(&t, None).map_err(dds(topic))
        }
        let latched = || reliable(1, Durability::TransientLocal);
        let pose = publisher(&mut node, &topics.pose, reliable(10, Durability::Volatile))?;
        let particles = publisher(&mut node, &topics.particles, reliable(1, Durability::Volatile))?;
        let tf = publisher(&mut node, &topics.tf, reliable(100, Durability::Volatile))?;
        let tf_static = publisher(&mut node, &topics.tf_static, latched())?;
        let distances = publisher(&mut node, &topics.distances, reliable(10, Durability::Volatile))?;
        let markers = publisher(&mut node, &topics.markers, latched())?;
        let beacons = publisher(&mut node, &topics.beacons, latched())?;
        let map = publisher(&mut node, &topics.map, latched())?;
        // location_tag: published when replaying or scanning, subscribed when live from the graph.
        let tag = match mode {
            InputMode::Replay | InputMode::Scan => Some(publisher(&mut node, &topics.location_tag, reliable(100, Durability::Volatile))?),
            InputMode::Subscribe => None,
        };
        let input = match mode {
            InputMode::Replay => None,
            InputMode::Subscribe | InputMode::Scan => {
                let tag_in = match mode {
                    InputMode::Subscribe => Some(subscription(&mut node, &topics.location_tag, best_effort(100))?),
                    _ => None,
                };
                let odom_in = match settings.params.odom_source.as_str() {
                    "tf" => OdomInput::Tf {
                        sub: subscription(&mut node, &topics.tf, best_effort(100))?,
                        parent: settings.params.odom_frame.clone(),
                        child: settings.params.base_frame.clone(),
                    },
                    _ => OdomInput::Topic(subscription(&mut node, &topics.odom, best_effort(50))?),
                };
                // The supervisor publishes /initialpose for AMCL; it must not read its own.
                let initial_in = match settings.supervisor {
                    None => Some(subscription(&mut node, &topics.initialpose, best_effort(10))?),
                    Some(_) => None,
                };
                // Fused: the laser, the latched map (unless the node reads a map
                // file) and the mounts; nav2_amcl's QoS (sensor data for /scan).
                let fused = match &settings.fused {
                    None => None,
                    Some(_) => Some(FusedInput {
                        scan: subscription(&mut node, &topics.scan, best_effort(5))?,
                        map: match settings.params.map_file.is_empty() {
                            true => Some(subscription(&mut node, &topics.map, latched_in(1))?),
                            false => None,
                        },
                        tf_static: subscription(&mut node, &topics.tf_static, latched_in(100))?,
                    }),
                };
                let clock = match settings.params.use_sim_time {
                    true => Some(subscription(&mut node, &topics.clock, best_effort(1))?),
                    false => None,
                };
                let services = match &settings.fused {
                    None => None,
                    Some(_) => Some(Services::create(&mut node, if ns.is_empty() { "/" } else { ns })?),
                };
                let lifecycle = match settings.params.managed {
                    false => None,
                    true => Some(LifecycleServers::create(&mut node, ns, settings.params.autostart)?),
                };
                Some(DdsInput { tag_in, odom_in, initial_in, fused, services, lifecycle, param_sets, clock, sim_time: None, undecodable: Undecodable::default() })
            }
        };
        let initialpose = match settings.supervisor {
            Some(_) => Some(publisher(&mut node, &topics.initialpose, reliable(10, Durability::Volatile))?),
            None => None,
        };
        let amcl = match &settings.fused {
            Some(_) => Some(AmclPublishers {
                pose: publisher(&mut node, &topics.amcl_pose, latched())?,
                cloud: publisher(&mut node, &topics.amcl_cloud, best_effort(1))?,
                poses: publisher(&mut node, &topics.amcl_poses, reliable(1, Durability::Volatile))?,
            }),
            None => None,
        };
        Ok((DdsNode { node, pose, particles, tf, tf_static, distances, markers, beacons, map, tag, initialpose, amcl, _context: context }, input))
    }

    /// Subscribes the supervised localizer's pose (`topics.amcl_pose`, best
    /// effort so it matches nav2_amcl's reliable transient-local writer and
    /// any other), for [`crate::node::Node::with_amcl_source`].
    pub fn subscribe_amcl(&mut self, topics: &TopicNames) -> Result<DdsAmcl> {
        let name = Name::parse(&topics.amcl_pose).map_err(dds(&topics.amcl_pose))?;
        let t = self.node.create_topic(&name, type_name::<PoseWithCovarianceStamped>(), &best_effort(10)).map_err(dds(&topics.amcl_pose))?;
        let sub = self.node.create_subscription::<PoseWithCovarianceStamped>(&t, None).map_err(dds(&topics.amcl_pose))?;
        Ok(DdsAmcl { sub, undecodable: 0 })
    }

    /// Waits until `bl_pose` has at least one matched subscriber or
    /// `timeout` passes; gives the count.
    pub fn wait_for_pose_subscribers(&self, timeout: Duration) -> usize {
        let start = Instant::now();
        loop {
            let n = self.pose.get_subscription_count(&self.node);
            if n > 0 || start.elapsed() >= timeout {
                return n;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Sink for DdsNode {
    fn send(&mut self, topic: &str, out: &Out) -> Result<()> {
        let e = |e: ros2_client::WriteError<_>| NodeError::Dds(format!("publishing on {topic}: {e:?}"));
        match out {
            Out::Pose(m) => self.pose.publish((**m).clone()).map_err(|x| e(x.forget_data())),
            Out::Particles(m) => self.particles.publish(m.clone()).map_err(|x| e(x.forget_data())),
            Out::Tf(m) => self.tf.publish(m.clone()).map_err(|x| e(x.forget_data())),
            Out::TfStatic(m) => self.tf_static.publish(m.clone()).map_err(|x| e(x.forget_data())),
            Out::Distances(m) => self.distances.publish(m.clone()).map_err(|x| e(x.forget_data())),
            Out::Markers(m) => self.markers.publish(m.clone()).map_err(|x| e(x.forget_data())),
            Out::Beacons(m) => self.beacons.publish(m.clone()).map_err(|x| e(x.forget_data())),
            Out::Map(m) => self.map.publish((**m).clone()).map_err(|x| e(x.forget_data())),
            Out::Tag(m) => match &self.tag {
                Some(p) => p.publish(m.clone()).map_err(|x| e(x.forget_data())),
                None => Ok(()),
            },
            Out::InitialPose(m) => match &self.initialpose {
                Some(p) => p.publish((**m).clone()).map_err(|x| e(x.forget_data())),
                None => Ok(()),
            },
            Out::AmclPose(m) => match &self.amcl {
                Some(a) => a.pose.publish((**m).clone()).map_err(|x| e(x.forget_data())),
                None => Ok(()),
            },
            Out::ParticleCloud(m) => match &self.amcl {
                Some(a) => a.cloud.publish((**m).clone()).map_err(|x| e(x.forget_data())),
                None => Ok(()),
            },
            Out::AmclPoses(m) => match &self.amcl {
                Some(a) => a.poses.publish(m.clone()).map_err(|x| e(x.forget_data())),
                None => Ok(()),
            },
        }
    }
}

impl Source for DdsInput {
    fn poll(&mut self, tags: &mut Vec<LocationTag>, odom: &mut Vec<Odometry>) -> Result<()> {
        // A sample that does not decode is counted and skipped; it never stops the node.
        if let Some(sub) = &self.tag_in {
            take_all(sub, tags, &mut self.undecodable.location_tag);
        }
        match &self.odom_in {
            OdomInput::Topic(sub) => take_all(sub, odom, &mut self.undecodable.odom),
            OdomInput::Tf { sub, parent, child } => {
                let mut tfs = Vec::new();
                take_all(sub, &mut tfs, &mut self.undecodable.odom);
                // odom -> base_link transforms as odometry poses (others, such as our own map -> odom, are not odometry).
                let ours = |t: &&beaconloc_bag::msg::geometry_msgs::TransformStamped| {
                    t.header.frame_id.trim_start_matches('/') == parent && t.child_frame_id.trim_start_matches('/') == child
                };
                odom.extend(tfs.iter().flat_map(|m| m.transforms.iter().filter(ours)).map(odometry_of_tf));
            }
        }
        Ok(())
    }

    fn poll_initial_poses(&mut self, poses: &mut Vec<PoseWithCovarianceStamped>) -> Result<()> {
        if let Some(sub) = &self.initial_in {
            take_all(sub, poses, &mut self.undecodable.initialpose);
        }
        Ok(())
    }

    fn poll_fused(&mut self, scans: &mut Vec<LaserScan>, maps: &mut Vec<OccupancyGrid>, tf_static: &mut Vec<TFMessage>) -> Result<()> {
        if let Some(f) = &self.fused {
            take_all(&f.scan, scans, &mut self.undecodable.fused);
            if let Some(m) = &f.map {
                take_all(m, maps, &mut self.undecodable.fused);
            }
            take_all(&f.tf_static, tf_static, &mut self.undecodable.fused);
        }
        Ok(())
    }

    fn poll_commands(&mut self, commands: &mut Vec<Command>) -> Result<()> {
        commands.extend(self.param_sets.try_iter().take(MAX_TAKE_PER_POLL).map(|(n, v)| Command::SetParameter(n, v)));
        if let Some(l) = &mut self.lifecycle {
            l.poll(commands, &mut self.undecodable.services);
        }
        let Some(s) = &self.services else { return Ok(()) };
        // Each call is answered once queued: the loop applies it before its next input.
        let bad = &mut self.undecodable.services;
        serve(&s.reinit, commands, bad, |_| Command::ReinitializeGlobal);
        serve(&s.nomotion, commands, bad, |_| Command::NomotionUpdate);
        serve(&s.initial, commands, bad, |r| Command::SetInitialPose(Box::new(r.pose)));
        Ok(())
    }

    fn sim_time(&mut self) -> Option<f64> {
        if let Some(sub) = &self.clock {
            let mut ticks = Vec::new();
            take_all(sub, &mut ticks, &mut self.undecodable.fused);
            // The latest valid time; a clock going backwards (a replay restarted) is followed.
            if let Some(c) = ticks.iter().rev().find(|c| c.clock.nanosec < 1_000_000_000) {
                self.sim_time = Some(c.clock.as_secs_f64());
            }
        }
        self.sim_time
    }
}

/// The `amcl_pose` subscription of a supervising node.
pub struct DdsAmcl {
    sub: Subscription<PoseWithCovarianceStamped>,
    undecodable: usize,
}

impl DdsAmcl {
    /// The `amcl_pose` samples skipped so far because they did not decode.
    pub fn undecodable(&self) -> usize {
        self.undecodable
    }
}

impl AmclSource for DdsAmcl {
    fn poll_amcl(&mut self, poses: &mut Vec<PoseWithCovarianceStamped>) -> Result<()> {
        // As for the inputs: a sample that does not decode is counted and skipped.
        take_all(&self.sub, poses, &mut self.undecodable);
        Ok(())
    }
}
