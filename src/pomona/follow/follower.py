"""The following stack on one robot: detect → track → lock → obstacles → supervisor → command.

:class:`Follower` composes :class:`~pomona.tracking.pipeline.PeopleTracker` (seed
000's torso or a leg model), :class:`~pomona.follow.target.TargetLock` with its
verifier, :func:`~pomona.follow.obstacles.detect_obstacles`, the
:class:`~pomona.follow.supervisor.Supervisor` and pure pursuit. The same object
runs offline on a bag, in the closed-loop simulator and live:

* :meth:`Follower.on_scan` with each scan, the laser's pose in a fixed frame
  (odometry; ``None`` for a static sensor) and the time it was received
  (the controller's clock, which may differ from the scans' stamps);
* :meth:`Follower.tick` from a timer: the command in force, zero when the scans
  have gone stale.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from pomona.follow.config import FollowConfig
from pomona.follow.obstacles import Obstacles, detect_obstacles, footprint_clearance, nearest_other
from pomona.follow.pursuit import TargetPath, follow_speed, pursuit_command, rate_limit, rotate_command
from pomona.follow.states import STOPPED, Command, State, Transition
from pomona.follow.supervisor import Situation, Supervisor
from pomona.follow.target import LockStatus, TargetLock
from pomona.follow.verify import Verifier, lidar_signature
from pomona.tracking.frames import to_scan_frame
from pomona.tracking.pipeline import PeopleTracker, PeopleTrackerConfig
from pomona.tracking.tracker import TrackerTimeWarning
from pomona.types import LaserScan


PEOPLE_TURN_MARGIN = 1.0  # m beyond the swept circle: no turning in place with another person nearer


@dataclass(frozen=True)
class FollowStep:
    """The outcome of one scan: state, command, the target in the scan frame (None: no target)."""

    stamp_ns: int
    state: State
    reason: str
    command: Command
    target_id: int | None
    target_xy: np.ndarray | None  # scan frame
    target_distance: float | None  # from the robot's front edge (m)
    obstacles: Obstacles
    lock: str
    transitions: list[Transition] = field(default_factory=list)
    events: list[str] = field(default_factory=list)


def follow_tracker_config() -> PeopleTrackerConfig:
    """The tracker settings for following: tracking's defaults with ``birth_exclusion`` 0.6 m.

    A torso-height lidar splits a worker's arms, and the canopy around a worker who
    picks, into segments 0.3–0.5 m from the torso; the default 0.3 m let them start
    tracks beside the worker, which looked like another person crossing. In
    ``orchard-follow`` (3 speeds × 3 seeds) the mean correct-tracking rate rose from
    0.44 to 0.67 with 0.6 m. Two people closer than 0.6 m are one track until they part.
    """
    cfg = PeopleTrackerConfig()
    cfg.tracker.birth_exclusion = 0.6
    return cfg


class Follower:
    """Person following with explicit state (see the module docstring)."""

    def __init__(self, model, config: FollowConfig | None = None, tracker_config: PeopleTrackerConfig | None = None,
                 verifier: Verifier | None = None, threshold: float | None = None) -> None:
        self.config = config or FollowConfig()
        self.people = PeopleTracker(model, tracker_config or follow_tracker_config(), threshold)
        self.lock = TargetLock(self.config.target, verifier, self.config.verifier)
        self.supervisor = Supervisor(self.config.supervisor)
        self.path = TargetPath(self.config.pursuit)
        self.command = STOPPED
        self._last_stamp: int | None = None
        self._last_cmd_ns: int | None = None
        self._scan: LaserScan | None = None
        self._pts = np.zeros((0, 2))
        self._people_xy: dict[int, np.ndarray] = {}
        self.timing = (0.0, 0.0)

    @property
    def state(self) -> State:
        """The supervisor's current state."""
        return self.supervisor.state

    def tick(self, now_ns: int) -> Command:
        """The command in force at ``now_ns`` (receive clock); zero once the scans are stale."""
        if self.supervisor.tick(now_ns) is State.FAILSAFE:
            self.command = STOPPED
        return self.command

    def _clock_problem(self, stamp: int) -> str:
        """Why this scan's stamp cannot be trusted (backwards or a jump forward), or ''.

        A repeated stamp (a duplicate message) is not a jump: the tracker skips it.
        """
        last, self._last_stamp = self._last_stamp, stamp
        if last is None:
            return ""
        step = (stamp - last) * 1e-9
        if step < 0 or step > self.config.supervisor.max_clock_step_s:
            return f"scan clock jumped by {step:+.3f} s"
        return ""

    def _reset_tracking(self, stamp_ns: int) -> list[str]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TrackerTimeWarning)
            self.people.tracker.reset("clock jump")
        self.people.detector.reset()
        self.path.clear()
        return self.lock.tracker_reset(stamp_ns)

    def _age_problem(self, stamp_ns: int, received_ns: int) -> str:
        """Why a scan is too old (or from the future) to act on at its arrival, or ''."""
        age = (int(received_ns) - int(stamp_ns)) * 1e-9
        if abs(age) <= self.config.supervisor.max_scan_age_s:
            return ""
        return (f"scan is {age:.2f} s old at its arrival" if age > 0 else
                f"scan is stamped {-age:.2f} s after its arrival (lidar and robot clocks disagree)")

    def _refuse(self, scan: LaserScan, why: str, received_ns: int) -> FollowStep:
        """A scan not acted on (too old): fail-safe and zero; the tracker and the lock are untouched."""
        n_tr = len(self.supervisor.transitions)
        state = self.supervisor.decide(Situation(scan.stamp_ns, why, "", self.lock.status, None), received_ns)
        self.command = STOPPED
        self.timing = (0.0, 0.0)
        return FollowStep(scan.stamp_ns, state, self.supervisor.reason, STOPPED, None, None, None,
                          detect_obstacles(scan, self.config, None, scan.points()), self.lock.status,
                          self.supervisor.transitions[n_tr:], [why])

    def on_scan(self, scan: LaserScan, laser_pose: np.ndarray | None, received_ns: int) -> FollowStep:
        """Process one scan: the new state and command (also returned by :meth:`tick` until the next scan).

        A stamp going back or jumping forward resets the tracking (fail-safe). Otherwise a scan received more than
        ``supervisor.max_scan_age_s`` after its stamp (or before it) is not acted on: fail-safe, zero velocity, the
        tracker and the lock untouched.
        """
        cfg = self.config
        n_tr = len(self.supervisor.transitions)
        pose = np.zeros(3) if laser_pose is None else np.asarray(laser_pose, float)
        problem = self._clock_problem(scan.stamp_ns)
        if not problem and (stale := self._age_problem(scan.stamp_ns, received_ns)):
            return self._refuse(scan, stale, received_ns)
        events: list[str] = []
        if problem:
            events += self._reset_tracking(scan.stamp_ns)
        t_start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TrackerTimeWarning)
            frame = self.people.update(scan, None if laser_pose is None else pose)
        t_tracked = time.perf_counter()
        tracks = frame.confirmed(scan_frame=False)
        self._scan, self._pts = scan, scan.points()  # valid beams' end points, shared by the stages below
        in_scan = frame.confirmed(scan_frame=True)
        self._people_xy = {t.id: t.position for t in in_scan}
        sigs = self._signatures(scan, in_scan)
        st: LockStatus = self.lock.update(scan.stamp_ns, tracks, sigs, pose)
        events += st.events
        target_xy = dist = None
        if st.target is not None:
            target_xy = to_scan_frame(st.target.position[None], pose)[0]
            rng = float(np.hypot(*target_xy))
            target_xy = target_xy * (1.0 + cfg.target.centre_offset / max(rng, 1e-6))  # the torso's centre
            dist = rng + cfg.target.centre_offset - cfg.front_offset
            if not st.target.misses:
                self.path.add(st.target.position)
        obstacles = self._obstacles(scan, target_xy)
        if not problem and obstacles.invalid_fraction > cfg.supervisor.max_invalid_fraction:
            problem = f"{obstacles.invalid_fraction:.0%} of the beams ahead are invalid"
        why = ""
        if obstacles.emergency:
            why = f"obstacle {obstacles.distances.min():.2f} m ahead ({int(obstacles.sizes.max())} points)"
        elif cfg.obstacles.side_clearance > 0:
            side = footprint_clearance(self._pts, cfg, target_xy)
            if side < cfg.obstacles.side_clearance:
                why = f"something {side:.2f} m from the robot's side"
        state = self.supervisor.decide(Situation(scan.stamp_ns, problem, why, st.status, dist), received_ns)
        self.command = self._command(state, pose, st, target_xy, dist, obstacles, received_ns)
        #: seconds of this scan in detection + tracking, and in everything else (lock, obstacles, supervisor, pursuit)
        self.timing = (t_tracked - t_start, time.perf_counter() - t_tracked)
        return FollowStep(scan.stamp_ns, state, self.supervisor.reason, self.command,
                          None if st.target is None else st.target.id, target_xy, dist, obstacles, st.status,
                          self.supervisor.transitions[n_tr:], events)

    def _obstacles(self, scan: LaserScan, target_xy: np.ndarray | None) -> Obstacles:
        """This scan's obstacles ahead (a camera fusion adds the depth image's pseudo-laser here)."""
        return detect_obstacles(scan, self.config, target_xy, self._pts)

    def _signatures(self, scan: LaserScan, tracks_scan) -> dict[int, np.ndarray]:
        """Lidar signatures of the tracks updated by this scan (scan frame), by track id."""
        live = [t for t in tracks_scan if not t.misses]
        if not live:
            return {}
        pts = self._pts
        inten = None if scan.intensities is None else np.asarray(scan.intensities, float)[scan.valid_mask()]
        vc = self.config.verifier
        out = {}
        for t in live:
            sig = lidar_signature(pts, inten, t.position, vc.radius, vc.min_points)
            if sig is not None:
                out[t.id] = sig
        return out

    def _command(self, state: State, pose, st: LockStatus, target_xy, dist, obstacles: Obstacles,
                 now_ns: int) -> Command:
        """The command for ``state``: pure pursuit, in-place rotation or zero; acceleration limited."""
        pc = self.config.pursuit
        dt = 0.0 if self._last_cmd_ns is None else (now_ns - self._last_cmd_ns) * 1e-9
        self._last_cmd_ns = now_ns
        if state is State.FOLLOW and st.target is not None:
            self.path.prune(pose)
            los = target_xy / max(float(np.hypot(*target_xy)), 1e-6)
            c, s = np.cos(pose[2]), np.sin(pose[2])
            vel = st.target.velocity
            radial = float(los[0] * (c * vel[0] + s * vel[1]) + los[1] * (-s * vel[0] + c * vel[1]))
            speed = follow_speed(dist, radial, pc, obstacles.free - self.config.obstacles.distance)
            cmd = pursuit_command(pose, self.path, st.target.position, speed, pc, *self._others(target_xy))
            return rate_limit(cmd, self.command, dt, pc)
        if state is State.ROTATE and st.target is not None and self._people_clear(st.target.id):
            # face the way the worker went (the string-pulled goal; the worker when in clear view): a 360° lidar
            # keeps the worker in view anyway, and turning to face a worker picking at a tree points the robot
            # into the canopy
            goal = self.path.goal(pose, st.target.position, *self._others(target_xy))
            return rotate_command(float(np.arctan2(goal[1], goal[0])), pc)
        if state is State.EMERGENCY_STOP and st.target is not None and self._may_turn(target_xy) \
                and self._people_clear(st.target.id):
            goal = self.path.goal(pose, st.target.position, *self._others(target_xy))  # face where the worker went, so the corridor may clear
            return rotate_command(float(np.arctan2(goal[1], goal[0])), pc)
        return STOPPED

    def _others(self, target_xy) -> tuple[np.ndarray, float, float]:
        """This scan's points other than the target (laser frame), the corridor's half width and how far a
        goal's line must stay clear beyond it (front offset + emergency distance)."""
        cfg = self.config
        pts = self._pts
        if target_xy is not None:
            pts = pts[np.hypot(pts[:, 0] - target_xy[0], pts[:, 1] - target_xy[1]) > cfg.obstacles.target_clearance]
        return pts, cfg.half_width + cfg.obstacles.lateral_margin, cfg.front_offset + cfg.obstacles.distance

    def _people_clear(self, target_id: int) -> bool:
        """No other tracked person within the swept circle + ``PEOPLE_TURN_MARGIN``: turning in place is safe.

        A person walking by at 1.2 m/s covers ≈ 0.5 m while a turn at 1 rad/s is stopped (latency, one scan,
        the base's yaw deceleration), so people get a wider berth than static things.
        """
        cfg = self.config
        reach = float(np.hypot(cfg.front_offset, cfg.half_width)) + PEOPLE_TURN_MARGIN
        return all(float(np.hypot(*xy)) > reach for tid, xy in self._people_xy.items() if tid != target_id)

    def _may_turn(self, target_xy) -> bool:
        """Whether turning in place is safe: nothing but the target within the swept circle + ``rotate_clear``."""
        cfg, margin = self.config, self.config.obstacles.rotate_clear
        if margin is None or self._scan is None:
            return False
        swept = float(np.hypot(cfg.front_offset, cfg.half_width))
        return nearest_other(self._scan, target_xy, cfg.obstacles.target_clearance, self._pts) > swept + margin
