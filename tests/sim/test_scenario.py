"""Scenario files: the built-ins load and are consistent; overrides and invalid scenarios."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pomona.config import builtin_names, resolve_builtin
from pomona.errors import ConfigError
from pomona.sim.scenario import Scenario, WalkerConfig, load_scenario
from pomona.sim.walker import WalkerScript

BUILTINS = ["apple-i-trellis", "apple-i-trellis-flowering", "apple-row-navigation", "apple-v-trellis",
            "apple-v-trellis-flowering", "citrus-following", "follow-fusion", "follow-rgbd", "follow-rgbd-similar", "follow-yard", "kitchen-counting", "orchard-follow",
            "rows-centre", "rows-near", "rows-room", "rows-uturn", "rows-wide"]


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scn.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_builtin_names():
    assert builtin_names("scenarios") == BUILTINS


@pytest.mark.parametrize("name", BUILTINS)
def test_builtins_load_and_reference_real_sensor_profiles(name):
    scn = load_scenario(name)
    assert isinstance(scn, Scenario) and scn.name == name
    assert resolve_builtin("sensors", scn.lidar.profile).is_file()
    ids = [w.id for w in scn.walkers]
    assert len(ids) == len(set(ids))
    # every walker starts within the run
    for w in scn.walkers:
        assert w.start_time < scn.duration


def test_citrus_following_values():
    scn = load_scenario("citrus-following")
    assert scn.duration == 30.0
    assert (scn.orchard.kind, scn.orchard.rows, scn.orchard.row_spacing) == ("citrus", 4, (4.1, 4.3))
    assert scn.terrain.slope_deg == 8.0 and scn.terrain.ridge_height == 0.3 and scn.terrain.ridge_width == 1.75
    assert [w.id for w in scn.walkers] == [0, 1, 2, 3]
    assert scn.walkers[0].pauses == {2: 3.0, 5: 4.0, 8: 2.5}
    assert scn.robot.mode == "follow_walker" and scn.robot.follow_id == 0
    assert scn.lidar.profile == "rplidar_s2" and scn.lidar.xyz == (0.0, 0.0, 1.1)
    assert len(scn.clutter) == 6
    # the followed worker starts exactly follow_distance ahead of the robot
    target = next(w for w in scn.walkers if w.id == scn.robot.follow_id)
    gap = np.hypot(target.path[0][0] - scn.robot.start[0], target.path[0][1] - scn.robot.start[1])
    assert gap == pytest.approx(scn.robot.follow_distance)
    # and is still walking (not at the end of its path) when the run ends: 37.3 m at 0.8 m/s + 9.5 s of pauses
    script = WalkerScript(target)
    assert script.knots_d[-1] == pytest.approx(37.318, abs=1e-3)
    assert script.period == pytest.approx(script.knots_d[-1] / 0.8 + 9.5)
    assert script.period > scn.duration


def test_kitchen_counting_values():
    scn = load_scenario("kitchen-counting")
    assert scn.room is not None
    assert scn.room.doors == [("south", 4.2, 1.0), ("east", 2.6, 1.0)]
    assert scn.robot.mode == "static" and scn.robot.start == (0.25, 0.25, 45.0)
    assert scn.lidar.profile == "hokuyo_ust30lx" and scn.lidar.xyz[2] == 0.75
    assert scn.orchard.kind == "none" and scn.terrain.slope_deg == 0.0
    assert len(scn.walkers) == 6
    assert [w.appear for w in scn.walkers] == [False] * 5 + [True]
    # walkers that appear later start outside the room (x > 6 or y < 0) so they are counted coming in
    for w in scn.walkers:
        if not w.appear:
            x, y = w.path[0]
            assert x > scn.room.x_max or y < scn.room.y_min


def test_override_duration_and_nested():
    scn = load_scenario("citrus-following", ["duration=3"])
    assert scn.duration == 3.0
    scn = load_scenario("citrus-following", ["terrain.slope_deg=12", "robot.noise.gyro_std=0.0", "lidar.xyz=[0, 0, 0.9]"])
    assert scn.terrain.slope_deg == 12.0 and scn.robot.noise.gyro_std == 0.0 and scn.lidar.xyz == (0.0, 0.0, 0.9)
    # untouched values survive
    assert scn.terrain.ridge_height == 0.3 and scn.duration == 30.0


def test_unknown_key_is_named():
    with pytest.raises(ConfigError, match=r"durration: unknown key"):
        load_scenario("citrus-following", ["durration=3"])
    with pytest.raises(ConfigError, match=r"robot\.wheels: unknown key"):
        load_scenario("kitchen-counting", ["robot.wheels=4"])


def test_out_of_range_value_is_named():
    with pytest.raises(ConfigError, match=r"terrain\.slope_deg"):
        load_scenario("citrus-following", ["terrain.slope_deg=30"])
    with pytest.raises(ConfigError, match=r"duration"):
        load_scenario("citrus-following", ["duration=0"])
    with pytest.raises(ConfigError, match=r"walkers\.0\.speed"):
        load_scenario("citrus-following", ["walkers=[{path: [[0, 0]], speed: 5}]"])


def test_path_mode_needs_a_path():
    with pytest.raises(ConfigError, match="robot.mode 'path' needs robot.path"):
        load_scenario("kitchen-counting", ["robot.mode=path"])
    scn = load_scenario("kitchen-counting", ["robot.mode=path", "robot.path=[[1, 1], [2, 2]]"])
    assert scn.robot.path == [(1.0, 1.0), (2.0, 2.0)]


def test_duplicate_walker_ids(tmp_path):
    path = write(tmp_path, """
name: dup
walkers:
  - {id: 1, path: [[0, 0], [1, 0]]}
  - {id: 1, path: [[0, 1]]}
""")
    with pytest.raises(ConfigError, match="walker ids must be unique"):
        load_scenario(path)
    # walkers without ids are not duplicates of each other
    ok = write(tmp_path, "name: ok\nwalkers:\n  - {path: [[0, 0]]}\n  - {path: [[1, 1]]}\n  - {id: 0, path: [[2, 2]]}\n")
    assert [w.id for w in load_scenario(ok).walkers] == [None, None, 0]


def test_scenario_from_own_file_with_defaults(tmp_path):
    scn = load_scenario(write(tmp_path, "name: mine\n"))
    assert scn.name == "mine" and scn.duration == 10.0
    assert scn.orchard.kind == "none" and scn.walkers == [] and scn.room is None
    assert scn.robot.mode == "static" and scn.lidar.profile == "rplidar_s2"
    assert (scn.odom_rate_hz, scn.imu_rate_hz) == (50.0, 200.0)


def test_scenario_needs_a_name(tmp_path):
    with pytest.raises(ConfigError, match="name"):
        load_scenario(write(tmp_path, "duration: 5\n"))


def test_unknown_scenario_lists_builtins():
    with pytest.raises(ConfigError, match=r"unknown scenario 'citrus'; built-in: apple-i-trellis, apple-i-trellis-flowering, apple-row-navigation, "
                       r"apple-v-trellis, apple-v-trellis-flowering, citrus-following, follow-fusion, follow-rgbd, follow-rgbd-similar, follow-yard, kitchen-counting, "
                       r"orchard-follow, rows-centre, rows-near, rows-room, rows-uturn, rows-wide"):
        load_scenario("citrus")


def test_missing_scenario_file():
    with pytest.raises(ConfigError, match="not found"):
        load_scenario("/nonexistent/dir/scn.yaml")


def test_walker_config_validation():
    with pytest.raises(ValueError):
        WalkerConfig(path=[])
    with pytest.raises(ValueError):
        WalkerConfig(path=[(0, 0)], speed=-1)
    with pytest.raises(ValueError):
        WalkerConfig(path=[(0, 0)], reflectivity=0.0)
    w = WalkerConfig(path=[(0, 0), (1, 1)], pauses={"1": "2.5"})  # YAML-ish strings are coerced
    assert w.pauses == {1: 2.5}
