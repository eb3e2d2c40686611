"""Other people remembered after they leave the camera's view: the side-clearance stop of the camera path."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.follow.config import FollowConfig
from pomona.follow.rgbd.bystanders import Bystanders

S = 1_000_000_000
CFG = FollowConfig()  # front_offset 0.6, half_width 0.45, side_clearance 0.3


def test_a_passer_by_is_predicted_beside_the_robot_after_leaving_the_view():
    """Walking towards the robot at 1.2 m/s, 0.95 m to its side (a 0.25 m gap to the footprint plus the body): seen
    at 3 m and 2 m ahead, then out of view — its predicted position comes beside the robot and is a threat."""
    b = Bystanders()
    pose = np.zeros(3)
    for k, x in enumerate((3.0, 2.8, 2.6, 2.4, 2.2, 2.0)):
        b.update(k * S // 6, np.array([[x, -0.95]]))
    assert b.people[0].vel == pytest.approx([-1.2, 0.0], abs=0.05)
    assert b.threat(5 * S // 6, pose, CFG) == ""  # 2 m ahead, 0.5 s more: still 1.4 m ahead of the front edge
    t = 5 * S // 6 + int(1.2 * S)  # unseen for 1.2 s: predicted at x ≈ 0.56, beside the robot
    why = b.threat(t, pose, CFG)
    assert "person" in why and "last seen 1.2 s ago" in why
    b.update(t + int(1.0 * S), np.zeros((0, 2)))  # 2.2 s unseen: forgotten
    assert b.people == [] and b.threat(t + int(1.0 * S), pose, CFG) == ""


def test_someone_walking_alongside_at_a_distance_is_no_threat():
    """Parallel at 1.5 m to the side: never within the side clearance."""
    b = Bystanders()
    for k in range(10):
        b.update(k * S // 10, np.array([[2.0 - 0.1 * k, 1.5]]))
        assert b.threat(k * S // 10, np.zeros(3), CFG) == ""


def test_association_keeps_two_people_apart_and_the_robot_pose_is_used():
    """Two people 2 m apart stay two; a threat is judged in the robot's frame (robot turned 90°)."""
    b = Bystanders()
    b.update(0, np.array([[3.0, 0.0], [3.0, 2.0]]))
    b.update(S // 10, np.array([[3.0, 2.0], [2.9, 0.0]]))
    assert len(b.people) == 2
    # the robot at (3, 1.2) facing +y: the person at (3, 2) is 0.8 m ahead of base_link, 0.2 m from the front edge
    assert "person" in b.threat(S // 10, np.array([3.0, 1.2, np.pi / 2]), CFG)
