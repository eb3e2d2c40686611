"""Seed 002's fourteen geometric segment features (§4.3.4, Fig. 13 ``getFeatures``), vectorised.

Seed 002 classifies each cluster of a 2D scan with a random forest over 14 features
whose "formulas … are used from [23]" (a C++/OpenCV leg tracker). They are the
features of Arras, Mozos & Burgard, *Using Boosted Features for the Detection of
People in 2D Range Data*, ICRA 2007, in the selection leg_tracker (Leigh et al.,
ICRA 2015) makes: Arras's list minus the jump distances, boundary length and speed,
plus the inscribed angle variance of Xavier et al. (ICRA 2005) and leg_tracker's
distance and distance/size. The order is the seed's (:data:`ARRAS_FEATURES`). The
seed works in millimetres; these are in metres (its detection gate
``features[4] <= 700000`` is linearity ≤ 0.7 m²).

For a segment of points ``p_1 … p_n`` in beam order (metres, sensor at the origin),
with centroid ``c = (1/n) Σ p_i`` and ``q_i = p_i − c``:

1.  ``cluster_size``      n.
2.  ``std``               σ = sqrt((1/n) Σ |q_i|²)  (root-mean-square distance from the
    centroid; Arras's "standard deviation", population form so that n = 1 is
    defined — leg_tracker divides by n − 1).
3.  ``avg_median_dev``    (1/n) Σ |p_i − m|, Arras's "mean average deviation from
    median", m the coordinate-wise median (for even n the mean of the two middle
    values). The coordinates are the segment's range and cross-range — the frame of
    the ray through its centroid — rather than the scan's x and y as in leg_tracker
    and People2D: a coordinate-wise median depends on the axes, and in scan axes the
    same leg would give a different value at every bearing.
4.  ``width``             |p_n − p_1|, the distance between the end points.
5.  ``linearity``         Σ (q_i · e₂)², the residual sum of squares of the orthogonal
    least-squares line through c: n × the smallest eigenvalue of the covariance
    C = (1/n) Σ q_i q_iᵀ, with e₁, e₂ its major/minor unit eigenvectors (closed form:
    θ = ½ atan2(2 S_xy, S_xx − S_yy), e₁ = (cos θ, sin θ), e₂ = (−sin θ, cos θ)).
6.  ``circularity``       Σ (r_i − R)², r_i = |p_i − z|, the residuals of the circle fit
    below (Arras: the sum of squared residuals of the fitted circle).
7.  ``radius``            R of the algebraic (Kåsa) least-squares circle fit: minimise
    Σ (|q_i|² − 2 d·q_i − k)² over d, k. With Σ q_i = 0 this gives
    k = mean |q|² and S d = g, S = Σ q qᵀ, g = ½ Σ |q_i|² q_i (the sums of x³, x²y,
    xy², y³ of the centred points); the centre is z = c + d and R² = k + |d|²
    (= mean |p_i − z|²). In the eigenbasis d = (g·e₁/λ₁) e₁ + (g·e₂/λ₂) e₂, λ₁ ≥ λ₂
    the eigenvalues of S. The fit degenerates as the points become collinear
    (λ₂ → 0, the centre runs off to infinity along e₂), so the normal offset is
    clamped, |g·e₂/λ₂| ≤ :data:`MAX_RADIUS_M` (1000 m: a 1 m wide segment would need a
    sagitta under 0.13 mm, far below lidar noise, to fit a larger circle). Segments
    with n ≤ 2 or an rms distance from their line under :data:`COLLINEAR_TOL_M`
    (1 nm) are treated as exactly straight: offset +MAX_RADIUS_M along e₂. So a line
    has R ≈ 1000 m and a tiny circularity, ≈ Σ ((t_i² − mean t²) / 2R)² for positions
    t_i along it (a line *is* a circle of infinite radius — the radius tells them
    apart), and both vary continuously as a segment flattens. This replaces the
    huge or NaN values leg_tracker / seed 002 and People2D give for aligned points
    (leg_tracker also reports radius 0 for every segment; we report the fit's R).
    The residuals are computed as r_i − R = (r_i² − R²)/(r_i + R), free of
    cancellation at large R.
8.  ``boundary_regularity`` the standard deviation (population) of the n − 1
    distances |p_{i+1} − p_i| between consecutive points.
9.  ``mean_curvature``    the mean over the n − 2 interior points of the curvature of
    the circle through p_{i−1}, p_i, p_{i+1}: κ_i = 4A/(abc) = 2|u × v| / (|u||v||w|)
    with u = p_i − p_{i−1}, v = p_{i+1} − p_i, w = p_{i+1} − p_{i−1} (unsigned, as
    Arras). κ_i = 0 where a side has zero length. leg_tracker divides the sum by n,
    we take the mean over the points where it is defined, so an arc of radius r gives
    exactly 1/r.
10. ``mean_angular_difference`` the mean over interior points of the turning angle
    β_i = ∠(u, v) = atan2(|u × v|, u · v) ∈ [0, π] between consecutive boundary vectors
    (Arras; 0 for a straight line, the angular step for a regular arc); β_i = 0
    where u or v has zero length.
11. ``iav``               the mean over interior points of the inscribed angle at p_i
    between the lines to p_1 and p_n (Xavier et al. 2005; Thales: π/2 on a
    semicircle, π on a line): α_i = atan2(|a × b|, a · b), a = p_1 − p_i,
    b = p_n − p_i. It is *oriented* as leg_tracker's is — a segment bulging towards
    the sensor gives α < π, a concave one 2π − α > π — but with the side taken
    relative to the sensor (p_i on the far side of the chord p_1p_n from the origin
    → 2π − α) rather than from the beam order, so it does not depend on the sign of
    the angle increment (for a real segment, whose bearings increase or decrease
    strictly, the origin is never on the chord's line). α_i = π where a or b has zero
    length. Like any oriented angle it jumps (0 ↔ 2π) where an interior point lies on
    the chord's line beyond an end point — never on an arc, convex or concave.
12. ``std_iav``           the standard deviation (population) of those angles
    (leg_tracker divides the sum of the n − 2 angles by n; we take their mean).
13. ``distance``          |c|, the range of the centroid from the sensor (Arras's group's
    People2D uses the centroid; leg_tracker the median point).
14. ``distance_per_size`` |c| / n (leg_tracker's ``distance / num_points``: a person at
    range d covers ≈ w / (d Δφ) beams, so this grows ≈ d² Δφ / w and helps the
    classifier separate a near small object from a far large one).

Degenerate segments (all values finite, no NaN): n = 1 → every spread, width,
linearity, regularity, curvature, angular difference and std_iav feature is 0,
iav = π, radius = 1000 m, circularity = 0; n = 2 → a straight segment: std and
avg_median_dev = half the width, width, linearity 0, R ≈ 1000 m, circularity ≈ 0,
regularity, curvature, angular difference 0, iav = π, std_iav 0.
Units: metres, m², m⁻¹, radians. Non-finite points raise :class:`InputError`.

Everything is computed over the whole scan at once with per-point arrays, segment
labels and ``np.add.reduceat``; points are shifted to their segment's first point
before any sum of squares, so results keep their precision far from the sensor.
A scan's ~1,000 points make each numpy call cost about a microsecond, so the
quantities the torso features also need (steps, chords, triangles) come from one
shared :class:`~pomona.people.segment_arrays.SegmentArrays`, coordinates travel in
pairs of rows, and masks are applied by multiplication where the values are finite;
the numbers are those of the straightforward per-column code, bit for bit
(``tests/people/test_fast_equals_reference.py``).
"""

from __future__ import annotations

import numpy as np

from pomona.errors import InputError
from pomona.people.segment_arrays import SegmentArrays
from pomona.types import Segments

ARRAS_FEATURES: tuple[str, ...] = (
    "cluster_size",
    "std",
    "avg_median_dev",
    "width",
    "linearity",
    "circularity",
    "radius",
    "boundary_regularity",
    "mean_curvature",
    "mean_angular_difference",
    "iav",
    "std_iav",
    "distance",
    "distance_per_size",
)

MAX_RADIUS_M: float = 1000.0
"""Largest circle-fit centre offset (m) normal to a segment; lines get ≈ this radius."""

COLLINEAR_TOL_M: float = 1e-9
"""A segment whose rms distance from its fitted line is at most this (m) is straight."""


def _medians_within(values: np.ndarray, a: SegmentArrays) -> np.ndarray:
    """Median of each row of ``values`` ``(k, N)`` within each segment ``(k, m)`` (the mean of the middle two for even n).

    The rows are sorted within segments with one flat sort each: every value is mapped
    into ``[j, j + ½]`` for its segment ``j`` (shifted by the segment minimum, scaled by
    its span), so sorting the keys sorts within segments only; the middle keys are mapped
    back, losing at most ``~(j + 1) · 1e-16`` of the segment's span. ``a.sort_groups``
    (point ranges sorted separately, with labels local to each group) makes a batch of
    scans give exactly the numbers of one scan at a time.
    """
    labels, starts, sizes = a.sort_labels, a.starts, a.sizes
    lo = np.minimum.reduceat(values, starts, axis=1)
    span = np.maximum.reduceat(values, starts, axis=1) - lo
    scale = 2.0 * span
    spread = span > 0.0
    if np.count_nonzero(spread) < spread.size:
        scale[~spread] = 1.0
    per_point = np.concatenate((lo, scale)).take(a.lab, axis=1)
    k = len(values)
    keys = values - per_point[:k]
    keys /= per_point[k:]
    keys += labels
    if a.sort_groups is None:
        keys.sort(axis=1)
    else:
        for g0, g1 in a.sort_groups:
            keys[:, g0:g1].sort(axis=1)
    lab_seg = labels[starts]
    lower = keys.take(starts + (sizes - 1) // 2, axis=1)  # the middle one or two keys
    upper = keys.take(starts + sizes // 2, axis=1)
    lower -= lab_seg
    lower *= scale
    lower += lo
    upper -= lab_seg
    upper *= scale
    upper += lo
    lower += upper
    lower *= 0.5
    return lower


def arras_features(seg: Segments, arrays: SegmentArrays | None = None) -> np.ndarray:
    """The fourteen seed-002 / Arras features ``(len(seg), 14)`` in :data:`ARRAS_FEATURES` order.

    Vectorised over all segments of the scan (no loop over segments or points); the
    definitions, including those for 1- and 2-point and collinear segments, are in the
    module docstring. Raises :class:`~pomona.errors.InputError` if a point is not finite.
    ``arrays`` are the segments' :class:`~pomona.people.segment_arrays.SegmentArrays`
    when the caller has them already (they are shared with the torso features).
    """
    m = len(seg)
    if m == 0:
        return np.zeros((0, len(ARRAS_FEATURES)))
    p = seg.points
    if not np.isfinite(p).all():
        bad = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise InputError(f"arras_features: point {bad} (beam {int(seg.beams[bad])}) is not finite: {p[bad].tolist()}")
    a = SegmentArrays(seg) if arrays is None else arrays
    starts, sizes, n, lab, N = a.starts, a.sizes, a.n, a.lab, a.N
    out = np.empty((len(ARRAS_FEATURES), m))  # one row per feature, transposed at the end
    few = sizes < 3  # no interior point
    den1, den2 = np.maximum(n - 1.0, 1.0), np.maximum(n - 2.0, 1.0)  # steps, interior points (sums are 0 at 0)

    # -- points relative to their segment's first point (rel), then to the centroid (q)
    rel = a.rel
    cl = np.add.reduceat(rel, starts, axis=1)
    cl /= n
    q = rel - cl.take(lab, axis=1)
    qx, qy = q[0], q[1]
    c = a.first + cl  # centroid
    sq = np.empty((4, N))  # qx², qy², qx qy, |q|²
    np.multiply(q, q, out=sq[:2])
    np.multiply(qx, qy, out=sq[2])
    zq = np.add(sq[0], sq[1], out=sq[3])
    sums = np.add.reduceat(sq, starts, axis=1)  # Σ qx², Σ qy², Σ qx qy, Σ |q|²
    mean_zq = sums[3] / n

    # 1-3: size, spread about the centroid and about the median (in range / cross-range)
    out[0] = n
    np.sqrt(mean_zq, out=out[1])
    cc = c * c
    rng = np.sqrt(cc[0] + cc[1], out=out[12])
    if np.count_nonzero(rng > 0) == m:
        bearing = c / rng
    else:
        bearing = np.zeros((2, m))
        bearing[0] = 1.0
        np.divide(c, rng, out=bearing, where=rng > 0)
    bl = bearing.take(lab, axis=1)  # (cos, sin) of the centroid's bearing
    lc, ls = rel * bl, rel[::-1] * bl  # (lx cb, ly sb), (ly cb, lx sb)
    rc = np.empty((2, N))  # range and cross-range about p_1
    np.add(lc[0], lc[1], out=rc[0])
    np.subtract(ls[0], ls[1], out=rc[1])
    e = rc - _medians_within(rc, a).take(lab, axis=1)
    e *= e
    dev = np.sqrt(e[0] + e[1])
    np.divide(np.add.reduceat(dev, starts), n, out=out[2])

    # 4: width
    out[3] = a.width

    # 5: linearity from the principal axes of the scatter
    theta = 0.5 * np.arctan2(2.0 * sums[2], sums[0] - sums[1])
    cs = np.empty((2, m))  # cos θ, sin θ
    np.cos(theta, out=cs[0])
    np.sin(theta, out=cs[1])
    csl = cs.take(lab, axis=1)
    qa, qb = q * csl, q[::-1] * csl  # (qx c, qy s), (qy c, qx s)
    tw = np.empty((4, N))  # t, w (along e1, e2), then t², w² and zq t, zq w
    np.add(qa[0], qa[1], out=tw[0])
    np.subtract(qb[0], qb[1], out=tw[1])
    np.multiply(zq, tw[:2], out=tw[2:])
    np.multiply(tw[:2], tw[:2], out=tw[:2])
    sums = np.add.reduceat(tw, starts, axis=1)  # λ1 = Σ t², λ2 = Σ w², Σ zq t, Σ zq w
    lam1, lam2, g1, g2 = sums[0], sums[1], sums[2], sums[3]
    out[4] = lam2

    # 6-7: Kasa circle fit with the normal offset clamped
    sums[2:] *= 0.5
    d1 = np.divide(g1, lam1, out=np.zeros(m), where=lam1 > 0)
    straight = (sizes <= 2) | (lam2 <= n * COLLINEAR_TOL_M**2)
    free = ~straight & (np.abs(g2) < MAX_RADIUS_M * lam2)
    d2 = np.copysign(MAX_RADIUS_M, g2)  # (g2 = -0 is straight or free, below)
    d2[straight] = MAX_RADIUS_M
    np.divide(g2, lam2, out=d2, where=free)
    centre = np.empty((4, m))  # offset of the centre from the centroid (x, y), mean |q|², R
    d1cs, d2cs = d1 * cs, d2 * cs
    np.subtract(d1cs[0], d2cs[1], out=centre[0])  # d1 c1 - d2 s1
    np.add(d1cs[1], d2cs[0], out=centre[1])  # d1 s1 + d2 c1
    centre[2] = mean_zq
    radius = np.sqrt(mean_zq + d1 * d1 + d2 * d2, out=centre[3])
    out[6] = radius
    cpt = centre.take(lab, axis=1)
    qd = q * cpt[:2]
    resid = qd[0] + qd[1]
    resid *= -2.0
    resid += zq  # zq - 2 (q · d)
    resid -= cpt[2]
    ex = q - cpt[:2]
    ex *= ex
    den = np.add(ex[0], ex[1], out=ex[0])
    np.sqrt(den, out=den)
    den += cpt[3]
    resid /= den
    resid *= resid
    out[5] = np.add.reduceat(resid, starts)

    # 8: boundary regularity over the consecutive distances within a segment
    inside, dist = a.inside, a.step
    lab_step = lab[:-1]
    mean_step = a.step_sum / den1
    dev = dist - mean_step[lab_step]
    dev *= inside
    dev *= dev
    np.sqrt(np.bincount(lab_step, dev, m) / den1, out=out[7])

    # 9-12: quantities at the interior points 1 … N-2 (of the flat array)
    interior, lab_int = a.interior, a.lab_int
    u, v = a.steps[:, :-1], a.steps[:, 1:]
    uv = u * v[::-1]  # (ux vy, uy vx)
    cr = np.abs(uv[0] - uv[1])
    uv = u * v
    dot = uv[0] + uv[1]
    prod = a.tri
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(interior & (prod > 0.0), 2.0 * cr / prod, 0.0)
    moved = dist > 0.0
    beta = np.arctan2(cr, dot)
    beta *= interior & moved[:-1] & moved[1:]
    np.divide(np.bincount(lab_int, kappa, m), den2, out=out[8])
    np.divide(np.bincount(lab_int, beta, m), den2, out=out[9])

    pm = a.P[:, 1:-1]
    ab = a.first_pt[:, 1:-1] - pm  # a = p_1 - p_i
    bb = a.last.take(lab_int, axis=1)
    bb -= pm  # b = p_n - p_i
    prod_ab = ab * bb[::-1]  # (ax by, ay bx)
    cross_ab = np.abs(prod_ab[0] - prod_ab[1])
    prod_ab = ab * bb
    alpha = np.arctan2(cross_ab, prod_ab[0] + prod_ab[1])
    # α = π where a or b is the zero vector; then a × b = 0, so only look there
    maybe = (cross_ab == 0.0) & interior
    if np.count_nonzero(maybe):
        i = np.flatnonzero(maybe)
        zero = ((ab[0, i] == 0.0) & (ab[1, i] == 0.0)) | ((bb[0, i] == 0.0) & (bb[1, i] == 0.0))
        alpha[i[zero]] = np.pi
    sensor = a.chord[::-1] * a.first  # (chy x1, chx y1)
    flip = a.side[1:-1] * (sensor[0] - sensor[1])[lab_int]  # (p_n - p_1) × (p_i - p_1) times × (0 - p_1)
    alpha = np.where(flip < 0.0, 2.0 * np.pi - alpha, alpha)  # the other side of the chord from the sensor
    alpha *= interior
    iav = np.divide(np.bincount(lab_int, alpha, m), den2, out=out[10])
    if np.count_nonzero(few):
        iav[few] = np.pi
    dev = alpha - iav[lab_int]
    dev *= interior
    dev *= dev
    np.sqrt(np.bincount(lab_int, dev, m) / den2, out=out[11])

    # 13-14: range of the centroid, and per point
    np.divide(rng, n, out=out[13])
    return np.ascontiguousarray(out.T)
