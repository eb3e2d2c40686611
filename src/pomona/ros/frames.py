"""A node's RGB-D input: colour + aligned depth + CameraInfo (+ odometry or ``/tf``) → ``handle(frame, pose)``, as offline.

The live side of :mod:`pomona.follow.rgbd.replay` (seed 001's RealSense, §2.2.1).
Parameters (declared on the node):

==================  ==========================================  ======================================================
``color_topic``     ``camera/color/image_raw``                  sensor_msgs/Image, rgb8 or bgr8
``depth_topic``     ``camera/aligned_depth_to_color/image_raw`` sensor_msgs/Image aligned to colour, 32FC1 m or 16UC1 mm
``info_topic``      ``camera/color/camera_info``                the colour stream's CameraInfo (intrinsics)
``image_qos``       ``sensor``                                  ``sensor`` (best effort, as drivers publish) or
                                                                ``reliable``
``pair_tolerance``  ``0.01``                                    s: a colour and a depth image this close are one frame
``camera_mount``    ``[0, 0, 0, 0, 0, 0]``                      ``camera_link`` in ``base_frame``: x, y, z (m), roll,
                                                                pitch, yaw (deg); all zero = from ``/tf_static``
                                                                (``base_frame`` → the CameraInfo's frame)
``base_frame``      ``base_link``                               the robot frame the follower works in
``odom_topic``      ``""``                                      nav_msgs/Odometry of ``base_frame`` ('' = static robot)
``fixed_frame``     ``""``                                      instead: ``base_frame`` looked up in ``/tf``
``odom_tolerance``  ``0.2``                                     s; a frame this far outside the odometry has no pose
==================  ==========================================  ======================================================

Colour and depth are paired by :class:`~pomona.follow.rgbd.pairing.FramePairer` (the
offline replay's object), then wait for their pose in :class:`~pomona.ros.poses.PoseGate`
(the lidar nodes' rule). ``handle(camera, frame, pose, arrived_ns)`` gets the
:class:`~pomona.follow.rgbd.camera.CameraModel` (built from the first CameraInfo and the
mount), the frame, ``base_frame``'s pose and the arrival of the frame's second half on the
node's clock. A frame before the camera is known, or without a pose, is dropped with a
logged reason; so is an image that fails to convert, and an exception in ``handle``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pomona.follow.rgbd.pairing import FramePairer, depth_metres, rgb_array
from pomona.ros.node import PomonaNode
from pomona.ros.params import vector_param
from pomona.ros.poses import LivePoses, PoseGate, checked_odometry, static_tf
from pomona.ros.tf_poses import LiveTfPoses, feed_tf

IMAGE = "sensor_msgs/msg/Image"


class RgbdInput:
    """Subscriptions, pairing, camera model and pose gating for one RGB-D camera (see the module docstring)."""

    def __init__(self, ros: PomonaNode, handle: Callable, on_camera: Callable | None = None) -> None:
        self.ros, self.handle, self.on_camera = ros, handle, on_camera
        p = ros.param
        self.color_topic = p("color_topic", "camera/color/image_raw", "colour sensor_msgs/Image (rgb8, bgr8)")
        self.depth_topic = p("depth_topic", "camera/aligned_depth_to_color/image_raw",
                             "depth sensor_msgs/Image aligned to colour (32FC1 m, 16UC1 mm)")
        self.info_topic = p("info_topic", "camera/color/camera_info", "the colour stream's sensor_msgs/CameraInfo")
        image_qos = p("image_qos", "sensor", "QoS of the image subscriptions: sensor (best effort) or reliable")
        if image_qos not in ("sensor", "reliable"):
            raise ValueError(f"parameter image_qos must be sensor or reliable, not {image_qos!r}")
        tol = float(p("pair_tolerance", 0.01, "s: a colour and a depth image this close in stamp are one frame"))
        self.pairer = FramePairer(int(round(tol * 1e9)))
        mount = vector_param(p("camera_mount", [0.0] * 6, "camera_link in base_frame: x, y, z (m), roll, pitch, yaw "
                               "(deg); all zero = from /tf_static"), "camera_mount", "x, y, z, roll, pitch, yaw", 6)
        self.mount = mount if mount.any() else None
        self.base_frame = p("base_frame", "base_link", "the robot frame the follower works in").lstrip("/")
        odom = p("odom_topic", "", "nav_msgs/Odometry of base_frame ('' = static robot)")
        fixed = p("fixed_frame", "", "instead of odometry: base_frame's pose in this frame from /tf + /tf_static")
        tolerance = float(p("odom_tolerance", 0.2, "s: frames further outside the odometry have no pose"))
        if odom and fixed:
            raise ValueError(f"give odom_topic ({odom!r}) or fixed_frame ({fixed!r}), not both")
        self.tf_poses = LiveTfPoses(fixed, tolerance) if fixed else None
        if self.tf_poses is not None:
            self.tf_poses.scan_frame = self.base_frame
        self.poses = self.tf_poses or (LivePoses(tolerance) if odom else None)
        self.gate = PoseGate(self.poses)
        self.camera = None
        self._info = None
        self.tf = None  # /tf_static without /tf: the camera mount and the odometry's child → base_frame
        self._mount_key: tuple | None = None
        self.processed = 0
        ros.subscribe(self.color_topic, IMAGE, self._on_colour, image_qos)
        ros.subscribe(self.depth_topic, IMAGE, self._on_depth, image_qos)
        ros.subscribe(self.info_topic, "sensor_msgs/msg/CameraInfo", self._on_info, image_qos)
        if self.tf_poses is not None:  # needs tf2_msgs (pomona ros build-tf2): RosUnavailable names it
            ros.subscribe("/tf", "tf2_msgs/msg/TFMessage", self._on_tf, "tf")
            ros.subscribe("/tf_static", "tf2_msgs/msg/TFMessage", self._on_tf_static, "latched")
        else:
            if self.mount is None or self.poses is not None:  # the camera mount, the odometry child's mount
                self.tf = static_tf(ros, self._on_mount_tf, without="the odometry's child frame is taken as base_frame",
                                    required="give the camera mount with the camera_mount parameter"
                                    if self.mount is None else "")
            if self.poses is not None:
                ros.subscribe(odom, "nav_msgs/msg/Odometry", self._on_odom, "sensor")
        if self.poses is not None:
            ros.timer(0.05, self._expire)

    # -- the camera model ---------------------------------------------------------------------------
    def _on_info(self, msg) -> None:
        if self._info is None:
            from pomona.follow.rgbd.camera import CameraModel

            CameraModel.from_camera_info(msg)  # an invalid CameraInfo raises here (dropped, logged), not later
            self._info = msg
            self._resolve_camera()

    def _on_mount_tf(self) -> None:
        self._resolve_camera()
        self._update_odom_mount(self._mount_key[0] if self._mount_key else "")

    def _mount_pose(self, frame: str):
        if self.tf_poses is not None:
            try:
                return self.tf_poses.buffer.lookup(self.base_frame, frame)
            except Exception:  # noqa: BLE001 — not (yet) in the tree
                return None
        return None if self.tf is None else self.tf.lookup_pose(self.base_frame, frame)

    def _resolve_camera(self) -> None:
        """Build the camera model once the CameraInfo and the mount are both known."""
        from pomona.follow.rgbd.camera import CameraModel

        if self.camera is not None or self._info is None:
            return
        if self.mount is not None:
            self.camera = CameraModel.from_camera_info(self._info, self.mount[:3], self.mount[3:])
        else:
            m = self._mount_pose(str(self._info.header.frame_id).lstrip("/"))
            if m is None:
                return
            self.camera = CameraModel.from_camera_info_posed(self._info, m.position, m.quaternion)
        c = self.camera.config
        self.ros.log.info(f"camera {c.width}×{c.height}, fx {c.fx:.1f}, mount xyz {np.round(c.xyz, 3).tolist()} "
                          f"rpy {np.round(c.rpy_deg, 2).tolist()} deg in {self.base_frame}")
        if self.on_camera is not None:
            self.on_camera(self.camera)

    # -- images ---------------------------------------------------------------------------------------
    def _on_colour(self, msg) -> None:
        from pomona.io.images import image_from_msg

        img = image_from_msg(msg)
        self._frames(self.pairer.add_colour(img.stamp_ns, rgb_array(img)))

    def _on_depth(self, msg) -> None:
        from pomona.io.images import image_from_msg

        img = image_from_msg(msg)
        self._frames(self.pairer.add_depth(img.stamp_ns, depth_metres(img)))

    def _frames(self, frames) -> None:
        now = self.ros.now_ns() * 1e-9
        for frame in frames:
            if self.camera is None:
                why = "no CameraInfo yet" if self._info is None else \
                    f"no camera mount {self.base_frame} -> {self._info.header.frame_id} yet (/tf_static or camera_mount)"
                self.ros.drop(self.color_topic, f"a frame before the camera is known: {why}")
                continue
            self._run(self.gate.add_scan(frame, now))

    # -- poses ----------------------------------------------------------------------------------------
    def _on_odom(self, msg) -> None:
        od = checked_odometry(msg, self.poses, self.ros.log)
        self._update_odom_mount(od.child_frame_id)
        self._run(self.gate.add_odometry(od))

    def _update_odom_mount(self, child: str) -> None:
        """The odometry's child → ``base_frame`` from ``/tf_static``, as offline
        (:func:`~pomona.tracking.poses.odometry_poses`): none when the child is ``base_frame`` or TF lacks it."""
        if self.poses is None or self.tf_poses is not None:
            return
        key = (child, None if self.tf is None else self.tf.version)
        if key == self._mount_key:
            return
        self._mount_key = key
        same = not child or child.lstrip("/") == self.base_frame
        self.poses.mount = None if same or self.tf is None else self.tf.lookup(child.lstrip("/"), self.base_frame)

    def _on_tf(self, msg) -> None:
        feed_tf(self.ros, self.tf_poses, msg, static=False, then=lambda: self._run(self.gate.resolve()))

    def _on_tf_static(self, msg) -> None:
        def then() -> None:
            self._resolve_camera()
            self._run(self.gate.resolve())

        feed_tf(self.ros, self.tf_poses, msg, static=True, then=then)

    def _expire(self) -> None:
        self._run(self.gate.expire(self.ros.now_ns() * 1e-9))

    def _run(self, ready) -> None:
        for frame, pose, arrived_s in ready:
            if self.poses is not None and pose is None:
                self.ros.drop(self.color_topic, f"no pose of {self.base_frame} within "
                              f"{self.poses.tolerance_ns * 1e-9:g} s of the frame")
                continue
            self.processed += 1
            try:
                self.handle(self.camera, frame, pose, int(round(arrived_s * 1e9)))
            except Exception as exc:  # noqa: BLE001 — one frame's failure must not lose the others or the node
                self.ros.drop(self.color_topic, f"{type(exc).__name__}: {exc}")
