"""Following metrics (seed 001 CT/CL/WT/WL, Table 5) against hand-computed sequences and numpy."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pomona.metrics.following import (
    CL,
    CT,
    FOLLOW_STATES,
    WL,
    WT,
    classify_frames,
    distance_stats,
    score_following,
)

NAN = math.nan


def ten_frames():
    """Target walks along x; one distractor 2 m to its left. Expected states in the comments."""
    target = np.array([[i, 0.0] for i in range(10)])
    target[9] = NAN  # the target has left the world
    others = [np.array([[i, 2.0]]) for i in range(10)]
    out = np.array([
        [0.1, 0.0],  # 0 CT, error 0.1
        [1.0, 0.2],  # 1 CT, error 0.2
        [NAN, NAN],  # 2 WL (visible, nothing reported)
        [NAN, NAN],  # 3 CL (occluded, nothing reported)
        [4.3, 0.0],  # 4 CT while occluded (coasting correctly): not in the rate or the error
        [5.0, 2.0],  # 5 WT: on the distractor
        [6.0, 2.1],  # 6 WT: on the distractor
        [7.0, 1.0],  # 7 WT: 1 m from both, nobody within the gate
        [8.0, 0.4],  # 8 CT, error 0.4
        [NAN, NAN],  # 9 CL (target absent)
    ])
    visible = np.array([1, 1, 1, 0, 0, 1, 1, 1, 1, 0], dtype=bool)
    return out, target, visible, others


def test_ten_frame_sequence_by_hand():
    out, target, visible, others = ten_frames()
    codes = classify_frames(out, target, visible, others)
    assert codes.dtype == np.int8
    assert [FOLLOW_STATES[c] for c in codes] == ["ct", "ct", "wl", "cl", "ct", "wt", "wt", "wt", "ct", "cl"]
    s = score_following(out, target, visible, others)
    assert (s.frames, s.visible_frames) == (10, 7)
    assert (s.n_ct, s.n_cl, s.n_wt, s.n_wl) == (4, 2, 3, 1)
    assert (s.ct, s.cl, s.wt, s.wl) == pytest.approx((0.4, 0.2, 0.3, 0.1))
    assert s.correct_tracking_rate == pytest.approx(3 / 7)  # frames 0, 1, 8 of the 7 visible ones
    assert s.loc_error_frames == 3
    assert s.loc_error_mean == pytest.approx(0.7 / 3)
    assert s.loc_error_max == pytest.approx(0.4)
    assert s.loc_error_std == pytest.approx(math.sqrt(0.14) / 3)  # population std of 0.1, 0.2, 0.4
    assert s.loc_error_p95 == pytest.approx(0.38)  # 0.2 + 0.9 * (0.4 - 0.2)
    assert s.longest_wt_run_frames == 3
    d = s.to_dict()
    assert d["n_ct"] == 4 and d["correct_tracking_rate"] == pytest.approx(3 / 7)
    json.dumps(d, allow_nan=False)


def test_swap_onto_distractor_is_wrong_tracking():
    # the distractor passes 0.4 m from the target; the output drifts onto it and stays there
    target = np.zeros((6, 2))
    dist = np.array([[0.4, 0.0]] * 6)
    out = np.array([[0.05, 0], [0.1, 0], [0.3, 0], [0.35, 0], [0.4, 0], [0.4, 0]])
    codes = classify_frames(out, target, np.ones(6, bool), list(dist[:, None, :]))
    # frame 2: the target is within the gate (0.3 m) but the distractor is nearer (0.1 m)
    assert codes.tolist() == [CT, CT, WT, WT, WT, WT]
    s = score_following(out, target, np.ones(6, bool), list(dist[:, None, :]))
    assert s.longest_wt_run_frames == 4 and s.correct_tracking_rate == pytest.approx(2 / 6)


def test_occluded_but_correctly_coasting_is_ct():
    target = np.array([[3.0, 1.0], [3.1, 1.0]])
    out = np.array([[3.1, 1.1], [3.1, 1.0]])
    s = score_following(out, target, np.zeros(2, bool), [np.empty((0, 2)), np.array([[5.0, 5.0]])])
    assert (s.n_ct, s.ct, s.visible_frames) == (2, 1.0, 0)
    assert math.isnan(s.correct_tracking_rate) and math.isnan(s.loc_error_mean)  # no visible frames
    d = s.to_dict()
    assert d["correct_tracking_rate"] is None and d["loc_error_p95"] is None
    json.dumps(d, allow_nan=False)


def test_gate_boundary_and_ties_go_to_the_target():
    target = np.zeros((3, 2))
    out = np.array([[0.5, 0.0], [0.25, 0.0], [0.6, 0.0]])
    others = [np.empty((0, 2)), np.array([[0.5, 0.0]]), np.empty((0, 2))]
    assert classify_frames(out, target, np.ones(3, bool), others).tolist() == [CT, CT, WT]
    assert classify_frames(out, target, np.ones(3, bool), others, gate=0.7).tolist() == [CT, CT, CT]


def test_nan_handling():
    target = np.array([[0.0, 0.0], [NAN, NAN], [1.0, 1.0], [2.0, 2.0]])
    out = np.array([[0.0, 0.1], [0.0, 0.0], [NAN, 1.0], [2.0, 2.0]])
    visible = np.array([True, False, True, True])
    others = [np.array([[NAN, NAN], [0.0, 0.3]]), np.array([[NAN, 0.0]]), np.empty((0, 2)),
              np.array([[2.0, 2.1], [NAN, NAN]])]
    codes = classify_frames(out, target, visible, others)
    # 0: NaN other ignored, target nearer than the real other; 1: target absent, output on nobody;
    # 2: a half-NaN output row is "no output"; 3: target beats the other at 0.1 m
    assert codes.tolist() == [CT, WT, WL, CT]
    assert classify_frames(out, target, visible, None).tolist() == [CT, WT, WL, CT]
    with pytest.raises(ValueError, match="target_visible"):
        classify_frames(out, target, np.ones(4, bool), others)  # visible where the target is NaN


def test_loc_error_p95_matches_numpy():
    rng = np.random.default_rng(0)
    target = rng.uniform(-5, 5, (200, 2))
    out = target + rng.normal(0, 0.05, (200, 2))
    s = score_following(out, target, np.ones(200, bool), [np.empty((0, 2))] * 200, gate=10.0)
    e = np.hypot(*(out - target).T)
    assert s.n_ct == 200 and s.correct_tracking_rate == 1.0
    assert s.loc_error_p95 == pytest.approx(np.percentile(e, 95))
    assert s.loc_error_std == pytest.approx(np.std(e)) and s.loc_error_max == pytest.approx(e.max())


def test_distance_stats_against_numpy():
    rng = np.random.default_rng(1)
    d = rng.uniform(0.5, 6.0, 101)
    with_nan = np.r_[d[:50], NAN, d[50:], NAN]
    got = distance_stats(with_nan)
    want = {"mean": d.mean(), "std": d.std(), "min": d.min(), "max": d.max(),
            "p5": np.percentile(d, 5), "p50": np.median(d), "p95": np.percentile(d, 95)}
    assert got.keys() == want.keys()
    for k in want:
        assert got[k] == pytest.approx(want[k]) and type(got[k]) is float
    assert distance_stats(np.array([2.0, 4.0])) == pytest.approx(
        {"mean": 3.0, "std": 1.0, "min": 2.0, "max": 4.0, "p5": 2.1, "p50": 3.0, "p95": 3.9})


def test_empty_input():
    s = score_following(np.empty((0, 2)), np.empty((0, 2)), np.empty(0, bool), [])
    assert classify_frames([], [], [], []).shape == (0,)
    assert (s.frames, s.visible_frames, s.n_ct, s.longest_wt_run_frames) == (0, 0, 0, 0)
    d = s.to_dict()
    assert d["ct"] is None and d["correct_tracking_rate"] is None and d["loc_error_mean"] is None
    json.dumps(d, allow_nan=False)
    assert distance_stats([]) == dict.fromkeys(("mean", "std", "min", "max", "p5", "p50", "p95"))
    assert all(v is None for v in distance_stats([NAN, NAN]).values())


@pytest.mark.parametrize("kwargs, match", [
    ({"output_xy": np.zeros((3, 3))}, "output_xy"),
    ({"target_xy": np.zeros((2, 2))}, "target_xy"),
    ({"target_visible": np.ones(4, bool)}, "target_visible"),
    ({"target_visible": np.ones((3, 1), bool)}, "target_visible"),
    ({"others_xy": [np.empty((0, 2))] * 2}, "others_xy"),
    ({"others_xy": [np.empty((0, 2)), np.zeros(3), np.empty((0, 2))]}, r"others_xy\[1\]"),
    ({"gate": 0.0}, "gate"),
    ({"gate": NAN}, "gate"),
    ({"gate": "wide"}, "gate"),
])
def test_shape_errors(kwargs, match):
    args = {"output_xy": np.zeros((3, 2)), "target_xy": np.zeros((3, 2)), "target_visible": np.ones(3, bool),
            "others_xy": [np.empty((0, 2))] * 3, "gate": 0.5}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        classify_frames(**args)
    with pytest.raises(ValueError, match=match):
        score_following(**args)


def _reference(out, target, visible, others, gate):
    """A frame-by-frame loop over the definition, to check the vectorised version."""
    codes = []
    for o, t, v, ks in zip(out, target, visible, others):
        if not np.all(np.isfinite(o)):
            codes.append(WL if v else CL)
            continue
        people = [(math.dist(o, t), True)] if np.all(np.isfinite(t)) else []
        people += [(math.dist(o, k), False) for k in ks if np.all(np.isfinite(k))]
        near = [p for p in people if p[0] <= gate]
        best = min(near, key=lambda p: (p[0], not p[1])) if near else None
        codes.append(CT if best and best[1] else WT)
    return codes


coord = st.one_of(st.floats(-3, 3), st.just(NAN))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.tuples(coord, coord), st.tuples(coord, coord), st.booleans(),
                          st.lists(st.tuples(coord, coord), max_size=4)), max_size=12),
       st.floats(0.1, 3.0))
def test_vectorised_matches_loop(frames, gate):
    out = np.array([f[0] for f in frames], float).reshape(-1, 2)
    target = np.array([f[1] for f in frames], float).reshape(-1, 2)
    visible = np.array([f[2] for f in frames], bool) & np.isfinite(target).all(axis=1)
    others = [np.array(f[3], float).reshape(-1, 2) for f in frames]
    got = classify_frames(out, target, visible, others, gate)
    assert got.tolist() == _reference(out, target, visible, others, gate)
