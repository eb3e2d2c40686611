"""``pomona view --live``: the Foxglove WebSocket stream checked at the protocol level, the MCAP recording, errors.

A real WebSocket client (``websockets``) talks to the foxglove-sdk server: it reads
``serverInfo`` and ``advertise``, subscribes, and parses the binary frames by the
Foxglove WebSocket spec (opcode 0x01 MessageData: uint32 subscription id, uint64
log time, payload; 0x02 Time: uint64), decoding each payload with rosbags' CDR
deserialiser against what the recording holds.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from pomona.errors import InputError, PomonaError
from pomona.io.reader import open_recording
from pomona.io.typestore import get_typestore
from pomona.viz.live_play import declare, play
from pomona.viz.live_sources import Scene, Source, open_scene, resolve_source
from pomona.viz.scene_msgs import state_string

pytest.importorskip("foxglove")
pytest.importorskip("websockets")


from pomona.viz.live import SUBPROTOCOL, FoxgloveSink, import_foxglove, ros2msg_schema  # noqa: E402
from tests.viz.live_client import KITCHEN_SCANS, PEOPLE_TOPICS, Client, wait_subscribed  # noqa: E402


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
        wait_subscribed(sink, len(client.channels))  # the server has registered every subscription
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
        wait_subscribed(sink, len(client.channels))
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
