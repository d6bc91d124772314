"""A ROS 2 peer over DDS for `beaconloc ros`, with Cyclone DDS (PyPI cyclonedds).

Its own IDL types carry the ROS 2 DDS type names (pkg::msg::dds_::Type_) and
XCDR1 (the representation rmw uses); topics carry the rt/ prefix. It starts the
node (same network namespace), waits for discovery to match both ways, publishes
nav_msgs/Odometry and beaconloc_msgs/LocationTag for a robot parked at (2, 3)
with the exact RSSI of the beacons' models, collects what the node publishes,
and prints it as JSON.

usage: dds_peer.py --lifecycle BEACONLOC PARAMS.yaml BEACONS.csv
           (drive a managed node through its lifecycle services, feeding it
           throughout; report what it published in each state)
       dds_peer.py --fused BEACONLOC PARAMS.yaml BEACONS.csv SCENARIO START SPEED
           (stand in for the robot and nav2's map_server for `ros --scan` with
           `localizer: fused`: the map latched before the node starts, then
           the scenario's scans, odometry, tf and /clock from START (unix time)
           at SPEED x; collect amcl_pose, map -> odom and the particle clouds)
       dds_peer.py --scan-chain BEACONLOC PARAMS.yaml BEACONS.csv READY_FILE SECONDS [only]
           (the node scans BLE itself, `ros --scan`: publish odometry for the robot
           parked at the origin of odom, write READY_FILE once matched both ways,
           collect location_tag and bl_pose for SECONDS; `only`: the node runs
           with --scan-only and only location_tag is awaited)
       dds_peer.py [--garbage] BEACONLOC PARAMS.yaml BEACONS.csv
           (--garbage: first publish GARBAGE_PER_TOPIC samples of random bytes, under
           the ROS type names, on location_tag, odom and amcl_pose, from a second
           participant, then the valid messages; reports what was sent)
       dds_peer.py --replay BEACONLOC SCENARIO   (subscribe bl_pose while the node replays SCENARIO)
       dds_peer.py --supervise far|agree BEACONLOC SCENARIO PARAMS.yaml
           (stand in for nav2_amcl while the node replays SCENARIO with --supervise:
           publish amcl_pose stamped like the node's latest bl_pose, 10 m away from
           it (far) until an /initialpose arrives and at it afterwards, or at it from
           the start (agree); collect bl_pose and /initialpose)
"""
import json
import math
import subprocess
import sys
import time
from dataclasses import dataclass, field

from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float32, float64, int8, int32, int64, sequence, uint8, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose
    covariance: array[float64, 36]


@dataclass
class PoseWithCovarianceStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovarianceStamped_"):
    header: Header
    pose: PoseWithCovariance


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3
    angular: Vector3


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist
    covariance: array[float64, 36]


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header
    child_frame_id: str
    pose: PoseWithCovariance
    twist: TwistWithCovariance


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3
    rotation: Quaternion


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header
    child_frame_id: str
    transform: Transform


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped]


@dataclass
class LocationTag(IdlStruct, typename="beaconloc_msgs::msg::dds_::LocationTag_"):
    header: Header
    tag_id: str
    group_id: uint32
    rssi: float64


@dataclass
class BeaconDistance(IdlStruct, typename="beaconloc_msgs::msg::dds_::BeaconDistance_"):
    tag_id: str
    rssi: float64
    distance: float64
    distance_sigma: float64
    position: Point


@dataclass
class BeaconDistances(IdlStruct, typename="beaconloc_msgs::msg::dds_::BeaconDistances_"):
    header: Header
    filter: str
    beacons: sequence[BeaconDistance]


@dataclass
class LaserScan(IdlStruct, typename="sensor_msgs::msg::dds_::LaserScan_"):
    header: Header
    angle_min: float32
    angle_max: float32
    angle_increment: float32
    time_increment: float32
    scan_time: float32
    range_min: float32
    range_max: float32
    ranges: sequence[float32]
    intensities: sequence[float32]


@dataclass
class MapMetaData(IdlStruct, typename="nav_msgs::msg::dds_::MapMetaData_"):
    map_load_time: Time
    resolution: float32
    width: uint32
    height: uint32
    origin: Pose


@dataclass
class OccupancyGrid(IdlStruct, typename="nav_msgs::msg::dds_::OccupancyGrid_"):
    header: Header
    info: MapMetaData
    data: sequence[int8]


@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time


@dataclass
class Particle(IdlStruct, typename="nav2_msgs::msg::dds_::Particle_"):
    pose: Pose
    weight: float64


@dataclass
class ParticleCloud(IdlStruct, typename="nav2_msgs::msg::dds_::ParticleCloud_"):
    header: Header
    particles: sequence[Particle]


@dataclass
class PoseArray(IdlStruct, typename="geometry_msgs::msg::dds_::PoseArray_"):
    header: Header
    poses: sequence[Pose]


# Services (RPC over DDS, the "enhanced" mapping of rmw_fastrtps: no header
# in the payload; one call at a time, so a reply pairs with its request).
@dataclass
class EmptyRequest(IdlStruct, typename="std_srvs::srv::dds_::Empty_Request_"):
    structure_needs_at_least_one_member: uint8


@dataclass
class EmptyResponse(IdlStruct, typename="std_srvs::srv::dds_::Empty_Response_"):
    structure_needs_at_least_one_member: uint8


@dataclass
class SetInitialPoseRequest(IdlStruct, typename="nav2_msgs::srv::dds_::SetInitialPose_Request_"):
    pose: PoseWithCovarianceStamped


@dataclass
class SetInitialPoseResponse(IdlStruct, typename="nav2_msgs::srv::dds_::SetInitialPose_Response_"):
    structure_needs_at_least_one_member: uint8


@dataclass
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: uint8
    bool_value: bool
    integer_value: int64
    double_value: float64
    string_value: str
    byte_array_value: sequence[uint8]
    bool_array_value: sequence[bool]
    integer_array_value: sequence[int64]
    double_array_value: sequence[float64]
    string_array_value: sequence[str]


@dataclass
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str
    value: ParameterValue


@dataclass
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool
    reason: str


@dataclass
class GetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    names: sequence[str]


@dataclass
class GetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    values: sequence[ParameterValue]


@dataclass
class SetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    parameters: sequence[Parameter]


@dataclass
class SetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    results: sequence[SetParametersResult]


@dataclass
class ListParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::ListParametersResult_"):
    names: sequence[str]
    prefixes: sequence[str]


@dataclass
class ListParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Request_"):
    prefixes: sequence[str]
    depth: uint64


@dataclass
class ListParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Response_"):
    result: ListParametersResult


@dataclass
class LcTransition(IdlStruct, typename="lifecycle_msgs::msg::dds_::Transition_"):
    id: uint8
    label: str


@dataclass
class LcState(IdlStruct, typename="lifecycle_msgs::msg::dds_::State_"):
    id: uint8
    label: str


@dataclass
class ChangeStateRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::ChangeState_Request_"):
    transition: LcTransition


@dataclass
class ChangeStateResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::ChangeState_Response_"):
    success: bool


@dataclass
class GetStateRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetState_Request_"):
    structure_needs_at_least_one_member: uint8


@dataclass
class GetStateResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetState_Response_"):
    current_state: LcState


@dataclass
class TransitionDescription(IdlStruct, typename="lifecycle_msgs::msg::dds_::TransitionDescription_"):
    transition: LcTransition
    start_state: LcState
    goal_state: LcState


@dataclass
class GetAvailableTransitionsRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetAvailableTransitions_Request_"):
    structure_needs_at_least_one_member: uint8


@dataclass
class GetAvailableTransitionsResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetAvailableTransitions_Response_"):
    available_transitions: sequence[TransitionDescription]


@dataclass
class TransitionEvent(IdlStruct, typename="lifecycle_msgs::msg::dds_::TransitionEvent_"):
    timestamp: uint64
    transition: LcTransition
    start_state: LcState
    goal_state: LcState


def lifecycle(exe, params, beacons):
    """Drive a managed node (managed: true, autostart: false) as nav2's
    lifecycle_manager would, feeding advertisements and odometry throughout:
    report what it published in each state, the service answers and the
    transition events."""
    node = subprocess.Popen([exe, "ros", "--params", params, "--beacons", beacons, "--duration", "60"], stderr=subprocess.PIPE, text=True)
    dp = DomainParticipant(0)
    wq = Qos(RELIABLE, Policy.History.KeepLast(100), XCDR1)
    rq = Qos(RELIABLE, Policy.History.KeepLast(1000), XCDR1)
    latched = Qos(RELIABLE, Policy.Durability.TransientLocal, Policy.History.KeepLast(10), XCDR1)
    tag_w = DataWriter(dp, Topic(dp, "rt/beacon_localization/location_tag", LocationTag), qos=wq)
    odom_w = DataWriter(dp, Topic(dp, "rt/odom", Odometry), qos=wq)
    pose_r = DataReader(dp, Topic(dp, "rt/beacon_localization/bl_pose", PoseWithCovarianceStamped), qos=rq)
    tfs_r = DataReader(dp, Topic(dp, "rt/tf_static", TFMessage), qos=latched)
    event_r = DataReader(dp, Topic(dp, "rt/beacon_localization/transition_event", TransitionEvent), qos=rq)
    change = ServiceClient(dp, "beacon_localization/change_state", ChangeStateRequest, ChangeStateResponse)
    get = ServiceClient(dp, "beacon_localization/get_state", GetStateRequest, GetStateResponse)
    avail = ServiceClient(dp, "beacon_localization/get_available_transitions", GetAvailableTransitionsRequest, GetAvailableTransitionsResponse)
    deadline = time.time() + 30
    while time.time() < deadline:
        if tag_w.get_matched_subscriptions() and odom_w.get_matched_subscriptions() and pose_r.get_matched_publications() and change.ready() and get.ready():
            break
        time.sleep(0.05)
    else:
        node.kill()
        raise SystemExit("no DDS match with the node within 30 s: " + node.stderr.read())
    poses, tf_static, events = [], [], []

    def drain():
        now = time.time()
        poses.extend(now for p in pose_r.take(N=1000) if isinstance(p, PoseWithCovarianceStamped))
        tf_static.extend(now for t in tfs_r.take(N=100) if isinstance(t, TFMessage))
        events.extend([e.transition.id, e.transition.label, e.start_state.id, e.goal_state.id] for e in event_r.take(N=100) if isinstance(e, TransitionEvent))

    def feed(seconds):
        end = time.time() + seconds
        while time.time() < end:
            now = time.time()
            stamp = Time(sec=int(now), nanosec=int((now % 1) * 1e9))
            for b in BEACONS:
                tag_w.write(LocationTag(header=Header(stamp=stamp, frame_id="base_link"), tag_id=b, group_id=7, rssi=rssi_at(b)))
            stamp_o = Time(sec=stamp.sec, nanosec=stamp.nanosec + 1000 if stamp.nanosec < 999_000_000 else stamp.nanosec)
            odom_w.write(odometry(stamp_o))
            drain()
            time.sleep(0.1)

    def state():
        return get.call(GetStateRequest(structure_needs_at_least_one_member=0)).current_state.id

    def go(tid):
        return change.call(ChangeStateRequest(transition=LcTransition(id=tid, label=""))).success

    steps = {"initial_state": state()}
    feed(1.5)
    drain()
    steps["poses_unconfigured"] = len(poses)
    steps["activate_unconfigured"] = go(3)
    steps["configure"] = go(1)
    steps["state_after_configure"] = state()
    feed(1.5)
    steps["poses_inactive"] = len(poses)
    steps["tf_static_inactive"] = len(tf_static)
    steps["available_inactive"] = sorted(t.transition.label for t in avail.call(GetAvailableTransitionsRequest(structure_needs_at_least_one_member=0)).available_transitions)
    steps["activate"] = go(3)
    steps["state_after_activate"] = state()
    n0 = len(poses)
    feed(3.0)
    steps["poses_active"] = len(poses) - n0
    steps["tf_static_active"] = len(tf_static)
    steps["deactivate"] = go(4)
    t_off = time.time()
    feed(2.0)
    drain()
    steps["poses_after_deactivate"] = sum(1 for t in poses if t > t_off + 0.5)
    steps["cleanup"] = go(2)
    steps["state_after_cleanup"] = state()
    steps["shutdown"] = go(5)
    try:
        _, err = node.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        err = stop(node)
    drain()
    print(json.dumps({"node_exit": node.returncode, "node_stderr": err, "steps": steps, "events": events}))


def param_value(v):
    """rcl_interfaces/ParameterValue of a Python bool, int, float or str."""
    kind = {bool: 1, int: 2, float: 3, str: 4}[type(v)]
    return ParameterValue(type=kind, bool_value=v if kind == 1 else False, integer_value=v if kind == 2 else 0,
                          double_value=v if kind == 3 else 0.0, string_value=v if kind == 4 else "",
                          byte_array_value=[], bool_array_value=[], integer_array_value=[], double_array_value=[], string_array_value=[])


def plain(v):
    return [None, v.bool_value, v.integer_value, v.double_value, v.string_value][v.type] if v.type <= 4 else list(v.double_array_value)


class ServiceClient:
    """A client of one service: rq/<name>Request out, rr/<name>Reply in."""

    def __init__(self, dp, name, req, resp):
        q = Qos(RELIABLE, Policy.History.KeepLast(10), XCDR1)
        self.w = DataWriter(dp, Topic(dp, f"rq/{name}Request", req), qos=q)
        self.r = DataReader(dp, Topic(dp, f"rr/{name}Reply", resp), qos=q)
        self.resp = resp

    def ready(self):
        return bool(self.w.get_matched_subscriptions() and self.r.get_matched_publications())

    def call(self, request, timeout=10.0):
        deadline = time.time() + timeout
        while not self.ready():
            if time.time() > deadline:
                raise SystemExit("service not matched: " + self.w.topic.name)
            time.sleep(0.05)
        self.w.write(request)
        while time.time() < deadline:
            for m in self.r.take(N=10):
                if isinstance(m, self.resp):
                    return m
            time.sleep(0.01)
        raise SystemExit("no reply on " + self.r.topic.name)


def parameters_round_trip(dp):
    """ros2 param list / get / set through rcl_interfaces, as the ros2 CLI
    calls them: a live parameter set and read back, two refused sets."""
    node = "beacon_localization"
    get = ServiceClient(dp, f"{node}/get_parameters", GetParametersRequest, GetParametersResponse)
    set_ = ServiceClient(dp, f"{node}/set_parameters", SetParametersRequest, SetParametersResponse)
    lst = ServiceClient(dp, f"{node}/list_parameters", ListParametersRequest, ListParametersResponse)
    names = lst.call(ListParametersRequest(prefixes=[], depth=0)).result.names
    before = [plain(v) for v in get.call(GetParametersRequest(names=["localizer", "max_particles", "transform_tolerance"])).values]
    results = set_.call(SetParametersRequest(parameters=[
        Parameter(name="transform_tolerance", value=param_value(0.5)),
        Parameter(name="max_particles", value=param_value(100)),
        Parameter(name="publish_tf", value=param_value("yes")),
    ])).results
    after = [plain(v) for v in get.call(GetParametersRequest(names=["transform_tolerance", "max_particles"])).values]
    return {"names": list(names), "before": before, "set": [[r.successful, r.reason] for r in results], "after": after}


# Random bytes under each subscribed topic's ROS type name: what a broken or
# hostile publisher sends. The CDR body is a length and the bytes; the node
# decodes it as the real type (mostly an error, sometimes absurd values).
@dataclass
class GarbageTag(IdlStruct, typename="beaconloc_msgs::msg::dds_::LocationTag_"):
    junk: sequence[uint8]


@dataclass
class GarbageOdometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    junk: sequence[uint8]


@dataclass
class GarbagePose(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovarianceStamped_"):
    junk: sequence[uint8]


GARBAGE_PER_TOPIC = 300

XCDR1 = Policy.DataRepresentation(use_cdrv0_representation=True)
RELIABLE = Policy.Reliability.Reliable(duration(seconds=1))
BEACONS = {"A": (0.0, 0.0), "B": (6.0, 0.0), "C": (0.0, 6.0)}
ROBOT = (2.0, 3.0)


def odometry(stamp, x=0.0, qw=1.0):
    """nav_msgs/Odometry at (x, 0) with orientation (0, 0, 0, qw), zero covariances."""
    zero = [0.0] * 36
    return Odometry(header=Header(stamp=stamp, frame_id="odom"), child_frame_id="base_link",
                    pose=PoseWithCovariance(pose=Pose(position=Point(x=x, y=0.0, z=0.0),
                                                      orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=qw)), covariance=zero),
                    twist=TwistWithCovariance(twist=Twist(linear=Vector3(x=0.0, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=0.0)), covariance=zero))


def stop(node):
    """Ctrl-C to the node, then its stderr (killed if it does not end in 20 s)."""
    node.send_signal(2)
    try:
        _, err = node.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        node.kill()
        _, err = node.communicate()
    return err


def rssi_at(b):
    d = math.dist(BEACONS[b], ROBOT)
    return -59.0 - 20.0 * math.log10(d)


def replay(exe, scenario):
    dp = DomainParticipant(0)
    rq = Qos(RELIABLE, Policy.History.KeepLast(5000), XCDR1)
    pose_r = DataReader(dp, Topic(dp, "rt/beacon_localization/bl_pose", PoseWithCovarianceStamped), qos=rq)
    # The node waits for this reader before replaying: nothing is published before the match.
    node = subprocess.Popen([exe, "ros", "--replay", scenario, "--speed", "40", "--wait-subscribers", "30", "--duration", "2"],
                            stderr=subprocess.PIPE, text=True)
    poses = []
    while node.poll() is None:
        poses.extend(pose_r.take(N=1000))
        time.sleep(0.05)
    time.sleep(0.5)
    poses.extend(pose_r.take(N=5000))
    err = node.stderr.read()
    print(json.dumps({"node_exit": node.returncode, "node_stderr": err,
                      "poses": [[p.header.stamp.sec, p.header.stamp.nanosec, p.pose.pose.position.x, p.pose.pose.position.y] for p in poses if isinstance(p, PoseWithCovarianceStamped)]}))


def supervise(mode, exe, scenario, params):
    dp = DomainParticipant(0)
    rq = Qos(RELIABLE, Policy.History.KeepLast(5000), XCDR1)
    pose_r = DataReader(dp, Topic(dp, "rt/beacon_localization/bl_pose", PoseWithCovarianceStamped), qos=rq)
    init_r = DataReader(dp, Topic(dp, "rt/initialpose", PoseWithCovarianceStamped), qos=rq)
    # nav2_amcl publishes amcl_pose reliable, transient local, keep last 1.
    amcl_w = DataWriter(dp, Topic(dp, "rt/amcl_pose", PoseWithCovarianceStamped),
                        qos=Qos(RELIABLE, Policy.Durability.TransientLocal, Policy.History.KeepLast(1), XCDR1))
    node = subprocess.Popen([exe, "ros", "--replay", scenario, "--supervise", "--params", params, "--speed", "10",
                             "--wait-subscribers", "30", "--duration", "1"], stderr=subprocess.PIPE, text=True)
    # The node waits for the bl_pose reader; wait for it to read amcl_pose too.
    deadline = time.time() + 30
    while time.time() < deadline and not amcl_w.get_matched_subscriptions():
        time.sleep(0.02)
    poses, inits, amcl_sent = [], [], 0
    cov = [0.0] * 36
    cov[0] = cov[7] = 0.0025
    cov[35] = 0.01
    while node.poll() is None:
        poses.extend(p for p in pose_r.take(N=1000) if isinstance(p, PoseWithCovarianceStamped))
        inits.extend(p for p in init_r.take(N=100) if isinstance(p, PoseWithCovarianceStamped))
        if poses:
            last = poses[-1]
            off = 10.0 if mode == "far" and not inits else 0.0
            amcl_w.write(PoseWithCovarianceStamped(
                header=Header(stamp=last.header.stamp, frame_id="map"),
                pose=PoseWithCovariance(pose=Pose(position=Point(x=last.pose.pose.position.x + off, y=last.pose.pose.position.y, z=0.0),
                                                  orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)), covariance=cov)))
            amcl_sent += 1
        time.sleep(0.02)
    time.sleep(0.3)
    poses.extend(p for p in pose_r.take(N=5000) if isinstance(p, PoseWithCovarianceStamped))
    inits.extend(p for p in init_r.take(N=100) if isinstance(p, PoseWithCovarianceStamped))
    err = node.stderr.read()

    def pwc(p):
        return [p.header.stamp.sec, p.header.stamp.nanosec, p.header.frame_id, p.pose.pose.position.x, p.pose.pose.position.y,
                p.pose.pose.orientation.z, p.pose.pose.orientation.w, list(p.pose.covariance)]

    print(json.dumps({"node_exit": node.returncode, "node_stderr": err, "amcl_sent": amcl_sent,
                      "poses": [pwc(p) for p in poses], "initialposes": [pwc(p) for p in inits]}))


def send_garbage(wq):
    """GARBAGE_PER_TOPIC random samples on each subscribed topic, from a
    participant of its own (its types clash with the valid ones by name)."""
    import random
    rng = random.Random(15)
    gp = DomainParticipant(0)
    writers = {
        "location_tag": DataWriter(gp, Topic(gp, "rt/beacon_localization/location_tag", GarbageTag), qos=wq),
        "odom": DataWriter(gp, Topic(gp, "rt/odom", GarbageOdometry), qos=wq),
        "amcl_pose": DataWriter(gp, Topic(gp, "rt/amcl_pose", GarbagePose), qos=wq),
    }
    deadline = time.time() + 30
    while time.time() < deadline and not all(w.get_matched_subscriptions() for w in writers.values()):
        time.sleep(0.05)
    matched = {name: len(w.get_matched_subscriptions()) for name, w in writers.items()}
    sent = {name: 0 for name in writers}
    for k in range(GARBAGE_PER_TOPIC):
        for name, w in writers.items():
            cls = {"location_tag": GarbageTag, "odom": GarbageOdometry, "amcl_pose": GarbagePose}[name]
            n = rng.choice([0, 1, 3, 7, 8, 16, 40, 100, 400, rng.randrange(0, 2000)])
            w.write(cls(junk=[rng.randrange(256) for _ in range(n)]))
            sent[name] += 1
        time.sleep(0.003)
    time.sleep(0.5)
    return {"matched": matched, "sent": sent, "participant": gp, "writers": writers}


def scan_chain(exe, params, beacons, ready_file, seconds, only=""):
    seconds = float(seconds)
    extra = ["--scan-only"] if only == "only" else []
    node = subprocess.Popen([exe, "ros", "--scan", *extra, "--params", params, "--beacons", beacons, "--duration", str(seconds + 8)],
                            stderr=subprocess.PIPE, text=True)
    dp = DomainParticipant(0)
    wq = Qos(RELIABLE, Policy.History.KeepLast(100), XCDR1)
    rq = Qos(RELIABLE, Policy.History.KeepLast(5000), XCDR1)
    odom_w = DataWriter(dp, Topic(dp, "rt/odom", Odometry), qos=wq)
    tag_r = DataReader(dp, Topic(dp, "rt/beacon_localization/location_tag", LocationTag), qos=rq)
    pose_r = DataReader(dp, Topic(dp, "rt/beacon_localization/bl_pose", PoseWithCovarianceStamped), qos=rq)
    deadline = time.time() + 30
    while time.time() < deadline:
        if tag_r.get_matched_publications() and (only == "only" or (odom_w.get_matched_subscriptions() and pose_r.get_matched_publications())):
            break
        time.sleep(0.05)
    else:
        node.kill()
        raise SystemExit("no DDS match with the node within 30 s: " + node.stderr.read())
    open(ready_file, "w").write("ready\n")
    tags, poses, sent_odom = [], [], []
    arrivals = []

    def drain():
        tags.extend(t for t in tag_r.take(N=1000) if isinstance(t, LocationTag))
        got = [p for p in pose_r.take(N=1000) if isinstance(p, PoseWithCovarianceStamped)]
        poses.extend(got)
        arrivals.extend(time.time() for _ in got)

    end = time.time() + seconds
    next_odom = time.time()
    while time.time() < end:
        now = time.time()
        if now >= next_odom:
            next_odom += 0.1
            stamp = Time(sec=int(now), nanosec=int((now % 1) * 1e9))
            odom_w.write(odometry(stamp))
            sent_odom.append([stamp.sec, stamp.nanosec])
        # Poses taken every 2 ms: their arrival times are the latency measurement's.
        drain()
        time.sleep(0.002)
    end = time.time() + 2
    while time.time() < end:
        drain()
        time.sleep(0.002)
    err = stop(node)
    print(json.dumps({
        "node_exit": node.returncode, "node_stderr": err, "sent_odom": sent_odom,
        "tags": [[t.header.stamp.sec, t.header.stamp.nanosec, t.header.frame_id, t.tag_id, t.group_id, t.rssi] for t in tags],
        "poses": [[p.header.stamp.sec, p.header.stamp.nanosec, p.pose.pose.position.x, p.pose.pose.position.y, a] for p, a in zip(poses, arrivals)],
    }))


SIM_OFFSET_S = 1000.0


def stamp_of(t):
    t += SIM_OFFSET_S
    sec = int(math.floor(t))
    return Time(sec=sec, nanosec=min(int(round((t - sec) * 1e9)), 999_999_999))


def secs(stamp):
    return stamp.sec + stamp.nanosec * 1e-9 - SIM_OFFSET_S


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def quat(theta):
    return Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2.0), w=math.cos(theta / 2.0))


def read_csv(path):
    import csv
    with open(path) as f:
        return list(csv.DictReader(f))


def read_map(folder):
    """map.yaml + its 8-bit PGM as nav2's map_server publishes it (trinary:
    occupied 100, free 0, unknown -1; rows from the bottom)."""
    # map_server's flat `key: value` YAML (the venv has no YAML library).
    meta = {}
    for line in open(folder + "/map.yaml"):
        key, _, value = line.split("#")[0].partition(":")
        value = value.strip()
        if not key.strip() or not value:
            continue
        if value.startswith("["):
            meta[key.strip()] = [float(x) for x in value.strip("[]").split(",")]
        else:
            try:
                meta[key.strip()] = float(value) if any(c in value for c in ".e") else int(value)
            except ValueError:
                meta[key.strip()] = value.strip("'\"")
    raw = open(folder + "/" + meta["image"], "rb").read()
    # P5 header: magic, width, height, maxval, then one byte per pixel.
    fields, pos = [], 0
    while len(fields) < 4:
        while raw[pos:pos + 1].isspace():
            pos += 1
        if raw[pos:pos + 1] == b"#":
            pos = raw.index(b"\n", pos)
            continue
        end = pos
        while not raw[end:end + 1].isspace():
            end += 1
        fields.append(raw[pos:end])
        pos = end
    pos += 1
    w, h, maxval = int(fields[1]), int(fields[2]), int(fields[3])
    px = raw[pos:pos + w * h]
    neg = meta.get("negate", 0)
    occ_t, free_t = meta.get("occupied_thresh", 0.65), meta.get("free_thresh", 0.196)
    data = []
    for row in range(h - 1, -1, -1):
        for col in range(w):
            v = px[row * w + col]
            p = v / maxval if neg else (maxval - v) / maxval
            data.append(100 if p > occ_t else (0 if p < free_t else -1))
    o = meta["origin"]
    return OccupancyGrid(header=Header(stamp=stamp_of(0.0), frame_id="map"),
                         info=MapMetaData(map_load_time=stamp_of(0.0), resolution=float(meta["resolution"]), width=w, height=h,
                                          origin=Pose(position=Point(x=float(o[0]), y=float(o[1]), z=0.0), orientation=quat(0.0))),
                         data=data)


def fused(exe, params, beacons, scenario, start, speed):
    """Stand in for the robot and map_server: /map (latched, before the node
    starts), /tf_static base_link -> laser, then from `start` (unix time) at
    `speed` x recorded time: /clock, /odom, /tf odom -> base_link, /scan of
    the scenario (stamps: recorded time + SIM_OFFSET_S). The advertisements
    come from the BlueZ mock, driven by the test on the same schedule.
    Collect amcl_pose, map -> odom and the particle clouds."""
    start, speed = float(start), float(speed)
    dp = DomainParticipant(0)
    latched = Qos(RELIABLE, Policy.Durability.TransientLocal, Policy.History.KeepLast(1), XCDR1)
    map_w = DataWriter(dp, Topic(dp, "rt/map", OccupancyGrid), qos=latched)
    map_w.write(read_map(scenario))
    tfs_w = DataWriter(dp, Topic(dp, "rt/tf_static", TFMessage), qos=latched)
    tfs_w.write(TFMessage(transforms=[TransformStamped(header=Header(stamp=stamp_of(0.0), frame_id="base_link"), child_frame_id="laser",
                                                       transform=Transform(translation=Vector3(x=0.0, y=0.0, z=0.0), rotation=quat(0.0)))]))
    # The map is out before the node exists: it must come from the writer's history.
    time.sleep(1.0)
    node = subprocess.Popen([exe, "ros", "--scan", "--params", params, "--beacons", beacons, "--duration", str(start - time.time() + 200)],
                            stderr=subprocess.PIPE, text=True)
    wq = Qos(RELIABLE, Policy.History.KeepLast(100), XCDR1)
    rq = Qos(RELIABLE, Policy.History.KeepLast(5000), XCDR1)
    clock_w = DataWriter(dp, Topic(dp, "rt/clock", Clock), qos=wq)
    odom_w = DataWriter(dp, Topic(dp, "rt/odom", Odometry), qos=wq)
    tf_w = DataWriter(dp, Topic(dp, "rt/tf", TFMessage), qos=wq)
    scan_w = DataWriter(dp, Topic(dp, "rt/scan", LaserScan), qos=Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5), XCDR1))
    amcl_r = DataReader(dp, Topic(dp, "rt/amcl_pose", PoseWithCovarianceStamped), qos=Qos(RELIABLE, Policy.Durability.TransientLocal, Policy.History.KeepLast(5000), XCDR1))
    tf_r = DataReader(dp, Topic(dp, "rt/tf", TFMessage), qos=rq)
    cloud_r = DataReader(dp, Topic(dp, "rt/particle_cloud", ParticleCloud), qos=Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(100), XCDR1))
    poses_r = DataReader(dp, Topic(dp, "rt/particlecloud", PoseArray), qos=rq)
    deadline = time.time() + 30
    while time.time() < deadline:
        # Odometry: /odom, or odom -> base_link on /tf (odom_source: tf).
        odom_matched = odom_w.get_matched_subscriptions() or tf_w.get_matched_subscriptions()
        if (scan_w.get_matched_subscriptions() and odom_matched and clock_w.get_matched_subscriptions()
                and amcl_r.get_matched_publications() and map_w.get_matched_subscriptions()):
            break
        time.sleep(0.05)
    else:
        node.kill()
        raise SystemExit("no DDS match with the node within 30 s: " + node.stderr.read())
    params_report = parameters_round_trip(dp)
    reinit_c = ServiceClient(dp, "reinitialize_global_localization", EmptyRequest, EmptyResponse)
    nomotion_c = ServiceClient(dp, "request_nomotion_update", EmptyRequest, EmptyResponse)
    initial_c = ServiceClient(dp, "set_initial_pose", SetInitialPoseRequest, SetInitialPoseResponse)
    matched_at = time.time()
    if matched_at > start:
        node.kill()
        raise SystemExit(f"matched {matched_at - start:.1f} s after the start")
    events = []
    for r in read_csv(scenario + "/odom.csv"):
        events.append((float(r["t"]), 0, (float(r["x"]), float(r["y"]), float(r["theta"]))))
    for r in read_csv(scenario + "/scans.csv"):
        events.append((float(r["t"]), 1, r))
    events.sort(key=lambda e: (e[0], e[1]))
    amcl, tfs, clouds, pose_arrays = [], [], [], []

    def drain():
        amcl.extend([secs(p.header.stamp), p.pose.pose.position.x, p.pose.pose.position.y, yaw_of(p.pose.pose.orientation), p.header.frame_id,
                     p.pose.covariance[0], p.pose.covariance[7], p.pose.covariance[35]]
                    for p in amcl_r.take(N=1000) if isinstance(p, PoseWithCovarianceStamped))
        for m in tf_r.take(N=1000):
            if isinstance(m, TFMessage):
                tfs.extend([t.header.frame_id, t.child_frame_id, secs(t.header.stamp), t.transform.translation.x, t.transform.translation.y,
                            yaw_of(t.transform.rotation)] for t in m.transforms if t.child_frame_id != "base_link")
        for c in cloud_r.take(N=100):
            if isinstance(c, ParticleCloud):
                xs = [p.pose.position.x for p in c.particles]
                mx = sum(xs) / max(len(xs), 1)
                spread = math.sqrt(sum((x - mx) ** 2 for x in xs) / max(len(xs), 1))
                clouds.append([secs(c.header.stamp), len(c.particles), sum(p.weight for p in c.particles), spread])
        for a in poses_r.take(N=100):
            if isinstance(a, PoseArray):
                xs = [p.position.x for p in a.poses]
                mx = sum(xs) / max(len(xs), 1)
                pose_arrays.append([secs(a.header.stamp), len(xs), math.sqrt(sum((x - mx) ** 2 for x in xs) / max(len(xs), 1))])

    while time.time() < start:
        time.sleep(0.005)
    k, last_clock = 0, -1.0
    while k < len(events):
        now = time.time()
        t_now = (now - start) * speed
        if now - last_clock >= 0.01:
            clock_w.write(Clock(clock=stamp_of(t_now)))
            last_clock = now
        while k < len(events) and events[k][0] <= t_now:
            t, kind, v = events[k]
            st = stamp_of(t)
            if kind == 0:
                x, y, th = v
                zero = [0.0] * 36
                odom_w.write(Odometry(header=Header(stamp=st, frame_id="odom"), child_frame_id="base_link",
                                      pose=PoseWithCovariance(pose=Pose(position=Point(x=x, y=y, z=0.0), orientation=quat(th)), covariance=zero),
                                      twist=TwistWithCovariance(twist=Twist(linear=Vector3(x=0.0, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=0.0)), covariance=zero)))
                tf_w.write(TFMessage(transforms=[TransformStamped(header=Header(stamp=st, frame_id="odom"), child_frame_id="base_link",
                                                                  transform=Transform(translation=Vector3(x=x, y=y, z=0.0), rotation=quat(th)))]))
            else:
                ranges = [float(x) for x in v["ranges"].split()]
                amin, inc = float(v["angle_min"]), float(v["angle_increment"])
                scan_w.write(LaserScan(header=Header(stamp=st, frame_id="laser"), angle_min=amin, angle_max=amin + inc * (len(ranges) - 1),
                                       angle_increment=inc, time_increment=0.0, scan_time=0.0, range_min=float(v["range_min"]),
                                       range_max=float(v["range_max"]), ranges=ranges, intensities=[]))
            k += 1
        drain()
        time.sleep(0.002)
    # The clock runs on a little so the node's held-back clock passes the last samples.
    end = time.time() + 3
    while time.time() < end:
        clock_w.write(Clock(clock=stamp_of((time.time() - start) * speed)))
        drain()
        time.sleep(0.01)
    # The services, after the data: set_initial_pose, then a scan with no
    # motion (request_nomotion_update makes it update); then
    # reinitialize_global_localization and another such scan.
    t_last = events[-1][0]
    last_scan = [e for e in events if e[1] == 1][-1][2]

    def scan_at(t):
        ranges = [float(x) for x in last_scan["ranges"].split()]
        amin, inc = float(last_scan["angle_min"]), float(last_scan["angle_increment"])
        scan_w.write(LaserScan(header=Header(stamp=stamp_of(t), frame_id="laser"), angle_min=amin, angle_max=amin + inc * (len(ranges) - 1),
                               angle_increment=inc, time_increment=0.0, scan_time=0.0, range_min=float(last_scan["range_min"]),
                               range_max=float(last_scan["range_max"]), ranges=ranges, intensities=[]))

    def pose_after(t):
        deadline = time.time() + 10
        while time.time() < deadline:
            clock_w.write(Clock(clock=stamp_of(t + 2.0)))
            drain()
            got = [a for a in amcl if abs(a[0] - t) < 1e-6]
            if got:
                return got[0]
            time.sleep(0.02)
        return None

    cov = [0.0] * 36
    cov[0] = cov[7] = 0.01
    cov[35] = 0.01
    target = PoseWithCovarianceStamped(header=Header(stamp=stamp_of(t_last + 1.0), frame_id="map"), pose=PoseWithCovariance(
        pose=Pose(position=Point(x=3.0, y=3.0, z=0.0), orientation=quat(0.0)), covariance=cov))
    services = {"set_initial_pose": initial_c.call(SetInitialPoseRequest(pose=target)) is not None,
                "request_nomotion_update": nomotion_c.call(EmptyRequest(structure_needs_at_least_one_member=0)) is not None}
    time.sleep(0.2)
    scan_at(t_last + 1.0)
    services["after_initial_pose"] = pose_after(t_last + 1.0)
    services["reinitialize_global_localization"] = reinit_c.call(EmptyRequest(structure_needs_at_least_one_member=0)) is not None
    nomotion_c.call(EmptyRequest(structure_needs_at_least_one_member=0))
    time.sleep(0.2)
    scan_at(t_last + 2.0)
    services["after_global"] = pose_after(t_last + 2.0)
    err = stop(node)
    drain()
    print(json.dumps({"node_exit": node.returncode, "node_stderr": err, "matched_before_start_s": start - matched_at,
                      "amcl": amcl, "tf": tfs, "clouds": clouds, "pose_arrays": pose_arrays, "parameters": params_report,
                      "services": services, "t_last": t_last}))


def main():
    if sys.argv[1] == "--lifecycle":
        return lifecycle(*sys.argv[2:5])
    if sys.argv[1] == "--fused":
        return fused(*sys.argv[2:8])
    if sys.argv[1] == "--scan-chain":
        return scan_chain(*sys.argv[2:8])
    if sys.argv[1] == "--replay":
        return replay(sys.argv[2], sys.argv[3])
    if sys.argv[1] == "--supervise":
        return supervise(*sys.argv[2:6])
    garbage = sys.argv[1] == "--garbage"
    if garbage:
        sys.argv.pop(1)
    initialpose = sys.argv[1] == "--initialpose"
    if initialpose:
        sys.argv.pop(1)
    exe, params, beacons = sys.argv[1:4]
    node = subprocess.Popen([exe, "ros", "--params", params, "--beacons", beacons, "--duration", "30"],
                            stderr=subprocess.PIPE, text=True)
    dp = DomainParticipant(0)
    wq = Qos(RELIABLE, Policy.History.KeepLast(100), XCDR1)
    rq = Qos(RELIABLE, Policy.History.KeepLast(1000), XCDR1)
    latched = Qos(RELIABLE, Policy.Durability.TransientLocal, Policy.History.KeepLast(10), XCDR1)
    tag_w = DataWriter(dp, Topic(dp, "rt/beacon_localization/location_tag", LocationTag), qos=wq)
    odom_w = DataWriter(dp, Topic(dp, "rt/odom", Odometry), qos=wq)
    pose_r = DataReader(dp, Topic(dp, "rt/beacon_localization/bl_pose", PoseWithCovarianceStamped), qos=rq)
    dist_r = DataReader(dp, Topic(dp, "rt/beacon_localization/distances/ab", BeaconDistances), qos=rq)
    tf_r = DataReader(dp, Topic(dp, "rt/tf", TFMessage), qos=rq)
    tfs_r = DataReader(dp, Topic(dp, "rt/tf_static", TFMessage), qos=latched)
    init_w = DataWriter(dp, Topic(dp, "rt/initialpose", PoseWithCovarianceStamped), qos=wq) if initialpose else None
    init_sent = []

    # The first samples are lost if sent before discovery matches: wait for both directions.
    deadline = time.time() + 30
    while time.time() < deadline:
        if (tag_w.get_matched_subscriptions() and odom_w.get_matched_subscriptions()
                and pose_r.get_matched_publications() and tfs_r.get_matched_publications()
                and (init_w is None or init_w.get_matched_subscriptions())):
            break
        time.sleep(0.05)
    else:
        node.kill()
        raise SystemExit("no DDS match with the node within 30 s: " + node.stderr.read())
    matched_after = 30 - (deadline - time.time())
    junk = send_garbage(wq) if garbage else None
    if garbage:
        # Then messages of the right types with absurd values: RSSI a radio
        # cannot report, a stamp past a second of nanoseconds, odometry at
        # 1e308 m or with a zero quaternion.
        now = time.time()
        good = Time(sec=int(now), nanosec=int((now % 1) * 1e9))
        for rssi in [81.0, 1e308, float("nan"), -1e308]:
            for _ in range(10):
                tag_w.write(LocationTag(header=Header(stamp=good, frame_id="base_link"), tag_id="A", group_id=7, rssi=rssi))
        for _ in range(10):
            tag_w.write(LocationTag(header=Header(stamp=Time(sec=good.sec, nanosec=1_500_000_000), frame_id="base_link"),
                                    tag_id="A", group_id=7, rssi=-60.0))
        for x, qw in [(1e308, 1.0), (0.0, 0.0)]:
            for _ in range(10):
                odom_w.write(odometry(good, x=x, qw=qw))
                time.sleep(0.002)
        junk["absurd"] = {"location_tag_rssi": 40, "location_tag_stamp": 10, "odom": 20}
        time.sleep(0.3)

    sent_odom, sent_tags = [], []
    poses, dists, tfs, tf_static = [], [], [], []

    def drain():
        # take() also returns InvalidSample markers (instance state changes, e.g. the writer leaving).
        poses.extend(p for p in pose_r.take(N=1000) if isinstance(p, PoseWithCovarianceStamped))
        dists.extend(d for d in dist_r.take(N=1000) if isinstance(d, BeaconDistances))
        tfs.extend(t for t in tf_r.take(N=1000) if isinstance(t, TFMessage))
        tf_static.extend(t for t in tfs_r.take(N=100) if isinstance(t, TFMessage))

    for k in range(60):
        now = time.time()
        stamp = Time(sec=int(now), nanosec=int((now % 1) * 1e9))
        for b in BEACONS:
            tag_w.write(LocationTag(header=Header(stamp=stamp, frame_id="base_link"), tag_id=b, group_id=7, rssi=rssi_at(b)))
            sent_tags.append((b, rssi_at(b)))
        # A tag of a beacon the node does not know: counted and skipped.
        tag_w.write(LocationTag(header=Header(stamp=stamp, frame_id="base_link"), tag_id="ZZ", group_id=7, rssi=-50.0))
        # Stamp the odometry just after the tags, so a tick uses them.
        stamp_o = Time(sec=stamp.sec, nanosec=stamp.nanosec + 1000 if stamp.nanosec < 999_000_000 else stamp.nanosec)
        odom_w.write(odometry(stamp_o))
        sent_odom.append([stamp_o.sec, stamp_o.nanosec])
        if init_w is not None and k == 30:
            # As rviz's "2D Pose Estimate": map frame, x-y covariance and yaw
            # variance; then one in the wrong frame and one whose covariance
            # is not positive semi-definite (both refused).
            for frame, xy in [("odom", 0.0), ("map", 0.5), ("map", 0.0)]:
                c = [0.0] * 36
                c[0] = c[7] = 0.01
                c[1] = c[6] = xy
                c[35] = 0.05
                init_w.write(PoseWithCovarianceStamped(header=Header(stamp=stamp, frame_id=frame), pose=PoseWithCovariance(
                    pose=Pose(position=Point(x=5.0, y=5.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)), covariance=c)))
            init_sent.append([stamp.sec, stamp.nanosec])
        drain()
        time.sleep(0.1)
    end = time.time() + 3
    while time.time() < end:
        drain()
        time.sleep(0.05)
    err = stop(node)

    def tr(t):
        return [t.header.frame_id, t.child_frame_id, t.transform.translation.x, t.transform.translation.y,
                t.transform.rotation.z, t.transform.rotation.w, t.header.stamp.sec, t.header.stamp.nanosec]

    print(json.dumps({
        "matched_after_s": matched_after,
        "node_exit": node.returncode,
        "node_stderr": err,
        "sent_odom": sent_odom,
        "sent_tags": len(sent_tags),
        "poses": [[p.header.stamp.sec, p.header.stamp.nanosec, p.header.frame_id, p.pose.pose.position.x, p.pose.pose.position.y,
                   list(p.pose.covariance)] for p in poses],
        "distances": [[d.header.frame_id, d.filter, [[b.tag_id, b.rssi, b.distance, b.distance_sigma, b.position.x, b.position.y] for b in d.beacons]] for d in dists],
        "tf": [tr(t) for m in tfs for t in m.transforms],
        "tf_static": [tr(t) for m in tf_static for t in m.transforms],
        "robot": ROBOT,
        "beacons": BEACONS,
        "garbage": {"matched": junk["matched"], "sent": junk["sent"], "absurd": junk["absurd"]} if junk else None,
        "initialpose_sent": init_sent,
    }))


if __name__ == "__main__":
    main()
