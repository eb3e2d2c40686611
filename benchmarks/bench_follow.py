"""Closed-loop following at the three walking speeds of seed 001 Table 5 (issue 5 benchmark).

Runs ``orchard-follow`` with the worker at 0.6, 1.0 and 1.5 m/s (seeds given), the
robot driven by the supervisor, and prints one markdown row per run: CT/CL/WT/WL,
correct-tracking rate while visible, localisation error, collisions, emergency
stops, minimum robot–person distance and the supervisor's decision time per scan
(CPU ms of ``Follower.on_scan``: detection, tracking, lock, obstacles, supervisor).

    .venv/bin/python benchmarks/bench_follow.py --seeds 1 2 [--duration 75] [--jobs 2]

With ``--jobs N`` the runs go to N processes (the table keeps the run order; the
``on_scan`` times are then measured beside each other's load). The last lines give
the means over all runs and per speed.
"""

from __future__ import annotations

import argparse
import time

from pomona.followsim.runner import run_follow
from pomona.followsim.score import score_run
from pomona.sim.scenario import load_scenario


def _f(v, fmt=".3f") -> str:
    return "–" if v is None else format(v, fmt)


def _run(job: tuple) -> tuple[dict, float]:
    """One closed-loop run (scenario, speed, seed, duration) → (score report, wall seconds)."""
    scenario, speed, seed, duration = job
    scn = load_scenario(scenario, [f"walkers.0.speed={speed}"])
    t0 = time.perf_counter()
    rep = score_run(run_follow(scn, seed, duration=duration))
    return rep, time.perf_counter() - t0


def main() -> None:
    """Run the benchmark and print its table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="orchard-follow")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--speeds", type=float, nargs="+", default=[0.6, 1.0, 1.5])
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--jobs", type=int, default=1, help="runs in this many processes")
    args = ap.parse_args()
    print("| speed m/s | seed | scans | CT | CL | WT | WL | correct tracking | loc. error mean / p95 m | collisions "
          "| e-stops (justified) | min person m | on_scan ms mean | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    jobs = [(args.scenario, speed, seed, args.duration) for speed in args.speeds for seed in args.seeds]
    import contextlib
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with (ProcessPoolExecutor(args.jobs, mp_context=mp.get_context("spawn")) if args.jobs > 1
          else contextlib.nullcontext()) as pool:
        done = _table(jobs, pool.map(_run, jobs) if pool is not None else map(_run, jobs))
    _means(done, args.speeds)


def _table(jobs, results) -> list[tuple[float, dict]]:
    """Print one row per run as it comes; return (speed, report) per run."""
    done = []
    for (_, speed, seed, _), (rep, wall) in zip(jobs, results):
        done.append((speed, rep))
        print(f"| {speed:g} | {seed} | {rep['frames']} | {_f(rep['ct'])} | {_f(rep['cl'])} | {_f(rep['wt'])} "
              f"| {_f(rep['wl'])} | {_f(rep['correct_tracking_rate'])} | {_f(rep['loc_error_mean'])} / "
              f"{_f(rep['loc_error_p95'])} | {rep['collisions']} | {rep['emergency_stops']} "
              f"({rep['emergency_stops_justified']}) | {_f(rep['min_person_distance_m'], '.2f')} "
              f"| {_f(rep['decision_ms']['mean'], '.2f')} | {wall:.1f} |", flush=True)
    return done


def _means(done: list[tuple[float, dict]], speeds) -> None:
    """Print the means over all runs and per speed ('–' where no run has the value)."""
    for label, sel in [("all", None)] + [(f"{s:g} m/s", s) for s in speeds]:
        reps = [r for s, r in done if sel is None or s == sel]

        def mean(k: str) -> str:
            vals = [r[k] for r in reps if r[k] is not None]
            return f"{sum(vals) / len(vals):.3f}" if vals else "–"

        print(f"mean over {len(reps)} runs ({label}): correct tracking {mean('correct_tracking_rate')}, "
              f"WT {mean('wt')}, localisation error {mean('loc_error_mean')} m, "
              f"collisions {sum(r['collisions'] for r in reps)}")


if __name__ == "__main__":
    main()
