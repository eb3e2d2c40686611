"""Rolling-lidar design calculator (seed 004 §2.2, eqs. 1–11) against the seed's figures and hand values."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pomona.errors import ConfigError, PomonaError
from pomona.rows.plan import (
    CuboidRange,
    RollingPlan,
    corner_front_x,
    fan_half_height,
    fov_height,
    inscribed_cuboid,
    min_lateral_for_height,
    min_roll_speed,
    plan,
    range_ahead_ok,
    roll_period,
    vertical_fov,
    vertical_resolution,
)

SQRT_609 = 24.677925358506133  # sqrt(25² − 4²)


# --- the seed's own figures -------------------------------------------------


def test_seed_figures_from_defaults():
    p = plan()
    assert p.vertical_fov_deg == 60.0
    assert p.vertical_resolution_deg == pytest.approx(0.25, abs=1e-12)  # §2.2.2: 0.25° at 7.5°/s
    assert p.roll_period_s == pytest.approx(8.0, abs=1e-12)  # §2.4: "one rolling cycle (8 s)"
    assert p.fov_height_m * 1000.0 == pytest.approx(1037.48, abs=0.01)  # §2.2.1
    assert p.min_roll_speed_deg_s == pytest.approx(4.863, abs=0.001)  # §2.2.2
    assert p.meets_min_roll_speed is True
    assert p.cuboid_width_m == 8.0
    assert (p.cuboid_z_min_m, p.cuboid_z_max_m) == (-0.6, 0.6)


def test_default_cuboid_ranges():
    p = plan()
    # static, eqs. 5-7
    assert p.static_x1_m == pytest.approx(-17.678, abs=5e-4)  # 25·sin(−45°)
    assert p.static_x1_m == pytest.approx(-25.0 / math.sqrt(2.0), rel=1e-12)
    assert p.static_x2_m == pytest.approx(24.678, abs=5e-4)
    assert p.static_x2_m == pytest.approx(math.sqrt(609.0), rel=1e-12)
    assert p.static_length_m == pytest.approx(42.3556, abs=1e-4)
    # moving at 0.5 m/s over T = 8 s: x2 drops by 4 m (eqs. 8-10)
    assert p.moving_x1_m == p.static_x1_m
    assert p.moving_x2_m == pytest.approx(SQRT_609 - 4.0, abs=1e-9)
    assert p.moving_length_m == pytest.approx(42.35559488816982 - 4.0, abs=1e-9)
    assert p.travel_per_cycle_m == pytest.approx(4.0)
    # at v_max = 1 m/s: x2 drops by 8 m
    assert p.vmax_x2_m == pytest.approx(16.6779, abs=1e-4)
    assert p.vmax_length_m == pytest.approx(34.3556, abs=1e-4)
    assert p.vmax_travel_per_cycle_m == pytest.approx(8.0)
    assert p.range_ahead_ok is True and p.vmax_range_ahead_ok is True


# --- equations 1-3 ----------------------------------------------------------


def test_vertical_fov_resolution_period():
    assert vertical_fov(45.0) == 45.0
    assert vertical_resolution(7.5, 30.0) == pytest.approx(0.25)  # ω/f, not ω·f (= 225)
    assert vertical_resolution(10.0, 20.0) == pytest.approx(0.5)
    assert roll_period(60.0, 7.5) == pytest.approx(8.0)
    assert roll_period(90.0, 30.0) == pytest.approx(3.0)


# --- equation 4 -------------------------------------------------------------


def test_fov_height_ground_branch():
    # d = 0.489 ≤ 0.95·tan 30° = 0.548483: H = d + D·tan(φ/2)
    assert fov_height(0.489, 0.95, 60.0) == pytest.approx(0.489 + 0.95 / math.sqrt(3.0), abs=1e-12)
    assert fov_height(0.489, 0.95, 60.0) == pytest.approx(1.0374828, abs=1e-7)


def test_fov_height_full_fan_branch():
    # d = 1.0 > 1.0·tan 30° = 0.57735: H = 2·D·tan(φ/2) = 1.154701 m
    assert fov_height(1.0, 1.0, 60.0) == pytest.approx(2.0 / math.sqrt(3.0), abs=1e-12)
    assert fov_height(1.0, 1.0, 60.0) == pytest.approx(1.154701, abs=1e-6)
    # d = 0.6 > 0.95·tan 30°, φ = 60°: 1.096966 m
    assert fov_height(0.6, 0.95, 60.0) == pytest.approx(1.0969655, abs=1e-6)
    # φ = 90°, D = 0.4: D·tan 45° = 0.4 < d = 0.489, so H = 0.8
    assert fov_height(0.489, 0.4, 90.0) == pytest.approx(0.8, abs=1e-12)
    p = plan(mount_height_m=1.0, row_distance_m=1.0)
    assert p.fov_reaches_ground is False
    assert p.to_dict()["fov_height_mm"] == pytest.approx(1154.70, abs=0.01)


def test_fov_height_continuous_at_branch_point():
    big_d = 0.95
    d = big_d * math.tan(math.radians(30.0))  # boundary: both branches give 2·D·tan(φ/2)
    assert fov_height(d, big_d, 60.0) == pytest.approx(2.0 * d, abs=1e-12)
    assert fov_height(d * (1 + 1e-9), big_d, 60.0) == pytest.approx(2.0 * d, abs=1e-8)


# --- equations 5-10 ---------------------------------------------------------


def test_inscribed_cuboid_static_and_moving():
    static = inscribed_cuboid(25.0, 270.0, 8.0)
    assert isinstance(static, CuboidRange)
    assert static.x1_m == pytest.approx(-17.678, abs=5e-4)
    assert static.x2_m == pytest.approx(24.678, abs=5e-4)
    assert static.length_m == pytest.approx(static.x2_m - static.x1_m)
    moving = inscribed_cuboid(25.0, 270.0, 8.0, speed_m_s=0.5, period_s=8.0)
    assert moving.x1_m == static.x1_m
    assert moving.x2_m == pytest.approx(20.678, abs=5e-4)
    assert moving.length_m == pytest.approx(38.356, abs=5e-4)
    # other numbers: ρ = 10, θ = 180° → x1 = 10·sin(−90°) = −10; w = 12 → x2 = 8; v·T = 2·3
    other = inscribed_cuboid(10.0, 180.0, 12.0, speed_m_s=2.0, period_s=3.0)
    assert other.x1_m == pytest.approx(-10.0, abs=1e-12)
    assert other.x2_m == pytest.approx(2.0, abs=1e-12)
    assert other.length_m == pytest.approx(12.0, abs=1e-12)


def test_moving_cuboid_can_collapse():
    # v·T larger than the static x2: reported, not rejected
    c = inscribed_cuboid(10.0, 180.0, 12.0, speed_m_s=5.0, period_s=4.0)
    assert c.x2_m == pytest.approx(-12.0)
    assert c.length_m == pytest.approx(-2.0)
    assert range_ahead_ok(c.x2_m, 5.0, 4.0) is False


def test_range_ahead_ok():
    assert range_ahead_ok(8.0, 1.0, 8.0) is True  # equality passes
    assert range_ahead_ok(7.99, 1.0, 8.0) is False
    assert range_ahead_ok(16.678, 1.0, 8.0) is True


# --- equation 11 ------------------------------------------------------------


def test_min_roll_speed_value():
    assert min_roll_speed(60.0, 1.0, 25.0, 8.0) == pytest.approx(120.0 / math.sqrt(609.0), rel=1e-12)
    assert min_roll_speed(60.0, 1.0, 25.0, 8.0) == pytest.approx(4.863, abs=0.001)
    assert min_roll_speed(60.0, 0.0, 25.0, 8.0) == 0.0
    # ρ = 5, w = 6: sqrt(25 − 9) = 4, ω_min = 2·90·2/4 = 90
    assert min_roll_speed(90.0, 2.0, 5.0, 6.0) == pytest.approx(90.0)


def test_at_min_roll_speed_range_equals_travel():
    omega = min_roll_speed(60.0, 1.0, 25.0, 8.0)
    p = plan(omega_deg_s=omega)
    assert p.vmax_x2_m == pytest.approx(p.vmax_travel_per_cycle_m, rel=1e-12)
    slow = plan(omega_deg_s=omega * 0.99)
    assert slow.meets_min_roll_speed is False and slow.vmax_range_ahead_ok is False
    fast = plan(omega_deg_s=omega * 1.01)
    assert fast.meets_min_roll_speed is True and fast.vmax_range_ahead_ok is True


# --- the cuboid height (not seed equations) ----------------------------------


def test_cuboid_height_checks():
    assert fan_half_height(4.0, 60.0) == pytest.approx(4.0 / math.sqrt(3.0))  # 2.309 m ≥ 0.6 m
    assert min_lateral_for_height(1.2, 60.0) == pytest.approx(0.6 * math.sqrt(3.0))  # 1.039 m
    assert corner_front_x(25.0, 8.0, 1.2) == pytest.approx(math.sqrt(625.0 - 16.0 - 0.36))
    p = plan()
    assert p.height_covered_at_edge is True
    assert p.edge_fan_half_height_m == pytest.approx(2.3094, abs=1e-4)
    assert p.min_lateral_for_height_m == pytest.approx(1.0392, abs=1e-4)
    assert p.static_x2_m - p.static_x2_corner_m == pytest.approx(0.0073, abs=1e-4)
    # a narrow roll does not cover the height at the edge: 4·tan(8°) = 0.562 < 0.6
    narrow = plan(phi_deg=16.0, omega_deg_s=2.0)
    assert narrow.height_covered_at_edge is False
    assert narrow.edge_fan_half_height_m == pytest.approx(0.56216, abs=1e-5)


# --- properties -------------------------------------------------------------

phis = st.floats(min_value=1.0, max_value=179.0)
omegas = st.floats(min_value=0.01, max_value=1000.0)


@settings(max_examples=200, deadline=None)
@given(phi=phis, omega=omegas, factor=st.floats(min_value=1.001, max_value=100.0))
def test_higher_omega_shorter_period_coarser_resolution(phi, omega, factor):
    assert roll_period(phi, omega * factor) < roll_period(phi, omega)
    assert vertical_resolution(omega * factor, 30.0) > vertical_resolution(omega, 30.0)
    assert roll_period(phi, omega) * omega == pytest.approx(phi, rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(
    phi=phis,
    v=st.floats(min_value=0.0, max_value=10.0),
    dv=st.floats(min_value=0.01, max_value=10.0),
    rho=st.floats(min_value=1.0, max_value=200.0),
    frac=st.floats(min_value=0.01, max_value=0.99),
)
def test_min_roll_speed_grows_with_v_max_and_phi(phi, v, dv, rho, frac):
    w = 2.0 * rho * frac
    base = min_roll_speed(phi, v, rho, w)
    assert min_roll_speed(phi, v + dv, rho, w) > base
    assert min_roll_speed(min(phi * 1.01, 179.5), v + dv, rho, w) > base
    assert min_roll_speed(phi, v + dv, rho, w) == pytest.approx(2.0 * phi * (v + dv) / math.sqrt(rho**2 - (w / 2) ** 2))


@settings(max_examples=200, deadline=None)
@given(
    phi=phis,
    omega=omegas,
    v_max=st.floats(min_value=0.01, max_value=5.0),
    rho=st.floats(min_value=5.0, max_value=100.0),
)
def test_eq11_is_the_range_check_at_v_max(phi, omega, v_max, rho):
    p = plan(phi_deg=phi, omega_deg_s=omega, v_max_m_s=v_max, range_m=rho)
    margin = p.vmax_x2_m - p.vmax_travel_per_cycle_m
    if abs(margin) > 1e-9 * max(1.0, p.vmax_travel_per_cycle_m):
        assert p.meets_min_roll_speed == p.vmax_range_ahead_ok


@settings(max_examples=200, deadline=None)
@given(
    d=st.floats(min_value=0.0, max_value=5.0),
    big_d=st.floats(min_value=0.05, max_value=10.0),
    phi=phis,
    dphi=st.floats(min_value=0.1, max_value=10.0),
)
def test_fov_height_bounds_and_monotone_in_phi(d, big_d, phi, dphi):
    half = big_d * math.tan(math.radians(phi) / 2.0)
    h = fov_height(d, big_d, phi)
    assert h <= 2.0 * half * (1 + 1e-12)
    assert h >= min(d, half) + half - 1e-12
    phi2 = min(phi + dphi, 179.9)
    assert fov_height(d, big_d, phi2) >= h - 1e-12


@settings(max_examples=200, deadline=None)
@given(v=st.floats(min_value=0.0, max_value=5.0), dv=st.floats(min_value=0.01, max_value=5.0))
def test_faster_driving_shortens_cuboid(v, dv):
    slow = inscribed_cuboid(25.0, 270.0, 8.0, speed_m_s=v, period_s=8.0)
    fast = inscribed_cuboid(25.0, 270.0, 8.0, speed_m_s=v + dv, period_s=8.0)
    assert fast.x1_m == slow.x1_m
    assert fast.length_m < slow.length_m
    assert slow.length_m - fast.length_m == pytest.approx(dv * 8.0)


# --- output -----------------------------------------------------------------


def test_to_dict_json_ready():
    p = plan()
    d = p.to_dict()
    text = json.dumps(d)
    back = json.loads(text)
    assert back["fov_height_mm"] == pytest.approx(1037.48, abs=0.01)
    assert back["min_roll_speed_deg_s"] == pytest.approx(4.863, abs=0.001)
    assert back["roll_period_s"] == 8.0
    assert back["meets_min_roll_speed"] is True
    assert "fov_height_m" not in d
    for key, value in d.items():
        assert key == key.lower() and " " not in key
        assert type(value) in (float, bool), key
    assert set(d) >= {"static_x1_m", "static_x2_m", "static_length_m", "moving_x2_m", "vmax_x2_m", "cuboid_z_max_m"}


def test_lines_table():
    rows = plan().lines()
    assert all(len(r) == 4 and all(isinstance(c, str) for c in r) for r in rows)
    by_eq = {}
    for label, value, unit, eq in rows:
        by_eq.setdefault(eq, []).append((label, value, unit))
    assert ("FoV height at row H", "1037.48", "mm") in by_eq["eq. 4"]
    assert ("Minimum roll speed ω_min", "4.863", "deg/s") in by_eq["eq. 11"]
    assert ("Roll period T", "8.000", "s") in by_eq["eq. 3"]
    assert ("Vertical resolution R", "0.2500", "deg") in by_eq["eq. 2 (ω/f)"]


def test_plan_is_frozen():
    p = plan()
    assert isinstance(p, RollingPlan)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.phi_deg = 30.0  # type: ignore[misc]


# --- validation -------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"phi_deg": 0.0}, "phi_deg"),
        ({"phi_deg": 180.0}, "phi_deg"),
        ({"phi_deg": -10.0}, "phi_deg"),
        ({"omega_deg_s": 0.0}, "omega_deg_s"),
        ({"omega_deg_s": -1.0}, "omega_deg_s"),
        ({"scan_rate_hz": 0.0}, "scan_rate_hz"),
        ({"range_m": 0.0}, "range_m"),
        ({"range_m": 3.0}, "less than"),  # w/2 = 4 m ≥ ρ
        ({"row_spacing_m": 25.0}, "less than"),
        ({"hfov_deg": 0.0}, "hfov_deg"),
        ({"hfov_deg": 361.0}, "hfov_deg"),
        ({"mount_height_m": -0.1}, "mount_height_m"),
        ({"row_distance_m": 0.0}, "row_distance_m"),
        ({"row_spacing_m": -4.0}, "row_spacing_m"),
        ({"cuboid_height_m": 0.0}, "cuboid_height_m"),
        ({"speed_m_s": -0.5}, "speed_m_s"),
        ({"v_max_m_s": -1.0}, "v_max_m_s"),
        ({"phi_deg": math.nan}, "finite"),
        ({"range_m": math.inf}, "finite"),
        ({"omega_deg_s": "7.5"}, "number"),
        ({"phi_deg": True}, "number"),
        ({"range_m": 4.5, "cuboid_height_m": 5.0}, "corner"),
    ],
)
def test_plan_validation(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        plan(**kwargs)


def test_function_validation():
    with pytest.raises(ConfigError, match="phi_deg"):
        vertical_fov(200.0)
    with pytest.raises(ConfigError, match="scan_rate_hz"):
        vertical_resolution(7.5, 0.0)
    with pytest.raises(ConfigError, match="omega_deg_s"):
        roll_period(60.0, 0.0)
    with pytest.raises(ConfigError, match="row_distance_m"):
        fov_height(0.489, -1.0, 60.0)
    with pytest.raises(ConfigError, match="less than the lidar range"):
        inscribed_cuboid(4.0, 270.0, 8.0)
    with pytest.raises(ConfigError, match="period_s"):
        inscribed_cuboid(25.0, 270.0, 8.0, speed_m_s=1.0, period_s=-1.0)
    with pytest.raises(ConfigError, match="less than the lidar range"):
        min_roll_speed(60.0, 1.0, 4.0, 8.0)
    with pytest.raises(ConfigError, match="lateral_m"):
        fan_half_height(-1.0, 60.0)
    assert issubclass(ConfigError, PomonaError)
