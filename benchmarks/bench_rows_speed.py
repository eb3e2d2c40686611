"""Speed of one rolling-lidar frame, raw scans to navigation line, beside Patchwork++ alone (issue 7).

Takes the second roll sweep (8 s, 240 scans of 1,081 beams) of a simulated
``rows-centre`` run, then times, ``--repeat`` times each (median reported):

* every stage of ours: time sync + 2D→3D (eqs. 12–14), motion compensation (eq. 22),
  the body/x pass-through, row split (eqs. 23–25), PCA verticality (eqs. 26–28),
  RANSAC (eq. 29) and the mean line (eq. 30);
* the Patchwork++ call alone on the same cloud, and our stages' sum divided by it.

Goal (issue 7): the whole pipeline within 2× Patchwork++ alone, i.e. our stages
together cost less than the ground removal.

    .venv/bin/python benchmarks/bench_rows_speed.py [--repeat 15] [--set vertical.voxel=0.05]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> None:
    """Run the benchmark and print its table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--cache", type=Path, default=Path("benchmarks/.cache/rows"))
    args = ap.parse_args()

    from pomona.config import load_config
    from pomona.io.reader import open_recording
    from pomona.rows.config import RowsConfig
    from pomona.rows.frames import FrameAssembler
    from pomona.rows.ground import GroundRemover
    from pomona.rows.navline import NavLineEstimator
    from pomona.rows.pipeline import prepare
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    path = args.cache / f"speed_rows-centre_s{args.seed}.mcap"
    if not path.exists():
        args.cache.mkdir(parents=True, exist_ok=True)
        simulate(load_scenario("rows-centre"), args.seed, path, duration=17.5, threads=1)
    cfg = load_config(RowsConfig, None, args.overrides)
    with open_recording(path) as rec:
        streams, _ = prepare(rec, cfg)
        scans = list(rec.scans("/scan"))
    times: dict[str, list[float]] = {}
    pw_times: list[float] = []
    for _ in range(args.repeat):
        asm = FrameAssembler(cfg, lever_arm=streams.lever_arm)
        asm.add_wheels(streams.wheel_t, streams.wheel_speed)
        asm.add_imu(streams.imu_t, streams.imu_q)
        asm.add_encoder(streams.enc_t, streams.enc_theta)
        frames = [f for s in scans for f in asm.add_scan(s)]
        frame = frames[1]  # the second sweep, 8–16 s: a whole one
        res = NavLineEstimator(cfg).update(frame)
        for k, v in res.timings.items():
            times.setdefault(k, []).append(v)
        gr = GroundRemover(cfg.ground)  # Patchwork++ alone on the same (whole) cloud
        t0 = time.perf_counter()
        gr.ground_mask(frame.points, frame.intensity)
        pw_times.append(time.perf_counter() - t0)
    sweep_scans = [s for s in scans if frame.beam_ns[0] - 40_000_000 <= s.stamp_ns < frame.stamp_ns]
    med = {k: 1000 * float(np.median(v)) for k, v in times.items()}
    pw = 1000 * float(np.median(pw_times))
    ours = sum(v for k, v in med.items() if k not in ("ground", "total"))
    print(f"frame: {len(sweep_scans)} scans, {sum(s.n_beams for s in sweep_scans):,} beams, "
          f"{frame.points.shape[0]:,} points with a return; {res.status}; median of {args.repeat}")
    print("\n| stage | median ms |\n|---|---:|")
    for k in ("assemble", "deskew", "filter", "ground", "split", "vertical", "ransac"):
        if k in med:
            print(f"| {k}{' (Patchwork++ inside the pipeline)' if k == 'ground' else ''} | {med[k]:.1f} |")
    print(f"| **total** | {med['total']:.1f} |")
    print(f"\nPatchwork++ alone on the same {frame.points.shape[0]:,} points: {pw:.1f} ms (median)")
    print(f"our stages together: {ours:.1f} ms = {ours / pw:.2f}× Patchwork++; whole pipeline "
          f"{med['total']:.1f} ms = {med['total'] / pw:.2f}× Patchwork++ alone (goal ≤ 2×)")


if __name__ == "__main__":
    main()
