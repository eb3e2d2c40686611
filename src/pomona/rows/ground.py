"""Ground removal with Patchwork++ and the robot-body pass-through filter (seed 004 §2.5.1, Fig. 11).

The seed uses Patchwork (Lim et al., its ref. 29: concentric zone model, region-wise
ground plane fitting, ground likelihood estimation); we call its successor
Patchwork++ from the ``pypatchworkpp`` wheel rather than rewrite it. Its defaults
are tuned for a car-roof 64-beam lidar (sensor 1.72 m up, nothing closer than
2.7 m); for the rolling Lakibeam1 on a small orchard robot we change:

* ``sensor_height`` 0.489 m (seed §2.2.1: the lidar's optical centre above the ground);
* ``min_range`` 0.4 m (its default 2.7 m would hand every ground point near the robot
  — the densest part of the cloud — to the non-ground set) and ``max_range`` 25 m (ρ);
* reflected-noise removal off (``enable_RNR``): it tests intensities and vertical
  angles of a multi-beam sensor, which a rolled 2D lidar does not have;
* ``th_dist`` 0.10 m: weeds up to 0.35 m stand on the ground; 10 cm keeps the plane's
  inliers on the soil so weed tops stay above it and are left to the verticality filter.

The body pass-through (in :meth:`pomona.rows.navline.NavLineEstimator.update`, before
the ground stage) drops points inside the robot's footprint box (``L_R × W_R``, seed
Fig. 11) around ``O3d``'s projection; its size is configured here.
"""

from __future__ import annotations

import contextlib
import os
import sys

import numpy as np
from pydantic import Field

from pomona.config import ConfigModel
from pomona.errors import ConfigError


class GroundConfig(ConfigModel):
    """Patchwork++ parameters for the rolling Lakibeam1 (module docstring), plus the body box."""

    sensor_height: float = Field(0.489, gt=0, description="lidar height above the ground (m), seed 004 §2.2.1")
    min_range: float = Field(0.4, ge=0, description="Patchwork++ min_range (m); its default 2.7 suits cars")
    max_range: float = Field(25.0, gt=0, description="Patchwork++ max_range (m): the Lakibeam1's ρ")
    th_dist: float = Field(0.10, gt=0, description="Patchwork++ plane distance threshold (m)")
    th_seeds: float = Field(0.125, gt=0, description="Patchwork++ seed height threshold (m)")
    uprightness_thr: float = Field(0.707, gt=0, le=1, description="Patchwork++ min normal z of a ground patch")
    num_iter: int = Field(3, ge=1, description="Patchwork++ plane-fit iterations")
    enable_rnr: bool = Field(False, description="Patchwork++ reflected-noise removal (for multi-beam lidars)")
    enable_rvpf: bool = Field(True, description="Patchwork++ region-wise vertical plane fitting")
    enable_tgr: bool = Field(True, description="Patchwork++ temporal ground revert")
    body_length: float = Field(1.1, ge=0, description="L_R: the robot box along x (m), seed Fig. 11 (robot 974 mm)")
    body_width: float = Field(0.9, ge=0, description="W_R: the robot box along y (m), seed Fig. 11 (robot 782 mm)")
    body_offset_x: float = Field(-0.2, description="x of the box centre in O3d (m): the lidar sits forward on the robot")


@contextlib.contextmanager
def _quiet_stdout():
    """Silence the process's stdout (file descriptor 1) for the block, C++ writes included."""
    sys.stdout.flush()
    try:
        fd = os.dup(1)
    except OSError:  # no real stdout (e.g. captured): nothing to silence
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            try:
                yield
            finally:
                os.dup2(fd, 1)
    finally:
        os.close(fd)


class GroundRemover:
    """A Patchwork++ instance configured by :class:`GroundConfig` (it keeps state for its temporal revert)."""

    def __init__(self, cfg: GroundConfig | None = None) -> None:
        self.cfg = cfg or GroundConfig()
        try:
            import pypatchworkpp
        except ImportError as exc:  # a core dependency; a broken install should say so
            raise ConfigError("ground removal needs the 'pypatchworkpp' package (pip install pypatchworkpp)") from exc
        p = pypatchworkpp.Parameters()
        c = self.cfg
        p.sensor_height, p.min_range, p.max_range = c.sensor_height, c.min_range, c.max_range
        p.th_dist, p.th_seeds, p.uprightness_thr, p.num_iter = c.th_dist, c.th_seeds, c.uprightness_thr, c.num_iter
        p.enable_RNR, p.enable_RVPF, p.enable_TGR = c.enable_rnr, c.enable_rvpf, c.enable_tgr
        p.verbose = False
        with _quiet_stdout():  # its constructor prints "INITIALIZATION COMPLETE" to C++ stdout
            self._pw = pypatchworkpp.patchworkpp(p)

    def ground_mask(self, points: np.ndarray, intensity: np.ndarray | None = None) -> np.ndarray:
        """Boolean mask of the ground points of ``points`` ``(N, 3)`` in ``O3d`` (z up, origin at the lidar)."""
        p = np.asarray(points, dtype=np.float64)
        mask = np.zeros(p.shape[0], bool)
        if p.shape[0] == 0:
            return mask
        cloud = np.empty((p.shape[0], 4))
        cloud[:, :3] = p
        cloud[:, 3] = 0.0 if intensity is None else intensity
        self._pw.estimateGround(cloud)
        mask[np.asarray(self._pw.getGroundIndices(), dtype=np.int64)] = True
        return mask
