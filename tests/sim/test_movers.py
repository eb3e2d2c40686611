"""Moving obstacles, obstacle truth, look-alike walkers and cross alleys (seed 001 following runs)."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import ConfigError
from pomona.sim import labels
from pomona.sim.movers import MOVER_ID_BASE
from pomona.sim.recorder import Simulation, simulate
from pomona.sim.scenario import MoverConfig, WalkerConfig, load_scenario
from pomona.sim.world import build_world


def crate_scenario(factory, **mover):
    """A crate pushed from (3, -1) to (3, 1) at 0.5 m/s in front of a static robot, plus a static box behind it."""
    cfg = {"kind": "fruit_crate", "path": [[3.0, -1.0], [3.0, 1.0]], "speed": 0.5, **mover}
    return factory(duration=3.0, movers=[cfg], clutter=[{"kind": "box", "x": -2.0, "y": 0.0, "size": [0.4, 0.6, 1.5]}])


def hits(raw, obj):
    sel = raw.object_id == obj
    return sel, np.flatnonzero(sel)


def test_mover_beams_carry_its_label_and_id_and_it_moves(scenario_factory):
    sim = Simulation(crate_scenario(scenario_factory), seed=1)
    (mover,) = sim.world.movers
    assert mover.id == MOVER_ID_BASE and mover.id not in {p.object_id for p in sim.world.statics}
    first = sim.cast_scan(0.0)
    sel0, idx0 = hits(first, mover.id)
    assert sel0.sum() > 20
    assert set(first.label[sel0]) == {labels.CLUTTER}
    # the near face is at x = 3 m - half the crate's depth (it faces its direction of travel, +y)
    x_hit = first.true_range[sel0] * np.cos(sim.lidar.angles[sel0])
    assert np.median(x_hit) == pytest.approx(3.0 - 0.35 / 2, abs=0.01)
    later = sim.cast_scan(2.5)  # 1.25 m further along +y: seen at larger bearings
    sel1, idx1 = hits(later, mover.id)
    assert sel1.sum() > 20 and set(later.label[sel1]) == {labels.CLUTTER}
    bearing0 = np.degrees(np.median(sim.lidar.angles[idx0]))
    bearing1 = np.degrees(np.median(sim.lidar.angles[idx1]))
    assert bearing0 == pytest.approx(np.degrees(np.arctan2(-1.0, 3.0)), abs=3)
    assert bearing1 == pytest.approx(np.degrees(np.arctan2(0.25, 3.0)), abs=3)


def test_a_mover_not_yet_present_is_not_hit(scenario_factory):
    sim = Simulation(crate_scenario(scenario_factory, start_time=1.0, appear=False), seed=1)
    mid = sim.world.movers[0].id
    assert not np.any(sim.cast_scan(0.0).object_id == mid)
    assert np.any(sim.cast_scan(1.5).object_id == mid)
    # parked far below like absent walkers
    pos, _ = sim.world.mocap_at(np.array([0.5]), np.zeros((1, 3)), np.array([[0.0, 0.0, 0.0, 1.0]]))
    assert pos[0, sim.world.movers[0].mocap, 2] < -50


def test_a_mover_leaves_after_its_last_waypoint(scenario_factory):
    sim = Simulation(crate_scenario(scenario_factory, leave=True), seed=1)
    mid = sim.world.movers[0].id
    assert np.any(sim.cast_scan(3.0).object_id == mid)  # arrives at 4 s
    assert [o.object_id for o in sim.world.obstacles_at(4.5) if o.moving] == []


def test_obstacles_at_lists_statics_and_present_movers(scenario_factory):
    scn = crate_scenario(scenario_factory, start_time=1.0, appear=False, yaw_deg=30.0)
    world = Simulation(scn, seed=1).world
    before = world.obstacles_at(0.5)
    assert [(o.object_id, o.kind, o.moving) for o in before] == [(2000, "box", False)]
    box = before[0]
    assert (box.x, box.y, box.half_x, box.half_y, box.shape) == (-2.0, 0.0, 0.2, 0.3, "box")
    assert (box.z_min, box.z_max) == pytest.approx((0.0, 1.5))
    after = world.obstacles_at(2.0)  # 0.5 m along the path
    assert [o.moving for o in after] == [False, True]
    crate = after[1]
    assert crate.object_id == MOVER_ID_BASE and crate.kind == "fruit_crate"
    assert (crate.x, crate.y) == pytest.approx((3.0, -0.5))
    assert crate.yaw == pytest.approx(np.radians(30.0))
    assert (crate.half_x, crate.half_y, crate.z_max) == pytest.approx((0.25, 0.175, 1.24))


def test_obstacles_at_segment_parts_and_trunks():
    world = Simulation(load_scenario("apple-row-navigation"), seed=0, duration=0.5).world
    obs = world.obstacles_at(0.0, trunks=True)
    posts = [o for o in obs if o.kind == "post"]
    wires = [o for o in obs if o.kind == "wire"]
    trunks = [o for o in obs if o.kind == "trunk"]
    assert posts and wires and len(trunks) == len(world.trees)
    assert all(o.shape == "cylinder" and o.half_x == o.half_y == pytest.approx(0.05) for o in posts)
    # a wire runs along its row: a long thin rectangle with yaw 0
    assert all(o.half_x > 5.0 and o.half_y < 0.01 and abs(o.yaw) < 1e-6 for o in wires)
    assert len(world.obstacles_at(0.0)) == len(world.statics)


def test_body_like_copies_the_body_and_changes_no_other(scenario_factory):
    walkers = [{"id": 0, "path": [[3.0, 0.0]]}, {"id": 1, "path": [[3.0, 2.0]]}, {"id": 2, "path": [[3.0, -2.0]]}]
    plain = build_world(scenario_factory(walkers=walkers), np.random.default_rng(5))
    walkers[1] = {**walkers[1], "body_like": 2}
    alike = build_world(scenario_factory(walkers=walkers), np.random.default_rng(5))
    b = {w.id: w.body for w in plain.walkers}
    a = {w.id: w.body for w in alike.walkers}
    assert a[1] == a[2] == b[2] and a[0] == b[0]
    assert b[1] != b[2]
    # the copy reaches the geoms: same reflectivity on every geom of both walkers' torsos
    assert alike.geom_reflectivity[alike.walkers[1].torso_geom] == alike.geom_reflectivity[alike.walkers[2].torso_geom]


def test_body_like_validation(scenario_factory):
    with pytest.raises(ValueError, match="not both"):
        WalkerConfig(path=[(0, 0)], body_like=0, reflectivity=0.5)
    with pytest.raises(ValueError, match="itself"):
        WalkerConfig(id=3, path=[(0, 0)], body_like=3)
    scn = scenario_factory(walkers=[{"id": 0, "path": [[3.0, 0.0]], "body_like": 7}])
    with pytest.raises(ConfigError, match="names no walker"):
        build_world(scn, np.random.default_rng(0))


def test_mover_config_validation():
    with pytest.raises(ValueError):
        MoverConfig(kind="table", path=[(0, 0)])
    with pytest.raises(ValueError):
        MoverConfig(path=[])


def test_movers_and_alleys_change_no_existing_random_stream():
    base = load_scenario("citrus-following")
    extra = base.model_copy(update={"movers": [MoverConfig(path=[(60.0, 30.0), (61.0, 30.0)])]})
    w0 = build_world(base, np.random.default_rng(3))
    w1 = build_world(extra, np.random.default_rng(3))
    assert w0.trees == w1.trees and [w.body for w in w0.walkers] == [w.body for w in w1.walkers]
    assert w1.model.ngeom == w0.model.ngeom + 1 and len(w1.movers) == 1 and w0.movers == []
    # a cross alley removes the trees within it; every other tree is drawn exactly as before
    orch = base.orchard.model_copy(update={"cross_alleys": [(20.0, 2.4)]})
    w2 = build_world(base.model_copy(update={"orchard": orch}), np.random.default_rng(3))
    kept = [(t.row, t.index, t.x, t.y, t.crown_radius) for t in w0.trees if abs(t.x - 20.0) >= 1.2]
    assert [(t.row, t.index, t.x, t.y, t.crown_radius) for t in w2.trees] == kept
    assert len(w2.trees) < len(w0.trees)


class Forward:
    """A stand-in controller: drive straight at 0.5 m/s."""

    def __call__(self, scan, t):
        return 0.5, 0.0


@pytest.mark.parametrize("name", ["orchard-follow", "follow-yard"])
def test_following_scenarios_load_and_simulate(name, tmp_path):
    scn = load_scenario(name)
    assert scn.robot.mode == "external" and scn.robot.max_speed == 1.8 and scn.robot.command_latency == 0.05
    assert scn.lidar.profile == "rplidar_s2" and scn.lidar.xyz == (0.0, 0.0, 1.1)
    worker = next(w for w in scn.walkers if w.id == 0)
    assert worker.speed == 1.0 and len(scn.movers) == 1 and len(scn.walkers) >= 2
    summary = simulate(scn, 1, tmp_path / "run.mcap", duration=1.0, controller=Forward(), threads=1)
    assert summary.scans == 10 and summary.class_counts.get("person", 0) > 0
    assert summary.class_counts.get("trunk", 0) > 0 and summary.class_counts.get("clutter", 0) > 0


def test_orchard_follow_events_fall_within_the_run():
    scn = load_scenario("orchard-follow")
    sim = Simulation(scn, seed=0, duration=1.0)
    worker = next(w for w in sim.world.walkers if w.id == 0)
    assert 60.0 <= worker.script.period <= scn.duration <= worker.script.period + 5.0
    pauses = scn.walkers[0].pauses
    assert pauses[0] == 1.0  # ready beside the robot for 1 s
    assert all(2.0 <= p <= 4.0 for k, p in pauses.items() if k != 0)  # picking stops of 2–4 s
    assert {w.id for w in sim.world.walkers} == {0, 1, 2, 3, 4}
    alike = next(w for w in sim.world.walkers if w.id == 2)
    assert alike.body == worker.body
    for w in sim.world.walkers[1:]:
        assert w.script.cfg.start_time < scn.duration
    # the crate stack stands under the canopy, then blocks the lane centre in front of the robot
    (crate,) = [o for o in sim.world.obstacles_at(14.5) if o.moving]
    assert (crate.x, crate.y) == pytest.approx((11.0, 0.0), abs=0.05) and crate.z_max > scn.lidar.xyz[2]
    # the cross alley leaves a gap in every row where walker 3 crosses
    assert not any(abs(t.x - 22.5) < 1.2 for t in sim.world.trees)


def test_follow_yard_worker_starts_ahead_and_walks_the_whole_run():
    scn = load_scenario("follow-yard")
    worker = next(w for w in scn.walkers if w.id == 0)
    assert np.hypot(*np.subtract(worker.path[0], scn.robot.start[:2])) == pytest.approx(2.2)
    sim = Simulation(scn, seed=0, duration=1.0)
    assert sim.world.terrain.flat and sim.world.model.nmeshface == 0
    assert next(w for w in sim.world.walkers if w.id == 0).script.period > 15.0
