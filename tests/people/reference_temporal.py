"""The legs detector's per-scan path as it was before the issue-4 speed-up, kept as the reference.

Unchanged copies (except for names) of ``pomona.people.context`` (``end_widths``,
``jump_distances``, ``context_features``), ``pomona.people.temporal`` (``scan_columns``,
``History``), ``ForestArrays.predict_proba``, ``PersonDetector.score_segments`` /
``detect`` and ``PeopleTracker.people`` at the commit before the fast paths. The
fast implementations must give the same numbers, bit for bit
(``tests/people/test_temporal_speed_equivalence.py``), and
``benchmarks/bench_pipeline_real.py`` times them side by side.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from pomona.errors import ModelError
from pomona.people.context import COUNT_RADIUS_M, CONTEXT_FEATURES, leg_sized
from pomona.people.features_arras import ARRAS_FEATURES, arras_features
from pomona.people.features_torso import TORSO_FEATURES, torso_features
from pomona.people.model import PersonModel
from pomona.people.preprocess import preprocess
from pomona.people.segment import segment_scan
from pomona.people.temporal import TemporalConfig
from pomona.types import Detection, LaserScan, Segments


# ---------------------------------------------------------------- context.py
def end_widths(seg: Segments) -> np.ndarray:
    """End-to-end width |p_n − p_1| of every segment."""
    if not len(seg):
        return np.zeros(0)
    return np.linalg.norm(seg.points[seg.stops - 1] - seg.points[seg.starts], axis=1)


def jump_distances(seg: Segments, scan: LaserScan) -> tuple[np.ndarray, np.ndarray]:
    """Range of the nearest valid beam outside each end minus the end's own range (Arras feature 12)."""
    r = np.where(scan.valid_mask(), scan.ranges, np.nan).astype(float)
    valid = np.flatnonzero(np.isfinite(r))
    b0, b1 = seg.beams[seg.starts], seg.beams[seg.stops - 1]
    p0, p1 = np.searchsorted(valid, b0), np.searchsorted(valid, b1)
    far = float(scan.range_max)
    left = np.where(p0 > 0, r[valid[np.maximum(p0 - 1, 0)]], far)
    right = np.where(p1 < len(valid) - 1, r[valid[np.minimum(p1 + 1, len(valid) - 1)]], far)
    return left - r[b0], right - r[b1]


def context_features(seg: Segments, scan: LaserScan) -> np.ndarray:
    """The ``(len(seg), 8)`` matrix of :data:`CONTEXT_FEATURES` for the segments of one scan."""
    m = len(seg)
    out = np.zeros((m, len(CONTEXT_FEATURES)))
    if m == 0:
        return out
    out[:, 0], out[:, 1] = jump_distances(seg, scan)
    c = seg.centroids()
    sizes, widths = seg.sizes, end_widths(seg)
    d = np.linalg.norm(c[:, None, :] - c[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    d = np.minimum(d, COUNT_RADIUS_M)
    out[:, 2] = d.min(axis=1) if m > 1 else COUNT_RADIUS_M
    out[:, 7] = np.sum(d < COUNT_RADIUS_M, axis=1)
    legs = leg_sized(sizes, widths)
    dl = np.where(legs[None, :], d, COUNT_RADIUS_M)
    j = np.argmin(dl, axis=1)
    near = dl[np.arange(m), j]
    has = near < COUNT_RADIUS_M
    rng = np.linalg.norm(c, axis=1)
    out[:, 3] = near
    out[:, 4] = np.where(has, widths[j], -1.0)
    out[:, 5] = np.where(has, sizes[j], -1.0)
    out[:, 6] = np.where(has, rng[j] - rng, 0.0)
    return out


def compute_features(seg: Segments, names: tuple[str, ...], scan: LaserScan | None = None) -> np.ndarray:
    """``pomona.people.features.compute_features`` with the reference context features."""
    out = np.zeros((len(seg), len(names)))
    torso = arras = context = None
    for j, name in enumerate(names):
        if name in TORSO_FEATURES:
            torso = torso_features(seg) if torso is None else torso
            out[:, j] = torso[:, TORSO_FEATURES.index(name)]
        elif name.startswith("arras.") and name[6:] in ARRAS_FEATURES:
            arras = arras_features(seg) if arras is None else arras
            out[:, j] = arras[:, ARRAS_FEATURES.index(name[6:])]
        elif name.startswith("context.") and name[8:] in CONTEXT_FEATURES:
            context = context_features(seg, scan) if context is None else context
            out[:, j] = context[:, CONTEXT_FEATURES.index(name[8:])]
        else:
            raise ValueError(name)
    return out


# ---------------------------------------------------------------- temporal.py
Frame = tuple[int, np.ndarray, np.ndarray]


def scan_columns(centroids: np.ndarray, scores: np.ndarray, stamp_ns: int, previous: list[Frame | None],
                 cfg: TemporalConfig) -> np.ndarray:
    """Context columns ``(m, 1 + 2·lags)`` of one scan; ``previous[L-1]`` is the L-th previous non-empty scan or None."""
    c, s = np.asarray(centroids, float), np.asarray(scores, float)
    m = len(s)
    out = np.empty((m, cfg.n_columns()))
    if m == 0:
        return out
    d = np.linalg.norm(c[:, None, :] - c[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    out[:, 0] = np.max(np.where(d < cfg.pair_radius, s[None, :], 0.0), axis=1, initial=0.0)
    for L in range(1, cfg.lags + 1):
        prev = previous[L - 1] if L - 1 < len(previous) else None
        col = 2 * L - 1
        if prev is None or abs(stamp_ns - prev[0]) / 1e9 > cfg.max_gap_s * L:
            out[:, col], out[:, col + 1] = -1.0, -1.0
            continue
        dp = np.linalg.norm(c[:, None, :] - np.asarray(prev[1], float)[None, :, :], axis=2)
        near = dp < cfg.track_radius * np.sqrt(L)
        sp = np.asarray(prev[2], float)
        best = np.max(np.where(near, sp[None, :], 0.0), axis=1, initial=0.0)
        top = near & (sp[None, :] == best[:, None])
        disp = np.min(np.where(top, dp, np.inf), axis=1, initial=np.inf)
        out[:, col], out[:, col + 1] = best, np.where(np.isfinite(disp), disp, -1.0)
    return out


class History:
    """The last ``lags`` non-empty scans of one sensor, for live second-stage scoring."""

    def __init__(self, cfg: TemporalConfig) -> None:
        self.cfg = cfg
        self.frames: deque[Frame] = deque(maxlen=cfg.lags)

    def columns(self, centroids: np.ndarray, scores: np.ndarray, stamp_ns: int) -> np.ndarray:
        return scan_columns(centroids, scores, stamp_ns, list(reversed(self.frames)), self.cfg)

    def push(self, centroids: np.ndarray, scores: np.ndarray, stamp_ns: int) -> None:
        if len(scores):
            self.frames.append((int(stamp_ns), np.asarray(centroids, float), np.asarray(scores, float)))

    def reset(self) -> None:
        self.frames.clear()


# ---------------------------------------------------------------- forest.py
def forest_predict_proba(forest, X: np.ndarray) -> np.ndarray:
    """``ForestArrays.predict_proba`` as it was before the issue-4 speed-up (no compaction)."""
    X = np.atleast_2d(np.asarray(X, float))
    if X.shape[1] != forest.n_features:
        raise ModelError(f"the forest expects {forest.n_features} features, got {X.shape[1]}")
    rows = X.shape[0]
    if rows == 0:
        return np.zeros(0)
    n = forest.left.size
    leaf = forest.left < 0
    node = np.arange(n, dtype=np.intp)
    child = np.empty(2 * n, np.intp)
    child[0::2] = 2 * np.where(leaf, node, forest.right)
    child[1::2] = 2 * np.where(leaf, node, forest.left)
    feature = np.repeat(np.where(leaf, 0, forest.feature).astype(np.intp), 2)
    threshold = np.repeat(np.asarray(forest.threshold, np.float64), 2)
    roots = 2 * forest.roots.astype(np.intp)
    values = X.ravel()
    first = np.arange(0, rows * forest.n_features, forest.n_features, dtype=np.intp)
    offset = np.broadcast_to(first, (roots.size, rows)).ravel()
    state = np.repeat(roots, rows)
    for _ in range(forest.depth):
        f = feature.take(state)
        f += offset
        state += values.take(f) <= threshold.take(state)
        state = child.take(state)
    return forest.prob.take(state >> 1).reshape(roots.size, rows).mean(axis=0)


class _ReferenceTables:
    """The tables of :func:`forest_predict_proba`, built once per forest (timing the old path fairly)."""

    def __init__(self, forest) -> None:
        n = forest.left.size
        leaf = forest.left < 0
        node = np.arange(n, dtype=np.intp)
        self.child = np.empty(2 * n, np.intp)
        self.child[0::2] = 2 * np.where(leaf, node, forest.right)
        self.child[1::2] = 2 * np.where(leaf, node, forest.left)
        self.feature = np.repeat(np.where(leaf, 0, forest.feature).astype(np.intp), 2)
        self.threshold = np.repeat(np.asarray(forest.threshold, np.float64), 2)
        self.roots = 2 * forest.roots.astype(np.intp)
        self.forest = forest

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, float))
        f0 = self.forest
        if X.shape[1] != f0.n_features:
            raise ModelError(f"the forest expects {f0.n_features} features, got {X.shape[1]}")
        rows = X.shape[0]
        if rows == 0:
            return np.zeros(0)
        child, feature, threshold, roots = self.child, self.feature, self.threshold, self.roots
        values = X.ravel()
        first = np.arange(0, rows * f0.n_features, f0.n_features, dtype=np.intp)
        offset = np.broadcast_to(first, (roots.size, rows)).ravel()
        state = np.repeat(roots, rows)
        for _ in range(f0.depth):
            f = feature.take(state)
            f += offset
            state += values.take(f) <= threshold.take(state)
            state = child.take(state)
        return f0.prob.take(state >> 1).reshape(roots.size, rows).mean(axis=0)


# ---------------------------------------------------------------- detector.py / pipeline.py
class ReferenceDetector:
    """``PersonDetector`` as it was: the same model, the reference stages above."""

    def __init__(self, model: PersonModel | str) -> None:
        self.model = model if isinstance(model, PersonModel) else PersonModel.load(model)
        self.threshold = self.model.threshold
        self.history = History(self.model.temporal.config) if self.model.temporal is not None else None
        self._last_stamp: int | None = None
        self._first = _ReferenceTables(self.model.classifier) if self.model.kind == "forest" else None
        self._second = _ReferenceTables(self.model.temporal.classifier) if self.model.temporal is not None else None

    def _score(self, X: np.ndarray) -> np.ndarray:
        m = self.model
        Z = m.standardise(X)
        if Z.shape[0] == 0:
            return np.zeros(0)
        return self._first.predict_proba(Z) if self._first is not None else m.classifier.decision_function(Z)

    def _first_stage(self, X, sizes, widths):
        ok = self.model.gate.passes(sizes, widths)
        s = np.zeros(len(ok))
        if ok.any():
            s[ok] = self._score(np.asarray(X)[ok])
        return s

    def preprocessed_segments(self, scan: LaserScan) -> tuple[LaserScan, Segments]:
        ps = preprocess(scan, self.model.preprocess)
        return ps, segment_scan(ps, self.model.segment)

    def score_segments(self, seg: Segments, scan: LaserScan | None = None) -> tuple[np.ndarray, np.ndarray]:
        m = self.model
        X = compute_features(seg, m.feature_names, scan)
        s1 = self._first_stage(X, seg.sizes, end_widths(seg))
        gated = ~m.gate.passes(seg.sizes, end_widths(seg))
        if self.history is None:
            return X, np.where(gated, -np.inf, s1)  # gated segments: −∞ (GATED_SCORE), as the detector now says
        if self._last_stamp is not None and seg.stamp_ns < self._last_stamp:
            self.history.reset()
        self._last_stamp = seg.stamp_ns
        c = seg.centroids()
        ctx = self.history.columns(c, s1, seg.stamp_ns)
        s2 = self._second.predict_proba(np.column_stack([X, s1, ctx])) if len(s1) else np.zeros(0)
        s = np.where(gated, -np.inf, s2)
        self.history.push(c, s1, seg.stamp_ns)
        return X, s

    def detect(self, scan: LaserScan) -> list[Detection]:
        ps, seg = self.preprocessed_segments(scan)
        if len(seg) == 0:
            return []
        X, s = self.score_segments(seg, ps)
        centres = seg.centroids()
        hits = np.flatnonzero(s >= self.threshold)
        hits = hits[np.argsort(-s[hits], kind="stable")]
        return [Detection(scan.stamp_ns, scan.frame_id, float(centres[i, 0]), float(centres[i, 1]), float(s[i]), int(i), X[i])
                for i in hits]

    def people(self, scan: LaserScan) -> np.ndarray:
        """``PeopleTracker.people``'s leg detections ``(N, 3)`` as they were built (Detection objects, then an array)."""
        found = self.detect(scan)
        return np.array([[d.x, d.y, d.score] for d in found]).reshape(-1, 3)
