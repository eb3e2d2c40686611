"""The RGB-D camera's pinhole model and mount: pixels ↔ ``base_link`` (seed 001 §2.2.1, last paragraph).

Seed 001 maps the target's pixel and depth "to the robot coordinate system using
the pinhole camera model and the intrinsic and extrinsic parameters of the RGB-D
camera". Here:

* **intrinsics** ``K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``, no skew, no
  distortion (we do not undistort: a RealSense colour stream, or a rectified
  image, has zero distortion), pixel centres at integer coordinates (OpenCV);
* **depth** is aligned to colour (RealSense ``rs.align``), so one model serves
  both images; a depth value is the distance along the optical axis (z), in m;
* **extrinsics**: the pose of ``camera_link`` in ``base_link`` (REP 103: x
  forward, y left, z up) as ``xyz`` and roll, pitch, yaw in degrees (ROS RPY,
  intrinsic Z-Y-X); the **optical frame** is z forward, x right, y down
  (REP 103 ``*_optical_frame``), rotated from ``camera_link`` by
  :data:`R_LINK_OPTICAL`. These are the conventions of the simulator's camera
  (``pomona.sim.camera``; the tests check both agree).

A pixel ``(u, v)`` at depth ``z`` is the optical point
``p_o = (z (u − cx) / fx, z (v − cy) / fy, z)`` and the base point
``p_b = R p_o + t`` with ``R`` the optical frame's rotation in ``base_link`` and
``t = xyz``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydantic import ConfigDict, Field, model_validator

from pomona.config import ConfigModel, load_config, resolve_builtin, validate
from pomona.errors import ConfigError, InputError

# rotation of the optical frame in camera_link: optical z = link x, optical x = −link y, optical y = −link z
# (the same constant as pomona.sim.camera.R_LINK_OPTICAL; pipelines do not import the simulator)
R_LINK_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
R_LINK_OPTICAL.setflags(write=False)


class CameraModelConfig(ConfigModel):
    """A colour camera with depth aligned to it: image size, pinhole intrinsics and mount in ``base_link``.

    Frozen (a :class:`CameraModel` caches its matrices): change a copy with ``model_copy(update=...)``.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = "camera"
    model: str = Field("", description="manufacturer and model")
    width: int = Field(640, ge=1, le=8192, description="image width (px)")
    height: int = Field(480, ge=1, le=8192, description="image height (px)")
    fx: float = Field(615.0, gt=0, description="focal length along u (px)")
    fy: float = Field(615.0, gt=0, description="focal length along v (px)")
    cx: float = Field(319.5, description="principal point u (px; pixel centres at integers)")
    cy: float = Field(239.5, description="principal point v (px)")
    xyz: tuple[float, float, float] = Field((0.6, 0.0, 1.0), description="camera_link position in base_link (m)")
    rpy_deg: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="camera_link roll, pitch, yaw in base_link (deg)")
    rate_hz: float = Field(30.0, gt=0, description="frame rate")
    source: str = Field("", description="where the figures come from (datasheet, calibration)")

    @model_validator(mode="after")
    def _check(self) -> CameraModelConfig:
        if not (-0.5 <= self.cx <= self.width - 0.5 and -0.5 <= self.cy <= self.height - 0.5):
            raise ValueError(f"principal point ({self.cx}, {self.cy}) is outside the {self.width}×{self.height} image")
        if not all(np.isfinite(v) for v in (*self.xyz, *self.rpy_deg)):
            raise ValueError("xyz and rpy_deg must be finite")
        return self


def mount_from_optical(matrix: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``camera_link``'s ``xyz`` and ``rpy_deg`` in ``base_link`` from the optical frame's 4×4 pose there.

    The inverse of :class:`CameraModel`'s ``R = R(rpy) · R_LINK_OPTICAL`` (REP 103 optical frame).
    """
    from scipy.spatial.transform import Rotation

    m = np.asarray(matrix, float)
    link = m[:3, :3] @ R_LINK_OPTICAL.T
    yaw, pitch, roll = Rotation.from_matrix(link).as_euler("ZYX", degrees=True)
    return tuple(float(v) for v in m[:3, 3]), (float(roll), float(pitch), float(yaw))


def _rpy_matrix(rpy_deg) -> np.ndarray:
    from pomona.geometry import quat_from_euler, quat_to_matrix

    r, p, y = np.radians(np.asarray(rpy_deg, float))
    return quat_to_matrix(quat_from_euler(r, p, y))


@dataclass(frozen=True)
class CameraModel:
    """The pinhole model and mount of one camera (build with :func:`load_camera`, :meth:`from_K`, :meth:`from_camera_info`)."""

    config: CameraModelConfig = field(default_factory=CameraModelConfig)

    def __post_init__(self) -> None:
        c = self.config
        K = np.array([[c.fx, 0.0, c.cx], [0.0, c.fy, c.cy], [0.0, 0.0, 1.0]])
        R = _rpy_matrix(c.rpy_deg) @ R_LINK_OPTICAL
        t = np.asarray(c.xyz, float)
        for a in (K, R, t):
            a.setflags(write=False)
        object.__setattr__(self, "_K", K)
        object.__setattr__(self, "_R", R)
        object.__setattr__(self, "_t", t)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_K(cls, K, width: int, height: int, xyz=(0.0, 0.0, 0.0), rpy_deg=(0.0, 0.0, 0.0),
               name: str = "camera") -> CameraModel:
        """From a 3×3 intrinsic matrix (zero skew), the image size and the mount."""
        K = np.asarray(K, float)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)):
            raise InputError(f"K must be a finite 3×3 matrix, not shape {K.shape}")
        pattern = np.array([K[0, 1], K[1, 0], K[2, 0], K[2, 1], K[2, 2] - 1.0])
        if np.any(np.abs(pattern) > 1e-9 * max(abs(K[0, 0]), 1.0)):
            raise InputError(f"K must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew), got {K.tolist()}")
        data = dict(name=name, width=int(width), height=int(height), fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2],
                    xyz=tuple(float(v) for v in xyz), rpy_deg=tuple(float(v) for v in rpy_deg))
        try:  # these numbers are data (a message, a calibration), not a config file: InputError
            return cls(validate(CameraModelConfig, data, source="camera intrinsics"))
        except ConfigError as exc:
            raise InputError(str(exc)) from None

    @classmethod
    def from_camera_info(cls, msg, xyz=(0.0, 0.0, 0.0), rpy_deg=(0.0, 0.0, 0.0), name: str = "camera") -> CameraModel:
        """From a decoded ``sensor_msgs/CameraInfo`` (rosbags; ROS 2 ``k``/``d`` or ROS 1 ``K``/``D``) and the mount.

        Distortion must be absent or all zero (``plumb_bob`` with ``d = 0`` is what the RealSense driver
        publishes for its colour stream): we do not undistort, so a distorted camera is an :class:`InputError`
        (rectify first, e.g. ``image_proc``, and use the rectified ``camera_info``).
        """
        k = getattr(msg, "k", getattr(msg, "K", None))
        d = getattr(msg, "d", getattr(msg, "D", ()))
        if k is None or not hasattr(msg, "width") or not hasattr(msg, "height"):
            raise InputError(f"{type(msg).__name__} is not a sensor_msgs/CameraInfo (needs k, width, height)")
        k = np.asarray(k, float).reshape(-1)
        if k.size != 9 or not np.any(k):
            raise InputError(f"CameraInfo k has {k.size} values{' all zero (uncalibrated camera)' if k.size == 9 else ''}")
        dist = np.asarray(d if d is not None else (), float).reshape(-1)
        if dist.size and np.any(np.abs(dist) > 1e-9):
            model = getattr(msg, "distortion_model", "")
            raise InputError(f"CameraInfo distortion {model!r} d = {dist.tolist()} is not zero; pomona does not "
                             "undistort: use the rectified image and its camera_info")
        return cls.from_K(k.reshape(3, 3), int(msg.width), int(msg.height), xyz, rpy_deg, name)

    @classmethod
    def from_camera_info_posed(cls, msg, position, quaternion, name: str = "camera") -> CameraModel:
        """From a CameraInfo and its optical frame's pose in ``base_link`` (what TF holds for the info's frame)."""
        from pomona.geometry import se3_matrix

        xyz, rpy = mount_from_optical(se3_matrix(np.asarray(position, float), np.asarray(quaternion, float)))
        return cls.from_camera_info(msg, xyz, rpy, name)

    # ------------------------------------------------------------------ parameters
    @property
    def width(self) -> int:
        """Image width (px)."""
        return self.config.width

    @property
    def height(self) -> int:
        """Image height (px)."""
        return self.config.height

    @property
    def K(self) -> np.ndarray:  # noqa: N802 - the usual name
        """The 3×3 intrinsic matrix (read-only)."""
        return self._K

    @property
    def R(self) -> np.ndarray:  # noqa: N802
        """Rotation of the optical frame in ``base_link`` (columns: optical x, y, z in base_link)."""
        return self._R

    @property
    def t(self) -> np.ndarray:
        """Position of the camera (optical centre) in ``base_link`` (m)."""
        return self._t

    # ------------------------------------------------------------------ projection
    def pixel_to_optical(self, uv, z) -> np.ndarray:
        """Optical-frame points ``(N, 3)`` of pixels ``uv`` ``(N, 2)`` at depths ``z`` (scalar or ``(N,)``, m)."""
        uv = np.asarray(uv, float).reshape(-1, 2)
        z = np.broadcast_to(np.asarray(z, float).reshape(-1), (uv.shape[0],))
        c = self.config
        return np.column_stack(((uv[:, 0] - c.cx) / c.fx * z, (uv[:, 1] - c.cy) / c.fy * z, z))

    def pixel_to_base(self, uv, z) -> np.ndarray:
        """``base_link`` points ``(N, 3)`` of pixels ``uv`` at depths ``z``: ``R p_o + t``."""
        return self.pixel_to_optical(uv, z) @ self._R.T + self._t

    def base_to_pixel(self, xyz) -> tuple[np.ndarray, np.ndarray]:
        """Pixels ``uv`` ``(N, 2)`` and depths ``z`` ``(N,)`` of ``base_link`` points ``(N, 3)``.

        ``uv`` is NaN for points not in front of the camera (``z ≤ 0``); pixels outside the image are returned
        as they are (test with ``0 ≤ u ≤ width − 1``).
        """
        p = (np.asarray(xyz, float).reshape(-1, 3) - self._t) @ self._R  # R^T (p − t), row-wise
        z = p[:, 2]
        c = self.config
        with np.errstate(divide="ignore", invalid="ignore"):
            zs = np.where(z > 0, z, np.nan)
            uv = np.column_stack((c.fx * p[:, 0] / zs + c.cx, c.fy * p[:, 1] / zs + c.cy))
        return uv, z

    def rays_base(self, rows=None, cols=None) -> np.ndarray:
        """Directions ``(R, C, 3)`` in ``base_link`` of the pixels ``rows × cols`` scaled to unit optical depth.

        A pixel at depth ``z`` is ``z · ray + t``. ``rows``/``cols``: 1-D integer pixel indices (default all).
        """
        c = self.config
        r = np.arange(c.height) if rows is None else np.asarray(rows).reshape(-1)
        q = np.arange(c.width) if cols is None else np.asarray(cols).reshape(-1)
        xn = (q - c.cx) / c.fx
        yn = (r - c.cy) / c.fy
        R = self._R
        return xn[None, :, None] * R[:, 0] + yn[:, None, None] * R[:, 1] + R[:, 2]

    def depth_to_base(self, depth, rows=None, cols=None) -> np.ndarray:
        """``base_link`` points ``(R, C, 3)`` of a depth image ``(H, W)`` (m) on the pixels ``rows × cols``.

        Vectorised deprojection of the whole image (default) or a sub-grid; NaN where the depth is
        missing (0, negative, NaN or inf).
        """
        d = np.asarray(depth)
        if d.shape != (self.height, self.width):
            raise InputError(f"depth image {d.shape} does not match the {self.height}×{self.width} camera "
                             "(depth must be aligned to colour)")
        r = np.arange(self.height) if rows is None else np.asarray(rows).reshape(-1)
        q = np.arange(self.width) if cols is None else np.asarray(cols).reshape(-1)
        sub = d[np.ix_(r, q)].astype(float)
        sub[~(np.isfinite(sub) & (sub > 0))] = np.nan
        return sub[..., None] * self.rays_base(r, q) + self._t


def load_camera(name_or_path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> CameraModel:
    """Load a built-in camera by name (``realsense_d435``) or a camera YAML file, with ``--set`` overrides."""
    return CameraModel(load_config(CameraModelConfig, resolve_builtin("cameras", name_or_path), overrides))
