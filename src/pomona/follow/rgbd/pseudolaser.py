"""Obstacles ahead from the depth image: seed 001 §2.2.2's pseudo-2D laser.

Seed 001 samples a 1280 × 720 depth image at intervals to 640 points (every
second column), keeps the rows 0–600 (discarding the ground near the bottom),
and "for each column, the point with the minimum depth is selected, and its
pixel coordinates are converted to the robot coordinate system, forming the
pseudo-2D laser point set", which DBSCAN clusters; a cluster of more than 20
points closer than 1 m is an obstacle and stops the robot.

Here (:func:`pseudo_laser`):

1. sample ``columns`` columns, every ``width / columns``-th (all when
   ``columns ≥ width``), and the row band ``rows`` given as fractions of the
   height (seed: ``(0, 600/720)``);
2. a pixel is *valid* when it has a depth (finite, > 0) not beyond
   ``max_depth`` and its ``base_link`` height lies within ``z_band`` (ours: the
   row band alone does not remove the ground when the camera is pitched or low,
   nor the canopy overhead);
3. per column the valid pixel of minimum depth is kept (``inf`` for invalid,
   ``argmin`` down each column) and deprojected to ``base_link`` (x, y);
4. ``invalid_fraction`` is the share of sampled columns with *no measured depth
   at all* in the row band (a blinded or covered camera); a column that sees
   only far or out-of-band things is valid and adds no point.

:func:`depth_obstacles` hands the points to
:func:`pomona.follow.obstacles.obstacles_from_points` — the lidar path's steps
(corridor, target exclusion, DBSCAN, emergency within ``obstacles.distance``) —
with ``min_points = 20``. The points are in ``base_link``, so
``FollowConfig.front_offset`` is read as the distance from ``base_link`` to the
robot's front edge (the lidar path measures it from the laser, which sits at
the robot's centre in that set-up).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydantic import Field, model_validator

from pomona.config import ConfigModel
from pomona.errors import InputError
from pomona.follow.config import FollowConfig
from pomona.follow.obstacles import Obstacles, obstacles_from_points
from pomona.follow.rgbd.camera import CameraModel


class PseudoLaserConfig(ConfigModel):
    """The depth image's pseudo-2D laser (seed 001 §2.2.2)."""

    columns: int = Field(640, ge=1, description="seed 001: 1280 columns sampled at intervals to 640 points")
    rows: tuple[float, float] = Field((0.0, 600 / 720), description="row band as fractions of the height; seed 001: "
                                      "rows 0–600 of 720, discarding points near the ground")
    min_points: int = Field(20, ge=1, description="seed 001: minimum points per obstacle cluster")
    max_depth: float = Field(4.0, gt=0, description="depths beyond this are ignored (m; ours: the emergency distance "
                             "is FollowConfig.obstacles.distance = 1 m, the speed cap looks to slow_zone = 2 m)")
    z_band: tuple[float, float] = Field((0.05, 2.0), description="keep points at these heights in base_link (m; ours: "
                                        "drops the ground and overhead canopy)")

    @model_validator(mode="after")
    def _check(self) -> PseudoLaserConfig:
        if not 0.0 <= self.rows[0] < self.rows[1] <= 1.0:
            raise ValueError(f"rows {self.rows} must satisfy 0 ≤ start < end ≤ 1")
        if not self.z_band[0] < self.z_band[1]:
            raise ValueError(f"z_band {self.z_band} must be increasing")
        return self


@dataclass(frozen=True)
class PseudoScan:
    """The pseudo-laser: nearest valid point per sampled column, in ``base_link``."""

    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (N, 2) base_link x, y (m)
    pixels: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))  # (N, 2) their (u, v)
    heights: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (N,) base_link z (m)
    invalid_fraction: float = 0.0  # sampled columns with no depth at all in the row band
    n_columns: int = 0  # sampled columns


def sampled_columns(width: int, columns: int) -> np.ndarray:
    """Every ``width / columns``-th column index (all of them when ``columns ≥ width``)."""
    n = min(int(columns), int(width))
    return (np.arange(n) * int(width)) // n


def row_band(height: int, rows: tuple[float, float]) -> tuple[int, int]:
    """First and one-past-last row of the band ``rows`` (fractions of ``height``), at least one row."""
    r0 = min(int(round(rows[0] * height)), height - 1)
    return r0, max(int(round(rows[1] * height)), r0 + 1)


def pseudo_laser(depth, camera: CameraModel, cfg: PseudoLaserConfig | None = None) -> PseudoScan:
    """The pseudo-2D laser of a depth image ``(H, W)`` (m, 0 = none) seen by ``camera`` (seed 001 §2.2.2).

    Steps 1–4 of the module docstring, vectorised over the band (no loop per column).
    """
    cfg = cfg or PseudoLaserConfig()
    d = np.asarray(depth)
    if d.shape != (camera.height, camera.width):
        raise InputError(f"depth image {d.shape} does not match the {camera.height}×{camera.width} camera")
    if not np.issubdtype(d.dtype, np.floating):
        raise InputError(f"depth image must be float metres, not {d.dtype}")
    cols = sampled_columns(camera.width, cfg.columns)
    r0, r1 = row_band(camera.height, cfg.rows)
    band = d[r0:r1] if cols.size == camera.width else d[r0:r1][:, cols]  # (R, C) band of the sampled columns
    with np.errstate(invalid="ignore"):
        measured = (band > 0) & (band < np.inf)  # finite and positive (NaN compares False)
    # base_link height of pixel (v, u) at depth z: z · ray_z(v, u) + t_z, ray_z separable in u and v
    c, R = camera.config, camera.R
    yn = (np.arange(r0, r1) - c.cy) / c.fy
    xn = (cols - c.cx) / c.fx
    ray_z = ((R[2, 0] * xn)[None, :] + (R[2, 1] * yn + R[2, 2])[:, None]).astype(np.float32)
    z = np.where(measured, band, np.float32(0.0)).astype(np.float32, copy=False)
    height = z * ray_z
    height += np.float32(camera.t[2])
    valid = measured & (z <= cfg.max_depth) & (height >= cfg.z_band[0]) & (height <= cfg.z_band[1])
    masked = np.where(valid, z, np.float32(np.inf))
    best = np.argmin(masked, axis=0)  # nearest valid row per column
    k = np.arange(cols.size)
    hit = np.isfinite(masked[best, k])
    invalid = 1.0 - float(np.count_nonzero(measured.any(axis=0))) / float(cols.size)
    if not hit.any():
        return PseudoScan(invalid_fraction=invalid, n_columns=int(cols.size))
    uv = np.column_stack((cols[hit], best[hit] + r0))
    pts = camera.pixel_to_base(uv, masked[best[hit], k[hit]])
    return PseudoScan(points=pts[:, :2], pixels=uv.astype(np.int64), heights=pts[:, 2], invalid_fraction=invalid,
                      n_columns=int(cols.size))


def depth_obstacles(depth, camera: CameraModel, follow_cfg: FollowConfig, cfg: PseudoLaserConfig | None = None,
                    target_xy: np.ndarray | None = None, *, scan: PseudoScan | None = None) -> Obstacles:
    """Obstacles ahead from a depth image (seed 001 §2.2.2): :func:`pseudo_laser` then the lidar path's clustering.

    ``target_xy``: the locked target in ``base_link`` (its points are not an obstacle). The corridor and the
    distances are measured from ``follow_cfg.front_offset`` ahead of ``base_link``'s origin. ``scan``: the
    :func:`pseudo_laser` of this ``depth`` with this ``cfg`` if the caller has it already (``depth`` is then unused).
    """
    cfg = cfg or PseudoLaserConfig()
    if scan is None:
        scan = pseudo_laser(depth, camera, cfg)
    return obstacles_from_points(scan.points, follow_cfg, target_xy, scan.invalid_fraction, min_points=cfg.min_points)


_GROUND_VIEW: dict = {}


def ground_view(camera: CameraModel, follow_cfg: FollowConfig, step: int = 4,
                reach: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Pixels ``(rows, cols)`` (every ``step``-th) whose rays come down to the ground in the robot's corridor (its
    width plus ``lateral_margin``) within ``reach`` of its front edge.

    Such a pixel always has a depth — the ground, or something nearer on the way: an obstacle in the corridor
    blocks exactly these rays. (A front camera at 1 m with a 42–58° vertical field of view sees the ground only
    from ≈ 1.6–2.3 m ahead, so the rays over the emergency zone itself end on the ground beyond it.) Cached per
    camera and corridor.
    """
    oc = follow_cfg.obstacles
    key = (camera.config, follow_cfg.front_offset, follow_cfg.half_width, oc.lateral_margin, float(reach), int(step))
    hit = _GROUND_VIEW.get(key)
    if hit is None:
        rows, cols = np.arange(0, camera.height, step), np.arange(0, camera.width, step)
        ray = camera.rays_base(rows, cols)  # (R, C, 3): base_link direction per unit depth
        tz = float(camera.t[2])
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(ray[..., 2] < 0, -tz / ray[..., 2], np.inf)
        gx, gy = camera.t[0] + s * ray[..., 0], camera.t[1] + s * ray[..., 1]
        ahead = gx - follow_cfg.front_offset
        inside = np.isfinite(s) & (ahead >= 0) & (ahead <= reach) & \
            (np.abs(gy) <= follow_cfg.half_width + oc.lateral_margin)
        r, c = np.nonzero(inside)
        hit = (rows[r], cols[c])
        if len(_GROUND_VIEW) > 16:
            _GROUND_VIEW.clear()
        _GROUND_VIEW[key] = hit
    return hit


def corridor_blind_fraction(depth, camera: CameraModel, follow_cfg: FollowConfig, step: int = 4) -> float:
    """Share (0–1) of the :func:`ground_view` pixels without depth: how blind the camera is on the path ahead.

    The pseudo-laser's ``invalid_fraction`` counts columns with no depth at all; a crate 0.8 m ahead whose depth
    is lost (strong sun, closer than the sensor's minimum range) leaves the background behind it valid and would
    pass as free space. Missing depth where the ground or an obstacle must be seen is what the fail-safe needs
    (issue 9: stay safe when a sensor fails; the lidar path's REP 117 NaN rule). 0 when no pixel sees the corridor.
    """
    rows, cols = ground_view(camera, follow_cfg, step)
    if rows.size == 0:
        return 0.0
    d = np.asarray(depth)[rows, cols]
    with np.errstate(invalid="ignore"):
        bad = ~((d > 0) & np.isfinite(d))
    return float(np.count_nonzero(bad)) / float(d.size)
