"""Moving obstacles: crates and boxes pushed across the robot's way (seed 001 §3.2.4).

Seed 001 §3.2.4 has obstacles appear in front of the following robot eight
times, and §2.2.2 names fruit crates among the obstacles of an orchard. A mover
is a clutter object (sizes of :data:`pomona.sim.clutter.CLUTTER_KINDS`) on a
*mocap* body, moved along waypoints by a :class:`pomona.sim.walker.WalkerScript`
(speed, pauses, start time, appearing and leaving work as for walkers). Its beams
carry the class :data:`pomona.sim.labels.CLUTTER` and the object id
``MOVER_ID_BASE + index``. Movers draw no random numbers, so adding them changes
no other part of a run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.sim.clutter import CLUTTER_KINDS
from pomona.sim.scenario import MoverConfig, WalkerConfig
from pomona.sim.walker import HIDDEN_Z, WalkerScript

# object ids: trees 0…, posts and wires 1000…, clutter 2000…, walls 3000…, netting 4000, movers 5000…
MOVER_ID_BASE = 5000


@dataclass
class MoverModel:
    """One mover in the model: its id, kind, script, shape and the mocap id of its body.

    ``half`` is the box's half sizes, or ``(radius, radius, half height)`` of a
    cylinder; the object stands ``bottom`` above the ground.
    """

    id: int
    kind: str
    script: WalkerScript
    shape: str  # "box" | "cylinder"
    half: tuple[float, float, float]
    bottom: float
    reflectivity: float
    yaw: float | None  # fixed yaw (rad); None: the direction of travel
    mocap: int = -1

    def heading(self, t) -> np.ndarray:
        """Yaw (rad) at time(s) ``t``: fixed, or the smoothed direction of travel (kept through pauses)."""
        t = np.atleast_1d(np.asarray(t, float))
        if self.yaw is not None:
            return np.full(t.shape, self.yaw)
        return self.script.heading(t)


def mover_script(cfg: MoverConfig) -> WalkerScript:
    """The kinematics of a mover: a :class:`WalkerScript` of the same path, speed, pauses and presence."""
    return WalkerScript(WalkerConfig(path=cfg.path, speed=cfg.speed, start_time=cfg.start_time, pauses=cfg.pauses,
                                     loop=cfg.loop, appear=cfg.appear, leave=cfg.leave))


def mover_models(movers: list[MoverConfig]) -> list[MoverModel]:
    """The movers of a scenario, ids ``MOVER_ID_BASE + i`` in list order."""
    out = []
    for i, cfg in enumerate(movers):
        shape, size, bottom, refl = CLUTTER_KINDS[cfg.kind]
        sx, sy, sz = cfg.size or size
        half = (sx / 2, sy / 2, sz / 2) if shape == "box" else (sx / 2, sx / 2, sz / 2)
        out.append(MoverModel(id=MOVER_ID_BASE + i, kind=cfg.kind, script=mover_script(cfg), shape=shape, half=half,
                              bottom=bottom, reflectivity=refl,
                              yaw=None if cfg.yaw_deg is None else float(np.radians(cfg.yaw_deg))))
    return out


def pose_movers(movers: list[MoverModel], times: np.ndarray, terrain, pos: np.ndarray, quat: np.ndarray, quat_fn) -> None:
    """Write each mover's body pose at ``times`` into ``pos`` ``(T, nmocap, 3)`` and ``quat`` ``(T, nmocap, 4)``.

    The body's origin is on the ground under the object's centre; a mover not
    present is parked at :data:`pomona.sim.walker.HIDDEN_Z`, as walkers are.
    ``quat_fn(yaw)`` gives the wxyz quaternions of yaw angles.
    """
    for m in movers:
        xy = m.script.position(times)
        pos[:, m.mocap] = np.column_stack((xy, terrain.height(xy[:, 0], xy[:, 1])))
        quat[:, m.mocap] = quat_fn(m.heading(times))
        hidden = ~m.script.present(times)
        if hidden.any():
            pos[hidden, m.mocap] = (0.0, 0.0, HIDDEN_Z)
