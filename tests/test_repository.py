"""The repository keeps its promises: CI runs the README's test command; the model cites its sources."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```bash\n(.+?)\n```", text)


@pytest.mark.skipif(not (ROOT / ".ci" / "run").exists(), reason="not a source checkout")
def test_ci_runs_exactly_the_readme_test_command():
    commands = readme_commands()
    test_command = next(c for c in commands if "pytest" in c)
    ci_lines = [line for line in (ROOT / ".ci" / "run").read_text().splitlines() if line and not line.startswith("#")]
    assert test_command in ci_lines
    assert any("cobot-fill" in c and "pip install ." in c for c in commands), "README lacks the main-job command"


def test_model_file_cites_its_sources():
    text = (ROOT / "models" / "panda" / "panda.xml").read_text()
    for source in ("Denavit-Hartenberg", "Gaz", "RA-L", "Franka Hand", "0.73 kg"):
        assert source in text
