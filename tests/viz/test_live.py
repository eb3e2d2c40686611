"""``pomona view --live``: the Foxglove WebSocket stream checked at the protocol level, the MCAP recording, errors.

A real WebSocket client (``websockets``) talks to the foxglove-sdk server: it reads
``serverInfo`` and ``advertise``, subscribes, and parses the binary frames by the
Foxglove WebSocket spec (opcode 0x01 MessageData: uint32 subscription id, uint64
log time, payload; 0x02 Time: uint64), decoding each payload with rosbags' CDR
deserialiser against what the recording holds.
"""

from __future__ import annotations

import json
import struct
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from pomona.errors import InputError, PomonaError
from pomona.io.reader import open_recording
from pomona.io.typestore import get_typestore
from pomona.viz.live_play import PlayStats, declare, play
from pomona.viz.live_sources import Scene, Source, open_scene, recording_kind, resolve_source
from pomona.viz.scene_msgs import segment_markers, state_string, target_point, trunk_markers
from tests.conftest import REAL_DATA

pytest.importorskip("foxglove")
pytest.importorskip("websockets")

from websockets.sync.client import connect  # noqa: E402

from pomona.viz.live import SUBPROTOCOL, FoxgloveSink, import_foxglove, ros2msg_schema  # noqa: E402

KITCHEN_SCANS = 40  # kitchen-counting: a Hokuyo UST-30LX at 40 Hz, 1 s
PEOPLE_TOPICS = {"/scan": "sensor_msgs/msg/LaserScan", "/people/clusters": "visualization_msgs/msg/MarkerArray",
                 "/people/detections": "geometry_msgs/msg/PoseArray", "/people/tracks": "geometry_msgs/msg/PoseArray",
                 "/people/markers": "visualization_msgs/msg/MarkerArray", "/tf": "tf2_msgs/msg/TFMessage",
                 "/tf_static": "tf2_msgs/msg/TFMessage"}


@pytest.fixture(scope="module")
def kitchen_bag(tmp_path_factory) -> Path:
    """``kitchen-counting``, seed 7, 1 s: 40 scans of 1,081 beams, /tf and /tf_static (≈ 1.5 s to simulate)."""
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    path = tmp_path_factory.mktemp("live") / "kitchen.mcap"
    simulate(load_scenario("kitchen-counting"), 7, path, duration=1.0, threads=1)
    return path


@pytest.fixture(scope="module")
def kitchen_scans(kitchen_bag):
    """The recording's scans and their log times, read directly."""
    with open_recording(kitchen_bag) as rec:
        msgs = list(rec.converted("/scan"))
    return [m.msg for m in msgs], [m.log_time_ns for m in msgs]


class Client:
    """A Foxglove WebSocket client on a thread: handshake, subscribe to every channel, collect binary frames."""

    def __init__(self, url: str) -> None:
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=5).__enter__()
        self.server_info = json.loads(self.ws.recv(timeout=5))
        adv = json.loads(self.ws.recv(timeout=5))  # the SDK advertises every channel in one message
        assert adv["op"] == "advertise", adv
        self.channels: dict[int, dict] = {c["id"]: c for c in adv["channels"]}
        self.sub_topic = {i: c["topic"] for i, c in enumerate(self.channels.values(), start=1)}
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": i, "channelId": cid} for i, cid in enumerate(self.channels, start=1)]}))
        self.messages: list[tuple[str, int, bytes]] = []
        self.times: list[int] = []
        self.other: list = []
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        from websockets.exceptions import ConnectionClosed

        try:
            while True:
                frame = self.ws.recv(timeout=3)
                if isinstance(frame, str):
                    self.other.append(json.loads(frame))
                elif frame[0] == 0x01:  # MessageData
                    sub, log_time = struct.unpack_from("<IQ", frame, 1)
                    self.messages.append((self.sub_topic[sub], log_time, bytes(frame[13:])))
                elif frame[0] == 0x02:  # Time
                    self.times.append(struct.unpack_from("<Q", frame, 1)[0])
                else:
                    self.other.append(frame)
        except (TimeoutError, ConnectionClosed):
            pass

    def wait(self, n: int, timeout: float = 10.0) -> None:
        """Until ``n`` messages have arrived (or ``timeout`` s)."""
        end = time.monotonic() + timeout
        while len(self.messages) < n and time.monotonic() < end:
            time.sleep(0.02)

    def close(self) -> None:
        self.ws.close()
        self._thread.join(5)

    def of(self, topic: str) -> list[tuple[int, bytes]]:
        return [(t, p) for name, t, p in self.messages if name == topic]


def _kitchen_scene(bag: Path, **kw) -> Scene:
    return open_scene(Source(bag), **kw)


# ------------------------------------------------------------------ the WebSocket protocol
def test_channels_are_advertised_and_messages_decode(kitchen_bag, kitchen_scans):
    ts = get_typestore()
    scans, log_times = kitchen_scans
    scene = _kitchen_scene(kitchen_bag)
    assert {t: k for t, (k, _) in scene.topics.items()} == PEOPLE_TOPICS
    with FoxgloveSink(port=0) as sink:
        assert sink.port > 0 and sink.url == f"ws://127.0.0.1:{sink.port}"
        declare(scene, sink)
        client = Client(sink.url)
        assert client.ws.subprotocol == SUBPROTOCOL
        assert client.server_info["op"] == "serverInfo" and "time" in client.server_info["capabilities"]
        adv = {c["topic"]: c for c in client.channels.values()}
        assert set(adv) == set(PEOPLE_TOPICS)
        for topic, kind in PEOPLE_TOPICS.items():
            c = adv[topic]
            assert (c["encoding"], c["schemaEncoding"], c["schemaName"]) == ("cdr", "ros2msg", kind)
            assert c["schema"] == ros2msg_schema(kind).decode()
        assert sink.wait_for_subscriber(5)
        time.sleep(0.2)  # the server registers all seven subscriptions
        stats = play(scene, sink, rate=0, declare_topics=False)
        client.wait(stats.messages)
        client.close()
    assert stats.stopped == "end" and stats.counts["/scan"] == KITCHEN_SCANS
    assert len(client.messages) == stats.messages  # nothing dropped at this size
    got = client.of("/scan")
    assert [t for t, _ in got] == log_times
    for (stamp, payload), scan in zip(got, scans):
        msg = ts.deserialize_cdr(payload, "sensor_msgs/msg/LaserScan")
        assert msg.header.frame_id == scan.frame_id == "laser"
        assert len(msg.ranges) == scan.ranges.size == 1081
        np.testing.assert_array_equal(msg.ranges, scan.ranges.astype(np.float32))
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == scan.stamp_ns
    # clusters: a DELETEALL, then one POINTS marker per segment of the detector's preprocessed scan
    from pomona.people.detector import PersonDetector

    det = PersonDetector("legs")  # the model picked for a lidar at 0.75 m
    clusters = client.of("/people/clusters")
    assert len(clusters) == KITCHEN_SCANS
    for (_, payload), scan in zip(clusters, scans):
        arr = ts.deserialize_cdr(payload, "visualization_msgs/msg/MarkerArray")
        _, seg = det.preprocessed_segments(scan)
        assert arr.markers[0].action == 3 and len(arr.markers) == len(seg) + 1 > 5
        assert all(m.type == 8 and m.ns == "clusters" and m.header.frame_id == "laser" for m in arr.markers[1:])
        xy = np.array([(p.x, p.y) for m in arr.markers[1:] for p in m.points])
        np.testing.assert_allclose(xy, seg.points)
    tracks = [ts.deserialize_cdr(p, "geometry_msgs/msg/PoseArray") for _, p in client.of("/people/tracks")]
    assert len(tracks) == KITCHEN_SCANS and all(t.header.frame_id == "laser" for t in tracks)
    markers = [ts.deserialize_cdr(p, "visualization_msgs/msg/MarkerArray") for _, p in client.of("/people/markers")]
    assert all(m.markers[-1].text.startswith("present ") for m in markers)  # the counts text of TrackOutputs
    static = ts.deserialize_cdr(client.of("/tf_static")[0][1], "tf2_msgs/msg/TFMessage")
    assert {(t.header.frame_id, t.child_frame_id) for t in static.transforms} >= {("base_link", "laser")}
    # the server's time follows the recording's clock: one Time frame before each frame's messages
    assert len(client.times) == stats.frames and client.times == sorted(client.times)
    assert set(client.times) == {t for _, t, _ in client.messages} and client.times[-1] >= log_times[-1]


def test_latched_topic_reaches_a_late_subscriber():
    ts = get_typestore()
    with FoxgloveSink(port=0) as sink:
        sink.add_topic("/tf_static", "tf2_msgs/msg/TFMessage", latched=True)
        sink.add_topic("/follow/state", "std_msgs/msg/String")
        empty = ts.types["tf2_msgs/msg/TFMessage"](transforms=[])
        sink.write("/tf_static", 5, empty)  # before anyone listens
        client = Client(sink.url)
        assert sink.wait_for_subscriber(5)
        time.sleep(0.2)
        sink.write("/follow/state", 6, state_string("FOLLOW"))  # the next write re-sends the latched message
        client.wait(2)
        client.close()
    assert [t for t, _ in client.of("/tf_static")] == [5]
    assert ts.deserialize_cdr(client.of("/follow/state")[0][1], "std_msgs/msg/String").data == "FOLLOW"
    assert sink.counts == {"/tf_static": 1, "/follow/state": 1}


def test_wait_for_subscriber_times_out_without_a_client():
    with FoxgloveSink(port=0) as sink:
        t = time.monotonic()
        assert sink.wait_for_subscriber(0.2) is False
        assert time.monotonic() - t < 2


# ------------------------------------------------------------------ MCAP recording
def test_mcap_records_the_same_stream(kitchen_bag, kitchen_scans, tmp_path):
    scans, log_times = kitchen_scans
    out = tmp_path / "live.mcap"
    scene = _kitchen_scene(kitchen_bag)
    sink = FoxgloveSink(port=0, mcap=out)
    stats = play(scene, sink, rate=0)
    assert not out.exists()  # written under a hidden name until closed
    assert sink.close() == out and sink.close() == out  # idempotent
    assert not list(tmp_path.glob(".pomona-live-*"))
    with open_recording(out) as rec:
        assert {t: i.msgtype for t, i in rec.topics.items()} == PEOPLE_TOPICS
        assert {t: i.count for t, i in rec.topics.items()} == sink.counts == stats.counts
        assert all(n > 0 for n in sink.counts.values())
        back = list(rec.converted("/scan"))
    assert [m.log_time_ns for m in back] == log_times
    for m, scan in zip(back, scans):
        assert m.msg.frame_id == scan.frame_id
        np.testing.assert_array_equal(m.msg.ranges, scan.ranges.astype(np.float32))


def test_mcap_output_is_not_overwritten_unless_asked(tmp_path):
    out = tmp_path / "x.mcap"
    out.write_bytes(b"keep")
    with pytest.raises(InputError, match="exists"):
        FoxgloveSink(port=0, mcap=out)
    assert out.read_bytes() == b"keep"
    with pytest.raises(InputError, match="does not exist"):
        FoxgloveSink(port=0, mcap=tmp_path / "no" / "x.mcap")
    with FoxgloveSink(port=0, mcap=out, overwrite=True) as sink:
        sink.add_topic("/follow/state", "std_msgs/msg/String")
        sink.write("/follow/state", 1, state_string("WAIT"))
    with open_recording(out) as rec:
        assert [m.msg.data for m in rec.messages("/follow/state")] == ["WAIT"]


# ------------------------------------------------------------------ errors
def test_port_in_use_is_a_clear_error():
    with FoxgloveSink(port=0) as first:
        with pytest.raises(InputError, match=rf"127\.0\.0\.1:{first.port}.*--port"):
            FoxgloveSink(port=first.port)
    with pytest.raises(InputError, match="port must be"):
        FoxgloveSink(port=70000)


def test_missing_foxglove_sdk_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "foxglove", None)  # `import foxglove` now raises ImportError
    with pytest.raises(PomonaError, match=r"pip install 'pomona\[live\]'"):
        import_foxglove()
    with pytest.raises(PomonaError, match=r"pomona\[live\]"):
        FoxgloveSink(port=0)
    res = CliRunner().invoke(_app(), ["view", "--live", "kitchen-counting", "--no-wait"])
    assert res.exit_code == 2 and "pomona[live]" in res.output


def test_unknown_writes_are_refused():
    with FoxgloveSink(port=0) as sink:
        sink.add_topic("/a", "std_msgs/msg/String")
        with pytest.raises(ValueError, match="added twice"):
            sink.add_topic("/a", "std_msgs/msg/String")
        with pytest.raises(ValueError, match="not added"):
            sink.write("/b", 0, state_string("x"))
        with pytest.raises(ValueError, match="unknown message type"):
            sink.add_topic("/c", "nope_msgs/msg/Nothing")


def test_bad_sources(tmp_path):
    with pytest.raises(InputError, match="not a built-in scenario"):
        resolve_source(str(tmp_path / "nothing.bag"), tmp_path)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap at all")
    with pytest.raises(InputError, match="junk.mcap"):
        open_scene(resolve_source(str(junk), tmp_path))
    with pytest.raises(InputError, match="unknown pipeline"):
        open_scene(Source(junk), kind="lines")


def test_bad_model_and_pipeline_fail_before_streaming(kitchen_bag):
    with pytest.raises(PomonaError, match="no shipped model of that name"):
        open_scene(Source(kitchen_bag), model="nosuch")
    with pytest.raises(InputError, match="/servo"):
        open_scene(Source(kitchen_bag), kind="rows")


def test_follow_on_a_non_people_recording_is_refused(kitchen_bag):
    with pytest.raises(InputError, match="--follow needs a people recording"):
        open_scene(Source(kitchen_bag), kind="rows", follow=True)


def _app():
    from pomona.cli.main import app

    return app


def test_cli_view_needs_live_and_names_the_alternatives():
    res = CliRunner().invoke(_app(), ["view", "kitchen-counting"])
    assert res.exit_code == 2
    assert "--live" in res.output and "pomona people view" in res.output
    res = CliRunner().invoke(_app(), ["view", "--live", "no-such-scenario-or-file"])
    assert res.exit_code == 2 and "not a built-in scenario" in res.output
    assert CliRunner().invoke(_app(), ["people", "view", "--help"]).exit_code == 0  # still there


def test_cli_streams_and_records(kitchen_bag, tmp_path):
    out = tmp_path / "cli.mcap"
    res = CliRunner().invoke(_app(), ["view", "--live", str(kitchen_bag), "--port", "0", "--no-wait", "--rate", "0",
                                      "--mcap", str(out), "-q"])
    assert res.exit_code == 0, res.output
    assert "ws://127.0.0.1:" in res.output and "stopped: end of the recording" in res.output
    with open_recording(out) as rec:
        assert rec.topics["/scan"].count == KITCHEN_SCANS
    res = CliRunner().invoke(_app(), ["view", "--live", str(kitchen_bag), "--port", "0", "--no-wait",
                                      "--mcap", str(out), "--loop"])
    assert res.exit_code == 2 and "--loop" in res.output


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
        time.sleep(0.2)
        stats = play(scene, sink, rate=0, declare_topics=False)
        client.wait(stats.messages)
        client.close()
    scans = client.of("/scan")
    assert len(scans) == n
    msg = get_typestore().deserialize_cdr(scans[0][1], "sensor_msgs/msg/LaserScan")
    assert msg.header.frame_id == first.frame_id and len(msg.ranges) == first.ranges.size == 768
