"""People other than the target, remembered after they leave the camera's view (issue 9: safety beside people).

A front camera sees a passer-by coming towards the robot, but not when they pass
beside it: in closed loop (``follow-rgbd``, a distractor walking by 0.3 m from the
robot's side) the camera-only follower brushed them in 4 of 9 runs, where the lidar
path's side clearance (seen all round) stops it. :class:`Bystanders` keeps each
detected person (the depth detector's boxes, positioned by the elliptical-mask depth)
in the fixed frame with a velocity, associates them frame to frame by nearest
neighbour within ``gate``, and predicts them on for ``memory_s`` after they were last
seen. :meth:`Bystanders.threat` names one whose predicted position comes within
``obstacles.side_clearance`` (+ a body's half width, ``radius``) of the robot's footprint (and within ``horizon_s`` of
motion ahead) — the follower then makes it an emergency stop, as the lidar path does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.follow.config import FollowConfig
from pomona.geometry import rect_distance


@dataclass
class _Person:
    xy: np.ndarray  # fixed frame (m)
    vel: np.ndarray  # m/s
    seen_ns: int


class Bystanders:
    """Other people's fixed-frame positions and velocities (explicit state; one :meth:`update` per frame)."""

    def __init__(self, gate: float = 0.6, memory_s: float = 2.0, horizon_s: float = 0.5,
                 smoothing_s: float = 0.3, radius: float = 0.25) -> None:
        self.gate, self.memory_ns, self.radius = float(gate), int(memory_s * 1e9), float(radius)
        self.horizon_s, self.smoothing_s = float(horizon_s), float(smoothing_s)
        self.people: list[_Person] = []

    def clear(self) -> None:
        """Forget everyone (a clock jump)."""
        self.people = []

    def update(self, stamp_ns: int, positions_fixed: np.ndarray) -> None:
        """This frame's detections (``(N, 2)``, fixed frame, the target already left out)."""
        pts = np.asarray(positions_fixed, float).reshape(-1, 2)
        used = np.zeros(len(self.people), bool)
        for p in pts:
            d = np.array([np.hypot(*(q.xy + q.vel * (stamp_ns - q.seen_ns) * 1e-9 - p)) for q in self.people])
            k = int(np.argmin(np.where(used, np.inf, d))) if d.size else -1
            if k >= 0 and not used[k] and d[k] <= self.gate:
                q = self.people[k]
                dt = (stamp_ns - q.seen_ns) * 1e-9
                if dt > 1e-3:
                    a = min(dt / self.smoothing_s, 1.0)
                    q.vel = (1 - a) * q.vel + a * (p - q.xy) / dt
                q.xy, q.seen_ns, used[k] = p.copy(), stamp_ns, True
            else:
                self.people.append(_Person(p.copy(), np.zeros(2), stamp_ns))
                used = np.append(used, True)
        self.people = [q for q in self.people if stamp_ns - q.seen_ns <= self.memory_ns]

    def threat(self, stamp_ns: int, base_pose: np.ndarray, cfg: FollowConfig) -> str:
        """Why someone is (about to be) too close to the robot's footprint ('' when no one is).

        Each person is predicted to now and up to ``horizon_s`` ahead; the footprint is ``|x| ≤ front_offset``,
        ``|y| ≤ half_width`` about ``base_link`` (the camera path's frame).
        """
        if not self.people:
            return ""
        c, s = np.cos(base_pose[2]), np.sin(base_pose[2])
        for q in self.people:
            age = (stamp_ns - q.seen_ns) * 1e-9
            for t in (age, age + self.horizon_s):
                xy = q.xy + q.vel * t
                dx, dy = xy[0] - base_pose[0], xy[1] - base_pose[1]
                local = np.array([[c * dx + s * dy, -s * dx + c * dy]])
                gap = float(rect_distance(local, cfg.front_offset, cfg.half_width)[0])
                if gap < cfg.obstacles.side_clearance + self.radius:  # the position is the body's centre line
                    seen = "in view" if age < 0.07 else f"last seen {age:.1f} s ago"
                    return f"a person {max(gap, 0.0):.2f} m from the robot ({seen})"
        return ""
