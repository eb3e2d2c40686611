"""The scan frame's pose in a fixed frame from live ``/tf`` + ``/tf_static``, by the offline rule (issue 8).

Offline, ``pomona people track --fixed-frame odom`` looks the scan frame up in the
recording's TF at each scan stamp (:func:`pomona.tracking.poses.tf_poses`: translation
interpolated linearly, rotation by slerp, no extrapolation; a scan outside the TF's time
range has no pose and is skipped). Live, the transforms after a scan have not arrived
when the scan does, so :class:`LiveTfPoses` answers :class:`~pomona.ros.poses.PoseGate`
the way :class:`~pomona.ros.poses.LivePoses` does for odometry:

* ``ready(stamp)`` — every dynamic edge between the fixed frame and the scan frame has a
  sample at or after ``stamp`` (:meth:`pomona.io.tf.TfBuffer.latest_time`): the lookup is
  final, the same numbers as offline;
* ``at(stamp)`` — the lookup, or None when TF cannot answer it without extrapolating (the
  gate calls it for a scan that waited ``tolerance_s`` in vain: the scan is dropped, as
  offline at the end of the TF).

Dynamic samples older than ``keep_s`` before the newest are pruned, so the buffer stays
bounded on a robot that runs for hours; an edge whose samples go back by more than 1 s
against its own newest (a replay restarted) clears the dynamic tree. ``/tf_static`` and ``/tf`` share one tree (the
base → laser mount is part of the lookup), as in tf2.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pomona.tracking.poses import _yaw

RESTART_NS = 1_000_000_000  # a /tf sample this much older than its edge's newest: the stream started again


class LiveTfPoses:
    """Poses of the scan frame in ``fixed_frame`` from live TF messages (see the module docstring)."""

    def __init__(self, fixed_frame: str, tolerance_s: float = 0.2, keep_s: float = 2.0) -> None:
        from pomona.io.tf import TfBuffer

        if not fixed_frame.strip("/"):
            raise ValueError("a fixed frame name is needed (e.g. odom)")
        self.buffer = TfBuffer()  # no tolerance, no extrapolation: the offline reader's buffer
        self.frame = fixed_frame.lstrip("/")
        self.scan_frame = ""  # set from the first scan
        self.tolerance_ns = int(tolerance_s * 1e9)
        self.keep_ns = int(keep_s * 1e9)
        self.newest_ns: int | None = None
        self.rejected = 0  # transforms the tree refused (a frame changing parent, …)
        self.restarts = 0  # times an edge of /tf went back by more than RESTART_NS
        self._since_prune = 0

    def add_message(self, msg: Any, static: bool) -> int:
        """Add one ``tf2_msgs/TFMessage`` (rosbags object) from ``/tf`` or ``/tf_static``; return how many were
        taken. A transform the tree refuses is counted in ``rejected`` and raises ``ValueError`` after the rest."""
        from pomona.io.convert import transforms_from_msg
        from pomona.io.tf import TfLookupError

        taken, errors = 0, []
        transforms = transforms_from_msg(msg, static=static)
        if not static and any(tf.stamp_ns < self._edge_newest(tf.child_frame) - RESTART_NS for tf in transforms):
            # an edge went back by more than a second against its own newest sample (other publishers' stamps, e.g.
            # a localiser's future-dated map → odom, do not count): a clock reset or a replay started again
            self.clear()
            self.restarts += 1
        for tf in transforms:
            if not (np.isfinite(tf.pose.position).all() and np.isfinite(tf.pose.quaternion).all()):
                errors.append(f"{tf.parent_frame} -> {tf.child_frame} is not finite")
                continue
            try:
                self.buffer.add(tf)
            except TfLookupError as exc:
                errors.append(str(exc))
                continue
            taken += 1
            if not static:
                self.newest_ns = tf.stamp_ns if self.newest_ns is None else max(self.newest_ns, tf.stamp_ns)
        self._since_prune += taken
        if self.newest_ns is not None and self._since_prune >= 50:  # prune now and then, not per message
            self.buffer.prune(self.newest_ns - self.keep_ns)
            self._since_prune = 0
        if errors:
            self.rejected += len(errors)
            raise ValueError("TF transform dropped: " + "; ".join(errors))
        return taken

    def _edge_newest(self, child: str) -> int:
        """The newest dynamic stamp of ``child``'s edge (the buffer's; a new or static edge: no limit)."""
        span = self.buffer.time_range(child)
        return -(2**62) if span is None else span[1]

    def clear(self) -> None:
        """Forget the dynamic transforms (the stream started again); the static ones are kept."""
        self.buffer.clear_dynamic()
        self.newest_ns = None

    def ready(self, stamp_ns: int) -> bool:
        """Whether TF has samples at or after ``stamp_ns`` on every dynamic edge to the scan frame (final pose)."""
        if not self.scan_frame:
            return False
        latest = self.buffer.latest_time(self.frame, self.scan_frame)
        return latest is not None and latest >= int(stamp_ns)

    def at(self, stamp_ns: int) -> np.ndarray | None:
        """``(x, y, yaw)`` of the scan frame in the fixed frame at ``stamp_ns``, or None when TF cannot say."""
        from pomona.io.tf import TfLookupError

        if not self.scan_frame:
            return None
        try:
            m = self.buffer.lookup(self.frame, self.scan_frame, int(stamp_ns))
        except TfLookupError:
            return None
        yaw = (_yaw(np.asarray(m.quaternion)) + np.pi) % (2 * np.pi) - np.pi  # wrapped as PoseSeries.at wraps it
        return np.array([m.position[0], m.position[1], yaw])


def feed_tf(ros, tf_poses: LiveTfPoses, msg: Any, *, static: bool, then) -> None:
    """Add one ``/tf`` or ``/tf_static`` message to ``tf_poses`` and call ``then()`` (resolve what waited) even
    when a transform was refused; a ``/tf`` going back by more than 1 s (:data:`RESTART_NS`) is logged on ``ros``."""
    restarts = tf_poses.restarts
    try:
        tf_poses.add_message(msg, static=static)
    finally:
        if tf_poses.restarts != restarts:
            ros.warn("tf restart", "/tf went back more than 1 s (a clock reset or a replay started again): the "
                     "dynamic transforms start anew")
        then()
