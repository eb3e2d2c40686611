"""Nearly-coordinated-turn (constant turn rate) motion model, predicted with an EKF.

State ``[x, y, vx, vy, ω]``: the target moves on a circle at constant speed and turn
rate ``ω`` (rad/s, counter-clockwise positive). With ``s = sin ωT``, ``c = cos ωT``
(Bar-Shalom, Li & Kirubarajan 2001, §11.7.1, eq. 11.7.1-4; Li & Jilkov, *Survey of
maneuvering target tracking, Part I*, IEEE T-AES 39(4) 2003, §4.2.2)::

    x'  = x + (s/ω) vx − ((1−c)/ω) vy        vx' = c vx − s vy
    y'  = y + ((1−c)/ω) vx + (s/ω) vy        vy' = s vx + c vy        ω' = ω

The covariance goes through the Jacobian of this map (extended Kalman filter,
§11.7.2). For ``|ωT| < 1e-4`` the ratios use their Taylor series, so at ``ω → 0`` the
model is exactly the constant-velocity model. Process noise: the white-noise
acceleration ``Q`` of :func:`~pomona.tracking.motion.cv_process_noise` on the first four
states (the usual ω-independent approximation, Li & Jilkov §4.2.2) and a random walk
``σ_ω̇² T`` on ω.
"""

from __future__ import annotations

import numpy as np

from pomona.tracking.motion import cv_process_noise

_SMALL = 1e-4


def _ratios(w: np.ndarray, dt: float) -> tuple[np.ndarray, ...]:
    """``A = s/ω``, ``B = (1−c)/ω`` and their derivatives in ω, safe at ω = 0."""
    wt = w * dt
    small = np.abs(wt) < _SMALL
    ws = np.where(small, 1.0, w)  # avoid 0/0; the small branch replaces these values
    s, c = np.sin(wt), np.cos(wt)
    A = np.where(small, dt - w * w * dt**3 / 6.0, s / ws)
    B = np.where(small, w * dt**2 / 2.0 - w**3 * dt**4 / 24.0, (1.0 - c) / ws)
    dA = np.where(small, -w * dt**3 / 3.0, (dt * c * ws - s) / (ws * ws))
    dB = np.where(small, dt**2 / 2.0 - w * w * dt**4 / 8.0, (dt * s * ws - (1.0 - c)) / (ws * ws))
    return s, c, A, B, dA, dB


def ct_transition(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Propagate ``(T, 5)`` states by ``dt``; returns the new states and the ``(T, 5, 5)`` Jacobians."""
    x = np.asarray(x, float).reshape(-1, 5)
    px, py, vx, vy, w = x.T
    s, c, A, B, dA, dB = _ratios(w, dt)
    out = np.column_stack((px + A * vx - B * vy, py + B * vx + A * vy, c * vx - s * vy, s * vx + c * vy, w))
    J = np.zeros((x.shape[0], 5, 5))
    J[:, 0, 0] = J[:, 1, 1] = J[:, 4, 4] = 1.0
    J[:, 0, 2], J[:, 0, 3], J[:, 0, 4] = A, -B, dA * vx - dB * vy
    J[:, 1, 2], J[:, 1, 3], J[:, 1, 4] = B, A, dB * vx + dA * vy
    J[:, 2, 2], J[:, 2, 3], J[:, 2, 4] = c, -s, -dt * s * vx - dt * c * vy
    J[:, 3, 2], J[:, 3, 3], J[:, 3, 4] = s, c, dt * c * vx - dt * s * vy
    return out, J


def ct_process_noise(dt: float, accel_std: float, turn_accel_std: float) -> np.ndarray:
    """Process noise ``Q(dt)`` (5 × 5): white-noise acceleration plus ``turn_accel_std² dt`` on ω."""
    Q = np.zeros((5, 5))
    Q[:4, :4] = cv_process_noise(dt, accel_std)
    Q[4, 4] = turn_accel_std**2 * dt
    return Q


class ConstantTurn:
    """Constant-turn model (EKF): for people who walk curves, e.g. along and across tree rows.

    ``accel_std`` as in the constant-velocity model, ``turn_accel_std`` (rad/s² per √s)
    drives the turn-rate random walk; new tracks start with ω = 0 ± ``init_turn_rate_std``.
    """

    dim = 5

    def __init__(
        self,
        accel_std: float = 1.5,
        turn_accel_std: float = 0.5,
        init_velocity_std: float = 1.0,
        init_turn_rate_std: float = 0.5,
    ) -> None:
        self.accel_std = float(accel_std)
        self.turn_accel_std = float(turn_accel_std)
        self.init_velocity_std = float(init_velocity_std)
        self.init_turn_rate_std = float(init_turn_rate_std)

    def predict(self, x: np.ndarray, P: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """EKF predict of every track: ``f(x)`` and ``J P Jᵀ + Q(dt)``."""
        x_new, J = ct_transition(x, dt)
        return x_new, J @ P @ np.swapaxes(J, -1, -2) + ct_process_noise(dt, self.accel_std, self.turn_accel_std)

    def initiate(self, z: np.ndarray, measurement_std: float) -> tuple[np.ndarray, np.ndarray]:
        """Tracks at ``z`` with zero velocity and zero turn rate."""
        n = z.shape[0]
        x = np.zeros((n, 5))
        x[:, :2] = z
        v, w = self.init_velocity_std**2, self.init_turn_rate_std**2
        diag = np.array([measurement_std**2, measurement_std**2, v, v, w])
        return x, np.broadcast_to(np.diag(diag), (n, 5, 5)).copy()
