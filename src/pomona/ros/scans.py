"""A node's scan input: LaserScan (+ odometry and ``/tf_static``, or ``/tf``) → ``handle(scan, pose)``, as offline.

Parameters (declared on the node):

==================  =================  ===============================================================
``scan_topic``      ``scan``           sensor_msgs/LaserScan, sensor-data QoS
``scan_frame``      ``""``             the expected ``header.frame_id`` ("" = the first scan's)
``odom_topic``      ``""``             nav_msgs/Odometry: work in its frame (``odom``); "" = static sensor
``odom_tolerance``  ``0.2``            s; a scan this far outside the odometry has no pose (skipped)
``base_frame``      ``base_link``      the odometry's child frame, for the mount lookup
``mount``           ``[0, 0, 0]``      base → laser ``x, y, yaw`` (m, rad) when the odometry's child
                                       frame is not the scan frame; ``/tf_static`` replaces an
                                       all-zero mount where ``tf2_msgs`` is installed
``fixed_frame``     ``""``             instead of odometry: the scan frame's pose in this frame
                                       (``odom``) from ``/tf`` + ``/tf_static``, as ``--fixed-frame``
                                       offline (:mod:`pomona.ros.tf_poses`); a scan waits up to
                                       ``odom_tolerance`` for the transforms after its stamp
==================  =================  ===============================================================

The pose rule is the offline one (:mod:`pomona.ros.poses`); a scan that fails the
checks of :mod:`pomona.ros.checks` is dropped with a logged reason, and so is odometry
with a non-finite pose or stamp. ``handle(scan, pose, arrived_ns)`` gets the scan's
arrival on the node's clock (ROS time), also when the scan waited for its odometry:
the follow node's stale-input rule goes by it. An exception in ``handle`` drops that
scan (logged), never the node.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pomona.ros.checks import ScanIntake, invalid_fraction
from pomona.ros.node import PomonaNode
from pomona.ros.poses import LivePoses, PoseGate, checked_odometry, static_tf
from pomona.ros.tf_poses import LiveTfPoses, feed_tf
from pomona.types import LaserScan

Handler = Callable[[LaserScan, "np.ndarray | None", int], None]  # scan, pose, arrival (node clock, ns)


class ScanInput:
    """Subscriptions and pose gating for one scan stream (see the module docstring)."""

    def __init__(self, ros: PomonaNode, handle: Handler, *, default_odom: str = "") -> None:
        self.ros, self.handle = ros, handle
        p = ros.param
        self.scan_topic = p("scan_topic", "scan", "sensor_msgs/LaserScan input (sensor-data QoS)")
        self.intake = ScanIntake(p("scan_frame", "", "expected header.frame_id ('' = the first scan's)"))
        self.odom_topic = p("odom_topic", default_odom, "nav_msgs/Odometry: work in its frame ('' = static sensor)")
        tol = float(p("odom_tolerance", 0.2, "s: scans further outside the odometry have no pose"))
        self.base_frame = p("base_frame", "base_link", "the odometry's child frame (for the base → laser mount)")
        mount = np.asarray(p("mount", [0.0, 0.0, 0.0], "base → laser x, y, yaw (m, rad)"), float).reshape(-1)
        if mount.shape != (3,) or not np.isfinite(mount).all():
            raise ValueError(f"parameter mount must be three finite numbers x, y, yaw, got {mount.tolist()}")
        self.mount_param = mount
        fixed = p("fixed_frame", "", "work in this frame, the scan frame looked up in /tf + /tf_static "
                  "(like --fixed-frame offline; '' = odometry or a static sensor)")
        if fixed and self.odom_topic:
            raise ValueError(f"give odom_topic ({self.odom_topic!r}) or fixed_frame ({fixed!r}), not both")
        if fixed and mount.any():
            raise ValueError("with fixed_frame the base → laser mount comes from /tf_static: leave mount unset")
        self.tf_poses = LiveTfPoses(fixed, tol) if fixed else None
        self.poses = self.tf_poses or (LivePoses(tol) if self.odom_topic else None)
        self.gate = PoseGate(self.poses)
        self.tf = None
        self._child = ""  # the odometry's child frame (base_frame when it gives none)
        self._mount_key: tuple | None = None  # what the mount was last derived from
        self.processed = 0
        ros.subscribe(self.scan_topic, "sensor_msgs/msg/LaserScan", self._on_scan, "sensor")
        if self.tf_poses is not None:  # needs tf2_msgs (pomona ros build-tf2): RosUnavailable names it
            ros.subscribe("/tf", "tf2_msgs/msg/TFMessage", self._on_tf, "tf")
            ros.subscribe("/tf_static", "tf2_msgs/msg/TFMessage", self._on_tf_static, "latched")
            ros.timer(0.05, self._expire)
        elif self.poses is not None:
            ros.subscribe(self.odom_topic, "nav_msgs/msg/Odometry", self._on_odom, "sensor")
            self.tf = static_tf(ros, without="the base → laser mount comes from the 'mount' parameter")
            ros.timer(0.05, self._expire)

    def _mount(self, od_child: str, scan_frame: str) -> np.ndarray | None:
        """base → laser ``(x, y, yaw)`` as offline: none when the odometry's child is the scan frame itself."""
        od_child = od_child or self.base_frame
        if od_child.lstrip("/") == scan_frame.lstrip("/"):
            return None
        if self.tf is not None and not self.mount_param.any():
            found = self.tf.lookup(od_child, scan_frame)
            if found is not None:
                return found
        return self.mount_param if self.mount_param.any() else None

    def _on_tf(self, msg) -> None:
        feed_tf(self.ros, self.tf_poses, msg, static=False, then=lambda: self._run(self.gate.resolve()))

    def _on_tf_static(self, msg) -> None:
        feed_tf(self.ros, self.tf_poses, msg, static=True, then=lambda: self._run(self.gate.resolve()))

    def _on_scan(self, msg) -> None:
        scan = self.intake.take(msg)
        if self.tf_poses is not None and not self.tf_poses.scan_frame:
            self.tf_poses.scan_frame = self.intake.first.frame_id
        bad = invalid_fraction(scan)
        if bad > 0.5:
            self.ros.warn("invalid beams", f"{bad:.0%} of the beams of a scan on {self.scan_topic} are invalid "
                          "(NaN, inf or out of range); they are masked")
        self._update_mount()
        self._run(self.gate.add_scan(scan, self.ros.now_ns() * 1e-9))

    def _on_odom(self, msg) -> None:
        od = checked_odometry(msg, self.poses, self.ros.log)
        self._child = od.child_frame_id
        self._update_mount()
        self._run(self.gate.add_odometry(od))

    def _update_mount(self) -> None:
        """Derive the mount once both the first scan and an odometry message (its child frame) are known, and again
        only when what it depends on changes (the child frame, a new ``/tf_static``), not on every message."""
        if self.tf_poses is not None:  # the TF lookup includes the mount
            return
        if self.poses is None or self.intake.first is None or not (self._child or self.poses.newest_ns is not None):
            return
        key = (self._child, self.intake.first.frame_id, None if self.tf is None else self.tf.version)
        if key != self._mount_key:
            self._mount_key = key
            self.poses.mount = self._mount(self._child, self.intake.first.frame_id)

    def _expire(self) -> None:
        self._run(self.gate.expire(self.ros.now_ns() * 1e-9))

    def _run(self, ready) -> None:
        for scan, pose, arrived_s in ready:
            if self.poses is not None and pose is None:
                self.ros.drop(self.scan_topic, self._no_pose_reason(scan))
                continue
            self.processed += 1
            try:
                self.handle(scan, pose, int(round(arrived_s * 1e9)))
            except Exception as exc:  # noqa: BLE001 — one scan's failure must not lose the others or the node
                self.ros.drop(self.scan_topic, f"{type(exc).__name__}: {exc}")

    def _no_pose_reason(self, scan) -> str:
        if self.tf_poses is None:
            return f"no odometry pose within {self.poses.tolerance_ns * 1e-9:g} s of the scan"
        return (f"no TF {self.tf_poses.frame} -> {scan.frame_id} at the scan's stamp (waited "
                f"{self.tf_poses.tolerance_ns * 1e-9:g} s; TF known for: {', '.join(self.tf_poses.buffer.frames()) or 'no frame'})")

    @property
    def frame(self) -> str:
        """The fixed frame's name ('' for a static sensor)."""
        return "" if self.poses is None else self.poses.frame
