"""Segmentation of a 2D scan into clusters of points.

Three methods, one output (:class:`pomona.types.Segments`):

* ``breakpoint`` — seed 000 eq. 1: walking the valid points in beam order, a new
  segment starts where the distance between consecutive points exceeds δ
  (default 0.20 m, seed 000 §4.2).
* ``adaptive`` — Borges & Aldon (2004): the threshold grows with range,
  ``D_max = r_{i−1} · sin Δφ / sin(λ − Δφ) + 3σ_r``, so a fixed δ neither splits
  far people (whose points are sparse) nor merges near objects.
* ``dbscan`` — seed 002 §3.3.2 with scikit-learn's DBSCAN on the Cartesian points
  (the seed worked in millimetres: ε = 100 mm is 0.10 m here). Noise points are
  dropped; each cluster's points are kept in beam order.

For a 360° scan the segment that runs over the seam (last beam → first beam) is
joined into one. Segments with fewer than ``min_points`` or more than
``max_points`` points are dropped.

:func:`segment_stack` cuts a stack of scans of one geometry at once (offline
batches, :mod:`pomona.people.batch`) into exactly the segments
:func:`segment_scan` gives each of them. The beam angles' cosines and sines are
computed once per scan geometry.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Literal

import numpy as np
from pydantic import Field

from pomona.config import ConfigModel
from pomona.types import LaserScan, Segments


class SegmentConfig(ConfigModel):
    """Segmentation parameters (defaults: seed 000 breakpoint δ = 0.20 m)."""

    method: Literal["breakpoint", "adaptive", "dbscan"] = "breakpoint"
    delta: float = Field(0.20, gt=0, description="breakpoint threshold δ (m), seed 000 eq. 1")
    adaptive_lambda_deg: float = Field(10.0, gt=0, lt=90, description="Borges & Aldon λ: worst incidence angle")
    adaptive_sigma: float = Field(0.01, ge=0, description="Borges & Aldon σ_r: range noise (m)")
    dbscan_eps: float = Field(0.10, gt=0, description="DBSCAN ε (m); seed 002: 100 mm")
    dbscan_min_samples: int = Field(3, ge=1, description="DBSCAN MinPts (seed 002 used 120 at 0.4–1.2 m)")
    min_points: int = Field(3, ge=1, description="drop segments with fewer points")
    max_points: int = Field(10_000, ge=1, description="drop segments with more points")


@lru_cache(maxsize=64)
def _beam_table(n_beams: int, angle_min: float, angle_increment: float) -> tuple[np.ndarray, np.ndarray]:
    """Bearing of every beam and its ``(cos, sin)`` rows, computed once per scan geometry (read-only)."""
    ang = angle_min + np.arange(n_beams, dtype=np.float64) * angle_increment
    cs = np.column_stack((np.cos(ang), np.sin(ang)))
    ang.setflags(write=False)
    cs.setflags(write=False)
    return ang, cs


def _valid_points(scan: LaserScan) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Beam index, range (float64) and Cartesian point ``(N, 2)`` of every valid beam, in beam order."""
    idx = scan.valid_indices()
    _, cs = _beam_table(scan.n_beams, float(scan.angle_min), float(scan.angle_increment))
    r = scan.ranges.take(idx).astype(np.float64)
    return idx, r, r[:, None] * cs.take(idx, axis=0)


def _full_circle(scan: LaserScan) -> bool:
    """True when the beams cover 360° (the last beam neighbours the first)."""
    return abs(scan.angle_increment) * scan.n_beams >= 2 * math.pi - 1.5 * abs(scan.angle_increment)


def breakpoint_starts(points: np.ndarray, threshold: np.ndarray | float) -> np.ndarray:
    """Indices where a new segment starts: 0, and every i with ``|p_i − p_{i−1}| > threshold``."""
    if len(points) == 0:
        return np.zeros(0, np.int64)
    sq = np.square(points[1:] - points[:-1])
    gaps = np.sqrt(sq[:, 0] + sq[:, 1])  # = np.linalg.norm(np.diff(points, axis=0), axis=1), bit for bit
    starts = np.flatnonzero(gaps > threshold)
    starts += 1
    return np.concatenate((_ZERO, starts))


_ZERO = np.zeros(1, np.int64)


def adaptive_threshold(ranges: np.ndarray, angles: np.ndarray, lambda_deg: float, sigma: float) -> np.ndarray:
    """Borges & Aldon's ``D_max`` between each consecutive pair of points (length N − 1)."""
    dphi = np.abs(np.diff(angles))
    lam = math.radians(lambda_deg)
    dphi = np.minimum(dphi, lam - 1e-6)  # a gap wider than λ can never be bridged
    return ranges[:-1] * np.sin(dphi) / np.sin(lam - dphi) + 3.0 * sigma


def _assemble(scan: LaserScan, beams: np.ndarray, points: np.ndarray, starts: np.ndarray, cfg: SegmentConfig) -> Segments:
    """Filter segments by size and pack the kept ones into a :class:`Segments`."""
    if len(points) == 0:
        return Segments.empty(scan.stamp_ns, scan.frame_id)
    sizes = np.empty_like(starts)
    sizes[:-1] = starts[1:]
    sizes[-1] = len(points)
    sizes -= starts
    keep = (sizes >= cfg.min_points) & (sizes <= cfg.max_points)
    kept = np.count_nonzero(keep)
    if kept == len(keep):
        return Segments(points, beams, starts, scan.stamp_ns, scan.frame_id)
    if kept == 0:
        return Segments.empty(scan.stamp_ns, scan.frame_id)
    take = np.flatnonzero(np.repeat(keep, sizes))  # (take, not a boolean index: 2-D fancy indexing is slow)
    new_starts = np.concatenate((_ZERO, np.cumsum(sizes[keep])[:-1]))
    return Segments(points.take(take, axis=0), beams.take(take), new_starts, scan.stamp_ns, scan.frame_id)


def _join_seam(beams, points, starts, threshold0: float):
    """Rotate a 360° scan so the segment crossing the seam is contiguous."""
    if len(starts) < 2 or np.linalg.norm(points[-1] - points[0]) > threshold0:
        return beams, points, starts
    last = starts[-1]
    order = np.concatenate((np.arange(last, len(points)), np.arange(0, last)))
    new_starts = np.concatenate(([0], starts[1:-1] + (len(points) - last)))
    return beams[order], points[order], new_starts


def segment_scan(scan: LaserScan, cfg: SegmentConfig | None = None) -> Segments:
    """Segment the valid beams of ``scan`` with the configured method."""
    cfg = cfg or SegmentConfig()
    beams, ranges, points = _valid_points(scan)
    if len(points) == 0:
        return Segments.empty(scan.stamp_ns, scan.frame_id)
    if cfg.method == "dbscan":
        return _dbscan(scan, beams, points, cfg)
    if cfg.method == "breakpoint":
        threshold: np.ndarray | float = cfg.delta
        seam = cfg.delta
    else:
        angles = _beam_table(scan.n_beams, float(scan.angle_min), float(scan.angle_increment))[0].take(beams)
        threshold = adaptive_threshold(ranges, angles, cfg.adaptive_lambda_deg, cfg.adaptive_sigma)
        seam = _adaptive_seam(ranges, angles, cfg)
    starts = breakpoint_starts(points, threshold)
    if _full_circle(scan):
        beams, points, starts = _join_seam(beams, points, starts, seam)
    return _assemble(scan, beams, points, starts, cfg)


def segment_stack(ranges: np.ndarray, like: LaserScan, cfg: SegmentConfig | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Segment a stack of scans at once: ``(points, beams, starts, counts)`` of all their segments, flat.

    ``ranges`` ``(S, B)`` are the (preprocessed) ranges of S scans with the geometry of
    ``like`` (beam angles, range limits). The result holds, scan after scan, exactly
    the segments ``segment_scan`` gives each scan — ``points`` ``(N, 2)``, ``beams``
    ``(N,)``, ``starts`` (segment starts into them) — and ``counts`` ``(S,)`` the number
    of segments of each scan. Breakpoint and adaptive methods only (DBSCAN is per scan):
    the breakpoints of all scans are found in one pass, the first valid beam of every
    scan being a breakpoint too.
    """
    cfg = cfg or SegmentConfig()
    if cfg.method == "dbscan":
        raise ValueError("segment_stack: DBSCAN segments scan by scan (use segment_scan)")
    r32 = np.asarray(ranges, np.float32)
    S, B = r32.shape
    with np.errstate(invalid="ignore", over="ignore"):  # LaserScan.valid_mask, every scan at once
        lo, hi = np.float32(like.range_min), np.float32(like.range_max)
        valid = np.isfinite(r32) & (r32 > lo) & (r32 < hi)
    flat = np.flatnonzero(valid)
    scan_of = flat // B
    beams = flat - scan_of * B
    angles, cs = _beam_table(B, float(like.angle_min), float(like.angle_increment))
    r = r32.reshape(-1).take(flat).astype(np.float64)
    points = r[:, None] * cs.take(beams, axis=0)
    first = np.searchsorted(scan_of, np.arange(S + 1))  # each scan's first point, and N
    N = len(points)
    if N == 0:
        return points, beams, np.zeros(0, np.int64), np.zeros(S, np.int64)
    if cfg.method == "breakpoint":
        threshold: np.ndarray | float = cfg.delta
    else:
        angle = angles.take(beams)
        threshold = adaptive_threshold(r, angle, cfg.adaptive_lambda_deg, cfg.adaptive_sigma)
    sq = np.square(points[1:] - points[:-1])
    gaps = np.sqrt(sq[:, 0] + sq[:, 1])  # as breakpoint_starts
    cut = gaps > threshold
    inner = first[(first > 0) & (first < N)]
    cut[inner - 1] = True  # no segment runs from one scan into the next
    starts = np.concatenate((_ZERO, np.flatnonzero(cut) + 1))
    if _full_circle(like):  # the seam of each scan, as segment_scan
        bounds = np.searchsorted(starts, first)
        parts_b, parts_p, parts_s = [], [], []
        for i in range(S):
            p0, p1 = int(first[i]), int(first[i + 1])
            if p1 == p0:
                continue
            seam = cfg.delta if cfg.method == "breakpoint" else _adaptive_seam(r[p0:p1], angle[p0:p1], cfg)
            b, p, st = _join_seam(beams[p0:p1], points[p0:p1], starts[bounds[i]:bounds[i + 1]] - p0, seam)
            parts_b.append(b)
            parts_p.append(p)
            parts_s.append(st + p0)
        beams, points, starts = np.concatenate(parts_b), np.concatenate(parts_p), np.concatenate(parts_s)
    # the size filter of every segment (as _assemble)
    sizes = np.empty_like(starts)
    sizes[:-1] = starts[1:]
    sizes[-1] = N
    sizes -= starts
    keep = (sizes >= cfg.min_points) & (sizes <= cfg.max_points)
    counts = np.bincount(np.searchsorted(first, starts, side="right") - 1, keep, S).astype(np.int64)
    take = np.flatnonzero(np.repeat(keep, sizes))
    new_starts = np.concatenate((_ZERO, np.cumsum(sizes[keep])[:-1])) if np.count_nonzero(keep) else _ZERO[:0]
    return points.take(take, axis=0), beams.take(take), new_starts, counts


def _adaptive_seam(ranges: np.ndarray, angles: np.ndarray, cfg: SegmentConfig) -> float:
    """Borges & Aldon's threshold across the seam of a 360° scan (last valid beam → first)."""
    seam_gap = abs(2 * math.pi - (angles[-1] - angles[0])) if len(angles) > 1 else math.pi
    return float(adaptive_threshold(np.array([ranges[-1], 0.0]), np.array([0.0, seam_gap]),
                                    cfg.adaptive_lambda_deg, cfg.adaptive_sigma)[0])


def _dbscan(scan: LaserScan, beams: np.ndarray, points: np.ndarray, cfg: SegmentConfig) -> Segments:
    from sklearn.cluster import DBSCAN

    labels = DBSCAN(eps=cfg.dbscan_eps, min_samples=cfg.dbscan_min_samples).fit_predict(points)
    kept = labels >= 0
    if not kept.any():
        return Segments.empty(scan.stamp_ns, scan.frame_id)
    lab, b, p = labels[kept], beams[kept], points[kept]
    # clusters ordered by their first beam; points of a cluster in beam order
    first = {int(c): int(b[lab == c].min()) for c in np.unique(lab)}
    rank = {c: i for i, c in enumerate(sorted(first, key=first.get))}
    key = np.array([rank[int(c)] for c in lab])
    order = np.lexsort((b, key))
    lab_sorted = key[order]
    starts = np.concatenate(([0], np.flatnonzero(np.diff(lab_sorted)) + 1)).astype(np.int64)
    return _assemble(scan, b[order], p[order], starts, cfg)
