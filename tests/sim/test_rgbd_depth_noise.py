"""RealSense-like depth errors (seed 001 Fig. 5–6) and the camera renderer's depth: noise hook, sky, flags."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import InputError
from pomona.sim.depth_noise import D435_AXIAL_K, DepthNoiseConfig, apply_depth_noise, blob_mask

OFF = dict(axial_k=0.0, quantum=0.0, edge_drop=0.0, bright_hole_fraction=0.0, dropout=0.0)


def _cfg(**kw) -> DepthNoiseConfig:
    return DepthNoiseConfig(**{**OFF, **kw})


def test_d435_stereo_model_constant():
    assert D435_AXIAL_K == pytest.approx(0.08 / (385 * 0.05))
    assert DepthNoiseConfig().axial_k == pytest.approx(0.004156, abs=1e-6)


@pytest.mark.parametrize("z", [1.0, 2.0, 3.0])
def test_axial_noise_std_is_k_z_squared(z):
    cfg = _cfg(axial_k=D435_AXIAL_K, quantum=0.001)
    out = apply_depth_noise(np.full((200, 200), z, np.float32), None, cfg, np.random.default_rng(1))
    sigma = D435_AXIAL_K * z * z  # 4.2 mm, 16.6 mm, 37.4 mm
    assert out.std() == pytest.approx(sigma, rel=0.2)
    assert out.std() == pytest.approx(np.hypot(sigma, 0.001 / np.sqrt(12)), rel=0.03)  # + the quantisation
    assert abs(out.mean() - z) < 4 * sigma / 200  # unbiased
    assert out.dtype == np.float32


def test_quantisation_to_one_millimetre():
    depth = np.array([[1.23456, 2.0004, 0.0, 3.9996]], np.float32)
    out = apply_depth_noise(depth, None, _cfg(quantum=0.001), np.random.default_rng(0))
    np.testing.assert_allclose(out, [[1.235, 2.000, 0.0, 4.000]], atol=1e-6)
    noisy = apply_depth_noise(np.full((50, 50), 2.5, np.float32), None, _cfg(axial_k=0.004, quantum=0.001),
                              np.random.default_rng(0))
    mm = noisy.astype(np.float64) * 1000
    np.testing.assert_allclose(mm, np.round(mm), atol=1e-3)
    assert len(np.unique(noisy)) > 20


def test_holes_fall_only_in_bright_light_as_blobs():
    from scipy.ndimage import label

    depth = np.full((240, 320), 2.0, np.float32)
    rgb = np.full((240, 320, 3), 60, np.uint8)
    rgb[:, :160] = (250, 240, 230)  # the left half in strong light (V ≈ 0.98 > 0.85)
    out = apply_depth_noise(depth, rgb, _cfg(bright_hole_fraction=0.3, hole_blob_px=6.0), np.random.default_rng(3))
    holes = out == 0
    assert not holes[:, 160:].any()
    assert holes[:, :160].mean() == pytest.approx(0.3, abs=0.1)
    n_blobs = label(holes)[1]
    assert holes.sum() / n_blobs > 30  # patches, not isolated pixels
    np.testing.assert_array_equal(out[~holes], 2.0)
    # no colour image: no holes
    assert (apply_depth_noise(depth, None, _cfg(bright_hole_fraction=0.3), np.random.default_rng(3)) > 0).all()


def test_blob_mask_fraction():
    m = blob_mask((300, 400), 0.2, 5.0, np.random.default_rng(0))
    assert m.shape == (300, 400) and m.mean() == pytest.approx(0.2, abs=0.06)
    assert not blob_mask((10, 10), 0.0, 5.0, np.random.default_rng(0)).any()


def test_invalid_band_at_depth_edges():
    depth = np.full((20, 100), 1.0, np.float32)
    depth[:, 50:] = 3.0  # a 2 m step between columns 49 and 50
    depth[:, 90:] = 0.0  # no data: not an edge
    out = apply_depth_noise(depth, None, _cfg(edge_drop=1.0, edge_jump=0.3, edge_width=1), np.random.default_rng(0))
    assert np.flatnonzero((out == 0).all(axis=0)).tolist() == [49, 50, *range(90, 100)]
    out = apply_depth_noise(depth, None, _cfg(edge_drop=1.0, edge_width=2), np.random.default_rng(0))
    assert np.flatnonzero((out[:, :90] == 0).all(axis=0)).tolist() == [48, 49, 50, 51]
    half = apply_depth_noise(depth, None, _cfg(edge_drop=0.5), np.random.default_rng(0))
    assert (half[:, 49:51] == 0).mean() == pytest.approx(0.5, abs=0.2)
    assert (half[:, :48] > 0).all()
    small = depth.copy()
    small[:, 50:90] = 1.2  # a 0.2 m step is below edge_jump
    assert (apply_depth_noise(small, None, _cfg(edge_drop=1.0), np.random.default_rng(0))[:, :90] > 0).all()


def test_dropout_and_minimum_range():
    depth = np.full((200, 200), 2.0, np.float32)
    depth[:10] = 0.15
    out = apply_depth_noise(depth, None, _cfg(dropout=0.05, min_depth=0.2), np.random.default_rng(0))
    assert (out[:10] == 0).all()
    assert (out[10:] == 0).mean() == pytest.approx(0.05, abs=0.01)


def test_all_off_returns_the_input_unchanged():
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.3, 8.0, (60, 80)).astype(np.float32)
    depth[::7, ::5] = 0.0
    rgb = np.full((60, 80, 3), 255, np.uint8)
    assert apply_depth_noise(depth, rgb, DepthNoiseConfig(enabled=False), rng) is depth
    out = apply_depth_noise(depth, rgb, DepthNoiseConfig(enabled=True, **OFF), rng)
    np.testing.assert_array_equal(out, depth)
    assert out.dtype == np.float32


def test_defaults_deterministic_and_missing_depth_stays_missing():
    depth = np.full((60, 80), 2.0, np.float32)
    depth[:, :10] = 0.0
    rgb = np.zeros((60, 80, 3), np.uint8)
    a = apply_depth_noise(depth, rgb, DepthNoiseConfig(), np.random.default_rng(7))
    b = apply_depth_noise(depth, rgb, DepthNoiseConfig(), np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    assert (a[:, :10] == 0).all() and (a >= 0).all()
    assert not np.array_equal(a, depth)


def test_bad_inputs():
    cfg = DepthNoiseConfig()
    with pytest.raises(InputError, match="depth must be"):
        apply_depth_noise(np.zeros((4, 4, 1)), None, cfg, np.random.default_rng(0))
    with pytest.raises(InputError, match="aligned to the depth"):
        apply_depth_noise(np.zeros((4, 4)), np.zeros((4, 5, 3), np.uint8), cfg, np.random.default_rng(0))
    with pytest.raises(ValueError):
        DepthNoiseConfig(dropout=1.5)


# ---- the renderer: exact depth without noise, seeded noise with it, the sky masked, costly features off


def _renderer(scenario_factory, cfg, **kw):
    from pomona.sim.camera import CameraRenderer
    from pomona.sim.recorder import Simulation

    clutter = [{"kind": "box", "x": 3.25, "y": 0.0, "size": [0.5, 0.8, 1.6]}]
    sim = Simulation(scenario_factory(clutter=clutter, cameras=[cfg.model_dump()]), seed=0)
    sim.pose_world(0.0)
    try:
        return CameraRenderer(sim.world, cfg, **kw)
    except Exception as exc:  # pragma: no cover - machines without OSMesa/EGL
        pytest.skip(f"no offscreen rendering here: {exc}")


def test_renderer_noise_hook(scenario_factory):
    import mujoco

    from pomona.sim.camera import CameraConfig

    exact_cfg = CameraConfig(width=96, height=72, xyz=(0.2, 0.0, 1.0))
    with _renderer(scenario_factory, exact_cfg) as r:
        rgb0, d0 = r.render()
        rgb1, d1 = r.render()
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION, mujoco.mjtRndFlag.mjRND_SKYBOX):
            assert not r._rgb.scene.flags[flag]
    np.testing.assert_array_equal(d0, d1)  # noise None: exact and repeatable
    noisy_cfg = exact_cfg.model_copy(update={"noise": DepthNoiseConfig()})
    with _renderer(scenario_factory, noisy_cfg, seed=4) as r:
        rgb2, n0 = r.render()
        _, n1 = r.render()
    with _renderer(scenario_factory, noisy_cfg, seed=4) as r:
        _, m0 = r.render()
    np.testing.assert_array_equal(rgb2, rgb0)  # colour unaffected
    np.testing.assert_array_equal(n0, m0)  # same seed, same frame index: same noise
    assert not np.array_equal(n0, n1)  # a new draw per frame
    both = (n0 > 0) & (d0 > 0)
    assert not (n0[d0 == 0] > 0).any()  # no depth appears where there was none (the sky)
    assert both.sum() > 0.8 * (d0 > 0).sum()
    assert np.abs(n0[both] - d0[both]).max() < 10 * D435_AXIAL_K * 10.0 ** 2 + 0.001
    cx, cy = 47, 35  # the box face 2.8 m ahead of the camera: σ = 0.033 m
    patch = n0[cy - 3:cy + 4, cx - 3:cx + 4]
    assert patch[patch > 0].size > 25 and patch[patch > 0].mean() == pytest.approx(2.8, abs=0.03)


def test_sky_has_no_depth_even_without_a_depth_limit(scenario_factory):
    from pomona.sim.camera import CameraConfig, far_plane

    cfg = CameraConfig(width=64, height=48, xyz=(0.2, 0.0, 1.0), rpy_deg=(0.0, -10.0, 0.0), depth_max=1e6)
    with _renderer(scenario_factory, cfg) as r:
        assert far_plane(r.world.model) < 1e6  # the far plane, not depth_max, masks the sky here
        _, depth = r.render()
    assert (depth[:5] == 0).all()  # above the horizon and the box: sky
    assert (depth[-5:] > 0).all() and depth.max() < far_plane(r.world.model) * 0.99  # the ground
