"""The target's depth from an elliptical mask in its box (seed 001 §2.2.1, eqs. (1)–(3)).

A RealSense camera loses depth in strong sunlight, so the depth at the box's
centre pixel is often 0. Seed 001 instead takes the median depth over an ellipse
centred on the box ``(x, y)`` centre:

    a = width / 8          (1)
    b = height / 8         (2)
    new_depth = depth ⊙ mask   (3)

then removes the zero (missing) pixels and takes the median of the rest.

Choices the seed leaves open (ours):

* ``a`` and ``b`` are the **semi-axes** along ``u`` and ``v`` (as ``cv2.ellipse``'s
  ``axes``): the mask is the pixels whose centres satisfy
  ``((u − uc)/a)² + ((v − vc)/b)² ≤ 1``, about ``π a b = π w h / 64`` pixels
  (≈ 5 % of the box, its central core: the torso, not the background beside it);
* a box partly outside the image is clipped to the image first (the tracker may
  report a box past the border); the ellipse is that of the visible part;
* depths outside ``[min_depth, max_depth]`` and NaN/inf count as missing like 0;
* the estimate fails (``ok = False`` with a ``reason``, depth NaN) when the box is
  outside the image, the mask is empty, or fewer than ``min_valid`` pixels remain.
  Ordinary bad frames never raise: the caller turns a failure into a safe state.

:func:`target_position` then places the box centre at that depth in ``base_link``
with the pinhole model (seed 001 §2.2.1, last paragraph; :mod:`.camera`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field, model_validator

from pomona.config import ConfigModel
from pomona.errors import InputError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.camera import CameraModel


class TargetDepthConfig(ConfigModel):
    """The elliptical-mask depth of seed 001 §2.2.1."""

    a_frac: float = Field(1 / 8, gt=0, le=0.5, description="seed 001 eq. (1): semi-axis a = width × 1/8 (along u)")
    b_frac: float = Field(1 / 8, gt=0, le=0.5, description="seed 001 eq. (2): semi-axis b = height × 1/8 (along v)")
    min_valid: int = Field(5, ge=1, description="fewer valid depth pixels in the mask: no estimate (ours)")
    min_depth: float = Field(0.1, ge=0, description="depths below this are missing (m; the D435 sees from ≈ 0.3 m)")
    max_depth: float = Field(10.0, gt=0, description="depths beyond this are missing (m; seed 001 follows at ≤ 6 m)")

    @model_validator(mode="after")
    def _order(self) -> TargetDepthConfig:
        if self.min_depth >= self.max_depth:
            raise ValueError("min_depth must be below max_depth")
        return self


@dataclass(frozen=True)
class DepthEstimate:
    """The target's depth (m along the optical axis; NaN when ``ok`` is False) and how it was found."""

    depth: float
    n_mask: int  # pixels in the ellipse
    n_valid: int  # of them with a usable depth
    ok: bool
    reason: str = ""  # why not ok ("" when ok)


def _semi_axes(box: Box, a_frac: float, b_frac: float) -> tuple[float, float]:
    return box.w * a_frac, box.h * b_frac


def ellipse_window(shape: tuple[int, int], box: Box, a_frac: float = 1 / 8,
                   b_frac: float = 1 / 8) -> tuple[int, int, np.ndarray]:
    """The ellipse of eqs. (1)–(2) on its bounding window: ``(row0, col0, mask)``.

    ``mask`` is bool over rows ``row0 …`` and columns ``col0 …`` of an image of ``shape`` ``(H, W)``,
    already cut to the image (it may be empty, shape ``(0, k)``). ``box`` is used as given (not clipped).
    """
    h, w = int(shape[0]), int(shape[1])
    uc, vc = box.centre
    a, b = _semi_axes(box, a_frac, b_frac)
    r0, r1 = max(int(np.ceil(vc - b)), 0), min(int(np.floor(vc + b)), h - 1)
    c0, c1 = max(int(np.ceil(uc - a)), 0), min(int(np.floor(uc + a)), w - 1)
    if r1 < r0 or c1 < c0:
        return max(r0, 0), max(c0, 0), np.zeros((0, 0), bool)
    dv = ((np.arange(r0, r1 + 1) - vc) / b) ** 2
    du = ((np.arange(c0, c1 + 1) - uc) / a) ** 2
    return r0, c0, dv[:, None] + du[None, :] <= 1.0


def ellipse_mask(shape: tuple[int, int], box: Box, a_frac: float = 1 / 8, b_frac: float = 1 / 8) -> np.ndarray:
    """Bool ``(H, W)`` mask of the ellipse centred on ``box`` with semi-axes ``a_frac·w``, ``b_frac·h`` (eqs. (1)–(2)).

    Only the ellipse's bounding rows and columns are computed (:func:`ellipse_window`).
    """
    out = np.zeros((int(shape[0]), int(shape[1])), bool)
    r0, c0, win = ellipse_window(shape, box, a_frac, b_frac)
    out[r0:r0 + win.shape[0], c0:c0 + win.shape[1]] = win
    return out


def _check_depth(depth) -> np.ndarray:
    d = np.asarray(depth)
    if d.ndim != 2:
        raise InputError(f"depth image must be (H, W), not {d.shape}")
    if not np.issubdtype(d.dtype, np.floating):
        raise InputError(f"depth image must be float metres, not {d.dtype} (scale raw RealSense uint16 by depth_scale)")
    return d


def target_depth(depth, box: Box, cfg: TargetDepthConfig | None = None, expected: float | None = None,
                 gate: float = 0.5, min_share: float = 0.3) -> DepthEstimate:
    """The median valid depth in the elliptical mask of ``box`` (seed 001 §2.2.1, eqs. (1)–(3)).

    ``depth``: ``(H, W)`` float metres, 0 = missing (:class:`~pomona.follow.rgbd.frame.RgbdFrame`).
    Failures come back as ``ok = False`` with a reason (see the module docstring); only a malformed
    image (not 2-D, not float) raises :class:`InputError`.

    ``expected`` (ours, for tracking): the depth the target should have. The median is then taken over the mask
    pixels within ``gate`` of it when at least ``min_share`` of the valid ones are — the background seen between
    a walker's legs or beside a thin body no longer drags the median away — and over all of them otherwise (eq. 3).
    """
    cfg = cfg or TargetDepthConfig()
    d = _check_depth(depth)
    h, w = d.shape
    vis = box.clip(w, h)
    if vis is None:
        return DepthEstimate(float("nan"), 0, 0, False, f"box {box} is outside the {w}×{h} image")
    r0, c0, win = ellipse_window(d.shape, vis, cfg.a_frac, cfg.b_frac)
    n_mask = int(np.count_nonzero(win))
    if n_mask == 0:
        a, b = _semi_axes(vis, cfg.a_frac, cfg.b_frac)
        return DepthEstimate(float("nan"), 0, 0, False, f"elliptical mask of {vis} (a = {a:.2g}, b = {b:.2g} px) "
                             "covers no pixel centre")
    vals = d[r0:r0 + win.shape[0], c0:c0 + win.shape[1]][win]  # eq. (3): depth ⊙ mask, the masked depth set
    with np.errstate(invalid="ignore"):
        vals = vals[(vals >= cfg.min_depth) & (vals <= cfg.max_depth) & (vals > 0)]  # drops 0, NaN and out-of-range
    n_valid = int(vals.size)
    if n_valid < cfg.min_valid:
        return DepthEstimate(float("nan"), n_mask, n_valid, False,
                             f"{n_valid} of {n_mask} mask pixels have depth in [{cfg.min_depth:g}, {cfg.max_depth:g}] m "
                             f"(need {cfg.min_valid})")
    if expected is not None and np.isfinite(expected):
        near = vals[np.abs(vals - expected) <= gate]
        if near.size >= max(cfg.min_valid, min_share * n_valid):
            return DepthEstimate(float(np.median(near)), n_mask, n_valid, True)
    return DepthEstimate(float(np.median(vals)), n_mask, n_valid, True)


def target_position(camera: CameraModel, box: Box, estimate: DepthEstimate) -> np.ndarray:
    """``base_link`` point ``(3,)`` of the centre of ``box`` (clipped to the image) at ``estimate.depth``.

    The pinhole model of seed 001 §2.2.1's last paragraph. Raises :class:`InputError` when the estimate
    is not ok (the caller should have gone to its safe state instead).
    """
    if not estimate.ok or not np.isfinite(estimate.depth):
        raise InputError(f"no target position without a depth: {estimate.reason or 'estimate not ok'}")
    vis = box.clip(camera.width, camera.height)
    if vis is None:
        raise InputError(f"box {box} is outside the {camera.width}×{camera.height} image")
    return camera.pixel_to_base(np.array(vis.centre), estimate.depth)[0]
