"""A minimal little-endian CDR (XCDR1) writer for the few message types a live node publishes per scan.

``rosbags`` serialises any message, but a ROS 2 node on a 40 Hz lidar pays for its
generality: building the nested message objects of a MarkerArray and walking them took
≈ 0.1 ms per scan of the people node's ≈ 0.15 ms of result messages (issue 8's goal: the
front end adds ≤ 1 ms). This writer emits the same bytes directly: the 4-byte
encapsulation header (``00 01 00 00``, CDR little endian), then each primitive aligned to
its size relative to the start of the payload, strings as ``uint32`` length (with the
NUL) + bytes + NUL, sequences as ``uint32`` count + elements — the OMG CDR rules
``rosbags`` and Fast CDR follow. Every message built with it is tested byte for byte
against ``rosbags.serialize_cdr`` (``tests/io/test_cdr_writer.py``).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

_ZEROS = bytes(8)


class CdrWriter:
    """Append primitives to a CDR buffer with the right alignment; :meth:`bytes` gives the message."""

    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray(b"\x00\x01\x00\x00")

    def _align(self, n: int) -> None:
        pad = -(len(self.buf) - 4) % n
        if pad:
            self.buf += _ZEROS[:pad]

    def u32(self, v: int) -> None:
        """``uint32``."""
        self._align(4)
        self.buf += struct.pack("<I", v)

    def i32(self, v: int) -> None:
        """``int32``."""
        self._align(4)
        self.buf += struct.pack("<i", v)

    def i32s(self, *v: int) -> None:
        """Consecutive ``int32`` fields."""
        self._align(4)
        self.buf += struct.pack(f"<{len(v)}i", *v)

    def f32s(self, *v: float) -> None:
        """Consecutive ``float32`` fields."""
        self._align(4)
        self.buf += struct.pack(f"<{len(v)}f", *v)

    def f64s(self, *v: float) -> None:
        """Consecutive ``float64`` fields."""
        self._align(8)
        self.buf += struct.pack(f"<{len(v)}d", *v)

    def boolean(self, v: bool) -> None:
        """``bool`` (one byte)."""
        self.buf.append(1 if v else 0)

    def string(self, s: str) -> None:
        """``string``: length with the terminating NUL, the UTF-8 bytes, NUL."""
        b = s.encode()
        self.u32(len(b) + 1)
        self.buf += b
        self.buf.append(0)

    def octets(self, data: bytes) -> None:
        """``uint8[]``: count, bytes."""
        self.u32(len(data))
        self.buf += data

    def time(self, stamp_ns: int) -> None:
        """``builtin_interfaces/Time`` of integer nanoseconds (``int32 sec``, ``uint32 nanosec``)."""
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        self._align(4)
        self.buf += struct.pack("<iI", sec, nsec)

    def header(self, stamp_ns: int, frame_id: str) -> None:
        """``std_msgs/Header``."""
        self.time(stamp_ns)
        self.string(frame_id)

    def poses(self, rows: Sequence[Sequence[float]]) -> None:
        """``geometry_msgs/Pose[]`` from rows ``x, y, z, qx, qy, qz, qw``."""
        self.u32(len(rows))
        for r in rows:
            self.f64s(*r)

    def bytes(self) -> bytes:
        """The serialised message."""
        return bytes(self.buf)


def pose_array_cdr(stamp_ns: int, frame_id: str, rows: Sequence[Sequence[float]]) -> bytes:
    """``geometry_msgs/PoseArray``: header and poses (rows ``x, y, z, qx, qy, qz, qw``)."""
    w = CdrWriter()
    w.header(stamp_ns, frame_id)
    w.poses(rows)
    return w.bytes()


def string_cdr(text: str) -> bytes:
    """``std_msgs/String``."""
    w = CdrWriter()
    w.string(text)
    return w.bytes()
