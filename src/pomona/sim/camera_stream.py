"""Record simulated cameras into a bag: colour, depth and camera info at each camera's rate.

Topics per camera ``name`` (RealSense-like): ``/name/color/image_raw`` (rgb8),
``/name/depth/image_raw`` (32FC1, metres, 0 = no data), ``/name/color/camera_info``,
all in frame ``name_optical_frame``, whose pose in ``base_link`` goes on ``/tf_static``.
"""

from __future__ import annotations

import numpy as np

from pomona.io import to_ros
from pomona.sim.camera import CameraConfig, CameraRenderer, intrinsics, optical_rotation
from pomona.types import Image, Pose3D, Transform


class CameraStream:
    """Render one camera at its rate while a run is being written."""

    def __init__(self, sim, cfg: CameraConfig, ns: callable) -> None:
        self.sim = sim
        self.cfg = cfg
        self.ns = ns
        self.frame = optical_frame(cfg)
        self.K = intrinsics(cfg)
        n = int(np.floor(sim.duration * cfg.rate_hz + 1e-9)) + 1
        self.times = np.arange(n) / cfg.rate_hz
        self.times = self.times[self.times <= sim.duration]
        self._next = 0
        self.renderer = CameraRenderer(sim.world, cfg, seed=sim.seed)

    def topics(self) -> dict[str, str]:
        """Topic → message type written by this camera."""
        return camera_topics(self.cfg)

    def static_transform(self, stamp_ns: int) -> Transform:
        """``base_link`` → optical frame."""
        return camera_static_transform(self.cfg, stamp_ns)

    def write_until(self, bag, until_ns: int) -> None:
        """Render and write every frame stamped at or before ``until_ns``."""
        while self._next < len(self.times) and self.ns(self.times[self._next]) <= until_ns:
            t = float(self.times[self._next])
            stamp = self.ns(t)
            self.sim.pose_world(t)
            rgb, depth = self.renderer.render()
            write_camera_frame(bag, self.cfg, self.K, stamp, stamp, rgb, depth)
            self._next += 1

    def close(self) -> None:
        """Free the renderer."""
        self.renderer.close()


def optical_frame(cfg: CameraConfig) -> str:
    """The camera's optical frame id (``name_optical_frame``, RealSense-like)."""
    return f"{cfg.name}_optical_frame"


def camera_topics(cfg: CameraConfig) -> dict[str, str]:
    """Topic → message type of one camera: colour, camera info and (with depth) the aligned depth image."""
    base = f"/{cfg.name}"
    out = {f"{base}/color/image_raw": "sensor_msgs/msg/Image", f"{base}/color/camera_info": "sensor_msgs/msg/CameraInfo"}
    if cfg.depth:
        out[f"{base}/depth/image_raw"] = "sensor_msgs/msg/Image"
    return out


def camera_static_transform(cfg: CameraConfig, stamp_ns: int) -> Transform:
    """``base_link`` → the camera's optical frame (its mount)."""
    from pomona.geometry import matrix_to_quat

    pose = Pose3D(np.asarray(cfg.xyz, float), matrix_to_quat(optical_rotation(cfg)))
    return Transform(stamp_ns, "base_link", optical_frame(cfg), pose, static=True)


def write_camera_frame(bag, cfg: CameraConfig, K: np.ndarray, log_ns: int, stamp_ns: int, rgb: np.ndarray,
                       depth: np.ndarray | None) -> None:
    """One frame of ``cfg`` into ``bag`` at log time ``log_ns``: colour (rgb8), camera info, depth (32FC1, m)."""
    base, frame = f"/{cfg.name}", optical_frame(cfg)
    bag.write(f"{base}/color/image_raw", log_ns, to_ros.image_msg(Image(stamp_ns, frame, rgb, "rgb8")))
    bag.write(f"{base}/color/camera_info", log_ns, to_ros.camera_info_msg(stamp_ns, frame, cfg.width, cfg.height, K))
    if depth is not None:
        bag.write(f"{base}/depth/image_raw", log_ns, to_ros.image_msg(Image(stamp_ns, frame, depth, "32FC1")))
