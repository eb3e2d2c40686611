"""Box refinement and occlusion from depth: the tracker's box fitted to the person it holds (seed 001 §2.2.1, §2.2.3).

Seed 001's DiMP has two stages, "target localization and bounding-box refinement"
(§2.2.3). Our classical trackers localise but do not refine: KCF keeps the box of
the first frame whatever the target's distance, so a worker walking away leaves
the box too large and one coming nearer outgrows it — and the keypoint check
(head and feet in the box) and the appearance embedding need the box on the body.
The depth image refines it:

* :func:`refine_box` — the person's silhouette: the pixels of a window around the
  box (``grow`` × its size on each side) whose depth is within ``band`` of the
  target's masked depth (eqs. 1–3) and that stand above the ground (base_link
  ``z ≥ min_z``), the connected component (4-neighbour, ``scipy.ndimage.label``)
  holding most of the elliptical mask's pixels, and its bounding box;
* :func:`occluded_share` — seed Table 4's *target switching due to occlusion*:
  something passing between the camera and the worker first covers part of the
  elliptical mask with nearer depths, and the median (eq. 3) slides onto it over a
  few frames, too smoothly for the jump trigger. The share of the mask's valid
  pixels nearer than the target's recent depth (an exponential average over
  ``depth_smoothing_s``) minus ``margin`` rises at once; above
  ``max_share`` the lock re-identifies before the tracker drifts onto the occluder.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from pomona.config import ConfigModel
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
    occlusion_margin: float = Field(0.2, gt=0, description="mask pixels this much nearer than the target are an occluder (m)")
    depth_smoothing_s: float = Field(0.4, gt=0, description="time constant of the target's reference depth (s)")
    max_share: float = Field(0.25, gt=0, le=1, description="occluder pixels above this share of the mask → re-identify")


def refine_box(depth: np.ndarray, box: Box, target_z: float, camera: CameraModel,
               cfg: RefineConfig | None = None, depth_cfg: TargetDepthConfig | None = None) -> Box | None:
    """The bounding box of the person's depth silhouette around ``box`` (None: no trustworthy silhouette)."""
    from scipy import ndimage

    cfg = cfg or RefineConfig()
    h, w = depth.shape
    gx, gy = box.w * cfg.grow, box.h * cfg.grow
    win = Box.from_corners(box.x - gx, box.y - gy, box.x + box.w + gx, box.y + box.h + gy).clip(w, h)
    if win is None or not np.isfinite(target_z):
        return None
    c0, r0, cw, rh = win.as_int()
    rows, cols = np.arange(r0, min(r0 + rh, h)), np.arange(c0, min(c0 + cw, w))
    d = depth[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
    person = np.abs(d - target_z) <= cfg.band
    if cfg.min_z is not None:
        z = d * camera.rays_base(rows, cols)[..., 2] + float(camera.t[2])  # base_link height of each pixel
        person &= z >= cfg.min_z
    labels, n = ndimage.label(person)
    if n == 0:
        return None
    dc = depth_cfg or TargetDepthConfig()
    er0, ec0, ell = ellipse_window(depth.shape, box, dc.a_frac, dc.b_frac)
    core = np.zeros_like(person)
    rr, cc = np.nonzero(ell)
    rr, cc = rr + er0 - rows[0], cc + ec0 - cols[0]
    inside = (rr >= 0) & (rr < person.shape[0]) & (cc >= 0) & (cc < person.shape[1])
    core[rr[inside], cc[inside]] = True
    votes = np.bincount(labels[core], minlength=n + 1)
    votes[0] = 0
    k = int(np.argmax(votes))
    if votes[k] == 0:
        return None
    blob = labels == k
    if int(np.count_nonzero(blob)) < cfg.min_pixels:
        return None
    br, bc = np.flatnonzero(blob.any(axis=1)), np.flatnonzero(blob.any(axis=0))
    fit = Box.from_corners(cols[0] + bc[0], rows[0] + br[0], cols[0] + bc[-1] + 1, rows[0] + br[-1] + 1)
    k = camera.K
    if fit.w * target_z / k[0, 0] > cfg.max_width or fit.h * target_z / k[1, 1] > cfg.max_height:
        return None
    return fit


def occluded_share(depth: np.ndarray, box: Box, reference_z: float, cfg: RefineConfig | None = None,
                   depth_cfg: TargetDepthConfig | None = None) -> float:
    """Share (0–1) of the elliptical mask's valid pixels nearer than ``reference_z − occlusion_margin``."""
    cfg = cfg or RefineConfig()
    dc = depth_cfg or TargetDepthConfig()
    if not np.isfinite(reference_z):
        return 0.0
    r0, c0, win = ellipse_window(depth.shape, box, dc.a_frac, dc.b_frac)
    vals = depth[r0:r0 + win.shape[0], c0:c0 + win.shape[1]][win]
    vals = vals[(vals >= dc.min_depth) & (vals <= dc.max_depth)]
    if vals.size == 0:
        return 0.0
    return float(np.count_nonzero(vals < reference_z - cfg.occlusion_margin)) / float(vals.size)
