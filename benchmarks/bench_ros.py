"""What the ROS 2 front end costs (issue 8 goal: ≤ 1 ms per scan over the offline pipeline).

For each node, on the real leg_tracker bags (and a simulated following run for
``follow``), the node runs as ``pomona ros <node>`` in its own process and this script's
rclpy peer publishes the scans over Fast DDS (loopback):

* **latency**: one scan at a time (lockstep), from ``publish()`` to the arrival of the
  node's last message for that scan, with the result topics subscribed (``people``) and
  with the MarkerArray too, as a viewer would (``people+markers``; a topic nobody
  subscribes to is not serialised); beside it the **offline** time of the same
  pipeline object on the same scans in this process (``PeopleTracker.update`` /
  ``Follower.on_scan``, the same code the node runs); the difference is what ROS adds:
  deserialising, the checks, serialising and publishing the results, and DDS both ways;
* **sustained rate**: the scans published at a fixed rate, 300 per rate; the highest
  rate at which the node answered every scan (sensor-data QoS: best effort, depth 5,
  so a node that falls behind loses scans).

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
from tests.ros.harness import Peer, recorded_scans, start_node, stop_node  # noqa: E402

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


def node_run(kind: str, model: str, scans, log_dir: Path) -> tuple[np.ndarray, dict]:
    """Latencies (ms) in lockstep, then the answered fraction per publishing rate."""
    proc = start_node([kind.split("+")[0], "--model", model], log_dir)
    try:
        peer = Peer("bench_peer")
        peer.publisher("scan", "sensor_msgs/msg/LaserScan")
        for topic, typ in OUTPUTS[kind]:
            peer.collect(topic, typ)
        answer = OUTPUTS[kind][-1][0]
        if not peer.wait_publishers(answer, 1, 60.0) or not peer.wait_matched("scan", 1, 10.0):
            raise RuntimeError((log_dir / "node.log").read_text())
        peer.spin_until(lambda: False, 0.5)
        lat = []
        for raw, _ in scans:
            n = len(peer.got[answer])
            t = time.perf_counter()
            peer.pubs["scan"].publish(raw)
            if not peer.spin_until(lambda: len(peer.got[answer]) > n, 5.0):
                raise RuntimeError("no answer")
            lat.append(peer.got[answer][-1][0] - t)
        rates = {}
        for hz in RATES:
            peer.spin_until(lambda: False, 0.5)
            n0 = len(peer.got[answer])
            t0 = time.perf_counter()
            for k, (raw, _) in enumerate(scans[:300]):
                while time.perf_counter() < t0 + k / hz:
                    peer.executor.spin_once(timeout_sec=0)
                peer.pubs["scan"].publish(raw)
            peer.spin_until(lambda: len(peer.got[answer]) - n0 >= min(300, len(scans)), 3.0)
            rates[hz] = (len(peer.got[answer]) - n0) / min(300, len(scans))
        peer.destroy()
    finally:
        stop_node(proc)
    return np.array(lat) * 1e3, rates


def main() -> None:
    """Measure and print a table per node."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bags", nargs="+", default=["positive_1_extracted.bag", "positive_2_extracted.bag"])
    ap.add_argument("--nodes", nargs="+", default=["people", "people+markers", "follow"])
    ap.add_argument("--repeat", type=int, default=2, help="scans of each bag are sent this many times")
    args = ap.parse_args()
    import rclpy

    rclpy.init()
    tmp = Path(tempfile.mkdtemp())
    print("| node | data | scans | offline median / p99 (ms) | node latency median / p99 (ms) | added median (ms) | "
          "highest rate with no drop (Hz) |")
    print("|---|---|---|---|---|---|---|")
    for kind in args.nodes:
        for bag in args.bags:
            scans = recorded_scans(LEG / bag, "/training_scan") * args.repeat
            off = offline_ms(kind.split("+")[0], "legs", [s for _, s in scans])
            lat, rates = node_run(kind, "legs", scans, tmp)
            ok = [hz for hz, f in rates.items() if f >= 1.0]
            best = max(ok) if ok else 0
            print(f"| {kind} | {bag} | {len(scans)} | {np.median(off):.2f} / {np.percentile(off, 99):.2f} | "
                  f"{np.median(lat):.2f} / {np.percentile(lat, 99):.2f} | {np.median(lat) - np.median(off):.2f} | "
                  f"{best} (answered at {', '.join(f'{hz}: {f:.0%}' for hz, f in rates.items())}) |", flush=True)
    rclpy.shutdown()


if __name__ == "__main__":
    main()
