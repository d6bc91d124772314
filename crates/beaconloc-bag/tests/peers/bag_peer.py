"""Independent peer for beaconloc-bag's tests: rosbags, mcap and mcap-ros2-support.

read BAG.mcap MSGDIR   decode every message of our MCAP twice, with
                       mcap-ros2-support (from the schema text in the file) and with
                       rosbags (its own ROS 2 Humble definitions, plus
                       beaconloc_msgs from MSGDIR), re-encode with both and
                       compare the bytes; print a JSON summary of field values.
write OUTDIR MSGDIR    write the same deterministic content as MCAP (bare file,
                       mcap-ros2-support writer), rosbag2 sqlite3 and rosbag2 mcap
                       (rosbags), ROS 1 bz2 / lz4 / uncompressed (rosbags).
"""
import json
import math
import sys
from pathlib import Path

from rosbags.typesys import Stores, get_typestore, get_types_from_msg

OUR_TYPES = ["LocationTag", "BeaconDistance", "BeaconDistances", "Beacon", "BeaconMap"]


def typestore(store, msgdir):
    ts = get_typestore(store)
    add = {}
    for name in OUR_TYPES:
        text = (Path(msgdir) / f"{name}.msg").read_text()
        add.update(get_types_from_msg(text, f"beaconloc_msgs/msg/{name}"))
    if "tf2_msgs/msg/TFMessage" not in ts.types:
        # rosbags' ROS 1 Noetic store leaves tf2_msgs out; its definition is one line.
        add.update(get_types_from_msg("geometry_msgs/TransformStamped[] transforms\n", "tf2_msgs/msg/TFMessage"))
    ts.register(add)
    return ts


def read(path, msgdir):
    from mcap.reader import make_reader
    from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic

    ts = typestore(Stores.ROS2_HUMBLE, msgdir)
    out = {"profile": None, "topics": {}, "schema_encodings": [], "message_encodings": [],
           "attachments": [], "identical_mcap_ros2": 0, "identical_rosbags": 0, "messages": 0}
    decoders, encoders = {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        out["profile"] = reader.get_header().profile
        for schema, channel, message in reader.iter_messages():
            out["messages"] += 1
            if schema.encoding not in out["schema_encodings"]:
                out["schema_encodings"].append(schema.encoding)
            if channel.message_encoding not in out["message_encodings"]:
                out["message_encodings"].append(channel.message_encoding)
            if schema.name not in decoders:
                decoders[schema.name] = generate_dynamic(schema.name, schema.data.decode())
                encoders[schema.name] = serialize_dynamic(schema.name, schema.data.decode())
            data = bytes(message.data)
            m1 = decoders[schema.name][schema.name](data)
            b1 = encoders[schema.name][schema.name](m1)
            if bytes(b1) == data:
                out["identical_mcap_ros2"] += 1
            m2 = ts.deserialize_cdr(data, schema.name)
            b2 = ts.serialize_cdr(m2, schema.name)
            if bytes(b2) == data:
                out["identical_rosbags"] += 1
            t = out["topics"].setdefault(channel.topic, {"type": schema.name, "count": 0, "first": None, "last": None})
            t["count"] += 1
            v = summarize(schema.name, m2)
            # The two decoders must agree on every value.
            if summarize(schema.name, m1) != v:
                raise SystemExit(f"decoders disagree on {channel.topic}: {summarize(schema.name, m1)} vs {v}")
            if t["first"] is None:
                t["first"] = v
            t["last"] = v
        for a in reader.iter_attachments():
            out["attachments"].append({"name": a.name, "media_type": a.media_type, "size": len(a.data)})
    print(json.dumps(out))


def stamp(h):
    return [h.stamp.sec, h.stamp.nanosec, h.frame_id]


def num(x):
    """A float for JSON: non-finite values as the text Rust parses ("inf", "-inf", "NaN")."""
    x = float(x)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def summarize(name, m):
    if name == "beaconloc_msgs/msg/LocationTag":
        return {"stamp": stamp(m.header), "tag_id": m.tag_id, "group_id": m.group_id, "rssi": m.rssi}
    if name == "nav_msgs/msg/Odometry":
        p = m.pose.pose
        return {"stamp": stamp(m.header), "child": m.child_frame_id, "x": p.position.x, "y": p.position.y,
                "qz": p.orientation.z, "qw": p.orientation.w, "cov0": m.pose.covariance[0]}
    if name == "geometry_msgs/msg/PoseStamped":
        p = m.pose
        return {"stamp": stamp(m.header), "x": p.position.x, "y": p.position.y, "qz": p.orientation.z, "qw": p.orientation.w}
    if name == "geometry_msgs/msg/PoseWithCovarianceStamped":
        p = m.pose.pose
        return {"stamp": stamp(m.header), "x": p.position.x, "y": p.position.y, "qz": p.orientation.z,
                "qw": p.orientation.w, "cov": [float(c) for c in m.pose.covariance]}
    if name == "beaconloc_msgs/msg/BeaconMap":
        return {"stamp": stamp(m.header), "beacons": [[b.id, b.position.x, b.position.y, b.position.z, bool(b.has_z),
                                                       bool(b.has_model), b.rssi_at_1m, b.path_loss_exponent] for b in m.beacons]}
    if name == "beaconloc_msgs/msg/BeaconDistances":
        return {"stamp": stamp(m.header), "filter": m.filter,
                "beacons": [[b.tag_id, b.rssi, b.distance, b.distance_sigma, b.position.x, b.position.y] for b in m.beacons]}
    if name == "tf2_msgs/msg/TFMessage":
        return {"transforms": [[t.header.frame_id, t.child_frame_id, t.transform.translation.x, t.transform.translation.y,
                                t.transform.rotation.z, t.transform.rotation.w] for t in m.transforms]}
    if name == "sensor_msgs/msg/LaserScan":
        return {"stamp": stamp(m.header), "angle_min": float(m.angle_min), "angle_max": float(m.angle_max),
                "angle_increment": float(m.angle_increment), "time_increment": float(m.time_increment),
                "scan_time": float(m.scan_time), "range_min": float(m.range_min), "range_max": float(m.range_max),
                "ranges": [num(r) for r in m.ranges], "intensities": [num(r) for r in m.intensities]}
    if name == "visualization_msgs/msg/MarkerArray":
        return {"markers": [[k.ns, k.id, k.type, k.text, k.pose.position.x, k.pose.position.y] for k in m.markers]}
    return {}


# The deterministic content that the Rust test recomputes (peer_content()).
BEACONS = [("A", 1.0, 2.0, None, (-59.5, 2.1)), ("B", 7.5, 0.5, 1.25, None), ("C", 4.0, 5.5, None, (-61.0, 1.8))]


def content():
    tags = []
    for k in range(60):
        tags.append((1_700_000_000 + k // 10, (k % 10) * 100_000_000 + 1234, "ABCZ"[k % 4], -60.0 - (k % 17) + 0.25))
    odom = [(1_700_000_000 + k // 20, (k % 20) * 50_000_000, 0.01 * k, -0.02 * k, 0.05 * k - 1.0) for k in range(40)]
    truth = [(1_700_000_000 + k // 5, (k % 5) * 200_000_000, 3.0 + 0.1 * k, 2.0 - 0.05 * k, 0.3 - 0.1 * k) for k in range(20)]
    return tags, odom, truth


def laser_content():
    """Sweeps (the last one clockwise), the laser's mount and AMCL poses."""
    scans = []
    for k in range(10):
        ranges = [0.5 + 0.1 * k + 0.25 * i for i in range(7)]
        ranges[3] = math.inf
        if k % 3 == 0:
            ranges[5] = math.nan
        if k == 9:
            amin, amax, inc = 1.5, -1.5, -0.5
        else:
            amin, amax, inc = -1.5, 1.5, 0.5
        scans.append((1_700_000_000 + k // 5, (k % 5) * 200_000_000 + 77, amin, amax, inc, ranges))
    mount = (0.15, -0.05, 0.1)
    amcl = [(1_700_000_000 + k // 2, (k % 2) * 500_000_000 + 9, 2.0 + 0.1 * k, 1.0 - 0.2 * k, 0.2 * k, 0.04 + 0.01 * k) for k in range(5)]
    return scans, mount, amcl


def build(ts, ros1):
    T = ts.types
    Time = T["builtin_interfaces/msg/Time"]
    Hdr = T["std_msgs/msg/Header"]
    P = T["geometry_msgs/msg/Point"]
    Q = T["geometry_msgs/msg/Quaternion"]
    Pose = T["geometry_msgs/msg/Pose"]
    V3 = T["geometry_msgs/msg/Vector3"]
    import numpy as np

    def header(sec, nsec, frame, seq=0):
        if ros1:
            return Hdr(seq=seq, stamp=Time(sec=sec, nanosec=nsec), frame_id=frame)
        return Hdr(stamp=Time(sec=sec, nanosec=nsec), frame_id=frame)

    def quat(yaw):
        return Q(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))

    tags, odom, truth = content()
    out = []
    Bm = T["beaconloc_msgs/msg/Beacon"]
    beacons = [Bm(id=i, position=P(x=x, y=y, z=z or 0.0), has_z=z is not None, has_model=m is not None,
                  rssi_at_1m=m[0] if m else 0.0, path_loss_exponent=m[1] if m else 0.0) for i, x, y, z, m in BEACONS]
    out.append(("/beacon_localization/beacons", "beaconloc_msgs/msg/BeaconMap", 1_700_000_000, 0,
                T["beaconloc_msgs/msg/BeaconMap"](header=header(1_700_000_000, 0, "map"), beacons=beacons)))
    for n, (sec, nsec, tag, rssi) in enumerate(tags):
        out.append(("/beacon_localization/location_tag", "beaconloc_msgs/msg/LocationTag", sec, nsec,
                    T["beaconloc_msgs/msg/LocationTag"](header=header(sec, nsec, "base_link", n), tag_id=tag, group_id=7, rssi=rssi)))
    cov = np.zeros(36, dtype=np.float64)
    for n, (sec, nsec, x, y, yaw) in enumerate(odom):
        pwc = T["geometry_msgs/msg/PoseWithCovariance"](pose=Pose(position=P(x=x, y=y, z=0.0), orientation=quat(yaw)), covariance=cov)
        twc = T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](linear=V3(x=0.3, y=0.0, z=0.0), angular=V3(x=0.0, y=0.0, z=0.1)), covariance=cov)
        out.append(("/odom", "nav_msgs/msg/Odometry", sec, nsec,
                    T["nav_msgs/msg/Odometry"](header=header(sec, nsec, "odom", n), child_frame_id="base_link", pose=pwc, twist=twc)))
    for n, (sec, nsec, x, y, yaw) in enumerate(truth):
        out.append(("/ground_truth", "geometry_msgs/msg/PoseStamped", sec, nsec,
                    T["geometry_msgs/msg/PoseStamped"](header=header(sec, nsec, "map", n), pose=Pose(position=P(x=x, y=y, z=0.0), orientation=quat(yaw)))))
    scans, mount, amcl = laser_content()
    LS = T["sensor_msgs/msg/LaserScan"]
    for n, (sec, nsec, amin, amax, inc, ranges) in enumerate(scans):
        out.append(("/scan", "sensor_msgs/msg/LaserScan", sec, nsec,
                    LS(header=header(sec, nsec, "laser", n), angle_min=amin, angle_max=amax, angle_increment=inc,
                       time_increment=0.0001, scan_time=0.1, range_min=0.02, range_max=4.0,
                       ranges=np.array(ranges, dtype=np.float32), intensities=np.full(7, 100.0, dtype=np.float32))))
    Tr = T["geometry_msgs/msg/Transform"]
    TS = T["geometry_msgs/msg/TransformStamped"]
    tf = TS(header=header(1_700_000_000, 0, "base_link"), child_frame_id="laser",
            transform=Tr(translation=V3(x=mount[0], y=mount[1], z=0.2), rotation=quat(mount[2])))
    out.append(("/tf_static", "tf2_msgs/msg/TFMessage", 1_700_000_000, 0, T["tf2_msgs/msg/TFMessage"](transforms=[tf])))
    for n, (sec, nsec, x, y, yaw, var) in enumerate(amcl):
        c = np.zeros(36, dtype=np.float64)
        c[0], c[1], c[6], c[7], c[35] = var, 0.005, 0.005, 0.09, 0.02
        pwc = T["geometry_msgs/msg/PoseWithCovariance"](pose=Pose(position=P(x=x, y=y, z=0.0), orientation=quat(yaw)), covariance=c)
        out.append(("/amcl_pose", "geometry_msgs/msg/PoseWithCovarianceStamped", sec, nsec,
                    T["geometry_msgs/msg/PoseWithCovarianceStamped"](header=header(sec, nsec, "map", n), pose=pwc)))
    out.sort(key=lambda m: (m[2], m[3]))
    return out


def write(outdir, msgdir):
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin, Writer as Writer2

    outdir = Path(outdir)
    ts2 = typestore(Stores.ROS2_HUMBLE, msgdir)
    ts1 = typestore(Stores.ROS1_NOETIC, msgdir)
    msgs2 = build(ts2, False)
    msgs1 = build(ts1, True)

    for plugin, name in [(StoragePlugin.SQLITE3, "rosbag2_sqlite"), (StoragePlugin.MCAP, "rosbag2_mcap")]:
        with Writer2(outdir / name, version=8, storage_plugin=plugin) as w:
            conns = {}
            for topic, ty, sec, nsec, m in msgs2:
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, ty, typestore=ts2)
                w.write(conns[topic], sec * 1_000_000_000 + nsec, ts2.serialize_cdr(m, ty))

    for comp, name in [(Writer1.CompressionFormat.BZ2, "ros1_bz2.bag"), (Writer1.CompressionFormat.LZ4, "ros1_lz4.bag"), (None, "ros1_plain.bag")]:
        w = Writer1(outdir / name)
        if comp is not None:
            w.set_compression(comp)
        with w:
            conns = {}
            for topic, ty, sec, nsec, m in msgs1:
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, ty, typestore=ts1)
                w.write(conns[topic], sec * 1_000_000_000 + nsec, ts1.serialize_ros1(m, ty))

    # A bare MCAP file from the mcap-ros2-support writer, with schemas built by rosbags.
    from mcap_ros2.writer import Writer as McapWriter
    with open(outdir / "plain.mcap", "wb") as f:
        w = McapWriter(f)
        schemas = {}
        for topic, ty, sec, nsec, m in msgs2:
            if ty not in schemas:
                text, _ = ts2.generate_msgdef(ty, ros_version=2)
                schemas[ty] = w.register_msgdef(ty, text)
            w.write_message(topic=topic, schema=schemas[ty], message=to_dict(m),
                            log_time=sec * 1_000_000_000 + nsec, publish_time=sec * 1_000_000_000 + nsec)
        w.finish()
    print(json.dumps({"written": sorted(p.name for p in outdir.iterdir())}))


def to_dict(m):
    """A rosbags message as the plain dicts the mcap-ros2-support writer takes."""
    import numpy as np
    if isinstance(m, (int, float, str, bool)):
        return m
    if isinstance(m, np.ndarray):
        return m.tolist()
    if isinstance(m, (list, tuple)):
        return [to_dict(x) for x in m]
    return {k: to_dict(getattr(m, k)) for k in m.__dataclass_fields__ if k != "__msgtype__"}


if __name__ == "__main__":
    if sys.argv[1] == "read":
        read(sys.argv[2], sys.argv[3])
    elif sys.argv[1] == "write":
        write(sys.argv[2], sys.argv[3])
    else:
        raise SystemExit(f"unknown mode {sys.argv[1]}")
