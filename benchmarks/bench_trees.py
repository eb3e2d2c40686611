"""False person detections among real tree trunks (issue 3 benchmark 3): ``../shared/data/real/rsise_trees``.

Run: ``.venv/bin/python benchmarks/bench_trees.py [--model legs --model torso --model other.npz] [--sim]``
(default: the two shipped models). The zip holds one CSV of
ranges (m): 190 full scans of 1,081 beams (Hokuyo, −135°…+135°, 0.25°) taken from
a platform flying through a clump of trees, no people; the last row is cut short
and is skipped. Values ≤ 0.02 m are no-returns; the beams beyond ±70° see the
platform and its height-measuring section, so they are cropped. Every detection is
false; the figure is false detections per scan for each model. No scan of this
recording is used to train any shipped model, so all 190 are test scans.

The table also splits the detections by range: every segment here is at least
≈ 3 m away, beyond seed 000's 1–3 m following range, so a range gate would remove
every false detection without testing the classifier at all — the figure reported
is therefore the ungated one.

``--sim`` adds the other side of the trade: each model made for the torso set-up
(sensor height 1.1 m in its header) scores every segment of simulated runs it was
not trained on — ``citrus-following`` seeds 100–101, plain and with thirty extra
trunks (:func:`pomona.people.shipped.trunk_scenario`, seeds 100–101; the shipped
model trained on seeds 1–12) — labelled by the beam truth (a person when most of a
segment's beams hit one): AUC, and precision, recall, F1 and false positives per
scan at the model's threshold.
"""

from __future__ import annotations

import argparse
import math
import zipfile
from pathlib import Path

import numpy as np

from pomona.metrics.classification import roc_auc
from pomona.people.detector import PersonDetector
from pomona.people.model import PersonModel
from pomona.types import LaserScan

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real" / "rsise_trees" / "flying-rsise.zip"


def load_scans(path: Path = DATA) -> list[LaserScan]:
    """The full 1,081-beam rows of the CSV inside the zip, as LaserScans cropped to ±70°."""
    with zipfile.ZipFile(path) as zf:
        text = zf.read(zf.namelist()[0]).decode()
    scans = []
    for i, line in enumerate(text.splitlines()):
        vals = line.strip().split(",")
        if len(vals) != 1081:
            continue
        r = np.array(vals, dtype=np.float64)
        ang = -135.0 + 0.25 * np.arange(1081)
        r[(r <= 0.02) | (np.abs(ang) > 70.0)] = np.inf
        scans.append(LaserScan(r.astype(np.float32), math.radians(-135.0), math.radians(0.25), 0.02, 30.0,
                               stamp_ns=i * 25_000_000, frame_id="laser"))
    return scans


def main() -> None:
    """Count detections per scan for each model."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", action="append", help="shipped model name or .npz path (repeatable)")
    ap.add_argument("--sim", action="store_true", help="also score the 1.1 m models on held-out simulated runs")
    args = ap.parse_args()
    scans = load_scans()
    valid = np.mean([s.valid_mask().sum() for s in scans])
    print(f"{len(scans)} scans from {DATA.name}, {valid:.0f} valid beams per scan within ±70°, no people\n")
    print("| model | segments per scan | false detections per scan | scans with any | detections ≤ 3 m | nearest segment |")
    print("|---|---:|---:|---:|---:|---:|")
    for name in args.model or ("legs", "torso"):
        det = PersonDetector(name)
        n_seg, n_det, any_det, near, nearest = 0, 0, 0, 0, np.inf
        for s in scans:
            seg = det.segments(s)
            n_seg += len(seg)
            if len(seg):
                nearest = min(nearest, float(np.linalg.norm(seg.centroids(), axis=1).min()))
            d = det.detect(s)
            n_det += len(d)
            any_det += bool(d)
            near += sum(math.hypot(x.x, x.y) <= 3.0 for x in d)
        label = name if len(str(name)) < 40 else Path(name).name
        print(f"| {label} | {n_seg / len(scans):.1f} | {n_det / len(scans):.3f} | {any_det}/{len(scans)} | {near} "
              f"| {nearest:.2f} m |")
    if args.sim:
        sim_check([m for m in args.model or ("legs", "torso")])


def sim_check(models: list[str], seeds: tuple[int, ...] = (100, 101), duration: float = 20.0) -> None:
    """Per-segment scores of the 1.1 m models on held-out simulated runs, plain and with extra trunks."""
    import tempfile

    from pomona.people.dataset import SegmentDataset, dataset_from_truth
    from pomona.people.shipped import trunk_scenario
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    loaded = [(name, PersonModel.load(name)) for name in models]
    loaded = [(n, m) for n, m in loaded if m.sensor.get("height_m") == 1.1]
    print(f"\nheld-out simulated runs (seeds {seeds}, {duration:g} s each), every segment, labels from the beam truth\n")
    print("| model | runs | segments | AUC | precision | recall | F1 | false positives per scan |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        bags = {}
        for kind in ("plain", "trunks"):
            bags[kind] = []
            for seed in seeds:
                scn = load_scenario("citrus-following") if kind == "plain" else trunk_scenario(seed)
                bag = Path(tmp) / f"{kind}{seed}.mcap"
                simulate(scn, seed, bag, duration=duration)
                bags[kind].append(bag)
        for name, m in loaded:
            for kind, paths in bags.items():
                d = SegmentDataset.concat([dataset_from_truth(b, m.feature_names, preprocess_cfg=m.preprocess,
                                                              segment_cfg=m.segment) for b in paths])
                s = m.score_dataset(d)
                y, p = d.y == 1, s >= m.threshold
                tp = int(np.sum(p & y))
                prec, rec = tp / max(int(p.sum()), 1), tp / max(int(y.sum()), 1)
                f1 = 2 * prec * rec / (prec + rec) if prec + rec else 0.0
                scans = len(np.unique(d.recording * 1_000_000 + d.scan))
                label = name if len(str(name)) < 40 else Path(name).name
                print(f"| {label} | {kind} | {len(d)} | {roc_auc(d.y, s):.4f} | {prec:.3f} | {rec:.3f} | {f1:.3f} "
                      f"| {np.sum(p & ~y) / scans:.3f} |")


if __name__ == "__main__":
    main()
