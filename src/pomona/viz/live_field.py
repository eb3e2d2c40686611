"""The live scenes of the orchard pipelines: navigation lines (rolling lidar, seed 004) and trunks (seed 003).

**Rows** — the scans are fed one by one to the pipeline's
:class:`~pomona.rows.frames.FrameAssembler` (prepared from the recording's encoder,
wheel and IMU streams by :func:`pomona.rows.pipeline.prepare`, as
:func:`~pomona.rows.pipeline.run_recording` does) and each assembled roll sweep to the
:class:`~pomona.rows.navline.NavLineEstimator`; a frame's scene is the one
:func:`pomona.viz.navmcap.write_frame_messages` builds for the MCAP (``/rows/cloud``, ``/rows/ground``,
``/rows/trunks``, ``/rows/lines``, ``/rows/navline``, frame ``laser_mount``), sent with the
scan that completed the sweep. ``/scan`` and the recording's ``/tf``, ``/tf_static`` pass through.

**Trunks** — seed 003 decodes a whole row at once (the HSMM of §3.2.3), so the trunks
are detected over the recording first (:func:`pomona.trunks.pipeline.detect_recording`);
the stream then replays the scans and shows each trunk (``/trunks/markers``, cylinders
of :func:`pomona.viz.scene_msgs.trunk_markers` in the pose frame, e.g. ``map``) from the
moment the vehicle passes closest to it, re-sent every second for late viewers. ``/tf``
carries the vehicle poses the pipeline used (fixed frame → base), ``/tf_static`` the
recording's static transforms (the lidar mount), so the vertical scans sweep along the row.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from pomona.types import LaserScan
from pomona.viz.live_sources import TF_TOPICS, Collect, Frame, Scene, tf_messages

TRUNK_TOPIC = "/trunks/markers"
RESEND_NS = 1_000_000_000


def _tf_topics(path: Path) -> list[str]:
    from pomona.io.reader import open_recording

    with open_recording(path) as rec:
        return rec.topics_of_type("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")


def rows_scene(path: str | Path, cfg=None, *, scan_topic: str | None = None) -> Scene:
    """The navigation-line :class:`~pomona.viz.live_sources.Scene` of a rolling-lidar recording (module docstring).

    ``cfg`` is a :class:`~pomona.rows.config.RowsConfig` (default: the seed's values).
    """
    from pomona.rows.config import RowsConfig
    from pomona.viz.navmcap import TOPICS

    path = Path(path)
    cfg = cfg or RowsConfig()
    if scan_topic is not None:
        cfg = cfg.model_copy(update={"scan_topic": scan_topic})
    from pomona.io.reader import open_recording

    with open_recording(path) as rec:  # the topics the pipeline needs, checked before streaming
        rec.resolve_topic(cfg.servo_topic)
        rec.resolve_topic(cfg.scan_topic)
    tf_topics = _tf_topics(path)
    topics = {"/scan": ("sensor_msgs/msg/LaserScan", False)}
    topics.update({t: (k, False) for t, k in TOPICS.items()})
    if tf_topics:
        topics.update({t: (k, t == "/tf_static") for t, k in TF_TOPICS.items()})
    info: dict = {"scans": 0, "frames": 0, "lines": 0}
    return Scene("rows", topics, lambda: _rows_frames(path, cfg, tf_topics, info),
                 f"navigation lines (seed 004) from {cfg.scan_topic} and {cfg.servo_topic}", info)


def _rows_frames(path: Path, cfg, tf_topics: list[str], info: dict) -> Iterator[Frame]:
    from pomona.io import to_ros
    from pomona.io.reader import open_recording
    from pomona.rows.navline import NavLineEstimator
    from pomona.rows.pipeline import prepare
    from pomona.viz.navmcap import write_frame_messages

    collect = Collect()
    info.update(scans=0, frames=0, lines=0)
    with open_recording(path) as rec:
        _, asm = prepare(rec, cfg)
        est = NavLineEstimator(cfg, keep_clouds=True)
        topic = rec.resolve_topic(cfg.scan_topic)
        for m in rec.converted([topic, *tf_topics]):
            if not isinstance(m.msg, LaserScan):
                yield m.log_time_ns, tf_messages(m.msg)
                continue
            msgs = [("/scan", to_ros.laserscan_msg(m.msg))]
            info["scans"] += 1
            for frame in asm.add_scan(m.msg):
                res = est.update(frame)
                write_frame_messages(collect, res, "laser_mount")
                msgs += collect.take()
                info["frames"] += 1
                info["lines"] += res.line is not None
                if res.line is not None:
                    info["line"] = (res.line.k, res.line.b)
            yield m.log_time_ns, msgs
        end = None
        for frame in asm.finish():
            res = est.update(frame)
            write_frame_messages(collect, res, "laser_mount")
            info["frames"] += 1
            info["lines"] += res.line is not None
            end = max(int(res.stamp_ns), 0)
            yield end, collect.take()


def reveal_times(trunks_xy: np.ndarray, pose_t: np.ndarray, pose_xy: np.ndarray) -> np.ndarray:
    """For each trunk, the pose stamp at which the vehicle was closest to it (int64 ns)."""
    trunks_xy = np.asarray(trunks_xy, float).reshape(-1, 2)
    if trunks_xy.shape[0] == 0:
        return np.zeros(0, np.int64)
    d = np.hypot(trunks_xy[:, None, 0] - pose_xy[None, :, 0], trunks_xy[:, None, 1] - pose_xy[None, :, 1])
    return np.asarray(pose_t, np.int64)[np.argmin(d, axis=1)]


def trunks_scene(path: str | Path, config=None, *, scan_topic: str | None = None, odom_topic: str | None = None,
                 pose_topic: str | None = None) -> Scene:
    """The trunk :class:`~pomona.viz.live_sources.Scene` of a side-scanning recording (module docstring).

    Runs :func:`~pomona.trunks.pipeline.detect_recording` (``config``: a
    :class:`~pomona.trunks.pipeline.TrunkPipelineConfig`) when made, so a recording it cannot
    use fails here with its :class:`~pomona.errors.InputError`.
    """
    from pomona.io.reader import open_recording
    from pomona.trunks.pipeline import detect_recording
    from pomona.trunks.recording import read_poses

    path = Path(path)
    result, _ = detect_recording(path, config, scan_topic=scan_topic, pose_topic=pose_topic, odom_topic=odom_topic)
    with open_recording(path) as rec:
        t, xyyaw, fixed, base = read_poses(rec, pose_topic=pose_topic, odom_topic=odom_topic)
        static = [n for n in rec.topics_of_type("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
                  if n.rstrip("/").endswith("tf_static")]
        topic = scan_topic or _only_scan(rec)
    xy = result.trunks[:, 1:3]
    order = np.argsort(reveal_times(xy, t, xyyaw[:, :2]), kind="stable")
    xy = xy[order]
    when = reveal_times(xy, t, xyyaw[:, :2])
    topics = {"/scan": ("sensor_msgs/msg/LaserScan", False), TRUNK_TOPIC: ("visualization_msgs/msg/MarkerArray", False),
              "/tf": (TF_TOPICS["/tf"], False), "/tf_static": (TF_TOPICS["/tf_static"], True)}
    info: dict = {"scans": 0, "trunks": 0, "detected": int(xy.shape[0]), "frame": result.frame}
    return Scene("trunks", topics, lambda: _trunk_frames(path, topic, static, t, xyyaw, fixed, base, xy, when,
                                                        result.frame, info),
                 f"trunks (seed 003) on {topic}: {xy.shape[0]} detected in {result.frame}, shown as the vehicle passes",
                 info)


def _only_scan(rec) -> str:
    from pomona.tracking.run import only_scan_topic

    return only_scan_topic(rec, rec.path)


def _pose_tf(stamps: np.ndarray, xyyaw: np.ndarray, fixed: str, base: str):
    """A ``/tf`` TFMessage of planar vehicle poses ``fixed → base``."""
    from pomona.geometry import quat_from_euler
    from pomona.io import to_ros
    from pomona.types import Pose3D, Transform

    return to_ros.tf_message([Transform(int(s), fixed, base, Pose3D(np.array([x, y, 0.0]), quat_from_euler(0, 0, yaw)))
                              for s, (x, y, yaw) in zip(stamps, xyyaw)])


def _trunk_frames(path: Path, topic: str, static: list[str], t: np.ndarray, xyyaw: np.ndarray, fixed: str,
                  base: str, xy: np.ndarray, when: np.ndarray, frame_id: str, info: dict) -> Iterator[Frame]:
    from pomona.io import to_ros
    from pomona.io.reader import open_recording
    from pomona.viz.scene_msgs import trunk_markers

    info.update(scans=0, trunks=0)
    k_pose, shown, last_sent = 0, 0, None
    with open_recording(path) as rec:
        for m in rec.converted([topic, *static]):
            now = m.log_time_ns
            if not isinstance(m.msg, LaserScan):
                yield now, tf_messages(m.msg)
                continue
            msgs = []
            k_new = int(np.searchsorted(t, now, side="right"))
            if k_new > k_pose:
                msgs.append(("/tf", _pose_tf(t[k_pose:k_new], xyyaw[k_pose:k_new], fixed, base)))
                k_pose = k_new
            msgs.append(("/scan", to_ros.laserscan_msg(m.msg)))
            n = int(np.searchsorted(when, now, side="right"))
            if n != shown or last_sent is None or now - last_sent >= RESEND_NS:
                msgs.append((TRUNK_TOPIC, trunk_markers(max(now, 0), frame_id, xy[:n])))
                shown, last_sent = n, now
            info["scans"] += 1
            info["trunks"] = shown
            yield now, msgs
