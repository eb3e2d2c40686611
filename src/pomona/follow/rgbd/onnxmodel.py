"""A user's ONNX model, loaded safely and run on image crops (seed 001 §2.2.3: the ReID and keypoint networks).

Seed 001 runs two networks on the tracker's box: a person re-identification
network (EfficientNet-HOReID) and a human keypoint detector. Pomona ships no
weights (nothing downloads at run time); a user who has such networks exported to
ONNX plugs them in through :class:`OnnxModel`, which

* loads the file with onnxruntime (CPU) and turns a missing, truncated or corrupt
  file into a :class:`~pomona.errors.ModelError` naming it (ONNX is a protobuf of
  tensors and a graph: no pickle, nothing executes on load),
* checks an input's rank and fixed dimensions before running (a wrong rank is a
  ``ModelError`` saying what the model expects, not an onnxruntime traceback), and
* records the file's SHA-256 so that a gallery built with one model refuses
  embeddings of another.

:func:`image_input` is the usual preprocessing of a crop: resize to the network's
``(w, h)``, RGB float, ``(x / 255 − mean) / std`` per channel, NCHW (or NHWC).
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pomona.errors import ModelError

LAYOUTS = ("nchw", "nhwc")
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def require_onnxruntime():
    """The ``onnxruntime`` module, or a ModelError saying how to install it."""
    try:
        import onnxruntime
    except ImportError as exc:  # pragma: no cover - the extra is installed in CI
        raise ModelError(f"ONNX models need onnxruntime ({exc}); install it with pip install 'pomona[rgbd]'") from None
    return onnxruntime


def require_cv2():
    """The ``cv2`` module, or a ModelError saying how to install it."""
    try:
        import cv2
    except ImportError as exc:  # pragma: no cover - the extra is installed in CI
        raise ModelError(f"RGB-D stages need OpenCV ({exc}); install it with pip install 'pomona[rgbd]'") from None
    return cv2


def _dims(shape) -> tuple[int | None, ...]:
    """onnxruntime's shape (ints, symbolic names or None) as ints with None for a free dimension."""
    return tuple(d if isinstance(d, int) and d > 0 else None for d in shape)


class OnnxModel:
    """An ONNX file run with onnxruntime on the CPU; the input named ``input_name`` (default: the only one)."""

    def __init__(self, path: str | Path, *, input_name: str | None = None, threads: int = 1) -> None:
        ort = require_onnxruntime()
        self.path = Path(path)
        if not self.path.is_file():
            raise ModelError(f"{self.path}: ONNX model file not found")
        self.sha256 = hashlib.sha256(self.path.read_bytes()).hexdigest()
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = max(int(threads), 1)
        opts.inter_op_num_threads = 1
        opts.log_severity_level = 3  # errors only: no warnings on stderr for every initializer
        try:
            self.session = ort.InferenceSession(str(self.path), sess_options=opts, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own classes (InvalidProtobuf, Fail, ...)
            raise ModelError(f"{self.path}: not a loadable ONNX model ({type(exc).__name__}: "
                             f"{' '.join(str(exc).split())[:300]})") from None
        inputs = {i.name: i for i in self.session.get_inputs()}
        if input_name is None:
            if len(inputs) != 1:
                raise ModelError(f"{self.path}: the model has inputs {sorted(inputs)}; say which one takes the image (input_name)")
            input_name = next(iter(inputs))
        if input_name not in inputs:
            raise ModelError(f"{self.path}: no input named {input_name!r} (the model's inputs: {sorted(inputs)})")
        self.input_name = input_name
        self.input_shape = _dims(inputs[input_name].shape)
        outputs = self.session.get_outputs()
        self.output_names = [o.name for o in outputs]
        self.output_shape = _dims(outputs[0].shape)

    def expect_image(self, layout: str, input_size: tuple[int, int]) -> None:
        """Check the input takes one ``(w, h)`` RGB image in ``layout`` (ModelError naming what it takes instead)."""
        if layout not in LAYOUTS:
            raise ModelError(f"layout {layout!r} is not one of {LAYOUTS}")
        w, h = input_size
        want = (1, 3, h, w) if layout == "nchw" else (1, h, w, 3)
        shape = self.input_shape
        if len(shape) != 4:
            raise ModelError(f"{self.path}: input {self.input_name!r} has rank {len(shape)} {list(shape)}; an image "
                             f"model takes rank 4, {layout.upper()} {list(want)}")
        bad = [i for i, (s, t) in enumerate(zip(shape, want)) if s is not None and s != t]
        if bad:
            raise ModelError(f"{self.path}: input {self.input_name!r} has shape {list(shape)}, not {layout.upper()} "
                             f"{list(want)} (input_size is (w, h) = {tuple(input_size)})")

    def run(self, x: np.ndarray) -> list[np.ndarray]:
        """All outputs for the input ``x`` (float32; its rank and fixed dimensions checked first)."""
        x = np.ascontiguousarray(x, dtype=np.float32)
        shape = self.input_shape
        if x.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, x.shape)):
            raise ModelError(f"{self.path}: input of shape {list(x.shape)} does not fit the model's "
                             f"{self.input_name!r} {list(shape)} (None: any size)")
        try:
            return self.session.run(None, {self.input_name: x})
        except Exception as exc:
            raise ModelError(f"{self.path}: running the model failed ({type(exc).__name__}: "
                             f"{' '.join(str(exc).split())[:300]})") from None


def check_normalisation(mean: Sequence[float], std: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``mean`` and ``std`` as 3-tuples of floats (std > 0), or a ModelError."""
    m, s = tuple(float(v) for v in mean), tuple(float(v) for v in std)
    if len(m) != 3 or len(s) != 3:
        raise ModelError(f"mean {m} and std {s} need one value per RGB channel")
    if not all(np.isfinite(m + s)) or min(s) <= 0:
        raise ModelError(f"mean {m} must be finite and std {s} positive")
    return m, s


def image_input(crop_rgb: np.ndarray, input_size: tuple[int, int], mean: Sequence[float], std: Sequence[float],
                layout: str = "nchw") -> np.ndarray:
    """A ``(1, 3, h, w)`` (or ``(1, h, w, 3)``) float32 tensor: the RGB crop resized to ``(w, h)`` (bilinear), normalised.

    Each channel ``c`` is ``(x / 255 − mean[c]) / std[c]`` (torchvision's convention, ImageNet statistics by default).
    """
    cv2 = require_cv2()
    w, h = int(input_size[0]), int(input_size[1])
    if w < 1 or h < 1:
        raise ModelError(f"input_size {tuple(input_size)} must be positive (w, h)")
    img = cv2.resize(np.ascontiguousarray(crop_rgb), (w, h), interpolation=cv2.INTER_LINEAR)
    x = (img.astype(np.float32) * np.float32(1.0 / 255.0) - np.asarray(mean, np.float32)) / np.asarray(std, np.float32)
    if layout == "nchw":
        x = x.transpose(2, 0, 1)
    elif layout != "nhwc":
        raise ModelError(f"layout {layout!r} is not one of {LAYOUTS}")
    return np.ascontiguousarray(x[None])
