"""`pomona ros people` against real ROS 2: the offline CLI's tracks, QoS, frames, parameters, bad messages."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from typer.testing import CliRunner

from pomona.cli.main import app
from tests.conftest import REAL_DATA
from tests.ros.harness import Peer, connected_peer, recorded_odometry, recorded_scans, start_node, stop_node

pytestmark = pytest.mark.ros
LEG_BAG = REAL_DATA / "leg_tracker" / "positive_1_extracted.bag"


def offline_rows(path, *args) -> list[tuple]:
    """`pomona people track` rows (stamp_ns, track_id, x, y) as strings."""
    import tempfile
    from pathlib import Path

    out = Path(tempfile.mkdtemp()) / "tracks.csv"
    res = CliRunner().invoke(app, ["people", "track", str(path), "--out", str(out), *args])
    assert res.exit_code == 0, res.output
    return [tuple(r) for r in list(csv.reader(open(out)))[1:]]


def node_rows(peer: Peer) -> list[tuple]:
    """The node's tracks as CSV rows: PoseArray positions, ids from the markers (same order), 4 decimals."""
    rows = []
    tracks, markers = peer.got["people/tracks"], peer.got["people/markers"]
    assert len(tracks) == len(markers)
    for (_, pa), (_, ma) in zip(tracks, markers):
        ids = [m.id for m in ma.markers if m.ns == "tracks"]
        stamp = pa.header.stamp.sec * 10**9 + pa.header.stamp.nanosec
        assert len(ids) == len(pa.poses)
        rows += [(str(stamp), str(i), f"{p.position.x:.4f}", f"{p.position.y:.4f}") for i, p in zip(ids, pa.poses)]
    return rows


def lockstep(peer: Peer, topic: str, scans, wait_topic: str, extra=None) -> None:
    """Publish each scan (after ``extra(i)``) and wait for the node's answer before the next one."""
    for i, (raw, _) in enumerate(scans):
        if extra is not None:
            extra(i)
        peer.pubs[topic].publish(raw)
        assert peer.spin_until(lambda: len(peer.got[wait_topic]) > i, 5.0), f"no answer to scan {i}"


def _odometry_feeder(peer: Peer, odom, scans):
    """``feed(i)``: every odometry message stamped up to just after scan i, as a robot would send them."""
    j = 0

    def feed(i):
        nonlocal j
        while j < len(odom) and odom[j][1].stamp_ns <= scans[i][1].stamp_ns + 30_000_000:
            peer.pubs["odom"].publish(odom[j][0])
            j += 1
        peer.spin_until(lambda: False, 0.01)

    return feed


@pytest.fixture
def people_node(rclpy_context):
    """An in-process people node factory (parameters as ``--ros-args -p``), spun by the test's peer."""
    made = []

    def make(peer: Peer, params: dict | None = None, **kw):
        import rclpy

        from pomona.ros.people import PeopleNode

        if params:  # node parameters the way a user gives them: a fresh context with --ros-args
            rclpy.shutdown()
            args = ["x", "--ros-args"] + [a for k, v in params.items() for a in ("-p", f"{k}:={v}")]
            rclpy.init(args=args)
            peer.__init__()
        node = PeopleNode(**kw)
        peer.executor.add_node(node.ros.node)
        made.append(node)
        return node

    yield make
    for n in made:
        n.ros.destroy()


@pytest.mark.real
def test_node_tracks_equal_the_offline_cli_on_a_real_bag(rclpy_context, people_node):
    """All 197 scans of a real leg_tracker bag through DDS: every track row equals `pomona people track`'s."""
    if not LEG_BAG.exists():
        pytest.skip("real data absent")
    peer = Peer()
    node = people_node(peer, model="legs")
    peer.publisher("scan", "sensor_msgs/msg/LaserScan")
    for t in ("people/tracks", "people/markers", "people/detections", "people/counts"):
        peer.collect(t, {"people/markers": "visualization_msgs/msg/MarkerArray", "people/counts": "std_msgs/msg/String"}
                     .get(t, "geometry_msgs/msg/PoseArray"))
    scans = recorded_scans(LEG_BAG, "/training_scan")
    lockstep(peer, "scan", scans, "people/markers")
    want = offline_rows(LEG_BAG, "--model", "legs", "--scan-topic", "/training_scan")
    assert len(want) > 100
    assert node_rows(peer) == want
    assert node.input.processed == len(scans) and not node.ros.dropped
    frames = {m.header.frame_id for _, m in peer.got["people/tracks"]}
    assert frames == {scans[0][1].frame_id}
    assert peer.got["people/counts"][-1][1].data.startswith("present ")


def test_node_tracks_in_odom_equal_the_offline_cli_on_a_moving_robot(rclpy_context, people_node, follow_bag):
    """A moving robot (simulated): with odometry, the node's scan-frame rows equal `--odom-topic /odom` offline,
    and its odom-frame tracks are published in `odom`."""
    from pomona.io.reader import open_recording

    with open_recording(follow_bag) as rec:
        m = rec.tf_buffer().lookup("base_link", "laser")
    yaw = float(2 * np.arctan2(m.quaternion[2], m.quaternion[3]))
    peer = Peer()
    people_node(peer, {"odom_topic": "odom", "mount": f"[{m.position[0]},{m.position[1]},{yaw}]"}, model="torso")
    peer.publisher("scan", "sensor_msgs/msg/LaserScan")
    peer.publisher("odom", "nav_msgs/msg/Odometry")
    for t in ("people/tracks", "people/tracks_odom"):
        peer.collect(t, "geometry_msgs/msg/PoseArray")
    peer.collect("people/markers", "visualization_msgs/msg/MarkerArray")
    scans, odom = recorded_scans(follow_bag, "/scan"), recorded_odometry(follow_bag, "/odom")
    assert peer.wait_matched("scan") and peer.wait_matched("odom")
    lockstep(peer, "scan", scans[:-1], "people/markers", extra=_odometry_feeder(peer, odom, scans))
    want = offline_rows(follow_bag, "--model", "torso", "--scan-topic", "/scan", "--odom-topic", "/odom")
    want = [r for r in want if int(r[0]) <= scans[-2][1].stamp_ns]
    got = node_rows(peer)
    assert len(want) > 20 and len(got) == len(want)
    for a, b in zip(got, want):  # the pose is interpolated over a window, not the whole run: equal to 1e-4 m
        assert a[:2] == b[:2] and abs(float(a[2]) - float(b[2])) < 2e-4 and abs(float(a[3]) - float(b[3])) < 2e-4
    assert {m.header.frame_id for _, m in peer.got["people/tracks_odom"]} == {"odom"}
    assert {m.header.frame_id for _, m in peer.got["people/tracks"]} == {"laser"}


def _tf_feeder(peer: Peer, bag, scans):
    """Publish the recording's /tf_static once (latched) and return ``feed(i)``: its /tf up to just after scan i."""
    from pomona.io import to_ros
    from pomona.io.reader import open_recording
    from pomona.ros.wire import encode

    with open_recording(bag) as rec:
        dynamic = list(rec.transforms("/tf"))
        static = list(rec.transforms("/tf_static"))
    peer.pubs["/tf_static"].publish(encode(to_ros.tf_message(static), "tf2_msgs/msg/TFMessage"))
    raw = [(tf.stamp_ns, encode(to_ros.tf_message([tf]), "tf2_msgs/msg/TFMessage")) for tf in dynamic]
    j = 0

    def feed(i):  # as a robot's TF broadcaster: every transform stamped up to just after this scan
        nonlocal j
        while j < len(raw) and raw[j][0] <= scans[i][1].stamp_ns + 30_000_000:
            peer.pubs["/tf"].publish(raw[j][1])
            j += 1
        peer.spin_until(lambda: False, 0.01)

    return feed


@pytest.mark.tf2
def test_node_tracks_from_tf_equal_the_offline_cli_fixed_frame(rclpy_context, people_node, follow_bag):
    """`fixed_frame:=odom`: the scan frame's pose from live /tf + /tf_static (latched); the node's rows equal
    `pomona people track --fixed-frame odom`'s, and its odom tracks are in `odom`."""
    peer = Peer()
    people_node(peer, {"fixed_frame": "odom"}, model="torso")
    peer.publisher("scan", "sensor_msgs/msg/LaserScan")
    peer.publisher("/tf", "tf2_msgs/msg/TFMessage", "tf")
    peer.publisher("/tf_static", "tf2_msgs/msg/TFMessage", "latched")
    for t in ("people/tracks", "people/tracks_odom"):
        peer.collect(t, "geometry_msgs/msg/PoseArray")
    peer.collect("people/markers", "visualization_msgs/msg/MarkerArray")
    scans = recorded_scans(follow_bag, "/scan")
    assert peer.wait_matched("scan") and peer.wait_matched("/tf") and peer.wait_matched("/tf_static")
    lockstep(peer, "scan", scans[:-1], "people/markers", extra=_tf_feeder(peer, follow_bag, scans))
    want = offline_rows(follow_bag, "--model", "torso", "--scan-topic", "/scan", "--fixed-frame", "odom")
    want = [r for r in want if int(r[0]) <= scans[-2][1].stamp_ns]
    got = node_rows(peer)
    assert len(want) > 20 and got == want  # the same lookups as offline: the same rows, to the last digit
    assert {m.header.frame_id for _, m in peer.got["people/tracks_odom"]} == {"odom"}
    assert len(peer.got["people/tracks_odom"]) == len(scans) - 1


@pytest.mark.tf2
def test_node_takes_the_laser_mount_from_tf_static_with_odometry(rclpy_context, people_node, follow_bag, monkeypatch):
    """Odometry without a `mount` parameter: the base → laser mount (here 0.3 m ahead, 0.05 m left, 0.1 rad) comes
    from the latched /tf_static; the rows equal the offline odometry poses composed with that mount.

    In a DDS domain of its own: a latched /tf_static of an earlier test's participant, not yet gone, would
    otherwise reach the node after this one and replace the mount (seen once in a fresh clone)."""
    import os

    monkeypatch.setenv("ROS_DOMAIN_ID", str((int(os.environ.get("ROS_DOMAIN_ID", "0")) + 100) % 200 + 1))
    from pomona.geometry import quat_from_euler
    from pomona.io import to_ros
    from pomona.io.reader import open_recording
    from pomona.ros.wire import encode
    from pomona.tracking.pipeline import PeopleTracker
    from pomona.tracking.poses import odometry_poses
    from pomona.types import Pose3D, Transform

    mount = np.array([0.3, 0.05, 0.1])
    peer = Peer()
    node = people_node(peer, {"odom_topic": "odom"}, model="torso")
    peer.publisher("scan", "sensor_msgs/msg/LaserScan")
    peer.publisher("odom", "nav_msgs/msg/Odometry")
    peer.publisher("/tf_static", "tf2_msgs/msg/TFMessage", "latched")
    peer.collect("people/tracks", "geometry_msgs/msg/PoseArray")
    peer.collect("people/markers", "visualization_msgs/msg/MarkerArray")
    scans, odom = recorded_scans(follow_bag, "/scan"), recorded_odometry(follow_bag, "/odom")
    assert peer.wait_matched("scan") and peer.wait_matched("odom") and peer.wait_matched("/tf_static")
    tf = Transform(0, "base_link", "laser", Pose3D([mount[0], mount[1], 1.1], quat_from_euler(0.0, 0.0, mount[2])),
                   static=True)
    peer.pubs["/tf_static"].publish(encode(to_ros.tf_message([tf]), "tf2_msgs/msg/TFMessage"))
    assert peer.spin_until(lambda: node.input.tf is not None and node.input.tf.version > 0, 5.0)
    lockstep(peer, "scan", scans[:-1], "people/markers", extra=_odometry_feeder(peer, odom, scans))
    np.testing.assert_allclose(node.input.poses.mount, mount, atol=1e-12)
    with open_recording(follow_bag) as rec:  # offline: the recording's odometry, composed with the same mount
        series = odometry_poses(rec, "/odom", "laser")
    series.mount = mount
    ref, want = PeopleTracker("torso"), []
    for _, scan in scans[:-1]:
        frame = ref.update(scan, series.at(scan.stamp_ns))
        want += [(str(scan.stamp_ns), str(t.id), t.x, t.y) for t in frame.confirmed(scan_frame=True)]
    got = node_rows(peer)
    assert len(want) > 20 and len(got) == len(want)
    for a, b in zip(got, want):
        assert a[:2] == b[:2] and abs(float(a[2]) - b[2]) < 2e-4 and abs(float(a[3]) - b[3]) < 2e-4


def test_fixed_frame_refuses_odometry_and_a_mount_parameter(rclpy_context, people_node):
    """`fixed_frame` with `odom_topic`, or with a `mount`, is refused at start with the reason."""
    for params, match in (({"fixed_frame": "odom", "odom_topic": "odom"}, "not both"),
                          ({"fixed_frame": "odom", "mount": "[0.1,0.0,0.0]"}, "leave mount unset")):
        with pytest.raises(ValueError, match=match):
            people_node(Peer(), params, model="torso")


def test_child_process_node_qos_parameters_and_bad_messages(node_log_dir, follow_bag, tmp_path, rclpy_context):
    """`pomona ros people --params-file …` in its own process: sensor-data QoS on `scan`, the parameters from the
    file, bad scans logged and dropped without the node dying, a clean exit on SIGINT."""
    from rclpy.qos import ReliabilityPolicy

    from pomona.io import to_ros
    from pomona.ros.wire import encode

    params = tmp_path / "people.yaml"
    params.write_text("pomona_people:\n  ros__parameters:\n    model: torso\n    config:\n      tracker:\n"
                      "        max_coast_s: 0.9\n")
    proc = start_node(["people", "--params-file", str(params)], node_log_dir)
    try:
        peer = connected_peer(node_log_dir, {"people/tracks": "geometry_msgs/msg/PoseArray"})
        names = lambda: [i.node_name for i in peer.node.get_subscriptions_info_by_topic("/scan")]  # noqa: E731
        assert peer.spin_until(lambda: names() == ["pomona_people"], 10.0), names()  # the graph catches up
        info = peer.node.get_subscriptions_info_by_topic("/scan")
        assert info[0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(peer.node, "pomona_people")
        assert client.wait_for_services(10.0)
        fut = client.get_parameters(["model", "config.tracker.max_coast_s", "config.tracker.birth_exclusion"])
        peer.executor.spin_until_future_complete(fut, 10.0)
        vals = [v.string_value or v.double_value for v in fut.result().values]
        assert vals[:2] == ["torso", 0.9] and vals[2] > 0
        scans = recorded_scans(follow_bag, "/scan")[:40]
        good = [raw for raw, _ in scans]
        s0 = scans[0][1]
        bad = [encode(to_ros.laserscan_msg(s0).__class__(**{**vars(to_ros.laserscan_msg(s0)), "ranges": np.ones(10, np.float32)}),
                      "sensor_msgs/msg/LaserScan"),  # 10 ranges for the angles of 720
               encode(to_ros.laserscan_msg(type(s0)(**{**vars(s0), "frame_id": "elsewhere"})), "sensor_msgs/msg/LaserScan"),
               good[0][:40]]  # truncated CDR
        for raw in good[:20]:
            peer.pubs["scan"].publish(raw)
            peer.spin_until(lambda: False, 0.03)
        for raw in bad:
            peer.pubs["scan"].publish(raw)
            peer.spin_until(lambda: False, 0.03)
        n = len(peer.got["people/tracks"])
        for raw in good[20:]:  # the node still answers after the bad ones
            peer.pubs["scan"].publish(raw)
            peer.spin_until(lambda: False, 0.03)
        assert peer.spin_until(lambda: len(peer.got["people/tracks"]) >= n + 15, 10.0)
    finally:
        code = stop_node(proc)
    log = (node_log_dir / "node.log").read_text()
    assert code == 0, log
    assert "10 ranges" in log and "'elsewhere'" in log and "cannot decode" in log, log
    assert "messages received" in log and "3 dropped" in log


def test_the_events_executor_runs_a_node_too(node_log_dir, rclpy_context):
    """`--executor events` (rclpy's EventsExecutor): the node answers scans and stops cleanly on SIGINT."""
    from pomona.io import to_ros
    from pomona.ros.wire import encode
    from pomona.types import LaserScan

    proc = start_node(["people", "--executor", "events"], node_log_dir)
    try:
        peer = connected_peer(node_log_dir, {"people/counts": "std_msgs/msg/String"})
        for k in range(10):
            scan = LaserScan(np.full(361, 3.0, np.float32), -np.pi / 2, np.pi / 360, 0.05, 20.0,
                             stamp_ns=10**9 + k * 10**8, frame_id="laser")
            peer.pubs["scan"].publish(encode(to_ros.laserscan_msg(scan), "sensor_msgs/msg/LaserScan"))
            peer.spin_until(lambda: False, 0.05)
        # best effort: a scan can be lost on the way (seen: the first two right after matching), so the test asks
        # for an answer to every scan the node received, and for most of them to get there
        assert peer.spin_until(lambda: len(peer.got["people/counts"]) >= 5, 10.0)
        peer.spin_until(lambda: False, 0.5)
    finally:
        code = stop_node(proc)
    log = (node_log_dir / "node.log").read_text()
    assert code == 0, log
    assert f"{len(peer.got['people/counts'])} messages received" in log, log
