"""The detection-to-track pipeline, its poses and its outputs, on a simulated run and by hand."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from pomona.tracking.outputs import COUNT_HEADER, TRACK_HEADER, TrackOutputs
from pomona.tracking.pipeline import PeopleTracker, PeopleTrackerConfig
from pomona.tracking.poses import PoseSeries
from pomona.tracking.run import track_recording


def test_pose_series_interpolates_across_the_yaw_seam():
    s = PoseSeries(np.array([0, 1_000_000_000]), np.array([[0, 0, np.pi - 0.1], [1, 2, -np.pi + 0.1]]), "odom")
    mid = s.at(500_000_000)
    assert mid[0] == pytest.approx(0.5) and mid[1] == pytest.approx(1.0)
    assert abs(abs(mid[2]) - np.pi) < 1e-9  # through ±π, not through 0
    assert s.at(-300_000_000) is None and s.at(1_300_000_000) is None
    assert s.at(1_100_000_000)[0] == pytest.approx(1.0)  # within the tolerance: held, not extrapolated


def test_pose_series_with_a_mount():
    s = PoseSeries(np.array([0, 10]), np.array([[1, 0, np.pi / 2]] * 2), "odom", mount=np.array([0.2, 0.0, 0.0]))
    np.testing.assert_allclose(s.at(5), [1.0, 0.2, np.pi / 2], atol=1e-12)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    p = tmp_path_factory.mktemp("track") / "run.mcap"
    simulate(load_scenario("citrus-following"), 21, p, duration=4.0)
    return p


@pytest.mark.slow
def test_track_a_simulated_run_static_and_with_odometry(run, tmp_path):
    from pomona.io.reader import open_recording

    with open_recording(run) as rec:
        stamps = [s.stamp_ns for s in rec.scans("/scan")]
    tracker = PeopleTracker("torso")
    frames = []
    out = tmp_path / "tracks.csv"
    with TrackOutputs(out, tmp_path / "counts.csv", tmp_path / "tracks.mcap") as o:
        summary = track_recording(run, tracker, lambda s, f: (o.write(s, f), frames.append(f)), progress=False)
    assert summary["scans"] == len(stamps) == len(frames)
    rows = list(csv.reader(open(out)))
    assert tuple(rows[0]) == TRACK_HEADER
    assert {int(r[0]) for r in rows[1:]} <= set(stamps)  # header stamps of the scans
    assert len(rows) > 10  # the worker ahead is tracked
    ids, n = np.unique([int(r[1]) for r in rows[1:]], return_counts=True)
    assert n.max() >= 0.75 * len(stamps)  # one track (the worker ahead) lasts through the run
    assert len(ids) <= 6  # the torso model also takes some trunks for people: they are tracked too
    counts = list(csv.reader(open(tmp_path / "counts.csv")))
    assert tuple(counts[0]) == COUNT_HEADER and len(counts) == len(stamps) + 1
    with open_recording(tmp_path / "tracks.mcap") as rec:
        assert rec.topics["/people/markers"].count == len(stamps)
        assert rec.topics["/people/tracks"].count == len(stamps)
    # the robot moves: tracking in odom gives the same scan-frame positions as the transform of the fixed ones
    tracker = PeopleTracker("torso")
    moving = []
    s2 = track_recording(run, tracker, lambda s, f: moving.append(f), odom_topic="/odom", progress=False)
    assert s2["frame"].startswith("fixed frame") and s2["scans"] > 0.9 * len(stamps)
    moving_ids = {t.id for f in moving for t in f.confirmed()}
    assert len(moving_ids) <= len(ids)  # static trunks stay put in odom: no more fragments than without
    f = next(f for f in reversed(moving) if f.tracks)
    assert [t.id for t in f.tracks_scan] == [t.id for t in f.tracks]
    assert not np.allclose(f.tracks_scan[0].position, f.tracks[0].position)  # the odom frame is not the scan frame


def test_legs_are_paired_when_the_model_says_so():
    cfg = PeopleTrackerConfig(pair_legs=True)
    tracker = PeopleTracker("legs", cfg)
    assert tracker.pairs
    assert not PeopleTracker("torso").pairs


def test_bad_options(run):
    from pomona.errors import InputError

    with pytest.raises(InputError, match="not both"):
        track_recording(run, PeopleTracker("torso"), lambda s, f: None, odom_topic="/odom", fixed_frame="odom",
                        progress=False)
    with pytest.raises(InputError):
        track_recording(run, PeopleTracker("torso"), lambda s, f: None, odom_topic="/nope", progress=False)
