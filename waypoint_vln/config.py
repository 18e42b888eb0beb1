"""Structured configs: frozen dataclasses per subsystem, YAML files and dotted overrides.

Each subsystem defines its own small dataclass next to the code it configures (a docstring per
field); an experiment config composes them at most two levels deep (e.g. `model.offset`).
This module only knows how to load, override, validate and compare them.

Overlays: a YAML file may name another with `base: FILE` (a path relative to the naming file);
the base is loaded first (recursively) and the file's own keys are merged over it. A family of
configs is one base plus small per-variant overlays (docs/training.md).

Derived keys: a config class may declare `DERIVED_KEYS = {"env.rgb_size": "model.rgb_size"}`
(a `ClassVar`): each derived key takes its source's final value. A file or override may state a
derived key only with that same value; any other value is refused (one home per fact).

Numbers: every int and float key (list elements included) must be finite and >= 0 (counts,
sizes, rates, weights), except the keys a config class lists in `SIGNED_KEYS` (a `ClassVar` set
of dotted keys, e.g. a negative reward), which only need to be finite.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, TypeVar

import yaml
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

T = TypeVar("T")

BASE_KEY = "base"
"""YAML key naming the file an overlay is merged over."""


class ConfigError(ValueError):
    """A config file or override is invalid; the message names the file / key and the fix."""


def _message(e: Exception) -> str:
    text = (str(getattr(e, "msg", None) or e).strip().splitlines() or [type(e).__name__])[0]
    key = getattr(e, "full_key", None)
    return f"{text} (key {key})" if key and str(key) not in text else text


def _nested(dotted_key: str, value: Any) -> dict:
    """{"a": {"b": value}} of "a.b"."""
    node: Any = value
    for part in reversed(dotted_key.split(".")):
        node = {part: node}
    return node


def read_layers(path: str | Path) -> list[tuple[str, DictConfig]]:
    """(file name, keys) of the YAML at `path` and of its `base:` chain, the deepest base first.

    Each layer's `base` key is removed; a missing file, a loop or a malformed file is a ConfigError
    naming the file."""
    layers: list[tuple[str, DictConfig]] = []
    seen: set[Path] = set()
    current, named_by = Path(path), None
    while True:
        where = f"{current}" + (f" (the base of {named_by})" if named_by is not None else "")
        if not current.is_file():
            raise ConfigError(f"{where}: config file not found")
        if current.resolve() in seen:
            raise ConfigError(f"{where}: the `{BASE_KEY}:` chain comes back to this file")
        seen.add(current.resolve())
        try:
            node = OmegaConf.load(current)
        except (OmegaConfBaseException, yaml.YAMLError, UnicodeDecodeError) as e:
            raise ConfigError(f"{where}: not a valid YAML config ({_message(e)})") from e
        if not isinstance(node, DictConfig):
            raise ConfigError(f"{where}: expected a mapping of config keys at the top level")
        base = node.pop(BASE_KEY, None)
        layers.append((str(current), node))
        if base is None:
            return layers[::-1]
        if not isinstance(base, str) or not base:
            raise ConfigError(f"{current}: {BASE_KEY}: expected a file name relative to this file, got {base!r}")
        current, named_by = current.parent / base, current


def load_config(cls: type[T], path: str | Path | None = None, overrides: list[str] | None = None) -> T:
    """Build `cls` from its defaults, then the YAML file at `path` (over its `base:` chain), then
    `key=value` overrides; derived keys (`cls.DERIVED_KEYS`) follow their sources; validated."""
    try:
        merged = OmegaConf.structured(cls)
    except OmegaConfBaseException as e:  # pragma: no cover - programming error
        raise ConfigError(f"{cls.__name__}: not a structured config ({e})") from e
    layers = read_layers(path) if path is not None else []
    for item in overrides or []:
        if "=" not in item:
            raise ConfigError(f"override {item!r}: expected key=value, e.g. train.lr=2e-4")
        try:
            layers.append((f"override {item!r}", OmegaConf.from_dotlist([item])))
        except (OmegaConfBaseException, yaml.YAMLError) as e:
            raise ConfigError(f"override {item!r}: {_message(e)}") from e
    for where, layer in layers:
        try:
            merged = OmegaConf.merge(merged, layer)
        except (OmegaConfBaseException, TypeError) as e:   # TypeError: a mapping where a list belongs
            raise ConfigError(f"{where}: {_message(e)}") from e
    for key, source in getattr(cls, "DERIVED_KEYS", {}).items():
        value = OmegaConf.select(merged, source)
        for where, layer in layers:
            stated = OmegaConf.select(layer, key, default=None)
            if stated is not None and stated != value:
                raise ConfigError(f"{where}: {key}={stated} but {source}={value}: {key} follows {source}; "
                                  f"state it once, as {source}")
        merged = OmegaConf.merge(merged, _nested(key, value))
    try:
        obj = OmegaConf.to_object(merged)
    except ValueError as e:   # a config class's own __post_init__ check
        raise ConfigError(str(e)) from e
    check_numbers(obj, getattr(cls, "SIGNED_KEYS", frozenset()))
    validate = getattr(obj, "validate", None)
    if callable(validate):
        validate()
    return obj  # type: ignore[return-value]


def check_numbers(cfg: Any, signed_keys=frozenset(), prefix: str = "") -> None:
    """ConfigError naming the first number key of the config dataclass `cfg` (nested ones
    included, list elements too) that is not finite, or negative without being in `signed_keys`
    (dotted keys): counts, sizes, rates and weights are never negative."""
    for f in dataclasses.fields(cfg):
        key, value = f"{prefix}{f.name}", getattr(cfg, f.name)
        if dataclasses.is_dataclass(value):
            check_numbers(value, signed_keys, key + ".")
            continue
        for number in value if isinstance(value, list | tuple) else [value]:
            if isinstance(number, bool) or not isinstance(number, int | float):
                continue
            if not math.isfinite(number):
                raise ConfigError(f"{key}={value!r}: must be a finite number")
            if number < 0 and key not in signed_keys:
                raise ConfigError(f"{key}={value!r}: must be >= 0")


def to_dict(cfg: Any) -> dict:
    """Plain nested dict of a config dataclass (for checkpoints, logs and YAML dumps)."""
    return dataclasses.asdict(cfg)


def to_yaml(cfg: Any) -> str:
    return OmegaConf.to_yaml(OmegaConf.create(to_dict(cfg)))


def diff(a: dict, b: dict, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two config dicts (`a` old, `b` new)."""
    out: list[str] = []
    for key in sorted(set(a) | set(b)):
        name = f"{prefix}{key}"
        va, vb = a.get(key, "<missing>"), b.get(key, "<missing>")
        if isinstance(va, dict) and isinstance(vb, dict):
            out.extend(diff(va, vb, name + "."))
        elif va != vb:
            out.append(f"{name}: {va!r} -> {vb!r}")
    return out
