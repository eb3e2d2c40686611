"""Torso benchmark after seed 000 §4.3 on the simulator: SVDD over the six features' 63 combinations, tuned.

Run: ``.venv/bin/python benchmarks/bench_torso.py [--runs 4] [--duration 20] [--out bench_out/torso]
[--quick] [--top 3] [--workers 2]``.

Data: ``citrus-following`` runs (RPLIDAR S2 at 1.1 m, the worker 1–3 m ahead among
citrus leaves, branches and seed 000 Table 6 clutter), every scan preprocessed and
segmented as seed 000 (front half plane, median 3, breakpoint δ = 0.20 m).

Labels, from the beam truth of the simulator:

* ``torso`` (the benchmark's rule): a segment is a torso when most of its beams hit
  a person's torso or pelvis; every other segment is a negative (seed 000 §3.2:
  "the torso segments are labeled as positive samples, and other segments are
  labeled as negative samples"). A walker's arm seen apart from the torso is a
  negative here: seed 000 Table 3 puts every torso's girth at 162–1,567 mm, and the
  simulated arm segments have a median girth of 134 mm.
* ``person`` (the first run's rule): a segment is positive when most of its beams
  hit any part of a person, arms included — half of those positives are arms.

Positives are kept 1–3 m from the lidar (seed 000's following range), negatives
0.5–4 m. Two designs: *seed-like* keeps about 10 % negatives (the seed had 1,987
torsos and 199 distractors); *all* keeps every negative. One stratified 7:3 split.

Classifiers: the SVDD of :mod:`pomona.people.svdd` in standardised feature units,
(a) untuned (C₊ 0.05, C₋ 0.5, σ 1, threshold 0), and (b) tuned by
:func:`pomona.people.tune.tune_svdd` — C₊, C₋, σ and the threshold chosen by inner
stratified 5-fold cross-validation on the 70 % training rows only, maximising
accuracy; the test rows are scored once, by the final model. The tuned 63-row
table uses the coarse grid (24 points, 3 inner folds) for every combination, then
the full grid (252 points, 5 folds) for G-D-k and the ``--top`` best combinations
(ranked by their inner accuracy — never by a test figure). ``--quick`` tunes G-D-k
only. Tables are written to ``--out`` as CSV.
"""

from __future__ import annotations

import argparse
import csv
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pomona.metrics.classification import roc_auc
from pomona.people.combos import all_combinations
from pomona.people.dataset import SegmentDataset, majority_labels
from pomona.people.features import compute_features, resolve_feature_names
from pomona.people.features_torso import SEED_SYMBOLS
from pomona.people.preprocess import PreprocessConfig, preprocess
from pomona.people.segment import SegmentConfig, segment_scan
from pomona.people.train import TrainParams, columns, split_indices, train_model
from pomona.people.tune import COARSE_GRID, TuneResult, tune_svdd
from pomona.sim import labels as sim_labels
from pomona.sim.recorder import Simulation
from pomona.sim.scenario import load_scenario
from pomona.types import LaserScan

GDK = ("girth", "depth", "curvature")
UNTUNED = TrainParams(classifier="svdd", c_pos=0.05, c_neg=0.5, sigma=1.0, max_train=2000)
SEED_GDK = {"train": 0.9568, "test": 0.9360, "auc": 0.8748}  # seed 000 Table 4 (95.68 % is its training accuracy)


@dataclass
class Collected:
    """Every segment 0.5–4 m away: the six features, both labels, and the range."""

    X: np.ndarray
    torso: np.ndarray
    person: np.ndarray
    dist: np.ndarray
    run: np.ndarray
    names: tuple[str, ...]


def _torso_beams(sim: Simulation) -> np.ndarray:
    """Geoms that are a person's torso, pelvis or head (person geoms that are not limb capsules)."""
    import mujoco

    w = sim.world
    return (w.geom_label == sim_labels.PERSON) & (w.model.geom_type != int(mujoco.mjtGeom.mjGEOM_CAPSULE))


def collect(runs: int, duration: float) -> Collected:
    """Segments of every scan of ``runs`` simulated runs (seeds 100…), 0.5–4 m away."""
    names = resolve_feature_names("torso")
    pre, segc = PreprocessConfig(), SegmentConfig()
    X, torso, person, dist, run = [], [], [], [], []
    for r in range(runs):
        sim = Simulation(load_scenario("citrus-following"), seed=100 + r, duration=duration, threads=2)
        p = sim.profile
        torso_geom = _torso_beams(sim)
        for t0 in sim.scan_times:
            raw = sim.cast_scan(float(t0))
            scan = LaserScan(raw.ranges, p.angle_min, p.angle_increment, p.range_min, p.range_max)
            seg = segment_scan(preprocess(scan, pre), segc)
            if not len(seg):
                continue
            d = np.linalg.norm(seg.centroids(), axis=1)
            keep = (d >= 0.5) & (d <= 4.0)
            beam_torso = np.where(raw.geom_id >= 0, torso_geom[np.maximum(raw.geom_id, 0)], False)
            X.append(compute_features(seg, names)[keep])
            person.append(majority_labels(seg, raw.label)[keep])
            torso.append(majority_labels(seg, beam_torso.astype(np.int64), positive=1)[keep])
            dist.append(d[keep])
            run.append(np.full(int(keep.sum()), r))
        sim.lidar.close()
    cat = np.concatenate
    return Collected(np.vstack(X), cat(torso), cat(person), cat(dist), cat(run), names)


def dataset(c: Collected, rule: str, design: str, seed: int = 0) -> SegmentDataset:
    """The benchmark dataset for a labelling ``rule`` (torso / person) and ``design`` (seed-like / all)."""
    y = c.torso if rule == "torso" else c.person
    ok = np.where(y == 1, (c.dist >= 1.0) & (c.dist <= 3.0), True)  # positives in the following range
    idx = np.flatnonzero(ok)
    if design == "seed-like":
        pos, neg = idx[y[idx] == 1], idx[y[idx] == 0]
        rng = np.random.default_rng(seed)
        n_neg = min(len(neg), int(round(len(pos) / 9)))  # ≈ 10 % negatives, as the seed's 1,987 : 199
        idx = np.sort(np.concatenate((pos, rng.choice(neg, n_neg, replace=False))))
    n = len(idx)
    return SegmentDataset(c.X[idx], y[idx].astype(np.int64), c.names, np.zeros(n, np.int64), np.zeros(n, np.int64),
                          c.run[idx], tuple(f"run{r}" for r in range(int(c.run.max()) + 1)))


def evaluate(d: SegmentDataset, combo: tuple[str, ...], params: TrainParams, tr: np.ndarray, te: np.ndarray) -> dict:
    """Train on ``tr`` with ``params``, score train and test rows: accuracies, test AUC and F1."""
    model = train_model(d, combo, params, PreprocessConfig(), SegmentConfig(), rows=tr)
    X = columns(d, combo)
    s_tr, s_te = model.score(X[tr]), model.score(X[te])
    p_te = s_te >= model.threshold
    y_te = d.y[te] == 1
    tp = int(np.sum(p_te & y_te))
    return {"combo": "-".join(SEED_SYMBOLS[n] for n in combo), "features": combo,
            "train_accuracy": float(np.mean((s_tr >= model.threshold) == (d.y[tr] == 1))),
            "test_accuracy": float(np.mean(p_te == y_te)), "auc": roc_auc(d.y[te], s_te),
            "f1": 2 * tp / max(int(p_te.sum()) + int(y_te.sum()), 1), "errors": int(np.sum(p_te != y_te)),
            "c_pos": params.c_pos, "c_neg": params.c_neg, "sigma": params.sigma, "threshold": float(model.threshold)}


def tuned(d: SegmentDataset, combo: tuple[str, ...], tr: np.ndarray, te: np.ndarray, workers: int,
          coarse: bool = False) -> tuple[dict, TuneResult]:
    """Tune on the training rows only (inner CV), then evaluate once on the test rows."""
    grid = dict(COARSE_GRID, folds=3) if coarse else {}
    t0 = time.perf_counter()
    res = tune_svdd(d, combo, PreprocessConfig(), SegmentConfig(), rows=tr, base=UNTUNED, workers=workers, **grid)
    row = evaluate(d, combo, res.params, tr, te)
    row.update(inner_accuracy=res.best["metric"], inner_auc=res.best["auc"], grid=len(res.table),
               failed=sum(bool(r["error"]) for r in res.table), seconds=time.perf_counter() - t0)
    return row, res


def fmt_params(r: dict) -> str:
    """``C+ … C- … σ … t …``."""
    return f"C+ {r['c_pos']:g}, C- {r['c_neg']:g}, σ {r['sigma']:g}, t {r['threshold']:+.4f}"


def line(rank: object, r: dict, what: str = "") -> str:
    """One markdown table row."""
    name = r["combo"] + (f" ({what})" if what else "")
    inner = f"{r['inner_accuracy']:.4f}" if "inner_accuracy" in r else "—"
    return (f"| {rank} | {name} | {r['train_accuracy']:.4f} | {r['test_accuracy']:.4f} | {r['auc']:.4f} | {r['f1']:.4f} "
            f"| {inner} | {fmt_params(r)} |")


HEADER = ("| rank | features | train acc | test acc | AUC | F1 | inner CV acc | hyperparameters |\n"
          "|---:|---|---:|---:|---:|---:|---:|---|")


def write_table(rows: list[dict], path: Path) -> None:
    """All rows as CSV."""
    keys = ("combo", "train_accuracy", "test_accuracy", "auc", "f1", "errors", "inner_accuracy", "c_pos", "c_neg",
            "sigma", "threshold")
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for r in rows:
            w.writerow([r.get(k, "") if isinstance(r.get(k, ""), str) else f"{r[k]:.6g}" if k in r else "" for k in keys])


def run_case(d: SegmentDataset, rule: str, design: str, args, table: bool) -> None:
    """One labelling rule × design: untuned and tuned G-D-k, and (``table``) the tuned 63-row table."""
    (tr, te), = split_indices(d, "7:3", 0)
    print(f"\n### {rule} labels, {design}: {len(d)} segments, {int(d.y.sum())} positive / {int((d.y == 0).sum())} "
          f"negative ({100 * (d.y == 0).mean():.1f} % negative); 7:3 split, {len(te)} test rows\n", flush=True)
    base = evaluate(d, GDK, UNTUNED, tr, te)
    gdk, res = tuned(d, GDK, tr, te, args.workers)
    rows = []
    if table:
        t0 = time.perf_counter()
        for combo in all_combinations():
            r, _ = tuned(d, combo, tr, te, args.workers, coarse=True)
            rows.append(r)
        coarse_s = time.perf_counter() - t0
        rows.sort(key=lambda r: (-r["inner_accuracy"], -np.nan_to_num(r["inner_auc"], nan=-1)))
        fine = {}
        for r in rows[: args.top]:
            if r["features"] != GDK:
                fine[r["combo"]], _ = tuned(d, r["features"], tr, te, args.workers)
        fine["G-D-k"] = gdk
        write_table(rows, args.out / f"combos_tuned_{rule}_{design}.csv")
    print(HEADER)
    print(line("—", base, "untuned"))
    print(line("—", gdk, "tuned, full grid"))
    if table:
        for k, r in enumerate(rows[: args.top], 1):
            print(line(k, r, "coarse grid"))
            if r["combo"] in fine and r["combo"] != "G-D-k":
                print(line(k, fine[r["combo"]], "full grid"))
        k = next(i for i, r in enumerate(rows, 1) if r["combo"] == "G-D-k")
        print(line(k, rows[k - 1], "coarse grid"))
        print(f"\n63 combinations on the coarse grid in {coarse_s:.0f} s ({sum(r['failed'] for r in rows)} failed "
              f"grid points); table: "
              f"{args.out / f'combos_tuned_{rule}_{design}.csv'}")
    top = res.table[:5]
    print(f"\nG-D-k search: {len(res.table)} grid points ({gdk['failed']} failed), {res.folds} inner folds, "
          f"{gdk['seconds']:.0f} s; "
          f"best inner accuracy {res.best['metric']:.4f} (at t = 0: {res.best['metric_at_zero']:.4f}); next: "
          + "; ".join(f"{r['metric']:.4f} at C+ {r['c_pos']:g} C- {r['c_neg']:g} σ {r['sigma']:g}" for r in top[1:]))
    print(f"G-D-k vs seed 000 (train {SEED_GDK['train']:.4f}, test {SEED_GDK['test']:.4f}, AUC {SEED_GDK['auc']:.4f}): "
          f"tuned test accuracy {gdk['test_accuracy']:.4f} ({gdk['errors']} errors in {len(te)}), AUC {gdk['auc']:.4f}",
          flush=True)


def main() -> None:
    """Collect once, then every labelling rule × design."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--out", type=Path, default=Path("bench_out/torso"))
    ap.add_argument("--top", type=int, default=3, help="best combinations re-tuned on the full grid")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="tune G-D-k only (no 63-row tuned table)")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    c = collect(args.runs, args.duration)
    arms = int(np.sum((c.person == 1) & (c.torso == 0) & (c.dist >= 1) & (c.dist <= 3)))
    print(f"{args.runs} runs × {args.duration:g} s: {len(c.torso)} segments 0.5–4 m; 1–3 m: "
          f"{int(np.sum((c.torso == 1) & (c.dist >= 1) & (c.dist <= 3)))} torso, {arms} arm-only person segments "
          f"({time.perf_counter() - t0:.0f} s)")
    for rule, design, table in (("torso", "seed-like", not args.quick), ("torso", "all", False),
                                ("person", "seed-like", False), ("person", "all", False)):
        run_case(dataset(c, rule, design), rule, design, args, table)
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
