"""Binary classification metrics (seed 000 eqs. 9–12): confusion counts, ROC curve, trapezoid AUC.

``TPR = TP / (TP + FN)`` (eq. 9), ``FPR = FP / (FP + TN)`` (eq. 10), and
``AUC ≈ Σ (FPR_{i+1} − FPR_i)(TPR_i + TPR_{i+1}) / 2`` (eq. 12) over the ROC
curve's points, which are taken at every distinct score (ties move together).
"""

from __future__ import annotations

import numpy as np


def _check(y: np.ndarray, score: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    y = (np.asarray(y) == 1).astype(np.int64).reshape(-1)
    s = np.asarray(score, dtype=np.float64).reshape(-1)
    if y.shape != s.shape:
        raise ValueError(f"{y.size} labels for {s.size} scores")
    if np.any(np.isnan(s)):
        raise ValueError("scores must not be NaN (±inf are ordered scores: a gated segment scores −inf)")
    return y, s


def confusion(y: np.ndarray, pred: np.ndarray) -> dict[str, int]:
    """TP, FP, TN, FN of 0/1 predictions."""
    y = np.asarray(y) == 1
    p = np.asarray(pred) == 1
    return {"tp": int(np.sum(y & p)), "fp": int(np.sum(~y & p)), "tn": int(np.sum(~y & ~p)), "fn": int(np.sum(y & ~p))}


def scores_at(y: np.ndarray, pred: np.ndarray) -> dict[str, float]:
    """Accuracy, precision, recall (TPR, eq. 9), FPR (eq. 10) and F1 of 0/1 predictions (0 where undefined)."""
    c = confusion(y, pred)
    tp, fp, tn, fn = c["tp"], c["fp"], c["tn"], c["fn"]
    n = tp + fp + tn + fn

    def ratio(a: int, b: int) -> float:
        return a / b if b else 0.0

    precision, recall = ratio(tp, tp + fp), ratio(tp, tp + fn)
    return {"accuracy": ratio(tp + tn, n), "precision": precision, "recall": recall, "fpr": ratio(fp, fp + tn),
            "f1": ratio(2 * precision * recall, precision + recall) if precision + recall else 0.0, **c}


def roc_curve(y: np.ndarray, score: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(fpr, tpr, thresholds)``: one point per distinct score (predict 1 when score ≥ threshold), from (0, 0) to (1, 1)."""
    y, s = _check(y, score)
    order = np.argsort(-s, kind="mergesort")
    s, y = s[order], y[order]
    last_of_tie = np.r_[np.flatnonzero(s[1:] != s[:-1]), s.size - 1]
    tp = np.cumsum(y)[last_of_tie]
    fp = np.cumsum(1 - y)[last_of_tie]
    P, N = max(int(y.sum()), 1), max(int((1 - y).sum()), 1)
    tpr = np.r_[0.0, tp / P]
    fpr = np.r_[0.0, fp / N]
    thr = np.r_[np.inf, s[last_of_tie]]
    return fpr, tpr, thr


def auc_trapezoid(fpr: np.ndarray, tpr: np.ndarray) -> float:
    """Seed 000 eq. 12: the trapezoid sum under the ROC curve."""
    fpr, tpr = np.asarray(fpr, float), np.asarray(tpr, float)
    return float(np.sum(np.diff(fpr) * (tpr[1:] + tpr[:-1]) / 2.0))


def roc_auc(y: np.ndarray, score: np.ndarray) -> float:
    """AUC of the ROC curve of ``score`` for labels ``y`` (eqs. 9–12); NaN with one class only."""
    y, s = _check(y, score)
    if y.min() == y.max():
        return float("nan")
    return auc_trapezoid(*roc_curve(y, s)[:2])


def precision_recall_curve(y: np.ndarray, score: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(precision, recall, thresholds)`` at every distinct score, highest threshold first."""
    y, s = _check(y, score)
    order = np.argsort(-s, kind="mergesort")
    s, y = s[order], y[order]
    last = np.r_[np.flatnonzero(s[1:] != s[:-1]), s.size - 1]
    tp = np.cumsum(y)[last].astype(float)
    k = (last + 1).astype(float)
    return tp / k, tp / max(int(y.sum()), 1), s[last]
