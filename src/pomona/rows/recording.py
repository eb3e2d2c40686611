"""Reading what the rolling-lidar pipeline needs from a recording (seed 004 §2.3–§2.4).

Streams (names in :class:`pomona.rows.config.RowsConfig`):

* ``/scan`` ``sensor_msgs/LaserScan`` — the rolled 2D lidar; header stamp = first beam,
  beam ``i`` at ``stamp + i·time_increment``;
* ``/servo`` ``sensor_msgs/JointState`` — the encoder, joint ``lidar_roll``, position = θ (rad);
* ``/wheels`` ``sensor_msgs/JointState`` — the four wheel speeds (rad/s), joints
  ``front_left, rear_left, front_right, rear_right``;
* ``/imu`` ``sensor_msgs/Imu`` — its orientation;
* ``/tf_static`` ``base_link → laser_mount``: the lever arm ``x_3d2r`` of eq. 20.

The small streams (encoder, wheels, IMU) are read whole; scans are streamed by
:mod:`pomona.rows.frames`. Each problem is an :class:`~pomona.errors.InputError`
naming the file and topic; a missing IMU is not an error (planar fallback, noted in
``RollingStreams.notes``), a missing encoder or wheel stream is.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pomona.errors import InputError
from pomona.rows.config import RowsConfig
from pomona.rows.odometry import WHEEL_ORDER


@dataclass
class RollingStreams:
    """The encoder, wheel and IMU series of a recording, and the lever arm."""

    path: Path
    enc_t: np.ndarray
    enc_theta: np.ndarray
    wheel_t: np.ndarray
    wheel_speed: np.ndarray
    imu_t: np.ndarray | None
    imu_q: np.ndarray | None
    lever_arm: np.ndarray
    notes: list[str] = field(default_factory=list)


def _joint_series(rec, topic: str, joints: tuple[str, ...], what: str) -> tuple[np.ndarray, np.ndarray]:
    name = rec.resolve_topic(topic)
    t, vals = [], []
    for i, js in enumerate(rec.joint_states(name)):
        arr = js.position if what == "position" else js.velocity
        try:
            idx = [js.names.index(j) for j in joints]
        except ValueError:
            raise InputError(f"message {i} lacks joint(s) {[j for j in joints if j not in js.names]} "
                             f"(has {list(js.names)})", path=rec.path, topic=name) from None
        if arr.size < len(js.names):
            raise InputError(f"message {i} has {arr.size} {what} values for {len(js.names)} joints",
                             path=rec.path, topic=name)
        t.append(js.stamp_ns)
        vals.append(arr[idx])
    if not t:
        raise InputError("no messages", path=rec.path, topic=name)
    t = np.asarray(t, np.int64)
    v = np.asarray(vals, np.float64)
    order = np.argsort(t, kind="stable")
    t, v = t[order], v[order]
    keep = np.concatenate(([True], np.diff(t) > 0))  # a repeated stamp: the first sample wins
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        raise InputError(f"{int(bad.sum())} messages carry NaN/inf {what}s (first: index {int(np.flatnonzero(bad)[0])})",
                         path=rec.path, topic=name)
    return t[keep], v[keep]


def read_streams(rec, cfg: RowsConfig) -> RollingStreams:
    """Encoder, wheels, IMU and lever arm of the open recording ``rec``."""
    notes: list[str] = []
    enc_t, enc = _joint_series(rec, cfg.servo_topic, (cfg.servo_joint,), "position")
    if cfg.motion.enabled or cfg.wheels_topic.lstrip("/") in {n.lstrip("/") for n in rec.topic_names}:
        wheel_t, wheels = _joint_series(rec, cfg.wheels_topic, WHEEL_ORDER, "velocity")
    else:  # no motion compensation asked for and no wheels: the prediction of eq. 23 stands still
        wheel_t, wheels = np.zeros(0, np.int64), np.zeros((0, 4))
        notes.append(f"no {cfg.wheels_topic}: without motion the centre line is predicted where the last one was")
    imu_t = imu_q = None
    if cfg.motion.use_imu:
        if cfg.imu_topic in rec.topic_names or cfg.imu_topic.lstrip("/") in {n.lstrip("/") for n in rec.topic_names}:
            ts, qs = [], []
            for m in rec.imus(rec.resolve_topic(cfg.imu_topic)):
                ts.append(m.stamp_ns)
                qs.append(m.orientation)
            if ts:
                imu_t, imu_q = np.asarray(ts, np.int64), np.asarray(qs, np.float64)
                order = np.argsort(imu_t, kind="stable")
                imu_t, imu_q = imu_t[order], imu_q[order]
                norm = np.linalg.norm(imu_q, axis=1)
                ok = np.isfinite(norm) & (norm > 0.5)
                if not ok.all():
                    notes.append(f"{int((~ok).sum())} IMU messages without a valid orientation were dropped")
                imu_t, imu_q = imu_t[ok], imu_q[ok] / norm[ok, None]
                keep = np.concatenate(([True], np.diff(imu_t) > 0))
                imu_t, imu_q = imu_t[keep], imu_q[keep]
        if imu_t is None or imu_t.size < 2:
            imu_t = imu_q = None
            notes.append(f"no IMU on {cfg.imu_topic}: planar motion compensation (yaw from the wheels only)")
    lever = _lever_arm(rec, cfg, notes)
    return RollingStreams(Path(rec.path), enc_t, enc[:, 0], wheel_t, wheels, imu_t, imu_q, lever, notes)


def _lever_arm(rec, cfg: RowsConfig, notes: list[str]) -> np.ndarray:
    """``x_3d2r``: the translation of ``base_link → laser_mount`` in TF (zero, with a note, when absent)."""
    from pomona.io.tf import TfLookupError

    try:
        buf = rec.tf_buffer()
        m = buf.lookup_matrix(cfg.base_frame, cfg.mount_frame)
    except (TfLookupError, InputError) as exc:
        notes.append(f"no {cfg.base_frame} → {cfg.mount_frame} transform ({exc}); lever arm taken as zero")
        return np.zeros(3)
    if not np.allclose(m[:3, :3], np.eye(3), atol=1e-6):
        raise InputError(f"{cfg.mount_frame} must have the axes of {cfg.base_frame} (seed 004 O3d); "
                         "its transform has a rotation", path=rec.path)
    return m[:3, 3].copy()
