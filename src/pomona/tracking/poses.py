"""Where the scan frame was: planar poses in a fixed frame from a recording's odometry or TF.

A moving robot's tracker must work in a fixed frame (``odom``). Two sources:

* **TF** (``/tf`` + ``/tf_static``): the scan frame's pose in ``fixed_frame`` looked up
  at each scan stamp (interpolated by :class:`~pomona.io.tf.TfBuffer`); this includes
  the laser's mounting offset.
* **Odometry** (``nav_msgs/Odometry``): the base pose in the odometry frame,
  interpolated at the scan stamp (position linearly, yaw along the shortest arc),
  composed with the static base → laser transform when the TF tree has it.

Poses are reduced to (x, y, yaw). A scan outside the pose stream's time span by more
than ``tolerance_s`` has no pose (the caller skips or warns), never an extrapolated one.
"""

from __future__ import annotations

import numpy as np

from pomona.errors import InputError
from pomona.geometry import se2_compose


def _yaw(q: np.ndarray) -> float:
    """Yaw of a quaternion (x, y, z, w)."""
    x, y, z, w = q
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


class PoseSeries:
    """Planar poses ``(x, y, yaw)`` of the scan frame at increasing stamps, interpolated on demand."""

    def __init__(self, stamps_ns: np.ndarray, poses: np.ndarray, fixed_frame: str, tolerance_s: float = 0.2,
                 mount: np.ndarray | None = None) -> None:
        order = np.argsort(stamps_ns, kind="stable")
        self.t = np.asarray(stamps_ns, np.int64)[order]
        p = np.asarray(poses, float).reshape(-1, 3)[order]
        p[:, 2] = np.unwrap(p[:, 2])
        self.p = p
        self.fixed_frame = fixed_frame
        self.tolerance_ns = int(tolerance_s * 1e9)
        self.mount = None if mount is None else np.asarray(mount, float)
        if len(self.t) == 0:
            raise InputError("no poses")

    def at(self, stamp_ns: int) -> np.ndarray | None:
        """The scan frame's pose at ``stamp_ns``, or None outside the series (beyond the tolerance)."""
        t = int(stamp_ns)
        if t < self.t[0] - self.tolerance_ns or t > self.t[-1] + self.tolerance_ns:
            return None
        tq = float(np.clip(t, self.t[0], self.t[-1]) - self.t[0])
        tt = (self.t - self.t[0]).astype(float)
        pose = np.array([np.interp(tq, tt, self.p[:, k]) for k in range(3)])
        pose[2] = (pose[2] + np.pi) % (2 * np.pi) - np.pi
        return pose if self.mount is None else se2_compose(pose, self.mount)


def odometry_poses(rec, topic: str, scan_frame: str, tolerance_s: float = 0.2) -> PoseSeries:
    """Poses from an Odometry topic, with the base → ``scan_frame`` mount from TF when the recording has it."""
    stamps, poses, child, frame = [], [], None, "odom"
    for od in rec.odometry(topic):
        stamps.append(od.stamp_ns)
        poses.append((od.pose.position[0], od.pose.position[1], _yaw(np.asarray(od.pose.quaternion))))
        child, frame = od.child_frame_id, od.frame_id
    if not stamps:
        raise InputError("no odometry messages", topic=topic)
    mount = None
    if child and child.lstrip("/") != scan_frame.lstrip("/") and rec.topics_of_type("tf2_msgs/msg/TFMessage"):
        try:
            m = rec.tf_buffer().lookup(child, scan_frame)
            mount = np.array([m.position[0], m.position[1], _yaw(np.asarray(m.quaternion))])
        except Exception:  # noqa: BLE001 — no mount in the tree: the laser is taken to be at the base
            mount = None
    return PoseSeries(np.array(stamps), np.array(poses), frame or "odom", tolerance_s, mount)


def tf_poses(rec, fixed_frame: str, scan_frame: str, stamps_ns: np.ndarray) -> PoseSeries:
    """Poses of ``scan_frame`` in ``fixed_frame`` from the recording's TF, looked up at ``stamps_ns``."""
    buf = rec.tf_buffer()
    keep, poses = [], []
    for t in stamps_ns:
        try:
            p = buf.lookup(fixed_frame, scan_frame, int(t))
        except Exception:  # noqa: BLE001 — outside the buffered range: this stamp has no pose
            continue
        keep.append(int(t))
        poses.append((p.position[0], p.position[1], _yaw(np.asarray(p.quaternion))))
    if not keep:
        raise InputError(f"TF has no transform {fixed_frame} → {scan_frame} at the scans' stamps")
    return PoseSeries(np.array(keep), np.array(poses), fixed_frame, tolerance_s=0.0)
