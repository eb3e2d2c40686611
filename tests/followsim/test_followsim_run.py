"""Closed-loop following in the simulator: the robot drives on the supervisor's commands (issue 5)."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import ConfigError
from pomona.follow import State
from pomona.followsim.runner import run_follow
from pomona.followsim.score import score_run
from pomona.sim.scenario import load_scenario


@pytest.fixture(scope="module")
def yard_run(tmp_path_factory):
    """Six seconds of follow-yard, seed 3, with an MCAP."""
    out = tmp_path_factory.mktemp("follow") / "run.mcap"
    return run_follow(load_scenario("follow-yard"), 3, duration=6.0, out=out)


def test_the_robot_locks_on_and_follows_the_worker(yard_run):
    """It locks within the first second, follows, drives forward and never touches anyone."""
    states = yard_run.frames.state
    assert State.FOLLOW.value in states[:10]
    rep = score_run(yard_run)
    assert rep["correct_tracking_rate"] > 0.8
    assert rep["collisions"] == 0
    assert max(yard_run.ticks.true_v) > 0.5  # it drove
    assert rep["min_person_distance_m"] > 0.0


def test_report_has_the_named_keys(yard_run):
    """The JSON keys the issue names, fractions summing to one, a localisation error."""
    rep = score_run(yard_run)
    for key in ("correct_tracking_rate", "collisions", "ct", "cl", "wt", "wl"):
        assert key in rep
    assert rep["ct"] + rep["cl"] + rep["wt"] + rep["wl"] == pytest.approx(1.0)
    assert 0.0 <= rep["loc_error_mean"] <= rep["loc_error_max"]
    assert rep["frames"] == len(yard_run.frames.t)


def test_the_mcap_holds_commands_states_and_targets(yard_run):
    """/cmd_vel at the control rate (Twist), /follow/state per scan, /follow/target when locked."""
    from pomona.io.reader import open_recording

    with open_recording(yard_run.path) as rec:
        assert rec.topics["/cmd_vel"].msgtype == "geometry_msgs/msg/Twist"
        assert rec.topics["/cmd_vel"].count == len(yard_run.ticks.t)
        assert rec.topics["/follow/state"].count == len(yard_run.steps)
        states = [m.msg.data for m in rec.messages("/follow/state")]
        vs = np.array([m.msg.linear.x for m in rec.messages("/cmd_vel")])
    assert states == [s.state.value for s in yard_run.steps]
    np.testing.assert_allclose(vs, yard_run.ticks.v)


def test_same_seed_same_run():
    """Determinism: the same scenario and seed give the same states and commands."""
    a = run_follow(load_scenario("follow-yard"), 5, duration=2.0)
    b = run_follow(load_scenario("follow-yard"), 5, duration=2.0)
    assert a.frames.state == b.frames.state and a.ticks.v == b.ticks.v


def test_scripted_robot_is_refused():
    """A scenario whose robot is not driven externally cannot run closed loop."""
    with pytest.raises(ConfigError, match="external"):
        run_follow(load_scenario("citrus-following"), 0, duration=1.0)
    with pytest.raises(ConfigError, match="walker with id 7"):
        run_follow(load_scenario("follow-yard"), 0, duration=1.0, target_walker=7)


def test_stale_scans_stop_the_robot_within_200_ms():
    """A scan filter that drops every scan after 3 s: zero command from 3 s + 0.2 s (+ one tick) on."""
    run = run_follow(load_scenario("follow-yard"), 3, duration=5.0,
                     scan_filter=lambda i, t, scan, pose: (None, pose) if t >= 3.0 else (scan, pose))
    t = np.array(run.ticks.t)
    v, w = np.array(run.ticks.v), np.array(run.ticks.w)
    last = max(np.array(run.frames.t)[np.array(run.frames.delivered)]) + 0.1  # the last scan's arrival
    assert np.any(v[(t > 2.0) & (t < last)] > 0)  # it was moving before
    late = t > last + 0.2 + 0.02 + 1e-9
    assert late.any() and np.all(v[late] == 0) and np.all(w[late] == 0)


def test_collisions_while_moving_counts_only_episodes_that_began_with_the_base_moving():
    """Three episodes: the robot driving into a crate, a walker brushing the standing robot, the robot turning
    into a person: collisions 3, collisions_while_moving 2 (hand-built ticks)."""
    from pomona.followsim.clearance import Clearance
    from pomona.followsim.runner import FollowRun, FrameLog, TickLog

    inf = float("inf")
    free, crate, person = Clearance(inf, 1.0, 1.0, inf), Clearance(inf, 1.0, -0.01, inf), Clearance(inf, -0.02, 1.0, inf)
    seq = [(free, 0.5, 0.0), (crate, 0.5, 0.0), (crate, 0.0, 0.0), (free, 0.0, 0.0), (person, 0.0, 0.0),
           (person, 0.0, 0.0), (free, 0.0, 0.0), (person, 0.0, 0.6), (free, 0.0, 0.0)]
    tk = TickLog()
    for i, (c, v, w) in enumerate(seq):
        tk.t.append(i * 0.02)
        tk.v.append(v)
        tk.w.append(w)
        tk.true_v.append(v)
        tk.true_w.append(w)
        tk.clearance.append(c)
        tk.last_delivery.append(0.0)
        tk.robot_pose.append((0.0, 0.0, 0.0))
        tk.worker_xy.append((2.0, 0.0))
    fr = FrameLog(t=[0.0], delivered=[True], state=["follow"], output_xy=[np.array([2.0, 0.0])],
                  target_xy=[np.array([2.0, 0.0])], target_visible=[True], others_xy=[np.zeros((0, 2))],
                  emergency_justified=[False], hazard=[False], output_map=[np.array([2.0, 0.0])])
    run = FollowRun("hand", 0, 0.2, 0, fr, tk, [], [], [0.001])
    rep = score_run(run)
    assert rep["collisions"] == 3 and rep["collisions_by_kind"]["other_person"] == 2
    assert rep["collisions_while_moving"] == 2
