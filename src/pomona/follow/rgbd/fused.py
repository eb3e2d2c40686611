"""Lidar + camera following: the lidar tracks and ranges the people, the camera says who they are (issue 9).

A 2D lidar localises people well (cm) but tells look-alikes apart poorly (a
torso's width and reflectance); a camera's re-identification tells them apart but
ranges worse and sees a narrow cone. :class:`FusedFollower` is the lidar
:class:`~pomona.follow.follower.Follower` — its tracker, target lock, triggers
and supervisor unchanged — with two things taken from the latest camera frame:

* the verifier's *signatures* are appearance embeddings: each live track is
  projected into the image as a person-sized box (feet on the ground, ``height``
  tall, ``width`` wide, at the lidar's range) and embedded when the keypoint check
  passes (seed 001 §2.2.3: head and feet visible); the lock's verifier is a
  :class:`~pomona.follow.rgbd.reid.ReidVerifier`, so seed 001's triggers (jump,
  disappearance, reappearance, and the lidar's crossing watch) ask the camera;
* the obstacles are the lidar's merged with the depth image's pseudo-laser
  (:func:`~pomona.follow.obstacles.merge_obstacles`): an emergency if either
  sees one (the camera sees things above or below the lidar's plane).

The lock's verifier thresholds are set in the camera's units (``verifier.max_distance
= 1 − reid.min_similarity``), so its position veto can reject a look-alike standing where
the target should be. A frame older than ``max_frame_age_s`` (0.1 s) is not used (no
signatures: the lock keeps its lidar-only behaviour meanwhile). The robot's motion
between the frame and the scan is not compensated: turning at 1.2 rad/s for 1/15 s
moves a box by ≈ 50 px (a person 3 m away is ≈ 110 px wide), so the box is padded
(``person_width`` 0.55 m) and the HueSat depth mask keeps only the person's pixels.
"""

from __future__ import annotations

import numpy as np

from pomona.follow.config import FollowConfig
from pomona.follow.follower import Follower, follow_tracker_config
from pomona.follow.obstacles import Obstacles, merge_obstacles
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.camera import CameraModel
from pomona.follow.rgbd.config import RgbdFollowConfig
from pomona.follow.rgbd.factory import build_parts
from pomona.follow.rgbd.frame import RgbdFrame
from pomona.follow.rgbd.pseudolaser import depth_obstacles
from pomona.follow.verify import LidarVerifier, Verdict
from pomona.types import LaserScan


def person_box(camera: CameraModel, foot_xy: np.ndarray, height: float = 1.75, width: float = 0.55) -> Box | None:
    """The image box of a person standing at ``foot_xy`` (base_link, m): feet at z = 0, head at ``height``,
    ``width`` across the line of sight. None when the person is behind the camera or outside the image."""
    x, y = float(foot_xy[0]), float(foot_xy[1])
    r = float(np.hypot(x, y))
    if r < 1e-6:
        return None
    side = np.array([-y, x]) / r * (width / 2.0)
    corners = np.array([[x + sx, y + sy, z] for sx, sy in (side, -side) for z in (0.0, height)])
    uv, z = camera.base_to_pixel(corners)
    if np.any(z <= 0.05):
        return None
    box = Box.from_corners(uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max())
    return box.clip(camera.width, camera.height)


class FusedVerifier:
    """Issue 5's :class:`~pomona.follow.verify.Verifier` over joined signatures ``[lidar (3), embedding (D)]``.

    The camera decides whenever the candidate has embeddings (and the camera verifier is ready); otherwise the
    lidar verifier does — a worker whose legs a crate hides fails the keypoint check, and the lock would wait for
    camera views that never come. The lidar's distance is scaled into the camera's units (``× camera_limit /
    lidar_limit``), so the lock's single set of thresholds (position veto, same-track leniency) holds for both.
    """

    def __init__(self, lidar: LidarVerifier, camera, dim: int, camera_limit: float) -> None:
        self.lidar, self.camera, self.dim = lidar, camera, int(dim)
        self.scale = float(camera_limit) / float(lidar.cfg.max_distance)

    def reset(self) -> None:
        """A new target: both models start afresh (a gallery is kept)."""
        self.lidar.reset()
        if self.camera is not None and hasattr(self.camera, "reset"):
            self.camera.reset()

    def _split(self, sig: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        sig = np.asarray(sig, float)
        emb = sig[3:]
        return sig[:3], (emb if emb.size == self.dim and np.all(np.isfinite(emb)) else None)

    def learn(self, signature: np.ndarray) -> None:
        """Teach the lidar model its part and the camera model its embedding, when there is one."""
        lid, emb = self._split(signature)
        if np.any(np.isfinite(lid[:2])):
            self.lidar.learn(lid)
        if emb is not None and self.camera is not None:
            self.camera.learn(emb)

    def ready(self) -> bool:
        """Either model can decide."""
        return self.lidar.ready() or (self.camera is not None and self.camera.ready())

    def verify(self, signatures: list[np.ndarray], factor: float = 1.0) -> Verdict:
        """The camera's verdict on the candidate's embeddings, else the lidar's (distance in the camera's units)."""
        parts = [self._split(s) for s in signatures]
        embs = [e for _, e in parts if e is not None]
        if embs and self.camera is not None and self.camera.ready():
            return self.camera.verify(embs, factor)
        lids = [lid for lid, _ in parts if np.any(np.isfinite(lid[:2]))]
        if not lids or not self.lidar.ready():
            return Verdict(False, float("inf"))
        v = self.lidar.verify(lids, factor)
        return Verdict(v.accepted, v.distance * self.scale)


class FusedFollower(Follower):
    """The lidar follower with camera re-identification and pseudo-laser obstacles (see the module docstring)."""

    def __init__(self, model, camera: CameraModel, config: FollowConfig | None = None,
                 rgbd_config: RgbdFollowConfig | None = None, laser_in_base: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 tracker_config=None, threshold: float | None = None, *, embedder=None, keypoints=None, verifier=None,
                 gallery=None, target_person: str | None = None, max_frame_age_s: float = 0.1,
                 person_height: float = 1.75, person_width: float = 0.55) -> None:
        self.rgbd = rgbd_config or RgbdFollowConfig()
        cfg = (config or FollowConfig()).model_copy(deep=True)
        lidar_cfg = cfg.verifier.model_copy()
        # the lock's thresholds in the camera verifier's units (distance = 1 − cosine, not the lidar's standardised
        # distance of ~4.5): its position veto (position_veto × max_distance) and same-track leniency scale with it
        cfg.verifier.max_distance = 1.0 - self.rgbd.reid.min_similarity
        parts = build_parts(self.rgbd, tracker=False, detector=False, embedder=embedder, keypoints=keypoints,
                            verifier=verifier, gallery=gallery, target_person=target_person)
        fused = FusedVerifier(LidarVerifier(lidar_cfg), parts.verifier, parts.embedder.dim, cfg.verifier.max_distance)
        super().__init__(model, cfg, tracker_config or follow_tracker_config(), fused, threshold)
        self.camera = camera
        self.embedder, self.keypoints = parts.embedder, parts.keypoints
        self.laser_in_base = np.asarray(laser_in_base, float)  # x, y, yaw of the laser in base_link
        self.max_frame_age_ns = int(max_frame_age_s * 1e9)
        self.person_height, self.person_width = float(person_height), float(person_width)
        self._frame: RgbdFrame | None = None
        self.camera_signatures = 0  # embeddings computed (for the report)

    def on_frame(self, frame: RgbdFrame) -> None:
        """Keep the latest camera frame (the next scans use it while it is fresh)."""
        self._frame = frame

    def _fresh_frame(self, stamp_ns: int) -> RgbdFrame | None:
        f = self._frame
        if f is None or abs(stamp_ns - f.stamp_ns) > self.max_frame_age_ns:
            return None
        return f

    def _laser_to_base(self, xy: np.ndarray) -> np.ndarray:
        c, s = np.cos(self.laser_in_base[2]), np.sin(self.laser_in_base[2])
        xy = np.asarray(xy, float).reshape(-1, 2)
        return np.column_stack((self.laser_in_base[0] + c * xy[:, 0] - s * xy[:, 1],
                                self.laser_in_base[1] + s * xy[:, 0] + c * xy[:, 1]))

    def _base_to_laser(self, xy: np.ndarray) -> np.ndarray:
        c, s = np.cos(self.laser_in_base[2]), np.sin(self.laser_in_base[2])
        d = np.asarray(xy, float).reshape(-1, 2) - self.laser_in_base[:2]
        return np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))

    def _signatures(self, scan: LaserScan, tracks_scan) -> dict[int, np.ndarray]:
        """Per live track: its lidar signature and its camera embedding (NaN where the camera has none), joined
        for the :class:`FusedVerifier`."""
        lidar = super()._signatures(scan, tracks_scan)
        cam = self._camera_signatures(scan, tracks_scan)
        dim = self.lock.verifier.dim
        out = {}
        for tid in set(lidar) | set(cam):
            out[tid] = np.concatenate((lidar.get(tid, np.full(3, np.nan)), cam.get(tid, np.full(dim, np.nan))))
        return out

    def _camera_signatures(self, scan: LaserScan, tracks_scan) -> dict[int, np.ndarray]:
        """Camera embeddings of the live tracks (by id), from the latest fresh frame; {} without one."""
        frame = self._fresh_frame(scan.stamp_ns)
        live = [t for t in tracks_scan if not t.misses]
        if frame is None or not live or self.embedder is None:
            return {}
        base = self._laser_to_base(np.array([t.position for t in live]))
        out = {}
        for t, xy in zip(live, base):
            box = person_box(self.camera, xy, self.person_height, self.person_width)
            if box is None:
                continue
            if self.keypoints is not None and not self.keypoints.check(frame.rgb, frame.depth, box).ok:
                continue
            out[t.id] = self.embedder.embed(frame.rgb, frame.depth, box)
            self.camera_signatures += 1
        return out

    def _obstacles(self, scan: LaserScan, target_xy: np.ndarray | None) -> Obstacles:
        lidar = super()._obstacles(scan, target_xy)
        frame = self._fresh_frame(scan.stamp_ns)
        if frame is None:
            return lidar
        tgt_base = None if target_xy is None else self._laser_to_base(target_xy)[0]
        # the pseudo-laser in base_link, with the corridor measured from the robot's front edge there
        cfg_base = self.config.model_copy(update={"front_offset": self.config.front_offset + float(self.laser_in_base[0])})
        cam = depth_obstacles(frame.depth, self.camera, cfg_base, self.rgbd.pseudo_laser, tgt_base)
        if cam.count:
            cam = Obstacles(centroids=self._base_to_laser(cam.centroids), sizes=cam.sizes, distances=cam.distances,
                            emergency=cam.emergency, free=cam.free, invalid_fraction=cam.invalid_fraction)
        return merge_obstacles(lidar, cam)
