"""The RGB-D following stack (seed 001 Fig. 3, §2.2–§2.3, §3.2.3) with scripted parts on ray-cast frames: the
supervisor's states from the target's distance, the pseudo-laser's emergency stop, and the fail-safes
(stale frames, clock jumps, a blind depth sensor) — with the commands they give."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.follow.rgbd.config import RgbdFollowConfig
from pomona.follow.rgbd.follower import RgbdFollower
from pomona.follow.rgbd.frame import RgbdFrame
from pomona.follow.states import State
from tests.follow.rgbd.synthetic_rgbd import (CAMERA, FakeDetector, FakeEmbedder, FakeKeypoints, FakeVerifier,
                                              ScriptedTracker, frame, front_point, person, true_box, wall)

DT = 1_000_000_000 // 15  # 15 Hz frames
LATENCY = 30_000_000  # received 30 ms after the stamp
POSE = np.zeros(3)


def config() -> RgbdFollowConfig:
    """The values the tests compute with, pinned (seed 001 §3.2.3: stop < 1 m, rotate 1–1.5 m; issue 5: 200 ms)."""
    cfg = RgbdFollowConfig()
    f = cfg.follow
    f.front_offset, f.target.centre_offset = 0.6, 0.08
    f.supervisor = f.supervisor.model_copy(update=dict(stop_distance=1.0, rotate_distance=1.5, stale_after_s=0.2,
                                                       max_clock_step_s=1.0, recover_scans=3,
                                                       max_invalid_fraction=0.5))
    f.pursuit = f.pursuit.model_copy(update=dict(follow_distance=2.3, speed_gain=0.8, max_speed=1.6, max_accel=1.0,
                                                 rotate_gain=1.5, rotate_deadband_deg=5.0, max_yaw_rate=1.2))
    f.obstacles.distance, f.obstacles.target_clearance = 1.0, 0.45
    return cfg


def make():
    tr = ScriptedTracker()
    fol = RgbdFollower(CAMERA, config(), tracker=tr, verifier=FakeVerifier(), embedder=FakeEmbedder(),
                       keypoints=FakeKeypoints(), detector=FakeDetector())
    return fol, tr


def start(fol, solids):
    f, labels = frame(solids)
    fol.start(f, true_box(labels, 1))


def drive(fol, solids, n, k0=0, depth=None):
    """``n`` frames of a static scene from frame number ``k0``; the RgbdSteps."""
    out = []
    for k in range(k0, k0 + n):
        f, _ = frame(solids, k * DT)
        if depth is not None:
            f = RgbdFrame(f.stamp_ns, f.rgb, depth)
        out.append(fol.on_frame(f, POSE, k * DT + LATENCY))
    return out


def test_a_target_3_5_m_ahead_is_followed_with_the_acceleration_limit():
    fol, tr = make()
    solids = person(3.5, 0.0)
    start(fol, solids)
    out = drive(fol, solids, 10)
    s = out[-1].step
    assert s.state is State.FOLLOW and s.lock == "locked"
    # the front face at 3.35 m, moved 0.08 m to the body's centre, minus the front offset 0.6 m
    assert s.target_distance == pytest.approx(3.35 + 0.08 - 0.6, abs=0.02)
    v_goal = 0.8 * (s.target_distance - 2.3)  # seed: speed law, a still target (radial speed 0)
    assert v_goal == pytest.approx(0.424, abs=0.02)
    v = np.array([o.step.command.v for o in out])
    expected = np.minimum(np.arange(10) * 1.0 / 15, v_goal)  # first frame dt = 0, then +1 m/s² × 1/15 s
    np.testing.assert_allclose(v, expected, atol=0.01)
    assert all(abs(o.step.command.w) < 0.02 for o in out)  # straight ahead
    np.testing.assert_allclose(out[-1].position[:2], s.target_xy)
    assert not s.obstacles.emergency and s.obstacles.count == 0  # the target is not an obstacle, the ground neither


def test_a_target_1_2_m_ahead_stops_the_robot():
    """Front face 1.2 m from base_link: 1.2 + 0.08 − 0.6 = 0.68 m from the front edge < 1 m → stop."""
    fol, _ = make()
    solids = person(1.35, 0.0)
    start(fol, solids)
    out = drive(fol, solids, 3)
    s = out[-1].step
    assert s.state is State.STOP and s.command.is_zero
    assert s.target_distance == pytest.approx(0.68, abs=0.02)
    assert not s.obstacles.emergency  # the target itself is within target_clearance: not an obstacle


def test_a_target_between_1_and_1_5_m_turns_the_robot_in_place():
    fol, _ = make()
    solids = person(1.95, 0.5)  # front face 1.8 m ahead, 0.5 m to the left
    start(fol, solids)
    s = drive(fol, solids, 3)[-1].step
    assert s.state is State.ROTATE and 1.0 <= s.target_distance <= 1.5
    bearing = float(np.arctan2(s.target_xy[1], s.target_xy[0]))
    f, labels = frame(solids)
    seen = front_point(CAMERA, true_box(labels, 1), 1.8)  # the box centre's ray on the front face
    assert np.degrees(bearing) == pytest.approx(np.degrees(np.arctan2(seen[1], seen[0])), abs=0.3)
    assert np.degrees(bearing) == pytest.approx(12.8, abs=0.5)
    assert s.command.v == 0.0 and s.command.w == pytest.approx(1.5 * bearing, abs=1e-9) and s.command.w > 0.3


@pytest.mark.parametrize("what", ["pole", "wall"])
def test_an_obstacle_0_8_m_ahead_is_an_emergency_stop(what):
    """A 0.1 m pole beside the line of sight to the worker, or a wall across the view, 0.8 m ahead of the front
    edge (x = 1.4 m). (At 0.8 m from the camera its 42° view sees only what is higher than ≈ 0.64 m, and the
    pseudo-laser's rows 0–400 of 480 only above 0.75 m: a low crate there is invisible to it.)"""
    fol, _ = make()
    target = person(4.5, 0.0)
    start(fol, target)
    out = drive(fol, target, 8)
    assert out[-1].step.state is State.FOLLOW and out[-1].step.command.v > 0.3
    obstacle = (wall(1.4, 0.25, 0.35, height=2.0, label=9, thickness=0.02) if what == "pole"
                else wall(1.4, -1.0, 1.0, label=9))
    s = drive(fol, target + obstacle, 1, k0=8)[0].step
    _, labels = frame(target + obstacle)
    columns = int(np.count_nonzero((labels[:400] == 9).any(axis=0)))  # the pseudo-laser's rows: 0–400 of 480
    assert s.state is State.EMERGENCY_STOP and s.command.is_zero  # at once, not rate limited
    assert s.obstacles.emergency and s.obstacles.free == pytest.approx(0.8, abs=0.01)
    assert s.obstacles.count == 1 and s.obstacles.sizes[0] == columns
    if what == "wall":
        assert columns == 640
    else:  # y = 0.25–0.35 m: the pitched camera sees the pole slanted, its top (row 0, 1.26 m high) nearer along
        # the optical axis than its foot at row 400 (0.75 m): z = 0.8 cos 3° + (1 − h) sin 3°
        z = lambda h: 0.8 * np.cos(np.radians(3)) + (1.0 - h) * np.sin(np.radians(3))  # noqa: E731
        assert columns == pytest.approx(615 * (0.35 / z(1.26) - 0.25 / z(0.75)) + 615 * 0.25 * (1 / 0.8 - 1 / 0.82),
                                        abs=2)  # + the side face, 2 cm deep
    assert "obstacle 0.80 m ahead" in s.reason
    # beside the pole the worker is still tracked; behind the wall the occlusion trigger dropped them
    assert s.lock == ("locked" if what == "pole" else "lost")


def test_stale_frames_zero_the_command_after_200_ms():
    fol, _ = make()
    solids = person(3.5, 0.0)
    start(fol, solids)
    out = drive(fol, solids, 8)
    cmd = out[-1].step.command
    assert cmd.v > 0.3
    last = 7 * DT + LATENCY
    assert fol.tick(last + 150_000_000) == cmd  # still fresh
    assert fol.tick(last + 199_000_000) == cmd
    assert fol.tick(last + 201_000_000).is_zero and fol.state is State.FAILSAFE
    assert fol.tick(last + 300_000_000).is_zero


def test_a_clock_jump_is_a_failsafe():
    fol, _ = make()
    solids = person(3.5, 0.0)
    start(fol, solids)
    drive(fol, solids, 5)
    f, _ = frame(solids, 5 * DT + 5_000_000_000)  # the clock jumps 5 s ahead (the stamps and the arrival alike)
    s = fol.on_frame(f, POSE, 5 * DT + 5_000_000_000 + LATENCY).step
    assert s.state is State.FAILSAFE and s.command.is_zero and "clock jumped by +5.0" in s.reason
    assert fol.lock.status != "locked"  # the target is not trusted across the jump


def test_an_all_zero_depth_frame_is_a_failsafe_then_recovers():
    fol, _ = make()
    solids = person(3.5, 0.0)
    start(fol, solids)
    drive(fol, solids, 8)
    f, _ = frame(solids)
    s = drive(fol, solids, 1, k0=8, depth=np.zeros_like(f.depth))[0]
    assert s.step.state is State.FAILSAFE and s.step.command.is_zero
    assert "no valid pixel" in s.step.reason and s.lock.status == "locked"  # the lock did not see the frame
    # three good frames in a row (recover_scans) before moving again
    after = drive(fol, solids, 3, k0=9)
    assert [o.step.state for o in after] == [State.FAILSAFE, State.FAILSAFE, State.FOLLOW]


def test_lost_depth_on_the_path_ahead_is_a_failsafe_not_free_space():
    """A crate 0.8 m ahead whose depth is lost (strong sun, or nearer than the sensor's minimum range) with the
    background behind it still measured: every pseudo-laser column has depth, so the column count sees nothing
    wrong — the blind share of the corridor's view must stop the robot (review finding: it drove on at 0.7 m/s)."""
    fol, tr = make()
    worker = person(3.5, 0.0) + wall(6.0, -8.0, 8.0, height=4.0, label=80)  # a hedge behind: every column measured
    start(fol, worker)
    drive(fol, worker, 5)
    crate = wall(0.6 + 0.8, -0.5, 0.5, height=0.9, label=90)  # its face 0.8 m ahead of the front edge (x = 0.6)
    f, labels = frame(worker + crate)
    depth = f.depth.copy()
    depth[labels == 90] = 0.0  # the crate's depth is lost
    steps = drive(fol, worker + crate, 3, k0=5, depth=depth)
    assert all(s.step.state is State.FAILSAFE for s in steps)
    assert "view of the path ahead has no depth" in fol.supervisor.reason
    assert all(s.step.command.is_zero for s in steps)
    assert steps[-1].step.obstacles.invalid_fraction > 0.5


def test_a_frame_that_raises_leaves_the_command_at_zero():
    """Bad input mid-run (a frame of the wrong size): a clear InputError, and the robot is not left moving."""
    from pomona.errors import InputError

    fol, tr = make()
    worker = person(3.5, 0.0)
    start(fol, worker)
    steps = drive(fol, worker, 8)
    assert steps[-1].step.command.v > 0
    small = RgbdFrame(9 * DT, np.zeros((240, 320, 3), np.uint8), np.ones((240, 320), np.float32))
    with pytest.raises(InputError):
        fol.on_frame(small, POSE, 9 * DT + LATENCY)
    assert fol.command.is_zero and fol.tick(9 * DT + LATENCY + 1).is_zero


@pytest.mark.parametrize("late_ns, words", [(400_000_000, "0.43 s old at its arrival"),
                                            (-300_000_000, "stamped 0.27 s after its arrival")])
def test_a_frame_too_old_or_from_the_future_is_a_failsafe(late_ns, words):
    """A frame received 0.43 s after its stamp (a stalled driver) or 0.27 s before it (clocks disagree), beyond
    max_frame_age_s 0.2 s: zero command, the lock not fed; the next fresh frames recover as after any fail-safe."""
    fol, _ = make()
    solids = person(3.5, 0.0)
    start(fol, solids)
    drive(fol, solids, 8)
    assert fol.config.max_frame_age_s == 0.2
    f, _ = frame(solids, 8 * DT)
    s = fol.on_frame(f, POSE, 8 * DT + LATENCY + late_ns).step
    assert s.state is State.FAILSAFE and s.command.is_zero and words in s.reason
    assert [o.step.state for o in drive(fol, solids, 3, k0=9)] == [State.FAILSAFE, State.FAILSAFE, State.FOLLOW]


def test_a_future_stamped_frame_does_not_reset_the_lock_by_moving_the_clock():
    """A frame stamped 5 s ahead and refused for its age must not become the clock the next frame is measured
    against (that would look like a backwards jump and drop the lock)."""
    fol, _ = make()
    solids = person(3.5, 0.0)
    start(fol, solids)
    drive(fol, solids, 8)
    f, _ = frame(solids, 8 * DT + 5_000_000_000)
    s = fol.on_frame(f, POSE, 8 * DT + LATENCY).step
    assert s.state is State.FAILSAFE and "stamped 4.97 s after its arrival" in s.reason  # 5 s − the 30 ms latency
    after = drive(fol, solids, 3, k0=9)
    assert all("clock jumped" not in o.step.reason for o in after) and fol.lock.status == "locked"
