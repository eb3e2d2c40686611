"""Validation of the tracker's input: integer stamps, ``(N, 2)`` detections, optional scores.

Wrong types and shapes are errors (:class:`~pomona.errors.InputError`, naming what was
wrong); non-finite values are data, not errors: their rows are masked out explicitly
and the caller counts them (DESIGN.md: invalid values are masked, never silently).
"""

from __future__ import annotations

import numpy as np

from pomona.errors import InputError

_INT64 = np.iinfo(np.int64)


def as_stamp(stamp_ns: int) -> int:
    """``stamp_ns`` as a Python int within int64, or an :class:`InputError` (floats and bools are refused)."""
    if isinstance(stamp_ns, bool) or not isinstance(stamp_ns, (int, np.integer)):
        raise InputError(f"tracker stamp must be integer nanoseconds, got {stamp_ns!r}")
    stamp = int(stamp_ns)
    if not _INT64.min <= stamp <= _INT64.max:
        raise InputError(f"tracker stamp {stamp} is outside the int64 range")
    return stamp


def clean_detections(detections_xy: np.ndarray, scores: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """``(z (M, 2), scores (M,), dropped)``: the rows of ``detections_xy`` whose coordinates and score are finite.

    An empty input of any shape with no elements is ``(0, 2)``; ``scores`` default to 1.
    """
    try:
        z = np.asarray(detections_xy, dtype=np.float64)
        s = None if scores is None else np.asarray(scores, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InputError(f"tracker detections are not numeric arrays ({exc})") from None
    if z.size == 0:
        z = z.reshape(0, 2)
    if z.ndim != 2 or z.shape[1] != 2:
        raise InputError(f"tracker detections must be (N, 2), got shape {z.shape}")
    if s is None:
        s = np.ones(z.shape[0])
    elif s.shape != (z.shape[0],):
        raise InputError(f"tracker got {s.size} scores for {z.shape[0]} detections")
    ok = np.isfinite(z).all(axis=1) & np.isfinite(s)
    if ok.all():
        return z, s, 0
    return z[ok], s[ok], int(ok.size - ok.sum())
