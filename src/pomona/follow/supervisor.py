"""The safety supervisor: seed 001's five decision states plus idle, lost and fail-safe (§2.3.2, §3.2.3).

Each scan the supervisor gets a :class:`Situation` — is the input sound, is there
an obstacle, what the target lock says, how far and where the target is — and
picks a state by priority:

1. ``failsafe``: the input is stale (no scan for ``stale_after_s``; checked on
   every :meth:`Supervisor.tick` too, so a timer stops the robot when scans stop),
   invalid (too many NaN beams ahead) or the clock jumped (tracker reset). It is
   left only after ``recover_scans`` good scans in a row;
2. ``emergency_stop``: an obstacle within 1 m in front (seed 001 §2.2.2);
3. ``reid`` while the target is being re-identified (seed 001 §2.2.3: "the robot
   immediately pauses"), ``lost`` when it is gone, ``idle`` before a lock;
4. ``stop``: target closer than 1 m (seed 001 §3.2.3);
5. ``rotate``: target 1–1.5 m: turn in place to face it;
6. ``follow``: target beyond 1.5 m: pure pursuit.

Every change of state is kept as a :class:`~pomona.follow.states.Transition`
with its reason (and logged on the ``pomona.follow`` logger).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from pomona.follow.config import SupervisorConfig
from pomona.follow.states import State, Transition

log = logging.getLogger("pomona.follow")


@dataclass(frozen=True)
class Situation:
    """What one scan says, as the supervisor needs it (distances from the robot's front edge, m)."""

    stamp_ns: int
    input_problem: str = ""  # non-empty: why the input cannot be trusted
    obstacle: str = ""  # non-empty: the obstacle that calls for an emergency stop
    lock: str = "none"  # none / locked / lost / verifying (pomona.follow.target)
    target_distance: float | None = None


class Supervisor:
    """The state machine with explicit state: current state, last scan time, fail-safe recovery count."""

    def __init__(self, cfg: SupervisorConfig | None = None, input_name: str = "scan") -> None:
        self.cfg = cfg or SupervisorConfig()
        self.input_name = input_name  # what the stale-input reason names: "scan" (lidar) or "frame" (camera)
        self.state = State.IDLE
        self.reason = "start"
        self.transitions: list[Transition] = []
        self.last_scan_ns: int | None = None
        self._good = 0
        self._failed = False

    def _go(self, stamp_ns: int, new: State, reason: str) -> None:
        if new is not self.state:
            tr = Transition(stamp_ns, self.state, new, reason)
            self.transitions.append(tr)
            log.info("%s", tr)
        self.state, self.reason = new, reason

    def tick(self, now_ns: int) -> State:
        """Timer check between scans: fail-safe when no scan arrived for ``stale_after_s`` (clock of ``now_ns``)."""
        if self.last_scan_ns is None:  # before the first scan the robot is idle and does not move
            return self.state
        gap = (now_ns - self.last_scan_ns) * 1e-9
        if gap > self.cfg.stale_after_s:
            self._failed, self._good = True, 0
            self._go(now_ns, State.FAILSAFE, f"no {self.input_name} for {gap * 1e3:.0f} ms")
        elif gap < -self.cfg.stale_after_s:  # the timer's clock went back (a replay's /clock restarted): the last
            self._failed, self._good = True, 0  # input's age is unknown, so it is stale
            self._go(now_ns, State.FAILSAFE, f"the clock went back {-gap:.2f} s since the last {self.input_name}")
        return self.state

    def decide(self, s: Situation, received_ns: int) -> State:
        """The state for this scan, received at ``received_ns`` (the same clock as :meth:`tick`)."""
        self.last_scan_ns = received_ns
        cfg = self.cfg
        if s.input_problem:
            self._failed, self._good = True, 0
            self._go(received_ns, State.FAILSAFE, s.input_problem)
            return self.state
        if self._failed:
            self._good += 1
            if self._good < cfg.recover_scans:
                self._go(received_ns, State.FAILSAFE, f"recovering ({self._good}/{cfg.recover_scans} good {self.input_name}s)")
                return self.state
            self._failed = False
        if s.obstacle:
            self._go(received_ns, State.EMERGENCY_STOP, s.obstacle)
        elif s.lock == "verifying":
            self._go(received_ns, State.REID, "re-identifying the target")
        elif s.lock == "lost":
            self._go(received_ns, State.LOST, "target lost: waiting for it to reappear")
        elif s.lock != "locked" or s.target_distance is None:
            self._go(received_ns, State.IDLE, "no target locked")
        elif s.target_distance < cfg.stop_distance:
            self._go(received_ns, State.STOP, f"target at {s.target_distance:.2f} m < {cfg.stop_distance:g} m")
        elif s.target_distance <= cfg.rotate_distance:
            self._go(received_ns, State.ROTATE, f"target at {s.target_distance:.2f} m: turning in place")
        else:
            self._go(received_ns, State.FOLLOW, f"target at {s.target_distance:.2f} m")
        return self.state
