"""Feature importance of a random forest, as seed 002 Table 1 reports it.

Two measures, side by side, because they answer different questions:

* **mean decrease in impurity** (MDI, Breiman 2001; scikit-learn's
  ``feature_importances_``) of a forest fitted on all labelled rows — what seed 002
  Table 1 lists. It is computed on the training data and favours features with many
  distinct values;
* **permutation importance** (Breiman 2001; ``sklearn.inspection``) on a held-out
  stratified 30 % — the drop in ROC AUC when one feature's column is shuffled,
  mean and standard deviation over ``repeats`` shuffles. Correlated features share
  their importance, so a low value does not mean a feature is useless alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.errors import ModelError
from pomona.people.dataset import SegmentDataset
from pomona.people.train import TrainParams, columns


@dataclass(frozen=True)
class Importance:
    """One feature's importances."""

    feature: str
    mdi: float
    permutation: float
    permutation_std: float


def feature_importance(data: SegmentDataset, names: tuple[str, ...], params: TrainParams,
                       repeats: int = 5) -> list[Importance]:
    """MDI and permutation importances of a forest with ``params`` on ``data``'s labelled rows, best first (by MDI)."""
    from sklearn.ensemble import RandomForestClassifier
    from sklearn.inspection import permutation_importance
    from sklearn.model_selection import train_test_split

    rows = np.flatnonzero(((data.y >= 0) | params.unlabelled_as_negative) & params.gate.passes(data.size, data.width))
    X, y = columns(data, names)[rows], (data.y[rows] == 1).astype(int)
    if len(np.unique(y)) < 2:
        raise ModelError("feature importance needs both person and non-person segments")

    def forest():
        return RandomForestClassifier(n_estimators=params.trees, class_weight=params.class_weight,
                                      random_state=params.seed, n_jobs=1)

    mdi = forest().fit(X, y).feature_importances_
    tr, te = train_test_split(np.arange(len(y)), test_size=0.3, stratify=y, random_state=params.seed)
    held = forest().fit(X[tr], y[tr])
    perm = permutation_importance(held, X[te], y[te], scoring="roc_auc", n_repeats=repeats,
                                  random_state=params.seed, n_jobs=1)
    out = [Importance(n, float(m), float(p), float(s))
           for n, m, p, s in zip(names, mdi, perm.importances_mean, perm.importances_std)]
    return sorted(out, key=lambda r: -r.mdi)


def write_importance_csv(rows: list[Importance], path) -> None:
    """CSV with header ``rank,feature,mdi,permutation_auc_drop,permutation_std``."""
    import csv

    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("rank", "feature", "mdi", "permutation_auc_drop", "permutation_std"))
        for k, r in enumerate(rows, 1):
            w.writerow((k, r.feature, f"{r.mdi:.6f}", f"{r.permutation:.6f}", f"{r.permutation_std:.6f}"))
