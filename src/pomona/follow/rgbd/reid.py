"""Camera re-identification: is this candidate the worker? (seed 001 §2.2.3, §2.3.2, §3.2.2).

Seed 001 verifies the target's identity only at critical moments (a sudden jump,
disappearance, reappearance): the robot pauses, samples the candidate's appearance
(boxes passing the head-and-feet check), encodes it, compares it with the
database by cosine similarity and assigns the ID of the most similar feature; if
it is the target, following resumes, otherwise the search continues. The seed
states its strategy is *conservative* — "favoring correct loss detection rather
than riskily following a potential incorrect target" (§3.2.2) — so
:class:`ReidVerifier` accepts only a clear match.

It implements :class:`~pomona.follow.verify.Verifier` with embeddings as
signatures. The candidate's ``samples`` embeddings are averaged (then
re-normalised): ``m = normalise(Σ e_i)``. Its similarity to a person is the maximum
cosine over that person's views, ``s_p = max_k ⟨m, v_p,k⟩``, and the distance the
supervisor sees is ``d = 1 − s_target``.

* With a gallery and a target person id: accepted iff the best person is the
  target, ``d ≤ factor × (1 − min_similarity)``, and the target beats the best other
  person by at least ``margin / factor``.
* Without a gallery (online): the target's views are the embeddings learned while
  following it (a window of ``history``); accepted iff
  ``d ≤ factor × (1 − min_similarity)``. Ready after ``min_history`` of them.

``factor > 1`` is more lenient (the supervisor's same-track re-check). A gallery
without a target id serves :meth:`ReidVerifier.identify` only; verification is
then online. In gallery mode the embeddings learned while following are kept
(:attr:`ReidVerifier.learned`) but not used to decide: the gallery's views are
the reference, so a wrong box learned during a crossing cannot contaminate it
(seed 001 §3.2.2: "avoid template contamination").
"""

from __future__ import annotations

from collections import deque

import numpy as np
from pydantic import Field

from pomona.config import ConfigModel
from pomona.errors import ModelError
from pomona.follow.rgbd.gallery import MIN_VIEWS, Gallery, Match, unit_vector
from pomona.follow.verify import Verdict


class ReidConfig(ConfigModel):
    """Appearance verification (seed 001 §2.2.3; thresholds ours, for the default HueSat embedder)."""

    min_similarity: float = Field(0.9, ge=-1, le=1, description="accept when the cosine to the target is at least this "
                                  "(HueSat: same person 0.95–1.0, other clothes 0.6–0.85)")
    margin: float = Field(0.05, ge=0, le=2, description="with a gallery, the target must beat the best other worker by this")
    samples: int = Field(3, ge=1, description="embeddings of the candidate collected (and averaged) per decision")
    min_views: int = Field(MIN_VIEWS, ge=1, description="seed 001: four views per worker; fewer gets a warning")
    history: int = Field(60, ge=1, description="online: embeddings of the target kept while following (a window)")
    min_history: int = Field(3, ge=1, description="online: embeddings needed before the verifier can decide")


class ReidVerifier:
    """The target's appearance, from a gallery (seed 001's database) or learned while following; explicit state."""

    def __init__(self, cfg: ReidConfig | None = None, gallery: Gallery | None = None, target: str | None = None,
                 embedder=None) -> None:
        self.cfg = cfg or ReidConfig()
        self.gallery = gallery
        self.target: str | None = None
        self._dim: int | None = gallery.dim if gallery is not None else (int(embedder.dim) if embedder is not None else None)
        if gallery is not None and embedder is not None:
            gallery.check_embedder(embedder)
        if target is not None:
            self.set_target(target)
        self._seen: deque[np.ndarray] = deque(maxlen=self.cfg.history)

    # ------------------------------------------------------------------ state
    @property
    def has_gallery(self) -> bool:
        """Whether decisions use the gallery (a gallery and a target id)."""
        return self.gallery is not None and self.target is not None

    def set_target(self, person: str) -> None:
        """Verify against ``person`` of the gallery (ModelError: no gallery or not in it; a warning under min_views)."""
        if self.gallery is None:
            raise ModelError(f"no gallery to take target {person!r} from")
        n = len(self.gallery.views(person))  # ModelError when absent
        if n < self.cfg.min_views:
            self.gallery.warn_short(self.cfg.min_views)
        self.target = person

    def reset(self) -> None:
        """Forget the embeddings learned online (a new lock)."""
        self._seen.clear()

    @property
    def learned(self) -> np.ndarray:
        """``(n, D)`` embeddings learned while following (empty: none)."""
        return np.stack(self._seen) if self._seen else np.zeros((0, self._dim or 0), np.float32)

    def _unit(self, embedding, what: str) -> np.ndarray:
        if self._dim is None:  # online without an embedder: the first embedding fixes the size
            self._dim = int(np.asarray(embedding).reshape(-1).shape[0])
        return unit_vector(embedding, self._dim, what)

    def learn(self, signature: np.ndarray) -> None:
        """Add one embedding of the confirmed target (ModelError: wrong size or not finite)."""
        self._seen.append(self._unit(signature, "learned embedding"))

    def ready(self) -> bool:
        """Gallery mode: always; online: at least ``min_history`` embeddings learned."""
        return self.has_gallery or len(self._seen) >= self.cfg.min_history

    # ------------------------------------------------------------------ decisions
    def mean_embedding(self, signatures) -> np.ndarray:
        """The re-normalised mean of the candidate's unit embeddings (ModelError: none, wrong size)."""
        sigs = list(signatures) if not isinstance(signatures, np.ndarray) or signatures.ndim != 1 else [signatures]
        if not sigs:
            raise ModelError("no embeddings of the candidate")
        total = np.sum([self._unit(s, f"candidate embedding {i}") for i, s in enumerate(sigs)], axis=0)
        n = float(np.linalg.norm(total))
        if n < 1e-6:
            raise ModelError("the candidate's embeddings cancel out (their mean is zero)")
        return (total / n).astype(np.float32)

    def identify(self, embeddings) -> Match:
        """The gallery's best person (and runner-up) for the candidate's mean embedding (seed 001 Figure 14)."""
        if self.gallery is None:
            raise ModelError("no gallery to identify against")
        return self.gallery.identify(self.mean_embedding(embeddings))

    def similarity(self, embeddings) -> float:
        """Cosine of the candidate's mean embedding to the target (max over its views; −1: nothing to compare)."""
        m = self.mean_embedding(embeddings)
        if self.has_gallery:
            return self.gallery.similarity(m, self.target)
        return float(np.max(self.learned @ m)) if self._seen else -1.0

    def verify(self, signatures: list[np.ndarray], factor: float = 1.0) -> Verdict:
        """Accept the candidate (see the module docstring); the distance is ``1 − similarity`` (inf: no samples)."""
        if len(signatures) == 0:
            return Verdict(False, float("inf"))
        factor = max(float(factor), 1e-9)
        limit = factor * (1.0 - self.cfg.min_similarity)
        m = self.mean_embedding(signatures)
        if not self.has_gallery:
            if not self._seen:
                return Verdict(False, float("inf"))
            d = 1.0 - float(np.max(self.learned @ m))
            return Verdict(bool(d <= limit), d)
        sims = self.gallery.person_similarities(m)
        s_t = sims[self.target]
        others = [s for p, s in sims.items() if p != self.target]
        best_other = max(others) if others else -1.0
        d = 1.0 - s_t
        ok = s_t >= best_other and d <= limit and (s_t - best_other) >= self.cfg.margin / factor
        return Verdict(bool(ok), d)
