"""Seed 001 Table 3's ReID protocol in simulation (seed 001 §3.2.2): a regression floor and the HueSat twin limit.

``benchmarks/bench_reid.py`` runs the nine groups; here one small group (3 people,
main road, medium light, seed 0, 10 trials) must stay above a floor set a little
below what it measures (norfair-style), and identical-outfit twins must be shown
for what they are to the colour embedder: near-duplicates.
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.bench_reid import embed_gallery, group_walkers, render_env, run_group, twin_map
from pomona.follow.rgbd.embed import HueSatEmbedder
from pomona.follow.rgbd.gallery import Gallery
from pomona.follow.rgbd.reid import ReidConfig


def _render(*args, **kw):
    try:
        return render_env(*args, **kw)
    except Exception as exc:  # pragma: no cover - machines without OSMesa/EGL
        if "rendering is unavailable" in str(exc):
            pytest.skip(str(exc))
        raise


def test_similar_pairs_and_their_twins():
    assert group_walkers(3, False) == []
    assert group_walkers(5, True, 0.0) == [{}, {"clothes_like": 0, "clothes_jitter": 0.0}, {},
                                           {"clothes_like": 2, "clothes_jitter": 0.0}, {}]
    assert twin_map(7, True) == {1: 0, 0: 1, 3: 2, 2: 3, 5: 4, 4: 5}  # person 6 has no twin
    assert twin_map(7, False) == {}


def test_three_people_main_road_accuracy_floor():
    """Measured (seed 0, 2 layouts, 10 trials): 10/10 right; true margins (own − best other cosine) 0.486–0.852,
    median 0.50. Floors: 9/10, median 0.40, min 0.30."""
    emb = HueSatEmbedder()
    galleries, scenes = _render("main_road", 0, [3], 2, False, 0.04)
    assert sorted(galleries) == [0, 1, 2] and all(len(v) == 4 for v in galleries.values())
    assert len(scenes[3]) == 2 and all(len(s.people) == 3 for s in scenes[3])
    times: list[float] = []
    views = embed_gallery(galleries, emb, times)
    assert len(times) == 12
    timing = {"embed": []}
    r = run_group("main_road", 3, 0, views, scenes[3], emb, 10, False, timing)
    assert len(r.trials) == 10 and [t.layout for t in r.trials] == [0, 1] * 5
    assert r.appearances == 6 and r.skipped == 0 and len(timing["embed"]) == len(timing["identify_3"]) == 10
    assert r.successes >= 9
    tm = np.array([t.true_margin for t in r.trials])
    assert np.median(tm) >= 0.40 and tm.min() >= 0.30
    for t in r.trials:  # the rank-1 margin is the true margin when right
        if t.ok:
            assert t.margin == pytest.approx(t.true_margin, abs=1e-6)


def test_identical_outfit_twins_are_not_separable_by_colour():
    """Person 1 dressed exactly as person 0 (clothes_like, jitter 0; own skin and body). Measured (seed 0): twins'
    gallery views 0.981 alike, the stranger's ≤ 0.17; in the scene each twin is 0.98 like the other's views and
    beats them by ≤ 0.017 — below the verifier's 0.05 margin, so HueSat cannot confirm which twin it sees (the
    seed's network is needed for that); the stranger wins by > 0.8."""
    emb = HueSatEmbedder()
    galleries, scenes = _render("main_road", 0, [3], 1, True, 0.0)
    gal = Gallery.for_embedder(emb)
    for pid, es in embed_gallery(galleries, emb, []).items():
        for e in es:
            gal.add(str(pid), e)
    ids, m = gal.pairwise()
    assert ids == ["0", "1", "2"]
    assert m[0, 1] > 0.95 and max(m[0, 2], m[1, 2]) < 0.8
    view = scenes[3][0]
    sims = {}
    for p in view.people:
        assert p.visible_fraction > 0.9
        sims[p.id] = gal.person_similarities(emb.embed(view.rgb, view.depth, p.visible_box))
    margin = ReidConfig().margin
    for me, twin in ((0, 1), (1, 0)):
        assert sims[me][str(twin)] > 0.95
        assert abs(sims[me][str(me)] - sims[me][str(twin)]) < margin
    stranger = sims[2]
    assert stranger["2"] - max(stranger["0"], stranger["1"]) > 0.3
