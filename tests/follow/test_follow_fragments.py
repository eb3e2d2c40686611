"""BodyFragments: tracks kept within a torso's width of each other are one body; TargetLock ignores them as people."""

from __future__ import annotations

import numpy as np

from pomona.follow.fragments import FRAGMENT_DISTANCE, FRAGMENT_S, BodyFragments
from pomona.follow.target import TargetLock
from tests.follow.synthetic import TARGET, VERIFIER, StubVerifier, track

MS = 1_000_000
POSE = np.zeros(3)
SIG = np.array([0.4, 0.15, 100.0])


def test_a_track_close_for_the_hold_time_is_a_fragment_and_parting_starts_over():
    """0.25 m apart: a fragment only from 1.0 s on; once 0.6 m apart it is forgotten, and close again starts over."""
    assert (FRAGMENT_DISTANCE, FRAGMENT_S) == (0.45, 1.0)
    bf = BodyFragments()
    for t in range(0, 901, 100):
        bf.update(t * MS, [track(1, 2.0, 0.0), track(2, 2.25, 0.0), track(3, 5.0, 0.0)])
        assert bf.of(1, t * MS) == set()
    bf.update(1000 * MS, [track(1, 2.0, 0.0), track(2, 2.25, 0.0), track(3, 5.0, 0.0)])
    assert bf.of(1, 1000 * MS) == {2} and bf.of(2, 1000 * MS) == {1} and bf.of(3, 1000 * MS) == set()
    bf.update(1100 * MS, [track(1, 2.0, 0.0), track(2, 2.6, 0.0)])
    assert bf.of(1, 1100 * MS) == set()
    bf.update(1200 * MS, [track(1, 2.0, 0.0), track(2, 2.3, 0.0)])
    assert bf.of(1, 2100 * MS) == set()  # close again since 1.2 s: 0.9 s
    bf.update(2200 * MS, [track(1, 2.0, 0.0), track(2, 2.3, 0.0)])
    assert bf.of(1, 2200 * MS) == {2}


def test_a_person_walking_past_close_is_never_a_fragment():
    """A crosser at 1 m/s passes within 0.45 m of a standing worker for under a second: never one body."""
    bf = BodyFragments()
    seen = set()
    for k in range(40):
        t = k * 100 * MS
        bf.update(t, [track(1, 2.0, 0.0), track(2, 0.0 + 0.1 * k, 0.2, 1.0)])
        seen |= bf.of(1, t)
    assert seen == set()


def test_a_track_gone_is_forgotten():
    """A pair whose other track is deleted is dropped; one track alone has no fragments."""
    bf = BodyFragments()
    for t in range(0, 1201, 100):
        bf.update(t * MS, [track(1, 2.0, 0.0), track(2, 2.2, 0.0)])
    bf.update(1300 * MS, [track(1, 2.0, 0.0)])
    assert bf.of(1, 1300 * MS) == set() and bf.close_since == {}


def _worker_with_an_arm(stub) -> tuple[TargetLock, int]:
    """Target 1 at (2, 0) with an arm track 2 at (2.25, 0.1) for 1.5 s (10 Hz); returns the lock and the last stamp."""
    tl = TargetLock(TARGET, stub, VERIFIER)
    t = 0
    for k in range(16):
        t = k * 100 * MS
        tl.update(t, [track(1, 2.0, 0.0, stamp_ns=t), track(2, 2.25, 0.1, stamp_ns=t)], {1: SIG, 2: SIG}, POSE)
    return tl, t


def test_the_targets_own_fragment_stops_being_a_crosser_once_held():
    """The arm starts a crossing watch at first; once it has been beside the target 1 s, learning resumes."""
    stub = StubVerifier(ready=True, accept=True)
    tl, _ = _worker_with_an_arm(stub)
    assert tl.status == "locked" and not tl.watching
    assert len(stub.learned) >= 5  # learnt again from the watch's end on


def test_a_jumped_target_beside_its_own_fragment_is_re_identified():
    """After a jump the candidate has its arm 0.25 m away: it is still clear of other people and is re-identified.

    Without the fragment rule the lock waited for a clear candidate until it gave up (orchard-follow 1.0 m/s seed 2)."""
    stub = StubVerifier(ready=True, accept=True)
    tl, t0 = _worker_with_an_arm(stub)
    out = []
    for k in range(1, 5):
        t = t0 + k * 100 * MS
        out.append(tl.update(t, [track(1, 2.0, 1.0, stamp_ns=t), track(2, 2.25, 1.1, stamp_ns=t)],
                             {1: SIG, 2: SIG}, POSE))
    assert out[0].status == "verifying" and out[0].trigger == "jump"
    assert out[-1].status == "locked" and out[-1].target.id == 1


def test_a_real_second_person_beside_the_candidate_still_blocks():
    """A person arriving 0.3 m from the jumped target (close for under a second) is not a fragment: no decision."""
    stub = StubVerifier(ready=True, accept=True)
    tl = TargetLock(TARGET, stub, VERIFIER)
    for k in range(16):
        t = k * 100 * MS
        tl.update(t, [track(1, 2.0, 0.0, stamp_ns=t)], {1: SIG}, POSE)
    statuses = []
    for k in range(16, 24):
        t = k * 100 * MS
        statuses.append(tl.update(t, [track(1, 2.0, 1.0, stamp_ns=t), track(3, 2.3, 1.0, stamp_ns=t)],
                                  {1: SIG, 3: SIG}, POSE).status)
    assert statuses == ["verifying"] * 8
