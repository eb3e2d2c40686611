"""``pomona ros people``: detect and track people in a live LaserScan stream (seeds 000 and 002).

The node runs :class:`~pomona.tracking.pipeline.PeopleTracker` — the object
``pomona people track`` runs over a recording — one ``update(scan, pose)`` per scan,
and publishes the messages of the offline MCAP (:func:`pomona.tracking.outputs.write_track_messages`;
serialised directly by :mod:`pomona.tracking.messages_cdr`, the same bytes), each only when subscribed:

=========================  ================================  ==========================================
topic                      type                              content
=========================  ================================  ==========================================
``people/detections``      geometry_msgs/PoseArray           people detected in this scan (scan frame)
``people/tracks``          geometry_msgs/PoseArray           confirmed tracks (scan frame), heading =
                                                             velocity direction
``people/markers``         visualization_msgs/MarkerArray    cylinder, id and velocity per track; counts
``people/tracks_odom``     geometry_msgs/PoseArray           confirmed tracks in ``odom`` (with odometry)
``people/counts``          std_msgs/String                   ``present N unique M``
=========================  ================================  ==========================================

Parameters: ``model`` (a model file, or ``torso`` / ``legs``), ``threshold`` (NaN: the
model's), the scan input's (:mod:`pomona.ros.scans`), and the tracker's config under
``config.`` (``config.tracker.max_coast_s`` …, :class:`~pomona.tracking.pipeline.PeopleTrackerConfig`).
"""

from __future__ import annotations

import math

import numpy as np

from pomona.ros.node import PomonaNode
from pomona.ros.scans import ScanInput
from pomona.tracking.outputs import TOPICS, track_rows
from pomona.types import LaserScan

NAME = "pomona_people"
OUTPUTS = ("/people/detections", "/people/tracks", "/people/markers", "/people/tracks_odom", "/people/counts")


class PeopleNode:
    """The people node: one :class:`PeopleTracker` behind a :class:`~pomona.ros.scans.ScanInput`."""

    def __init__(self, *, model: str = "legs", config_file: str = "", overrides: list[str] | None = None) -> None:
        from pomona.tracking.pipeline import PeopleTracker, PeopleTrackerConfig

        self.ros = ros = PomonaNode(NAME)
        model = ros.param("model", model, "person model file, or a shipped model: torso, legs")
        threshold = float(ros.param("threshold", math.nan, "detection threshold (NaN: the model's)"))
        config_file = ros.param("config_file", config_file, "a Pomona YAML of PeopleTrackerConfig ('' = none)")
        cfg = ros.load_config(PeopleTrackerConfig(), config_file=config_file, overrides=overrides)
        self.tracker = PeopleTracker(model, cfg, None if math.isnan(threshold) else threshold)
        for topic, msgtype in TOPICS.items():
            if topic != "/scan":
                ros.add_topic(topic, msgtype)
        ros.add_topic("/people/tracks_odom", "geometry_msgs/msg/PoseArray")
        ros.add_topic("/people/counts", "std_msgs/msg/String")
        self.input = ScanInput(ros, self.on_scan)
        ros.log.info(f"tracking people on {self.input.scan_topic} with model {model!r}"
                     + (f" in the frame of {self.input.odom_topic}" if self.input.odom_topic else " (static sensor)"))

    def on_scan(self, scan: LaserScan, pose: np.ndarray | None, arrived_ns: int = 0) -> None:
        """Track one scan and publish its results (``arrived_ns`` unused: tracking goes by the scan's stamp).

        The messages are those of the offline MCAP (:func:`~pomona.tracking.outputs.write_track_messages`), written
        as CDR directly (:mod:`pomona.tracking.messages_cdr`, byte-equal) and only for topics someone subscribes."""
        from pomona.io.cdr_writer import pose_array_cdr, string_cdr
        from pomona.tracking.messages_cdr import track_messages_cdr

        ros = self.ros
        frame = ros.pipeline(self.tracker.update, scan, pose)
        wanted = {t for t in OUTPUTS if ros.wants(t)}  # asked once per scan
        for topic, data in track_messages_cdr(frame, frame.confirmed(scan_frame=True), wanted).items():
            ros.publish_cdr(topic, data)
        if pose is not None and "/people/tracks_odom" in wanted:
            ros.publish_cdr("/people/tracks_odom", pose_array_cdr(
                max(int(frame.stamp_ns), 0), self.input.frame, track_rows(frame.confirmed(scan_frame=False))))
        if "/people/counts" in wanted:
            c = frame.counts
            ros.publish_cdr("/people/counts", string_cdr(f"present {c.present} unique {c.unique}"))
