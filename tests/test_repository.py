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
