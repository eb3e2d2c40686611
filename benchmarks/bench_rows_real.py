"""Seed 004's navigation-line pipeline (§2.5) on real data: the GRAP MTLS VLP-16 sample.

    .venv/bin/python benchmarks/bench_rows_real.py [--data ../shared/data/real/grap_mtls] \\
        [--out docs/rows_grap_mtls.png] [--frame 0] [--set key=value ...]

Data (``--data``): ``velodyne_data_20frames_sample.pcap`` (20 rotations of a VLP-16 at
10 Hz, 2 s, on a platform standing in the lane of a Fuji apple orchard) and the GRAP
tool's workbook ``dades_preparation_cloud_formation_velodyne.xlsx`` (mount, platform
box) are needed; ``GNSS_Track_data_sample.txt`` is optional (the platform's movement
during the 2 s). See docs/trunks.md, "Real data: GRAP MTLS (VLP-16)", for the decoder,
the clocks and the mount.

What it does:

1. each rotation is one frame (a spinning 3D lidar: no roll-sweep assembly, no deskew);
   the points go from the lidar frame of the GRAP tool (``X`` left of travel, ``Y`` up,
   ``Z`` along travel) to the seed's ``O3d`` (x forward = ``Z``, y left = ``X``, z up =
   ``Y``; origin at the lidar); the platform box of the workbook is dropped;
2. the lane is *measured* from the 20 pooled frames (floor height, the two hedges, the
   next rows, the empty gaps between them, the heights and along-row extent at which the
   near rows are seen) and printed — the evidence for the configuration below;
3. one :class:`~pomona.rows.navline.NavLineEstimator` (``track=None``: the platform
   barely moves, so each frame's centre line is predicted as the previous frame's line)
   runs over the 20 frames with :data:`TUNED` (+ ``--set``), and a second one with
   ``vertical.enabled=false`` as well (RANSAC directly on the row points, seed Fig. 19a);
   a third, trunk-zone-only run (``split.z_max`` at 0.5 m above the floor) shows why the
   tuned run keeps every height;
4. per frame: status, row lines, navigation line (angle °, offset m), counts, stage
   times; then the frame-to-frame stability (mean, std, max − min) of the navigation line
   and each row line, in both settings, and the platform's own movement for comparison;
5. the figure: a top view of ``--frame`` and the navigation line's angle and offset per
   frame, both settings.

**Result, in short** (no ground truth): the offset is steady (nav line b within 3 cm over
the 20 frames) but the angle is not the rows' direction: the left and right RANSAC lines
lean opposite ways (≈ −13° and +26°), where a yaw of the platform would lean both alike;
the hedges' near faces lean +6° / −2° (printed), i.e. the row runs within a few degrees of
x, and ~1 m of hedge fixes its direction no better than that. Seen through the ±15° cone,
a hedge's returns spread in a U in the top view (median |y| 1.25 / 1.40 m at x ≈ 0, 1.4–1.7 m at
x = ±0.5 m: the ends of the stretch are reached only deeper in the hedge, near the floor
or near the top), and RANSAC takes one arm of the U. The two sides then fail the seed's 3°
parallel test, so every frame is ``left-only``.

**The mount matters.** The VLP-16 spins about the travel axis (its laser elevations are
±1…15° from the plane *across* the lane; checked below). So its 360° scan covers the
lane's whole cross-section — floor, trunks and canopy of both near rows — but only
±15° *along* the row: ≈ ±0.3–0.7 m of each near hedge per frame. A row line fitted to
~1 m of hedge has a well-determined offset and a poorly-determined direction.
"""

from __future__ import annotations

import argparse
import datetime as dt
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "real" / "grap_mtls"
PCAP = "velodyne_data_20frames_sample.pcap"
XLSX = "dades_preparation_cloud_formation_velodyne.xlsx"
TRACK = "GNSS_Track_data_sample.txt"

# The configuration for this sensor and orchard; each value is checked against the
# measurements this script prints (section "lane, measured").
TUNED = [
    # Floor at z = −1.65 m below the lidar (median of the returns below the xlsx floor cut
    # within 3 m of the lane; −1.68…−1.75 in the lane itself, −1.5…−1.6 on the berms under
    # the rows). The xlsx's 1.4 m ('Ymax F') is the tool's floor *cut*, 25 cm above the
    # floor. (Patchwork++ uses the height only for its seed margin, −1.2·h, and gives the
    # same ground with 1.4 here: checked.)
    "ground.sensor_height=1.65",
    # min_range: Patchwork++'s 2.7 m default is for a car-roof 64-beam lidar (everything
    # nearer is left non-ground: here ≈ 1,100 floor points a frame inside the lane, |y| < 0.7 m,
    # end up in the row sets); the nearest floor returns are just outside the platform box,
    # 0.16 m ahead of the lidar. Non-ground points < 0.12 m above the floor per frame:
    # min_range 0.5 m → 636 (≈ 600 of them the floor strip in front of the box, in the left
    # row set), 0.3 m → 150, 0.1 m → 29. So 0.1 m: all of the floor goes to Patchwork++.
    "ground.min_range=0.1",
    # max_range: pomona's 25 m default is the Lakibeam1's range; the VLP-16 reaches 100 m.
    # Measured on these frames (min_range 0.1; ground points > 0.25 m above the floor /
    # non-ground points < 0.12 m above it within |y| < 3 m, per frame): max_range 10 m →
    # 75 / 185, 30 m → 17 / 20, 40 m → 4.5 / 26, 60 m → 0.3 / 27, 80 m → 0.5 / 29,
    # 100 m → 5.8 / 30. The concentric zones scale with max_range, and with 60–80 m the
    # first zone's large patches (up to ≈ 10 m) hold the whole visible floor strip and fit it
    # best; so Patchwork++'s own 80 m, well inside the VLP-16's range.
    "ground.max_range=80",
    # The pass-through of the robot body (seed Fig. 11) = the footprint of the xlsx's
    # platform box (X ±0.72 → y, Z −0.49…0.16 → x). The box itself is dropped before
    # (mount.platform_mask, as the GRAP tool); nothing is left in its footprint above it.
    "ground.body_length=0.65", "ground.body_offset_x=-0.165", "ground.body_width=1.44",
    # W_tr: the near hedges' returns end at |y| = 2.76 m (left) / 2.25 m (right); the next
    # rows start at 4.20 / 3.26 m (the largest empty gaps beyond 1.5 m). 3.0 m about the
    # lane centre (≈ 0) takes each near hedge whole and nothing of the next rows.
    "split.row_width=3.0",
    # The lines come from the canopy faces (z_max null, below): the two RANSAC row lines
    # lie 2.5 m apart (left b ≈ +1.19 m, right ≈ −1.32 m; the densest |y| of each hedge at
    # mid-x: 1.23 / 1.38 m). The one-row fallback shifts a row line by half this, so it
    # must be the distance between the *lines fitted*, not the orchard's trunk-row pitch
    # (≈ 3.1–3.3 m from the next rows, printed) — with 3.1 the fallback put the lane centre
    # 0.3 m right of where the two hedges put it.
    "split.row_spacing=2.5",
    # Trunk region: near trunks *are* in the scan (the cross-section is covered from the
    # floor up), but a trunk ~8 cm wide is crossed by one or two of the 16 laser cones (2°
    # apart: 5–6 cm along x at 1.5 m), and below 0.5 m the non-ground returns are ≈ 350 a
    # frame on the left (mostly low foliage and suckers: that canopy reaches down to
    # ≈ 0.2 m) and ≈ 70 on the right; after the PCA filter ≈ 14 / 0 candidates (median), fewer
    # than RANSAC's min_inliers (20): a trunk-zone run finds no row in 19 of 20 frames
    # (printed). The lines therefore come from the canopy face: no height cut.
    "split.z_max=null",
]
# Unchanged on purpose: the PCA filter (k 12, 25°, 5 cm voxels) and RANSAC (6 cm, 100
# hypotheses, ≥ 20 inliers, refine) keep their defaults — the VLP-16's ±3 cm range noise is
# within the 6 cm band — and so does the seed's parallel check (split.max_divergence_deg 3°).


def to_o3d(xyz: np.ndarray) -> np.ndarray:
    """GRAP lidar frame (X left, Y up, Z along travel) → O3d (x forward, y left, z up)."""
    return np.ascontiguousarray(np.asarray(xyz)[:, [2, 0, 1]])


def tls_line(xy: np.ndarray):
    """The total-least-squares line through ``xy`` as (k, b): what ``fit_row_line`` returns for its inliers."""
    from pomona.rows.lines import Line

    c = xy.mean(axis=0)
    d = np.linalg.svd(xy - c, full_matrices=False)[2][0]
    k = d[1] / d[0]
    return Line(float(k), float(c[1] - k * c[0]))


EMPTY = np.zeros((0, 3))


def cloud(r, key: str) -> np.ndarray:
    """A kept cloud of a frame result (empty for a frame the estimator skipped, e.g. "turning")."""
    return r.clouds.get(key, EMPTY)


def deg(line) -> float:
    return float(np.degrees(np.arctan(line.k)))


def measure_lane(pts: list[np.ndarray], h0: float) -> None:
    """Print the lane's geometry from the pooled frames (O3d, platform dropped); ``h0`` the lidar height."""
    p = np.vstack(pts)
    n = len(pts)
    x, y, z = p.T
    h = z + h0
    floor = (z < -1.4) & (np.abs(y) < 3)
    lane = floor & (np.abs(y) < 0.9)
    print(f"floor: median z {np.median(z[floor]):+.2f} m below the lidar within |y| < 3 m "
          f"({np.percentile(z[lane], 10):+.2f}…{np.percentile(z[lane], 90):+.2f} in the lane, |y| < 0.9 m)")
    elev = np.degrees(np.arctan2(x, np.hypot(y, z)))
    lasers = ", ".join(f"{e:+.0f}" for e in np.unique(np.round(elev)))
    print(f"mount: laser elevations from the plane across the lane: {lasers}° → the VLP-16 spins about the travel axis x")
    above = h > 0.25
    for name, sg in (("left", 1), ("right", -1)):
        a = sg * y
        near = above & (a > 0.6) & (a < 3.3)
        mid = near & (np.abs(x) < 0.3)
        bins = np.arange(0.6, 3.3, 0.05)
        hist = np.histogram(a[mid], bins)[0]
        mode = bins[np.argmax(hist)] + 0.025
        far = above & (a > 3.3) & (a < 7)
        ys = np.sort(a[above & (a > 0.5) & (a < 8)])
        gap = np.diff(ys) * ((ys[:-1] > 1.5) & (ys[:-1] < 5))
        g = int(np.argmax(gap))
        print(f"{name} hedge (> 0.25 m above the floor): |y| near face {np.percentile(a[mid], 10):.2f} m, densest "
              f"{mode:.2f}, median {np.median(a[near]):.2f}, 95 % {np.percentile(a[near], 95):.2f}; x "
              f"{np.percentile(x[near], 1):+.2f}…{np.percentile(x[near], 99):+.2f} m (1–99 %). Next row: |y| median "
              f"{np.median(a[far]):.2f} (5 % {np.percentile(a[far], 5):.2f}). Empty from {ys[g]:.2f} to {ys[g + 1]:.2f} m")
    slopes = []
    for sg in (1, -1):  # the near face (10 % of |y|) per 0.2 m of x: its direction as y = k·x + b
        a = sg * y
        near = above & (a > 0.6) & (a < 3.3)
        cx = np.arange(-0.4, 0.41, 0.2)
        face = [sg * np.percentile(a[near & (np.abs(x - c) < 0.1)], 10) for c in cx]
        slopes.append(np.degrees(np.arctan(np.polyfit(cx, face, 1)[0])))
    print(f"near faces' direction (10 % of |y| per 0.2 m of x, |x| ≤ 0.5 m): left {slopes[0]:+.1f}°, right "
          f"{slopes[1]:+.1f}° (a yaw of the platform would turn both alike)")
    fl = np.median(y[above & (y > 3.3) & (y < 7)])
    fr = np.median(-y[above & (y < -3.3) & (y > -7)])
    nl = np.median(y[above & (y > 0.6) & (y < 3.3)])
    nr = np.median(-y[above & (y < -0.6) & (y > -3.3)])
    print(f"row pitch: next rows' medians {fl:.2f} + {fr:.2f} = 3 pitches → {(fl + fr) / 3:.2f} m "
          f"(both near faces, so ≈ 0.2 m short); near hedges' medians {nl:.2f} + {nr:.2f} = {nl + nr:.2f} m "
          "(seen from the lane: biased to their near faces); lane centre "
          f"≈ {(nl - nr) / 2:+.2f} m (hedges), {(fl - fr) / 2:+.2f} m (next rows)")
    print("heights at which the near rows are seen (points per frame, non-floor, |y| 0.6–3 m; x extent):")
    edges = [0.1, 0.3, 0.5, 0.8, 1.2, 2.0, 3.0, 4.0]
    for name, sg in (("left", 1), ("right", -1)):
        a = sg * y
        cells = []
        for lo, hi in zip(edges[:-1], edges[1:]):
            s = (a > 0.6) & (a < 3.0) & (h >= lo) & (h < hi)
            ext = f" x {x[s].min():+.1f}…{x[s].max():+.1f}" if s.sum() else ""
            cells.append(f"{lo:.1f}–{hi:.1f} m: {s.sum() / n:.0f}{ext}")
        print(f"  {name:5s} " + "; ".join(cells))
    d = 1.05
    print(f"  (an upright VLP-16 at {h0:.2f} m would meet a hedge face {d} m away no lower than "
          f"{h0 - d * np.tan(np.radians(15)):.2f} m: no trunk; this sideways mount sees the floor-to-top cross-section "
          "but each hedge only over the ±15° cone along x)")


def run(frames, mount, cfg, *, keep: bool):
    """One estimator over all frames (state kept between them); returns the results and the raw per-side fits."""
    from pomona.rows.frames import AssembledFrame
    from pomona.rows.navline import NavLineEstimator

    est = NavLineEstimator(cfg, None, keep_clouds=True)
    out = []
    for f in frames:
        xyz = f.xyz
        inside = mount.platform_mask(xyz)
        p = to_o3d(xyz[~inside])
        frame = AssembledFrame(f.index, int(f.time_ns.max()), p, f.time_ns[~inside],
                               f.intensity[~inside].astype(np.float64), 1, 0, False, {})
        r = est.update(frame)
        raw = {}
        for side in ("left", "right"):
            inl = cloud(r, f"{side}_trunk")
            used = getattr(r, side)  # kept by the pipeline: its own line; dropped: the fit to that side's inliers
            raw[side] = used if used is not None else (tls_line(inl[:, :2]) if len(inl) >= cfg.ransac.min_inliers
                                                       else None)
        if not keep:
            r.clouds = {}
        out.append((r, raw))
    return out


def fmt_line(line) -> str:
    return "        —        " if line is None else f"{deg(line):+6.2f}° {line.b:+6.3f} m"


def print_frames(title: str, res) -> None:
    print(f"\n{title}")
    print("frame status     | left row (angle, b) | right row           | nav line            | cand L/R  inl L/R | "
          "ms: ground vert ransac total")
    for r, raw in res:
        c, t = r.counts, r.timings
        right = fmt_line(r.right) if r.right is not None or raw["right"] is None else fmt_line(raw["right"]) + "*"
        left = fmt_line(r.left) if r.left is not None or raw["left"] is None else fmt_line(raw["left"]) + "*"
        print(f"{r.index:5d} {r.status:10s} | {left:19s} | {right:19s} | {fmt_line(r.line):19s} | "
              f"{c.get('left_candidates', 0):4d}/{c.get('right_candidates', 0):<4d} {c.get('left_inliers', 0):3d}/"
              f"{c.get('right_inliers', 0):<3d} | {t.get('ground', 0) * 1e3:6.1f} {t.get('vertical', 0) * 1e3:5.1f} "
              f"{t.get('ransac', 0) * 1e3:5.1f} {t.get('total', 0) * 1e3:6.1f}")
    print("  * RANSAC's line for that side, dropped by the pipeline (not within split.max_divergence_deg of the other side)")


def stability(res) -> list[tuple[str, int, np.ndarray, np.ndarray]]:
    rows = [("nav line", [r.line for r, _ in res])]
    for side in ("left", "right"):
        rows.append((f"{side} row", [raw[side] for _, raw in res]))
    out = []
    for name, lines in rows:
        ok = [ln for ln in lines if ln is not None]
        out.append((name, len(ok), np.array([deg(ln) for ln in ok]), np.array([ln.b for ln in ok])))
    return out


def print_stability(title: str, res) -> dict:
    st = Counter(r.status for r, _ in res)
    print(f"\n{title}: status {dict(st)}")
    print("| line | frames | angle mean (°) | std | max − min | offset b mean (m) | std | max − min |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    table = {}
    for name, n, a, b in stability(res):
        table[name] = (a, b)
        if n == 0:
            print(f"| {name} | 0 | — | — | — | — | — | — |")
            continue
        print(f"| {name} | {n} | {a.mean():+.2f} | {a.std():.2f} | {np.ptp(a):.2f} | {b.mean():+.3f} | {b.std():.3f} | "
              f"{np.ptp(b):.3f} |")
    t = np.array([[r.timings.get(k, 0) for k in ("filter", "ground", "split", "vertical", "ransac", "total")]
                  for r, _ in res]) * 1e3
    print("stage ms, mean (max): " + ", ".join(f"{k} {m:.1f} ({x:.1f})" for k, m, x in
                                               zip(("filter", "ground", "split", "vertical", "ransac", "total"),
                                                   t.mean(0), t.max(0))))
    return table


def platform_motion(data: Path, frames) -> str:
    """The antenna's horizontal movement over the frames' span (GNSS track), or why it is unknown."""
    from pomona.io.gnss import read_gnss_track

    path = data / TRACK
    if not path.is_file():
        return f"platform movement: unknown ({TRACK} not in {data})"
    day = dt.datetime.fromtimestamp(int(frames[0].time_ns[0]) // 10**9, dt.timezone.utc).date()
    track = read_gnss_track(path, day)
    stamps = np.array([int(f.time_ns.max()) for f in frames])
    ant = track.position_at(stamps)[:, :2]
    net = np.hypot(*(ant[-1] - ant[0]))
    ext = np.hypot(*np.ptp(ant, axis=0))
    return (f"platform movement (GNSS antenna at the 20 frame stamps): {net * 100:.1f} cm first → last, "
            f"{ext * 100:.1f} cm bounding-box diagonal (the track's own noise is of this order)")


def draw(res_on, res_off, frame: int, out: Path, h0: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r, raw = res_on[frame]
    fig = plt.figure(figsize=(12, 9.4))
    gs = fig.add_gridspec(2, 2, height_ratios=[1.25, 1], hspace=0.62, wspace=0.25)
    ax = fig.add_subplot(gs[0, :])
    # top view, robot's view: x (forward) up, y (left) to the left
    pts, ground = cloud(r, "cloud"), cloud(r, "ground")
    ax.scatter(pts[:, 1], pts[:, 0], s=1, c="0.6", lw=0, zorder=1,
               label=f"non-ground, {len(pts) - len(ground):,}")  # ground drawn over it
    ax.scatter(ground[:, 1], ground[:, 0], s=1, c="#e6d5b8", lw=0, zorder=2,
               label=f"ground (Patchwork++), {len(ground):,}")
    for side, col in (("left", "tab:blue"), ("right", "tab:orange")):
        q = cloud(r, f"{side}_row")
        ax.scatter(q[:, 1], q[:, 0], s=1.5, c=col, lw=0, zorder=3, label=f"{side} row points, {len(q):,}")
    for side in ("left", "right"):
        q = cloud(r, f"{side}_trunk")
        ax.scatter(q[:, 1], q[:, 0], s=6, c="k", lw=0, zorder=4, label="RANSAC inliers" if side == "left" else None)
    xs = np.linspace(-1.3, 1.3, 2)
    for side in ("left", "right"):
        used, fit = getattr(r, side), raw[side]
        if used is not None:
            ax.plot(used.k * xs + used.b, xs, "-", c="tab:green", lw=2, zorder=5,
                    label=f"{side} row line ({deg(used):+.1f}°, b {used.b:+.2f} m)")
        elif fit is not None:
            ax.plot(fit.k * xs + fit.b, xs, "--", c="tab:green", lw=1.5, zorder=5,
                    label=f"{side} row line ({deg(fit):+.1f}°, b {fit.b:+.2f} m): dropped, not parallel")
    if r.line is not None:
        ax.plot(r.line.k * xs + r.line.b, xs, "-", c="tab:red", lw=2, zorder=6,
                label=f"nav line ({deg(r.line):+.1f}°, b {r.line.b:+.2f} m, {r.status})")
    ax.plot(0, 0, marker="^", ms=9, c="k", zorder=7, ls="none", label="lidar (origin)")
    ax.set_aspect("equal")
    ax.set_xlim(3.6, -3.6)
    ax.set_ylim(-1.3, 1.3)
    ax.set_xlabel("y (m): ← left of travel | right →")
    ax.set_ylabel("x (m, forward)")
    ax.grid(alpha=0.3)
    ax.set_title(f"frame {r.index}, top view, all heights (lidar at the origin, {h0:.2f} m up); "
                 "the VLP-16's ±15° cone along x shows each hedge only over |x| ≲ 0.6 m", fontsize=10)
    leg = ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, fontsize=8, frameon=False)
    for handle in leg.legend_handles:  # the scatter markers, legible in the legend
        if hasattr(handle, "set_sizes"):
            handle.set_sizes([25])

    a1, a2 = fig.add_subplot(gs[1, 0]), fig.add_subplot(gs[1, 1])
    for res, lab, mk, col in ((res_on, "PCA verticality on", "o", "tab:red"),
                              (res_off, "verticality off (Fig. 19a)", "s", "tab:purple")):
        idx = [rr.index for rr, _ in res if rr.line is not None]
        a1.plot(idx, [deg(rr.line) for rr, _ in res if rr.line is not None], marker=mk, ms=4, c=col, label=lab)
        a2.plot(idx, [rr.line.b for rr, _ in res if rr.line is not None], marker=mk, ms=4, c=col, label=lab)
    a1.set_ylabel("nav-line angle (°)")
    a2.set_ylabel("nav-line offset b (m)")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.set_xticks(range(0, 20, 2))
        a.set_xlabel("frame (10 Hz)")
    a1.legend(fontsize=8)
    a1.set_title("navigation-line angle per frame", fontsize=10)
    a2.set_title("navigation-line offset per frame (estimator state kept, track=None)", fontsize=10)
    fig.suptitle("GRAP MTLS VLP-16 sample: Fuji apple lane, platform standing for 2 s — seed 004 navigation line "
                 "(no ground truth)", fontsize=11, y=0.96)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=DATA, help="folder with the GRAP MTLS sample")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "rows_grap_mtls.png")
    ap.add_argument("--frame", type=int, default=0, help="frame drawn in the top view")
    ap.add_argument("--set", action="append", default=[], help="RowsConfig override key=value (repeatable), after TUNED")
    args = ap.parse_args(argv)
    missing = [n for n in (PCAP, XLSX) if not (args.data / n).is_file()]
    if missing:
        print(f"error: GRAP MTLS sample not found: {', '.join(missing)} missing in {args.data} "
              "(give the folder with --data)", file=sys.stderr)
        return 2
    if not 0 <= args.frame < 20:
        ap.error("--frame must be 0…19")

    from pomona.config import load_config
    from pomona.io.gnss import read_mount_xlsx
    from pomona.io.velodyne import read_vlp16_pcap
    from pomona.rows.config import RowsConfig

    t_start = time.perf_counter()
    frames = read_vlp16_pcap(args.data / PCAP)
    mount = read_mount_xlsx(args.data / XLSX)
    t_decode = time.perf_counter() - t_start
    cfg = load_config(RowsConfig, None, TUNED + args.set)
    cfg_off = load_config(RowsConfig, None, TUNED + args.set + ["vertical.enabled=false"])
    h0 = cfg.ground.sensor_height
    top = 0.5 - h0
    cfg_trunk = load_config(RowsConfig, None, TUNED + args.set + [f"split.z_max={top:.3f}"])
    if args.frame >= len(frames):
        ap.error(f"--frame must be below {len(frames)}")

    print(f"{len(frames)} frames, {sum(len(f) for f in frames):,} points, decoded in {t_decode:.2f} s; "
          f"platform box: {sum(int(mount.platform_mask(f.xyz).sum()) for f in frames) / len(frames):.0f} points a frame dropped")
    print("\n## lane, measured (20 frames pooled, O3d: x forward, y left, z up, lidar at 0)")
    measure_lane([to_o3d(f.xyz[~mount.platform_mask(f.xyz)]) for f in frames], h0)
    print("\n## configuration: " + " ".join(TUNED + args.set))

    t0 = time.perf_counter()
    res_on = run(frames, mount, cfg, keep=True)
    t1 = time.perf_counter()
    res_off = run(frames, mount, cfg_off, keep=False)
    t2 = time.perf_counter()
    res_trunk = run(frames, mount, cfg_trunk, keep=True)

    print_frames("## per frame, PCA verticality on (tuned)", res_on)
    print_frames("## per frame, vertical.enabled=false (seed Fig. 19a)", res_off)
    inl_h = np.concatenate([cloud(r, f"{side}_trunk")[:, 2] for r, _ in res_on for side in ("left", "right")]) + h0
    print(f"\nRANSAC inliers (verticality on) lie {np.percentile(inl_h, 5):.2f}…{np.percentile(inl_h, 95):.2f} m above the "
          f"floor (5–95 %), median {np.median(inl_h):.2f} m; {np.mean(inl_h < 0.5) * 100:.0f} % below 0.5 m: canopy face, "
          "not trunks")
    def low(q):
        return int(((q[:, 2] + h0 < 0.12) & (np.abs(q[:, 1]) < 3)).sum())

    g_high = np.mean([(cloud(r, "ground")[:, 2] + h0 > 0.25).sum() for r, _ in res_on])
    ng_low = np.mean([low(cloud(r, "cloud")) - low(cloud(r, "ground")) for r, _ in res_on])
    n_ground = np.mean([len(cloud(r, "ground")) for r, _ in res_on])
    print(f"ground (Patchwork++): {n_ground:.0f} points a frame; {g_high:.1f} of them > 0.25 m above the floor "
          f"(the berms reach +0.15 m); {ng_low:.0f} non-ground points a frame < 0.12 m above it within |y| < 3 m")
    st = Counter(r.status for r, _ in res_trunk)
    cand = np.array([[r.counts.get("left_candidates", 0), r.counts.get("right_candidates", 0),
                      r.counts.get("left_points", 0), r.counts.get("right_points", 0)] for r, _ in res_trunk])
    print(f"trunk zone only (split.z_max={top:.3f}, 0.5 m above the floor): status {dict(st)}; row points a frame "
          f"L {np.median(cand[:, 2]):.0f} / R {np.median(cand[:, 3]):.0f}, PCA candidates L {np.median(cand[:, 0]):.0f} / "
          f"R {np.median(cand[:, 1]):.0f} (median) vs ransac.min_inliers {cfg.ransac.min_inliers}")

    print_stability("\n## stability over the frames, PCA verticality on (tuned)", res_on)
    print_stability("\n## stability over the frames, vertical.enabled=false", res_off)
    print("\n" + platform_motion(args.data, frames))
    draw(res_on, res_off, args.frame, args.out, h0)
    kb = args.out.stat().st_size / 1024
    print(f"figure: {args.out} ({kb:.0f} kB)")
    print(f"run time: decode {t_decode:.2f} s, estimator {t1 - t0:.2f} s (verticality on) + {t2 - t1:.2f} s (off) "
          f"for 20 frames, whole script {time.perf_counter() - t_start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
