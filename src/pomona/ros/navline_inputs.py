"""The rolling-lidar node's small streams message by message, by the offline rules of :mod:`pomona.rows.recording`.

Seed 004 §2.3–§2.4 needs, beside the scans, the servo encoder (``sensor_msgs/JointState``,
joint ``servo_joint``, position θ), the four wheel speeds (``JointState`` velocities of
``front_left, rear_left, front_right, rear_right``) and the IMU orientation. Offline,
:func:`~pomona.rows.recording.read_streams` reads each stream whole; live,
:class:`StreamIntake` turns one message into the samples
:class:`~pomona.rows.frames.FrameAssembler` takes, or raises ``ValueError`` with the
reason (the node logs it and drops that message). The rules, offline → live:

===========================  ===================================  =========================================
what                         offline (a recording)                live (one message)
===========================  ===================================  =========================================
joint missing                ``InputError`` for the file          message dropped, reason logged
NaN / empty position, speed  ``InputError`` for the file          message dropped, reason logged
encoder stamp not after      sorted, the first of equal           dropped (the sweep detector needs
the previous one             stamps wins                          increasing stamps)
IMU orientation not a unit   dropped with a note                  dropped, reason logged
quaternion (norm ≤ 0.5)
===========================  ===================================  =========================================

A recording in stamp order gives the same samples both ways. The lever arm comes from
``/tf_static`` offline; live from the node's ``lever_arm`` parameter, or ``/tf_static``
where ``tf2_msgs`` is importable (:class:`LeverArmFromTf`).

(``rosbags`` builds a type's deserialiser on its first message, ~0.1 s: :func:`pomona.ros.wire.warm_decoder`,
which :meth:`pomona.ros.node.PomonaNode.subscribe` calls for every input.)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pomona.io.convert import imu_from_msg, jointstate_from_msg
from pomona.rows.odometry import WHEEL_ORDER


class StreamIntake:
    """Encoder, wheel and IMU messages → samples for the frame assembler (seed 004 §2.3–§2.4; see the module docstring)."""

    def __init__(self, servo_joint: str = "lidar_roll") -> None:
        self.servo_joint = servo_joint
        self.last_encoder_ns: int | None = None

    def encoder(self, msg: Any) -> tuple[int, float]:
        """``(stamp_ns, θ)`` of one servo ``JointState`` (eq. 14's encoder sample)."""
        js = jointstate_from_msg(msg)
        if self.servo_joint not in js.names:
            raise ValueError(f"JointState has no joint {self.servo_joint!r} (has {list(js.names)})")
        theta = float(js.position[js.names.index(self.servo_joint)])
        if not np.isfinite(theta):
            raise ValueError(f"JointState has no finite position for joint {self.servo_joint!r} ({theta})")
        if self.last_encoder_ns is not None and js.stamp_ns <= self.last_encoder_ns:
            raise ValueError(f"encoder stamp {js.stamp_ns} does not follow the previous one ({self.last_encoder_ns})")
        self.last_encoder_ns = int(js.stamp_ns)
        return int(js.stamp_ns), theta

    @staticmethod
    def wheels(msg: Any) -> tuple[int, np.ndarray]:
        """``(stamp_ns, speeds (1, 4) rad/s)`` of one wheel ``JointState`` in :data:`WHEEL_ORDER` (eqs. 15–16)."""
        js = jointstate_from_msg(msg)
        missing = [j for j in WHEEL_ORDER if j not in js.names]
        if missing:
            raise ValueError(f"wheel JointState lacks joint(s) {missing} (has {list(js.names)})")
        v = js.velocity[[js.names.index(j) for j in WHEEL_ORDER]]
        if not np.isfinite(v).all():
            raise ValueError(f"wheel JointState has non-finite velocities {v.tolist()}")
        return int(js.stamp_ns), v[None, :]

    @staticmethod
    def imu(msg: Any) -> tuple[int, np.ndarray]:
        """``(stamp_ns, unit quaternion (1, 4) x, y, z, w)`` of one ``sensor_msgs/Imu`` (eq. 17)."""
        m = imu_from_msg(msg)
        q = np.asarray(m.orientation, np.float64)
        norm = float(np.linalg.norm(q))
        if not (np.isfinite(norm) and norm > 0.5):
            raise ValueError(f"Imu orientation {q.tolist()} is not a unit quaternion")
        return int(m.stamp_ns), (q / norm)[None, :]


class LeverArmFromTf:
    """``x_3d2r`` of eq. 20 (``base_frame → mount_frame`` translation) from ``/tf_static`` messages, as offline."""

    def __init__(self, base_frame: str, mount_frame: str) -> None:
        from pomona.ros.poses import TfMount

        self.base_frame, self.mount_frame = base_frame, mount_frame
        self.tf = TfMount()

    def add_message(self, msg: Any) -> np.ndarray | None:
        """Add one ``tf2_msgs/TFMessage``; the lever arm once the tree links the two frames (``ValueError`` if rotated)."""
        self.tf.add_message(msg)
        try:
            m = self.tf.buffer.lookup_matrix(self.base_frame, self.mount_frame)
        except Exception:  # noqa: BLE001 — not (yet) in the tree
            return None
        if not np.allclose(m[:3, :3], np.eye(3), atol=1e-6):
            raise ValueError(f"{self.mount_frame} must have the axes of {self.base_frame} (seed 004 O3d); "
                             "its transform has a rotation")
        return m[:3, 3].copy()
