#!/usr/bin/env python3
"""Endurance: a long simulated recording through `beaconloc run --replay`
and through the ROS 2 node replaying over DDS, as fast as the machine
allows, with each process's resident memory sampled as it runs.

usage: tools/endurance.py [--hours H] [--exe BEACONLOC] [--work DIR] [--no-ros]

The recording is the `office` preset (10 beacons, walls) with its route
driven there and back until H hours (default 24) have passed. For each run
the script prints, and writes to WORK/endurance.csv, the resident memory
(VmRSS) after the first hour of recorded time and its maximum after that,
their ratio (the issue's bar: growth under 5 %), the poses written, any
non-finite value in them, and the stderr lines that count skips.

Progress in recorded time is read from the run's own output as it grows
(poses.csv for `run`; for the node, whose output goes to DDS, the fraction
of wall time is used, the replay's rate being steady).

Needs only Python 3 and a Linux /proc. The ROS run needs `unshare` and
`ip` (util-linux, iproute2) for a loopback-only network namespace, and
the binary built with the `ros` feature.
"""
import argparse
import csv
import math
import os
import subprocess
import sys
import time

OFFICE_ROUTE = []
for x, north in [(2.45, True), (3.45, False), (7.45, True), (9.95, False), (12.45, True), (16.45, False), (17.45, True)]:
    OFFICE_ROUTE += [(x, 5.0), (x, 8.5 if north else 2.0), (x, 5.0)]
OFFICE_ROUTE.append((19.0, 5.0))


def sim_config(hours):
    """The office preset with its route driven there and back for `hours`."""
    # One pass: about 67 m at 0.5 m/s and 22 dwells of 3 s, about 200 s.
    passes = math.ceil(hours * 3600 / 250)
    pts = []
    for k in range(passes):
        pts += OFFICE_ROUTE if k % 2 == 0 else list(reversed(OFFICE_ROUTE[:-1])) + [(1.0, 5.0)]
    lines = ["preset: office", "name: office-endurance", "route:", "  start: [1.0, 5.0, 0.0]", "  dwell_s: 3.0",
             "  speed_mps: 0.5", "  truth_rate_hz: 2.0", "  odom_rate_hz: 10.0", "  points:"]
    lines += [f"    - [{x}, {y}]" for x, y in pts]
    return "\n".join(lines) + "\n"


def rss_kb(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def last_t(path):
    """The t of the last complete row of a growing CSV (None before one)."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            n = f.tell()
            f.seek(max(0, n - 4096))
            tail = f.read().split(b"\n")
    except OSError:
        return None
    for row in reversed(tail[:-1]):
        try:
            return float(row.split(b",")[0])
        except ValueError:
            continue
    return None


def watch(cmd, progress, log_path):
    """Runs `cmd`, sampling (wall s, recorded fraction, RSS KiB) every 0.2 s;
    the samples also go to LOG_PATH with `.rss.csv` for `.stderr`."""
    with open(log_path, "w") as err:
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
        t0 = time.time()
        samples = []
        first_output = None
        while p.poll() is None:
            kb = rss_kb(p.pid)
            if first_output is None and os.path.getsize(log_path) > 0:
                first_output = time.time() - t0
            if kb is not None:
                samples.append((time.time() - t0, progress(time.time() - t0), kb))
            time.sleep(0.2)
    wall = time.time() - t0
    with open(log_path.replace(".stderr", ".rss.csv"), "w") as f:
        f.write("wall_s,recorded_fraction,rss_kib\n")
        f.writelines(f"{w:.2f},{'' if r is None else f'{r:.5f}'},{kb}\n" for w, r, kb in samples)
    return p.returncode, wall, (samples, first_output or 0.0)


def verdict(name, code, wall, watched, span_s, stderr_path, poses_csv=None):
    samples, started = watched
    # Runs with a progress source: the samples where it gave one. Others
    # (the node): the fraction of the wall time since its first stderr line,
    # the banner it prints once the scenario is loaded and the replay starts
    # (the replay's rate is steady; loading is not).
    if any(s[1] is not None for s in samples):
        marks = [(s[1], s[2]) for s in samples if s[1] is not None]
    else:
        marks = [((s[0] - started) / (wall - started), s[2]) for s in samples if s[0] >= started]
    first_hour = 3600.0 / span_s
    after = [kb for f, kb in marks if f >= first_hour]
    at_hour = after[0] if after else None
    peak = max(after) if after else None
    growth = (peak / at_hour - 1.0) if at_hour else float("nan")
    non_finite, poses = 0, 0
    if poses_csv and os.path.exists(poses_csv):
        with open(poses_csv) as f:
            for row in csv.DictReader(f):
                poses += 1
                if not all(math.isfinite(float(row[k])) for k in ("x", "y")):
                    non_finite += 1
    counts = [l.strip() for l in open(stderr_path) if any(w in l for w in ("skipped", "dropped", "poses;", "estimates"))]
    r = {"run": name, "exit": code, "wall_s": round(wall, 1), "samples": len(samples), "replay_started_s": round(started, 1),
         "rss_after_first_hour_mib": round(at_hour / 1024, 1) if at_hour else None,
         "rss_peak_after_mib": round(peak / 1024, 1) if peak else None,
         "growth_pct": round(100 * growth, 2), "poses": poses, "non_finite_poses": non_finite}
    print(f"{name}: exit {code}, {wall:.0f} s wall, RSS {r['rss_after_first_hour_mib']} MiB after the first hour, "
          f"peak {r['rss_peak_after_mib']} MiB after it: growth {r['growth_pct']} %; {poses} poses, {non_finite} non-finite")
    for c in counts[-4:]:
        print(f"  {c}")
    r["ok"] = code == 0 and non_finite == 0 and growth < 0.05
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--exe", default="target/release/beaconloc")
    ap.add_argument("--work", default="target/endurance")
    ap.add_argument("--no-ros", action="store_true")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    cfg = os.path.join(a.work, "office-endurance.yaml")
    with open(cfg, "w") as f:
        f.write(sim_config(a.hours))
    scen = os.path.join(a.work, "scenario")
    t = time.time()
    subprocess.run([a.exe, "simulate", "--config", cfg, "--out", scen, "--seed", "1", "--force"], check=True,
                   stdout=subprocess.DEVNULL)
    # The recording's span, for progress.
    with open(os.path.join(scen, "rssi.csv")) as f:
        next(f)
        t_first = float(next(f).split(",")[0])
    t_last = last_t(os.path.join(scen, "rssi.csv"))
    print(f"simulated {(t_last - t_first) / 3600:.2f} h in {time.time() - t:.0f} s: "
          f"{sum(1 for _ in open(os.path.join(scen, 'rssi.csv'))) - 1} advertisements")
    results = []

    poses = os.path.join(a.work, "run-poses.csv")
    if os.path.exists(poses):
        os.remove(poses)
    prog = lambda _wall: (lambda t_: None if t_ is None else (t_ - t_first) / (t_last - t_first))(last_t(poses))
    code, wall, s = watch([a.exe, "run", "--replay", scen, "--speed", "max", "--out", poses, "--force"], prog,
                          os.path.join(a.work, "run.stderr"))
    results.append(verdict("run --replay (pf)", code, wall, s, t_last - t_first, os.path.join(a.work, "run.stderr"), poses))

    if not a.no_ros:
        ns = ["unshare", "-n", "sh", "-c", 'ip link set lo up multicast on && ip route add 224.0.0.0/4 dev lo && exec "$0" "$@"']
        code, wall, s = watch(ns + [a.exe, "ros", "--replay", scen, "--speed", "0"], lambda _w: None,
                              os.path.join(a.work, "ros.stderr"))
        results.append(verdict("ros --replay over DDS (pf)", code, wall, s, t_last - t_first, os.path.join(a.work, "ros.stderr")))

    with open(os.path.join(a.work, "endurance.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(results[0].keys()))
        w.writeheader()
        w.writerows(results)
    sys.exit(0 if all(r["ok"] for r in results) else 1)


if __name__ == "__main__":
    main()
