"""Tracks that are pieces of one body: an arm, or the canopy a worker picks in, tracked beside the torso.

A torso-height lidar sees a picking worker's raised arms, and the foliage the
worker stands in, as segments a few decimetres from the torso; the detector
scores some of them as people and the tracker confirms them (or a track that
started on clutter hops onto them). Such a track moves *with* the body: it stays
within :data:`FRAGMENT_DISTANCE` and its offset from the torso hardly changes. A
person near the worker does not: someone passing her, even slowly, changes the
offset by their walking speed. So a track is a fragment of another once, for
:data:`FRAGMENT_S` on end, the two have stayed within :data:`FRAGMENT_DISTANCE`
and their offset within :data:`OFFSET_DRIFT` of what it was at the start (a pass at
0.3 m/s drifts 0.3 m in that second). Two people standing still side by side for a
second look the same; which is the worker is then the verifier's to say, and
position alone never accepts a candidate beside another track.

:class:`~pomona.follow.target.TargetLock` uses it so that the worker's own
fragments neither start a crossing watch nor keep a re-identification waiting for
the candidate to stand clear of other people (seed 001 §2.2.3 asks for one person to
verify, not one track). They still count as people where position alone would
accept a candidate (the "only person in the search area" rule).
"""

from __future__ import annotations

import numpy as np

from pomona.tracking.track import Track

FRAGMENT_DISTANCE = 0.45  # m between two tracks' centres: closer than two people's torsos can stay
FRAGMENT_S = 1.0  # s they must have stayed that close, moving together
OFFSET_DRIFT = 0.25  # m the offset between them may drift in that time


class BodyFragments:
    """Explicit state: per pair of live tracks within :data:`FRAGMENT_DISTANCE`, since when they have moved together
    and their offset then."""

    def __init__(self, distance: float = FRAGMENT_DISTANCE, hold_s: float = FRAGMENT_S,
                 drift: float = OFFSET_DRIFT) -> None:
        self.distance, self.hold_ns, self.drift = float(distance), int(hold_s * 1e9), float(drift)
        self.pairs: dict[tuple[int, int], tuple[int, np.ndarray]] = {}  # (lower id, higher id) → (since, offset)

    def reset(self) -> None:
        """Forget all pairs (a new run or a tracker reset)."""
        self.pairs.clear()

    def update(self, stamp_ns: int, tracks: list[Track]) -> None:
        """Record which pairs of this scan's tracks are close and moving together; any other pair starts over."""
        if len(tracks) < 2:
            self.pairs = {}
            return
        order = sorted(tracks, key=lambda t: t.id)
        xy = np.array([[t.x, t.y] for t in order], float)
        off = xy[None, :, :] - xy[:, None, :]  # off[i, j] = xy[j] − xy[i]
        ii, jj = np.nonzero(np.triu(np.hypot(off[..., 0], off[..., 1]) < self.distance, 1))
        now = {}
        for i, j in zip(ii.tolist(), jj.tolist()):
            key, o = (order[i].id, order[j].id), off[i, j]
            held = self.pairs.get(key)
            if held is not None and float(np.hypot(*(o - held[1]))) <= self.drift:
                now[key] = held
            else:
                now[key] = (stamp_ns, o.copy())  # new, or drifted: the streak starts over from here
        self.pairs = now

    def of(self, track_id: int, stamp_ns: int) -> set[int]:
        """The tracks that have been pieces of the same body as ``track_id`` for at least the hold time."""
        out = set()
        for (a, b), (since, _) in self.pairs.items():
            if stamp_ns - since >= self.hold_ns and track_id in (a, b):
                out.add(b if a == track_id else a)
        return out
