"""Assembled 3D frames of the rolling lidar: beams cut by roll sweep, eqs. 12–14, then eq. 22 (seed 004 §2.3–§2.4).

:class:`FrameAssembler` is the one object with state in the assembly, fed in any
interleaving a live robot or a recording gives: encoder samples
(:meth:`~FrameAssembler.add_encoder`), wheel speeds (:meth:`~FrameAssembler.add_wheels`),
IMU orientations (:meth:`~FrameAssembler.add_imu`) and scans
(:meth:`~FrameAssembler.add_scan`). Scans' valid beams wait in a buffer; when the
:class:`~pomona.rows.sweeps.SweepDetector` confirms a sweep's end and a scan past that
end has arrived, the sweep's beams are cut from the buffer and assembled in one
vectorised pass: the servo angle of every beam (eq. 14), its 3D point (eqs. 12–13),
the motion of O3d over the sweep from the buffered wheel speeds and IMU (eqs. 15–21,
:func:`~pomona.rows.odometry.motion_track`) and every point moved into O3d at the
sweep's end (eq. 22). Each frame carries that motion track, so the next stage can
predict across frames (eq. 23). Buffers keep only what the next frame can need.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pomona.errors import InputError
from pomona.rows.assemble import Extrinsics, beam_directions, roll_beams
from pomona.rows.config import RowsConfig
from pomona.rows.deskew import deskew
from pomona.rows.odometry import MotionTrack, motion_track
from pomona.rows.sweeps import Sweep, SweepDetector
from pomona.rows.timesync import servo_angle_at
from pomona.types import LaserScan

_MARGIN_NS = 1_000_000_000  # motion samples kept before the previous frame's end: eq. 23 predicts from there


@dataclass(frozen=True)
class AssembledFrame:
    """One sweep's cloud in ``O3d`` at ``stamp_ns`` (the sweep's end): points ``(N, 3)`` float32, their beam times.

    ``track`` is the motion of O3d from before the previous frame's end to this one's
    (None when motion compensation is off or there are no wheel speeds).
    """

    index: int
    stamp_ns: int
    points: np.ndarray
    beam_ns: np.ndarray
    intensity: np.ndarray
    scans: int
    dropped_beams: int
    deskewed: bool
    timings: dict = field(default_factory=dict)
    track: MotionTrack | None = None


class _Series:
    """An append-only time series (stamps int64, values float64 rows) that can forget its old part."""

    def __init__(self, width: int) -> None:
        self.t = np.zeros(0, np.int64)
        self.v = np.zeros((0, width))
        self._pend_t: list[np.ndarray] = []
        self._pend_v: list[np.ndarray] = []

    def add(self, t, v) -> None:
        """Append samples (any order; sorted and de-duplicated on the next read)."""
        t = np.atleast_1d(np.asarray(t, np.int64))
        v = np.asarray(v, np.float64).reshape(t.size, -1)
        self._pend_t.append(t)
        self._pend_v.append(v)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Stamps (increasing, unique: the first of equal stamps wins) and values."""
        if self._pend_t:
            t = np.concatenate([self.t, *self._pend_t])
            v = np.vstack([self.v, *self._pend_v])
            order = np.argsort(t, kind="stable")
            t, v = t[order], v[order]
            keep = np.concatenate(([True], np.diff(t) > 0)) if t.size else np.zeros(0, bool)
            self.t, self.v = t[keep], v[keep]
            self._pend_t, self._pend_v = [], []
        return self.t, self.v

    def forget_before(self, t_ns: int) -> None:
        """Drop samples before ``t_ns`` (keeping the one just before, for brackets)."""
        t, v = self.arrays()
        k = max(0, int(np.searchsorted(t, t_ns)) - 1)  # keep one sample before, for brackets
        self.t, self.v = t[k:], v[k:]


class FrameAssembler:
    """Encoder, wheels, IMU and scans in; assembled, motion-compensated frames out (seed 004 §2.3–§2.4).

    State: the sweep detector, the not yet assembled beams, and the recent encoder,
    wheel and IMU samples.
    """

    def __init__(self, cfg: RowsConfig, *, lever_arm: np.ndarray | None = None) -> None:
        self.cfg = cfg
        a = cfg.assembly
        self.extrinsics = Extrinsics.from_degrees(a.extrinsic_rpy_deg, a.extrinsic_xyz)
        self.offset_ns = int(round(a.encoder_offset_s * 1e9))
        self.max_gap_ns = int(round(a.max_encoder_gap_s * 1e9))
        self.lever_arm = np.zeros(3) if lever_arm is None else np.asarray(lever_arm, float)
        min_span = np.radians(a.min_sweep_deg if a.min_sweep_deg is not None else 50.0)
        self.detector = SweepDetector(min_span=min_span)
        self.sweeps: list[Sweep] = []  # confirmed, not yet assembled (lidar clock)
        self.sweeps_seen = 0
        self._enc = _Series(1)
        self._wheels = _Series(4)
        self._imu = _Series(4)
        self._use_imu = cfg.motion.use_imu
        self._parts: list[tuple] = []  # per scan: first/last beam stamp, ranges, intensities, geometry id, lo, hi
        self._dirs: dict[tuple, tuple[int, np.ndarray, np.ndarray]] = {}  # geometry → (id, beam directions, offsets)
        self.max_buffer_ns = int(round(a.max_buffer_s * 1e9))
        self.stats = {"beams": 0, "invalid_range": 0, "no_encoder": 0, "skipped_sweeps": 0}
        self._buffer_s = 0.0
        self._index = 0
        self._prev_end: int | None = None
        self.notes: list[str] = []

    # ------------------------------------------------------------------ inputs
    def add_encoder(self, t_ns, theta) -> None:
        """Servo encoder samples (encoder clock, rad)."""
        t = np.atleast_1d(np.asarray(t_ns, np.int64))
        th = np.atleast_1d(np.asarray(theta, np.float64))
        self._enc.add(t, th)
        for sw in self.detector.update(t, th):
            self._confirm(sw)

    def add_wheels(self, t_ns, speeds) -> None:
        """Wheel speeds ``(N, 4)`` rad/s in the order front_left, rear_left, front_right, rear_right."""
        self._wheels.add(t_ns, speeds)

    def add_imu(self, t_ns, quats) -> None:
        """IMU orientations ``(N, 4)`` (x, y, z, w)."""
        if self._use_imu:
            self._imu.add(t_ns, quats)

    def _note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)

    def _cap(self, newest_ns: int) -> None:
        """Live without sweeps (a stalled servo, a lost stream): keep at most ``assembly.max_buffer_s`` of data."""
        limit = newest_ns - self.max_buffer_ns
        if self._parts and self._parts[0][1] < limit:
            self._parts = [p for p in self._parts if p[1] >= limit]
            self._note(f"no roll sweep completed for {self.cfg.assembly.max_buffer_s:g} s: older scans dropped")
        if self._prev_end is None or self._prev_end < limit:
            for series in (self._enc, self._wheels, self._imu):
                series.forget_before(limit)

    def _confirm(self, sw: Sweep) -> None:
        self.sweeps.append(Sweep(sw.start_ns - self.offset_ns, sw.end_ns - self.offset_ns, sw.theta_start, sw.theta_end))
        self.sweeps_seen += 1

    def add_scan(self, scan: LaserScan) -> list[AssembledFrame]:
        """Buffer one scan; return the frames now complete (usually none, sometimes one).

        Nothing is computed per scan: the sweep's scans are stacked and masked in one pass
        when the sweep is assembled.
        """
        t_start = time.perf_counter()
        key = (scan.n_beams, float(scan.angle_min), float(scan.angle_increment), float(scan.time_increment))
        geo = self._dirs.get(key)
        if geo is None:  # eq. 12's beam directions and the beams' time offsets, once per scan geometry
            offs = np.round(np.arange(scan.n_beams) * scan.time_increment * 1e9).astype(np.int64)
            geo = self._dirs[key] = (len(self._dirs), beam_directions(scan.angles(), self.extrinsics), offs)
        a = self.cfg.assembly
        lo, hi = max(scan.range_min, a.min_range), min(scan.range_max, a.max_range)
        t0, t1 = scan.stamp_ns, scan.stamp_ns + int(geo[2][-1])
        out = self._emit_ready(t0)
        self._parts.append((t0, t1, scan.ranges, scan.intensities, geo[0], lo, hi))
        since = self.detector.current_start_ns
        if not self.sweeps and since is not None and self._parts[0][1] < since - self.offset_ns:
            self._parts = [p for p in self._parts if p[1] >= since - self.offset_ns]  # before any frame to come
        self._cap(t1)
        self._buffer_s += time.perf_counter() - t_start
        return out + self._emit_ready(t1 + 1)

    def finish(self) -> list[AssembledFrame]:
        """The stream ended: close the last stretch if it is a sweep (``SweepDetector.finish``) and emit every sweep
        left, with the scans and motion there are (no more will come)."""
        for sw in self.detector.finish():
            self._confirm(sw)
        return self._emit_ready(None)

    # ------------------------------------------------------------------ assembly
    def _motion_ready(self, end_ns: int) -> bool:
        """Whether the wheel speeds (and IMU, once it has spoken) reach ``end_ns``: a lagging stream is waited for.

        The IMU must reach half its smoothing window past ``end_ns`` (the centred mean of the
        last orientations needs them); otherwise a live frame could be made before the samples
        a recording has (measured at 20°/s: 5·10⁻⁴ in k, 0.5 mm in b). Offline every sample is
        there first, so this changes nothing there.
        """
        wt, _ = self._wheels.arrays()
        if wt.size == 0:
            return not self.cfg.motion.enabled  # no wheels at all: fine only without motion compensation
        if wt[-1] < end_ns - 50_000_000:
            return False
        it, _ = self._imu.arrays()
        half = int(0.5 * self.cfg.motion.imu_smoothing_s * 1e9) if self.cfg.motion.use_imu else 0
        if half > 0:  # the smoothing window's last sample can still come until one lies beyond it
            return it.size == 0 or it[-1] >= end_ns + half
        return it.size == 0 or it[-1] >= end_ns - 50_000_000

    def _emit_ready(self, scans_until_ns: int | None) -> list[AssembledFrame]:
        """Emit every confirmed sweep whose end the scans have passed and the motion streams have reached
        (``None``: the stream ended, emit all)."""
        out = []
        while self.sweeps:
            sw = self.sweeps[0]
            if scans_until_ns is not None and (sw.end_ns > scans_until_ns or not self._motion_ready(sw.end_ns)):
                break
            self.sweeps.pop(0)
            frame = self._assemble(sw)
            if frame is not None:
                out.append(frame)
        return out

    def _take(self, sw: Sweep) -> list[tuple]:
        """The buffered scans with a beam in ``[start, end)``; scans before the sweep are dropped, scans reaching
        past its end stay for the next one."""
        take, keep = [], []
        for part in self._parts:
            t0, t1 = part[0], part[1]
            if t1 < sw.start_ns:
                continue  # before the sweep: no frame will want it
            if t0 < sw.end_ns:
                take.append(part)
            if t1 >= sw.end_ns:
                keep.append(part)
        self._parts = keep
        return take

    def _beams(self, parts: list[tuple], sw: Sweep):
        """Stack the scans of one geometry and keep the valid beams inside the sweep: ranges, stamps, intensities,
        beam directions (float32 columns)."""
        gid = parts[0][4]
        table, offs = next((g[1], g[2]) for g in self._dirs.values() if g[0] == gid)
        rng = np.stack([p[2] for p in parts])  # (scans, beams) float32
        n = rng.shape[1]
        starts = np.array([p[0] for p in parts], np.int64)
        lo = np.array([p[5] for p in parts], np.float32)[:, None]
        hi = np.array([p[6] for p in parts], np.float32)[:, None]
        inside = np.ones(rng.shape, bool)
        for row in {0, len(parts) - 1}:  # only the boundary scans can have beams outside the sweep
            t = starts[row] + offs
            inside[row] = (t >= sw.start_ns) & (t < sw.end_ns)
        with np.errstate(invalid="ignore"):
            ok = inside & (rng > lo) & (rng < hi)  # NaN, inf, 0 and out-of-range beams are masked here
        self.stats["beams"] += int(inside.sum())
        self.stats["invalid_range"] += int(inside.sum() - ok.sum())
        rows, beam = np.nonzero(ok)
        idx = rows * n + beam
        inten = np.zeros(idx.size, np.float32)
        if all(p[3] is not None for p in parts):
            inten = np.stack([p[3] for p in parts]).ravel()[idx]
        dirs = tuple(np.ascontiguousarray(table[:, j], dtype=np.float32)[beam] for j in range(3))
        scans = int(np.count_nonzero(ok.any(axis=1)))
        return rng.ravel()[idx], starts[rows] + offs[beam], inten, dirs, scans

    def _track(self, t_from: int, t_to: int) -> MotionTrack | None:
        """The motion of O3d over ``[t_from, t_to]`` from the buffered wheel speeds and IMU (eqs. 15–21).

        None when there are no wheel speeds (allowed only with ``motion.enabled=false``)
        or they do not cover the span (then the sweep is skipped with a note).
        """
        wt, wv = self._wheels.arrays()
        if wt.size < 2:
            if self.cfg.motion.enabled:
                raise InputError("no wheel speeds: cannot compensate the motion (set motion.enabled=false to "
                                 "assemble without it)")
            return None
        if wt[0] > t_from + 50_000_000 or wt[-1] < t_to - 50_000_000:
            return None
        lo = max(0, int(np.searchsorted(wt, t_from - 100_000_000)) - 1)
        hi = min(wt.size, int(np.searchsorted(wt, t_to + 100_000_000)) + 1)
        wt, wv = wt[lo:hi], wv[lo:hi]
        it, iq = self._imu.arrays()
        use_imu = it.size >= 2 and it[0] <= wt[0] + 50_000_000 and it[-1] >= wt[-1] - 50_000_000
        if self._use_imu and not use_imu:
            self._note("no IMU orientations over a sweep: planar motion compensation (yaw from the wheels only)")
        m = self.cfg.motion
        return motion_track(wt, wv, wheel_radius=m.wheel_radius, track_width=m.track_width, lever_arm=self.lever_arm,
                            imu_stamps_ns=it if use_imu else None, imu_quats=iq if use_imu else None,
                            imu_smoothing_s=m.imu_smoothing_s)

    def _assemble(self, sw: Sweep) -> AssembledFrame | None:
        parts = self._take(sw)
        t_asm = self._buffer_s
        self._buffer_s = 0.0
        if not parts:
            return None
        t1 = time.perf_counter()
        groups: dict[int, list[tuple]] = {}
        for part in parts:
            groups.setdefault(part[4], []).append(part)
        pieces = [self._beams(g, sw) for g in groups.values()]
        if len(pieces) == 1:
            ranges, tb, inten, dirs, scans = pieces[0]
        else:  # scans of different geometries in one sweep: merge in time order
            tb = np.concatenate([q[1] for q in pieces])
            order = np.argsort(tb, kind="stable")
            tb = tb[order]
            ranges = np.concatenate([q[0] for q in pieces])[order]
            inten = np.concatenate([q[2] for q in pieces])[order]
            dirs = tuple(np.concatenate([q[3][j] for q in pieces])[order] for j in range(3))
            scans = sum(q[4] for q in pieces)
        enc_t, enc = self._enc.arrays()
        sync = servo_angle_at(tb, enc_t, enc[:, 0], max_gap_ns=self.max_gap_ns, offset_ns=self.offset_ns)
        dropped = int((~sync.valid).sum())  # eq. 14 has no bracket (encoder gap, outside its span): not guessed
        self.stats["no_encoder"] += dropped
        v = sync.valid
        if not v.all():
            ranges, tb, inten = ranges[v], tb[v], inten[v]
            dirs = tuple(col[v] for col in dirs)
        pts = roll_beams(ranges, dirs, sync.theta[v], self.extrinsics)  # eqs. 12–13
        t_asm += time.perf_counter() - t1
        timings = {"assemble": t_asm}
        if pts.shape[0] == 0:
            return None  # nothing to assemble; the next frame's motion still starts at the last frame's end
        t0 = time.perf_counter()
        need = int(tb[0]) if self._prev_end is None else min(int(tb[0]), self._prev_end)
        track = self._track(need, sw.end_ns)  # covers this sweep's beams and the previous frame's end (eq. 23)
        if track is None and self.cfg.motion.enabled:
            self.stats["skipped_sweeps"] += 1
            self._note("a sweep outside the wheel speeds' span was skipped (its motion cannot be compensated)")
            return None
        deskewed = self.cfg.motion.enabled
        if deskewed:
            pts = deskew(pts, tb, sw.end_ns, track)
            timings["deskew"] = time.perf_counter() - t0
        self._forget(sw.end_ns - _MARGIN_NS)  # the next frame needs samples from this frame's end on
        self._prev_end = sw.end_ns
        frame = AssembledFrame(self._index, sw.end_ns, pts, tb, inten, scans, dropped, deskewed, timings, track)
        self._index += 1
        return frame

    def _forget(self, t_ns: int) -> None:
        """Drop motion samples older than needed by the next frame (its prediction starts at this frame's end)."""
        for series in (self._wheels, self._imu):
            series.forget_before(t_ns)
        self._enc.forget_before(t_ns + self.offset_ns)  # encoder stamps are on the encoder's clock
