"""Rigid-body geometry: SE(2)/SE(3) on arrays, quaternions, slerp and time interpolation.

Quaternions are in ROS order ``(x, y, z, w)``. Rotations go through
``scipy.spatial.transform.Rotation`` (scalar-last, the same order), which is
well kept and tested; this module adds the homogeneous-matrix helpers and the
time-series interpolation the pipelines need.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles to ``[-π, π)``."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


# ---------------------------------------------------------------- SE(2)
def se2_matrix(x: float, y: float, theta: float) -> np.ndarray:
    """3×3 homogeneous matrix of the planar pose ``(x, y, θ)``."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def se2_compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Compose planar poses given as ``(..., 3)`` arrays ``[x, y, θ]``: ``a ∘ b``."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack(
        (a[..., 0] + c * b[..., 0] - s * b[..., 1], a[..., 1] + s * b[..., 0] + c * b[..., 1], wrap_angle(a[..., 2] + b[..., 2])),
        axis=-1,
    )


def se2_inverse(a: np.ndarray) -> np.ndarray:
    """Invert planar poses given as ``(..., 3)`` arrays ``[x, y, θ]``."""
    a = np.asarray(a, float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack((-c * a[..., 0] - s * a[..., 1], s * a[..., 0] - c * a[..., 1], wrap_angle(-a[..., 2])), axis=-1)


def se2_apply(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Map ``(N, 2)`` points by the planar pose ``[x, y, θ]``."""
    x, y, th = np.asarray(pose, float)
    pts = np.asarray(points, float).reshape(-1, 2)
    c, s = np.cos(th), np.sin(th)
    return np.column_stack((c * pts[:, 0] - s * pts[:, 1] + x, s * pts[:, 0] + c * pts[:, 1] + y))


def rect_distance(points: np.ndarray, half_x: float, half_y: float) -> np.ndarray:
    """Signed distance of ``(N, 2)`` points from the rectangle ``|x| ≤ half_x, |y| ≤ half_y`` (negative inside)."""
    e = np.abs(np.asarray(points, float).reshape(-1, 2)) - (half_x, half_y)
    outside = np.hypot(np.maximum(e[:, 0], 0.0), np.maximum(e[:, 1], 0.0))
    return outside + np.minimum(np.maximum(e[:, 0], e[:, 1]), 0.0)


# ---------------------------------------------------------------- quaternions / SE(3)
def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3×3, or (N,3,3)) of unit quaternion(s) ``(x, y, z, w)``."""
    return Rotation.from_quat(np.asarray(q, float)).as_matrix()


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """Quaternion ``(x, y, z, w)`` with ``w >= 0`` of rotation matrix (or matrices) ``m``."""
    q = Rotation.from_matrix(np.asarray(m, float)).as_quat()
    return np.where(q[..., 3:4] < 0, -q, q)


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of quaternions ``(x, y, z, w)`` (broadcasts)."""
    ax, ay, az, aw = np.moveaxis(np.asarray(a, float), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack(
        (
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ),
        axis=-1,
    )


def quat_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Quaternion ``(x, y, z, w)`` of intrinsic Z-Y-X Euler angles (yaw, pitch, roll), ROS's RPY."""
    return Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()


def rot_x(theta: np.ndarray | float) -> np.ndarray:
    """Right-handed rotation(s) about ``+x`` by ``theta`` (rad): ``(3, 3)``, or ``(…, 3, 3)`` for an array.

    The roll of seed 004's rolling lidar (its eq. 13).
    """
    th = np.asarray(theta, float)
    c, s = np.cos(th), np.sin(th)
    one, zero = np.ones_like(th), np.zeros_like(th)
    return np.stack((np.stack((one, zero, zero), -1), np.stack((zero, c, -s), -1), np.stack((zero, s, c), -1)), -2)


def quat_to_yaw(q: np.ndarray) -> np.ndarray:
    """Yaw (ZYX Euler) of quaternion(s) ``(x, y, z, w)``."""
    x, y, z, w = np.moveaxis(np.asarray(q, float), -1, 0)
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def se3_matrix(position: np.ndarray, quaternion: np.ndarray) -> np.ndarray:
    """4×4 homogeneous matrix from a position and a quaternion ``(x, y, z, w)``."""
    mat = np.eye(4)
    mat[:3, :3] = quat_to_matrix(quaternion)
    mat[:3, 3] = position
    return mat


def se3_inverse(m: np.ndarray) -> np.ndarray:
    """Invert a 4×4 rigid transform (or a stack of them) without a general inverse."""
    m = np.asarray(m, float)
    out = np.zeros_like(m)
    rt = np.swapaxes(m[..., :3, :3], -1, -2)
    out[..., :3, :3] = rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rt, m[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def se3_apply(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Map ``(N, 3)`` points by the 4×4 rigid transform ``m``."""
    m = np.asarray(m, float)
    pts = np.asarray(points, float).reshape(-1, 3)
    return pts @ m[:3, :3].T + m[:3, 3]


# ---------------------------------------------------------------- interpolation in time
def _as_stamps(t: np.ndarray) -> np.ndarray:
    """Stamps as an array; unsigned ints become int64 so differences can go negative."""
    t = np.asarray(t)
    return t.astype(np.int64) if t.dtype.kind == "u" else t


def _check_times(t: np.ndarray) -> np.ndarray:
    t = _as_stamps(t)
    if t.ndim != 1 or t.size == 0:
        raise ValueError("a time series needs a non-empty 1-D array of stamps")
    if np.any(np.diff(t) < 0):
        raise ValueError("time series stamps must be non-decreasing")
    return t


def interp_series(t_query: np.ndarray, t: np.ndarray, values: np.ndarray, *, extrapolate: bool = False) -> np.ndarray:
    """Linearly interpolate a time series ``values[i]`` at ``t[i]`` to the stamps ``t_query``.

    ``values`` is ``(N,)`` or ``(N, D)``. Stamps may be int64 nanoseconds; they are
    differenced in int64 before conversion so no precision is lost at epoch scale.
    Outside ``[t[0], t[-1]]`` the result is clamped to the end values, or linearly
    extrapolated with ``extrapolate=True``.
    """
    t = _check_times(t)
    tq = _as_stamps(t_query)
    vals = np.asarray(values, dtype=np.float64)
    if vals.shape[0] != t.size:
        raise ValueError(f"{vals.shape[0]} values for {t.size} stamps")
    if t.size == 1:
        return np.broadcast_to(vals[0], tq.shape + vals.shape[1:]).copy()
    t0 = t[0]
    tf = (t - t0).astype(np.float64)
    qf = (tq - t0).astype(np.float64)
    hi = np.clip(np.searchsorted(tf, qf, side="right"), 1, t.size - 1)
    lo = hi - 1
    span = tf[hi] - tf[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        # A zero span only happens past a repeated first/last stamp: take the end value.
        w = np.where(span > 0, (qf - tf[lo]) / span, (qf >= tf[hi]).astype(np.float64))
    if not extrapolate:
        w = np.clip(w, 0.0, 1.0)
    w = w.reshape(w.shape + (1,) * (vals.ndim - 1))
    return vals[lo] * (1.0 - w) + vals[hi] * w


def slerp(q0: np.ndarray, q1: np.ndarray, w: np.ndarray | float) -> np.ndarray:
    """Spherical linear interpolation between quaternions ``q0`` and ``q1`` (x, y, z, w) at fraction ``w``.

    Takes the short way round (flips ``q1`` when ``q0·q1 < 0``); ``q0``, ``q1`` and ``w``
    broadcast over the leading axes (``w`` has one fraction per quaternion).
    """
    q0 = np.asarray(q0, float)
    q1 = np.asarray(q1, float)
    w = np.asarray(w, float)
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    w = w[..., None]  # one fraction per quaternion: broadcast against the leading axes
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_t = np.sin(theta)
    small = sin_t < 1e-9
    with np.errstate(invalid="ignore", divide="ignore"):
        a = np.where(small, 1.0 - w, np.sin((1.0 - w) * theta) / sin_t)
        b = np.where(small, w, np.sin(w * theta) / sin_t)
    out = a * q0 + b * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def interp_quaternions(t_query: np.ndarray, t: np.ndarray, quats: np.ndarray) -> np.ndarray:
    """Slerp a quaternion time series ``quats[i]`` at ``t[i]`` to ``t_query`` (clamped at the ends).

    Each query is bracketed by ``searchsorted`` and slerped between its two samples
    only, so the cost is O(M log N) with no per-call set-up over the whole series.
    At a repeated stamp the later sample wins.
    """
    t = _check_times(t)
    quats = np.asarray(quats, float)
    tq = np.atleast_1d(_as_stamps(t_query))
    if t.size == 1:
        return np.broadcast_to(quats[0], (tq.size, 4)).copy()
    tf = (t - t[0]).astype(np.float64)
    qf = np.clip((tq - t[0]).astype(np.float64), tf[0], tf[-1])
    hi = np.clip(np.searchsorted(tf, qf, side="right"), 1, t.size - 1)
    lo = hi - 1
    span = tf[hi] - tf[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(span > 0, (qf - tf[lo]) / span, 1.0)
    return slerp(quats[lo], quats[hi], np.clip(w, 0.0, 1.0))
