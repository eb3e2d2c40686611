"""`pomona people dataset | train | detect` as a user runs them."""

from __future__ import annotations

import csv

import pytest
from typer.testing import CliRunner

from pomona.cli.main import app
from tests.conftest import REAL_DATA

runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli_people")
    for seed in (31, 32):
        res = run("sim", "citrus-following", "--seed", seed, "--duration", "3", "--out", d / f"r{seed}.mcap", "-q")
        assert res.exit_code == 0, res.output
    return d


def test_dataset_train_detect(bags):
    ds = bags / "ds.csv"
    res = run("people", "dataset", bags / "r31.mcap", "--out", ds, "--features", "all")
    assert res.exit_code == 0, res.output
    with open(ds) as fh:
        assert fh.readline().startswith("# pomona segments v2 ")
        header = next(csv.reader(fh))
    assert header[:9] == ["recording", "stamp_ns", "scan", "segment", "label", "cx", "cy", "size", "width"]
    assert len(header) == 29
    model = bags / "forest.npz"
    res = run("people", "train", ds, "--out", model, "--trees", "10")
    assert res.exit_code == 0, res.output
    out = bags / "det.csv"
    res = run("people", "detect", bags / "r32.mcap", "--model", model, "--out", out, "--mcap-out", bags / "det.mcap")
    assert res.exit_code == 0, res.output
    with open(out) as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["stamp_ns", "x", "y", "score"]
    assert len(rows) > 10 and all(float(r[3]) >= 0.5 for r in rows[1:])
    info = run("info", bags / "det.mcap")
    assert "/people/detections" in info.stdout and "geometry_msgs/msg/PoseArray" in info.stdout
    svdd = bags / "svdd.npz"
    res = run("people", "train", ds, "--out", svdd, "--classifier", "svdd", "--features", "gdk", "--max-train", "400")
    assert res.exit_code == 0, res.output


def test_people_errors(bags, tmp_path):
    res = run("people", "detect", bags / "r32.mcap", "--model", tmp_path / "none.npz", "--out", tmp_path / "x.csv")
    assert res.exit_code == 2 and "model file not found" in res.stderr
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    res = run("people", "train", bad, "--out", tmp_path / "m.npz")
    assert res.exit_code == 2 and "not a Pomona segment dataset" in res.stderr
    res = run("people", "dataset", bags / "r31.mcap", "--out", tmp_path / "d.csv", "--labels", "nonsense")
    assert res.exit_code == 2 and "--labels" in res.stderr
    res = run("people", "dataset", bags / "r31.mcap", "--out", tmp_path / "d.csv", "--features", "nope")
    assert res.exit_code == 2 and "unknown feature" in res.stderr


@pytest.mark.real
def test_detect_needs_a_scan_topic_when_there_are_several(bags, tmp_path):
    neg = REAL_DATA / "leg_tracker" / "negative_2.bag"
    if not neg.exists():
        pytest.skip("real data absent")
    ds = tmp_path / "legs.csv"
    pos = REAL_DATA / "leg_tracker" / "positive_2_extracted.bag"
    res = run("people", "dataset", pos, "--labels", "topic", "--features", "arras", "--out", ds,
              "--set", "segment.delta=0.13", "--set", "preprocess.fov_min_deg=null", "--set", "preprocess.fov_max_deg=null")
    assert res.exit_code == 0 and "(116 positive)" in res.stdout
    model = tmp_path / "legs.npz"
    assert run("people", "train", ds, "--out", model, "--trees", "5").exit_code == 0
    res = run("people", "detect", neg, "--model", model, "--out", tmp_path / "d.csv")
    assert res.exit_code == 2 and "/left_scan" in res.stderr and "--scan-topic" in res.stderr
    res = run("people", "detect", neg, "--model", model, "--out", tmp_path / "d.csv", "--scan-topic", "/left_scan")
    assert res.exit_code == 0 and "435 scans" in res.stdout


def test_eval_and_combos(bags, tmp_path):
    import json

    ds = tmp_path / "ds.csv"
    assert run("people", "dataset", bags / "r31.mcap", bags / "r32.mcap", "--out", ds, "--features", "torso").exit_code == 0
    rep, sc = tmp_path / "rep.json", tmp_path / "scores.csv"
    res = run("people", "eval", ds, "--json", rep, "--scores-out", sc, "--split", "loro", "--trees", "10")
    assert res.exit_code == 0, res.output
    report = json.loads(rep.read_text())
    assert report["split"] == "loro" and len(report["folds"]) == 2
    pooled = report["pooled"]
    assert {"accuracy", "precision", "recall", "f1", "auc", "tp", "fp", "tn", "fn"} <= set(pooled)
    with open(sc) as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["label", "score", "pred"] and len(rows) - 1 == pooled["n"]
    # anyone can recompute the metrics from the scores file
    from pomona.metrics.classification import roc_auc

    labels = [int(r[0]) for r in rows[1:]]
    scores = [float(r[1]) for r in rows[1:]]
    assert roc_auc(labels, scores) == pytest.approx(pooled["auc"], abs=1e-6)
    table, png = tmp_path / "combos.csv", tmp_path / "roc.png"
    res = run("people", "combos", ds, "--out", table, "--png", png, "--max-train", "150")
    assert res.exit_code == 0, res.output
    with open(table) as fh:
        combos = list(csv.reader(fh))
    assert combos[0] == ["combo", "features", "train_accuracy", "test_accuracy", "auc"] and len(combos) == 64
    aucs = [float(r[4]) for r in combos[1:]]
    assert aucs == sorted(aucs, reverse=True)
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.real
@pytest.mark.slow
def test_temporal_legs_workflow(tmp_path):
    legs = REAL_DATA / "leg_tracker"
    if not legs.is_dir():
        pytest.skip(f"real data not found at {legs}")
    stages = ["--set", "segment.delta=0.13", "--set", "preprocess.fov_min_deg=null", "--set", "preprocess.fov_max_deg=null"]
    pos, neg = tmp_path / "pos.parquet", tmp_path / "neg.csv"
    res = run("people", "dataset", legs / "positive_1_extracted.bag", "--labels", "topic", "--unlabelled", "ignore",
              "--features", "legs", "--out", pos, *stages)
    assert res.exit_code == 0 and "unlabelled" in res.output, res.output
    res = run("people", "dataset", legs / "negative_2.bag", "--labels", "negative", "--scan-topic", "/left_scan",
              "--features", "legs", "--out", neg, *stages)
    assert res.exit_code == 0, res.output
    model = tmp_path / "legs.npz"
    res = run("people", "train", pos, neg, "--out", model, "--trees", 5, "--gate", "legs", "--class-weight", "none",
              "--threshold", "best-f1", "--temporal", "--unlabelled-as-negative", "--inner-split", "blocks")
    assert res.exit_code == 0 and "temporal" in res.output, res.output
    res = run("people", "eval", pos, neg, "--model", model, "--json", tmp_path / "r.json", "--scores-out", tmp_path / "s.csv")
    assert res.exit_code == 0, res.output
    import json

    r = json.loads((tmp_path / "r.json").read_text())
    assert r["temporal"] and r["pooled"]["f1"] > 0.8  # in-sample: a sanity check, not a benchmark
    res = run("people", "eval", pos, neg, "--split", "blocks:3", "--trees", 5, "--gate", "legs", "--temporal",
              "--unlabelled-as-negative", "--json", tmp_path / "cv.json")
    assert res.exit_code == 0, res.output
    res = run("people", "train", pos, "--out", model, "--threshold", "best", "--trees", 2)
    assert res.exit_code == 2 and "best-f1" in res.output
