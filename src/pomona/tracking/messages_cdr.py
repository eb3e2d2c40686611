"""The people node's per-scan result messages as CDR bytes, without building message objects (issue 8 latency).

The same content as :func:`pomona.tracking.outputs.write_track_messages` (one definition:
:func:`~pomona.tracking.outputs.detection_rows`, :func:`~pomona.tracking.outputs.track_rows`,
:func:`~pomona.tracking.outputs.marker_specs`), written by :class:`pomona.io.cdr_writer.CdrWriter`;
the bytes equal ``rosbags``' serialisation of the offline messages (tested).
"""

from __future__ import annotations

from collections.abc import Collection

from pomona.io.cdr_writer import CdrWriter, pose_array_cdr
from pomona.tracking.outputs import MARKER_LIFETIME_NS, MarkerSpec, detection_rows, marker_specs, track_rows
from pomona.tracking.pipeline import TrackFrame


def marker_array_cdr(stamp_ns: int, frame_id: str, specs: list[MarkerSpec]) -> bytes:
    """``visualization_msgs/MarkerArray`` of ``specs`` (every marker: ``action`` ADD, the header of the array,
    lifetime 0.3 s, no colours, texture, UV coordinates or mesh)."""
    w = CdrWriter()
    w.u32(len(specs))
    for ns, mid, kind, pos, quat, scale, color, text, points in specs:
        w.header(stamp_ns, frame_id)
        w.string(ns)
        w.i32s(mid, kind, 0)
        w.f64s(*pos, *quat, *scale)
        w.f32s(*color)
        w.i32s(0, MARKER_LIFETIME_NS)  # Duration: int32 sec, uint32 nanosec (< 2**31)
        w.boolean(False)  # frame_locked
        w.u32(len(points))
        for p in points:
            w.f64s(*p)
        w.u32(0)  # colors
        w.string("")  # texture_resource
        w.header(stamp_ns, frame_id)  # texture: CompressedImage (header, format, data)
        w.string("")
        w.u32(0)
        w.u32(0)  # uv_coordinates
        w.string(text)
        w.string("")  # mesh_resource
        w.string("")  # mesh_file: filename, data
        w.u32(0)
        w.boolean(False)  # mesh_use_embedded_materials
    return w.bytes()


def track_messages_cdr(frame: TrackFrame, tracks, topics: Collection[str] | None = None) -> dict[str, bytes]:
    """``/people/detections``, ``/people/tracks`` and ``/people/markers`` of one scan as CDR — only those in ``topics``
    (None: all three); a topic nobody subscribes to is not built."""
    stamp = max(int(frame.stamp_ns), 0)
    build = {"/people/detections": lambda: pose_array_cdr(stamp, frame.frame_id, detection_rows(frame)),
             "/people/tracks": lambda: pose_array_cdr(stamp, frame.frame_id, track_rows(tracks)),
             "/people/markers": lambda: marker_array_cdr(stamp, frame.frame_id, marker_specs(tracks, frame))}
    return {topic: make() for topic, make in build.items() if topics is None or topic in topics}
