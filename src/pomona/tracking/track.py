"""The :class:`Track` a tracker reports, and the :class:`TrackStatus` of its lifecycle.

A track is an immutable snapshot: the filter state at ``stamp_ns`` (the posterior
when the track was updated at that stamp, the prediction when it coasted), its
covariance and lifecycle counters. Arrays are read-only, like every array held by
the dataclasses of :mod:`pomona.types`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields

import numpy as np


class TrackStatus(enum.IntEnum):
    """Lifecycle state of a track (see :mod:`pomona.tracking.lifecycle`).

    ``TENTATIVE``: born from an unassigned detection, not yet confirmed (M of N hits).
    ``CONFIRMED``: confirmed and updated at the latest scan.
    ``COASTING``: confirmed, but not updated at the latest scan (occluded or missed):
    predicted only, until it is updated again or its coast time runs out.
    """

    TENTATIVE = 0
    CONFIRMED = 1
    COASTING = 2

    @property
    def label(self) -> str:
        """Lower-case name, for CSV/JSON output (``"confirmed"``)."""
        return self.name.lower()


def _read_only(arr: np.ndarray) -> np.ndarray:
    """``arr`` as a float64 read-only array; copies only when it is writeable or of another dtype."""
    arr = np.asarray(arr, dtype=np.float64)
    if arr.flags.writeable:
        arr = arr.copy()
        arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Track:
    """One tracked person at ``stamp_ns``.

    ``state`` is ``[x, y, vx, vy]`` (m, m/s) for the constant-velocity model and
    ``[x, y, vx, vy, ω]`` (ω in rad/s) for the constant-turn model; ``covariance`` is
    its ``(d, d)`` covariance. ``hits`` counts the detections assigned to the track
    (its birth included), ``misses`` the scans since the last one. Stamps are integer
    nanoseconds in the tracker's clock. ``score`` is the exponential moving average of
    the scores of the assigned detections (weight ``TrackerConfig.score_alpha`` on the
    newest, as leg_tracker's track confidence ``0.8 f + 0.2 f_obs``).
    """

    id: int
    state: np.ndarray
    covariance: np.ndarray
    status: TrackStatus
    hits: int
    misses: int
    birth_ns: int
    last_update_ns: int
    stamp_ns: int
    score: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "state", _read_only(self.state))
        object.__setattr__(self, "covariance", _read_only(self.covariance))
        object.__setattr__(self, "status", TrackStatus(self.status))

    @classmethod
    def _trusted(cls, values: tuple) -> Track:
        """Build a track from field values in declaration order without the checks of ``__init__``.

        For the tracker's hot path only: its arrays are already read-only float64 and its
        status a :class:`TrackStatus`. About 6× faster than ``Track(...)``.
        """
        obj = object.__new__(cls)
        obj.__dict__.update(zip(_FIELDS, values))
        return obj

    @property
    def x(self) -> float:
        """Position x (m)."""
        return float(self.state[0])

    @property
    def y(self) -> float:
        """Position y (m)."""
        return float(self.state[1])

    @property
    def vx(self) -> float:
        """Velocity x (m/s)."""
        return float(self.state[2])

    @property
    def vy(self) -> float:
        """Velocity y (m/s)."""
        return float(self.state[3])

    @property
    def position(self) -> np.ndarray:
        """``[x, y]`` (m)."""
        return self.state[:2]

    @property
    def velocity(self) -> np.ndarray:
        """``[vx, vy]`` (m/s)."""
        return self.state[2:4]

    @property
    def speed(self) -> float:
        """Speed (m/s)."""
        return float(np.hypot(self.state[2], self.state[3]))

    @property
    def age_s(self) -> float:
        """Seconds since the track was born."""
        return (self.stamp_ns - self.birth_ns) * 1e-9

    @property
    def time_since_update_s(self) -> float:
        """Seconds since the last detection was assigned (0 when updated at ``stamp_ns``)."""
        return (self.stamp_ns - self.last_update_ns) * 1e-9

    @property
    def is_confirmed(self) -> bool:
        """True for confirmed and coasting tracks (a person, as opposed to a candidate)."""
        return self.status != TrackStatus.TENTATIVE


_FIELDS = tuple(f.name for f in fields(Track))
