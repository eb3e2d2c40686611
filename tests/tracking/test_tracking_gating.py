"""χ² gate, Euclidean cap and association cost; GNN assignment against brute force."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pomona.tracking.assignment import assign
from pomona.tracking.gating import chi2_gate, gated_costs


def test_chi2_gate_known_quantiles():
    assert chi2_gate(0.99) == pytest.approx(9.2103, abs=1e-4)
    assert chi2_gate(0.95) == pytest.approx(5.9915, abs=1e-4)
    assert chi2_gate(0.95, dof=1) == pytest.approx(1.96**2, abs=1e-3)
    with pytest.raises(ValueError):
        chi2_gate(1.0)


def test_gate_rejects_far_pairs_and_costs_are_d2_plus_log_det():
    S = np.array([[[0.04, 0.0], [0.0, 0.01]]])  # σx = 0.2, σy = 0.1
    z = np.array([[0.4, 0.0], [0.0, 0.4], [0.7, 0.0], [0.1, 0.1]])
    cost = gated_costs(np.zeros((1, 2)), S, z, gate=chi2_gate(0.99))
    # d² = 4, 16, 12.25, 1.25 (x: (x/0.2)², y: (y/0.1)²); gate 9.21 keeps 1st and 4th
    logdet = np.log(0.04 * 0.01)
    assert cost[0, 0] == pytest.approx(4 + logdet)
    assert cost[0, 3] == pytest.approx(1.25 + logdet)
    assert np.isinf(cost[0, 1]) and np.isinf(cost[0, 2])


def test_euclidean_cap_limits_a_wide_gate():
    S = np.array([[[100.0, 0.0], [0.0, 100.0]]])  # a long-coasting track
    z = np.array([[1.0, 0.0], [2.0, 0.0]])
    wide = gated_costs(np.zeros((1, 2)), S, z, gate=9.21)
    capped = gated_costs(np.zeros((1, 2)), S, z, gate=9.21, max_distance=1.5)
    assert np.isfinite(wide).all()
    assert np.isfinite(capped[0, 0]) and np.isinf(capped[0, 1])


def test_uncertain_track_pays_for_its_covariance():
    """Same d² for both tracks, but the coasting (large-S) one costs more."""
    S = np.array([np.eye(2) * 0.01, np.eye(2) * 0.25])
    z_pred = np.array([[0.0, 0.0], [5.0, 0.0]])
    z = np.array([[0.1, 0.0], [5.5, 0.0]])  # d² = 1 for both
    cost = gated_costs(z_pred, S, z, gate=9.21)
    assert cost[1, 1] > cost[0, 0]


def test_prefilter_keeps_every_pair_inside_the_gate():
    """The trace-radius pre-filter must not drop a pair the full d² test accepts."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        T, D = 15, 25
        A = rng.normal(size=(T, 2, 2)) * rng.uniform(0.05, 1.0, (T, 1, 1))
        S = A @ np.swapaxes(A, 1, 2) + 1e-3 * np.eye(2)
        zp, z = rng.uniform(-3, 3, (T, 2)), rng.uniform(-3, 3, (D, 2))
        cost = gated_costs(zp, S, z, gate=9.21)
        y = z[None] - zp[:, None]
        d2 = np.einsum("tdi,tij,tdj->td", y, np.linalg.inv(S), y)
        assert np.array_equal(np.isfinite(cost), d2 <= 9.21)
        ok = d2 <= 9.21
        assert np.allclose(cost[ok], (d2 + np.log(np.linalg.det(S))[:, None])[ok])


def test_empty_inputs():
    assert gated_costs(np.zeros((0, 2)), np.zeros((0, 2, 2)), np.ones((3, 2)), 9.21).shape == (0, 3)
    assert gated_costs(np.zeros((2, 2)), np.tile(np.eye(2), (2, 1, 1)), np.zeros((0, 2)), 9.21).shape == (2, 0)
    r, c = assign(np.zeros((0, 4)))
    assert r.size == c.size == 0
    r, c = assign(np.full((3, 3), np.inf))
    assert r.size == c.size == 0


def test_assignment_never_uses_a_gated_pair():
    inf = np.inf
    # The cheapest total would pair (0,1) and (1,0) if inf were a number; the only valid
    # pairs are (0,0) and (1,1) ... and (1,0) is gated out.
    cost = np.array([[5.0, inf], [inf, 7.0], [inf, inf]])
    r, c = assign(cost)
    assert list(zip(r.tolist(), c.tolist())) == [(0, 0), (1, 1)]
    r, c = assign(np.array([[1.0, inf], [2.0, inf]]))  # both tracks want detection 0
    assert list(zip(r.tolist(), c.tolist())) == [(0, 0)]


def test_assignment_prefers_more_valid_pairs_then_lower_cost():
    """Track 0 is cheapest with detection 0, but taking it would leave track 1 unmatched."""
    cost = np.array([[0.0, 1.0], [0.5, np.inf]])
    r, c = assign(cost)
    assert list(zip(r.tolist(), c.tolist())) == [(0, 1), (1, 0)]


def _brute_force(cost):
    """(most valid pairs, least total cost among them) over all one-to-one assignments."""
    T, D = cost.shape
    best = (0, 0.0)
    for k in range(1, min(T, D) + 1):
        for rows in itertools.combinations(range(T), k):
            for cols in itertools.permutations(range(D), k):
                vals = cost[list(rows), list(cols)]
                if np.isfinite(vals).all() and (k, -vals.sum()) > (best[0], -best[1]):
                    best = (k, vals.sum())
    return best


def test_assignment_is_optimal_against_brute_force():
    rng = np.random.default_rng(11)
    for _ in range(150):
        T, D = rng.integers(1, 5, 2)
        cost = rng.normal(0, 3, (T, D))
        cost[rng.random((T, D)) < 0.45] = np.inf
        r, c = assign(cost)
        assert np.isfinite(cost[r, c]).all()
        assert len(set(r.tolist())) == r.size and len(set(c.tolist())) == c.size
        k, total = _brute_force(cost)
        assert r.size == k
        assert cost[r, c].sum() == pytest.approx(total)
