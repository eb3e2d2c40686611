"""Track lifecycle: tentative → confirmed (M of N) → coasting → deleted (coast time in seconds).

Rules, applied once per processed scan after association:

1. **Birth.** Every detection not assigned to a track starts a *tentative* track
   (hits = scans = 1).
2. **Confirmation (M of N).** A tentative track is confirmed as soon as it has ``M``
   hits within its first ``N`` scans, and deleted as soon as it no longer can
   (``hits + (N − scans) < M``): the fixed-window M/N logic of Blackman & Popoli 1999,
   §3.2 (default 3 of 5). ``M = N = 1`` confirms at birth.
3. **Coasting.** A confirmed track without a detection at a scan is *coasting*: it is
   kept and predicted but not updated; with a detection it is *confirmed* again.
4. **Deletion.** Any track whose last update is more than ``max_coast_s`` seconds old
   is deleted. Seconds, not scans, so the same config works at 10 Hz and at 40 Hz.
   With ``coast_limit="age"`` (the default) a track coasts at most as long as it had
   lived when last updated, capped at ``max_coast_s``: a track confirmed from three
   detections in 75 ms (40 Hz) no longer coasts 2 s like one that followed a person
   for a minute. On identical detections this took MOTA from 0.54 to 0.69 in the
   simulated kitchen and from 0.83 to 0.89 on the real leg_tracker bags
   (``benchmarks/bench_tracking.py``; norfair's hit counter does the same by
   construction). ``coast_limit="fixed"`` keeps the plain rule.

Track ids come from the tracker's monotonic counter and are never reused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.tracking.table import TrackTable
from pomona.tracking.track import TrackStatus

# plain ints: comparing an int8 array with an IntEnum member is several times slower
_TENTATIVE, _CONFIRMED, _COASTING = int(TrackStatus.TENTATIVE), int(TrackStatus.CONFIRMED), int(TrackStatus.COASTING)


@dataclass(frozen=True)
class LifecycleRules:
    """The M-of-N confirmation and the coast time of :mod:`pomona.tracking.lifecycle`."""

    confirm_hits: int = 3
    confirm_window: int = 5
    max_coast_s: float = 2.0
    coast_limit: str = "age"

    def __post_init__(self) -> None:
        if not 1 <= self.confirm_hits <= self.confirm_window:
            raise ValueError(f"need 1 <= confirm_hits <= confirm_window, got {self.confirm_hits} of {self.confirm_window}")
        if not self.max_coast_s >= 0.0:
            raise ValueError(f"max_coast_s must be >= 0, got {self.max_coast_s}")
        if self.coast_limit not in ("age", "fixed"):
            raise ValueError(f"coast_limit must be age or fixed, got {self.coast_limit!r}")

    def birth_status(self) -> TrackStatus:
        """Status of a newborn track: confirmed at once when ``confirm_hits == 1``."""
        return TrackStatus.CONFIRMED if self.confirm_hits == 1 else TrackStatus.TENTATIVE

    def step(self, table: TrackTable, matched: np.ndarray, stamp_ns: int) -> np.ndarray:
        """Advance the counters and statuses of the existing tracks in place after one scan.

        ``matched`` is a boolean mask of the rows updated at ``stamp_ns``. Returns the
        mask of rows to keep (the caller deletes the others).
        """
        table.scans += 1
        table.hits += matched
        table.misses = np.where(matched, 0, table.misses + 1)
        table.last_ns = np.where(matched, stamp_ns, table.last_ns)
        tentative = table.status == _TENTATIVE
        waiting = tentative & (table.hits < self.confirm_hits)
        hopeless = waiting & (table.hits + (self.confirm_window - table.scans) < self.confirm_hits)
        status = np.where(matched, _CONFIRMED, _COASTING)
        table.status = np.where(waiting, _TENTATIVE, status).astype(np.int8)
        limit = int(round(self.max_coast_s * 1e9))
        if self.coast_limit == "age":  # confirmed tracks only: tentative ones live by the M-of-N rule
            limit = np.where(table.status == _TENTATIVE, limit, np.minimum(limit, table.last_ns - table.birth_ns))
        stale = (stamp_ns - table.last_ns) > limit
        return ~(hopeless | stale)
