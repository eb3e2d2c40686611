"""Orchard layout: rows of trees with trunks, branches and leaf-triangle canopies.

Seed 000 §2.1 (hilly citrus): rows 3.5–5.0 m apart, plants 0.8–2.0 m apart,
trunks 35–50 cm to the crown, crowns 1.5–2.5 m tall. Seeds 003/004 (apple)
use the same machinery with their own spacings (see the scenario files).
A canopy is *one mesh per tree* made of many small leaf triangles: MuJoCo keeps a
BVH per mesh, so rays stay cheap while the lidar sees realistic clutter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.sim.scenario import OrchardConfig


@dataclass(frozen=True)
class TreeSpec:
    """One tree: trunk base at ``(x, y)`` (z from the terrain), trunk and crown sizes (m)."""

    id: int
    row: int
    index: int
    x: float
    y: float
    trunk_radius: float
    trunk_height: float
    crown_height: float
    crown_radius: float
    face: int = 0  # V-trellis face: -1 (towards -y) or +1; 0 on I-trellis and untrellised rows
    lean: float = 0.0  # trunk lean from vertical (rad), positive towards +y

    def trunk_top(self, ground_z: float) -> np.ndarray:
        """Top of the trunk (where the crown starts), following the lean."""
        return np.array([self.x, self.y + self.trunk_height * np.tan(self.lean), ground_z + self.trunk_height])

    def axis(self) -> np.ndarray:
        """Unit vector of the trunk's axis (up, leaning by ``lean`` in y)."""
        return np.array([0.0, np.sin(self.lean), np.cos(self.lean)])


def row_positions(cfg: OrchardConfig, rng: np.random.Generator) -> list[float]:
    """The y of each row: the first at ``first_row_y``, then spacings drawn from ``row_spacing``."""
    ys = [cfg.first_row_y]
    for _ in range(cfg.rows - 1):
        ys.append(ys[-1] + float(rng.uniform(*cfg.row_spacing)))
    return ys[: cfg.rows]


def layout_trees(cfg: OrchardConfig, rng: np.random.Generator) -> tuple[list[float], list[TreeSpec]]:
    """Place the trees of every row; returns the row ys and the trees (ids in row-major order)."""
    if cfg.kind == "none" or cfg.rows == 0:
        return [], []
    ys = row_positions(cfg, rng)
    trees: list[TreeSpec] = []
    for r, y in enumerate(ys):
        x = cfg.start_x + float(rng.uniform(0, cfg.plant_spacing[0]))
        idx = 0
        while x <= cfg.start_x + cfg.row_length:
            face = (1 if idx % 2 else -1) if cfg.trellis == "V" else 0
            if rng.uniform() >= cfg.missing_tree_prob:
                tree = TreeSpec(
                    id=len(trees),
                    row=r,
                    index=idx,
                    x=x,
                    y=y + face * cfg.v_face_offset + float(rng.normal(0, 0.03)),
                    face=face,
                    lean=float(face * np.radians(cfg.v_lean_deg)),
                    trunk_radius=float(rng.uniform(*cfg.trunk_radius)),
                    trunk_height=float(rng.uniform(*cfg.trunk_height)),
                    crown_height=float(rng.uniform(*cfg.crown_height)),
                    crown_radius=float(rng.uniform(*cfg.crown_radius)),
                )
                # a tree in a cross alley is drawn (the streams stay put) but not planted
                if not any(abs(x - cx) < w / 2 for cx, w in cfg.cross_alleys):
                    trees.append(tree)
            idx += 1
            x += float(rng.uniform(*cfg.plant_spacing))
    return ys, trees


def crown_centre(tree: TreeSpec, ground_z: float) -> np.ndarray:
    """Centre of the crown ellipsoid: half the crown height above the trunk top, along the lean."""
    top = tree.trunk_top(ground_z)
    return top + np.array([0.0, np.tan(tree.lean), 1.0]) * tree.crown_height / 2.0


def leaf_mesh(tree: TreeSpec, ground_z: float, cfg: OrchardConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Leaf triangles filling the crown, denser towards its surface like a real canopy.

    Returns ``(vertices (3k, 3), faces (k, 3))`` in world coordinates.
    """
    a, c = tree.crown_radius, tree.crown_height / 2.0
    volume = 4.0 / 3.0 * np.pi * a * a * c
    k = int(round(cfg.leaves_per_m3 * volume))
    if k == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    direction = rng.normal(size=(k, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    radial = 1.0 - 0.45 * rng.uniform(size=k) ** 2  # outer shell denser
    centres = crown_centre(tree, ground_z) + direction * radial[:, None] * np.array([a, a, c])
    return leaf_triangles(centres, cfg.leaf_size, rng)


def low_leaf_mesh(tree: TreeSpec, ground_z: float, cfg: OrchardConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Pre-harvest foliage hanging beside the trunk below the crown (seed 003 §4, Fig. 14b).

    ``low_leaves_per_tree`` leaves, uniform over ``±low_foliage_spread`` along the
    row about the trunk, from ``low_foliage_min`` up to the crown, and ±0.25 m across
    the row about the (leaning) trunk axis: they occlude the trunk from the lidar
    and camera as the overhanging foliage of the seed's pre-harvest blocks does.
    No random draws when there are none, so other scenarios are unchanged.
    """
    k = cfg.low_leaves_per_tree
    if k == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    lo = min(cfg.low_foliage_min, tree.trunk_height)
    h = rng.uniform(lo, tree.trunk_height + 0.1, size=k)
    x = tree.x + rng.uniform(-cfg.low_foliage_spread, cfg.low_foliage_spread, size=k)
    y = tree.y + h * np.tan(tree.lean) + rng.uniform(-0.25, 0.25, size=k)
    return leaf_triangles(np.column_stack((x, y, ground_z + h)), cfg.leaf_size, rng)


def leaf_triangles(centres: np.ndarray, size: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """One leaf(-cluster) triangle of side ≈ ``size`` (×0.7–1.3) in a random plane at each of ``centres`` ``(k, 3)``.

    Returns ``(vertices (3k, 3), faces (k, 3))``.
    """
    k = len(centres)
    # each leaf: an equilateral-ish triangle of side ~leaf_size in a random plane
    u = rng.normal(size=(k, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    w = np.cross(u, rng.normal(size=(k, 3)))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    s = size * rng.uniform(0.7, 1.3, size=(k, 1))
    v0 = centres + s * u * 0.577
    v1 = centres + s * (-0.289 * u + 0.5 * w)
    v2 = centres + s * (-0.289 * u - 0.5 * w)
    verts = np.stack((v0, v1, v2), axis=1).reshape(-1, 3)
    faces = np.arange(3 * k, dtype=np.int64).reshape(k, 3)
    return verts, faces


def branch_segments(tree: TreeSpec, ground_z: float, n: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Main scaffold branches: ``(start, end, radius)`` from the trunk top into the crown."""
    top = tree.trunk_top(ground_z)
    out = []
    for _ in range(n):
        az = rng.uniform(0, 2 * np.pi)
        el = rng.uniform(np.radians(25), np.radians(65))
        length = rng.uniform(0.5, 0.9) * min(tree.crown_radius / np.cos(el), tree.crown_height)
        end = top + length * np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)])
        out.append((top, end, float(rng.uniform(0.4, 0.7) * tree.trunk_radius)))
    return out


def tube_mesh(segments: list[tuple[np.ndarray, np.ndarray, float]], sides: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Open tubes (``sides``-gon prisms) along ``(start, end, radius)`` segments, as one triangle mesh.

    Branches go into the crown's mesh rather than being capsule geoms: ray casting
    cost grows with the number of geoms, not with triangles inside one mesh's BVH.
    """
    if not segments:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    verts, faces = [], []
    ang = 2 * np.pi * np.arange(sides) / sides
    for k, (a, b, r) in enumerate(segments):
        axis = (b - a) / np.linalg.norm(b - a)
        helper = np.array([1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.array([0, 1.0, 0])
        u = np.cross(axis, helper)
        u /= np.linalg.norm(u)
        v = np.cross(axis, u)
        ring = r * (np.outer(np.cos(ang), u) + np.outer(np.sin(ang), v))
        verts.append(np.vstack((a + ring, b + ring)))
        base = k * 2 * sides
        i = np.arange(sides)
        j = (i + 1) % sides
        faces.append(np.column_stack((base + i, base + j, base + sides + j)))
        faces.append(np.column_stack((base + i, base + sides + j, base + sides + i)))
    return np.vstack(verts), np.vstack(faces)
