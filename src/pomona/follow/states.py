"""Supervisor states, the velocity command and the log of state transitions.

The five decision states of seed 001 §3.2.3 are ``emergency_stop`` (obstacle
< 1 m in front), ``stop`` (target < 1 m), ``rotate`` (target 1–1.5 m: turn in
place), ``reid`` (re-identification pause) and ``follow`` (target > 1.5 m: pure
pursuit). Issue 5 adds three safe states around them: ``idle`` (no target locked
yet), ``lost`` (the locked target is gone: stop and wait, never pick another
person silently; seed 001 §3.2.3, Fig. 20: "when the robot loses the target, it
stops and waits until the correct target reappears") and ``failsafe`` (stale or
invalid input). Every state but ``follow`` and ``rotate`` commands zero velocity.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class State(str, enum.Enum):
    """A supervisor state; the value is the name written to CSV, JSON and MCAP."""

    IDLE = "idle"
    FOLLOW = "follow"
    ROTATE = "rotate"
    STOP = "stop"
    EMERGENCY_STOP = "emergency_stop"
    REID = "reid"
    LOST = "lost"
    FAILSAFE = "failsafe"

    @property
    def moves(self) -> bool:
        """Whether the robot may move in this state (``follow`` drives, ``rotate`` turns in place)."""
        return self in (State.FOLLOW, State.ROTATE)


@dataclass(frozen=True)
class Command:
    """A velocity command for a differential-drive base: ``v`` forward (m/s), ``w`` yaw rate (rad/s)."""

    v: float = 0.0
    w: float = 0.0

    @property
    def is_zero(self) -> bool:
        """No motion commanded."""
        return self.v == 0.0 and self.w == 0.0


STOPPED = Command(0.0, 0.0)


@dataclass(frozen=True)
class Transition:
    """One change of state: when (ns, the supervisor's clock), from, to and why."""

    stamp_ns: int
    old: State
    new: State
    reason: str

    def __str__(self) -> str:
        return f"{self.stamp_ns * 1e-9:.3f} s {self.old.value} -> {self.new.value}: {self.reason}"
