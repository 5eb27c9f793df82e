"""Read a scenario TOML file, apply ``key=value`` overrides, validate, and name the bad key on error."""

from __future__ import annotations

import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from cobot_fill.config.scenario import ScenarioConfig


class ConfigError(ValueError):
    """A scenario file or override is invalid. The message names each bad key and the reason."""


def _format(error: ValidationError) -> str:
    """One line: ``invalid configuration: key: reason (got value); key: reason ...``."""
    parts = []
    for item in error.errors():
        key = ".".join(str(part) for part in item["loc"]) or "<root>"
        reason = item["msg"]
        if item["type"] == "extra_forbidden":
            reason = "unknown key"
        got = item.get("input")
        shown = "" if item["type"] in ("extra_forbidden", "missing") or isinstance(got, dict | list) else (
            f" (got {_short(got)})")
        parts.append(f"{key}: {reason}{shown}")
    return "invalid configuration: " + "; ".join(parts)


def _short(value: Any, limit: int = 60) -> str:
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def parse_scenario(data: Mapping[str, Any]) -> ScenarioConfig:
    """Validate a mapping (e.g. parsed TOML) into a :class:`ScenarioConfig`; raise :class:`ConfigError`."""
    try:
        return ScenarioConfig.model_validate(dict(data))
    except ValidationError as error:
        raise ConfigError(_format(error)) from None


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word: take it as a string


def apply_overrides(data: dict[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Return a copy of ``data`` with each ``"dotted.key=value"`` set (value parsed as TOML)."""
    result: dict[str, Any] = _deep_copy(data)
    for override in overrides:
        key, sep, text = override.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"override {override!r}: expected key=value")
        parts = key.strip().split(".")
        node = result
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(f"override {override!r}: {part!r} is not a table")
            node = child
        node[parts[-1]] = _parse_value(text.strip())
    return result


def _deep_copy(data: Mapping[str, Any]) -> dict[str, Any]:
    return {k: _deep_copy(v) if isinstance(v, Mapping) else v for k, v in data.items()}


def _merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` laid on it, tables merged key by key (a copy)."""
    result = _deep_copy(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(result.get(key), dict):
            result[key] = _merge(result[key], value)
        else:
            result[key] = _deep_copy(value) if isinstance(value, Mapping) else value
    return result


def _read_toml(path: Path, chain: tuple[Path, ...] = ()) -> dict[str, Any]:
    """A scenario file's data with its ``include`` list resolved: each included file (relative to this
    one) laid on the previous ones in order, then this file's own keys on top."""
    try:
        data = tomllib.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: scenario file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a folder, not a scenario file") from None
    except OSError as error:
        raise ConfigError(f"{path}: cannot be read ({error.strerror or error})") from None
    except UnicodeDecodeError as error:
        raise ConfigError(f"{path}: not a text file (not UTF-8 at byte {error.start})") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from None
    includes = data.pop("include", [])
    if not isinstance(includes, list) or not all(isinstance(i, str) and i for i in includes):
        raise ConfigError(f"{path}: include: expected a list of file names, e.g. include = [\"base.toml\"]")
    merged: dict[str, Any] = {}
    for name in includes:
        included = (path.parent / name).resolve()
        if included in chain or included == path.resolve():
            raise ConfigError(f"{path}: include: {name} includes itself (through {included.name})")
        try:
            merged = _merge(merged, _read_toml(included, (*chain, path.resolve())))
        except ConfigError as error:
            raise ConfigError(f"{path}: include {name}: {error}") from None
    return _merge(merged, data)


def load_scenario(path: str | Path | None = None, overrides: Iterable[str] = ()) -> ScenarioConfig:
    """Load a scenario TOML file (``None``: all defaults), apply overrides, validate. A file may start
    from others: ``include = ["base.toml", "tuned.toml"]`` (relative to it) lays each on the previous
    ones, then the file's own keys on top."""
    data: dict[str, Any] = {}
    if path is not None:
        path = Path(path)
        data = _read_toml(path)
        try:
            return parse_scenario(apply_overrides(data, overrides))
        except ConfigError as error:
            raise ConfigError(f"{path}: {error}") from None
    return parse_scenario(apply_overrides(data, overrides))
