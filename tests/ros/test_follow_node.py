"""`pomona ros follow` against real ROS 2: the offline replay's targets and states, and zero velocity on stale input."""

from __future__ import annotations

import csv
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from pomona.cli.main import app
from tests.ros.harness import Peer, recorded_odometry, recorded_scans, start_node, stop_node

pytestmark = pytest.mark.ros


def _mount(bag) -> str:
    from pomona.io.reader import open_recording

    with open_recording(bag) as rec:
        m = rec.tf_buffer().lookup("base_link", "laser")
    return f"[{m.position[0]},{m.position[1]},{float(2 * np.arctan2(m.quaternion[2], m.quaternion[3]))}]"


def test_node_targets_and_states_equal_the_offline_replay(rclpy_context, follow_bag):
    """A simulated robot following a worker: per scan, the node's target (PointStamped) and state (String) give
    exactly the rows of `pomona follow replay --odom-topic /odom` (stamp_ns,x,y,state)."""
    import rclpy

    from pomona.ros.follow import FollowNode

    rclpy.shutdown()
    rclpy.init(args=["x", "--ros-args", "-p", "odom_topic:=odom", "-p", f"mount:={_mount(follow_bag)}"])
    peer = Peer()
    node = FollowNode(model="torso")
    peer.executor.add_node(node.ros.node)
    peer.publisher("scan", "sensor_msgs/msg/LaserScan")
    peer.publisher("odom", "nav_msgs/msg/Odometry")
    states, targets = [], {}
    peer.collect("follow/state", "std_msgs/msg/String")
    peer.collect("follow/target", "geometry_msgs/msg/PointStamped")
    scans, odom = recorded_scans(follow_bag, "/scan"), recorded_odometry(follow_bag, "/odom")
    j = 0
    for i, (raw, scan) in enumerate(scans[:-1]):
        while j < len(odom) and odom[j][1].stamp_ns <= scan.stamp_ns + 30_000_000:
            peer.pubs["odom"].publish(odom[j][0])
            j += 1
        peer.spin_until(lambda: False, 0.005)
        n = node.input.processed
        peer.pubs["scan"].publish(raw)
        assert peer.spin_until(lambda: node.input.processed > n and len(peer.got["follow/state"]) > len(states), 5.0)
        peer.spin_until(lambda: False, 0.005)
        states.append(peer.got["follow/state"][-1][1].data)
        for _, m in peer.got["follow/target"]:
            targets[m.header.stamp.sec * 10**9 + m.header.stamp.nanosec] = m
    out = Path(tempfile.mkdtemp()) / "t.csv"
    res = CliRunner().invoke(app, ["follow", "replay", str(follow_bag), "--model", "torso", "--odom-topic", "/odom",
                                   "--out", str(out)])
    assert res.exit_code == 0, res.output
    want = list(csv.reader(open(out)))[1:len(scans)]
    assert len(want) == len(states) == len(scans) - 1
    got = []
    for (_, scan), state in zip(scans, states):
        t = targets.get(scan.stamp_ns)
        xy = ("", "") if t is None else (f"{t.point.x:.4f}", f"{t.point.y:.4f}")
        got.append([str(scan.stamp_ns), *xy, state])
    assert sum(1 for r in want if r[1]) > 20  # the target was locked for most of the run
    assert got == want
    assert {m.header.frame_id for m in targets.values()} == {"laser"}
    node.ros.destroy()


def test_zero_velocity_from_the_timer_when_the_scans_stop(node_log_dir, follow_bag, rclpy_context):
    """`pomona ros follow` in its own process: scans at 10 Hz, then the publisher stops mid-stream. cmd_vel keeps
    coming from the timer, and within 200 ms (+ one control period + delivery) of the last scan it is zero, the
    state fail-safe, and it stays zero."""
    proc = start_node(["follow", "--model", "torso"], node_log_dir)
    try:
        peer = Peer()
        peer.publisher("scan", "sensor_msgs/msg/LaserScan")
        peer.collect("cmd_vel", "geometry_msgs/msg/Twist")
        peer.collect("follow/state", "std_msgs/msg/String")
        assert peer.wait_publishers("cmd_vel", 1, 30.0), (node_log_dir / "node.log").read_text()
        assert peer.wait_matched("scan", 1, 10.0)
        scans = recorded_scans(follow_bag, "/scan")[:30]
        t_last = 0.0
        for raw, _ in scans:
            peer.pubs["scan"].publish(raw)
            t_last = time.perf_counter()
            peer.spin_until(lambda: False, 0.1)
        peer.spin_until(lambda: False, 1.0)
    finally:
        code = stop_node(proc)
    log = (node_log_dir / "node.log").read_text()
    assert code == 0, log
    cmds = peer.got["cmd_vel"]
    after = [(t - t_last, m.linear.x, m.angular.z) for t, m in cmds if t > t_last]
    assert len(after) >= 40, "the timer publishes cmd_vel at 50 Hz without scans"
    zero_from = next(dt for dt, v, w in after if v == 0.0 and w == 0.0 and all(
        v2 == 0.0 and w2 == 0.0 for dt2, v2, w2 in after if dt2 >= dt))
    assert zero_from <= 0.2 + 0.02 + 0.05, f"zero velocity only {zero_from:.3f} s after the last scan"
    assert peer.got["follow/state"][-1][1].data == "failsafe"
    assert "no scan for" in log
    moving = [m for t, m in cmds if t <= t_last and (m.linear.x != 0.0 or m.angular.z != 0.0)]
    assert moving, "the robot was commanded to move while the scans came"


def test_a_last_zero_velocity_when_the_node_is_stopped_while_moving(node_log_dir, follow_bag, rclpy_context):
    """SIGINT while the robot is commanded to move (well within the 200 ms stale limit): the node's last cmd_vel,
    sent as it stops, is zero, and it exits with code 0."""
    import signal

    proc = start_node(["follow", "--model", "torso"], node_log_dir)
    try:
        peer = Peer()
        peer.publisher("scan", "sensor_msgs/msg/LaserScan")
        peer.collect("cmd_vel", "geometry_msgs/msg/Twist")
        assert peer.wait_publishers("cmd_vel", 1, 30.0), (node_log_dir / "node.log").read_text()
        assert peer.wait_matched("scan", 1, 10.0)
        for raw, _ in recorded_scans(follow_bag, "/scan"):  # until the robot is commanded to move
            peer.pubs["scan"].publish(raw)
            peer.spin_until(lambda: False, 0.1)
            last = peer.got["cmd_vel"][-1][1]
            if last.linear.x != 0.0 or last.angular.z != 0.0:
                break
        assert last.linear.x != 0.0 or last.angular.z != 0.0, "moving when stopped"
        proc.send_signal(signal.SIGINT)
        t_sig = time.perf_counter()
        peer.spin_until(lambda: proc.poll() is not None, 10.0)
        peer.spin_until(lambda: False, 0.3)
    finally:
        code = stop_node(proc)
    log = (node_log_dir / "node.log").read_text()
    assert code == 0, log
    t, final = peer.got["cmd_vel"][-1]
    assert (final.linear.x, final.angular.z) == (0.0, 0.0) and t - t_sig < 0.2
    assert "sent a zero cmd_vel" in log
