"""Support Vector Data Description with negative examples (Tax & Duin 2004; seed 000 eqs. 2–3).

A hypersphere (centre ``a``, radius ``R``) in the Gaussian-kernel feature space
encloses the targets (``y = +1``) and excludes the negatives (``y = −1``)::

    min  R² + C₊ Σ ξ_i + C₋ Σ ξ_l
    s.t. ‖φ(x_i) − a‖² ≤ R² + ξ_i  (targets),   ‖φ(x_l) − a‖² ≥ R² − ξ_l  (negatives),   ξ ≥ 0

Its dual (seed 000 eq. 3), with ``α'_i = y_i α_i``::

    min_α  Σ_ij α'_i α'_j K(x_i, x_j) − Σ_i α'_i K(x_i, x_i)
    s.t.   Σ_i α'_i = 1,   0 ≤ α_i ≤ C₊ (targets),   0 ≤ α_l ≤ C₋ (negatives)

with ``K(x, z) = exp(−‖x − z‖² / σ²)``. It is a convex QP. Two solvers: ``smo``
(default) — sequential minimal optimisation over ``β = α'`` (box ``[0, C₊]`` for
targets, ``[−C₋, 0]`` for negatives, ``Σβ = 1``), moving the maximal violating pair
in closed form each step (first index by the gradient, second by the largest
second-order decrease, as LIBSVM), O(n) per step with the kernel matrix held once,
interleaved near the optimum with active-set *face steps* (the exact minimiser over
the free variables, one linear solve, then rank-one downdates as variables reach a
bound): on near-duplicate segments and narrow kernels the Gaussian kernel matrix is
nearly singular (condition ~10⁸) and plain SMO needs hundreds of thousands of steps
to close the last 10⁻⁴ of its KKT gap; the face steps cut that 3–8× with the same
stopping rule — and ``osqp``, the general solver OSQP through ``qpsolvers``, against
which SMO is tested. The centre is ``a = Σ α'_i φ(x_i)``; ``R²`` is the squared
distance of the unbounded support vectors (``0 < α < C``); a point is a target
when the decision value ``f(z) = R² − ‖φ(z) − a‖²`` is ≥ 0.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from pomona.errors import ModelError


def gaussian_kernel(x: np.ndarray, z: np.ndarray, sigma: float) -> np.ndarray:
    """``K[i, j] = exp(−‖x_i − z_j‖² / σ²)``."""
    x = np.atleast_2d(np.asarray(x, float))
    z = np.atleast_2d(np.asarray(z, float))
    d2 = np.sum(x * x, 1)[:, None] + np.sum(z * z, 1)[None, :] - 2.0 * x @ z.T
    return np.exp(-np.maximum(d2, 0.0) / (sigma * sigma))


@dataclass
class SVDD:
    """SVDD classifier; ``c_pos``/``c_neg`` are C₊/C₋, ``sigma`` the kernel width (in feature units)."""

    c_pos: float = 0.1
    c_neg: float = 0.1
    sigma: float = 1.0
    solver: str = "smo"
    tol: float = 1e-6
    support: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    coef: np.ndarray = field(default_factory=lambda: np.zeros(0))  # α'_i = y_i α_i of the support vectors
    r2: float = 0.0
    centre_norm2: float = 0.0  # ‖a‖² = Σ α'_i α'_j K_ij

    def fit(self, X: np.ndarray, y: np.ndarray) -> SVDD:
        """Solve the dual QP for targets ``y == 1`` and negatives ``y != 1`` (±1 or 1/0 labels)."""
        X = np.asarray(X, float)
        yy = np.where(np.asarray(y) == 1, 1.0, -1.0)
        n_pos = int(np.sum(yy > 0))
        if n_pos == 0:
            raise ModelError("SVDD needs at least one target (positive) example")
        if self.c_pos * n_pos < 1.0:
            raise ModelError(f"C₊ = {self.c_pos:g} is too small for {n_pos} targets: need C₊ ≥ 1/{n_pos} so Σα = 1 is feasible")
        K = gaussian_kernel(X, X, self.sigma)
        ub = np.where(yy > 0, self.c_pos, self.c_neg)
        if self.solver == "smo":
            alpha = np.abs(_smo(K, yy, ub, self.tol))
        elif self.solver == "osqp":
            alpha = _osqp(K, yy, ub)
        else:
            raise ModelError(f"unknown SVDD solver {self.solver!r} (smo, osqp)")
        self._set_solution(X, yy, K, alpha, ub)
        return self

    def _set_solution(self, X: np.ndarray, yy: np.ndarray, K: np.ndarray, alpha: np.ndarray, ub: np.ndarray) -> None:
        """Support vectors, centre and radius from the dual solution ``alpha``."""
        alpha = np.clip(alpha, 0.0, ub)
        tol = 1e-7 * max(1.0, float(ub.max()))
        sv = alpha > tol
        coef = yy * alpha
        self.support = X[sv]
        self.coef = coef[sv]
        self.centre_norm2 = float(self.coef @ K[np.ix_(sv, sv)] @ self.coef)
        dist = np.diag(K) - 2.0 * K[:, sv] @ self.coef + self.centre_norm2  # ‖φ(x_i) − a‖²
        free = sv & (alpha < ub - tol)
        if free.any():
            self.r2 = float(np.mean(dist[free]))
        else:  # no unbounded SV: R² between the points that must be inside and those that must be outside
            inside = ((yy > 0) & ~sv) | ((yy < 0) & sv)
            outside = ((yy > 0) & sv) | ((yy < 0) & ~sv)
            lo = dist[inside].max() if inside.any() else dist.min()
            hi = dist[outside].min() if outside.any() else dist.max()
            self.r2 = float(0.5 * (lo + hi))

    @property
    def fitted(self) -> bool:
        """True once :meth:`fit` (or :meth:`from_arrays`) has set the support vectors."""
        return self.coef.size > 0

    def decision_function(self, Z: np.ndarray) -> np.ndarray:
        """``R² − ‖φ(z) − a‖²`` for each row of ``Z`` (≥ 0: inside the description)."""
        if not self.fitted:
            raise ModelError("SVDD is not fitted")
        Z = np.atleast_2d(np.asarray(Z, float))
        if Z.shape[1] != self.support.shape[1]:
            raise ModelError(f"SVDD expects {self.support.shape[1]} features, got {Z.shape[1]}")
        k = gaussian_kernel(Z, self.support, self.sigma)
        return self.r2 - (1.0 - 2.0 * k @ self.coef + self.centre_norm2)

    def predict(self, Z: np.ndarray) -> np.ndarray:
        """1 for targets, 0 otherwise."""
        return (self.decision_function(Z) >= 0).astype(np.int64)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Everything needed to rebuild the model, as plain arrays (for an ``.npz`` model file)."""
        return {
            "support": self.support, "coef": self.coef,
            "params": np.array([self.c_pos, self.c_neg, self.sigma, self.r2, self.centre_norm2]),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> SVDD:
        """Rebuild a fitted model from :meth:`to_arrays`."""
        try:
            c_pos, c_neg, sigma, r2, cn = (float(v) for v in arrays["params"])
            model = cls(c_pos, c_neg, sigma, support=np.asarray(arrays["support"], float),
                        coef=np.asarray(arrays["coef"], float), r2=r2, centre_norm2=cn)
        except (KeyError, ValueError, TypeError) as exc:
            raise ModelError(f"not an SVDD model ({exc})") from None
        if model.support.ndim != 2 or model.support.shape[0] != model.coef.size:
            raise ModelError("SVDD model arrays are inconsistent")
        return model


def dual_objective(K: np.ndarray, beta: np.ndarray) -> float:
    """Seed 000 eq. 3 in ``β = y·α``: ``βᵀKβ − diag(K)ᵀβ`` (to be minimised)."""
    return float(beta @ K @ beta - np.diag(K) @ beta)


def _smo(K: np.ndarray, yy: np.ndarray, ub: np.ndarray, tol: float, max_iter: int = 2_000_000,
         polish_every: int | None = None, polish_below: float = 1e-3) -> np.ndarray:
    """Minimise ``βᵀKβ − diag(K)ᵀβ`` s.t. ``Σβ = 1`` and the boxes; returns β (= y·α).

    SMO steps (maximal violating pair, second-order choice of the second index) are
    interleaved, every ``polish_every`` steps (default ``max(200, n/2)``), with a
    *face step* (:func:`_face_step`): the exact minimiser over the current free
    variables with the others held at their bounds, taken as far as the box allows.
    Plain SMO creeps towards that point in many tiny steps when the kernel is
    ill-conditioned (near-duplicate segments, a narrow σ); the face step gets there in
    one linear solve. A face step is kept only if it is feasible and does not
    increase the objective (else it is undone and tried half as often), and the
    stopping rule is SMO's own (the largest KKT violation ``max_down g − min_up g``
    below ``tol``), so the optimum reached is the same.
    """
    n = len(yy)
    lo = np.where(yy > 0, 0.0, -ub)
    hi = np.where(yy > 0, ub, 0.0)
    beta = np.where(yy > 0, 1.0 / np.sum(yy > 0), 0.0)  # feasible: C₊ ≥ 1/n₊ was checked
    diag = np.diag(K).copy()
    g = 2.0 * K @ beta - diag
    eps = 1e-12
    every = polish_every if polish_every is not None else max(200, n // 2)
    since = 0
    for _ in range(max_iter):
        up = beta < hi - eps
        down = beta > lo + eps
        if not up.any() or not down.any():
            break
        gi = np.where(up, g, np.inf)
        i = int(np.argmin(gi))
        gap = g - g[i]  # > 0 for a j worth decreasing
        cand = down & (gap > 0)
        viol = np.max(np.where(down, g, -np.inf)) - g[i]
        if not cand.any() or viol < tol:
            break
        since += 1
        if every and since >= every and viol < polish_below:
            since = 0
            if _face_step(K, diag, beta, lo, hi, eps):
                g = 2.0 * K @ beta - diag
                continue
            every *= 2  # it did not help here: try less often
        # second-order choice of j (Fan, Chen & Lin 2005): the largest decrease gap² / curvature
        a = np.maximum(2.0 * (diag[i] + diag - 2.0 * K[i]), 1e-12)
        j = int(np.argmax(np.where(cand, gap * gap / a, -np.inf)))
        curv = 2.0 * (diag[i] + diag[j] - 2.0 * K[i, j])
        t = (g[j] - g[i]) / curv if curv > 1e-15 else np.inf
        t = min(t, hi[i] - beta[i], beta[j] - lo[j])
        beta[i] += t
        beta[j] -= t
        g += 2.0 * t * (K[i] - K[j])  # K is symmetric: rows are contiguous
    else:
        raise ModelError("SMO did not converge")
    return beta


def _face_step(K: np.ndarray, diag: np.ndarray, beta: np.ndarray, lo: np.ndarray, hi: np.ndarray,
               eps: float, max_solves: int = 500) -> bool:
    """Active-set steps on the face of the free variables (``beta`` moved in place); True if it moved.

    With ``F`` the free variables and ``H`` the others (held at their bounds), the
    face minimiser solves the symmetric KKT system
    ``[2K_FF  1; 1ᵀ  0] [β_F; λ] = [diag_F − 2K_FH β_H; 1 − Σβ_H]``. The objective is
    convex, so an exact line search along the direction to that point never
    increases it; the step stops at the box, the variables that reach their bound
    join ``H`` and the smaller face is solved again — its inverse by a rank-one
    downdate of the last one, O(|F|²) — until a step lands inside the box. The
    result is kept only if it is feasible and no worse than the start (a nearly
    singular face can make the solve inaccurate); otherwise ``beta`` is restored.
    """
    free = np.flatnonzero((beta > lo + eps) & (beta < hi - eps))
    m = len(free)
    if m < 2:
        return False
    start = beta.copy()
    A = np.zeros((m + 1, m + 1))
    A[:m, :m] = 2.0 * K[np.ix_(free, free)]
    A[:m, m] = A[m, :m] = 1.0
    try:
        B = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return False
    if not np.all(np.isfinite(B)):
        return False
    held = np.ones(len(beta), bool)
    held[free] = False
    rhs = np.empty(m + 1)
    rhs[:m] = diag[free] - 2.0 * K[np.ix_(free, np.flatnonzero(held))] @ beta[held]
    rhs[m] = 1.0 - beta[held].sum()
    alive = np.arange(m + 1)  # rows of A still in the system (the last is λ's)
    moved = False
    for _ in range(max_solves):
        f = free[alive[:-1]]
        if len(f) < 2:
            break
        sol = B @ rhs[alive]
        d = sol[:-1] - beta[f]
        d -= d.mean()  # Σd = 0 exactly: Σβ = 1 holds along the step whatever the solve's round-off
        if not np.all(np.isfinite(d)) or np.abs(d).max() < 1e-15:
            break
        grad = 2.0 * (K[f] @ beta) - diag[f]
        slope = float(grad @ d)
        curv = float(d @ K[np.ix_(f, f)] @ d)
        if slope >= 0 or curv <= 0:
            break
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(d > 0, (hi[f] - beta[f]) / d, np.where(d < 0, (lo[f] - beta[f]) / d, np.inf))
        tau = min(-slope / (2.0 * curv), float(room.min()))  # exact line search, then the box
        if tau <= 0:
            break
        beta[f] = np.clip(beta[f] + tau * d, lo[f], hi[f])
        moved = True
        hit = room <= tau * (1 + 1e-12)
        if not hit.any():
            break
        k = f[hit]
        beta[k] = np.where(d[hit] > 0, hi[k], lo[k])  # exactly on the bound that stopped the step
        # the held variables' pull on the rest of the face, and the sum constraint
        keep_rows = alive[:-1][~hit]
        rhs[keep_rows] -= 2.0 * K[np.ix_(free[keep_rows], k)] @ beta[k]
        rhs[m] -= beta[k].sum()
        singular = False
        for r in np.flatnonzero(hit)[::-1]:  # rank-one downdates of the inverse, one removed row at a time
            piv = B[r, r]
            if abs(piv) < 1e-14:
                singular = True
                break
            B = B - np.outer(B[:, r], B[r, :]) / piv
            B = np.delete(np.delete(B, r, 0), r, 1)
            alive = np.delete(alive, r)
        if singular:
            break
    if not moved:
        return False
    rest = np.flatnonzero((beta > lo + eps) & (beta < hi - eps))
    if len(rest):  # Σβ = 1 to the last bit (the clipping and the snapping to bounds leave round-off)
        beta[rest] += (1.0 - beta.sum()) / len(rest)
    # a nearly singular face can make the solve inaccurate: keep the result only if it is feasible and no worse
    ok = (np.all(beta >= lo - 1e-15) and np.all(beta <= hi + 1e-15) and abs(beta.sum() - 1.0) < 1e-12
          and dual_objective(K, beta) <= dual_objective(K, start))
    if not ok:
        beta[:] = start
    return bool(ok)


def _osqp(K: np.ndarray, yy: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """The same dual through OSQP (``qpsolvers``); returns α."""
    from qpsolvers import solve_qp
    from scipy.sparse import csc_matrix

    n = len(yy)
    P = 2.0 * (yy[:, None] * yy[None, :]) * K
    P = 0.5 * (P + P.T) + 1e-10 * np.eye(n)
    q = -yy * np.diag(K)
    with warnings.catch_warnings():  # osqp 1.x announces a future default of its own
        warnings.simplefilter("ignore", PendingDeprecationWarning)
        alpha = solve_qp(csc_matrix(P), q, A=csc_matrix(yy[None, :]), b=np.array([1.0]), lb=np.zeros(n), ub=ub,
                         solver="osqp", eps_abs=1e-9, eps_rel=1e-9, max_iter=200_000, polishing=True, verbose=False)
    if alpha is None:
        raise ModelError("the SVDD quadratic program did not converge")
    return alpha
