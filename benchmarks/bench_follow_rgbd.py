"""Closed-loop RGB-D following in the simulator: seed 001 Tables 4 and 5 protocols (issue 9).

* Table 5 style — ``follow-rgbd`` with the worker walking at 0.6, 1.0 and 1.5 m/s:
  correct-tracking rate while the target is in view and the localisation error
  (mean ± std, max, p95; seed: 94.0–98.5 %, 0.053–0.079 m);
* Table 4 style — the interference scenarios (``follow-rgbd-similar``: look-alikes
  crossing, a crate stack hiding the worker; ``follow-fusion``: lidar twins in other
  clothes) with the tracker alone (``reid.enabled=false``, seed's DiMP row) against
  tracker + ReID (online, and with the scenario's gallery), and the lidar and fused
  set-ups beside them: CT / CL / WT / WL and CT + CL per run, the mean over seeds.

Run: ``MUJOCO_GL=osmesa .venv/bin/python benchmarks/bench_follow_rgbd.py [--seeds 0 1 2] [--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from pomona.follow.rgbd.config import RgbdFollowConfig
from pomona.follow.rgbd.embed import HueSatEmbedder
from pomona.followsim.fused_runner import run_follow_fused
from pomona.followsim.gallery import sim_gallery
from pomona.followsim.rgbd_runner import run_follow_rgbd
from pomona.followsim.runner import run_follow
from pomona.followsim.score import score_run
from pomona.sim.scenario import load_scenario

KEYS = ("ct", "cl", "wt", "wl", "correct_tracking_rate", "loc_error_mean", "loc_error_std", "loc_error_max",
        "loc_error_p95", "collisions", "collisions_while_moving")


def one(scenario: str, mode: str, seed: int, speed: float | None = None) -> dict:
    """One closed-loop run of ``mode`` (lidar, fused, rgbd, rgbd-gallery, rgbd-noreid); its report's key figures."""
    sets = [] if speed is None else [f"walkers.0.speed={speed}"]
    scn = load_scenario(scenario, sets)
    t0 = time.perf_counter()
    cfg = None
    if mode == "lidar":
        run = run_follow(scn, seed)
    elif mode == "fused":
        run = run_follow_fused(scn, seed)
    else:
        rc = RgbdFollowConfig()
        kwargs = {}
        if mode == "rgbd-noreid":
            rc.reid.enabled = False
        if mode == "rgbd-gallery":
            kwargs = {"gallery": sim_gallery(scn, seed, HueSatEmbedder(rc.embedder.huesat)), "target_person": "0"}
        run = run_follow_rgbd(scn, seed, config=rc, follower_kwargs=kwargs)
        cfg = rc.follow
    rep = score_run(run, cfg)
    out = {k: rep[k] for k in KEYS}
    out.update(scenario=scenario, mode=mode, seed=seed, speed=speed, wall_s=time.perf_counter() - t0,
               decision_ms_mean=rep["decision_ms"]["mean"], decision_ms_p95=rep["decision_ms"]["p95"])
    return out


def _mean(rows: list[dict], key: str) -> float:
    vals = [r[key] for r in rows if r[key] is not None]
    return float(np.mean(vals)) if vals else float("nan")


def main() -> None:
    """Run both protocols and print the tables."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--speeds", type=float, nargs="+", default=[0.6, 1.0, 1.5])
    ap.add_argument("--skip-table5", action="store_true")
    ap.add_argument("--skip-table4", action="store_true")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rows = []
    if not args.skip_table5:
        print("Table 5 style: follow-rgbd, rgbd (online ReID), by walking speed")
        print(f"{'speed':>6} {'seed':>4} {'CTR':>6} {'loc mean':>9} {'std':>6} {'max':>6} {'p95':>6} {'WT':>6} {'coll':>4} {'mov':>4} {'ms':>6}")
        for v in args.speeds:
            for s in args.seeds:
                r = one("follow-rgbd", "rgbd", s, v)
                rows.append(r)
                f = lambda x: "  n/a" if x is None else f"{x:.3f}"  # noqa: E731
                print(f"{v:6.1f} {s:4d} {f(r['correct_tracking_rate']):>6} {f(r['loc_error_mean']):>9} "
                      f"{f(r['loc_error_std']):>6} {f(r['loc_error_max']):>6} {f(r['loc_error_p95']):>6} "
                      f"{r['wt']:6.3f} {r['collisions']:4d} {r['collisions_while_moving']:4d} {r['decision_ms_mean']:6.1f}", flush=True)
    if args.skip_table4:
        scenarios = ()
    else:
        scenarios = ("follow-rgbd-similar", "follow-fusion")
        print("\nTable 4 style: interference scenarios, mean over seeds", args.seeds)
        print(f"{'scenario':<20} {'mode':<13} {'CT':>6} {'CL':>6} {'WT':>6} {'WL':>6} {'CT+CL':>6} {'coll':>4}")
    for scenario in scenarios:
        for mode in ("rgbd-noreid", "rgbd", "rgbd-gallery", "lidar", "fused"):
            part = [one(scenario, mode, s) for s in args.seeds]
            rows += part
            m = {k: _mean(part, k) for k in ("ct", "cl", "wt", "wl")}
            coll = sum(r["collisions"] for r in part)
            print(f"{scenario:<20} {mode:<13} {m['ct']:6.3f} {m['cl']:6.3f} {m['wt']:6.3f} {m['wl']:6.3f} "
                  f"{m['ct'] + m['cl']:6.3f} {coll:4d}", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
