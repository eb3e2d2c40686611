"""A temporal legs model on a real bag: live detection reproduces offline scoring exactly."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.io.reader import open_recording
from pomona.people.dataset import dataset_from_labels
from pomona.people.detector import PersonDetector
from pomona.people.features import resolve_feature_names
from pomona.people.gate import LEG_GATE
from pomona.people.model import PersonModel
from pomona.people.preprocess import PreprocessConfig
from pomona.people.segment import SegmentConfig
from pomona.people.temporal import TemporalConfig
from pomona.people.train import TrainParams, train_model
from tests.conftest import REAL_DATA

BAG = REAL_DATA / "leg_tracker" / "positive_1_extracted.bag"
pytestmark = pytest.mark.real


def test_live_detector_equals_offline_scores(tmp_path):
    if not BAG.is_file():
        pytest.skip(f"real data not found at {BAG}")
    pre, seg = PreprocessConfig(fov_min_deg=None, fov_max_deg=None), SegmentConfig(delta=0.13)
    names = resolve_feature_names("legs")
    data = dataset_from_labels(BAG, names, preprocess_cfg=pre, segment_cfg=seg)
    params = TrainParams(trees=8, inner_trees=4, class_weight=None, gate=LEG_GATE, threshold="best-f1",
                         temporal=TemporalConfig())
    model = train_model(data, names, params, pre, seg)
    path = model.save(tmp_path / "legs.npz")
    loaded = PersonModel.load(path)
    assert loaded.temporal is not None and loaded.gate == LEG_GATE and loaded.threshold == model.threshold
    offline = loaded.score_dataset(data)
    det = PersonDetector(path)
    live = []
    with open_recording(BAG) as rec:
        for scan in rec.scans("/training_scan"):
            ps, sg = det.preprocessed_segments(scan)
            if len(sg):
                live.append(det.score_segments(sg, ps)[1])
    np.testing.assert_array_equal(np.concatenate(live), offline)
    # gated segments score −∞ and are never detected
    assert np.all(offline[~LEG_GATE.passes(data.size, data.width)] == -np.inf)
    # the second stage uses its context: scans fed backwards (each resets the history) score differently
    det.reset()
    with open_recording(BAG) as rec:
        scans = list(rec.scans("/training_scan"))[:60]
    a = [det.score_segments(*reversed(det.preprocessed_segments(s)))[1] for s in scans]
    det.reset()
    b = [det.score_segments(*reversed(det.preprocessed_segments(s)))[1] for s in scans[::-2]][::-1]
    assert len(b) == 30 and not all(np.array_equal(x, y) for x, y in zip(a[1::2], b))
