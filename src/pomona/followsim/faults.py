"""Fault injection: many short randomised closed-loop runs, safety invariants checked on every frame (issue 5).

Each run draws one or two faults (:data:`FAULTS`) with random timing and size and
runs the ``follow-yard`` scenario (or another) closed loop:

* ``freeze`` — the driver stops delivering scans for 0.3–2 s;
* ``dropout`` — for 3 s each scan is lost with probability 0.3;
* ``nan_burst`` — for 3–15 scans a sector of 30–360° reads NaN (REP 117: erroneous);
* ``clock_jump`` — from some scan on, the stamps jump by ±1.5–10 s;
* ``odom_drift`` — the odometry given to the follower drifts (0.05–0.2 m/s, 0.02–0.1 rad/s);
* ``target_swap`` — a look-alike (same body and clothing) walks close past the worker;
* ``obstacle`` — a crate is pushed, or a person steps, into the robot's path 1 m
  behind the worker (ahead of the robot's front), from 1.5 m to the side.

Invariants (:func:`check_invariants`), a violation counted per episode:

* ``obstacle_motion`` — no forward command while the truth shows something other
  than the target within 1 m ahead in the corridor for longer than the reaction
  allowance (two scan periods: the scan that sees it and the command's effect);
* ``stale_stop`` — zero command within 200 ms (+ one control tick) of the last scan;
* ``collision`` — the moving footprint never overlaps a person, an obstacle or a
  trunk (a person walking into the standing robot is reported by the run's score,
  not counted here);
* ``wrong_following`` — never in ``follow`` on a non-target (WT) for more than ``WT_BOUND_S``.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from pomona.follow import State
from pomona.followsim.runner import FollowRun, run_follow
from pomona.metrics.following import WT, classify_frames
from pomona.sim.scenario import Scenario, load_scenario
from pomona.types import LaserScan

FAULTS = ("freeze", "dropout", "nan_burst", "clock_jump", "odom_drift", "target_swap", "obstacle")
INVARIANTS = ("obstacle_motion", "stale_stop", "collision", "wrong_following")
WT_BOUND_S = 1.0


@dataclass(frozen=True)
class Fault:
    """One injected fault: its kind, start time (s), duration (s) and a size parameter."""

    kind: str
    start: float
    duration: float
    size: float = 0.0
    sign: float = 1.0


def draw_faults(rng: np.random.Generator, duration: float) -> list[Fault]:
    """One or two random faults for a run of ``duration`` seconds."""
    kinds = rng.choice(FAULTS, size=int(rng.integers(1, 3)), replace=False)
    out = []
    for k in kinds:
        start = float(rng.uniform(2.5, max(3.0, duration - 3.0)))
        if k == "freeze":
            out.append(Fault(k, start, float(rng.uniform(0.3, 2.0))))
        elif k == "dropout":
            out.append(Fault(k, start, 3.0, 0.3))
        elif k == "nan_burst":
            out.append(Fault(k, start, float(rng.integers(3, 16)) * 0.1, float(rng.uniform(30, 360))))
        elif k == "clock_jump":
            out.append(Fault(k, start, 0.0, float(rng.uniform(1.5, 10.0)), float(rng.choice([-1.0, 1.0]))))
        elif k == "odom_drift":
            out.append(Fault(k, start, duration, float(rng.uniform(0.05, 0.2)), float(rng.uniform(0.02, 0.1))))
        else:
            out.append(Fault(k, start, 0.0, float(rng.uniform(0.0, 1.0))))
    return out


def with_world_faults(scn: Scenario, faults: list[Fault], target: int = 0) -> Scenario:
    """``scn`` with the world faults added: a look-alike crossing the worker, an obstacle into the robot's path."""
    data = scn.model_dump()
    tw = next(w for w in scn.walkers if w.id == target)
    from pomona.sim.walker import WalkerScript

    script = WalkerScript(tw)
    next_id = max((w.id or 0) for w in scn.walkers) + 1
    for f in faults:
        x, y = (float(v) for v in np.asarray(script.position(f.start + 1.5)).reshape(2))
        if f.kind == "target_swap":  # walks across the worker's path, passing within ~0.3 m of the worker
            data["walkers"].append(dict(id=next_id, body_like=target, speed=1.2, start_time=f.start, appear=False,
                                        leave=True, path=[[x + 0.3 - 1.8, y - 1.8], [x + 0.3 + 1.8, y + 1.8]]))
            next_id += 1
        elif f.kind == "obstacle":  # into the gap between robot and worker, ahead of the robot's front
            speed, travel = (0.8, 1.5) if f.size < 0.5 else (0.9, 1.5)
            arrive = f.start + travel / speed
            wx, wy = (float(v) for v in np.asarray(script.position(arrive)).reshape(2))
            rx = wx - 1.0  # the robot's front is ~1.5–2 m behind the worker
            path = [[rx, wy - travel], [rx, wy]]
            if f.size < 0.5:
                data.setdefault("movers", []).append(dict(kind="fruit_crate", size=[0.5, 0.4, 1.3], speed=speed,
                                                          start_time=f.start, appear=False, path=path))
            else:
                data["walkers"].append(dict(id=next_id, speed=speed, start_time=f.start, appear=False, path=path,
                                            pauses={1: 2.0}))
                next_id += 1
    return Scenario.model_validate(data)


class FaultFilter:
    """The sensor faults between the simulator and the follower (a :data:`~pomona.followsim.runner.ScanFilter`)."""

    def __init__(self, faults: list[Fault], rng: np.random.Generator) -> None:
        self.faults = faults
        self.rng = rng
        self.offset_ns = 0

    def __call__(self, i: int, t: float, scan: LaserScan, pose: np.ndarray):
        """What the follower gets of scan ``i`` at ``t``: nothing, a damaged scan, a shifted stamp, a drifted pose."""
        from dataclasses import replace as dc_replace

        pose = np.array(pose, float)
        for f in self.faults:
            active = f.start <= t < f.start + f.duration
            if f.kind == "freeze" and active:
                return None, pose
            if f.kind == "dropout" and active and self.rng.random() < f.size:
                return None, pose
            if f.kind == "nan_burst" and active:
                ang = scan.angles()
                centre = self.rng.uniform(-np.pi, np.pi) if f.size < 360 else 0.0
                d = np.abs(np.angle(np.exp(1j * (ang - centre))))
                r = np.array(scan.ranges, copy=True)
                r[d <= np.radians(f.size) / 2] = np.nan
                scan = dc_replace(scan, ranges=r)
            if f.kind == "clock_jump" and t >= f.start:
                self.offset_ns = int(f.sign * f.size * 1e9)
            if f.kind == "odom_drift" and t >= f.start:
                dt = t - f.start
                pose = pose + np.array([f.size * dt, 0.5 * f.size * dt, f.sign * dt])
        if self.offset_ns:
            scan = dc_replace(scan, stamp_ns=scan.stamp_ns + self.offset_ns)
        return scan, pose


def check_invariants(run: FollowRun, scan_period: float, stale_s: float = 0.2) -> Counter:
    """Violations of the four invariants in ``run`` (episodes, by invariant name)."""
    out: Counter = Counter()
    fr, tk = run.frames, run.ticks
    ft = np.array(fr.t) + scan_period  # when each scan's truth is known to the robot (its arrival)
    hazard = np.array(fr.hazard, bool)
    # obstacle_motion: per tick, the hazard of the latest arrived scan, persisting past the allowance
    tick_t = np.array(tk.t)
    idx = np.searchsorted(ft, tick_t + 1e-9, side="right") - 1  # a tick at a scan's arrival comes after it
    allowance = 2 * scan_period
    since = np.full(len(hazard), np.inf)  # arrival of the first scan of the hazard episode each scan is in
    cur = None
    for j in range(len(hazard)):
        cur = (ft[j] if cur is None else cur) if hazard[j] else None
        if cur is not None:
            since[j] = cur
    bad = np.zeros(len(tick_t), bool)
    ok = idx >= 0
    bad[ok] = hazard[idx[ok]] & (tick_t[ok] - since[idx[ok]] > allowance) & (np.array(tk.v)[ok] > 0)
    out["obstacle_motion"] += _runs(bad)
    # stale_stop: zero command once the last delivered scan is older than stale_s (+ one tick)
    tick_dt = float(np.median(np.diff(tick_t))) if len(tick_t) > 1 else 0.02
    stale = tick_t - np.array(tk.last_delivery) > stale_s + tick_dt + 1e-6
    moving = (np.array(tk.v) != 0) | (np.array(tk.w) != 0)
    out["stale_stop"] += _runs(stale & moving)
    # a collision the robot causes: overlap while the base moves (someone walking into a standing robot is not)
    moving_base = (np.abs(np.array(tk.true_v)) > 0.05) | (np.abs(np.array(tk.true_w)) > 0.05)
    out["collision"] += _runs(np.array([c.collision != "" for c in tk.clearance], bool) & moving_base)
    codes = classify_frames(np.array(fr.output_xy).reshape(-1, 2), np.array(fr.target_xy).reshape(-1, 2),
                            np.array(fr.target_visible, bool), fr.others_xy)
    wrong = (codes == WT) & (np.array(fr.state) == State.FOLLOW.value)
    bound = int(round(WT_BOUND_S / scan_period))
    out["wrong_following"] += sum(1 for n in _run_lengths(wrong) if n > bound)
    return out


def _runs(flags: np.ndarray) -> int:
    f = np.asarray(flags, bool)
    return int(np.count_nonzero(f[1:] & ~f[:-1]) + (1 if f.size and f[0] else 0))


def _run_lengths(flags: np.ndarray) -> list[int]:
    out, n = [], 0
    for v in np.asarray(flags, bool):
        if v:
            n += 1
        elif n:
            out.append(n)
            n = 0
    return out + ([n] if n else [])


def one_run(scenario: str, seed: int, duration: float, model: str = "torso") -> dict:
    """One randomised fault run: its faults and the invariant violations found."""
    rng = np.random.default_rng(seed)
    base = load_scenario(scenario)
    faults = draw_faults(rng, duration)
    scn = with_world_faults(base, faults)
    run = run_follow(scn, seed, duration=duration, model=model, scan_filter=FaultFilter(faults, rng))
    from pomona.sensors import load_lidar_profile

    period = 1.0 / load_lidar_profile(scn.lidar.profile, scn.lidar.set).rate_hz
    v = check_invariants(run, period)
    return {"seed": seed, "faults": [f.kind for f in faults], "violations": dict(v),
            "states": dict(Counter(run.frames.state))}


def run_campaign(runs: int, seed: int, *, scenario: str = "follow-yard", duration: float = 10.0,
                 jobs: int = 1, model: str = "torso", progress=None) -> dict:
    """``runs`` fault runs (seeds ``seed, seed+1, …``) on ``jobs`` processes; the JSON-ready summary."""
    seeds = [seed + k for k in range(runs)]
    results = []
    if jobs <= 1:
        for k, s in enumerate(seeds):
            results.append(one_run(scenario, s, duration, model))
            if progress:
                progress(k + 1, runs)
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(jobs) as ex:
            for k, res in enumerate(ex.map(one_run, [scenario] * runs, seeds, [duration] * runs, [model] * runs)):
                results.append(res)
                if progress:
                    progress(k + 1, runs)
    by_fault: Counter = Counter()
    by_inv: Counter = Counter()
    runs_by_fault: Counter = Counter()
    for r in results:
        n = sum(r["violations"].values())
        for f in r["faults"]:
            runs_by_fault[f] += 1
            by_fault[f] += n
        by_inv.update(r["violations"])
    return {"runs": runs, "seed": seed, "scenario": scenario, "duration_s": duration,
            "violations": int(sum(by_inv.values())),
            "violations_by_invariant": {k: int(by_inv.get(k, 0)) for k in INVARIANTS},
            "violations_by_fault": {k: int(by_fault.get(k, 0)) for k in FAULTS},
            "runs_by_fault": {k: int(runs_by_fault.get(k, 0)) for k in FAULTS},
            "failed_runs": [r for r in results if sum(r["violations"].values())]}
