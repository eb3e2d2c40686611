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
from tests.ros.harness import (Peer, check_stale_stop, connected_peer, publish_then_stop, recorded_odometry, recorded_scans,
                               restamped_scan, start_node, stop_node)

pytestmark = pytest.mark.ros


def _mount(bag) -> str:
    from pomona.io.reader import open_recording

    with open_recording(bag) as rec:
        m = rec.tf_buffer().lookup("base_link", "laser")
    return f"[{m.position[0]},{m.position[1]},{float(2 * np.arctan2(m.quaternion[2], m.quaternion[3]))}]"


def _under_sim_time(peer: Peer, node, scans, feed: list[tuple[int, str, bytes]]):
    """Publish every scan but the last, one at a time, after the ``feed`` messages ``(stamp, topic, bytes)`` stamped
    up to 30 ms after it and ``/clock`` at its stamp; per scan the state, the targets by stamp, the command."""
    from pomona.io.typestore import get_typestore
    from pomona.ros.wire import encode

    T = get_typestore().types
    states, targets, commands, j = [], {}, [], 0
    for raw, scan in scans[:-1]:
        while j < len(feed) and feed[j][0] <= scan.stamp_ns + 30_000_000:
            peer.pubs[feed[j][1]].publish(feed[j][2])
            j += 1
        sec, nsec = divmod(scan.stamp_ns, 10**9)
        peer.pubs["/clock"].publish(encode(T["rosgraph_msgs/msg/Clock"](clock=T["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=nsec)), "rosgraph_msgs/msg/Clock"))
        assert peer.spin_until(lambda: node.ros.now_ns() == scan.stamp_ns, 5.0)
        n = node.input.processed
        peer.pubs["scan"].publish(raw)
        # every state the node has sent so far has arrived (the timer may send one between scans, too)
        assert peer.spin_until(lambda: node.input.processed > n and len(peer.got["follow/state"])
                               >= node.ros.sent["/follow/state"], 5.0)
        peer.spin_until(lambda: False, 0.003)
        states.append(peer.got["follow/state"][-1][1].data)
        commands.append((node.follower.command.v, node.follower.command.w))
        for _, m in peer.got["follow/target"]:
            targets[m.header.stamp.sec * 10**9 + m.header.stamp.nanosec] = m
    return states, targets, commands


def test_node_equals_the_offline_replay_under_sim_time(rclpy_context, follow_bag):
    """A simulated robot following a worker, replayed through the node with `use_sim_time` and the scans' stamps on
    `/clock` (as `ros2 bag play --clock` does): per scan, the node's target (PointStamped) and state (String) give
    exactly the rows of `pomona follow replay --odom-topic /odom` (stamp_ns,x,y,state), and its command equals the
    offline follower's (to 1e-5 m/s: the pose is interpolated over a window of odometry)."""
    import rclpy

    from pomona.follow.follower import Follower
    from pomona.follow.replay import replay_recording
    from pomona.ros.follow import FollowNode

    rclpy.shutdown()
    rclpy.init(args=["x", "--ros-args", "-p", "use_sim_time:=true", "-p", "odom_topic:=odom",
                     "-p", f"mount:={_mount(follow_bag)}"])
    peer = Peer()
    node = FollowNode(model="torso")
    peer.executor.add_node(node.ros.node)
    peer.publisher("scan", "sensor_msgs/msg/LaserScan")
    peer.publisher("odom", "nav_msgs/msg/Odometry")
    peer.publisher("/clock", "rosgraph_msgs/msg/Clock", "reliable")
    peer.collect("follow/state", "std_msgs/msg/String")
    peer.collect("follow/target", "geometry_msgs/msg/PointStamped")
    peer.collect("cmd_vel", "geometry_msgs/msg/Twist")
    assert peer.wait_matched("/clock")
    scans, odom = recorded_scans(follow_bag, "/scan"), recorded_odometry(follow_bag, "/odom")
    feed = [(o.stamp_ns, "odom", raw) for raw, o in odom]
    states, targets, commands = _under_sim_time(peer, node, scans, feed)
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
    offline = []
    replay_recording(follow_bag, Follower("torso"), lambda scan, step: offline.append((step.command.v, step.command.w)),
                     odom_topic="/odom", progress=False)
    # the live pose is interpolated over a window of odometry (equal to ~1e-12 m), which pure pursuit turns into
    # differences of ~1e-7 m/s at most (measured: 2.6e-7)
    np.testing.assert_allclose(commands, offline[:len(commands)], rtol=0, atol=1e-5)
    assert any(v != 0.0 for v, _ in commands)
    last = peer.got["cmd_vel"][-1][1]
    assert (last.linear.x, last.angular.z) == commands[-1]
    node.ros.destroy()


@pytest.mark.tf2
def test_node_with_tf_equals_the_offline_replay_with_fixed_frame(rclpy_context, follow_bag):
    """`fixed_frame:=odom`: the scan pose from live /tf + /tf_static (under sim time); per scan the node's target and
    state give exactly the rows of `pomona follow replay --fixed-frame odom`."""
    import rclpy

    from pomona.io import to_ros
    from pomona.io.reader import open_recording
    from pomona.ros.follow import FollowNode
    from pomona.ros.wire import encode

    rclpy.shutdown()
    rclpy.init(args=["x", "--ros-args", "-p", "use_sim_time:=true", "-p", "fixed_frame:=odom"])
    peer = Peer()
    node = FollowNode(model="torso")
    peer.executor.add_node(node.ros.node)
    for topic, kind, qos in (("scan", "sensor_msgs/msg/LaserScan", "sensor"), ("/tf", "tf2_msgs/msg/TFMessage", "tf"),
                             ("/tf_static", "tf2_msgs/msg/TFMessage", "latched"),
                             ("/clock", "rosgraph_msgs/msg/Clock", "reliable")):
        peer.publisher(topic, kind, qos)
    peer.collect("follow/state", "std_msgs/msg/String")
    peer.collect("follow/target", "geometry_msgs/msg/PointStamped")
    assert peer.wait_matched("/clock") and peer.wait_matched("/tf") and peer.wait_matched("/tf_static")
    with open_recording(follow_bag) as rec:
        dynamic = [(tf.stamp_ns, encode(to_ros.tf_message([tf]), "tf2_msgs/msg/TFMessage")) for tf in rec.transforms("/tf")]
        static = list(rec.transforms("/tf_static"))
    peer.pubs["/tf_static"].publish(encode(to_ros.tf_message(static), "tf2_msgs/msg/TFMessage"))
    scans = recorded_scans(follow_bag, "/scan")
    states, targets, _ = _under_sim_time(peer, node, scans, [(t, "/tf", raw) for t, raw in dynamic])
    out = Path(tempfile.mkdtemp()) / "t.csv"
    res = CliRunner().invoke(app, ["follow", "replay", str(follow_bag), "--model", "torso", "--fixed-frame", "odom",
                                   "--out", str(out)])
    assert res.exit_code == 0, res.output
    want = list(csv.reader(open(out)))[1:len(scans)]
    got = []
    for (_, scan), state in zip(scans, states):
        t = targets.get(scan.stamp_ns)
        got.append([str(scan.stamp_ns), *(("", "") if t is None else (f"{t.point.x:.4f}", f"{t.point.y:.4f}")), state])
    assert sum(1 for r in want if r[1]) > 20 and got == want
    node.ros.destroy()


def test_nan_odometry_never_reaches_cmd_vel(rclpy_context, follow_bag):
    """Odometry with a NaN position is dropped with a logged reason; every command published stays finite."""
    import rclpy

    from pomona.io import to_ros
    from pomona.ros.follow import FollowNode
    from pomona.ros.wire import encode
    from pomona.types import Odometry, Pose3D

    rclpy.shutdown()
    rclpy.init(args=["x", "--ros-args", "-p", "odom_topic:=odom", "-p", f"mount:={_mount(follow_bag)}"])
    peer = Peer()
    node = FollowNode(model="torso")
    peer.executor.add_node(node.ros.node)
    peer.publisher("scan", "sensor_msgs/msg/LaserScan")
    peer.publisher("odom", "nav_msgs/msg/Odometry")
    peer.collect("cmd_vel", "geometry_msgs/msg/Twist")
    scans, odom = recorded_scans(follow_bag, "/scan"), recorded_odometry(follow_bag, "/odom")
    j = 0
    for k, (raw, scan) in enumerate(scans[:40]):
        while j < len(odom) and odom[j][1].stamp_ns <= scan.stamp_ns + 30_000_000:
            o = odom[j][1]
            if k == 20:  # one odometry message with a NaN position
                o = Odometry(o.stamp_ns, o.frame_id, o.child_frame_id, Pose3D(np.array([np.nan, 0.0, 0.0]), o.pose.quaternion),
                             o.linear_velocity, o.angular_velocity)
            peer.pubs["odom"].publish(encode(to_ros.odometry_msg(o), "nav_msgs/msg/Odometry"))
            j += 1
        peer.spin_until(lambda: False, 0.005)
        peer.pubs["scan"].publish(raw)
        peer.spin_until(lambda: False, 0.02)
    cmds = [(m.linear.x, m.angular.z) for _, m in peer.got["cmd_vel"]]
    assert cmds and np.isfinite(cmds).all()
    assert any("not finite" in k for k in node.ros.dropped), dict(node.ros.dropped)
    node.ros.destroy()


def test_zero_velocity_from_the_timer_when_the_scans_stop(node_log_dir, follow_bag, rclpy_context):
    """`pomona ros follow` in its own process: scans at 10 Hz, then the publisher stops mid-stream. cmd_vel keeps
    coming from the timer, and within 200 ms (+ one control period + delivery) of the last scan it is zero, the
    state fail-safe, and it stays zero."""
    proc = start_node(["follow", "--model", "torso"], node_log_dir)
    try:
        peer = connected_peer(node_log_dir, {"cmd_vel": "geometry_msgs/msg/Twist", "follow/state": "std_msgs/msg/String"})
    except BaseException:
        stop_node(proc)
        raise
    sends = [lambda scan=scan: peer.pubs["scan"].publish(restamped_scan(scan))
             for _, scan in recorded_scans(follow_bag, "/scan")[:30]]
    t_last, code = publish_then_stop(peer, proc, sends, 0.1)
    check_stale_stop(node_log_dir, code, peer, t_last, "scan")
    cmds = peer.got["cmd_vel"]
    moving = [m for t, m in cmds if t <= t_last and (m.linear.x != 0.0 or m.angular.z != 0.0)]
    assert moving, "the robot was commanded to move while the scans came"


def test_a_last_zero_velocity_when_the_node_is_stopped_while_moving(node_log_dir, follow_bag, rclpy_context):
    """SIGINT while the robot is commanded to move (well within the 200 ms stale limit): the node's last cmd_vel,
    sent as it stops, is zero, and it exits with code 0."""
    import signal

    # stale input only after 5 s here, so the last zero can only come from close()
    proc = start_node(["follow", "--model", "torso", "--set", "supervisor.stale_after_s=5"], node_log_dir)
    try:
        peer = connected_peer(node_log_dir, {"cmd_vel": "geometry_msgs/msg/Twist"})
        assert peer.spin_until(lambda: len(peer.got["cmd_vel"]) > 0, 10.0)  # the timer's commands come through
        for _, scan in recorded_scans(follow_bag, "/scan"):  # until the robot is commanded to move
            peer.pubs["scan"].publish(restamped_scan(scan))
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
    assert (final.linear.x, final.angular.z) == (0.0, 0.0) and t - t_sig < 2.0
    assert any((m.linear.x, m.angular.z) != (0.0, 0.0) for t2, m in peer.got["cmd_vel"] if t_sig - 0.3 < t2 < t_sig)
    assert "sent a zero cmd_vel" in log
