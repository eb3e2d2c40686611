"""Walkers: an elliptic torso, a pelvis, a head, two swinging legs and two arms, on a scripted path.

Body sizes are drawn from adult ranges; the torso is an ellipsoid whose horizontal
semi-axes are the person's half shoulder width and half chest depth, which is
what a torso-height lidar (seed 000, 1.1 m) sees. Paths are waypoints walked at a
constant speed (seed 001: 0.6–1.5 m/s) with optional pauses, loops, entries and exits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.sim.scenario import WalkerConfig

HIDDEN_Z = -100.0  # walkers not present are parked far below the ground


@dataclass(frozen=True)
class Body:
    """Body dimensions (m) of one walker; ``height`` scales every vertical position."""

    height: float
    torso_half_width: float
    torso_half_depth: float
    pelvis_half_width: float
    leg_radius: float
    arm_radius: float
    reflectivity: float

    @property
    def s(self) -> float:
        """Vertical scale relative to a 1.75 m reference adult."""
        return self.height / 1.75

    # vertical layout (centre z, half height) of the reference adult, scaled
    @property
    def torso_z(self) -> tuple[float, float]:
        """Torso ellipsoid centre height and half height."""
        return 1.24 * self.s, 0.27 * self.s

    @property
    def pelvis_z(self) -> tuple[float, float]:
        """Pelvis ellipsoid centre height and half height."""
        return 0.88 * self.s, 0.19 * self.s

    @property
    def hip_z(self) -> float:
        """Height of the hip joints (top of the legs)."""
        return 0.90 * self.s

    @property
    def shoulder_z(self) -> float:
        """Height of the shoulder joints (top of the arms)."""
        return 1.44 * self.s


def sample_body(rng: np.random.Generator, reflectivity: float | None = None) -> Body:
    """Draw an adult body: height 1.55–1.90 m, shoulders 0.32–0.46 m, chest depth 0.18–0.28 m."""
    height = float(rng.uniform(1.55, 1.90))
    hw = float(rng.uniform(0.16, 0.23))
    return Body(
        height=height,
        torso_half_width=hw,
        torso_half_depth=float(rng.uniform(0.09, 0.14)),
        pelvis_half_width=float(min(hw, rng.uniform(0.15, 0.19))),
        leg_radius=float(rng.uniform(0.055, 0.075)),
        arm_radius=float(rng.uniform(0.035, 0.05)),
        reflectivity=float(reflectivity if reflectivity is not None else rng.uniform(0.08, 0.7)),
    )


def resolve_bodies(cfgs: list[WalkerConfig], drawn: list[Body]) -> list[Body]:
    """Each walker's body: its own draw, or for a look-alike (``body_like``) exactly that walker's body.

    Seed 001 §3.2.4: distractors in visually similar clothing. ``drawn[i]`` is
    walker ``i``'s own draw (every walker draws one, so a look-alike changes no
    other walker's body). Chains (a look-alike of a look-alike) resolve to the
    original; an unknown id or a cycle is a :class:`pomona.errors.ConfigError`.
    """
    from pomona.errors import ConfigError

    index = {int(c.id): i for i, c in enumerate(cfgs) if c.id is not None}
    out = []
    for i, c in enumerate(cfgs):
        seen = {i}
        j = i
        while cfgs[j].body_like is not None:
            ref = int(cfgs[j].body_like)
            if ref not in index:
                raise ConfigError(f"walker {cfgs[j].id}: body_like {ref} names no walker")
            j = index[ref]
            if j in seen:
                raise ConfigError(f"walker {c.id}: body_like refers back to itself")
            seen.add(j)
        out.append(drawn[j])
    return out


class WalkerScript:
    """Position, heading and gait phase of one walker as functions of time (vectorised).

    The path is a polyline walked at ``speed``; ``pauses[i]`` waits at waypoint ``i``.
    """

    def __init__(self, cfg: WalkerConfig, stride: float = 1.4) -> None:
        self.cfg = cfg
        self.stride = stride
        pts = np.asarray(cfg.path, dtype=float).reshape(-1, 2)
        if cfg.loop and len(pts) > 1:
            pts = np.vstack([pts, pts[:1]])
        knots_t, knots_p, knots_d = [0.0], [pts[0]], [0.0]
        t, dist = 0.0, 0.0
        for i in range(len(pts)):
            pause = cfg.pauses.get(i, 0.0)
            if pause > 0:
                t += pause
                knots_t.append(t), knots_p.append(pts[i]), knots_d.append(dist)
            if i + 1 < len(pts):
                seg = float(np.linalg.norm(pts[i + 1] - pts[i]))
                dt = seg / cfg.speed if cfg.speed > 0 else 0.0
                if seg > 0 and dt > 0:
                    t += dt
                    dist += seg
                    knots_t.append(t), knots_p.append(pts[i + 1]), knots_d.append(dist)
        self.knots_t = np.asarray(knots_t)
        self.knots_p = np.asarray(knots_p)
        self.knots_d = np.asarray(knots_d)
        self.period = float(self.knots_t[-1])

    def _local_time(self, t: np.ndarray) -> np.ndarray:
        lt = t - self.cfg.start_time
        if self.cfg.loop and self.period > 0:
            lt = np.where(lt > 0, np.mod(lt, self.period), lt)
        return np.clip(lt, 0.0, self.period)

    def present(self, t) -> np.ndarray:
        """Whether the walker is in the world at time(s) ``t``."""
        t = np.asarray(t, float)
        before = t < self.cfg.start_time
        after = (t > self.cfg.start_time + self.period) & (not self.cfg.loop)
        out = np.ones(t.shape, bool)
        if not self.cfg.appear:
            out &= ~before
        if self.cfg.leave:
            out &= ~after
        return out

    def position(self, t) -> np.ndarray:
        """``(x, y)`` at time(s) ``t`` (shape ``t.shape + (2,)``)."""
        lt = self._local_time(np.asarray(t, float))
        if self.knots_t.size == 1:
            return np.broadcast_to(self.knots_p[0], lt.shape + (2,)).copy()
        x = np.interp(lt, self.knots_t, self.knots_p[:, 0])
        y = np.interp(lt, self.knots_t, self.knots_p[:, 1])
        return np.stack((x, y), axis=-1)

    def distance(self, t) -> np.ndarray:
        """Distance walked up to time(s) ``t`` (m), which drives the gait phase."""
        t = np.asarray(t, float)
        lt = self._local_time(t)
        d = np.interp(lt, self.knots_t, self.knots_d)
        if self.cfg.loop and self.period > 0:
            laps = np.floor(np.maximum(t - self.cfg.start_time, 0) / self.period)
            d = d + laps * self.knots_d[-1]
        return d

    def velocity(self, t, h: float = 0.05) -> np.ndarray:
        """Central-difference velocity ``(vx, vy)`` (m/s)."""
        t = np.asarray(t, float)
        return (self.position(t + h) - self.position(t - h)) / (2 * h)

    def heading(self, t, window: float = 0.35) -> np.ndarray:
        """Facing direction (rad): the smoothed direction of travel; kept through pauses."""
        t = np.atleast_1d(np.asarray(t, float))
        d = self.position(t + window) - self.position(t - window)
        moving = np.hypot(d[..., 0], d[..., 1]) > 1e-3
        # fall back to the last segment walked (or the first one) when standing still
        seg = np.diff(self.knots_p, axis=0)
        seg_len = np.hypot(seg[:, 0], seg[:, 1])
        if not np.any(seg_len > 0):
            return np.zeros(t.shape)
        seg_heading = np.arctan2(seg[:, 1], seg[:, 0])
        idx = np.clip(np.searchsorted(self.knots_t, self._local_time(t), side="right") - 1, 0, len(seg) - 1)
        valid = np.flatnonzero(seg_len > 0)
        pos = np.searchsorted(valid, idx, side="right") - 1
        last = valid[np.clip(pos, 0, len(valid) - 1)]
        return np.where(moving, np.arctan2(d[..., 1], d[..., 0]), seg_heading[last])

    def gait(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Gait phase (rad) and swing amplitude factor in ``[0, 1]`` (0 when standing)."""
        t = np.asarray(t, float)
        phase = 2 * np.pi * self.distance(t) / self.stride
        speed = np.hypot(*np.moveaxis(self.velocity(t, 0.15), -1, 0))
        return phase, np.clip(speed / 1.2, 0.0, 1.0)


def limb_angles(phase: np.ndarray, amp: np.ndarray) -> dict[str, np.ndarray]:
    """Swing angles (rad, about the body's lateral axis, positive = forward) of the four limbs."""
    leg = 0.42 * amp * np.sin(phase)
    arm = 0.30 * amp * np.sin(phase)
    return {"leg_l": leg, "leg_r": -leg, "arm_l": -arm, "arm_r": arm}
