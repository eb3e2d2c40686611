"""Tests of :mod:`pomona.geometry`: hand-computed answers, cross-checks against
``Pose2D`` / ``np.linalg.inv`` / scipy, and hypothesis properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation, Slerp

from pomona.geometry import (
    interp_quaternions,
    interp_series,
    matrix_to_quat,
    quat_from_euler,
    quat_multiply,
    quat_to_matrix,
    quat_to_yaw,
    se2_apply,
    se2_compose,
    se2_inverse,
    se2_matrix,
    se3_apply,
    se3_inverse,
    se3_matrix,
    slerp,
    wrap_angle,
)
from pomona.types import Pose2D

S2 = math.sqrt(0.5)
QI = np.array([0.0, 0.0, 0.0, 1.0])
QZ90 = np.array([0.0, 0.0, S2, S2])
T0 = 1_700_000_000_000_000_000  # an epoch-scale stamp in ns (beyond float64's 2**53)


def qangle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions (sign-invariant, accurate near 0)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    s = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    return 4.0 * np.arctan2(np.linalg.norm(a - s * b, axis=-1), np.linalg.norm(a + s * b, axis=-1))


def assert_same_rotation(a, b, atol=1e-9):
    """Quaternions ``a`` and ``b`` are the same rotation (q and −q are)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    assert np.all(qangle(a, b) < atol), (a, b)


unit_quats = (
    arrays(np.float64, 4, elements=st.floats(-1, 1))
    .filter(lambda q: np.linalg.norm(q) > 0.1)
    .map(lambda q: q / np.linalg.norm(q))
)


# ---------------------------------------------------------------- angles / SE(2)
class TestSE2:
    @pytest.mark.parametrize(
        ("a", "wrapped"), [(0.0, 0.0), (math.pi, -math.pi), (-math.pi, -math.pi), (3 * math.pi / 2, -math.pi / 2),
                           (-3 * math.pi / 2, math.pi / 2), (7.0, 7.0 - 2 * math.pi), (4 * math.pi + 0.1, 0.1)]
    )
    def test_wrap_angle(self, a, wrapped):
        assert float(wrap_angle(a)) == pytest.approx(wrapped, abs=1e-12)

    def test_wrap_angle_array(self):
        out = wrap_angle(np.array([0.5, 2 * math.pi + 0.5, -2 * math.pi + 0.5]))
        np.testing.assert_allclose(out, [0.5, 0.5, 0.5])

    def test_se2_matrix(self):
        np.testing.assert_allclose(se2_matrix(1.0, 2.0, math.pi / 2), [[0, -1, 1], [1, 0, 2], [0, 0, 1]], atol=1e-12)

    def test_compose_by_hand(self):
        out = se2_compose([1.0, 2.0, math.pi / 2], [1.0, 0.0, math.pi / 2])
        np.testing.assert_allclose(out[:2], [1.0, 3.0], atol=1e-12)
        assert abs(math.remainder(out[2] - math.pi, 2 * math.pi)) < 1e-12

    def test_inverse_by_hand(self):
        np.testing.assert_allclose(se2_inverse([1.0, 2.0, math.pi / 2]), [-2.0, 1.0, -math.pi / 2], atol=1e-12)

    def test_apply_by_hand(self):
        out = se2_apply([1.0, 2.0, math.pi / 2], [[1.0, 0.0], [0.0, 1.0]])
        np.testing.assert_allclose(out, [[1.0, 3.0], [0.0, 2.0]], atol=1e-12)

    def test_vectorised_matches_pose2d(self):
        rng = np.random.default_rng(0)
        a = rng.uniform([-5, -5, -4], [5, 5, 4], size=(20, 3))
        b = rng.uniform([-5, -5, -4], [5, 5, 4], size=(20, 3))
        comp = se2_compose(a, b)
        inv = se2_inverse(a)
        assert comp.shape == inv.shape == (20, 3)
        for i in range(20):
            pa, pb = Pose2D(*a[i]), Pose2D(*b[i])
            c, n = pa.compose(pb), pa.inverse()
            np.testing.assert_allclose(comp[i, :2], [c.x, c.y], atol=1e-12)
            np.testing.assert_allclose(inv[i, :2], [n.x, n.y], atol=1e-12)
            assert abs(math.remainder(comp[i, 2] - c.theta, 2 * math.pi)) < 1e-12
            assert abs(math.remainder(inv[i, 2] - n.theta, 2 * math.pi)) < 1e-12
            pts = rng.normal(size=(3, 2))
            np.testing.assert_allclose(se2_apply(a[i], pts), pa.apply(pts), atol=1e-12)

    def test_compose_matches_matrix_product(self):
        a, b = np.array([0.3, -1.2, 2.5]), np.array([-4.0, 0.7, -1.9])
        c = se2_compose(a, b)
        np.testing.assert_allclose(se2_matrix(*c), se2_matrix(*a) @ se2_matrix(*b), atol=1e-12)
        assert -math.pi <= c[2] < math.pi

    def test_headings_are_wrapped(self):
        assert se2_compose([0, 0, 3.0], [0, 0, 1.0])[2] == pytest.approx(4.0 - 2 * math.pi)
        assert se2_compose([0, 0, -3.0], [0, 0, -1.0])[2] == pytest.approx(2 * math.pi - 4.0)
        assert se2_inverse([0, 0, -math.pi])[2] == pytest.approx(-math.pi)  # π wraps to −π

    def test_compose_broadcasts_one_against_many(self):
        many = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
        out = se2_compose([0.0, 0.0, math.pi / 2], many)
        np.testing.assert_allclose(out, [[0.0, 1.0, math.pi / 2], [-1.0, 0.0, math.pi / 2]], atol=1e-12)

    @settings(max_examples=200, deadline=None)
    @given(arrays(np.float64, 3, elements=st.floats(-100, 100)))
    def test_property_compose_with_inverse_is_identity(self, p):
        for ident in (se2_compose(p, se2_inverse(p)), se2_compose(se2_inverse(p), p)):
            np.testing.assert_allclose(ident[:2], [0.0, 0.0], atol=1e-9)
            assert abs(math.remainder(ident[2], 2 * math.pi)) < 1e-9


# ---------------------------------------------------------------- quaternions
class TestQuaternions:
    def test_quat_to_matrix_90_about_z(self):
        np.testing.assert_allclose(quat_to_matrix(QZ90), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)

    def test_quat_to_matrix_180_about_x(self):
        np.testing.assert_allclose(quat_to_matrix([1.0, 0, 0, 0]), np.diag([1.0, -1.0, -1.0]), atol=1e-12)

    def test_quat_to_matrix_stack(self):
        out = quat_to_matrix(np.stack([QI, QZ90]))
        assert out.shape == (2, 3, 3)
        np.testing.assert_allclose(out[0], np.eye(3), atol=1e-12)

    def test_matrix_to_quat_w_non_negative(self):
        # −q and q are the same rotation: the result must be the w ≥ 0 one
        rots = Rotation.from_quat(np.array([[0.1, 0.2, 0.3, -0.9], [0.5, -0.5, 0.5, -0.5], [0, 0, -S2, -S2]]))
        q = matrix_to_quat(rots.as_matrix())
        assert q.shape == (3, 4)
        assert np.all(q[:, 3] >= 0)
        np.testing.assert_allclose(q[2], QZ90, atol=1e-12)
        np.testing.assert_allclose(quat_to_matrix(q), rots.as_matrix(), atol=1e-12)

    def test_matrix_to_quat_single(self):
        q = matrix_to_quat(np.array([[0, -1.0, 0], [1, 0, 0], [0, 0, 1]]))
        np.testing.assert_allclose(q, QZ90, atol=1e-12)

    def test_quat_multiply_by_hand(self):
        # two 90° turns about z make 180° about z
        np.testing.assert_allclose(quat_multiply(QZ90, QZ90), [0, 0, 1, 0], atol=1e-12)
        # Hamilton basis: i·j = k, j·i = −k
        i, j = np.array([1.0, 0, 0, 0]), np.array([0, 1.0, 0, 0])
        np.testing.assert_allclose(quat_multiply(i, j), [0, 0, 1, 0])
        np.testing.assert_allclose(quat_multiply(j, i), [0, 0, -1, 0])
        np.testing.assert_allclose(quat_multiply(i, i), [0, 0, 0, -1])

    def test_quat_multiply_matches_scipy(self):
        ra, rb = Rotation.random(50, random_state=1), Rotation.random(50, random_state=2)
        out = quat_multiply(ra.as_quat(), rb.as_quat())
        assert out.shape == (50, 4)
        assert_same_rotation(out, (ra * rb).as_quat())
        # and as matrices: R(a ⊗ b) = R(a) R(b)
        np.testing.assert_allclose(quat_to_matrix(out), ra.as_matrix() @ rb.as_matrix(), atol=1e-12)

    def test_quat_multiply_broadcasts(self):
        many = Rotation.random(5, random_state=3).as_quat()
        out = quat_multiply(QZ90, many)
        assert out.shape == (5, 4)
        assert_same_rotation(out, (Rotation.from_quat(QZ90) * Rotation.from_quat(many)).as_quat())

    def test_quat_from_euler_single_axes(self):
        np.testing.assert_allclose(quat_from_euler(0, 0, math.pi / 2), QZ90, atol=1e-12)
        np.testing.assert_allclose(quat_from_euler(math.pi / 2, 0, 0), [S2, 0, 0, S2], atol=1e-12)
        np.testing.assert_allclose(quat_from_euler(0, math.pi / 2, 0), [0, S2, 0, S2], atol=1e-12)

    @pytest.mark.parametrize(("roll", "pitch", "yaw"), [(0.1, 0.2, 0.3), (-1.0, 0.5, 2.5), (2.0, -1.2, -3.0)])
    def test_quat_from_euler_matches_ros_formula(self, roll, pitch, yaw):
        # tf's quaternion_from_euler (RPY = extrinsic X, Y, Z), written out
        cr, sr = math.cos(roll / 2), math.sin(roll / 2)
        cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
        cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
        expected = [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ]
        assert_same_rotation(quat_from_euler(roll, pitch, yaw), expected, atol=1e-7)
        # the matrix is Rz(yaw) Ry(pitch) Rx(roll)
        rz = Rotation.from_rotvec([0, 0, yaw]).as_matrix()
        ry = Rotation.from_rotvec([0, pitch, 0]).as_matrix()
        rx = Rotation.from_rotvec([roll, 0, 0]).as_matrix()
        np.testing.assert_allclose(quat_to_matrix(quat_from_euler(roll, pitch, yaw)), rz @ ry @ rx, atol=1e-12)

    @pytest.mark.parametrize("yaw", [0.0, 0.7, -2.9, 3.1])
    def test_quat_to_yaw_roundtrip(self, yaw):
        assert float(quat_to_yaw(quat_from_euler(0.3, -0.4, yaw))) == pytest.approx(yaw)
        # sign of the quaternion does not matter
        assert float(quat_to_yaw(-quat_from_euler(0.3, -0.4, yaw))) == pytest.approx(yaw)

    def test_quat_to_yaw_vectorised(self):
        q = np.stack([QI, QZ90, [0, 0, 1.0, 0]])
        np.testing.assert_allclose(np.abs(quat_to_yaw(q)), [0.0, math.pi / 2, math.pi], atol=1e-12)


# ---------------------------------------------------------------- SE(3)
class TestSE3:
    def test_se3_matrix(self):
        m = se3_matrix([1.0, 2.0, 3.0], QZ90)
        np.testing.assert_allclose(m, [[0, -1, 0, 1], [1, 0, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]], atol=1e-12)

    def test_se3_inverse_by_hand(self):
        inv = se3_inverse(se3_matrix([1.0, 2.0, 3.0], QZ90))
        np.testing.assert_allclose(inv, [[0, 1, 0, -2], [-1, 0, 0, 1], [0, 0, 1, -3], [0, 0, 0, 1]], atol=1e-12)

    def test_se3_inverse_matches_linalg_inv_on_a_stack(self):
        rots = Rotation.random(10, random_state=4)
        t = np.random.default_rng(4).normal(size=(10, 3)) * 10
        m = np.tile(np.eye(4), (10, 1, 1))
        m[:, :3, :3] = rots.as_matrix()
        m[:, :3, 3] = t
        inv = se3_inverse(m)
        assert inv.shape == (10, 4, 4)
        np.testing.assert_allclose(inv, np.linalg.inv(m), atol=1e-12)
        np.testing.assert_allclose(inv @ m, np.tile(np.eye(4), (10, 1, 1)), atol=1e-12)

    def test_se3_apply_by_hand(self):
        m = se3_matrix([1.0, 2.0, 3.0], QZ90)
        out = se3_apply(m, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
        np.testing.assert_allclose(out, [[1.0, 3.0, 3.0], [0.0, 2.0, 3.0], [1.0, 2.0, 3.0]], atol=1e-12)

    def test_se3_apply_matches_homogeneous_product(self):
        m = se3_matrix([0.5, -1.0, 2.0], Rotation.random(random_state=5).as_quat())
        pts = np.random.default_rng(5).normal(size=(7, 3))
        expected = (m @ np.column_stack((pts, np.ones(7))).T).T[:, :3]
        np.testing.assert_allclose(se3_apply(m, pts), expected, atol=1e-12)

    @settings(max_examples=100, deadline=None)
    @given(unit_quats, arrays(np.float64, 3, elements=st.floats(-100, 100)))
    def test_property_inverse_composes_to_identity(self, q, t):
        m = se3_matrix(t, q)
        np.testing.assert_allclose(se3_inverse(m) @ m, np.eye(4), atol=1e-9)
        np.testing.assert_allclose(m @ se3_inverse(m), np.eye(4), atol=1e-9)


# ---------------------------------------------------------------- interp_series
class TestInterpSeries:
    def test_halfway_at_epoch_scale_is_exact(self):
        t = np.array([T0, T0 + 1_000_000_000], dtype=np.int64)
        out = interp_series(np.array([T0 + 500_000_000], dtype=np.int64), t, [10.0, 20.0])
        assert out[0] == 15.0  # exactly, not approximately

    def test_one_nanosecond_resolution_at_epoch_scale(self):
        # float64 cannot tell T0 from T0 + 1; interpolation must still see the 1 ns
        t = np.array([T0, T0 + 4], dtype=np.int64)
        out = interp_series(np.array([T0 + 1, T0 + 2, T0 + 3], dtype=np.int64), t, [0.0, 4.0])
        np.testing.assert_array_equal(out, [1.0, 2.0, 3.0])

    def test_known_values_inside(self):
        t = np.array([0, 10, 30], dtype=np.int64)
        out = interp_series([0, 5, 10, 20, 30], t, [0.0, 1.0, 5.0])
        np.testing.assert_allclose(out, [0.0, 0.5, 1.0, 3.0, 5.0])

    def test_clamped_outside(self):
        t = np.array([T0, T0 + 10], dtype=np.int64)
        out = interp_series(np.array([T0 - 1_000, T0 + 20], dtype=np.int64), t, [1.0, 3.0])
        np.testing.assert_array_equal(out, [1.0, 3.0])

    def test_extrapolate(self):
        t = np.array([T0, T0 + 10, T0 + 20], dtype=np.int64)
        out = interp_series(np.array([T0 - 10, T0 + 30], dtype=np.int64), t, [1.0, 2.0, 4.0], extrapolate=True)
        np.testing.assert_allclose(out, [0.0, 6.0])

    def test_vector_values(self):
        t = np.array([0, 10], dtype=np.int64)
        vals = np.array([[0.0, 10.0, -1.0], [1.0, 20.0, 1.0]])
        out = interp_series([2, 5, 15], t, vals)
        assert out.shape == (3, 3)
        np.testing.assert_allclose(out, [[0.2, 12.0, -0.6], [0.5, 15.0, 0.0], [1.0, 20.0, 1.0]])

    def test_scalar_query(self):
        out = interp_series(5, np.array([0, 10]), [0.0, 2.0])
        assert np.shape(out) == ()
        assert float(out) == 1.0

    def test_repeated_stamps_in_the_middle(self):
        # a step at t = 10: left of it interpolate towards 1, right of it from 5
        t = np.array([0, 10, 10, 20], dtype=np.int64)
        out = interp_series([5, 10, 15], t, [0.0, 1.0, 5.0, 6.0])
        np.testing.assert_allclose(out, [0.5, 5.0, 5.5])
        assert np.all(np.isfinite(out))

    def test_repeated_stamps_at_the_end_clamp_to_last_value(self):
        t = np.array([0, 10, 10], dtype=np.int64)
        out = interp_series([5, 10, 15], t, [0.0, 1.0, 5.0])
        # at and beyond a repeated last stamp the series holds its last value,
        # as it does for a repeated stamp in the middle (right-continuous)
        np.testing.assert_allclose(out, [0.5, 5.0, 5.0])

    def test_repeated_stamps_at_the_start(self):
        t = np.array([0, 0, 10], dtype=np.int64)
        out = interp_series([-5, 0, 5], t, [7.0, 0.0, 1.0])
        np.testing.assert_allclose(out, [7.0, 0.0, 0.5])

    def test_single_sample(self):
        out = interp_series([-5, 0, 100], np.array([T0]), [[1.0, 2.0]])
        np.testing.assert_array_equal(out, [[1.0, 2.0]] * 3)

    def test_unsigned_stamps(self):
        t = np.array([T0, T0 + 10], dtype=np.uint64)
        out = interp_series(np.array([T0 - 5, T0 + 5, T0 + 15], dtype=np.uint64), t, [1.0, 3.0])
        np.testing.assert_array_equal(out, [1.0, 2.0, 3.0])

    def test_unsorted_raises(self):
        with pytest.raises(ValueError, match="non-decreasing"):
            interp_series([1], np.array([0, 10, 5]), [0.0, 1.0, 2.0])

    def test_empty_and_mismatched_raise(self):
        with pytest.raises(ValueError):
            interp_series([1], np.array([], dtype=np.int64), [])
        with pytest.raises(ValueError, match="values"):
            interp_series([1], np.array([0, 10]), [0.0, 1.0, 2.0])

    @settings(max_examples=100, deadline=None)
    @given(
        st.lists(st.integers(-10**12, 10**12), min_size=1, max_size=20).map(sorted),
        st.lists(st.integers(-2 * 10**12, 2 * 10**12), min_size=1, max_size=10),
    )
    def test_property_clamped_result_within_value_range(self, stamps, queries):
        t = np.array(stamps, dtype=np.int64) + T0
        vals = np.sin(np.arange(t.size, dtype=float))
        out = interp_series(np.array(queries, dtype=np.int64) + T0, t, vals)
        assert out.shape == (len(queries),)
        assert np.all(np.isfinite(out))
        assert np.all(out >= vals.min() - 1e-12) and np.all(out <= vals.max() + 1e-12)


# ---------------------------------------------------------------- slerp
class TestSlerp:
    def test_endpoints(self):
        q1 = Rotation.from_rotvec([0.3, -1.0, 0.5]).as_quat()
        np.testing.assert_allclose(slerp(QI, q1, 0.0), QI, atol=1e-12)
        np.testing.assert_allclose(slerp(QI, q1, 1.0), q1, atol=1e-12)

    def test_halfway_about_z_is_45_degrees(self):
        out = slerp(QI, QZ90, 0.5)
        c, s = math.cos(math.pi / 8), math.sin(math.pi / 8)
        np.testing.assert_allclose(out, [0, 0, s, c], atol=1e-12)
        assert float(quat_to_yaw(out)) == pytest.approx(math.pi / 4)

    def test_short_way_round(self):
        # −QZ90 is the same rotation: halfway must still be 45°, not 135° the long way
        out = slerp(QI, -QZ90, 0.5)
        assert float(qangle(out, QI)) == pytest.approx(math.pi / 4)
        assert abs(float(quat_to_yaw(out))) == pytest.approx(math.pi / 4)

    def test_short_way_round_near_180(self):
        # 170° about z to −170° about z is 20° apart through ±180°
        q0 = Rotation.from_rotvec([0, 0, math.radians(170)]).as_quat()
        q1 = Rotation.from_rotvec([0, 0, math.radians(-170)]).as_quat()
        out = slerp(q0, q1, 0.5)
        assert abs(float(quat_to_yaw(out))) == pytest.approx(math.pi)

    def test_identical_quaternions(self):
        np.testing.assert_allclose(slerp(QZ90, QZ90, 0.3), QZ90, atol=1e-12)
        assert_same_rotation(slerp(QZ90, -QZ90, 0.3), QZ90)

    def test_broadcast_over_pairs(self):
        q0 = np.stack([QI, QI, QZ90])
        q1 = np.stack([QZ90, QZ90, QI])
        out = slerp(q0, q1, np.array([0.0, 0.5, 0.5]))
        assert out.shape == (3, 4)
        np.testing.assert_allclose(quat_to_yaw(out), [0.0, math.pi / 4, math.pi / 4], atol=1e-12)

    @pytest.mark.parametrize("n", [3, 4, 5])
    def test_many_fractions_of_one_pair(self, n):
        # one pair, n fractions → n quaternions (n = 4 once gave a single wrong quaternion)
        w = np.linspace(0.0, 1.0, n)
        out = slerp(QI, QZ90, w)
        assert out.shape == (n, 4)
        np.testing.assert_allclose(quat_to_yaw(out), w * math.pi / 2, atol=1e-12)

    def test_one_to_many(self):
        q1 = Rotation.from_rotvec([[0, 0, 1.0], [0, 1.0, 0], [1.0, 0, 0]]).as_quat()
        out = slerp(QI, q1, np.array([0.5, 0.5, 0.5]))
        expected = Rotation.from_rotvec([[0, 0, 0.5], [0, 0.5, 0], [0.5, 0, 0]]).as_quat()
        np.testing.assert_allclose(out, expected, atol=1e-12)

    def test_matches_scipy_slerp(self):
        r = Rotation.random(2, random_state=7)
        w = np.linspace(0, 1, 11)
        ref = Slerp([0.0, 1.0], r)(w).as_quat()
        out = slerp(np.tile(r[0].as_quat(), (11, 1)), np.tile(r[1].as_quat(), (11, 1)), w)
        assert_same_rotation(out, ref)

    @settings(max_examples=200, deadline=None)
    @given(unit_quats, unit_quats, st.floats(0.0, 1.0))
    def test_property_unit_norm_and_angle_proportional(self, q0, q1, w):
        out = slerp(q0, q1, w)
        assert out.shape == (4,)
        assert np.linalg.norm(out) == pytest.approx(1.0, abs=1e-9)
        total = float(qangle(q0, q1))  # in [0, π]: the short way
        assert float(qangle(q0, out)) == pytest.approx(w * total, abs=1e-6)
        assert float(qangle(out, q1)) == pytest.approx((1 - w) * total, abs=1e-6)


# ---------------------------------------------------------------- interp_quaternions
class TestInterpQuaternions:
    def test_matches_scipy_slerp_at_epoch_scale(self):
        rots = Rotation.random(5, random_state=8)
        t = T0 + np.array([0, 100, 250, 400, 1000], dtype=np.int64)
        tq = T0 + np.array([0, 50, 100, 175, 399, 700, 1000], dtype=np.int64)
        ref = Slerp((t - T0).astype(float), rots)((tq - T0).astype(float)).as_quat()
        out = interp_quaternions(tq, t, rots.as_quat())
        assert out.shape == (7, 4)
        assert_same_rotation(out, ref)

    def test_halfway_about_z(self):
        out = interp_quaternions(np.array([T0 + 5]), np.array([T0, T0 + 10]), np.stack([QI, QZ90]))
        assert float(quat_to_yaw(out[0])) == pytest.approx(math.pi / 4)

    def test_clamps_outside(self):
        q = np.stack([QI, QZ90])
        out = interp_quaternions(np.array([T0 - 100, T0 + 1000]), np.array([T0, T0 + 10]), q)
        assert_same_rotation(out, q)

    def test_repeated_stamps_are_a_step(self):
        # a repeated stamp is a step, as in interp_series: the left side ends at the earlier
        # sample (45°), from the stamp on the later one (90°) holds
        qz45 = Rotation.from_rotvec([0, 0, math.pi / 4]).as_quat()
        q = np.stack([QI, qz45, QZ90, QI])
        t = np.array([0, 10, 10, 20], dtype=np.int64)
        out = interp_quaternions([5, 10, 15], t, q)
        np.testing.assert_allclose(quat_to_yaw(out), [math.pi / 8, math.pi / 2, math.pi / 4], atol=1e-9)

    def test_unsigned_stamps(self):
        q = np.stack([QI, QZ90])
        t = np.array([T0, T0 + 10], dtype=np.uint64)
        out = interp_quaternions(np.array([T0 - 5, T0 + 5], dtype=np.uint64), t, q)
        np.testing.assert_allclose(quat_to_yaw(out), [0.0, math.pi / 4], atol=1e-9)

    def test_all_stamps_equal(self):
        out = interp_quaternions([0, 5], np.array([3, 3]), np.stack([QI, QZ90]))
        assert_same_rotation(out, np.stack([QZ90, QZ90]))

    def test_single_sample(self):
        out = interp_quaternions([1, 2, 3], np.array([0]), QZ90[None])
        assert_same_rotation(out, np.tile(QZ90, (3, 1)))

    def test_unsorted_raises(self):
        with pytest.raises(ValueError, match="non-decreasing"):
            interp_quaternions([1], np.array([0, 10, 5]), np.tile(QI, (3, 1)))


def test_rect_distance_is_signed_and_hand_computable():
    """Rectangle 2 × 1 (half 1, 0.5): outside along x, at a corner, on the edge, inside (negative)."""
    from pomona.geometry import rect_distance

    d = rect_distance(np.array([[3.0, 0.0], [4.0, 4.5], [1.0, 0.2], [0.0, 0.0], [0.9, 0.0]]), 1.0, 0.5)
    np.testing.assert_allclose(d, [2.0, 5.0, 0.0, -0.5, -0.1])


def test_rot_x_is_right_handed_and_broadcasts():
    from pomona.geometry import rot_x

    np.testing.assert_allclose(rot_x(np.pi / 2) @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], atol=1e-12)
    r = rot_x(np.array([0.0, 0.3, -1.2]))
    assert r.shape == (3, 3, 3)
    np.testing.assert_allclose(np.einsum("nij,nkj->nik", r, r), np.tile(np.eye(3), (3, 1, 1)), atol=1e-12)
