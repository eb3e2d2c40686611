"""Seed 001 Table 3 in simulation: ReID accuracy by group size and light (seed 001 §3.2.2, Experiment II).

The seed's protocol: "static scenarios with varying numbers of personnel and
environmental conditions, comprising a total of nine test groups. Before each
experiment, images of each participant are collected from four different
angles, and the extracted features are stored in a database. For each group, 20
ReID trials are conducted, with the candidate target randomly selected from the
participants present. A trial is considered successful if the candidate
correctly matches the corresponding ID in the database." Groups: 3, 5, 7 people
on the main road (medium light), between tree rows (low) and on a lawn (high);
the seed's accuracy is :data:`SEED_TABLE3`.

Here, per seed and environment (:data:`pomona.sim.reid_scene.TABLE3`):

* **participants**: a pool of ``max(--groups)`` people drawn from the seed (the
  world seed fixes bodies and clothing, per walker index, so person ``i`` is the
  same person in every group and every environment of one seed: groups of 3 and
  5 are subsets of the 7, as one crew would be; the environments are then a
  paired comparison). Clothing comes from the simulator's work-clothes palette;
  ``--similar`` dresses pairs alike (person 1 like 0, 3 like 2, 5 like 4, via
  ``clothes_like`` with ``--jitter`` per colour channel, seed 001 §3.2.4
  "visually similar" distractors);
* **database**: each participant alone at 2.5 m facing 0°, 90°, 180°, 270°
  (:meth:`ReidStage.gallery`), each view's true visible box embedded; the
  gallery of a group holds its ``n`` participants' four views;
* **test scenes**: ``--layouts`` scenes per group, each a new draw of places
  (2–5 m ahead, spread over the view) and facings (uniform) of the same people;
* **trials**: ``--trials`` per group; trial ``t`` uses layout ``t mod L`` and a
  participant drawn at random (seeded) among those with visible fraction ≥ 0.5
  (fewer are skipped as candidates; their count is printed); their true visible
  box is embedded and identified against the gallery (rank 1, the best view per
  person, :meth:`Gallery.identify`). Success: the predicted id is the person's.

Reported: accuracy per group (pooled over seeds, and per seed), the share of
trials both right and with a rank-1 margin of at least the verifier's
``ReidConfig.margin`` (0.05: what :class:`ReidVerifier` would confirm rather than
declare uncertain), the rank-1 margin (best minus runner-up cosine) and the true margin (the person's
similarity minus the best other participant's: negative on a failure), twin
confusions with ``--similar``, and the wall time per embedding (median, crops of
the 640×480 scene views) and per gallery identify. Rendering is not timed.

    MUJOCO_GL=osmesa .venv/bin/python benchmarks/bench_reid.py [--seeds 0 1 2] [--similar] [--json out.json]

The default embedder is :class:`HueSatEmbedder` (colour only, no weights);
``--onnx MODEL`` runs a user's ReID network (:class:`OnnxEmbedder`) instead.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from pomona.follow.rgbd.gallery import Gallery
from pomona.follow.rgbd.reid import ReidConfig
from pomona.sim.reid_scene import TABLE3, ReidStage, ReidView, reid_scenario

#: Seed 001 Table 3: ReID accuracy (%) by environment and number of people.
SEED_TABLE3 = {"main_road": {3: 100, 5: 100, 7: 95}, "between_rows": {3: 100, 5: 80, 7: 75},
               "lawn": {3: 100, 5: 95, 7: 90}}
ENV_NAMES = {"main_road": "Orchard main road (medium)", "between_rows": "Between tree rows (low)",
             "lawn": "Lawn area (high)"}
MIN_VISIBLE = 0.5  # a candidate must show at least half of itself
VERIFY_MARGIN = ReidConfig().margin  # the verifier confirms a match only when it beats the runner-up by this


@dataclass
class Trial:
    """One ReID trial: the candidate, the layout, what the gallery said."""

    layout: int
    person: int
    predicted: int
    similarity: float
    margin: float  # rank 1 minus rank 2 (Match.margin)
    true_margin: float  # the person's similarity minus the best other participant's
    visible_fraction: float

    @property
    def ok(self) -> bool:
        """The candidate matched its own id (seed 001 §3.2.2)."""
        return self.predicted == self.person


@dataclass
class GroupResult:
    """One (environment, group size, seed) test group of seed 001 Table 3."""

    env: str
    n: int
    seed: int
    trials: list[Trial] = field(default_factory=list)
    skipped: int = 0  # (layout, person) pairs below MIN_VISIBLE: never candidates
    appearances: int = 0  # layouts × people
    twins: dict[int, int] = field(default_factory=dict)

    @property
    def successes(self) -> int:
        """Trials whose candidate matched its own id."""
        return sum(t.ok for t in self.trials)

    @property
    def twin_confusions(self) -> int:
        """Failures that picked the candidate's look-alike (``--similar``)."""
        return sum(not t.ok and self.twins.get(t.person) == t.predicted for t in self.trials)


def group_walkers(n: int, similar: bool, jitter: float = 0.04) -> list[dict]:
    """Walker settings of ``n`` participants: none (palette draws), or pairs alike (1 like 0, 3 like 2, ...)."""
    if not similar:
        return []
    return [{"clothes_like": i - 1, "clothes_jitter": jitter} if i % 2 else {} for i in range(n)]


def twin_map(n: int, similar: bool) -> dict[int, int]:
    """Each participant's look-alike (both ways) under :func:`group_walkers`."""
    if not similar:
        return {}
    pairs = {i: i - 1 for i in range(1, n, 2)}
    return {**pairs, **{b: a for a, b in pairs.items()}}


def pool_seed(seed: int) -> int:
    """World seed of one seed's participants (bodies, clothing)."""
    return 7000 + int(seed)


def layout_seed(seed: int, n: int, k: int) -> int:
    """Scenario seed (places, facings) of layout ``k`` of the ``n``-person group of ``seed``."""
    return 100000 * int(seed) + 1000 * int(n) + int(k)


def _signature(stage: ReidStage) -> dict[int, tuple]:
    """Per walker id, its clothing and body (to check a person is the same in every stage)."""
    return {w.id: (w.clothing, repr(w.body)) for w in stage.world.walkers}


def render_env(env: str, seed: int, groups: list[int], layouts: int, similar: bool, jitter: float, camera=None
               ) -> tuple[dict[int, list[ReidView]], dict[int, list[ReidView]]]:
    """The four gallery views of every participant of the pool and ``layouts`` test scenes per group size."""
    from pomona.errors import ConfigError

    background, lighting = TABLE3[env]
    pool = max(groups)
    galleries: dict[int, list[ReidView]] = {}
    scenes: dict[int, list[ReidView]] = {}
    signatures: list[dict[int, tuple]] = []
    for n in sorted(set(groups), reverse=True):  # the pool's group first: its first stage shoots the database
        scenes[n] = []
        for k in range(layouts):
            scn = reid_scenario(n, lighting=lighting, background=background, seed=layout_seed(seed, n, k),
                                walkers=group_walkers(n, similar, jitter), camera=camera)
            with ReidStage(scn, seed=pool_seed(seed)) as st:
                if not galleries:
                    galleries = {pid: st.gallery(pid) for pid in st.ids}
                signatures.append(_signature(st))
                scenes[n].append(st.scene())
    ref = signatures[0]
    for sig in signatures[1:]:
        if any(sig[i] != ref[i] for i in sig):
            raise ConfigError("a participant's body or clothing differs between group stages (world seeding changed?)")
    assert len(galleries) == pool
    return galleries, scenes


def embed_gallery(galleries: dict[int, list[ReidView]], embedder, times: list[float]) -> dict[int, list[np.ndarray]]:
    """Each participant's four view embeddings (their true visible box in each gallery view)."""
    out = {}
    for pid, views in galleries.items():
        out[pid] = []
        for v in views:
            t0 = time.perf_counter()
            out[pid].append(embedder.embed(v.rgb, v.depth, v.truth(pid).visible_box))
            times.append(time.perf_counter() - t0)
    return out


def run_group(env: str, n: int, seed: int, views: dict[int, list[np.ndarray]], scenes: list[ReidView], embedder,
              trials: int, similar: bool, timing: dict[str, list[float]]) -> GroupResult:
    """Seed 001 Table 3, one test group: ``trials`` rank-1 identifications of random visible participants."""
    res = GroupResult(env, n, seed, twins=twin_map(n, similar))
    gallery = Gallery.for_embedder(embedder)
    for pid in range(n):
        for e in views[pid]:
            gallery.add(str(pid), e)
    pools = []
    for scene in scenes:
        cands = [p for p in scene.people if p.id < n and p.visible_box is not None]
        ok = [p for p in cands if p.visible_fraction >= MIN_VISIBLE]
        res.appearances += n
        res.skipped += n - len(ok)
        pools.append(ok)
    rng = np.random.default_rng([int(seed), int(n), list(TABLE3).index(env), 0x7AB3])
    for t in range(trials):
        k = t % len(scenes)
        if not pools[k]:
            continue
        p = pools[k][int(rng.integers(len(pools[k])))]
        t0 = time.perf_counter()
        e = embedder.embed(scenes[k].rgb, scenes[k].depth, p.visible_box)
        t1 = time.perf_counter()
        m = gallery.identify(e)
        t2 = time.perf_counter()
        timing["embed"].append(t1 - t0)
        timing.setdefault(f"identify_{n}", []).append(t2 - t1)
        sims = gallery.person_similarities(e)
        own = sims[str(p.id)]
        other = max((s for q, s in sims.items() if q != str(p.id)), default=-1.0)
        res.trials.append(Trial(k, p.id, int(m.person), m.similarity, m.margin, own - other, p.visible_fraction))
    return res


def summarise(results: list[GroupResult], groups: list[int]) -> list[dict]:
    """Per (environment, group size): pooled accuracy, per-seed accuracy, margins, skips, twin confusions."""
    rows = []
    for env in TABLE3:
        for n in groups:
            rs = [r for r in results if r.env == env and r.n == n]
            tr = [t for r in rs for t in r.trials]
            if not tr:
                continue
            rows.append({
                "env": env, "n": n, "seed_accuracy": SEED_TABLE3[env].get(n),
                "accuracy": 100.0 * sum(t.ok for t in tr) / len(tr), "trials": len(tr),
                "per_seed": [round(100.0 * r.successes / max(len(r.trials), 1)) for r in rs],
                "confident": 100.0 * sum(t.ok and t.margin >= VERIFY_MARGIN for t in tr) / len(tr),
                "margin_median": float(np.median([t.margin for t in tr])),
                "true_margin_median": float(np.median([t.true_margin for t in tr])),
                "true_margin_min": float(np.min([t.true_margin for t in tr])),
                "skipped": sum(r.skipped for r in rs), "appearances": sum(r.appearances for r in rs),
                "twin_confusions": sum(r.twin_confusions for r in rs), "failures": sum(not t.ok for t in tr),
            })
    return rows


def print_table(rows: list[dict], title: str) -> None:
    """Seed 001 Table 3's layout (experiment, environment, persons, accuracy) with our figures beside the seed's."""
    print(f"\n{title}\n")
    print(f"| Exp | Environment | Persons | Seed 001 | Sim (pooled) | per seed | right, margin ≥ {VERIFY_MARGIN:g} "
          "| median margin | median / min true margin | skipped (vis < 0.5) | twin confusions |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    last = None
    for i, r in enumerate(rows, 1):
        env = ENV_NAMES[r["env"]] if r["env"] != last else ""
        last = r["env"]
        seed_acc = "—" if r["seed_accuracy"] is None else f"{r['seed_accuracy']}%"
        print(f"| {i} | {env} | {r['n']} | {seed_acc} | {r['accuracy']:.1f}% ({r['trials']}) "
              f"| {'/'.join(map(str, r['per_seed']))} | {r['confident']:.0f}% | {r['margin_median']:.3f} "
              f"| {r['true_margin_median']:.3f} / {r['true_margin_min']:.3f} | {r['skipped']}/{r['appearances']} "
              f"| {r['twin_confusions']}/{r['failures']} |")
    ours = np.mean([r["accuracy"] for r in rows])
    seed = [r["seed_accuracy"] for r in rows if r["seed_accuracy"] is not None]
    print(f"\nmean over groups: sim {ours:.1f}%" + (f", seed 001 {np.mean(seed):.1f}%" if seed else ""))


def make_embedder(args):
    """HueSat (default) or the user's ONNX ReID network."""
    if args.onnx:
        from pomona.follow.rgbd.embed import OnnxEmbedder

        return OnnxEmbedder(args.onnx, threads=args.threads)
    from pomona.follow.rgbd.embed import HueSatEmbedder

    return HueSatEmbedder()


def main(argv: list[str] | None = None) -> int:
    """Run the nine (or fewer) test groups per seed and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="participant pools / layouts (default 0 1 2)")
    ap.add_argument("--trials", type=int, default=20, help="ReID trials per group (seed 001: 20)")
    ap.add_argument("--groups", type=int, nargs="+", default=[3, 5, 7], help="group sizes (seed 001: 3 5 7)")
    ap.add_argument("--envs", nargs="+", default=list(TABLE3), choices=list(TABLE3))
    ap.add_argument("--layouts", type=int, default=4, help="test scenes per group (places and facings redrawn)")
    ap.add_argument("--similar", action="store_true", help="pairs of participants in similar outfits (clothes_like)")
    ap.add_argument("--jitter", type=float, default=0.04, help="--similar: colour difference per channel (0–1)")
    ap.add_argument("--onnx", default=None, help="a ReID network (ONNX) instead of the HueSat colour embedder")
    ap.add_argument("--threads", type=int, default=1, help="OpenCV / onnxruntime threads (default 1)")
    ap.add_argument("--json", default=None, help="write every trial and the summary here")
    args = ap.parse_args(argv)
    if min(args.groups) < 2 or args.trials < 1 or args.layouts < 1:
        ap.error("groups need at least 2 people, and trials and layouts must be positive")
    try:
        import cv2

        cv2.setNumThreads(args.threads)
    except ImportError:
        pass
    print("command: MUJOCO_GL=" + os.environ.get("MUJOCO_GL", "") + " " + " ".join([sys.executable, *sys.argv]))
    embedder = make_embedder(args)
    timing: dict[str, list[float]] = {"embed": [], "embed_gallery": []}
    results: list[GroupResult] = []
    t_start = time.perf_counter()
    render_s = 0.0
    for seed in args.seeds:
        for env in args.envs:
            t0 = time.perf_counter()
            galleries, scenes = render_env(env, seed, args.groups, args.layouts, args.similar, args.jitter)
            render_s += time.perf_counter() - t0
            views = embed_gallery(galleries, embedder, timing["embed_gallery"])
            for n in args.groups:
                results.append(run_group(env, n, seed, views, scenes[n], embedder, args.trials, args.similar, timing))
    wall = time.perf_counter() - t_start
    rows = summarise(results, args.groups)
    clothing = (f"similar pairs (clothes_like, jitter {args.jitter})" if args.similar else "default palette")
    print_table(rows, f"Seed 001 Table 3 protocol, {embedder.describe()['name']} embedder, {clothing}: "
                      f"seeds {args.seeds}, {args.trials} trials per group and seed, {args.layouts} layouts per group")
    ms = lambda xs: 1e3 * float(np.median(xs))  # noqa: E731
    print(f"\nembed (scene crops, 640×480): median {ms(timing['embed']):.2f} ms over {len(timing['embed'])}; "
          f"gallery views: median {ms(timing['embed_gallery']):.2f} ms over {len(timing['embed_gallery'])}")
    for n in args.groups:
        key = f"identify_{n}"
        if key in timing:
            print(f"identify against {n} people × 4 views: median {1e6 * float(np.median(timing[key])):.1f} µs")
    print(f"wall {wall:.1f} s (rendering {render_s:.1f} s)")
    if args.json:
        out = {"args": vars(args), "embedder": embedder.describe(), "summary": rows,
               "timing_ms": {k: 1e3 * float(np.median(v)) for k, v in timing.items() if v},
               "groups": [{**{k: v for k, v in asdict(r).items() if k != "trials"},
                           "trials": [asdict(t) for t in r.trials]} for r in results]}
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=str)
    return 0


if __name__ == "__main__":
    sys.exit(main())
