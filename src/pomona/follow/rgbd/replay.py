"""Run the RGB-D following stack offline over a recording (no control is sent): the target and state per frame.

The camera path's counterpart of :mod:`pomona.follow.replay` (seed 001 §2.2–§3.2 on a
recording of a robot's RealSense): the colour and aligned depth topics are paired into
frames (:class:`~pomona.follow.rgbd.pairing.FramePairer`), the camera model comes from
the colour topic's ``CameraInfo`` and its mount from TF (``base_link`` → the info's
``header.frame_id``) or is given, and each frame goes to
:meth:`RgbdFollower.on_frame <pomona.follow.rgbd.follower.RgbdFollower.on_frame>` with
its own stamp as the receive time, after a :meth:`~pomona.follow.rgbd.follower.RgbdFollower.tick`
at that time — so a gap of more than 200 ms between frames shows as the fail-safe state,
as on the robot. ``base_link``'s pose comes from ``odom_topic`` (nav_msgs/Odometry) or
``fixed_frame`` (TF) at each frame's stamp; without either the robot is taken as static.

The lock starts on ``init_box`` in the first frame (seed 001 annotates it by hand) or,
without one, on the nearest person the detector finds 1–3 m ahead (``lock.acquire``).
Rows are those of :class:`~pomona.follow.replay.TargetCsv` (``stamp_ns,x,y,state``),
the target in ``base_link``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pomona.errors import InputError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.camera import CameraModel
from pomona.follow.rgbd.frame import RgbdFrame
from pomona.follow.rgbd.pairing import FramePairer, depth_metres, rgb_array

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
#: topic endings tried in order when a topic is not named (RealSense ROS 2 driver names first)
COLOUR_ENDINGS = ("color/image_raw", "color/image_rect_raw", "color/image_raw/compressed")
DEPTH_ENDINGS = ("aligned_depth_to_color/image_raw", "depth/image_raw", "depth/image_rect_raw")


@dataclass(frozen=True)
class RgbdTopics:
    """The recording's colour, aligned depth and colour CameraInfo topics."""

    colour: str
    depth: str
    info: str


def _pick(rec, named: str | None, types: tuple[str, ...], endings: tuple[str, ...], what: str, option: str) -> str:
    if named:
        return rec.resolve_topic(named)
    found = rec.topics_of_type(*types)
    for ending in endings:
        hits = [t for t in found if t.endswith(ending)]
        if len(hits) == 1:
            return hits[0]
    raise InputError(f"no single {what} topic among {', '.join(found) or 'none'}: choose one with {option}", path=rec.path)


def rgbd_topics(rec, colour: str | None = None, depth: str | None = None, info: str | None = None) -> RgbdTopics:
    """The topics to read: those named, else found by the RealSense driver's names (InputError when ambiguous)."""
    c = _pick(rec, colour, IMAGE_TYPES, COLOUR_ENDINGS, "colour image", "--color-topic")
    d = _pick(rec, depth, IMAGE_TYPES, DEPTH_ENDINGS, "depth image", "--depth-topic")
    if info:
        i = rec.resolve_topic(info)
    else:
        prefix = c.split("/image")[0]
        infos = [t for t in rec.topics_of_type(CAMERA_INFO) if t.startswith(prefix)] or rec.topics_of_type(CAMERA_INFO)
        if len(infos) != 1:
            raise InputError(f"no single CameraInfo topic for {c} (found: {', '.join(infos) or 'none'}): choose one "
                             "with --info-topic", path=rec.path)
        i = infos[0]
    return RgbdTopics(c, d, i)


def camera_from_recording(rec, topics: RgbdTopics, base_frame: str = "base_link",
                          mount: tuple[float, ...] | None = None) -> CameraModel:
    """The camera of ``topics.info``'s first message; its mount from TF (``base_frame`` → the info's frame) or ``mount``.

    ``mount`` is ``(x, y, z, roll, pitch, yaw)`` of ``camera_link`` in ``base_frame`` (m, degrees).
    """
    info = next((m.msg for m in rec.messages([topics.info])), None)
    if info is None:
        raise InputError("no CameraInfo message", path=rec.path, topic=topics.info)
    if mount is not None:
        if len(mount) != 6 or not np.all(np.isfinite(mount)):
            raise InputError(f"the camera mount must be six finite numbers x, y, z, roll, pitch, yaw, got {list(mount)}")
        return CameraModel.from_camera_info(info, mount[:3], mount[3:])
    frame = str(info.header.frame_id).lstrip("/")
    try:
        m = rec.tf_buffer().lookup(base_frame, frame)
    except Exception as exc:  # noqa: BLE001 — no TF, or not linked: one clear line
        raise InputError(f"TF has no camera mount {base_frame} → {frame} ({exc}); give it with --camera-mount "
                         "x,y,z,roll,pitch,yaw", path=rec.path) from None
    return CameraModel.from_camera_info_posed(info, m.position, m.quaternion)


def iter_rgbd_frames(rec, topics: RgbdTopics, pairer: FramePairer) -> Iterator[RgbdFrame]:
    """The recording's frames, paired in log-time order by ``pairer``.

    A pair that cannot form a frame (depth not aligned to colour) is dropped with a warning, as the live node
    drops it, and counted in ``pairer.unpaired``; an image in an unknown encoding is an :class:`InputError`.
    """
    import warnings

    warned = False
    for m in rec.converted([topics.colour, topics.depth]):
        try:
            if m.topic == topics.colour:
                yield from pairer.add_colour(m.msg.stamp_ns, rgb_array(m.msg))
            else:
                yield from pairer.add_depth(m.msg.stamp_ns, depth_metres(m.msg))
        except InputError as exc:
            if "not aligned" not in str(exc):
                raise InputError(str(exc), path=rec.path, topic=m.topic, index=m.index) from None
            if not warned:
                warnings.warn(f"{rec.path}: {exc}; such frames are skipped", stacklevel=2)
                warned = True


def replay_rgbd_recording(path: str | Path, make_follower: Callable[[CameraModel], object], sink, *,
                          color_topic: str | None = None, depth_topic: str | None = None, info_topic: str | None = None,
                          odom_topic: str | None = None, fixed_frame: str | None = None, init_box: Box | None = None,
                          mount: tuple[float, ...] | None = None, tolerance_ns: int = 10_000_000,
                          progress: bool = True) -> dict:
    """Run ``make_follower(camera)`` over every frame of ``path``, calling ``sink(frame, step)``; return a summary.

    Frames without a pose (outside the odometry's span) are skipped and counted. When reading fails part way,
    the steps already made have reached ``sink``.
    """
    from pomona.io.convert import header_stamp_ns
    from pomona.io.reader import open_recording
    from pomona.tracking.run import ProgressBar, frame_poses

    states: dict[str, int] = {}
    n = no_pose = 0
    with open_recording(path) as rec:
        topics = rgbd_topics(rec, color_topic, depth_topic, info_topic)
        camera = camera_from_recording(rec, topics, mount=mount)
        poses = frame_poses(rec, "base_link", odom_topic, fixed_frame, lambda: np.array(
            [header_stamp_ns(m.msg.header) for m in rec.messages([topics.colour])], np.int64))
        if poses is None and rec.topics_of_type("nav_msgs/msg/Odometry"):
            import warnings

            warnings.warn(f"{path} has odometry ({', '.join(rec.topics_of_type('nav_msgs/msg/Odometry'))}) but "
                          "neither --odom-topic nor --fixed-frame is given: the robot is taken as static, which is "
                          "wrong for a robot that moves", stacklevel=2)
        follower = make_follower(camera)
        pairer = FramePairer(tolerance_ns)
        started = init_box is None
        with ProgressBar(progress, rec.topics[topics.colour].count, f"following on {topics.colour}") as tick:
            for frame in iter_rgbd_frames(rec, topics, pairer):
                tick()
                pose = None if poses is None else poses.at(frame.stamp_ns)
                if poses is not None and pose is None:
                    no_pose += 1
                    continue
                if not started:
                    follower.start(frame, init_box)
                    started = True
                follower.tick(frame.stamp_ns)
                rstep = follower.on_frame(frame, pose, frame.stamp_ns)
                states[rstep.step.state.value] = states.get(rstep.step.state.value, 0) + 1
                n += 1
                sink(frame, rstep.step)
    return {"frames": n, "topics": topics, "camera": camera, "frame": "static robot" if poses is None else
            f"fixed frame {poses.fixed_frame}", "no_pose": no_pose, "unpaired": pairer.unpaired + pairer.pending, "states": states,
            "transitions": len(follower.supervisor.transitions)}
