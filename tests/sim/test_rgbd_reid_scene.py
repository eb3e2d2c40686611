"""Static ReID scenes (seed 001 §3.2.3, Table 3) and the RGB-D following scenarios (seed 001 §3.2.4)."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.sim.camera import CameraConfig, intrinsics
from pomona.sim.reid_scene import GALLERY_ANGLES, TABLE3, crop, reid_camera, reid_scenario, spread_positions

SMALL = CameraConfig(name="camera", width=320, height=240, fovy_deg=58.0, xyz=(0.62, 0.0, 1.0))


def _stage(scn, seed=0):
    from pomona.sim.reid_scene import ReidStage

    try:
        return ReidStage(scn, seed=seed)
    except Exception as exc:  # pragma: no cover - machines without OSMesa/EGL
        if "rendering is unavailable" in str(exc):
            pytest.skip(str(exc))
        raise


@pytest.mark.parametrize("n", [3, 5, 7])
def test_places_are_two_to_five_metres_ahead_in_view_and_deterministic(n):
    cam = reid_camera()
    scn = reid_scenario(n, seed=3)
    assert len(scn.walkers) == n and scn.robot.mode == "static" and scn.cameras[0] == cam
    xy = np.array([w.path[0] for w in scn.walkers])
    rng_x = xy[:, 0] - cam.xyz[0]
    assert np.all((rng_x >= 2.0) & (rng_x <= 5.0))
    tan_h = (cam.width / 2) / intrinsics(cam)[0, 0]
    assert np.all(np.abs(xy[:, 1]) <= rng_x * tan_h - 0.35 + 1e-9)
    assert all(w.speed == 0.0 and w.yaw_deg is not None for w in scn.walkers)
    assert reid_scenario(n, seed=3) == scn and reid_scenario(n, seed=4) != scn
    # angular intervals (±0.25 m / range) overlap by at most half
    b, w = np.arctan2(xy[:, 1], rng_x), 0.25 / rng_x
    for i in range(n):
        for j in range(i + 1, n):
            overlap = min(b[i] + w[i], b[j] + w[j]) - max(b[i] - w[i], b[j] - w[j])
            assert overlap <= 0.5 * 2 * min(w[i], w[j]) + 1e-12


def test_spread_positions_gives_up_checking_after_tries():
    pts = spread_positions(30, np.random.default_rng(0), SMALL, tries=50)
    assert len(pts) == 30


def test_scene_settings_and_errors():
    from pomona.errors import ConfigError

    scn = reid_scenario(3, lighting="low", background="rows", walkers=[{"shirt": [1, 0, 0]}, {}, {"clothes_like": 0}])
    assert scn.lighting == "low" and scn.orchard.kind == "citrus" and scn.orchard.rows == 2
    assert scn.walkers[0].shirt == (1, 0, 0) and scn.walkers[2].clothes_like == 0
    assert set(TABLE3) == {"main_road", "between_rows", "lawn"} and TABLE3["between_rows"] == ("rows", "low")
    for bad in (dict(n=0), dict(n=2, walkers=[{}, {}, {}]), dict(n=2, background="moon")):
        with pytest.raises(ConfigError):
            reid_scenario(**bad)


def test_test_scene_shows_everyone_with_truth():
    scn = reid_scenario(5, seed=1, camera=SMALL, walkers=[{"shirt": [0.9, 0.1, 0.1], "trousers": [0.1, 0.1, 0.1]}])
    with _stage(scn) as st:
        view = st.scene()
        ids = st.ids
    assert view.rgb.shape == (240, 320, 3) and view.depth.shape == (240, 320)
    assert sorted(p.id for p in view.people) == ids == [0, 1, 2, 3, 4]
    assert sum(p.visible_fraction > 0.5 for p in view.people) >= 4  # most are visible
    K = intrinsics(SMALL)
    for p in view.people:
        assert p.visible_box is not None
        z = p.centre_optical[2]
        assert 2.0 - 1e-9 <= z <= 5.0 + 1e-9
        if p.visible_fraction == 1.0:  # the depth at the torso centre's pixel: its distance less the torso's
            u, v = (K @ p.centre_optical)[:2] / z  # half depth (facing) or half width plus an arm (side on)
            assert z - 0.36 <= view.depth[int(round(v)), int(round(u))] <= z - 0.08
    red = view.truth(0)
    patch = crop(view.rgb, red.visible_box)
    assert patch.shape[:2] == (int(red.visible_box.h), int(red.visible_box.w))
    torso = view.rgb[int(red.visible_box.y + 0.3 * red.visible_box.h), int(red.visible_box.x + red.visible_box.w / 2)]
    assert torso[0] > 2 * max(torso[1], torso[2])  # the red shirt
    assert view.truth(99) is None


def test_gallery_four_views_alone_at_two_and_a_half_metres():
    scn = reid_scenario(3, seed=2, camera=SMALL)
    K = intrinsics(SMALL)
    with _stage(scn) as st:
        views = st.gallery(1)
        again = st.scene()  # the scene is restored after the gallery
    assert [v.angle_deg for v in views] == list(GALLERY_ANGLES) and all(v.person_id == 1 for v in views)
    widths = []
    for v in views:
        (p,) = v.people
        assert p.id == 1 and p.visible_fraction == 1.0
        assert p.centre_optical[2] == pytest.approx(2.5)
        assert p.full_box.x + (p.full_box.w - 1) / 2 == pytest.approx(K[0, 2], abs=1.5)
        widths.append(p.full_box.w)
    front, left, back, right = widths
    assert front == back and left == right and left < 0.7 * front  # a side view is narrower
    assert len(again.people) == 3
    from pomona.errors import ConfigError

    with _stage(scn) as st, pytest.raises(ConfigError, match="no person 7"):
        st.gallery(7)


def test_lighting_levels_darken_and_brighten_the_people():
    means = {}
    for level in ("low", "medium", "high"):
        with _stage(reid_scenario(3, seed=5, lighting=level, camera=SMALL)) as st:
            v = st.gallery(0, angles=(0.0,))[0]
        b = v.people[0].visible_box
        means[level] = crop(v.rgb, b).astype(float).mean()
    assert means["low"] < 0.75 * means["medium"] < 0.75 * means["high"]


@pytest.mark.parametrize("name", ["follow-rgbd", "follow-rgbd-similar"])
def test_rgbd_following_scenarios(name):
    from pomona.sim.scenario import load_scenario
    from pomona.sim.world import build_world

    scn = load_scenario(name)
    (cam,) = scn.cameras
    assert (cam.width, cam.height, cam.rate_hz, cam.fovy_deg) == (640, 480, 15.0, 58.0)
    assert cam.noise is not None and cam.xyz[0] >= scn.robot.size[0] / 2
    world = build_world(scn, np.random.default_rng(0))
    clothes = {w.id: w.clothing for w in world.walkers}
    worker = clothes[0]
    for wid, c in clothes.items():
        if wid == 0:
            continue
        d = np.abs(np.subtract(c.shirt, worker.shirt)).max()
        if name == "follow-rgbd":
            assert d > 0.3  # clearly different clothes
        else:
            assert 0 < d <= 0.04 + 1e-12  # look-alikes
            assert world.walkers[wid].body != world.walkers[0].body
    if name == "follow-rgbd-similar":
        assert len(clothes) == 3 and max(m.half[2] for m in world.movers) * 2 >= 1.8  # a crate stack taller than people
