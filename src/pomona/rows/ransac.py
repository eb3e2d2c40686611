"""RANSAC row lines in the xy plane (seed 004 §2.5.2, eq. 29, Fig. 12b), with all hypotheses scored at once.

A hypothesis is the line through two random points (``k = (y2 − y1)/(x2 − x1)``,
``b = y1 − k·x1``); its inliers are the points within ``d_threshold`` (eq. 29); the
hypothesis with the most inliers wins (ties: the first drawn). Hypotheses are drawn
as one ``(H, 2)`` index array and scored as an ``(H, N)`` distance matrix in blocks,
so there is no Python loop over iterations. We keep the seed's two-point
hypotheses but score them with the point–line distance in normal form, so a pair
with ``x2 = x1`` is a vertical line rather than a division by zero. ``refine``
(on by default; the seed stops at the best sample) refits the winner to its
inliers by total least squares and re-takes the inliers once: the two-point line
is only as good as its two points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field

from pomona.config import ConfigModel
from pomona.rows.lines import Line


class RansacConfig(ConfigModel):
    """RANSAC parameters (seed 004 §2.5.2 gives none; ours, BENCHMARKS.md)."""

    iterations: int = Field(100, ge=1, le=100_000, description="hypotheses drawn per row")
    d_threshold: float = Field(0.06, gt=0, description="inlier distance (m), eq. 29")
    min_inliers: int = Field(20, ge=2, description="fewer inliers: no line for this row")
    refine: bool = Field(True, description="refit the best line to its inliers (total least squares)")
    max_slope_deg: float = Field(60.0, gt=0, le=90, description="reject hypotheses steeper than this from x (deg)")
    seed: int = Field(0, description="random seed: the same points give the same line")


@dataclass(frozen=True)
class RansacResult:
    """The winning line, its inlier mask over the input points, and how many hypotheses were valid."""

    line: Line | None
    inliers: np.ndarray
    valid_hypotheses: int


def _tls(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and unit direction of the total-least-squares line through ``xy``."""
    c = xy.mean(axis=0)
    _, _, vt = np.linalg.svd(xy - c, full_matrices=False)
    return c, vt[0]


def fit_row_line(xy: np.ndarray, cfg: RansacConfig | None = None) -> RansacResult:
    """Eq. 29 RANSAC on ``xy`` ``(N, 2)``: the row line with the most inliers, or ``line=None`` with too few."""
    cfg = cfg or RansacConfig()
    xy = np.asarray(xy, dtype=np.float64)
    n = xy.shape[0]
    none = RansacResult(None, np.zeros(n, bool), 0)
    if n < max(2, cfg.min_inliers):
        return none
    rng = np.random.default_rng(cfg.seed)
    i = rng.integers(0, n, size=(cfg.iterations, 2))
    p1, p2 = xy[i[:, 0]], xy[i[:, 1]]
    d = p2 - p1
    length = np.hypot(d[:, 0], d[:, 1])
    ok = (length > 1e-6) & (np.abs(d[:, 1]) <= np.tan(np.radians(cfg.max_slope_deg)) * np.abs(d[:, 0]))
    if not ok.any():
        return none
    p1, d, length = p1[ok], d[ok], length[ok]
    normal = np.column_stack((-d[:, 1], d[:, 0])) / length[:, None]
    c = np.einsum("hj,hj->h", normal, p1)
    counts = np.empty(normal.shape[0], np.int64)
    block = max(1, 2_000_000 // max(n, 1))
    for s in range(0, normal.shape[0], block):  # blocks of hypotheses bound the (H, N) matrix's memory
        dist = np.abs(xy @ normal[s:s + block].T - c[s:s + block])
        counts[s:s + block] = np.count_nonzero(dist < cfg.d_threshold, axis=0)
    best = int(np.argmax(counts))
    inl = np.abs(xy @ normal[best] - c[best]) < cfg.d_threshold
    if cfg.refine and inl.sum() >= 2:
        centre, direction = _tls(xy[inl])
        nrm = np.array([-direction[1], direction[0]])
        inl = np.abs((xy - centre) @ nrm) < cfg.d_threshold
        if inl.sum() >= 2:
            centre, direction = _tls(xy[inl])
            nrm = np.array([-direction[1], direction[0]])
            inl = np.abs((xy - centre) @ nrm) < cfg.d_threshold  # the inliers of the line returned
        p0, dv = centre, direction
    else:
        p0, dv = p1[best], d[best] / length[best]
    steep = abs(dv[1]) > np.tan(np.radians(cfg.max_slope_deg)) * abs(dv[0])  # the refit can turn past the limit
    if inl.sum() < cfg.min_inliers or abs(dv[0]) < 1e-9 or steep:
        return RansacResult(None, inl, int(ok.sum()))
    k = dv[1] / dv[0]
    return RansacResult(Line(float(k), float(p0[1] - k * p0[0])), inl, int(ok.sum()))
