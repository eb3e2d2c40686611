"""``pomona view --live``: pacing (``live_play``), the scenes of each pipeline, and the scene messages.

The protocol-level tests are in ``test_live.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pomona.io.reader import open_recording
from pomona.io.typestore import get_typestore
from pomona.viz.live_play import PlayStats, declare, play
from pomona.viz.live_sources import Scene, Source, open_scene, recording_kind, resolve_source
from pomona.viz.scene_msgs import segment_markers, state_string, target_point, trunk_markers
from tests.conftest import REAL_DATA

pytest.importorskip("foxglove")
pytest.importorskip("websockets")


from pomona.viz.live import FoxgloveSink, ros2msg_schema  # noqa: E402
from tests.viz.live_client import KITCHEN_SCANS, Client, wait_subscribed  # noqa: E402


def _kitchen_scene(bag: Path, **kw) -> Scene:
    return open_scene(Source(bag), **kw)


# ------------------------------------------------------------------ pacing
class FakeClock:
    """A clock that only moves when slept on (plus ``work`` s per reading, standing for the pipeline's time)."""

    def __init__(self, work: float = 0.0) -> None:
        self.t, self.work, self.slept = 100.0, work, []

    def __call__(self) -> float:
        self.t += self.work
        return self.t

    def sleep(self, s: float) -> None:
        self.slept.append(s)
        self.t += s


class ListSink:
    def __init__(self) -> None:
        self.added, self.written = {}, []

    def add_topic(self, topic, msgtype, *, latched=False):
        self.added[topic] = (msgtype, latched)

    def write(self, topic, stamp_ns, msg):
        self.written.append((topic, stamp_ns, msg))


def _scene(stamps_s) -> Scene:
    frames = [(int(s * 1e9), [("/follow/state", state_string(str(i)))]) for i, s in enumerate(stamps_s)]
    return Scene("test", {"/follow/state": ("std_msgs/msg/String", False)}, lambda: iter(frames), "test")


def test_play_keeps_to_the_rate_and_stops_at_max_seconds():
    clock, sink = FakeClock(), ListSink()
    stats = play(_scene([0.0, 0.5, 1.0, 2.0]), sink, rate=2.0, clock=clock, sleep=clock.sleep)
    assert sink.added == {"/follow/state": ("std_msgs/msg/String", False)}
    assert [w[1] for w in sink.written] == [0, 500_000_000, 1_000_000_000, 2_000_000_000]
    assert sum(clock.slept) == pytest.approx(1.0)  # 2 s of recording at 2× real time
    assert stats.stream_s == pytest.approx(2.0) and stats.frames == 4 and stats.stopped == "end"
    stats = play(_scene([0.0, 0.5, 1.0, 2.0]), ListSink(), rate=1.0, max_seconds=1.0, clock=clock, sleep=clock.sleep)
    assert stats.frames == 3 and stats.stopped == "max-seconds"
    clock = FakeClock(work=0.4)  # a pipeline slower than real time: frames late, never skipped
    stats = play(_scene([0.0, 0.1, 0.2]), ListSink(), rate=1.0, clock=clock, sleep=clock.sleep)
    assert stats.frames == 3 and not clock.slept and stats.max_lag_s > 0.3
    clock = FakeClock()
    assert play(_scene([0.0, 5.0]), ListSink(), rate=0, clock=clock, sleep=clock.sleep).frames == 2 and not clock.slept
    with pytest.raises(ValueError, match="rate"):
        play(_scene([0.0]), ListSink(), rate=-1)


def test_play_stops_cleanly_on_ctrl_c():
    def frames():
        yield 0, [("/follow/state", state_string("a"))]
        raise KeyboardInterrupt

    sink = ListSink()
    stats = play(Scene("t", {"/follow/state": ("std_msgs/msg/String", False)}, frames, "t"), sink, rate=0)
    assert stats.stopped == "interrupted" and stats.frames == 1 and isinstance(stats, PlayStats)


def test_play_loops_with_a_fresh_session_until_stopped():
    class StopAfter(ListSink):
        cleared = 0

        def clear_session(self):
            self.cleared += 1

        def write(self, topic, stamp_ns, msg):
            if len(self.written) == 7:
                raise KeyboardInterrupt
            super().write(topic, stamp_ns, msg)

    sink = StopAfter()
    stats = play(_scene([0.0, 0.1, 0.2]), sink, rate=0, loop=True)
    assert stats.stopped == "interrupted" and stats.passes == 3 and sink.cleared == 2
    assert [w[2].data for w in sink.written] == ["0", "1", "2", "0", "1", "2", "0"]


def test_play_into_a_bag_writer(kitchen_bag, tmp_path):
    """The scene needs nothing Foxglove-specific: the same frames go into a BagWriter."""
    from pomona.io.writer import BagWriter

    with BagWriter(tmp_path / "bag.mcap") as bag:
        stats = play(_kitchen_scene(kitchen_bag, model="torso"), bag, rate=0)
    assert stats.counts["/scan"] == KITCHEN_SCANS and bag.counts == stats.counts


# ------------------------------------------------------------------ message builders and helpers
def test_ros2msg_schema_is_the_concatenated_definition():
    text = ros2msg_schema("geometry_msgs/msg/PointStamped").decode()
    blocks = text.split("\n" + "=" * 80 + "\n")
    assert blocks[0].splitlines() == ["std_msgs/Header header", "geometry_msgs/Point point"]
    heads = [b.splitlines()[0] for b in blocks[1:]]
    assert heads == ["MSG: std_msgs/Header", "MSG: builtin_interfaces/Time", "MSG: geometry_msgs/Point"]
    assert "int32 sec" in blocks[2] and "uint32 nanosec" in blocks[2]
    with pytest.raises(ValueError):
        ros2msg_schema("nope/msg/Nothing")


def test_scene_messages_serialise_with_the_expected_content():
    ts = get_typestore()
    xy = np.array([[1.0, 2.0], [3.0, -4.0]])
    raw = ts.serialize_cdr(trunk_markers(1_500_000_000, "map", xy), "visualization_msgs/msg/MarkerArray")
    arr = ts.deserialize_cdr(raw, "visualization_msgs/msg/MarkerArray")
    assert [m.action for m in arr.markers] == [3, 0, 0]
    assert [(m.pose.position.x, m.pose.position.y) for m in arr.markers[1:]] == [(1.0, 2.0), (3.0, -4.0)]
    assert all(m.type == 3 and m.header.frame_id == "map" and m.header.stamp.sec == 1 for m in arr.markers)
    assert len(trunk_markers(0, "map", np.zeros((0, 2))).markers) == 1
    with pytest.raises(ValueError):
        trunk_markers(0, "map", np.zeros(3))
    p = ts.deserialize_cdr(ts.serialize_cdr(target_point(7, "laser", 1.5, -0.5), "geometry_msgs/msg/PointStamped"),
                           "geometry_msgs/msg/PointStamped")
    assert (p.point.x, p.point.y, p.point.z, p.header.frame_id, p.header.stamp.nanosec) == (1.5, -0.5, 0.0, "laser", 7)
    s = ts.deserialize_cdr(ts.serialize_cdr(state_string("FOLLOW"), "std_msgs/msg/String"), "std_msgs/msg/String")
    assert s.data == "FOLLOW"
    pts = np.arange(20, dtype=float).reshape(10, 2)
    seg = segment_markers(0, "laser", pts, np.array([0, 3, 7]), [False, True, False])
    assert [len(m.points) for m in seg.markers[1:]] == [3, 4, 3]
    assert seg.markers[2].scale.x == 2 * seg.markers[1].scale.x  # the person's segment is drawn larger
    assert (seg.markers[2].points[0].x, seg.markers[2].points[0].y) == (6.0, 7.0)
    with pytest.raises(ValueError):
        segment_markers(0, "laser", pts, np.array([1, 3]))


def test_person_segments_and_reveal_times():
    from pomona.viz.live_field import reveal_times
    from pomona.viz.live_people import person_segments

    pts = np.array([[0.0, 0.0], [0.1, 0.0], [2.0, 0.0], [2.1, 0.0], [5.0, 5.0]])
    flags = person_segments(pts, np.array([0, 2, 4]), np.array([[2.05, 0.1, 0.9]]))
    assert flags.tolist() == [False, True, False]
    assert person_segments(pts, np.array([0]), np.zeros((0, 3))).tolist() == [False]
    t = np.array([10, 20, 30, 40])
    path = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    assert reveal_times(np.array([[2.1, -1.5], [0.2, -1.5]]), t, path).tolist() == [30, 10]


def test_recording_kind_of_a_people_recording(kitchen_bag):
    with open_recording(kitchen_bag) as rec:
        assert recording_kind(rec) == "people"


# ------------------------------------------------------------------ the other scenes (simulated, slower)
def test_follow_scene_streams_target_and_state(tmp_path):
    from pomona.follow.states import State

    src = resolve_source("follow-yard", tmp_path, seed=1, duration=3.0)
    assert src.closed_loop
    scene = open_scene(src)  # closed loop → follow on, torso model (lidar at 1.1 m)
    assert "/follow/target" in scene.topics and "torso" in scene.description
    with FoxgloveSink(port=0, mcap=tmp_path / "f.mcap") as sink:
        stats = play(scene, sink, rate=0)
    with open_recording(tmp_path / "f.mcap") as rec:
        states = [m.msg.data for m in rec.messages("/follow/state")]
        targets = list(rec.messages("/follow/target"))
    with open_recording(src.path) as rec:  # what the follower decided while it drove the robot
        closed_loop = [m.msg.data for m in rec.messages("/follow/state")]
    assert len(states) == stats.counts["/scan"] == 30
    assert set(states) <= {s.value for s in State} and "follow" in states
    assert np.mean([a == b for a, b in zip(states, closed_loop)]) >= 0.9
    assert targets and all(m.msg.header.frame_id == "laser" for m in targets)
    assert targets[0].msg.point.x == pytest.approx(2.2, abs=0.4)  # the worker starts 2.2 m ahead (follow-yard)


@pytest.mark.slow
def test_rows_scene_streams_the_navigation_line(tmp_path):
    src = resolve_source("rows-centre", tmp_path, seed=3, duration=9.0)  # one roll sweep (0–8 s)
    scene = open_scene(src)
    assert scene.kind == "rows"
    with FoxgloveSink(port=0, mcap=tmp_path / "r.mcap") as sink:
        stats = play(scene, sink, rate=0)
    assert stats.counts["/rows/lines"] >= 1 and stats.counts["/scan"] == 270
    with open_recording(tmp_path / "r.mcap") as rec:
        paths = list(rec.messages("/rows/navline"))
        cloud = next(iter(rec.messages("/rows/cloud")))
    assert paths, "no navigation line in one sweep of rows-centre"
    y = [p.pose.position.y for p in paths[-1].msg.poses]
    assert all(abs(v) < 0.5 for v in y)  # the robot drives the centre line y = 0
    assert cloud.msg.width > 1000 and cloud.msg.header.frame_id == "laser_mount"


@pytest.mark.slow
def test_trunks_scene_shows_trunks_as_they_are_passed(tmp_path):
    src = resolve_source("apple-v-trellis", tmp_path, seed=7, duration=8.0)
    scene = open_scene(src)
    assert scene.kind == "trunks" and scene.info["detected"] >= 1
    with FoxgloveSink(port=0, mcap=tmp_path / "t.mcap") as sink:
        play(scene, sink, rate=0)
    with open_recording(tmp_path / "t.mcap") as rec:
        arrays = [m.msg for m in rec.messages("/trunks/markers")]
        tf = next(iter(rec.messages("/tf"))).msg
    shown = [len(a.markers) - 1 for a in arrays]
    assert shown == sorted(shown) and shown[0] < shown[-1] == scene.info["detected"]
    assert all(a.markers[0].action == 3 for a in arrays)
    assert tf.transforms[0].header.frame_id == "map" and tf.transforms[0].child_frame_id == "base_link"
    from pomona.trunks.recording import read_truth_trees

    truth = read_truth_trees(src.path)  # rows [row, index, x, y]
    xy = np.array([(m.pose.position.x, m.pose.position.y) for m in arrays[-1].markers[1:]])
    assert np.hypot(xy[:, None, 0] - truth[None, :, 2], xy[:, None, 1] - truth[None, :, 3]).min(axis=1).max() < 0.3


@pytest.mark.real
@pytest.mark.filterwarnings("ignore::pomona.tracking.tracker.TrackerTimeWarning")  # the extracted clips jump in time
def test_real_leg_tracker_bag_streams(tmp_path):
    bag = REAL_DATA / "leg_tracker" / "positive_2_extracted.bag"
    if not bag.exists():
        pytest.skip(f"no real data at {bag}")
    scene = open_scene(resolve_source(str(bag), tmp_path))
    assert "legs" in scene.description and "/tf" not in scene.topics
    with open_recording(bag) as rec:
        first = next(iter(rec.scans("/training_scan")))
        n = rec.topics["/training_scan"].count
    with FoxgloveSink(port=0) as sink:
        declare(scene, sink)
        client = Client(sink.url)
        assert sink.wait_for_subscriber(5)
        wait_subscribed(sink, len(client.channels))
        stats = play(scene, sink, rate=0, declare_topics=False)
        client.wait(stats.messages)
        client.close()
    scans = client.of("/scan")
    assert len(scans) == n
    msg = get_typestore().deserialize_cdr(scans[0][1], "sensor_msgs/msg/LaserScan")
    assert msg.header.frame_id == first.frame_id and len(msg.ranges) == first.ranges.size == 768
