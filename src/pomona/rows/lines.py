"""Lines in the xy plane of ``O3d``: ``y = k·x + b`` (seed 004 eqs. 23–25, 29–30).

The seed writes every line by slope and intercept; so do our outputs. The maths
that must not break when a row runs across the robot (a U-turn) uses the
point-direction form underneath.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Line:
    """``y = k·x + b`` in the xy plane of ``O3d`` (x forward, y left)."""

    k: float
    b: float

    @property
    def angle(self) -> float:
        """Direction of the line (rad), ``atan(k)``, in (−π/2, π/2)."""
        return float(np.arctan(self.k))

    def offset(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Signed distance ``(y − k·x − b)/√(k² + 1)`` (positive on the left, +y side); eq. 29 without the ``|·|``."""
        return (np.asarray(y) - self.k * np.asarray(x) - self.b) / np.sqrt(self.k * self.k + 1.0)

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Eq. 29: ``|k·x − y + b| / √(k² + 1)``."""
        return np.abs(self.offset(x, y))

    def transformed(self, rot2: np.ndarray, trans2: np.ndarray) -> Line:
        """Eq. 23: the line after the map ``p' = R·p + t`` of the plane, via its points ``(0, b)`` and ``(1, k + b)``.

        (Only the two points are moved, as in the seed; a map that turns the line to
        vertical gives an infinite slope — callers keep rotations within ±90°.)
        """
        p = np.array([[0.0, self.b], [1.0, self.k + self.b]]) @ np.asarray(rot2).T + np.asarray(trans2)
        dx = p[1, 0] - p[0, 0]
        k = (p[1, 1] - p[0, 1]) / dx if abs(dx) > 1e-12 else np.copysign(1e12, p[1, 1] - p[0, 1])
        return Line(float(k), float(p[0, 1] - k * p[0, 0]))


def mid_line(left: Line, right: Line) -> Line:
    """Eq. 30: the navigation line, the mean of the left and right row lines' parameters."""
    return Line(0.5 * (left.k + right.k), 0.5 * (left.b + right.b))


def split_rows(xy: np.ndarray, line: Line, width: float, *, outer: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. 24–25: masks of the left (``y > k·x + b``) and right row points within ``W_tr`` of the predicted centre line.

    ``outer=True`` is the seed's §3.2.4 variant: the rows beyond, ``W_tr < d < 2·W_tr``.
    """
    xy = np.asarray(xy)
    off = line.offset(xy[:, 0], xy[:, 1])
    d = np.abs(off)
    band = (d > width) & (d < 2 * width) if outer else d < width
    return band & (off > 0), band & (off < 0)
