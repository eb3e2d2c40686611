"""How the tracker treats each new stamp: predict, fuse at the same instant, skip or reset.

Stamps are integer nanoseconds; the step ``dt = stamp − last`` is taken in integers
before conversion to seconds, so epoch-scale stamps lose no precision.

* first scan, or first after a reset — ``FIRST``: no predict; detections start tracks.
* ``0 < dt <= max_dt_s`` — ``PREDICT``: predict by ``dt``, associate, update.
* ``dt == 0``, a repeated stamp — ``REPEAT``: skipped by default (a duplicated message
  would count twice towards M of N and shrink the covariance twice); with
  ``repeated_stamp="update"`` associated and updated without a predict (it counts as
  a scan for M of N).
* ``−backward_reset_s <= dt < 0`` — ``SKIP``: out of order, skipped with a warning.
* ``dt > max_dt_s`` or ``dt < −backward_reset_s`` — ``RESET``: the clock jumped (a dead
  sensor, a bag played in a loop): every track is deleted with a warning, ids keep
  increasing, and the scan is processed as a ``FIRST``.
"""

from __future__ import annotations

import enum


class StampAction(enum.Enum):
    """What :func:`classify_stamp` tells the tracker to do with a scan."""

    FIRST = "first"
    PREDICT = "predict"
    REPEAT = "repeat"
    SKIP = "skip"
    RESET = "reset"


def classify_stamp(last_ns: int | None, stamp_ns: int, *, max_dt_s: float, backward_reset_s: float) -> StampAction:
    """The action for a scan at ``stamp_ns`` when the tracker's clock is at ``last_ns`` (None: no scan yet)."""
    if last_ns is None:
        return StampAction.FIRST
    dt_ns = stamp_ns - last_ns
    if dt_ns == 0:
        return StampAction.REPEAT
    if dt_ns > max_dt_s * 1e9 or dt_ns < -backward_reset_s * 1e9:
        return StampAction.RESET
    if dt_ns < 0:
        return StampAction.SKIP
    return StampAction.PREDICT
