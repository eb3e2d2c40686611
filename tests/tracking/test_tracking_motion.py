"""Motion models: CV F/Q against hand values, Q's consistency in time, CT against a circle and CV."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.tracking.motion import ConstantVelocity, cv_process_noise, cv_transition, position_matrix
from pomona.tracking.turn import ConstantTurn, _ratios, ct_process_noise, ct_transition


def test_cv_transition_and_noise_hand_values():
    F = cv_transition(0.5)
    assert np.array_equal(F, [[1, 0, 0.5, 0], [0, 1, 0, 0.5], [0, 0, 1, 0], [0, 0, 0, 1]])
    Q = cv_process_noise(2.0, 1.5)  # q = 2.25: T³/3 = 8/3, T²/2 = 2, T = 2
    q = 2.25
    expected = q * np.array([[8 / 3, 0, 2, 0], [0, 8 / 3, 0, 2], [2, 0, 2, 0], [0, 2, 0, 2]])
    assert np.allclose(Q, expected)
    assert np.all(np.linalg.eigvalsh(Q) > 0)
    assert np.array_equal(cv_process_noise(0.0, 1.5), np.zeros((4, 4)))


def test_cv_noise_is_consistent_under_split_intervals():
    """Continuous white-noise acceleration: predicting by a then b equals predicting by a + b."""
    a, b, s = 0.03, 0.07, 1.2
    Fb = cv_transition(b)
    two_steps = Fb @ cv_process_noise(a, s) @ Fb.T + cv_process_noise(b, s)
    assert np.allclose(two_steps, cv_process_noise(a + b, s))


def test_cv_predict_moves_all_tracks_at_once():
    m = ConstantVelocity(accel_std=1.0)
    x = np.array([[0.0, 0.0, 1.0, 2.0], [5.0, 5.0, -1.0, 0.0]])
    P = np.stack([np.eye(4), 2 * np.eye(4)])
    x1, P1 = m.predict(x, P, 0.5)
    assert np.allclose(x1, [[0.5, 1.0, 1.0, 2.0], [4.5, 5.0, -1.0, 0.0]])
    F, Q = cv_transition(0.5), cv_process_noise(0.5, 1.0)
    assert np.allclose(P1[1], F @ (2 * np.eye(4)) @ F.T + Q)


def test_cv_initiate():
    x, P = ConstantVelocity(init_velocity_std=0.8).initiate(np.array([[1.0, 2.0]]), 0.1)
    assert np.array_equal(x, [[1.0, 2.0, 0.0, 0.0]])
    assert np.allclose(np.diag(P[0]), [0.01, 0.01, 0.64, 0.64])


def test_position_matrix():
    assert np.array_equal(position_matrix(5) @ np.arange(5.0), [0.0, 1.0])


def test_ct_quarter_circle():
    """Speed 1 m/s, ω = π/2 rad/s for 1 s: a quarter circle of radius 2/π to (2/π, 2/π), heading +y."""
    x, _ = ct_transition(np.array([[0.0, 0.0, 1.0, 0.0, np.pi / 2]]), 1.0)
    r = 2 / np.pi
    assert np.allclose(x, [[r, r, 0.0, 1.0, np.pi / 2]], atol=1e-12)


@pytest.mark.parametrize("w", [0.0, 1e-9, -1e-7])
def test_ct_reduces_to_cv_at_zero_turn_rate(w):
    rng = np.random.default_rng(1)
    x4 = rng.normal(size=(6, 4))
    x5 = np.column_stack((x4, np.full(6, w)))
    A = rng.normal(size=(6, 4, 4))
    P4 = A @ np.swapaxes(A, 1, 2) + np.eye(4)
    P5 = np.zeros((6, 5, 5))
    P5[:, :4, :4] = P4
    P5[:, 4, 4] = 1e-12  # (almost) no turn-rate uncertainty
    ct = ConstantTurn(accel_std=1.3, turn_accel_std=1e-9)
    cv = ConstantVelocity(accel_std=1.3)
    xc, Pc = ct.predict(x5, P5, 0.1)
    xv, Pv = cv.predict(x4, P4, 0.1)
    assert np.allclose(xc[:, :4], xv, atol=1e-9)
    assert np.allclose(Pc[:, :4, :4], Pv, atol=1e-8)


@pytest.mark.parametrize("w", [0.0, 3e-5, 0.7, -2.0])
def test_ct_jacobian_matches_finite_differences(w):
    x0 = np.array([1.0, -2.0, 0.8, -0.6, w])
    dt = 0.25
    _, J = ct_transition(x0[None], dt)
    eps = 1e-6
    num = np.zeros((5, 5))
    for k in range(5):
        e = np.zeros(5)
        e[k] = eps
        num[:, k] = (ct_transition((x0 + e)[None], dt)[0][0] - ct_transition((x0 - e)[None], dt)[0][0]) / (2 * eps)
    assert np.allclose(J[0], num, atol=1e-7)


def test_ct_taylor_branch_matches_exact_ratios_below_threshold():
    """Just inside the Taylor branch (|ωT| < 1e-4) the series equal the exact ratios."""
    dt, w = 1.0, np.array([0.99e-4, -0.5e-4])
    s, c, A, B, dA, dB = _ratios(w, dt)
    assert np.allclose(A, np.sin(w * dt) / w, rtol=0, atol=1e-13)
    assert np.allclose(B, (1 - np.cos(w * dt)) / w, rtol=0, atol=1e-12)
    assert np.allclose(dA, (dt * np.cos(w * dt) * w - np.sin(w * dt)) / w**2, rtol=0, atol=1e-6)
    assert np.allclose(dB, dt**2 / 2 - w**2 * dt**4 / 8, rtol=0, atol=1e-12)


def test_ct_process_noise():
    Q = ct_process_noise(0.2, 1.0, 0.5)
    assert np.allclose(Q[:4, :4], cv_process_noise(0.2, 1.0))
    assert Q[4, 4] == pytest.approx(0.25 * 0.2)
    assert np.all(Q[4, :4] == 0)


def test_ct_initiate():
    x, P = ConstantTurn(init_turn_rate_std=0.3).initiate(np.array([[1.0, 2.0], [3.0, 4.0]]), 0.1)
    assert x.shape == (2, 5) and np.all(x[:, 2:] == 0)
    assert P[1, 4, 4] == pytest.approx(0.09)
