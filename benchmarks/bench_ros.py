"""What the ROS 2 front end costs (issue 8 goal: ≤ 1 ms per scan over the offline pipeline).

For each node, on the real leg_tracker bags (and a simulated following run for
``follow``), the node runs as ``pomona ros <node>`` in its own process and this script's
rclpy peer publishes the scans over Fast DDS (loopback):

* **in the node**: the node's own time per scan (decode, checks, pipeline, messages,
  publishing), which it logs when it stops;
* **latency**: one scan at a time (lockstep), from ``publish()`` to the arrival of the
  node's last message for that scan (taken as the peer's callback starts; the peer keeps
  the bytes undecoded, so its own decoding of the earlier messages is not counted), with the result topics subscribed (``people``) and
  with the MarkerArray too, as a viewer would (``people+markers``; a topic nobody
  subscribes to is not serialised); beside it the **offline** time of the same
  pipeline object on the same scans in this process (``PeopleTracker.update`` /
  ``Follower.on_scan``, the same code the node runs), and that object's own time *in the
  node* (the node logs it, :meth:`pomona.ros.node.PomonaNode.pipeline`); the latency minus
  the pipeline in the node is what ROS adds — deserialising, the checks, serialising and
  publishing the results, and DDS both ways — measured in one process at one time (the
  same pipeline in two processes differs by ± 0.2 ms on this shared machine);
* **sustained rate**: the scans published at a fixed rate, 300 per rate; the highest
  rate at which the node answered every scan (sensor-data QoS: best effort, depth 5,
  so a node that falls behind loses scans).

and the **floor** of any Python ROS 2 node here, measured the same way on
``ros_echo.py`` (a raw LaserScan in, a short String out): DDS both ways plus rclpy's
executor; each row with the executor named (``single``, the nodes' default, or ``events``).
It also prints the front end's own cost in this process, without DDS.

Run inside the loopback-only namespace, on a quiet machine::

    scripts/isolated .venv/bin/python benchmarks/bench_ros.py
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests.ros.harness import Peer, connected_peer, recorded_scans, restamped_scan, start_node, stop_node  # noqa: E402

LEG = ROOT.parent / "shared" / "data" / "real" / "leg_tracker"
RATES = (10, 20, 40, 80, 160, 320, 640)


def offline_ms(kind: str, model: str, scans) -> np.ndarray:
    """Per-scan time (ms) of the offline pipeline object on ``scans`` (a fresh one, as the node has)."""
    if kind == "people":
        from pomona.tracking.pipeline import PeopleTracker

        obj = PeopleTracker(model)
        step = lambda s: obj.update(s, None)  # noqa: E731
    else:
        from pomona.follow.follower import Follower

        obj = Follower(model)
        step = lambda s: obj.on_scan(s, None, s.stamp_ns)  # noqa: E731
    out = []
    for s in scans:
        t = time.perf_counter()
        step(s)
        out.append(time.perf_counter() - t)
    return np.array(out) * 1e3


OUTPUTS = {  # the topics a node publishes per scan (the last one answers); `markers` adds what a viewer subscribes
    "people": [("people/detections", "geometry_msgs/msg/PoseArray"), ("people/tracks", "geometry_msgs/msg/PoseArray"),
               ("people/counts", "std_msgs/msg/String")],
    "people+markers": [("people/detections", "geometry_msgs/msg/PoseArray"),
                       ("people/tracks", "geometry_msgs/msg/PoseArray"),
                       ("people/markers", "visualization_msgs/msg/MarkerArray"), ("people/counts", "std_msgs/msg/String")],
    "follow": [("cmd_vel", "geometry_msgs/msg/Twist"), ("follow/target", "geometry_msgs/msg/PointStamped"),
               ("follow/state", "std_msgs/msg/String")],
}


def echo_ms(executor: str, scans) -> np.ndarray:
    """Lockstep latencies (ms) of ``ros_echo.py``: a raw LaserScan in, a String out — DDS both ways + rclpy."""
    import os
    import subprocess

    proc = subprocess.Popen([sys.executable, str(ROOT / "benchmarks" / "ros_echo.py"), "--executor", executor],
                            env=dict(os.environ), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        peer = Peer("bench_echo_peer")
        peer.publisher("scan", "sensor_msgs/msg/LaserScan")
        peer.collect("echo", "std_msgs/msg/String")
        if not peer.wait_publishers("echo", 1, 30.0) or not peer.wait_matched("scan", 1, 10.0):
            raise RuntimeError("the echo node did not come up")
        peer.spin_until(lambda: False, 0.5)
        lat = []
        for raw, _ in scans:
            n = len(peer.got["echo"])
            t = time.perf_counter()
            peer.pubs["scan"].publish(raw)
            if not peer.spin_until(lambda: len(peer.got["echo"]) > n, 5.0):
                raise RuntimeError("no echo")
            lat.append(peer.got["echo"][-1][0] - t)
        peer.destroy()
    finally:
        stop_node(proc)
    return np.array(lat) * 1e3


def decode_us(scans) -> tuple[float, float]:
    """Median µs to deserialise one LaserScan: rosbags (what the nodes use) and rclpy's own."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import LaserScan

    from pomona.ros.wire import decode

    raws = [raw for raw, _ in scans]
    out = []
    for f in (lambda r: decode(r, "sensor_msgs/msg/LaserScan"), lambda r: deserialize_message(r, LaserScan)):
        ts = []
        for r in raws * 5:
            t = time.perf_counter()
            f(r)
            ts.append(time.perf_counter() - t)
        out.append(float(np.median(ts)) * 1e6)
    return out[0], out[1]


class _Drop:
    """A sink that keeps nothing (the messages are built and serialised for nobody)."""

    def write(self, topic, stamp_ns, msg) -> None:
        """Drop."""


def frontend_ms(scans, pause_s: float = 0.002) -> tuple[float, float]:
    """Median ms per scan in this process, paced like lockstep: the offline tracker alone, and with the people node's
    front end around it (decode, checks, conversion, the results written as CDR, markers included), without DDS."""
    from pomona.io.cdr_writer import string_cdr
    from pomona.ros.checks import ScanIntake
    from pomona.ros.wire import decode
    from pomona.tracking.messages_cdr import track_messages_cdr
    from pomona.tracking.pipeline import PeopleTracker

    out = []
    for front in (False, True):
        tracker, intake, ts = PeopleTracker("legs"), ScanIntake(), []
        for raw, scan in scans:
            time.sleep(pause_s)
            t = time.perf_counter()
            if front:
                s = intake.take(decode(raw, "sensor_msgs/msg/LaserScan"))
                f = tracker.update(s, None)
                track_messages_cdr(f, f.confirmed())
                string_cdr(f"present {f.counts.present} unique {f.counts.unique}")
            else:
                tracker.update(scan, None)
            ts.append(time.perf_counter() - t)
        out.append(float(np.median(ts)) * 1e3)
    return out[0], out[1]


def highest_rate(rates: dict[int, float]) -> int:
    """The highest rate up to which every rate tried was answered in full (0: none)."""
    best = 0
    for hz in sorted(rates):
        if rates[hz] < 1.0:
            break
        best = hz
    return best


def node_side_ms(log: str) -> tuple[float, float]:
    """The node's own median time per scan (decode + handling) and its pipeline object's alone, from the line it
    logs at shutdown."""
    import re

    m = re.search(r"time per message .*?scan ([0-9.]+) /", log)
    p = re.search(r"pipeline ([0-9.]+) /", log)
    return (float(m.group(1)) if m else float("nan")), (float(p.group(1)) if p else float("nan"))


def _node_peer(kind: str, model: str, log_dir: Path, executor: str):
    """Start ``pomona ros <kind>`` and a peer subscribed to its outputs; return (process, peer, answer topic)."""
    proc = start_node([kind.split("+")[0], "--model", model, "--executor", executor], log_dir)
    try:
        peer = connected_peer(log_dir, dict(OUTPUTS[kind]), name="bench_peer", timeout=60.0, keep_raw=True)
    except AssertionError:
        stop_node(proc)
        raise
    peer.spin_until(lambda: False, 0.5)
    return proc, peer, OUTPUTS[kind][-1][0]


def node_run(kind: str, model: str, scans, log_dir: Path, executor: str = "events") -> tuple[np.ndarray, dict, tuple]:
    """Latencies (ms) in lockstep and the node's own ms per scan then (one node process), and the answered
    fraction per publishing rate (a second one)."""
    proc, peer, answer = _node_peer(kind, model, log_dir, executor)
    try:
        lat = []
        for _, scan in scans:
            raw = restamped_scan(scan)  # stamped now: the follow node refuses scans 0.2 s old at their arrival
            n = len(peer.got[answer])
            t = time.perf_counter()
            peer.pubs["scan"].publish(raw)
            if not peer.spin_until(lambda: len(peer.got[answer]) > n, 5.0):
                raise RuntimeError("no answer")
            lat.append(peer.got[answer][-1][0] - t)
    finally:
        peer.destroy()
        stop_node(proc)
    inside = node_side_ms((log_dir / "node.log").read_text())  # (whole handling, pipeline alone), medians
    proc, peer, answer = _node_peer(kind, model, log_dir, executor)
    try:
        rates = {}
        for hz in RATES:
            peer.spin_until(lambda: False, 0.5)
            n0 = len(peer.got[answer])
            t0 = time.perf_counter()
            for k, (_, scan) in enumerate(scans[:300]):
                while time.perf_counter() < t0 + k / hz:
                    peer.executor.spin_once(timeout_sec=0)
                peer.pubs["scan"].publish(restamped_scan(scan))
            peer.spin_until(lambda: len(peer.got[answer]) - n0 >= min(300, len(scans)), 3.0)
            rates[hz] = (len(peer.got[answer]) - n0) / min(300, len(scans))
    finally:
        peer.destroy()
        stop_node(proc)
    return np.array(lat) * 1e3, rates, inside


def main() -> None:
    """Measure and print a table per node."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bags", nargs="+", default=["positive_1_extracted.bag", "positive_2_extracted.bag"])
    ap.add_argument("--nodes", nargs="+", default=["people", "people+markers", "follow"])
    ap.add_argument("--repeat", type=int, default=2, help="scans of each bag are sent this many times")
    ap.add_argument("--executors", nargs="+", default=["single", "events"])
    ap.add_argument("--frontend-only", action="store_true", help="print the in-process figures and stop")
    args = ap.parse_args()
    import rclpy

    rclpy.init()
    tmp = Path(tempfile.mkdtemp())
    scans0 = recorded_scans(LEG / args.bags[0], "/training_scan")
    ours, theirs = decode_us(scans0)
    print(f"deserialising one {scans0[0][1].n_beams}-beam LaserScan: rosbags {ours:.1f} µs, rclpy {theirs:.1f} µs (median)")
    alone, front = frontend_ms(scans0 * 2)
    print(f"people, in this process, paced 2 ms apart: offline {alone:.2f} ms, with the node's front end {front:.2f} ms "
          f"(+{front - alone:.2f} ms: decode, checks, results built and serialised, markers included)")
    if args.frontend_only:
        return
    print("| node | executor | data | scans | offline median / p99 (ms) | pipeline in the node, median (ms) | "
          "in the node, median (ms) | publish → result median / p99 (ms) | added over the pipeline in the node (ms) | "
          "added over offline (ms) | DDS + rclpy floor median (ms) | highest rate with no drop (Hz) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for executor in args.executors:
        for bag in args.bags:
            scans = recorded_scans(LEG / bag, "/training_scan") * args.repeat
            floor = float(np.median(echo_ms(executor, scans)))
            for kind in args.nodes:
                off = offline_ms(kind.split("+")[0], "legs", [s for _, s in scans])
                lat, rates, (inside, pipe) = node_run(kind, "legs", scans, tmp, executor)
                added = float(np.median(lat) - np.median(off))
                added_here = float(np.median(lat) - pipe)
                print(f"| {kind} | {executor} | {bag} | {len(scans)} | {np.median(off):.2f} / {np.percentile(off, 99):.2f} | "
                      f"{pipe:.2f} | {inside:.2f} | {np.median(lat):.2f} / {np.percentile(lat, 99):.2f} | "
                      f"**{added_here:.2f}** | {added:.2f} | {floor:.2f} | {highest_rate(rates)} "
                      f"({', '.join(f'{hz}: {f:.0%}' for hz, f in rates.items())}) |", flush=True)
    rclpy.shutdown()


if __name__ == "__main__":
    main()
