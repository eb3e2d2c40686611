"""Test helpers for the ReID tests: tiny real ONNX models (built with ``onnx.helper``) and their numpy references,
and synthetic RGB-D images of a person-like figure (head, shirt, trousers, feet) on a textured orchard background.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

OPSET = 13
IR_VERSION = 8  # opset 13 ⇔ IR 7/8; any onnxruntime ≥ 1.8 runs it


# ----------------------------------------------------------------------------- ONNX models


def _save(graph, path: Path) -> Path:
    import onnx
    from onnx import helper

    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="pomona-tests")
    model.ir_version = IR_VERSION
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return Path(path)


def conv_weights(out_channels: int = 16, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Fixed 3×3 conv weights ``(C, 3, 3, 3)`` and biases ``(C,)`` for :func:`conv_gap_model`."""
    rng = np.random.default_rng(seed)
    return rng.normal(0, 0.5, (out_channels, 3, 3, 3)).astype(np.float32), rng.normal(0, 0.1, out_channels).astype(np.float32)


def conv_gap_model(path: Path, weights: np.ndarray, bias: np.ndarray, size: tuple[int, int] | None = (32, 64),
                   batch_dim: str | int = "N", free_output: bool = False) -> Path:
    """``x (N, 3, h, w) → Conv 3×3 pad 1 → Relu → GlobalAveragePool → Flatten → (N, C)``; ``size`` (w, h), None: free.

    ``free_output``: the output is declared ``(N, "D")`` (its size unknown until the model runs).
    """
    from onnx import TensorProto, helper, numpy_helper

    hw = [size[1], size[0]] if size is not None else ["H", "W"]
    x = helper.make_tensor_value_info("image", TensorProto.FLOAT, [batch_dim, 3, *hw])
    y = helper.make_tensor_value_info("embedding", TensorProto.FLOAT, [batch_dim, "D" if free_output else weights.shape[0]])
    nodes = [helper.make_node("Conv", ["image", "W", "B"], ["c"], kernel_shape=[3, 3], pads=[1, 1, 1, 1]),
             helper.make_node("Relu", ["c"], ["r"]),
             helper.make_node("GlobalAveragePool", ["r"], ["g"]),
             helper.make_node("Flatten", ["g"], ["embedding"], axis=1)]
    graph = helper.make_graph(nodes, "conv_gap", [x], [y],
                              [numpy_helper.from_array(weights, "W"), numpy_helper.from_array(bias, "B")])
    return _save(graph, path)


def conv_gap_reference(x: np.ndarray, weights: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """Numpy: the same maths as :func:`conv_gap_model` for one ``(1, 3, h, w)`` input → ``(C,)``."""
    xp = np.pad(x[0].astype(np.float64), ((0, 0), (1, 1), (1, 1)))
    win = np.lib.stride_tricks.sliding_window_view(xp, (3, 3), axis=(1, 2))  # (3, h, w, 3, 3)
    conv = np.einsum("chwij,ocij->ohw", win, weights.astype(np.float64)) + bias[:, None, None]
    return np.maximum(conv, 0).mean(axis=(1, 2))


def vector_model(path: Path, dim_in: int = 16, dim_out: int = 8) -> Path:
    """A model whose input is a vector ``(1, dim_in)`` (rank 2): not an image model."""
    from onnx import TensorProto, helper, numpy_helper

    x = helper.make_tensor_value_info("v", TensorProto.FLOAT, [1, dim_in])
    y = helper.make_tensor_value_info("out", TensorProto.FLOAT, [1, dim_out])
    w = np.ones((dim_in, dim_out), np.float32)
    graph = helper.make_graph([helper.make_node("MatMul", ["v", "M"], ["out"])], "vec", [x], [y],
                              [numpy_helper.from_array(w, "M")])
    return _save(graph, path)


def keypoint_colour_weights(k: int = 17, head=(0, 1, 2, 3, 4), feet=(15, 16)) -> tuple[np.ndarray, np.ndarray]:
    """``A (3, K)``, ``b (K,)``: head keypoints fire on red, feet on blue, the rest never (logit −6)."""
    a = np.zeros((3, k), np.float32)
    b = np.full(k, -6.0, np.float32)
    for i in head:
        a[0, i], b[i] = 8.0, -4.0  # logit = 8·r − 4: red (r ≈ +2.2 after ImageNet norm) → ≈1, none → ≈0
    for i in feet:
        a[2, i], b[i] = 8.0, -4.0
    return a, b


def keypoint_table_model(path: Path, a: np.ndarray, b: np.ndarray, size: tuple[int, int] = (32, 64)) -> Path:
    """``(1, 3, h, w) → (1, K, 3)``: x, y fixed; confidence = sigmoid(mean colour · A + b)."""
    from onnx import TensorProto, helper, numpy_helper

    k = a.shape[1]
    xy = np.stack([np.linspace(0, 1, k), np.linspace(0, 1, k)], axis=1)[None].astype(np.float32)  # (1, K, 2)
    x = helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, size[1], size[0]])
    y = helper.make_tensor_value_info("keypoints", TensorProto.FLOAT, [1, k, 3])
    nodes = [helper.make_node("ReduceMean", ["image"], ["m"], axes=[2, 3], keepdims=0),  # (1, 3)
             helper.make_node("MatMul", ["m", "A"], ["l0"]),
             helper.make_node("Add", ["l0", "b"], ["l"]),
             helper.make_node("Sigmoid", ["l"], ["conf"]),  # (1, K)
             helper.make_node("Unsqueeze", ["conf", "axis2"], ["conf3"]),  # (1, K, 1)
             helper.make_node("Concat", ["xy", "conf3"], ["keypoints"], axis=2)]
    inits = [numpy_helper.from_array(a, "A"), numpy_helper.from_array(b, "b"), numpy_helper.from_array(xy, "xy"),
             numpy_helper.from_array(np.array([2], np.int64), "axis2")]
    return _save(helper.make_graph(nodes, "kp_table", [x], [y], inits), path)


def keypoint_heatmap_model(path: Path, a: np.ndarray, b: np.ndarray, size: tuple[int, int] = (32, 64)) -> Path:
    """``(1, 3, h, w) → (1, K, h, w)``: heatmap_k = sigmoid(pixel colour · A[:, k] + b_k) (a 1×1 conv)."""
    from onnx import TensorProto, helper, numpy_helper

    k = a.shape[1]
    x = helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, size[1], size[0]])
    y = helper.make_tensor_value_info("heatmaps", TensorProto.FLOAT, [1, k, size[1], size[0]])
    w = np.ascontiguousarray(a.T.reshape(k, 3, 1, 1))
    nodes = [helper.make_node("Conv", ["image", "W", "B"], ["l"], kernel_shape=[1, 1]),
             helper.make_node("Sigmoid", ["l"], ["heatmaps"])]
    inits = [numpy_helper.from_array(w, "W"), numpy_helper.from_array(b, "B")]
    return _save(helper.make_graph(nodes, "kp_heat", [x], [y], inits), path)


# ----------------------------------------------------------------------------- synthetic people

RED, BLUE, GREEN, YELLOW = (200, 40, 40), (40, 60, 190), (40, 150, 60), (210, 190, 40)
NAVY, KHAKI, SKIN = (50, 60, 125), (150, 130, 80), (190, 140, 110)
PERSON_BOX = (220, 15, 200, 450)  # x, y, w, h in a 640×480 image


def scene(shirt=RED, trousers=NAVY, *, box=PERSON_BOX, size=(640, 480), person_depth=3.0, background_depth=6.0,
          brightness=1.0, seed=0, noise=6.0) -> tuple[np.ndarray, np.ndarray, tuple[int, int, int, int]]:
    """``(rgb uint8, depth float32 m, box)``: a person-like figure in ``box`` on a textured foliage background.

    Head (skin ellipse) in the top 14 %, shirt to 52 %, trousers (two legs) to 94 %, dark shoes below, arms
    beside the shirt; the figure at ``person_depth``, the background (leaves and trunks) at ``background_depth``.
    Shading (folds), pixel noise and ``brightness`` (a global gain, clipped) are applied to the whole image.
    """
    w, h = size
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    # background: leafy green/brown texture, a few trunks
    leaf = 0.5 + 0.5 * np.sin(xx / 7.0 + 3 * np.sin(yy / 11.0)) * np.cos(yy / 5.0)
    bg = np.stack([60 + 60 * leaf, 90 + 80 * leaf, 40 + 30 * leaf], axis=-1)
    for tx in (60, 500, 600):
        bg[:, tx:tx + 25] = (95, 75, 55)
    img = bg
    depth = np.full((h, w), background_depth, np.float32) + rng.normal(0, 0.05, (h, w)).astype(np.float32)
    bx, by, bw, bh = box
    u = (xx - bx) / bw
    v = (yy - by) / bh
    head = ((u - 0.5) / 0.16) ** 2 + ((v - 0.07) / 0.07) ** 2 <= 1
    torso = (np.abs(u - 0.5) <= 0.3) & (v > 0.14) & (v <= 0.52)
    arms = (np.abs(u - 0.5) > 0.3) & (np.abs(u - 0.5) <= 0.42) & (v > 0.16) & (v <= 0.5)
    legs = ((np.abs(u - 0.36) <= 0.12) | (np.abs(u - 0.64) <= 0.12)) & (v > 0.52) & (v <= 0.94)
    feet = ((np.abs(u - 0.34) <= 0.14) | (np.abs(u - 0.66) <= 0.14)) & (v > 0.94) & (v <= 1.0)
    fold = (0.85 + 0.15 * np.sin(yy / 9.0 + xx / 17.0))[..., None]
    for part, colour in ((torso, shirt), (arms, shirt), (legs, trousers), (head, SKIN), (feet, (30, 25, 20))):
        img = np.where(part[..., None], np.asarray(colour, np.float32) * fold, img)
    person = head | torso | arms | legs | feet
    depth[person] = person_depth + rng.normal(0, 0.02, int(person.sum())).astype(np.float32)
    img = img * brightness + rng.normal(0, noise, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8), depth, box
