"""The rolling-lidar navigation-line pipeline on a recording (seed 004 §2.3–§2.5), and its CSV output.

``recording → streams (encoder, wheels, IMU, lever arm) → sweeps → motion track →
frames (eqs. 12–14, 22) → navigation lines (eqs. 23–30)``. The same
:class:`~pomona.rows.frames.FrameAssembler` and :class:`~pomona.rows.navline.NavLineEstimator`
run live; this module only wires them to a file.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pomona.errors import InputError
from pomona.rows.config import RowsConfig
from pomona.rows.frames import AssembledFrame, FrameAssembler
from pomona.rows.navline import FrameResult, NavLineEstimator
from pomona.rows.recording import RollingStreams, read_streams

CSV_HEADER = ("stamp_ns", "k", "b")


@dataclass
class RowsRun:
    """A pipeline run over a recording: per-frame results and what was noted on the way."""

    path: Path
    results: list[FrameResult] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    sweeps: int = 0


def prepare(rec, cfg: RowsConfig) -> tuple[RollingStreams, FrameAssembler]:
    """Read the small streams of ``rec`` and feed them to a new :class:`FrameAssembler` (scans follow)."""
    streams = read_streams(rec, cfg)
    span = float(np.ptp(streams.enc_theta))
    asm = FrameAssembler(cfg, lever_arm=streams.lever_arm)
    if cfg.assembly.min_sweep_deg is None:  # a recording: its whole encoder stream says how far the servo rolls
        asm.detector.min_span = max(0.8 * span, np.radians(5.0))
    if streams.wheel_t.size:
        asm.add_wheels(streams.wheel_t, streams.wheel_speed)
    if streams.imu_t is not None:
        asm.add_imu(streams.imu_t, streams.imu_q)
    asm.add_encoder(streams.enc_t, streams.enc_theta)
    if asm.sweeps_seen == 0 and span < asm.detector.min_span:  # not even one stretch from start to end qualifies
        raise InputError(f"the servo never swept {np.degrees(asm.detector.min_span):.1f}° (its angle spans "
                         f"{np.degrees(span):.1f}°): no 3D frame to assemble", path=rec.path, topic=cfg.servo_topic)
    return streams, asm


def run_recording(path: str | Path, cfg: RowsConfig | None = None, *, keep_clouds: bool = False,
                  on_frame: Callable[[FrameResult, AssembledFrame], None] | None = None,
                  progress: Callable[[int, int], None] | None = None) -> RowsRun:
    """Navigation lines of every complete roll sweep in the recording at ``path``."""
    from pomona.io.reader import open_recording

    cfg = cfg or RowsConfig()
    run = RowsRun(Path(path))
    with open_recording(path) as rec:
        streams, asm = prepare(rec, cfg)
        run.notes += streams.notes
        est = NavLineEstimator(cfg, keep_clouds=keep_clouds)
        total = asm.sweeps_seen + 1

        def handle(frames: list[AssembledFrame]) -> None:
            for frame in frames:
                res = est.update(frame)
                run.results.append(res)
                if on_frame is not None:
                    on_frame(res, frame)
                if progress is not None:
                    progress(len(run.results), max(total, len(run.results)))

        for scan in rec.scans(rec.resolve_topic(cfg.scan_topic)):
            handle(asm.add_scan(scan))
        handle(asm.finish())
        run.sweeps = asm.sweeps_seen
        run.notes += [n for n in asm.notes if n not in run.notes]
    if not run.results:
        st = asm.stats
        raise InputError(f"no frame assembled: {run.sweeps} roll sweeps in the encoder stream; of {st['beams']:,} beams "
                         f"inside them {st['invalid_range']:,} had no valid range (assembly.min_range/max_range) and "
                         f"{st['no_encoder']:,} no encoder sample near them (assembly.max_encoder_gap_s, "
                         f"encoder_offset_s); {st['skipped_sweeps']} sweeps lay outside the wheel speeds", path=path)
    return run


def write_navlines(results: list[FrameResult], path: str | Path) -> int:
    """Write ``stamp_ns,k,b`` rows (frames without a line are skipped); returns the rows written."""
    n = 0
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_HEADER)
        for r in results:
            if r.line is not None:
                w.writerow((r.stamp_ns, f"{r.line.k:.9g}", f"{r.line.b:.9g}"))
                n += 1
    return n


def read_navlines(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a ``stamp_ns,k,b`` CSV back: stamps (int64), k, b."""
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        header = next(r, None)
        if header is None or tuple(h.strip() for h in header) != CSV_HEADER:
            raise InputError(f"expected the header {','.join(CSV_HEADER)}, got {header}", path=path)
        rows = []
        for i, row in enumerate(r, start=2):
            try:
                st, k, b = int(row[0]), float(row[1]), float(row[2])
            except (ValueError, IndexError):
                raise InputError(f"line {i}: not stamp_ns,k,b: {row}", path=path) from None
            if not (np.isfinite(k) and np.isfinite(b)):
                raise InputError(f"line {i}: k and b must be finite, got {row[1]}, {row[2]}", path=path)
            if rows and st <= rows[-1][0]:
                raise InputError(f"line {i}: stamp {st} does not follow {rows[-1][0]} (stamps must increase)", path=path)
            rows.append((st, k, b))
    a = np.array(rows, dtype=object).reshape(-1, 3)
    return a[:, 0].astype(np.int64), a[:, 1].astype(float), a[:, 2].astype(float)
