"""Depth refinement of the tracker's box and the occlusion share (seed 001 §2.2.1 eqs. 1–3, §2.2.3) on
ray-cast box people: the refined box is the rendered silhouette's, the ground and same-depth walls are
handled, and the occluded share matches a hand count."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import InputError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.depth import target_depth
from pomona.follow.rgbd.refine import RefineConfig, occluded_share, refine_box, search_window
from tests.follow.rgbd.synthetic_rgbd import CAMERA, KHAKI, WHITE, frame, grow, person, true_box, wall


def edges(b: Box) -> np.ndarray:
    return np.array([b.x, b.y, b.x + b.w, b.y + b.h])


@pytest.fixture(scope="module")
def scene():
    """The worker at (3.5, 0.3) (front face 2.75 m from the camera) and another person further back."""
    f, labels = frame(person(3.5, 0.3) + person(5.5, -1.5, label=2, shirt=WHITE, trousers=KHAKI))
    return f, labels, true_box(labels, 1)


def test_the_rendered_person_has_the_pinhole_size(scene):
    _, _, tb = scene
    # 1.75 m tall at ≈ 2.75 m along the optical axis: ≈ 615 · 1.75 / 2.75 = 391 px (the pitch shortens it a bit)
    assert abs(tb.h - 615 * 1.75 / 2.75) < 6
    assert abs(tb.w - 615 * 0.5 / 2.75) < 3  # 0.5 m wide: 112 px (+ a sliver of the side face)


@pytest.mark.parametrize("d", [(30, 40, 30, 40), (-15, -60, -15, -60), (10, -50, -20, 30), (-30, 0, 25, -90)])
def test_a_box_too_large_small_or_shifted_is_fitted_to_the_silhouette(scene, d):
    f, _, tb = scene
    box = grow(tb, *d)
    est = target_depth(f.depth, box)
    fit = refine_box(f.depth, box, est.depth, CAMERA)
    assert fit is not None
    assert np.abs(edges(fit) - edges(tb)).max() <= 2  # every edge within 2 px of the true silhouette's


def test_ground_pixels_are_excluded_and_the_feet_kept(scene):
    f, _, tb = scene
    z = target_depth(f.depth, tb).depth
    fit = refine_box(f.depth, tb, z, CAMERA)
    assert abs(fit.y + fit.h - (tb.y + tb.h)) <= 1  # down to the feet (the ground line), not beyond
    # without the height test the ground around the feet (at the same depth) joins the silhouette
    loose = refine_box(f.depth, tb, z, CAMERA, RefineConfig(min_z=-10.0, max_width=10.0, max_height=10.0))
    assert loose.w > tb.w + 40 and loose.y + loose.h > tb.y + tb.h + 5
    # and without the ground-line extension the bottom 8 cm (min_z) of the legs would be cut:
    # 615 · 0.08 / 2.8 ≈ 18 px
    cut = refine_box(f.depth, tb, z, CAMERA, RefineConfig(ground_cut=0.0))
    assert fit.y + fit.h - (cut.y + cut.h) == pytest.approx(615 * 0.08 / 2.8, abs=2)


def test_hidden_feet_are_not_invented():
    """A 0.6 m crate in front of the worker hides the legs: the box ends at the visible silhouette."""
    f, labels = frame(person(3.5, 0.0) + wall(2.5, -0.8, 0.8, height=0.6, label=7))
    tb = true_box(labels, 1)
    fit = refine_box(f.depth, tb, target_depth(f.depth, tb).depth, CAMERA)
    assert np.abs(edges(fit) - edges(tb)).max() <= 1


def test_a_wall_at_the_same_depth_gives_no_refinement():
    """The worker against a 3 m wide wall at the worker's depth: one silhouette far wider than a person."""
    f0, lab0 = frame(person(3.5, 0.0))
    tb = true_box(lab0, 1)
    f, _ = frame(person(3.5, 0.0) + wall(3.35, -1.5, 1.5, height=2.0))
    z = target_depth(f.depth, tb).depth
    assert z == pytest.approx(target_depth(f0.depth, tb).depth, abs=1e-6)
    assert refine_box(f.depth, tb, z, CAMERA) is None
    win = search_window(tb, z, CAMERA)  # the window reaches beyond 1 m at the worker's depth ...
    assert win.w * z / 615 > 1.0
    # ... so a window only `grow` wide (1.7 × 0.5 m) would have cut the wall to a person's width:
    assert tb.w * 1.7 * z / 615 < 1.0
    # the same wall 1 m behind the worker is another depth: the worker's silhouette alone
    f2, _ = frame(person(3.5, 0.0) + wall(4.65, -1.5, 1.5, height=2.0))
    fit = refine_box(f2.depth, tb, target_depth(f2.depth, tb).depth, CAMERA)
    assert np.abs(edges(fit) - edges(tb)).max() <= 2


def test_untrustworthy_inputs_give_none_or_errors(scene):
    f, _, tb = scene
    z = target_depth(f.depth, tb).depth
    assert refine_box(f.depth, tb, float("nan"), CAMERA) is None
    assert refine_box(f.depth, Box(700, 10, 50, 50), z, CAMERA) is None  # outside the image
    assert refine_box(np.zeros_like(f.depth), tb, z, CAMERA) is None  # no depth at all
    assert refine_box(f.depth, tb, z, CAMERA, RefineConfig(min_pixels=10 ** 6)) is None  # too few pixels
    with pytest.raises(InputError):
        refine_box(f.depth[:100], tb, z, CAMERA)


def test_occluded_share_hand_count():
    """A 16 × 16 box at the origin: ellipse a = b = 2 px about (8, 8) — the 13 pixels of a radius-2 disc."""
    d = np.full((40, 40), 3.0, np.float32)
    box = Box(0, 0, 16, 16)
    assert occluded_share(d, box, 3.0) == 0.0
    d[:, 9:11] = 2.5  # columns u = 9, 10: the disc's pixels (1, 0), (1, ±1), (2, 0) — 4 of 13, 0.5 m nearer
    assert occluded_share(d, box, 3.0) == pytest.approx(4 / 13)
    d[8, 8] = 0.0  # the centre has no depth: 4 of the 12 valid
    assert occluded_share(d, box, 3.0) == pytest.approx(4 / 12)
    assert occluded_share(d, box, 2.65) == 0.0  # 0.15 m nearer is within the 0.2 m margin
    assert occluded_share(d, box, 2.75) == pytest.approx(4 / 12)  # 0.25 m nearer counts
    assert occluded_share(d, box, float("nan")) == 0.0  # no reference yet
    d[:, 9:11] = 0.05  # below min_depth 0.1: missing, not an occluder
    assert occluded_share(d, box, 3.0) == 0.0
    assert occluded_share(d, Box(100, 100, 10, 10), 3.0) == 0.0


def test_occluded_share_matches_a_brute_force_count():
    rng = np.random.default_rng(5)
    d = rng.uniform(1.0, 4.0, (120, 160)).astype(np.float32)
    d[rng.random(d.shape) < 0.2] = 0.0
    for box in (Box(10.3, 7.9, 97.2, 101.5), Box(-20, 50, 80, 90)):  # the second is clipped to the image first
        vis = box.clip(160, 120)
        uc, vc = vis.centre
        a, b = vis.w / 8, vis.h / 8
        n = k = 0
        for v in range(120):
            for u in range(160):
                if ((u - uc) / a) ** 2 + ((v - vc) / b) ** 2 <= 1 and 0.1 <= d[v, u] <= 10.0:
                    n += 1
                    k += d[v, u] < 3.0 - 0.2
        assert n > 50
        assert occluded_share(d, box, 3.0) == pytest.approx(k / n)
