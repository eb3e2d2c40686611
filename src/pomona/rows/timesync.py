"""Servo angle at each lidar beam: linear interpolation between bracketing encoder samples (seed 004 §2.3, eq. 14).

The lidar (30 Hz) and the servo encoder (180 Hz) run on their own clocks. For a
lidar stamp ``T_lidar`` the two encoder samples closest to it, one before
(``T_enc1``, ``θ1``) and one after (``T_enc2``, ``θ2``), give

    θ_sync = (T_lidar − T_enc1)/(T_enc2 − T_enc1) · θ2 + (T_enc2 − T_lidar)/(T_enc2 − T_enc1) · θ1     (eq. 14)

(the seed prints the two weights on the other angles; this is the interpolation
its text describes). We evaluate it per beam (beam stamp = scan stamp +
``i·time_increment``), not per scan: the servo turns 0.25° during one 30 Hz scan.
A beam is only interpolated when its bracketing samples are at most ``max_gap``
apart; beams outside the encoder's span or in a gap are reported, never guessed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.errors import InputError


@dataclass(frozen=True)
class SyncResult:
    """Servo angles (rad) for the queried stamps; ``valid`` is False where eq. 14 has no bracket."""

    theta: np.ndarray
    valid: np.ndarray


def servo_angle_at(t_query_ns: np.ndarray, t_enc_ns: np.ndarray, theta_enc: np.ndarray, *,
                   max_gap_ns: int = 50_000_000, offset_ns: int = 0) -> SyncResult:
    """Eq. 14: the encoder angle linearly interpolated at each query stamp (int ns).

    ``offset_ns`` is subtracted from the encoder stamps first (a known latency of the
    encoder clock relative to the lidar's). Queries before the first or after the
    last encoder sample, or whose bracketing samples are more than ``max_gap_ns``
    apart, get ``valid = False`` and ``theta = NaN``.
    """
    tq = np.asarray(t_query_ns, dtype=np.int64)
    te = np.asarray(t_enc_ns, dtype=np.int64) - np.int64(offset_ns)
    th = np.asarray(theta_enc, dtype=np.float64)
    if te.ndim != 1 or te.shape != th.shape:
        raise InputError(f"encoder stamps {te.shape} and angles {th.shape} must be 1-D and of equal length")
    if te.size < 2:
        raise InputError(f"need at least 2 encoder samples to interpolate, got {te.size}")
    if np.any(np.diff(te) <= 0):
        bad = int(np.flatnonzero(np.diff(te) <= 0)[0]) + 1
        raise InputError(f"encoder stamps must increase strictly (sample {bad} repeats or goes back in time)")
    base = te[0]
    tf = (te - base).astype(np.float64)
    qf = (tq - base).astype(np.float64)
    theta = np.interp(qf, tf, th)  # eq. 14 between the bracketing samples (C speed, sorted stamps)
    valid = (qf >= 0.0) & (qf <= tf[-1])
    gaps = np.flatnonzero(np.diff(te) > max_gap_ns)
    if gaps.size:  # queries strictly inside a gap have no usable bracket
        k = np.searchsorted(tf, qf, side="left")  # first sample at or after the query
        in_gap = np.isin(k - 1, gaps) & (qf < tf[np.clip(k, 0, tf.size - 1)])
        valid &= ~in_gap
    return SyncResult(np.where(valid, theta, np.nan), valid)


def encoder_gaps(t_enc_ns: np.ndarray, max_gap_ns: int) -> list[tuple[int, int]]:
    """The ``(start_ns, end_ns)`` intervals where consecutive encoder samples are more than ``max_gap_ns`` apart."""
    te = np.asarray(t_enc_ns, dtype=np.int64)
    idx = np.flatnonzero(np.diff(te) > max_gap_ns)
    return [(int(te[i]), int(te[i + 1])) for i in idx]
