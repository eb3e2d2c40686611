"""What the seed-002 display draws per scan: :class:`ViewFrame`, and the frames of a recording."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pomona.types import LaserScan, Segments

if TYPE_CHECKING:
    from pomona.tracking.pipeline import PeopleTracker, TrackFrame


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
