"""Pure pursuit on the worker's path: curvature, breadcrumbs, goal point (string pulling), speed law, limits."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.follow.config import PursuitConfig
from pomona.follow.pursuit import TargetPath, curvature, follow_speed, pursuit_command, rate_limit, rotate_command
from pomona.follow.states import Command
from tests.follow.synthetic import PURSUIT

CFG = PURSUIT  # lookahead 1.0, follow_distance 1.8, gain 0.8, v_max 1.6, accel 1.0, brake 2.0, yaw 1.2
ORIGIN = np.zeros(3)


def path_of(points, cfg: PursuitConfig = CFG) -> TargetPath:
    """A TargetPath holding exactly ``points`` (added one by one)."""
    p = TargetPath(cfg)
    for xy in points:
        p.add(np.asarray(xy, float))
    assert len(p.points) == len(points)
    return p


# ---------------------------------------------------------------- curvature
@pytest.mark.parametrize(("goal", "kappa"), [
    ((1.0, 1.0), 1.0),  # 2·1 / (1 + 1)
    ((1.0, -1.0), -1.0),
    ((2.0, 0.0), 0.0),  # straight ahead
    ((0.0, 2.0), 1.0),  # 2·2 / 4: a half circle of radius 1
    ((3.0, 4.0), 8.0 / 25.0),
    ((0.0, 0.0), 0.0),  # at the robot: no arc
])
def test_curvature_is_two_gy_over_squared_norm(goal, kappa):
    """κ = 2·g_y/‖g‖² for hand-computed goals, 0 at the robot."""
    assert curvature(np.array(goal)) == pytest.approx(kappa)


# ---------------------------------------------------------------- breadcrumbs
def test_add_keeps_points_breadcrumb_spacing_apart():
    """A position closer than the spacing (0.1 m) to the last breadcrumb is not added; a farther one is."""
    p = TargetPath(CFG)
    p.add(np.array([0.0, 0.0]))
    p.add(np.array([0.05, 0.0]))  # 0.05 < 0.1: skipped
    p.add(np.array([0.06, 0.06]))  # 0.085 < 0.1: skipped
    p.add(np.array([0.12, 0.0]))  # 0.12 ≥ 0.1: kept
    p.add(np.array([0.12, 0.15]))  # 0.15 from the last: kept
    np.testing.assert_allclose(p.points, [[0.0, 0.0], [0.12, 0.0], [0.12, 0.15]])


def test_add_ignores_non_finite_positions():
    """NaN or inf positions never become breadcrumbs."""
    p = TargetPath(CFG)
    p.add(np.array([np.nan, 1.0]))
    p.add(np.array([np.inf, 0.0]))
    assert p.points.shape == (0, 2)


def test_add_keeps_only_the_last_max_path_points():
    """With max_path_points = 10, adding 15 breadcrumbs keeps the last 10."""
    p = TargetPath(CFG.model_copy(update={"max_path_points": 10}))
    for i in range(15):
        p.add(np.array([float(i), 0.0]))
    np.testing.assert_allclose(p.points[:, 0], np.arange(5.0, 15.0))


def test_clear_forgets_the_path():
    """clear() empties the breadcrumbs."""
    p = path_of([(1.0, 0.0), (2.0, 0.0)])
    p.clear()
    assert p.points.shape == (0, 2)


# ---------------------------------------------------------------- prune
def test_prune_drops_only_the_leading_passed_breadcrumbs():
    """Breadcrumbs behind the robot at the start go; a later one behind it (a U-turn) stays."""
    p = path_of([(0.0, 0.0), (0.5, 0.0), (1.5, 0.0), (2.0, 0.0), (2.0, 1.0), (0.5, 1.0)])
    p.prune(np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(p.points, [[1.5, 0.0], [2.0, 0.0], [2.0, 1.0], [0.5, 1.0]])


def test_prune_drops_a_leading_breadcrumb_within_a_quarter_lookahead():
    """A breadcrumb 0.2 m ahead (< 0.25 × 1.0 m) is within reach and dropped; one 0.3 m ahead is kept."""
    p = path_of([(1.2, 0.0), (1.3, 0.0), (2.0, 0.0)])
    p.prune(np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(p.points, [[1.3, 0.0], [2.0, 0.0]])


def test_prune_uses_the_robot_heading():
    """A robot at the origin facing −x has passed (1, 0) but not (−1, 0)."""
    p = path_of([(1.0, 0.0), (0.5, 0.0), (-1.0, 0.0)])
    p.prune(np.array([0.0, 0.0, np.pi]))
    np.testing.assert_allclose(p.points, [[-1.0, 0.0]])


def test_prune_keeps_the_last_breadcrumb_when_all_are_passed():
    """When every breadcrumb is behind, the newest one is kept."""
    p = path_of([(-2.0, 0.0), (-1.0, 0.0)])
    p.prune(ORIGIN)
    np.testing.assert_allclose(p.points, [[-1.0, 0.0]])


# ---------------------------------------------------------------- goal
def test_goal_is_the_first_breadcrumb_at_least_lookahead_away():
    """Without obstacles the goal is the first breadcrumb ≥ 1.0 m away (1.2 m of 0.3, 0.6, 0.9, 1.2, 1.5)."""
    p = path_of([(0.3, 0.0), (0.6, 0.0), (0.9, 0.0), (1.2, 0.0), (1.5, 0.0)])
    np.testing.assert_allclose(p.goal(ORIGIN, np.array([2.5, 0.0])), [1.2, 0.0])


def test_goal_is_in_the_robot_frame():
    """A robot at (1, 1) facing +y sees the breadcrumb (1, 2.2) at (1.2, 0) in its frame."""
    p = path_of([(1.0, 1.5), (1.0, 2.2), (1.0, 3.0)])
    np.testing.assert_allclose(p.goal(np.array([1.0, 1.0, np.pi / 2]), np.array([1.0, 4.0])), [1.2, 0.0], atol=1e-12)


def test_goal_is_the_target_when_the_path_is_short():
    """With every breadcrumb within the look-ahead the goal is the target itself."""
    p = path_of([(0.3, 0.0), (0.6, 0.0)])
    np.testing.assert_allclose(p.goal(ORIGIN, np.array([0.8, 0.4])), [0.8, 0.4])
    np.testing.assert_allclose(TargetPath(CFG).goal(ORIGIN, np.array([2.0, 1.0])), [2.0, 1.0])


# the worker walked ahead along x then turned left at x = 2; a wall of points at x = 1, y ∈ [0.4, 1.0]
TURN = [(0.5, 0.0), (1.0, 0.0), (1.5, 0.0), (2.0, 0.0), (2.0, 0.5), (2.0, 1.0)]
TURN_TARGET = np.array([2.0, 1.5])
WALL = np.column_stack((np.full(13, 1.0), np.linspace(0.4, 1.0, 13)))


def test_goal_string_pulls_to_the_farthest_clear_breadcrumb():
    """A wall across the lines to (2, 0.5), (2, 1) and the target: the goal is the last clear breadcrumb (2, 0)."""
    # line to (2, 0.5): u = (0.970, 0.243), point (1, 0.4) is |0.970·0.4 − 0.243·1| = 0.145 < 0.2 across it
    p = path_of(TURN)
    np.testing.assert_allclose(p.goal(ORIGIN, TURN_TARGET, WALL, 0.2), [2.0, 0.0])


def test_goal_cuts_the_corner_when_nothing_is_in_the_way():
    """Obstacle points away from every line: the goal is the target itself (the farthest clear point)."""
    p = path_of(TURN)
    np.testing.assert_allclose(p.goal(ORIGIN, TURN_TARGET, np.array([[0.0, -2.0], [-1.0, 0.5]]), 0.2), TURN_TARGET)


def test_goal_narrow_clearance_lets_a_line_pass_the_wall():
    """With a clear width of 0.1 m the line to (2, 0.5) passes 0.145 m from (1, 0.4): it is chosen over (2, 0)."""
    p = path_of(TURN)
    np.testing.assert_allclose(p.goal(ORIGIN, TURN_TARGET, WALL, 0.1), [2.0, 0.5])


def test_goal_falls_back_to_the_lookahead_rule_when_nothing_is_clear():
    """A wall right in front blocking every line: the goal is the first breadcrumb ≥ 1 m, (1, 0)."""
    p = path_of(TURN)
    wall = np.column_stack((np.full(41, 0.3), np.linspace(-1.0, 1.0, 41)))
    np.testing.assert_allclose(p.goal(ORIGIN, TURN_TARGET, wall, 0.2), [1.0, 0.0])


def test_goal_with_no_obstacle_points_is_the_same_as_with_an_irrelevant_one():
    """An empty obstacle array (nothing in the way) gives the same goal as one point far from every line."""
    p = path_of(TURN)
    empty = p.goal(ORIGIN, TURN_TARGET, np.zeros((0, 2)), 0.6)
    irrelevant = p.goal(ORIGIN, TURN_TARGET, np.array([[0.0, -2.0]]), 0.6)
    np.testing.assert_allclose(empty, irrelevant)


# ---------------------------------------------------------------- speed
@pytest.mark.parametrize(("distance", "target_speed", "expected"), [
    (2.8, 0.5, 1.3),  # 0.5 + 0.8 × (2.8 − 1.8)
    (1.8, 0.0, 0.0),  # at the follow distance, target standing
    (2.3, 0.2, 0.6),  # 0.2 + 0.8 × 0.5
    (1.0, 0.0, 0.0),  # too close: the law is negative, clipped at 0
    (10.0, 1.0, 1.6),  # clipped at max_speed
])
def test_follow_speed_law(distance, target_speed, expected):
    """v = v_target + 0.8 (d − 1.8), clipped to [0, 1.6]."""
    assert follow_speed(distance, target_speed, CFG) == pytest.approx(expected)


def test_follow_speed_obstacle_cap():
    """An obstacle gap caps v at √(2·a·free): √(2·2·0.25) = 1.0 m/s; a = 0.5, free = 1 gives 1.0; free ≤ 0 gives 0."""
    assert follow_speed(2.8, 0.5, CFG, free=0.25) == pytest.approx(1.0)
    assert follow_speed(2.8, 0.5, CFG, free=0.01) == pytest.approx(0.2)  # √0.04
    assert follow_speed(2.8, 0.5, CFG, free=1.0, brake_decel=0.5) == pytest.approx(1.0)
    assert follow_speed(2.8, 0.5, CFG, free=-0.3) == 0.0
    assert follow_speed(2.8, 0.5, CFG, free=10.0) == pytest.approx(1.3)  # cap √40 above the law
    assert follow_speed(2.8, 0.5, CFG, free=np.inf) == pytest.approx(1.3)


# ---------------------------------------------------------------- rate limit
def test_rate_limit_rise_is_max_accel_dt():
    """From rest towards 1 m/s in 0.1 s: v rises by 1.0 × 0.1 = 0.1 m/s."""
    assert rate_limit(Command(1.0, 0.0), Command(0.0, 0.0), 0.1, CFG).v == pytest.approx(0.1)


def test_rate_limit_fall_is_brake_decel_dt():
    """From 1 m/s towards 0 in 0.1 s: v falls by 2.0 × 0.1 = 0.2 m/s to 0.8."""
    assert rate_limit(Command(0.0, 0.0), Command(1.0, 0.0), 0.1, CFG).v == pytest.approx(0.8)


def test_rate_limit_passes_small_changes_and_clips_yaw():
    """A change within the limit passes unchanged; |ω| is clipped to 1.2 rad/s."""
    out = rate_limit(Command(0.55, 3.0), Command(0.5, 0.0), 0.1, CFG)
    assert out.v == pytest.approx(0.55)
    assert out.w == pytest.approx(1.2)
    assert rate_limit(Command(0.5, -3.0), Command(0.5, 0.0), 0.1, CFG).w == pytest.approx(-1.2)


def test_rate_limit_snaps_a_residual_speed_to_zero():
    """Stopping from 0.1005 m/s in 0.05 s leaves 0.0005 m/s (< 1 mm/s): the command is exactly zero."""
    out = rate_limit(Command(0.0, 0.0), Command(0.1005, 0.0), 0.05, CFG)
    assert out.v == 0.0 and out.is_zero


def test_rate_limit_negative_dt_keeps_the_previous_speed():
    """A non-positive dt allows no change of speed."""
    assert rate_limit(Command(1.0, 0.0), Command(0.3, 0.0), -0.1, CFG).v == pytest.approx(0.3)
    assert rate_limit(Command(1.0, 0.0), Command(0.3, 0.0), 0.0, CFG).v == pytest.approx(0.3)


# ---------------------------------------------------------------- rotation
@pytest.mark.parametrize(("bearing", "w"), [
    (0.05, 0.0),  # 2.9° < 5° dead band
    (-0.08, 0.0),  # 4.6°
    (0.1, 0.15),  # 5.7°: 1.5 × 0.1
    (-0.5, -0.75),
    (2.0, 1.2),  # clipped
    (-2.0, -1.2),
])
def test_rotate_command_deadband_gain_and_clip(bearing, w):
    """ω = 1.5 × bearing outside the ±5° dead band, clipped at 1.2 rad/s; v = 0 always."""
    cmd = rotate_command(bearing, CFG)
    assert cmd.v == 0.0
    assert cmd.w == pytest.approx(w)


# ---------------------------------------------------------------- pursuit command
def test_pursuit_command_straight_and_curved():
    """Goal (2, 0): ω = 0; goal (1, 1) at 0.5 m/s: ω = 0.5 × 1 = 0.5 rad/s."""
    empty = TargetPath(CFG)
    assert pursuit_command(ORIGIN, empty, np.array([2.0, 0.0]), 0.7, CFG) == Command(0.7, 0.0)
    cmd = pursuit_command(ORIGIN, empty, np.array([1.0, 1.0]), 0.5, CFG)
    assert cmd.v == pytest.approx(0.5) and cmd.w == pytest.approx(0.5)


def test_pursuit_command_clips_the_yaw_rate():
    """Goal (0.1, 0.1): κ = 10, at 1 m/s ω would be 10; it is clipped to 1.2."""
    cmd = pursuit_command(ORIGIN, TargetPath(CFG), np.array([0.1, 0.1]), 1.0, CFG)
    assert cmd.v == pytest.approx(1.0) and cmd.w == pytest.approx(1.2)


@pytest.mark.parametrize(("target", "w"), [((-1.0, 0.5), 1.2), ((-1.0, -0.5), -1.2), ((-1.0, 0.0), 1.2),
                                           ((0.0, -1.0), -1.2)])
def test_pursuit_command_goal_behind_turns_in_place(target, w):
    """A goal behind (or beside, x ≤ 0): v = 0 and the robot turns at the yaw limit towards it (left when straight behind)."""
    cmd = pursuit_command(ORIGIN, TargetPath(CFG), np.array(target), 1.0, CFG)
    assert cmd.v == 0.0
    assert cmd.w == pytest.approx(w)


def test_pursuit_command_follows_the_path_not_the_target():
    """The goal is the breadcrumb (1.2, 0) ahead, not the target off to the side: ω = 0."""
    p = path_of([(0.6, 0.0), (1.2, 0.0), (1.8, 0.0)])
    cmd = pursuit_command(ORIGIN, p, np.array([2.0, 1.0]), 0.8, CFG)
    assert cmd == Command(0.8, 0.0)
