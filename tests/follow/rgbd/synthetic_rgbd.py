"""A tiny vectorised RGB-D renderer for the lock / follower tests: box-shaped people on a ground plane.

The camera is the follow-rgbd scenario's: a 640×480 RealSense-like pinhole (f = 615 px) mounted at
(0.6, 0, 1.0) m in ``base_link``, pitched 3° down (:data:`CAMERA`). The world is ``base_link`` (the robot
stands still at the origin; tests that move it transform the scene themselves). Every object is an
axis-aligned box (:class:`Solid`) with a flat colour; a person (:func:`person`) is three of them — trousers
0–0.85 m, shirt 0.85–1.5 m, a narrower head up to ``height`` — centred on their feet ``(x, y)``. The ground
z = 0 is grey-brown out to ``ground_range``; above the horizon there is sky without depth (0).

Rendering is ray casting: every pixel's ray ``t · ray + c`` (``ray`` from :meth:`CameraModel.rays_base`,
scaled to unit optical depth, so the ray parameter *is* the depth along the optical axis) is intersected
with the ground analytically and with each box by the slab method, only over the box's projected
bounding rectangle — a frame with two people costs ≈ 5 ms at 640×480. :func:`render` also returns a
label image (−1 sky, 0 ground, else the solid's label), from which :func:`true_box` gives a person's exact
silhouette box.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.camera import CameraModel, CameraModelConfig
from pomona.follow.rgbd.frame import RgbdFrame

CAMERA = CameraModel(CameraModelConfig(name="synthetic", xyz=(0.6, 0.0, 1.0), rpy_deg=(0.0, 3.0, 0.0)))
RED, DENIM, WHITE, KHAKI, SKIN = (180, 33, 30), (30, 38, 64), (219, 219, 214), (148, 133, 97), (205, 160, 130)
BLUE, GREEN, YELLOW, GREY = (30, 60, 200), (40, 150, 50), (220, 200, 30), (120, 120, 120)
GROUND, SKY = (105, 95, 80), (170, 200, 235)
LEG_TOP, SHIRT_TOP = 0.85, 1.5  # m above the ground


@dataclass(frozen=True)
class Solid:
    """An axis-aligned box ``lo``–``hi`` (base_link, m) of one flat ``colour`` (RGB) and a ``label`` (≥ 1)."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    colour: tuple[int, int, int]
    label: int


def person(x: float, y: float, label: int = 1, shirt=RED, trousers=DENIM, height: float = 1.75,
           width: float = 0.5, thickness: float = 0.3) -> list[Solid]:
    """A box person standing at ``(x, y)`` (the centre of their footprint): trousers, shirt and head solids.

    Their front face (towards the robot) is at ``x − thickness / 2``.
    """
    hx, hy = thickness / 2, width / 2
    return [Solid((x - hx, y - hy, 0.0), (x + hx, y + hy, LEG_TOP), tuple(trousers), label),
            Solid((x - hx, y - hy, LEG_TOP), (x + hx, y + hy, SHIRT_TOP), tuple(shirt), label),
            Solid((x - 0.1, y - 0.1, SHIRT_TOP), (x + 0.1, y + 0.1, height), SKIN, label)]


def wall(x: float, y0: float, y1: float, height: float = 2.0, label: int = 90, colour=GREY,
         thickness: float = 0.1) -> list[Solid]:
    """A wall (or a crate, a board) whose near face is at ``x``, spanning ``y0``–``y1``, from the ground up."""
    return [Solid((x, min(y0, y1), 0.0), (x + thickness, max(y0, y1), height), tuple(colour), label)]


@lru_cache(maxsize=4)
def _background(camera: CameraModel, ground_range: float):
    """Per-camera constants: the inverse ray components (3 × (H, W)), and the ground's depth (inf above the
    horizon or beyond ``ground_range``), labels and colours."""
    rays = camera.rays_base()
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(rays[..., 2] < -1e-9, -camera.t[2] / rays[..., 2], np.inf)
        inv = tuple(1.0 / np.where(np.abs(rays[..., k]) < 1e-12, 1e-12, rays[..., k]) for k in range(3))
    t = np.where(t * np.linalg.norm(rays[..., :2], axis=-1) <= ground_range, t, np.inf)
    labels = np.where(np.isfinite(t), 0, -1).astype(np.int32)
    rgb = np.where((labels == 0)[..., None], np.array(GROUND, np.uint8), np.array(SKY, np.uint8)).astype(np.uint8)
    for a in (t, labels, rgb, *inv):
        a.setflags(write=False)
    return inv, t, labels, rgb


def _pixel_rect(camera: CameraModel, s: Solid) -> tuple[int, int, int, int] | None:
    """Rows ``r0:r1`` and columns ``c0:c1`` the solid can cover (None: not in view)."""
    lo, hi = np.asarray(s.lo, float), np.asarray(s.hi, float)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    uv, z = camera.base_to_pixel(corners)
    h, w = camera.height, camera.width
    if np.any(z <= 1e-6):  # a corner behind the camera: test the whole image
        return 0, h, 0, w
    c0, c1 = int(np.floor(uv[:, 0].min())) - 1, int(np.ceil(uv[:, 0].max())) + 2
    r0, r1 = int(np.floor(uv[:, 1].min())) - 1, int(np.ceil(uv[:, 1].max())) + 2
    c0, c1, r0, r1 = max(c0, 0), min(c1, w), max(r0, 0), min(r1, h)
    if c1 <= c0 or r1 <= r0:
        return None
    return r0, r1, c0, c1


def render(solids: list[Solid], camera: CameraModel = CAMERA, ground_range: float = 30.0, max_depth: float = 10.0
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(rgb (H, W, 3) uint8, depth (H, W) float32 m with 0 = none, labels (H, W) int)`` of the scene.

    Depth beyond ``max_depth`` is 0 (no return), as a RealSense reports.
    """
    inv, t_ground, labels0, rgb0 = _background(camera, float(ground_range))
    best, labels, rgb = t_ground.copy(), labels0.copy(), rgb0.copy()
    c = camera.t
    for s in solids:
        rect = _pixel_rect(camera, s)
        if rect is None:
            continue
        r0, r1, c0, c1 = rect
        tmin = tmax = None
        for k in range(3):  # slab method, axis by axis
            iv = inv[k][r0:r1, c0:c1]
            a, b = (s.lo[k] - c[k]) * iv, (s.hi[k] - c[k]) * iv
            lo_k, hi_k = np.minimum(a, b), np.maximum(a, b)
            tmin = lo_k if tmin is None else np.maximum(tmin, lo_k)
            tmax = hi_k if tmax is None else np.minimum(tmax, hi_k)
        sub = best[r0:r1, c0:c1]
        hit = (tmax >= tmin) & (tmin > 0) & (tmin < sub)
        sub[hit] = tmin[hit]
        labels[r0:r1, c0:c1][hit] = s.label
        rgb[r0:r1, c0:c1][hit] = s.colour
    depth = np.where(best <= max_depth, best, 0.0).astype(np.float32)
    return rgb, depth, labels


def frame(solids: list[Solid], stamp_ns: int = 0, camera: CameraModel = CAMERA, **kw) -> tuple[RgbdFrame, np.ndarray]:
    """An :class:`RgbdFrame` of the scene and its label image."""
    rgb, depth, labels = render(solids, camera, **kw)
    return RgbdFrame(int(stamp_ns), rgb, depth), labels


def true_box(labels: np.ndarray, label: int) -> Box | None:
    """The bounding box of the pixels of ``label`` (None: not visible), in :class:`Box`'s convention."""
    rows, cols = np.flatnonzero((labels == label).any(axis=1)), np.flatnonzero((labels == label).any(axis=0))
    if rows.size == 0:
        return None
    return Box.from_corners(cols[0], rows[0], cols[-1] + 1, rows[-1] + 1)


def front_point(camera: CameraModel, box: Box, x_front: float) -> np.ndarray:
    """Where the ray through ``box``'s centre pixel meets the vertical plane ``x = x_front`` (base_link)."""
    ray = camera.pixel_to_base(np.array(box.centre), 1.0)[0] - camera.t
    return camera.t + (x_front - camera.t[0]) / ray[0] * ray


def grow(box: Box, left: float, top: float, right: float, bottom: float) -> Box:
    """``box`` with its edges moved outwards by the given pixels (negative: inwards)."""
    return Box.from_corners(box.x - left, box.y - top, box.x + box.w + right, box.y + box.h + bottom)


# ---------------------------------------------------------------- fake parts for the lock and follower tests

class ScriptedTracker:
    """A visual tracker whose answer the test sets: ``box`` / ``score`` (``init`` puts ``box`` on its box)."""

    def __init__(self) -> None:
        self.box: Box | None = None
        self.score = 1.0
        self.inits: list[Box] = []
        self.resets = 0

    def init(self, rgb, box: Box) -> None:
        """Start on ``box`` (recorded)."""
        self.box, self.score = box, 1.0
        self.inits.append(box)

    def update(self, rgb):
        """The scripted box and score."""
        from pomona.follow.rgbd.tracker import TrackResult

        return TrackResult(self.box, self.score)

    def reset(self) -> None:
        """Counted."""
        self.resets += 1


class FakeDetector:
    """A person detector returning the boxes the test sets."""

    def __init__(self, boxes=()) -> None:
        self.boxes = list(boxes)

    def detect(self, rgb, depth=None):
        """``[PersonBox(box, 0.9)]`` for each set box."""
        from pomona.follow.rgbd.detector import PersonBox

        return [PersonBox(b, 0.9) for b in self.boxes]


class FakeEmbedder:
    """A constant unit embedding (the appearance is the fake verifier's business)."""

    dim = 4

    def embed(self, rgb, depth, box) -> np.ndarray:
        """``[1, 0, 0, 0]``."""
        return np.array([1.0, 0.0, 0.0, 0.0], np.float32)

    def describe(self) -> dict:
        """Name only."""
        return {"name": "fake"}


class FakeKeypoints:
    """A keypoint check that passes (or fails) every box."""

    def __init__(self, ok: bool = True) -> None:
        self.ok = ok

    def check(self, rgb, depth, box):
        """The set verdict."""
        from pomona.follow.rgbd.keypoints import KeypointVerdict

        return KeypointVerdict(self.ok, "fake")


class FakeVerifier:
    """A verifier whose readiness and verdict the test sets (``accept``: a bool or a callable of the call count);
    it records what it learned and was asked."""

    def __init__(self, ready: bool = True, accept=True) -> None:
        self.is_ready, self.accept = ready, accept
        self.learned: list[np.ndarray] = []
        self.calls: list[tuple[int, float]] = []  # (number of samples, factor)
        self.resets = 0

    def learn(self, signature) -> None:
        """Recorded."""
        self.learned.append(np.asarray(signature))

    def ready(self) -> bool:
        """As set."""
        return self.is_ready

    def verify(self, signatures, factor: float = 1.0):
        """As set; distance 0.05 when accepted, 0.5 when not."""
        from pomona.follow.verify import Verdict

        self.calls.append((len(signatures), float(factor)))
        ok = self.accept(len(self.calls)) if callable(self.accept) else bool(self.accept)
        return Verdict(ok, 0.05 if ok else 0.5)

    def reset(self) -> None:
        """Counted (a new target)."""
        self.resets += 1
