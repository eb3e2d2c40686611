"""Track the people of a whole recording: scans in, one callback per scan out, with a progress bar.

Poses for a moving robot come from ``--odom-topic`` (nav_msgs/Odometry) or
``--fixed-frame`` (TF); with neither, the sensor is taken to be static. A scan with
no pose (outside the odometry's time span) is skipped and counted, never tracked in
the wrong frame.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

from pomona.people.stream import STREAM_CHUNK
from pomona.tracking.pipeline import PeopleTracker, TrackFrame
from pomona.types import LaserScan


def track_recording(path: str | Path, tracker: PeopleTracker, sink: Callable[[LaserScan, TrackFrame], None], *,
                    scan_topic: str | None = None, odom_topic: str | None = None, fixed_frame: str | None = None,
                    progress: bool = True, chunk: int = STREAM_CHUNK) -> dict:
    """Run ``tracker`` over every scan of ``path``, calling ``sink(scan, frame)``; return a summary.

    Scans are detected ``chunk`` at a time (:meth:`PeopleTracker.update_many
    <pomona.tracking.pipeline.PeopleTracker.update_many>`: the frames of scan-by-scan
    updates, faster); ``chunk=1`` is the live path. When reading fails part way (a
    damaged bag), the scans read before the damage are tracked and passed to ``sink``
    before the error is raised.
    """
    from pomona.io.reader import open_recording

    with open_recording(path) as rec:
        topic = scan_topic or only_scan_topic(rec, path)
        poses, frame = scan_poses(rec, path, topic, odom_topic, fixed_frame)
        n = no_pose = 0
        total = rec.topics[topic].count
        step = max(int(chunk), 1)
        with ProgressBar(progress, total, f"tracking {topic}") as tick:
            scans, at = [], []

            def flush() -> None:
                frames = tracker.update_many(scans, at) if step > 1 else [tracker.update(scans[0], at[0])]
                for scan, tf in zip(scans, frames):
                    sink(scan, tf)
                    tick()
                scans.clear()
                at.clear()

            try:
                for scan in rec.scans(topic):
                    pose = None
                    if poses is not None:
                        pose = poses.at(scan.stamp_ns)
                        if pose is None:
                            no_pose += 1
                            tick()
                            continue
                    scans.append(scan)
                    at.append(pose)
                    n += 1
                    if len(scans) >= step:
                        flush()
            finally:
                if scans:
                    flush()
    return {"scans": n, "topic": topic, "frame": frame, "no_pose": no_pose,
            "counts": dataclasses.asdict(tracker.counter.snapshot), "dwell_s": tracker.counter.dwell_s(),
            "stats": dataclasses.asdict(tracker.tracker.stats)}


def scan_poses(rec, path, topic: str, odom_topic: str | None, fixed_frame: str | None):
    """The scan frame's poses (a :class:`~pomona.tracking.poses.PoseSeries`, or None: static) and a label of the frame."""
    import numpy as np

    from pomona.errors import InputError

    if not (odom_topic or fixed_frame):
        frame_poses(rec, "", odom_topic, fixed_frame, lambda: np.zeros(0))  # the "not both" check
        return None, "scan frame (static sensor)"
    first = next(iter(rec.scans(topic)), None)
    if first is None:
        raise InputError("no scans", path=path, topic=topic)
    poses = frame_poses(rec, first.frame_id, odom_topic, fixed_frame,
                        lambda: np.array([s.stamp_ns for s in rec.scans(topic)]))
    return poses, f"fixed frame {poses.fixed_frame}"


def frame_poses(rec, frame: str, odom_topic: str | None, fixed_frame: str | None, stamps_ns):
    """``frame``'s poses from an Odometry topic (with the child → ``frame`` mount from TF) or from TF in
    ``fixed_frame`` at ``stamps_ns()`` (a callable: only read when needed); None when neither is given."""
    from pomona.errors import InputError
    from pomona.tracking.poses import odometry_poses, tf_poses

    if odom_topic and fixed_frame:
        raise InputError("give --odom-topic or --fixed-frame, not both")
    if odom_topic:
        return odometry_poses(rec, odom_topic, frame)
    if fixed_frame:
        return tf_poses(rec, fixed_frame, frame, stamps_ns())
    return None


def only_scan_topic(rec, path) -> str:
    """The recording's one LaserScan topic (an :class:`~pomona.errors.InputError` naming them when there are several)."""
    from pomona.errors import InputError

    topics = rec.topics_of_type("sensor_msgs/msg/LaserScan")
    if len(topics) != 1:
        raise InputError(f"{len(topics)} LaserScan topics ({', '.join(topics) or 'none'}): choose one with --scan-topic", path=path)
    return topics[0]


class ProgressBar:
    """A transient rich progress bar on a terminal (stderr), nothing otherwise; ``with`` gives a tick function."""

    def __init__(self, enabled: bool, total: int | None, label: str) -> None:
        import sys

        self.bar = None
        if enabled and sys.stderr.isatty():
            from rich.progress import Progress

            self.bar = Progress(transient=True)
            self.task = self.bar.add_task(label, total=total)

    def __enter__(self):
        if self.bar is None:
            return lambda: None
        self.bar.__enter__()
        return lambda: self.bar.advance(self.task)

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.__exit__(*exc)
