"""ROS 2 parameters ↔ the pydantic configs of the CLI, so both set the same values.

A config (e.g. :class:`~pomona.tracking.pipeline.PeopleTrackerConfig`) is flattened
into dotted parameter names, ``tracker.max_coast_s``; that is also what a
``--params-file`` YAML gives for nested keys::

    pomona_people:
      ros__parameters:
        model: legs
        config:
          tracker:
            max_coast_s: 1.0

Every leaf is declared with its default and its field description. ROS parameters
hold scalars and flat arrays; a leaf whose default is ``None`` is declared with
dynamic typing, and nested lists (a counting zone) are given as a YAML string
(``config.zone: "[[0, 0], [2, 0], [2, 2]]"``). The values read back are validated
by the same pydantic model, after the node's ``config_file`` (a Pomona YAML, as for
``--config``) and ``set`` overrides (as ``--set``): file < overrides < parameters
that differ from the defaults.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel

from pomona.config import apply_overrides, read_yaml, validate
from pomona.errors import ConfigError

M = TypeVar("M", bound=BaseModel)
SCALARS = (bool, int, float, str)


def flatten(model: BaseModel, prefix: str = "") -> Iterator[tuple[str, Any, str]]:
    """``(dotted name, ROS parameter value, description)`` of every leaf of ``model``."""
    for name, info in type(model).model_fields.items():
        value = getattr(model, name)
        key = f"{prefix}{name}"
        if isinstance(value, BaseModel):
            yield from flatten(value, key + ".")
        else:
            yield key, to_parameter(value), info.description or ""


def to_parameter(value: Any) -> Any:
    """A config value as a ROS parameter value: scalars and flat lists as they are, others as YAML text."""
    if value is None or isinstance(value, SCALARS):
        return value
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, SCALARS) and type(v) is type(value[0])
                                                          for v in value):
        return list(value)
    return yaml.safe_dump(value, default_flow_style=True).strip()


def from_parameter(value: Any, default: Any) -> Any:
    """A ROS parameter value back as a config value (YAML text parsed unless the default is a string)."""
    if isinstance(value, str) and not isinstance(default, str):
        try:
            return yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise ConfigError(f"parameter value {value!r} is not valid YAML ({exc})") from None
    if isinstance(value, (list, tuple)):
        return list(value)
    return value


def set_nested(data: dict, dotted: str, value: Any) -> None:
    """``data[a][b][c] = value`` for ``dotted = "a.b.c"``, creating maps on the way."""
    *path, last = dotted.split(".")
    node = data
    for part in path:
        node = node.setdefault(part, {})
    node[last] = value


def merge(base: dict, update: dict) -> dict:
    """``base`` with ``update`` merged in, map by map (a copy; ``update`` wins)."""
    out = dict(base)
    for key, value in update.items():
        out[key] = merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def set_fields(model: BaseModel) -> dict:
    """The values of ``model`` that were set (given or assigned), nested: what ``--config`` / ``--set`` carried.

    Defaults — also those a validator derives from another field, such as the trunk
    pipeline's mean spacing from its ``trellis`` — are left out, so validating the result
    again derives them again from the values that *were* set. A sub-model counts when
    it was set itself or when any of its own fields was (``cfg.tracker.x = 1``).
    """
    out: dict = {}
    for name in type(model).model_fields:
        value = getattr(model, name)
        if isinstance(value, BaseModel):
            sub = set_fields(value)
            if sub or name in model.model_fields_set:
                out[name] = sub
        elif name in model.model_fields_set:
            out[name] = value
    return out


def build_config(model: type[M], *, base: BaseModel | None = None, config_file: str = "",
                 overrides: list[str] | None = None, changed: dict[str, Any] | None = None,
                 source: str = "ROS parameters") -> M:
    """The config: ``base`` (default: the model's defaults) < a Pomona YAML < ``--set`` overrides < ``changed``.

    ``changed`` maps dotted leaf names to ROS parameter values (:func:`from_parameter`).
    """
    start = base if base is not None else model()
    data = merge(set_fields(start), read_yaml(config_file) if config_file else {})
    data = apply_overrides(data, overrides or [])
    defaults = {k: v for k, v, _ in flatten(start)}
    for key, value in (changed or {}).items():
        if key not in defaults:
            raise ConfigError(f"{source}: unknown parameter config.{key}")
        set_nested(data, key, from_parameter(value, defaults[key]))
    return validate(model, data, source=source)


_COUNT = {3: "three", 4: "four", 6: "six"}


def vector_param(value: Any, name: str, what: str, n: int = 3) -> Any:
    """A parameter of ``n`` finite numbers (``what`` names them) as a float ``numpy`` array, or ``ValueError`` saying so."""
    import numpy as np

    try:
        v = np.asarray(value, float).reshape(-1)
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (n,) or not np.isfinite(v).all():
        raise ValueError(f"parameter {name} must be {_COUNT.get(n, n)} finite numbers {what}, got {value!r}")
    return v
