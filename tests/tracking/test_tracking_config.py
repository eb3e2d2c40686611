"""TrackerConfig: defaults, validation, YAML-style loading; the Track snapshot."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from pomona.config import validate
from pomona.errors import ConfigError
from pomona.tracking import ConstantTurn, ConstantVelocity, Track, Tracker, TrackerConfig, TrackStatus


def test_defaults_are_for_walking_people():
    c = TrackerConfig()
    assert 1.0 <= c.accel_std <= 2.0 and 0.05 <= c.measurement_std <= 0.1
    assert (c.confirm_hits, c.confirm_window, c.max_coast_s, c.max_dt_s) == (3, 5, 2.0, 5.0)
    assert c.repeated_stamp == "skip" and isinstance(c.make_motion_model(), ConstantVelocity)


def test_unknown_keys_and_bad_values_are_rejected():
    with pytest.raises(ConfigError, match="max_coast: unknown key"):
        validate(TrackerConfig, {"max_coast": 3})
    with pytest.raises(ValidationError):
        TrackerConfig(confirm_hits=6, confirm_window=5)
    with pytest.raises(ValidationError):
        TrackerConfig(gate_probability=1.0)
    with pytest.raises(ValidationError):
        TrackerConfig(motion_model="kf")
    assert validate(TrackerConfig, {"max_distance": None}).max_distance is None


def test_constant_turn_tracker_end_to_end():
    cfg = TrackerConfig(motion_model="ct")
    assert isinstance(cfg.make_motion_model(), ConstantTurn)
    tr = Tracker(cfg)
    w, r = 0.8, 2.0  # a person walking a circle of 2 m radius at 1.6 m/s
    rng = np.random.default_rng(0)
    for k in range(60):
        th = w * k / 15
        out = tr.update(k * 66_666_667, [[r * np.cos(th), r * np.sin(th)] + rng.normal(0, 0.03, 2)])
    (t,) = out
    assert t.state.shape == (5,) and t.covariance.shape == (5, 5)
    assert t.state[4] == pytest.approx(w, abs=0.25)
    assert t.speed == pytest.approx(w * r, abs=0.3)


def test_track_snapshot_is_read_only_and_checked():
    state = np.array([1.0, 2.0, 3.0, 4.0])
    t = Track(1, state, np.eye(4), 1, 3, 0, 0, 10**9, 2 * 10**9)
    assert t.status is TrackStatus.CONFIRMED and t.status.label == "confirmed"
    state[0] = 99.0  # the track holds its own copy
    assert (t.x, t.y, t.vx, t.vy) == (1.0, 2.0, 3.0, 4.0)
    assert t.speed == 5.0 and t.age_s == 2.0 and t.time_since_update_s == 1.0 and t.is_confirmed
    with pytest.raises(ValueError):
        t.state[0] = 0.0
    with pytest.raises(AttributeError):
        t.id = 3
