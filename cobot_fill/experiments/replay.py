"""Run a report's scenario again and compare (``cobot-fill replay REPORT.json``, ``docs/report.md``).

A run is determined by its config and seed (the same scenario and seed give the same report), and a
report holds both: its ``config`` is the resolved config, includes and ``--set`` overrides applied, and
``provenance.max_sim_s`` the run's sim time limit. Replaying validates that config again (with any further
``--set`` overrides), runs it, and compares the new report with the old one key by key in the report's
order: the first key whose values differ, or none (identical). What measures the machine rather than the
run is not compared: the wall times (:data:`NOT_COMPARED`) and the provenance, whose differences (another
version of a dependency, another commit) are told apart and printed as the likely cause.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cobot_fill.config import ConfigError, ScenarioConfig, parse_scenario
from cobot_fill.config.loader import apply_overrides
from cobot_fill.provenance import config_sha256

#: Top-level report keys that are not compared: they measure the machine (wall times) or describe it.
NOT_COMPARED = frozenset({"wall_time_s", "real_time_factor", "wall_time_split_s", "provenance"})
#: The sim time limit of a report without one (the CLI's default).
DEFAULT_MAX_SIM_S = 3600.0


@dataclass(frozen=True)
class Difference:
    """The first key (dotted, list indices as numbers) whose values differ, and both values (None where a
    key is missing on one side)."""

    key: str
    old: Any
    new: Any

    def text(self) -> str:
        return f"{self.key}: {json.dumps(self.old)} in the report, {json.dumps(self.new)} replayed"


_MISSING = object()


def _key(path: tuple) -> str:
    return ".".join(str(part) for part in path)


def _first(old: Any, new: Any, path: tuple) -> Difference | None:
    """The first place, depth first in ``old``'s order (then the keys or items only ``new`` has), where two
    JSON values differ."""
    if isinstance(old, dict) and isinstance(new, dict):
        for key, value in old.items():
            found = _first(value, new.get(key, _MISSING), (*path, key))
            if found is not None:
                return found
        extra = next((key for key in new if key not in old), None)
        return None if extra is None else Difference(_key((*path, extra)), None, new[extra])
    if isinstance(old, list) and isinstance(new, list):
        for index in range(max(len(old), len(new))):
            found = _first(old[index] if index < len(old) else _MISSING,
                           new[index] if index < len(new) else _MISSING, (*path, index))
            if found is not None:
                return found
        return None
    if old is _MISSING or new is _MISSING or not _same(old, new):
        return Difference(_key(path), None if old is _MISSING else old, None if new is _MISSING else new)
    return None


def _same(a: Any, b: Any) -> bool:
    """JSON values equal, True not taken for 1 nor None for anything else."""
    if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None:
        return a is b
    return a == b


def first_difference(old: dict, new: dict, *, ignore: Iterable[str] = NOT_COMPARED) -> Difference | None:
    """The first leaf, depth first in ``old``'s order (then what only ``new`` has), whose value differs
    between two reports as JSON (``model_dump(mode="json")`` or the file's content); None when none does.
    Top-level keys in ``ignore`` are left out. A key's path is its keys and list indices joined by dots."""
    ignore = set(ignore)
    return _first({k: v for k, v in old.items() if k not in ignore}, {k: v for k, v in new.items() if k not in ignore},
                  ())


def config_edited(report: dict) -> bool:
    """Whether a report's config is not the one it was run with (its provenance's hash differs from the
    config's): edited since. False when the report holds no hash."""
    made = report.get("provenance") or {}
    return bool(made.get("config_sha256")) and made["config_sha256"] != config_sha256(report.get("config", {}))


def environment_changes(old: dict | None, new: dict | None) -> list[str]:
    """What differs between two reports' provenance that could make a run differ: the project's version and
    commit (and uncommitted changes), a dependency's version, the Python, the platform."""
    if not old or not new:
        return ["the report has no provenance (it was made before reports recorded it)"] if not old else []
    changes = []
    for key in ("project_version", "git_commit", "python", "platform"):
        if old.get(key) != new.get(key):
            changes.append(f"{key} {old.get(key)} -> {new.get(key)}")
    if new.get("git_dirty"):
        changes.append("the checkout has uncommitted changes")
    for name in sorted(set(old.get("versions", {})) | set(new.get("versions", {}))):
        before, after = old.get("versions", {}).get(name), new.get("versions", {}).get(name)
        if before != after:
            changes.append(f"{name} {before} -> {after}")
    return changes


def replay_config(report: dict, overrides: Sequence[str] = ()) -> ScenarioConfig:
    """The config a report was run with, validated again, with ``overrides`` (``key=value``) applied;
    ConfigError naming the key when it or an override is not valid."""
    if not isinstance(report, dict) or not isinstance(report.get("config"), dict):
        raise ConfigError("not a run report: it has no config (cobot-fill run --report writes one)")
    return parse_scenario(apply_overrides(report["config"], overrides))


def read_report(path: Path) -> dict:
    """A report file's JSON; ConfigError saying what is wrong with it."""
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: report not found") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(f"{path}: cannot be read ({error})") from None
    except json.JSONDecodeError as error:
        raise ConfigError(f"{path}: not JSON ({error})") from None
    if not isinstance(data, dict) or "config" not in data:
        raise ConfigError(f"{path}: not a run report (no config; cobot-fill run --report writes one)")
    return data


def max_sim_s_of(report: dict) -> float:
    """The sim time limit of the run that made ``report``."""
    value = (report.get("provenance") or {}).get("max_sim_s")
    return float(value) if value is not None else DEFAULT_MAX_SIM_S


__all__ = ["DEFAULT_MAX_SIM_S", "Difference", "NOT_COMPARED", "config_edited", "environment_changes",
           "first_difference", "max_sim_s_of", "read_report", "replay_config"]
