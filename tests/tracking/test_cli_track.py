"""`pomona people track` as a user runs it on a real leg-height recording."""

from __future__ import annotations

import csv

import pytest
from typer.testing import CliRunner

from pomona.cli.main import app
from tests.conftest import REAL_DATA

DEMO = REAL_DATA / "leg_tracker" / "demos_demo_stationary_simple_environment.bag"
runner = CliRunner()


@pytest.mark.real
def test_track_with_the_shipped_legs_model(tmp_path):
    if not DEMO.is_file():
        pytest.skip(f"real data not found at {DEMO}")
    out, counts, mcap = tmp_path / "tracks.csv", tmp_path / "counts.csv", tmp_path / "tracks.mcap"
    res = runner.invoke(app, ["people", "track", str(DEMO), "--model", "legs", "--out", str(out), "--counts-out",
                              str(counts), "--mcap-out", str(mcap), "--set", "line=[[1.0,-3.0],[1.0,3.0]]"])
    assert res.exit_code == 0, res.output
    rows = list(csv.reader(open(out)))
    assert rows[0] == ["stamp_ns", "track_id", "x", "y"] and len(rows) > 100
    xy = [(float(r[2]), float(r[3])) for r in rows[1:]]
    assert all(abs(x) < 30 and abs(y) < 30 for x, y in xy)
    c = list(csv.reader(open(counts)))
    assert c[0][:3] == ["stamp_ns", "present", "unique"] and int(c[-1][2]) >= 1
    assert mcap.stat().st_size > 0


def test_track_errors_are_one_line(tmp_path):
    res = runner.invoke(app, ["people", "track", str(tmp_path / "none.bag"), "--model", "legs", "--out",
                              str(tmp_path / "t.csv")])
    assert res.exit_code == 2 and "none.bag" in res.output and "Traceback" not in res.output
    res = runner.invoke(app, ["people", "track", str(tmp_path / "none.bag"), "--model", "legs", "--out",
                              str(tmp_path / "t.csv"), "--set", "tracker.nope=1"])
    assert res.exit_code == 2 and "nope" in res.output


def test_bad_zone_and_line_are_one_line_errors(tmp_path):
    for setting, words in (("zone=[[0,0],[1,1]]", "three finite [x, y] vertices"),
                           ("line=[[0,0],[0,0]]", "two different finite points")):
        res = runner.invoke(app, ["people", "track", str(tmp_path / "none.bag"), "--model", "legs", "--out",
                                  str(tmp_path / "t.csv"), "--set", setting])
        assert res.exit_code == 2 and words in res.output and "Traceback" not in res.output, res.output
