"""Colour and aligned depth images → :class:`RgbdFrame`: conversion and pairing by stamp (seed 001 §2.2.1).

Seed 001's camera gives a colour image and a depth image aligned to it (RealSense
``align_depth``); its pipeline takes the two as one frame. On a recording or a live
stream they are two topics, so the two halves of a frame arrive separately and in
either order. :class:`FramePairer` holds the unmatched halves and emits a frame
once a colour image and a depth image lie within ``tolerance_ns`` of each other
(the nearest depth to the colour stamp among those waiting); the frame carries
the colour stamp, and frames go forward: a colour image stamped at or before the
last frame, or a depth image more than the tolerance before it, can never be paired
any more and is dropped (counted in ``unpaired``) — unless it lies more than a second
back, which starts the pairing anew (a replay restarted). When more than
``max_pending`` halves of one kind wait, the one that has waited longest is dropped. The same object serves the offline
replay (:mod:`pomona.follow.rgbd.replay`) and the ROS node, so both pair alike.

Encodings: colour ``rgb8`` or ``bgr8``; depth ``32FC1`` in metres or ``16UC1``
(``mono16``) in millimetres, the RealSense convention; 0 or NaN means no data.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pomona.errors import InputError
from pomona.follow.rgbd.frame import RgbdFrame


def rgb_array(img) -> np.ndarray:
    """The ``(H, W, 3)`` uint8 RGB array of a :class:`pomona.types.Image` in ``rgb8`` or ``bgr8``."""
    if img.encoding == "rgb8":
        return np.asarray(img.data, np.uint8)
    if img.encoding == "bgr8":
        return np.ascontiguousarray(np.asarray(img.data, np.uint8)[..., ::-1])
    raise InputError(f"colour images must be rgb8 or bgr8, not {img.encoding}")


def depth_metres(img) -> np.ndarray:
    """The ``(H, W)`` float32 depth in metres of an Image in ``32FC1`` (m) or ``16UC1``/``mono16`` (mm)."""
    if img.encoding == "32FC1":
        return np.asarray(img.data, np.float32)
    if img.encoding in ("16UC1", "mono16"):
        return np.asarray(img.data, np.float32) * np.float32(1e-3)
    raise InputError(f"depth images must be 32FC1 (m) or 16UC1 (mm), not {img.encoding}")


@dataclass
class FramePairer:
    """Pairs colour and depth halves into frames by stamp (see the module docstring)."""

    tolerance_ns: int = 10_000_000
    max_pending: int = 4
    unpaired: int = 0
    _colour: list[tuple[int, int, np.ndarray]] = field(default_factory=list)  # (stamp, arrival number, image)
    _depth: list[tuple[int, int, np.ndarray]] = field(default_factory=list)
    _last_ns: int | None = None
    _seq: int = 0

    def __post_init__(self) -> None:
        if self.tolerance_ns < 0 or self.max_pending < 1:
            raise ValueError(f"tolerance_ns must be ≥ 0 and max_pending ≥ 1, got {self.tolerance_ns}, {self.max_pending}")

    def add_colour(self, stamp_ns: int, rgb: np.ndarray) -> list[RgbdFrame]:
        """A colour image arrived; the frames complete now (zero or one)."""
        return self._add(self._colour, int(stamp_ns), rgb)

    def add_depth(self, stamp_ns: int, depth: np.ndarray) -> list[RgbdFrame]:
        """A depth image (metres, aligned to colour) arrived; the frames complete now (zero or one)."""
        return self._add(self._depth, int(stamp_ns), depth)

    def clear(self) -> None:
        """Forget every waiting half and the last frame's stamp (the stream started again)."""
        self.unpaired += len(self._colour) + len(self._depth)
        self._colour.clear()
        self._depth.clear()
        self._last_ns = None

    @property
    def pending(self) -> int:
        """How many halves wait for their other half."""
        return len(self._colour) + len(self._depth)

    def _add(self, queue: list, stamp_ns: int, data: np.ndarray) -> list[RgbdFrame]:
        last = self._last_ns
        # frames go forward: a colour image at or before the last frame's, or a depth image too old to pair with
        # any later colour image, is late; more than a second back it is a new stream (a replay started again)
        if last is not None and (stamp_ns <= last if queue is self._colour else stamp_ns < last - self.tolerance_ns):
            if stamp_ns < last - 10**9:
                self.clear()
            else:
                self.unpaired += 1
                return []
        self._seq += 1
        queue.append((stamp_ns, self._seq, data))
        queue.sort(key=lambda item: item[0])
        while len(queue) > self.max_pending:  # the half waiting longest goes (after a restart: the old stream's)
            queue.pop(min(range(len(queue)), key=lambda k: queue[k][1]))
            self.unpaired += 1
        return self._match()

    def _match(self) -> list[RgbdFrame]:
        best = None
        for i, (tc, _, _) in enumerate(self._colour):
            for j, (td, _, _) in enumerate(self._depth):
                gap = abs(tc - td)
                if gap <= self.tolerance_ns and (best is None or gap < best[0]):
                    best = (gap, i, j)
            if best is not None:  # the oldest colour image that has a partner goes first
                break
        if best is None:
            return []
        _, i, j = best
        tc, _, rgb = self._colour[i]
        _, _, depth = self._depth[j]
        del self._colour[: i + 1], self._depth[: j + 1]  # older halves left behind can never pair now
        try:
            frame = RgbdFrame(tc, rgb, depth)
        except InputError:  # not aligned, wrong dtype: this pair is dropped, the next may be fine
            self.unpaired += i + j + 2
            raise
        self.unpaired += i + j
        self._last_ns = tc
        return [frame]
