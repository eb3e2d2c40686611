"""The rolling 2D lidar of seed 004: servo angle, encoder, wheels, and the geometry of the recorded bag."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pomona.geometry import interp_quaternions, interp_series, quat_from_euler, quat_to_matrix
from pomona.io.reader import open_recording
from pomona.sim import labels
from pomona.sim.recorder import ROLLING_TOPICS, TOPICS, Simulation, simulate
from pomona.sim.rolling import (
    WHEEL_NAMES,
    ServoProfile,
    base_motion_from_wheels,
    beam_points,
    encoder_samples,
    extrinsics,
    laser_in_mount,
    rot_x,
    wheel_speeds,
)
from pomona.sim.scenario import RollingConfig, load_scenario
from tests.sim.conftest import make_scenario

DEG = np.pi / 180
NOISE_FREE = ["range_noise_std=0", "mixed_pixel_prob=0", "dropout_rate=0"]


def servo(**kw) -> ServoProfile:
    return ServoProfile(RollingConfig(**kw))


# ---------------------------------------------------------------- servo angle (pure)
def test_sweep_is_a_triangle_wave_from_minus_half_phi():
    s = servo()  # seed 004: φ = 60°, ω = 7.5°/s
    t = np.array([0.0, 2.0, 4.0, 8.0, 10.0, 12.0, 16.0, 20.0, 24.0])
    np.testing.assert_allclose(s.angle(t) / DEG, [-30, -15, 0, 30, 15, 0, -30, 0, 30], atol=1e-9)
    np.testing.assert_allclose(s.rate(np.array([1.0, 9.0, 17.0])) / DEG, [7.5, -7.5, 7.5])
    assert s.sweep_period == pytest.approx(8.0)  # seed Eq. (3): T = φ / ω
    np.testing.assert_allclose(s.sweep_ends(50.0), [8, 16, 24, 32, 40, 48])
    np.testing.assert_allclose(s.sweep_ends(8.0), [8.0])
    assert s.sweep_ends(7.9).size == 0


def test_sweep_start_angle_and_direction():
    s = servo(start_angle_deg=10.0, start_direction="down")
    np.testing.assert_allclose(s.angle(np.array([0.0, 2.0])) / DEG, [10.0, -5.0], atol=1e-9)
    # reaches -30° after 40/7.5 s, then goes up
    t_low = 40 / 7.5
    assert s.angle(t_low) / DEG == pytest.approx(-30.0)
    assert s.angle(6.0) / DEG == pytest.approx(-30.0 + 7.5 * (6.0 - t_low))
    np.testing.assert_allclose(s.sweep_ends(20.0), [t_low, t_low + 8.0])
    up = servo(start_angle_deg=10.0)
    np.testing.assert_allclose(up.sweep_ends(20.0), [20 / 7.5, 20 / 7.5 + 8.0, 20 / 7.5 + 16.0])
    top = servo(start_angle_deg=30.0)  # at the top going "up": it turns at once (t = 0 is no sweep end)
    assert top.angle(1.0) / DEG == pytest.approx(22.5)
    np.testing.assert_allclose(top.sweep_ends(17.0), [8.0, 16.0])
    other = servo(phi_deg=30.0, omega_deg_s=60.0)  # seed §3.2.3's C16-like combination
    np.testing.assert_allclose(other.sweep_ends(2.0), [0.5, 1.0, 1.5, 2.0])
    assert other.angle(0.75) / DEG == pytest.approx(0.0)


def test_revolve_turns_continuously():
    s = servo(mode="revolve", omega_deg_s=27.5)  # seed §3.1.1 calibration run
    rev = 360 / 27.5
    np.testing.assert_allclose(s.angle(np.array([0.0, 1.0, rev, 1.5 * rev])) / DEG, [0, 27.5, 360, 540])
    np.testing.assert_allclose(s.sweep_ends(14.0), [rev / 2, rev])  # ends of the half revolutions
    np.testing.assert_allclose(s.rate(np.array([0.0, 9.0])) / DEG, [27.5, 27.5])
    back = servo(mode="revolve", omega_deg_s=27.5, start_angle_deg=90.0, start_direction="down")
    assert back.angle(2.0) / DEG == pytest.approx(90.0 - 55.0)


def test_config_is_validated():
    with pytest.raises(ValueError, match="outside the sweep"):
        RollingConfig(start_angle_deg=31.0)
    with pytest.raises(ValueError, match="encoder_phase_s"):
        RollingConfig(encoder_phase_s=0.006)
    with pytest.raises(ValueError, match="rpy_deg"):
        make_scenario(rolling={}, lidar={"rpy_deg": [0.0, 5.0, 0.0]})
    assert RollingConfig(mode="revolve", start_angle_deg=400.0).start_angle_deg == 400.0


# ---------------------------------------------------------------- encoder (pure)
def test_encoder_clock_offset_jitter_and_quantisation():
    cfg = RollingConfig(encoder_phase_s=0.0013)
    s = ServoProfile(cfg)
    enc = encoder_samples(cfg, s, 60.0, np.random.default_rng(0))
    n = enc.true_time.size
    assert n == 10800  # 180 Hz × 60 s (the last sample at 59.9957 s plus 2 ms still fits)
    np.testing.assert_allclose(enc.true_time, np.arange(n) / 180 + 0.0013, atol=1e-12)
    lag = enc.stamp - enc.true_time
    assert lag.mean() == pytest.approx(0.002, abs=4 * 0.0003 / np.sqrt(n))
    assert lag.std() == pytest.approx(0.0003, rel=0.05)
    assert np.all(np.diff(enc.stamp) > 0)
    np.testing.assert_allclose(enc.true_angle, s.angle(enc.true_time))
    q = 0.08 * DEG  # seed Table 1
    steps = enc.measured_angle / q
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)
    err = enc.measured_angle - enc.true_angle
    assert np.max(np.abs(err)) <= q / 2 + 1e-12
    assert np.std(err) == pytest.approx(q / np.sqrt(12), rel=0.1)  # uniform quantisation error
    exact = RollingConfig(encoder_jitter_s=0.0, encoder_offset_s=0.0, encoder_resolution_deg=0.0)
    e2 = encoder_samples(exact, ServoProfile(exact), 1.0, np.random.default_rng(0))
    np.testing.assert_array_equal(e2.stamp, e2.true_time)
    np.testing.assert_array_equal(e2.measured_angle, e2.true_angle)


def test_encoder_stream_is_its_own():
    cfg = RollingConfig()
    a = encoder_samples(cfg, ServoProfile(cfg), 2.0, np.random.default_rng(1))
    b = encoder_samples(cfg, ServoProfile(cfg), 4.0, np.random.default_rng(1))
    np.testing.assert_array_equal(a.stamp, b.stamp[: a.stamp.size])  # a longer run starts the same


# ---------------------------------------------------------------- geometry (pure)
def test_beam_point_formula_and_sign_convention():
    # θ > 0 is right-handed about +x: the left beam (a = 90°) goes up
    np.testing.assert_allclose(beam_points(2.0, np.pi / 2, np.pi / 2), [[0.0, 0.0, 2.0]], atol=1e-12)
    np.testing.assert_allclose(beam_points(2.0, -np.pi / 2, np.pi / 6), [[0.0, -np.sqrt(3), -1.0]], atol=1e-12)
    np.testing.assert_allclose(beam_points(3.0, 0.0, 1.0), [[3.0, 0.0, 0.0]], atol=1e-12)  # on the roll axis
    rng = np.random.default_rng(0)
    cfg = RollingConfig()
    r_c, t_c = extrinsics(cfg)
    np.testing.assert_allclose(r_c, quat_to_matrix(quat_from_euler(0.0, 0.46 * DEG, -0.45 * DEG)))
    r, a, th = rng.uniform(0.1, 20, 50), rng.uniform(-2.3, 2.3, 50), rng.uniform(-3, 3, 50)
    pts = beam_points(r, a, th, r_c, t_c)
    lt, lr = laser_in_mount(th, r_c, t_c)  # the laser's pose in laser_mount
    d = np.column_stack((r * np.cos(a), r * np.sin(a), np.zeros(50)))
    np.testing.assert_allclose(pts, lt + np.einsum("nij,nj->ni", lr, d), atol=1e-12)
    np.testing.assert_allclose(pts, np.einsum("nij,nj->ni", rot_x(th), d @ r_c.T + t_c), atol=1e-12)


def test_wheel_speeds_invert_to_v_and_omega():
    w = wheel_speeds(0.5, 0.2, 0.66, 0.1)
    np.testing.assert_allclose(w, [4.34, 4.34, 5.66, 5.66])  # rim speeds 0.5 ∓ 0.066 m/s over 0.1 m
    for v, om in ((0.5, 0.0), (0.2, -0.3), (0.0, 0.8), (-0.4, 0.1)):
        assert base_motion_from_wheels(wheel_speeds(v, om, 0.66, 0.125), 0.66, 0.125) == pytest.approx((v, om), abs=1e-12)
    noisy = wheel_speeds(0.5, 0.0, 0.66, 0.1, rel_noise=[0.01, -0.01, 0.02, 0.0])
    np.testing.assert_allclose(noisy, [5.05, 4.95, 5.1, 5.0])


# ---------------------------------------------------------------- recordings
def _room(**kw):
    """A tiny empty room (inner faces x = ±2.95, y = ±2.45, walls 2.4 m), a rolling Lakibeam1."""
    base = dict(
        room={"x_min": -3, "y_min": -2.5, "x_max": 3, "y_max": 2.5, "thickness": 0.1, "height": 2.4},
        robot={"mode": "static", "start": [0.4, -0.3, 25.0], "size": [0.97, 0.78, 0.36], "track_width": 0.66},
        lidar={"profile": "lakibeam1", "xyz": [0.3, 0.0, 0.489], "chunks": 40, "set": NOISE_FREE},
        rolling={"mode": "revolve", "omega_deg_s": 90.0},
        duration=2.0,
    )
    base.update(kw)
    return make_scenario(**base)


def _read(path: Path) -> dict:
    with open_recording(path) as rec:
        out = {
            "topics": {name: info.msgtype for name, info in rec.topics.items()},
            "scans": list(rec.scans("/scan")),
            "beams": [m.msg for m in rec.messages("/truth/beams")],
            "servo": list(rec.joint_states("/servo")),
            "truth_servo": list(rec.joint_states("/truth/servo")),
            "wheels": list(rec.joint_states("/wheels")),
            "poses": [m.msg for m in rec.messages("/truth/pose")],
            "extrinsics": [m.msg for m in rec.messages("/truth/extrinsics")],
            "static": list(rec.transforms("/tf_static")),
            "log": [(m.topic, m.log_time_ns, m.msg) for m in rec.messages(["/servo", "/truth/servo", "/wheels"])],
            "all_log": [m.log_time_ns for m in rec.messages()],
        }
    return out


def _stamp(h) -> int:
    return h.stamp.sec * 1_000_000_000 + h.stamp.nanosec


def _world_points(bag: dict, angles: str = "truth", use_extrinsics: bool = True, with_base: bool = False):
    """Every beam of every scan in ``map``: θ interpolated at the beam's time, the formula of pomona.sim.rolling.

    Returns points, labels and ranges of the returns (and ``with_base``: the base position at each beam's time).
    """
    mount = next(tf for tf in bag["static"] if tf.child_frame == "laser_mount")
    assert mount.parent_frame == "base_link"
    m_t = np.asarray(mount.pose.position)
    np.testing.assert_allclose(mount.pose.quaternion, [0, 0, 0, 1])
    ext = bag["extrinsics"][0]
    assert (ext.header.frame_id, ext.child_frame_id) == ("laser_mount_rolled", "laser")
    tr, q = ext.transform.translation, ext.transform.rotation
    r_c = quat_to_matrix(np.array([q.x, q.y, q.z, q.w])) if use_extrinsics else np.eye(3)
    t_c = np.array([tr.x, tr.y, tr.z]) if use_extrinsics else np.zeros(3)
    js = bag["truth_servo"] if angles == "truth" else bag["servo"]
    js_t = np.array([j.stamp_ns for j in js], np.int64)
    js_th = np.array([j.position[0] for j in js])
    p_t = np.array([_stamp(p.header) for p in bag["poses"]], np.int64)
    p_pos = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in bag["poses"]])
    p_q = np.array([[p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z, p.pose.orientation.w]
                    for p in bag["poses"]])
    pts, labs, rng, bases = [], [], [], []
    for scan, beams in zip(bag["scans"], bag["beams"]):
        i = np.arange(scan.n_beams)
        tb = scan.stamp_ns + np.round(i * scan.time_increment * 1e9).astype(np.int64)
        th = interp_series(tb, js_t, js_th)
        a = scan.angle_min + i * scan.angle_increment
        r = scan.ranges.astype(float)
        ok = np.isfinite(r)
        p3d = beam_points(r[ok], a[ok], th[ok], r_c, t_c)
        pos = interp_series(tb[ok], p_t, p_pos)
        rot = quat_to_matrix(interp_quaternions(tb[ok], p_t, p_q)).reshape(-1, 3, 3)
        pts.append(pos + np.einsum("nij,nj->ni", rot, m_t + p3d))
        labs.append(np.asarray(beams.label)[ok])
        rng.append(r[ok])
        bases.append(pos)
    out = np.vstack(pts), np.concatenate(labs), np.concatenate(rng)
    return (*out, np.vstack(bases)) if with_base else out


def _wall_distance(p: np.ndarray, hx: float = 2.95, hy: float = 2.45, top: float = 2.4) -> np.ndarray:
    return np.min(np.column_stack((np.abs(np.abs(p[:, 0]) - hx), np.abs(np.abs(p[:, 1]) - hy), np.abs(p[:, 2] - top))),
                  axis=1)


@pytest.fixture(scope="module")
def room_bag(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("rolling") / "room.mcap"
    simulate(_room(), 3, out)
    return _read(out)


def test_room_bag_topics_and_stamps(room_bag):
    bag = room_bag
    assert bag["topics"] == {**TOPICS, **ROLLING_TOPICS}
    # 180 Hz encoder over 2 s, JointState layout, log time = header stamp
    assert len(bag["servo"]) == len(bag["truth_servo"]) == 360
    assert all(j.names == ("lidar_roll",) for j in bag["servo"] + bag["truth_servo"])
    for topic, log_ns, msg in bag["log"]:
        assert log_ns == _stamp(msg.header) and msg.header.frame_id == ""
    meas_t = np.array([j.stamp_ns for j in bag["servo"]])
    true_t = np.array([j.stamp_ns for j in bag["truth_servo"]])
    lag = (meas_t - true_t) * 1e-9
    assert lag.mean() == pytest.approx(0.002, abs=1e-4) and 0.0001 < lag.std() < 0.0006
    t0 = bag["scans"][0].stamp_ns
    np.testing.assert_allclose((true_t - t0) * 1e-9, np.arange(360) / 180 + 0.0013, atol=1e-9)
    true_th = np.array([j.position[0] for j in bag["truth_servo"]])
    np.testing.assert_allclose(true_th, 90 * DEG * ((true_t - t0) * 1e-9), atol=1e-9)  # revolve from 0
    np.testing.assert_allclose([j.velocity[0] for j in bag["truth_servo"]], 90 * DEG)
    assert all(np.isnan(j.velocity).all() for j in bag["servo"])  # the encoder gives angles only
    assert np.all(np.diff(bag["all_log"]) >= 0)  # the whole bag is in log-time order
    # /wheels: 50 Hz, four names, the static robot's wheels stand still
    assert len(bag["wheels"]) == 101 and bag["wheels"][0].names == WHEEL_NAMES
    assert all(np.all(w.velocity == 0) and np.isnan(w.position).all() for w in bag["wheels"])
    # /scan: frame laser, stamp = first beam at k / 30 s, the beams fill 1081 × (1/30)/1440 s < one period
    scans = bag["scans"]
    assert len(scans) == 60 and all(s.frame_id == "laser" for s in scans)
    np.testing.assert_allclose(np.diff([s.stamp_ns for s in scans]), 1e9 / 30, atol=1)
    assert scans[0].time_increment == pytest.approx(1 / 30 / 1440, rel=1e-6)
    assert scans[0].n_beams * scans[0].time_increment < scans[0].scan_time == pytest.approx(1 / 30)
    # /tf_static: the nominal laser mount and O3d, both at lidar.xyz
    frames = {tf.child_frame: tf for tf in bag["static"]}
    assert set(frames) == {"laser", "laser_mount"}
    np.testing.assert_allclose(frames["laser_mount"].pose.position, [0.3, 0.0, 0.489])
    # /truth/extrinsics: R_c, t_c of the defaults
    ext = bag["extrinsics"][0].transform
    assert (ext.translation.x, ext.translation.y, ext.translation.z) == pytest.approx((0.0, 0.0041, -0.0051))
    q = quat_from_euler(0.0, 0.46 * DEG, -0.45 * DEG)
    assert (ext.rotation.x, ext.rotation.y, ext.rotation.z, ext.rotation.w) == pytest.approx(tuple(q))


def test_rolled_points_land_on_the_floor_and_walls(room_bag):
    """The geometry contract: R_x(θ)(R_c r(cos a, sin a, 0) + t_c) at laser_mount, θ from /truth/servo."""
    pts, lab, _ = _world_points(room_bag)
    floor, wall = lab == labels.GROUND, lab == labels.WALL
    assert floor.sum() > 10000 and wall.sum() > 20000
    assert set(np.unique(lab)) <= {labels.GROUND, labels.WALL}
    assert np.max(np.abs(pts[floor, 2])) < 0.01  # noise-free sensor: within 1 cm
    assert np.max(_wall_distance(pts[wall])) < 0.01
    assert pts[wall, 2].max() > 2.0 and pts[floor, 2].size  # the revolution sees high up the walls too
    # ignoring the assembly error (R_c = I, t_c = 0) misplaces points by centimetres: calibration matters
    raw, lab2, _ = _world_points(room_bag, use_extrinsics=False)
    err = np.concatenate((np.abs(raw[lab2 == labels.GROUND, 2]), _wall_distance(raw[lab2 == labels.WALL])))
    assert np.median(err) > 0.004 and np.percentile(err, 90) > 0.008  # the 1.3° / 13 mm assembly error shows


def test_measured_angles_agree_with_the_truth_without_assembly_error(tmp_path):
    scn = _room(rolling={"mode": "revolve", "omega_deg_s": 90.0, "extrinsic_rpy_deg": [0, 0, 0],
                         "extrinsic_xyz": [0, 0, 0]}, duration=1.0)
    out = tmp_path / "zero.mcap"
    simulate(scn, 4, out)
    bag = _read(out)
    truth, lab, r = _world_points(bag, "truth")
    meas, _, _ = _world_points(bag, "measured")
    # |Δθ| ≤ quantum/2 + ω·(offset + 4σ jitter): the encoder's stamps are late by 2 ms
    dtheta = 0.04 * DEG + 90 * DEG * (0.002 + 4 * 0.0003)
    dist = np.linalg.norm(meas - truth, axis=1)
    assert np.all(dist <= r * dtheta + 1e-6)
    assert np.median(dist) < 0.02
    assert np.max(np.abs(meas[lab == labels.GROUND, 2])) < 0.05


def test_default_rows_room_lands_on_its_planes(tmp_path):
    """The built-in calibration room with the default sensor noise: floor and walls within a few cm."""
    scn = load_scenario("rows-room")
    out = tmp_path / "room.mcap"
    simulate(scn, 0, out, duration=1.0)
    bag = _read(out)
    pts, lab, _ = _world_points(bag)
    floor, wall = lab == labels.GROUND, lab == labels.WALL
    assert floor.sum() > 5000 and wall.sum() > 5000
    assert np.percentile(np.abs(pts[floor, 2]), 99) < 0.04  # range noise σ 1.5 cm
    room = scn.room
    inner = np.column_stack((np.abs(pts[wall, 0] - (room.x_min + 0.06)), np.abs(pts[wall, 0] - (room.x_max - 0.06)),
                             np.abs(pts[wall, 1] - (room.y_min + 0.06)), np.abs(pts[wall, 1] - (room.y_max - 0.06))))
    assert np.percentile(inner.min(axis=1), 99) < 0.04


def test_moving_robot_points_land_on_the_walls(tmp_path):
    """A sweep on a robot driving an arc: /truth/pose (50 Hz) + servo truth put every beam on the room's planes."""
    scn = _room(room={"x_min": -5, "y_min": -4, "x_max": 5, "y_max": 4, "thickness": 0.1, "height": 2.4},
                robot={"mode": "commands", "start": [-1.5, -0.5, 10.0], "commands": [[0.0, 0.5, 0.3]],
                       "size": [0.97, 0.78, 0.36], "track_width": 0.66, "max_accel": 5.0, "command_latency": 0.0},
                rolling={"mode": "sweep", "omega_deg_s": 60.0}, duration=2.0)
    out = tmp_path / "moving.mcap"
    simulate(scn, 1, out)
    bag = _read(out)
    pts, lab, _ = _world_points(bag)
    floor, wall = lab == labels.GROUND, lab == labels.WALL
    assert floor.sum() > 5000 and wall.sum() > 10000
    assert np.max(np.abs(pts[floor, 2])) < 0.01
    assert np.max(_wall_distance(pts[wall], 4.95, 3.95)) < 0.015


def test_wheels_follow_the_true_motion(tmp_path):
    robot = {"mode": "commands", "start": [0.0, 0.0, 0.0], "commands": [[0.0, 0.5, 0.3]], "size": [0.97, 0.78, 0.36],
             "track_width": 0.66, "wheel_radius": 0.125}
    exact = _room(robot={**robot, "noise": {"wheel_speed_std": 0.0}}, duration=1.0)
    out = tmp_path / "wheels.mcap"
    simulate(exact, 2, out)
    bag = _read(out)
    sim = Simulation(exact, 2)
    k = np.arange(0, 201, 4)  # the 50 Hz odometry steps of the 200 Hz integration
    vw = np.array([base_motion_from_wheels(w.velocity, 0.66, 0.125) for w in bag["wheels"]])
    np.testing.assert_allclose(vw[:, 0], sim.traj.v[k], atol=1e-12)
    np.testing.assert_allclose(vw[:, 1], sim.traj.w[k], atol=1e-12)
    assert vw[-1] == pytest.approx((0.5, 0.3), abs=0.01)
    noisy = _room(robot={**robot, "noise": {"wheel_speed_std": 0.02}}, duration=1.0)
    out2 = tmp_path / "noisy.mcap"
    simulate(noisy, 2, out2)
    speeds = np.array([w.velocity for w in _read(out2)["wheels"]])
    clean = np.array([w.velocity for w in bag["wheels"]])
    moving = clean[:, 0] > 1.0
    rel = speeds[moving] / clean[moving] - 1.0
    assert rel.std() == pytest.approx(0.02, rel=0.25)
    assert np.all(np.abs(rel[:, 0] - rel[:, 1]) > 0)  # the two wheels of a side have their own noise


def test_same_seed_same_bytes(tmp_path):
    scn = _room(duration=0.3, lidar={"profile": "lakibeam1", "xyz": [0.3, 0.0, 0.489], "chunks": 10})
    a, b, c = tmp_path / "a.mcap", tmp_path / "b.mcap", tmp_path / "c.mcap"
    simulate(scn, 11, a)
    simulate(scn, 11, b, threads=2)
    simulate(scn, 12, c)
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()


def test_rolling_changes_no_other_stream(tmp_path):
    """A rolling lidar adds its topics; the existing ones keep their random streams (IMU, odometry, world)."""
    fixed = make_scenario(room={"x_min": -3, "y_min": -2.5, "x_max": 3, "y_max": 2.5},
                          robot={"mode": "commands", "commands": [[0.0, 0.4, 0.2]], "size": [0.5, 0.4, 0.3]},
                          lidar={"profile": "lakibeam1", "xyz": [0.3, 0.0, 0.489]}, duration=0.5)
    assert fixed.rolling is None
    rolled = fixed.model_copy(update={"rolling": RollingConfig()})
    a, b = tmp_path / "fixed.mcap", tmp_path / "rolled.mcap"
    simulate(fixed, 5, a)
    simulate(rolled, 5, b)
    from rosbags.highlevel import AnyReader

    def raw(path):
        with AnyReader([path]) as reader:
            out: dict[str, list] = {}
            for conn, t, data in reader.messages():
                out.setdefault(conn.topic, []).append((t, bytes(data)))
            return {c.topic: c.msgtype for c in reader.connections}, out

    types_a, msgs_a = raw(a)
    types_b, msgs_b = raw(b)
    assert types_a == TOPICS and types_b == {**TOPICS, **ROLLING_TOPICS}
    for topic in ("/imu", "/odom", "/tf", "/truth/pose", "/truth/world"):
        assert msgs_a[topic] == msgs_b[topic], topic
    assert msgs_a["/scan"] != msgs_b["/scan"]
    # the fixed mount's poses are those of before: lidar.xyz on the base, no roll
    sim = Simulation(fixed, 5)
    pos, rot = sim.traj.pose_at(np.array([0.2]))
    spos, srot = sim.sensor_pose(np.array([0.2]))
    np.testing.assert_allclose(spos, pos + rot @ np.array([0.3, 0.0, 0.489]))
    np.testing.assert_allclose(srot, rot)


def test_sensor_pose_is_the_rolled_laser():
    scn = _room(duration=1.0)
    sim = Simulation(scn, 0)
    t = np.array([0.0, 0.37, 0.9])
    pos, rot = sim.traj.pose_at(t)
    spos, srot = sim.sensor_pose(t)
    th = 90 * DEG * t
    r_c, t_c = extrinsics(scn.rolling)
    for k in range(3):
        rx = rot_x(th[k])
        np.testing.assert_allclose(spos[k], pos[k] + rot[k] @ (np.array([0.3, 0.0, 0.489]) + rx @ t_c), atol=1e-12)
        np.testing.assert_allclose(srot[k], rot[k] @ rx @ r_c, atol=1e-12)


# ---------------------------------------------------------------- built-in scenarios
ROWS = ["rows-centre", "rows-near", "rows-uturn", "rows-wide", "rows-room"]


@pytest.mark.parametrize("name", ROWS)
def test_rolling_scenarios_load(name):
    scn = load_scenario(name)
    assert scn.name == name and scn.rolling is not None and scn.lidar.profile == "lakibeam1"
    assert scn.lidar.xyz == (0.3, 0.0, 0.489) and scn.robot.size == (0.97, 0.78, 0.36)
    assert scn.robot.track_width == 0.66 and scn.lidar.chunks >= 10
    if name == "rows-room":
        assert scn.rolling.mode == "revolve" and scn.rolling.omega_deg_s == 27.5
        assert scn.duration >= 360 / 27.5 and scn.orchard.kind == "none" and scn.room is not None
        assert scn.robot.mode == "static"
    else:
        assert (scn.rolling.mode, scn.rolling.phi_deg, scn.rolling.omega_deg_s) == ("sweep", 60.0, 7.5)
        assert scn.orchard.kind == "modern_apple" and scn.orchard.row_length == 30.0
        assert scn.robot.speed == 0.5


@pytest.mark.parametrize("name, end, yaw_deg", [
    ("rows-centre", (29.5, 0.0), 0.0), ("rows-near", (29.5, 1.05), 0.0), ("rows-wide", (29.5, 0.0), 0.0),
    ("rows-uturn", (24.0, 4.0), 180.0),
])
def test_rolling_scenario_paths(name, end, yaw_deg):
    """Where the robot is at the end of the run (the motion only, no scans cast)."""
    scn = load_scenario(name)
    sim = Simulation(scn, 0)
    tr = sim.traj
    k = int(np.searchsorted(tr.t, scn.duration))
    x, y = tr.position[k, :2]
    assert x == pytest.approx(end[0], abs=0.6) and y == pytest.approx(end[1], abs=0.1)
    yaw = np.degrees(np.arctan2(*quat_to_matrix(tr.quat[k])[[1, 0], 0]))
    assert abs((yaw - yaw_deg + 180) % 360 - 180) < 5
    rows = np.array(sim.world.row_ys)
    gap = np.sort(np.abs(rows - tr.position[0, 1]))
    if name == "rows-near":
        assert gap[0] == pytest.approx(0.95, abs=0.1)  # seed 004 §2.2.1: 0.95 m from the left row
    elif name == "rows-wide":
        assert gap[:2] == pytest.approx([6.0, 6.0], abs=0.1)
    else:
        assert gap[:2] == pytest.approx([2.0, 2.0], abs=0.1)
    trunks = np.array([[t.x, t.y] for t in sim.world.trees])
    clearance = np.linalg.norm(tr.position[:k:10, None, :2] - trunks[None], axis=2).min()
    assert clearance > 0.8  # the 0.78 m wide robot never drives through a tree
    if name == "rows-uturn":  # it went round the end of the row at y = 2 into the next alley
        assert tr.position[:k, 0].max() > 32.0 and tr.position[:k, 0].max() < 33.5


@pytest.mark.slow
def test_rows_centre_records_the_rows_ahead_and_behind(tmp_path):
    """Ten seconds of rows-centre: trunks of both rows are hit ahead and behind the robot, up the trunk region."""
    out = tmp_path / "centre.mcap"
    summary = simulate(load_scenario("rows-centre"), 0, out, duration=10.0)
    assert summary.counts["/scan"] == 300 and summary.counts["/servo"] == 1800
    bag = _read(out)
    pts, lab, _, base = _world_points(bag, with_base=True)
    trunk, ahead = pts[lab == labels.TRUNK], (pts[:, 0] - base[:, 0])[lab == labels.TRUNK]
    for row_y in (-2.0, 2.0):
        on_row = np.abs(trunk[:, 1] - row_y) < 0.2
        assert (on_row & (ahead > 5.0)).sum() > 500 and (on_row & (ahead < -0.5)).sum() > 500
        assert trunk[on_row, 2].max() > 0.85  # the whole trunk region (0.85 m) is covered
