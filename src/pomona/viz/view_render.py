"""Drawing one frame of the seed-002 display: :class:`TrackView` and its colours and extents.

See :mod:`pomona.viz.trackview` for what is drawn and why; this module holds the
matplotlib renderer (artists created once, data updated per frame, static parts
blitted) and the view-extent helpers.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pomona.tracking.frames import to_scan_frame
from pomona.tracking.track import TrackStatus
from pomona.types import LaserScan, Segments
from pomona.viz.view_frames import ViewFrame, as_view_frame

if TYPE_CHECKING:
    from pomona.tracking.pipeline import TrackFrame

#: Box colours by track id (``TRACK_COLOURS[id % 8]``): matplotlib's tab10 without red and grey.
TRACK_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf")
#: Pale colours cycled over the segment index for segments that are not people (seed 002 Fig. 12).
SEGMENT_COLOURS = ("#aec7e8", "#ffbb78", "#98df8a", "#c5b0d5", "#c49c94", "#f7b6d2", "#dbdb8d", "#9edae5")
SCAN_COLOUR = "#c8c8c8"  # every valid end point
GREY_SEGMENT = "#9a9a9a"  # segments with segment_colours="grey"
BEARING_BIN = np.radians(6.0)  # segment_colours="bearing": one colour per 6° of the centroid's bearing
DETECTED_COLOUR = "#d62728"  # a detected segment with no confirmed track near it (topdown's person red)


def track_colour(track_id: int) -> str:
    """The box colour of track ``track_id`` (hex), stable across frames and clips."""
    return TRACK_COLOURS[int(track_id) % len(TRACK_COLOURS)]



def _rgba(colour: str, alpha: float = 1.0) -> np.ndarray:
    from matplotlib.colors import to_rgba

    r, g, b, _ = to_rgba(colour)
    return np.array([r, g, b, alpha])


def _to_scan(points: np.ndarray, pose: np.ndarray | None) -> np.ndarray:
    """Fixed-frame points ``(N, 2)`` in the scan frame whose pose is ``pose`` (identity for None)."""
    if pose is None or len(points) == 0:
        return points
    return to_scan_frame(points, pose)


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
