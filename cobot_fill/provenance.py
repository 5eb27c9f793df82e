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
    git_commit: str | None = Field(description="the commit of the checkout the code runs from, or for an installed "
                                               "wheel the one it was built from (None: neither known)")
    git_dirty: bool | None = Field(description="whether the code (cobot_fill/, models/, scenes/, pyproject.toml) "
                                               "had changes that commit does not hold, new files included")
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


#: What counts as the code: a change here makes the checkout "dirty" (tools/hatch_build.py: the same).
CODE = ("cobot_fill", "models", "scenes", "pyproject.toml")
#: Written into a wheel by its build (tools/hatch_build.py): the commit it was built from.
BUILD_INFO = "_build_info.json"


def git_state(package_dir: Path | None = None) -> tuple[str | None, bool | None]:
    """(commit, dirty) of the code in ``package_dir`` (the package's folder): the git checkout that holds it
    (dirty: a tracked or new file under :data:`CODE` changed), else, for an installed wheel, what its build
    recorded (:data:`BUILD_INFO`); (None, None) when neither says."""
    package_dir = package_dir or Path(cobot_fill.__file__).resolve().parent
    if (package_dir.parent / ".git").exists():
        try:
            git = ["git", "--no-optional-locks"]
            commit = subprocess.run([*git, "rev-parse", "HEAD"], cwd=package_dir.parent, capture_output=True,
                                    text=True, timeout=10, check=True).stdout.strip()
            changes = subprocess.run([*git, "status", "--porcelain", "--", *CODE], cwd=package_dir.parent,
                                     capture_output=True, text=True, timeout=10, check=True).stdout.strip()
            return commit or None, bool(changes)
        except (OSError, subprocess.SubprocessError):
            return None, None
    try:
        info = json.loads((package_dir / BUILD_INFO).read_text())
        return info.get("git_commit"), info.get("git_dirty")
    except (OSError, ValueError, AttributeError):
        return None, None


def provenance(config_json: dict, *, max_sim_s: float | None = None) -> Provenance:
    """The provenance of a run of the config ``config_json`` (its ``model_dump(mode="json")``)."""
    commit, dirty = git_state()
    return Provenance(project_version=cobot_fill.__version__, git_commit=commit, git_dirty=dirty,
                      versions={name: _version(name) for name in MAIN_DEPENDENCIES},
                      python=f"{platform.python_implementation()} {platform.python_version()}",
                      platform=f"{platform.system()} {platform.release()} {platform.machine()}",
                      config_sha256=config_sha256(config_json), max_sim_s=max_sim_s)


__all__ = ["MAIN_DEPENDENCIES", "Provenance", "config_sha256", "git_state", "provenance"]
