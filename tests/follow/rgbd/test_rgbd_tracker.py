"""Visual tracker (seed 001 §2.2.1): OpenCV trackers on a synthetic moving texture, the appearance score, errors."""

from __future__ import annotations

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2", reason="needs pomona[rgbd] (OpenCV)")

from pomona.errors import ConfigError, InputError, ModelError  # noqa: E402
from pomona.follow.rgbd.box import Box  # noqa: E402
from pomona.follow.rgbd.tracker import (  # noqa: E402
    OpenCVTracker,
    TrackerConfig,
    TrackResult,
    VisualTracker,
    appearance_score,
    make_tracker,
)

H, W = 200, 256
PATCH_W, PATCH_H = 36, 72
STEP = 3  # px per frame
N_FRAMES = 30


def texture(rng: np.random.Generator, h: int, w: int, sigma: float = 3.0) -> np.ndarray:
    """Random noise blurred by ``sigma`` px and stretched to 0–255: a texture with structure at a few pixels."""
    t = cv2.GaussianBlur(rng.random((h, w, 3)) * 255.0, (0, 0), sigma)
    return ((t - t.min()) / (t.max() - t.min()) * 255.0).astype(np.uint8)


@pytest.fixture(scope="module")
def scene():
    """Background, target patch and a different 'impostor' patch (fixed seed)."""
    rng = np.random.default_rng(0)
    return texture(rng, H, W), texture(rng, PATCH_H, PATCH_W), texture(rng, PATCH_H, PATCH_W)


def frame(scene, k: int, swap: bool = False, x0: int = 40, y0: int = 50) -> tuple[np.ndarray, Box]:
    """Frame ``k``: the patch moved right by 3 px and down by 1 px per frame, and its true box."""
    bg, fg, other = scene
    img = bg.copy()
    x, y = x0 + STEP * k, y0 + k
    img[y: y + PATCH_H, x: x + PATCH_W] = other if swap else fg
    return img, Box(x, y, PATCH_W, PATCH_H)


def run(tracker: VisualTracker, scene, n: int = N_FRAMES, swap_from: int | None = None):
    """Initialise on frame 0's true box, then update on frames 1..n: ``[(result, truth)]``."""
    img, box = frame(scene, 0)
    tracker.init(img, box)
    out = []
    for k in range(1, n + 1):
        img, truth = frame(scene, k, swap=swap_from is not None and k >= swap_from)
        out.append((tracker.update(img), truth))
    return out


@pytest.mark.parametrize("kind", ["kcf", "csrt", "mosse", pytest.param("mil", marks=pytest.mark.slow)])
def test_classical_trackers_follow_a_moving_texture(scene, kind):
    res = run(make_tracker(TrackerConfig(kind=kind, scale=1.0)), scene)
    ious = [r.box.iou(t) if r.box is not None else 0.0 for r, t in res]
    assert min(ious) > 0.5, (kind, np.round(ious, 2))
    scores = np.array([r.score for r, _ in res])
    assert np.all((scores >= 0) & (scores <= 1))
    assert np.median(scores) > 0.8  # the box holds the initial appearance


def test_protocol_and_result_type(scene):
    tracker = make_tracker()
    assert isinstance(tracker, VisualTracker) and tracker.cfg.kind == "kcf"
    r = run(tracker, scene, n=1)[0][0]
    assert isinstance(r, TrackResult) and isinstance(r.box, Box)


def test_appearance_score_drops_when_the_patch_changes(scene):
    res = run(OpenCVTracker(TrackerConfig(kind="kcf")), scene, n=26, swap_from=20)
    before = [r.score for r, _ in res[:19]]
    after = [r.score for r, _ in res[19:]]  # frames 20..26 hold the impostor texture
    assert min(before) > 0.8
    assert max(after) < 0.4 and max(after) < min(before) - 0.5


@pytest.mark.parametrize("kind", ["kcf", "csrt"])
def test_half_scale_gives_the_same_boxes(scene, kind):
    full = run(OpenCVTracker(TrackerConfig(kind=kind, scale=1.0)), scene, n=15)
    half = run(OpenCVTracker(TrackerConfig(kind=kind, scale=0.5)), scene, n=15)
    for (a, truth), (b, _) in zip(full, half):
        assert a.box is not None and b.box is not None
        assert np.hypot(*np.subtract(a.box.centre, b.box.centre)) <= 4.0
        # sizes within 10 % (CSRT's scale search steps by ~2 full-size px per half-size px)
        assert abs(a.box.w - b.box.w) <= 0.1 * a.box.w and abs(a.box.h - b.box.h) <= 0.1 * a.box.h
        assert b.box.iou(truth) > 0.6  # and in full-image pixels


def test_boxes_are_clipped_to_the_image_or_lost(scene):
    class Stub:  # stands in for OpenCV's tracker: returns a scripted box
        def __init__(self, xywh):
            self.xywh = xywh

        def update(self, img):
            return True, self.xywh

    tracker = OpenCVTracker(TrackerConfig(kind="kcf", scale=1.0))
    img, box = frame(scene, 0)
    tracker.init(img, box)
    tracker._impl = Stub((W - 10, 20, 40, 50))  # hangs 30 px over the right edge
    r = tracker.update(img)
    assert r.box == Box(W - 10, 20, 10, 50)
    tracker._impl = Stub((W + 5, 20, 40, 50))  # left the image
    assert tracker.update(img) == TrackResult(None, 0.0)
    tracker._impl = Stub((100, 20, 2, 50))  # collapsed below min_box_px
    assert tracker.update(img).box is None
    half = OpenCVTracker(TrackerConfig(kind="kcf", scale=0.5))
    half.init(img, box)
    half._impl = Stub((50, 10, 20, 30))  # in the half-size image: doubled back to full-image pixels
    assert half.update(img).box == Box(100, 20, 40, 60)


def test_appearance_score_matches_opencv_and_tolerates_a_shift():
    rng = np.random.default_rng(1)
    a = texture(rng, 64, 32)[..., 0]
    b = texture(rng, 64, 32)[..., 0]
    ref = float(cv2.matchTemplate(b.astype(np.float32), a.astype(np.float32), cv2.TM_CCOEFF_NORMED)[0, 0])
    assert appearance_score(a, b) == pytest.approx(max(ref, 0.0), abs=1e-5)
    assert appearance_score(a, a) == pytest.approx(1.0, abs=1e-5)
    assert appearance_score(a, 255 - a) == 0.0  # anticorrelated: clipped at 0
    assert appearance_score(a, 0.5 * a + 20) == pytest.approx(1.0, abs=1e-5)  # gain and offset do not matter
    big = texture(rng, 80, 40)[..., 0]
    assert appearance_score(big[5:69, 3:35], big) == pytest.approx(1.0, abs=1e-5)  # found 3, 5 px off
    assert appearance_score(np.full((64, 32), 7), b) == 0.0  # flat template
    assert appearance_score(a, np.full((64, 32), 7)) == 0.0  # flat patch
    with pytest.raises(InputError):
        appearance_score(big, a)  # patch smaller than the template


def test_input_errors(scene):
    tracker = OpenCVTracker()
    img, box = frame(scene, 0)
    with pytest.raises(InputError, match="before init"):
        tracker.update(img)
    with pytest.raises(InputError, match="outside"):
        tracker.init(img, Box(W + 10, 10, 40, 40))
    with pytest.raises(InputError, match="outside"):
        tracker.init(img, Box(-100, -100, 98, 98))  # 2 px overlap: too small to track
    with pytest.raises(InputError, match="uint8"):
        tracker.init(img.astype(np.float32), box)
    tracker.init(img, box)
    with pytest.raises(InputError, match="differs"):
        tracker.update(img[:100])
    tracker.reset()
    with pytest.raises(InputError, match="before init"):
        tracker.update(img)


def test_model_errors_name_the_file(tmp_path):
    missing = tmp_path / "nope.onnx"
    with pytest.raises(ModelError, match="nope.onnx"):
        OpenCVTracker(TrackerConfig(kind="vit", vit_model=missing))
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(np.random.default_rng(0).bytes(2000))
    with pytest.raises(ModelError, match="junk.onnx"):
        OpenCVTracker(TrackerConfig(kind="vit", vit_model=junk))
    with pytest.raises(ModelError, match="neck.onnx"):
        OpenCVTracker(TrackerConfig(kind="nano", nano_backbone=junk, nano_neckhead=tmp_path / "neck.onnx"))
    with pytest.raises(ModelError, match="junk.onnx"):
        OpenCVTracker(TrackerConfig(kind="dasiamrpn", dasiamrpn_model=junk, dasiamrpn_kernel_cls1=junk,
                                    dasiamrpn_kernel_r1=junk))
    with pytest.raises(ConfigError, match="vit_model"):
        OpenCVTracker(TrackerConfig(kind="vit"))


def dummy_vit(path, peak: float = 0.9, size: float = 0.25):
    """A stand-in ViT tracker ONNX with OpenCV's input/output names and constant maps.

    ``output1`` (confidence 16×16) is ``peak`` at cell (8, 8) and 0 elsewhere; ``output2``
    (box size, as a fraction of the search crop) is ``size``; ``output3`` (offset) is 0.
    """
    onnx = pytest.importorskip("onnx")
    from onnx import TensorProto, helper, numpy_helper

    conf = np.zeros((1, 1, 16, 16), np.float32)
    conf[0, 0, 8, 8] = peak
    consts = {"zero": np.zeros(1, np.float32), "conf": conf, "size": np.full((1, 2, 16, 16), size, np.float32),
              "off": np.zeros((1, 2, 16, 16), np.float32)}
    nodes = [helper.make_node("ReduceMean", ["template"], ["tm"], keepdims=1),
             helper.make_node("ReduceMean", ["search"], ["sm"], keepdims=1),
             helper.make_node("Add", ["tm", "sm"], ["s"]), helper.make_node("Mul", ["s", "zero"], ["z"]),
             helper.make_node("Add", ["z", "conf"], ["output1"]), helper.make_node("Add", ["z", "size"], ["output2"]),
             helper.make_node("Add", ["z", "off"], ["output3"])]
    f = TensorProto.FLOAT
    graph = helper.make_graph(
        nodes, "dummy_vit",
        [helper.make_tensor_value_info("template", f, [1, 3, 128, 128]),
         helper.make_tensor_value_info("search", f, [1, 3, 256, 256])],
        [helper.make_tensor_value_info("output1", f, [1, 1, 16, 16]),
         helper.make_tensor_value_info("output2", f, [1, 2, 16, 16]),
         helper.make_tensor_value_info("output3", f, [1, 2, 16, 16])],
        [numpy_helper.from_array(v, k) for k, v in consts.items()])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return path


def test_vit_kind_runs_a_user_model_and_reports_its_score(tmp_path, scene):
    tracker = make_tracker(TrackerConfig(kind="vit", scale=1.0, vit_model=dummy_vit(tmp_path / "vit.onnx")))
    img, _ = frame(scene, 0)
    box = Box(100, 60, 40, 80)
    tracker.init(img, box)
    r = tracker.update(img)
    # the peak sits at the crop centre: the centre stays; size 0.25 of a 4·sqrt(w·h) crop = sqrt(w·h) = 56.6 px
    assert r.box is not None
    assert r.box.centre == pytest.approx(box.centre, abs=1.0)
    assert r.box.w == pytest.approx(56, abs=1) and r.box.h == pytest.approx(56, abs=1)
    # score: OpenCV's getTrackingScore = the peak 0.9 times its Hann-window weight (near 1 at the centre)
    assert 0.8 < r.score <= 0.9


def test_vit_kind_with_a_model_of_the_wrong_shape_is_a_model_error(tmp_path, scene):
    onnx = pytest.importorskip("onnx")
    from onnx import TensorProto, helper

    f = TensorProto.FLOAT
    graph = helper.make_graph([helper.make_node("Relu", ["x"], ["y"])], "not_a_tracker",
                              [helper.make_tensor_value_info("x", f, [1, 3, 8, 8])],
                              [helper.make_tensor_value_info("y", f, [1, 3, 8, 8])])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    path = tmp_path / "relu.onnx"
    onnx.save(model, str(path))
    tracker = OpenCVTracker(TrackerConfig(kind="vit", scale=1.0, vit_model=path))  # parses: a valid ONNX file
    img, box = frame(scene, 0)
    with pytest.raises(ModelError, match="relu.onnx"):
        tracker.init(img, box)
        tracker.update(img)
