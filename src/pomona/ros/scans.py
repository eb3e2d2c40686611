"""A node's scan input: LaserScan (+ odometry, + ``/tf_static``) → ``handle(scan, pose)``, as offline.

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
==================  =================  ===============================================================

The pose rule is the offline one (:mod:`pomona.ros.poses`); a scan that fails the
checks of :mod:`pomona.ros.checks` is dropped with a logged reason.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from pomona.io.convert import odometry_from_msg
from pomona.ros.checks import ScanIntake, invalid_fraction
from pomona.ros.node import PomonaNode
from pomona.ros.poses import LivePoses, PoseGate, TfMount
from pomona.types import LaserScan

Handler = Callable[[LaserScan, "np.ndarray | None"], None]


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
        self.poses = LivePoses(tol) if self.odom_topic else None
        self.gate = PoseGate(self.poses)
        self.tf = None
        self.skipped_no_pose = 0
        self.processed = 0
        ros.subscribe(self.scan_topic, "sensor_msgs/msg/LaserScan", self._on_scan, "sensor")
        if self.poses is not None:
            ros.subscribe(self.odom_topic, "nav_msgs/msg/Odometry", self._on_odom, "sensor")
            self._subscribe_tf_static()
            ros.node.create_timer(0.05, self._expire)

    def _subscribe_tf_static(self) -> None:
        from pomona.ros.runtime import RosUnavailable

        try:
            self.tf = TfMount()
            self.ros.subscribe("/tf_static", "tf2_msgs/msg/TFMessage", self.tf.add_message, "latched")
        except RosUnavailable:
            self.tf = None
            self.ros.log.info("tf2_msgs is not installed (no wheel on PyPI): the base → laser mount comes from "
                              "the 'mount' parameter")

    def _mount(self, od_child: str, scan_frame: str) -> np.ndarray | None:
        if not od_child or od_child.lstrip("/") == scan_frame.lstrip("/"):
            return None
        if self.tf is not None and not self.mount_param.any():
            found = self.tf.lookup(od_child, scan_frame)
            if found is not None:
                return found
        return self.mount_param if self.mount_param.any() else None

    def _on_scan(self, msg) -> None:
        scan = self.intake.take(msg)
        bad = invalid_fraction(scan)
        if bad > 0.5:
            self.ros.warn("invalid beams", f"{bad:.0%} of the beams of a scan on {self.scan_topic} are invalid "
                          "(NaN, inf or out of range); they are masked")
        self._run(self.gate.add_scan(scan, time.monotonic()))

    def _on_odom(self, msg) -> None:
        od = odometry_from_msg(msg)
        if self.poses is not None and self.intake.first is not None:
            self.poses.mount = self._mount(od.child_frame_id, self.intake.first.frame_id)
        self._run(self.gate.add_odometry(od))

    def _expire(self) -> None:
        self._run(self.gate.expire(time.monotonic()))

    def _run(self, ready) -> None:
        for scan, pose in ready:
            if self.poses is not None and pose is None:
                self.skipped_no_pose += 1
                self.ros.drop(self.scan_topic, f"no odometry pose within {self.poses.tolerance_ns * 1e-9:g} s of the scan")
                continue
            self.processed += 1
            self.handle(scan, pose)

    @property
    def frame(self) -> str:
        """The fixed frame's name ('' for a static sensor)."""
        return "" if self.poses is None else self.poses.frame
