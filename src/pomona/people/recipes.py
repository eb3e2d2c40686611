"""Named training recipes: the settings behind a shipped model, in one place.

The shipped ``legs`` model, ``benchmarks/bench_legs.py`` and the docs use the same
recipe, so the benchmark measures exactly what ships:

* leg_tracker's segmentation (breakpoint δ = 0.13 m, its ``cluster_dist_euclid``),
  the full 360° scan (no FoV crop), 3-point median;
* the fourteen Arras features plus the eight per-scan context features (``legs``);
* the leg gate (≥ 4 points, 0.05–0.45 m wide: a leg is 0.08–0.2 m across, two side
  by side ≤ 0.45 m; smaller or wider clusters carry no leg shape and include most
  of the automatic labels' mistakes);
* unweighted forests (balanced weights make 0.5 a poor cut at 1 positive to 22
  negatives), a temporal second stage (partner leg within 0.6 m, the previous five
  scans within 0.4·√lag m), inner folds by recording, and the best-F1 threshold on
  the inner out-of-fold scores;
* the positive bags' unlabelled segments are fitted as negatives (a static laser's
  scene is seen only there — negative_2's lasers move) but never scored
  (leg_tracker's protocol: its positive bags were labelled automatically inside a
  box, so people elsewhere in the room may be unlabelled).
"""

from __future__ import annotations

from pathlib import Path

from pomona.people.features import resolve_feature_names
from pomona.people.gate import LEG_GATE
from pomona.people.preprocess import PreprocessConfig
from pomona.people.segment import SegmentConfig
from pomona.people.temporal import TemporalConfig
from pomona.people.train import TrainParams

LEG_BAGS = (1, 2, 3, 4, 6, 7)
LEG_NEGATIVE = "negative_2.bag"
LEG_NEGATIVE_TOPICS = ("/left_scan", "/rear_scan", "/right_scan")
LEG_RADIUS = 0.15


def legs_stages() -> tuple[PreprocessConfig, SegmentConfig]:
    """Preprocessing and segmentation of the legs recipe."""
    return PreprocessConfig(fov_min_deg=None, fov_max_deg=None), SegmentConfig(delta=0.13)


def legs_features() -> tuple[str, ...]:
    """The 22 features of the legs recipe."""
    return resolve_feature_names("legs")


def legs_params(trees: int = 100, seed: int = 0) -> TrainParams:
    """Classifier settings of the legs recipe."""
    return TrainParams(classifier="forest", trees=trees, seed=seed, class_weight=None, gate=LEG_GATE,
                       threshold="best-f1", temporal=TemporalConfig(), inner_split="recordings",
                       unlabelled_as_negative=True)


def legs_dataset(leg_tracker_dir: Path):
    """The labelled segments of leg_tracker's six positive bags (unlabelled: −1) and negative_2's three lasers."""
    from pomona.people.dataset import SegmentDataset, dataset_from_labels

    pre, seg = legs_stages()
    names = legs_features()
    parts = [dataset_from_labels(leg_tracker_dir / f"positive_{k}_extracted.bag", names, radius=LEG_RADIUS,
                                 preprocess_cfg=pre, segment_cfg=seg, unlabelled="ignore") for k in LEG_BAGS]
    parts += [dataset_from_labels(leg_tracker_dir / LEG_NEGATIVE, names, scan_topic=t, all_negative=True,
                                  preprocess_cfg=pre, segment_cfg=seg) for t in LEG_NEGATIVE_TOPICS]
    return SegmentDataset.concat(parts)
