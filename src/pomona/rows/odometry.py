"""6-DOF motion of the rolling lidar from wheel speeds and the IMU (seed 004 §2.4, eqs. 15–21, Fig. 8–9).

* eq. 15: each side's speed is the mean of its two wheels, ``V_L = (V_L1 + V_L2)/2``, ``V_R = (V_R1 + V_R2)/2``;
* eq. 16: differential drive, ``v_r = (V_L + V_R)/2``, ``ω_r = (V_R − V_L)/d`` (``d`` the track width);
* eq. 17: the robot's orientation ``R(t_i)`` from the IMU, slerped to the odometry stamps ``t_i``;
* eq. 18: the velocity in 3D, ``v(t_i) = R(t_i)·(v_r, 0, 0)ᵀ`` — the IMU's pitch and roll carry
  the wheel speed over uneven ground;
* eq. 19: the translation ``s(t_i) = Σ v(t_j)·Δt`` (we integrate with the trapezoid rule; the
  seed's rectangle sum differs by half a sample);
* eqs. 20–21: the lever arm from the robot origin ``O_r`` to ``O3d``, ``Δ = R(t_i)·x_3d2r − x_3d2r``
  and ``T(t_i) = s(t_i) + Δ``.

All rotations are relative to the first sample (the seed's "initial state at time
zero"); only differences between two times are ever used, so the drift of dead
reckoning enters only over one 8 s roll cycle (seed §2.4). Without an IMU the
fallback is planar: yaw from ``ω_r`` integrated, no pitch or roll (documented in
:class:`MotionTrack`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.errors import InputError
from pomona.geometry import interp_quaternions, quat_multiply, quat_to_matrix

WHEEL_ORDER = ("front_left", "rear_left", "front_right", "rear_right")


def body_velocity(wheel_rad_s: np.ndarray, wheel_radius: float, track_width: float) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. 15–16: ``(N, 4)`` wheel speeds (rad/s, order :data:`WHEEL_ORDER`) → ``v_r`` (m/s), ``ω_r`` (rad/s)."""
    w = np.asarray(wheel_rad_s, dtype=np.float64) * float(wheel_radius)
    if w.ndim != 2 or w.shape[1] != 4:
        raise InputError(f"wheel speeds must be (N, 4) in the order {WHEEL_ORDER}, got {w.shape}")
    vl = 0.5 * (w[:, 0] + w[:, 1])
    vr = 0.5 * (w[:, 2] + w[:, 3])
    return 0.5 * (vl + vr), (vr - vl) / float(track_width)


def _yaw_quats(t_s: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Planar fallback: quaternions of the yaw integrated from ``ω_r`` (trapezoid)."""
    dt = np.diff(t_s)
    yaw = np.concatenate(([0.0], np.cumsum(0.5 * (omega[1:] + omega[:-1]) * dt)))
    return np.column_stack((np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2), np.cos(yaw / 2)))


@dataclass(frozen=True)
class MotionTrack:
    """The pose of ``O3d`` over time: ``R(t_i)``, ``T(t_i)`` at the odometry stamps (eqs. 17–21).

    ``stamps_ns`` (int64), ``quats`` (x, y, z, w) of ``R(t_i)`` relative to the first
    sample, ``trans`` ``(N, 3)`` the translation ``T(t_i)`` of ``O3d`` in the frame of the
    first sample. ``planar`` is True when no IMU was given (yaw from the wheels only).
    """

    stamps_ns: np.ndarray
    quats: np.ndarray
    trans: np.ndarray
    planar: bool = False

    @property
    def span_ns(self) -> tuple[int, int]:
        """First and last stamp."""
        return int(self.stamps_ns[0]), int(self.stamps_ns[-1])

    def pose_at(self, t_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rotation matrices ``(M, 3, 3)`` and translations ``(M, 3)`` of ``O3d`` at ``t_ns`` (slerp/lerp; clamped)."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        base = self.stamps_ns[0]
        tf = (self.stamps_ns - base).astype(np.float64)
        qf = (t - base).astype(np.float64)
        q = interp_quaternions(t, self.stamps_ns, self.quats)
        trans = np.column_stack([np.interp(qf, tf, self.trans[:, k]) for k in range(3)])
        return quat_to_matrix(q), trans

    def relative(self, t_from_ns: int, t_to_ns: int) -> tuple[np.ndarray, np.ndarray]:
        """``(R, T)`` mapping points in ``O3d`` at ``t_from`` into ``O3d`` at ``t_to``: ``p_to = R p_from + T``.

        Both times must lie within the track (50 ms of slack): a clamped pose would
        silently lose the motion beyond it.
        """
        lo, hi = self.span_ns
        for t in (t_from_ns, t_to_ns):
            if t < lo - 50_000_000 or t > hi + 50_000_000:
                raise InputError(f"time {t} ns is outside the motion track ({lo}…{hi} ns)")
        r, tr = self.pose_at(np.array([t_from_ns, t_to_ns]))
        rot = r[1].T @ r[0]
        return rot, r[1].T @ (tr[0] - tr[1])


def smooth_quaternions(quats: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average of a quaternion series over ``window`` samples (signs aligned, renormalised).

    For small spreads the normalised mean is the rotation average; it removes the
    white noise of an IMU's orientation output (each sample's own 0.1° error would
    otherwise shake every point it deskews) and keeps motions slower than the window.
    """
    q = np.asarray(quats, dtype=np.float64).copy()
    w = int(window)
    if w <= 1 or q.shape[0] < 2:
        return q
    flip = np.cumprod(np.where(np.sum(q[1:] * q[:-1], axis=1) < 0, -1.0, 1.0))
    q[1:] *= flip[:, None]  # one hemisphere, so neighbours average
    half = w // 2
    pad = np.pad(q, ((half, half), (0, 0)), mode="edge")
    c = np.vstack((np.zeros((1, 4)), np.cumsum(pad, axis=0)))
    m = (c[2 * half + 1:] - c[:-2 * half - 1]) / (2 * half + 1)
    return m / np.linalg.norm(m, axis=1, keepdims=True)


def motion_track(wheel_stamps_ns: np.ndarray, wheel_rad_s: np.ndarray, *, wheel_radius: float, track_width: float,
                 lever_arm: np.ndarray, imu_stamps_ns: np.ndarray | None = None,
                 imu_quats: np.ndarray | None = None, imu_smoothing_s: float = 0.0) -> MotionTrack:
    """Eqs. 15–21: integrate wheel speeds, oriented by the IMU, into the motion of ``O3d``.

    ``lever_arm`` is ``x_3d2r``: the position of ``O3d`` in the robot frame ``O_r``.
    IMU quaternions are in any fixed world frame; they are made relative to their
    value at the first wheel stamp, after a centred mean over ``imu_smoothing_s``
    (:func:`smooth_quaternions`; 0: none). ``imu_*`` None → planar fallback.
    """
    t = np.asarray(wheel_stamps_ns, dtype=np.int64)
    if t.ndim != 1 or t.size < 2:
        raise InputError(f"need at least 2 wheel-speed samples, got {t.size}")
    if np.any(np.diff(t) <= 0):
        raise InputError("wheel-speed stamps must increase strictly")
    v, w = body_velocity(wheel_rad_s, wheel_radius, track_width)
    ts = (t - t[0]).astype(np.float64) * 1e-9
    planar = imu_stamps_ns is None or imu_quats is None or len(imu_stamps_ns) == 0
    if planar:
        q = _yaw_quats(ts, w)
    else:
        ti = np.asarray(imu_stamps_ns, dtype=np.int64)
        if ti[0] > t[0] + 50_000_000 or ti[-1] < t[-1] - 50_000_000:
            raise InputError(f"the IMU covers {(ti[0] - t[0]) * 1e-9:+.3f} … {(ti[-1] - t[-1]) * 1e-9:+.3f} s around "
                             "the wheel speeds: it must span them (within 50 ms)")
        qi = np.asarray(imu_quats, dtype=np.float64)
        if imu_smoothing_s > 0 and ti.size > 2:
            period = float(np.median(np.diff(ti))) * 1e-9
            qi = smooth_quaternions(qi, int(round(imu_smoothing_s / period)) | 1)
        qw = interp_quaternions(t, ti, qi)  # eq. 17 at the odometry stamps
        q0_inv = qw[0] * np.array([-1.0, -1.0, -1.0, 1.0])
        q = quat_multiply(np.broadcast_to(q0_inv, qw.shape), qw)
    rot = quat_to_matrix(q)
    vel = rot[:, :, 0] * v[:, None]  # eq. 18: R(t_i)·(v_r, 0, 0)
    dt = np.diff(ts)[:, None]
    s = np.vstack((np.zeros(3), np.cumsum(0.5 * (vel[1:] + vel[:-1]) * dt, axis=0)))  # eq. 19
    x3d2r = np.asarray(lever_arm, dtype=np.float64)
    trans = s + rot @ x3d2r - x3d2r  # eqs. 20–21
    return MotionTrack(t, q, trans, planar)
