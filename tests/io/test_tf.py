"""TF buffer: chains, interpolation, inverse lookups and every error, with hand-computable answers."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.geometry import quat_from_euler
from pomona.io.tf import TfBuffer, TfLookupError
from pomona.types import Pose3D, Transform

S = 1_000_000_000


def yaw_pose(x, y, z, yaw):
    return Pose3D([x, y, z], quat_from_euler(0.0, 0.0, yaw))


@pytest.fixture()
def buf():
    """odom → base_link (dynamic: t=0 at origin, t=2 s at x=2 yawed 90°), base_link → laser (static)."""
    b = TfBuffer()
    b.add(Transform(0, "odom", "base_link", yaw_pose(0, 0, 0, 0.0)))
    b.add(Transform(2 * S, "odom", "base_link", yaw_pose(2, 0, 0, np.pi / 2)))
    b.add(Transform(0, "base_link", "laser", yaw_pose(0.5, 0, 0.2, 0.0), static=True))
    b.add(Transform(0, "map", "odom", yaw_pose(10, 0, 0, 0.0), static=True))
    return b


def test_chain_of_two_transforms(buf):
    pose = buf.lookup("odom", "laser", 0)
    np.testing.assert_allclose(pose.position, [0.5, 0, 0.2], atol=1e-12)
    # At t=2 s the base is at x=2 facing +y: the laser, 0.5 m ahead, is at (2, 0.5).
    pose = buf.lookup("odom", "laser", 2 * S)
    np.testing.assert_allclose(pose.position, [2.0, 0.5, 0.2], atol=1e-12)
    assert pose.yaw() == pytest.approx(np.pi / 2)
    # Three edges: map → odom → base_link → laser.
    np.testing.assert_allclose(buf.lookup("map", "laser", 2 * S).position, [12.0, 0.5, 0.2], atol=1e-12)


def test_halfway_interpolation_lerps_and_slerps(buf):
    pose = buf.lookup("odom", "base_link", 1 * S)
    np.testing.assert_allclose(pose.position, [1.0, 0, 0], atol=1e-12)
    assert pose.yaw() == pytest.approx(np.pi / 4)
    np.testing.assert_allclose(pose.quaternion, [0, 0, np.sin(np.pi / 8), np.cos(np.pi / 8)], atol=1e-12)
    quarter = buf.lookup("odom", "base_link", S // 2)
    np.testing.assert_allclose(quarter.position, [0.5, 0, 0], atol=1e-12)
    assert quarter.yaw() == pytest.approx(np.pi / 8)


def test_inverse_lookup(buf):
    fwd = buf.lookup("odom", "laser", S)
    inv = buf.lookup("laser", "odom", S)
    np.testing.assert_allclose(fwd.compose(inv).as_matrix(), np.eye(4), atol=1e-12)
    # The odom origin seen from the laser at t=2 s: the laser is at (2, .5) facing +y → origin at (-0.5, 2).
    np.testing.assert_allclose(buf.lookup("laser", "odom", 2 * S).position, [-0.5, 2.0, -0.2], atol=1e-12)
    # Siblings through the common ancestor base_link.
    buf.add(Transform(0, "base_link", "camera", yaw_pose(0, 1.0, 0, np.pi), static=True))
    p = buf.lookup("camera", "laser", 2 * S)  # laser (0.5, 0) in a camera at (0, 1) facing backwards
    np.testing.assert_allclose(p.position, [-0.5, 1.0, 0.2], atol=1e-12)


def test_transform_points(buf):
    pts = buf.transform_points([[1.0, 0, 0], [0, 0, 0]], "odom", "laser", 2 * S)
    np.testing.assert_allclose(pts, [[2.0, 1.5, 0.2], [2.0, 0.5, 0.2]], atol=1e-12)


def test_same_frame_is_identity(buf):
    np.testing.assert_allclose(buf.lookup("laser", "laser", 123).as_matrix(), np.eye(4))


def test_unknown_frame_lists_known(buf):
    with pytest.raises(TfLookupError, match="unknown frame 'lidar'; known frames: base_link, laser, map, odom"):
        buf.lookup("odom", "lidar", 0)


def test_disconnected_trees(buf):
    buf.add(Transform(0, "world", "gps", Pose3D(), static=True))
    with pytest.raises(TfLookupError, match="not connected .*root 'map'.*root 'world'"):
        buf.lookup("gps", "laser", 0)


def test_time_outside_range_and_tolerance(buf):
    with pytest.raises(TfLookupError, match="500.000 ms after the buffered range"):
        buf.lookup("odom", "laser", 2 * S + S // 2)
    with pytest.raises(TfLookupError, match="before"):
        buf.lookup("odom", "laser", -1)
    tol = TfBuffer(tolerance_ns=S)
    for tf in [Transform(0, "a", "b", yaw_pose(0, 0, 0, 0)), Transform(S, "a", "b", yaw_pose(1, 0, 0, 0.2))]:
        tol.add(tf)
    np.testing.assert_allclose(tol.lookup("a", "b", S + S // 2).position, [1, 0, 0])  # held at the end
    ext = TfBuffer(tolerance_ns=S, extrapolate=True)
    ext.add_all(Transform(t, "a", "b", yaw_pose(t / S, 0, 0, 0.2 * t / S)) for t in (0, S))
    p = ext.lookup("a", "b", S + S // 2)
    np.testing.assert_allclose(p.position, [1.5, 0, 0], atol=1e-12)
    assert p.yaw() == pytest.approx(0.3)
    with pytest.raises(TfLookupError):
        ext.lookup("a", "b", 3 * S)


def test_static_edges_answer_any_time(buf):
    np.testing.assert_allclose(buf.lookup("base_link", "laser", 10**19).position, [0.5, 0, 0.2])


def test_latest_common_time(buf):
    np.testing.assert_allclose(buf.lookup("odom", "laser").position, [2.0, 0.5, 0.2], atol=1e-12)
    assert buf.time_range("base_link") == (0, 2 * S) and buf.time_range("laser") is None


def test_unsorted_samples_and_can_transform():
    b = TfBuffer()
    for t, x in [(2 * S, 2.0), (0, 0.0), (S, 1.0)]:
        b.add(Transform(t, "a", "b", Pose3D([x, 0, 0])))
    np.testing.assert_allclose(b.lookup("a", "b", S + S // 4).position, [1.25, 0, 0])
    assert b.can_transform("a", "b", S) and not b.can_transform("a", "b", 5 * S) and not b.can_transform("a", "zz")


def test_reparenting_and_loops_are_rejected():
    b = TfBuffer()
    b.add(Transform(0, "a", "b", Pose3D()))
    with pytest.raises(TfLookupError, match="has parent 'a'"):
        b.add(Transform(0, "c", "b", Pose3D()))
    with pytest.raises(TfLookupError, match="is dynamic"):
        b.add(Transform(0, "a", "b", Pose3D(), static=True))
    b.add(Transform(0, "b", "a", Pose3D()))
    with pytest.raises(TfLookupError, match="loop"):
        b.lookup("a", "b", 0)
    with pytest.raises(TfLookupError, match="itself"):
        b.add(Transform(0, "q", "q", Pose3D()))


def test_error_is_a_pomona_and_lookup_error():
    from pomona.errors import PomonaError

    assert issubclass(TfLookupError, PomonaError) and issubclass(TfLookupError, LookupError)


def test_latest_time_is_the_oldest_newest_dynamic_sample(buf):
    """odom → laser is known up to 2 s (its one dynamic edge); static-only chains always; unknown frames never."""
    assert buf.latest_time("odom", "laser") == 2 * S
    assert buf.latest_time("laser", "map") == 2 * S  # either direction, through the static map → odom
    assert buf.latest_time("base_link", "laser") == 2**63 - 1  # static only
    assert buf.latest_time("odom", "odom") == 2**63 - 1
    assert buf.latest_time("odom", "camera") is None
    buf.add(Transform(5 * S, "odom", "base_link", yaw_pose(3, 0, 0, np.pi / 2)))
    buf.add(Transform(1 * S, "base_link", "arm", yaw_pose(0, 0, 1, 0.0)))
    assert buf.latest_time("odom", "laser") == 5 * S
    assert buf.latest_time("odom", "arm") == 1 * S  # the arm's edge is the older one


def test_prune_keeps_the_sample_before_the_cut_and_the_answers_after_it(buf):
    """Ten more samples; pruning before 6.5 s drops those older than the 6 s one; lookups from 6 s on are unchanged."""
    for k in range(3, 13):
        buf.add(Transform(k * S, "odom", "base_link", yaw_pose(k, 0, 0, np.pi / 2)))
    before = [buf.lookup("odom", "laser", int(t * S)).position for t in (6.0, 6.5, 9.25, 12.0)]
    assert buf.prune(int(6.5 * S)) == 5  # 0, 2, 3, 4 and 5 s: all before the 6 s sample
    assert buf.time_range("base_link") == (6 * S, 12 * S)
    after = [buf.lookup("odom", "laser", int(t * S)).position for t in (6.0, 6.5, 9.25, 12.0)]
    np.testing.assert_allclose(after, before, atol=1e-12)
    with pytest.raises(TfLookupError, match="before the buffered range"):
        buf.lookup("odom", "laser", 5 * S)
    assert buf.prune(int(6.5 * S)) == 0
    assert buf.lookup("base_link", "laser").position[0] == pytest.approx(0.5)  # static edges are never pruned
