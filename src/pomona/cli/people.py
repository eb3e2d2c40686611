"""``pomona people …``: build segment datasets, train models, detect people in recordings."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from pomona.cli.common import clean_errors

app = typer.Typer(help="Person detection in 2D scans (seeds 000 and 002).", no_args_is_help=True)


@app.command()
@clean_errors
def dataset(
    inputs: Annotated[list[Path], typer.Argument(help="Recordings (bags, MCAP) to take segments from.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output of features and labels: .csv, or .parquet (needs pyarrow).")],
    labels: Annotated[str, typer.Option("--labels", help="truth (simulator /truth/beams), topic (PoseArray positions), perimeter (seed 002's virtual perimeter) or negative.")] = "truth",
    perimeter: Annotated[Optional[str], typer.Option("--perimeter", help="--labels perimeter: polygon 'x1,y1;x2,y2;x3,y3' in the scan frame (m).")] = None,
    outside_negative: Annotated[bool, typer.Option("--outside-negative", help="--labels perimeter: segments wholly outside are negatives.")] = False,
    scan_topic: Annotated[Optional[str], typer.Option("--scan-topic")] = None,
    label_topic: Annotated[Optional[str], typer.Option("--label-topic", help="PoseArray topic for --labels topic.")] = None,
    radius: Annotated[float, typer.Option("--radius", help="--labels topic: a segment within this of a label is positive (m).")] = 0.15,
    features: Annotated[str, typer.Option("--features", help="Preset (torso, gdk, arras, all, legs = arras + context) or comma-separated names.")] = "all",
    unlabelled: Annotated[str, typer.Option("--unlabelled", help="--labels topic: the other segments are 'negative' or 'ignore' (label -1: context only, leg_tracker's protocol).")] = "negative",
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="e.g. --set segment.delta=0.13 --set preprocess.fov_min_deg=null")] = None,
) -> None:
    """Segment recordings and write one labelled feature row per segment."""
    from pomona.config import load_config
    from pomona.errors import ConfigError
    from pomona.people.config import StageConfig
    from pomona.people.dataset import (
        SegmentDataset, dataset_from_labels, dataset_from_perimeter, dataset_from_truth, parse_polygon,
    )
    from pomona.people.features import resolve_feature_names
    from pomona.people.io_csv import write_dataset

    cfg = load_config(StageConfig, None, overrides or [])
    names = resolve_feature_names(features)
    parts = []
    for path in inputs:
        if labels == "truth":
            parts.append(dataset_from_truth(path, names, preprocess_cfg=cfg.preprocess, segment_cfg=cfg.segment,
                                            scan_topic=scan_topic or "/scan"))
        elif labels in ("topic", "negative"):
            parts.append(dataset_from_labels(path, names, scan_topic=scan_topic, label_topic=label_topic, radius=radius,
                                             preprocess_cfg=cfg.preprocess, segment_cfg=cfg.segment,
                                             all_negative=labels == "negative", unlabelled=unlabelled))
        elif labels == "perimeter":
            if not perimeter:
                raise ConfigError("--labels perimeter needs --perimeter 'x1,y1;x2,y2;x3,y3'")
            parts.append(dataset_from_perimeter(path, names, parse_polygon(perimeter), scan_topic=scan_topic,
                                                outside_negative=outside_negative, preprocess_cfg=cfg.preprocess,
                                                segment_cfg=cfg.segment))
        else:
            raise ConfigError(f"--labels must be truth, topic, perimeter or negative, not {labels!r}")
    data = SegmentDataset.concat(parts)
    write_dataset(data, out, cfg.preprocess, cfg.segment)
    typer.echo(f"wrote {out}: {len(data)} segments ({int((data.y == 1).sum())} positive"
               + (f", {int((data.y < 0).sum())} unlabelled" if (data.y < 0).any() else "")
               + f") from {len(inputs)} recording(s), {len(names)} features")


def _load_datasets(paths: list[Path]):
    """Datasets built with the same settings and features, concatenated."""
    from pomona.errors import InputError
    from pomona.people.dataset import SegmentDataset
    from pomona.people.io_csv import read_dataset

    loaded = [read_dataset(p) for p in paths]
    first, pre, seg = loaded[0]
    for (d, p2, s2), path in zip(loaded[1:], paths[1:]):
        if p2 != pre or s2 != seg or d.feature_names != first.feature_names:
            raise InputError("built with other settings or features than the first dataset", path=path)
    return SegmentDataset.concat([d for d, _, _ in loaded]), pre, seg


def _params(classifier, trees, c_pos, c_neg, sigma, max_train, threshold, seed, class_weight="balanced", gate="none",
            temporal=False, unlabelled_negative=False, inner_split="auto"):
    from pomona.errors import ConfigError
    from pomona.people.gate import LEG_GATE, GateConfig
    from pomona.people.temporal import TemporalConfig
    from pomona.people.train import THRESHOLD_RULES, TrainParams

    thr: float | str | None = None
    if threshold is not None:
        try:
            thr = float(threshold)
        except ValueError:
            if threshold not in THRESHOLD_RULES:
                raise ConfigError(f"--threshold must be a number or one of {', '.join(THRESHOLD_RULES)}, not {threshold!r}") from None
            thr = threshold
    if gate == "none":
        g = GateConfig()
    elif gate == "legs":
        g = LEG_GATE
    else:
        try:
            n, lo, hi = gate.split(",")
            g = GateConfig(min_points=int(n), min_width=float(lo), max_width=float(hi))
        except ValueError:
            raise ConfigError(f"--gate must be none, legs or MIN_POINTS,MIN_WIDTH,MAX_WIDTH, not {gate!r}") from None
    if class_weight not in ("balanced", "none"):
        raise ConfigError(f"--class-weight must be balanced or none, not {class_weight!r}")
    return TrainParams(classifier=classifier, trees=trees, c_pos=c_pos, c_neg=c_neg, sigma=sigma, max_train=max_train,
                       threshold=thr, seed=seed, class_weight=None if class_weight == "none" else class_weight, gate=g,
                       temporal=TemporalConfig() if temporal else None, unlabelled_as_negative=unlabelled_negative,
                       inner_split=inner_split)


ClassifierOpt = Annotated[str, typer.Option("--classifier", help="forest (seed 002) or svdd (seed 000).")]
TreesOpt = Annotated[int, typer.Option("--trees", min=1, help="Forest size (seed 002: 20).")]
CPosOpt = Annotated[float, typer.Option("--c-pos", help="SVDD C₊.")]
CNegOpt = Annotated[float, typer.Option("--c-neg", help="SVDD C₋.")]
SigmaOpt = Annotated[float, typer.Option("--sigma", help="SVDD kernel width (standardised units).")]
MaxTrainOpt = Annotated[int, typer.Option("--max-train", help="SVDD: at most this many training examples.")]
ThresholdOpt = Annotated[Optional[str], typer.Option("--threshold", help="A number (default: 0.5 forest, 0 SVDD), or best-f1 / accuracy: chosen on inner out-of-fold scores of the training data.")]
SeedOpt = Annotated[int, typer.Option("--seed")]
WeightOpt = Annotated[str, typer.Option("--class-weight", help="Forest class weights: balanced or none.")]
GateOpt = Annotated[str, typer.Option("--gate", help="Shape gate before the classifier: none, legs (≥ 4 points, 0.05–0.45 m wide) or MIN_POINTS,MIN_WIDTH,MAX_WIDTH.")]
TemporalOpt = Annotated[bool, typer.Option("--temporal/--no-temporal", help="Add the second stage over partner and previous-scan scores (pomona.people.temporal).")]
UnlabelledOpt = Annotated[bool, typer.Option("--unlabelled-as-negative", help="Fit unlabelled (-1) segments as negatives; thresholds and metrics still ignore them.")]
InnerOpt = Annotated[str, typer.Option("--inner-split", help="Inner folds for out-of-fold scores: auto, recordings or blocks.")]


@app.command()
@clean_errors
def train(
    datasets: Annotated[list[Path], typer.Argument(help="Dataset CSVs from `pomona people dataset` (same settings).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Model file (.npz).")],
    classifier: ClassifierOpt = "forest",
    features: Annotated[Optional[str], typer.Option("--features", help="Subset of the dataset's features (default: all of them).")] = None,
    trees: TreesOpt = 20, c_pos: CPosOpt = 0.05, c_neg: CNegOpt = 0.5, sigma: SigmaOpt = 1.0, max_train: MaxTrainOpt = 1500,
    threshold: ThresholdOpt = None, seed: SeedOpt = 0, class_weight: WeightOpt = "balanced", gate: GateOpt = "none",
    temporal: TemporalOpt = False, unlabelled_negative: UnlabelledOpt = False, inner_split: InnerOpt = "auto",
) -> None:
    """Train a person classifier on segment datasets and save it with its settings."""
    from pomona.people.features import resolve_feature_names
    from pomona.people.train import train_model

    data, pre, seg = _load_datasets(datasets)
    names = resolve_feature_names(features) if features else data.feature_names
    params = _params(classifier, trees, c_pos, c_neg, sigma, max_train, threshold, seed, class_weight, gate, temporal,
                     unlabelled_negative, inner_split)
    model = train_model(data, names, params, pre, seg,
                        metadata={"datasets": [str(p) for p in datasets], "recordings": list(data.recordings)})
    model.save(out)
    typer.echo(f"wrote {out}: {classifier}{' + temporal stage' if temporal else ''} on {len(names)} features, "
               f"{len(data)} segments ({int((data.y == 1).sum())} positive), threshold {model.threshold:.4g}")


@app.command("eval")
@clean_errors
def evaluate(
    datasets: Annotated[list[Path], typer.Argument(help="Dataset CSVs.")],
    json_out: Annotated[Path, typer.Option("--json", help="Metrics report (JSON).")],
    scores_out: Annotated[Optional[Path], typer.Option("--scores-out", help="One row per test segment: label,score,pred.")] = None,
    model: Annotated[Optional[Path], typer.Option("--model", "-m", help="Score with this model instead of cross-validating.")] = None,
    split: Annotated[str, typer.Option("--split", help="7:3 (seeds), kfold:K, blocks:K (time blocks; use for --temporal) or loro (leave one recording out).")] = "7:3",
    classifier: ClassifierOpt = "forest",
    features: Annotated[Optional[str], typer.Option("--features")] = None,
    trees: TreesOpt = 20, c_pos: CPosOpt = 0.05, c_neg: CNegOpt = 0.5, sigma: SigmaOpt = 1.0, max_train: MaxTrainOpt = 1500,
    threshold: ThresholdOpt = None, seed: SeedOpt = 0, class_weight: WeightOpt = "balanced", gate: GateOpt = "none",
    temporal: TemporalOpt = False, unlabelled_negative: UnlabelledOpt = False, inner_split: InnerOpt = "auto",
) -> None:
    """Accuracy, precision, recall, F1 and ROC AUC (seed 000 eqs. 9–12), per fold and pooled."""
    import json

    import numpy as np

    from pomona.people.features import resolve_feature_names
    from pomona.people.model import PersonModel
    from pomona.people.train import Evaluation, columns, cross_validate, summarise

    data, pre, seg = _load_datasets(datasets)
    if model is not None:
        m = PersonModel.load(model)
        columns(data, m.feature_names)  # a clear error when the dataset lacks the model's features
        lab = np.flatnonzero(data.y >= 0)
        s = m.score_dataset(data)[lab]
        thr = m.threshold if threshold is None else float(threshold)
        p = (s >= thr).astype(np.int64)
        ev = Evaluation(data.y[lab], s, p, lab,
                        {"model": str(model), "features": list(m.feature_names), "classifier": m.kind,
                         "temporal": m.temporal is not None, "threshold": thr, "pooled": summarise(data.y[lab], s, p)})
    else:
        names = resolve_feature_names(features) if features else data.feature_names
        params = _params(classifier, trees, c_pos, c_neg, sigma, max_train, threshold, seed, class_weight, gate, temporal,
                         unlabelled_negative, inner_split)
        ev = cross_validate(data, names, params, pre, seg, split)
    ev.report["datasets"] = [str(p) for p in datasets]
    json_out.write_text(json.dumps(ev.report, indent=2, default=float) + "\n")
    if scores_out is not None:
        with open(scores_out, "w") as fh:
            fh.write("label,score,pred\n")
            for y, sc, pr in zip(ev.labels, ev.scores, ev.preds):
                fh.write(f"{int(y)},{float(sc):.9g},{int(pr)}\n")
    r = ev.report["pooled"]
    typer.echo(f"{r['n']} segments ({r['positives']} positive): accuracy {r['accuracy']:.4f}, precision {r['precision']:.3f}, "
               f"recall {r['recall']:.3f}, F1 {r['f1']:.3f}, AUC {r['auc']:.4f}  → {json_out}")


@app.command()
@clean_errors
def combos(
    datasets: Annotated[list[Path], typer.Argument(help="Dataset CSVs holding seed 000's six features.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Table of all 63 combinations (CSV).")],
    png: Annotated[Optional[Path], typer.Option("--png", help="ROC curve of the best combination.")] = None,
    split: Annotated[str, typer.Option("--split")] = "7:3",
    c_pos: CPosOpt = 0.05, c_neg: CNegOpt = 0.5, sigma: SigmaOpt = 1.0, max_train: MaxTrainOpt = 1500, seed: SeedOpt = 0,
) -> None:
    """Seed 000 Table 4: SVDD train/test accuracy and AUC for every combination of the six torso features."""
    from pomona.people.combos import run_combos, write_combos

    data, pre, seg = _load_datasets(datasets)
    params = _params("svdd", 1, c_pos, c_neg, sigma, max_train, None, seed)
    rows = run_combos(data, params, pre, seg, split)
    write_combos(rows, out, png)
    typer.echo(f"{'features':16s} {'train acc':>9s} {'test acc':>9s} {'AUC':>7s}")
    for r in rows[:10]:
        typer.echo(f"{r['combo']:16s} {r['train_accuracy']:9.4f} {r['test_accuracy']:9.4f} {r['auc']:7.4f}")
    typer.echo(f"... {len(rows)} combinations → {out}" + (f", ROC of the best → {png}" if png else ""))


@app.command()
@clean_errors
def detect(
    input: Annotated[Path, typer.Argument(help="A recording with LaserScans.")],
    model: Annotated[str, typer.Option("--model", "-m", help="Model file from `pomona people train`, or a shipped model: torso, legs.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Detections CSV (stamp_ns,x,y,score).")],
    scan_topic: Annotated[Optional[str], typer.Option("--scan-topic")] = None,
    mcap_out: Annotated[Optional[Path], typer.Option("--mcap-out", help="Also write the detections as PoseArrays (Foxglove).")] = None,
    threshold: Annotated[Optional[float], typer.Option("--threshold", help="Override the model's threshold.")] = None,
) -> None:
    """Detect people in every scan; one CSV row per detection, stamped with its scan's header stamp."""
    from pomona.io.reader import open_recording
    from pomona.people.detector import PersonDetector
    from pomona.people.io_csv import write_detections_csv
    from pomona.tracking.run import only_scan_topic

    det = PersonDetector(model, threshold)
    rows, per_scan = [], []
    with open_recording(input) as rec:
        topic = scan_topic or only_scan_topic(rec, input)
        n = 0
        for scan in rec.scans(topic):
            found = det.detect(scan)
            rows += found
            per_scan.append((scan, found))
            n += 1
    write_detections_csv(rows, out)
    if mcap_out is not None:
        _write_detection_bag(mcap_out, per_scan)
    typer.echo(f"wrote {out}: {len(rows)} detections in {n} scans of {topic}")


def _write_detection_bag(path: Path, per_scan) -> None:
    import numpy as np

    from pomona.io import to_ros
    from pomona.io.typestore import get_typestore
    from pomona.io.writer import BagWriter
    from pomona.types import Pose3D

    types = get_typestore().types
    with BagWriter(path, overwrite=True) as bag:
        bag.add_topic("/scan", "sensor_msgs/msg/LaserScan")
        bag.add_topic("/people/detections", "geometry_msgs/msg/PoseArray")
        for scan, found in per_scan:
            stamp = max(int(scan.stamp_ns), 0)
            bag.write("/scan", stamp, to_ros.laserscan_msg(scan))
            poses = [to_ros.pose_msg(Pose3D(np.array([d.x, d.y, 0.0]))) for d in found]
            bag.write("/people/detections", stamp,
                      types["geometry_msgs/msg/PoseArray"](header=to_ros.header_msg(stamp, scan.frame_id), poses=poses))


@app.command()
@clean_errors
def track(
    input: Annotated[Path, typer.Argument(help="A recording with LaserScans.")],
    model: Annotated[str, typer.Option("--model", "-m", help="Model file, or a shipped model: torso, legs (legs are paired into people).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Tracks CSV: stamp_ns,track_id,x,y (confirmed tracks, scan frame).")],
    scan_topic: Annotated[Optional[str], typer.Option("--scan-topic")] = None,
    odom_topic: Annotated[Optional[str], typer.Option("--odom-topic", help="nav_msgs/Odometry: track in its frame (moving robot).")] = None,
    fixed_frame: Annotated[Optional[str], typer.Option("--fixed-frame", help="Track in this TF frame (e.g. odom) using the recording's /tf.")] = None,
    counts_out: Annotated[Optional[Path], typer.Option("--counts-out", help="Counts CSV per scan (present, unique, zone and line events).")] = None,
    mcap_out: Annotated[Optional[Path], typer.Option("--mcap-out", help="MCAP with the scan, detections, tracks and markers (Foxglove).")] = None,
    extended: Annotated[bool, typer.Option("--extended", help="Add vx,vy,status,x_fixed,y_fixed columns to the tracks CSV.")] = False,
    config: Annotated[Optional[Path], typer.Option("--config", help="YAML of PeopleTrackerConfig (tracker.*, pair_legs, zone, line).")] = None,
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="e.g. --set tracker.max_coast_s=1 --set 'line=[[0,-2],[0,2]]'")] = None,
    threshold: Annotated[Optional[float], typer.Option("--threshold", help="Override the model's detection threshold.")] = None,
) -> None:
    """Detect and track people in every scan; confirmed tracks per scan, counts, and an MCAP for Foxglove."""
    from pomona.tracking.outputs import TrackOutputs
    from pomona.tracking.pipeline import PeopleTracker, load_tracker_config
    from pomona.tracking.run import track_recording

    tracker = PeopleTracker(model, load_tracker_config(config, overrides), threshold)
    with TrackOutputs(out, counts_out, mcap_out, extended) as outputs:
        summary = track_recording(input, tracker, outputs.write, scan_topic=scan_topic, odom_topic=odom_topic,
                                  fixed_frame=fixed_frame)
    c = summary["counts"]
    typer.echo(f"wrote {out}: {outputs.rows} track rows from {summary['scans']} scans of {summary['topic']} "
               f"({summary['frame']}); people now {c['present']}, unique {c['unique']}"
               + (f"; {summary['no_pose']} scans without a pose were skipped" if summary["no_pose"] else ""))


@app.command()
@clean_errors
def view(
    input: Annotated[Path, typer.Argument(help="A recording with LaserScans.")],
    model: Annotated[str, typer.Option("--model", "-m", help="Model file, or a shipped model: torso, legs.")],
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="view.gif, view.mp4, or a still .png of the last frame.")] = None,
    scan_topic: Annotated[Optional[str], typer.Option("--scan-topic")] = None,
    odom_topic: Annotated[Optional[str], typer.Option("--odom-topic", help="nav_msgs/Odometry: track in its frame (moving robot).")] = None,
    fixed_frame: Annotated[Optional[str], typer.Option("--fixed-frame", help="Track in this TF frame (e.g. odom).")] = None,
    fps: Annotated[float, typer.Option("--fps", min=0.1)] = 10.0,
    every: Annotated[int, typer.Option("--every", min=1, help="Draw every k-th scan (all are tracked).")] = 1,
    max_frames: Annotated[Optional[int], typer.Option("--max-frames", min=1)] = None,
    live: Annotated[bool, typer.Option("--live", help="Show a window (needs a display).")] = False,
    config: Annotated[Optional[Path], typer.Option("--config", help="YAML of PeopleTrackerConfig.")] = None,
    overrides: Annotated[Optional[list[str]], typer.Option("--set")] = None,
) -> None:
    """Seed 002's display (§2.4.1, Fig. 26): the scan map, clusters coloured, people boxed with ids, present/total counts."""
    from pomona.tracking.pipeline import PeopleTracker, load_tracker_config
    from pomona.viz.trackview import view_recording

    tracker = PeopleTracker(model, load_tracker_config(config, overrides))
    s = view_recording(input, tracker, out, scan_topic=scan_topic, odom_topic=odom_topic, fixed_frame=fixed_frame,
                       fps=fps, every=every, max_frames=max_frames, live=live)
    c = s["counts"]
    typer.echo(f"{'wrote ' + str(s['out']) if s['out'] else 'showed'} {s['frames']} frames ({s['fps']} frames/s) "
               f"from {s['scans']} scans of {s['topic']}; people now {c['present']}, total {c['unique']}")


@app.command()
@clean_errors
def importance(
    datasets: Annotated[list[Path], typer.Argument(help="Dataset files (.csv or .parquet, same settings).")],
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="CSV: rank,feature,mdi,permutation_auc_drop,permutation_std.")] = None,
    features: Annotated[Optional[str], typer.Option("--features", help="Subset of the dataset's features (default: all).")] = None,
    trees: TreesOpt = 20, seed: SeedOpt = 0, class_weight: WeightOpt = "balanced", gate: GateOpt = "none",
    unlabelled_negative: UnlabelledOpt = False,
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Permutation shuffles per feature.")] = 5,
) -> None:
    """Seed 002 Table 1: random-forest feature importance (MDI) beside permutation importance on held-out rows."""
    from pomona.people.features import resolve_feature_names
    from pomona.people.importance import feature_importance, write_importance_csv

    data, _, _ = _load_datasets(datasets)
    names = resolve_feature_names(features) if features else data.feature_names
    params = _params("forest", trees, 0.05, 0.5, 1.0, 1500, None, seed, class_weight, gate, False, unlabelled_negative)
    rows = feature_importance(data, names, params, repeats)
    typer.echo(f"{'rank':>4s}  {'feature':28s} {'MDI':>7s} {'perm. AUC drop':>15s}")
    for k, r in enumerate(rows, 1):
        typer.echo(f"{k:4d}  {r.feature:28s} {r.mdi:7.4f} {r.permutation:9.4f} ± {r.permutation_std:.4f}")
    if out is not None:
        write_importance_csv(rows, out)
        typer.echo(f"→ {out}")
