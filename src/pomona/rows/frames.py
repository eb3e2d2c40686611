"""Assembled 3D frames of the rolling lidar: scans grouped by roll sweep, eqs. 12–14, then eq. 22.

:class:`FrameAssembler` holds the explicit state of the assembly — the sweeps still
to fill and the beams gathered for the current one — and takes scans one by one
(:meth:`FrameAssembler.add_scan`), returning each frame as soon as a scan beyond its
sweep arrives. The same object serves a recording (:func:`assembled_frames`) and a
live stream.
"""

from __future__ import annotations

from collections.abc import Iterator
import time
from dataclasses import dataclass, field

import numpy as np

from pomona.errors import InputError
from pomona.rows.assemble import Extrinsics, beam_directions, roll_beams
from pomona.rows.config import RowsConfig
from pomona.rows.deskew import deskew
from pomona.rows.odometry import MotionTrack
from pomona.rows.sweeps import Sweep
from pomona.rows.timesync import servo_angle_at
from pomona.types import LaserScan


@dataclass(frozen=True)
class AssembledFrame:
    """One sweep's cloud in ``O3d`` at ``stamp_ns`` (the sweep's end): points ``(N, 3)`` and per-point beam times."""

    index: int
    stamp_ns: int
    points: np.ndarray
    beam_ns: np.ndarray
    intensity: np.ndarray
    scans: int
    dropped_beams: int
    deskewed: bool
    timings: dict = field(default_factory=dict)


class FrameAssembler:
    """Scans in, assembled frames out (seed 004 §2.3–§2.4). State: pending sweeps and the current sweep's beams."""

    def __init__(self, sweeps: list[Sweep], enc_t: np.ndarray, enc_theta: np.ndarray, track: MotionTrack | None,
                 cfg: RowsConfig) -> None:
        self.cfg = cfg
        a = cfg.assembly
        self.extrinsics = Extrinsics.from_degrees(a.extrinsic_rpy_deg, a.extrinsic_xyz)
        self.offset_ns = int(round(a.encoder_offset_s * 1e9))
        self.max_gap_ns = int(round(a.max_encoder_gap_s * 1e9))
        # sweep bounds are on the encoder clock; move them to the lidar's
        self.sweeps = [Sweep(s.start_ns - self.offset_ns, s.end_ns - self.offset_ns, s.theta_start, s.theta_end)
                       for s in sweeps]
        self.enc_t, self.enc_theta = enc_t, enc_theta
        self.track = track if cfg.motion.enabled else None
        self._k = 0
        self._parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._scans = 0
        self._dropped = 0
        self._index = 0
        self._assembly_s = 0.0
        self._dirs: dict[tuple, tuple[int, np.ndarray]] = {}
        self._offsets: dict[tuple, np.ndarray] = {}

    def add_scan(self, scan: LaserScan) -> list[AssembledFrame]:
        """Add one scan; return the frames it completes (usually none, sometimes one)."""
        out: list[AssembledFrame] = []
        if self._k >= len(self.sweeps):
            return out
        t_start = time.perf_counter()
        key_t = (scan.n_beams, float(scan.time_increment))
        offs = self._offsets.get(key_t)
        if offs is None:  # beam i at stamp + i·time_increment, as LaserScan.beam_stamps_ns
            offs = self._offsets[key_t] = np.round(np.arange(scan.n_beams) * scan.time_increment * 1e9).astype(np.int64)
        t = scan.stamp_ns + offs
        while self._k < len(self.sweeps) and t[0] >= self.sweeps[self._k].end_ns:
            out += self._emit()
        if self._k >= len(self.sweeps):
            return out
        sw = self.sweeps[self._k]
        r = scan.ranges
        a = self.cfg.assembly
        lo, hi = np.float32(max(scan.range_min, a.min_range)), np.float32(min(scan.range_max, a.max_range))
        with np.errstate(invalid="ignore"):
            ok = (r > lo) & (r < hi)  # NaN and inf compare false
        ok &= (t >= sw.start_ns) & (t < sw.end_ns)
        idx = np.flatnonzero(ok)
        if idx.size:  # the maths waits for the sweep's end: one vectorised pass over all its beams
            inten = scan.intensities[idx] if scan.intensities is not None else np.zeros(idx.size, np.float32)
            key = (scan.n_beams, float(scan.angle_min), float(scan.angle_increment))
            if key not in self._dirs:  # eq. 12's beam directions, once per scan geometry
                self._dirs[key] = (len(self._dirs), beam_directions(scan.angles(), self.extrinsics))
            self._parts.append((r[idx], idx, t[idx], inten, self._dirs[key][0]))
            self._scans += 1
        self._assembly_s += time.perf_counter() - t_start
        if t[-1] >= sw.end_ns:
            out += self._emit()
        return out

    def finish(self) -> list[AssembledFrame]:
        """The recording ended: emit the current sweep if the scans reached its end."""
        return []  # a sweep the scans never finished is incomplete: dropped (its points would be one-sided)

    def _emit(self) -> list[AssembledFrame]:
        sw = self.sweeps[self._k]
        self._k += 1
        parts, self._parts = self._parts, []
        scans, dropped, t_asm = self._scans, self._dropped, self._assembly_s
        self._scans = self._dropped = 0
        self._assembly_s = 0.0
        if not parts:
            return []
        t1 = time.perf_counter()
        ranges = np.concatenate([p[0] for p in parts]).astype(np.float64)
        tb = np.concatenate([p[2] for p in parts])
        inten = np.concatenate([p[3] for p in parts]).astype(np.float32)
        tables = {gid: table for gid, table in self._dirs.values()}
        if len({p[4] for p in parts}) == 1:
            beam = np.concatenate([p[1] for p in parts])
            table = tables[parts[0][4]]
            dirs = tuple(np.ascontiguousarray(table[:, j])[beam] for j in range(3))
        else:  # scans of different geometries in one sweep
            d = np.concatenate([tables[p[4]][p[1]] for p in parts])
            dirs = (d[:, 0].copy(), d[:, 1].copy(), d[:, 2].copy())
        sync = servo_angle_at(tb, self.enc_t, self.enc_theta, max_gap_ns=self.max_gap_ns, offset_ns=self.offset_ns)
        dropped += int((~sync.valid).sum())  # eq. 14 has no bracket (encoder gap, outside its span): not guessed
        if not sync.valid.all():
            v = sync.valid
            ranges, tb, inten = ranges[v], tb[v], inten[v]
            dirs = tuple(col[v] for col in dirs)
        pts = roll_beams(ranges, dirs, sync.theta[sync.valid], self.extrinsics)  # eqs. 12–13
        t_asm += time.perf_counter() - t1
        if pts.shape[0] == 0:
            return []
        t0 = time.perf_counter()
        deskewed = False
        if self.track is not None:
            lo, hi = self.track.span_ns
            if tb[0] < lo - 50_000_000 or sw.end_ns > hi + 50_000_000:
                raise InputError(f"sweep {self._index} ({tb[0]}…{sw.end_ns} ns) lies outside the wheel odometry "
                                 f"({lo}…{hi} ns): cannot compensate the motion")
            pts = deskew(pts, tb, sw.end_ns, self.track)
            deskewed = True
        timings = {"assemble": t_asm}
        if deskewed:
            timings["deskew"] = time.perf_counter() - t0
        frame = AssembledFrame(self._index, sw.end_ns, pts, tb, inten, scans, dropped, deskewed, timings)
        self._index += 1
        return [frame]


def assembled_frames(scans, assembler: FrameAssembler) -> Iterator[AssembledFrame]:
    """Every frame the scans of an iterable complete, in order."""
    for scan in scans:
        yield from assembler.add_scan(scan)
    yield from assembler.finish()
