"""Pure pursuit on the worker's path for a differential-drive base (seed 001 §2.3.1).

The robot drives along the path the worker walked, not straight at the worker, so
it turns where the worker turned (the row end) instead of cutting the corner into
the trees. The worker's positions (fixed frame, e.g. ``odom``) are kept as
breadcrumbs ``breadcrumb_spacing`` apart; the points the robot has passed are
dropped.

Pure pursuit (Coulter 1992): the goal point ``g = (g_x, g_y)`` in the robot frame is
the first breadcrumb at least the look-ahead distance ``L`` away (the worker
himself when the path is shorter); the arc through the robot and ``g`` tangent to
the heading has curvature

    κ = 2 g_y / ‖g‖²,   ω = v κ.

Seed 001 presets the speed and adjusts it to the target's depth; here
``v = v_target + k (d − d_follow)``, clipped to ``[0, v_max]``, where ``d`` is the
target's distance from the front edge and ``v_target`` its speed along the line of
sight. Near obstacles the speed is capped so the robot can always brake before
them: ``v ≤ √(2 a_brake · free)``. Commands are rate limited: speed rises by at most
``max_accel·dt``, falls by at most ``brake_decel·dt``; |ω| ≤ ``max_yaw_rate``.
"""

from __future__ import annotations

import numpy as np

from pomona.follow.config import PursuitConfig
from pomona.follow.states import Command
from pomona.geometry import se2_apply, se2_inverse


class TargetPath:
    """The worker's path as breadcrumbs in the fixed frame; explicit state."""

    def __init__(self, cfg: PursuitConfig) -> None:
        self.cfg = cfg
        self.points = np.zeros((0, 2))

    def clear(self) -> None:
        """Forget the path (a new target, or a tracker reset)."""
        self.points = np.zeros((0, 2))

    def add(self, xy: np.ndarray) -> None:
        """Append the worker's position if it is ``breadcrumb_spacing`` from the last breadcrumb."""
        xy = np.asarray(xy, float).reshape(2)
        if not np.all(np.isfinite(xy)):
            return
        if not len(self.points) or np.hypot(*(xy - self.points[-1])) >= self.cfg.breadcrumb_spacing:
            self.points = np.vstack((self.points, xy))[-self.cfg.max_path_points:]

    def prune(self, robot_pose: np.ndarray) -> None:
        """Drop the leading breadcrumbs already behind the robot (robot-frame x ≤ 0) or within reach."""
        if not len(self.points):
            return
        local = se2_apply(se2_inverse(np.asarray(robot_pose, float)), self.points)
        passed = (local[:, 0] <= 0.0) | (np.hypot(local[:, 0], local[:, 1]) < 0.25 * self.cfg.lookahead)
        # only a leading run: a later point behind the robot (a U-turn) is still to come
        first_ahead = int(np.argmin(passed)) if not passed.all() else len(passed) - 1
        self.points = self.points[first_ahead:]

    def goal(self, robot_pose: np.ndarray, target_xy: np.ndarray, obstacles_xy: np.ndarray | None = None,
             clear_width: float = 0.0, clear_beyond: float = 0.0) -> np.ndarray:
        """The pure-pursuit goal in the robot frame.

        Without ``obstacles_xy``: the first breadcrumb ≥ ``lookahead`` away, else the target.
        With the scan's other points ``obstacles_xy`` (robot frame): the farthest of the
        breadcrumbs and the target that the robot can reach in a straight line with no
        point within ``clear_width`` of the line (string pulling: the robot cuts the
        worker's detours — a step to a tree to pick — where the way is clear, and follows
        the worker's path around what is in the way); the first rule when none is clear.
        The clear stretch goes ``clear_beyond`` past the goal: a robot heading for it must
        not find an obstacle within its emergency distance there (a breadcrumb at the
        canopy edge, where the worker picked, is not a goal).
        """
        inv = se2_inverse(np.asarray(robot_pose, float))
        pts = np.vstack((self.points, np.asarray(target_xy, float).reshape(1, 2)))
        local = se2_apply(inv, pts)
        dist = np.hypot(local[:, 0], local[:, 1])
        if obstacles_xy is not None:  # an empty array: nothing in the way, every line is clear
            clear = _clear_lines(local, np.asarray(obstacles_xy, float).reshape(-1, 2), clear_width, clear_beyond)
            ok = np.flatnonzero(clear & (dist > 1e-6))
            if ok.size:
                return local[ok[-1]]
        far = np.flatnonzero(dist[:-1] >= self.cfg.lookahead)
        return local[far[0]] if far.size else local[-1]


def _clear_lines(goals: np.ndarray, pts: np.ndarray, width: float, beyond: float = 0.0) -> np.ndarray:
    """For each goal (robot frame), whether no point lies within ``width`` of the segment from the robot to
    ``beyond`` past it."""
    L = np.hypot(goals[:, 0], goals[:, 1])
    u = goals / np.maximum(L, 1e-9)[:, None]
    # keep only points that could matter: within the farthest goal's reach
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= L.max() + beyond + width]
    if not pts.shape[0]:
        return np.ones(len(goals), bool)
    along = u @ pts.T  # (G, P)
    across = np.abs(u[:, 0:1] * pts[:, 1][None] - u[:, 1:2] * pts[:, 0][None])
    hit = (along >= 0.0) & (along <= L[:, None] + beyond) & (across < width)
    return ~hit.any(axis=1)


def curvature(goal_xy: np.ndarray) -> float:
    """Pure-pursuit curvature κ = 2 g_y / ‖g‖² of the arc to the goal (robot frame), 0 at the robot."""
    d2 = float(goal_xy[0] ** 2 + goal_xy[1] ** 2)
    return 0.0 if d2 < 1e-9 else 2.0 * float(goal_xy[1]) / d2


def follow_speed(distance: float, target_speed: float, cfg: PursuitConfig, free: float = np.inf,
                 brake_decel: float | None = None) -> float:
    """Speed for a target ``distance`` m from the front moving away at ``target_speed``, capped by the obstacle gap."""
    v = target_speed + cfg.speed_gain * (distance - cfg.follow_distance)
    a = cfg.brake_decel if brake_decel is None else brake_decel
    cap = np.sqrt(2.0 * a * max(free, 0.0)) if np.isfinite(free) else np.inf
    return float(np.clip(min(v, cap), 0.0, cfg.max_speed))


def pursuit_command(robot_pose: np.ndarray, path: TargetPath, target_xy: np.ndarray, speed: float,
                    cfg: PursuitConfig, obstacles_xy: np.ndarray | None = None, clear_width: float = 0.0,
                    clear_beyond: float = 0.0) -> Command:
    """``(v, ω)`` from pure pursuit at ``speed`` towards the path's goal point (:meth:`TargetPath.goal`)."""
    g = path.goal(robot_pose, target_xy, obstacles_xy, clear_width, clear_beyond)
    w = speed * curvature(g)
    if g[0] <= 0.0:  # the goal is behind (the worker walked back past the robot): turn, do not drive
        speed, w = 0.0, float(np.sign(g[1]) or 1.0) * cfg.max_yaw_rate
    return Command(float(speed), float(np.clip(w, -cfg.max_yaw_rate, cfg.max_yaw_rate)))


def rotate_command(bearing: float, cfg: PursuitConfig) -> Command:
    """In-place rotation towards a target at ``bearing`` (rad) (seed 001 §2.3.2: wheels opposite, equal speed)."""
    if abs(bearing) <= np.radians(cfg.rotate_deadband_deg):
        return Command(0.0, 0.0)
    return Command(0.0, float(np.clip(cfg.rotate_gain * bearing, -cfg.max_yaw_rate, cfg.max_yaw_rate)))


def rate_limit(cmd: Command, previous: Command, dt: float, cfg: PursuitConfig) -> Command:
    """``cmd`` with speed changes limited (rise ``max_accel``, fall ``brake_decel``) and |ω| clipped."""
    dt = max(float(dt), 0.0)
    dv = float(np.clip(cmd.v - previous.v, -cfg.brake_decel * dt, cfg.max_accel * dt))
    v = previous.v + dv
    if cmd.v == 0.0 and abs(v) < 1e-3:
        v = 0.0
    return Command(float(v), float(np.clip(cmd.w, -cfg.max_yaw_rate, cfg.max_yaw_rate)))
