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

import re
import time
import warnings
from collections import Counter, deque
from collections.abc import Callable
from typing import Any, TypeVar

from pydantic import BaseModel

from pomona.ros.params import build_config, flatten
from pomona.ros.runtime import import_rclpy
from pomona.ros.wire import decode, encode, rclpy_type, warm_decoder

M = TypeVar("M", bound=BaseModel)
WARN_EVERY_S = 5.0  # a repeated drop reason is logged at most this often (each new reason at once)
_NUMBERS = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|nan|inf")


def reason_key(reason: str) -> str:
    """A drop reason without its numbers: the key its count and log throttling go by (bounded in practice)."""
    return _NUMBERS.sub("#", reason)


ABSOLUTE = ("/tf", "/tf_static", "/clock")  # global by convention: never namespaced


def topic_name(topic: str) -> str:
    """A bag topic as a node-relative ROS name: ``/people/tracks`` → ``people/tracks`` (``/tf_static`` stays global)."""
    return topic if topic in ABSOLUTE else topic.lstrip("/")


def qos(kind: str) -> Any:
    """The rclpy QoS profile for ``sensor`` (best effort), ``reliable``, ``latched`` (transient local) or ``tf``
    (tf2_ros's listener: reliable, volatile, depth 100)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    if kind == "sensor":
        return qos_profile_sensor_data
    if kind == "reliable":
        return QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    if kind == "tf":
        return QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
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
        self.sent: Counter[str] = Counter()  # messages published per topic (as added)
        #: seconds per handled message (decode + handler), per topic, the last 10,000
        self.handle_s: dict[str, deque[float]] = {}
        self.pipeline_s: deque[float] = deque(maxlen=10_000)  # the offline pipeline object's own time per scan
        self._pubs: dict[str, tuple[Any, str, bool]] = {}
        self._warned: dict[str, float] = {}
        # the pipelines' warnings (a tracker reset on a clock jump …) go to the ROS log, from any thread
        self._showwarning = warnings.showwarning
        warnings.showwarning = self._show_warning

    def _show_warning(self, message, category, filename, lineno, file=None, line=None) -> None:
        text = f"{category.__name__}: {message}"
        self.warn(reason_key(text), text)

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
        self._check_unknown_config({f"config.{key}" for key, _, _ in declared})
        changed = {}
        for key, value, description in declared:
            got = self.param(f"config.{key}", value, description)
            if got != value:
                changed[key] = got
        final = build_config(model, base=first, changed=changed, source=f"{self.node.get_name()} parameters")
        self._show_derived(declared, final)
        return final

    def _check_unknown_config(self, known: set[str]) -> None:
        """A ``config.*`` parameter given (``-p``, a params file) that names no config leaf is an error, not ignored.

        rclpy keeps a parameter nobody declares without a word; a misspelt ``config.supervisor.stale_after_s`` (it is
        ``config.follow.supervisor.stale_after_s`` on the RGB-D node) would leave the default in force unseen.
        """
        given = getattr(self.node, "_parameter_overrides", None)  # rclpy's overrides from the command line and files
        if given is None:  # a private attribute of rclpy's Node (Jazzy): say so rather than stop checking unseen
            self.log.warning("cannot list the parameters given (rclpy changed): misspelt config.* parameters are "
                             "not detected")
            return
        unknown = sorted(n for n in given if n.startswith("config.") and n not in known)
        if unknown:
            import difflib

            hints = [f"{n} (did you mean {m[0]}?)" if (m := difflib.get_close_matches(n, sorted(known), 1, 0.6)) else n
                     for n in unknown]
            raise ValueError(f"unknown config parameter(s) for {self.node.get_name()}: {', '.join(hints)} (a "
                             "parameters file shared by several nodes: give each node its own section)")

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

        times = self.handle_s.setdefault(name, deque(maxlen=10_000))

        def callback(data: bytes) -> None:
            t0 = time.perf_counter()
            self.received[name] += 1
            try:
                msg = decode(data, msgtype)
            except Exception as exc:  # noqa: BLE001 — any undecodable message is dropped, never fatal
                self.drop(name, f"cannot decode {msgtype} ({type(exc).__name__}: {exc})")
                return
            try:
                handler(msg)
            except Exception as exc:  # noqa: BLE001 — a bad message must not kill the node
                self.drop(name, str(exc) or type(exc).__name__)
            times.append(time.perf_counter() - t0)

        return self.node.create_subscription(rclpy_type(msgtype), name, callback, qos(kind), raw=True)

    def drop(self, topic: str, reason: str) -> None:
        """Count a dropped message and log why (each kind of reason at once, then at most every 5 s)."""
        key = reason_key(reason)
        self.dropped[key] += 1
        n = self.dropped[key]
        self.warn(key, f"dropped a message on {topic}: {reason}" + (f" ({n} of this kind so far)" if n > 1 else ""))

    def timer(self, period_s: float, callback: Callable[[], None], on_error: Callable[[], None] | None = None) -> Any:
        """A timer whose callback's exceptions are logged (throttled) instead of ending the node's spin.

        ``on_error`` runs after a failure (the follow node publishes zero velocity there).
        """
        def guarded() -> None:
            try:
                callback()
            except Exception as exc:  # noqa: BLE001 — a failing timer must not stop the node
                text = f"timer {getattr(callback, '__name__', 'callback')} failed: {type(exc).__name__}: {exc}"
                self.warn(reason_key(text), text)
                if on_error is not None:
                    on_error()

        return self.node.create_timer(period_s, guarded)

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
        if self.wants(topic):
            self.publish_cdr(topic, encode(msg, self._pubs[topic][1]))

    def wants(self, topic: str) -> bool:
        """Whether a message on ``topic`` would go anywhere: added, and latched or subscribed."""
        entry = self._pubs.get(topic)
        return entry is not None and (entry[2] or entry[0].get_subscription_count() > 0)

    def publish_cdr(self, topic: str, data: bytes) -> None:
        """Publish already serialised CDR ``data`` on ``topic`` (added) — :mod:`pomona.io.cdr_writer`'s bytes."""
        self._pubs[topic][0].publish(data)
        self.sent[topic] += 1

    def flush(self, topic: str, timeout_s: float = 0.5) -> bool:
        """Wait until the subscribers acknowledged what was published on ``topic`` (before the node goes away)."""
        from rclpy.duration import Duration

        entry = self._pubs.get(topic)
        return entry is None or entry[0].wait_for_all_acked(Duration(nanoseconds=int(timeout_s * 1e9)))

    def now_ns(self) -> int:
        """The node's clock (ROS time: sim time under ``use_sim_time``) in nanoseconds."""
        return int(self.node.get_clock().now().nanoseconds)

    def pipeline(self, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)`` — the offline pipeline object's step (``PeopleTracker.update``, ``Follower.on_scan``) —
        timed into ``pipeline_s``: what the front end adds is a message's handling time minus this, in one process."""
        t0 = time.perf_counter()
        try:
            return fn(*args)
        finally:
            self.pipeline_s.append(time.perf_counter() - t0)

    def timing_summary(self) -> str:
        """``topic: median / p99 ms over n`` of the handled messages (and the pipeline's own), for the log at shutdown."""
        import numpy as np

        parts = [f"{t} {1e3 * np.median(v):.2f} / {1e3 * np.percentile(v, 99):.2f} ms over {len(v)}"
                 for t, v in sorted(self.handle_s.items()) if v]
        if self.pipeline_s:
            v = self.pipeline_s
            parts.append(f"pipeline {1e3 * np.median(v):.2f} / {1e3 * np.percentile(v, 99):.2f} ms over {len(v)}")
        return "; ".join(parts)

    def destroy(self) -> None:
        """Destroy the underlying node (and give the warnings back to Python)."""
        if warnings.showwarning == self._show_warning:
            warnings.showwarning = self._showwarning
        self.node.destroy_node()
