"""LiveTfPoses: the scan frame's pose from live /tf + /tf_static equals the offline --fixed-frame lookup (no DDS)."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.geometry import quat_from_euler
from pomona.io import to_ros
from pomona.ros.poses import PoseGate
from pomona.ros.tf_poses import LiveTfPoses
from pomona.types import LaserScan, Pose3D, Transform

S = 1_000_000_000


def _tf(stamp, parent, child, x, y=0.0, yaw=0.0, static=False):
    return Transform(int(stamp), parent, child, Pose3D([x, y, 0.0], quat_from_euler(0.0, 0.0, yaw)), static=static)


def _msg(*tfs):
    return to_ros.tf_message(list(tfs))


def _scan(stamp):
    return LaserScan(stamp_ns=int(stamp), frame_id="laser", angle_min=-1.0, angle_increment=0.01,
                     ranges=np.full(201, 2.0, np.float32), range_min=0.05, range_max=20.0)


def test_the_live_gate_gives_each_scan_the_offline_tf_pose(follow_bag):
    """A closed-loop run's /tf (50 Hz) and /tf_static fed in stamp order with its scans: every scan's pose equals
    `tf_poses` over the whole recording (the offline --fixed-frame path), bit for bit."""
    from pomona.io.reader import open_recording
    from pomona.tracking.poses import tf_poses

    with open_recording(follow_bag) as rec:
        scans = list(rec.scans("/scan"))
        dynamic = list(rec.transforms("/tf"))
        static = list(rec.transforms("/tf_static"))
        offline = tf_poses(rec, "odom", "laser", np.array([s.stamp_ns for s in scans]))
    live = LiveTfPoses("odom")
    live.scan_frame = "laser"
    gate = PoseGate(live)
    for tf in static:
        live.add_message(_msg(tf), static=True)
    events = sorted([(s.stamp_ns, 1, s) for s in scans] + [(tf.stamp_ns, 0, tf) for tf in dynamic], key=lambda e: e[:2])
    got = []
    for stamp, kind, item in events:
        if kind:
            got += gate.add_scan(item, stamp * 1e-9)
        else:
            live.add_message(_msg(item), static=False)
            got += gate.resolve()
    got += gate.expire(float("inf"))
    assert len(got) == len(scans) > 50
    with_pose = [(s, p) for s, p, _ in got if p is not None]
    assert [s.stamp_ns for s, _ in with_pose] == offline.t.tolist()
    for s, p in with_pose:
        np.testing.assert_array_equal(p, offline.at(s.stamp_ns))
    assert live.buffer.time_range("base_link")[1] - live.buffer.time_range("base_link")[0] <= 3 * S  # pruned


def test_a_scan_waits_for_the_transform_after_it_and_is_dropped_without_one():
    """A scan at 1.05 s is held until /tf reaches 1.05 s (then interpolated); a scan beyond the TF gets no pose."""
    live = LiveTfPoses("odom", tolerance_s=0.2)
    gate = PoseGate(live)
    assert not live.ready(0) and live.at(0) is None  # no scan frame yet
    live.scan_frame = "laser"
    live.add_message(_msg(_tf(0, "base_link", "laser", 0.5, static=True)), static=True)
    live.add_message(_msg(_tf(1.0 * S, "odom", "base_link", 1.0)), static=False)
    assert gate.add_scan(_scan(1.05 * S), 0.0) == []  # TF known only up to 1.0 s
    live.add_message(_msg(_tf(1.1 * S, "odom", "base_link", 2.0)), static=False)
    (scan, pose, _), = gate.resolve()
    np.testing.assert_allclose(pose, [1.5 + 0.5, 0.0, 0.0], atol=1e-12)
    assert gate.add_scan(_scan(5.0 * S), 0.0) == [] and gate.expire(0.1) == []
    (scan, pose, _), = gate.expire(0.3)  # waited longer than the tolerance: no pose (dropped by the node)
    assert scan.stamp_ns == 5 * S and pose is None


def test_bad_transforms_are_refused_and_a_replay_restart_clears_the_dynamic_tree():
    """A NaN transform and a frame changing parent raise after the good ones are taken; /tf going back > 1 s restarts."""
    live = LiveTfPoses("odom")
    live.scan_frame = "laser"
    live.add_message(_msg(_tf(0, "base_link", "laser", 0.5, static=True)), static=True)
    with pytest.raises(ValueError, match="not finite"):
        live.add_message(_msg(_tf(1 * S, "odom", "base_link", float("nan")), _tf(1 * S, "odom", "base_link", 1.0)),
                         static=False)
    assert live.rejected == 1 and live.ready(1 * S)
    with pytest.raises(ValueError, match="has parent"):
        live.add_message(_msg(_tf(2 * S, "map", "base_link", 1.0)), static=False)
    live.add_message(_msg(_tf(30 * S, "odom", "base_link", 3.0)), static=False)
    assert live.restarts == 0 and live.ready(30 * S)
    live.add_message(_msg(_tf(2 * S, "odom", "base_link", 7.0)), static=False)  # a replay started again
    assert live.restarts == 1 and live.newest_ns == 2 * S and not live.ready(3 * S)
    np.testing.assert_allclose(live.at(2 * S), [7.5, 0.0, 0.0], atol=1e-12)  # the static mount survived


def test_a_fixed_frame_is_required():
    with pytest.raises(ValueError, match="fixed frame"):
        LiveTfPoses("/")


def test_a_future_dated_edge_from_another_publisher_does_not_restart_the_tree():
    """A localiser stamps map → odom 1.5 s ahead (nav2's transform_tolerance); odom → base_link at 50 Hz goes on:
    no restart, the scans keep their poses. Only an edge going back against its own newest sample restarts."""
    live = LiveTfPoses("odom")
    live.scan_frame = "laser"
    live.add_message(_msg(_tf(0, "base_link", "laser", 0.5, static=True)), static=True)
    for k in range(100):
        t = k * 20_000_000
        live.add_message(_msg(_tf(t, "odom", "base_link", k * 0.01)), static=False)
        if k % 25 == 0:
            live.add_message(_msg(_tf(t + 1_500_000_000, "map", "odom", 0.0)), static=False)
    assert live.restarts == 0 and live.ready(1_900_000_000) and live.at(1_000_000_000) is not None
