"""The lidar signature (width, depth, intensity) and the LidarVerifier's standardised distance."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.follow.config import VerifierConfig
from pomona.follow.verify import LidarVerifier, lidar_signature
from tests.follow.synthetic import VERIFIER

SIG = np.array([0.40, 0.15, 100.0])  # the target: 0.40 m wide, 0.15 m deep, intensity 100
SD = np.array([0.06, 0.06, 0.1])  # identical learned signatures: MAD 0, σ = the min_std floor


def _taught(n: int = 8, cfg: VerifierConfig | None = None) -> LidarVerifier:
    """A verifier that learned ``n`` identical signatures SIG."""
    v = LidarVerifier(cfg or VERIFIER)
    for _ in range(n):
        v.learn(SIG.copy())
    return v


# ---------------------------------------------------------------- signature
def test_signature_of_a_segment_across_the_line_of_sight():
    """Points at x = 2, y ∈ [−0.2, 0.2] seen from the origin: width 0.4, depth 0, mean intensity."""
    pts = np.column_stack((np.full(9, 2.0), np.linspace(-0.2, 0.2, 9)))
    inten = np.arange(9.0) * 10.0  # mean 40
    sig = lidar_signature(pts, inten, np.array([2.0, 0.0]), radius=0.3)
    np.testing.assert_allclose(sig, [0.4, 0.0, 40.0], atol=1e-12)


def test_signature_of_a_segment_along_the_line_of_sight():
    """Points at x = 0, y ∈ [1.9, 2.1] (along the line of sight to (0, 2)): width 0, depth 0.2, intensity NaN."""
    pts = np.column_stack((np.zeros(5), np.linspace(1.9, 2.1, 5)))
    sig = lidar_signature(pts, None, np.array([0.0, 2.0]), radius=0.3)
    assert sig[0] == pytest.approx(0.0, abs=1e-12)
    assert sig[1] == pytest.approx(0.2)
    assert np.isnan(sig[2])  # no intensities


def test_signature_of_a_rotated_box_uses_the_line_of_sight():
    """A 0.3 × 0.1 box's corners at 45°: width (across the bearing) 0.3, depth (along it) 0.1."""
    u = np.array([1.0, 1.0]) / np.sqrt(2.0)
    n = np.array([-u[1], u[0]])
    c = 2.0 * u
    corners = np.array([c + a * n + b * u for a in (-0.15, 0.15) for b in (-0.05, 0.05)])
    sig = lidar_signature(corners, np.full(4, 7.0), c, radius=0.3)
    np.testing.assert_allclose(sig, [0.3, 0.1, 7.0], atol=1e-12)


def test_signature_ignores_points_beyond_the_radius():
    """A far point (0.5 m from the centre, radius 0.3) does not widen the signature."""
    pts = np.column_stack((np.full(9, 2.0), np.linspace(-0.2, 0.2, 9)))
    pts = np.vstack((pts, [[2.0, 0.5]]))
    sig = lidar_signature(pts, np.r_[np.ones(9), 1000.0], np.array([2.0, 0.0]), radius=0.3)
    np.testing.assert_allclose(sig, [0.4, 0.0, 1.0], atol=1e-12)


def test_signature_needs_min_points():
    """3 points within the radius with min_points 4: None; 4 points: a signature."""
    pts = np.array([[2.0, -0.1], [2.0, 0.0], [2.0, 0.1], [5.0, 5.0]])
    assert lidar_signature(pts, None, np.array([2.0, 0.0]), 0.3, min_points=4) is None
    pts[3] = [2.0, 0.2]
    assert lidar_signature(pts, None, np.array([2.0, 0.0]), 0.3, min_points=4) is not None
    assert lidar_signature(np.zeros((0, 2)), None, np.array([2.0, 0.0]), 0.3) is None


# ---------------------------------------------------------------- verifier
def test_verifier_is_not_ready_before_min_history():
    """7 signatures (< min_history 8): not ready; the 8th makes it ready; reset forgets them."""
    v = _taught(7)
    assert not v.ready()
    v.learn(SIG)
    assert v.ready()
    v.reset()
    assert not v.ready()


def test_verifier_distance_is_the_standardised_rms():
    """Width 0.46 (one σ = 0.06 off), rest equal: d = √(1²/3) = 0.577; accepted (≤ 4.5)."""
    v = _taught()
    verdict = v.verify([SIG + np.array([0.06, 0.0, 0.0])])
    assert verdict.distance == pytest.approx(np.sqrt(1 / 3))
    assert verdict.accepted


def test_verifier_rejects_a_clearly_different_width():
    """Width 0.94 (9 σ off): d = √(81/3) = 5.196 > 4.5: rejected."""
    v = _taught()
    verdict = v.verify([SIG + np.array([9 * 0.06, 0.0, 0.0])] * 3)
    assert verdict.distance == pytest.approx(np.sqrt(27.0))
    assert not verdict.accepted


def test_verifier_factor_makes_it_lenient():
    """The same 5.196 distance is accepted with factor 2 (≤ 9.0) but not with 1.1 (≤ 4.95)."""
    v = _taught()
    cand = [SIG + np.array([9 * 0.06, 0.0, 0.0])]
    assert v.verify(cand, factor=2.0).accepted
    assert not v.verify(cand, factor=1.1).accepted


def test_verifier_uses_the_median_of_the_candidate_samples():
    """One wild sample of three does not move the candidate's median signature."""
    v = _taught()
    cand = [SIG + [0.06, 0.0, 0.0], SIG + [0.06, 0.0, 0.0], np.array([5.0, 5.0, 5000.0])]
    assert v.verify(cand).distance == pytest.approx(np.sqrt(1 / 3))


def test_verifier_learned_spread_sets_sigma():
    """Learned widths 0.2, 0.4, 0.6 (median 0.4, MAD 0.2, σ = 0.2965): a width 0.7 is z = 1.012 off."""
    v = LidarVerifier(VERIFIER)
    for w in (0.2, 0.4, 0.6):
        v.learn(np.array([w, 0.15, 100.0]))
    sigma = 1.4826 * 0.2
    d = v.distance([np.array([0.7, 0.15, 100.0])])
    assert d == pytest.approx(np.sqrt((0.3 / sigma) ** 2 / 3))


def test_verifier_skips_features_missing_in_the_candidate():
    """A candidate without intensity (NaN) is compared on width and depth only: √((1² + 0²)/2)."""
    v = _taught()
    assert v.distance([np.array([0.46, 0.15, np.nan])]) == pytest.approx(np.sqrt(0.5))


def test_verifier_without_intensities_compares_shape():
    """A target learned without intensities (NaN) still compares width and depth."""
    v = LidarVerifier(VERIFIER)
    for _ in range(8):
        v.learn(np.array([0.4, 0.15, np.nan]))
    assert v.distance([np.array([0.4, 0.27, np.nan])]) == pytest.approx(np.sqrt(4 / 2))


def test_verifier_with_nothing_to_compare_rejects():
    """No candidate samples, or nothing learned: distance inf, not accepted."""
    assert LidarVerifier(VERIFIER).verify([SIG]).distance == np.inf
    verdict = _taught().verify([])
    assert verdict.distance == np.inf and not verdict.accepted


def test_verifier_history_is_a_running_window():
    """With history 5 the old signatures are forgotten: after 5 new ones the target's width is the new one."""
    v = LidarVerifier(VERIFIER.model_copy(update={"history": 5, "min_history": 2}))
    for _ in range(5):
        v.learn(np.array([0.4, 0.15, 100.0]))
    for _ in range(5):
        v.learn(np.array([0.8, 0.15, 100.0]))
    assert v.distance([np.array([0.8, 0.15, 100.0])]) == pytest.approx(0.0)
