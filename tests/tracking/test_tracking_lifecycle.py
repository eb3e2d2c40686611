"""Track lifecycle: M-of-N confirmation, hopeless tentative tracks, coasting, deletion in seconds, ids."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from pomona.tracking import Tracker, TrackerConfig, TrackStatus
from pomona.tracking.lifecycle import LifecycleRules
from pomona.tracking.table import TrackTable

S = 1_000_000_000


def _table_with_one_track() -> TrackTable:
    t = TrackTable(4)
    t.append(np.zeros((1, 4)), np.eye(4)[None], np.array([1]), 0, np.ones(1), int(TrackStatus.TENTATIVE))
    return t


def _run(pattern: str, rules: LifecycleRules = LifecycleRules(3, 5, 2.0), dt_ns: int = S // 10) -> list[str]:
    """Statuses after each scan following the birth; pattern: 'h' hit, 'm' miss. 'deleted' ends it."""
    t = _table_with_one_track()
    out = []
    for k, c in enumerate(pattern, start=1):
        keep = rules.step(t, np.array([c == "h"]), k * dt_ns)
        t.keep(keep)
        if not len(t):
            out.append("deleted")
            break
        out.append(TrackStatus(int(t.status[0])).label)
    return out


@pytest.mark.parametrize(
    "pattern, expected",
    [
        ("hh", ["tentative", "confirmed"]),  # birth + 2 hits = 3 of 3 scans
        ("mhmh", ["tentative", "tentative", "tentative", "confirmed"]),  # 3 hits in 5 scans
        ("mmhh", ["tentative", "tentative", "tentative", "confirmed"]),
        ("mmm", ["tentative", "tentative", "deleted"]),  # 1 hit + 1 scan left < 3
        ("hmmm", ["tentative", "tentative", "tentative", "deleted"]),  # 2 hits, no scan left
    ],
)
def test_m_of_n_confirmation(pattern, expected):
    assert _run(pattern) == expected


def test_confirmed_track_coasts_then_recovers():
    assert _run("hhmmh") == ["tentative", "confirmed", "coasting", "coasting", "confirmed"]


def test_one_of_one_confirms_at_birth():
    rules = LifecycleRules(1, 1, 1.0)
    assert rules.birth_status() == TrackStatus.CONFIRMED
    assert LifecycleRules(3, 5).birth_status() == TrackStatus.TENTATIVE
    with pytest.raises(ValueError):
        LifecycleRules(4, 3)


@pytest.mark.parametrize("hz", [10, 15, 40])
def test_deletion_after_coast_time_in_seconds_at_any_scan_rate(hz):
    """Confirmed at 3 hits, then no detections: deleted at the first scan more than 2 s after the last hit."""
    dt = S // hz
    t = _table_with_one_track()
    rules = LifecycleRules(3, 5, 2.0, "fixed")
    k, last_hit = 0, None
    while len(t):
        k += 1
        hit = k <= 2
        if hit:
            last_hit = k * dt
        t.keep(rules.step(t, np.array([hit]), k * dt))
    deleted_at = k * dt
    assert 2 * S < deleted_at - last_hit <= 2 * S + dt


def test_tracker_deletes_after_coast_time_and_keeps_through_shorter_gaps():
    tr = Tracker(TrackerConfig(max_coast_s=1.0, coast_limit="fixed"))
    dt = S // 20
    for k in range(5):
        tr.update(k * dt, [[1.0, 1.0]])
    assert [t.status for t in tr.tracks] == [TrackStatus.CONFIRMED]
    for k in range(5, 25):  # 1.0 s without detections: still coasting at exactly 1.0 s
        out = tr.update(k * dt, np.zeros((0, 2)))
    assert [(t.id, t.status, t.time_since_update_s) for t in out] == [(1, TrackStatus.COASTING, pytest.approx(1.0))]
    assert tr.update(25 * dt, np.zeros((0, 2))) == []
    assert tr.stats.deletions == 1


def test_ids_are_never_reused_after_deletion_or_reset():
    tr = Tracker(TrackerConfig(confirm_hits=1, confirm_window=1, max_coast_s=0.2))
    seen = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in range(60):
            if k == 30:
                tr.reset("test")
            pts = [[0.0, 0.0], [5.0, 5.0]] if (k // 10) % 2 == 0 else np.zeros((0, 2))
            seen.append([t.id for t in tr.update(k * S // 10, pts)])
    firsts = {}
    for k, ids in enumerate(seen):
        for i in ids:
            firsts.setdefault(i, k)
    # every id, once gone, never returns; ids are handed out in increasing order
    for i, first in firsts.items():
        present = [i in ids for ids in seen[first:]]
        assert present == sorted(present, reverse=True)
    assert sorted(firsts) == list(range(1, len(firsts) + 1))
    assert len(firsts) == 6  # 2 ids per burst of detections × 3 bursts
    assert tr.next_id == 7


@pytest.mark.parametrize("hz", [10, 40])
def test_age_limited_coast(hz):
    """coast_limit="age": a young confirmed track coasts only as long as it had lived; an old one the full max_coast_s."""
    dt = S // hz
    for hits, expect_s in ((3, 2 / hz), (5 * hz, 2.0)):
        t = _table_with_one_track()
        rules = LifecycleRules(3, 5, 2.0, "age")
        k, last_hit = 0, None
        while len(t):
            k += 1
            hit = k <= hits
            if hit:
                last_hit = k * dt
            t.keep(rules.step(t, np.array([hit]), k * dt))
        lived = hits * dt  # born at stamp 0, last hit at hits · dt
        assert min(lived, 2 * S) < k * dt - last_hit <= min(lived, 2 * S) + dt, (hits, expect_s)
    with pytest.raises(ValueError, match="coast_limit"):
        LifecycleRules(3, 5, 2.0, "never")
