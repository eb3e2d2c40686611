"""Ground-truth obstacle footprints at a time: what a following robot must not hit (seed 001 §2.3.2, §3.2.3).

Seed 001 stops the robot when an obstacle is within 1 m ahead (§3.2.3, emergency
stop); scoring that needs the true obstacles. :func:`static_obstacles` turns the
world's static parts (clutter, walls, trellis posts and wires) into oriented
rectangles on the ground plane, :func:`mover_obstacles` does the same for the
movers present at a time, and :func:`trunk_obstacles` for tree trunks. A caller
computes collisions or the minimum distance with the robot's footprint from them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ObstacleTruth:
    """One obstacle's footprint in ``map``: an oriented rectangle (a circle when ``shape`` is ``cylinder``).

    ``(x, y)`` is the centre, ``yaw`` the direction of the rectangle's x axis
    (rad), ``half_x``/``half_y`` its half sizes (a cylinder's radius twice);
    ``moving`` is True for a mover (:mod:`pomona.sim.movers`), False for static
    geometry. ``z_min``/``z_max`` bound it vertically (world z), so a caller can
    ignore what is above the robot (a display screen, a wire).
    """

    object_id: int
    kind: str
    x: float
    y: float
    yaw: float
    half_x: float
    half_y: float
    moving: bool
    shape: str = "box"
    z_min: float = 0.0
    z_max: float = 0.0


def static_obstacles(statics) -> list[ObstacleTruth]:
    """Footprints of :class:`pomona.sim.clutter.StaticPart` s (clutter, walls, posts, wires).

    A segment part (``fromto``: a post or wire) becomes the rectangle around its
    projection on the ground, ``radius`` wide on each side.
    """
    out = []
    for p in statics:
        if p.fromto is not None:
            x0, y0, z0, x1, y1, z1 = p.fromto
            r = float(p.half[0])
            d = np.hypot(x1 - x0, y1 - y0)
            yaw = float(np.arctan2(y1 - y0, x1 - x0)) if d > 1e-9 else 0.0
            shape = "cylinder" if d <= 1e-9 else "box"
            out.append(ObstacleTruth(p.object_id, p.kind, (x0 + x1) / 2, (y0 + y1) / 2, yaw, d / 2 + r, r, False,
                                     shape, min(z0, z1) - r, max(z0, z1) + r))
            continue
        cx, cy, cz = p.centre
        hx, hy, hz = p.half
        out.append(ObstacleTruth(p.object_id, p.kind, float(cx), float(cy), float(p.yaw), float(hx), float(hy), False,
                                 p.shape, float(cz - hz), float(cz + hz)))
    return out


def mover_obstacles(movers, t: float, terrain) -> list[ObstacleTruth]:
    """Footprints of the :class:`pomona.sim.movers.MoverModel` s present at time ``t`` (s)."""
    out = []
    for m in movers:
        if not bool(np.atleast_1d(m.script.present(np.array([t])))[0]):
            continue
        x, y = m.script.position(np.array([t]))[0]
        z = float(terrain.height(x, y)) + m.bottom
        out.append(ObstacleTruth(m.id, m.kind, float(x), float(y), float(m.heading(t)[0]), m.half[0], m.half[1], True,
                                 m.shape, z, z + 2 * m.half[2]))
    return out


def trunk_obstacles(trees, terrain) -> list[ObstacleTruth]:
    """Footprints of the tree trunks (circles of the trunk radius at the base; ids are tree ids)."""
    out = []
    for tr in trees:
        z = float(terrain.height(tr.x, tr.y))
        out.append(ObstacleTruth(tr.id, "trunk", tr.x, tr.y, 0.0, tr.trunk_radius, tr.trunk_radius, False, "cylinder",
                                 z, z + tr.trunk_height))
    return out
