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
    frame, heading along the velocity) and ``/people/markers``; the MCAP output and the live
    view build them here, once; the ROS 2 node (:mod:`pomona.ros.people`) writes the same
    content as CDR bytes directly (:mod:`pomona.tracking.messages_cdr`, tested equal).
    ``with_scan=False`` leaves out ``/scan`` (the node does not publish its input again).
    """
    from pomona.io import to_ros
    from pomona.io.typestore import get_typestore

    types = get_typestore().types
    stamp = max(int(frame.stamp_ns), 0)
    header = to_ros.header_msg(stamp, frame.frame_id)
    if with_scan:
        sink.write("/scan", stamp, to_ros.laserscan_msg(scan))
    sink.write("/people/detections", stamp, _pose_array(types, header, detection_rows(frame)))
    sink.write("/people/tracks", stamp, _pose_array(types, header, track_rows(tracks)))
    sink.write("/people/markers", stamp, _markers(types, header, marker_specs(tracks, frame)))


def detection_rows(frame: TrackFrame) -> list[tuple[float, ...]]:
    """Pose rows ``x, y, z, qx, qy, qz, qw`` of this scan's detections (scan frame, no heading)."""
    return [(float(x), float(y), 0.0, 0.0, 0.0, 0.0, 1.0) for x, y, _ in frame.detections]


def track_rows(tracks) -> list[tuple[float, ...]]:
    """Pose rows ``x, y, z, qx, qy, qz, qw`` of ``tracks``: position, heading along the velocity."""
    out = []
    for t in tracks:
        yaw = float(np.arctan2(t.vy, t.vx))
        q = np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
        q = q / float(np.linalg.norm(q))  # as Pose3D normalises it
        out.append((float(t.x), float(t.y), 0.0, *map(float, q)))
    return out


def track_poses(tracks) -> list:
    """Pose messages of ``tracks``: position, heading along the velocity."""
    return _poses(track_rows(tracks))


def _poses(rows) -> list:
    from pomona.io.typestore import get_typestore

    types = get_typestore().types
    Pose, Point, Quat = (types["geometry_msgs/msg/Pose"], types["geometry_msgs/msg/Point"],
                         types["geometry_msgs/msg/Quaternion"])
    return [Pose(position=Point(x=r[0], y=r[1], z=r[2]), orientation=Quat(x=r[3], y=r[4], z=r[5], w=r[6])) for r in rows]


def _pose_array(types, header, rows):
    return types["geometry_msgs/msg/PoseArray"](header=header, poses=_poses(rows))


#: one marker's content: namespace, id, type, position, quaternion, scale, colour (r, g, b, a), text, line points
MarkerSpec = tuple[str, int, int, tuple, tuple, tuple, tuple, str, tuple]
MARKER_LIFETIME_NS = 300_000_000
_IDENTITY = (0.0, 0.0, 0.0, 1.0)


def marker_specs(tracks, frame: TrackFrame) -> list[MarkerSpec]:
    """Per track a cylinder (type 3), its id (text, 9) and a velocity arrow (0, two points); one text with the counts."""
    out: list[MarkerSpec] = []
    for t in tracks:
        rgb = tuple(float(c) for c in _colour(t.id))
        x, y = float(t.x), float(t.y)
        out.append(("tracks", t.id, 3, (x, y, 0.5), _IDENTITY, (0.5, 0.5, 1.0), (*rgb, 0.6), "", ()))
        out.append(("ids", t.id, 9, (x, y, 1.2), _IDENTITY, (0.0, 0.0, 0.3), (1.0, 1.0, 1.0, 1.0), f"{t.id}", ()))
        out.append(("velocity", t.id, 0, (0.0, 0.0, 0.0), _IDENTITY, (0.05, 0.1, 0.1), (*rgb, 1.0), "",
                    ((x, y, 0.5), (x + float(t.vx), y + float(t.vy), 0.5))))
    c = frame.counts
    out.append(("counts", 0, 9, (0.0, 0.0, 2.0), _IDENTITY, (0.0, 0.0, 0.4), (1.0, 1.0, 0.2, 1.0),
                f"present {c.present}  unique {c.unique}", ()))
    return out


def _markers(types, header, specs: list[MarkerSpec]):
    """MarkerArray of :func:`marker_specs` as rosbags messages."""
    M = types["visualization_msgs/msg/Marker"]
    Point, Vec, Color = types["geometry_msgs/msg/Point"], types["geometry_msgs/msg/Vector3"], types["std_msgs/msg/ColorRGBA"]
    Pose, Quat = types["geometry_msgs/msg/Pose"], types["geometry_msgs/msg/Quaternion"]
    life = types["builtin_interfaces/msg/Duration"](sec=0, nanosec=MARKER_LIFETIME_NS)
    out = []
    for ns, mid, kind, pos, quat, scale, color, text, points in specs:
        out.append(M(header=header, ns=ns, id=mid, type=kind, action=0,
                     pose=Pose(position=Point(x=pos[0], y=pos[1], z=pos[2]),
                               orientation=Quat(x=quat[0], y=quat[1], z=quat[2], w=quat[3])),
                     scale=Vec(x=scale[0], y=scale[1], z=scale[2]),
                     color=Color(r=color[0], g=color[1], b=color[2], a=color[3]), lifetime=life, frame_locked=False,
                     points=[Point(x=p[0], y=p[1], z=p[2]) for p in points], colors=[], texture_resource="",
                     texture=types["sensor_msgs/msg/CompressedImage"](header=header, format="", data=np.zeros(0, np.uint8)),
                     uv_coordinates=[], text=text, mesh_resource="",
                     mesh_file=types["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
                     mesh_use_embedded_materials=False))
    return types["visualization_msgs/msg/MarkerArray"](markers=out)


def _colour(i: int) -> tuple[float, float, float]:
    """A stable colour per id (golden-ratio hue steps)."""
    import colorsys

    return colorsys.hsv_to_rgb((i * 0.618034) % 1.0, 0.75, 0.95)
