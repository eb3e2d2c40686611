"""Flat per-point and per-segment arrays of a :class:`~pomona.types.Segments`, shared by the feature families.

Seed 000's torso features (eqs. 4–8) and seed 002's fourteen (Arras et al. 2007)
start from the same quantities: each point's segment label, the end points and
chord of every segment, the points relative to their segment's first point and
their signed distance from the chord, the steps ``p_{i+1} − p_i`` between
consecutive points, and, at interior points, the triangle ``(p_{i−1}, p_i,
p_{i+1})``. :class:`SegmentArrays` computes them once, over all segments of a
scan (or of a batch of scans) at once, for :func:`~pomona.people.features_torso.torso_features`
and :func:`~pomona.people.features_arras.arras_features`.

A scan has ~1,000 points in ~12 segments, so a feature family costs the number of
passes over the points (each ~0.5–2 µs), not the segment count; sharing these
passes is what this module is for. Every quantity is computed with the same
operations in the same order as the straightforward per-feature code
(``tests/people/reference_stages.py``), so the numbers are the same to the bit.
"""

from __future__ import annotations

import numpy as np

from pomona.types import Segments


class SegmentArrays:
    """Quantities of the segments of ``seg`` shared by the torso and Arras features.

    N points, m segments; "per point" arrays have length N, per-step ones N − 1 (step
    i joins points i and i + 1 of the flat array), per-interior ones N − 2 (entry i is
    point i + 1 with both neighbours).

    * ``m``, ``N``, ``starts``, ``stops`` (m), ``sizes`` (m, int64), ``n`` (m, float64), ``lab`` (N): segment
      of each point
    * ``P`` (2, N): the coordinates as rows ``x``, ``y``; ``first``, ``last`` (2, m): each segment's first
      and last point (``x1``, ``y1``, ``xn``, ``yn``)
    * ``chord`` (2, m): ``p_n − p_1`` (``chx``, ``chy``); ``width`` (m) its length ``|p_n − p_1|``
    * ``first_pt`` (2, N): each point's segment's first point (``x1l``, ``y1l``); ``rel`` (2, N):
      ``p_i − p_1`` (``lx``, ``ly``: the points relative to their segment's first point)
    * ``side`` (N): ``(p_n − p_1) × (p_i − p_1)`` — the signed distance from the chord times its length
    * ``steps`` (2, N − 1): ``p_{i+1} − p_i`` (``vx``, ``vy``), ``step`` its length; ``inside`` (N − 1) true
      when both points are in one segment; ``step_sum`` (m): Σ of a segment's step lengths (seed 000's girth)
    * ``interior``, ``lab_int`` (N − 2): true where the point and both neighbours are in one segment, and the
      point's segment; ``spans`` (2, N − 2): ``p_{i+1} − p_{i−1}`` (``wx``, ``wy``); ``tri`` (N − 2): the
      product of the three side lengths ``|p_i − p_{i−1}| |p_{i+1} − p_i| |p_{i+1} − p_{i−1}|``
    * ``sort_labels`` (N), ``sort_groups``: how to sort values within segments (:meth:`group_sorts`)
    """

    def __init__(self, seg: Segments) -> None:
        """Compute the arrays of ``seg`` (which must have at least one segment)."""
        p = seg.points
        m, N = len(seg), p.shape[0]
        starts = seg.starts
        self.m, self.N, self.starts = m, N, starts
        stops = np.empty(m, np.int64)
        stops[:-1] = starts[1:]
        stops[-1] = N
        self.stops = stops
        self.sizes = sizes = stops - starts
        self.n = sizes.astype(np.float64)
        self.lab = lab = np.repeat(np.arange(m), sizes)
        self.P = P = np.ascontiguousarray(p.T)  # rows x, y
        self.x, self.y = P[0], P[1]
        self.first = first = P.take(starts, axis=1)  # (2, m)
        self.last = last = P.take(stops - 1, axis=1)
        self.x1, self.y1, self.xn, self.yn = first[0], first[1], last[0], last[1]
        self.chord = chord = last - first
        self.chx, self.chy = chord[0], chord[1]
        sq = chord * chord
        self.width = np.sqrt(sq[0] + sq[1])
        self.first_pt = first_pt = first.take(lab, axis=1)  # (2, N)
        self.x1l, self.y1l = first_pt[0], first_pt[1]
        self.rel = rel = P - first_pt
        self.lx, self.ly = rel[0], rel[1]
        cross = chord.take(lab, axis=1) * rel[::-1]  # (chx ly, chy lx)
        self.side = cross[0] - cross[1]
        # steps between consecutive points (the last step of a segment crosses into the next)
        self.steps = steps = P[:, 1:] - P[:, :-1]
        self.vx, self.vy = steps[0], steps[1]
        sq = steps * steps
        self.step = d = np.sqrt(sq[0] + sq[1])
        self.inside = inside = lab[1:] == lab[:-1]
        self.step_sum = np.bincount(lab[:-1], np.where(inside, d, 0.0), m)
        # triangles at the interior points
        self.interior = inside[:-1] & inside[1:]
        self.lab_int = lab[1:-1]
        self.spans = spans = P[:, 2:] - P[:, :-2]
        self.wx, self.wy = spans[0], spans[1]
        sq = spans * spans
        self.tri = d[:-1] * d[1:] * np.sqrt(sq[0] + sq[1])
        # the segment labels, and the point ranges, of the within-segment sorts (see group_sorts)
        self.sort_labels: np.ndarray = lab
        self.sort_groups: list[tuple[int, int]] | None = None

    def group_sorts(self, point_bounds: np.ndarray, first_segment: np.ndarray) -> None:
        """Sort within segments group by group, as if each group of segments were alone (a batch of scans).

        ``point_bounds`` (G + 1) are the first point of each group and N; ``first_segment``
        (G) the index of each group's first segment. Features that sort within segments
        (the Arras median deviation) then give every group exactly the numbers it gets
        when computed on its own.
        """
        bounds = np.asarray(point_bounds, np.int64)
        counts = np.diff(bounds)
        local = self.lab - np.repeat(np.asarray(first_segment, np.int64), counts)
        self.sort_labels = local
        self.sort_groups = [(int(b0), int(b1)) for b0, b1 in zip(bounds[:-1], bounds[1:]) if b1 > b0]
