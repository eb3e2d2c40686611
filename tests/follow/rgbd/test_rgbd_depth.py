"""Seed 001 §2.2.1's elliptical-mask depth: mask geometry (hand counts, OpenCV), median with holes, failures."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import InputError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.camera import CameraModel
from pomona.follow.rgbd.depth import (DepthEstimate, TargetDepthConfig, ellipse_mask, ellipse_window, target_depth,
                                      target_position)

H, W = 480, 640


def test_tiny_ellipses_by_hand():
    """Semi-axes 1 and 2 px on a pixel centre: the 5-pixel plus and the 13 pixels with i² + j² ≤ 4."""
    m1 = ellipse_mask((H, W), Box(6, 6, 8, 8))  # centre (10, 10), a = b = 1
    assert np.count_nonzero(m1) == 5
    assert m1[10, 9:12].all() and m1[9:12, 10].all() and not m1[9, 9]
    m2 = ellipse_mask((H, W), Box(2, 2, 16, 16))  # centre (10, 10), a = b = 2
    assert np.count_nonzero(m2) == 13
    m3 = ellipse_mask((H, W), Box(0, 0, 32, 8))  # centre (16, 4), a = 4, b = 1: rows 3–5
    assert np.count_nonzero(m3) == 9 + 2 * 1  # row 4: |du| ≤ 4 (9 px); rows 3, 5: du = 0 only


@pytest.mark.parametrize("box", [Box(100, 50, 160, 320), Box(33.3, 71.9, 241.0, 397.0), Box(400, 300, 96, 64)])
def test_pixel_count_is_pi_a_b(box):
    a, b = box.w / 8, box.h / 8
    n = np.count_nonzero(ellipse_mask((H, W), box))
    assert n == pytest.approx(np.pi * a * b, rel=0.05)


def test_window_matches_the_full_mask_and_is_small():
    box = Box(100, 50, 160, 320)  # a = 20, b = 40 about (180, 210)
    r0, c0, win = ellipse_window((H, W), box)
    assert (r0, c0, win.shape) == (170, 160, (81, 41))
    full = ellipse_mask((H, W), box)
    np.testing.assert_array_equal(full[r0:r0 + 81, c0:c0 + 41], win)
    assert np.count_nonzero(full) == np.count_nonzero(win)


def test_mask_agrees_with_cv2_ellipse():
    cv2 = pytest.importorskip("cv2")
    for box in [Box(200, 100, 160, 320), Box(40, 40, 64, 240), Box(300, 200, 240, 80)]:
        uc, vc = box.centre
        a, b = box.w / 8, box.h / 8
        ref = np.zeros((H, W), np.uint8)
        cv2.ellipse(ref, (int(uc), int(vc)), (int(a), int(b)), 0, 0, 360, 1, -1)
        ours = ellipse_mask((H, W), box)
        drawn = ref.astype(bool)
        diff = ours != drawn
        # OpenCV fills a polygon through the boundary and also paints the outline's pixels: its mask is ours
        # plus part of a one-pixel ring (at most the perimeter's length in pixels), never less
        assert not np.any(ours & ~drawn)
        perimeter = np.pi * (3 * (a + b) - np.sqrt((3 * a + b) * (a + 3 * b)))  # Ramanujan
        assert 0 < np.count_nonzero(diff) <= perimeter
        vv, uu = np.nonzero(diff)
        rho = np.sqrt(((uu - uc) / a) ** 2 + ((vv - vc) / b) ** 2)
        assert np.all(np.abs(rho - 1.0) <= 1.0 / min(a, b) + 1e-9)  # within a pixel of the true boundary


def person_scene(rng, hole_fraction=0.6):
    """Background 6 m; the box holds a person at 2.5 m ± 5 cm with ``hole_fraction`` of its pixels missing."""
    depth = np.full((H, W), 6.0, np.float32)
    box = Box(240, 80, 120, 320)
    mask = ellipse_mask((H, W), box)
    person = rng.normal(2.5, 0.05, mask.sum()).astype(np.float32)
    person[rng.random(person.size) < hole_fraction] = 0.0
    depth[mask] = person
    return depth, box, mask


def test_median_with_sixty_percent_holes():
    rng = np.random.default_rng(0)
    depth, box, mask = person_scene(rng)
    est = target_depth(depth, box)
    vals = depth[mask]
    good = vals[vals > 0]
    assert est.ok and est.reason == ""
    assert est.n_mask == mask.sum() and est.n_valid == good.size
    assert est.n_valid == pytest.approx(0.4 * est.n_mask, rel=0.15)
    assert est.depth == pytest.approx(float(np.median(good)), abs=1e-6)
    assert est.depth == pytest.approx(2.5, abs=0.02)
    # the centre pixel alone would have failed or not: the estimate does not depend on it
    depth[int(box.centre[1]), int(box.centre[0])] = 0.0
    assert target_depth(depth, box).ok


def test_exact_median_and_background_outside_the_ellipse_is_ignored():
    box = Box(100, 100, 80, 80)  # a = b = 10 about (140, 140)
    mask = ellipse_mask((H, W), box)
    n = int(mask.sum())
    depth = np.zeros((H, W), np.float32)
    depth[mask] = np.linspace(1.0, 3.0, n, dtype=np.float32)
    est = target_depth(depth, box)
    assert est.depth == pytest.approx(2.0, abs=1e-6) and est.n_valid == n
    # anything outside the ellipse — inside the box or not — changes nothing
    rng = np.random.default_rng(1)
    depth[~mask] = rng.uniform(0.2, 9.0, (~mask).sum())
    again = target_depth(depth, box)
    assert again == est


def test_out_of_range_depths_are_missing():
    box = Box(100, 100, 80, 80)
    mask = ellipse_mask((H, W), box)
    depth = np.zeros((H, W), np.float32)
    depth[mask] = 2.0
    vv, uu = np.nonzero(mask)
    depth[vv[:100], uu[:100]] = 25.0  # beyond max_depth
    depth[vv[100:150], uu[100:150]] = np.nan
    depth[vv[150:200], uu[150:200]] = 0.05  # below min_depth
    est = target_depth(depth, box, TargetDepthConfig(max_depth=10.0, min_depth=0.1))
    assert est.ok and est.depth == 2.0 and est.n_valid == mask.sum() - 200


def test_failures_have_reasons_and_never_raise():
    zero = np.zeros((H, W), np.float32)
    est = target_depth(zero, Box(100, 100, 80, 160))
    assert not est.ok and np.isnan(est.depth) and est.n_valid == 0 and est.n_mask > 0
    assert "0 of" in est.reason and "need 5" in est.reason
    out = target_depth(zero + 2.0, Box(700, 100, 50, 50))
    assert not out.ok and "outside" in out.reason and out.n_mask == 0
    out = target_depth(zero + 2.0, Box(-80, -90, 60, 80))
    assert not out.ok and "outside" in out.reason
    tiny = target_depth(zero + 2.0, Box(10, 10, 3, 3))  # centre (11.5, 11.5), a = b = 0.375: no pixel centre
    assert not tiny.ok and "covers no pixel" in tiny.reason
    few = zero.copy()
    few[140, 138:142] = 2.0  # 4 valid pixels, 5 needed
    est = target_depth(few, Box(100, 100, 80, 80))
    assert not est.ok and est.n_valid == 4 and "need 5" in est.reason
    assert target_depth(few, Box(100, 100, 80, 80), TargetDepthConfig(min_valid=4)).depth == 2.0


def test_box_partly_outside_is_clipped():
    depth = np.full((H, W), 3.0, np.float32)
    box = Box(600, 100, 100, 200)  # visible part: x 600–640, centre (620, 200), a = 5, b = 25
    est = target_depth(depth, box)
    vis = Box(600, 100, 40, 200)
    assert est.ok and est.n_mask == np.count_nonzero(ellipse_mask((H, W), vis))
    assert est.n_mask == pytest.approx(np.pi * 5 * 25, rel=0.05)


def test_bad_images_raise():
    with pytest.raises(InputError, match="float metres"):
        target_depth(np.zeros((H, W), np.uint16), Box(0, 0, 10, 10))
    with pytest.raises(InputError, match=r"\(H, W\)"):
        target_depth(np.zeros((H, W, 1), np.float32), Box(0, 0, 10, 10))


def test_target_position_by_the_pinhole_model():
    cam = CameraModel()  # D435 nominal at (0.6, 0, 1.0), looking ahead
    box = Box(300, 200, 163, 79)  # centre (381.5, 239.5): 62 px right of the principal point
    est = DepthEstimate(3.0, 100, 80, True)
    p = target_position(cam, box, est)
    np.testing.assert_allclose(p, [3.6, -62 / 615 * 3.0, 1.0], atol=1e-12)
    uv, z = cam.base_to_pixel(p)
    np.testing.assert_allclose(uv[0], box.centre, atol=1e-9)
    assert z[0] == pytest.approx(3.0)
    with pytest.raises(InputError, match="no target position"):
        target_position(cam, box, DepthEstimate(float("nan"), 10, 0, False, "0 of 10 mask pixels"))


def test_end_to_end_on_a_person_with_holes():
    rng = np.random.default_rng(3)
    depth, box, _ = person_scene(rng, 0.6)
    cam = CameraModel()
    p = target_position(cam, box, target_depth(depth, box))
    assert p[0] == pytest.approx(0.6 + 2.5, abs=0.02)  # box centre (300, 240): 19.5 px right of centre
    assert p[1] == pytest.approx(-(300 - 319.5) / 615 * 2.5, abs=1e-3)
