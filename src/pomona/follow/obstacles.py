"""Obstacles in front of the robot from a 2D scan: seed 001 §2.2.2 on lidar points.

Seed 001 makes a pseudo-2D laser from the depth image, keeps the points closer
than 1 m, clusters them with DBSCAN and calls a cluster with more points than a
threshold an obstacle; any obstacle triggers the emergency stop. A 2D lidar gives
the laser points directly. Here:

1. the *corridor* is the robot's width plus ``lateral_margin`` on each side, from
   the front edge (``front_offset`` ahead of the laser) forward; points inside the
   footprint (self-hits) are ignored;
2. points within ``target_clearance`` of the locked target are the target, not an
   obstacle (the target closer than 1 m is the supervisor's *stop*, not an
   emergency);
3. DBSCAN (``eps``, ``min_samples = 1``; scipy connected components, equal to
   scikit-learn's partition) over the corridor points
   out to ``slow_zone``; clusters of at least ``min_points`` points are obstacles;
4. ``emergency`` when an obstacle has a point within ``distance`` of the front;
   ``free`` is the distance from the front to the nearest obstacle point (for the
   speed cap ``v ≤ √(2·a·free)``, :mod:`pomona.follow.pursuit`);
5. :func:`footprint_clearance`: anything but the target closer than
   ``side_clearance`` to the footprint — a person passing at the side — stops the
   robot too (an emergency stop; seed 001 watches only the front, a lidar sees all round);
6. ``invalid_fraction``: the share of the beams pointing into the near corridor
   that are NaN, −inf or not above ``range_min`` (REP 117: erroneous or too close;
   +inf is "no return" and is fine) — the supervisor goes fail-safe when it
   cannot see ahead.

The same :class:`Obstacles` result comes from the depth image's pseudo-laser
(:mod:`pomona.follow.rgbd.pseudolaser`, issue 9) through :func:`obstacles_from_points`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pomona.follow.config import FollowConfig
from pomona.geometry import rect_distance
from pomona.types import LaserScan


@dataclass(frozen=True)
class Obstacles:
    """Obstacle clusters ahead: their centroids, sizes, distances from the front edge (m)."""

    centroids: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (K, 2) scan frame
    sizes: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    distances: np.ndarray = field(default_factory=lambda: np.zeros(0))  # nearest point of each, from the front
    emergency: bool = False
    free: float = float("inf")  # nearest obstacle point from the front (m)
    invalid_fraction: float = 0.0

    @property
    def count(self) -> int:
        """Number of obstacle clusters."""
        return int(self.sizes.size)


def corridor_sector(cfg: FollowConfig) -> float:
    """Half-angle (rad) of the beams that can hit the near corridor (front edge to ``distance`` ahead)."""
    half = cfg.half_width + cfg.obstacles.lateral_margin
    return float(np.arctan2(half, max(cfg.front_offset, 1e-3)))


def invalid_fraction(scan: LaserScan, half_angle: float) -> float:
    """Share of the beams within ``half_angle`` of the laser's x axis that are NaN, −inf or ≤ ``range_min``."""
    ang = scan.angles()
    sel = np.abs(np.arctan2(np.sin(ang), np.cos(ang))) <= half_angle
    if not sel.any():
        return 0.0
    r = scan.ranges[sel]
    with np.errstate(invalid="ignore"):
        bad = np.isnan(r) | (r == -np.inf) | (np.isfinite(r) & (r <= np.float32(scan.range_min)))
    return float(np.count_nonzero(bad)) / float(r.size)


def detect_obstacles(scan: LaserScan, cfg: FollowConfig, target_xy: np.ndarray | None = None,
                     points: np.ndarray | None = None) -> Obstacles:
    """Obstacle clusters in the corridor ahead of the robot (seed 001 §2.2.2); ``target_xy`` in the scan frame.

    ``points``: ``scan.points()`` if the caller has them already.
    """
    bad = invalid_fraction(scan, corridor_sector(cfg))
    pts = scan.points() if points is None else points
    return obstacles_from_points(pts, cfg, target_xy, bad)


def obstacles_from_points(pts: np.ndarray, cfg: FollowConfig, target_xy: np.ndarray | None = None,
                          invalid: float = 0.0, min_points: int | None = None) -> Obstacles:
    """Steps 1–4 of the module docstring on 2D points ``(N, 2)`` in the frame ``cfg.front_offset`` is measured in.

    The lidar's scan points and the depth image's pseudo-laser (:mod:`pomona.follow.rgbd.pseudolaser`) both end
    here, so the supervisor gets the same :class:`Obstacles` from either. ``invalid`` is passed through as
    ``invalid_fraction``; ``min_points`` overrides ``cfg.obstacles.min_points`` (seed 001's pseudo-laser: 20).
    """
    oc = cfg.obstacles
    need = oc.min_points if min_points is None else int(min_points)
    pts = np.asarray(pts, float).reshape(-1, 2)
    if pts.shape[0]:
        half = cfg.half_width + oc.lateral_margin
        ahead = pts[:, 0] - cfg.front_offset
        keep = (ahead >= 0.0) & (ahead <= max(oc.slow_zone, oc.distance)) & (np.abs(pts[:, 1]) <= half)
        if target_xy is not None and oc.target_clearance > 0 and np.all(np.isfinite(target_xy)):
            keep &= np.hypot(pts[:, 0] - target_xy[0], pts[:, 1] - target_xy[1]) > oc.target_clearance
        pts = pts[keep]
    if pts.shape[0] < need:
        return Obstacles(invalid_fraction=invalid)
    labels = _dbscan(pts, oc.eps)
    counts = np.bincount(labels)
    big = np.flatnonzero(counts >= need)
    if not big.size:
        return Obstacles(invalid_fraction=invalid)
    d_all = pts[:, 0] - cfg.front_offset
    cents = np.array([pts[labels == k].mean(axis=0) for k in big])
    dists = np.array([d_all[labels == k].min() for k in big])
    return Obstacles(centroids=cents, sizes=counts[big].astype(np.int64), distances=dists,
                     emergency=bool((dists <= oc.distance).any()), free=float(dists.min()), invalid_fraction=invalid)


def merge_obstacles(a: Obstacles, b: Obstacles) -> Obstacles:
    """Both sensors' obstacles as one (lidar + depth pseudo-laser): an emergency if either sees one.

    The clusters are concatenated (``a``'s first) and ``free`` is the nearer of the two. ``invalid_fraction``
    is ``a``'s, the primary sensor's: a lidar that sees ahead keeps the robot safe when the camera is blinded
    (strong light), so only the lidar's blindness is a fail-safe.
    """
    return Obstacles(centroids=np.concatenate((a.centroids.reshape(-1, 2), b.centroids.reshape(-1, 2))),
                     sizes=np.concatenate((a.sizes, b.sizes)).astype(np.int64),
                     distances=np.concatenate((a.distances, b.distances)),
                     emergency=bool(a.emergency or b.emergency), free=float(min(a.free, b.free)),
                     invalid_fraction=float(a.invalid_fraction))


def nearest_other(scan: LaserScan, target_xy: np.ndarray | None, clearance: float,
                  points: np.ndarray | None = None) -> float:
    """Distance from the laser to the nearest valid scan point that is not the target (inf: none)."""
    pts = scan.points() if points is None else points
    if target_xy is not None and np.all(np.isfinite(target_xy)):
        pts = pts[np.hypot(pts[:, 0] - target_xy[0], pts[:, 1] - target_xy[1]) > clearance]
    return float(np.hypot(pts[:, 0], pts[:, 1]).min()) if pts.shape[0] else float("inf")


def footprint_clearance(points: np.ndarray, cfg: FollowConfig, target_xy: np.ndarray | None = None) -> float:
    """Distance (m) from the robot's footprint to the nearest scan point that is not the target (inf: none).

    The footprint is the rectangle ``|x| ≤ front_offset``, ``|y| ≤ half_width`` about the laser.
    """
    pts = points
    if target_xy is not None and np.all(np.isfinite(target_xy)) and pts.shape[0]:
        pts = pts[np.hypot(pts[:, 0] - target_xy[0], pts[:, 1] - target_xy[1]) > cfg.obstacles.target_clearance]
    if not pts.shape[0]:
        return float("inf")
    return float(max(rect_distance(pts, cfg.front_offset, cfg.half_width).min(), 0.0))


def _dbscan(pts: np.ndarray, eps: float) -> np.ndarray:
    """DBSCAN labels with ``min_samples = 1``: every point is a core point, so the clusters are the
    connected components of the graph joining points closer than ``eps`` (single linkage at ``eps``).

    Computed with scipy (a k-d tree's pairs within ``eps`` and sparse connected components), which gives
    the same partition as ``sklearn.cluster.DBSCAN(eps, min_samples=1)`` (tested) at a fraction of its
    per-call overhead (≈ 17 ms per call measured here, most of it thread-pool set-up, against ≈ 0.1 ms).
    Labels are numbered in order of each cluster's first point.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = pts.shape[0]
    pairs = cKDTree(pts).query_pairs(eps, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    _, first = np.unique(labels, return_index=True)
    order = np.empty_like(first)
    order[np.argsort(first)] = np.arange(first.size)
    return order[labels]
