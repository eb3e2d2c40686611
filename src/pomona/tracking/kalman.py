"""Linear Kalman filter predict/update, innovation covariance and Mahalanobis distance.

All functions broadcast over leading axes, so one call filters every track: ``x`` is
``(..., d)``, ``P`` ``(..., d, d)``, ``z`` ``(..., k)``, ``H`` ``(k, d)``, ``R`` ``(k, k)``.
Equations from Bar-Shalom, Li & Kirubarajan, *Estimation with Applications to
Tracking and Navigation* (Wiley 2001), §5.2.3:

* predict    ``x⁻ = F x``, ``P⁻ = F P Fᵀ + Q``                         (5.2.3-5, -7)
* innovation ``ν = z − H x⁻``, ``S = H P⁻ Hᵀ + R``                     (5.2.3-9, -10)
* gain       ``W = P⁻ Hᵀ S⁻¹``                                         (5.2.3-11)
* update     ``x = x⁻ + W ν``, Joseph form
  ``P = (I − W H) P⁻ (I − W H)ᵀ + W R Wᵀ``                            (5.2.3-18)
* distance   ``d² = νᵀ S⁻¹ ν`` (chi-square with k degrees of freedom) (5.4.2-5)

:func:`update_position` is the tracker's fast path for the case it always has: a 2D
position measurement of the first two states (``H = [I₂ 0]``), with ``H P`` a slice,
the 2 × 2 inverse in closed form and ``P = P⁻ − W S Wᵀ`` (5.2.3-16), symmetrised.
"""

from __future__ import annotations

import numpy as np


def predict(x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Propagate mean and covariance through the linear model ``F`` with process noise ``Q``."""
    x = np.asarray(x, float)
    P = np.asarray(P, float)
    return x @ F.T, F @ P @ F.T + Q


def innovation(
    x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Innovation ``ν = z − H x`` and its covariance ``S = H P Hᵀ + R``."""
    y = np.asarray(z, float) - np.asarray(x, float) @ H.T
    S = H @ np.asarray(P, float) @ H.T + R
    return y, S


def update(
    x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Measurement update of ``(x, P)`` with ``z``; the covariance in Joseph form (stays symmetric PSD)."""
    x = np.asarray(x, float)
    P = np.asarray(P, float)
    y, S = innovation(x, P, z, H, R)
    # W = P Hᵀ S⁻¹  ⇔  Wᵀ = S⁻¹ H P (S and P symmetric): one batched solve, no inverse.
    W = np.swapaxes(np.linalg.solve(S, H @ P), -1, -2)
    x_new = x + (W @ y[..., None])[..., 0]
    A = np.eye(x.shape[-1]) - W @ H
    P_new = A @ P @ np.swapaxes(A, -1, -2) + W @ R @ np.swapaxes(W, -1, -2)
    return x_new, P_new


def mahalanobis_sq(y: np.ndarray, S: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis distance ``νᵀ S⁻¹ ν`` of innovations ``(..., k)`` with covariances ``(..., k, k)``."""
    y = np.asarray(y, float)
    sol = np.linalg.solve(np.asarray(S, float), y[..., None])[..., 0]
    return np.sum(y * sol, axis=-1)


def update_position(x: np.ndarray, P: np.ndarray, z: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`update` of ``(T, d)`` states by ``(T, 2)`` position measurements ``z`` (``H = [I₂ 0]``)."""
    S = P[:, :2, :2] + R
    a, b, c, d = S[:, 0, 0], S[:, 0, 1], S[:, 1, 0], S[:, 1, 1]
    det = a * d - b * c
    S_inv = np.stack((d, -b, -c, a), axis=-1).reshape(-1, 2, 2) / det[:, None, None]
    W = P[:, :, :2] @ S_inv
    y = z - x[:, :2]
    x_new = x + (W @ y[:, :, None])[:, :, 0]
    P_new = P - W @ S @ np.swapaxes(W, -1, -2)
    return x_new, 0.5 * (P_new + np.swapaxes(P_new, -1, -2))
