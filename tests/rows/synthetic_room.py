"""An analytic indoor scene for the rolling-lidar calibration tests (seed 004 §3.1.1): no simulator.

A 6 × 4 × 2.7 m box room with three solid axis-aligned boxes (desk, cabinet, crate),
the lidar 0.5 m above the floor and offset (0.3, 0.2) m from the room's centre so the
scene has no symmetry. Beams are ray cast exactly (ray/slab intersections, vectorised)
from the emitter ``R_x(θ)·t_c`` along ``R_x(θ)·R_c·(cos a, sin a, 0)``, which is
:func:`pomona.rows.assemble.scan_to_o3d` read backwards: projecting the returned
noise-free ranges with the true extrinsics gives back the hit points.

The scan is Lakibeam1-like: 270° field of view at 0.25° (1081 beams), 30 Hz, beams
spread over the first 3/4 of each mirror turn, rolled at 27.5°/s (seed 004 §3.1.1).
All coordinates are in the O3d frame (origin on the roll axis at the emitter).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.rows.assemble import Extrinsics, rot_x

ROOM_SIZE = (6.0, 4.0, 2.7)
LIDAR_IN_ROOM = (0.3, 0.2, 0.5)  # x, y from the room's centre; z above the floor
TRUE_EXTRINSICS = Extrinsics.from_degrees((0.0, 0.9, -0.8), (0.0, 0.008, -0.010))

N_BEAMS = 1081
ANGLE_MIN = np.radians(-135.0)
ANGLE_INCREMENT = np.radians(0.25)
SCAN_RATE_HZ = 30.0
ROLL_RATE = np.radians(27.5)  # rad/s
RANGE_MIN, RANGE_MAX = 0.05, 25.0


@dataclass(frozen=True)
class Box:
    """An axis-aligned box ``[lo, hi]`` in the O3d frame."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


def _room_to_o3d(lo, hi) -> Box:
    """A box given in room coordinates (x, y from the centre, z from the floor) → O3d."""
    c = np.asarray(LIDAR_IN_ROOM)
    return Box(tuple(np.asarray(lo, float) - c), tuple(np.asarray(hi, float) - c))


def room_scene() -> tuple[Box, list[Box]]:
    """The room (its interior) and the furniture (solid boxes), in O3d."""
    sx, sy, sz = ROOM_SIZE
    room = _room_to_o3d((-sx / 2, -sy / 2, 0.0), (sx / 2, sy / 2, sz))
    boxes = [
        _room_to_o3d((1.0, -1.9, 0.0), (2.4, -1.1, 0.75)),    # desk against the -y wall
        _room_to_o3d((-2.95, 1.2, 0.0), (-2.35, 1.95, 1.9)),  # cabinet in a corner
        _room_to_o3d((-0.9, -1.6, 0.0), (-0.3, -1.0, 1.1)),   # crate in the middle of the floor
    ]
    return room, boxes


def _safe_div(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        out = num / den
    return np.where(den == 0.0, np.inf, out)


def cast_interior(o: np.ndarray, d: np.ndarray, box: Box) -> tuple[np.ndarray, np.ndarray]:
    """Distance along unit rays ``(o, d)`` from inside ``box`` to its walls, and the wall's inward normal."""
    lo, hi = np.asarray(box.lo), np.asarray(box.hi)
    t_axis = np.where(d > 0, _safe_div(hi - o, d), np.where(d < 0, _safe_div(lo - o, d), np.inf))
    axis = np.argmin(t_axis, axis=1)
    t = t_axis[np.arange(len(o)), axis]
    n = np.zeros_like(o)
    n[np.arange(len(o)), axis] = -np.sign(d[np.arange(len(o)), axis])
    return t, n


def cast_solid(o: np.ndarray, d: np.ndarray, box: Box) -> tuple[np.ndarray, np.ndarray]:
    """Entry distance of unit rays into a solid ``box`` (inf when missed) and the outward normal hit."""
    lo, hi = np.asarray(box.lo), np.asarray(box.hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - o) / d
        t2 = (hi - o) / d
    # d == 0: inside the slab → (-inf, inf); outside → empty (nan-safe via explicit test)
    inside = (o >= lo) & (o <= hi)
    t1 = np.where(d == 0, np.where(inside, -np.inf, np.inf), t1)
    t2 = np.where(d == 0, np.where(inside, np.inf, -np.inf), t2)
    tmin, tmax = np.minimum(t1, t2), np.maximum(t1, t2)
    axis = np.argmax(tmin, axis=1)
    t_near = tmin[np.arange(len(o)), axis]
    t_far = np.min(tmax, axis=1)
    hit = (t_near <= t_far) & (t_near > 0)
    n = np.zeros_like(o)
    n[np.arange(len(o)), axis] = -np.sign(d[np.arange(len(o)), axis])
    return np.where(hit, t_near, np.inf), n


def cast_plane(o: np.ndarray, d: np.ndarray, point, normal) -> tuple[np.ndarray, np.ndarray]:
    """Distance of unit rays to an infinite plane (inf when parallel or behind) and its normal facing the ray."""
    p, nrm = np.asarray(point, float), np.asarray(normal, float)
    nrm = nrm / np.linalg.norm(nrm)
    den = d @ nrm
    t = _safe_div((p - o) @ nrm, den)
    t = np.where(t > 0, t, np.inf)
    n = np.where((den > 0)[:, None], -nrm, nrm)
    return t, np.broadcast_to(n, o.shape).copy()


@dataclass(frozen=True)
class RollScan:
    """Flat per-beam arrays of one roll sweep: what :func:`pomona.rows.calibrate.calibrate` takes, plus the truth."""

    ranges: np.ndarray       # measured (noisy), NaN outside [RANGE_MIN, RANGE_MAX] or no return
    beam_angles: np.ndarray  # a (rad)
    theta: np.ndarray        # servo angle θ (rad), unwrapped, from the beam times
    time: np.ndarray         # beam time (s)
    true_ranges: np.ndarray  # noise-free
    points: np.ndarray       # true hit points in O3d (N, 3), NaN where no return
    normals: np.ndarray      # surface normal at the hit (N, 3)


def beam_times(duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Beam times (s) and beam angles (rad) of a Lakibeam1-like scan stream lasting ``duration`` seconds."""
    n_scans = int(np.floor(duration * SCAN_RATE_HZ))
    i = np.arange(N_BEAMS)
    time_increment = (1.0 / SCAN_RATE_HZ) / (2 * np.pi / ANGLE_INCREMENT)  # mirror turn of 1440 steps
    t = (np.arange(n_scans)[:, None] / SCAN_RATE_HZ + i[None, :] * time_increment).ravel()
    a = np.tile(ANGLE_MIN + i * ANGLE_INCREMENT, n_scans)
    return t, a


def roll_scan(*, duration: float = 13.3, theta0: float = 0.0, extrinsics: Extrinsics = TRUE_EXTRINSICS,
              noise: float = 0.015, seed: int = 4, scene: str = "room", stride: int = 1) -> RollScan:
    """Ray cast a roll sweep of ``duration`` s (13.09 s is one revolution at 27.5°/s).

    ``scene``: ``"room"`` (room + furniture), ``"end_wall"`` (only the plane x = 2.7 m,
    perpendicular to the roll axis) or ``"floor"`` (only the plane z = −0.5 m).
    ``stride`` keeps every n-th scan (a slower-looking but shorter stream for quick tests).
    """
    t, a = beam_times(duration)
    if stride > 1:
        keep = (np.arange(t.size) // N_BEAMS) % stride == 0
        t, a = t[keep], a[keep]
    theta = theta0 + ROLL_RATE * t
    rx = rot_x(theta)
    r_c, t_c = extrinsics.rotation, extrinsics.translation
    d_laser = np.stack((np.cos(a), np.sin(a), np.zeros_like(a)), axis=-1) @ r_c.T
    d = np.einsum("nij,nj->ni", rx, d_laser)
    o = np.einsum("nij,j->ni", rx, t_c)
    if scene == "room":
        room, boxes = room_scene()
        rng_true, nrm = cast_interior(o, d, room)
        for b in boxes:
            tb, nb = cast_solid(o, d, b)
            closer = tb < rng_true
            rng_true = np.where(closer, tb, rng_true)
            nrm = np.where(closer[:, None], nb, nrm)
    elif scene == "end_wall":
        rng_true, nrm = cast_plane(o, d, (2.7, 0.0, 0.0), (1.0, 0.0, 0.0))
    elif scene == "floor":
        rng_true, nrm = cast_plane(o, d, (0.0, 0.0, -0.5), (0.0, 0.0, 1.0))
    else:
        raise ValueError(scene)
    rng = np.random.default_rng(seed)
    measured = rng_true + rng.normal(0.0, noise, rng_true.shape)
    valid = np.isfinite(rng_true) & (measured >= RANGE_MIN) & (measured <= RANGE_MAX)
    measured = np.where(valid, measured, np.nan)
    points = np.where(np.isfinite(rng_true)[:, None], o + rng_true[:, None] * d, np.nan)
    return RollScan(measured, a, theta, t, rng_true, points, nrm)
