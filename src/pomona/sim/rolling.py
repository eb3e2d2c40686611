"""A rolling 2D lidar (seed 004 §2.1–2.4): the servo's roll angle, its encoder, the assembly error, the wheels.

Seed 004 rolls a Lakibeam1 2D lidar (270°, 0.25°, 25 m, 30 Hz) with a servo about
the robot's forward (x) axis and registers every 2D scan into 3D with the angle the
servo's encoder feeds back. Everything here is a pure function of its arguments.

**Roll angle θ(t)** (:class:`ServoProfile`). ``sweep``: a triangle wave between
``−φ/2`` and ``+φ/2`` at the constant rate ``ω``; the seed's Eqs. (1)–(3) give the
vertical FoV ``V = φ``, the vertical resolution ``R = ω / f`` (``f`` = 30 Hz scan
rate) and the sweep period ``T = φ / ω``; §2.2 picks ``φ = 60°`` and ``ω = 7.5°/s``,
so ``R = 0.25°`` per scan and ``T = 8 s`` per sweep. ``revolve``: continuous rotation
at ``ω`` (the indoor calibration run of §3.1.1: 27.5°/s, a full revolution, whose
two halves 0–180° and 180–360° see the same room). The angle is unwrapped
(revolve: it keeps growing past 2π).

**Encoder** (:func:`encoder_samples`). §2.3: the encoder has its own clock and
reports at 180 Hz. Sample ``k`` is taken at ``t_k = k / rate + phase`` (true time);
it is published with the stamp ``t_k + offset + N(0, jitter²)`` (a constant clock
offset and a Gaussian jitter) and the angle ``res · round(θ(t_k) / res)`` (Table 1:
SM100 servo resolution 0.08°), with no other noise. A pipeline synchronises a beam
with the encoder by the seed's Eq. (14), linear interpolation between the two
samples whose stamps bracket the beam's.

**Geometry** (:func:`beam_points`, :func:`laser_in_mount`). The frame ``O3d``
(``laser_mount``) has its origin on the roll axis at ``lidar.xyz`` in ``base_link``
and axes parallel to ``base_link``. The lidar's own frame ``Ol`` (``laser``) sits in
the rolled servo frame with a small assembly error: rotation ``R_c`` (roll-pitch-yaw
``extrinsic_rpy_deg``, :func:`pomona.geometry.quat_from_euler`) and translation
``t_c`` (``extrinsic_xyz``). A beam of range ``r`` at scan angle ``a`` (LaserScan
convention: ``a = angle_min + i · angle_increment``, direction ``(cos a, sin a, 0)``
in ``laser``) is the point ::

    p_O3d = R_x(θ) · (R_c · r (cos a, sin a, 0)ᵀ + t_c)

the seed's Eqs. (12)–(13) with the calibration the seed does after them (§2.3, ref.
[28]). ``R_x(θ)`` is the right-handed rotation about ``+x`` (θ > 0 turns ``+y``
towards ``+z``). So the laser's pose in ``base_link`` is the translation
``lidar.xyz + R_x(θ) t_c`` and the rotation ``R_x(θ) R_c``.

**Wheels** (:func:`wheel_speeds`). §2.1/§2.4: the four wheel speeds arrive at 50 Hz;
Eqs. (15)–(16) reduce them to a differential drive, ``v_L = (v_L1 + v_L2)/2``,
``v_R = (v_R1 + v_R2)/2``, ``v = (v_L + v_R)/2``, ``ω = (v_R − v_L)/d``. The simulated
wheels turn at the rim speeds ``v ∓ ω d/2`` of the true base motion, divided by the
wheel radius (rad/s), each with its own relative Gaussian noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.geometry import quat_from_euler, quat_to_matrix, rot_x  # noqa: F401 (rot_x re-exported)
from pomona.sim.scenario import RollingConfig

#: ``sensor_msgs/JointState`` name of the servo joint on ``/servo`` and ``/truth/servo``.
SERVO_JOINT = "lidar_roll"
#: ``sensor_msgs/JointState`` names on ``/wheels``, in this order.
WHEEL_NAMES = ("front_left", "rear_left", "front_right", "rear_right")


class ServoProfile:
    """The true roll angle θ(t) of the servo (see the module docstring; seed 004 §2.2 Eqs. 1–3, §3.1.1).

    ``sweep``: the angle is ``−φ/2 + tri(u)`` with the unfolded travel
    ``u(t) = u₀ + ω t`` (degrees) and ``tri(u) = u mod 2φ`` on the way up,
    ``2φ − (u mod 2φ)`` on the way down; it starts at ``start_angle_deg`` (default
    ``−φ/2``) moving ``start_direction`` (``up``: θ increasing). The turning points
    are at ``u = kφ``. ``revolve``: ``θ = θ₀ ± ω t`` (``θ₀`` default 0), unwrapped.
    """

    def __init__(self, cfg: RollingConfig) -> None:
        self.cfg = cfg
        self.mode = cfg.mode
        self.phi = float(np.radians(cfg.phi_deg))
        self.omega = float(np.radians(cfg.omega_deg_s))
        self.sign = 1.0 if cfg.start_direction == "up" else -1.0
        if cfg.start_angle_deg is None:
            th0 = -self.phi / 2 if self.mode == "sweep" else 0.0
        else:
            th0 = float(np.radians(cfg.start_angle_deg))
        self.theta0 = th0
        # sweep: unfolded travel at t = 0 (rad), 0 ≤ u0 < 2φ
        self.u0 = (th0 + self.phi / 2) if self.sign > 0 else (2 * self.phi - (th0 + self.phi / 2))
        self.u0 = float(self.u0 % (2 * self.phi)) if self.mode == "sweep" else 0.0

    @property
    def sweep_period(self) -> float:
        """Seed Eq. (3): ``T = φ / ω`` (s), one sweep from end to end (revolve: half a revolution, ``π / ω``)."""
        return (self.phi if self.mode == "sweep" else np.pi) / self.omega

    def angle(self, t: np.ndarray | float) -> np.ndarray:
        """True roll angle θ (rad) at time(s) ``t`` (s since the start of the run)."""
        t = np.asarray(t, float)
        if self.mode == "revolve":
            return self.theta0 + self.sign * self.omega * t
        u = np.mod(self.u0 + self.omega * t, 2 * self.phi)
        return -self.phi / 2 + np.where(u < self.phi, u, 2 * self.phi - u)

    def rate(self, t: np.ndarray | float) -> np.ndarray:
        """True roll rate dθ/dt (rad/s) at time(s) ``t`` (sweep: ``±ω``, the sign after a turning point)."""
        t = np.asarray(t, float)
        if self.mode == "revolve":
            return np.full(t.shape, self.sign * self.omega)
        u = np.mod(self.u0 + self.omega * t, 2 * self.phi)
        return np.where(u < self.phi, self.omega, -self.omega)

    def sweep_ends(self, duration: float) -> np.ndarray:
        """Times (s) in ``(0, duration]`` at which a sweep ends.

        ``sweep``: the turning points (θ = ±φ/2), the first after ``(φ/2 − θ₀)/ω`` going
        up, then every ``T = φ/ω``. ``revolve``: the end of each half revolution,
        ``t = k · π / ω`` (θ − θ₀ a multiple of 180°).
        """
        if self.mode == "revolve":
            step = np.pi / self.omega
            k = np.arange(1, int(np.floor(duration / step + 1e-9)) + 1)
            return k * step
        k0 = int(np.floor(self.u0 / self.phi + 1e-12)) + 1
        k1 = int(np.floor((self.u0 + self.omega * duration) / self.phi + 1e-9))
        k = np.arange(k0, k1 + 1)
        return (k * self.phi - self.u0) / self.omega


@dataclass(frozen=True)
class EncoderSamples:
    """The encoder's samples over a run (index-aligned arrays).

    ``true_time`` (s): when each sample was taken; ``stamp`` (s): its published
    stamp, ``true_time + offset + jitter``; ``true_angle`` / ``measured_angle`` (rad):
    θ at ``true_time`` and its quantised reading; ``true_rate`` (rad/s): dθ/dt then.
    """

    true_time: np.ndarray
    stamp: np.ndarray
    true_angle: np.ndarray
    measured_angle: np.ndarray
    true_rate: np.ndarray


def quantise(angle: np.ndarray, resolution: float) -> np.ndarray:
    """The reading of an encoder of ``resolution`` (rad): the nearest multiple; ``resolution`` 0: unchanged."""
    angle = np.asarray(angle, float)
    if resolution <= 0:
        return angle.copy()
    return np.round(angle / resolution) * resolution


def encoder_samples(cfg: RollingConfig, servo: ServoProfile, duration: float, rng: np.random.Generator) -> EncoderSamples:
    """The encoder of seed 004 §2.3 over ``[0, duration]`` s (module docstring: clock, offset, jitter, Table 1 resolution).

    Samples at ``t_k = k / encoder_rate_hz + encoder_phase_s``; the jitter is one
    draw per sample from ``rng`` in sample order. Only samples whose true time and
    stamp both fall in ``[0, duration]`` are kept, so ``/servo`` and ``/truth/servo``
    hold the same samples, pairwise.
    """
    rate = float(cfg.encoder_rate_hz)
    n = int(np.floor((duration - cfg.encoder_phase_s) * rate + 1e-9)) + 1
    t = np.arange(max(n, 0)) / rate + cfg.encoder_phase_s
    jitter = rng.normal(0.0, cfg.encoder_jitter_s, t.size) if cfg.encoder_jitter_s > 0 else np.zeros(t.size)
    stamp = t + cfg.encoder_offset_s + jitter
    keep = (t >= 0) & (t <= duration + 1e-12) & (stamp >= 0) & (stamp <= duration + 1e-12)
    t, stamp = t[keep], stamp[keep]
    theta = servo.angle(t)
    return EncoderSamples(true_time=t, stamp=stamp, true_angle=theta,
                          measured_angle=quantise(theta, float(np.radians(cfg.encoder_resolution_deg))),
                          true_rate=servo.rate(t))


def extrinsics(cfg: RollingConfig) -> tuple[np.ndarray, np.ndarray]:
    """The assembly error ``(R_c (3, 3), t_c (3,))``: the ``laser`` frame in the rolled servo frame."""
    r, p, y = np.radians(cfg.extrinsic_rpy_deg)
    return quat_to_matrix(quat_from_euler(r, p, y)), np.asarray(cfg.extrinsic_xyz, float)


def laser_in_mount(theta: np.ndarray, r_c: np.ndarray, t_c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose(s) of ``laser`` in ``laser_mount`` (O3d) at roll angle(s) ``theta`` (rad).

    Translation ``R_x(θ) t_c`` ``(N, 3)`` and rotation ``R_x(θ) R_c`` ``(N, 3, 3)``.
    """
    rx = rot_x(np.atleast_1d(np.asarray(theta, float)))
    return rx @ np.asarray(t_c, float), rx @ np.asarray(r_c, float)


def beam_points(ranges: np.ndarray, angles: np.ndarray, theta: np.ndarray, r_c: np.ndarray | None = None,
                t_c: np.ndarray | None = None) -> np.ndarray:
    """Points ``(N, 3)`` in ``laser_mount`` (O3d): ``R_x(θ) (R_c r (cos a, sin a, 0)ᵀ + t_c)``.

    ``ranges``, ``angles`` (rad) and ``theta`` (rad, one roll angle per beam, or one
    for all) broadcast; the defaults of ``r_c``/``t_c`` are the ideal assembly of the
    seed's Eq. (13) (``R_c = I``, ``t_c = 0``). The simulator keeps its own copy of the
    formula on purpose (it must not import the pipeline it tests);
    ``tests/rows/test_stages.py`` checks the two agree.
    """
    r_c = np.eye(3) if r_c is None else np.asarray(r_c, float)
    t_c = np.zeros(3) if t_c is None else np.asarray(t_c, float)
    r = np.asarray(ranges, float)
    a = np.asarray(angles, float)
    r, a = np.broadcast_arrays(r, a)
    d = np.stack((r * np.cos(a), r * np.sin(a), np.zeros_like(r)), -1).reshape(-1, 3)
    q = d @ r_c.T + t_c
    th = np.broadcast_to(np.asarray(theta, float), r.shape).reshape(-1)
    c, s = np.cos(th), np.sin(th)
    return np.column_stack((q[:, 0], c * q[:, 1] - s * q[:, 2], s * q[:, 1] + c * q[:, 2]))


def wheel_speeds(v: float, w: float, track_width: float, wheel_radius: float,
                 rel_noise: np.ndarray | None = None) -> np.ndarray:
    """Angular speeds (rad/s) of the wheels :data:`WHEEL_NAMES` for the base motion ``(v m/s, ω rad/s)``.

    Left rims turn at ``v − ω d/2``, right rims at ``v + ω d/2`` (``d`` = track width,
    seed 004 Eqs. 15–16); each speed is the rim speed / ``wheel_radius`` times
    ``1 + rel_noise[i]`` (one relative error per wheel, default none).
    """
    left, right = v - w * track_width / 2, v + w * track_width / 2
    rim = np.array([left, left, right, right], float)
    if rel_noise is not None:
        rim = rim * (1.0 + np.asarray(rel_noise, float))
    return rim / wheel_radius


def base_motion_from_wheels(speeds: np.ndarray, track_width: float, wheel_radius: float) -> tuple[float, float]:
    """Seed 004 Eqs. (15)–(16): ``(v, ω)`` from the four wheel speeds (rad/s, :data:`WHEEL_NAMES` order).

    The simulator's own inverse of its wheel model, for its tests; the pipeline's is
    :func:`pomona.rows.odometry.body_velocity`.
    """
    rim = np.asarray(speeds, float) * wheel_radius
    vl, vr = (rim[0] + rim[1]) / 2, (rim[2] + rim[3]) / 2
    return float((vl + vr) / 2), float((vr - vl) / track_width)
