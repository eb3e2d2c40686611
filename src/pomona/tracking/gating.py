"""Validation gate and association cost between predicted tracks and detections.

A detection ``z`` is *inside the gate* of a track with predicted measurement ``ẑ`` and
innovation covariance ``S`` when ``d² = (z − ẑ)ᵀ S⁻¹ (z − ẑ) ≤ γ``, where ``γ`` is the
chi-square quantile of the gate probability ``P_G`` with 2 degrees of freedom
(Bar-Shalom, Li & Kirubarajan 2001, §5.4.2, eq. 5.4.2-6; ``P_G = 0.99`` gives
``γ = 9.21``). An optional Euclidean radius caps the gate of tracks whose covariance
has grown while coasting, so a long-lost track cannot claim a detection far away.

The association cost of a gated pair is the negative log-likelihood up to a
constant, ``d² + ln |S|`` (Blackman & Popoli, *Design and Analysis of Modern Tracking
Systems*, 1999, §6.3, the "generalised" statistical distance): with ``d²`` alone an
uncertain coasting track looks close to every detection and steals the detection of
a well-tracked neighbour; the ``ln |S|`` term charges it for its uncertainty.
Gated-out pairs cost ``+inf``.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2


def chi2_gate(probability: float, dof: int = 2) -> float:
    """Gate threshold ``γ`` on ``d²``: the ``probability`` quantile of χ² with ``dof`` degrees of freedom."""
    if not 0.0 < probability < 1.0:
        raise ValueError(f"gate probability must be in (0, 1), got {probability}")
    return float(chi2.ppf(probability, dof))


def gated_costs(
    z_pred: np.ndarray,
    S: np.ndarray,
    z: np.ndarray,
    gate: float,
    max_distance: float | None = None,
) -> np.ndarray:
    """Cost matrix ``(T, D)`` of ``T`` predicted positions ``(T, 2)`` with covariances ``S`` ``(T, 2, 2)``
    against ``D`` detections ``(D, 2)``: ``d² + ln|S|`` inside the gate, ``inf`` outside.

    The gate ellipse of a track lies inside the circle of radius² ``γ·trace(S)`` (the
    largest eigenvalue is at most the trace), so a cheap Euclidean test over all pairs
    keeps the candidates and ``d²`` is computed for those only.
    """
    cost = np.full((z_pred.shape[0], z.shape[0]), np.inf)
    if cost.size == 0:
        return cost
    dx = z[None, :, 0] - z_pred[:, None, 0]
    dy = z[None, :, 1] - z_pred[:, None, 1]
    r2 = gate * (S[:, 0, 0] + S[:, 1, 1])
    if max_distance is not None:
        r2 = np.minimum(r2, max_distance * max_distance)
    ti, di = np.nonzero(dx * dx + dy * dy <= r2[:, None])
    if ti.size == 0:
        return cost
    a, b, c, d = S[ti, 0, 0], S[ti, 0, 1], S[ti, 1, 0], S[ti, 1, 1]
    det = a * d - b * c
    ex, ey = dx[ti, di], dy[ti, di]
    d2 = (d * ex * ex - (b + c) * ex * ey + a * ey * ey) / det  # νᵀ S⁻¹ ν with the closed-form inverse
    ok = d2 <= gate
    cost[ti[ok], di[ok]] = d2[ok] + np.log(det[ok])
    return cost
