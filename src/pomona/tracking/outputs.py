"""Tracking results as files other tools read, written scan by scan.

* tracks CSV, header ``stamp_ns,track_id,x,y``: one row per confirmed track per
  scan, ``stamp_ns`` the LaserScan's header stamp, x, y (m) in that scan's frame;
  with ``extended`` also ``vx,vy,status,x_fixed,y_fixed`` after them.
* counts CSV, header ``stamp_ns,present,unique,in_zone,zone_entries,zone_exits,line_forward,line_backward,unique_raw``
  (``unique``: people, stitched; ``unique_raw``: distinct confirmed track ids).
* MCAP (ROS 2, Foxglove): ``/scan``, ``/people/detections`` (PoseArray, scan frame),
  ``/people/tracks`` (PoseArray, scan frame, heading = velocity direction) and
  ``/people/markers`` (MarkerArray: a cylinder, an id label and a velocity arrow per
  track, and the counts as a text marker).

Files are flushed as they go: an interrupted run keeps every scan written so far
(the MCAP is finalised on close, also on an exception).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from pomona.tracking.pipeline import TrackFrame
from pomona.types import LaserScan

TRACK_HEADER = ("stamp_ns", "track_id", "x", "y")
EXTENDED = ("vx", "vy", "status", "x_fixed", "y_fixed")
COUNT_HEADER = ("stamp_ns", "present", "unique", "in_zone", "zone_entries", "zone_exits", "line_forward", "line_backward",
                "unique_raw")


class TrackOutputs:
    """Open output files (any may be None) and write one :class:`TrackFrame` at a time; a context manager."""

    def __init__(self, tracks_csv: Path | None = None, counts_csv: Path | None = None, mcap: Path | None = None,
                 extended: bool = False) -> None:
        self.extended = extended
        self._files, self._bag = [], None
        self._tracks = self._csv(tracks_csv, TRACK_HEADER + (EXTENDED if extended else ()))
        self._counts = self._csv(counts_csv, COUNT_HEADER)
        if mcap is not None:
            from pomona.io.writer import BagWriter

            self._bag = BagWriter(mcap, overwrite=True)
            self._bag.__enter__()
            for topic, kind in TOPICS.items():
                self._bag.add_topic(topic, kind)
        self.rows = 0

    def _csv(self, path: Path | None, header: tuple[str, ...]):
        if path is None:
            return None
        fh = open(path, "w", newline="")
        self._files.append(fh)
        w = csv.writer(fh)
        w.writerow(header)
        return w

    def write(self, scan: LaserScan, frame: TrackFrame) -> None:
        """Write one scan's results."""
        confirmed = [(t, f) for t, f in zip(frame.tracks_scan, frame.tracks) if t.is_confirmed]
        if self._tracks is not None:
            for t, f in confirmed:
                row = [frame.stamp_ns, t.id, f"{t.x:.4f}", f"{t.y:.4f}"]
                if self.extended:
                    row += [f"{t.vx:.4f}", f"{t.vy:.4f}", t.status.label, f"{f.x:.4f}", f"{f.y:.4f}"]
                self._tracks.writerow(row)
                self.rows += 1
        if self._counts is not None:
            c = frame.counts
            self._counts.writerow([frame.stamp_ns, c.present, c.unique, c.in_zone, c.zone_entries, c.zone_exits,
                                   c.line_forward, c.line_backward, c.unique_raw])
        if self._bag is not None:
            self._write_bag(scan, frame, [t for t, _ in confirmed])

    def _write_bag(self, scan: LaserScan, frame: TrackFrame, tracks) -> None:
        write_track_messages(self._bag, scan, frame, tracks)

    def close(self) -> None:
        """Flush and close every file."""
        for fh in self._files:
            fh.close()
        self._files = []
        if self._bag is not None:
            self._bag.__exit__(None, None, None)
            self._bag = None

    def __enter__(self) -> TrackOutputs:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


TOPICS = {"/scan": "sensor_msgs/msg/LaserScan", "/people/detections": "geometry_msgs/msg/PoseArray",
          "/people/tracks": "geometry_msgs/msg/PoseArray", "/people/markers": "visualization_msgs/msg/MarkerArray"}


def write_track_messages(sink, scan: LaserScan, frame: TrackFrame, tracks, *, with_scan: bool = True) -> None:
    """Write one scan's messages to ``sink`` (a :class:`~pomona.io.writer.BagWriter` or anything with its ``write``).

    ``/scan``, ``/people/detections``, ``/people/tracks`` (the confirmed ``tracks``, scan
    frame, heading along the velocity) and ``/people/markers``; the MCAP output, the
    ROS 2 node (:mod:`pomona.ros.people`) and the live view build them here, once.
    ``with_scan=False`` leaves out ``/scan`` (the node does not publish its input again).
    """
    from pomona.io import to_ros
    from pomona.io.typestore import get_typestore
    from pomona.types import Pose3D

    types = get_typestore().types
    stamp = max(int(frame.stamp_ns), 0)
    header = to_ros.header_msg(stamp, frame.frame_id)
    if with_scan:
        sink.write("/scan", stamp, to_ros.laserscan_msg(scan))
    det_poses = [to_ros.pose_msg(Pose3D(np.array([x, y, 0.0]))) for x, y, _ in frame.detections]
    sink.write("/people/detections", stamp, types["geometry_msgs/msg/PoseArray"](header=header, poses=det_poses))
    sink.write("/people/tracks", stamp, types["geometry_msgs/msg/PoseArray"](header=header, poses=track_poses(tracks)))
    sink.write("/people/markers", stamp, _markers(types, header, tracks, frame))


def track_poses(tracks) -> list:
    """Pose messages of ``tracks``: position, heading along the velocity."""
    from pomona.io import to_ros
    from pomona.types import Pose3D

    out = []
    for t in tracks:
        yaw = float(np.arctan2(t.vy, t.vx))
        q = np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
        out.append(to_ros.pose_msg(Pose3D(np.array([t.x, t.y, 0.0]), q)))
    return out


def _markers(types, header, tracks, frame: TrackFrame):
    """MarkerArray: per track a cylinder, its id and a velocity arrow; one text with the counts."""
    M = types["visualization_msgs/msg/Marker"]
    Point, Vec, Color = types["geometry_msgs/msg/Point"], types["geometry_msgs/msg/Vector3"], types["std_msgs/msg/ColorRGBA"]
    from pomona.io import to_ros
    from pomona.types import Pose3D

    Duration = types["builtin_interfaces/msg/Duration"]
    life = Duration(sec=0, nanosec=300_000_000)

    def marker(ns, mid, kind, pose, scale, color, text="", points=()):
        return M(header=header, ns=ns, id=mid, type=kind, action=0, pose=to_ros.pose_msg(pose), scale=Vec(x=scale[0], y=scale[1], z=scale[2]),
                 color=Color(r=color[0], g=color[1], b=color[2], a=color[3]), lifetime=life, frame_locked=False,
                 points=list(points), colors=[], texture_resource="", texture=types["sensor_msgs/msg/CompressedImage"](
                     header=header, format="", data=np.zeros(0, np.uint8)),
                 uv_coordinates=[], text=text, mesh_resource="", mesh_file=types["visualization_msgs/msg/MeshFile"](
                     filename="", data=np.zeros(0, np.uint8)), mesh_use_embedded_materials=False)

    out = []
    for t in tracks:
        rgb = _colour(t.id)
        out.append(marker("tracks", t.id, 3, Pose3D(np.array([t.x, t.y, 0.5])), (0.5, 0.5, 1.0), (*rgb, 0.6)))
        out.append(marker("ids", t.id, 9, Pose3D(np.array([t.x, t.y, 1.2])), (0.0, 0.0, 0.3), (1.0, 1.0, 1.0, 1.0), f"{t.id}"))
        tip = Point(x=t.x + t.vx, y=t.y + t.vy, z=0.5)
        out.append(marker("velocity", t.id, 0, Pose3D(), (0.05, 0.1, 0.1), (*rgb, 1.0),
                          points=(Point(x=t.x, y=t.y, z=0.5), tip)))
    c = frame.counts
    out.append(marker("counts", 0, 9, Pose3D(np.array([0.0, 0.0, 2.0])), (0.0, 0.0, 0.4), (1.0, 1.0, 0.2, 1.0),
                      f"present {c.present}  unique {c.unique}"))
    return types["visualization_msgs/msg/MarkerArray"](markers=out)


def _colour(i: int) -> tuple[float, float, float]:
    """A stable colour per id (golden-ratio hue steps)."""
    import colorsys

    return colorsys.hsv_to_rgb((i * 0.618034) % 1.0, 0.75, 0.95)
