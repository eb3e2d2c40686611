"""The `pomona rows` commands and `pomona sim --navline-csv` as a user runs them."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from pomona.cli.main import app


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_plan_reproduces_the_seed():
    r = run("rows", "plan")
    assert r.exit_code == 0, r.output
    assert "1037.48 mm" in r.output and "4.863 deg/s" in r.output  # seed 004 §2.2.1–2.2.2
    d = json.loads(run("rows", "plan", "--json").output)
    assert d["fov_height_mm"] == pytest.approx(1037.48, abs=0.01)
    assert d["min_roll_speed_deg_s"] == pytest.approx(4.863, abs=0.001)
    slow = json.loads(run("rows", "plan", "--json", "--omega", "3").output)
    assert slow["roll_period_s"] == pytest.approx(20.0)


def test_plan_rejects_bad_input_in_one_line():
    r = run("rows", "plan", "--phi", "200")
    assert r.exit_code == 2 and "phi" in r.output and "Traceback" not in r.output


@pytest.mark.slow
def test_calibrate_on_a_simulated_room_recovers_the_assembly_error(tmp_path):
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import RollingConfig, load_scenario

    bag = tmp_path / "room.mcap"
    simulate(load_scenario("rows-room"), 1, bag, threads=1)
    out, js = tmp_path / "ext.yaml", tmp_path / "cal.json"
    r = run("rows", "calibrate", bag, "--out", out, "--json", js)
    assert r.exit_code == 0, r.output
    assert "converged" in r.output and "error against the simulator's truth" in r.output
    res = json.loads(js.read_text())
    truth = RollingConfig()
    np.testing.assert_allclose(res["extrinsics"]["rpy_deg"][1:], truth.extrinsic_rpy_deg[1:], atol=0.02)
    np.testing.assert_allclose(res["extrinsics"]["xyz_mm"][1:], np.array(truth.extrinsic_xyz[1:]) * 1000, atol=0.5)
    h = res["history"]
    assert h[0]["rotation_deg"] > 0.3 and h[-1]["rotation_deg"] < 0.1 and res["converged"]
    # the YAML is a RowsConfig fragment
    from pomona.config import load_config
    from pomona.rows.config import RowsConfig

    cfg = load_config(RowsConfig, out)
    assert cfg.assembly.extrinsic_rpy_deg[1] == pytest.approx(truth.extrinsic_rpy_deg[1], abs=0.02)
    # an orchard sweep is not a revolution: a clear error
    bad = run("rows", "calibrate", bag, "--out", tmp_path / "x.yaml", "--set", "assembly.min_range=30")
    assert bad.exit_code == 2 and "error" in bad.output


@pytest.mark.slow
def test_sim_exports_the_true_navline_in_the_pipeline_form(tmp_path):
    bag, csv = tmp_path / "c.mcap", tmp_path / "true.csv"
    r = run("sim", "rows-centre", "--out", bag, "--duration", "9", "--navline-csv", csv, "-q")
    assert r.exit_code == 0, r.output
    lines = csv.read_text().splitlines()
    assert lines[0] == "stamp_ns,k,b" and len(lines) == 2  # one sweep ends at 8 s
    stamp, k, b = lines[1].split(",")
    assert int(stamp) == 1_700_000_008_000_000_000
    assert abs(float(k)) < 0.01 and abs(float(b)) < 0.05  # the robot drives the centre line
    r2 = run("sim", "kitchen-counting", "--out", tmp_path / "k.mcap", "--navline-csv", tmp_path / "k.csv")
    assert r2.exit_code == 2 and "rolling" in r2.output
