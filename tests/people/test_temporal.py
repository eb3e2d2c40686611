"""The temporal stage: its context columns, offline against live, and what it learns."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.people.dataset import SegmentDataset
from pomona.people.preprocess import PreprocessConfig
from pomona.people.segment import SegmentConfig
from pomona.people.temporal import History, TemporalConfig, dataset_columns, scan_columns
from pomona.people.train import TrainParams, block_folds, choose_threshold, cross_validate, train_model

CFG = TemporalConfig(pair_radius=0.6, track_radius=0.4, lags=2, max_gap_s=0.5)
S = 1_000_000_000


def test_known_columns():
    prev1 = (0, np.array([[1.0, 0.0], [5.0, 5.0]]), np.array([0.7, 0.9]))
    c = np.array([[1.1, 0.0], [1.5, 0.0], [9.0, 9.0]])
    s = np.array([0.2, 0.8, 0.5])
    out = scan_columns(c, s, S // 10, [prev1, None], CFG)
    assert out.shape == (3, 5)
    np.testing.assert_allclose(out[:, 0], [0.8, 0.2, 0.0])  # partner within 0.6 m
    # best earlier score within 0.4 m (lag 1): 1.5 − 1.0 = 0.5 > 0.4, so the second one has none
    np.testing.assert_allclose(out[:, 1], [0.7, 0.0, 0.0])
    np.testing.assert_allclose(out[:, 2], [0.1, -1.0, -1.0])
    out = scan_columns(c, s, S // 10, [prev1, None], TemporalConfig(track_radius=0.6, lags=2))
    assert out[1, 1] == 0.7 and out[1, 2] == pytest.approx(0.5)  # with a wider radius it has
    np.testing.assert_array_equal(out[:, 3:], -1.0)  # no second previous scan


def test_too_old_previous_scan_is_ignored():
    prev1 = (0, np.array([[1.0, 0.0]]), np.array([0.7]))
    out = scan_columns(np.array([[1.0, 0.0]]), np.array([0.5]), 2 * S, [prev1], CFG)
    assert out[0, 1] == -1 and out[0, 2] == -1


def random_dataset(seed=0, recordings=2, scans=40):
    rng = np.random.default_rng(seed)
    rows = {k: [] for k in ("c", "s", "rec", "scan", "t")}
    for r in range(recordings):
        for k in range(scans):
            if rng.uniform() < 0.1:
                continue  # a scan without segments
            m = rng.integers(1, 6)
            rows["c"].append(rng.uniform(0, 2, size=(m, 2)))
            rows["s"].append(rng.uniform(size=m))
            rows["rec"].append(np.full(m, r))
            rows["scan"].append(np.full(m, k))
            rows["t"].append(np.full(m, k * S // 10 + (S if k > 30 else 0)))  # a 1 s gap after scan 30
    return {k: np.concatenate(v) for k, v in rows.items()}


def test_offline_columns_equal_the_live_history():
    d = random_dataset()
    perm = np.random.default_rng(1).permutation(len(d["s"]))  # dataset row order must not matter
    off = dataset_columns(d["c"][perm], d["s"][perm], d["rec"][perm], d["scan"][perm], d["t"][perm], CFG)
    back = np.empty_like(off)
    back[perm] = off
    live = []
    for r in np.unique(d["rec"]):
        h = History(CFG)
        for k in np.unique(d["scan"][d["rec"] == r]):
            m = (d["rec"] == r) & (d["scan"] == k)
            t = int(d["t"][m][0])
            live.append(h.columns(d["c"][m], d["s"][m], t))
            h.push(d["c"][m], d["s"][m], t)
    np.testing.assert_array_equal(back, np.vstack(live))


def test_threshold_rules():
    y = np.array([0, 0, 1, 0, 1, 1])
    s = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    assert choose_threshold(y, s, "accuracy") == 0.5  # cut 0.5: 5 of 6 right
    assert choose_threshold(y, s, "best-f1") == 0.3  # cut 0.3: P 0.75, R 1, F1 0.857 (cut 0.5: F1 0.8)
    with pytest.raises(Exception, match="rule"):
        choose_threshold(y, s, "best")


def persistent_people(seed=0, recordings=3, scans=120):
    """Per-segment features carry no information; people stay put across scans, clutter jumps around."""
    rng = np.random.default_rng(seed)
    parts = []
    for r in range(recordings):
        people = rng.uniform(0, 6, size=(2, 2))
        X, y, c, scan, t = [], [], [], [], []
        for k in range(scans):
            clutter = rng.uniform(0, 6, size=(4, 2))
            cc = np.vstack([people + rng.normal(0, 0.03, size=(2, 2)), clutter])
            X.append(rng.normal(size=(6, 2)))
            y.append(np.r_[1, 1, 0, 0, 0, 0])
            c.append(cc)
            scan.append(np.full(6, k))
            t.append(np.full(6, k * S // 15))
        n = 6 * scans
        parts.append(SegmentDataset(np.vstack(X), np.concatenate(y), ("girth", "depth"), np.concatenate(t),
                                    np.tile(np.arange(6), scans), np.zeros(n, np.int64), (f"r{r}",),
                                    np.concatenate(scan), np.vstack(c), np.full(n, 10), np.full(n, 0.1)))
    return SegmentDataset.concat(parts)


def test_the_temporal_stage_learns_what_one_scan_cannot_show():
    d = persistent_people()
    pre, seg = PreprocessConfig(), SegmentConfig()
    static = cross_validate(d, d.feature_names, TrainParams(trees=30), pre, seg, "loro")
    temporal = cross_validate(d, d.feature_names, TrainParams(trees=30, temporal=CFG, threshold="best-f1",
                                                              class_weight=None), pre, seg, "loro")
    assert static.report["pooled"]["auc"] < 0.6
    assert temporal.report["pooled"]["auc"] > 0.95 and temporal.report["pooled"]["f1"] > 0.9
    m = train_model(d, d.feature_names, TrainParams(trees=10, temporal=CFG), pre, seg)
    assert m.temporal is not None and m.temporal.classifier.n_features == 2 + 1 + CFG.n_columns()


def test_block_folds_and_ignored_rows():
    d = persistent_people(recordings=2, scans=50)
    fold = block_folds(d, np.arange(len(d)), 5)
    assert set(fold.tolist()) == set(range(5))
    assert all(len(set(fold[(d.recording == r) & (d.scan == k)])) == 1 for r in (0, 1) for k in (0, 17, 49))
    y = d.y.copy()
    y[d.segment == 2] = -1  # unlabelled: context only
    d2 = SegmentDataset(d.X, y, d.feature_names, d.stamp_ns, d.segment, d.recording, d.recordings, d.scan,
                        d.centroid, d.size, d.width)
    ev = cross_validate(d2, d2.feature_names, TrainParams(trees=10, temporal=CFG), PreprocessConfig(),
                        SegmentConfig(), "blocks:3")
    assert len(ev.labels) == int(np.sum(y >= 0)) and set(ev.labels.tolist()) == {0, 1}
    m = train_model(d2, d2.feature_names, TrainParams(trees=10), PreprocessConfig(), SegmentConfig())
    assert m.metadata["segments"] == len(d2)
