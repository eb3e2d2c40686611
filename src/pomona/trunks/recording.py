"""Reading what the trunk pipeline needs from a recording (seed 003 §3): scans, vehicle poses, lidar mount, truth.

The I/O side of :mod:`pomona.trunks.assemble`. Poses come, in this order of preference,
from ``pose_topic`` (``geometry_msgs/PoseStamped`` — a GPS/INS solution, as in the seed
§4 — or ``nav_msgs/Odometry``), from ``odom_topic``, from the recording's only Odometry
topic (of several, the only one in ``map``: a GPS/INS such as the simulator's ``/ins``), or from TF (``map`` or ``odom`` → base frame). The lidar mount (base → scan frame)
must be in TF (``/tf_static``): a vertical scan cannot be placed without it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pomona.errors import InputError
from pomona.geometry import quat_to_yaw, se3_matrix
from pomona.trunks.assemble import (
    AssembleConfig, GeoCloud, RowCloud, RowPass, drop_in_gaps, georeference, pose_faults, row_clouds, scan_points, split_rows,
)

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
ODOMETRY = "nav_msgs/msg/Odometry"


def read_poses(rec, *, pose_topic: str | None = None, odom_topic: str | None = None,
               base_frame: str = "base_link") -> tuple[np.ndarray, np.ndarray, str, str]:
    """Planar vehicle poses ``(t (M,), xyyaw (M, 3), fixed frame, base frame)`` from a recording (seed 003 §3, §4).

    Raises :class:`InputError` naming the file when the recording has no usable pose
    source. ``base_frame`` is the body frame of PoseStamped and TF poses (Odometry
    names its own ``child_frame_id``).
    """
    topic = pose_topic or odom_topic
    if topic is None:
        odoms = rec.topics_of_type(ODOMETRY)
        topic = odoms[0] if len(odoms) == 1 else _map_odometry(rec, odoms)
    if topic is not None:
        name = rec.resolve_topic(topic)
        kind = rec.msgtype(name)
        if kind == ODOMETRY:
            t, p, frame, child = [], [], "odom", base_frame
            for od in rec.odometry(name):
                t.append(od.stamp_ns)
                p.append((od.pose.position[0], od.pose.position[1], float(quat_to_yaw(od.pose.quaternion))))
                frame, child = od.frame_id or frame, od.child_frame_id or child
            if not t:
                raise InputError("no odometry messages", path=rec.path, topic=name)
            return np.array(t, np.int64), np.array(p, float), frame, child
        if kind == POSE_STAMPED:
            t, p, frame = [], [], "map"
            for m in rec.messages([name]):
                pos, q = m.msg.pose.position, m.msg.pose.orientation
                stamp = int(m.msg.header.stamp.sec) * 1_000_000_000 + int(m.msg.header.stamp.nanosec)
                t.append(stamp or m.log_time_ns)
                p.append((pos.x, pos.y, float(quat_to_yaw(np.array([q.x, q.y, q.z, q.w])))))
                frame = str(m.msg.header.frame_id).lstrip("/") or frame
            if not t:
                raise InputError("no pose messages", path=rec.path, topic=name)
            return np.array(t, np.int64), np.array(p, float), frame, base_frame
        raise InputError(f"poses must be {POSE_STAMPED} or {ODOMETRY}, not {kind}", path=rec.path, topic=name)
    if rec.topics_of_type("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"):
        buf = rec.tf_buffer()
        for fixed in ("map", "odom"):
            span = buf.time_range(base_frame)
            if fixed in buf.frames() and span is not None and buf.can_transform(fixed, base_frame, span[0]):
                edge_t = np.linspace(span[0], span[1], max(2, int((span[1] - span[0]) / 2e7))).astype(np.int64)
                poses = [buf.lookup(fixed, base_frame, int(s)) for s in edge_t]
                xyyaw = np.array([(q.position[0], q.position[1], float(quat_to_yaw(q.quaternion))) for q in poses])
                return edge_t, xyyaw, fixed, base_frame
    raise InputError("no vehicle poses: no PoseStamped/Odometry topic given, none or several Odometry topics "
                     f"({', '.join(rec.topics_of_type(ODOMETRY)) or 'none'}), and no TF map/odom → {base_frame}; "
                     "pass --pose-topic or --odom-topic", path=rec.path)


def _map_odometry(rec, topics: list[str]) -> str | None:
    """The one Odometry topic among several whose poses are in ``map`` (a GPS/INS solution, seed 003 §4), or None."""
    in_map = []
    for name in topics:
        first = next(iter(rec.odometry(name)), None)
        if first is not None and first.frame_id.lstrip("/") == "map":
            in_map.append(name)
    return in_map[0] if len(in_map) == 1 else None


def read_mount(rec, base_frame: str, scan_frame: str) -> np.ndarray:
    """The 4×4 lidar mount ``base_frame → scan_frame`` from the recording's TF (seed 003 §3: georeferencing)."""
    if not rec.topics_of_type("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"):
        raise InputError(f"no TF topics: the lidar mount {base_frame} → {scan_frame} is unknown", path=rec.path)
    try:
        m = rec.tf_buffer().lookup(base_frame, scan_frame)
    except Exception as exc:  # noqa: BLE001 — TfLookupError or a missing frame: one clear line
        raise InputError(f"TF has no lidar mount {base_frame} → {scan_frame} ({exc})", path=rec.path) from None
    return se3_matrix(m.position, m.quaternion)


def assemble_recording(path: str | Path, *, scan_topic: str | None = None, pose_topic: str | None = None,
                       odom_topic: str | None = None, base_frame: str = "base_link",
                       config: AssembleConfig | None = None) -> tuple[GeoCloud, list[RowPass], list[RowCloud]]:
    """The georeferenced cloud of a recording, its row passes and per-row clouds (seed 003 §3, Fig. 3a).

    Scans outside the pose stream's time span are dropped (never extrapolated), and so
    are the beams inside a pose gap (never interpolated across it); a pose jump splits
    the row pass (both with a :class:`~pomona.trunks.assemble.PoseStreamWarning`, see
    :mod:`pomona.trunks.assemble`). An empty result raises :class:`InputError`.
    """
    from pomona.io.reader import open_recording

    config = config or AssembleConfig()
    with open_recording(path) as rec:
        t, p, frame, base = read_poses(rec, pose_topic=pose_topic, odom_topic=odom_topic, base_frame=base_frame)
        scans = [s for s in rec.scans(scan_topic) if t[0] <= s.stamp_ns <= t[-1]]
        if not scans:
            raise InputError(f"no scans inside the poses' time span ({len(t)} poses)", path=path, topic=scan_topic)
        mount = read_mount(rec, base, scans[0].frame_id)
    return assemble_scans(scans, t, p, mount, frame, config, path=path, topic=scan_topic)


def assemble_scans(scans, t: np.ndarray, p: np.ndarray, mount: np.ndarray, frame: str,
                   config: AssembleConfig | None = None, *, path: str | Path | None = None,
                   topic: str | None = None) -> tuple[GeoCloud, list[RowPass], list[RowCloud]]:
    """Scans (inside the poses' span) + planar poses + lidar mount → cloud, row passes, row clouds (seed 003 §3, Fig. 3a).

    The array half of :func:`assemble_recording`, shared with the live node
    (:mod:`pomona.ros.trunks`); ``path``/``topic`` only name the source in errors.
    """
    config = config or AssembleConfig()
    pts = scan_points(scans)
    if pts.xy.shape[0] == 0:
        raise InputError(f"{len(scans)} scans but no valid range in any of them", path=path, topic=topic)
    pts = drop_in_gaps(pts, pose_faults(t, p, config))
    if pts.xy.shape[0] == 0:
        raise InputError(f"every lidar point of {len(scans)} scans lies in a pose gap longer than "
                         f"{config.max_pose_gap_s} s (a slow pose stream? raise assemble.max_pose_gap_s)", path=path, topic=topic)
    cloud = georeference(pts, t, p, mount, frame)
    passes = split_rows(t, p, config)
    return cloud, passes, row_clouds(cloud, passes, config)


def read_truth_trees(path: str | Path, topic: str = "/truth/world") -> np.ndarray:
    """True trunks ``(n, 4)`` rows ``[row, index, x, y]`` from a simulated run's WorldTruth (for seed 003 §4 metrics)."""
    return read_truth_geometry(path, topic)[0][:, :4]


IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"


def colour_topic(rec, topic: str | None = None) -> str | None:
    """The colour image topic for the image observation (seed 003 §3.2.2), or None when the recording has none.

    ``topic`` if given; else the only Image topic, else the only one ending ``color/image_raw``.
    """
    if topic is not None:
        return rec.resolve_topic(topic)
    names = rec.topics_of_type(IMAGE)
    if len(names) == 1:
        return names[0]
    colour = [n for n in names if n.endswith("color/image_raw")]
    return colour[0] if len(colour) == 1 else None


def read_camera(rec, image_topic: str, info_topic: str | None = None, base_frame: str = "base_link"):
    """The pinhole camera of ``image_topic`` (seed 003 §3.2.2): ``K`` and size from CameraInfo, mount from TF."""
    from pomona.trunks.image import Camera

    infos = [info_topic] if info_topic else rec.topics_of_type(CAMERA_INFO)
    if len(infos) != 1:
        prefix = image_topic.rsplit("/", 1)[0]
        infos = [n for n in infos if n.startswith(prefix)]
    if len(infos) != 1:
        raise InputError(f"no single CameraInfo topic for {image_topic} (found: {', '.join(infos) or 'none'}); "
                         "set image.info_topic", path=rec.path)
    info = next((m.msg for m in rec.messages([rec.resolve_topic(infos[0])])), None)
    if info is None:
        raise InputError("no CameraInfo message", path=rec.path, topic=infos[0])
    K = np.asarray(info.k, float).reshape(3, 3)
    if not (np.all(np.isfinite(K)) and K[0, 0] > 0 and K[1, 1] > 0):
        raise InputError(f"CameraInfo K {K.ravel().tolist()} is not a valid pinhole matrix", path=rec.path, topic=infos[0])
    frame = str(info.header.frame_id).lstrip("/")
    try:
        m = rec.tf_buffer().lookup(base_frame, frame)
    except Exception as exc:  # noqa: BLE001 — TfLookupError or missing TF: one clear line
        raise InputError(f"TF has no camera mount {base_frame} → {frame} ({exc})", path=rec.path) from None
    return Camera(K, int(info.width), int(info.height), se3_matrix(m.position, m.quaternion), frame)


def iter_frames(path: str | Path, topic: str):
    """``(stamp_ns, rgb (H, W, 3) uint8)`` of a colour Image topic, streamed (seed 003 §3.2.2 images at 5 Hz)."""
    from pomona.io.reader import open_recording

    with open_recording(path) as rec:
        for i, im in enumerate(rec.images(topic)):
            data = np.asarray(im.data)
            if data.ndim != 3 or data.shape[2] < 3:
                raise InputError(f"image is not colour ({im.encoding}, shape {data.shape})", path=path, topic=topic,
                                 index=i)
            if im.encoding.lower().startswith("bgr"):
                data = data[..., 2::-1]
            yield im.stamp_ns, data[..., :3]


def image_source(path: str | Path, classify, config=None, *, pose_topic: str | None = None,
                 odom_topic: str | None = None, base_frame: str = "base_link"):
    """An :class:`~pomona.trunks.image.ImageSource` for a recording, or None without a colour camera (seed 003 §3.2.2).

    Poses are the same as the lidar's (:func:`read_poses`), so image and cloud agree.
    """
    from pomona.io.reader import open_recording
    from pomona.trunks.image import ImageConfig, ImageSource

    config = config or ImageConfig()
    with open_recording(path) as rec:
        topic = colour_topic(rec, config.topic)
        if topic is None:
            if config.enabled:
                raise InputError("image.enabled is true but the recording has no (single) colour Image topic; "
                                 "set image.topic", path=path)
            return None
        camera = read_camera(rec, topic, config.info_topic, base_frame)
        t, p, _, _ = read_poses(rec, pose_topic=pose_topic, odom_topic=odom_topic, base_frame=base_frame)
    return ImageSource(camera, lambda: iter_frames(path, topic), t, p, classify)


def read_truth_geometry(path: str | Path, topic: str = "/truth/world") -> tuple[np.ndarray, str]:
    """True trunks ``(n, 7)`` ``[row, index, x, y, z, radius, height]`` and the scenario name (seed 003 §3.2.2 labels)."""
    from pomona.io.truth import read_world_truth

    msg = read_world_truth(path, topic)
    trees = [(t.row, t.index, t.x, t.y, t.z, t.trunk_radius, t.trunk_height) for t in msg.trees]
    return np.array(trees, float).reshape(-1, 7), str(msg.scenario)
