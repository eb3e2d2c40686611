"""``RgbdFollowConfig``: every parameter of the RGB-D following stack, defaults from seed 001.

==============================  ============  =============================================
parameter                       default       source
==============================  ============  =============================================
depth.a_frac, depth.b_frac      1/8, 1/8      seed 001 eqs. (1)–(2): ellipse a = w/8, b = h/8
pseudo_laser.columns            640           seed 001 §2.2.2: 1280 × 720 sampled to 640 points
pseudo_laser.rows               0–600/720     seed 001 §2.2.2: rows 0–600 of 720 (no ground)
pseudo_laser.min_points         20            seed 001 §2.2.2: points per obstacle cluster
follow.obstacles.distance       1.0 m         seed 001 §2.2.2: emergency stop
follow.supervisor.*             1.0 / 1.5 m   seed 001 §3.2.3: stop / rotate distances
reid.samples                    3             seed 001 §2.2.3 samples the appearance (count ours)
lock.jump_distance              0.3 m         seed 001 §2.3.1 "sudden changes" trigger (value ours)
tracker.kind                    kcf           seed 001 uses DiMP (no weights here); KCF at ½ ≈ 8 ms
==============================  ============  =============================================

On this path ``follow.front_offset`` is measured from ``base_link``'s origin to the
robot's front edge (the lidar path measures it from the laser).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field

from pomona.config import ConfigModel
from pomona.follow.config import FollowConfig
from pomona.follow.rgbd.depth import TargetDepthConfig
from pomona.follow.rgbd.detector import DetectorConfig
from pomona.follow.rgbd.embed import HueSatConfig
from pomona.follow.rgbd.keypoints import DepthKeypointConfig
from pomona.follow.rgbd.pseudolaser import PseudoLaserConfig
from pomona.follow.rgbd.refine import RefineConfig
from pomona.follow.rgbd.reid import ReidConfig
from pomona.follow.rgbd.tracker import TrackerConfig


def _camera_follow_config() -> FollowConfig:
    """The lidar defaults with a longer following distance: a camera at the front with a 58° vertical field of
    view sees a worker's head and feet (the keypoint check, seed §2.2.3) only beyond ≈ 1.9 m."""
    cfg = FollowConfig()
    cfg.pursuit.follow_distance = 2.3
    return cfg


class RgbdLockConfig(ConfigModel):
    """Keeping the tracker's box on the worker and the re-identification triggers (seed 001 §2.2.3, §2.3.1)."""

    acquire: bool = Field(False, description="lock on the nearest person the detector finds 1–3 m ahead (false: wait "
                          "for a start box, as seed 001 annotates the first frame)")
    jump_distance: float = Field(0.3, gt=0, description="seed 001 §2.3.1: the target moved this much more than its motion "
                                 "predicted between frames → re-identification (m)")
    lost_after_s: float = Field(0.5, ge=0, description="no valid depth for the tracked box this long → lost (s)")
    learn_every: int = Field(3, ge=1, description="online ReID: learn the target's appearance every n-th frame while locked")
    drift_checks: int = Field(2, ge=1, description="while locked, the box is checked against the target's appearance on "
                              "every learning frame (leniently, near_factor); this many failures in a row → re-identify")
    max_verify_s: float = Field(2.0, gt=0, description="no view passing the keypoint check within this → lost (s)")
    reacquire_radius: float = Field(1.5, gt=0, description="without an appearance model (reid off, or none learned "
                                    "yet): after a loss, the detector's box nearest the predicted target within this is taken (m)")
    near_factor: float = Field(2.0, ge=1, description="a candidate where the target should be is accepted up to this × "
                               "the verifier's distance limit (ReID distance = 1 − cosine). HueSat measured in "
                               "follow-rgbd-similar: the worker re-found at 4–7 m, 0.81–0.86 to what was learned at 2–3 m; "
                               "the look-alikes' gallery views ≤ 0.62 to the worker's (1.5 lost the worker for good)")
    min_candidate_px: int = Field(16, ge=1, description="detector boxes narrower or lower than this are not candidates (px)")
    blind_relock_s: float = Field(3.0, gt=0, description="ReID on but no appearance model yet: a person where the target "
                                  "should be is relocked only within this long of the loss (s)")
    in_front_margin: float = Field(0.4, ge=0, description="a candidate this much nearer the robot than the predicted "
                                   "target is not 'where the target should be' (it is what hid it) (m)")
    search_radius: float = Field(0.8, gt=0, description="'where the target should be': within this of its prediction (m) ...")
    search_growth: float = Field(0.5, ge=0, description="... plus this many m per second since it was last seen")
    search_max: float = Field(2.5, gt=0, description="cap on that radius (m)")
    velocity_smoothing_s: float = Field(0.3, gt=0, description="time constant of the target's velocity estimate (s)")


class EmbedderConfig(ConfigModel):
    """The ReID embedder: HueSat (no weights) or the user's ONNX network (seed 001: EfficientNet-HOReID)."""

    kind: Literal["huesat", "onnx"] = "huesat"
    huesat: HueSatConfig = Field(default_factory=HueSatConfig)
    model: Path | None = Field(None, description="kind onnx: the model file")
    input_size: tuple[int, int] = Field((128, 256), description="kind onnx: network input (width, height) px")
    mean: tuple[float, float, float] = (0.485, 0.456, 0.406)
    std: tuple[float, float, float] = (0.229, 0.224, 0.225)


class KeypointsConfig(ConfigModel):
    """The head-and-feet check before sampling appearance (seed 001 §2.2.3)."""

    kind: Literal["depth", "onnx", "off"] = "depth"
    depth: DepthKeypointConfig = Field(default_factory=DepthKeypointConfig)
    model: Path | None = Field(None, description="kind onnx: a keypoint model ((1, K, 3) or heatmaps (1, K, h, w))")
    input_size: tuple[int, int] = (192, 256)
    min_confidence: float = Field(0.3, ge=0, le=1)


class ReidSettings(ReidConfig):
    """Re-identification on or off (off: the tracker alone, seed Table 4's DiMP row) plus :class:`ReidConfig`."""

    enabled: bool = Field(True, description="false: no verification; after a loss the nearest detection is taken")


class RgbdFollowConfig(ConfigModel):
    """Everything the RGB-D following stack needs (override with ``--set lock.jump_distance=0.8``)."""

    follow: FollowConfig = Field(default_factory=lambda: _camera_follow_config())
    depth: TargetDepthConfig = Field(default_factory=TargetDepthConfig)
    pseudo_laser: PseudoLaserConfig = Field(default_factory=PseudoLaserConfig)
    tracker: TrackerConfig = Field(default_factory=TrackerConfig)
    detector: DetectorConfig = Field(default_factory=lambda: DetectorConfig(kind="depth"))
    embedder: EmbedderConfig = Field(default_factory=EmbedderConfig)
    keypoints: KeypointsConfig = Field(default_factory=KeypointsConfig)
    reid: ReidSettings = Field(default_factory=ReidSettings)
    lock: RgbdLockConfig = Field(default_factory=RgbdLockConfig)
    refine: RefineConfig = Field(default_factory=RefineConfig)
    max_frame_age_s: float = Field(0.2, gt=0, description="a frame received this long after its stamp (a stalled "
                                   "driver, a backlog), or stamped this far in the future, is not acted on: fail-safe "
                                   "(the stale-input rule's 200 ms: nothing older is acted on)")
