"""Feature importance: an informative feature ranks first, noise last."""

from __future__ import annotations

import csv

import numpy as np

from pomona.people.dataset import SegmentDataset
from pomona.people.importance import feature_importance, write_importance_csv
from pomona.people.train import TrainParams


def test_informative_feature_first(tmp_path):
    rng = np.random.default_rng(0)
    n = 600
    y = (rng.uniform(size=n) < 0.3).astype(np.int64)
    X = np.column_stack([rng.normal(size=n), y * 2.0 + rng.normal(size=n) * 0.5, rng.normal(size=n)])
    d = SegmentDataset(X, y, ("girth", "depth", "curvature"), np.arange(n), np.zeros(n, np.int64),
                       np.zeros(n, np.int64), ("r",))
    rows = feature_importance(d, d.feature_names, TrainParams(trees=20), repeats=3)
    assert rows[0].feature == "depth" and rows[0].mdi > 0.5 and rows[0].permutation > 0.2
    assert all(abs(r.permutation) < 0.05 for r in rows[1:])
    assert abs(sum(r.mdi for r in rows) - 1.0) < 1e-9
    write_importance_csv(rows, tmp_path / "imp.csv")
    table = list(csv.reader(open(tmp_path / "imp.csv")))
    assert table[0] == ["rank", "feature", "mdi", "permutation_auc_drop", "permutation_std"] and table[1][1] == "depth"
