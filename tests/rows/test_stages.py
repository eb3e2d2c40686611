"""Unit tests of the rolling-lidar stages with hand-computable answers (seed 004 eqs. 12–14, 23–30)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pomona.errors import InputError
from pomona.rows.assemble import Extrinsics, beam_points, roll_points, rot_x, scan_to_o3d
from pomona.rows.lines import Line, mid_line, split_rows
from pomona.rows.ransac import RansacConfig, fit_row_line
from pomona.rows.sweeps import find_sweeps
from pomona.rows.timesync import encoder_gaps, servo_angle_at
from pomona.rows.vertical import VerticalConfig, principal_axes, vertical_candidates, voxel_thin


# ---------------------------------------------------------------- eq. 14
def test_lerp_between_bracketing_samples():
    t = np.array([0, 10, 20], np.int64)
    th = np.array([0.0, 1.0, 3.0])
    r = servo_angle_at(np.array([0, 5, 10, 15, 20]), t, th)
    np.testing.assert_allclose(r.theta, [0.0, 0.5, 1.0, 2.0, 3.0])
    assert r.valid.all()


def test_outside_span_and_gaps_are_invalid_not_guessed():
    t = np.array([0, 10, 200, 210], np.int64)
    r = servo_angle_at(np.array([-1, 5, 100, 205, 211]), t, np.arange(4.0), max_gap_ns=50)
    assert r.valid.tolist() == [False, True, False, True, False]
    assert np.isnan(r.theta[[0, 2, 4]]).all()
    assert encoder_gaps(t, 50) == [(10, 200)]
    exact = servo_angle_at(np.array([10, 200]), t, np.arange(4.0), max_gap_ns=50)  # the samples bounding a gap
    assert exact.valid.all() and exact.theta.tolist() == [1.0, 2.0]


def test_offset_shifts_encoder_clock():
    t = np.array([100, 200], np.int64)
    r = servo_angle_at(np.array([50]), t, np.array([0.0, 1.0]), offset_ns=100)  # encoder stamps really 0, 100
    assert r.theta[0] == pytest.approx(0.5)


@pytest.mark.parametrize("t,th", [([0], [0.0]), ([0, 0], [0.0, 1.0]), ([0, 10, 5], [0, 1, 2]), ([0, 10], [0.0])])
def test_bad_encoder_streams_raise(t, th):
    with pytest.raises(InputError):
        servo_angle_at(np.array([1]), np.array(t), np.array(th))


# ---------------------------------------------------------------- eqs. 12–13
def test_roll_about_x_by_hand():
    p = beam_points(np.array([2.0]), np.array([np.pi / 2]))  # 2 m to the left
    q = roll_points(p, np.array([np.pi / 6]))  # rolled 30°: the beam rises
    np.testing.assert_allclose(q, [[0.0, 2 * np.cos(np.pi / 6), 2 * np.sin(np.pi / 6)]], atol=1e-12)
    fwd = scan_to_o3d(np.array([5.0]), np.array([0.0]), np.array([0.4]))  # forward beam stays horizontal
    np.testing.assert_allclose(fwd, [[5.0, 0.0, 0.0]], atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.floats(-3, 3), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05))
def test_roll_points_equals_matrix_form(theta, rx, ry, rz):
    rng = np.random.default_rng(0)
    p = rng.normal(size=(20, 3))
    ex = Extrinsics((rx, ry, rz), (0.01, -0.02, 0.03))
    ref = (rot_x(theta) @ (p @ ex.rotation.T + ex.translation).T).T
    np.testing.assert_allclose(roll_points(p, np.full(20, theta), ex), ref, atol=1e-12)


# ---------------------------------------------------------------- sweeps
def test_triangle_wave_sweeps():
    t = np.arange(0, 24 * 180) * (1e9 / 180)
    phase = (t * 1e-9 * 7.5) % 120.0
    deg = np.where(phase < 60, -30 + phase, 90 - phase)
    deg = np.round(deg / 0.08) * 0.08  # encoder quantisation
    sw = find_sweeps(t.astype(np.int64), np.radians(deg))
    ends = [s.end_ns * 1e-9 for s in sw]
    assert len(sw) == 3  # 0–8, 8–16 and 16–24 s (the last closed by the recording's end)
    np.testing.assert_allclose(ends, [8.0, 16.0, 24.0 - 1 / 180], atol=0.05)
    assert [s.theta_end > s.theta_start for s in sw] == [True, False, True]
    assert all(s.span > np.radians(59) for s in sw)


# ---------------------------------------------------------------- lines, eqs. 23–25, 29–30
def test_line_distance_and_mid_line():
    ln = Line(0.0, 2.0)
    assert ln.distance(np.array([3.0]), np.array([0.5]))[0] == pytest.approx(1.5)
    m = mid_line(Line(0.1, 2.0), Line(0.3, -2.0))
    assert (m.k, m.b) == pytest.approx((0.2, 0.0))


def test_prediction_moves_the_two_points():
    # robot moved 1 m forward and turned 90° left: the old line y = 2 is now x = ... left of nothing; use 10°
    th = np.radians(10.0)
    rot = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])  # p_new = R^T(p − Δ) as a map R·p + t
    delta = np.array([1.0, 0.0])
    t = -rot @ delta
    moved = Line(0.0, 2.0).transformed(rot, t)
    assert moved.angle == pytest.approx(-th)
    # the point (1, 2) of the old line lands on the new line
    p = rot @ np.array([1.0, 2.0]) + t
    assert moved.distance(p[:1], p[1:])[0] == pytest.approx(0.0, abs=1e-12)


def test_split_rows_inner_and_outer():
    xy = np.array([[0, 1.9], [0, -2.1], [0, 6.0], [0, -5.9], [0, 9.0]])
    left, right = split_rows(xy, Line(0, 0), 4.0)
    assert left.tolist() == [True, False, False, False, False]
    assert right.tolist() == [False, True, False, False, False]
    lo, ro = split_rows(xy, Line(0, 0), 4.0, outer=True)
    assert lo.tolist() == [False, False, True, False, False] and ro.tolist() == [False, False, False, True, False]


def test_ransac_recovers_a_known_line_among_outliers():
    rng = np.random.default_rng(1)
    x = rng.uniform(-5, 10, 300)
    y = 0.05 * x + 2.0 + rng.normal(0, 0.01, 300)
    out = np.column_stack((rng.uniform(-5, 10, 300), rng.uniform(1, 3.5, 300)))
    res = fit_row_line(np.vstack((np.column_stack((x, y)), out)), RansacConfig(d_threshold=0.05))
    assert res.line.k == pytest.approx(0.05, abs=0.002) and res.line.b == pytest.approx(2.0, abs=0.01)
    assert res.inliers[:300].mean() > 0.95 and res.inliers[300:].mean() < 0.1


def test_ransac_too_few_points_gives_no_line():
    assert fit_row_line(np.zeros((3, 2))).line is None


# ---------------------------------------------------------------- eqs. 26–28
def test_principal_axes_match_eigh():
    rng = np.random.default_rng(2)
    a = rng.normal(size=(500, 3, 3))
    cov = a @ np.swapaxes(a, 1, 2)
    cov[:5] = np.diag([1.0, 1.0, 1.0])  # repeated eigenvalue: any unit vector
    cov[5:10] = np.diag([3.0, 1.0, 1.0])
    lam, v = principal_axes(cov)
    w, vv = np.linalg.eigh(cov)
    np.testing.assert_allclose(lam, w[:, ::-1], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(np.abs(np.einsum("ni,ni->n", v[10:], vv[10:, :, 2])), 1.0, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-9)


def test_vertical_filter_keeps_trunk_drops_ground_and_branch():
    rng = np.random.default_rng(3)
    # the visible half of an 8 cm trunk 2 m away on the lidar's 0.25° grid (8.7 mm), 1 cm range noise
    zs, ang = np.meshgrid(np.arange(-0.45, 0.35, 0.0087), np.arange(-np.pi / 2, np.pi / 2, 0.2))
    trunk = np.column_stack((0.04 * np.sin(ang.ravel()), 2 - 0.04 * np.cos(ang.ravel()), zs.ravel()))
    trunk += rng.normal(0, 0.01, trunk.shape)
    ground = np.column_stack((rng.uniform(-1, 1, 4000), rng.uniform(1, 3, 4000), -0.489 + rng.normal(0, 0.01, 4000)))
    s = rng.uniform(0, 1, 1000)
    branch = np.column_stack((s, 2 + 0.3 * s, 0.6 + 0.1 * s)) + rng.normal(0, 0.005, (1000, 3))
    pts = np.vstack((trunk, ground, branch))
    idx = vertical_candidates(pts)
    kind = np.repeat([0, 1, 2], [len(trunk), len(ground), len(branch)])[idx]
    assert np.mean(kind == 0) > 0.9
    thinned = np.repeat([0, 1, 2], [len(trunk), len(ground), len(branch)])[voxel_thin(pts, VerticalConfig().voxel)]
    assert (kind == 0).sum() > 0.5 * (thinned == 0).sum()  # a trunk is 2 voxels wide: its edge voxels may tilt
    assert (kind == 1).sum() < 0.05 * (thinned == 1).sum()
    assert vertical_candidates(pts, VerticalConfig(enabled=False, voxel=0.0)).size == pts.shape[0]


def test_short_branch_piece_and_partial_sweep_are_rejected():
    t = np.arange(0, 3 * 180) * (1e9 / 180)
    deg = -30 + 7.5 * t * 1e-9  # 22.5° in 3 s: less than a sweep
    assert find_sweeps(t.astype(np.int64), np.radians(deg)) == []


def test_voxel_thin_one_point_per_cell():
    p = np.array([[0.01, 0, 0], [0.02, 0, 0], [0.11, 0, 0], [0.0, 0.12, 0]])
    assert voxel_thin(p, 0.1).tolist() == [0, 2, 3]


def test_beam_table_path_equals_the_direct_formula():
    from pomona.rows.assemble import beam_directions, roll_beams

    rng = np.random.default_rng(5)
    ang = -2.356 + np.arange(1081) * np.radians(0.25)
    ex = Extrinsics.from_degrees((0.1, 0.46, -0.45), (0.0, 0.0041, -0.0051))
    idx = rng.integers(0, 1081, 5000)
    r, th = rng.uniform(0.1, 25, 5000), rng.uniform(-0.6, 0.6, 5000)
    np.testing.assert_allclose(roll_beams(r, beam_directions(ang, ex)[idx], th, ex), scan_to_o3d(r, ang[idx], th, ex),
                               atol=1e-12)


def test_ransac_refit_never_returns_a_line_steeper_than_allowed():
    rng = np.random.default_rng(8)
    x = rng.uniform(0, 1, 200)
    xy = np.column_stack((x, 3.0 * x + rng.normal(0, 0.01, 200)))  # 71.6° from x
    assert fit_row_line(xy, RansacConfig(max_slope_deg=60.0)).line is None
    assert fit_row_line(xy, RansacConfig(max_slope_deg=80.0)).line.k == pytest.approx(3.0, abs=0.05)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 400), st.floats(0.0, 3.0), st.integers(0, 3))
def test_any_cloud_gives_candidates_and_a_line_or_none_without_crashing(n, spread, kind):
    rng = np.random.default_rng(n)
    if kind == 0:
        p = rng.normal(0, spread + 1e-3, (n, 3))
    elif kind == 1:  # all points equal
        p = np.ones((n, 3))
    elif kind == 2:  # a vertical line: degenerate neighbourhoods
        p = np.column_stack((np.zeros(n), np.zeros(n), np.linspace(0, 1, n)))
    else:  # points on a horizontal line along y (perpendicular to the rows)
        p = np.column_stack((np.zeros(n), np.linspace(-2, 2, n), np.zeros(n)))
    idx = vertical_candidates(p)
    assert idx.dtype.kind == "i" and np.all((idx >= 0) & (idx < max(n, 1)))
    res = fit_row_line(p[idx, :2])
    if res.line is not None:
        assert np.isfinite(res.line.k) and np.isfinite(res.line.b) and abs(res.line.angle) <= np.radians(60) + 1e-9


def test_the_simulator_and_the_pipeline_place_a_beam_alike():
    """The simulator keeps its own eq. 13 (it must not import the pipeline): the two must agree."""
    from pomona.sim.rolling import beam_points as sim_points
    from pomona.sim.rolling import extrinsics as sim_extrinsics
    from pomona.sim.scenario import RollingConfig

    cfg = RollingConfig()
    r_c, t_c = sim_extrinsics(cfg)
    ex = Extrinsics.from_degrees(cfg.extrinsic_rpy_deg, cfg.extrinsic_xyz)
    rng = np.random.default_rng(9)
    r, a, th = rng.uniform(0.1, 25, 300), rng.uniform(-2.35, 2.35, 300), rng.uniform(-0.6, 0.6, 300)
    np.testing.assert_allclose(sim_points(r, a, th, r_c, t_c), scan_to_o3d(r, a, th, ex), atol=1e-12)
