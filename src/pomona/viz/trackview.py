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

Modules: :mod:`~pomona.viz.view_frames` (what a frame holds, frames of a recording),
:mod:`~pomona.viz.view_render` (:class:`TrackView`, colours, extents),
:mod:`~pomona.viz.view_writers` (GIF, MP4, PNG, live window); this module composes them.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pomona.errors import InputError
from pomona.viz.view_frames import ViewFrame, as_view_frame, make_view_frame, recording_frames
from pomona.viz.view_render import (
    DETECTED_COLOUR, SEGMENT_COLOURS, TRACK_COLOURS, TrackView, data_extent, sector_extent, track_colour,
)
from pomona.viz.view_writers import FORMATS, SINKS, GifStream, LiveSink, check_out, has_display, live_figure

if TYPE_CHECKING:
    from pomona.tracking.pipeline import PeopleTracker

__all__ = [
    "DETECTED_COLOUR", "FORMATS", "SEGMENT_COLOURS", "TRACK_COLOURS", "GifStream", "TrackView", "ViewFrame",
    "as_view_frame", "data_extent", "has_display", "make_view_frame", "recording_frames", "render_frame_png",
    "render_view", "sector_extent", "track_colour", "view_recording",
]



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
    out = None if out is None else check_out(out)
    size = tuple(view_options.pop("size", (640, 480)))
    dpi = int(view_options.pop("dpi", 100))
    figure = live_figure(size, dpi) if live else None
    view = TrackView(size=size, dpi=dpi, figure=figure, **view_options)
    sinks: list = []
    n, t0 = 0, time.perf_counter()
    try:
        if out is not None:
            sinks.append(SINKS[out.suffix.lower()](view, out, fps))
        if live:
            sinks.append(LiveSink(view, fps))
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
        check_out(out)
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
