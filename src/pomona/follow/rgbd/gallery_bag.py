"""A gallery from a recording: the workers' views picked out of a bag's colour and depth topics (seed 001 §2.2.3).

Seed 001 photographs every worker from four directions before work. On a robot that
is simplest done by recording the camera while each worker turns in front of it, and
listing the views afterwards in a CSV (header ``person,stamp_ns,x,y,w,h``: the
worker's id, the colour frame's header stamp, and the worker's box in pixels).
:func:`build_gallery_from_recording` reads the colour topic (``rgb8``/``bgr8``) and,
when given, the depth topic aligned to it (``32FC1`` metres or ``16UC1`` millimetres,
the RealSense convention), takes the colour frame nearest each listed stamp (within
``tolerance_ns``) and the depth frame nearest that, and embeds the box.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from pomona.errors import InputError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.gallery import MIN_VIEWS, Gallery
from pomona.follow.rgbd.pairing import depth_metres, rgb_array

VIEW_HEADER = ("person", "stamp_ns", "x", "y", "w", "h")


def read_views(path: str | Path) -> list[tuple[str, int, Box]]:
    """The views of a CSV with header ``person,stamp_ns,x,y,w,h`` (InputError naming the file and row)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("views file not found", path=path)
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or tuple(c.strip() for c in rows[0]) != VIEW_HEADER:
        raise InputError(f"the header must be {','.join(VIEW_HEADER)}", path=path)
    out = []
    for i, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        try:
            person, stamp, x, y, w, h = (c.strip() for c in row)
            out.append((person, int(stamp), Box(float(x), float(y), float(w), float(h))))
        except (ValueError, InputError) as exc:
            raise InputError(f"row {i}: {exc}", path=path) from None
    if not out:
        raise InputError("lists no view", path=path)
    return out


def _nearest(stamps: np.ndarray, t: int) -> int:
    k = int(np.searchsorted(stamps, t))
    cands = [j for j in (k - 1, k) if 0 <= j < stamps.size]
    return min(cands, key=lambda j: abs(int(stamps[j]) - t))


def build_gallery_from_recording(recording: str | Path, views: str | Path, embedder, color_topic: str,
                                 depth_topic: str | None = None, tolerance_ns: int = 50_000_000,
                                 min_views: int = MIN_VIEWS) -> Gallery:
    """Embed the listed views of ``recording`` into a new gallery (see the module docstring)."""
    from pomona.io.images import image_from_msg
    from pomona.io.reader import open_recording

    wanted = read_views(views)
    with open_recording(recording) as rec:
        for topic in (color_topic, depth_topic):
            if topic is not None and topic not in rec.topics:
                raise InputError(f"has no topic {topic} (it has {', '.join(sorted(rec.topics))})", path=recording)
        colour = [image_from_msg(m.msg) for m in rec.messages(color_topic)]
        depth = [image_from_msg(m.msg) for m in rec.messages(depth_topic)] if depth_topic else []
    if not colour:
        raise InputError(f"{color_topic} holds no image", path=recording)
    c_stamps = np.array([im.stamp_ns for im in colour], np.int64)
    order = np.argsort(c_stamps)
    c_stamps, colour = c_stamps[order], [colour[i] for i in order]
    d_stamps = np.array(sorted(im.stamp_ns for im in depth), np.int64)
    depth = sorted(depth, key=lambda im: im.stamp_ns)
    gallery = Gallery.for_embedder(embedder)
    for person, stamp, box in wanted:
        k = _nearest(c_stamps, stamp)
        if abs(int(c_stamps[k]) - stamp) > tolerance_ns:
            raise InputError(f"no colour frame within {tolerance_ns * 1e-6:.0f} ms of {stamp} (view of {person!r})",
                             path=recording)
        rgb = rgb_array(colour[k])
        d = None
        if depth:
            j = _nearest(d_stamps, int(c_stamps[k]))
            if abs(int(d_stamps[j]) - int(c_stamps[k])) <= tolerance_ns:
                d = depth_metres(depth[j])
                if d.shape != rgb.shape[:2]:
                    raise InputError(f"depth {d.shape} is not aligned to colour {rgb.shape[:2]}", path=recording)
        if box.clip(rgb.shape[1], rgb.shape[0]) is None:
            raise InputError(f"the box {box} of {person!r} at {stamp} lies outside the image", path=views)
        gallery.add(person, embedder.embed(rgb, d, box))
    gallery.warn_short(min_views)
    return gallery
