"""Seed 000's six torso features (§3.2, eqs. 4–8), vectorised over all segments of a scan.

For a segment of points ``p_1 … p_n`` (beam order):

* ``girth``  G = Σ |p_i p_{i+1}|                      (eq. 4, the polyline length)
* ``width``  W = |p_1 p_n|                             (eq. 5, the chord)
* ``depth``  D = max_i |p_1p_n × p_1p_i| / |p_1p_n|    (eq. 6, farthest distance from the chord)
* ``curvature`` k̄ = mean over interior points of k_i = 4A / (d_A d_B d_C), the
  curvature of the circle through three consecutive points (eq. 7). The paper
  writes Σ but names it the *average* curvature, and its Table 6 values (human
  2.65 m⁻¹, leaves 45.7 m⁻¹) are those of a mean, so we take the mean.
* ``angle``  θ = the angle at the farthest point p_f (the one defining D) between
  the lines to p_1 and to p_n: θ = arccos((p_f p_1 · p_f p_n) / (|p_f p_1| |p_f p_n|)).
  Eq. 8 as printed has a typo (|a|·|b| over itself); this is the reading its text
  gives ("the angle formed between the lines connecting the farthest point to the
  first point and the last point").
* ``width_girth`` W/G, the circularity the seed adds (1 for a straight line,
  2/π for a semicircle).

Degenerate segments: one point → G = W = D = k̄ = 0, θ = π, W/G = 1; two points
→ D = k̄ = 0, θ = π, W/G = 1 (a straight segment). All values are finite.
Units: metres, m⁻¹ and radians (the seed's tables use mm and degrees).

The per-point arrays (steps, chords, signed distances from the chord, triangles)
come from :class:`~pomona.people.segment_arrays.SegmentArrays`, shared with the
Arras features; the numbers are those of the straightforward code, bit for bit
(``tests/people/test_fast_equals_reference.py``).
"""

from __future__ import annotations

import numpy as np

from pomona.people.segment_arrays import SegmentArrays
from pomona.types import Segments

TORSO_FEATURES: tuple[str, ...] = ("girth", "width", "depth", "curvature", "angle", "width_girth")
SEED_SYMBOLS = {"girth": "G", "width": "W", "depth": "D", "curvature": "k", "angle": "θ", "width_girth": "W/G"}


def _segment_max_index(values: np.ndarray, starts: np.ndarray, seg_of_point: np.ndarray) -> np.ndarray:
    """Index (into the flat arrays) of the first maximum of ``values`` within each segment."""
    seg_max = np.maximum.reduceat(values, starts)
    idx = np.flatnonzero(values >= seg_max[seg_of_point])
    return idx[np.searchsorted(idx, starts)]  # the first hit at or after each segment's start


def torso_features(seg: Segments, arrays: SegmentArrays | None = None) -> np.ndarray:
    """The six seed-000 features ``(len(seg), 6)`` in :data:`TORSO_FEATURES` order.

    ``arrays`` are the segments' :class:`~pomona.people.segment_arrays.SegmentArrays`
    when the caller has them already (they are shared with the Arras features).
    """
    m = len(seg)
    if m == 0:
        return np.zeros((0, len(TORSO_FEATURES)))
    a = SegmentArrays(seg) if arrays is None else arrays
    out = np.empty((len(TORSO_FEATURES), m))  # one row per feature, transposed at the end

    # girth: consecutive distances within segments (eq. 4); width: the chord (eq. 5)
    girth = out[0] = a.step_sum
    width = out[1] = a.width

    # depth: distance of each point from its segment's chord (0 where the chord is a point), eq. 6
    cross = np.abs(a.side)
    if np.count_nonzero(width > 1e-12) == m:
        dist = cross / width[a.lab]
    else:
        w = width[a.lab]
        dist = np.divide(cross, w, out=np.zeros_like(cross), where=w > 1e-12)
    far = _segment_max_index(dist, a.starts, a.lab)
    out[2] = dist[far]

    # curvature: circumcircle curvature 4A/(abc) at every interior point, eq. 7 (mean reading)
    if a.N >= 3:
        ux, uy = a.vx[:-1], a.vy[:-1]
        area2 = np.abs(ux * a.wy - uy * a.wx)
        prod = a.tri
        with np.errstate(divide="ignore", invalid="ignore"):
            k = np.where(a.interior & (prod > 1e-15), 2.0 * area2 / prod, 0.0)  # 4A = 2·|cross|
        curv_sum = np.bincount(a.lab_int, k, m)
    else:
        curv_sum = np.zeros(m)
    n_inner = np.maximum(a.sizes - 2, 0)
    np.divide(curv_sum, n_inner, out=out[3], where=n_inner > 0)
    out[3][n_inner <= 0] = 0.0

    # angle at the farthest point between the lines to the first and last point (eq. 8, as its text reads)
    xf, yf = a.x[far], a.y[far]
    ux, uy = a.x1 - xf, a.y1 - yf
    vx, vy = a.xn - xf, a.yn - yf
    nu, nv = np.sqrt(ux * ux + uy * uy), np.sqrt(vx * vx + vy * vy)
    ok = (nu > 1e-12) & (nv > 1e-12)
    cosang = np.divide(ux * vx + uy * vy, nu * nv, out=np.full(m, -1.0), where=ok)
    np.arccos(np.clip(cosang, -1.0, 1.0), out=out[4])

    long = girth > 1e-12
    np.divide(width, girth, out=out[5], where=long)  # W/G
    out[5][~long] = 1.0
    return np.ascontiguousarray(out.T)
