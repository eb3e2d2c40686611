"""A navigation-line run as the CLI and the demo use it: CSV, optional MCAP, JSON summary, figure, errors.

The errors of seed 004 §3.2.2 (:mod:`pomona.metrics.navline`) are computed whenever
the recording carries the simulator's truth (``/truth/world``, ``/truth/pose``);
otherwise the summary says so and has no error figures.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pomona.errors import InputError
from pomona.metrics.navline import angle_error_deg, distance_error, read_row_truth, true_navlines
from pomona.rows.config import RowsConfig
from pomona.rows.navline import FrameResult
from pomona.rows.pipeline import RowsRun, read_navlines, run_recording, write_navlines


@dataclass
class Evaluation:
    """Per-frame errors against the truth: stamps, angle (deg), distance (m); NaN where no line or no truth."""

    stamps_ns: np.ndarray
    angle_deg: np.ndarray
    distance_m: np.ndarray
    true_k: np.ndarray
    true_b: np.ndarray
    in_row: np.ndarray

    def summary(self) -> dict:
        """Mean, max and count of the errors over the in-row frames that have a line (and over all, ``all_*``)."""
        ok = np.isfinite(self.angle_deg) & np.isfinite(self.distance_m)
        out: dict = {"frames": int((ok & self.in_row).sum()), "frames_all": int(ok.sum())}
        for tag, m in (("", ok & self.in_row), ("all_", ok)):
            if m.any():
                out.update({f"{tag}mean_angle_error_deg": float(self.angle_deg[m].mean()),
                            f"{tag}max_angle_error_deg": float(self.angle_deg[m].max()),
                            f"{tag}mean_distance_error_m": float(self.distance_m[m].mean()),
                            f"{tag}max_distance_error_m": float(self.distance_m[m].max())})
        return out

    def to_dict(self) -> dict:
        """JSON-ready: the summary plus the per-frame values."""
        return {**self.summary(), "per_frame": [
            {"stamp_ns": int(s), "angle_error_deg": _f(a), "distance_error_m": _f(d), "in_row": bool(r)}
            for s, a, d, r in zip(self.stamps_ns, self.angle_deg, self.distance_m, self.in_row)]}

    def lines(self) -> list[str]:
        """Human-readable lines."""
        s = self.summary()
        if not s["frames_all"]:
            return ["no frame has both a line and a truth"]
        out = [f"frames compared: {s['frames']} in the row ({s['frames_all']} in all; frames outside the truth's "
               f"time span: {int(np.count_nonzero(~np.isfinite(self.true_k)))})"]
        for tag, what in (("", "in the row"), ("all_", "all frames")):
            if f"{tag}mean_angle_error_deg" in s:
                out.append(f"{what}: angle error mean {s[tag + 'mean_angle_error_deg']:.3f}°, max "
                           f"{s[tag + 'max_angle_error_deg']:.3f}°; distance error mean "
                           f"{s[tag + 'mean_distance_error_m'] * 1000:.4g} mm, max "
                           f"{s[tag + 'max_distance_error_m'] * 1000:.4g} mm")
        return out


def _f(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def evaluate_lines(stamps_ns, k, b, truth_path: str | Path, *, outer: bool = False) -> Evaluation:
    """Errors of lines ``(k, b)`` at ``stamps_ns`` against the truth of the recording at ``truth_path``."""
    truth = read_row_truth(truth_path)
    st = np.asarray(stamps_ns, np.int64)
    lo, hi = truth.pose_t[0], truth.pose_t[-1]
    inside = (st >= lo) & (st <= hi)
    if st.size and not inside.any():
        raise InputError(f"none of the {st.size} stamps ({st[0]}…{st[-1]} ns) lies within the truth's time span "
                         f"({lo}…{hi} ns): lines of another recording?", path=truth_path)
    tk, tb, in_row = np.full(st.size, np.nan), np.full(st.size, np.nan), np.zeros(st.size, bool)
    if inside.any():
        tl = true_navlines(truth, st[inside], outer=outer)
        tk[inside], tb[inside], in_row[inside] = tl.k, tl.b, tl.in_row
    k, b = np.asarray(k, float), np.asarray(b, float)
    with np.errstate(invalid="ignore"):
        ang = np.where(np.isfinite(tk) & np.isfinite(k), angle_error_deg(k, np.nan_to_num(tk)), np.nan)
        dist = np.where(np.isfinite(tk) & np.isfinite(k),
                        distance_error(np.nan_to_num(k), np.nan_to_num(b), np.nan_to_num(tk), np.nan_to_num(tb)), np.nan)
    return Evaluation(st, ang, dist, tk, tb, in_row)


def evaluate_csv(navlines: str | Path, truth_path: str | Path, *, outer: bool = False) -> Evaluation:
    """Errors of a ``stamp_ns,k,b`` CSV against a simulated recording's truth."""
    st, k, b = read_navlines(navlines)
    if st.size == 0:
        raise InputError("no navigation lines in the file", path=navlines)
    return evaluate_lines(st, k, b, truth_path, outer=outer)


def has_truth(path: str | Path) -> bool:
    """Whether the recording carries the simulator's world truth and poses."""
    from pomona.io.reader import open_recording

    with open_recording(path) as rec:
        return "/truth/world" in rec.topic_names and "/truth/pose" in rec.topic_names


@dataclass
class NavlineSummary:
    """What :func:`run_navline` did: the run, the rows written, the evaluation (None without truth)."""

    run: RowsRun
    csv: Path
    rows_written: int
    evaluation: Evaluation | None
    outputs: list[Path] = field(default_factory=list)

    def to_dict(self) -> dict:
        """The JSON summary."""
        res = self.run.results
        statuses: dict[str, int] = {}
        for r in res:
            statuses[r.status] = statuses.get(r.status, 0) + 1
        stages = sorted({k for r in res for k in r.timings})
        times = {k: float(np.mean([r.timings.get(k, 0.0) for r in res])) for k in stages}
        return {"input": str(self.run.path), "frames": len(res), "sweeps": self.run.sweeps, "lines": self.rows_written,
                "status": statuses, "mean_stage_time_s": times, "notes": self.run.notes,
                "errors": self.evaluation.summary() if self.evaluation is not None else None,
                "frames_detail": [{"index": r.index, "stamp_ns": r.stamp_ns, "status": r.status,
                                   "k": r.line.k if r.line else None, "b": r.line.b if r.line else None, **r.counts}
                                  for r in res]}

    def lines(self) -> list[str]:
        """Human-readable lines for the CLI."""
        d = self.to_dict()
        out = [f"{d['frames']} frames from {d['sweeps']} roll sweeps; {self.rows_written} lines written to {self.csv}"]
        out.append("status: " + ", ".join(f"{k} {v}" for k, v in sorted(d["status"].items())))
        t = d["mean_stage_time_s"]
        out.append("mean time per frame: " + ", ".join(f"{k} {v * 1000:.0f} ms" for k, v in t.items()))
        out += [f"note: {n}" for n in self.run.notes]
        if self.evaluation is not None:
            out += self.evaluation.lines()
        else:
            out.append("no truth in the recording: no error figures")
        out += [f"wrote {p}" for p in self.outputs]
        return out


def run_navline(path: str | Path, cfg: RowsConfig | None = None, *, out: str | Path = "navlines.csv",
                mcap: str | Path | None = None, json_path: str | Path | None = None, figure: str | Path | None = None,
                frame: int | None = None, progress=None) -> NavlineSummary:
    """Run the pipeline on a recording and write what was asked; errors against the truth when it is there."""
    cfg = cfg or RowsConfig()
    writer = None
    keep = mcap is not None or figure is not None
    picked: dict[str, FrameResult] = {}
    if mcap is not None:
        from pomona.viz.navmcap import NavlineMcap

        writer = NavlineMcap(mcap, frame_id=cfg.mount_frame, overwrite=True)

    def on_frame(res: FrameResult, _frame) -> None:
        if writer is not None:
            writer.write(res)
        if figure is not None and (frame is None or res.index == frame):
            old = picked.get("frame")
            if old is not None:
                old.clouds = {}
            picked["frame"] = res  # the last frame unless --frame names one
        else:
            res.clouds = {}  # only the figure's frame keeps its clouds

    try:
        run = run_recording(path, cfg, keep_clouds=keep, on_frame=on_frame, progress=progress)
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    outputs: list[Path] = []
    if figure is not None and "frame" not in picked:  # refuse before writing anything
        if writer is not None:
            writer.abort()
        raise InputError(f"no frame {frame} in the run (frames 0…{len(run.results) - 1})")
    if writer is not None:
        outputs.append(writer.close())
    for r in run.results:
        if r is not picked.get("frame"):
            r.clouds = {}
    n = write_navlines(run.results, out)
    ev = None
    if has_truth(path):
        good = [r for r in run.results if r.line is not None]
        if good:
            ev = evaluate_lines([r.stamp_ns for r in good], [r.line.k for r in good], [r.line.b for r in good], path,
                                outer=cfg.split.outer_rows)
    summary = NavlineSummary(run, Path(out), n, ev, outputs)
    if figure is not None:
        from pomona.viz.navplot import draw_navline

        outputs.append(draw_navline(picked["frame"], figure, evaluation=ev))
    if json_path is not None:
        Path(json_path).write_text(json.dumps(summary.to_dict(), indent=2))
        outputs.append(Path(json_path))
    return summary
