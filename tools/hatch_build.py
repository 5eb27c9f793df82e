"""The wheel's build hook (``pyproject.toml``: ``[tool.hatch.build.targets.wheel.hooks.custom]``).

It writes the git commit of the checkout the wheel is built from, and whether its tracked or new files
under ``cobot_fill/``, ``models/``, ``scenes/`` and ``pyproject.toml`` had changes, into the wheel as
``cobot_fill/_build_info.json``, so that a report made by an installed copy (the README's
``pip install -c constraints.txt .``) still names the code that made it (``cobot_fill/provenance.py``).
Outside a git checkout, or without git, it writes nulls. An editable install needs none: it runs from the
checkout, whose own git the report reads.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile

from hatchling.builders.hooks.plugin.interface import BuildHookInterface

#: What counts as the code: a change here makes the build "dirty".
CODE = ("cobot_fill", "models", "scenes", "pyproject.toml")


def git_state(root: str) -> dict:
    """{"git_commit": ..., "git_dirty": ...} of the checkout at ``root`` (nulls outside one)."""
    try:
        commit = subprocess.run(["git", "--no-optional-locks", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                text=True, timeout=10, check=True).stdout.strip()
        changes = subprocess.run(["git", "--no-optional-locks", "status", "--porcelain", "--", *CODE], cwd=root,
                                 capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return {"git_commit": None, "git_dirty": None}
    return {"git_commit": commit or None, "git_dirty": bool(changes)}


class CustomBuildHook(BuildHookInterface):
    def initialize(self, version: str, build_data: dict) -> None:
        if version == "editable":
            return
        handle, self._info_path = tempfile.mkstemp(prefix="cobot-fill-build-", suffix=".json")
        with os.fdopen(handle, "w") as info:
            json.dump(git_state(self.root), info)
        build_data["force_include"][self._info_path] = "cobot_fill/_build_info.json"

    def finalize(self, version: str, build_data: dict, artifact_path: str) -> None:
        path = getattr(self, "_info_path", None)
        if path is not None and os.path.exists(path):
            os.unlink(path)
