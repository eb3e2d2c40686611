"""Detections and tracks between the scan frame and a fixed frame, for trackers on a moving robot.

The tracker assumes its detections are in a frame where people move as the motion
model says, i.e. a fixed frame (``odom`` or ``map``). On a moving robot, give the
pose of the scan frame in the fixed frame at the scan's stamp, ``(x, y, yaw)`` (for
instance odometry composed with the ``base_link → laser`` mount, interpolated with
:func:`pomona.geometry.interp_series`), and map the detections with
:func:`to_fixed_frame` before :meth:`Tracker.update`. :func:`track_to_frame` maps
tracks back into the scan frame for display or following: positions by the inverse
pose, velocities and covariances rotated (the velocity stays the person's velocity
over the ground, expressed in the scan axes — not the velocity relative to the robot).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from pomona.geometry import se2_apply, se2_inverse
from pomona.tracking.track import Track
from pomona.types import Pose2D

PoseLike = Pose2D | np.ndarray | tuple[float, float, float] | list[float]


def _pose(pose: PoseLike) -> np.ndarray:
    """``[x, y, yaw]`` as a float array from a :class:`Pose2D` or a 3-sequence."""
    if isinstance(pose, Pose2D):
        return np.array([pose.x, pose.y, pose.theta])
    arr = np.asarray(pose, dtype=np.float64).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f"a planar pose is (x, y, yaw), got shape {arr.shape}")
    return arr


def to_fixed_frame(points_xy: np.ndarray, scan_pose: PoseLike) -> np.ndarray:
    """Map ``(N, 2)`` points from the scan frame to the fixed frame; ``scan_pose`` is the scan frame's pose in it."""
    return se2_apply(_pose(scan_pose), points_xy)


def to_scan_frame(points_xy: np.ndarray, scan_pose: PoseLike) -> np.ndarray:
    """Map ``(N, 2)`` points from the fixed frame into the scan frame (the inverse of :func:`to_fixed_frame`)."""
    return se2_apply(se2_inverse(_pose(scan_pose)), points_xy)


def track_to_frame(track: Track, pose: PoseLike) -> Track:
    """``track`` mapped by the planar ``pose``: position moved, velocity and covariance rotated.

    ``track_to_frame(t, inverse)`` with the inverse of the scan pose brings a fixed-frame
    track into the scan frame; :func:`tracks_to_scan_frame` does that for a list.
    """
    p = _pose(pose)
    c, s = np.cos(p[2]), np.sin(p[2])
    rot = np.array([[c, -s], [s, c]])
    d = track.state.size
    J = np.eye(d)
    J[:2, :2] = J[2:4, 2:4] = rot  # a turn rate (5th state) is frame-invariant in the plane
    state = J @ track.state
    state[:2] += p[:2]
    return replace(track, state=state, covariance=J @ track.covariance @ J.T)


def tracks_to_scan_frame(tracks: list[Track], scan_pose: PoseLike) -> list[Track]:
    """Fixed-frame tracks expressed in the scan frame whose pose in the fixed frame is ``scan_pose``."""
    inv = se2_inverse(_pose(scan_pose))
    return [track_to_frame(t, inv) for t in tracks]
