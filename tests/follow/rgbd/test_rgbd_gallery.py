"""The ReID gallery (seed 001 §2.2.3, Figures 11 and 14): matching, files, building from photographs."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from PIL import Image

from pomona.errors import InputError, ModelError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.embed import HueSatConfig, HueSatEmbedder
from pomona.follow.rgbd.gallery import Gallery, GalleryWarning, build_gallery_from_dir
from tests.follow.rgbd.onnx_models import BLUE, GREEN, RED, scene

E = np.eye(4, dtype=np.float32)
DESC = {"name": "test", "dim": 4}


def hand_gallery() -> Gallery:
    """a: e0 and (e0+e1)/√2; b: e1; c: e2."""
    g = Gallery(DESC, 4)
    g.add("a", E[0])
    g.add("a", E[0] + E[1])
    g.add("b", E[1])
    g.add("c", E[2] * 3.0)  # stored normalised
    return g


def unit(v):
    v = np.asarray(v, np.float32)
    return v / np.linalg.norm(v)


def test_identify_takes_the_max_over_every_view_and_names_the_runner_up():
    g = hand_gallery()
    assert g.persons == ["a", "b", "c"] and g.view_counts() == {"a": 2, "b": 1, "c": 1}
    np.testing.assert_allclose(g.views("c"), [E[2]])
    m = g.identify(E[0])
    assert (m.person, m.similarity) == ("a", pytest.approx(1.0))
    assert m.runner_up == "b" and m.runner_up_similarity == pytest.approx(0.0)  # b and c tie at 0: by id
    q = unit([0.2, 1.0, 0.1, 0.0])  # nearest b (cos 0.976); a's best view (e0+e1)/√2 gives 0.832
    m = g.identify(q)
    assert m.person == "b" and m.similarity == pytest.approx(1.0 / np.sqrt(1.05), abs=1e-6)
    assert m.runner_up == "a" and m.runner_up_similarity == pytest.approx(1.2 / np.sqrt(2 * 1.05), abs=1e-6)
    assert m.margin == pytest.approx(m.similarity - m.runner_up_similarity)
    assert g.similarity(q, "c") == pytest.approx(0.1 / np.sqrt(1.05), abs=1e-6)
    one = Gallery(DESC, 4)
    one.add("solo", E[3])
    assert one.identify(E[3]).runner_up is None and one.identify(E[3]).runner_up_similarity == -1.0


def test_pairwise_is_max_across_persons_and_min_within_a_person():
    ids, m = hand_gallery().pairwise()
    assert ids == ["a", "b", "c"]
    s = 1 / np.sqrt(2)
    np.testing.assert_allclose(m, [[s, s, 0], [s, 1, 0], [0, 0, 1]], atol=1e-6)


def test_bad_embeddings_and_an_empty_gallery_are_model_errors():
    g = hand_gallery()
    with pytest.raises(ModelError, match=r"shape \(5,\).*\(4,\)"):
        g.add("a", np.ones(5))
    with pytest.raises(ModelError, match="not finite"):
        g.identify(np.array([np.nan, 0, 0, 1]))
    with pytest.raises(ModelError, match="zero"):
        g.add("b", np.zeros(4))
    with pytest.raises(ModelError, match=r"\(4, 1\)"):
        g.identify(np.ones((4, 1)))
    with pytest.raises(ModelError, match="'zed' is not in the gallery"):
        g.similarity(E[0], "zed")
    empty = Gallery(DESC, 4)
    with pytest.raises(ModelError, match="empty"):
        empty.identify(E[0])
    with pytest.raises(ModelError, match="empty"):
        empty.save("never.npz")


def test_save_and_load_round_trip_with_plain_arrays_and_json_metadata(tmp_path):
    g = hand_gallery()
    path = g.save(tmp_path / "g.npz")
    with np.load(path, allow_pickle=False) as npz:
        assert sorted(npz.files) == ["metadata", "views"]
        assert npz["views"].dtype == np.float32 and npz["views"].shape == (4, 4)
        meta = json.loads(str(npz["metadata"][()]))
    assert meta["schema_version"] == 1 and meta["persons"] == ["a", "b", "c"] and meta["views_per_person"] == [2, 1, 1]
    assert meta["embedder"] == DESC and meta["created_by"].startswith("pomona ")
    back = Gallery.load(path)
    assert back.view_counts() == g.view_counts() and back.embedder == g.embedder and back.dim == 4
    for p in g.persons:
        np.testing.assert_array_equal(back.views(p), g.views(p))
    q = unit([0.2, 1.0, 0.1, 0.0])
    assert back.identify(q) == g.identify(q)


def _write_npz(path, views, meta):
    np.savez(path, views=views, metadata=np.array(json.dumps(meta)))
    return path


def test_load_refuses_bad_files_with_the_file_named(tmp_path):
    good = hand_gallery().save(tmp_path / "good.npz")
    with np.load(good) as npz:
        views, meta = npz["views"], json.loads(str(npz["metadata"][()]))
    with pytest.raises(ModelError, match="missing.npz: gallery file not found"):
        Gallery.load(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"\x00garbage" * 50)
    with pytest.raises(ModelError, match="junk.npz: not a readable gallery"):
        Gallery.load(junk)
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good.read_bytes()[:300])
    with pytest.raises(ModelError, match="cut.npz"):
        Gallery.load(cut)
    cases = {
        "schema version 2": (views, {**meta, "schema_version": 2}),
        r"float32 \(4, 4\)": (views[:3], meta),
        "NaN or inf": (np.where(np.eye(4, dtype=bool), np.nan, views).astype(np.float32), meta),
        "unit vectors": (views * 2, meta),
        "lacks 'dim'": (views, {k: v for k, v in meta.items() if k != "dim"}),
        "at least one view": (views, {**meta, "views_per_person": [4, 0, 0]}),
        "same length": (views, {**meta, "persons": ["a", "b"]}),
    }
    for i, (msg, (v, m)) in enumerate(cases.items()):
        with pytest.raises(ModelError, match=msg):
            Gallery.load(_write_npz(tmp_path / f"bad{i}.npz", v, m))
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, views=views, metadata=np.array([{"evil": 1}], dtype=object))
    with pytest.raises(ModelError, match="pickled.npz: not a readable gallery"):
        Gallery.load(pickled)  # object arrays need pickle: refused


def test_check_embedder_says_what_differs():
    g = Gallery.for_embedder(HueSatEmbedder())
    g.check_embedder(HueSatEmbedder())  # the same: fine
    with pytest.raises(ModelError, match="196-D embeddings; the gallery holds 294-D"):
        g.check_embedder(HueSatEmbedder(HueSatConfig(stripes=4)))
    with pytest.raises(ModelError, match=r"min_value \(20 here, 30 in the gallery\)"):
        g.check_embedder(HueSatEmbedder(HueSatConfig(min_value=20)))


def test_fewer_than_four_views_warns_and_one_view_still_works():
    g = hand_gallery()
    with pytest.warns(GalleryWarning) as rec:
        msgs = g.warn_short()
    assert len(msgs) == 3 and [str(w.message) for w in rec] == msgs
    assert msgs[0].startswith("person 'a' has 2 views;") and msgs[1].startswith("person 'b' has 1 view;")
    assert g.short_persons(2) == {"b": 1, "c": 1}
    assert g.identify(E[1]).person == "b"


# ----------------------------------------------------------------------------- building from a folder


def _save_scene(folder, name, *, depth_kind=None, with_box=True, fmt="png", **kw):
    rgb, depth, box = scene(**kw)
    folder.mkdir(parents=True, exist_ok=True)
    if with_box:
        Image.fromarray(rgb).save(folder / f"{name}.{fmt}")
        x, y, w, h = box
        (folder / f"{name}.box.json").write_text(json.dumps({"x": x, "y": y, "w": w, "h": h}))
    else:  # a person crop: the whole image is the person
        x, y, w, h = box
        rgb, depth = rgb[y:y + h, x:x + w], depth[y:y + h, x:x + w]
        Image.fromarray(rgb).save(folder / f"{name}.{fmt}")
    if depth_kind == "npy":
        np.save(folder / f"{name}.depth.npy", depth.astype(np.float32))
    elif depth_kind == "png":
        Image.fromarray(np.round(depth * 1000).astype(np.uint16)).save(folder / f"{name}.depth.png")
    return rgb, depth, box


def test_build_from_a_folder_of_views_with_boxes_depth_and_crops(tmp_path):
    root = tmp_path / "workers"
    emb = HueSatEmbedder()
    rgb, depth, box = _save_scene(root / "alice", "front", depth_kind="png", seed=1)
    _save_scene(root / "alice", "back", depth_kind="npy", seed=2, brightness=0.8)
    _save_scene(root / "alice", "left", with_box=False, seed=3)
    _save_scene(root / "alice", "right", fmt="jpg", seed=4)
    _save_scene(root / "bob", "front", shirt=BLUE, seed=5)
    (root / ".hidden").mkdir()
    (root / "notes.txt").write_text("not a person")
    with pytest.warns(GalleryWarning, match="'bob' has 1 view"):
        g = build_gallery_from_dir(root, emb)
    assert g.view_counts() == {"alice": 4, "bob": 1}  # front.depth.png is depth, not a fifth view
    # the first sorted view of alice is back.png, then front.png: front's view is its rgb, mm depth and box
    depth_mm = np.round(depth * 1000).astype(np.uint16).astype(np.float32) / 1000
    np.testing.assert_allclose(g.views("alice")[1], emb.embed(rgb, depth_mm, Box.from_xywh(box)), atol=1e-6)
    q_rgb, q_depth, q_box = scene(seed=11, brightness=1.2)
    m = g.identify(emb.embed(q_rgb, q_depth, Box.from_xywh(q_box)))
    assert m.person == "alice" and m.similarity > 0.95 and m.runner_up == "bob" and m.runner_up_similarity < 0.8
    g.check_embedder(emb)


def test_build_errors_name_the_directory_or_file(tmp_path):
    emb = HueSatEmbedder()
    with pytest.raises(InputError, match="nowhere: gallery directory not found"):
        build_gallery_from_dir(tmp_path / "nowhere", emb)
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no person directories"):
        build_gallery_from_dir(tmp_path / "empty", emb)
    root = tmp_path / "r1"
    _save_scene(root / "alice", "a")
    (root / "carol").mkdir()
    (root / "carol" / "x.depth.png").write_bytes(b"")
    with pytest.raises(InputError, match="carol: person 'carol' has no images"):
        build_gallery_from_dir(root, emb)
    root = tmp_path / "r2"
    (root / "dave").mkdir(parents=True)
    (root / "dave" / "broken.png").write_bytes(b"\x89PNG not really")
    with pytest.raises(InputError, match="broken.png: not a readable image"):
        build_gallery_from_dir(root, emb)
    root = tmp_path / "r3"
    _save_scene(root / "erin", "a")
    (root / "erin" / "a.box.json").write_text('{"x": 1, "y": 2}')
    with pytest.raises(InputError, match=r"a.box.json: expected"):
        build_gallery_from_dir(root, emb)
    (root / "erin" / "a.box.json").write_text('{"x": 1, "y": 2, "w": 0, "h": 5}')
    with pytest.raises(InputError, match="a.box.json: box .* has no area"):
        build_gallery_from_dir(root, emb)
    root = tmp_path / "r4"
    _save_scene(root / "finn", "a", with_box=False)
    np.save(root / "finn" / "a.depth.npy", np.ones((10, 10), np.float32))
    with pytest.raises(InputError, match="a.depth.npy: depth .* is not aligned"):
        build_gallery_from_dir(root, emb)
    root = tmp_path / "r5"
    _save_scene(root / "gail", "a")
    (root / "gail" / "a.box.json").write_text('{"x": 900, "y": 2, "w": 50, "h": 50}')
    with pytest.raises(InputError, match="a.png: box .* outside"):
        build_gallery_from_dir(root, emb)


def test_a_three_worker_gallery_separates_its_workers(tmp_path):
    root = tmp_path / "w"
    for person, shirt in (("ana", RED), ("ben", BLUE), ("cai", GREEN)):
        for k, gain in enumerate((0.6, 0.9, 1.1, 1.4)):
            _save_scene(root / person, f"v{k}", depth_kind="npy", shirt=shirt, brightness=gain, seed=k)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # four views each: no warning
        g = build_gallery_from_dir(root, HueSatEmbedder())
    ids, m = g.pairwise()
    off = m[~np.eye(3, dtype=bool)]
    assert m.diagonal().min() > 0.93 and off.max() < 0.8
