"""Small ROS 2 scene messages shared by the front ends (live view, MCAP export, ROS nodes).

Each builder returns a rosbags message object of the shared typestore
(:func:`pomona.io.typestore.get_typestore`), ready for
``BagWriter.write`` / ``FoxgloveSink.write``:

=====================  ===================================  ==============================================
builder                type                                 content
=====================  ===================================  ==============================================
:func:`trunk_markers`  visualization_msgs/msg/MarkerArray   DELETEALL, then one brown cylinder per trunk
:func:`target_point`   geometry_msgs/msg/PointStamped       the followed person at (x, y, 0)
:func:`state_string`   std_msgs/msg/String                  a state name (e.g. the supervisor's)
:func:`segment_markers` visualization_msgs/msg/MarkerArray  the detector's segments (clusters), coloured
=====================  ===================================  ==============================================

Markers follow ``visualization_msgs/Marker`` (type 3 CYLINDER, 8 POINTS; action 0 ADD,
3 DELETEALL); ``lifetime`` 0 means "until replaced", so a new array replaces the
previous one through its leading DELETEALL.
"""

from __future__ import annotations

import colorsys
from collections.abc import Sequence

import numpy as np

from pomona.io import to_ros
from pomona.io.typestore import get_typestore
from pomona.types import Pose3D

CYLINDER, POINTS, ADD, DELETEALL = 3, 8, 0, 3


def _types():
    return get_typestore().types


def _marker(header, ns: str, mid: int, kind: int, *, action: int = ADD, pose: Pose3D | None = None,
            scale=(1.0, 1.0, 1.0), rgba=(1.0, 1.0, 1.0, 1.0), points=(), colors=(), lifetime_ns: int = 0):
    """One ``visualization_msgs/Marker`` with every field of the Jazzy definition filled."""
    t = _types()
    sec, nsec = divmod(int(lifetime_ns), 1_000_000_000)
    return t["visualization_msgs/msg/Marker"](
        header=header, ns=ns, id=int(mid), type=int(kind), action=int(action), pose=to_ros.pose_msg(pose or Pose3D()),
        scale=t["geometry_msgs/msg/Vector3"](x=float(scale[0]), y=float(scale[1]), z=float(scale[2])),
        color=t["std_msgs/msg/ColorRGBA"](r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3])),
        lifetime=t["builtin_interfaces/msg/Duration"](sec=sec, nanosec=nsec), frame_locked=False,
        points=list(points), colors=list(colors), texture_resource="",
        texture=t["sensor_msgs/msg/CompressedImage"](header=header, format="", data=np.zeros(0, np.uint8)),
        uv_coordinates=[], text="", mesh_resource="",
        mesh_file=t["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
        mesh_use_embedded_materials=False)


def trunk_markers(stamp_ns: int, frame_id: str, xy: np.ndarray, *, diameter: float = 0.15,
                  height: float = 1.0) -> object:
    """``visualization_msgs/MarkerArray``: a DELETEALL, then a cylinder per trunk centre in ``xy``.

    ``xy`` is ``(N, 2)`` (or wider; columns 0 and 1 are used) trunk positions in
    ``frame_id`` (m). Cylinder ``i`` (namespace ``trunks``, id ``i``) stands on z = 0,
    ``diameter`` wide and ``height`` tall.
    """
    xy = np.asarray(xy, dtype=float)
    if xy.size == 0:
        xy = np.zeros((0, 2))
    if xy.ndim != 2 or xy.shape[1] < 2:
        raise ValueError(f"trunk positions must be (N, 2), got shape {xy.shape}")
    header = to_ros.header_msg(stamp_ns, frame_id)
    out = [_marker(header, "trunks", 0, CYLINDER, action=DELETEALL)]
    for i, (x, y) in enumerate(xy[:, :2]):
        out.append(_marker(header, "trunks", i, CYLINDER, pose=Pose3D(np.array([x, y, height / 2])),
                           scale=(diameter, diameter, height), rgba=(0.55, 0.35, 0.15, 0.9)))
    return _types()["visualization_msgs/msg/MarkerArray"](markers=out)


def target_point(stamp_ns: int, frame_id: str, x: float, y: float) -> object:
    """``geometry_msgs/PointStamped`` at ``(x, y, 0)`` in ``frame_id`` (the followed person)."""
    return _types()["geometry_msgs/msg/PointStamped"](header=to_ros.header_msg(stamp_ns, frame_id),
                                                     point=to_ros.point_msg([float(x), float(y), 0.0]))


def state_string(text: str) -> object:
    """``std_msgs/String`` holding ``text``."""
    return _types()["std_msgs/msg/String"](data=str(text))


def id_colour(i: int) -> tuple[float, float, float]:
    """A stable RGB colour per integer id (golden-ratio hue steps)."""
    return colorsys.hsv_to_rgb((i * 0.618034) % 1.0, 0.75, 0.95)


def segment_markers(stamp_ns: int, frame_id: str, points: np.ndarray, starts: np.ndarray,
                    person: Sequence[bool] | None = None, *, point_size: float = 0.04) -> object:
    """``visualization_msgs/MarkerArray``: a DELETEALL, then one POINTS marker per segment.

    ``points`` is ``(N, 2)`` in ``frame_id`` and segment ``k`` is
    ``points[starts[k]:starts[k + 1]]``, as :class:`pomona.types.Segments` stores them.
    Segment ``k`` gets id ``k`` in namespace ``clusters`` and a stable colour; with
    ``person`` (one flag per segment), segments called people are drawn twice as large.
    """
    t = _types()
    pts = np.asarray(points, float).reshape(-1, 2)
    starts = np.asarray(starts, np.int64).reshape(-1)
    if starts.size and (starts[0] != 0 or np.any(np.diff(starts) <= 0) or starts[-1] >= pts.shape[0]):
        raise ValueError("segment starts must begin at 0, increase strictly and stay below the point count")
    header = to_ros.header_msg(stamp_ns, frame_id)
    P = t["geometry_msgs/msg/Point"]
    out = [_marker(header, "clusters", 0, POINTS, action=DELETEALL)]
    stops = np.append(starts[1:], pts.shape[0])
    for k, (s, e) in enumerate(zip(starts, stops)):
        big = person is not None and k < len(person) and bool(person[k])
        size = point_size * (2.0 if big else 1.0)
        seg = [P(x=float(x), y=float(y), z=0.0) for x, y in pts[s:e]]
        out.append(_marker(header, "clusters", k, POINTS, scale=(size, size, 0.0), rgba=(*id_colour(k), 1.0), points=seg))
    return t["visualization_msgs/msg/MarkerArray"](markers=out)
