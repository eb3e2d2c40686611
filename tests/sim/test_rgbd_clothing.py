"""Walker clothing (shirt, trousers, look-alike outfits), standing yaw and scenario lighting (seed 001 §3.2.3–3.2.4)."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import ConfigError
from pomona.sim.scenario import LIGHTING_LEVELS, WalkerConfig, lighting_scale
from pomona.sim.walker import SHIRTS, SKINS, TROUSERS, WalkerScript

RED, NAVY = (0.7, 0.13, 0.12), (0.12, 0.14, 0.26)


def _walkers(**extra):
    base = [{"id": 0, "path": [[3.0, 0.0]], "speed": 0.0},
            {"id": 1, "path": [[4.0, 1.0], [6.0, 1.0]], "speed": 1.0},
            {"id": 2, "path": [[5.0, -1.0]], "speed": 0.0}]
    for i, kw in extra.items():
        base[int(i[1:])].update(kw)
    return base


def _world(scenario_factory, walkers, seed=0, **kw):
    from pomona.sim.recorder import Simulation

    return Simulation(scenario_factory(walkers=walkers, **kw), seed=seed)


def _geoms(world, wid):
    """Geom ids of walker ``wid`` by part: pelvis, torso, head, then the limbs leg_l, leg_r, arm_l, arm_r."""
    from pomona.sim import labels

    ids = np.flatnonzero((world.geom_label == labels.PERSON) & (world.geom_object == wid))
    return dict(zip(("pelvis", "torso", "head", "leg_l", "leg_r", "arm_l", "arm_r"), ids))


def _rgb(world, gid):
    return tuple(float(c) for c in world.model.geom_rgba[gid, :3])


def test_clothing_leaves_the_lidar_scan_bodies_and_reflectivity_bit_identical(scenario_factory):
    plain = _world(scenario_factory, _walkers())
    dressed = _world(scenario_factory, _walkers(w0={"shirt": list(RED), "trousers": list(NAVY)},
                                                w1={"clothes_like": 0, "clothes_jitter": 0.1},
                                                w2={"trousers": [0.5, 0.5, 0.5]}))
    a, b = plain.cast_scan(0.1), dressed.cast_scan(0.1)
    np.testing.assert_array_equal(a.ranges, b.ranges)
    np.testing.assert_array_equal(a.intensities, b.intensities)
    assert [w.body for w in plain.world.walkers] == [w.body for w in dressed.world.walkers]
    np.testing.assert_array_equal(plain.world.geom_reflectivity, dressed.world.geom_reflectivity)
    # ... while the rendered colours did change
    g = _geoms(dressed.world, 0)
    assert _rgb(dressed.world, g["torso"]) != _rgb(plain.world, g["torso"])


def test_shirt_on_torso_and_arms_trousers_on_pelvis_and_legs_skin_on_the_head(scenario_factory):
    sim = _world(scenario_factory, _walkers(w0={"shirt": list(RED), "trousers": list(NAVY)}))
    w, g = sim.world.walkers[0], _geoms(sim.world, 0)
    for part in ("torso", "arm_l", "arm_r"):
        assert _rgb(sim.world, g[part]) == pytest.approx(RED)
    for part in ("pelvis", "leg_l", "leg_r"):
        assert _rgb(sim.world, g[part]) == pytest.approx(NAVY)
    assert _rgb(sim.world, g["head"]) == pytest.approx(w.clothing.skin)
    assert w.clothing.shirt == pytest.approx(RED) and w.clothing.trousers == pytest.approx(NAVY)
    assert g["torso"] == w.torso_geom


def test_drawn_clothing_comes_from_the_palettes_and_is_deterministic(scenario_factory):
    walkers = [{"id": i, "path": [[2.0 + i, 0.0]], "speed": 0.0} for i in range(12)]
    a = [w.clothing for w in _world(scenario_factory, walkers, seed=5).world.walkers]
    b = [w.clothing for w in _world(scenario_factory, walkers, seed=5).world.walkers]
    c = [w.clothing for w in _world(scenario_factory, walkers, seed=6).world.walkers]
    assert a == b and a != c

    def near(colour, palette, tol):
        return min(np.abs(np.subtract(colour, p)).max() for p in palette) <= tol + 1e-12

    for cl in a:
        assert near(cl.shirt, SHIRTS.values(), 0.05) and near(cl.trousers, TROUSERS.values(), 0.05)
        assert near(cl.skin, SKINS, 0.03)
    assert len({cl.shirt for cl in a}) == 12  # every outfit differs
    # one stream per walker: adding a walker changes no other walker's clothing (nor body)
    more = _world(scenario_factory, walkers + [{"id": 12, "path": [[1.0, 1.0]], "speed": 0.0}], seed=5)
    assert [w.clothing for w in more.world.walkers[:12]] == a


def test_clothes_like_copies_the_outfit_within_the_jitter_on_another_body(scenario_factory):
    sim = _world(scenario_factory, _walkers(w0={"shirt": list(RED), "trousers": list(NAVY)}, w1={"clothes_like": 0},
                                            w2={"clothes_like": 1, "clothes_jitter": 0.0}))
    w0, w1, w2 = sim.world.walkers
    d_shirt = np.abs(np.subtract(w1.clothing.shirt, w0.clothing.shirt))
    d_trousers = np.abs(np.subtract(w1.clothing.trousers, w0.clothing.trousers))
    assert d_shirt.max() <= 0.04 + 1e-12 and d_trousers.max() <= 0.04 + 1e-12
    assert d_shirt.max() > 0  # similar, not identical
    assert w1.body != w0.body  # clothes only
    assert w1.clothing.skin != w0.clothing.skin  # its own skin
    assert w2.clothing.shirt == w1.clothing.shirt  # jitter 0: an exact copy (of a copy: chains resolve)
    assert _rgb(sim.world, _geoms(sim.world, 1)["torso"]) == pytest.approx(w1.clothing.shirt)


def test_body_like_copies_body_skin_and_clothing(scenario_factory):
    sim = _world(scenario_factory, _walkers(w0={"shirt": list(RED)}, w2={"body_like": 0, "clothes_jitter": 0.02}))
    w0, _, w2 = sim.world.walkers
    assert w2.body == w0.body and w2.clothing.skin == w0.clothing.skin
    assert np.abs(np.subtract(w2.clothing.shirt, RED)).max() <= 0.02 + 1e-12
    assert np.abs(np.subtract(w2.clothing.trousers, w0.clothing.trousers)).max() <= 0.02 + 1e-12
    # an explicit colour wins over the copy
    sim = _world(scenario_factory, _walkers(w0={"shirt": list(RED)}, w2={"body_like": 0, "shirt": [0, 1, 0]}))
    assert sim.world.walkers[2].clothing.shirt == (0, 1, 0)


def test_clothing_validation(scenario_factory):
    with pytest.raises(ValueError, match="body_like copies the clothing"):
        WalkerConfig(path=[(0, 0)], body_like=1, clothes_like=2)
    with pytest.raises(ValueError, match="dress like itself"):
        WalkerConfig(id=3, path=[(0, 0)], clothes_like=3)
    with pytest.raises(ValueError, match="RGB in 0–1"):
        WalkerConfig(path=[(0, 0)], shirt=(0.5, 1.5, 0.0))
    with pytest.raises(ConfigError, match="clothes_like 9 names no walker"):
        _world(scenario_factory, _walkers(w1={"clothes_like": 9}))
    with pytest.raises(ConfigError, match="refers back"):
        _world(scenario_factory, _walkers(w0={"clothes_like": 1}, w1={"clothes_like": 0}))


def test_standing_yaw():
    still = WalkerScript(WalkerConfig(path=[(1.0, 2.0)], speed=0.0, yaw_deg=90.0))
    assert still.heading(np.array([0.0, 3.0])) == pytest.approx([np.pi / 2, np.pi / 2])
    assert WalkerScript(WalkerConfig(path=[(1.0, 2.0)], speed=0.0)).heading(0.0) == pytest.approx([0.0])
    # walking: the direction of travel; standing at the end: yaw_deg
    walk = WalkerScript(WalkerConfig(path=[(0.0, 0.0), (2.0, 0.0)], speed=1.0, yaw_deg=-90.0))
    assert walk.heading(1.0) == pytest.approx([0.0], abs=1e-9)
    assert walk.heading(5.0) == pytest.approx([-np.pi / 2])


def test_lighting_levels_scale_the_lights(scenario_factory):
    assert lighting_scale("medium") == 1.0 and lighting_scale(0.8) == 0.8
    assert LIGHTING_LEVELS["low"] < 1.0 < LIGHTING_LEVELS["high"]
    with pytest.raises(ValueError, match="lighting"):
        scenario_factory(lighting=5.0)
    with pytest.raises(ValueError):
        scenario_factory(lighting="dusk")
    worlds = {lv: _world(scenario_factory, _walkers(), lighting=lv).world for lv in ("medium", "high")}
    m, h = worlds["medium"].model, worlds["high"].model
    np.testing.assert_allclose(m.vis.headlight.ambient, [0.35] * 3)  # medium: today's look
    np.testing.assert_allclose(m.vis.headlight.diffuse, [0.4] * 3)
    np.testing.assert_allclose(m.light_diffuse[0], [0.7] * 3)
    s = LIGHTING_LEVELS["high"]
    np.testing.assert_allclose(h.vis.headlight.ambient, [0.35 * s] * 3)
    np.testing.assert_allclose(h.light_diffuse[0], [0.7 * s] * 3)
    assert not m.light_castshadow[0]


def test_rendered_brightness_follows_the_lighting(scenario_factory):
    from pomona.sim.camera import CameraConfig, CameraRenderer

    cfg = CameraConfig(width=80, height=60, xyz=(0.2, 0.0, 1.0))
    means = []
    for lv in ("low", "medium", 1.0, "high"):
        sim = _world(scenario_factory, _walkers(), lighting=lv, cameras=[cfg.model_dump()])
        sim.pose_world(0.0)
        try:
            renderer = CameraRenderer(sim.world, cfg)
        except Exception as exc:  # pragma: no cover - machines without OSMesa/EGL
            pytest.skip(f"no offscreen rendering here: {exc}")
        with renderer:
            rgb, _ = renderer.render()
        means.append(rgb.astype(float).mean())
    low, medium, one, high = means
    assert medium == one  # "medium" is the scale 1
    assert low < 0.7 * medium and high > 1.3 * medium
