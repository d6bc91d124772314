#!/usr/bin/env python3
"""A minimal Foxglove WebSocket client for the live view's session tests.

Subscribes to the given topics (subprotocol foxglove.sdk.v1) and counts
the messageData frames per topic until the server has logged "replay
finished" N times on /beaconloc/log (when subscribed) or --max-wait
seconds have passed. Prints JSON: counts per topic, finished, the
entity ids of the first /beaconloc/map SceneUpdate and the child frames
seen on /tf (both decoded with the advertised schemas), and how many
serverInfo messages came (one more per session reset). Needs websockets,
protobuf.
"""

import argparse
import asyncio
import json
import struct

import websockets

# The schema decoding of the full client beside this script (the script's
# folder is on sys.path when it runs).
from foxglove_client import message_class


async def run(url, topics, finished_wanted, max_wait):
    async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None, proxy=None) as ws:
        chans = {}
        server_infos = 0
        while not set(topics) <= {c["topic"] for c in chans.values()}:
            m = json.loads(await ws.recv())
            server_infos += m["op"] == "serverInfo"
            if m["op"] == "advertise":
                chans.update({c["id"]: c for c in m["channels"]})
        subs = [{"id": i, "channelId": cid} for i, cid in enumerate(sorted(chans), 1) if chans[cid]["topic"] in topics]
        chan_of = {s["id"]: chans[s["channelId"]] for s in subs}
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        out = {"counts": {t: 0 for t in topics}, "finished": 0, "map_entities": None, "tf_children": []}
        classes = {}

        def decode(c, payload):
            if c["topic"] not in classes:
                classes[c["topic"]] = message_class(c["schema"], c["schemaName"])
            return classes[c["topic"]].FromString(payload)

        async def loop():
            nonlocal server_infos
            while finished_wanted == 0 or out["finished"] < finished_wanted:
                raw = await ws.recv()
                if isinstance(raw, str):
                    server_infos += json.loads(raw)["op"] == "serverInfo"
                    continue
                if raw[0] != 1:
                    continue
                sub, _ = struct.unpack_from("<IQ", raw, 1)
                c = chan_of[sub]
                out["counts"][c["topic"]] += 1
                if c["topic"] == "/beaconloc/log" and "replay finished" in decode(c, raw[13:]).message:
                    out["finished"] += 1
                elif c["topic"] == "/beaconloc/map" and out["map_entities"] is None:
                    out["map_entities"] = [e.id for e in decode(c, raw[13:]).entities]
                elif c["topic"] == "/tf":
                    for t in decode(c, raw[13:]).transforms:
                        if t.child_frame_id not in out["tf_children"]:
                            out["tf_children"].append(t.child_frame_id)

        try:
            await asyncio.wait_for(loop(), max_wait)
        except asyncio.TimeoutError:
            pass
        out["server_infos"] = server_infos
        return out


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--url", required=True)
    ap.add_argument("--topics", required=True, help="comma separated")
    ap.add_argument("--finished", type=int, default=0, help="stop after this many 'replay finished' lines (0: only --max-wait)")
    ap.add_argument("--max-wait", type=float, default=60.0)
    a = ap.parse_args()
    print(json.dumps(asyncio.run(run(a.url, a.topics.split(","), a.finished, a.max_wait))))


if __name__ == "__main__":
    main()
