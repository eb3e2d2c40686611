"""Start one node and spin it until Ctrl-C or SIGTERM: what ``pomona ros <node>`` runs.

``ros_args`` are the usual ROS 2 command-line arguments (``--ros-args -p name:=value
--params-file params.yaml -r scan:=/front/scan``), handed to ``rclpy.init``. A node
that cannot start (a bad parameter, a missing model file) raises a
:class:`~pomona.errors.PomonaError` with one clear line; rclpy is shut down either way.
On SIGINT or SIGTERM the node's ``close()`` runs while it can still publish: the follow
node sends a last zero ``cmd_vel``.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from typing import Any

from pomona.errors import ConfigError, PomonaError
from pomona.ros.runtime import import_rclpy

#: node name → (module, class)
NODES = {
    "people": ("pomona.ros.people", "PeopleNode"),
    "follow": ("pomona.ros.follow", "FollowNode"),
    "follow-rgbd": ("pomona.ros.follow_rgbd", "RgbdFollowNode"),
    "trunks": ("pomona.ros.trunks", "TrunksNode"),
    "navline": ("pomona.ros.navline", "NavLineNode"),
}


def make_node(kind: str, **kwargs: Any) -> Any:
    """Construct the node ``kind`` (rclpy must be initialised); bad parameters become a :class:`ConfigError`."""
    if kind not in NODES:
        raise ConfigError(f"unknown node {kind!r}; the nodes are: {', '.join(NODES)}")
    module, cls = NODES[kind]
    node_cls = getattr(importlib.import_module(module), cls)
    try:
        return node_cls(**{k: v for k, v in kwargs.items() if v is not None})
    except PomonaError:
        raise
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"pomona ros {kind}: {exc}") from None


def _interrupt(signum, frame) -> None:  # noqa: ARG001 — a signal handler's signature
    raise KeyboardInterrupt


EXECUTORS = ("single", "events")


def make_executor(kind: str) -> Any:
    """rclpy's ``SingleThreadedExecutor`` (``single``) or ``EventsExecutor`` (``events``: a C++ event loop).

    Both run every callback of the node on one thread, in order. ``single`` is the
    default: ``benchmarks/bench_ros.py`` measured no difference in latency between the two
    here, and ``EventsExecutor`` is marked experimental in Jazzy's rclpy.
    """
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()
    raise ConfigError(f"unknown executor {kind!r}; choose one of: {', '.join(EXECUTORS)}")


def run_node(kind: str, ros_args: Sequence[str] = (), executor_kind: str = "single", **kwargs: Any) -> dict:
    """Initialise rclpy with ``ros_args``, run node ``kind`` until SIGINT / SIGTERM; return its message counts.

    rclpy's own signal handlers are off (``SignalHandlerOptions.NO``): they shut the
    context down at once, and then nothing more could be published. Here SIGINT and
    SIGTERM raise ``KeyboardInterrupt`` in the spin loop (which returns to Python every
    0.1 s), the node's ``close()`` runs with the context still up — the follow node's
    last zero ``cmd_vel``, the trunk node's shutdown detection reach their subscribers —
    and then rclpy is shut down.
    """
    import signal

    rclpy = import_rclpy()
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    try:
        rclpy.init(args=["pomona"] + list(ros_args), signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 — rclpy raises RCLError (and others) for bad ROS arguments
        raise ConfigError(f"rclpy could not start with the ROS arguments {' '.join(ros_args)}: "
                          f"{type(exc).__name__}: {' '.join(str(exc).split())}") from None
    # both explicitly: a process started in the background may have SIGINT ignored from its parent
    old = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        node = make_node(kind, **kwargs)
        executor = make_executor(executor_kind)
        executor.add_node(node.ros.node)
        try:
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        return {"received": dict(node.ros.received), "dropped": dict(node.ros.dropped)}
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            summary = node.ros.timing_summary()
            if summary:
                node.ros.log.info(f"time per message (decode + handling, median / p99): {summary}")
            node.ros.destroy()
        if rclpy.ok():
            rclpy.shutdown()
