"""Planar zone and line tests for counting: point in polygon and directed line crossings.

* :func:`points_in_polygon` — even–odd rule by ray casting (Shimrat, *Algorithm 112:
  position of point relative to polygon*, CACM 1962), vectorised over points × edges.
  Points exactly on an edge may fall either side.
* :func:`crossing_signs` — whether each step ``p0 → p1`` crosses the directed segment
  ``a → b``, and which way: ``+1`` from its right side to its left side (the left is
  where the 2D cross product ``(b − a) × (p − a)`` is positive, i.e. counter-clockwise
  of ``a → b``), ``−1`` from left to right, ``0`` when it does not cross. A point on the
  line counts as right of it, so a step that stops on the line and then carries on is
  counted once. Example: ``a = (0, 0)``, ``b = (1, 0)``: walking from ``y < 0`` to
  ``y > 0`` between ``x = 0`` and ``x = 1`` is ``+1``.
"""

from __future__ import annotations

import numpy as np


def as_polygon(vertices: np.ndarray) -> np.ndarray:
    """Validate a polygon: ``(K, 2)`` finite vertices, ``K >= 3`` (closed implicitly)."""
    poly = np.asarray(vertices, dtype=np.float64)
    if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3 or not np.isfinite(poly).all():
        raise ValueError(f"a zone polygon needs at least 3 finite (x, y) vertices, got shape {poly.shape}")
    return poly


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Boolean ``(N,)``: which of the ``(N, 2)`` points are inside ``polygon`` (even–odd rule)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    poly = as_polygon(polygon)
    x0, y0 = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    px, py = pts[:, :1], pts[:, 1:]
    straddle = (y0 > py) != (y1 > py)  # edge spans the horizontal ray through the point
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
    return np.count_nonzero(straddle & (px < x_cross), axis=1) % 2 == 1


def _cross(o: np.ndarray, a: np.ndarray, p: np.ndarray) -> np.ndarray:
    """2D cross product ``(a − o) × (p − o)`` (broadcasts over rows)."""
    return (a[..., 0] - o[..., 0]) * (p[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (p[..., 0] - o[..., 0])


def crossing_signs(p0: np.ndarray, p1: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(N,)`` int: +1 / −1 / 0 for each step ``p0[i] → p1[i]`` across the directed segment ``a → b``."""
    p0 = np.asarray(p0, dtype=np.float64).reshape(-1, 2)
    p1 = np.asarray(p1, dtype=np.float64).reshape(-1, 2)
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    left0, left1 = _cross(a, b, p0) > 0, _cross(a, b, p1) > 0
    # the segment a-b must meet the line through the step: a and b not strictly on one side
    within = _cross(p0, p1, a) * _cross(p0, p1, b) <= 0
    sign = np.where(left1, 1, -1)
    return np.where((left0 != left1) & within, sign, 0).astype(np.int64)
