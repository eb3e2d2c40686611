"""Property test: any sequence of detections and stamps never crashes the tracker and ids stay unique."""

from __future__ import annotations

import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pomona.tracking import Tracker, TrackerConfig

S = 1_000_000_000

coords = st.one_of(
    st.floats(-20, 20, allow_nan=False),
    st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 1e6, -1e300]),
)
steps = st.one_of(
    st.integers(-2 * S, 7 * S),
    st.sampled_from([0, 1, -1, S // 15, S // 40, 3600 * S, -3600 * S]),
)
scan = st.tuples(
    steps,
    st.integers(0, 8).flatmap(lambda n: arrays(np.float64, (n, 2), elements=coords)),
    st.booleans(),
)
config = st.builds(
    TrackerConfig,
    motion_model=st.sampled_from(["cv", "ct"]),
    repeated_stamp=st.sampled_from(["skip", "update"]),
    confirm_hits=st.integers(1, 3),
    max_coast_s=st.floats(0.0, 3.0),
    birth_exclusion=st.sampled_from([0.0, 0.4]),
    report_tentative=st.just(True),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(config, st.integers(0, 2**62), st.lists(scan, max_size=40))
def test_random_sequences_never_crash_and_ids_are_unique(cfg, t0, scans):
    tr = Tracker(cfg)
    stamp, gone, highest = t0, set(), 0
    prev: set[int] = set()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for dt, dets, with_scores in scans:
            stamp = min(max(stamp + dt, -(2**62)), 2**62)
            scores = np.linspace(0.0, 1.0, len(dets)) if with_scores else None
            out = tr.update(stamp, dets, scores)
            ids = [t.id for t in out]
            assert ids == sorted(set(ids))  # unique, increasing
            now = set(ids)
            gone |= prev - now
            assert not (now & gone), "a deleted id came back"
            new = now - prev
            assert all(i > highest for i in new), "a new track got an old id"
            highest = max([highest, *now])
            prev = now
            for t in out:
                assert t.state.shape == (tr.model.dim,) and t.hits >= 1
    stats = tr.stats
    assert stats.scans == len(scans)
    assert stats.processed + stats.skipped_repeated + stats.skipped_out_of_order == stats.scans
    assert stats.births == tr.next_id - 1
