"""`pomona ros trunks` against real ROS 2 (seed 003): the offline detection's trunks, latched QoS, frames, bad
messages, a publisher that stops mid-stream, on-demand detection."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from tests.ros.harness import Peer, no_gc_pauses, start_node, stop_node

pytestmark = pytest.mark.ros
TYPES = {"/scan": "sensor_msgs/msg/LaserScan", "/ins": "nav_msgs/msg/Odometry"}


@pytest.fixture(scope="module")
def trellis_bag(tmp_path_factory):
    """`apple-i-trellis` for 10 s without the camera (5 m of row, 750 scans, ~3 s to simulate), its messages and
    the offline `detect_recording` result (poses: the GPS/INS on /ins, in map)."""
    from pomona.io.reader import open_recording
    from pomona.ros.wire import encode
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario
    from pomona.trunks.pipeline import TrunkPipelineConfig, detect_recording

    path = tmp_path_factory.mktemp("trunks") / "i.mcap"
    simulate(load_scenario("apple-i-trellis", ["duration=10", "cameras=[]"]), 7, path, threads=1)
    result, rows = detect_recording(path, TrunkPipelineConfig(trellis="I"))
    with open_recording(path) as rec:
        msgs = [(m.topic, encode(m.msg, TYPES[m.topic]), m.msg, m.log_time_ns) for m in rec.messages(list(TYPES))]
    return path, result, rows, msgs


def offline_prefix(path, cut_ns: int):
    """The offline functions on the messages logged before ``cut_ns`` (what a stopped stream delivered)."""
    from pomona.io.convert import laserscan_from_msg
    from pomona.io.reader import open_recording
    from pomona.trunks.pipeline import TrunkPipelineConfig, detect_trunks
    from pomona.trunks.recording import assemble_scans, read_mount

    cfg = TrunkPipelineConfig(trellis="I")
    with open_recording(path) as rec:
        odo = [(m.msg, m.log_time_ns) for m in rec.messages(["/ins"]) if m.log_time_ns < cut_ns]
        scans = [laserscan_from_msg(m.msg) for m in rec.messages(["/scan"]) if m.log_time_ns < cut_ns]
        mount = read_mount(rec, "base_link", scans[0].frame_id)
    from pomona.ros.trunks_buffer import pose_from_message, scans_in_span

    poses = [pose_from_message(m, "odometry", 0) for m, _ in odo]
    t = np.array([p[0] for p in poses], np.int64)
    xyyaw = np.array([p[1] for p in poses])
    cloud, _, rows = assemble_scans(scans_in_span(scans, t), t, xyyaw, mount, "map", cfg.assemble)
    return detect_trunks(rows, cfg, frame=cloud.frame)


def poses_xy(msg) -> np.ndarray:
    """(N, 2) positions of a PoseArray."""
    return np.array([(p.position.x, p.position.y) for p in msg.poses]).reshape(-1, 2)


def test_node_trunks_equal_the_offline_detection_latched_with_bad_messages_dropped(trellis_bag, rclpy_context):
    """Every scan and GPS/INS pose in log-time order through DDS, lock-step, with malformed ones mixed in; the node
    goes idle and detects: its trunks equal `detect_recording`'s; a subscriber that comes late gets them (latched);
    frames map; the bad messages are dropped with their reasons; the mount parameters are the recording's TF."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from pomona.io.reader import open_recording
    from pomona.ros.trunks import TrunksNode
    from pomona.ros.trunks_buffer import mount_matrix
    from pomona.ros.wire import encode
    from pomona.trunks.recording import read_mount

    path, result, rows, msgs = trellis_bag
    assert len(result.trunks) >= 4 and not result.skipped
    with open_recording(path) as rec:
        np.testing.assert_allclose(mount_matrix([0, -0.5, 1.0], [90, 0, -90]), read_mount(rec, "base_link", "laser"),
                                   atol=1e-12)  # the parameters' defaults are the simulated vehicle's mount
    rclpy.shutdown()
    rclpy.init(args=["x", "--ros-args", "-p", "idle_s:=3.0"])  # long: a stall of the loaded machine is no pause
    peer = Peer()
    node = TrunksNode(overrides=["trellis=I"])
    peer.executor.add_node(node.ros.node)
    try:
        for topic, msgtype in TYPES.items():
            peer.publisher(topic, msgtype)
            assert peer.wait_matched(topic, 1, 10.0)
        odo = next(m for t, _, m, _ in msgs if t == "/ins")
        scan = next(m for t, _, m, _ in msgs if t == "/scan")
        nan_pose = dataclasses.replace(odo, pose=dataclasses.replace(odo.pose, pose=dataclasses.replace(
            odo.pose.pose, position=dataclasses.replace(odo.pose.pose.position, x=float("nan")))))
        elsewhere = dataclasses.replace(scan, header=dataclasses.replace(scan.header, frame_id="elsewhere"))
        bad = {"/ins": [encode(nan_pose, TYPES["/ins"])],
               "/scan": [encode(elsewhere, TYPES["/scan"]), encode(scan, TYPES["/scan"])[:30]]}
        t0 = time.perf_counter()
        for i, (topic, raw, _, _) in enumerate(msgs):
            for data in [raw] + (bad.pop(topic, []) if i > len(msgs) // 2 else []):
                n = node.ros.received[topic[1:]]
                peer.pubs[topic].publish(data)
                assert peer.spin_until(lambda: node.ros.received[topic[1:]] > n, 5.0), f"message {i} on {topic} lost"
        replay_s = time.perf_counter() - t0
        assert not bad
        assert node.detections == 0  # nothing yet: the stream has not gone idle
        t_idle = time.perf_counter()
        assert peer.spin_until(lambda: node.detections == 1, 15.0)
        detect_s = time.perf_counter() - t_idle
        # a late subscriber gets the last result: transient local
        peer.collect("trunks/poses", "geometry_msgs/msg/PoseArray", kind="latched")
        peer.collect("trunks/markers", "visualization_msgs/msg/MarkerArray", kind="latched")
        peer.collect("trunks/summary", "std_msgs/msg/String", kind="latched")
        assert peer.spin_until(lambda: all(peer.got[t] for t in ("trunks/poses", "trunks/markers", "trunks/summary")),
                               10.0)
        pa = peer.got["trunks/poses"][-1][1]
        np.testing.assert_allclose(poses_xy(pa), result.trunks[:, 1:], rtol=0, atol=1e-9)
        assert pa.header.frame_id == "map" == result.frame
        ma = peer.got["trunks/markers"][-1][1]
        assert ma.markers[0].action == 3 and len(ma.markers) == len(result.trunks) + 1  # DELETEALL, then cylinders
        assert {m.header.frame_id for m in ma.markers} == {"map"}
        assert peer.got["trunks/summary"][-1][1].data.startswith(f"rows 1 trunks {len(result.trunks)} skipped 0")
        reasons = dict(node.ros.dropped)
        assert sum(reasons.values()) == 3, reasons
        assert any("is not finite" in r for r in reasons) and any("'elsewhere'" in r for r in reasons), reasons
        assert any("cannot decode" in r for r in reasons), reasons
        for topic, want in (("/trunks/poses", DurabilityPolicy.TRANSIENT_LOCAL),):
            info = [i for i in peer.node.get_publishers_info_by_topic(topic) if i.node_name == "pomona_trunks"]
            assert info and info[0].qos_profile.durability == want
        for topic in TYPES:
            info = [i for i in peer.node.get_subscriptions_info_by_topic(topic) if i.node_name == "pomona_trunks"]
            assert len(info) == 1 and info[0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        off = sum(result.timings.values())
        print(f"\ntrunks: {len(msgs)} messages replayed lock-step in {replay_s:.2f} s; detection {detect_s - 3.0:.2f} s "
              f"after the 3 s idle (offline detect_recording: {off:.2f} s incl. reading the file)")
    finally:
        node.close()
        node.ros.destroy()
        peer.destroy()


@pytest.mark.tf2
def test_the_lidar_mount_from_tf_static_overrides_wrong_parameters(trellis_bag, rclpy_context):
    """`/tf_static` (the recording's base_link → laser) is published and the mount parameters are wrong by 0.2 m
    and 5°: the node takes the mount from TF, and its trunks equal `detect_recording`'s; with mount_from_tf off
    the wrong parameters are used and the trunks move."""
    import rclpy

    from pomona.io import to_ros
    from pomona.io.reader import open_recording
    from pomona.ros.trunks import TrunksNode
    from pomona.ros.wire import encode

    path, result, _, msgs = trellis_bag
    with open_recording(path) as rec:
        static = encode(to_ros.tf_message(list(rec.transforms("/tf_static"))), "tf2_msgs/msg/TFMessage")
    got = {}
    for from_tf in (True, False):
        rclpy.shutdown()
        rclpy.init(args=["x", "--ros-args", "-p", "idle_s:=0.0", "-p", "mount_xyz:=[0.0, -0.7, 1.0]",
                         "-p", "mount_rpy_deg:=[90.0, 0.0, -85.0]", "-p", f"mount_from_tf:={str(from_tf).lower()}"])
        peer = Peer()
        node = TrunksNode(overrides=["trellis=I"])
        peer.executor.add_node(node.ros.node)
        try:
            peer.publisher("/tf_static", "tf2_msgs/msg/TFMessage", "latched").publish(static)
            for topic, msgtype in TYPES.items():
                peer.publisher(topic, msgtype)
                assert peer.wait_matched(topic, 1, 10.0)
            for i, (topic, raw, _, _) in enumerate(msgs):
                n = node.ros.received[topic[1:]]
                peer.pubs[topic].publish(raw)
                assert peer.spin_until(lambda: node.ros.received[topic[1:]] > n, 5.0), f"message {i} on {topic} lost"
            if from_tf:
                assert peer.spin_until(lambda: node.current_mount("laser")[1] == "/tf_static", 5.0)
            fut = node.detect("test")
            assert fut is not None and fut.result(timeout=30) is not None
            got[from_tf] = node.result.trunks
        finally:
            node.close()
            node.ros.destroy()
            peer.destroy()
    np.testing.assert_allclose(got[True][:, 1:], result.trunks[:, 1:], rtol=0, atol=1e-9)
    assert got[False].shape != result.trunks.shape or np.abs(got[False][:, 1:] - result.trunks[:, 1:]).max() > 0.05


@pytest.mark.slow
def test_child_process_node_on_a_stream_that_stops_mid_row(trellis_bag, node_log_dir, tmp_path, rclpy_context):
    """`pomona ros trunks` in its own process, fed the first 6 s (of 10) at the recording's pace, then nothing: it keeps
    up (no message lost), detects on what it has once idle (equal to the offline functions on that prefix), stays
    up, answers `trunks/detect` and `reset`, writes the CSV; fed the rest, it detects on that at SIGINT and exits
    cleanly."""
    import csv

    path, _, _, msgs = trellis_bag
    out = tmp_path / "trunks.csv"
    proc = start_node(["trunks", "--ros-args", "-p", "idle_s:=2.0", "-p", f"out:={out}", "-p", "config.trellis:=I"],
                      node_log_dir)
    try:
        peer = Peer()
        for topic, msgtype in TYPES.items():
            peer.publisher(topic, msgtype)
        peer.publisher("trunks/detect", "std_msgs/msg/String", kind="reliable")
        peer.collect("trunks/poses", "geometry_msgs/msg/PoseArray", kind="latched")
        assert peer.wait_publishers("trunks/poses", 1, 30.0), (node_log_dir / "node.log").read_text()
        for topic in (*TYPES, "trunks/detect"):
            assert peer.wait_matched(topic, 1, 10.0)
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(peer.node, "pomona_trunks")  # answered: the node is spinning
        assert client.wait_for_services(10.0)
        fut = client.get_parameters(["config.trellis", "idle_s", "mount_rpy_deg", "config.hsmm.mean_spacing_m"])
        peer.executor.spin_until_future_complete(fut, 10.0)
        vals = fut.result().values
        assert (vals[0].string_value, vals[1].double_value, list(vals[2].double_array_value)) == ("I", 2.0, [90, 0, -90])
        assert vals[3].double_value == 0.75  # derived from trellis I (seed 003 §4), as `--set trellis=I` does
        start = msgs[0][3]
        cut = start + int(6e9)
        head = [m for m in msgs if m[3] < cut]
        with no_gc_pauses():
            t0 = time.perf_counter()
            for topic, raw, _, stamp in head:
                ahead = (stamp - start) * 1e-9 - (time.perf_counter() - t0)  # at the recording's pace
                if ahead > 0:
                    time.sleep(ahead)
                peer.pubs[topic].publish(raw)
        assert peer.spin_until(lambda: len(peer.got["trunks/poses"]) >= 1, 20.0), (node_log_dir / "node.log").read_text()
        assert proc.poll() is None
        n_scan, n_ins = sum(m[0] == "/scan" for m in head), sum(m[0] == "/ins" for m in head)
        assert f"scans {n_scan} poses {n_ins} in frame map" in (node_log_dir / "node.log").read_text()  # none lost
        want = offline_prefix(path, cut)
        np.testing.assert_allclose(poses_xy(peer.got["trunks/poses"][-1][1]), want.trunks[:, 1:], rtol=0, atol=1e-9)
        rows = list(csv.reader(open(out)))
        assert rows[0] == ["row", "x", "y"] and len(rows) == len(want.trunks) + 1
        from pomona.io.typestore import get_typestore

        String = get_typestore().types["std_msgs/msg/String"]
        from pomona.ros.wire import encode

        peer.pubs["trunks/detect"].publish(encode(String(data="detect"), "std_msgs/msg/String"))
        assert peer.spin_until(lambda: len(peer.got["trunks/poses"]) >= 2, 20.0)  # on demand: the same again
        np.testing.assert_allclose(poses_xy(peer.got["trunks/poses"][-1][1]), want.trunks[:, 1:], atol=1e-9)
        peer.pubs["trunks/detect"].publish(encode(String(data="reset"), "std_msgs/msg/String"))
        peer.spin_until(lambda: False, 0.5)
        tail = [m for m in msgs if m[3] >= cut]
        for topic, raw, _, _ in tail:  # the rest of the row, then SIGINT at once (well within idle_s)
            peer.pubs[topic].publish(raw)
            time.sleep(0.002)
    finally:
        code = stop_node(proc)
    log = (node_log_dir / "node.log").read_text()
    assert code == 0, log
    assert f"no scan for 2 s: rows 1 trunks {len(want.trunks)} skipped 0" in log, log
    assert "reset, buffers cleared" in log and "3 detection(s)" in log, log
    rows = list(csv.reader(open(out)))  # the shutdown detection, on the scans after the reset
    assert f"shutting down: rows 1 trunks {len(rows) - 1} skipped 0 scans {sum(m[0] == '/scan' for m in tail)}" in log


def test_buffer_is_bounded_sorted_and_reads_poses_as_offline():
    """The node's buffers (no ROS needed): the oldest scans go beyond max_scans (and say so), a snapshot is in
    stamp order, and PoseStamped / Odometry poses are read by `read_poses`' rules (zero stamp → receive time)."""
    from pomona.io import to_ros
    from pomona.io.typestore import get_typestore
    from pomona.ros.trunks_buffer import StreamBuffer, pose_from_message
    from pomona.types import LaserScan, Odometry, Pose3D

    buf = StreamBuffer(max_scans=3, max_poses=2)
    for st in (5, 1, 4, 2):
        buf.add_scan(LaserScan(np.ones(4), -1.0, 0.5, 0.1, 10.0, stamp_ns=st, frame_id="laser"))
    assert buf.take_overflow() == ["scans"] and buf.take_overflow() == []
    for st in (3, 1, 2):
        buf.add_pose(st, (float(st), 0.0, 0.0), "map")
    snap = buf.snapshot()
    assert [s.stamp_ns for s in snap.scans] == [1, 2, 4] and snap.t.tolist() == [1, 2] and buf.new_scans == 0
    assert snap.xyyaw[:, 0].tolist() == [1.0, 2.0] and snap.frame == "map" and snap.stamp_ns == 4
    q = np.array([0.0, 0.0, np.sin(0.25), np.cos(0.25)])  # yaw 0.5
    ps = to_ros.pose_stamped_msg(0, "/map", Pose3D(np.array([1.0, 2.0, 3.0]), q))
    assert pose_from_message(ps, "pose_stamped", 77) == (77, (1.0, 2.0, pytest.approx(0.5)), "map")
    od = to_ros.odometry_msg(Odometry(9, "", "base_link", Pose3D(np.array([1.0, 2.0, 0.0]), q), np.zeros(3), np.zeros(3)))
    assert pose_from_message(od, "odometry", 77) == (9, (1.0, 2.0, pytest.approx(0.5)), "odom")
    bad = get_typestore().types["geometry_msgs/msg/PoseStamped"](header=ps.header, pose=to_ros.pose_msg(Pose3D()))
    bad.pose.orientation.w = 0.0
    with pytest.raises(ValueError, match="not a unit quaternion"):
        pose_from_message(bad, "pose_stamped", 0)
