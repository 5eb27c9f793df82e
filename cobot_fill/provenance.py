"""What made a run (``docs/report.md``, "provenance"): the project's version and its git commit, the versions
of its main dependencies, the platform, and a hash of the resolved config, so that a report says how to
make it again (``cobot-fill replay REPORT.json``, :mod:`cobot_fill.experiments.replay`).
"""

from __future__ import annotations

import hashlib
import json
import platform
import subprocess
from importlib import metadata
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field

import cobot_fill

#: The distributions whose versions a report names: the ones that compute what it says.
MAIN_DEPENDENCIES = ("mujoco", "pin", "numpy", "scipy", "numba", "opencv-python-headless", "ruckig", "transitions",
                     "pydantic", "rerun-sdk")


class Provenance(BaseModel):
    """How a report was made: enough to make it again and to tell why it might differ."""

    model_config = ConfigDict(extra="forbid")

    project_version: str = Field(description="cobot-fill's version")
    git_commit: str | None = Field(description="the checkout's commit (None: not run from a git checkout)")
    git_dirty: bool | None = Field(description="whether the checkout had uncommitted changes to tracked files")
    versions: dict[str, str | None] = Field(description="the main dependencies' versions (None: not installed)")
    python: str = Field(description="the Python implementation and version")
    platform: str = Field(description="the operating system and machine")
    config_sha256: str = Field(description="SHA-256 of the resolved config as canonical JSON (the report's "
                                           "config, keys sorted)")
    max_sim_s: float | None = Field(default=None, description="the run's sim time limit [s] (None: not known)")


def config_sha256(config_json: dict) -> str:
    """SHA-256 of a config dumped as JSON (``model_dump(mode="json")``), keys sorted, no spaces."""
    text = json.dumps(config_json, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def git_state(folder: Path | None = None) -> tuple[str | None, bool | None]:
    """(commit, dirty) of the git checkout that holds ``folder`` (the package's), (None, None) outside one
    or without git."""
    folder = folder or Path(cobot_fill.__file__).resolve().parent
    if not (folder.parent / ".git").exists():
        return None, None
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=folder, capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()
        changes = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=folder,
                                 capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None, None
    return commit or None, bool(changes)


def provenance(config_json: dict, *, max_sim_s: float | None = None) -> Provenance:
    """The provenance of a run of the config ``config_json`` (its ``model_dump(mode="json")``)."""
    commit, dirty = git_state()
    return Provenance(project_version=cobot_fill.__version__, git_commit=commit, git_dirty=dirty,
                      versions={name: _version(name) for name in MAIN_DEPENDENCIES},
                      python=f"{platform.python_implementation()} {platform.python_version()}",
                      platform=f"{platform.system()} {platform.release()} {platform.machine()}",
                      config_sha256=config_sha256(config_json), max_sim_s=max_sim_s)


__all__ = ["MAIN_DEPENDENCIES", "Provenance", "config_sha256", "git_state", "provenance"]
