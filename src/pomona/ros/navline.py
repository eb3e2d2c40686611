"""``pomona ros navline``: the navigation line from a rolling 2D lidar, live (seed 004 §2.3–§2.5).

The node runs the two objects ``pomona rows navline`` runs over a recording
(:func:`pomona.rows.pipeline.run_recording`): a :class:`~pomona.rows.frames.FrameAssembler`
fed message by message — encoder, wheels, IMU and scans in whatever interleaving they
arrive — and a :class:`~pomona.rows.navline.NavLineEstimator` run on each assembled
frame (one roll sweep). Results go out with the builders of the offline MCAP
(:func:`pomona.viz.navmcap.write_frame_messages`), in frame ``mount_frame``
(``laser_mount`` = O3d) at the frame's stamp (the sweep's end):

=====================  ==============================  ====================================================
topic                  type                            content
=====================  ==============================  ====================================================
``rows/navline``       nav_msgs/Path                   the navigation line from x = 0 to 10 m (frames
                                                       with a line)
``rows/lines``         visualization_msgs/MarkerArray  left and right row lines (green), navigation line
                                                       (red); every frame
``rows/navline_kb``    std_msgs/String                 ``stamp_ns,k,b,status`` per frame (the row of
                                                       ``navlines.csv`` plus the status; ``nan`` without a
                                                       line), floats exact (``repr``)
``rows/cloud``,        sensor_msgs/PointCloud2         the frame's cloud, Patchwork++'s ground, the trunk
``rows/ground``,                                       points — only with ``publish_clouds`` (big: ~180k
``rows/trunks``                                        points per 8 s sweep)
=====================  ==============================  ====================================================

Inputs (sensor-data QoS, topics from :class:`~pomona.rows.config.RowsConfig`:
``config.scan_topic`` ``/scan``, ``config.servo_topic`` ``/servo``, ``config.wheels_topic``
``/wheels``, ``config.imu_topic`` ``/imu``); message rules in :mod:`pomona.ros.navline_inputs`.

Parameters: ``config_file`` and the whole :class:`RowsConfig` under ``config.``;
``lever_arm`` (``[0, 0, 0]``: ``base_link → laser_mount`` translation ``x_3d2r`` of eq.
20 — offline it comes from ``/tf_static``; ``tf2_msgs`` has no PyPI wheel, so live it
is this parameter, or ``/tf_static`` where ``tf2_msgs`` is importable and the parameter
is all zero); ``scan_frame``; ``idle_s`` (2 s); ``publish_clouds`` (false).

Differences from a recording, and what keeps the results equal:

* **Sweep span.** Offline, ``assembly.min_sweep_deg`` unset means 80 % of the angle
  range the *whole* encoder stream covers; live that is unknown, so unset means 50°
  (5/6 of the seed's φ = 60°). Set ``config.assembly.min_sweep_deg`` on both for equal
  frames (only the first stretch and the one after the last turn depend on it).
* **End of stream.** A recording ends with ``FrameAssembler.finish`` (the stretch after
  the last turn is a frame when it spans a sweep). Live, when no scan has arrived for
  ``idle_s`` (a stopped driver or bag), the node does the same, once per pause.
* **Motion streams reach a sweep's end later live.** The assembler emits a frame once
  the wheels reach the sweep's end − 50 ms and the IMU half its smoothing window past it
  (``motion.imu_smoothing_s`` 0.25 s: the centred mean of the last orientations needs the
  samples up to 0.125 s after the end; :meth:`~pomona.rows.frames.FrameAssembler._motion_ready`).
  Before that rule, a servo faster than ~15°/s gave live lines that differed from the
  offline ones (measured at 20°/s: 5·10⁻⁴ in k, 0.5 mm in b); at the seed's 7.5°/s the
  test checks equality, the 20°/s case was not measured again.
* **The estimator runs on a worker thread** (frames in order), so the executor keeps
  taking encoder samples (180 Hz, queue depth 5) while a frame is processed.

Measured (``tests/ros/test_navline_node.py``, 3 s sweeps): on a replayed simulator
recording the published (k, b) and stamps equal :func:`~pomona.rows.pipeline.run_recording`'s
exactly; a child process fed at the recording's pace loses no message.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor, wait

import numpy as np

from pomona.ros.checks import ScanIntake
from pomona.ros.navline_inputs import LeverArmFromTf, StreamIntake
from pomona.ros.node import PomonaNode
from pomona.ros.params import vector_param

NAME = "pomona_navline"
KB_TOPIC = "/rows/navline_kb"
CLOUD_TOPICS = ("/rows/cloud", "/rows/ground", "/rows/trunks")


MAX_PENDING = 3  # frames waiting for the estimator (8 s sweeps; one takes ~30 ms)


def kb_text(result) -> str:
    """``stamp_ns,k,b,status`` of one frame result (seed 004 eq. 30's line ``y = k·x + b`` in O3d; exact floats)."""
    k, b = (math.nan, math.nan) if result.line is None else (float(result.line.k), float(result.line.b))
    return f"{int(result.stamp_ns)},{k!r},{b!r},{result.status}"


class NavLineNode:
    """The navigation-line node (seed 004 §2.3–§2.5; see the module docstring)."""

    def __init__(self, *, config_file: str = "", overrides: list[str] | None = None) -> None:
        from pomona.rows.config import RowsConfig
        from pomona.rows.frames import FrameAssembler
        from pomona.rows.navline import NavLineEstimator
        from pomona.viz.navmcap import TOPICS

        self.ros = ros = PomonaNode(NAME)
        config_file = ros.param("config_file", config_file, "a Pomona YAML of RowsConfig ('' = none)")
        self.cfg = cfg = ros.load_config(RowsConfig(), config_file=config_file, overrides=overrides)
        lever = vector_param(ros.param("lever_arm", [0.0, 0.0, 0.0], "base_link → laser_mount translation "
                                       "x_3d2r (m, eq. 20); offline from /tf_static"), "lever_arm", "x, y, z")
        self.idle_s = float(ros.param("idle_s", 2.0, "s without a scan: the stream ended, close the last stretch "
                                      "(as at the end of a recording); <= 0: never"))
        self.publish_clouds = bool(ros.param("publish_clouds", False, "also publish rows/cloud, rows/ground, "
                                             "rows/trunks (PointCloud2, big)"))
        self.intake = ScanIntake(ros.param("scan_frame", "", "expected header.frame_id ('' = the first scan's)"))
        self.streams = StreamIntake(cfg.servo_joint)
        self.asm = FrameAssembler(cfg, lever_arm=lever)
        self.est = NavLineEstimator(cfg, keep_clouds=self.publish_clouds)
        self.frame_id = cfg.mount_frame
        for topic, msgtype in TOPICS.items():
            if self.publish_clouds or topic not in CLOUD_TOPICS:
                ros.add_topic(topic, msgtype)
        ros.add_topic(KB_TOPIC, "std_msgs/msg/String")
        self.results: deque = deque(maxlen=10_000)  # the FrameResults published (for tests and benchmarks)
        self.frame_times: deque = deque(maxlen=10_000)  # wall time of est.update + publishing, s
        self.wheels_seen = 0
        self._notes = 0
        self._last_scan: float | None = None
        self._finished = True  # nothing since the last finish
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="navline")
        self._pending: list[Future] = []
        self._lock = threading.Lock()
        ros.subscribe(cfg.scan_topic, "sensor_msgs/msg/LaserScan", self.on_scan, "sensor")
        ros.subscribe(cfg.servo_topic, "sensor_msgs/msg/JointState", self.on_servo, "sensor")
        ros.subscribe(cfg.wheels_topic, "sensor_msgs/msg/JointState", self.on_wheels, "sensor")
        if cfg.motion.use_imu:
            ros.subscribe(cfg.imu_topic, "sensor_msgs/msg/Imu", self.on_imu, "sensor")
        self._tf_lever(lever)
        ros.timer(0.1, self.on_timer)
        span = cfg.assembly.min_sweep_deg
        ros.log.info(f"navigation line from {cfg.scan_topic} rolled by {cfg.servo_topic} (joint {cfg.servo_joint!r}), "
                     f"wheels {cfg.wheels_topic}" + (f", IMU {cfg.imu_topic}" if cfg.motion.use_imu else "")
                     + f"; lever arm {lever.tolist()} m; a sweep spans >= "
                     + (f"{span:g}°" if span is not None else "50° (config.assembly.min_sweep_deg unset: the live default)"))

    def _tf_lever(self, lever: np.ndarray) -> None:
        """Where ``tf2_msgs`` is importable and ``lever_arm`` is zero, take the lever arm from ``/tf_static``."""
        from pomona.ros.runtime import RosUnavailable

        if lever.any():
            return
        try:
            tf = LeverArmFromTf(self.cfg.base_frame, self.cfg.mount_frame)

            def on_tf(msg) -> None:
                found = tf.add_message(msg)
                if found is not None:
                    self.asm.lever_arm = found
                    self.ros.log.info(f"lever arm {found.tolist()} m from /tf_static")

            self.ros.subscribe("/tf_static", "tf2_msgs/msg/TFMessage", on_tf, "latched")
        except RosUnavailable:
            self.ros.log.info("tf2_msgs is not installed (no wheel on PyPI): the lever arm comes from the "
                              "'lever_arm' parameter")

    # -- inputs (executor thread: the assembler is touched only here) -----------------------------
    def on_servo(self, msg) -> None:
        """One encoder sample (eq. 14)."""
        t, theta = self.streams.encoder(msg)
        self.asm.add_encoder(t, theta)

    def on_wheels(self, msg) -> None:
        """One set of wheel speeds (eqs. 15–16)."""
        t, v = self.streams.wheels(msg)
        self.asm.add_wheels(t, v)
        self.wheels_seen += 1

    def on_imu(self, msg) -> None:
        """One IMU orientation (eq. 17)."""
        t, q = self.streams.imu(msg)
        self.asm.add_imu(t, q)

    def on_scan(self, msg) -> None:
        """One scan: buffer it; hand the frames it completes to the worker."""
        scan = self.intake.take(msg)
        self._last_scan = time.monotonic()
        self._finished = False
        self._submit(self.asm.add_scan(scan))

    def on_timer(self) -> None:
        """Log the assembler's new notes; close the last stretch once the scans stopped for ``idle_s``."""
        notes = self.asm.notes
        for text in notes[self._notes:]:
            self.ros.log.warning(text)
        self._notes = len(notes)
        if self.asm.sweeps and not self.wheels_seen and self.cfg.motion.enabled:
            self.ros.warn("no wheels", f"a sweep is complete but no wheel speeds arrived on {self.cfg.wheels_topic}: "
                          "waiting (motion compensation needs them; config.motion.enabled=false assembles without)")
        if self.idle_s > 0 and not self._finished and self._last_scan is not None \
                and time.monotonic() - self._last_scan > self.idle_s:
            try:
                self.finish(f"no scan for {self.idle_s:g} s")
            except Exception as exc:  # noqa: BLE001 — a timer callback must not stop the executor
                self.ros.warn("finish", f"closing the last stretch failed: {type(exc).__name__}: {exc}")

    def finish(self, why: str = "") -> int:
        """The stream ended: emit the stretch after the last turn if it is a sweep (as offline); returns the frames."""
        self._finished = True
        frames = self.asm.finish()
        if why:
            self.ros.log.info(f"{why}: stream ended, {len(frames)} last frame(s)")
        self._submit(frames)
        return len(frames)

    # -- frames (worker thread: the estimator is touched only there) ------------------------------
    def _submit(self, frames) -> None:
        """Queue frames for the worker; beyond ``MAX_PENDING`` waiting frames, new ones are dropped (logged):
        each holds a whole sweep's cloud, and a line late by several sweeps is of no use to the robot."""
        with self._lock:
            self._pending = [f for f in self._pending if not f.done()]
            for frame in frames:
                if len(self._pending) >= MAX_PENDING:
                    self.ros.drop("frames", f"the estimator is {len(self._pending)} frames behind: a frame was skipped")
                    continue
                self._pending.append(self._pool.submit(self._process, frame))

    def _process(self, frame) -> None:
        from pomona.io.typestore import get_typestore
        from pomona.viz.navmcap import write_frame_messages

        t0 = time.perf_counter()
        try:
            res = self.est.update(frame)
            write_frame_messages(self.ros, res, self.frame_id)
            self.ros.write(KB_TOPIC, res.stamp_ns, get_typestore().types["std_msgs/msg/String"](data=kb_text(res)))
        except Exception as exc:  # noqa: BLE001 — one bad frame (or a shut-down context) must not stop the node
            self.ros.warn(f"frame: {type(exc).__name__}", f"frame {frame.index} at {frame.stamp_ns} failed: "
                          f"{type(exc).__name__}: {exc}")
            return
        self.frame_times.append(time.perf_counter() - t0)
        self.results.append(res)
        line = "no line" if res.line is None else f"y = {res.line.k:.4f}·x + {res.line.b:+.3f}"
        self.ros.log.debug(f"frame {res.index} ({res.status}): {line}, {res.counts.get('points', 0)} points")

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Wait until every frame handed to the worker is processed (tests, shutdown)."""
        with self._lock:
            pending = list(self._pending)
        done, not_done = wait(pending, timeout=timeout)
        return not not_done

    def close(self) -> None:
        """Shutdown: close the last stretch as at a recording's end, let the worker finish, stop it."""
        try:
            if not self._finished:
                self.finish("shutting down")
        except Exception as exc:  # noqa: BLE001 — never fail the shutdown
            self.ros.log.warning(f"closing the last stretch failed: {exc}")
        self.wait_idle(timeout=10.0)
        self._pool.shutdown(wait=True)
        per = f" ({1e3 * float(np.median(self.frame_times)):.1f} ms each, median)" if self.frame_times else ""
        self.ros.log.info(f"{len(self.results)} frames{per}; messages received per topic: "
                          + ", ".join(f"{k} {v}" for k, v in sorted(self.ros.received.items())))
