"""The Follower with the shipped torso model: stale input, clock jumps, invalid scans, and the state → command chain.

Scans are hand-built (all +inf: an empty world, or NaN). Where a locked target is needed the
detector is replaced by a stub that reports one person at a fixed position, so the test
exercises the real tracker, lock, obstacles, supervisor and pursuit but not the model's
classifier (which another test suite covers).
"""

from __future__ import annotations

import numpy as np
import pytest

from pomona.follow import Follower, State
from pomona.follow.states import Command
from pomona.types import LaserScan
from tests.follow.synthetic import follow_config, segment_scan, uniform_scan

MS = 1_000_000
POSE = np.zeros(3)


def empty(stamp_ns: int):
    """An empty world: every range +inf."""
    return uniform_scan(np.inf, stamp_ns)


@pytest.fixture
def follower():
    """A Follower with the shipped torso model and the pinned configuration (default tracker)."""
    return Follower("torso", follow_config())


def with_person(f: Follower, monkeypatch, x: float, y: float = 0.0) -> Follower:
    """Make ``f``'s detector report one person at ``(x, y)`` (scan frame) in every scan."""
    monkeypatch.setattr(f.people.detector, "detect_array", lambda scan: np.array([[x, y, 0.9]]))
    return f


def run(f: Follower, n: int, t0_ms: int = 0, scan=empty):
    """Feed ``n`` scans 100 ms apart (stamp = receive time) from ``t0_ms``; the steps."""
    return [f.on_scan(scan((t0_ms + 100 * i) * MS), POSE, (t0_ms + 100 * i) * MS) for i in range(n)]


def test_empty_world_is_idle_and_still(follower):
    """No one in view: idle, zero command, no obstacle, no transition."""
    steps = run(follower, 3)
    assert all(s.state is State.IDLE and s.command.is_zero and s.target_id is None for s in steps)
    assert all(s.obstacles.count == 0 for s in steps)
    assert follower.supervisor.transitions == []


def test_tick_before_any_scan_is_zero(follower):
    """Before the first scan the command is zero and the state idle."""
    assert follower.tick(5_000 * MS).is_zero and follower.state is State.IDLE


def test_stale_scans_give_zero_from_tick(follower, monkeypatch):
    """Following at v > 0: tick keeps the command 150 ms after the last scan and returns zero at 250 ms."""
    with_person(follower, monkeypatch, 2.5)
    steps = run(follower, 7)
    assert steps[-1].state is State.FOLLOW
    cmd = steps[-1].command
    assert cmd.v > 0
    assert follower.tick(750 * MS) == cmd
    assert follower.tick(850 * MS) == Command(0.0, 0.0)
    assert follower.state is State.FAILSAFE
    assert follower.supervisor.transitions[-1].reason == "no scan for 250 ms"


def test_stale_empty_world_goes_failsafe(follower):
    """Empty-world scans that stop: fail-safe after > 0.2 s, not at 0.15 s."""
    run(follower, 2)
    assert follower.tick(250 * MS).is_zero and follower.state is State.IDLE
    assert follower.tick(310 * MS).is_zero and follower.state is State.FAILSAFE


def test_follow_command_is_the_speed_law_rate_limited(follower, monkeypatch):
    """Person 2.5 m ahead: distance 2.5 + 0.08 − 0.6 = 1.98 m; v rises 0.1 m/s, then holds 0.8 × 0.18 = 0.144 m/s."""
    with_person(follower, monkeypatch, 2.5)
    steps = run(follower, 8)
    first = next(i for i, s in enumerate(steps) if s.state is State.FOLLOW)
    assert all(s.state is State.IDLE for s in steps[:first])
    s = steps[first]
    assert s.lock == "locked" and s.target_id is not None
    assert s.target_distance == pytest.approx(1.98)
    np.testing.assert_allclose(s.target_xy, [2.58, 0.0], atol=1e-9)
    assert s.command.v == pytest.approx(0.1) and s.command.w == pytest.approx(0.0)
    assert steps[first + 1].command.v == pytest.approx(0.144)
    assert [str(t) for t in s.transitions] == [f"{first * 0.1:.3f} s idle -> follow: target at 1.98 m"]


@pytest.mark.parametrize(("x", "state"), [(1.4, State.STOP), (2.0, State.ROTATE)])
def test_near_target_stops_or_rotates(follower, monkeypatch, x, state):
    """Person at 1.4 m (0.88 m from the front): stop; at 2.0 m (1.48 m): rotate, straight ahead so ω = 0."""
    with_person(follower, monkeypatch, x)
    steps = run(follower, 7)
    assert steps[-1].state is state
    assert steps[-1].command.is_zero


def test_obstacle_in_front_is_an_emergency_stop(follower, monkeypatch):
    """A wall 0.5 m in front of the robot between it and the person: emergency stop, zero command."""
    with_person(follower, monkeypatch, 2.5)
    wall = lambda stamp: segment_scan([((1.1, -0.3), (1.1, 0.3))], n=1440, stamp_ns=stamp)  # noqa: E731
    steps = run(follower, 7, scan=wall)
    last = steps[-1]
    assert last.lock == "locked"
    assert last.state is State.EMERGENCY_STOP
    assert last.obstacles.emergency
    assert last.reason.startswith("obstacle 0.50 m ahead")
    assert last.command.is_zero


def test_backwards_stamp_fails_safe_and_resets_tracking(follower, monkeypatch):
    """A scan stamped 0.4 s before the last: fail-safe, zero command, tracker reset, path cleared, target lost."""
    with_person(follower, monkeypatch, 2.5)
    steps = run(follower, 10)
    assert steps[-1].state is State.FOLLOW and len(follower.path.points) > 0
    s = follower.on_scan(empty(500 * MS), POSE, 1_000 * MS)
    assert s.state is State.FAILSAFE
    assert s.reason == "scan clock jumped by -0.400 s"
    assert s.command.is_zero
    assert "target lost: tracker reset" in s.events
    assert s.lock == "lost" and follower.lock.status == "lost"
    assert follower.people.tracker.stats.resets == 1
    assert follower.path.points.shape == (0, 2)
    assert [(t.old, t.new) for t in s.transitions] == [(State.FOLLOW, State.FAILSAFE)]


def test_a_scan_too_old_at_its_arrival_is_not_acted_on(follower, monkeypatch):
    """Following; then a scan received 0.3 s after its stamp (a stalled driver, a backlog): fail-safe, zero, the
    tracker and the lock untouched; fresh scans afterwards recover after supervisor.recover_scans. A scan stamped
    after its arrival (the lidar's clock ahead of the robot's) is refused the same way."""
    with_person(follower, monkeypatch, 2.5)
    assert run(follower, 10)[-1].state is State.FOLLOW
    target = follower.lock.target_id
    s = follower.on_scan(empty(1_000 * MS), POSE, 1_300 * MS)
    assert s.state is State.FAILSAFE and s.command.is_zero and follower.command.is_zero
    assert s.reason == "scan is 0.30 s old at its arrival" and s.events == [s.reason]
    assert follower.people.tracker.stats.resets == 0 and follower.lock.status == "locked"
    assert follower.lock.target_id == target
    steps = run(follower, 4, t0_ms=1_400)
    assert [x.state for x in steps] == [State.FAILSAFE, State.FAILSAFE, State.FOLLOW, State.FOLLOW]
    s = follower.on_scan(empty(2_100 * MS), POSE, 1_850 * MS)
    assert s.state is State.FAILSAFE and "stamped 0.25 s after its arrival" in s.reason
    ok = follower.on_scan(empty(2_200 * MS), POSE, 2_200 * MS + 199 * MS)  # just inside the limit
    assert "old at its arrival" not in ok.reason


def test_backwards_stamp_in_an_empty_world(follower):
    """Empty world, a stamp going back 0.1 s: fail-safe and exactly one tracker reset."""
    run(follower, 3)
    s = follower.on_scan(empty(100 * MS), POSE, 300 * MS)
    assert s.state is State.FAILSAFE and s.reason == "scan clock jumped by -0.100 s"
    assert follower.people.tracker.stats.resets == 1


def test_a_repeated_stamp_is_not_a_clock_jump(follower, monkeypatch):
    """The same stamp twice (a duplicate message): no fail-safe, no reset, the target stays locked."""
    with_person(follower, monkeypatch, 2.5)
    steps = run(follower, 10)
    assert steps[-1].state is State.FOLLOW
    s = follower.on_scan(empty(900 * MS), POSE, 1_000 * MS)
    assert s.state is State.FOLLOW and s.lock == "locked"
    assert follower.people.tracker.stats.resets == 0


def test_forward_clock_jump_fails_safe(follower):
    """A stamp 1.5 s after the last (> max_clock_step_s 1 s): fail-safe with a tracker reset."""
    run(follower, 2)
    s = follower.on_scan(empty(1_600 * MS), POSE, 200 * MS)
    assert s.state is State.FAILSAFE and s.reason == "scan clock jumped by +1.500 s"
    assert follower.people.tracker.stats.resets == 1


def test_nan_scans_fail_safe_and_recover_after_three_good_scans(follower):
    """NaN-filled scans: fail-safe (100 % invalid ahead); then two good scans stay fail-safe, the third is idle."""
    nan = lambda stamp: uniform_scan(np.nan, stamp)  # noqa: E731
    steps = run(follower, 2, scan=nan)
    assert all(s.state is State.FAILSAFE and s.command.is_zero for s in steps)
    assert steps[0].reason == "100% of the beams ahead are invalid"
    assert steps[0].obstacles.invalid_fraction == 1.0
    later = run(follower, 3, t0_ms=200)
    assert [s.state for s in later] == [State.FAILSAFE, State.FAILSAFE, State.IDLE]


@pytest.mark.parametrize(("n_nan", "state"), [(40, State.IDLE), (41, State.FAILSAFE)])
def test_invalid_fraction_threshold(follower, n_nan, state):
    """80 beams at −40°…39°, all ahead: 40 NaN (50 %, not > 50 %) is acceptable, 41 NaN fails safe; +inf never counts."""
    r = np.full(80, np.inf)
    r[:n_nan] = np.nan
    scan = LaserScan(r.astype(np.float32), np.radians(-40.0), np.radians(1.0), 0.05, 30.0, 0, "laser")
    s = follower.on_scan(scan, POSE, 0)
    assert s.obstacles.invalid_fraction == pytest.approx(n_nan / 80)
    assert s.state is state


def test_default_lost_after_is_below_the_tracker_coast_time():
    """Defaults: target.lost_after_s stays below the tracker's max_coast_s (config.py: 'keep it below')."""
    from pomona.follow import FollowConfig
    from pomona.tracking.pipeline import PeopleTrackerConfig

    assert FollowConfig().target.lost_after_s < PeopleTrackerConfig().tracker.max_coast_s
