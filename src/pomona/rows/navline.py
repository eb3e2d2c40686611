"""The navigation line of one assembled frame (seed 004 §2.5, Fig. 10), with the state that links frames.

Per frame: robot-body pass-through filter → Patchwork++ ground removal → row split
about the centre line predicted from the previous frame's line and the motion since
(eq. 23–25) → PCA verticality filter per side (eqs. 26–28) → RANSAC row line per
side (eq. 29) → their mean (eq. 30).

:class:`NavLineEstimator` keeps the only state: the last line and its stamp (and
Patchwork++'s own). Fallbacks, each reported in :attr:`FrameResult.status`:

* ``both`` — the seed's case;
* ``left-only`` / ``right-only`` — one row hidden or missing, or the two row lines are
  more than ``split.max_divergence_deg`` from parallel (the side with fewer RANSAC
  inliers is dropped): the centre line is the
  found row's line shifted by half ``split.row_spacing`` (1.5 spacings with
  ``split.outer_rows``) towards the robot's
  side of it;
* re-anchoring (``split.reanchor``, not in the seed): when the predicted centre line
  is more than half a row spacing from the robot — it has U-turned into the next alley,
  and eq. 23 faithfully carries the old alley's line along — the prediction is moved by
  whole row spacings to the robot's own alley;
* ``turning`` — the predicted rows lie more than ``split.max_row_angle_deg`` from the
  robot's heading (a headland turn): no line is fitted or output, and the next frame is
  predicted from the last line before the turn;
* ``predicted`` — no row line at all (e.g. an all-ground frame): no line is output
  for this frame (``line`` None) and the next frame is still predicted from the last
  line found.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pomona.rows.config import RowsConfig
from pomona.rows.frames import AssembledFrame
from pomona.rows.ground import GroundRemover
from pomona.rows.lines import Line, mid_line, split_rows
from pomona.rows.odometry import MotionTrack
from pomona.rows.ransac import fit_row_line
from pomona.rows.vertical import vertical_candidates


@dataclass
class FrameResult:
    """What one frame gave: the line (None when no row was found), per side, counts, stage times (s)."""

    index: int
    stamp_ns: int
    line: Line | None
    left: Line | None
    right: Line | None
    predicted: Line
    status: str
    counts: dict[str, int] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    clouds: dict[str, np.ndarray] = field(default_factory=dict)


def _shift(line: Line, dist: float) -> Line:
    """The parallel line ``dist`` (m) to the line's left (+ normal side)."""
    return Line(line.k, line.b + dist * float(np.sqrt(line.k * line.k + 1.0)))


class NavLineEstimator:
    """Frames in, navigation lines out (seed 004 §2.5).

    State: the last line found, its stamp, the motion of O3d since then (composed
    frame by frame from each frame's motion track, which covers the time since the
    previous frame — so the prediction of eq. 23 survives frames without a line),
    and Patchwork++'s own temporal state.
    """

    def __init__(self, cfg: RowsConfig, track: MotionTrack | None = None, *, keep_clouds: bool = False) -> None:
        self.cfg = cfg
        self.track = track  # optional: one track for the whole run (else each frame brings its own)
        self.ground = GroundRemover(cfg.ground)
        self.keep_clouds = keep_clouds
        self.last: Line | None = None
        self.last_ns: int | None = None
        self._moved = (np.eye(3), np.zeros(3))  # O3d at last_ns → O3d at _moved_ns
        self._moved_ns: int | None = None

    def motion_since_last(self, stamp_ns: int, track: MotionTrack | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(R, t)`` mapping O3d at the last line's stamp to O3d at ``stamp_ns`` (identity without motion)."""
        if self.track is not None and self.last_ns is not None:
            return self.track.relative(self.last_ns, stamp_ns)
        rot, trans = self._moved
        if track is not None and self._moved_ns is not None:
            r2, t2 = track.relative(self._moved_ns, stamp_ns)  # the frame's track covers the previous frame's end
            rot, trans = r2 @ rot, r2 @ trans + t2
        return rot, trans

    def predict(self, stamp_ns: int, track: MotionTrack | None = None) -> Line:
        """Eq. 23: the last line moved by the motion from its stamp to ``stamp_ns`` (the initial line before any)."""
        s = self.cfg.split
        if self.last is None or self.last_ns is None:
            return Line(s.initial_k, s.initial_b)
        rot, trans = self.motion_since_last(stamp_ns, track)
        line = self.last.transformed(rot[:2, :2], trans[:2])
        if s.reanchor:
            off = -line.offset(0.0, 0.0)  # signed distance of the line from the robot (left positive)
            n = np.round(float(off) / s.row_spacing)
            if n != 0:  # the robot is in another alley: the same line, whole spacings over
                line = _shift(line, -n * s.row_spacing)
        return line

    def _advance(self, stamp_ns: int, track: MotionTrack | None, line: Line | None) -> None:
        """Remember the motion up to this frame, or restart it at this frame's new line."""
        if line is not None:
            self.last, self.last_ns = line, stamp_ns
            self._moved = (np.eye(3), np.zeros(3))
        elif self.last is not None:
            self._moved = self.motion_since_last(stamp_ns, track)
        self._moved_ns = stamp_ns

    def update(self, frame: AssembledFrame) -> FrameResult:
        """Process one frame (module docstring) and remember its line for the next."""
        cfg, tm = self.cfg, {}
        t0 = time.perf_counter()
        p = frame.points
        s = cfg.split
        pred = self.predict(frame.stamp_ns, frame.track)
        if abs(np.degrees(pred.angle)) > s.max_row_angle_deg:  # headland turn: nothing to fit, no ground to remove
            tm["total"] = time.perf_counter() - t0 + sum(frame.timings.values())
            self._advance(frame.stamp_ns, frame.track, None)
            return FrameResult(frame.index, frame.stamp_ns, None, None, None, pred, "turning",
                               {"points": int(p.shape[0])}, {**frame.timings, **tm})
        x, y = np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])  # one strided read each
        g = cfg.ground
        keep = (x >= s.x_min) & (x <= s.x_max)
        keep &= (np.abs(x - np.float32(g.body_offset_x)) > g.body_length / 2) | (np.abs(y) > g.body_width / 2)  # Fig. 11
        if s.ground_margin is not None:  # only the band the row split can use goes on to the ground stage
            reach = (2.0 if s.outer_rows else 1.0) * s.row_width + s.ground_margin
            keep &= np.abs(y - np.float32(pred.k) * x - np.float32(pred.b)) < np.float32(reach * np.hypot(1.0, pred.k))
        pts, inten = p[keep], frame.intensity[keep]
        t1 = time.perf_counter()
        tm["filter"] = t1 - t0
        ground = self.ground.ground_mask(pts, inten)
        above = ~ground if s.z_max is None else ~ground & (pts[:, 2] <= s.z_max)
        obj = pts[above]
        t2 = time.perf_counter()
        tm["ground"] = t2 - t1
        lmask, rmask = split_rows(obj[:, :2], pred, s.row_width, outer=s.outer_rows)
        t3 = time.perf_counter()
        tm["split"] = t3 - t2
        sides: dict[str, Line | None] = {}
        counts = {"points": int(p.shape[0]), "kept": int(pts.shape[0]), "ground": int(ground.sum()),
                  "dropped_beams": int(frame.dropped_beams)}
        clouds: dict[str, np.ndarray] = {}
        tv = tr = 0.0
        for name, mask in (("left", lmask), ("right", rmask)):
            side = obj[mask]
            ta = time.perf_counter()
            cand = side[vertical_candidates(side, cfg.vertical)]
            tb = time.perf_counter()
            fit = fit_row_line(cand[:, :2], cfg.ransac)
            tc = time.perf_counter()
            tv += tb - ta
            tr += tc - tb
            sides[name] = fit.line
            counts[f"{name}_points"] = int(side.shape[0])
            counts[f"{name}_candidates"] = int(cand.shape[0])
            counts[f"{name}_inliers"] = int(fit.inliers.sum())
            if self.keep_clouds:
                clouds[f"{name}_row"] = side
                clouds[f"{name}_trunk"] = cand[fit.inliers] if fit.line is not None else cand[:0]
        tm["vertical"], tm["ransac"] = tv, tr
        for name in ("left", "right"):  # a row line across the predicted rows is not a row of this alley
            ln = sides[name]
            if ln is not None and abs(np.degrees(ln.angle - pred.angle)) > s.max_row_angle_deg:
                sides[name] = None
        left, right = sides["left"], sides["right"]
        if left is not None and right is not None and \
                abs(np.degrees(left.angle - right.angle)) > s.max_divergence_deg:
            if counts["left_inliers"] >= counts["right_inliers"]:  # not parallel: trust the better-supported row
                right = None
            else:
                left = None
        half = (1.5 if s.outer_rows else 0.5) * s.row_spacing  # outer rows lie 1.5 spacings from the centre line
        if left is not None and right is not None:
            line, status = mid_line(left, right), "both"
        elif left is not None:
            line, status = _shift(left, -half), "left-only"
        elif right is not None:
            line, status = _shift(right, half), "right-only"
        else:
            line, status = None, "predicted"
        self._advance(frame.stamp_ns, frame.track, line)
        if self.keep_clouds:
            clouds["cloud"] = pts
            clouds["ground"] = pts[ground]
        tm["total"] = time.perf_counter() - t0 + sum(frame.timings.values())
        tm = {**frame.timings, **tm}
        return FrameResult(frame.index, frame.stamp_ns, line, left, right, pred, status, counts, tm, clouds)
