"""`pomona ros navline` against real ROS 2 (seed 004): the offline pipeline's lines, QoS, frames, bad messages, a stop."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from tests.ros.harness import Peer, no_gc_pauses, start_node, stop_node

pytestmark = pytest.mark.ros
INPUTS = ("/scan", "/servo", "/wheels", "/imu")
# φ = 30° at 10°/s: 3 s sweeps (0–3, 3–6 s, and 6–8.8 s closed at the stream's end: 28° ≥ min_sweep_deg 25°).
# The turn is confirmed 2°/ω = 0.2 s after it, when the IMU already covers the smoothing window past the sweep's end.
SIM = ["rolling.phi_deg=30", "rolling.omega_deg_s=10", "duration=8.8"]


def overrides() -> list[str]:
    """RowsConfig overrides: the simulator's true extrinsics and the sweep span (the same offline and live)."""
    from tests.rows.conftest import true_extrinsics_overrides

    return true_extrinsics_overrides() + ["assembly.min_sweep_deg=25"]


@pytest.fixture(scope="module")
def rolling_bag(tmp_path_factory):
    """`rows-centre` with a fast servo (3 sweeps in 8.8 s, 264 scans, ~4 s to simulate), its messages and offline lines."""
    from pomona.config import load_config
    from pomona.io.reader import open_recording
    from pomona.ros.wire import encode
    from pomona.rows.config import RowsConfig
    from pomona.rows.pipeline import run_recording
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    path = tmp_path_factory.mktemp("navline") / "rolling.mcap"
    simulate(load_scenario("rows-centre", SIM), 3, path, threads=1)
    run = run_recording(path, load_config(RowsConfig, None, overrides()))
    with open_recording(path) as rec:
        lever = rec.tf_buffer().lookup_matrix("base_link", "laser_mount")[:3, 3]
        msgs = [(m.topic, rec.msgtype(m.topic), encode(m.msg, rec.msgtype(m.topic)), m.msg, m.log_time_ns)
                for m in rec.messages(list(INPUTS))]
    return path, run, lever, msgs


def offline_kb(run) -> tuple[list[int], np.ndarray]:
    """Stamps (ns) and (k, b) of the offline frames with a line."""
    res = [r for r in run.results if r.line is not None]
    return [int(r.stamp_ns) for r in res], np.array([(r.line.k, r.line.b) for r in res]).reshape(-1, 2)


def node_kb(peer: Peer) -> tuple[list[int], np.ndarray]:
    """Stamps (ns) and (k, b) from the node's `rows/navline_kb` strings (frames with a line)."""
    rows = [m.data.split(",") for _, m in peer.got["rows/navline_kb"]]
    rows = [r for r in rows if r[3] not in ("predicted", "turning")]
    return [int(r[0]) for r in rows], np.array([(float(r[1]), float(r[2])) for r in rows]).reshape(-1, 2)


def ros_args(lever, **params) -> list[str]:
    """``--ros-args -p …`` for the lever arm (from the recording's /tf_static: no tf2_msgs wheel) and ``params``."""
    args = ["--ros-args", "-p", f"lever_arm:=[{','.join(repr(float(v)) for v in lever)}]"]
    for k, v in params.items():
        args += ["-p", f"{k}:={v}"]
    return args


def collect_outputs(peer: Peer) -> None:
    """Collect the node's results."""
    peer.collect("rows/navline_kb", "std_msgs/msg/String")
    peer.collect("rows/navline", "nav_msgs/msg/Path")
    peer.collect("rows/lines", "visualization_msgs/msg/MarkerArray")


def bad_messages(msgs) -> dict[str, list[bytes]]:
    """Malformed inputs: a servo JointState without a position, a scan whose ranges do not fit its angles, bad CDR."""
    from pomona.ros.wire import encode

    servo = next(m for t, _, _, m, _ in msgs if t == "/servo")
    scan = next(m for t, _, _, m, _ in msgs if t == "/scan")
    no_pos = dataclasses.replace(servo, position=np.zeros(0))
    short = dataclasses.replace(scan, ranges=scan.ranges[:100], intensities=scan.intensities[:100])
    raw_scan = encode(scan, "sensor_msgs/msg/LaserScan")
    return {"/servo": [encode(no_pos, "sensor_msgs/msg/JointState")],
            "/scan": [encode(short, "sensor_msgs/msg/LaserScan"), raw_scan[:40]]}


def test_node_lines_equal_the_offline_pipeline_and_bad_messages_are_dropped(rolling_bag, rclpy_context):
    """Every input of the recording in log-time order through DDS, lock-step, with malformed messages mixed in:
    the node's lines (k, b, stamps) equal `run_recording`'s exactly, the bad ones are dropped with their reason,
    the scan subscription is best effort, the outputs reliable and in `laser_mount`."""
    import rclpy
    from rclpy.qos import ReliabilityPolicy

    from pomona.ros.navline import NavLineNode

    path, run, lever, msgs = rolling_bag
    want_t, want = offline_kb(run)
    assert len(want) == 3 and len(run.results) == 3  # the third frame comes from the stream's end (finish)
    rclpy.shutdown()
    rclpy.init(args=["x", *ros_args(lever, idle_s=0.5)])
    peer = Peer()
    node = NavLineNode(overrides=overrides())
    peer.executor.add_node(node.ros.node)
    try:
        for topic, msgtype in zip(INPUTS, ("sensor_msgs/msg/LaserScan", "sensor_msgs/msg/JointState",
                                           "sensor_msgs/msg/JointState", "sensor_msgs/msg/Imu")):
            peer.publisher(topic, msgtype)
        collect_outputs(peer)
        for topic in INPUTS:
            assert peer.wait_matched(topic, 1, 10.0)
        assert peer.spin_until(lambda: peer.node.count_subscribers("/rows/navline_kb") >= 1
                               and node.ros.node.count_subscribers("/rows/navline_kb") >= 1, 10.0)
        bad = bad_messages(msgs)
        seen = {t: 0 for t in INPUTS}
        t0 = time.perf_counter()
        for i, (topic, _, raw, _, _) in enumerate(msgs):
            batch = [raw] + (bad.pop(topic, []) if i > len(msgs) // 3 else [])
            for data in batch:
                n = node.ros.received[topic[1:]]
                peer.pubs[topic].publish(data)
                assert peer.spin_until(lambda: node.ros.received[topic[1:]] > n, 5.0), f"message {i} on {topic} lost"
            seen[topic] += 1
        replay_s = time.perf_counter() - t0
        assert not bad  # every malformed message went out
        assert peer.spin_until(lambda: node.wait_idle(0.0) and len(peer.got["rows/navline_kb"]) >= len(run.results),
                               10.0)
        peer.spin_until(lambda: False, 0.3)  # nothing more comes
        got_t, got = node_kb(peer)
        assert got_t == want_t, (got_t, want_t)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
        # the Path carries the same line, in O3d at the frame's stamp
        paths = [m for _, m in peer.got["rows/navline"]]
        assert len(paths) == len(want) and {p.header.frame_id for p in paths} == {"laser_mount"}
        for p, st, (k, b) in zip(paths, want_t, want):
            assert p.header.stamp.sec * 10**9 + p.header.stamp.nanosec == int(st)
            assert [q.pose.position.x for q in p.poses] == [0.0, 10.0]
            np.testing.assert_allclose([q.pose.position.y for q in p.poses], [b, 10 * k + b], atol=1e-12)
        lines = [m for _, m in peer.got["rows/lines"]]
        assert len(lines) == len(run.results)
        assert all(mk.header.frame_id == "laser_mount" for ma in lines for mk in ma.markers)
        assert [[mk.ns for mk in ma.markers] for ma in lines] == [
            [n for n, ln in (("left", r.left), ("right", r.right), ("navline", r.line)) if ln is not None]
            for r in run.results]
        # bad messages: logged and dropped, counted by reason
        reasons = dict(node.ros.dropped)
        assert sum(reasons.values()) == 3, reasons
        assert any("no finite position for joint 'lidar_roll'" in r for r in reasons), reasons
        assert any("# ranges but its angles" in r for r in reasons), reasons  # counted by kind (numbers out)
        assert any("cannot decode" in r for r in reasons), reasons
        # QoS: the scan (and every input) best effort, as drivers publish; results reliable
        for topic in INPUTS:
            info = [i for i in peer.node.get_subscriptions_info_by_topic(topic) if i.node_name == "pomona_navline"]
            assert len(info) == 1 and info[0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT, topic
        pub = [i for i in peer.node.get_publishers_info_by_topic("/rows/navline") if i.node_name == "pomona_navline"]
        assert pub and pub[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
        stages = ("filter", "ground", "split", "vertical", "ransac")  # the estimator's, without the assembly
        live = 1e3 * np.median([sum(r.timings[k] for k in stages) for r in node.results])
        off = 1e3 * np.median([sum(r.timings[k] for k in stages) for r in run.results])
        print(f"\nnavline: {len(msgs)} messages replayed lock-step in {replay_s:.2f} s; estimator per frame: node "
              f"{live:.1f} ms, offline {off:.1f} ms; node estimator + publishing {1e3 * np.median(node.frame_times):.1f} ms")
    finally:
        node.close()
        node.ros.destroy()
        peer.destroy()


@pytest.mark.slow
def test_child_process_node_on_a_stream_that_stops_mid_sweep(rolling_bag, node_log_dir, rclpy_context):
    """`pomona ros navline` in its own process, fed the first 3.4 s of the recording (one sweep and a bit) at its
    pace, best effort, then nothing: the node keeps up (no message lost), the first line equals the offline one, the
    stopped stream closes no short stretch as a frame, the node stays up, its parameters are the config's, and it
    exits cleanly on SIGINT."""
    from rclpy.parameter_client import AsyncParameterClient

    path, run, lever, msgs = rolling_bag
    sets = [a for o in overrides() for a in ("--set", o)]
    proc = start_node(["navline", *sets, *ros_args(lever, idle_s=0.5)], node_log_dir)
    try:
        peer = Peer()
        for topic, msgtype in zip(INPUTS, ("sensor_msgs/msg/LaserScan", "sensor_msgs/msg/JointState",
                                           "sensor_msgs/msg/JointState", "sensor_msgs/msg/Imu")):
            peer.publisher(topic, msgtype)
        collect_outputs(peer)
        assert peer.wait_publishers("rows/navline_kb", 1, 30.0), (node_log_dir / "node.log").read_text()
        for topic in INPUTS:
            assert peer.wait_matched(topic, 1, 10.0)
        assert peer.spin_until(lambda: peer.pubs["/scan"].get_subscription_count() >= 1
                               and peer.node.count_publishers("rows/navline_kb") >= 1, 10.0)
        client = AsyncParameterClient(peer.node, "pomona_navline")
        assert client.wait_for_services(10.0)
        fut = client.get_parameters(["config.assembly.min_sweep_deg", "config.servo_topic", "idle_s"])
        peer.executor.spin_until_future_complete(fut, 10.0)
        vals = fut.result().values
        assert (vals[0].double_value, vals[1].string_value, vals[2].double_value) == (25.0, "/servo", 0.5)
        start = msgs[0][4]
        head = [m for m in msgs if m[4] - start < 3.4e9]  # the first sweep ends at 3 s, its turn is seen at 3.2 s
        with no_gc_pauses():
            t0 = time.perf_counter()
            for topic, _, raw, _, stamp in head:  # at the recording's pace, as a robot's drivers publish
                ahead = (stamp - start) * 1e-9 - (time.perf_counter() - t0)
                if ahead > 0:
                    time.sleep(ahead)
                peer.pubs[topic].publish(raw)
        assert peer.spin_until(lambda: len(peer.got["rows/navline_kb"]) >= 1, 10.0), \
            (node_log_dir / "node.log").read_text()
        peer.spin_until(lambda: False, 1.5)  # idle (0.5 s): the last 1 s stretch (10°) is no frame
        assert proc.poll() is None
        got_t, got = node_kb(peer)
        want_t, want = offline_kb(run)
        assert got_t == want_t[:1], (got_t, want_t)
        np.testing.assert_allclose(got, want[:1], rtol=0, atol=1e-9)
    finally:
        code = stop_node(proc)
    log = (node_log_dir / "node.log").read_text()
    assert code == 0, log
    assert "stream ended, 0 last frame(s)" in log and "messages received" in log, log
    counts = {t: sum(1 for m in head if m[0] == t) for t in INPUTS}
    want_counts = ", ".join(f"{t[1:]} {counts[t]}" for t in sorted(INPUTS, key=lambda t: t[1:]))
    assert f"messages received per topic: {want_counts}" in log, (want_counts, log)


def test_stream_intake_applies_the_offline_rules_per_message():
    """The small streams one message at a time (no ROS needed): what the offline reader refuses for a file, the
    node refuses for that message, with the reason; an encoder stamp that does not advance is dropped."""
    from pomona.io.typestore import get_typestore
    from pomona.io import to_ros
    from pomona.ros.navline_inputs import StreamIntake
    from pomona.rows.odometry import WHEEL_ORDER

    T = get_typestore().types

    def js(stamp, names, position=(), velocity=()):
        return T["sensor_msgs/msg/JointState"](header=to_ros.header_msg(stamp, ""), name=list(names),
                                               position=np.asarray(position, float), velocity=np.asarray(velocity, float),
                                               effort=np.zeros(0))

    intake = StreamIntake("lidar_roll")
    assert intake.encoder(js(10, ["lidar_roll"], [0.25])) == (10, 0.25)
    with pytest.raises(ValueError, match="does not follow"):
        intake.encoder(js(10, ["lidar_roll"], [0.3]))
    with pytest.raises(ValueError, match="no joint 'lidar_roll'"):
        intake.encoder(js(20, ["other"], [0.3]))
    with pytest.raises(ValueError, match="no finite position"):
        intake.encoder(js(20, ["lidar_roll"]))
    assert intake.encoder(js(20, ["lidar_roll"], [0.3])) == (20, 0.3)  # the stream goes on
    names = list(reversed(WHEEL_ORDER))
    t, v = intake.wheels(js(5, names, velocity=[4.0, 3.0, 2.0, 1.0]))
    assert t == 5 and v.tolist() == [[1.0, 2.0, 3.0, 4.0]]  # reordered to front_left, rear_left, front_right, rear_right
    with pytest.raises(ValueError, match="lacks joint"):
        intake.wheels(js(6, names[:3], velocity=[1.0, 2.0, 3.0]))
    with pytest.raises(ValueError, match="non-finite"):
        intake.wheels(js(6, names, velocity=[1.0, np.nan, 3.0, 4.0]))
    from pomona.types import Imu

    imu = to_ros.imu_msg(Imu(7, "imu", np.array([0.0, 0.0, 0.0, 2.0]), np.zeros(3), np.zeros(3)))
    assert intake.imu(imu)[1].tolist() == [[0.0, 0.0, 0.0, 1.0]]  # normalised, as offline
    imu.orientation.w = 0.0
    with pytest.raises(ValueError, match="not a unit quaternion"):
        intake.imu(imu)


@pytest.mark.tf2
def test_node_takes_the_lever_arm_from_tf_static(rolling_bag, rclpy_context):
    """`lever_arm` left at zero: the latched /tf_static of the recording (base_link → laser_mount) sets it."""
    from pomona.io import to_ros
    from pomona.io.reader import open_recording
    from pomona.ros.navline import NavLineNode
    from pomona.ros.wire import encode

    path, _, lever, _ = rolling_bag
    assert np.abs(lever).sum() > 0.1  # a real offset, so the test can fail
    with open_recording(path) as rec:
        static = list(rec.transforms("/tf_static"))
    peer = Peer()
    node = NavLineNode(overrides=overrides())
    peer.executor.add_node(node.ros.node)
    try:
        assert not node.asm.lever_arm.any()
        peer.publisher("/tf_static", "tf2_msgs/msg/TFMessage", "latched")
        assert peer.wait_matched("/tf_static", 1, 10.0)
        peer.pubs["/tf_static"].publish(encode(to_ros.tf_message(static), "tf2_msgs/msg/TFMessage"))
        assert peer.spin_until(lambda: node.asm.lever_arm.any(), 5.0)
        np.testing.assert_allclose(node.asm.lever_arm, lever, atol=1e-12)
    finally:
        node.ros.destroy()
        peer.destroy()
