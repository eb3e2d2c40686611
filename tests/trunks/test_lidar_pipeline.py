"""The lidar-only trunk pipeline (seed 003 §3): synthetic rows, bad input, and a simulated apple-v-trellis run."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from typer.testing import CliRunner

from pomona.config import ConfigModel
from pomona.errors import InputError
from pomona.trunks.assemble import RowCloud, RowPass
from pomona.trunks.evaluate import TrunkScore, match_along_row, truth_along_row
from pomona.trunks.pipeline import TrunkPipelineConfig, detect_trunks

NEAR = (2.0, 9.5, 1.5)  # near-face trunks: first, last, spacing (seed 003 §4: 1.5 m per V face)


def synthetic_v_row(rng, *, trunks=True, index=0) -> RowCloud:
    """A V-trellis row scanned from the left: ground, two faces 0.5 m apart at the ground, trunks, crowns."""
    parts = []  # (s, across, z)
    n = 40000
    parts.append((rng.uniform(0, 12, n), rng.uniform(0.5, 4.0, n), rng.normal(0, 0.01, n)))  # ground
    if trunks:
        for face, (first, last) in ((1.75, NEAR[:2]), (2.25, (NEAR[0] + 0.75, NEAR[1] - 0.75))):
            for x in np.arange(first, last + 1e-9, NEAR[2]):
                h = np.tile(np.arange(0.0, 0.6, 0.02), 12)  # a return every 2 cm up the trunk, 12 scans
                parts.append((x + rng.uniform(-0.03, 0.03, h.size), np.full(h.size, face), h))
    for face, sign in ((1.75, -1), (2.25, 1)):  # foliage above 0.7 m, leaning out
        m = 8000
        h = rng.uniform(0.7, 2.2, m)
        parts.append((rng.uniform(0, 12, m), face + sign * h * 0.3 + rng.normal(0, 0.1, m), h))
    s, a, z = (np.concatenate(v) for v in zip(*parts))
    return RowCloud(RowPass(index, 0, 1, 0.0, np.array([0.0, 0.0]), 12.0), s, a, z, 1)


def test_synthetic_v_row_finds_the_near_face_trunks():
    row = synthetic_v_row(np.random.default_rng(0))
    res = detect_trunks([row])
    truth = np.arange(*NEAR[:2], NEAR[2]).tolist() + [NEAR[1]]
    score = match_along_row(res.along, np.array(truth), 0.05)
    assert score.tp == len(truth) and score.fp == 0, (res.along, truth)
    np.testing.assert_allclose(res.trunks[:, 2], 1.75, atol=0.05)  # across = y (scanned to the left, heading +x)
    assert res.trunks[:, 0].tolist() == [0] * len(truth) and res.frame == "map"
    assert set(res.timings) == {"ground", "faces", "hough", "hsmm", "place"}


def test_i_trellis_skips_face_segmentation():
    row = synthetic_v_row(np.random.default_rng(1))
    cfg = TrunkPipelineConfig(trellis="I")
    assert cfg.hsmm.mean_spacing_m == 0.75  # the I-trellis spacing (§4) when not set
    res = detect_trunks([row], cfg)
    both = np.sort(np.concatenate((np.arange(2.0, 9.51, 1.5), np.arange(2.75, 8.76, 1.5))))
    assert match_along_row(res.along, both, 0.05).accuracy >= 0.9  # both faces' trunks, 0.75 m apart along the row
    assert "faces" not in res.timings or res.timings["faces"] < 1e-3


def test_a_row_without_trunks_gives_no_trunks():
    res = detect_trunks([synthetic_v_row(np.random.default_rng(2), trunks=False)])
    assert len(res.trunks) == 0 and not res.skipped  # decoded row-end only: the documented fallback


def test_empty_rows_are_skipped_and_all_empty_is_an_error():
    good = synthetic_v_row(np.random.default_rng(3))
    empty = RowCloud(RowPass(1, 2, 3, 0.0, np.zeros(2), 5.0), np.zeros(0), np.zeros(0), np.zeros(0), 1)
    res = detect_trunks([good, empty])
    assert res.skipped == [(1, "no points within range")] and len(res.trunks) > 0
    with pytest.raises(InputError, match="no row could be processed"):
        detect_trunks([empty])
    sparse = RowCloud(RowPass(2, 0, 1, 0.0, np.zeros(2), 1.0), np.arange(5.0), np.ones(5), np.zeros(5), 1)
    with pytest.raises(InputError, match="row 2: no window"):
        detect_trunks([sparse])


def test_config_rejects_unknown_keys_and_mismatched_slices():
    assert issubclass(TrunkPipelineConfig, ConfigModel)
    with pytest.raises(ValueError):
        TrunkPipelineConfig.model_validate({"hough": {"bogus": 1}})
    # one slice width: set either and the other follows; set both differently and it is an error
    assert TrunkPipelineConfig.model_validate({"hough": {"slice_width_m": 0.1}}).hsmm.slice_width_m == 0.1
    assert TrunkPipelineConfig.model_validate({"hsmm": {"slice_width_m": 0.08}}).hough.slice_width_m == 0.08
    with pytest.raises(ValueError, match="slice_width"):
        TrunkPipelineConfig.model_validate({"hough": {"slice_width_m": 0.1}, "hsmm": {"slice_width_m": 0.05}})
    assert TrunkPipelineConfig().hsmm.mean_spacing_m == 1.5
    assert TrunkPipelineConfig.model_validate({"hsmm": {"mean_spacing_m": 1.2}}).hsmm.mean_spacing_m == 1.2


def test_match_along_row_is_one_to_one():
    assert match_along_row(np.array([1.0, 1.01, 2.2]), np.array([1.0, 2.0]), 0.05) == TrunkScore(2, 3, 1)
    assert match_along_row(np.zeros(0), np.zeros(0)).accuracy == 1.0


# ------------------------------------------------------------------ recordings
def test_a_recording_without_poses_is_an_input_error(tmp_path):
    from pomona.io import to_ros
    from pomona.io.writer import BagWriter
    from pomona.trunks.recording import assemble_recording
    from pomona.types import LaserScan

    path = tmp_path / "scans_only.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/scan", "sensor_msgs/msg/LaserScan")
        for k in range(3):
            scan = LaserScan(np.full(10, 2.0), -1.0, 0.2, 0.05, 30.0, stamp_ns=k * 10**7, frame_id="laser")
            bag.write("/scan", k * 10**7, to_ros.laserscan_msg(scan))
    with pytest.raises(InputError, match="no vehicle poses"):
        assemble_recording(path)
    from pomona.cli.main import app

    res = CliRunner().invoke(app, ["trunks", "detect", str(path), "--out", str(tmp_path / "t.csv")])
    assert res.exit_code == 2 and "no vehicle poses" in res.output


@pytest.fixture(scope="module")
def v_trellis_run(tmp_path_factory):
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    path = tmp_path_factory.mktemp("trunks") / "v.mcap"
    simulate(load_scenario("apple-v-trellis"), 7, path, duration=20.0)  # 10 m of row at 0.5 m/s
    return path


@pytest.mark.slow
def test_simulated_v_trellis_run_end_to_end(v_trellis_run, tmp_path):
    from pomona.cli.main import app
    from pomona.trunks.pipeline import detect_recording
    from pomona.trunks.recording import read_truth_trees

    res, rows = detect_recording(v_trellis_run, pose_topic="/truth/pose")  # the seed's GPS/INS: exact here
    assert len(rows) == 1 and res.frame == "map"
    truth = truth_along_row(read_truth_trees(v_trellis_run)[:, 2:4], rows[0])
    score = match_along_row(res.along, truth, 0.05)
    assert score.trees >= 5
    # measured (seed 7, 20 s): 6 trees, 7 found, 5 TP, 2 FP (83 %); the floor is below that
    assert score.accuracy >= 0.66 and score.fp <= 3, score
    out = tmp_path / "trunks.csv"
    cli = CliRunner().invoke(app, ["trunks", "detect", str(v_trellis_run), "--out", str(out), "--pose-topic",
                                   "/truth/pose", "--timing"])
    assert cli.exit_code == 0, cli.output
    rows_csv = list(csv.reader(open(out)))
    assert rows_csv[0] == ["row", "x", "y"] and len(rows_csv) == len(res.trunks) + 1
    np.testing.assert_allclose(np.array(rows_csv[1:], float), res.trunks, atol=1e-4)
    assert "stage times" in cli.output
    ins = CliRunner().invoke(app, ["trunks", "detect", str(v_trellis_run), "--out", str(tmp_path / "i.csv")])
    assert ins.exit_code == 0 and "frame map" in ins.output  # default: of /odom and /ins, the one in map (GPS/INS)
    odo = CliRunner().invoke(app, ["trunks", "detect", str(v_trellis_run), "--out", str(tmp_path / "o.csv"),
                                   "--odom-topic", "/odom"])
    assert odo.exit_code == 0 and "frame odom" in odo.output
