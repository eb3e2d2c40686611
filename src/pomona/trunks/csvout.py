"""The trunks CSV of ``pomona trunks detect --out`` (issue 6): header ``row,x,y``, metres in the fixed frame."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

CSV_HEADER = ("row", "x", "y")


def write_trunks_csv(path: str | Path, trunks: np.ndarray) -> int:
    """Write ``trunks`` (rows of ``row, x, y``) to ``path`` (folders made as needed); return how many."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = np.asarray(trunks, float).reshape(-1, 3)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_HEADER)
        for r, x, y in rows:
            w.writerow((int(r), f"{x:.4f}", f"{y:.4f}"))
    return len(rows)
