#!/usr/bin/env python3
"""An independent Foxglove WebSocket client that checks `beaconloc view`.

It speaks the protocol itself (`websockets`): subprotocol foxglove.sdk.v1,
the Foxglove SDK's name for the foxglove.websocket.v1 wire protocol (the
SDK accepts only the new names and answers HTTP 400 to the old one). Reads serverInfo and advertise, subscribes to every
beaconloc channel, decodes the binary messageData frames (opcode 1:
subscription id u32 LE, log time u64 LE ns, payload) and the payloads with
the schemas the server advertised (protobuf FileDescriptorSets through
google.protobuf's descriptor_pool / message_factory; JSON for the JSON
channel), then compares field values with the scenario's CSV files and with
the poses.csv that `beaconloc locate` wrote for the same method.

Prints a JSON summary on stdout; exits 1 with the reason on a mismatch.
Needs: websockets, protobuf (see .ci/run).
"""

import argparse
import asyncio
import base64
import csv
import json
import math
import struct
import sys
import time

import websockets
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

# foxglove.sdk.v1.1 would replace the inline schemas by a schema table.
SUBPROTOCOL = "foxglove.sdk.v1"

EXPECTED = {
    "/beaconloc/map": ("protobuf", "foxglove.SceneUpdate"),
    "/beaconloc/particles": ("protobuf", "foxglove.PosesInFrame"),
    "/beaconloc/pose": ("protobuf", "foxglove.PoseInFrame"),
    "/beaconloc/pose/covariance": ("protobuf", "foxglove.SceneUpdate"),
    "/beaconloc/truth": ("protobuf", "foxglove.PoseInFrame"),
    "/beaconloc/distances": ("json", "beaconloc.Distances"),
    "/tf": ("protobuf", "foxglove.FrameTransforms"),
    "/beaconloc/log": ("protobuf", "foxglove.Log"),
    "/beaconloc/radio_map": ("protobuf", "foxglove.Grid"),
}


class Mismatch(Exception):
    pass


def check(cond, what):
    if not cond:
        raise Mismatch(what)


def close(a, b, tol=1e-9):
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def message_class(schema_b64, name):
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(schema_b64))
    pool = descriptor_pool.DescriptorPool()
    files = {f.name: f for f in fds.file}
    added = set()

    def add(n):
        if n in added:
            return
        for dep in files[n].dependency:
            check(dep in files, f"schema {name}: dependency {dep} missing from its FileDescriptorSet")
            add(dep)
        pool.Add(files[n])
        added.add(n)

    for n in files:
        add(n)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def all_floats_finite(msg):
    """True when no float/double field anywhere in msg is NaN or infinite."""
    for fd, value in msg.ListFields():
        # protobuf 7 dropped FieldDescriptor.label for is_repeated.
        repeated = fd.is_repeated if hasattr(fd, "is_repeated") else fd.label == fd.LABEL_REPEATED
        values = value if repeated else [value]
        for v in values:
            if fd.type == fd.TYPE_MESSAGE:
                if not all_floats_finite(v):
                    return False
            elif fd.type in (fd.TYPE_DOUBLE, fd.TYPE_FLOAT) and not math.isfinite(v):
                return False
    return True


def reject_constant(c):
    raise Mismatch(f"JSON payload holds {c}")


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def yaw(q):
    return 2.0 * math.atan2(q.z, q.w)


def wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


async def collect(url, timeout_s):
    """Connects, subscribes to everything, returns (server info, channels, frames, wall s)."""
    async with websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None, proxy=None) as ws:
        check(ws.subprotocol == SUBPROTOCOL, f"negotiated subprotocol {ws.subprotocol}")
        info = None
        channels = {}
        deadline = time.monotonic() + timeout_s
        while info is None or not set(EXPECTED) <= {c["topic"] for c in channels.values()}:
            raw = await asyncio.wait_for(ws.recv(), deadline - time.monotonic())
            check(isinstance(raw, str), "binary frame before the channels were advertised")
            m = json.loads(raw)
            if m["op"] == "serverInfo":
                info = m
            elif m["op"] == "advertise":
                for c in m["channels"]:
                    channels[c["id"]] = c
        subs = [{"id": i, "channelId": cid} for i, cid in enumerate(sorted(channels), start=1)]
        sub_topic = {s["id"]: channels[s["channelId"]]["topic"] for s in subs}
        log_sub = next(s for s, t in sub_topic.items() if t == "/beaconloc/log")
        log_cls = message_class(channels[next(c for c in channels if channels[c]["topic"] == "/beaconloc/log")]["schema"], "foxglove.Log")
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        frames = []
        t_first = None
        t_last = None
        while True:
            raw = await asyncio.wait_for(ws.recv(), deadline - time.monotonic())
            if isinstance(raw, str):
                continue
            if raw[0] != 1:
                continue  # 2 = server time
            now = time.monotonic()
            t_first = t_first if t_first is not None else now
            t_last = now
            sub, log_ns = struct.unpack_from("<IQ", raw, 1)
            frames.append((sub_topic[sub], log_ns, raw[13:]))
            if sub == log_sub and "replay finished" in log_cls.FromString(raw[13:]).message:
                break
        return info, channels, frames, (t_last - t_first) if t_first is not None else 0.0


def check_radio_map(grids, beacons, rows):
    """One foxglove.Grid equal to radiomap.csv cell for cell (f32 against the printed value)."""
    check(len(grids) == 1, f"{len(grids)} radio map messages")
    g = grids[0][1]
    check(g.frame_id == "map", f"radio map frame {g.frame_id}")
    names = [f.name for f in g.fields]
    want = ["strongest_dbm"] + [f"{b['id']}/{k}" for b in beacons for k in ("mean_dbm", "sd_db", "p_heard")]
    check(names == want, f"radio map fields {names}")
    check(all(f.type == 7 for f in g.fields), "radio map fields are not FLOAT32")
    check([f.offset for f in g.fields] == [4 * i for i in range(len(want))], "radio map field offsets")
    check(g.cell_stride == 4 * len(want) and g.row_stride == g.cell_stride * g.column_count, "radio map strides")
    n_rows = len(g.data) // g.row_stride
    check(len(g.data) == n_rows * g.row_stride, "radio map data is not whole rows")
    cell = g.cell_size.x
    check(cell == g.cell_size.y and cell > 0, f"radio map cell {g.cell_size}")
    ox, oy = g.pose.position.x + cell / 2, g.pose.position.y + cell / 2
    per_beacon = {}
    for r in rows:
        per_beacon.setdefault(r["beacon"], []).append(r)
    check(set(per_beacon) == {b["id"] for b in beacons}, "radio map beacons differ from beacons.csv")
    check(all(len(v) == n_rows * g.column_count for v in per_beacon.values()), "radio map cell count differs from radiomap.csv")
    strongest = {}
    for k, b in enumerate(beacons):
        for r in per_beacon[b["id"]]:
            i, j = round((float(r["x"]) - ox) / cell), round((float(r["y"]) - oy) / cell)
            check(0 <= i < g.column_count and 0 <= j < n_rows, f"cell ({r['x']}, {r['y']}) off the grid")
            at = j * g.row_stride + i * g.cell_stride
            vals = struct.unpack_from("<" + "f" * len(want), g.data, at)
            for f, key in enumerate(("mean_dbm", "sd_db", "p_heard")):
                got, exp = vals[1 + 3 * k + f], float(r[key])
                check(abs(got - exp) <= 1e-4 * max(1.0, abs(exp)), f"beacon {b['id']} {key} at ({r['x']}, {r['y']}): {got} vs {exp}")
            strongest[(i, j)] = max(strongest.get((i, j), -math.inf), float(r["mean_dbm"]))
    for (i, j), v in strongest.items():
        got = struct.unpack_from("<f", g.data, j * g.row_stride + i * g.cell_stride)[0]
        check(abs(got - v) <= 1e-4 * max(1.0, abs(v)), f"strongest_dbm at cell ({i}, {j}): {got} vs {v}")


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--url", required=True)
    ap.add_argument("--scenario", required=True, help="scenario folder (beacons.csv, truth.csv)")
    ap.add_argument("--poses", required=True, help="poses.csv from beaconloc locate, same method and filter")
    ap.add_argument("--particles", type=int, help="expected particle count (particle filter)")
    ap.add_argument("--radio-map", help="radiomap.csv the particle filter uses (else: no radio map may be published)")
    ap.add_argument("--timeout", type=float, default=120.0)
    a = ap.parse_args()

    info, channels, frames, wall_s = asyncio.run(collect(a.url, a.timeout))
    check(info["name"] == "beaconloc", f"server name {info.get('name')}")
    check("time" in info.get("capabilities", []), f"capabilities {info.get('capabilities')}")
    by_topic = {c["topic"]: c for c in channels.values()}
    classes = {}
    for topic, (enc, schema) in EXPECTED.items():
        c = by_topic[topic]
        check(c["encoding"] == enc and c["schemaName"] == schema, f"{topic}: advertised {c['encoding']} {c['schemaName']}")
        if enc == "protobuf":
            check(c["schemaEncoding"] == "protobuf", f"{topic}: schema encoding {c['schemaEncoding']}")
            classes[topic] = message_class(c["schema"], schema)
        else:
            check(c["schemaEncoding"] == "jsonschema", f"{topic}: schema encoding {c['schemaEncoding']}")
            js = json.loads(c["schema"])
            check(set(js["required"]) == {"t_s", "filter", "beacons"}, f"{topic}: schema {js}")

    msgs = {t: [] for t in EXPECTED}
    last_log = {}
    for topic, log_ns, payload in frames:
        check(log_ns >= last_log.get(topic, 0), f"{topic}: log time went back to {log_ns}")
        last_log[topic] = log_ns
        if topic in classes:
            m = classes[topic].FromString(payload)
            check(all_floats_finite(m), f"{topic}: a non-finite number at log time {log_ns}")
        else:
            m = json.loads(payload, parse_constant=reject_constant)
        msgs[topic].append((log_ns, m))

    # The map: every beacon of beacons.csv, where beacons.csv puts it.
    beacons = read_csv(f"{a.scenario}/beacons.csv")
    check(msgs["/beaconloc/map"], "no map message")
    ents = {e.id: e for e in msgs["/beaconloc/map"][0][1].entities}
    check(len(ents["area"].lines[0].points) == 4, "area outline is not 4 corners")
    for b in beacons:
        e = ents.get(f"beacon/{b['id']}")
        check(e is not None, f"beacon {b['id']} missing from the map")
        p = e.cubes[0].pose.position
        z = float(b["z"]) if b.get("z") else 0.0
        check((p.x, p.y, p.z) == (float(b["x"]), float(b["y"]), z), f"beacon {b['id']} at {p} in the map")
        check(e.texts[0].text == b["id"], f"beacon {b['id']} labelled {e.texts[0].text}")
    check(len(ents) == len(beacons) + 1, f"map has {len(ents)} entities for {len(beacons)} beacons")

    # The radio map: one Grid, every cell of radiomap.csv where the file puts it.
    grids = msgs["/beaconloc/radio_map"]
    if a.radio_map is None:
        check(not grids, "a radio map without --radio-map")
    else:
        check_radio_map(grids, beacons, read_csv(a.radio_map))

    # Poses: the rows beaconloc locate wrote, one for one.
    rows = read_csv(a.poses)
    poses = msgs["/beaconloc/pose"]
    check(len(poses) == len(rows), f"{len(poses)} poses received, poses.csv has {len(rows)}")
    for (log_ns, m), r in zip(poses, rows):
        t = float(r["t"])
        check(abs(log_ns - round(t * 1e9)) <= 1, f"pose log time {log_ns} for t = {t}")
        check(m.timestamp.seconds * 10**9 + m.timestamp.nanos == log_ns, "pose timestamp differs from its log time")
        check(m.frame_id == "map", f"pose frame {m.frame_id}")
        p, q = m.pose.position, m.pose.orientation
        check(close(p.x, float(r["x"])) and close(p.y, float(r["y"])), f"pose at t = {t}: ({p.x}, {p.y}) vs ({r['x']}, {r['y']})")
        if r["theta"]:
            check(abs(wrap(yaw(q) - float(r["theta"]))) < 1e-9, f"heading at t = {t}: {yaw(q)} vs {r['theta']}")
        else:
            check((q.x, q.y, q.z, q.w) == (0, 0, 0, 1), f"no heading at t = {t} but orientation {q}")

    # Covariance ellipses: metadata equal to poses.csv, geometry that gives it back.
    covs = msgs["/beaconloc/pose/covariance"]
    check(len(covs) == len(rows), f"{len(covs)} covariance updates for {len(rows)} poses")
    n_ellipses = 0
    for (log_ns, m), r in zip(covs, rows):
        if not r.get("var_x"):
            check(not m.entities and m.deletions, f"an ellipse without a covariance at {r['t']}")
            continue
        n_ellipses += 1
        e = m.entities[0]
        md = {kv.key: float(kv.value) for kv in e.metadata}
        vx, vy, cxy = float(r["var_x"]), float(r["var_y"]), float(r["cov_xy"])
        check(close(md["var_x"], vx) and close(md["var_y"], vy) and close(md["cov_xy"], cxy), f"covariance at {r['t']}: {md}")
        k2 = -2.0 * math.log(1.0 - md["confidence"])
        s = e.spheres[0]
        a2, b2 = (s.size.x / 2) ** 2 / k2, (s.size.y / 2) ** 2 / k2
        ang = yaw(s.pose.orientation)
        c, sn = math.cos(ang), math.sin(ang)
        back = (a2 * c * c + b2 * sn * sn, a2 * sn * sn + b2 * c * c, (a2 - b2) * sn * c)
        scale = max(vx, vy, 1e-12)
        check(all(abs(g - w) <= 1e-9 * scale for g, w in zip(back, (vx, vy, cxy))), f"ellipse at {r['t']} gives {back}, not {(vx, vy, cxy)}")
        check(close(s.pose.position.x, float(r["x"])) and close(s.pose.position.y, float(r["y"])), "ellipse not at the pose")

    # Transforms: map -> base_link per pose, map -> beacon/<id> as beacons.csv.
    robot = [(ns, t) for ns, m in msgs["/tf"] for t in m.transforms if t.child_frame_id == "base_link"]
    check(len(robot) == len(rows), f"{len(robot)} map->base_link transforms for {len(rows)} poses")
    for (ns, t), r in zip(robot, rows):
        check(t.parent_frame_id == "map", "base_link parent is not map")
        check(close(t.translation.x, float(r["x"])) and close(t.translation.y, float(r["y"])), f"tf at {r['t']}")
    beacon_tf = {t.child_frame_id: t for _, m in msgs["/tf"] for t in m.transforms if t.child_frame_id.startswith("beacon/")}
    for b in beacons:
        t = beacon_tf.get(f"beacon/{b['id']}")
        check(t is not None and (t.translation.x, t.translation.y) == (float(b["x"]), float(b["y"])), f"tf of beacon {b['id']}")

    # Particle cloud: --particles poses after every update.
    clouds = msgs["/beaconloc/particles"]
    if a.particles is not None:
        check(len(clouds) == len(rows), f"{len(clouds)} clouds for {len(rows)} estimates")
        for (ns, m), (pns, _) in zip(clouds, poses):
            check(len(m.poses) == a.particles, f"cloud of {len(m.poses)} particles, expected {a.particles}")
            check(ns == pns, "cloud and pose log times differ")
    else:
        check(not clouds, "a particle cloud from a method without particles")

    # Truth: truth.csv row for row.
    truth_rows = read_csv(f"{a.scenario}/truth.csv")
    truth = msgs["/beaconloc/truth"]
    check(len(truth) == len(truth_rows), f"{len(truth)} truth messages, truth.csv has {len(truth_rows)}")
    for (ns, m), r in zip(truth, truth_rows):
        p = m.pose.position
        check((p.x, p.y) == (float(r["x"]), float(r["y"])) and abs(ns - round(float(r["t"]) * 1e9)) <= 1, f"truth at {r['t']}")
        if r.get("theta"):
            check(abs(wrap(yaw(m.pose.orientation) - float(r["theta"]))) < 1e-9, f"truth heading at {r['t']}")

    # Distances: known beacons, ranges from beacons.csv's path-loss model.
    models = {b["id"]: (float(b["rssi_at_1m"]), float(b["path_loss_exponent"])) for b in beacons
              if b.get("rssi_at_1m") and b.get("path_loss_exponent")}
    dist = msgs["/beaconloc/distances"]
    # One message per batch of estimates, at the replay time that produced
    # them (the particle filter: one estimate per batch).
    check(0 < len(dist) <= len(rows), f"{len(dist)} distance messages for {len(rows)} estimates")
    if a.particles is not None:
        check(len(dist) == len(rows), f"{len(dist)} distance messages for {len(rows)} filter updates")
    ids = {b["id"] for b in beacons}
    n_ranges = 0
    for ns, m in dist:
        check(abs(ns - round(m["t_s"] * 1e9)) <= 1, f"distances t_s {m['t_s']} vs log time {ns}")
        for d in m["beacons"]:
            check(d["id"] in ids, f"unknown beacon {d['id']}")
            check(d["last_heard_t_s"] <= m["t_s"] + 1e-9, f"beacon {d['id']} heard at {d['last_heard_t_s']}, after {m['t_s']}")
            if d["id"] in models:
                a1, n = models[d["id"]]
                want = 10 ** ((a1 - d["rssi_dbm"]) / (10 * n))
                check(close(d["distance_m"], want, 1e-9), f"beacon {d['id']}: {d['distance_m']} m for {d['rssi_dbm']} dBm, model gives {want}")
            n_ranges += 1
    if a.particles is not None:
        for (ns, _), (pns, _) in zip(dist, poses):
            check(ns == pns, "distances and pose log times differ")

    total = len(frames)
    nbytes = sum(len(p) + 13 for _, _, p in frames)
    print(json.dumps({
        "messages": total,
        "bytes": nbytes,
        "wall_s": wall_s,
        "messages_per_s": total / wall_s if wall_s > 0 else None,
        "per_topic": {t: len(v) for t, v in msgs.items()},
        "ellipses": n_ellipses,
        "ranges": n_ranges,
        "radio_map_cells": (len(grids[0][1].data) // grids[0][1].cell_stride) if grids else 0,
    }))


if __name__ == "__main__":
    try:
        main()
    except Mismatch as e:
        print(f"MISMATCH: {e}", file=sys.stderr)
        sys.exit(1)
