"""Labelled segment datasets from recordings.

Three sources: simulator ground truth (a segment is a person when more than half
of its beams hit a person: ``/truth/beams`` labels, matched to ``/scan`` by header
stamp); a label topic of PoseArray positions (leg_tracker's annotated bags); and a
virtual perimeter polygon (seed 002 Fig. 15–16). Every row keeps its recording,
scan index, segment index, centroid, size and width, so the shape gate and the
temporal stage can be trained and evaluated offline exactly as they run live.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pomona.errors import InputError
from pomona.people.context import end_widths
from pomona.people.features import compute_features
from pomona.people.preprocess import PreprocessConfig, preprocess
from pomona.people.segment import SegmentConfig, segment_scan
from pomona.types import LaserScan, Segments

PERSON = 1  # pomona_msgs/BeamTruth CLASS_PERSON


@dataclass
class SegmentDataset:
    """Features ``X`` (n, d) and labels ``y`` with where each row came from.

    ``y`` is 1 (person), 0 (not) or :data:`IGNORE` (−1: unlabelled, kept as context
    for the temporal stage but never trained on or scored). ``scan`` is the index of
    the row's scan within its recording and ``segment`` its index within the scan;
    ``centroid``, ``size`` and ``width`` (end-to-end) are the segment's geometry,
    used by the shape gate and the temporal stage. Datasets built without them get
    ``scan = stamp order``, zero centroids, size 0 and width 0.
    """

    X: np.ndarray
    y: np.ndarray
    feature_names: tuple[str, ...]
    stamp_ns: np.ndarray
    segment: np.ndarray
    recording: np.ndarray  # index into ``recordings``
    recordings: tuple[str, ...]
    scan: np.ndarray | None = None
    centroid: np.ndarray | None = None
    size: np.ndarray | None = None
    width: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.y)
        if self.scan is None:
            self.scan = np.unique(np.asarray(self.stamp_ns), return_inverse=True)[1].astype(np.int64).reshape(-1)
        self.centroid = np.zeros((n, 2)) if self.centroid is None else np.asarray(self.centroid, float).reshape(n, 2)
        self.size = np.zeros(n, np.int64) if self.size is None else np.asarray(self.size, np.int64)
        self.width = np.zeros(n) if self.width is None else np.asarray(self.width, float)

    def __len__(self) -> int:
        return int(self.y.size)

    def labelled(self) -> np.ndarray:
        """Boolean mask of the rows with a label (0 or 1)."""
        return self.y >= 0

    def subset(self, rows: np.ndarray) -> SegmentDataset:
        """The dataset restricted to ``rows`` (recordings kept)."""
        return SegmentDataset(self.X[rows], self.y[rows], self.feature_names, self.stamp_ns[rows], self.segment[rows],
                              self.recording[rows], self.recordings, self.scan[rows], self.centroid[rows],
                              self.size[rows], self.width[rows])

    @staticmethod
    def concat(parts: list[SegmentDataset]) -> SegmentDataset:
        """One dataset from several (recordings renumbered)."""
        if not parts:
            raise ValueError("nothing to concatenate")
        names: list[str] = []
        rec = []
        for p in parts:
            rec.append(p.recording + len(names))
            names += list(p.recordings)
        cat = lambda k: np.concatenate([getattr(p, k) for p in parts])  # noqa: E731
        return SegmentDataset(np.vstack([p.X for p in parts]), cat("y"), parts[0].feature_names, cat("stamp_ns"),
                              cat("segment"), np.concatenate(rec), tuple(names), cat("scan"),
                              np.vstack([p.centroid for p in parts]), cat("size"), cat("width"))


IGNORE = -1


class _Rows:
    """Accumulates the labelled segments of one recording, scan by scan."""

    def __init__(self, path: str | Path, feature_names: tuple[str, ...]) -> None:
        self.path, self.names = path, tuple(feature_names)
        self.parts: dict[str, list[np.ndarray]] = {k: [] for k in ("X", "y", "t", "seg", "scan", "c", "size", "width")}

    def add(self, seg: Segments, labels: np.ndarray, stamp_ns: int, scan_index: int, scan: LaserScan,
            keep: np.ndarray | None = None) -> None:
        """Features and labels of a scan's segments (features computed on all of them; ``keep`` selects rows)."""
        keep = np.ones(len(seg), bool) if keep is None else np.asarray(keep, bool)
        m = int(keep.sum())
        for k, v in (("X", compute_features(seg, self.names, scan)), ("y", np.asarray(labels, np.int64)),
                     ("t", np.full(len(seg), stamp_ns, np.int64)), ("seg", np.arange(len(seg))),
                     ("c", seg.centroids()), ("size", seg.sizes), ("width", end_widths(seg))):
            self.parts[k].append(v[keep])
        self.parts["scan"].append(np.full(m, scan_index, np.int64))

    def dataset(self, name: str, topic: str | None) -> SegmentDataset:
        """Everything added, as one dataset of this recording (named ``name``)."""
        if not self.parts["X"]:
            raise InputError("no segments found", path=self.path, topic=topic)
        p = {k: np.concatenate(v) for k, v in self.parts.items()}
        n = len(p["y"])
        return SegmentDataset(p["X"].reshape(n, len(self.names)), p["y"], self.names, p["t"], p["seg"],
                              np.zeros(n, np.int64), (name,), p["scan"], p["c"].reshape(n, 2), p["size"], p["width"])


def recording_name(rec, path: str | Path, topic: str) -> str:
    """``path``, or ``path:topic`` when the recording has several LaserScan topics (each its own sequence)."""
    return str(path) if len(rec.topics_of_type("sensor_msgs/msg/LaserScan")) <= 1 else f"{path}:{topic}"


def majority_labels(seg: Segments, beam_labels: np.ndarray, positive: int = PERSON) -> np.ndarray:
    """1 where more than half of a segment's beams carry the ``positive`` class."""
    if len(seg) == 0:
        return np.zeros(0, np.int64)
    hit = (np.asarray(beam_labels)[seg.beams] == positive).astype(float)
    return (np.add.reduceat(hit, seg.starts) / seg.sizes > 0.5).astype(np.int64)


def dataset_from_truth(path: str | Path, feature_names: tuple[str, ...], *,
                       preprocess_cfg: PreprocessConfig | None = None, segment_cfg: SegmentConfig | None = None,
                       scan_topic: str = "/scan", truth_topic: str = "/truth/beams", every: int = 1) -> SegmentDataset:
    """Segments of every ``every``-th scan of a simulated recording, labelled by its beam truth."""
    from pomona.io.reader import open_recording

    pre = preprocess_cfg or PreprocessConfig()
    segc = segment_cfg or SegmentConfig()
    rows = _Rows(path, feature_names)
    with open_recording(path) as rec:
        truth = {}
        for m in rec.messages(truth_topic):
            h = m.msg.header.stamp
            truth[h.sec * 1_000_000_000 + h.nanosec] = np.asarray(m.msg.label)
        for i, scan in enumerate(rec.scans(scan_topic)):
            if i % every:
                continue
            labels = truth.get(scan.stamp_ns)
            if labels is None or labels.size != scan.n_beams:
                raise InputError("no matching beam truth for this scan", path=path, topic=scan_topic, index=i)
            ps = preprocess(scan, pre)
            seg = segment_scan(ps, segc)
            if len(seg):
                rows.add(seg, majority_labels(seg, labels), scan.stamp_ns, i, ps)
        name = recording_name(rec, path, scan_topic)
    return rows.dataset(name, scan_topic)


def dataset_from_labels(path: str | Path, feature_names: tuple[str, ...], *, scan_topic: str | None = None,
                        label_topic: str | None = None, radius: float = 0.15,
                        preprocess_cfg: PreprocessConfig | None = None, segment_cfg: SegmentConfig | None = None,
                        all_negative: bool = False, unlabelled: str = "negative") -> SegmentDataset:
    """Segments labelled by positions on a label topic (``geometry_msgs/PoseArray`` in the scan frame).

    A segment is positive when its centroid lies within ``radius`` of a labelled
    position. The k-th label message belongs to the k-th scan (leg_tracker's
    ``*_extracted.bag`` files log each label just before its scan, with stamp 0).
    ``all_negative`` labels every segment 0 and needs no label topic
    (``negative_2.bag``: rooms without people).

    ``unlabelled``: what the other segments of a labelled recording are —
    ``negative`` (default: nobody else is in view), or ``ignore`` (label −1: kept as
    context, never trained on or scored; leg_tracker's protocol, whose positive bags
    were labelled automatically inside a box and may hold people elsewhere).
    """
    if unlabelled not in ("negative", "ignore"):
        raise InputError(f"unlabelled must be negative or ignore, not {unlabelled!r}")
    from pomona.io.reader import open_recording

    pre = preprocess_cfg or PreprocessConfig(fov_min_deg=None, fov_max_deg=None)
    segc = segment_cfg or SegmentConfig()
    rows = _Rows(path, feature_names)
    with open_recording(path) as rec:
        scan_topic = scan_topic or _only_topic(rec, "sensor_msgs/msg/LaserScan", path)
        labels: list[np.ndarray] = []
        if not all_negative:
            label_topic = label_topic or _only_topic(rec, "geometry_msgs/msg/PoseArray", path)
            labels = [arr.value[:, :2] for arr in rec.pose_arrays(label_topic)]
        for i, scan in enumerate(rec.scans(scan_topic)):
            if not all_negative and i >= len(labels):
                raise InputError(f"{len(labels)} label messages for more scans", path=path, topic=label_topic, index=i)
            ps = preprocess(scan, pre)
            seg = segment_scan(ps, segc)
            if len(seg) == 0:
                continue
            other = 0 if all_negative or unlabelled == "negative" else IGNORE
            if all_negative or len(labels[i]) == 0:
                lab = np.full(len(seg), other, np.int64)
            else:
                c = seg.centroids()
                d = np.linalg.norm(c[:, None, :] - labels[i][None, :, :], axis=2)
                lab = np.where(d.min(axis=1) <= radius, 1, other).astype(np.int64)
            rows.add(seg, lab, scan.stamp_ns, i, ps)
        name = recording_name(rec, path, scan_topic)
    return rows.dataset(name, scan_topic)


def _only_topic(rec, msgtype: str, path) -> str:
    topics = rec.topics_of_type(msgtype)
    if len(topics) != 1:
        raise InputError(f"expected one {msgtype} topic, found {topics or 'none'}: name it", path=path)
    return topics[0]


def parse_polygon(text: str) -> np.ndarray:
    """``"x1,y1;x2,y2;x3,y3…"`` (metres, scan frame) → ``(K, 2)`` vertices (K ≥ 3)."""
    try:
        pts = np.array([[float(v) for v in p.split(",")] for p in text.split(";") if p.strip()], dtype=float)
    except ValueError:
        raise InputError(f"perimeter {text!r} is not of the form 'x1,y1;x2,y2;x3,y3'") from None
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise InputError(f"perimeter {text!r} needs at least three x,y vertices")
    return pts


def dataset_from_perimeter(path: str | Path, feature_names: tuple[str, ...], polygon: np.ndarray, *,
                           scan_topic: str | None = None, outside_negative: bool = False,
                           preprocess_cfg: PreprocessConfig | None = None,
                           segment_cfg: SegmentConfig | None = None) -> SegmentDataset:
    """Seed 002 Fig. 15–16: in a recording where only people walk inside ``polygon``, segments wholly
    inside it are positives; those outside are negatives with ``outside_negative``, else dropped;
    segments crossing the boundary are always dropped (neither clearly one nor the other)."""
    from matplotlib.path import Path as PolyPath

    from pomona.io.reader import open_recording

    poly = PolyPath(np.asarray(polygon, float))
    pre = preprocess_cfg or PreprocessConfig(fov_min_deg=None, fov_max_deg=None)
    segc = segment_cfg or SegmentConfig()
    rows = _Rows(path, feature_names)
    with open_recording(path) as rec:
        scan_topic = scan_topic or _only_topic(rec, "sensor_msgs/msg/LaserScan", path)
        for i, scan in enumerate(rec.scans(scan_topic)):
            ps = preprocess(scan, pre)
            seg = segment_scan(ps, segc)
            if not len(seg):
                continue
            inside = poly.contains_points(seg.points).astype(float)
            share = np.add.reduceat(inside, seg.starts) / seg.sizes
            keep = (share == 1.0) | ((share == 0.0) & outside_negative)
            if keep.any():
                rows.add(seg, (share == 1.0).astype(np.int64), scan.stamp_ns, i, ps, keep=keep)
        name = recording_name(rec, path, scan_topic)
    return rows.dataset(name, scan_topic)
