"""Is this candidate the worker? The verifier interface and the lidar verifier (issue 5; seed 001 §2.2.3).

Seed 001 re-identifies the target with a ReID network at critical moments only
(sudden jump, disappearance, reappearance) and compares features by cosine
similarity. The same hook serves a 2D lidar: :class:`Verifier` is what the
supervisor asks; :class:`LidarVerifier` learns the target's *signature* while it
follows and compares a candidate's by a standardised distance. A camera ReID
(issue 9) implements the same three methods with an image embedding.

The lidar signature of a person at ``c`` (scan frame) is computed from the scan
points within ``radius`` of ``c``: the extent across the line of sight (the width
the laser sees: shoulders at torso height, the legs' spread at leg height), the
extent along it (the visible depth), and the mean intensity (clothing
reflectance; NaN without intensities). The verifier keeps the last ``history``
signatures of the locked target; a candidate's median signature ``s`` over
``samples`` scans is compared by the root-mean-square standardised difference

    d = √( mean_k ((s_k − μ_k) / max(σ_k, σ_min,k))² )

with μ the median and σ = 1.4826 × the median absolute deviation of the target's
signatures (robust to the scans where an arm, foliage or an occlusion distorts them)

over the features known for both, and accepted when ``d ≤ max_distance``.
"""

from __future__ import annotations

import warnings
from collections import deque
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pomona.follow.config import VerifierConfig


@dataclass(frozen=True)
class Verdict:
    """A verifier's answer: accepted or not, and the distance it decided on (lower = more alike)."""

    accepted: bool
    distance: float


class Verifier(Protocol):
    """What the supervisor asks at a re-identification trigger (lidar now, camera ReID later)."""

    def learn(self, signature: np.ndarray) -> None:
        """Add one observation of the confirmed target."""

    def ready(self) -> bool:
        """Whether enough of the target has been seen to decide."""

    def verify(self, signatures: list[np.ndarray], factor: float = 1.0) -> Verdict:
        """Whether the candidate with these observations is the target (``factor`` > 1: more lenient)."""


def lidar_signature(points_xy: np.ndarray, intensities: np.ndarray | None, centre: np.ndarray, radius: float,
                    min_points: int = 4) -> np.ndarray | None:
    """``[width, depth, intensity]`` of the scan points within ``radius`` of ``centre`` (None: too few points)."""
    c = np.asarray(centre, float)
    d = points_xy - c
    near = (d[:, 0] ** 2 + d[:, 1] ** 2) <= radius * radius
    if np.count_nonzero(near) < min_points:
        return None
    p = points_xy[near]
    r = float(np.hypot(*c))
    u = c / r if r > 1e-9 else np.array([1.0, 0.0])  # line of sight
    along = p @ u
    across = p @ np.array([-u[1], u[0]])
    inten = float(np.mean(intensities[near])) if intensities is not None else np.nan
    return np.array([float(np.ptp(across)), float(np.ptp(along)), inten])


class LidarVerifier:
    """The target's lidar signature (width, depth, intensity) learned while following; explicit state."""

    def __init__(self, cfg: VerifierConfig | None = None) -> None:
        self.cfg = cfg or VerifierConfig()
        self._seen: deque[np.ndarray] = deque(maxlen=self.cfg.history)

    def reset(self) -> None:
        """Forget the target (a new lock)."""
        self._seen.clear()

    def learn(self, signature: np.ndarray) -> None:
        """Add one signature of the confirmed target."""
        self._seen.append(np.asarray(signature, float))

    def ready(self) -> bool:
        """At least ``min_history`` signatures seen."""
        return len(self._seen) >= self.cfg.min_history

    def distance(self, signatures: list[np.ndarray]) -> float:
        """The standardised RMS distance of the candidate's median signature from the target's (inf: nothing to compare)."""
        if not signatures or not self._seen:
            return float("inf")
        seen = np.array(self._seen)
        with warnings.catch_warnings():  # a feature missing in every sample (no intensities) is NaN, silently
            warnings.simplefilter("ignore", RuntimeWarning)
            mu = np.nanmedian(seen, axis=0)  # robust: arms, foliage and occlusion make outliers
            mad = 1.4826 * np.nanmedian(np.abs(seen - mu), axis=0)
            sd = np.maximum(mad, np.asarray(self.cfg.min_std, float))
            s = np.nanmedian(np.array(signatures, float), axis=0)
        z = (s - mu) / sd
        z = z[np.isfinite(z)]
        return float(np.sqrt(np.mean(z * z))) if z.size else float("inf")

    def verify(self, signatures: list[np.ndarray], factor: float = 1.0) -> Verdict:
        """Accept the candidate when its distance is at most ``factor × max_distance``."""
        d = self.distance(signatures)
        return Verdict(bool(d <= factor * self.cfg.max_distance), d)

