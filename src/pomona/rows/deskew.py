"""Motion compensation of one assembled frame (seed 004 §2.4, eq. 22).

Each point, measured in ``O3d`` at its beam time ``t_k``, is moved by the motion of
``O3d`` between ``t_k`` and the frame's reference time ``t_ref``:

    p(t_ref) = R(t_ref)ᵀ · (R(t_k)·p(t_k) + T(t_k) − T(t_ref))

— eq. 22 maps every point into the frame of time zero, ``[R(t_k) T(t_k); 0 1]``; the
second step expresses the frame in ``O3d`` at ``t_ref`` (we use the end of the roll
sweep, the time the frame is published, seed §2.2.2). Poses are evaluated at
``knots`` — one per block of ``block`` consecutive beams — instead of per point:
the error is below the motion during one block (64 beams ≈ 1.5 ms).
"""

from __future__ import annotations

import numpy as np

from pomona.rows.odometry import MotionTrack


def deskew(points: np.ndarray, t_ns: np.ndarray, t_ref_ns: int, track: MotionTrack, *, block: int = 64) -> np.ndarray:
    """Eq. 22: points ``(N, 3)`` with beam stamps ``t_ns`` (int64, time-ordered) → ``O3d`` at ``t_ref_ns``."""
    p = np.asarray(points)
    if p.dtype not in (np.float32, np.float64):
        p = p.astype(np.float64)
    t = np.asarray(t_ns, dtype=np.int64)
    n = p.shape[0]
    if n == 0:
        return p.reshape(0, 3)
    block = max(1, int(block))
    starts = np.arange(0, n, block)
    ends = np.minimum(starts + block, n) - 1
    knots = (t[starts] // 2 + t[ends] // 2)
    rot, trans = track.pose_at(np.concatenate((knots, [t_ref_ns])))
    r_ref, t_ref = rot[-1], trans[-1]
    # per knot: p_ref = (R_ref^T R_k) p + R_ref^T (T_k − T_ref)
    rk = np.matmul(r_ref.T, rot[:-1]).astype(p.dtype)  # relative motions in float64, applied in the points' type
    tk = ((trans[:-1] - t_ref) @ r_ref).astype(p.dtype)
    out = np.empty_like(p)
    nb = n // block
    full = nb * block
    if nb:  # contiguous blocks: one small matrix product per block, no per-point gather
        blocks = p[:full].reshape(nb, block, 3)
        out[:full] = (np.matmul(blocks, np.swapaxes(rk[:nb], 1, 2)) + tk[:nb, None, :]).reshape(full, 3)
    if full < n:
        out[full:] = p[full:] @ rk[-1].T + tk[-1]
    return out
