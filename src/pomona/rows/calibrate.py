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
from scipy.spatial.transform import Rotation

from pomona.errors import InputError
from pomona.rows.assemble import Extrinsics
from pomona.rows.halves import (_ANGLES, _associate, _dphi, _extrinsics, _lever_arm, _match, _params6, _phi, _Planes,
                                _planes, _prepare, _scaled_jacobian, _scaled_singular)
from pomona.rows.halves import split_revolution  # noqa: F401 (part of this module's API)

PARAMETERS = ("roll", "pitch", "yaw", "x", "y", "z")
"""The six extrinsic parameters: ``Extrinsics.rpy`` (rad) then ``Extrinsics.xyz`` (m)."""

OBSERVABLE = ("pitch", "yaw", "y", "z")
"""The parameters one revolution's self-consistency determines (see the module docstring)."""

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
