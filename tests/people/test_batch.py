"""Batch detection over many scans gives, scan by scan, exactly what the per-scan pipeline gives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pomona.people.batch import batch_features, detect_batch, segment_batch
from pomona.people.detector import PersonDetector
from pomona.people.features import compute_features, resolve_feature_names
from pomona.people.forest import train_forest
from pomona.people.model import PersonModel, standardisation
from pomona.people.preprocess import PreprocessConfig, preprocess, preprocess_ranges
from pomona.people.segment import SegmentConfig, segment_scan, segment_stack
from pomona.people.svdd import SVDD
from pomona.types import LaserScan
from tests.people.test_fast_equals_reference import PRE, SEG, assert_same_segments, random_scan, sim_scans


@pytest.fixture(scope="module")
def simulated() -> list[LaserScan]:
    """Kitchen scans (1,081 beams) then citrus-row scans, where the shipped models find the workers."""
    return sim_scans("kitchen-counting", 7, 2) + sim_scans("citrus-following", 8, 2)


def mixed_scans(seed: int) -> list[LaserScan]:
    """Runs of scans of several geometries (270°, 360°, other beam counts), with empty and all-invalid ones."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(6):
        n, fov = int(rng.choice([0, 1, 7, 120, 361])), float(rng.choice([270.0, 360.0]))
        for _ in range(int(rng.integers(1, 5))):
            s = random_scan(rng, n=n, fov_deg=fov)
            if rng.uniform() < 0.2:
                s = LaserScan(np.full(n, np.nan, np.float32), s.angle_min, s.angle_increment, 0.05, 30.0)
            out.append(s)
    ring = np.full(360, 4.0, np.float32)
    ring[100:250] = np.nan  # one object across the seam of a 360° scan
    out += [LaserScan(ring, -math.pi, 2 * math.pi / 360, 0.05, 30.0)] * 2
    return out


# ---------------------------------------------------------------- stages
@pytest.mark.parametrize("pre", PRE[:4], ids=lambda c: f"w{c.median_window}-{c.fov_min_deg}-{c.max_range}")
def test_preprocess_ranges_equals_preprocess(pre, simulated):
    kitchen = [s for s in simulated if s.n_beams == simulated[0].n_beams]
    got = preprocess_ranges(np.stack([s.ranges for s in kitchen]), kitchen[0], pre)
    np.testing.assert_array_equal(got, np.stack([preprocess(s, pre).ranges for s in kitchen]))


@pytest.mark.parametrize("cfg", SEG, ids=lambda c: f"{c.method}-{c.min_points}-{c.max_points}-{c.delta}")
def test_segment_batch_equals_segment_scan(cfg, simulated):
    pre = PreprocessConfig(fov_min_deg=None, fov_max_deg=None)
    for scans in (simulated[:12], mixed_scans(1), mixed_scans(2), [], simulated[:1]):
        batch = segment_batch(scans, pre, cfg)
        assert len(batch) == len(scans) and batch.seg_bounds[-1] == len(batch.segments)
        for i, scan in enumerate(scans):
            assert_same_segments(batch.scan(i), segment_scan(preprocess(scan, pre), cfg))


def test_segment_stack_rejects_dbscan(simulated):
    with pytest.raises(ValueError, match="DBSCAN"):
        segment_stack(np.stack([simulated[0].ranges]), simulated[0], SegmentConfig(method="dbscan"))


@pytest.mark.parametrize("spec", ["all", "arras", "gdk", ("arras.iav", "depth", "arras.avg_median_dev")])
def test_batch_features_equal_compute_features(spec, simulated):
    names = resolve_feature_names(spec)
    pre = PreprocessConfig(fov_min_deg=None, fov_max_deg=None)
    for scans in (simulated, mixed_scans(3)):
        for cfg in (SegmentConfig(), SegmentConfig(min_points=1)):
            batch = segment_batch(scans, pre, cfg)
            X = batch_features(batch, names)
            assert X.shape == (len(batch.segments), len(names))
            for i in range(len(scans)):
                s0, s1 = batch.seg_bounds[i], batch.seg_bounds[i + 1]
                np.testing.assert_array_equal(X[s0:s1], compute_features(batch.scan(i), names))


# ---------------------------------------------------------------- detections
def assert_same_detections(a, b) -> None:
    assert len(a) == len(b)
    for da, db in zip(a, b):
        assert (da.stamp_ns, da.frame_id, da.x, da.y, da.score, da.segment) == (
            db.stamp_ns, db.frame_id, db.x, db.y, db.score, db.segment)
        np.testing.assert_array_equal(da.features, db.features)


def trained(simulated, classifier: str) -> PersonModel:
    names = resolve_feature_names("all")
    pre = PreprocessConfig(fov_min_deg=None, fov_max_deg=None)
    X = np.vstack([compute_features(segment_scan(preprocess(s, pre)), names) for s in simulated[::3]])
    y = ((X[:, 1] > 0.1) & (X[:, 1] < 0.6) & (X[:, 2] > 0.03)).astype(int)  # stand-in labels: torso-sized arcs
    mean, scale = standardisation(X)
    Z = (X - mean) / scale
    clf = train_forest(Z, y, n_trees=20) if classifier == "forest" else SVDD(0.5, 0.5, 2.0).fit(Z[:300], y[:300])
    return PersonModel(clf, names, mean, scale, threshold=0.3 if classifier == "forest" else -0.5, preprocess=pre)


@pytest.mark.parametrize("model", ["torso", "legs", "forest", "svdd", "gated"])
def test_detect_batch_equals_person_detector(model, simulated):
    import dataclasses

    from pomona.people.gate import GateConfig

    if model == "gated":  # the shape gate applies in the batch too
        m = dataclasses.replace(trained(simulated, "forest"), gate=GateConfig(min_points=8, max_width=0.5))
    else:
        m = trained(simulated, model) if model in ("forest", "svdd") else PersonModel.load(model)
    det = PersonDetector(m)
    scans = simulated + mixed_scans(4)[:5] if model == "legs" else simulated
    expect = [det.detect(s) for s in scans]
    assert sum(map(len, expect)) > 0  # the comparison is not vacuous
    for chunk in (1, 5, 8, 1000):
        got = detect_batch(scans, m, chunk=chunk)
        assert len(got) == len(scans)
        for a, b in zip(expect, got):
            assert_same_detections(a, b)
    det_low = PersonDetector(m, threshold=0.05)  # one detector: a temporal model remembers the scans before
    low = [det_low.detect(s) for s in scans[:6]]
    for a, b in zip(low, detect_batch(scans[:6], m, threshold=0.05)):
        assert_same_detections(a, b)


def test_detect_batch_of_nothing():
    assert detect_batch([], "legs") == []
    empty = LaserScan(np.full(30, np.nan, np.float32), -1.0, 0.05, 0.05, 30.0)
    assert detect_batch([empty, empty], "legs") == [[], []]
