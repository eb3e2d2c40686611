"""Person-following metrics (seed 001): the CT/CL/WT/WL frame states, correct-tracking rate, localisation error.

Seed 001 §3.2.2 (Experiment III, Table 4) classifies "frame-by-frame results ... into four states: correct
tracking (CT), indicating correct following of the target; correct loss (CL), indicating the target leaves
the field of view and the system correctly identifies it as lost; wrong tracking (WT), indicating tracking of
an incorrect target; and wrong loss (WL), indicating the target remains visible but is not tracked".

Per frame ``i`` (all positions in one frame, e.g. the laser frame of that scan) we are given the system's
locked target ``output_xy[i]`` (a row with any non-finite coordinate means "no target reported"), the true
target ``target_xy[i]`` (NaN when the target is absent), ``target_visible[i]`` (decided by the caller) and the
true positions ``others_xy[i]`` (K_i, 2) of the other people (non-finite rows are ignored). Frame ``i`` is

* **CT** — output present and, among the true people with finite positions (target included), the one nearest
  the output is the target and lies within ``gate`` (``d_target <= gate`` and ``d_target <= d_nearest_other``;
  exact ties go to the target). An output coasting correctly through an occlusion (target not visible) is CT;
* **WT** — output present otherwise: the nearest person within ``gate`` is someone else, or nobody is within it;
* **WL** — no output while the target is visible;
* **CL** — no output while the target is not visible.

``correct_tracking_rate`` is Table 5's "Correctly Tracked Frames" / "Frames with Target in Camera View":
CT frames with the target visible over visible frames. The localisation error is the Euclidean distance of
§3.2.1 eq. (4), ``e = sqrt((x_pred - x_actual)^2 + (y_pred - y_actual)^2)``, over CT frames with the target
visible, summarised as in §3.2.1 by its mean, maximum, standard deviation (population, ``ddof=0``) and 95th
percentile (numpy's default linear interpolation). Undefined values are NaN (``None`` in ``to_dict``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np

FOLLOW_STATES = ("ct", "cl", "wt", "wl")
CT, CL, WT, WL = 0, 1, 2, 3  # the codes ``classify_frames`` returns: ``FOLLOW_STATES[code]`` names them


def _xy(a: object, name: str, n: int | None = None) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.size == 0:
        arr = arr.reshape(0, 2)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name} has {arr.shape[0]} rows for {n} frames")
    return arr


def _distances(output_xy, target_xy, target_visible, others_xy, gate):
    """Validate the inputs; return ``(present, visible, d_target, d_nearest_other)`` (non-finite → inf)."""
    out = _xy(output_xy, "output_xy")
    n = out.shape[0]
    tgt = _xy(target_xy, "target_xy", n)
    vis = np.asarray(target_visible, dtype=bool)
    if vis.shape != (n,):
        raise ValueError(f"target_visible must have shape ({n},), got {vis.shape}")
    try:
        ok_gate = math.isfinite(float(gate)) and float(gate) > 0
    except (TypeError, ValueError):
        ok_gate = False
    if not ok_gate:
        raise ValueError(f"gate must be a positive finite distance, got {gate!r}")
    if others_xy is None:
        others_xy = [()] * n
    if len(others_xy) != n:
        raise ValueError(f"others_xy has {len(others_xy)} entries for {n} frames")
    others = [_xy(o, f"others_xy[{i}]") for i, o in enumerate(others_xy)]
    if np.any(vis & ~np.isfinite(tgt).all(axis=1)):
        raise ValueError("target_visible is True in a frame where target_xy is not finite")
    present = np.isfinite(out).all(axis=1)
    with np.errstate(invalid="ignore"):
        d_t = np.hypot(*(out - tgt).T)
        d_t[~np.isfinite(d_t)] = np.inf
        d_o = np.full(n, np.inf)
        if others:
            pts = np.concatenate(others)
            frame = np.repeat(np.arange(n), [len(o) for o in others])
            d = np.hypot(*(pts - out[frame]).T)
            ok = np.isfinite(d)
            np.minimum.at(d_o, frame[ok], d[ok])
    return present, vis, d_t, d_o


def _classify(present, vis, d_t, d_o, gate) -> np.ndarray:
    ct = present & (d_t <= gate) & (d_t <= d_o)
    return np.select([ct, present, vis], [CT, WT, WL], CL).astype(np.int8)


def classify_frames(output_xy: np.ndarray, target_xy: np.ndarray, target_visible: np.ndarray,
                    others_xy: Sequence[np.ndarray] | None, gate: float = 0.5) -> np.ndarray:
    """Per-frame state codes (int8, shape (N,)): 0 = CT, 1 = CL, 2 = WT, 3 = WL, i.e. ``FOLLOW_STATES[code]``.

    ``others_xy`` is a length-N list of (K_i, 2) arrays (``None``: nobody else). Raises ``ValueError`` on
    mismatched shapes, a non-positive ``gate``, or a frame marked visible whose target position is not finite.
    """
    present, vis, d_t, d_o = _distances(output_xy, target_xy, target_visible, others_xy, gate)
    return _classify(present, vis, d_t, d_o, gate)


def _run_max(mask: np.ndarray) -> int:
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(np.int8), 0]))
    return int((edges[1::2] - edges[::2]).max()) if edges.size else 0


@dataclass(frozen=True)
class FollowingScore:
    """Counts (``n_*``) and fractions of all frames (``ct``..``wl``) per state, Table 5's correct-tracking rate,
    the §3.2.1 localisation-error statistics over the CT-and-visible frames and the longest run of WT frames."""

    frames: int
    visible_frames: int
    n_ct: int
    n_cl: int
    n_wt: int
    n_wl: int
    ct: float
    cl: float
    wt: float
    wl: float
    correct_tracking_rate: float
    loc_error_frames: int
    loc_error_mean: float
    loc_error_max: float
    loc_error_std: float
    loc_error_p95: float
    longest_wt_run_frames: int

    def to_dict(self) -> dict[str, int | float | None]:
        """The fields as plain Python numbers, NaN replaced by ``None`` (JSON-safe)."""
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in asdict(self).items()}


def score_following(output_xy: np.ndarray, target_xy: np.ndarray, target_visible: np.ndarray,
                    others_xy: Sequence[np.ndarray] | None, gate: float = 0.5) -> FollowingScore:
    """Classify every frame (see ``classify_frames``) and summarise it as a ``FollowingScore``."""
    present, vis, d_t, d_o = _distances(output_xy, target_xy, target_visible, others_xy, gate)
    codes = _classify(present, vis, d_t, d_o, gate)
    n = codes.size
    counts = np.bincount(codes, minlength=4)
    frac = counts / n if n else np.full(4, np.nan)
    n_vis = int(vis.sum())
    err = d_t[(codes == CT) & vis]
    stats = (float(err.mean()), float(err.max()), float(err.std()), float(np.percentile(err, 95))) if err.size \
        else (math.nan,) * 4
    return FollowingScore(
        frames=n, visible_frames=n_vis,
        n_ct=int(counts[CT]), n_cl=int(counts[CL]), n_wt=int(counts[WT]), n_wl=int(counts[WL]),
        ct=float(frac[CT]), cl=float(frac[CL]), wt=float(frac[WT]), wl=float(frac[WL]),
        correct_tracking_rate=err.size / n_vis if n_vis else math.nan,
        loc_error_frames=int(err.size), loc_error_mean=stats[0], loc_error_max=stats[1],
        loc_error_std=stats[2], loc_error_p95=stats[3],
        longest_wt_run_frames=_run_max(codes == WT),
    )


def distance_stats(d: np.ndarray) -> dict[str, float | None]:
    """Mean, std (``ddof=0``), min, max, p5, p50 and p95 of ``d`` (any shape, NaNs ignored), e.g. the
    robot-to-target following distance; every value is ``None`` when no non-NaN value remains."""
    v = np.asarray(d, dtype=np.float64).reshape(-1)
    v = v[~np.isnan(v)]
    keys = ("mean", "std", "min", "max", "p5", "p50", "p95")
    if v.size == 0:
        return dict.fromkeys(keys)
    p5, p50, p95 = np.percentile(v, [5, 50, 95])
    vals = (v.mean(), v.std(), v.min(), v.max(), p5, p50, p95)
    return {k: float(x) for k, x in zip(keys, vals)}
