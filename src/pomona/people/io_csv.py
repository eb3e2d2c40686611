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
        # integer columns parsed as integers: epoch nanoseconds do not survive a float64
        ints = np.array([[int(r[j]) for j in (1, 2, 3, 4, 7)] for r in body], dtype=np.int64).reshape(-1, 5)
    except (ValueError, IndexError) as exc:
        raise InputError(f"bad row in the dataset ({exc})", path=path) from None
    uniq = tuple(dict.fromkeys(recs))
    lookup = {r: i for i, r in enumerate(uniq)}
    rec_idx = np.array([lookup[r] for r in recs], dtype=np.int64)
    if ints.size and not np.isin(ints[:, 3], (-1, 0, 1)).all():
        raise InputError("labels must be 1, 0 or -1", path=path)
    data = SegmentDataset(arr[:, k:], ints[:, 3], names, ints[:, 0], ints[:, 2], rec_idx, uniq, ints[:, 1], arr[:, 4:6],
                          ints[:, 4], arr[:, 7])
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


def write_dataset_parquet(data: SegmentDataset, path: str | Path, pre: PreprocessConfig, seg: SegmentConfig) -> Path:
    """Write ``data`` as Parquet (same columns as the CSV; the build settings in the file's metadata).

    Needs ``pyarrow`` (``pip install 'pomona[parquet]'``).
    """
    pa, pq = _pyarrow()
    path = Path(path)
    meta = {"preprocess": pre.model_dump(), "segment": seg.model_dump(), "features": list(data.feature_names)}
    cols = {"recording": pa.array([data.recordings[r] for r in data.recording]), "stamp_ns": data.stamp_ns,
            "scan": data.scan, "segment": data.segment, "label": data.y, "cx": data.centroid[:, 0],
            "cy": data.centroid[:, 1], "size": data.size, "width": data.width}
    cols.update({n: data.X[:, j] for j, n in enumerate(data.feature_names)})
    table = pa.table(cols).replace_schema_metadata({"pomona": MAGIC.strip("# ").strip() + " " + json.dumps(meta)})
    pq.write_table(table, path)
    return path


def read_dataset_parquet(path: str | Path) -> tuple[SegmentDataset, PreprocessConfig, SegmentConfig]:
    """Read a dataset written by :func:`write_dataset_parquet`."""
    from pomona.config import validate
    from pomona.people.features import resolve_feature_names

    pa, pq = _pyarrow()
    path = Path(path)
    try:
        table = pq.read_table(path)
    except FileNotFoundError:
        raise InputError("no such file", path=path) from None
    except (OSError, pa.ArrowException) as exc:
        raise InputError(f"cannot read the dataset ({exc})", path=path) from None
    raw = (table.schema.metadata or {}).get(b"pomona", b"").decode()
    tag = MAGIC.strip("# ").strip()
    if not raw.startswith(tag):
        raise InputError("not a Pomona segment dataset (no 'pomona segments v2' metadata)", path=path)
    meta = json.loads(raw[len(tag):])
    names = resolve_feature_names(tuple(meta.get("features", ())))
    missing = [c for c in FIXED + names if c not in table.column_names]
    if missing:
        raise InputError(f"missing columns {missing}", path=path)
    col = {c: table.column(c).to_numpy(zero_copy_only=False) for c in FIXED + names}
    recs = [str(r) for r in col["recording"]]
    uniq = tuple(dict.fromkeys(recs))
    lookup = {r: i for i, r in enumerate(uniq)}
    data = SegmentDataset(np.column_stack([col[n].astype(float) for n in names]).reshape(len(recs), len(names)),
                          col["label"].astype(np.int64), names, col["stamp_ns"].astype(np.int64),
                          col["segment"].astype(np.int64), np.array([lookup[r] for r in recs], np.int64), uniq,
                          col["scan"].astype(np.int64), np.column_stack([col["cx"], col["cy"]]).astype(float),
                          col["size"].astype(np.int64), col["width"].astype(float))
    pre = validate(PreprocessConfig, meta.get("preprocess", {}), source=f"{path} preprocess")
    seg = validate(SegmentConfig, meta.get("segment", {}), source=f"{path} segment")
    return data, pre, seg


def write_dataset(data: SegmentDataset, path: str | Path, pre: PreprocessConfig, seg: SegmentConfig) -> Path:
    """Write a dataset as Parquet (``.parquet``) or CSV (anything else)."""
    if Path(path).suffix == ".parquet":
        return write_dataset_parquet(data, path, pre, seg)
    return write_dataset_csv(data, path, pre, seg)


def read_dataset(path: str | Path) -> tuple[SegmentDataset, PreprocessConfig, SegmentConfig]:
    """Read a dataset written by :func:`write_dataset` (by suffix)."""
    if Path(path).suffix == ".parquet":
        return read_dataset_parquet(path)
    return read_dataset_csv(path)


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise InputError("Parquet needs pyarrow: pip install 'pomona[parquet]' (or write a .csv)") from None
    return pa, pq
