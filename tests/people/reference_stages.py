"""The person-detection stages as they were before the speed-up (issue 3 benchmark 4), kept as the reference.

These are the straightforward vectorised implementations of seed 000 §3.1 (masking,
median filter), seed 000 eq. 1 / Borges & Aldon / seed 002 §3.3.2 (segmentation),
seed 000 eqs. 4–8 (torso features), seed 002 §4.3.4 (Arras features) and the
level-by-level forest traversal, copied unchanged (except for names) from
``pomona.people`` at the commit before the fast paths. The fast implementations
must give the same numbers (``tests/people/test_fast_equals_reference.py``).
"""

from __future__ import annotations

import math

import numpy as np

from pomona.errors import InputError
from pomona.people.features_arras import COLLINEAR_TOL_M, MAX_RADIUS_M
from pomona.people.preprocess import PreprocessConfig
from pomona.people.segment import SegmentConfig
from pomona.types import LaserScan, Segments


# ---------------------------------------------------------------- preprocess (seed 000 §3.1)
def fov_mask(scan: LaserScan, fov_min_deg: float | None, fov_max_deg: float | None) -> np.ndarray:
    """Beams whose bearing (wrapped to [−180°, 180°)) lies in the field of view."""
    ang = (scan.angles() + math.pi) % (2 * math.pi) - math.pi
    keep = np.ones(scan.n_beams, bool)
    if fov_min_deg is not None:
        keep &= ang >= math.radians(fov_min_deg) - 1e-12
    if fov_max_deg is not None:
        keep &= ang <= math.radians(fov_max_deg) + 1e-12
    return keep


def median_filter_ranges(ranges: np.ndarray, valid: np.ndarray, window: int) -> np.ndarray:
    """Median over a window of each valid beam's *valid* neighbours (invalid beams do not pull values)."""
    r = np.asarray(ranges, dtype=np.float64)
    if window <= 1 or r.size == 0:
        return r.copy()
    half = window // 2
    padded = np.pad(np.where(valid, r, np.nan), half, constant_values=np.nan)
    windows = np.sort(np.lib.stride_tricks.sliding_window_view(padded, window), axis=1)  # NaNs sort last
    k = window - np.isnan(windows).sum(axis=1)  # valid values per window
    rows = np.arange(r.size)
    lo = np.maximum((k - 1) // 2, 0)
    hi = np.maximum(k // 2, 0)
    med = 0.5 * (windows[rows, lo] + windows[rows, hi])  # the median of the k valid values
    return np.where(valid, med, r)


def preprocess(scan: LaserScan, cfg: PreprocessConfig | None = None) -> LaserScan:
    """The scan with invalid and cropped beams set to ``+inf`` and valid ranges median-filtered."""
    cfg = cfg or PreprocessConfig()
    valid = scan.valid_mask() & fov_mask(scan, cfg.fov_min_deg, cfg.fov_max_deg)
    if cfg.max_range is not None:
        with np.errstate(invalid="ignore"):
            valid &= scan.ranges <= cfg.max_range
    filtered = median_filter_ranges(scan.ranges, valid, cfg.median_window)
    ranges = np.where(valid, filtered, np.inf).astype(np.float32)
    return LaserScan(ranges, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max,
                     stamp_ns=scan.stamp_ns, frame_id=scan.frame_id, intensities=scan.intensities,
                     scan_time=scan.scan_time, time_increment=scan.time_increment)


# ---------------------------------------------------------------- segmentation (seed 000 eq. 1, seed 002 §3.3.2)
def _valid_points(scan: LaserScan):
    idx = scan.valid_indices()
    ang = scan.angle_min + idx * scan.angle_increment
    r = scan.ranges[idx].astype(np.float64)
    return idx, ang, r, np.column_stack((r * np.cos(ang), r * np.sin(ang)))


def _full_circle(scan: LaserScan) -> bool:
    return abs(scan.angle_increment) * scan.n_beams >= 2 * math.pi - 1.5 * abs(scan.angle_increment)


def breakpoint_starts(points: np.ndarray, threshold) -> np.ndarray:
    """Indices where a new segment starts: 0, and every i with ``|p_i − p_{i−1}| > threshold``."""
    if len(points) == 0:
        return np.zeros(0, np.int64)
    gaps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return np.concatenate(([0], np.flatnonzero(gaps > threshold) + 1)).astype(np.int64)


def adaptive_threshold(ranges: np.ndarray, angles: np.ndarray, lambda_deg: float, sigma: float) -> np.ndarray:
    """Borges & Aldon's ``D_max`` between each consecutive pair of points (length N − 1)."""
    dphi = np.abs(np.diff(angles))
    lam = math.radians(lambda_deg)
    dphi = np.minimum(dphi, lam - 1e-6)
    return ranges[:-1] * np.sin(dphi) / np.sin(lam - dphi) + 3.0 * sigma


def _assemble(scan, beams, points, starts, cfg) -> Segments:
    if len(points) == 0:
        return Segments.empty(scan.stamp_ns, scan.frame_id)
    stops = np.append(starts[1:], len(points))
    sizes = stops - starts
    keep = (sizes >= cfg.min_points) & (sizes <= cfg.max_points)
    if not keep.any():
        return Segments.empty(scan.stamp_ns, scan.frame_id)
    take = np.repeat(keep, sizes)
    new_sizes = sizes[keep]
    new_starts = np.concatenate(([0], np.cumsum(new_sizes)[:-1]))
    return Segments(points[take], beams[take], new_starts, scan.stamp_ns, scan.frame_id)


def _join_seam(beams, points, starts, threshold0: float):
    if len(starts) < 2 or np.linalg.norm(points[-1] - points[0]) > threshold0:
        return beams, points, starts
    last = starts[-1]
    order = np.concatenate((np.arange(last, len(points)), np.arange(0, last)))
    new_starts = np.concatenate(([0], starts[1:-1] + (len(points) - last)))
    return beams[order], points[order], new_starts


def segment_scan(scan: LaserScan, cfg: SegmentConfig | None = None) -> Segments:
    """Segment the valid beams of ``scan`` with the configured method."""
    cfg = cfg or SegmentConfig()
    beams, angles, ranges, points = _valid_points(scan)
    if len(points) == 0:
        return Segments.empty(scan.stamp_ns, scan.frame_id)
    if cfg.method == "dbscan":
        return _dbscan(scan, beams, points, cfg)
    if cfg.method == "breakpoint":
        threshold = cfg.delta
        seam = cfg.delta
    else:
        threshold = adaptive_threshold(ranges, angles, cfg.adaptive_lambda_deg, cfg.adaptive_sigma)
        seam_gap = abs(2 * math.pi - (angles[-1] - angles[0])) if len(angles) > 1 else math.pi
        seam = float(adaptive_threshold(np.array([ranges[-1], 0.0]), np.array([0.0, seam_gap]),
                                        cfg.adaptive_lambda_deg, cfg.adaptive_sigma)[0])
    starts = breakpoint_starts(points, threshold)
    if _full_circle(scan):
        beams, points, starts = _join_seam(beams, points, starts, seam)
    return _assemble(scan, beams, points, starts, cfg)


def _dbscan(scan, beams, points, cfg) -> Segments:
    from sklearn.cluster import DBSCAN

    labels = DBSCAN(eps=cfg.dbscan_eps, min_samples=cfg.dbscan_min_samples).fit_predict(points)
    kept = labels >= 0
    if not kept.any():
        return Segments.empty(scan.stamp_ns, scan.frame_id)
    lab, b, p = labels[kept], beams[kept], points[kept]
    first = {int(c): int(b[lab == c].min()) for c in np.unique(lab)}
    rank = {c: i for i, c in enumerate(sorted(first, key=first.get))}
    key = np.array([rank[int(c)] for c in lab])
    order = np.lexsort((b, key))
    lab_sorted = key[order]
    starts = np.concatenate(([0], np.flatnonzero(np.diff(lab_sorted)) + 1)).astype(np.int64)
    return _assemble(scan, b[order], p[order], starts, cfg)


# ---------------------------------------------------------------- torso features (seed 000 eqs. 4–8)
def _segment_max_index(values, starts, seg_of_point):
    seg_max = np.maximum.reduceat(values, starts)
    idx = np.flatnonzero(values >= seg_max[seg_of_point])
    keep = np.r_[True, seg_of_point[idx[1:]] != seg_of_point[idx[:-1]]]
    return idx[keep]


def torso_features(seg: Segments) -> np.ndarray:
    """The six seed-000 features ``(len(seg), 6)``."""
    m = len(seg)
    if m == 0:
        return np.zeros((0, 6))
    p = seg.points
    starts, stops, sizes = seg.starts, seg.stops, seg.sizes
    lab = seg.labels()
    first, last = p[starts], p[stops - 1]
    step = np.linalg.norm(np.diff(p, axis=0), axis=1)
    same = lab[1:] == lab[:-1]
    girth = np.bincount(lab[1:][same], weights=step[same], minlength=m)
    chord = last - first
    width = np.linalg.norm(chord, axis=1)
    c = chord[lab]
    w = width[lab]
    rel = p - first[lab]
    cross = np.abs(c[:, 0] * rel[:, 1] - c[:, 1] * rel[:, 0])
    dist = np.divide(cross, w, out=np.zeros_like(cross), where=w > 1e-12)
    far = _segment_max_index(dist, starts, lab)
    depth = dist[far]
    curv_sum = np.zeros(m)
    if len(p) >= 3:
        a, b, cc = p[:-2], p[1:-1], p[2:]
        inner = (lab[:-2] == lab[1:-1]) & (lab[1:-1] == lab[2:])
        area2 = np.abs((b[:, 0] - a[:, 0]) * (cc[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (cc[:, 0] - a[:, 0]))
        prod = np.linalg.norm(b - a, axis=1) * np.linalg.norm(cc - b, axis=1) * np.linalg.norm(cc - a, axis=1)
        k = np.divide(2.0 * area2, prod, out=np.zeros_like(area2), where=prod > 1e-15)
        curv_sum = np.bincount(lab[1:-1][inner], weights=k[inner], minlength=m)
    n_inner = np.maximum(sizes - 2, 0)
    curvature = np.divide(curv_sum, n_inner, out=np.zeros(m), where=n_inner > 0)
    pf = p[far]
    u, v = first - pf, last - pf
    nu, nv = np.linalg.norm(u, axis=1), np.linalg.norm(v, axis=1)
    ok = (nu > 1e-12) & (nv > 1e-12)
    cosang = np.divide(np.sum(u * v, axis=1), nu * nv, out=np.full(m, -1.0), where=ok)
    angle = np.arccos(np.clip(cosang, -1.0, 1.0))
    width_girth = np.divide(width, girth, out=np.ones(m), where=girth > 1e-12)
    return np.column_stack((girth, width, depth, curvature, angle, width_girth))


# ---------------------------------------------------------------- Arras features (seed 002 §4.3.4)
def _sorted_within(values, starts, labels):
    lo = np.minimum.reduceat(values, starts)
    span = np.maximum.reduceat(values, starts) - lo
    scale = np.where(span > 0.0, 2.0 * span, 1.0)[labels]
    keys = np.sort(labels + (values - lo[labels]) / scale)
    return lo[labels] + (keys - labels) * scale


def arras_features(seg: Segments) -> np.ndarray:
    """The fourteen seed-002 / Arras features ``(len(seg), 14)``."""
    m = len(seg)
    out = np.zeros((m, 14))
    if m == 0:
        return out
    p = seg.points
    if not np.isfinite(p).all():
        bad = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise InputError(f"arras_features: point {bad} (beam {int(seg.beams[bad])}) is not finite: {p[bad].tolist()}")
    starts = seg.starts
    N = p.shape[0]
    stops = np.append(starts[1:], N)
    sizes = stops - starts
    n = sizes.astype(np.float64)
    lab = np.repeat(np.arange(m), sizes)
    x, y = np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])

    def ssum(v):
        return np.add.reduceat(v, starts)

    def per(v, count, empty=0.0):
        return np.divide(v, count, out=np.full(m, empty), where=count > 0)

    x1, y1, xn, yn = x[starts], y[starts], x[stops - 1], y[stops - 1]
    lx, ly = x - x1[lab], y - y1[lab]
    clx, cly = ssum(lx) / n, ssum(ly) / n
    qx, qy = lx - clx[lab], ly - cly[lab]
    cx, cy = x1 + clx, y1 + cly
    zq = qx * qx + qy * qy
    mean_zq = ssum(zq) / n
    out[:, 0] = n
    out[:, 1] = np.sqrt(mean_zq)
    rng = np.sqrt(cx * cx + cy * cy)
    cb = np.divide(cx, rng, out=np.ones(m), where=rng > 0)[lab]
    sb = np.divide(cy, rng, out=np.zeros(m), where=rng > 0)[lab]
    rad, crs = lx * cb + ly * sb, ly * cb - lx * sb
    lo, hi = starts + (sizes - 1) // 2, starts + sizes // 2
    rs, cs = _sorted_within(rad, starts, lab), _sorted_within(crs, starts, lab)
    mr, mc = 0.5 * (rs[lo] + rs[hi]), 0.5 * (cs[lo] + cs[hi])
    er, ec = rad - mr[lab], crs - mc[lab]
    out[:, 2] = ssum(np.sqrt(er * er + ec * ec)) / n
    chx, chy = xn - x1, yn - y1
    out[:, 3] = np.sqrt(chx * chx + chy * chy)
    sxx, sxy, syy = ssum(qx * qx), ssum(qx * qy), ssum(qy * qy)
    theta = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    c1, s1 = np.cos(theta), np.sin(theta)
    c1l, s1l = c1[lab], s1[lab]
    t = qx * c1l + qy * s1l
    w = qy * c1l - qx * s1l
    lam1, lam2 = ssum(t * t), ssum(w * w)
    out[:, 4] = lam2
    g1, g2 = 0.5 * ssum(zq * t), 0.5 * ssum(zq * w)
    d1 = per(g1, lam1)
    straight = (sizes <= 2) | (lam2 <= n * COLLINEAR_TOL_M**2)
    free = ~straight & (np.abs(g2) < MAX_RADIUS_M * lam2)
    d2 = np.where(g2 < 0.0, -MAX_RADIUS_M, MAX_RADIUS_M)
    d2[straight] = MAX_RADIUS_M
    d2[free] = g2[free] / lam2[free]
    radius = np.sqrt(mean_zq + d1 * d1 + d2 * d2)
    dx, dy = d1 * c1 - d2 * s1, d1 * s1 + d2 * c1
    dxl, dyl = dx[lab], dy[lab]
    ex, ey = qx - dxl, qy - dyl
    resid = (zq - 2.0 * (qx * dxl + qy * dyl) - mean_zq[lab]) / (np.sqrt(ex * ex + ey * ey) + radius[lab])
    out[:, 5] = ssum(resid * resid)
    out[:, 6] = radius
    vx, vy = x[1:] - x[:-1], y[1:] - y[:-1]
    inside = lab[1:] == lab[:-1]
    lab_step = lab[:-1]
    dist = np.sqrt(vx * vx + vy * vy)
    n_steps = n - 1.0
    mean_step = per(np.bincount(lab_step, np.where(inside, dist, 0.0), m), n_steps)
    dev = np.where(inside, dist - mean_step[lab_step], 0.0)
    out[:, 7] = np.sqrt(per(np.bincount(lab_step, dev * dev, m), n_steps))
    n_int = np.maximum(n - 2.0, 0.0)
    interior = inside[:-1] & inside[1:]
    lab_int = lab[1:-1]
    ux, uy, vx, vy = vx[:-1], vy[:-1], vx[1:], vy[1:]
    wx, wy = x[2:] - x[:-2], y[2:] - y[:-2]
    cr = np.abs(ux * vy - uy * vx)
    nu, nv = dist[:-1], dist[1:]
    prod = nu * nv * np.sqrt(wx * wx + wy * wy)
    kappa = np.divide(2.0 * cr, prod, out=np.zeros(max(N - 2, 0)), where=interior & (prod > 0.0))
    beta = np.where(interior & (nu > 0.0) & (nv > 0.0), np.arctan2(cr, ux * vx + uy * vy), 0.0)
    out[:, 8] = per(np.bincount(lab_int, kappa, m), n_int)
    out[:, 9] = per(np.bincount(lab_int, beta, m), n_int)
    xm, ym = x[1:-1], y[1:-1]
    ax, ay = x1[lab_int] - xm, y1[lab_int] - ym
    bx, by = xn[lab_int] - xm, yn[lab_int] - ym
    alpha = np.arctan2(np.abs(ax * by - ay * bx), ax * bx + ay * by)
    alpha = np.where(((ax != 0.0) | (ay != 0.0)) & ((bx != 0.0) | (by != 0.0)), alpha, np.pi)
    side_pt = chy[lab_int] * ax - chx[lab_int] * ay
    side_sensor = chy * x1 - chx * y1
    alpha = np.where(side_pt * side_sensor[lab_int] < 0.0, 2.0 * np.pi - alpha, alpha)
    alpha = np.where(interior, alpha, 0.0)
    iav = per(np.bincount(lab_int, alpha, m), n_int, np.pi)
    adev = np.where(interior, alpha - iav[lab_int], 0.0)
    out[:, 10] = iav
    out[:, 11] = np.sqrt(per(np.bincount(lab_int, adev * adev, m), n_int))
    out[:, 12] = rng
    out[:, 13] = rng / n
    return out


# ---------------------------------------------------------------- forest (seed 002 §4)
def forest_predict_proba(forest, X: np.ndarray) -> np.ndarray:
    """``ForestArrays.predict_proba`` as it was: all trees and rows advance one level per numpy step."""
    X = np.atleast_2d(np.asarray(X, float))
    if X.shape[0] == 0:
        return np.zeros(0)
    node = np.broadcast_to(forest.roots[:, None], (forest.roots.size, X.shape[0])).copy()
    rows = np.arange(X.shape[0])[None, :]
    for _ in range(forest.depth):
        lft = forest.left[node]
        inner = lft >= 0
        if not inner.any():
            break
        go_left = X[rows, forest.feature[node]] <= forest.threshold[node]
        node = np.where(inner, np.where(go_left, lft, forest.right[node]), node)
    return forest.prob[node].mean(axis=0)
