"""Segment datasets and detections as CSV files that other tools read.

A dataset CSV starts with one comment line holding, as JSON, the preprocessing
and segmentation configs and the feature names it was built with, so a model
trained on it records exactly how to reproduce its segments; then the header
``recording,stamp_ns,scan,segment,label,cx,cy,size,width,<feature names…>`` and one
row per segment (``label`` 1 person, 0 not, −1 unlabelled; ``cx, cy`` the centroid
in the scan frame, ``size`` the point count, ``width`` the end-to-end width).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from pomona.errors import InputError
from pomona.people.dataset import SegmentDataset
from pomona.people.preprocess import PreprocessConfig
from pomona.people.segment import SegmentConfig
from pomona.types import Detection

MAGIC = "# pomona segments v2 "
FIXED = ("recording", "stamp_ns", "scan", "segment", "label", "cx", "cy", "size", "width")


def write_dataset_csv(data: SegmentDataset, path: str | Path, pre: PreprocessConfig, seg: SegmentConfig) -> Path:
    """Write ``data`` with its build settings to ``path``."""
    path = Path(path)
    meta = {"preprocess": pre.model_dump(), "segment": seg.model_dump(), "features": list(data.feature_names)}
    with open(path, "w", newline="") as fh:
        fh.write(MAGIC + json.dumps(meta, sort_keys=True) + "\n")
        w = csv.writer(fh)
        w.writerow(FIXED + data.feature_names)
        for i in range(len(data)):
            w.writerow([data.recordings[data.recording[i]], int(data.stamp_ns[i]), int(data.scan[i]), int(data.segment[i]),
                        int(data.y[i]), repr(float(data.centroid[i, 0])), repr(float(data.centroid[i, 1])),
                        int(data.size[i]), repr(float(data.width[i]))] + [repr(float(v)) for v in data.X[i]])
    return path


def read_dataset_csv(path: str | Path) -> tuple[SegmentDataset, PreprocessConfig, SegmentConfig]:
    """Read a dataset CSV written by :func:`write_dataset_csv` (clear errors for anything else)."""
    from pomona.config import validate
    from pomona.people.features import resolve_feature_names

    path = Path(path)
    try:
        with open(path, newline="") as fh:
            first = fh.readline()
            if not first.startswith(MAGIC):
                if first.startswith("# pomona segments v"):
                    raise InputError("an older Pomona segment dataset: rebuild it with `pomona people dataset`", path=path)
                raise InputError("not a Pomona segment dataset (first line should start with '# pomona segments v2')", path=path)
            meta = json.loads(first[len(MAGIC):])
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise InputError("no such file", path=path) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"cannot read the dataset ({exc})", path=path) from None
    names = resolve_feature_names(tuple(meta.get("features", ())))
    if not rows or tuple(rows[0]) != FIXED + names:
        raise InputError(f"the header should be {','.join(FIXED + names)}", path=path)
    body = rows[1:]
    try:
        recs = [r[0] for r in body]
        k = len(FIXED) - 1
        arr = np.array([[float(v) for v in r[1:]] for r in body], dtype=np.float64).reshape(-1, k + len(names))
    except (ValueError, IndexError) as exc:
        raise InputError(f"bad row in the dataset ({exc})", path=path) from None
    uniq = tuple(dict.fromkeys(recs))
    lookup = {r: i for i, r in enumerate(uniq)}
    rec_idx = np.array([lookup[r] for r in recs], dtype=np.int64)
    ints = lambda j: arr[:, j].astype(np.int64)  # noqa: E731
    if arr.size and not np.isin(arr[:, 3], (-1, 0, 1)).all():
        raise InputError("labels must be 1, 0 or -1", path=path)
    data = SegmentDataset(arr[:, k:], ints(3), names, ints(0), ints(2), rec_idx, uniq, ints(1), arr[:, 4:6], ints(6),
                          arr[:, 7])
    pre = validate(PreprocessConfig, meta.get("preprocess", {}), source=f"{path} preprocess")
    seg = validate(SegmentConfig, meta.get("segment", {}), source=f"{path} segment")
    return data, pre, seg


def write_detections_csv(rows: list[Detection], path: str | Path) -> Path:
    """Detections as CSV with header ``stamp_ns,x,y,score``."""
    path = Path(path)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("stamp_ns", "x", "y", "score"))
        for d in rows:
            w.writerow((d.stamp_ns, f"{d.x:.4f}", f"{d.y:.4f}", f"{d.score:.6g}"))
    return path
