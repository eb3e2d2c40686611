"""Every parameter of the rolling-lidar navigation-line pipeline (seed 004 §2.3–§2.5); defaults from the seed."""

from __future__ import annotations

from pydantic import Field, model_validator

from pomona.config import ConfigModel
from pomona.rows.ground import GroundConfig
from pomona.rows.ransac import RansacConfig
from pomona.rows.vertical import VerticalConfig


class AssemblyConfig(ConfigModel):
    """Time sync and 2D → 3D (seed 004 §2.3, eqs. 12–14) and the lidar-to-servo extrinsics (§3.1.1)."""

    extrinsic_rpy_deg: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="R_c: lidar in the rolled servo frame (deg), from `pomona rows calibrate`")
    extrinsic_xyz: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="t_c (m), from `pomona rows calibrate`")
    encoder_offset_s: float = Field(0.0, description="known latency of the encoder stamps behind the lidar's clock (s)")
    max_encoder_gap_s: float = Field(0.05, gt=0, description="eq. 14 only between encoder samples closer than this (s)")
    min_sweep_deg: float | None = Field(None, gt=0, le=360, description="a roll sweep must span this much to be a frame "
                                        "(deg); None: 80 % of the angle range the encoder covers in the recording")
    max_range: float = Field(25.0, gt=0, description="drop returns beyond (m): the Lakibeam1's ρ")
    min_range: float = Field(0.1, ge=0, description="drop returns nearer than this (m)")
    max_buffer_s: float = Field(30.0, gt=0, description="live: scans and motion samples kept while no sweep "
                                "completes (a stalled servo, a lost stream); older ones are dropped with a note")

    @model_validator(mode="after")
    def _check(self) -> AssemblyConfig:
        if self.min_range >= self.max_range:
            raise ValueError(f"min_range {self.min_range:g} must be below max_range {self.max_range:g}")
        return self


class MotionConfig(ConfigModel):
    """Motion compensation (seed 004 §2.4, eqs. 15–22)."""

    enabled: bool = Field(True, description="False: no deskew (the seed's Fig. 16a comparison); the wheels, when "
                          "present, still move the predicted centre line (eq. 23)")
    wheel_radius: float = Field(0.1, gt=0, description="wheel radius (m): /wheels carry rad/s")
    track_width: float = Field(0.66, gt=0, description="d in eq. 16 (m)")
    use_imu: bool = Field(True, description="False: planar dead reckoning from the wheels only")
    imu_smoothing_s: float = Field(0.25, ge=0, description="centred mean of the IMU orientation over this window (s) "
                                   "before eq. 17; removes its white noise (0: raw samples, as the seed)")


class SplitConfig(ConfigModel):
    """Row split (seed 004 §2.5.1, eqs. 23–25, §3.2.4)."""

    row_width: float = Field(4.0, gt=0, description="W_tr (m): points within this of the predicted centre line; seed rows 4 m apart")
    outer_rows: bool = Field(False, description="seed §3.2.4: use the rows beyond (W_tr < d < 2·W_tr) — the 12 m wide-row test")
    x_min: float = Field(-10.0, description="keep points with x ≥ this (m) in O3d")
    x_max: float = Field(15.0, description="keep points with x ≤ this (m) in O3d")
    z_max: float | None = Field(0.361, description="drop non-ground points higher than this in O3d (m) before the "
                                "verticality filter: the top of the seed's 0.85 m trunk region seen from the lidar "
                                "0.489 m up (§2.2.1). Not in the seed's pipeline (null: keep all); it halves the PCA's "
                                "work and keeps canopy out of RANSAC (BENCHMARKS.md)")
    @model_validator(mode="after")
    def _check(self) -> SplitConfig:
        if self.x_min >= self.x_max:
            raise ValueError(f"x_min {self.x_min:g} must be below x_max {self.x_max:g}")
        return self

    initial_k: float = Field(0.0, description="first frame's predicted centre line: slope (robot starts along the row)")
    initial_b: float = Field(0.0, description="first frame's predicted centre line: intercept (m)")
    row_spacing: float = Field(4.0, gt=0, description="distance between rows (m), seed 004 §2.2.1: 4 m. One row missing: the "
                               "line is the other row's shifted by half this; re-anchoring moves the prediction by whole spacings")
    ground_margin: float | None = Field(0.5, ge=0, description="only points within W_tr (2·W_tr with outer_rows) + "
                                        "this of the predicted centre line go to the ground stage (m): the rest "
                                        "cannot reach the rows; None: Patchwork++ sees the whole frame")
    max_row_angle_deg: float = Field(45.0, gt=0, lt=90, description="predicted rows more than this from the robot's x axis: "
                                     "turning in the headland, no line this frame (y = k·x + b cannot hold rows across the robot)")
    max_divergence_deg: float = Field(3.0, gt=0, description="left and right row lines further from parallel than this: "
                                      "keep only the side with more inliers (rows are parallel, seed Fig. 19b)")
    reanchor: bool = Field(True, description="keep the predicted centre line in the robot's own alley: shift it by whole row "
                           "spacings when the robot is more than half a spacing from it (after a U-turn into the next alley)")


class RowsConfig(ConfigModel):
    """The whole pipeline: topics, assembly, motion, ground, split, verticality, RANSAC."""

    scan_topic: str = "/scan"
    servo_topic: str = "/servo"
    servo_joint: str = "lidar_roll"
    wheels_topic: str = "/wheels"
    imu_topic: str = "/imu"
    mount_frame: str = Field("laser_mount", description="O3d's frame in /tf_static (base_link → O3d gives the lever arm x_3d2r)")
    base_frame: str = "base_link"
    assembly: AssemblyConfig = Field(default_factory=AssemblyConfig)
    motion: MotionConfig = Field(default_factory=MotionConfig)
    ground: GroundConfig = Field(default_factory=GroundConfig)
    split: SplitConfig = Field(default_factory=SplitConfig)
    vertical: VerticalConfig = Field(default_factory=VerticalConfig)
    ransac: RansacConfig = Field(default_factory=RansacConfig)
