"""``pomona trunks …``: tree trunks along trellised orchard rows (seed 003)."""

from __future__ import annotations

from pathlib import Path
from enum import Enum
from typing import Annotated, Optional

import typer

from pomona.cli.common import clean_errors

app = typer.Typer(help="Tree trunks along orchard rows from a side-scanning lidar (seed 003).", no_args_is_help=True)

# --- the tree inventory (seed 003 §5.1), `pomona trunks inventory …` -------------------------------------------
inventory_app = typer.Typer(help="Tree inventory: surveys matched to stable tree ids, SQLite or a database URL "
                                 "(seed 003 §5.1).", no_args_is_help=True)
app.add_typer(inventory_app, name="inventory")
DEFAULT_DB = "inventory.db"  # in the current folder; = pomona.inventory.schema.DEFAULT_DB
_DB_HELP = "SQLite file (default ./inventory.db) or a SQLAlchemy URL, e.g. postgresql+psycopg://user@host/db."


class RowMatch(str, Enum):
    """How `inventory import` finds a survey row's inventory row (pomona.inventory.rowmatch)."""

    geometry = "geometry"
    number = "number"


@inventory_app.command("import")
@clean_errors
def inventory_import(
    csv_path: Annotated[Path, typer.Argument(metavar="CSV", help="Trunks as row,x,y (pomona trunks detect) or row,tree,x,y (pomona sim --truth-csv); extra columns attr_<name>.")],
    survey: Annotated[str, typer.Option("--survey", help="Name of this survey (unique in the inventory).")],
    db: Annotated[str, typer.Option("--db", help=_DB_HELP)] = DEFAULT_DB,
    block: Annotated[str, typer.Option("--block", help="Block the rows belong to.")] = "A",
    label: Annotated[str, typer.Option("--label", help="A date or season label, e.g. 2024-10 preharvest.")] = "",
    frame: Annotated[str, typer.Option("--frame", help="Frame of x, y (every survey of an inventory must share it).")] = "map",
    gate: Annotated[float, typer.Option("--gate", min=0.01, max=0.5, help="Match gate as a fraction of the row's tree spacing.")] = 0.3,
    spacing: Annotated[Optional[float], typer.Option("--spacing", min=0.01, help="Tree spacing along new rows, m (default: the median gap).")] = None,
    no_offset: Annotated[bool, typer.Option("--no-offset", help="Do not estimate a per-row along-row offset of the survey.")] = False,
    match_rows: Annotated[RowMatch, typer.Option("--match-rows", help="Match survey rows to inventory rows by their line (geometry) or by their number.")] = RowMatch.geometry,
    row_gate: Annotated[float, typer.Option("--row-gate", min=0.01, max=1.0, help="Row match gate as a fraction of the spacing between rows.")] = 0.5,
) -> None:
    """Import one survey: match its trunks to the trees by row and along-row position (one transaction)."""
    from pomona.inventory.matching import MatchConfig
    from pomona.inventory.store import Inventory
    from pomona.inventory.survey import read_survey_csv

    det = read_survey_csv(csv_path)
    cfg = MatchConfig(gate_fraction=gate, spacing_m=spacing, max_offset_fraction=0.0 if no_offset else 0.5,
                      match_rows=match_rows.value, row_gate_fraction=row_gate)
    with Inventory(db) as inv:
        res = inv.import_survey(det, survey, block=block, label=label, source=str(csv_path), frame=frame, config=cfg)
    s = res.survey
    shifted = {r: o for r, o in res.offsets.items() if abs(o) >= 0.005}
    typer.echo(f"{db}: survey {s.name!r} (id {s.id}, block {s.block}): {s.n_detections} detections in "
               f"{len(res.offsets)} row(s), {s.n_matched} matched, {s.n_new} new tree(s), {res.n_unseen} tree(s) not seen"
               + (("; along-row offsets (m): " + ", ".join(f"row {r} {o:+.3f}" for r, o in sorted(shifted.items())))
                  if shifted else ""))
    first = all(a.new for a in res.rows)
    moved = [a for a in res.rows if a.survey_row != a.row or (a.new and not first)]
    if moved:
        typer.echo(f"rows by {match_rows.value} (survey → inventory): "
                   + ", ".join(f"{a.survey_row}→{a.row}{' (new)' if a.new else ''}" for a in moved))


@inventory_app.command("list")
@clean_errors
def inventory_list(db: Annotated[str, typer.Option("--db", help=_DB_HELP)] = DEFAULT_DB) -> None:
    """Show the surveys and, per row, the trees and how many of them each survey saw."""
    from pomona.inventory.report import format_listing
    from pomona.inventory.store import Inventory

    with Inventory(db, create=False) as inv:
        typer.echo(format_listing(inv))


@inventory_app.command("export")
@clean_errors
def inventory_export(
    out: Annotated[Path, typer.Option("--out", "-o", help="trees.csv or trees.geojson (format by suffix).")],
    db: Annotated[str, typer.Option("--db", help=_DB_HELP)] = DEFAULT_DB,
    block: Annotated[Optional[str], typer.Option("--block", help="Only this block.")] = None,
) -> None:
    """Export the trees as CSV or a GeoJSON FeatureCollection of Points (coordinates as stored, metres)."""
    from pomona.inventory.export import export_trees
    from pomona.inventory.store import Inventory

    with Inventory(db, create=False) as inv:
        trees, frame = inv.trees(block), inv.frame()
    fmt = export_trees(trees, out, frame)
    typer.echo(f"wrote {out}: {len(trees)} trees ({fmt}, frame {frame or '-'})")


@app.command()
@clean_errors
def montecarlo(
    out: Annotated[Path, typer.Option("--out", "-o", help="PNG like seed 003 Fig. 17.")] = Path("fig17.png"),
    rates: Annotated[str, typer.Option("--rates", help="Comma-separated detection accuracies a (Fig. 17; errors split "
                                       "evenly into misses and false positives) or tpr:fpr pairs, e.g. 0.96,0.98:0.01.")] = "0.90,0.94,0.96,0.98,0.99",
    trees: Annotated[int, typer.Option("--trees", min=1, help="Trees along the row.")] = 100,
    trials: Annotated[int, typer.Option("--trials", min=1, help="Monte Carlo trials (rows counted) per rate.")] = 20000,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 0,
    tolerance: Annotated[int, typer.Option("--tolerance", min=0, help="Panel (b): within ± this many trees.")] = 1,
    exact: Annotated[bool, typer.Option("--exact", help="Exact probabilities (convolution) instead of the Monte Carlo.")] = False,
    json_out: Annotated[Optional[Path], typer.Option("--json", help="Also write the curves as JSON.")] = None,
) -> None:
    """Seed 003 §5.1 / Fig. 17: P(n-th tree identified exactly / within ±1) by sequential counting."""
    from pomona.inventory.montecarlo import Rates, exact_counting, plot_counting, simulate_counting

    parsed = [Rates.parse(t.strip()) for t in rates.split(",") if t.strip()]
    if not parsed:
        from pomona.errors import InputError

        raise InputError("--rates: give at least one rate")
    curves = (exact_counting(parsed, trees, tolerance) if exact
              else simulate_counting(parsed, trees, trials, seed, tolerance))
    plot_counting(curves, out)
    if json_out is not None:
        import json

        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(json.dumps(curves.as_dict()) + "\n", encoding="utf-8")
    at = sorted({n for n in (10, 30, 50, 100) if n <= trees} | {trees})
    typer.echo(f"{'rates':24s} " + " ".join(f"{'n=' + str(n) + ' exact':>11s} {'±' + str(tolerance):>5s}" for n in at))
    for k, r in enumerate(parsed):
        typer.echo(f"{r.name():24s} " + " ".join(f"{100 * curves.exact[k, n - 1]:10.1f}% {100 * curves.within[k, n - 1]:4.0f}%"
                                                for n in at))
    typer.echo(f"wrote {out}" + (f" and {json_out}" if json_out else "")
               + (" (exact)" if exact else f" ({trials} trials, seed {seed})"))


@app.command()
@clean_errors
def detect(
    input: Annotated[Path, typer.Argument(help="A recording (MCAP, ROS 2 bag, ROS 1 bag) with a vertical side-scanning LaserScan, poses and TF.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output CSV: one trunk per line, header row,x,y (m, fixed frame).")] = Path("trunks.csv"),
    scan_topic: Annotated[Optional[str], typer.Option("--scan-topic", help="LaserScan topic (default: the only one).")] = None,
    odom_topic: Annotated[Optional[str], typer.Option("--odom-topic", help="nav_msgs/Odometry topic of the vehicle (default: the only one, else TF).")] = None,
    pose_topic: Annotated[Optional[str], typer.Option("--pose-topic", help="geometry_msgs/PoseStamped (e.g. GPS/INS) or Odometry topic; overrides --odom-topic.")] = None,
    base_frame: Annotated[str, typer.Option("--base-frame", help="Vehicle body frame of PoseStamped/TF poses.")] = "base_link",
    trellis: Annotated[Optional[str], typer.Option("--trellis", help="V (segment the near face, §3.1.2) or I; same as --set trellis=…")] = None,
    config: Annotated[Optional[Path], typer.Option("--config", help="YAML of TrunkPipelineConfig.")] = None,
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="e.g. --set hough.min_votes_m=0.3 --set hsmm.mean_spacing_m=0.75")] = None,
    timing: Annotated[bool, typer.Option("--timing", help="Print the time of each stage.")] = False,
    pixel_model: Annotated[Optional[Path], typer.Option("--pixel-model", help="Trunk pixel classifier (.npz from `pomona trunks train-pixels`): fuse the image observation (§3.2.2, eq. 5); without it, lidar-only.")] = None,
) -> None:
    """Detect every trunk of the scanned rows (seed 003 §3; lidar + image with --pixel-model) and write them as CSV."""
    from pomona.config import load_config
    from pomona.trunks.pipeline import STAGES, TrunkPipelineConfig, detect_recording

    sets = list(overrides or []) + ([f"trellis={trellis}"] if trellis is not None else [])
    cfg = load_config(TrunkPipelineConfig, config, sets)
    result, rows = detect_recording(input, cfg, scan_topic=scan_topic, pose_topic=pose_topic, odom_topic=odom_topic,
                                    base_frame=base_frame, pixel_model=pixel_model)
    from pomona.trunks.csvout import write_trunks_csv

    write_trunks_csv(out, result.trunks)
    typer.echo(f"wrote {out}: {len(result.trunks)} trunks in {len(rows)} row pass(es), frame {result.frame}"
               + "".join(f"; row {i} skipped: {why}" for i, why in result.skipped)
               + (f"; image observation from {result.images_used} images" if result.image is not None else "; lidar-only"))
    if timing:
        total = sum(result.timings.values())
        typer.echo("stage times (s): " + ", ".join(f"{k} {result.timings.get(k, 0.0):.3f}" for k in STAGES)
                   + f"; total {total:.3f}")


@app.command("train-pixels")
@clean_errors
def train_pixels(
    recording: Annotated[Path, typer.Argument(help="A simulated recording (truth in /truth/world, a colour and a depth camera).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output model (.npz + JSON header, no pickle).")] = Path("pixels.npz"),
    trunks: Annotated[int, typer.Option("--trunks", help="Labelled trunks (seed 003 §4: 10 per block).")] = 10,
    views: Annotated[int, typer.Option("--views", help="Images labelled per trunk (its most central ones).")] = 3,
    lean_deg: Annotated[Optional[float], typer.Option("--lean-deg", help="V-trellis trunk lean (default: the recorded scenario's orchard.v_lean_deg on a V-trellis, else 0).")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Random seed of the trunk draw and the classifier.")] = 0,
) -> None:
    """Train the trunk pixel classifier of seed 003 §3.2.2 from a simulated run's true trunks."""
    from pomona.trunks.pixels import train_pixel_model, training_set

    if lean_deg is None:
        lean_deg = _scenario_lean(recording)
    X, y, meta = training_set(recording, n_trunks=trunks, views_per_trunk=views, lean_deg=lean_deg, seed=seed)
    model = train_pixel_model(X, y, seed=seed, metadata=meta)
    model.save(out)
    m = model.metadata
    typer.echo(f"wrote {out}: {len(m['trunks'])} trunks in {m['images']} images, {m['trunk_pixels']} trunk / "
               f"{m['background_pixels']} background pixels, training accuracy {m['train_accuracy']:.3f}")


def _scenario_lean(recording: Path) -> float:
    """The trunk lean of the recording's scenario (the simulator's v_lean_deg on a V-trellis), 0 otherwise."""
    from pomona.errors import PomonaError
    from pomona.trunks.recording import read_truth_geometry

    _, name = read_truth_geometry(recording)
    try:
        from pomona.sim.scenario import load_scenario

        orchard = load_scenario(name).orchard
    except PomonaError:
        return 0.0
    return float(orchard.v_lean_deg) if getattr(orchard, "trellis", "I") == "V" else 0.0


@app.command()
@clean_errors
def bench(
    dataset: Annotated[Path, typer.Argument(help="A folder of simulated recordings (*.mcap), or one recording.")],
    json_out: Annotated[Path, typer.Option("--json", help="Write the per-run and pooled results here.")] = Path("trunks_bench.json"),
    pixel_model: Annotated[Optional[Path], typer.Option("--pixel-model", help="One pixel model for every run.")] = None,
    models: Annotated[Optional[Path], typer.Option("--models", help="Folder of <scenario>.npz pixel models (trained on other seeds); a run uses its scenario's.")] = None,
    pose_topic: Annotated[str, typer.Option("--pose-topic", help="Poses for the cloud and the camera.")] = "/truth/pose",
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="TrunkPipelineConfig override, e.g. --set hough.min_votes_m=0.3")] = None,
) -> None:
    """Seed 003 Tables I–II on simulated runs: trees, count, TP (5 cm), accuracy, lidar-only vs lidar + image."""
    import json

    from pomona.errors import InputError
    from pomona.trunks.evaluate import bench_recording, bench_table, pool
    from pomona.trunks.recording import read_truth_geometry

    paths = sorted(dataset.glob("*.mcap")) if dataset.is_dir() else [dataset]
    if not paths:
        raise InputError("no *.mcap recordings in the dataset folder", path=dataset)
    runs = []
    for p in paths:
        model = pixel_model
        if model is None and models is not None:
            cand = models / f"{read_truth_geometry(p)[1]}.npz"
            model = cand if cand.is_file() else None
        runs.append(bench_recording(p, model, pose_topic=pose_topic, overrides=overrides or []))
    json_out.parent.mkdir(parents=True, exist_ok=True)
    json_out.write_text(json.dumps({"runs": runs, "pooled": pool(runs), "match_tolerance_m": 0.05,
                                    "pose_topic": pose_topic}, indent=2), encoding="utf-8")
    typer.echo(bench_table(runs))
    typer.echo(f"wrote {json_out}")


@app.command("learn-observations")
@clean_errors
def learn_observations(
    recordings: Annotated[list[Path], typer.Argument(metavar="RECORDING", help="Simulated recordings with true trunks (/truth/world) to learn from.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output model (.npz + JSON header, no pickle); use it with --set observations.model=PATH.")] = Path("obs.npz"),
    pixel_model: Annotated[Optional[Path], typer.Option("--pixel-model", help="Pixel model (.npz from `pomona trunks train-pixels`): also learn the image histograms (§3.2.2).")] = None,
    pose_topic: Annotated[str, typer.Option("--pose-topic", help="Poses for the cloud (the trunks are labelled where they put them).")] = "/truth/pose",
    bins: Annotated[int, typer.Option("--bins", min=1, help="Histogram bins above the bin of zero observations.")] = 12,
    smoothing: Annotated[float, typer.Option("--smoothing", min=1e-9, help="Laplace pseudo-counts per bin and state.")] = 1.0,
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="TrunkPipelineConfig override (trellis from the scenario name unless set).")] = None,
) -> None:
    """Learn the HSMM observation model from labelled rows (seed 003 §4.1, Fig. 15): histograms per true state."""
    from pomona.trunks.learned import learn_from_recordings

    model = learn_from_recordings(recordings, pixel_model=pixel_model, pose_topic=pose_topic, overrides=overrides or [],
                                  bins=bins, smoothing=smoothing)
    model.save(out)
    s = model.metadata["slices"]
    typer.echo(f"wrote {out}: learned from {len(recordings)} recording(s), {s['trunk']} trunk / {s['gap']} gap / "
               f"{s['row-end']} row-end slices; " + ("lidar and image histograms" if model.image is not None
                                                    else "lidar histograms only (no images)"))
