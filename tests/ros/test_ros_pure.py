"""The ROS front ends' pure parts, without ROS: scan checks, parameters ↔ configs, the live pose rule."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import ConfigError
from pomona.ros.checks import ScanIntake, beam_count_problem, frame_problem, invalid_fraction
from pomona.ros.params import build_config, flatten, from_parameter, to_parameter
from pomona.ros.poses import LivePoses, PoseGate
from pomona.tracking.pipeline import PeopleTrackerConfig
from pomona.tracking.poses import PoseSeries
from pomona.types import LaserScan, Odometry, Pose3D


def _msg(scan_msg, n=201, **kw):
    return scan_msg(np.full(n, 2.0, np.float32), **kw)


def test_beam_count_must_agree_with_the_angles(scan_msg):
    """201 ranges over −1…1 rad by 0.01 is right (± one beam for angle_max conventions); 150 or 0 is not."""
    assert beam_count_problem(_msg(scan_msg)) == ""
    assert beam_count_problem(_msg(scan_msg, n=200)) == ""
    assert "150 ranges" in beam_count_problem(_msg(scan_msg, n=150)) and "201 beams" in beam_count_problem(_msg(scan_msg, n=150))
    assert beam_count_problem(_msg(scan_msg, n=0)) == "LaserScan has no ranges"
    assert "not finite" in beam_count_problem(_msg(scan_msg, angle_increment=float("nan")))


def test_frame_checks():
    """An empty frame is refused; a wrong frame is named; '' accepts any; a leading slash is ignored."""
    assert "empty" in frame_problem("", "")
    assert frame_problem("laser", "") == "" and frame_problem("/laser", "laser") == ""
    assert "'front'" in frame_problem("front", "laser")


def test_intake_takes_the_first_layout_and_frame(scan_msg, header):
    """After the first scan, another frame or beam count is refused with the reason; the state is explicit."""
    intake = ScanIntake()
    scan = intake.take(_msg(scan_msg))
    assert isinstance(scan, LaserScan) and intake.expected_frame == "laser" and intake.first is scan
    with pytest.raises(ValueError, match="not 'laser'"):
        intake.take(_msg(scan_msg, header=header(frame_id="other")))
    with pytest.raises(ValueError, match="first scan had 201"):
        intake.take(_msg(scan_msg, n=101, angle_increment=0.02))
    with pytest.raises(ValueError, match="intensities"):
        intake.take(scan_msg(np.ones(201, np.float32), intensities=np.ones(3, np.float32)))
    assert intake.take(_msg(scan_msg)).n_beams == 201


def test_invalid_fraction_counts_nan_inf_and_out_of_range():
    """Two of five beams NaN/inf, one beyond range_max: 60 % invalid."""
    s = LaserScan(np.array([1, np.nan, np.inf, 50, 2], np.float32), -0.1, 0.05, 0.1, 10.0)
    assert invalid_fraction(s) == pytest.approx(0.6)


def test_config_flattens_to_parameters_and_back():
    """Every leaf is a dotted parameter; scalars stay, nested lists become YAML text and come back."""
    cfg = PeopleTrackerConfig()
    names = {k: v for k, v, _ in flatten(cfg)}
    assert names["tracker.max_coast_s"] == cfg.tracker.max_coast_s and names["pair_legs"] is None
    assert to_parameter([[0.0, 1.0], [2.0, 3.0]]) == "[[0.0, 1.0], [2.0, 3.0]]"
    assert from_parameter("[[0, 0], [1, 0], [1, 1]]", None) == [[0, 0], [1, 0], [1, 1]]
    got = build_config(PeopleTrackerConfig, overrides=["tracker.max_coast_s=2.5"],
                       changed={"zone": "[[0, 0], [2, 0], [2, 2]]", "stitch.enabled": False}
                       if "stitch.enabled" in names else {"zone": "[[0, 0], [2, 0], [2, 2]]"})
    assert got.tracker.max_coast_s == 2.5 and got.zone == [[0, 0], [2, 0], [2, 2]]


def test_config_parameters_are_validated_with_the_cli_messages(tmp_path):
    """An unknown parameter or a bad value is one ConfigError naming it; a YAML file is read as --config."""
    with pytest.raises(ConfigError, match="unknown parameter config.tracker.nope"):
        build_config(PeopleTrackerConfig, changed={"tracker.nope": 1})
    with pytest.raises(ConfigError, match="max_pair_distance"):
        build_config(PeopleTrackerConfig, changed={"max_pair_distance": -1.0})
    f = tmp_path / "c.yaml"
    f.write_text("tracker:\n  max_coast_s: 0.7\n")
    assert build_config(PeopleTrackerConfig, config_file=str(f)).tracker.max_coast_s == 0.7


def _odom(t_ns, x, y, yaw):
    return Odometry(int(t_ns), "odom", "base_link", Pose3D(np.array([x, y, 0.0]), np.array([0, 0, np.sin(yaw / 2), np.cos(yaw / 2)])),
                    np.zeros(3), np.zeros(3))


class _Scan:
    def __init__(self, t):
        self.stamp_ns = int(t)


def test_pose_gate_gives_the_offline_poses():
    """Scans and odometry interleaved as they arrive live: every pose equals the offline PoseSeries' (or both None)."""
    rng = np.random.default_rng(3)
    t_odom = np.cumsum(rng.uniform(15e6, 25e6, 120)).astype(np.int64) + 10**9
    path = np.c_[np.cumsum(rng.normal(0.01, 0.002, 120)), np.cumsum(rng.normal(0, 0.002, 120)),
                 np.cumsum(rng.normal(0.05, 0.01, 120))]  # yaw winds past ±π
    mount = np.array([0.2, 0.0, 0.1])
    offline = PoseSeries(t_odom, path, "odom", 0.2, mount)
    t_scans = np.arange(t_odom[0] - 300_000_000, t_odom[-1] + 400_000_000, 66_000_000)
    gate = PoseGate(LivePoses(0.2, keep_s=10.0, mount=mount))
    got, now = {}, 0.0
    # scans arrive 5 ms after their stamp, odometry 25 ms after its own: a scan usually waits for the next odometry
    events = sorted([(t + 5_000_000, "scan", t) for t in t_scans] + [(t + 25_000_000, "odom", k) for k, t in enumerate(t_odom)])
    for when, kind, v in events:
        now = when * 1e-9
        out = gate.add_scan(_Scan(v), now) if kind == "scan" else gate.add_odometry(_odom(t_odom[v], *path[v]))
        out += gate.expire(now)
        got.update({s.stamp_ns: p for s, p, _ in out})
    got.update({s.stamp_ns: p for s, p, _ in gate.expire(now + 1.0)})
    assert len(got) == len(t_scans) and len(gate) == 0
    for t in t_scans:
        want = offline.at(int(t))
        if want is None:
            assert got[int(t)] is None
        else:
            assert got[int(t)] is not None and np.allclose(got[int(t)], want, atol=1e-9)
    assert sum(p is None for p in got.values()) >= 2  # the scans far before and after the odometry


def test_pose_gate_static_passes_scans_through():
    """Without odometry every scan comes out at once with pose None."""
    gate = PoseGate(None)
    assert gate.add_scan(_Scan(5), 0.0)[0][1] is None and gate.static


def test_defaults_derived_from_other_fields_follow_the_parameters():
    """A trellis given as a parameter re-derives the HSMM spacing (V 1.5 m → I 0.75 m), and one slice width set
    as a parameter sets the other, as `--set` does, also after a first pass through a config file's values."""
    from pomona.trunks.pipeline import TrunkPipelineConfig

    first = build_config(TrunkPipelineConfig)
    assert first.hsmm.mean_spacing_m == 1.5
    got = build_config(TrunkPipelineConfig, base=first, changed={"trellis": "I", "hough.slice_width_m": 0.1})
    assert got.hsmm.mean_spacing_m == 0.75 and got.hsmm.slice_width_m == 0.1
    pinned = build_config(TrunkPipelineConfig, overrides=["hsmm.mean_spacing_m=1.2"])
    assert build_config(TrunkPipelineConfig, base=pinned, changed={"trellis": "I"}).hsmm.mean_spacing_m == 1.2
