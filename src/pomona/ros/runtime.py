"""Import rclpy lazily, with one clear error when the ROS 2 extra is not installed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pomona.errors import PomonaError

INSTALL_HINT = "install the ROS 2 front ends with: pip install 'pomona[ros]' (ROS 2 Jazzy wheels from PyPI)"


class RosUnavailable(PomonaError):
    """rclpy (or a message package a node needs) cannot be imported."""


def import_rclpy() -> Any:
    """The ``rclpy`` module, or :class:`RosUnavailable` saying how to install it."""
    try:
        import rclpy
    except ImportError as exc:
        raise RosUnavailable(f"ROS 2 is not available ({exc}); {INSTALL_HINT}") from None
    return rclpy


def ros_available() -> tuple[bool, str]:
    """Whether rclpy and the message packages the nodes use import here, and why not."""
    try:
        import_rclpy()
        from pomona.ros.wire import NODE_TYPES, rclpy_type

        for name in NODE_TYPES:
            rclpy_type(name)
    except RosUnavailable as exc:
        return False, str(exc)
    return True, ""


def fastdds_profile() -> Path:
    """The packaged Fast DDS profile for camera images between processes (a 32 MB shared-memory segment).

    Set ``FASTRTPS_DEFAULT_PROFILES_FILE`` to it for every process on the robot; why and what it changes:
    the XML's comment and ``benchmarks/bench_ros_rgbd.py``.
    """
    return Path(__file__).with_name("fastdds_large_images.xml")
