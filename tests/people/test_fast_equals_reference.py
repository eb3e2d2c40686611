"""The fast stages give the numbers of the straightforward ones (``reference_stages.py``), bit for bit.

Issue 3 benchmark 4 rewrote preprocessing, segmentation, both feature families and
the forest traversal for speed; every result is compared here with the previous
implementation on simulated scans, random scans (invalid ranges, 270° and 360°
fields of view, every segmentation method) and random point sets, including the
degenerate cases (empty and all-invalid scans, 1- and 2-point segments, repeated
and collinear points).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.ensemble import RandomForestClassifier

from pomona.people.features_arras import arras_features
from pomona.people.features_torso import torso_features
from pomona.people.forest import ForestArrays
from pomona.people.preprocess import PreprocessConfig, median3_valid, median_filter_ranges, preprocess
from pomona.people.segment import SegmentConfig, segment_scan
from pomona.people.segment_arrays import SegmentArrays
from pomona.sim.recorder import Simulation
from pomona.sim.scenario import load_scenario
from pomona.types import LaserScan, Segments
from tests.people import reference_stages as ref

PRE = [PreprocessConfig(), PreprocessConfig(fov_min_deg=None, fov_max_deg=None),
       PreprocessConfig(fov_min_deg=-30, fov_max_deg=100, median_window=1),
       PreprocessConfig(fov_min_deg=None, fov_max_deg=None, median_window=5, max_range=6.0),
       PreprocessConfig(fov_min_deg=-120, fov_max_deg=None, median_window=7)]
SEG = [SegmentConfig(), SegmentConfig(min_points=1), SegmentConfig(method="adaptive"),
       SegmentConfig(method="adaptive", min_points=1, max_points=40), SegmentConfig(delta=0.05, min_points=2),
       SegmentConfig(method="dbscan", dbscan_eps=0.1, dbscan_min_samples=3)]


def sim_scans(scenario: str, seed: int, step: int) -> list[LaserScan]:
    sim = Simulation(load_scenario(scenario), seed=seed, duration=2.0)
    p = sim.profile
    return [LaserScan(sim.cast_scan(float(t)).ranges, p.angle_min, p.angle_increment, p.range_min, p.range_max,
                      stamp_ns=int(t * 1e9)) for t in sim.scan_times[::step]]


@pytest.fixture(scope="module")
def simulated() -> list[LaserScan]:
    """1,081-beam kitchen scans (people walking between counters) and 270° citrus-row scans."""
    return sim_scans("kitchen-counting", 5, 4) + sim_scans("citrus-following", 6, 8)


def random_scan(rng: np.random.Generator, n: int | None = None, fov_deg: float | None = None) -> LaserScan:
    """Objects (walls, arcs, clutter) at random ranges, with NaN, inf, zero, negative and too-far returns."""
    n = int(rng.integers(0, 400)) if n is None else n
    fov = math.radians(fov_deg if fov_deg is not None else rng.choice([90.0, 270.0, 360.0]))
    inc = fov / max(n, 1) if fov >= 2 * math.pi - 1e-9 else fov / max(n - 1, 1)
    r = np.full(n, np.nan)
    i = 0
    while i < n:
        k = int(rng.integers(1, 40))
        kind = rng.integers(0, 4)
        base = rng.uniform(0.3, 12.0)
        if kind == 0:  # wall
            r[i:i + k] = base + np.linspace(0, rng.uniform(-1, 1), k)[: n - i]
        elif kind == 1:  # arc (a leg or a torso)
            t = np.linspace(-1, 1, k)[: n - i]
            r[i:i + k] = base - rng.uniform(0.05, 0.3) * np.sqrt(1 - t * t)
        elif kind == 2:  # clutter
            r[i:i + k] = base + rng.normal(0, 0.3, k)[: n - i]
        else:  # invalid returns
            r[i:i + k] = rng.choice([np.nan, np.inf, -np.inf, 0.0, -1.0, 0.01, 99.0], k)[: n - i]
        i += k
    if n and rng.uniform() < 0.3:  # repeated ranges: identical points
        j = int(rng.integers(0, n))
        r[j:j + 5] = r[j]
    return LaserScan(r.astype(np.float32), -fov / 2, inc, 0.05, 30.0, stamp_ns=int(rng.integers(0, 10**12)))


def random_scans(seed: int, count: int) -> list[LaserScan]:
    rng = np.random.default_rng(seed)
    out = [random_scan(rng) for _ in range(count)]
    out += [random_scan(rng, n=0), random_scan(rng, n=1), random_scan(rng, n=2, fov_deg=360.0),
            LaserScan(np.full(50, np.nan, np.float32), -1.0, 0.04, 0.05, 30.0),
            LaserScan(np.full(90, np.inf, np.float32), -math.pi, 2 * math.pi / 90, 0.05, 30.0),
            LaserScan(np.full(360, 4.0, np.float32), -math.pi, 2 * math.pi / 360, 0.05, 30.0)]  # a ring: seam join
    return out


def assert_same_segments(a: Segments, b: Segments) -> None:
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.beams, b.beams)
    np.testing.assert_array_equal(a.starts, b.starts)
    assert (a.stamp_ns, a.frame_id) == (b.stamp_ns, b.frame_id)


# ---------------------------------------------------------------- preprocess
def test_median3_equals_the_general_filter_rounded_to_float32():
    rng = np.random.default_rng(0)
    for _ in range(200):
        r = rng.uniform(0.05, 30, int(rng.integers(0, 60))).astype(np.float32)
        valid = rng.uniform(size=r.size) > rng.uniform(0, 1)
        expect = np.where(valid, median_filter_ranges(r, valid, 3), np.inf).astype(np.float32)
        np.testing.assert_array_equal(median3_valid(r, valid), expect)


@pytest.mark.parametrize("cfg", PRE, ids=lambda c: f"w{c.median_window}-fov{c.fov_min_deg}-{c.fov_max_deg}-max{c.max_range}")
def test_preprocess_equals_reference(cfg, simulated):
    for scan in simulated + random_scans(1, 40):
        a, b = ref.preprocess(scan, cfg), preprocess(scan, cfg)
        assert a.ranges.dtype == b.ranges.dtype == np.float32
        np.testing.assert_array_equal(a.ranges, b.ranges)
        assert (a.angle_min, a.angle_increment, a.range_min, a.range_max, a.stamp_ns, a.frame_id) == (
            b.angle_min, b.angle_increment, b.range_min, b.range_max, b.stamp_ns, b.frame_id)


def test_fov_mask_is_a_fresh_writable_array():
    from pomona.people.preprocess import fov_mask

    scan = random_scan(np.random.default_rng(2), n=100, fov_deg=360.0)
    m = fov_mask(scan, -90.0, 90.0)
    np.testing.assert_array_equal(m, ref.fov_mask(scan, -90.0, 90.0))
    m[:] = False  # the cached mask is not touched
    np.testing.assert_array_equal(fov_mask(scan, -90.0, 90.0), ref.fov_mask(scan, -90.0, 90.0))


# ---------------------------------------------------------------- segmentation
@pytest.mark.parametrize("cfg", SEG, ids=lambda c: f"{c.method}-{c.min_points}-{c.max_points}-{c.delta}")
def test_segment_scan_equals_reference(cfg, simulated):
    pre = PreprocessConfig(fov_min_deg=None, fov_max_deg=None)
    scans = simulated[::2] if cfg.method == "dbscan" else simulated
    for scan in scans + random_scans(3, 40):
        for s in (scan, preprocess(scan, pre)):
            assert_same_segments(ref.segment_scan(s, cfg), segment_scan(s, cfg))


def test_breakpoint_starts_equals_reference():
    from pomona.people.segment import breakpoint_starts

    rng = np.random.default_rng(4)
    for n in (0, 1, 2, 3, 50, 1000):
        p = np.cumsum(rng.normal(0, 0.15, (n, 2)), axis=0)
        for thr in (0.2, rng.uniform(0.05, 0.3, max(n - 1, 0))):
            np.testing.assert_array_equal(breakpoint_starts(p, thr), ref.breakpoint_starts(p, thr))


# ---------------------------------------------------------------- features
def segs_of(parts: list[np.ndarray]) -> Segments:
    pts = np.vstack([np.asarray(p, float).reshape(-1, 2) for p in parts])
    sizes = [len(np.asarray(p).reshape(-1, 2)) for p in parts]
    return Segments(pts, np.arange(len(pts)), np.concatenate(([0], np.cumsum(sizes)[:-1])))


def assert_same_features(seg: Segments) -> None:
    np.testing.assert_array_equal(torso_features(seg), ref.torso_features(seg))
    np.testing.assert_array_equal(arras_features(seg), ref.arras_features(seg))
    shared = SegmentArrays(seg) if len(seg) else None  # one SegmentArrays for both families
    np.testing.assert_array_equal(torso_features(seg, shared), ref.torso_features(seg))
    np.testing.assert_array_equal(arras_features(seg, shared), ref.arras_features(seg))


def test_features_equal_reference_on_simulated_and_random_scans(simulated):
    for scan in simulated + random_scans(5, 60):
        for cfg in (SegmentConfig(), SegmentConfig(min_points=1), SegmentConfig(method="adaptive", min_points=2)):
            assert_same_features(segment_scan(preprocess(scan, PRE[1]), cfg))


def test_features_of_degenerate_segments_equal_reference():
    one, two = np.array([[1.0, 1.0]]), np.array([[1.0, 0.0], [1.0, 0.1]])
    same = np.full((6, 2), 0.7)
    line = np.column_stack((np.full(9, 2.0), np.linspace(-0.4, 0.4, 9)))
    back = np.array([[1, 1], [1, 1], [1.1, 1], [1.1, 1], [1.2, 1.05], [1.1, 1]])
    for parts in ([one], [two], [one, two, one], [same], [line, one, same, two, back], [two, two], [back]):
        assert_same_features(segs_of(parts))
    assert torso_features(Segments.empty()).shape == (0, 6) and arras_features(Segments.empty()).shape == (0, 14)


mm = st.integers(-30_000, 30_000).map(lambda v: v / 1000.0)
random_segment = st.lists(st.tuples(mm, mm), min_size=1, max_size=60).map(np.array)


@st.composite
def noisy_arc(draw):
    n = draw(st.integers(1, 60))
    r = draw(st.floats(0.03, 2.0))
    cx, cy = draw(st.floats(0.3, 25.0)), draw(st.floats(-10, 10))
    a0, span = draw(st.floats(-math.pi, math.pi)), draw(st.floats(0.0, math.pi))
    t = np.linspace(a0, a0 + span, n)
    pts = np.column_stack((cx + r * np.cos(t), cy + r * np.sin(t)))
    noise = draw(st.sampled_from([0.0, 0.001, 0.01]))
    return np.round(pts + np.random.default_rng(draw(st.integers(0, 2**31))).normal(0, noise, pts.shape), 4)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.one_of(random_segment, noisy_arc()), min_size=1, max_size=14))
def test_features_equal_reference_on_random_segments(parts):
    assert_same_features(segs_of(parts))


# ---------------------------------------------------------------- forest
@pytest.mark.parametrize("trees,max_depth", [(1, None), (20, None), (7, 3), (30, 12)])
def test_forest_equals_reference_traversal(trees, max_depth):
    rng = np.random.default_rng(trees)
    X = rng.normal(size=(500, 5))
    y = ((X[:, 0] * X[:, 1] + X[:, 2] ** 2) > 0.5).astype(int)
    fa = ForestArrays.from_sklearn(RandomForestClassifier(trees, max_depth=max_depth, random_state=0).fit(X, y))
    Z = rng.normal(size=(257, 5))
    Z[::17, 1] = np.nan  # NaN goes right in both (x <= threshold is false)
    for rows in (Z, Z[:1], Z[:13], X):
        np.testing.assert_array_equal(fa.predict_proba(rows), ref.forest_predict_proba(fa, rows))
    assert fa.predict_proba(np.zeros((0, 5))).shape == (0,)


def test_forest_of_single_leaf_trees():
    X = np.zeros((20, 3))
    y = np.r_[np.zeros(10), np.ones(10)].astype(int)  # no split can separate identical rows
    fa = ForestArrays.from_sklearn(RandomForestClassifier(5, random_state=0).fit(X, y))
    assert fa.depth == 0
    np.testing.assert_array_equal(fa.predict_proba(X[:4]), ref.forest_predict_proba(fa, X[:4]))
