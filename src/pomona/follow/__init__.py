"""Following the worker (seeds 000 and 001): target lock, verifier, obstacles, pure pursuit, supervisor.

See ``docs/following.md``. The entry point is :class:`~pomona.follow.follower.Follower`.
"""

from pomona.follow.config import FollowConfig
from pomona.follow.follower import Follower, FollowStep
from pomona.follow.states import Command, State, Transition

__all__ = ["Command", "FollowConfig", "FollowStep", "Follower", "State", "Transition"]
