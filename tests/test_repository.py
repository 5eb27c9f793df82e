"""The repository keeps its promises: CI runs the README's test command through the lock; the lock pins what
pyproject.toml asks; the suite tests the checkout; the model cites its sources."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```bash\n(.+?)\n```", text)


def test_ci_runs_exactly_the_readme_test_command():
    commands = readme_commands()
    test_command = next(c for c in commands if "pytest" in c)
    ci_lines = [line for line in (ROOT / ".ci" / "run").read_text().splitlines() if line and not line.startswith("#")]
    assert test_command in ci_lines
    main_job = [c for c in commands if "cobot-fill run" in c and "pip install -c constraints.txt ." in c]
    assert main_job, "README lacks the main-job command"
    # Both install through the lock, from a fresh virtual environment, and stay one line each.
    for command in (main_job[0], test_command):
        assert command.startswith("python3 -m venv .venv && . .venv/bin/activate && pip install -c constraints.txt ")


def test_the_lock_pins_every_requirement_and_the_readme_states_its_versions(tmp_path):
    from conftest import load_tool

    lock = load_tool("lock")
    pins = lock.read_lock()
    assert lock.problems(pins, (ROOT / "README.md").read_text()) == []
    assert all(len(versions) >= 1 for versions in pins.values())
    # The check of the check: a package left out, a version outside pyproject's range, a README that
    # states another version, a line that is not an exact pin.
    broken = {name: versions for name, versions in pins.items() if name != "ruckig"}
    broken["pydantic"] = [("1.10.0", None)]
    found = lock.problems(broken, (ROOT / "README.md").read_text().replace("`mujoco ", "`mujoco 0"))
    assert any("ruckig" in p and "not in the lock" in p for p in found)
    assert any("pydantic==1.10.0" in p for p in found)
    assert any("the README states mujoco 0" in p for p in found)
    bad = tmp_path / "constraints.txt"
    bad.write_text("numpy>=2\n")
    with pytest.raises(ValueError, match="not an exact pin"):
        lock.read_lock(bad)


def test_the_suite_and_what_it_starts_import_the_checkout(tmp_path):
    """``pytest`` and ``python -m pytest`` test the checkout's code, and so do the processes a test starts
    (the CLI, a tool, Ray's workers), wherever they run: never an installed copy of the package."""
    import subprocess
    import sys

    import cobot_fill

    assert Path(cobot_fill.__file__).resolve() == ROOT / "cobot_fill" / "__init__.py"
    done = subprocess.run([sys.executable, "-c", "import cobot_fill; print(cobot_fill.__file__)"], cwd=tmp_path,
                          capture_output=True, text=True, check=True)
    assert Path(done.stdout.strip()).resolve() == ROOT / "cobot_fill" / "__init__.py"


def test_model_file_cites_its_sources():
    text = (ROOT / "models" / "panda" / "panda.xml").read_text()
    for source in ("Denavit-Hartenberg", "Gaz", "RA-L", "Franka Hand", "0.73 kg"):
        assert source in text


#: The project's own design notes are not part of it: no file a user gets may send them there.
DESIGN_NOTE = "BRI" + "EF"  # spelled in two parts so that this file does not cite it itself


def files_citing(word: str, roots) -> list[str]:
    hits = []
    for root in roots:
        for path in sorted(Path(root).rglob("*")):
            if path.is_file() and path.suffix in {".py", ".md", ".toml", ".json", ".txt", ".xml"}:
                if word in path.read_text(errors="replace"):
                    hits.append(str(path))
    return hits


def test_no_file_cites_the_design_notes(tmp_path):
    roots = [ROOT / name for name in ("cobot_fill", "docs", "tools", "tests", "scenes")] + [ROOT / "README.md"]
    assert files_citing(DESIGN_NOTE, [r for r in roots if r.is_dir()]) == []
    assert DESIGN_NOTE not in (ROOT / "README.md").read_text()
    (tmp_path / "x.md").write_text(f"see {DESIGN_NOTE} section 4")  # the check finds a citation
    assert files_citing(DESIGN_NOTE, [tmp_path]) == [str(tmp_path / "x.md")]
