"""`follow gallery build | show` (seed 001 §2.2.3: the workers' feature database) as a user runs them."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from pomona.cli.follow_gallery import gallery_app
from pomona.follow.rgbd.gallery import Gallery
from tests.follow.rgbd.onnx_models import BLUE, GREEN, RED, conv_gap_model, conv_weights, scene

runner = CliRunner()


def run(*args):
    """Invoke the gallery app with string arguments."""
    return runner.invoke(gallery_app, [str(a) for a in args])


@pytest.fixture(scope="module")
def photos(tmp_path_factory):
    """ana (4 views, red), ben (4 views, blue), cai (1 view, green): full frames with box sidecars and mm depth."""
    root = tmp_path_factory.mktemp("photos")
    for person, shirt, n in (("ana", RED, 4), ("ben", BLUE, 4), ("cai", GREEN, 1)):
        (root / person).mkdir()
        for k in range(n):
            rgb, depth, (x, y, w, h) = scene(shirt=shirt, brightness=0.7 + 0.2 * k, seed=k)
            Image.fromarray(rgb).save(root / person / f"v{k}.png")
            Image.fromarray(np.round(depth * 1000).astype(np.uint16)).save(root / person / f"v{k}.depth.png")
            (root / person / f"v{k}.box.json").write_text(json.dumps({"x": x, "y": y, "w": w, "h": h}))
    return root


def test_build_prints_persons_and_views_and_warns_for_one_view(photos, tmp_path):
    out = tmp_path / "g.npz"
    res = run("build", photos, "--out", out)
    assert res.exit_code == 0, res.output
    lines = res.stdout.splitlines()
    assert [ln.split() for ln in lines[:3]] == [["ana", "4", "views"], ["ben", "4", "views"], ["cai", "1", "view"]]
    assert f"wrote {out}: 3 persons, 9 views, 294-D huesat" in res.stdout
    assert "warning: person 'cai' has 1 view" in res.stderr
    g = Gallery.load(out)
    assert g.view_counts() == {"ana": 4, "ben": 4, "cai": 1}
    res = run("build", photos, "--out", out)
    assert res.exit_code == 2 and "exists (use --overwrite" in res.stderr
    assert run("build", photos, "--out", out, "--overwrite", "--set", "stripes=4").exit_code == 0
    assert Gallery.load(out).dim == 4 * 49


def test_show_prints_ids_views_embedder_and_the_similarity_matrix(photos, tmp_path):
    out = tmp_path / "g.npz"
    assert run("build", photos, "--out", out).exit_code == 0
    res = run("show", out)
    assert res.exit_code == 0, res.output
    assert "3 persons, 9 views, 294-D" in res.stdout and '"name": "huesat"' in res.stdout
    ids, m = Gallery.load(out).pairwise()
    rows = {ln.split()[0]: ln.split()[1:] for ln in res.stdout.splitlines() if re.match(r"\s+(ana|ben|cai)\s+\d", ln)}
    assert list(rows) == ids
    for i, p in enumerate(ids):
        assert int(rows[p][0]) == Gallery.load(out).view_counts()[p]
        np.testing.assert_allclose([float(v) for v in rows[p][1:]], m[i], atol=5e-4)
    assert m[0, 0] > 0.9 and m[0, 1] < 0.8 and m[2, 2] == pytest.approx(1.0)  # cai: one view, 1 with itself
    assert "most alike:" in res.stdout


def test_build_with_an_onnx_embedder(photos, tmp_path):
    w, b = conv_weights(16)
    model = conv_gap_model(tmp_path / "reid.onnx", w, b)
    out = tmp_path / "onnx.npz"
    res = run("build", photos, "--out", out, "--embedder", "onnx", "--model", model, "--input-size", 32, 64,
              "--mean", 0.5, 0.5, 0.5, "--std", 0.25, 0.25, 0.25)
    assert res.exit_code == 0, res.output
    g = Gallery.load(out)
    assert g.dim == 16 and g.embedder["input_size"] == [32, 64] and g.embedder["mean"] == [0.5, 0.5, 0.5]


def test_errors_are_one_line_and_exit_code_2(photos, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    cases = [
        (("build", tmp_path / "nowhere", "--out", tmp_path / "a.npz"), "nowhere: gallery directory not found"),
        (("build", empty, "--out", tmp_path / "b.npz"), "no person directories"),
        (("build", photos, "--out", tmp_path / "c.npz", "--embedder", "onnx"), "needs --model"),
        (("build", photos, "--out", tmp_path / "d.npz", "--embedder", "sift"), "choose huesat or onnx"),
        (("build", photos, "--out", tmp_path / "e.npz", "--set", "stripes=0"), "stripes"),
        (("show", tmp_path / "missing.npz"), "missing.npz: gallery file not found"),
    ]
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"\x08\x07 this is not a protobuf" * 20)
    cases.append((("build", photos, "--out", tmp_path / "f.npz", "--embedder", "onnx", "--model", junk),
                  "junk.onnx: not a loadable ONNX model"))
    (tmp_path / "nobody").mkdir()
    (tmp_path / "nobody" / "zed").mkdir()
    cases.append((("build", tmp_path / "nobody", "--out", tmp_path / "g.npz"), "person 'zed' has no images"))
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    cases.append((("show", bad), "bad.npz: not a readable gallery"))
    for args, msg in cases:
        res = run(*args)
        assert res.exit_code == 2, (args, res.output)
        assert msg in " ".join(res.stderr.split()), (args, res.stderr)
        assert "Traceback" not in res.output
