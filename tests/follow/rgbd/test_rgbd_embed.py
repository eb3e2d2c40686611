"""Embedders (seed 001 §2.2.3): the HueSat colour-stripe descriptor and a user's ONNX ReID network."""

from __future__ import annotations

import hashlib

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pomona.errors import ConfigError, InputError, ModelError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.embed import HueSatConfig, HueSatEmbedder, OnnxEmbedder, crop_person, embedder_for
from pomona.follow.rgbd.onnxmodel import IMAGENET_MEAN, IMAGENET_STD, OnnxModel, image_input
from tests.follow.rgbd.onnx_models import (BLUE, GREEN, KHAKI, NAVY, RED, YELLOW, conv_gap_model, conv_gap_reference,
                                           conv_weights, scene, vector_model)


def embed_scene(emb=None, **kw):
    rgb, depth, box = scene(**kw)
    return (emb or HueSatEmbedder()).embed(rgb, depth, Box.from_xywh(box))


def solid(rgb_colour, h=60, w=40):
    return np.broadcast_to(np.array(rgb_colour, np.uint8), (h, w, 3)).copy()


# ----------------------------------------------------------------------------- HueSat


def test_huesat_embedding_is_a_unit_float32_vector_of_the_documented_size():
    e = embed_scene()
    assert HueSatEmbedder().dim == 6 * (12 * 4 + 1) == 294
    assert e.shape == (294,) and e.dtype == np.float32
    assert np.linalg.norm(e) == pytest.approx(1.0, abs=1e-6)
    assert HueSatEmbedder(HueSatConfig(achromatic_bin=False, stripes=3)).dim == 3 * 48


@pytest.mark.parametrize("min_saturation", [0, 128])
def test_hard_bins_equal_cv2_calchist_per_stripe(min_saturation):
    """soft=False: each stripe's [H, S] histogram is cv2.calcHist's over [0,180) × [min_saturation,256).

    (calcHist finds bins in floating point, so a value exactly on an edge of a bin width like 216/4 = 54 may land
    one bin low there; with saturation bin widths 64 and 32 both are exact and must agree on every pixel.)
    """
    rng = np.random.default_rng(1)
    rgb = rng.integers(0, 256, (97, 53, 3), dtype=np.uint8)
    cfg = HueSatConfig(soft=False, max_pixels=0, min_saturation=min_saturation)
    hist = HueSatEmbedder(cfg).histograms(rgb, None, None)  # no depth: the central 60 % of the width
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    cols = np.zeros((97, 53), bool)
    c0 = int(53 * 0.2)
    cols[:, c0:int(np.ceil(53 * 0.8))] = True
    chroma = (hsv[..., 1] >= cfg.min_saturation) & (hsv[..., 2] >= cfg.min_value)
    stripe = (np.arange(97) * 6 // 97)[:, None] * np.ones((1, 53), int)
    for s in range(6):
        m = (cols & chroma & (stripe == s)).astype(np.uint8)
        ref = cv2.calcHist([hsv], [0, 1], m, [12, 4], [0, 180, cfg.min_saturation, 256]).reshape(-1)
        np.testing.assert_array_equal(hist[s, :48], ref)
        assert hist[s, 48] == np.count_nonzero(cols & ~chroma & (stripe == s))
    assert hist.sum() == cols.sum()


def test_soft_bins_split_a_hue_halfway_between_two_bin_centres_equally():
    """RGB (255, 128, 0) has OpenCV hue 15: the edge between hue bins 0 and 1 (centres 7.5, 22.5)."""
    rgb = solid((255, 128, 0))
    assert cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)[0, 0, 0] == 15
    emb = HueSatEmbedder()
    hist = emb.histograms(rgb, None, None)
    n_kept = 60 * 24 / 6  # central 60 % of 40 columns, 10 rows per stripe
    np.testing.assert_allclose(hist[:, 3], n_kept / 2)  # hue bin 0, saturation bin 3 (S = 255)
    np.testing.assert_allclose(hist[:, 7], n_kept / 2)  # hue bin 1, saturation bin 3
    assert hist.sum() == pytest.approx(60 * 24)  # each pixel's weight is 1, split, never lost
    e = emb.embed(rgb, None, None)
    assert e[3] == pytest.approx(1 / np.sqrt(12), abs=1e-6) and e[49 + 7] == pytest.approx(1 / np.sqrt(12), abs=1e-6)


def test_grey_is_achromatic_and_soft_weights_conserve_each_pixel():
    e = HueSatEmbedder().embed(solid((128, 128, 128)), None, None)
    np.testing.assert_allclose(e[48::49], 1 / np.sqrt(6), atol=1e-6)  # every stripe: its achromatic bin only
    assert np.count_nonzero(e) == 6
    rng = np.random.default_rng(2)
    rgb = rng.integers(0, 256, (120, 50, 3), dtype=np.uint8)
    hist = HueSatEmbedder(HueSatConfig(max_pixels=0)).histograms(rgb, None, None)
    np.testing.assert_allclose(hist.sum(axis=1), 20 * 30, rtol=1e-5)  # 20 rows × 30 central columns per stripe
    with pytest.raises(InputError, match="no usable pixel"):
        HueSatEmbedder(HueSatConfig(achromatic_bin=False)).embed(solid((90, 90, 90)), None, None)


def test_depth_mask_drops_the_background_and_the_fallback_keeps_the_central_strip():
    """A red person (columns 30–70 at 3 m) on green (6 m) in a 100-wide box: with depth the embedding is pure red;
    without it the central 60 % (columns 20–80) holds 40 red and 20 green columns: cosine 40/√(40²+20²) = 2/√5."""
    rgb = np.zeros((120, 100, 3), np.uint8)
    rgb[:] = (0, 255, 0)
    rgb[:, 30:70] = (255, 0, 0)
    depth = np.full((120, 100), 6.0, np.float32)
    depth[:, 30:70] = 3.0
    emb = HueSatEmbedder(HueSatConfig(max_pixels=0))
    red = emb.embed(solid((255, 0, 0)), None, None)
    assert emb.embed(rgb, depth, None) @ red == pytest.approx(1.0, abs=1e-6)
    assert emb.embed(rgb, None, None) @ red == pytest.approx(2 / np.sqrt(5), abs=1e-6)
    no_depth = np.zeros_like(depth)  # all invalid → the same fallback as None
    np.testing.assert_array_equal(emb.embed(rgb, no_depth, None), emb.embed(rgb, None, None))
    depth_nan = depth.copy()
    depth_nan[:, :30] = np.nan  # NaN is invalid depth, not a crash
    assert emb.embed(rgb, depth_nan, None) @ red == pytest.approx(1.0, abs=1e-6)


def test_same_figure_under_half_and_one_and_a_half_brightness_stays_above_0_95():
    e0 = embed_scene(seed=0)
    for gain, seed in ((0.5, 2), (1.5, 3)):
        assert embed_scene(brightness=gain, seed=seed) @ e0 > 0.95, gain
    assert embed_scene(seed=7) @ e0 > 0.99  # new pixel noise only
    assert embed_scene(box=(90, 20, 200, 450), seed=4) @ e0 > 0.99  # the figure elsewhere in the frame


def test_other_shirts_and_trousers_are_clearly_less_similar():
    e0 = embed_scene(shirt=RED, trousers=NAVY)
    same = min(embed_scene(brightness=g, seed=s) @ e0 for g, s in ((0.5, 2), (1.0, 5), (1.5, 3)))
    for kw in (dict(shirt=BLUE), dict(shirt=GREEN), dict(shirt=YELLOW), dict(trousers=KHAKI)):
        other = embed_scene(**{"shirt": RED, "trousers": NAVY, **kw}) @ e0
        assert other < 0.8 and same - other > 0.15, kw


def test_a_smaller_farther_figure_still_matches():
    near = embed_scene()
    far = embed_scene(box=(300, 150, 80, 180), person_depth=7.0, background_depth=12.0, seed=5)
    assert near @ far > 0.95


def test_box_is_clipped_to_the_image_and_bad_input_is_refused():
    rgb, depth, _ = scene()
    emb = HueSatEmbedder()
    np.testing.assert_array_equal(emb.embed(rgb, depth, Box(600, 100, 100, 200)), emb.embed(rgb, depth, Box(600, 100, 40, 200)))
    with pytest.raises(InputError, match="outside"):
        emb.embed(rgb, depth, Box(700, 10, 50, 50))
    with pytest.raises(InputError, match="uint8"):
        emb.embed(rgb.astype(np.float32), depth, None)
    with pytest.raises(InputError, match="aligned"):
        emb.embed(rgb, depth[:-1], None)
    crop, dcrop = crop_person(rgb, depth, (10.4, 20.6, 30, 40))
    assert crop.shape == (41, 31, 3) and dcrop.shape == (41, 31)  # floor of the start, ceil of the end


def test_downsampling_large_crops_barely_changes_the_embedding():
    full = embed_scene(HueSatEmbedder(HueSatConfig(max_pixels=0)))
    assert embed_scene() @ full > 0.98


def test_describe_names_the_parameters_and_rebuilds_the_same_embedder():
    emb = HueSatEmbedder(HueSatConfig(stripes=4, min_value=25))
    d = emb.describe()
    assert d["name"] == "huesat" and d["stripes"] == 4 and d["min_value"] == 25 and d["dim"] == emb.dim
    assert embedder_for(d).describe() == d
    assert HueSatEmbedder().describe() != d
    with pytest.raises(ModelError, match="version"):
        embedder_for({**d, "version": 99})
    with pytest.raises(ConfigError, match="stripes"):
        embedder_for({**d, "stripes": 0})
    with pytest.raises(ModelError, match="unknown embedder"):
        embedder_for({"name": "resnet"})


# ----------------------------------------------------------------------------- ONNX


@pytest.fixture()
def conv_model(tmp_path):
    w, b = conv_weights(16)
    return conv_gap_model(tmp_path / "reid.onnx", w, b), w, b


def reference_embedding(rgb, box, w, b, size=(32, 64)):
    """Independent preprocessing + the model's maths in numpy."""
    crop, _ = crop_person(rgb, None, box)
    img = cv2.resize(np.ascontiguousarray(crop), size, interpolation=cv2.INTER_LINEAR).astype(np.float64) / 255.0
    x = ((img - np.array(IMAGENET_MEAN)) / np.array(IMAGENET_STD)).transpose(2, 0, 1)[None]
    v = conv_gap_reference(x, w, b)
    return v / np.linalg.norm(v)


def test_onnx_embedder_matches_the_numpy_reference(conv_model):
    path, w, b = conv_model
    emb = OnnxEmbedder(path, input_size=(32, 64))
    assert emb.dim == 16
    rgb, depth, box = scene()
    e = emb.embed(rgb, depth, Box.from_xywh(box))
    assert e.dtype == np.float32 and np.linalg.norm(e) == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(e, reference_embedding(rgb, Box.from_xywh(box), w, b), atol=2e-5)
    d = emb.describe()
    assert d["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest() and d["dim"] == 16
    assert embedder_for(d, path).describe() == d
    with pytest.raises(ModelError, match="give its model file"):
        embedder_for(d)


def test_onnx_embedder_finds_the_size_of_a_free_output_by_running_and_takes_any_input_size(tmp_path):
    w, b = conv_weights(16, seed=3)
    emb = OnnxEmbedder(conv_gap_model(tmp_path / "free.onnx", w, b, size=None, free_output=True), input_size=(24, 40))
    assert emb.dim == 16
    rgb, _, box = scene(shirt=GREEN)
    np.testing.assert_allclose(emb.embed(rgb, None, Box.from_xywh(box)),
                               reference_embedding(rgb, Box.from_xywh(box), w, b, size=(24, 40)), atol=2e-5)


def test_onnx_models_of_another_file_are_told_apart(tmp_path, conv_model):
    path, _, _ = conv_model
    w2, b2 = conv_weights(16, seed=9)
    other = conv_gap_model(tmp_path / "other.onnx", w2, b2)
    d = OnnxEmbedder(path, (32, 64)).describe()
    assert OnnxEmbedder(other, (32, 64)).describe()["sha256"] != d["sha256"]
    with pytest.raises(ModelError, match="SHA-256"):
        embedder_for(d, other)


def test_missing_corrupt_and_truncated_models_are_model_errors_naming_the_file(tmp_path, conv_model):
    path, _, _ = conv_model
    with pytest.raises(ModelError, match="nothere.onnx.*not found"):
        OnnxEmbedder(tmp_path / "nothere.onnx")
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(np.random.default_rng(0).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    with pytest.raises(ModelError, match="junk.onnx.*not a loadable ONNX model"):
        OnnxEmbedder(junk, (32, 64))
    cut = tmp_path / "cut.onnx"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(ModelError, match="cut.onnx"):
        OnnxEmbedder(cut, (32, 64))


def test_wrong_input_rank_or_size_is_a_model_error(tmp_path, conv_model):
    with pytest.raises(ModelError, match="rank 2"):
        OnnxEmbedder(vector_model(tmp_path / "vec.onnx"), (32, 64))
    path, _, _ = conv_model
    with pytest.raises(ModelError, match=r"\[None, 3, 64, 32\].*\(64, 64\)"):
        OnnxEmbedder(path, (64, 64))
    with pytest.raises(ModelError, match="layout"):
        OnnxEmbedder(path, (32, 64), layout="chw")
    with pytest.raises(ModelError, match="NHWC"):
        OnnxEmbedder(path, (32, 64), layout="nhwc")  # the model takes channels first
    model = OnnxModel(path)
    with pytest.raises(ModelError, match=r"shape \[3, 64, 32\]"):
        model.run(np.zeros((3, 64, 32), np.float32))
    with pytest.raises(ModelError, match="std"):
        OnnxEmbedder(path, (32, 64), std=(0.2, 0.0, 0.2))


def test_a_model_giving_nan_is_refused(tmp_path):
    w, b = conv_weights(16)
    b[3] = np.nan
    emb = OnnxEmbedder(conv_gap_model(tmp_path / "nan.onnx", w, b), (32, 64))
    rgb, _, box = scene()
    with pytest.raises(ModelError, match="not finite"):
        emb.embed(rgb, None, Box.from_xywh(box))


def test_image_input_normalises_per_channel_and_lays_out_nchw_or_nhwc():
    crop = np.zeros((4, 2, 3), np.uint8)
    crop[..., 0], crop[..., 1], crop[..., 2] = 255, 0, 51
    x = image_input(crop, (2, 4), (0.5, 0.5, 0.5), (0.5, 0.25, 0.1))
    assert x.shape == (1, 3, 4, 2) and x.dtype == np.float32
    np.testing.assert_allclose(x[0, :, 0, 0], [(1 - 0.5) / 0.5, (0 - 0.5) / 0.25, (0.2 - 0.5) / 0.1], rtol=1e-6)
    np.testing.assert_array_equal(image_input(crop, (2, 4), IMAGENET_MEAN, IMAGENET_STD, "nhwc")[0].transpose(2, 0, 1),
                                  image_input(crop, (2, 4), IMAGENET_MEAN, IMAGENET_STD)[0])


_RGB, _DEPTH, _ = scene(size=(160, 120), box=(50, 5, 60, 110))


@settings(max_examples=60, deadline=None)
@given(x=st.floats(-50, 200), y=st.floats(-50, 150), w=st.floats(0.5, 300), h=st.floats(0.5, 300),
       holes=st.floats(0, 1), with_depth=st.booleans())
def test_any_box_gives_a_unit_embedding_or_an_input_error(x, y, w, h, holes, with_depth):
    """Property: boxes anywhere (partly or wholly outside, one pixel), depth with holes and NaN: no crash."""
    depth = None
    if with_depth:
        depth = _DEPTH.copy()
        depth[np.random.default_rng(0).random(depth.shape) < holes] = np.nan
    try:
        e = HueSatEmbedder().embed(_RGB, depth, Box(x, y, w, h))
    except InputError as exc:
        assert "outside" in str(exc)
        return
    assert e.shape == (294,) and np.all(np.isfinite(e)) and np.linalg.norm(e) == pytest.approx(1.0, abs=1e-5)
