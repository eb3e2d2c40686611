"""Seed 001 §2.2.2's pseudo-2D laser from depth: ray-cast scenes (wall, box, pole, ground), brute force, invalid frames."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import InputError
from pomona.follow.config import FollowConfig
from pomona.follow.rgbd.camera import CameraModel, CameraModelConfig
from pomona.follow.rgbd.pseudolaser import (PseudoLaserConfig, depth_obstacles, pseudo_laser, row_band,
                                            sampled_columns)

FOLLOW = FollowConfig()  # front edge 0.6 m ahead of base_link, corridor |y| ≤ 0.45 + 0.15 m, emergency ≤ 1 m
CAM = CameraModel()  # D435 nominal: 640×480, f = 615, at (0.6, 0, 1.0) — on the front edge — looking ahead
F = 615.0


def raycast(camera: CameraModel, boxes=(), ground: bool = True) -> np.ndarray:
    """Depth image (m along the optical axis, 0 = nothing hit) of axis-aligned boxes ``(lo, hi)`` and the ground z = 0."""
    rays = camera.rays_base()  # (H, W, 3), unit optical depth: the ray parameter is the depth
    rays = np.where(np.abs(rays) < 1e-12, 1e-12, rays)
    t0 = camera.t
    best = np.full(rays.shape[:2], np.inf)
    if ground:
        tg = -t0[2] / rays[..., 2]
        best = np.where((rays[..., 2] < 0) & (tg > 0), tg, best)
    for lo, hi in boxes:
        t1 = (np.asarray(lo, float) - t0) / rays
        t2 = (np.asarray(hi, float) - t0) / rays
        tmin = np.minimum(t1, t2).max(axis=-1)
        tmax = np.maximum(t1, t2).min(axis=-1)
        hit = (tmax >= tmin) & (tmin > 0)
        best = np.where(hit & (tmin < best), tmin, best)
    return np.where(np.isfinite(best), best, 0.0).astype(np.float32)


def test_sampling_grid_of_the_seed():
    np.testing.assert_array_equal(sampled_columns(1280, 640), np.arange(0, 1280, 2))  # seed: 1280 → 640 points
    np.testing.assert_array_equal(sampled_columns(640, 640), np.arange(640))
    np.testing.assert_array_equal(sampled_columns(640, 2000), np.arange(640))
    assert sampled_columns(640, 213).size == 213
    assert row_band(720, (0.0, 600 / 720)) == (0, 600)  # seed: rows 0–600 of 720
    assert row_band(480, (0.0, 600 / 720)) == (0, 400)


def test_wall_in_front_is_an_emergency_with_every_column():
    """A wall 0.8 m ahead of the front edge fills the view: all 640 columns hit it at depth 0.8, one cluster."""
    depth = raycast(CAM, [((1.4, -5.0, 0.0), (1.6, 5.0, 3.0))])
    scan = pseudo_laser(depth, CAM)
    assert scan.points.shape == (640, 2) and scan.invalid_fraction == 0.0
    np.testing.assert_allclose(scan.points[:, 0], 1.4, atol=1e-5)
    half = 0.8 * 320 / F  # the view's half-width at 0.8 m: 0.416 m, inside the 0.6 m corridor
    assert scan.points[:, 1].max() == pytest.approx(half, abs=0.01)
    obs = depth_obstacles(depth, CAM, FOLLOW)
    assert obs.emergency and obs.count == 1
    assert obs.sizes[0] == 640
    assert obs.distances[0] == pytest.approx(0.8, abs=1e-5) and obs.free == pytest.approx(0.8, abs=1e-5)
    np.testing.assert_allclose(obs.centroids[0], [1.4, 0.0], atol=2e-3)


def test_box_ahead_is_one_cluster_at_its_place():
    """A 0.4 m wide, 1.6 m tall crate 0.9 m ahead of the front: |u − cx| ≤ f·0.2/0.9 → 274 columns."""
    depth = raycast(CAM, [((1.5, -0.2, 0.0), (1.9, 0.2, 1.6))])
    obs = depth_obstacles(depth, CAM, FOLLOW)
    u = np.arange(640)
    expected = np.count_nonzero(np.abs(u - 319.5) <= F * 0.2 / 0.9)
    assert expected == 274
    assert obs.emergency and obs.count == 1
    assert abs(int(obs.sizes[0]) - expected) <= 1
    np.testing.assert_allclose(obs.centroids[0], [1.5, 0.0], atol=5e-3)
    assert obs.distances[0] == pytest.approx(0.9, abs=1e-5)
    again = depth_obstacles(None, CAM, FOLLOW, scan=pseudo_laser(depth, CAM))  # a scan the caller already has
    assert again.count == 1 and again.sizes[0] == obs.sizes[0] and again.free == obs.free
    # the same crate as the locked target is not an obstacle
    assert depth_obstacles(depth, CAM, FOLLOW, target_xy=np.array([1.7, 0.0])).count == 0
    # 1.5 m ahead: inside the 2 m slow zone, no emergency
    far = depth_obstacles(raycast(CAM, [((2.1, -0.2, 0.0), (2.5, 0.2, 1.6))]), CAM, FOLLOW)
    assert not far.emergency and far.count == 1 and far.free == pytest.approx(1.5, abs=1e-5)


def test_small_or_lateral_things_are_not_obstacles():
    """A 2 cm pole (≈ 14 columns < the seed's 20 points) and a box beside the corridor are ignored."""
    pole = raycast(CAM, [((1.5, -0.01, 0.0), (1.52, 0.01, 1.6))])
    scan = pseudo_laser(pole, CAM)
    on_pole = np.abs(scan.points[:, 0] - 1.5) < 1e-4
    assert np.count_nonzero(on_pole) == pytest.approx(F * 0.02 / 0.9, abs=1)
    assert depth_obstacles(pole, CAM, FOLLOW).count == 0
    assert depth_obstacles(pole, CAM, FOLLOW, PseudoLaserConfig(min_points=5)).emergency
    side = raycast(CAM, [((2.4, 0.8, 0.0), (2.8, 1.2, 1.6))])  # y 0.8–1.2: outside |y| ≤ 0.6
    front = np.abs(pseudo_laser(side, CAM).points[:, 0] - 2.4) < 1e-4
    assert np.count_nonzero(front) == 47  # seen on columns u ≤ cx − f·0.8/1.8 = 46.2 …
    assert depth_obstacles(side, CAM, FOLLOW).count == 0  # … but not in the way


def test_ground_is_excluded_by_height_and_by_rows():
    """A camera 0.5 m up sees the ground from the horizon (row 239.5) down; at the bottom row 1.28 m ahead."""
    low = CameraModel(CameraModelConfig(xyz=(0.6, 0.0, 0.5)))
    depth = raycast(low)
    assert depth[:240].max() == 0.0 and depth[240:].min() > 0.0
    default = pseudo_laser(depth, low)  # z_band (0.05, 2.0) drops it
    assert default.points.shape == (0, 2) and default.invalid_fraction == 0.0
    assert depth_obstacles(depth, low, FOLLOW).count == 0
    everything = PseudoLaserConfig(rows=(0.0, 1.0), z_band=(-1.0, 3.0))
    obs = depth_obstacles(depth, low, FOLLOW, everything)  # the ground itself would be an obstacle
    bottom = 0.5 / ((479 - 239.5) / F)
    assert obs.count == 1 and not obs.emergency and obs.free == pytest.approx(bottom, abs=1e-4)
    upper = PseudoLaserConfig(rows=(0.0, 0.5), z_band=(-1.0, 3.0))  # rows 0–239: above the horizon, no depth
    scan = pseudo_laser(depth, low, upper)
    assert scan.points.shape == (0, 2) and scan.invalid_fraction == 1.0


def test_all_zero_and_half_blind_frames():
    zero = np.zeros((480, 640), np.float32)
    scan = pseudo_laser(zero, CAM)
    assert scan.invalid_fraction == 1.0 and scan.points.shape == (0, 2) and scan.n_columns == 640
    obs = depth_obstacles(zero, CAM, FOLLOW)
    assert obs.count == 0 and not obs.emergency and obs.invalid_fraction == 1.0
    wall = raycast(CAM, [((1.4, -5.0, 0.0), (1.6, 5.0, 3.0))])
    wall[:, :320] = 0.0
    wall[:, 400] = np.nan
    wall[:, 401] = np.inf
    assert pseudo_laser(wall, CAM).invalid_fraction == pytest.approx(322 / 640)


def test_nearest_point_per_column_equals_a_brute_force_loop():
    rng = np.random.default_rng(7)
    cam = CameraModel(CameraModelConfig(xyz=(0.5, 0.1, 0.9), rpy_deg=(4.0, 15.0, -10.0)))
    depth = rng.uniform(0.3, 6.0, (480, 640)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.5] = 0.0
    depth[rng.random(depth.shape) < 0.02] = np.nan
    depth[:, 100:110] = 0.0  # blind columns
    cfg = PseudoLaserConfig(columns=213, rows=(0.1, 0.8), max_depth=4.0, z_band=(0.2, 1.5))
    scan = pseudo_laser(depth, cam, cfg)
    r0, r1 = row_band(480, cfg.rows)
    pts, pix, blind = [], [], 0
    for u in sampled_columns(640, cfg.columns):
        best = None
        measured = False
        for v in range(r0, r1):
            z = float(depth[v, u])
            if not np.isfinite(z) or z <= 0:
                continue
            measured = True
            p = cam.pixel_to_base([[u, v]], z)[0]
            if z <= cfg.max_depth and cfg.z_band[0] <= p[2] <= cfg.z_band[1] and (best is None or z < best[0]):
                best = (z, p, v)
        blind += not measured
        if best is not None:
            pts.append(best[1][:2])
            pix.append((u, best[2]))
    np.testing.assert_array_equal(scan.pixels, np.array(pix))
    np.testing.assert_allclose(scan.points, np.array(pts), atol=1e-6)
    assert scan.invalid_fraction == pytest.approx(blind / 213) and blind >= 3


def test_config_and_input_errors():
    with pytest.raises(ValueError):
        PseudoLaserConfig(rows=(0.6, 0.2))
    with pytest.raises(ValueError):
        PseudoLaserConfig(z_band=(1.0, 0.5))
    with pytest.raises(InputError, match="does not match"):
        pseudo_laser(np.zeros((720, 1280), np.float32), CAM)
    with pytest.raises(InputError, match="float metres"):
        pseudo_laser(np.zeros((480, 640), np.uint16), CAM)
