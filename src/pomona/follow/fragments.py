"""Tracks that are pieces of one body: an arm, or the canopy a worker picks in, tracked beside the torso.

A torso-height lidar sees a picking worker's raised arms, and the foliage the
worker stands in, as segments a few decimetres from the torso; the detector
scores some of them as people and the tracker confirms them. Two people's torso
centres cannot stay closer than about a shoulder width, so a track that has kept
within :data:`FRAGMENT_DISTANCE` of another for :data:`FRAGMENT_S` is a piece of
the same body, not a second person (a person crossing close passes within that
distance for a fraction of a second). :class:`TargetLock` uses this so that
the worker's own fragments neither start a crossing watch nor block a
re-identification that waits for the candidate to stand clear of other people
(seed 001 §2.2.3 asks for one person to verify, not one track).
"""

from __future__ import annotations

import numpy as np

from pomona.tracking.track import Track

FRAGMENT_DISTANCE = 0.45  # m between two tracks' centres: closer than two people's torsos can stay
FRAGMENT_S = 1.0  # s they must have stayed that close to count as one body


class BodyFragments:
    """Explicit state: since when each pair of live tracks has been within :data:`FRAGMENT_DISTANCE`."""

    def __init__(self, distance: float = FRAGMENT_DISTANCE, hold_s: float = FRAGMENT_S) -> None:
        self.distance, self.hold_ns = float(distance), int(hold_s * 1e9)
        self.close_since: dict[tuple[int, int], int] = {}

    def reset(self) -> None:
        """Forget all pairs (a new run or a tracker reset)."""
        self.close_since.clear()

    def update(self, stamp_ns: int, tracks: list[Track]) -> None:
        """Record which pairs of this scan's tracks are close; a pair apart (or gone) starts over."""
        if len(tracks) < 2:
            self.close_since.clear()
            return
        xy = np.array([[t.x, t.y] for t in tracks], float)
        d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
        ii, jj = np.nonzero(np.triu(d < self.distance, 1))
        ids = [t.id for t in tracks]
        now = {}
        for i, j in zip(ii.tolist(), jj.tolist()):
            key = (min(ids[i], ids[j]), max(ids[i], ids[j]))
            now[key] = self.close_since.get(key, stamp_ns)
        self.close_since = now

    def of(self, track_id: int, stamp_ns: int) -> set[int]:
        """The ids of the tracks that have been pieces of ``track_id``'s body for at least the hold time."""
        out = set()
        for (a, b), since in self.close_since.items():
            if stamp_ns - since >= self.hold_ns and track_id in (a, b):
                out.add(b if a == track_id else a)
        return out
