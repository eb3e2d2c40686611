"""Motion compensation (seed 004 eqs. 15–22) against analytic motions."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.errors import InputError
from pomona.geometry import quat_from_euler, quat_to_matrix
from pomona.rows.deskew import deskew
from pomona.rows.odometry import body_velocity, motion_track

R, D = 0.1, 0.66  # wheel radius, track width


def wheels_for(v, w, n):
    left, right = (v - w * D / 2) / R, (v + w * D / 2) / R
    return np.tile([left, left, right, right], (n, 1)).astype(float)


def test_wheel_speeds_to_body_velocity():
    v, w = body_velocity(wheels_for(0.5, 0.2, 3), R, D)
    np.testing.assert_allclose(v, 0.5)
    np.testing.assert_allclose(w, 0.2)
    # eq. 15: each side is the mean of its two wheels
    v2, w2 = body_velocity(np.array([[4.0, 6.0, 5.0, 5.0]]), R, D)
    assert v2[0] == pytest.approx(0.5) and w2[0] == pytest.approx(0.0)
    with pytest.raises(InputError):
        body_velocity(np.zeros((3, 2)), R, D)


def _arc_track(v, w, seconds=8.0, rate=50, lever=(0.3, 0.0, 0.489), imu=True):
    t = (np.arange(int(seconds * rate) + 1) * (1e9 / rate)).astype(np.int64)
    yaw = w * t * 1e-9
    q = np.array([quat_from_euler(0, 0, a) for a in yaw]) if imu else None
    ti = t if imu else None
    return t, motion_track(t, wheels_for(v, w, t.size), wheel_radius=R, track_width=D, lever_arm=np.array(lever),
                           imu_stamps_ns=ti, imu_quats=q)


@pytest.mark.parametrize("imu", [True, False])
def test_constant_turn_matches_the_circle(imu):
    v, w = 0.5, 0.3
    t, tr = _arc_track(v, w, imu=imu)
    rot, trans = tr.pose_at(t[-1:])
    T = t[-1] * 1e-9
    yaw = w * T
    base = np.array([v / w * np.sin(yaw), v / w * (1 - np.cos(yaw)), 0.0])  # the robot origin on its circle
    lever = np.array([0.3, 0.0, 0.489])
    expect = base + quat_to_matrix(quat_from_euler(0, 0, yaw)) @ lever - lever  # eqs. 20–21
    np.testing.assert_allclose(trans[0], expect, atol=2e-4)
    np.testing.assert_allclose(rot[0], quat_to_matrix(quat_from_euler(0, 0, yaw)), atol=1e-9)
    assert tr.planar is (not imu)


def test_imu_pitch_lifts_the_translation():
    # the robot noses up from flat to 10° while driving: the IMU's pitch puts part of v into z (eq. 18)
    n, T, v = 401, 4.0, 0.5
    t = (np.arange(n) * (T * 1e9 / (n - 1))).astype(np.int64)
    a = np.radians(10.0) / T
    q = np.array([quat_from_euler(0, -a * s * 1e-9, 0) for s in t])  # REP 103: nose up is negative pitch
    tr = motion_track(t, wheels_for(v, 0.0, n), wheel_radius=R, track_width=D, lever_arm=np.zeros(3),
                      imu_stamps_ns=t, imu_quats=q)
    _, trans = tr.pose_at(t[-1:])
    expect = [v * np.sin(a * T) / a, 0.0, v * (1 - np.cos(a * T)) / a]
    np.testing.assert_allclose(trans[0], expect, atol=1e-6)
    # a constant slope is no motion in z relative to the robot's own start frame (only differences are used)
    q2 = np.tile(quat_from_euler(0, np.radians(-10.0), 0), (n, 1))
    tr2 = motion_track(t, wheels_for(v, 0.0, n), wheel_radius=R, track_width=D, lever_arm=np.zeros(3),
                       imu_stamps_ns=t, imu_quats=q2)
    np.testing.assert_allclose(tr2.pose_at(t[-1:])[1][0], [v * T, 0, 0], atol=1e-9)


def test_deskew_puts_a_static_wall_back_in_place():
    v, w = 0.5, 0.2
    t, tr = _arc_track(v, w)
    # a static point in the frame of O3d at t_ref, seen at many earlier times from the moving O3d
    t_ref = int(t[-1])
    p_ref = np.array([3.0, 2.0, 0.1])
    beam_t = np.linspace(t[0], t[-1], 240 * 1081).astype(np.int64)  # 240 scans of 1,081 beams in 8 s
    rot, trans = tr.pose_at(beam_t)
    r_ref, t_ref_tr = tr.pose_at(np.array([t_ref]))
    world = r_ref[0] @ p_ref + t_ref_tr[0]
    seen = np.einsum("nji,nj->ni", rot, world - trans)  # R(t)^T (p_world − T(t))
    back = deskew(seen, beam_t, t_ref, tr, block=1)
    np.testing.assert_allclose(back, np.tile(p_ref, (beam_t.size, 1)), atol=1e-6)
    blocks = deskew(seen, beam_t, t_ref, tr, block=64)  # knots per 64 beams: still within the motion of a block
    assert np.abs(blocks - p_ref).max() < 0.002  # 64 beams ≈ 2 ms: ≤ 1 mm at 0.5 m/s
    assert np.abs(seen - p_ref).max() > 1.0  # without deskew the point smears over metres


def test_imu_must_span_the_wheels():
    t = (np.arange(50) * 2e7).astype(np.int64)
    with pytest.raises(InputError, match="IMU"):
        motion_track(t, wheels_for(0.1, 0, 50), wheel_radius=R, track_width=D, lever_arm=np.zeros(3),
                     imu_stamps_ns=t[:10], imu_quats=np.tile([0, 0, 0, 1.0], (10, 1)))
