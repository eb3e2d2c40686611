"""Emergency-stop obstacles from a 2D scan: corridor, footprint, target exclusion, cluster size, invalid beams."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.follow.obstacles import corridor_sector, detect_obstacles, invalid_fraction, nearest_other
from pomona.types import LaserScan
from tests.follow.synthetic import RANGE_MAX, RANGE_MIN, beam_scan, follow_config, segment_scan

CFG = follow_config()  # front 0.6 m ahead of the laser, corridor half width 0.45 + 0.15 = 0.6 m
FRONT = CFG.front_offset


def wall_ahead(gap: float, half: float = 0.3) -> LaserScan:
    """A wall segment across the corridor ``gap`` m in front of the front edge, |y| ≤ ``half``."""
    x = FRONT + gap
    return segment_scan([((x, -half), (x, half))])


def test_corridor_sector_reaches_the_front_corners():
    """The corridor's corners (0.6, ±0.6) are at atan2(0.6, 0.6) = 45° from the laser."""
    assert corridor_sector(CFG) == pytest.approx(np.pi / 4)


def test_wall_half_a_metre_ahead_is_an_emergency():
    """A wall 0.5 m in front of the front edge: one obstacle, emergency, distance and free ≈ 0.5 m."""
    obs = detect_obstacles(wall_ahead(0.5), CFG)
    assert obs.emergency
    assert obs.count == 1
    assert obs.distances[0] == pytest.approx(0.5, abs=1e-3)
    assert obs.free == pytest.approx(0.5, abs=1e-3)
    np.testing.assert_allclose(obs.centroids[0], [1.1, 0.0], atol=1e-3)
    assert obs.sizes[0] > 100  # ~305 beams at 0.1° hit it


def test_wall_one_and_a_half_metres_ahead_only_caps_speed():
    """The same wall 1.5 m ahead (beyond the 1 m stop distance, inside the 2 m slow zone): no emergency, free ≈ 1.5."""
    obs = detect_obstacles(wall_ahead(1.5), CFG)
    assert not obs.emergency
    assert obs.count == 1
    assert obs.free == pytest.approx(1.5, abs=1e-3)


def test_wall_beyond_the_slow_zone_is_ignored():
    """A wall 2.5 m ahead (beyond the 2 m slow zone) is no obstacle at all."""
    obs = detect_obstacles(wall_ahead(2.5), CFG)
    assert obs.count == 0 and not obs.emergency and obs.free == np.inf


def test_emergency_boundary_at_the_stop_distance():
    """A wall 0.98 m ahead is an emergency, one 1.02 m ahead is not."""
    assert detect_obstacles(wall_ahead(0.98), CFG).emergency
    assert not detect_obstacles(wall_ahead(1.02), CFG).emergency


def _cluster(n_beams: int, x: float = 1.1) -> LaserScan:
    """``n_beams`` beams at 1° steps around 0° hitting the plane x = ``x`` (≈ 2 cm apart: one DBSCAN cluster)."""
    degs = range(-(n_beams // 2), n_beams - n_beams // 2)
    return beam_scan({d: x / np.cos(np.radians(d)) for d in degs})


def test_cluster_with_fewer_than_min_points_is_ignored():
    """4 points (< min_points 5) 0.5 m ahead are no obstacle; 5 points are."""
    small = detect_obstacles(_cluster(4), CFG)
    assert small.count == 0 and not small.emergency
    big = detect_obstacles(_cluster(5), CFG)
    assert big.count == 1 and big.sizes[0] == 5 and big.emergency


def test_separate_small_clusters_are_not_merged():
    """Two 3-point clusters 0.4 m apart (eps 0.15 m): 6 points in all but no cluster reaches 5."""
    beams = {d: 1.1 / np.cos(np.radians(d)) for d in (-12, -11, -10, 10, 11, 12)}
    obs = detect_obstacles(beam_scan(beams), CFG)
    assert obs.count == 0 and not obs.emergency


def test_points_near_the_target_are_not_an_obstacle():
    """The wall 0.5 m ahead lies within 0.45 m of a target at (1.1, 0): it is the target, no emergency."""
    scan = wall_ahead(0.5)
    obs = detect_obstacles(scan, CFG, target_xy=np.array([1.1, 0.0]))
    assert obs.count == 0 and not obs.emergency
    # a target elsewhere excludes nothing; a NaN target is ignored
    assert detect_obstacles(scan, CFG, target_xy=np.array([3.0, 2.0])).emergency
    assert detect_obstacles(scan, CFG, target_xy=np.array([np.nan, np.nan])).emergency


def test_target_exclusion_keeps_another_obstacle():
    """Target at (1.1, 0) excluded; a second wall 0.3 m ahead at y ∈ [0.2, 0.55] is still an emergency at 0.3 m."""
    scan = segment_scan([((1.1, -0.2), (1.1, 0.2)), ((0.9, 0.2), (0.9, 0.55))])
    obs = detect_obstacles(scan, CFG, target_xy=np.array([1.1, 0.0]))
    assert obs.emergency
    assert obs.free == pytest.approx(0.3, abs=1e-3)


def test_points_beside_the_corridor_are_ignored():
    """A wall along y = 0.8 (outside the 0.6 m half corridor) from x = 0.8 to 1.5 is no obstacle; at y = 0.55 it is."""
    outside = detect_obstacles(segment_scan([((0.8, 0.8), (1.5, 0.8))]), CFG)
    assert outside.count == 0 and not outside.emergency
    inside = detect_obstacles(segment_scan([((0.8, 0.55), (1.5, 0.55))]), CFG)
    assert inside.emergency and inside.free == pytest.approx(0.2, abs=1e-3)


def test_points_inside_the_footprint_are_ignored():
    """Self-hits 0.3 m ahead of the laser (behind the 0.6 m front edge) are no obstacle."""
    obs = detect_obstacles(segment_scan([((0.3, -0.3), (0.3, 0.3))]), CFG)
    assert obs.count == 0 and not obs.emergency and obs.free == np.inf


def test_points_behind_the_laser_are_ignored():
    """A wall 0.5 m behind the laser is not in front of the robot."""
    obs = detect_obstacles(segment_scan([((-0.5, -0.3), (-0.5, 0.3))]), CFG)
    assert obs.count == 0


def test_empty_world_has_no_obstacles_and_no_invalid_beams():
    """All +inf ranges: no obstacle, free = inf, invalid fraction 0 (+inf is 'no return', REP 117)."""
    obs = detect_obstacles(beam_scan({}), CFG)
    assert obs.count == 0 and not obs.emergency and obs.free == np.inf
    assert obs.invalid_fraction == 0.0


def test_invalid_fraction_counts_nan_minus_inf_and_too_close_but_not_plus_inf():
    """Of the 9 beams at −40°…40° (step 10°): NaN, −inf, 0.0 and range_min are invalid, +inf is not: 4/9."""
    r = np.full(19, 2.0)  # beams at −90°, −80°, …, 90°
    r[5], r[6], r[7], r[8], r[9] = np.nan, -np.inf, 0.0, RANGE_MIN, np.inf  # −40°, −30°, −20°, −10°, 0°
    r[0] = r[18] = np.nan  # ±90°: outside the 45° sector, not counted
    scan = LaserScan(r.astype(np.float32), -np.pi / 2, np.radians(10.0), RANGE_MIN, RANGE_MAX)
    assert invalid_fraction(scan, np.pi / 4) == pytest.approx(4 / 9)
    assert detect_obstacles(scan, CFG).invalid_fraction == pytest.approx(4 / 9)


def test_invalid_fraction_of_a_nan_scan_is_one():
    """Every beam NaN: invalid fraction 1; a sector with no beam in it gives 0."""
    scan = beam_scan({}, fill=np.nan)
    assert invalid_fraction(scan, np.pi / 4) == 1.0
    behind = LaserScan(np.full(10, np.nan, np.float32), np.radians(150), np.radians(5), RANGE_MIN, RANGE_MAX)
    assert invalid_fraction(behind, np.pi / 4) == 0.0


def test_nearest_other_skips_the_target():
    """Points at 1 m (the target) and 2 m: nearest other is 2 m; without a target 1 m; only the target: inf."""
    scan = beam_scan({0: 1.0, 90: 2.0})
    assert nearest_other(scan, np.array([1.0, 0.0]), 0.3) == pytest.approx(2.0)
    assert nearest_other(scan, None, 0.3) == pytest.approx(1.0)
    assert nearest_other(scan, np.array([np.nan, 0.0]), 0.3) == pytest.approx(1.0)
    assert nearest_other(beam_scan({0: 1.0}), np.array([1.0, 0.0]), 0.3) == np.inf
    assert nearest_other(beam_scan({}), None, 0.3) == np.inf


def test_clustering_equals_sklearn_dbscan_with_min_samples_1():
    """The scipy single-linkage clustering gives sklearn DBSCAN(eps, min_samples=1)'s partition on random points."""
    from sklearn.cluster import DBSCAN

    from pomona.follow.obstacles import _dbscan

    rng = np.random.default_rng(3)
    for n, eps in ((1, 0.15), (7, 0.15), (200, 0.15), (300, 0.05)):
        pts = rng.uniform(0, 2, (n, 2))
        ours = _dbscan(pts, eps)
        ref = DBSCAN(eps=eps, min_samples=1).fit_predict(pts)
        # the same partition: a one-to-one map between the labels
        pairs = set(zip(ours.tolist(), ref.tolist()))
        assert len(pairs) == len(set(ours)) == len(set(ref))
