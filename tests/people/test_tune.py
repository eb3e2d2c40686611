"""SVDD hyperparameter search: threshold cuts on known scores, a σ the default gets wrong, test rows never read."""

from __future__ import annotations

from itertools import product

import numpy as np
import pytest

from pomona.errors import ConfigError, ModelError
from pomona.people.dataset import SegmentDataset
from pomona.people.preprocess import PreprocessConfig
from pomona.people.segment import SegmentConfig
from pomona.people.train import TrainParams, columns, train_model
from pomona.people.tune import best_threshold, metric_at, metric_curve, tune_svdd

NAMES = ("girth", "depth")


def make(X: np.ndarray, y: np.ndarray) -> SegmentDataset:
    n = len(y)
    return SegmentDataset(np.asarray(X, float), np.asarray(y, np.int64), NAMES, np.arange(n), np.zeros(n, np.int64),
                          np.zeros(n, np.int64), ("r",))


def strip(res) -> list[dict]:
    """The search table without its timings."""
    return [{k: v for k, v in r.items() if k != "seconds"} for r in res.table]


def checkerboard(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Targets in four tight blobs at (±1, ±1), negatives in four blobs at (0, ±1), (±1, 0) and one at the centre.

    The targets' hull holds the negatives, so a wide kernel (σ ≳ 1 in standardised units) cannot
    carve them out; a narrow one can.
    """
    pos_c = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]], float)
    neg_c = np.array([[0, 1], [0, -1], [1, 0], [-1, 0], [0, 0]], float)
    y = (rng.uniform(size=n) < 0.6).astype(np.int64)
    c = np.where(y[:, None] == 1, pos_c[rng.integers(0, 4, n)], neg_c[rng.integers(0, 5, n)])
    return c + rng.normal(size=(n, 2)) * 0.12, y


def test_threshold_is_the_accuracy_maximising_cut():
    y = np.array([0, 0, 0, 1, 1, 0, 1, 1, 1])
    s = np.arange(9.0)
    t, acc = best_threshold(y, s, "accuracy")
    assert t == 2.5  # midway between 2 and 3: one error (the 0 at 5); the cut at 5.5 makes two
    assert acc == pytest.approx(8 / 9)
    assert metric_at(y, s, t) == pytest.approx(8 / 9)


@pytest.mark.parametrize("metric", ["accuracy", "f1", "balanced_accuracy"])
def test_metric_curve_matches_brute_force(metric):
    rng = np.random.default_rng(5)
    y = (rng.uniform(size=60) < 0.4).astype(int)
    s = np.round(rng.normal(size=60) + y, 1)  # rounded: ties between scores
    cuts, val = metric_curve(y, s, metric)
    assert np.all(np.diff(cuts) > 0)
    for c, v in zip(cuts, val):
        assert v == pytest.approx(metric_at(y, s, c, metric))
    brute = max(metric_at(y, s, c, metric) for c in np.r_[np.unique(s), np.inf])
    assert best_threshold(y, s, metric)[1] == pytest.approx(brute)


def test_equal_cuts_prefer_the_one_nearest_the_prior():
    y = np.array([0, 1, 0, 1])  # the cuts at −2 and at 2 are both 75 % accurate
    s = np.array([-3.0, -1.0, 1.0, 3.0])
    assert best_threshold(y, s, "accuracy", prior=1.0) == (2.0, 0.75)
    assert best_threshold(y, s, "accuracy", prior=-1.0) == (-2.0, 0.75)


def test_tuning_finds_the_narrow_kernel_the_default_misses():
    rng = np.random.default_rng(0)
    X, y = checkerboard(rng, 240)
    Xt, yt = checkerboard(rng, 400)  # fresh data to judge the choice
    d = make(np.vstack((X, Xt)), np.r_[y, yt])
    tr, te = np.arange(240), np.arange(240, 640)
    res = tune_svdd(d, NAMES, rows=tr, c_pos=(0.02, 0.05), c_neg=(0.5,), sigma=(0.25, 0.5, 1.0, 2.0), folds=3)
    assert res.params.sigma < 1.0
    assert len(res.table) == 8 and res.table[0]["metric"] >= max(r["metric"] for r in res.table)

    def test_acc(params: TrainParams) -> float:
        m = train_model(d, NAMES, params, PreprocessConfig(), SegmentConfig(), rows=tr)
        return float(np.mean((m.score(columns(d, NAMES)[te]) >= m.threshold) == (yt == 1)))

    default = test_acc(TrainParams(classifier="svdd", c_pos=0.05, c_neg=0.5, sigma=1.0))
    assert test_acc(res.params) >= default + 0.10
    assert test_acc(res.params) > 0.9
    m = train_model(d, NAMES, res.params, PreprocessConfig(), SegmentConfig(), rows=tr)
    assert m.threshold == res.params.threshold  # the chosen cut is carried into the model


def test_test_rows_are_never_read():
    rng = np.random.default_rng(1)
    X, y = checkerboard(rng, 300)
    tr = np.sort(rng.choice(300, 200, replace=False))
    te = np.setdiff1d(np.arange(300), tr)
    poisoned_X, poisoned_y = X.copy(), y.copy()
    poisoned_X[te] = rng.uniform(-1.2, 1.2, size=(len(te), 2))  # features and labels that would change the search
    poisoned_y[te] = 1 - poisoned_y[te]
    kw = dict(c_pos=(0.02, 0.1), c_neg=(0.5,), sigma=(0.3, 1.0), folds=3)
    clean = tune_svdd(make(X, y), NAMES, rows=tr, **kw)
    dirty = tune_svdd(make(poisoned_X, poisoned_y), NAMES, rows=tr, **kw)
    assert strip(clean) == strip(dirty)
    assert clean.params == dirty.params
    np.testing.assert_array_equal(clean.oof, dirty.oof)
    # the poison does change a search that is allowed to read those rows (so the check above can fail)
    everything = tune_svdd(make(poisoned_X, poisoned_y), NAMES, **kw)
    assert strip(everything) != strip(clean)


def test_workers_give_the_same_search():
    rng = np.random.default_rng(2)
    X, y = checkerboard(rng, 150)
    kw = dict(c_pos=(0.05,), c_neg=(0.2, 1.0), sigma=(0.3, 1.0), folds=3)

    serial, pooled = tune_svdd(make(X, y), NAMES, workers=1, **kw), tune_svdd(make(X, y), NAMES, workers=2, **kw)
    assert strip(serial) == strip(pooled) and serial.params == pooled.params


def test_fixed_threshold_mode_and_errors():
    rng = np.random.default_rng(3)
    X, y = checkerboard(rng, 120)
    d = make(X, y)
    res = tune_svdd(d, NAMES, c_pos=(0.05,), c_neg=(0.5,), sigma=(0.5,), folds=3, tune_threshold=False)
    assert res.params.threshold == 0.0 and res.best["metric"] == res.best["metric_at_zero"]
    for bad in (dict(metric="auc"), dict(folds=1)):
        with pytest.raises(ConfigError):
            tune_svdd(d, NAMES, **bad)
    with pytest.raises(ModelError, match="both"):
        tune_svdd(make(X, np.ones(120)), NAMES)
    with pytest.raises(ConfigError, match="metric"):
        best_threshold(y, X[:, 0], "auc")


def test_inner_folds_are_stratified_and_cover_the_rows():
    from pomona.people.tune import inner_folds

    y = np.r_[np.ones(50, int), np.zeros(10, int)]
    fold = inner_folds(y, 5, seed=0)
    for g, cls in product(range(5), (0, 1)):
        assert np.sum((fold == g) & (y == cls)) == (10 if cls else 2)


def test_a_failing_grid_point_is_reported_not_fatal(monkeypatch):
    import pomona.people.tune as tune

    real = tune.train_model

    def flaky(data, names, params, *a, **kw):
        if params.sigma == 0.3:
            raise ModelError("SMO did not converge")
        return real(data, names, params, *a, **kw)

    monkeypatch.setattr(tune, "train_model", flaky)
    rng = np.random.default_rng(4)
    X, y = checkerboard(rng, 120)
    res = tune_svdd(make(X, y), NAMES, c_pos=(0.05,), c_neg=(0.5,), sigma=(0.3, 1.0), folds=3)
    assert res.params.sigma == 1.0
    failed = res.table[-1]
    assert failed["sigma"] == 0.3 and "converge" in failed["error"] and np.isnan(failed["metric"])
    with pytest.raises(ModelError, match="every grid point failed"):
        tune_svdd(make(X, y), NAMES, c_pos=(0.05,), c_neg=(0.5,), sigma=(0.3,), folds=3)
