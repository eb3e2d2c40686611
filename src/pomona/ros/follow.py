"""``pomona ros follow``: follow the locked worker — target, supervisor and ``cmd_vel`` (seeds 000 and 001).

The node runs :class:`~pomona.follow.follower.Follower` — the object ``pomona follow
replay`` runs over a recording: ``on_scan(scan, pose, received)`` per scan, with
the scan's arrival on the node's clock (ROS time; under ``use_sim_time`` the replayed
``/clock``, which makes a replay through the node equal ``pomona follow replay``) as the
receive time, and ``tick(now)`` from a timer at
``control_rate`` (50 Hz). The timer publishes the command in force on ``cmd_vel``
every period, so **zero velocity goes out when no scan arrived for more than
200 ms** (``config.supervisor.stale_after_s``), even though no scan arrives to
trigger it. A non-finite command is never sent (zero instead), and a failing tick sends
zero. The base should still have its own ``cmd_vel`` timeout: if this process dies,
nothing more is sent.

=====================  ==============================  =================================================
topic                  type                            content
=====================  ==============================  =================================================
``cmd_vel``            geometry_msgs/Twist             the command, after each scan and every timer tick
``follow/target``      geometry_msgs/PointStamped      the locked target (scan frame), when there is one
``follow/state``       std_msgs/String                 the supervisor state, after each scan and on change
``follow/transitions`` std_msgs/String                 ``old -> new: reason`` for every transition
=====================  ==============================  =================================================

Parameters: ``model`` (default ``torso``), ``threshold``, ``control_rate`` (Hz), the scan input's (:mod:`pomona.ros.scans`) and
the :class:`~pomona.follow.config.FollowConfig` under ``config.`` (``config.target.target_id``:
lock on that track id instead of the nearest person ahead).
"""

from __future__ import annotations

import math

import numpy as np

from pomona.ros.node import PomonaNode
from pomona.ros.scans import ScanInput
from pomona.types import LaserScan

NAME = "pomona_follow"
TOPICS = {"/cmd_vel": "geometry_msgs/msg/Twist", "/follow/target": "geometry_msgs/msg/PointStamped",
          "/follow/state": "std_msgs/msg/String", "/follow/transitions": "std_msgs/msg/String"}


class FollowOutputs:
    """What both following nodes publish (``cmd_vel``, target, state, transitions) from ``self.follower``.

    A subclass sets ``self.ros`` (:class:`PomonaNode`) and ``self.follower`` (an object with ``tick``, ``command`` and
    ``supervisor``: :class:`~pomona.follow.follower.Follower` or
    :class:`~pomona.follow.rgbd.follower.RgbdFollower`; None while it cannot be built yet: zero is sent then).
    """

    ros: PomonaNode
    follower: object | None
    _state = None

    def _add_outputs(self) -> None:
        for topic, msgtype in TOPICS.items():
            self.ros.add_topic(topic, msgtype)

    def _warn_if_static(self, poses) -> None:
        """Without odometry or TF poses the robot is taken as static: say so, as a robot that drives needs one."""
        if poses is None:
            self.ros.log.warning("neither odom_topic nor fixed_frame is set: the robot is taken as static, so the "
                                 "target's path is kept in a frame that moves with it — set one on a robot that drives")

    def on_timer(self) -> None:
        """The control tick: the command in force (zero once the input is stale, or before there is a follower)."""
        from pomona.follow.states import STOPPED

        if self.follower is None:
            self._publish_command(STOPPED)
            return
        self._publish_command(self.follower.tick(self.ros.now_ns()))
        self._publish_state(force=False)

    def fail_safe(self) -> None:
        """Zero velocity after a failure in the control tick (:meth:`PomonaNode.timer`'s ``on_error``)."""
        from pomona.follow.states import STOPPED

        if self.follower is not None:
            self.follower.command = STOPPED
        self._publish_command(STOPPED)

    def _publish_step(self, step, stamp_ns: int, frame_id: str) -> None:
        """After a frame or scan: the command, the target (in ``frame_id``) if there is one, the state."""
        from pomona.viz.scene_msgs import target_point

        self._publish_command(step.command)
        if step.target_xy is not None:
            self.ros.write("/follow/target", stamp_ns, target_point(
                max(stamp_ns, 0), frame_id, float(step.target_xy[0]), float(step.target_xy[1])))
        self._publish_state(force=True)

    def _publish_command(self, cmd) -> None:
        from pomona.io import to_ros

        v, w = float(cmd.v), float(cmd.w)
        if not (math.isfinite(v) and math.isfinite(w)):  # never send a non-finite command: stop instead
            self.ros.warn("non-finite command", f"the follower gave a non-finite command (v {v}, w {w}): sending zero")
            v = w = 0.0
        self.ros.write("/cmd_vel", 0, to_ros.twist_msg(v, w))

    def _publish_state(self, force: bool) -> None:
        from pomona.viz.scene_msgs import state_string

        if self.follower is None:
            return
        sup = self.follower.supervisor
        for tr in sup.transitions:
            self.ros.write("/follow/transitions", 0, state_string(f"{tr.old.value} -> {tr.new.value}: {tr.reason}"))
            self.ros.log.info(f"{tr.old.value} -> {tr.new.value}: {tr.reason}")
        del sup.transitions[:]  # published and logged: a node running for days keeps none
        if force or sup.state is not self._state:
            self._state = sup.state
            self.ros.write("/follow/state", 0, state_string(sup.state.value))

    def close(self) -> None:
        """Publish a last zero command (the node is stopping)."""
        from pomona.follow.states import STOPPED

        try:
            self._publish_command(STOPPED)
            acked = self.ros.flush("/cmd_vel")  # reliable: delivered before the publisher goes
            self.ros.log.info("stopping: sent a zero cmd_vel" + ("" if acked else " (not acknowledged within 0.5 s)"))
        except Exception as exc:  # noqa: BLE001 — the context may be gone when the node is used without run_node
            self.ros.log.warning(f"could not send the last zero cmd_vel ({exc})")


class FollowNode(FollowOutputs):
    """The following node on a 2D lidar (see the module docstring)."""

    def __init__(self, *, model: str = "torso", config_file: str = "", overrides: list[str] | None = None) -> None:
        from pomona.follow.config import FollowConfig
        from pomona.follow.follower import Follower

        self.ros = ros = PomonaNode(NAME)
        model = ros.param("model", model, "person model file, or a shipped model: torso, legs")
        threshold = float(ros.param("threshold", math.nan, "detection threshold (NaN: the model's)"))
        rate = control_rate(ros)
        config_file = ros.param("config_file", config_file, "a Pomona YAML of FollowConfig ('' = none)")
        cfg = ros.load_config(FollowConfig(), config_file=config_file, overrides=overrides)
        self.follower = Follower(model, cfg, threshold=None if math.isnan(threshold) else threshold)
        self._add_outputs()
        self.input = ScanInput(ros, self.on_scan)
        self._warn_if_static(self.input.poses)
        ros.timer(1.0 / rate, self.on_timer, on_error=self.fail_safe)
        ros.log.info(f"following on {self.input.scan_topic} with model {model!r}; cmd_vel at {rate:g} Hz")

    def on_scan(self, scan: LaserScan, pose: np.ndarray | None, arrived_ns: int) -> None:
        """Run the follower on one scan (received at ``arrived_ns``, node clock); publish command, target, state."""
        self.follower.tick(arrived_ns)
        step = self.ros.pipeline(self.follower.on_scan, scan, pose, arrived_ns)
        self._publish_step(step, scan.stamp_ns, scan.frame_id)


def control_rate(ros: PomonaNode) -> float:
    """The ``control_rate`` parameter (Hz, > 0): ``cmd_vel`` and the stale-input check between inputs."""
    rate = float(ros.param("control_rate", 50.0, "Hz: cmd_vel and the stale-input check between scans"))
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"parameter control_rate must be a positive number of Hz, got {rate}")
    return rate
