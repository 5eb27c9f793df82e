#!/usr/bin/env python3
"""The lock of every dependency and extra, `constraints.txt` (docs/install.md).

    python tools/lock.py            # resolve the newest versions, run the suite on them, then write the lock
    python tools/lock.py --check    # the lock pins what pyproject.toml asks, and the README states its versions

The lock is a pip constraints file: every package the project and its extras (test, plot, sweep, dev) need,
at one exact version each, resolved for every platform by uv (``uv pip compile --universal``) for the
oldest Python the project supports. The README's commands install through it with plain pip
(``pip install -c constraints.txt ...``), so a fresh machine needs nothing but Python to install.

A refresh lands only tested: the newest versions are resolved into a new lock, installed into a fresh
virtual environment through it, and the README's test command runs there; only when it passes are
``constraints.txt`` and the README's list of versions replaced (exit 0). When it fails, both stay as
they were and the exit code is 1. ``--no-test`` writes the new lock untested to ``constraints.txt.new``
(for a look, not to land), and leaves the lock and the README alone. The suite runs on the Python that runs
this tool, which must be the one the lock is resolved for (:data:`PYTHON`): on a newer one pip would take
other releases (numpy and scipy have some for Python 3.12 and newer only) than the README then states.
uv comes from PATH, or ``pip install uv``.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "constraints.txt"
README = ROOT / "README.md"
#: The Python the lock is resolved for: the oldest the project supports (pyproject's requires-python).
PYTHON = "3.11"
#: The packages whose versions the README states (the main dependencies and the test runner).
STATED = ("mujoco", "pin", "numpy", "scipy", "numba", "opencv-python-headless", "ruckig", "transitions",
          "rerun-sdk", "pydantic", "pytest", "ray", "optuna", "matplotlib")
#: The README's line of tested versions sits between these two lines.
BEGIN, END = "<!-- tested-versions -->", "<!-- /tested-versions -->"
_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;]+)\s*(?:;\s*(.+))?$")


def normalized(name: str) -> str:
    """A distribution's name as pip compares them (PEP 503)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def read_lock(path: Path = LOCK) -> dict[str, list[tuple[str, str | None]]]:
    """name -> [(version, environment marker or None), ...] of a lock file; ValueError on a line that
    is not ``name==version [; marker]``."""
    pins: dict[str, list[tuple[str, str | None]]] = {}
    for number, raw in enumerate(path.read_text().splitlines(), 1):
        line = raw.split(" #", 1)[0].strip()
        if not line or line.startswith("#"):
            continue
        match = _PIN.match(line)
        if match is None:
            raise ValueError(f"{path.name}:{number}: not an exact pin: {raw!r}")
        pins.setdefault(normalized(match[1]), []).append((match[2], match[3]))
    return pins


def version_for(pins: dict[str, list[tuple[str, str | None]]], name: str, python: str = PYTHON) -> str:
    """The locked version of ``name`` on Python ``python`` (a marker on the Python version decides)."""
    from packaging.markers import Marker

    for version, marker in pins[normalized(name)]:
        if marker is None or Marker(marker).evaluate({"python_full_version": f"{python}.0",
                                                      "python_version": python}):
            return version
    raise KeyError(f"{name} is not locked for Python {python}")


def requirements() -> list[str]:
    """pyproject.toml's requirements, its extras' included."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    return list(project["dependencies"]) + [r for extra in project["optional-dependencies"].values() for r in extra]


def problems(pins: dict[str, list[tuple[str, str | None]]], readme: str) -> list[str]:
    """What is wrong with a lock against pyproject.toml and the README (empty: nothing)."""
    from packaging.requirements import Requirement

    found = []
    for text in requirements():
        requirement = Requirement(text)
        name = normalized(requirement.name)
        if name not in pins:
            found.append(f"{requirement.name} (pyproject.toml) is not in the lock")
            continue
        for version, _ in pins[name]:
            if not requirement.specifier.contains(version, prereleases=True):
                found.append(f"{requirement.name}=={version} in the lock is outside pyproject.toml's {text!r}")
    stated = stated_versions(readme)
    if stated is None:
        found.append(f"the README has no list of tested versions between {BEGIN} and {END}")
    else:
        for name in STATED:
            locked = version_for(pins, name) if normalized(name) in pins else None
            if stated.get(normalized(name)) != locked:
                found.append(f"the README states {name} {stated.get(normalized(name))}, the lock has {locked}")
    return found


def stated_versions(readme: str) -> dict[str, str] | None:
    """name -> version of the README's list of tested versions (None: no list)."""
    if BEGIN not in readme or END not in readme:
        return None
    block = readme.split(BEGIN, 1)[1].split(END, 1)[0]
    return {normalized(name): version for name, version in re.findall(r"`([A-Za-z0-9._-]+) ([^`\s]+)`", block)}


def versions_block(pins: dict[str, list[tuple[str, str | None]]], width: int = 110) -> str:
    """The README's lines of tested versions, wrapped at ``width`` between two versions."""
    words = [f"Tested with Python {PYTHON} and"] + [f"`{name} {version_for(pins, name)}`," for name in STATED]
    words[-1] = words[-1].rstrip(",") + " (`constraints.txt` has every package)."
    lines = [""]
    for word in words:
        if lines[-1] and len(lines[-1]) + 1 + len(word) > width:
            lines.append("")
        lines[-1] = f"{lines[-1]} {word}" if lines[-1] else word
    return "\n".join([BEGIN, *lines, END])


def with_versions(readme: str, pins: dict[str, list[tuple[str, str | None]]]) -> str:
    """The README with its list of tested versions made from ``pins``."""
    if BEGIN not in readme:
        raise SystemExit(f"the README has no {BEGIN} line to put the versions under")
    head, rest = readme.split(BEGIN, 1)
    return head + versions_block(pins) + rest.split(END, 1)[1]


def uv() -> list[str]:
    if shutil.which("uv"):
        return ["uv"]
    if subprocess.run([sys.executable, "-m", "uv", "--version"], capture_output=True).returncode == 0:
        return [sys.executable, "-m", "uv"]
    raise SystemExit("tools/lock.py needs uv to resolve: pip install uv")


def compile_lock(out: Path) -> None:
    """Resolve the newest versions of everything pyproject.toml asks into ``out``."""
    subprocess.run([*uv(), "pip", "compile", "pyproject.toml", "--all-extras", "--universal", "--upgrade",
                    "--python-version", PYTHON, "--custom-compile-command", "python tools/lock.py", "--quiet",
                    "-o", str(out)], cwd=ROOT, check=True)


def test_command() -> str:
    """The README's test command without its first two steps (the venv is made here)."""
    command = next(c for c in re.findall(r"```bash\n(.+?)\n```", README.read_text()) if "pytest" in c)
    return command.split("&& ", 2)[2]


def suite_passes(lock: Path) -> bool:
    """Whether the README's test command passes in a fresh virtual environment installed through ``lock``."""
    with tempfile.TemporaryDirectory(prefix="cobot-fill-lock-") as folder:
        venv = Path(folder) / "venv"
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        command = test_command().replace("constraints.txt", str(lock))
        print(f"testing the new lock: {command}", flush=True)
        done = subprocess.run(f". {venv}/bin/activate && {command}", shell=True, cwd=ROOT, executable="/bin/bash")
        return done.returncode == 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="check the lock and the README; change nothing")
    parser.add_argument("--no-test", action="store_true",
                        help="write the new lock to constraints.txt.new without running the suite (not to land)")
    args = parser.parse_args()
    if args.check:
        found = problems(read_lock(), README.read_text())
        for problem in found:
            print(f"FAIL  {problem}")
        print("PASS  the lock pins every requirement of pyproject.toml; the README states its versions"
              if not found else f"{len(found)} problems")
        return 1 if found else 0
    if args.no_test:
        untested = LOCK.with_name(LOCK.name + ".new")
        compile_lock(untested)
        print(f"{untested.name} written, untested ({sum(len(v) for v in read_lock(untested).values())} pins); "
              "constraints.txt and the README are unchanged")
        return 0
    running = f"{sys.version_info.major}.{sys.version_info.minor}"
    if running != PYTHON:
        print(f"FAIL  the lock is resolved for Python {PYTHON}, and its suite must run there: run this tool with "
              f"Python {PYTHON}, not {running}")
        return 1
    with tempfile.TemporaryDirectory() as folder:
        new = Path(folder) / "constraints.txt"
        compile_lock(new)
        pins = read_lock(new)
        if not suite_passes(new):
            print("FAIL  the suite does not pass on the newest versions: constraints.txt is unchanged")
            return 1
        shutil.copyfile(new, LOCK)
        README.write_text(with_versions(README.read_text(), pins))
    print(f"constraints.txt written ({sum(len(v) for v in pins.values())} pins); the README's versions updated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
