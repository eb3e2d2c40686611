"""Navigation-line accuracy and speed of the rolling-lidar pipeline (issue 7, seed 004 §3.2.2–§3.2.4).

Simulates the orchard scenarios (cached as MCAPs under ``--cache``), calibrates the
lidar-to-servo extrinsics once on ``rows-room`` (unless ``--true-extrinsics``), runs
``pomona rows navline``'s pipeline and prints markdown tables of the seed's errors
(angle from the slopes; mean distance of 1,000 points over x ∈ [0, 10] m to the true
line), per scenario and speed, and for the studies:

* ``main``: centre line at 0.2 and 0.5 m/s, near-row line, U-turn, 12 m wide rows;
* ``table3``: vertical FoV 30°/60° × vertical resolution 2.0°/0.25° (ω = 60 or 7.5°/s);
* ``ablation``: without motion compensation, without the PCA filter (Fig. 19a), without calibration.

    .venv/bin/python benchmarks/bench_rows.py --seeds 1 2 3 --study main table3 ablation
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

RUNS = {  # name: (scenario, sim overrides, pipeline overrides)
    "centre 0.5 m/s": ("rows-centre", [], []),
    "centre 0.2 m/s": ("rows-centre", ["robot.speed=0.2", "duration=60"], []),
    "near row 0.5 m/s": ("rows-near", [], []),
    "near row 0.2 m/s": ("rows-near", ["robot.speed=0.2", "duration=60"], []),
    "U-turn 0.5 m/s": ("rows-uturn", [], []),
    "U-turn 0.2 m/s": ("rows-uturn", ["robot.speed=0.2", "duration=130"], []),
    "wide rows (12 m) 0.5 m/s": ("rows-wide", [], ["split.row_width=12", "split.row_spacing=12"]),
    "outer rows (seed §3.2.4) 0.5 m/s": ("rows-centre", [], ["split.outer_rows=true", "split.row_width=4"]),
}
TABLE3 = {  # vertical FoV / resolution: φ and ω (R = ω/f at 30 Hz)
    "30°/2.0°": ["rolling.phi_deg=30", "rolling.omega_deg_s=60"],
    "60°/2.0°": ["rolling.phi_deg=60", "rolling.omega_deg_s=60"],
    "30°/0.25°": ["rolling.phi_deg=30", "rolling.omega_deg_s=7.5"],
    "60°/0.25°": ["rolling.phi_deg=60", "rolling.omega_deg_s=7.5"],
}


def recording(cache: Path, scenario: str, overrides: list[str], seed: int) -> Path:
    """The cached MCAP of a scenario run (simulated on first use)."""
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    tag = "_".join(o.replace("=", "-").replace(".", "") for o in overrides) or "default"
    path = cache / f"{scenario}_{tag}_s{seed}.mcap"
    if not path.exists():
        cache.mkdir(parents=True, exist_ok=True)
        simulate(load_scenario(scenario, overrides), seed, path, threads=1)
    return path


def calibrated(cache: Path, seed: int) -> list[str]:
    """Pipeline overrides with the extrinsics calibrated on a rows-room revolution."""
    from pomona.rows.calibrate_run import calibrate_recording

    res = calibrate_recording(recording(cache, "rows-room", [], seed))
    e = res.result.extrinsics
    rpy = [float(np.degrees(v)) for v in e.rpy]
    return [f"assembly.extrinsic_rpy_deg=[{rpy[0]:.6f},{rpy[1]:.6f},{rpy[2]:.6f}]",
            f"assembly.extrinsic_xyz=[{e.xyz[0]:.6f},{e.xyz[1]:.6f},{e.xyz[2]:.6f}]"]


def true_extrinsics() -> list[str]:
    """Pipeline overrides with the simulator's true extrinsics (its RollingConfig defaults)."""
    from pomona.sim.scenario import RollingConfig

    c = RollingConfig()
    return [f"assembly.extrinsic_rpy_deg=[{','.join(map(str, c.extrinsic_rpy_deg))}]",
            f"assembly.extrinsic_xyz=[{','.join(map(str, c.extrinsic_xyz))}]"]


def evaluate(path: Path, overrides: list[str]) -> dict:
    """Run the pipeline on ``path`` and return the seed's errors over its frames (and the stage times)."""
    from pomona.config import load_config
    from pomona.rows.config import RowsConfig
    from pomona.rows.pipeline import run_recording
    from pomona.rows.report import evaluate_lines

    cfg = load_config(RowsConfig, None, overrides)
    run = run_recording(path, cfg)
    good = [r for r in run.results if r.line is not None]
    ev = evaluate_lines([r.stamp_ns for r in good], [r.line.k for r in good], [r.line.b for r in good], path,
                        outer=cfg.split.outer_rows)
    ok = np.isfinite(ev.angle_deg) & ev.in_row
    status = {}
    for r in run.results:
        status[r.status] = status.get(r.status, 0) + 1
    allok = np.isfinite(ev.angle_deg)
    return {"frames": len(run.results), "angle": ev.angle_deg[ok], "dist": ev.distance_m[ok], "status": status,
            "per_frame": list(zip(ev.stamps_ns.tolist(), ev.in_row.tolist(), ev.angle_deg.tolist(), ev.distance_m.tolist())),
            "angle_all": ev.angle_deg[allok], "dist_all": ev.distance_m[allok],
            "stage_ms": {k: 1000 * float(np.mean([r.timings.get(k, 0.0) for r in run.results]))
                         for k in run.results[0].timings}}


def table(rows: list[tuple[str, list[dict]]]) -> None:
    """Print one markdown row per configuration, pooling the frames of every seed."""
    print("| run | seeds | frames (in row) | mean angle ° | max angle ° | mean distance mm | max distance mm "
          "| all frames: mean angle ° / distance mm | status |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, results in rows:
        a = np.concatenate([r["angle"] for r in results])
        d = np.concatenate([r["dist"] for r in results])
        aa = np.concatenate([r["angle_all"] for r in results])
        da = np.concatenate([r["dist_all"] for r in results])
        every = f"{aa.mean():.3f} / {da.mean() * 1000:.1f}" if aa.size else "–"
        st: dict[str, int] = {}
        for r in results:
            for k, v in r["status"].items():
                st[k] = st.get(k, 0) + v
        frames = sum(r["frames"] for r in results)
        stat = ", ".join(f"{k} {v}" for k, v in sorted(st.items()))
        if a.size:
            print(f"| {name} | {len(results)} | {frames} ({a.size}) | {a.mean():.3f} | {a.max():.3f} | "
                  f"{d.mean() * 1000:.1f} | {d.max() * 1000:.1f} | {every} | {stat} |", flush=True)
        else:
            print(f"| {name} | {len(results)} | {frames} (0) | – | – | – | – | {every} | {stat} |", flush=True)


def per_frame_figure(rows: list[tuple[str, list[dict]]], seeds: list[int], path: Path) -> None:
    """Angle and distance error per frame for every main run and seed (seed 004 Fig. 20), in-row frames filled."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(rows), figsize=(3.2 * len(rows), 5.5), sharey="row", squeeze=False)
    for j, (name, results) in enumerate(rows):
        for seed, r in zip(seeds, results):
            pf = np.array([(i, inr, a, d) for i, (_, inr, a, d) in enumerate(r["per_frame"])], float).reshape(-1, 4)
            for k, (col, scale) in enumerate(((2, 1.0), (3, 1000.0))):
                ax = axes[k, j]
                line, = ax.plot(pf[:, 0], pf[:, col] * scale, "-", lw=0.8, label=f"seed {seed}")
                inr = pf[:, 1] > 0
                ax.plot(pf[inr, 0], pf[inr, col] * scale, "o", ms=3, color=line.get_color())
                ax.plot(pf[~inr, 0], pf[~inr, col] * scale, "o", ms=3, mfc="none", color=line.get_color())
        axes[0, j].set_title(name, fontsize=9)
        axes[1, j].set_xlabel("frame (with a line)")
        for k in range(2):
            axes[k, j].xaxis.get_major_locator().set_params(integer=True)
    axes[0, 0].set_ylabel("angle error (°)")
    axes[1, 0].set_ylabel("distance error (mm)")
    axes[0, 0].set_ylim(0, 1.0)
    axes[1, 0].set_ylim(0, 60)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("navigation-line errors per frame (filled: in the row; open: row end or after a turn)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    """Run the chosen studies and print their tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--study", nargs="+", default=["main"], choices=["main", "table3", "ablation"])
    ap.add_argument("--cache", type=Path, default=Path("benchmarks/.cache/rows"))
    ap.add_argument("--true-extrinsics", action="store_true", help="skip the calibration: use the simulator's truth")
    ap.add_argument("--set", dest="overrides", action="append", default=[], help="RowsConfig override for every run")
    ap.add_argument("--per-frame", type=Path, default=None, help="CSV of every frame's errors (main runs)")
    ap.add_argument("--figure", type=Path, default=None, help="PNG of the per-frame errors (main runs, seed Fig. 20)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    ext = {s: (true_extrinsics() if args.true_extrinsics else calibrated(args.cache, s)) for s in args.seeds}
    if not args.true_extrinsics:
        print(f"extrinsics calibrated on rows-room per seed: {ext}")
    if "main" in args.study:
        rows = []
        for name, (scn, sim_ov, pipe_ov) in RUNS.items():
            rows.append((name, [evaluate(recording(args.cache, scn, sim_ov, s), ext[s] + pipe_ov + args.overrides)
                                for s in args.seeds]))
        print("\n**Main runs**\n")
        table(rows)
        if args.per_frame is not None:
            with open(args.per_frame, "w") as fh:
                fh.write("run,seed,frame,stamp_ns,in_row,angle_error_deg,distance_error_m\n")
                for name, results in rows:
                    for seed, r in zip(args.seeds, results):
                        for i, (st, inr, a, d) in enumerate(r["per_frame"]):
                            fh.write(f"{name},{seed},{i},{st},{int(inr)},{a:.5f},{d:.6f}\n")
        if args.figure is not None:
            per_frame_figure(rows, args.seeds, args.figure)
    if "table3" in args.study:
        rows = []
        for name, sim_ov in TABLE3.items():
            sweep = [f"assembly.min_sweep_deg={0.8 * float(sim_ov[0].split('=')[1]):g}"]  # whole sweeps only
            rows.append((name, [evaluate(recording(args.cache, "rows-centre", sim_ov, s), ext[s] + sweep + args.overrides)
                                for s in args.seeds]))
        print("\n**Table 3: vertical FoV / vertical resolution (centre line, 0.5 m/s)**\n")
        table(rows)
    if "ablation" in args.study:
        rows = []
        for name, ov in (("full pipeline", []), ("no motion compensation", ["motion.enabled=false"]),
                         ("no PCA filter (trunk band kept)", ["vertical.enabled=false"]),
                         ("no PCA filter, no trunk band (seed Fig. 19a)", ["vertical.enabled=false", "split.z_max=null"]),
                         ("PCA filter, no trunk band (the seed's pipeline)", ["split.z_max=null"]),
                         ("no calibration (zero extrinsics)", None)):
            res = []
            for s in args.seeds:
                o = ext[s] + ov + args.overrides if ov is not None else args.overrides
                for scn, sim_ov in (("rows-centre", []), ("rows-uturn", [])):
                    res.append(evaluate(recording(args.cache, scn, sim_ov, s), o))
            rows.append((name, res))
        print("\n**Ablations (centre line and U-turn, 0.5 m/s)**\n")
        table(rows)
    print(f"\nwall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
