"""Lidar-to-servo calibration from one servo revolution (seed 004 §2.3, §3.1.1; Alismail & Browning, JFR 2015).

The scene is the analytic room of :mod:`tests.rows.synthetic_room` (6 × 4 × 2.7 m,
desk, cabinet, crate; lidar off-centre), scanned Lakibeam1-like (1081 beams, 270°,
30 Hz) while the servo rolls at 27.5°/s for 13.3 s (a little over one turn), with
true extrinsics rpy (0, 0.9°, −0.8°), xyz (0, 8, −10) mm and σ = 1.5 cm range noise.

Measured on this scene (seed 4; five seeds/θ0 for the spread): pitch/yaw errors
≤ 0.012°, t_y/t_z errors ≤ 0.15 mm, 6–7 iterations; misalignment of the halves
1.40° / 17.5 mm → 0.013° / 0.26 mm (the noise floor); first update 1.19° / 12.7 mm,
last 5e-5° / 7e-4 mm. Tolerances below leave 2–3× margin.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pomona.errors import InputError
from pomona.rows.assemble import Extrinsics, beam_points, roll_points, scan_to_o3d
from pomona.rows.calibrate import (OBSERVABLE, PARAMETERS, CalibrationResult, calibrate, observability,
                                   rigid_misalignment, split_revolution)
from pomona.rows.halves import _direction_pick, _Half
from tests.rows.synthetic_room import N_BEAMS, ROLL_RATE, TRUE_EXTRINSICS, roll_scan

ANGLE_TOL_DEG = 0.03
TRANS_TOL_MM = 0.5


@pytest.fixture(scope="module")
def scan():
    return roll_scan()


@pytest.fixture(scope="module")
def result(scan) -> CalibrationResult:
    return calibrate(scan.ranges, scan.beam_angles, scan.theta)  # from zero extrinsics


def _errors(e: Extrinsics, truth: Extrinsics = TRUE_EXTRINSICS) -> tuple[np.ndarray, np.ndarray]:
    """(rpy error in degrees, xyz error in mm)."""
    return np.degrees(np.subtract(e.rpy, truth.rpy)), 1000.0 * np.subtract(e.xyz, truth.xyz)


def _implied_misalignment(scan, e0: Extrinsics = Extrinsics(), truth: Extrinsics = TRUE_EXTRINSICS,
                          cell_deg: float = 1.0) -> tuple[float, float]:
    """The rigid misalignment the true error implies, from exact correspondences and the true surface normals.

    For each kept first-half beam (same direction subsample as calibrate), the true
    hit point X mis-projected with ``e0`` is q1; the second half sees X at the servo
    angle θ' ≈ θ + π where X lies in the true scan plane (solved by Newton), and
    mis-projects it to q2. The rigid point-to-plane fit of q1 onto q2 (analytic
    normals) is what the halves' ICP should report.
    """
    first, _ = split_revolution(scan.theta)
    sel = np.flatnonzero(first & np.isfinite(scan.ranges))
    dirs = roll_points(beam_points(1.0, scan.beam_angles[sel]), scan.theta[sel], Extrinsics(e0.rpy))
    sel = sel[_direction_pick(dirs, np.radians(cell_deg))]
    x, n, th = scan.points[sel], scan.normals[sel], scan.theta[sel]
    q1 = scan_to_o3d(scan.true_ranges[sel], scan.beam_angles[sel], th, e0)

    def laser(tp):  # X in the laser frame at servo angle tp under the true extrinsics
        return (roll_points(x, -tp, Extrinsics()) - truth.translation) @ truth.rotation

    tp = th + np.pi
    for _ in range(8):
        f = laser(tp)[:, 2]
        tp = tp - np.clip(f / ((laser(tp + 1e-6)[:, 2] - f) / 1e-6), -0.02, 0.02)
    lp = laser(tp)
    ok = np.abs(lp[:, 2]) < 1e-6  # near the roll axis θ' is ill-defined: drop those few
    assert ok.mean() > 0.9
    q1, n, q2 = q1[ok], n[ok], roll_points(lp[ok], tp[ok], e0)
    rot, t = np.eye(3), np.zeros(3)
    for _ in range(8):
        p = q1 @ rot.T + t
        jac = np.concatenate((np.cross(p, n), n), axis=1)
        d = np.linalg.lstsq(jac, -np.einsum("ni,ni->n", p - q2, n), rcond=None)[0]
        dr = Rotation.from_rotvec(d[:3]).as_matrix()
        rot, t = dr @ rot, dr @ t + d[3:]
    return float(np.degrees(Rotation.from_matrix(rot).magnitude())), 1000.0 * float(np.linalg.norm(t))


# --------------------------------------------------------------------------- building blocks


def test_synthetic_room_matches_the_projection(scan):
    """The ray caster and assemble.scan_to_o3d agree: noise-free ranges project back onto the hit points."""
    p = scan_to_o3d(scan.true_ranges, scan.beam_angles, scan.theta, TRUE_EXTRINSICS)
    assert np.nanmax(np.abs(p - scan.points)) < 1e-9
    assert np.isfinite(scan.ranges).mean() > 0.99
    assert scan.ranges.size == 399 * N_BEAMS
    assert np.degrees(scan.theta[-1] - scan.theta[0]) == pytest.approx(13.3 * np.degrees(ROLL_RATE), abs=1.0)


def test_linear_factorisation_matches_roll_points():
    """p = G·φ with φ = (vec R_c, t_c) is assemble.roll_points (eq. 13) rearranged, for any extrinsics."""
    rng = np.random.default_rng(1)
    laser = beam_points(rng.uniform(0.5, 5.0, 200), rng.uniform(-2.3, 2.3, 200))
    theta = rng.uniform(-7.0, 7.0, 200)
    half = _Half(laser, theta)
    for e in (Extrinsics(), TRUE_EXTRINSICS, Extrinsics((0.1, -0.2, 0.3), (0.05, -0.02, 0.01))):
        phi = np.concatenate((e.rotation.ravel(order="F"), e.translation))
        np.testing.assert_allclose(np.einsum("nij,j->ni", half.G, phi), roll_points(laser, theta, e), atol=1e-12)


def test_split_revolution_halves():
    t = np.arange(0.0, 14.0, 0.01)
    theta = 0.7 + ROLL_RATE * t  # 385°
    first, second = split_revolution(theta)
    prog = theta - theta[0]
    np.testing.assert_array_equal(first, prog < np.pi)
    np.testing.assert_array_equal(second, (prog >= np.pi) & (prog < 2 * np.pi))
    assert not np.any(first & second) and np.count_nonzero(~(first | second)) == np.count_nonzero(prog >= 2 * np.pi)
    wrapped = np.mod(theta + np.pi, 2 * np.pi) - np.pi  # as an encoder in [-π, π) reports it
    for variant in (wrapped, -theta):  # wrapped; turning the other way
        f2, s2 = split_revolution(variant)
        np.testing.assert_array_equal(f2, first)
        np.testing.assert_array_equal(s2, second)
    with_nan = theta.copy()
    with_nan[[50, 700, 1000]] = np.nan  # at 13.75°, 192.5°, 275°
    f3, s3 = split_revolution(with_nan)
    assert not (f3[[50, 700, 1000]].any() or s3[[50, 700, 1000]].any())
    assert f3.sum() == first.sum() - 1 and s3.sum() == second.sum() - 2


def test_split_revolution_rejects_less_than_a_turn_and_reversal():
    theta = ROLL_RATE * np.arange(0.0, 12.5, 0.01)  # 344°
    with pytest.raises(InputError, match=r"cover 343\.5°, less than one full revolution"):
        split_revolution(theta)
    with pytest.raises(InputError, match="less than one full revolution"):
        split_revolution(theta[: theta.size // 2])
    back_and_forth = np.concatenate((np.linspace(0, 4, 500), np.linspace(4, 0, 500), np.linspace(0, 7, 500)))
    with pytest.raises(InputError, match="turns back"):
        split_revolution(back_and_forth)
    with pytest.raises(InputError, match="no servo angles"):
        split_revolution(np.full(100, np.nan))


# --------------------------------------------------------------------------- (a)–(d) the calibration


def test_recovers_observable_parameters(result):
    """(a) From zero extrinsics, pitch/yaw/t_y/t_z come back to the truth (measured ≤ 0.012°, ≤ 0.15 mm)."""
    d_rpy, d_xyz = _errors(result.extrinsics)
    assert np.all(np.abs(d_rpy[1:]) <= ANGLE_TOL_DEG), d_rpy
    assert np.all(np.abs(d_xyz[1:]) <= TRANS_TOL_MM), d_xyz
    assert result.converged and 3 <= result.iterations <= 15
    assert result.estimated == OBSERVABLE == ("pitch", "yaw", "y", "z")
    assert result.pairs > 10_000


def test_misalignment_between_halves_falls_to_noise_floor(result):
    """(b) Seed 004 §3.1.1: the halves' misalignment falls from ≥ 1° to ≈ 0 and the updates to ≈ 0."""
    h0, hn = result.history[0], result.history[-1]
    assert len(result.history) == result.iterations + 1
    assert h0.rotation_deg >= 1.0 and h0.translation_mm >= 10.0
    assert hn.rotation_deg <= 0.03 and hn.translation_mm <= 1.0  # noise floor at σ = 1.5 cm: 0.013°, 0.26 mm
    assert hn.rotation_deg <= 0.03 * h0.rotation_deg and hn.translation_mm <= 0.06 * h0.translation_mm
    # the first update is the whole assembly error (seed: 1.293° / 13.1 mm), the last is tiny
    true_angle = np.degrees(Rotation.from_matrix(TRUE_EXTRINSICS.rotation).magnitude())
    assert result.history[1].step_deg == pytest.approx(true_angle, rel=0.05)
    assert result.history[1].step_mm == pytest.approx(1000.0 * np.linalg.norm(TRUE_EXTRINSICS.xyz), rel=0.05)
    assert hn.step_deg < 1e-4 and hn.step_mm < 1e-3
    assert h0.rms_mm > 30.0 and hn.rms_mm < 0.3 * h0.rms_mm
    assert all(b.max_distance_m <= a.max_distance_m for a, b in zip(result.history, result.history[1:]))


def test_initial_misalignment_is_what_the_true_error_implies(scan, result):
    """(c) The reported initial misalignment matches the one from exact correspondences (1.38° / 18.6 mm)."""
    rot_deg, trans_mm = _implied_misalignment(scan)
    assert rot_deg > 1.0
    assert result.history[0].rotation_deg == pytest.approx(rot_deg, rel=0.05)
    assert result.history[0].translation_mm == pytest.approx(trans_mm, rel=0.25)
    # and the same figure at the truth is ≈ 0 (exact correspondences, no noise)
    rot_t, trans_t = _implied_misalignment(scan, e0=TRUE_EXTRINSICS)
    assert rot_t < 1e-6 and trans_t < 1e-4


def test_unobservable_parameters_stay_at_prior(scan, result):
    """(d) Roll and t_x keep the prior exactly, and a wrong prior for them does not spoil the other four."""
    assert result.extrinsics.rpy[0] == 0.0 and result.extrinsics.xyz[0] == 0.0
    assert all(h.rpy_deg[0] == 0.0 and h.xyz_mm[0] == 0.0 for h in result.history)
    prior = Extrinsics.from_degrees((0.4, 0.0, 0.0), (0.03, 0.0, 0.0))
    other = calibrate(scan.ranges, scan.beam_angles, scan.theta, initial=prior, cell_deg=1.5)
    assert other.extrinsics.rpy[0] == prior.rpy[0] and other.extrinsics.xyz[0] == prior.xyz[0]
    assert other.prior == prior
    d_rpy, d_xyz = _errors(other.extrinsics)
    assert np.all(np.abs(d_rpy[1:]) <= ANGLE_TOL_DEG), d_rpy
    assert np.all(np.abs(d_xyz[1:]) <= TRANS_TOL_MM), d_xyz


def test_result_to_dict_is_json(result):
    d = json.loads(json.dumps(result.to_dict()))
    assert d["converged"] is True and d["iterations"] == result.iterations
    assert d["estimated"] == ["pitch", "yaw", "y", "z"]
    assert d["extrinsics"]["rpy_deg"][1] == pytest.approx(0.9, abs=ANGLE_TOL_DEG)
    assert d["extrinsics"]["xyz_mm"][2] == pytest.approx(-10.0, abs=TRANS_TOL_MM)
    assert len(d["history"]) == result.iterations + 1
    assert set(d["history"][0]) >= {"iteration", "rotation_deg", "translation_mm", "step_deg", "step_mm", "rms_mm",
                                    "pairs", "rpy_deg", "xyz_mm"}


def test_max_iter_reports_non_convergence(scan):
    res = calibrate(scan.ranges, scan.beam_angles, scan.theta, max_iter=0, cell_deg=2.0)
    assert res.iterations == 0 and not res.converged and len(res.history) == 1
    assert res.extrinsics == Extrinsics()


def test_rigid_misalignment_recovers_a_known_transform(scan):
    """The misalignment figure itself: a cloud against a rotated and shifted copy of itself.

    Not exact (measured 1.1984° for 1.2°, 13.36 mm for 13.15 mm): each point meets a
    neighbour's PCA plane, not its own copy, and a few planes straddle edges. This is
    the figure's resolution, and about its noise floor after calibration.
    """
    first, _ = split_revolution(scan.theta)
    pts = scan.points[first][::20]
    rot = Rotation.from_rotvec(np.radians(1.2) * np.array([0.3, -0.5, 0.81]) / np.linalg.norm([0.3, -0.5, 0.81]))
    shift = np.array([0.006, -0.011, 0.004])
    m = rigid_misalignment(pts, rot.apply(pts) + shift)
    assert m.rotation_deg == pytest.approx(1.2, abs=0.005)
    assert m.translation_mm == pytest.approx(1000.0 * np.linalg.norm(shift), abs=0.5)
    np.testing.assert_allclose(m.rotation, rot.as_matrix(), atol=3e-4)  # 0.017°


# --------------------------------------------------------------------------- (e) bad input


def test_half_revolution_is_rejected(scan):
    keep = scan.theta - scan.theta[0] < np.pi
    with pytest.raises(InputError, match="less than one full revolution"):
        calibrate(scan.ranges[keep], scan.beam_angles[keep], scan.theta[keep])


@pytest.mark.parametrize("value", [np.nan, np.inf, -1.0])
def test_no_valid_ranges_is_rejected(scan, value):
    with pytest.raises(InputError, match=r"has 0 valid ranges"):
        calibrate(np.full(scan.ranges.size, value), scan.beam_angles, scan.theta)


def test_too_few_valid_ranges_is_rejected(scan):
    ranges = np.full(scan.ranges.size, np.nan)
    ranges[::2000] = scan.ranges[::2000]  # ~100 per half
    with pytest.raises(InputError, match="need at least 300"):
        calibrate(ranges, scan.beam_angles, scan.theta)


def test_bad_shapes_and_parameter_names_are_rejected(scan):
    with pytest.raises(InputError, match="one value per beam"):
        calibrate(scan.ranges, scan.beam_angles[:-1], scan.theta)
    with pytest.raises(InputError, match="distinct names"):
        calibrate(scan.ranges, scan.beam_angles, scan.theta, free=("pitch", "tilt"))


def test_no_planar_structure_is_rejected(scan):
    """Random ranges (vegetation-like scatter): no planar neighbourhoods → InputError, not a bad answer."""
    ranges = np.random.default_rng(0).uniform(0.5, 5.0, scan.ranges.size)
    with pytest.raises(InputError, match="point pairs on planar surfaces"):
        calibrate(ranges, scan.beam_angles, scan.theta)


def test_single_wall_across_the_roll_axis_is_degenerate():
    """(e) Featureless scene: one wall perpendicular to the roll axis only fixes yaw → InputError.

    Choice: raise, naming the unobservable direction, rather than return extrinsics
    the data do not determine.
    """
    wall = roll_scan(scene="end_wall")
    obs = observability(wall.ranges, wall.beam_angles, wall.theta, TRUE_EXTRINSICS, params=OBSERVABLE)
    assert obs.singular_values[-1] < 1e-3 < 0.5 < obs.singular_values[0]
    with pytest.raises(InputError, match=r"does not constrain the extrinsics: the direction .*pitch.* is unobservable"):
        calibrate(wall.ranges, wall.beam_angles, wall.theta)


def test_single_floor_is_enough():
    """A single plane not perpendicular to the roll axis constrains all four: the roll sweeps its normal."""
    floor = roll_scan(scene="floor")
    res = calibrate(floor.ranges, floor.beam_angles, floor.theta, cell_deg=1.5)
    d_rpy, d_xyz = _errors(res.extrinsics)
    assert res.converged
    assert np.all(np.abs(d_rpy[1:]) <= ANGLE_TOL_DEG), d_rpy
    assert np.all(np.abs(d_xyz[1:]) <= TRANS_TOL_MM), d_xyz


# --------------------------------------------------------------------------- (f) observability


def test_jacobian_observability(scan):
    """(f) Of the six parameters only roll and t_x are (near) unobservable; the other four are well conditioned.

    Normalised singular values (angles × the median range): measured ≈ 1.5, 1.2, 1.1,
    0.65 | 0.010 (roll), 0 (t_x). Roll's is not exactly 0 only because the Jacobian
    freezes the normals (see the module docstring).
    """
    obs = observability(scan.ranges, scan.beam_angles, scan.theta, TRUE_EXTRINSICS)
    s, v = obs.singular_values, obs.vectors
    assert obs.names == PARAMETERS and obs.pairs > 10_000
    assert s[3] > 0.4
    assert s[5] < 1e-6 and abs(v[5, PARAMETERS.index("x")]) > 0.999
    assert s[4] < 0.03 * s[3] and abs(v[4, PARAMETERS.index("roll")]) > 0.99
    np.testing.assert_allclose(obs.jacobian[:, PARAMETERS.index("x")], 0.0, atol=1e-9)
    four = [PARAMETERS.index(p) for p in OBSERVABLE]
    s4 = np.linalg.svd(obs.jacobian[:, four], compute_uv=False)
    assert s4[-1] > 0.4 and s4[0] / s4[-1] < 5.0
