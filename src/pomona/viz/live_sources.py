"""What ``pomona view --live SOURCE`` streams: a SOURCE turned into a :class:`Scene` of timed messages.

SOURCE is a recording (anything :func:`pomona.io.reader.open_recording` reads) or a
simulator scenario (a built-in name such as ``kitchen-counting``, or a scenario
YAML): a scenario is first simulated into a temporary MCAP
(:func:`pomona.sim.recorder.simulate`; closed-loop ``robot.mode: external``
scenarios through :func:`pomona.followsim.runner.run_follow`, which drives the robot
with the follower).

The recording's kind picks the pipeline run on it (:func:`recording_kind`):

* ``rows`` — a rolling-lidar recording (it has the servo's JointState topic, ``/servo``):
  the navigation-line scene of :mod:`pomona.viz.navmcap`, one frame per roll sweep;
* ``trunks`` — a side-scanning recording (the lidar's scan plane is vertical in
  ``/tf_static``): trunk detection (seed 003), the trunks shown as the vehicle passes them;
* ``people`` — anything else with a LaserScan: detection and tracking, and with
  ``follow`` the follower's target and state (:mod:`pomona.viz.live_people`).

A :class:`Scene` declares its topics and yields frames ``(stamp_ns, [(topic, msg), ...])``
in time order; :func:`pomona.viz.live_play.play` paces them into a sink.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pomona.errors import InputError

Frame = tuple[int, list[tuple[str, Any]]]
KINDS = ("auto", "people", "rows", "trunks")
TF_TOPICS = {"/tf": "tf2_msgs/msg/TFMessage", "/tf_static": "tf2_msgs/msg/TFMessage"}
SCENARIO_SUFFIXES = (".yaml", ".yml")
TORSO_HEIGHT_M = 0.9  # a lidar mounted at least this high above base_link sees torsos (seed 000: 1.1 m)


@dataclass
class Scene:
    """A stream to show: ``topics`` (name → ``(msgtype, latched)``), a frame iterator and a description.

    ``frames`` is a zero-argument callable returning a fresh iterator (so a scene can
    be played again from the start); ``info`` collects what the pipeline learnt as
    it ran (scans, tracks, trunks …) for the summary line.
    """

    kind: str
    topics: dict[str, tuple[str, bool]]
    frames: Callable[[], Iterator[Frame]]
    description: str
    info: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Source:
    """A resolved SOURCE: the recording to read, and the scenario it was simulated from (or None)."""

    path: Path
    scenario: str | None = None
    closed_loop: bool = False
    torso_height: bool | None = None  # scenario sources: whether the lidar sits at torso height


class Collect:
    """A stand-in bag (``write(topic, stamp_ns, msg)``) that keeps the messages, for scene writers built on BagWriter."""

    def __init__(self) -> None:
        self.messages: list[tuple[str, Any]] = []

    def write(self, topic: str, stamp_ns: int, msg: Any) -> None:
        """Keep ``msg`` for ``topic`` (the stamp is the frame's)."""
        self.messages.append((topic, msg))

    def take(self) -> list[tuple[str, Any]]:
        """The messages kept since the last call."""
        out, self.messages = self.messages, []
        return out


def is_scenario(source: str) -> bool:
    """Whether ``source`` names a simulator scenario (a built-in name or a scenario YAML) rather than a recording."""
    from pomona.config import builtin_names

    if Path(source).suffix.lower() in SCENARIO_SUFFIXES:
        return True
    return not Path(source).exists() and source in builtin_names("scenarios")


def resolve_source(source: str, workdir: str | Path, *, seed: int = 0, duration: float | None = None,
                   overrides: list[str] | tuple[str, ...] = (), model: str | None = None,
                   progress: Callable[[int, int], None] | None = None) -> Source:
    """The recording behind ``source``: the file itself, or a scenario simulated into ``workdir``.

    ``duration`` (s) shortens the simulation (default: the scenario's). A SOURCE that is
    neither an existing path nor a scenario raises :class:`InputError` naming both options.
    """
    if not is_scenario(source):
        path = Path(source)
        if not path.exists():
            raise InputError("no such recording, and not a built-in scenario (see `pomona scenarios`)", path=path)
        return Source(path)
    from pomona.sim.scenario import load_scenario

    scn = load_scenario(source, list(overrides))
    out = Path(workdir) / f"{scn.name}.mcap"
    torso = scn.lidar.xyz[2] >= TORSO_HEIGHT_M
    if scn.robot.mode == "external":
        from pomona.followsim.runner import run_follow

        run_follow(scn, seed, duration=duration, model=model or ("torso" if torso else "legs"), out=out,
                   overwrite=True, progress=progress)
        return Source(out, scn.name, closed_loop=True, torso_height=torso)
    from pomona.sim.recorder import simulate

    simulate(scn, seed, out, duration=duration, overwrite=True, progress=progress)
    return Source(out, scn.name, torso_height=torso)


def lidar_mount(rec, scan_frame: str, base_frame: str = "base_link"):
    """The lidar's pose in ``base_frame`` from the recording's TF (a Pose3D), or None when TF does not hold it."""
    if not rec.topics_of_type("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"):
        return None
    try:
        return rec.tf_buffer().lookup(base_frame, scan_frame)
    except Exception:  # noqa: BLE001 — no TF path: the mount is unknown
        return None


def recording_kind(rec, scan_topic: str | None = None, servo_topic: str = "/servo") -> str:
    """``rows``, ``trunks`` or ``people`` for the open recording ``rec`` (see the module docstring).

    Side-scanning means the scan plane's normal (the lidar's z axis) lies within 30° of
    the horizontal in ``base_link``.
    """
    from pomona.geometry import quat_to_matrix

    names = {n.lstrip("/") for n in rec.topic_names}
    if servo_topic.lstrip("/") in names and rec.msgtype(servo_topic) == "sensor_msgs/msg/JointState":
        return "rows"
    topic = scan_topic or _scan_topic(rec)
    first = next(iter(rec.scans(topic)), None)
    if first is not None:
        mount = lidar_mount(rec, first.frame_id)
        if mount is not None and abs(quat_to_matrix(mount.quaternion)[2, 2]) < np.cos(np.radians(60.0)):
            return "trunks"
    return "people"


def default_model(rec, scan_frame: str, torso_height: bool | None = None) -> str:
    """The shipped model for a recording: ``torso`` for a lidar at least 0.9 m above ``base_link``, else ``legs``.

    Without a mount in TF (the real leg_tracker bags) the scanner is taken to be at
    leg height; a scenario source says where its lidar is (``torso_height``).
    """
    if torso_height is not None:
        return "torso" if torso_height else "legs"
    mount = lidar_mount(rec, scan_frame)
    return "torso" if mount is not None and float(mount.position[2]) >= TORSO_HEIGHT_M else "legs"


def _scan_topic(rec) -> str:
    from pomona.tracking.run import only_scan_topic

    return only_scan_topic(rec, rec.path)


def tf_messages(transforms) -> list[tuple[str, Any]]:
    """``/tf`` and ``/tf_static`` messages of a batch of :class:`~pomona.types.Transform` (one TFMessage each)."""
    from pomona.io import to_ros

    static = [t for t in transforms if t.static]
    dynamic = [t for t in transforms if not t.static]
    out = []
    if dynamic:
        out.append(("/tf", to_ros.tf_message(dynamic)))
    if static:
        out.append(("/tf_static", to_ros.tf_message(static)))
    return out


def open_scene(source: Source, *, kind: str = "auto", model: str | None = None, scan_topic: str | None = None,
               follow: bool | None = None, odom_topic: str | None = None, fixed_frame: str | None = None) -> Scene:
    """The :class:`Scene` of ``source``: the pipeline its kind calls for (``kind='auto'``: :func:`recording_kind`).

    ``model`` (people only): a model file or a shipped name, default :func:`default_model`.
    ``follow`` adds the follower's target and state (default: on for closed-loop scenarios).
    """
    from pomona.io.reader import open_recording

    if kind not in KINDS:
        raise InputError(f"unknown pipeline {kind!r}; choose one of {', '.join(KINDS)}")
    with open_recording(source.path) as rec:
        if kind == "auto":
            kind = recording_kind(rec, scan_topic)
        if kind == "people":
            topic = scan_topic or _scan_topic(rec)
            first = next(iter(rec.scans(topic)), None)
            if first is None:
                raise InputError("no scans", path=source.path, topic=topic)
            model = model or default_model(rec, first.frame_id, source.torso_height)
    follow = source.closed_loop if follow is None else follow
    if kind != "people" and follow:
        raise InputError(f"--follow needs a people recording; this one is a {kind} recording", path=source.path)
    if kind == "rows":
        from pomona.viz.live_field import rows_scene

        return rows_scene(source.path, scan_topic=scan_topic)
    if kind == "trunks":
        from pomona.viz.live_field import trunks_scene

        return trunks_scene(source.path, scan_topic=scan_topic, odom_topic=odom_topic)
    from pomona.viz.live_people import people_scene

    return people_scene(source.path, model, scan_topic=topic, follow=follow, odom_topic=odom_topic,
                        fixed_frame=fixed_frame)
