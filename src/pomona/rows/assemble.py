"""2D scan → 3D points of the rolling lidar (seed 004 §2.3, eqs. 12–13) with the lidar-to-servo extrinsics.

Frames (seed 004 Fig. 2, 6): ``laser`` is the 2D lidar's own frame, beams in its
x-y plane; ``O3d`` (frame ``laser_mount``) has its origin on the servo's roll axis
at the laser emitter and axes parallel to the robot's. A beam of range ``r`` at
scan angle ``a`` is

    p_laser = r · (cos a, sin a, 0)                         (eq. 12, REP 117 angle convention)
    p_O3d   = R_x(θ) · (R_c · p_laser + t_c)                (eq. 13 with the assembly error)

where ``θ`` is the servo angle at the beam's time (eq. 14, :mod:`.timesync`) and
``(R_c, t_c)`` the lidar's pose relative to the rolled servo frame. Ideal assembly
(``R_c = I``, ``t_c = 0``) gives the seed's eq. 13. Eq. 12 in the seed writes
``(sin a, cos a, 0)``: the same plane with ``a`` measured from the y axis; we keep
the ``sensor_msgs/LaserScan`` convention so ranges come straight from the message.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.geometry import quat_from_euler, quat_to_matrix, rot_x  # noqa: F401 (rot_x re-exported)


@dataclass(frozen=True)
class Extrinsics:
    """The lidar's pose in the rolled servo frame: rotation ``rpy`` (rad) and translation ``xyz`` (m)."""

    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def rotation(self) -> np.ndarray:
        """``R_c`` as a 3×3 matrix (roll-pitch-yaw, as :func:`pomona.geometry.quat_from_euler`)."""
        return quat_to_matrix(quat_from_euler(*self.rpy))

    @property
    def translation(self) -> np.ndarray:
        """``t_c`` as a 3-vector."""
        return np.asarray(self.xyz, dtype=np.float64)

    @classmethod
    def from_degrees(cls, rpy_deg, xyz) -> Extrinsics:
        """Build from roll-pitch-yaw in degrees (as configs write them) and metres."""
        return cls(tuple(float(v) for v in np.radians(rpy_deg)), tuple(float(v) for v in xyz))


def beam_points(ranges: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Eq. 12: polar → Cartesian in the ``laser`` frame; ``(…, 3)`` with z = 0. Ranges and angles broadcast."""
    r = np.asarray(ranges, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    r, a = np.broadcast_arrays(r, a)
    return np.stack((r * np.cos(a), r * np.sin(a), np.zeros_like(r)), axis=-1)


def roll_points(points_laser: np.ndarray, theta: np.ndarray, extrinsics: Extrinsics = Extrinsics()) -> np.ndarray:
    """Eq. 13: laser-frame points ``(N, 3)`` at servo angles ``theta`` ``(N,)`` → O3d ``(N, 3)``.

    Vectorised without forming N rotation matrices: ``R_x(θ)·q`` keeps ``q_x`` and
    rotates ``(q_y, q_z)`` by ``θ``.
    """
    q = np.asarray(points_laser, dtype=np.float64) @ extrinsics.rotation.T + extrinsics.translation
    t = np.asarray(theta, dtype=np.float64)
    c, s = np.cos(t), np.sin(t)
    return np.column_stack((q[:, 0], c * q[:, 1] - s * q[:, 2], s * q[:, 1] + c * q[:, 2]))


def beam_directions(angles: np.ndarray, extrinsics: Extrinsics = Extrinsics()) -> np.ndarray:
    """``R_c·(cos a, sin a, 0)`` per beam angle: the unit direction of each beam in the rolled servo frame ``(M, 3)``.

    A scan's beam angles repeat every scan, so this table is computed once per scan
    geometry and eq. 12–13 for a whole sweep need only ``r·u + t_c`` and one rotation by θ.
    """
    a = np.asarray(angles, dtype=np.float64)
    return np.column_stack((np.cos(a), np.sin(a), np.zeros_like(a))) @ extrinsics.rotation.T


def roll_beams(ranges: np.ndarray, directions: np.ndarray, theta: np.ndarray,
               extrinsics: Extrinsics = Extrinsics()) -> np.ndarray:
    """Eqs. 12–13 from per-beam unit directions (:func:`beam_directions`): ``R_x(θ)·(r·u + t_c)`` ``(N, 3)``.

    ``directions`` is ``(N, 3)`` or a tuple of its three columns (contiguous, faster);
    float32 directions give float32 points (the assembler's choice: a float32 keeps
    1.5 µm at 25 m, and the pass is three times faster), float64 give float64.
    """
    ux, uy, uz = (directions[:, 0], directions[:, 1], directions[:, 2]) if isinstance(directions, np.ndarray) \
        else directions
    dtype = np.result_type(ux.dtype, np.float32)  # float32 in, float32 out (µm at 25 m, 3× faster); else float64
    r = np.asarray(ranges, dtype=dtype)
    tx, ty, tz = extrinsics.translation.astype(dtype)
    qy = r * uy + ty
    qz = r * uz + tz
    th = np.asarray(theta, dtype=dtype)
    c, s = np.cos(th), np.sin(th)
    out = np.empty((r.size, 3), dtype=dtype)
    out[:, 0] = r * ux + tx
    out[:, 1] = c * qy - s * qz
    out[:, 2] = s * qy + c * qz
    return out


def scan_to_o3d(ranges: np.ndarray, angles: np.ndarray, theta: np.ndarray,
                extrinsics: Extrinsics = Extrinsics()) -> np.ndarray:
    """Eqs. 12–13 in one call for flat arrays of ranges, beam angles and per-beam servo angles."""
    return roll_points(beam_points(ranges, angles).reshape(-1, 3), np.ravel(theta), extrinsics)
