"""``TrackerConfig``: every parameter of the multi-person tracker, with defaults for walking people.

Defaults and where they come from:

* ``accel_std = 1.5`` m/s² (per √s): people at walking speed (1.2–1.5 m/s) start,
  stop and turn within about a second, so velocity changes of ~1.5 m/s over 1 s.
* ``measurement_std = 0.1`` m: leg_tracker's ``std_obs`` (Leigh et al., *Person
  tracking and following with 2D laser scanners*, ICRA 2015); a cluster centre at
  hip or leg height moves by that much as the visible outline changes.
* ``gate_probability = 0.99`` (χ²₂ gate 9.21) and ``max_distance = 1.5`` m: a person
  coasting for up to ~1 s behind another can drift ~1 m from the prediction.
* ``confirm_hits = 3`` of ``confirm_window = 5``: the classic M/N rule; one to two
  spurious detections never make a person.
* ``max_coast_s = 2.0`` s: long enough to bridge an occlusion by a passer-by (~1 s),
  short enough that a person who left does not linger; ``coast_limit = "age"``: a
  track coasts no longer than it had lived (see :mod:`pomona.tracking.lifecycle`).
* ``max_dt_s = 5.0`` s, ``backward_reset_s = 1.0`` s: see :mod:`pomona.tracking.timing`.
  A bag replayed in a loop jumps back by its length, message reordering by far less
  than a second.
* ``birth_min_score = 0``: every unassigned detection may start a tentative track;
  raise it to keep low-score detections (e.g. single legs from
  :func:`~pomona.tracking.legs.pair_legs`) from starting tracks.
* ``birth_exclusion = 0.3`` m: no new track within 0.3 m of a live one. Detectors
  split one person into two nearby segments (half of the torso model's false
  detections in citrus-following lie ≈ 0.25 m from the worker); without the rule each
  split starts a duplicate track. With it, MOTA rose from 0.54 to 0.63 in the kitchen
  and from −0.51 to −0.18 in citrus, unchanged on the real bags
  (``benchmarks/bench_tracking.py``). Set 0 to turn it off.
* ``turn_accel_std = 0.5`` rad/s², ``init_turn_rate_std = 0.5`` rad/s (``ct`` only):
  a walker turns at up to ~1 rad/s, e.g. at the end of a tree row.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from pomona.config import ConfigModel
from pomona.tracking.lifecycle import LifecycleRules
from pomona.tracking.motion import ConstantVelocity, MotionModel
from pomona.tracking.turn import ConstantTurn


class TrackerConfig(ConfigModel):
    """Parameters of :class:`~pomona.tracking.tracker.Tracker` (SI units; see the module docstring)."""

    motion_model: Literal["cv", "ct"] = Field("cv", description="cv: constant velocity; ct: constant turn (EKF)")
    accel_std: float = Field(1.5, gt=0, description="white-noise acceleration std, m/s² per √s")
    turn_accel_std: float = Field(0.5, gt=0, description="ct only: turn-rate random walk, rad/s² per √s")
    measurement_std: float = Field(0.1, gt=0, description="detection position std per axis, m")
    init_velocity_std: float = Field(1.0, gt=0, description="velocity std of a new track, m/s")
    init_turn_rate_std: float = Field(0.5, gt=0, description="ct only: turn-rate std of a new track, rad/s")
    gate_probability: float = Field(0.99, gt=0, lt=1, description="chi-square gate probability (2 dof)")
    max_distance: float | None = Field(1.5, gt=0, description="Euclidean gate cap, m (null: none)")
    confirm_hits: int = Field(3, ge=1, description="M: hits needed to confirm ...")
    confirm_window: int = Field(5, ge=1, description="N: ... within the first N scans of a track")
    max_coast_s: float = Field(2.0, ge=0, description="delete a track this long after its last update, s")
    coast_limit: Literal["age", "fixed"] = Field("age", description="age: coast no longer than the track had lived")
    repeated_stamp: Literal["skip", "update"] = Field("skip", description="scan at the same stamp as the last one")
    max_dt_s: float = Field(5.0, gt=0, description="a forward step longer than this resets the tracker, s")
    backward_reset_s: float = Field(1.0, ge=0, description="a backward step longer than this resets, s")
    birth_min_score: float = Field(0.0, description="detections scoring below this update tracks but start none")
    birth_exclusion: float = Field(0.3, ge=0, description="no birth within this distance of a live track, m (0: off)")
    score_alpha: float = Field(0.2, ge=0, le=1, description="track score EMA weight of a new detection score")
    report_tentative: bool = Field(False, description="also return tentative tracks from update()")

    @model_validator(mode="after")
    def _m_of_n(self) -> TrackerConfig:
        if self.confirm_hits > self.confirm_window:
            raise ValueError(f"confirm_hits ({self.confirm_hits}) must not exceed confirm_window ({self.confirm_window})")
        return self

    def lifecycle_rules(self) -> LifecycleRules:
        """The lifecycle part of this config."""
        return LifecycleRules(self.confirm_hits, self.confirm_window, self.max_coast_s, self.coast_limit)

    def make_motion_model(self) -> MotionModel:
        """The motion model this config names, with its noise parameters."""
        if self.motion_model == "ct":
            return ConstantTurn(self.accel_std, self.turn_accel_std, self.init_velocity_std, self.init_turn_rate_std)
        return ConstantVelocity(self.accel_std, self.init_velocity_std)
