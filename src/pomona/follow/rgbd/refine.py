"""Box refinement and occlusion from depth: the tracker's box fitted to the person it holds (seed 001 §2.2.1, §2.2.3).

Seed 001's DiMP has two stages, "target localization and bounding-box refinement"
(§2.2.3). Our classical trackers localise but do not refine: KCF keeps the box of
the first frame whatever the target's distance, so a worker walking away leaves
the box too large and one coming nearer outgrows it — and the keypoint check
(head and feet in the box) and the appearance embedding need the box on the body.
The depth image refines it:

* :func:`refine_box` — the person's silhouette: the pixels of a window around the
  box (``grow`` × its size on each side, and at least ``max_width`` × ``max_height``
  at the target's depth, so that something too large for a person is seen whole)
  whose depth is within ``band`` of the target's masked depth (eqs. 1–3) and that
  stand above the ground (base_link ``z ≥ min_z``), the connected component
  (4-neighbour, ``scipy.ndimage.label``) holding most of the elliptical mask's
  pixels, and its bounding box — extended down to the ground line when the
  component reaches the ``min_z`` cut (the feet went with the ground beside them);
  a component wider than ``max_width`` or taller than ``max_height`` (a wall, a
  hedge, a person merged with a trunk at the same depth) gives no refinement;
* :func:`occluded_share` — seed Table 4's *target switching due to occlusion*:
  something passing between the camera and the worker first covers part of the
  elliptical mask with nearer depths, and the median (eq. 3) slides onto it over a
  few frames, too smoothly for the jump trigger. The share of the mask's valid
  pixels nearer than the target's recent depth (an exponential average over
  ``depth_smoothing_s``) minus ``occlusion_margin`` rises at once; above
  ``max_share`` the lock drops the target (:mod:`.lock`: the robot stops until the
  detector and ReID find the worker again) before the tracker drifts onto the occluder.
  The mask is that of eqs. (1)–(2) on the box clipped to the image, as in
  :func:`~pomona.follow.rgbd.depth.target_depth`.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from pomona.config import ConfigModel
from pomona.errors import InputError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.camera import CameraModel
from pomona.follow.rgbd.depth import TargetDepthConfig, ellipse_window


class RefineConfig(ConfigModel):
    """Depth refinement of the tracker's box and the occlusion trigger (ours; seed 001 §2.2.3 refines DiMP's box)."""

    enabled: bool = Field(True, description="fit the box to the person's depth silhouette each frame")
    band: float = Field(0.2, gt=0, description="a pixel is the person's when its depth is within this of the target's (m)")
    grow: float = Field(0.35, ge=0, description="search window: the box grown by this fraction of its size on each side")
    min_z: float = Field(0.08, description="pixels lower than this above the ground (base_link z, m) are ground")
    reinit_iou: float = Field(0.8, gt=0, le=1, description="re-initialise the tracker on the refined box when they overlap less")
    min_pixels: int = Field(50, ge=1, description="a silhouette with fewer pixels is not trusted (the box is kept)")
    max_width: float = Field(1.0, gt=0, description="a silhouette wider than this (m at the target's depth) is not one "
                             "person (something beside or in front at the same depth): the box is kept")
    max_height: float = Field(2.2, gt=0, description="likewise for its height (m)")
    ground_cut: float = Field(0.05, ge=0, description="a silhouette whose lowest pixels are within this above min_z "
                              "stands on the ground: its box is extended down to the ground line (m)")
    occlusion_margin: float = Field(0.2, gt=0, description="mask pixels this much nearer than the target are an occluder (m)")
    depth_smoothing_s: float = Field(0.4, gt=0, description="time constant of the target's reference depth (s)")
    max_share: float = Field(0.25, gt=0, le=1, description="occluder pixels above this share of the mask → the target "
                             "is lost until the detector and ReID find it again")


def _ray_z(camera: CameraModel, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """``(R, C)`` base_link z of the pixels' rays at unit optical depth (``CameraModel.rays_base``'s z; separable)."""
    c, R = camera.config, camera.R
    return (R[2, 0] * (cols - c.cx) / c.fx)[None, :] + (R[2, 1] * (rows - c.cy) / c.fy + R[2, 2])[:, None]


def search_window(box: Box, target_z: float, camera: CameraModel, cfg: RefineConfig | None = None) -> Box | None:
    """The window :func:`refine_box` labels: ``box`` grown by ``grow`` on each side, and at least ``max_width`` ×
    ``max_height`` metres (+ 2 px) at ``target_z`` about the box centre — so that a silhouette too wide or too tall
    for one person is seen to be (a window no wider than the limit would cut a wall to a person's width)."""
    cfg = cfg or RefineConfig()
    k = camera.K
    uc, vc = box.centre
    half_w = max(box.w * (0.5 + cfg.grow), 0.5 * cfg.max_width * k[0, 0] / target_z + 2.0)
    half_h = max(box.h * (0.5 + cfg.grow), 0.5 * cfg.max_height * k[1, 1] / target_z + 2.0)
    return Box.from_corners(uc - half_w, vc - half_h, uc + half_w, vc + half_h).clip(camera.width, camera.height)


def refine_box(depth: np.ndarray, box: Box, target_z: float, camera: CameraModel,
               cfg: RefineConfig | None = None, depth_cfg: TargetDepthConfig | None = None) -> Box | None:
    """The bounding box of the person's depth silhouette around ``box`` (None: no trustworthy silhouette).

    Steps (module docstring): the :func:`search_window`; its pixels within ``band`` of ``target_z`` and at
    least ``min_z`` above the ground; the 4-connected component holding most of the elliptical mask of
    eqs. (1)–(2); its bounding box, rejected (None) when it has fewer than ``min_pixels`` pixels or is wider
    than ``max_width`` / taller than ``max_height`` at ``target_z``. A component whose lowest pixels are at
    the ``min_z`` cut stands on the ground: its box is extended down to the row where the ground meets it
    (the feet, which the height rule removed with the ground beside them).
    """
    from scipy import ndimage

    cfg = cfg or RefineConfig()
    d_all = np.asarray(depth)
    if d_all.shape != (camera.height, camera.width):
        raise InputError(f"depth image {d_all.shape} does not match the {camera.height}×{camera.width} camera")
    h, w = d_all.shape
    vis = box.clip(w, h)
    if vis is None or not np.isfinite(target_z) or target_z <= 0:
        return None
    win = search_window(vis, target_z, camera, cfg)
    if win is None:
        return None
    r0, r1 = int(np.floor(win.y)), min(int(np.ceil(win.y + win.h)), h)
    c0, c1 = int(np.floor(win.x)), min(int(np.ceil(win.x + win.w)), w)
    rows, cols = np.arange(r0, r1), np.arange(c0, c1)
    d = d_all[r0:r1, c0:c1]
    with np.errstate(invalid="ignore"):
        person = np.abs(d - target_z) <= cfg.band
    ray_z = _ray_z(camera, rows, cols)
    height = d * ray_z + float(camera.t[2])  # base_link height of each pixel
    person &= height >= cfg.min_z
    labels, n = ndimage.label(person)
    if n == 0:
        return None
    dc = depth_cfg or TargetDepthConfig()
    er0, ec0, ell = ellipse_window(d_all.shape, vis, dc.a_frac, dc.b_frac)
    rr, cc = np.nonzero(ell)
    rr, cc = rr + (er0 - r0), cc + (ec0 - c0)
    inside = (rr >= 0) & (rr < labels.shape[0]) & (cc >= 0) & (cc < labels.shape[1])
    votes = np.bincount(labels[rr[inside], cc[inside]], minlength=n + 1)
    votes[0] = 0
    k = int(np.argmax(votes))
    if votes[k] == 0:
        return None
    blob = labels == k
    if int(np.count_nonzero(blob)) < cfg.min_pixels:
        return None
    br, bc = np.flatnonzero(blob.any(axis=1)), np.flatnonzero(blob.any(axis=0))
    top, bottom = r0 + br[0], r0 + br[-1] + 1
    low = blob[br[-1]]
    z_low = float(np.median(d[br[-1]][low]))
    if float(height[br[-1]][low].min()) <= cfg.min_z + cfg.ground_cut:
        # standing on the ground: down to the row where a point at the bottom's depth has height 0 (ray_z is
        # linear in v: z · ray_z(v) + t_z = 0), in the bottom's middle column
        col = int(round(np.median(np.flatnonzero(low))))
        rz = _ray_z(camera, np.array([br[-1], br[-1] + 1]) + r0, np.array([col + c0]))[:, 0]
        slope = float(rz[1] - rz[0])
        if slope < 0:
            v_ground = br[-1] + r0 + (-float(camera.t[2]) / z_low - float(rz[0])) / slope
            bottom = int(np.clip(np.floor(v_ground + 0.5), bottom, h))
    fit = Box.from_corners(c0 + bc[0], top, c0 + bc[-1] + 1, bottom)
    kk = camera.K
    if fit.w * target_z / kk[0, 0] > cfg.max_width or fit.h * target_z / kk[1, 1] > cfg.max_height:
        return None
    return fit


def occluded_share(depth: np.ndarray, box: Box, reference_z: float, cfg: RefineConfig | None = None,
                   depth_cfg: TargetDepthConfig | None = None) -> float:
    """Share (0–1) of the elliptical mask's valid pixels nearer than ``reference_z − occlusion_margin``.

    Valid: within ``[min_depth, max_depth]`` of ``depth_cfg``. 0 when ``reference_z`` is not finite (no
    reference yet), the box is outside the image or no mask pixel has a valid depth.
    """
    cfg = cfg or RefineConfig()
    dc = depth_cfg or TargetDepthConfig()
    d = np.asarray(depth)
    vis = box.clip(d.shape[1], d.shape[0])
    if vis is None or not np.isfinite(reference_z):
        return 0.0
    r0, c0, win = ellipse_window(d.shape, vis, dc.a_frac, dc.b_frac)
    vals = d[r0:r0 + win.shape[0], c0:c0 + win.shape[1]][win]
    vals = vals[(vals >= dc.min_depth) & (vals <= dc.max_depth)]
    if vals.size == 0:
        return 0.0
    return float(np.count_nonzero(vals < reference_z - cfg.occlusion_margin)) / float(vals.size)
