"""Global-nearest-neighbour (GNN) assignment of detections to tracks.

GNN picks the one-to-one assignment of minimum total cost over the gated cost matrix
(Bar-Shalom, Li & Kirubarajan 2001, §10.2; Blackman & Popoli 1999, §6.4), solved
with ``scipy.optimize.linear_sum_assignment`` (the shortest augmenting path
algorithm of Crouse 2016), as leg_tracker's ``match_detections_to_tracks_GNN`` does.

Gated-out pairs (``inf`` cost) are never assigned. The solver needs a finite matrix, so
they get a big cost ``M`` chosen larger than any possible difference of sums of valid
costs: then the solver first maximises the number of valid pairs and, among those,
minimises their total cost; any pair at ``M`` left in its answer is dropped. Rows and
columns with no valid entry are removed before solving, which keeps the problem
small when most detections are clutter far from every track.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment


def assign(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Matched ``(rows, cols)`` index arrays (int64, sorted by row) of the GNN assignment of ``cost``.

    ``cost`` is ``(T, D)`` with ``inf`` (or NaN) for pairs outside the gate.
    """
    cost = np.asarray(cost, dtype=np.float64)
    empty = np.zeros(0, dtype=np.int64)
    if cost.size == 0:
        return empty, empty
    valid = np.isfinite(cost)
    rows_idx, cols_idx = np.flatnonzero(valid.any(axis=1)), np.flatnonzero(valid.any(axis=0))
    if rows_idx.size == 0:
        return empty, empty
    sub = cost[rows_idx][:, cols_idx]
    ok = valid[rows_idx][:, cols_idx]
    lo, hi = sub[ok].min(), sub[ok].max()
    big = abs(hi) + min(sub.shape) * (hi - lo) + 1.0
    r, c = linear_sum_assignment(np.where(ok, sub, big))
    keep = ok[r, c]
    return rows_idx[r[keep]], cols_idx[c[keep]]
