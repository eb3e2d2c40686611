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
    x, y, yaw = pose
    c, s = np.cos(yaw), np.sin(yaw)
    d = np.asarray(points, float).reshape(-1, 2) - (x, y)
    q = np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))
    e = np.abs(q) - np.array([size[0], size[1]]) / 2.0
    outside = np.hypot(np.maximum(e[:, 0], 0.0), np.maximum(e[:, 1], 0.0))
    return outside + np.minimum(np.maximum(e[:, 0], e[:, 1]), 0.0)


def box_outline(x: float, y: float, yaw: float, half_x: float, half_y: float, step: float = BOX_STEP) -> np.ndarray:
    """Points every ``step`` along the outline of a rotated box."""
    nx, ny = max(2, int(np.ceil(2 * half_x / step)) + 1), max(2, int(np.ceil(2 * half_y / step)) + 1)
    sx, sy = np.linspace(-half_x, half_x, nx), np.linspace(-half_y, half_y, ny)
    local = np.vstack((np.column_stack((sx, np.full(nx, -half_y))), np.column_stack((sx, np.full(nx, half_y))),
                       np.column_stack((np.full(ny, -half_x), sy)), np.column_stack((np.full(ny, half_x), sy))))
    c, s = np.cos(yaw), np.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + (x, y)


def clearances(world, t: float, pose: tuple[float, float, float], size, target_id: int) -> Clearance:
    """The robot's clearances at time ``t`` with its base at ``pose`` (x, y, yaw) in ``world``."""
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
    if world.trees:
        xy = np.array([(tr.x, tr.y) for tr in world.trees])
        r = np.array([tr.trunk_radius for tr in world.trees])
        near = np.hypot(xy[:, 0] - pose[0], xy[:, 1] - pose[1]) < 3.0
        if near.any():
            trunk = float((footprint_distance(xy[near], pose, size) - r[near]).min())
    return Clearance(float(tgt), float(other), float(obs), float(trunk))
