"""Constant-velocity motion model (white-noise acceleration) and the motion-model protocol.

State ``[x, y, vx, vy]``. Over an interval ``T`` the position moves by ``v T`` and the
velocity takes a random walk driven by continuous white-noise acceleration of power
spectral density ``q = σ_a²`` (Bar-Shalom, Li & Kirubarajan 2001, §6.2.2, eq. 6.2.2-12)::

    F(T) = [[1, 0, T, 0],          Q(T) = q [[T³/3, 0,    T²/2, 0   ],
            [0, 1, 0, T],                    [0,    T³/3, 0,    T²/2],
            [0, 0, 1, 0],                    [T²/2, 0,    T,    0   ],
            [0, 0, 0, 1]]                    [0,    T²/2, 0,    T   ]]

The continuous form is used rather than the piecewise-constant one (§6.3.2) because
scanners run at 10–40 Hz with jitter and dropped scans: with it ``Q`` is consistent
under any split of the interval (``Q(a+b) = F(b) Q(a) F(b)ᵀ + Q(b)``), so predicting
twice by ``T/2`` equals predicting once by ``T``. ``σ_a`` is in m/s² per √s: the
velocity spreads by ``σ_a √T``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class MotionModel(Protocol):
    """What the tracker needs of a motion model: a state size, batched predict and initiation.

    The tracker measures positions and reads velocities from the state, so every model's
    state starts with ``[x, y, vx, vy]``; further components (a turn rate) follow.
    """

    dim: int

    def predict(self, x: np.ndarray, P: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Predict ``(T, dim)`` states and ``(T, dim, dim)`` covariances ``dt`` seconds ahead."""
        ...

    def initiate(self, z: np.ndarray, measurement_std: float) -> tuple[np.ndarray, np.ndarray]:
        """States and covariances of new tracks at the ``(N, 2)`` positions ``z``."""
        ...


def position_matrix(dim: int) -> np.ndarray:
    """Measurement matrix ``H`` (2 × dim) that observes the position ``(x, y)`` of the state."""
    H = np.zeros((2, dim))
    H[0, 0] = H[1, 1] = 1.0
    return H


def cv_transition(dt: float) -> np.ndarray:
    """State transition ``F(dt)`` of the constant-velocity model (4 × 4)."""
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt
    return F


def cv_process_noise(dt: float, accel_std: float) -> np.ndarray:
    """Process noise ``Q(dt)`` (4 × 4) of continuous white-noise acceleration ``q = accel_std²``."""
    q = accel_std * accel_std
    a, b, c = q * dt**3 / 3.0, q * dt**2 / 2.0, q * dt
    return np.array([[a, 0.0, b, 0.0], [0.0, a, 0.0, b], [b, 0.0, c, 0.0], [0.0, b, 0.0, c]])


class ConstantVelocity:
    """Constant-velocity model: linear, so its predict is one batched matrix product for all tracks.

    ``accel_std`` (m/s² per √s) drives the velocity random walk; new tracks start at the
    measured position with zero velocity and velocity std ``init_velocity_std`` (m/s).
    """

    dim = 4

    def __init__(self, accel_std: float = 1.5, init_velocity_std: float = 1.0) -> None:
        self.accel_std = float(accel_std)
        self.init_velocity_std = float(init_velocity_std)

    def predict(self, x: np.ndarray, P: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """``x F(dt)ᵀ`` and ``F P Fᵀ + Q(dt)`` for every track at once."""
        F = cv_transition(dt)
        return x @ F.T, F @ P @ F.T + cv_process_noise(dt, self.accel_std)

    def initiate(self, z: np.ndarray, measurement_std: float) -> tuple[np.ndarray, np.ndarray]:
        """Tracks at ``z`` with zero velocity; position std = ``measurement_std``."""
        n = z.shape[0]
        x = np.zeros((n, 4))
        x[:, :2] = z
        diag = np.array([measurement_std**2] * 2 + [self.init_velocity_std**2] * 2)
        return x, np.broadcast_to(np.diag(diag), (n, 4, 4)).copy()
