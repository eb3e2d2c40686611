"""Closed-loop RGB-D and lidar + camera following in MuJoCo (issue 9), and their CLI.

Floors are set below what the runs measure (``follow-rgbd-similar`` seed 0, 10 s: localisation error
0.02–0.03 m before the first crossing, WT 0 with ReID, CT 0.75), so a regression in the lock, the depth or
the ReID fails them.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from pomona.cli.main import app
from pomona.errors import ConfigError
from pomona.follow import State
from pomona.follow.rgbd.config import RgbdFollowConfig
from pomona.follow.rgbd.frame import RgbdFrame
from pomona.followsim.rgbd_runner import run_follow_rgbd
from pomona.followsim.score import score_run
from pomona.sim.scenario import load_scenario

pytestmark = pytest.mark.slow
runner = CliRunner()


@pytest.fixture(scope="module")
def similar_run():
    """Ten seconds of follow-rgbd-similar, seed 0, the camera alone with online ReID: plain following until the first
    look-alike crosses at ≈ 4.1 s, then the crossings and the crate stack."""
    cfg = RgbdFollowConfig()
    return run_follow_rgbd(load_scenario("follow-rgbd-similar"), 0, duration=10.0, config=cfg), cfg


def test_the_camera_robot_follows_the_worker(similar_run):
    """Until the first crossing it locks on the annotated worker, follows, drives and localises it to a few cm
    (seed: 0.071 m; goal ≤ 0.05 m)."""
    run, cfg = similar_run
    fr = run.frames
    early = np.array(fr.t) < 4.0
    out, tgt = np.array(fr.output_xy)[early], np.array(fr.target_xy)[early]
    err = np.hypot(*(out - tgt).T)
    assert fr.state[0] == State.FOLLOW.value
    assert np.all(np.isfinite(err)) and err.mean() <= 0.05 and err.max() < 0.25
    assert max(run.ticks.true_v) > 0.5
    rep = score_run(run, cfg.follow)
    for key in ("correct_tracking_rate", "collisions", "collisions_while_moving", "ct", "cl", "wt", "wl",
                "loc_error_p95"):
        assert key in rep
    assert rep["loc_error_mean"] <= 0.05


def test_a_blinded_depth_camera_stops_the_robot():
    """Every frame's depth zeroed from 2 s on (a blinded sensor): fail-safe, zero commands, no collision."""
    def blind(i, t, frame):
        return frame if t < 2.0 else RgbdFrame(frame.stamp_ns, frame.rgb, np.zeros_like(frame.depth))

    run = run_follow_rgbd(load_scenario("follow-rgbd"), 0, duration=3.2, frame_filter=blind)
    assert any(s.state is State.FOLLOW and s.command.v > 0 for s in run.steps)  # it was driving before
    late = [s for s in run.steps if s.stamp_ns * 1e-9 - 1.7e9 > 2.05]
    assert late and all(s.state is State.FAILSAFE for s in late)
    assert all(s.command.is_zero for s in late)
    t = np.array(run.ticks.t)
    assert np.all(np.abs(np.array(run.ticks.v)[t > 2.3]) == 0.0)


def test_reid_prevents_wrong_tracking_among_look_alikes(similar_run):
    """follow-rgbd-similar: look-alikes crossing and a crate hiding the worker. With ReID no wrong tracking
    (the tracker alone: WT 0.18 over three seeds, BENCHMARKS.md)."""
    run, cfg = similar_run
    rep = score_run(run, cfg.follow)
    assert rep["wt"] <= 0.02
    assert rep["ct"] >= 0.6
    assert rep["collisions_while_moving"] == 0
    assert any("re-identified" in e or "reappearance" in e for s in run.steps for e in s.events)


def test_rgbd_runner_refuses_a_scenario_without_camera():
    """follow-yard has no camera: a clear ConfigError."""
    with pytest.raises(ConfigError, match="no camera"):
        run_follow_rgbd(load_scenario("follow-yard"), 0, duration=1.0)


def test_cli_follow_sim_with_the_camera_and_a_gallery(tmp_path):
    """`follow gallery sim` then `follow sim --sensor rgbd --gallery`: the named JSON keys and the sensor."""
    g = tmp_path / "g.npz"
    res = runner.invoke(app, ["follow", "gallery", "sim", "follow-rgbd", "--out", str(g)])
    assert res.exit_code == 0, res.output
    assert "2 persons" in res.output and g.exists()
    res = runner.invoke(app, ["follow", "sim", "follow-rgbd", "--sensor", "rgbd", "--gallery", str(g), "--duration", "2",
                              "--json", str(tmp_path / "r.json"), "-q"])
    assert res.exit_code == 0, res.output
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["sensor"] == "rgbd"
    for key in ("correct_tracking_rate", "collisions", "ct", "cl", "wt", "wl", "loc_error_mean"):
        assert key in rep
    assert rep["ct"] > 0.9


def test_cli_fused_and_bad_options(tmp_path):
    """--sensor fused runs and reports; a lidar run refuses camera options; an unknown sensor is an error."""
    res = runner.invoke(app, ["follow", "sim", "follow-rgbd", "--sensor", "fused", "--duration", "2",
                              "--json", str(tmp_path / "f.json"), "-q"])
    assert res.exit_code == 0, res.output
    rep = json.loads((tmp_path / "f.json").read_text())
    assert rep["sensor"] == "fused" and rep["ct"] > 0.5
    res = runner.invoke(app, ["follow", "sim", "follow-rgbd", "--gallery", "x.npz", "--json", str(tmp_path / "x.json")])
    assert res.exit_code == 2 and "--sensor rgbd or fused" in res.output
    res = runner.invoke(app, ["follow", "sim", "follow-rgbd", "--sensor", "sonar", "--json", str(tmp_path / "x.json")])
    assert res.exit_code == 2 and "lidar, rgbd or fused" in res.output
    for args, why in ((["--sensor", "rgbd", "--set", "pursuit.max_speed=1.2"], "--rgbd-set follow."),
                      (["--sensor", "rgbd", "--person", "0"], "give the gallery too"),
                      (["--sensor", "fused", "--init", "detect"], "--init is for --sensor rgbd"),
                      (["--sensor", "rgbd", "--gallery", "g.npz", "--rgbd-set", "reid.enabled=false"],
                       "re-identification on")):
        res = runner.invoke(app, ["follow", "sim", "follow-rgbd", "--json", str(tmp_path / "x.json"), *args])
        assert res.exit_code == 2 and why in res.output, (args, res.output)
    assert not (tmp_path / "x.json").exists()
