"""The two models Pomona ships, rebuilt reproducibly by ``make models``.

* ``torso`` — seed 000's set-up in the simulator: ``citrus-following`` (RPLIDAR S2
  at 1.1 m), seed 000's preprocessing and δ = 0.20 m, labels from the beam truth,
  a 20-tree forest (seed 002's size) on all twenty features. Four plain runs
  (seeds 1–4) and eight runs (seeds 5–12) of the same orchard with thirty extra
  tree trunks each (:func:`trunk_scenario`: cylinders 0.15–1.2 m across, 3 m tall,
  along both edges of the lane): the citrus trunks of ``citrus-following`` end at
  0.35–0.5 m, below the lidar, so without them the model never sees a trunk at
  1.1 m and fires about once per scan on real ones (``benchmarks/bench_trees.py``).
  Four more runs with trunks (seeds 13–16) keep the robot 1.2, 3, 4 and 5.5 m behind the worker:
  with the worker only ever 2 m away, the model missed a worker walking away at
  3–5 m (score ≈ 0), which a following robot sees whenever it starts or stops.
* ``legs`` — the real leg_tracker bags (``../shared/data/real/leg_tracker``): the
  six ``positive_*_extracted`` bags labelled by ``/leg_cluster_positions`` (0.15 m)
  and ``negative_2.bag``'s three lasers as negatives, trained with the legs recipe
  of :mod:`pomona.people.recipes` (δ = 0.13 m, the full field of view, the leg gate,
  22 features, unweighted 100-tree forests with a temporal second stage, best-F1
  threshold); its metadata says ``target: legs``, so trackers pair its detections.

Run: ``python -m pomona.people.shipped --out src/pomona/models [--real-data DIR] [--only torso|legs] [--jobs N]``.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from pomona.people.config import StageConfig
from pomona.people.dataset import SegmentDataset, dataset_from_truth
from pomona.people.features import resolve_feature_names
from pomona.people.model import PersonModel
from pomona.people.train import TrainParams, train_model

SHIPPED_DIR = Path(__file__).resolve().parents[1] / "models"
TORSO_SEEDS = (1, 2, 3, 4)
TRUNK_SEEDS = tuple(range(5, 13))
TRUNKS_PER_RUN = 30
TRUNK_DIAMETER = (0.15, 1.2)  # m; real eucalyptus trunks in ../shared/data/real/rsise_trees are ≈ 0.4–1 m
RANGE_SEEDS = {13: 1.2, 14: 3.0, 15: 4.0, 16: 5.5}  # seed → follow distance (m): the worker at other ranges than 2 m


def trunk_scenario(seed: int, n: int = TRUNKS_PER_RUN, diameter: tuple[float, float] = TRUNK_DIAMETER,
                   overrides: tuple[str, ...] = ()):
    """``citrus-following`` with ``n`` extra tree trunks laid out by ``seed`` (negatives at lidar height).

    Each trunk is a 3 m cylinder of uniform random diameter, its near face 1.15–2.15 m
    from the lane's centre line on either side (the worker walks within ±0.9 m), at
    x = 3–40 m, kept clear of the walker who crosses the lane at x = 19.3 m, of the
    scenario's own clutter and of the other trunks.
    """
    import numpy as np

    from pomona.sim.scenario import ClutterItem, Scenario, load_scenario

    scn = load_scenario("citrus-following", list(overrides))
    rng = np.random.default_rng(10_000 + seed)
    items: list[ClutterItem] = []
    for _ in range(100 * n):
        if len(items) == n:
            break
        x, d, side = float(rng.uniform(3.0, 40.0)), float(rng.uniform(*diameter)), float(rng.choice([-1.0, 1.0]))
        y = side * (1.15 + d / 2 + float(rng.uniform(0.0, 1.0)))
        if abs(x - 19.3) < 1.0 + d / 2:
            continue
        if any(abs(x - c.x) < 1.0 and np.sign(c.y) == side for c in scn.clutter):
            continue
        if any(np.hypot(x - t.x, y - t.y) < (d + t.size[0]) / 2 + 0.3 for t in items):
            continue
        items.append(ClutterItem(kind="cylinder", x=round(x, 3), y=round(y, 3), size=(round(d, 3), round(d, 3), 3.0)))
    data = scn.model_dump()
    data.update(name="citrus-following-trunks", clutter=[c.model_dump() for c in scn.clutter + items])
    return Scenario.model_validate(data)


def _run_dataset(job: tuple) -> SegmentDataset:
    """One training run of :func:`build_torso`: simulate it to a temporary bag and label its segments by truth."""
    from pomona.sim.recorder import simulate

    scn, seed, duration = job
    names, cfg = resolve_feature_names("all"), StageConfig()
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / f"{scn.name}{seed}.mcap"
        simulate(scn, seed, bag, duration=duration)
        return dataset_from_truth(bag, names, preprocess_cfg=cfg.preprocess, segment_cfg=cfg.segment)


def build_torso(out: Path, duration: float = 20.0, jobs: int = 1) -> PersonModel:
    """Simulate (plain runs and runs with extra trunks), label by truth, train and save the ``torso`` model.

    ``jobs`` > 1 simulates the runs in that many processes; the datasets are joined in run order, so the
    model's bytes do not depend on it (tested)."""
    from pomona.sim.scenario import load_scenario

    names = resolve_feature_names("all")
    cfg = StageConfig()
    runs = [(load_scenario("citrus-following"), seed) for seed in TORSO_SEEDS]
    runs += [(trunk_scenario(seed), seed) for seed in TRUNK_SEEDS]
    runs += [(trunk_scenario(seed, overrides=(f"robot.follow_distance={d}",)), seed)
             for seed, d in RANGE_SEEDS.items()]
    job_list = [(scn, seed, duration) for scn, seed in runs]
    if jobs > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(min(jobs, len(job_list)), mp_context=mp.get_context("spawn")) as pool:
            parts = list(pool.map(_run_dataset, job_list))
    else:
        parts = [_run_dataset(job) for job in job_list]
    data = SegmentDataset.concat(parts)
    source = (f"pomona sim citrus-following seeds {TORSO_SEEDS}, citrus-following + {TRUNKS_PER_RUN} trunks "
              f"({TRUNK_DIAMETER[0]:g}–{TRUNK_DIAMETER[1]:g} m) seeds {TRUNK_SEEDS}, the same with the robot "
              f"{', '.join(f'{d:g}' for d in RANGE_SEEDS.values())} m behind the worker seeds "
              f"{tuple(RANGE_SEEDS)}, {duration:g} s each")
    model = train_model(data, names, TrainParams(classifier="forest", trees=20), cfg.preprocess, cfg.segment,
                        metadata={"name": "torso", "source": source, "sensor": "rplidar_s2 at 1.1 m"})
    model.sensor = {"profile": "rplidar_s2", "height_m": 1.1}
    model.save(out)
    return model


def build_legs(out: Path, real: Path) -> PersonModel:
    """Label the leg_tracker bags and train the ``legs`` model with :mod:`pomona.people.recipes`' legs recipe."""
    from pomona.people.recipes import legs_dataset, legs_features, legs_params, legs_stages

    data = legs_dataset(real / "leg_tracker")
    pre, seg = legs_stages()
    model = train_model(data, legs_features(), legs_params(), pre, seg,
                        metadata={"name": "legs", "target": "legs",
                                  "source": "leg_tracker bags (Angus Leigh, BSD-3-Clause): "
                                  "positive_{1,2,3,4,6,7}_extracted + negative_2", "sensor": "2D laser at leg height",
                                  "recipe": "pomona.people.recipes.legs_params"})
    model.save(out)
    return model


def main() -> None:
    """Build both models into ``--out``."""
    ap = argparse.ArgumentParser(description="Rebuild Pomona's shipped person models.")
    ap.add_argument("--out", type=Path, default=SHIPPED_DIR)
    ap.add_argument("--real-data", type=Path, default=Path(__file__).resolve().parents[3].parent / "shared" / "data" / "real")
    ap.add_argument("--only", choices=("torso", "legs"), help="build one of the two")
    ap.add_argument("--jobs", type=int, default=1, help="simulate the torso runs in this many processes")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name, fn in (("torso", lambda p: build_torso(p, jobs=args.jobs)), ("legs", lambda p: build_legs(p, args.real_data))):
        if args.only and name != args.only:
            continue
        m = fn(args.out / f"{name}.npz")
        print(f"{args.out / f'{name}.npz'}: {m.kind} on {len(m.feature_names)} features, "
              f"{m.metadata['segments']} segments ({m.metadata['positives']} positive)")


if __name__ == "__main__":
    main()
