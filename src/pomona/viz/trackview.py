"""The seed-002 display of people tracking: a scrolling 2D map of each scan with the people boxed.

Seed 002 (§2.4.1, "Display" requirements, and its Fig. 26) shows every scan as a 2D
map, each cluster in its own colour, a box around every person with their
identification number, and the count of people. :class:`TrackView` draws that for
one :class:`ViewFrame` (a scan, its segments and the tracker's
:class:`~pomona.tracking.pipeline.TrackFrame`):

* the scan's valid end points in light grey; the segments the detector saw on top,
  each in a pale colour (seed 002 Fig. 12: one colour per cluster) chosen by the
  bearing of its centroid in 6° bins (``segment_colours="bearing"``, so a static object
  keeps its colour from scan to scan), by segment index (``"index"``, the seed's way,
  which flickers in a clip) or all grey (``"grey"``); segments detected as a person (or
  a leg) larger and in the colour of the track they belong to, red when no confirmed
  track is there;
* a square box (``box_size``, 0.6 m) around each confirmed track with its id, dashed
  and faint while it coasts (a person hidden for a moment), and a velocity arrow of
  ``arrow_s`` seconds of travel; detections (after leg pairing) as black ``+``;
* a trail of the last ``trail_s`` seconds of every track, fading with age;
* the current count (``present``: confirmed and coasting tracks) and the total
  (``unique`` people seen), and zone/line counts when the counter has a zone or line.

**Frame and "scrolling".** The picture is in the scan frame: the sensor sits at the
origin, x forward, axes in metres, and the view extent stays fixed for the whole
clip. The trails are kept in the tracker's fixed frame and mapped into each new
scan frame with that scan's pose, so with a moving robot (poses from odometry or TF)
the world, trails included, scrolls past the sensor; with a static sensor (no pose)
the map scrolls in time only: trails grow at the head and fade at the tail.

**Speed.** Every artist is created once; a frame only updates their data
(``set_offsets``, ``set_segments``, ``set_text``). On its own Agg canvas the view
draws the static parts (axes, ticks, grid, title) once and blits the moving artists
over them. The GIF writer (:class:`GifStream`) streams frame by frame: it writes the
part of each frame that changed since the previous one, with its own palette, so no
clip is held in memory (matplotlib's ``PillowWriter`` keeps every frame until the
end); MP4 frames are piped to the ffmpeg that ships with imageio-ffmpeg
(``imageio_ffmpeg.write_frames``, H.264, yuv420p).

Entry points: :func:`view_recording` (a recording and a
:class:`~pomona.tracking.pipeline.PeopleTracker` to a ``.gif``, ``.mp4`` or ``.png``
and/or a live window), :func:`render_view` (any iterable of frames),
:func:`recording_frames` (the frames of a recording, lazily) and
:func:`render_frame_png` (one still).
"""

from __future__ import annotations

import os
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pomona.errors import InputError
from pomona.tracking.track import TrackStatus
from pomona.types import LaserScan, Segments

if TYPE_CHECKING:
    from pomona.tracking.pipeline import PeopleTracker, TrackFrame

#: Box colours by track id (``TRACK_COLOURS[id % 8]``): matplotlib's tab10 without red and grey.
TRACK_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf")
#: Pale colours cycled over the segment index for segments that are not people (seed 002 Fig. 12).
SEGMENT_COLOURS = ("#aec7e8", "#ffbb78", "#98df8a", "#c5b0d5", "#c49c94", "#f7b6d2", "#dbdb8d", "#9edae5")
SCAN_COLOUR = "#c8c8c8"  # every valid end point
GREY_SEGMENT = "#9a9a9a"  # segments with segment_colours="grey"
BEARING_BIN = np.radians(6.0)  # segment_colours="bearing": one colour per 6° of the centroid's bearing
DETECTED_COLOUR = "#d62728"  # a detected segment with no confirmed track near it (topdown's person red)
FORMATS = (".gif", ".mp4", ".png")


def track_colour(track_id: int) -> str:
    """The box colour of track ``track_id`` (hex), stable across frames and clips."""
    return TRACK_COLOURS[int(track_id) % len(TRACK_COLOURS)]


@dataclass(frozen=True)
class ViewFrame:
    """One scan to draw: the scan, the segments the detector saw, the tracker's output and the pose.

    ``segments`` are those of the *preprocessed* scan (``PersonDetector.preprocessed_segments``);
    ``pose`` is ``(x, y, yaw)`` of the scan frame in the tracker's fixed frame, or None for a
    static sensor (fixed frame = scan frame); ``index`` is the scan's number in its recording.
    """

    scan: LaserScan
    segments: Segments
    frame: TrackFrame
    pose: np.ndarray | None = None
    index: int = 0


def as_view_frame(item: Any, index: int = 0) -> ViewFrame:
    """``item`` as a :class:`ViewFrame`: a ViewFrame, or a tuple ``(scan, segments, frame[, pose])``."""
    if isinstance(item, ViewFrame):
        return item
    if isinstance(item, tuple) and len(item) in (3, 4):
        scan, seg, frame = item[:3]
        pose = item[3] if len(item) == 4 else None
        return ViewFrame(scan, seg, frame, None if pose is None else np.asarray(pose, float), index)
    raise TypeError("a frame to view is a ViewFrame or (scan, segments, TrackFrame[, pose]), "
                    f"got {type(item).__name__}")


def make_view_frame(tracker: PeopleTracker, scan: LaserScan, pose: np.ndarray | None = None,
                    index: int = 0) -> ViewFrame:
    """Track ``scan`` with ``tracker`` (one ``update``) and bundle it with its segments for drawing.

    The segments come from the detector's stateless ``preprocessed_segments``; the
    detections from ``tracker.update``, which scores the scan exactly once (a temporal
    model's history advances once per scan).
    """
    frame = tracker.update(scan, pose)
    _, seg = tracker.detector.preprocessed_segments(scan)
    return ViewFrame(scan, seg, frame, None if pose is None else np.asarray(pose, float), index)


# ----------------------------------------------------------------------------- the renderer


def _rgba(colour: str, alpha: float = 1.0) -> np.ndarray:
    from matplotlib.colors import to_rgba

    r, g, b, _ = to_rgba(colour)
    return np.array([r, g, b, alpha])


def _to_scan(points: np.ndarray, pose: np.ndarray | None) -> np.ndarray:
    """Fixed-frame points ``(N, 2)`` in the scan frame whose pose is ``pose`` (identity for None)."""
    if pose is None or len(points) == 0:
        return points
    x, y, th = pose
    c, s = np.cos(th), np.sin(th)
    d = points - (x, y)
    return np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))


def sector_extent(scan: LaserScan, max_range: float = 8.0, margin: float = 0.3) -> tuple[float, float, float, float]:
    """``(xmin, xmax, ymin, ymax)`` of the scan's field of view out to ``min(range_max, max_range)``, origin included."""
    r = float(min(scan.range_max, max_range)) if np.isfinite(scan.range_max) and scan.range_max > 0 else float(max_range)
    a0, a1 = sorted((scan.angle_min, scan.angle_max))
    if a1 - a0 >= 2 * np.pi - 1e-6:
        ang = np.linspace(-np.pi, np.pi, 9)
    else:
        quarter = np.arange(np.ceil(a0 / (np.pi / 2)), np.floor(a1 / (np.pi / 2)) + 1) * (np.pi / 2)
        ang = np.concatenate(([a0, a1], quarter))
    xs = np.concatenate(([0.0], r * np.cos(ang)))
    ys = np.concatenate(([0.0], r * np.sin(ang)))
    return (xs.min() - margin, xs.max() + margin, ys.min() - margin, ys.max() + margin)


def data_extent(scan: LaserScan, max_range: float = 8.0, margin: float = 0.5) -> tuple[float, float, float, float]:
    """``(xmin, xmax, ymin, ymax)`` around the area the scan sees, out to ``max_range``, plus ``margin``.

    A valid beam sees up to its end point, an invalid one (no return, out of range) up to
    ``min(range_max, max_range)``: so open space where people may walk later is in view,
    not only the walls of the first scan. The sensor is always included.
    """
    cap = float(min(scan.range_max, max_range)) if np.isfinite(scan.range_max) and scan.range_max > 0 else float(max_range)
    if scan.n_beams == 0:
        return sector_extent(scan, max_range, margin)
    r = np.where(scan.valid_mask(), scan.ranges.astype(np.float64), cap)
    r = np.minimum(r, max_range)
    ang = scan.angles()
    xs = np.concatenate(([0.0], r * np.cos(ang)))
    ys = np.concatenate(([0.0], r * np.sin(ang)))
    return (xs.min() - margin, xs.max() + margin, ys.min() - margin, ys.max() + margin)


class TrackView:
    """The seed-002 display, drawn with matplotlib on an Agg canvas (or on a given interactive figure).

    Feed it frames in time order with :meth:`update` (cheap: artist data and trail
    state only), then :meth:`render` for the pixels or :meth:`save_png` for a still.

    ``extent`` (scan frame, metres): ``"sector"`` — the scan's field of view out to
    ``min(range_max, max_range)``; ``"auto"`` — the area the first frame sees (its end
    points, and ``range_max`` along beams with no return; see :func:`data_extent`);
    ``(xmin, xmax, ymin, ymax)``; None (default) — ``"auto"`` for a static sensor (the
    first frame has no pose: the room does not move) and ``"sector"`` for a moving one.
    Fixed after the first frame, then widened to the figure's aspect ratio (equal
    scales). ``orientation``: ``"up"`` draws the sensor's x axis (forward) upwards,
    ``"right"`` to the right, ``"auto"`` whichever fills the landscape frame better.
    ``size`` is in pixels; ``box_size`` (m) is the side of a person's box; ``trail_s``
    the trail length and ``arrow_s`` the seconds of travel a velocity arrow shows;
    ``figure`` draws on a given (interactive) matplotlib figure instead of an own canvas.
    ``zone``/``line`` (fixed frame) are drawn when given, with their counts.
    """

    def __init__(
        self,
        *,
        extent: str | tuple[float, float, float, float] | None = None,
        max_range: float = 8.0,
        size: tuple[int, int] = (640, 480),
        dpi: int = 100,
        box_size: float = 0.6,
        trail_s: float = 3.0,
        arrow_s: float = 0.5,
        segment_colours: str = "bearing",
        orientation: str = "auto",
        title: str | None = None,
        zone: np.ndarray | None = None,
        line: np.ndarray | None = None,
        show_detections: bool = True,
        figure: Any = None,
    ) -> None:
        if segment_colours not in ("bearing", "index", "grey"):
            raise ValueError(f"segment_colours is 'bearing', 'index' or 'grey', got {segment_colours!r}")
        if isinstance(extent, str) and extent not in ("auto", "sector"):
            raise ValueError(f"extent is None, 'auto', 'sector' or (xmin, xmax, ymin, ymax), got {extent!r}")
        self.extent_option = extent
        self.max_range = float(max_range)
        self.box_size = float(box_size)
        self.trail_s = float(trail_s)
        self.arrow_s = float(arrow_s)
        self.segment_colours = segment_colours
        if orientation not in ("auto", "up", "right"):
            raise ValueError(f"orientation is 'auto', 'up' or 'right', got {orientation!r}")
        self.orientation = orientation
        self.forward_up = False
        self.zone = None if zone is None else np.asarray(zone, float).reshape(-1, 2)
        self.line = None if line is None else np.asarray(line, float).reshape(2, 2)
        self.show_detections = show_detections
        self.extent: tuple[float, float, float, float] | None = None
        self.frames = 0
        self._t0: int | None = None
        self._trails: dict[int, deque] = {}
        self._seg_palette = np.array([_rgba(c) for c in SEGMENT_COLOURS])
        self._grey = _rgba(GREY_SEGMENT)
        self._detected = _rgba(DETECTED_COLOUR)
        self._track_rgba = np.array([_rgba(c) for c in TRACK_COLOURS])
        self.blit = figure is None  # our own Agg canvas: draw the static background once, then blit
        self._background = None
        self._build(size, dpi, title, figure)
        self._dynamic = [self._scan_pts, self._zone_line, self._count_line, self._seg_pts, self._trail, self._dets,
                         self._boxes, self._arrows, self._sensor]
        self._dynamic = [a for a in self._dynamic if a is not None]
        self._fig_dynamic = [self._count_text, self._zone_text, self._info_text]
        for a in self._dynamic + self._fig_dynamic:
            a.set_animated(self.blit)

    # -- construction (once)
    def _build(self, size: tuple[int, int], dpi: int, title: str | None, figure: Any) -> None:
        from matplotlib.collections import LineCollection

        if figure is None:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            figure = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
            FigureCanvasAgg(figure)
        self.fig = figure
        ax = self.ax = figure.add_axes((0.085, 0.085, 0.895, 0.79))  # the top 12 % hold the counts
        ax.grid(alpha=0.3, lw=0.6)
        ax.tick_params(labelsize=7, length=2, pad=1)
        self._scan_pts = ax.plot([], [], ls="none", marker="o", ms=1.4, mew=0, color=SCAN_COLOUR, zorder=1)[0]
        self._seg_pts = ax.scatter(np.zeros(0), np.zeros(0), s=5, linewidths=0, zorder=2)
        self._trail = LineCollection([], linewidths=1.6, zorder=3, capstyle="round")
        ax.add_collection(self._trail)
        self._boxes = LineCollection([], linewidths=2.0, zorder=5)
        ax.add_collection(self._boxes)
        self._arrows = LineCollection([], linewidths=1.4, zorder=6)
        ax.add_collection(self._arrows)
        self._dets = ax.plot([], [], ls="none", marker="+", ms=7, mew=1.2, color="#222222", zorder=4)[0]
        self._sensor = ax.plot([0], [0], marker="^", ms=9, color="#333333", ls="none", zorder=7)[0]
        self._zone_line = self._count_line = None
        if self.zone is not None:
            self._zone_line = ax.plot([], [], "-", color="#555555", lw=1.0, alpha=0.7, zorder=1.5)[0]
        if self.line is not None:
            self._count_line = ax.plot([], [], "--", color="#555555", lw=1.4, alpha=0.8, zorder=1.5)[0]
        # the counts and the info line live above the map, where they never hide a person
        self._count_text = figure.text(0.012, 0.985, "", va="top", ha="left", fontsize=15, fontweight="bold")
        self._zone_text = figure.text(0.012, 0.925, "", va="top", ha="left", fontsize=8, color="#333333")
        figure.text(0.988, 0.98, title or "", va="top", ha="right", fontsize=8, color="#333333")
        self._info_text = figure.text(0.988, 0.925, "", va="top", ha="right", fontsize=7.5, color="#555555",
                                      family="monospace")
        self._labels: list[Any] = []

    def _label(self, k: int):
        while len(self._labels) <= k:
            self._labels.append(self.ax.text(0, 0, "", fontsize=9, fontweight="bold", va="bottom", ha="left", zorder=8,
                                             clip_on=True, bbox={"boxstyle": "square,pad=0.12", "fc": "white",
                                                                 "ec": "none", "alpha": 0.75}, animated=self.blit))
        return self._labels[k]

    def _set_extent(self, scan: LaserScan, static: bool) -> None:
        opt = self.extent_option
        if opt == "sector" or (opt is None and not static):
            ext = sector_extent(scan, self.max_range)
        elif isinstance(opt, str) or opt is None:
            ext = data_extent(scan, self.max_range)
        else:
            ext = tuple(float(v) for v in opt)
            if len(ext) != 4 or not (ext[0] < ext[1] and ext[2] < ext[3]):
                raise ValueError(f"extent must be (xmin, xmax, ymin, ymax) with min < max, got {opt!r}")
        if self.orientation == "auto":
            self.forward_up = (ext[1] - ext[0]) < (ext[3] - ext[2])
        else:
            self.forward_up = self.orientation == "up"
        # display coordinates: (x, y) with forward right, (y, x) with forward up (y axis inverted: left is left)
        h0, h1, v0, v1 = (ext[2], ext[3], ext[0], ext[1]) if self.forward_up else ext
        bbox = self.ax.get_position()
        w_px, h_px = bbox.width * self.fig.get_figwidth(), bbox.height * self.fig.get_figheight()
        want = w_px / h_px  # metres across per metre up, for equal scales
        if (h1 - h0) / (v1 - v0) < want:
            pad = ((v1 - v0) * want - (h1 - h0)) / 2
            h0, h1 = h0 - pad, h1 + pad
        else:
            pad = ((h1 - h0) / want - (v1 - v0)) / 2
            v0, v1 = v0 - pad, v1 + pad
        self.extent = ext
        if self.forward_up:
            self.ax.set_xlim(h1, h0)
            self.ax.set_xlabel("y (m, scan frame: left ←)", fontsize=8, labelpad=1)
            self.ax.set_ylabel("x (m, forward)", fontsize=8, labelpad=1)
            self._sensor.set_marker("^")
        else:
            self.ax.set_xlim(h0, h1)
            self.ax.set_xlabel("x (m, scan frame: forward →)", fontsize=8, labelpad=1)
            self.ax.set_ylabel("y (m, left)", fontsize=8, labelpad=1)
            self._sensor.set_marker(">")
        self.ax.set_ylim(v0, v1)

    def _d(self, pts: np.ndarray) -> np.ndarray:
        """Scan-frame points ``(..., 2)`` in display coordinates."""
        return pts[..., ::-1] if self.forward_up else pts

    # -- per frame
    def update(self, item: ViewFrame | tuple) -> None:
        """Take in one frame (time order): update the trails and every artist's data. Draws nothing."""
        vf = as_view_frame(item, self.frames)
        scan, seg, fr = vf.scan, vf.segments, vf.frame
        if self.extent is None:
            self._set_extent(scan, vf.pose is None)
        if self._t0 is None:
            self._t0 = fr.stamp_ns
        pose = vf.pose
        pts = scan.points()
        pts = self._d(pts)
        self._scan_pts.set_data(pts[:, 0], pts[:, 1])

        confirmed_fixed = [t for t in fr.tracks if t.is_confirmed]
        confirmed = [t for t in fr.tracks_scan if t.is_confirmed]
        self._update_trails(fr.stamp_ns, confirmed_fixed)
        self._update_segments(seg, fr, confirmed)
        self._update_tracks(confirmed)
        self._update_trail_artist(fr.stamp_ns, pose)
        if self.show_detections and len(fr.detections):
            dd = self._d(fr.detections[:, :2])
            self._dets.set_data(dd[:, 0], dd[:, 1])
        else:
            self._dets.set_data([], [])
        if self.zone is not None:
            z = self._d(_to_scan(np.vstack((self.zone, self.zone[:1])), pose))
            self._zone_line.set_data(z[:, 0], z[:, 1])
        if self.line is not None:
            ln = self._d(_to_scan(self.line, pose))
            self._count_line.set_data(ln[:, 0], ln[:, 1])
        self._update_text(vf)
        self.frames += 1

    def _update_segments(self, seg: Segments, fr: TrackFrame, confirmed: list) -> None:
        n = len(seg)
        if n == 0:
            self._seg_pts.set_offsets(np.zeros((0, 2)))
            return
        cen = seg.centroids()
        if self.segment_colours == "bearing":
            key = np.floor((np.arctan2(cen[:, 1], cen[:, 0]) + np.pi) / BEARING_BIN).astype(np.int64)
            colours = self._seg_palette[key % len(self._seg_palette)]
        elif self.segment_colours == "index":
            colours = self._seg_palette[np.arange(n) % len(self._seg_palette)]
        else:
            colours = np.repeat(self._grey[None], n, axis=0)
        sizes = np.full(n, 4.0)
        found = np.vstack((fr.detections[:, :2], fr.legs[:, :2])) if len(fr.legs) else fr.detections[:, :2]
        if len(found):
            d = np.linalg.norm(cen[:, None, :] - found[None, :, :], axis=-1)
            hit = np.flatnonzero(d.min(axis=1) < 1e-3)
            if len(hit):
                colours[hit] = self._detected
                sizes[hit] = 14.0
                if confirmed:
                    tp = np.array([t.position for t in confirmed])
                    dt = np.linalg.norm(cen[hit, None, :] - tp[None], axis=-1)
                    near = dt.argmin(axis=1)
                    ok = dt[np.arange(len(hit)), near] < self.box_size
                    ids = np.array([confirmed[j].id for j in near[ok]], dtype=np.int64)
                    colours[hit[ok]] = self._track_rgba[ids % len(self._track_rgba)]
        sz = seg.sizes
        self._seg_pts.set_offsets(self._d(seg.points))
        self._seg_pts.set_facecolors(np.repeat(colours, sz, axis=0))
        self._seg_pts.set_sizes(np.repeat(sizes, sz))

    def _update_tracks(self, confirmed: list) -> None:
        h = self.box_size / 2
        square = np.array([[-h, -h], [h, -h], [h, h], [-h, h], [-h, -h]])
        boxes, arrows, colours, styles = [], [], [], []
        for k, t in enumerate(confirmed):
            c = t.position
            coasting = t.status == TrackStatus.COASTING
            rgba = self._track_rgba[t.id % len(self._track_rgba)].copy()
            rgba[3] = 0.6 if coasting else 1.0
            boxes.append(self._d(square + c))
            colours.append(rgba)
            styles.append((0, (3, 2)) if coasting else "solid")
            v = t.velocity * self.arrow_s
            L = float(np.hypot(*v))
            if L > 0.04:
                u = v / L
                hl = min(0.15, 0.5 * L)
                tip = c + v
                left = tip - hl * (np.array([[0.906, -0.423], [0.423, 0.906]]) @ u)
                right = tip - hl * (np.array([[0.906, 0.423], [-0.423, 0.906]]) @ u)
                arrows.append(self._d(np.array([c, tip, left, tip, right])))
            else:
                arrows.append(np.zeros((0, 2)))
            lab = self._label(k)
            corner = (c[0] + h + 0.03, c[1] + h) if self.forward_up else (c[0] - h, c[1] + h + 0.03)
            lab.set_position(tuple(self._d(np.array(corner))))
            lab.set_text(str(t.id))
            lab.set_color(rgba[:3])
            lab.set_visible(True)
        for lab in self._labels[len(confirmed):]:
            lab.set_visible(False)
        self._boxes.set_segments(boxes)
        self._boxes.set_colors(colours if colours else np.zeros((0, 4)))
        self._boxes.set_linestyles(styles if styles else "solid")
        self._arrows.set_segments(arrows)
        self._arrows.set_colors(colours if colours else np.zeros((0, 4)))

    def _update_trails(self, stamp_ns: int, confirmed_fixed: list) -> None:
        for t in confirmed_fixed:
            self._trails.setdefault(t.id, deque()).append((stamp_ns, t.x, t.y))
        horizon = stamp_ns - int(self.trail_s * 1e9)
        for tid in list(self._trails):
            q = self._trails[tid]
            while q and (q[0][0] < horizon or q[0][0] > stamp_ns):  # old, or from before a time jump
                q.popleft()
            if not q:
                del self._trails[tid]

    def _update_trail_artist(self, stamp_ns: int, pose: np.ndarray | None) -> None:
        segs, cols = [], []
        for tid, q in self._trails.items():
            if len(q) < 2:
                continue
            arr = np.array(q, dtype=np.float64)
            xy = self._d(_to_scan(arr[:, 1:], pose))
            age = (stamp_ns - arr[1:, 0]) * 1e-9
            alpha = np.clip(1.0 - age / max(self.trail_s, 1e-9), 0.0, 1.0) * 0.85
            segs.append(np.stack((xy[:-1], xy[1:]), axis=1))
            rgba = np.repeat(self._track_rgba[tid % len(self._track_rgba)][None], len(alpha), axis=0)
            rgba[:, 3] = alpha
            cols.append(rgba)
        if segs:
            self._trail.set_segments(list(np.concatenate(segs)))
            self._trail.set_colors(np.concatenate(cols))
        else:
            self._trail.set_segments([])

    def _update_text(self, vf: ViewFrame) -> None:
        c = vf.frame.counts
        self._count_text.set_text(f"present {c.present}    total {c.unique}")
        extra = []
        if self.zone is not None:
            extra.append(f"zone: {c.in_zone} in it, {c.zone_entries} entries, {c.zone_exits} exits")
        if self.line is not None:
            extra.append(f"line: {c.line_forward} →, {c.line_backward} ←")
        self._zone_text.set_text("    ".join(extra))
        t = (vf.frame.stamp_ns - (self._t0 or vf.frame.stamp_ns)) * 1e-9
        self._info_text.set_text(f"t {t:6.1f} s  scan {vf.index:5d}  {len(vf.segments):3d} segments  "
                                 f"{len(vf.frame.detections):2d} detected")

    # -- output
    def render(self) -> np.ndarray:
        """Draw the frame and return its pixels ``(H, W, 4)`` uint8 RGBA (a view into the canvas: copy to keep).

        On its own Agg canvas the view draws the static parts (axes, grid, ticks, title)
        once and then only the moving artists over a copy of them (blitting), about
        4× faster than a full redraw; on a given figure it redraws everything.
        """
        canvas = self.fig.canvas
        if not self.blit:
            canvas.draw()
            return np.asarray(canvas.buffer_rgba())
        if self._background is None:
            canvas.draw()  # the animated artists are left out
            self._background = canvas.copy_from_bbox(self.fig.bbox)
        else:
            canvas.restore_region(self._background)
        for a in sorted(self._dynamic + [t for t in self._labels if t.get_visible()], key=lambda a: a.get_zorder()):
            self.ax.draw_artist(a)
        for a in self._fig_dynamic:
            self.fig.draw_artist(a)
        return np.asarray(canvas.buffer_rgba())

    def save_png(self, path: str | Path) -> Path:
        """Write the current frame as a PNG at ``path`` (the pixels of :meth:`render`); returns the path."""
        from PIL import Image

        path = Path(path)
        Image.fromarray(np.ascontiguousarray(self.render()[..., :3])).save(path)
        return path

    def to_pixels(self, points: np.ndarray) -> np.ndarray:
        """Scan-frame points ``(N, 2)`` (m) as pixel ``(column, row)`` of :meth:`render`'s image (row 0 at the top)."""
        disp = self.ax.transData.transform(self._d(np.asarray(points, float).reshape(-1, 2)))
        return np.column_stack((disp[:, 0], self.size[1] - disp[:, 1]))

    @property
    def size(self) -> tuple[int, int]:
        """Frame size in pixels ``(width, height)``."""
        w, h = self.fig.canvas.get_width_height()
        return int(w), int(h)


# ----------------------------------------------------------------------------- writers


class GifStream:
    """Write an animated GIF one frame at a time (nothing but the previous frame kept in memory).

    Each frame is the rectangle that changed since the previous frame, quantised to its
    own 256-colour palette (no dithering: flat map colours stay flat) and placed over it
    (disposal "do not dispose"). Frame delays are whole centiseconds, spread so the clip
    keeps ``fps`` on average.
    """

    def __init__(self, path: str | Path, fps: float, loop: int = 0) -> None:
        if not fps > 0:
            raise ValueError(f"fps must be > 0, got {fps}")
        self.path = Path(path)
        self.fps = float(fps)
        self.loop = loop
        self.frames = 0
        self._fp = open(self.path, "wb")  # noqa: SIM115 — closed in close()
        self._prev: np.ndarray | None = None
        self._cs = 0  # centiseconds written

    def add(self, rgb: np.ndarray) -> None:
        """Append one frame ``(H, W, 3|4)`` uint8 (alpha ignored)."""
        from PIL import GifImagePlugin, Image

        rgb = np.ascontiguousarray(rgb[..., :3])
        if self._prev is None:
            h, w = rgb.shape[:2]
            head = b"GIF89a" + w.to_bytes(2, "little") + h.to_bytes(2, "little") + b"\x00\x00\x00"
            head += b"!\xff\x0bNETSCAPE2.0\x03\x01" + int(self.loop).to_bytes(2, "little") + b"\x00"
            self._fp.write(head)
            y0, y1, x0, x1 = 0, h, 0, w
        else:
            if rgb.shape != self._prev.shape:
                raise ValueError(f"GIF frames must keep their size: {self._prev.shape[:2]} then {rgb.shape[:2]}")
            diff = np.any(rgb != self._prev, axis=2)
            rows, cols = np.flatnonzero(diff.any(axis=1)), np.flatnonzero(diff.any(axis=0))
            if len(rows):
                y0, y1, x0, x1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
            else:
                y0, y1, x0, x1 = 0, 1, 0, 1
        im = Image.fromarray(rgb[y0:y1, x0:x1]).quantize(256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
        cs = round((self.frames + 1) * 100 / self.fps) - self._cs
        cs = max(cs, 2)  # viewers treat delays under 2 cs as 10 cs
        self._cs += cs
        for chunk in GifImagePlugin.getdata(im, (int(x0), int(y0)), duration=cs * 10, disposal=1, include_color_table=True):
            self._fp.write(chunk)
        self._prev = rgb.copy()
        self.frames += 1

    def close(self) -> None:
        """Finish the file (a GIF with no frame is removed: it would not be valid)."""
        if self._fp.closed:
            return
        self._fp.write(b";")
        self._fp.close()
        if self.frames == 0:
            self.path.unlink(missing_ok=True)


class _GifSink:
    def __init__(self, view: TrackView, path: Path, fps: float) -> None:
        self.view, self.gif = view, GifStream(path, fps)

    def add(self) -> None:
        self.gif.add(self.view.render())

    def close(self) -> None:
        self.gif.close()


class _Mp4Sink:
    """H.264 MP4 through the ffmpeg binary of imageio-ffmpeg, fed the rendered pixels frame by frame.

    (Not matplotlib's ``FFMpegWriter``: its ``grab_frame`` redraws the whole figure with
    ``savefig``, which would undo the blitting; this is the same ffmpeg, fed the pixels.)
    """

    def __init__(self, view: TrackView, path: Path, fps: float) -> None:
        self.view, self.path, self.fps, self.gen = view, path, fps, None

    def add(self) -> None:
        pixels = self.view.render()
        pixels = np.ascontiguousarray(pixels[: pixels.shape[0] // 2 * 2, : pixels.shape[1] // 2 * 2])  # yuv420p: even
        if self.gen is None:  # start ffmpeg at the first frame: no frame, no (invalid) file
            import imageio_ffmpeg

            h, w = pixels.shape[:2]
            self.gen = imageio_ffmpeg.write_frames(
                str(self.path), (w, h), pix_fmt_in="rgba", fps=self.fps, codec="libx264", quality=None,
                macro_block_size=2, ffmpeg_log_level="error",
                output_params=["-crf", "23", "-preset", "veryfast", "-movflags", "+faststart"])
            self.gen.send(None)
        self.gen.send(pixels)

    def close(self) -> None:
        if self.gen is not None:
            self.gen.close()


class _PngSink:
    """A still of the last frame (trails of the frames before it included)."""

    def __init__(self, view: TrackView, path: Path, fps: float) -> None:
        self.view, self.path, self.any = view, path, False

    def add(self) -> None:
        self.any = True

    def close(self) -> None:
        if self.any:
            self.view.save_png(self.path)


_SINKS = {".gif": _GifSink, ".mp4": _Mp4Sink, ".png": _PngSink}


def _check_out(out: str | Path) -> Path:
    out = Path(out)
    if out.suffix.lower() not in _SINKS:
        raise InputError(f"cannot write a {out.suffix or 'suffix-less'} file: the view is written as "
                         f"{', '.join(FORMATS)} (animated GIF, H.264 MP4, or a still of the last frame)", path=out)
    if not out.parent.exists():
        raise InputError("the output's folder does not exist", path=out)
    return out


def has_display() -> bool:
    """True when a window can be opened (``DISPLAY`` or ``WAYLAND_DISPLAY`` is set)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _live_figure(size: tuple[int, int], dpi: int):
    """A pyplot figure in a window (an interactive backend, interactive mode on), or an InputError."""
    if not has_display():
        raise InputError("no display for a live view (DISPLAY and WAYLAND_DISPLAY are unset): "
                         "write the view to a file instead, e.g. --out view.gif or view.mp4")
    import matplotlib
    import matplotlib.pyplot as plt

    interactive = ("QtAgg", "TkAgg", "GTK4Agg", "GTK3Agg", "WXAgg", "MacOSX")
    current = matplotlib.get_backend()
    candidates = ([current] if current.lower() in {b.lower() for b in interactive} else []) + list(interactive)
    for name in candidates:
        try:
            plt.switch_backend(name)
            fig = plt.figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
        except Exception:  # noqa: BLE001 — toolkit missing or no connection to the display: try the next
            continue
        plt.ion()
        fig.show()
        return fig
    raise InputError("could not open a window (no usable Qt, Tk, GTK or wx matplotlib backend on this display): "
                     "write the view to a file instead, e.g. --out view.gif")


class _LiveSink:
    def __init__(self, view: TrackView, fps: float) -> None:
        self.view, self.period, self.next = view, 1.0 / fps, time.perf_counter()
        self.closed = False

    def add(self) -> None:
        import matplotlib.pyplot as plt

        if not plt.fignum_exists(self.view.fig.number):
            self.closed = True
            return
        self.view.fig.canvas.draw_idle()
        self.next += self.period
        plt.pause(max(0.001, self.next - time.perf_counter()))

    def close(self) -> None:
        import matplotlib.pyplot as plt

        plt.ioff()
        if plt.fignum_exists(self.view.fig.number):
            plt.show()  # keep the last frame up until the window is closed


# ----------------------------------------------------------------------------- entry points


def render_view(
    frames: Iterable[ViewFrame | tuple],
    out: str | Path | None = None,
    *,
    fps: float = 10.0,
    every: int = 1,
    max_frames: int | None = None,
    live: bool = False,
    progress: bool = False,
    progress_total: int | None = None,
    **view_options: Any,
) -> dict:
    """Draw ``frames`` (ViewFrames or ``(scan, segments, TrackFrame[, pose])`` tuples) to ``out`` and/or a window.

    ``out`` ends in ``.gif`` (animated, streamed), ``.mp4`` (H.264 via the ffmpeg of
    imageio-ffmpeg) or ``.png`` (a still of the last frame drawn); anything else is an
    :class:`~pomona.errors.InputError`. ``every`` draws every k-th frame, ``max_frames``
    stops after that many drawn frames (the iterable is not consumed further), ``fps`` is
    the clip's (and the live window's) frame rate. ``live`` opens a window (needs a
    display). ``view_options`` go to :class:`TrackView`. Frames are drawn one at a time;
    none is kept. Returns ``{"frames", "out", "seconds", "fps", "size"}`` (``fps``: frames
    drawn and written per second of wall time).
    """
    if out is None and not live:
        raise InputError("nothing to do: give an output file (.gif, .mp4, .png) or live=True")
    if int(every) < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    if max_frames is not None and int(max_frames) < 1:
        raise ValueError(f"max_frames must be >= 1 or None, got {max_frames}")
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    out = None if out is None else _check_out(out)
    size = tuple(view_options.pop("size", (640, 480)))
    dpi = int(view_options.pop("dpi", 100))
    figure = _live_figure(size, dpi) if live else None
    view = TrackView(size=size, dpi=dpi, figure=figure, **view_options)
    sinks: list = []
    n, t0 = 0, time.perf_counter()
    try:
        if out is not None:
            sinks.append(_SINKS[out.suffix.lower()](view, out, fps))
        if live:
            sinks.append(_LiveSink(view, fps))
        total = progress_total if max_frames is None else min(max_frames, progress_total or max_frames)
        from pomona.tracking.run import ProgressBar

        with ProgressBar(progress, total, "rendering") as tick:
            for k, item in enumerate(frames):
                if k % every:
                    continue
                view.update(as_view_frame(item, k))
                for s in sinks:
                    s.add()
                n += 1
                tick()
                if (max_frames is not None and n >= max_frames) or (live and sinks[-1].closed):
                    break
    finally:
        for s in sinks:
            s.close()
    dt = time.perf_counter() - t0
    if n == 0:
        if out is not None:
            out.unlink(missing_ok=True)
        raise InputError("no frames to draw (an empty recording, or every scan skipped)", path=out)
    return {"frames": n, "out": None if out is None else str(out), "seconds": round(dt, 3),
            "fps": round(n / dt, 1) if dt > 0 else None, "size": view.size}


def recording_frames(
    path: str | Path,
    tracker: PeopleTracker,
    *,
    scan_topic: str | None = None,
    odom_topic: str | None = None,
    fixed_frame: str | None = None,
    every: int = 1,
    stats: dict | None = None,
) -> Iterator[ViewFrame]:
    """The :class:`ViewFrame` of every ``every``-th scan of the recording at ``path``, lazily.

    The tracker sees *every* scan (tracking does not depend on ``every``); segments are
    computed only for the frames yielded. Poses as in
    :func:`~pomona.tracking.run.track_recording`: from ``odom_topic`` (nav_msgs/Odometry)
    or the TF frame ``fixed_frame``, else a static sensor; a scan without a pose is
    skipped and counted. ``stats``, when given, is filled as the frames go:
    ``scans`` (tracked), ``no_pose``, ``topic``, ``frame``.
    """
    from pomona.io.reader import open_recording
    from pomona.tracking.run import only_scan_topic, scan_poses

    every = int(every)
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    stats = {} if stats is None else stats
    with open_recording(path) as rec:
        topic = scan_topic or only_scan_topic(rec, path)
        poses, frame_name = scan_poses(rec, path, topic, odom_topic, fixed_frame)
        stats.update(topic=topic, frame=frame_name, scans=0, no_pose=0, total=rec.topics[topic].count)
        for index, scan in enumerate(rec.scans(topic)):
            pose = None
            if poses is not None:
                pose = poses.at(scan.stamp_ns)
                if pose is None:
                    stats["no_pose"] += 1
                    continue
            frame = tracker.update(scan, pose)
            stats["scans"] += 1
            if (stats["scans"] - 1) % every:
                continue
            _, seg = tracker.detector.preprocessed_segments(scan)
            yield ViewFrame(scan, seg, frame, pose, index)


def view_recording(
    path: str | Path,
    tracker: PeopleTracker,
    out: str | Path | None = None,
    *,
    scan_topic: str | None = None,
    odom_topic: str | None = None,
    fixed_frame: str | None = None,
    fps: float = 10.0,
    every: int = 1,
    max_frames: int | None = None,
    live: bool = False,
    progress: bool = True,
    **view_options: Any,
) -> dict:
    """Track the recording at ``path`` with ``tracker`` and draw it to ``out`` (.gif/.mp4/.png) and/or live.

    The command line's ``pomona people view`` in one call. ``every``: draw every k-th
    scan (all are tracked); ``max_frames``: stop after that many drawn frames (the rest
    of the recording is not read); ``view_options`` go to :class:`TrackView`
    (``extent``, ``max_range``, ``size``, ``trail_s``, ``box_size``, ``segment_colours``,
    ``title``; the tracker's counting zone and line are drawn by default). Returns the
    render summary of :func:`render_view` plus ``scans``, ``no_pose``, ``topic``,
    ``frame`` and the final ``counts``.
    """
    import dataclasses

    if out is None and not live:
        raise InputError("nothing to do: give an output file (.gif, .mp4, .png) or a live view")
    if out is not None:
        _check_out(out)
    view_options.setdefault("zone", tracker.counter.zone)
    view_options.setdefault("line", tracker.counter.line)
    name = tracker.detector.model.metadata.get("name")
    view_options.setdefault("title", f"{Path(path).name}" + (f"  ·  model {name}" if name else ""))
    stats: dict = {}
    frames = recording_frames(path, tracker, scan_topic=scan_topic, odom_topic=odom_topic, fixed_frame=fixed_frame,
                              every=every, stats=stats)
    total = _scan_count(path, scan_topic)
    try:
        summary = render_view(frames, out, fps=fps, max_frames=max_frames, live=live, progress=progress,
                              progress_total=None if total is None else -(-total // int(every)), **view_options)
    finally:
        frames.close()  # stopped at max_frames: close the recording now
    summary.update({k: stats.get(k) for k in ("scans", "no_pose", "topic", "frame")})
    summary["counts"] = dataclasses.asdict(tracker.counter.snapshot)
    return summary


def _scan_count(path: str | Path, scan_topic: str | None) -> int | None:
    """How many scans the recording has on the scan topic (for the progress bar), or None."""
    try:
        from pomona.io.reader import open_recording

        with open_recording(path) as rec:
            topic = scan_topic or rec.topics_of_type("sensor_msgs/msg/LaserScan")[0]
            return int(rec.topics[rec.resolve_topic(topic)].count)
    except Exception:  # noqa: BLE001 — only for the progress bar; recording_frames reports real errors
        return None


def render_frame_png(frame: ViewFrame | tuple, path: str | Path, history: Iterable[ViewFrame | tuple] = (),
                     **view_options: Any) -> Path:
    """A still PNG of ``frame`` at ``path``; ``history`` (earlier frames, in order) gives it trails."""
    view = TrackView(**view_options)
    for k, item in enumerate(history):
        view.update(as_view_frame(item, k))
    view.update(frame)
    return view.save_png(path)
