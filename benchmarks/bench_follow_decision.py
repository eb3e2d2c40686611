"""The following stack's time per scan beyond detection and tracking (issue 5 goal: ≤ 1 ms).

Runs ``follow-yard`` closed loop and splits each :meth:`Follower.on_scan` into
detection + tracking (``PeopleTracker.update``) and the rest — signatures, target
lock, obstacle clustering, supervisor and pure pursuit — from ``Follower.timing``
(wall clock, ``time.perf_counter``; run it on a quiet machine).

    .venv/bin/python benchmarks/bench_follow_decision.py --seeds 1 2 --duration 12
"""

from __future__ import annotations

import argparse

import numpy as np

from pomona.follow import follower as F
from pomona.followsim.runner import run_follow
from pomona.sim.scenario import load_scenario


def main() -> None:
    """Run and print the split."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="follow-yard")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--duration", type=float, default=12.0)
    args = ap.parse_args()
    split: list[tuple[float, float]] = []
    orig = F.Follower.on_scan

    def timed(self, *a, **k):
        out = orig(self, *a, **k)
        split.append(self.timing)
        return out

    F.Follower.on_scan = timed
    try:
        for seed in args.seeds:
            run_follow(load_scenario(args.scenario), seed, duration=args.duration)
    finally:
        F.Follower.on_scan = orig
    t = np.array(split) * 1e3
    print(f"{args.scenario}, seeds {args.seeds}, {len(t)} scans")
    print("| part | mean ms | p50 ms | p95 ms | max ms |")
    print("|---|---:|---:|---:|---:|")
    for name, col in (("detection + tracking", t[:, 0]), ("lock, obstacles, supervisor, pursuit", t[:, 1])):
        print(f"| {name} | {col.mean():.3f} | {np.percentile(col, 50):.3f} | {np.percentile(col, 95):.3f} | {col.max():.3f} |")


if __name__ == "__main__":
    main()
