"""End-to-end tracker scenarios with ground truth: crossings, occlusion, a robot turning in place."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from pomona.geometry import se2_compose
from pomona.tracking import Tracker, TrackerConfig, to_fixed_frame

HZ = 15
S = 1_000_000_000
DT_NS = S // HZ


def _run(truth: np.ndarray, visible: np.ndarray | None = None, noise: float = 0.05, seed: int = 0, **cfg):
    """Track ``truth`` (K scans × P people × 2) seen with Gaussian noise; returns per-scan outputs."""
    rng = np.random.default_rng(seed)
    tr = Tracker(TrackerConfig(**cfg))
    outs = []
    for k in range(truth.shape[0]):
        pts = truth[k] if visible is None else truth[k][visible[k]]
        outs.append(tr.update(k * DT_NS, pts + rng.normal(0, noise, pts.shape)))
    return outs, tr


def _ids_per_person(outs, truth, radius=0.5, start=10):
    """For each person, the set of track ids matched to it (optimal matching within ``radius``) from scan ``start``."""
    ids = [set() for _ in range(truth.shape[1])]
    missing = [0] * truth.shape[1]
    for k in range(start, len(outs)):
        if not outs[k]:
            missing = [m + 1 for m in missing]
            continue
        pos = np.array([t.position for t in outs[k]])
        d = np.linalg.norm(truth[k][:, None] - pos[None], axis=-1)
        r, c = linear_sum_assignment(np.where(d < radius, d, 1e6))
        matched = {int(i): outs[k][j].id for i, j in zip(r, c) if d[i, j] < radius}
        for p in range(truth.shape[1]):
            if p in matched:
                ids[p].add(matched[p])
            else:
                missing[p] += 1
    return ids, missing


def _walk(start, velocity, n):
    t = np.arange(n)[:, None] / HZ
    return np.asarray(start, float) + t * np.asarray(velocity, float)


@pytest.mark.parametrize("model", ["cv", "ct"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_head_on_passing_at_half_a_metre_keeps_ids(model, seed):
    n = 8 * HZ  # they meet at t ≈ 4.2 s
    truth = np.stack([_walk((-5, 0.25), (1.2, 0), n), _walk((5, -0.25), (-1.2, 0), n)], axis=1)
    outs, tr = _run(truth, seed=seed, motion_model=model)
    ids, missing = _ids_per_person(outs, truth)
    assert [len(s) for s in ids] == [1, 1] and ids[0] != ids[1]
    assert missing == [0, 0]
    assert tr.next_id - 1 == 2  # no spurious track was ever started


@pytest.mark.parametrize("model", ["cv", "ct"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_perpendicular_crossing_at_half_a_metre_keeps_ids(model, seed):
    n = 8 * HZ
    d = 0.5 * np.sqrt(2)  # offset giving a closest approach of 0.5 m at equal speeds
    truth = np.stack([_walk((-5, 0), (1.2, 0), n), _walk((d, -5), (0, 1.2), n)], axis=1)
    gap = np.linalg.norm(truth[:, 0] - truth[:, 1], axis=1).min()
    assert gap == pytest.approx(0.5, abs=0.02)
    outs, tr = _run(truth, seed=seed, motion_model=model)
    ids, missing = _ids_per_person(outs, truth)
    assert [len(s) for s in ids] == [1, 1] and ids[0] != ids[1]
    assert missing == [0, 0]


@pytest.mark.parametrize("behind", [0.5, 1.0])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_person_hidden_for_one_second_behind_another_keeps_id(seed, behind):
    """Sensor at the origin; A stands at (3, 0); B walks ``behind`` m behind A and is hidden for 1 s."""
    n = 6 * HZ
    a = np.tile([3.0, 0.0], (n, 1))
    b = _walk((3.0 + behind, -3.0), (0.0, 1.2), n)
    truth = np.stack([a, b], axis=1)
    hidden = np.abs(b[:, 1]) < 0.6  # 1.2 m of path at 1.2 m/s
    assert hidden.sum() == HZ
    visible = np.ones((n, 2), bool)
    visible[:, 1] = ~hidden
    outs, tr = _run(truth, visible=visible, seed=seed)
    first_hidden = int(np.argmax(hidden))
    during = outs[first_hidden + HZ - 1]
    assert len(during) == 2  # B is coasting, not deleted
    ids, _ = _ids_per_person(outs, truth, radius=0.6)
    # B is only checked while visible: it must be matched to one id before and after
    ids_b_visible = set()
    for k in range(10, n):
        if not hidden[k]:
            near = [t.id for t in outs[k] if np.linalg.norm(t.position - b[k]) < 0.5]
            assert len(near) == 1, f"scan {k}: {near}"
            ids_b_visible.add(near[0])
    assert len(ids_b_visible) == 1
    assert len(ids[0]) == 1 and ids[0] != ids_b_visible
    assert tr.next_id - 1 == 2


def test_person_lost_longer_than_coast_time_gets_a_new_id():
    """The counterpart: hidden 3 s (> max_coast_s = 2 s), B comes back as a new track."""
    n = 8 * HZ
    b = _walk((4.0, -4.0), (0.0, 1.2), n)
    visible = (np.abs(b[:, 1]) > 1.8)[:, None]
    outs, tr = _run(b[:, None], visible=visible)
    assert tr.next_id - 1 == 2


@pytest.mark.parametrize("omega", [0.5, 0.8, 1.0])
def test_robot_turning_in_place_makes_no_ghost_tracks(omega):
    """Static people, robot yawing at ``omega`` rad/s, laser 0.3 m ahead of the base; detections mapped with odometry."""
    rng = np.random.default_rng(4)
    people = np.array([[3.0, 0.0], [0.0, 4.0], [-2.0, -2.0], [5.0, 3.0], [-6.0, 1.0]])
    mount = np.array([0.3, 0.0, 0.0])
    tr = Tracker()
    counts, velocities = [], []
    for k in range(10 * HZ):
        base = np.array([0.0, 0.0, omega * k / HZ])
        laser = se2_compose(base, mount)  # pose of the laser in the fixed frame
        c, s = np.cos(laser[2]), np.sin(laser[2])
        in_scan = (people - laser[:2]) @ np.array([[c, -s], [s, c]])  # R(−θ)(p − t)
        in_scan += rng.normal(0, 0.05, in_scan.shape)
        out = tr.update(k * DT_NS, to_fixed_frame(in_scan, laser))
        counts.append(len(out))
        velocities.append([t.velocity for t in out])
    assert counts[5:] == [5] * (len(counts) - 5)
    assert tr.next_id - 1 == 5
    final = np.array(sorted((t.x, t.y) for t in out))
    assert np.allclose(final, np.array(sorted(map(tuple, people))), atol=0.1)
    mean_velocity = np.mean(velocities[-3 * HZ:], axis=0)  # per track, over the last 3 s
    assert np.linalg.norm(mean_velocity, axis=1).max() < 0.1


def test_robot_turning_without_the_odometry_transform_does_make_ghosts():
    """Control for the test above: tracked in the scan frame, people sweep past at ω r and tracks break."""
    rng = np.random.default_rng(4)
    people = np.array([[3.0, 0.0], [0.0, 4.0], [-2.0, -2.0], [5.0, 3.0], [-6.0, 1.0]])
    tr = Tracker()
    for k in range(10 * HZ):
        th = 1.0 * k / HZ
        c, s = np.cos(th), np.sin(th)
        in_scan = people @ np.array([[c, -s], [s, c]]) + rng.normal(0, 0.05, people.shape)
        tr.update(k * DT_NS, in_scan)
    assert tr.next_id - 1 > 5
