"""Scenario files: the YAML description of a simulated world, its people, robot and sensor.

Built-in scenarios live in ``pomona/configs/scenarios/``; a user's own YAML file
works the same way. Defaults follow the seeds: citrus orchard geometry from seed
000 §2.1, clutter from seed 000 Table 6, walker speeds 0.6–1.5 m/s from seed 001,
the kitchen set-up from seed 002 §2, trellised apple blocks and the GPS/INS from seed 003,
the rolling 2D lidar from seed 004.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from pomona.config import ConfigModel, load_config, resolve_builtin
from pomona.sim.camera import CameraConfig

Range = tuple[float, float]
RGB = tuple[float, float, float]
#: Named ``Scenario.lighting`` levels → light scale (seed 001 Table 3: main road medium, between rows low, lawn high).
LIGHTING_LEVELS = {"low": 0.45, "medium": 1.0, "high": 1.7}


class TerrainConfig(ConfigModel):
    """Ground: a height field with a constant slope, gentle undulation and planting ridges."""

    slope_deg: float = Field(0.0, ge=-20, le=20, description="slope along +x (seed 000: 5–15°)")
    undulation: float = Field(0.0, ge=0, le=0.5, description="amplitude (m) of smooth random bumps")
    undulation_wavelength: float = Field(6.0, gt=0.5)
    ridge_height: float = Field(0.0, ge=0, le=1.0, description="planting ridge height (seed 000: 0.2–0.4 m)")
    ridge_width: float = Field(1.75, gt=0, description="planting ridge width (seed 000: 1.5–2.0 m)")
    resolution: float = Field(0.2, gt=0.01, le=1.0, description="height-field cell size (m)")
    margin: float = Field(6.0, ge=0, description="ground beyond the world's extents (m)")


class OrchardConfig(ConfigModel):
    """Rows of trees along +x. Ranges are ``[min, max]`` drawn uniformly per tree."""

    kind: Literal["none", "citrus", "trellis_apple", "modern_apple"] = "none"
    rows: int = Field(2, ge=0, le=40)
    row_spacing: Range = (3.5, 5.0)
    plant_spacing: Range = (0.8, 2.0)
    row_length: float = Field(30.0, gt=0)
    first_row_y: float = Field(-2.1, description="y of the first row; rows go towards +y")
    start_x: float = 0.0
    trunk_height: Range = (0.35, 0.50)
    trunk_radius: Range = (0.04, 0.07)
    crown_height: Range = (1.5, 2.0)
    crown_radius: Range = (0.6, 1.0)
    leaves_per_m3: float = Field(150.0, ge=0, description="foliage density: leaf triangles per m³ of crown")
    leaf_size: float = Field(0.12, gt=0, description="side of a leaf(-cluster) triangle; area density = 0.433·size²·leaves_per_m3")
    branches_per_tree: int = Field(4, ge=0, le=30)
    posts_every: int = Field(0, ge=0, description="a trellis post every N trees (0: none)")
    post_height: float = Field(2.8, gt=0)
    missing_tree_prob: float = Field(0.0, ge=0, le=1)
    cross_alleys: list[tuple[float, float]] = Field(
        default_factory=list, description="(x centre, width) of gaps across every row: no trunk within width/2 of "
        "x, so people can cross between lanes at a known place (seed 001 §3.2.4 distractors)")
    trellis: Literal["none", "I", "V"] = Field("none", description="seed 003: I-trellis (one face) or V-trellis (two)")
    v_face_offset: float = Field(0.25, ge=0, description="V-trellis: each face's offset from the row line at the ground")
    v_lean_deg: float = Field(20.0, ge=0, le=60, description="V-trellis: lean of trunks and posts away from the row line")
    wire_heights: list[float] = Field(default_factory=list, description="trellis wires between the posts (m)")
    wire_radius: float = Field(0.0025, gt=0)
    grass_height: Range = Field((0.0, 0.0), description="grass blade heights; (0, 0): no grass")
    grass_per_m2: float = Field(0.0, ge=0, description="grass blades per m² between the rows")
    herbicide_strip: float = Field(0.0, ge=0, description="bare strip width under each row (no grass)")
    low_leaves_per_tree: int = Field(0, ge=0, le=2000, description="seed 003 Fig. 14b: pre-harvest leaves hanging beside the trunk, below the crown")
    low_foliage_min: float = Field(0.2, ge=0, description="lowest height (m) of the hanging leaves")
    low_foliage_spread: float = Field(0.35, gt=0, description="half-extent (m) of the hanging leaves along the row about the trunk")
    netting_height: float = Field(0.0, ge=0, description="seed 003 §1, §3.1.1: top hail netting this high above the ground (m); 0: none")
    netting_spacing: float = Field(0.10, gt=0.01, description="distance between the netting's strands (m)")
    netting_strand: float = Field(0.02, gt=0, description="width of a netting strand (m)")


class ClutterItem(ConfigModel):
    """A static object (seed 000 Table 6 kinds) at a pose on the ground."""

    kind: Literal["electric_cabinet", "display_screen", "small_cabinet", "cylinder", "fruit_crate", "box", "table"]
    x: float
    y: float
    yaw_deg: float = 0.0
    size: tuple[float, float, float] | None = Field(None, description="override (x, y, z) size in metres")


class WallConfig(ConfigModel):
    """A rectangular room of walls (seed 002's kitchen), with optional door gaps."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float
    height: float = 2.4
    thickness: float = 0.12
    doors: list[tuple[Literal["north", "south", "east", "west"], float, float]] = Field(
        default_factory=list, description="(side, centre along the side, width)"
    )


class ScriptedPath(ConfigModel):
    """Waypoints followed at ``speed`` with optional pauses, a start time, an entry and an exit."""

    path: list[tuple[float, float]] = Field(min_length=1)
    speed: float = Field(1.0, ge=0.0, le=3.0, description="m/s along the path")
    start_time: float = Field(0.0, ge=0)
    pauses: dict[int, float] = Field(default_factory=dict, description="waypoint index → pause (s)")
    loop: bool = False
    appear: bool = Field(True, description="present before start_time (False: appears at start_time)")
    leave: bool = Field(False, description="vanish after reaching the last waypoint")


class WalkerConfig(ScriptedPath):
    """A scripted person: waypoints walked at ``speed`` with optional pauses."""

    id: int | None = None
    speed: float = Field(1.0, ge=0.0, le=3.0, description="walking speed (seed 001: 0.6–1.5 m/s)")
    reflectivity: float | None = Field(None, ge=0.02, le=1.0, description="clothing; None draws one")
    body_like: int | None = Field(None, description="look-alike: the exact body (sizes, reflectivity) and the "
                                  "clothing (within clothes_jitter) of the walker with this id (seed 001 §3.2.4: "
                                  "visually similar distractors)")
    shirt: RGB | None = Field(None, description="shirt colour (RGB 0–1) on torso and arms; None draws one from a "
                              "palette of work clothes (pomona.sim.walker.SHIRTS)")
    trousers: RGB | None = Field(None, description="trousers colour (RGB 0–1) on pelvis and legs; None draws one "
                                 "(pomona.sim.walker.TROUSERS)")
    clothes_like: int | None = Field(None, description="the clothing only (not the body) of the walker with this id: "
                                     "seed 001 §1, §3.2.4: other people in visually similar outfits")
    clothes_jitter: float = Field(0.04, ge=0, le=0.3, description="a copied outfit (clothes_like, body_like) differs by "
                                  "up to this per colour channel, so similar is not identical; 0: identical")
    yaw_deg: float | None = Field(None, description="facing (deg, map) while standing still; None: the direction "
                                  "last walked (0 for a single-point path)")

    @model_validator(mode="after")
    def _check_body_like(self) -> WalkerConfig:
        if self.body_like is not None and self.reflectivity is not None:
            raise ValueError("body_like copies the reflectivity too: give body_like or reflectivity, not both")
        if self.body_like is not None and self.body_like == self.id:
            raise ValueError(f"walker {self.id} cannot look like itself (body_like)")
        if self.clothes_like is not None and self.body_like is not None:
            raise ValueError("body_like copies the clothing too: give body_like or clothes_like, not both")
        if self.clothes_like is not None and self.clothes_like == self.id:
            raise ValueError(f"walker {self.id} cannot dress like itself (clothes_like)")
        for name in ("shirt", "trousers"):
            rgb = getattr(self, name)
            if rgb is not None and not all(0.0 <= c <= 1.0 for c in rgb):
                raise ValueError(f"{name} {list(rgb)} must be RGB in 0–1")
        return self


class MoverConfig(ScriptedPath):
    """A moving obstacle (seed 001 §3.2.4: obstacles appear in front of the robot; §2.2.2: fruit crates).

    Its kinematics are a walker's (:class:`WalkerConfig` semantics): waypoints at
    ``speed``, ``pauses``, ``start_time``, ``appear``/``leave``; sizes as
    :class:`ClutterItem`. ``yaw_deg`` None turns the object to its direction of travel.
    """

    kind: Literal["fruit_crate", "box", "cylinder"] = "fruit_crate"
    size: tuple[float, float, float] | None = Field(None, description="override (x, y, z) size in metres")
    speed: float = Field(0.5, ge=0.0, le=3.0, description="m/s along the path (a pushed crate: ~0.3–0.8)")
    yaw_deg: float | None = Field(None, description="fixed yaw; None: faces the direction of travel")


class CrowdConfig(ConfigModel):
    """Extra random walkers going between random points of a region."""

    count: int = Field(0, ge=0, le=50)
    region: tuple[float, float, float, float] = (0.0, -3.0, 30.0, 3.0)
    waypoints: int = Field(4, ge=2)
    speed: Range = (0.6, 1.5)
    pause: Range = (0.0, 3.0)


class NoiseConfig(ConfigModel):
    """Odometry and IMU noise (1-σ)."""

    wheel_speed_std: float = Field(0.02, ge=0, description="relative wheel speed noise")
    wheel_scale_error: float = Field(0.01, ge=0, description="systematic relative scale error common to both wheels")
    wheel_diff_error: float = Field(0.002, ge=0, description="systematic relative scale difference right − left")
    yaw_rate_std: float = Field(0.01, ge=0)
    gyro_std: float = Field(0.002, ge=0)
    gyro_bias: float = Field(0.001, ge=0)
    accel_std: float = Field(0.05, ge=0)
    orientation_std: float = Field(0.002, ge=0)


class RobotConfig(ConfigModel):
    """Differential-drive base: static, waypoints, timed velocity commands, behind a walker, or external control.

    ``external`` takes ``(v, ω)`` from a controller reacting to the scans
    (``pomona.sim.recorder.simulate(..., controller=...)``): closed-loop runs.
    """

    mode: Literal["static", "path", "commands", "follow_walker", "external"] = "static"
    start: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="x, y, yaw (deg)")
    path: list[tuple[float, float]] = Field(default_factory=list)
    commands: list[tuple[float, float, float]] = Field(default_factory=list, description="mode commands: (t s, v m/s, ω rad/s)")
    speed: float = Field(0.6, ge=0, le=3.0)
    follow_id: int = 0
    follow_distance: float = Field(2.0, gt=0)
    max_speed: float = Field(1.2, gt=0)
    max_accel: float = Field(1.0, gt=0)
    max_decel: float | None = Field(None, gt=0, description="braking limit (m/s²); None: max_accel (seed 001: braking sets the 1 m stop distance)")
    max_yaw_rate: float = Field(1.5, gt=0)
    track_width: float = Field(0.9, gt=0, description="seed 000 Table 1: 900 mm")
    wheel_radius: float = Field(0.1, gt=0, description="wheel radius (m): wheel angular speed = rim speed / radius "
                                "(the /wheels topic of a rolling-lidar run)")
    size: tuple[float, float, float] = (1.2, 0.9, 0.5)
    command_latency: float = Field(0.05, ge=0)
    noise: NoiseConfig = Field(default_factory=NoiseConfig)


class InsConfig(ConfigModel):
    """A GPS/INS pose stream (seed 003 §4: a Novatel GPS/INS georeferences the cloud; §4.2, Fig. 16a: jumps).

    Error = white noise + a first-order Gauss–Markov drift + occasional jumps (a
    Poisson process) that decay back with ``jump_recovery`` — what satellite
    occlusion under the canopy does to the position estimate. The seed gives no
    figures for the noise, so the defaults are those of an RTK-grade unit.
    """

    topic: str = "/ins"
    rate_hz: float = Field(50.0, gt=0, description="output rate (Hz); must divide imu_rate_hz")
    position_std: tuple[float, float, float] = Field((0.02, 0.02, 0.03), description="white position noise σ per axis (m)")
    drift_std: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="Gauss–Markov position error σ per axis (m)")
    drift_tau: float = Field(20.0, gt=0, description="correlation time of the drift (s)")
    attitude_std_deg: tuple[float, float, float] = Field((0.02, 0.02, 0.1), description="roll, pitch, yaw noise σ (deg)")
    jump_rate: float = Field(0.0, ge=0, description="jumps per second (seed 003 §4.2: more under heavy foliage)")
    jump_std: tuple[float, float, float] = Field((0.3, 0.3, 0.1), description="jump size σ per axis (m)")
    jump_recovery: float = Field(4.0, gt=0, description="time constant (s) of the error's return after a jump")


class LidarMount(ConfigModel):
    """A 2D lidar on the robot: profile name or YAML path, mount pose in ``base_link``."""

    profile: str = "rplidar_s2"
    xyz: tuple[float, float, float] = (0.0, 0.0, 1.1)
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frame_id: str = "laser"
    chunks: int = Field(10, ge=1, le=200, description="time slices a scan is cast in (beams are sequential)")
    set: list[str] = Field(default_factory=list, description="overrides of the profile (key=value)")


class RollingConfig(ConfigModel):
    """A servo rolling the 2D lidar about the robot's forward (x) axis (seed 004 §2.1–2.4).

    See :mod:`pomona.sim.rolling` for the model. ``sweep``: a triangle wave between
    −φ/2 and +φ/2 at ω (seed §2.2: φ = 60°, ω = 7.5°/s, sweep period T = φ/ω = 8 s);
    ``revolve``: continuous rotation at ω (§3.1.1 indoor calibration: 27.5°/s). The
    encoder (§2.3, Table 1) samples θ at ``encoder_rate_hz`` on its own clock. The
    lidar's frame sits in the rolled servo frame with the assembly error
    ``extrinsic_rpy_deg``/``extrinsic_xyz`` (§3.1.1: 1.293° / 13.1 mm between the two
    half revolutions before calibration). With ``rolling`` set, ``lidar.rpy_deg``
    must be zero: ``laser_mount`` (O3d) has the axes of ``base_link``.
    """

    mode: Literal["sweep", "revolve"] = Field("sweep", description="sweep: triangle wave ±φ/2; revolve: full turns")
    phi_deg: float = Field(60.0, gt=0, lt=360, description="sweep: roll range φ (deg), the vertical FoV (seed Eq. 1)")
    omega_deg_s: float = Field(7.5, gt=0, le=720, description="roll rate ω (deg/s); vertical resolution ω/f (seed Eq. 2)")
    start_angle_deg: float | None = Field(None, description="θ at t = 0 (deg); None: −φ/2 (sweep), 0 (revolve)")
    start_direction: Literal["up", "down"] = Field("up", description="up: θ increasing at t = 0 (revolve: the "
                                                   "sense of rotation)")
    encoder_rate_hz: float = Field(180.0, gt=0, le=10000, description="encoder output rate (seed §2.3: 180 Hz)")
    encoder_phase_s: float = Field(0.0013, ge=0, description="encoder clock phase: samples at k/rate + phase (s), "
                                   "below one period")
    encoder_offset_s: float = Field(0.002, description="constant offset of the encoder's clock: published stamp = "
                                    "true sample time + offset (+ jitter) (s)")
    encoder_jitter_s: float = Field(0.0003, ge=0, description="Gaussian σ of the published stamp's jitter (s)")
    encoder_resolution_deg: float = Field(0.08, ge=0, description="angle quantum (seed Table 1: SM100 0.08°); 0: none")
    extrinsic_rpy_deg: tuple[float, float, float] = Field(
        (0.0, 0.46, -0.45), description="assembly error: rotation R_c (roll, pitch, yaw deg) of laser in the rolled "
        "servo frame; the defaults (0.64°, 6.5 mm in all) displace a point seen from the two half revolutions by twice that, "
        "1.29° / 13.1 mm, the seed's §3.1.1 figures before calibration")
    extrinsic_xyz: tuple[float, float, float] = Field(
        (0.0, 0.0041, -0.0051), description="assembly error: translation t_c (m) of laser in the rolled servo frame")
    mount_frame: str = Field("laser_mount", description="O3d: on the roll axis at lidar.xyz, axes of base_link")
    joint_name: str = Field("lidar_roll", description="JointState name of the servo")
    servo_topic: str = Field("/servo", description="measured angle, sensor_msgs/JointState")
    wheels_topic: str = Field("/wheels", description="four wheel speeds, sensor_msgs/JointState")
    truth_servo_topic: str = Field("/truth/servo", description="true angle at the true sample times")
    truth_extrinsics_topic: str = Field("/truth/extrinsics", description="latched R_c, t_c (TransformStamped)")

    @model_validator(mode="after")
    def _check(self) -> RollingConfig:
        if self.encoder_phase_s >= 1.0 / self.encoder_rate_hz:
            raise ValueError(f"encoder_phase_s {self.encoder_phase_s:g} must be below one encoder period "
                             f"({1.0 / self.encoder_rate_hz:g} s)")
        if self.mode == "sweep" and self.start_angle_deg is not None and abs(self.start_angle_deg) > self.phi_deg / 2 + 1e-9:
            raise ValueError(f"start_angle_deg {self.start_angle_deg:g} is outside the sweep ±{self.phi_deg / 2:g}°")
        return self


class Scenario(ConfigModel):
    """A complete simulated run."""

    name: str
    description: str = ""
    duration: float = Field(10.0, gt=0)
    orchard: OrchardConfig = Field(default_factory=OrchardConfig)
    terrain: TerrainConfig = Field(default_factory=TerrainConfig)
    clutter: list[ClutterItem] = Field(default_factory=list)
    room: WallConfig | None = None
    walkers: list[WalkerConfig] = Field(default_factory=list)
    movers: list[MoverConfig] = Field(default_factory=list, description="moving obstacles (pushed crates), seed 001")
    crowd: CrowdConfig = Field(default_factory=CrowdConfig)
    robot: RobotConfig = Field(default_factory=RobotConfig)
    lidar: LidarMount = Field(default_factory=LidarMount)
    cameras: list[CameraConfig] = Field(default_factory=list, description="RGB-D cameras on the robot (rendered)")
    lighting: Literal["low", "medium", "high"] | float = Field(
        "medium", description="scale of the rendered light (sun, headlight diffuse and ambient): low 0.45, medium 1 "
        "(the default look), high 1.7, or a number in [0.05, 3] (seed 001 Table 3: main road medium, between tree "
        "rows low, lawn high illumination)")
    ins: InsConfig | None = Field(None, description="a GPS/INS pose stream in map (seed 003); None: none")
    rolling: RollingConfig | None = Field(None, description="a servo rolling the lidar about x (seed 004); None: fixed")
    odom_rate_hz: float = Field(50.0, gt=0)
    imu_rate_hz: float = Field(200.0, gt=0)
    start_time_s: int = Field(1_700_000_000, ge=0, description="epoch seconds of the first stamp")

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        if self.robot.mode == "path" and len(self.robot.path) < 1:
            raise ValueError("robot.mode 'path' needs robot.path waypoints")
        if self.robot.mode == "commands" and not self.robot.commands:
            raise ValueError("robot.mode 'commands' needs robot.commands [[t, v, w], ...]")
        if self.ins is not None:
            ratio = self.imu_rate_hz / self.ins.rate_hz
            if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
                raise ValueError(f"ins.rate_hz {self.ins.rate_hz:g} must divide imu_rate_hz {self.imu_rate_hz:g}")
        if self.rolling is not None and any(a != 0 for a in self.lidar.rpy_deg):
            raise ValueError("a rolling lidar needs lidar.rpy_deg [0, 0, 0] (laser_mount has the axes of base_link; "
                             "put an assembly error in rolling.extrinsic_rpy_deg)")
        if not isinstance(self.lighting, str) and not 0.05 <= self.lighting <= 3.0:
            raise ValueError(f"lighting {self.lighting:g} must be low, medium, high or a scale in [0.05, 3]")
        names = [c.name for c in self.cameras]
        if len(names) != len(set(names)):
            raise ValueError("camera names must be unique")
        ids = [w.id for w in self.walkers if w.id is not None]
        if len(ids) != len(set(ids)):
            raise ValueError("walker ids must be unique")
        return self


def lighting_scale(lighting: str | float) -> float:
    """The light scale of a ``Scenario.lighting`` value (a level name or a number)."""
    if isinstance(lighting, str):
        return LIGHTING_LEVELS[lighting]
    return float(lighting)


def load_scenario(name_or_path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """Load a built-in scenario by name (``citrus-following``) or a scenario YAML file."""
    return load_config(Scenario, resolve_builtin("scenarios", name_or_path), overrides)
