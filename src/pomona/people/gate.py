"""A shape gate in front of the classifier: segments that cannot be the target score 0.

A 3-point cluster or a 2 m wall carries no evidence of a leg or a torso, and
training a classifier on them only teaches it the label noise around them (the
automatic labels of leg_tracker's bags mark tiny and very wide clusters as legs).
The gate is applied to every segment alike — training rows, test rows and live
scans — so a gated positive is a miss, never silently dropped from an evaluation.
A gated segment's final score is :data:`GATED_SCORE` (−∞), never detected whatever
the threshold.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from pomona.config import ConfigModel


class GateConfig(ConfigModel):
    """Which segments reach the classifier (defaults: all of them)."""

    min_points: int = Field(0, ge=0, description="fewer points: score 0")
    min_width: float = Field(0.0, ge=0, description="end-to-end width below this (m): score 0")
    max_width: float | None = Field(None, gt=0, description="end-to-end width above this (m): score 0")

    def passes(self, sizes: np.ndarray, widths: np.ndarray) -> np.ndarray:
        """Boolean mask of the segments that reach the classifier."""
        ok = (np.asarray(sizes) >= self.min_points) & (np.asarray(widths) >= self.min_width)
        if self.max_width is not None:
            ok &= np.asarray(widths) <= self.max_width
        return ok


LEG_GATE = GateConfig(min_points=4, min_width=0.05, max_width=0.45)

GATED_SCORE = float("-inf")
"""The final score of a segment the gate stops: below every threshold, a forest's 0.5 and an SVDD's
negative ones alike (inside a temporal model the first-stage score of such a segment is 0, a valid
feature value)."""
