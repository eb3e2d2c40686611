"""The MCAP scene of a navigation-line run, for Foxglove (seed 004 Figs. 17–19).

==================  ==============================  ==========================================
topic               type                            content (frame ``laser_mount`` = O3d, at the frame's stamp)
==================  ==============================  ==========================================
``/rows/cloud``     sensor_msgs/msg/PointCloud2     the assembled, motion-compensated cloud
``/rows/ground``    sensor_msgs/msg/PointCloud2     the points Patchwork++ called ground
``/rows/trunks``    sensor_msgs/msg/PointCloud2     trunk points: RANSAC inliers of both rows
``/rows/lines``     visualization_msgs/MarkerArray  left row, right row (green), navigation line (red)
``/rows/navline``   nav_msgs/msg/Path               the navigation line from x = 0 to 10 m
==================  ==============================  ==========================================
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pomona.io import to_ros
from pomona.io.typestore import get_typestore
from pomona.io.writer import BagWriter
from pomona.types import Pose3D

TOPICS = {
    "/rows/cloud": "sensor_msgs/msg/PointCloud2",
    "/rows/ground": "sensor_msgs/msg/PointCloud2",
    "/rows/trunks": "sensor_msgs/msg/PointCloud2",
    "/rows/lines": "visualization_msgs/msg/MarkerArray",
    "/rows/navline": "nav_msgs/msg/Path",
}


def _line_marker(types, header, ns: str, mid: int, line, rgba, x0: float = -5.0, x1: float = 12.0, z: float = 0.0):
    M = types["visualization_msgs/msg/Marker"]
    P, V, C = types["geometry_msgs/msg/Point"], types["geometry_msgs/msg/Vector3"], types["std_msgs/msg/ColorRGBA"]
    pts = [P(x=x, y=line.k * x + line.b, z=z) for x in (x0, x1)]
    return M(header=header, ns=ns, id=mid, type=4, action=0, pose=to_ros.pose_msg(Pose3D()), scale=V(x=0.05, y=0.0, z=0.0),
             color=C(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]),
             lifetime=types["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False, points=pts,
             colors=[], texture_resource="", texture=types["sensor_msgs/msg/CompressedImage"](
                 header=header, format="", data=np.zeros(0, np.uint8)), uv_coordinates=[], text="", mesh_resource="",
             mesh_file=types["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
             mesh_use_embedded_materials=False)


def write_frame_messages(writer, result, frame_id: str = "laser_mount") -> None:
    """The messages of one :class:`~pomona.rows.navline.FrameResult` (seed 004 Figs. 17–19) on ``writer``.

    ``writer`` has the :class:`~pomona.io.writer.BagWriter` interface (``write(topic,
    stamp_ns, msg)``): the MCAP of :class:`NavlineMcap` or the live node
    (:mod:`pomona.ros.navline`). The clouds go out when the result kept them
    (``keep_clouds``); ``/rows/lines`` every frame; ``/rows/navline`` when there is a line.
    """
    types = get_typestore().types
    st, fid = result.stamp_ns, frame_id
    c = result.clouds
    if "cloud" in c:
        writer.write("/rows/cloud", st, to_ros.pointcloud2_msg(st, fid, c["cloud"]))
        writer.write("/rows/ground", st, to_ros.pointcloud2_msg(st, fid, c["ground"]))
        trunks = np.vstack([c.get("left_trunk", np.zeros((0, 3))), c.get("right_trunk", np.zeros((0, 3)))])
        writer.write("/rows/trunks", st, to_ros.pointcloud2_msg(st, fid, trunks))
    header = to_ros.header_msg(st, fid)
    markers = []
    for mid, (name, line, rgba) in enumerate((("left", result.left, (0.1, 0.9, 0.2, 1.0)),
                                              ("right", result.right, (0.1, 0.9, 0.2, 1.0)),
                                              ("navline", result.line, (1.0, 0.1, 0.1, 1.0)))):
        if line is not None:
            markers.append(_line_marker(types, header, name, mid, line, rgba))
    writer.write("/rows/lines", st, types["visualization_msgs/msg/MarkerArray"](markers=markers))
    if result.line is not None:
        poses = [types["geometry_msgs/msg/PoseStamped"](header=header, pose=to_ros.pose_msg(
            Pose3D(np.array([x, result.line.k * x + result.line.b, 0.0])))) for x in (0.0, 10.0)]
        writer.write("/rows/navline", st, types["nav_msgs/msg/Path"](header=header, poses=poses))


class NavlineMcap:
    """Writes one frame's scene per :meth:`write` call into an MCAP (see the module's topic table)."""

    def __init__(self, path: str | Path, *, frame_id: str = "laser_mount", overwrite: bool = False) -> None:
        self.frame_id = frame_id
        self.bag = BagWriter(path, overwrite=overwrite).open()
        for topic, kind in TOPICS.items():
            self.bag.add_topic(topic, kind)

    def write(self, result) -> None:
        """Write the clouds (kept with ``keep_clouds``) and lines of one :class:`~pomona.rows.navline.FrameResult`."""
        write_frame_messages(self.bag, result, self.frame_id)

    def close(self) -> Path:
        """Finish the file."""
        return self.bag.close()

    def abort(self) -> None:
        """Drop the file (an error happened before anything useful was written)."""
        self.bag.abort()
