"""``PersonDetector``: preprocess → segment → features → classifier → detections, as its model says.

The detections' position is the centroid of the segment's points (the visible
surface of the torso or leg, which lies in front of the body's centre by about
half its depth).

With a temporal model the detector is stateful: it keeps the first-stage scores of
the last few scans (:class:`~pomona.people.temporal.History`) and must see one
sensor's scans in time order; a scan older than the previous one resets the
history (a bag played again), and :meth:`PersonDetector.reset` does so by hand.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pomona.people.context import end_widths
from pomona.people.features import compute_features
from pomona.people.model import PersonModel
from pomona.people.temporal import History
from pomona.people.preprocess import preprocess
from pomona.people.segment import segment_scan
from pomona.types import Detection, LaserScan, Segments


class PersonDetector:
    """Detect people in single scans with a :class:`PersonModel` (its own preprocessing and segmentation).

    ``model`` is a :class:`PersonModel`, a model file, or a shipped model's name (``torso``, ``legs``).
    """

    def __init__(self, model: PersonModel | str | Path, threshold: float | None = None) -> None:
        self.model = model if isinstance(model, PersonModel) else PersonModel.load(model)
        self.threshold = self.model.threshold if threshold is None else float(threshold)
        self.history = History(self.model.temporal.config) if self.model.temporal is not None else None
        self._last_stamp: int | None = None

    def reset(self) -> None:
        """Forget the scans seen so far (temporal models)."""
        if self.history is not None:
            self.history.reset()
        self._last_stamp = None

    def preprocessed_segments(self, scan: LaserScan) -> tuple[LaserScan, Segments]:
        """The preprocessed scan and its segments, as the model was trained on them."""
        ps = preprocess(scan, self.model.preprocess)
        return ps, segment_scan(ps, self.model.segment)

    def segments(self, scan: LaserScan) -> Segments:
        """The scan's segments as the model was trained on them."""
        return self.preprocessed_segments(scan)[1]

    def score_segments(self, seg: Segments, scan: LaserScan | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Features and final scores of every segment (``scan``: the preprocessed scan, for context features).

        With a temporal model this advances the history: call it once per scan, in order.
        """
        m = self.model
        X = compute_features(seg, m.feature_names, scan)
        s1 = m.first_stage(X, seg.sizes, end_widths(seg))
        if self.history is None:
            return X, s1
        if self._last_stamp is not None and seg.stamp_ns < self._last_stamp:
            self.history.reset()
        self._last_stamp = seg.stamp_ns
        c = seg.centroids()
        ctx = self.history.columns(c, s1, seg.stamp_ns)
        s = np.where(m.gate.passes(seg.sizes, end_widths(seg)), m.temporal.score(X, s1, ctx), 0.0)
        self.history.push(c, s1, seg.stamp_ns)
        return X, s

    def detect(self, scan: LaserScan) -> list[Detection]:
        """People in ``scan``: segments scoring at or above the threshold, best first."""
        ps, seg = self.preprocessed_segments(scan)
        if len(seg) == 0:
            return []
        X, s = self.score_segments(seg, ps)
        centres = seg.centroids()
        hits = np.flatnonzero(s >= self.threshold)
        hits = hits[np.argsort(-s[hits], kind="stable")]
        return [Detection(scan.stamp_ns, scan.frame_id, float(centres[i, 0]), float(centres[i, 1]), float(s[i]), int(i), X[i])
                for i in hits]
