"""`pomona ros follow-rgbd` against real ROS 2: the offline RGB-D replay's targets and states, and zero velocity on
stale input."""

from __future__ import annotations

import csv
import re
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from pomona.cli.main import app
from tests.ros.harness import (Peer, check_stale_stop, connected_peer, publish_then_stop, recorded_odometry, start_node,
                               stop_node)

pytestmark = pytest.mark.ros

COLOUR, DEPTH, INFO = "/camera/color/image_raw", "/camera/depth/image_raw", "/camera/color/camera_info"
IMAGE = "sensor_msgs/msg/Image"


@pytest.fixture(scope="module")
def rgbd_bag(tmp_path_factory) -> Path:
    """A 2.5 s closed-loop RGB-D following run (follow-rgbd, seed 0): colour, depth, camera info, /odom, TF."""
    out = tmp_path_factory.mktemp("rgbd") / "run.mcap"
    res = CliRunner().invoke(app, ["follow", "sim", "follow-rgbd", "--sensor", "rgbd", "--seed", "0", "--duration",
                                   "2.5", "--json", str(out.with_suffix(".json")), "--out", str(out), "-q"])
    assert res.exit_code == 0, res.output
    return out


def _recorded(bag: Path):
    """``(stamp, topic, CDR bytes)`` of the camera topics in log order, the camera info's bytes, the mount parameter."""
    from pomona.follow.rgbd.camera import mount_from_optical
    from pomona.geometry import se3_matrix
    from pomona.io.reader import open_recording
    from pomona.ros.wire import encode

    with open_recording(bag) as rec:
        images = [(m.msg.header.stamp.sec * 10**9 + m.msg.header.stamp.nanosec, m.topic, encode(m.msg, IMAGE))
                  for m in rec.messages([COLOUR, DEPTH])]
        info = encode(next(m.msg for m in rec.messages([INFO])), "sensor_msgs/msg/CameraInfo")
        m = rec.tf_buffer().lookup("base_link", "camera_optical_frame")
    xyz, rpy = mount_from_optical(se3_matrix(m.position, m.quaternion))
    return images, info, "[" + ",".join(repr(float(v)) for v in (*xyz, *rpy)) + "]"


def _clock(peer: Peer, stamp_ns: int) -> None:
    from pomona.io.typestore import get_typestore
    from pomona.ros.wire import encode

    T = get_typestore().types
    sec, nsec = divmod(stamp_ns, 10**9)
    peer.pubs["/clock"].publish(encode(T["rosgraph_msgs/msg/Clock"](clock=T["builtin_interfaces/msg/Time"](
        sec=sec, nanosec=nsec)), "rosgraph_msgs/msg/Clock"))


def _rows(targets: dict, frames: list[tuple[int, str]]) -> list[list[str]]:
    out = []
    for stamp, state in frames:
        t = targets.get(stamp)
        out.append([str(stamp), *(("", "") if t is None else (f"{t.point.x:.4f}", f"{t.point.y:.4f}")), state])
    return out


def _play(peer: Peer, node, images, feed) -> tuple[list[tuple[int, str]], dict]:
    """Each frame's two images under sim time (``/clock`` at its stamp, the ``feed`` messages up to 30 ms after it
    first); per frame the state the node published, and its targets by stamp."""
    by_stamp: dict[int, list[tuple[str, bytes]]] = {}
    for stamp, topic, raw in images:
        by_stamp.setdefault(stamp, []).append((topic, raw))
    frames, targets, j = [], {}, 0
    for stamp in sorted(by_stamp):
        while j < len(feed) and feed[j][0] <= stamp + 30_000_000:
            peer.pubs[feed[j][1]].publish(feed[j][2])
            j += 1
        _clock(peer, stamp)
        assert peer.spin_until(lambda: node.ros.now_ns() == stamp, 5.0)
        n = node.input.processed
        for topic, raw in by_stamp[stamp]:
            peer.pubs[topic.lstrip("/")].publish(raw)
        assert peer.spin_until(lambda: node.input.processed > n and len(peer.got["follow/state"])
                               >= node.ros.sent["/follow/state"], 10.0), dict(node.ros.dropped)
        frames.append((stamp, peer.got["follow/state"][-1][1].data))
    assert peer.spin_until(lambda: len(peer.got["follow/target"]) >= node.ros.sent["/follow/target"], 5.0)
    for _, m in peer.got["follow/target"]:
        targets[m.header.stamp.sec * 10**9 + m.header.stamp.nanosec] = m
    return frames, targets


def _peer(extra: tuple = ()) -> Peer:
    peer = Peer()
    for topic in (COLOUR, DEPTH):
        peer.publisher(topic.lstrip("/"), IMAGE, "reliable")
    peer.publisher(INFO.lstrip("/"), "sensor_msgs/msg/CameraInfo", "reliable")
    peer.publisher("/clock", "rosgraph_msgs/msg/Clock", "reliable")
    for topic, kind, q in extra:
        peer.publisher(topic, kind, q)
    peer.collect("follow/state", "std_msgs/msg/String")
    peer.collect("follow/target", "geometry_msgs/msg/PointStamped")
    peer.collect("cmd_vel", "geometry_msgs/msg/Twist")
    return peer


TOPIC_ARGS = ["-p", f"color_topic:={COLOUR}", "-p", f"depth_topic:={DEPTH}", "-p", f"info_topic:={INFO}"]
RELIABLE = TOPIC_ARGS + ["-p", "image_qos:=reliable"]  # the step-by-step tests must not lose an image


def _offline(bag: Path, *args: str) -> list[list[str]]:
    out = Path(tempfile.mkdtemp()) / "t.csv"
    res = CliRunner().invoke(app, ["follow", "replay", str(bag), "--sensor", "rgbd", "--out", str(out), *args])
    assert res.exit_code == 0, res.output
    return list(csv.reader(open(out)))[1:]


def test_node_equals_the_offline_rgbd_replay_under_sim_time(rclpy_context, rgbd_bag):
    """The simulated robot's camera replayed through the node with `use_sim_time`, odometry and the camera mount as a
    parameter: per frame, the node's target (PointStamped in base_link) and state give exactly the rows of
    `pomona follow replay --sensor rgbd --odom-topic /odom` (which takes the mount from the bag's TF)."""
    import rclpy

    from pomona.ros.follow_rgbd import RgbdFollowNode

    images, info, mount = _recorded(rgbd_bag)
    rclpy.shutdown()
    rclpy.init(args=["x", "--ros-args", "-p", "use_sim_time:=true", "-p", "odom_topic:=odom",
                     "-p", f"camera_mount:={mount}", *RELIABLE])
    peer = _peer((("odom", "nav_msgs/msg/Odometry", "sensor"),))
    node = RgbdFollowNode()
    peer.executor.add_node(node.ros.node)
    for topic in ("/clock", INFO.lstrip("/"), COLOUR.lstrip("/"), "odom"):
        assert peer.wait_matched(topic)
    _clock(peer, images[0][0])
    peer.pubs[INFO.lstrip("/")].publish(info)
    assert peer.spin_until(lambda: node.input.camera is not None, 5.0)
    feed = [(o.stamp_ns, "odom", raw) for raw, o in recorded_odometry(rgbd_bag, "/odom")]
    frames, targets = _play(peer, node, images, feed)
    want = _offline(rgbd_bag, "--odom-topic", "/odom")
    got = _rows(targets, frames)
    assert len(got) == len(want) >= 30
    assert sum(1 for r in want if r[1]) > 20  # the worker was locked for most of the run
    assert got == want
    assert {m.header.frame_id for m in targets.values()} == {"base_link"}
    assert any(m.linear.x != 0.0 for _, m in peer.got["cmd_vel"])
    node.ros.destroy()


@pytest.mark.tf2
def test_node_with_tf_equals_the_offline_rgbd_replay_with_fixed_frame(rclpy_context, rgbd_bag):
    """`fixed_frame:=odom`, no camera_mount: the mount from live /tf_static and the base pose from /tf; per frame the
    node's rows equal `pomona follow replay --sensor rgbd --fixed-frame odom`'s."""
    import rclpy

    from pomona.io import to_ros
    from pomona.io.reader import open_recording
    from pomona.ros.follow_rgbd import RgbdFollowNode
    from pomona.ros.wire import encode

    images, info, _ = _recorded(rgbd_bag)
    rclpy.shutdown()
    rclpy.init(args=["x", "--ros-args", "-p", "use_sim_time:=true", "-p", "fixed_frame:=odom", *RELIABLE])
    peer = _peer((("/tf", "tf2_msgs/msg/TFMessage", "tf"), ("/tf_static", "tf2_msgs/msg/TFMessage", "latched")))
    node = RgbdFollowNode()
    peer.executor.add_node(node.ros.node)
    for topic in ("/clock", "/tf", "/tf_static", COLOUR.lstrip("/")):
        assert peer.wait_matched(topic)
    with open_recording(rgbd_bag) as rec:
        dynamic = [(tf.stamp_ns, "/tf", encode(to_ros.tf_message([tf]), "tf2_msgs/msg/TFMessage"))
                   for tf in rec.transforms("/tf")]
        static = list(rec.transforms("/tf_static"))
    _clock(peer, images[0][0])
    peer.pubs[INFO.lstrip("/")].publish(info)
    peer.pubs["/tf_static"].publish(encode(to_ros.tf_message(static), "tf2_msgs/msg/TFMessage"))
    assert peer.spin_until(lambda: node.input.camera is not None, 5.0)
    frames, targets = _play(peer, node, images, dynamic)
    want = _offline(rgbd_bag, "--fixed-frame", "odom")
    assert sum(1 for r in want if r[1]) > 20 and _rows(targets, frames) == want
    node.ros.destroy()


def test_zero_velocity_when_the_frames_stop(node_log_dir, rgbd_bag, rclpy_context, monkeypatch):
    """`pomona ros follow-rgbd` in its own process, on the wall clock, with the packaged Fast DDS profile
    (`pomona ros fastdds-profile`; Fast DDS loads profiles once per process, so this one keeps its own): the
    recording's frames at about its 15 Hz (restamped as they are sent), then the camera stops mid-stream. cmd_vel
    keeps coming from the timer; soon after the last frame it is zero, the state fail-safe; every image was handled;
    the robot was moving before."""
    from pomona.io.reader import open_recording
    from pomona.ros.runtime import fastdds_profile
    from pomona.ros.wire import encode

    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", str(fastdds_profile()))  # the child inherits it

    images, info, mount = _recorded(rgbd_bag)
    with open_recording(rgbd_bag) as rec:
        msgs = [(m.topic, m.msg) for m in rec.messages([COLOUR, DEPTH])]
    proc = start_node(["follow-rgbd", "--ros-args", "-p", f"camera_mount:={mount}", *RELIABLE], node_log_dir)
    try:
        peer = connected_peer(node_log_dir, {"cmd_vel": "geometry_msgs/msg/Twist", "follow/state": "std_msgs/msg/String"},
                              {COLOUR.lstrip("/"): IMAGE, DEPTH.lstrip("/"): IMAGE,
                               INFO.lstrip("/"): "sensor_msgs/msg/CameraInfo"}, timeout=60.0, input_qos="reliable")
        peer.pubs[INFO.lstrip("/")].publish(info)  # the driver's camera info is flowing before the first frame
        peer.spin_until(lambda: False, 0.5)
    except BaseException:
        stop_node(proc)
        raise

    def send(pair) -> None:  # one frame, restamped now, with its camera info as a driver sends it
        now = time.time_ns()
        for topic, msg in pair:
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 10**9)
            peer.pubs[topic.lstrip("/")].publish(encode(msg, IMAGE))
        peer.pubs[INFO.lstrip("/")].publish(info)

    sends = [lambda k=k: send(msgs[k:k + 2]) for k in range(0, len(msgs), 2)]
    t_last, code = publish_then_stop(peer, proc, sends, 0.06)
    log = check_stale_stop(node_log_dir, code, peer, t_last, "frame")
    cmds = peer.got["cmd_vel"]
    n = len(msgs) // 2  # every image arrived and was handled, none dropped
    assert re.search(rf"camera/color/image_raw [\d.]+ / [\d.]+ ms over {n};", log), log[-600:]
    assert re.search(rf"camera/depth/image_raw [\d.]+ / [\d.]+ ms over {n};", log), log[-600:]
    assert " 0 dropped" in log
    assert any(m.linear.x != 0.0 for t, m in cmds if t <= t_last), "the robot was commanded to move " + log[-2000:]
    assert np.isfinite([(m.linear.x, m.angular.z) for _, m in cmds]).all()


@pytest.mark.parametrize("args, match", [
    (["-p", "config.supervisor.stale_after_s:=5.0"], "did you mean config.follow.supervisor.stale_after_s"),
    (["-p", "init_box:=[1.0, 2.0]"], "init_box must be four finite numbers"),
    (["-p", "camera_mount:=[0.5, 0.0]"], "camera_mount must be six finite numbers"),
    (["-p", "image_qos:=fast"], "image_qos must be sensor or reliable"),
    (["-p", "odom_topic:=odom", "-p", "fixed_frame:=odom"], "not both"),
    (["-p", "person:=anna"], "give the gallery too"),
])
def test_bad_parameters_are_refused_at_start(rclpy_context, args, match):
    """A misspelt config.* parameter (rclpy would ignore it silently), malformed boxes and mounts, an unknown QoS,
    two pose sources, a person without a gallery: each refused with the reason."""
    import rclpy

    from pomona.ros.follow_rgbd import RgbdFollowNode

    rclpy.shutdown()
    rclpy.init(args=["x", "--ros-args", *args])
    with pytest.raises(ValueError, match=match):
        RgbdFollowNode()


def test_the_packaged_fastdds_profile_is_valid_xml_naming_a_large_shared_memory_segment():
    import xml.etree.ElementTree as ET

    from pomona.ros.runtime import fastdds_profile

    root = ET.parse(fastdds_profile()).getroot()
    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    seg = root.find(".//f:transport_descriptor[f:type='SHM']/f:segment_size", ns)
    assert seg is not None and int(seg.text) >= 8 * 2**20  # several 2.1 MB frames
    res = CliRunner().invoke(app, ["ros", "fastdds-profile"])
    assert res.exit_code == 0 and res.output.strip() == str(fastdds_profile())


@pytest.mark.tf2
def test_odometry_of_another_child_frame_gets_the_offline_mount(rclpy_context):
    """Odometry of `base_footprint` while the follower works in `base_link`: the live pose gate composes the
    `base_footprint → base_link` transform from /tf_static, as `odometry_poses` does offline."""
    import rclpy

    from pomona.geometry import quat_from_euler
    from pomona.io import to_ros
    from pomona.ros.follow_rgbd import RgbdFollowNode
    from pomona.ros.wire import encode
    from pomona.types import Odometry, Pose3D, Transform

    rclpy.shutdown()
    rclpy.init(args=["x", "--ros-args", "-p", "odom_topic:=odom", "-p", "camera_mount:=[0.6, 0.0, 1.0, 0.0, 3.0, 0.0]",
                     *RELIABLE])
    peer = Peer()
    node = RgbdFollowNode()
    peer.executor.add_node(node.ros.node)
    peer.publisher("odom", "nav_msgs/msg/Odometry", "reliable")
    peer.publisher("/tf_static", "tf2_msgs/msg/TFMessage", "latched")
    assert peer.wait_matched("odom") and peer.wait_matched("/tf_static")
    tf = Transform(0, "base_footprint", "base_link", Pose3D([0.2, -0.1, 0.3], quat_from_euler(0.0, 0.0, 0.25)),
                   static=True)
    peer.pubs["/tf_static"].publish(encode(to_ros.tf_message([tf]), "tf2_msgs/msg/TFMessage"))
    assert peer.spin_until(lambda: node.input.tf is not None and node.input.tf.version > 0, 5.0)
    od = Odometry(10**9, "odom", "base_footprint", Pose3D([1.0, 2.0, 0.0], quat_from_euler(0.0, 0.0, 0.5)),
                  [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    peer.pubs["odom"].publish(encode(to_ros.odometry_msg(od), "nav_msgs/msg/Odometry"))
    assert peer.spin_until(lambda: node.input.poses.newest_ns == 10**9, 5.0)
    np.testing.assert_allclose(node.input.poses.mount, [0.2, -0.1, 0.25], atol=1e-12)
    node.ros.destroy()
    peer.destroy()
