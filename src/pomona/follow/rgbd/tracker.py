"""The single-object visual tracker: the worker's box in every colour frame (seed 001 §2.2.1).

Seed 001 tracks the worker with DiMP (its Table 1) using "the officially pre-trained
model weights", which this project cannot download. The default here is therefore a
classical OpenCV correlation-filter tracker, and OpenCV's ONNX trackers (ViT, NanoTrack,
DaSiamRPN) plug in with model files the user supplies:

=========  ==========================================  =============================
kind       OpenCV class                                score
=========  ==========================================  =============================
kcf        ``cv2.TrackerKCF`` (default)                appearance NCC (below)
csrt       ``cv2.TrackerCSRT``                         appearance NCC
mosse      ``cv2.legacy.TrackerMOSSE``                 appearance NCC
mil        ``cv2.TrackerMIL``                          appearance NCC
vit        ``cv2.TrackerVit`` (``vit_model``)          ``getTrackingScore()``
nano       ``cv2.TrackerNano`` (backbone, neck-head)   ``getTrackingScore()``
dasiamrpn  ``cv2.TrackerDaSiamRPN`` (three files)      ``getTrackingScore()``
=========  ==========================================  =============================

An update's cost grows with the *box* (the filters work on a window ~2.5× the box), not
the image. Measured per 640×480 update on a rendered worker walking from 2.6 m (305 px
tall) to 6 m (``benchmarks/bench_rgbd_tracker.py``, one thread, median): KCF 34 ms at
``scale`` 1.0 and 4.4 ms at 0.5 with the same IoU; CSRT 31 / 25 ms; MOSSE 2 ms at 1.0
(at 0.5 its peak-to-sidelobe test rejects every frame of the textureless simulated
walker: use 1.0); MIL 28 / 21 ms. Against the ~20 ms of the seed's whole per-frame
decision (§3.2.4, Table 6) the default is KCF at ``scale`` 0.5. KCF, MOSSE and MIL keep
the initial box size (the box's centre stays on the worker, but as they walk away the box
holds more background); CSRT adapts the size.

**Appearance score** (classical kinds, which only say found / not found): the
normalised cross-correlation (``cv2.matchTemplate`` ``TM_CCOEFF_NORMED``, i.e. the
Pearson correlation) between the grey initial box resized to ``score_patch`` pixels
(the template) and the grey current box resized the same way, taken at its best over
shifts of up to ``score_slack`` of the box size (the tracker's box wanders by a few
pixels, and a shift of a fine texture by two pixels decorrelates it), clipped to 0–1.
It is ~1 while the tracker sits on the initial appearance and falls towards 0 when the
box holds something else; it is relative to the *first* frame, so a worker turning
round lowers it too. Consumers compare it with ``min_score``
(:mod:`pomona.follow.rgbd.lock` does). It costs ~0.1 ms.

Images are RGB ``(H, W, 3)`` uint8 (converted to OpenCV's BGR inside); with ``scale``
below 1 the image is shrunk before tracking and the boxes scaled back. Returned boxes are
clipped to the image; a box that leaves it or collapses below ``min_box_px`` is ``None``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal, Protocol, runtime_checkable

import numpy as np
from pydantic import Field

from pomona.config import ConfigModel
from pomona.errors import ConfigError, InputError, ModelError
from pomona.follow.rgbd.box import Box

INSTALL_HINT = "install OpenCV for the RGB-D stack with: pip install 'pomona[rgbd]'"
CLASSICAL = ("kcf", "csrt", "mosse", "mil")
ONNX_FILES = {"vit": ("vit_model",), "nano": ("nano_backbone", "nano_neckhead"),
              "dasiamrpn": ("dasiamrpn_model", "dasiamrpn_kernel_cls1", "dasiamrpn_kernel_r1")}


def import_cv2():
    """OpenCV (contrib), imported on first use, or a ModelError with the install command when it is missing."""
    try:
        import cv2
    except ImportError as exc:  # pragma: no cover - the extra is installed in CI
        raise ModelError(f"the visual tracker and person detectors need OpenCV ({exc}); {INSTALL_HINT}") from None
    return cv2


class TrackerConfig(ConfigModel):
    """Which visual tracker follows the worker's box, and its model files (seed 001 §2.2.1)."""

    kind: Literal["kcf", "csrt", "mosse", "mil", "vit", "nano", "dasiamrpn"] = Field(
        "kcf", description="seed 001 uses DiMP (Table 1), whose weights cannot be fetched here; KCF at scale 0.5 "
        "measured 4.4 ms per 640×480 update (CSRT 25 ms, MIL 21 ms; KCF at scale 1.0: 34 ms) against the seed's ~20 ms per frame "
        "(§3.2.4); vit / nano / dasiamrpn run user-supplied ONNX models")
    scale: float = Field(0.5, gt=0.05, le=1.0, description="shrink the image by this factor before tracking "
                         "(0.5: a quarter of the pixels; KCF ~8× faster on a near worker, same IoU; MOSSE needs "
                         "1.0); boxes are scaled back to the full image")
    vit_model: Path | None = Field(None, description="kind vit: the ONNX model (OpenCV zoo object_tracking_vittrack)")
    nano_backbone: Path | None = Field(None, description="kind nano: NanoTrack backbone ONNX")
    nano_neckhead: Path | None = Field(None, description="kind nano: NanoTrack neck-head ONNX")
    dasiamrpn_model: Path | None = Field(None, description="kind dasiamrpn: dasiamrpn_model.onnx")
    dasiamrpn_kernel_cls1: Path | None = Field(None, description="kind dasiamrpn: dasiamrpn_kernel_cls1.onnx")
    dasiamrpn_kernel_r1: Path | None = Field(None, description="kind dasiamrpn: dasiamrpn_kernel_r1.onnx")
    min_score: float = Field(0.2, ge=0.0, le=1.0, description="below this score the target counts as lost "
                             "(applied by the lock); 0.2 is OpenCV's TrackerVit tracking_score_threshold")
    score_patch: tuple[Annotated[int, Field(ge=4)], Annotated[int, Field(ge=4)]] = Field(
        (32, 64), description="(width, height) px of the grey patches compared by the appearance score "
        "(a standing person's 1:2)")
    score_slack: float = Field(0.1, ge=0.0, le=0.5, description="the appearance score takes the best "
                               "match over shifts up to this fraction of the box's width and height")
    min_box_px: float = Field(4.0, gt=0, description="a box narrower or lower than this (px) has collapsed: lost")


@dataclass(frozen=True)
class TrackResult:
    """One update: the box (None: the tracker lost the target) and a score in 0–1 (1: sure)."""

    box: Box | None
    score: float


@runtime_checkable
class VisualTracker(Protocol):
    """A single-object tracker: initialised on a box, then asked for the box in each new frame."""

    def init(self, rgb: np.ndarray, box: Box) -> None:
        """Start tracking ``box`` in ``rgb`` (forgets any earlier target)."""

    def update(self, rgb: np.ndarray) -> TrackResult:
        """The target's box in the next frame."""

    def reset(self) -> None:
        """Forget the target (``update`` raises until the next ``init``)."""


def appearance_score(template: np.ndarray, patch: np.ndarray) -> float:
    """Best normalised cross-correlation of a grey ``template`` over a grey ``patch`` at least as large, in 0–1.

    ``max over shifts of Σ(a−ā)(b−b̄) / sqrt(Σ(a−ā)² Σ(b−b̄)²)`` (``cv2.matchTemplate``,
    ``TM_CCOEFF_NORMED``), clipped to 0–1; where either side is flat (no texture to
    compare, e.g. a uniform wall) the correlation is undefined and scores 0.
    """
    cv2 = import_cv2()
    a = np.asarray(template, np.float32)
    b = np.asarray(patch, np.float32)
    if a.ndim != 2 or b.ndim != 2 or b.shape[0] < a.shape[0] or b.shape[1] < a.shape[1]:
        raise InputError(f"appearance patch {np.shape(patch)} must be 2-D and hold the template {np.shape(template)}")
    if float(a.std()) < 1e-3:
        return 0.0
    th, tw = a.shape
    # variance of each window of the patch: flat windows make OpenCV's ratio meaningless
    integ = cv2.integral2(b)
    s, s2 = integ[0], integ[1]
    n = float(th * tw)

    def window_sum(t: np.ndarray) -> np.ndarray:  # sum over every template-sized window, from the integral image
        return t[th:, tw:] - t[:-th, tw:] - t[th:, :-tw] + t[:-th, :-tw]

    var = window_sum(s2) / n - (window_sum(s) / n) ** 2
    ncc = cv2.matchTemplate(b, a, cv2.TM_CCOEFF_NORMED)
    ncc = np.where(var > 1e-3, ncc, 0.0)
    return float(np.clip(np.nanmax(ncc), 0.0, 1.0))


def check_image(rgb: np.ndarray) -> np.ndarray:
    """``rgb`` as an ``(H, W, 3)`` uint8 array, or an InputError saying what it is instead."""
    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise InputError(f"colour image must be (H, W, 3) uint8, not {img.shape} {img.dtype}")
    return img


class OpenCVTracker:
    """A :class:`VisualTracker` over one of OpenCV's trackers (``cfg.kind``); see the module docstring."""

    def __init__(self, cfg: TrackerConfig | None = None) -> None:
        self.cfg = cfg or TrackerConfig()
        self._cv2 = import_cv2()
        self._files = self._model_files()
        self._impl = self._create() if self.cfg.kind not in CLASSICAL else None  # load ONNX models now
        self._shape: tuple[int, int] | None = None
        self._template: np.ndarray | None = None

    # ---- construction
    def _model_files(self) -> list[Path]:
        names = ONNX_FILES.get(self.cfg.kind, ())
        files = []
        for name in names:
            path = getattr(self.cfg, name)
            if path is None:
                raise ConfigError(f"tracker kind {self.cfg.kind} needs {name} (an ONNX model file)")
            path = Path(path)
            if not path.is_file():
                raise ModelError(f"{path}: tracker model file ({name}) not found")
            files.append(path)
        return files

    def _create(self):
        cv2, kind = self._cv2, self.cfg.kind
        if kind in CLASSICAL:
            return {"kcf": cv2.TrackerKCF_create, "csrt": cv2.TrackerCSRT_create,
                    "mosse": cv2.legacy.TrackerMOSSE_create, "mil": cv2.TrackerMIL_create}[kind]()
        files = [str(p) for p in self._files]
        try:
            if kind == "vit":
                p = cv2.TrackerVit_Params()
                p.net = files[0]
                return cv2.TrackerVit_create(p)
            if kind == "nano":
                p = cv2.TrackerNano_Params()
                p.backbone, p.neckhead = files
                return cv2.TrackerNano_create(p)
            p = cv2.TrackerDaSiamRPN_Params()
            p.model, p.kernel_cls1, p.kernel_r1 = files
            return cv2.TrackerDaSiamRPN_create(p)
        except cv2.error as exc:
            raise self._model_error(exc) from None

    def _model_error(self, exc: Exception) -> ModelError:
        """A ModelError naming the model file(s) OpenCV's message points at (all of them if it names none)."""
        files = [str(p) for p in self._files]
        named = [f for f in files if f in str(exc)] or files
        why = next((ln for ln in str(exc).splitlines() if "error:" in ln), str(exc)).strip()
        return ModelError(f"{', '.join(named)}: not a usable {self.cfg.kind} tracker model ({why})")

    def _call(self, method: str, *args):
        """Call the OpenCV tracker; with an ONNX model, OpenCV's errors (a model of the wrong shape) are ModelErrors."""
        try:
            return getattr(self._impl, method)(*args)
        except self._cv2.error as exc:
            if self.cfg.kind in CLASSICAL:
                raise
            raise self._model_error(exc) from None

    # ---- the protocol
    def init(self, rgb: np.ndarray, box: Box) -> None:
        """Start tracking ``box`` (full-image pixels) in ``rgb``; InputError if the box is outside the image."""
        img = check_image(rgb)
        h, w = img.shape[:2]
        clipped = box.clip(w, h)
        if clipped is None or min(clipped.w, clipped.h) < self.cfg.min_box_px:
            raise InputError(f"initial box {box.as_int()} is outside the {w}×{h} image")
        if self.cfg.kind in CLASSICAL:
            self._impl = self._create()  # a fresh filter: OpenCV's classical trackers are initialised once
        small = self._prepare(img)
        ok = self._call("init", small, self._scaled(clipped).as_int())
        if ok is False:  # the legacy API returns a bool
            raise InputError(f"the {self.cfg.kind} tracker could not start on box {clipped.as_int()}")
        self._shape = (h, w)
        self._template = self._patch(img, clipped)

    def update(self, rgb: np.ndarray) -> TrackResult:
        """The box in the next frame with its score; InputError before :meth:`init` or on a resized image."""
        if self._shape is None:
            raise InputError("tracker update before init: give it the target's box first")
        img = check_image(rgb)
        if img.shape[:2] != self._shape:
            raise InputError(f"image {img.shape[1]}×{img.shape[0]} differs from the initial "
                             f"{self._shape[1]}×{self._shape[0]}")
        ok, xywh = self._call("update", self._prepare(img))
        dnn_score = None if self.cfg.kind in CLASSICAL else float(np.clip(self._call("getTrackingScore"), 0.0, 1.0))
        if not ok:
            return TrackResult(None, dnn_score or 0.0)
        x, y, bw, bh = (float(v) for v in xywh)
        s = self.cfg.scale
        box = None
        if bw > 0 and bh > 0 and np.isfinite([x, y, bw, bh]).all():
            box = Box(x / s, y / s, bw / s, bh / s).clip(self._shape[1], self._shape[0])
        if box is None or min(box.w, box.h) < self.cfg.min_box_px:
            return TrackResult(None, 0.0)
        if dnn_score is not None:
            return TrackResult(box, dnn_score)
        return TrackResult(box, appearance_score(self._template, self._patch(img, box, self.cfg.score_slack)))

    def reset(self) -> None:
        """Forget the target; the next :meth:`update` raises until :meth:`init`."""
        self._shape = None
        self._template = None
        if self.cfg.kind in CLASSICAL:
            self._impl = None

    # ---- helpers
    def _prepare(self, img: np.ndarray) -> np.ndarray:
        """The image OpenCV sees: shrunk by ``scale`` (area averaging), in BGR order."""
        cv2, s = self._cv2, self.cfg.scale
        if s != 1.0:
            h, w = img.shape[:2]
            img = cv2.resize(img, (max(int(round(w * s)), 1), max(int(round(h * s)), 1)), interpolation=cv2.INTER_AREA)
        return cv2.cvtColor(img, cv2.COLOR_RGB2BGR)

    def _scaled(self, box: Box) -> Box:
        s = self.cfg.scale
        return Box(box.x * s, box.y * s, box.w * s, box.h * s)

    def _patch(self, img: np.ndarray, box: Box, slack: float = 0.0) -> np.ndarray:
        """The grey box, widened by ``slack`` × its size each side, resized so the box itself is ``score_patch``.

        Where the widened box leaves the image its edge pixels are repeated.
        """
        cv2 = self._cv2
        pw, ph = self.cfg.score_patch
        mx, my = int(round(slack * pw)), int(round(slack * ph))
        x0, x1 = int(round(box.x - mx * box.w / pw)), int(round(box.x + box.w + mx * box.w / pw))
        y0, y1 = int(round(box.y - my * box.h / ph)), int(round(box.y + box.h + my * box.h / ph))
        h, w = img.shape[:2]
        cx0, cx1, cy0, cy1 = max(x0, 0), min(max(x1, 1), w), max(y0, 0), min(max(y1, 1), h)
        grey = cv2.cvtColor(np.ascontiguousarray(img[cy0:cy1, cx0:cx1]), cv2.COLOR_RGB2GRAY)
        if (cx0, cx1, cy0, cy1) != (x0, x1, y0, y1):
            grey = cv2.copyMakeBorder(grey, cy0 - y0, y1 - cy1, cx0 - x0, x1 - cx1, cv2.BORDER_REPLICATE)
        return cv2.resize(grey, (pw + 2 * mx, ph + 2 * my), interpolation=cv2.INTER_AREA)


def make_tracker(cfg: TrackerConfig | None = None) -> VisualTracker:
    """The tracker ``cfg`` asks for (all kinds are OpenCV's: :class:`OpenCVTracker`)."""
    return OpenCVTracker(cfg)
