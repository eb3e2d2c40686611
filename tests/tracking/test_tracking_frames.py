"""Scan frame ↔ fixed frame helpers for a moving robot."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.tracking import Track, TrackStatus, to_fixed_frame, to_scan_frame, track_to_frame, tracks_to_scan_frame
from pomona.types import Pose2D


def test_points_to_fixed_frame_by_hand():
    pose = (1.0, 2.0, np.pi / 2)  # scan frame at (1, 2), facing +y
    assert np.allclose(to_fixed_frame([[1.0, 0.0], [0.0, 1.0]], pose), [[1.0, 3.0], [0.0, 2.0]])
    assert np.allclose(to_fixed_frame([[1.0, 0.0]], Pose2D(1.0, 2.0, np.pi / 2)), [[1.0, 3.0]])
    assert to_fixed_frame(np.zeros((0, 2)), pose).shape == (0, 2)
    with pytest.raises(ValueError):
        to_fixed_frame([[0.0, 0.0]], (1.0, 2.0))


def test_round_trip():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(20, 2))
    pose = np.array([0.4, -1.3, 2.2])
    assert np.allclose(to_scan_frame(to_fixed_frame(pts, pose), pose), pts)


def _track(state, cov):
    return Track(7, np.array(state, float), np.array(cov, float), TrackStatus.CONFIRMED, 3, 0, 0, 0, 0)


def test_track_to_scan_frame_rotates_velocity_and_covariance():
    cov = np.diag([0.04, 0.01, 0.5, 0.1])
    t = _track([1.0, 3.0, 0.0, 1.2], cov)  # walking +y in the fixed frame
    (s,) = tracks_to_scan_frame([t], (1.0, 2.0, np.pi / 2))
    assert np.allclose(s.state, [1.0, 0.0, 1.2, 0.0])  # 1 m ahead, walking along the scan's +x
    assert np.allclose(np.diag(s.covariance), [0.01, 0.04, 0.1, 0.5])
    assert s.id == 7 and s.status == TrackStatus.CONFIRMED and not s.state.flags.writeable
    back = track_to_frame(s, (1.0, 2.0, np.pi / 2))
    assert np.allclose(back.state, t.state) and np.allclose(back.covariance, t.covariance)


def test_turn_rate_is_unchanged_by_a_rotation():
    t = _track([1.0, 0.0, 1.0, 0.0, 0.3], np.eye(5))
    s = track_to_frame(t, (0.0, 0.0, 1.0))
    assert s.state[4] == 0.3 and s.covariance[4, 4] == 1.0
