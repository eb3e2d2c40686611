"""Camera re-identification (seed 001 §2.2.3, §3.2.2): gallery and online verification through the Verifier protocol."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import ModelError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.embed import HueSatConfig, HueSatEmbedder
from pomona.follow.rgbd.gallery import Gallery, GalleryWarning
from pomona.follow.rgbd.reid import ReidConfig, ReidVerifier
from tests.follow.rgbd.onnx_models import BLUE, GREEN, RED, YELLOW, scene

E = np.eye(4, dtype=np.float32)


def unit(v):
    v = np.asarray(v, np.float32)
    return v / np.linalg.norm(v)


M_CLOSE = np.array([0.95, 0.0, np.sqrt(1 - 0.95 ** 2), 0.0], np.float32)  # cos 0.95 to the target e0
OTHER = (0.91 * M_CLOSE + np.sqrt(1 - 0.91 ** 2) * E[3]).astype(np.float32)  # cos 0.91 to M_CLOSE, 0.8645 to e0


def hand_verifier(cfg=None) -> ReidVerifier:
    """Target t: four views e0; other worker o: four views OTHER."""
    g = Gallery({"name": "hand"}, 4)
    for _ in range(4):
        g.add("t", E[0])
        g.add("o", OTHER)
    return ReidVerifier(cfg, gallery=g, target="t")


def test_gallery_mode_accepts_the_target_and_rejects_the_other_worker():
    v = hand_verifier()
    assert v.has_gallery and v.ready()
    verdict = v.verify([E[0], unit([1, 0.1, 0, 0])])
    assert verdict.accepted and verdict.distance == pytest.approx(1 - unit(E[0] + unit([1, 0.1, 0, 0]))[0], abs=1e-6)
    r = v.verify([OTHER])
    assert not r.accepted and r.distance == pytest.approx(1 - 0.91 * 0.95, abs=1e-6)


def test_margin_over_the_best_other_worker_and_factor_leniency():
    """cos to t 0.95 (distance 0.05 ≤ 0.1) but to o 0.91: margin 0.04 < 0.05 rejects; factor 1.5 needs only
    0.05 / 1.5 = 0.033 and accepts. cos to t 0.85, to o 0.735: distance 0.15 > 0.1 rejects; factor 2 allows 0.2."""
    v = hand_verifier()
    r = v.verify([M_CLOSE])
    assert not r.accepted and r.distance == pytest.approx(0.05, abs=1e-6)
    assert v.gallery.similarity(M_CLOSE, "o") == pytest.approx(0.91, abs=1e-6)
    assert v.verify([M_CLOSE], factor=1.5).accepted
    assert hand_verifier(ReidConfig(margin=0.03)).verify([M_CLOSE]).accepted
    far = np.array([0.85, -np.sqrt(1 - 0.85 ** 2), 0.0, 0.0])
    r = v.verify([far])
    assert not r.accepted and r.distance == pytest.approx(0.15, abs=1e-6)
    assert v.verify([far], factor=2.0).accepted
    assert hand_verifier(ReidConfig(min_similarity=0.8)).verify([far]).accepted
    m = v.identify([M_CLOSE])
    assert (m.person, m.runner_up) == ("t", "o") and m.margin == pytest.approx(0.04, abs=1e-6)


def test_the_candidates_samples_are_averaged_then_normalised():
    v = ReidVerifier(ReidConfig(min_history=1))
    v.learn(E[0])
    r = v.verify([E[0], E[1]])  # mean (e0 + e1)/√2: cosine 0.7071 to the learned e0
    assert r.distance == pytest.approx(1 - 1 / np.sqrt(2), abs=1e-6) and not r.accepted
    np.testing.assert_allclose(v.mean_embedding([E[0], 3 * E[1]]), unit([1, 1, 0, 0]), atol=1e-6)


def test_online_mode_is_not_ready_before_learning_and_compares_with_the_learned_views():
    v = ReidVerifier(ReidConfig(min_history=3, history=4))
    assert not v.has_gallery and not v.ready()
    assert not v.verify([E[0]]).accepted and v.verify([E[0]]).distance == float("inf")
    for k in range(3):
        v.learn(unit([1, 0.05 * k, 0, 0]))
    assert v.ready()
    assert v.verify([E[0]]).accepted and v.verify([E[0]]).distance == pytest.approx(0.0, abs=1e-6)
    assert not v.verify([E[2]]).accepted
    for _ in range(3):
        v.learn(E[3])  # the window keeps 4: one e0-like view is left
    assert v.learned.shape == (4, 4) and v.verify([E[0]]).accepted
    v.reset()
    assert not v.ready() and v.learned.shape == (0, 4)
    assert v.verify([], 1.0).distance == float("inf")


def test_a_gallery_with_one_view_warns_but_verifies():
    g = Gallery({"name": "hand"}, 4)
    g.add("solo", E[2])
    with pytest.warns(GalleryWarning, match="'solo' has 1 view"):
        v = ReidVerifier(gallery=g, target="solo")
    assert v.verify([E[2]]).accepted  # no other worker: the margin is over −1
    assert not v.verify([E[0]]).accepted
    assert v.identify([E[2]]).person == "solo" and v.identify([E[2]]).runner_up is None


def test_wrong_sizes_unknown_targets_and_other_embedders_are_model_errors():
    v = hand_verifier()
    with pytest.raises(ModelError, match=r"shape \(5,\)"):
        v.verify([np.ones(5)])
    with pytest.raises(ModelError, match=r"shape \(3,\)"):
        v.learn(np.ones(3))
    with pytest.raises(ModelError, match="not finite"):
        v.identify([np.array([np.nan, 1, 0, 0])])
    with pytest.raises(ModelError, match="'nobody' is not in the gallery"):
        v.set_target("nobody")
    with pytest.raises(ModelError, match="no gallery"):
        ReidVerifier().identify([E[0]])
    online = ReidVerifier(ReidConfig(min_history=1))
    online.learn(E[0])  # the first embedding sets the size
    with pytest.raises(ModelError, match=r"shape \(8,\).*\(4,\)"):
        online.verify([np.ones(8)])
    g = Gallery.for_embedder(HueSatEmbedder())
    rgb, depth, box = scene()
    g.add("ana", HueSatEmbedder().embed(rgb, depth, Box.from_xywh(box)))
    with pytest.raises(ModelError, match="differs from the gallery.s in depth_band"):
        ReidVerifier(gallery=g, embedder=HueSatEmbedder(HueSatConfig(depth_band=0.5)))


@pytest.fixture(scope="module")
def workers():
    """Three workers (red, blue, green shirts), four views each at different light; HueSat embeddings."""
    emb = HueSatEmbedder()
    g = Gallery.for_embedder(emb)
    for person, shirt in (("ana", RED), ("ben", BLUE), ("cai", GREEN)):
        for k, gain in enumerate((0.6, 0.9, 1.1, 1.4)):
            rgb, depth, box = scene(shirt=shirt, brightness=gain, seed=10 + k)
            g.add(person, emb.embed(rgb, depth, Box.from_xywh(box)))
    return emb, g


def _samples(emb, shirt, n=3, **kw):
    out = []
    for k in range(n):
        rgb, depth, box = scene(shirt=shirt, seed=100 + k, **kw)
        out.append(emb.embed(rgb, depth, Box.from_xywh(box)))
    return out


def test_rendered_workers_target_accepted_others_and_strangers_rejected(workers):
    emb, g = workers
    v = ReidVerifier(gallery=g, target="ana", embedder=emb)
    ana = v.verify(_samples(emb, RED, brightness=0.8))
    assert ana.accepted and ana.distance < 0.05
    for shirt in (BLUE, GREEN, YELLOW):  # two colleagues and a stranger not in the gallery
        r = v.verify(_samples(emb, shirt))
        assert not r.accepted and r.distance > 0.15, shirt
    m = v.identify(_samples(emb, BLUE))
    assert m.person == "ben" and m.similarity > 0.95 and m.runner_up_similarity < 0.8
    far = _samples(emb, RED, box=(300, 150, 80, 180), person_depth=7.0, background_depth=12.0)
    assert v.verify(far).accepted  # the same worker, far away and small in the image
