"""Tracker speed benchmark: ``Tracker.update`` calls per second on one core.

Run: ``taskset -c 0 .venv/bin/python benchmarks/bench_tracker.py [--scans 2000] [--repeats 3] [--model cv|ct]``

Scenarios (15 Hz, seeded): people walk at 1.2 m/s with random heading changes in a
20 m × 20 m area (reflected at its edges), each seen with 0.05 m noise and 95 %
probability; every scan adds clutter detections uniformly over a square centred on
that area — 60 m × 60 m ("wide": a 30 m-range scanner's field of view, 0.011
clutter/m²/scan) or the people's own 20 m × 20 m ("dense": 0.1 clutter/m²/scan, where
the M-of-N rule confirms clutter tracks: a stress test of speed, not a realistic scene).
Detections are generated before the clock starts and the first 50 scans (filling the
track table) are not timed. The figure is updates per CPU second of this process
(``time.process_time``), best of ``--repeats`` runs, so other load on a shared machine
inflates it little; the wall-clock rate is printed beside it. leg_tracker's Python tracker, for scale, falls 5 s behind
at 15 Hz (its issue #16): fewer than 15 updates/s.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pomona.tracking import Tracker, TrackerConfig

# (people, clutter, clutter square side in m)
SCENARIOS = [(20, 40, 60.0), (20, 40, 20.0), (5, 0, 60.0), (5, 40, 60.0)]
WARMUP = 50


def make_scans(n_people: int, n_clutter: int, clutter_side: float, n_scans: int, seed: int = 0) -> list[np.ndarray]:
    """Detections ``(n, 2)`` of ``n_scans`` scans at 15 Hz, people and clutter shuffled."""
    rng = np.random.default_rng(seed)
    dt, size = 1.0 / 15.0, 20.0
    lo, hi = size / 2 - clutter_side / 2, size / 2 + clutter_side / 2
    pos = rng.uniform(0, size, (n_people, 2))
    heading = rng.uniform(-np.pi, np.pi, n_people)
    scans = []
    for _ in range(n_scans):
        heading += rng.normal(0, 0.3 * np.sqrt(dt), n_people)
        pos += 1.2 * dt * np.column_stack((np.cos(heading), np.sin(heading)))
        out = (pos < 0) | (pos > size)
        heading = np.where(out[:, 0], np.pi - heading, heading)
        heading = np.where(out[:, 1], -heading, heading)
        pos = np.clip(pos, 0, size)
        seen = pos[rng.random(n_people) < 0.95]
        seen = seen + rng.normal(0, 0.05, seen.shape)
        clutter = rng.uniform(lo, hi, (n_clutter, 2))
        scans.append(rng.permutation(np.vstack((seen, clutter))))
    return scans


def run(scans: list[np.ndarray], model: str) -> tuple[float, float, int, int]:
    """(CPU s, wall s for the timed scans, confirmed tracks at the end, ids used) of one run."""
    tracker = Tracker(TrackerConfig(motion_model=model))
    step = 1_000_000_000 // 15
    for k in range(WARMUP):
        tracker.update(k * step, scans[k])
    t0, w0 = time.process_time(), time.perf_counter()
    for k in range(WARMUP, len(scans)):
        out = tracker.update(k * step, scans[k])
    return time.process_time() - t0, time.perf_counter() - w0, len(out), tracker.next_id - 1


def main() -> None:
    """Print updates/s per scenario."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scans", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--model", choices=("cv", "ct"), default="cv")
    args = ap.parse_args()
    print(f"tracker benchmark: model {args.model}, {args.scans} scans at 15 Hz, best of {args.repeats}")
    for n_people, n_clutter, side in SCENARIOS:
        scans = make_scans(n_people, n_clutter, side, args.scans)
        runs = [run(scans, args.model) for _ in range(args.repeats)]
        cpu, wall = min(r[0] for r in runs), min(r[1] for r in runs)
        _, _, confirmed, ids = runs[0]
        rate, wall_rate = (args.scans - WARMUP) / cpu, (args.scans - WARMUP) / wall
        print(f"{n_people:3d} people + {n_clutter:2d} clutter over {side:2.0f} m: {rate:6.0f} updates/CPU-s "
              f"({1e6 / rate:5.0f} µs; wall {wall_rate:6.0f}/s), {confirmed} confirmed at end, {ids} ids used")


if __name__ == "__main__":
    main()
