"""The head-and-feet check before appearance sampling (seed 001 §2.2.3, Figure 13): from depth, or a keypoint net."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import InputError, ModelError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.keypoints import (DepthKeypointCheck, DepthKeypointConfig, OnnxKeypointCheck,
                                          keypoint_confidences)
from pomona.follow.rgbd.onnxmodel import IMAGENET_MEAN, IMAGENET_STD
from tests.follow.rgbd.onnx_models import (keypoint_colour_weights, keypoint_heatmap_model, keypoint_table_model,
                                           scene)


def person():
    rgb, depth, box = scene()
    return rgb, depth, Box.from_xywh(box)


def test_a_whole_figure_passes_with_its_band_fractions():
    rgb, depth, box = person()
    v = DepthKeypointCheck().check(rgb, depth, box)
    assert v.ok, v.reason
    head, feet = DepthKeypointCheck().band_fractions(depth[15:465, 220:420], 3.0)
    # the head ellipse (width 0.32 of the box at its widest) fills ~25 % of the top band; two shoes ~50 % at the bottom
    assert 0.18 < head < 0.32 and 0.45 < feet < 0.6


def test_band_fractions_are_hand_computable():
    """A 100 × 100 body at 3 m; the top 10 rows: 30 columns at 3.2 m (within 0.4), the rest at 6 m → 30 %;
    the bottom 10 rows: 8 columns at 3.3 m, 4 at 2.5 m (a crate: too near) and no depth elsewhere → 8 %."""
    d = np.full((100, 100), 3.0, np.float32)
    d[:10] = 6.0
    d[:10, 35:65] = 3.2
    d[90:] = 0.0
    d[90:, 40:48] = 3.3
    d[90:, 60:64] = 2.5
    chk = DepthKeypointCheck()
    assert chk.band_fractions(d, 3.0) == pytest.approx((0.30, 0.08))
    rgb = np.zeros((200, 200, 3), np.uint8)
    full = np.zeros((200, 200), np.float32)
    full[50:150, 50:150] = d
    v = chk.check(rgb, full, Box(50, 50, 100, 100))
    assert not v.ok and v.reason.startswith("feet not visible: 8% of the bottom band") and "3.00 m" in v.reason
    assert DepthKeypointCheck(DepthKeypointConfig(min_fraction=0.05)).check(rgb, full, Box(50, 50, 100, 100)).ok


def test_a_crate_in_front_of_the_legs_or_canopy_over_the_head_fails():
    rgb, depth, box = person()
    crate = depth.copy()
    crate[400:480, 150:500] = 1.6  # a fruit crate between robot and worker hides the lower legs and feet
    v = DepthKeypointCheck().check(rgb, crate, box)
    assert not v.ok and v.reason.startswith("feet not visible")
    leaves = depth.copy()
    leaves[0:70, 200:440] = 2.2  # foliage nearer than the head
    v = DepthKeypointCheck().check(rgb, leaves, box)
    assert not v.ok and v.reason.startswith("head not visible")


def test_boxes_at_the_image_edges_and_missing_depth_fail_with_a_reason():
    rgb, depth, _ = person()
    chk = DepthKeypointCheck()
    for b, side in ((Box(2, 15, 200, 450), "left"), (Box(220, 1, 200, 450), "top"), (Box(220, 30, 200, 450), "bottom"),
                    (Box(438, 15, 200, 450), "right")):
        v = chk.check(rgb, depth, b)
        assert not v.ok and f"the {side}" in v.reason, (b, v)
    v = chk.check(rgb, None, Box(220, 15, 200, 450))
    assert not v.ok and "no depth" in v.reason
    v = chk.check(rgb, np.zeros_like(depth), Box(220, 15, 200, 450))
    assert not v.ok and "no valid depth" in v.reason
    with pytest.raises(InputError):
        chk.check(rgb, depth, None)


# ----------------------------------------------------------------------------- ONNX keypoint models


def _sigmoid(x):
    return 1 / (1 + np.exp(-x))


def _normalised(rgb_colour):
    return (np.asarray(rgb_colour, float) / 255 - IMAGENET_MEAN) / IMAGENET_STD


@pytest.fixture()
def models(tmp_path):
    a, b = keypoint_colour_weights()
    return (keypoint_table_model(tmp_path / "table.onnx", a, b), keypoint_heatmap_model(tmp_path / "heat.onnx", a, b),
            a, b)


@pytest.mark.parametrize("colour,ok,why", [((255, 0, 255), True, "head"), ((255, 0, 0), False, "no confident foot"),
                                           ((0, 0, 255), False, "no confident head")])
def test_table_layout_confidences_match_numpy_and_decide(models, colour, ok, why):
    table, _, a, b = models
    chk = OnnxKeypointCheck(table, input_size=(32, 64))
    rgb = np.broadcast_to(np.array(colour, np.uint8), (120, 80, 3)).copy()
    conf = chk.confidences(rgb, None)
    np.testing.assert_allclose(conf, _sigmoid(_normalised(colour) @ a + b), atol=1e-5)
    v = chk.check(rgb, None, Box(0, 0, 80, 120))
    assert v.ok is ok and why in v.reason


def test_heatmap_layout_takes_each_keypoints_peak(models):
    """Red top half, blue bottom half: the head heatmaps peak on red, the ankles on blue; the mean colour
    (the table model's input) is purple and weaker, so the two layouts give different, checkable numbers."""
    table, heat, a, b = models
    rgb = np.zeros((128, 64, 3), np.uint8)
    rgb[:64] = (255, 0, 0)
    rgb[64:] = (0, 0, 255)
    chk = OnnxKeypointCheck(heat, input_size=(32, 64))
    conf = chk.confidences(rgb, None)
    peaks = np.maximum(_sigmoid(_normalised((255, 0, 0)) @ a + b), _sigmoid(_normalised((0, 0, 255)) @ a + b))
    np.testing.assert_allclose(conf, peaks, atol=1e-5)
    assert chk.check(rgb, None, Box(0, 0, 64, 128)).ok
    assert conf[0] > 0.99 and conf[15] > 0.99 and conf[8] < 0.01
    strict = OnnxKeypointCheck(heat, input_size=(32, 64), head=(8,), feet=(15,))
    v = strict.check(rgb, None, Box(0, 0, 64, 128))
    assert not v.ok and "head" in v.reason


def test_keypoint_outputs_of_other_shapes_and_indices_beyond_k_are_model_errors(models):
    table, heat, _, _ = models
    with pytest.raises(ModelError, match=r"\(1, K, 3\)"):
        keypoint_confidences(np.zeros((1, 17, 2)))
    with pytest.raises(ModelError, match=r"\(1, K, 3\)"):
        keypoint_confidences(np.zeros((17, 3)))
    np.testing.assert_array_equal(keypoint_confidences(np.arange(6, dtype=np.float32).reshape(1, 2, 3)), [2, 5])
    with pytest.raises(ModelError, match="17 keypoints"):
        OnnxKeypointCheck(table, input_size=(32, 64), feet=(17,))
    with pytest.raises(ModelError, match=r"not NCHW \[1, 3, 32, 64\]"):
        OnnxKeypointCheck(table, input_size=(64, 32))  # (w, h) swapped: the model takes 64 × 32
