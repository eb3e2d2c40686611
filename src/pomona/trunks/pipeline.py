"""The lidar-only trunk pipeline of seed 003 (§3, Fig. 3 a→c, e): cloud → ground → face → Hough → HSMM → trunks.

Per row pass (:mod:`pomona.trunks.assemble`):

1. ground (and netting) removal, :func:`pomona.trunks.ground.remove_ground` (§3.1.1);
2. V-trellis only: the face nearest the vehicle, :func:`pomona.trunks.faces.near_face` (§3.1.2);
3. the face flattened to (along-row, height above ground), Hough lines within ±15° of
   vertical, the longest line per 5 cm slice, :mod:`pomona.trunks.hough` (§3.2.1);

then all rows decoded at once by the two-pass HSMM, :func:`pomona.trunks.hsmm_model.decode_rows`
(§3.2.3), with the image observation of §3.2.2 (:mod:`pomona.trunks.image`) when an
:class:`~pomona.trunks.image.ImageSource` is given and ``image.enabled`` is not false. A trunk is placed at its
segment's centre along the row and, across it, at the median across-row position of the
face's ROI points within one slice of that centre (the near face's GMM mean where there
are none), then mapped back to the fixed frame.

Fallbacks (documented, tested): a row pass with too few points for the ground or face
stage yields no trunks and is listed in ``TrunkResult.skipped`` with the reason; a row
whose slices carry no trunk evidence decodes to row-end only (no trunks). Only when
every row is skipped is it an :class:`~pomona.errors.InputError`. Image fallbacks: no
images or no pixel model → lidar-only (``TrunkResult.image_used`` false; with
``image.enabled: true`` it is an error instead); slices no image viewed (images missing
for part of a row) get a NaN image observation and are decoded lidar-only there.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from pomona.config import ConfigModel
from pomona.errors import InputError
from pomona.trunks.assemble import AssembleConfig, RowCloud
from pomona.trunks.faces import FaceConfig, near_face
from pomona.trunks.ground import GroundConfig, GroundThresholds, remove_ground
from pomona.trunks.hough import HoughConfig, Lines, flatten_face, hough_lines, slice_observations
from pomona.trunks.hsmm_model import RowDecode, TrunkHSMMConfig, decode_rows
from pomona.trunks.image import (
    ImageConfig,
    ImageSource,
    SliceRegions,
    candidate_slices,
    face_slope,
    image_observations,
    slice_regions,
)
from pomona.trunks.learned import ObservationsConfig, observation_models

STAGES = ("assemble", "ground", "faces", "hough", "image", "hsmm", "place")


class TrunkPipelineConfig(ConfigModel):
    """Every parameter of the lidar trunk pipeline (seed 003 §3); see each sub-config for its seed references."""

    trellis: Literal["V", "I"] = Field("V", description="V: segment the near face first (§3.1.2); I: the row is one face (§4)")
    assemble: AssembleConfig = Field(default_factory=AssembleConfig, description="cloud assembly, row split (§3)")
    ground: GroundConfig = Field(default_factory=GroundConfig, description="ground / netting removal (§3.1.1)")
    faces: FaceConfig = Field(default_factory=FaceConfig, description="V-trellis face segmentation (§3.1.2)")
    hough: HoughConfig = Field(default_factory=HoughConfig, description="Hough line observation (§3.2.1)")
    image: ImageConfig = Field(default_factory=ImageConfig, description="image observation (§3.2.2)")
    base_height_m: float = Field(0.3, gt=0, description="a trunk's across-row position is the median of its face points "
                                 "up to this above the ground threshold, m (ours; the seed places trunks along the row only)")
    hsmm: TrunkHSMMConfig = Field(default_factory=TrunkHSMMConfig, description="HSMM (§3.2.3); mean_spacing_m unset → "
                                  "1.5 m for V (per face), 0.75 m for I (§4); end_zone_m unset → 3 m (ours: a pass "
                                  "runs on into the headland, up to 3 m after the row's last trunk)")
    observations: ObservationsConfig = Field(default_factory=ObservationsConfig, description="HSMM observation "
                                             "model: hand-crafted (Fig. 12) or learned from labelled rows (§4.1)")

    @model_validator(mode="after")
    def _spacing_and_slices(self) -> TrunkPipelineConfig:
        if "mean_spacing_m" not in self.hsmm.model_fields_set:
            self.hsmm.mean_spacing_m = 1.5 if self.trellis == "V" else 0.75
            self.hsmm.model_fields_set.discard("mean_spacing_m")
        if "end_zone_m" not in self.hsmm.model_fields_set:  # a pass runs on past its row's last trunk
            self.hsmm.end_zone_m = 3.0
            self.hsmm.model_fields_set.discard("end_zone_m")
        # one slice width (w_s, §3.2.3) for the lidar observation and the HSMM: set either, the other follows
        h_set = "slice_width_m" in self.hough.model_fields_set
        s_set = "slice_width_m" in self.hsmm.model_fields_set
        if h_set and not s_set:
            self.hsmm.slice_width_m = self.hough.slice_width_m
            self.hsmm.model_fields_set.discard("slice_width_m")
        elif s_set and not h_set:
            self.hough.slice_width_m = self.hsmm.slice_width_m
            self.hough.model_fields_set.discard("slice_width_m")
        if abs(self.hough.slice_width_m - self.hsmm.slice_width_m) > 1e-12:
            raise ValueError(f"hough.slice_width_m {self.hough.slice_width_m} != hsmm.slice_width_m "
                             f"{self.hsmm.slice_width_m}: set one of them (the other follows)")
        return self


@dataclass(frozen=True)
class RowObservation:
    """One row's lidar observation (seed 003 §3.2.1): slice origin along the row, per-slice longest line, the lines."""

    row: int
    origin: float
    lidar: np.ndarray
    lines: Lines
    face_s: np.ndarray
    face_across: np.ndarray
    face_h: np.ndarray
    face_mean: tuple[np.ndarray, np.ndarray]  # (s, across) of the near face's mode, for placing trunks
    ground: GroundThresholds | None = None  # the row's ground thresholds (§3.1.1), for the image regions (§3.2.2)


@dataclass
class TrunkResult:
    """Trunks of a block (seed 003 Fig. 3f): ``trunks`` (n, 3) rows ``[row, x, y]`` in ``frame``, plus what led to them."""

    trunks: np.ndarray
    frame: str
    along: np.ndarray  # (n,) along-row position of each trunk in its row frame, m
    observations: list[RowObservation]
    decodes: list[RowDecode]
    skipped: list[tuple[int, str]] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    image: list[np.ndarray] | None = None  # per-row image observations (§3.2.2) when used, NaN = not viewed
    images_used: int = 0


def row_observation(row: RowCloud, config: TrunkPipelineConfig,
                    timings: dict[str, float] | None = None) -> RowObservation:
    """Ground removal, face segmentation (V) and the Hough observation of one row (seed 003 §3.1.1, §3.1.2, §3.2.1).

    Raises :class:`InputError` when the row has too few points for a stage. Adds each
    stage's wall time (s) to ``timings`` when given (its only side effect).
    """
    t = time.perf_counter()
    keep, th = remove_ground(row.s, row.z, config.ground)
    s, a, z = row.s[keep], row.across[keep], row.z[keep]
    t1 = time.perf_counter()
    if config.trellis == "V":
        m, fb = near_face(s, a, config.faces)
        s, a, z = s[m], a[m], z[m]
        mean = (fb.s, fb.means[:, 0])
    else:
        mean = (np.array([0.0]), np.array([np.median(a)])) if a.size else (np.array([0.0]), np.array([0.0]))
    t2 = time.perf_counter()
    w = config.hough.slice_width_m
    origin = float(np.floor(row.s.min() / w) * w)
    n = max(1, int(np.ceil((row.s.max() - origin) / w)))
    g = np.interp(s, th.s, th.ground)  # th.at(s)[0] without the ceiling (§3.1.1)
    fs, fh = flatten_face(s, z, g, config.hough.roi_height_m)
    h = z - g
    fa = a[(h >= 0) & (h <= config.hough.roi_height_m)]
    lines = hough_lines(fs, fh, origin, config.hough)
    obs = slice_observations(lines, origin, n, w)
    t3 = time.perf_counter()
    _add(timings, ground=t1 - t, faces=t2 - t1, hough=t3 - t2)
    return RowObservation(row.row.index, origin, obs, lines, fs, fa, fh, mean, th)


def _add(timings: dict[str, float] | None, **dt: float) -> None:
    if timings is not None:
        for k, v in dt.items():
            timings[k] = timings.get(k, 0.0) + v


def place_trunks(obs: RowObservation, positions_m: np.ndarray, slice_width_m: float,
                 base_height_m: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """Along- and across-row position of each decoded trunk (seed 003 §3.2.3: slice centres, Fig. 3e).

    Across: the median of the face's points within one slice of the trunk and at most
    ``base_height_m`` above the ground threshold (the trunk's foot: V-trellis trunks
    lean), else the near face's mode interpolated there. Vectorised by sorting the face
    points along the row.
    """
    s = obs.origin + np.asarray(positions_m, float)
    low = obs.face_h <= base_height_m
    order = np.flatnonzero(low)[np.argsort(obs.face_s[low], kind="stable")]
    fs, fa = obs.face_s[order], obs.face_across[order]
    lo = np.searchsorted(fs, s - slice_width_m)
    hi = np.searchsorted(fs, s + slice_width_m)
    across = np.interp(s, *obs.face_mean)
    for i in np.flatnonzero(hi > lo):  # one median per trunk, not per point
        across[i] = np.median(fa[lo[i]:hi[i]])
    return s, across


def observation_regions(obs: RowObservation, config: TrunkPipelineConfig) -> SliceRegions:
    """Every slice's 3-D trunk region for the image observation (seed 003 §3.2.2) from the row's lidar stages.

    Across: the face's foot position at the slice centre as :func:`place_trunks` finds it
    (§3.1.2 face, Fig. 3e); ground: the §3.1.1 threshold there; lean: :func:`face_slope`.
    """
    w = config.hsmm.slice_width_m
    n = obs.lidar.size
    centres = (np.arange(n) + 0.5) * w
    s, across = place_trunks(obs, centres, w, config.base_height_m)
    ground = obs.ground.at(s)[0] if obs.ground is not None else np.zeros(n)
    slope = face_slope(obs.face_h, obs.face_across)
    return slice_regions(obs.origin, n, w, across, ground, slope, config.image)


def row_images(observations: Sequence[RowObservation], rows: Sequence[RowCloud], source: ImageSource,
               config: TrunkPipelineConfig) -> tuple[list[np.ndarray], int]:
    """Image observations (seed 003 §3.2.2) of the processed rows: candidates, regions, projection, pixel counts."""
    by_index = {r.row.index: r for r in rows}
    regions = [observation_regions(o, config) for o in observations]
    cand = [candidate_slices(o.lidar, config.image.cluster_gap_slices, config.image.dilate_slices) for o in observations]
    return image_observations([by_index[o.row] for o in observations], regions, cand, source.frames(), source.camera,
                              source.pose_t, source.pose_xyyaw, source.classify, config.image)


def detect_trunks(rows: Sequence[RowCloud], config: TrunkPipelineConfig | None = None, *, frame: str = "map",
                  timings: dict[str, float] | None = None, images: ImageSource | None = None) -> TrunkResult:
    """Trunks of every row pass by the pipeline of seed 003 (§3.1–§3.2.1, §3.2.2 with ``images``, §3.2.3 HSMM).

    ``rows`` from :func:`pomona.trunks.assemble.row_clouds`. Returns trunks ``[row, x, y]``
    in ``frame``; rows too sparse for a stage are skipped (listed in ``skipped``) and an
    error is raised only when no row can be processed. With ``images`` (and
    ``image.enabled`` not false) the emission is lidar × image (eq. 5), lidar-only on
    slices no image viewed; without, lidar-only (an error if ``image.enabled`` is true).
    """
    config = config or TrunkPipelineConfig()
    timings = {} if timings is None else timings
    observations, skipped = [], []
    for r in rows:
        if len(r) == 0:
            skipped.append((r.row.index, "no points within range"))
            continue
        try:
            observations.append(row_observation(r, config, timings))
        except InputError as exc:
            skipped.append((r.row.index, str(exc)))
    if not observations:
        why = "; ".join(f"row {i}: {w}" for i, w in skipped) or "no rows"
        raise InputError(f"no row could be processed ({why})")
    if config.image.enabled and images is None:
        raise InputError("image.enabled is true but there are no images or no pixel model (give --pixel-model, "
                         "or a recording with a colour Image topic and CameraInfo)")
    img, used = None, 0
    if images is not None and config.image.enabled is not False:
        t = time.perf_counter()
        img, used = row_images(observations, rows, images, config)
        _add(timings, image=time.perf_counter() - t)
    t = time.perf_counter()
    decodes = decode_rows([o.lidar for o in observations], img, config.hsmm,
                          **observation_models(config.observations, config.hsmm.slice_width_m))
    t1 = time.perf_counter()
    by_index = {r.row.index: r for r in rows}
    out, along = [], []
    for o, d in zip(observations, decodes):
        s, a = place_trunks(o, d.trunk_positions_m, config.hsmm.slice_width_m, config.base_height_m)
        xy = by_index[o.row].to_map(s, a)
        out.append(np.column_stack((np.full(s.size, o.row, float), xy)))
        along.append(s)
    _add(timings, hsmm=t1 - t, place=time.perf_counter() - t1)
    trunks = np.vstack(out) if out else np.zeros((0, 3))
    return TrunkResult(trunks, frame, np.concatenate(along) if along else np.zeros(0), observations, decodes,
                       skipped, timings, img, used)


def detect_recording(path: str | Path, config: TrunkPipelineConfig | None = None, *, scan_topic: str | None = None,
                     pose_topic: str | None = None, odom_topic: str | None = None, base_frame: str = "base_link",
                     pixel_model: str | Path | None = None) -> tuple[TrunkResult, list[RowCloud]]:
    """Assemble a recording's cloud (seed 003 §3) and detect its trunks (:func:`detect_trunks`), with stage timings.

    With ``pixel_model`` (a :class:`~pomona.trunks.pixels.PixelModel` file) and a colour
    camera in the recording, the image observation of §3.2.2 is fused (eq. 5) unless
    ``image.enabled`` is false; otherwise lidar-only (see the module docstring).
    """
    from pomona.trunks.recording import assemble_recording, image_source

    config = config or TrunkPipelineConfig()
    t = time.perf_counter()
    cloud, _, rows = assemble_recording(path, scan_topic=scan_topic, pose_topic=pose_topic, odom_topic=odom_topic,
                                        base_frame=base_frame, config=config.assemble)
    timings = {"assemble": time.perf_counter() - t}
    images = None
    if pixel_model is not None and config.image.enabled is not False:
        from pomona.trunks.pixels import PixelModel

        model = PixelModel.load(pixel_model)
        images = image_source(path, model.classify, config.image, pose_topic=pose_topic, odom_topic=odom_topic,
                              base_frame=base_frame)
    return detect_trunks(rows, config, frame=cloud.frame, timings=timings, images=images), rows
