"""Camera ground truth from segmentation renders: boxes, visible fractions, torso centres (seed 001 §2.2.1, §3.2)."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.sim.camera import CameraConfig, intrinsics, project

CAM = CameraConfig(width=160, height=120, fovy_deg=58.0, xyz=(0.2, 0.0, 1.0))


def _sim(scenario_factory, walkers, cfg=CAM, **kw):
    from pomona.sim.recorder import Simulation

    return Simulation(scenario_factory(walkers=walkers, cameras=[cfg.model_dump()], **kw), seed=0)


def _truth(sim, cfg=CAM):
    from pomona.sim.camera_truth import CameraTruth

    try:
        return CameraTruth(sim.world, cfg)
    except Exception as exc:  # pragma: no cover - machines without OSMesa/EGL
        if "rendering is unavailable" in str(exc):
            pytest.skip(str(exc))
        raise


def _stand(wid, x, y, yaw=180.0, **kw):
    return {"id": wid, "path": [[x, y]], "speed": 0.0, "yaw_deg": yaw, **kw}


def test_walker_straight_ahead_box_centre_and_height(scenario_factory):
    z = 3.0
    sim = _sim(scenario_factory, [_stand(0, CAM.xyz[0] + z, 0.0)])
    sim.pose_world(0.0)
    K = intrinsics(CAM)
    with _truth(sim) as truth:
        (p,) = truth.people()
    body = sim.world.walkers[0].body
    assert p.id == 0 and p.visible_fraction == 1.0 and p.visible_pixels == p.alone_pixels
    assert p.visible_box == p.full_box
    u_centre = p.full_box.x + (p.full_box.w - 1) / 2  # OpenCV rectangle: pixels x … x + w − 1
    assert u_centre == pytest.approx(K[0, 2], abs=1.0)
    # feet on the ground and the head top (height − 0.01·s) seen from 1 m up at about z
    top = body.height - 0.01 * body.s
    expected_h = K[1, 1] * top / z
    assert p.full_box.h == pytest.approx(expected_h, rel=0.05)
    v_top = K[1, 2] - K[1, 1] * (top - CAM.xyz[2]) / (z - 0.1 * body.s)  # the head sphere's top is nearer
    assert p.full_box.y == pytest.approx(v_top, abs=2.0)
    np.testing.assert_allclose(p.centre_base, [CAM.xyz[0] + z, 0.0, body.torso_z[0]], atol=1e-9)
    np.testing.assert_allclose(p.centre_optical, [0.0, CAM.xyz[2] - body.torso_z[0], z], atol=1e-9)


def test_pixels_of_a_walker_are_at_its_depth(scenario_factory):
    from pomona.sim.camera import CameraRenderer

    sim = _sim(scenario_factory, [_stand(0, 3.2, 0.3), _stand(1, 5.2, -0.8)])
    sim.pose_world(0.0)
    with _truth(sim) as truth, CameraRenderer(sim.world, CAM, segmentation=True) as r:
        ids = truth.walker_ids()
        _, depth = r.render()
        geoms = r.render_segmentation()
        people = {p.id: p for p in truth.people(ids)}
    # the renderer's segmentation: geom ids, whose labels and objects give the walker ids
    from pomona.sim import labels

    seen = geoms >= 0
    person = np.zeros(geoms.shape, bool)
    person[seen] = sim.world.geom_label[geoms[seen]] == labels.PERSON
    np.testing.assert_array_equal(person, ids >= 0)
    np.testing.assert_array_equal(sim.world.geom_object[geoms[person]], ids[person])
    assert (depth[~seen] == 0).all()  # no geom: the sky, no depth
    with CameraRenderer(sim.world, CAM) as r, pytest.raises(Exception, match="segmentation=True"):
        r.render_segmentation()
    for wid, z in ((0, 3.0), (1, 5.0)):
        d = depth[ids == wid]
        assert d.size == people[wid].visible_pixels > 50
        assert np.all(np.abs(d - z) < 0.35)  # the body's depth extent about its centre
        rows, cols = np.nonzero(ids == wid)
        b = people[wid].visible_box
        assert (b.x, b.y, b.w, b.h) == (cols.min(), rows.min(), cols.max() - cols.min() + 1, rows.max() - rows.min() + 1)
    assert not np.isin(ids, [0, 1]).all()
    assert set(np.unique(ids)) == {-1, 0, 1}


def test_a_walker_hidden_behind_another_loses_visible_fraction(scenario_factory):
    front, back = _stand(0, 2.2, 0.0), _stand(1, 4.2, 0.15)
    sim = _sim(scenario_factory, [front, back])
    sim.pose_world(0.0)
    with _truth(sim) as truth:
        people = {p.id: p for p in truth.people()}
    assert people[0].visible_fraction == 1.0
    assert 0.0 <= people[1].visible_fraction < 0.5
    # rendered alone = seen without the walker in front: the full box and pixel count agree
    alone = _sim(scenario_factory, [{**front, "appear": False, "start_time": 5.0}, back])
    alone.pose_world(0.0)
    with _truth(alone) as truth:
        (only,) = truth.people()
    assert only.id == 1 and only.visible_pixels == people[1].alone_pixels
    assert only.visible_box == people[1].full_box
    # the same body straight behind: seen only between the legs and arms of the one in front
    same = _sim(scenario_factory, [_stand(0, 2.2, 0.0), _stand(1, 4.2, 0.0, body_like=0)])
    same.pose_world(0.0)
    with _truth(same) as truth:
        assert {p.id: p for p in truth.people()}[1].visible_fraction < 0.15
    # fully hidden behind a stack of crates: listed, with no visible pixels
    crates = [{"kind": "fruit_crate", "x": 2.0, "y": 0.0, "size": [0.3, 1.2, 2.2]}]
    hid = _sim(scenario_factory, [back], clutter=crates)
    hid.pose_world(0.0)
    with _truth(hid) as truth:
        (hidden,) = truth.people()
    assert hidden.visible_pixels == 0 and hidden.visible_box is None and hidden.visible_fraction == 0.0
    assert hidden.alone_pixels > 200  # in view, behind the crates


def test_walkers_out_of_view_are_absent(scenario_factory):
    walkers = [_stand(0, -3.0, 0.0), _stand(1, 2.0, 6.0), _stand(2, 3.0, 0.0),
               {**_stand(3, 4.0, 0.5), "appear": False, "start_time": 5.0}]
    sim = _sim(scenario_factory, walkers)
    sim.pose_world(0.0)
    with _truth(sim) as truth:
        assert [p.id for p in truth.people()] == [2]  # behind, far left (58° × 75° view), not yet present
    # partly out of the image on the right: clipped boxes
    sim = _sim(scenario_factory, [_stand(0, 2.2, -1.55)])
    sim.pose_world(0.0)
    with _truth(sim) as truth:
        (p,) = truth.people()
    assert p.full_box.x + p.full_box.w == CAM.width and 0 < p.visible_fraction <= 1.0


def test_truth_uses_the_pose_of_the_rendered_frame(scenario_factory):
    """A moving robot: the torso centre in base_link matches the robot's true pose at t; the box holds its projection."""
    robot = {"mode": "path", "path": [[0.0, 0.0], [3.0, 1.0]], "speed": 0.8, "size": [0.2, 0.2, 0.1]}
    sim = _sim(scenario_factory, [_stand(0, 5.0, 0.8)], robot=robot, duration=3.0)
    from pomona.sim.camera_truth import CameraTruth

    with _truth(sim) as truth:
        assert isinstance(truth, CameraTruth)
        for t in (0.5, 2.0):
            (p,) = truth.at(sim, t)
            pos, rot = sim.traj.pose_at(np.array([t]))
            torso = np.array([5.0, 0.8, sim.world.walkers[0].body.torso_z[0]])
            np.testing.assert_allclose(p.centre_base, rot[0].T @ (torso - pos[0]), atol=1e-6)
            uv = project(intrinsics(CAM), p.centre_optical)[0]
            b = p.full_box
            assert b.x <= uv[0] <= b.x + b.w and b.y <= uv[1] <= b.y + b.h
