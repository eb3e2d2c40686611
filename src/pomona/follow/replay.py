"""Run the following stack offline over a recording (no control is sent): the target and state per scan.

Each scan goes to :meth:`Follower.on_scan <pomona.follow.follower.Follower.on_scan>`
with its own stamp as the receive time, after a :meth:`~pomona.follow.follower.Follower.tick`
at that time, so a gap of more than 200 ms between scans in the recording shows up
as the fail-safe state, as it would on the robot. Poses come from ``odom_topic`` or
``fixed_frame`` as for tracking (:func:`pomona.tracking.run.scan_poses`); without
them the sensor is taken as static. The CSV has one row per scan:
``stamp_ns,x,y,state`` — the locked target in the scan frame (empty when there is
none) and the supervisor state.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from pathlib import Path

from pomona.follow.follower import Follower, FollowStep
from pomona.types import LaserScan

CSV_HEADER = ("stamp_ns", "x", "y", "state")


def replay_recording(path: str | Path, follower: Follower, sink: Callable[[LaserScan, FollowStep], None], *,
                     scan_topic: str | None = None, odom_topic: str | None = None, fixed_frame: str | None = None,
                     progress: bool = True) -> dict:
    """Run ``follower`` over every scan of ``path``, calling ``sink(scan, step)``; return a summary.

    Scans without a pose (outside the odometry's span) are skipped and counted. When
    reading fails part way, the steps already made have reached ``sink``.
    """
    from pomona.io.reader import open_recording
    from pomona.tracking.run import ProgressBar, only_scan_topic, scan_poses

    states: dict[str, int] = {}
    n = no_pose = 0
    with open_recording(path) as rec:
        topic = scan_topic or only_scan_topic(rec, path)
        poses, frame = scan_poses(rec, path, topic, odom_topic, fixed_frame)
        with ProgressBar(progress, rec.topics[topic].count, f"following on {topic}") as tick:
            for scan in rec.scans(topic):
                pose = None if poses is None else poses.at(scan.stamp_ns)
                if poses is not None and pose is None:
                    no_pose += 1
                    tick()
                    continue
                follower.tick(scan.stamp_ns)
                step = follower.on_scan(scan, pose, scan.stamp_ns)
                states[step.state.value] = states.get(step.state.value, 0) + 1
                n += 1
                sink(scan, step)
                tick()
    return {"scans": n, "topic": topic, "frame": frame, "no_pose": no_pose, "states": states,
            "transitions": len(follower.supervisor.transitions)}


class TargetCsv:
    """Writes ``stamp_ns,x,y,state`` rows (x, y empty without a target); a context manager.

    The file is created with the first row, so a recording that cannot be read leaves no empty CSV
    behind, and one that breaks part way keeps the rows written before.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.rows = 0
        self._f = None

    def __enter__(self) -> TargetCsv:
        return self

    def write(self, scan: LaserScan, step: FollowStep) -> None:
        """One row for ``step``."""
        if self._f is None:
            self._f = open(self.path, "w", newline="")
            self._w = csv.writer(self._f)
            self._w.writerow(CSV_HEADER)
        xy = ("", "") if step.target_xy is None else (f"{step.target_xy[0]:.4f}", f"{step.target_xy[1]:.4f}")
        self._w.writerow((step.stamp_ns, *xy, step.state.value))
        self.rows += 1

    def __exit__(self, *exc) -> None:
        if self._f is not None:
            self._f.close()
