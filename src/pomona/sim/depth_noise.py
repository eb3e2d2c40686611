"""RealSense-like depth errors for rendered depth images (seed 001 §2.2.1, Fig. 5–6).

Seed 001 §2.2.1: outdoors the RealSense camera "is sensitive to strong
illumination, which often results in missing depth information in local
regions" (Fig. 6: holes), and its depth images carry noise points (Fig. 5). A
rendered depth image is exact, so :func:`apply_depth_noise` adds, in order:

1. **Axial noise** growing with the square of the depth, the stereo model of the
   D400 series (Intel, *Tuning depth cameras for best performance*, Grunnet-Jepsen
   et al., the "depth RMS error" formula): ``σ(z) = z² · subpixel / (f · B)``.
   With the D435's baseline ``B = 50 mm``, ``f ≈ 385 px`` (depth at 640×480) and a
   subpixel accuracy of ``0.08`` px, ``k = 0.08 / (385 · 0.05) ≈ 0.0042 m⁻¹``:
   σ ≈ 4 mm at 1 m, 17 mm at 2 m, 37 mm at 3 m.
2. **Quantisation** to the depth unit (the D435's default: 1 mm).
3. **Invalid edge band**: pixels within ``edge_width`` of a jump larger than
   ``edge_jump`` between valid neighbours lose depth with probability
   ``edge_drop`` (stereo occlusion and mixed pixels at object outlines).
4. **Holes in strong light** (Fig. 6): where the colour image is bright (HSV
   value ``max(R, G, B) / 255 > bright_v``), blob-shaped patches — a smoothed
   Gaussian random field thresholded so that ``bright_hole_fraction`` of the
   pixels lie in a blob — lose depth. Holes fall only on bright pixels.
5. **Dropout**: a fraction ``dropout`` of all pixels lose depth at random.
6. Depths below ``min_depth`` (the camera's minimum range) are dropped.

Missing depth is ``0`` (RealSense convention, :class:`pomona.follow.rgbd.frame.RgbdFrame`);
pixels without depth on input stay without depth.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from pomona.config import ConfigModel
from pomona.errors import InputError

#: D435 stereo model: subpixel 0.08 px / (f 385 px · baseline 0.05 m), in m⁻¹ (Grunnet-Jepsen et al.).
D435_AXIAL_K = 0.08 / (385.0 * 0.05)


class DepthNoiseConfig(ConfigModel):
    """Errors added to rendered depth (see the module docstring for the model and its sources)."""

    enabled: bool = Field(True, description="False: depth is returned unchanged")
    axial_k: float = Field(D435_AXIAL_K, ge=0, description="σ(z) = k·z² (m⁻¹); D435: 0.08 / (385 · 0.05) ≈ 0.0042 "
                           "(Intel D400 depth RMS error = z² · subpixel / (f · baseline))")
    quantum: float = Field(0.001, ge=0, description="depth unit (m); D435 default 1 mm; 0: none")
    edge_jump: float = Field(0.3, gt=0, description="a depth step larger than this between neighbours is an edge (m)")
    edge_width: int = Field(1, ge=1, le=20, description="pixels on each side of an edge in the invalid band")
    edge_drop: float = Field(0.5, ge=0, le=1, description="probability that a band pixel loses its depth")
    bright_v: float = Field(0.85, ge=0, le=1, description="seed 001 Fig. 6: colour pixels brighter than this "
                            "(HSV value, 0–1) are in strong light")
    bright_hole_fraction: float = Field(0.3, ge=0, le=1, description="share of strong-light pixels that lose depth, "
                                        "in blobs")
    hole_blob_px: float = Field(6.0, gt=0, le=200, description="size of a hole blob: σ (px) of the smoothed field")
    dropout: float = Field(0.002, ge=0, le=1, description="share of all pixels that lose depth at random "
                           "(seed 001 Fig. 5)")
    min_depth: float = Field(0.0, ge=0, description="depths below this are dropped (m); a D435's minimum range is "
                             "~0.2–0.3 m depending on resolution; 0: none")


def _edge_band(depth: np.ndarray, jump: float, width: int) -> np.ndarray:
    """Pixels within ``width`` of a step larger than ``jump`` between two valid 4-neighbours."""
    from scipy.ndimage import binary_dilation

    valid = depth > 0
    band = np.zeros(depth.shape, bool)
    ex = (np.abs(np.diff(depth, axis=1)) > jump) & valid[:, 1:] & valid[:, :-1]
    band[:, 1:] |= ex
    band[:, :-1] |= ex
    ey = (np.abs(np.diff(depth, axis=0)) > jump) & valid[1:] & valid[:-1]
    band[1:] |= ey
    band[:-1] |= ey
    if width > 1:
        band = binary_dilation(band, iterations=width - 1)
    return band


def blob_mask(shape: tuple[int, int], fraction: float, scale_px: float, rng: np.random.Generator) -> np.ndarray:
    """A random mask of blob-shaped patches covering about ``fraction`` of an image of ``shape``.

    White noise on a grid ``scale_px / 2`` times coarser is smoothed by a Gaussian
    (σ = 2 cells), normalised to unit variance, bilinearly upsampled and
    thresholded at the standard normal quantile ``Φ⁻¹(1 − fraction)``.
    """
    from scipy.ndimage import gaussian_filter, zoom
    from scipy.special import ndtri

    h, w = shape
    if fraction <= 0:
        return np.zeros(shape, bool)
    if fraction >= 1:
        return np.ones(shape, bool)
    cell = max(1.0, scale_px / 2.0)
    lh, lw = max(2, int(np.ceil(h / cell)) + 1), max(2, int(np.ceil(w / cell)) + 1)
    field = gaussian_filter(rng.standard_normal((lh, lw)), sigma=scale_px / cell, mode="wrap")
    field /= field.std() or 1.0
    full = zoom(field, (h / lh, w / lw), order=1, grid_mode=True, mode="nearest")[:h, :w]
    return full > ndtri(1.0 - fraction)


def apply_depth_noise(depth: np.ndarray, rgb: np.ndarray | None, cfg: DepthNoiseConfig,
                      rng: np.random.Generator) -> np.ndarray:
    """Depth ``(H, W)`` float32 (m, 0 = none) with RealSense-like errors; ``rgb`` ``(H, W, 3)`` uint8 or None.

    Steps 1–6 of the module docstring (seed 001 §2.2.1, Fig. 5–6). The input is
    not modified; ``cfg.enabled`` False returns it unchanged. Without ``rgb`` there
    are no strong-light holes.
    """
    d = np.asarray(depth)
    if d.ndim != 2:
        raise InputError(f"depth must be (H, W), not {d.shape}")
    if rgb is not None:
        rgb = np.asarray(rgb)
        if rgb.shape != d.shape + (3,) or rgb.dtype != np.uint8:
            raise InputError(f"colour must be {d.shape + (3,)} uint8 aligned to the depth, not {rgb.shape} {rgb.dtype}")
    if not cfg.enabled:
        return depth
    valid = np.isfinite(d) & (d > 0)
    z = np.where(valid, d, 0.0).astype(np.float64)
    drop = ~valid
    if cfg.edge_drop > 0:  # on the clean image: outlines are where the scene has steps
        band = _edge_band(z, cfg.edge_jump, cfg.edge_width)
        drop |= band & (rng.random(d.shape) < cfg.edge_drop)
    if cfg.axial_k > 0:
        z = z + cfg.axial_k * z * z * rng.standard_normal(d.shape)
    if cfg.quantum > 0:
        z = np.round(z / cfg.quantum) * cfg.quantum
    if rgb is not None and cfg.bright_hole_fraction > 0:
        # HSV value = max(R, G, B); np.maximum twice is ~20× faster than rgb.max(axis=2) on uint8 images
        bright = np.maximum(np.maximum(rgb[..., 0], rgb[..., 1]), rgb[..., 2]) > cfg.bright_v * 255.0
        if bright.any():
            drop |= bright & blob_mask(d.shape, cfg.bright_hole_fraction, cfg.hole_blob_px, rng)
    if cfg.dropout > 0:
        drop |= rng.random(d.shape) < cfg.dropout
    drop |= z <= max(cfg.min_depth, 0.0)
    z[drop] = 0.0
    return z.astype(np.float32)
