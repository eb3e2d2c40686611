"""The scan frame's pose in a fixed frame on a live stream, by the offline rule of :mod:`pomona.tracking.poses`.

Offline, :class:`~pomona.tracking.poses.PoseSeries` interpolates the odometry at each
scan's stamp (position linearly, yaw along the shortest arc), clips to the series'
ends within a tolerance (0.2 s) and gives no pose beyond it. Live, the odometry
after a scan has not arrived yet when the scan does, so :class:`LivePoses` holds a
scan back until it can answer as the offline series would:

* an odometry message stamped at or after the scan → the interpolated pose (the same
  numbers as offline: the two odometry poses around the stamp are both buffered);
* ``flush`` (the node calls it when a newer scan arrives, or from a timer once
  ``tolerance_s`` has passed) → the clipped pose when the scan is within the
  tolerance of the last odometry, else no pose (the scan is skipped and counted).

The base → laser mount (``x, y, yaw``) is composed as offline. It comes from the node's
parameters or from ``/tf_static`` (:class:`TfMount`, when ``tf2_msgs`` is importable).
Buffers are bounded: odometry older than ``keep_s`` is dropped.
"""

from __future__ import annotations

from bisect import bisect_left
from collections import deque
from typing import Any

import numpy as np

from pomona.tracking.poses import PoseSeries, _yaw
from pomona.types import Odometry


class LivePoses:
    """Odometry poses buffered for live scans (see the module docstring)."""

    def __init__(self, tolerance_s: float = 0.2, keep_s: float = 10.0, mount: np.ndarray | None = None) -> None:
        self.tolerance_ns = int(tolerance_s * 1e9)
        self.keep_ns = int(keep_s * 1e9)
        self.mount = None if mount is None else np.asarray(mount, float)
        self.frame = "odom"
        self._t: list[int] = []
        self._p: list[tuple[float, float, float]] = []

    def add(self, od: Odometry) -> None:
        """Buffer one odometry message (out-of-order ones older than the newest are dropped)."""
        t = int(od.stamp_ns)
        if self._t and t <= self._t[-1]:
            return
        self._t.append(t)
        self._p.append((float(od.pose.position[0]), float(od.pose.position[1]), _yaw(np.asarray(od.pose.quaternion))))
        self.frame = od.frame_id or "odom"
        if self._t[0] < t - self.keep_ns:
            cut = bisect_left(self._t, t - self.keep_ns)
            del self._t[:cut], self._p[:cut]

    def clear(self) -> None:
        """Forget every odometry message (the stream started again)."""
        self._t.clear()
        self._p.clear()

    @property
    def newest_ns(self) -> int | None:
        """Stamp of the newest odometry buffered (None before the first)."""
        return self._t[-1] if self._t else None

    def ready(self, stamp_ns: int) -> bool:
        """Whether odometry at or after ``stamp_ns`` has arrived (the pose is final)."""
        return bool(self._t) and self._t[-1] >= int(stamp_ns)

    def at(self, stamp_ns: int) -> np.ndarray | None:
        """The pose at ``stamp_ns`` by the offline rule (clipped within the tolerance; None beyond).

        The rule is :meth:`PoseSeries.at <pomona.tracking.poses.PoseSeries.at>`'s, applied to
        the two buffered poses around the stamp (the only ones the interpolation uses): the
        same pose, without rebuilding a series of the whole buffer for every scan (0.2 ms
        for 10 s of 50 Hz odometry).
        """
        t = self._t
        stamp = int(stamp_ns)
        if not t or stamp < t[0] - self.tolerance_ns or stamp > t[-1] + self.tolerance_ns:
            return None
        i = bisect_left(t, stamp)
        lo, hi = max(i - 1, 0), min(i + 1, len(t))
        series = PoseSeries(np.array(t[lo:hi], np.int64), np.array(self._p[lo:hi]), self.frame,
                            self.tolerance_ns * 1e-9, self.mount)
        return series.at(stamp)


def checked_odometry(msg: Any, poses: LivePoses, log) -> Odometry:
    """A decoded ``nav_msgs/Odometry`` as :class:`Odometry`, checked: a non-finite pose raises ``ValueError`` (the
    message is dropped); a stamp more than 1 s before the newest buffered clears ``poses`` (a clock reset, a replay
    started again), logged on ``log``."""
    from pomona.io.convert import odometry_from_msg

    od = odometry_from_msg(msg)
    p = od.pose.position
    if not (np.isfinite(p).all() and np.isfinite(od.pose.quaternion).all()):
        raise ValueError(f"Odometry pose is not finite (position {np.round(p, 3).tolist()})")
    if poses.newest_ns is not None and od.stamp_ns < poses.newest_ns - 10**9:
        log.warning(f"odometry went back {(poses.newest_ns - od.stamp_ns) * 1e-9:.1f} s "
                    "(a clock reset or a replay started again): the pose buffer starts anew")
        poses.clear()
    return od


class TfMount:
    """The static base → laser transform from ``/tf_static`` messages (rosbags TFMessage objects)."""

    def __init__(self) -> None:
        from pomona.io.tf import TfBuffer

        self.buffer = TfBuffer()
        self.version = 0  # counts the messages added: a cached lookup is stale when it changes

    def add_message(self, msg: Any) -> int:
        """Add the transforms of one ``tf2_msgs/TFMessage``; return how many."""
        from pomona.io.convert import transforms_from_msg

        self.version += 1
        return self.buffer.add_all(transforms_from_msg(msg, static=True))

    def lookup(self, base: str, laser: str) -> np.ndarray | None:
        """``(x, y, yaw)`` of ``laser`` in ``base``, or None while the tree does not link them."""
        m = self.lookup_pose(base, laser)
        return None if m is None else np.array([m.position[0], m.position[1], _yaw(np.asarray(m.quaternion))])

    def lookup_pose(self, base: str, child: str):
        """The 3D pose (``position``, ``quaternion``) of ``child`` in ``base``, or None while the tree does not link them."""
        try:
            return self.buffer.lookup(base, child)
        except Exception:  # noqa: BLE001 — not (yet) in the tree
            return None


def static_tf(ros, on_message=None, *, without: str, required: str = "") -> TfMount | None:
    """A :class:`TfMount` fed by ``/tf_static`` (transient local), calling ``on_message()`` after each message.

    Without tf2_msgs (no wheel: ``pomona ros build-tf2``): None and ``without`` logged, or, when ``required`` says
    what else would do, :class:`~pomona.ros.runtime.RosUnavailable` naming it.
    """
    from pomona.ros.runtime import RosUnavailable

    tf = TfMount()

    def handle(msg: Any) -> None:
        tf.add_message(msg)
        if on_message is not None:
            on_message()

    try:
        ros.subscribe("/tf_static", "tf2_msgs/msg/TFMessage", handle, "latched")
    except RosUnavailable as exc:
        if required:
            raise RosUnavailable(f"{exc}; or {required}") from None
        ros.log.info(f"tf2_msgs is not installed (pomona ros build-tf2 builds it): {without}")
        return None
    return tf


class PoseGate:
    """Scans waiting for their pose: each comes out once :class:`LivePoses` can answer as offline.

    ``add_scan`` / ``add_odometry`` / ``expire`` return the scans now resolved, in arrival
    order, as ``(scan, pose, arrived_s)``; ``pose`` None means the scan has no pose (outside the
    odometry by more than the tolerance) and must be skipped, as offline. ``poses``
    None (a static sensor) passes every scan straight through with pose None.
    ``max_pending`` bounds the queue: beyond it the oldest scan is resolved at once.
    """

    def __init__(self, poses: LivePoses | None, max_pending: int = 64) -> None:
        self.poses = poses
        self.max_pending = max_pending
        self._pending: deque[tuple[Any, float]] = deque()

    @property
    def static(self) -> bool:
        """Whether there are no poses (static sensor)."""
        return self.poses is None

    def add_scan(self, scan: Any, arrived_s: float) -> list[tuple[Any, np.ndarray | None, float]]:
        """Queue ``scan`` (received at ``arrived_s``, the clock of :meth:`expire`); the scans resolved now."""
        if self.poses is None:
            return [(scan, None, arrived_s)]
        self._pending.append((scan, arrived_s))
        out = self._ready()
        while len(self._pending) > self.max_pending:
            old, t = self._pending.popleft()
            out.append((old, self.poses.at(old.stamp_ns), t))
        return out

    def add_odometry(self, od: Odometry) -> list[tuple[Any, np.ndarray | None, float]]:
        """Buffer one odometry message; the scans resolved now."""
        if self.poses is None:
            return []
        self.poses.add(od)
        return self._ready()

    def resolve(self) -> list[tuple[Any, np.ndarray | None, float]]:
        """The scans whose pose is now final (after new transforms arrived)."""
        return self._ready()

    def expire(self, now_s: float) -> list[tuple[Any, np.ndarray | None, float]]:
        """Resolve the scans that waited longer than the tolerance (clipped pose or None)."""
        out = self._ready()
        if self.poses is None:
            return out
        wait = self.poses.tolerance_ns * 1e-9
        while self._pending and now_s - self._pending[0][1] > wait:
            scan, t = self._pending.popleft()
            out.append((scan, self.poses.at(scan.stamp_ns), t))
        return out

    def _ready(self) -> list[tuple[Any, np.ndarray | None, float]]:
        out = []
        while self._pending and self.poses is not None and self.poses.ready(self._pending[0][0].stamp_ns):
            scan, t = self._pending.popleft()
            out.append((scan, self.poses.at(scan.stamp_ns), t))
        return out

    def __len__(self) -> int:
        return len(self._pending)
