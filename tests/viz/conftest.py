"""Fixtures of the live-view tests: a short simulated people recording."""

from __future__ import annotations

from pathlib import Path

import pytest

from pomona.io.reader import open_recording

@pytest.fixture(scope="session")
def kitchen_bag(tmp_path_factory) -> Path:
    """``kitchen-counting``, seed 7, 1 s: 40 scans of 1,081 beams, /tf and /tf_static (≈ 1.5 s to simulate)."""
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    path = tmp_path_factory.mktemp("live") / "kitchen.mcap"
    simulate(load_scenario("kitchen-counting"), 7, path, duration=1.0, threads=1)
    return path


@pytest.fixture(scope="session")
def kitchen_scans(kitchen_bag):
    """The recording's scans and their log times, read directly."""
    with open_recording(kitchen_bag) as rec:
        msgs = list(rec.converted("/scan"))
    return [m.msg for m in msgs], [m.log_time_ns for m in msgs]
