"""Dataset files: CSV and Parquet round trips keep every column; bad files give clear errors."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import InputError
from pomona.people.dataset import SegmentDataset
from pomona.people.io_csv import read_dataset, write_dataset
from pomona.people.preprocess import PreprocessConfig
from pomona.people.segment import SegmentConfig


def sample(n=40, seed=0) -> SegmentDataset:
    rng = np.random.default_rng(seed)
    return SegmentDataset(rng.normal(size=(n, 2)), rng.integers(-1, 2, size=n), ("girth", "arras.width"),
                          rng.integers(0, 10**18, size=n), np.arange(n) % 5, np.arange(n) % 2, ("a.bag", "b.bag:/scan"),
                          np.arange(n) // 5, rng.normal(size=(n, 2)), rng.integers(3, 50, size=n), rng.uniform(size=n))


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_round_trip(tmp_path, suffix):
    d = sample()
    pre, seg = PreprocessConfig(median_window=5), SegmentConfig(delta=0.13)
    write_dataset(d, tmp_path / f"d{suffix}", pre, seg)
    back, pre2, seg2 = read_dataset(tmp_path / f"d{suffix}")
    assert pre2 == pre and seg2 == seg and back.feature_names == d.feature_names and back.recordings == d.recordings
    for k in ("X", "y", "stamp_ns", "segment", "recording", "scan", "centroid", "size", "width"):
        np.testing.assert_array_equal(getattr(back, k), getattr(d, k), err_msg=k)


def test_bad_files(tmp_path):
    (tmp_path / "x.csv").write_text("# pomona segments v1 {}\n")
    with pytest.raises(InputError, match="older"):
        read_dataset(tmp_path / "x.csv")
    (tmp_path / "y.parquet").write_bytes(b"not parquet")
    with pytest.raises(InputError, match="cannot read"):
        read_dataset(tmp_path / "y.parquet")
    with pytest.raises(InputError, match="no such file"):
        read_dataset(tmp_path / "z.parquet")
