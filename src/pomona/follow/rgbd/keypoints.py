"""Is the whole person in the box? The keypoint check before appearance sampling (seed 001 §2.2.3, Figure 13).

Seed 001: "when the target reappears, complete human keypoints (head and feet) are
extracted using a human keypoint detection model. Appearance features are then
sampled from the DIMP bounding box region, ensuring that incomplete sampling does
not compromise matching accuracy." A :class:`KeypointCheck` answers
``check(rgb, depth, box) -> KeypointVerdict(ok, reason)``; a box that fails is not
embedded (neither learned nor matched).

:class:`DepthKeypointCheck` (default, no weights) uses the depth image: the box
must be clear of the image edges by ``edge_margin`` pixels (a person cut by the
frame has no head or no feet in it), and the top band (head) and the bottom band
(feet) of the box, each ``band_fraction`` of its height, must each have at least
``min_fraction`` of their pixels with valid depth within ``depth_tolerance`` of the
body's median depth (the box's central region). A worker whose legs hide behind a
fruit crate, or whose head is in the canopy, has depth much nearer (or none) in
that band and fails.

:class:`OnnxKeypointCheck` runs a user's keypoint network (e.g. a COCO-17 pose
model exported to ONNX: head = nose, eyes, ears 0–4; feet = ankles 15, 16) on the
crop. Its first output is either ``(1, K, 3)`` rows ``(x, y, confidence)`` or
heatmaps ``(1, K, h, w)`` whose peak is the confidence; the check passes when at
least one head and one foot keypoint reach ``min_confidence``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from pydantic import Field

from pomona.config import ConfigModel
from pomona.errors import InputError, ModelError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.embed import body_depth, crop_person
from pomona.follow.rgbd.onnxmodel import IMAGENET_MEAN, IMAGENET_STD, OnnxModel, check_normalisation, image_input

COCO_HEAD = (0, 1, 2, 3, 4)  # nose, left/right eye, left/right ear
COCO_FEET = (15, 16)  # left/right ankle


@dataclass(frozen=True)
class KeypointVerdict:
    """Whether the box holds a complete person (head and feet), and why not."""

    ok: bool
    reason: str


class KeypointCheck(Protocol):
    """Seed 001 §2.2.3: are the head and the feet of the person in ``box`` visible?"""

    def check(self, rgb: np.ndarray, depth: np.ndarray | None, box: Box) -> KeypointVerdict:
        """The verdict for one box of one frame."""


class DepthKeypointConfig(ConfigModel):
    """The depth-only head-and-feet check (ours: seed 001 uses a keypoint network)."""

    edge_margin: int = Field(4, ge=0, description="the box must be this far inside every image edge (px)")
    band_fraction: float = Field(0.1, gt=0, le=0.5, description="head band = top, feet band = bottom this fraction of the box height")
    depth_tolerance: float = Field(0.4, gt=0, description="a band pixel belongs to the body within this of its median depth (m)")
    min_fraction: float = Field(0.1, gt=0, le=1, description="each band needs at least this fraction of body pixels")
    centre_fraction: float = Field(0.4, gt=0, le=1, description="the central region (fraction of box width and height) whose median depth is the body's")


class DepthKeypointCheck:
    """Head and feet from depth: box clear of the image edges, body depth in its top and bottom bands."""

    def __init__(self, cfg: DepthKeypointConfig | None = None) -> None:
        self.cfg = cfg or DepthKeypointConfig()

    def band_fractions(self, depth_crop: np.ndarray, body: float) -> tuple[float, float]:
        """Fractions of the top (head) and bottom (feet) band pixels within ``depth_tolerance`` of ``body``."""
        h = depth_crop.shape[0]
        n = max(int(np.ceil(self.cfg.band_fraction * h)), 1)
        with np.errstate(invalid="ignore"):
            near = (depth_crop > 0) & (np.abs(depth_crop - body) <= self.cfg.depth_tolerance)
        return float(near[:n].mean()), float(near[h - n:].mean())

    def check(self, rgb: np.ndarray, depth: np.ndarray | None, box: Box) -> KeypointVerdict:
        """Seed 001 §2.2.3 without a network: see the module docstring."""
        if box is None:
            raise InputError("the keypoint check needs the person's box")
        box = box if isinstance(box, Box) else Box.from_xywh(box)
        _, dcrop = crop_person(rgb, depth, box)
        hgt, wid = np.asarray(rgb).shape[:2]
        m = self.cfg.edge_margin
        x, y, w, h = box.x, box.y, box.w, box.h
        for cut, side in ((x < m, "left"), (y < m, "top (head cut off?)"), (x + w > wid - m, "right"),
                          (y + h > hgt - m, "bottom (feet cut off?)")):
            if cut:
                return KeypointVerdict(False, f"box {box.as_int()} is within {m} px of the {side} image edge")
        if dcrop is None:
            return KeypointVerdict(False, "no depth image: head and feet cannot be checked")
        body = body_depth(dcrop, self.cfg.centre_fraction)
        if body is None:
            return KeypointVerdict(False, "no valid depth in the box's centre")
        head, feet = self.band_fractions(dcrop, body)
        need = self.cfg.min_fraction
        if head < need:
            return KeypointVerdict(False, f"head not visible: {head:.0%} of the top band at the body's depth "
                                          f"{body:.2f} m (need {need:.0%})")
        if feet < need:
            return KeypointVerdict(False, f"feet not visible: {feet:.0%} of the bottom band at the body's depth "
                                          f"{body:.2f} m (need {need:.0%})")
        return KeypointVerdict(True, f"head {head:.0%} and feet {feet:.0%} of their bands at {body:.2f} m")


def keypoint_confidences(output: np.ndarray) -> np.ndarray:
    """``(K,)`` confidences from a ``(1, K, 3)`` keypoint table or the peaks of ``(1, K, h, w)`` heatmaps."""
    out = np.asarray(output, np.float32)
    if out.ndim == 3 and out.shape[0] == 1 and out.shape[2] == 3:
        conf = out[0, :, 2]
    elif out.ndim == 4 and out.shape[0] == 1 and out.shape[2] * out.shape[3] > 0:
        conf = out[0].reshape(out.shape[1], -1).max(axis=1)
    else:
        raise ModelError(f"keypoint output of shape {list(out.shape)}: expected (1, K, 3) or heatmaps (1, K, h, w)")
    if not np.all(np.isfinite(conf)):
        raise ModelError("keypoint confidences are not finite")
    return conf


class OnnxKeypointCheck:
    """A user's keypoint network (ONNX) on the crop: at least one confident head and one confident foot keypoint."""

    def __init__(self, model_path: str | Path, input_size: tuple[int, int] = (192, 256),
                 mean: Sequence[float] = IMAGENET_MEAN, std: Sequence[float] = IMAGENET_STD,
                 head: Sequence[int] = COCO_HEAD, feet: Sequence[int] = COCO_FEET, min_confidence: float = 0.3,
                 input_name: str | None = None, layout: str = "nchw", threads: int = 1) -> None:
        self.input_size = (int(input_size[0]), int(input_size[1]))
        self.mean, self.std = check_normalisation(mean, std)
        self.head, self.feet = tuple(int(i) for i in head), tuple(int(i) for i in feet)
        if not self.head or not self.feet or min(self.head + self.feet) < 0:
            raise ModelError(f"head {self.head} and feet {self.feet} need at least one keypoint index each (≥ 0)")
        self.min_confidence = float(min_confidence)
        self.layout = layout
        self.model = OnnxModel(model_path, input_name=input_name, threads=threads)
        self.model.expect_image(layout, self.input_size)
        k = self.model.output_shape[1] if len(self.model.output_shape) in (3, 4) else None
        if k is not None and max(self.head + self.feet) >= k:
            raise ModelError(f"{self.model.path}: the model gives {k} keypoints; head {self.head} / feet {self.feet} "
                             "index beyond them")

    def confidences(self, rgb: np.ndarray, box: Box | None) -> np.ndarray:
        """``(K,)`` keypoint confidences for the crop."""
        crop, _ = crop_person(rgb, None, box)
        conf = keypoint_confidences(self.model.run(image_input(crop, self.input_size, self.mean, self.std,
                                                               self.layout))[0])
        if max(self.head + self.feet) >= conf.size:
            raise ModelError(f"{self.model.path}: the model gave {conf.size} keypoints; head {self.head} / feet "
                             f"{self.feet} index beyond them")
        return conf

    def check(self, rgb: np.ndarray, depth: np.ndarray | None, box: Box) -> KeypointVerdict:
        """Seed 001 §2.2.3: a head and a foot keypoint at least ``min_confidence`` (depth unused)."""
        conf = self.confidences(rgb, box)
        head, feet = float(conf[list(self.head)].max()), float(conf[list(self.feet)].max())
        t = self.min_confidence
        if head < t:
            return KeypointVerdict(False, f"no confident head keypoint (best {head:.2f} < {t:.2f})")
        if feet < t:
            return KeypointVerdict(False, f"no confident foot keypoint (best {feet:.2f} < {t:.2f})")
        return KeypointVerdict(True, f"head {head:.2f}, feet {feet:.2f} (≥ {t:.2f})")
