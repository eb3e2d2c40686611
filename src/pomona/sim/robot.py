"""The simulated differential-drive base: kinematics with limits and latency, drivers, odometry, IMU.

State is explicit (:class:`DiffDrive`); :meth:`DiffDrive.step` integrates one time
step with the command delayed by ``command_latency`` and limited in speed,
acceleration and yaw rate. Wheel odometry integrates noisy wheel speeds
(``v = (v_r + v_l)/2``, ``ω = (v_r − v_l)/W``), so it drifts like a real one.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from pomona.sim.scenario import NoiseConfig, RobotConfig


@dataclass
class BaseState:
    """Planar state of the base: pose and body velocities."""

    x: float
    y: float
    yaw: float
    v: float = 0.0
    w: float = 0.0


def _integrate(x: float, y: float, yaw: float, v: float, w: float, dt: float) -> tuple[float, float, float]:
    """Exact unicycle integration over ``dt`` (arc of constant v, ω)."""
    if abs(w) < 1e-9:
        return x + v * dt * np.cos(yaw), y + v * dt * np.sin(yaw), yaw
    r = v / w
    yaw2 = yaw + w * dt
    return x + r * (np.sin(yaw2) - np.sin(yaw)), y - r * (np.cos(yaw2) - np.cos(yaw)), yaw2


class DiffDrive:
    """Differential-drive kinematics with speed, acceleration and yaw-rate limits and command latency."""

    def __init__(self, cfg: RobotConfig, dt: float) -> None:
        self.cfg = cfg
        self.dt = dt
        x, y, yaw_deg = cfg.start
        self.state = BaseState(float(x), float(y), float(np.radians(yaw_deg)))
        delay = max(0, int(round(cfg.command_latency / dt)))
        self._queue: deque[tuple[float, float]] = deque([(0.0, 0.0)] * delay)

    def step(self, v_cmd: float, w_cmd: float) -> BaseState:
        """Advance one step under the command ``(v, ω)`` (applied after the latency)."""
        cfg, st, dt = self.cfg, self.state, self.dt
        self._queue.append((float(v_cmd), float(w_cmd)))
        v_des, w_des = self._queue.popleft()
        v_des = float(np.clip(v_des, -cfg.max_speed, cfg.max_speed))
        w_des = float(np.clip(w_des, -cfg.max_yaw_rate, cfg.max_yaw_rate))
        decel = cfg.max_accel if cfg.max_decel is None else cfg.max_decel
        # braking: the speed's magnitude falls by up to max_decel, rises by up to max_accel
        up = (v_des - st.v) * np.sign(st.v or v_des) > 0
        dv = np.clip(v_des - st.v, -(cfg.max_accel if up else decel) * dt, (cfg.max_accel if up else decel) * dt)
        dw = np.clip(w_des - st.w, -4 * cfg.max_accel * dt, 4 * cfg.max_accel * dt)
        v, w = st.v + float(dv), st.w + float(dw)
        x, y, yaw = _integrate(st.x, st.y, st.yaw, v, w, dt)
        self.state = BaseState(float(x), float(y), float(yaw), v, w)
        return self.state


def steer_to(state: BaseState, target: np.ndarray, speed: float, gain: float = 2.0) -> tuple[float, float]:
    """A simple driver: speed ``speed`` and a yaw rate proportional to the bearing of ``target``."""
    dx, dy = target[0] - state.x, target[1] - state.y
    bearing = np.arctan2(dy, dx) - state.yaw
    bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
    v = speed * max(0.0, np.cos(bearing))
    return float(v), float(gain * bearing)


class PathDriver:
    """Drive along waypoints at constant speed, looking ``lookahead`` metres ahead; stop at the end."""

    def __init__(self, path: list[tuple[float, float]], speed: float, lookahead: float = 1.0, decel: float = 0.5) -> None:
        self.path = np.asarray(path, float).reshape(-1, 2)
        self.decel = decel
        self.speed = speed
        self.lookahead = lookahead
        self._i = 0

    def command(self, state: BaseState) -> tuple[float, float]:
        """The ``(v, ω)`` command for the current state."""
        pos = np.array([state.x, state.y])
        while self._i < len(self.path) - 1 and np.linalg.norm(self.path[self._i] - pos) < self.lookahead:
            self._i += 1
        target = self.path[self._i]
        remaining = float(np.linalg.norm(target - pos))
        if self._i == len(self.path) - 1:
            if remaining < 0.1:
                return 0.0, 0.0
            # brake for the last waypoint: v ≤ √(2·a·d) with a = decel
            return steer_to(state, target, min(self.speed, float(np.sqrt(2 * self.decel * remaining))))
        return steer_to(state, target, self.speed)


class CommandDriver:
    """Timed velocity commands ``(t, v, ω)``: each holds from its time until the next one (0 before the first)."""

    def __init__(self, commands: list[tuple[float, float, float]]) -> None:
        cmds = sorted((float(t), float(v), float(w)) for t, v, w in commands)
        self.times = np.array([c[0] for c in cmds])
        self.values = [(c[1], c[2]) for c in cmds]

    def command(self, t: float) -> tuple[float, float]:
        """The command in force at time ``t``."""
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        return self.values[i] if i >= 0 else (0.0, 0.0)


class FollowDriver:
    """Scenario driver (not perception): keep ``distance`` behind a walker whose true state it knows.

    Speed is the walker's speed along the line of sight plus ``gain`` × the distance error.
    """

    def __init__(self, distance: float, max_speed: float, gain: float = 1.5) -> None:
        self.distance = distance
        self.max_speed = max_speed
        self.gain = gain

    def command(self, state: BaseState, target: np.ndarray | None, target_vel: np.ndarray | None = None) -> tuple[float, float]:
        """The ``(v, ω)`` command to hold ``distance`` to the target ahead (stop when it is gone)."""
        if target is None:
            return 0.0, 0.0
        los = np.array([target[0] - state.x, target[1] - state.y])
        rng = float(np.hypot(*los))
        radial = float(np.dot(target_vel, los) / rng) if target_vel is not None and rng > 1e-6 else 0.0
        speed = float(np.clip(radial + self.gain * (rng - self.distance), 0.0, self.max_speed))
        return steer_to(state, target, speed)


class WheelOdometry:
    """Dead reckoning from noisy wheel speeds; pose in the ``odom`` frame starting at the origin."""

    def __init__(self, noise: NoiseConfig, track_width: float, rng: np.random.Generator) -> None:
        self.noise = noise
        self.track = track_width
        self.rng = rng
        # a common scale error (tyre wear, load) and a small left/right difference, which turns the base
        common = rng.normal(0.0, noise.wheel_scale_error)
        diff = rng.normal(0.0, noise.wheel_diff_error)
        self.scale = 1.0 + common + np.array([-diff / 2, diff / 2])
        self.x = self.y = self.yaw = 0.0
        self.v = self.w = 0.0

    def update(self, v: float, w: float, dt: float) -> tuple[float, float, float, float, float]:
        """Integrate one step of true body speeds ``(v, ω)``; returns ``(x, y, yaw, v_meas, ω_meas)``."""
        vl, vr = v - w * self.track / 2, v + w * self.track / 2
        n = self.noise.wheel_speed_std
        vl = vl * self.scale[0] * (1 + self.rng.normal(0, n))
        vr = vr * self.scale[1] * (1 + self.rng.normal(0, n))
        vm = (vl + vr) / 2
        wm = (vr - vl) / self.track + self.rng.normal(0, self.noise.yaw_rate_std)
        self.x, self.y, self.yaw = _integrate(self.x, self.y, self.yaw, vm, wm, dt)
        self.v, self.w = vm, wm
        return self.x, self.y, self.yaw, vm, wm


class ImuModel:
    """Gyro with bias and white noise, accelerometer measuring specific force, noisy orientation."""

    def __init__(self, noise: NoiseConfig, rng: np.random.Generator) -> None:
        self.noise = noise
        self.rng = rng
        self.bias = rng.normal(0.0, noise.gyro_bias, size=3)

    def measure(self, rot_world_body: np.ndarray, omega_body: np.ndarray, accel_world: np.ndarray,
                rngs: tuple[np.random.Generator, np.random.Generator, np.random.Generator] | None = None,
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Samples for ``N`` instants: true rotations ``(N, 3, 3)``, body rates and world accelerations ``(N, 3)``.

        Returns ``(orientation quaternions (N, 4) x-y-z-w, gyro (N, 3), accel (N, 3))``;
        the accelerometer measures specific force ``Rᵀ(a + g ẑ)`` in the body frame.
        ``rngs`` gives separate (gyro, accel, orientation) noise streams, so samples
        drawn in pieces equal samples drawn at once; by default all use ``self.rng``.
        """
        from scipy.spatial.transform import Rotation

        g_rng, a_rng, o_rng = rngs if rngs is not None else (self.rng,) * 3
        n = len(rot_world_body)
        gyro = omega_body + self.bias + g_rng.normal(0, self.noise.gyro_std, (n, 3))
        specific = np.einsum("nji,nj->ni", rot_world_body, accel_world + np.array([0.0, 0.0, 9.80665]))
        acc = specific + a_rng.normal(0, self.noise.accel_std, (n, 3))
        err = Rotation.from_rotvec(o_rng.normal(0, self.noise.orientation_std, (n, 3)))
        quat = (Rotation.from_matrix(rot_world_body) * err).as_quat()
        return np.where(quat[:, 3:4] < 0, -quat, quat), gyro, acc
