"""Kalman filter equations against a hand-computed scalar case and against each other."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.tracking import kalman
from pomona.tracking.motion import cv_process_noise, cv_transition, position_matrix


def test_scalar_kalman_by_hand():
    """1-D random walk: x=1, P=4, F=1, Q=1, z=3, R=5 → x⁻=1, P⁻=5, S=10, W=0.5, x=2, P=2.5."""
    F, Q, H, R = np.eye(1), np.eye(1), np.eye(1), 5 * np.eye(1)
    x, P = kalman.predict(np.array([1.0]), np.array([[4.0]]), F, Q)
    assert x[0] == 1.0 and P[0, 0] == 5.0
    y, S = kalman.innovation(x, P, np.array([3.0]), H, R)
    assert y[0] == 2.0 and S[0, 0] == 10.0
    assert kalman.mahalanobis_sq(y, S) == pytest.approx(0.4)
    x, P = kalman.update(x, P, np.array([3.0]), H, R)
    assert x[0] == pytest.approx(2.0) and P[0, 0] == pytest.approx(2.5)


def test_cv_position_update_by_hand():
    """P = I, R = I, z − x = (2, 0): gain ½ on position, 0 on velocity (uncorrelated)."""
    H, R = position_matrix(4), np.eye(2)
    x, P = kalman.update(np.zeros(4), np.eye(4), np.array([2.0, 0.0]), H, R)
    assert np.allclose(x, [1.0, 0.0, 0.0, 0.0])
    assert np.allclose(np.diag(P), [0.5, 0.5, 1.0, 1.0])


def _random_batch(rng, n, d=4):
    A = rng.normal(size=(n, d, d))
    P = A @ np.swapaxes(A, 1, 2) + 0.1 * np.eye(d)
    return rng.normal(size=(n, d)), P, rng.normal(size=(n, 2))


def test_batched_update_equals_one_at_a_time():
    rng = np.random.default_rng(2)
    x, P, z = _random_batch(rng, 7)
    H, R = position_matrix(4), 0.04 * np.eye(2)
    xb, Pb = kalman.update(x, P, z, H, R)
    for i in range(7):
        xi, Pi = kalman.update(x[i], P[i], z[i], H, R)
        assert np.allclose(xb[i], xi) and np.allclose(Pb[i], Pi)


@pytest.mark.parametrize("d", [4, 5])
def test_fast_position_update_equals_general_update(d):
    rng = np.random.default_rng(3)
    x, P, z = _random_batch(rng, 9, d)
    R = 0.01 * np.eye(2)
    xg, Pg = kalman.update(x, P, z, position_matrix(d), R)
    xf, Pf = kalman.update_position(x, P, z, R)
    assert np.allclose(xf, xg) and np.allclose(Pf, Pg)
    assert np.allclose(Pf, np.swapaxes(Pf, 1, 2))


def test_batched_predict_and_mahalanobis():
    rng = np.random.default_rng(4)
    x, P, z = _random_batch(rng, 5)
    F, Q = cv_transition(0.1), cv_process_noise(0.1, 1.5)
    xp, Pp = kalman.predict(x, P, F, Q)
    assert np.allclose(xp[3], F @ x[3]) and np.allclose(Pp[3], F @ P[3] @ F.T + Q)
    y, S = kalman.innovation(xp, Pp, z, position_matrix(4), 0.01 * np.eye(2))
    d2 = kalman.mahalanobis_sq(y, S)
    assert np.allclose(d2, [y[i] @ np.linalg.inv(S[i]) @ y[i] for i in range(5)])


def test_filter_converges_on_constant_velocity_target():
    """A CV filter on noisy positions of a 1.2 m/s walker estimates the velocity within 0.1 m/s."""
    rng = np.random.default_rng(5)
    dt, H, R = 1 / 15, position_matrix(4), 0.05**2 * np.eye(2)
    F, Q = cv_transition(dt), cv_process_noise(dt, 0.5)
    x, P = np.zeros(4), np.diag([0.01, 0.01, 1.0, 1.0])
    for k in range(1, 150):
        x, P = kalman.predict(x, P, F, Q)
        truth = np.array([1.2 * k * dt, 0.0])
        x, P = kalman.update(x, P, truth + rng.normal(0, 0.05, 2), H, R)
    assert abs(x[2] - 1.2) < 0.1 and abs(x[3]) < 0.1
    assert np.all(np.linalg.eigvalsh(P) > 0)
