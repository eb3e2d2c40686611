"""Trunk candidates: points whose neighbourhood's principal axis is near vertical (seed 004 §2.5.2, eqs. 26–28, Fig. 12a).

For each point, its ``k`` nearest neighbours (``scipy.spatial.cKDTree``) give the
mean ``p̄`` (eq. 26), the centred set (eq. 27) and the covariance
``COV = PᵀP / m`` (eq. 28); the eigenvector ``v0`` of the largest eigenvalue is the
direction of largest spread. A trunk is a cylinder parallel to ``z``; ground,
foliage and side branches spread sideways. Points whose ``v0`` makes more than
``max_angle`` with ``z`` are dropped.

Speed: the cloud is first thinned to one point per ``voxel`` cube (the point
nearest each occupied voxel's centroid is *not* needed: we keep the first point of
each voxel, in input order, which is deterministic), and the eigenvector comes
from the closed-form eigenvalues of a symmetric 3×3 matrix (trigonometric method)
— tested against ``numpy.linalg.eigh``.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field
from scipy.spatial import cKDTree

from pomona.config import ConfigModel


class VerticalConfig(ConfigModel):
    """The PCA verticality filter (seed 004 §2.5.2); the seed gives no values, these are ours (BENCHMARKS.md)."""

    enabled: bool = Field(True, description="False: every row point is a candidate (the seed's Fig. 19a ablation)")
    k: int = Field(12, ge=4, le=200, description="neighbours per point (the seed's K-D tree search); with the voxel they must span more height than a trunk's width")
    max_angle_deg: float = Field(25.0, gt=0, le=90, description="max angle between v0 and z (deg)")
    voxel: float = Field(0.05, ge=0, description="thin the cloud to one point per voxel of this size (m) first; 0: off")
    min_linearity: float = Field(0.0, ge=0, le=1, description="min (λ0 − λ1)/λ0 (0: off — the seed uses the angle only)")


def voxel_thin(points: np.ndarray, size: float) -> np.ndarray:
    """Indices of the first point in each occupied ``size`` voxel (sorted, deterministic)."""
    p = np.asarray(points)
    if size <= 0 or p.shape[0] == 0:
        return np.arange(p.shape[0])
    cell = np.floor(p / size).astype(np.int64)
    cell -= cell.min(axis=0)
    dims = cell.max(axis=0) + 1
    key = (cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]
    _, first = np.unique(key, return_index=True)
    return np.sort(first)


def principal_axes(cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (descending, ``(N, 3)``) and the principal eigenvector ``v0`` ``(N, 3)`` of symmetric 3×3 matrices.

    Closed form (Smith 1961): ``λ = q + 2p·cos(φ + 2πj/3)``; ``v0`` is the largest
    cross product of two rows of ``COV − λ0·I``. Where ``λ0`` is (nearly) repeated the
    direction is ill-defined and any unit vector in its eigenspace is returned; where the
    matrix is zero (all neighbours at one point) the x axis is, so it never passes as vertical.
    """
    a = np.asarray(cov, dtype=np.float64)
    xx, yy, zz = a[:, 0, 0], a[:, 1, 1], a[:, 2, 2]
    xy, xz, yz = a[:, 0, 1], a[:, 0, 2], a[:, 1, 2]
    q = (xx + yy + zz) / 3.0
    p1 = xy * xy + xz * xz + yz * yz
    p2 = (xx - q) ** 2 + (yy - q) ** 2 + (zz - q) ** 2 + 2.0 * p1
    p = np.sqrt(p2 / 6.0)
    safe = np.where(p > 1e-300, p, 1.0)
    bxx, byy, bzz = (xx - q) / safe, (yy - q) / safe, (zz - q) / safe
    bxy, bxz, byz = xy / safe, xz / safe, yz / safe
    det_b = bxx * (byy * bzz - byz * byz) - bxy * (bxy * bzz - byz * bxz) + bxz * (bxy * byz - byy * bxz)
    phi = np.arccos(np.clip(det_b / 2.0, -1.0, 1.0)) / 3.0
    l0 = q + 2.0 * p * np.cos(phi)
    l2 = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    l1 = 3.0 * q - l0 - l2
    lam = np.column_stack((l0, l1, l2))
    r0 = np.column_stack((xx - l0, xy, xz))
    r1 = np.column_stack((xy, yy - l0, yz))
    r2 = np.column_stack((xz, yz, zz - l0))
    c = np.stack((np.cross(r0, r1), np.cross(r0, r2), np.cross(r1, r2)), axis=1)  # (N, 3, 3)
    norms = np.einsum("nij,nij->ni", c, c)
    best = np.argmax(norms, axis=1)
    v = c[np.arange(c.shape[0]), best]
    nv = np.sqrt(norms[np.arange(c.shape[0]), best])
    # a degenerate (zero or isotropic) neighbourhood has no principal axis: call it horizontal, never a trunk
    v = np.where(nv[:, None] > 1e-30, v / np.where(nv > 1e-30, nv, 1.0)[:, None], np.array([1.0, 0.0, 0.0]))
    return lam, v


def neighbourhood_covariances(points: np.ndarray, k: int, workers: int = 1) -> np.ndarray:
    """Eqs. 26–28 for every point over its ``k`` nearest neighbours (itself included): ``(N, 3, 3)``.

    The tree is built unbalanced (``balanced_tree=False``: a third faster to build and
    query for the few thousand thinned points of a row; the neighbours are the same).
    """
    p = np.asarray(points, dtype=np.float64)
    k = int(min(k, p.shape[0]))
    _, idx = cKDTree(p, balanced_tree=False, compact_nodes=False).query(p, k, workers=workers)
    g = p.astype(np.float32)[idx.reshape(p.shape[0], k)]  # centred neighbourhoods of a few cm: float32 is plenty
    g -= g.mean(axis=1, keepdims=True)  # eqs. 26–27
    cov = np.empty((p.shape[0], 3, 3))
    for i in range(3):  # eq. 28, the six distinct entries
        for j in range(i, 3):
            cov[:, i, j] = cov[:, j, i] = np.einsum("nk,nk->n", g[:, :, i], g[:, :, j]) / k
    return cov


def vertical_candidates(points: np.ndarray, cfg: VerticalConfig | None = None) -> np.ndarray:
    """Indices into ``points`` of the trunk candidates (seed §2.5.2), after the voxel thinning."""
    cfg = cfg or VerticalConfig()
    p = np.asarray(points, dtype=np.float64)
    keep = voxel_thin(p, cfg.voxel)
    if not cfg.enabled:
        return keep
    if keep.size < max(cfg.k, 4):
        return keep[:0]  # too few points for a neighbourhood: no candidates
    lam, v0 = principal_axes(neighbourhood_covariances(p[keep], cfg.k))
    ok = np.abs(v0[:, 2]) >= np.cos(np.radians(cfg.max_angle_deg))
    if cfg.min_linearity > 0:
        ok &= (lam[:, 0] - lam[:, 1]) >= cfg.min_linearity * np.maximum(lam[:, 0], 1e-30)
    return keep[ok]
