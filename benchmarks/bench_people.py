"""Person-detection speed on 1,081-beam scans (Hokuyo UST-30LX, simulated kitchen), issue 3 benchmark 4.

Run: ``.venv/bin/python benchmarks/bench_people.py [--duration 10] [--rounds 5]``. Pinned
to one core. Prints, per scan:

* each stage — preprocess, segment (breakpoint, DBSCAN), features (seed 000's six,
  seed 002's fourteen, all twenty sharing their arrays), the forest — with the
  implementation before the speed-up (``tests/people/reference_stages.py``) beside it;
* the pipeline preprocess + breakpoint + 14 features + 20-tree forest, scan by scan,
  before and now, and batched over scans (:mod:`pomona.people.batch`);
* the same at the detector level (``PersonDetector.detect`` against
  ``detect_batch``, detections included);
* a seed-002-style pipeline in the same run: DBSCAN (scikit-learn) + the 14 features +
  scikit-learn's ``predict_proba`` on the same 20 trees, as seed 002 ran it.

Times are thread CPU time (``time.thread_time``), the best of ``--rounds`` rounds
in which the variants take turns, so that other jobs on a shared machine inflate
them as little as possible; the ratios between variants of one run are the figures
to quote. Forests are trained on the run's own segments (only speed is measured).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pomona.people.batch import batch_features, detect_batch, segment_batch
from pomona.people.dataset import dataset_from_truth
from pomona.people.detector import PersonDetector
from pomona.people.features import compute_features, resolve_feature_names
from pomona.people.features_arras import arras_features
from pomona.people.features_torso import torso_features
from pomona.people.forest import ForestArrays
from pomona.people.model import PersonModel, standardisation
from pomona.people.preprocess import PreprocessConfig, preprocess
from pomona.people.segment import SegmentConfig, segment_scan
from pomona.people.segment_arrays import SegmentArrays
from pomona.sim.recorder import simulate
from pomona.sim.scenario import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.people import reference_stages as ref  # noqa: E402  (the implementation before the speed-up)


def timed(variants: dict[str, tuple], rounds: int) -> dict[str, float]:
    """Best-of-``rounds`` seconds per item of each ``fn`` over its ``items``; the variants take turns."""
    best = dict.fromkeys(variants, np.inf)
    for _ in range(rounds):
        for name, (fn, items, per) in variants.items():
            t = time.thread_time()
            fn(items)
            best[name] = min(best[name], (time.thread_time() - t) / per)
    return best


def each(fn):
    """Apply ``fn`` to every item."""
    def run(items):
        for it in items:
            fn(it)
    return run


def chunks(fn, size: int):
    """Apply ``fn`` to consecutive slices of ``size`` items."""
    def run(items):
        for i in range(0, len(items), size):
            fn(items[i:i + size])
    return run


def main() -> None:
    """Simulate, train, time every stage and pipeline, print markdown tables."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds (40 scans/s)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--chunk", type=int, default=16, help="scans per batch")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    from sklearn.ensemble import RandomForestClassifier

    from pomona.io.reader import open_recording

    names = resolve_feature_names("arras")
    pre = PreprocessConfig(fov_min_deg=None, fov_max_deg=None)
    bp, db = SegmentConfig(), SegmentConfig(method="dbscan", dbscan_eps=0.1, dbscan_min_samples=3)
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "kitchen.mcap"
        simulate(load_scenario("kitchen-counting"), 0, bag, duration=args.duration, threads=1)
        data = dataset_from_truth(bag, names, preprocess_cfg=pre)
        with open_recording(bag) as rec:
            scans = list(rec.scans("/scan"))
    S = len(scans)
    pss = [preprocess(s, pre) for s in scans]
    segs = [segment_scan(p, bp) for p in pss]
    n_seg = np.mean([len(g) for g in segs])
    n_pts = np.mean([len(g.points) for g in segs])
    X = [compute_features(g, names) for g in segs]
    rf = RandomForestClassifier(20, random_state=0, n_jobs=1).fit(data.X, data.y)
    fa = ForestArrays.from_sklearn(rf)
    rf100 = RandomForestClassifier(100, random_state=0, n_jobs=1).fit(data.X, data.y)
    fa100 = ForestArrays.from_sklearn(rf100)
    mean, scale = standardisation(data.X)
    model = PersonModel(ForestArrays.from_sklearn(RandomForestClassifier(20, random_state=0, n_jobs=1).fit(
        (data.X - mean) / scale, data.y)), names, mean, scale, threshold=0.5, preprocess=pre, segment=bp)
    det = PersonDetector(model)

    def both(g):
        a = SegmentArrays(g)
        return torso_features(g, a), arras_features(g, a)

    def pipe_ref(s):
        return ref.forest_predict_proba(fa, ref.arras_features(ref.segment_scan(ref.preprocess(s, pre), bp)))

    def pipe_now(s):
        return fa.predict_proba(compute_features(segment_scan(preprocess(s, pre), bp), names))

    def pipe_batch(part):
        b = segment_batch(part, pre, bp)
        return fa.predict_proba(batch_features(b, names))

    def pipe_seed002(s):
        x = compute_features(segment_scan(preprocess(s, pre), db), names)
        return rf.predict_proba(x) if len(x) else None

    def pipe_seed002_ref(s):
        x = ref.arras_features(ref.segment_scan(ref.preprocess(s, pre), db))
        return rf.predict_proba(x) if len(x) else None

    for s in scans[:50]:  # the pipelines agree before they are timed
        assert np.array_equal(pipe_ref(s), pipe_now(s))

    stage = {  # name: (before, now, items)
        "preprocess (mask, median 3)": (ref.preprocess, lambda s: preprocess(s, pre), scans),
        "segment: breakpoint δ = 0.2 m": (lambda p: ref.segment_scan(p, bp), lambda p: segment_scan(p, bp), pss),
        "segment: DBSCAN (scikit-learn)": (lambda p: ref.segment_scan(p, db), lambda p: segment_scan(p, db), pss[::4]),
        "features: seed 000 six": (ref.torso_features, torso_features, segs),
        "features: seed 002 fourteen": (ref.arras_features, arras_features, segs),
        "features: all twenty (shared arrays)": (lambda g: (ref.torso_features(g), ref.arras_features(g)), both, segs),
        "forest 20 trees (Pomona arrays)": (lambda x: ref.forest_predict_proba(fa, x), fa.predict_proba, X),
        "forest 100 trees (Pomona arrays)": (lambda x: ref.forest_predict_proba(fa100, x), fa100.predict_proba, X),
    }
    variants = {}
    for name, (before, now, items) in stage.items():
        variants[name + " /before"] = (each(before), items, len(items))
        variants[name + " /now"] = (each(now), items, len(items))
    variants["forest 20 trees: scikit-learn"] = (each(rf.predict_proba), X, S)
    variants["forest 100 trees: scikit-learn"] = (each(rf100.predict_proba), X, S)
    sub = scans[::2]
    variants.update({
        "P before": (each(pipe_ref), scans, S),
        "P now": (each(pipe_now), scans, S),
        "P batch": (chunks(pipe_batch, args.chunk), scans, S),
        "P batch 1": (chunks(pipe_batch, 1), sub, len(sub)),
        "P batch all": (pipe_batch, scans, S),
        "D detect": (each(det.detect), scans, S),
        "D batch": (lambda items: detect_batch(items, model, chunk=args.chunk), scans, S),
        "Q seed002": (each(pipe_seed002), scans[::4], len(scans[::4])),
        "Q seed002 before": (each(pipe_seed002_ref), scans[::4], len(scans[::4])),
    })
    best = timed(variants, args.rounds)

    def row(label, sec, before=None):
        extra = f" | {before * 1e3:.3f} | {before / sec:.1f}×" if before is not None else " | | "
        return f"| {label} | {sec * 1e3:.3f} | {1 / sec:,.0f}{extra} |"

    print(f"{S} scans of {scans[0].n_beams} beams, {n_seg:.1f} segments ({n_pts:.0f} points) per scan "
          f"(breakpoint), one core, best of {args.rounds} rounds (thread CPU time)\n")
    print("| stage | ms per scan | scans/s | before (ms) | speed-up |")
    print("|---|---:|---:|---:|---:|")
    for name in stage:
        print(row(name, best[name + " /now"], best[name + " /before"]))
    for trees in (20, 100):
        sk, ours = best[f"forest {trees} trees: scikit-learn"], best[f"forest {trees} trees (Pomona arrays) /now"]
        print(f"| forest {trees} trees: scikit-learn predict_proba | {sk * 1e3:.3f} | {1 / sk:,.0f} | | "
              f"Pomona {sk / ours:.0f}× faster |")
    now, seed = best["P now"], best["Q seed002"]
    print("\n| pipeline (preprocess + segment + 14 features + 20-tree forest) | ms per scan | scans/s | × seed-002 style |")
    print("|---|---:|---:|---:|")
    lines = [
        ("Pomona before the speed-up, scan by scan (breakpoint)", best["P before"]),
        ("Pomona now, scan by scan (breakpoint)", now),
        (f"Pomona now, batched {args.chunk} scans at a time", best["P batch"]),
        ("Pomona now, batched 1 scan at a time", best["P batch 1"]),
        (f"Pomona now, batched all {S} scans at once", best["P batch all"]),
        ("detector: PersonDetector.detect, scan by scan", best["D detect"]),
        (f"detector: detect_batch, {args.chunk} scans at a time", best["D batch"]),
        ("seed-002 style: DBSCAN + 14 features + scikit-learn forest", seed),
        ("seed-002 style with the stages before the speed-up", best["Q seed002 before"]),
    ]
    for label, sec in lines:
        print(f"| {label} | {sec * 1e3:.3f} | {1 / sec:,.0f} | {seed / sec:.1f}× |")
    print(f"\nscan by scan: {best['P before'] / now:.2f}× faster than before ({1 / best['P before']:,.0f} → "
          f"{1 / now:,.0f} scans/s; goal 2,000); batched: {best['P before'] / best['P batch']:.2f}× "
          f"({1 / best['P batch']:,.0f} scans/s); detector level: batch {best['D detect'] / best['D batch']:.2f}× "
          f"scan by scan; seed-002 style (DBSCAN + scikit-learn forest) {seed / now:.1f}× slower than Pomona scan by scan")


if __name__ == "__main__":
    main()
