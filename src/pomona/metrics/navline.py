"""Navigation-line accuracy (seed 004 §3.2.2) and the true lines of a simulated run.

* angle error: the difference of the two lines' directions, ``|atan k̂ − atan k|`` (deg) — the
  seed "directly calculated using the slopes";
* distance error: the mean distance to the true line of 1,000 points spread uniformly
  over ``x ∈ [0, 10]`` m on the estimated line.

The truth (:func:`true_navlines`) is the seed's ground truth made exact: the line of
each of the two rows beside the robot, fitted through their true trunk positions in
``O3d`` at the frame's stamp, and their mean (eq. 30). It reads the simulator's
``/truth/world`` trees, ``/truth/pose`` and the ``base_link → laser_mount`` mount.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from pomona.errors import InputError
from pomona.geometry import interp_quaternions, interp_series, quat_to_matrix


def angle_error_deg(k_est, k_true) -> np.ndarray:
    """``|atan k̂ − atan k|`` in degrees (seed §3.2.2)."""
    return np.degrees(np.abs(np.arctan(np.asarray(k_est, float)) - np.arctan(np.asarray(k_true, float))))


def distance_error(k_est, b_est, k_true, b_true, *, x0: float = 0.0, x1: float = 10.0, n: int = 1000) -> np.ndarray:
    """Mean distance of ``n`` points on the estimated line at ``x ∈ [x0, x1]`` to the true line (seed §3.2.2), per line."""
    ke, be, kt, bt = (np.atleast_1d(np.asarray(v, float)) for v in (k_est, b_est, k_true, b_true))
    x = np.linspace(x0, x1, n)
    y = ke[:, None] * x + be[:, None]
    d = np.abs(kt[:, None] * x - y + bt[:, None]) / np.sqrt(kt[:, None] ** 2 + 1.0)
    return d.mean(axis=1)


@dataclass(frozen=True)
class RowTruth:
    """Trees of a run (row, x, y in ``map``) and the poses of ``O3d``: what the true lines are made from."""

    row: np.ndarray
    xy: np.ndarray
    pose_t: np.ndarray
    pose_pos: np.ndarray
    pose_quat: np.ndarray
    mount: np.ndarray


def read_row_truth(path: str | Path, *, base_frame: str = "base_link", mount_frame: str = "laser_mount") -> RowTruth:
    """Trees, true poses and the mount of a simulated recording (an :class:`InputError` if it is not one)."""
    from pomona.io.reader import open_recording
    from pomona.io.truth import read_world_truth

    world = read_world_truth(path)
    if not world.trees:
        raise InputError("the world truth has no trees: no row lines", path=path)
    row = np.array([t.row for t in world.trees], int)
    xy = np.array([(t.x, t.y) for t in world.trees], float)
    with open_recording(path) as rec:
        if "/truth/pose" not in rec.topic_names:
            raise InputError("no /truth/pose topic", path=path)
        ts, ps, qs = [], [], []
        for m in rec.messages(["/truth/pose"]):
            p = m.msg.pose
            ts.append(m.msg.header.stamp.sec * 1_000_000_000 + m.msg.header.stamp.nanosec)
            ps.append((p.position.x, p.position.y, p.position.z))
            qs.append((p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w))
        from pomona.io.tf import TfLookupError

        try:
            mount = rec.tf_buffer().lookup_matrix(base_frame, mount_frame)[:3, 3]
        except TfLookupError as exc:
            raise InputError(f"no {base_frame} → {mount_frame} transform, so no rolling-lidar O3d frame to compare "
                             f"lines in ({exc})", path=path) from None
    return RowTruth(row, xy, np.array(ts, np.int64), np.array(ps, float), np.array(qs, float), mount)


def _row_line(xy: np.ndarray) -> tuple[float, float]:
    """Least-squares ``y = k·x + b`` through a row's trunks."""
    k, b = np.polyfit(xy[:, 0], xy[:, 1], 1)
    return float(k), float(b)


class TrueLines(NamedTuple):
    """The true navigation line per stamp: ``k``, ``b`` (NaN where undefined), the (left, right) row ids, and
    ``in_row``: both rows have at least ``min_ahead`` trunks over ``x ∈ [0, 10]`` m and run within 30° of x —
    the frames the seed evaluates (§3.2.2 stops at the row end)."""

    k: np.ndarray
    b: np.ndarray
    rows: np.ndarray
    in_row: np.ndarray


def true_navlines(truth: RowTruth, stamps_ns: np.ndarray, *, outer: bool = False, min_ahead: int = 3) -> TrueLines:
    """True ``(k, b)`` of the navigation line in ``O3d`` at each stamp (:class:`TrueLines`).

    The left row is the nearest whose line passes ``x = 0`` at ``y > 0``, the right the
    nearest at ``y < 0`` (``outer``: the second nearest on each side, seed §3.2.4).
    Stamps outside the truth's time span raise :class:`InputError`.
    """
    st = np.asarray(stamps_ns, np.int64)
    if st.size and (st.min() < truth.pose_t[0] or st.max() > truth.pose_t[-1]):
        raise InputError("a stamp lies outside the true poses' time span")
    pos = interp_series(st, truth.pose_t, truth.pose_pos)
    rot = quat_to_matrix(interp_quaternions(st, truth.pose_t, truth.pose_quat))
    rows = np.unique(truth.row)
    k_out, b_out, ids = np.full(st.size, np.nan), np.full(st.size, np.nan), np.full((st.size, 2), -1)
    in_row = np.zeros(st.size, bool)
    which = 1 if outer else 0
    for i in range(st.size):
        origin = pos[i] + rot[i] @ truth.mount
        # each (vertical) trunk axis where it crosses O3d's xy plane: R^T((x, y, t) − o) with zero z
        rel0 = np.column_stack((truth.xy - origin[:2], np.full(len(truth.xy), -origin[2]))) @ rot[i]
        ez = rot[i][2]  # the world's z axis in O3d
        rel = rel0 - np.outer(rel0[:, 2] / ez[2], ez)
        lines = {}
        for r in rows:
            sel = truth.row == r
            if sel.sum() >= 2:
                lines[int(r)] = _row_line(rel[sel, :2])
        left = sorted((b, r) for r, (k, b) in lines.items() if b > 0)
        right = sorted(((-b, r) for r, (k, b) in lines.items() if b < 0))
        if len(left) <= which or len(right) <= which:
            continue
        lr, rr = left[which][1], right[which][1]
        k_out[i] = 0.5 * (lines[lr][0] + lines[rr][0])
        b_out[i] = 0.5 * (lines[lr][1] + lines[rr][1])
        ids[i] = (lr, rr)
        ahead = [int(np.count_nonzero((truth.row == r) & (rel[:, 0] >= 0.0) & (rel[:, 0] <= 10.0))) for r in (lr, rr)]
        in_row[i] = min(ahead) >= min_ahead and abs(np.degrees(np.arctan(k_out[i]))) < 30.0
    return TrueLines(k_out, b_out, ids, in_row)
