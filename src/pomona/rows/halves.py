"""The two half revolutions of a calibration run (seed 004 §3.1.1; Alismail & Browning): the machinery of
:func:`pomona.rows.calibrate.calibrate`.

* :func:`split_revolution` — the beams of the first and second half turn;
* the parametrisation: six extrinsic parameters ``p`` → ``φ = (vec R_c, t_c)``, in which eq. 13
  is linear for fixed beams (``p_O3d = G·φ``);
* :class:`_Half` — one half's beams, subsampled by direction, with their ``G`` matrices;
* local planes (PCA of each point's neighbours), point-to-plane pairing between the halves,
  and the rows of the linear least-squares design;
* the scaling of Jacobian columns (angles by a lever arm) for the observability test.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from pomona.errors import InputError
from pomona.rows.assemble import Extrinsics, beam_points, roll_points, rot_x

_ANGLES = {"roll", "pitch", "yaw"}
_REVOLUTION_TOL = 1e-6  # rad: a recording "exactly one turn" long may fall short by rounding only


# --------------------------------------------------------------------------- revolution split


def split_revolution(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The beams of the first and second half of one servo revolution (seed 004 §3.1.1; Alismail & Browning).

    ``theta`` is the per-beam servo angle (rad) in time order, as
    :func:`.timesync.servo_angle_at` gives it (wrapped or not: it is unwrapped here;
    NaN beams belong to neither half). With ``θ0`` the first valid angle and the
    servo turning either way, the first half is ``|θ − θ0| ∈ [0, π)`` and the second
    ``[π, 2π)``; beams past one revolution are left out. Raises
    :class:`~pomona.errors.InputError` when the angles cover less than a full
    revolution (2π), or when the servo turns back.
    """
    th = np.ravel(np.asarray(theta, dtype=np.float64))
    finite = np.isfinite(th)
    if np.count_nonzero(finite) < 2:
        raise InputError(f"no servo angles to split into a revolution ({np.count_nonzero(finite)} finite of {th.size})")
    tu = np.unwrap(th[finite])
    prog = tu - tu[0]
    sign = 1.0 if prog[-1] >= 0 else -1.0
    prog = sign * prog
    back = np.maximum.accumulate(prog) - prog
    if back.max() > np.radians(1.0):
        raise InputError(f"the servo angle turns back by {np.degrees(back.max()):.1f}° within the recording; "
                         "calibration needs one revolution in one direction")
    covered = prog.max()
    if covered < 2 * np.pi - _REVOLUTION_TOL:
        raise InputError(f"the servo angles cover {np.degrees(covered):.1f}°, less than one full revolution (360°); "
                         "record at least one complete turn of the servo")
    first = np.zeros(th.size, dtype=bool)
    second = np.zeros(th.size, dtype=bool)
    first[finite] = prog < np.pi
    second[finite] = (prog >= np.pi) & (prog < 2 * np.pi)
    return first, second


# --------------------------------------------------------------------------- helpers


def _params6(e: Extrinsics) -> np.ndarray:
    return np.array([*e.rpy, *e.xyz], dtype=np.float64)


def _extrinsics(p6: np.ndarray) -> Extrinsics:
    return Extrinsics(tuple(float(v) for v in p6[:3]), tuple(float(v) for v in p6[3:]))


def _phi(p6: np.ndarray) -> np.ndarray:
    """``(vec R_c, t_c)``, column-major ``vec``: eq. 13 is linear in these 12 numbers."""
    e = _extrinsics(p6)
    return np.concatenate((e.rotation.ravel(order="F"), e.translation))


def _dphi(p6: np.ndarray, idx: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """``∂φ/∂p`` (12 × len(idx)) by central differences (φ is smooth; error O(h²))."""
    cols = []
    for i in idx:
        dp = np.zeros(6)
        dp[i] = h
        cols.append((_phi(p6 + dp) - _phi(p6 - dp)) / (2 * h))
    return np.stack(cols, axis=1)


def _as_flat(ranges, beam_angles, theta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    try:
        r, a, th = np.broadcast_arrays(np.asarray(ranges, dtype=np.float64), np.asarray(beam_angles, dtype=np.float64),
                                       np.asarray(theta, dtype=np.float64))
    except ValueError as exc:
        raise InputError(f"ranges {np.shape(ranges)}, beam angles {np.shape(beam_angles)} and servo angles "
                         f"{np.shape(theta)} must have one value per beam ({exc})") from None
    return r.ravel(), a.ravel(), th.ravel()


def _direction_pick(directions: np.ndarray, cell: float) -> np.ndarray:
    """Indices of the first beam (in time) in each ``cell``-sized cube of the unit beam directions, sorted.

    A deterministic subsample that depends on the beam directions only, never on the
    measured ranges: a metric voxel grid would keep a voxel's single noise-tail point
    as surely as one of the hundreds on the surface, and with walls parallel to the
    grid the kept points sit off the walls coherently (measured: 0.08° of yaw bias at
    σ = 1.5 cm). Equal solid angle per kept beam.
    """
    if cell <= 0:
        return np.arange(len(directions))
    keys = np.floor(directions / cell).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return np.sort(first)


class _Half:
    """The kept beams of one half revolution, with what does not depend on the extrinsics precomputed.

    ``G`` (N, 3, 12) writes eq. 13 as ``p = G·φ``, ``φ = (vec R_c, t_c)`` (column-major
    ``vec``): ``R_x(θ)(R l + t) = [l_1 R_x(θ), l_2 R_x(θ), l_3 R_x(θ), R_x(θ)]·φ``. It is
    only used for the Jacobian rows (projections go through :func:`.assemble.roll_points`;
    the tests check the two agree). Each point's ``k`` neighbours within its own half
    are found once, at the prior: an extrinsic change of a degree moves neighbouring
    points of one half together (to a few tenths of a millimetre), so the sets stay
    valid, while their centroids and normals are recomputed every iteration.
    """

    def __init__(self, laser: np.ndarray, theta: np.ndarray):
        self.laser = laser
        self.theta = theta
        rx = rot_x(theta)
        self.G = np.concatenate([laser[:, c, None, None] * rx for c in range(3)] + [rx], axis=2)
        self.idx: np.ndarray | None = None
        self.G_mean: np.ndarray | None = None

    def project(self, e: Extrinsics) -> np.ndarray:
        """This half's points in O3d with extrinsics ``e`` (eq. 13)."""
        return roll_points(self.laser, self.theta, e)

    def planes(self, e: Extrinsics, k: int) -> _Planes:
        """Local planes of this half's points with ``e`` (the ``k`` neighbours are fixed at the first call)."""
        points = self.project(e)
        if self.idx is None:
            k = min(k, len(points))
            _, idx = cKDTree(points).query(points, k=k)
            self.idx = idx.reshape(len(points), k)
            self.G_mean = np.concatenate([self.G[self.idx[i:i + 4096]].mean(axis=1)
                                          for i in range(0, len(points), 4096)])
        return _planes(points, self.idx)


def _prepare(ranges, beam_angles, theta, initial: Extrinsics, cell_deg: float, min_points: int,
             min_range: float, max_range: float) -> tuple[_Half, _Half]:
    r, a, th = _as_flat(ranges, beam_angles, theta)
    first, second = split_revolution(th)
    valid = np.isfinite(r) & np.isfinite(a) & (r >= min_range) & (r <= max_range)
    halves = []
    for name, m in (("first", first), ("second", second)):
        sel = np.flatnonzero(m & valid)
        if sel.size < min_points:
            raise InputError(f"the {name} half revolution has {sel.size} valid ranges (of {np.count_nonzero(m)} "
                             f"beams), need at least {min_points}; ranges must be finite and within "
                             f"[{min_range}, {max_range}] m")
        dirs = roll_points(beam_points(1.0, a[sel]), th[sel], Extrinsics(initial.rpy))
        keep = sel[_direction_pick(dirs, np.radians(cell_deg))]
        halves.append(_Half(beam_points(r[keep], a[keep]), th[keep]))
    return halves[0], halves[1]


@dataclass(frozen=True)
class _Planes:
    """Local planes of a cloud: each point's k-NN PCA plane (seed 004 §3.1.1: "distance from a point to a plane")."""

    points: np.ndarray    # (N, 3)
    tree: cKDTree
    centroid: np.ndarray  # (N, 3)
    normal: np.ndarray    # (N, 3), unit
    curvature: np.ndarray  # (N,) λ0/(λ0+λ1+λ2): 0 on a plane, 1/3 for isotropic scatter


def _planes(points: np.ndarray, idx: np.ndarray | None, k: int = 12) -> _Planes:
    """The PCA plane of every point's neighbours ``idx`` (k-NN when None; one batched 3×3 ``eigh``)."""
    tree = cKDTree(points)
    if idx is None:
        _, idx = tree.query(points, k=min(k, len(points)))
        idx = idx.reshape(len(points), -1)
    nb = points[idx]
    c = nb.mean(axis=1)
    x = nb - c[:, None, :]
    cov = np.einsum("nki,nkj->nij", x, x) / idx.shape[1]
    w, v = np.linalg.eigh(cov)
    curv = w[:, 0] / np.maximum(w.sum(axis=1), 1e-300)
    return _Planes(points, tree, c, v[:, :, 0], curv)


@dataclass(frozen=True)
class _Matches:
    query: np.ndarray     # (M,) kept query indices
    target: np.ndarray    # (M,) their nearest target point
    residual: np.ndarray  # (M,) n·(q − c) of the target point's plane


def _match(planes: _Planes, query: np.ndarray, max_distance: float, planarity: float) -> _Matches:
    """Nearest target point of each query; kept when its plane is planar and the pair within ``max_distance``."""
    dist, j = planes.tree.query(query, k=1, distance_upper_bound=max_distance)
    q = np.flatnonzero(np.isfinite(dist))
    j = j[q]
    res = np.einsum("ni,ni->n", query[q] - planes.centroid[j], planes.normal[j])
    ok = (planes.curvature[j] <= planarity) & (np.abs(res) <= max_distance)
    return _Matches(q[ok], j[ok], res[ok])


def _design_rows(src: _Half, tgt: _Half, planes: _Planes, m: _Matches) -> np.ndarray:
    """Rows ``g`` with residual ``g·φ = n·(p_src − c_tgt)`` for frozen pairs and normals.

    ``p = G·φ`` per beam and the target centroid ``c = mean_j G_j·φ``, so
    ``g = nᵀ(G_src − mean_j G_j)``: both ends of a pair move with the extrinsics.
    """
    n = planes.normal[m.target]
    return np.einsum("ni,nij->nj", n, src.G[m.query] - tgt.G_mean[m.target])


def _associate(a: _Half, b: _Half, e: Extrinsics, k: int, planarity: float, max_distance: float
               ) -> tuple[np.ndarray, np.ndarray, _Planes]:
    """Both directions' design rows (A→B then B→A), current residuals, and B's planes, at extrinsics ``e``."""
    plane_a, plane_b = a.planes(e, k), b.planes(e, k)
    rows, res = [], []
    for src, tgt, pl_s, pl_t in ((a, b, plane_a, plane_b), (b, a, plane_b, plane_a)):
        m = _match(pl_t, pl_s.points, max_distance, planarity)
        rows.append(_design_rows(src, tgt, pl_t, m))
        res.append(m.residual)
    return np.concatenate(rows), np.concatenate(res), plane_b


def _scaled_jacobian(jac: np.ndarray, names: tuple[str, ...], lever: float) -> np.ndarray:
    """``jac`` with angle columns divided by the lever arm, all divided by √pairs."""
    scale = np.array([1.0 / lever if nm in _ANGLES else 1.0 for nm in names])
    return jac * scale / np.sqrt(max(len(jac), 1))


def _scaled_singular(jac: np.ndarray, names: tuple[str, ...], lever: float) -> tuple[np.ndarray, np.ndarray]:
    """Singular values/vectors of :func:`_scaled_jacobian`."""
    _, s, vt = np.linalg.svd(_scaled_jacobian(jac, names, lever), full_matrices=False)
    return s, vt


def _lever_arm(half: _Half) -> float:
    return float(np.median(np.linalg.norm(half.laser, axis=1)))
