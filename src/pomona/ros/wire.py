"""Messages on the wire as CDR bytes, read and written with the offline code's ``rosbags`` type store.

A node's subscriptions are *raw* (rclpy hands over the serialised CDR bytes) and
:func:`decode` turns them into the same ``rosbags`` message objects the offline
reader (:mod:`pomona.io.reader`) yields, so the same :mod:`pomona.io.convert`
functions make Pomona types of them. Results are built by the MCAP writers'
message builders (:mod:`pomona.io.to_ros`, :mod:`pomona.tracking.outputs`, …) and
:func:`encode` serialises them for ``Publisher.publish(bytes)``. rclpy's own
message classes are used only for their type support (what DDS matches topics by).

Measured here (``benchmarks/bench_ros.py``): deserialising a 768-beam LaserScan of the
leg_tracker bags with rosbags takes 5.6 µs (median), half of rclpy's own 11.1 µs.
"""

from __future__ import annotations

import importlib
from functools import lru_cache
from typing import Any

from pomona.ros.runtime import RosUnavailable

#: every message type a node subscribes or publishes (checked by :func:`pomona.ros.runtime.ros_available`)
NODE_TYPES = (
    "sensor_msgs/msg/LaserScan", "sensor_msgs/msg/JointState", "sensor_msgs/msg/Imu", "nav_msgs/msg/Odometry",
    "nav_msgs/msg/Path", "geometry_msgs/msg/PoseArray", "geometry_msgs/msg/Twist", "geometry_msgs/msg/PointStamped",
    "visualization_msgs/msg/MarkerArray", "std_msgs/msg/String", "geometry_msgs/msg/PoseStamped",
    "sensor_msgs/msg/PointCloud2",
)


@lru_cache(maxsize=None)
def rclpy_type(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Name`` (for its DDS type support)."""
    pkg, kind, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError) as exc:
        where = ("there is no wheel: build it with `pomona ros build-tf2`" if pkg == "tf2_msgs"
                 else f"it comes with the ros-jazzy-{pkg.replace('_', '-')} wheel")
        raise RosUnavailable(f"the ROS 2 message type {msgtype} is not installed ({exc}); {where}") from None


def tf2_available() -> tuple[bool, str]:
    """Whether ``tf2_msgs/msg/TFMessage`` imports *and* its C type support loads (what a publisher or subscription
    needs; a half-installed build imports but fails there), and why not."""
    try:
        cls = rclpy_type("tf2_msgs/msg/TFMessage")
        cls.__class__.__import_type_support__()
        if getattr(cls, "_TYPE_SUPPORT", None) is None:
            return False, "tf2_msgs imports but has no type support"
    except Exception as exc:  # noqa: BLE001 — any failure means the same: no /tf here
        return False, f"{type(exc).__name__}: {exc}"
    return True, ""


def decode(data: bytes | memoryview, msgtype: str) -> Any:
    """CDR bytes (with their 4-byte encapsulation header) → a rosbags message object."""
    from pomona.io.typestore import get_typestore

    return get_typestore().deserialize_cdr(data, msgtype)


def encode(msg: Any, msgtype: str) -> bytes:
    """A rosbags message object → CDR bytes, as rclpy's ``serialize_message`` would make them."""
    from pomona.io.typestore import get_typestore

    return bytes(get_typestore().serialize_cdr(msg, msgtype))


def warm_decoder(msgtype: str) -> None:
    """Build ``rosbags``' deserialiser of ``msgtype`` now rather than on the first message.

    It takes about 0.1 s; on a best-effort topic at 180 Hz (queue depth 5) that stall
    alone lost 12–17 encoder samples in a row (measured in ``tests/ros/test_navline_node.py``).
    """
    from rclpy.serialization import serialize_message

    try:
        decode(serialize_message(rclpy_type(msgtype)()), msgtype)
    except Exception:  # noqa: BLE001 — an empty message may not decode; the deserialiser is built anyway
        pass
