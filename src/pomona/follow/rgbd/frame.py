"""One RGB-D frame: a colour image and the depth image aligned to it (seed 001 §2.2.1).

Depth is metric (m) along the optical axis, ``0`` where the camera has no depth
(RealSense convention; NaN and inf are masked to 0 on construction). The RealSense
SDK aligns depth to colour; a simulated camera renders both from one viewpoint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.errors import InputError


@dataclass(frozen=True)
class RgbdFrame:
    """``rgb`` ``(H, W, 3)`` uint8 and ``depth`` ``(H, W)`` float32 metres (0 = none), stamped in ns."""

    stamp_ns: int
    rgb: np.ndarray
    depth: np.ndarray

    def __post_init__(self) -> None:
        rgb, depth = np.asarray(self.rgb), np.asarray(self.depth)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise InputError(f"colour image must be (H, W, 3) uint8, not {rgb.shape} {rgb.dtype}")
        if depth.shape != rgb.shape[:2]:
            raise InputError(f"depth {depth.shape} is not aligned to colour {rgb.shape[:2]} "
                             "(align depth to colour first, e.g. rs.align in the RealSense SDK)")
        d = depth.astype(np.float32, copy=True)
        d[~np.isfinite(d) | (d < 0)] = 0.0
        object.__setattr__(self, "rgb", rgb)
        object.__setattr__(self, "depth", d)
        object.__setattr__(self, "stamp_ns", int(self.stamp_ns))

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``."""
        return self.rgb.shape[:2]

    @property
    def valid_depth_fraction(self) -> float:
        """Share of pixels with depth (0: an all-zero depth frame, e.g. a blinded sensor)."""
        return float(np.count_nonzero(self.depth > 0)) / float(self.depth.size)
