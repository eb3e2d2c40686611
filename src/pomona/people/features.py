"""Feature sets by name: seed 000's six torso features and seed 002's fourteen (Arras et al. 2007).

``compute_features(seg, names)`` returns the columns asked for, computing each
family once. Names are those of :data:`pomona.people.features_torso.TORSO_FEATURES`
and :data:`pomona.people.features_arras.ARRAS_FEATURES`; presets:
``torso`` (seed 000's six), ``gdk`` (seed 000's best combination G-D-k̄),
``arras`` (seed 002's fourteen), ``all`` (both), and ``legs`` (the fourteen plus
the eight per-scan context features of :mod:`pomona.people.context`, ``context.*``,
which need the scan the segments came from).
"""

from __future__ import annotations

import numpy as np

from pomona.errors import ConfigError
from pomona.people.context import CONTEXT_FEATURES, context_features
from pomona.people.features_arras import ARRAS_FEATURES, arras_features
from pomona.people.features_torso import TORSO_FEATURES, torso_features
from pomona.types import LaserScan, Segments

PRESETS: dict[str, tuple[str, ...]] = {
    "torso": TORSO_FEATURES,
    "gdk": ("girth", "depth", "curvature"),
    "arras": tuple(f"arras.{n}" for n in ARRAS_FEATURES),
}
PRESETS["all"] = PRESETS["torso"] + PRESETS["arras"]
PRESETS["legs"] = PRESETS["arras"] + tuple(f"context.{n}" for n in CONTEXT_FEATURES)
ALL_NAMES = PRESETS["all"] + tuple(f"context.{n}" for n in CONTEXT_FEATURES)


def resolve_feature_names(spec: str | list[str] | tuple[str, ...]) -> tuple[str, ...]:
    """A preset name, or a list of feature names, checked against the known ones."""
    names = PRESETS.get(spec, None) if isinstance(spec, str) else None
    if names is None:
        names = tuple(spec.split(",")) if isinstance(spec, str) else tuple(spec)
    unknown = [n for n in names if n not in ALL_NAMES]
    if unknown or not names:
        raise ConfigError(f"unknown feature(s) {unknown or spec!r}; presets: {', '.join(PRESETS)}; "
                          f"names: {', '.join(ALL_NAMES)}")
    return names


def needs_scan(names: tuple[str, ...]) -> bool:
    """True when some of ``names`` are per-scan context features (they need the scan)."""
    return any(n.startswith("context.") for n in names)


def compute_features(seg: Segments, names: tuple[str, ...], scan: LaserScan | None = None) -> np.ndarray:
    """The ``(len(seg), len(names))`` feature matrix of the named features.

    ``scan`` is the preprocessed scan the segments were cut from; the ``context.*``
    features need it.
    """
    out = np.zeros((len(seg), len(names)))
    torso = arras = context = None
    for j, name in enumerate(names):
        if name in TORSO_FEATURES:
            torso = torso_features(seg) if torso is None else torso
            out[:, j] = torso[:, TORSO_FEATURES.index(name)]
        elif name.startswith("arras.") and name[6:] in ARRAS_FEATURES:
            arras = arras_features(seg) if arras is None else arras
            out[:, j] = arras[:, ARRAS_FEATURES.index(name[6:])]
        elif name.startswith("context.") and name[8:] in CONTEXT_FEATURES:
            if scan is None:
                raise ConfigError(f"feature {name!r} needs the scan the segments came from")
            context = context_features(seg, scan) if context is None else context
            out[:, j] = context[:, CONTEXT_FEATURES.index(name[8:])]
        else:
            raise ConfigError(f"unknown feature {name!r}")
    return out
