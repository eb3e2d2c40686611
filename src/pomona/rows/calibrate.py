"""Lidar-to-servo extrinsics from one servo revolution in a planar scene (seed 004 §2.3, §3.1.1; Alismail & Browning).

Seed 004 removes the "point cloud distortion caused by assembly errors" with the
method of its ref. 28 (H. Alismail, B. Browning, *Automatic calibration of spinning
actuated lidar internal parameters*, J. Field Robotics 32(5), 2015): one full turn
of the servo scans a structured indoor scene twice, the first half ``θ ∈ [θ0, θ0+π)``
and the second ``[θ0+π, θ0+2π)`` (seed §3.1.1: 0–180° and 180–360°). With wrong
extrinsics ``(R_c, t_c)`` in ``p_O3d = R_x(θ)·(R_c·r(cos a, sin a, 0) + t_c)``
(:mod:`.assemble`, seed eq. 13) the two half-clouds disagree; the extrinsics that
minimise the point-to-plane distances between them are the calibration. The seed
reports 13 iterations with "rotational and translational deviations between the two
point clouds" falling from 1.293° / 13.1 mm to 6.7e-5° / 3.8e-4 mm. Figures that
small are far below any lidar's noise, so we read them as the size of each
iteration's correction (the first correction is about the whole assembly error);
every :class:`IterationRecord` carries both that (``step_deg``, ``step_mm``) and
the residual rigid misalignment of the two halves (``rotation_deg``,
``translation_mm``, :func:`rigid_misalignment`), which falls to the noise floor
(≈ 0.01° / 0.5 mm at 1.5 cm range noise), not to zero.

Observability (why only pitch, yaw, t_y, t_z are estimated)
-----------------------------------------------------------
A surface point seen at servo angle θ by beam ``l`` is seen again half a turn later
at ``θ+π`` by the mirrored beam ``l' ≈ D·l``, where ``D = R_x(π) = diag(1, −1, −1)``
(``R_x(θ+π) = R_x(θ)·D``). A small extrinsic error ``δR_c = [ω]×``, ``δt_c``
displaces the point in the first half by ``R_x(θ)(ω×l + δt)`` and in the second by
``R_x(θ)·D(ω×(D l) + δt) = R_x(θ)((Dω)×l + Dδt)`` (``D`` is a proper rotation). The
halves therefore separate by

    R_x(θ) · ( (ω − Dω)×l + (δt − Dδt) ) = R_x(θ) · ( (0, 2ω_y, 2ω_z)×l + (0, 2δt_y, 2δt_z) ).

The roll-axis components ``ω_x`` and ``δt_x`` cancel. A translation along x moves
every point by the same vector (``R_x`` leaves x alone), and a roll of the lidar
about x is a zero offset of the servo encoder (``R_x(θ)·R_x(δ) = R_x(θ+δ)``, exactly
when pitch = yaw = 0, else up to terms of their order), which turns both halves
rigidly together. Neither distorts the cloud, so neither can be recovered from the
two halves: they keep their prior (``initial``, from the config; roll is the
encoder zero, to be set against the robot, e.g. the floor). Pitch, yaw, t_y and t_z
separate the halves by ``−2ω_y·l_x`` and ``2t_z`` along the laser's z and by
``2ω_z(−l_y, l_x)`` and ``2t_y`` in its scan plane: range-proportional against
constant, out-of-plane against in-plane, hence independent once the scene has
planes whose normals ``R_x(θ)ᵀn`` vary. Numerically (tests, synthetic room): the
normalised singular values of the six-parameter Jacobian are ≈ 1.5, 1.2, 1.1, 0.6
for the four and 0.01 (roll) and 0 (t_x); roll's is not 0 only because the
Jacobian freezes the normals, so a global rotation moves a point and its target
centroid, a few cm apart along the plane, by different amounts.

Scenes: a single floor (or any plane not perpendicular to the roll axis) already
determines the four, because the roll sweeps its normal through the lidar frame. A
single wall perpendicular to the roll axis (normal ``e_x``, unchanged by ``R_x``)
determines only yaw: :func:`calibrate` raises :class:`~pomona.errors.InputError`
for such degenerate scenes (smallest normalised singular value of the free
parameters' Jacobian below ``min_singular``) rather than return an arbitrary answer,
and for scenes without planar structure (fewer than ``min_pairs`` planar pairs).

Algorithm (ICP-style, after Alismail & Browning)
------------------------------------------------
1. Split the beams into the two halves (:func:`split_revolution`) and subsample
   each deterministically: the first beam (in time) per ``cell_deg`` cell of beam
   direction. The selection never looks at the ranges: a metric voxel grid keeps
   noise-tail points preferentially and, with walls parallel to the grid, offsets
   the kept points from the walls coherently (0.08° of yaw bias measured at σ =
   1.5 cm). The beams, and each beam's ``neighbours`` nearest beams in its own
   half, are fixed from then on (a degree of extrinsic change moves neighbours of
   one half together to a fraction of a millimetre).
2. Each iteration projects both halves with the current extrinsics
   (:func:`.assemble.roll_points`) and fits every point's local plane to its
   neighbours (PCA: centroid, smallest-eigenvalue normal, curvature
   ``λ0/(λ0+λ1+λ2)``). Each point of half A is paired with its nearest point of half
   B (``scipy.spatial.cKDTree``) and that point's plane, kept when the plane is
   planar (curvature ≤ ``planarity``) and the pair closer than the current gate
   (shrinking from ``max_distance[0]`` by ``shrink`` per iteration to
   ``max_distance[1]``); the same for B → A, so both directions count alike.
3. With pairs and normals frozen, ``scipy.optimize.least_squares`` (robust
   ``loss``, default soft-L1 with ``f_scale``) minimises the point-to-plane residuals
   ``n·(p_src − c_tgt)`` over the free parameters; both the source point and the
   target centroid move with the extrinsics. Eq. 13 is linear in
   ``φ = (vec R_c, t_c)`` for fixed beams, ``p = G·φ``, so a residual is ``g·φ`` with
   ``g = nᵀ(G_src − mean G_tgt)`` and an evaluation is one 12-column product (the
   tests check ``G·φ`` against :func:`.assemble.roll_points`).
4. Stop when an update changes every free angle by less than ``tol_deg`` and every
   free translation by less than ``tol_mm`` (then ``converged``), or after
   ``max_iter`` updates.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from pomona.errors import InputError
from pomona.rows.assemble import Extrinsics, beam_points, roll_points, rot_x

PARAMETERS = ("roll", "pitch", "yaw", "x", "y", "z")
"""The six extrinsic parameters: ``Extrinsics.rpy`` (rad) then ``Extrinsics.xyz`` (m)."""

OBSERVABLE = ("pitch", "yaw", "y", "z")
"""The parameters one revolution's self-consistency determines (see the module docstring)."""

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


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class IterationRecord:
    """The state after ``iteration`` updates (0 = the prior): halves' misalignment, last step, residual, parameters.

    ``rotation_deg``/``translation_mm``: :func:`rigid_misalignment` of half A onto half B
    with these extrinsics; ``step_deg``/``step_mm``: the size of the update that led
    here (the figures seed 004 §3.1.1 reports falling to ≈ 0); ``rms_mm``: RMS
    point-to-plane residual of the kept pairs, both directions.
    """

    iteration: int
    rotation_deg: float    # rigid misalignment of half A onto half B: rotation angle
    translation_mm: float  # … and translation norm
    step_deg: float        # the update that led here: rotation angle of R_c,new·R_c,oldᵀ (0 for the prior)
    step_mm: float         # … and |t_c,new − t_c,old|
    rms_mm: float          # RMS point-to-plane residual of the kept pairs (both directions)
    pairs: int             # kept pairs (both directions)
    max_distance_m: float  # the pair gate used
    rpy_deg: tuple[float, float, float]
    xyz_mm: tuple[float, float, float]

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {"iteration": self.iteration, "rotation_deg": self.rotation_deg,
                "translation_mm": self.translation_mm, "step_deg": self.step_deg, "step_mm": self.step_mm,
                "rms_mm": self.rms_mm, "pairs": self.pairs,
                "max_distance_m": self.max_distance_m, "rpy_deg": list(self.rpy_deg), "xyz_mm": list(self.xyz_mm)}


@dataclass(frozen=True)
class CalibrationResult:
    """Result of :func:`calibrate`: the extrinsics (the unestimated parameters at their prior) and the history."""

    extrinsics: Extrinsics
    history: list[IterationRecord]
    iterations: int        # updates performed
    converged: bool        # the last update was below the tolerances (False: stopped at max_iter)
    pairs: int             # point pairs in the final state (both directions)
    estimated: tuple[str, ...] = OBSERVABLE
    prior: Extrinsics = field(default_factory=Extrinsics)

    def to_dict(self) -> dict:
        """JSON-ready dict: extrinsics in rad/m and deg/mm, convergence flags and the per-iteration history."""
        e = self.extrinsics
        return {"extrinsics": {"rpy": list(e.rpy), "xyz": list(e.xyz),
                               "rpy_deg": [float(v) for v in np.degrees(e.rpy)],
                               "xyz_mm": [1000.0 * v for v in e.xyz]},
                "prior": {"rpy": list(self.prior.rpy), "xyz": list(self.prior.xyz)},
                "estimated": list(self.estimated), "iterations": self.iterations, "converged": self.converged,
                "pairs": self.pairs, "history": [h.to_dict() for h in self.history]}


@dataclass(frozen=True)
class Misalignment:
    """The rigid transform ``p_B ≈ R·p_A + t`` between two half-clouds and its size."""

    rotation_deg: float
    translation_mm: float
    rotation: np.ndarray
    translation: np.ndarray
    pairs: int


@dataclass(frozen=True)
class Observability:
    """Singular values of the point-to-plane Jacobian (see :func:`observability`)."""

    names: tuple[str, ...]
    singular_values: np.ndarray  # descending, normalised (see observability)
    vectors: np.ndarray          # rows: right singular vectors in the scaled parameters, same order
    jacobian: np.ndarray         # (pairs, len(names)) scaled and normalised as the singular values
    pairs: int
    lever_arm_m: float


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


# --------------------------------------------------------------------------- public functions


def rigid_misalignment(source: np.ndarray, target: np.ndarray | _Planes, *, iterations: int = 10,
                       neighbours: int = 12, planarity: float = 0.05, max_distance: float = 0.2) -> Misalignment:
    """The rigid transform that best aligns ``source`` (half A) onto ``target`` (half B): point-to-plane ICP.

    How far apart the two half revolutions are (seed 004 §3.1.1, Fig. 13b: the halves
    "do not overlap" before calibration; Alismail & Browning compare the halves the
    same way): Gauss–Newton steps of rigid point-to-plane ICP (small-angle
    linearisation; planes from the target's ``neighbours``-NN PCA; pairs gated by
    ``max_distance`` and curvature ≤ ``planarity``) from the identity, until the step
    is below 6e-5° and 0.01 mm or after ``iterations``. Plain least squares and a
    looser planarity cut than :func:`calibrate`'s on purpose: the misalignment of
    wrong extrinsics is not rigid, so the best rigid fit depends on which points
    count, and a robust loss or a tight, noise-sensitive planarity cut would weight
    them by noise rather than by the scene (with these settings the figure matches
    the one computed from exact correspondences, see the tests). Rotation is about
    the O3d origin. Returns the angle (deg), the translation norm (mm), ``R``, ``t``
    with ``target ≈ R·source + t``. Raises :class:`~pomona.errors.InputError` when
    fewer than 6 pairs are found.
    """
    src = np.asarray(source, dtype=np.float64)
    planes = target if isinstance(target, _Planes) else _planes(np.asarray(target, np.float64), None, neighbours)
    rot, trans = np.eye(3), np.zeros(3)
    pairs = 0
    for _ in range(iterations):
        p = src @ rot.T + trans
        m = _match(planes, p, max_distance, planarity)
        pairs = len(m.query)
        if pairs < 6:
            raise InputError(f"only {pairs} planar point pairs between the half clouds; cannot align them")
        q, n = p[m.query], planes.normal[m.target]
        jac = np.concatenate((np.cross(q, n), n), axis=1)
        delta = np.linalg.lstsq(jac, -m.residual, rcond=None)[0]
        d_rot = Rotation.from_rotvec(delta[:3]).as_matrix()
        rot, trans = d_rot @ rot, d_rot @ trans + delta[3:]
        if np.linalg.norm(delta[:3]) < 1e-6 and np.linalg.norm(delta[3:]) < 1e-5:  # 6e-5°, 0.01 mm
            break
    angle = float(np.degrees(Rotation.from_matrix(rot).magnitude()))
    return Misalignment(angle, 1000.0 * float(np.linalg.norm(trans)), rot, trans, pairs)


def observability(ranges: np.ndarray, beam_angles: np.ndarray, theta: np.ndarray,
                  extrinsics: Extrinsics = Extrinsics(), *, params: tuple[str, ...] = PARAMETERS,
                  cell_deg: float = 1.0, neighbours: int = 12, planarity: float = 0.02,
                  max_distance: float = 0.08, min_range: float = 0.05, max_range: float = np.inf) -> Observability:
    """Singular values of the two-halves point-to-plane Jacobian w.r.t. ``params`` at ``extrinsics``.

    The observability check of the module docstring (seed 004 §3.1.1; Alismail &
    Browning): pairs and normals as in :func:`calibrate` at the given extrinsics,
    Jacobian columns in metres of residual per metre (translations) or per radian ×
    the median range (angles, the "lever arm"), singular values divided by
    √pairs, so 1 means a unit parameter change moves every residual by about as
    much and 0 an unobservable direction. Inputs as in :func:`calibrate`.
    """
    params = _check_params(params)
    a, b = _prepare(ranges, beam_angles, theta, extrinsics, cell_deg, 10, min_range, max_range)
    rows, _, _ = _associate(a, b, extrinsics, neighbours, planarity, max_distance)
    if len(rows) < len(params):
        raise InputError(f"only {len(rows)} planar point pairs between the two half revolutions; "
                         f"cannot assess {len(params)} parameters")
    idx = np.array([PARAMETERS.index(p) for p in params])
    jac = rows @ _dphi(_params6(extrinsics), idx)
    lever = 0.5 * (_lever_arm(a) + _lever_arm(b))
    s, vt = _scaled_singular(jac, params, lever)
    return Observability(params, s, vt, _scaled_jacobian(jac, params, lever), len(rows), lever)


def _check_params(params) -> tuple[str, ...]:
    params = tuple(params)
    bad = [p for p in params if p not in PARAMETERS]
    if bad or not params or len(set(params)) != len(params):
        raise InputError(f"parameters to estimate must be distinct names from {PARAMETERS}, got {params}")
    return params


def calibrate(ranges: np.ndarray, beam_angles: np.ndarray, theta: np.ndarray, *,
              initial: Extrinsics = Extrinsics(), max_iter: int = 30, free: tuple[str, ...] = OBSERVABLE,
              cell_deg: float = 1.0, neighbours: int = 12, planarity: float = 0.02,
              max_distance: tuple[float, float] = (0.3, 0.08), shrink: float = 0.7, loss: str = "soft_l1",
              f_scale: float = 0.02, tol_deg: float = 1e-4, tol_mm: float = 1e-3, min_points: int = 300,
              min_pairs: int = 200, min_singular: float = 0.2, min_range: float = 0.05,
              max_range: float = np.inf, misalignment_gate: float = 0.2) -> CalibrationResult:
    """Calibrate the lidar-to-servo extrinsics from one servo revolution (seed 004 §2.3, §3.1.1; Alismail & Browning).

    ``ranges``, ``beam_angles`` and ``theta`` hold one value per beam (they are
    broadcast and flattened; e.g. ``(scans, beams)`` ranges with ``(beams,)``
    angles): range (m), scan angle ``a`` (rad, :mod:`.assemble` convention) and the
    servo angle at the beam's time (rad, :mod:`.timesync`). Ranges that are NaN,
    inf or outside ``[min_range, max_range]`` are masked. The recording must cover
    at least one revolution (:func:`split_revolution`).

    Only the parameters in ``free`` (default :data:`OBSERVABLE`: pitch, yaw, t_y,
    t_z) are estimated; the others keep their ``initial`` (prior, config) values —
    roll and t_x are not observable from one revolution (module docstring).
    Iterates the ICP-style loop of the module docstring; ``history[0]`` is the
    prior, ``history[i]`` the state after update ``i`` (:class:`IterationRecord`).

    Tuning (defaults for a Lakibeam1-class lidar, σ ≈ 1.5 cm, in a room): one beam
    per ``cell_deg`` of direction per half (1° keeps ≈ 42k of 215k beams; 1.5° is
    twice as fast at similar accuracy), ``neighbours`` per local plane, curvature cut
    ``planarity`` (tighter than the noise floor of near-range neighbourhoods on
    purpose: only well-defined planes), pair gate ``max_distance`` (start, end) in m
    shrinking by ``shrink`` per iteration, robust ``loss``/``f_scale`` (m) for
    ``least_squares``, convergence ``tol_deg``/``tol_mm`` per update, and
    ``misalignment_gate`` (m) for the reported :func:`rigid_misalignment`.

    Raises :class:`~pomona.errors.InputError` for bad input: fewer than
    ``min_points`` valid ranges in a half, fewer than ``min_pairs`` planar point
    pairs (no planar structure), or a scene that does not constrain the free
    parameters (smallest normalised singular value, see :func:`observability`,
    below ``min_singular``). Not converging within ``max_iter`` is reported as
    ``converged=False``.
    """
    free = _check_params(free)
    if max_iter < 0:
        raise InputError(f"max_iter must be >= 0, got {max_iter}")
    if neighbours < 3:
        raise InputError(f"a local plane needs at least 3 neighbours, got {neighbours}")
    a, b = _prepare(ranges, beam_angles, theta, initial, cell_deg, min_points, min_range, max_range)
    idx = np.array([PARAMETERS.index(p) for p in free])
    lever = 0.5 * (_lever_arm(a) + _lever_arm(b))
    p6 = _params6(initial)
    d_start, d_end = max_distance
    history: list[IterationRecord] = []
    converged = False
    it = 0
    step_deg = step_mm = 0.0
    while True:
        gate = max(d_end, d_start * shrink ** it)
        e = _extrinsics(p6)
        rows, res, plane_b = _associate(a, b, e, neighbours, planarity, gate)
        if len(rows) < min_pairs:
            raise InputError(f"only {len(rows)} point pairs on planar surfaces between the two half revolutions "
                             f"(need {min_pairs}); calibrate in a structured indoor scene with walls, floor and "
                             "furniture")
        mis = rigid_misalignment(a.project(e), plane_b, max_distance=misalignment_gate)
        history.append(IterationRecord(it, mis.rotation_deg, mis.translation_mm, step_deg, step_mm,
                                       1000.0 * float(np.sqrt(np.mean(res ** 2))), len(rows), gate,
                                       tuple(float(v) for v in np.degrees(p6[:3])),
                                       tuple(1000.0 * float(v) for v in p6[3:])))
        if converged or it >= max_iter:
            break
        dphi = _dphi(p6, idx)
        s, vt = _scaled_singular(rows @ dphi, free, lever)
        if s[-1] < min_singular:
            weak = vt[-1] / np.abs(vt[-1]).max()
            combo = " ".join(f"{w:+.2f}·{nm}" for w, nm in zip(weak, free) if abs(w) > 0.1)
            raise InputError(f"the scene does not constrain the extrinsics: the direction {combo} is unobservable "
                             f"(normalised singular value {s[-1]:.3g} < {min_singular}); calibrate in a scene "
                             "with planes of several orientations (walls, floor, ceiling, furniture)")

        def fun(x: np.ndarray) -> np.ndarray:
            q = p6.copy()
            q[idx] = x
            return rows @ _phi(q)

        def jac(x: np.ndarray) -> np.ndarray:
            q = p6.copy()
            q[idx] = x
            return rows @ _dphi(q, idx)

        sol = least_squares(fun, p6[idx], jac=jac, loss=loss, f_scale=f_scale, method="trf",
                            x_scale=np.where([nm in _ANGLES for nm in free], 1.0 / lever, 1.0),
                            xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=100)
        step = sol.x - p6[idx]
        old = e
        p6[idx] = sol.x
        new = _extrinsics(p6)
        step_deg = float(np.degrees(Rotation.from_matrix(new.rotation @ old.rotation.T).magnitude()))
        step_mm = 1000.0 * float(np.linalg.norm(new.translation - old.translation))
        it += 1
        is_angle = np.array([nm in _ANGLES for nm in free])
        converged = bool(np.all(np.abs(np.degrees(step[is_angle])) < tol_deg)
                         and np.all(np.abs(1000.0 * step[~is_angle]) < tol_mm))
    final = _extrinsics(p6)
    return CalibrationResult(final, history, it, converged, history[-1].pairs, free, initial)
