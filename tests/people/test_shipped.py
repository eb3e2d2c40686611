"""The shipped models load by name, detect on real and simulated scans, and rebuild to the same bytes."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import ModelError
from pomona.people.detector import PersonDetector
from pomona.people.model import PersonModel
from pomona.people.shipped import RANGE_SEEDS, SHIPPED_DIR, TRUNK_SEEDS, build_legs, build_torso, trunk_scenario
from tests.conftest import REAL_DATA


def test_shipped_models_load_by_name():
    torso, legs = PersonModel.load("torso"), PersonModel.load("legs")
    assert torso.kind == legs.kind == "forest"
    assert len(torso.feature_names) == 20 and len(legs.feature_names) == 22
    assert legs.temporal is not None and legs.metadata["target"] == "legs" and legs.gate.min_points == 4
    assert legs.segment.delta == pytest.approx(0.13) and torso.segment.delta == pytest.approx(0.20)
    assert torso.preprocess.fov_min_deg == -90 and legs.preprocess.fov_min_deg is None
    with pytest.raises(ModelError, match="shipped: legs, torso"):
        PersonModel.load("wheels")


@pytest.mark.real
def test_legs_model_on_the_real_demo_bag():
    bag = REAL_DATA / "leg_tracker" / "demos_demo_stationary_simple_environment.bag"
    if not bag.exists():
        pytest.skip("real data absent")
    from pomona.io.reader import open_recording

    det = PersonDetector("legs")
    counts = []
    with open_recording(bag) as rec:
        for i, scan in enumerate(rec.scans("/scan")):
            if i % 10 == 0:
                counts.append(len(det.detect(scan)))
    counts = np.array(counts)
    assert counts.mean() > 0.5  # people walk through this recording
    assert counts.max() < 25  # and the room is not all legs


@pytest.mark.slow
@pytest.mark.real
def test_legs_model_rebuilds_to_the_same_bytes(tmp_path):
    if not (REAL_DATA / "leg_tracker").is_dir():
        pytest.skip("real data absent")
    build_legs(tmp_path / "legs.npz", REAL_DATA)
    assert (tmp_path / "legs.npz").read_bytes() == (SHIPPED_DIR / "legs.npz").read_bytes()


def test_trunk_scenarios_are_reproducible_and_clear_of_the_lane():
    from pomona.sim.scenario import load_scenario

    a, b = trunk_scenario(5), trunk_scenario(5)
    assert a == b and a != trunk_scenario(6)
    plain = load_scenario("citrus-following")
    assert a.clutter[: len(plain.clutter)] == plain.clutter and a.walkers == plain.walkers
    trunks = a.clutter[len(plain.clutter):]
    assert len(trunks) == 30 and all(t.kind == "cylinder" for t in trunks)
    for t in trunks:
        d = t.size[0]
        assert 0.15 <= d <= 1.2 and t.size[2] == 3.0
        assert abs(t.y) - d / 2 >= 1.15 - 1e-9  # the worker walks within ±0.9 m of the lane's centre
        assert abs(t.x - 19.3) >= 1.0 + d / 2 - 1e-9  # clear of the walker crossing the lane
    source = PersonModel.load("torso").metadata["source"]
    assert f"seeds {TRUNK_SEEDS}" in source and source.endswith(f"seeds {tuple(RANGE_SEEDS)}, 20 s each")


@pytest.mark.real
def test_torso_model_rarely_fires_on_real_tree_trunks():
    """benchmarks/bench_trees.py: 0.98 false detections per scan before the trunk runs, 0.11 after, 0.24 with the
    range runs (seeds 13–16, the worker 1.2–5.5 m away: the price of detecting a worker walking away at 3–5 m)."""
    if not (REAL_DATA / "rsise_trees" / "flying-rsise.zip").exists():
        pytest.skip("real data absent")
    from benchmarks.bench_trees import load_scans

    scans = load_scans(REAL_DATA / "rsise_trees" / "flying-rsise.zip")
    det = PersonDetector("torso")
    per_scan = sum(len(det.detect(s)) for s in scans) / len(scans)
    assert per_scan < 0.3


@pytest.mark.slow
def test_torso_model_rebuilds_to_the_same_bytes(tmp_path):
    """Two processes simulate the sixteen runs (half the time on two cores); the bytes must not depend on it."""
    build_torso(tmp_path / "torso.npz", jobs=2)
    assert (tmp_path / "torso.npz").read_bytes() == (SHIPPED_DIR / "torso.npz").read_bytes()
