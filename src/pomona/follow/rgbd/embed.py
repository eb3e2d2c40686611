"""Appearance embeddings of a person in a box: the ReID feature of seed 001 §2.2.3.

Seed 001 encodes each worker image with a modified HOReID network (EfficientNet-B4
backbone) and compares features by cosine similarity. An :class:`Embedder` maps
``(rgb, depth, box)`` to an L2-normalised float32 vector, so the cosine similarity
of two embeddings is their dot product; ``describe()`` names the embedder and its
parameters, and a gallery refuses embeddings from an embedder that differs.

:class:`HueSatEmbedder` (the default; no weights) is a colour descriptor of the
clothes, in the spirit of the stripe histograms that preceded deep ReID:

1. crop the box (clipped to the image); a crop larger than ``max_pixels`` is
   area-averaged down first (colour statistics need no more; it also averages
   sensor noise out of dark pixels, and the cost no longer grows as the worker
   comes closer);
2. keep the person: pixels whose depth is valid and within ``depth_band`` of the
   median depth of the box's central region (the torso; background trees, posts and
   ground at another depth drop out). Without depth (None, or no valid depth in the
   centre, or a mask that keeps less than ``min_mask_fraction``) keep the central
   ``fallback_width`` of the box's width instead;
3. split the box into ``stripes`` horizontal body stripes (head, shoulders, torso,
   hips, legs ... top to bottom);
4. per stripe, a hue × saturation histogram of the kept pixels in HSV (OpenCV's
   H ∈ [0, 180), S ∈ [0, 256); saturation bins span [min_saturation, 256)).
   Brightness (V) is left out, so a shadow or a sunlit patch barely changes it. A
   pixel with ``S < min_saturation`` or ``V < min_value`` has no meaningful hue
   (grey, white, black, deep shadow, where sensor noise alone sets the hue): it
   counts in one extra *achromatic* bin of its stripe rather than being dropped, so
   a worker in a grey shirt still has a shirt. With ``soft`` binning (default) a
   pixel splits its unit weight linearly between the two nearest hue bins
   (circularly), the two nearest saturation bins, and between chromatic and
   achromatic over ``achromatic_ramp`` around the thresholds — a colour on a bin
   edge, or a light change moving it across one, then changes the histogram a
   little instead of flipping a bin. ``soft=False`` gives hard bins, identical to
   ``cv2.calcHist`` over the same ranges (the tests check this);
5. normalise each stripe's histogram to unit L2 norm (every stripe weighs the
   same), concatenate, and L2-normalise. The similarity of two people whose stripes
   all have pixels is then the mean over stripes of the stripes' cosines.

Limits (documented, tested): a white and a black shirt both fall in the achromatic
bin, so they look alike; two workers in the same colours look alike — the seed's
network separates them better (plug it in with :class:`OnnxEmbedder`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import numpy as np
from pydantic import Field

from pomona.config import ConfigModel, validate
from pomona.errors import InputError, ModelError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.onnxmodel import (IMAGENET_MEAN, IMAGENET_STD, OnnxModel, check_normalisation, image_input,
                                          require_cv2)

HUESAT_VERSION = 1  # bump when the descriptor's maths changes: old galleries are then refused


class Embedder(Protocol):
    """Maps a person's box in an RGB-D frame to an L2-normalised appearance vector (seed 001 §2.2.3)."""

    @property
    def dim(self) -> int:
        """Length ``D`` of the embedding."""

    def embed(self, rgb: np.ndarray, depth: np.ndarray | None, box: Box | None) -> np.ndarray:
        """The ``(D,)`` float32 embedding with unit L2 norm of the person in ``box`` (None: the whole image)."""

    def describe(self) -> dict:
        """Name and parameters (JSON-able); a gallery records it and refuses a different embedder."""


def crop_person(rgb: np.ndarray, depth: np.ndarray | None, box: Box | Sequence[float] | None
                ) -> tuple[np.ndarray, np.ndarray | None]:
    """The ``box`` region (clipped to the image; None: all of it) of ``rgb`` and of ``depth`` (views, not copies)."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise InputError(f"colour image must be (H, W, 3) uint8, not {rgb.shape} {rgb.dtype}")
    hgt, wid = rgb.shape[:2]
    if depth is not None:
        depth = np.asarray(depth)
        if depth.shape != (hgt, wid):
            raise InputError(f"depth {depth.shape} is not aligned to colour {(hgt, wid)}")
    if box is None:
        return rgb, depth
    b = box if isinstance(box, Box) else Box.from_xywh(box)
    c = b.clip(wid, hgt)
    if c is None:
        raise InputError(f"box {b.as_int()} lies outside the {wid}×{hgt} image (or covers less than a pixel of it)")
    x0, y0 = int(np.floor(c.x)), int(np.floor(c.y))
    x1, y1 = min(int(np.ceil(c.x + c.w)), wid), min(int(np.ceil(c.y + c.h)), hgt)
    return rgb[y0:y1, x0:x1], (None if depth is None else depth[y0:y1, x0:x1])


def centre_slices(h: int, w: int, fraction_h: float, fraction_w: float) -> tuple[slice, slice]:
    """Row and column slices of the central ``fraction_h × fraction_w`` of an ``h × w`` box (at least one pixel)."""
    r0, c0 = int(h * (1 - fraction_h) / 2), int(w * (1 - fraction_w) / 2)
    return slice(r0, max(int(np.ceil(h * (1 + fraction_h) / 2)), r0 + 1)), slice(c0, max(int(np.ceil(w * (1 + fraction_w) / 2)), c0 + 1))


def body_depth(depth_crop: np.ndarray | None, centre_fraction: float) -> float | None:
    """Median valid depth (> 0, finite) of the crop's central region: the person's distance (None: no depth there)."""
    if depth_crop is None:
        return None
    rs, cs = centre_slices(*depth_crop.shape, centre_fraction, centre_fraction)
    d = depth_crop[rs, cs]
    d = d[np.isfinite(d) & (d > 0)]
    return float(np.median(d)) if d.size else None


class HueSatConfig(ConfigModel):
    """The colour descriptor's parameters (ours: seed 001 uses a network; these stand in for it without weights)."""

    stripes: int = Field(6, ge=1, le=64, description="horizontal body stripes, top to bottom")
    hue_bins: int = Field(12, ge=1, le=180, description="hue bins over OpenCV's H ∈ [0, 180) (15° each by default)")
    sat_bins: int = Field(4, ge=1, le=64, description="saturation bins over [min_saturation, 256)")
    min_saturation: int = Field(40, ge=0, le=254, description="a pixel with S below this (0–255) is achromatic: grey/white/black")
    min_value: int = Field(30, ge=0, le=255, description="a pixel with V below this (0–255) is too dark for a hue: achromatic")
    achromatic_bin: bool = Field(True, description="count achromatic pixels in one extra bin per stripe (False: drop them)")
    soft: bool = Field(True, description="soft (bilinear) binning in hue, saturation and chromatic/achromatic (False: hard bins, as cv2.calcHist)")
    achromatic_ramp: float = Field(20.0, ge=0, description="soft binning: S and V ramp this wide (0–255 units) around the thresholds")
    depth_band: float = Field(0.35, gt=0, description="keep pixels within this of the body's median depth (m)")
    centre_fraction: float = Field(0.4, gt=0, le=1, description="the central region (fraction of box width and height) whose median depth is the body's")
    fallback_width: float = Field(0.6, gt=0, le=1, description="without depth, keep this central fraction of the box width")
    max_pixels: int = Field(16384, ge=0, description="a larger crop is area-averaged down to about this many pixels first (0: never)")
    min_mask_fraction: float = Field(0.05, ge=0, le=1, description="a depth mask keeping less of the box than this falls back to the central strip")


class HueSatEmbedder:
    """Per-stripe hue × saturation histograms of the depth-masked person (see the module docstring)."""

    name = "huesat"

    def __init__(self, cfg: HueSatConfig | None = None) -> None:
        self.cfg = cfg or HueSatConfig()

    @property
    def _bins(self) -> int:
        """Bins per stripe: ``hue_bins × sat_bins`` (+ 1 achromatic)."""
        return self.cfg.hue_bins * self.cfg.sat_bins + (1 if self.cfg.achromatic_bin else 0)

    @property
    def dim(self) -> int:
        """``stripes × (hue_bins × sat_bins + achromatic_bin)``."""
        return self.cfg.stripes * self._bins

    def describe(self) -> dict:
        """``{"name": "huesat", "version": …, **config}``."""
        return {"name": self.name, "version": HUESAT_VERSION, "dim": self.dim, **self.cfg.model_dump()}

    def person_mask(self, h: int, w: int, depth_crop: np.ndarray | None) -> np.ndarray:
        """``(h, w)`` bool: the pixels of the person (depth band around the body's depth, or the central strip)."""
        cfg = self.cfg
        med = body_depth(depth_crop, cfg.centre_fraction)
        if med is not None:
            with np.errstate(invalid="ignore"):
                mask = (depth_crop > 0) & (np.abs(depth_crop - med) <= cfg.depth_band)
            if np.count_nonzero(mask) >= max(cfg.min_mask_fraction * h * w, 1.0):
                return mask
        mask = np.zeros((h, w), bool)
        mask[:, centre_slices(h, w, 1.0, cfg.fallback_width)[1]] = True
        return mask

    def histograms(self, rgb: np.ndarray, depth: np.ndarray | None, box: Box | None) -> np.ndarray:
        """``(stripes, bins)`` float32 histograms (pixel counts) of the person's pixels, before normalisation."""
        cv2 = require_cv2()
        cfg = self.cfg
        crop, dcrop = crop_person(rgb, depth, box)
        h, w = crop.shape[:2]
        if cfg.max_pixels and h * w > cfg.max_pixels:  # area-average down: the cost no longer grows with the box
            scale = np.sqrt(cfg.max_pixels / (h * w))
            h, w = max(int(h * scale), 1), max(int(w * scale), 1)
            crop = cv2.resize(np.ascontiguousarray(crop), (w, h), interpolation=cv2.INTER_AREA)
            if dcrop is not None:  # nearest: no depth mixed across the silhouette, 0 stays "no depth"
                dcrop = cv2.resize(np.ascontiguousarray(dcrop, np.float32), (w, h), interpolation=cv2.INTER_NEAREST)
        mask = self.person_mask(h, w, dcrop)
        hsv = cv2.cvtColor(np.ascontiguousarray(crop), cv2.COLOR_RGB2HSV)[mask]  # (n, 3) of the kept pixels
        stripe = np.broadcast_to((np.arange(h) * cfg.stripes // h)[:, None], (h, w))[mask] * self._bins
        hue, sat, val = hsv[:, 0].astype(np.int32), hsv[:, 1].astype(np.int32), hsv[:, 2].astype(np.int32)
        nh, ns, span = cfg.hue_bins, cfg.sat_bins, 256 - cfg.min_saturation
        achro = nh * ns
        if not cfg.soft:  # hard bins: cv2.calcHist's [H, S] histogram with ranges [0, 180) × [min_saturation, 256)
            chroma = (sat >= cfg.min_saturation) & (val >= cfg.min_value)
            sb = np.clip((sat - cfg.min_saturation) * ns // span, 0, ns - 1)
            idx = stripe + np.where(chroma, (hue * nh // 180) * ns + sb, achro)
            if not cfg.achromatic_bin:
                idx = idx[chroma]
            counts = np.bincount(idx, minlength=cfg.stripes * self._bins)
            return counts.reshape(cfg.stripes, self._bins).astype(np.float32)
        # soft bins: each pixel splits its unit weight linearly between the two nearest hue bins (circular) and the
        # two nearest saturation bins, and between "chromatic" and "achromatic" over a ramp around the thresholds
        ramp = max(cfg.achromatic_ramp, 1e-6)
        wc = (np.clip((sat - cfg.min_saturation) / ramp + 0.5, 0, 1) * np.clip((val - cfg.min_value) / ramp + 0.5, 0, 1))
        fh = hue * (nh / 180.0) - 0.5
        h0 = np.floor(fh)
        th = fh - h0
        h0 = h0.astype(np.int64) % nh
        h1 = (h0 + 1) % nh
        fs = np.clip((sat - cfg.min_saturation) * (ns / span) - 0.5, 0, ns - 1)
        s0 = np.minimum(np.floor(fs).astype(np.int64), ns - 1)
        ts = fs - s0
        s1 = np.minimum(s0 + 1, ns - 1)
        idx = [stripe + h0 * ns + s0, stripe + h0 * ns + s1, stripe + h1 * ns + s0, stripe + h1 * ns + s1]
        wts = [wc * (1 - th) * (1 - ts), wc * (1 - th) * ts, wc * th * (1 - ts), wc * th * ts]
        if cfg.achromatic_bin:
            idx.append(stripe + achro)
            wts.append(1 - wc)
        idx, wts = np.concatenate(idx), np.concatenate(wts)
        hist = np.bincount(idx, weights=wts, minlength=cfg.stripes * self._bins)
        return hist.reshape(cfg.stripes, self._bins).astype(np.float32)

    def embed(self, rgb: np.ndarray, depth: np.ndarray | None, box: Box | None) -> np.ndarray:
        """The ``(dim,)`` unit-norm embedding of the person in ``box`` (InputError: no usable pixel)."""
        hist = self.histograms(rgb, depth, box)
        norms = np.linalg.norm(hist, axis=1, keepdims=True)
        hist = np.divide(hist, norms, out=np.zeros_like(hist), where=norms > 0).reshape(-1)
        n = float(np.linalg.norm(hist))
        if n == 0.0:
            raise InputError("no usable pixel in the box (every kept pixel is achromatic and achromatic_bin is off)")
        return (hist / np.float32(n)).astype(np.float32)


class OnnxEmbedder:
    """A user's ReID network (ONNX), e.g. seed 001's EfficientNet-HOReID exported: crop, resize, normalise, run."""

    name = "onnx"

    def __init__(self, model_path: str | Path, input_size: tuple[int, int] = (128, 256),
                 mean: Sequence[float] = IMAGENET_MEAN, std: Sequence[float] = IMAGENET_STD,
                 input_name: str | None = None, layout: str = "nchw", threads: int = 1) -> None:
        self.input_size = (int(input_size[0]), int(input_size[1]))
        self.mean, self.std = check_normalisation(mean, std)
        self.layout = layout
        self.model = OnnxModel(model_path, input_name=input_name, threads=threads)
        self.model.expect_image(layout, self.input_size)
        out = self.model.output_shape
        rest = out[1:] if out and out[0] in (None, 1) else out
        if all(d is not None for d in rest):
            self._dim = int(np.prod(rest, dtype=np.int64))
        else:  # a free output dimension: one run on a grey image tells
            probe = np.full((self.input_size[1], self.input_size[0], 3), 128, np.uint8)
            self._dim = int(self.model.run(image_input(probe, self.input_size, self.mean, self.std, layout))[0].size)
        if self._dim < 1:
            raise ModelError(f"{self.model.path}: the first output {list(out)} is empty")

    @property
    def dim(self) -> int:
        """The size of the model's first output (flattened)."""
        return self._dim

    def describe(self) -> dict:
        """``{"name": "onnx", "sha256": …, input size, normalisation, layout, dim}`` (no path: a moved file still matches)."""
        return {"name": self.name, "sha256": self.model.sha256, "input_name": self.model.input_name,
                "input_size": list(self.input_size), "mean": list(self.mean), "std": list(self.std),
                "layout": self.layout, "dim": self.dim}

    def embed(self, rgb: np.ndarray, depth: np.ndarray | None, box: Box | None) -> np.ndarray:
        """The L2-normalised flattened first output for the crop (depth unused: the network sees colour only)."""
        crop, _ = crop_person(rgb, None, box)
        out = self.model.run(image_input(crop, self.input_size, self.mean, self.std, self.layout))[0]
        v = np.asarray(out, np.float32).reshape(-1)
        if v.size != self._dim:
            raise ModelError(f"{self.model.path}: output has {v.size} values, expected {self._dim}")
        n = float(np.linalg.norm(v)) if np.all(np.isfinite(v)) else float("nan")
        if not np.isfinite(n) or n == 0.0:
            raise ModelError(f"{self.model.path}: the embedding is {'zero' if n == 0.0 else 'not finite'}")
        return v / np.float32(n)


def embedder_for(description: dict, model_path: str | Path | None = None) -> Embedder:
    """The embedder a gallery's ``description`` names (an ONNX one needs ``model_path``; its hash must match)."""
    name = description.get("name")
    if name == HueSatEmbedder.name:
        params = {k: v for k, v in description.items() if k not in ("name", "version", "dim")}
        if description.get("version") != HUESAT_VERSION:
            raise ModelError(f"huesat embedder version {description.get('version')} is not this Pomona's {HUESAT_VERSION}")
        return HueSatEmbedder(validate(HueSatConfig, params, source="the gallery's huesat embedder"))
    if name == OnnxEmbedder.name:
        if model_path is None:
            raise ModelError("the gallery was built with an ONNX embedder: give its model file")
        try:
            size, mean, std, layout = (description[k] for k in ("input_size", "mean", "std", "layout"))
        except KeyError as exc:
            raise ModelError(f"the ONNX embedder's description lacks {exc}") from None
        emb = OnnxEmbedder(model_path, tuple(size), mean, std, description.get("input_name"), layout)
        if emb.model.sha256 != description.get("sha256"):
            raise ModelError(f"{model_path}: not the model the gallery was built with (SHA-256 differs)")
        return emb
    raise ModelError(f"unknown embedder {name!r} (known: huesat, onnx)")
