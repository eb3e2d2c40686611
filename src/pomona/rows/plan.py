"""Design calculator for the rolling 2D lidar of seed 004 §2.2 (equations 1–11).

A 2D lidar (scan rate ``f``, range ``ρ``, in-plane field of view ``θ_hfov``) is rolled
about its x-axis through an angular range ``φ`` at a roll speed ``ω``. Seed 004 §2.2
derives from these, and from the orchard's geometry, the numbers that fix the design:

* §2.2 (eqs. 1–3): vertical field of view ``V``, vertical resolution ``R`` and roll
  period ``T``;
* §2.2.1 (eq. 4): the height ``H`` the rolled fan covers at the tree row, at a distance
  ``D`` from a lidar mounted ``d`` above the ground;
* §2.2.2 (eqs. 5–10): the x-range ``(x1, x2)`` and length ``l`` of the cuboid (width
  ``w``, twice the row spacing; height 1.2 m) inscribed in one roll cycle's cloud, static
  and while driving at ``v``;
* §2.2.2 (eq. 11): the minimum roll speed for which the valid range ahead, at the end of
  a cycle, is no less than the distance driven during the next one, at ``v_max``.

Units. The seed works in degrees, degrees per second and millimetres; this module keeps
angles in degrees (``_deg``, ``_deg_s``) because every seed figure is in degrees, and
lengths in metres (``_m``), speeds in m/s, times in s. Names carry their unit.
:meth:`RollingPlan.to_dict` gives the fan height in millimetres (``fov_height_mm``) as
the seed quotes it (1,037.48 mm).

The seed's defaults reproduce its figures: ``H`` = 1,037.48 mm, ``T`` = 8 s,
``R`` = 0.25°, ``ω_min`` = 4.863°/s.

Every function is pure and checks its arguments, raising
:class:`pomona.errors.ConfigError` with the offending name and value.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import NamedTuple

from pomona.errors import ConfigError

__all__ = [
    "CuboidRange",
    "RollingPlan",
    "corner_front_x",
    "fan_half_height",
    "fov_height",
    "inscribed_cuboid",
    "min_lateral_for_height",
    "min_roll_speed",
    "plan",
    "range_ahead_ok",
    "roll_period",
    "vertical_fov",
    "vertical_resolution",
]


# ---------------------------------------------------------------------------
# argument checks


def _number(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
        raise ConfigError(f"{name} must be a number, got {value!r}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(x):
        raise ConfigError(f"{name} must be finite, got {x!r}")
    return x


def _positive(name: str, value: object) -> float:
    x = _number(name, value)
    if x <= 0.0:
        raise ConfigError(f"{name} must be > 0, got {x!r}")
    return x


def _non_negative(name: str, value: object) -> float:
    x = _number(name, value)
    if x < 0.0:
        raise ConfigError(f"{name} must be >= 0, got {x!r}")
    return x


def _roll_angle(name: str, value: object) -> float:
    x = _number(name, value)
    if not 0.0 < x < 180.0:
        raise ConfigError(f"{name} (roll angular range φ) must be in (0, 180) degrees, got {x!r}")
    return x


def _hfov(name: str, value: object) -> float:
    x = _number(name, value)
    if not 0.0 < x <= 360.0:
        raise ConfigError(f"{name} (horizontal field of view) must be in (0, 360] degrees, got {x!r}")
    return x


def _width_within_range(range_m: object, width_m: object) -> tuple[float, float]:
    rho = _positive("range_m", range_m)
    w = _positive("width_m", width_m)
    if w / 2.0 >= rho:
        raise ConfigError(
            f"half the cuboid width (w/2 = {w / 2.0!r} m) must be less than the lidar range "
            f"(ρ = {rho!r} m): no cuboid that wide fits inside the scan"
        )
    return rho, w


# ---------------------------------------------------------------------------
# §2.2: equations 1-3


def vertical_fov(phi_deg: float) -> float:
    """Vertical field of view ``V = φ`` in degrees (seed 004 §2.2, eq. 1).

    ``phi_deg`` is the roll angular range φ in degrees, in (0, 180).
    """
    return _roll_angle("phi_deg", phi_deg)


def vertical_resolution(omega_deg_s: float, scan_rate_hz: float) -> float:
    """Vertical resolution ``R = ω / f`` in degrees (seed 004 §2.2, eq. 2).

    The seed prints eq. 2 as ``R = ω f``, but its units (ω in °/s, f in Hz) give degrees
    only for the quotient, and its own numbers require it: ``R`` = 0.25° at
    ``f`` = 30 Hz gives ``ω`` = 7.5°/s (§2.2.2), i.e. 7.5 / 30 = 0.25. So ``R`` is the
    roll angle swept between two consecutive 2D scans.
    """
    omega = _positive("omega_deg_s", omega_deg_s)
    f = _positive("scan_rate_hz", scan_rate_hz)
    return omega / f


def roll_period(phi_deg: float, omega_deg_s: float) -> float:
    """Roll scanning period ``T = φ / ω`` in seconds (seed 004 §2.2, eq. 3).

    One cycle sweeps the range φ once at ω: 60° at 7.5°/s is the seed's 8 s (§2.4).
    """
    phi = _roll_angle("phi_deg", phi_deg)
    omega = _positive("omega_deg_s", omega_deg_s)
    return phi / omega


# ---------------------------------------------------------------------------
# §2.2.1: equation 4


def fov_height(mount_height_m: float, row_distance_m: float, phi_deg: float) -> float:
    """Vertical FoV height ``H`` in metres at the row distance ``D`` (seed 004 §2.2.1, eq. 4).

    ``H = d + D·tan(φ/2)`` if ``d ≤ D·tan(φ/2)`` (the lower edge of the fan meets the
    ground before the row: it covers from the ground up), else ``H = 2·D·tan(φ/2)``
    (the whole fan is above ground). ``d`` = ``mount_height_m`` is the height of the
    lidar's optical centre above the ground, ``D`` = ``row_distance_m``. Seed: d = 0.489
    m, D = 0.95 m, φ = 60° give 1.03748 m (1,037.48 mm).
    """
    d = _non_negative("mount_height_m", mount_height_m)
    big_d = _positive("row_distance_m", row_distance_m)
    half = big_d * math.tan(math.radians(_roll_angle("phi_deg", phi_deg)) / 2.0)
    return d + half if d <= half else 2.0 * half


# ---------------------------------------------------------------------------
# §2.2.2: equations 5-11


class CuboidRange(NamedTuple):
    """The x-range ``(x1_m, x2_m)`` and length ``length_m = x2 − x1`` of the inscribed cuboid."""

    x1_m: float
    x2_m: float
    length_m: float


def inscribed_cuboid(
    range_m: float,
    hfov_deg: float,
    width_m: float,
    speed_m_s: float = 0.0,
    period_s: float = 0.0,
) -> CuboidRange:
    """x-range and length of the cuboid inscribed in one cycle's cloud (seed 004 §2.2.2, eqs. 5–10).

    Static (eqs. 5–7), with ``speed_m_s`` = 0::

        x1 = ρ·sin(θ_hfov/2 − π),   x2 = sqrt(ρ² − (w/2)²),   l = x2 − x1

    In motion at ``v`` = ``speed_m_s`` over one roll period ``T`` = ``period_s``
    (eqs. 8–10), the front end moves back by the distance driven::

        x2 = sqrt(ρ² − (w/2)²) − v·T

    ``ρ`` = ``range_m``, ``θ_hfov`` = ``hfov_deg``, ``w`` = ``width_m`` (the seed takes twice
    the row spacing, 8 m). Seed defaults: x1 = 25·sin(−45°) = −17.678 m,
    x2 = sqrt(609) = 24.678 m. The cuboid's height does not enter these equations (see
    :func:`corner_front_x` and :func:`fan_half_height` for what it changes). ``x2`` may come
    out below ``x1`` (negative ``l``) at high ``v·T``; that is reported, not rejected.

    Note: the seed's ``ρ·sin(θ_hfov/2 − π)`` (= ``−ρ·sin(θ_hfov/2)``) equals the x of the
    fan's edge rays at full range, ``ρ·cos(θ_hfov/2)``, only for θ_hfov = 270°; it is
    implemented as printed.
    """
    rho, w = _width_within_range(range_m, width_m)
    theta = math.radians(_hfov("hfov_deg", hfov_deg))
    v = _non_negative("speed_m_s", speed_m_s)
    t = _non_negative("period_s", period_s)
    x1 = rho * math.sin(theta / 2.0 - math.pi)
    x2 = math.sqrt(rho * rho - (w / 2.0) ** 2) - v * t
    return CuboidRange(x1, x2, x2 - x1)


def range_ahead_ok(x2_m: float, speed_m_s: float, period_s: float) -> bool:
    """The seed's requirement: valid range ahead ``x2`` ≥ distance driven per cycle ``v·T`` (seed 004 §2.2.2).

    ``x2_m`` is the moving front end of eq. 9; eq. 11 is this inequality at ``v_max``.
    """
    x2 = _number("x2_m", x2_m)
    v = _non_negative("speed_m_s", speed_m_s)
    t = _non_negative("period_s", period_s)
    return x2 >= v * t


def min_roll_speed(phi_deg: float, v_max_m_s: float, range_m: float, width_m: float) -> float:
    """Minimum roll speed ``ω_min`` in °/s (seed 004 §2.2.2, eq. 11).

    Eq. 11 asks ``sqrt(ρ² − (w/2)²) − (φ/ω)·v_max ≥ (φ/ω)·v_max``: the moving front end
    (eq. 9 with ``T = φ/ω``) must be no less than the distance driven in one cycle. Solved
    for ω::

        ω_min = 2·φ·v_max / sqrt(ρ² − (w/2)²)

    Seed: φ = 60°, v_max = 1 m/s, ρ = 25 m, w = 8 m give 120 / sqrt(609) = 4.863°/s.
    """
    phi = _roll_angle("phi_deg", phi_deg)
    v_max = _non_negative("v_max_m_s", v_max_m_s)
    rho, w = _width_within_range(range_m, width_m)
    return 2.0 * phi * v_max / math.sqrt(rho * rho - (w / 2.0) ** 2)


# ---------------------------------------------------------------------------
# the cuboid height: checks the seed does not make (not part of eqs. 5-11)


def fan_half_height(lateral_m: float, phi_deg: float) -> float:
    """Half-height ``|y|·tan(φ/2)`` in metres the rolled fan spans at lateral offset ``|y|``.

    Rolling the scan plane about x through ±φ/2 sweeps the wedge ``|z| ≤ |y|·tan(φ/2)``
    (the geometry behind seed 004 §2.2.1, eq. 4, with ``|y|`` = D). Not a seed equation:
    used to check that the §2.2.2 cuboid's height (z from −h/2 to h/2) is covered at its
    lateral edge ``|y| = w/2``.
    """
    y = _non_negative("lateral_m", lateral_m)
    return y * math.tan(math.radians(_roll_angle("phi_deg", phi_deg)) / 2.0)


def min_lateral_for_height(cuboid_height_m: float, phi_deg: float) -> float:
    """Smallest ``|y|`` in metres at which the fan covers ``z = ±h/2``: ``(h/2) / tan(φ/2)``.

    Inverse of :func:`fan_half_height`; not a seed equation. Inside this lateral band the
    cuboid of seed 004 §2.2.2 is not covered over its full height.
    """
    h = _positive("cuboid_height_m", cuboid_height_m)
    return (h / 2.0) / math.tan(math.radians(_roll_angle("phi_deg", phi_deg)) / 2.0)


def corner_front_x(range_m: float, width_m: float, cuboid_height_m: float) -> float:
    """Static front end with the cuboid's top/bottom corners inside the range: ``sqrt(ρ² − (w/2)² − (h/2)²)``.

    Seed 004 eq. 6 keeps only the corners at z = 0 within ``ρ``; the corners at
    ``z = ±h/2`` are a little farther. Not a seed equation: reported beside eq. 6 to show
    the size of the effect (7.3 mm for the seed's cuboid).
    """
    rho, w = _width_within_range(range_m, width_m)
    h = _positive("cuboid_height_m", cuboid_height_m)
    rest = rho * rho - (w / 2.0) ** 2 - (h / 2.0) ** 2
    if rest <= 0.0:
        raise ConfigError(
            f"the cuboid's corner (w/2 = {w / 2.0!r} m, h/2 = {h / 2.0!r} m) lies beyond the range ρ = {rho!r} m"
        )
    return math.sqrt(rest)


# ---------------------------------------------------------------------------
# the whole plan


@dataclass(frozen=True)
class RollingPlan:
    """Inputs and every derived quantity of seed 004 §2.2 (eqs. 1–11), made by :func:`plan`.

    Angles in degrees, lengths in metres, speeds in m/s, times in s (the field names say
    so). ``moving_*`` is at ``speed_m_s``, ``vmax_*`` at ``v_max_m_s``. The last four fields
    are the cuboid-height checks, which are not seed equations.
    """

    # inputs
    phi_deg: float
    omega_deg_s: float
    scan_rate_hz: float
    range_m: float
    hfov_deg: float
    mount_height_m: float
    row_distance_m: float
    row_spacing_m: float
    cuboid_height_m: float
    speed_m_s: float
    v_max_m_s: float
    # derived
    cuboid_width_m: float
    vertical_fov_deg: float
    vertical_resolution_deg: float
    roll_period_s: float
    fov_height_m: float
    fov_reaches_ground: bool
    static_x1_m: float
    static_x2_m: float
    static_length_m: float
    moving_x1_m: float
    moving_x2_m: float
    moving_length_m: float
    travel_per_cycle_m: float
    range_ahead_ok: bool
    vmax_x1_m: float
    vmax_x2_m: float
    vmax_length_m: float
    vmax_travel_per_cycle_m: float
    vmax_range_ahead_ok: bool
    min_roll_speed_deg_s: float
    meets_min_roll_speed: bool
    # cuboid height (not seed equations)
    edge_fan_half_height_m: float
    height_covered_at_edge: bool
    min_lateral_for_height_m: float
    static_x2_corner_m: float

    @property
    def cuboid_z_min_m(self) -> float:
        """Lower face of the cuboid, ``−h/2`` (seed 004 §2.2.2: −0.6 m)."""
        return -self.cuboid_height_m / 2.0

    @property
    def cuboid_z_max_m(self) -> float:
        """Upper face of the cuboid, ``+h/2`` (seed 004 §2.2.2: 0.6 m)."""
        return self.cuboid_height_m / 2.0

    def to_dict(self) -> dict[str, float | bool]:
        """All fields as JSON-ready floats and bools, snake_case keys with units.

        The fan height is given in millimetres as the seed quotes it (``fov_height_mm``)
        instead of ``fov_height_m``; the cuboid's z-range is added.
        """
        out: dict[str, float | bool] = {}
        for key, value in asdict(self).items():
            if key == "fov_height_m":
                out["fov_height_mm"] = float(value) * 1000.0
            elif isinstance(value, bool):
                out[key] = value
            else:
                out[key] = float(value)
        out["cuboid_z_min_m"] = float(self.cuboid_z_min_m)
        out["cuboid_z_max_m"] = float(self.cuboid_z_max_m)
        return out

    def lines(self) -> list[tuple[str, str, str, str]]:
        """Rows ``(label, value, unit, seed equation)`` for a CLI table, all strings."""

        def yes(flag: bool) -> str:
            return "yes" if flag else "no"

        return [
            ("Roll angular range φ", f"{self.phi_deg:.3f}", "deg", "input"),
            ("Roll speed ω", f"{self.omega_deg_s:.3f}", "deg/s", "input"),
            ("Vertical FoV V", f"{self.vertical_fov_deg:.3f}", "deg", "eq. 1"),
            ("Vertical resolution R", f"{self.vertical_resolution_deg:.4f}", "deg", "eq. 2 (ω/f)"),
            ("Roll period T", f"{self.roll_period_s:.3f}", "s", "eq. 3"),
            ("FoV height at row H", f"{self.fov_height_m * 1000.0:.2f}", "mm", "eq. 4"),
            ("FoV reaches ground at row", yes(self.fov_reaches_ground), "", "eq. 4 branch"),
            ("Cuboid width w", f"{self.cuboid_width_m:.3f}", "m", "§2.2.2"),
            ("Cuboid height h", f"{self.cuboid_height_m:.3f}", "m", "§2.2.2"),
            ("Static x1", f"{self.static_x1_m:.3f}", "m", "eq. 5"),
            ("Static x2", f"{self.static_x2_m:.3f}", "m", "eq. 6"),
            ("Static length l", f"{self.static_length_m:.3f}", "m", "eq. 7"),
            (f"Moving x1 at {self.speed_m_s:g} m/s", f"{self.moving_x1_m:.3f}", "m", "eq. 8"),
            (f"Moving x2 at {self.speed_m_s:g} m/s", f"{self.moving_x2_m:.3f}", "m", "eq. 9"),
            (f"Moving length l at {self.speed_m_s:g} m/s", f"{self.moving_length_m:.3f}", "m", "eq. 10"),
            (f"Travel per cycle at {self.speed_m_s:g} m/s", f"{self.travel_per_cycle_m:.3f}", "m", "v·T"),
            (f"Range ahead ≥ travel at {self.speed_m_s:g} m/s", yes(self.range_ahead_ok), "", "§2.2.2"),
            (f"Moving x1 at v_max {self.v_max_m_s:g} m/s", f"{self.vmax_x1_m:.3f}", "m", "eq. 8"),
            (f"Moving x2 at v_max {self.v_max_m_s:g} m/s", f"{self.vmax_x2_m:.3f}", "m", "eq. 9"),
            (f"Moving length l at v_max {self.v_max_m_s:g} m/s", f"{self.vmax_length_m:.3f}", "m", "eq. 10"),
            (f"Travel per cycle at v_max {self.v_max_m_s:g} m/s", f"{self.vmax_travel_per_cycle_m:.3f}", "m", "v·T"),
            (f"Range ahead ≥ travel at v_max {self.v_max_m_s:g} m/s", yes(self.vmax_range_ahead_ok), "", "eq. 11"),
            ("Minimum roll speed ω_min", f"{self.min_roll_speed_deg_s:.3f}", "deg/s", "eq. 11"),
            ("ω ≥ ω_min", yes(self.meets_min_roll_speed), "", "eq. 11"),
            ("Fan half-height at |y| = w/2", f"{self.edge_fan_half_height_m:.3f}", "m", "(w/2)·tan(φ/2), not in seed"),
            ("Cuboid height covered at |y| = w/2", yes(self.height_covered_at_edge), "", "not in seed"),
            ("Min |y| covering z = ±h/2", f"{self.min_lateral_for_height_m:.3f}", "m", "(h/2)/tan(φ/2), not in seed"),
            ("Static x2 with corners at ±h/2", f"{self.static_x2_corner_m:.4f}", "m", "eq. 6 with h, not in seed"),
        ]


def plan(
    phi_deg: float = 60.0,
    omega_deg_s: float = 7.5,
    scan_rate_hz: float = 30.0,
    range_m: float = 25.0,
    hfov_deg: float = 270.0,
    mount_height_m: float = 0.489,
    row_distance_m: float = 0.95,
    row_spacing_m: float = 4.0,
    cuboid_height_m: float = 1.2,
    speed_m_s: float = 0.5,
    v_max_m_s: float = 1.0,
) -> RollingPlan:
    """The rolling-lidar design of seed 004 §2.2 (eqs. 1–11) for the given parameters.

    Defaults are the seed's: φ = 60°, ω = 7.5°/s, f = 30 Hz, ρ = 25 m, θ_hfov = 270°,
    d = 0.489 m, D = 0.95 m, row spacing 4 m (cuboid width w = 8 m), cuboid height
    1.2 m, v = 0.5 m/s (the chassis' top speed), v_max = 1 m/s. Raises
    :class:`~pomona.errors.ConfigError` on a bad value.
    """
    phi = _roll_angle("phi_deg", phi_deg)
    omega = _positive("omega_deg_s", omega_deg_s)
    f = _positive("scan_rate_hz", scan_rate_hz)
    rho = _positive("range_m", range_m)
    hfov = _hfov("hfov_deg", hfov_deg)
    d = _non_negative("mount_height_m", mount_height_m)
    big_d = _positive("row_distance_m", row_distance_m)
    spacing = _positive("row_spacing_m", row_spacing_m)
    h = _positive("cuboid_height_m", cuboid_height_m)
    v = _non_negative("speed_m_s", speed_m_s)
    v_max = _non_negative("v_max_m_s", v_max_m_s)
    w = 2.0 * spacing
    if spacing >= rho:
        raise ConfigError(
            f"row_spacing_m ({spacing!r} m, half the cuboid width) must be less than range_m ({rho!r} m)"
        )

    t = roll_period(phi, omega)
    height = fov_height(d, big_d, phi)
    static = inscribed_cuboid(rho, hfov, w)
    moving = inscribed_cuboid(rho, hfov, w, v, t)
    at_vmax = inscribed_cuboid(rho, hfov, w, v_max, t)
    omega_min = min_roll_speed(phi, v_max, rho, w)
    edge_half = fan_half_height(w / 2.0, phi)
    return RollingPlan(
        phi_deg=phi,
        omega_deg_s=omega,
        scan_rate_hz=f,
        range_m=rho,
        hfov_deg=hfov,
        mount_height_m=d,
        row_distance_m=big_d,
        row_spacing_m=spacing,
        cuboid_height_m=h,
        speed_m_s=v,
        v_max_m_s=v_max,
        cuboid_width_m=w,
        vertical_fov_deg=vertical_fov(phi),
        vertical_resolution_deg=vertical_resolution(omega, f),
        roll_period_s=t,
        fov_height_m=height,
        fov_reaches_ground=d <= big_d * math.tan(math.radians(phi) / 2.0),
        static_x1_m=static.x1_m,
        static_x2_m=static.x2_m,
        static_length_m=static.length_m,
        moving_x1_m=moving.x1_m,
        moving_x2_m=moving.x2_m,
        moving_length_m=moving.length_m,
        travel_per_cycle_m=v * t,
        range_ahead_ok=range_ahead_ok(moving.x2_m, v, t),
        vmax_x1_m=at_vmax.x1_m,
        vmax_x2_m=at_vmax.x2_m,
        vmax_length_m=at_vmax.length_m,
        vmax_travel_per_cycle_m=v_max * t,
        vmax_range_ahead_ok=range_ahead_ok(at_vmax.x2_m, v_max, t),
        min_roll_speed_deg_s=omega_min,
        meets_min_roll_speed=omega >= omega_min,
        edge_fan_half_height_m=edge_half,
        height_covered_at_edge=edge_half >= h / 2.0,
        min_lateral_for_height_m=min_lateral_for_height(h, phi),
        static_x2_corner_m=corner_front_x(rho, w, h),
    )
