"""Frames of the rolling lidar: one frame per roll sweep, between turning points of the servo (seed 004 §2.2.2).

The servo sweeps ``θ`` from −φ/2 to +φ/2 and back; one sweep (``T = φ/ω`` = 8 s at
the seed's 60° and 7.5°/s) covers the whole vertical field of view once and is one
3D frame, published at its end. Turning points are the peaks and troughs of the
encoder angle (``scipy.signal.find_peaks``, which handles the flat tops that the
0.08° encoder quantisation makes); a sweep must span at least ``min_span`` to count,
so encoder noise or a stalled servo never makes a frame. The recording's first and
last encoder samples close a partial sweep at each end, kept only when it too spans
``min_span``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import find_peaks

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


def find_sweeps(t_enc_ns: np.ndarray, theta: np.ndarray, *, min_span: float = np.radians(50.0),
                turn: float = np.radians(2.0)) -> list[Sweep]:
    """The monotonic sweeps of an encoder series, each spanning at least ``min_span`` (rad).

    A turning point is a peak or trough from which the angle comes back by at least
    ``turn`` on both sides (its prominence): 2° is 25 encoder steps, so quantisation
    never makes one, and a live stream knows a sweep has ended ¼ s after the turn.
    """
    t = np.asarray(t_enc_ns, dtype=np.int64)
    th = np.asarray(theta, dtype=np.float64)
    if t.size < 3:
        raise InputError(f"need encoder samples to find roll sweeps, got {t.size}")
    prom = turn
    peaks, _ = find_peaks(th, prominence=prom)
    troughs, _ = find_peaks(-th, prominence=prom)
    turns = np.unique(np.concatenate(([0], peaks, troughs, [t.size - 1])))
    out = []
    for a, b in zip(turns[:-1], turns[1:]):
        if abs(th[b] - th[a]) >= min_span:
            out.append(Sweep(int(t[a]), int(t[b]), float(th[a]), float(th[b])))
    return out
