"""An image bounding box in pixels, the currency of the RGB-D stages (seed 001 §2.2.1).

``x, y`` is the top-left corner, ``w, h`` the size, in pixel units with pixel
centres at integer coordinates (OpenCV's convention): a box ``(0, 0, 640, 480)``
covers a whole 640×480 image. Trackers, detectors, the depth stage and ReID all
pass :class:`Box` values; OpenCV's integer ``(x, y, w, h)`` tuples convert with
:meth:`Box.from_xywh` and :meth:`Box.as_int`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.errors import InputError


@dataclass(frozen=True)
class Box:
    """An axis-aligned box: top-left ``(x, y)``, width ``w`` and height ``h`` (pixels)."""

    x: float
    y: float
    w: float
    h: float

    def __post_init__(self) -> None:
        vals = (self.x, self.y, self.w, self.h)
        if not all(np.isfinite(v) for v in vals):
            raise InputError(f"box {vals} is not finite")
        if self.w <= 0 or self.h <= 0:
            raise InputError(f"box {vals} has no area (width and height must be > 0)")

    @classmethod
    def from_xywh(cls, xywh) -> Box:
        """From any ``(x, y, w, h)`` sequence (OpenCV's tracker output)."""
        x, y, w, h = (float(v) for v in xywh)
        return cls(x, y, w, h)

    @classmethod
    def from_corners(cls, x0: float, y0: float, x1: float, y1: float) -> Box:
        """From the corners ``(x0, y0)`` (top left) and ``(x1, y1)`` (bottom right, exclusive)."""
        return cls(float(x0), float(y0), float(x1 - x0), float(y1 - y0))

    @property
    def centre(self) -> tuple[float, float]:
        """The box centre ``(u, v)`` in pixels (seed 001: the ellipse's centre)."""
        return self.x + self.w / 2.0, self.y + self.h / 2.0

    @property
    def area(self) -> float:
        """``w × h`` (pixels²)."""
        return self.w * self.h

    def as_int(self) -> tuple[int, int, int, int]:
        """Rounded ``(x, y, w, h)`` for OpenCV."""
        return int(round(self.x)), int(round(self.y)), max(int(round(self.w)), 1), max(int(round(self.h)), 1)

    def clip(self, width: int, height: int) -> Box | None:
        """The part of the box inside a ``width × height`` image (None: none of it is)."""
        x0, y0 = max(self.x, 0.0), max(self.y, 0.0)
        x1, y1 = min(self.x + self.w, float(width)), min(self.y + self.h, float(height))
        if x1 - x0 < 1.0 or y1 - y0 < 1.0:
            return None
        return Box.from_corners(x0, y0, x1, y1)

    def iou(self, other: Box) -> float:
        """Intersection over union with ``other`` (0–1)."""
        ix = max(0.0, min(self.x + self.w, other.x + other.w) - max(self.x, other.x))
        iy = max(0.0, min(self.y + self.h, other.y + other.h) - max(self.y, other.y))
        inter = ix * iy
        return inter / (self.area + other.area - inter)
