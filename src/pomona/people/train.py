"""Training and evaluation of person classifiers on segment datasets.

Splits follow the seeds and the issue: a stratified 7:3 train/test split (seeds
000 and 002), stratified k-fold, and leave-one-recording-out (the honest one when
recordings differ). Scores are SVDD decision values or forest probabilities;
metrics are those of :mod:`pomona.metrics.classification`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pomona.errors import ConfigError, ModelError
from pomona.metrics.classification import roc_auc, scores_at
from pomona.people.dataset import SegmentDataset
from pomona.people.forest import ForestArrays, train_forest
from pomona.people.gate import GateConfig
from pomona.people.model import PersonModel, TemporalStage, standardisation
from pomona.people.preprocess import PreprocessConfig
from pomona.people.segment import SegmentConfig
from pomona.people.svdd import SVDD
from pomona.people.temporal import TemporalConfig, dataset_columns


@dataclass
class TrainParams:
    """Classifier choice and hyperparameters (defaults: seed 002's 20 balanced trees; SVDD in standardised units).

    ``threshold``: a number, None (0.5 for a forest, 0 for SVDD), or ``best-f1`` /
    ``accuracy`` — the cut maximising that metric on inner out-of-fold scores of the
    training rows (``inner_folds`` time blocks). ``temporal``: add the second stage
    of :mod:`pomona.people.temporal` (forest over the features, the first-stage score
    and its context), trained on inner out-of-fold first-stage scores.
    ``class_weight``: ``balanced`` or None for forests. ``gate``: segments it stops
    are neither trained on nor detected (score 0). ``inner_split``: the inner folds
    are whole recordings (``recordings``), time blocks of every recording
    (``blocks``), or — ``auto`` — recordings when the training rows span at least
    ``inner_folds`` of them (out-of-fold scores then come from models that never saw
    the recording, as at test time on a new one), else blocks.
    ``unlabelled_as_negative``: fit rows labelled −1 as negatives while thresholds
    and metrics still ignore them (train on every segment of a static scene, score
    under leg_tracker's protocol).
    """

    classifier: str = "forest"
    trees: int = 20
    c_pos: float = 0.05
    c_neg: float = 0.5
    sigma: float = 1.0
    max_train: int = 1500
    threshold: float | str | None = None
    seed: int = 0
    class_weight: str | None = "balanced"
    gate: GateConfig = field(default_factory=GateConfig)
    temporal: TemporalConfig | None = None
    inner_folds: int = 5
    inner_trees: int = 30
    inner_split: str = "auto"
    unlabelled_as_negative: bool = False
    extra: dict[str, Any] = field(default_factory=dict)


THRESHOLD_RULES = ("best-f1", "accuracy")


def columns(data: SegmentDataset, names: tuple[str, ...]) -> np.ndarray:
    """The dataset's feature columns ``names`` (a clear error for a feature it lacks)."""
    missing = [n for n in names if n not in data.feature_names]
    if missing:
        raise ModelError(f"the dataset has no feature(s) {missing}; it has {', '.join(data.feature_names)}")
    return data.X[:, [data.feature_names.index(n) for n in names]]


def choose_threshold(y: np.ndarray, s: np.ndarray, rule: str) -> float:
    """The cut ``s >= t`` maximising F1 (``best-f1``) or accuracy (``accuracy``) on labels ``y``."""
    y = (np.asarray(y) == 1).astype(np.int64)
    s = np.asarray(s, float)
    if rule not in THRESHOLD_RULES:
        raise ConfigError(f"threshold rule must be a number or one of {', '.join(THRESHOLD_RULES)}, not {rule!r}")
    if len(s) == 0 or y.min() == y.max():
        raise ModelError("choosing a threshold needs both classes in the out-of-fold scores")
    order = np.argsort(-s, kind="stable")
    ss, yy = s[order], y[order]
    last = np.r_[np.flatnonzero(ss[1:] != ss[:-1]), len(ss) - 1]  # cut after each distinct value (−∞ safe)
    tp = np.cumsum(yy)[last]
    fp = (last + 1) - tp
    pos = yy.sum()
    if rule == "best-f1":
        metric = 2 * tp / np.maximum(tp + fp + pos, 1)
    else:
        metric = (tp + (len(yy) - pos - fp)) / len(yy)
    return float(ss[last[int(np.argmax(metric))]])


def block_folds(data: SegmentDataset, rows: np.ndarray, k: int) -> np.ndarray:
    """Fold 0…k−1 of each row: the time block of its scan within its recording (k equal blocks of scans)."""
    fold = np.zeros(len(rows), np.int64)
    rec, scan = data.recording[rows], data.scan[rows]
    for r in np.unique(rec):
        m = rec == r
        lo, hi = scan[m].min(), scan[m].max() + 1
        fold[m] = np.minimum(((scan[m] - lo) * k) // max(hi - lo, 1), k - 1)
    return fold


def inner_folds(data: SegmentDataset, params: TrainParams) -> np.ndarray:
    """Inner fold of every row of ``data`` for out-of-fold scores (see :class:`TrainParams` ``inner_split``)."""
    k, how = params.inner_folds, params.inner_split
    recs = np.unique(data.recording)
    if how not in ("auto", "recordings", "blocks"):
        raise ConfigError(f"inner_split must be auto, recordings or blocks, not {how!r}")
    if how == "recordings" or (how == "auto" and len(recs) >= k):
        if len(recs) < k:
            raise ConfigError(f"{k} inner folds by recording need {k} recordings, the training rows have {len(recs)}")
        from sklearn.model_selection import GroupKFold

        fold = np.zeros(len(data), np.int64)
        for g, (_, te) in enumerate(GroupKFold(n_splits=k).split(np.zeros(len(data)), groups=data.recording)):
            fold[te] = g
        return fold
    return block_folds(data, np.arange(len(data)), k)


class _Fitter:
    """Fits the configured first-stage classifier on standardised rows."""

    def __init__(self, params: TrainParams, Z: np.ndarray, y: np.ndarray) -> None:
        self.p, self.Z, self.y = params, Z, y

    def fit(self, rows: np.ndarray, trees: int) -> SVDD | ForestArrays:
        p, Z, y = self.p, self.Z[rows], self.y[rows]
        if p.classifier == "forest":
            return train_forest(Z, y, n_trees=trees, class_weight=p.class_weight, seed=p.seed)
        rng = np.random.default_rng(p.seed)
        pos, neg = np.flatnonzero(y == 1), np.flatnonzero(y != 1)
        # each class gets half the budget; what one class cannot fill goes to the other
        n_pos = min(len(pos), max(p.max_train - len(neg), p.max_train // 2))
        n_neg = min(len(neg), p.max_train - n_pos)
        pos = rng.permutation(pos)[:n_pos]
        keep = np.concatenate((pos, rng.permutation(neg)[:n_neg]))
        c_pos = max(p.c_pos, 1.0 / max(len(pos), 1))  # Σα = 1 needs C₊ ≥ 1/n₊
        return SVDD(c_pos=c_pos, c_neg=p.c_neg, sigma=p.sigma).fit(Z[keep], y[keep])


def _predict(clf: SVDD | ForestArrays, Z: np.ndarray) -> np.ndarray:
    if len(Z) == 0:
        return np.zeros(0)
    return clf.decision_function(Z) if isinstance(clf, SVDD) else clf.predict_proba(Z)


def _out_of_fold(fold: np.ndarray, ok: np.ndarray, fit_rows: np.ndarray, y_fit: np.ndarray, k: int,
                 fit_predict) -> np.ndarray:
    """Scores of every gated-in row from ``fit_predict(train_rows, test_rows)`` fitted on the other inner folds (0 elsewhere)."""
    oof = np.zeros(len(fold))
    for g in range(k):
        test = np.flatnonzero((fold == g) & ok)
        train = fit_rows[fold[fit_rows] != g]
        if len(test) and len(train) and y_fit[train].min() != y_fit[train].max():
            oof[test] = fit_predict(train, test)
    return oof


def train_model(data: SegmentDataset, names: tuple[str, ...], params: TrainParams, pre: PreprocessConfig,
                seg: SegmentConfig, rows: np.ndarray | None = None, metadata: dict | None = None) -> PersonModel:
    """Fit the classifier on ``rows`` of ``data`` (all by default) with features ``names``.

    Rows labelled −1 and rows the gate stops are not fitted on; they still give the
    temporal stage its context. Nothing outside ``rows`` is looked at.
    """
    if params.classifier not in ("forest", "svdd"):
        raise ConfigError(f"classifier must be forest or svdd, not {params.classifier!r}")
    sub = data if rows is None else data.subset(np.asarray(rows))
    X, y = columns(sub, names), sub.y
    ok = params.gate.passes(sub.size, sub.width)
    fit_rows = np.flatnonzero(((y >= 0) | params.unlabelled_as_negative) & ok)
    y_fit = np.where(y == 1, 1, 0)
    if len(fit_rows) == 0 or y_fit[fit_rows].min() == y_fit[fit_rows].max():
        raise ModelError("training needs both person and non-person segments (after the gate)")
    mean, scale = standardisation(X[fit_rows])
    fitter = _Fitter(params, (X - mean) / scale, y_fit)
    clf = fitter.fit(fit_rows, params.trees)
    meta = {"classifier": params.classifier, "segments": int(len(sub)), "positives": int(np.sum(y == 1)),
            "seed": params.seed, **(metadata or {})}
    model = PersonModel(clf, tuple(names), mean, scale, 0.5 if params.classifier == "forest" else 0.0, pre, seg,
                        metadata=meta, gate=params.gate)
    rule = params.threshold if isinstance(params.threshold, str) else None
    if params.temporal is None and rule is None:
        model.threshold = model.threshold if params.threshold is None else float(params.threshold)
        return model
    fold = inner_folds(sub, params)
    oof = _out_of_fold(fold, ok, fit_rows, y_fit, params.inner_folds,
                       lambda train, test: _predict(fitter.fit(train, params.inner_trees), fitter.Z[test]))
    if params.temporal is not None:
        cfg = params.temporal
        ctx = dataset_columns(sub.centroid, oof, sub.recording, sub.scan, sub.stamp_ns, cfg)
        F2 = np.column_stack([X, oof, ctx])
        model.temporal = TemporalStage(train_forest(F2[fit_rows], y_fit[fit_rows], n_trees=params.trees,
                                                    class_weight=params.class_weight, seed=params.seed), cfg)
        model.threshold = 0.5
        meta["temporal"] = True
        if rule is not None:
            oof = _out_of_fold(fold, ok, fit_rows, y_fit, params.inner_folds, lambda train, test: train_forest(
                F2[train], y_fit[train], n_trees=params.inner_trees, class_weight=params.class_weight,
                seed=params.seed).predict_proba(F2[test]))
        elif params.threshold is not None:
            model.threshold = float(params.threshold)
    if rule is not None:
        lab = y >= 0
        model.threshold = choose_threshold(y[lab], np.where(ok, oof, -np.inf)[lab], rule)
        meta["threshold_rule"] = rule
    return model


def split_indices(data: SegmentDataset, split: str, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Train/test index pairs: ``7:3`` (any ``a:b``), ``kfold:K``, ``loro`` (leave one recording out) or
    ``blocks:K`` (fold k = the k-th of K equal time blocks of every recording: whole scans stay together, so
    the temporal stage sees complete scans; use it or ``loro`` for temporal models — random splits scatter a
    scan's segments over train and test and leave the test segments without their neighbours)."""
    from sklearn.model_selection import StratifiedKFold, train_test_split

    idx = np.arange(len(data))
    if split.startswith("blocks:"):
        try:
            k = int(split.split(":", 1)[1])
        except ValueError:
            raise ConfigError(f"split must be like blocks:5, not {split!r}") from None
        if k < 2:
            raise ConfigError("blocks:K needs K ≥ 2")
        fold = block_folds(data, idx, k)
        return [(idx[fold != f], idx[fold == f]) for f in range(k)]
    if split == "loro":
        if len(data.recordings) < 2:
            raise ConfigError("leave-one-recording-out needs at least two recordings")
        return [(idx[data.recording != r], idx[data.recording == r]) for r in range(len(data.recordings))]
    if split.startswith("kfold:"):
        k = int(split.split(":", 1)[1])
        skf = StratifiedKFold(n_splits=k, shuffle=True, random_state=seed)
        return [(a, b) for a, b in skf.split(idx.reshape(-1, 1), data.y)]
    try:
        a, b = (float(v) for v in split.split(":"))
    except ValueError:
        raise ConfigError(f"split must be like 7:3, kfold:5, blocks:5 or loro, not {split!r}") from None
    tr, te = train_test_split(idx, test_size=b / (a + b), stratify=data.y, random_state=seed)
    return [(np.sort(tr), np.sort(te))]


@dataclass
class Evaluation:
    """Scores of every test segment (pooled over folds) and the metrics."""

    labels: np.ndarray
    scores: np.ndarray
    preds: np.ndarray
    rows: np.ndarray
    report: dict[str, Any]
    unlabelled_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    unlabelled_scores: np.ndarray = field(default_factory=lambda: np.zeros(0))


def summarise(y: np.ndarray, score: np.ndarray, pred: np.ndarray) -> dict[str, Any]:
    """Accuracy, precision, recall, F1, FPR, counts and AUC."""
    out = scores_at(y, pred)
    out["auc"] = roc_auc(y, score)
    out["n"] = int(len(y))
    out["positives"] = int(np.sum(y == 1))
    return out


def cross_validate(data: SegmentDataset, names: tuple[str, ...], params: TrainParams, pre: PreprocessConfig,
                   seg: SegmentConfig, split: str,
                   folds: list[tuple[np.ndarray, np.ndarray]] | None = None) -> Evaluation:
    """Train on each split's train part, score its test part; metrics per fold and pooled.

    ``folds`` (train rows, test rows) replaces ``split``'s. Test rows are scored on
    their own (:meth:`PersonModel.score_dataset` of the test part only), so the
    temporal stage never sees a training segment; rows labelled −1 are context,
    not scored in the metrics.
    """
    ys, ss, ps, rs, reports, urs, uss = [], [], [], [], [], [], []
    pairs = folds if folds is not None else split_indices(data, split, params.seed)
    for k, (tr, te) in enumerate(pairs):
        model = train_model(data, names, params, pre, seg, rows=tr)
        lab = data.y[te] >= 0
        s_all = model.score_dataset(data.subset(te))
        urs.append(te[~lab]), uss.append(s_all[~lab])
        s = s_all[lab]
        te = te[lab]
        p = (s >= model.threshold).astype(np.int64)
        fold = summarise(data.y[te], s, p)
        fold["threshold"] = float(model.threshold)
        s_tr = model.score_dataset(data.subset(tr))
        lab_tr = data.y[tr] >= 0
        fold["train_accuracy"] = float(np.mean((s_tr[lab_tr] >= model.threshold) == (data.y[tr][lab_tr] == 1)))
        if split == "loro" and folds is None:
            fold["recording"] = data.recordings[k]
        reports.append(fold)
        ys.append(data.y[te]), ss.append(s), ps.append(p), rs.append(te)
    y, s, p, r = (np.concatenate(v) for v in (ys, ss, ps, rs))
    report = {"split": split if folds is None else "custom", "features": list(names), "classifier": params.classifier,
              "temporal": params.temporal is not None, "pooled": summarise(y, s, p), "folds": reports}
    return Evaluation(y, s, p, r, report, np.concatenate(urs), np.concatenate(uss))
