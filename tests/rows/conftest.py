"""A short simulated rolling-lidar recording shared by the rows tests (two roll sweeps, ~5 s to simulate)."""

from __future__ import annotations

import pytest

from pomona.sim.scenario import RollingConfig

DURATION = 17.5  # sweeps 0–8 s and 8–16 s; the turn at 16 s is confirmed by 16.3 s


def true_extrinsics_overrides() -> list[str]:
    """RowsConfig overrides with the simulator's assembly error (its RollingConfig defaults)."""
    c = RollingConfig()
    return [f"assembly.extrinsic_rpy_deg=[{','.join(map(str, c.extrinsic_rpy_deg))}]",
            f"assembly.extrinsic_xyz=[{','.join(map(str, c.extrinsic_xyz))}]",
            f"assembly.encoder_offset_s={c.encoder_offset_s}"]


@pytest.fixture(scope="session")
def rows_bag(tmp_path_factory):
    """``rows-centre`` at 0.5 m/s for 17.5 s, seed 3."""
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    path = tmp_path_factory.mktemp("rows") / "centre.mcap"
    simulate(load_scenario("rows-centre"), 3, path, duration=DURATION, threads=1)
    return path


@pytest.fixture(scope="session")
def rows_cfg():
    """The pipeline config with the true extrinsics (calibration is tested on its own)."""
    from pomona.config import load_config
    from pomona.rows.config import RowsConfig

    return load_config(RowsConfig, None, true_extrinsics_overrides())
