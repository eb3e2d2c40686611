"""The direct CDR writer: byte for byte what rosbags serialises, for every message the people node publishes."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.io.cdr_writer import CdrWriter, pose_array_cdr, string_cdr
from pomona.io.typestore import get_typestore
from pomona.tracking.messages_cdr import marker_array_cdr, track_messages_cdr
from pomona.tracking.outputs import TOPICS, marker_specs, write_track_messages
from tests.follow.synthetic import track

TS = get_typestore()


def _ser(msg, kind: str) -> bytes:
    return bytes(TS.serialize_cdr(msg, kind))


@pytest.mark.parametrize("frame_id", ["", "l", "laser", "base_laser_front", "ünïcode"])
def test_pose_array_and_string_match_rosbags_for_every_alignment(frame_id):
    """Frame ids of 0–16 bytes shift every later field's alignment; 0, 1 and 5 poses; strings of 0–9 bytes."""
    from pomona.io import to_ros
    from pomona.tracking.outputs import _pose_array

    rng = np.random.default_rng(len(frame_id))
    for n in (0, 1, 5):
        rows = [tuple(map(float, rng.normal(size=7))) for _ in range(n)]
        stamp = int(rng.integers(0, 2**31 * 10**9))  # builtin_interfaces/Time: int32 seconds
        want = _ser(_pose_array(TS.types, to_ros.header_msg(stamp, frame_id), rows), "geometry_msgs/msg/PoseArray")
        assert pose_array_cdr(stamp, frame_id, rows) == want
    for text in ("", "a", "present 3 unique 12", frame_id):
        assert string_cdr(text) == _ser(TS.types["std_msgs/msg/String"](data=text), "std_msgs/msg/String")


def test_writer_primitives_align_from_the_payload_start():
    """After the 4-byte encapsulation header, a float64 after one byte is padded to offset 8 of the payload."""
    w = CdrWriter()
    w.boolean(True)
    w.f64s(1.0)
    b = w.bytes()
    assert b[:4] == b"\x00\x01\x00\x00" and b[4] == 1 and b[5:12] == bytes(7) and len(b) == 4 + 16


class _Frame:
    """What marker_specs and the pose rows read of a TrackFrame."""

    def __init__(self, stamp_ns, frame_id, detections, present, unique):
        from types import SimpleNamespace

        self.stamp_ns, self.frame_id, self.detections = stamp_ns, frame_id, detections
        self.counts = SimpleNamespace(present=present, unique=unique)


@pytest.mark.parametrize("n_tracks", [0, 1, 4])
def test_markers_and_poses_equal_the_offline_messages(n_tracks):
    """Random tracks (ids up to 5 digits, moving or not): the node's bytes equal the MCAP messages' serialisation."""
    rng = np.random.default_rng(n_tracks)
    tracks = [track(int(rng.integers(1, 99_999)), *map(float, rng.normal(scale=3, size=2)),
                    *(map(float, rng.normal(size=2)) if k % 2 else (0.0, 0.0))) for k in range(n_tracks)]
    frame = _Frame(1_700_000_000_123_456_789, "laser", [tuple(map(float, rng.normal(size=3))) for _ in range(3)],
                   n_tracks, 17)
    got = {}

    class Sink:
        def write(self, topic, stamp, msg):
            got[topic] = _ser(msg, TOPICS[topic])

    write_track_messages(Sink(), None, frame, tracks, with_scan=False)
    assert track_messages_cdr(frame, tracks) == got
    assert set(track_messages_cdr(frame, tracks, {"/people/tracks"})) == {"/people/tracks"}
    assert marker_array_cdr(0, "x", marker_specs(tracks, frame))[:8] == (b"\x00\x01\x00\x00"
                                                                          + (3 * n_tracks + 1).to_bytes(4, "little"))


def test_a_real_bag_gives_the_same_bytes_scan_by_scan():
    """Every scan of a real leg_tracker bag through the people tracker: CDR writer == rosbags, every topic."""
    from tests.conftest import REAL_DATA

    bag = REAL_DATA / "leg_tracker" / "positive_2_extracted.bag"
    if not bag.exists():
        pytest.skip("real data absent")
    import warnings

    from pomona.io.reader import open_recording
    from pomona.tracking.pipeline import PeopleTracker

    tr, n = PeopleTracker("legs"), 0
    with open_recording(bag) as rec, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for scan in rec.scans():
            f = tr.update(scan, None)
            want = {}

            class Sink:
                def write(self, topic, stamp, msg):
                    want[topic] = _ser(msg, TOPICS[topic])

            write_track_messages(Sink(), scan, f, f.confirmed(), with_scan=False)
            assert track_messages_cdr(f, f.confirmed()) == want
            n += len(f.confirmed())
    assert n > 50


def test_the_messages_are_the_ones_written_before_the_cdr_path():
    """Golden bytes: three tracks (one with a 5-digit id, one still) and two detections give the sha256 that
    ``write_track_messages`` gave before the content was shared with the CDR writer (2026-12-13 code) — so a change
    of the messages' content cannot hide behind both paths changing together."""
    import hashlib
    from types import SimpleNamespace

    frame = _Frame(1_700_000_000_123_456_789, "laser", [(1.5, -0.25, 0.9), (3.25, 2.0, 0.7)], 2, 5)
    frame.counts = SimpleNamespace(present=2, unique=5)
    tracks = [track(3, 1.5, -0.25, 0.5, 0.25), track(12, 3.25, 2.0), track(40961, -2.0, 0.75, -1.0, 0.0)]
    offline, direct = hashlib.sha256(), hashlib.sha256()

    class Sink:
        def write(self, topic, stamp, msg):
            offline.update(topic.encode())
            offline.update(_ser(msg, TOPICS[topic]))

    write_track_messages(Sink(), None, frame, tracks, with_scan=False)
    for topic, data in track_messages_cdr(frame, tracks).items():
        direct.update(topic.encode())
        direct.update(data)
    golden = "103cd82f3a4df28046ce317424a19cbcab89c9a7763a2e7071c5ec0e8ab1be2b"
    assert offline.hexdigest() == golden and direct.hexdigest() == golden
