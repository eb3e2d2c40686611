"""What the live trunk node buffers between detections: scans and planar vehicle poses (seed 003 §3), bounded.

Seed 003's trunk detection is a batch method: the HSMM decodes a whole row pass at
once (§3.2.3). So the node keeps the stream — every valid scan and every pose — and
:meth:`StreamBuffer.snapshot` hands a detection what offline
:func:`~pomona.trunks.recording.assemble_recording` reads from a file:

* poses ``(t, x, y, yaw)`` as :func:`~pomona.trunks.recording.read_poses` makes them —
  from ``nav_msgs/Odometry`` (frame: its ``header.frame_id``, default ``odom``) or
  ``geometry_msgs/PoseStamped`` (a GPS/INS solution; frame default ``map``; a zero
  header stamp is replaced by the receive time, as offline by the log time);
* the scans inside the poses' time span (:func:`scans_in_span`, the offline rule).

Both are sorted by stamp (a recording in order: the offline order). The buffers are
bounded (``max_scans``, ``max_poses``); beyond, the oldest go, with one warning.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pomona.geometry import quat_to_yaw, se3_matrix, quat_from_euler
from pomona.io.convert import header_stamp_ns, odometry_from_msg
from pomona.types import LaserScan

POSE_TYPES = {"odometry": "nav_msgs/msg/Odometry", "pose_stamped": "geometry_msgs/msg/PoseStamped"}


def mount_matrix(xyz: Sequence[float], rpy_deg: Sequence[float]) -> np.ndarray:
    """The 4×4 lidar mount ``base → laser`` from a translation (m) and roll, pitch, yaw (deg; ROS RPY)."""
    r, p, y = np.radians(np.asarray(rpy_deg, float))
    return se3_matrix(np.asarray(xyz, float), quat_from_euler(r, p, y))


def pose_from_message(msg: Any, pose_type: str, received_ns: int) -> tuple[int, tuple[float, float, float], str]:
    """``(stamp_ns, (x, y, yaw), frame)`` of one pose message, by :func:`~pomona.trunks.recording.read_poses`' rule."""
    if pose_type == "odometry":
        od = odometry_from_msg(msg)
        xyyaw = (float(od.pose.position[0]), float(od.pose.position[1]), float(quat_to_yaw(od.pose.quaternion)))
        frame = od.frame_id or "odom"
        stamp = od.stamp_ns
    else:
        pos, q = msg.pose.position, msg.pose.orientation
        quat = np.array([q.x, q.y, q.z, q.w], float)
        if not (np.isfinite(quat).all() and np.linalg.norm(quat) > 0.5):
            raise ValueError(f"PoseStamped orientation {quat.tolist()} is not a unit quaternion")
        xyyaw = (float(pos.x), float(pos.y), float(quat_to_yaw(quat)))
        frame = str(msg.header.frame_id).lstrip("/") or "map"
        stamp = header_stamp_ns(msg.header) or received_ns
    if not np.isfinite(xyyaw).all():
        raise ValueError(f"pose {list(xyyaw)} is not finite")
    return int(stamp), xyyaw, frame


def scans_in_span(scans: Sequence[LaserScan], t: np.ndarray) -> list[LaserScan]:
    """The scans stamped inside the poses' span ``[t[0], t[-1]]`` (never extrapolated; as offline)."""
    return [s for s in scans if t[0] <= s.stamp_ns <= t[-1]]


@dataclass(frozen=True)
class Snapshot:
    """What one detection runs on: scans (stamp order), poses ``t`` (M,), ``xyyaw`` (M, 3), their frame."""

    scans: list[LaserScan]
    t: np.ndarray
    xyyaw: np.ndarray
    frame: str

    @property
    def stamp_ns(self) -> int:
        """The newest scan's stamp: the results' header stamp."""
        return max(s.stamp_ns for s in self.scans) if self.scans else 0


class StreamBuffer:
    """Bounded scan and pose buffers of the trunk node (see the module docstring)."""

    def __init__(self, max_scans: int = 100_000, max_poses: int = 200_000) -> None:
        if max_scans < 1 or max_poses < 2:
            raise ValueError(f"max_scans must be >= 1 and max_poses >= 2, got {max_scans}, {max_poses}")
        self.scans: deque[LaserScan] = deque(maxlen=int(max_scans))
        self.poses: deque[tuple[int, float, float, float]] = deque(maxlen=int(max_poses))
        self.frame = ""
        self.new_scans = 0  # since the last snapshot
        self.overflow: list[str] = []  # which buffer dropped its oldest since the last call of take_overflow

    def add_scan(self, scan: LaserScan) -> None:
        """Keep one scan (the oldest goes when full)."""
        if len(self.scans) == self.scans.maxlen:
            self.overflow.append("scans")
        self.scans.append(scan)
        self.new_scans += 1

    def add_pose(self, stamp_ns: int, xyyaw: tuple[float, float, float], frame: str) -> None:
        """Keep one pose (the oldest goes when full)."""
        if len(self.poses) == self.poses.maxlen:
            self.overflow.append("poses")
        self.poses.append((int(stamp_ns), *xyyaw))
        self.frame = frame

    def take_overflow(self) -> list[str]:
        """The buffers that dropped data since the last call (each named once)."""
        out = sorted(set(self.overflow))
        self.overflow.clear()
        return out

    def snapshot(self) -> Snapshot:
        """Everything buffered, sorted by stamp (stable), for one detection; resets :attr:`new_scans`."""
        self.new_scans = 0
        scans = sorted(self.scans, key=lambda s: s.stamp_ns)
        arr = np.array(self.poses, float).reshape(-1, 4)
        t = np.array([p[0] for p in self.poses], np.int64)
        order = np.argsort(t, kind="stable")
        return Snapshot(scans, t[order], arr[order, 1:], self.frame or "map")

    def clear(self) -> None:
        """Forget everything (a new block)."""
        self.scans.clear()
        self.poses.clear()
        self.new_scans = 0
