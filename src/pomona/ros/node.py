"""The scaffolding every Pomona node shares: parameters → config, raw subscriptions, CDR publishers, drop logging.

:class:`PomonaNode` wraps one ``rclpy.node.Node`` (composition: this module imports
rclpy only when a node is made). What it gives the nodes of this package:

* :meth:`~PomonaNode.param` — a node parameter (``model``, ``scan_topic`` …) with its
  default and description; :meth:`~PomonaNode.load_config` — a pydantic config
  declared leaf by leaf under ``config.`` (:mod:`pomona.ros.params`);
* :meth:`~PomonaNode.subscribe` — a raw subscription whose CDR bytes are decoded by
  :func:`pomona.ros.wire.decode`; any exception a handler raises on a message becomes
  one throttled warning and a count in :attr:`~PomonaNode.dropped`, and the node goes on;
* :meth:`~PomonaNode.add_topic` / :meth:`~PomonaNode.write` — the interface of
  :class:`pomona.io.writer.BagWriter`, so the MCAP writers' message builders publish
  live; a topic that was not added is not published (e.g. the input ``/scan``).
  ``/people/tracks`` becomes the relative name ``people/tracks``, so the node's
  namespace and ``--ros-args -r`` remaps apply.

QoS: sensor inputs use ROS's sensor-data profile (best effort, depth 5) as drivers
publish them; results are reliable (depth 10); ``/tf_static`` is transient-local.
"""

from __future__ import annotations

import time
import warnings
from collections import Counter
from collections.abc import Callable
from typing import Any, TypeVar

from pydantic import BaseModel

from pomona.ros.params import build_config, flatten
from pomona.ros.runtime import import_rclpy
from pomona.ros.wire import decode, encode, rclpy_type, warm_decoder

M = TypeVar("M", bound=BaseModel)
WARN_EVERY_S = 5.0  # a repeated drop reason is logged at most this often (each new reason at once)


def topic_name(topic: str) -> str:
    """A bag topic as a node-relative ROS name: ``/people/tracks`` → ``people/tracks``."""
    return topic.lstrip("/")


def qos(kind: str) -> Any:
    """The rclpy QoS profile for ``sensor`` (best effort), ``reliable`` or ``latched`` (transient local)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    if kind == "sensor":
        return qos_profile_sensor_data
    if kind == "reliable":
        return QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    if kind == "latched":
        return QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    raise ValueError(f"unknown QoS kind {kind!r}")


class PomonaNode:
    """One rclpy node with Pomona's parameter, subscription and publishing conventions."""

    def __init__(self, name: str) -> None:
        import_rclpy()
        from rclpy.node import Node

        self.node = Node(name)
        self.log = self.node.get_logger()
        self.dropped: Counter[str] = Counter()
        self.received: Counter[str] = Counter()
        self._pubs: dict[str, tuple[Any, str]] = {}
        self._warned: dict[str, float] = {}

    # -- parameters -------------------------------------------------------------------------------
    def param(self, name: str, default: Any, description: str = "") -> Any:
        """Declare node parameter ``name`` (any type; pydantic or the node checks it) and return its value."""
        from rcl_interfaces.msg import ParameterDescriptor

        desc = ParameterDescriptor(description=description, dynamic_typing=True)
        return self.node.declare_parameter(name, default, desc).value

    def load_config(self, base: M, *, config_file: str = "", overrides: list[str] | None = None) -> M:
        """``base`` updated by a Pomona YAML and ``--set`` overrides, then by the ``config.*`` parameters.

        Each leaf of the result is declared as parameter ``config.<dotted.name>`` with the
        value from file and overrides as its default, so ``--params-file`` and ``-p``
        win, and ``ros2 param get`` shows what the node runs with.
        """
        model = type(base)
        first = build_config(model, base=base, config_file=config_file, overrides=overrides,
                             source=f"{self.node.get_name()} config")
        declared = list(flatten(first))
        changed = {}
        for key, value, description in declared:
            got = self.param(f"config.{key}", value, description)
            if got != value:
                changed[key] = got
        final = build_config(model, base=first, changed=changed, source=f"{self.node.get_name()} parameters")
        self._show_derived(declared, final)
        return final

    def _show_derived(self, declared, final: BaseModel) -> None:
        """Set the ``config.*`` parameters whose values were derived anew (a spacing from a trellis type)."""
        from rclpy.parameter import Parameter

        updates = [Parameter(f"config.{k}", value=v) for (k, v, _), (_, old, _) in zip(flatten(final), declared)
                   if v != old]
        if updates:
            self.node.set_parameters(updates)

    # -- subscriptions ----------------------------------------------------------------------------
    def subscribe(self, topic: str, msgtype: str, handler: Callable[[Any], None], kind: str = "sensor") -> Any:
        """Subscribe ``topic`` raw; ``handler(rosbags message)`` per message, exceptions logged and counted.

        The type's deserialiser is built now (:func:`pomona.ros.wire.warm_decoder`), not on the first message.
        """
        name = topic_name(topic)
        warm_decoder(msgtype)

        def callback(data: bytes) -> None:
            self.received[name] += 1
            try:
                msg = decode(data, msgtype)
            except Exception as exc:  # noqa: BLE001 — any undecodable message is dropped, never fatal
                self.drop(name, f"cannot decode {msgtype} ({type(exc).__name__}: {exc})")
                return
            try:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    handler(msg)
            except Exception as exc:  # noqa: BLE001 — a bad message must not kill the node
                self.drop(name, str(exc) or type(exc).__name__)
                return
            for w in caught:  # the pipelines' warnings (a tracker reset …) go to the ROS log
                self.warn(f"{w.category.__name__}: {str(w.message)[:40]}", f"{w.category.__name__}: {w.message}")

        return self.node.create_subscription(rclpy_type(msgtype), name, callback, qos(kind), raw=True)

    def drop(self, topic: str, reason: str) -> None:
        """Count a dropped message and log why (each reason at once, then at most every 5 s)."""
        self.dropped[reason] += 1
        n = self.dropped[reason]
        self.warn(reason, f"dropped a message on {topic}: {reason}" + (f" ({n} so far)" if n > 1 else ""))

    def warn(self, key: str, text: str) -> None:
        """Log ``text`` as a warning, at most every 5 s per ``key``."""
        now = time.monotonic()
        if now - self._warned.get(key, -1e9) >= WARN_EVERY_S:
            self._warned[key] = now
            self.log.warning(text)

    # -- publishing (the BagWriter interface) -----------------------------------------------------
    def add_topic(self, topic: str, msgtype: str, *, latched: bool = False) -> None:
        """Advertise ``topic`` (reliable; transient local when ``latched``)."""
        pub = self.node.create_publisher(rclpy_type(msgtype), topic_name(topic), qos("latched" if latched else "reliable"))
        self._pubs[topic] = (pub, msgtype, latched)

    def write(self, topic: str, stamp_ns: int, msg: Any) -> None:
        """Publish ``msg`` (a rosbags message) on ``topic`` if it was added; ``stamp_ns`` is unused (kept for BagWriter).

        A topic nobody subscribes to is not serialised (latched topics always are, for late subscribers).
        """
        entry = self._pubs.get(topic)
        if entry is not None and (entry[2] or entry[0].get_subscription_count() > 0):
            entry[0].publish(encode(msg, entry[1]))

    def now_ns(self) -> int:
        """The node's clock (ROS time: sim time under ``use_sim_time``) in nanoseconds."""
        return int(self.node.get_clock().now().nanoseconds)

    def destroy(self) -> None:
        """Destroy the underlying node."""
        self.node.destroy_node()
