"""Preprocessing of a 2D scan before segmentation (seed 000 §3.1).

Invalid ranges (NaN, ±inf, ≤ range_min, ≥ range_max) are masked explicitly; the
field of view can be cropped (seed 000 keeps the half plane in front of the
lidar: bearings in [−90°, 90°]); a 1-D median filter of odd window smooths range
noise. The beam count is kept — masked beams become ``+inf`` — so beam indices
stay comparable with labels and ground truth.

Speed (issue 3, benchmark 4): a scan's cost is numpy's per-call overhead, not
arithmetic, so the field-of-view mask is cached per scan geometry and the default
3-beam window has a closed form (:func:`median3_valid`, a dozen float32 array
operations instead of a sort of every window) that gives the same numbers as the
general filter.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from pydantic import Field, model_validator

from pomona.config import ConfigModel
from pomona.types import LaserScan


class PreprocessConfig(ConfigModel):
    """Preprocessing parameters (defaults: seed 000 §3.1)."""

    fov_min_deg: float | None = Field(-90.0, ge=-360, le=360, description="keep bearings ≥ this (None: no crop)")
    fov_max_deg: float | None = Field(90.0, ge=-360, le=360, description="keep bearings ≤ this (None: no crop)")
    median_window: int = Field(3, ge=1, le=51, description="1-D median filter window (odd; 1: off)")
    max_range: float | None = Field(None, gt=0, description="also drop returns beyond this (m)")

    @model_validator(mode="after")
    def _check(self) -> PreprocessConfig:
        if self.median_window % 2 == 0:
            raise ValueError("median_window must be odd")
        if self.fov_min_deg is not None and self.fov_max_deg is not None and self.fov_min_deg > self.fov_max_deg:
            raise ValueError("fov_min_deg must not exceed fov_max_deg")
        return self


def fov_mask(scan: LaserScan, fov_min_deg: float | None, fov_max_deg: float | None) -> np.ndarray:
    """Beams whose bearing (wrapped to [−180°, 180°)) lies in the field of view."""
    return _fov_mask(scan.n_beams, scan.angle_min, scan.angle_increment, fov_min_deg, fov_max_deg).copy()


@lru_cache(maxsize=64)
def _fov_mask(n_beams: int, angle_min: float, angle_increment: float, fov_min_deg: float | None,
              fov_max_deg: float | None) -> np.ndarray:
    """:func:`fov_mask` for one scan geometry, computed once (read-only)."""
    ang = (angle_min + np.arange(n_beams, dtype=np.float64) * angle_increment + math.pi) % (2 * math.pi) - math.pi
    keep = np.ones(n_beams, bool)
    if fov_min_deg is not None:
        keep &= ang >= math.radians(fov_min_deg) - 1e-12
    if fov_max_deg is not None:
        keep &= ang <= math.radians(fov_max_deg) + 1e-12
    keep.setflags(write=False)
    return keep


def median_filter_ranges(ranges: np.ndarray, valid: np.ndarray, window: int) -> np.ndarray:
    """Median over a window of each valid beam's *valid* neighbours (invalid beams do not pull values)."""
    r = np.asarray(ranges, dtype=np.float64)
    if window <= 1 or r.size == 0:
        return r.copy()
    half = window // 2
    padded = np.pad(np.where(valid, r, np.nan), half, constant_values=np.nan)
    windows = np.sort(np.lib.stride_tricks.sliding_window_view(padded, window), axis=1)  # NaNs sort last
    k = window - np.isnan(windows).sum(axis=1)  # valid values per window
    rows = np.arange(r.size)
    lo = np.maximum((k - 1) // 2, 0)
    hi = np.maximum(k // 2, 0)
    med = 0.5 * (windows[rows, lo] + windows[rows, hi])  # the median of the k valid values
    return np.where(valid, med, r)


_NAN32, _INF32, _HALF32 = np.float32(np.nan), np.float32(np.inf), np.float32(0.5)


def median3_valid(ranges: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """:func:`median_filter_ranges` with window 3 in closed form, as float32 with ``+inf`` at invalid beams.

    Along the last axis (one scan, or a stack of scans ``(S, B)`` of float32 ranges). With
    ``lo``/``hi`` the smaller/larger valid neighbour, the median of the valid values
    among (left, self, right) is ``clip(self, lo, hi)`` when both neighbours are valid,
    ``(self + neighbour) / 2`` when one is, and ``self`` when none is — what the general
    filter gives after rounding to float32 (halving commutes with rounding, so the
    float32 mean equals the float64 mean rounded).
    """
    r = np.asarray(ranges, np.float32)
    shape = r.shape[:-1] + (r.shape[-1] + 2,)
    pad = np.full(shape, _NAN32, np.float32)
    np.copyto(pad[..., 1:-1], r, where=valid)
    vpad = np.zeros(shape, bool)
    vpad[..., 1:-1] = valid
    left, right = pad[..., :-2], pad[..., 2:]
    lo, hi = np.fmin(left, right), np.fmax(left, right)  # NaN (invalid) neighbours ignored
    med = np.fmin(np.fmax(lo, r), hi)  # both valid: the middle value; one: that neighbour; none: r
    np.copyto(med, (r + hi) * _HALF32, where=vpad[..., :-2] != vpad[..., 2:])  # exactly one valid neighbour
    np.copyto(med, _INF32, where=~valid)
    return med


def filtered_ranges(ranges: np.ndarray, valid: np.ndarray, window: int) -> np.ndarray:
    """Median-filtered ``ranges`` (window ``window``) as float32, ``+inf`` where not ``valid`` (1-D or ``(S, B)``)."""
    if window == 3:
        return median3_valid(ranges, valid)
    if window <= 1:
        return np.where(valid, np.asarray(ranges, np.float32), _INF32)
    rows = np.atleast_2d(ranges)
    ok = np.atleast_2d(valid)
    med = np.stack([median_filter_ranges(r, v, window) for r, v in zip(rows, ok)]) if rows.size else rows
    return np.where(ok, med, np.inf).astype(np.float32).reshape(np.shape(ranges))


def _crop(valid: np.ndarray, ranges: np.ndarray, like: LaserScan, cfg: PreprocessConfig) -> np.ndarray:
    """``valid`` (modified) restricted to the field of view and ``max_range``."""
    if cfg.fov_min_deg is not None or cfg.fov_max_deg is not None:
        valid &= _fov_mask(like.n_beams, like.angle_min, like.angle_increment, cfg.fov_min_deg, cfg.fov_max_deg)
    if cfg.max_range is not None:
        with np.errstate(invalid="ignore"):
            valid &= ranges <= cfg.max_range
    return valid


def valid_beams(scan: LaserScan, cfg: PreprocessConfig) -> np.ndarray:
    """Beams kept by preprocessing: valid (:meth:`LaserScan.valid_mask`), in the field of view, within ``max_range``."""
    return _crop(scan.valid_mask(), scan.ranges, scan, cfg)


def valid_mask_of(ranges: np.ndarray, like: LaserScan) -> np.ndarray:
    """:meth:`LaserScan.valid_mask` of ``ranges`` (any shape, float32) with the range limits of ``like``."""
    with np.errstate(invalid="ignore", over="ignore"):
        lo, hi = np.float32(like.range_min), np.float32(like.range_max)
        return np.isfinite(ranges) & (ranges > lo) & (ranges < hi)


def preprocess_ranges(ranges: np.ndarray, like: LaserScan, cfg: PreprocessConfig | None = None) -> np.ndarray:
    """The preprocessed ranges ``(S, B)`` float32 of a stack of scans with the geometry of ``like``.

    Row ``i`` equals ``preprocess(scan_i, cfg).ranges`` for the scan with ranges
    ``ranges[i]`` and ``like``'s beam angles and range limits (computed all at once).
    """
    cfg = cfg or PreprocessConfig()
    r = np.asarray(ranges, np.float32)
    return filtered_ranges(r, _crop(valid_mask_of(r, like), r, like, cfg), cfg.median_window)


def preprocess(scan: LaserScan, cfg: PreprocessConfig | None = None) -> LaserScan:
    """The scan with invalid and cropped beams set to ``+inf`` and valid ranges median-filtered."""
    cfg = cfg or PreprocessConfig()
    ranges = filtered_ranges(scan.ranges, valid_beams(scan, cfg), cfg.median_window)
    return LaserScan(ranges, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max,
                     stamp_ns=scan.stamp_ns, frame_id=scan.frame_id, intensities=scan.intensities,
                     scan_time=scan.scan_time, time_increment=scan.time_increment)
