"""The frame-level stages (Patchwork++, row split, PCA, RANSAC, mid line) on the real GRAP MTLS VLP-16 frames.

No ground truth exists: the test pins what docs/rows.md reports — every frame gives a
line, its offset is steady to a few cm over the 2 s (the platform moved 4.8 cm), and the
PCA filter steadies it (seed Fig. 19). It skips when ../shared/data/real is absent.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import REAL_DATA

GRAP = REAL_DATA / "grap_mtls"

pytestmark = pytest.mark.real


@pytest.fixture(scope="module")
def grap():
    if not (GRAP / "velodyne_data_20frames_sample.pcap").exists():
        pytest.skip(f"real data not found at {GRAP}")
    from pomona.io.gnss import read_mount_xlsx
    from pomona.io.velodyne import read_vlp16_pcap

    return (read_vlp16_pcap(GRAP / "velodyne_data_20frames_sample.pcap"),
            read_mount_xlsx(GRAP / "dades_preparation_cloud_formation_velodyne.xlsx"))


def _offsets(grap, extra):
    from benchmarks.bench_rows_real import TUNED, run
    from pomona.config import load_config
    from pomona.rows.config import RowsConfig

    frames, mount = grap
    res = run(frames, mount, load_config(RowsConfig, None, TUNED + extra), keep=False)
    return [r for r, _ in res]


def test_every_frame_has_a_steady_line_and_the_pca_filter_steadies_it(grap):
    on = _offsets(grap, [])
    off = _offsets(grap, ["vertical.enabled=false"])
    assert len(on) == 20 and all(r.line is not None for r in on)
    b_on = np.array([r.line.b for r in on])
    b_off = np.array([r.line.b for r in off if r.line is not None])
    assert b_on.std() < 0.02  # measured 1.0 cm; the platform moved 4.8 cm
    assert abs(np.median(b_on)) < 0.2  # the lane centre, between hedges at +1.19 / −1.32 m
    assert b_on.std() < b_off.std()  # measured 1.0 vs 3.6 cm
