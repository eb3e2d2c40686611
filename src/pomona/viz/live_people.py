"""The live scene of a people recording: scan, clusters, detections, tracks, markers (and the followed target).

==========================  ===================================  ==============================================
topic                       type                                 content (scan frame unless said)
==========================  ===================================  ==============================================
``/scan``                   sensor_msgs/msg/LaserScan            the scan as recorded
``/people/clusters``        visualization_msgs/msg/MarkerArray   the detector's segments of the preprocessed scan,
                                                                 one colour each, people's twice as large
``/people/detections``      geometry_msgs/msg/PoseArray          people found in this scan (legs paired)
``/people/tracks``          geometry_msgs/msg/PoseArray          confirmed tracks, heading = velocity
``/people/markers``         visualization_msgs/msg/MarkerArray   cylinder, id and velocity per track; the counts
``/follow/target``          geometry_msgs/msg/PointStamped       ``follow`` only: the locked target, when locked
``/follow/state``           std_msgs/msg/String                  ``follow`` only: the supervisor's state
``/tf``, ``/tf_static``     tf2_msgs/msg/TFMessage               the recording's transforms, passed through
==========================  ===================================  ==============================================

Scan, detections, tracks and markers are built by :func:`pomona.tracking.outputs.write_track_messages`
(the same messages as ``pomona people track --mcap-out`` and the ROS 2 node); the tracker is
:class:`~pomona.tracking.pipeline.PeopleTracker`, or with ``follow`` the
:class:`~pomona.follow.follower.Follower`'s own, run as :func:`pomona.follow.replay.replay_recording`
does (a ``tick`` at each scan's stamp, then ``on_scan``). Each scan is one frame, at its log time.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from pomona.types import LaserScan
from pomona.viz.live_sources import TF_TOPICS, Collect, Frame, Scene, tf_messages
from pomona.viz.scene_msgs import segment_markers, state_string, target_point

TRACK_TOPICS = {
    "/scan": "sensor_msgs/msg/LaserScan",
    "/people/clusters": "visualization_msgs/msg/MarkerArray",
    "/people/detections": "geometry_msgs/msg/PoseArray",
    "/people/tracks": "geometry_msgs/msg/PoseArray",
    "/people/markers": "visualization_msgs/msg/MarkerArray",
}
FOLLOW_TOPICS = {"/follow/target": "geometry_msgs/msg/PointStamped", "/follow/state": "std_msgs/msg/String"}
PERSON_RADIUS_M = 0.25  # a segment whose centroid is this close to a detection is drawn as a person's


def person_segments(points: np.ndarray, starts: np.ndarray, found: np.ndarray) -> np.ndarray:
    """One flag per segment: its centroid lies within 0.25 m of one of ``found`` (``(K, >=2)`` x, y …)."""
    starts = np.asarray(starts, np.int64)
    if starts.size == 0:
        return np.zeros(0, bool)
    pts = np.asarray(points, float).reshape(-1, 2)
    sizes = np.diff(np.append(starts, pts.shape[0]))
    cent = np.add.reduceat(pts, starts, axis=0) / sizes[:, None]
    found = np.asarray(found, float)
    if found.ndim != 2 or found.shape[0] == 0:
        return np.zeros(starts.size, bool)
    d = np.hypot(cent[:, None, 0] - found[None, :, 0], cent[:, None, 1] - found[None, :, 1])
    return d.min(axis=1) <= PERSON_RADIUS_M


def people_scene(path: str | Path, model, *, scan_topic: str, follow: bool = False,
                 odom_topic: str | None = None, fixed_frame: str | None = None,
                 threshold: float | None = None) -> Scene:
    """The :class:`~pomona.viz.live_sources.Scene` of the module docstring for the recording at ``path``.

    ``model`` is a model file, a shipped name (``torso``, ``legs``) or a loaded
    :class:`~pomona.people.model.PersonModel` (loaded once, here); poses for a moving
    robot come from ``odom_topic`` or ``fixed_frame`` as for ``pomona people track``.
    """
    from pomona.io.reader import open_recording
    from pomona.people.model import PersonModel

    path = Path(path)
    name, model = str(model), model if isinstance(model, PersonModel) else PersonModel.load(model)  # fail here, once
    with open_recording(path) as rec:
        tf_topics = rec.topics_of_type("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
    topics = {t: (k, False) for t, k in TRACK_TOPICS.items()}
    if follow:
        topics.update({t: (k, False) for t, k in FOLLOW_TOPICS.items()})
    if tf_topics:
        topics.update({t: (k, t == "/tf_static") for t, k in TF_TOPICS.items()})
    info: dict = {"scans": 0, "model": name, "topic": scan_topic}
    what = "following" if follow else "tracking"
    return Scene("people", topics,
                 lambda: _frames(path, model, scan_topic, tf_topics, follow, odom_topic, fixed_frame, threshold, info),
                 f"people {what} on {scan_topic} with the {name} model", info)


def _frames(path: Path, model: str, scan_topic: str, tf_topics: list[str], follow: bool, odom_topic: str | None,
            fixed_frame: str | None, threshold: float | None, info: dict) -> Iterator[Frame]:
    from pomona.io import to_ros
    from pomona.io.reader import open_recording
    from pomona.tracking.run import scan_poses

    from pomona.tracking.outputs import write_track_messages

    step_of = _stepper(model, follow, threshold, info)
    detector = step_of.detector
    collect = Collect()
    info.update(scans=0, no_pose=0)
    with open_recording(path) as rec:
        poses, info["frame"] = scan_poses(rec, path, scan_topic, odom_topic, fixed_frame)
        for m in rec.converted([scan_topic, *tf_topics]):
            if not isinstance(m.msg, LaserScan):
                yield m.log_time_ns, tf_messages(m.msg)
                continue
            scan = m.msg
            pose = None
            if poses is not None:
                pose = poses.at(scan.stamp_ns)
                if pose is None:
                    info["no_pose"] += 1
                    yield m.log_time_ns, [("/scan", to_ros.laserscan_msg(scan))]
                    continue
            frame, extra = step_of(scan, pose)
            write_track_messages(collect, scan, frame, frame.confirmed())  # /scan, /people/{detections,tracks,markers}
            _, seg = detector.preprocessed_segments(scan)
            found = frame.legs if len(frame.legs) else frame.detections
            person = person_segments(seg.points, seg.starts, found)
            msgs = collect.take()
            msgs.insert(1, ("/people/clusters", segment_markers(max(scan.stamp_ns, 0), seg.frame_id, seg.points,
                                                                 seg.starts, person)))
            info["scans"] += 1
            info["tracks"] = len(frame.confirmed())
            info["present"], info["unique"] = frame.counts.present, frame.counts.unique
            yield m.log_time_ns, msgs + extra


class _Tracking:
    """One scan → (TrackFrame, no extra messages) with a :class:`PeopleTracker`."""

    def __init__(self, model: str, threshold: float | None) -> None:
        from pomona.tracking.pipeline import PeopleTracker

        self.tracker = PeopleTracker(model, threshold=threshold)
        self.detector = self.tracker.detector

    def __call__(self, scan: LaserScan, pose):
        return self.tracker.update(scan, pose), []


class _Following:
    """One scan → (TrackFrame, target and state messages) with a :class:`Follower`, as replay_recording runs it."""

    def __init__(self, model: str, threshold: float | None, info: dict) -> None:
        from pomona.follow.follower import Follower

        self.follower = Follower(model, threshold=threshold)
        self.detector = self.follower.people.detector
        self.info = info
        info["states"] = {}
        self._frame = None
        people = self.follower.people
        update = people.update

        def capture(scan, pose=None):
            """PeopleTracker.update, keeping the follower's TrackFrame of this scan for the track topics."""
            self._frame = update(scan, pose)
            return self._frame

        people.update = capture

    def __call__(self, scan: LaserScan, pose):
        self.follower.tick(scan.stamp_ns)
        step = self.follower.on_scan(scan, pose, scan.stamp_ns)
        stamp = max(scan.stamp_ns, 0)
        extra = [("/follow/state", state_string(step.state.value))]
        if step.target_xy is not None:
            extra.insert(0, ("/follow/target", target_point(stamp, scan.frame_id, *map(float, step.target_xy[:2]))))
        states = self.info["states"]
        states[step.state.value] = states.get(step.state.value, 0) + 1
        self.info["state"] = step.state.value
        return self._frame, extra


def _stepper(model: str, follow: bool, threshold: float | None, info: dict):
    return _Following(model, threshold, info) if follow else _Tracking(model, threshold)
