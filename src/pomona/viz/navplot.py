"""Figure of a navigation-line frame (seed 004 Figs. 12b, 19b, 20): top view in O3d and the errors per frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def draw_navline(result, path: str | Path, *, evaluation=None, true_line=None, title: str | None = None) -> Path:
    """Top view of one frame (cloud, ground, row points, trunk inliers, row and navigation lines) and, with an
    :class:`~pomona.rows.report.Evaluation`, the angle and distance errors of every frame. Returns ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = result.clouds
    panels = 2 if evaluation is not None else 1
    fig, axes = plt.subplots(1, panels, figsize=(7.5 * panels, 6.5), squeeze=False,
                             gridspec_kw={"width_ratios": [1.4, 1.0][:panels]})
    ax = axes[0, 0]
    rng = np.random.default_rng(0)

    def sample(p, n=40_000):
        return p if len(p) <= n else p[rng.choice(len(p), n, replace=False)]

    if "ground" in c:
        g = sample(c["ground"])
        ax.scatter(g[:, 0], g[:, 1], s=0.2, c="#cfcfcf", label=f"ground ({len(c['ground'])})", rasterized=True)
    for side, col in (("left", "#2f6fe0"), ("right", "#c2412d")):
        if f"{side}_row" in c:
            r = sample(c[f"{side}_row"])
            ax.scatter(r[:, 0], r[:, 1], s=0.3, c=col, alpha=0.5, label=f"{side} row points", rasterized=True)
        if f"{side}_trunk" in c and len(c[f"{side}_trunk"]):
            t = c[f"{side}_trunk"]
            ax.scatter(t[:, 0], t[:, 1], s=2, c="k", label=f"{side} trunk inliers ({len(t)})")
    x = np.array([-6.0, 14.0])
    for line, style, lab in ((result.left, "g-", "row lines"), (result.right, "g-", None),
                             (result.line, "r-", "navigation line")):
        if line is not None:
            ax.plot(x, line.k * x + line.b, style, lw=1.5, label=lab)
    if evaluation is not None and true_line is None:
        i = np.flatnonzero(evaluation.stamps_ns == result.stamp_ns)
        if i.size and np.isfinite(evaluation.true_k[i[0]]):
            true_line = (evaluation.true_k[i[0]], evaluation.true_b[i[0]])
    if true_line is not None:
        ax.plot(x, true_line[0] * x + true_line[1], "b--", lw=1.0, label="true line")
    ax.plot([0], [0], "k^", ms=8, label="lidar (O3d)")
    ax.plot([0, 1.2], [0, 0], "k-", lw=1)  # heading (x forward)
    ax.set_xlim(-6, 14)
    ax.set_ylim(-6, 6)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, forward)")
    ax.set_ylabel("y (m, left)")
    ax.set_title(title or f"frame {result.index}: {result.status}")
    leg = ax.legend(loc="upper right", fontsize=7)
    for h in leg.legend_handles:
        if hasattr(h, "set_sizes"):
            h.set_sizes([12])
    if evaluation is not None:
        ax2 = axes[0, 1]
        idx = np.arange(len(evaluation.stamps_ns))
        ax2.plot(idx, evaluation.distance_m * 100, "o-", c="#c0392b", label="distance error (cm)")
        ax2.plot(idx, evaluation.angle_deg, "s-", c="#2c3e50", label="angle error (°)")
        ax2.set_xlabel("frame")
        ax2.xaxis.get_major_locator().set_params(integer=True)
        s = evaluation.summary()
        if s["frames"]:
            ax2.set_title(f"mean {s['mean_distance_error_m'] * 1000:.1f} mm, {s['mean_angle_error_deg']:.3f}°")
        ax2.legend(fontsize=8)
        ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
