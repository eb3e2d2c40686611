"""What makes an incoming LaserScan unusable for a node: each check gives a reason, or "".

A node logs the reason (throttled) and drops the message; it never dies on one bad
message. Conversion problems of :func:`pomona.io.convert.laserscan_from_msg`
(NaN angles, inverted range limits, intensities of another length) are caught by
the node the same way. NaN or infinite *ranges* are not a reason to drop a scan:
REP 117 uses them for "no return", and :meth:`pomona.types.LaserScan.valid_mask`
masks them; :func:`invalid_fraction` lets the node say when most beams are invalid.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pomona.types import LaserScan


def beam_count_problem(msg: Any) -> str:
    """Why ``len(ranges)`` disagrees with ``angle_min``, ``angle_max`` and ``angle_increment``, or ""."""
    n = len(msg.ranges)
    if n == 0:
        return "LaserScan has no ranges"
    a0, a1, inc = float(msg.angle_min), float(msg.angle_max), float(msg.angle_increment)
    if not (math.isfinite(a0) and math.isfinite(a1) and math.isfinite(inc)) or inc == 0.0:
        return f"LaserScan angles are not finite (min {a0}, max {a1}, increment {inc})"
    expected = (a1 - a0) / inc + 1.0
    # drivers disagree on whether angle_max is the last beam's angle or one increment beyond it
    if not (expected - 1.5 <= n <= expected + 1.5):
        return (f"LaserScan has {n} ranges but its angles ({a0:.4f} … {a1:.4f} by {inc:.6f} rad) "
                f"give {expected:.0f} beams")
    return ""


def frame_problem(frame_id: str, expected: str) -> str:
    """Why ``frame_id`` is not the expected scan frame (``expected`` "" accepts any), or ""."""
    if not frame_id:
        return "LaserScan has an empty header.frame_id"
    if expected and frame_id.lstrip("/") != expected.lstrip("/"):
        return f"LaserScan is in frame {frame_id!r}, not {expected!r}"
    return ""


def layout_problem(scan: LaserScan, first: LaserScan | None) -> str:
    """Why ``scan`` has another beam layout than the first scan the node took, or ""."""
    if first is None:
        return ""
    if scan.n_beams != first.n_beams:
        return f"LaserScan has {scan.n_beams} beams; this stream's first scan had {first.n_beams}"
    if abs(scan.angle_min - first.angle_min) > 1e-6 or abs(scan.angle_increment - first.angle_increment) > 1e-9:
        return "LaserScan angles changed from this stream's first scan"
    return ""


def invalid_fraction(scan: LaserScan) -> float:
    """The fraction of beams that are NaN, infinite or outside ``[range_min, range_max]``."""
    return float(1.0 - np.count_nonzero(scan.valid_mask()) / max(scan.n_beams, 1))


class ScanIntake:
    """A node's LaserScan intake: checks, conversion, and the stream's first layout (explicit state).

    :meth:`take` returns the :class:`LaserScan` or raises ``ValueError`` with the reason;
    ``expected_frame`` "" takes the first scan's frame as the stream's.
    """

    def __init__(self, expected_frame: str = "") -> None:
        self.expected_frame = expected_frame
        self.first: LaserScan | None = None

    def take(self, msg: Any) -> LaserScan:
        """Check and convert one ``sensor_msgs/LaserScan`` (rosbags message object)."""
        from pomona.io.convert import laserscan_from_msg

        problem = beam_count_problem(msg) or frame_problem(str(msg.header.frame_id), self.expected_frame)
        if problem:
            raise ValueError(problem)
        scan = laserscan_from_msg(msg)
        problem = layout_problem(scan, self.first)
        if problem:
            raise ValueError(problem)
        if self.first is None:
            self.first = scan
            self.expected_frame = self.expected_frame or scan.frame_id
        return scan
