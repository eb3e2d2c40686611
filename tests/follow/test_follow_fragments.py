"""BodyFragments: tracks that stay close and move together are one body; TargetLock ignores them as crossers."""

from __future__ import annotations

import numpy as np

from pomona.follow.fragments import FRAGMENT_DISTANCE, FRAGMENT_S, OFFSET_DRIFT, BodyFragments
from pomona.follow.target import TargetLock
from tests.follow.synthetic import TARGET, VERIFIER, StubVerifier, track

MS = 1_000_000
POSE = np.zeros(3)
SIG = np.array([0.4, 0.15, 100.0])


def test_a_track_moving_with_another_is_its_fragment_after_the_hold_and_parting_starts_over():
    """Track 2 walks 0.25 m beside track 1 at 1 m/s: a fragment from 1.0 s on; 0.6 m apart it is not, and back
    beside it the hold starts again."""
    assert (FRAGMENT_DISTANCE, FRAGMENT_S, OFFSET_DRIFT) == (0.45, 1.0, 0.25)
    bf = BodyFragments()
    for k in range(0, 11):
        t, x = k * 100 * MS, 2.0 + 0.1 * k
        bf.update(t, [track(1, x, 0.0, 1.0), track(2, x + 0.2, 0.15, 1.0), track(3, 5.0, 3.0)])
        assert bf.of(1, t) == (set() if k < 10 else {2}) and bf.of(3, t) == set()
    assert bf.of(2, 1000 * MS) == {1}
    bf.update(1100 * MS, [track(1, 3.1, 0.0), track(2, 3.7, 0.0)])
    assert bf.of(1, 1100 * MS) == set()
    for k in range(12, 22):
        bf.update(k * 100 * MS, [track(1, 3.1, 0.0), track(2, 3.35, 0.0)])
    assert bf.of(1, 2000 * MS) == set() and bf.of(1, 2200 * MS) == {2}  # close again from 1.2 s


def test_a_person_passing_close_even_slowly_is_never_a_fragment():
    """Walkers at 0.3, 0.4 and 1.2 m/s pass 0.2 m from a standing worker: their offset drifts, never one body."""
    for speed in (0.3, 0.4, 1.2):
        bf = BodyFragments()
        seen = set()
        for k in range(int(6 / (speed * 0.1))):
            t = k * 100 * MS
            bf.update(t, [track(1, 2.0, 0.0), track(2, -1.0 + speed * 0.1 * k, 0.2, speed)])
            seen |= bf.of(1, t)
        assert seen == set(), speed


def test_tracks_gone_are_forgotten():
    """A pair whose track is deleted is dropped; one track alone has no fragments."""
    bf = BodyFragments()
    for t in range(0, 1201, 100):
        bf.update(t * MS, [track(1, 2.0, 0.0), track(2, 2.2, 0.0)])
    assert bf.of(1, 1200 * MS) == {2}
    bf.update(1300 * MS, [track(1, 2.0, 0.0)])
    assert bf.of(1, 1300 * MS) == set() and bf.pairs == {}


def _worker_with_an_arm(stub) -> tuple[TargetLock, int]:
    """Target 1 at (2, 0) alone at 0 s; an arm track 2 born at (2.25, 0.1) from 0.1 s on, for 1.5 s (10 Hz)."""
    tl = TargetLock(TARGET, stub, VERIFIER)
    tl.update(0, [track(1, 2.0, 0.0, stamp_ns=0)], {1: SIG}, POSE)
    t = 0
    for k in range(1, 17):
        t = k * 100 * MS
        tl.update(t, [track(1, 2.0, 0.0, stamp_ns=t), track(2, 2.25, 0.1, stamp_ns=t)], {1: SIG, 2: SIG}, POSE)
    return tl, t


def test_the_targets_own_fragment_stops_being_a_crosser_once_held():
    """The arm starts a crossing watch at first; once it has been beside the target 1 s, learning resumes."""
    stub = StubVerifier(ready=True, accept=True)
    tl, _ = _worker_with_an_arm(stub)
    assert tl.status == "locked" and not tl.watching
    assert len(stub.learned) >= 5  # learnt again from the watch's end on


def test_a_jumped_target_beside_its_own_fragment_is_re_identified_by_the_verifier():
    """After a jump the candidate has its arm 0.25 m away: still clear of other people, so the verifier decides.

    Without the fragment rule the lock waited for a clear candidate until it gave up (orchard-follow 1.0 m/s seed 2)."""
    stub = StubVerifier(ready=True, accept=True)
    tl, t0 = _worker_with_an_arm(stub)
    out = []
    for k in range(1, 5):
        t = t0 + k * 100 * MS
        out.append(tl.update(t, [track(1, 2.0, 1.0, stamp_ns=t), track(2, 2.25, 1.1, stamp_ns=t)],
                             {1: SIG, 2: SIG}, POSE))
    assert out[0].status == "verifying" and out[0].trigger == "jump"
    assert out[-1].status == "locked" and out[-1].target.id == 1 and stub.calls


def test_a_fragment_does_not_make_the_candidate_alone_for_position_acceptance():
    """The verifier rejects (distance 8 ≤ veto 9): 'where the target should be' needs the candidate alone or near;
    1.0 m from the prediction with its fragment beside it, it is neither, so it is rejected, not accepted by position."""
    stub = StubVerifier(ready=True, accept=True, distance=8.0)
    tl, t0 = _worker_with_an_arm(stub)
    assert tl.target_id == 1
    stub.accept = False  # from the jump on, the signature does not match
    out = []
    for k in range(1, 4):
        t = t0 + k * 100 * MS
        out.append(tl.update(t, [track(1, 2.0, 1.0, stamp_ns=t), track(2, 2.25, 1.1, stamp_ns=t)],
                             {1: SIG, 2: SIG}, POSE))
    assert out[0].status == "verifying"
    assert out[2].status == "lost" and "track 1 is not the target" in out[2].events[-1]


def test_a_person_walking_past_the_candidate_still_blocks():
    """A person walking past the jumped target at 0.4 m/s, within 0.8 m of it for 4 s: no decision meanwhile."""
    stub = StubVerifier(ready=True, accept=True)
    tl = TargetLock(TARGET, stub, VERIFIER)
    for k in range(16):
        t = k * 100 * MS
        tl.update(t, [track(1, 2.0, 0.0, stamp_ns=t), track(3, 0.0, 1.2, 0.4, stamp_ns=t)], {1: SIG}, POSE)
    statuses = []
    for k in range(16, 56):
        t = k * 100 * MS
        x = 0.0 + 0.04 * (k - 16) + 1.2  # from 1.2 m to 2.8 m: within 0.8 m of (2, 1) from 1.2 to 2.8
        statuses.append(tl.update(t, [track(1, 2.0, 1.0, stamp_ns=t), track(3, x, 1.1, 0.4, stamp_ns=t)],
                                  {1: SIG, 3: SIG}, POSE).status)
    # never decided while the passer is within 0.8 m (to x = 2.8 m, frame 38): verifying until max_wait_s, then lost
    assert statuses[:30] == ["verifying"] * 30 and "locked" not in statuses[:38] and statuses[31] == "lost"
