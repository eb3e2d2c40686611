"""A top-down plot of a closed-loop following run: the worker's path, the robot's, the target it reported."""

from __future__ import annotations

from pathlib import Path

import numpy as np

STATE_COLOURS = {"follow": "tab:green", "rotate": "tab:olive", "stop": "tab:blue", "emergency_stop": "tab:red",
                 "reid": "tab:orange", "lost": "tab:purple", "failsafe": "black", "idle": "tab:gray"}


def draw_follow_run(run, out: str | Path, *, title: str = "", report: dict | None = None) -> Path:
    """Draw ``run`` (a :class:`~pomona.followsim.runner.FollowRun`) into ``out`` (PNG): top view and states over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    fig, (top, strip) = plt.subplots(2, 1, figsize=(10, 7.2), gridspec_kw={"height_ratios": [3.2, 1.0]})
    tk, fr = run.ticks, run.frames
    robot = np.array(tk.robot_pose).reshape(-1, 3)
    worker = np.array(tk.worker_xy, float).reshape(-1, 2)
    if len(run.trees_xy):
        top.scatter(run.trees_xy[:, 0], run.trees_xy[:, 1], s=14, marker="^", color="saddlebrown", label="tree trunks")
    top.plot(worker[:, 0], worker[:, 1], color="tab:blue", lw=1.2, label="worker (truth)")
    top.plot(robot[:, 0], robot[:, 1], color="0.3", lw=1.6, label="robot (truth)")
    est = np.array(fr.output_map, float).reshape(-1, 2)
    states = np.array(fr.state)
    for name, colour in STATE_COLOURS.items():
        sel = (states == name) & np.isfinite(est).all(axis=1)
        if sel.any():
            top.scatter(est[sel, 0], est[sel, 1], s=7, color=colour, label=f"reported target ({name})")
    top.set_aspect("equal")
    top.set_xlabel("x (m, map)")
    top.set_ylabel("y (m)")
    top.legend(loc="upper left", fontsize=7, ncol=2, framealpha=0.85)
    top.set_title(title or f"{run.scenario}, seed {run.seed}")
    t = np.array(fr.t)
    for i, name in enumerate(STATE_COLOURS):
        sel = states == name
        strip.scatter(t[sel], np.full(int(sel.sum()), i), s=6, color=STATE_COLOURS[name])
    strip.set_yticks(range(len(STATE_COLOURS)), list(STATE_COLOURS), fontsize=7)
    strip.set_xlabel("time (s)")
    strip.set_xlim(0, max(run.duration, 1e-3))
    if report is not None:
        ctr = report.get("correct_tracking_rate")
        strip.set_title(f"supervisor state per scan — CT {report['ct']:.2f}, WT {report['wt']:.2f}, correct tracking "
                        f"{'n/a' if ctr is None else f'{ctr:.2f}'}, collisions {report['collisions']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
