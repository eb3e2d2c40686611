"""The supervisor's state machine: priorities, distance boundaries, stale-input fail-safe, recovery, transition log."""

from __future__ import annotations

import logging

import pytest

from pomona.follow.config import SupervisorConfig
from pomona.follow.states import STOPPED, Command, State, Transition
from pomona.follow.supervisor import Situation, Supervisor
from tests.follow.synthetic import SUPERVISOR

MS = 1_000_000


def locked(stamp_ns: int, distance: float) -> Situation:
    """A sound scan with the target locked ``distance`` m from the front edge."""
    return Situation(stamp_ns, lock="locked", target_distance=distance)


def test_supervisor_config_rejects_rotate_below_stop():
    """rotate_distance < stop_distance is a configuration error."""
    with pytest.raises(ValueError, match="rotate_distance"):
        SupervisorConfig(stop_distance=1.5, rotate_distance=1.0)


def test_states_that_move_and_the_zero_command():
    """Only follow and rotate may move; STOPPED is the zero command."""
    assert {s for s in State if s.moves} == {State.FOLLOW, State.ROTATE}
    assert STOPPED.is_zero and not Command(0.1, 0.0).is_zero and not Command(0.0, -0.1).is_zero
    assert str(Transition(1_500_000_000, State.IDLE, State.FOLLOW, "x")) == "1.500 s idle -> follow: x"


def test_starts_idle():
    """A new supervisor is idle with no transitions."""
    sup = Supervisor(SUPERVISOR)
    assert sup.state is State.IDLE and sup.transitions == []


@pytest.mark.parametrize(("distance", "state"), [
    (0.5, State.STOP),
    (0.99, State.STOP),
    (1.0, State.ROTATE),  # 1.0 is not < 1.0
    (1.25, State.ROTATE),
    (1.5, State.ROTATE),  # 1–1.5 m inclusive
    (1.51, State.FOLLOW),
    (4.0, State.FOLLOW),
])
def test_distance_boundaries(distance, state):
    """< 1 m stop, 1–1.5 m rotate, > 1.5 m follow."""
    assert Supervisor(SUPERVISOR).decide(locked(0, distance), 0) is state


@pytest.mark.parametrize(("situation", "state"), [
    (Situation(0, input_problem="bad", obstacle="wall", lock="verifying", target_distance=3.0), State.FAILSAFE),
    (Situation(0, obstacle="wall", lock="verifying", target_distance=3.0), State.EMERGENCY_STOP),
    (Situation(0, obstacle="wall", lock="locked", target_distance=0.5), State.EMERGENCY_STOP),
    (Situation(0, lock="verifying", target_distance=3.0), State.REID),
    (Situation(0, lock="lost", target_distance=3.0), State.LOST),
    (Situation(0, lock="none", target_distance=3.0), State.IDLE),
    (Situation(0, lock="locked", target_distance=None), State.IDLE),
    (Situation(0, lock="locked", target_distance=3.0), State.FOLLOW),
])
def test_priorities(situation, state):
    """Input problem > obstacle > verifying > lost > no target > distances."""
    assert Supervisor(SUPERVISOR).decide(situation, 0) is state


def test_stale_input_fails_safe_after_200_ms_not_before():
    """No tick fail-safe before the first scan; after a scan at 0 s: 190 ms and 200 ms fine, 210 ms fail-safe."""
    sup = Supervisor(SUPERVISOR)
    assert sup.tick(10_000 * MS) is State.IDLE  # no scan yet: nothing is stale
    sup.decide(locked(0, 3.0), 0)
    assert sup.tick(190 * MS) is State.FOLLOW
    assert sup.tick(200 * MS) is State.FOLLOW  # gap = 0.2 s is not > 0.2 s
    assert sup.tick(210 * MS) is State.FAILSAFE
    assert sup.transitions[-1] == Transition(210 * MS, State.FOLLOW, State.FAILSAFE, "no scan for 210 ms")


def test_tick_measures_from_the_last_received_scan():
    """The stale timer restarts at each scan's receive time."""
    sup = Supervisor(SUPERVISOR)
    for t in (0, 100, 200, 300):
        sup.decide(locked(t * MS, 3.0), t * MS)
        assert sup.tick((t + 150) * MS) is State.FOLLOW
    assert sup.tick(520 * MS) is State.FAILSAFE


def test_recovery_needs_recover_scans_good_scans():
    """After a fail-safe, the 1st and 2nd good scans stay fail-safe; the 3rd gives the normal state."""
    sup = Supervisor(SUPERVISOR)
    sup.decide(locked(0, 3.0), 0)
    sup.tick(300 * MS)
    assert sup.state is State.FAILSAFE
    assert sup.decide(locked(400 * MS, 3.0), 400 * MS) is State.FAILSAFE
    assert sup.reason == "recovering (1/3 good scans)"
    assert sup.decide(locked(500 * MS, 3.0), 500 * MS) is State.FAILSAFE
    assert sup.reason == "recovering (2/3 good scans)"
    assert sup.decide(locked(600 * MS, 3.0), 600 * MS) is State.FOLLOW
    assert sup.decide(locked(700 * MS, 3.0), 700 * MS) is State.FOLLOW


def test_bad_scan_during_recovery_restarts_the_count():
    """An input problem in the middle of recovery resets the count of good scans."""
    sup = Supervisor(SUPERVISOR.model_copy(update={"recover_scans": 2}))
    assert sup.decide(Situation(0, input_problem="NaN"), 0) is State.FAILSAFE
    sup.decide(locked(100 * MS, 3.0), 100 * MS)  # 1/2
    sup.decide(Situation(200 * MS, input_problem="NaN"), 200 * MS)
    assert sup.decide(locked(300 * MS, 3.0), 300 * MS) is State.FAILSAFE  # 1/2 again
    assert sup.decide(locked(400 * MS, 3.0), 400 * MS) is State.FOLLOW


def test_recover_scans_one_leaves_at_the_first_good_scan():
    """With recover_scans = 1 the first good scan after a fail-safe leaves it."""
    sup = Supervisor(SUPERVISOR.model_copy(update={"recover_scans": 1}))
    sup.decide(Situation(0, input_problem="clock jump"), 0)
    assert sup.decide(locked(100 * MS, 0.5), 100 * MS) is State.STOP


def test_every_transition_is_logged_with_its_reason(caplog):
    """Each change of state is one Transition (old, new, reason) and one log record; no change, no transition."""
    sup = Supervisor(SUPERVISOR)
    with caplog.at_level(logging.INFO, logger="pomona.follow"):
        sup.decide(locked(0, 3.0), 0)  # idle -> follow
        sup.decide(locked(100 * MS, 2.5), 100 * MS)  # still follow: no transition
        sup.decide(locked(200 * MS, 1.2), 200 * MS)  # -> rotate
        sup.decide(locked(300 * MS, 0.8), 300 * MS)  # -> stop
        sup.decide(locked(400 * MS, 0.7), 400 * MS)  # still stop
        sup.decide(Situation(500 * MS, obstacle="obstacle 0.40 m ahead", lock="locked", target_distance=3.0), 500 * MS)
        sup.decide(Situation(600 * MS, lock="lost"), 600 * MS)
        sup.decide(Situation(700 * MS, lock="verifying"), 700 * MS)
        sup.decide(Situation(800 * MS, input_problem="60% of the beams ahead are invalid"), 800 * MS)
        sup.decide(Situation(900 * MS, input_problem="60% of the beams ahead are invalid"), 900 * MS)  # no change
    got = [(t.stamp_ns // MS, t.old, t.new) for t in sup.transitions]
    assert got == [
        (0, State.IDLE, State.FOLLOW),
        (200, State.FOLLOW, State.ROTATE),
        (300, State.ROTATE, State.STOP),
        (500, State.STOP, State.EMERGENCY_STOP),
        (600, State.EMERGENCY_STOP, State.LOST),
        (700, State.LOST, State.REID),
        (800, State.REID, State.FAILSAFE),
    ]
    assert all(t.reason for t in sup.transitions)
    assert sup.transitions[0].reason == "target at 3.00 m"
    assert sup.transitions[3].reason == "obstacle 0.40 m ahead"
    assert sup.transitions[-1].reason == "60% of the beams ahead are invalid"
    records = [r.getMessage() for r in caplog.records if r.name == "pomona.follow"]
    assert records == [str(t) for t in sup.transitions]


def test_no_transition_while_the_state_stays_but_the_reason_updates():
    """Repeated follow decisions add no transition; the current reason follows the latest scan."""
    sup = Supervisor(SUPERVISOR)
    sup.decide(locked(0, 3.0), 0)
    sup.decide(locked(100 * MS, 2.0), 100 * MS)
    assert len(sup.transitions) == 1
    assert sup.reason == "target at 2.00 m"


def test_repeated_stale_ticks_log_one_transition():
    """Ticks that keep finding the input stale add no further transitions."""
    sup = Supervisor(SUPERVISOR)
    sup.decide(locked(0, 3.0), 0)
    for t in (300, 400, 500):
        sup.tick(t * MS)
    assert [(t.old, t.new) for t in sup.transitions] == [(State.IDLE, State.FOLLOW), (State.FOLLOW, State.FAILSAFE)]


def test_the_timer_clock_going_back_is_stale_input():
    """The node's clock goes back (a bag replayed again with /clock): the last scan's age is unknown → fail-safe at
    once, not only once the old stamp is passed; a jitter within the stale limit is not."""
    sup = Supervisor()
    sup.decide(Situation(0, "", "", "locked", 2.5), 10_000 * MS)
    assert sup.state is State.FOLLOW
    assert sup.tick(9_900 * MS) is State.FOLLOW  # 0.1 s back: jitter
    assert sup.tick(4_000 * MS) is State.FAILSAFE
    assert sup.transitions[-1].reason == "the clock went back 6.00 s since the last scan"
