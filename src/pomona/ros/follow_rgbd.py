"""``pomona ros follow-rgbd``: follow the worker with an RGB-D camera — seed 001's path on the same supervisor.

The node runs :class:`~pomona.follow.rgbd.follower.RgbdFollower` — the object ``pomona
follow replay --sensor rgbd`` runs over a recording: ``on_frame(frame, base_pose,
received)`` per colour + depth pair (:mod:`pomona.ros.frames`), with the pair's arrival
on the node's clock as the receive time (under ``use_sim_time`` the replayed ``/clock``,
which makes a replay through the node equal the offline replay), and ``tick(now)`` from
a timer at ``control_rate`` (50 Hz). As on the lidar node (:mod:`pomona.ros.follow`),
the timer publishes the command in force every period, so **zero velocity goes out
when no frame arrived for more than 200 ms**, and before the camera is known; a frame
older than ``config.max_frame_age_s`` (0.2 s) at its arrival is not acted on (fail-safe).

Outputs: the lidar node's topics (``cmd_vel``, ``follow/target`` — here in
``base_frame`` —, ``follow/state``, ``follow/transitions``). Parameters: the RGB-D
input's (:mod:`pomona.ros.frames`), ``control_rate``, ``init_box`` (``[x, y, w, h]``
px: lock on this box in the first frame; all zero = the nearest person the detector
finds 1–3 m ahead), ``gallery`` (a ReID gallery file, ``pomona follow gallery …``) with
``person`` (its id of the worker), ``config_file`` and the
:class:`~pomona.follow.rgbd.config.RgbdFollowConfig` under ``config.``.
"""

from __future__ import annotations

import numpy as np

from pomona.follow.rgbd.frame import RgbdFrame
from pomona.ros.follow import FollowOutputs, control_rate
from pomona.ros.frames import RgbdInput
from pomona.ros.node import PomonaNode
from pomona.ros.params import vector_param

NAME = "pomona_follow_rgbd"


class RgbdFollowNode(FollowOutputs):
    """The RGB-D following node (see the module docstring)."""

    def __init__(self, *, config_file: str = "", overrides: list[str] | None = None) -> None:
        from pomona.follow.rgbd.config import RgbdFollowConfig

        self.ros = ros = PomonaNode(NAME)
        rate = control_rate(ros)
        box = vector_param(ros.param("init_box", [0.0] * 4, "x, y, w, h (px) of the worker in the first frame; all "
                                     "zero = the nearest person 1–3 m ahead"), "init_box", "x, y, w, h", 4)
        gallery = ros.param("gallery", "", "a ReID gallery file to verify the worker against ('' = learn online)")
        person = ros.param("person", "", "the gallery id of the worker to follow")
        config_file = ros.param("config_file", config_file, "a Pomona YAML of RgbdFollowConfig ('' = none)")
        self.config = ros.load_config(RgbdFollowConfig(), config_file=config_file, overrides=overrides)
        self.init_box = None
        if box.any():
            from pomona.follow.rgbd.box import Box

            self.init_box = Box(*box)
        else:
            self.config.lock.acquire = True
        self.kwargs = self._gallery(gallery, person)
        self.follower = None  # in force once built and started (zero is sent until then)
        self._built = None  # built when the camera is known (its model, the detector's focal lengths)
        self._add_outputs()
        self.input = RgbdInput(ros, self.on_frame, on_camera=self.on_camera)
        self._warn_if_static(self.input.poses)
        ros.timer(1.0 / rate, self.on_timer, on_error=self.fail_safe)
        ros.log.info(f"following on {self.input.color_topic} + {self.input.depth_topic}; cmd_vel at {rate:g} Hz; "
                     + ("lock on the given box" if self.init_box else "lock on the nearest person 1-3 m ahead"))

    def _gallery(self, path: str, person: str) -> dict:
        from pomona.errors import ConfigError
        from pomona.follow.rgbd.factory import gallery_arguments

        try:
            return gallery_arguments(self.config, path, person, names=("parameter gallery", "parameter person"),
                                     reid="config.reid.enabled")
        except ConfigError as exc:
            raise ValueError(str(exc)) from None

    def on_camera(self, camera) -> None:
        """The camera is known (first CameraInfo and the mount): build the follower now, not on the first frame."""
        from pomona.follow.rgbd.follower import RgbdFollower

        self._built = RgbdFollower(camera, self.config, **self.kwargs)

    def on_frame(self, camera, frame: RgbdFrame, pose: np.ndarray | None, arrived_ns: int) -> None:
        """Run the follower on one frame (received at ``arrived_ns``, node clock); publish command, target, state.

        With ``init_box`` the lock starts on the first frame; if that fails (a box outside the image) the frame is
        dropped with the reason and the next frame tries again.
        """
        if self.follower is None:
            if self._built is None:
                self.on_camera(camera)
            if self.init_box is not None:
                self._built.start(frame, self.init_box)
            self.follower = self._built
        self.follower.tick(arrived_ns)
        rstep = self.ros.pipeline(self.follower.on_frame, frame, pose, arrived_ns)
        self._publish_step(rstep.step, frame.stamp_ns, self.input.base_frame)
