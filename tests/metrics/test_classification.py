"""Classification metrics against hand counts and scikit-learn."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.metrics import average_precision_score, roc_auc_score
from sklearn.metrics import roc_curve as sk_roc

from pomona.metrics.classification import precision_recall_curve, roc_auc, roc_curve, scores_at


def test_counts_by_hand():
    y = np.array([1, 1, 1, 0, 0, 0, 0, 1])
    p = np.array([1, 0, 1, 1, 0, 0, 0, 1])
    s = scores_at(y, p)
    assert (s["tp"], s["fp"], s["tn"], s["fn"]) == (3, 1, 3, 1)
    assert s["accuracy"] == 0.75 and s["precision"] == 0.75 and s["recall"] == 0.75 and s["fpr"] == 0.25
    assert s["f1"] == pytest.approx(0.75)


def test_perfect_random_and_inverted_scores():
    y = np.array([0, 0, 1, 1])
    assert roc_auc(y, [0.1, 0.2, 0.8, 0.9]) == 1.0
    assert roc_auc(y, [0.9, 0.8, 0.2, 0.1]) == 0.0
    assert roc_auc(y, [0.5, 0.5, 0.5, 0.5]) == 0.5  # all tied: the diagonal
    assert np.isnan(roc_auc([1, 1], [0.2, 0.3]))


@given(st.integers(0, 2**32 - 1), st.integers(2, 300), st.booleans())
@settings(max_examples=60, deadline=None)
def test_equals_scikit_learn(seed, n, ties):
    rng = np.random.default_rng(seed)
    y = rng.integers(0, 2, n)
    if y.min() == y.max():
        y[0] = 1 - y[0]
    s = rng.normal(size=n) + y
    if ties:
        s = np.round(s, 1)
    assert roc_auc(y, s) == pytest.approx(roc_auc_score(y, s), abs=1e-12)
    fpr, tpr, _ = roc_curve(y, s)
    f2, t2, _ = sk_roc(y, s, drop_intermediate=False)
    np.testing.assert_allclose(fpr, f2)
    np.testing.assert_allclose(tpr, t2)
    prec, rec, _ = precision_recall_curve(y, s)
    ap = np.sum(np.diff(np.r_[0.0, rec]) * prec)  # step-wise average precision
    assert ap == pytest.approx(average_precision_score(y, s), abs=1e-12)


def test_bad_input():
    with pytest.raises(ValueError, match="labels"):
        roc_auc([0, 1], [0.1])
    with pytest.raises(ValueError, match="NaN"):
        roc_auc([0, 1], [0.1, np.nan])


def test_minus_infinity_is_an_ordered_score():
    from sklearn.metrics import roc_auc_score

    y = np.array([0, 1, 0, 1, 0, 1])
    s = np.array([-np.inf, 0.9, 0.2, -np.inf, 0.7, 0.4])
    finite = np.where(np.isinf(s), -1e9, s)
    assert roc_auc(y, s) == pytest.approx(roc_auc_score(y, finite))
