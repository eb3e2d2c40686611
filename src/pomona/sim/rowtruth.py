"""The true navigation line of a simulated rolling-lidar run, at the end of each roll sweep (seed 004 §3.2.2).

``pomona sim --navline-csv`` writes it in the form of ``pomona rows navline``
(``stamp_ns,k,b``, ``y = k·x + b`` in ``laser_mount`` = O3d at that stamp), computed
from the recorded truth by :func:`pomona.metrics.navline.true_navlines` — the same
function the pipeline's evaluation uses. The stamps are the servo's true turning
points; the pipeline's frames end at the encoder's turns, within one encoder step
(and its clock offset) of these.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from pomona.metrics.navline import read_row_truth, true_navlines
from pomona.sim.rolling import ServoProfile
from pomona.sim.scenario import Scenario


def write_true_navlines(bag: str | Path, scn: Scenario, duration: float, out: str | Path) -> int:
    """Write the true ``stamp_ns,k,b`` at each sweep end of the run recorded in ``bag``; returns the rows written."""
    ends = ServoProfile(scn.rolling).sweep_ends(duration)
    stamps = int(scn.start_time_s) * 1_000_000_000 + np.round(np.asarray(ends) * 1e9).astype(np.int64)
    truth = read_row_truth(bag, mount_frame=scn.rolling.mount_frame)
    stamps = stamps[(stamps >= truth.pose_t[0]) & (stamps <= truth.pose_t[-1])]
    lines = true_navlines(truth, stamps)
    n = 0
    with open(out, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("stamp_ns", "k", "b"))
        for st, k, b in zip(stamps, lines.k, lines.b):
            if np.isfinite(k):
                w.writerow((int(st), f"{k:.9g}", f"{b:.9g}"))
                n += 1
    return n
