"""``FollowConfig``: every parameter of the following stack, defaults from seeds 000 and 001.

Distances to the target and to obstacles are measured from the robot's **front
edge** (the seed-001 camera sits there), which is ``front_offset`` metres ahead of
the laser along its x axis; the acquisition range is measured from the laser.

==========================  =======  ====================================================
parameter                   default  source
==========================  =======  ====================================================
target.acquire_range        1–3 m    seed 000 §1/§4: the worker is followed at 1–3 m
supervisor.stop_distance    1.0 m    seed 001 §2.3.2/§3.2.3: stop when target < 1 m
supervisor.rotate_distance  1.5 m    seed 001 §3.2.3: rotate in place at 1–1.5 m
obstacles.distance          1.0 m    seed 001 §2.2.2: emergency stop, obstacle < 1 m
obstacles.min_points        5        seed 001 §2.2.2: cluster size threshold (value ours)
obstacles.eps               0.15 m   DBSCAN neighbourhood (ours; torso-height beams of a
                                     1 m-away object are ≈ 1 cm apart on an RPLIDAR S2)
supervisor.stale_after_s    0.2 s    issue 5: no scan for 200 ms → fail-safe stop
pursuit.lookahead           1.0 m    seed 001 §2.3.1 (the look-ahead value is ours)
==========================  =======  ====================================================
"""

from __future__ import annotations

from pydantic import Field, model_validator

from pomona.config import ConfigModel


class TargetConfig(ConfigModel):
    """Locking on the worker and keeping the lock (seed 000's following range; seed 001 §2.2.3 triggers)."""

    target_id: int | None = Field(None, description="lock on this track id (None: the nearest person ahead)")
    acquire_range: tuple[float, float] = Field((1.0, 3.0), description="seed 000: lock on a person 1–3 m from the laser")
    acquire_half_angle_deg: float = Field(45.0, gt=0, le=180, description="'ahead': within this bearing of the laser's x axis")
    acquire_min_hits: int = Field(5, ge=1, description="a candidate must have been detected this often before it is locked")
    jump_distance: float = Field(0.6, gt=0, description="seed 001 §2.3.1 trigger: target moved this much more than predicted in one scan (m)")
    lost_after_s: float = Field(1.9, ge=0, description="target track not updated this long: lost (stop, then re-identify); until then its coasting prediction is the target (a worker picking inside the canopy edge is often hidden for 1–2 s); keep it below tracker.max_coast_s")
    search_radius: float = Field(1.0, gt=0, description="a re-acquisition candidate lies within this of the predicted target (m) ...")
    search_growth: float = Field(1.5, ge=0, description="... plus this many m per second since the target was lost")
    search_max: float = Field(8.0, gt=0, description="cap on the search radius (m); beyond 4 m only the verifier accepts")
    position_accept: float = Field(0.8, ge=0, description="a candidate this close to where the target should be is accepted ...")
    position_veto: float = Field(2.0, ge=1, description="... unless its signature distance exceeds this × verifier.max_distance")
    position_min_score: float = Field(0.7, ge=0, le=1, description="... and only when its track score (detection EMA) is at least this")
    centre_offset: float = Field(0.08, ge=0, description="the lidar sees the torso's near side: the reported target is "
                                 "moved this far away from the laser along its bearing (m; ≈ 2/π × half depth)")


class VerifierConfig(ConfigModel):
    """The lidar verifier: the target's shape and reflectance learned while following (issue 5)."""

    radius: float = Field(0.3, gt=0, description="scan points within this of the target's position make its signature (m)")
    min_points: int = Field(4, ge=2, description="fewer points: no signature this scan")
    history: int = Field(60, ge=5, description="signatures kept to model the target (a running window)")
    min_history: int = Field(5, ge=2, description="signatures needed before the verifier can decide")
    samples: int = Field(3, ge=1, description="a candidate's signatures compared (median) before a decision")
    max_distance: float = Field(4.5, gt=0, description="accept when the standardised distance is at most this")
    min_std: tuple[float, float, float] = Field((0.06, 0.06, 0.1), description="floor on each feature's std (width m, depth m, intensity)")
    max_wait_s: float = Field(3.0, gt=0, description="a candidate not verified within this is rejected for now")
    same_track_factor: float = Field(2.0, ge=1, description="the target's own track coming back (the tracker kept its id) "
                                     "is accepted up to this × max_distance")


class ObstacleConfig(ConfigModel):
    """Emergency-stop obstacles from the 2D scan (seed 001 §2.2.2, DBSCAN on near points)."""

    distance: float = Field(1.0, gt=0, description="seed 001: obstacle closer than 1 m in front of the robot → emergency stop")
    lateral_margin: float = Field(0.15, ge=0, description="the corridor is the robot's width plus this on each side (m)")
    eps: float = Field(0.15, gt=0, description="DBSCAN eps (m)")
    min_points: int = Field(5, ge=1, description="seed 001: a cluster with at least this many points is an obstacle")
    target_clearance: float = Field(0.45, ge=0, description="points this close to the locked target are the target, not an obstacle (m)")
    slow_zone: float = Field(2.0, ge=0, description="speed cap zone ahead: v ≤ √(2·brake·free) for obstacles within it (m)")
    side_clearance: float = Field(0.3, ge=0, description="anything but the target this close to the footprint, at any side, "
                                  "is an emergency stop too (m; 0: off)")
    rotate_clear: float | None = Field(0.15, ge=0, description="in an emergency stop, turn in place towards the target when "
                                       "nothing is within the swept circle plus this (m); null: never")


class PursuitConfig(ConfigModel):
    """Pure pursuit on the target's path for a differential-drive base (seed 001 §2.3.1)."""

    lookahead: float = Field(1.0, gt=0, description="look-ahead distance on the target's path (m)")
    follow_distance: float = Field(1.8, gt=0, description="target distance (from the front) the speed law holds (m)")
    speed_gain: float = Field(0.8, ge=0, description="speed = target's speed + gain × (distance − follow_distance)")
    max_speed: float = Field(1.6, gt=0, description="m/s (the worker walks up to 1.5 m/s, seed 001 Table 5)")
    max_accel: float = Field(1.0, gt=0, description="m/s² commanded acceleration limit")
    brake_decel: float = Field(2.0, gt=0, description="m/s² deceleration assumed for the obstacle speed cap")
    max_yaw_rate: float = Field(1.2, gt=0, description="rad/s")
    rotate_gain: float = Field(1.5, gt=0, description="in-place rotation: ω = gain × bearing (rad/s per rad)")
    rotate_deadband_deg: float = Field(5.0, ge=0, description="no in-place rotation when the target is within this bearing")
    breadcrumb_spacing: float = Field(0.1, gt=0, description="the target's path is kept as points this far apart (m)")
    max_path_points: int = Field(400, ge=10)


class SupervisorConfig(ConfigModel):
    """The five states of seed 001 §3.2.3 and the fail-safe rules of issue 5."""

    stop_distance: float = Field(1.0, gt=0, description="seed 001: target closer than 1 m → stop")
    rotate_distance: float = Field(1.5, gt=0, description="seed 001: target 1–1.5 m → rotate in place")
    stale_after_s: float = Field(0.2, gt=0, description="no scan for this long → fail-safe stop")
    max_invalid_fraction: float = Field(0.5, gt=0, le=1, description="more invalid (NaN, inf, 0) beams than this in the corridor sector → fail-safe")
    max_clock_step_s: float = Field(1.0, gt=0, description="scan stamps jumping by more than this (or backwards) → fail-safe and tracker reset")
    max_scan_age_s: float = Field(0.2, gt=0, description="a scan received this long after its stamp (a stalled driver, a "
                                  "backlog), or stamped this far after its arrival, is not acted on: fail-safe (the "
                                  "stale-input rule's 200 ms: nothing older is acted on)")
    recover_scans: int = Field(3, ge=1, description="good scans in a row needed to leave the fail-safe state")

    @model_validator(mode="after")
    def _order(self) -> SupervisorConfig:
        if self.rotate_distance < self.stop_distance:
            raise ValueError("rotate_distance must not be below stop_distance")
        return self


class FollowConfig(ConfigModel):
    """Everything the following stack needs (override with ``--set pursuit.max_speed=1.2``)."""

    front_offset: float = Field(0.6, ge=0, description="laser to the robot's front edge along x (m): citrus-following's 1.2 m base, laser at its centre")
    half_width: float = Field(0.45, gt=0, description="half the robot's width (m): seed 000 Table 1, 900 mm")
    target: TargetConfig = Field(default_factory=TargetConfig)
    verifier: VerifierConfig = Field(default_factory=VerifierConfig)
    obstacles: ObstacleConfig = Field(default_factory=ObstacleConfig)
    pursuit: PursuitConfig = Field(default_factory=PursuitConfig)
    supervisor: SupervisorConfig = Field(default_factory=SupervisorConfig)
