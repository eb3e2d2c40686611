"""The tracker's track table: every live track's state stacked in arrays.

Stacking (Stone Soup keeps one object per track; leg_tracker deep-copies every track
each scan) lets the tracker predict, gate and age all tracks with a handful of numpy
calls instead of a Python loop per track. Row ``i`` of every array is one track;
rows stay in birth order, so ids are increasing down the table.
"""

from __future__ import annotations

import numpy as np

from pomona.tracking.track import Track, TrackStatus


class TrackTable:
    """Stacked state of the live tracks (mutable; owned by one :class:`~pomona.tracking.tracker.Tracker`).

    ``x`` ``(T, d)`` states, ``P`` ``(T, d, d)`` covariances, and per track: ``ids``,
    ``status`` (a :class:`TrackStatus` code), ``hits`` (assigned detections), ``scans``
    (scans processed since birth, birth included), ``misses`` (consecutive scans
    without a detection), ``birth_ns``, ``last_ns`` (last update) and ``score``.
    """

    def __init__(self, dim: int) -> None:
        self.dim = dim
        self.x = np.zeros((0, dim))
        self.P = np.zeros((0, dim, dim))
        self.ids = np.zeros(0, np.int64)
        self.status = np.zeros(0, np.int8)
        self.hits = np.zeros(0, np.int64)
        self.scans = np.zeros(0, np.int64)
        self.misses = np.zeros(0, np.int64)
        self.birth_ns = np.zeros(0, np.int64)
        self.last_ns = np.zeros(0, np.int64)
        self.score = np.zeros(0)

    def __len__(self) -> int:
        return int(self.ids.size)

    def append(self, x: np.ndarray, P: np.ndarray, ids: np.ndarray, stamp_ns: int, score: np.ndarray, status: int) -> None:
        """Add new tracks born at ``stamp_ns`` (one hit, one scan) with the given status."""
        n = ids.size
        if n == 0:
            return
        self.x = np.concatenate((self.x, x))
        self.P = np.concatenate((self.P, P))
        self.ids = np.concatenate((self.ids, ids.astype(np.int64)))
        self.status = np.concatenate((self.status, np.full(n, status, np.int8)))
        self.hits = np.concatenate((self.hits, np.ones(n, np.int64)))
        self.scans = np.concatenate((self.scans, np.ones(n, np.int64)))
        self.misses = np.concatenate((self.misses, np.zeros(n, np.int64)))
        self.birth_ns = np.concatenate((self.birth_ns, np.full(n, stamp_ns, np.int64)))
        self.last_ns = np.concatenate((self.last_ns, np.full(n, stamp_ns, np.int64)))
        self.score = np.concatenate((self.score, np.asarray(score, float)))

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the rows where ``mask`` is true (deletes the others)."""
        if mask.all():
            return
        for name in ("x", "P", "ids", "status", "hits", "scans", "misses", "birth_ns", "last_ns", "score"):
            setattr(self, name, getattr(self, name)[mask])

    def clear(self) -> None:
        """Delete every track."""
        self.keep(np.zeros(len(self), bool))

    def tracks(self, stamp_ns: int, include_tentative: bool = False) -> list[Track]:
        """:class:`Track` snapshots of the rows at ``stamp_ns`` (confirmed and coasting, plus tentative if asked)."""
        rows = np.arange(len(self)) if include_tentative else np.flatnonzero(self.status != TrackStatus.TENTATIVE)
        if rows.size == 0:
            return []
        x, P = self.x[rows], self.P[rows]  # fancy indexing copies: the snapshots own their data
        x.setflags(write=False)
        P.setflags(write=False)
        ids, status, hits = self.ids[rows].tolist(), self.status[rows].tolist(), self.hits[rows].tolist()
        misses, birth, last = self.misses[rows].tolist(), self.birth_ns[rows].tolist(), self.last_ns[rows].tolist()
        score = self.score[rows].tolist()
        statuses = list(TrackStatus)
        make = Track._trusted
        return [
            make((ids[k], x[k], P[k], statuses[status[k]], hits[k], misses[k], birth[k], last[k], stamp_ns, score[k]))
            for k in range(rows.size)
        ]
