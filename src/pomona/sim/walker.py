"""Walkers: an elliptic torso, a pelvis, a head, two swinging legs and two arms, on a scripted path.

Body sizes are drawn from adult ranges; the torso is an ellipsoid whose horizontal
semi-axes are the person's half shoulder width and half chest depth, which is
what a torso-height lidar (seed 000, 1.1 m) sees. Paths are waypoints walked at a
constant speed (seed 001: 0.6–1.5 m/s) with optional pauses, loops, entries and exits.

Clothing (:class:`Clothing`) colours the rendered body only: the shirt the torso
and arms, the trousers the pelvis and legs, skin the head. It is drawn from its
own random stream per walker (:func:`clothing_rng`), so it changes no body,
lidar or motion draw; the lidar reflectivity stays that of :class:`Body`.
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


Colour = tuple[float, float, float]

#: Work-clothes shirt colours (RGB 0–1): plain cottons, denim, a check shirt's mean, hi-vis (seed 001 Fig. 15f).
SHIRTS: dict[str, Colour] = {
    "navy": (0.12, 0.16, 0.32), "royal_blue": (0.15, 0.30, 0.65), "sky_blue": (0.45, 0.62, 0.80),
    "khaki": (0.62, 0.56, 0.40), "olive": (0.36, 0.38, 0.20), "forest_green": (0.13, 0.33, 0.18),
    "grey": (0.50, 0.50, 0.50), "charcoal": (0.22, 0.22, 0.24), "white": (0.86, 0.86, 0.84),
    "red": (0.70, 0.13, 0.12), "maroon": (0.42, 0.10, 0.14), "hi_vis_orange": (0.95, 0.45, 0.08),
    "hi_vis_yellow": (0.85, 0.90, 0.15), "brown": (0.42, 0.28, 0.16), "black": (0.08, 0.08, 0.09),
    "denim": (0.30, 0.40, 0.58),
}
#: Work trousers (RGB 0–1).
TROUSERS: dict[str, Colour] = {
    "denim": (0.20, 0.27, 0.42), "dark_denim": (0.12, 0.15, 0.25), "black": (0.07, 0.07, 0.08),
    "charcoal": (0.22, 0.22, 0.24), "khaki": (0.58, 0.52, 0.38), "olive": (0.33, 0.35, 0.22),
    "brown": (0.35, 0.25, 0.16), "navy": (0.12, 0.14, 0.26), "grey": (0.42, 0.42, 0.42),
}
#: Skin tones (RGB 0–1) for the head.
SKINS: tuple[Colour, ...] = ((0.93, 0.78, 0.65), (0.87, 0.68, 0.52), (0.76, 0.57, 0.42), (0.60, 0.43, 0.30),
                             (0.45, 0.31, 0.22), (0.32, 0.22, 0.16))
CLOTHING_STREAM = 0xC10  # spawn-key word of the clothing streams


@dataclass(frozen=True)
class Clothing:
    """Rendered colours (RGB 0–1) of one walker: shirt (torso, arms), trousers (pelvis, legs), skin (head)."""

    shirt: Colour
    trousers: Colour
    skin: Colour


def clothing_rng(world_rng: np.random.Generator, index: int) -> np.random.Generator:
    """Walker ``index``'s clothing stream: the world seed's entropy with spawn key ``(…, 0xC10, index)``.

    Reads the world generator's :class:`numpy.random.SeedSequence` without drawing
    from it, so clothing leaves every other draw of a run bit-identical.
    """
    ss = world_rng.bit_generator.seed_seq
    return np.random.default_rng(np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, CLOTHING_STREAM, int(index))))


def _vary(rng: np.random.Generator, colour, amount: float) -> Colour:
    """``colour`` moved by up to ``amount`` per channel (uniform), clipped to 0–1."""
    c = np.clip(np.asarray(colour, float) + rng.uniform(-amount, amount, 3), 0.0, 1.0)
    return (float(c[0]), float(c[1]), float(c[2]))


def sample_clothing(rng: np.random.Generator) -> Clothing:
    """Draw an outfit: a palette shirt and trousers and a skin tone, each varied by up to ±0.05 per channel."""
    shirt = list(SHIRTS.values())[int(rng.integers(len(SHIRTS)))]
    trousers = list(TROUSERS.values())[int(rng.integers(len(TROUSERS)))]
    skin = SKINS[int(rng.integers(len(SKINS)))]
    return Clothing(_vary(rng, shirt, 0.05), _vary(rng, trousers, 0.05), _vary(rng, skin, 0.03))


def resolve_clothing(cfgs: list[WalkerConfig], rngs: list[np.random.Generator]) -> list[Clothing]:
    """Each walker's clothing: its own draw, or a copy of another walker's (``clothes_like``, ``body_like``).

    ``rngs[i]`` is walker ``i``'s clothing stream (:func:`clothing_rng`); every
    walker draws an outfit from it, then a copy's jitter. A copy is the referenced
    walker's resolved clothing with each channel moved by up to ``clothes_jitter``
    (seed 001 §3.2.4: visually similar outfits are similar, not identical);
    ``body_like`` also copies the skin, ``clothes_like`` keeps the walker's own.
    An explicit ``shirt`` / ``trousers`` wins over a drawn or copied colour. An
    unknown id or a cycle is a :class:`pomona.errors.ConfigError`.
    """
    from pomona.errors import ConfigError

    index = {int(c.id): i for i, c in enumerate(cfgs) if c.id is not None}
    drawn = [sample_clothing(r) for r in rngs]
    out: list[Clothing | None] = [None] * len(cfgs)

    def resolve(i: int, stack: tuple[int, ...]) -> Clothing:
        if out[i] is not None:
            return out[i]
        c = cfgs[i]
        clothing = drawn[i]
        ref = c.body_like if c.body_like is not None else c.clothes_like
        if ref is not None:
            key = "body_like" if c.body_like is not None else "clothes_like"
            if int(ref) not in index:
                raise ConfigError(f"walker {c.id}: {key} {ref} names no walker")
            j = index[int(ref)]
            if j in stack:
                raise ConfigError(f"walker {c.id}: {key} refers back to itself")
            src = resolve(j, (*stack, i))
            rng = rngs[i]
            clothing = Clothing(_vary(rng, src.shirt, c.clothes_jitter), _vary(rng, src.trousers, c.clothes_jitter),
                                src.skin if c.body_like is not None else drawn[i].skin)
        if c.shirt is not None or c.trousers is not None:
            clothing = Clothing(tuple(c.shirt) if c.shirt is not None else clothing.shirt,
                                tuple(c.trousers) if c.trousers is not None else clothing.trousers, clothing.skin)
        out[i] = clothing
        return clothing

    return [resolve(i, (i,)) for i in range(len(cfgs))]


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
        """Facing direction (rad): the smoothed direction of travel, kept through pauses (or ``yaw_deg`` when still)."""
        t = np.atleast_1d(np.asarray(t, float))
        d = self.position(t + window) - self.position(t - window)
        moving = np.hypot(d[..., 0], d[..., 1]) > 1e-3
        # fall back to the last segment walked (or the first one) when standing still
        seg = np.diff(self.knots_p, axis=0)
        seg_len = np.hypot(seg[:, 0], seg[:, 1])
        stand = getattr(self.cfg, "yaw_deg", None)  # facing while standing still, if given
        if not np.any(seg_len > 0):
            return np.full(t.shape, np.radians(stand) if stand is not None else 0.0)
        if stand is not None:
            return np.where(moving, np.arctan2(d[..., 1], d[..., 0]), np.radians(stand))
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
