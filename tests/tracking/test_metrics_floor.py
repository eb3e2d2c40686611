"""Tracking accuracy floors (norfair-style): the whole people-tracking pipeline must not score below stored values.

Each test runs :class:`~pomona.tracking.pipeline.PeopleTracker` with the library's
defaults through :func:`~pomona.tracking.run.track_recording` on one recording and
scores the tracks with :func:`~pomona.tracking.evaluate.evaluate_tracks` (0.75 m).
A change that makes detection, pairing, frames or tracking worse fails here; a
change that makes them better should raise the floors (measured values are in the
comments; floors sit a little below them).

* Simulator: ``citrus-following`` seed 23, 15 s (150 RPLIDAR scans), the shipped
  ``torso`` model, robot poses from ``/odom``. The detector is only ~50 % precise
  there (a second detection beside the followed worker, trunks), so MOTA with the
  tracker's defaults is near zero: the floor guards against regressions, it is not
  a quality target (benchmarks/bench_tracking.py has the full picture).
* Real: ``positive_3_extracted.bag`` (175 scans, two people in 65 of them), the
  shipped ``legs`` model paired into people, truth from the labelled legs.
"""

from __future__ import annotations

import warnings

import pytest

from pomona.tracking.evaluate import evaluate_tracks, frame_from_tracks, leg_label_frames, truth_frames
from pomona.tracking.pipeline import PeopleTracker, PeopleTrackerConfig
from pomona.tracking.run import track_recording
from tests.conftest import REAL_DATA

# measured 2026-12-13: MOTA −0.037, IDF1 0.510, MOTP 0.217 m (simulation ~4–10 s, tracking ~1 s)
SIM_FLOORS = {"mota": -0.12, "idf1": 0.46}
SIM_MOTP_CEILING = 0.28
# measured 2026-12-13 with the first legs model (14 features, one stage): MOTA 0.675, IDF1 0.822, MOTP 0.037 m;
# with the temporal legs model (recipes.legs_params, segment F1 0.80 leave-one-bag-out): MOTA 0.617, IDF1 0.632,
# MOTP 0.054 m, 4 id switches — tracks worse with it (pooled over the six bags, same tracker: MOTA 0.86 vs 0.89,
# IDF1 0.78 vs 0.94; benchmarks/bench_tracking.py, BENCHMARKS.md). Floors below the newer figures.
REAL_FLOORS = {"mota": 0.57, "idf1": 0.58}
REAL_MOTP_CEILING = 0.07


def _score(path, tracker: PeopleTracker, gt, **kwargs) -> dict:
    hyp = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the real bags' gaps reset the tracker, with a warning each
        track_recording(path, tracker, lambda scan, f: hyp.append(frame_from_tracks(scan.stamp_ns, f.tracks_scan)),
                        progress=False, **kwargs)
    return evaluate_tracks(gt, hyp)


@pytest.fixture(scope="module")
def citrus_bag(tmp_path_factory):
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    path = tmp_path_factory.mktemp("floor") / "citrus23.mcap"
    simulate(load_scenario("citrus-following"), 23, path, duration=15.0)
    return path


@pytest.mark.slow
def test_simulated_citrus_following_stays_above_its_floors(citrus_bag):
    tracker = PeopleTracker("torso")
    pre = tracker.detector.model.preprocess
    gt = truth_frames(citrus_bag, fov_deg=(pre.fov_min_deg, pre.fov_max_deg))
    m = _score(citrus_bag, tracker, gt, odom_topic="/odom")
    assert m["num_objects"] > 200 and m["num_unique_objects"] >= 3  # the run has people to track
    for key, floor in SIM_FLOORS.items():
        assert m[key] >= floor, f"{key} {m[key]:.3f} fell below its floor {floor} ({m})"
    assert m["motp"] <= SIM_MOTP_CEILING, m


@pytest.mark.real
def test_real_leg_tracker_bag_stays_above_its_floors():
    bag = REAL_DATA / "leg_tracker" / "positive_3_extracted.bag"
    if not bag.exists():
        pytest.skip(f"real data absent ({bag})")
    gt = leg_label_frames(bag)
    m = _score(bag, PeopleTracker("legs", PeopleTrackerConfig(pair_legs=True)), gt, scan_topic="/training_scan")
    assert m["num_objects"] == 240 and m["num_unique_objects"] >= 2
    for key, floor in REAL_FLOORS.items():
        assert m[key] >= floor, f"{key} {m[key]:.3f} fell below its floor {floor} ({m})"
    assert m["motp"] <= REAL_MOTP_CEILING, m
