"""The MCAP of a closed-loop following run: sensors, ground truth, commands and supervisor states.

==================  ==============================  ==========================================
topic               type                            content
==================  ==============================  ==========================================
``/scan``           sensor_msgs/msg/LaserScan       the lidar as cast (before any fault)
``/odom``, ``/tf``  nav_msgs/msg/Odometry, TF       wheel odometry at the control rate
``/tf_static``      tf2_msgs/msg/TFMessage          ``base_link`` → ``laser``
``/truth/pose``     geometry_msgs/msg/PoseStamped   true ``base_link`` pose in ``map``
``/truth/people``   pomona_msgs/msg/PeopleTruth     walkers (see :mod:`pomona.sim.recorder`)
``/truth/world``    pomona_msgs/msg/WorldTruth      trees and objects, once
``/cmd_vel``        geometry_msgs/msg/Twist         the command sent, every control tick
``/follow/state``   std_msgs/msg/String             the supervisor state after each scan
``/follow/target``  geometry_msgs/msg/PointStamped  the locked target (laser frame), when locked
==================  ==============================  ==========================================

A camera run (``pomona follow sim --sensor rgbd --out``) has no ``/scan`` or
``/truth/people``; it has the camera's ``/NAME/color/image_raw`` (rgb8),
``/NAME/depth/image_raw`` (32FC1, metres, aligned to colour) and
``/NAME/color/camera_info`` (:mod:`pomona.sim.camera_stream`), each frame logged at
its arrival (stamp + latency), ``base_link`` → ``NAME_optical_frame`` on
``/tf_static``, and the target in ``base_link``.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from pomona.geometry import matrix_to_quat, quat_from_euler
from pomona.io import to_ros
from pomona.io.typestore import get_typestore
from pomona.io.writer import BagWriter
from pomona.sim.recorder import people_msg, world_msg
from pomona.types import Odometry, Pose3D, Transform

TOPICS = {
    "/scan": "sensor_msgs/msg/LaserScan",
    "/odom": "nav_msgs/msg/Odometry",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/truth/pose": "geometry_msgs/msg/PoseStamped",
    "/truth/people": "pomona_msgs/msg/PeopleTruth",
    "/truth/world": "pomona_msgs/msg/WorldTruth",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/follow/state": "std_msgs/msg/String",
    "/follow/target": "geometry_msgs/msg/PointStamped",
}


class FollowBag:
    """Writes one run's topics as it goes; :meth:`close` keeps the bag, :meth:`abort` removes it."""

    def __init__(self, sim, out: str | Path, overwrite: bool = False, camera=None) -> None:
        self.sim = sim
        self.ns0 = int(sim.scn.start_time_s) * 1_000_000_000
        self.frame = sim.scn.lidar.frame_id
        self.camera = camera
        self.bag = BagWriter(out, overwrite=overwrite).open()
        topics = dict(TOPICS)
        if camera is not None:
            from pomona.sim.camera import intrinsics
            from pomona.sim.camera_stream import camera_topics

            del topics["/scan"], topics["/truth/people"]
            topics.update(camera_topics(camera))
            self.K = intrinsics(camera)
        for topic, msgtype in topics.items():
            self.bag.add_topic(topic, msgtype, latched=topic in ("/tf_static", "/truth/world"))
        mount = Pose3D(sim.mount_t, matrix_to_quat(sim.mount_r))
        static = [Transform(self.ns0, "base_link", self.frame, mount, static=True)]
        if camera is not None:
            from pomona.sim.camera_stream import camera_static_transform

            static.append(camera_static_transform(camera, self.ns0))
        self.bag.write("/tf_static", self.ns0, to_ros.tf_message(static))
        self.bag.write("/truth/world", self.ns0, world_msg(sim, self.ns0))
        self.types = get_typestore().types

    def _ns(self, t: float) -> int:
        return self.ns0 + int(round(t * 1e9))

    def tick(self, t: float, cmd) -> None:
        """One control tick at ``t`` (s): command, odometry, TF and the true pose."""
        tr, T = self.sim.traj, self.types
        stamp = self._ns(t)
        k = int(np.clip(np.searchsorted(tr.t, t), 0, tr.n - 1))
        ox, oy, oyaw = tr.odom_xyyaw[k]
        pose = Pose3D(np.array([ox, oy, 0.0]), quat_from_euler(0, 0, oyaw))
        vm, wm = tr.odom_vw[k]
        self.bag.write("/odom", stamp, to_ros.odometry_msg(Odometry(stamp, "odom", "base_link", pose, [vm, 0, 0], [0, 0, wm])))
        self.bag.write("/tf", stamp, to_ros.tf_message([Transform(stamp, "odom", "base_link", pose)]))
        self.bag.write("/truth/pose", stamp, to_ros.pose_stamped_msg(stamp, "map", Pose3D(tr.position[k], tr.quat[k])))
        twist = T["geometry_msgs/msg/Twist"](linear=to_ros.vector3_msg([cmd.v, 0.0, 0.0]),
                                             angular=to_ros.vector3_msg([0.0, 0.0, cmd.w]))
        self.bag.write("/cmd_vel", stamp, twist)

    def scan(self, scan, raw, people: list[dict], step, *, t0: float, t_arrive: float) -> None:
        """One scan: the scan, the people's truth, and the follower's state and target (if it saw the scan)."""
        T = self.types
        log = self._ns(t_arrive)
        self.bag.write("/scan", log, to_ros.laserscan_msg(scan))
        self.bag.write("/truth/people", log, people_msg(people, scan.stamp_ns, self.frame))
        if step is None:
            return
        self.bag.write("/follow/state", log, T["std_msgs/msg/String"](data=step.state.value))
        if step.target_xy is not None:
            point = to_ros.point_msg([float(step.target_xy[0]), float(step.target_xy[1]), 0.0])
            self.bag.write("/follow/target", log, T["geometry_msgs/msg/PointStamped"](
                header=to_ros.header_msg(scan.stamp_ns, self.frame), point=point))

    def camera_frame(self, stamp_ns: int, rgb, depth, step, *, t_arrive: float) -> None:
        """One camera frame (logged at its arrival) and, if the follower saw it, its state and target (base_link)."""
        from pomona.sim.camera_stream import write_camera_frame

        log = self._ns(t_arrive)
        write_camera_frame(self.bag, self.camera, self.K, log, stamp_ns, rgb, depth)
        if step is None:
            return
        self.bag.write("/follow/state", log, self.types["std_msgs/msg/String"](data=step.state.value))
        if step.target_xy is not None:
            point = to_ros.point_msg([float(step.target_xy[0]), float(step.target_xy[1]), 0.0])
            self.bag.write("/follow/target", log, self.types["geometry_msgs/msg/PointStamped"](
                header=to_ros.header_msg(stamp_ns, "base_link"), point=point))

    def close(self) -> Path:
        """Finish the bag."""
        return self.bag.close()

    def abort(self) -> None:
        """Remove the partial bag."""
        self.bag.abort()


@contextmanager
def kept_bag(sim, out: str | Path | None, overwrite: bool = False, camera=None) -> Iterator[FollowBag | None]:
    """A run's :class:`FollowBag` (None without ``out``): closed at the end and after Ctrl-C (a valid, shorter bag
    of what was simulated), removed when the run fails."""
    bag = FollowBag(sim, out, overwrite, camera=camera) if out is not None else None
    try:
        yield bag
    except KeyboardInterrupt:
        if bag is not None:
            bag.close()
        raise
    except BaseException:
        if bag is not None:
            bag.abort()
        raise
    if bag is not None:
        bag.close()
