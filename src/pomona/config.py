"""Configuration: pydantic models, YAML loading and ``--set a.b=c`` overrides.

Every config model derives from :class:`ConfigModel`, which forbids unknown keys,
so a typo in a YAML file or an override is an error rather than silently ignored.
Built-in YAML files (sensor profiles, scenarios, pipeline defaults) live in the
package under ``pomona/configs/`` so that ``pip install pomona`` ships them.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from pomona.errors import ConfigError

M = TypeVar("M", bound=BaseModel)


class ConfigModel(BaseModel):
    """Base of every Pomona config: unknown keys are rejected, values are validated on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False)


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split one ``a.b.c=value`` override into its key path and YAML-parsed value."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise ConfigError(f"override {text!r} is not of the form key.path=value")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError as exc:
        raise ConfigError(f"override {text!r}: value is not valid YAML ({yaml_problem(exc)})") from None
    return key.split("."), value


def yaml_problem(exc: yaml.YAMLError) -> str:
    """One line describing a YAML error: what and where (line and column are 1-based)."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return " ".join(f"{problem}{where}".split())


def apply_overrides(data: Mapping[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Return a deep copy of ``data`` with each ``a.b=c`` override applied (creating nested maps).

    A numeric part indexes a list: ``walkers.0.speed=1.5`` sets the first walker's speed.
    """
    out = _deep_copy(data)
    for text in overrides:
        path, value = parse_override(text)
        node: Any = out
        for i, part in enumerate(path):
            if isinstance(node, list):
                if not part.lstrip("-").isdigit() or not -len(node) <= int(part) < len(node):
                    raise ConfigError(f"override {text!r}: {part!r} is not an index of a list of {len(node)}")
                key: Any = int(part)
            else:
                key = part
            if i == len(path) - 1:
                node[key] = value
                break
            child = node[key] if isinstance(node, list) else node.get(key)
            if child is None and not isinstance(node, list):
                child = node[key] = {}
            elif not isinstance(child, (dict, list)):
                raise ConfigError(f"override {text!r}: {part!r} is a value, not a section")
            node = child
    return out


def _deep_copy(data: Any) -> Any:
    if isinstance(data, Mapping):
        return {k: _deep_copy(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_deep_copy(v) for v in data]
    return data


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping from ``path`` with a clear :class:`ConfigError` on failure."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file not found") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read config ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: config is not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: invalid YAML ({yaml_problem(exc)})") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def validate(model: type[M], data: Mapping[str, Any], *, source: str = "config") -> M:
    """Validate ``data`` against ``model``; errors become one :class:`ConfigError` listing each bad key."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        problems = []
        for err in exc.errors():
            loc = ".".join(str(p) for p in err["loc"]) or "(top level)"
            msg = "unknown key" if err["type"] == "extra_forbidden" else err["msg"]
            problems.append(f"{loc}: {msg}")
        raise ConfigError(f"{source}: " + "; ".join(problems)) from None


def load_config(model: type[M], path: str | Path | None = None, overrides: Iterable[str] = ()) -> M:
    """Load ``model`` from an optional YAML file, then apply ``--set`` style overrides."""
    data = read_yaml(path) if path is not None else {}
    overrides = list(overrides)
    data = apply_overrides(data, overrides)
    source = str(path) if path is not None else "config"
    if overrides:
        source += " (with --set " + ", ".join(overrides) + ")"
    return validate(model, data, source=source)


def builtin_dir(kind: str) -> Path:
    """Folder of the built-in YAML files of one kind (``sensors``, ``scenarios``, ``pipelines``)."""
    return Path(str(resources.files("pomona") / "configs" / kind))


def builtin_names(kind: str) -> list[str]:
    """Names (file stems) of the built-in YAML files of one kind."""
    folder = builtin_dir(kind)
    return sorted(p.stem for p in folder.glob("*.yaml")) if folder.is_dir() else []


def resolve_builtin(kind: str, name_or_path: str | Path) -> Path:
    """Resolve a built-in name (``rplidar_s2``) or a path to a YAML file of that kind."""
    candidate = Path(name_or_path)
    if candidate.suffix in {".yaml", ".yml"} or candidate.exists():
        if not candidate.is_file():
            raise ConfigError(f"{candidate}: config file not found")
        return candidate
    path = builtin_dir(kind) / f"{name_or_path}.yaml"
    if not path.is_file():
        names = ", ".join(builtin_names(kind)) or "(none)"
        raise ConfigError(f"unknown {kind[:-1] if kind.endswith('s') else kind} {str(name_or_path)!r}; built-in: {names}")
    return path
