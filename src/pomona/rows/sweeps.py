"""Frames of the rolling lidar: one frame per roll sweep, between turning points of the servo (seed 004 §2.2.2).

The servo sweeps ``θ`` from −φ/2 to +φ/2 and back; one sweep (``T = φ/ω`` = 8 s at
the seed's 60° and 7.5°/s) covers the whole vertical field of view once and is one
3D frame, published at its end. :class:`SweepDetector` finds the turning points as
encoder samples arrive: while the angle rises it tracks the highest value (and the
run of samples that share it: the 0.08° encoder quantisation makes flat tops); once
the angle has come back ``turn`` (2°, 25 encoder steps) below it, the middle of that
run is a turning point and the direction flips — so quantisation never makes a turn,
and a live stream knows a sweep has ended ``turn/ω`` (¼ s) after it did.

Between two turning points the servo swept a whole sweep: a frame. The stretch before
the first turning point and (at the end of a recording) after the last have no turn
at one end, so they are frames only when they span ``min_span`` (default 50°, 5/6 of
the seed's φ) — the servo may have started or stopped anywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.errors import InputError


@dataclass(frozen=True)
class Sweep:
    """One roll sweep: encoder-clock stamps of its start and end (ns) and its angle range (rad)."""

    start_ns: int
    end_ns: int
    theta_start: float
    theta_end: float

    @property
    def span(self) -> float:
        """Angle swept (rad, positive)."""
        return abs(self.theta_end - self.theta_start)


class SweepDetector:
    """Encoder samples in, completed sweeps out. State: the current sweep's start, direction and running extreme."""

    def __init__(self, *, turn: float = np.radians(2.0), min_span: float = np.radians(50.0),
                 min_sweep: float = np.radians(5.0)) -> None:
        self.turn, self.min_span, self.min_sweep = float(turn), float(min_span), float(min_sweep)
        self._start: tuple[int, float] | None = None  # (t, θ) where the current sweep began
        self._first = True  # the current sweep began at the stream's start, not at a turn
        self._dir = 0  # +1 rising, −1 falling, 0 not yet known
        self._ext: tuple[float, int, int] | None = None  # extreme value, first and last stamp of its run
        self._last: tuple[int, float] | None = None
        self._low: tuple[float, int, int] | None = None  # before the direction is known: the running minimum
        self._high: tuple[float, int, int] | None = None  # … and maximum

    @property
    def current_start_ns(self) -> int | None:
        """Encoder stamp where the sweep in progress began (None before any sample): no frame needs beams before it."""
        return None if self._start is None else int(self._start[0])

    @staticmethod
    def _run(ext: tuple[float, int, int] | None, t: int, th: float, better) -> tuple[float, int, int]:
        """Update an extreme ``(value, first stamp, last stamp)`` with one sample."""
        if ext is None or better(th, ext[0]):
            return (th, t, t)
        if th == ext[0]:
            return (ext[0], ext[1], t)
        return ext

    def _close(self, t_turn: int, th_turn: float) -> list[Sweep]:
        out = []
        t0, th0 = self._start
        span = abs(th_turn - th0)
        need = self.min_span if self._first else self.min_sweep
        if t_turn > t0 and span >= need:
            out.append(Sweep(int(t0), int(t_turn), float(th0), float(th_turn)))
        self._start, self._first = (t_turn, th_turn), False
        return out

    def update(self, t_ns, theta) -> list[Sweep]:
        """Add encoder samples (stamps increasing); return the sweeps they complete, in order."""
        ts = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        ths = np.atleast_1d(np.asarray(theta, dtype=np.float64))
        if ts.shape != ths.shape:
            raise InputError(f"{ts.size} encoder stamps for {ths.size} angles")
        out: list[Sweep] = []
        up, down = (lambda a, b: a > b), (lambda a, b: a < b)
        for t, th in zip(ts.tolist(), ths.tolist()):
            if not np.isfinite(th):
                raise InputError(f"encoder angle is {th} at stamp {t}")
            if self._last is not None and t <= self._last[0]:
                raise InputError(f"encoder stamps must increase strictly ({t} after {self._last[0]})")
            self._last = (t, th)
            if self._start is None:
                self._start = (t, th)
            if self._dir == 0:  # which way does the servo go? Decided once it has moved `turn`
                self._low = self._run(self._low, t, th, down)
                self._high = self._run(self._high, t, th, up)
                for d, far, near in ((1, self._low, self._high), (-1, self._high, self._low)):
                    if d * (th - far[0]) >= self.turn:  # moving in direction d now
                        self._dir = d
                        if d * (self._start[1] - far[0]) >= self.turn:  # it first went the other way: a turn
                            out += self._close((far[1] + far[2]) // 2, far[0])
                            self._ext = (th, t, t)
                        else:
                            self._ext = near
                        break
                continue
            better = up if self._dir > 0 else down
            self._ext = self._run(self._ext, t, th, better)
            if self._dir * (self._ext[0] - th) >= self.turn:  # came back `turn` from the extreme: it was a turn
                v, a, b = self._ext
                out += self._close((a + b) // 2, v)
                self._dir = -self._dir
                self._ext = self._run(None, t, th, down if better is up else up)
        return out

    def finish(self) -> list[Sweep]:
        """The stream ended: the stretch since the last turn, if it spans ``min_span``."""
        if self._start is None or self._last is None:
            return []
        t0, th0 = self._start
        t1, th1 = self._last
        if t1 > t0 and abs(th1 - th0) >= self.min_span:
            self._start = (t1, th1)
            return [Sweep(int(t0), int(t1), float(th0), float(th1))]
        return []


def find_sweeps(t_enc_ns: np.ndarray, theta: np.ndarray, *, min_span: float = np.radians(50.0),
                turn: float = np.radians(2.0)) -> list[Sweep]:
    """The roll sweeps of a whole encoder series: :class:`SweepDetector` over it, then its end."""
    t = np.asarray(t_enc_ns, dtype=np.int64)
    if t.size < 3:
        raise InputError(f"need encoder samples to find roll sweeps, got {t.size}")
    det = SweepDetector(turn=turn, min_span=min_span)
    return det.update(t, theta) + det.finish()
