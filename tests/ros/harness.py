"""A test-side rclpy peer: publishes recorded messages as CDR bytes and collects what a node publishes.

Used by the ROS 2 tests and ``benchmarks/bench_ros.py``. It is a separate rclpy node (in
its own process when the node under test runs as ``pomona ros …``), talking over real
DDS (Fast DDS) — inside the loopback-only network namespace of ``scripts/isolated``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from pomona.ros.node import qos
from pomona.ros.wire import decode, rclpy_type


class Peer:
    """An rclpy node with raw publishers and raw collecting subscriptions (explicit executor)."""

    def __init__(self, name: str = "pomona_test_peer") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        self.rclpy = rclpy
        self.node = Node(name)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.pubs: dict[str, Any] = {}
        self.got: dict[str, list[tuple[float, Any]]] = defaultdict(list)
        self.subs: dict[str, Any] = {}

    def publisher(self, topic: str, msgtype: str, kind: str = "sensor") -> Any:
        """A raw publisher on ``topic`` (sensor-data QoS by default, as a driver)."""
        pub = self.node.create_publisher(rclpy_type(msgtype), topic, qos(kind))
        self.pubs[topic] = pub
        return pub

    def collect(self, topic: str, msgtype: str, kind: str = "reliable", on_msg: Callable[[Any], None] | None = None,
                *, keep_raw: bool = False) -> None:
        """Collect ``(monotonic arrival, rosbags message)`` of ``topic`` in ``self.got[topic]``.

        The arrival is taken as the callback starts, before decoding; ``keep_raw`` keeps the CDR bytes undecoded
        (a latency benchmark must not count this peer's own decoding of earlier messages against the node)."""
        def cb(data: bytes) -> None:
            t = time.perf_counter()
            msg = data if keep_raw else decode(data, msgtype)
            self.got[topic].append((t, msg))
            if on_msg is not None:
                on_msg(msg)

        self.subs[topic] = self.node.create_subscription(rclpy_type(msgtype), topic, cb, qos(kind), raw=True)

    def spin_until(self, cond: Callable[[], bool], timeout: float = 10.0, extra: list | None = None) -> bool:
        """Spin this peer (and ``extra`` executors' nodes) until ``cond()`` or ``timeout`` s."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            self.executor.spin_once(timeout_sec=0.005)
        return cond()

    def wait_matched(self, topic: str, n: int = 1, timeout: float = 10.0) -> bool:
        """Wait until the publisher on ``topic`` has ``n`` subscribers (DDS discovery done)."""
        pub = self.pubs[topic]
        return self.spin_until(lambda: pub.get_subscription_count() >= n, timeout)

    def wait_publishers(self, topic: str, n: int = 1, timeout: float = 10.0) -> bool:
        """Wait until ``topic`` has ``n`` publishers (the node under test is up)."""
        return self.spin_until(lambda: self.node.count_publishers(topic) >= n, timeout)

    def destroy(self) -> None:
        """Destroy the node."""
        self.node.destroy_node()


def connected_peer(log_dir: Path, outputs: dict[str, str], inputs: dict[str, str] | None = None,
                   name: str = "pomona_test_peer", timeout: float = 30.0, keep_raw: bool = False,
                   input_qos: str = "sensor") -> Peer:
    """A peer for a node started with :func:`start_node`: raw publishers on ``inputs`` (default: ``scan``,
    sensor-data QoS, or ``input_qos``), collectors on ``outputs``; returned once the node publishes the first output and has
    subscribed every input (the node's log is the assertion message when it does not); ``keep_raw``: see
    :meth:`Peer.collect`."""
    peer = Peer(name)
    for topic, msgtype in (inputs or {"scan": "sensor_msgs/msg/LaserScan"}).items():
        peer.publisher(topic, msgtype, input_qos)
    for topic, msgtype in outputs.items():
        peer.collect(topic, msgtype, keep_raw=keep_raw)
    first = next(iter(outputs))
    assert peer.wait_publishers(first, 1, timeout), (log_dir / "node.log").read_text()
    for topic in peer.pubs:
        assert peer.wait_matched(topic, 1, 10.0), f"nobody subscribed {topic}"
    return peer


def recorded_scans(path: str | Path, topic: str | None = None) -> list[tuple[bytes, Any]]:
    """``(CDR bytes of a ROS 2 LaserScan, pomona LaserScan)`` per scan of a recording (ROS 1 bags too)."""
    from pomona.io import to_ros
    from pomona.io.reader import open_recording
    from pomona.ros.wire import encode

    with open_recording(path) as rec:
        return [(encode(to_ros.laserscan_msg(s), "sensor_msgs/msg/LaserScan"), s) for s in rec.scans(topic)]


def restamped_scan(scan: Any) -> bytes:
    """The CDR bytes of ``scan`` (a pomona LaserScan) stamped now, on the wall clock: what a driver publishes
    (the follow node refuses scans older than 0.2 s at their arrival)."""
    import dataclasses

    from pomona.io import to_ros
    from pomona.ros.wire import encode

    return encode(to_ros.laserscan_msg(dataclasses.replace(scan, stamp_ns=time.time_ns())), "sensor_msgs/msg/LaserScan")


def recorded_odometry(path: str | Path, topic: str = "/odom") -> list[tuple[bytes, Any]]:
    """``(CDR bytes, pomona Odometry)`` per message of an Odometry topic."""
    from pomona.io import to_ros
    from pomona.io.reader import open_recording
    from pomona.ros.wire import encode

    with open_recording(path) as rec:
        return [(encode(to_ros.odometry_msg(o), "nav_msgs/msg/Odometry"), o) for o in rec.odometry(topic)]


@contextmanager
def no_gc_pauses() -> Iterator[None]:
    """Publishing at a recording's pace without the test process's garbage collector pausing it: after a long
    suite the heap is large, a full collection stalls the loop, and the catching-up burst overflows a best-effort
    subscriber's depth-5 queue (a lost message that is the test's doing, not the node's)."""
    import gc

    gc.collect()
    gc.disable()
    try:
        yield
    finally:
        gc.enable()


def start_node(args: list[str], log_dir: Path) -> subprocess.Popen:
    """``pomona ros <args>`` as a child process (same environment, its stderr to a log file)."""
    env = dict(os.environ, ROS_LOG_DIR=str(log_dir), PYTHONUNBUFFERED="1")
    with open(log_dir / "node.log", "w") as err:  # the child keeps its own descriptor
        return subprocess.Popen([sys.executable, "-m", "pomona.cli.main", "ros", *args], stdout=err,
                                stderr=subprocess.STDOUT, env=env)


def stop_node(proc: subprocess.Popen, timeout: float = 10.0) -> int:
    """SIGINT the node and wait for it to exit; return its exit code."""
    import signal

    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def publish_then_stop(peer: Peer, proc: subprocess.Popen, sends: list[Callable[[], None]],
                      period_s: float) -> tuple[float, int]:
    """Call each of ``sends`` ``period_s`` apart (spinning the peer), wait 1 s, then stop the node (also when a send
    fails); return the time of the last send (perf_counter) and the node's exit code."""
    t_last = 0.0
    try:
        for send in sends:
            send()
            t_last = time.perf_counter()
            peer.spin_until(lambda: False, period_s)
        peer.spin_until(lambda: False, 1.0)
    finally:
        code = stop_node(proc)
    return t_last, code


def check_stale_stop(log_dir: Path, code: int, peer: Peer, t_last: float, what: str) -> str:
    """The node exited with 0; after its input stopped at ``t_last``, ``cmd_vel`` kept coming from the timer, was
    zero from within 1 s on (loose: two processes) and stayed zero, the last state was fail-safe, and the node's
    own clock saw the stale input after 200–260 ms (``-> failsafe: no <what> for N ms``). Returns the node's log."""
    import re

    log = (log_dir / "node.log").read_text()
    assert code == 0, log
    after = [(t - t_last, m.linear.x, m.angular.z) for t, m in peer.got["cmd_vel"] if t > t_last]
    assert len(after) >= 40, f"the timer publishes cmd_vel at 50 Hz without a {what}"
    zero_from = next(dt for dt, v, w in after if v == 0.0 and w == 0.0 and all(
        v2 == 0.0 and w2 == 0.0 for dt2, v2, w2 in after if dt2 >= dt))
    assert zero_from <= 1.0, f"zero velocity only {zero_from:.3f} s after the last {what}"
    assert peer.got["follow/state"][-1][1].data == "failsafe", log
    gaps = [int(g) for g in re.findall(rf"-> failsafe: no {what} for (\d+) ms", log)]
    assert gaps and 200 < gaps[-1] <= 200 + 3 * 20, f"the node saw the stale input after {gaps} ms"
    return log
