"""Person detectors for initialising the tracker and re-acquiring the worker (seed 001 §2.2.1, §2.2.3).

Seed 001 annotates the first frame by hand and, after a loss, waits for the worker to
reappear (§3.2.4, Figure 20); something must propose the boxes ReID then checks. Two
classical detectors, no weights to download:

* :class:`HogPeopleDetector` — Dalal–Triggs HOG + linear SVM (OpenCV's default people
  detector, a 64×128 window trained on INRIA persons), run on the image shrunk by
  ``scale`` (0.5: 640×480 → 320×240, ~4× faster), boxes scaled back, overlapping
  windows merged by non-maximum suppression. The window finds people whose box is at
  least ~96 px high in the shrunk image (0.5: ~190 px at full size, a 1.75 m worker up
  to ~4 m away with a 58° vertical field of view).
* :class:`DepthPeopleDetector` — from the aligned depth alone, for when appearance
  fails (simulated people, dusk): pixels above the ground and below ``max_height`` are
  put in 3D, binned into a plan-view grid (x right, forward) of ``cell`` metres, the
  occupied cells labelled into connected blobs (``scipy.ndimage.label``, 8-connected;
  the image-space pieces of one person — head, arms, legs — share a footprint), and a
  blob counts as a person when it is 1.3–2.1 m tall, 0.25–1.0 m wide (both measured from
  its pixel rows and columns at its median depth, robust to scattered noisy points),
  reaches down to the ground and leaves gaps in its box (a solid crate stack fills it).
  Assumes a level ground plane ``camera_height`` below the camera, which may be pitched
  (``camera_pitch_deg``, REP 103: positive looks down) but not rolled. ~2 ms at 640×480.

Both implement :class:`PersonDetector`: ``detect(rgb, depth=None) -> list[PersonBox]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from pydantic import Field

from pomona.config import ConfigModel
from pomona.errors import InputError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.tracker import check_image, import_cv2


@dataclass(frozen=True)
class PersonBox:
    """One detected person: the box in full-image pixels and a score in 0–1 (per detector, see its docs)."""

    box: Box
    score: float


@runtime_checkable
class PersonDetector(Protocol):
    """Finds people in a colour image and/or the depth image aligned to it."""

    def detect(self, rgb: np.ndarray | None, depth: np.ndarray | None = None) -> list[PersonBox]:
        """The people in the frame, best first."""


class HogConfig(ConfigModel):
    """HOG people detector settings (Dalal & Triggs 2005; OpenCV's default people SVM)."""

    scale: float = Field(0.5, gt=0.05, le=2.0, description="detect on the image resized by this factor: "
                         "0.5 turns 640×480 into 320×240 (19 ms against 101 ms at full size, one thread) "
                         "but misses people below ~190 px tall (beyond ~4 m)")
    hit_threshold: float = Field(0.0, description="minimum SVM margin of a window (OpenCV's hitThreshold)")
    win_stride: int = Field(8, ge=8, multiple_of=8, description="window step (px, a multiple of the 8 px cell)")
    pyramid_scale: float = Field(1.05, gt=1.0, le=2.0, description="ratio between pyramid levels")
    nms_iou: float = Field(0.3, gt=0.0, le=1.0, description="windows overlapping a better one by more IoU are dropped")
    box_in_window: tuple[float, float, float, float] = Field(
        (0.27, 0.12, 0.46, 0.76), description="the person inside a detection window, as fractions (x, y, w, h) "
        "of the window: the 64×128 window has a margin round the body (fitted to simulated walkers' true "
        "extent; OpenCV's peopledetect sample uses (0.1, 0.07, 0.8, 0.8); (0, 0, 1, 1) keeps the window)")


class DepthDetectorConfig(ConfigModel):
    """Depth-only people detector settings (plan-view blobs, see the module docstring)."""

    camera_height: float = Field(1.0, gt=0.0, description="camera optical centre above the ground (m); "
                                 "seed 001 gives none, 1.0 m is the simulated mount")
    camera_pitch_deg: float = Field(0.0, ge=-60.0, le=60.0, description="camera pitched down by this (deg; "
                                    "REP 103 pitch of the mount)")
    step: int = Field(2, ge=1, le=8, description="use every step-th pixel in each direction (2: a quarter)")
    max_range: float = Field(8.0, gt=0.0, description="ignore depth beyond this (m); seed 001 follows at ≤ 6 m")
    ground_tol: float = Field(0.1, ge=0.0, description="points lower than this above the ground are ground (m)")
    max_height: float = Field(2.3, gt=0.0, description="points higher than this are not a person (m)")
    cell: float = Field(0.1, gt=0.0, description="plan-view grid cell (m)")
    min_height: float = Field(1.3, gt=0.0, description="shortest person (m, top above the ground); 1.3 rather "
                              "than 1.2 rejects a 1.24 m crate stack (the simulated fruit_crate)")
    max_person_height: float = Field(2.1, gt=0.0, description="tallest person (m)")
    min_width: float = Field(0.25, gt=0.0, description="narrowest person (m, left–right extent)")
    max_width: float = Field(1.0, gt=0.0, description="widest person (m)")
    max_bottom: float = Field(0.35, ge=0.0, description="a person's lowest point is at most this high (m): "
                              "feet on the ground (or cut by the image's lower edge)")
    max_fill: float = Field(0.85, gt=0.0, le=1.0, description="a person fills at most this share of its box "
                            "(arms and legs leave gaps; a crate stack or a wall fills it)")
    min_pixels: int = Field(40, ge=1, description="fewest (subsampled) pixels in a person blob")


class DetectorConfig(ConfigModel):
    """Which person detector proposes boxes, and its settings."""

    kind: Literal["hog", "depth"] = Field("hog", description="hog: appearance; depth: depth image only")
    hog: HogConfig = Field(default_factory=HogConfig)
    depth: DepthDetectorConfig = Field(default_factory=DepthDetectorConfig)


def nms(boxes: np.ndarray, scores: np.ndarray, iou: float) -> np.ndarray:
    """Indices of the boxes ``(N, 4)`` ``x, y, w, h`` kept by greedy non-maximum suppression, best first.

    A box is dropped when its IoU with a better kept box exceeds ``iou`` (as ``cv2.dnn.NMSBoxes``);
    each round is one vectorised comparison against all remaining boxes.
    """
    b = np.asarray(boxes, float).reshape(-1, 4)
    order = np.argsort(-np.asarray(scores, float), kind="stable")
    x0, y0, x1, y1 = b[:, 0], b[:, 1], b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]
    area = b[:, 2] * b[:, 3]
    keep = []
    while order.size:
        i, rest = order[0], order[1:]
        keep.append(i)
        iw = np.clip(np.minimum(x1[i], x1[rest]) - np.maximum(x0[i], x0[rest]), 0, None)
        ih = np.clip(np.minimum(y1[i], y1[rest]) - np.maximum(y0[i], y0[rest]), 0, None)
        inter = iw * ih
        order = rest[inter / (area[i] + area[rest] - inter) <= iou]
    return np.asarray(keep, dtype=int)


class HogPeopleDetector:
    """HOG + linear SVM people detector (module docstring); score = logistic of the SVM margin (0.5 at the boundary)."""

    def __init__(self, cfg: HogConfig | None = None) -> None:
        self.cfg = cfg or HogConfig()
        cv2 = self._cv2 = import_cv2()
        self._hog = cv2.HOGDescriptor()
        self._hog.setSVMDetector(cv2.HOGDescriptor_getDefaultPeopleDetector())

    def detect(self, rgb: np.ndarray | None, depth: np.ndarray | None = None) -> list[PersonBox]:
        """People in ``rgb`` (``(H, W, 3)`` uint8; ``depth`` is not used), best first."""
        if rgb is None:
            raise InputError("the HOG people detector needs the colour image")
        img = check_image(rgb)
        cv2, c = self._cv2, self.cfg
        h, w = img.shape[:2]
        small = img
        if c.scale != 1.0:
            size = (max(int(round(w * c.scale)), 1), max(int(round(h * c.scale)), 1))
            small = cv2.resize(img, size, interpolation=cv2.INTER_AREA if c.scale < 1 else cv2.INTER_LINEAR)
        if small.shape[0] < 128 or small.shape[1] < 64:
            return []  # smaller than one detection window
        rects, weights = self._hog.detectMultiScale(
            cv2.cvtColor(small, cv2.COLOR_RGB2BGR), hitThreshold=c.hit_threshold, winStride=(c.win_stride,) * 2,
            padding=(8, 8), scale=c.pyramid_scale, groupThreshold=0)  # raw windows: our NMS merges them
        if len(rects) == 0:
            return []
        rects = np.asarray(rects, float).reshape(-1, 4) / c.scale
        margins = np.asarray(weights, float).ravel()
        keep = nms(rects, margins, c.nms_iou)
        out = []
        for r, m in zip(rects[keep], margins[keep]):
            x, y, bw, bh = r
            fx0, fy0, fw, fh = c.box_in_window
            box = Box(x + fx0 * bw, y + fy0 * bh, fw * bw, fh * bh).clip(w, h)
            if box is not None:
                out.append(PersonBox(box, float(1.0 / (1.0 + np.exp(-m)))))
        return out


class DepthPeopleDetector:
    """People from the aligned depth image alone (module docstring), for a pinhole camera ``fx, fy, cx, cy``.

    Score: how typical the blob's size is, ``tri(height; min_height, 1.75, max_person_height) ×
    tri(width; min_width, 0.5, max_width)`` with ``tri`` a triangle rising from the lower bound to 1
    at the middle value and back to 0 at the upper bound, floored at 0.1.
    """

    def __init__(self, cfg: DepthDetectorConfig | None, fx: float, fy: float, cx: float, cy: float) -> None:
        self.cfg = cfg or DepthDetectorConfig()
        vals = np.array([fx, fy, cx, cy], float)
        if not np.isfinite(vals).all() or fx <= 0 or fy <= 0:
            raise InputError(f"intrinsics fx={fx}, fy={fy}, cx={cx}, cy={cy} must be finite with fx, fy > 0")
        self.fx, self.fy, self.cx, self.cy = (float(v) for v in vals)

    def detect(self, rgb: np.ndarray | None, depth: np.ndarray | None = None) -> list[PersonBox]:
        """People in ``depth`` (``(H, W)`` metres, 0 = none; ``rgb`` is not used), best first."""
        from scipy import ndimage

        if depth is None:
            raise InputError("the depth people detector needs the depth image aligned to colour")
        d = np.asarray(depth)
        if d.ndim != 2 or not np.issubdtype(d.dtype, np.number):
            raise InputError(f"depth must be an (H, W) array of metres, not {d.shape} {d.dtype}")
        c, s = self.cfg, self.cfg.step
        z = d[::s, ::s].astype(np.float64)
        z[~np.isfinite(z)] = 0.0
        rows, cols = z.shape
        v = (np.arange(rows, dtype=float) * s)[:, None]
        u = (np.arange(cols, dtype=float) * s)[None, :]
        x = (u - self.cx) / self.fx * z  # optical x (right)
        y = (v - self.cy) / self.fy * z  # optical y (down)
        cp, sp = np.cos(np.radians(c.camera_pitch_deg)), np.sin(np.radians(c.camera_pitch_deg))
        height = c.camera_height - (y * cp + z * sp)  # above a level ground, camera pitched down by the pitch
        fwd = z * cp - y * sp
        keep = (z > 0) & (z <= c.max_range) & (height > c.ground_tol) & (height <= c.max_height)
        if not keep.any():
            return []
        # plan-view occupancy grid, labelled into blobs; every kept pixel takes its cell's blob
        gx = np.floor(x[keep] / c.cell).astype(np.int64)
        gz = np.floor(fwd[keep] / c.cell).astype(np.int64)
        gx -= gx.min()
        gz -= gz.min()
        grid = np.zeros((int(gz.max()) + 1, int(gx.max()) + 1), dtype=bool)
        grid[gz, gx] = True
        blobs, n = ndimage.label(grid, structure=np.ones((3, 3), bool))
        lab = blobs[gz, gx]  # 1..n per kept pixel; every blob has pixels
        rr, cc = np.nonzero(keep)
        zk = z[keep]
        order = np.lexsort((zk, lab))  # by blob, then by depth within a blob
        starts = np.searchsorted(lab[order], np.arange(1, n + 1))
        count = np.diff(np.append(starts, lab.size))
        zmed = zk[order][starts + (count - 1) // 2]  # each blob's (lower) median depth

        def reduce(fn, values):  # per-blob min/max over the kept pixels, one pass after the sort
            return fn.reduceat(values[order], starts)

        r0, r1 = reduce(np.minimum, rr), reduce(np.maximum, rr) + 1
        c0, c1 = reduce(np.minimum, cc), reduce(np.maximum, cc) + 1
        # extents from the blob's pixel rows and columns at its median depth (robust to depth noise,
        # which scatters single points): top and bottom rows as heights, columns as a width
        def height_at(row):
            return c.camera_height - (((row * s) - self.cy) / self.fy * zmed * cp + zmed * sp)

        top, bottom = height_at(r0), height_at(r1 - 1)
        width = (c1 - c0) * s * zmed / self.fx
        ok = ((count >= c.min_pixels) & (top >= c.min_height) & (top <= c.max_person_height)
              & (width >= c.min_width) & (width <= c.max_width) & (bottom <= c.max_bottom)
              & (count <= c.max_fill * (r1 - r0) * (c1 - c0)))  # a solid block (crate, wall) fills its box
        out = []
        h_img, w_img = d.shape
        for k in np.flatnonzero(ok):
            drop = max(bottom[k], 0.0) * self.fy / zmed[k]  # extend the box down to the ground under the blob
            box = Box.from_corners(c0[k] * s, r0[k] * s, c1[k] * s, r1[k] * s + drop).clip(w_img, h_img)
            if box is not None:
                score = max(_tri(top[k], c.min_height, 1.75, c.max_person_height)
                            * _tri(width[k], c.min_width, 0.5, c.max_width), 0.1)
                out.append(PersonBox(box, float(score)))
        return sorted(out, key=lambda p: -p.score)


def _tri(value: float, lo: float, mid: float, hi: float) -> float:
    """Triangle membership: 0 at ``lo`` and ``hi``, 1 at ``mid``."""
    if value <= mid:
        return float(np.clip((value - lo) / max(mid - lo, 1e-9), 0.0, 1.0))
    return float(np.clip((hi - value) / max(hi - mid, 1e-9), 0.0, 1.0))


def make_detector(cfg: DetectorConfig | None = None, *, fx: float | None = None, fy: float | None = None,
                  cx: float | None = None, cy: float | None = None) -> PersonDetector:
    """The detector ``cfg.kind`` names; the depth detector needs the intrinsics."""
    cfg = cfg or DetectorConfig()
    if cfg.kind == "hog":
        return HogPeopleDetector(cfg.hog)
    if None in (fx, fy, cx, cy):
        raise InputError("the depth people detector needs the camera intrinsics fx, fy, cx, cy")
    return DepthPeopleDetector(cfg.depth, fx, fy, cx, cy)
