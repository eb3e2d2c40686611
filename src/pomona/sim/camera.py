"""Simulated cameras: colour and depth images rendered by MuJoCo (``mujoco.Renderer``).

A camera is mounted on the robot by its ``camera_link`` pose in ``base_link``
(REP 103: x forward, y left, z up). Images and intrinsics follow the ROS optical
frame (z forward, x right, y down), with a pinhole model whose focal length comes
from the vertical field of view, square pixels and the principal point at the
image centre: ``fx = fy = (H / 2) / tan(fovy / 2)``, ``cx = (W − 1) / 2``,
``cy = (H − 1) / 2`` (pixel centres at integer coordinates, as OpenCV).
Depth is metric depth along the optical axis (z), ``0`` where nothing is hit
(the sky: MuJoCo's far plane) or beyond ``depth_max``; ``noise`` adds
RealSense-like errors (:mod:`pomona.sim.depth_noise`). Rendering runs on the CPU
through OSMesa (Debian ``libosmesa6``) or on EGL, with shadows, reflections and
the skybox switched off (none is used by the worlds; cheaper).
:meth:`CameraRenderer.render_segmentation` gives the geom seen at each pixel
(ground truth, :mod:`pomona.sim.camera_truth`).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from pomona.config import ConfigModel
from pomona.errors import PomonaError
from pomona.sim.depth_noise import DepthNoiseConfig, apply_depth_noise

# rotation of the optical frame in camera_link: optical z = link x, optical x = -link y, optical y = -link z
R_LINK_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
# MuJoCo's camera frame (looks along -z, y up) in the optical frame
R_OPTICAL_MJCAM = np.diag([1.0, -1.0, -1.0])


class CameraConfig(ConfigModel):
    """An RGB-D camera: image size, vertical field of view, rate and mount pose in ``base_link``."""

    name: str = "camera"
    width: int = Field(640, ge=16, le=4096)
    height: int = Field(480, ge=16, le=4096)
    fovy_deg: float = Field(58.0, gt=1, lt=179, description="RealSense D435 colour: ~42° v; depth ~58° v")
    rate_hz: float = Field(5.0, gt=0, le=60)
    xyz: tuple[float, float, float] = (0.2, 0.0, 1.0)
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    depth: bool = True
    depth_max: float = Field(10.0, gt=0, description="depths beyond this are reported as 0 (no data)")
    noise: DepthNoiseConfig | None = Field(None, description="RealSense-like depth errors (seed 001 Fig. 5–6); "
                                           "None: exact rendered depth")


def intrinsics(cfg: CameraConfig) -> np.ndarray:
    """The 3×3 pinhole matrix K of ``cfg`` (see the module docstring)."""
    f = (cfg.height / 2.0) / np.tan(np.radians(cfg.fovy_deg) / 2.0)
    return np.array([[f, 0.0, (cfg.width - 1) / 2.0], [0.0, f, (cfg.height - 1) / 2.0], [0.0, 0.0, 1.0]])


def link_rotation(cfg: CameraConfig) -> np.ndarray:
    """Rotation of ``camera_link`` in ``base_link`` from the mount's roll, pitch, yaw."""
    from pomona.geometry import quat_from_euler, quat_to_matrix

    r, p, y = np.radians(cfg.rpy_deg)
    return quat_to_matrix(quat_from_euler(r, p, y))


def optical_rotation(cfg: CameraConfig) -> np.ndarray:
    """Rotation of the optical frame in ``base_link``."""
    return link_rotation(cfg) @ R_LINK_OPTICAL


def add_camera(body, cfg: CameraConfig) -> None:
    """Add the MuJoCo camera for ``cfg`` to a spec body (the robot)."""
    from pomona.geometry import matrix_to_quat

    cam = body.add_camera()
    cam.name = cfg.name
    cam.pos = list(cfg.xyz)
    x, y, z, w = matrix_to_quat(optical_rotation(cfg) @ R_OPTICAL_MJCAM)
    cam.quat = [w, x, y, z]
    cam.fovy = cfg.fovy_deg


def project(K: np.ndarray, points_optical: np.ndarray) -> np.ndarray:
    """Pixel coordinates ``(N, 2)`` of points ``(N, 3)`` in the optical frame (z > 0)."""
    p = np.asarray(points_optical, float).reshape(-1, 3)
    uv = p @ K.T
    return uv[:, :2] / uv[:, 2:3]


def deproject(K: np.ndarray, uv: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Points ``(N, 3)`` in the optical frame of pixels ``uv`` ``(N, 2)`` at depths ``(N,)``."""
    uv = np.asarray(uv, float).reshape(-1, 2)
    z = np.asarray(depth, float).reshape(-1)
    x = (uv[:, 0] - K[0, 2]) / K[0, 0] * z
    y = (uv[:, 1] - K[1, 2]) / K[1, 1] * z
    return np.column_stack((x, y, z))


def make_renderer(model, cfg: CameraConfig, mode: str = "rgb"):
    """A ``mujoco.Renderer`` of ``cfg``'s size for ``mode`` ``rgb``, ``depth`` or ``segmentation``.

    Shadows, reflections and the skybox are switched off (the worlds use none of
    them; seed 001's frame rates need cheap frames). A missing GL backend is a
    :class:`PomonaError` saying what to install.
    """
    import mujoco

    try:
        r = mujoco.Renderer(model, cfg.height, cfg.width)
    except Exception as exc:  # no GL backend: explain what to install
        raise PomonaError(
            f"camera rendering is unavailable ({exc}); install Debian's libosmesa6 and set MUJOCO_GL=osmesa, "
            "or MUJOCO_GL=egl on a GPU machine"
        ) from None
    for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION, mujoco.mjtRndFlag.mjRND_SKYBOX):
        r.scene.flags[flag] = False
    if mode == "depth":
        r.enable_depth_rendering()
    elif mode == "segmentation":
        r.enable_segmentation_rendering()
    elif mode != "rgb":
        raise ValueError(f"unknown render mode {mode!r}")
    return r


def far_plane(model) -> float:
    """MuJoCo's far clipping distance (m): where nothing was drawn (the sky), the depth renderer returns this."""
    return float(model.vis.map.zfar * model.stat.extent)


class CameraRenderer:
    """Render one camera of a compiled world; call :meth:`close` (or use ``with``) when done.

    ``segmentation`` adds a third renderer for :meth:`render_segmentation`.
    ``seed`` seeds the depth noise (``cfg.noise``): frame ``n`` of a renderer
    draws from ``default_rng([seed, crc32(name), n])``, so a run is reproducible.
    """

    def __init__(self, world, cfg: CameraConfig, *, segmentation: bool = False, seed: int = 0) -> None:
        import zlib

        self.cfg = cfg
        self.world = world
        self._rgb = self._depth = self._seg = None
        self._rgb = make_renderer(world.model, cfg, "rgb")
        self._depth = make_renderer(world.model, cfg, "depth") if cfg.depth else None
        self._seg = make_renderer(world.model, cfg, "segmentation") if segmentation else None
        self._far = far_plane(world.model)
        self._seed = (int(seed), zlib.crc32(cfg.name.encode()))
        self.frames = 0

    def render(self, rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """Colour ``(H, W, 3)`` uint8 and depth ``(H, W)`` float32 (m, 0 = none) at the world's current pose.

        Depth at MuJoCo's far plane (nothing drawn: the sky), beyond
        ``depth_max`` or not finite is 0. With ``cfg.noise`` the depth gets
        RealSense-like errors drawn from ``rng`` (default: this renderer's
        per-frame stream, see the class docstring).
        """
        self._rgb.update_scene(self.world.data, camera=self.cfg.name)
        rgb = self._rgb.render().copy()
        depth = None
        if self._depth is not None:
            self._depth.update_scene(self.world.data, camera=self.cfg.name)
            depth = self._depth.render().astype(np.float32)
            depth[(depth <= 0) | (depth > self.cfg.depth_max) | (depth >= 0.995 * self._far)
                  | ~np.isfinite(depth)] = 0.0
            if self.cfg.noise is not None:
                if rng is None:
                    rng = np.random.default_rng([*self._seed, self.frames])
                depth = apply_depth_noise(depth, rgb, self.cfg.noise, rng)
        self.frames += 1
        return rgb, depth

    def render_segmentation(self, scene_option=None) -> np.ndarray:
        """The geom id seen at each pixel ``(H, W)`` int32, ``-1`` where no geom is (needs ``segmentation=True``).

        ``scene_option`` (a ``mujoco.MjvOption``) can hide geom groups.
        """
        import mujoco

        if self._seg is None:
            raise PomonaError("this CameraRenderer was made without segmentation=True")
        self._seg.update_scene(self.world.data, camera=self.cfg.name, scene_option=scene_option)
        seg = self._seg.render()
        return np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1).astype(np.int32)

    def close(self) -> None:
        """Free the GL contexts (before interpreter shutdown, which MuJoCo's __del__ mishandles)."""
        for r in (self._rgb, self._depth, self._seg):
            if r is not None:
                r.close()
        self._rgb = self._depth = self._seg = None

    def __enter__(self) -> CameraRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
