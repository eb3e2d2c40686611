"""``pomona ros trunks``: trunks along the rows from a side-scanning vertical lidar and GPS/INS poses (seed 003).

Seed 003's detection is a batch method — the HSMM decodes a whole row pass (§3.2.3) —
so the node buffers the scans and poses as they come (:mod:`pomona.ros.trunks_buffer`,
bounded) and runs the code of ``pomona trunks detect`` on everything buffered
(:func:`pomona.trunks.recording.assemble_scans` → :func:`pomona.trunks.pipeline.detect_trunks`,
the same functions the CLI calls on a file):

* when the stream goes idle — no scan for ``idle_s`` (2 s): the vehicle stopped, the
  pass ended, a bag finished;
* on demand — any ``std_msgs/String`` on ``trunks/detect`` (``reset`` instead forgets
  the buffers: a new block);
* at shutdown, when scans came since the last detection (published while the node can
  still publish — :func:`pomona.ros.main.run_node` keeps rclpy up until ``close`` —,
  logged and written to ``out``).

A detection runs on a worker thread, so the executor keeps buffering meanwhile.

=====================  ==============================  =================================================
topic                  type                            content (latched: transient local, depth 10)
=====================  ==============================  =================================================
``trunks/markers``     visualization_msgs/MarkerArray  a DELETEALL, then a cylinder per trunk
                                                       (:func:`pomona.viz.scene_msgs.trunk_markers`)
``trunks/poses``       geometry_msgs/PoseArray         the trunks ``(x, y, 0)`` in the pose frame (``map``
                                                       for a GPS/INS), in the order of the CSV
``trunks/summary``     std_msgs/String                 ``rows R trunks N skipped S scans M poses P`` and
                                                       each skipped row's reason
=====================  ==============================  =================================================

Headers: the pose frame, stamped with the newest scan. Inputs: ``scan_topic`` (``scan``,
sensor_msgs/LaserScan, sensor-data QoS; checked as in :mod:`pomona.ros.checks`),
``pose_topic`` (``ins``) of ``pose_type`` ``odometry`` (nav_msgs/Odometry) or
``pose_stamped`` (geometry_msgs/PoseStamped), sensor-data QoS.

Parameters: ``config_file`` and :class:`~pomona.trunks.pipeline.TrunkPipelineConfig`
under ``config.`` (lidar-only: ``config.image.enabled`` must not be true);
``mount_xyz`` / ``mount_rpy_deg`` — the lidar mount ``base_link → laser`` (m; roll,
pitch, yaw in deg), default the simulator's trellis vehicle (``[0, -0.5, 1.0]``,
``[90, 0, -90]``: scan plane vertical, across the row to the right). Offline the mount
comes from ``/tf_static``; live too with ``mount_from_tf`` (default true, where
``tf2_msgs`` is built: ``pomona ros build-tf2``): when ``/tf_static`` links
``base_frame`` (``base_link``) to the scans' frame, that transform is the mount and the
parameters are not used; otherwise they are (logged at each detection). ``idle_s``, ``max_scans`` (100,000: 22 min at 75 Hz), ``max_poses`` (200,000),
``out`` (a CSV ``row,x,y`` as ``pomona trunks detect --out`` writes, rewritten on each
detection; "" none). Defaults derived from another field (``hsmm.mean_spacing_m`` from
``trellis``) are derived from the parameters' values (:func:`pomona.ros.params.set_fields`).

Measured (``tests/ros/test_trunks_node.py``, 10 s of ``apple-i-trellis``): the published
trunks equal ``detect_recording``'s (to 1e-9 m); the detection takes ~0.05–0.15 s after
the idle period, as offline.
"""

from __future__ import annotations

import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np

from pomona.ros.checks import ScanIntake
from pomona.ros.node import PomonaNode
from pomona.ros.poses import static_tf
from pomona.ros.params import vector_param
from pomona.ros.trunks_buffer import POSE_TYPES, Snapshot, StreamBuffer, mount_matrix, pose_from_message, scans_in_span

NAME = "pomona_trunks"
TOPICS = {"/trunks/markers": "visualization_msgs/msg/MarkerArray", "/trunks/poses": "geometry_msgs/msg/PoseArray",
          "/trunks/summary": "std_msgs/msg/String"}


class TrunksNode:
    """The trunk node (seed 003 §3; see the module docstring)."""

    def __init__(self, *, config_file: str = "", overrides: list[str] | None = None) -> None:
        from pomona.trunks.pipeline import TrunkPipelineConfig

        self.ros = ros = PomonaNode(NAME)
        p = ros.param
        config_file = p("config_file", config_file, "a Pomona YAML of TrunkPipelineConfig ('' = none)")
        self.cfg = cfg = ros.load_config(TrunkPipelineConfig(), config_file=config_file, overrides=overrides)
        if cfg.image.enabled:
            raise ValueError("the live trunk node is lidar-only: config.image.enabled must not be true")
        self.scan_topic = p("scan_topic", "scan", "sensor_msgs/LaserScan of the vertical side-scanning lidar")
        self.pose_topic = p("pose_topic", "ins", "vehicle poses (GPS/INS): nav_msgs/Odometry or PoseStamped")
        self.pose_type = p("pose_type", "odometry", "odometry (nav_msgs/Odometry) or pose_stamped (geometry_msgs)")
        if self.pose_type not in POSE_TYPES:
            raise ValueError(f"parameter pose_type must be one of {', '.join(POSE_TYPES)}, got {self.pose_type!r}")
        xyz = vector_param(p("mount_xyz", [0.0, -0.5, 1.0], "lidar mount base_link → laser: x, y, z (m)"),
                           "mount_xyz", "x, y, z")
        rpy = vector_param(p("mount_rpy_deg", [90.0, 0.0, -90.0], "lidar mount base_link → laser: roll, pitch, "
                             "yaw (deg)"), "mount_rpy_deg", "roll, pitch, yaw")
        self.mount = mount_matrix(xyz, rpy)
        self._default_mount = xyz.tolist() == [0.0, -0.5, 1.0] and rpy.tolist() == [90.0, 0.0, -90.0]
        self.base_frame = p("base_frame", "base_link", "the vehicle frame the poses give (for the /tf_static mount)")
        self.tf = static_tf(ros, without="the lidar mount comes from mount_xyz / mount_rpy_deg") if p(
            "mount_from_tf", True, "take the lidar mount from /tf_static when it links base_frame to the scans' frame "
            "(needs tf2_msgs)") else None
        self.idle_s = float(p("idle_s", 2.0, "s without a scan: detect on everything buffered (<= 0: never)"))
        self.buffer = StreamBuffer(int(p("max_scans", 100_000, "scans kept (the oldest go beyond)")),
                                   int(p("max_poses", 200_000, "poses kept (the oldest go beyond)")))
        out = p("out", "", "CSV row,x,y rewritten on each detection ('' = none)")
        self.out = Path(out) if out else None
        self.intake = ScanIntake(p("scan_frame", "", "expected header.frame_id ('' = the first scan's)"))
        for topic, msgtype in TOPICS.items():
            ros.add_topic(topic, msgtype, latched=True)
        self.result = None  # the last TrunkResult
        self.detections = 0
        self._last_scan: float | None = None
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="trunks")
        self._running: Future | None = None
        ros.subscribe(self.scan_topic, "sensor_msgs/msg/LaserScan", self.on_scan, "sensor")
        ros.subscribe(self.pose_topic, POSE_TYPES[self.pose_type], self.on_pose, "sensor")
        ros.subscribe("/trunks/detect", "std_msgs/msg/String", self.on_request, "reliable")
        ros.timer(0.1, self.on_timer)
        ros.log.info(f"trunks from {self.scan_topic} with poses on {self.pose_topic} ({self.pose_type}), trellis "
                     f"{cfg.trellis}; lidar mount " + ("from /tf_static, else " if self.tf is not None else "")
                     + f"xyz {xyz.tolist()} m, rpy {rpy.tolist()}°; "
                     f"detecting when no scan came for {self.idle_s:g} s or on trunks/detect")

    def current_mount(self, scan_frame: str) -> tuple[np.ndarray, str]:
        """The 4×4 mount ``base_frame → scan_frame`` in force and where it comes from (``/tf_static`` or parameters)."""
        from pomona.geometry import se3_matrix

        if self.tf is not None:
            m = self.tf.lookup_pose(self.base_frame, scan_frame)
            if m is not None:
                return se3_matrix(m.position, m.quaternion), "/tf_static"
        return self.mount, "parameters" + (" (the defaults: the simulated vehicle's)" if self._default_mount else "")

    # -- inputs (executor thread) ------------------------------------------------------------------
    def on_scan(self, msg) -> None:
        """Buffer one scan."""
        self.buffer.add_scan(self.intake.take(msg))
        self._last_scan = time.monotonic()

    def on_pose(self, msg) -> None:
        """Buffer one vehicle pose."""
        t, xyyaw, frame = pose_from_message(msg, self.pose_type, self.ros.now_ns())
        self.buffer.add_pose(t, xyyaw, frame)

    def on_request(self, msg) -> None:
        """``trunks/detect``: ``reset`` forgets the buffers; anything else detects now."""
        if str(msg.data).strip().lower() == "reset":
            self.buffer.clear()
            self.ros.log.info("trunks/detect: reset, buffers cleared")
        else:
            self.detect("requested on trunks/detect")

    def on_timer(self) -> None:
        """Warn about full buffers; detect once the scans stopped for ``idle_s``."""
        for name in self.buffer.take_overflow():
            self.ros.warn(f"overflow {name}", f"the {name} buffer is full (max_{name}): the oldest {name} are dropped")
        busy = self._running is not None and not self._running.done()
        if self.idle_s > 0 and self.buffer.new_scans and not busy and self._last_scan is not None \
                and time.monotonic() - self._last_scan > self.idle_s:
            self.detect(f"no scan for {self.idle_s:g} s")

    # -- detection (worker thread) -----------------------------------------------------------------
    def detect(self, why: str) -> Future | None:
        """Snapshot the buffers and detect on the worker (one at a time; None when one is running or nothing to do)."""
        if self._running is not None and not self._running.done():
            self.ros.log.info(f"{why}: a detection is running, skipped")
            return None
        if not self.buffer.scans or len(self.buffer.poses) < 2:
            self.ros.log.info(f"{why}: nothing to detect on ({len(self.buffer.scans)} scans, "
                              f"{len(self.buffer.poses)} poses)")
            self.buffer.new_scans = 0
            return None
        snap = self.buffer.snapshot()  # the mount looked up here, on the executor thread that feeds /tf_static
        self._running = self._pool.submit(self._detect, snap, why, self.current_mount(snap.scans[0].frame_id))
        return self._running

    def _detect(self, snap: Snapshot, why: str, mount: tuple[np.ndarray, str]):
        from pomona.errors import InputError
        from pomona.trunks.pipeline import detect_trunks
        from pomona.trunks.recording import assemble_scans

        t0 = time.perf_counter()
        try:
            scans = scans_in_span(snap.scans, snap.t)  # warnings go to the ROS log (PomonaNode)
            if not scans:
                raise InputError(f"no scans inside the poses' time span ({len(snap.t)} poses)", topic=self.scan_topic)
            mount, source = mount
            if source != "/tf_static" and self._default_mount:
                self.ros.log.warning("the lidar mount is mount_xyz / mount_rpy_deg's defaults, the simulated vehicle's: "
                                     "set them (or publish /tf_static) for your robot, or the trunks are placed wrongly")
            cloud, _, rows = assemble_scans(scans, snap.t, snap.xyyaw, mount, snap.frame, self.cfg.assemble,
                                            topic=self.scan_topic)
            result = detect_trunks(rows, self.cfg, frame=cloud.frame)
        except InputError as exc:
            self.ros.log.warning(f"{why}: no trunks: {exc}")
            return None
        except Exception as exc:  # noqa: BLE001 — a failed detection must not stop the node
            self.ros.log.error(f"{why}: detection failed: {type(exc).__name__}: {exc}")
            return None
        self.result, self.detections = result, self.detections + 1
        summary = (f"rows {len(rows) - len(result.skipped)} trunks {len(result.trunks)} skipped {len(result.skipped)} "
                   f"scans {len(snap.scans)} poses {len(snap.t)}")
        self.ros.log.info(f"{why}: {summary} in frame {result.frame}, lidar mount from {source} "
                          f"({time.perf_counter() - t0:.2f} s)"
                          + "".join(f"; row {i} skipped: {reason}" for i, reason in result.skipped))
        self._publish(result, snap.stamp_ns, summary)
        self._write_csv(result)
        return result

    def _publish(self, result, stamp_ns: int, summary: str) -> None:
        from pomona.io import to_ros
        from pomona.io.typestore import get_typestore
        from pomona.types import Pose3D
        from pomona.viz.scene_msgs import trunk_markers

        types = get_typestore().types
        xy = np.asarray(result.trunks, float).reshape(-1, 3)[:, 1:]
        header = to_ros.header_msg(max(int(stamp_ns), 0), result.frame)
        poses = [to_ros.pose_msg(Pose3D(np.array([x, y, 0.0]))) for x, y in xy]
        text = summary + "".join(f"; row {i} skipped: {reason}" for i, reason in result.skipped)
        try:
            self.ros.write("/trunks/markers", stamp_ns, trunk_markers(max(int(stamp_ns), 0), result.frame, xy))
            self.ros.write("/trunks/poses", stamp_ns, types["geometry_msgs/msg/PoseArray"](header=header, poses=poses))
            self.ros.write("/trunks/summary", stamp_ns, types["std_msgs/msg/String"](data=text))
        except Exception as exc:  # noqa: BLE001 — at shutdown the context may be gone
            self.ros.log.warning(f"could not publish the trunks ({type(exc).__name__}: {exc}); they are in the log"
                                 + (f" and {self.out}" if self.out is not None else ""))

    def _write_csv(self, result) -> None:
        if self.out is None:
            return
        from pomona.trunks.csvout import write_trunks_csv

        try:
            write_trunks_csv(self.out, result.trunks)
        except OSError as exc:
            self.ros.log.error(f"cannot write {self.out}: {exc}")

    def wait_idle(self, timeout: float = 60.0) -> bool:
        """Wait for a running detection to end (tests, shutdown)."""
        if self._running is None:
            return True
        try:
            self._running.result(timeout=timeout)
        except Exception:  # noqa: BLE001 — TimeoutError; _detect catches its own errors
            return self._running.done()
        return True

    def close(self) -> None:
        """Shutdown: finish a running detection; detect on scans that came since the last one."""
        self.wait_idle()
        self._pool.shutdown(wait=True)
        if self.buffer.new_scans and self.buffer.scans and len(self.buffer.poses) >= 2:
            snap = self.buffer.snapshot()
            self._detect(snap, "shutting down", self.current_mount(snap.scans[0].frame_id))
        self.ros.log.info(f"{self.detections} detection(s); messages received per topic: "
                          + ", ".join(f"{k} {v}" for k, v in sorted(self.ros.received.items())))
