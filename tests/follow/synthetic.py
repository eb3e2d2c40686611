"""Hand-built inputs for the ``pomona.follow`` tests: pinned configs, scans ray cast on segments, tracks.

The configs pin every value the tests compute their answers from, so retuning a default in
:mod:`pomona.follow.config` does not break a test (the values are the defaults of issue 5).
"""

from __future__ import annotations

import numpy as np

from pomona.follow.config import (FollowConfig, ObstacleConfig, PursuitConfig, SupervisorConfig, TargetConfig,
                                  VerifierConfig)
from pomona.tracking.track import Track, TrackStatus
from pomona.types import LaserScan

RANGE_MIN, RANGE_MAX = 0.05, 30.0

PURSUIT = PursuitConfig(lookahead=1.0, follow_distance=1.8, speed_gain=0.8, max_speed=1.6, max_accel=1.0,
                        brake_decel=2.0, max_yaw_rate=1.2, rotate_gain=1.5, rotate_deadband_deg=5.0,
                        breadcrumb_spacing=0.1, max_path_points=400)
OBSTACLES = ObstacleConfig(distance=1.0, lateral_margin=0.15, eps=0.15, min_points=5, target_clearance=0.45,
                           slow_zone=2.0, rotate_clear=0.15)
VERIFIER = VerifierConfig(radius=0.3, min_points=4, history=60, min_history=8, samples=3, max_distance=4.5,
                          min_std=(0.06, 0.06, 0.1), max_wait_s=3.0, same_track_factor=2.0)
TARGET = TargetConfig(target_id=None, acquire_range=(1.0, 3.0), acquire_half_angle_deg=45.0, acquire_min_hits=5,
                      jump_distance=0.6, lost_after_s=0.6, search_radius=1.0, search_growth=1.5, search_max=4.0,
                      centre_offset=0.08, position_accept=0.8, position_veto=2.0, position_min_score=0.7)
SUPERVISOR = SupervisorConfig(stop_distance=1.0, rotate_distance=1.5, stale_after_s=0.2, max_invalid_fraction=0.5,
                              max_clock_step_s=1.0, recover_scans=3)


def follow_config() -> FollowConfig:
    """A FollowConfig with every value pinned: front edge 0.6 m ahead of the laser, half width 0.45 m."""
    return FollowConfig(front_offset=0.6, half_width=0.45, target=TARGET.model_copy(), verifier=VERIFIER.model_copy(),
                        obstacles=OBSTACLES.model_copy(), pursuit=PURSUIT.model_copy(),
                        supervisor=SUPERVISOR.model_copy())


def segment_scan(segments: list[tuple[tuple[float, float], tuple[float, float]]], n: int = 3600, stamp_ns: int = 0,
                 intensity: float | None = None) -> LaserScan:
    """A 360° scan of ``n`` beams (from −π) whose ranges hit the given line segments (+inf elsewhere)."""
    ang = -np.pi + np.arange(n) * (2 * np.pi / n)
    d = np.column_stack((np.cos(ang), np.sin(ang)))
    r = np.full(n, np.inf)
    for a, b in segments:
        a, b = np.asarray(a, float), np.asarray(b, float)
        e = b - a
        den = d[:, 0] * e[1] - d[:, 1] * e[0]  # cross(d, e)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (a[0] * e[1] - a[1] * e[0]) / den  # cross(a, e) / cross(d, e)
            s = (a[0] * d[:, 1] - a[1] * d[:, 0]) / den  # cross(a, d) / cross(d, e)
        hit = (np.abs(den) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
        r = np.where(hit & (t < r), t, r)
    inten = None if intensity is None else np.where(np.isfinite(r), intensity, 0.0)
    return LaserScan(r.astype(np.float32), -np.pi, 2 * np.pi / n, RANGE_MIN, RANGE_MAX, stamp_ns, "laser", inten)


def beam_scan(beams: dict[int, float], fill: float = np.inf, stamp_ns: int = 0) -> LaserScan:
    """A 360-beam scan at 1° (beam at −180° + i°): ``beams`` maps an angle in whole degrees to its range."""
    r = np.full(360, fill, np.float64)
    for deg, rng in beams.items():
        r[int(deg) + 180] = rng
    return LaserScan(r.astype(np.float32), -np.pi, np.pi / 180, RANGE_MIN, RANGE_MAX, stamp_ns, "laser")


def uniform_scan(value: float, stamp_ns: int, n: int = 720) -> LaserScan:
    """A 360° scan with every range ``value`` (+inf: an empty world; NaN: a broken sensor)."""
    return LaserScan(np.full(n, value, np.float32), -np.pi, 2 * np.pi / n, RANGE_MIN, RANGE_MAX, stamp_ns, "laser")


def track(tid: int, x: float, y: float, vx: float = 0.0, vy: float = 0.0, *, hits: int = 10, misses: int = 0,
          stamp_ns: int = 0, last_update_ns: int | None = None, score: float = 1.0) -> Track:
    """A confirmed (or, with ``misses``, coasting) constant-velocity track at ``(x, y)``."""
    return Track(
        id=tid, state=np.array([x, y, vx, vy]), covariance=np.eye(4) * 0.01,
        status=TrackStatus.COASTING if misses else TrackStatus.CONFIRMED, hits=hits, misses=misses, birth_ns=0,
        last_update_ns=stamp_ns if last_update_ns is None else last_update_ns, stamp_ns=stamp_ns, score=score)


class StubVerifier:
    """A verifier whose readiness and verdict the test sets; it records what it was asked."""

    def __init__(self, ready: bool = True, accept: bool = True, distance: float = 1.0) -> None:
        self.is_ready, self.accept, self.dist = ready, accept, distance
        self.learned: list[np.ndarray] = []
        self.calls: list[tuple[list[np.ndarray], float]] = []
        self.resets = 0

    def reset(self) -> None:
        """Count the resets (a new lock)."""
        self.resets += 1

    def learn(self, signature: np.ndarray) -> None:
        """Record a learned signature."""
        self.learned.append(np.asarray(signature))

    def ready(self) -> bool:
        """The readiness the test set."""
        return self.is_ready

    def verify(self, signatures, factor: float = 1.0):
        """The verdict the test set; records the call."""
        from pomona.follow.verify import Verdict

        self.calls.append((list(signatures), factor))
        return Verdict(self.accept, self.dist)
