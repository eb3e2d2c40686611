"""Fault injection and the invariants (issue 5): the checks must catch violations made on purpose."""

from __future__ import annotations

import numpy as np

from pomona.followsim.clearance import Clearance
from pomona.followsim.faults import FAULTS, INVARIANTS, Fault, FaultFilter, check_invariants, draw_faults, run_campaign
from pomona.followsim.runner import FollowRun, FrameLog, TickLog
from pomona.types import LaserScan

FREE = Clearance(np.inf, np.inf, np.inf, np.inf)


def _scan(t: float) -> LaserScan:
    return LaserScan(np.full(360, 5.0, np.float32), -np.pi, np.radians(1.0), 0.05, 30.0, stamp_ns=int(t * 1e9),
                     frame_id="laser")


def test_draw_faults_is_seeded_and_valid():
    """One or two distinct faults of the known kinds, reproducible from the seed."""
    a = draw_faults(np.random.default_rng(4), 10.0)
    assert a == draw_faults(np.random.default_rng(4), 10.0)
    assert 1 <= len(a) <= 2 and len({f.kind for f in a}) == len(a) and all(f.kind in FAULTS for f in a)


def test_filter_freeze_nan_clock_and_drift():
    """Freeze drops scans in its window; a 360° NaN burst blanks the scan; a clock jump shifts stamps; drift moves the pose."""
    pose = np.zeros(3)
    f = FaultFilter([Fault("freeze", 1.0, 0.5)], np.random.default_rng(0))
    assert f(0, 0.9, _scan(0.9), pose)[0] is not None and f(0, 1.2, _scan(1.2), pose)[0] is None
    f = FaultFilter([Fault("nan_burst", 1.0, 0.3, 360.0)], np.random.default_rng(0))
    assert np.isnan(f(0, 1.1, _scan(1.1), pose)[0].ranges).all()
    assert np.isfinite(f(0, 1.4, _scan(1.4), pose)[0].ranges).all()
    f = FaultFilter([Fault("clock_jump", 1.0, 0.0, 2.0, -1.0)], np.random.default_rng(0))
    assert f(0, 1.5, _scan(1.5), pose)[0].stamp_ns == int(1.5e9) - int(2e9)
    f = FaultFilter([Fault("odom_drift", 1.0, 10.0, 0.1, 0.05)], np.random.default_rng(0))
    np.testing.assert_allclose(f(0, 3.0, _scan(3.0), pose)[1], [0.2, 0.1, 0.1])


def _run(n_scans: int, ticks: list[tuple[float, float, float, float]], hazard=None) -> FollowRun:
    """A hand-made run: scans every 0.1 s, ticks (t, v, last_delivery, true_v)."""
    fr = FrameLog()
    for i in range(n_scans):
        fr.t.append(0.1 * i)
        fr.delivered.append(True)
        fr.state.append("follow")
        fr.output_xy.append(np.array([2.0, 0.0]))
        fr.target_xy.append(np.array([2.0, 0.0]))
        fr.target_visible.append(True)
        fr.others_xy.append(np.zeros((0, 2)))
        fr.hazard.append(bool(hazard[i]) if hazard is not None else False)
        fr.emergency_justified.append(False)
    tk = TickLog()
    for t, v, last, tv in ticks:
        tk.t.append(t), tk.v.append(v), tk.w.append(0.0), tk.true_v.append(tv), tk.true_w.append(0.0)
        tk.last_delivery.append(last), tk.clearance.append(FREE)
    return FollowRun("test", 0, 1.0, 0, fr, tk, [], [], [])


def test_no_violation_in_a_clean_run():
    """Moving with fresh scans and no hazard: nothing to report."""
    run = _run(10, [(0.02 * k, 1.0, 0.02 * k - 0.05, 1.0) for k in range(50)])
    assert sum(check_invariants(run, 0.1).values()) == 0


def test_moving_on_stale_input_is_caught():
    """The last scan arrived at 0.3 s; still commanding 1 m/s at 0.6 s: one stale_stop episode."""
    ticks = [(0.02 * k, 1.0, min(0.02 * k, 0.3), 1.0) for k in range(50)]
    assert check_invariants(_run(10, ticks), 0.1)["stale_stop"] == 1


def test_driving_on_into_an_obstacle_is_caught_after_the_allowance():
    """A hazard from scan 3 on (known at 0.4 s): forward command past 0.4 + 0.2 s is one obstacle_motion episode."""
    hazard = [i >= 3 for i in range(10)]
    ok = [(0.02 * k, 1.0 if 0.02 * k <= 0.6 else 0.0, 0.02 * k, 1.0) for k in range(50)]
    assert check_invariants(_run(10, ok, hazard), 0.1)["obstacle_motion"] == 0
    bad = [(0.02 * k, 1.0, 0.02 * k, 1.0) for k in range(50)]
    assert check_invariants(_run(10, bad, hazard), 0.1)["obstacle_motion"] == 1


def test_collisions_count_only_when_the_robot_moves():
    """Overlap while moving is a violation; someone walking into the standing robot is not."""
    ticks = [(0.02 * k, 0.0, 0.02 * k, 0.0) for k in range(20)]
    run = _run(3, ticks)
    run.ticks.clearance[5] = Clearance(np.inf, -0.1, np.inf, np.inf)
    assert check_invariants(run, 0.1)["collision"] == 0
    run.ticks.true_v[5] = 0.5
    assert check_invariants(run, 0.1)["collision"] == 1


def test_a_small_campaign_reports_every_fault_and_invariant():
    """Two runs: the summary names every invariant and fault type, with counts."""
    out = run_campaign(2, 7, duration=5.0)
    assert out["runs"] == 2 and set(out["violations_by_invariant"]) == set(INVARIANTS)
    assert set(out["violations_by_fault"]) == set(FAULTS)
    assert out["violations"] == sum(out["violations_by_invariant"].values())
    assert sum(out["runs_by_fault"].values()) >= 2
