"""Hyperparameter search for the SVDD person classifier by inner cross-validation on the training rows.

The SVDD with negative examples (Tax & Duin 2004; seed 000 eqs. 2–3) has three
hyperparameters — the target and outlier penalties ``C₊``, ``C₋`` and the Gaussian
kernel width ``σ`` of ``K(x, z) = exp(−‖x − z‖² / σ²)`` — and a decision threshold:
a segment is a person when ``f(z) = R² − ‖φ(z) − a‖² ≥ t`` (``t = 0`` is the sphere
itself). Seed 000 does not give its values. :func:`tune_svdd` chooses all four on the
*training* rows only:

1. the training rows are split into ``folds`` stratified folds (the inner folds);
2. for each grid point ``(C₊, C₋, σ)`` an SVDD is trained on each inner training
   part with :func:`pomona.people.train.train_model` and scores its held-out part,
   so every training row gets one out-of-fold decision value;
3. the threshold ``t`` is the cut that maximises the chosen metric (accuracy, F1
   or balanced accuracy) on the pooled out-of-fold values (:func:`best_threshold`);
4. the grid point with the best metric at its own threshold wins (ties: the higher
   out-of-fold AUC, then the earlier grid point); the returned
   :class:`~pomona.people.train.TrainParams` carry the four values, ready for a final
   :func:`~pomona.people.train.train_model` on all the training rows.

Rows outside ``rows`` — the test split — are never read: not their features, not
their labels. The penalties are scaled in the inner fits by ``n_train / n_inner``
(the ratio of the points the final and the inner fits see, each capped at
``max_train``), so that ``C·n`` is the same in the inner fits as in the final one:
it is ``C·n`` that sets the share of targets the description may leave outside
(Tax & Duin 2004: with ``Σα = 1`` and ``α ≤ C``, at most ``1/C₊`` targets are at the
bound when there are no negatives — a share ``1/(C₊ n₊)``).

Reference: D. M. J. Tax and R. P. W. Duin, "Support Vector Data Description",
Machine Learning 54 (2004) 45–66; seed 000 §3.2, eqs. 2–3.

Grid points are independent: with ``workers > 1`` they run in a process pool.
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pomona.errors import ConfigError, ModelError
from pomona.metrics.classification import roc_auc
from pomona.people.dataset import SegmentDataset
from pomona.people.preprocess import PreprocessConfig
from pomona.people.segment import SegmentConfig
from pomona.people.train import TrainParams, columns, train_model

METRICS = ("accuracy", "f1", "balanced_accuracy")
# default grid (252 points), in standardised feature units; C₊ below 1/n₊ is raised to it by train_model
C_POS_GRID: tuple[float, ...] = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5)
C_NEG_GRID: tuple[float, ...] = (0.01, 0.05, 0.2, 1.0)
SIGMA_GRID: tuple[float, ...] = (0.35, 0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0, 5.6)
# a coarse grid (24 points) for sweeps over many feature combinations
COARSE_GRID: dict[str, tuple[float, ...]] = {"c_pos": (0.01, 0.05, 0.2), "c_neg": (0.05, 0.5),
                                             "sigma": (0.5, 1.0, 2.0, 4.0)}


def metric_curve(y: np.ndarray, s: np.ndarray, metric: str = "accuracy") -> tuple[np.ndarray, np.ndarray]:
    """Every distinct cut of ``s`` and the metric of ``s ≥ cut`` against labels ``y``.

    Cuts lie midway between consecutive distinct scores, plus one below the lowest
    (everything positive) and one above the highest (everything negative), so a cut
    never sits on a training score. Returns ``(cuts, values)``, cuts ascending.
    """
    if metric not in METRICS:
        raise ConfigError(f"metric must be one of {', '.join(METRICS)}, not {metric!r}")
    y = (np.asarray(y) == 1).astype(np.int64).reshape(-1)
    s = np.asarray(s, float).reshape(-1)
    if y.shape != s.shape or len(s) == 0:
        raise ModelError(f"{y.size} labels for {s.size} scores")
    if not np.all(np.isfinite(s)):
        raise ModelError("scores must be finite")
    u = np.unique(s)
    gap = max(float(u[-1] - u[0]), 1.0) * 1e-3
    cuts = np.r_[u[0] - gap, 0.5 * (u[1:] + u[:-1]), u[-1] + gap]
    order = np.argsort(s, kind="stable")
    ss, yy = s[order], y[order]
    # rows below each cut (predicted negative): searchsorted over the sorted scores
    below = np.searchsorted(ss, cuts, side="left")
    pos_below = np.r_[0, np.cumsum(yy)][below]
    P, n = int(yy.sum()), len(yy)
    N = n - P
    tp = P - pos_below
    fp = (n - below) - tp
    tn = N - fp
    if metric == "accuracy":
        val = (tp + tn) / n
    elif metric == "f1":
        val = 2 * tp / np.maximum(2 * tp + fp + (P - tp), 1)
    else:
        tpr = tp / P if P else np.zeros(len(cuts))
        tnr = tn / N if N else np.zeros(len(cuts))
        val = 0.5 * (tpr + tnr)
    return cuts, val.astype(float)


def best_threshold(y: np.ndarray, s: np.ndarray, metric: str = "accuracy", prior: float = 0.0) -> tuple[float, float]:
    """The cut ``t`` maximising ``metric`` of ``s ≥ t``, and that metric value.

    Among equally good cuts the one nearest ``prior`` (0: the SVDD sphere itself) is
    taken, so a flat optimum does not pull the threshold to the edge of the scores.
    """
    cuts, val = metric_curve(y, s, metric)
    best = val.max()
    cand = np.flatnonzero(val >= best - 1e-12)
    k = cand[np.argmin(np.abs(cuts[cand] - prior))]
    return float(cuts[k]), float(val[k])


def metric_at(y: np.ndarray, s: np.ndarray, threshold: float, metric: str = "accuracy") -> float:
    """``metric`` of the predictions ``s ≥ threshold`` against ``y``."""
    y = np.asarray(y) == 1
    p = np.asarray(s, float) >= threshold
    tp, fp = int(np.sum(y & p)), int(np.sum(~y & p))
    fn, tn = int(np.sum(y & ~p)), int(np.sum(~y & ~p))
    if metric == "accuracy":
        return (tp + tn) / max(len(y), 1)
    if metric == "f1":
        return 2 * tp / max(2 * tp + fp + fn, 1)
    if metric == "balanced_accuracy":
        return 0.5 * ((tp / (tp + fn) if tp + fn else 0.0) + (tn / (tn + fp) if tn + fp else 0.0))
    raise ConfigError(f"metric must be one of {', '.join(METRICS)}, not {metric!r}")


@dataclass
class TuneResult:
    """The chosen hyperparameters and the whole search.

    ``params``: :class:`TrainParams` with the chosen ``c_pos``, ``c_neg``, ``sigma``
    and ``threshold``. ``table``: one dict per grid point (``c_pos``, ``c_neg``,
    ``sigma``, ``threshold``, ``metric`` — the inner out-of-fold value at that
    threshold —, ``metric_at_zero``, ``auc``, ``seconds``, ``error`` — empty, or why
    the point failed: its metrics are then NaN and it sorts last), best first.
    ``oof``: the winner's out-of-fold decision values, aligned with ``rows``.
    """

    params: TrainParams
    table: list[dict[str, Any]]
    metric: str
    folds: int
    rows: np.ndarray
    oof: np.ndarray

    @property
    def best(self) -> dict[str, Any]:
        """The winning row of :attr:`table`."""
        return self.table[0]


# worker-process state (set once per process by the pool initialiser, so the dataset is not re-sent per task)
_STATE: dict[str, Any] = {}


def _init(state: dict[str, Any], single_thread: bool = False) -> None:
    """Set the worker's state; in a pool worker also limit BLAS to one thread (the pool already uses the cores)."""
    _STATE.clear()
    _STATE.update(state)
    if single_thread:
        from threadpoolctl import threadpool_limits

        _STATE["_limits"] = threadpool_limits(1)


def _effective(n: int, max_train: int) -> int:
    return max(min(n, max_train), 1)


def _oof_scores(c_pos: float, c_neg: float, sigma: float) -> tuple[np.ndarray | None, float, str]:
    """Out-of-fold decision values of the training rows for one grid point (runs in a worker).

    A fit that fails (:class:`ModelError`, e.g. a solver that does not converge) makes
    the grid point fail — ``(None, seconds, message)`` — instead of the whole search.
    """
    st = _STATE
    data: SegmentDataset = st["data"]
    rows, fold, names, base = st["rows"], st["fold"], st["names"], st["base"]
    X = columns(data, names)
    oof = np.zeros(len(rows))
    t0 = time.perf_counter()
    for g in range(st["k"]):
        inner_tr, inner_va = rows[fold != g], rows[fold == g]
        scale = _effective(len(rows), base.max_train) / _effective(len(inner_tr), base.max_train)
        p = replace(base, c_pos=c_pos * scale, c_neg=c_neg * scale, sigma=sigma, threshold=None)
        try:
            model = train_model(data, names, p, st["pre"], st["seg"], rows=inner_tr)
        except ModelError as exc:
            return None, time.perf_counter() - t0, f"inner fold {g}: {exc}"
        oof[fold == g] = model.score(X[inner_va])
    return oof, time.perf_counter() - t0, ""


def inner_folds(y: np.ndarray, k: int, seed: int = 0) -> np.ndarray:
    """Stratified fold number ``0…k−1`` of each row with labels ``y`` (scikit-learn's StratifiedKFold, shuffled)."""
    from sklearn.model_selection import StratifiedKFold

    y = np.asarray(y)
    fold = np.zeros(len(y), np.int64)
    skf = StratifiedKFold(n_splits=k, shuffle=True, random_state=seed)
    for g, (_, va) in enumerate(skf.split(np.zeros((len(y), 1)), y)):
        fold[va] = g
    return fold


def tune_svdd(data: SegmentDataset, names: tuple[str, ...], pre: PreprocessConfig | None = None,
              seg: SegmentConfig | None = None, rows: np.ndarray | None = None, *, base: TrainParams | None = None,
              c_pos: tuple[float, ...] = C_POS_GRID, c_neg: tuple[float, ...] = C_NEG_GRID,
              sigma: tuple[float, ...] = SIGMA_GRID, folds: int = 5, metric: str = "accuracy",
              tune_threshold: bool = True, seed: int = 0, workers: int = 1) -> TuneResult:
    """Grid search of ``C₊ × C₋ × σ`` (and the threshold) by stratified ``folds``-fold CV on ``rows`` only.

    ``data``/``names``: the segment dataset and the feature columns to use; ``rows``:
    the training rows (all by default; rows labelled −1 are left out) — no other row is
    read. ``base``: the other
    training parameters (``max_train``, ``seed``; default ``TrainParams(classifier="svdd",
    max_train=2000)``). ``metric``: ``accuracy``, ``f1`` or ``balanced_accuracy``.
    ``tune_threshold=False`` keeps the sphere (``t = 0``) and ranks grid points by
    the metric there. ``workers``: processes for the grid points (1: in this process).
    """
    if metric not in METRICS:
        raise ConfigError(f"metric must be one of {', '.join(METRICS)}, not {metric!r}")
    if folds < 2:
        raise ConfigError("inner cross-validation needs folds ≥ 2")
    base = base or TrainParams(classifier="svdd", max_train=2000)
    if base.classifier != "svdd":
        base = replace(base, classifier="svdd")
    if getattr(base, "temporal", None) is not None:
        raise ConfigError("tune_svdd tunes the single-stage SVDD; set temporal=None")
    rows = np.arange(len(data)) if rows is None else np.asarray(rows, np.int64)
    rows = rows[data.y[rows] >= 0]  # unlabelled rows (y = −1) are neither fitted nor scored
    y = (data.y[rows] == 1).astype(np.int64)
    if y.min() == y.max():
        raise ModelError("tuning needs both person and non-person segments in the training rows")
    if np.bincount(y, minlength=2).min() < folds:
        raise ModelError(f"{folds} inner folds need at least {folds} segments of each class")
    fold = inner_folds(y, folds, seed)
    state = {"data": data, "rows": rows, "fold": fold, "names": tuple(names), "base": base, "k": folds,
             "pre": pre or PreprocessConfig(), "seg": seg or SegmentConfig()}
    grid = [(float(a), float(b), float(s)) for a in c_pos for b in c_neg for s in sigma]
    if workers > 1 and len(grid) > 1:
        import multiprocessing as mp

        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init, initargs=(state, True)) as ex:
            results = list(ex.map(_oof_scores, *zip(*grid)))
    else:
        _init(state)
        try:
            results = [_oof_scores(*g) for g in grid]
        finally:
            _STATE.clear()
    table, oofs = [], []
    for k, ((a, b, s), (oof, secs, err)) in enumerate(zip(grid, results)):
        row = {"c_pos": a, "c_neg": b, "sigma": s, "threshold": np.nan, "metric": np.nan, "metric_at_zero": np.nan,
               "auc": np.nan, "seconds": secs, "order": k, "error": err}
        if oof is not None:
            thr, val = best_threshold(y, oof, metric) if tune_threshold else (0.0, metric_at(y, oof, 0.0, metric))
            row.update(threshold=thr, metric=val, metric_at_zero=metric_at(y, oof, 0.0, metric), auc=roc_auc(y, oof))
        table.append(row)
        oofs.append(oof)
    table.sort(key=lambda r: (-np.nan_to_num(r["metric"], nan=-np.inf), -np.nan_to_num(r["auc"], nan=-1.0), r["order"]))
    win = table[0]
    if oofs[win["order"]] is None:
        raise ModelError(f"every grid point failed; the first: {win['error']}")
    params = replace(base, c_pos=win["c_pos"], c_neg=win["c_neg"], sigma=win["sigma"], threshold=win["threshold"])
    return TuneResult(params, table, metric, folds, rows, oofs[win["order"]])
