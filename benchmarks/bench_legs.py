"""Real legs benchmark (issue 3): leg_tracker's labelled bags, leave one bag out, with the library's models.

Run: ``.venv/bin/python benchmarks/bench_legs.py [--out bench_out/legs] [--quick]``
(about 15 minutes on two quiet cores; ``--quick`` skips the ablation ladder).

Data (``../shared/data/real/leg_tracker``, BSD-3-Clause, Angus Leigh 2018): the six
``positive_{1,2,3,4,6,7}_extracted.bag`` (``/training_scan``; the k-th
``/leg_cluster_positions`` PoseArray belongs to the k-th scan) and ``negative_2.bag``
(three lasers moved through rooms with nobody in them). Segments and labels come from
:func:`pomona.people.recipes.legs_dataset` (a segment is a leg when its centroid is
within 0.15 m of a label; the other segments of the positive bags are *unlabelled*).

Folds: fold f tests on positive bag f and on time block f of negative_2 (its span cut
into six equal blocks, all three lasers together) and trains on the other five of each.
Two test protocols on the same scores:

* **B (leg_tracker's protocol, the headline)** — positives are the labelled segments,
  negatives come from negative_2 only (leg_tracker's ``train_leg_detector.cpp``: never
  the unlabelled clusters of the positive bags; their labels are automatic, every
  cluster in a box of ±15° and ≤ 5 m). Test folds are ≈ 1 positive : 22 negatives.
* **A (all segments)** — the unlabelled segments of the positive bags count as
  negatives too (people walking elsewhere in the room become false positives).

Models (all through ``pomona.people.train.cross_validate``; fixed seeds, reruns print
the same numbers):

(a) the 14 Arras features, 100-tree balanced forest, threshold 0.5 (the issue's
    classical baseline, F1 ≈ 0.48);
(b) SVDD on four features (C₊ 0.05, C₋ 0.5, σ 1, 1,500 training points), boundary 0;
(c) the shipped ``legs`` recipe (:mod:`pomona.people.recipes`): gate, 22 features,
    unweighted forests, temporal second stage, best-F1 threshold from inner
    out-of-fold scores of the training folds only.

Every model fits the unlabelled segments as negatives (protocol A's rows) and picks
its threshold on labelled rows only. The design of (c) was chosen on these folds
(the earlier script's ablation), so its figure is optimistic by an unknown margin.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from pomona.metrics.classification import precision_recall_curve, roc_auc, scores_at
from pomona.people.features import resolve_feature_names
from pomona.people.gate import GateConfig
from pomona.people.recipes import LEG_BAGS, legs_dataset, legs_params, legs_stages
from pomona.people.train import TrainParams, cross_validate

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "real" / "leg_tracker"
N_FOLDS = len(LEG_BAGS)
ARRAS = resolve_feature_names("arras")
SVDD_FEATURES = ("arras.width", "arras.std", "arras.iav", "arras.distance")
PR_RECALLS = (0.3, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95)


def folds_of(data) -> list[tuple[np.ndarray, np.ndarray]]:
    """Fold f: positive bag f and negative_2's time block f."""
    neg = data.recording >= N_FOLDS
    t = data.stamp_ns[neg]
    edges = np.linspace(t.min(), t.max() + 1, N_FOLDS + 1)
    fold = data.recording.copy()
    fold[neg] = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, N_FOLDS - 1)
    idx = np.arange(len(data))
    return [(idx[fold != f], idx[fold == f]) for f in range(N_FOLDS)], fold


def protocol_scores(ev, data) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """(labels, scores, preds, rows) under B (labelled rows) and A (unlabelled rows as negatives)."""
    thr = {f["recording_fold"]: f["threshold"] for f in ev.report["folds"]}
    b = (ev.labels, ev.scores, ev.preds, ev.rows)
    fold_of = ev.report["_fold"]
    u_pred = (ev.unlabelled_scores >= np.array([thr[fold_of[r]] for r in ev.unlabelled_rows])).astype(np.int64)
    a = (np.r_[ev.labels, np.zeros(len(ev.unlabelled_rows), np.int64)], np.r_[ev.scores, ev.unlabelled_scores],
         np.r_[ev.preds, u_pred], np.r_[ev.rows, ev.unlabelled_rows])
    return {"B": b, "A": a}


def run(name: str, data, names, params: TrainParams, folds, fold) -> tuple[dict, float]:
    """Cross-validate one model; per-protocol (y, s, pred, rows) and the time taken."""
    pre, seg = legs_stages()
    t0 = time.perf_counter()
    ev = cross_validate(data, names, params, pre, seg, "custom", folds=folds)
    for f, rep in enumerate(ev.report["folds"]):
        rep["recording_fold"] = f
    ev.report["_fold"] = fold
    return protocol_scores(ev, data), time.perf_counter() - t0


def best_f1(y, s) -> tuple[float, float]:
    """Oracle: the pooled best F1 and its threshold (looks at the test labels)."""
    p, r, thr = precision_recall_curve(y, s)
    f = np.where(p + r > 0, 2 * p * r / np.maximum(p + r, 1e-300), 0.0)
    k = int(np.argmax(f))
    return float(f[k]), float(thr[k])


def table_rows(name: str, res: dict, fold: np.ndarray) -> list[str]:
    """Summary rows (pooled) of one model under both protocols."""
    out = []
    for proto in ("B", "A"):
        y, s, p, rows = res[proto]
        m = scores_at(y, p)
        fb, tb = best_f1(y, s)
        per = [scores_at(y[fold[rows] == f], p[fold[rows] == f])["f1"] for f in range(N_FOLDS)]
        out.append(f"| {name} | {proto} | {int(np.sum(y == 1))} | {int(np.sum(y != 1))} | {m['precision']:.3f} | "
                   f"{m['recall']:.3f} | **{m['f1']:.3f}** | {roc_auc(y, s):.3f} | {min(per):.2f}–{max(per):.2f} | "
                   f"{fb:.3f} ({tb:.2f}) |")
    return out


HEAD = ("| model | protocol | pos | neg | precision | recall | F1 | AUC | F1 per fold | oracle F1 (thr) |\n"
        "|---|---|---:|---:|---:|---:|---:|---:|---|---:|")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="bench_out/legs")
    ap.add_argument("--quick", action="store_true", help="skip the ablation ladder")
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = time.perf_counter()
    data = legs_dataset(DATA)
    folds, fold = folds_of(data)
    t_load = time.perf_counter() - t0
    print("## Real legs: leave one bag out (leg_tracker bags)\n")
    print(f"Command: `.venv/bin/python benchmarks/bench_legs.py{' --quick' if args.quick else ''}`\n")
    y = data.y
    print(f"{len(data)} segments: {int(np.sum(y == 1))} labelled legs, {int(np.sum(y == -1))} unlabelled segments of "
          f"the positive bags, {int(np.sum(y == 0))} negatives of negative_2 (loaded in {t_load:.0f} s)\n")
    base = dict(trees=100, seed=0, unlabelled_as_negative=True)
    models = {
        "(a) forest, 14 features, balanced, 0.5": (ARRAS, TrainParams(**base)),
        "(b) SVDD, 4 features, boundary 0": (SVDD_FEATURES, TrainParams(classifier="svdd", c_pos=0.05, c_neg=0.5,
                                                                         sigma=1.0, max_train=1500, seed=0,
                                                                         unlabelled_as_negative=True)),
        "(c) shipped legs recipe": (resolve_feature_names("legs"), legs_params()),
    }
    results, timing = {}, {}
    for name, (names, params) in models.items():
        results[name], timing[name] = run(name, data, names, params, folds, fold)
    print(HEAD)
    for name, res in results.items():
        print("\n".join(table_rows(name, res, fold)))
    print("\n(P, R, F1 at each model's own threshold; \"oracle\" = the pooled best-F1 threshold on the test labels, "
          "shown only as headroom.)")

    if not args.quick:
        legs = legs_params()
        ladder = [
            ("(a) 14 features, balanced, 0.5", ARRAS, TrainParams(**base)),
            ("+ 8 context features (jumps, neighbours, pair)", resolve_feature_names("legs"), TrainParams(**base)),
            ("+ unweighted", resolve_feature_names("legs"), TrainParams(**base, class_weight=None)),
            ("+ leg gate", resolve_feature_names("legs"), TrainParams(**base, class_weight=None, gate=legs.gate)),
            ("+ best-F1 threshold (inner folds)", resolve_feature_names("legs"),
             replace(legs, temporal=None)),
            ("+ temporal second stage = (c)", resolve_feature_names("legs"), legs),
            ("(c) without the gate", resolve_feature_names("legs"), replace(legs, gate=GateConfig())),
        ]
        print("\n### What each step buys (protocol B, pooled)\n")
        print("| step | precision | recall | F1 | AUC |\n|---|---:|---:|---:|---:|")
        for name, names, params in ladder:
            key = next((k for k, (n2, p2) in models.items() if n2 == names and p2 == params), None)
            res = results[key] if key else run(name, data, names, params, folds, fold)[0]
            yb, sb, pb, _ = res["B"]
            m = scores_at(yb, pb)
            print(f"| {name} | {m['precision']:.3f} | {m['recall']:.3f} | **{m['f1']:.3f}** | {roc_auc(yb, sb):.3f} |")

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8), sharey=True)
    for ax, proto in zip(axes, ("B", "A")):
        for (name, res), style in zip(results.items(), ("C0-", "C2-", "C3-")):
            yy, ss, _, _ = res[proto]
            p, r, _ = precision_recall_curve(yy, ss)
            ax.plot(r, p, style, lw=1.5, label=f"{name} (AUC {roc_auc(yy, ss):.3f})")
        ax.set(title=f"protocol {proto}", xlabel="recall", xlim=(0, 1), ylim=(0, 1.02))
        ax.grid(alpha=0.3)
        ax.legend(loc="lower left", fontsize=8)
    axes[0].set_ylabel("precision")
    fig.suptitle("Real legs (leg_tracker bags), leave one bag out, pooled test folds")
    fig.tight_layout()
    fig.savefig(out / "pr.png", dpi=120)
    print(f"\n### Precision–recall, pooled (curve: `{out / 'pr.png'}`)\n")
    print("| model | protocol | " + " | ".join(f"R ≥ {t:g}" for t in PR_RECALLS) + " |")
    print("|---|---|" + "---:|" * len(PR_RECALLS))
    for name, res in results.items():
        for proto in ("B", "A"):
            yy, ss, _, _ = res[proto]
            p, r, thr = precision_recall_curve(yy, ss)
            cells = []
            for target in PR_RECALLS:
                k = int(np.argmax(r >= target)) if np.any(r >= target) else len(r) - 1
                cells.append(f"P {p[k]:.2f} (t {thr[k]:.3g})")
            print(f"| {name} | {proto} | " + " | ".join(cells) + " |")
    print("\nTiming (s): " + ", ".join(f"{k} {v:.0f}" for k, v in timing.items()) +
          f", total {time.perf_counter() - t0:.0f}")


if __name__ == "__main__":
    main()
