"""Ground truth of the camera path: which walker each pixel shows, boxes and positions (seed 001 §2.2.1, §3.2).

Seed 001 scores the RGB-D tracker by its box on the target (§2.2.1: DiMP's box,
the elliptical depth mask inside it) and its 3-D localisation error (§3.2.2:
0.071 m on average). :class:`CameraTruth` gives, for the world's current pose
(the pose the frame was rendered at: ``Simulation.pose_world(t)``, then render,
then :meth:`CameraTruth.people`):

- the **visible box**: the box of the walker's pixels in a segmentation render
  (MuJoCo ``enable_segmentation_rendering``: geom per pixel → the world's
  ``geom_label`` / ``geom_object`` tables → walker id);
- the **full box**: the box of the walker rendered *alone* (every other geom
  hidden through MuJoCo's geom groups), head top to feet, clipped to the image,
  ignoring occlusion; and its pixel count, so the **visible fraction** is
  visible pixels / pixels of the walker alone — exact, not approximated;
- the torso centre in ``base_link`` and in the optical frame (its depth).

Walkers not present, behind the camera or out of the image (no pixel when
rendered alone) are absent; a walker fully hidden behind another is listed with
0 visible pixels and no visible box. Boxes follow OpenCV's rectangle convention
(pixels ``x … x + w − 1``), as :class:`pomona.follow.rgbd.box.Box`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.follow.rgbd.box import Box
from pomona.sim import labels
from pomona.sim.camera import R_OPTICAL_MJCAM, CameraConfig, intrinsics, make_renderer
from pomona.sim.walker import HIDDEN_Z

ALONE_GROUP = 5  # MuJoCo geom group used to render one walker alone


@dataclass(frozen=True)
class PersonInView:
    """One walker in a camera image: pixel counts, boxes and its torso centre."""

    id: int
    visible_pixels: int
    alone_pixels: int
    visible_box: Box | None
    full_box: Box
    centre_base: np.ndarray  # torso centre (m) in base_link
    centre_optical: np.ndarray  # torso centre (m) in the optical frame (z = depth)

    @property
    def visible_fraction(self) -> float:
        """Visible pixels / pixels of the walker rendered alone (0–1)."""
        return self.visible_pixels / self.alone_pixels if self.alone_pixels else 0.0


def _box(mask: np.ndarray) -> Box | None:
    """The OpenCV-style box of the true pixels of ``mask`` (None: none)."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return None
    return Box.from_corners(cols[0], rows[0], cols[-1] + 1, rows[-1] + 1)


class CameraTruth:
    """Per-walker truth of camera ``cfg`` of a compiled ``world``; :meth:`close` (or ``with``) when done."""

    def __init__(self, world, cfg: CameraConfig, min_pixels: int = 1) -> None:
        import mujoco

        self.world = world
        self.cfg = cfg
        self.K = intrinsics(cfg)
        self.min_pixels = int(min_pixels)
        self._cam = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_CAMERA, cfg.name)
        if self._cam < 0:
            from pomona.errors import ConfigError

            raise ConfigError(f"the world has no camera {cfg.name!r}")
        self._seg = make_renderer(world.model, cfg, "segmentation")
        ngeom = world.model.ngeom
        person = world.geom_label == labels.PERSON
        self._lut = np.full(ngeom + 1, -1, np.int32)  # geom id (+1, so -1 → 0) → walker id
        self._lut[1:][person] = world.geom_object[person]
        self._geoms = {w.id: np.flatnonzero(person & (world.geom_object == w.id)) for w in world.walkers}
        self._alone = mujoco.MjvOption()
        self._alone.geomgroup[:] = 0
        self._alone.geomgroup[ALONE_GROUP] = 1

    def _render(self, option=None) -> np.ndarray:
        import mujoco

        self._seg.update_scene(self.world.data, camera=self.cfg.name, scene_option=option)
        seg = self._seg.render()
        return np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)

    def walker_ids(self) -> np.ndarray:
        """The walker id seen at each pixel ``(H, W)`` int32 (-1: no walker), at the world's current pose."""
        return self._lut[self._render() + 1]

    def camera_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and rotation of the optical frame in the world, as MuJoCo rendered it."""
        d = self.world.data
        return d.cam_xpos[self._cam].copy(), d.cam_xmat[self._cam].reshape(3, 3) @ R_OPTICAL_MJCAM

    def _maybe_in_view(self, centre: np.ndarray, radius: float) -> bool:
        """Conservative frustum test of a sphere in the optical frame."""
        x, y, z = centre
        far = z + radius
        if far <= 0:
            return False
        tan_h = (self.cfg.width / 2) / self.K[0, 0]
        tan_v = (self.cfg.height / 2) / self.K[1, 1]
        return abs(x) - radius < far * tan_h and abs(y) - radius < far * tan_v

    def alone_mask(self, walker_id: int) -> np.ndarray:
        """Pixels ``(H, W)`` bool of one walker rendered with every other geom hidden."""
        model = self.world.model
        saved = model.geom_group.copy()
        try:
            model.geom_group[:] = 0
            model.geom_group[self._geoms[walker_id]] = ALONE_GROUP
            return self._render(self._alone) >= 0
        finally:
            model.geom_group[:] = saved

    def people(self, ids: np.ndarray | None = None) -> list[PersonInView]:
        """Every walker in the image at the world's current pose, by id (see the module docstring).

        ``ids`` is a :meth:`walker_ids` image already rendered at this pose (else
        one is rendered).
        """
        d = self.world.data
        ids = self.walker_ids() if ids is None else ids
        cam_t, cam_r = self.camera_pose()
        base_t = d.xpos[self.world.robot_body].copy()
        base_r = d.xmat[self.world.robot_body].reshape(3, 3)
        out = []
        for w in self.world.walkers:
            torso = d.geom_xpos[w.torso_geom].copy()
            if torso[2] < HIDDEN_Z / 2:  # not present: parked under the ground
                continue
            centre_opt = cam_r.T @ (torso - cam_t)
            mid = cam_r.T @ (torso - np.array([0.0, 0.0, w.body.torso_z[0] - w.body.height / 2]) - cam_t)
            if not self._maybe_in_view(mid, 0.5 * w.body.height + 0.6):
                continue
            alone = self.alone_mask(w.id)
            n_alone = int(np.count_nonzero(alone))
            if n_alone < self.min_pixels:
                continue
            visible = ids == w.id
            out.append(PersonInView(
                id=w.id, visible_pixels=int(np.count_nonzero(visible)), alone_pixels=n_alone,
                visible_box=_box(visible), full_box=_box(alone), centre_base=base_r.T @ (torso - base_t),
                centre_optical=centre_opt))
        return out

    def at(self, sim, t: float) -> list[PersonInView]:
        """Pose ``sim`` (a :class:`pomona.sim.recorder.Simulation`) at ``t`` (s) and return :meth:`people`."""
        sim.pose_world(float(t))
        return self.people()

    def close(self) -> None:
        """Free the GL context."""
        if self._seg is not None:
            self._seg.close()
        self._seg = None

    def __enter__(self) -> CameraTruth:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
