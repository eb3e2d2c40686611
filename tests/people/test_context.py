"""Per-scan context features and the shape gate, on scans with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import ConfigError
from pomona.people.context import CONTEXT_FEATURES, context_features, end_widths, jump_distances, leg_sized
from pomona.people.features import PRESETS, compute_features
from pomona.people.gate import LEG_GATE, GateConfig
from pomona.people.segment import SegmentConfig, segment_scan
from pomona.types import LaserScan

INC = np.deg2rad(0.5)


def scan_with(ranges: np.ndarray) -> LaserScan:
    """A 0.5° scan starting at −45° with ``ranges`` (NaN = no return)."""
    return LaserScan(np.asarray(ranges, np.float32), -np.pi / 4, INC, 0.05, 30.0, 7, "laser")


def two_legs_and_a_wall() -> LaserScan:
    """Wall at 5 m; leg A on beams 80–89 at 2.0 m, leg B on beams 120–129 at 2.1 m; NaNs on beams 0–9."""
    r = np.full(181, 5.0)
    r[:10] = np.nan
    r[80:90] = 2.0
    r[120:130] = 2.1
    return scan_with(r)


def feats(scan):
    seg = segment_scan(scan, SegmentConfig(delta=0.13))
    return seg, dict(zip(CONTEXT_FEATURES, context_features(seg, scan).T))


def test_jump_distances_of_legs_in_front_of_a_wall():
    seg, f = feats(two_legs_and_a_wall())
    assert len(seg) == 5  # wall, leg A, wall, leg B, wall
    np.testing.assert_allclose(f["jump_left"][[1, 3]], [3.0, 2.9], atol=1e-6)
    np.testing.assert_allclose(f["jump_right"][[1, 3]], [3.0, 2.9], atol=1e-6)
    # the first wall piece starts after the NaN beams: nothing valid to its left → range_max − r
    assert f["jump_left"][0] == pytest.approx(30.0 - 5.0)
    assert f["jump_right"][4] == pytest.approx(30.0 - 5.0)
    # walls next to legs: negative jumps
    assert f["jump_right"][0] == pytest.approx(2.0 - 5.0, abs=1e-6)


def test_the_nearest_leg_sized_neighbour_is_the_other_leg():
    seg, f = feats(two_legs_and_a_wall())
    c = seg.centroids()
    w = end_widths(seg)
    assert leg_sized(seg.sizes, w).tolist() == [False, True, False, True, False]
    d_ab = np.linalg.norm(c[1] - c[3])
    assert f["near_leg"][1] == pytest.approx(d_ab) and f["near_leg"][3] == pytest.approx(d_ab)
    assert f["near_leg_width"][1] == pytest.approx(w[3]) and f["near_leg_points"][1] == 10
    assert f["near_leg_drange"][1] == pytest.approx(np.linalg.norm(c[3]) - np.linalg.norm(c[1]))
    assert f["near_leg_drange"][3] == pytest.approx(-f["near_leg_drange"][1])
    assert f["count_1m"][1] == 1 and f["count_1m"][3] == 1  # each sees the other leg; the walls are far
    # a wall piece has no leg within 1 m: caps and −1
    assert f["near_leg"][0] == 1.0 and f["near_leg_width"][0] == -1 and f["near_leg_points"][0] == -1


def test_one_segment_gets_the_caps_and_all_values_are_finite():
    r = np.full(181, np.nan)
    r[50:60] = 2.0
    seg, f = feats(scan_with(r))
    assert len(seg) == 1
    assert f["near"][0] == 1.0 and f["count_1m"][0] == 0 and f["near_leg_drange"][0] == 0
    assert all(np.isfinite(v).all() for v in f.values())


def test_empty_scan_and_missing_scan():
    scan = scan_with(np.full(181, np.nan))
    seg = segment_scan(scan, SegmentConfig())
    assert compute_features(seg, PRESETS["legs"], scan).shape == (0, 22)
    r = np.full(181, 5.0)
    seg = segment_scan(scan_with(r), SegmentConfig())
    with pytest.raises(ConfigError, match="needs the scan"):
        compute_features(seg, PRESETS["legs"])


def test_jump_distance_skips_invalid_beams_between_segments():
    r = np.full(181, 5.0)
    r[80:90] = 2.0
    r[90:95] = np.nan  # shadow behind the leg
    seg = segment_scan(scan_with(r), SegmentConfig(delta=0.13))
    left, right = jump_distances(seg, scan_with(r))
    assert right[1] == pytest.approx(3.0)  # the first valid beam after the NaNs is the wall


def test_gate():
    g = GateConfig()
    assert g.passes(np.array([0, 3]), np.array([0.0, 9.0])).all()
    sizes, widths = np.array([3, 4, 4, 4, 10]), np.array([0.2, 0.04, 0.2, 0.5, 0.45])
    assert LEG_GATE.passes(sizes, widths).tolist() == [False, False, True, False, True]
    with pytest.raises(Exception):
        GateConfig(max_width=0)
