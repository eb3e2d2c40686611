"""TargetLock: acquisition, keeping the lock, loss, re-identification triggers and verdicts, tracker reset."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.follow.config import TargetConfig
from pomona.follow.target import CROSSING_DISTANCE, TargetLock
from tests.follow.synthetic import TARGET, VERIFIER, StubVerifier, track

MS = 1_000_000
POSE = np.zeros(3)
SIG = np.array([0.4, 0.15, 100.0])


def locked_on_one(verifier=None, cfg: TargetConfig | None = None, vx: float = 0.0) -> TargetLock:
    """A lock that acquired track 1 at (2, 0) at t = 0."""
    tl = TargetLock(cfg or TARGET, verifier, VERIFIER)
    st = tl.update(0, [track(1, 2.0, 0.0, vx)], {}, POSE)
    assert st.status == "locked" and st.target.id == 1
    return tl


# ---------------------------------------------------------------- acquisition
def test_locks_on_the_nearest_confirmed_track_ahead_within_range():
    """Of tracks behind, too far, too near, too few hits, coasting and too far sideways, the nearest valid one is locked."""
    tracks = [
        track(1, 2.5, 0.0),
        track(2, 1.5, 0.3),  # 1.53 m at 11°: the pick
        track(3, -1.5, 0.0),  # behind
        track(4, 4.0, 0.0),  # beyond 3 m
        track(5, 1.2, 0.0, hits=3),  # fewer than 5 hits
        track(6, 1.1, 0.0, misses=1),  # not updated this scan
        track(7, 0.8, 1.3),  # 58° off the axis (> 45°)
        track(8, 0.5, 0.0),  # nearer than 1 m
    ]
    st = TargetLock(TARGET, None, VERIFIER).update(0, tracks, {}, POSE)
    assert st.status == "locked" and st.target.id == 2
    assert st.events == ["locked on track 2"]
    st = TargetLock(TARGET, None, VERIFIER).update(0, [t for t in tracks if t.id != 2], {}, POSE)
    assert st.target.id == 1


def test_does_not_lock_on_a_track_behind_or_at_four_metres():
    """Only a person behind (−2, 0) and one at 4 m: nothing is locked."""
    tl = TargetLock(TARGET, None, VERIFIER)
    st = tl.update(0, [track(1, -2.0, 0.0), track(2, 4.0, 0.0)], {}, POSE)
    assert st.status == "none" and st.target is None and st.events == []
    assert tl.target_id is None


def test_acquisition_range_is_inclusive():
    """Tracks exactly at 1.0 m and 3.0 m are within the 1–3 m range."""
    assert TargetLock(TARGET, None, VERIFIER).update(0, [track(1, 3.0, 0.0)], {}, POSE).status == "locked"
    assert TargetLock(TARGET, None, VERIFIER).update(0, [track(1, 1.0, 0.0)], {}, POSE).status == "locked"


def test_ahead_is_relative_to_the_laser_pose():
    """A laser at (5, 5) facing −x: (3, 5) is 2 m ahead and locked; (7, 5) is behind."""
    pose = np.array([5.0, 5.0, np.pi])
    assert TargetLock(TARGET, None, VERIFIER).update(0, [track(1, 7.0, 5.0)], {}, pose).status == "none"
    st = TargetLock(TARGET, None, VERIFIER).update(0, [track(1, 7.0, 5.0), track(2, 3.0, 5.0)], {}, pose)
    assert st.target.id == 2


def test_target_id_locks_on_that_track_only():
    """With target_id = 4 the lock takes track 4 (even at 4 m) and nothing while it is absent."""
    tl = TargetLock(TARGET.model_copy(update={"target_id": 4}), None, VERIFIER)
    assert tl.update(0, [track(1, 2.0, 0.0)], {}, POSE).status == "none"
    st = tl.update(100 * MS, [track(1, 2.0, 0.0), track(4, 4.0, 0.0)], {}, POSE)
    assert st.status == "locked" and st.target.id == 4


def test_a_new_lock_resets_the_verifier():
    """Locking on a target starts the verifier afresh."""
    stub = StubVerifier()
    locked_on_one(stub)
    assert stub.resets == 1


# ---------------------------------------------------------------- keeping the lock
def test_locked_target_teaches_the_verifier():
    """Each scan the target is updated, its signature is learned; a scan without one teaches nothing."""
    stub = StubVerifier()
    tl = locked_on_one(stub)
    tl.update(100 * MS, [track(1, 2.0, 0.0, stamp_ns=100 * MS)], {1: SIG}, POSE)
    tl.update(200 * MS, [track(1, 2.0, 0.0, stamp_ns=200 * MS)], {}, POSE)
    tl.update(300 * MS, [track(1, 2.0, 0.0, stamp_ns=300 * MS)], {1: SIG * 2}, POSE)
    assert len(stub.learned) == 2
    np.testing.assert_allclose(stub.learned[1], SIG * 2)


def test_coasting_target_is_lost_after_lost_after_s():
    """Target track not updated since 0 s: still locked at 0.5 s, lost at 0.7 s (> 0.6 s)."""
    tl = locked_on_one()
    st = tl.update(500 * MS, [track(1, 2.0, 0.0, misses=5, stamp_ns=500 * MS, last_update_ns=0)], {}, POSE)
    assert st.status == "locked"
    st = tl.update(700 * MS, [track(1, 2.0, 0.0, misses=7, stamp_ns=700 * MS, last_update_ns=0)], {}, POSE)
    assert st.status == "lost" and st.target is None
    assert st.trigger == "disappeared"
    assert st.events == ["target lost: target track 1 not seen for 0.70 s"]


def test_deleted_target_track_is_lost_at_once():
    """The target's track missing from the list: lost in that scan."""
    tl = locked_on_one()
    st = tl.update(100 * MS, [], {}, POSE)
    assert st.status == "lost" and st.events == ["target lost: target track 1 deleted"]


def test_lost_target_never_switches_silently_to_another_track():
    """Target gone, another person where it was: locked only after 3 scans of verification, with a logged reason."""
    tl = locked_on_one()  # a real LidarVerifier that has learned nothing
    out = [tl.update(k * 100 * MS, [track(2, 2.3, 0.0, stamp_ns=k * 100 * MS)], {2: SIG}, POSE) for k in range(1, 5)]
    assert [s.status for s in out] == ["verifying", "verifying", "locked", "locked"]
    assert all(s.target is None for s in out[:2])
    assert out[2].events == ["re-identified track 2 (verifier not ready; where the target should be)"]
    assert tl.target_id == 2


def test_a_doubtful_track_where_the_target_was_is_rejected_without_a_verifier():
    """The same, but the track's score is 0.5 < position_min_score 0.7: rejected, the lock stays lost on track 1."""
    tl = locked_on_one()
    statuses = [tl.update(k * 100 * MS, [track(2, 2.3, 0.0, stamp_ns=k * 100 * MS, score=0.5)], {2: SIG}, POSE).status
                for k in range(1, 21)]
    assert "locked" not in statuses
    assert statuses[:4] == ["verifying", "verifying", "lost", "lost"]  # 3 samples, then rejected for 2 s
    assert tl.target_id == 1 and 2 in tl.rejected


def test_a_ready_verifier_vetoes_a_track_where_the_target_was():
    """Verifier ready: a candidate where the target should be but with distance 9.5 > 2 × 4.5 is rejected."""
    tl = locked_on_one(StubVerifier(ready=True, accept=False, distance=9.5))
    statuses = [tl.update(k * 100 * MS, [track(2, 2.3, 0.0, stamp_ns=k * 100 * MS)], {2: SIG}, POSE).status
                for k in range(1, 5)]
    assert statuses == ["verifying", "verifying", "lost", "lost"]


def test_a_ready_verifier_is_overruled_by_position_within_the_veto():
    """Verifier ready and rejecting at distance 8 ≤ 2 × 4.5: the track where the target should be is accepted."""
    tl = locked_on_one(StubVerifier(ready=True, accept=False, distance=8.0))
    out = [tl.update(k * 100 * MS, [track(2, 2.3, 0.0, stamp_ns=k * 100 * MS)], {2: SIG}, POSE) for k in range(1, 4)]
    assert out[-1].status == "locked" and "where the target should be; distance 8.00" in out[-1].events[0]


def test_a_coasting_target_next_to_another_person_offers_no_candidate():
    """Lost target still coasting at (2, 0), another person 0.3 m away: not clear, no verification starts."""
    tl = locked_on_one()
    for k in range(7, 15):
        t = k * 100 * MS
        st = tl.update(t, [track(1, 2.0, 0.0, misses=k, stamp_ns=t, last_update_ns=0), track(2, 2.3, 0.0, stamp_ns=t)],
                       {2: SIG}, POSE)
        assert st.status == "lost"


# ---------------------------------------------------------------- reappearance
def _reappear(stub: StubVerifier) -> tuple[TargetLock, list]:
    """Target 1 at (2, 0) seen at 0 and 0.1 s, deleted at 0.2 s; track 2 at (2.5, 0) from 0.2 s to 0.4 s."""
    tl = locked_on_one(stub)
    tl.update(100 * MS, [track(1, 2.0, 0.0, stamp_ns=100 * MS)], {1: SIG}, POSE)
    out = [tl.update(t * MS, [track(2, 2.5, 0.0, stamp_ns=t * MS)], {2: SIG}, POSE) for t in (200, 300, 400)]
    return tl, out


def test_reappeared_candidate_is_verified_then_locked_when_accepted():
    """A clear candidate 0.5 m from the last position: verifying for 2 scans, then locked on it when accepted."""
    stub = StubVerifier(ready=True, accept=True)
    tl, out = _reappear(stub)
    assert [s.status for s in out] == ["verifying", "verifying", "locked"]
    assert out[0].trigger == "reappeared" and out[0].candidate.id == 2
    assert "target lost: target track 1 deleted" in out[0].events
    assert out[2].target.id == 2 and tl.target_id == 2
    assert out[2].events == ["re-identified track 2 (distance 1.00)"]
    (sigs, factor), = stub.calls
    assert len(sigs) == 3 and factor == 1.0  # another track: not lenient


def test_reappeared_candidate_rejected_stays_lost_and_is_not_offered_again_for_2_s():
    """A rejected candidate leaves the lock lost; it is offered again only 2 s after the rejection."""
    stub = StubVerifier(ready=True, accept=False, distance=9.5)  # beyond the position veto 2 × 4.5
    tl, out = _reappear(stub)
    assert [s.status for s in out] == ["verifying", "verifying", "lost"]
    assert out[2].events == ["target lost: track 2 is not the target (distance 9.50)"]
    assert tl.target_id == 1
    st = tl.update(500 * MS, [track(2, 2.5, 0.0, stamp_ns=500 * MS)], {2: SIG}, POSE)
    assert st.status == "lost"
    st = tl.update(2300 * MS, [track(2, 2.5, 0.0, stamp_ns=2300 * MS)], {2: SIG}, POSE)
    assert st.status == "lost"  # 1.9 s after the rejection
    st = tl.update(2400 * MS, [track(2, 2.5, 0.0, stamp_ns=2400 * MS)], {2: SIG}, POSE)
    assert st.status == "verifying"  # 2.0 s


def test_a_rejected_static_track_is_not_offered_again_while_it_stays_put():
    """A track that has not moved 0.5 m in 6 s (a trunk taken for a torso) stays rejected until it moves."""
    stub = StubVerifier(ready=True, accept=False, distance=9.5)
    tl, out = _reappear(stub)
    assert out[-1].status == "lost"
    statuses = [tl.update(t * MS, [track(2, 2.5, 0.0, stamp_ns=t * MS)], {2: SIG}, POSE).status
                for t in range(500, 9001, 100)]
    assert "verifying" in statuses[:25]  # offered again after 2 s, while not yet static (< 6 s old)
    assert statuses[-15:] == ["lost"] * 15  # static from 6.2 s on: never offered again
    st = tl.update(9100 * MS, [track(2, 3.2, 0.0, stamp_ns=9100 * MS)], {2: SIG}, POSE)
    assert st.status == "verifying"  # it moved 0.7 m: a person after all, worth a look


def test_candidate_far_from_the_prediction_is_not_considered():
    """A person 1.5 m from the lost target's position 0.1 s later (radius 1.0 + 1.5·0.1 = 1.15 m) is no candidate."""
    tl = locked_on_one(StubVerifier())
    st = tl.update(100 * MS, [track(2, 3.5, 0.0, stamp_ns=100 * MS)], {2: SIG}, POSE)
    assert st.status == "lost"
    st = tl.update(200 * MS, [track(2, 3.1, 0.0, stamp_ns=200 * MS)], {2: SIG}, POSE)
    assert st.status == "verifying"  # 1.1 m ≤ 1.0 + 1.5·0.2 = 1.3 m


def test_verification_times_out_without_signatures():
    """A candidate that never yields a signature is given up after max_wait_s = 3 s."""
    tl = locked_on_one(StubVerifier())
    statuses = [tl.update(t * MS, [track(2, 2.5, 0.0, stamp_ns=t * MS)], {}, POSE).status
                for t in range(100, 3201, 100)]
    assert statuses[:-1] == ["verifying"] * 31  # up to 3.1 s: 3.0 s after the start at 0.1 s
    assert statuses[-1] == "lost"  # 3.2 s − 0.1 s > 3 s
    assert tl.target_id == 1


# ---------------------------------------------------------------- jump
def test_jump_starts_a_verification():
    """The target 0.7 m (> 0.6 m) from where it should be: verifying with trigger 'jump'; 0.5 m is no jump."""
    tl = locked_on_one(StubVerifier())
    assert tl.update(100 * MS, [track(1, 2.5, 0.0, stamp_ns=100 * MS)], {}, POSE).status == "locked"
    tl = locked_on_one(StubVerifier())
    st = tl.update(100 * MS, [track(1, 2.7, 0.0, stamp_ns=100 * MS)], {}, POSE)
    assert st.status == "verifying" and st.trigger == "jump"
    assert st.events == ["re-identification (jump): target jumped 0.70 m"]


def test_jump_is_measured_from_the_predicted_position():
    """Locked moving at 1 m/s: 0.8 m in 0.5 s is 0.3 m from the prediction (no jump); standing still it is a jump."""
    tl = locked_on_one(vx=1.0)
    assert tl.update(500 * MS, [track(1, 2.8, 0.0, 1.0, stamp_ns=500 * MS)], {}, POSE).status == "locked"
    tl = locked_on_one(vx=0.0)
    assert tl.update(500 * MS, [track(1, 2.8, 0.0, stamp_ns=500 * MS)], {}, POSE).status == "verifying"


def test_jumped_own_track_is_relocked_leniently_when_accepted():
    """After a jump the target's own track is verified with same_track_factor 2 and relocked when accepted."""
    stub = StubVerifier(ready=True, accept=True)
    tl = locked_on_one(stub)
    out = [tl.update(t * MS, [track(1, 2.7, 0.0, stamp_ns=t * MS)], {1: SIG}, POSE).status for t in (100, 200, 300)]
    assert out == ["verifying", "verifying", "locked"]
    assert stub.calls[0][1] == 2.0
    assert tl.target_id == 1


def test_jumped_own_track_continues_when_the_verifier_is_not_ready():
    """With too little learned, only the target's own track may continue: relocked with that reason."""
    tl = locked_on_one()  # LidarVerifier with nothing learned
    sts = [tl.update(t * MS, [track(1, 2.7, 0.0, stamp_ns=t * MS)], {1: SIG}, POSE) for t in (100, 200, 300)]
    assert [s.status for s in sts] == ["verifying", "verifying", "locked"]
    assert sts[-1].events == ["re-identified track 1 (verifier not ready; same track)"]


# ---------------------------------------------------------------- crossing
def _crossing(stub: StubVerifier) -> tuple[TargetLock, list]:
    """Track 2 passes 0.5 m from the target at 0.1 s, is 1.5 m away from 0.2 s; target signatures from 0.2 s."""
    tl = locked_on_one(stub)
    out = [tl.update(100 * MS, [track(1, 2.0, 0.0, stamp_ns=100 * MS), track(2, 2.5, 0.0, stamp_ns=100 * MS)],
                     {1: SIG, 2: SIG}, POSE)]
    for t in (200, 300, 400):
        out.append(tl.update(t * MS, [track(1, 2.0, 0.0, stamp_ns=t * MS), track(2, 3.5, 0.0, stamp_ns=t * MS)],
                             {1: SIG, 2: SIG}, POSE))
    return tl, out


def test_crossing_pauses_learning_and_checks_the_target_afterwards():
    """Someone within 0.8 m: no learning; 3 signatures after they part are verified leniently (factor 2); accepted → locked."""
    assert CROSSING_DISTANCE == 0.8
    stub = StubVerifier(ready=True, accept=True)
    tl, out = _crossing(stub)
    assert out[0].events == ["crossing: another person within 0.8 m of the target; watching"]
    assert [s.status for s in out] == ["locked"] * 4
    (sigs, factor), = stub.calls
    assert len(sigs) == 3 and factor == 2.0
    assert len(stub.learned) == 3  # accepted: the three watched signatures were the target's
    tl.update(500 * MS, [track(1, 2.0, 0.0, stamp_ns=500 * MS)], {1: SIG}, POSE)
    assert len(stub.learned) == 4  # learning resumes


def test_crossing_mismatch_starts_a_verification():
    """The target track no longer looks like the target after a crossing: verifying (trigger 'crossing'), track rejected."""
    stub = StubVerifier(ready=True, accept=False, distance=12.0)
    tl, out = _crossing(stub)
    assert [s.status for s in out] == ["locked", "locked", "locked", "verifying"]
    assert out[-1].trigger == "crossing"
    assert 1 in tl.rejected
    assert out[-1].events[0].startswith("re-identification (crossing): after a crossing track 1 no longer looks")


# ---------------------------------------------------------------- tracker reset
@pytest.mark.parametrize("before", ["locked", "verifying"])
def test_tracker_reset_makes_the_target_lost(before):
    """A clock jump resetting the tracker turns a locked or verifying target into lost and clears the rejections."""
    tl = locked_on_one(StubVerifier())
    if before == "verifying":
        tl.update(100 * MS, [track(1, 2.7, 0.0, stamp_ns=100 * MS)], {}, POSE)
    assert tl.status == before
    tl.rejected[9] = 0
    assert tl.tracker_reset(200 * MS) == ["target lost: tracker reset"]
    assert tl.status == "lost" and tl.rejected == {}
    assert tl.target_id == 1  # the target is remembered, to be re-identified


def test_tracker_reset_without_a_target_changes_nothing():
    """No lock: a tracker reset reports nothing and the lock stays 'none' (free to acquire)."""
    tl = TargetLock(TARGET, None, VERIFIER)
    assert tl.tracker_reset(0) == []
    assert tl.status == "none"
    assert tl.update(100 * MS, [track(5, 2.0, 0.0)], {}, POSE).status == "locked"


def test_reset_all_forgets_the_target():
    """reset_all returns the lock to 'none' with no target."""
    tl = locked_on_one()
    tl.reset_all()
    assert tl.status == "none" and tl.target_id is None and tl.predicted(0) is None


def test_a_jump_during_a_crossing_searches_along_the_course_before_it():
    """Target walking +x at 1 m/s; during a crossing its track jumps 1.2 m sideways (the tracker gave it to the other
    person): verifying, and the search follows the pre-crossing course for up to 3 s, not 1 s."""
    tl = locked_on_one(StubVerifier(ready=True, accept=True))
    tl.update(100 * MS, [track(1, 2.1, 0.0, 1.0, 0.0, stamp_ns=100 * MS)], {1: SIG}, POSE)
    tl.update(200 * MS, [track(1, 2.2, 0.0, 1.0, 0.0, stamp_ns=200 * MS), track(2, 2.5, 0.3, stamp_ns=200 * MS)],
              {1: SIG, 2: SIG}, POSE)  # crossing (0.42 m apart): watching; the course is the one of 0.1 s
    st = tl.update(300 * MS, [track(1, 2.3, 1.2, stamp_ns=300 * MS), track(2, 2.5, 0.3, stamp_ns=300 * MS)],
                   {1: SIG, 2: SIG}, POSE)
    assert st.status == "verifying" and st.trigger == "crossing"
    np.testing.assert_allclose(tl.predicted(2_200 * MS), [2.1 + 2.1, 0.0])  # 2.1 s along the course (1 s: 3.1)
