"""The RGB-D following stack: frame → tracker lock → depth → 3D target → pseudo-laser obstacles → supervisor → command.

Seed 001's pipeline (Fig. 3, §2.2–§2.3) on the same safety supervisor and pure
pursuit as the lidar path (:class:`~pomona.follow.follower.Follower`):

* :class:`~pomona.follow.rgbd.lock.RgbdLock` keeps the target box (visual tracker,
  re-identification at the seed's triggers) and gives its position from the
  elliptical-mask depth (eqs. 1–3) and the pinhole model;
* :func:`~pomona.follow.rgbd.pseudolaser.depth_obstacles` turns the depth image
  into a pseudo-2D laser and clusters it with DBSCAN (§2.2.2): the same
  :class:`~pomona.follow.obstacles.Obstacles` the lidar gives;
* the :class:`~pomona.follow.supervisor.Supervisor` picks one of the five states
  (plus idle, lost and fail-safe) and pure pursuit drives on the target's path.

Positions are in ``base_link`` (``follow.front_offset`` is measured from its
origin to the robot's front edge) and, through odometry, in a fixed frame.
:meth:`RgbdFollower.on_frame` takes each frame, the base pose and the time it was
received; :meth:`RgbdFollower.tick` from a timer zeroes the command when frames go
stale (no frame for 200 ms), exactly as on the lidar path.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from pomona.follow.follower import FollowStep
from pomona.follow.pursuit import TargetPath, follow_speed, pursuit_command, rate_limit, rotate_command
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.bystanders import Bystanders
from pomona.follow.rgbd.camera import CameraModel
from pomona.follow.rgbd.config import RgbdFollowConfig
from pomona.follow.rgbd.depth import target_depth, target_position
from pomona.follow.rgbd.factory import build_parts
from pomona.follow.rgbd.frame import RgbdFrame
from pomona.follow.rgbd.lock import RgbdLock, RgbdLockStatus
from pomona.follow.rgbd.pseudolaser import corridor_blind_fraction, depth_obstacles, pseudo_laser
from pomona.follow.states import STOPPED, Command, State
from pomona.follow.supervisor import Situation, Supervisor


@dataclass(frozen=True)
class RgbdStep:
    """One frame's outcome: the :class:`FollowStep` (target in base_link) plus the box and the lock's details."""

    step: FollowStep
    box: Box | None
    position: np.ndarray | None  # (3,) base_link, the target's centre
    lock: RgbdLockStatus


class RgbdFollower:
    """Person following from an RGB-D camera with explicit state (see the module docstring)."""

    def __init__(self, camera: CameraModel, config: RgbdFollowConfig | None = None, *, tracker=None, verifier=None,
                 embedder=None, keypoints=None, detector=None, gallery=None, target_person: str | None = None) -> None:
        self.config = config or RgbdFollowConfig()
        self.camera = camera
        parts = build_parts(self.config, camera=camera, tracker=tracker, verifier=verifier, embedder=embedder, keypoints=keypoints,
                            detector=detector, gallery=gallery, target_person=target_person)
        self.lock = RgbdLock(camera, self.config, parts.tracker, parts.verifier, parts.embedder, parts.keypoints,
                             parts.detector)
        self.supervisor = Supervisor(self.config.follow.supervisor, input_name="frame")
        self.path = TargetPath(self.config.follow.pursuit)
        self.command = STOPPED
        self._last_stamp: int | None = None
        self._last_cmd_ns: int | None = None
        self._coast: tuple | None = None  # (stamp, position, fixed) of the last located frame
        self._clock_events: list[str] = []
        self.bystanders = Bystanders()
        self.timing = 0.0

    @property
    def state(self) -> State:
        """The supervisor's current state."""
        return self.supervisor.state

    def start(self, frame: RgbdFrame, box: Box) -> None:
        """Lock on the worker's box in ``frame`` (seed 001 annotates the first frame; or the lidar target's box)."""
        self.lock.start(frame, box)
        self.path.clear()
        self._coast = None

    def tick(self, now_ns: int) -> Command:
        """The command in force at ``now_ns`` (receive clock); zero once the frames are stale."""
        if self.supervisor.tick(now_ns) is State.FAILSAFE:
            self.command = STOPPED
        return self.command

    def _input_problem(self, frame: RgbdFrame, received_ns: int) -> str:
        """Why this frame cannot be trusted: a frame too old (or from the future) at its arrival, a clock jump, or a
        depth image without any valid pixel ('' if none). A frame refused for its age does not move the clock."""
        age = (int(received_ns) - frame.stamp_ns) * 1e-9
        if abs(age) > self.config.max_frame_age_s:  # what the camera saw is not where things are now
            return (f"frame is {age:.2f} s old at its arrival" if age > 0 else
                    f"frame is stamped {-age:.2f} s after its arrival (camera and robot clocks disagree)")
        last, self._last_stamp = self._last_stamp, frame.stamp_ns
        if last is not None:
            step = (frame.stamp_ns - last) * 1e-9
            if step < 0 or step > self.config.follow.supervisor.max_clock_step_s:
                self._clock_events = self.lock.clock_reset(frame.stamp_ns)
                self.bystanders.clear()
                self.path.clear()
                self._coast = None
                return f"frame clock jumped by {step:+.3f} s"
        if frame.valid_depth_fraction == 0.0:
            return "the depth image has no valid pixel (blinded or disconnected depth sensor)"
        return ""

    def on_frame(self, frame: RgbdFrame, base_pose: np.ndarray | None, received_ns: int) -> RgbdStep:
        """Process one frame: the new state and command (also returned by :meth:`tick` until the next frame).

        ``base_pose``: ``base_link``'s (x, y, yaw) in a fixed frame (odometry); None only for a robot that does not
        move. A frame that raises (bad input) leaves the command at zero, never at the last motion.
        """
        try:
            return self._on_frame(frame, base_pose, received_ns)
        except BaseException:
            self.command = STOPPED
            raise

    def _on_frame(self, frame: RgbdFrame, base_pose: np.ndarray | None, received_ns: int) -> RgbdStep:
        t0 = time.perf_counter()
        cfg = self.config.follow
        pose = np.zeros(3) if base_pose is None else np.asarray(base_pose, float)
        self._clock_events = []
        problem = self._input_problem(frame, received_ns)
        if problem:
            st = RgbdLockStatus(self.lock.status, events=[problem] + self._clock_events)
        else:
            st = self.lock.update(frame, pose)
        target_xy = dist = None
        if st.position is not None and st.status in ("locked", "verifying"):
            xy = np.asarray(st.position[:2], float)
            rng = float(np.hypot(*xy))
            target_xy = xy * (1.0 + cfg.target.centre_offset / max(rng, 1e-6))  # the depth is the body's near surface
            dist = rng + cfg.target.centre_offset - cfg.front_offset
            if st.status == "locked":
                self.path.add(st.position_fixed)
                self._coast = (frame.stamp_ns, st.position, st.position_fixed)
        elif st.status == "locked" and self._coast is not None and \
                (frame.stamp_ns - self._coast[0]) * 1e-9 <= self.config.lock.lost_after_s:
            # locked but no valid depth this frame (holes in strong light): coast on the last position until the
            # lock's own timeout declares the target lost, rather than flicker to idle
            _, position, fixed = self._coast
            c, sn = np.cos(pose[2]), np.sin(pose[2])  # the fixed-frame position seen from where the robot is now
            dx, dy = fixed[0] - pose[0], fixed[1] - pose[1]
            xy = np.array([c * dx + sn * dy, -sn * dx + c * dy])
            rng = float(np.hypot(*xy))
            target_xy = xy * (1.0 + cfg.target.centre_offset / max(rng, 1e-6))
            dist = rng + cfg.target.centre_offset - cfg.front_offset
            st = RgbdLockStatus(st.status, st.box, np.r_[xy, position[2]], fixed, st.velocity, st.depth, st.score,
                                st.trigger, st.events)
        scan = pseudo_laser(frame.depth, self.camera, self.config.pseudo_laser)
        obstacles = depth_obstacles(frame.depth, self.camera, cfg, self.config.pseudo_laser, target_xy, scan=scan)
        if not problem and obstacles.invalid_fraction > cfg.supervisor.max_invalid_fraction:
            problem = f"{obstacles.invalid_fraction:.0%} of the pseudo-laser columns have no depth"
        blind = corridor_blind_fraction(frame.depth, self.camera, cfg)
        if not problem and blind > cfg.supervisor.max_invalid_fraction:
            problem = f"{blind:.0%} of the camera's view of the path ahead has no depth"
        obstacles = dataclasses.replace(obstacles, invalid_fraction=max(obstacles.invalid_fraction, blind))
        why = ""
        if obstacles.emergency:
            why = f"obstacle {obstacles.distances.min():.2f} m ahead ({int(obstacles.sizes.max())} pseudo-laser points)"
        if not problem and cfg.obstacles.side_clearance > 0:
            self._watch_bystanders(frame, pose, target_xy)
            if not why:
                why = self.bystanders.threat(frame.stamp_ns, pose, cfg)
        n_tr = len(self.supervisor.transitions)
        state = self.supervisor.decide(Situation(frame.stamp_ns, problem, why, st.status, dist), received_ns)
        self.command = self._command(state, pose, st, target_xy, dist, obstacles, scan.points, received_ns)
        self.timing = time.perf_counter() - t0
        step = FollowStep(frame.stamp_ns, state, self.supervisor.reason, self.command,
                          0 if target_xy is not None else None, target_xy, dist, obstacles, st.status,
                          self.supervisor.transitions[n_tr:], list(st.events))
        return RgbdStep(step, st.box, None if target_xy is None else np.r_[target_xy, st.position[2]], st)

    def _command(self, state: State, pose, st: RgbdLockStatus, target_xy, dist, obstacles, points,
                 now_ns: int) -> Command:
        """Pure pursuit in ``follow``, in-place rotation in ``rotate``, zero otherwise; acceleration limited."""
        cfg = self.config.follow
        pc = cfg.pursuit
        dt = 0.0 if self._last_cmd_ns is None else (now_ns - self._last_cmd_ns) * 1e-9
        self._last_cmd_ns = now_ns
        if state is State.FOLLOW and target_xy is not None and st.position_fixed is not None:
            self.path.prune(pose)
            los = target_xy / max(float(np.hypot(*target_xy)), 1e-6)
            c, s = np.cos(pose[2]), np.sin(pose[2])
            vel = st.velocity
            radial = float(los[0] * (c * vel[0] + s * vel[1]) + los[1] * (-s * vel[0] + c * vel[1]))
            speed = follow_speed(dist, radial, pc, obstacles.free - cfg.obstacles.distance)
            others = points
            if others.shape[0]:
                far = np.hypot(others[:, 0] - target_xy[0], others[:, 1] - target_xy[1]) > cfg.obstacles.target_clearance
                others = others[far]
            cmd = pursuit_command(pose, self.path, st.position_fixed, speed, pc, others,
                                  cfg.half_width + cfg.obstacles.lateral_margin, cfg.front_offset + cfg.obstacles.distance)
            return rate_limit(cmd, self.command, dt, pc)
        if state is State.ROTATE and target_xy is not None and self._may_turn(points, target_xy):
            return rotate_command(float(np.arctan2(target_xy[1], target_xy[0])), pc)
        return STOPPED

    def _watch_bystanders(self, frame: RgbdFrame, pose: np.ndarray, target_xy) -> None:
        """This frame's people other than the target (the detector's boxes at their masked depth) into
        :class:`~pomona.follow.rgbd.bystanders.Bystanders`."""
        pts = []
        for d in self.lock.detections(frame):
            box = d.box.clip(frame.shape[1], frame.shape[0])
            if box is None:
                continue
            est = target_depth(frame.depth, box, self.config.depth)
            if not est.ok:
                continue
            p = target_position(self.camera, box, est)
            if target_xy is not None and float(np.hypot(p[0] - target_xy[0], p[1] - target_xy[1])) <= \
                    self.config.follow.obstacles.target_clearance + 0.1:
                continue
            c, s = np.cos(pose[2]), np.sin(pose[2])
            pts.append((pose[0] + c * p[0] - s * p[1], pose[1] + s * p[0] + c * p[1]))
        self.bystanders.update(frame.stamp_ns, np.array(pts, float).reshape(-1, 2))

    def _may_turn(self, points: np.ndarray, target_xy: np.ndarray) -> bool:
        """Turning in place is safe as far as the camera sees: no pseudo-laser point but the target's within the
        swept circle plus ``obstacles.rotate_clear`` (null: never turn). The camera sees nothing beside or behind
        the robot — a lidar does (the fused follower)."""
        oc = self.config.follow.obstacles
        if oc.rotate_clear is None:
            return False
        if not points.shape[0]:
            return True
        far = np.hypot(points[:, 0] - target_xy[0], points[:, 1] - target_xy[1]) > oc.target_clearance
        swept = float(np.hypot(self.config.follow.front_offset, self.config.follow.half_width))
        near = np.hypot(points[far, 0], points[far, 1])
        return bool(near.size == 0 or near.min() > swept + oc.rotate_clear)
