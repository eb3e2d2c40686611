"""True clearances between the robot's footprint and the world: people, obstacles, trunks (issue 5 metrics).

The footprint is the robot's rectangle (``robot.size`` x × y, centred on
``base_link``). A person is a disc of radius ``max(torso half width, half depth)``
at the walker's position; a box obstacle is sampled along its outline every
``BOX_STEP`` metres; a trunk is a disc. Clearance is the signed distance from the
footprint (negative: overlap, a collision).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.geometry import rect_distance, se2_apply, se2_inverse

BOX_STEP = 0.05


@dataclass(frozen=True)
class Clearance:
    """Smallest signed distances (m) from the footprint at one instant; inf when there is nothing of the kind."""

    target: float
    other_person: float
    obstacle: float
    trunk: float

    @property
    def person(self) -> float:
        """Nearest person, target or not."""
        return min(self.target, self.other_person)

    @property
    def collision(self) -> str:
        """The kind of thing the robot overlaps ('' when none)."""
        for name in ("target", "other_person", "obstacle", "trunk"):
            if getattr(self, name) < 0.0:
                return name
        return ""


def footprint_distance(points: np.ndarray, pose: tuple[float, float, float], size: tuple[float, ...]) -> np.ndarray:
    """Signed distance of ``(N, 2)`` points from the robot rectangle at ``pose`` (negative inside)."""
    local = se2_apply(se2_inverse(np.asarray(pose, float)), points)
    return rect_distance(local, size[0] / 2.0, size[1] / 2.0)


def box_outline(x: float, y: float, yaw: float, half_x: float, half_y: float, step: float = BOX_STEP) -> np.ndarray:
    """Points every ``step`` along the outline of a rotated box."""
    nx, ny = max(2, int(np.ceil(2 * half_x / step)) + 1), max(2, int(np.ceil(2 * half_y / step)) + 1)
    sx, sy = np.linspace(-half_x, half_x, nx), np.linspace(-half_y, half_y, ny)
    local = np.vstack((np.column_stack((sx, np.full(nx, -half_y))), np.column_stack((sx, np.full(nx, half_y))),
                       np.column_stack((np.full(ny, -half_x), sy)), np.column_stack((np.full(ny, half_x), sy))))
    c, s = np.cos(yaw), np.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + (x, y)


def trunk_table(world) -> tuple[np.ndarray, np.ndarray]:
    """The world's trunk positions ``(n, 2)`` and radii ``(n,)`` (map), for :func:`clearances`."""
    xy = np.array([(tr.x, tr.y) for tr in world.trees], float).reshape(-1, 2)
    return xy, np.array([tr.trunk_radius for tr in world.trees], float)


def clearances(world, t: float, pose: tuple[float, float, float], size, target_id: int,
               trunks: tuple[np.ndarray, np.ndarray] | None = None) -> Clearance:
    """The robot's clearances at time ``t`` with its base at ``pose`` (x, y, yaw) in ``world``.

    ``trunks``: :func:`trunk_table` of the world, if the caller keeps it (it does not change during a run).
    """
    tgt = other = obs = trunk = np.inf
    for w in world.walkers:
        if not bool(w.script.present(t)):
            continue
        xy = np.asarray(w.script.position(t), float).reshape(1, 2)
        d = float(footprint_distance(xy, pose, size)[0]) - max(w.body.torso_half_width, w.body.torso_half_depth)
        if w.id == target_id:
            tgt = min(tgt, d)
        else:
            other = min(other, d)
    for o in world.obstacles_at(t):
        obs = min(obs, float(footprint_distance(box_outline(o.x, o.y, o.yaw, o.half_x, o.half_y), pose, size).min()))
    xy, r = trunk_table(world) if trunks is None else trunks
    if len(xy):
        near = np.hypot(xy[:, 0] - pose[0], xy[:, 1] - pose[1]) < 3.0
        if near.any():
            trunk = float((footprint_distance(xy[near], pose, size) - r[near]).min())
    return Clearance(float(tgt), float(other), float(obs), float(trunk))
